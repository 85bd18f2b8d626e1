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

**The instrument protocol** (what the forward fit, its gauge, the planner, the simulation and
the command line use; a new instrument implements it in its own file and adds one line to
:func:`gough_pin.measurement.instruments.device_kinds`).  An instrument's unknowns are split
by the frame they move with under the gauge motions (:mod:`gough_pin.measurement.gauge`):

* *base-side* unknowns (``base_unknown_names``): a device frame's right perturbation
  :math:`\delta` (pose, points) or the table ball centres (ballbar) -- they move with a rigid
  motion of the base frame (:meth:`move_base_unknowns`);
* *platform-side* unknowns (``platform_unknown_names``): targets or the platform ball -- they
  move with a rigid motion of the platform frame (:meth:`move_platform_unknowns`).

Per side: ``*_unknowns(reference)`` (the current values in ``reference``'s parametrisation),
``with_*_unknowns(vector)``, ``*_unknown_jacobian(poses) (n, m, u)``, ``*_prior_std(tol)`` (inf:
no prior), plus ``base_typical_step(length)`` (the step metric without a prior),
``registered(poses, measured)`` (a starting value from the data) and
``fold_base_unknowns(vector)`` (fold a perturbation back into the device);
``move_*_unknowns(vector, motion)`` (the side's frame moved by a rigid motion: the gauge) and
its derivative ``*_unknown_motion(vectors (T, u)) (T, u, 6)`` in the twist at zero (the
batched, analytic gauge directions of :func:`gough_pin.measurement.gauge.gauge_basis_many`).  Rows:
``rows``, ``columns``, ``row_units`` (``"m"`` / ``"rad"``: the noise of each row and the unit
of hold-out and residual reports), ``measure``, ``residuals``, ``twist_jacobian`` (rows per
platform twist), ``prediction_error`` (m per record), ``perturbed`` (a simulated true
instrument).  Per-row settings (the ballbar's station): ``row_labels``, ``with_row_labels``,
``take(rows)``, ``experiment_labels(n_poses)`` (how a plan of poses becomes measurement
records, pose-major).  Files and command line: ``to_dict`` / ``from_dict``, ``from_cli(path)``,
``read_rows`` / ``write_rows``, ``drift_check``, ``cli_unsupported(command)`` (options refused
with a reason), ``describe()`` (for the certificate); class flags ``base_unknown_by_default``,
``has_frame``, ``records_are_poses``, ``record_noun``.

**Batches** (a Monte Carlo fits ``T`` rigs at once, each with its own fitted instrument):
:func:`rows_many` gives the measured rows, the twist Jacobian and the instrument's own columns
of ``T`` instruments of one kind at poses ``(T, n, 6)``.  An instrument may define the
classmethod ``rows_many(devices, poses, jacobians, base, platform)`` to compute them in one
vectorised pass (:class:`PoseDevice`, :class:`PointsDevice`, the ballbar do); otherwise each
instrument's own calls are made in turn, with the same result.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pinocchio as pin
import yaml

from gough_pin.errors import IdentificationError, MeasurementError, shown
from gough_pin.io.fileio import read_yaml, write_text_atomic
from gough_pin.kinematics.geometry import POSE_COORDINATES
from gough_pin.pose import FloatArray, euler_from_rotation, rotation_matrices, rotation_vectors


def skew(vectors: FloatArray) -> FloatArray:
    """Cross-product matrices ``(..., 3, 3)`` of vectors ``(..., 3)``."""
    x, y, z = vectors[..., 0], vectors[..., 1], vectors[..., 2]
    zero = np.zeros_like(x)
    return np.stack([np.stack([zero, -z, y], -1), np.stack([z, zero, -x], -1),
                     np.stack([-y, x, zero], -1)], -2)


def rigid_point_motion(points: FloatArray) -> FloatArray:
    r"""Derivative ``(..., 3, 6)`` of points ``(..., 3)`` moved by :math:`\exp([v, \omega])`
    in the twist at zero: :math:`[I, -[x]_\times]` (:math:`x \to x + v + \omega \times x`)."""
    points = np.asarray(points, dtype=float)
    identity = np.broadcast_to(np.eye(3), (*points.shape[:-1], 3, 3))
    return np.concatenate([identity, -skew(points)], axis=-1)


def _split_transform(device_from_base: FloatArray) -> tuple[FloatArray, FloatArray]:
    return device_from_base[:3, :3], device_from_base[:3, 3]




def _frame_names() -> tuple[str, ...]:
    return ("frame_vx", "frame_vy", "frame_vz", "frame_wx", "frame_wy", "frame_wz")


class _FramedDevice:
    r"""The instrument protocol's parts shared by the devices that measure in a frame of their
    own (:class:`PoseDevice`, :class:`PointsDevice`): the base-side unknowns are the frame's
    right perturbation :math:`\delta` (no prior: where a tracker stands is no drawing fact;
    registered to the data by Kabsch), no per-row settings."""

    device_from_base: FloatArray
    base_unknown_by_default: ClassVar[bool] = False
    record_noun: ClassVar[str] = "pose"
    #: one measurement record per pose (a ballbar has one per pose and station)
    records_are_poses: ClassVar[bool] = True
    #: the device measures in a frame of its own (``device_from_base``, ``--device-frame``)
    has_frame: ClassVar[bool] = True

    # ---------------------------------------------------------------- base side
    @property
    def base_unknown_names(self) -> tuple[str, ...]:
        return _frame_names()

    def base_unknowns(self, reference: Any = None) -> FloatArray:
        r""":math:`\delta` with ``device_from_base = reference's @ exp(delta)`` (zero for
        itself)."""
        if reference is None:
            return np.zeros(6)
        return pin.log6(pin.SE3(np.linalg.inv(reference.device_from_base)
                                @ self.device_from_base)).vector

    def with_base_unknowns(self, vector: FloatArray) -> Any:
        if not np.any(vector):  # exp(0) = I: the same frame (a folded iterate)
            return self
        return self.with_frame(self.device_from_base @ pin.exp6(vector).homogeneous)

    def base_unknown_jacobian(self, poses: FloatArray) -> FloatArray:
        return self.frame_jacobian(poses)

    def base_prior_std(self, tolerance_m: float | None) -> FloatArray:  # noqa: ARG002
        return np.full(6, np.inf)

    @staticmethod
    def base_typical_step(length_m: float) -> FloatArray:
        return np.array([1e-3 * length_m] * 3 + [1e-3] * 3)

    @staticmethod
    def move_base_unknowns(vector: FloatArray, motion: pin.SE3) -> FloatArray:
        r"""The base frame moved by ``motion``: :math:`{}^DT_0 \to {}^DT_0 G^{-1}`."""
        return pin.log6(pin.exp6(vector) * motion.inverse()).vector

    @staticmethod
    def base_unknown_motion(vectors: FloatArray) -> FloatArray:
        r"""d :meth:`move_base_unknowns` / d twist at zero ``(T, 6, 6)``:
        :math:`-J_{\log}(\exp\delta)` (:math:`-I` at a folded, zero perturbation)."""
        vectors = np.asarray(vectors, dtype=float)
        if not np.any(vectors):
            return np.broadcast_to(-np.eye(6), (len(vectors), 6, 6)).copy()
        return np.stack([-pin.Jlog6(pin.exp6(v)) for v in vectors])

    def fold_base_unknowns(self, vector: FloatArray) -> tuple[Any, FloatArray]:
        """The frame perturbation folded into the device: (device, zero perturbation)."""
        return self.with_base_unknowns(vector), np.zeros(6)

    def registered(self, poses: FloatArray, measured: FloatArray) -> Any:
        """The device frame registered (Kabsch) to the measured points: the base-frame points
        the device sees (:meth:`seen_points`) against its view of them."""

        return self.with_frame(registration(*self.seen_points(poses, measured)))

    # ---------------------------------------------------------------- rows
    @property
    def row_units(self) -> tuple[str, ...]:
        return ("m",) * self.rows

    @property
    def row_labels(self) -> None:
        return None

    def with_row_labels(self, labels: Any) -> Any:  # noqa: ARG002 - no per-row settings
        return self

    def take(self, rows: Any) -> Any:  # noqa: ARG002
        return self

    def experiment_labels(self, n_poses: int) -> tuple[np.ndarray, None]:
        """Every planned pose is one record."""
        return np.arange(n_poses), None

    def perturbed(self, rng: np.random.Generator, spread_m: float,
                  device_from_base: FloatArray) -> Any:
        """A simulated true device: at ``device_from_base``, targets within ``spread_m``."""
        device = self.with_frame(device_from_base)
        names = self.platform_unknown_names
        if names:
            values = self.platform_unknowns()
            device = device.with_platform_unknowns(
                values + rng.uniform(-spread_m, spread_m, values.shape))
        return device

    # ---------------------------------------------------------------- command line
    @staticmethod
    def cli_unsupported(command: str) -> tuple[tuple[str, str, object, str], ...]:  # noqa: ARG004
        return ()


@dataclass(frozen=True)
class PoseDevice(_FramedDevice):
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
        rotation = rotation_vectors(rot_m @ rot_p.swapaxes(1, 2))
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

    @classmethod
    def rows_many(cls, devices: list[PoseDevice], poses: FloatArray, jacobians: bool = True,
                  base: bool = True, platform: bool = True
                  ) -> tuple[FloatArray, FloatArray | None, FloatArray | None]:
        """:func:`rows_many` in one pass: rows ``[R_D P + p_D, angles(R_D R)]``, the twist
        Jacobian ``diag(R_D, R_D)`` and the frame columns ``[[R_D, -R_D [P]x], [0, R_D]]``."""
        trials, n = poses.shape[:2]
        rot_d, p_d = _stacked_frames(devices)
        rot = rotation_matrices(poses.reshape(-1, 6)[:, 3:]).reshape(trials, n, 3, 3)
        position = (poses[..., None, :3] @ rot_d.swapaxes(1, 2)[:, None])[..., 0, :] + \
            p_d[:, None]
        angles = euler_from_rotation((rot_d[:, None] @ rot).reshape(-1, 3, 3))
        measured = np.concatenate([position, angles.reshape(trials, n, 3)], axis=2)
        if not jacobians:
            return measured, None, None
        twist = np.zeros((trials, n, 6, 6))
        twist[..., :3, :3] = rot_d[:, None]
        twist[..., 3:, 3:] = rot_d[:, None]
        own = None
        if base:
            own = twist.copy()
            # -R_D [P]x column by column: -R_D (P x e_j), from R_D's columns
            x, y, z = poses[..., 0:1], poses[..., 1:2], poses[..., 2:3]
            d0, d1, d2 = (rot_d[:, None, :, j] for j in range(3))  # (T, 1, 3)
            own[..., :3, 3] = d2 * y - d1 * z
            own[..., :3, 4] = d0 * z - d2 * x
            own[..., :3, 5] = d1 * x - d0 * y
        elif platform:  # no platform-side unknowns
            own = np.zeros((trials, n, 6, 0))
        return measured, twist, own

    # ------------------------------------------------ instrument protocol (module docstring)
    @property
    def row_units(self) -> tuple[str, ...]:
        return ("m",) * 3 + ("rad",) * 3

    platform_unknown_names: ClassVar[tuple[str, ...]] = ()

    def platform_unknowns(self) -> FloatArray:
        return np.zeros(0)

    def with_platform_unknowns(self, vector: FloatArray) -> PoseDevice:  # noqa: ARG002
        return self

    def platform_unknown_jacobian(self, poses: FloatArray) -> FloatArray:
        return self.target_jacobian(poses)

    def platform_prior_std(self, tolerance_m: float | None) -> FloatArray:  # noqa: ARG002
        return np.zeros(0)

    @staticmethod
    def move_platform_unknowns(vector: FloatArray, motion: pin.SE3) -> FloatArray:  # noqa: ARG004
        return vector

    @staticmethod
    def platform_unknown_motion(vectors: FloatArray) -> FloatArray:
        return np.zeros((len(vectors), 0, 6))

    @staticmethod
    def seen_points(poses: FloatArray, measured: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The platform origins in the base frame and as measured (for the registration)."""
        return poses[:, :3], measured[:, :3]

    def prediction_error(self, predicted: FloatArray, truth: FloatArray) -> FloatArray:
        """Position error of each pose (m)."""
        return np.linalg.norm(predicted[:, :3] - truth[:, :3], axis=1)

    def to_dict(self) -> dict[str, Any]:
        return {"device": self.kind,
                "device_from_base": np.asarray(self.device_from_base).tolist()}

    @classmethod
    def from_dict(cls, data: dict[str, Any], where: str) -> PoseDevice:
        return cls(_read_frame(data, where))

    @classmethod
    def from_cli(cls, path: str | None) -> PoseDevice:
        if path:
            raise MeasurementError("--targets is for --device points")
        return cls()

    def write_rows(self, path: str | os.PathLike[str], readings: FloatArray, rows: FloatArray,
                   kinds: tuple[str, ...] | None = None, units: Any = None) -> Path:
        """The measurement CSV ``x..q3,L1..L6`` (:mod:`gough_pin.measurement.measurements`)."""
        from gough_pin.io.csv_table import SI
        from gough_pin.measurement.measurements import write_measurements_csv

        return write_measurements_csv(path, rows, readings, kinds,
                                      units=SI if units is None else units)

    def read_rows(self, path: str | os.PathLike[str], geometry: Any, units: Any
                  ) -> tuple[FloatArray, FloatArray, Any, PoseDevice]:
        """Readings ``(n, 6)``, pose rows ``(n, 6)``, the table (lines, kinds), the device."""
        from gough_pin.measurement.measurements import read_measurement_rows

        table = read_measurement_rows(path, units=units)
        return table.values[:, 6:], table.values[:, :6], table, self

    def drift_check(self, rows: FloatArray, readings: FloatArray, kinds: Any, lines: Any,
                    noise: Any) -> Any:
        from gough_pin.measurement.sheet import drift_check

        return drift_check(rows, readings, kinds, lines, noise)

    def describe(self) -> dict[str, Any]:
        return {"measures": "platform pose (device frame)",
                "columns": ["x", "y", "z", "rx", "ry", "rz"], "extra": {}}


@dataclass(frozen=True)
class PointsDevice(_FramedDevice):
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

    @classmethod
    def rows_many(cls, devices: list[PointsDevice], poses: FloatArray, jacobians: bool = True,
                  base: bool = True, platform: bool = True
                  ) -> tuple[FloatArray, FloatArray | None, FloatArray | None]:
        """:func:`rows_many` in one pass over every instrument and pose: the points
        :math:`m_j = R_D x_j + p_D`, :math:`x_j = P + R t_j`; rows :math:`R_D [I, -[R
        t_j]_\times]` per twist, :math:`R_D [I, -[x_j]_\times]` per frame perturbation,
        :math:`R_D R` per target (module docstring)."""
        trials, n = poses.shape[:2]
        k = devices[0].n_targets
        rot_d, p_d = _stacked_frames(devices)
        targets = np.array([d.targets_m for d in devices])  # (T, k, 3)
        rot = rotation_matrices(poses.reshape(-1, 6)[:, 3:]).reshape(trials, n, 3, 3)
        arms = targets[:, None] @ rot.swapaxes(2, 3)  # R t_j (T, n, k, 3)
        points = arms + poses[:, :, None, :3]
        rows_d = rot_d.swapaxes(1, 2)[:, None]  # (T, 1, 3, 3): x @ R_D^T
        measured = (points @ rows_d + p_d[:, None, None]).reshape(trials, n, 3 * k)
        if not jacobians:
            return measured, None, None
        view = rot_d[:, None, None]  # (T, 1, 1, 3, 3)
        twist = np.empty((trials, n, k, 3, 6))
        twist[..., :3] = view
        twist[..., 3:] = -view @ skew(arms)
        columns = []
        if base:
            frame = twist.copy()
            frame[..., 3:] = -view @ skew(points)
            columns.append(frame.reshape(trials, n, 3 * k, 6))
        if platform:
            block = rot_d[:, None] @ rot  # (T, n, 3, 3)
            jac = np.zeros((trials, n, k, 3, k, 3))
            for j in range(k):
                jac[:, :, j, :, j, :] = block
            columns.append(jac.reshape(trials, n, 3 * k, 3 * k))
        own = np.concatenate(columns, axis=3) if columns else None
        return measured, twist.reshape(trials, n, 3 * k, 6), own

    # ------------------------------------------------ instrument protocol (module docstring)
    base_unknown_by_default: ClassVar[bool] = True
    record_noun: ClassVar[str] = "shot"

    @property
    def platform_unknown_names(self) -> tuple[str, ...]:
        return tuple(f"t{j + 1}_{axis}" for j in range(self.n_targets) for axis in "xyz")

    def platform_unknowns(self) -> FloatArray:
        return self.targets_m.reshape(-1).copy()

    def with_platform_unknowns(self, vector: FloatArray) -> PointsDevice:
        return self.with_targets(np.asarray(vector, dtype=float).reshape(-1, 3))

    def platform_unknown_jacobian(self, poses: FloatArray) -> FloatArray:
        return self.target_jacobian(poses)

    def platform_prior_std(self, tolerance_m: float | None) -> FloatArray:
        return np.full(3 * self.n_targets, np.inf if tolerance_m is None else tolerance_m)

    @staticmethod
    def move_platform_unknowns(vector: FloatArray, motion: pin.SE3) -> FloatArray:
        points = np.asarray(vector).reshape(-1, 3)
        return (points @ motion.rotation.T + motion.translation).reshape(-1)

    @staticmethod
    def platform_unknown_motion(vectors: FloatArray) -> FloatArray:
        """The targets move as points: ``(T, 3k, 6)``."""
        vectors = np.asarray(vectors, dtype=float)
        return rigid_point_motion(vectors.reshape(len(vectors), -1, 3)).reshape(
            len(vectors), -1, 6)

    def seen_points(self, poses: FloatArray, measured: FloatArray
                    ) -> tuple[FloatArray, FloatArray]:
        """The targets in the base frame and as measured (for the registration)."""
        return self.base_points(poses).reshape(-1, 3), measured.reshape(-1, 3)

    def prediction_error(self, predicted: FloatArray, truth: FloatArray) -> FloatArray:
        """Mean point distance of each shot (m)."""
        return np.linalg.norm((predicted - truth).reshape(len(truth), -1, 3), axis=2).mean(1)

    def to_dict(self) -> dict[str, Any]:
        return {"device": self.kind,
                "device_from_base": np.asarray(self.device_from_base).tolist(),
                "targets": self.targets_m.tolist()}

    @classmethod
    def from_dict(cls, data: dict[str, Any], where: str) -> PointsDevice:
        frame = _read_frame(data, where)
        targets = data.get("targets")
        count = len(targets) if isinstance(targets, list) and targets else 1
        return cls(_number_table(targets, (count, 3), where, "targets",
                                 "a non-empty list of [x, y, z] numbers (platform "
                                 "frame, m)"), frame)

    @classmethod
    def from_cli(cls, path: str | None) -> PointsDevice:
        if not path:
            raise MeasurementError("--device points needs --targets T.yaml (targets: [[x, y, "
                                   "z], ...], platform frame, m)")
        return cls(read_targets(path))

    def write_rows(self, path: str | os.PathLike[str], readings: FloatArray, rows: FloatArray,
                   kinds: tuple[str, ...] | None = None, units: Any = None) -> Path:
        """The points CSV ``L1..L6,p1x,...`` (:mod:`gough_pin.measurement.device_measurements`)."""
        from gough_pin.io.csv_table import SI
        from gough_pin.measurement.device_measurements import write_points_csv

        return write_points_csv(path, readings, rows, kinds, units=SI if units is None else units)

    def read_rows(self, path: str | os.PathLike[str], geometry: Any, units: Any
                  ) -> tuple[FloatArray, FloatArray, Any, PointsDevice]:
        """Readings ``(n, 6)``, target rows ``(n, 3k)``, the table (lines, kinds), the
        device."""
        from gough_pin.measurement.device_measurements import read_points_rows

        table = read_points_rows(path, self.n_targets, geometry, units)
        return table.values[:, :6], table.values[:, 6:], table, self

    def drift_check(self, rows: FloatArray, readings: FloatArray, kinds: Any, lines: Any,
                    noise: Any) -> Any:
        from gough_pin.measurement.sheet import drift_check_points

        return drift_check_points(rows, readings, kinds, lines, noise)

    def describe(self) -> dict[str, Any]:
        return {"measures": f"{self.n_targets} target points on the platform (device frame)",
                "columns": [f"target {t + 1} {a}" for t in range(self.n_targets)
                            for a in "xyz"],
                "extra": {"targets_m (platform frame, drawing)": self.targets_m.tolist()}}


#: Any instrument of the registry (:mod:`gough_pin.measurement.instruments`); the protocol:
#: module docstring.
Device = Any


def _stacked_frames(devices: list[Any]) -> tuple[FloatArray, FloatArray]:
    """``R_D (T, 3, 3)`` and ``p_D (T, 3)`` of ``T`` framed devices."""
    frames = np.array([d.device_from_base for d in devices])
    return frames[:, :3, :3], frames[:, :3, 3]


def rows_many(devices: list[Any], poses: FloatArray, jacobians: bool = True,
              base: bool = True, platform: bool = True
              ) -> tuple[FloatArray, FloatArray | None, FloatArray | None]:
    """What ``T`` instruments of one kind see at their poses ``(T, n, 6)``: the rows ``(T, n,
    m)`` (``measure``), and with ``jacobians`` the twist Jacobian ``(T, n, m, 6)``
    (``twist_jacobian``) and the instrument's own columns ``(T, n, m, q)``: the base-side
    unknowns' (``base``) then the platform-side ones' (``platform``), ``None`` when neither.
    By the instrument's vectorised ``rows_many`` when it has one, else its calls in turn."""
    batched = getattr(type(devices[0]), "rows_many", None)
    if batched is not None:
        return batched(devices, poses, jacobians, base, platform)
    return rows_one_at_a_time(devices, poses, jacobians, base, platform)


def rows_one_at_a_time(devices: list[Any], poses: FloatArray, jacobians: bool = True,
                       base: bool = True, platform: bool = True
                       ) -> tuple[FloatArray, FloatArray | None, FloatArray | None]:
    """:func:`rows_many` by each instrument's own calls (``measure``, ``twist_jacobian``,
    ``*_unknown_jacobian``) in turn: what a vectorised ``rows_many`` must equal."""
    measured = np.array([d.measure(p) for d, p in zip(devices, poses)])
    if not jacobians:
        return measured, None, None
    twist = np.array([d.twist_jacobian(p) for d, p in zip(devices, poses)])
    own = None
    if base or platform:
        own = np.array([np.concatenate(
            ([d.base_unknown_jacobian(p)] if base else [])
            + ([d.platform_unknown_jacobian(p)] if platform else []), axis=2)
            for d, p in zip(devices, poses)])
    return measured, twist, own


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
    return device.to_dict()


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


def _read_frame(data: dict[str, Any], where: str) -> FloatArray:
    """The rigid ``device_from_base`` of a device file (identity when absent)."""
    frame = np.eye(4) if "device_from_base" not in data else _number_table(
        data["device_from_base"], (4, 4), where, "device_from_base",
        "a 4x4 matrix of numbers (rows of 4)")
    return check_rigid_transform(frame, where)


def registration(base_points: FloatArray, device_points: FloatArray) -> FloatArray:
    """The rigid ``device_from_base`` (4x4) that best maps ``base_points (n, 3)`` onto
    ``device_points`` (Kabsch): the starting device frame, wherever the tracker stands."""
    if len(base_points) < 3:
        raise IdentificationError("the device frame needs at least 3 measured points to be "
                                  "registered")
    centre_b, centre_d = base_points.mean(axis=0), device_points.mean(axis=0)
    u, _, vt = np.linalg.svd((device_points - centre_d).T @ (base_points - centre_b))
    fix = np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))])
    rotation = u @ fix @ vt
    transform = np.eye(4)
    transform[:3, :3] = rotation
    transform[:3, 3] = centre_d - rotation @ centre_b
    return transform
