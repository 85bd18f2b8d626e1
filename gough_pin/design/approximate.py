r"""A dedicated D-optimal approximate-design solver for large candidate sets.

cvxpy with Clarabel fails at about 2000 candidates with 42 parameters.  This solver uses the
structure of the problem instead:

1. **Multiplicative warm start** (Titterington): :math:`w_k \leftarrow w_k\, d_k(w)/p` over all
   candidates, a few iterations; it increases :math:`\log\det M` monotonically and concentrates
   the weight on the eventual support.
2. **Active-set Newton on the support** :math:`S`: maximize
   :math:`\phi(w) = \sum_i\log\det M_i(w)` over the simplex restricted to :math:`S`, with gradient
   :math:`\partial\phi/\partial w_k = d_k` and Hessian
   :math:`\partial^2\phi/\partial w_k\partial w_l = -\sum_i (g_{ki}^T M_i^{-1} g_{li})^2`;
   the equality-constrained Newton step solves
   :math:`\begin{bmatrix}H & 1\\ 1^T & 0\end{bmatrix}\begin{bmatrix}\Delta\\ \lambda\end{bmatrix}
   = \begin{bmatrix}-d\\ 0\end{bmatrix}`; a weight driven to zero leaves :math:`S`.
3. **Vertex additions**: the variance function over *all* candidates gives the
   Kiefer-Wolfowitz certificate; candidates with :math:`d_k > p` join :math:`S` and step 2
   repeats, until :math:`\max_k d_k \le p\,(1 + \mathrm{tol})`.

The D-efficiency of the result is at least :math:`p/\max_k d_k` (equivalence theorem).
"""

from __future__ import annotations

import time

import numpy as np

from gough_pin.design.information import CandidateSet, log_det
from gough_pin.design.relaxation import ApproximateDesign
from gough_pin.errors import DesignError, SolverError
from gough_pin.geometry import N_PARAMETERS
from gough_pin.pose import FloatArray

P = N_PARAMETERS


# Rows are handled leg-major, ``(6, K, 7)``, so that every product is a batched matmul.


def _information(legs: FloatArray, weights: FloatArray) -> FloatArray:
    return (legs * weights[None, :, None]).transpose(0, 2, 1) @ legs


def _variances(legs: FloatArray, inverse: FloatArray) -> FloatArray:
    return ((legs @ inverse) * legs).sum(axis=2).sum(axis=0)


def _variances_chunked(legs: FloatArray, inverse: FloatArray, chunk: int = 20000) -> FloatArray:
    return np.concatenate([_variances(legs[:, s:s + chunk], inverse)
                           for s in range(0, legs.shape[1], chunk)])


def _newton_direction(hessian: FloatArray, d: FloatArray) -> FloatArray:
    r"""Newton direction of :math:`\phi` on the simplex's tangent space (``1^T step = 0``).

    Ascent by construction: :math:`d^T\Delta = -\Delta^T H \Delta \ge 0`."""
    n = d.size
    kkt = np.zeros((n + 1, n + 1))
    kkt[:n, :n] = hessian
    kkt[:n, n] = kkt[n, :n] = 1.0
    return np.linalg.lstsq(kkt, np.concatenate([-d, [0.0]]), rcond=None)[0][:n]


