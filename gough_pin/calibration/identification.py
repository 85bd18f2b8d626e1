r"""Identification of the 42 parameters by the inverse method (Daney, section 5).

Each leg is a separate least-squares problem in its 7 parameters :math:`p_i = [a_i, b_i, l_i]`:

.. math::  \hat p_i = \arg\min_{p_i} \sum_j F_{ij}(p_i; X_j, L_{ij})^2, \qquad
           F_{ij} = \tfrac12\left(\|P_j + R_j b_i - a_i\|^2 - (L_{ij} + l_i)^2\right),

solved from the nominal geometry by Levenberg-Marquardt (``scipy.optimize.least_squares``,
polished by undamped Gauss-Newton steps), or
for many simulated experiments at once by a vectorized Gauss-Newton iteration (same estimates).

The predicted covariance linearizes the estimate in the measurement noise: with
:math:`J_i` the leg's parameter Jacobian and :math:`g_{ij}` the gradient of :math:`F_{ij}` in the
measurement :math:`m_j = [P_j, q_j, L_{ij}]` of covariance :math:`\Sigma_m`,

.. math::  \mathrm{Cov}(\hat p_i) = (J_i^TJ_i)^{-1} J_i^T V_i J_i (J_i^TJ_i)^{-1},\qquad
           V_i = \mathrm{diag}_j(g_{ij}^T\Sigma_m g_{ij}).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import least_squares

from gough_pin import closed_form
from gough_pin.calibration.jacobian import leg_jacobians, measurement_gradients
from gough_pin.calibration.simulation import PAPER_NOISE, NoiseModel
from gough_pin.errors import IdentifiabilityError, IdentificationError, MeasurementError
from gough_pin.geometry import N_LEGS, PARAMETERS_PER_LEG, Geometry
from gough_pin.platform import Platform
from gough_pin.pose import FloatArray, rotation_matrices

MIN_POSES = PARAMETERS_PER_LEG
#: Largest condition number of a leg's parameter Jacobian accepted as identifiable.
MAX_CONDITION = 1e8
#: Levenberg-Marquardt tolerances just above machine epsilon (MINPACK rejects lower ones).
_TIGHT = 4 * np.finfo(float).eps


@dataclass(frozen=True)
class IdentificationResult:
    """Identified geometry and how well it fits.

    Attributes:
        geometry: identified geometry (nominal's range, limits and home pose).
        parameters: ``(42,)`` identified parameters [m], :meth:`Geometry.parameter_vector` order.
        residual_rms_m: ``(6,)`` per leg, RMS of ``|P + R b - a| - (L + l)`` [m].
        residual_max_m: ``(6,)`` per leg, largest absolute such residual [m].
        predicted_std_m: ``(42,)`` predicted standard deviation of each parameter [m].
        iterations: ``(6,)`` solver iterations (function evaluations for LM) per leg.
    """

    geometry: Geometry
    parameters: FloatArray
    residual_rms_m: FloatArray
    residual_max_m: FloatArray
    predicted_std_m: FloatArray
    iterations: np.ndarray

    def __repr__(self) -> str:
        return (f"IdentificationResult(residual rms {self.residual_rms_m.max() * 1e3:.4g} mm "
                f"(worst leg), predicted std <= {self.predicted_std_m.max() * 1e3:.4g} mm)")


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
    return poses, readings


def check_identifiable(geometry: Geometry, poses: FloatArray) -> FloatArray:
    """Raise :class:`IdentifiabilityError` unless every leg's 7 parameters are identifiable.

    Needs at least 7 distinct poses and, for each leg, a full-rank parameter Jacobian with
    condition number below :data:`MAX_CONDITION`.  Returns the per-leg condition numbers.
    """
    distinct = np.unique(np.round(poses, 9), axis=0).shape[0]
    if distinct < MIN_POSES:
        raise IdentifiabilityError(
            f"{distinct} distinct pose(s) given: each leg has {PARAMETERS_PER_LEG} parameters, "
            f"so at least {MIN_POSES} distinct poses are needed")
    blocks = leg_jacobians(geometry, poses)
    conditions = np.empty(N_LEGS)
    for leg, block in enumerate(blocks):
        sigma = np.linalg.svd(block, compute_uv=False)
        conditions[leg] = sigma[0] / sigma[-1] if sigma[-1] > 0 else np.inf
        if conditions[leg] > MAX_CONDITION:
            raise IdentifiabilityError(
                f"leg {leg + 1}: the {poses.shape[0]} poses leave its parameters "
                f"[a, b, l] unidentifiable (Jacobian condition number {conditions[leg]:.3g} > "
                f"{MAX_CONDITION:g}); add poses that move this leg in more directions")
    return conditions


def predicted_leg_covariances(
    geometry: Geometry, poses: FloatArray, noise: NoiseModel = PAPER_NOISE
) -> FloatArray:
    """Linearized covariances ``(6, 7, 7)`` [m²] of the per-leg estimates (module docstring)."""
    jac = leg_jacobians(geometry, poses)
    grad = measurement_gradients(geometry, poses)
    row_variance = np.einsum("knm,m->kn", grad**2, noise.variances())
    normal_inv = np.linalg.inv(np.einsum("kni,knj->kij", jac, jac))
    middle = np.einsum("kni,kn,knj->kij", jac, row_variance, jac)
    return normal_inv @ middle @ normal_inv


def predicted_std(geometry: Geometry, poses: FloatArray, noise: NoiseModel = PAPER_NOISE
                  ) -> FloatArray:
    """Predicted standard deviations ``(42,)`` [m] of the identified parameters."""
    cov = predicted_leg_covariances(geometry, poses, noise)
    return np.sqrt(np.einsum("kii->ki", cov)).ravel()


def leg_length_residuals(parameters: FloatArray, poses: FloatArray, readings: FloatArray
                         ) -> FloatArray:
    """``(N, 6)`` residuals ``|P + R b - a| - (L + l)`` [m] of a parameter vector."""
    per_leg = parameters.reshape(N_LEGS, 7)
    model = closed_form.readings(poses, per_leg[:, 0:3], per_leg[:, 3:6], per_leg[:, 6])
    return model - readings


def _geometry_from(nominal: Geometry, parameters: FloatArray) -> Geometry:
    return nominal.with_parameters(parameters)


def identify(
    platform: Platform | Geometry,
    poses: ArrayLike,
    readings: ArrayLike,
    noise: NoiseModel = PAPER_NOISE,
    method: str = "lm",
) -> IdentificationResult:
    """Identify the 42 parameters from measured poses ``(N, 6)`` and readings ``(N, 6)``.

    ``method`` is ``"lm"`` (per-leg Levenberg-Marquardt) or ``"gauss-newton"`` (the batched
    solver on one experiment).  Starts from the platform's nominal geometry.
    """
    nominal = platform.geometry if isinstance(platform, Platform) else platform
    poses, readings = validate_measurements(nominal, poses, readings)
    check_identifiable(nominal, poses)
    if method == "lm":
        parameters, iterations = _identify_lm(nominal, poses, readings)
    elif method == "gauss-newton":
        estimates, iterations_batch = identify_batch(nominal, poses[None], readings[None])
        parameters, iterations = estimates[0], np.full(N_LEGS, iterations_batch)
    else:
        raise ValueError(f"method must be 'lm' or 'gauss-newton', got {method!r}")
    identified = _geometry_from(nominal, parameters)
    residuals = leg_length_residuals(parameters, poses, readings)
    return IdentificationResult(
        geometry=identified,
        parameters=parameters,
        residual_rms_m=np.sqrt(np.mean(residuals**2, axis=0)),
        residual_max_m=np.abs(residuals).max(axis=0),
        predicted_std_m=predicted_std(identified, poses, noise),
        iterations=iterations,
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


def _identify_lm(nominal: Geometry, poses: FloatArray, readings: FloatArray
                 ) -> tuple[FloatArray, np.ndarray]:
    rot = rotation_matrices(poses[:, 3:])
    start = nominal.parameter_vector().reshape(N_LEGS, 7)
    parameters = np.empty_like(start)
    iterations = np.zeros(N_LEGS, dtype=int)
    for leg in range(N_LEGS):
        def fun(p: FloatArray, leg: int = leg) -> FloatArray:
            return _leg_residual_and_jacobian(p, rot, poses[:, :3], readings[:, leg])[0]

        def jac(p: FloatArray, leg: int = leg) -> FloatArray:
            return _leg_residual_and_jacobian(p, rot, poses[:, :3], readings[:, leg])[1]

        solution = least_squares(fun, start[leg], jac=jac, method="lm", xtol=_TIGHT,
                                 ftol=_TIGHT, gtol=_TIGHT, max_nfev=5000)
        if solution.status <= 0:
            raise IdentificationError(
                f"leg {leg + 1}: Levenberg-Marquardt did not converge ({solution.message})")
        # MINPACK stops on its damped step (xtol) a few nm short of the stationary point on
        # these flat problems; undamped Gauss-Newton steps (QR) finish the job.
        x = solution.x
        for _ in range(10):
            step = np.linalg.lstsq(jac(x), -fun(x), rcond=None)[0]
            x = x + step
            if np.abs(step).max() < 1e-13:
                break
        parameters[leg] = x
        iterations[leg] = solution.nfev
    return parameters.ravel(), iterations


def identify_batch(
    nominal: Geometry,
    poses: FloatArray,
    readings: FloatArray,
    max_iterations: int = 30,
    step_tolerance_m: float = 1e-13,
) -> tuple[FloatArray, int]:
    """Vectorized Gauss-Newton for ``T`` experiments: poses and readings ``(T, N, 6)`` ->
    estimates ``(T, 42)`` and the iteration count.  Raises :class:`IdentificationError` when
    any experiment's step has not fallen below ``step_tolerance_m``."""
    trials, n_poses, _ = poses.shape
    rot = rotation_matrices(poses.reshape(-1, 6)[:, 3:]).reshape(trials, n_poses, 3, 3)
    positions = poses[:, :, :3]
    readings_t = readings.transpose(0, 2, 1)  # (T, 6, N)
    p = np.broadcast_to(nominal.parameter_vector().reshape(1, N_LEGS, 7),
                        (trials, N_LEGS, 7)).copy()
    step_norm = np.inf
    for iteration in range(1, max_iterations + 1):
        a, b, offset = p[:, :, 0:3], p[:, :, 3:6], p[:, :, 6]
        legs = np.einsum("tnij,tkj->tkni", rot, b) + positions[:, None] - a[:, :, None, :]
        lengths = readings_t + offset[:, :, None]
        residual = 0.5 * (np.einsum("tkni,tkni->tkn", legs, legs) - lengths**2)
        jac = np.empty((trials, N_LEGS, n_poses, 7))
        jac[..., 0:3] = -legs
        jac[..., 3:6] = np.einsum("tnji,tknj->tkni", rot, legs)
        jac[..., 6] = -lengths
        normal = np.einsum("tkni,tknj->tkij", jac, jac)
        gradient = np.einsum("tkni,tkn->tki", jac, residual)
        try:
            step = np.linalg.solve(normal, -gradient[..., None])[..., 0]
        except np.linalg.LinAlgError:
            raise IdentifiabilityError(
                "Gauss-Newton met a singular normal matrix: the poses do not identify every "
                "leg's parameters") from None
        p += step
        step_norm = float(np.abs(step).max())
        if step_norm < step_tolerance_m:
            return p.reshape(trials, -1), iteration
    raise IdentificationError(
        f"Gauss-Newton did not converge in {max_iterations} iterations (last step "
        f"{step_norm:.3g} m > {step_tolerance_m:g} m)")
