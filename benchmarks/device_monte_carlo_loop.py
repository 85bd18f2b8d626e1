"""The per-trial device Monte Carlo that the batched
:func:`gough_pin.calibration.device_experiments.device_monte_carlo` replaced: one
:func:`~gough_pin.calibration.forward_identification.forward_identify` per trial.  Kept as the
reference of the batched one (tests/test_fit.py) and its speed baseline (bench_devices.py)."""

from __future__ import annotations

import numpy as np

from gough_pin.calibration.device_experiments import (
    DeviceMonteCarlo,
    _truth_vector,
    drawing_vector,
    perturbed_truth,
    reachable_true_poses,
    simulate_measurements,
)
from gough_pin.calibration.forward_identification import forward_identify
from gough_pin.errors import GoughPinError
from gough_pin.kinematics import closed_form
from gough_pin.kinematics.geometry import Geometry
from gough_pin.measurement.devices import Device
from gough_pin.measurement.forward_model import ForwardModel
from gough_pin.measurement.gauge import align
from gough_pin.measurement.simulation import NoiseModel
from gough_pin.pose import FloatArray


def _take(labels: object, rows: np.ndarray) -> object:
    return None if labels is None else np.asarray(labels)[rows]


def _prediction_error(device: Device, predicted: FloatArray, truth: FloatArray) -> FloatArray:
    return device.prediction_error(predicted, truth)


def device_monte_carlo_loop(nominal: Geometry, device: Device, poses: FloatArray,
                            holdout_poses: FloatArray, trials: int = 100,
                            perturbation_m: float | None = None,
                            noise: NoiseModel | None = None, encoder_gains: bool = False,
                            gain_error: float = 0.0, seed: int = 0,
                            prior_std_m: str | float | None = "perturbation"
                            ) -> tuple[DeviceMonteCarlo, list[FloatArray | None]]:
    """The per-trial loop; also returns each trial's aligned estimate (``None``: failed)."""
    noise = NoiseModel(distribution="gaussian") if noise is None else noise
    perturbation_m = 1.5e-3 * nominal.length_scale_m if perturbation_m is None \
        else perturbation_m
    target_std = None
    if prior_std_m == "perturbation":
        prior_std_m = target_std = perturbation_m / np.sqrt(3.0)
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
    before, after, holdout, holdout_before, estimates = [], [], [], [], []
    failed = 0
    for _ in range(trials):
        try:
            truth = perturbed_truth(nominal, device, perturbation_m, rng, gain_error)
            readings, measured = simulate_measurements(truth, commanded, poses, noise, rng)
        except GoughPinError:
            failed += 1
            continue
        try:
            fit = forward_identify(nominal, device, readings, measured, noise,
                                   encoder_gains=encoder_gains, prior_std_m=prior_std_m,
                                   target_std_m=target_std, platform_jacobian="closed-form")
            real_poses, reached = reachable_true_poses(truth, held, holdout_poses)
            if not reached.any():
                raise GoughPinError("no held-out pose reached")
            reached_labels = _take(held_labels, reached)
            real = truth.device.with_row_labels(reached_labels).measure(real_poses[reached])
            held_reached, holdout_reached = held[reached], holdout_poses[reached]
            predicted = fit.predict(held_reached, holdout_reached, labels=reached_labels)
            drawing = ForwardModel(nominal, fit.device.with_row_labels(reached_labels),
                                   fit.model.layout, "closed-form")
            start = drawing_vector(drawing, device)
            predicted_before = drawing.predict(start, held_reached, holdout_reached)[0]
            truth_theta = _truth_vector(fit.model, truth)
            aligned = align(fit.model, fit.theta, truth_theta)
        except GoughPinError:
            failed += 1
            estimates.append(None)
            continue
        estimates.append(aligned)
        before.append(np.abs(nominal.parameter_vector() - truth.geometry.parameter_vector()
                             ).mean())
        after.append(np.abs(aligned[:42] - truth_theta[:42]).mean())
        holdout.append(_prediction_error(device, predicted, real).mean())
        holdout_before.append(_prediction_error(device, predicted_before, real).mean())
    return DeviceMonteCarlo(np.array(before), np.array(after), np.array(holdout),
                            np.array(holdout_before), failed_trials=failed), estimates
