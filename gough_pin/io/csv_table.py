r"""The one CSV reader under every gough_pin table (measurements, readings, candidates, points,
desired poses, operator sheets): the same rules everywhere.

What a file may look like:

* **Delimiter** ``,``, ``;`` or tab, detected from the header line (the one of the three it
  holds most of).  With ``;`` or tab a cell with one comma and no dot is a decimal comma
  (``0,25`` = 0.25).
* **Comments**: a line whose first non-blank character is ``#`` is skipped, before the header
  and anywhere after it; blank lines too.  Line numbers in errors are the file's own lines.
* A UTF-8 **byte-order mark** (spreadsheets' "CSV UTF-8").
* **Header names** are case-, blank- and underscore-insensitive with aliases: ``X``/``x``;
  ``L1``/``l1``/``leg1``/``Leg 1``/``leg_1``; ``p1x``/``P1_X``; ``qw``/``quat_w``.
* **Units** in a header name, as a suffix ``x_mm``, ``x [mm]``, ``x (mm)`` or ``q1_deg``; else
  the reader's default :class:`Units` (``--units`` on the command line; SI when not given).
  Lengths: m, cm, mm, um (µm, μm), nm; angles: rad, mrad, urad (µrad), deg.  A header unit wins
  over the default: it is what the file says of itself.
* **Orientation**: the Euler angles ``q1,q2,q3`` of :mod:`gough_pin.pose` or a unit quaternion
  ``qw,qx,qy,qz`` (by names, so either order ``qw..qz`` or ``qx..qw``; normalised when within
  :data:`QUATERNION_NORM_TOLERANCE` of 1).

Refused with an error naming the file, line and column (never a traceback): a row with more or
fewer fields than the header, a field of more than :data:`MAX_FIELD_CHARS` characters or a line
of more than :data:`MAX_LINE_CHARS`, an empty / non-numeric / non-finite cell, a value beyond
:data:`MAX_ABS_LENGTH_M` metres or :data:`MAX_ABS_ANGLE_RAD` radians, two columns meaning the
same thing (``x`` and ``X``; ``q1`` and ``q1_deg``), Euler angles together with a quaternion,
a partial quaternion, and angle columns of another convention (``rx,ry,rz``, ``roll,pitch,yaw``,
``a,b,c``): unsupported, and said so.
"""

from __future__ import annotations

import contextlib
import csv
import math
import os
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gough_pin.errors import GoughPinError
from gough_pin.pose import FloatArray, euler_from_rotation
from gough_pin.progress import progress_lines

#: metres per unit
LENGTH_UNITS: dict[str, float] = {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "µm": 1e-6,
                                  "μm": 1e-6, "micron": 1e-6, "nm": 1e-9}
#: radians per unit
ANGLE_UNITS: dict[str, float] = {"rad": 1.0, "mrad": 1e-3, "urad": 1e-6, "µrad": 1e-6,
                                 "μrad": 1e-6, "deg": math.pi / 180.0}
#: The longest line (characters) and field read; a longer one is a corrupted or hostile file.
MAX_LINE_CHARS = 1_000_000
MAX_FIELD_CHARS = 1_000
#: Largest magnitude accepted for a length [m] and an angle [rad] after unit conversion.
MAX_ABS_LENGTH_M = 1e6
MAX_ABS_ANGLE_RAD = 1e3
#: How far from 1 a quaternion's norm may be (rounded output of a measuring device).
QUATERNION_NORM_TOLERANCE = 1e-3

POSITION_COLUMNS = ("x", "y", "z")
EULER_COLUMNS = ("q1", "q2", "q3")
QUATERNION_COLUMNS = ("qw", "qx", "qy", "qz")
#: Angle columns of other conventions: named in the "unsupported" error.
_OTHER_CONVENTIONS = (("rx", "ry", "rz"), ("roll", "pitch", "yaw"), ("a", "b", "c"),
                      ("rotx", "roty", "rotz"), ("yaw", "pitch", "roll"))


