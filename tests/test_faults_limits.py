"""Issue 20: resources, plausibility of what is read back, and the smaller faults.

Each test makes its hostile input itself and checks the one-line refusal (exit 2, nothing
written) or the friendly result, against an independent figure where there is one (tracemalloc
peaks and the child's peak RSS for the memory estimates).
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
import yaml
from instruments import targets_file

import gough_pin
from gough_pin import resources
from gough_pin.cli import main
from tests.hexapods import geometry_file

CLI = [sys.executable, "-m", "gough_pin.cli"]
ENV = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}


def run(argv: list[str], cwd: Path, env: dict | None = None, timeout: float = 120
        ) -> tuple[subprocess.CompletedProcess, float]:
    """Run the CLI; also returns the child's CPU time [s] (user + system: what the refusal
    costs, whatever the load of the shared machine does to the wall clock)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    done = subprocess.run(CLI + argv, cwd=cwd, capture_output=True, text=True,
                          env=env or ENV, timeout=timeout)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return done, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def one_line_error(done: subprocess.CompletedProcess) -> str:
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    return lines[0]


@pytest.fixture(scope="module")
def plan_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("plan") / "plan.json"
    assert main(["plan", "--out", str(path)]) == 0
    return path


# ------------------------------------------------------------------------- resources
#: Generous: "refused in under a second" as the child's CPU time, Python start-up and the
#: package imports (about 1 s) included.
REFUSAL_S = 5.0


@pytest.mark.parametrize("trials", ["1e11", "100000000000", "1000000"])
def test_simulate_trials_that_cannot_fit_are_refused_at_once(tmp_path, plan_file, trials):
    done, seconds = run(["simulate", "--plan", str(plan_file), "--trials", trials, "--out",
                         "r.json"], tmp_path)
    line = one_line_error(done)
    assert f"at most {resources.MAX_TRIALS:,} trials" in line
    assert seconds < REFUSAL_S
    assert not list(tmp_path.iterdir())


def test_a_non_integer_trial_count_is_a_usage_error(tmp_path, plan_file):
    done, _ = run(["simulate", "--plan", str(plan_file), "--trials", "2.5", "--out", "r.json"],
                  tmp_path)
    assert done.returncode == 2 and "'2.5' is not an integer" in done.stderr
    assert "Traceback" not in done.stderr


def test_memory_over_the_budget_is_refused_with_the_limit_and_what_fits(tmp_path, plan_file):
    env = {**ENV, resources.MEMORY_LIMIT_ENV: "400M"}
    done, seconds = run(["simulate", "--plan", str(plan_file), "--trials", "50000", "--out",
                         "r.json"], tmp_path, env=env)
    line = one_line_error(done)
    assert "over the limit of 400 MB" in line and resources.MEMORY_LIMIT_ENV in line
    fits = int(line.split("at most ")[1].split(" trials")[0].replace(",", ""))
    # the figure it names is right: that many fit, one more does not
    budget = 400 * 2**20
    assert resources.monte_carlo_bytes(fits, 18) <= budget < resources.monte_carlo_bytes(
        fits + 1, 18)
    assert seconds < REFUSAL_S and not list(tmp_path.iterdir())
    # and the same request under the machine's own budget runs (the default budget is real)
    assert resources.memory_budget().bytes > resources.monte_carlo_bytes(2, 18)


@pytest.mark.parametrize("argv", [
    ["plan", "-n", "1000000", "--allow-repeats", "--out", "p.json"],
    ["compare", "-n", "1000000", "--out", "c.json"],
    ["compare", "-n", "18", "--trials", "1e7", "--out", "c.json"],
    ["accuracy", "--counts", "8:1000000:1", "--out", "a.json"],
    ["accuracy", "--counts", "8:90000:1", "--out", "a.json"],
])
def test_huge_plans_compares_and_curves_are_refused_at_once(tmp_path, argv):
    done, seconds = run(argv, tmp_path)
    line = one_line_error(done)
    assert "at most" in line and "work limit" in line
    assert seconds < REFUSAL_S and not list(tmp_path.iterdir())


