"""Careless and hostile use of the command line and the files (issue: file safety)."""

from __future__ import annotations

import json
import os
import signal
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

import gough_pin
from gough_pin.cli import main
from gough_pin.design.planner import make_candidates
from gough_pin.errors import GeometryError, MeasurementError
from gough_pin.kinematics.geometry import Geometry
from gough_pin.measurement.measurements import read_measurements_csv, write_measurements_csv

CLI = [sys.executable, "-m", "gough_pin.cli"]


@pytest.fixture(scope="module")
def plan_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("plan") / "plan.json"
    # legs right at the stroke ends: measured poses then overshoot them by noise
    assert main(["plan", "--stroke-margin", "0", "--out", str(path)]) == 0
    return path


@pytest.fixture(scope="module")
def measured(tmp_path_factory, plan_file) -> Path:
    folder = tmp_path_factory.mktemp("measured")
    assert main(["simulate", "--plan", str(plan_file), "--trials", "20", "--out",
                 str(folder / "r.json"), "--measurements-out", str(folder / "m.csv")]) == 0
    return folder / "m.csv"


# ----------------------------------------------------------------------------- outputs
def test_outputs_write_through_links_into_devices_and_keep_modes(tmp_path, plan_file):
    assert main(["simulate", "--plan", str(plan_file), "--trials", "5",
                 "--out", "/dev/null"]) == 0
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)  # still the device, not a file
    target = tmp_path / "real.json"
    target.write_text("{}")
    link = tmp_path / "link.json"
    link.symlink_to(target)
    assert main(["simulate", "--plan", str(plan_file), "--trials", "5", "--out",
                 str(link)]) == 0
    assert link.is_symlink() and json.loads(target.read_text())["trials"] == 5
    private = tmp_path / "private.json"
    private.write_text("{}")
    private.chmod(0o600)
    assert main(["simulate", "--plan", str(plan_file), "--trials", "5", "--out",
                 str(private)]) == 0
    assert stat.S_IMODE(private.stat().st_mode) == 0o600
    assert json.loads(private.read_text())["trials"] == 5


def test_outputs_go_into_a_fifo(tmp_path, plan_file):
    fifo = tmp_path / "pipe.json"
    os.mkfifo(fifo)
    received = []
    reader = threading.Thread(target=lambda: received.append(fifo.read_text()))
    reader.start()
    assert main(["simulate", "--plan", str(plan_file), "--trials", "5", "--out",
                 str(fifo)]) == 0
    reader.join(timeout=30)
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    assert json.loads(received[0])["trials"] == 5


def test_an_output_equal_to_an_input_is_refused(tmp_path, plan_file, measured, capsys):
    copy = tmp_path / "plan.json"
    copy.write_text(plan_file.read_text())
    before = copy.read_text()
    assert main(["simulate", "--plan", str(copy), "--out", str(copy)]) == 2
    assert "same file as --plan" in capsys.readouterr().err
    assert copy.read_text() == before
    nominal = tmp_path / "nominal.urdf"
    assert main(["urdf", "--geometry", str(gough_pin.BUNDLED_DIR / "gough.yaml"),
                 "--out", str(nominal)]) == 0
    text = nominal.read_text()
    assert main(["calibrate", "--urdf", str(nominal), "--measurements", str(measured),
                 "--out", str(nominal)]) == 2
    assert "same file" in capsys.readouterr().err and nominal.read_text() == text
    geometry = tmp_path / "g.yaml"
    geometry.write_text((gough_pin.BUNDLED_DIR / "gough.yaml").read_text())
    assert main(["simulate", "--urdf", str(geometry), "--plan", str(plan_file), "--out",
                 str(tmp_path / "r.json"), "--measurements-out", str(tmp_path / "m.csv"),
                 "--truth-out", str(geometry)]) == 2
    assert "same file as --urdf" in capsys.readouterr().err
    assert not (tmp_path / "r.json").exists()


def test_multi_file_outputs_are_all_or_nothing(tmp_path, measured, capsys):
    (tmp_path / "cal.yaml").mkdir()  # a directory in the way of one of the four outputs
    assert main(["calibrate", "--measurements", str(measured), "--out",
                 str(tmp_path / "cal.urdf")]) == 2
    capsys.readouterr()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cal.yaml"]
    assert main(["plan", "-n", "8", "--out", str(tmp_path / "p.json"), "--plot",
                 "/proc/x.png"]) == 2
    error = capsys.readouterr().err
    assert "cannot write /proc/x.png" in error and ".tmp" not in error  # the user's path
    assert not (tmp_path / "p.json").exists()
    assert not list(tmp_path.glob(".*.tmp"))  # no temporary file left behind either


