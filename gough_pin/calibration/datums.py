r"""Customer datums: express a calibrated geometry in the customer's base and platform frames.

The forward method identifies the geometry in a *gauge* frame (:mod:`gough_pin.measurement.gauge`):
a base frame and a platform frame fixed by a convention, not by the customer's drawing.  The
customer's drawing references datum nests: at least three on the base (positions
:math:`d^B_k` in the customer's base frame) and three on the platform or tool (:math:`d^P_k`,
customer's platform frame).  The tracker measures them in its own (device) frame:
:math:`m_k`, with the calibrated device frame :math:`{}^DT_0` (``device_from_base``).

Without platform datums (a pose device registered to base datums only) the platform frame
stays the calibration's (identity, zero covariance).

* base nests: :math:`x_k = ({}^DT_0)^{-1} m_k` (gauge base frame);
* platform nests, measured with the platform at readings :math:`L` (default: the home pose's
  readings) where the calibrated geometry's forward kinematics gives the platform pose
  :math:`X` (gauge): :math:`x_k = X^{-1} ({}^DT_0)^{-1} m_k` (gauge platform frame).

Each set is registered (Kabsch / Umeyama without scale, :func:`register`):
:math:`x_k = T d_k + e_k`, :math:`T = \arg\min \sum_k \lVert x_k - T d_k\rVert^2`, with
:math:`e_k` the tracker noise, isotropic of standard deviation :math:`\sigma` per axis.  To
first order in the left twist :math:`\delta` of :math:`T` (:math:`T \to \exp(\delta) T`),
:math:`\partial (T d_k)/\partial \delta = [I \;\; -[T d_k]_\times]`, so the twist's covariance is
:math:`\Sigma_\delta = \sigma^2 (\sum_k J_k^T J_k)^{-1}`; the residuals
:math:`x_k - T d_k` are reported per nest (their RMS against :math:`\sigma\sqrt{(3n-6)/3n}`).
The registration noise is that of the nests only: the calibration's own uncertainty (the
device frame, the forward kinematics at the platform nests' readings) is not in
:math:`\Sigma_\delta` (an estimate of the registration, stated as such).

With :math:`T_B` (gauge base from customer base) and :math:`T_P` (gauge platform from
customer platform), the geometry in the customer's frames is

.. math::
    a^C_i = T_B^{-1} a_i, \quad b^C_i = T_P^{-1} b_i, \quad
    X^C = T_B^{-1} X T_P \;(\text{home pose}), \quad {}^DT_{0^C} = {}^DT_0\, T_B,

cone axes rotated likewise; leg offsets, reading range and cones are frame-free.  The pose
limits (``X - home`` per coordinate) are kept as they are.  A point :math:`p` in the gauge
frame gets the 1σ covariance :math:`A \Sigma_\delta A^T` in the customer frame, with
:math:`A = \partial (T^{-1}p)/\partial\delta = -R^T [I \;\; -[p]_\times]`.
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from gough_pin.errors import MeasurementError
from gough_pin.io.fileio import read_yaml
from gough_pin.kinematics.geometry import Geometry
from gough_pin.pose import FloatArray, euler_from_rotation, rotation_matrices

#: Fewest nests per frame: three points not on one line fix a rigid transform.
MIN_NESTS = 3
#: Smallest spread of the nests across their best line, as a fraction of their extent
#: (relative smallest singular value of the centred datums): below, they are collinear.
COLLINEAR_TOLERANCE = 1e-3
FRAMES = ("base", "platform")


def _skew(v: FloatArray) -> FloatArray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


@dataclass(frozen=True)
class Registration:
    """``measured ≈ rotation @ datum + translation`` for one frame's nests: the transform, the
    residual per nest [m] and the 1σ covariance ``(6, 6)`` of its left twist
    ``(translation, rotation)`` [m, rad] from the nest noise."""

    frame: str
    names: tuple[str, ...]
    rotation: FloatArray
    translation: FloatArray
    residuals_m: FloatArray
    covariance: FloatArray
    noise_m: float

    @property
    def matrix(self) -> FloatArray:
        out = np.eye(4)
        out[:3, :3], out[:3, 3] = self.rotation, self.translation
        return out

    def to_customer(self, points: FloatArray) -> FloatArray:
        """Points ``(n, 3)`` of the gauge frame in the customer's frame: :math:`T^{-1} p`."""
        return (np.asarray(points) - self.translation) @ self.rotation

    def point_covariances(self, points: FloatArray) -> FloatArray:
        """``(n, 3, 3)`` covariances of :meth:`to_customer` of gauge points (module docstring)."""
        out = []
        for p in np.asarray(points, dtype=float):
            jac = -self.rotation.T @ np.hstack([np.eye(3), -_skew(p)])
            out.append(jac @ self.covariance @ jac.T)
        return np.array(out)

    def as_dict(self) -> dict[str, Any]:
        norms = np.linalg.norm(self.residuals_m, axis=1)
        n = len(self.names)
        return {
            "frame": self.frame,
            "gauge_from_customer": self.matrix.tolist(),
            "residuals_m": {name: r.tolist() for name, r in zip(self.names, self.residuals_m)},
            "residual_norm_m": {name: float(v) for name, v in zip(self.names, norms)},
            "rms_m": float(np.sqrt(np.mean(self.residuals_m ** 2))) if n else 0.0,
            "expected_rms_m": float(self.noise_m * np.sqrt(max(3 * n - 6, 0) / (3 * n)))
            if n else 0.0,
            "twist_std": np.sqrt(np.diag(self.covariance)).tolist(),
            "twist_covariance": self.covariance.tolist(),
        }


