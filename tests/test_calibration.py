"""Calibration: Jacobian vs finite differences of the Pinocchio model, identification,
observability, prediction vs Monte Carlo."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation

from gough_pin.calibration import (
    NoiseModel,
    block_observability,
    identify,
    identify_batch,
    leg_jacobians,
    monte_carlo,
    observability,
    parameter_jacobian,
    simulate_experiments,
)
from gough_pin.errors import IdentifiabilityError, MeasurementError
from gough_pin.kinematics.urdf import anchor_frame_name, leg_joint_names, tip_frame_name
from gough_pin.measurement.covariance import predicted_std
from gough_pin.measurement.jacobian import measurement_gradients


def _pinocchio_constraint(platform, model, pose, readings, leg: int) -> float:
    """F = 1/2 (|anchor - a|^2 - (L + l)^2) evaluated on a (perturbed) Pinocchio model."""
    data = model.createData()
    q = pin.neutral(model)
    joint = model.joints[model.getJointId("platform_joint")]
    quat = pin.Quaternion(Rotation.from_euler("xyz", pose[3:]).as_matrix())
    q[joint.idx_q: joint.idx_q + 7] = np.concatenate([pose[:3], quat.coeffs()])
    pin.framesForwardKinematics(model, data, q)
    anchor = data.oMf[model.getFrameId(anchor_frame_name(leg + 1))].translation
    base = data.oMi[model.getJointId(leg_joint_names(leg + 1)[0])].translation
    offset = model.frames[model.getFrameId(tip_frame_name(leg + 1))].placement.translation[2]
    return 0.5 * (np.sum((anchor - base) ** 2) - (readings[leg] + offset) ** 2)


def test_parameter_jacobian_matches_pinocchio_model_differences(platform, feasible_poses):
    g = platform.geometry
    poses = feasible_poses[:5]
    readings = platform.inverse_kinematics(poses) + 1e-3  # off-closure: L is data, not IK
    blocks = leg_jacobians(g, poses, readings)
    h = 1e-6
    for leg in range(6):
        u1 = platform.model.getJointId(leg_joint_names(leg + 1)[0])
        anchor = platform.model.getFrameId(anchor_frame_name(leg + 1))
        tip = platform.model.getFrameId(tip_frame_name(leg + 1))
        for column in range(7):
            values = []
            for sign in (1.0, -1.0):
                model = pin.Model(platform.model)
                if column < 3:
                    model.jointPlacements[u1].translation[column] += sign * h
                elif column < 6:
                    model.frames[anchor].placement.translation[column - 3] += sign * h
                else:
                    model.frames[tip].placement.translation[2] += sign * h
                values.append([_pinocchio_constraint(platform, model, pose, r, leg)
                               for pose, r in zip(poses, readings)])
            numeric = (np.array(values[0]) - np.array(values[1])) / (2 * h)
            np.testing.assert_allclose(blocks[leg, :, column], numeric, atol=1e-8)


def test_measurement_gradient_matches_finite_differences(platform, feasible_poses):
    from gough_pin.measurement.jacobian import constraint_residuals

    g = platform.geometry
    poses = feasible_poses[:4]
    readings = platform.inverse_kinematics(poses)
    grad = measurement_gradients(g, poses)
    h = 1e-7
    for k in range(6):
        plus, minus = poses.copy(), poses.copy()
        plus[:, k] += h
        minus[:, k] -= h
        numeric = (constraint_residuals(g.parameter_vector(), plus, readings)
                   - constraint_residuals(g.parameter_vector(), minus, readings)) / (2 * h)
        np.testing.assert_allclose(grad[:, :, k], numeric, atol=1e-7)
    bumped = readings + h
    numeric = (constraint_residuals(g.parameter_vector(), poses, bumped)
               - constraint_residuals(g.parameter_vector(), poses, readings - h)) / (2 * h)
    np.testing.assert_allclose(grad[:, :, 6], numeric, atol=1e-7)


def test_observability_definitions(platform, feasible_poses):
    poses = feasible_poses[:18]
    blocks = leg_jacobians(platform.geometry, poses)
    jac = parameter_jacobian(platform.geometry, poses)
    assert jac.shape == (108, 42)
    stacked = observability(jac, 18)
    from_blocks = block_observability(blocks)
    sign, log_det = np.linalg.slogdet(jac.T @ jac)
    assert sign > 0
    assert stacked.log_det == pytest.approx(log_det, rel=1e-9)
    assert stacked.O1 == pytest.approx(np.exp(log_det / (2 * 42)) / np.sqrt(18), rel=1e-9)
    eig = np.linalg.eigvalsh(jac.T @ jac)
    assert stacked.O3 == pytest.approx(np.sqrt(eig[0]), rel=1e-6)
    assert stacked.O2 == pytest.approx(np.sqrt(eig[0] / eig[-1]), rel=1e-6)
    assert stacked.O4 == pytest.approx(eig[0] / np.sqrt(eig[-1]), rel=1e-6)
    assert stacked.trace_inverse == pytest.approx(np.trace(np.linalg.inv(jac.T @ jac)), rel=1e-6)
    for name in ("O1", "O2", "O3", "O4", "log_det"):
        assert from_blocks.index(name) == pytest.approx(stacked.index(name), rel=1e-9)
    leg = observability(blocks[2], 18)  # one leg's 7 parameters
    sigma = np.linalg.svd(blocks[2], compute_uv=False)
    assert leg.O1 == pytest.approx(np.prod(sigma) ** (1 / 7) / np.sqrt(18), rel=1e-9)
    assert leg.O4 == pytest.approx(sigma[-1] ** 2 / sigma[0], rel=1e-9)
    few = block_observability(blocks[:, :5])
    assert few.O3 == 0.0 and few.log_det == -np.inf


def test_noise_free_identification_recovers_the_true_robot(platform, feasible_poses):
    poses = feasible_poses[:12]
    silent = NoiseModel(position_m=0.0, angle_rad=0.0, reading_m=0.0)
    sim = simulate_experiments(platform.geometry, poses, 2, seed=4, noise=silent)
    for trial, prior in ((0, None), (1, "geometry")):  # noise-free data outweighs any prior
        for method, estimator in (("lm", "per-leg"), ("gauss-newton", "per-leg"),
                                  ("gauss-newton", "gls")):
            result = identify(platform, sim.measured_poses[trial], sim.readings[trial],
                              noise=silent, prior_std_m=prior, method=method,
                              estimator=estimator)
            np.testing.assert_allclose(result.parameters, sim.true_parameters[trial],
                                       atol=1e-9)
            assert result.residual_max_m.max() < 1e-10
    estimates, _ = identify_batch(platform.geometry, sim.measured_poses, sim.readings,
                                  noise=silent)
    np.testing.assert_allclose(estimates, sim.true_parameters, atol=1e-9)


def test_batched_gauss_newton_equals_levenberg_marquardt(platform, feasible_poses):
    poses = feasible_poses[20:38]
    sim = simulate_experiments(platform.geometry, poses, 10, seed=11)
    prior = np.full(42, 2e-3)
    estimates, _ = identify_batch(platform.geometry, sim.measured_poses, sim.readings,
                                  prior_std_m=prior, estimator="per-leg")
    for trial in range(10):
        lm = identify(platform, sim.measured_poses[trial], sim.readings[trial], method="lm",
                      prior_std_m=prior, estimator="per-leg")
        # both converged: they agree to a tiny fraction of the statistical uncertainty
        assert np.all(np.abs(lm.parameters - estimates[trial]) < 1e-5 * lm.predicted_std_m)
        # the noisy fit is really a fit: residuals at the noise level, not zero
        assert 1e-7 < lm.residual_rms_m.max() < 1e-4


def test_predicted_std_agrees_with_monte_carlo_within_10_percent(platform, feasible_poses):
    poses = feasible_poses[40:58]
    result = monte_carlo(platform, poses, trials=1000, seed=3)
    ratio = result.simulated_std / result.predicted_std
    assert np.all(np.abs(ratio - 1) < 0.10), ratio
    gaussian = NoiseModel(distribution="gaussian")
    assert np.all(predicted_std(platform.geometry, poses, gaussian) > result.predicted_std)


def test_before_calibration_errors_follow_the_uniform_perturbation(platform, feasible_poses):
    result = monte_carlo(platform, feasible_poses[:18], trials=500, seed=2, perturbation_m=4e-3)
    # |U(-a, a)| is U(0, a): mean a / 2, std a / sqrt(12)
    assert result.before_mean == pytest.approx(2e-3, rel=0.02)
    assert result.before_std == pytest.approx(4e-3 / np.sqrt(12), rel=0.03)
    assert result.after_mean < result.before_mean / 2


def test_simulation_is_seeded_and_bounded(platform, feasible_poses):
    poses = feasible_poses[:8]
    first = simulate_experiments(platform.geometry, poses, 3, seed=9)
    again = simulate_experiments(platform.geometry, poses, 3, seed=9)
    other = simulate_experiments(platform.geometry, poses, 3, seed=10)
    np.testing.assert_array_equal(first.readings, again.readings)
    assert not np.allclose(first.readings, other.readings)
    pose_noise = first.measured_poses - first.true_poses
    assert np.abs(pose_noise[..., :3]).max() <= 1e-5
    assert np.abs(pose_noise[..., 3:]).max() <= np.radians(0.01)
    assert np.abs(first.true_parameters - platform.geometry.parameter_vector()).max() <= 5e-3
    assert np.abs(first.readings - first.commanded_readings[None]).max() <= 1e-5


def test_simulated_robots_are_commanded_by_readings(platform):
    from gough_pin.design.planner import plan
    from gough_pin.kinematics import closed_form

    poses = plan(platform, 18).poses  # corners: every leg at a stroke end
    sim = simulate_experiments(platform.geometry, poses, 20, seed=5)
    np.testing.assert_allclose(sim.commanded_readings, platform.inverse_kinematics(poses),
                               atol=1e-15)
    low, high = platform.geometry.reading_range
    for trial in range(20):  # independent check: each true robot's IK at its true poses
        true = platform.geometry.with_parameters(sim.true_parameters[trial])
        reached = closed_form.readings(sim.true_poses[trial], true.base_anchors,
                                       true.platform_anchors, true.leg_offsets)
        np.testing.assert_allclose(reached, sim.commanded_readings, atol=1e-12)
        # the old simulation (true robot at the nominal poses) read beyond the stroke
        at_nominal = closed_form.readings(poses, true.base_anchors, true.platform_anchors,
                                          true.leg_offsets)
        assert (at_nominal < low - 1e-4).any() or (at_nominal > high + 1e-4).any()
    assert np.abs(sim.true_poses - poses[None]).max() > 1e-4  # the robots really differ


def test_identifiability_errors(platform, feasible_poses):
    readings = platform.inverse_kinematics(feasible_poses[:6])
    with pytest.raises(IdentifiabilityError, match="6 distinct pose.*at least 7"):
        identify(platform, feasible_poses[:6], readings)
    repeated = np.repeat(feasible_poses[:3], 4, axis=0)
    with pytest.raises(IdentifiabilityError, match="3 distinct"):
        identify(platform, repeated, platform.inverse_kinematics(repeated))
    home = platform.geometry.home_pose
    # pure translations along z: every leg sees the same direction family -> rank deficient
    lifted = np.array([home + [0, 0, dz, 0, 0, 0] for dz in np.linspace(-0.05, 0.05, 9)])
    with pytest.raises(IdentifiabilityError, match="leg 1: .*unidentifiable"):
        identify(platform, lifted, platform.inverse_kinematics(lifted), prior_std_m=None)
    # with the prior the same poses calibrate: what they cannot see stays at the drawing
    result = identify(platform, lifted, platform.inverse_kinematics(lifted))
    np.testing.assert_allclose(result.parameters, platform.geometry.parameter_vector(),
                               atol=1e-12)


def test_measurement_errors(platform, feasible_poses):
    poses = feasible_poses[:10].copy()
    readings = platform.inverse_kinematics(poses)
    bad = readings.copy()
    bad[4, 2] = np.nan
    with pytest.raises(MeasurementError, match="reading row 4 column L3 is not finite"):
        identify(platform, poses, bad)
    bad = readings.copy()
    bad[7, 5] = 180.0  # millimetres by mistake
    with pytest.raises(MeasurementError, match="row 7 column L6 .* far outside"):
        identify(platform, poses, bad)
    poses[1, 3] = np.inf
    with pytest.raises(MeasurementError, match="pose row 1 column q1"):
        identify(platform, poses, readings)
    with pytest.raises(MeasurementError, match="shape"):
        identify(platform, feasible_poses[:10], readings[:9])


def test_gls_equals_an_independent_least_squares_over_all_42(platform, feasible_poses):
    from scipy.optimize import least_squares

    from gough_pin.measurement.covariance import pose_covariances
    from gough_pin.measurement.jacobian import constraint_residuals
    from gough_pin.measurement.simulation import PAPER_NOISE

    poses = feasible_poses[60:80]
    sim = simulate_experiments(platform.geometry, poses, 3, seed=12)
    prior = np.full(42, 3e-3)
    nominal = platform.geometry.parameter_vector()
    estimates, _ = identify_batch(platform.geometry, sim.measured_poses, sim.readings,
                                  prior_std_m=prior)
    for trial in range(3):
        covariances = pose_covariances(platform.geometry, sim.measured_poses[trial],
                                       PAPER_NOISE, sim.readings[trial])
        root = np.linalg.cholesky(np.linalg.inv(covariances))  # P = L L^T: whiten by L^T

        def fun(p, trial=trial, root=root):
            r = constraint_residuals(p, sim.measured_poses[trial], sim.readings[trial]).T
            return np.concatenate([np.einsum("nji,nj->ni", root, r).ravel(),
                                   (p - nominal) / prior])

        reference = least_squares(fun, nominal, xtol=1e-15, ftol=1e-15, gtol=1e-15).x
        result = identify(platform, sim.measured_poses[trial], sim.readings[trial],
                          prior_std_m=prior)
        np.testing.assert_allclose(result.parameters, estimates[trial], atol=1e-12)
        assert np.all(np.abs(reference - estimates[trial]) < 1e-4 * result.predicted_std_m)


def test_gls_beats_per_leg_and_its_covariance_is_right(platform):
    from gough_pin.design.planner import plan

    poses = plan(platform, 18).poses
    gls = monte_carlo(platform, poses, trials=1000, seed=6)
    per_leg = monte_carlo(platform, poses, trials=1000, seed=6, estimator="per-leg")
    assert per_leg.after_mean / gls.after_mean > 1.3  # the shared pose noise, used
    ratio = gls.simulated_std / gls.predicted_std
    assert np.all(np.abs(ratio - 1) < 0.12), ratio
    result = identify(platform, poses, platform.inverse_kinematics(poses))
    off_block = result.covariance_m2.copy()
    for leg in range(6):
        off_block[7 * leg:7 * leg + 7, 7 * leg:7 * leg + 7] = 0
    assert np.abs(off_block).max() > 0.1 * np.abs(np.diag(result.covariance_m2)).min()


def test_pose_major_rows_reorder_the_block_diagonal_jacobian(platform, feasible_poses):
    from gough_pin.measurement.jacobian import leg_jacobians, parameter_jacobian, pose_major_rows

    poses = feasible_poses[:9]
    blocks = leg_jacobians(platform.geometry, poses)
    rows = pose_major_rows(blocks)  # (N, 6, 42), pose-major
    stacked = parameter_jacobian(platform.geometry, poses)  # (6N, 42), leg-major (block_diag)
    np.testing.assert_array_equal(rows.transpose(1, 0, 2).reshape(-1, 42), stacked)
