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
        log_det: :math:`\\log\\det M` (unnormalized, :math:`M = \\sum_{k \\in design} J_k^TJ_k`).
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


def _check_start(candidates: BlockFactorSet, start: np.ndarray, allow_repeats: bool) -> None:
    if candidates.block_diagonal and start.size < PARAMETERS_PER_LEG:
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
) -> ExactDesign:
    """Refine an N-point design ``start`` (candidate indices) by DETMAX (module docstring);
    ``polish`` adds the Fedorov-exchange finish (D and O1 only)."""
    criterion = check_criterion(criterion)
    design = np.array(start, dtype=int)
    _check_start(candidates, design, allow_repeats)
    if get_criterion(criterion).rank_updates:
        return _detmax_rank_one(candidates, design, criterion, allow_repeats, max_iterations,
                                max_excursion, polish)
    return _detmax_generic(candidates, design, criterion, allow_repeats, max_iterations,
                           max_excursion)


class _RankOneState:
    """Design, information inverse and log det, updated by the determinant lemma."""

    def __init__(self, candidates: BlockFactorSet, design: np.ndarray) -> None:
        self.candidates = candidates
        self.design = list(design)
        information = candidates.information_of(design)
        self.log_det = log_det(information)
        if not np.isfinite(self.log_det):
            what = "every leg" if candidates.block_diagonal else "the parameters"
            raise DesignError(f"the starting design is singular: it cannot identify {what} "
                              "(start from more varied poses)")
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
        if sign > 0:
            self.design.append(index)
        else:
            self.design.remove(index)


def _best_addition(state: _RankOneState, allow_repeats: bool) -> int:
    gains = state.add_gains()
    if not allow_repeats:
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
                     polish: bool = False) -> ExactDesign:
    state = _RankOneState(candidates, design)
    history = [state.log_det]
    iterations = 0
    while iterations < max_iterations:
        added = _best_addition(state, allow_repeats)
        state.update(added, +1.0)
        removed = _worst_point(state)
        state.update(removed, -1.0)
        iterations += 1
        if removed != added:
            history.append(state.log_det)
            continue
        # simple exchange stalled: try excursions of growing size
        improved = False
        for size in range(2, max_excursion + 1):
            before, saved_design = state.log_det, list(state.design)
            saved_inverse = state.inverse.copy()
            for _ in range(size):
                state.update(_best_addition(state, allow_repeats), +1.0)
            for _ in range(size):
                state.update(_worst_point(state), -1.0)
            if state.log_det > before + 1e-10:
                improved = True
                history.append(state.log_det)
                break
            state.design, state.inverse, state.log_det = saved_design, saved_inverse, before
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
    final = log_det(information)
    value = final if criterion == "D" else float(
        _value(candidates, information, indices.size, criterion))
    return ExactDesign(indices=indices, criterion=criterion, value=float(value), log_det=final,
                       iterations=iterations, history=history)


def _detmax_generic(candidates: BlockFactorSet, design: np.ndarray, criterion: str,
                    allow_repeats: bool, max_iterations: int, max_excursion: int
                    ) -> ExactDesign:
    outer = candidates.outer_products()  # (K, *M.shape)
    design_list = list(design)
    information = outer[design].sum(axis=0)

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
    final_information = candidates.information_of(indices)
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
