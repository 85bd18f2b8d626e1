r"""Covariances the measurement noise gives the inverse method's constraints and estimates.

The leg constraint :math:`F_{ij} = \tfrac12(\|P_j + R_j b_i - a_i\|^2 - (L_{ij} + l_i)^2)`
has the variance :math:`\sigma_{ij}^2 = g_{ij}^T\Sigma_m g_{ij}` under the measurement noise
:math:`\Sigma_m` (:math:`g_{ij}` its gradient in the measurement :math:`m_j = [P_j, q_j,
L_{ij}]`); the six constraints of one pose are correlated through the measured pose
(:func:`pose_covariances`).  Linearized in the noise, the estimate's covariance is the
posterior one, :math:`(J^T W J + S^{-2})^{-1}` (per leg, or joint over the 42 parameters for
the GLS estimator).  Shared by planning (:mod:`gough_pin.design`) and calibration.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import block_diag

from gough_pin.kinematics.geometry import N_LEGS, N_PARAMETERS, Geometry
from gough_pin.measurement.jacobian import leg_jacobians, measurement_gradients, pose_major_rows
from gough_pin.measurement.simulation import PAPER_NOISE, NoiseModel
from gough_pin.pose import FloatArray


def row_variances(geometry: Geometry, poses: FloatArray, noise: NoiseModel,
                  readings: FloatArray | None = None) -> FloatArray:
    r"""``(6, N)`` variances :math:`\sigma_{ij}^2` [m^4] of the constraints :math:`F_{ij}`
    under the measurement noise, floored at :math:`(10^{-9} L^2)^2` (L the length scale: a
    nanometre on a metre, far below any instrument) so that noise-free data still gives
    finite weights, and round-off stays below the weighted residuals' resolution."""
    grad = measurement_gradients(geometry, poses, readings)
    variance = np.einsum("knm,m->kn", grad**2, noise.variances())
    return np.maximum(variance, (1e-9 * geometry.length_scale_m**2) ** 2)


def posterior_covariances(geometry: Geometry, poses: FloatArray, noise: NoiseModel = PAPER_NOISE,
                          prior_std_m: FloatArray | None = None, keep: np.ndarray | None = None
                          ) -> FloatArray:
    """Predicted covariances ``(6, 7, 7)`` [m²] of the per-leg estimates (module docstring),
    from the leg equations that ``keep (6, N)`` selects (all by default)."""
    jac = leg_jacobians(geometry, poses)
    weights = 1.0 / row_variances(geometry, poses, noise)
    if keep is not None:
        weights = weights * keep
    normal = np.einsum("kni,kn,knj->kij", jac, weights, jac)
    if prior_std_m is not None:
        normal = normal + np.stack([np.diag(1.0 / s**2) for s in prior_std_m.reshape(6, 7)])
    return np.linalg.inv(normal)


def predicted_std(geometry: Geometry, poses: FloatArray, noise: NoiseModel = PAPER_NOISE,
                  prior_std_m: FloatArray | None = None, keep: np.ndarray | None = None
                  ) -> FloatArray:
    """Predicted standard deviations ``(42,)`` [m] of the identified parameters."""
    cov = posterior_covariances(geometry, poses, noise, prior_std_m, keep)
    return np.sqrt(np.einsum("kii->ki", cov)).ravel()


def pose_covariances(geometry: Geometry, poses: FloatArray, noise: NoiseModel,
                     readings: FloatArray | None = None, keep: np.ndarray | None = None
                     ) -> FloatArray:
    r"""``(N, 6, 6)`` covariances :math:`V_j = G_j\Sigma_X G_j^T + \sigma_L^2\,\mathrm{diag}(h_j^2)`
    of the six constraints of each pose: the measured pose enters all six, so its noise
    correlates them (:math:`G_j`: gradients in the pose, :math:`h_{ij}`: in the reading).
    A leg equation dropped by ``keep (6, N)`` gets a huge, uncorrelated variance."""
    grad = measurement_gradients(geometry, poses, readings)  # (6, N, 7)
    variances = noise.variances()
    pose_part = grad[:, :, :6].transpose(1, 0, 2)  # (N, 6 legs, 6 pose coordinates)
    cov = np.einsum("nia,a,nja->nij", pose_part, variances[:6], pose_part)
    cov += np.einsum("in,ij->nij", grad[:, :, 6] ** 2 * variances[6], np.eye(N_LEGS))
    floor = (1e-9 * geometry.length_scale_m**2) ** 2
    cov += floor * np.eye(N_LEGS)
    if keep is not None:
        dropped = ~np.asarray(keep, dtype=bool).T  # (N, 6)
        big = 1e24 * np.abs(np.einsum("nii->ni", cov)).max()
        cov = np.where(dropped[:, :, None] | dropped[:, None, :], 0.0, cov)
        cov += np.einsum("ni,ij->nij", dropped * big, np.eye(N_LEGS))
    return cov


def gls_covariance(geometry: Geometry, poses: FloatArray, noise: NoiseModel = PAPER_NOISE,
                   prior_std_m: FloatArray | None = None, keep: np.ndarray | None = None
                   ) -> FloatArray:
    r"""Predicted ``(42, 42)`` covariance of the joint (GLS) estimate:
    :math:`(\sum_j J_j^TV_j^{-1}J_j + S^{-2})^{-1}`, cross-leg correlations included."""
    full = pose_major_rows(leg_jacobians(geometry, poses))  # (N, 6, 42)
    precision = np.linalg.inv(pose_covariances(geometry, poses, noise, keep=keep))
    # sum_n J_n^T V_n^-1 J_n as one BLAS product (a three-operand einsum loops over every
    # index: 8 s for 20 000 poses)
    normal = full.reshape(-1, N_PARAMETERS).T @ (precision @ full).reshape(-1, N_PARAMETERS)
    if prior_std_m is not None:
        normal += np.diag(1.0 / prior_std_m**2)
    return np.linalg.inv(normal)


def estimate_covariance(geometry: Geometry, poses: FloatArray, noise: NoiseModel,
                        prior_std_m: FloatArray | None, keep: np.ndarray | None = None,
                        estimator: str = "gls") -> FloatArray:
    """Predicted ``(42, 42)`` covariance of the ``estimator``'s estimate (block diagonal for
    the per-leg one, whose legs are fitted apart)."""
    if estimator == "gls":
        return gls_covariance(geometry, poses, noise, prior_std_m, keep)
    return block_diag(*posterior_covariances(geometry, poses, noise, prior_std_m, keep))
