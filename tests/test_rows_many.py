"""The batched instrument rows (``rows_many``) against each instrument's own calls, and the
vectorised rotation logarithm against Pinocchio's ``log3``."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hexapods import ANY_HEXAPODS

import gough_pin
from gough_pin.calibration.device_experiments import perturbed_truth
from gough_pin.kinematics.workspace_sampling import random_feasible_poses
from gough_pin.measurement.ballbar import BallbarDevice
from gough_pin.measurement.devices import (
    PointsDevice,
    PoseDevice,
    rows_many,
    rows_one_at_a_time,
)
from gough_pin.pose import rotation_vectors


def _instruments(g):
    length = g.length_scale_m
    targets = length * np.array([[0.5, 0.0, 0.06], [-0.24, 0.42, 0.06], [-0.24, -0.42, 0.06]])
    ballbar = BallbarDevice(length * np.array([0.14, -0.07, 0.11]),
                            length * np.array([[0.47, 0.17, 0.07], [-0.43, 0.25, 0.07],
                                               [0.0, -0.5, 0.07]]))
    return [PoseDevice(), PointsDevice(targets), PointsDevice(targets[:1]), ballbar]


@pytest.mark.parametrize("name", ["bundled", *sorted(ANY_HEXAPODS)[:2]])
def test_vectorised_rows_equal_each_instruments_own_calls(name):
    """Every vectorised ``rows_many`` (pose, points with 3 and 1 targets, a ballbar at 3
    stations), ``T = 4`` perturbed instruments each in its own frame, at different poses per
    instrument: rows, twist Jacobian and own columns (base only, platform only, both, none)
    equal the instrument's calls one at a time."""
    g = gough_pin.load_platform().geometry if name == "bundled" else ANY_HEXAPODS[name]()
    platform = gough_pin.Platform.from_geometry(g)
    rng = np.random.default_rng(4)
    for device in _instruments(g):
        index, labels = device.experiment_labels(5)
        device = device.with_row_labels(labels)
        poses = np.array([random_feasible_poses(platform, 5, seed=s)[index] for s in range(4)])
        devices = [perturbed_truth(g, device, 1e-3 * g.length_scale_m, rng).device
                   for _ in range(4)]
        assert type(devices[0]).rows_many is not None
        for base, platform_side in ((True, True), (True, False), (False, True),
                                    (False, False)):
            fast = rows_many(devices, poses, True, base, platform_side)
            slow = rows_one_at_a_time(devices, poses, True, base, platform_side)
            for got, want in zip(fast, slow):
                if want is None:
                    assert got is None
                    continue
                assert got.shape == want.shape
                np.testing.assert_allclose(got, want, rtol=0, atol=1e-13)
        measured, twist, own = rows_many(devices, poses, jacobians=False)
        assert twist is None and own is None
        np.testing.assert_allclose(measured, slow[0], rtol=0, atol=1e-13)


def test_rows_many_falls_back_to_the_instruments_own_calls():
    """An instrument without a vectorised ``rows_many`` gets its calls in turn."""

    class Plain(PointsDevice):
        rows_many = None

    g = gough_pin.load_platform().geometry
    poses = random_feasible_poses(gough_pin.Platform.from_geometry(g), 3, seed=1)[None]
    plain = Plain(np.array([[0.2, 0.0, 0.03]]))
    fast = rows_many([plain], poses)
    want = (plain.measure(poses[0]), plain.twist_jacobian(poses[0]), np.concatenate(
        [plain.base_unknown_jacobian(poses[0]), plain.platform_unknown_jacobian(poses[0])],
        axis=2))
    for got, expected in zip(fast, want):
        np.testing.assert_array_equal(got[0], expected)


@pytest.mark.parametrize("angle", [0.0, 1e-12, 1e-7, 9.9e-5, 1.1e-4, 1e-2, 0.5, 2.0, 2.99,
                                   3.01, np.pi - 1e-4, np.pi - 1e-9])
def test_rotation_vectors_equal_pinocchio_log3(angle):
    """The vectorised logarithm against ``pin.log3`` on 200 random axes per angle, on both
    sides of the series and near-pi switches."""
    rng = np.random.default_rng(int(angle * 1e3))
    axes = rng.normal(size=(200, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    rotations = np.array([pin.exp3(angle * a) for a in axes])
    want = np.array([pin.log3(r) for r in rotations])
    got = rotation_vectors(rotations)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-13 + 1e-12 * (angle > 3.0))
