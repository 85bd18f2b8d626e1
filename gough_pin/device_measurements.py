"""Measurement CSV files of a points device (laser tracker, CMM): readings and target points.

Columns ``L1..L6`` (encoder readings, m) then ``p1x,p1y,p1z[,p2x,p2y,p2z,...]`` (the targets'
positions in the device frame, m), one row per pose; extra columns are ignored.  The same
columns are what ``gough-pin predict`` writes for a calibrated points-device model.
"""

from __future__ import annotations

import csv
import io
import os
import re
from pathlib import Path

from gough_pin.errors import MeasurementError
from gough_pin.fileio import write_text_atomic
from gough_pin.geometry import Geometry
from gough_pin.measurements import READING_COLUMNS, check_reading_range
from gough_pin.pose import FloatArray
from gough_pin.pose_table import read_pose_table


def point_columns(n_targets: int) -> tuple[str, ...]:
    return tuple(f"p{j + 1}{axis}" for j in range(n_targets) for axis in "xyz")


def count_targets(path: str | os.PathLike[str]) -> int:
    """How many targets the header of a points CSV holds (``p<j>x`` columns, j = 1..k)."""
    path = Path(path)
    try:
        with path.open(newline="", encoding="utf-8-sig") as handle:
            header = [name.strip() for name in next(csv.reader(handle), [])]
    except FileNotFoundError:
        raise MeasurementError(f"measurement file {path} does not exist") from None
    except UnicodeDecodeError:
        raise MeasurementError(f"measurement file {path} is not a text (UTF-8 CSV) file"
                               ) from None
    found = sorted(int(m.group(1)) for name in header if (m := re.fullmatch(r"p(\d+)x", name)))
    if not found:
        raise MeasurementError(f"measurement file {path}: no target columns p1x,p1y,p1z "
                               f"(a points-device CSV has L1..L6,p1x,p1y,p1z,...)")
    if found != list(range(1, len(found) + 1)):
        raise MeasurementError(f"measurement file {path}: target columns must be numbered "
                               f"1..k without gaps, found p{found}x")
    return len(found)


def read_points_csv(path: str | os.PathLike[str], n_targets: int | None = None,
                    geometry: Geometry | None = None) -> tuple[FloatArray, FloatArray]:
    """Readings ``(n, 6)`` and device rows ``(n, 3k)`` of a points CSV (bad cells name their
    line and column; with ``geometry``, readings far out of range too)."""
    k = count_targets(path) if n_targets is None else n_targets
    table = read_pose_table(path, (*READING_COLUMNS, *point_columns(k)), MeasurementError,
                            "measurement", with_pose=False)
    readings, rows = table[:, :6], table[:, 6:]
    if geometry is not None:
        check_reading_range(geometry, readings, f"measurement file {path}")
    return readings, rows


def write_points_csv(path: str | os.PathLike[str], readings: FloatArray, rows: FloatArray
                     ) -> Path:
    """Write readings and target points (m) as a points CSV, atomically."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow([*READING_COLUMNS, *point_columns(rows.shape[1] // 3)])
    for reading, row in zip(readings, rows):
        writer.writerow([repr(float(v)) for v in (*reading, *row)])
    return write_text_atomic(path, buffer.getvalue())
