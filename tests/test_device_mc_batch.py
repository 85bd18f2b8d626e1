"""Issue 16: the pieces of the fast batched device Monte Carlo against independent per-trial
computations: the rigs drawn ahead (the same random stream as the per-trial draws, failures
included), the structured batched normal equations (the dense whitened Jacobian of each
problem, Pinocchio's platform Jacobian), the stacked gauge alignment (the finite-difference
Gauss-Newton it replaced), the batched truth geometries (:meth:`Geometry.with_parameters`)."""

from __future__ import annotations

import numpy as np
import pytest
from hexapods import ANY_HEXAPODS, HEXAPODS, telescope
from instruments import scaled_ballbar

import gough_pin
from gough_pin.calibration.device_experiments import (
    draw_experiments,
    perturbed_truth,
    simulate_measurements,
)
from gough_pin.calibration.forward_identification import ForwardBatch, _register_frame, _whitened
from gough_pin.errors import GoughPinError
from gough_pin.kinematics.geometry import Geometry
from gough_pin.kinematics.workspace_sampling import random_feasible_poses
from gough_pin.measurement.devices import PointsDevice, PoseDevice
from gough_pin.measurement.forward_model import ForwardModel, ParameterLayout
from gough_pin.measurement.forward_weights import prior_for, step_scale
from gough_pin.measurement.gauge import GAUGE_STEP, _moved, align, align_many
from gough_pin.measurement.simulation import NoiseModel


def _devices(geometry: Geometry) -> tuple:
    scale = geometry.length_scale_m
    targets = np.array([[0.25, 0.0, 0.03], [-0.12, 0.21, 0.03], [-0.12, -0.21, 0.03]]) * \
        scale / gough_pin.load_platform().geometry.length_scale_m
    return (PointsDevice(targets), PoseDevice(), scaled_ballbar(geometry))


def test_rigs_drawn_ahead_equal_the_per_trial_draws_failures_included():
    # a small hexapod perturbed so much that some rigs cannot reach the poses: the batched
    # drawing must count the same failures and put the same rigs and noise in the same order
    platform = gough_pin.Platform.from_geometry(HEXAPODS["scaled_0.01"]())
    g = platform.geometry
    poses = random_feasible_poses(platform, 12, seed=4)
    commanded = platform.inverse_kinematics(poses)
    noise = NoiseModel(distribution="gaussian")
    device = PointsDevice(np.array([[0.2, 0.0, 0.04], [-0.1, 0.18, 0.04]]) * g.length_scale_m)
    perturbation = 0.1 * g.length_scale_m
    for gain_error in (0.0, 1e-3):
        rng = np.random.default_rng(3)
        truths, readings, measured, failed = draw_experiments(
            g, device, perturbation, gain_error, commanded, poses, noise, rng, 40)
        reference = np.random.default_rng(3)
        loop, loop_failed = [], 0
        for _ in range(40):
            try:
                truth = perturbed_truth(g, device, perturbation, reference, gain_error)
                loop.append((truth, *simulate_measurements(truth, commanded, poses, noise,
                                                           reference)))
            except GoughPinError:
                loop_failed += 1
        assert 0 < failed == loop_failed < 20
        assert len(truths) == len(loop) == 40 - failed
        for truth, rows_in, rows_out, (ref, ref_in, ref_out) in zip(truths, readings, measured,
                                                                    loop):
            np.testing.assert_array_equal(truth.geometry.parameter_vector(),
                                          ref.geometry.parameter_vector())
            np.testing.assert_array_equal(truth.gains, ref.gains)
            np.testing.assert_array_equal(truth.device.device_from_base,
                                          ref.device.device_from_base)
            np.testing.assert_array_equal(truth.device.targets_m, ref.device.targets_m)
            np.testing.assert_array_equal(rows_in, ref_in)
            np.testing.assert_allclose(rows_out, ref_out, rtol=0, atol=1e-12 * g.length_scale_m)
        # the generator ends where the per-trial draws left it
        assert rng.bit_generator.state == reference.bit_generator.state


