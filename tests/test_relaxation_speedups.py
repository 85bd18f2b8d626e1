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
    # the candidate set, its DETMAX entry and the whitening F_k = L_k^-1 J_k (the one copy,
    # shared with bayesian.py): no solver
    assert sorted(defined) == ["JointCandidateSet", "detmax_joint", "whitened_rows"]
    assert joint_information.solve_d_optimal_joint is solve_d_optimal_joint
    platform = gough_pin.load_platform()
    joint = JointCandidateSet.from_poses(platform.geometry,
                                         random_feasible_poses(platform, 60, seed=9))
    design = solve_d_optimal_joint(joint)
    reference = multiplicative_d_optimal(joint, np.full(joint.size, 1.0 / joint.size), 1e-7,
                                         200_000)  # an independent algorithm
    assert design.log_det == pytest.approx(reference.log_det, abs=1e-5)
    assert design.max_variance <= 42 * (1 + 1e-5)


def _arm_rows(count: int) -> JointCandidateSet:
    """A UR5's tracker rows at ``count`` configurations, on its base parameters (27)."""
    import pinocchio as pin

    from gough_pin.measurement.serial_arm import base_columns, load_arm

    arm = load_arm()
    tracker = pin.SE3(pin.exp3(np.array([0.1, -0.2, 2.5])), np.array([2.0, 0.5, -0.3]))
    q = arm.random_configurations(count, seed=2)
    regressor = arm.jacobian(q, np.array([0.0, 0.05, 0.10]), tracker.homogeneous)
    columns, _ = base_columns(regressor.reshape(-1, arm.n_unknowns))
    return JointCandidateSet(poses=q, factors=regressor[:, :, columns] / 1e-5)


def _random_rows(seed: int) -> JointCandidateSet:
    """Random block factors (400 candidates, 3 rows, 20 parameters, uneven column scales)."""
    rng = np.random.default_rng(seed)
    factors = rng.normal(size=(400, 3, 20)) * np.logspace(0, 2, 20)
    return JointCandidateSet(poses=np.zeros((400, 6)), factors=factors)


@pytest.mark.parametrize("rows", ["arm", 0, 1, 2])
def test_newton_entry_of_block_sets_keeps_the_optimum_and_saves_iterations(rows, monkeypatch):
    """Block-factor sets bring violating points back by a Newton step (not one vertex step
    each): the same certified optimum as the multiplicative algorithm (an independent one)
    and as the solver without the entry step, in fewer iterations (arm: 34 against 65)."""
    from gough_pin.design import approximate

    candidates = _arm_rows(300) if rows == "arm" else _random_rows(rows)
    entered = []
    newton_entry = approximate._newton_entry

    def counting(*args):
        result = newton_entry(*args)
        entered.append(result is not None)
        return result

    monkeypatch.setattr(approximate, "_newton_entry", counting)
    design = solve_d_optimal_joint(candidates)
    monkeypatch.setattr(approximate, "_newton_entry", lambda *args: None)
    vertex_only = solve_d_optimal_joint(candidates)
    p = candidates.parameters
    reference = multiplicative_d_optimal(candidates, np.full(candidates.size,
                                                             1.0 / candidates.size),
                                         1e-6, 200_000)
    for result in (design, vertex_only):
        assert result.max_variance <= p * (1 + 1e-5)  # certified
        d = candidates.variances(np.linalg.inv(candidates.information(result.weights)))
        assert d.max() == pytest.approx(result.max_variance, rel=1e-9)
        # within the certificates of each other: |log det gap| <= p log(1 + tol)
        assert abs(result.log_det - reference.log_det) <= p * np.log1p(1e-5) + 1e-9
    assert any(entered) and design.iterations < vertex_only.iterations
    if rows == "arm":  # its support (127 points) is larger than the working set (120)
        assert np.count_nonzero(design.weights) > 120
