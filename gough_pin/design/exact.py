r"""Exact N-pose designs: rounding of approximate weights and DETMAX refinement.

**Efficient rounding** (Pukelsheim & Rieder 1992): with support size :math:`l`, start from
:math:`n_k = \lceil (N - l/2)\,w_k \rceil` and add to the smallest :math:`n_k/w_k` or remove from
the largest :math:`(n_k - 1)/w_k` until :math:`\sum n_k = N`.

**DETMAX** (Mitchell 1974; Daney section 4): add the candidate that increases the criterion most,
then remove the design point whose removal hurts least; stop when the point removed is the one
just added.  When that simple exchange stalls, an *excursion* adds ``k`` points then removes
``k`` (k = 2 .. ``max_excursion``), kept only if it improves the design.  For the D criterion
(and O1) the updates are rank-r on the block factors of :mod:`gough_pin.design.information`,
:math:`\log\det(M \pm F^TF) = \log\det M + \log\det(I_r \pm FM^{-1}F^T)` with Woodbury's
inverse; the block-diagonal per-leg fast path makes them rank-one per leg:

.. math::  \log\det(M_i + g g^T) = \log\det M_i + \log(1 + g^T M_i^{-1} g), \qquad
           (M_i + g g^T)^{-1} = M_i^{-1} - \frac{M_i^{-1} g g^T M_i^{-1}}{1 + g^T M_i^{-1} g},

and likewise for removal with the sign of :math:`g g^T` flipped; no determinant is recomputed.

DETMAX stops when the best addition is also the worst point, which is not the same as no
single swap improving the design.  ``polish=True`` finishes with Fedorov exchanges: for every
design point :math:`j` and candidate :math:`k` at once,

.. math::  \frac{\det(M_i + g_k g_k^T - g_j g_j^T)}{\det M_i}
           = (1 + a_k)(1 - a_j) + c_{jk}^2, \quad a = g^T M_i^{-1} g,\;
           c_{jk} = g_j^T M_i^{-1} g_k,

applying the best swap until none gains more than 1e-10 in log det (a 1-exchange optimum); on
general block factors the same ratio is :math:`\det(I_{2r} + SUM^{-1}U^T)`, :math:`U = [F_k;
F_j]`, :math:`S = \mathrm{diag}(I, -I)`.
Other criteria (A, E, O1-O4) evaluate every trial information matrix (batched ``eigvalsh``).

**A prior** (Bayesian D, :mod:`gough_pin.design.bayesian`): ``prior_information`` :math:`P`
is a fixed matrix added to every design's information, so the criterion is that of
:math:`M + P` (D: :math:`\log\det(\sum_{k \in design} F_k^TF_k + P)`, the log det of the MAP
posterior precision).  The updates above only need :math:`(M + P)^{-1}`, so they are
unchanged; with :math:`P \succ 0` the empty design is invertible and :func:`greedy_design`
builds a start by N best additions.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from gough_pin.design.criteria import check_criterion, get_criterion
from gough_pin.design.information import BlockFactorSet, log_det
from gough_pin.errors import DesignError
from gough_pin.kinematics.geometry import PARAMETERS_PER_LEG
from gough_pin.pose import FloatArray


@dataclass(frozen=True)
class ExactDesign:
    """An N-pose design as candidate indices (repeats possible), with its search history.

    Attributes:
        indices: ``(N,)`` candidate indices, sorted.
        criterion: criterion that was maximized.
        value: its final value.
        log_det: :math:`\\log\\det M` (unnormalized, :math:`M = \\sum_{k \\in design} J_k^TJ_k`,
            plus the prior information :math:`P` when DETMAX was given one).
        iterations: exchanges (add + remove) performed.
        history: log det after each exchange, starting with the initial design.
    """

    indices: np.ndarray
    criterion: str
    value: float
    log_det: float
    iterations: int
    history: list[float] = field(default_factory=list)

    def __repr__(self) -> str:
        return (f"ExactDesign({self.indices.size} poses, {self.criterion} = {self.value:.6g}, "
                f"log det {self.log_det:.4f}, {self.iterations} exchanges)")


def round_weights(weights: FloatArray, n: int, allow_repeats: bool = True,
                  threshold: float = 1e-6) -> np.ndarray:
    """Candidate indices ``(n,)`` from approximate weights: Pukelsheim's efficient rounding
    when repeats are allowed and the support is smaller than ``n``; otherwise (no repeats, or
    a support of at least ``n``) simply the ``n`` largest weights (top-N truncation, which is
    what efficient rounding reduces to without repeats)."""
    support = np.flatnonzero(weights > threshold * weights.max())
    if not allow_repeats or support.size >= n:
        order = np.argsort(weights)[::-1]
        if not allow_repeats and np.count_nonzero(weights >= 0) < n:
            raise DesignError(f"{n} distinct poses requested but only {weights.size} candidates")
        return np.sort(order[:n])
    w = weights[support]
    counts = np.ceil((n - support.size / 2) * w).astype(int)
    while counts.sum() < n:
        counts[np.argmin(counts / w)] += 1
    while counts.sum() > n:
        counts[np.argmax((counts - 1) / w)] -= 1
    return np.sort(np.repeat(support, counts))


def _check_start(candidates: BlockFactorSet, start: np.ndarray, allow_repeats: bool,
                 prior_information: FloatArray | None = None) -> None:
    no_prior = prior_information is None
    if no_prior and candidates.block_diagonal and start.size < PARAMETERS_PER_LEG:
        raise DesignError(f"a design needs at least {PARAMETERS_PER_LEG} poses (each leg has "
                          f"{PARAMETERS_PER_LEG} parameters); {start.size} requested")
    if not allow_repeats and np.unique(start).size != start.size:
        raise DesignError("the starting design repeats a candidate but repeats are forbidden")
    if not allow_repeats and start.size > candidates.size:
        raise DesignError(f"{start.size} distinct poses requested from {candidates.size} "
                          "candidates")


def _value(candidates: BlockFactorSet, information: FloatArray, n_poses: int, criterion: str
           ) -> FloatArray:
    """Criterion of (batched) information matrices, through the registry."""
    return get_criterion(criterion).values(candidates.eigenvalues(information), n_poses)


def detmax(
    candidates: BlockFactorSet,
    start: np.ndarray,
    criterion: str = "D",
    allow_repeats: bool = True,
    max_iterations: int = 10_000,
    max_excursion: int = 3,
    polish: bool = False,
    prior_information: FloatArray | None = None,
) -> ExactDesign:
    """Refine an N-point design ``start`` (candidate indices) by DETMAX (module docstring);
    ``polish`` adds the Fedorov-exchange finish (D and O1 only).  ``prior_information``
    :math:`P` (the shape of ``candidates.information_of``, e.g. ``(p, p)``) is added to every
    design's information: the criterion is then that of :math:`M + P` (Bayesian D)."""
    criterion = check_criterion(criterion)
    design = np.array(start, dtype=int)
    prior = _checked_prior(candidates, prior_information)
    _check_start(candidates, design, allow_repeats, prior)
    if get_criterion(criterion).rank_updates:
        return _detmax_rank_one(candidates, design, criterion, allow_repeats, max_iterations,
                                max_excursion, polish, prior)
    return _detmax_generic(candidates, design, criterion, allow_repeats, max_iterations,
                           max_excursion, prior)


