r"""Measuring devices: what a calibration rig sees of the platform, in its own frame.

A device measures in its frame :math:`D`, related to the base frame by the device-to-base
transform :math:`{}^D T_0 = (R_D, p_D)` (unknown in general: a laser tracker stands wherever it
was put).  With the platform pose :math:`X = (P, R)` in the base frame:

* :class:`PoseDevice`: the platform pose in the device frame, rows
  :math:`[p, \theta]` with :math:`p = R_D P + p_D` and the rotation :math:`R_D R` (compared by
  its rotation vector, :meth:`PoseDevice.residuals`);
* :class:`PointsDevice`: :math:`k \ge 1` target points (retro-reflectors) fixed on the
  platform at :math:`t_j` (platform frame), seen at :math:`m_j = R_D (P + R t_j) + p_D`.

Derivatives (rows per pose): with the platform twist :math:`[v, \omega]` (base-frame axes, the
velocity of the platform origin), :math:`\partial m_j = R_D (v - [R t_j]_\times \omega)`; with
the right perturbation :math:`{}^D T_0 \exp(\delta)`, :math:`\delta = [\nu, \phi]`,
:math:`\partial m_j / \partial \delta = R_D [I, -[x_j]_\times]` at the base-frame point
:math:`x_j = P + R t_j`; and :math:`\partial m_j / \partial t_j = R_D R`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import yaml

from gough_pin.errors import MeasurementError, shown
from gough_pin.fileio import read_yaml, write_text_atomic
from gough_pin.geometry import POSE_COORDINATES
from gough_pin.pose import FloatArray, euler_from_rotation, rotation_matrices

DEVICE_KINDS = ("pose", "points")


def skew(vectors: FloatArray) -> FloatArray:
    """Cross-product matrices ``(..., 3, 3)`` of vectors ``(..., 3)``."""
    x, y, z = vectors[..., 0], vectors[..., 1], vectors[..., 2]
    zero = np.zeros_like(x)
    return np.stack([np.stack([zero, -z, y], -1), np.stack([z, zero, -x], -1),
                     np.stack([-y, x, zero], -1)], -2)


def _split_transform(device_from_base: FloatArray) -> tuple[FloatArray, FloatArray]:
    return device_from_base[:3, :3], device_from_base[:3, 3]


@dataclass(frozen=True)
class PoseDevice:
    """The full platform pose in the device frame (``device_from_base`` 4x4; identity: the
    device measures in the base frame, today's measurement CSV)."""

    device_from_base: FloatArray = field(default_factory=lambda: np.eye(4))
    kind: str = "pose"

    @property
    def rows(self) -> int:
        return 6

    @property
    def n_targets(self) -> int:
        return 0

    @property
    def columns(self) -> tuple[str, ...]:
        return POSE_COORDINATES

    def with_frame(self, device_from_base: FloatArray) -> PoseDevice:
        return PoseDevice(device_from_base=np.asarray(device_from_base, dtype=float))

    def with_targets(self, targets_m: FloatArray) -> PoseDevice:  # noqa: ARG002 - no targets
        return self

    def measure(self, poses: FloatArray) -> FloatArray:
        """Rows ``(n, 6)``: ``[x, y, z, q1, q2, q3]`` of the platform frame in the device
        frame."""
        rot_d, p_d = _split_transform(self.device_from_base)
        rot = rot_d[None] @ rotation_matrices(poses[:, 3:])
        return np.hstack([poses[:, :3] @ rot_d.T + p_d, euler_from_rotation(rot)])

    def residuals(self, measured: FloatArray, predicted: FloatArray) -> FloatArray:
        """Position differences and the rotation vector of :math:`R_m R_p^T` ``(n, 6)``."""
        rot_m = rotation_matrices(measured[:, 3:])
        rot_p = rotation_matrices(predicted[:, 3:])
        rotation = np.array([pin.log3(a @ b.T) for a, b in zip(rot_m, rot_p)])
        return np.hstack([measured[:, :3] - predicted[:, :3], rotation])

    def twist_jacobian(self, poses: FloatArray) -> FloatArray:
        """``(n, 6, 6)``: d(rows)/d[v, omega] (rotation rows as rotation vectors)."""
        rot_d, _ = _split_transform(self.device_from_base)
        jac = np.zeros((len(poses), 6, 6))
        jac[:, :3, :3] = rot_d
        jac[:, 3:, 3:] = rot_d
        return jac

    def frame_jacobian(self, poses: FloatArray) -> FloatArray:
        """``(n, 6, 6)``: d(rows)/d(delta) for ``device_from_base @ exp(delta)``."""
        rot_d, _ = _split_transform(self.device_from_base)
        jac = np.zeros((len(poses), 6, 6))
        jac[:, :3, :3] = rot_d
        jac[:, :3, 3:] = -rot_d @ skew(poses[:, :3])
        jac[:, 3:, 3:] = rot_d
        return jac

    def target_jacobian(self, poses: FloatArray) -> FloatArray:
        return np.zeros((len(poses), 6, 0))


@dataclass(frozen=True)
class PointsDevice:
    """Positions of ``k`` target points fixed on the platform (``targets_m (k, 3)``, platform
    frame), seen in the device frame (``device_from_base`` 4x4)."""

    targets_m: FloatArray
    device_from_base: FloatArray = field(default_factory=lambda: np.eye(4))
    kind: str = "points"

    def __post_init__(self) -> None:
        targets = np.asarray(self.targets_m, dtype=float)
        if targets.ndim != 2 or targets.shape[1] != 3 or len(targets) < 1:
            raise MeasurementError(f"targets must be k >= 1 points [x, y, z] (m), got shape "
                                   f"{targets.shape}")
        if not np.all(np.isfinite(targets)):
            raise MeasurementError("targets must be finite numbers (m)")
        object.__setattr__(self, "targets_m", targets)
        object.__setattr__(self, "device_from_base",
                           np.asarray(self.device_from_base, dtype=float))

    @property
    def rows(self) -> int:
        return 3 * len(self.targets_m)

    @property
    def n_targets(self) -> int:
        return len(self.targets_m)

    @property
    def columns(self) -> tuple[str, ...]:
        return tuple(f"p{j + 1}{axis}" for j in range(self.n_targets) for axis in "xyz")

    def with_frame(self, device_from_base: FloatArray) -> PointsDevice:
        return PointsDevice(self.targets_m, np.asarray(device_from_base, dtype=float))

    def with_targets(self, targets_m: FloatArray) -> PointsDevice:
        return PointsDevice(np.asarray(targets_m, dtype=float), self.device_from_base)

    def base_points(self, poses: FloatArray) -> FloatArray:
        """Target positions in the base frame ``(n, k, 3)``."""
        rot = rotation_matrices(poses[:, 3:])
        return poses[:, None, :3] + np.einsum("nij,kj->nki", rot, self.targets_m)

    def measure(self, poses: FloatArray) -> FloatArray:
        """Rows ``(n, 3k)``: ``p1x, p1y, p1z, p2x, ...`` in the device frame."""
        rot_d, p_d = _split_transform(self.device_from_base)
        return (self.base_points(poses) @ rot_d.T + p_d).reshape(len(poses), -1)

    def residuals(self, measured: FloatArray, predicted: FloatArray) -> FloatArray:
        return measured - predicted

    def _rigid_rows(self, vectors: FloatArray) -> FloatArray:
        """``(n, 3k, 6)`` rows :math:`R_D [I, -[x]_\times]` for the vectors ``(n, k, 3)``."""
        rot_d, _ = _split_transform(self.device_from_base)
        jac = np.zeros((len(vectors), self.n_targets, 3, 6))
        jac[..., :3] = rot_d
        jac[..., 3:] = -rot_d @ skew(vectors)
        return jac.reshape(len(vectors), self.rows, 6)

    def twist_jacobian(self, poses: FloatArray) -> FloatArray:
        """d(rows)/d[v, omega]: the lever arms are :math:`R t_j`."""
        rot = rotation_matrices(poses[:, 3:])
        return self._rigid_rows(np.einsum("nij,kj->nki", rot, self.targets_m))

    def frame_jacobian(self, poses: FloatArray) -> FloatArray:
        """d(rows)/d(delta): the lever arms are the base-frame points."""
        return self._rigid_rows(self.base_points(poses))

    def target_jacobian(self, poses: FloatArray) -> FloatArray:
        rot_d, _ = _split_transform(self.device_from_base)
        block = rot_d[None] @ rotation_matrices(poses[:, 3:])  # (n, 3, 3)
        k = self.n_targets
        jac = np.zeros((len(poses), k, 3, k, 3))
        for j in range(k):
            jac[:, j, :, j, :] = block
        return jac.reshape(len(poses), self.rows, 3 * k)


Device = PoseDevice | PointsDevice


# ---------------------------------------------------------------------- files
def read_targets(path: str | os.PathLike[str]) -> FloatArray:
    """Nominal target positions from ``targets: [[x, y, z], ...]`` (platform frame, m)."""
    where = f"targets file {path}"
    data = read_yaml(path, "targets", MeasurementError)
    if not isinstance(data, dict) or "targets" not in data:
        raise MeasurementError(f"{where}: expected a mapping with key 'targets': [[x, y, z], ...]"
                               " (platform frame, m)")
    values = data["targets"]
    if not isinstance(values, list) or not values or not all(
            isinstance(row, list) and len(row) == 3 and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in row)
            for row in values):
        raise MeasurementError(f"{where}: 'targets' must be a non-empty list of [x, y, z] "
                               f"numbers (m), got {shown(values)}")
    targets = np.array(values, dtype=float)
    if not np.all(np.isfinite(targets)):
        raise MeasurementError(f"{where}: 'targets' holds a non-finite number")
    return targets


