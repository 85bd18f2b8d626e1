"""Seeded simulated experiments for the tests of the fit's statistics (test_fit_checks.py,
test_chi_split.py): the two rigs they run on, and experiments whose truth is given, with
gaussian pose and reading noise."""

from __future__ import annotations

import numpy as np
from hexapods import telescope

import gough_pin
from gough_pin.kinematics import closed_form
from gough_pin.measurement.simulation import NoiseModel

GAUSSIAN = NoiseModel(distribution="gaussian")


def rig_platform(name: str) -> gough_pin.Platform:
    """``"default"``: the bundled platform; anything else: the small-stroke telescope rig."""
    if name == "default":
        return gough_pin.load_platform()
    return gough_pin.Platform.from_geometry(telescope())


def gaussian_experiments(platform: gough_pin.Platform, poses: np.ndarray, true: np.ndarray,
                         rng: np.random.Generator, noise_scale: float = 1.0
                         ) -> tuple[np.ndarray, np.ndarray]:
    """Measured poses and readings ``(T, N, 6)`` of ``T`` true robots (parameters ``true (T,
    42)``) commanded to the nominal readings of ``poses (N, 6)``: each robot's poses at those
    readings (closed-form Newton, checked closed), plus gaussian noise ``noise_scale`` x
    :data:`GAUSSIAN` on the poses, then on the readings (drawn from ``rng`` in that order)."""
    g = platform.geometry
    commanded = closed_form.readings(poses, g.base_anchors, g.platform_anchors, g.leg_offsets)
    true_poses, residual = closed_form.forward_kinematics_many(true, commanded, poses,
                                                               g.length_scale_m)
    assert residual.max() < 1e-9
    std = noise_scale * np.sqrt(GAUSSIAN.variances())
    measured = true_poses + rng.normal(0.0, 1.0, true_poses.shape) * std[:6]
    readings = commanded[None] + rng.normal(0.0, 1.0, true_poses.shape) * std[6]
    return measured, readings


def tracker_goodness_of_fit(platform: gough_pin.Platform, trials: int, spread_m: float,
                            prior_std_m: float, rng: np.random.Generator) -> list:
    """The goodness of fit of ``trials`` forward (tracker) fits: three targets on the
    platform, 12 random feasible poses (seed 3), each truth's parameters and targets drawn
    ``spread_m`` (gaussian) about the drawing, its tracker frame at random, gaussian noise;
    fitted with the prior std ``prior_std_m`` on parameters and targets (closed-form
    platform Jacobian)."""
    from gough_pin.calibration.device_experiments import simulate_measurements, tracker_frame
    from gough_pin.calibration.fit_checks import goodness_of_fit
    from gough_pin.calibration.forward_identification import forward_identify
    from gough_pin.kinematics.workspace_sampling import random_feasible_poses
    from gough_pin.measurement.device_truth import DeviceTruth
    from gough_pin.measurement.devices import PointsDevice

    g = platform.geometry
    targets = np.array([[0.2, 0.0, 0.04], [-0.1, 0.18, 0.04], [-0.1, -0.18, 0.04]]) * \
        g.length_scale_m
    device = PointsDevice(targets)
    poses = random_feasible_poses(platform, 12, seed=3)
    commanded = closed_form.readings(poses, g.base_anchors, g.platform_anchors, g.leg_offsets)
    fits = []
    for _ in range(trials):
        truth = DeviceTruth(
            g.with_parameters(g.parameter_vector() + rng.normal(0.0, spread_m, 42)),
            device.with_frame(tracker_frame(g, rng)).with_targets(
                targets + rng.normal(0.0, spread_m, targets.shape)), np.zeros(6))
        readings, measured = simulate_measurements(truth, commanded, poses, GAUSSIAN, rng)
        fit = forward_identify(g, device, readings, measured, GAUSSIAN, prior_std_m=prior_std_m,
                               target_std_m=prior_std_m, platform_jacobian="closed-form")
        fits.append(goodness_of_fit(fit.linearized, np.ones(len(poses), dtype=bool)))
    return fits
