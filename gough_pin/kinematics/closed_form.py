r"""Closed-form inverse kinematics of a Gough platform, vectorized over poses.

With :math:`d_i = P + R\,b_i - a_i` the vector from base anchor :math:`a_i` to platform
anchor :math:`b_i` (in the base frame), leg :math:`i` has length :math:`\|d_i\|` and sensor
reading :math:`L_i = \|d_i\| - l_i` (Daney, eq. 1).  The inverse Jacobian maps the platform
twist :math:`[v, \omega]` (base frame, velocity of the platform origin) to reading rates:
row :math:`i` is :math:`[u_i^T, ((R b_i) \times u_i)^T]` with :math:`u_i = d_i/\|d_i\|`.

These functions are the fast path (one BLAS product for all poses' rotated anchors);
:mod:`gough_pin.kinematics.platform` checks them against Pinocchio.
"""

from __future__ import annotations

import numpy as np

from gough_pin.pose import FloatArray, euler_rate_matrix, rotation_matrices


def _legs_columns(
    poses: FloatArray, base_anchors: FloatArray, platform_anchors: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Leg vectors and rotated anchors as ``(n, 3, 6)`` (component, leg)."""
    n = poses.shape[0]
    rot = rotation_matrices(poses[:, 3:])
    rotated = (rot.reshape(3 * n, 3) @ platform_anchors.T).reshape(n, 3, 6)
    legs = rotated + (poses[:, :3, None] - base_anchors.T[None])
    return legs, rotated


def leg_vectors(
    poses: FloatArray, base_anchors: FloatArray, platform_anchors: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Leg vectors ``d (n, 6, 3)`` and rotated platform anchors ``R b (n, 6, 3)``, base frame."""
    legs, rotated = _legs_columns(poses, base_anchors, platform_anchors)
    return legs.transpose(0, 2, 1), rotated.transpose(0, 2, 1)


def readings(
    poses: FloatArray,
    base_anchors: FloatArray,
    platform_anchors: FloatArray,
    leg_offsets: FloatArray,
) -> FloatArray:
    """Sensor readings ``L (n, 6)`` in metres: ``|P + R b_i - a_i| - l_i``."""
    legs, _ = _legs_columns(poses, base_anchors, platform_anchors)
    squared = legs[:, 0] * legs[:, 0] + legs[:, 1] * legs[:, 1] + legs[:, 2] * legs[:, 2]
    return np.sqrt(squared) - leg_offsets[None, :]


def readings_and_inverse_jacobian(
    poses: FloatArray,
    base_anchors: FloatArray,
    platform_anchors: FloatArray,
    leg_offsets: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Readings ``(n, 6)`` and inverse Jacobians ``(n, 6, 6)`` sharing one leg computation."""
    legs, rotated = _legs_columns(poses, base_anchors, platform_anchors)
    lengths = np.sqrt(legs[:, 0] ** 2 + legs[:, 1] ** 2 + legs[:, 2] ** 2)
    units = legs / lengths[:, None, :]
    ux, uy, uz = units[:, 0], units[:, 1], units[:, 2]
    rx, ry, rz = rotated[:, 0], rotated[:, 1], rotated[:, 2]
    columns = np.empty((poses.shape[0], 6, 6))
    columns[:, 0:3] = units
    columns[:, 3] = ry * uz - rz * uy
    columns[:, 4] = rz * ux - rx * uz
    columns[:, 5] = rx * uy - ry * ux
    return lengths - leg_offsets[None, :], columns.transpose(0, 2, 1)


def inverse_jacobian(
    poses: FloatArray, base_anchors: FloatArray, platform_anchors: FloatArray
) -> FloatArray:
    """Inverse Jacobians ``(n, 6, 6)``: reading rates (m/s) = J_inv @ [v (m/s), omega (rad/s)]."""
    _, jac = readings_and_inverse_jacobian(poses, base_anchors, platform_anchors, np.zeros(6))
    return jac


#: :func:`forward_kinematics_many` stops a row after a Newton step below this (length scales,
#: rad): by quadratic convergence the error after it is of order its square, at round-off
#: (measured: the readings of 3000 poses of the bundled platform reproduced to 3.3e-16 m).
NEWTON_STEP_TOLERANCE = 1e-10
#: Longest Newton step of :func:`forward_kinematics_many` (length scales, rad).
MAX_STEP = 0.3


def forward_kinematics_many(parameters: FloatArray, targets: FloatArray, guess: FloatArray,
                            length_scale_m: float, max_iterations: int = 50
                            ) -> tuple[FloatArray, FloatArray]:
    r"""Poses ``(T, N, 6)`` of ``T`` robots (parameters ``(T, 42)``, leg by leg
    ``[a, b, l]``) at reading vectors ``targets`` (``(N, 6)`` or ``(T, N, 6)``), by Newton
    from ``guess`` (``(N, 6)`` or ``(T, N, 6)``) on :math:`L(X) - L^* = 0` with
    :math:`\partial L / \partial X = J_{inv}\,\mathrm{diag}(I, E(q))`.  Also returns the final
    reading residuals ``(T, N)`` [m] at the returned poses.  Each row iterates until its own
    step falls below :data:`NEWTON_STEP_TOLERANCE` times the length scale (and in rad), takes
    that step and stops (so a row's answer does not depend on the others in the batch; Newton
    converges quadratically, so the error after it is at round-off); rows that have not
    converged after ``max_iterations`` keep their last iterate."""
    per_leg = np.asarray(parameters, dtype=float).reshape(-1, 6, 7)
    trials = per_leg.shape[0]
    n = np.asarray(targets).shape[-2]
    goal = np.broadcast_to(targets, (trials, n, 6)).reshape(-1, 6)
    poses = np.array(np.broadcast_to(guess, (trials, n, 6)), dtype=float).reshape(-1, 6)
    robot = np.repeat(np.arange(trials), n)  # the robot of each flattened row
    active = np.arange(trials * n)
    everyone = True  # while every row iterates, no gathers: views and broadcasts
    for _ in range(max_iterations):
        if trials == 1:
            legs_of = per_leg  # (1, 6, 7), broadcast over the rows
        else:
            legs_of = per_leg[robot] if everyone else per_leg[robot[active]]  # (A, 6, 7)
        x = poses if everyone else poses[active]
        rot = rotation_matrices(x[:, 3:])
        rotated = legs_of[:, :, 3:6] @ rot.swapaxes(1, 2)  # R b_i (A, 6, 3)
        legs = rotated + x[:, None, :3] - legs_of[:, :, 0:3]
        lengths = np.sqrt(np.einsum("aki,aki->ak", legs, legs))
        units = legs / lengths[..., None]
        error = lengths - legs_of[:, :, 6] - (goal if everyone else goal[active])
        jac = np.empty((len(active), 6, 6))
        jac[..., :3] = units
        jac[..., 3:] = _cross(rotated, units) @ euler_rate_matrix(x[:, 3:])
        try:
            step = np.linalg.solve(jac, -error[..., None])[..., 0]
        except np.linalg.LinAlgError:  # a singular row: least squares, it stays unconverged
            finite = np.isfinite(jac).all(axis=(1, 2)) & np.isfinite(error).all(axis=1)
            step = np.zeros((len(active), 6))  # a row of NaN (a NaN robot) does not move
            step[finite] = (np.linalg.pinv(jac[finite]) @ -error[finite][..., None])[..., 0]
        step = np.where(np.isfinite(step), step, 0.0)
        # a step longer than MAX_STEP (positions over the length scale, angles in rad) is cut
        # to that length: far from the solution undamped Newton can leap to another branch or
        # diverge (a 2.8 m octahedral rig 20 mm off its drawing did); near it nothing changes
        position_step = np.abs(step[:, :3]).max(axis=1)
        angle_step = np.abs(step[:, 3:]).max(axis=1)
        size = np.maximum(position_step / length_scale_m, angle_step)
        step *= np.minimum(1.0, MAX_STEP / np.maximum(size, 1e-300))[:, None]
        if everyone:
            poses += step
        else:
            poses[active] = x + step
        going = (position_step > NEWTON_STEP_TOLERANCE * length_scale_m) | (
            angle_step > NEWTON_STEP_TOLERANCE)
        if not going.any():
            break
        if not going.all():
            active, everyone = active[going], False
    poses = poses.reshape(trials, n, 6)
    rotated = per_leg[:, None, :, 3:6] @ rotation_matrices(poses.reshape(-1, 6)[:, 3:]).reshape(
        trials, n, 3, 3).swapaxes(2, 3)  # (T, N, 6, 3)
    lengths = np.linalg.norm(rotated + poses[:, :, None, :3] - per_leg[:, None, :, 0:3], axis=3)
    residual = np.abs(lengths - per_leg[:, None, :, 6] - goal.reshape(trials, n, 6)).max(axis=2)
    return poses, residual


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """Cross products of stacked vectors ``(..., 3)`` (``np.cross`` without its checks)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def inverse_jacobian_many(poses: FloatArray, base_anchors: FloatArray,
                          platform_anchors: FloatArray) -> FloatArray:
    """:func:`inverse_jacobian` of ``T`` robots at once: poses ``(T, n, 6)``, anchors
    ``(T, 6, 3)`` -> ``(T, n, 6, 6)`` (rows :math:`[u_i^T, ((R b_i) \\times u_i)^T]`)."""
    trials, n = poses.shape[:2]
    rot = rotation_matrices(poses.reshape(-1, 6)[:, 3:]).reshape(trials, n, 3, 3)
    rotated = np.einsum("tnij,tkj->tnki", rot, platform_anchors)  # (T, n, 6, 3)
    legs = rotated + poses[:, :, None, :3] - base_anchors[:, None]
    units = legs / np.linalg.norm(legs, axis=3, keepdims=True)
    return np.concatenate([units, np.cross(rotated, units)], axis=3)
