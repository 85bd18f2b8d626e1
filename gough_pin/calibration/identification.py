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
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import block_diag
from scipy.optimize import least_squares

from gough_pin import closed_form
from gough_pin.calibration.fit import damped_gauss_newton
from gough_pin.calibration.jacobian import (
    leg_jacobians,
    measurement_gradients,
    pose_major_rows,
)
from gough_pin.calibration.simulation import PAPER_NOISE, NoiseModel
from gough_pin.errors import IdentifiabilityError, IdentificationError, MeasurementError
from gough_pin.geometry import N_LEGS, N_PARAMETERS, PARAMETERS_PER_LEG, Geometry
from gough_pin.measurements import check_plausible_poses
from gough_pin.platform import Platform
from gough_pin.pose import FloatArray, rotation_matrices
from gough_pin.units import format_length

MIN_POSES = PARAMETERS_PER_LEG
#: Largest condition number of a leg's parameter Jacobian accepted without a prior.
MAX_CONDITION = 1e8
#: The one rule for the defaults relative to the platform: a simulated robot differs from its
#: drawing by a uniform ``+-p`` on every parameter with ``p`` this fraction of the length
#: scale (mean home leg length): Daney's 5 mm on his (the bundled) 0.6857 m legs, i.e.
#: 0.729 % (1.0 mm on a 0.14 m instrument, 20 mm on 2.8 m legs).
DEFAULT_PERTURBATION_FRACTION = 5e-3 / 0.6857015874739584
#: Default manufacturing tolerance when the geometry has no ``parameter_std_m``: the std of
#: that uniform spread, ``p / sqrt(3)`` (0.42 % of the length scale, 2.9 mm on the bundled
#: platform), so ``calibrate``'s prior is what ``simulate`` draws.
DEFAULT_PRIOR_FRACTION = DEFAULT_PERTURBATION_FRACTION / np.sqrt(3.0)
#: An explicit perturbation above this fraction of the stroke (or of the length scale,
#: :data:`MAX_PERTURBATION_OF_LENGTH`) is refused: anchors moved that far leave the home
#: readings outside the stroke or the robot unassemblable.
MAX_PERTURBATION_OF_STROKE = 0.5
MAX_PERTURBATION_OF_LENGTH = 0.05
#: Levenberg-Marquardt tolerances just above machine epsilon (MINPACK rejects lower ones).
_TIGHT = 4 * np.finfo(float).eps

#: The estimators: joint generalized least squares over the 42 parameters with each pose's
#: 6x6 constraint covariance (default), or Daney's decoupled per-leg fits.
ESTIMATORS = ("gls", "per-leg")
#: What a fit that does not converge tells the user to do.
_ADVICE = ("calibrate with the drawing's prior (the default --prior-std), or add poses that "
           "move every leg in more directions (gough-pin plan)")
#: ``prior_std_m`` value meaning "the geometry's parameter_std_m, else the default".
FROM_GEOMETRY = "geometry"
PriorSpec = ArrayLike | None | Literal["geometry"]


def default_prior_std(geometry: Geometry) -> FloatArray:
    """``(42,)`` prior std [m]: the geometry's ``parameter_std_m``, or
    :data:`DEFAULT_PRIOR_FRACTION` times the length scale."""
    if geometry.parameter_std_m is not None:
        return geometry.parameter_std_m.copy()
    return np.full(N_PARAMETERS, DEFAULT_PRIOR_FRACTION * geometry.length_scale_m)


def default_perturbation(geometry: Geometry) -> float:
    """The default half-width ``p`` [m] of ``simulate``'s uniform parameter perturbation:
    ``sqrt(3)`` times the geometry's mean ``parameter_std_m`` when it has one, else
    :data:`DEFAULT_PERTURBATION_FRACTION` of the length scale.  Its std ``p / sqrt(3)`` is
    :func:`default_prior_std` (exactly, for a uniform tolerance)."""
    if geometry.parameter_std_m is not None:
        return float(np.sqrt(3.0) * geometry.parameter_std_m.mean())
    return DEFAULT_PERTURBATION_FRACTION * geometry.length_scale_m


