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

**Frames a calibration leaves free** (the gauge, :mod:`gough_pin.measurement.gauge`): a
ballbar sees neither the base nor the platform frame, a pose device in an unknown frame not
the base frame, tracker points on unknown targets not the platform frame.  A rigid motion
:math:`G` of the base (:math:`a_i \to G a_i`) or :math:`H` of the platform (:math:`b_i \to H
b_i`) of the calibrated geometry is then the same fit, and :math:`\Delta L` above would
report it as a correction.  With ``unfixed_frames`` the calibrated geometry is first moved
onto the drawing over that orbit (:func:`align_to_drawing`):

.. math::
    G^* = \arg\min_G \sum_i \lVert G a_i - a^{drawing}_i \rVert^2, \qquad
    H^* = \arg\min_H \sum_i \lVert H b_i - b^{drawing}_i \rVert^2

(Kabsch, each side separately since the two sums share no unknown), and
:math:`\Delta L(X) = \lVert P + R H^* b_i - G^* a_i\rVert - l_i - L_{drawing}(X)`.  Kabsch
is equivariant (moving the calibrated anchors by any :math:`G` turns :math:`G^*` into
:math:`G^* G^{-1}`), so this :math:`\Delta L` is the same for every point of the gauge orbit: it
holds only what no choice of frames explains.  Its 1σ (:func:`correction_std`) is
:math:`\sqrt{\mathrm{diag}(J C J^T)}` with :math:`J = \partial \Delta L / \partial p`
(central differences through the alignment) and :math:`C` the fit's covariance of the 42
parameters; :math:`J` vanishes on the gauge directions, so any gauge-fixed :math:`C` gives the
same figure.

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
        correction_m: ``(n, 6)`` readings minus the drawing's readings [m], or ``None``
            (with ``alignment``: of the calibrated geometry moved onto the drawing over its
            unfixed frames, module docstring).
        alignment: how the unfixed frames were moved before the comparison, or ``None``.
    """

    poses: FloatArray
    readings: FloatArray
    feasible: np.ndarray
    violations: list[list[str]]
    correction_m: FloatArray | None = None
    alignment: FrameAlignment | None = None

    @property
    def refused(self) -> np.ndarray:
        """Indices of the rows that cannot be commanded."""
        return np.flatnonzero(~self.feasible)


#: The frames a calibration may leave unfixed (module docstring).
FRAMES = ("base", "platform")


@dataclass(frozen=True)
class FrameAlignment:
    """The rigid motions that moved a calibrated geometry's unfixed frames onto the drawing's:
    ``drawing anchor ≈ rotation @ calibrated anchor + translation`` per side (identity for a
    side not in ``frames``)."""

    frames: tuple[str, ...]
    base_rotation: FloatArray
    base_translation_m: FloatArray
    platform_rotation: FloatArray
    platform_translation_m: FloatArray

    def size(self, frame: str) -> tuple[float, float]:
        """How far ``frame`` moved: the translation's norm [m] and the rotation angle [rad]."""
        rotation, translation = ((self.base_rotation, self.base_translation_m)
                                 if frame == "base" else
                                 (self.platform_rotation, self.platform_translation_m))
        cosine = np.clip((np.trace(rotation) - 1.0) / 2.0, -1.0, 1.0)
        return float(np.linalg.norm(translation)), float(np.arccos(cosine))

    def __repr__(self) -> str:
        moved = ", ".join(f"{f} {1e3 * self.size(f)[0]:.4g} mm / {1e3 * self.size(f)[1]:.4g} "
                          "mrad" for f in self.frames)
        return f"FrameAlignment({moved or 'no frame moved'})"


def _check_frames(frames: tuple[str, ...]) -> tuple[str, ...]:
    bad = [f for f in frames if f not in FRAMES]
    if bad:
        raise GoughPinError(f"unfixed frames must be among {FRAMES}, got {bad}")
    return tuple(f for f in FRAMES if f in frames)


