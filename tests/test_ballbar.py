"""The telescoping ballbar (gough_pin/measurement/ballbar.py) through the generic instrument
protocol: its Jacobian against finite differences, its gauge (the null space of the stacked
Jacobian is exactly the 12 base-side and platform-side rigid motions), recovery of a simulated
truth within its predicted covariance, held-out distances at the noise level, a bad distance
named by its CSV line, and the command line round trip plan -> simulate -> calibrate ->
predict on the bundled platform and another hexapod."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest
import yaml
from hexapods import ANY_HEXAPODS, HEXAPODS, geometry_file
from instruments import readings_csv, scaled_ballbar
from scipy import stats
from scipy.linalg import null_space

import gough_pin
from gough_pin.calibration.device_experiments import (
    _truth_vector,
    perturbed_truth,
    simulate_measurements,
)
from gough_pin.calibration.forward_identification import forward_identify
from gough_pin.calibration.validation import validated_forward_identify
from gough_pin.cli import main
from gough_pin.kinematics.workspace_sampling import random_feasible_poses
from gough_pin.measurement.ballbar import BallbarDevice
from gough_pin.measurement.forward_model import ForwardModel, ParameterLayout
from gough_pin.measurement.gauge import align, gauge_basis
from gough_pin.measurement.measurements import READING_COLUMNS
from gough_pin.measurement.simulation import NoiseModel
from gough_pin.pose import rotation_matrices


def _records(platform, device, count, seed):
    poses = random_feasible_poses(platform, count, seed=seed)
    index, labels = device.experiment_labels(len(poses))
    return poses[index], device.with_row_labels(labels)


def _distance(geometry_poses, ball, stations, labels):
    """The ballbar reading written out independently: |P + R t - c_s|."""
    rot = rotation_matrices(geometry_poses[:, 3:])
    return np.array([np.linalg.norm(p[:3] + r @ ball - stations[s])
                     for p, r, s in zip(geometry_poses, rot, labels)])


def test_ballbar_jacobian_matches_finite_differences(platform):
    device = scaled_ballbar(platform.geometry, 2)
    poses, bound = _records(platform, device, 6, seed=1)
    layout = ParameterLayout.for_device(bound, gains=True)
    model = ForwardModel(platform.geometry, bound, layout, "pinocchio")
    readings = platform.inverse_kinematics(poses)
    theta = model.initial_vector() + np.random.default_rng(0).normal(0, 1e-3, layout.size)
    _, at = model.predict(theta, readings, poses)
    analytic, reading_jacobian = model.jacobian(theta, readings, at)
    numeric = []
    for k in range(layout.size):
        e = np.zeros(layout.size)
        e[k] = 1e-7
        numeric.append((model.predict(theta + e, readings, at)[0]
                        - model.predict(theta - e, readings, at)[0]) / 2e-7)
    numeric = np.stack(numeric, axis=2)
    assert np.abs(analytic - numeric).max() < 1e-7 * np.abs(analytic).max()
    # the twist rows on their own, against the distance formula: v moves the platform
    # origin, omega turns the platform about it (base-frame axes)
    device_at = model.device_at(theta)
    twist = device_at.twist_jacobian(at)[:, 0]
    rotations = rotation_matrices(at[:, 3:])
    for k in range(6):
        step = np.zeros(6)
        step[k] = 1e-7
        moved = []
        for sign in (1.0, -1.0):
            turn = pin.exp3(sign * step[3:])
            moved.append(np.array([
                np.linalg.norm(p[:3] + sign * step[:3] + turn @ r @ device_at.platform_ball_m
                               - device_at.stations_m[s])
                for p, r, s in zip(at, rotations, device_at.row_stations)]))
        assert np.abs((moved[0] - moved[1]) / 2e-7 - twist[:, k]).max() < 1e-6
    plus = model.predict(theta, readings + 1e-7 * np.eye(6)[4], at)[0]
    minus = model.predict(theta, readings - 1e-7 * np.eye(6)[4], at)[0]
    assert np.abs(reading_jacobian[:, :, 4] - (plus - minus) / 2e-7).max() < 1e-6


@pytest.mark.parametrize("shape", ["bundled", "small_instrument"])
@pytest.mark.parametrize("stations", [1, 2, 3])
def test_the_unseen_combinations_are_exactly_the_two_rigid_motions(platform, shape, stations):
    """Null space of the stacked Jacobian (no prior) over 150 random poses at every station:
    dimension 12, and the same subspace as the base-side and platform-side rigid motions."""
    if shape != "bundled":
        platform = gough_pin.Platform.from_geometry({**HEXAPODS, **ANY_HEXAPODS}[shape]())
    device = scaled_ballbar(platform.geometry, stations)
    poses, bound = _records(platform, device, 150, seed=3)
    model = ForwardModel(platform.geometry, bound, ParameterLayout.for_device(bound),
                         "closed-form")
    theta = model.initial_vector()
    jac = model.jacobian(theta, platform.inverse_kinematics(poses), poses)[0]
    stacked = jac.reshape(-1, model.layout.size)
    norms = np.linalg.norm(stacked, axis=0)
    stacked = stacked / norms  # each unknown on the same footing
    singular = np.linalg.svd(stacked, compute_uv=False)
    relative = singular / singular[0]
    assert np.sum(relative < 1e-10) == 12
    assert relative[-13] > 1e-8  # the 13th smallest is seen, far above round-off
    unseen = null_space(stacked, rcond=1e-10)
    # the rigid motions (finite differences of the exact motions), in the scaled unknowns
    gauge = np.linalg.qr(gauge_basis(model, theta) * norms[:, None])[0]
    assert unseen.shape[1] == 12 and gauge.shape[1] == 12
    # same subspace: every principal angle is zero
    cosines = np.linalg.svd(unseen.T @ gauge, compute_uv=False)
    assert cosines.min() > 1 - 1e-8


def _simulated_fit(platform, stations, seed, count=60, held=0, reading_ratio=1.0):
    g = platform.geometry
    scale = g.length_scale_m / gough_pin.reference_geometry().length_scale_m
    noise_m = 2e-6 * scale
    noise = NoiseModel(position_m=noise_m, reading_m=reading_ratio * noise_m,
                       distribution="gaussian")
    perturbation = 1e-3 * scale
    device = scaled_ballbar(g, stations)
    rng = np.random.default_rng(seed)
    poses = random_feasible_poses(platform, count + held, seed=seed)
    conditioning = platform.conditioning(poses)
    poses = poses[np.argsort(-conditioning)[:count + held]]
    index, labels = device.experiment_labels(len(poses))
    bound = device.with_row_labels(labels)
    truth = perturbed_truth(g, bound, perturbation, rng)
    readings, measured = simulate_measurements(truth, platform.inverse_kinematics(poses)[index],
                                               poses[index], noise, rng)
    fitted = np.isin(index, np.arange(count))
    prior = perturbation / np.sqrt(3.0)
    fit = forward_identify(g, bound.take(np.flatnonzero(fitted)), readings[fitted],
                           measured[fitted], noise, prior_std_m=np.full(42, prior),
                           target_std_m=prior, platform_jacobian="closed-form")
    return fit, truth, (readings, measured, poses[index], fitted, noise)


@pytest.mark.parametrize("shape", ["bundled", "small_instrument"])
def test_ballbar_fit_recovers_the_truth_within_its_covariance(platform, shape):
    """Both ball centres unknown, 2 stations: the error on the gauge-free combinations
    (functionals orthogonal to the 12 rigid motions, whose value is the same in every gauge)
    whitened by their predicted covariance: each within k = 3.5 (Bonferroni over the ~40
    combinations at a 2 % false alarm) and the chi2 inside its 0.1 %-99.9 % range."""
    if shape != "bundled":
        platform = gough_pin.Platform.from_geometry({**HEXAPODS, **ANY_HEXAPODS}[shape]())
    fit, truth, _ = _simulated_fit(platform, 2, seed=11)
    assert fit.gauge_dimension == 12
    reference = _truth_vector(fit.model, truth)
    aligned = align(fit.model, fit.theta, reference)
    gauge = gauge_basis(fit.model, reference)
    free = null_space(gauge.T)  # gauge-invariant functionals, unscaled
    error = free.T @ (aligned - reference)
    covariance = free.T @ fit.covariance @ free
    values, vectors = np.linalg.eigh(covariance)
    keep = values > 1e-12 * values.max()
    whitened = (vectors[:, keep].T @ error) / np.sqrt(values[keep])
    assert np.abs(whitened).max() < 3.5
    chi2 = float(whitened @ whitened)
    assert stats.chi2.ppf(0.001, keep.sum()) < chi2 < stats.chi2.ppf(0.999, keep.sum())
    # and the calibration is far better than the drawing on the geometry
    before = np.abs(truth.geometry.parameter_vector()
                    - platform.geometry.parameter_vector()).mean()
    assert np.abs(aligned[:42] - reference[:42]).mean() < 0.5 * before


@pytest.mark.parametrize("shape", ["bundled", "small_instrument"])
def test_held_out_distances_are_predicted_to_the_noise_level(platform, shape):
    """20 held-out poses at both stations (40 distances), 120 fitted poses, encoder noise 1 %
    of the bar's (so a held-out distance's noise is the bar's): rms(predicted - measured) / the
    bar's noise in [0.8, 1.6]; divided by its prediction sqrt(1 + J C J^T / sigma^2) (the
    fit's covariance at each held-out row) in [0.7, 1.35] (3 sigma of an rms over 40 rows);
    the drawing far worse."""
    if shape != "bundled":
        platform = gough_pin.Platform.from_geometry({**HEXAPODS, **ANY_HEXAPODS}[shape]())
    fit, truth, (readings, measured, poses, fitted, noise) = _simulated_fit(
        platform, 2, seed=5, count=120, held=20, reading_ratio=0.01)
    held = ~fitted
    labels = truth.device.row_stations[held]
    predicted = fit.predict(readings[held], poses[held], labels=labels)
    rms = float(np.sqrt(np.mean((predicted - measured[held]) ** 2)))
    assert 0.8 < rms / noise.position_m < 1.6
    model = ForwardModel(platform.geometry, fit.model.device.with_row_labels(labels),
                         fit.model.layout, "closed-form")
    _, at = model.predict(fit.theta, readings[held], poses[held])
    rows = model.jacobian(fit.theta, readings[held], at)[0][:, 0, :]
    leverage = np.einsum("ni,ij,nj->n", rows, fit.covariance, rows) / noise.position_m**2
    assert 0.7 < rms / (noise.position_m * np.sqrt(np.mean(1 + leverage))) < 1.35
    drawing = _distance(np.array([platform.forward_kinematics(r) for r in readings[held]]),
                        scaled_ballbar(platform.geometry, 2).platform_ball_m,
                        scaled_ballbar(platform.geometry, 2).stations_m, labels)
    assert np.sqrt(np.mean((drawing - measured[held, 0]) ** 2)) > 10 * noise.position_m


def test_a_bad_distance_is_named_by_its_csv_line(platform):
    """A 2 mm error put on each of 8 rows in turn (spread over the file, both stations): that row's
    line, and only it, is named as the outlier."""
    fit, truth, (readings, measured, poses, fitted, noise) = _simulated_fit(platform, 2, seed=8,
                                                                          count=45)
    device = truth.device.take(np.flatnonzero(fitted))
    readings, measured = readings[fitted], measured[fitted]
    lines = [k + 2 for k in range(len(readings))]  # the header is line 1
    prior = 1e-3 / np.sqrt(3.0)
    for row in np.linspace(0, len(readings) - 1, 8).astype(int):
        wrong = measured.copy()
        wrong[row, 0] += 2e-3
        nominal = scaled_ballbar(platform.geometry, 2).with_row_labels(device.row_stations)
        _, checks, _ = validated_forward_identify(
            platform.geometry, nominal, readings, wrong, noise, first_line=lines,
            prior_std_m=np.full(42, prior), target_std_m=prior,
            platform_jacobian="closed-form")
        assert list(checks.removed) == [row], (row, checks.removed)


def _ballbar_file(tmp_path, geometry, stations=2):
    device = scaled_ballbar(geometry, stations)
    path = tmp_path / "ballbar.yaml"
    path.write_text(yaml.safe_dump(device.to_dict()))
    return path


def _read_ballbar_csv(path):
    text = [line.split(",") for line in path.read_text().splitlines()]
    header = text[0]
    values = np.array([[float(v) for v in row] for row in text[1:]])
    return {name: values[:, k] for k, name in enumerate(header)}


@pytest.mark.parametrize("name", [None, "telescope", "scaled_0.01"])
def test_ballbar_loop_plan_simulate_calibrate_predict(tmp_path, capsys, name):
    geometry = gough_pin.reference_geometry() if name is None else HEXAPODS[name]()
    platform_args = [] if name is None else ["--urdf", str(geometry_file(name))]
    s = geometry.length_scale_m / gough_pin.reference_geometry().length_scale_m
    bar = _ballbar_file(tmp_path, geometry)
    plan_file, report, measured = (tmp_path / "plan.json", tmp_path / "report.json",
                                   tmp_path / "measured.csv")
    noise = ["--position-noise", str(2e-6 * s), "--reading-noise", str(2e-6 * s),
             "--distribution", "gaussian"]
    assert main(["plan", *platform_args, "-n", "40", "--device", "ballbar", "--targets",
                 str(bar), "--out", str(plan_file), *noise]) == 0
    assert "ballbar device information (2 distances per pose" in capsys.readouterr().out
    assert main(["simulate", *platform_args, "--plan", str(plan_file), "--device", "ballbar",
                 "--targets", str(bar), "--trials", "3", "--perturbation", str(1e-3 * s),
                 *noise, "--out", str(report), "--measurements-out", str(measured)]) == 0
    study = json.loads(report.read_text())
    assert study["after_mean_m"] < study["before_mean_m"]
    assert study["holdout_mean_m"] < 0.1 * study["holdout_before_mean_m"]
    table = _read_ballbar_csv(measured)
    assert len(table["d"]) == 80 and set(table["station"]) == {1.0, 2.0}
    out = tmp_path / "cal.urdf"
    assert main(["calibrate", *platform_args, "--device", "ballbar", "--targets", str(bar),
                 "--measurements", str(measured), *noise, "--holdout", "10",
                 "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "held-out 10 distances" in printed and "gauge 12" in printed
    cal_report = json.loads((tmp_path / "cal.report.json").read_text())
    assert cal_report["holdout"]["rms_after_m"] < 3 * 2e-6 * s
    assert cal_report["certificate"]["instrument"]["kind"] == "ballbar"
    # the calibrated balls are near the simulated truth's (in the fit's gauge: ~ the drawing's)
    from gough_pin.measurement.instruments import read_device

    fitted = read_device(tmp_path / "cal.device.yaml")
    truth = read_device(tmp_path / "measured.truth.device.yaml")
    assert isinstance(fitted, BallbarDevice) and fitted.n_stations == 2
    # the distance between the two table balls is gauge-free: within 4 of its predicted std
    # (the report's covariance, propagated by its gradient)
    names = cal_report["unknowns"]
    columns = [names.index(f"c{k}_{a}") for k in (1, 2) for a in "xyz"]
    between = np.subtract(*fitted.stations_m)
    gradient = np.concatenate([between, -between]) / np.linalg.norm(between)
    covariance = np.array(cal_report["certificate"]["covariance"])[np.ix_(columns, columns)]
    sigma = float(np.sqrt(gradient @ covariance @ gradient))
    assert abs(np.linalg.norm(between)
               - np.linalg.norm(np.subtract(*truth.stations_m))) < 4 * sigma
    # predict: the calibrated model's distances at the measured readings, every station
    readings = np.stack([table[c] for c in READING_COLUMNS], axis=1)
    first = readings[table["station"] == 1]
    predicted = tmp_path / "pred.csv"
    assert main(["predict", "--model", str(out), "--readings",
                 str(readings_csv(tmp_path / "r.csv", first)), "--out",
                 str(predicted)]) == 0
    again = _read_ballbar_csv(predicted)
    assert len(again["d"]) == 2 * len(first)
    at_one = again["d"][again["station"] == 1]
    rms = np.sqrt(np.mean((at_one - table["d"][table["station"] == 1]) ** 2))
    assert rms < 3 * 2e-6 * s  # the noise level


def test_unsupported_options_are_refused_in_one_line(tmp_path, capsys):
    bar = _ballbar_file(tmp_path, gough_pin.reference_geometry())
    for command in (["plan", "--out", str(tmp_path / "p.json")],
                    ["calibrate", "--measurements", str(tmp_path / "m.csv"),
                     "--out", str(tmp_path / "c.urdf")]):
        for option in (["--device-frame", "known"], ["--targets-known"]):
            assert main([*command, "--device", "ballbar", "--targets", str(bar),
                         *option]) == 2
            err = capsys.readouterr().err.strip()
            assert len(err.splitlines()) == 1 and option[0] in err and "ballbar" in err
    assert main(["plan", "--device", "ballbar", "--out", str(tmp_path / "p.json")]) == 2
    assert "--device ballbar needs --targets" in capsys.readouterr().err
    assert not (tmp_path / "p.json").exists()


def test_bad_ballbar_files_are_refused_by_line(tmp_path, platform):
    device = scaled_ballbar(platform.geometry, 2)
    readings = platform.inverse_kinematics(random_feasible_poses(platform, 3, seed=2))
    path = tmp_path / "m.csv"
    rows = [",".join([*READING_COLUMNS, "station", "d"])] + [
        ",".join([*(repr(float(v)) for v in r), station, "0.5"])
        for r, station in zip(readings, ["1", "2", "3"])]
    path.write_text("\n".join(rows) + "\n")
    from gough_pin.errors import MeasurementError
    from gough_pin.io.csv_table import SI

    with pytest.raises(MeasurementError, match="line 4: station '3' is not a station"):
        device.read_rows(path, platform.geometry, SI)
    bad = tmp_path / "b.yaml"
    bad.write_text("device: ballbar\nplatform_ball: [0, 0]\nstations: [[0, 0, 0]]\n")
    with pytest.raises(MeasurementError, match="platform_ball"):
        BallbarDevice.from_cli(str(bad))


def test_cli_names_a_bad_distance_by_line_and_plots(tmp_path, capsys):
    """calibrate on a simulated ballbar CSV with 2 mm added to one distance: that line is
    named as the removed outlier, and --plot draws its residual (2 mm, in mm) and the Monte
    Carlo's figure is written by simulate --plot."""
    from gough_pin.calibration.device_figures import device_residuals_figure

    bar = _ballbar_file(tmp_path, gough_pin.reference_geometry())
    plan_file, measured = tmp_path / "plan.json", tmp_path / "m.csv"
    noise = ["--position-noise", "2e-6", "--reading-noise", "2e-6", "--distribution",
             "gaussian"]
    device = ["--device", "ballbar", "--targets", str(bar)]
    assert main(["plan", "-n", "30", *device, "--out", str(plan_file), *noise]) == 0
    assert main(["simulate", "--plan", str(plan_file), *device, "--trials", "2", *noise,
                 "--out", str(tmp_path / "r.json"), "--measurements-out", str(measured),
                 "--plot", str(tmp_path / "mc.png")]) == 0
    assert (tmp_path / "mc.png").read_bytes()[:4] == b"\x89PNG"
    text = measured.read_text().splitlines()
    line = 23  # 1-based file line (the header is line 1)
    cells = text[line - 1].split(",")
    cells[-1] = repr(float(cells[-1]) + 2e-3)
    text[line - 1] = ",".join(cells)
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(text) + "\n")
    capsys.readouterr()
    assert main(["calibrate", "--measurements", str(bad), *device, *noise, "--out",
                 str(tmp_path / "cal.urdf"), "--plot", str(tmp_path / "res.png")]) == 0
    printed = capsys.readouterr()
    assert f"outlier distances removed: line {line}" in printed.out
    assert (tmp_path / "res.png").read_bytes()[:4] == b"\x89PNG"
    # the figure's top panel: the bad record's bar is its 2 mm residual, in mm
    report = json.loads((tmp_path / "cal.report.json").read_text())
    residuals = np.array(report["certificate"]["residuals"]["values"])
    figure = device_residuals_figure(residuals, residuals / 2e-6, ["d"], ["m"],
                                     list(range(2, len(residuals) + 2)))
    heights = [patch.get_height() for patch in figure.axes[0].patches]
    assert figure.axes[0].get_ylabel() == "residual [mm]"
    assert heights[line - 2] == pytest.approx(2.0, abs=0.05)  # 2 mm + the model error there
    assert np.abs(np.delete(heights, line - 2)).max() < 0.01


