r"""Geometric calibration of a serial arm (:mod:`gough_pin.measurement.serial_arm`) by the one
damped Gauss-Newton (:func:`gough_pin.calibration.fit.damped_gauss_newton`).

The unknowns :math:`\theta` (joint-placement errors, target offset, tracker frame) are fitted
on the base parameters ``columns`` only, the others held at zero (they are combinations of
the base ones or invisible to the tracker).  With the tracker readings :math:`y_k` of the
configurations :math:`q_k` and their noise :math:`\sigma` per coordinate (independent,
metres), the cost is the chi-square of the whitened residuals, with no prior:

.. math::  \Phi(x) = \sum_k \lVert \sigma^{-1} (y_k - \hat y(q_k; \theta(x))) \rVert^2 ,
           \qquad \theta(x)_{\text{columns}} = x,\ \theta(x)_{\text{others}} = 0,

:math:`r = \sigma^{-1}(y - \hat y)`, :math:`J = \partial r / \partial x = -\sigma^{-1}
\partial \hat y / \partial \theta_{\text{columns}}` the exact derivative
(:meth:`~gough_pin.measurement.serial_arm.ArmModel.jacobian_at`), started from the drawing
:math:`x = 0`.  The undamped step :math:`-(J^TJ)^{-1}J^Tr` is the least-squares step of the
unwhitened residuals (a scalar :math:`\sigma` cancels in it), so the minimiser does not depend
on a scalar :math:`\sigma`: it scales the cost to a chi-square with
:math:`3n - |\text{columns}|` degrees of freedom, which the solver's stopping rule (relative
Newton decrement) needs to mean "standard deviations".  A per-coordinate :math:`\sigma`
(shape ``(n, 3)``) weights the rows as well.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from gough_pin.calibration.fit import damped_gauss_newton
from gough_pin.errors import IdentifiabilityError, MeasurementError
from gough_pin.measurement.serial_arm import ArmModel
from gough_pin.pose import FloatArray

_ADVICE = ("measure more configurations, or plan them (the base columns must be identifiable "
           "from the measured configurations)")


@dataclass(frozen=True)
class SerialArmFit:
    """The fitted arm.

    Attributes:
        theta: ``(n_unknowns,)`` the unknowns (zero outside the base columns).
        chi_square: the cost :math:`\\Phi` at ``theta`` (dimensionless).
        degrees_of_freedom: readings minus fitted columns.
        iterations: the solver's iterations.
    """

    theta: FloatArray
    chi_square: float
    degrees_of_freedom: int
    iterations: int

    def __repr__(self) -> str:
        return (f"SerialArmFit({np.count_nonzero(self.theta)} unknowns fitted, chi-square "
                f"{self.chi_square:.1f} on {self.degrees_of_freedom} dof, "
                f"{self.iterations} iterations)")


def fit_serial_arm(arm: ArmModel, q: FloatArray, measured_m: FloatArray, target_m: FloatArray,
                   tracker_from_base: FloatArray, columns: ArrayLike, noise_std_m: ArrayLike,
                   max_iterations: int = 50) -> SerialArmFit:
    """Fit the base parameters ``columns`` of ``arm`` to the tracker readings ``measured_m
    (n, 3)`` of the configurations ``q (n, nq)`` (module docstring for the cost).

    ``target_m`` (3,) and ``tracker_from_base`` (4, 4) are the drawing's target in the tool
    frame and tracker frame; ``noise_std_m``: the readings' standard deviation per coordinate
    [m], a scalar or ``(n, 3)``.  Raises :class:`~gough_pin.errors.MeasurementError` on
    malformed readings or noise, :class:`~gough_pin.errors.IdentifiabilityError` when the
    readings are fewer than the columns or do not fix them."""
    q = np.asarray(q, dtype=float)
    measured_m = np.asarray(measured_m, dtype=float)
    columns = np.asarray(columns, dtype=int)
    if q.ndim != 2 or q.shape[1] != arm.model.nq:
        raise MeasurementError(f"q: expected (n, {arm.model.nq}) configurations, got shape "
                               f"{q.shape}")
    if measured_m.shape != (len(q), 3) or not np.all(np.isfinite(measured_m)):
        raise MeasurementError(f"measured_m: expected finite ({len(q)}, 3) tracker readings "
                               f"(one per configuration), got shape {measured_m.shape}")
    if columns.ndim != 1 or len(np.unique(columns)) != columns.size or columns.size == 0 or \
            columns.min() < 0 or columns.max() >= arm.n_unknowns:
        raise MeasurementError(f"columns: expected distinct indices of the {arm.n_unknowns} "
                               f"unknowns, got {columns.tolist()}")
    try:
        noise = np.broadcast_to(np.asarray(noise_std_m, dtype=float), measured_m.shape)
    except ValueError:
        raise MeasurementError(f"noise_std_m: expected a scalar or ({len(q)}, 3) standard "
                               f"deviations, got shape {np.shape(noise_std_m)}") from None
    if not np.all(np.isfinite(noise) & (noise > 0)):
        raise MeasurementError("noise_std_m: the standard deviations must be positive and "
                               "finite")
    dof = measured_m.size - columns.size
    if dof < 0:
        raise IdentifiabilityError(f"{len(q)} configurations give {measured_m.size} readings "
                                   f"for {columns.size} base parameters: {_ADVICE}")
    weight = 1.0 / noise

    def theta_of(x: FloatArray) -> FloatArray:
        theta = np.zeros(arm.n_unknowns)
        theta[columns] = x
        return theta

    def evaluate(x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        theta = theta_of(x)
        residual = (weight * (measured_m - arm.measure(theta, q, target_m,
                                                       tracker_from_base))).reshape(-1)
        jac = -(weight[..., None] * arm.jacobian_at(theta, q, target_m, tracker_from_base)[
            :, :, columns]).reshape(-1, columns.size)
        return np.asarray(residual @ residual), jac.T @ jac, jac.T @ residual

    try:
        fit = damped_gauss_newton(evaluate, np.zeros(columns.size), max_iterations,
                                  advice=_ADVICE)
    except IdentifiabilityError:
        raise IdentifiabilityError(
            f"the {len(q)} configurations do not identify the {columns.size} columns (a "
            f"singular normal matrix): fit the base columns of "
            f"gough_pin.measurement.serial_arm.base_columns, or {_ADVICE}") from None
    return SerialArmFit(theta_of(fit.x), float(fit.cost), dof, fit.iterations)
