"""CSV tables of poses (candidate lists, measurement files, desired poses): one reader for all.

Columns ``x,y,z`` and the orientation (Euler ``q1,q2,q3`` or a quaternion ``qw,qx,qy,qz``),
then any further numeric columns the caller asks for; extra columns are ignored.  The file
rules (delimiter, comments, header aliases, units, limits) are those of
:mod:`gough_pin.csv_table`; everything returned is SI (m, rad).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from gough_pin.csv_table import (
    POSITION_COLUMNS,
    QUATERNION_COLUMNS,
    SI,
    CsvTable,
    Units,
    orientation_columns,
    quaternions_to_euler,
    read_csv_table,
    unit_scale,
)
from gough_pin.pose import FloatArray


@dataclass(frozen=True)
class PoseRows:
    """A read pose table: ``values (N, 6 + k)`` (SI; only the extras without a pose), each
    row's file ``lines (N,)`` and the requested text columns (``None`` when absent)."""

    values: FloatArray
    lines: np.ndarray
    text: dict[str, list[str] | None]


def read_pose_table(path: str | os.PathLike[str], extra_columns: tuple[str, ...],
                    error: type[Exception], what: str, with_pose: bool = True,
                    units: Units = SI) -> FloatArray:
    """Rows ``(N, 6 + len(extra_columns))``: the pose [m, rad], then the extras (only the
    extras when ``with_pose`` is False), converted from the file's units (header suffixes, else
    ``units``).

    A missing file or column, an empty, non-numeric, non-finite or implausibly large cell, a
    ragged row or an empty table raises ``error`` with a message naming the ``what`` file, line
    and column.
    """
    return read_pose_rows(path, extra_columns, error, what, with_pose, units).values


def read_pose_rows(path: str | os.PathLike[str], extra_columns: tuple[str, ...],
                   error: type[Exception], what: str, with_pose: bool = True,
                   units: Units = SI, text_columns: tuple[str, ...] = ()) -> PoseRows:
    """:func:`read_pose_table` with each row's file line and the optional ``text_columns``."""
    table = read_csv_table(path, error, what)
    orientation = orientation_columns(table) if with_pose else "none"
    if orientation == "quaternion":
        pose = [*POSITION_COLUMNS, *QUATERNION_COLUMNS]
    elif orientation == "euler":
        pose = [*POSITION_COLUMNS, "q1", "q2", "q3"]
    else:
        pose = []
    columns = [*pose, *extra_columns]
    missing = [c for c in columns if not table.has(c)]
    if missing:
        raise table.fail(f": missing column(s) {missing} (expected {','.join(columns)}; header "
                         f"{','.join(h.strip() for h in table.raw_header)})")
    if not table.rows:
        raise table.fail(" holds no row")
    scales = [unit_scale(table, c, units) for c in columns]
    values = table.numbers(columns, [s for s, _ in scales], [m for _, m in scales])
    if orientation == "quaternion":
        values = np.concatenate([values[:, :3], quaternions_to_euler(table, values[:, 3:7]),
                                 values[:, 7:]], axis=1)
    text = {name: table.text_column(name) if table.has(name) else None for name in text_columns}
    return PoseRows(values=values, lines=np.asarray(table.lines), text=text)


def table_header(path: str | os.PathLike[str], error: type[Exception], what: str) -> CsvTable:
    """The parsed table (canonical header names included) of a CSV, for callers that decide
    the columns from the header (e.g. how many targets a points CSV holds)."""
    return read_csv_table(path, error, what)