def check_perturbation(geometry: Geometry, perturbation_m: float | None,
                       explicit_prior: bool = False) -> float:
    """The perturbation to simulate: the default (:func:`default_perturbation`) for ``None``;
    an explicit one must be > 0 (0, robots exactly as drawn, only with an ``explicit_prior``:
    the default prior std is ``perturbation / sqrt(3)``, and a zero std pins every parameter
    to the drawing) and at most :data:`MAX_PERTURBATION_OF_STROKE` of the stroke
    and :data:`MAX_PERTURBATION_OF_LENGTH` of the length scale, else a
    :class:`MeasurementError` that says it in this platform's terms."""
    default = default_perturbation(geometry)
    if perturbation_m is None:
        return default
    p = float(perturbation_m)
    explain = (f"--perturbation {format_length(p)} is {p / geometry.length_scale_m:.2%} of this "
               f"platform's {format_length(geometry.length_scale_m)} legs and "
               f"{p / geometry.stroke_m:.1%} of its {format_length(geometry.stroke_m)} stroke")
    if p == 0 and explicit_prior:
        return p
    if p == 0:
        raise MeasurementError(
            "--perturbation 0: the default prior std is perturbation / sqrt(3) = 0, which pins "
            "every parameter to the drawing; give --prior-std (a length, or 'none') or a "
            "perturbation > 0")
    if not np.isfinite(p) or p < 0:
        raise MeasurementError(f"--perturbation must be a length > 0 m, got {p}")
    if p > MAX_PERTURBATION_OF_STROKE * geometry.stroke_m or \
            p > MAX_PERTURBATION_OF_LENGTH * geometry.length_scale_m:
        raise MeasurementError(
            f"{explain}: above {MAX_PERTURBATION_OF_LENGTH:.0%} of the legs or "
            f"{MAX_PERTURBATION_OF_STROKE:.0%} of the stroke the simulated robots leave the "
            f"stroke or cannot be assembled; the default here is {format_length(default)} "
            f"({DEFAULT_PERTURBATION_FRACTION:.2%} of the length scale)")
    return p


def resolve_prior(geometry: Geometry, prior_std_m: PriorSpec) -> FloatArray | None:
    """The prior std ``(42,)`` [m] that ``prior_std_m`` stands for (``None``: no prior)."""
    if prior_std_m is None:
        return None
    if isinstance(prior_std_m, str):
        if prior_std_m != FROM_GEOMETRY:
            raise ValueError(f"prior_std_m must be numbers, None or {FROM_GEOMETRY!r}, got "
                             f"{prior_std_m!r}")
        return default_prior_std(geometry)
    std = np.broadcast_to(np.asarray(prior_std_m, dtype=float), (N_PARAMETERS,)).copy()
    if not np.all(np.isfinite(std)) or np.any(std <= 0):
        raise MeasurementError(f"prior std must be finite and > 0 m, got min {std.min():g}")
    return std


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
    :mod:`gough_pin.calibration.identifiability`).  Returns the per-leg condition numbers.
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
    prior_std_m: PriorSpec = FROM_GEOMETRY,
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
    prior = resolve_prior(nominal, prior_std_m)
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


def estimate_covariance(geometry: Geometry, poses: FloatArray, noise: NoiseModel,
                        prior_std_m: FloatArray | None, keep: np.ndarray | None = None,
                        estimator: str = "gls") -> FloatArray:
    """Predicted ``(42, 42)`` covariance of the ``estimator``'s estimate (block diagonal for
    the per-leg one, whose legs are fitted apart)."""
    if estimator == "gls":
        return gls_covariance(geometry, poses, noise, prior_std_m, keep)
    return block_diag(*posterior_covariances(geometry, poses, noise, prior_std_m, keep))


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

        fit = damped_gauss_newton(evaluate, p0, max_iterations, advice=_ADVICE)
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

    fit = damped_gauss_newton(evaluate_joint, flat_p0, max_iterations, advice=_ADVICE)
    return fit.x.reshape(trials, -1), fit.iterations
