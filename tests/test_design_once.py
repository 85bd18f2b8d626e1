"""Issue 16 item 3, design side: one information representation (block factors, the per-leg
blocks as a fast path inside it), one relaxation solver family, one DETMAX, one certificate
assembly, criteria in a registry.  Each fast path is checked against the general block-factor
computation or a brute-force one (full 42x42 determinants, SVD of the Jacobian)."""

from __future__ import annotations

import numpy as np
import pytest
from hexapods import HEXAPODS

import gough_pin
from gough_pin.design.approximate import (
    multiplicative_d_optimal,
    solve_d_optimal_fast,
    solve_d_optimal_joint,
)
from gough_pin.design.certificate import assemble_certificate, certify
from gough_pin.design.criteria import REGISTRY, get_criterion
from gough_pin.design.exact import detmax, detmax_recomputed
from gough_pin.design.information import BlockFactorSet, CandidateSet, log_det
from gough_pin.design.joint_information import JointCandidateSet
from gough_pin.design.relaxation import solve_relaxation
from gough_pin.errors import DesignError
from gough_pin.kinematics.workspace_sampling import random_feasible_poses
from gough_pin.measurement.observability import observability


@pytest.fixture(scope="module")
def telescope():
    return gough_pin.Platform.from_geometry(HEXAPODS["telescope"]())


@pytest.fixture(scope="module")
def both(telescope):
    """The same 150 candidates as per-leg blocks and as general block factors."""
    per_leg = CandidateSet.from_poses(telescope.geometry,
                                      random_feasible_poses(telescope, 150, seed=3))
    return per_leg, BlockFactorSet(per_leg.poses, per_leg.factors)


def _full(information: np.ndarray) -> np.ndarray:
    """Six 7x7 blocks -> the 42x42 block-diagonal matrix."""
    full = np.zeros((42, 42))
    for leg, block in enumerate(information):
        full[7 * leg:7 * leg + 7, 7 * leg:7 * leg + 7] = block
    return full


def test_the_per_leg_fast_path_computes_what_the_block_factors_do(both):
    per_leg, general = both
    rng = np.random.default_rng(0)
    w = rng.dirichlet(np.ones(per_leg.size))
    blocks, full = per_leg.information(w), general.information(w)
    np.testing.assert_allclose(_full(blocks), full, rtol=1e-12, atol=1e-15 * np.abs(full).max())
    assert log_det(blocks) == pytest.approx(np.linalg.slogdet(full)[1], abs=1e-6)
    inverse_blocks, inverse = np.linalg.inv(blocks), np.linalg.inv(full)
    np.testing.assert_allclose(per_leg.variances(inverse_blocks), general.variances(inverse),
                               rtol=1e-6)
    index = rng.choice(per_leg.size, 25, replace=False)
    np.testing.assert_allclose(per_leg.pair_products(inverse_blocks, inverse_blocks, index),
                               general.pair_products(inverse, inverse, index), rtol=1e-6)
    square_blocks, square = inverse_blocks @ inverse_blocks, inverse @ inverse
    np.testing.assert_allclose(per_leg.pair_products(inverse_blocks, square_blocks, index),
                               general.pair_products(inverse, square, index), rtol=1e-5,
                               atol=1e-6 * np.abs(per_leg.pair_products(
                                   inverse_blocks, square_blocks, index)).max())
    np.testing.assert_allclose(np.sort(per_leg.eigenvalues(blocks)), np.linalg.eigvalsh(full),
                               rtol=1e-8, atol=1e-12 * np.abs(full).max())


