"""Every ballbar output line of every subcommand says what it counts and measures: a ballbar
record is one distance (a pose at a station), not a pose; it has no frame; its hold-out is a
distance error, not a position error.  One run of plan -> simulate -> calibrate -> report ->
predict -> accuracy -> compare -> command -> datums on the bundled platform (2 stations), each
output grepped for the right nouns and for the wrong ones."""

from __future__ import annotations

import contextlib
import html
import io
import json
import re

import numpy as np
import pytest
import yaml
from instruments import scaled_ballbar

import gough_pin
from gough_pin.cli import main
from gough_pin.kinematics.workspace_sampling import random_feasible_poses
from gough_pin.measurement.measurements import READING_COLUMNS

POSES, STATIONS, HELD = 24, 2, 6


def _text_of(page: str) -> str:
    page = re.sub(r"<img[^>]*>|<script.*?</script>|<style.*?</style>", "", page, flags=re.S)
    return re.sub(r"\s+", " ", html.unescape(re.sub(r"<[^>]+>", " ", page)))


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """The outputs of every subcommand on one ballbar experiment: {name: stdout (+ stderr)}."""
    tmp = tmp_path_factory.mktemp("ballbar_outputs")
    bar = tmp / "bar.yaml"
    bar.write_text(yaml.safe_dump(scaled_ballbar(gough_pin.reference_geometry()).to_dict()))
    device = ["--device", "ballbar", "--targets", str(bar)]
    outputs, files = {}, {"dir": tmp}

    def call(name, argv, code=0):
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            assert main(argv) == code, (name, err.getvalue())
        outputs[name] = out.getvalue() + err.getvalue()

    call("plan", ["plan", "-n", str(POSES), *device, "--out", str(tmp / "plan.json")])
    call("simulate", ["simulate", "--plan", str(tmp / "plan.json"), *device, "--trials", "2",
                      "--out", str(tmp / "sim.json"), "--measurements-out",
                      str(tmp / "m.csv")])
    call("calibrate", ["calibrate", *device, "--measurements", str(tmp / "m.csv"),
                       "--holdout", str(HELD), "--out", str(tmp / "cal.urdf")])
    call("report", ["report", "--calibration", str(tmp / "cal.report.json"), "--out",
                    str(tmp / "cert.html"), "--map-points", "5"])
    outputs["certificate"] = _text_of((tmp / "cert.html").read_text())
    measured = np.loadtxt(tmp / "m.csv", delimiter=",", skiprows=1)[:5, :6]
    readings = tmp / "r.csv"
    readings.write_text(",".join(READING_COLUMNS) + "\n" + "\n".join(
        ",".join(repr(float(v)) for v in row) for row in measured) + "\n")
    call("predict", ["predict", "--model", str(tmp / "cal.urdf"), "--readings",
                     str(readings), "--out", str(tmp / "pred.csv")])
    call("accuracy", ["accuracy", "--counts", "24:24:8", *device, "--out",
                      str(tmp / "acc.json")])
    call("compare", ["compare", "-n", "20", "--methods", "random,convex-detmax", "--trials",
                     "2", *device, "--out", str(tmp / "cmp.json")])
    calibrated = gough_pin.Platform.from_geometry(gough_pin.Geometry.from_yaml(tmp / "cal.yaml"))
    poses = random_feasible_poses(calibrated, 4, seed=1)
    (tmp / "poses.csv").write_text("x,y,z,q1,q2,q3\n" + "\n".join(
        ",".join(repr(float(v)) for v in p) for p in poses) + "\n")
    gough_pin.reference_geometry().to_yaml(tmp / "drawing.yaml")
    call("command", ["command", "--model", str(tmp / "cal.urdf"), "--poses",
                     str(tmp / "poses.csv"), "--against", str(tmp / "drawing.yaml"), "--out",
                     str(tmp / "cmd.csv")])
    (tmp / "datums.yaml").write_text("base: {n1: [0.3, 0, 0], n2: [0, 0.3, 0], "
                                     "n3: [-0.3, -0.1, 0]}\n")
    (tmp / "nests.csv").write_text("frame,name,x,y,z\nbase,n1,0.3,0,0\nbase,n2,0,0.3,0\n"
                                   "base,n3,-0.3,-0.1,0\n")
    call("datums", ["datums", "--model", str(tmp / "cal.urdf"), "--datums",
                    str(tmp / "datums.yaml"), "--nests", str(tmp / "nests.csv"),
                    "--nest-noise", "1e-5", "--out", str(tmp / "customer.yaml")], code=2)
    return outputs, files


