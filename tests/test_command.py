"""Commanding the calibrated machine: checked readings, the operator's sheet with drift checks,
and the round trip truth -> sheet -> measurements -> calibrate -> command -> truth's FK."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

import gough_pin
from gough_pin.calibration.command import command_table, pose_errors, predicted_pose_std
from gough_pin.cli import main
from gough_pin.design.candidates import corner_poses
from gough_pin.errors import InfeasibleCommandError
from gough_pin.kinematics import closed_form
from gough_pin.kinematics.geometry import Geometry
from gough_pin.kinematics.workspace_sampling import random_feasible_poses
from gough_pin.measurement.measurements import read_measurement_rows, read_readings_csv
from gough_pin.measurement.sheet import DRIFT, MEASURE, read_sheet
from tests.hexapods import geometry_file

#: (platform file or None for the bundled one, length scale factor of the noise/perturbation)
PLATFORMS = {"bundled": (None, 1.0), "scaled_0.01": (geometry_file("scaled_0.01"), 0.01),
             "telescope": (geometry_file("telescope"), 0.2)}


def _platform_args(path) -> list[str]:
    return [] if path is None else ["--urdf", str(path)]


def _noise_args(scale: float) -> list[str]:
    return ["--position-noise", str(1e-5 * scale), "--reading-noise", str(1e-5 * scale)]


def test_command_readings_refuses_out_of_stroke_naming_pose_and_leg(platform):
    home = platform.geometry.home_pose
    np.testing.assert_allclose(platform.command_readings(home), platform.inverse_kinematics(home))
    far = home + np.array([0.0, 0.0, 10 * platform.geometry.stroke_m, 0, 0, 0])
    raw = platform.inverse_kinematics(far)  # the raw IK answers, out of stroke
    assert (raw > platform.geometry.reading_range[1]).all()
    with pytest.raises(InfeasibleCommandError, match=r"pose row 1 .*leg 1 reading .* out of "
                       r"range") as caught:
        platform.command_readings(np.stack([home, far]))
    assert caught.value.rows == (1,)
    np.testing.assert_allclose(platform.command_readings(far, check=False), raw)


def test_command_table_matches_feasibility_and_drawing(platform):
    poses = random_feasible_poses(platform, 20, seed=3)
    poses[4, 2] += 5 * platform.geometry.stroke_m  # out of stroke
    truth = platform.geometry.with_parameters(platform.geometry.parameter_vector() + 1e-3)
    calibrated = gough_pin.Platform.from_geometry(truth)
    table = command_table(calibrated, poses, drawing=platform.geometry)
    np.testing.assert_array_equal(table.feasible, calibrated.is_feasible(poses))
    assert 4 in table.refused and table.violations[4]
    # correction: calibrated minus drawing readings, leg by leg, from the closed form
    g = platform.geometry
    drawing = closed_form.readings(poses, g.base_anchors, g.platform_anchors, g.leg_offsets)
    np.testing.assert_allclose(table.correction_m, table.readings - drawing, atol=1e-15)


def _write_desired(path, poses: np.ndarray, quaternion: bool = False) -> None:
    """Desired poses in mm and degrees (or a quaternion), ';'-separated, with comments."""
    from scipy.spatial.transform import Rotation

    lines = ["# desired poses from the customer", "# mm and deg"]
    if quaternion:
        lines.append("X [mm];Y [mm];Z [mm];qx;qy;qz;qw")
        quats = Rotation.from_euler("xyz", poses[:, 3:]).as_quat()  # scalar last
        lines += [";".join(repr(float(v)) for v in (*(p[:3] * 1e3), *q))
                  for p, q in zip(poses, quats)]
    else:
        lines.append("X;Y;Z;Q1;Q2;Q3")
        lines += [";".join(repr(float(v)) for v in (*(p[:3] * 1e3), *np.degrees(p[3:])))
                  for p in poses]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


@pytest.mark.parametrize("name", list(PLATFORMS))
def test_round_trip_truth_sheet_calibrate_command(tmp_path, capsys, name):
    """The issue's Done-when: the truth's forward kinematics at the commanded readings lies
    within k = 3 of the predicted accuracy of every desired pose; the drawing's readings do
    not (the test can fail)."""
    platform_file, scale = PLATFORMS[name]
    where = _platform_args(platform_file)
    noise = _noise_args(scale)
    perturbation = 5e-3 * scale
    plan, sheet = tmp_path / "plan.json", tmp_path / "sheet.csv"
    assert main(["plan", *where, "-n", "20", "--out", str(plan), "--sheet", str(sheet)]) == 0
    read = read_sheet(sheet)
    assert read.kinds.count(DRIFT) == 3 and read.kinds.count(MEASURE) == 20
    assert read.kinds[0] == read.kinds[11] == read.kinds[-1] == DRIFT
    measured = tmp_path / "m.csv"
    assert main(["simulate", *where, "--plan", str(plan), "--sheet", str(sheet), "--trials", "2",
                 "--perturbation", str(perturbation), *noise, "--out", str(tmp_path / "s.json"),
                 "--measurements-out", str(measured)]) == 0
    rows = read_measurement_rows(measured)
    assert rows.text["kind"] == list(read.kinds)
    cal = tmp_path / "cal.urdf"
    assert main(["calibrate", *where, "--measurements", str(measured), "--out", str(cal),
                 *noise, "--prior-std", str(perturbation / np.sqrt(3))]) == 0
    out = capsys.readouterr().out
    assert "no drift beyond the noise" in out
    report = json.loads((tmp_path / "cal.report.json").read_text())
    assert report["drift_check"]["lines"] == [2, 13, 24]
    calibrated = gough_pin.load_platform(cal)
    # the adversarial part: the stroke-end corners, where the errors are largest, and 200
    # random workspace poses
    desired = np.vstack([corner_poses(calibrated).poses,
                         random_feasible_poses(calibrated, 200, seed=11)])
    desired_csv = tmp_path / "desired.csv"
    _write_desired(desired_csv, desired, quaternion=name == "telescope")
    readings_csv = tmp_path / "readings.csv"
    assert main(["command", "--model", str(cal), "--poses", str(desired_csv), "--out",
                 str(readings_csv), "--units", "mm,deg", "--correction"]) == 0
    commanded = read_readings_csv(readings_csv)  # header L1_mm..: read back in metres
    header = readings_csv.read_text().splitlines()[0].split(",")
    assert header[:2] == ["line", "x_mm"] and "dL6_mm" in header and "angle_std_deg" in header
    columns = np.loadtxt(readings_csv, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(columns[:, 0], np.arange(4, 4 + len(desired)))  # file lines
    position_std = columns[:, header.index("position_std_mm")] * 1e-3
    angle_std = np.radians(columns[:, header.index("angle_std_deg")])
    np.testing.assert_allclose(commanded, calibrated.inverse_kinematics(desired), rtol=0,
                               atol=1e-12 * calibrated.length_scale_m)
    truth = Geometry.from_yaml(tmp_path / "m.truth.yaml")

    def truth_errors(readings: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        reached, residual = closed_form.forward_kinematics_many(
            truth.parameter_vector()[None], readings, desired, truth.length_scale_m)
        assert (residual < 1e-9 * truth.length_scale_m).all()
        return pose_errors(reached[0], desired)

    position, angle = truth_errors(commanded)
    print(f"{name}: max |error| / predicted RMS over {len(desired)} poses: position "
          f"{(position / position_std).max():.2f}, angle {(angle / angle_std).max():.2f}")
    assert (position <= 3 * position_std).all(), (position / position_std).max()
    assert (angle <= 3 * angle_std).all(), (angle / angle_std).max()
    assert np.median(position / position_std) > 0.05  # the bound is not vacuous
    # the drawing's readings miss the bound: the check above can fail
    position_drawing, _ = truth_errors(gough_pin.load_platform(
        platform_file).inverse_kinematics(desired))
    assert np.mean(position_drawing > 3 * position_std) > 0.9
    # the std columns are the covariance's first-order prediction; check it against a Monte
    # Carlo of robots drawn from the posterior N(p_hat, C), reached by nonlinear Newton
    covariance = np.array(report["covariance_m2"])
    ref_position, ref_angle = predicted_pose_std(calibrated, desired, covariance)
    np.testing.assert_allclose(position_std, ref_position, rtol=1e-9)
    np.testing.assert_allclose(angle_std, ref_angle, rtol=1e-9)
    rng = np.random.default_rng(0)
    robots = rng.multivariate_normal(calibrated.geometry.parameter_vector(), covariance, 400)
    reached, _ = closed_form.forward_kinematics_many(robots, commanded[:10], desired[:10],
                                                     truth.length_scale_m)
    sampled = np.array([pose_errors(r, desired[:10]) for r in reached])  # (400, 2, 10)
    rms = np.sqrt((sampled**2).mean(axis=0))
    np.testing.assert_allclose(rms[0], position_std[:10], rtol=0.15)
    np.testing.assert_allclose(rms[1], angle_std[:10], rtol=0.15)


def test_command_refuses_infeasible_rows_by_line(tmp_path, capsys, platform):
    poses = random_feasible_poses(platform, 6, seed=5)
    poses[2, 2] += 3 * platform.geometry.stroke_m
    poses[4, 0] += 10 * platform.length_scale_m
    desired = tmp_path / "desired.csv"
    _write_desired(desired, poses)
    out = tmp_path / "r.csv"
    assert main(["command", "--model", str(platform.source), "--poses", str(desired),
                 "--out", str(out), "--units", "mm,deg"]) == 2
    error = capsys.readouterr().err
    assert "2 of 6 desired pose(s) cannot be commanded" in error
    assert "line 6:" in error and "line 8:" in error and "nothing written" in error
    assert len(error.strip().splitlines()) == 1 and not out.exists()
    assert main(["command", "--model", str(platform.source), "--poses", str(desired),
                 "--out", str(out), "--units", "mm,deg", "--skip-infeasible"]) == 0
    assert "line 6:" in capsys.readouterr().err
    lines = np.loadtxt(out, delimiter=",", skiprows=1)[:, 0]
    np.testing.assert_array_equal(lines, [4, 5, 7, 9])
    # a correction needs a report (the bundled model has none) or a drawing
    assert main(["command", "--model", str(platform.source), "--poses", str(desired),
                 "--out", str(out), "--units", "mm,deg", "--correction"]) == 2
    assert "--correction needs the model's calibration report" in capsys.readouterr().err


def test_calibrate_warns_of_drift_with_its_size(tmp_path, capsys):
    plan, sheet = tmp_path / "plan.json", tmp_path / "sheet.csv"
    assert main(["plan", "-n", "16", "--out", str(plan), "--sheet", str(sheet)]) == 0
    measured = tmp_path / "m.csv"
    assert main(["simulate", "--plan", str(plan), "--sheet", str(sheet), "--trials", "2",
                 "--drift", "2e-4", "--out", str(tmp_path / "s.json"),
                 "--measurements-out", str(measured)]) == 0
    capsys.readouterr()
    # the drifting run fits poorly: the refusal says the repeats drifted, and by how much
    assert main(["calibrate", "--measurements", str(measured), "--out",
                 str(tmp_path / "c.urdf")]) == 2
    error = capsys.readouterr().err
    assert "the fit is implausible" in error and "drift beyond the noise" in error
    assert len(error.strip().splitlines()) == 1 and not (tmp_path / "c.urdf").exists()
    assert main(["calibrate", "--measurements", str(measured), "--out",
                 str(tmp_path / "c.urdf"), "--accept-poor-fit"]) == 0
    error = capsys.readouterr().err
    assert "warning: drift check, reference pose line 2 repeated at line 11" in error
    assert "drift beyond the noise" in error
    report = json.loads((tmp_path / "c.report.json").read_text())
    drift = report["drift_check"]
    assert drift["drifted"] and drift["z"][-1] > drift["z"][0] > 0
    # the legs grew 2e-4 m by the end: the reference pose moved by about that much
    assert 0.5e-4 < drift["position_m"][-1] < 4e-4


def test_sheet_options_refused_without_their_partners(tmp_path, capsys):
    plan = tmp_path / "plan.json"
    poses = random_feasible_poses(gough_pin.load_platform(), 8, seed=1)
    plan.write_text(json.dumps({"poses": poses.tolist()}))
    base = ["simulate", "--plan", str(plan), "--trials", "2", "--out", str(tmp_path / "s.json")]
    assert main([*base, "--drift", "1e-4"]) == 2
    assert "--drift simulates drift over an operator's sheet: give --sheet" in \
        capsys.readouterr().err
    assert main([*base, "--sheet", str(tmp_path / "sheet.csv")]) == 2
    assert "give --measurements-out" in capsys.readouterr().err
    bad = tmp_path / "bad.csv"
    bad.write_text("kind,x,y,z,q1,q2,q3,L1,L2,L3,L4,L5,L6\nrepeat" + ",0" * 12 + "\n")
    assert main([*base, "--sheet", str(bad), "--measurements-out", str(tmp_path / "m.csv")]) == 2
    assert "line 2 column 'kind': 'repeat' is not one of measure, drift" in \
        capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.csv", "plan.json"]


def test_fitted_rows_use_the_first_drift_row_once():
    from gough_pin.measurement.sheet import fitted_rows

    kinds = (DRIFT, MEASURE, MEASURE, DRIFT, MEASURE, DRIFT)
    np.testing.assert_array_equal(fitted_rows(kinds, 6), [0, 1, 2, 4])
    np.testing.assert_array_equal(fitted_rows(None, 4), [0, 1, 2, 3])


def test_points_device_runs_the_sheet_with_drift_rows(tmp_path, capsys):
    """The sheet and its drift check work for a tracker (points device) too."""
    import yaml

    g = gough_pin.reference_geometry()
    radius = 0.8 * float(np.linalg.norm(g.platform_anchors[:, :2], axis=1).max())
    targets = tmp_path / "targets.yaml"
    targets.write_text(yaml.safe_dump({"targets": [
        [float(radius * np.cos(a)), float(radius * np.sin(a)), 0.05 * g.length_scale_m]
        for a in np.radians([0.0, 120.0, 240.0])]}))
    device = ["--device", "points", "--targets", str(targets)]
    plan, sheet, measured = tmp_path / "plan.json", tmp_path / "sheet.csv", tmp_path / "m.csv"
    assert main(["plan", "-n", "24", *device, "--out", str(plan), "--sheet", str(sheet)]) == 0
    assert main(["simulate", "--plan", str(plan), *device, "--sheet", str(sheet), "--trials",
                 "2", "--perturbation", "1e-3", "--out", str(tmp_path / "s.json"),
                 "--measurements-out", str(measured)]) == 0
    header = measured.read_text().splitlines()[0]
    assert header.startswith("kind,L1") and "p3z" in header
    assert main(["calibrate", *device, "--measurements", str(measured), "--out",
                 str(tmp_path / "c.urdf")]) == 0
    out = capsys.readouterr().out
    assert "drift check, reference pose line 2 repeated at line 15" in out
    assert "no drift beyond the noise" in out
    report = json.loads((tmp_path / "c.report.json").read_text())
    assert report["drift_check"]["lines"] == [2, 15, 28] and not report["drift_check"]["drifted"]
    drifting = tmp_path / "m2.csv"
    assert main(["simulate", "--plan", str(plan), *device, "--sheet", str(sheet), "--drift",
                 "2e-4", "--trials", "2", "--perturbation", "1e-3", "--out",
                 str(tmp_path / "s.json"), "--measurements-out", str(drifting)]) == 0
    capsys.readouterr()
    assert main(["calibrate", *device, "--measurements", str(drifting), "--out",
                 str(tmp_path / "d.urdf"), "--accept-poor-fit"]) == 0
    error = capsys.readouterr().err
    assert "warning: drift check, reference pose line 2 repeated at line 15" in error
    drift = json.loads((tmp_path / "d.report.json").read_text())["drift_check"]
    assert drift["drifted"] and 0.5e-4 < drift["position_m"][-1] < 4e-4


def test_calibrate_names_file_lines_with_comments_and_drift_rows(tmp_path, capsys):
    """Outliers are named by the file's own line, past comment lines and left-out repeats."""
    plan, sheet = tmp_path / "plan.json", tmp_path / "sheet.csv"
    assert main(["plan", "-n", "20", "--out", str(plan), "--sheet", str(sheet)]) == 0
    measured = tmp_path / "m.csv"
    assert main(["simulate", "--plan", str(plan), "--sheet", str(sheet), "--trials", "2",
                 "--out", str(tmp_path / "s.json"), "--measurements-out", str(measured)]) == 0
    lines = measured.read_text().splitlines()
    # row 15 of the data (a measure row after the middle drift row): leg 4 off by 40 noise
    cells = lines[15].split(",")
    assert cells[0] == MEASURE
    cells[10] = repr(float(cells[10]) + 4e-4)
    lines[15] = ",".join(cells)
    edited = ["# run of 2026-12-15", lines[0], "# operator: B.", *lines[1:]]
    path = tmp_path / "commented.csv"
    path.write_text("\n".join(edited) + "\n")
    capsys.readouterr()
    assert main(["calibrate", "--measurements", str(path), "--out", str(tmp_path / "c.urdf"),
                 "--accept-poor-fit"]) == 0
    error = capsys.readouterr().err
    # the whole pose is removed (group test), named by its line in the edited file
    assert re.search(r"pose\(s\) removed as outliers[^\n]*: line 18\n", error), error
    report = json.loads((tmp_path / "c.report.json").read_text())
    assert report["validation"]["dropped_outliers"] == [{"row": 13, "line": 18}]
    assert report["certificate"]["residuals"]["lines"][13] == 18
    assert report["drift_check"]["lines"] == [4, 15, 26]