def test_rank_updates_match_brute_force_determinants(both):
    """Determinant lemma, Woodbury and the swap ratio, on both paths, against slogdet and
    inv of the full 42x42 matrices."""
    per_leg, general = both
    design = np.arange(0, 60, 3)
    full = general.information_of(design)
    base = np.linalg.slogdet(full)[1]
    inverse = np.linalg.inv(full)
    inverse_blocks = np.linalg.inv(per_leg.information_of(design))
    outer = general.outer_products()
    brute_add = np.array([np.linalg.slogdet(full + outer[k])[1] - base
                          for k in range(per_leg.size)])
    np.testing.assert_allclose(general.rank_gains(inverse), brute_add, atol=1e-8)
    np.testing.assert_allclose(per_leg.rank_gains(inverse_blocks), brute_add, atol=1e-8)
    brute_remove = np.array([np.linalg.slogdet(full - outer[k])[1] - base for k in design])
    np.testing.assert_allclose(general.rank_gains(inverse, design, -1.0), brute_remove,
                               atol=1e-7)
    np.testing.assert_allclose(per_leg.rank_gains(inverse_blocks, design, -1.0), brute_remove,
                               atol=1e-7)
    for candidates, start in ((general, inverse), (per_leg, inverse_blocks)):
        updated, change = candidates.rank_update(start, 100, +1.0)
        matrix = full + outer[100]
        truth = np.linalg.inv(matrix)
        got = updated if updated.ndim == 2 else _full(updated)
        np.testing.assert_allclose(got, truth, rtol=1e-7, atol=1e-9 * np.abs(truth).max())
        assert change == pytest.approx(np.linalg.slogdet(matrix)[1] - base, abs=1e-6)
    swaps_general = general.swap_gains(inverse, design)
    swaps_per_leg = per_leg.swap_gains(inverse_blocks, design)
    for j, k in [(0, 1), (3, 77), (19, 149), (5, design[5])]:
        truth = np.linalg.slogdet(full + outer[k] - outer[design[j]])[1] - base
        assert swaps_general[j, k] == pytest.approx(truth, abs=1e-7)
        assert swaps_per_leg[j, k] == pytest.approx(truth, abs=1e-7)


def test_one_relaxation_solver_on_both_representations_and_against_cvxpy(both):
    per_leg, general = both
    # full 42x42 matrices mix the legs' scales: certify the general path to 1e-8, not 1e-9
    fast, slow = solve_d_optimal_fast(per_leg), solve_d_optimal_fast(general, tolerance=1e-8)
    reference = solve_relaxation(per_leg, "D")
    assert fast.log_det == pytest.approx(slow.log_det, abs=1e-6)
    assert fast.log_det >= reference.log_det - 1e-6  # cvxpy's interior point stops short
    assert fast.log_det == pytest.approx(reference.log_det, abs=1e-4)
    for candidates, design in ((per_leg, fast), (general, slow)):
        d = candidates.variances(np.linalg.inv(candidates.information(design.weights)))
        assert d.max() <= 42 * (1 + 1e-6)  # Kiefer-Wolfowitz: certified optimal
    # the fallback member, stopped at max d <= p (1 + 1e-2): KW bounds its log det gap
    fallback = multiplicative_d_optimal(general, np.full(general.size, 1 / general.size), 1e-2,
                                        200_000)
    assert -1e-6 <= fast.log_det - fallback.log_det <= 42 * np.log1p(1e-2)


def test_one_detmax_on_both_representations_ends_at_a_one_exchange_optimum(both):
    per_leg, general = both
    rng = np.random.default_rng(1)
    for _ in range(3):
        start = rng.choice(per_leg.size, 14, replace=False)
        simple = detmax(per_leg, start, allow_repeats=False, max_excursion=1)
        assert np.array_equal(simple.indices, detmax(general, start, allow_repeats=False,
                                                     max_excursion=1).indices)
        assert np.array_equal(simple.indices, detmax_recomputed(per_leg, start,
                                                                allow_repeats=False).indices)
        polished = detmax(general, start, allow_repeats=False, polish=True)
        assert np.array_equal(polished.indices, detmax(per_leg, start, allow_repeats=False,
                                                       polish=True).indices)
        # brute force: no single swap of a design point for a candidate gains
        design = polished.indices
        full = general.information_of(design)
        outer = general.outer_products()
        best = max(np.linalg.slogdet(full - outer[j] + outer[k])[1]
                   for j in design for k in np.setdiff1d(np.arange(per_leg.size), design))
        assert best <= np.linalg.slogdet(full)[1] + 1e-9


def test_every_registered_criterion_is_the_textbook_index_of_the_jacobian(both):
    """Registry values (eigenvalues of M) against the singular values of the stacked
    Jacobian (Daney section 3), for per-leg blocks and full matrices alike."""
    per_leg, general = both
    design = np.arange(2, 150, 7)
    jacobian = general.factors[design].reshape(-1, 42)
    sigma = np.linalg.svd(jacobian, compute_uv=False)
    m = design.size
    textbook = {"D": 2 * np.log(sigma).sum(), "A": -(sigma ** -2).sum(), "E": sigma[-1] ** 2,
                "O1": np.prod(sigma ** (1 / 42)) / np.sqrt(m), "O2": sigma[-1] / sigma[0],
                "O3": sigma[-1], "O4": sigma[-1] ** 2 / sigma[0]}
    for name, value in textbook.items():
        criterion = get_criterion(name)
        blocks = per_leg.information_of(design)
        assert criterion.values(per_leg.eigenvalues(blocks), m) == pytest.approx(value, rel=1e-6)
        full = general.information_of(design)
        assert criterion.values(general.eigenvalues(full), m) == pytest.approx(value, rel=1e-6)
        assert criterion.value(blocks, m, blocks=True) == pytest.approx(value, rel=1e-6)
        assert criterion.value(full, m) == pytest.approx(value, rel=1e-6)
    indices = observability(jacobian, m)
    for name in ("O1", "O2", "O3", "O4"):
        assert indices.index(name) == pytest.approx(textbook[name], rel=1e-6)
    assert set(REGISTRY) == {"D", "A", "E", "I", "O1", "O2", "O3", "O4"}
    assert all(c.relaxation in ("D", "A", "E") and c.help for c in REGISTRY.values())
    with pytest.raises(DesignError, match="criterion must be one of"):
        get_criterion("Z")
    with pytest.raises(DesignError, match="I criterion"):
        get_criterion("I").values(per_leg.eigenvalues(per_leg.information_of(design)), m)


