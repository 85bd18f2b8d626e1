r"""Vertices and edges of the real feasible set: candidates for any workspace.

Daney's corners are the poses where the six *reading bounds* are active (every leg at a stroke
end).  When the joint cones, the controller's pose limits or the assembly itself (paired legs
need :math:`|L_1 - L_2|` at most their pivot spacing) cut most of them away, the feasible set
still has vertices: poses where six of its constraints are active,

.. math::  g_k(X) = 0,\ k \in S,\ |S| = 6, \qquad g_j(X) \ge 0 \ \forall j,

with the constraints :math:`g` (dimensionless, positive inside) among

* the reading bounds :math:`(L_i - L_{\min} - m)/s` and :math:`(L_{\max} - m - L_i)/s` (stroke
  :math:`s`, stroke margin :math:`m`);
* the pose limits :math:`(X_k - h_k - lo_k)/c_k`, :math:`(hi_k - X_k + h_k)/c_k` (home :math:`h`,
  :math:`c_k` the length scale for positions, 1 rad for angles);
* the joint cones: limit minus cone angle [rad].

How the active sets are chosen: from seeded feasible poses :math:`X_0`, a random linear
objective is maximised over the linearised constraints :math:`g(X_0) + G\,\delta \ge 0` (an LP,
``scipy.optimize.linprog``, in a trust box); the six constraints tightest at the LP's vertex are
the active set :math:`S`, solved exactly by damped Newton on :math:`g_S(X) = \epsilon` from
:math:`X_0` (:math:`\epsilon` a hair inside).  Solutions feasible for *every* constraint (the
leg clearance included) and not near a singularity (:data:`MIN_CONDITIONING`) are kept and
de-duplicated.  Edges: from each vertex, one active
constraint is released to half its value at the start, the other five kept active (Newton
again): a point inside an edge of the feasible set.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog

from gough_pin.kinematics import closed_form
from gough_pin.kinematics.workspace_sampling import random_feasible_poses
from gough_pin.pose import FloatArray, rotation_matrices

#: Active constraints are solved to this value (dimensionless), a hair inside the set.
ACTIVE_OFFSET = 1e-9
#: Vertices and edge points whose inverse condition number is below this fraction of the home
#: pose's are dropped: near a singularity a robot a millimetre off its drawing cannot reach the
#: commanded readings (seen on a 0.14 m instrument at 37 % of home's).
MIN_CONDITIONING = 0.5
#: LP trust box half-width in dimensionless pose units (length scales, rad).
TRUST_BOX = 0.5


@dataclass(frozen=True)
class Constraints:
    """The constraint functions :math:`g(X)` of a platform (module docstring).

    Attributes:
        labels: what each constraint is ("leg 3 at L_max", "q2 upper pose limit", ...).
        scale: ``(6,)`` dimensionless pose units (length scale for x, y, z; 1 rad for angles).
    """

    labels: tuple[str, ...]
    scale: FloatArray
    platform: object
    stroke_margin: float

    @classmethod
    def of(cls, platform, stroke_margin: float = 0.0) -> Constraints:
        geometry = platform.geometry
        labels = [f"leg {i + 1} at L_min" for i in range(6)]
        labels += [f"leg {i + 1} at L_max" for i in range(6)]
        names = ("x", "y", "z", "q1", "q2", "q3")
        for side, column in (("lower", 0), ("upper", 1)):
            labels += [f"{names[k]} {side} pose limit" for k in range(6)
                       if np.isfinite(geometry.pose_limits[k, column])]
        labels += [f"leg {i + 1} base cone" for i in range(6)]
        labels += [f"leg {i + 1} platform cone" for i in range(6)]
        scale = np.array([geometry.length_scale_m] * 3 + [1.0] * 3)
        return cls(tuple(labels), scale, platform, float(stroke_margin))

    @property
    def size(self) -> int:
        return len(self.labels)

    def values(self, poses: FloatArray) -> FloatArray:
        """``(n, m)`` dimensionless constraint values at poses ``(n, 6)`` (positive inside)."""
        geometry = self.platform.geometry
        legs, _ = closed_form.leg_vectors(poses, geometry.base_anchors, geometry.platform_anchors)
        lengths = np.linalg.norm(legs, axis=2)
        readings = lengths - geometry.leg_offsets[None]
        low, high = geometry.reading_range
        stroke = high - low
        margin = self.stroke_margin * stroke
        parts = [(readings - low - margin) / stroke, (high - margin - readings) / stroke]
        relative = (poses - geometry.home_pose[None]) / self.scale
        limits = geometry.pose_limits / self.scale[:, None]
        lower, upper = np.isfinite(limits[:, 0]), np.isfinite(limits[:, 1])
        parts += [relative[:, lower] - limits[lower, 0], limits[upper, 1] - relative[:, upper]]
        units = legs / lengths[:, :, None]
        base_axes, platform_axes = geometry.neutral_axes()
        base_cos = np.einsum("nki,ki->nk", units, base_axes)
        rot = rotation_matrices(poses[:, 3:])
        platform_cos = np.einsum("nji,nkj,ki->nk", rot, units, platform_axes)
        base_limit, platform_limit = geometry.joint_limits_rad
        parts += [base_limit - np.arccos(np.clip(base_cos, -1.0, 1.0)),
                  platform_limit - np.arccos(np.clip(platform_cos, -1.0, 1.0))]
        return np.concatenate(parts, axis=1)

    def jacobian(self, z: FloatArray, step: float = 1e-7) -> FloatArray:
        """``(n, m, 6)`` derivative of :meth:`values` in dimensionless coordinates ``z``
        (central differences)."""
        n = z.shape[0]
        shifted = np.concatenate([z[:, None, :] + step * np.eye(6)[None],
                                  z[:, None, :] - step * np.eye(6)[None]], axis=1)
        values = self.values((shifted * self.scale).reshape(-1, 6)).reshape(n, 12, -1)
        return np.transpose((values[:, :6] - values[:, 6:]) / (2 * step), (0, 2, 1))


def solve_active(constraints: Constraints, z0: FloatArray, active: np.ndarray,
                 targets: FloatArray, iterations: int = 40, tolerance: float = 1e-11
                 ) -> tuple[FloatArray, np.ndarray]:
    """Damped Newton on :math:`g_S(z) = t` for a batch: starts ``z0 (n, 6)`` (dimensionless),
    active sets ``(n, 6)`` of constraint indices, targets ``(n, 6)``.  Returns the solutions
    and which converged."""
    z = z0.copy()
    rows = np.arange(z.shape[0])[:, None]
    converged = np.zeros(z.shape[0], dtype=bool)
    for _ in range(iterations):
        residual = constraints.values(z * constraints.scale)[rows, active] - targets
        converged = np.abs(residual).max(axis=1) < tolerance
        if converged.all():
            break
        jac = constraints.jacobian(z)[rows, active]
        try:
            step = np.linalg.solve(jac, -residual[..., None])[..., 0]
        except np.linalg.LinAlgError:
            step = np.stack([np.linalg.lstsq(j, -r, rcond=None)[0]
                             for j, r in zip(jac, residual)])
        norms = np.linalg.norm(step, axis=1, keepdims=True)
        step *= np.minimum(1.0, 0.2 / np.maximum(norms, 1e-300))
        step[converged] = 0.0
        z = z + np.where(np.isfinite(step), step, 0.0)
    residual = constraints.values(z * constraints.scale)[rows, active] - targets
    return z, np.isfinite(residual).all(axis=1) & (np.abs(residual).max(axis=1) < 1e-8)


def _lp_active_set(values: FloatArray, jacobian: FloatArray, direction: FloatArray
                   ) -> np.ndarray | None:
    """The six constraints tightest at the LP vertex maximising ``direction . delta`` subject
    to ``values + jacobian @ delta >= 0`` in the trust box (``None`` when the LP fails or
    stops on the box)."""
    result = linprog(-direction, A_ub=-jacobian, b_ub=values,
                     bounds=[(-TRUST_BOX, TRUST_BOX)] * 6, method="highs")
    if result.status != 0:
        return None
    slack = values + jacobian @ result.x
    order = np.argsort(slack / np.maximum(np.linalg.norm(jacobian, axis=1), 1e-300))
    chosen = order[:6]
    if np.linalg.matrix_rank(jacobian[chosen], tol=1e-9) < 6:
        return None
    return np.sort(chosen)


@dataclass(frozen=True)
class VertexCandidates:
    """Vertices (six active constraints) and edge points (five) of the feasible set.

    Attributes:
        vertices: ``(k, 6)`` feasible distinct vertex poses [m, rad].
        vertex_active: ``(k, 6)`` indices of the active constraints of each vertex.
        edges: ``(e, 6)`` feasible edge points [m, rad].
        labels: names of the constraints (``vertex_active`` indexes them).
        attempts: active sets tried.
    """

    vertices: FloatArray
    vertex_active: np.ndarray
    edges: FloatArray
    labels: tuple[str, ...]
    attempts: int

    @property
    def poses(self) -> FloatArray:
        return np.vstack([self.vertices, self.edges])

    def __repr__(self) -> str:
        return (f"VertexCandidates({self.vertices.shape[0]} vertices, {self.edges.shape[0]} "
                f"edge points, {self.attempts} active sets tried)")


def _distinct(poses: FloatArray, scale: FloatArray, tolerance: float = 1e-6) -> np.ndarray:
    """Indices of the first occurrence of each pose (``tolerance`` dimensionless)."""
    if poses.shape[0] == 0:
        return np.zeros(0, dtype=int)
    _, first = np.unique(np.round(poses / scale / tolerance), axis=0, return_index=True)
    return np.sort(first)


def vertex_poses(platform, target: int = 60, seed: int = 0, stroke_margin: float = 0.0,
                 max_attempts: int = 600, edges: bool = True) -> VertexCandidates:
    """Vertices (and edge points) of the feasible set, until ``target`` distinct vertices are
    found or ``max_attempts`` active sets were tried (module docstring)."""
    constraints = Constraints.of(platform, stroke_margin)
    home_conditioning = float(platform.conditioning(platform.geometry.home_pose[None])[0])
    rng = np.random.default_rng(seed)
    found: list[FloatArray] = []
    found_active: list[np.ndarray] = []
    found_starts: list[FloatArray] = []
    attempts = 0
    batch = 60
    pool = random_feasible_poses(platform, max_attempts, seed=int(rng.integers(2**31)))
    while attempts < max_attempts and len(found) < target:
        starts = pool[attempts:attempts + batch]
        batch = starts.shape[0]
        if batch == 0:
            break
        z0 = starts / constraints.scale
        values = constraints.values(starts)
        jacobians = constraints.jacobian(z0)
        active, kept = [], []
        for k in range(batch):
            direction = rng.normal(size=6)
            chosen = _lp_active_set(values[k], jacobians[k], direction / np.linalg.norm(direction))
            if chosen is not None:
                active.append(chosen)
                kept.append(k)
        attempts += batch
        if not kept:
            continue
        active_array = np.array(active)
        z, ok = solve_active(constraints, z0[kept], active_array,
                             np.full(active_array.shape, ACTIVE_OFFSET))
        poses = z * constraints.scale
        ok &= np.all(np.isfinite(poses), axis=1)
        if ok.any():
            ok[ok] = platform.is_feasible(poses[ok])
        if ok.any():
            ok[ok] = platform.conditioning(poses[ok]) >= MIN_CONDITIONING * home_conditioning
        found.extend(poses[ok])
        found_active.extend(active_array[ok])
        found_starts.extend(z0[kept][ok])
    vertices = np.array(found).reshape(-1, 6)
    keep = _distinct(vertices, constraints.scale)
    vertices, vertex_active = vertices[keep], np.array(found_active, dtype=int).reshape(-1, 6)[keep]
    starts = np.array(found_starts).reshape(-1, 6)[keep]
    edge_poses = np.zeros((0, 6))
    if edges and vertices.shape[0]:
        released = rng.integers(6, size=vertices.shape[0])
        start_values = constraints.values(starts * constraints.scale)
        rows = np.arange(vertices.shape[0])
        targets = np.full(vertex_active.shape, ACTIVE_OFFSET)
        targets[rows, released] = 0.5 * start_values[rows, vertex_active[rows, released]]
        z, ok = solve_active(constraints, vertices / constraints.scale, vertex_active, targets)
        edge_poses = z[ok] * constraints.scale
        if edge_poses.shape[0]:
            edge_poses = edge_poses[platform.is_feasible(edge_poses)]
        if edge_poses.shape[0]:
            edge_poses = edge_poses[platform.conditioning(edge_poses)
                                    >= MIN_CONDITIONING * home_conditioning]
            edge_poses = edge_poses[_distinct(edge_poses, constraints.scale)]
    return VertexCandidates(vertices=vertices, vertex_active=vertex_active, edges=edge_poses,
                            labels=constraints.labels, attempts=attempts)