def rigid_fit(source: FloatArray, target: FloatArray) -> tuple[FloatArray, FloatArray]:
    r"""The rotation :math:`R` and translation :math:`t` minimising :math:`\sum_k \lVert
    target_k - (R\, source_k + t)\rVert^2` (Kabsch, no scale; points ``(n, 3)``, n >= 3 not
    collinear): :math:`R = U\,\mathrm{diag}(1, 1, \det UV^T)\,V^T` from the SVD
    :math:`U S V^T` of the centred cross-covariance, :math:`t` = mean(target) - :math:`R`
    mean(source)."""
    d, m = np.asarray(source, dtype=float), np.asarray(target, dtype=float)
    u, _, vt = np.linalg.svd((m - m.mean(axis=0)).T @ (d - d.mean(axis=0)))
    sign = np.sign(np.linalg.det(u @ vt))
    rotation = u @ np.diag([1.0, 1.0, sign]) @ vt
    return rotation, m.mean(axis=0) - rotation @ d.mean(axis=0)


def register(datums: FloatArray, measured: FloatArray, noise_m: float, frame: str = "base",
             names: tuple[str, ...] | None = None) -> Registration:
    """Rigid :math:`T` with ``measured ≈ T datums`` (Kabsch), residuals and covariance
    (module docstring).  Fewer than three or collinear nests raise :class:`MeasurementError`."""
    d, m = np.asarray(datums, dtype=float), np.asarray(measured, dtype=float)
    names = names or tuple(f"nest {k + 1}" for k in range(len(d)))
    if len(d) < MIN_NESTS:
        raise MeasurementError(f"{frame} datums: {len(d)} nest(s) {list(names)}; a frame needs "
                               f"at least {MIN_NESTS} nests not on one line")
    dc = d - d.mean(axis=0)
    spread = np.linalg.svd(dc, compute_uv=False)
    if spread[0] == 0 or spread[1] < COLLINEAR_TOLERANCE * spread[0]:
        raise MeasurementError(f"{frame} datums {list(names)} are collinear (spread across "
                               f"their line {spread[1]:.3g} m): they fix no rotation about it; "
                               "use nests that span a triangle")
    rotation, translation = rigid_fit(d, m)
    fitted = d @ rotation.T + translation
    information = np.zeros((6, 6))
    for p in fitted:
        jac = np.hstack([np.eye(3), -_skew(p)])
        information += jac.T @ jac
    covariance = noise_m ** 2 * np.linalg.inv(information)
    return Registration(frame, tuple(names), rotation, translation, m - fitted, covariance,
                        float(noise_m))