@dataclass(frozen=True)
class Units:
    """Default units of a table's unitless columns: ``length_m`` metres and ``angle_rad``
    radians per unit (SI by default)."""

    length_name: str = "m"
    angle_name: str = "rad"

    @property
    def length_m(self) -> float:
        return LENGTH_UNITS[self.length_name]

    @property
    def angle_rad(self) -> float:
        return ANGLE_UNITS[self.angle_name]

    @property
    def is_si(self) -> bool:
        return self.length_name == "m" and self.angle_name == "rad"

    def __str__(self) -> str:
        return f"{self.length_name},{self.angle_name}"


SI = Units()


def parse_units(text: str | None) -> Units:
    """``--units``: a length unit, an angle unit or both, comma-separated in any order
    (``mm``, ``deg``, ``mm,deg``, ``um,rad``); ``None`` is SI."""
    if text is None:
        return SI
    length, angle = "m", "rad"
    seen: set[str] = set()
    for token in (t.strip() for t in str(text).split(",")):
        key = token.lower() if token.lower() in LENGTH_UNITS or token.lower() in ANGLE_UNITS \
            else token
        if key in LENGTH_UNITS and "length" not in seen:
            length, _ = key, seen.add("length")
        elif key in ANGLE_UNITS and "angle" not in seen:
            angle, _ = key, seen.add("angle")
        else:
            raise GoughPinError(
                f"--units {text!r}: {token!r} is not a length unit ({', '.join(LENGTH_UNITS)}) "
                f"nor an angle unit ({', '.join(ANGLE_UNITS)}), or is given twice "
                "(e.g. --units mm,deg)")
    return Units(length, angle)


_UNIT_SUFFIX = re.compile(r"^(?P<name>.*?)\s*(?:\[(?P<b>[^\]]+)\]|\((?P<p>[^)]+)\))$")


def canonical_name(raw: str) -> tuple[str, str | None]:
    """``(name, unit or None)`` of a header cell: ``'Leg 1 [mm]'`` -> ``('L1', 'mm')``,
    ``'q1_deg'`` -> ``('q1', 'deg')``, ``'P2_X'`` -> ``('p2x', None)``."""
    text = raw.replace("\ufeff", "").strip()
    unit = None
    match = _UNIT_SUFFIX.match(text)
    if match:
        text, unit = match.group("name"), (match.group("b") or match.group("p")).strip()
    elif "_" in text:
        head, tail = text.rsplit("_", 1)
        if head and (tail.lower() in LENGTH_UNITS or tail.lower() in ANGLE_UNITS
                     or tail in LENGTH_UNITS):
            text, unit = head, tail
    if unit is not None and unit.lower() in LENGTH_UNITS | ANGLE_UNITS:
        unit = unit.lower()
    key = re.sub(r"[\s_\-]+", "", text).lower()
    if m := re.fullmatch(r"(?:l|leg|reading)(\d)", key):
        return f"L{m.group(1)}", unit
    if m := re.fullmatch(r"(?:quat|quaternion|q)([wxyz])", key):
        return f"q{m.group(1)}", unit
    return key, unit


def _short(text: str, limit: int = 40) -> str:
    """``text`` for an error message: at most ``limit`` characters (a hostile field is not
    echoed whole)."""
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text)} characters)"


