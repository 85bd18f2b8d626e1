"""Planning: candidates, relaxations (cvxpy vs dedicated solver vs independent iterations),
certificates, rounding, DETMAX local optimality, SQP baseline, planner errors."""

from __future__ import annotations

import numpy as np
import pytest

from gough_pin.design.approximate import solve_d_optimal_fast
from gough_pin.design.candidates import corner_poses, poses_from_csv
from gough_pin.design.certificate import certify, variance_function
from gough_pin.design.criteria import criterion_values
from gough_pin.design.exact import detmax, detmax_recomputed, round_weights
from gough_pin.design.information import CandidateSet, d_efficiency, log_det
from gough_pin.design.planner import plan
from gough_pin.design.relaxation import solve_relaxation
from gough_pin.design.sqp import continuous_detmax
from gough_pin.errors import DesignError
from gough_pin.kinematics.workspace_sampling import random_feasible_poses, sampling_box
from gough_pin.measurement.jacobian import leg_jacobians
from gough_pin.measurement.observability import block_observability


@pytest.fixture(scope="module")
def corners(platform):
    return corner_poses(platform)


@pytest.fixture(scope="module")
def corner_set(platform, corners):
    return CandidateSet.from_poses(platform.geometry, corners.poses)


def test_corner_poses_are_feasible_stroke_ends(platform, corners):
    assert corners.n_corners == 64
    assert 0 < corners.poses.shape[0] <= corners.n_solved
    assert platform.is_feasible(corners.poses).all()
    low, high = platform.geometry.reading_range
    expected = np.where(corners.corner_codes, high, low)
    np.testing.assert_allclose(platform.inverse_kinematics(corners.poses), expected, atol=1e-9)
    gaps = np.abs(corners.poses[:, None] - corners.poses[None]).max(axis=2)
    assert (gaps + np.eye(len(gaps)) * 1e9).min() > 1e-6  # de-duplicated


def test_random_poses_are_feasible_seeded_and_the_box_holds_the_workspace(platform):
    first = random_feasible_poses(platform, 300, seed=5)
    assert platform.is_feasible(first).all()
    np.testing.assert_array_equal(first, random_feasible_poses(platform, 300, seed=5))
    box = sampling_box(platform)
    centre = box.mean(axis=1)
    wide = centre[:, None] + (box - centre[:, None]) * 1.2
    rng = np.random.default_rng(0)
    draws = rng.uniform(wide[:, 0], wide[:, 1], size=(2_000_000, 6))
    feasible = draws[platform.is_feasible(draws)]
    assert len(feasible) > 500
    assert ((feasible >= box[:, 0]) & (feasible <= box[:, 1])).all()
    workspace = platform.workspace()
    assert workspace.radii(feasible).max() <= workspace.radius  # the ellipsoid holds them
    # uniform: the ellipsoid sampler's poses have the mean and spread of box rejection's
    mine = random_feasible_poses(platform, 4000, seed=1)
    spread = feasible.std(axis=0)
    assert np.all(np.abs(mine.mean(axis=0) - feasible.mean(axis=0)) < 0.15 * spread)
    np.testing.assert_allclose(mine.std(axis=0), spread, rtol=0.12)


def test_candidate_csv(tmp_path, platform):
    good = tmp_path / "c.csv"
    good.write_text("x,y,z,q1_deg,q2_deg,q3_deg\n0,0,0.6,0,0,10\n0.01,0,0.61,1,2,3\n")
    poses = poses_from_csv(good)
    np.testing.assert_allclose(poses[0], [0, 0, 0.6, 0, 0, np.radians(10)])
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y,z,q1,q2,q3\n0,0,0.6,0,0,0\n0,0,abc,0,0,0\n")
    with pytest.raises(DesignError, match="line 3 column 'z'"):
        poses_from_csv(bad)
    missing = tmp_path / "missing.csv"
    missing.write_text("x,y,q1,q2,q3\n0,0,0,0,0\n")
    with pytest.raises(DesignError, match=r"missing column\(s\) \['z'\]"):
        poses_from_csv(missing)


def test_fast_solver_matches_cvxpy_and_is_certified(platform, corner_set):
    random_set = CandidateSet.from_poses(platform.geometry,
                                         random_feasible_poses(platform, 300, seed=3))
    for candidates in (corner_set, random_set):
        fast = solve_d_optimal_fast(candidates)
        reference = solve_relaxation(candidates, "D")
        assert fast.log_det == pytest.approx(reference.log_det, abs=1e-6)
        assert variance_function(candidates, fast.weights).max() <= 42 * (1 + 1e-8)
        assert fast.weights.sum() == pytest.approx(1.0) and fast.weights.min() >= 0


