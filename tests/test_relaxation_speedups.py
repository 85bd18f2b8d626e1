"""The fast D relaxation's speed-ups keep its answer: cvxpy agrees, the certificate holds, and the
Harman-Pronzato pruning never drops a point of the optimum's support (issue 16)."""

from __future__ import annotations

import inspect
import sys
from pathlib import Path

import numpy as np
import pytest

import gough_pin
from gough_pin.design import joint_information
from gough_pin.design.approximate import (
    _equilibrated,
    _harman_pronzato_keep,
    multiplicative_d_optimal,
    solve_d_optimal_fast,
    solve_d_optimal_joint,
)
from gough_pin.design.certificate import variance_function
from gough_pin.design.information import CandidateSet
from gough_pin.design.joint_information import JointCandidateSet
from gough_pin.design.relaxation import solve_relaxation
from gough_pin.kinematics.workspace_sampling import random_feasible_poses

sys.path.insert(0, str(Path(__file__).resolve().parent))
from hexapods import ANY_HEXAPODS, HEXAPODS  # noqa: E402


def _candidates(name: str, count: int, seed: int) -> CandidateSet:
    geometry = gough_pin.reference_geometry() if name == "default" else {
        **HEXAPODS, **ANY_HEXAPODS}[name]()
    platform = gough_pin.Platform.from_geometry(geometry)
    return CandidateSet.from_poses(geometry, random_feasible_poses(platform, count, seed=seed))


@pytest.mark.parametrize("name", ["vertical_horizontal", "octahedral_y_up", "small_instrument"])
def test_fast_solver_matches_cvxpy_on_anisotropic_platforms(name):
    candidates = _candidates(name, 200, 4)
    fast = solve_d_optimal_fast(candidates)
    reference = solve_relaxation(candidates, "D")
    assert fast.log_det == pytest.approx(reference.log_det, abs=1e-5)
    assert fast.log_det >= reference.log_det - 1e-9  # certified to 1e-9: never below cvxpy
    # the certificate, in the equilibrated units the solver works in (1e-9 asked) and in
    # the raw ones, whose rounding error on these ill-conditioned matrices is ~1e-8
    assert variance_function(_equilibrated(candidates), fast.weights).max() <= 42 * (1 + 1e-8)
    assert variance_function(candidates, fast.weights).max() <= 42 * (1 + 1e-6)
    assert fast.weights.min() >= 0 and fast.weights.sum() == pytest.approx(1.0)


@pytest.mark.parametrize("name,tolerance", [("default", 1e-8), ("vertical_horizontal", 1e-6)])
def test_equilibration_changes_no_variance_and_shifts_log_det_by_a_constant(name, tolerance):
    r"""Against the closed form: :math:`\log\det SMS - \log\det M = -\sum \log M_{jj}(u)`
    (raw log dets of the anisotropic platform are only good to ~1e-7)."""
    candidates = _candidates(name, 100, 2)
    scaled = _equilibrated(candidates)
    raw_uniform = candidates.information(np.full(candidates.size, 1.0 / candidates.size))
    shift = -np.log(np.diagonal(raw_uniform, axis1=1, axis2=2)).sum()
    rng = np.random.default_rng(0)
    for _ in range(5):
        w = rng.dirichlet(np.ones(candidates.size))
        assert np.allclose(variance_function(scaled, w), variance_function(candidates, w),
                           rtol=tolerance)
        assert scaled.log_det(scaled.information(w)) - candidates.log_det(
            candidates.information(w)) == pytest.approx(shift, abs=tolerance * abs(shift))
    uniform = scaled.information(np.full(candidates.size, 1.0 / candidates.size))
    assert np.allclose(np.diagonal(uniform, axis1=1, axis2=2), 1.0)


@pytest.mark.parametrize("name,seed", [("default", 1), ("default", 7), ("paired_3_6", 3),
                                       ("small_instrument_tight", 5), ("telescope", 2)])
def test_harman_pronzato_never_prunes_a_support_point(name, seed):
    """Try to break the bound: at many designs on the way to the optimum (and at random ones),
    every candidate it prunes has zero weight at the certified optimum."""
    candidates = _candidates(name, 300, seed)
    optimum = solve_d_optimal_fast(candidates, tolerance=1e-10)
    support = optimum.weights > 1e-7
    rng = np.random.default_rng(seed)
    w = np.full(candidates.size, 1.0 / candidates.size)
    designs = []
    for step in range(40):  # the multiplicative path the solver's warm start follows
        d = variance_function(candidates, w)
        w = w * d / 42
        w /= w.sum()
        if step % 4 == 0:
            designs.append(w.copy())
    designs += [rng.dirichlet(np.ones(candidates.size) * a) for a in (0.1, 1.0, 10.0)]
    pruned_any = False
    for design in designs:
        keep = _harman_pronzato_keep(candidates, design)
        assert keep[support].all()
        pruned_any |= not keep.all()
    assert pruned_any  # the test saw the bound act


def test_joint_information_has_no_solver_of_its_own_and_routes_to_approximate():
    defined = [name for name, value in vars(joint_information).items()
               if (inspect.isfunction(value) or inspect.isclass(value))
               and value.__module__ == joint_information.__name__]
    assert sorted(defined) == ["JointCandidateSet", "detmax_joint"]
    assert joint_information.solve_d_optimal_joint is solve_d_optimal_joint
    platform = gough_pin.load_platform()
    joint = JointCandidateSet.from_poses(platform.geometry,
                                         random_feasible_poses(platform, 60, seed=9))
    design = solve_d_optimal_joint(joint)
    reference = multiplicative_d_optimal(joint, np.full(joint.size, 1.0 / joint.size), 1e-7,
                                         200_000)  # an independent algorithm
    assert design.log_det == pytest.approx(reference.log_det, abs=1e-5)
    assert design.max_variance <= 42 * (1 + 1e-5)