def _newton_on_support(rows: FloatArray, weights: FloatArray, tolerance: float,
                       max_iterations: int = 400) -> tuple[FloatArray, int]:
    """Maximize log det over the simplex on ``rows (6, n, 7)``; returns weights (some zero).

    Each iteration first drops points that the equivalence theorem marks as off-support
    (small weight and :math:`d_k < 0.9p`), then takes the Newton step on the rest, shortened
    to stop at the first weight that reaches zero (that point leaves the support).
    """
    w = weights / weights.sum()
    iterations = 0
    for iterations in range(1, max_iterations + 1):  # noqa: B007 (returned)
        inverse = np.linalg.inv(_information(rows, w))
        cross = (rows @ inverse) @ rows.transpose(0, 2, 1)  # g_k^T M_i^-1 g_l per leg
        d = np.einsum("ikk->k", cross)
        free = w > 0
        if d.max() < P * (1 + tolerance) and d[free].min() > P * (1 - tolerance):
            break
        off_support = free & (d < 0.9 * P) & (w < 1e-2 * w.max())
        if off_support.any():
            w[off_support] = 0.0
            w /= w.sum()
            continue
        index = np.flatnonzero(free)
        step = np.zeros_like(w)
        sub = cross[:, index][:, :, index]
        step[index] = _newton_direction(-(sub * sub).sum(axis=0), d[index])
        shrinking = step < 0
        ratios = np.where(shrinking, w / np.where(shrinking, -step, 1.0), np.inf)
        first = int(np.argmin(ratios))
        t = min(1.0, float(ratios[first]))
        if t < 1e-12:  # a weight already at (numerical) zero blocks the step: drop it
            w[first] = 0.0
            w /= w.sum()
            continue
        current = log_det(_information(rows, w))
        while t > 1e-12:
            candidate = np.clip(w + t * step, 0.0, None)
            if log_det(_information(rows, candidate)) > current:
                break
            t *= 0.5
        else:  # no ascent along Newton (singular KKT): fall back to a multiplicative step
            candidate = w * d / P
        if t == ratios[first]:
            candidate[first] = 0.0
        w = candidate / candidate.sum()
    return w, iterations


def solve_d_optimal_fast(
    candidates: CandidateSet,
    tolerance: float = 1e-9,
    warm_start_iterations: int = 20,
    working_set: int = 120,
    max_rounds: int = 100,
) -> ApproximateDesign:
    """D-optimal weights on ``candidates`` (module docstring); certificate
    :math:`\\max_k d_k \\le p (1 + \\mathrm{tol})` on exit, else :class:`SolverError`."""
    rows = np.ascontiguousarray(candidates.rows.transpose(1, 0, 2))
    size = candidates.size
    if size == 0:
        raise DesignError("the candidate set is empty")
    start = time.perf_counter()
    w = np.full(size, 1.0 / size)
    information = _information(rows, w)
    if np.any(np.linalg.eigvalsh(information)[:, 0] <= 0):
        raise DesignError("the candidates cannot identify every leg: even all of them together "
                          "give a singular information matrix")
    for _ in range(warm_start_iterations):
        d = _variances_chunked(rows, np.linalg.inv(_information(rows, w)))
        w *= d / P
        w /= w.sum()
    support = np.argsort(w)[::-1][: min(working_set, size)]
    weights = w[support]
    total_newton = 0
    d_max = np.inf
    for _ in range(max_rounds):
        weights, newton_iterations = _newton_on_support(rows[:, support], weights, tolerance)
        total_newton += newton_iterations
        keep = weights > 0
        support, weights = support[keep], weights[keep]
        full = np.zeros(size)
        full[support] = weights
        d = _variances_chunked(rows, np.linalg.inv(_information(rows[:, support], weights)))
        d_max = float(d.max())
        if d_max <= P * (1 + tolerance):
            return ApproximateDesign(
                weights=full, criterion="D", log_det=log_det(candidates.information(full)),
                solver="fast (multiplicative + active-set Newton)",
                seconds=time.perf_counter() - start, iterations=total_newton)
        violators = np.setdiff1d(np.argsort(d)[::-1][:20], support)
        violators = violators[d[violators] > P * (1 + tolerance)]
        if violators.size == 0:  # only support points above p: Newton needs more iterations
            violators = np.zeros(0, dtype=int)
        support = np.concatenate([support, violators])
        share = 0.02 if violators.size else 0.0
        weights = np.concatenate([weights * (1 - share),
                                  np.full(violators.size, share / max(violators.size, 1))])
    raise SolverError(
        f"the fast D-optimal solver did not certify optimality in {max_rounds} rounds "
        f"(max variance {d_max:.6g} > p = {P})")