def test_d_optimum_against_the_multiplicative_algorithm(corner_set):
    w = np.full(corner_set.size, 1.0 / corner_set.size)
    for _ in range(3000):  # Titterington's monotone iteration, an independent method
        w *= variance_function(corner_set, w) / 42
        w /= w.sum()
    assert solve_d_optimal_fast(corner_set).log_det == pytest.approx(
        log_det(corner_set.information(w)), abs=1e-6)


def _trace_inverse(candidates, weights):
    return float(np.trace(np.linalg.inv(candidates.information(weights)), axis1=1, axis2=2).sum())


def test_a_optimum_against_the_multiplicative_a_algorithm(corner_set):
    relaxation = solve_relaxation(corner_set, "A")
    w = np.full(corner_set.size, 1.0 / corner_set.size)
    for _ in range(5000):  # w_k <- w_k sqrt(tr(M^-2 J_k^T J_k)), Yu (2010)
        inverse = np.linalg.inv(corner_set.information(w))
        squared = inverse @ inverse
        w *= np.sqrt(np.einsum("kia,iab,kib->k", corner_set.rows, squared, corner_set.rows))
        w /= w.sum()
    assert _trace_inverse(corner_set, relaxation.weights) == pytest.approx(
        _trace_inverse(corner_set, w), rel=1e-5)


def test_fast_a_solver_matches_cvxpy_and_its_certificate_holds(platform, corner_set):
    from gough_pin.design.approximate import solve_a_optimal_fast

    random_set = CandidateSet.from_poses(platform.geometry,
                                         random_feasible_poses(platform, 300, seed=8))
    for candidates in (corner_set, random_set):
        fast = solve_a_optimal_fast(candidates)
        reference = solve_relaxation(candidates, "A")
        assert _trace_inverse(candidates, fast.weights) == pytest.approx(
            _trace_inverse(candidates, reference.weights), rel=1e-6)
        inverse = np.linalg.inv(candidates.information(fast.weights))
        gradient = np.einsum("kia,iab,kib->k", candidates.rows, inverse @ inverse,
                             candidates.rows)
        assert gradient.max() <= np.trace(inverse, axis1=1, axis2=2).sum() * (1 + 1e-8)


def test_e_optimum_beats_other_designs_and_agrees_across_solvers(corner_set):
    clarabel = solve_relaxation(corner_set, "E", solver="CLARABEL")
    scs = solve_relaxation(corner_set, "E", solver="SCS")

    def e_value(weights):
        return np.linalg.eigvalsh(corner_set.information(weights)).min()

    assert e_value(scs.weights) == pytest.approx(e_value(clarabel.weights), rel=2e-2)
    rng = np.random.default_rng(0)
    best = e_value(clarabel.weights)
    for weights in rng.dirichlet(np.ones(corner_set.size), size=200):
        assert e_value(weights) <= best * (1 + 1e-6)
    assert e_value(solve_d_optimal_fast(corner_set).weights) <= best * (1 + 1e-6)


def test_equivalence_theorem_bound_holds(corner_set):
    optimum = solve_d_optimal_fast(corner_set).log_det
    rng = np.random.default_rng(1)
    for weights in rng.dirichlet(np.ones(corner_set.size), size=20):
        bound = 42 / variance_function(corner_set, weights).max()
        actual = d_efficiency(log_det(corner_set.information(weights)), optimum)
        assert bound <= actual + 1e-12 and actual <= 1 + 1e-9


def test_round_weights(corner_set):
    w = np.zeros(corner_set.size)
    w[[1, 4, 9]] = [0.5, 0.25, 0.25]
    np.testing.assert_array_equal(round_weights(w, 8), [1, 1, 1, 1, 4, 4, 9, 9])
    fast = solve_d_optimal_fast(corner_set)
    for n, repeats in ((18, True), (18, False), (30, True)):
        indices = round_weights(fast.weights, n, repeats)
        assert indices.size == n
        if not repeats:
            assert np.unique(indices).size == n


def test_detmax_rank_one_equals_recomputed_and_polish_is_a_local_optimum(corner_set):
    rng = np.random.default_rng(2)
    start = rng.choice(corner_set.size, 18, replace=False)
    fast = detmax(corner_set, start, allow_repeats=False, max_excursion=1)
    slow = detmax_recomputed(corner_set, start, allow_repeats=False)
    np.testing.assert_array_equal(fast.indices, slow.indices)
    assert fast.log_det == pytest.approx(slow.log_det, abs=1e-9)
    assert fast.log_det >= log_det(corner_set.information_of(start))
    fast = detmax(corner_set, start, allow_repeats=False, polish=True)
    # no single exchange improves the final design (brute force over all swaps)
    design = list(fast.indices)
    for position in range(len(design)):
        for candidate in set(range(corner_set.size)) - set(design):
            trial = design.copy()
            trial[position] = candidate
            assert log_det(corner_set.information_of(trial)) <= fast.log_det + 1e-9


