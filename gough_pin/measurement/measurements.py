"""Measurement CSV files: measured poses and leg readings, one row per pose.

Columns ``x,y,z,q1,q2,q3,L1,L2,L3,L4,L5,L6``: the measured platform pose (m, rad; Euler
convention of :mod:`gough_pin.pose`, or a quaternion ``qw,qx,qy,qz``) and the six sensor
readings (m).  Other units in the header (``q1_deg``, ``x [mm]``) or as the reader's default
(``--units``), delimiters, comments and header aliases: :mod:`gough_pin.io.csv_table`.  Extra
columns are ignored, except ``kind`` (``measure`` / ``drift``: an operator sheet's drift checks,
:mod:`gough_pin.measurement.sheet`).
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

from gough_pin.errors import MeasurementError
from gough_pin.io.csv_table import SI, Units, output_column
from gough_pin.io.fileio import write_text_atomic
from gough_pin.io.pose_table import PoseRows, read_pose_rows
from gough_pin.kinematics.geometry import Geometry
from gough_pin.pose import FloatArray

READING_COLUMNS = tuple(f"L{k}" for k in range(1, 7))


def read_measurements_csv(
    path: str | os.PathLike[str], geometry: Geometry | None = None, units: Units = SI
) -> tuple[FloatArray, FloatArray]:
    """Poses ``(N, 6)`` [m, rad] and readings ``(N, 6)`` [m] from a measurement CSV.

    A missing column, an empty or non-numeric or non-finite cell, or (with ``geometry``) a
    reading more than one stroke outside the reading range raises :class:`MeasurementError`
    naming the file line and column.
    """
    table = read_measurement_rows(path, geometry, units)
    return table.values[:, :6], table.values[:, 6:]


def read_measurement_rows(path: str | os.PathLike[str], geometry: Geometry | None = None,
                          units: Units = SI) -> PoseRows:
    """:func:`read_measurements_csv` as :class:`~gough_pin.io.pose_table.PoseRows` (values
    ``(N, 12)``, each row's file line, the ``kind`` column when there is one)."""
    rows = read_pose_rows(path, READING_COLUMNS, MeasurementError, "measurement", units=units,
                          text_columns=("kind",))
    poses, readings = rows.values[:, :6], rows.values[:, 6:]
    if geometry is not None:
        far = geometry.implausible_reading(readings)
        if far is not None:
            row, col = far
            low, high = geometry.reading_range
            raise MeasurementError(
                f"measurement file {path} line {rows.lines[row]} column 'L{col + 1}': reading "
                f"{readings[row, col]:.6g} m is far outside the reading range [{low}, {high}] m "
                "(metres unless --units or the header names a unit, e.g. L1_mm)")
        check_plausible_poses(geometry, poses, readings,
                              lambda row: f"measurement file {path} line {rows.lines[row]}")
    return rows


def check_plausible_poses(geometry: Geometry, poses: FloatArray, readings: FloatArray,
                          where: Callable[[int], str]) -> None:
    """Raise :class:`MeasurementError` naming ``where(row)`` for the first row whose reading no
    manufacturing error explains at its pose (:meth:`Geometry.implausible_pose`)."""
    wrong = geometry.implausible_pose(poses, readings)
    if wrong is not None:
        row, leg, mismatch, limit = wrong
        raise MeasurementError(
            f"{where(row)}: leg {leg + 1}'s reading is {mismatch:.3g} m away from the nominal "
            f"leg length at that pose (more than {limit:.3g} m): a wrong pose (angles in "
            "degrees under q1..q3?), wrong units or another platform?")


def write_measurements_csv(
    path: str | os.PathLike[str], poses: FloatArray, readings: FloatArray,
    kinds: tuple[str, ...] | None = None, units: Units = SI
) -> Path:
    """Write poses (m, rad) and readings (m) as a measurement CSV, atomically; with ``kinds``
    (an operator sheet's ``measure`` / ``drift``) a first column ``kind``; in ``units`` with
    the unit in the header (``x_mm``, ``q1_deg``) when they are not SI."""
    columns = [output_column(c, units) for c in ("x", "y", "z", "q1", "q2", "q3",
                                                  *READING_COLUMNS)]
    scale = np.array([size for _, size in columns])
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow([*(["kind"] if kinds else []), *(name for name, _ in columns)])
    for k, (pose, reading) in enumerate(zip(poses, readings)):
        writer.writerow([*([kinds[k]] if kinds else []),
                         *(repr(float(v)) for v in np.concatenate([pose, reading]) / scale)])
    return write_text_atomic(path, buffer.getvalue())


def read_readings_csv(path: str | os.PathLike[str], geometry: Geometry | None = None,
                      units: Units = SI) -> FloatArray:
    """Readings ``(N, 6)`` [m] from a CSV with columns ``L1..L6`` (others ignored); bad cells
    and (with ``geometry``) readings far outside the range name their line and column."""
    rows = read_pose_rows(path, READING_COLUMNS, MeasurementError, "readings",
                          with_pose=False, units=units)
    if geometry is not None:
        check_reading_range(geometry, rows.values, f"readings file {path}", rows.lines)
    return rows.values


def check_reading_range(geometry: Geometry, readings: FloatArray, where: str,
                        lines: np.ndarray | None = None) -> None:
    """Raise :class:`MeasurementError` naming ``where``, the line and the column of the first
    reading far outside the reading range (:meth:`Geometry.implausible_reading`); ``lines``
    are the rows' file lines (default: row + 2, a file without comments)."""
    far = geometry.implausible_reading(readings)
    if far is not None:
        row, col = far
        line = row + 2 if lines is None else int(lines[row])
        raise MeasurementError(
            f"{where} line {line} column 'L{col + 1}': reading {readings[row, col]:.6g} m "
            f"is far outside the reading range {geometry.reading_range.tolist()} m (metres "
            "unless --units or the header names a unit, e.g. L1_mm)")
