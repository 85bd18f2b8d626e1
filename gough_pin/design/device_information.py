r"""Candidate information for a measuring device: the forward-method rows of each pose.

Candidate pose :math:`k` contributes the whitened, gauge-free forward-method Jacobian

.. math::  A_k = W_k \, \frac{dy}{d\theta}\Big|_{\theta_0, L_k} S N

(:mod:`gough_pin.measurement.forward_model`, :mod:`gough_pin.measurement.gauge`): :math:`3k`
rows for :math:`k` targets (6 for a pose device) on the :math:`p - g` gauge-free unknowns in
the prior-scaled metric :math:`S`.  The D criterion of these factors is invariant to the
scaling and to where the device stands (its rotation leaves the isotropic noise unchanged),
so the nominal device frame is used.  :class:`~gough_pin.design.joint_information.
JointCandidateSet` then runs the same relaxation, certificate and DETMAX as for the hexapod's
own rows.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from gough_pin.design.joint_information import JointCandidateSet
from gough_pin.kinematics import closed_form
from gough_pin.kinematics.geometry import Geometry
from gough_pin.measurement.devices import Device
from gough_pin.measurement.forward_model import ForwardModel, ParameterLayout
from gough_pin.measurement.forward_weights import measurement_whitening, prior_for, step_scale
from gough_pin.measurement.gauge import free_directions
from gough_pin.measurement.prior import default_prior_std
from gough_pin.measurement.simulation import NoiseModel
from gough_pin.pose import FloatArray


def device_model(geometry: Geometry, device: Device, encoder_gains: bool = False,
                 device_frame_unknown: bool = True, targets_unknown: bool = True
                 ) -> ForwardModel:
    """The forward model whose unknowns a plan for ``device`` must determine."""
    layout = ParameterLayout.for_device(device, encoder_gains, device_frame_unknown,
                                        targets_unknown)
    return ForwardModel(geometry, device, layout, "closed-form")


class DeviceRows:
    """The factor map of one device model: the gauge-free basis and noise computed once,
    :meth:`factors` per batch of candidate poses (module docstring)."""

    def __init__(self, model: ForwardModel, noise: NoiseModel) -> None:
        self.model = model
        self.noise = noise
        self.theta = model.initial_vector()
        geometry = model.nominal
        drawing = default_prior_std(geometry)
        prior = prior_for(model, drawing, float(np.mean(drawing)))
        scale = step_scale(model, prior)
        self.basis = free_directions(model, self.theta, scale) * scale[:, None]
        self.prior_std = prior

    def factors(self, poses: FloatArray) -> FloatArray:
        """Whitened gauge-free factors ``(K, r m, p - g)`` of candidate ``poses``: the ``r``
        records a planned pose becomes (the instrument's ``experiment_labels``: one, or a
        ballbar's one per station), each whitened on its own (measured separately)."""
        geometry = self.model.nominal
        count = len(poses)
        index, labels = self.model.device.experiment_labels(count)
        model = replace(self.model, device=self.model.device.with_row_labels(labels))
        records = np.asarray(poses)[index]  # pose-major: pose k's records are consecutive
        readings = closed_form.readings(records, geometry.base_anchors,
                                        geometry.platform_anchors, geometry.leg_offsets)
        jac, reading_jac = model.jacobian(self.theta, readings, records)
        factors = measurement_whitening(model, reading_jac, self.noise) @ jac @ self.basis
        per_pose = len(index) // max(count, 1)
        return factors.reshape(count, per_pose * factors.shape[1], factors.shape[2])


def device_candidate_set(model: ForwardModel | DeviceRows, poses: FloatArray,
                         noise: NoiseModel | None = None) -> JointCandidateSet:
    """The candidates of a device plan as a :class:`JointCandidateSet`."""
    noise = NoiseModel(distribution="gaussian") if noise is None else noise
    rows = model if isinstance(model, DeviceRows) else DeviceRows(model, noise)
    return JointCandidateSet(poses=poses, factors=rows.factors(poses))


def device_covariance(rows: DeviceRows, poses: FloatArray) -> FloatArray:
    r"""The linearised posterior covariance ``(p, p)`` of all the device model's unknowns
    (gauge-fixed: in the span of the basis :math:`B = S N`) from measuring ``poses``:
    :math:`B (\sum_k A_k^T A_k + (\Sigma_0^{-1/2} B)^T (\Sigma_0^{-1/2} B))^{-1} B^T`, the
    drawing's prior :math:`\Sigma_0` on the unknowns that have one (what a forward fit at the
    drawing reports, :class:`~gough_pin.calibration.forward_identification.ForwardCalibration`)."""
    factors = rows.factors(poses)
    stacked = factors.reshape(-1, factors.shape[2])
    finite = np.isfinite(rows.prior_std)
    prior = (rows.basis / np.where(finite, rows.prior_std, np.inf)[:, None])[finite]
    information = stacked.T @ stacked + prior.T @ prior
    return rows.basis @ np.linalg.pinv(information) @ rows.basis.T