def _checked_prior(candidates: BlockFactorSet, prior_information: FloatArray | None
                   ) -> FloatArray | None:
    """The prior information as a float array of the information's shape, or ``None``."""
    if prior_information is None:
        return None
    prior = np.asarray(prior_information, dtype=float)
    shape = candidates.information_of(np.zeros(0, dtype=int)).shape
    if prior.shape != shape or not np.all(np.isfinite(prior)):
        raise DesignError(f"the prior information must be a finite matrix of shape {shape} "
                          f"(the candidates' information), got shape {prior.shape}")
    return prior


def greedy_design(candidates: BlockFactorSet, n: int, prior_information: FloatArray,
                  allow_repeats: bool = False) -> np.ndarray:
    """A start for :func:`detmax` when a positive definite prior :math:`P` makes the empty
    design invertible: ``n`` candidates added one at a time from :math:`P`, each the largest
    log det gain (DETMAX's addition step, rank-r updates); sorted indices ``(n,)``."""
    prior = _checked_prior(candidates, prior_information)
    if prior is None or not np.isfinite(log_det(prior)):
        raise DesignError("a greedy start needs a positive definite prior information matrix "
                          "(without one, start DETMAX from a rounded relaxation or at random)")
    if not allow_repeats and n > candidates.size:
        raise DesignError(f"{n} distinct poses requested from {candidates.size} candidates")
    state = _RankOneState(candidates, np.zeros(0, dtype=int), prior)
    for _ in range(n):
        state.update(_best_addition(state, allow_repeats), +1.0)
    return np.sort(np.array(state.design, dtype=int))


#: Recompute the inverse and log det once the rank updates since the last computation have
#: changed log det by this much in total (a factor 1e4 in the determinant).
REFRESH_LOG_DET = float(np.log(1e4))