def test_predict_round_trips_through_the_simulated_truth(tmp_path, platform):
    """The simulated truth written as a model (URDF + device file) predicts, at every station,
    the distance |P + R t - c_s| written out here from the true robot's pose and balls."""
    from gough_pin.kinematics.urdf import write_urdf
    from gough_pin.measurement.devices import write_device
    from gough_pin.measurement.instruments import read_device

    bar = _ballbar_file(tmp_path, platform.geometry)
    plan_file, measured = tmp_path / "plan.json", tmp_path / "m.csv"
    device = ["--device", "ballbar", "--targets", str(bar)]
    assert main(["plan", "-n", "24", *device, "--out", str(plan_file)]) == 0
    assert main(["simulate", "--plan", str(plan_file), *device, "--trials", "2",
                 "--out", str(tmp_path / "r.json"), "--measurements-out", str(measured)]) == 0
    truth_geometry = gough_pin.Geometry.from_yaml(tmp_path / "m.truth.yaml")
    truth_device = read_device(tmp_path / "m.truth.device.yaml")
    assert isinstance(truth_device, BallbarDevice)
    model = tmp_path / "truth.urdf"
    write_urdf(truth_geometry, model)
    write_device(truth_device, tmp_path / "truth.device.yaml")
    commanded = platform.inverse_kinematics(random_feasible_poses(platform, 7, seed=4))
    out = tmp_path / "pred.csv"
    assert main(["predict", "--model", str(model), "--readings",
                 str(readings_csv(tmp_path / "cmd.csv", commanded)), "--out", str(out)]) == 0
    table = _read_ballbar_csv(out)
    real = gough_pin.Platform.from_geometry(truth_geometry)
    reached = np.array([real.forward_kinematics(r) for r in commanded])
    for station in (1, 2):
        expected = _distance(reached, truth_device.platform_ball_m, truth_device.stations_m,
                             np.full(len(reached), station - 1))
        assert np.abs(table["d"][table["station"] == station] - expected).max() < 1e-9


