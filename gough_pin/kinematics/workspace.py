r"""The feasible workspace found from the feasible set itself, whatever the home pose.

The workspace of a Gough platform is the image of the reading box
:math:`[L_{\min}, L_{\max}]^6` under forward kinematics (on the working assembly branch), cut by
the joint cones, the leg-leg clearance and the controller's pose limits.  So it is explored
from the readings, not from the home pose:

1. seeded uniform reading vectors, the 64 stroke-end corners and the home readings are solved
   by batched forward kinematics from the home pose along straight continuation paths in
   reading space (which keeps the working branch); the feasible solutions are kept;
2. each coordinate's extreme samples are pushed outward along that coordinate by bisection
   (to a resolution relative to the extent found), so the extent is not limited by sampling;
3. the per-coordinate extent of what was found is :attr:`Workspace.limits`, and
   :attr:`Workspace.box` is that extent widened by a margin on each side, clipped to the pose
   limits (bounds for local searches);
4. for rejection sampling, a tighter region: in coordinates made dimensionless (positions
   over the length scale, angles in rad), the ellipsoid
   :math:`\{z : \|C^{-1}(z - c)\| \le r\}` with :math:`c` the mean and :math:`CC^T` the
   covariance of the feasible samples, and :math:`r` the largest radius of a sample (the
   farthest ones pushed out radially as in step 2) times ``1 + margin``.  Uniform draws in it
   are uniform on the workspace it holds; on the bundled platform 2.6 % of them are feasible
   against 0.4 % in the bounding box (every one of 7780 feasible box draws fell inside the
   ellipsoid before the margin).

Unlike bisection along the axes from home this sees a workspace whose home pose sits at a
stroke end (where moving one coordinate alone may be infeasible at once) and reports the whole
projected extent, not one connected piece of an axis.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike

from gough_pin.errors import DesignError
from gough_pin.kinematics.geometry import Geometry
from gough_pin.pose import FloatArray


class ExplorablePlatform(Protocol):
    """What the exploration needs of a platform (:class:`gough_pin.kinematics.platform.Platform` has
    it): a protocol rather than an import, because the platform caches its workspace and so imports
    this module; importing it back would make the two modules one import cycle."""

    @property
    def geometry(self) -> Geometry: ...

    def inverse_kinematics(self, poses: ArrayLike) -> FloatArray: ...

    def solve_by_continuation(self, readings: ArrayLike, guess: ArrayLike | None = None,
                              steps: int = 4) -> Any: ...

    def is_feasible(self, poses: ArrayLike) -> Any: ...

    def feasibility(self, poses: ArrayLike) -> Any: ...

#: Relative resolution of the refined extents (fraction of each coordinate's extent).
EXTENT_RESOLUTION = 1e-4


@dataclass(frozen=True)
class Workspace:
    """What an exploration found.

    Attributes:
        poses: ``(n, 6)`` feasible poses found (m, rad).
        limits: ``(6, 2)`` ``[min, max]`` of each coordinate over the feasible set found.
        extremes: ``(6, 2, 6)`` a feasible pose reaching each of those limits.
        box: ``(6, 2)`` ``limits`` widened by ``margin`` of each extent per side, clipped to
            the controller's pose limits.
        scale: ``(6,)`` units of the dimensionless coordinates (length scale for x, y, z;
            1 rad for angles).
        center: ``(6,)`` mean of the feasible samples, dimensionless.
        shape: ``(6, 6)`` lower-triangular :math:`C` (Cholesky factor of the covariance).
        radius: the sampling ellipsoid's radius :math:`r` (margin included).
        seed, samples: how it was explored.
    """

    poses: FloatArray
    limits: FloatArray
    extremes: FloatArray
    box: FloatArray
    scale: FloatArray
    center: FloatArray
    shape: FloatArray
    radius: float
    seed: int
    samples: int

    def draw(self, rng: np.random.Generator, count: int) -> FloatArray:
        """``count`` poses uniform in the sampling ellipsoid (feasible or not)."""
        directions = rng.normal(size=(count, 6))
        directions /= np.linalg.norm(directions, axis=1, keepdims=True)
        radii = self.radius * rng.uniform(size=(count, 1)) ** (1.0 / 6.0)
        return (self.center + (directions * radii) @ self.shape.T) * self.scale

    def radii(self, poses: FloatArray) -> FloatArray:
        r"""Ellipsoidal radius :math:`\|C^{-1}(z - c)\|` of poses ``(n, 6)``."""
        local = np.linalg.solve(self.shape, (poses / self.scale - self.center).T).T
        return np.linalg.norm(local, axis=1)

    def __repr__(self) -> str:
        return (f"Workspace({self.poses.shape[0]} feasible poses from {self.samples} reading "
                f"samples, seed {self.seed})")


def _push_out(platform: ExplorablePlatform, pose: FloatArray, direction: FloatArray, scale: float
              ) -> float:
    """Largest ``t >= 0`` with ``pose + t * direction`` feasible, from ``t = 0`` (bracketing
    from ``scale`` by doubling, then bisection to :data:`EXTENT_RESOLUTION` of ``scale``)."""
    low, high = 0.0, scale
    for _ in range(40):  # bracket the boundary
        if not platform.is_feasible(pose + high * direction):
            break
        low, high = high, 2.0 * high
    else:
        return low
    while high - low > EXTENT_RESOLUTION * scale:
        mid = 0.5 * (low + high)
        if platform.is_feasible(pose + mid * direction):
            low = mid
        else:
            high = mid
    return low


def _extents(platform: ExplorablePlatform, poses: FloatArray, floor: FloatArray
             ) -> tuple[FloatArray, FloatArray]:
    """``(6, 2)`` extent of each coordinate over ``poses``, each extreme sample pushed out
    along its axis, and the ``(6, 2, 6)`` feasible poses that reach those extremes."""
    extents = np.stack([poses.min(axis=0), poses.max(axis=0)], axis=1)
    extremes = np.empty((6, 2, 6))
    for k in range(6):
        step = 0.05 * max(extents[k, 1] - extents[k, 0], floor[k])
        for side, sign in enumerate((-1.0, 1.0)):
            pose = poses[np.argmin(poses[:, k]) if side == 0 else np.argmax(poses[:, k])]
            direction = np.zeros(6)
            direction[k] = sign
            extremes[k, side] = pose + _push_out(platform, pose, direction, step) * direction
            extents[k, side] = extremes[k, side, k]
    return extents, extremes


def explore_workspace(platform: ExplorablePlatform, samples: int = 3000, seed: int = 0,
                      margin: float = 0.05, continuation_steps: int = 4) -> Workspace:
    """Explore the feasible workspace (module docstring); raises :class:`DesignError` when
    nothing feasible is found (not even the home pose)."""
    geometry = platform.geometry
    low, high = geometry.reading_range
    rng = np.random.default_rng(seed)
    corners = np.array(list(itertools.product([low, high], repeat=6)))
    targets = np.vstack([platform.inverse_kinematics(geometry.home_pose)[None], corners,
                         rng.uniform(low, high, size=(samples, 6))])
    result = platform.solve_by_continuation(targets, steps=continuation_steps)
    solved = result.poses[result.converged]
    poses = solved[platform.is_feasible(solved)] if solved.size else solved
    if poses.shape[0] == 0:
        raise DesignError(
            "the workspace exploration found no feasible pose, not even the home pose: check "
            f"the geometry's home pose, cones, leg diameter and pose limits "
            f"({platform.feasibility(geometry.home_pose).violations()})")
    scale = np.array([geometry.length_scale_m] * 3 + [1.0] * 3)
    floor = 1e-6 * scale
    limits, extremes = _extents(platform, poses, floor)
    width = limits[:, 1] - limits[:, 0]
    box = limits + np.stack([-margin * width, margin * width], axis=1)
    pose_box = geometry.home_pose[:, None] + geometry.pose_limits
    box = np.stack([np.maximum(box[:, 0], pose_box[:, 0]), np.minimum(box[:, 1], pose_box[:, 1])],
                   axis=1)
    dimensionless = poses / scale
    center = dimensionless.mean(axis=0)
    covariance = np.cov(dimensionless.T) if poses.shape[0] > 1 else np.zeros((6, 6))
    shape = np.linalg.cholesky(covariance + 1e-12 * np.eye(6))
    local = np.linalg.solve(shape, (dimensionless - center).T).T
    radii = np.linalg.norm(local, axis=1)
    radius = float(radii.max())
    for index in np.argsort(radii)[::-1][:20]:  # push the farthest samples out radially
        direction = (local[index] / max(radii[index], 1e-300)) @ shape.T * scale
        reach = _push_out(platform, poses[index], direction, 0.05 * max(radius, 1e-6))
        radius = max(radius, radii[index] + reach)
    return Workspace(poses=poses, limits=limits, extremes=extremes, box=box, scale=scale,
                     center=center, shape=shape, radius=(1.0 + margin) * max(radius, 1e-9),
                     seed=seed, samples=samples)