def test_a_million_row_calibration_is_refused_before_it_is_parsed(tmp_path):
    measurements = tmp_path / "m.csv"
    row = "0.0,0.0,0.7,0.0,0.0,0.0,0.1,0.1,0.1,0.1,0.1,0.1\n"
    measurements.write_text("x,y,z,q1,q2,q3,L1,L2,L3,L4,L5,L6\n" + row * 1_000_000)
    done, seconds = run(["calibrate", "--measurements", str(measurements), "--out", "c.urdf"],
                        tmp_path)
    line = one_line_error(done)
    assert "1,000,000 rows" in line and f"at most {resources.MAX_CALIBRATION_ROWS:,}" in line
    assert seconds < REFUSAL_S
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.csv"]


def test_row_count_is_exact_for_files_with_and_without_a_final_newline(tmp_path):
    for text, rows in (("h\n", 0), ("h\n1\n2\n", 2), ("h\n1\n2", 2), ("", 0)):
        path = tmp_path / "f.csv"
        path.write_text(text)
        assert resources.count_data_rows(path) == rows
    assert resources.count_data_rows(tmp_path / "missing.csv") == 0


def _traced_peak(work) -> int:
    tracemalloc.start()
    try:
        work()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_monte_carlo_memory_estimate_bounds_the_measured_growth(platform, feasible_poses):
    """The per-trial bytes of the estimate against tracemalloc: an upper bound, not 2.5x
    over (numpy's arrays are traced).  24 poses: with fewer the fixed-size identification
    chunk hides the per-trial growth."""
    from gough_pin.calibration.monte_carlo import monte_carlo

    poses = feasible_poses[:24]
    small, large = 500, 2500
    peaks = [_traced_peak(lambda t=t: monte_carlo(platform, poses, trials=t, seed=1,
                                                   show_progress=False)) for t in (small, large)]
    measured = (peaks[1] - peaks[0]) / (large - small)
    estimated = (resources.monte_carlo_bytes(large, 24) - resources.monte_carlo_bytes(
        small, 24)) / (large - small)
    assert measured <= estimated <= 2.5 * measured, (measured, estimated)
    assert peaks[1] <= resources.monte_carlo_bytes(large, 24)


def test_calibration_memory_estimate_bounds_the_measured_growth(platform, feasible_poses):
    from gough_pin.calibration.validation import validated_identify
    from gough_pin.measurement.simulation import simulate_experiments

    def calibrate(rows: int) -> None:
        poses = feasible_poses[np.arange(rows) % 60]
        sim = simulate_experiments(platform.geometry, poses, 1, seed=2)
        validated_identify(platform, sim.measured_poses[0], sim.readings[0])

    small, large = 1000, 4000
    peaks = [_traced_peak(lambda r=r: calibrate(r)) for r in (small, large)]
    measured = (peaks[1] - peaks[0]) / (large - small)
    estimated = (resources.calibration_bytes(large) - resources.calibration_bytes(small)) / (
        large - small)
    assert measured <= estimated <= 2.5 * measured, (measured, estimated)


def _child_peak_rss(argv: list[str], cwd: Path) -> int:
    """Peak RSS [bytes] of one CLI run in a fresh child (getrusage of a grandchild-free
    process: run it through a small wrapper so earlier children do not count)."""
    wrapper = ("import resource, subprocess, sys; subprocess.run(sys.argv[1:], check=True); "
               "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)")
    done = subprocess.run([sys.executable, "-c", wrapper, *CLI, *argv], cwd=cwd, env=ENV,
                          capture_output=True, text=True, timeout=300, check=True)
    return int(done.stdout.strip().splitlines()[-1]) * 1024


def test_plan_memory_estimate_bounds_the_measured_rss_growth(tmp_path):
    """Pinocchio's allocations are not traced: the plan estimate is checked on the child's
    peak RSS, which also grew with N² before (the identifiability SVD's U)."""
    small, large = 2000, 8000
    peaks = [_child_peak_rss(["plan", "-n", str(n), "--allow-repeats", "--out", f"p{n}.json"],
                             tmp_path) for n in (small, large)]
    measured = (peaks[1] - peaks[0]) / (large - small)
    estimated = (resources.plan_bytes(large) - resources.plan_bytes(small)) / (large - small)
    assert 0 < measured <= estimated <= 2.5 * measured, (measured, estimated)


