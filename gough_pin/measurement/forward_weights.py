r"""The weights of the forward method: the prior std per unknown, the step metric and the
whitening of the device measurements.

The fit (:mod:`gough_pin.calibration.forward_identification`) and the planner's device
information (:mod:`gough_pin.design.device_information`) weight the unknowns of a
:class:`~gough_pin.measurement.forward_model.ForwardModel` the same way, so the weights live
below both: the prior std (:func:`prior_for`), the scale of the step metric
(:func:`step_scale`) and the per-pose whitening :math:`W_j`, :math:`W_j^T W_j = \Sigma_j^{-1}`
(:func:`measurement_whitening`).
"""

from __future__ import annotations

import numpy as np

from gough_pin.measurement.forward_model import ForwardModel
from gough_pin.measurement.simulation import NoiseModel
from gough_pin.pose import FloatArray

#: Prior std of encoder gains when estimated (1000 ppm: a scale error of a few hundred ppm is
#: typical and invisible in the residuals).
DEFAULT_GAIN_STD = 1e-3


def prior_for(model: ForwardModel, parameter_std_m: FloatArray | None,
              target_std_m: float | None, gain_std: float = DEFAULT_GAIN_STD) -> FloatArray:
    """Prior std per unknown: the geometry's (``None``: unregularized, inf), gains, none for
    the device frame (inf), the targets' fixture tolerance."""
    layout = model.layout
    std = np.full(layout.size, np.inf)
    if parameter_std_m is not None:
        std[layout.geometry] = parameter_std_m
    if layout.gains:
        std[layout.gain_slice] = gain_std
    if layout.device_frame:  # the instrument's own: none for a frame, a tolerance for balls
        std[layout.frame_slice] = model.device.base_prior_std(target_std_m)
    if layout.targets:
        std[layout.target_slice] = model.device.platform_prior_std(target_std_m)
    return std


def step_scale(model: ForwardModel, prior_std: FloatArray) -> FloatArray:
    """Per-unknown scale of the step metric: the prior std where there is one, else the
    length scale (m) or 1 rad / 1 (gains)."""
    layout = model.layout
    length = model.nominal.length_scale_m
    typical = np.full(layout.size, 1e-3 * length)
    if layout.gains:
        typical[layout.gain_slice] = DEFAULT_GAIN_STD
    if layout.device_frame:
        typical[layout.frame_slice] = model.device.base_typical_step(length)
    return np.where(np.isfinite(prior_std), prior_std, typical)


def measurement_whitening(model: ForwardModel, reading_jacobian: FloatArray,
                          noise: NoiseModel) -> FloatArray:
    r"""Per-pose whitening :math:`W_j = L_j^{-1}` ``(n, m, m)`` of
    :math:`\Sigma_j = L_j L_j^T = \mathrm{diag}(\sigma_y^2) + \sigma_L^2 (dy/dL)(dy/dL)^T`
    (position noise on length rows, angle noise on a pose device's rotation rows)."""
    variances = noise.variances()
    base = np.where(np.array(model.device.row_units) == "rad", variances[3], variances[0])
    covariance = variances[6] * np.einsum("nij,nkj->nik", reading_jacobian,
                                          reading_jacobian) + np.diag(base)[None]
    return np.linalg.inv(np.linalg.cholesky(covariance))