@dataclass
class CsvTable:
    """A CSV's parsed header (canonical column names with their header units) and, until
    :meth:`read_rows` consumes them, its remaining lines: the rows are streamed, converted as
    they are read, never held as text."""

    path: Path
    what: str
    error: type[Exception]
    raw_header: list[str]
    columns: dict[str, int]
    header_units: dict[str, str | None]
    header_line: int = 1
    delimiter: str = ","
    source: Iterator[tuple[int, str]] | None = field(default=None, repr=False)

    @property
    def decimal_comma(self) -> bool:
        return self.delimiter != ","

    def fail(self, message: str) -> Exception:
        return self.error(f"{self.what} file {self.path}{message}")

    def has(self, name: str) -> bool:
        return name in self.columns

    def raw_name(self, name: str) -> str:
        return _short(self.raw_header[self.columns[name]].strip())

    def header_text(self) -> str:
        return _short(",".join(h.strip() for h in self.raw_header), 200)

    def read_rows(self, names: Sequence[str], scale: Sequence[float], limit: Sequence[float],
                  text_names: Sequence[str] = ()
                  ) -> tuple[FloatArray, np.ndarray, dict[str, list[str]]]:
        """``(values (n, len(names)), file lines (n,), {text column: cells})``: each numeric
        column times ``scale`` [SI per file unit] and bounded by ``limit`` [SI]."""
        if self.source is None:
            raise RuntimeError("the rows of this table were read already")
        source, self.source = self.source, None
        indices = [self.columns[name] for name in names]
        text_indices = {name: self.columns[name] for name in text_names}
        texts: dict[str, list[str]] = {name: [] for name in text_names}
        chunks: list[FloatArray] = []
        chunk = np.empty((ROWS_PER_CHUNK, len(names)))
        lines: list[int] = []
        width = len(self.raw_header)
        reporter = progress_lines(f"reading {self.path.name}")
        filled = 0
        for number, text in source:
            cells = self._cells(number, text, width)
            if filled == ROWS_PER_CHUNK:
                chunks.append(chunk)
                chunk = np.empty((ROWS_PER_CHUNK, len(names)))
                filled = 0
                reporter(len(lines))
            for c, index in enumerate(indices):
                chunk[filled, c] = self._number(cells[index].strip(), number, names[c],
                                                scale[c], limit[c])
            for name, index in text_indices.items():
                texts[name].append(cells[index].strip())
            lines.append(number)
            filled += 1
        chunks.append(chunk[:filled])
        return np.concatenate(chunks), np.asarray(lines, dtype=int), texts

    def _cells(self, number: int, text: str, width: int) -> list[str]:
        try:
            cells = next(csv.reader([text], delimiter=self.delimiter))
        except csv.Error as exc:
            raise self.fail(f" line {number}: not CSV ({exc})") from None
        if len(cells) != width:
            raise self.fail(f" line {number} has {len(cells)} fields but the header (line "
                            f"{self.header_line}) has {width}")
        longest = max(range(width), key=lambda k: len(cells[k]))
        if len(cells[longest]) > MAX_FIELD_CHARS:
            raise self.fail(f" line {number} column '{_short(self.raw_header[longest].strip())}':"
                            f" a field of {len(cells[longest])} characters (at most "
                            f"{MAX_FIELD_CHARS}): not a number")
        return cells

    def _number(self, cell: str, number: int, name: str, scale: float, limit: float) -> float:
        try:
            value = float(cell)
        except ValueError:
            value = self._decimal_comma(cell, number, name)
        if not math.isfinite(value):
            raise self.fail(f" line {number} column '{name}' is not finite")
        value *= scale
        if abs(value) > limit:
            raise self.fail(f" line {number} column '{name}': {_short(cell)} is implausibly "
                            f"large (more than {limit:g} in SI units): wrong units or a "
                            "corrupted file")
        return value

    def _decimal_comma(self, cell: str, number: int, name: str) -> float:
        if self.decimal_comma and cell.count(",") == 1 and "." not in cell:
            try:
                return float(cell.replace(",", "."))
            except ValueError:
                pass
        raise self.fail(f" line {number} column '{name}': {_short(cell)!r} is not a number")


#: Rows converted per numpy block while streaming (memory grows by blocks, not by strings).
ROWS_PER_CHUNK = 10_000


