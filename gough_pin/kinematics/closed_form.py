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

from gough_pin.pose import FloatArray, rotation_matrices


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
    converged after ``max_iterations`` keep their last iterate.

    The legs are computed component by component (:func:`_rows_legs`: arrays ``(..., 6)``
    per coordinate, the anchors broadcast over a robot's rows while every row iterates), not
    as stacks of 3-vectors and 3 x 3 products: the same arithmetic without the strided
    slices and small matrix products that cost most of the time at Monte Carlo sizes."""
    per_leg = np.asarray(parameters, dtype=float).reshape(-1, 6, 7)
    trials = per_leg.shape[0]
    n = np.asarray(targets).shape[-2]
    goal = np.broadcast_to(targets, (trials, n, 6)).reshape(-1, 6)
    poses = np.array(np.broadcast_to(guess, (trials, n, 6)), dtype=float).reshape(-1, 6)
    # the anchors by coordinate (7, T, 1, 6): a_x a_y a_z b_x b_y b_z l, broadcast over rows
    anchors = per_leg.transpose(2, 0, 1)[:, :, None, :]
    robot = np.repeat(np.arange(trials), n)  # the robot of each flattened row
    active = np.arange(trials * n)
    everyone = True  # while every row iterates, no gathers: views and broadcasts
    for _ in range(max_iterations):
        if everyone:
            x, legs_of, aim = poses.reshape(trials, n, 6), anchors, goal.reshape(trials, n, 6)
        else:
            x, aim = poses[active], goal[active]
            legs_of = anchors[:, 0] if trials == 1 else anchors[:, robot[active], 0]  # (7, A, 6)
        rot, (c3, s3), (rx, ry, rz), (dx, dy, dz) = _rows_legs(x, legs_of)
        lengths = np.sqrt(dx * dx + dy * dy + dz * dz)
        ux, uy, uz = dx / lengths, dy / lengths, dz / lengths
        error = lengths - legs_of[6] - aim
        # dL/d[P, q] = [u^T, ((R b) x u)^T E(q)]: E's columns are R e_x, R_z e_y, e_z
        kx, ky, kz = ry * uz - rz * uy, rz * ux - rx * uz, rx * uy - ry * ux
        jac = np.stack([ux, uy, uz, kx * rot[0] + ky * rot[3] + kz * rot[6], ky * c3 - kx * s3,
                        kz], axis=-1).reshape(-1, 6, 6)
        error = error.reshape(-1, 6)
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
    _, _, _, (dx, dy, dz) = _rows_legs(poses, anchors)  # the readings at the answers
    lengths = np.sqrt(dx * dx + dy * dy + dz * dz)
    residual = np.abs(lengths - anchors[6] - goal.reshape(trials, n, 6)).max(axis=2)
    return poses, residual


def _rows_legs(poses: FloatArray, anchors: FloatArray
               ) -> tuple[tuple[FloatArray, ...], tuple[FloatArray, FloatArray],
                          tuple[FloatArray, ...], tuple[FloatArray, ...]]:
    r"""For poses ``(..., 6)`` and anchors by coordinate ``(7, ..., 6)`` (broadcastable:
    :math:`a_x, a_y, a_z, b_x, b_y, b_z, l`): the entries of :math:`R`
    (:func:`~gough_pin.pose.rotation_matrices`, row by row) and :math:`\cos q_3, \sin q_3`,
    ``(..., 1)`` each; the rotated platform anchors :math:`R b` and the leg vectors
    :math:`P + R b - a`, each as three coordinate arrays ``(..., 6)``."""
    angles = poses[..., 3:, None]  # (..., 3, 1): each angle broadcast over the six legs
    c, s = np.cos(angles), np.sin(angles)
    c1, c2, c3 = c[..., 0, :], c[..., 1, :], c[..., 2, :]
    s1, s2, s3 = s[..., 0, :], s[..., 1, :], s[..., 2, :]
    s2c1, s2s1 = s2 * c1, s2 * s1
    # R = Rz(q3) Ry(q2) Rx(q1)
    rot = (c3 * c2, c3 * s2s1 - s3 * c1, c3 * s2c1 + s3 * s1,
           s3 * c2, s3 * s2s1 + c3 * c1, s3 * s2c1 - c3 * s1,
           -s2, c2 * s1, c2 * c1)
    bx, by, bz = anchors[3], anchors[4], anchors[5]
    rx = rot[0] * bx + rot[1] * by + rot[2] * bz
    ry = rot[3] * bx + rot[4] * by + rot[5] * bz
    rz = rot[6] * bx + rot[7] * by + rot[8] * bz
    legs = (rx + (poses[..., 0:1] - anchors[0]), ry + (poses[..., 1:2] - anchors[1]),
            rz + (poses[..., 2:3] - anchors[2]))
    return rot, (c3, s3), (rx, ry, rz), legs


def leg_lengths_many(parameters: FloatArray, poses: FloatArray) -> FloatArray:
    """Leg lengths :math:`\\lVert P + R b_i - a_i \\rVert` ``(T, n, 6)`` of ``T`` robots
    (parameters ``(T, 42)``) at their poses ``(T, n, 6)``."""
    anchors = np.asarray(parameters, dtype=float).reshape(-1, 6, 7).transpose(2, 0, 1)[
        :, :, None, :]  # (7, T, 1, 6)
    _, _, _, (dx, dy, dz) = _rows_legs(poses, anchors)
    return np.sqrt(dx * dx + dy * dy + dz * dz)


def leg_jacobians_many(poses: FloatArray, parameters: FloatArray
                       ) -> tuple[FloatArray, FloatArray]:
    r"""The inverse Jacobians ``(T, n, 6, 6)`` of ``T`` robots (parameters ``(T, 42)``) at
    their poses ``(T, n, 6)`` (rows :math:`[u_i^T, ((R b_i) \times u_i)^T]`), and the unit
    leg vectors in the platform frame :math:`R^T u_i` ``(T, n, 6, 3)`` (the closures'
    derivatives in the platform anchors), from one computation of the legs."""
    anchors = np.asarray(parameters, dtype=float).reshape(-1, 6, 7).transpose(2, 0, 1)[
        :, :, None, :]  # (7, T, 1, 6)
    rot, _, (rx, ry, rz), (dx, dy, dz) = _rows_legs(poses, anchors)
    lengths = np.sqrt(dx * dx + dy * dy + dz * dz)
    ux, uy, uz = dx / lengths, dy / lengths, dz / lengths
    inverse = np.stack([ux, uy, uz, ry * uz - rz * uy, rz * ux - rx * uz, rx * uy - ry * ux],
                       axis=-1)
    body = np.stack([rot[0] * ux + rot[3] * uy + rot[6] * uz,
                     rot[1] * ux + rot[4] * uy + rot[7] * uz,
                     rot[2] * ux + rot[5] * uy + rot[8] * uz], axis=-1)
    return inverse, body


def inverse_jacobian_many(poses: FloatArray, base_anchors: FloatArray,
                          platform_anchors: FloatArray) -> FloatArray:
    r""":func:`inverse_jacobian` of ``T`` robots at once: poses ``(T, n, 6)``, anchors
    ``(T, 6, 3)`` -> ``(T, n, 6, 6)`` (rows :math:`[u_i^T, ((R b_i) \times u_i)^T]`)."""
    parameters = np.concatenate([base_anchors, platform_anchors,
                                 np.zeros(base_anchors.shape[:2] + (1,))], axis=2)
    return leg_jacobians_many(poses, parameters)[0]
