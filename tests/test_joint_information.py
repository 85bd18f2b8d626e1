"""Planning on the information the GLS estimator really has (cross-leg terms)."""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest

from gough_pin.calibration import monte_carlo
from gough_pin.design.information import CandidateSet
from gough_pin.design.joint_information import (
    JointCandidateSet,
    detmax_joint,
    log_det,
    solve_d_optimal_joint,
    whitened_rows,
)
from gough_pin.design.planner import make_candidates, plan
from gough_pin.measurement.covariance import pose_covariances
from gough_pin.measurement.jacobian import leg_jacobians, pose_major_rows
from gough_pin.measurement.simulation import NoiseModel


@pytest.fixture(scope="module")
def pool(platform):
    return make_candidates(platform, "corners")


def test_joint_relaxation_matches_cvxpy(platform, pool):
    joint = JointCandidateSet.from_poses(platform.geometry, pool.poses)
    design = solve_d_optimal_joint(joint)
    assert design.efficiency_bound >= 1 - 1e-5
    # whiten by the uniform design's information (Clarabel is inaccurate on the raw scale)
    whitening = np.linalg.inv(np.linalg.cholesky(
        joint.information(np.full(joint.size, 1 / joint.size))))
    factors = joint.factors @ whitening.T
    w = cp.Variable(joint.size, nonneg=True)
    outer = np.einsum("kra,krb->kab", factors, factors).reshape(joint.size, -1)
    information = cp.reshape(outer.T @ w, (42, 42), order="C")
    problem = cp.Problem(cp.Maximize(cp.log_det(information)), [cp.sum(w) == 1])
    problem.solve(solver=cp.CLARABEL)
    assert problem.status == cp.OPTIMAL
    reference = problem.value - 2 * np.log(np.abs(np.linalg.det(whitening)))
    # the certified solver is within its bound of the optimum, and cvxpy cannot beat that
    assert design.log_det <= reference + 1e-3
    assert design.log_det >= reference - 42 * np.log(1 / design.efficiency_bound) - 1e-3


def test_whitened_rows_carry_the_gls_information(platform, pool):
    """:math:`F_k^TF_k = J_k^TV_k^{-1}J_k` per candidate, the GLS information written out
    with a linear solve against the covariance (no Cholesky factor); the candidate set's
    factors are these rows, and the Bayesian design uses the same function."""
    from gough_pin.design import bayesian

    noise = NoiseModel(position_m=2e-5, angle_rad=1e-4, reading_m=1e-5)
    rows = whitened_rows(platform.geometry, pool.poses, noise)
    jacobian = pose_major_rows(leg_jacobians(platform.geometry, pool.poses))
    covariance = pose_covariances(platform.geometry, pool.poses, noise)
    want = jacobian.transpose(0, 2, 1) @ np.linalg.solve(covariance, jacobian)
    got = rows.transpose(0, 2, 1) @ rows
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-10 * np.abs(want).max())
    joint = JointCandidateSet.from_poses(platform.geometry, pool.poses, noise)
    np.testing.assert_array_equal(joint.factors, rows)
    assert bayesian.whitened_rows is whitened_rows


def test_without_pose_noise_the_joint_information_is_the_block_diagonal_one(platform, pool):
    readings_only = NoiseModel(position_m=0.0, angle_rad=0.0, reading_m=1e-5)
    joint = JointCandidateSet.from_poses(platform.geometry, pool.poses, readings_only)
    blocks = CandidateSet.from_poses(platform.geometry, pool.poses)
    w = np.random.default_rng(2).dirichlet(np.ones(joint.size))
    full = joint.information(w)
    lengths = -blocks.rows[:, :, 6]  # L + l: the constraint's reading gradient
    weights = w[:, None] / (lengths**2 * readings_only.variances()[6])
    for leg in range(6):
        block = np.einsum("k,ka,kb->ab", weights[:, leg], blocks.rows[:, leg], blocks.rows[:, leg])
        sl = slice(7 * leg, 7 * leg + 7)
        np.testing.assert_allclose(full[sl, sl], block, rtol=1e-6)  # 1e-9 L^2 noise floor
        full[sl, sl] = 0.0
    assert np.abs(full).max() <= 1e-9 * np.abs(joint.information(w)).max()


def test_joint_detmax_and_plan(platform, pool):
    joint = JointCandidateSet.from_poses(platform.geometry, pool.poses)
    start = np.arange(0, 54, 3)
    improved = detmax_joint(joint, start)
    assert log_det(joint.information_of(improved)) >= log_det(joint.information_of(start))
    surrogate = plan(platform, 18, candidates=pool)
    true = plan(platform, 18, candidates=pool, information="joint")
    assert true.certificate.exact_efficiency <= 1 + 1e-9
    c = true.certificate  # the continuous certificate on the joint variance function too
    assert c.continuous_max_variance >= c.max_variance >= 42 * (1 - 1e-9)
    assert c.continuous_efficiency_estimate <= c.exact_efficiency_bound
    own = log_det(joint.information_of(true.candidate_indices))
    other = log_det(joint.information_of(surrogate.candidate_indices))
    assert own > other  # better on the information the estimator has
    errors = [monte_carlo(platform, p.poses, trials=1000, seed=9).after_mean
              for p in (surrogate, true)]
    assert errors[1] < errors[0] * 1.01
    with pytest.raises(Exception, match="joint information supports the D"):
        plan(platform, 18, criterion="A", information="joint")
