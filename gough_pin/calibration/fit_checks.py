r"""One validation for every fit: goodness of fit, outliers by observation group, the prior.

Every fit of the package (the inverse method's pose fit, the forward method's device fits) is,
near its solution, the same whitened linear problem.  With the free unknowns :math:`z` (scaled,
gauge removed), observation groups :math:`g` (a pose: its six leg equations or its six pose
components; a tracker shot: one pose's target coordinates), whitened residuals
:math:`r_g = W_g (y_g - \hat y_g)` (:math:`W_g^TW_g = \Sigma_g^{-1}`), their Jacobian
:math:`J_g = \partial r_g/\partial z` at the **fitted** point, and the prior as :math:`q`
pseudo-observations :math:`r_P = P (\theta - \theta_0)` (:math:`P^TP` the prior precision),
the fit minimises :math:`\sum_g w_g\lVert r_g\rVert^2 + \lVert r_P\rVert^2` and

.. math::  N = \sum_g w_g J_g^TJ_g + P^TP, \qquad
           H = \begin{bmatrix} J \\ P\end{bmatrix} N^{+} \begin{bmatrix} J \\ P\end{bmatrix}^T

is the hat matrix of the augmented (data + prior) system, a projection of rank
:math:`p = \mathrm{rank}\,N` (the unknowns that the data or the prior determine).

**Goodness of fit** (the textbook form for a Bayesian linear model whose truth is drawn from
its prior): the residual of the augmented system is :math:`(I - H)e` with :math:`e \sim N(0,
I)`, so

.. math::  \chi^2 = \sum_g w_g r_g^Tr_g + (\theta - \theta_0)^T P^TP\,(\theta - \theta_0)
           \sim \chi^2_\nu, \qquad \nu = m + q - p
           = \big(m - \mathrm{tr}\,H_{dd}\big) + \big(q - \mathrm{tr}\,H_{PP}\big),

:math:`m` the data rows used.  :math:`p_{\mathrm{eff}} = \mathrm{tr}\,H_{dd} =
\mathrm{tr}\big(J N^{+}J^T\big)` is the effective number of parameters the data determine
(:math:`\le p`, strictly below it when the prior carries some weight), and
:math:`\mathrm{tr}\,H_{PP}` the part the prior determines.  Directions the data cannot see
at all but the prior pins (the forward method's gauge: moving the base frame against the
tracker) are unknowns too, with no data Jacobian, and the prior residual is taken at the point
of the gauge orbit nearest the drawing, as the full MAP would.  Both are evaluated with the
Jacobian at the fitted point.  Without a prior, :math:`q = 0` and :math:`\nu = m - p`.  A fit
with :math:`P(\chi^2_\nu \ge \chi^2) <` :data:`SIGNIFICANCE` is poor.  Unknowns whose estimate
moved more than :data:`PRIOR_SIGMAS` prior standard deviations from the drawing are named:
the drawing or the data is wrong.

**Which part is off** (the total test decides, the parts say why).  With :math:`M = I - H`
in blocks (data rows :math:`d`, prior rows :math:`P`), the residuals are :math:`r_d =
M_{dd}e_d + M_{dP}e_P` and :math:`r_P = M_{Pd}e_d + M_{PP}e_P`.  When the real data noise is
:math:`a` times the stated one and the real spread of the truth about the drawing :math:`c`
times the prior std (:math:`e_d \sim N(0, a^2I)`, :math:`e_P \sim N(0, c^2I)`),

.. math::  E\,\chi^2_d = a^2\lVert M_{dd}\rVert_F^2 + c^2\lVert M_{dP}\rVert_F^2, \qquad
           E\,\chi^2_P = a^2\lVert M_{Pd}\rVert_F^2 + c^2\lVert M_{PP}\rVert_F^2,

and at :math:`a = c = 1` (:math:`M^2 = M`) :math:`E\,\chi^2_d = m - \mathrm{tr}\,H_{dd}`,
:math:`E\,\chi^2_P = q - \mathrm{tr}\,H_{PP}`.  The two observed parts give
:math:`\hat a^2, \hat c^2` (this 2x2 system, non-negative least squares).  Each part is a
Gaussian quadratic form, :math:`\chi^2_d = r_d^Tr_d` with :math:`\mathrm{Cov}\,r_d = C_d =
a^2M_{dd}^2 + c^2M_{dP}M_{Pd}` (:math:`C_P` alike); its tails are those of a scaled
:math:`g\chi^2_h` with the same mean :math:`\mathrm{tr}\,C` and variance
:math:`2\,\mathrm{tr}\,C^2` (Satterthwaite, an approximation), evaluated with the *other*
part's scale at its estimate: the data part is tested at :math:`a = 1, c = \hat c`, the prior
part at :math:`a = \hat a, c = 1`.  A part whose tail in the direction the total went is below
:data:`SIGNIFICANCE` is the one off (the part with the smaller tail when neither is): the data
noisier or less noisy than stated, or the prior tighter or looser than the data show.

**Outliers, one group at a time** (Baarda's data snooping, generalised to groups).  The
residual covariance of a group in the fit is :math:`Q_{gg} = I - J_gN^{+}J_g^T` (leverage and
the correlation of the group's rows included) and

.. math::  T_g = r_g^T Q_{gg}^{+} r_g \sim \chi^2(\mathrm{rank}\,Q_{gg})

under :math:`H_0`; it is exactly the drop of :math:`\chi^2` when the group is removed and the
linear problem refitted.  A removed group is tested for re-admission by its prediction
statistic :math:`r_g^T (I + J_gN^{+}J_g^T)^{-1} r_g \sim \chi^2(k)`.  Groups are tested at the
Bonferroni level :data:`SIGNIFICANCE` / (number of groups).  The snooping starts from a robust
fit (iteratively reweighted least squares per group: Huber weights, then Tukey's biweight,
each on the leverage-corrected group size :math:`s_g = \lVert r_g\rVert /
\sqrt{\mathrm{tr}\,Q_{gg}}`), so that one gross error cannot mask another; then the worst
group above its critical value is removed and the problem refitted, a removed group that fits
again is re-admitted, until neither happens.

**Minimal detectable bias** (Baarda): with the noncentrality :math:`\lambda_0` at which the
group test of level :math:`\alpha` has power :math:`1-\beta` (:data:`POWER`), a bias
:math:`\nabla` on group :math:`g` is detected when :math:`\nabla^TW_g^TQ_{gg}W_g\nabla \ge
\lambda_0`.  Reported per group: the smallest detectable whitened bias along the worst
direction, :math:`\sqrt{\lambda_0 / \lambda_{\min}(Q_{gg})}` (noise standard deviations), and
per row (one reading, one coordinate) the smallest detectable error in its own unit.

**Redundancy** (Baarda's internal and external reliability): :math:`\lambda_{\min}(Q_{gg})`
is the smallest share of an error of group :math:`g` that stays in its own residual; below
:data:`REDUNDANCY_FLOOR` the group is *not redundant*: the fit absorbs the rest, an error many
times the noise passes every test, and it moves the estimates by up to
:math:`\sqrt{\lambda_0(1-\lambda_{\min})/\lambda_{\min}}` of their standard deviations
(reported, and warned of for an accepted fit).

**Placing the misfit.**  A group :math:`h` is *consistent* with the misfit when a bias on it
alone explains it in the linear model, :math:`\chi^2 - T_h` passing the test of the degrees of
freedom left, :math:`T_h` taken over every direction the data see at all (eigenvalue of
:math:`Q_{hh}` above :data:`ABSORBED`): a group with a direction the fit nearly absorbs can
explain a misfit by a huge error.  It is *verified* when the refit without it passes.  A
consistent group that is not verified is *untestable* when without it the fit loses rank or
fails (does not converge, or raises one of :data:`REFIT_FAILURES`; not the same as a group
below :data:`REDUNDANCY_FLOOR`, which is tested but weakly), or *unverified* when its refit
succeeds and still does not pass.

**Refusal**: after the snooping the fit must pass the global test and every group test;
otherwise the misfit of the whole data is placed: when one group is verified and no other is
consistent, it is removed and the fit accepted; when every consistent group is verified, the
fit is refused naming them (one of them is wrong, the data cannot say which); when a
consistent group is not verified, or none is consistent, the fit is refused saying that the
misfit *cannot be placed* (naming the groups that cannot be tested).  A group is never named
as the cause unless removing it is shown to leave a fit that passes.  An accepted fit with
removed groups is refused the same way when another group is consistent with the misfit the
removed one explains.  Without outlier rejection nothing is removed or placed: a fit that
passes the global test but has a group failing its outlier test is refused naming that group.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np
from scipy.linalg import LinAlgError, cho_factor, cho_solve
from scipy.optimize import brentq
from scipy.stats import chi2 as chi_square
from scipy.stats import ncx2

from gough_pin.errors import (
    GeometryError,
    IdentifiabilityError,
    IdentificationError,
    MeasurementError,
)
from gough_pin.pose import FloatArray

#: The one significance level: a fit whose chi-square p-value is below it is poor; the group
#: outlier tests share it among the groups (Bonferroni).
SIGNIFICANCE = 1e-3
#: Power of the group tests at the minimal detectable bias (beta = 0.2).
POWER = 0.8
#: Estimates that moved more than this many prior std from the drawing are named.
PRIOR_SIGMAS = 3.0
#: At most this fraction of the groups (and at least one) is removed as outliers.
MAX_REMOVED_FRACTION = 0.2
#: Relative eigenvalue below which a direction counts as unseen (rank of N and of Q_gg).
RANK_TOLERANCE = 1e-9
#: Huber's tuning on the group size s_g (about 95 % efficiency for a normal group).
HUBER_SCALE = 1.5
#: Eigenvalue of Q_gg (the share of an error left in its group's own residual) below which the
#: direction is absorbed by the fit: no data see it, however large the error.
ABSORBED = RANK_TOLERANCE
#: A group whose error keeps less than this share in its own residual along some direction
#: (the smallest eigenvalue of Q_gg, its redundancy) is not redundant: the fit absorbs the
#: rest, so the outlier tests miss errors many times the noise, and those move the parameters.
REDUNDANCY_FLOOR = 0.01
#: Eigenvalue of Q_gg above which a direction of a group's error counts as checked by the rest
#: of the data in the outlier test (its degrees of freedom, its minimal detectable bias): a
#: share of the error below it left in the group's residual is too faint to test at the
#: group's level.  The placement tests over every direction above :data:`ABSORBED` instead.
SEEN_FLOOR = 1e-6
#: How every reason of a misfit that no group is shown to explain begins (placed False).
UNPLACED = "the misfit cannot be placed"


@dataclass(frozen=True)
class LinearizedFit:
    """The whitened linear problem at a fitted point (module docstring).

    Attributes:
        residual: ``(G, k)`` whitened residuals of every group (removed ones included).
        jacobian: ``(G, k, f)`` their derivatives in the free (scaled) unknowns.
        prior_residual: ``(q,)`` whitened prior residuals.
        prior_jacobian: ``(q, f)`` their derivatives.
        prior_names: the ``q`` unknowns that have a prior.
        row_to_white: ``(G, k, k)`` whitened residual per unit error of each physical row
            (column ``i``: an error of 1 in row ``i``'s unit).
        row_unit: the unit of a physical row (``"m"``), for the reports.
    """

    residual: FloatArray
    jacobian: FloatArray
    prior_residual: FloatArray
    prior_jacobian: FloatArray
    prior_names: tuple[str, ...]
    row_to_white: FloatArray
    row_unit: str = "m"


@dataclass(frozen=True)
class ChiSquarePart:
    r"""One part of :math:`\chi^2` (the data's or the prior's) against the model (module
    docstring, "Which part is off").

    Attributes:
        name: ``"data"`` or ``"prior"``.
        chi2: the observed part.
        expected: its mean when the noise and the prior are right (:math:`m -
            \mathrm{tr}\,H_{dd}` or :math:`q - \mathrm{tr}\,H_{PP}`).
        std: its standard deviation then (:math:`\sqrt{2\,\mathrm{tr}\,C^2}`).
        scale2: the estimated variance scale, :math:`\hat a^2` (real over stated data noise,
            squared) or :math:`\hat c^2` (real spread of the truth over the prior std,
            squared).
        p_high, p_low: :math:`P(\ge)` and :math:`P(\le)` of the part, the other part's
            scale at its estimate (Satterthwaite's scaled chi-square).
        from_data, from_prior: the weights of the two scales in its mean,
            :math:`\lVert M_{xd}\rVert_F^2` and :math:`\lVert M_{xP}\rVert_F^2`
            (:meth:`expected_at`).
    """

    name: str
    chi2: float
    expected: float
    std: float
    scale2: float
    p_high: float
    p_low: float
    from_data: float
    from_prior: float

    def expected_at(self, data_scale2: float, prior_scale2: float) -> float:
        """The part's mean when the real data noise is ``sqrt(data_scale2)`` times the stated
        one and the truth spreads ``sqrt(prior_scale2)`` prior std about the drawing."""
        return data_scale2 * self.from_data + prior_scale2 * self.from_prior

    @property
    def ratio(self) -> float:
        """Observed over expected."""
        return self.chi2 / self.expected if self.expected > 0 else float("nan")

    def as_dict(self) -> dict[str, Any]:
        return {f"chi2_{self.name}_expected": self.expected,
                f"chi2_{self.name}_std": self.std,
                f"{self.name}_scale": float(np.sqrt(self.scale2)),
                f"chi2_{self.name}_p_high": self.p_high,
                f"chi2_{self.name}_p_low": self.p_low}

    def __str__(self) -> str:
        return f"{self.name} part {self.chi2:.4g} against {self.expected:.4g} expected"


def _scaled_chi_square_tails(value: float, mean: float, square_trace: float
                             ) -> tuple[float, float]:
    r"""``(P(X >= value), P(X <= value))`` for a Gaussian quadratic form of mean ``mean =
    tr C`` and ``tr C^2 = square_trace``, as Satterthwaite's :math:`g\chi^2_h`."""
    if mean <= 0 or square_trace <= 0:
        return 1.0, 1.0
    scale, dof = square_trace / mean, mean**2 / square_trace
    return float(chi_square.sf(value / scale, dof)), float(chi_square.cdf(value / scale, dof))


def chi_square_parts(lin: LinearizedFit, used: np.ndarray
                     ) -> tuple[ChiSquarePart, ChiSquarePart | None]:
    r"""The data and prior parts of :math:`\chi^2` against their distributions on the groups
    ``used`` (module docstring, "Which part is off"); the prior part is ``None`` without a
    prior.

    Never forms the :math:`(m+q)^2` matrix :math:`M`: with :math:`N = G_d + G_P`
    (:math:`G_d = J^TJ`, :math:`G_P = P^TP`) and :math:`\eta_k` the eigenvalues of
    :math:`N^{+1/2}G_dN^{+1/2}` (the data's share of each of the :math:`p` determined
    directions), :math:`M_{dd}` has the eigenvalues :math:`1 - \eta_k` and :math:`m - p` ones,
    :math:`M_{PP}` the eigenvalues :math:`\eta_k` and :math:`q - p` ones, and as :math:`M^2 =
    M`, :math:`M_{dP}M_{Pd} = M_{dd} - M_{dd}^2`: every trace is a sum over these."""
    used = np.asarray(used, dtype=bool)
    data_rows = lin.jacobian[used].reshape(-1, lin.jacobian.shape[2])
    data_residual = lin.residual[used].reshape(-1)
    m, q = data_rows.shape[0], lin.prior_residual.size
    gram_data = data_rows.T @ data_rows
    values, vectors = np.linalg.eigh(gram_data + lin.prior_jacobian.T @ lin.prior_jacobian)
    top = max(float(values.max()), 1e-300) if values.size else 1.0
    keep = values > RANK_TOLERANCE * top
    whiten = vectors[:, keep] / np.sqrt(values[keep])
    shares = np.clip(np.linalg.eigvalsh(whiten.T @ gram_data @ whiten), 0.0, 1.0)
    rank = int(keep.sum())
    chi2_d = float(data_residual @ data_residual)
    chi2_p = float(lin.prior_residual @ lin.prior_residual)

    def traces(mu: FloatArray, ones: int, cross_scale2: float) -> tuple[float, ...]:
        """Own weight, cross weight, tr C^2 at a = c = 1, and tr C, tr C^2 with the other
        part's scale ``cross_scale2``; ``ones`` more eigenvalues equal to 1 (possibly a
        negative count: cancels ``mu`` equal to 1)."""
        own, cross = float(mu @ mu) + ones, float(mu @ (1.0 - mu))
        scaled = mu**2 + cross_scale2 * mu * (1.0 - mu)
        return own, cross, own, float(scaled.sum()) + ones, float(scaled @ scaled) + ones

    data_mu, prior_mu = 1.0 - shares, shares
    d_own, d_cross = traces(data_mu, m - rank, 1.0)[:2]
    if q:
        p_own, p_cross = traces(prior_mu, q - rank, 1.0)[:2]
        from scipy.optimize import nnls

        scales, _ = nnls(np.array([[d_own, d_cross], [p_cross, p_own]]),
                         np.array([chi2_d, chi2_p]))
        a2, c2 = float(scales[0]), float(scales[1])
    else:
        a2, c2 = chi2_d / d_own if d_own > 0 else 1.0, 1.0

    def part(name: str, value: float, mu: FloatArray, ones: int, own_scale2: float,
             cross_scale2: float) -> ChiSquarePart:
        own, cross, square, mean, spread = traces(mu, ones, cross_scale2)
        high, low = _scaled_chi_square_tails(value, mean, spread)
        weights = (own, cross) if name == "data" else (cross, own)
        return ChiSquarePart(name, value, own + cross, float(np.sqrt(2.0 * square)),
                             own_scale2, high, low, *weights)

    data = part("data", chi2_d, data_mu, m - rank, a2, c2)
    prior = part("prior", chi2_p, prior_mu, q - rank, c2, a2) if q else None
    return data, prior


@dataclass(frozen=True)
class GoodnessOfFit:
    """The chi-square test of a fit (module docstring).

    Attributes:
        chi2: data plus prior chi-square.
        chi2_data, chi2_prior: its two parts.
        data, prior: the two parts against their own distributions (:class:`ChiSquarePart`;
            ``prior`` is ``None`` without a prior).
        dof: :math:`m + q - p`.
        effective_parameters: :math:`\\mathrm{tr}\\,H_{dd}`, what the data determine.
        prior_parameters: :math:`\\mathrm{tr}\\,H_{PP}`, what the prior determines.
        rank: :math:`p`, unknowns determined by data or prior.
        rows: data rows used :math:`m`; prior rows :math:`q`.
        p_value: :math:`P(\\chi^2_\\nu \\ge \\chi^2)`.
    """

    chi2: float
    chi2_data: float
    chi2_prior: float
    dof: float
    effective_parameters: float
    prior_parameters: float
    rank: int
    rows: int
    prior_rows: int
    p_value: float
    data: ChiSquarePart | None = None
    prior: ChiSquarePart | None = None

    @property
    def poor(self) -> bool:
        return self.p_value < SIGNIFICANCE

    def off_parts(self, direction: str) -> list[ChiSquarePart]:
        """The parts off in ``direction`` (``"high"``: chi2 too large, ``"low"``: too small):
        those whose own tail is below :data:`SIGNIFICANCE`, else the one with the smaller
        tail (module docstring)."""
        parts = [part for part in (self.data, self.prior) if part is not None and
                 part.expected > 0]
        if not parts:
            return []
        tail = {"high": lambda part: part.p_high, "low": lambda part: part.p_low}[direction]
        off = [part for part in parts if tail(part) < SIGNIFICANCE]
        return off or [min(parts, key=tail)]

    def as_dict(self) -> dict[str, Any]:
        return {"chi2": self.chi2, "chi2_data": self.chi2_data, "chi2_prior": self.chi2_prior,
                "dof": self.dof, "chi2_per_dof": self.chi2 / max(self.dof, 1e-300),
                "p_value": self.p_value, "effective_parameters": self.effective_parameters,
                "prior_parameters": self.prior_parameters, "rank": self.rank,
                "data_rows": self.rows, "prior_rows": self.prior_rows,
                "significance": SIGNIFICANCE,
                **({} if self.data is None else self.data.as_dict()),
                **({} if self.prior is None else self.prior.as_dict())}


@dataclass(frozen=True)
class GroupTests:
    r"""Per-group outlier statistics at one fit (module docstring).

    Attributes:
        statistic: ``(G,)`` :math:`T_g` (in the fit) or the prediction statistic (removed).
        dof: ``(G,)`` its degrees of freedom.
        p_value: ``(G,)``.
        critical: ``(G,)`` the critical value at the Bonferroni level.
        mdb_sigma: ``(G,)`` minimal detectable whitened bias along the worst direction
            (noise std; inf: a direction the group cannot check).
        mdb_rows: ``(G, k)`` minimal detectable error of each single row (row unit).
        used: ``(G,)`` whether the group is in the fit.
        redundancy: ``(G,)`` :math:`\lambda_{\min}(Q_{gg})`, the smallest share of an error of
            the group left in its own residual (0: a direction the fit absorbs whole).
        shift_sigma: ``(G,)`` the largest move of any estimate, in its standard deviations,
            that an error of the group at its minimal detectable bias causes (Baarda's
            external reliability, :math:`\sqrt{\lambda_0(1-\lambda_{\min})/\lambda_{\min}}`:
            the bias moves the estimate by :math:`\Delta z = N^{+}J_g^T\nabla`, of
            :math:`\Delta z^TN\Delta z = \nabla^T(I-Q_{gg})\nabla`, which bounds every
            estimate's move in its std); inf when a direction is not seen.
    """

    statistic: FloatArray
    dof: np.ndarray
    p_value: FloatArray
    critical: FloatArray
    mdb_sigma: FloatArray
    mdb_rows: FloatArray
    used: np.ndarray
    redundancy: FloatArray | None = None
    shift_sigma: FloatArray | None = None

    def not_redundant(self) -> list[int]:
        """Groups in the fit whose redundancy is below :data:`REDUNDANCY_FLOOR`."""
        if self.redundancy is None:
            return []
        return [int(g) for g in np.flatnonzero(self.used &
                                               (self.redundancy < REDUNDANCY_FLOOR))]

    @property
    def flagged(self) -> np.ndarray:
        """Groups whose statistic exceeds its critical value."""
        return self.statistic > self.critical


@dataclass(frozen=True)
class FitChecks:
    """Everything the validation concluded (module docstring).

    Attributes:
        fit: goodness of fit of the final fit.
        groups: group tests at the final fit.
        removed: groups removed as outliers (0-based).
        candidates: when refused, the groups one of which is wrong (0-based), else empty.
        refused: the fit is not trusted (poor fit, a flagged group, an ambiguity).
        reason: why, in words (groups by 0-based index; the callers name file lines).
        moved: ``(name, sigmas)`` of estimates more than :data:`PRIOR_SIGMAS` prior std
            from the drawing.
        robust_weights: ``(G,)`` the robust fit's group weights (1: trusted, 0: rejected).
        refits: how many fits the validation ran.
        held_out: groups kept out of the fit (hold-out).
        untestable: groups that could explain the misfit but cannot be tested (without
            them the fit loses rank or fails: :attr:`Placement.untestable`), when refused.
        unverified: groups that explain the misfit to first order but whose removal and
            refit does not pass, when refused.
        placed: ``False`` when the fit is refused and no group is shown to cause the
            misfit (candidates then stay empty).
        row_unit: the unit of a physical row (of ``groups.mdb_rows``).
        outliers_tested: ``False`` when the validation ran without outlier rejection (no
            group was removed or placed).
    """

    fit: GoodnessOfFit
    groups: GroupTests
    removed: list[int]
    candidates: list[int]
    refused: bool
    reason: str
    moved: list[tuple[str, float]]
    robust_weights: FloatArray
    refits: int
    held_out: list[int] = field(default_factory=list)
    untestable: list[int] = field(default_factory=list)
    unverified: list[int] = field(default_factory=list)
    placed: bool = True
    row_unit: str = "m"
    outliers_tested: bool = True

    def as_dict(self, label: Callable[[int], Any] = int) -> dict[str, Any]:
        used = self.groups.used
        worst = float(np.max(np.where(used, self.groups.mdb_rows.max(axis=1), 0.0))) \
            if used.any() else float("nan")
        return {**self.fit.as_dict(), "refused": self.refused, "reason": self.reason,
                "removed_groups": [label(g) for g in self.removed],
                "candidate_groups": [label(g) for g in self.candidates],
                "untestable_groups": [label(g) for g in self.untestable],
                "unverified_groups": [label(g) for g in self.unverified],
                "misfit_placed": self.placed,
                "moved_from_prior": [{"unknown": n, "prior_sigmas": s} for n, s in self.moved],
                "group_statistic": self.groups.statistic.tolist(),
                "group_dof": self.groups.dof.tolist(),
                "group_critical": self.groups.critical.tolist(),
                "mdb_sigma": [None if not np.isfinite(v) else float(v)
                              for v in self.groups.mdb_sigma],
                "mdb_rows": [[None if not np.isfinite(v) else float(v) for v in row]
                             for row in self.groups.mdb_rows],
                "worst_mdb_row": worst, "refits": self.refits,
                "not_redundant_groups": [label(g) for g in self.groups.not_redundant()],
                "redundancy": None if self.groups.redundancy is None else
                self.groups.redundancy.tolist(),
                "undetected_shift_sigma": None if self.groups.shift_sigma is None else
                [None if not np.isfinite(v) else float(v) for v in self.groups.shift_sigma]}


def _pinv_normal(normal: FloatArray) -> tuple[FloatArray, int]:
    """Pseudo-inverse of the symmetric PSD ``normal`` and its rank."""
    values, vectors = np.linalg.eigh(normal)
    top = max(float(values.max()), 1e-300) if values.size else 1.0
    keep = values > RANK_TOLERANCE * top
    inverse = (vectors[:, keep] / values[keep]) @ vectors[:, keep].T
    return inverse, int(keep.sum())


def _solve_normal(normal: FloatArray, rhs: FloatArray) -> FloatArray:
    """``N^+ rhs``: Cholesky when ``N`` is safely positive definite, else the pseudo-inverse."""
    try:
        factor = cho_factor(normal)
        if np.min(np.abs(np.diag(factor[0]))) ** 2 > RANK_TOLERANCE * np.max(np.diag(normal)):
            return cho_solve(factor, rhs)
    except LinAlgError:
        pass
    return _pinv_normal(normal)[0] @ rhs


def normal_matrix(lin: LinearizedFit, weights: FloatArray) -> FloatArray:
    r""":math:`N = \sum_g w_g J_g^TJ_g + P^TP`."""
    rows = (lin.jacobian * np.sqrt(weights)[:, None, None]).reshape(-1, lin.jacobian.shape[2])
    return rows.T @ rows + lin.prior_jacobian.T @ lin.prior_jacobian


def goodness_of_fit(lin: LinearizedFit, used: np.ndarray) -> GoodnessOfFit:
    """The chi-square test on the groups ``used (G,)`` (module docstring)."""
    weights = np.asarray(used, dtype=float)
    inverse, rank = _pinv_normal(normal_matrix(lin, weights))
    chi2_data = float(np.einsum("g,gk,gk->", weights, lin.residual, lin.residual))
    chi2_prior = float(lin.prior_residual @ lin.prior_residual)
    effective = float(weights @ np.einsum("gka,gka->g", lin.jacobian @ inverse, lin.jacobian))
    prior_part = float(np.trace(lin.prior_jacobian @ inverse @ lin.prior_jacobian.T)) \
        if lin.prior_residual.size else 0.0
    rows = int(round(weights.sum())) * lin.residual.shape[1]
    q = lin.prior_residual.size
    dof = float(rows + q - rank)
    chi2 = chi2_data + chi2_prior
    p_value = float(chi_square.sf(chi2, dof)) if dof > 0 else 1.0
    data, prior = chi_square_parts(lin, weights > 0) if rows else (None, None)
    return GoodnessOfFit(chi2, chi2_data, chi2_prior, dof, effective, prior_part, rank, rows,
                         q, p_value, data, prior)


@lru_cache(maxsize=256)
def noncentrality(alpha: float, dof: int, power: float = POWER) -> float:
    r"""Baarda's :math:`\lambda_0`: the noncentrality at which a :math:`\chi^2(dof)` test of
    level ``alpha`` rejects with probability ``power``."""
    critical = chi_square.isf(alpha, dof)
    return float(brentq(lambda lam: ncx2.sf(critical, dof, lam) - power, 1e-9, 1e6))


def group_tests(lin: LinearizedFit, used: np.ndarray, alpha: float | None = None,
                seen_floor: float = SEEN_FLOOR) -> GroupTests:
    """Outlier statistics of every group (module docstring); ``alpha`` per group defaults to
    :data:`SIGNIFICANCE` over the number of groups; a direction of a group's error counts as
    checked by the rest of the data when its eigenvalue of :math:`Q_{gg}` (the share of the
    error left in the group's own residual) exceeds ``seen_floor``."""
    used = np.asarray(used, dtype=bool)
    n_groups, k = lin.residual.shape
    alpha = SIGNIFICANCE / max(n_groups, 1) if alpha is None else alpha
    inverse, _ = _pinv_normal(normal_matrix(lin, used.astype(float)))
    leverage = (lin.jacobian @ inverse) @ lin.jacobian.transpose(0, 2, 1)
    statistic = np.zeros(n_groups)
    dof = np.full(n_groups, k)
    mdb_sigma = np.full(n_groups, np.inf)
    mdb_rows = np.full((n_groups, k), np.inf)
    redundancy = np.zeros(n_groups)
    shift_sigma = np.full(n_groups, np.inf)
    q_all = np.eye(k)[None] - leverage
    eigenvalues, eigenvectors = np.linalg.eigh(0.5 * (q_all + q_all.transpose(0, 2, 1)))
    for g in range(n_groups):
        r = lin.residual[g]
        if not used[g]:
            statistic[g] = float(r @ np.linalg.solve(np.eye(k) + leverage[g], r))
            continue
        q_gg, values, vectors = q_all[g], eigenvalues[g], eigenvectors[g]
        seen = values > seen_floor  # a direction the rest of the data checks
        redundancy[g] = max(float(values.min()), 0.0)
        dof[g] = int(seen.sum())
        if dof[g] == 0:
            continue
        projected = vectors[:, seen].T @ r
        statistic[g] = float(projected @ (projected / values[seen]))
        lam = noncentrality(alpha, int(dof[g]))
        if seen.all():
            mdb_sigma[g] = np.sqrt(lam / values.min())
            shift_sigma[g] = np.sqrt(lam * (1.0 - values.min()) / values.min())
        sensitivity = np.einsum("ki,kl,li->i", lin.row_to_white[g], q_gg, lin.row_to_white[g])
        mdb_rows[g] = np.sqrt(lam / np.maximum(sensitivity, 1e-300))
    dof_safe = np.maximum(dof, 1)
    p_value = np.where(dof > 0, chi_square.sf(statistic, dof_safe), 1.0)
    critical = np.where(dof > 0, chi_square.isf(alpha, dof_safe), np.inf)
    return GroupTests(statistic, dof, p_value, critical, mdb_sigma, mdb_rows, used,
                      redundancy, shift_sigma)


def _linear_irls(lin: LinearizedFit, weights: FloatArray, fixed_out: np.ndarray
                 ) -> FloatArray:
    """Robust group weights on the linear problem: Huber, then Tukey's biweight."""
    n_groups, k = lin.residual.shape
    inverse, _ = _pinv_normal(normal_matrix(lin, (~fixed_out).astype(float)))
    leverage = np.einsum("gka,gka->g", lin.jacobian @ inverse, lin.jacobian)
    expected = np.maximum(k - leverage, 1e-3 * k)  # tr Q_gg at full weight
    critical = chi_square.isf(SIGNIFICANCE / max(n_groups, 1), k) / k  # on s_g^2
    weights = np.where(fixed_out, 0.0, weights)
    flat = lin.jacobian.reshape(-1, lin.jacobian.shape[2])
    for rule in ("huber",) * 30 + ("tukey",) * 30:
        normal = normal_matrix(lin, weights)
        gradient = (weights[:, None] * lin.residual).reshape(-1) @ flat + \
            lin.prior_jacobian.T @ lin.prior_residual
        step = -_solve_normal(normal, gradient)
        moved = lin.residual + lin.jacobian @ step
        size = np.sqrt(np.einsum("gk,gk->g", moved, moved) / expected)
        if rule == "huber":
            new = np.minimum(1.0, HUBER_SCALE / np.maximum(size, 1e-300))
        else:
            ratio = size**2 / critical
            new = np.where(ratio < 1.0, (1.0 - ratio) ** 2, 0.0)
        new = np.where(fixed_out, 0.0, new)
        if np.allclose(new, weights, atol=1e-6):
            weights = new
            if rule == "tukey":
                break
            continue
        weights = new
    return weights


def _passes(lin: LinearizedFit, used: np.ndarray) -> bool:
    """The fit on ``used`` passes: not poor and no group fails its outlier test."""
    if goodness_of_fit(lin, used).poor:
        return False
    return not bool((group_tests(lin, used).flagged & used).any())


def _stepped(lin: LinearizedFit, used: np.ndarray) -> LinearizedFit:
    """The linearization moved to the linear least-squares solution on the groups ``used``
    (one Gauss-Newton step from ``lin``)."""
    weights = used.astype(float)
    gradient = np.einsum("g,gka,gk->a", weights, lin.jacobian, lin.residual) + \
        lin.prior_jacobian.T @ lin.prior_residual
    step = -_pinv_normal(normal_matrix(lin, weights))[0] @ gradient
    return LinearizedFit(lin.residual + lin.jacobian @ step, lin.jacobian,
                         lin.prior_residual + lin.prior_jacobian @ step, lin.prior_jacobian,
                         lin.prior_names, lin.row_to_white, lin.row_unit)


def consistent_groups(lin: LinearizedFit, used: np.ndarray) -> list[int]:
    r"""Groups ``h`` of the fit on ``used`` (``lin`` its linearization at its solution) whose
    bias alone explains the misfit in the linear model: :math:`\chi^2 - T_h` passes the test
    of the :math:`\nu - \mathrm{rank}\,Q_{hh}` degrees of freedom left (at least one; module
    docstring, "Placing the misfit").  :math:`T_h` is taken over every direction of the
    group's error the data see at all (eigenvalue of :math:`Q_{hh}` above
    :data:`ABSORBED`), however faintly: a group that can explain the misfit only by a huge
    error, almost all of it absorbed by the fit, is consistent too."""
    fit = goodness_of_fit(lin, used)
    tests = group_tests(lin, used, seen_floor=ABSORBED)
    out = []
    for h in np.flatnonzero(used):
        critical = chi_square.isf(SIGNIFICANCE, max(fit.dof - tests.dof[h], 1.0))
        if tests.dof[h] > 0 and fit.chi2 - tests.statistic[h] <= critical:
            out.append(int(h))
    return out


#: What a refit without some groups may raise and the validation survives: it does not
#: converge, loses rank, or moves to an impossible geometry or a refused measurement; the
#: groups left out are then needed (not removed) or cannot be tested (:func:`place_misfit`).
REFIT_FAILURES = (IdentificationError, IdentifiabilityError, GeometryError, MeasurementError)


def refit_or_none(fit_with: Callable[[FloatArray], tuple[LinearizedFit, Any]],
                  used: np.ndarray) -> tuple[LinearizedFit, Any] | None:
    """``fit_with`` on the groups ``used``, or ``None`` when it raises one of
    :data:`REFIT_FAILURES`."""
    try:
        return fit_with(np.asarray(used, dtype=float))
    except REFIT_FAILURES:
        return None


@dataclass(frozen=True)
class Placement:
    """Which single group explains a misfit (module docstring, "Placing the misfit").

    Attributes:
        consistent: groups whose bias alone explains it in the linear model
            (:func:`consistent_groups`).
        verified: groups whose removal and refit leave a fit that passes (0-based).
        untestable: consistent groups without which the fit loses rank or fails (does not
            converge, or raises one of :data:`REFIT_FAILURES`): the rest of the data cannot
            test them.
        unverified: the other consistent groups whose removal and refit does not pass.
        fits: ``group -> (linearization, fit object)`` of each verified refit.
    """

    consistent: list[int]
    verified: list[int]
    untestable: list[int]
    unverified: list[int]
    fits: dict[int, tuple[LinearizedFit, Any]] = field(default_factory=dict, repr=False)


def place_misfit(fit_with: Callable[[FloatArray], tuple[LinearizedFit, Any]],
                 lin: LinearizedFit, used: np.ndarray, also: Sequence[int] = ()) -> Placement:
    """Try every group that could explain the misfit of the fit on ``used`` (``lin`` at its
    solution, or a step away: :func:`_stepped`), and the groups ``also``: refit without each
    (``fit_with(weights)``) and keep those whose refit passes."""
    rank = goodness_of_fit(lin, used).rank
    consistent = consistent_groups(lin, used)
    verified, untestable, unverified, fits = [], [], [], {}
    for h in sorted(set(consistent) | {int(g) for g in also if used[g]}):
        trial = used.copy()
        trial[h] = False
        refit = refit_or_none(fit_with, trial)  # None: without h the fit fails, h is needed
        if refit is not None and _passes(refit[0], trial):
            verified.append(h)
            fits[h] = refit
        elif h not in consistent:
            continue
        elif refit is None or goodness_of_fit(refit[0], trial).rank < rank:
            untestable.append(h)
        else:
            unverified.append(h)
    return Placement(consistent, verified, untestable, unverified, fits)


def moved_from_prior(lin: LinearizedFit) -> list[tuple[str, float]]:
    """``(name, sigmas)`` of the unknowns more than :data:`PRIOR_SIGMAS` prior std from the
    drawing (the whitened prior residual is the move in prior std)."""
    return [(name, float(value)) for name, value in zip(lin.prior_names, lin.prior_residual)
            if abs(value) > PRIOR_SIGMAS]


def validate_fit(refit: Callable[[FloatArray], tuple[LinearizedFit, Any]], n_groups: int,
                 held_out: np.ndarray | None = None, reject_outliers: bool = True
                 ) -> tuple[FitChecks, Any]:
    """Robust fit, group snooping, goodness of fit, placing the misfit and refusal (module
    docstring).

    ``refit(weights (G,))`` fits with group weights (0: left out) and returns the
    linearization at its solution and the caller's fit object; ``held_out`` groups are never
    used (hold-out).  A refit without some group that raises one of :data:`REFIT_FAILURES`
    (does not converge, loses rank, an impossible geometry or a refused measurement) marks
    that group as needed: it is not removed, and cannot be tested when placing the misfit;
    the first fit on every group raises as it is.  Returns the checks and the final fit object."""
    held = np.zeros(n_groups, dtype=bool) if held_out is None else np.asarray(held_out, bool)
    available = int((~held).sum())
    budget = max(1, int(MAX_REMOVED_FRACTION * available))
    everything = ~held
    used = everything.copy()
    refits = 0

    def fit_with(weights: FloatArray) -> tuple[LinearizedFit, Any]:
        nonlocal refits
        refits += 1
        return refit(weights)

    lin, result = fit_with(used.astype(float))
    full = (lin, result)
    robust = used.astype(float)
    if reject_outliers:
        # robust start: IRLS on the linear problem at the fitted point; the groups it
        # rejects are left out of a new fit, until that set settles
        for _ in range(4):
            robust = _linear_irls(lin, used.astype(float), held)
            start = (robust > 0) & ~held
            if (~start & ~held).sum() > budget:  # rejects too much: start from the plain fit
                break
            if np.array_equal(start, used):
                break
            started = refit_or_none(fit_with, start)
            if started is None:
                break
            used = start
            lin, result = started
        seen: set[bytes] = {used.tobytes()}
        needed = np.zeros(n_groups, dtype=bool)  # groups whose removal does not converge
        for _ in range(2 * n_groups):
            tests = group_tests(lin, used)
            in_fit = np.where(used & ~needed, tests.statistic / tests.critical, -np.inf)
            worst = int(np.argmax(in_fit))
            out_fit = np.where(~used & ~held, tests.statistic / tests.critical, np.inf)
            best_out = int(np.argmin(out_fit))
            if in_fit[worst] > 1.0 and (~used & ~held).sum() < budget:
                candidate = used.copy()
                candidate[worst] = False
            elif out_fit[best_out] <= 1.0:
                candidate = used.copy()
                candidate[best_out] = True
            else:
                break
            if candidate.tobytes() in seen:
                break
            seen.add(candidate.tobytes())
            moved = refit_or_none(fit_with, candidate)
            if moved is None:
                needed[worst if not candidate[worst] else best_out] = True
                continue
            used = candidate
            lin, result = moved
    fit = goodness_of_fit(lin, used)
    tests = group_tests(lin, used)
    removed = [int(g) for g in np.flatnonzero(~used & ~held)]
    flagged = [int(g) for g in np.flatnonzero(tests.flagged & used)]
    candidates: list[int] = []
    untestable: list[int] = []
    unverified: list[int] = []
    reason = ""
    placed = True  # False: a misfit no single group is shown to explain
    if reject_outliers and (flagged or fit.poor):
        # the snooping did not end on a passing fit: place the misfit of the whole data on
        # one group, or say why it cannot be placed (never name a group not shown to explain)
        placement = place_misfit(fit_with, full[0], everything, also=removed + flagged)
        untestable, unverified = placement.untestable, placement.unverified
        if untestable or unverified:
            reason, placed = describe_unplaced(untestable, unverified), False
        elif len(placement.verified) == 1:  # one group, and no other could explain it
            g = placement.verified[0]
            used = everything.copy()
            used[g] = False
            lin, result = placement.fits[g]
            fit, tests = goodness_of_fit(lin, used), group_tests(lin, used)
            removed, flagged = [g], []
        elif placement.verified:
            candidates = placement.verified
            reason = (f"ambiguous: removing any one of the groups {candidates} explains "
                      "the misfit")
        else:
            placed = False
            reason = describe_unplaced([], []) if flagged or removed else "poor fit"
        if not placed and removed:  # report the plain fit: no group is shown to be wrong
            used = everything.copy()
            lin, result = full
            fit, tests = goodness_of_fit(lin, used), group_tests(lin, used)
            removed = []
    elif fit.poor:
        reason = "poor fit"
        placed = False
    elif flagged:  # without outlier rejection nothing was removed or placed: say which fail
        reason, placed = describe_flagged(flagged), False
    elif reject_outliers:
        for g in removed:
            # with g back, could another group explain the misfit as well as g does?
            with_g = used.copy()
            with_g[g] = True
            placement = place_misfit(fit_with, _stepped(lin, with_g), with_g)
            others = [h for h in placement.consistent if h != g]
            if not others:
                continue
            untestable = [h for h in placement.untestable if h != g]
            unverified = [h for h in placement.unverified if h != g]
            if untestable or unverified:
                reason, placed = describe_unplaced(untestable, unverified), False
            else:
                candidates = sorted({g, *[h for h in placement.verified if h != g]})
                reason = (f"ambiguous: removing any one of the groups {candidates} explains "
                          "the misfit")
            break
    refused = bool(fit.poor or flagged or candidates or not placed)
    return FitChecks(fit=fit, groups=tests, removed=removed, candidates=candidates,
                     refused=refused, reason=reason, moved=moved_from_prior(lin),
                     robust_weights=robust, refits=refits,
                     held_out=[int(g) for g in np.flatnonzero(held)],
                     untestable=untestable, unverified=unverified, placed=placed,
                     row_unit=lin.row_unit, outliers_tested=reject_outliers), result


def describe_groups(groups: list[int], label: Callable[[int], str]) -> str:
    """``"line 4, line 11 or line 12"``."""
    names = [label(g) for g in groups]
    if len(names) <= 1:
        return "".join(names)
    return ", ".join(names[:-1]) + " or " + names[-1]


def name_groups(groups: list[int], label: Callable[[int], str], what: str) -> str:
    """``"pose line 4 is"`` or ``"poses line 4, line 9 are"``."""
    many = len(groups) > 1
    return (f"{what}{'s' if many else ''} {', '.join(label(g) for g in groups)} "
            f"{'are' if many else 'is'}")


def describe_flagged(flagged: list[int], label: Callable[[int], str] = lambda g: str(g),
                     what: str = "group") -> str:
    """Why a fit validated without outlier rejection is refused although its global test
    passes: the groups that fail their outlier test, left in the fit (nothing was removed or
    placed)."""
    return (f"{name_groups(flagged, label, what)} failing {'their' if len(flagged) > 1 else 'its'}"
            " outlier test, and outlier rejection is off: nothing was removed or placed")


def describe_unplaced(untestable: list[int], unverified: list[int],
                      label: Callable[[int], str] = lambda g: str(g), what: str = "group"
                      ) -> str:
    """Why a misfit cannot be placed, in one line (module docstring, "Placing the misfit"):
    the groups that could explain it but cannot be tested (without them the fit loses rank
    or fails), and those that explain it to first order but whose refit without them does
    not pass."""
    why = []
    if untestable:
        many = len(untestable) > 1
        why.append(f"{what}{'s' if many else ''} {', '.join(label(g) for g in untestable)} "
                   f"cannot be tested: without {'any one of them' if many else 'it'} the fit "
                   "loses rank or fails")
    if unverified:
        why.append(f"{name_groups(unverified, label, what)} consistent with it to first order, yet "
                   f"refitting without {'any one of them' if len(unverified) > 1 else 'it'} "
                   "does not pass")
    if not why:
        return (f"{UNPLACED}: no single {what} explains it (more than one {what} wrong, or the "
                "noise model is)")
    return f"{UNPLACED}: " + "; ".join(why)
