"""`command --against DRAWING` on a model whose frames the calibration did not fix (a ballbar:
both ball centres unknown, so the base-side and platform-side rigid motions are a 12-dim
gauge): the correction is the calibrated geometry against the drawing after moving the free
frames onto the drawing's (gough_pin/calibration/command.py), so a rig that differs from the
drawing by rigid motions only reports ~0, and a real geometric error is reported as itself."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest
import yaml
from hexapods import ANY_HEXAPODS, HEXAPODS, geometry_file
from scipy.optimize import least_squares

import gough_pin
from gough_pin.calibration.command import align_to_drawing, correction, correction_std
from gough_pin.calibration.device_experiments import simulate_measurements
from gough_pin.cli import main
from gough_pin.cli.command import _geometry_covariance
from gough_pin.kinematics import closed_form
from gough_pin.kinematics.workspace_sampling import random_feasible_poses
from gough_pin.measurement.ballbar import BallbarDevice
from gough_pin.measurement.device_truth import DeviceTruth
from gough_pin.measurement.simulation import NoiseModel
from gough_pin.units import format_length

SHAPES = {"bundled": None, "small_instrument": "small_instrument"}


def _geometry(shape):
    return (gough_pin.reference_geometry() if SHAPES[shape] is None
            else {**HEXAPODS, **ANY_HEXAPODS}[SHAPES[shape]]())


def _ballbar(geometry, stations=3):
    """Table balls around the base, a platform ball off centre, scaled to the platform (as in
    test_ballbar.py; the small instrument's platform sits far off its frame origin)."""
    scale = geometry.length_scale_m
    base_radius = float(np.linalg.norm(geometry.base_anchors[:, :2]
                                       - geometry.base_anchors[:, :2].mean(axis=0),
                                       axis=1).mean())
    centre = geometry.base_anchors.mean(axis=0)
    angles = np.radians([20.0, 150.0, 260.0])[:stations]
    table = [centre + [0.5 * base_radius * np.cos(a), 0.5 * base_radius * np.sin(a),
                       0.05 * scale] for a in angles]
    ball = geometry.platform_anchors.mean(axis=0) + np.array([0.1, -0.05, 0.08]) * scale
    return BallbarDevice(ball, np.array(table))


def _moved(geometry, base_twist, platform_twist, leg_error_m=0.0):
    """The drawing's 42 parameters with the base anchors moved by exp(base_twist), the
    platform anchors by exp(platform_twist), and leg 1's offset changed by leg_error_m."""
    per_leg = geometry.parameter_vector().reshape(6, 7).copy()
    for columns, twist in ((slice(0, 3), base_twist), (slice(3, 6), platform_twist)):
        motion = pin.exp6(np.asarray(twist, dtype=float))
        per_leg[:, columns] = per_leg[:, columns] @ motion.rotation.T + motion.translation
    per_leg[0, 6] += leg_error_m
    return per_leg.reshape(-1)


def _twists(scale, rng):
    """A base and a platform rigid motion of up to 3 mm (scaled) and 3 mrad per axis: the
    hexapod bolted to the table and the tool to the platform off their drawn places (the
    balls, placed on the table and the tool, then sit off the drawing's places relative to
    the anchors by a few prior std)."""
    return tuple(np.concatenate([rng.uniform(-3e-3, 3e-3, 3) * scale,
                                 rng.uniform(-3e-3, 3e-3, 3)]) for _ in range(2))


@pytest.mark.parametrize("shape", list(SHAPES))
def test_the_alignment_is_the_least_squares_rigid_fit_and_gauge_invariant(shape):
    """align_to_drawing against a brute-force least-squares fit of the 12 motion parameters
    (scipy, from zero), and correction() the same for every point of the gauge orbit."""
    g = _geometry(shape)
    scale = g.length_scale_m
    rng = np.random.default_rng(4)
    calibrated = _moved(g, *_twists(scale, rng)) + rng.normal(0, 1e-4 * scale, 42)
    aligned, alignment = align_to_drawing(calibrated, g, ("base", "platform"))
    per_leg = calibrated.reshape(6, 7)

    def misfit(x):
        return np.concatenate([
            ((per_leg[:, 0:3] @ pin.exp6(x[:6]).rotation.T + pin.exp6(x[:6]).translation)
             - g.base_anchors).ravel(),
            ((per_leg[:, 3:6] @ pin.exp6(x[6:]).rotation.T + pin.exp6(x[6:]).translation)
             - g.platform_anchors).ravel()])

    brute = least_squares(misfit, np.zeros(12), xtol=1e-15, ftol=1e-15, gtol=1e-15)
    best = misfit(brute.x)
    mine = np.concatenate([(aligned.reshape(6, 7)[:, 0:3] - g.base_anchors).ravel(),
                           (aligned.reshape(6, 7)[:, 3:6] - g.platform_anchors).ravel()])
    assert abs(np.linalg.norm(mine) - np.linalg.norm(best)) < 1e-9 * scale
    np.testing.assert_allclose(mine, best, atol=1e-8 * scale)
    assert alignment.size("base")[1] > 1e-3 and alignment.size("platform")[1] > 1e-3
    poses = random_feasible_poses(gough_pin.Platform.from_geometry(g), 12, seed=2)
    reference = correction(calibrated, g, poses, ("base", "platform"))
    for seed in range(3):
        twist_base, twist_platform = _twists(scale, np.random.default_rng(10 + seed))
        per = calibrated.reshape(6, 7).copy()
        for columns, twist in ((slice(0, 3), twist_base), (slice(3, 6), twist_platform)):
            motion = pin.exp6(twist)
            per[:, columns] = per[:, columns] @ motion.rotation.T + motion.translation
        np.testing.assert_allclose(correction(per.reshape(-1), g, poses, ("base", "platform")),
                                   reference, atol=1e-11 * scale)
        # without the alignment the same rig reads as a correction of millimetres
        raw = correction(per.reshape(-1), g, poses)
        assert np.abs(raw).max() > 20 * np.abs(reference).max()
    # a side left fixed is not moved: only the platform frame free
    only_platform, motions = align_to_drawing(calibrated, g, ("platform",))
    np.testing.assert_array_equal(only_platform.reshape(6, 7)[:, 0:3], per_leg[:, 0:3])
    assert motions.size("base") == (0.0, 0.0)


def test_the_corrections_std_matches_its_spread_over_simulated_fits():
    """correction_std's linear propagation against the spread of correction() over draws of
    the parameters from the same covariance (a Gaussian cloud, 400 draws): the empirical std
    of every (pose, leg) within 15 % of the predicted one."""
    g = gough_pin.reference_geometry()
    scale = g.length_scale_m
    rng = np.random.default_rng(7)
    center = _moved(g, *_twists(scale, rng))
    factor = rng.normal(0, 3e-5 * scale, (42, 42)) / np.sqrt(42)
    covariance = factor @ factor.T
    poses = random_feasible_poses(gough_pin.Platform.from_geometry(g), 4, seed=5)
    predicted = correction_std(center, g, poses, ("base", "platform"), covariance)
    draws = rng.multivariate_normal(center, covariance, 400)
    spread = np.std([correction(d, g, poses, ("base", "platform")) for d in draws], axis=0)
    np.testing.assert_allclose(spread, predicted, rtol=0.15)


def _cli_ballbar_rig(tmp_path, shape, leg_error_scales, seed=3):
    """Simulate a ballbar experiment (3 stations, 60 random poses, 0.5 um x scale noise) on a
    rig = the drawing moved rigidly (+ leg 1's offset error) and calibrate it with the CLI.
    Returns the drawing, 15 desired poses feasible on the calibrated model, the calibrated
    URDF, the poses CSV and the drawing's YAML."""
    g = _geometry(shape)
    scale = g.length_scale_m
    platform = gough_pin.Platform.from_geometry(g)
    urdf = [] if SHAPES[shape] is None else ["--urdf", str(geometry_file(SHAPES[shape]))]
    drawing_file = tmp_path / "drawing.yaml"
    g.to_yaml(drawing_file)
    device = _ballbar(g, 3)
    bar = tmp_path / "bar.yaml"
    bar.write_text(yaml.safe_dump(device.to_dict()))
    rng = np.random.default_rng(seed)
    truth_geometry = g.with_parameters(_moved(g, *_twists(scale, rng),
                                              leg_error_m=leg_error_scales * scale))
    poses = random_feasible_poses(platform, 60, seed=seed)
    index, labels = device.experiment_labels(len(poses))
    bound = device.with_row_labels(labels)
    noise = NoiseModel(position_m=5e-7 * scale, reading_m=5e-7 * scale,
                       distribution="gaussian")
    readings, measured = simulate_measurements(
        DeviceTruth(truth_geometry, bound, np.zeros(6)),
        platform.inverse_kinematics(poses)[index], poses[index], noise, rng)
    measurements = tmp_path / "measured.csv"
    bound.write_rows(measurements, readings, measured)
    model = tmp_path / "cal.urdf"
    assert main(["calibrate", *urdf, "--device", "ballbar", "--targets", str(bar),
                 "--measurements", str(measurements), "--position-noise", str(5e-7 * scale),
                 "--reading-noise", str(5e-7 * scale), "--distribution", "gaussian",
                 "--out", str(model)]) == 0
    desired = random_feasible_poses(platform, 40, seed=seed + 1)
    calibrated = gough_pin.Platform.from_geometry(gough_pin.Geometry.from_yaml(
        tmp_path / "cal.yaml"))
    desired = desired[calibrated.is_feasible(desired)][:15]
    poses_csv = tmp_path / "desired.csv"
    poses_csv.write_text("x,y,z,q1,q2,q3\n" + "\n".join(
        ",".join(repr(float(v)) for v in p) for p in desired) + "\n")
    return g, desired, model, poses_csv, drawing_file


def _read_csv(path):
    text = [line.split(",") for line in path.read_text().splitlines()]
    values = np.array([[float(v) for v in row] for row in text[1:]])
    return {name: values[:, k] for k, name in enumerate(text[0])}


@pytest.mark.parametrize("shape", list(SHAPES))
@pytest.mark.parametrize("leg_error", [0.0, 2e-3])
def test_command_against_the_drawing_after_a_ballbar_calibration(tmp_path, capsys, shape,
                                                                 leg_error):
    """A rig that is the drawing moved rigidly (up to 3 mm x scale and 3 mrad per axis on
    each side): dL is ~0 (every cell within 5 of its 1 sigma), where the unaligned difference
    of the same calibrated model is millimetres; with leg 1's offset 2 mm (x scale) off as
    well, dL is that error, -2 mm on leg 1 and 0 elsewhere (the closed form of the truth
    aligned), within 5 sigma, sigma below a tenth of the error.  The output says what was
    done in one line."""
    g, desired, model, poses_csv, drawing_file = _cli_ballbar_rig(tmp_path, shape,
                                                                  leg_error)
    scale = g.length_scale_m
    capsys.readouterr()
    out = tmp_path / "cmd.csv"
    assert main(["command", "--model", str(model), "--poses", str(poses_csv), "--against",
                 str(drawing_file), "--out", str(out)]) == 0
    printed = capsys.readouterr().out.splitlines()
    table = _read_csv(out)
    delta = np.stack([table[f"dL{k}"] for k in range(1, 7)], axis=1)
    expected = np.zeros_like(delta)
    expected[:, 0] = -leg_error * scale  # L = |P + R b - a| - l: a longer offset reads less
    calibrated = gough_pin.Geometry.from_yaml(tmp_path / "cal.yaml").parameter_vector()
    per_leg = calibrated.reshape(6, 7)
    unaligned = (closed_form.readings(desired, per_leg[:, 0:3], per_leg[:, 3:6], per_leg[:, 6])
                 - closed_form.readings(desired, g.base_anchors, g.platform_anchors,
                                        g.leg_offsets))
    assert np.abs(unaligned - expected).max() > 5e-4 * scale  # the gauge, read as a correction
    # the 1 sigma of every cell from the report's covariance (the propagation is checked
    # against a Monte Carlo above); the printed one is that of the largest cell
    report = json.loads((tmp_path / "cal.report.json").read_text())
    sigma = correction_std(calibrated, g, desired, ("base", "platform"),
                           _geometry_covariance(report))
    worst = np.unravel_index(np.argmax(np.abs(delta)), delta.shape)
    assert format_length(float(sigma[worst])) in printed[0].split("1 sigma ")[1]
    assert np.all(np.abs(delta - expected) < 5 * sigma + 1e-9 * scale)
    assert sigma.max() < 0.05 * np.abs(unaligned).max()  # the gauge is far above the noise
    if leg_error:
        assert sigma[:, 0].max() < 0.1 * leg_error * scale  # the error is resolved
    assert "largest correction against the drawing" in printed[0] and "1 sigma" in printed[0]
    note = printed[1]
    assert note.startswith("note: a ballbar calibration does not fix the machine's base and "
                           "platform frames") and "dL1..dL6" in note and "own frames" in note
    assert len(printed) == 2


@pytest.mark.parametrize(("device", "frames"), [
    (["--device", "points"], ["base", "platform"]),
    (["--device", "pose", "--device-frame", "unknown"], ["base"]),
    ([], [])])
def test_each_instrument_reports_the_frames_it_leaves_free(tmp_path, capsys, device, frames):
    """The calibration report's gauge_frames: the frames whose rigid motion changes no
    measurement (tracker points in an unknown frame on unknown targets: both; a pose device in
    an unknown frame: the base frame; poses measured in the base frame, inverse method: none),
    6 gauge dimensions each; command --against says which were aligned, or nothing when none
    was."""
    g = gough_pin.reference_geometry()
    if device and device[1] == "points":
        targets = tmp_path / "targets.yaml"
        radius = 0.8 * float(np.linalg.norm(g.platform_anchors[:, :2], axis=1).max())
        targets.write_text(yaml.safe_dump({"targets": [
            [float(radius * np.cos(a)), float(radius * np.sin(a)), 0.05 * g.length_scale_m]
            for a in np.radians([0.0, 120.0, 240.0])]}))
        device = [*device, "--targets", str(targets)]
    plan_file, measured, model = tmp_path / "plan.json", tmp_path / "m.csv", tmp_path / "c.urdf"
    assert main(["plan", "-n", "30", *device, "--out", str(plan_file)]) == 0
    assert main(["simulate", "--plan", str(plan_file), *device, "--trials", "2",
                 "--out", str(tmp_path / "s.json"), "--measurements-out", str(measured)]) == 0
    assert main(["calibrate", *device, "--measurements", str(measured), "--out",
                 str(model)]) == 0
    report = json.loads((tmp_path / "c.report.json").read_text())
    if device:
        assert report["gauge_frames"] == frames
        assert report["gauge_dimension"] == 6 * len(frames)
    desired = random_feasible_poses(gough_pin.Platform.from_geometry(
        gough_pin.Geometry.from_yaml(tmp_path / "c.yaml")), 4, seed=1)
    poses_csv = tmp_path / "desired.csv"
    poses_csv.write_text("x,y,z,q1,q2,q3\n" + "\n".join(
        ",".join(repr(float(v)) for v in p) for p in desired) + "\n")
    g.to_yaml(tmp_path / "drawing.yaml")
    capsys.readouterr()
    assert main(["command", "--model", str(model), "--poses", str(poses_csv), "--against",
                 str(tmp_path / "drawing.yaml"), "--out", str(tmp_path / "cmd.csv")]) == 0
    printed = capsys.readouterr().out.splitlines()
    if frames:
        which = " and ".join(frames) + (" frames" if len(frames) > 1 else " frame")
        assert printed[1].startswith(f"note: a {device[1]} calibration does not fix the "
                                     f"machine's {which} (gauge)")
    else:
        assert len(printed) == 1 and "gauge" not in printed[0]
