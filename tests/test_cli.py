"""The gough-pin workflow end to end, through the real CLI entry point."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import gough_pin
from gough_pin.cli import main
from gough_pin.kinematics.geometry import Geometry
from gough_pin.measurement.measurements import read_measurements_csv


def test_plan_simulate_calibrate_loop(tmp_path, capsys):
    plan_path, report = tmp_path / "plan.json", tmp_path / "report.json"
    measured = tmp_path / "measured.csv"
    assert main(["plan", "--out", str(plan_path), "--plot", str(tmp_path / "plan.png")]) == 0
    assert (tmp_path / "plan.png").read_bytes()[:4] == b"\x89PNG"
    payload = json.loads(plan_path.read_text())
    assert len(payload["poses"]) == 18 and payload["certificate"]["efficiency_bound"] > 0.999
    assert main(["simulate", "--plan", str(plan_path), "--trials", "200", "--out", str(report),
                 "--measurements-out", str(measured), "--plot", str(tmp_path / "mc.png")]) == 0
    assert (tmp_path / "mc.png").stat().st_size > 10_000
    study = json.loads(report.read_text())
    assert study["after_mean_m"] < study["before_mean_m"] / 5
    out = tmp_path / "calibrated.urdf"
    assert main(["calibrate", "--measurements", str(measured), "--out", str(out)]) == 0
    calibrated = gough_pin.load_platform(out).geometry
    truth = Geometry.from_yaml(tmp_path / "measured.truth.yaml")
    nominal = gough_pin.load_platform().geometry
    error_after = np.abs(calibrated.parameter_vector() - truth.parameter_vector())
    error_before = np.abs(nominal.parameter_vector() - truth.parameter_vector())
    assert error_after.mean() < error_before.mean() / 5
    calibration = json.loads((tmp_path / "calibrated.report.json").read_text())
    assert len(calibration["parameters"]) == 42
    assert "residual rms" in capsys.readouterr().out


def test_bad_measurement_row_writes_nothing(tmp_path, capsys):
    csv_path = tmp_path / "m.csv"
    rows = ["x,y,z,q1,q2,q3,L1,L2,L3,L4,L5,L6"]
    platform = gough_pin.load_platform()
    home = platform.geometry.home_pose
    readings = platform.inverse_kinematics(home)
    for _ in range(8):
        rows.append(",".join(str(v) for v in [*home, *readings]))
    rows[5] = rows[5].rsplit(",", 1)[0] + ",nan"
    csv_path.write_text("\n".join(rows) + "\n")
    out = tmp_path / "calibrated.urdf"
    assert main(["calibrate", "--measurements", str(csv_path), "--out", str(out)]) == 2
    error = capsys.readouterr().err
    assert "line 6 column 'L6' is not finite" in error
    assert "Traceback" not in error
    assert list(tmp_path.iterdir()) == [csv_path]


def test_measurement_csv_in_degrees_and_far_readings(tmp_path):
    platform = gough_pin.load_platform()
    pose = platform.geometry.home_pose + np.array([0.01, 0, 0, 0.05, 0, 0])
    readings = platform.inverse_kinematics(pose)
    path = tmp_path / "deg.csv"
    values = [*pose[:3], *np.degrees(pose[3:]), *readings]
    path.write_text("x,y,z,q1_deg,q2_deg,q3_deg,L1,L2,L3,L4,L5,L6\n" +
                    ",".join(repr(float(v)) for v in values) + "\n")
    poses, got = read_measurements_csv(path)
    np.testing.assert_allclose(poses[0], pose, atol=1e-12)
    values[-1] = 150.0
    path.write_text("x,y,z,q1_deg,q2_deg,q3_deg,L1,L2,L3,L4,L5,L6\n" +
                    ",".join(repr(float(v)) for v in values) + "\n")
    from gough_pin.errors import MeasurementError

    with pytest.raises(MeasurementError, match="line 2 column 'L6'.*far outside"):
        read_measurements_csv(path, platform.geometry)


def test_unwritable_output_is_a_one_line_error(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    assert main(["plan", "-n", "8", "--out", str(blocker / "plan.json")]) == 2
    error = capsys.readouterr().err
    assert error.startswith("gough-pin plan: error:") and "Traceback" not in error


def test_impossible_plan_writes_no_file(tmp_path, capsys):
    out = tmp_path / "plan.json"
    assert main(["plan", "-n", "5", "--out", str(out)]) == 2
    assert "at least 7" in capsys.readouterr().err
    assert not out.exists()


def test_urdf_command_and_console_script(tmp_path):
    out = tmp_path / "robot.urdf"
    assert main(["urdf", "--geometry", str(gough_pin.BUNDLED_DIR / "gough.yaml"),
                 "--out", str(out)]) == 0
    assert gough_pin.load_platform(out).geometry.allclose(gough_pin.reference_geometry(), 0)
    done = subprocess.run([sys.executable, "-m", "gough_pin.cli", "plan", "--help"],
                          capture_output=True, text=True, check=True)
    assert "example: gough-pin plan" in done.stdout
    failed = subprocess.run([sys.executable, "-m", "gough_pin.cli", "summary", "--urdf",
                             str(tmp_path / "nope.urdf")], capture_output=True, text=True)
    assert failed.returncode == 2 and "does not exist" in failed.stderr


def test_bad_candidate_file_writes_no_plan(tmp_path, capsys):
    candidates = tmp_path / "c.csv"
    candidates.write_text("x,y,z,q1,q2,q3\n0,0,0.6,0,0,0\n0,0,,0,0,0\n")
    out = tmp_path / "plan.json"
    assert main(["plan", "--candidates", str(candidates), "--out", str(out)]) == 2
    assert "line 3 column 'z'" in capsys.readouterr().err
    assert not out.exists()


def test_compare_command(tmp_path, capsys):
    out = tmp_path / "cmp.json"
    assert main(["compare", "--methods", "random,convex-detmax,convex-detmax:A", "--trials", "50",
                 "--out", str(out)]) == 0
    rows = {row["method"]: row for row in json.loads(out.read_text())["rows"]}
    assert set(rows) == {"random", "convex-detmax", "convex-detmax:A"}
    assert rows["convex-detmax"]["log_det"] > rows["random"]["log_det"]
    assert rows["convex-detmax"]["mc_mean_m"] < rows["random"]["mc_mean_m"]
    assert "| convex-detmax |" in capsys.readouterr().out
    assert main(["compare", "--methods", "annealing", "--trials", "5", "--out",
                 str(tmp_path / "x.json")]) == 2
    assert not (tmp_path / "x.json").exists()


def test_plan_file_errors(tmp_path):
    from gough_pin.errors import DesignError
    from gough_pin.io.plan_file import read_plan, write_plan

    cases = {
        "missing.json": None,
        "bad.json": "{not json",
        "nokey.json": json.dumps({"points": []}),
        "shape.json": json.dumps({"poses": [[0, 0, 0.6]]}),
        "nan.json": '{"poses": [[0, 0, 0.6, 0, NaN, 0]]}',
    }
    messages = {"missing.json": "does not exist", "bad.json": "not valid JSON",
                "nokey.json": "missing key 'poses'", "shape.json": r"shape \(N, 6\)",
                "nan.json": "pose 0 coordinate 4 is not finite"}
    for name, text in cases.items():
        path = tmp_path / name
        if text is not None:
            path.write_text(text)
        with pytest.raises(DesignError, match=messages[name]):
            read_plan(path)
    written = write_plan(tmp_path / "ok.json", {"poses": [[0, 0, 0.6, 0, 0, 0]]})
    poses, payload = read_plan(written)
    assert poses.shape == (1, 6) and payload["poses"][0][2] == 0.6
    with pytest.raises(DesignError, match="needs 'poses'"):
        write_plan(tmp_path / "no.json", {})


def test_summary_command(capsys):
    assert main(["summary"]) == 0
    out = capsys.readouterr().out
    corners_line = next(line for line in out.splitlines() if line.startswith("corners:"))
    assert "of 64 stroke-end reading vectors give a feasible pose" in corners_line
    assert "round trip at home" in out