def device_file_path(urdf_path: str | os.PathLike[str]) -> Path:
    """The device side file of a calibrated model: ``cal.urdf`` -> ``cal.device.yaml``."""
    path = Path(urdf_path)
    return path.with_name(path.stem + ".device.yaml")


def device_dict(device: Device) -> dict[str, Any]:
    data: dict[str, Any] = {"device": device.kind,
                            "device_from_base": np.asarray(device.device_from_base).tolist()}
    if isinstance(device, PointsDevice):
        data["targets"] = device.targets_m.tolist()
    return data


def write_device(device: Device, path: str | os.PathLike[str], comment: str = "",
                 encoder_gains: FloatArray | None = None) -> Path:
    """Write the identified device (frame, targets) and encoder gains as YAML, atomically."""
    header = ("# gough_pin measuring device identified with the calibration (SI): "
              "device_from_base maps base-frame points to the device frame; targets in the "
              "platform frame; true stroke = (1 + encoder_gains) x reading\n") + (
        f"# {comment}\n" if comment else "")
    data = device_dict(device)
    data["encoder_gains"] = (np.zeros(6) if encoder_gains is None
                             else np.asarray(encoder_gains, dtype=float)).tolist()
    return write_text_atomic(path, header + yaml.safe_dump(data, sort_keys=False,
                                                           default_flow_style=None))


