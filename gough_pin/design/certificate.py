r"""Optimality certificates from the Kiefer-Wolfowitz equivalence theorem.

Every plan path (per-leg, joint, device) builds its certificate with the one function
:func:`assemble_certificate`, on the block-factor representation of
:mod:`gough_pin.design.information` (:math:`p` is the number of parameters it carries: 42 for
the hexapod, the gauge-free unknowns for a device).

For an approximate design :math:`w` with information :math:`M(w)`, the variance function
:math:`d_k(w) = \mathrm{tr}(M^{-1} J_k^TJ_k)` satisfies :math:`\max_k d_k \ge p` (p = 42), with
equality only at the D-optimum :math:`w^*`, and

.. math::  \mathrm{eff}_D(w) = \left(\frac{\det M(w)}{\det M(w^*)}\right)^{1/p}
           \ge \frac{p}{\max_k d_k(w)} .

An exact design of N poses with information :math:`M_N` has D-efficiency relative to the
relaxation :math:`\exp\{(\log\det(M_N/N) - \log\det M(w))/p\}`; multiplied by the bound above it
is a lower bound on its efficiency against the best approximate (hence any exact) design on the
candidate set.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np

from gough_pin.design.approximate import solve_d_optimal_fast
from gough_pin.design.information import (
    BlockFactorSet,
    CandidateSet,
    d_efficiency,
    log_det,
    normalized_log_det,
)
from gough_pin.pose import FloatArray


@dataclass(frozen=True)
class Certificate:
    r"""How close to D-optimal a plan is, over its candidate set.

    Attributes:
        max_variance: :math:`\max_k d_k(w)` of the relaxation's weights.
        efficiency_bound: :math:`p / \max_k d_k`: the relaxation is at least this efficient.
        relaxation_log_det: :math:`\log\det M(w)`.
        exact_log_det: :math:`\log\det(M_N/N)` of the plan.
        exact_efficiency: the plan's D-efficiency relative to the relaxation.
        exact_efficiency_bound: lower bound on the plan's D-efficiency against the optimum.
        continuous_max_variance: the largest :math:`d(X, w)` a local search found over the
            continuous workspace (:mod:`gough_pin.design.continuous_certificate`): a lower
            estimate of the maximum, NaN when not computed.
        continuous_efficiency_estimate: ``exact_efficiency * p / continuous_max_variance``:
            an *estimate* (an upper one) of the plan's D-efficiency bound against every design
            on the workspace, not a bound.
        continuous_variance_bound: :math:`U \ge \max_X d(X, w)`, proven by interval
            branch-and-bound (:mod:`gough_pin.design.proven_bound`), NaN when not computed.
        continuous_efficiency_bound: ``exact_efficiency * p / continuous_variance_bound``: a
            proven lower bound on the plan's D-efficiency against every design on the
            workspace (NaN when not proven).
        continuous_bound_proven: whether ``continuous_variance_bound`` was computed.
        continuous_gap_closed: whether the branch-and-bound closed its gap to the tolerance
            (else the budget ran out: the bound is proven but looser).
    """

    max_variance: float
    efficiency_bound: float
    relaxation_log_det: float
    exact_log_det: float
    exact_efficiency: float
    exact_efficiency_bound: float
    continuous_max_variance: float = float("nan")
    continuous_efficiency_estimate: float = float("nan")
    continuous_variance_bound: float = float("nan")
    continuous_efficiency_bound: float = float("nan")
    continuous_bound_proven: bool = False
    continuous_gap_closed: bool = False

    def as_dict(self) -> dict[str, float | bool]:
        return {key: value if isinstance(value, bool) else float(value)
                for key, value in asdict(self).items()}

    def continuous_summary(self, parameters: int = 42, provable: bool = True) -> str:
        """One line on the continuous workspace: the proven bound (with ``>=``) when there is
        one, the local search's value as an estimate (never with ``>=``) otherwise.
        ``parameters``: the unknowns p (the maximum variance at the optimum; a device's
        gauge-free unknowns); ``provable``: whether ``plan --prove-bound`` can prove one (not
        for a measuring device's information)."""
        found = (f"max variance found {self.continuous_max_variance:.4g} ({parameters} at the "
                 "optimum)"
                 if np.isfinite(self.continuous_max_variance) else "")
        if self.continuous_bound_proven:
            return (f"over the continuous workspace: max variance <= "
                    f"{self.continuous_variance_bound:.4g} (proven, interval branch-and-bound"
                    f"{'' if self.continuous_gap_closed else ', budget out: loose'}), "
                    f"plan D-efficiency >= {self.continuous_efficiency_bound:.4g} (proven); "
                    + found)
        return (f"over the continuous workspace: {found} by a local search, plan D-efficiency "
                f"estimate {self.continuous_efficiency_estimate:.4f} (an estimate, not a "
                + ("bound: plan --prove-bound SECONDS proves one)" if provable else
                   "bound; no proven bound for a measuring device's information)"))


def variance_function(candidates: BlockFactorSet, weights: FloatArray) -> FloatArray:
    """:math:`d_k(w)` for every candidate."""
    return candidates.variances(np.linalg.inv(candidates.information(weights)))


def assemble_certificate(candidates: BlockFactorSet, weights: FloatArray, indices: np.ndarray,
                         continuous_max_variance: float | None = None,
                         continuous_efficiency: float | None = None) -> Certificate:
    r"""The certificate of the exact design ``indices`` (candidate indices, repeats counted)
    against the relaxation ``weights`` on ``candidates`` (module docstring).

    ``continuous_max_variance``: :math:`\max_X d(X, w)` found over the continuous workspace
    (:mod:`gough_pin.design.continuous_certificate`), if searched by a local search; the
    relaxation's efficiency over the workspace is then estimated by ``continuous_efficiency``
    (by default :math:`p / \max_X d`) and the plan's by that times its efficiency against the
    relaxation: ``continuous_efficiency_estimate``, an estimate.  A proven bound is added by
    :func:`gough_pin.design.continuous_certificate.with_proven_bound`.
    """
    p = candidates.parameters
    information = candidates.information(weights)
    max_variance = float(candidates.variances(np.linalg.inv(information)).max())
    relaxation = log_det(information)
    indices = np.asarray(indices, dtype=int)
    exact = normalized_log_det(candidates.information_of(indices), indices.size)
    efficiency = d_efficiency(exact, relaxation, p)
    continuous, continuous_estimate = float("nan"), float("nan")
    if continuous_max_variance is not None:  # a local search: an estimate, not a bound
        continuous = float(continuous_max_variance)
        continuous_estimate = efficiency * (
            p / continuous if continuous_efficiency is None else float(continuous_efficiency))
    return Certificate(max_variance=max_variance, efficiency_bound=p / max_variance,
                       relaxation_log_det=relaxation, exact_log_det=exact,
                       exact_efficiency=efficiency,
                       exact_efficiency_bound=efficiency * p / max_variance,
                       continuous_max_variance=continuous,
                       continuous_efficiency_estimate=continuous_estimate)


def certify(candidates: CandidateSet, poses_information: FloatArray,
            weights: FloatArray | None = None) -> Certificate:
    """Certificate of a plan whose per-leg Jacobian blocks are ``poses_information (6, N, 7)``,
    against D-optimal weights (computed with the dedicated solver if not given): the plan's
    rows join the candidates with zero weight and :func:`assemble_certificate` does the rest."""
    if weights is None:
        weights = solve_d_optimal_fast(candidates).weights
    plan_rows = poses_information.transpose(1, 0, 2)
    n = plan_rows.shape[0]
    both = CandidateSet(poses=np.zeros((candidates.size + n, 6)),
                        rows=np.concatenate([candidates.rows, plan_rows]))
    certificate = assemble_certificate(both, np.concatenate([weights, np.zeros(n)]),
                                       np.arange(candidates.size, candidates.size + n))
    # the plan's own rows are not candidates: the relaxation's bound is over the candidates
    max_variance = float(variance_function(candidates, weights).max())
    p = candidates.parameters
    return replace(certificate, max_variance=max_variance, efficiency_bound=p / max_variance,
                   exact_efficiency_bound=certificate.exact_efficiency * p / max_variance)
