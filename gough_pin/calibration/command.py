r"""Commanding a (calibrated) machine: the leg readings for desired poses, checked, with the
correction against the drawing and the predicted pose accuracy.

A Gough platform is driven by its six leg readings.  For a desired pose :math:`X` the readings
are the calibrated model's closed-form inverse kinematics :math:`L = \|P + R\,b_i - a_i\| -
l_i` (:meth:`~gough_pin.kinematics.platform.Platform.inverse_kinematics`), every pose checked
against the stroke, the joint cones, the leg clearance and the pose limits
(:mod:`gough_pin.kinematics.feasibility`).  This is the inverse of ``predict`` (forward kinematics:
where the machine goes at given readings).

**Correction against the drawing**: :math:`\Delta L = L_{cal}(X) - L_{drawing}(X)` per leg,
what the calibration changes in the command of each pose.

**Predicted accuracy**: the calibrated parameters :math:`\hat p` carry the covariance
:math:`C` of the fit.  Commanded at :math:`L_{cal}(X)`, the real machine (parameters
:math:`p`) reaches :math:`X + A_X (p - \hat p)` to first order, :math:`A_X` of
:func:`gough_pin.measurement.accuracy.pose_error_maps`, so the pose error has covariance
:math:`\Sigma_X = A_X C A_X^T` in twist coordinates :math:`[\delta P\ (m), \delta\theta\
(rad)]` (base frame).  :func:`predicted_pose_std` returns :math:`\sqrt{\mathrm{tr}\,
\Sigma_{PP}}` and :math:`\sqrt{\mathrm{tr}\,\Sigma_{\theta\theta}}`: the RMS position and
orientation errors; ``k`` times them is the expanded bound used in the round-trip test (k = 3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gough_pin.errors import GoughPinError
from gough_pin.kinematics.geometry import Geometry
from gough_pin.kinematics.platform import Platform
from gough_pin.pose import FloatArray, as_pose_batch


@dataclass(frozen=True)
class CommandTable:
    """Readings for ``n`` desired poses.

    Attributes:
        poses: ``(n, 6)`` the desired poses [m, rad].
        readings: ``(n, 6)`` the calibrated model's readings [m] (also for refused rows:
            what they would be).
        feasible: ``(n,)`` True where every constraint holds.
        violations: per row, what fails (empty for feasible rows).
        correction_m: ``(n, 6)`` readings minus the drawing's readings [m], or ``None``.
    """

    poses: FloatArray
    readings: FloatArray
    feasible: np.ndarray
    violations: list[list[str]]
    correction_m: FloatArray | None = None

    @property
    def refused(self) -> np.ndarray:
        """Indices of the rows that cannot be commanded."""
        return np.flatnonzero(~self.feasible)


def command_table(platform: Platform, poses: FloatArray, drawing: Geometry | None = None
                  ) -> CommandTable:
    """Readings, feasibility and (with ``drawing``) the correction for ``poses (n, 6)``."""
    batch, _ = as_pose_batch(poses, "desired poses")
    report = platform.feasibility(batch)
    feasible = report.feasible
    readings = platform.inverse_kinematics(batch)
    violations = [[] if ok else report.violations(k) for k, ok in enumerate(feasible)]
    correction = None
    if drawing is not None:
        correction = readings - Platform.from_geometry(drawing).inverse_kinematics(batch)
    return CommandTable(poses=batch, readings=readings, feasible=feasible,
                        violations=violations, correction_m=correction)


def pose_error_covariances(platform: Platform, poses: FloatArray, covariance_m2: FloatArray
                           ) -> FloatArray:
    r""":math:`\Sigma_X = A_X C A_X^T` ``(n, 6, 6)`` at ``poses`` (module docstring)."""
    from gough_pin.measurement.accuracy import pose_error_maps

    batch, _ = as_pose_batch(poses, "desired poses")
    covariance = np.asarray(covariance_m2, dtype=float)
    if covariance.shape != (42, 42) or not np.isfinite(covariance).all():
        raise GoughPinError(f"the parameter covariance must be a finite 42 x 42 matrix [m^2], "
                            f"got shape {covariance.shape}")
    maps = pose_error_maps(platform, batch)
    return np.einsum("nra,ab,nsb->nrs", maps, covariance, maps)


def predicted_pose_std(platform: Platform, poses: FloatArray, covariance_m2: FloatArray
                       ) -> tuple[FloatArray, FloatArray]:
    """RMS position error [m] and orientation error [rad] ``(n,)`` of each commanded pose
    (module docstring)."""
    sigma = pose_error_covariances(platform, poses, covariance_m2)
    position = np.sqrt(np.einsum("nii->n", sigma[:, :3, :3]))
    orientation = np.sqrt(np.einsum("nii->n", sigma[:, 3:, 3:]))
    return position, orientation


def pose_errors(reached: FloatArray, desired: FloatArray) -> tuple[FloatArray, FloatArray]:
    r"""Position error :math:`\|P - P^*\|` [m] and rotation angle of :math:`R R^{*T}` [rad]
    ``(n,)`` between reached and desired poses ``(n, 6)``."""
    from gough_pin.pose import rotation_matrices

    position = np.linalg.norm(reached[:, :3] - desired[:, :3], axis=1)
    relative = rotation_matrices(reached[:, 3:]) @ np.transpose(
        rotation_matrices(desired[:, 3:]), (0, 2, 1))
    skew = relative - np.transpose(relative, (0, 2, 1))
    sine = 0.5 * np.linalg.norm(np.stack([skew[:, 2, 1], skew[:, 0, 2], skew[:, 1, 0]], 1), axis=1)
    cosine = (np.einsum("nii->n", relative) - 1.0) / 2.0
    return position, np.arctan2(sine, cosine)  # precise for small angles, unlike arccos
