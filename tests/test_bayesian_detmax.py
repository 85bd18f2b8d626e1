"""Bayesian D through the package's one rounding + DETMAX (gough_pin.design.exact with a prior
information matrix), checked against computations that share nothing with it: log det of
F'F + S^-2 from scratch with numpy, every single swap tried by brute force, an exhaustive search
on a small candidate set, a greedy start that recomputes every determinant."""

from __future__ import annotations

import itertools
import os
import sys

import numpy as np
import pytest

import gough_pin
from gough_pin.design.bayesian import bayesian_design, plan_bayesian, prior_precision, whitened_rows
from gough_pin.design.exact import detmax, greedy_design
from gough_pin.design.information import BlockFactorSet, CandidateSet
from gough_pin.design.planner import make_candidates
from gough_pin.errors import DesignError
from gough_pin.kinematics.platform import Platform
from gough_pin.measurement.covariance import gls_covariance
from gough_pin.measurement.prior import default_prior_std

sys.path.insert(0, os.path.dirname(__file__))
from hexapods import ANY_HEXAPODS, HEXAPODS  # noqa: E402

PLATFORMS = {
    "bundled": lambda: gough_pin.load_platform().geometry,
    "telescope": HEXAPODS["telescope"],
    "small_instrument": ANY_HEXAPODS["small_instrument"],
}


@pytest.fixture(scope="module", params=list(PLATFORMS))
def problem(request):
    """A platform, 64 corners + 60 random candidates, their whitened rows and the default
    prior precision."""
    platform = Platform.from_geometry(PLATFORMS[request.param]())
    pool = make_candidates(platform, "corners+random:60", seed=1)
    rows = whitened_rows(platform.geometry, pool.poses)
    prior_std = default_prior_std(platform.geometry)
    return platform, pool, rows, prior_std, prior_precision(prior_std)


def scratch_log_det(rows: np.ndarray, precision: np.ndarray, indices) -> float:
    """log det(sum_k F_k^T F_k + P), from the stacked rows, no rank updates."""
    stacked = rows[np.asarray(indices, dtype=int)].reshape(-1, rows.shape[2])
    sign, value = np.linalg.slogdet(stacked.T @ stacked + precision)
    assert sign > 0
    return float(value)


def best_single_swap(rows: np.ndarray, precision: np.ndarray, design: np.ndarray) -> float:
    """The best log det over every (design point -> outside candidate) swap, recomputed."""
    outside = np.setdiff1d(np.arange(rows.shape[0]), design)
    best = -np.inf
    for position in range(design.size):
        for k in outside:
            trial = design.copy()
            trial[position] = k
            best = max(best, scratch_log_det(rows, precision, trial))
    return best


def check_one_exchange_optimum(problem, method: str) -> None:
    """The method ends where no single swap raises log det(F'F + S^-2) (brute force), with
    the value it reports equal to the numpy one and to -log det of the GLS posterior
    covariance of the chosen poses (measurement.covariance, explicit inverses)."""
    platform, pool, rows, prior_std, precision = problem
    n = 10
    design = bayesian_design(rows, precision, n, method)
    assert design.indices.size == n and np.unique(design.indices).size == n
    value = scratch_log_det(rows, precision, design.indices)
    assert design.log_det == pytest.approx(value, abs=1e-8 * abs(value))
    assert design.history[-1] == pytest.approx(value, abs=1e-6)
    assert np.all(np.diff(design.history) >= -1e-9)  # DETMAX never accepts a loss
    # it stopped on its own rule, not at the 10 000-iteration cap (symmetric twins swapped
    # for each other forever on the telescope before)
    assert len(design.history) < 1000
    posterior = gls_covariance(platform.geometry, pool.poses[design.indices],
                               prior_std_m=prior_std)
    assert value == pytest.approx(-np.linalg.slogdet(posterior)[1], rel=1e-9)
    assert best_single_swap(rows, precision, design.indices) <= value + 1e-9
    if method == "convex-detmax":  # the relaxation bounds every exact design
        relaxation = design.relaxation
        assert value <= relaxation.log_det + relaxation.gap_bound + 1e-8


def test_greedy_and_detmax_end_at_a_one_exchange_optimum_on_every_platform(problem):
    check_one_exchange_optimum(problem, "detmax")


def test_relaxation_and_detmax_end_at_a_one_exchange_optimum():
    """The cvxpy relaxation takes 15 s a platform: on the telescope (the Bayesian case)."""
    platform = Platform.from_geometry(HEXAPODS["telescope"]())
    pool = make_candidates(platform, "corners+random:60", seed=1)
    prior_std = default_prior_std(platform.geometry)
    check_one_exchange_optimum((platform, pool, whitened_rows(platform.geometry, pool.poses),
                                prior_std, prior_precision(prior_std)), "convex-detmax")


