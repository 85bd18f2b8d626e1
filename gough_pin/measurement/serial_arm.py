r"""The same planning and identification core on a serial arm from example-robot-data.

Nothing in :mod:`gough_pin.design.joint_information` knows about hexapods: it takes per-candidate
factor blocks :math:`A_k`.  Here they come from a serial arm's geometric calibration with a
laser-tracker target on the tool:

* **model**: every joint placement :math:`M_j` (parent joint to joint ``j``) carries a small
  error :math:`M_j \exp(\delta_j)`, :math:`\delta_j \in \mathbb{R}^6`; the target sits at
  :math:`t` in the tool frame; the tracker frame :math:`{}^DT_0` is unknown (a right
  perturbation :math:`\exp(\epsilon)`).  The tracker sees :math:`y(q) = {}^DT_0\, {}^0M_{tool}(q)
  \, t`.
* **Jacobian** (analytic): with :math:`F_j = {}^0M_{parent(j)} M_j` and the target
  :math:`y_j = F_j^{-1} x` in that frame, :math:`\partial x / \partial \delta_j = R_{F_j}[I,
  -[y_j]_\times]`; :math:`\partial x / \partial t = R_{tool}`; the tracker columns as in
  :mod:`gough_pin.measurement.devices`.
* **base parameters**: QR with column pivoting of the stacked regressor over many random
  configurations keeps the :math:`r` columns the data can determine (the others are
  combinations of them or invisible, e.g. a rotation about a joint's own axis).
* **exact Jacobian at an estimate** (:meth:`ArmModel.jacobian_at`): the unknowns enter as
  :math:`M_j \exp(\delta_j)` and :math:`{}^DT_0 \exp(\epsilon)`, and
  :math:`\exp(\delta + d\delta) = \exp(\delta)\exp(J_r(\delta)\,d\delta)` (``pin.Jexp6``,
  the right Jacobian of :math:`\exp`), so :math:`\partial y / \partial \delta_j` at
  :math:`\theta` is the analytic column block of the estimated arm times
  :math:`J_r(\delta_j)` (the same for :math:`\epsilon`; :math:`t` enters linearly).  The fit
  that uses it is :mod:`gough_pin.calibration.serial_arm_fit` (a layer up).
* **plan**: factors :math:`A_k = \sigma^{-1} W_k[:, \text{base}]` (3 rows per configuration) go
  through the same multiplicative relaxation (Kiefer-Wolfowitz certificate), rounding and
  DETMAX as the hexapod.
"""

from __future__ import annotations

import importlib.metadata
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
from scipy.linalg import qr

from gough_pin.errors import GoughPinError
from gough_pin.measurement.devices import skew
from gough_pin.pose import FloatArray

#: Relative diagonal of R (QR) below which a column is not a base parameter.
BASE_RCOND = 1e-8


def example_robot_urdf(relative: str = "ur_description/urdf/ur5_robot.urdf") -> Path:
    """The path of a robot file shipped by the ``example-robot-data`` package (its robots live
    under ``cmeel.prefix/share/example-robot-data/robots``; the package has no Python
    loader)."""
    for file in importlib.metadata.files("example-robot-data") or []:
        text = str(file).replace("\\", "/")
        if text.endswith("example-robot-data/robots/" + relative):
            return Path(file.locate()).resolve()
    raise GoughPinError(f"example-robot-data has no robots/{relative}")


def load_arm(relative: str = "ur_description/urdf/ur5_robot.urdf",
             tool_frame: str = "tool0") -> ArmModel:
    """A serial arm from example-robot-data with its tool frame."""
    model = pin.buildModelFromUrdf(str(example_robot_urdf(relative)))
    if not model.existFrame(tool_frame):
        raise GoughPinError(f"{relative}: no frame '{tool_frame}'")
    return ArmModel(model, model.getFrameId(tool_frame))