class _RankOneState:
    r"""Design, information inverse and log det, updated by the determinant lemma.

    An update of leverage :math:`\lambda` (an eigenvalue of :math:`FM^{-1}F^T`) multiplies
    the relative error of the inverse by up to :math:`1/(1 - \lambda)` (removal) or
    :math:`1 + \lambda` (addition), i.e. at most by :math:`e^{|\Delta \log\det|}`.  With a
    prior (Bayesian D) every point of a small design can carry a direction the prior barely
    knows (:math:`\lambda` near 1) and in/out cycles grew the error tenfold each; without
    one, random starts on the telescope's joint information drifted too (and ended up to 70
    in log det below where they end now).  So once the updates have moved log det by
    :data:`REFRESH_LOG_DET` in total, the inverse is recomputed."""

    def __init__(self, candidates: BlockFactorSet, design: np.ndarray,
                 prior: FloatArray | None = None) -> None:
        self.candidates = candidates
        self.design = list(design)
        self.prior = prior
        self.refresh()
        if not np.isfinite(self.log_det):
            what = "every leg" if candidates.block_diagonal else "the parameters"
            raise DesignError(f"the starting design is singular: it cannot identify {what} "
                              "(start from more varied poses)")

    def information(self) -> FloatArray:
        """The design's information, plus the prior's."""
        information = self.candidates.information_of(np.array(self.design, dtype=int))
        return information if self.prior is None else information + self.prior

    def refresh(self) -> None:
        """Inverse and log det computed afresh."""
        information = self.information()
        self.log_det = log_det(information)
        self.moved = 0.0
        if np.isfinite(self.log_det):
            self.inverse = np.linalg.inv(information)

    def add_gains(self) -> FloatArray:
        """``(K,)`` log det increase of adding each candidate."""
        return self.candidates.rank_gains(self.inverse)

    def remove_losses(self) -> FloatArray:
        """``(len(design),)`` log det change of removing each design point (<= 0)."""
        return self.candidates.rank_gains(self.inverse, np.array(self.design), -1.0)

    def update(self, index: int, sign: float) -> None:
        self.inverse, change = self.candidates.rank_update(self.inverse, index, sign)
        self.log_det += change
        self.moved += abs(change)
        if sign > 0:
            self.design.append(index)
        else:
            self.design.remove(index)
        if self.moved > REFRESH_LOG_DET:
            self.refresh()

    def restore(self, design: list[int], inverse: FloatArray, value: float, moved: float
                ) -> None:
        """Back to a saved state (a failed excursion)."""
        self.design, self.inverse, self.log_det, self.moved = design, inverse, value, moved


def _tolerance(value: float) -> float:
    """The smallest log det gain DETMAX counts as one (relative: above the round-off of
    the rank updates between two recomputations)."""
    return 1e-10 * max(1.0, abs(value))


def _best_addition(state: _RankOneState, allow_repeats: bool) -> int:
    gains = state.add_gains()
    if not allow_repeats and state.design:
        gains[np.array(state.design)] = -np.inf
    return int(np.argmax(gains))


def _worst_point(state: _RankOneState) -> int:
    losses = state.remove_losses()
    return int(state.design[int(np.argmax(losses))])


def _fedorov_polish(state: _RankOneState, allow_repeats: bool, max_swaps: int = 10_000
                    ) -> int:
    """Best-improvement single swaps until none gains > 1e-10; returns the swap count."""
    swaps = 0
    for swaps in range(max_swaps):  # noqa: B007 (returned)
        design = np.array(state.design)
        gain = state.candidates.swap_gains(state.inverse, design)
        gain[np.arange(design.size), design] = -np.inf
        if not allow_repeats:
            gain[:, design] = -np.inf
        j, k = np.unravel_index(int(np.argmax(gain)), gain.shape)
        if gain[j, k] <= 1e-10:
            break
        state.update(int(k), +1.0)
        state.update(int(design[j]), -1.0)
    return swaps


def _detmax_rank_one(candidates: BlockFactorSet, design: np.ndarray, criterion: str,
                     allow_repeats: bool, max_iterations: int, max_excursion: int,
                     polish: bool = False, prior: FloatArray | None = None) -> ExactDesign:
    state = _RankOneState(candidates, design, prior)
    history = [state.log_det]
    iterations = 0
    while iterations < max_iterations:
        start_value = state.log_det
        added = _best_addition(state, allow_repeats)
        state.update(added, +1.0)
        removed = _worst_point(state)
        state.update(removed, -1.0)
        iterations += 1
        if removed != added and state.log_det > start_value + _tolerance(start_value):
            history.append(state.log_det)
            continue
        # simple exchange stalled (the point added removed again, or swapped for a twin that
        # carries the same information): try excursions of growing size, kept only for a
        # gain above round-off (an absolute 1e-10 let the telescope's symmetric corners cycle
        # to the 10 000-iteration cap on gains of rank-update round-off)
        improved = False
        for size in range(2, max_excursion + 1):
            before, saved_design = state.log_det, list(state.design)
            saved_inverse, saved_moved = state.inverse.copy(), state.moved
            for _ in range(size):
                state.update(_best_addition(state, allow_repeats), +1.0)
            for _ in range(size):
                state.update(_worst_point(state), -1.0)
            if state.log_det > before + _tolerance(before):
                improved = True
                history.append(state.log_det)
                break
            state.restore(saved_design, saved_inverse, before, saved_moved)
        if not improved:
            break
    if polish:
        swaps = _fedorov_polish(state, allow_repeats)
        iterations += swaps
        if swaps:
            history.append(state.log_det)
    # one fresh computation guards against drift of the rank-one updates
    indices = np.sort(np.array(state.design))
    information = candidates.information_of(indices)
    if prior is not None:
        information = information + prior
    final = log_det(information)
    value = final if criterion == "D" else float(
        _value(candidates, information, indices.size, criterion))
    return ExactDesign(indices=indices, criterion=criterion, value=float(value), log_det=final,
                       iterations=iterations, history=history)


