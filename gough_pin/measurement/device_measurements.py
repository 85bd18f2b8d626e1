"""Measurement CSV files of a points device (laser tracker, CMM): readings and target points.

Columns ``L1..L6`` (encoder readings, m) then ``p1x,p1y,p1z[,p2x,p2y,p2z,...]`` (the targets'
positions in the device frame, m), one row per pose; extra columns are ignored, target
columns beyond the targets file are refused.  File rules (units, delimiters, comments, aliases):
:mod:`gough_pin.io.csv_table`.  The same
columns are what ``gough-pin predict`` writes for a calibrated points-device model.
"""

from __future__ import annotations

import csv
import io
import os
import re
from pathlib import Path

from gough_pin.errors import MeasurementError
from gough_pin.io.csv_table import SI, Units
from gough_pin.io.fileio import write_text_atomic
from gough_pin.io.pose_table import PoseRows, read_pose_rows, table_header
from gough_pin.kinematics.geometry import Geometry
from gough_pin.measurement.measurements import READING_COLUMNS, check_reading_range
from gough_pin.pose import FloatArray


def point_columns(n_targets: int) -> tuple[str, ...]:
    return tuple(f"p{j + 1}{axis}" for j in range(n_targets) for axis in "xyz")


def count_targets(path: str | os.PathLike[str]) -> int:
    """How many targets the header of a points CSV holds (``p<j>x`` columns, j = 1..k)."""
    table = table_header(path, MeasurementError, "measurement")
    found = sorted(int(m.group(1)) for name in table.columns
                   if (m := re.fullmatch(r"p(\d+)x", name)))
    if not found:
        raise MeasurementError(f"measurement file {path}: no target columns p1x,p1y,p1z "
                               f"(a points-device CSV has L1..L6,p1x,p1y,p1z,...)")
    if found != list(range(1, len(found) + 1)):
        raise MeasurementError(f"measurement file {path}: target columns must be numbered "
                               f"1..k without gaps, found p{found}x")
    return len(found)


def read_points_csv(path: str | os.PathLike[str], n_targets: int | None = None,
                    geometry: Geometry | None = None, units: Units = SI
                    ) -> tuple[FloatArray, FloatArray]:
    """Readings ``(n, 6)`` and device rows ``(n, 3k)`` of a points CSV (bad cells name their
    line and column; with ``geometry``, readings far out of range too).  With ``n_targets``
    (the targets file's count), a header with target columns beyond it is refused: data the
    fit would silently ignore."""
    rows = read_points_rows(path, n_targets, geometry, units)
    return rows.values[:, :6], rows.values[:, 6:]


def read_points_rows(path: str | os.PathLike[str], n_targets: int | None = None,
                     geometry: Geometry | None = None, units: Units = SI) -> PoseRows:
    """:func:`read_points_csv` as :class:`~gough_pin.io.pose_table.PoseRows` (values
    ``L1..L6, p1x..``, each row's file line, the ``kind`` column when there is one)."""
    k = count_targets(path) if n_targets is None else n_targets
    if n_targets is not None:
        table = table_header(path, MeasurementError, "measurement")
        beyond = sorted({int(m.group(1)) for name in table.columns
                         if (m := re.fullmatch(r"p(\d+)[xyz]", name))} - set(range(1, k + 1)))
        if beyond:
            raise MeasurementError(
                f"measurement file {path}: target columns for target(s) {beyond} but the "
                f"targets file has {k} target(s): another fixture or the wrong targets file "
                "(the extra data would be ignored)")
    rows = read_pose_rows(path, (*READING_COLUMNS, *point_columns(k)), MeasurementError,
                          "measurement", with_pose=False, units=units, text_columns=("kind",))
    if geometry is not None:
        check_reading_range(geometry, rows.values[:, :6], f"measurement file {path}",
                            rows.lines)
    return rows


def write_points_csv(path: str | os.PathLike[str], readings: FloatArray, rows: FloatArray,
                     kinds: tuple[str, ...] | None = None, units: Units = SI) -> Path:
    """Write readings and target points (m) as a points CSV, atomically; with ``kinds`` (an
    operator sheet's ``measure`` / ``drift``) a first column ``kind``; lengths in ``units``
    (the unit in the header, ``L1_mm``, when not metres)."""
    size = units.length_m
    suffix = "" if units.length_name == "m" else f"_{units.length_name}"
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow([*(["kind"] if kinds else []),
                     *(c + suffix for c in (*READING_COLUMNS, *point_columns(rows.shape[1] // 3)))])
    for k, (reading, row) in enumerate(zip(readings, rows)):
        writer.writerow([*([kinds[k]] if kinds else []),
                         *(repr(float(v) / size) for v in (*reading, *row))])
    return write_text_atomic(path, buffer.getvalue())