def test_the_greedy_start_is_the_greedy_of_recomputed_determinants(problem):
    """greedy_design (rank updates from the prior) against N steps that each recompute the
    log det of B + F_k^T F_k for every candidate."""
    _, _, rows, _, precision = problem
    chosen: list[int] = []
    for _ in range(10):
        values = [scratch_log_det(rows, precision, chosen + [k]) if k not in chosen else -np.inf
                  for k in range(rows.shape[0])]
        chosen.append(int(np.argmax(values)))
    candidates = BlockFactorSet(np.empty((rows.shape[0], 0)), rows)
    greedy = greedy_design(candidates, 10, precision)
    assert scratch_log_det(rows, precision, greedy) == pytest.approx(
        scratch_log_det(rows, precision, chosen), abs=1e-8)


def test_detmax_with_a_prior_against_exhaustive_search():
    """On 14 candidates (all 1001 four-pose designs enumerated), DETMAX with the prior from
    the greedy start and from random starts ends at a one-exchange optimum, never above the
    exhaustive optimum, and the best of its runs is the exhaustive optimum."""
    platform = Platform.from_geometry(HEXAPODS["telescope"]())
    pool = make_candidates(platform, "corners+random:30", seed=5)
    rows = whitened_rows(platform.geometry, pool.poses[::6][:14])
    precision = prior_precision(default_prior_std(platform.geometry))
    candidates = BlockFactorSet(np.empty((rows.shape[0], 0)), rows)
    n = 4  # fewer than a leg's 7 parameters: only the prior makes B invertible
    everything = {subset: scratch_log_det(rows, precision, subset)
                  for subset in itertools.combinations(range(rows.shape[0]), n)}
    optimum = max(everything.values())
    rng = np.random.default_rng(0)
    starts = [greedy_design(candidates, n, precision)] + [
        rng.choice(rows.shape[0], n, replace=False) for _ in range(6)]
    found = []
    for start in starts:
        result = detmax(candidates, start, "D", allow_repeats=False, polish=True,
                        prior_information=precision)
        value = everything[tuple(result.indices)]
        assert result.log_det == pytest.approx(value, abs=1e-8)
        assert value <= optimum + 1e-9
        neighbours = max(everything[tuple(sorted(set(result.indices) - {j} | {k}))]
                         for j in result.indices for k in range(rows.shape[0])
                         if k not in result.indices)
        assert neighbours <= value + 1e-9
        found.append(value)
    assert max(found) == pytest.approx(optimum, abs=1e-9)


def test_rank_updates_stay_accurate_where_the_prior_makes_removals_legal():
    """The small design on the bundled platform where every point carries a direction the
    prior barely knows: without recomputing the inverse, in/out cycles grew its error
    tenfold each (log det drifted to 2e6, then NaN).  The history must track the fresh log
    det and the design be a one-exchange optimum."""
    platform = gough_pin.load_platform()
    pool = make_candidates(platform, "corners+random:200", seed=0)
    rows = whitened_rows(platform.geometry, pool.poses)
    precision = prior_precision(default_prior_std(platform.geometry))
    design = bayesian_design(rows, precision, 10, "detmax")
    value = scratch_log_det(rows, precision, design.indices)
    assert np.all(np.isfinite(design.history))
    assert max(design.history) <= value + 1e-6  # no step above where it ended
    assert design.history[-1] == pytest.approx(value, abs=1e-6)
    assert best_single_swap(rows, precision, design.indices) <= value + 1e-9


def test_plan_bayesian_reports_the_one_detmax():
    platform = Platform.from_geometry(HEXAPODS["telescope"]())
    result = plan_bayesian(platform, 8, "corners", method="detmax")
    assert "greedy + DETMAX" in result.relaxation_solver
    assert f"posterior log det {result.history[-1]:.4f}" in result.relaxation_solver


def test_a_prior_of_the_wrong_shape_or_none_is_refused():
    platform = gough_pin.load_platform()
    candidates = CandidateSet.from_poses(platform.geometry,
                                         make_candidates(platform, "corners").poses)
    with pytest.raises(DesignError, match=r"prior information must be .* shape \(6, 7, 7\)"):
        detmax(candidates, np.arange(10), prior_information=np.eye(42))
    with pytest.raises(DesignError, match="positive definite prior"):
        greedy_design(candidates, 10, np.zeros((6, 7, 7)))
    # a per-leg prior in the blocks' own shape is accepted: fewer poses than 7 then plan
    blocks = np.broadcast_to(np.eye(7) * 1e4, (6, 7, 7)).copy()
    start = greedy_design(candidates, 4, blocks)
    result = detmax(candidates, start, allow_repeats=False, polish=True,
                    prior_information=blocks)
    full = candidates.information_of(result.indices) + blocks
    assert result.log_det == pytest.approx(float(np.linalg.slogdet(full)[1].sum()), abs=1e-8)
