r"""The relaxation solver family (D and A) on any block-factor candidate set.

cvxpy with Clarabel fails at about 2000 candidates with 42 parameters.  These solvers use the
structure of the problem instead.  With :math:`\phi` the criterion to maximize
(D: :math:`\log\det M(w)`; A: :math:`-\mathrm{tr}\,M(w)^{-1}`) and its gradient
:math:`d_k = \partial\phi/\partial w_k` (D: :math:`\sum_i g_{ki}^T M_i^{-1} g_{ki}`;
A: :math:`\sum_i g_{ki}^T M_i^{-2} g_{ki}`), the equivalence theorem says :math:`w` is optimal iff
:math:`\max_k d_k \le t(w)` with equality on the support, where :math:`t = p = 42` for D and
:math:`t = \mathrm{tr}\,M^{-1}` for A.

1. **Multiplicative warm start**: :math:`w_k \leftarrow w_k\, d_k / t` (D, Titterington) or
   :math:`w_k \leftarrow w_k \sqrt{d_k}` normalized (A, Yu 2010), a few iterations over all
   candidates; both increase :math:`\phi` and concentrate the weight on the eventual support.
2. **Active-set Newton on the support** :math:`S`: maximize :math:`\phi` over the simplex on
   :math:`S` with the Hessian, per leg :math:`c_{kl} = g_k^T M_i^{-1} g_l`,
   :math:`c^{(2)}_{kl} = g_k^T M_i^{-2} g_l`:
   D: :math:`H_{kl} = -\sum_i c_{kl}^2`; A: :math:`H_{kl} = -2\sum_i c_{kl} c^{(2)}_{kl}`;
   the equality-constrained step solves
   :math:`\begin{bmatrix}H & 1\\ 1^T & 0\end{bmatrix}\begin{bmatrix}\Delta\\ \lambda\end{bmatrix}
   = \begin{bmatrix}-d\\ 0\end{bmatrix}`; a weight driven to zero leaves :math:`S`.
3. **Vertex additions**: the gradient over *all* candidates gives the certificate; candidates
   with :math:`d_k > t` join :math:`S` and step 2 repeats, until
   :math:`\max_k d_k \le t\,(1 + \mathrm{tol})`.

Written once against the block-factor representation (:mod:`gough_pin.design.information`):
the per-leg block-diagonal candidates (:math:`g_{ki}` per leg, Hessian
:math:`-\sum_i c_{kl}^2`) are its fast path, and the joint (GLS) pose rows and the device
rows (:math:`F_k` of r rows, :math:`c_{kl}` becomes the block :math:`F_kM^{-1}F_l^T` and the
products Frobenius ones) run the same code.  If the Newton solver stalls,
:func:`multiplicative_d_optimal` (Titterington's algorithm with Harman and Pronzato's
elimination) is the fallback of :func:`solve_d_optimal_joint`; cvxpy
(:mod:`gough_pin.design.relaxation`) is the independent reference of the tests.

The efficiency of the result is at least :math:`t/\max_k d_k` (D: D-efficiency; A: the ratio
of the optimal to the achieved :math:`\mathrm{tr}\,M^{-1}`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from gough_pin.design.information import BlockFactorSet, CandidateSet
from gough_pin.design.relaxation import ApproximateDesign
from gough_pin.errors import DesignError, SolverError
from gough_pin.pose import FloatArray

#: Rounds in which the best certificate gap (max gradient / target - 1) has not shrunk by 10 %
#: after which the solver gives up (the caller falls back to cvxpy) instead of running all
#: ``max_rounds``.
STALL_ROUNDS = 15
#: Relative balance of the support's gradients (:math:`\min_S d_k \ge t(1 - \cdot)`) at which
#: the support Newton stops polishing and first brings back violating zero-weight points.
BALANCED = 1e-4
#: Violating zero-weight points brought back by one vertex step (the worst ones).
VERTEX_POINTS = 1
#: Violating zero-weight points a block-factor set's Newton entry step brings back at once.
ENTRY_POINTS = 20


def _condition(candidates: BlockFactorSet, weights: FloatArray) -> float:
    return float(np.max(np.linalg.cond(candidates.information(weights))))


@dataclass(frozen=True)
class _Criterion:
    """What the solver needs of a criterion."""

    name: str

    def value(self, candidates: BlockFactorSet, information: FloatArray) -> float:
        if self.name == "D":
            return candidates.log_det(information)
        eigenvalues = candidates.eigenvalues(information)
        if eigenvalues.min() <= 0:
            return -np.inf
        return -float((1.0 / eigenvalues).sum())

    def kernel(self, inverse: FloatArray) -> FloatArray:
        return inverse if self.name == "D" else inverse @ inverse

    def gradient(self, candidates: BlockFactorSet, inverse: FloatArray) -> FloatArray:
        """:math:`d_k` for every candidate."""
        return candidates.variances(self.kernel(inverse))

    def target(self, candidates: BlockFactorSet, inverse: FloatArray) -> float:
        if self.name == "D":
            return float(candidates.parameters)
        return float(np.trace(inverse, axis1=-2, axis2=-1).sum())

    def hessian(self, candidates: BlockFactorSet, inverse: FloatArray, index: np.ndarray
                ) -> FloatArray:
        """The Hessian on ``index`` (the gradient there is :meth:`gradient`'s)."""
        if self.name == "D":
            return -candidates.pair_products(inverse, inverse, index)
        return -2.0 * candidates.pair_products(inverse, inverse @ inverse, index)

    def multiplicative(self, w: FloatArray, d: FloatArray, target: float) -> FloatArray:
        updated = w * d / target if self.name == "D" else w * np.sqrt(d)
        return updated / updated.sum()


def _newton_direction(hessian: FloatArray, d: FloatArray) -> FloatArray:
    r"""Newton direction of :math:`\phi` on the simplex's tangent space (``1^T step = 0``).

    Ascent by construction: :math:`d^T\Delta = -\Delta^T H \Delta \ge 0`."""
    n = d.size
    kkt = np.zeros((n + 1, n + 1))
    kkt[:n, :n] = hessian
    kkt[:n, n] = kkt[n, :n] = 1.0
    rhs = np.concatenate([-d, [0.0]])
    try:  # LU first (a tenth of the SVD's cost); the minimum-norm SVD step if it is singular
        step = np.linalg.solve(kkt, rhs)
        if np.all(np.isfinite(step)) and np.linalg.norm(kkt @ step - rhs) <= 1e-10 * (
                np.linalg.norm(rhs) + np.abs(kkt).max() * np.linalg.norm(step)):
            return step[:n]
    except np.linalg.LinAlgError:
        pass
    return np.linalg.lstsq(kkt, rhs, rcond=None)[0][:n]


def _newton_on_support(criterion: _Criterion, rows: BlockFactorSet, weights: FloatArray,
                       tolerance: float, max_iterations: int = 400) -> tuple[FloatArray, int]:
    """Maximize the criterion over the simplex on the candidates ``rows``; weights (some zero).

    Each iteration first drops points that the equivalence theorem marks as off-support
    (small weight and :math:`d_k < 0.9\\,t`), then takes the Newton step on the rest,
    shortened to stop at the first weight that reaches zero (that point leaves the support).
    """
    w = weights / weights.sum()
    iterations = 0

    def value(weights: FloatArray) -> float:
        return criterion.value(rows, rows.information(weights))

    for iterations in range(1, max_iterations + 1):  # noqa: B007 (returned)
        information = rows.information(w)
        inverse = np.linalg.inv(information)
        target = criterion.target(rows, inverse)
        free = w > 0
        index = np.flatnonzero(free)
        d_all = criterion.gradient(rows, inverse)
        if d_all.max() < target * (1 + tolerance) and d_all[free].min() > target * (
                1 - tolerance):
            break
        off_support = free & (d_all < 0.9 * target) & (w < 1e-2 * w.max())
        if off_support.any():
            w[off_support] = 0.0
            w /= w.sum()
            continue
        violating = np.flatnonzero(~free & (d_all > target * (1 + tolerance)))
        if violating.size and d_all[free].min() > target * (1 - max(tolerance, BALANCED)):
            # the free points are (nearly) balanced but zero-weight points still violate the
            # equivalence theorem: Newton on the free points cannot bring them back, so take
            # a vertex (Fedorov-Wynn) step towards the worst few at once,
            # w <- (1 - a) w + a/|V| e_V, the step length by backtracking on the criterion
            # from the one-point optimum (for D, (d_j - p) / (p (d_j - 1)))
            current = criterion.value(rows, information)  # at w, as computed above
            if not rows.block_diagonal:
                entered = _newton_entry(criterion, rows, w, d_all, index, violating,
                                        inverse, current)
                if entered is not None:
                    w = entered
                    continue
            chosen = violating[np.argsort(d_all[violating])[::-1][:VERTEX_POINTS]]
            worst = float(d_all[chosen[0]])
            alpha = min(0.5, (worst / target - 1.0) / max(worst - 1.0, 1e-12))
            while alpha > 1e-14:
                trial = (1 - alpha) * w
                trial[chosen] += alpha / chosen.size
                if value(trial) > current:
                    w = trial
                    break
                alpha *= 0.5
            else:
                break
            continue
        d, hessian = d_all[index], criterion.hessian(rows, inverse, index)
        step = np.zeros_like(w)
        step[index] = _newton_direction(hessian, d)
        shrinking = step < 0
        ratios = np.where(shrinking, w / np.where(shrinking, -step, 1.0), np.inf)
        first = int(np.argmin(ratios))
        t = min(1.0, float(ratios[first]))
        if t < 1e-12:  # a weight already at (numerical) zero blocks the step: drop it
            w[first] = 0.0
            w /= w.sum()
            continue
        current = criterion.value(rows, information)  # at w, as computed above
        if t < 1.0:  # projected Newton: the step with the weights it drives negative at zero
            # drops them all at once; kept if it improves the criterion, the step halved
            # (down to the first boundary) until it does: each trial costs one log det, a
            # step that drops one point at a time a whole iteration
            length, improved = 1.0, False
            while length > t:
                projected = np.clip(w + length * step, 0.0, None)
                if projected.sum() > 0 and value(projected) > current:
                    w, improved = projected / projected.sum(), True
                    break
                length *= 0.5
            if improved:
                continue
        while t > 1e-12:
            candidate = np.clip(w + t * step, 0.0, None)
            if value(candidate) > current:
                break
            t *= 0.5
        else:  # no ascent along Newton (singular KKT): fall back to a multiplicative step
            candidate = criterion.multiplicative(w, d_all, target)
        if t == ratios[first]:
            candidate[first] = 0.0
        w = candidate / candidate.sum()
    return w, iterations


def _newton_entry(criterion: _Criterion, rows: BlockFactorSet, w: FloatArray,
                  d_all: FloatArray, index: np.ndarray, violating: np.ndarray,
                  inverse: FloatArray, current: float) -> FloatArray | None:
    r"""Block-factor sets: bring the worst :data:`ENTRY_POINTS` violating zero-weight points
    back by one Newton step on the support and them together (their gradients
    :math:`d_j > t` give them weight), the step projected on :math:`w \ge 0` (an entering
    point the step would push negative stays at zero) and halved until the criterion
    increases; ``None`` if no point enters or the criterion does not increase (the caller
    then takes a vertex step).

    A vertex step moves weight to one point and converges linearly: on a serial arm's 300
    configurations (support 127 of 27 parameters) vertex steps were a third of the iterations
    and made the relaxation twice as slow as the joint Newton solver of d3be0a7, which put the
    violators in its Newton system (65 -> 34 iterations with this step; 11 -> 8 on the joint
    information of the 64 corners, 38 -> 22 for a 3-target device on 1000 poses).  The per-leg
    fast path keeps its vertex steps (tuned on it: ``benchmarks/bench_d_relaxation.py``)."""
    entering = violating[np.argsort(d_all[violating])[::-1][:ENTRY_POINTS]]
    joint = np.concatenate([index, entering])
    step = np.zeros_like(w)
    step[joint] = _newton_direction(criterion.hessian(rows, inverse, joint), d_all[joint])
    if not np.any(step[entering] > 0):  # (those the step would push negative stay at 0)
        return None
    length = 1.0
    while length > 1e-10:
        trial = np.clip(w + length * step, 0.0, None)
        if trial.sum() > 0:
            trial /= trial.sum()
            if criterion.value(rows, rows.information(trial)) > current:
                return trial
        length *= 0.5
    return None


def _check_identifiable(candidates: BlockFactorSet) -> None:
    if candidates.size == 0:
        raise DesignError("the candidate set is empty")
    uniform = candidates.information(np.full(candidates.size, 1.0 / candidates.size))
    if not np.isfinite(candidates.log_det(uniform)):  # PSD with a positive det: PD
        what = "every leg" if candidates.block_diagonal else "the parameters"
        raise DesignError(f"the candidates cannot identify {what}: even all of them together "
                          "give a singular information matrix")


def _harman_pronzato_threshold(max_variance: float, parameters: int) -> float:
    r"""Harman and Pronzato's bound: with :math:`\epsilon = \max_k d_k / p - 1` at any
    design, a candidate whose variance is below :math:`h = p(1 + \epsilon/2 -
    \sqrt{\epsilon(4 + \epsilon - 4/p)}/2)` supports no D-optimal design."""
    epsilon = max(max_variance / parameters - 1.0, 0.0)
    return parameters * (1.0 + epsilon / 2.0
                         - np.sqrt(epsilon * (4.0 + epsilon - 4.0 / parameters)) / 2.0)


def _harman_pronzato_keep(candidates: BlockFactorSet, w: FloatArray) -> np.ndarray:
    """Candidates the bound keeps at the warm start ``w`` (a speed-up only: the outer loop
    still tests every candidate and adds back any that violates the optimality condition)."""
    d = candidates.variances(np.linalg.inv(candidates.information(w)))
    keep = d >= _harman_pronzato_threshold(float(d.max()), candidates.parameters)
    return keep if keep.sum() >= candidates.parameters else np.ones(candidates.size, bool)


def _equilibrated(candidates: BlockFactorSet) -> BlockFactorSet:
    r"""The candidates with every parameter column scaled to unit diagonal of the uniform
    design's information (Jacobi equilibration, :math:`F_k \to F_kS`, :math:`S` diagonal).

    The weights are invariant (:math:`M \to SMS`: every :math:`d_k` unchanged, log det
    shifted by a constant), but the rounding error of :math:`d_k` scales with the condition
    number of :math:`M`: on strongly anisotropic platforms (columns in m and in rad, a
    parameter seen a thousand times less than another) it reached 1e-8 relative, above the
    1e-9 certificate, and the solver stalled there."""
    uniform = candidates.information(np.full(candidates.size, 1.0 / candidates.size))
    diagonal = np.diagonal(uniform, axis1=-2, axis2=-1)
    scale = 1.0 / np.sqrt(np.where(diagonal > 0, diagonal, 1.0))
    if isinstance(candidates, CandidateSet):
        return CandidateSet(candidates.poses, candidates.rows * scale[None])
    return BlockFactorSet(candidates.poses, candidates.factors * scale[None, None, :])


def _solve_fast(candidates: BlockFactorSet, criterion: _Criterion, tolerance: float,
                warm_start_iterations: int, working_set: int, max_rounds: int,
                checked: bool = False) -> ApproximateDesign:
    size = candidates.size
    if not checked:
        _check_identifiable(candidates)
    original = candidates
    if criterion.name == "D":  # D only: A-optimality is not invariant under the scaling
        candidates = _equilibrated(candidates)
    start = time.perf_counter()
    w = np.full(size, 1.0 / size)
    for _ in range(warm_start_iterations):
        inverse = np.linalg.inv(candidates.information(w))
        w = criterion.multiplicative(w, criterion.gradient(candidates, inverse),
                                     criterion.target(candidates, inverse))
    ranked = np.argsort(w)[::-1]
    if criterion.name == "D" and warm_start_iterations > 0:
        ranked = ranked[_harman_pronzato_keep(candidates, w)[ranked]]
    support = ranked[: min(working_set, ranked.size)]
    weights = w[support]
    total_newton = 0
    ratio = np.inf
    ratios: list[float] = []
    for _ in range(max_rounds):
        working = candidates.subset(support)
        weights, newton_iterations = _newton_on_support(criterion, working, weights, tolerance)
        total_newton += newton_iterations
        keep = weights > 0
        support, weights = support[keep], weights[keep]
        inverse = np.linalg.inv(candidates.subset(support).information(weights))
        d = criterion.gradient(candidates, inverse)
        target = criterion.target(candidates, inverse)
        ratio = float(d.max() / target)
        if ratio <= 1 + tolerance:
            full = np.zeros(size)
            full[support] = weights
            return ApproximateDesign(
                weights=full, criterion=criterion.name,
                log_det=original.log_det(original.information(full)),
                solver="fast (multiplicative + active-set Newton)",
                seconds=time.perf_counter() - start, iterations=total_newton)
        ratios.append(ratio)
        gaps = np.minimum.accumulate(np.array(ratios) - 1.0)  # best certificate gap so far
        if len(gaps) > STALL_ROUNDS and gaps[-1] > 0.9 * gaps[-1 - STALL_ROUNDS]:
            raise SolverError(
                f"the fast {criterion.name}-optimal solver stalled (max gradient / target = "
                f"{ratio:.6g} after {len(ratios)} rounds, no progress in the last "
                f"{STALL_ROUNDS}): the information matrix is too ill-conditioned for it "
                f"(condition number "
                f"{_condition(candidates.subset(support), weights):.2g})")
        violators = np.setdiff1d(np.argsort(d)[::-1][:20], support)
        violators = violators[d[violators] > target * (1 + tolerance)]
        share = 0.02 if violators.size else 0.0  # none: Newton needs more iterations
        support = np.concatenate([support, violators])
        weights = np.concatenate([weights * (1 - share),
                                  np.full(violators.size, share / max(violators.size, 1))])
    raise SolverError(
        f"the fast {criterion.name}-optimal solver did not certify optimality in {max_rounds} "
        f"rounds (max gradient / target = {ratio:.6g} > 1 + {tolerance:g})")


def solve_d_optimal_fast(candidates: BlockFactorSet, tolerance: float = 1e-9,
                         warm_start_iterations: int = 20, working_set: int = 120,
                         max_rounds: int = 100) -> ApproximateDesign:
    """D-optimal weights (module docstring); on exit :math:`\\max_k d_k \\le p(1 + tol)`,
    else :class:`SolverError`."""
    return _solve_fast(candidates, _Criterion("D"), tolerance, warm_start_iterations,
                       working_set, max_rounds)


def solve_a_optimal_fast(candidates: BlockFactorSet, tolerance: float = 1e-9,
                         warm_start_iterations: int = 50, working_set: int = 120,
                         max_rounds: int = 100) -> ApproximateDesign:
    """A-optimal weights (minimum :math:`\\mathrm{tr}\\,M^{-1}`, module docstring); on exit
    :math:`\\max_k g_k^T M^{-2} g_k \\le \\mathrm{tr}\\,M^{-1}(1 + tol)`."""
    return _solve_fast(candidates, _Criterion("A"), tolerance, warm_start_iterations,
                       working_set, max_rounds)


@dataclass(frozen=True)
class JointDesign:
    """D-optimal weights on a block-factor candidate set and their certificate."""

    weights: FloatArray
    log_det: float
    max_variance: float
    iterations: int

    parameters: int = 42
    solver: str = ""

    @property
    def efficiency_bound(self) -> float:
        return self.parameters / self.max_variance


#: Working set of :func:`solve_d_optimal_joint`: a serial arm's D-optimal support (127 of
#: 300 UR5 configurations) overflows 120 points into six rounds; at 160 one round less and the
#: relaxation as fast as the dedicated joint Newton it replaced (benchmarks/compare_baseline.py,
#: serial_arm_300 0.99x; the block-factor rows unchanged within noise).
JOINT_WORKING_SET = 160


def solve_d_optimal_joint(candidates: BlockFactorSet, tolerance: float = 1e-5,
                          max_iterations: int = 100_000) -> JointDesign:
    r"""D-optimal weights certified by Kiefer-Wolfowitz (:math:`\max_k d_k \le p(1 +
    \text{tol})`): the Newton solver of this module, with :func:`multiplicative_d_optimal`
    as the fallback if it stalls."""
    _check_identifiable(candidates)
    try:
        design = _solve_fast(candidates, _Criterion("D"), tolerance, 20, JOINT_WORKING_SET, 100,
                             checked=True)
    except SolverError:
        return multiplicative_d_optimal(candidates, np.full(candidates.size,
                                                            1.0 / candidates.size),
                                        tolerance, max_iterations)
    d = candidates.variances(np.linalg.inv(candidates.information(design.weights)))
    return JointDesign(weights=design.weights, log_det=design.log_det,
                       max_variance=float(d.max()), iterations=design.iterations,
                       parameters=candidates.parameters, solver=design.solver)


def multiplicative_d_optimal(candidates: BlockFactorSet, w: FloatArray, tolerance: float,
                             max_iterations: int) -> JointDesign:
    r"""Multiplicative D-optimal weights :math:`w_k \leftarrow w_k d_k / p` (monotone in
    :math:`\log\det M`), with the Harman-Pronzato elimination: a candidate whose variance
    falls below :math:`h = p(1 + \epsilon/2 - \sqrt{\epsilon(4 + \epsilon - 4/p)}/2)`,
    :math:`\epsilon = \max_k d_k / p - 1`, supports no D-optimal design and is dropped (its
    weight stays zero).  The stop test and the certificate use every candidate."""
    d = np.zeros(candidates.size)
    p = candidates.parameters
    for iteration in range(1, max_iterations + 1):
        d = candidates.variances(np.linalg.inv(candidates.information(w)))
        if d.max() <= p * (1.0 + tolerance):
            return JointDesign(weights=w, log_det=candidates.log_det(candidates.information(w)),
                               max_variance=float(d.max()), iterations=iteration,
                               parameters=p, solver="multiplicative (Harman-Pronzato)")
        epsilon = d.max() / p - 1.0
        threshold = p * (1.0 + epsilon / 2.0 - np.sqrt(epsilon * (4.0 + epsilon - 4.0 / p))
                         / 2.0)
        w = np.where(d < threshold, 0.0, w * d / p)
        w /= w.sum()
    raise SolverError(f"the multiplicative D-optimal solver did not certify in "
                      f"{max_iterations} iterations (max variance / {p} = {d.max() / p:.6g})")