def test_the_budget_follows_memavailable_and_the_override(monkeypatch):
    monkeypatch.delenv(resources.MEMORY_LIMIT_ENV, raising=False)
    available = resources.available_bytes()
    with open("/proc/meminfo") as stream:
        kib = next(int(line.split()[1]) for line in stream if line.startswith("MemAvailable"))
    assert abs(available - 1024 * kib) < 0.2 * available  # it moves, but not that much
    assert resources.memory_budget().bytes == pytest.approx(
        resources.MEMORY_FRACTION * available, rel=0.2)
    monkeypatch.setenv(resources.MEMORY_LIMIT_ENV, "2G")
    assert resources.memory_budget().bytes == 2 * 2**30
    monkeypatch.setenv(resources.MEMORY_LIMIT_ENV, "lots")
    with pytest.raises(gough_pin.errors.ResourceLimitError, match="GOUGH_PIN_MEMORY_LIMIT"):
        resources.memory_budget()


# ------------------------------------------------------------------ perturbation scale
@pytest.mark.parametrize("name", ["scaled_0.01", "scaled_100"])
def test_a_perturbation_beyond_the_platform_scale_is_one_line(tmp_path, name):
    """The limit follows the platform: 0.25 x the stroke of a 100x smaller or larger one."""
    from gough_pin.kinematics.geometry import Geometry

    geometry = Geometry.from_yaml(geometry_file(name))
    platform = gough_pin.load_platform(geometry_file(name))
    plan = tmp_path / "plan.json"
    assert main(["plan", "--urdf", str(geometry_file(name)), "--out", str(plan)]) == 0
    limit = 0.25 * geometry.stroke_m
    for perturbation in (3 * limit, 10 * platform.length_scale_m):
        done, _ = run(["simulate", "--urdf", str(geometry_file(name)), "--plan", str(plan),
                       "--trials", "4", "--perturbation", repr(perturbation), "--out", "r.json"],
                      tmp_path)
        line = one_line_error(done)
        assert "--perturbation" in line and "stroke" in line
    assert not (tmp_path / "r.json").exists()
    # a perturbation of the platform's own scale (1 % of the stroke) runs
    done, _ = run(["simulate", "--urdf", str(geometry_file(name)), "--plan", str(plan),
                   "--trials", "4", "--perturbation", repr(0.01 * geometry.stroke_m),
                   "--out", "r.json"], tmp_path)
    assert done.returncode == 0, done.stderr



def test_a_zero_perturbation_needs_an_explicit_prior(tmp_path, plan_file):
    """The default prior std is perturbation / sqrt(3): zero would be an infinite weight on
    the drawing (a NaN fit and a traceback before); with --prior-std the study runs."""
    base = ["simulate", "--plan", str(plan_file), "--trials", "2", "--perturbation", "0",
            "--out", "r.json"]
    line = one_line_error(run(base, tmp_path)[0])
    assert "--perturbation 0" in line and "--prior-std" in line
    assert not (tmp_path / "r.json").exists()
    done, _ = run(base + ["--prior-std", "1e-3"], tmp_path)
    assert done.returncode == 0, done.stderr

# ------------------------------------------------------- plausibility of what is read back
@pytest.fixture(scope="module")
def points_setup(tmp_path_factory):
    """A points-device plan, simulated measurements, and the calibrated model with its
    device file (the thing predict reads back)."""
    folder = tmp_path_factory.mktemp("points")
    targets = targets_file(folder, gough_pin.load_platform().geometry)
    plan = folder / "plan.json"
    assert main(["plan", "-n", "30", "--device", "points", "--targets", str(targets),
                 "--out", str(plan)]) == 0
    measured = folder / "measured.csv"
    assert main(["simulate", "--plan", str(plan), "--device", "points", "--targets",
                 str(targets), "--trials", "2", "--perturbation", "1e-3", "--out",
                 str(folder / "r.json"), "--measurements-out", str(measured)]) == 0
    model = folder / "cal.urdf"
    assert main(["calibrate", "--device", "points", "--targets", str(targets),
                 "--measurements", str(measured), "--out", str(model)]) == 0
    readings = folder / "readings.csv"
    from gough_pin.measurement.device_measurements import read_points_csv

    values, _ = read_points_csv(measured)
    readings.write_text("L1,L2,L3,L4,L5,L6\n" + "\n".join(
        ",".join(repr(float(v)) for v in row) for row in values[:5]) + "\n")
    return {"folder": folder, "targets": targets, "measured": measured, "model": model,
            "readings": readings}


