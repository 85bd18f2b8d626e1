"""The measuring-device commands end to end: plan, simulate, calibrate and predict with a
points device (laser tracker targets), on the bundled platform and on other hexapods."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hexapods import HEXAPODS, geometry_file
from instruments import readings_csv, targets_file

import gough_pin
from gough_pin.calibration.device_experiments import true_poses
from gough_pin.cli import main
from gough_pin.measurement.device_measurements import read_points_csv, write_points_csv
from gough_pin.measurement.devices import read_encoder_gains
from gough_pin.measurement.instruments import read_device


def test_points_loop_plan_simulate_calibrate_predict(tmp_path, capsys):
    g = gough_pin.load_platform().geometry
    targets = targets_file(tmp_path, g)
    plan_file, report, measured = (tmp_path / "plan.json", tmp_path / "report.json",
                                   tmp_path / "measured.csv")
    assert main(["plan", "-n", "30", "--device", "points", "--targets", str(targets),
                 "--out", str(plan_file)]) == 0
    assert "points device information (9 rows per pose" in capsys.readouterr().out
    assert main(["simulate", "--plan", str(plan_file), "--device", "points", "--targets",
                 str(targets), "--trials", "4", "--distribution", "gaussian",
                 "--perturbation", "1e-3", "--out", str(report), "--measurements-out",
                 str(measured)]) == 0
    study = json.loads(report.read_text())
    assert study["after_mean_m"] < 0.2 * study["before_mean_m"]
    assert study["holdout_mean_m"] < 3e-5  # a few noise levels, not mm
    readings, rows = read_points_csv(measured)
    assert rows.shape == (30, 9)
    out = tmp_path / "cal.urdf"
    assert main(["calibrate", "--device", "points", "--targets", str(targets),
                 "--measurements", str(measured), "--distribution", "gaussian",
                 "--holdout", "5", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "held-out 5 poses" in printed and "gauge 12" in printed
    cal_report = json.loads((tmp_path / "cal.report.json").read_text())
    assert cal_report["holdout"]["rms_after_m"] < 0.1 * cal_report["holdout"]["rms_drawing_m"]
    device = read_device(tmp_path / "cal.device.yaml")
    assert device.n_targets == 3
    # predict: the calibrated model's view of the measured readings, in the same columns
    predicted = tmp_path / "pred.csv"
    assert main(["predict", "--model", str(out), "--readings",
                 str(readings_csv(tmp_path / "r.csv", readings)), "--out",
                 str(predicted)]) == 0
    again_readings, again_rows = read_points_csv(predicted)
    assert np.array_equal(again_readings, readings)
    assert np.sqrt(np.mean((again_rows - rows) ** 2)) < 2e-5  # the noise level


def test_predict_round_trips_through_the_simulated_truth(tmp_path):
    """The simulated truth written as a model (URDF + device file) predicts exactly what that
    robot and tracker measure at the commanded readings (no noise)."""
    from gough_pin.kinematics.urdf import write_urdf
    from gough_pin.kinematics.workspace_sampling import random_feasible_poses
    from gough_pin.measurement.device_truth import DeviceTruth
    from gough_pin.measurement.devices import write_device

    platform = gough_pin.load_platform()
    g = platform.geometry
    targets = targets_file(tmp_path, g)
    plan_file, measured = tmp_path / "plan.json", tmp_path / "m.csv"
    assert main(["plan", "-n", "20", "--device", "points", "--targets", str(targets),
                 "--out", str(plan_file)]) == 0
    assert main(["simulate", "--plan", str(plan_file), "--device", "points", "--targets",
                 str(targets), "--trials", "2", "--out", str(tmp_path / "r.json"),
                 "--measurements-out", str(measured)]) == 0
    truth_geometry = gough_pin.Geometry.from_yaml(tmp_path / "m.truth.yaml")
    truth_device = read_device(tmp_path / "m.truth.device.yaml")
    truth = DeviceTruth(truth_geometry, truth_device,
                        read_encoder_gains(tmp_path / "m.truth.device.yaml"))
    model = tmp_path / "truth.urdf"
    write_urdf(truth_geometry, model)
    write_device(truth_device, tmp_path / "truth.device.yaml", encoder_gains=truth.gains)
    poses = random_feasible_poses(platform, 12, seed=4)
    commanded = platform.inverse_kinematics(poses)
    out = tmp_path / "pred.csv"
    assert main(["predict", "--model", str(model), "--readings",
                 str(readings_csv(tmp_path / "cmd.csv", commanded)), "--out", str(out)]) == 0
    _, rows = read_points_csv(out)
    expected = truth_device.measure(true_poses(truth, commanded, poses))
    assert np.abs(rows - expected).max() < 1e-9
    # and the predicted file is itself a valid measurement file
    write_points_csv(tmp_path / "copy.csv", commanded, rows)
    assert np.array_equal(read_points_csv(tmp_path / "copy.csv")[1], rows)


@pytest.mark.parametrize("name", ["telescope", "scaled_0.01", "home_at_stroke_start"])
def test_points_device_on_other_hexapods(name, tmp_path):
    geometry = HEXAPODS[name]()
    targets = targets_file(tmp_path, geometry)
    s = geometry.length_scale_m / gough_pin.reference_geometry().length_scale_m
    plan_file, report = tmp_path / "plan.json", tmp_path / "report.json"
    urdf = str(geometry_file(name))
    assert main(["plan", "--urdf", urdf, "-n", "30", "--device", "points", "--targets",
                 str(targets), "--out", str(plan_file)]) == 0
    assert main(["simulate", "--urdf", urdf, "--plan", str(plan_file), "--device", "points",
                 "--targets", str(targets), "--trials", "3", "--perturbation", str(1e-3 * s),
                 "--position-noise", str(1e-5 * s), "--reading-noise", str(1e-5 * s),
                 "--distribution", "gaussian", "--out", str(report)]) == 0
    study = json.loads(report.read_text())
    assert study["after_mean_m"] <= study["before_mean_m"]  # never worse than the drawing
    assert study["holdout_mean_m"] < 0.1 * study["holdout_before_mean_m"]


def test_device_option_errors(tmp_path, capsys):
    assert main(["plan", "--device", "points", "--out", str(tmp_path / "p.json")]) == 2
    assert "--device points needs --targets" in capsys.readouterr().err
    targets = targets_file(tmp_path, gough_pin.reference_geometry())
    assert main(["plan", "--targets", str(targets), "--out", str(tmp_path / "p.json")]) == 2
    assert "--targets is for --device points" in capsys.readouterr().err
    bad = tmp_path / "m.csv"
    bad.write_text("L1,L2,L3,L4,L5,L6,p1x,p1y\n0,0,0,0,0,0,1,2\n")
    assert main(["calibrate", "--device", "points", "--targets", str(targets),
                 "--measurements", str(bad), "--out", str(tmp_path / "c.urdf")]) == 2
    assert "missing column(s) ['p1z'" in capsys.readouterr().err
    assert not (tmp_path / "c.urdf").exists()


def test_simulated_truth_goes_where_truth_out_says(tmp_path):
    targets = targets_file(tmp_path, gough_pin.reference_geometry())
    plan_file = tmp_path / "plan.json"
    assert main(["plan", "-n", "20", "--device", "points", "--targets", str(targets),
                 "--out", str(plan_file)]) == 0
    truth = tmp_path / "elsewhere" / "rig.yaml"
    truth.parent.mkdir()
    assert main(["simulate", "--plan", str(plan_file), "--device", "points", "--targets",
                 str(targets), "--trials", "2", "--out", str(tmp_path / "r.json"),
                 "--measurements-out", str(tmp_path / "m.csv"), "--truth-out",
                 str(truth)]) == 0
    assert truth.exists() and (truth.parent / "rig.device.yaml").exists()
    assert not (tmp_path / "m.truth.yaml").exists()
    # the simulated device file may not replace an input
    clash = tmp_path / "x.truth.device.yaml"
    clash.write_text(targets.read_text())
    assert main(["simulate", "--plan", str(plan_file), "--device", "points", "--targets",
                 str(clash), "--trials", "2", "--out", str(tmp_path / "r2.json"),
                 "--measurements-out", str(tmp_path / "x.csv")]) == 2
    assert clash.read_text() == targets.read_text()
