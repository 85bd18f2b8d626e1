r"""Optimality certificates from the Kiefer-Wolfowitz equivalence theorem.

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

from dataclasses import asdict, dataclass

import numpy as np

from gough_pin.design.approximate import solve_d_optimal_fast
from gough_pin.design.information import CandidateSet, d_efficiency, log_det, normalized_log_det
from gough_pin.geometry import N_PARAMETERS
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

    def continuous_summary(self) -> str:
        """One line on the continuous workspace: the proven bound (with ``>=``) when there is
        one, the local search's value as an estimate (never with ``>=``) otherwise."""
        found = (f"max variance found {self.continuous_max_variance:.4g} (42 at the optimum)"
                 if np.isfinite(self.continuous_max_variance) else "")
        if self.continuous_bound_proven:
            return (f"over the continuous workspace: max variance <= "
                    f"{self.continuous_variance_bound:.4g} (proven, interval branch-and-bound"
                    f"{'' if self.continuous_gap_closed else ', budget out: loose'}), "
                    f"plan D-efficiency >= {self.continuous_efficiency_bound:.4g} (proven); "
                    + found)
        return (f"over the continuous workspace: {found} by a local search, plan D-efficiency "
                f"estimate {self.continuous_efficiency_estimate:.4f} (an estimate, not a "
                "bound: plan --prove-bound SECONDS proves one)")


def variance_function(candidates: CandidateSet, weights: FloatArray) -> FloatArray:
    """:math:`d_k(w)` for every candidate."""
    return candidates.variances(np.linalg.inv(candidates.information(weights)))


def certify(candidates: CandidateSet, poses_information: FloatArray,
            weights: FloatArray | None = None) -> Certificate:
    """Certificate of a plan whose per-leg Jacobian blocks are ``poses_information (6, N, 7)``,
    against D-optimal weights (computed with the dedicated solver if not given)."""
    if weights is None:
        weights = solve_d_optimal_fast(candidates).weights
    max_variance = float(variance_function(candidates, weights).max())
    bound = N_PARAMETERS / max_variance
    relaxation = log_det(candidates.information(weights))
    n = poses_information.shape[1]
    information = np.einsum("ina,inb->iab", poses_information, poses_information)
    exact = normalized_log_det(information, n)
    efficiency = d_efficiency(exact, relaxation)
    return Certificate(max_variance=max_variance, efficiency_bound=bound,
                       relaxation_log_det=relaxation, exact_log_det=exact,
                       exact_efficiency=efficiency, exact_efficiency_bound=efficiency * bound)