def _lines(handle, table_path: Path, what: str, error: type[Exception]
           ) -> Iterator[tuple[int, str]]:
    """``(line number, text)`` of the non-comment, non-blank lines, bounded in length."""
    number = 0
    while True:
        text = handle.readline(MAX_LINE_CHARS + 1)
        if not text:
            return
        number += 1
        if len(text) > MAX_LINE_CHARS:
            raise error(f"{what} file {table_path} line {number} is longer than "
                        f"{MAX_LINE_CHARS} characters: not a table of numbers")
        stripped = text.strip()
        if not stripped or stripped.startswith("#"):
            continue
        yield number, text


def _delimiter(header: str) -> str:
    counts = {d: header.count(d) for d in (",", ";", "\t")}
    best = max(counts, key=lambda d: counts[d])
    return best if counts[best] else ","


@contextlib.contextmanager
def open_csv_table(path: str | os.PathLike[str], error: type[Exception], what: str
                   ) -> Iterator[CsvTable]:
    """The table of ``path`` with its header parsed and its rows ready to stream
    (:meth:`CsvTable.read_rows`) while the context is open; structural faults raise ``error``
    naming the ``what`` file and line."""
    path = Path(path)
    if not path.is_file():
        raise error(f"{what} file {path} does not exist" if not path.exists()
                    else f"{what} file {path} is not a file")
    try:
        with path.open(newline="", encoding="utf-8-sig") as handle:
            yield _header(handle, path, error, what)
    except UnicodeDecodeError:
        raise error(f"{what} file {path} is not a text (UTF-8 CSV) file") from None


def read_csv_header(path: str | os.PathLike[str], error: type[Exception], what: str
                    ) -> CsvTable:
    """Only the header of ``path`` (the rows are not read)."""
    with open_csv_table(path, error, what) as table:
        table.source = None
        return table


def _header(handle, path: Path, error: type[Exception], what: str) -> CsvTable:
    source = _lines(handle, path, what, error)
    first = next(source, None)
    if first is None:
        raise error(f"{what} file {path} holds no header (only comments or nothing)")
    header_line, header_text = first
    delimiter = _delimiter(header_text)
    try:
        raw = next(csv.reader([header_text], delimiter=delimiter))
    except csv.Error as exc:
        raise error(f"{what} file {path} line {header_line}: not CSV ({exc})") from None
    table = CsvTable(path, what, error, raw, {}, {}, header_line, delimiter, source)
    for index, cell in enumerate(raw):
        if len(cell) > MAX_FIELD_CHARS:
            raise table.fail(f" line {header_line}: a header name of {len(cell)} characters "
                             f"(at most {MAX_FIELD_CHARS})")
        name, unit = canonical_name(cell)
        if not name:
            continue
        if name in table.columns:
            raise table.fail(f" line {header_line}: columns "
                             f"'{_short(raw[table.columns[name]].strip())}' and "
                             f"'{_short(cell.strip())}' both give '{_short(name)}'; keep one "
                             "so the file is not ambiguous")
        table.columns[name] = index
        table.header_units[name] = unit
    return table


def column_kind(name: str) -> str:
    """``'length'``, ``'angle'`` or ``'number'`` (dimensionless) for a canonical column."""
    if name in POSITION_COLUMNS or re.fullmatch(r"L\d|p\d+[xyz]|d", name):  # d: a ballbar
        return "length"
    if name in EULER_COLUMNS:
        return "angle"
    return "number"


def output_column(name: str, units: Units) -> tuple[str, float]:
    """``(header name, SI per written unit)`` of a canonical column written in ``units``:
    ``('L1_mm', 1e-3)``; SI columns keep their plain name (``'L1'``, ``'q1'``)."""
    kind = column_kind(name)
    if kind == "length" and units.length_name != "m":
        return f"{name}_{units.length_name}", units.length_m
    if kind == "angle" and units.angle_name != "rad":
        return f"{name}_{units.angle_name}", units.angle_rad
    return name, 1.0


