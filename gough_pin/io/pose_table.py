"""CSV tables of poses (candidate lists, measurement files, desired poses): one reader for all.

Columns ``x,y,z`` and the orientation (Euler ``q1,q2,q3`` or a quaternion ``qw,qx,qy,qz``),
then any further numeric columns the caller asks for; extra columns are ignored.  The file
rules (delimiter, comments, header aliases, units, limits) are those of
:mod:`gough_pin.io.csv_table`; everything returned is SI (m, rad).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from gough_pin.io.csv_table import (
    POSITION_COLUMNS,
    QUATERNION_COLUMNS,
    SI,
    CsvTable,
    Units,
    open_csv_table,
    orientation_columns,
    quaternions_to_euler,
    read_csv_header,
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
    with open_csv_table(path, error, what) as table:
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
            raise table.fail(f": missing column(s) {missing} (expected {','.join(columns)}; "
                             f"header {table.header_text()})")
        scales = [unit_scale(table, c, units) for c in columns]
        present = [name for name in text_columns if table.has(name)]
        values, lines, texts = table.read_rows(columns, [s for s, _ in scales],
                                               [m for _, m in scales], present)
    if not len(lines):
        raise table.fail(" holds no row")
    if orientation == "quaternion":
        values = np.concatenate([values[:, :3],
                                 quaternions_to_euler(table, values[:, 3:7], lines),
                                 values[:, 7:]], axis=1)
    text = {name: texts.get(name) for name in text_columns}
    return PoseRows(values=values, lines=lines, text=text)


def table_header(path: str | os.PathLike[str], error: type[Exception], what: str) -> CsvTable:
    """The parsed header (canonical names) of a CSV, rows unread, for callers that decide the
    columns from the header (e.g. how many targets a points CSV holds)."""
    return read_csv_header(path, error, what)