def test_command_names_each_kind_of_violation(tmp_path, capsys):
    """Stroke, cone and pose-limit refusals each named on the pose's line; collisions too."""
    import dataclasses

    base = gough_pin.reference_geometry()
    limits = np.full((6, 2), [-np.inf, np.inf])
    limits[2] = [-1e-3, 1e-3]  # the controller allows z within 1 mm of home
    g = dataclasses.replace(base, pose_limits=limits, joint_limits_rad=np.radians([10.0, 10.0]))
    model = tmp_path / "limited.yaml"
    g.to_yaml(model)
    platform = gough_pin.load_platform(model)
    home = g.home_pose
    rng = np.random.default_rng(0)
    trial = home + rng.uniform(-1, 1, (4000, 6)) * np.array([0.05, 0.05, 5e-4, 0.6, 0.6, 3.0])
    report = platform.feasibility(trial)
    # on this design legs only touch beyond the stroke and the cones: the clash is then one
    # violation among several, all of them listed by the API
    clash = np.flatnonzero(report.clearance_margin_m.min(axis=1) < 0)[0]
    table = command_table(platform, trial[clash:clash + 1])
    assert any("closer than the leg diameter" in v for v in table.violations[0])
    cone = trial[np.flatnonzero(((report.base_cone_margin_rad.min(axis=1) < 0)
                                 | (report.platform_cone_margin_rad.min(axis=1) < 0))
                                & (report.reading_margin_m.min(axis=1) >= 0))[0]]
    poses = np.stack([home, home + [0, 0, 2e-3, 0, 0, 0], cone, home + [0, 0, 0.5, 0, 0, 0]])
    desired = tmp_path / "desired.csv"
    desired.write_text("x,y,z,q1,q2,q3\n" + "\n".join(",".join(repr(float(v)) for v in p)
                                                      for p in poses) + "\n")
    assert main(["command", "--model", str(model), "--poses", str(desired), "--out",
                 str(tmp_path / "r.csv")]) == 2
    error = capsys.readouterr().err
    assert "3 of 4 desired pose(s) cannot be commanded" in error
    assert "line 3: z is 0.001 m beyond the controller's pose limit" in error
    assert re.search(r"line 4: leg \d (base|platform) joint exceeds its cone", error)
    assert re.search(r"line 5: leg 1 reading [^;]* is out of range", error)


