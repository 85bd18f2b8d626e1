r"""Workspace extents by constrained optimisation, with the constraint that stops each one.

Each axis extreme is the solution of

.. math::  \max_X\ \pm X_k \quad \text{s.t.}\quad g(X) \ge 0

with :math:`g` every feasibility margin (readings, joint cones, leg clearance, the controller's
pose limits; :meth:`gough_pin.kinematics.feasibility.FeasibilityReport.margins`, dimensionless),
solved by SLSQP in dimensionless coordinates (positions over the length scale, angles in rad) from
several starts: the home pose, the sampled exploration's extreme pose
(:func:`gough_pin.kinematics.workspace.explore_workspace`) and the extreme reached from home by
bisection along the axis.  The best feasible end point on the working assembly branch wins (forward
kinematics of its readings by continuation from home gives it back; a slightly infeasible
SLSQP end is pulled back towards its start by bisection), so the extreme is never below the
sampled one nor the line search from home.  The constraints with (near) zero margin there
are what stops it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy.optimize import minimize

from gough_pin.kinematics.feasibility import LEG_PAIRS
from gough_pin.kinematics.geometry import POSE_COORDINATES
from gough_pin.pose import FloatArray

if TYPE_CHECKING:
    from gough_pin.kinematics.platform import Platform

#: A margin (dimensionless) below this at the optimum counts as an active constraint.
ACTIVE_MARGIN = 1e-5


def margin_labels(platform: Platform) -> list[str]:
    """Names of the entries of :meth:`FeasibilityReport.margins` (its order, finite ones)."""
    g = platform.geometry
    labels = [f"leg {i + 1} reading range" for i in range(6)]
    labels += [f"leg {i + 1} base cone" for i in range(6)]
    labels += [f"leg {i + 1} platform cone" for i in range(6)]
    labels += [f"legs {i + 1}-{j + 1} clearance" for i, j in LEG_PAIRS]
    labels += [f"{name} pose limit" for name in POSE_COORDINATES]
    finite = np.concatenate([np.ones(33, dtype=bool), np.isfinite(g.pose_limits).any(axis=1)])
    return [label for label, keep in zip(labels, finite) if keep]


@dataclass(frozen=True)
class AxisExtreme:
    """One optimised extreme: ``coordinate`` (x..q3), ``side`` (min / max), the absolute
    ``value`` [m or rad], the feasible ``pose`` (6,) reaching it, the constraints active there
    (``stopped_by``) and the sampled extreme it improves on."""

    coordinate: str
    side: str
    value: float
    pose: FloatArray
    stopped_by: tuple[str, ...]
    sampled: float


@dataclass(frozen=True)
class WorkspaceExtents:
    """The 12 axis extremes, ``extremes[k][0]`` the minimum of coordinate ``k``."""

    extremes: tuple[tuple[AxisExtreme, AxisExtreme], ...]

    @property
    def limits(self) -> FloatArray:
        """``(6, 2)`` ``[min, max]`` per coordinate [m, rad]."""
        return np.array([[low.value, high.value] for low, high in self.extremes])


def _pull_back(platform: Platform, start: FloatArray, end: FloatArray) -> FloatArray:
    """The feasible point nearest ``end`` on ``[start, end]`` found by bisection (``start``
    feasible)."""
    if platform.is_feasible(end):
        return end
    low, high = 0.0, 1.0
    for _ in range(50):
        mid = 0.5 * (low + high)
        if platform.is_feasible(start + mid * (end - start)):
            low = mid
        else:
            high = mid
    return start + low * (end - start)


def _line_search(platform: Platform, pose: FloatArray, k: int, sign: float, scale: float
                 ) -> FloatArray:
    from gough_pin.kinematics.workspace import _push_out

    direction = np.zeros(6)
    direction[k] = sign
    return pose + _push_out(platform, pose, direction, scale) * direction


def _on_working_branch(platform: Platform, pose: FloatArray, scale: FloatArray) -> bool:
    """Forward kinematics of the pose's readings, by continuation from home, returns it: the
    pose is on the assembly branch the exploration (and the robot, from home) works on."""
    readings = platform.inverse_kinematics(pose[None])
    solved = platform.solve_by_continuation(readings, steps=8)
    return bool(solved.converged[0]) and float(
        np.abs((solved.poses[0] - pose) / scale).max()) < 1e-6


def optimised_extents(platform: Platform, max_iterations: int = 80) -> WorkspaceExtents:
    """Each axis extreme by SLSQP from several starts (module docstring)."""
    g = platform.geometry
    workspace = platform.workspace()
    scale = np.array([g.length_scale_m] * 3 + [1.0] * 3)
    labels = margin_labels(platform)
    width = workspace.limits[:, 1] - workspace.limits[:, 0]
    bounds_box = np.stack([workspace.limits[:, 0] - width, workspace.limits[:, 1] + width], 1)
    pose_box = g.home_pose[:, None] + g.pose_limits
    bounds_box = np.stack([np.maximum(bounds_box[:, 0], pose_box[:, 0]),
                           np.minimum(bounds_box[:, 1], pose_box[:, 1])], axis=1)
    bounds = list(map(tuple, bounds_box / scale[:, None]))

    def margins(z: FloatArray) -> FloatArray:
        return platform.feasibility(z * scale).margins(0, g.length_scale_m, g.stroke_m)

    extremes = []
    for k, name in enumerate(POSE_COORDINATES):
        pair = []
        for side, sign in ((0, -1.0), (1, 1.0)):
            starts = [g.home_pose, workspace.extremes[k, side],
                      _line_search(platform, g.home_pose, k, sign, 0.05 * max(width[k], 1e-9))]
            best = max(starts, key=lambda pose: sign * pose[k])
            for start in starts:
                gradient = -sign * np.eye(6)[k]
                result = minimize(lambda z, g=gradient: float(g @ z), start / scale,
                                  method="SLSQP", jac=lambda z, g=gradient: g, bounds=bounds,
                                  constraints=[{"type": "ineq", "fun": margins}],
                                  options={"maxiter": max_iterations, "ftol": 1e-12})
                if not np.all(np.isfinite(result.x)):
                    continue
                end = _pull_back(platform, start, result.x * scale)
                if sign * end[k] > sign * best[k] and _on_working_branch(platform, end, scale):
                    best = end
            values = margins(best / scale)
            active = tuple(labels[i] for i in np.argsort(values) if values[i] < ACTIVE_MARGIN)
            pair.append(AxisExtreme(coordinate=name, side=("min", "max")[side],
                                    value=float(best[k]), pose=best, stopped_by=active,
                                    sampled=float(workspace.limits[k, side])))
        extremes.append(tuple(pair))
    return WorkspaceExtents(tuple(extremes))
