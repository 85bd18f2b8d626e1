r"""The pose convention of gough_pin.

A pose is :math:`X = [x, y, z, q_1, q_2, q_3]` in metres and radians: the position
:math:`P` of the platform frame's origin in the base frame and the orientation

.. math::  R = R_z(q_3)\,R_y(q_2)\,R_x(q_1)

(extrinsic x-y-z Euler angles, identical to ``scipy.spatial.transform.Rotation.from_euler
('xyz', [q1, q2, q3])``).  Every API takes one pose ``(6,)`` or a batch ``(n, 6)``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gough_pin.errors import PoseError

FloatArray = NDArray[np.float64]


def as_pose_batch(poses: ArrayLike, name: str = "pose") -> tuple[FloatArray, bool]:
    """Return ``poses`` as an ``(n, 6)`` float array and whether the input was a single pose.

    Raises :class:`PoseError` naming ``name`` on a wrong shape or a non-finite entry.
    """
    array = np.asarray(poses, dtype=float)
    single = array.ndim == 1
    batch = array[None, :] if single else array
    if batch.ndim != 2 or batch.shape[1] != 6:
        raise PoseError(
            f"{name} must have shape (6,) or (n, 6) as [x, y, z, q1, q2, q3] (m, rad); "
            f"got shape {array.shape}"
        )
    bad = ~np.isfinite(batch)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise PoseError(f"{name} row {row} column {col} is not finite ({batch[row, col]})")
    return batch, single


def rotation_matrices(angles_rad: FloatArray) -> FloatArray:
    """Rotation matrices ``(n, 3, 3)`` of ``R = Rz(q3) Ry(q2) Rx(q1)`` for angles ``(n, 3)``."""
    c = np.cos(angles_rad)
    s = np.sin(angles_rad)
    c1, c2, c3 = c[:, 0], c[:, 1], c[:, 2]
    s1, s2, s3 = s[:, 0], s[:, 1], s[:, 2]
    rot = np.empty((angles_rad.shape[0], 3, 3))
    rot[:, 0, 0] = c3 * c2
    rot[:, 0, 1] = c3 * s2 * s1 - s3 * c1
    rot[:, 0, 2] = c3 * s2 * c1 + s3 * s1
    rot[:, 1, 0] = s3 * c2
    rot[:, 1, 1] = s3 * s2 * s1 + c3 * c1
    rot[:, 1, 2] = s3 * s2 * c1 - c3 * s1
    rot[:, 2, 0] = -s2
    rot[:, 2, 1] = c2 * s1
    rot[:, 2, 2] = c2 * c1
    return rot


def euler_from_rotation(rot: FloatArray) -> FloatArray:
    """Inverse of :func:`rotation_matrices`: angles ``(n, 3)`` with ``q2`` in ``[-pi/2, pi/2]``."""
    q2 = np.arcsin(np.clip(-rot[:, 2, 0], -1.0, 1.0))
    q1 = np.arctan2(rot[:, 2, 1], rot[:, 2, 2])
    q3 = np.arctan2(rot[:, 1, 0], rot[:, 0, 0])
    return np.stack([q1, q2, q3], axis=1)


#: Below this angle (rad) :func:`rotation_vectors` uses the series of theta / sin theta.
_LOG_SERIES_RAD = 1e-4
#: Above this angle (rad) :func:`rotation_vectors` calls Pinocchio's ``log3``: near pi the
#: antisymmetric part vanishes and the axis is read from the symmetric part (below it the two
#: agree to 3e-14 rad).
_LOG_NEAR_PI_RAD = 3.0


def rotation_vectors(rot: FloatArray) -> FloatArray:
    r"""Rotation vectors ``(n, 3)`` of rotation matrices ``(n, 3, 3)`` (the logarithm
    :math:`\omega` with :math:`R = \exp([\omega]_\times)`, :math:`|\omega| \le \pi`),
    vectorised: :math:`\theta = \mathrm{atan2}(|v|/2, (\mathrm{tr} R - 1)/2)` with
    :math:`v = \mathrm{vee}(R - R^T)`, :math:`\omega = \theta v / (2 \sin\theta)`
    (:math:`1 + \theta^2/6` for the ratio near zero); rows above :data:`_LOG_NEAR_PI_RAD` go to
    ``pinocchio.log3``, which is what this equals elsewhere to round-off."""
    rot = np.asarray(rot, dtype=float)
    vee = np.stack([rot[:, 2, 1] - rot[:, 1, 2], rot[:, 0, 2] - rot[:, 2, 0],
                    rot[:, 1, 0] - rot[:, 0, 1]], axis=1)
    sine = 0.5 * np.linalg.norm(vee, axis=1)
    cosine = 0.5 * (np.trace(rot, axis1=1, axis2=2) - 1.0)
    theta = np.arctan2(sine, cosine)
    small = theta < _LOG_SERIES_RAD
    ratio = np.where(small, 1.0 + theta**2 / 6.0, theta / np.where(small, 1.0, sine))
    vectors = 0.5 * ratio[:, None] * vee
    near_pi = np.flatnonzero(theta > _LOG_NEAR_PI_RAD)
    if near_pi.size:
        import pinocchio as pin

        for row in near_pi:
            vectors[row] = pin.log3(rot[row])
    return vectors


def euler_rate_matrix(angles_rad: FloatArray) -> FloatArray:
    r"""Matrices ``E (n, 3, 3)`` with :math:`\omega = E(q)\,\dot q` (angular velocity, base frame).

    For :math:`R = R_z(q_3) R_y(q_2) R_x(q_1)`:
    :math:`\omega = \dot q_3 e_z + \dot q_2 R_z e_y + \dot q_1 R_z R_y e_x`.
    """
    q2, q3 = angles_rad[:, 1], angles_rad[:, 2]
    c2, s2, c3, s3 = np.cos(q2), np.sin(q2), np.cos(q3), np.sin(q3)
    rate = np.zeros((angles_rad.shape[0], 3, 3))
    rate[:, 0, 0] = c3 * c2
    rate[:, 1, 0] = s3 * c2
    rate[:, 2, 0] = -s2
    rate[:, 0, 1] = -s3
    rate[:, 1, 1] = c3
    rate[:, 2, 2] = 1.0
    return rate