RECORDS = POSES * STATIONS


def test_plan_counts_distances_per_pose(run):
    out = run[0]["plan"]
    assert f"({STATIONS} distances per pose" in out and "rows per pose" not in out


def test_simulate_counts_poses_and_their_distances(run):
    out = run[0]["simulate"]
    assert f"2 trials x {POSES} poses ({RECORDS} distances: every pose at each station)" in out
    assert "held-out distance error" in out and "prediction error" not in out


def test_calibrate_counts_distances_and_holds_out_distances(run):
    out = run[0]["calibrate"]
    assert f"({'ballbar'} device, {RECORDS - HELD} distances," in out
    assert f"held-out {HELD} distances: rms distance error" in out
    assert "(the drawing: " in out and "fitted frame" not in out
    assert "position" not in out.split("held-out")[1].splitlines()[0]
    report = json.loads((run[1]["dir"] / "cal.report.json").read_text())
    assert report["gauge_frames"] == ["base", "platform"]


def test_the_report_holdout_counts_distances_not_poses(run):
    from gough_pin.calibration.certificate_report import _held_out_count
    from gough_pin.calibration.validation import holdout_rows

    holdout = json.loads((run[1]["dir"] / "cal.report.json").read_text())["holdout"]
    assert holdout["row_kind"] == "distance" and holdout["count"] == HELD
    assert "poses" not in holdout  # a ballbar row is one distance, not one pose
    assert holdout["rows"] == holdout_rows(RECORDS, HELD, 0, keep_at_least=2)[1].tolist()
    assert _held_out_count(holdout) == HELD
    assert _held_out_count({"poses": 3}) == 3  # a report written before "count"


def test_the_certificate_speaks_of_distances(run):
    text = run[0]["certificate"]
    for right in (f"distances measured {RECORDS}", "distances removed as outliers",
                  "base-side unknowns identified (c1_x .. c2_z)",
                  "platform-side unknowns identified (t_x .. t_z)",
                  "c{s}_*: the ballbar's table ball at station s", "Distance residuals",
                  "each distance (one reading of the bar", "Group tests of the fitted distances",
                  "smallest error of one distance", f"distances held out of the fit {HELD}",
                  "rms distance error, calibrated model", "A ballbar fixes neither the base"):
        assert right in text, right
    for wrong in ("poses measured", "device frame identified", "Pose residuals",
                  "each pose (its six", "poses held out", "in the fitted frame",
                  "rms prediction error", "one coordinate"):
        assert wrong not in text, wrong


def test_predict_counts_distances(run):
    assert ("predicted 10 distances of the ballbar (5 reading sets at each of 2 stations)"
            in run[0]["predict"])
    rows = (run[1]["dir"] / "pred.csv").read_text().splitlines()
    assert len(rows) == 1 + 10 and rows[0].endswith("station,d")


def test_accuracy_and_compare_say_their_frames_are_the_gauge_conventions(run):
    out = run[0]["accuracy"]
    assert ("note: the ballbar device does not fix the machine's base and platform frames "
            "(gauge)") in out
    assert "distinct: mean std / pose error" in out
    assert ("note: MC error: the mean |parameter error| of each ballbar-device calibration "
            "after aligning it to its simulated truth") in run[0]["compare"]


def test_command_and_datums_say_the_frames_are_free(run):
    out = run[0]["command"].splitlines()
    assert "largest correction against the drawing" in out[0] and "1 sigma" in out[0]
    assert out[1].startswith("note: a ballbar calibration does not fix the machine's base "
                             "and platform frames")
    err = run[0]["datums"].strip().splitlines()
    assert len(err) == 1 and "is a ballbar: it has no device frame" in err[0]
    assert not (run[1]["dir"] / "customer.yaml").exists()


def test_the_monte_carlo_figure_names_the_distance_error(run):
    """simulate --plot's right panel: a ballbar's held-out error is a distance error."""
    from gough_pin.calibration.device_experiments import device_monte_carlo
    from gough_pin.calibration.device_figures import device_monte_carlo_figure

    platform = gough_pin.Platform.from_geometry(gough_pin.reference_geometry())
    poses = np.array(json.loads((run[1]["dir"] / "plan.json").read_text())["poses"])
    held = random_feasible_poses(platform, 10, seed=3)
    result = device_monte_carlo(platform.geometry, scaled_ballbar(platform.geometry), poses, held,
                                trials=2, seed=1)
    axes = device_monte_carlo_figure(result, "ballbar").axes
    assert axes[1].get_ylabel().startswith("held-out distance error [")
    assert "prediction" not in axes[1].get_ylabel()