@pytest.mark.parametrize("distribution", ["uniform", "gaussian"])
def test_drift_check_false_alarms_and_power(distribution):
    """Noise alone: with uniform noise never beyond 2.45 sigma (so never flagged), with
    Gaussian noise flagged at the rate 4 sigma gives (12 coordinates x 2 repeats); a drift of
    10 sigma of a difference in one coordinate is always flagged."""
    from scipy.stats import norm

    from gough_pin.measurement.sheet import drift_check
    from gough_pin.measurement.simulation import NoiseModel

    noise = NoiseModel(distribution=distribution)
    rng = np.random.default_rng(3)
    kinds = (DRIFT, MEASURE, DRIFT, MEASURE, DRIFT)
    lines = np.arange(2, 7)
    variances = noise.variances()
    sigma = np.sqrt(2 * np.concatenate([variances[:6], np.full(6, variances[6])]))
    trials, flagged, largest, caught = 1500, 0, 0.0, 0
    for _ in range(trials):
        pose = np.concatenate([rng.uniform(-0.1, 0.1, 3), rng.uniform(-0.2, 0.2, 3)])
        poses = pose + np.concatenate([noise.sample(rng, (5, 3), noise.position_m),
                                       noise.sample(rng, (5, 3), noise.angle_rad)], axis=1)
        readings = 0.1 + noise.sample(rng, (5, 6), noise.reading_m)
        check = drift_check(poses, readings, kinds, lines, noise)
        flagged += check.drifted
        largest = max(largest, float(check.z.max()))
        moved = poses.copy()
        moved[4, 0] += 10 * sigma[0]  # the last repeat moved by 10 sigma in x
        caught += drift_check(moved, readings, kinds, lines, noise).drifted
    assert caught == trials
    if distribution == "uniform":
        assert flagged == 0 and largest <= 2 * np.sqrt(3) / np.sqrt(2)
    else:
        rate = 1 - (1 - 2 * norm.sf(4.0)) ** 24  # upper bound: the coordinates independent
        assert flagged <= 5 * rate * trials + 3