def test_the_one_certificate_holds_against_every_exact_design_found(both):
    """assemble_certificate against a brute-force computation, and its Kiefer-Wolfowitz bound
    tried against 40 DETMAX designs from random starts: none may beat it."""
    per_leg, general = both
    weights = solve_d_optimal_fast(per_leg).weights
    rng = np.random.default_rng(2)
    plan = detmax(per_leg, rng.choice(per_leg.size, 18, replace=False), allow_repeats=False,
                  polish=True).indices
    certificate = assemble_certificate(general, weights, plan, continuous_max_variance=43.0)
    m = general.information(weights)
    brute_max = max(np.trace(f @ np.linalg.inv(m) @ f.T) for f in general.factors)
    assert certificate.max_variance == pytest.approx(brute_max, rel=1e-6)
    exact = np.linalg.slogdet(general.information_of(plan) / plan.size)[1]
    efficiency = np.exp((exact - np.linalg.slogdet(m)[1]) / 42)
    assert certificate.exact_efficiency == pytest.approx(efficiency, rel=1e-6)
    assert certificate.exact_efficiency_bound == pytest.approx(efficiency * 42 / brute_max,
                                                               rel=1e-6)
    assert certificate.continuous_efficiency_estimate == pytest.approx(
        efficiency * 42 / 43.0, rel=1e-6)  # a local search's value: an estimate, not a bound
    assert np.isnan(certificate.continuous_efficiency_bound)  # proven only by --prove-bound
    same = assemble_certificate(per_leg, weights, plan)
    assert same.exact_log_det == pytest.approx(certificate.exact_log_det, abs=1e-6)
    assert np.isnan(same.continuous_max_variance)
    legacy = certify(per_leg, per_leg.rows[plan].transpose(1, 0, 2), weights)
    assert legacy.exact_efficiency_bound == pytest.approx(same.exact_efficiency_bound, rel=1e-9)
    ceiling = np.linalg.slogdet(m)[1] + 42 * np.log(brute_max / 42)  # no design beats this
    for _ in range(40):
        other = detmax(per_leg, rng.choice(per_leg.size, 18, replace=True), allow_repeats=True)
        assert np.linalg.slogdet(general.information_of(other.indices) / 18)[1] <= ceiling


def test_joint_and_device_plans_use_the_same_certificate(platform):
    """The joint plan's certificate is assemble_certificate on its candidates, recomputed
    here independently (42x42 slogdet of the whitened pose rows)."""
    from gough_pin.design.planner import make_candidates, plan

    pool = make_candidates(platform, "corners")
    joint_plan = plan(platform, 18, candidates=pool, information="joint")
    joint = JointCandidateSet.from_poses(platform.geometry, pool.poses)
    relaxation = solve_d_optimal_joint(joint)
    np.testing.assert_allclose(joint_plan.weights, relaxation.weights)
    m = joint.information(relaxation.weights)
    chosen = joint.factors[joint_plan.candidate_indices].reshape(-1, 42)
    exact = np.linalg.slogdet(chosen.T @ chosen / 18)[1]
    efficiency = np.exp((exact - np.linalg.slogdet(m)[1]) / 42)
    c = joint_plan.certificate
    assert c.exact_efficiency == pytest.approx(efficiency, rel=1e-9)
    assert c.max_variance == pytest.approx(relaxation.max_variance, rel=1e-9)
    assert c.max_variance <= 42 * (1 + 1e-5)
    assert c.continuous_efficiency_estimate == pytest.approx(
        efficiency * 42 / c.continuous_max_variance, rel=1e-9)
