"""A Monte Carlo survives failing trials: they are counted and reported, fatal only when most
fail (a small hexapod whose perturbation sometimes makes the commanded readings unreachable)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hexapods import HEXAPODS, geometry_file, scaled

import gough_pin
from gough_pin.calibration.device_experiments import device_monte_carlo
from gough_pin.calibration.monte_carlo import mean_interval, monte_carlo
from gough_pin.cli import main
from gough_pin.design.planner import plan
from gough_pin.errors import ForwardKinematicsError
from gough_pin.kinematics.workspace_sampling import random_feasible_poses
from gough_pin.measurement.devices import PointsDevice
from gough_pin.measurement.simulation import simulate_experiments
from gough_pin.studies.compare import compare_methods


@pytest.fixture(scope="module")
def small():
    """The bundled platform at 1/100 scale (legs of a few mm) and an 18-pose plan."""
    platform = gough_pin.Platform.from_geometry(HEXAPODS["scaled_0.01"]())
    return platform, plan(platform, 18).poses


def test_failed_trials_are_counted_not_fatal(small):
    platform, poses = small
    perturbation = 0.05 * platform.geometry.length_scale_m
    # independent count: the same seeded robots, forward kinematics checked directly
    sim = simulate_experiments(platform.geometry, poses, 200, seed=0,
                               perturbation_m=perturbation, allow_failures=True)
    unreachable = int((~sim.reached).sum())
    assert 0 < unreachable < 100
    with pytest.raises(ForwardKinematicsError):  # the one-experiment simulation still refuses
        simulate_experiments(platform.geometry, poses, 200, seed=0, perturbation_m=perturbation)
    study = monte_carlo(platform, poses, trials=200, seed=0, perturbation_m=perturbation)
    assert study.failed_trials >= unreachable
    assert study.errors_after.shape == (study.completed_trials, 42)
    assert study.after_mean < study.before_mean
    summary = study.to_dict()
    assert summary["failed_trials"] == study.failed_trials
    low, high = summary["after_mean_ci95_m"]
    assert low < study.after_mean < high


def test_most_trials_failing_is_fatal(small):
    platform, poses = small
    with pytest.raises(ForwardKinematicsError, match=r"of 100 trials failed"):
        monte_carlo(platform, poses, trials=100, seed=0,
                    perturbation_m=0.2 * platform.geometry.length_scale_m)


def test_simulate_reports_failed_trials_on_stderr_and_in_the_report(small, tmp_path, capsys):
    platform, poses = small
    plan_path = tmp_path / "plan.json"
    assert main(["plan", "--urdf", str(geometry_file("scaled_0.01")), "-n", "18", "--out",
                 str(plan_path)]) == 0
    report = tmp_path / "sim.json"
    perturbation = 0.05 * platform.geometry.length_scale_m
    assert main(["simulate", "--urdf", str(geometry_file("scaled_0.01")), "--plan",
                 str(plan_path), "--trials", "200", "--perturbation", str(perturbation),
                 "--out", str(report)]) == 0
    err = capsys.readouterr().err
    failed = json.loads(report.read_text())["failed_trials"]
    assert failed > 0
    assert f"{failed} of 200 trials failed" in err


def test_compare_survives_failing_trials():
    # a 5 mm perturbation on a platform with 80 mm legs (the old absolute default; the
    # default is now relative to the platform): some robots cannot reach the commanded
    # readings; every method's row still has its Monte Carlo, with the count
    platform = gough_pin.Platform.from_geometry(scaled(0.12))
    rows, _ = compare_methods(platform, 18, methods=("random", "detmax"), trials=60,
                              perturbation_m=5e-3)
    assert not any(r.failed for r in rows)
    assert all(0 < r.mc_failed_trials < 30 for r in rows)
    assert all(np.isfinite(r.mc_mean_m) for r in rows)


def test_device_monte_carlo_counts_failed_trials(small):
    platform, poses = small
    g = platform.geometry
    targets = np.array([[0.2, 0.0, 0.04], [-0.1, 0.18, 0.04], [-0.1, -0.18, 0.04]]) * \
        g.length_scale_m
    held = random_feasible_poses(platform, 5, seed=2)
    study = device_monte_carlo(g, PointsDevice(targets), poses, held, trials=30, seed=0,
                               perturbation_m=0.05 * g.length_scale_m)
    assert 0 < study.failed_trials < 15
    assert len(study.after_m) == 30 - study.failed_trials
    assert study.as_dict()["failed_trials"] == study.failed_trials
    with pytest.raises(ForwardKinematicsError, match="trials failed"):
        device_monte_carlo(g, PointsDevice(targets), poses, held, trials=10, seed=0,
                           perturbation_m=0.3 * g.length_scale_m)


def test_mean_interval_covers_the_mean_at_its_level():
    # brute force: the 95 % interval of the mean of 50 draws (uniform, like a per-trial mean
    # error: not skewed) covers the true mean 95 % of the time
    rng = np.random.default_rng(0)
    covered = [low <= 0.5 <= high for low, high in
               (mean_interval(rng.uniform(0.0, 1.0, 50)) for _ in range(4000))]
    assert np.mean(covered) == pytest.approx(0.95, abs=0.015)


def test_compare_gives_intervals_and_paired_differences(platform):
    rows, _ = compare_methods(platform, 18, methods=("random", "detmax"), trials=40)
    first, second = rows
    assert first.mc_failed_trials == second.mc_failed_trials == 0
    assert first.mc_paired_difference_m == 0.0
    # on the same trials the mean of the differences is the difference of the means
    assert second.mc_paired_difference_m == pytest.approx(second.mc_mean_m - first.mc_mean_m,
                                                          rel=1e-9)
    low, high = second.mc_paired_difference_ci95_m
    assert low < second.mc_paired_difference_m < high
    assert high < 0  # the D-optimal plan beats random poses, resolved by 40 paired trials
    assert first.mc_mean_ci95_m[0] < first.mc_mean_m < first.mc_mean_ci95_m[1]
    # the Markdown table (README's comparison) carries both intervals, in mm
    from gough_pin.studies.compare import markdown_table

    table = markdown_table(rows).splitlines()
    cells = [c.strip() for c in table[3].strip("|").split("|")]
    assert cells[-2] == f"[{second.mc_mean_ci95_m[0] * 1e3:.4f}, " \
                        f"{second.mc_mean_ci95_m[1] * 1e3:.4f}]"
    assert cells[-1].startswith(f"{second.mc_paired_difference_m * 1e3:+.4f} [")
    assert "(reference)" in table[2]
