r"""Predicted accuracy of a calibration by a measuring device (forward method), no simulation.

The forward fit (:mod:`gough_pin.calibration.forward_identification`) estimates
:math:`\theta` (the 42 geometric parameters, the device frame, the targets, the encoder gains)
on the gauge-free directions :math:`B = S N` (:mod:`gough_pin.calibration.gauge`); with the
whitened device rows :math:`A_k = W_k\,\partial y/\partial\theta\,B` of each measured pose
(:class:`~gough_pin.design.device_information.DeviceRows`) and the prior rows
:math:`P = \mathrm{diag}(1/\sigma_\theta)` (the drawing's tolerance on the geometry, the
fixture's on the targets, none on the frame), its linearised posterior covariance is

.. math::  C_\theta = B\,\Big(\sum_k A_k^TA_k + (PB)^T(PB)\Big)^{-1} B^T,

the covariance :func:`~gough_pin.calibration.forward_identification.forward_identify` reports
at the drawing.  Its geometric ``42 x 42`` block goes through the same pose-error maps as the
pose instrument's prediction (:func:`gough_pin.calibration.accuracy.predict_accuracy`).  With
an unknown device frame the geometry is expressed in the gauge the prior pins (the base frame
nearest the drawing): the workspace pose error is then the error in that frame.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from gough_pin.calibration.accuracy import AccuracyPrediction, pose_error_maps
from gough_pin.calibration.devices import Device
from gough_pin.calibration.forward_identification import prior_for
from gough_pin.calibration.identification import default_prior_std
from gough_pin.calibration.simulation import NoiseModel
from gough_pin.design.device_information import DeviceRows, device_model
from gough_pin.design.planner import Candidates, make_candidates, plan, with_vertices
from gough_pin.design.sizing import AccuracyCurve
from gough_pin.platform import Platform
from gough_pin.pose import FloatArray
from gough_pin.progress import progress


def device_covariance(platform: Platform, device: Device, poses: FloatArray,
                      noise: NoiseModel, encoder_gains: bool = False,
                      device_frame_unknown: bool = True, targets_unknown: bool = True,
                      prior_std_m: FloatArray | None = None) -> FloatArray:
    """Predicted ``(p, p)`` posterior covariance :math:`C_\\theta` of every forward-method
    unknown (module docstring) from measuring ``poses (N, 6)``; ``prior_std_m``: the 42
    geometric stds [m] (default: the drawing's tolerance, as ``calibrate``), the targets
    get their mean."""
    model = device_model(platform.geometry, device, encoder_gains, device_frame_unknown,
                         targets_unknown)
    rows = DeviceRows(model, noise)
    drawing = default_prior_std(platform.geometry) if prior_std_m is None else prior_std_m
    prior = prior_for(model, np.asarray(drawing, dtype=float), float(np.mean(drawing)))
    factors = rows.factors(np.asarray(poses, dtype=float))  # (N, m, p - g)
    stacked = factors.reshape(-1, factors.shape[-1])
    precision = np.where(np.isfinite(prior), 1.0 / prior, 0.0)
    prior_rows = precision[:, None] * rows.basis
    normal = stacked.T @ stacked + prior_rows.T @ prior_rows
    return rows.basis @ np.linalg.pinv(normal, hermitian=True) @ rows.basis.T


def predict_device_accuracy(platform: Platform, device: Device, poses: FloatArray,
                            noise: NoiseModel, encoder_gains: bool = False,
                            device_frame_unknown: bool = True, targets_unknown: bool = True,
                            samples: int = 300, seed: int = 0) -> AccuracyPrediction:
    """:class:`~gough_pin.calibration.accuracy.AccuracyPrediction` of a device calibration
    from ``poses``: the mean posterior std of the 42 geometric parameters and the RMS pose
    error over ``samples`` random feasible poses (module docstring)."""
    from gough_pin.design.candidates import random_feasible_poses

    full = device_covariance(platform, device, poses, noise, encoder_gains,
                             device_frame_unknown, targets_unknown)
    geometric = full[:42, :42]
    maps = pose_error_maps(platform, random_feasible_poses(platform, samples, seed=seed))
    sigma = np.einsum("nra,ab,nsb->nrs", maps, geometric, maps)
    position = np.einsum("nii->n", sigma[:, :3, :3]).mean()
    orientation = np.einsum("nii->n", sigma[:, 3:, 3:]).mean()
    return AccuracyPrediction(
        n_poses=int(len(poses)),
        mean_parameter_std_m=float(np.sqrt(np.clip(np.diag(geometric), 0, None)).mean()),
        pose_error_m=float(np.sqrt(position + platform.length_scale_m**2 * orientation)),
        position_error_m=float(np.sqrt(position)),
        orientation_error_rad=float(np.sqrt(orientation)))


def device_accuracy_curve(platform: Platform, device: Device, counts: Sequence[int],
                          candidates: str | Candidates = "corners", noise: NoiseModel | None = None,
                          encoder_gains: bool = False, device_frame_unknown: bool = True,
                          targets_unknown: bool = True, show_progress: bool | None = None
                          ) -> AccuracyCurve:
    """:func:`gough_pin.design.sizing.accuracy_curve` for a device: for each N the device plan
    (D on the device information, distinct poses and with repeats) and its predicted
    accuracy; N below the poses the device's unknowns need is skipped."""
    from gough_pin.errors import DesignError

    noise = NoiseModel(distribution="gaussian") if noise is None else noise
    pool = candidates if isinstance(candidates, Candidates) else make_candidates(platform,
                                                                               candidates)
    largest = max(counts, default=0)
    if isinstance(candidates, str) and candidates == "corners" and pool.poses.shape[0] < largest:
        pool = with_vertices(platform, pool, largest, 0, pool.stroke_margin)
    options = {"encoder_gains": encoder_gains, "device_frame_unknown": device_frame_unknown,
               "targets_unknown": targets_unknown}
    distinct, repeats = [], []
    for n in progress(list(counts), "device accuracy against N", total=len(counts),
                      enabled=show_progress):
        for allow_repeats, out in ((False, distinct), (True, repeats)):
            if not allow_repeats and n > pool.poses.shape[0]:
                continue
            try:
                result = plan(platform, n, candidates=pool, allow_repeats=allow_repeats,
                              continuous_certificate=False, device=device, noise=noise,
                              **options)
            except DesignError:  # too few poses for this device's unknowns
                continue
            out.append(predict_device_accuracy(platform, device, result.poses, noise,
                                               **options))
    if not repeats:
        raise DesignError(f"no N in {list(counts)} is enough for the {device.kind} device's "
                          "unknowns: give larger --counts")
    return AccuracyCurve(distinct=distinct, repeats=repeats)
