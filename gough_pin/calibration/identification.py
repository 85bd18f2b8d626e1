r"""Identification of the 42 parameters by the inverse method (Daney, section 5), weighted by
the noise model and, by default, regularized by the drawing as a prior (maximum a posteriori).

Each leg is a separate problem in its 7 parameters :math:`p_i = [a_i, b_i, l_i]`:

.. math::  \hat p_i = \arg\min_{p_i} \sum_j \frac{F_{ij}(p_i; X_j, L_{ij})^2}{\sigma_{ij}^2}
           + \sum_k \frac{(p_{ik} - p^0_{ik})^2}{s_{ik}^2}, \qquad
           F_{ij} = \tfrac12\left(\|P_j + R_j b_i - a_i\|^2 - (L_{ij} + l_i)^2\right),

with :math:`\sigma_{ij}^2 = g_{ij}^T\Sigma_m g_{ij}` the variance that the measurement noise
:math:`\Sigma_m` gives :math:`F_{ij}` (:math:`g_{ij}` its gradient in the measurement
:math:`m_j = [P_j, q_j, L_{ij}]`, at the nominal geometry), :math:`p^0` the nominal (drawing)
parameters and :math:`s` the manufacturing tolerance (``parameter_std_m``).  Without a prior
(``prior_std_m=None``) it is Daney's weighted least squares, which needs every leg's Jacobian
to be well conditioned; with one, parameter combinations that the poses cannot see stay at
the drawing instead of absorbing the noise, so the estimate is never worse than the drawing in
expectation (for a ±14 mm telescope hexapod the unregularized fit is 4x *worse* than the
drawing).

The solver is the package's one damped Gauss-Newton
(:func:`gough_pin.calibration.fit.damped_gauss_newton`: whitened residuals, the prior as
extra rows, Levenberg damping, the Newton-decrement stopping rule), over all legs and many
experiments at once (a batch of independent problems).  A per-leg Levenberg-Marquardt
(``scipy.optimize.least_squares``) on the same cost is the independent reference.

The predicted covariance of the estimate linearizes it in the noise:

.. math::  \mathrm{Cov}(\hat p_i - p_i) = (J_i^T W_i J_i + S_i^{-2})^{-1},

the posterior covariance; without a prior, :math:`(J_i^T W_i J_i)^{-1}`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import least_squares

from gough_pin.calibration.fit import damped_gauss_newton
from gough_pin.errors import IdentifiabilityError, IdentificationError, MeasurementError
from gough_pin.kinematics import closed_form
from gough_pin.kinematics.geometry import N_LEGS, N_PARAMETERS, PARAMETERS_PER_LEG, Geometry
from gough_pin.kinematics.platform import Platform
from gough_pin.measurement.covariance import (
    estimate_covariance,
    pose_covariances,
    row_variances,
)
from gough_pin.measurement.jacobian import leg_jacobians, pose_major_rows
from gough_pin.measurement.measurements import check_plausible_poses
from gough_pin.measurement.prior import DEFAULT_PRIOR_SPEC, PriorSpec, resolve_prior
from gough_pin.measurement.simulation import PAPER_NOISE, NoiseModel
from gough_pin.pose import FloatArray, rotation_matrices
from gough_pin.units import format_length

MIN_POSES = PARAMETERS_PER_LEG
#: Largest condition number of a leg's parameter Jacobian accepted without a prior.
MAX_CONDITION = 1e8
#: Levenberg-Marquardt tolerances just above machine epsilon (MINPACK rejects lower ones).
_TIGHT = 4 * np.finfo(float).eps

#: The estimators: joint generalized least squares over the 42 parameters with each pose's
#: 6x6 constraint covariance (default), or Daney's decoupled per-leg fits.
ESTIMATORS = ("gls", "per-leg")
#: What a fit that does not converge tells the user to do.
_ADVICE = ("calibrate with the drawing's prior (the default --prior-std), or add poses that "
           "move every leg in more directions (gough-pin plan)")
#: The same with the prior in use: the data, not a missing prior, keep the fit from settling.
_ADVICE_WITH_PRIOR = ("look for a gross error in the readings or poses (a wrong column, a "
                      "unit), or add poses that move every leg in more directions "
                      "(gough-pin plan)")
@dataclass(frozen=True)
class IdentificationResult:
    """Identified geometry and how well it fits.

    Attributes:
        geometry: identified geometry (nominal's range, limits and home pose).
        parameters: ``(42,)`` identified parameters [m], :meth:`Geometry.parameter_vector` order.
        residual_rms_m: ``(6,)`` per leg, RMS of ``|P + R b - a| - (L + l)`` [m].
        residual_max_m: ``(6,)`` per leg, largest absolute such residual [m].
        predicted_std_m: ``(42,)`` predicted standard deviation of each parameter [m].
        covariance_m2: ``(42, 42)`` predicted covariance [m²] (cross-leg terms for GLS).
        prior_std_m: ``(42,)`` the prior std used [m], or ``None`` (no prior).
        estimator: ``"gls"`` or ``"per-leg"``.
        iterations: ``(6,)`` solver iterations (function evaluations for LM) per leg.
    """

    geometry: Geometry
    parameters: FloatArray
    residual_rms_m: FloatArray
    residual_max_m: FloatArray
    predicted_std_m: FloatArray
    covariance_m2: FloatArray
    prior_std_m: FloatArray | None
    iterations: np.ndarray
    estimator: str = "gls"

    def __repr__(self) -> str:
        return (f"IdentificationResult(residual rms {format_length(self.residual_rms_m.max())} "
                f"(worst leg), predicted std <= {format_length(self.predicted_std_m.max())}"
                + ("" if self.prior_std_m is None else
                   f", prior std {format_length(self.prior_std_m.max())}") + ")")


def validate_measurements(
    geometry: Geometry, poses: ArrayLike, readings: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Check shapes, finiteness and plausibility; return float arrays ``(N, 6)`` and ``(N, 6)``.

    A reading further than one stroke outside the reading range raises, naming row and leg.
    """
    poses = np.asarray(poses, dtype=float)
    readings = np.asarray(readings, dtype=float)
    if poses.ndim != 2 or poses.shape[1] != 6:
        raise MeasurementError(f"measured poses must have shape (N, 6); got {poses.shape}")
    if readings.shape != (poses.shape[0], 6):
        raise MeasurementError(
            f"readings must have shape ({poses.shape[0]}, 6) to match the poses; got "
            f"{readings.shape}")
    for name, array, columns in (("pose", poses, ("x", "y", "z", "q1", "q2", "q3")),
                                 ("reading", readings, tuple(f"L{k}" for k in range(1, 7)))):
        bad = ~np.isfinite(array)
        if bad.any():
            row, col = np.argwhere(bad)[0]
            raise MeasurementError(f"measured {name} row {row} column {columns[col]} is not "
                                   f"finite ({array[row, col]})")
    far = geometry.implausible_reading(readings)
    if far is not None:
        row, col = far
        low, high = geometry.reading_range
        raise MeasurementError(
            f"reading row {row} column L{col + 1} = {readings[row, col]:.6g} m is far outside "
            f"the reading range [{low}, {high}] m (wrong units?)")
    check_plausible_poses(geometry, poses, readings, lambda row: f"measured row {row}")
    return poses, readings


def distinct_pose_count(geometry: Geometry, poses: FloatArray) -> int:
    """Poses that differ by more than 1e-9 relative (positions over the length scale)."""
    scale = np.array([geometry.length_scale_m] * 3 + [1.0] * 3)
    return int(np.unique(np.round(poses / scale, 9), axis=0).shape[0])


def check_identifiable(geometry: Geometry, poses: FloatArray, with_prior: bool = False
                       ) -> FloatArray:
    """Raise :class:`IdentifiabilityError` unless the poses can identify the parameters.

    Needs at least 7 distinct poses; without a prior also, for each leg, a full-rank
    parameter Jacobian with condition number below :data:`MAX_CONDITION` (with a prior the
    weak combinations stay at the drawing and are reported instead, see
    :mod:`gough_pin.measurement.identifiability`).  Returns the per-leg condition numbers.
    """
    distinct = distinct_pose_count(geometry, poses)
    if distinct < MIN_POSES:
        raise IdentifiabilityError(
            f"{distinct} distinct pose(s) given: each leg has {PARAMETERS_PER_LEG} parameters, "
            f"so at least {MIN_POSES} distinct poses are needed")
    blocks = leg_jacobians(geometry, poses)
    conditions = np.empty(N_LEGS)
    for leg, block in enumerate(blocks):
        sigma = np.linalg.svd(block, compute_uv=False)
        conditions[leg] = sigma[0] / sigma[-1] if sigma[-1] > 0 else np.inf
        if conditions[leg] > MAX_CONDITION and not with_prior:
            raise IdentifiabilityError(
                f"leg {leg + 1}: the {poses.shape[0]} poses leave its parameters "
                f"[a, b, l] unidentifiable (Jacobian condition number {conditions[leg]:.3g} > "
                f"{MAX_CONDITION:g}); add poses that move this leg in more directions, or "
                "calibrate with a prior (the manufacturing tolerance)")
    return conditions


def leg_length_residuals(parameters: FloatArray, poses: FloatArray, readings: FloatArray
                         ) -> FloatArray:
    """``(N, 6)`` residuals ``|P + R b - a| - (L + l)`` [m] of a parameter vector."""
    per_leg = parameters.reshape(N_LEGS, 7)
    model = closed_form.readings(poses, per_leg[:, 0:3], per_leg[:, 3:6], per_leg[:, 6])
    return model - readings


def identify(
    platform: Platform | Geometry,
    poses: ArrayLike,
    readings: ArrayLike,
    noise: NoiseModel = PAPER_NOISE,
    prior_std_m: PriorSpec = DEFAULT_PRIOR_SPEC,
    method: str = "gauss-newton",
    keep: np.ndarray | None = None,
    estimator: str = "gls",
) -> IdentificationResult:
    """Identify the 42 parameters from measured poses ``(N, 6)`` and readings ``(N, 6)``.

    ``estimator``: ``"gls"`` (default: joint over the 42 parameters, each pose's 6x6
    constraint covariance) or ``"per-leg"`` (Daney's decoupled fits).  ``prior_std_m``: the
    manufacturing tolerance [m] (one number or 42), ``"geometry"`` (default: the geometry's
    ``parameter_std_m``, else :data:`DEFAULT_PRIOR_FRACTION` of the length scale) or ``None``
    for no prior.  ``method`` is ``"gauss-newton"`` (batched, damped) or ``"lm"`` (per-leg
    Levenberg-Marquardt, the per-leg estimator's reference).  ``keep`` ``(6, N)`` bools
    selects the leg equations to use (outlier rejection, hold-out).  Starts from, and
    regularizes towards, the platform's nominal geometry.
    """
    nominal = platform.geometry if isinstance(platform, Platform) else platform
    poses, readings = validate_measurements(nominal, poses, readings)
    prior = resolve_prior(nominal, prior_std_m).std_m
    check_identifiable(nominal, poses, with_prior=prior is not None)
    if method == "lm":
        if estimator != "per-leg":
            raise ValueError("method 'lm' is the per-leg estimator's reference: use "
                             "estimator='per-leg'")
        variances = row_variances(nominal, poses, noise, readings)
        if keep is not None:
            variances = np.where(keep, variances, np.inf)
        parameters, iterations = _identify_lm(nominal, poses, readings, variances, prior)
    elif method == "gauss-newton":
        estimates, iterations_batch = identify_batch(nominal, poses[None], readings[None],
                                                     noise=noise, prior_std_m=prior, keep=keep,
                                                     estimator=estimator)
        parameters, iterations = estimates[0], np.full(N_LEGS, iterations_batch)
    else:
        raise ValueError(f"method must be 'lm' or 'gauss-newton', got {method!r}")
    identified = nominal.with_parameters(parameters)
    residuals = leg_length_residuals(parameters, poses, readings)
    covariance = estimate_covariance(identified, poses, noise, prior, keep, estimator)
    return IdentificationResult(
        geometry=identified,
        parameters=parameters,
        residual_rms_m=np.sqrt(np.mean(residuals**2, axis=0)),
        residual_max_m=np.abs(residuals).max(axis=0),
        predicted_std_m=np.sqrt(np.diag(covariance)),
        covariance_m2=covariance,
        prior_std_m=prior,
        iterations=iterations,
        estimator=estimator,
    )


def _leg_residual_and_jacobian(
    p: FloatArray, rot: FloatArray, positions: FloatArray, readings_leg: FloatArray
) -> tuple[FloatArray, FloatArray]:
    a, b, offset = p[0:3], p[3:6], p[6]
    legs = positions + rot @ b - a
    lengths = readings_leg + offset
    residual = 0.5 * (np.einsum("ni,ni->n", legs, legs) - lengths**2)
    jac = np.empty((legs.shape[0], 7))
    jac[:, 0:3] = -legs
    jac[:, 3:6] = np.einsum("nji,nj->ni", rot, legs)
    jac[:, 6] = -lengths
    return residual, jac


def _identify_lm(nominal: Geometry, poses: FloatArray, readings: FloatArray,
                 variances: FloatArray, prior: FloatArray | None
                 ) -> tuple[FloatArray, np.ndarray]:
    rot = rotation_matrices(poses[:, 3:])
    start = nominal.parameter_vector().reshape(N_LEGS, 7)
    prior_legs = None if prior is None else prior.reshape(N_LEGS, 7)
    parameters = np.empty_like(start)
    iterations = np.zeros(N_LEGS, dtype=int)
    for leg in range(N_LEGS):
        row_scale = 1.0 / np.sqrt(variances[leg])

        def fun(p: FloatArray, leg: int = leg, row_scale: FloatArray = row_scale
                ) -> FloatArray:
            residual = _leg_residual_and_jacobian(p, rot, poses[:, :3], readings[:, leg])[0]
            if prior_legs is None:
                return residual * row_scale
            return np.concatenate([residual * row_scale, (p - start[leg]) / prior_legs[leg]])

        def jac(p: FloatArray, leg: int = leg, row_scale: FloatArray = row_scale
                ) -> FloatArray:
            jacobian = _leg_residual_and_jacobian(p, rot, poses[:, :3], readings[:, leg])[1]
            if prior_legs is None:
                return jacobian * row_scale[:, None]
            return np.vstack([jacobian * row_scale[:, None], np.diag(1.0 / prior_legs[leg])])

        solution = least_squares(fun, start[leg], jac=jac, method="lm", xtol=_TIGHT,
                                 ftol=_TIGHT, gtol=_TIGHT, max_nfev=5000)
        if solution.status <= 0:
            raise IdentificationError(
                f"leg {leg + 1}: Levenberg-Marquardt did not converge ({solution.message})")
        # MINPACK stops on its damped step (xtol) short of the stationary point on these flat
        # problems; undamped Gauss-Newton steps (QR) finish the job.
        x = solution.x
        for _ in range(10):
            step = np.linalg.lstsq(jac(x), -fun(x), rcond=None)[0]
            x = x + step
        parameters[leg] = x
        iterations[leg] = solution.nfev
    return parameters.ravel(), iterations


def _leg_model(p: FloatArray, rot: FloatArray, positions: FloatArray, readings_t: FloatArray
               ) -> tuple[FloatArray, FloatArray]:
    """Residuals ``F (T, 6, N)`` and their per-leg Jacobians ``(T, 6, N, 7)`` of parameters
    ``p (T, 6, 7)`` at poses (rotations ``(T, N, 3, 3)``, positions ``(T, N, 3)``) and
    readings ``(T, 6, N)``."""
    trials, n_poses = rot.shape[:2]
    a, b, offset = p[:, :, 0:3], p[:, :, 3:6], p[:, :, 6]
    # R_n b_k for every pose and leg as one matmul: (T, 1, N, 3, 3) @ (T, 6, 1, 3, 1)
    rotated = (rot[:, None] @ b[:, :, None, :, None])[..., 0]
    legs = rotated + positions[:, None] - a[:, :, None, :]
    lengths = readings_t + offset[:, :, None]
    residual = 0.5 * ((legs * legs).sum(axis=3) - lengths**2)
    jac = np.empty((trials, N_LEGS, n_poses, 7))
    jac[..., 0:3] = -legs
    jac[..., 3:6] = (legs[..., None, :] @ rot[:, None])[..., 0, :]  # R^T d
    jac[..., 6] = -lengths
    return residual, jac


def identify_batch(
    nominal: Geometry,
    poses: FloatArray,
    readings: FloatArray,
    noise: NoiseModel = PAPER_NOISE,
    prior_std_m: FloatArray | None = None,
    max_iterations: int = 50,
    keep: np.ndarray | None = None,
    estimator: str = "gls",
) -> tuple[FloatArray, int]:
    """Damped Gauss-Newton for ``T`` experiments: poses and readings ``(T, N, 6)`` ->
    estimates ``(T, 42)`` and the iteration count (module docstring).  ``estimator``:
    ``"gls"`` (joint over the 42 parameters with each pose's 6x6 covariance, default) or
    ``"per-leg"`` (Daney's decoupled fits, independent constraints).  ``prior_std_m``
    ``(42,)`` [m] or ``None``; ``keep`` ``(6, N)`` bools: leg equations to use (all by
    default; a dropped outlier is False).  Raises :class:`IdentificationError` when some
    experiment has not converged in ``max_iterations``."""
    if estimator not in ESTIMATORS:
        raise ValueError(f"estimator must be one of {ESTIMATORS}, got {estimator!r}")
    trials, n_poses, _ = poses.shape
    rot = rotation_matrices(poses.reshape(-1, 6)[:, 3:]).reshape(trials, n_poses, 3, 3)
    positions = poses[:, :, :3]
    readings_t = readings.transpose(0, 2, 1)  # (T, 6, N)
    p0 = np.broadcast_to(nominal.parameter_vector().reshape(1, N_LEGS, 7),
                         (trials, N_LEGS, 7)).copy()
    precision = (np.zeros((N_LEGS, 7)) if prior_std_m is None
                 else 1.0 / prior_std_m.reshape(N_LEGS, 7) ** 2)
    advice = _ADVICE if prior_std_m is None else _ADVICE_WITH_PRIOR
    if estimator == "per-leg":
        flat = row_variances(nominal, poses.reshape(-1, 6), noise, readings.reshape(-1, 6))
        weights = 1.0 / flat.reshape(N_LEGS, trials, n_poses).transpose(1, 0, 2)  # (T, 6, N)
        if keep is not None:
            weights = weights * np.asarray(keep, dtype=float)[None]

        def evaluate(p: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
            residual, jac = _leg_model(p, rot, positions, readings_t)
            deviation = p - p0
            cost = (weights * residual**2).sum(axis=2) + (precision * deviation**2).sum(axis=2)
            weighted = jac * weights[..., None]
            normal = weighted.swapaxes(-1, -2) @ jac + precision[None, :, :, None] * \
                np.eye(7)[None, None]
            gradient = (weighted.swapaxes(-1, -2) @ residual[..., None])[..., 0] + \
                precision * deviation
            return cost, normal, gradient

        fit = damped_gauss_newton(evaluate, p0, max_iterations, advice=advice)
        return fit.x.reshape(trials, -1), fit.iterations

    covariances = pose_covariances(nominal, poses.reshape(-1, 6), noise, readings.reshape(-1, 6),
                                   keep=None if keep is None else np.tile(keep, (1, trials)))
    whitening = np.linalg.inv(np.linalg.cholesky(covariances)).reshape(
        trials, n_poses, N_LEGS, N_LEGS)
    flat_p0 = p0.reshape(trials, 1, N_PARAMETERS)
    flat_precision = precision.reshape(1, N_PARAMETERS)

    def evaluate_joint(p: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        residual, jac = _leg_model(p.reshape(trials, N_LEGS, 7), rot, positions, readings_t)
        white_residual = (whitening @ residual.transpose(0, 2, 1)[..., None])[..., 0]
        white_jac = (whitening @ pose_major_rows(jac)).reshape(trials, -1, N_PARAMETERS)
        white_residual = white_residual.reshape(trials, -1)
        deviation = (p - flat_p0)[:, 0]
        cost = (white_residual**2).sum(axis=1) + (flat_precision * deviation**2).sum(axis=1)
        normal = white_jac.swapaxes(-1, -2) @ white_jac + np.diag(flat_precision[0])
        gradient = (white_jac.swapaxes(-1, -2) @ white_residual[..., None])[..., 0] + \
            flat_precision * deviation
        return cost[:, None], normal[:, None], gradient[:, None]

    fit = damped_gauss_newton(evaluate_joint, flat_p0, max_iterations, advice=advice)
    return fit.x.reshape(trials, -1), fit.iterations