def _detmax_generic(candidates: BlockFactorSet, design: np.ndarray, criterion: str,
                    allow_repeats: bool, max_iterations: int, max_excursion: int,
                    prior: FloatArray | None = None) -> ExactDesign:
    outer = candidates.outer_products()  # (K, *M.shape)
    design_list = list(design)
    information = outer[design].sum(axis=0) + (0.0 if prior is None else prior)

    def values(matrices: FloatArray, n: int) -> FloatArray:
        return _value(candidates, matrices, n, criterion)

    def best_add() -> int:
        trial = values(information[None] + outer, len(design_list) + 1)
        if not allow_repeats:
            trial[np.array(design_list)] = -np.inf
        return int(np.argmax(trial))

    def worst_point() -> int:
        trial = information[None] - outer[np.array(design_list)]
        return int(design_list[int(np.argmax(values(trial, len(design_list) - 1)))])

    history = [log_det(information)]
    iterations = 0
    current = float(values(information[None], len(design_list))[0])
    while iterations < max_iterations:
        added = best_add()
        design_list.append(added)
        information = information + outer[added]
        removed = worst_point()
        design_list.remove(removed)
        information = information - outer[removed]
        iterations += 1
        new_value = float(values(information[None], len(design_list))[0])
        if removed != added and new_value > current + 1e-14 * max(1.0, abs(current)):
            current = new_value
            history.append(log_det(information))
            continue
        if removed != added:  # cycling without improvement
            break
        improved = False
        for size in range(2, max_excursion + 1):
            saved_design, saved_information = list(design_list), information.copy()
            for _ in range(size):
                k = best_add()
                design_list.append(k)
                information = information + outer[k]
            for _ in range(size):
                k = worst_point()
                design_list.remove(k)
                information = information - outer[k]
            new_value = float(values(information[None], len(design_list))[0])
            if new_value > current + 1e-14 * max(1.0, abs(current)):
                current, improved = new_value, True
                history.append(log_det(information))
                break
            design_list, information = saved_design, saved_information
        if not improved:
            break
    indices = np.sort(np.array(design_list))
    final_information = candidates.information_of(indices) + (0.0 if prior is None else prior)
    return ExactDesign(
        indices=indices, criterion=criterion,
        value=float(values(final_information[None], indices.size)[0]),
        log_det=log_det(final_information), iterations=iterations, history=history)


def detmax_recomputed(candidates: BlockFactorSet, start: np.ndarray, allow_repeats: bool = True,
                      max_iterations: int = 10_000) -> ExactDesign:
    """Simple-exchange DETMAX that recomputes every trial determinant (benchmark baseline)."""
    outer = candidates.outer_products()
    design = list(np.array(start, dtype=int))
    _check_start(candidates, np.array(design), allow_repeats)
    information = outer[design].sum(axis=0)
    history = [log_det(information)]
    iterations = 0
    while iterations < max_iterations:
        trial = np.linalg.slogdet(information[None] + outer)[1].reshape(outer.shape[0], -1
                                                                         ).sum(axis=1)
        if not allow_repeats:
            trial[np.array(design)] = -np.inf
        added = int(np.argmax(trial))
        design.append(added)
        information = information + outer[added]
        removal = np.linalg.slogdet(information[None] - outer[np.array(design)])
        count = len(design)
        values = np.where((removal[0].reshape(count, -1) > 0).all(axis=1),
                          removal[1].reshape(count, -1).sum(axis=1), -np.inf)
        removed = int(design[int(np.argmax(values))])
        design.remove(removed)
        information = information - outer[removed]
        iterations += 1
        history.append(log_det(information))
        if removed == added:
            break
    indices = np.sort(np.array(design))
    final = log_det(candidates.information_of(indices))
    return ExactDesign(indices=indices, criterion="D", value=final, log_det=final,
                       iterations=iterations, history=history)