# ---------------------------------------------------------------------- files
def read_datums(path: str | os.PathLike[str]) -> dict[str, dict[str, FloatArray]]:
    """The customer's datums YAML: ``base: {name: [x, y, z], ...}`` (customer base frame, m)
    and ``platform: {name: [x, y, z], ...}`` (customer platform frame, m)."""
    where = f"datums file {path}"
    data = read_yaml(path, "datums", MeasurementError)
    if not isinstance(data, dict) or set(data) - set(FRAMES) or "base" not in data:
        raise MeasurementError(f"{where}: expected the keys 'base' and (optional: a pose device "
                               f"registered to base datums only) 'platform', each a mapping "
                               f"name: [x, y, z] (m); got "
                               f"{sorted(data) if isinstance(data, dict) else type(data).__name__}")
    out: dict[str, dict[str, FloatArray]] = {}
    for frame in FRAMES:
        table = data.get(frame, {})
        if not isinstance(table, dict):
            raise MeasurementError(f"{where}: '{frame}' must map nest names to [x, y, z] (m)")
        out[frame] = {}
        for name, value in table.items():
            try:
                point = np.array(value, dtype=float)
            except (TypeError, ValueError):
                point = np.zeros(0)
            if point.shape != (3,) or not np.all(np.isfinite(point)):
                raise MeasurementError(f"{where}: {frame} nest '{name}' must be [x, y, z] "
                                       f"finite numbers (m), got {value!r:.60}")
            out[frame][str(name)] = point
    return out


@dataclass(frozen=True)
class NestMeasurements:
    """Tracker measurements of the nests: per frame, name -> point (device frame, m); the
    platform nests' readings (``None``: measured at the home pose)."""

    points: dict[str, dict[str, FloatArray]]
    platform_readings: FloatArray | None


def read_nest_measurements(path: str | os.PathLike[str]) -> NestMeasurements:
    """A CSV ``frame,name,x,y,z`` (tracker frame, m), optionally ``L1..L6`` on the platform
    rows: the readings at which the platform nests were measured (one set for all)."""
    where = f"nest measurements {path}"
    try:
        with open(path, newline="", encoding="utf-8-sig") as handle:
            rows = list(csv.DictReader(handle))
            header = rows and list(rows[0]) or []
    except FileNotFoundError:
        raise MeasurementError(f"{where} do not exist") from None
    missing = [c for c in ("frame", "name", "x", "y", "z") if c not in header]
    if missing:
        raise MeasurementError(f"{where}: missing column(s) {missing} (expected frame,name,"
                               "x,y,z and optionally L1..L6; lengths in m)")
    points: dict[str, dict[str, FloatArray]] = {f: {} for f in FRAMES}
    readings = []
    for line, row in enumerate(rows, start=2):
        frame = (row["frame"] or "").strip().lower()
        if frame not in FRAMES:
            raise MeasurementError(f"{where} line {line}: frame {row['frame']!r} is neither "
                                   "'base' nor 'platform'")
        try:
            point = np.array([float(row[c]) for c in "xyz"])
        except (TypeError, ValueError):
            raise MeasurementError(f"{where} line {line}: x, y, z must be numbers (m)") from None
        name = (row["name"] or "").strip()
        if name in points[frame]:
            raise MeasurementError(f"{where} line {line}: {frame} nest '{name}' measured twice")
        points[frame][name] = point
        if frame == "platform" and all(row.get(f"L{k}") not in (None, "") for k in range(1, 7)):
            readings.append([float(row[f"L{k}"]) for k in range(1, 7)])
    if readings and np.ptp(np.array(readings), axis=0).max() > 0:
        raise MeasurementError(f"{where}: the platform nests carry different readings; measure "
                               "them all at one platform pose")
    return NestMeasurements(points, np.array(readings[0]) if readings else None)


def _paired(datums: dict[str, FloatArray], measured: dict[str, FloatArray], frame: str
            ) -> tuple[tuple[str, ...], FloatArray, FloatArray]:
    unknown = sorted(set(measured) - set(datums))
    if unknown:
        raise MeasurementError(f"{frame} nest(s) {unknown} were measured but are not in the "
                               f"datums file (its {frame} nests: {sorted(datums)})")
    names = tuple(n for n in datums if n in measured)
    unmeasured = [n for n in datums if n not in measured]
    if len(names) < MIN_NESTS:
        raise MeasurementError(f"{frame}: {len(names)} nest(s) measured {list(names)}, at least "
                               f"{MIN_NESTS} needed (datums not measured: {unmeasured})")
    return names, np.array([datums[n] for n in names]), np.array([measured[n] for n in names])