def unit_scale(table: CsvTable, name: str, units: Units) -> tuple[float, float]:
    """``(SI per file unit, SI magnitude limit)`` of column ``name``."""
    kind = column_kind(name)
    unit = table.header_units.get(name)
    if kind == "length":
        if unit is not None and unit not in LENGTH_UNITS:
            raise table.fail(f": column '{table.raw_name(name)}' has unit {_short(unit)!r}, "
                             f"not a length unit ({', '.join(LENGTH_UNITS)})")
        return (units.length_m if unit is None else LENGTH_UNITS[unit]), MAX_ABS_LENGTH_M
    if kind == "angle":
        if unit is not None and unit not in ANGLE_UNITS:
            raise table.fail(f": column '{table.raw_name(name)}' has unit {_short(unit)!r}, "
                             f"not an angle unit ({', '.join(ANGLE_UNITS)})")
        return (units.angle_rad if unit is None else ANGLE_UNITS[unit]), MAX_ABS_ANGLE_RAD
    if unit is not None:
        raise table.fail(f": column '{table.raw_name(name)}' is dimensionless but has a unit "
                         f"{_short(unit)!r}")
    return 1.0, 10.0 if name in QUATERNION_COLUMNS else np.inf


def orientation_columns(table: CsvTable) -> str:
    """``'euler'`` or ``'quaternion'``; raise on both, a partial set or another convention."""
    euler = [c for c in EULER_COLUMNS if table.has(c)]
    quaternion = [c for c in QUATERNION_COLUMNS if table.has(c)]
    if euler and quaternion:
        raise table.fail(f": both Euler angles ({', '.join(euler)}) and quaternion columns "
                         f"({', '.join(quaternion)}): unsupported, keep one orientation")
    if quaternion:
        missing = [c for c in QUATERNION_COLUMNS if not table.has(c)]
        if missing:
            raise table.fail(f": a partial quaternion, missing column(s) {missing} (a "
                             "quaternion needs qw,qx,qy,qz in any order)")
        return "quaternion"
    if not euler:
        for names in _OTHER_CONVENTIONS:
            if all(table.has(n) for n in names):
                raise table.fail(
                    f": angle columns {','.join(names)} are unsupported (another Euler "
                    "convention?); gough_pin reads q1,q2,q3 with R = Rz(q3) Ry(q2) Rx(q1) "
                    "(extrinsic x-y-z) or a unit quaternion qw,qx,qy,qz")
    return "euler"


def quaternions_to_euler(table: CsvTable, quaternions: FloatArray, lines: np.ndarray
                         ) -> FloatArray:
    """Euler angles ``(n, 3)`` of quaternion rows ``(n, 4)`` ``[w, x, y, z]`` (refusing one
    whose norm is not 1 within the tolerance)."""
    norms = np.linalg.norm(quaternions, axis=1)
    bad = np.flatnonzero(np.abs(norms - 1.0) > QUATERNION_NORM_TOLERANCE)
    if bad.size:
        r = int(bad[0])
        raise table.fail(f" line {lines[r]}: quaternion qw,qx,qy,qz has norm "
                         f"{norms[r]:.6g}, not 1 (within {QUATERNION_NORM_TOLERANCE:g})")
    w, x, y, z = (quaternions / norms[:, None]).T
    rot = np.empty((len(w), 3, 3))
    rot[:, 0, 0] = 1 - 2 * (y * y + z * z)
    rot[:, 0, 1] = 2 * (x * y - z * w)
    rot[:, 0, 2] = 2 * (x * z + y * w)
    rot[:, 1, 0] = 2 * (x * y + z * w)
    rot[:, 1, 1] = 1 - 2 * (x * x + z * z)
    rot[:, 1, 2] = 2 * (y * z - x * w)
    rot[:, 2, 0] = 2 * (x * z - y * w)
    rot[:, 2, 1] = 2 * (y * z + x * w)
    rot[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return euler_from_rotation(rot)
