r"""Convex relaxation of the pose choice, solved with cvxpy.

Approximate design weights :math:`w \ge 0`, :math:`\sum_k w_k = 1` on the candidates, with
the block-diagonal information :math:`M_i(w)` of :mod:`gough_pin.design.information`:

* D: maximize :math:`\sum_i \log\det M_i(w)` (six 7 x 7 log-dets instead of one 42 x 42);
* A: minimize :math:`\sum_i \mathrm{tr}(M_i^{-1}) = \sum_i` ``matrix_frac(I, M_i)``;
* E: maximize :math:`\min_i \lambda_{\min}(M_i)`.

Each :math:`M_i` is one affine expression ``A_i @ w`` reshaped (a Python sum of K terms makes
compilation explode).  Clarabel by default, SCS as fallback; failure raises
:class:`~gough_pin.errors.SolverError`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import cvxpy as cp
import numpy as np

from gough_pin.design.information import CandidateSet, log_det
from gough_pin.errors import DesignError, SolverError
from gough_pin.kinematics.geometry import N_LEGS
from gough_pin.pose import FloatArray

CRITERIA = ("D", "A", "E")


@dataclass(frozen=True)
class ApproximateDesign:
    """Optimal weights on the candidates.

    Attributes:
        weights: ``(K,)`` non-negative, summing to one.
        criterion: ``"D"``, ``"A"`` or ``"E"``.
        log_det: :math:`\\log\\det M(w)` of the weights.
        solver: which solver produced them.
        seconds: wall time of the solve.
        iterations: solver iterations, where known.
    """

    weights: FloatArray
    criterion: str
    log_det: float
    solver: str
    seconds: float
    iterations: int = 0

    def support(self, threshold: float = 1e-6) -> np.ndarray:
        """Indices of candidates whose weight exceeds ``threshold`` times the largest."""
        return np.flatnonzero(self.weights > threshold * self.weights.max())

    def __repr__(self) -> str:
        return (f"ApproximateDesign({self.criterion}, {self.weights.size} candidates, support "
                f"{self.support().size}, log det {self.log_det:.6f}, {self.solver}, "
                f"{self.seconds:.3f} s)")


def whitening_transform(candidates: CandidateSet) -> FloatArray:
    r"""Per-leg :math:`T_i = M_i(u)^{-1/2}` ``(6, 7, 7)`` at the uniform design :math:`u`.

    cvxpy is handed whitened information :math:`N_i = T_i M_i T_i^T` (rows :math:`T_i g`), whose
    eigenvalues are near one; raw :math:`M_i` spans five decades and Clarabel then fails (A) or
    stops inaccurate (D at 500 candidates).  Each criterion is rewritten exactly in :math:`N_i`:
    :math:`\log\det M_i = \log\det N_i + c`,
    :math:`\mathrm{tr}\,M_i^{-1} = \mathrm{tr}(T_i^T N_i^{-1} T_i)` (``matrix_frac(T_i, N_i)``),
    :math:`\lambda_{\min}(M_i) \ge t \iff N_i - t\,T_iT_i^T \succeq 0`.
    """
    uniform = np.einsum("k,kia,kib->iab", np.full(candidates.size, 1.0 / candidates.size),
                        candidates.rows, candidates.rows)
    eigenvalues, vectors = np.linalg.eigh(uniform)
    if eigenvalues.min() <= 0:
        raise DesignError("the candidates cannot identify every leg: even all of them together "
                          "give a singular information matrix")
    return np.einsum("iab,ib,icb->iac", vectors, eigenvalues**-0.5, vectors)


def solve_relaxation(
    candidates: CandidateSet,
    criterion: str = "D",
    solver: str | None = None,
    verbose: bool = False,
) -> ApproximateDesign:
    """Solve the relaxation with cvxpy (Clarabel, falling back to SCS)."""
    criterion = criterion.upper()
    if criterion not in CRITERIA:
        raise DesignError(f"convex criterion must be one of {CRITERIA}, got {criterion!r}")
    if candidates.size == 0:
        raise DesignError("the candidate set is empty")
    transform = whitening_transform(candidates)
    rows = np.einsum("iab,kib->kia", transform, candidates.rows)
    w = cp.Variable(candidates.size, nonneg=True)
    blocks = []
    for leg in range(N_LEGS):
        outer = np.einsum("ka,kb->abk", rows[:, leg], rows[:, leg]).reshape(49, -1)
        matrix = cp.reshape(outer @ w, (7, 7), order="C")
        blocks.append((matrix + matrix.T) / 2)
    constraints = [cp.sum(w) == 1]
    if criterion == "D":
        problem = cp.Problem(cp.Maximize(sum(cp.log_det(m) for m in blocks)), constraints)
    elif criterion == "A":
        # scale so that the uniform design's objective is about one
        scale = float(np.einsum("iab,iab->", transform, transform))
        factors = transform / np.sqrt(scale)
        problem = cp.Problem(
            cp.Minimize(sum(cp.matrix_frac(f, m) for f, m in zip(factors, blocks))), constraints)
    else:
        metric = np.einsum("iab,icb->iac", transform, transform)
        scale = float(np.linalg.eigvalsh(metric).max())
        t = cp.Variable()
        constraints += [m - t * (g / scale) >> 0 for m, g in zip(blocks, metric)]
        problem = cp.Problem(cp.Maximize(t), constraints)
    order = [solver] if solver else ["CLARABEL", "SCS"]
    failures = []
    for name in order:
        start = time.perf_counter()
        try:
            problem.solve(solver=name, verbose=verbose)
        except (cp.error.SolverError, cp.error.DCPError, ValueError) as exc:
            failures.append(f"{name}: {exc}")
            continue
        seconds = time.perf_counter() - start
        if problem.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) and w.value is not None:
            weights = np.clip(np.asarray(w.value, dtype=float), 0.0, None)
            weights /= weights.sum()
            stats = problem.solver_stats
            return ApproximateDesign(
                weights=weights,
                criterion=criterion,
                log_det=log_det(candidates.information(weights)),
                solver=f"cvxpy/{name}" + ("" if problem.status == cp.OPTIMAL else " (inaccurate)"),
                seconds=seconds,
                iterations=int(getattr(stats, "num_iters", 0) or 0),
            )
        failures.append(f"{name}: status {problem.status}")
    raise SolverError(
        f"cvxpy could not solve the {criterion}-optimal relaxation on {candidates.size} "
        f"candidates ({'; '.join(failures)}); for large candidate sets use the dedicated "
        "solver (method 'fast')")
