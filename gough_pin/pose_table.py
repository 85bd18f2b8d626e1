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


def read_pose_table(path: str | os.PathLike[str], extra_columns: tuple[str, ...],
                    error: type[Exception], what: str) -> FloatArray:
    """Rows ``(N, 6 + len(extra_columns))``: the pose (angles converted to rad), then extras.

    A missing file or column, an empty, non-numeric or non-finite cell, or an empty table
    raises ``error`` with a message naming the ``what`` file, line and column.
    """
    path = Path(path)
    if not path.exists():
        raise error(f"{what} file {path} does not exist")
    with path.open(newline="", encoding="utf-8") as handle:
        reader = csv.DictReader(handle)
        header = [name.strip() for name in (reader.fieldnames or [])]
        degrees = all(f"q{k}_deg" in header for k in (1, 2, 3))
        angles = [f"q{k}_deg" for k in (1, 2, 3)] if degrees else ["q1", "q2", "q3"]
        columns = ["x", "y", "z", *angles, *extra_columns]
        missing = [c for c in columns if c not in header]
        if missing:
            raise error(f"{what} file {path}: missing column(s) {missing} "
                        f"(expected {','.join(columns)})")
        rows = []
        for line, raw in enumerate(reader, start=2):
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