#: Largest ``|encoder gain|`` a device file may hold: a 5 % scale error is a wrong encoder
#: resolution in the controller, not a calibration correction (fitted gains are ppm).
MAX_ENCODER_GAIN = 0.05
#: Tolerance on :math:`R^TR = I` and on the last row ``[0, 0, 0, 1]`` of ``device_from_base``
#: (the file holds 17 significant digits; an edited or scaled matrix is far off).
RIGID_TOLERANCE = 1e-6


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _number_table(value: object, shape: tuple[int, ...], where: str, key: str,
                  what: str) -> FloatArray:
    """``value`` as a finite float array of ``shape``, from nested YAML lists of numbers only
    (strings, mappings, ragged rows are refused by name)."""
    def valid(item: object, dims: tuple[int, ...]) -> bool:
        if not dims:
            return _is_number(item)
        return isinstance(item, list) and len(item) == dims[0] and all(
            valid(sub, dims[1:]) for sub in item)

    if not valid(value, shape):
        shown = repr(value)
        shown = shown if len(shown) <= 80 else shown[:77] + "..."
        raise MeasurementError(f"{where}: {key!r} must be {what}, got {shown}")
    array = np.array(value, dtype=float)
    if not np.all(np.isfinite(array)):
        raise MeasurementError(f"{where}: {key!r} holds a non-finite number")
    return array


