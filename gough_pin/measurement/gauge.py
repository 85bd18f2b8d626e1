r"""Gauge freedoms of the forward method, and the convention that fixes them.

Some motions of the unknowns change no measurement at all (exactly, not to first order):

* **base frame against device frame** (when the device frame is unknown): move the base frame
  by a rigid :math:`G`: :math:`a_i \to G a_i`, :math:`{}^DT_0 \to {}^DT_0 G^{-1}`; the
  mechanism moves with its base, the device sees the same;
* **platform frame against the targets** (when the targets are unknown, points device):
  :math:`b_i \to H b_i`, :math:`t_j \to H t_j`; the forward kinematics becomes
  :math:`X H^{-1}` and every target :math:`X H^{-1} H t_j` stays where it was.

In general (the instrument protocol, :mod:`gough_pin.measurement.devices`): a base-frame motion
moves the base anchors and the instrument's base-side unknowns (a device frame, a ballbar's
table balls), a platform-frame motion the platform anchors and its platform-side unknowns
(targets, the platform ball); each exists when that side's unknowns are estimated.

**Convention**: the estimate's correction is kept orthogonal to these motions in the
prior-scaled metric (:math:`\Delta\theta = S N z` with :math:`N` an orthonormal basis of the
complement of :math:`S^{-1} G`), i.e. the base frame is the one in which the base anchors moved
least from the drawing, and the platform frame the one in which the platform anchors and the
targets moved least.  :func:`align` puts another solution (a simulated truth) in the same gauge
before comparing parameters.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from scipy.linalg import null_space

from gough_pin.kinematics.geometry import N_LEGS
from gough_pin.measurement.devices import rigid_point_motion
from gough_pin.measurement.forward_model import ForwardModel
from gough_pin.pose import FloatArray

#: Step of the central differences of the (exact, nonlinear) gauge motions.
GAUGE_STEP = 1e-6


def _moved(model: ForwardModel, theta: FloatArray, base_twist: FloatArray | None,
           platform_twist: FloatArray | None) -> FloatArray:
    """:math:`\\theta` after the base-frame motion ``exp(base_twist)`` and the platform-frame
    motion ``exp(platform_twist)`` (module docstring)."""
    layout = model.layout
    out = theta.copy()
    g = out[layout.geometry].reshape(N_LEGS, 7)
    if base_twist is not None:
        motion = pin.exp6(base_twist)
        g[:, 0:3] = g[:, 0:3] @ motion.rotation.T + motion.translation
        if layout.device_frame:  # the instrument's base-side unknowns move with the base
            out[layout.frame_slice] = model.device.move_base_unknowns(
                out[layout.frame_slice], motion)
    if platform_twist is not None:
        motion = pin.exp6(platform_twist)
        g[:, 3:6] = g[:, 3:6] @ motion.rotation.T + motion.translation
        if layout.targets:
            out[layout.target_slice] = model.device.move_platform_unknowns(
                out[layout.target_slice], motion)
    out[layout.geometry] = g.reshape(-1)
    return out


def gauge_basis(model: ForwardModel, theta: FloatArray) -> FloatArray:
    """Directions ``(p, g)`` of the gauge motions at :math:`\\theta` (0, 6 or 12 columns)."""
    columns = []
    kinds = []
    if model.layout.device_frame:
        kinds.append("base")
    if model.layout.targets:
        kinds.append("platform")
    for kind in kinds:
        for k in range(6):
            step = np.zeros(6)
            step[k] = GAUGE_STEP
            plus = _moved(model, theta, step if kind == "base" else None,
                          step if kind == "platform" else None)
            minus = _moved(model, theta, -step if kind == "base" else None,
                           -step if kind == "platform" else None)
            columns.append((plus - minus) / (2 * GAUGE_STEP))
    return np.stack(columns, axis=1) if columns else np.zeros((len(theta), 0))


def free_directions(model: ForwardModel, theta: FloatArray, scale: FloatArray) -> FloatArray:
    """Orthonormal ``(p, p - g)`` basis :math:`N` of the scaled complement of the gauge."""
    basis = gauge_basis(model, theta)
    if basis.shape[1] == 0:
        return np.eye(len(theta))
    return null_space((basis / scale[:, None]).T)


def align(model: ForwardModel, theta: FloatArray, reference: FloatArray) -> FloatArray:
    """``theta`` moved along its gauge to be closest to ``reference`` in the geometry, frame
    and target coordinates: the same robot and device, described in the reference's frames
    (:func:`align_many` of one)."""
    return align_many(model, np.asarray(theta, dtype=float)[None],
                      np.asarray(reference, dtype=float)[None])[0]


def align_many(model: ForwardModel, thetas: FloatArray, references: FloatArray,
               max_iterations: int = 20) -> FloatArray:
    r""":func:`align` of ``T`` estimates ``(T, p)`` to their references at once: Gauss-Newton
    on the gauge motions :math:`G` minimising :math:`\lVert \theta \cdot G - \theta_{ref}
    \rVert^2`, each step :math:`\delta` from the stacked normal equations of the analytic
    gauge directions at the current point (:func:`gauge_basis_many`; the motions are a group
    action, so the current point moved by :math:`\exp(\delta)` is the next one), until the
    step is below 1e-14."""
    kinds = int(model.layout.device_frame) + int(model.layout.targets)
    current = np.array(thetas, dtype=float)
    if kinds == 0 or len(current) == 0:
        return current
    references = np.asarray(references, dtype=float)
    active = np.ones(len(current), dtype=bool)
    for _ in range(max_iterations):
        basis = gauge_basis_many(model, current[active])  # (A, p, g)
        normal = basis.swapaxes(1, 2) @ basis
        rhs = (basis.swapaxes(1, 2) @ (references[active] - current[active])[..., None])
        steps = np.linalg.solve(normal, rhs)[..., 0]
        for t, step in zip(np.flatnonzero(active), steps):
            base = step[:6] if model.layout.device_frame else None
            platform = (step[6:] if model.layout.device_frame else step[:6]) \
                if model.layout.targets else None
            current[t] = _moved(model, current[t], base, platform)
        active[np.flatnonzero(active)[np.abs(steps).max(axis=1) < 1e-14]] = False
        if not active.any():
            break
    return current


def gauge_basis_many(model: ForwardModel, thetas: FloatArray) -> FloatArray:
    r""":func:`gauge_basis` of ``T`` iterates of ``model`` at once, analytically,
    ``(T, p, g)``: a base-frame twist :math:`[v, \omega]` moves :math:`a_i` by
    :math:`v + \omega \times a_i` and the instrument's base-side unknowns by its
    ``base_unknown_motion`` (a device frame's perturbation by :math:`-[v, \omega]` when folded
    to zero, as the forward fit keeps it; table balls as points); a platform-frame twist moves
    :math:`b_i` by :math:`v + \omega \times b_i` and the platform-side unknowns by its
    ``platform_unknown_motion`` (targets, the platform ball: as points)."""
    layout, device = model.layout, model.device
    trials = len(thetas)
    g = thetas[:, layout.geometry].reshape(trials, N_LEGS, 7)
    blocks = []

    def block_for(anchors: slice, side: slice, motion: FloatArray) -> FloatArray:
        block = np.zeros((trials, layout.size, 6))
        rows = block[:, layout.geometry].reshape(trials, N_LEGS, 7, 6)
        rows[:, :, anchors] = rigid_point_motion(g[:, :, anchors])
        block[:, layout.geometry] = rows.reshape(trials, -1, 6)
        block[:, side] = motion
        return block

    if layout.device_frame:
        blocks.append(block_for(slice(0, 3), layout.frame_slice,
                                device.base_unknown_motion(thetas[:, layout.frame_slice])))
    if layout.targets:
        blocks.append(block_for(slice(3, 6), layout.target_slice,
                                device.platform_unknown_motion(thetas[:, layout.target_slice])))
    return np.concatenate(blocks, axis=2) if blocks else np.zeros((trials, layout.size, 0))


def free_directions_many(model: ForwardModel, thetas: FloatArray, scale: FloatArray
                         ) -> FloatArray:
    """:func:`free_directions` of ``T`` iterates ``(T, p, p - g)``: the last ``p - g``
    columns of the complete QR factor of each scaled gauge basis (orthonormal, orthogonal to
    the gauge; the same subspace as :func:`free_directions`, a different basis of it; a
    third of the batched SVD's time)."""
    basis = gauge_basis_many(model, thetas)
    size, gauge = model.layout.size, basis.shape[2]
    if gauge == 0:
        return np.broadcast_to(np.eye(size), (len(thetas), size, size)).copy()
    q = np.linalg.qr(basis / scale[None, :, None], mode="complete")[0]  # (T, p, p)
    return q[:, :, gauge:]
