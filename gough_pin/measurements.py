"""Measurement CSV files: measured poses and leg readings, one row per pose.

Columns ``x,y,z,q1,q2,q3,L1,L2,L3,L4,L5,L6``: the measured platform pose (m, rad; Euler
convention of :mod:`gough_pin.pose`) and the six sensor readings (m).  Angles may be given in
degrees instead, in columns ``q1_deg,q2_deg,q3_deg``.  Extra columns are ignored.
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Callable
from pathlib import Path

from gough_pin.errors import MeasurementError
from gough_pin.fileio import write_text_atomic
from gough_pin.geometry import Geometry
from gough_pin.pose import FloatArray
from gough_pin.pose_table import read_pose_table

READING_COLUMNS = tuple(f"L{k}" for k in range(1, 7))


def read_measurements_csv(
    path: str | os.PathLike[str], geometry: Geometry | None = None
) -> tuple[FloatArray, FloatArray]:
    """Poses ``(N, 6)`` [m, rad] and readings ``(N, 6)`` [m] from a measurement CSV.

    A missing column, an empty or non-numeric or non-finite cell, or (with ``geometry``) a
    reading more than one stroke outside the reading range raises :class:`MeasurementError`
    naming the file line and column.
    """
    table = read_pose_table(path, READING_COLUMNS, MeasurementError, "measurement")
    poses, readings = table[:, :6], table[:, 6:]
    if geometry is not None:
        far = geometry.implausible_reading(readings)
        if far is not None:
            row, col = far
            low, high = geometry.reading_range
            raise MeasurementError(
                f"measurement file {path} line {row + 2} column 'L{col + 1}': reading "
                f"{readings[row, col]:.6g} m is far outside the reading range [{low}, {high}] m "
                "(readings are in metres)")
        check_plausible_poses(geometry, poses, readings,
                              lambda row: f"measurement file {path} line {row + 2}")
    return poses, readings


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
    path: str | os.PathLike[str], poses: FloatArray, readings: FloatArray
) -> Path:
    """Write poses (m, rad) and readings (m) as a measurement CSV, atomically."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["x", "y", "z", "q1", "q2", "q3", *READING_COLUMNS])
    for pose, reading in zip(poses, readings):
        writer.writerow([repr(float(v)) for v in (*pose, *reading)])
    return write_text_atomic(path, buffer.getvalue())


def read_readings_csv(path: str | os.PathLike[str], geometry: Geometry | None = None
                      ) -> FloatArray:
    """Readings ``(N, 6)`` [m] from a CSV with columns ``L1..L6`` (others ignored); bad cells
    and (with ``geometry``) readings far outside the range name their line and column."""
    readings = read_pose_table(path, READING_COLUMNS, MeasurementError, "readings",
                               with_pose=False)
    if geometry is not None:
        check_reading_range(geometry, readings, f"readings file {path}")
    return readings


def check_reading_range(geometry: Geometry, readings: FloatArray, where: str) -> None:
    """Raise :class:`MeasurementError` naming ``where``, the line and the column of the first
    reading far outside the reading range (:meth:`Geometry.implausible_reading`)."""
    far = geometry.implausible_reading(readings)
    if far is not None:
        row, col = far
        raise MeasurementError(
            f"{where} line {row + 2} column 'L{col + 1}': reading {readings[row, col]:.6g} m "
            f"is far outside the reading range {geometry.reading_range.tolist()} m (readings "
            "are in metres)")
