r"""The operator's sheet: the readings to command, in measurement order, with drift checks.

``gough-pin plan --sheet sheet.csv`` writes one row per step: ``step,kind,x,y,z,q1,q2,q3,
L1..L6``.  ``kind`` is ``measure`` for the plan's poses (in the plan's order) and ``drift`` for
a reference pose (default: the home pose) repeated at the start, in the middle and at the end.
The readings are what the operator commands (the planning model's inverse kinematics, every
row checked by :meth:`~gough_pin.kinematics.platform.Platform.command_readings`); the pose is what
the drawing says the machine then reaches.

A measurement CSV that keeps the ``kind`` column (``simulate --sheet`` writes one) lets
``calibrate`` check the repeats.  Commanded at the same readings, the machine goes to the same
pose, so the measured repeats differ only by the measurement noise: coordinate :math:`c` of
repeat :math:`j` against the first, :math:`\Delta_c = m_{j,c} - m_{0,c}`, has standard
deviation :math:`\sqrt2\,\sigma_c` (:meth:`~gough_pin.measurement.simulation.NoiseModel.
variances`).  A :math:`|\Delta_c| > z\sqrt2\,\sigma_c` with :data:`DRIFT_Z` = 4 (for uniform
noise the largest possible difference is :math:`2.45\,\sqrt2\sigma`, for Gaussian noise
:math:`P = 6\cdot10^{-5}` per coordinate) is drift (thermal growth, a knocked target, a
slipping fixture): a warning with its size.  For a points device the coordinates are the
targets' positions (each with the position noise) and the drift's size is the largest
target's displacement.

**Which rows are fitted**: the ``measure`` rows and the *first* ``drift`` row (the reference
pose is a pose like any other, measured once); the later repeats serve only the drift check,
so the reference pose does not weigh three times in the fit and the drift, if any, does not
enter it twice.
"""

from __future__ import annotations

import csv
import io
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gough_pin.errors import MeasurementError
from gough_pin.io.csv_table import Units
from gough_pin.io.fileio import write_text_atomic
from gough_pin.kinematics.geometry import Geometry
from gough_pin.kinematics.platform import Platform
from gough_pin.measurement.simulation import NoiseModel
from gough_pin.pose import FloatArray, as_pose_batch

MEASURE = "measure"
DRIFT = "drift"
KINDS = (MEASURE, DRIFT)
#: Repeats of the reference pose farther apart than this many sigma of a difference: drift.
DRIFT_Z = 4.0


@dataclass(frozen=True)
class Sheet:
    """An operator's sheet: ``poses (n, 6)`` [m, rad], ``readings (n, 6)`` [m] to command and
    ``kinds`` (``measure`` / ``drift``) in measurement order."""

    poses: FloatArray
    readings: FloatArray
    kinds: tuple[str, ...]


def make_sheet(platform: Platform, poses: FloatArray, reference: FloatArray | None = None
               ) -> Sheet:
    """The plan's ``poses`` with the ``reference`` pose (default home) at the start, after
    the first half and at the end; readings checked (:meth:`Platform.command_readings`)."""
    batch, _ = as_pose_batch(poses, "plan poses")
    ref = platform.geometry.home_pose if reference is None else as_pose_batch(
        reference, "reference pose")[0][0]
    half = (len(batch) + 1) // 2
    rows = [ref, *batch[:half], ref, *batch[half:], ref]
    kinds = (DRIFT, *[MEASURE] * half, DRIFT, *[MEASURE] * (len(batch) - half), DRIFT)
    all_poses = np.array(rows)
    return Sheet(poses=all_poses, readings=platform.command_readings(all_poses),
                 kinds=kinds)