def align_to_drawing(parameters: FloatArray, drawing: Geometry, frames: tuple[str, ...]
                     ) -> tuple[FloatArray, FrameAlignment]:
    """The 42 parameters ``[a_1, b_1, l_1, ...]`` with the base anchors (``"base"`` in
    ``frames``) and the platform anchors (``"platform"``) rigidly moved onto the drawing's by
    least squares (module docstring), and the motions."""
    from gough_pin.calibration.datums import rigid_fit

    frames = _check_frames(tuple(frames))
    per_leg = np.array(parameters, dtype=float).reshape(6, 7)
    motions = {}
    for frame, columns, target in (("base", slice(0, 3), drawing.base_anchors),
                                   ("platform", slice(3, 6), drawing.platform_anchors)):
        rotation, translation = np.eye(3), np.zeros(3)
        if frame in frames:
            rotation, translation = rigid_fit(per_leg[:, columns], target)
            per_leg[:, columns] = per_leg[:, columns] @ rotation.T + translation
        motions[frame] = (rotation, translation)
    return per_leg.reshape(-1), FrameAlignment(frames, *motions["base"], *motions["platform"])


def correction(parameters: FloatArray, drawing: Geometry, poses: FloatArray,
               frames: tuple[str, ...] = ()) -> FloatArray:
    r""":math:`\Delta L` ``(n, 6)`` [m] of the 42 ``parameters`` against ``drawing`` at
    ``poses (n, 6)``, after aligning the unfixed ``frames`` (module docstring)."""
    from gough_pin.kinematics import closed_form

    aligned = align_to_drawing(parameters, drawing, frames)[0].reshape(6, 7)
    return (closed_form.readings(poses, aligned[:, 0:3], aligned[:, 3:6], aligned[:, 6])
            - closed_form.readings(poses, drawing.base_anchors, drawing.platform_anchors,
                                   drawing.leg_offsets))


def correction_std(parameters: FloatArray, drawing: Geometry, poses: FloatArray,
                   frames: tuple[str, ...], covariance_m2: FloatArray) -> FloatArray:
    """1σ ``(n, 6)`` [m] of :func:`correction` from the fit's ``covariance_m2 (42, 42)`` of
    the parameters (module docstring; central differences of step 1e-7 length scales)."""
    parameters = np.asarray(parameters, dtype=float)
    covariance = np.asarray(covariance_m2, dtype=float)
    if covariance.shape != (42, 42) or not np.isfinite(covariance).all():
        raise GoughPinError(f"the parameter covariance must be a finite 42 x 42 matrix [m^2], "
                            f"got shape {covariance.shape}")
    step = 1e-7 * drawing.length_scale_m
    columns = []
    for k in range(42):
        delta = np.zeros(42)
        delta[k] = step
        columns.append((correction(parameters + delta, drawing, poses, frames)
                        - correction(parameters - delta, drawing, poses, frames)) / (2 * step))
    jacobian = np.stack(columns, axis=-1)  # (n, 6, 42)
    variance = np.einsum("nla,ab,nlb->nl", jacobian, covariance, jacobian)
    return np.sqrt(np.maximum(variance, 0.0))


def command_table(platform: Platform, poses: FloatArray, drawing: Geometry | None = None,
                  unfixed_frames: tuple[str, ...] = ()) -> CommandTable:
    """Readings, feasibility and (with ``drawing``) the correction for ``poses (n, 6)``;
    ``unfixed_frames``: the frames the calibration did not fix ("base", "platform"), aligned
    to the drawing's before the comparison (module docstring)."""
    batch, _ = as_pose_batch(poses, "desired poses")
    report = platform.feasibility(batch)
    feasible = report.feasible
    readings = platform.inverse_kinematics(batch)
    violations = [[] if ok else report.violations(k) for k, ok in enumerate(feasible)]
    delta = alignment = None
    if drawing is not None:
        parameters = platform.geometry.parameter_vector()
        alignment = align_to_drawing(parameters, drawing, unfixed_frames)[1] \
            if unfixed_frames else None
        delta = correction(parameters, drawing, batch, unfixed_frames)
    return CommandTable(poses=batch, readings=readings, feasible=feasible,
                        violations=violations, correction_m=delta, alignment=alignment)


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
