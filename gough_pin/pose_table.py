"""CSV tables of poses (candidate lists, measurement files): one reader for both.

Columns ``x,y,z,q1,q2,q3`` (m, rad) or, for angles in degrees, ``x,y,z,q1_deg,q2_deg,q3_deg``,
then any further numeric columns the caller asks for.  Extra columns are ignored.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np

from gough_pin.pose import FloatArray
from gough_pin.progress import progress_lines


def read_pose_table(path: str | os.PathLike[str], extra_columns: tuple[str, ...],
                    error: type[Exception], what: str, with_pose: bool = True) -> FloatArray:
    """Rows ``(N, 6 + len(extra_columns))``: the pose (angles converted to rad), then extras
    (only the extras when ``with_pose`` is False).

    A missing file or column, an empty, non-numeric or non-finite cell, or an empty table
    raises ``error`` with a message naming the ``what`` file, line and column.
    """
    path = Path(path)
    if not path.is_file():
        raise error(f"{what} file {path} does not exist" if not path.exists()
                    else f"{what} file {path} is not a file")
    try:
        return _read(path, extra_columns, error, what, with_pose)
    except UnicodeDecodeError:
        raise error(f"{what} file {path} is not a text (UTF-8 CSV) file") from None


def _read(path: Path, extra_columns: tuple[str, ...], error: type[Exception], what: str,
          with_pose: bool) -> FloatArray:
    # utf-8-sig: spreadsheets' "CSV UTF-8" starts with a byte-order mark
    with path.open(newline="", encoding="utf-8-sig") as handle:
        reader = csv.DictReader(handle)
        header = [name.strip() for name in (reader.fieldnames or [])]
        degrees = all(f"q{k}_deg" in header for k in (1, 2, 3))
        radians = any(f"q{k}" in header for k in (1, 2, 3))
        if degrees and radians:
            raise error(f"{what} file {path}: both q1..q3 (rad) and q1_deg..q3_deg columns; "
                        "keep one set so the angles are not ambiguous")
        angles = [f"q{k}_deg" for k in (1, 2, 3)] if degrees else ["q1", "q2", "q3"]
        pose = ["x", "y", "z", *angles] if with_pose else []
        degrees = degrees and with_pose
        columns = [*pose, *extra_columns]
        missing = [c for c in columns if c not in header]
        if missing:
            raise error(f"{what} file {path}: missing column(s) {missing} "
                        f"(expected {','.join(columns)})")
        rows = []
        reporter = progress_lines(f"reading {path.name}")
        for line, raw in enumerate(reader, start=2):
            if line % 10000 == 0:
                reporter(line - 1)
            row = {(k or "").strip(): (v or "").strip() for k, v in raw.items()}
            values = []
            for column in columns:
                try:
                    value = float(row.get(column, ""))
                except ValueError:
                    raise error(f"{what} file {path} line {line} column '{column}': "
                                f"{row.get(column, '')!r} is not a number") from None
                if not np.isfinite(value):
                    raise error(f"{what} file {path} line {line} column '{column}' is not "
                                "finite")
                values.append(value)
            rows.append(values)
    if not rows:
        raise error(f"{what} file {path} holds no row")
    table = np.array(rows)
    if degrees:
        table[:, 3:6] = np.radians(table[:, 3:6])
    return table
