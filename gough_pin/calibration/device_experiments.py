r"""Simulated measuring-device experiments and their Monte Carlo (forward method).

The experiment that is really run: the controller commands encoder readings :math:`L_c` (the
nominal inverse kinematics of the planned poses); the real robot, with its true geometry and
encoder gains, goes to :math:`X = FK_{true}((1 + \gamma) L_c)`; the encoders report
:math:`L_c + \epsilon_L` and the device sees its targets at
:math:`{}^DT_0 (P + R t_j) + \epsilon_y`, in its own frame, wherever it stands.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from gough_pin.calibration.fit import MONTE_CARLO_DECREMENT_TOLERANCE
from gough_pin.calibration.forward_identification import (
    ForwardEstimates,
    forward_identify_many,
)
from gough_pin.calibration.monte_carlo import check_failures
from gough_pin.errors import ForwardKinematicsError, GoughPinError
from gough_pin.kinematics import closed_form
from gough_pin.kinematics.geometry import N_LEGS, N_PARAMETERS, Geometry
from gough_pin.measurement.device_truth import DeviceTruth
from gough_pin.measurement.devices import Device, rows_many
from gough_pin.measurement.forward_model import FK_TOLERANCE, ForwardModel
from gough_pin.measurement.gauge import align_many
from gough_pin.measurement.prior import PriorSpec, resolve_prior
from gough_pin.measurement.simulation import NoiseModel
from gough_pin.pose import FloatArray
from gough_pin.progress import progress

#: Where the simulated tracker stands by default, in length scales from the base centre.
TRACKER_DISTANCE_SCALES = 4.0


def tracker_frame(nominal: Geometry, rng: np.random.Generator,
                  length_scale_m: float | None = None) -> FloatArray:
    """A random ``device_from_base``: a tracker a few length scales away, turned anyhow
    (``length_scale_m``: ``nominal``'s when already known, as for a Monte Carlo's rigs)."""
    length = nominal.length_scale_m if length_scale_m is None else length_scale_m
    rotation = pin.exp3(rng.normal(0.0, 1.0, 3))
    direction = rng.normal(0.0, 1.0, 3)
    offset = TRACKER_DISTANCE_SCALES * length * direction / np.linalg.norm(direction)
    return pin.SE3(rotation, -rotation @ offset).homogeneous


def perturbed_truth(nominal: Geometry, device: Device, perturbation_m: float,
                    rng: np.random.Generator, gain_error: float = 0.0,
                    target_error_m: float | None = None, frame: FloatArray | None = None
                    ) -> DeviceTruth:
    """A true rig: parameters uniformly within ``perturbation_m`` of the drawing, encoder
    gains within ``gain_error``, targets within ``target_error_m`` (default the same as the
    parameters) of their nominal positions, the device at ``frame`` (default
    :func:`tracker_frame`)."""
    geometry = nominal.with_parameters(nominal.parameter_vector() + rng.uniform(
        -perturbation_m, perturbation_m, nominal.parameter_vector().shape))
    gains = rng.uniform(-gain_error, gain_error, N_LEGS) if gain_error > 0 else np.zeros(N_LEGS)
    frame = tracker_frame(nominal, rng) if frame is None else frame
    spread = perturbation_m if target_error_m is None else target_error_m
    return DeviceTruth(geometry, device.perturbed(rng, spread, frame), gains)


def reachable_true_poses(truth: DeviceTruth, commanded: FloatArray, guess: FloatArray
                         ) -> tuple[FloatArray, np.ndarray]:
    """Where the real robot goes at the commanded encoder readings, and which rows it really
    reaches (forward kinematics closes to 1e-9 of the length scale)."""
    poses, residual = closed_form.forward_kinematics_many(
        truth.geometry.parameter_vector()[None], commanded * (1.0 + truth.gains)[None], guess,
        truth.geometry.length_scale_m)
    reached = np.isfinite(residual[0]) & (residual[0] < 1e-9 * truth.geometry.length_scale_m)
    return poses[0], reached


def true_poses(truth: DeviceTruth, commanded: FloatArray, guess: FloatArray) -> FloatArray:
    """Where the real robot goes at the commanded encoder readings; a
    :class:`ForwardKinematicsError` that says what to do when it cannot get there (a pose
    near a singularity, or a perturbation too large for the platform)."""
    poses, reached = reachable_true_poses(truth, commanded, guess)
    if not reached.all():
        row = int(np.flatnonzero(~reached)[0])
        raise ForwardKinematicsError(
            f"the simulated rig cannot reach the commanded readings of pose {row} "
            f"({int((~reached).sum())} of {len(reached)} poses): that pose is too close to a "
            "singularity or the "
            "perturbation is too large for this platform; use a smaller --perturbation or "
            "plan the poses again (gough-pin plan --device ..., which keeps away from "
            "singular poses)")
    return poses


def simulate_measurements(truth: DeviceTruth, commanded: FloatArray, guess: FloatArray,
                          noise: NoiseModel, rng: np.random.Generator
                          ) -> tuple[FloatArray, FloatArray]:
    """Reported readings ``(n, 6)`` and device rows ``(n, m)`` of one experiment."""
    poses = true_poses(truth, commanded, guess)
    rows = truth.device.measure(poses)
    amplitudes = np.where(np.array(truth.device.row_units) == "rad", noise.angle_rad,
                          noise.position_m)
    measured = rows + noise.sample(rng, rows.shape, 1.0) * amplitudes[None]
    readings = commanded + noise.sample(rng, commanded.shape, noise.reading_m)
    return readings, measured


def draw_experiments(nominal: Geometry, device: Device, perturbation_m: float,
                     gain_error: float, commanded: FloatArray, poses: FloatArray,
                     noise: NoiseModel, rng: np.random.Generator, trials: int
                     ) -> tuple[list[DeviceTruth], list[FloatArray], list[FloatArray], int]:
    """``trials`` simulated experiments, exactly as ``trials`` calls of
    :func:`perturbed_truth` and :func:`simulate_measurements` in turn (the same random
    stream; a rig that cannot reach the commanded readings is counted and draws no noise),
    but batched: the rigs and their noise are drawn ahead assuming every rig reaches its
    poses, the true homes and the true poses of all rigs solved by one batched Newton each;
    at the first rig that does not reach them the generator is put back to where that
    rig's noise would have been drawn and the rigs after it are drawn again.

    Returns the truths, readings ``(n, 6)`` and device rows ``(n, m)`` of the rigs that
    reached their poses, and how many did not."""
    truths: list[DeviceTruth] = []
    readings: list[FloatArray] = []
    measured: list[FloatArray] = []
    failed = 0
    remaining = trials
    amplitudes = np.where(np.array(device.row_units) == "rad", noise.angle_rad,
                          noise.position_m)
    row_shape = (len(commanded), device.rows)
    length = nominal.length_scale_m
    while remaining > 0:
        drawn = []  # per rig: parameters, gains, device, state before its noise, noise
        for _ in range(remaining):  # the rigs ahead, in the seed's order (perturbed_truth)
            parameters = nominal.parameter_vector() + rng.uniform(
                -perturbation_m, perturbation_m, N_PARAMETERS)
            after_parameters = rng.bit_generator.state
            gains = rng.uniform(-gain_error, gain_error, N_LEGS) if gain_error > 0 \
                else np.zeros(N_LEGS)
            try:
                true_device = device.perturbed(rng, perturbation_m,
                                               tracker_frame(nominal, rng, length))
            except GoughPinError:  # perturbed_truth raises: counted, no noise drawn
                drawn.append((parameters, after_parameters, gains, None, None, None, None))
                continue
            before_noise = rng.bit_generator.state
            row_noise = noise.sample(rng, row_shape, 1.0)
            reading_noise = noise.sample(rng, commanded.shape, noise.reading_m)
            drawn.append((parameters, after_parameters, gains, true_device, before_noise,
                          row_noise, reading_noise))
        parameters = np.array([d[0] for d in drawn])
        gains = np.array([d[2] for d in drawn])
        geometries = nominal.with_parameters_many(parameters)
        scales = _length_scales(parameters, geometries)
        true, residual = closed_form.forward_kinematics_many(
            parameters, commanded[None] * (1.0 + gains)[:, None], poses, length)
        reached = np.all(np.isfinite(residual) & (residual < 1e-9 * scales[:, None]), axis=1)
        done = len(drawn)
        kept: list[tuple[int, FloatArray]] = []  # the rigs that reach their poses, their noise
        for k, (_, after_parameters, rig_gains, true_device, before_noise, row_noise,
                reading_noise) in enumerate(drawn):
            if geometries[k] is None:  # with_parameters raises before the rest is drawn
                failed += 1
                rng.bit_generator.state = after_parameters
                done = k + 1
                break
            if true_device is None:
                failed += 1
                continue
            if not reached[k]:  # true_poses raises: counted, no noise drawn, go on from there
                failed += 1
                rng.bit_generator.state = before_noise
                done = k + 1
                break
            truths.append(DeviceTruth(geometries[k], true_device, rig_gains))
            kept.append((k, row_noise))
            readings.append(commanded + reading_noise)
        if kept:  # what every kept rig's device sees, all at once
            rows = rows_many([drawn[k][3] for k, _ in kept], true[[k for k, _ in kept]],
                             jacobians=False)[0]
            measured.extend(row + row_noise * amplitudes[None]
                            for row, (_, row_noise) in zip(rows, kept))
        remaining -= done
    return truths, readings, measured, failed


def _length_scales(parameters: FloatArray, geometries: list[Geometry | None]) -> FloatArray:
    """:attr:`Geometry.length_scale_m` ``(T,)`` of rigs with these parameters ``(T, 42)`` (the
    mean leg length at each one's home), all at once; NaN for a ``None``."""
    valid = np.array([g is not None for g in geometries])
    homes = np.array([g.home_pose if g is not None else np.full(6, np.nan) for g in geometries])
    lengths = closed_form.leg_lengths_many(np.where(valid[:, None], parameters, np.nan),
                                           homes[:, None]).mean(axis=2)[:, 0]
    return np.where(valid, lengths, np.nan)


@dataclass(frozen=True)
class DeviceMonteCarlo:
    """Forward-method Monte Carlo: per trial, the mean |parameter error| of the 42 geometric
    parameters before and after (after: in the truth's gauge), and the mean held-out
    prediction error of the device measurement (m; per point for a points device)."""

    before_m: FloatArray
    after_m: FloatArray
    holdout_m: FloatArray
    holdout_before_m: FloatArray
    #: trials that failed (unreachable readings, a fit that did not converge): counted, the
    #: statistics are over the others.
    failed_trials: int = 0

    @property
    def before_mean(self) -> float:
        return float(self.before_m.mean())

    @property
    def after_mean(self) -> float:
        return float(self.after_m.mean())

    @property
    def holdout_mean(self) -> float:
        return float(self.holdout_m.mean())

    def as_dict(self) -> dict[str, float]:
        from gough_pin.calibration.monte_carlo import mean_interval

        return {"before_mean_m": self.before_mean, "after_mean_m": self.after_mean,
                "after_mean_ci95_m": list(mean_interval(self.after_m)),
                "holdout_mean_m": self.holdout_mean,
                "holdout_before_mean_m": float(self.holdout_before_m.mean()),
                "trials": len(self.after_m) + self.failed_trials,
                "completed_trials": len(self.after_m), "failed_trials": self.failed_trials}


def device_monte_carlo(nominal: Geometry, device: Device, poses: FloatArray,
                       holdout_poses: FloatArray, trials: int = 100,
                       perturbation_m: float | None = None, noise: NoiseModel | None = None,
                       encoder_gains: bool = False, gain_error: float = 0.0, seed: int = 0,
                       prior_std_m: PriorSpec = "perturbation") -> DeviceMonteCarlo:
    """Simulate ``trials`` rigs, measure them at ``poses`` (commanded by readings), identify
    by the forward method, and score the parameters and the prediction at ``holdout_poses``.

    ``prior_std_m``: ``"perturbation"`` (the simulated spread, ``perturbation / sqrt 3``, as
    :func:`~gough_pin.calibration.monte_carlo.monte_carlo` does: the prior a user with that
    tolerance would give), ``"geometry"`` (the drawing's), a number, or ``None``."""
    noise = NoiseModel(distribution="gaussian") if noise is None else noise
    perturbation_m = 1.5e-3 * nominal.length_scale_m if perturbation_m is None \
        else perturbation_m
    prior = resolve_prior(nominal, prior_std_m, perturbation_m)
    target_std = float(prior.std_m.mean()) if prior.source == "perturbation" else None
    rng = np.random.default_rng(seed)
    commanded = closed_form.readings(poses, nominal.base_anchors, nominal.platform_anchors,
                                     nominal.leg_offsets)
    held = closed_form.readings(holdout_poses, nominal.base_anchors, nominal.platform_anchors,
                                nominal.leg_offsets)
    # the experiment's records (a pose per record, or a ballbar's pose x station)
    index, labels = device.experiment_labels(len(poses))
    poses, commanded, device = poses[index], commanded[index], device.with_row_labels(labels)
    index, held_labels = device.experiment_labels(len(holdout_poses))
    holdout_poses, held = holdout_poses[index], held[index]
    truths, readings, measured, failed = draw_experiments(
        nominal, device, perturbation_m, gain_error, commanded, poses, noise, rng, trials)
    before, after, holdout, holdout_before = [], [], [], []
    if truths:
        fits = forward_identify_many(nominal, device, np.array(readings), np.array(measured),
                                     noise, encoder_gains=encoder_gains,
                                     prior_std_m=prior, target_std_m=target_std,
                                     platform_jacobian="closed-form", near=poses,
                                     decrement_tolerance=MONTE_CARLO_DECREMENT_TOLERANCE)
        scores = _score_trials(nominal, device, fits, truths, held, holdout_poses,
                               held_labels)
        for k in progress(range(len(truths)), "device Monte Carlo", total=len(truths)):
            if scores[k] is None:
                failed += 1
                continue
            for column, value in zip((before, after, holdout, holdout_before), scores[k]):
                column.append(value)
    check_failures(failed, trials, "device Monte Carlo",
                   f"a simulated rig cannot reach the commanded readings (perturbation "
                   f"{perturbation_m:g} m) or its fit did not converge")
    return DeviceMonteCarlo(np.array(before), np.array(after), np.array(holdout),
                            np.array(holdout_before), failed_trials=failed)


def _score_trials(nominal: Geometry, device: Device, fits: ForwardEstimates,
                  truths: list[DeviceTruth], held: FloatArray, holdout_poses: FloatArray,
                  held_labels: object = None
                  ) -> list[tuple[float, float, float, float] | None]:
    """Each trial's mean |parameter error| before and after (in the truth's gauge) and its
    held-out prediction errors with the calibration and with the drawing
    (:func:`drawing_vector`), scored where the true rig reaches the held-out records; ``None``
    for a trial whose fit did not converge, whose rig reaches none of them, or whose
    calibration (or the drawing) cannot.  ``held_labels``: the held-out records' per-row
    settings (a ballbar's stations).  All trials at once: the held-out forward kinematics of
    all true rigs, of all calibrations and of the drawing (one batched Newton each, the
    drawing's shared by all trials), the true, fitted and drawn instruments' rows
    (:func:`~gough_pin.measurement.devices.rows_many`), the gauge alignment of all estimates
    (:func:`align_many`); only building each trial's instruments runs per trial."""
    trials = len(truths)
    length = nominal.length_scale_m
    truth_parameters = np.array([t.geometry.parameter_vector() for t in truths])
    truth_gains = np.array([t.gains for t in truths])
    truth_scales = _length_scales(truth_parameters, [t.geometry for t in truths])
    real_poses, real_residual = closed_form.forward_kinematics_many(
        truth_parameters, held[None] * (1.0 + truth_gains)[:, None], holdout_poses, length)
    reached_all = np.isfinite(real_residual) & (real_residual < 1e-9 * truth_scales[:, None])
    layout = fits.model.layout
    thetas = fits.theta_folded
    fit_gains = thetas[:, layout.gain_slice] if layout.gains else np.zeros((trials, 6))
    # each calibration's held-out poses by Newton from its true rig's (close by)
    fit_poses, fit_residual = closed_form.forward_kinematics_many(
        thetas[:, layout.geometry], held[None] * (1.0 + fit_gains)[:, None],
        np.where(reached_all[..., None], real_poses, holdout_poses), length)
    drawing_poses, drawing_residual = closed_form.forward_kinematics_many(
        nominal.parameter_vector()[None], held, holdout_poses, length)
    scores: list[tuple[float, float, float, float] | None] = [None] * trials
    fit_closed = np.all((fit_residual <= FK_TOLERANCE * length) | ~reached_all, axis=1)
    drawing_closed = np.all((drawing_residual <= FK_TOLERANCE * length) | ~reached_all, axis=1)
    # a calibration (or the drawing) that cannot reach a held-out record is not scored
    kept = np.flatnonzero(fits.converged & reached_all.any(axis=1) & fit_closed
                          & drawing_closed)
    if not kept.size:
        return scores
    # every kept trial's true, fitted and drawn instrument measured at once on all held-out
    # records (unreached ones at finite placeholder poses, then left out of the means)
    built = []
    for k in kept:
        try:
            fitted = fits.models[k].device_at(thetas[k])
            drawing = ForwardModel(nominal, fitted, fits.model.layout, "closed-form")
            built.append((k, truths[k].device.with_row_labels(held_labels),
                          fitted.with_row_labels(held_labels),
                          drawing.device_at(drawing_vector(drawing, device))
                          .with_row_labels(held_labels), _truth_vector(fits.model, truths[k])))
        except GoughPinError:  # an instrument the fit left invalid: that trial is not scored
            continue
    if not built:
        return scores
    kept = np.array([b[0] for b in built])
    true_devices, fitted_devices, drawn_devices, references = (
        [b[i] for b in built] for i in range(1, 5))
    reached = reached_all[kept]
    placeholder = np.broadcast_to(holdout_poses, real_poses[kept].shape)
    real = rows_many(true_devices, np.where(reached[..., None], real_poses[kept], placeholder),
                     jacobians=False)[0]
    predicted = rows_many(fitted_devices, np.where(reached[..., None], fit_poses[kept],
                                                   placeholder), jacobians=False)[0]
    drawn = rows_many(drawn_devices, np.broadcast_to(drawing_poses[0], placeholder.shape),
                      jacobians=False)[0]
    m = real.shape[2]

    def mean_error(estimate: FloatArray) -> FloatArray:
        error = device.prediction_error(estimate.reshape(-1, m), real.reshape(-1, m))
        return np.where(reached, error.reshape(reached.shape), 0.0).sum(1) / reached.sum(1)

    holdout, holdout_before = mean_error(predicted), mean_error(drawn)
    before = np.abs(nominal.parameter_vector()[None] - truth_parameters[kept]).mean(1)
    aligned = align_many(fits.model, fits.theta[kept], np.array(references))
    after = np.abs(aligned[:, :42] - np.array(references)[:, :42]).mean(1)
    for i, k in enumerate(kept):
        scores[k] = (float(before[i]), float(after[i]), float(holdout[i]),
                     float(holdout_before[i]))
    return scores


def drawing_vector(model: ForwardModel, nominal_device: Device) -> FloatArray:
    """:math:`\\theta` of the drawing for ``model`` (whose device is the fitted one): the
    nominal geometry and platform-side unknowns; base-side unknowns as fitted when they have no
    prior (a device frame: where the tracker stood is no drawing fact), else as drawn (a
    ballbar's table balls)."""
    theta = model.initial_vector()
    layout = model.layout
    if layout.targets:
        theta[layout.target_slice] = nominal_device.platform_unknowns()
    if layout.device_frame and np.all(np.isfinite(nominal_device.base_prior_std(1.0))):
        theta[layout.frame_slice] = nominal_device.base_unknowns(reference=model.device)
    return theta


def _truth_vector(model: ForwardModel, truth: DeviceTruth) -> FloatArray:
    """The truth as a :math:`\\theta` of ``model`` (frame relative to the model's device)."""
    layout = model.layout
    theta = np.zeros(layout.size)
    theta[layout.geometry] = truth.geometry.parameter_vector()
    if layout.gains:
        theta[layout.gain_slice] = truth.gains
    if layout.device_frame:
        theta[layout.frame_slice] = truth.device.base_unknowns(reference=model.device)
    if layout.targets:
        theta[layout.target_slice] = truth.device.platform_unknowns()
    return theta