@pytest.mark.parametrize("build", [telescope, *[ANY_HEXAPODS[k] for k in sorted(ANY_HEXAPODS)]])
def test_with_parameters_many_equals_with_parameters(build):
    """The batched rigs equal :meth:`Geometry.with_parameters` one at a time, and are ``None``
    exactly where it raises: rigs near the drawing, one with a NaN, one whose home readings
    leave the range, one whose platform anchors collapse to a point (singular at home)."""
    g = build()
    rng = np.random.default_rng(1)
    length = g.length_scale_m
    parameters = g.parameter_vector() + rng.uniform(-1e-3, 1e-3, (6, 42)) * length
    parameters[1, 4] = np.nan
    parameters[2, 6] += 2.0 * g.stroke_m  # leg 1 reads far below its range at home
    parameters[3].reshape(6, 7)[:, 3:6] = 0.0
    for got, p in zip(g.with_parameters_many(parameters), parameters):
        try:
            want = g.with_parameters(p)
        except GoughPinError:
            want = None
        if want is None:
            assert got is None
            continue
        assert got is not None and got.allclose(want, atol=1e-12 * length)
        np.testing.assert_allclose(got.home_pose[:3], want.home_pose[:3], rtol=0,
                                   atol=1e-13 * length)
        np.testing.assert_allclose(got.home_pose[3:], want.home_pose[3:], rtol=0, atol=1e-13)
        np.testing.assert_allclose(got.base_cone_axes, want.base_cone_axes, atol=1e-15)
        assert got.length_scale_m == pytest.approx(want.length_scale_m, rel=1e-14)
    assert sum(r is None for r in g.with_parameters_many(parameters)) >= 2


@pytest.mark.parametrize("build", [lambda: gough_pin.load_platform().geometry, telescope])
def test_batched_normal_equations_equal_the_dense_whitened_jacobian(build):
    """Every instrument, with encoder gains, uneven pose weights, iterates off the drawing:
    the structured normal matrix and gradient equal A^T A and A^T r of each problem's dense
    whitened Jacobian, computed one problem at a time through Pinocchio's platform
    Jacobian."""
    g = build()
    platform = gough_pin.Platform.from_geometry(g)
    rng = np.random.default_rng(2)
    poses = random_feasible_poses(platform, 7, seed=5)
    noise = NoiseModel(distribution="gaussian")
    for device in _devices(g):
        index, labels = device.experiment_labels(len(poses))
        records, device = poses[index], device.with_row_labels(labels)
        commanded = platform.inverse_kinematics(records)
        layout = ParameterLayout.for_device(device, gains=True)
        model = ForwardModel(g, device, layout, "closed-form")
        truths = [perturbed_truth(g, device, 1e-3 * g.length_scale_m, rng, 1e-3)
                  for _ in range(3)]
        readings = np.array([commanded + 1e-6 * rng.normal(size=commanded.shape)
                             for _ in truths])
        measured = np.array([simulate_measurements(t, commanded, records, noise, rng)[1]
                             for t in truths])
        models = [_register_frame(model, measured[t], readings[t], records)
                  for t in range(3)]
        prior = prior_for(model, np.full(42, 1e-3 * g.length_scale_m), 1e-3)
        weights = rng.uniform(0.25, 4.0, (3, len(records)))  # w Sigma^-1 per pose
        batch = ForwardBatch(models, readings, measured, np.tile(records, (3, 1, 1)), noise,
                             np.where(np.isfinite(prior), 1 / prior, 0.0),
                             model.initial_vector(), step_scale(model, prior), weights)
        thetas = model.initial_vector() + 1e-4 * g.length_scale_m * rng.normal(
            size=(3, layout.size))
        if layout.device_frame and device.has_frame:
            thetas[:, layout.frame_slice] = 0.0  # folded, as the fit keeps them
        found, closed = batch.poses(thetas, models)
        assert closed.all()
        cost, normal, gradient = batch.normal_equations(thetas, models, found, closed)
        for t in range(3):
            dense = ForwardModel(g, models[t].device, layout, "pinocchio")
            r, a, _, _ = _whitened(dense, thetas[t], measured[t], readings[t], records, noise)
            rows = np.sqrt(np.repeat(weights[t], device.rows))  # of the whitened rows
            r, a = r * rows, a * rows[:, None]
            scale = np.abs(a.T @ a).max()
            np.testing.assert_allclose(normal[t], a.T @ a, rtol=0, atol=1e-9 * scale)
            np.testing.assert_allclose(gradient[t], a.T @ r, rtol=0,
                                       atol=1e-9 * np.abs(a.T @ r).max())
            np.testing.assert_allclose(cost[t], r @ r, rtol=1e-9)