def _tampered(setup, tmp_path, edit) -> Path:
    """A copy of the calibrated model whose device file went through ``edit(data)``."""
    import shutil

    folder = setup["folder"]
    for name in ("cal.urdf", "cal.closures.yaml", "cal.yaml", "cal.device.yaml"):
        shutil.copy(folder / name, tmp_path / name)
    path = tmp_path / "cal.device.yaml"
    data = yaml.safe_load(path.read_text())
    edit(data)
    path.write_text(yaml.safe_dump(data, default_flow_style=None))
    return tmp_path / "cal.urdf"


def _set(key, value):
    def edit(data):
        data[key] = value(data[key]) if callable(value) else value
    return edit


TAMPERINGS = {
    "scaled frame": (_set("device_from_base", lambda m: (2.5 * np.array(m)).tolist()),
                     "device_from_base", "not a rigid transform"),
    "all-zero frame": (_set("device_from_base", [[0.0] * 4] * 4), "device_from_base",
                       "not a rigid transform"),
    "mirrored frame": (_set("device_from_base", lambda m: (np.diag([1, 1, -1, 1]) @ np.array(
        m)).tolist()), "device_from_base", "mirror"),
    "sheared frame": (_set("device_from_base", lambda m: (np.array(m) + np.array(
        [[0, 1e-3, 0, 0]] + [[0] * 4] * 3)).tolist()), "device_from_base", "orthonormal"),
    "last row": (_set("device_from_base", lambda m: m[:3] + [[0.0, 0.0, 1.0, 1.0]]),
                 "device_from_base", "last row"),
    "strings in the frame": (_set("device_from_base", lambda m: [["a"] * 4] + m[1:]),
                             "device_from_base", "4x4 matrix of numbers"),
    "ragged frame": (_set("device_from_base", lambda m: [m[0][:3]] + m[1:]),
                     "device_from_base", "4x4 matrix of numbers"),
    "gains as a mapping": (_set("encoder_gains", {"leg1": 0.0}), "encoder_gains", "6 numbers"),
    "five gains": (_set("encoder_gains", [0.0] * 5), "encoder_gains", "6 numbers"),
    "negative stroke gain": (_set("encoder_gains", [-1.5] + [0.0] * 5), "encoder_gains",
                             "negative stroke"),
    "absurd gain": (_set("encoder_gains", [0.0] * 5 + [0.2]), "encoder_gains", "leg 6"),
    "boolean gain": (_set("encoder_gains", [True] + [0.0] * 5), "encoder_gains", "6 numbers"),
    "string targets": (_set("targets", lambda t: [["x", 0, 0]] + t[1:]), "targets",
                       "[x, y, z] numbers"),
}