@dataclass
class ArmModel:
    """A Pinocchio arm, its tool frame and the calibration unknowns
    ``[delta_1..delta_n (6 each), t (3), epsilon (6)]``."""

    model: pin.Model
    tool_frame_id: int

    def __post_init__(self) -> None:
        self.data = self.model.createData()
        self.n_joints = self.model.njoints - 1

    @property
    def n_unknowns(self) -> int:
        return 6 * self.n_joints + 9

    def names(self) -> list[str]:
        names = [f"{self.model.names[j]}_{c}" for j in range(1, self.model.njoints)
                 for c in ("vx", "vy", "vz", "wx", "wy", "wz")]
        return names + ["t_x", "t_y", "t_z"] + [f"tracker_{c}" for c in
                                                ("vx", "vy", "vz", "wx", "wy", "wz")]

    def random_configurations(self, n: int, seed: int = 0) -> FloatArray:
        rng = np.random.default_rng(seed)
        low = np.maximum(self.model.lowerPositionLimit, -np.pi)
        high = np.minimum(self.model.upperPositionLimit, np.pi)
        return rng.uniform(low, high, size=(n, self.model.nq))

    def perturbed(self, theta: FloatArray) -> pin.Model:
        """The arm with joint placements ``M_j exp(delta_j)``."""
        model = pin.Model(self.model)
        for j in range(1, model.njoints):
            delta = theta[6 * (j - 1):6 * j]
            model.jointPlacements[j] = model.jointPlacements[j] * pin.exp6(delta)
        return model

    def measure(self, theta: FloatArray, q: FloatArray, target_m: FloatArray,
                tracker_from_base: FloatArray) -> FloatArray:
        """Tracker readings ``(n, 3)`` of configurations ``q (n, nq)`` for unknowns
        ``theta`` (the tracker perturbation applied to ``tracker_from_base``)."""
        model = self.perturbed(theta)
        data = model.createData()
        target = target_m + theta[6 * self.n_joints:6 * self.n_joints + 3]
        tracker = pin.SE3(tracker_from_base) * pin.exp6(theta[-6:])
        out = np.empty((len(q), 3))
        for k, qk in enumerate(q):
            pin.framesForwardKinematics(model, data, qk)
            out[k] = tracker.act(data.oMf[self.tool_frame_id].act(target))
        return out

    def jacobian(self, q: FloatArray, target_m: FloatArray, tracker_from_base: FloatArray
                 ) -> FloatArray:
        """Analytic ``(n, 3, n_unknowns)`` at the nominal unknowns (module docstring)."""
        model, data = self.model, self.data
        tracker = pin.SE3(tracker_from_base)
        out = np.zeros((len(q), 3, self.n_unknowns))
        for k, qk in enumerate(q):
            pin.framesForwardKinematics(model, data, qk)
            tool = data.oMf[self.tool_frame_id]
            x = tool.act(target_m)
            for j in range(1, model.njoints):
                placed = data.oMi[model.parents[j]] * model.jointPlacements[j]
                local = placed.actInv(x)
                block = np.hstack([np.eye(3), -skew(local)])
                out[k, :, 6 * (j - 1):6 * j] = tracker.rotation @ placed.rotation @ block
            n = 6 * self.n_joints
            out[k, :, n:n + 3] = tracker.rotation @ tool.rotation
            out[k, :, n + 3:] = tracker.rotation @ np.hstack([np.eye(3), -skew(x)])
        return out

    def jacobian_at(self, theta: FloatArray, q: FloatArray, target_m: FloatArray,
                    tracker_from_base: FloatArray) -> FloatArray:
        r"""Exact ``(n, 3, n_unknowns)`` derivative of :meth:`measure` at the unknowns
        ``theta`` (module docstring): the analytic Jacobian of the arm ``theta`` describes,
        its 6-column blocks of :math:`\delta_j` and :math:`\epsilon` times the right
        Jacobian ``pin.Jexp6`` of :math:`\exp` at them.  At ``theta = 0`` it is
        :meth:`jacobian`."""
        theta = np.asarray(theta, dtype=float)
        n = 6 * self.n_joints
        estimated = ArmModel(self.perturbed(theta), self.tool_frame_id)
        frame = (pin.SE3(tracker_from_base) * pin.exp6(theta[-6:])).homogeneous
        out = estimated.jacobian(q, target_m + theta[n:n + 3], frame)
        for j in range(self.n_joints):
            out[:, :, 6 * j:6 * j + 6] = out[:, :, 6 * j:6 * j + 6] @ pin.Jexp6(
                theta[6 * j:6 * j + 6])
        out[:, :, n + 3:] = out[:, :, n + 3:] @ pin.Jexp6(theta[-6:])
        return out


def base_columns(regressor: FloatArray) -> tuple[np.ndarray, int]:
    """Column indices of the base parameters (QR with column pivoting) and their number."""
    _, r, pivots = qr(regressor, mode="economic", pivoting=True)
    diagonal = np.abs(np.diag(r))
    rank = int(np.sum(diagonal > BASE_RCOND * diagonal[0]))
    return np.sort(pivots[:rank]), rank
