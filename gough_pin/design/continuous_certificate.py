r"""The certificate over the continuous workspace, not only over the candidate set.

The Kiefer-Wolfowitz bound of :mod:`gough_pin.design.certificate` holds against designs on the
candidates.  Against every design on the feasible workspace :math:`\mathcal X` it reads

.. math::  \mathrm{eff}_D(w) \ge \frac{p}{\max_{X \in \mathcal X} d(X, w)}, \qquad
           d(X, w) = \sum_i g_i(X)^T M_i(w)^{-1} g_i(X),

so the variance function is maximized over the continuous workspace: SLSQP (dimensionless
variables and margins, as the SQP planner) from the candidates with the largest
:math:`d` and from *edge* poses (five legs at a stroke end, one inside the stroke, the places
where the corners' optimality is least sure), under the feasibility constraints.  A maximum
above :math:`p = 42` means the candidate relaxation is not optimal over the workspace, and
the reported bound says by how much at most.  :func:`edge_poses` also feeds the
``boundary`` candidate set.

The search's maximum is a *lower* estimate of :math:`\max_X d`, so ``p / max_variance`` is an
estimate of the efficiency bound, not a bound; :func:`with_proven_bound` adds the proven one
(:mod:`gough_pin.design.proven_bound`).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import minimize

from gough_pin.design.certificate import Certificate
from gough_pin.design.information import CandidateSet
from gough_pin.design.proven_bound import JointVariance, PerLegVariance, prove_upper_bound
from gough_pin.kinematics.geometry import N_PARAMETERS
from gough_pin.kinematics.platform import Platform
from gough_pin.measurement.jacobian import leg_jacobians
from gough_pin.pose import FloatArray


@dataclass(frozen=True)
class ContinuousBound:
    """Largest variance function found on the workspace, where, and the bound it gives.

    Attributes:
        max_variance: :math:`\\max_X d(X, w)` found (at least the candidates' maximum).
        pose: ``(6,)`` where it was found.
        efficiency_bound: ``42 / max_variance``: an *estimate* (from above) of the bound on
            the relaxation's D-efficiency over the whole workspace (a local search).
        starts: local searches run.
    """

    max_variance: float
    pose: FloatArray
    efficiency_bound: float
    starts: int


#: Relative gap at which the proven bound's branch-and-bound stops.
PROVEN_TOLERANCE = 0.02


def with_proven_bound(certificate: Certificate, platform: Platform,
                      enclosure: PerLegVariance | JointVariance,
                      variance_of: Callable[[FloatArray], FloatArray], search: ContinuousBound,
                      stroke_margin: float, seconds: float,
                      tolerance: float = PROVEN_TOLERANCE) -> Certificate:
    """``certificate`` with the proven bound of the variance function over the workspace
    (from the local search's best pose, within ``seconds``)."""
    proven = prove_upper_bound(platform, enclosure, variance_of, search.max_variance,
                               search.pose, stroke_margin=stroke_margin, tolerance=tolerance,
                               time_budget_s=seconds, progress=True)
    return replace(certificate, continuous_max_variance=proven.best_variance,
                   continuous_efficiency_estimate=certificate.exact_efficiency
                   * proven.parameters / proven.best_variance,
                   continuous_variance_bound=proven.upper_bound,
                   continuous_efficiency_bound=certificate.exact_efficiency
                   * proven.efficiency_bound,
                   continuous_bound_proven=bool(np.isfinite(proven.upper_bound)),
                   continuous_gap_closed=proven.gap_closed)


def edge_poses(platform: Platform, fractions: tuple[float, ...] = (0.25, 0.5, 0.75),
               stroke_margin: float = 0.0, steps: int = 4) -> FloatArray:
    """Feasible poses with five legs at a stroke end and one at ``fractions`` of its stroke
    (forward kinematics from home by continuation), distinct."""
    low, high = platform.geometry.reading_range
    margin = stroke_margin * (high - low)
    ends = (low + margin, high - margin)
    targets = []
    for free in range(6):
        for code in itertools.product(ends, repeat=5):
            for fraction in fractions:
                row = list(code)
                row.insert(free, low + fraction * (high - low))
                targets.append(row)
    result = platform.solve_by_continuation(np.array(targets), steps=steps)
    poses = result.poses[result.converged]
    return poses[platform.is_feasible(poses)] if poses.size else poses


def variance_at(platform: Platform, inverse_information: FloatArray, poses: FloatArray
                ) -> FloatArray:
    """:math:`d(X, w)` at poses ``(n, 6)`` for per-leg :math:`M_i^{-1}` ``(6, 7, 7)``."""
    rows = leg_jacobians(platform.geometry, poses)  # (6, n, 7)
    return np.einsum("kna,kab,knb->n", rows, inverse_information, rows)


def continuous_bound(platform: Platform, candidates: CandidateSet, weights: FloatArray,
                     stroke_margin: float = 0.0, top_candidates: int = 8,
                     edges: FloatArray | None = None, top_edges: int = 8,
                     max_iterations: int = 40) -> ContinuousBound:
    """Maximize :math:`d(X, w)` over the feasible workspace (module docstring), the legs
    kept ``stroke_margin`` (fraction of the stroke) from their ends as the candidates are."""
    inverse = np.linalg.inv(candidates.information(weights))
    return maximize_variance(platform, candidates.poses, candidates.variances(inverse),
                             lambda poses: variance_at(platform, inverse, poses),
                             stroke_margin, top_candidates, edges, top_edges, max_iterations)


def maximize_variance(platform: Platform, candidate_poses: FloatArray,
                      candidate_variances: FloatArray,
                      variance_of: Callable[[FloatArray], FloatArray],
                      stroke_margin: float = 0.0, top_candidates: int = 8,
                      edges: FloatArray | None = None, top_edges: int = 8,
                      max_iterations: int = 40) -> ContinuousBound:
    """The search of :func:`continuous_bound` for any variance function ``variance_of(poses
    (n, 6)) -> (n,)`` (the joint information's, for instance)."""
    scale = np.array([platform.length_scale_m] * 3 + [1.0] * 3)
    geometry = platform.geometry
    box = platform.workspace().box / scale[:, None]
    d_candidates = candidate_variances
    order = np.argsort(d_candidates)[::-1][:top_candidates]
    starts = [candidate_poses[order]]
    best_value, best_pose = float(d_candidates[order[0]]), candidate_poses[order[0]]
    if edges is None:
        edges = edge_poses(platform, fractions=(0.5,), stroke_margin=stroke_margin)
    if edges.size:
        d_edges = variance_of(edges)
        pick = np.argsort(d_edges)[::-1][:top_edges]
        starts.append(edges[pick])
        if d_edges[pick[0]] > best_value:
            best_value, best_pose = float(d_edges[pick[0]]), edges[pick[0]]
    starts_all = np.vstack(starts)

    def objective(z: FloatArray) -> float:
        return -float(variance_of((z * scale)[None])[0]) / N_PARAMETERS

    def margins(z: FloatArray) -> FloatArray:
        values = platform.feasibility(z * scale).margins(0, platform.length_scale_m,
                                                         geometry.stroke_m)
        values[:6] -= stroke_margin  # the readings' margins come first, over the stroke
        return values

    for start in starts_all:
        result = minimize(objective, start / scale, method="SLSQP", bounds=list(map(tuple, box)),
                          constraints=[{"type": "ineq", "fun": margins}],
                          options={"maxiter": max_iterations, "ftol": 1e-9})
        pose = result.x * scale
        if platform.is_feasible(pose) and margins(result.x)[:6].min() >= -1e-9:
            value = -objective(result.x) * N_PARAMETERS
            if value > best_value:
                best_value, best_pose = value, pose
    return ContinuousBound(max_variance=best_value, pose=best_pose,
                           efficiency_bound=N_PARAMETERS / best_value, starts=len(starts_all))