def _align_by_finite_differences(model: ForwardModel, theta, reference):
    """The alignment the stacked one replaced: Gauss-Newton on the gauge twists applied to
    ``theta``, central-difference Jacobian, one estimate at a time."""
    kinds = int(model.layout.device_frame) + int(model.layout.targets)
    twists = np.zeros(6 * kinds)

    def moved(t):
        base = t[:6] if model.layout.device_frame else None
        platform = (t[6:] if model.layout.device_frame else t[:6]) if model.layout.targets \
            else None
        return _moved(model, theta, base, platform)

    for _ in range(10):
        current = moved(twists)
        jac = np.empty((len(theta), len(twists)))
        for k in range(len(twists)):
            e = np.zeros(len(twists))
            e[k] = GAUGE_STEP
            jac[:, k] = (moved(twists + e) - moved(twists - e)) / (2 * GAUGE_STEP)
        step = np.linalg.lstsq(jac, reference - current, rcond=None)[0]
        twists += step
        if np.abs(step).max() < 1e-14:
            break
    return moved(twists)


def test_stacked_alignment_equals_the_finite_difference_alignment():
    g = gough_pin.load_platform().geometry
    rng = np.random.default_rng(6)
    for device in _devices(g):
        layout = ParameterLayout.for_device(device)
        model = ForwardModel(g, device, layout, "closed-form")
        references = model.initial_vector() + 1e-3 * rng.normal(size=(4, layout.size))
        # estimates: the references moved along their gauge (large motions) plus an error
        estimates = []
        for reference in references:
            base = np.r_[0.02 * rng.normal(size=3), 0.1 * rng.normal(size=3)]
            platform = np.r_[0.02 * rng.normal(size=3), 0.1 * rng.normal(size=3)]
            moved = _moved(model, reference, base if layout.device_frame else None,
                           platform if layout.targets else None)
            estimates.append(moved + 1e-4 * rng.normal(size=layout.size))
        estimates = np.array(estimates)
        stacked = align_many(model, estimates, references)
        for estimate, reference, aligned in zip(estimates, references, stacked):
            expected = _align_by_finite_differences(model, estimate, reference)
            np.testing.assert_allclose(aligned, expected, rtol=0, atol=1e-10)
            np.testing.assert_allclose(align(model, estimate, reference), aligned, rtol=0,
                                       atol=1e-13)
            # the misfit is far below the gauge motion the alignment undid
            assert np.abs(aligned - reference).max() < 1e-2 * np.abs(estimate - reference).max()


@pytest.mark.parametrize("build", [lambda: gough_pin.load_platform().geometry, telescope])
def test_free_directions_many_span_the_complement_of_the_gauge(build):
    """The batched free directions of every instrument's layout, at iterates off the drawing:
    orthonormal, orthogonal to the scaled gauge (:func:`gauge_basis`, one at a time), and the
    same subspace as the SVD null space :func:`free_directions` (equal projectors)."""
    from gough_pin.measurement.gauge import free_directions, free_directions_many, gauge_basis

    g = build()
    rng = np.random.default_rng(7)
    for device in _devices(g):
        layout = ParameterLayout.for_device(device, gains=True)
        model = ForwardModel(g, device, layout, "closed-form")
        scale = rng.uniform(0.5, 2.0, layout.size) * 1e-3 * g.length_scale_m
        thetas = model.initial_vector() + 1e-3 * g.length_scale_m * rng.normal(
            size=(4, layout.size))
        if layout.device_frame and device.has_frame:
            thetas[:, layout.frame_slice] = 0.0
        many = free_directions_many(model, thetas, scale)
        for theta, basis in zip(thetas, many):
            gauge = gauge_basis(model, theta) / scale[:, None]
            assert basis.shape == (layout.size, layout.size - gauge.shape[1])
            np.testing.assert_allclose(basis.T @ basis, np.eye(basis.shape[1]), atol=1e-12)
            assert np.abs(gauge.T @ basis).max() <= 1e-10 * np.abs(gauge).max()
            single = free_directions(model, theta, scale)
            np.testing.assert_allclose(basis @ basis.T, single @ single.T, atol=1e-10)
