"""The batched leg kernels of :mod:`gough_pin.kinematics.closed_form` (coordinate by
coordinate, used by the device Monte Carlo) against independent computations: Pinocchio's
SE3 action on each anchor, finite differences of the readings, and the batched forward
kinematics against each robot's readings."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

import gough_pin
from gough_pin.kinematics import closed_form
from gough_pin.kinematics.workspace_sampling import random_feasible_poses
from gough_pin.pose import rotation_matrices


def _rigs(count: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    platform = gough_pin.load_platform()
    g = platform.geometry
    rng = np.random.default_rng(seed)
    parameters = g.parameter_vector() + rng.uniform(-2e-3, 2e-3, (count, 42)) * g.length_scale_m
    poses = np.stack([random_feasible_poses(platform, 5, seed=seed + k) for k in range(count)])
    return parameters, poses


def _legs_by_pinocchio(parameters: np.ndarray, pose: np.ndarray) -> tuple[np.ndarray, ...]:
    """Leg vectors, rotated anchors and R of one robot at one pose, by Pinocchio's SE3."""
    per_leg = parameters.reshape(6, 7)
    placement = pin.SE3(rotation_matrices(pose[None, 3:])[0], pose[:3])
    world = np.array([placement.act(b) for b in per_leg[:, 3:6]])
    return world - per_leg[:, 0:3], world - pose[:3], placement.rotation


def test_leg_lengths_and_jacobians_equal_pinocchios_anchors():
    parameters, poses = _rigs(3, 1)
    lengths = closed_form.leg_lengths_many(parameters, poses)
    inverse, body = closed_form.leg_jacobians_many(poses, parameters)
    assert lengths.shape == (3, 5, 6) and inverse.shape == (3, 5, 6, 6)
    assert body.shape == (3, 5, 6, 3)
    for t in range(3):
        for n in range(5):
            legs, rotated, rot = _legs_by_pinocchio(parameters[t], poses[t, n])
            norms = np.linalg.norm(legs, axis=1)
            units = legs / norms[:, None]
            np.testing.assert_allclose(lengths[t, n], norms, rtol=1e-14)
            np.testing.assert_allclose(inverse[t, n, :, :3], units, atol=1e-14)
            np.testing.assert_allclose(inverse[t, n, :, 3:], np.cross(rotated, units), atol=1e-14)
            np.testing.assert_allclose(body[t, n], units @ rot, atol=1e-14)


def test_inverse_jacobians_are_the_derivatives_of_the_readings():
    parameters, poses = _rigs(2, 7)
    inverse = closed_form.inverse_jacobian_many(
        poses, parameters.reshape(2, 6, 7)[:, :, 0:3], parameters.reshape(2, 6, 7)[:, :, 3:6])
    step = 1e-6
    for t in range(2):
        for n in range(5):
            pose = poses[t, n]
            rot = rotation_matrices(pose[None, 3:])[0]
            columns = []
            for k in range(6):  # the platform twist [v, omega] in the base frame
                twist = np.zeros(6)
                twist[k] = step
                moved = []
                for sign in (1.0, -1.0):
                    turned = pin.exp3(sign * twist[3:]) @ rot
                    angles = pin.rpy.matrixToRpy(turned)
                    shifted = np.r_[pose[:3] + sign * twist[:3], angles]
                    moved.append(closed_form.leg_lengths_many(parameters[t][None],
                                                              shifted[None, None])[0, 0])
                columns.append((moved[0] - moved[1]) / (2 * step))
            np.testing.assert_allclose(inverse[t, n], np.array(columns).T, atol=1e-8)


def test_batched_forward_kinematics_reaches_each_robots_readings():
    parameters, poses = _rigs(4, 3)
    targets = closed_form.leg_lengths_many(parameters, poses) - parameters.reshape(4, 6, 7)[
        None, :, :, 6].swapaxes(0, 1)
    start = poses + np.random.default_rng(0).normal(0.0, 0.02, poses.shape)
    start[:, 0] += 0.1  # one row far away: it iterates alone after the others stop
    found, residual = closed_form.forward_kinematics_many(parameters, targets, start, 1.0)
    np.testing.assert_allclose(found, poses, atol=1e-12)
    assert residual.max() < 1e-14
    for t in range(4):  # the same rows one robot at a time
        alone, _ = closed_form.forward_kinematics_many(parameters[t][None], targets[t],
                                                       start[t], 1.0)
        np.testing.assert_allclose(alone[0], found[t], atol=1e-15)
