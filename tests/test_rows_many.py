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
from gough_pin.pose import rotation_matrices, rotation_vectors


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
    equal the instrument's calls one at a time.  (The ballbar's calls one at a time are its
    ``rows_many`` of a batch of one: for it this checks the batching only, and
    :func:`test_ballbar_rows_many_against_the_distance_and_finite_differences` the values.)"""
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


def _bar_distances(poses, ball, stations, labels):
    """The ballbar reading written out record by record: :math:`|P + R t - c_s|`."""
    return np.array([np.linalg.norm(p[:3] + r @ ball - stations[s])
                     for p, r, s in zip(poses, rotation_matrices(poses[:, 3:]), labels)])


@pytest.mark.parametrize("name", ["bundled", sorted(ANY_HEXAPODS)[0]])
def test_ballbar_rows_many_against_the_distance_and_finite_differences(name):
    r"""The ballbar's ``rows_many`` (``T = 3`` perturbed ballbars, 3 stations) against an
    independent computation: the distances written out record by record, the twist rows by
    central differences of that distance along :math:`v` and :math:`\omega` (base frame:
    :math:`P + \epsilon v`, :math:`\exp(\epsilon \omega) R`), the station and platform
    ball columns by central differences in :math:`c_s` and :math:`t`; and its calls one at a
    time equal the batch."""
    g = gough_pin.load_platform().geometry if name == "bundled" else ANY_HEXAPODS[name]()
    platform = gough_pin.Platform.from_geometry(g)
    length = g.length_scale_m
    rng = np.random.default_rng(7)
    device = _instruments(g)[-1]
    index, labels = device.experiment_labels(4)
    device = device.with_row_labels(labels)
    poses = np.array([random_feasible_poses(platform, 4, seed=s)[index] for s in range(3)])
    devices = [perturbed_truth(g, device, 1e-3 * length, rng).device for _ in range(3)]
    measured, twist, own = rows_many(devices, poses)
    step = 1e-6 * length
    for d, p, rows, twist_rows, own_rows in zip(devices, poses, measured, twist, own):
        ball, stations = d.platform_ball_m, d.stations_m
        np.testing.assert_allclose(rows[:, 0], _bar_distances(p, ball, stations, labels),
                                   rtol=0, atol=1e-15 * length)
        numeric = np.empty((len(p), 6))
        rot = rotation_matrices(p[:, 3:])
        for k in range(6):
            moved = []
            for sign in (1.0, -1.0):
                e = sign * step * np.eye(6)[k]
                turned = np.array([pin.exp3(e[3:] / length) @ r for r in rot])
                moved.append(np.array([np.linalg.norm(x[:3] + e[:3] + r @ ball - stations[s])
                                       for x, r, s in zip(p, turned, labels)]))
            numeric[:, k] = (moved[0] - moved[1]) / (2 * step) * (length if k >= 3 else 1.0)
        np.testing.assert_allclose(twist_rows[:, 0], numeric, rtol=0, atol=1e-8 * length)
        unknowns = np.concatenate([stations.reshape(-1), ball])
        numeric = np.empty((len(p), len(unknowns)))
        for k in range(len(unknowns)):
            plus, minus = unknowns.copy(), unknowns.copy()
            plus[k] += step
            minus[k] -= step
            numeric[:, k] = (_bar_distances(p, plus[-3:], plus[:-3].reshape(-1, 3), labels)
                             - _bar_distances(p, minus[-3:], minus[:-3].reshape(-1, 3), labels)
                             ) / (2 * step)
        np.testing.assert_allclose(own_rows[:, 0], numeric, rtol=0, atol=1e-8)
        np.testing.assert_array_equal(d.measure(p), rows)
        np.testing.assert_array_equal(d.twist_jacobian(p), twist_rows)
        np.testing.assert_array_equal(
            np.concatenate([d.base_unknown_jacobian(p), d.platform_unknown_jacobian(p)], axis=2),
            own_rows)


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
