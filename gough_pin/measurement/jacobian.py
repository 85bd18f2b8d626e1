r"""Parameter Jacobian of the inverse-method constraints (Daney, eqs. 5-7).

For leg :math:`i` and pose :math:`j`, with :math:`d_{ij} = P_j + R_j b_i - a_i`, the constraint
is taken with a factor one half,

.. math::  F_{ij} = \tfrac12\left(\|d_{ij}\|^2 - (L_{ij} + l_i)^2\right),

so that its gradient with respect to :math:`p_i = [a_i, b_i, l_i]` is exactly Daney's eq. 6:

.. math::  \frac{\partial F_{ij}}{\partial p_i} =
           \left[-d_{ij}^T,\; (R_j^T d_{ij})^T,\; -(L_{ij} + l_i)\right].

Units: :math:`F` is in m², the parameters in m, so every Jacobian entry is in m.  The
observability indices O2-O4 depend on this scaling (O1 and D-optimality do not, up to a
constant).  The 6N x 42 Jacobian of a pose set is block diagonal: leg :math:`i`'s rows depend
only on its own 7 parameters (eq. 7).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import block_diag

from gough_pin.kinematics import closed_form
from gough_pin.kinematics.geometry import N_LEGS, Geometry
from gough_pin.pose import FloatArray, euler_rate_matrix, rotation_matrices


def leg_jacobians(
    geometry: Geometry, poses: FloatArray, readings: FloatArray | None = None
) -> FloatArray:
    """Per-leg Jacobians ``(6, N, 7)`` of poses ``(N, 6)``; ``readings (N, 6)`` default to the
    geometry's own inverse kinematics (then :math:`L + l = \\|d\\|`)."""
    legs, _ = closed_form.leg_vectors(poses, geometry.base_anchors, geometry.platform_anchors)
    rot = rotation_matrices(poses[:, 3:])
    if readings is None:
        lengths = np.linalg.norm(legs, axis=2)
    else:
        lengths = readings + geometry.leg_offsets[None, :]
    jac = np.empty((N_LEGS, poses.shape[0], 7))
    jac[:, :, 0:3] = -legs.transpose(1, 0, 2)
    jac[:, :, 3:6] = np.einsum("nji,nkj->kni", rot, legs)
    jac[:, :, 6] = -lengths.T
    return jac


def stacked_jacobian(leg_blocks: FloatArray) -> FloatArray:
    """The block-diagonal ``(6N, 42)`` Jacobian (eq. 7) from per-leg blocks ``(6, N, 7)``."""
    return block_diag(*leg_blocks)


def pose_major_rows(leg_blocks: FloatArray) -> FloatArray:
    """Per-leg rows ``(..., 6, N, 7)`` -> ``(..., N, 6, 42)``: row ``i`` of pose ``j`` is leg
    ``i``'s row placed in its 7 of the 42 columns (the rows the joint estimator whitens pose
    by pose)."""
    *lead, n_legs, n_poses, width = leg_blocks.shape
    full = np.zeros((*lead, n_poses, n_legs, n_legs * width))
    for leg in range(n_legs):
        full[..., :, leg, width * leg:width * (leg + 1)] = leg_blocks[..., leg, :, :]
    return full


def parameter_jacobian(
    geometry: Geometry, poses: FloatArray, readings: FloatArray | None = None
) -> FloatArray:
    """The ``(6N, 42)`` parameter Jacobian of a pose set, rows leg by leg."""
    return stacked_jacobian(leg_jacobians(geometry, poses, readings))


def constraint_residuals(
    parameters: FloatArray, poses: FloatArray, readings: FloatArray
) -> FloatArray:
    """Residuals ``F (..., 6, N)`` for parameters ``(..., 42)``, poses and readings
    ``(..., N, 6)`` (leading batch dimensions broadcast)."""
    per_leg = parameters.reshape(*parameters.shape[:-1], N_LEGS, 7)
    a, b, offset = per_leg[..., 0:3], per_leg[..., 3:6], per_leg[..., 6]
    shape = poses.shape[:-1]
    rot = rotation_matrices(poses.reshape(-1, 6)[:, 3:]).reshape(*shape, 3, 3)
    rotated = np.einsum("...nij,...kj->...kni", rot, b)
    legs = poses[..., None, :, :3] + rotated - a[..., :, None, :]
    lengths = np.swapaxes(readings, -1, -2) + offset[..., :, None]
    return 0.5 * (np.einsum("...i,...i->...", legs, legs) - lengths**2)


def measurement_gradients(
    geometry: Geometry, poses: FloatArray, readings: FloatArray | None = None
) -> FloatArray:
    r"""Gradients ``(6, N, 7)`` of :math:`F_{ij}` w.r.t. the measurement
    :math:`m_j = [P_j, q_j, L_{ij}]`: :math:`[d^T, ((R b_i) \times d)^T E(q_j), -(L + l)]`,
    with :math:`E` the Euler-rate matrix (:math:`\delta\theta = E\,\delta q`)."""
    legs, rotated = closed_form.leg_vectors(poses, geometry.base_anchors,
                                            geometry.platform_anchors)
    if readings is None:
        lengths = np.linalg.norm(legs, axis=2)
    else:
        lengths = readings + geometry.leg_offsets[None, :]
    rate = euler_rate_matrix(poses[:, 3:])
    grad = np.empty((N_LEGS, poses.shape[0], 7))
    grad[:, :, 0:3] = legs.transpose(1, 0, 2)
    grad[:, :, 3:6] = np.einsum("nki,nij->knj", np.cross(rotated, legs), rate)
    grad[:, :, 6] = -lengths.T
    return grad