def write_sheet(path: str | os.PathLike[str], sheet: Sheet) -> Path:
    """Write the sheet as CSV (SI units), atomically."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["step", "kind", "x", "y", "z", "q1", "q2", "q3",
                     *(f"L{k}" for k in range(1, 7))])
    for step, (kind, pose, reading) in enumerate(zip(sheet.kinds, sheet.poses, sheet.readings),
                                                 start=1):
        writer.writerow([step, kind, *(repr(float(v)) for v in (*pose, *reading))])
    return write_text_atomic(path, buffer.getvalue())


def read_sheet(path: str | os.PathLike[str]) -> Sheet:
    """A sheet written by :func:`write_sheet` (or by hand: ``kind`` and the readings are
    needed; the poses are the drawing's, used as Newton guesses)."""
    from gough_pin.io.pose_table import read_pose_rows
    from gough_pin.measurement.measurements import READING_COLUMNS

    rows = read_pose_rows(path, READING_COLUMNS, MeasurementError, "sheet",
                          text_columns=("kind",))
    kinds = rows.text["kind"]
    if kinds is None:
        raise MeasurementError(f"sheet file {path}: missing column 'kind' (measure / drift)")
    return Sheet(poses=rows.values[:, :6], readings=rows.values[:, 6:],
                 kinds=check_kinds(kinds, rows.lines, f"sheet file {path}"))


def check_kinds(kinds: list[str], lines: np.ndarray, where: str) -> tuple[str, ...]:
    """Lower-cased kinds; an unknown one raises :class:`MeasurementError` naming its line."""
    out = tuple(kind.strip().lower() for kind in kinds)
    for kind, line in zip(out, lines):
        if kind not in KINDS:
            raise MeasurementError(f"{where} line {line} column 'kind': {kind!r} is not one of "
                                   f"{', '.join(KINDS)}")
    return out


@dataclass(frozen=True)
class DriftCheck:
    """The repeats of the reference pose against its first measurement.

    Attributes:
        lines: file lines of the drift rows (the first is the reference).
        position_m: ``(r,)`` position change of each later repeat [m] (norm).
        angle_rad: ``(r,)`` largest Euler-angle change [rad].
        reading_m: ``(r,)`` largest reading change [m].
        z: ``(r,)`` largest change over the 9 coordinates in sigma of a difference.
    """

    lines: tuple[int, ...]
    position_m: FloatArray
    angle_rad: FloatArray
    reading_m: FloatArray
    z: FloatArray

    @property
    def drifted(self) -> bool:
        return bool((self.z > DRIFT_Z).any())

    def summary(self) -> str:
        from gough_pin.units import format_length

        angles = self.angle_rad.any()  # a points device measures no angle
        parts = [f"line {line}: {format_length(p)}"
                 + (f", {np.degrees(a):.3g} deg" if angles else "") + ", readings "
                 f"{format_length(r)} ({z:.1f} sigma)"
                 for line, p, a, r, z in zip(self.lines[1:], self.position_m, self.angle_rad,
                                             self.reading_m, self.z)]
        head = (f"drift beyond the noise (more than {DRIFT_Z:g} sigma of a repeat)"
                if self.drifted else "no drift beyond the noise")
        return (f"drift check, reference pose line {self.lines[0]} repeated at "
                f"{'; '.join(parts)}: {head}")

    def as_dict(self) -> dict[str, object]:
        return {"lines": list(self.lines), "position_m": self.position_m.tolist(),
                "angle_rad": self.angle_rad.tolist(), "reading_m": self.reading_m.tolist(),
                "z": self.z.tolist(), "drifted": self.drifted, "threshold_z": DRIFT_Z}


def drift_check(measured: FloatArray, readings: FloatArray, kinds: tuple[str, ...],
                lines: np.ndarray, noise: NoiseModel) -> DriftCheck | None:
    """The drift check of the ``drift`` rows (module docstring); ``None`` with fewer than 2.

    ``measured`` is the measured pose ``(n, 6)`` [m, rad] of each row (a pose device; a
    points device: :func:`drift_check_points`)."""
    return _drift(measured, readings, kinds, lines, noise, pose_rows=True)


def drift_check_points(measured: FloatArray, readings: FloatArray, kinds: tuple[str, ...],
                       lines: np.ndarray, noise: NoiseModel) -> DriftCheck | None:
    """:func:`drift_check` for a points device: ``measured (n, 3k)`` target positions [m],
    each coordinate with the position noise; the position drift is the largest target's."""
    return _drift(measured, readings, kinds, lines, noise, pose_rows=False)


def _drift(measured: FloatArray, readings: FloatArray, kinds: tuple[str, ...],
           lines: np.ndarray, noise: NoiseModel, pose_rows: bool) -> DriftCheck | None:
    index = np.array([k for k, kind in enumerate(kinds) if kind == DRIFT], dtype=int)
    if index.size < 2:
        return None
    rows = np.concatenate([measured[index], readings[index]], axis=1)
    change = rows[1:] - rows[0]
    variances = noise.variances()
    m = measured.shape[1]
    device = np.full(m, variances[0])
    if pose_rows:
        device[3:6] = variances[3]
    sigma = np.sqrt(2.0 * np.concatenate([device, np.full(6, variances[6])]))
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(sigma > 0, np.abs(change) / sigma, np.where(change != 0, np.inf, 0.0))
    if pose_rows:
        position = np.linalg.norm(change[:, :3], axis=1)
        angle = np.abs(change[:, 3:6]).max(axis=1)
    else:
        position = np.linalg.norm(change[:, :m].reshape(len(change), -1, 3), axis=2).max(axis=1)
        angle = np.zeros(len(change))
    return DriftCheck(lines=tuple(int(v) for v in lines[index]), position_m=position,
                      angle_rad=angle, reading_m=np.abs(change[:, m:]).max(axis=1),
                      z=z.max(axis=1))


def fitted_rows(kinds: tuple[str, ...] | None, n: int) -> np.ndarray:
    """Indices of the rows the fit uses: every row without kinds; else the ``measure`` rows
    and the first ``drift`` row (module docstring)."""
    if kinds is None:
        return np.arange(n)
    drift = [k for k, kind in enumerate(kinds) if kind == DRIFT]
    keep = [k for k, kind in enumerate(kinds) if kind == MEASURE or (drift and k == drift[0])]
    return np.array(keep, dtype=int)


@dataclass(frozen=True)
class FitRows:
    """The rows of a measurement CSV that a fit uses (:func:`fitted_rows`): poses ``(n, 6)``
    [m, rad], readings ``(n, 6)`` [m], each row's file line, and the drift check of the
    sheet's repeats (``None`` without a ``kind`` column or with fewer than 2 repeats)."""

    poses: FloatArray
    readings: FloatArray
    lines: list[int]
    drift: DriftCheck | None

    def drift_note(self) -> str:
        """``'; <drift summary>'`` when the repeats drifted (for an error message), else ``''``."""
        return f"; {self.drift.summary()}" if self.drift is not None and self.drift.drifted \
            else ""


def read_fit_rows(path: str | os.PathLike[str], geometry: Geometry | None, units: Units,
                  noise: NoiseModel) -> FitRows:
    """Read a pose-device measurement CSV
    (:func:`gough_pin.measurement.measurements.read_measurement_rows` with ``geometry`` and
    ``units``), check its ``kind`` column and drift rows, and keep the rows the fit uses."""
    from gough_pin.measurement.measurements import read_measurement_rows

    measured = read_measurement_rows(path, geometry, units)
    kinds = measured.text["kind"]
    kinds = None if kinds is None else check_kinds(kinds, measured.lines,
                                                   f"measurement file {path}")
    drift = None if kinds is None else drift_check(
        measured.values[:, :6], measured.values[:, 6:], kinds, measured.lines, noise)
    keep = fitted_rows(kinds, len(measured.lines))
    return FitRows(poses=measured.values[keep, :6], readings=measured.values[keep, 6:],
                   lines=[int(v) for v in measured.lines[keep]], drift=drift)


@dataclass(frozen=True)
class SheetExperiment:
    """One simulated run of a sheet (shapes as :class:`~gough_pin.measurement.simulation.
    SimulatedExperiments` with ``T = 1``), plus the sheet's kinds."""

    true_parameters: FloatArray
    true_poses: FloatArray
    measured_poses: FloatArray
    readings: FloatArray
    kinds: tuple[str, ...]


def _drifted_poses(parameters: FloatArray, readings: FloatArray, guess: FloatArray,
                   drift_m: float, length_scale_m: float) -> FloatArray:
    """Poses ``(n, 6)`` of a robot with ``parameters (42,)`` at ``readings (n, 6)``, its leg
    offsets grown linearly from 0 at the first row to ``drift_m`` at the last."""
    from gough_pin.errors import ForwardKinematicsError
    from gough_pin.kinematics import closed_form

    n = readings.shape[0]
    per_step = np.tile(parameters, (n, 1)).reshape(n, 6, 7)
    per_step[:, :, 6] += drift_m * (np.arange(n) / max(n - 1, 1))[:, None]
    poses, residual = closed_form.forward_kinematics_many(
        per_step.reshape(n, 42), readings[:, None, :], guess[:, None, :], length_scale_m)
    if not np.all(residual < 1e-9 * length_scale_m):
        raise ForwardKinematicsError(
            "a simulated robot cannot reach the sheet's readings (forward kinematics residual "
            f"{np.nanmax(residual):.3g} m): the perturbation is too large for this platform",
            residual_m=float(np.nanmax(residual)))
    return poses[:, 0, :]


def simulate_sheet(platform: Platform, sheet: Sheet, seed: int, perturbation_m: float,
                   noise: NoiseModel, drift_m: float = 0.0) -> SheetExperiment:
    r"""The sheet's experiment on a seeded true robot (parameters perturbed uniformly by
    :math:`\pm` ``perturbation_m``): its readings commanded in order, the device measuring
    where the robot went, with noise.  ``drift_m`` lengthens every leg offset linearly in
    time, from 0 at the first step to ``drift_m`` at the last (thermal growth), so the drift
    check has something to find."""
    from gough_pin.kinematics.geometry import N_PARAMETERS

    nominal = platform.geometry
    rng = np.random.default_rng(seed)
    true = nominal.parameter_vector() + rng.uniform(-perturbation_m, perturbation_m,
                                                    size=N_PARAMETERS)
    n = len(sheet.kinds)
    true_poses = _drifted_poses(true, sheet.readings, sheet.poses, drift_m,
                                nominal.length_scale_m)
    pose_noise = np.concatenate([noise.sample(rng, (n, 3), noise.position_m),
                                 noise.sample(rng, (n, 3), noise.angle_rad)], axis=1)
    reading_noise = noise.sample(rng, (n, 6), noise.reading_m)
    return SheetExperiment(true_parameters=true[None], true_poses=true_poses[None],
                           measured_poses=(true_poses + pose_noise)[None],
                           readings=(sheet.readings + reading_noise)[None], kinds=sheet.kinds)


def simulate_device_sheet(truth: Any, sheet: Sheet, noise: NoiseModel,
                          rng: np.random.Generator, drift_m: float = 0.0
                          ) -> tuple[FloatArray, FloatArray]:
    """The sheet's experiment on a simulated rig (a
    :class:`~gough_pin.measurement.device_truth.DeviceTruth`): reported readings
    ``(n, 6)`` and device rows, as
    :func:`~gough_pin.calibration.device_experiments.simulate_measurements` with the legs
    drifting by ``drift_m`` over the run."""
    geometry, device, gains = truth.geometry, truth.device, truth.gains
    poses = _drifted_poses(geometry.parameter_vector(), sheet.readings * (1.0 + gains)[None],
                           sheet.poses, drift_m, geometry.length_scale_m)
    rows = device.measure(poses)
    amplitudes = np.where(np.array(device.row_units) == "rad", noise.angle_rad,
                          noise.position_m)
    measured = rows + noise.sample(rng, rows.shape, 1.0) * amplitudes[None]
    readings = sheet.readings + noise.sample(rng, sheet.readings.shape, noise.reading_m)
    return readings, measured
