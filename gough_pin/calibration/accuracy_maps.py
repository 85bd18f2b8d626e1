r"""Predicted pose accuracy on a grid of workspace poses, before and after a calibration.

A parameter covariance :math:`C` (42x42, m²) maps to the covariance of the pose the robot
reaches when commanded by readings, :math:`\Sigma_X = A_X C A_X^T` with
:math:`A_X = J_{inv}^{-1} D` (:func:`gough_pin.measurement.accuracy.pose_error_maps`), in twist
coordinates :math:`[\delta P\ (m), \delta\theta\ (rad)]`.  The maps show

.. math::  \sigma_P(X) = \sqrt{\mathrm{tr}\,\Sigma_X[:3, :3]}, \qquad
           \sigma_\theta(X) = \sqrt{\mathrm{tr}\,\Sigma_X[3:, 3:]},

the RMS position and orientation error (the square root of the sum of the three variances)
at each pose of a horizontal grid in the home orientation, at the home height or at the
explored workspace's median height, whichever has more feasible grid poses (a home at a
stroke end leaves almost no room at its own height), with
:math:`C` the prior (the drawing's tolerance: "before") and the posterior ("after").
Poses outside the feasible workspace are ``nan``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gough_pin.kinematics.platform import Platform
from gough_pin.measurement.accuracy import pose_error_maps
from gough_pin.pose import FloatArray

#: Grid points per axis.
GRID_POINTS = 25


@dataclass(frozen=True)
class AccuracyMaps:
    """Position and orientation std on an x-y grid (module docstring).

    Attributes:
        x_m, y_m: grid axes ``(nx,)``, ``(ny,)`` [m, base frame].
        z_m: the grid's height [m] (module docstring); ``orientation_rad``: its orientation
            (the home's).
        position_std_m: ``{"before": (ny, nx), "after": (ny, nx)}`` [m], ``nan`` outside the
            workspace; ``"before"`` is absent without a prior.
        orientation_std_rad: the same for orientation [rad].
    """

    x_m: FloatArray
    y_m: FloatArray
    z_m: float
    orientation_rad: FloatArray
    position_std_m: dict[str, FloatArray]
    orientation_std_rad: dict[str, FloatArray]

    def statistics(self) -> dict[str, dict[str, float]]:
        """Mean and max over the feasible grid poses of each map."""
        stats = {}
        for label, maps in (("position_std_m", self.position_std_m),
                            ("orientation_std_rad", self.orientation_std_rad)):
            for when, values in maps.items():
                finite = values[np.isfinite(values)]
                if finite.size:
                    stats[f"{label}_{when}"] = {"mean": float(finite.mean()),
                                                "max": float(finite.max()),
                                                "poses": int(finite.size)}
        return stats


def pose_std(platform: Platform, poses: FloatArray, covariance_m2: FloatArray
             ) -> tuple[FloatArray, FloatArray]:
    """Position [m] and orientation [rad] std (module docstring) at ``poses (n, 6)`` for the
    parameter covariance ``(42, 42)``."""
    maps = pose_error_maps(platform, np.atleast_2d(poses))
    sigma = np.einsum("nra,ab,nsb->nrs", maps, covariance_m2, maps)
    position = np.sqrt(np.einsum("nii->n", sigma[:, :3, :3]))
    orientation = np.sqrt(np.einsum("nii->n", sigma[:, 3:, 3:]))
    return position, orientation


def accuracy_maps(platform: Platform, after_m2: FloatArray, before_m2: FloatArray | None,
                  points: int = GRID_POINTS, samples: int = 3000, seed: int = 0) -> AccuracyMaps:
    """The maps over an x-y grid spanning the explored workspace's x and y extent at the home
    height and orientation (``samples``, ``seed``: the workspace exploration)."""
    workspace = platform.workspace(samples=samples, seed=seed)
    limits = workspace.limits
    x = np.linspace(limits[0, 0], limits[0, 1], points)
    y = np.linspace(limits[1, 0], limits[1, 1], points)
    grid_x, grid_y = np.meshgrid(x, y)
    best = None
    for height in (platform.geometry.home_pose[2], float(np.median(workspace.poses[:, 2]))):
        home = platform.geometry.home_pose.copy()
        home[2] = height
        poses = np.tile(home, (grid_x.size, 1))
        poses[:, 0] = grid_x.ravel()
        poses[:, 1] = grid_y.ravel()
        feasible = platform.feasibility(poses).feasible
        if best is None or feasible.sum() > best[2].sum():
            best = (home, poses, feasible)
    home, poses, feasible = best
    position: dict[str, FloatArray] = {}
    orientation: dict[str, FloatArray] = {}
    covariances = {"after": after_m2} if before_m2 is None else {"before": before_m2,
                                                                 "after": after_m2}
    for when, covariance in covariances.items():
        p = np.full(len(poses), np.nan)
        o = np.full(len(poses), np.nan)
        if feasible.any():
            p[feasible], o[feasible] = pose_std(platform, poses[feasible], covariance)
        position[when] = p.reshape(grid_x.shape)
        orientation[when] = o.reshape(grid_x.shape)
    return AccuracyMaps(x_m=x, y_m=y, z_m=float(home[2]), orientation_rad=home[3:].copy(),
                        position_std_m=position, orientation_std_rad=orientation)