@dataclass(frozen=True)
class CustomerFrames:
    """The two registrations and the geometry (and device frame) in the customer's frames."""

    base: Registration
    platform: Registration
    geometry: Geometry
    device_from_base: FloatArray
    platform_pose_gauge: FloatArray
    unmeasured: dict[str, list[str]]
    base_anchor_std_m: FloatArray
    platform_anchor_std_m: FloatArray

    def as_dict(self) -> dict[str, Any]:
        return {"base": self.base.as_dict(), "platform": self.platform.as_dict(),
                "device_from_customer_base": self.device_from_base.tolist(),
                "platform_pose_at_nests_gauge": self.platform_pose_gauge.tolist(),
                "base_anchor_registration_std_m": self.base_anchor_std_m.tolist(),
                "platform_anchor_registration_std_m": self.platform_anchor_std_m.tolist(),
                "datums_not_measured": self.unmeasured}


def _pose_matrix(pose: FloatArray) -> FloatArray:
    out = np.eye(4)
    out[:3, :3] = rotation_matrices(np.asarray(pose, dtype=float)[None, 3:])[0]
    out[:3, 3] = pose[:3]
    return out


def customer_frames(geometry: Geometry, device_from_base: FloatArray,
                    datums: dict[str, dict[str, FloatArray]], nests: NestMeasurements,
                    noise_m: float) -> CustomerFrames:
    """Register the measured nests to the datums and re-express ``geometry`` (gauge frames)
    in the customer's frames (module docstring)."""
    from gough_pin.kinematics.platform import Platform

    if not (np.isfinite(noise_m) and noise_m > 0):
        raise MeasurementError(f"nest noise must be a positive length (m), got {noise_m!r}")
    device_from_base = np.asarray(device_from_base, dtype=float)
    base_from_device = np.linalg.inv(device_from_base)
    platform = Platform.from_geometry(geometry)
    readings = (platform.inverse_kinematics(geometry.home_pose)
                if nests.platform_readings is None else nests.platform_readings)
    pose = (geometry.home_pose if nests.platform_readings is None
            else platform.forward_kinematics(readings))
    platform_from_device = np.linalg.inv(_pose_matrix(pose)) @ base_from_device
    registrations = {}
    unmeasured = {}
    for frame, transform in (("base", base_from_device), ("platform", platform_from_device)):
        if frame == "platform" and not datums[frame] and not nests.points[frame]:
            registrations[frame] = Registration(frame, (), np.eye(3), np.zeros(3),
                                                np.zeros((0, 3)), np.zeros((6, 6)), noise_m)
            unmeasured[frame] = []
            continue  # base datums only: the platform frame stays the calibration's
        names, d, m = _paired(datums[frame], nests.points[frame], frame)
        gauge = m @ transform[:3, :3].T + transform[:3, 3]
        registrations[frame] = register(d, gauge, noise_m, frame, names)
        unmeasured[frame] = [n for n in datums[frame] if n not in names]
    tb, tp = registrations["base"], registrations["platform"]
    home = np.linalg.inv(tb.matrix) @ _pose_matrix(geometry.home_pose) @ tp.matrix
    home_pose = np.concatenate([home[:3, 3], euler_from_rotation(home[None, :3, :3])[0]])
    changes: dict[str, Any] = {
        "base_anchors": tb.to_customer(geometry.base_anchors),
        "platform_anchors": tp.to_customer(geometry.platform_anchors),
        "home_pose": home_pose,
    }
    if geometry.base_cone_axes is not None:
        changes["base_cone_axes"] = geometry.base_cone_axes @ tb.rotation
    if geometry.platform_cone_axes is not None:
        changes["platform_cone_axes"] = geometry.platform_cone_axes @ tp.rotation
    customer = replace(geometry, **changes)
    std = [np.sqrt(np.einsum("kii->ki", reg.point_covariances(points)))
           for reg, points in ((tb, geometry.base_anchors), (tp, geometry.platform_anchors))]
    return CustomerFrames(tb, tp, customer, device_from_base @ tb.matrix, np.asarray(pose),
                          unmeasured, std[0], std[1])
