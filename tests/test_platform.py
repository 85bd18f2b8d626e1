"""Kinematics against independent computations: closed form vs Pinocchio, finite differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import gough_pin
from gough_pin.errors import ForwardKinematicsError, MeasurementError, PoseError
from gough_pin.pose import rotation_matrices

PLATFORM = gough_pin.load_platform()
BOX = np.array([[-0.15, 0.16], [-0.17, 0.17], [0.52, 0.67], [-0.37, 0.37], [-0.3, 0.38],
                [-0.4, 0.52]])


@st.composite
def feasible_pose(draw: st.DrawFn) -> np.ndarray:
    pose = np.array([draw(st.floats(lo, hi, allow_nan=False)) for lo, hi in BOX])
    assume(PLATFORM.is_feasible(pose))
    return pose


@settings(max_examples=1000, deadline=None, suppress_health_check=[HealthCheck.filter_too_much,
                                                                    HealthCheck.too_slow])
@given(feasible_pose())
def test_forward_of_inverse_kinematics_round_trips(pose: np.ndarray) -> None:
    readings = PLATFORM.inverse_kinematics(pose)
    recovered = PLATFORM.forward_kinematics(readings, continuation_steps=2)
    assert np.abs(recovered[:3] - pose[:3]).max() < 1e-9
    assert np.abs(recovered[3:] - pose[3:]).max() < 1e-9


def test_batched_forward_matches_pinocchio_forward(feasible_poses: np.ndarray) -> None:
    readings = PLATFORM.inverse_kinematics(feasible_poses)
    batch = PLATFORM.forward_kinematics_batch(readings)
    for k in range(0, len(batch), 20):
        single = PLATFORM.forward_kinematics(readings[k])
        np.testing.assert_allclose(batch[k], single, atol=1e-10)
    np.testing.assert_allclose(batch, feasible_poses, atol=1e-9)


def test_pinocchio_closure_of_ik_configuration(feasible_poses: np.ndarray) -> None:
    data = PLATFORM.model.createData()
    g = PLATFORM.geometry
    for pose in feasible_poses[:50]:
        q = PLATFORM.configuration(pose)
        assert np.abs(PLATFORM.closure_residual(q)).max() < 1e-12
        np.testing.assert_allclose(q[PLATFORM.actuated_q], PLATFORM.inverse_kinematics(pose),
                                   atol=1e-14)
        # independent check of the anchor positions: Pinocchio frames vs P + R b
        pin.framesForwardKinematics(PLATFORM.model, data, q)
        rot = Rotation.from_euler("xyz", pose[3:]).as_matrix()
        for leg in range(6):
            frame = PLATFORM.model.getFrameId(f"platform_anchor_{leg + 1}")
            expected = pose[:3] + rot @ g.platform_anchors[leg]
            np.testing.assert_allclose(data.oMf[frame].translation, expected, atol=1e-14)
        np.testing.assert_allclose(PLATFORM.pose_from_configuration(q), pose, atol=1e-14)


def test_constraint_jacobian_matches_finite_differences(feasible_poses: np.ndarray) -> None:
    q = PLATFORM.configuration(feasible_poses[3])
    rng = np.random.default_rng(0)
    q = pin.integrate(PLATFORM.model, q, rng.normal(0, 0.01, PLATFORM.model.nv))
    residual, jac = PLATFORM.constraint_jacobian(q)
    h = 1e-6
    numeric = np.empty_like(jac)
    for k in range(PLATFORM.model.nv):
        step = np.zeros(PLATFORM.model.nv)
        step[k] = h
        plus = PLATFORM.closure_residual(pin.integrate(PLATFORM.model, q, step))
        minus = PLATFORM.closure_residual(pin.integrate(PLATFORM.model, q, -step))
        numeric[:, k] = (plus - minus) / (2 * h)
    np.testing.assert_allclose(jac, numeric, atol=1e-8)
    assert np.abs(residual).max() > 1e-4  # really off closure: a velocity-level Jacobian fails


def _twist_between(pose0: np.ndarray, pose1: np.ndarray, h: float) -> np.ndarray:
    r0, r1 = rotation_matrices(np.stack([pose0[3:], pose1[3:]]))
    omega = Rotation.from_matrix(r1 @ r0.T).as_rotvec()
    return np.concatenate([(pose1[:3] - pose0[:3]) / h, omega / h])


def test_inverse_jacobian_matches_finite_differences(feasible_poses: np.ndarray) -> None:
    h = 1e-6
    for pose in feasible_poses[:20]:
        jac_inv = PLATFORM.inverse_jacobian(pose)
        for k in range(6):
            twist = np.zeros(6)
            twist[k] = 1.0
            rot = Rotation.from_euler("xyz", pose[3:])
            moved = [pose.copy(), pose.copy()]
            for m, sign in enumerate((1.0, -1.0)):
                moved[m][:3] += sign * h * twist[:3]
                moved[m][3:] = (Rotation.from_rotvec(sign * h * twist[3:]) * rot).as_euler("xyz")
            numeric = (PLATFORM.inverse_kinematics(moved[0]) -
                       PLATFORM.inverse_kinematics(moved[1])) / (2 * h)
            np.testing.assert_allclose(jac_inv[:, k], numeric, atol=1e-7)


def test_pinocchio_jacobian_inverts_analytic_and_matches_fk_differences(
    feasible_poses: np.ndarray,
) -> None:
    h = 1e-6
    for pose in feasible_poses[:20]:
        jac = PLATFORM.jacobian(pose)
        assert np.abs(jac @ PLATFORM.inverse_jacobian(pose) - np.eye(6)).max() < 1e-9
    pose = feasible_poses[0]
    readings = PLATFORM.inverse_kinematics(pose)
    jac = PLATFORM.jacobian(pose)
    for leg in range(6):
        delta = np.zeros(6)
        delta[leg] = h
        plus = PLATFORM.forward_kinematics(readings + delta, guess=pose)
        minus = PLATFORM.forward_kinematics(readings - delta, guess=pose)
        numeric = _twist_between(minus, plus, 2 * h)
        np.testing.assert_allclose(jac[:, leg], numeric, atol=1e-6)


def test_conditioning_drops_towards_singularity() -> None:
    home = PLATFORM.geometry.home_pose
    twisted = home.copy()
    twisted[5] = 1.3  # large yaw approaches the classic rotation singularity
    assert 0 < PLATFORM.conditioning(twisted) < PLATFORM.conditioning(home) <= 1


def test_forward_kinematics_errors() -> None:
    with pytest.raises(MeasurementError, match="row 0 leg 3 is not finite"):
        PLATFORM.forward_kinematics([0.1, 0.1, np.nan, 0.1, 0.1, 0.1])
    with pytest.raises(MeasurementError, match="shape"):
        PLATFORM.forward_kinematics([0.1, 0.1])
    with pytest.raises(ForwardKinematicsError, match="did not converge|singular") as info:
        PLATFORM.forward_kinematics(np.full(6, 5.0), max_iterations=8)
    assert info.value.residual_m is not None and info.value.residual_m > 1e-6
    with pytest.raises(ForwardKinematicsError, match="row"):
        PLATFORM.forward_kinematics_batch(np.array([[0.1] * 6, [-0.7] * 6]))
    with pytest.raises(PoseError, match="pose row 0 column 2 is not finite"):
        PLATFORM.inverse_kinematics([0, 0, np.inf, 0, 0, 0])


def test_continuation_keeps_the_working_assembly_mode(feasible_poses: np.ndarray) -> None:
    far = feasible_poses[np.argmax(np.abs(feasible_poses[:, 3:]).max(axis=1))]
    readings = PLATFORM.inverse_kinematics(far)
    pose = PLATFORM.forward_kinematics(readings, continuation_steps=5)
    np.testing.assert_allclose(pose, far, atol=1e-9)


def test_continuation_reaches_far_readings_on_the_home_branch(platform, feasible_poses):
    targets = platform.inverse_kinematics(feasible_poses[:40])
    result = platform.solve_by_continuation(targets, steps=4)
    assert result.converged.all()
    np.testing.assert_allclose(result.poses, feasible_poses[:40], atol=1e-9)
    np.testing.assert_allclose(platform.inverse_kinematics(result.poses), targets, atol=1e-12)