def test_the_same_readings_at_another_station_count_as_another_record(platform):
    """Encoders that report the same readings when the plan is run again at the next station
    (noise-free readings): 20 poses x 2 stations are 40 distinct records for the 39
    gauge-free unknowns, accepted; counted by readings alone they would be 20, refused."""
    from gough_pin.cli.devices import check_device_data
    from gough_pin.errors import IdentifiabilityError

    g = platform.geometry
    device = scaled_ballbar(g, 2)
    poses = random_feasible_poses(platform, 20, seed=6)
    index, labels = device.experiment_labels(len(poses))
    bound = device.with_row_labels(labels)
    rng = np.random.default_rng(0)
    truth = perturbed_truth(g, bound, 5e-4, rng)
    noise = NoiseModel(position_m=2e-6, reading_m=0.0, distribution="gaussian")
    readings, measured = simulate_measurements(truth, platform.inverse_kinematics(poses)[index],
                                               poses[index], noise, rng)
    assert np.array_equal(readings[0], readings[1])  # the same pose at stations 1 and 2
    fit = forward_identify(g, bound, readings, measured,
                           NoiseModel(position_m=2e-6, reading_m=1e-9,
                                      distribution="gaussian"),
                           platform_jacobian="closed-form")
    check_device_data(fit, readings, platform, False, "m.csv", labels=labels)
    with pytest.raises(IdentifiabilityError, match="20 distinct pose"):
        check_device_data(fit, readings, platform, False, "m.csv")