@pytest.mark.parametrize("case", sorted(TAMPERINGS))
def test_predict_refuses_a_tampered_device_file_naming_file_and_key(points_setup, tmp_path,
                                                                     capsys, case):
    edit, key, what = TAMPERINGS[case]
    model = _tampered(points_setup, tmp_path, edit)
    out = tmp_path / "pred.csv"
    code = main(["predict", "--model", str(model), "--readings", str(points_setup["readings"]),
                 "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1, err
    assert "cal.device.yaml" in err and f"'{key}'" in err and what in err, err
    assert not out.exists()


def test_predict_accepts_the_file_calibrate_wrote_and_small_negative_gains(points_setup,
                                                                          tmp_path, capsys):
    """The other side: the untouched file, a rigid transform rounded to 12 digits, and
    legal gains of either sign (an encoder that over-reads by 300 ppm)."""
    def edit(data):
        data["device_from_base"] = np.round(np.array(data["device_from_base"]), 12).tolist()
        data["encoder_gains"] = [-3e-4, 2e-4, 0.0, 0.0, 1e-5, -0.049]

    for model in (points_setup["model"], _tampered(points_setup, tmp_path, edit)):
        out = tmp_path / "pred.csv"
        assert main(["predict", "--model", str(model), "--readings",
                     str(points_setup["readings"]), "--out", str(out)]) == 0
        assert out.exists()
        out.unlink()
    capsys.readouterr()


def test_rigid_transform_check_against_random_rotations():
    """Random rotations (pinocchio's exp map) pass; any non-unit scale, shear or mirror of
    them beyond the tolerance fails."""
    import pinocchio as pin

    from gough_pin.errors import MeasurementError
    from gough_pin.measurement.devices import RIGID_TOLERANCE, check_rigid_transform

    rng = np.random.default_rng(3)
    for _ in range(200):
        matrix = pin.exp6(pin.Motion(rng.normal(size=6))).homogeneous
        check_rigid_transform(matrix, "test")
        bad = matrix.copy()
        bad[:3, :3] = bad[:3, :3] @ np.diag(1 + rng.choice([-1, 1], 3) * rng.uniform(
            10 * RIGID_TOLERANCE, 0.5, 3))
        with pytest.raises(MeasurementError):
            check_rigid_transform(bad, "test")
        mirror = matrix.copy()
        mirror[:3, 0] *= -1
        with pytest.raises(MeasurementError, match="mirror"):
            check_rigid_transform(mirror, "test")


def _points_rows(setup, indices) -> Path:
    from gough_pin.measurement.device_measurements import read_points_csv, write_points_csv

    readings, rows = read_points_csv(setup["measured"])
    path = setup["folder"] / f"subset_{len(indices)}_{len(set(indices))}.csv"
    write_points_csv(path, readings[indices], rows[indices])
    return path


@pytest.mark.parametrize("indices", [[0, 1], [4] * 30], ids=["2 poses", "one row x30"])
def test_a_points_calibration_the_data_cannot_carry_is_refused(points_setup, tmp_path, capsys,
                                                               indices):
    measured = _points_rows(points_setup, indices)
    out = tmp_path / "cal.urdf"
    code = main(["calibrate", "--device", "points", "--targets", str(points_setup["targets"]),
                 "--measurements", str(measured), "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert f"{len(set(indices))} distinct pose(s)" in err[0] and "at least" in err[0]
    assert not list(tmp_path.iterdir())


def test_points_rank_rule_both_sides(points_setup, tmp_path, capsys):
    """Enough distinct poses but rank-deficient data (pure vertical translations: a and b of
    each leg are confounded when R = I): with the drawing's prior the MAP fit is written, the
    missed combinations as warnings; without a prior it is refused.  Full-rank data (the
    30-pose plan) are written without a prior too."""
    import json

    from gough_pin.cli.devices import minimum_device_poses

    platform = gough_pin.load_platform()
    home = platform.geometry.home_pose
    lifts = np.linspace(-0.3, 0.3, 12) * platform.geometry.stroke_m
    poses = np.array([home + [0, 0, dz, 0, 0, 0] for dz in lifts])
    poses = poses[platform.feasibility(poses).feasible]
    assert len(poses) >= 8
    # the drawing's robot measured without noise: it moves without rotating (R = I)
    from gough_pin.measurement.device_measurements import write_points_csv
    from gough_pin.measurement.devices import PointsDevice, read_targets

    device = PointsDevice(read_targets(points_setup["targets"]))
    measured = tmp_path / "lifts.csv"
    write_points_csv(measured, platform.inverse_kinematics(poses), device.measure(poses))
    targets = ["--device", "points", "--targets", str(points_setup["targets"])]
    capsys.readouterr()
    assert main(["calibrate", *targets, "--measurements", str(measured), "--out",
                 str(tmp_path / "prior.urdf")]) == 0
    report = json.loads((tmp_path / "prior.report.json").read_text())
    unknowns = len(report["unknowns"]) - report["gauge_dimension"]
    assert len(poses) >= minimum_device_poses(unknowns, 9)
    assert report["rank"] < unknowns and report["warnings"]
    assert "not determined by these poses" in capsys.readouterr().err
    code = main(["calibrate", *targets, "--measurements", str(measured), "--prior-std", "none",
                 "--out", str(tmp_path / "none.urdf")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert f"determine {report['rank']} of the {unknowns}" in err[0]
    assert not (tmp_path / "none.urdf").exists() and not (tmp_path / "none.yaml").exists()
    assert main(["calibrate", *targets, "--measurements", str(points_setup["measured"]),
                 "--prior-std", "none", "--out", str(tmp_path / "full.urdf")]) == 0
    full = json.loads((tmp_path / "full.report.json").read_text())
    assert full["rank"] == unknowns


# -------------------------------------------------------------- the lower tail of chi2
PESSIMISTIC = ["--position-noise", "1e-2", "--reading-noise", "1e-2", "--angle-noise-deg", "10"]
PESSIMISTIC_POINTS = PESSIMISTIC[:4]


def test_a_noise_model_1000x_too_pessimistic_is_flagged_inverse_method(tmp_path, plan_file,
                                                                      capsys):
    measured = tmp_path / "m.csv"
    assert main(["simulate", "--plan", str(plan_file), "--trials", "2", "--out",
                 str(tmp_path / "r.json"), "--measurements-out", str(measured)]) == 0
    capsys.readouterr()
    assert main(["calibrate", "--measurements", str(measured), "--out",
                 str(tmp_path / "right.urdf")]) == 0
    assert "less noisy" not in capsys.readouterr().err
    assert main(["calibrate", "--measurements", str(measured), *PESSIMISTIC, "--out",
                 str(tmp_path / "wrong.urdf")]) == 0
    err = capsys.readouterr().err
    assert "far less noisy than the stated noise" in err
    report = yaml.safe_load((tmp_path / "wrong.report.json").read_text())
    assert any("far less noisy" in w for w in report["warnings"])
    # the figure it quotes is the fit's own lower tail
    from scipy.stats import chi2

    validation = report["validation"]
    assert chi2.cdf(validation["chi2"], validation["dof"]) < 1e-6


def test_a_noise_model_1000x_too_pessimistic_is_flagged_device_fit(points_setup, tmp_path,
                                                                  capsys):
    base = ["calibrate", "--device", "points", "--targets", str(points_setup["targets"]),
            "--measurements", str(points_setup["measured"])]
    assert main(base + ["--out", str(tmp_path / "right.urdf")]) == 0
    assert "less noisy" not in capsys.readouterr().err
    # a points device measures no angles: --angle-noise-deg is refused with it
    assert main(base + PESSIMISTIC_POINTS + ["--out", str(tmp_path / "wrong.urdf")]) == 0
    assert "far less noisy than the stated noise" in capsys.readouterr().err
    report = yaml.safe_load((tmp_path / "wrong.report.json").read_text())
    assert any("less noisy" in w for w in report["warnings"])
    # chi2 counts the prior's term too (one validation): the data's part is the one 1000x
    # too small per row, and the warning's figure is the fit's own lower tail
    from scipy.stats import chi2

    validation = report["validation"]
    assert validation["chi2_data"] / validation["data_rows"] < 1e-3
    assert chi2.cdf(report["chi2_per_dof"] * report["dof"], report["dof"]) < 1e-6


def test_lower_tail_against_a_simulated_chi_square():
    """lower_tail_p is the chi-square CDF: the fraction of simulated chi2(nu) draws below a
    value, and the warning fires exactly below the threshold."""
    from gough_pin.calibration.validation import (
        TOO_GOOD_P_VALUE,
        lower_tail_p,
        too_good_warning,
    )

    rng = np.random.default_rng(5)
    for dof in (3, 40, 400):
        draws = (rng.normal(size=(20000, dof)) ** 2).sum(axis=1)
        for value in np.quantile(draws, [0.01, 0.3, 0.9]):
            assert abs(lower_tail_p(value, dof) - np.mean(draws <= value)) < 0.01
    assert too_good_warning(400.0, 400) is None
    assert too_good_warning(0.016 * 400, 400) is not None
    assert lower_tail_p(0.016 * 400, 400) < TOO_GOOD_P_VALUE


# ------------------------------------------------------------------------ empty batches
BATCH_APIS = ["inverse_kinematics", "configuration", "inverse_jacobian", "jacobian",
              "conditioning", "is_feasible", "forward_kinematics", "forward_kinematics_batch"]


@pytest.mark.parametrize("name", BATCH_APIS)
def test_batch_apis_take_an_empty_batch(platform, name):
    """A (0, 6) batch gives an empty result shaped like a one-row batch's, minus the row."""
    method = getattr(platform, name)
    home = platform.geometry.home_pose
    one = np.asarray(method(platform.inverse_kinematics(home[None]) if "forward" in name
                            else home[None]))
    empty = np.asarray(method(np.zeros((0, 6))))
    assert empty.shape == (0, *one.shape[1:])


def test_solvers_and_feasibility_take_an_empty_batch(platform):
    for result in (platform.solve_forward_batch(np.zeros((0, 6))),
                   platform.solve_by_continuation(np.zeros((0, 6)))):
        assert result.poses.shape == (0, 6) and result.converged.shape == (0,)
    assert platform.feasibility(np.zeros((0, 6))).feasible.shape == (0,)


@pytest.mark.parametrize("q", [np.zeros(0), np.zeros(24), np.zeros((2, 25)),
                               np.full(25, np.nan)])
def test_configuration_apis_refuse_a_wrong_q_in_one_line(platform, q):
    from gough_pin.errors import PoseError

    for call in (platform.pose_from_configuration, platform.closure_residual,
                 platform.constraint_jacobian):
        with pytest.raises(PoseError, match="configuration q") as caught:
            call(q)
        assert "\n" not in str(caught.value)


# ---------------------------------------------------------------------------- the viewer
def _server_of(parent: int) -> int | None:
    """PID of the gough_pin meshcat server started by process ``parent`` (from /proc)."""
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            command = (entry / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"gough_pin.viewer.meshcat_server" in command and str(parent).encode() in command:
            return int(entry.name)
    return None


def test_a_live_view_whose_server_dies_exits_with_one_line(tmp_path):
    import signal

    process = subprocess.Popen(CLI + ["view", "--port", "7400"], cwd=tmp_path, env=ENV,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert "meshcat viewer at" in process.stdout.readline()
        server = _server_of(process.pid)
        assert server is not None
        os.kill(server, signal.SIGKILL)
        code = process.wait(timeout=30)
        err = process.stderr.read().strip().splitlines()
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert code == 2 and len(err) == 1, err
    assert "meshcat server" in err[0] and f"pid {server}" in err[0] and "-9" in err[0]


def _listening(port: int) -> set[str]:
    """Local addresses listening on ``port`` (IPv4 and IPv6, from /proc/net)."""
    found = set()
    for name, width in (("tcp", 8), ("tcp6", 32)):
        for line in Path(f"/proc/net/{name}").read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            address, hex_port = local.split(":")
            if state == "0A" and int(hex_port, 16) == port:
                found.add(f"{name}:{address[:width]}")
    return found


def test_the_viewer_serves_on_ipv6_loopback_only(platform):
    import urllib.request
    from urllib.parse import urlparse

    from gough_pin.viewer.viz import PlatformViewer

    with PlatformViewer(platform, host="::1", port=7450) as viewer:
        url = viewer.url
        assert url.startswith("http://[::1]:")
        with urllib.request.urlopen(url, timeout=10) as response:  # noqa: S310 - loopback
            assert response.status == 200 and b"meshcat" in response.read().lower()
        port = urlparse(url).port
        loopback6 = "tcp6:" + "0" * 24 + "01000000"
        assert _listening(port) == {loopback6}  # ::1 only: not 0.0.0.0, not ::
        zmq_port = urlparse(viewer.server.zmq_url.replace("tcp://", "http://")).port
        assert _listening(zmq_port) == {loopback6}
        viewer.display(platform.geometry.home_pose)  # the ZeroMQ link over IPv6 works


@pytest.mark.parametrize("host", ["nosuchhost.invalid", "local host"])
def test_a_host_name_is_refused_naming_the_option(tmp_path, host):
    done, _ = run(["view", "--host", host, "--seconds", "1"], tmp_path)
    line = one_line_error(done)
    assert "--host" in line and "IP address" in line


def test_gls_covariance_equals_the_explicit_sum(platform, feasible_poses):
    """The BLAS form of the GLS normal matrix against the plain sum over poses."""
    from gough_pin.measurement.covariance import gls_covariance, pose_covariances
    from gough_pin.measurement.jacobian import leg_jacobians, pose_major_rows
    from gough_pin.measurement.prior import default_prior_std
    from gough_pin.measurement.simulation import PAPER_NOISE

    poses = feasible_poses[:40]
    prior = default_prior_std(platform.geometry)
    full = pose_major_rows(leg_jacobians(platform.geometry, poses))
    covariances = pose_covariances(platform.geometry, poses, PAPER_NOISE)
    normal = sum(j.T @ np.linalg.solve(v, j) for j, v in zip(full, covariances))
    expected = np.linalg.inv(normal + np.diag(1.0 / prior**2))
    got = gls_covariance(platform.geometry, poses, PAPER_NOISE, prior)
    assert np.allclose(got, expected, rtol=1e-8, atol=1e-8 * np.abs(expected).max())


def test_a_long_fit_is_announced_with_its_expected_time(capsys):
    from gough_pin.cli import announce_long_fit

    announce_long_fit(resources.LONG_CALIBRATION_ROWS - 1)
    assert capsys.readouterr().err == ""
    announce_long_fit(50_000)
    expected = 50_000 * resources.CALIBRATION_SECONDS_PER_ROW
    assert capsys.readouterr().err == f"calibrate: 50,000 rows: expect about {expected:.0f} s\n"


def test_identifiability_is_unchanged_without_the_full_u(platform, feasible_poses):
    """The reduced SVD gives the same report as the full one (which cost N² memory), with
    fewer poses than parameters too (V must stay 7 x 7)."""
    from gough_pin.measurement.covariance import row_variances
    from gough_pin.measurement.identifiability import identifiability
    from gough_pin.measurement.jacobian import leg_jacobians
    from gough_pin.measurement.prior import default_prior_std
    from gough_pin.measurement.simulation import PAPER_NOISE

    prior = default_prior_std(platform.geometry)
    for n in (3, 7, 60):
        poses = feasible_poses[:n]
        report = identifiability(platform.geometry, poses, prior, estimator="per-leg")
        jac = leg_jacobians(platform.geometry, poses)
        scaled = jac / np.sqrt(row_variances(platform.geometry, poses, PAPER_NOISE))[:, :, None] * \
            prior.reshape(6, 7)[:, None, :]
        for leg in range(6):
            _, sigma, vt = np.linalg.svd(scaled[leg], full_matrices=True)
            full = np.zeros(7)
            full[: sigma.size] = sigma
            ratio = np.sqrt(np.einsum("ki,k,ki->i", vt, 1.0 / (1.0 + full**2), vt))
            assert np.allclose(report.std_ratio.reshape(6, 7)[leg], ratio, rtol=1e-10)


def test_a_device_calibration_beyond_its_limit_is_refused_before_it_is_parsed(points_setup,
                                                                            tmp_path):
    """The forward fit costs about 30 ms a pose: 20 000 poses are refused at once."""
    measured = tmp_path / "big.csv"
    header = "L1,L2,L3,L4,L5,L6," + ",".join(f"p{j}{a}" for j in (1, 2, 3) for a in "xyz")
    measured.write_text(header + "\n" + ("0.1," * 14 + "0.1\n") * 20_000)
    done, seconds = run(["calibrate", "--device", "points", "--targets",
                         str(points_setup["targets"]), "--measurements", str(measured),
                         "--out", "c.urdf"], tmp_path)
    line = one_line_error(done)
    assert "20,000 poses, points device" in line
    assert f"at most {resources.MAX_DEVICE_CALIBRATION_ROWS:,}" in line
    assert seconds < REFUSAL_S and sorted(p.name for p in tmp_path.iterdir()) == ["big.csv"]


@pytest.mark.slow
def test_device_calibration_memory_estimate_bounds_the_measured_growth(platform,
                                                                       feasible_poses):
    from gough_pin.calibration.forward_identification import forward_identify
    from gough_pin.measurement.devices import PointsDevice
    from gough_pin.measurement.simulation import NoiseModel

    g = platform.geometry
    radius = 0.8 * float(np.linalg.norm(g.platform_anchors[:, :2], axis=1).max())
    device = PointsDevice(np.array([[radius * np.cos(a), radius * np.sin(a),
                                     0.05 * g.length_scale_m]
                                    for a in np.radians([0.0, 120.0, 240.0])]))
    rng = np.random.default_rng(0)

    def fit(rows: int) -> None:
        poses = feasible_poses[np.arange(rows) % 200]
        measured = device.measure(poses) + rng.normal(0.0, 1e-5, (rows, 9))
        forward_identify(g, device, platform.inverse_kinematics(poses), measured,
                         NoiseModel(distribution="gaussian"))

    small, large = 200, 600
    peaks = [_traced_peak(lambda r=r: fit(r)) for r in (small, large)]
    measured = (peaks[1] - peaks[0]) / (large - small)
    estimated = (resources.device_calibration_bytes(large, 9, 57)
                 - resources.device_calibration_bytes(small, 9, 57)) / (large - small)
    assert measured <= estimated <= 2.5 * measured, (measured, estimated)
