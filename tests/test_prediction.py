"""gough-pin predict: the poses a (calibrated) model gives at leg readings."""

from __future__ import annotations

import numpy as np
import pytest

import gough_pin
from gough_pin.cli import main
from gough_pin.design.planner import plan
from gough_pin.errors import MeasurementError
from gough_pin.measurement.measurements import read_measurements_csv, write_measurements_csv
from gough_pin.measurement.prediction import predict_poses
from gough_pin.measurement.simulation import simulate_experiments


def test_predict_inverts_the_inverse_kinematics(platform, feasible_poses):
    readings = platform.inverse_kinematics(feasible_poses[:50])
    np.testing.assert_allclose(predict_poses(platform, readings), feasible_poses[:50],
                               atol=1e-9)
    with pytest.raises(MeasurementError, match="readings row 1: L1 = 3 m is outside"):
        predict_poses(platform, np.vstack([readings[0], np.full(6, 3.0)]))


def test_predict_round_trip_and_a_calibrated_model_predicts_better(platform, tmp_path):
    poses = plan(platform, 30, candidates="corners+random:200").poses
    sim = simulate_experiments(platform.geometry, poses, 1, seed=5)
    fit, check = tmp_path / "fit.csv", tmp_path / "check.csv"
    write_measurements_csv(fit, sim.measured_poses[0][:24], sim.readings[0][:24])
    write_measurements_csv(check, sim.measured_poses[0][24:], sim.readings[0][24:])
    assert main(["calibrate", "--measurements", str(fit), "--out",
                 str(tmp_path / "cal.urdf")]) == 0
    for model, name in ((tmp_path / "cal.urdf", "cal"), (gough_pin.DEFAULT_URDF, "nominal")):
        assert main(["predict", "--model", str(model), "--readings", str(check), "--out",
                     str(tmp_path / f"{name}.csv")]) == 0
    measured, readings = read_measurements_csv(check)
    errors = {}
    for name in ("cal", "nominal"):
        predicted, echoed = read_measurements_csv(tmp_path / f"{name}.csv")
        np.testing.assert_array_equal(echoed, readings)  # same columns, readings kept
        errors[name] = np.abs(predicted[:, :3] - measured[:, :3]).max()
    assert errors["cal"] < 1e-4 < errors["nominal"]  # noise-level vs mm


def test_predict_refuses_bad_input(tmp_path, capsys):
    bad = tmp_path / "r.csv"
    bad.write_text("L1,L2,L3,L4,L5,L6\n0.1,0.1,0.1,0.1,0.1,abc\n")
    assert main(["predict", "--model", str(gough_pin.DEFAULT_URDF), "--readings", str(bad),
                 "--out", str(tmp_path / "p.csv")]) == 2
    assert "line 2 column 'L6'" in capsys.readouterr().err
    assert main(["predict", "--model", str(gough_pin.DEFAULT_URDF), "--readings", str(bad),
                 "--out", str(bad)]) == 2