@pytest.mark.parametrize("criterion", ["A", "E", "O2", "O3", "O4"])
def test_detmax_other_criteria_improve_their_criterion(corner_set, criterion):
    rng = np.random.default_rng(4)
    start = rng.choice(corner_set.size, 14, replace=False)
    result = detmax(corner_set, start, criterion, allow_repeats=False)
    before = criterion_values(corner_set.information_of(start)[None], 14, criterion)[0]
    assert result.value >= before


def test_criteria_match_observability_indices(platform, corner_set):
    poses = corner_set.poses[:18]
    reference = block_observability(leg_jacobians(platform.geometry, poses))
    information = corner_set.information_of(np.arange(18))[None]
    for name in ("O1", "O2", "O3", "O4"):
        assert criterion_values(information, 18, name)[0] == pytest.approx(
            reference.index(name), rel=1e-8)
    assert criterion_values(information, 18, "D")[0] == pytest.approx(reference.log_det)


def test_sqp_baseline_improves_and_stays_feasible(platform):
    result = continuous_detmax(platform, 9, n_starts=3, max_iterations=3, seed=1)
    assert result.poses.shape == (9, 6)
    assert platform.is_feasible(result.poses).all()
    assert result.history[-1] >= result.history[0] - 1e-9


def test_plans_and_certificates(platform):
    convex = plan(platform, 18, method="convex-detmax")
    random = plan(platform, 18, method="random", seed=1)
    assert convex.observability.log_det > random.observability.log_det
    assert platform.is_feasible(convex.poses).all()
    assert convex.certificate.efficiency_bound > 0.9999
    assert 0 < convex.certificate.exact_efficiency <= 1
    assert convex.certificate.exact_efficiency > random.certificate.exact_efficiency
    candidate_set = CandidateSet.from_poses(platform.geometry, convex.candidates.poses)
    again = certify(candidate_set, leg_jacobians(platform.geometry, convex.poses))
    assert again.exact_efficiency == pytest.approx(convex.certificate.exact_efficiency, rel=1e-4)
    payload = convex.to_dict("p.urdf")
    assert len(payload["poses"]) == 18 and payload["provenance"]["method"] == "convex-detmax"


def test_union_of_candidate_specs(platform):
    from gough_pin.design.planner import make_candidates

    corners = make_candidates(platform, "corners")
    union = make_candidates(platform, "corners+random:500")
    assert union.poses.shape[0] == corners.poses.shape[0] + 500
    np.testing.assert_array_equal(union.poses[: corners.poses.shape[0]], corners.poses)
    assert "corners" in union.description and "random:500" in union.description


def test_planner_errors(platform, tmp_path):
    with pytest.raises(DesignError, match="at least 7"):
        plan(platform, 6)
    with pytest.raises(DesignError, match="method must be one of"):
        plan(platform, 18, method="annealing")
    with pytest.raises(DesignError, match="integer K"):
        plan(platform, 18, candidates="random:many")
    with pytest.raises(DesignError, match="only 3 feasible candidates"):
        plan(platform, 18, candidates=random_feasible_poses(platform, 3, seed=0))
    far = np.tile(platform.geometry.home_pose + [0, 0, 0.5, 0, 0, 0], (10, 1))
    with pytest.raises(DesignError, match="no feasible candidate"):
        plan(platform, 8, candidates=far)


def test_solver_failures_are_specific_errors(corner_set):
    from gough_pin.design.planner import relax
    from gough_pin.errors import SolverError

    with pytest.raises(SolverError, match="MOSEK"):
        solve_relaxation(corner_set, "D", solver="MOSEK")  # not installed here
    with pytest.raises(DesignError, match="dedicated solvers handle the D and A criteria"):
        relax(corner_set, "E", solver="fast")
    with pytest.raises(DesignError, match="criterion must be one of"):
        solve_relaxation(corner_set, "G")
    singular = CandidateSet(corner_set.poses[:3], corner_set.rows[:3])
    with pytest.raises(DesignError, match="singular"):
        solve_d_optimal_fast(singular)
    with pytest.raises(DesignError, match="singular"):
        solve_relaxation(singular, "D")


def test_large_candidate_sets_use_the_dedicated_solver(platform):
    result = plan(platform, 18, candidates="random:3000", seed=2)
    assert result.certificate.efficiency_bound > 0.999
    assert result.certificate.exact_efficiency > 0.9