def test_output_names_and_formats_follow_the_suffix(tmp_path, plan_file, capsys):
    results = tmp_path / "results"
    results.mkdir()
    assert main(["calibrate", "--measurements", "x.csv", "--out", str(results) + "/"]) == 2
    assert "directory" in capsys.readouterr().err and not list(results.iterdir())
    assert main(["urdf", "--geometry", str(gough_pin.BUNDLED_DIR / "gough.yaml"), "--out",
                 str(tmp_path / "robot.xml")]) == 2
    assert ".urdf" in capsys.readouterr().err
    assert main(["plan", "-n", "8", "--out", str(tmp_path / "p.json"), "--plot",
                 str(tmp_path / "p.pdf")]) == 0
    assert (tmp_path / "p.pdf").read_bytes()[:4] == b"%PDF"
    assert main(["plan", "-n", "8", "--out", str(tmp_path / "q.json"), "--plot",
                 str(tmp_path / "p.bmp")]) == 2
    assert not (tmp_path / "q.json").exists()


# ----------------------------------------------------------------------------- inputs
@pytest.mark.parametrize("argv", [
    ["plan", "--seed", "-1"],
    ["simulate", "--plan", "p.json", "--out", "r.json", "--perturbation", "-1"],
    ["simulate", "--plan", "p.json", "--out", "r.json", "--reading-noise", "-1"],
    ["simulate", "--plan", "p.json", "--out", "r.json", "--angle-noise-deg", "nan"],
    ["plan", "--n-starts", "0"],
    ["view", "--seconds", "-1"],
    ["view", "--seconds", "nan"],
    ["view", "--steps", "-3"],
    ["view", "--steps", "100000"],
])
def test_bad_numbers_are_usage_errors(argv, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    error = capsys.readouterr().err
    assert "error: argument" in error and "Traceback" not in error


def test_binary_files_are_one_line_errors(tmp_path, capsys):
    junk = tmp_path / "junk.yaml"
    junk.write_bytes(bytes(range(256)) * 4)
    assert main(["summary", "--urdf", str(junk)]) == 2
    assert "not a text" in capsys.readouterr().err
    plan = tmp_path / "junk.json"
    plan.write_bytes(bytes(range(256)) * 4)
    assert main(["simulate", "--plan", str(plan), "--out", str(tmp_path / "r.json")]) == 2
    assert "not a text" in capsys.readouterr().err


def test_ctrl_c_is_one_line_exit_130_and_no_output(tmp_path):
    out = tmp_path / "cmp.json"
    process = subprocess.Popen([*CLI, "compare", "--trials", "10000", "--out", str(out)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(10)  # past the imports, inside the comparison (10 000 trials: well over 10 s)
    process.send_signal(signal.SIGINT)
    _, error = process.communicate(timeout=60)
    assert process.returncode == 130
    assert error.strip().splitlines()[-1] == "gough-pin compare: interrupted"
    assert "Traceback" not in error and not out.exists()


def test_simulate_refuses_plans_this_platform_cannot_run(tmp_path, plan_file, capsys):
    payload = json.loads(plan_file.read_text())
    high = dict(payload, poses=[[0, 0, 2.0, 0, 0, 0]] * 18)
    (tmp_path / "high.json").write_text(json.dumps(high))
    assert main(["simulate", "--plan", str(tmp_path / "high.json"), "--out",
                 str(tmp_path / "r.json")]) == 2
    assert "not feasible on this platform" in capsys.readouterr().err
    degrees = dict(payload, poses=[[*p[:3], *np.degrees(p[3:])] for p in payload["poses"]])
    (tmp_path / "deg.json").write_text(json.dumps(degrees))
    assert main(["simulate", "--plan", str(tmp_path / "deg.json"), "--out",
                 str(tmp_path / "r.json")]) == 2
    assert "angles in rad?" in capsys.readouterr().err
    other = dict(payload, provenance=dict(payload["provenance"], platform="/elsewhere/x.urdf"))
    (tmp_path / "other.json").write_text(json.dumps(other))
    assert main(["simulate", "--plan", str(tmp_path / "other.json"), "--trials", "5",
                 "--out", str(tmp_path / "r.json")]) == 0
    assert "was made for /elsewhere/x.urdf" in capsys.readouterr().err


def test_a_wild_measurement_row_is_named(tmp_path, measured):
    poses, readings = read_measurements_csv(measured)
    poses[4, 2] = 1.5
    bad = tmp_path / "bad.csv"
    write_measurements_csv(bad, poses, readings)
    with pytest.raises(MeasurementError, match="line 6: leg 1's reading is .* wrong pose"):
        read_measurements_csv(bad, gough_pin.load_platform().geometry)


def test_csv_with_bom_and_ambiguous_angles(tmp_path, measured):
    text = measured.read_text()
    bom = tmp_path / "bom.csv"
    bom.write_bytes(b"\xef\xbb\xbf" + text.encode())
    np.testing.assert_array_equal(read_measurements_csv(bom)[0], read_measurements_csv(
        measured)[0])
    lines = text.splitlines()
    both = tmp_path / "both.csv"
    both.write_text("\n".join([lines[0] + ",q1_deg,q2_deg,q3_deg"]
                              + [line + ",0,0,0" for line in lines[1:]]) + "\n")
    with pytest.raises(MeasurementError, match="both give .q1."):
        read_measurements_csv(both)


def test_measured_poses_can_be_candidates(tmp_path, measured, platform):
    # a measurement file as candidates: the nominal poses of its commanded readings
    poses, readings = read_measurements_csv(measured)
    low, high = platform.geometry.reading_range
    nominal = platform.inverse_kinematics(poses)  # the real robot's poses overshoot (mm)
    assert ((nominal < low) | (nominal > high)).any()
    candidates = make_candidates(platform, str(measured))
    assert candidates.poses.shape == poses.shape and candidates.dropped_infeasible == 0
    np.testing.assert_allclose(platform.inverse_kinematics(candidates.poses),
                               np.clip(readings, low, high), atol=1e-12)
    # a pose-only file whose readings overshoot a stroke end by noise: moved onto it
    noisy = candidates.poses.copy()
    noisy[:, :3] += np.random.default_rng(0).uniform(-1e-5, 1e-5, size=(len(noisy), 3))
    path = tmp_path / "candidates.csv"
    path.write_text("x,y,z,q1,q2,q3\n" + "\n".join(",".join(repr(float(v)) for v in p)
                                                  for p in noisy) + "\n")
    readings = platform.inverse_kinematics(noisy)
    assert ((readings < low) | (readings > high)).any()
    moved = make_candidates(platform, str(path))
    assert moved.poses.shape == noisy.shape and moved.dropped_infeasible == 0
    assert np.abs(moved.poses - noisy).max() < 1e-4


def test_unions_are_deduplicated(platform):
    single = make_candidates(platform, "corners")
    double = make_candidates(platform, "corners+corners")
    np.testing.assert_array_equal(double.poses, single.poses)
    assert "duplicates removed" in double.description


def test_geometry_inputs_are_strict(platform, tmp_path):
    data = platform.geometry.to_dict()
    with pytest.raises(GeometryError, match="home pose is not feasible.*closer than"):
        gough_pin.Platform.from_geometry(Geometry.from_dict(dict(data, leg_diameter=1.0)))
    with pytest.raises(GeometryError, match="'leg_diameter' must hold numbers, got True"):
        Geometry.from_dict(dict(data, leg_diameter=True))
    with pytest.raises(GeometryError, match="'leg_offsets' must hold numbers, got '0.6'"):
        Geometry.from_dict(dict(data, leg_offsets=["0.6"] * 6))
    path = tmp_path / "g.yaml"
    path.write_text(yaml.safe_dump(dict(data, leg_diameter=1.0)))
    start = time.perf_counter()
    assert main(["plan", "--urdf", str(path), "--out", str(tmp_path / "p.json")]) == 2
    assert time.perf_counter() - start < 10  # refused at once, not after a minute


def test_compare_without_methods_is_refused_at_once(tmp_path, capsys):
    assert main(["compare", "--methods", "", "--out", str(tmp_path / "c.json")]) == 2
    assert "no method" in capsys.readouterr().err


def test_summary_into_a_closed_pipe_is_quiet():
    done = subprocess.run(f"{sys.executable} -m gough_pin.cli summary | head -1", shell=True,
                          capture_output=True, text=True, timeout=120)
    assert done.stdout.startswith("Platform(") and done.stderr == ""


def test_help_shows_defaults():
    def help_text(command: str) -> str:
        done = subprocess.run([*CLI, command, "--help"], capture_output=True, text=True,
                              check=True)
        return " ".join(done.stdout.split())  # unwrapped

    plan = help_text("plan")
    assert "number of poses (default: 18)" in plan and "(default: convex-detmax)" in plan
    assert "(default: None)" not in plan
    assert "Monte Carlo trials per method (default: 1000)" in help_text("compare")
    view = help_text("view")
    assert "--port PORT first web port to try" in view and "(default: 127.0.0.1)" in view


def test_seven_poses_warn_that_nothing_is_redundant(tmp_path, measured, capsys):
    poses, readings = read_measurements_csv(measured)
    seven = tmp_path / "seven.csv"
    write_measurements_csv(seven, poses[:7], readings[:7])
    assert main(["calibrate", "--measurements", str(seven), "--out",
                 str(tmp_path / "c.urdf")]) == 0
    assert "no redundancy" in capsys.readouterr().err
    report = json.loads((tmp_path / "c.report.json").read_text())
    assert any("no redundancy" in w for w in report["warnings"])


def test_simulate_prints_a_readable_summary(plan_file, tmp_path, capsys):
    assert main(["simulate", "--plan", str(plan_file), "--trials", "20", "--out",
                 str(tmp_path / "r.json")]) == 0
    out = capsys.readouterr().out
    assert "Monte Carlo, 20 trials x 18 poses: mean |parameter error|" in out
    assert "MonteCarloResult(" not in out


def test_progress_lines_off_a_terminal(platform, capsys, monkeypatch):
    from gough_pin import progress
    from gough_pin.kinematics.workspace_sampling import random_feasible_poses

    monkeypatch.setattr(progress, "PERIOD_S", 0.0)
    random_feasible_poses(platform, 20_000, seed=3)
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines and lines[-1].startswith("sampling poses: ") and "/20000 pose" in lines[-1]


def test_pose_apis_take_one_pose_or_a_batch(platform, feasible_poses):
    poses = feasible_poses[:3]
    np.testing.assert_array_equal(platform.configuration(poses)[1],
                                  platform.configuration(poses[1]))
    np.testing.assert_array_equal(platform.jacobian(poses)[2], platform.jacobian(poses[2]))
    readings = platform.inverse_kinematics(poses)
    np.testing.assert_allclose(platform.forward_kinematics(readings, continuation_steps=3),
                               poses, atol=1e-9)


# ----------------------------------------------------------------------------- viewer server
def _listening(port: int) -> list[str]:
    """Local addresses (hex, /proc/net/tcp) listening on ``port``."""
    rows = Path("/proc/net/tcp").read_text().splitlines()[1:]
    found = []
    for row in rows:
        local, state = row.split()[1], row.split()[3]
        address, hex_port = local.split(":")
        if state == "0A" and int(hex_port, 16) == port:
            found.append(address)
    return found


@pytest.mark.slow
def test_the_viewer_listens_on_loopback_and_dies_with_its_parent(meshcat_servers):
    before = meshcat_servers()
    process = subprocess.Popen([*CLI, "view", "--seconds", "60"], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    line = process.stdout.readline()
    assert "meshcat viewer at http://127.0.0.1:" in line, line
    port = int(line.split("127.0.0.1:")[1].split("/")[0])
    assert _listening(port) == ["0100007F"]  # 127.0.0.1 only, not 0.0.0.0
    servers = meshcat_servers() - before
    assert len(servers) == 1
    process.kill()  # kill -9: no handler runs in the viewer's process
    process.wait(timeout=10)
    deadline = time.monotonic() + 10
    while meshcat_servers() - before and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not meshcat_servers() - before, "the server outlived its killed parent"


@pytest.mark.slow
def test_view_html_is_quiet_and_honours_candidates_without_a_plan(tmp_path):
    plain, rich = tmp_path / "plain.html", tmp_path / "rich.html"
    done = subprocess.run([*CLI, "view", "--html", str(plain)], capture_output=True,
                          text=True, timeout=120, check=True)
    assert "open the visualizer" not in done.stdout
    subprocess.run([*CLI, "view", "--html", str(rich), "--candidates", "corners",
                    "--workspace"], capture_output=True, text=True, timeout=120, check=True)
    assert rich.stat().st_size > plain.stat().st_size + 5_000