def test_an_operator_sheet_is_refused_for_a_ballbar(tmp_path, capsys, platform):
    """A measurement file with the operator sheet's kind column (drift checks): one line, exit
    2, nothing written (a ballbar experiment is the plan at every station)."""
    bar = _ballbar_file(tmp_path, platform.geometry)
    readings = platform.inverse_kinematics(random_feasible_poses(platform, 40, seed=2))
    path = tmp_path / "m.csv"
    path.write_text("\n".join([",".join(["kind", *READING_COLUMNS, "station", "d"])] + [
        ",".join(["drift" if k in (0, 39) else "measure", *(repr(float(v)) for v in r), "1",
                  "0.5"]) for k, r in enumerate(readings)]) + "\n")
    out = tmp_path / "c.urdf"
    assert main(["calibrate", "--device", "ballbar", "--targets", str(bar), "--measurements",
                 str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "operator sheets" in err[0] and "ballbar" in err[0]
    assert not out.exists()


@pytest.mark.parametrize("kind", ["ballbar", "points"])
def test_planning_covariance_is_the_fits_covariance(platform, kind):
    """The covariance the planner and `accuracy` predict from the device's information
    factors (device_covariance) equals the covariance the forward fit reports (LM, its own
    Jacobian, whitening and prior) on perfect data at the drawing, for any instrument."""
    from gough_pin.design.device_information import DeviceRows, device_covariance, device_model
    from gough_pin.measurement.devices import PointsDevice

    g = platform.geometry
    device = scaled_ballbar(g, 2) if kind == "ballbar" else PointsDevice(
        np.array([[0.2, 0.0, 0.03], [-0.1, 0.17, 0.03]]) * g.length_scale_m
        / gough_pin.reference_geometry().length_scale_m)
    noise = NoiseModel(position_m=5e-6, reading_m=3e-6, distribution="gaussian")
    poses = random_feasible_poses(platform, 30, seed=9)
    predicted = device_covariance(DeviceRows(device_model(g, device), noise), poses)
    index, labels = device.experiment_labels(len(poses))
    bound = device.with_row_labels(labels)
    readings = platform.inverse_kinematics(poses)[index]
    fit = forward_identify(g, bound, readings, bound.measure(poses[index]), noise,
                           platform_jacobian="closed-form")
    assert fit.iterations <= 2  # perfect data: the fit stays at the drawing
    geometry = slice(0, 42)
    assert np.allclose(fit.covariance[geometry, geometry], predicted[geometry, geometry],
                       rtol=1e-6, atol=1e-9 * np.abs(predicted).max())


def test_accuracy_with_a_ballbar(tmp_path, capsys):
    """`accuracy --device ballbar`: its forward-method plans; the predicted std falls with N
    (distinct poses), and an N too small for the ballbar's unknowns is one line, exit 2."""
    bar = _ballbar_file(tmp_path, gough_pin.reference_geometry())
    out = tmp_path / "acc.json"
    device = ["--device", "ballbar", "--targets", str(bar)]
    assert main(["accuracy", "--counts", "24:40:8", *device, "--out", str(out)]) == 0
    curve = json.loads(out.read_text())["distinct"]
    stds = [row["mean_parameter_std_m"] for row in curve]
    assert [row["n_poses"] for row in curve] == [24, 32, 40]
    assert stds[0] > stds[1] > stds[2] > 0
    capsys.readouterr()
    assert main(["accuracy", "--counts", "8:8:1", *device, "--out",
                 str(tmp_path / "small.json")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "plan at least 20 poses" in err[0]


def test_command_with_a_ballbar_calibrated_model_and_the_units_refusal(tmp_path, capsys):
    """`command --model` of a ballbar calibration (another hexapod): the readings are the
    calibrated geometry's leg lengths |P + R b_i - a_i| - offset_i, written out here; the
    model's report has no pose covariance, said in the note; --correction (the inverse
    method's nominal) is one line, exit 2.  And the measurements read in the wrong units
    (--units mm on metres) end as the poor-fit diagnosis naming the units, one line, nothing
    written (no iterate's infeasible geometry leaks out as an error)."""
    name = "telescope"
    geometry = HEXAPODS[name]()
    urdf = ["--urdf", str(geometry_file(name))]
    bar = _ballbar_file(tmp_path, geometry)
    device = ["--device", "ballbar", "--targets", str(bar)]
    plan_file, measured = tmp_path / "plan.json", tmp_path / "m.csv"
    assert main(["plan", *urdf, "-n", "26", *device, "--out", str(plan_file)]) == 0
    assert main(["simulate", *urdf, "--plan", str(plan_file), *device, "--trials", "2",
                 "--out", str(tmp_path / "r.json"), "--measurements-out", str(measured)]) == 0
    model = tmp_path / "cal.urdf"
    assert main(["calibrate", *urdf, "--measurements", str(measured), *device, "--out",
                 str(model)]) == 0
    fitted = gough_pin.Geometry.from_yaml(tmp_path / "cal.yaml")
    poses = random_feasible_poses(gough_pin.Platform.from_geometry(fitted), 5, seed=3)
    poses_csv = tmp_path / "poses.csv"
    poses_csv.write_text("x,y,z,q1,q2,q3\n" + "\n".join(
        ",".join(repr(float(v)) for v in p) for p in poses) + "\n")
    capsys.readouterr()
    out = tmp_path / "cmd.csv"
    assert main(["command", "--model", str(model), "--poses", str(poses_csv), "--out",
                 str(out)]) == 0
    assert ("no predicted pose accuracy (the base and platform frames of this ballbar "
            "calibration are free" in capsys.readouterr().out)
    text = [line.split(",") for line in out.read_text().splitlines()]
    columns = text[0]
    values = np.array([[float(v) for v in row] for row in text[1:]])
    readings = values[:, [columns.index(c) for c in READING_COLUMNS]]
    rot = rotation_matrices(poses[:, 3:])
    expected = np.array([[np.linalg.norm(p[:3] + r @ fitted.platform_anchors[i]
                                         - fitted.base_anchors[i]) - fitted.leg_offsets[i]
                          for i in range(6)] for p, r in zip(poses, rot)])
    assert np.abs(readings - expected).max() < 1e-9 * geometry.length_scale_m
    assert main(["command", "--model", str(model), "--poses", str(poses_csv), "--correction",
                 "--out", str(tmp_path / "c2.csv")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--correction" in err[0]
    wrong = tmp_path / "wrong.urdf"
    assert main(["calibrate", *urdf, "--measurements", str(measured), *device, "--units",
                 "mm,deg", "--out", str(wrong)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "wrong units" in err[0] and "<geometry>" not in err[0], err
    assert not wrong.exists()


def test_the_plan_summary_counts_the_ballbars_unknowns(tmp_path, capsys):
    """`plan --device ballbar`: the continuous-workspace line gives the optimum's maximum
    variance as the gauge-free unknowns 42 + 3 S + 3 - 12 (not the 42 of the pose
    instrument), and does not suggest --prove-bound (refused for a device)."""
    geometry = HEXAPODS["telescope"]()
    bar = _ballbar_file(tmp_path, geometry, stations=2)
    assert main(["plan", "--urdf", str(geometry_file("telescope")), "-n", "24", "--device",
                 "ballbar", "--targets", str(bar), "--candidates", "random:60",
                 "--out", str(tmp_path / "p.json")]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if "continuous" in x)
    assert f"({42 + 3 * 2 + 3 - 12} at the optimum)" in line and "--prove-bound" not in line
    assert main(["plan", "--urdf", str(geometry_file("telescope")), "-n", "24", "--device",
                 "ballbar", "--targets", str(bar), "--candidates", "random:60",
                 "--prove-bound", "1", "--out", str(tmp_path / "q.json")]) == 2
