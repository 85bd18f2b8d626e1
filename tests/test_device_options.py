"""Options of the pose instrument's path that a measuring device does not honour are refused,
never accepted and ignored; a pose device's hold-out reports each row type in its own unit."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

import gough_pin
from gough_pin.calibration.validation import holdout_rows
from gough_pin.cli import main
from gough_pin.cli.devices import DEVICE_UNSUPPORTED
from gough_pin.measurement.measurements import READING_COLUMNS, read_measurements_csv

#: A value for each listed option that differs from its default.
SET_TO = {"--prove-bound": "5", "--information": "joint", "--plot": "{tmp}/picture.png",
          "--estimator": "per-leg", "--solver": "cvxpy", "--n-starts": "5",
          "--target-std": "1e-4"}


@pytest.fixture(scope="module")
def points_rig(tmp_path_factory):
    """A points-device plan and one simulated measurement set of it."""
    folder = tmp_path_factory.mktemp("points_rig")
    g = gough_pin.load_platform().geometry
    radius = 0.8 * float(np.linalg.norm(g.platform_anchors[:, :2], axis=1).max())
    angles = np.radians([0.0, 120.0, 240.0])
    targets = folder / "targets.yaml"
    targets.write_text(yaml.safe_dump({"targets": [
        [float(radius * np.cos(a)), float(radius * np.sin(a)), 0.03] for a in angles]}))
    plan = folder / "plan.json"
    assert main(["plan", "-n", "16", "--device", "points", "--targets", str(targets),
                 "--out", str(plan)]) == 0
    measured = folder / "measured.csv"
    assert main(["simulate", "--plan", str(plan), "--device", "points", "--targets",
                 str(targets), "--trials", "2", "--out", str(folder / "r.json"),
                 "--measurements-out", str(measured)]) == 0
    return folder, targets, plan, measured


def _command(command: str, folder, targets, plan, measured) -> list[str]:
    device = ["--device", "points", "--targets", str(targets)]
    if command == "plan":
        return ["plan", "-n", "16", *device, "--out", str(folder / "out.json")]
    if command == "simulate":
        return ["simulate", "--plan", str(plan), *device, "--trials", "2",
                "--out", str(folder / "out.json")]
    return ["calibrate", "--measurements", str(measured), *device,
            "--out", str(folder / "out.urdf")]


CASES = [(command, option) for command, options in DEVICE_UNSUPPORTED.items()
         for option, *_ in options]


@pytest.mark.parametrize(("command", "option"), CASES)
def test_an_option_a_device_does_not_honour_is_refused(points_rig, capsys, command, option):
    folder, targets, plan, measured = points_rig
    base = _command(command, folder, targets, plan, measured)
    value = SET_TO[option].format(tmp=folder)
    assert main([*base, option, value]) == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and option in error[0] and "measuring device" in error[0]
    for name in ("out.json", "out.urdf", "picture.png"):
        assert not (folder / name).exists()
    assert main(base) == 0  # without the option the same command runs
    for name in ("out.json", "out.urdf"):
        (folder / name).unlink(missing_ok=True)


def test_pose_device_holdout_in_metres_and_radians(tmp_path, capsys):
    """The held-out rms of a pose device in an unknown frame: position rows in m, rotation
    rows in rad, each checked against predict (the calibrated model's forward kinematics at
    the held-out readings, through its device file)."""
    plan, measured = tmp_path / "plan.json", tmp_path / "m.csv"
    device = ["--device", "pose", "--device-frame", "unknown"]
    assert main(["plan", "-n", "24", *device, "--out", str(plan)]) == 0
    assert main(["simulate", "--plan", str(plan), *device, "--trials", "2", "--out",
                 str(tmp_path / "r.json"), "--measurements-out", str(measured)]) == 0
    out = tmp_path / "cal.urdf"
    assert main(["calibrate", "--measurements", str(measured), *device, "--holdout", "5",
                 "--out", str(out)]) == 0
    assert "urad" in capsys.readouterr().out
    holdout = json.loads((tmp_path / "cal.report.json").read_text())["holdout"]
    poses, readings = read_measurements_csv(measured)
    _, held = holdout_rows(len(readings), 5, 0, keep_at_least=2)
    readings_file = tmp_path / "held.csv"
    readings_file.write_text(",".join(READING_COLUMNS) + "\n" + "\n".join(
        ",".join(repr(float(v)) for v in row) for row in readings[held]) + "\n")
    predicted_file = tmp_path / "pred.csv"
    assert main(["predict", "--model", str(out), "--readings", str(readings_file),
                 "--out", str(predicted_file)]) == 0
    predicted, _ = read_measurements_csv(predicted_file)
    error = predicted - poses[held]
    assert holdout["rms_after_m"] == pytest.approx(np.sqrt(np.mean(error[:, :3] ** 2)),
                                                   rel=1e-3)
    assert holdout["rms_after_m"] < 1e-4  # tens of um, not a mixture with radians
    assert holdout["rms_angle_after_rad"] < holdout["rms_angle_drawing_rad"]
    assert holdout["rms_after_m"] < holdout["rms_drawing_m"]
    # the hold-out says what it counts: poses of a pose device, by row and CSV line
    assert holdout["row_kind"] == "pose" and holdout["count"] == holdout["poses"] == 5
    assert holdout["rows"] == held.tolist()
    assert holdout["lines"] == (held + 2).tolist()  # the header on line 1
