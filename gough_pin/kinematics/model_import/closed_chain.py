r"""A closed-chain solver for any Pinocchio model with ball (``3d``) and weld (``6d``) closures.

This is the package's own assembly solver for models it did not write (a user's URDF). Each
closure pins frame :math:`A` to frame :math:`B`; with both placements in the world frame,

.. math::
    r_{3d} = p_A - p_B, \qquad
    r_{6d} = \begin{bmatrix} p_A - p_B \\ \log_3(R_A R_B^T) \end{bmatrix},

and the velocity Jacobian is :math:`J_A - J_B` (``LOCAL_WORLD_ALIGNED`` frame Jacobians, exact
for the position rows and to first order in the rotation error for the angular rows, which is
what Gauss-Newton needs near an assembly).  Optional frame targets (a frame's world placement)
use the same 6-row residual.  The mechanism is under-determined (its mobility), so each step
is the damped minimum-norm step over the free velocity coordinates,

.. math::
    \delta v_f = -J_f^T (J_f J_f^T + \lambda I)^{-1} r, \qquad q \leftarrow q \oplus \delta v,

which keeps the assembled configuration close to the start.  Lengths are scaled by
``length_scale_m`` so the stop test is dimensionless.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from gough_pin.pose import FloatArray

#: Closure kinds, in the convention of Gepetto's example-parallel-robots.
CLOSURE_KINDS = ("3d", "6d")


def frame_id(model: pin.Model, name: str) -> int:
    """Id of frame ``name``: the link of that name if there is one (a fixed joint and its
    child link often share a name), else the only frame of that name."""
    if model.existFrame(name, pin.FrameType.BODY):
        return model.getFrameId(name, pin.FrameType.BODY)
    for kind in (pin.FrameType.FIXED_JOINT, pin.FrameType.JOINT, pin.FrameType.OP_FRAME):
        if model.existFrame(name, kind):
            return model.getFrameId(name, kind)
    return model.getFrameId(name)


@dataclass(frozen=True)
class Closure:
    """One loop closure: frames ``frame_a`` and ``frame_b`` (names in the model) coincide in
    position (``3d``, a ball joint) or in placement (``6d``, a weld)."""

    frame_a: str
    frame_b: str
    kind: str

    @property
    def rows(self) -> int:
        """Number of scalar equations (3 or 6)."""
        return 3 if self.kind == "3d" else 6


@dataclass(frozen=True)
class AssemblyResult:
    """A closed-chain solve: the configuration, the final residual (m, rad; scaled norm),
    whether it met the tolerance, and the iterations used."""

    q: FloatArray
    residual: FloatArray
    residual_norm: float
    converged: bool
    iterations: int


@dataclass
class ClosedChain:
    """A Pinocchio model plus closures; :meth:`assemble` closes the loops.

    ``length_scale_m`` makes positions dimensionless in the stop test (rotations are in rad)."""

    model: pin.Model
    closures: tuple[Closure, ...]
    length_scale_m: float
    data: pin.Data = field(init=False, repr=False)
    frame_ids: tuple[tuple[int, int], ...] = field(init=False)

    def __post_init__(self) -> None:
        self.data = self.model.createData()
        self.frame_ids = tuple(
            (frame_id(self.model, c.frame_a), frame_id(self.model, c.frame_b))
            for c in self.closures)

    # ------------------------------------------------------------------ residuals
    def _pair_residual(self, placement_a: pin.SE3, placement_b: pin.SE3, rows: int) -> FloatArray:
        position = placement_a.translation - placement_b.translation
        if rows == 3:
            return position
        rotation = pin.log3(placement_a.rotation @ placement_b.rotation.T)
        return np.concatenate([position, rotation])

    def _frame_jacobian(self, frame_id: int) -> FloatArray:
        return pin.getFrameJacobian(self.model, self.data, frame_id,
                                    pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)

    def evaluate(self, q: FloatArray, targets: dict[int, pin.SE3] | None = None,
                 with_jacobian: bool = True) -> tuple[FloatArray, FloatArray | None]:
        """Closure residual (then target residuals) at ``q`` and its velocity Jacobian.

        Position rows are divided by ``length_scale_m`` (dimensionless)."""
        model, data = self.model, self.data
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        if with_jacobian:
            pin.computeJointJacobians(model, data, q)
        blocks: list[FloatArray] = []
        jacobians: list[FloatArray] = []
        pairs = [(a, b, c.rows) for (a, b), c in zip(self.frame_ids, self.closures)]
        target_items = list((targets or {}).items())
        for a, b, rows in pairs:
            blocks.append(self._pair_residual(data.oMf[a], data.oMf[b], rows))
            if with_jacobian:
                jacobians.append((self._frame_jacobian(a) - self._frame_jacobian(b))[:rows])
        for frame_id, placement in target_items:
            blocks.append(self._pair_residual(data.oMf[frame_id], placement, 6))
            if with_jacobian:
                jacobians.append(self._frame_jacobian(frame_id))
        residual = np.concatenate(blocks) if blocks else np.zeros(0)
        scale = self._row_scale(len(residual), pairs, len(target_items))
        jacobian = (np.vstack(jacobians) * scale[:, None]) if with_jacobian and jacobians \
            else None
        return residual * scale, jacobian

    def _row_scale(self, n: int, pairs: list[tuple[int, int, int]], targets: int) -> FloatArray:
        scale = np.ones(n)
        row = 0
        for rows in [r for _, _, r in pairs] + [6] * targets:
            scale[row:row + 3] = 1.0 / self.length_scale_m
            row += rows
        return scale

    def closure_errors(self, q: FloatArray) -> list[tuple[float, float]]:
        """Per closure: (position gap [m], rotation gap [rad]; 0 for ``3d``) at ``q``."""
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        errors = []
        for (a, b), closure in zip(self.frame_ids, self.closures):
            r = self._pair_residual(self.data.oMf[a], self.data.oMf[b], 6)
            errors.append((float(np.linalg.norm(r[:3])),
                           float(np.linalg.norm(r[3:])) if closure.kind == "6d" else 0.0))
        return errors

    # ------------------------------------------------------------------ solve
    def assemble(self, q_start: FloatArray, locked_v: np.ndarray | None = None,
                 targets: dict[int, pin.SE3] | None = None, tolerance: float = 1e-12,
                 max_iterations: int = 200) -> AssemblyResult:
        """Close the loops from ``q_start``: damped minimum-norm Gauss-Newton over the velocity
        coordinates not in ``locked_v`` (held, e.g. the actuated joints at their readings),
        optionally also meeting frame ``targets`` ({frame id: world placement}).

        Stops when the scaled residual norm is below ``tolerance``; ``converged`` says whether
        it was reached (no exception: the caller names what failed)."""
        model = self.model
        free = np.ones(model.nv, dtype=bool)
        if locked_v is not None:
            free[np.asarray(locked_v, dtype=int)] = False
        q = np.array(q_start, dtype=float)
        residual, jacobian = self.evaluate(q, targets)
        norm = float(np.linalg.norm(residual))
        damping = 1e-6
        iterations = 0
        while norm > tolerance and iterations < max_iterations:
            iterations += 1
            jf = jacobian[:, free]
            gram = jf @ jf.T
            step_f = -jf.T @ np.linalg.solve(
                gram + damping * (np.trace(gram) / len(gram) + 1e-30) * np.eye(len(gram)),
                residual)
            step = np.zeros(model.nv)
            step[free] = step_f
            trial = pin.integrate(model, q, step)
            trial_residual, trial_jacobian = self.evaluate(trial, targets)
            trial_norm = float(np.linalg.norm(trial_residual))
            if trial_norm < norm:
                q, residual, jacobian, norm = trial, trial_residual, trial_jacobian, trial_norm
                damping = max(damping / 10.0, 1e-12)
            else:
                damping *= 10.0
                if damping > 1e8:
                    break
        return AssemblyResult(q=q, residual=residual, residual_norm=norm,
                              converged=norm <= tolerance, iterations=iterations)
