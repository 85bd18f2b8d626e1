r"""The one damped Gauss-Newton / Levenberg-Marquardt solver of every fit in gough_pin.

Every estimator (the inverse method's per-leg and joint fits, the forward method's fit of a
measuring device) minimises a dimensionless chi-square cost of the same form,

.. math::  \Phi(x) = \lVert W (y - \hat y(x)) \rVert^2
           + \lVert S^{-1} (x - x_0) \rVert^2 = \lVert r(x) \rVert^2,

the *whitened residuals* :math:`W(y - \hat y)` (:math:`W^T W = \Sigma^{-1}`, the noise
covariance: every row is in standard deviations) stacked over the *prior as extra rows*
:math:`S^{-1}(x - x_0)` (the drawing :math:`x_0` with the tolerance :math:`S`; a
coordinate without a prior has no row).  The caller gives, at a point :math:`x`, the cost, the
Gauss-Newton normal matrix :math:`N = J^T J` and the half gradient :math:`g = J^T r` of
:math:`r` (:math:`J = \partial r / \partial x` in the step coordinates, which may be fewer than
the coordinates of :math:`x`: the forward method steps in the gauge-free directions).

**Damping rule** (Levenberg-Marquardt, on Marquardt's scaling): the step solves

.. math::  (N + \lambda\,\mathrm{diag}(N))\,\Delta = -g ,

starting from :math:`\lambda = 0` (pure Gauss-Newton, quadratic convergence near the
minimum).  A step that raises the cost (or whose model evaluation fails: a non-finite cost)
is rejected and retried with :math:`\lambda \leftarrow \max(\nu\lambda, 10^{-4})`,
:math:`\nu = 2, 4, 8, \dots` over consecutive failures; an accepted one (gain ratio
:math:`\rho`, the actual over the predicted decrease) takes Nielsen's
:math:`\lambda \leftarrow \lambda \max(1/3, 1 - (2\rho - 1)^3)`, down to zero below
:math:`10^{-6}`.

**Stopping rule**: the Newton decrement :math:`\delta = g^T N^{-1} g` of the undamped step,
at every iteration (the cost the undamped quadratic model still expects to gain),
satisfies :math:`\delta \le 10^{-12}(1 + \Phi)`, a criterion that means the same at every
scale and conditioning (an absolute step in metres does not): the estimate is then within
about :math:`\sqrt{10^{-12}\Phi}` standard deviations of the minimum.  A rejected step whose
:math:`\delta \le 10^{-8}(1 + \Phi)` is round-off, not a missing iteration: that problem
stops there too (the parameters are within :math:`10^{-4}` standard deviations of the
minimum); so does one whose damping passed :data:`MAX_DAMPING` (steps along the gradient,
as short as the cost can resolve, all fail: the cost is at the resolution of its model).

**Divergence**: a problem still above the tolerance after ``max_iterations`` raises
:class:`~gough_pin.errors.IdentificationError` naming the decrement and the caller's advice
(what to do: keep the prior, add or plan poses), unless ``raise_on_failure=False`` (a Monte
Carlo counts such trials instead).  A singular normal matrix raises
:class:`~gough_pin.errors.IdentifiabilityError` (the data do not fix every unknown), unless
``rank_rcond`` asks for the minimum-norm step, which leaves the unseen combinations where they
are (the forward method without a prior reports them afterwards).

**Batches**: ``x0`` has a leading batch shape (trials, legs, ...): the problems are
independent, their normal equations are solved together (``np.linalg.solve`` on the stacked
matrices) and each stops on its own test; a single problem is the batch of one.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from gough_pin.errors import IdentifiabilityError, IdentificationError
from gough_pin.pose import FloatArray

#: Relative Newton-decrement tolerance (module docstring).
DECREMENT_TOLERANCE = 1e-12
#: The tolerance of a Monte Carlo's fits: each trial's estimate within about
#: :math:`\sqrt{10^{-9}\Phi}` standard deviations of its minimum (5e-4 at :math:`\Phi = 300`),
#: far below the spread the Monte Carlo measures; it saves the batch's last iteration (the
#: device Monte Carlo 12 % faster, mean errors equal to 2e-6 relative).
MONTE_CARLO_DECREMENT_TOLERANCE = 1e-9
#: Below this relative decrement a step that fails to lower the cost is round-off: stop there.
ROUND_OFF_DECREMENT = 1e-8
#: Damping of the first retry after a rejected step.
FIRST_DAMPING = 1e-4
#: An accepted step with the damping below this returns to pure Gauss-Newton.
ZERO_DAMPING_BELOW = 1e-6
#: Damping above which no step along the gradient lowers the cost: the cost is at the
#: resolution of its model (forward kinematics closed to 1e-10 of the length scale), stop.
MAX_DAMPING = 1e12

#: ``evaluate(x)`` -> cost ``(*B,)``, normal matrices ``(*B, k, k)``, half gradients ``(*B, k)``.
Evaluate = Callable[[FloatArray], tuple[FloatArray, FloatArray, FloatArray]]
#: ``retract(x, step)`` -> the point reached from ``x (*B, n)`` by ``step (*B, k)``.
Retract = Callable[[FloatArray, FloatArray], FloatArray]
#: ``evaluate_rows(x, rows)``: :data:`Evaluate` of the problems ``rows`` of a 1-D batch only,
#: at ``x (len(rows), n)`` (the others have converged).
EvaluateRows = Callable[[FloatArray, np.ndarray], tuple[FloatArray, FloatArray, FloatArray]]


@dataclass(frozen=True)
class FitResult:
    """The solver's answer for a batch ``B`` of problems.

    Attributes:
        x: ``(*B, n)`` the minimisers (the last accepted iterate of an unconverged problem).
        cost: ``(*B,)`` the chi-square cost there.
        converged: ``(*B,)`` which problems met the stopping rule.
        iterations: iterations of the slowest problem.
    """

    x: FloatArray
    cost: FloatArray
    converged: np.ndarray
    iterations: int

    def __repr__(self) -> str:
        return (f"FitResult({self.converged.size} problem(s), {int(self.converged.sum())} "
                f"converged, {self.iterations} iterations)")


def _solve(damped: FloatArray, rhs: FloatArray, rank_rcond: float | None) -> FloatArray:
    if rank_rcond is not None:
        # minimum-norm step: combinations the data do not see get none
        return (np.linalg.pinv(damped, rcond=rank_rcond, hermitian=True) @ rhs[..., None])[..., 0]
    try:
        return np.linalg.solve(damped, rhs[..., None])[..., 0]
    except np.linalg.LinAlgError:
        raise IdentifiabilityError(
            "Gauss-Newton met a singular normal matrix: the data do not identify every "
            "unknown (calibrate with a prior, or add poses that move every leg)") from None


def damped_gauss_newton(evaluate: Evaluate, x0: ArrayLike, max_iterations: int = 50,
                        retract: Retract | None = None, rank_rcond: float | None = None,
                        raise_on_failure: bool = True,
                        advice: str = "keep the drawing's prior, or add poses",
                        decrement_tolerance: float = DECREMENT_TOLERANCE,
                        evaluate_rows: EvaluateRows | None = None) -> FitResult:
    """Minimise every problem of the batch (module docstring for the maths and the rules).

    ``x0 (*B, n)``; ``evaluate`` and ``retract`` as :data:`Evaluate` / :data:`Retract`
    (default ``x + step``); ``rank_rcond``: relative eigenvalue cutoff of a minimum-norm
    step (``None``: the normal matrices must be regular); ``advice``: what the divergence
    error tells the user to do; ``decrement_tolerance``: the stopping rule's relative
    decrement (default :data:`DECREMENT_TOLERANCE`); ``evaluate_rows``: evaluates only the
    problems still iterating (a 1-D batch), so converged ones cost nothing."""
    x = np.array(x0, dtype=float)
    batch = x.shape[:-1]
    step_to = (lambda point, step: point + step) if retract is None else retract
    cost, normal, gradient = evaluate(x)
    cost = np.broadcast_to(cost, batch).astype(float)
    size = normal.shape[-1]
    eye = np.eye(size)
    damping = np.zeros(batch)
    converged = np.zeros(batch, dtype=bool)
    at_round_off = np.zeros(batch, dtype=bool)
    decrement = np.full(batch, np.inf)
    if not np.all(np.isfinite(cost)):
        raise IdentificationError(f"the fit cannot start: its cost at the starting point is "
                                  f"not finite; {advice}")
    growth = np.full(batch, 2.0)
    iteration = 0
    for iteration in range(1, max_iterations + 1):
        newton = _solve(normal, -gradient, rank_rcond)
        decrement = -np.einsum("...i,...i->...", gradient, newton)
        converged = at_round_off | (decrement <= decrement_tolerance * (1.0 + cost))
        if converged.all():
            return FitResult(x, cost, converged, iteration)
        diagonal = np.einsum("...ii->...i", normal)
        damped = normal + (damping[..., None] * diagonal)[..., None] * eye
        step = np.where((damping == 0)[..., None], newton, _solve(damped, -gradient, rank_rcond)
                        if np.any(damping > 0) else newton)
        step = np.where(converged[..., None], 0.0, step)
        # the cost decrease the quadratic model predicts for this step
        # (step^T N step by a batched matrix product: the three-operand einsum was 8x slower,
        # a third of a joint-GLS iteration's solve)
        predicted = -2.0 * np.einsum("...i,...i->...", gradient, step) - np.einsum(
            "...i,...i->...", step, (normal @ step[..., None])[..., 0])
        trial_x = np.where(converged[..., None], x, step_to(x, step))
        if evaluate_rows is None or converged.ndim != 1 or not converged.any():
            trial_cost, trial_normal, trial_gradient = evaluate(trial_x)
        else:  # the converged problems keep their point: evaluate the others only
            rows = np.flatnonzero(~converged)
            trial_cost, trial_normal, trial_gradient = np.full(batch, np.inf), normal.copy(), \
                gradient.copy()
            trial_cost[rows], trial_normal[rows], trial_gradient[rows] = evaluate_rows(
                trial_x[rows], rows)
        better = (trial_cost <= cost) & ~converged  # False for a non-finite trial cost
        # a step that cannot lower the cost although at most 1e-8 of it is left to gain:
        # round-off, not a missing iteration
        at_round_off |= ~better & ~converged & (decrement <= ROUND_OFF_DECREMENT * (1.0 + cost))
        with np.errstate(invalid="ignore", divide="ignore"):
            gain = np.where(better, (cost - trial_cost) / np.maximum(predicted, 1e-300), 0.0)
        x = np.where(better[..., None], trial_x, x)
        cost = np.where(better, trial_cost, cost)
        normal = np.where(better[..., None, None], trial_normal, normal)
        gradient = np.where(better[..., None], trial_gradient, gradient)
        # Nielsen's update: shrink by up to 3 after a step the model predicted well (to zero,
        # pure Gauss-Newton, below ZERO_DAMPING_BELOW), grow 2, 4, 8, ... after failures
        shrunk = damping * np.maximum(1.0 / 3.0, 1.0 - (2.0 * np.minimum(gain, 1.0) - 1.0) ** 3)
        damping = np.where(better, np.where(shrunk > ZERO_DAMPING_BELOW, shrunk, 0.0),
                           np.where(converged, damping, np.maximum(growth * damping,
                                                                   FIRST_DAMPING)))
        growth = np.where(better, 2.0, np.where(converged, growth, 2.0 * growth))
        at_round_off |= damping > MAX_DAMPING
    # the last iteration's decrement test
    converged = converged | at_round_off
    if raise_on_failure and not converged.all():
        worst = float(np.max(np.where(converged, 0.0, decrement / (1.0 + cost))))
        raise IdentificationError(
            f"the damped Gauss-Newton fit did not converge in {max_iterations} iterations "
            f"(relative Newton decrement {worst:.3g} > {decrement_tolerance:g}): {advice}")
    return FitResult(x, cost, converged, iteration)

