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
    env = {**ENV, resources.MEMORY_LIMIT_ENV: "100M"}
    done, seconds = run(["simulate", "--plan", str(plan_file), "--trials", "50000", "--out",
                         "r.json"], tmp_path, env=env)
    line = one_line_error(done)
    assert "over the limit of 100 MB" in line and resources.MEMORY_LIMIT_ENV in line
    fits = int(line.split("at most ")[1].split(" trials")[0].replace(",", ""))
    # the figure it names is right: that many fit, one more does not
    budget = 100 * 2**20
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
    from gough_pin.calibration.simulation import simulate_experiments
    from gough_pin.calibration.validation import validated_identify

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
    from gough_pin.geometry import Geometry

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