def check_rigid_transform(matrix: FloatArray, where: str, key: str = "device_from_base"
                          ) -> FloatArray:
    r"""Refuse a 4x4 that is not a rigid transform: :math:`R^TR = I` and :math:`\det R = +1`
    within :data:`RIGID_TOLERANCE`, last row ``[0, 0, 0, 1]`` (a scaled, sheared, mirrored or
    all-zero matrix would silently move every prediction)."""
    rotation = matrix[:3, :3]
    error = float(np.abs(rotation.T @ rotation - np.eye(3)).max())
    if error > RIGID_TOLERANCE:
        scale = np.sqrt(np.abs(np.linalg.eigvalsh(rotation.T @ rotation)))
        raise MeasurementError(
            f"{where}: {key!r} is not a rigid transform: its rotation block is not orthonormal "
            f"(|R^T R - I| = {error:.3g}, axis scales {np.round(scale, 6).tolist()})")
    if np.linalg.det(rotation) < 0:
        raise MeasurementError(f"{where}: {key!r} is not a rigid transform: its rotation block "
                               "is a mirror (det R = -1)")
    if np.abs(matrix[3] - [0.0, 0.0, 0.0, 1.0]).max() > RIGID_TOLERANCE:
        raise MeasurementError(f"{where}: {key!r} is not a rigid transform: its last row is "
                               f"{matrix[3].tolist()}, not [0, 0, 0, 1]")
    return matrix


def read_encoder_gains(path: str | os.PathLike[str]) -> FloatArray:
    """The ``encoder_gains`` of a device file (zeros when absent): six numbers with
    ``|gain| <=`` :data:`MAX_ENCODER_GAIN` (true stroke ``(1 + gain) x reading``)."""
    where = f"device file {path}"
    data = read_yaml(path, "device", MeasurementError) or {}
    if not isinstance(data, dict):
        raise MeasurementError(f"{where}: expected a mapping (device, device_from_base, ...)")
    if "encoder_gains" not in data:
        return np.zeros(6)
    gains = _number_table(data["encoder_gains"], (6,), where, "encoder_gains",
                          "6 numbers (true stroke = (1 + gain) x reading)")
    worst = int(np.argmax(np.abs(gains)))
    if abs(gains[worst]) > MAX_ENCODER_GAIN:
        raise MeasurementError(
            f"{where}: 'encoder_gains' leg {worst + 1} is {gains[worst]:g}: a scale error "
            f"beyond {MAX_ENCODER_GAIN:g} ({MAX_ENCODER_GAIN:.0%}"
            f"{'; a negative stroke' if gains[worst] <= -1 else ''}) is a wrong encoder "
            "resolution, not a calibration result")
    return gains


def read_device(path: str | os.PathLike[str]) -> Device:
    """Read a device file written by :func:`write_device`; a tampered frame (not a rigid
    transform, strings, ragged rows) or targets are refused with the file and key."""
    where = f"device file {path}"
    data = read_yaml(path, "device", MeasurementError)
    if not isinstance(data, dict) or data.get("device") not in DEVICE_KINDS:
        raise MeasurementError(f"{where}: 'device' must be one of {DEVICE_KINDS}")
    frame = np.eye(4) if "device_from_base" not in data else _number_table(
        data["device_from_base"], (4, 4), where, "device_from_base",
        "a 4x4 matrix of numbers (rows of 4)")
    check_rigid_transform(frame, where)
    if data["device"] == "pose":
        return PoseDevice(frame)
    targets = data.get("targets")
    count = len(targets) if isinstance(targets, list) and targets else 1
    return PointsDevice(_number_table(targets, (count, 3), where, "targets",
                                      "a non-empty list of [x, y, z] numbers (platform "
                                      "frame, m)"), frame)
