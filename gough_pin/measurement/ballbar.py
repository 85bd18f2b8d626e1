r"""A telescoping ballbar: the distance from a ball on the platform to a ball on the table.

The machine-tool check.  A ball is fixed on the platform at :math:`t` (platform frame), a
magnetic cup holds the other ball at one of :math:`S` *stations* :math:`c_s` on the table (base
frame); the bar reads the distance between the two ball centres.  With the platform pose
:math:`X = (P, R)` (base frame), a record at station :math:`s` reads

.. math::  d = \lVert x - c_s \rVert, \qquad x = P + R t .

Derivatives (one row per record), with :math:`u = (x - c_s) / d`: for the platform twist
:math:`[v, \omega]` (base-frame axes), :math:`\partial d = u^T v + ((R t) \times u)^T \omega`;
:math:`\partial d / \partial c_s = -u^T`; :math:`\partial d / \partial t = u^T R` (tested
against finite differences).

Unknowns (the instrument protocol of :mod:`gough_pin.measurement.devices`): the table ball
centres :math:`c_1..c_S` are base-side (they move with the base frame), the platform ball
:math:`t` is platform-side.  Both are always identified, each with the fixture tolerance as its
prior.  The bar's length offset is **not** modelled: a telescoping ballbar is zeroed in its
setting fixture before use (an offset :math:`d_0` would be one more unknown, nearly collinear
with the leg offsets and the ball positions on a small workspace).

Gauge: a distance sees neither the base frame nor the platform frame.  A rigid motion
:math:`G` of the base side (:math:`a_i \to G a_i`, :math:`c_s \to G c_s`) and a rigid motion
:math:`H` of the platform side (:math:`b_i \to H b_i`, :math:`t \to H t`) change no reading:
12 unseen combinations, whatever the number of stations (checked numerically: the null space
of the stacked Jacobian over many random poses is exactly these 12 directions, on the bundled
platform and on other shapes; tests/test_ballbar.py).  They are fixed by the convention of
:mod:`gough_pin.measurement.gauge` (the frames in which the anchors and balls moved least from
the drawing).

Experiment: a planned pose is measured at every station (records pose-major: pose 1 at
stations 1..S, pose 2, ...; a measurement CSV may hold its rows in any order, each says its
station).  Measurement CSV ``L1..L6,d`` with an optional ``station`` column (1-based, default
1); instrument YAML::

    device: ballbar
    platform_ball: [x, y, z]         # platform frame, m (the drawing of the fixture)
    stations: [[x, y, z], ...]       # base frame, m: one per table ball position
"""

from __future__ import annotations

import csv
import io
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pinocchio as pin

from gough_pin.errors import MeasurementError
from gough_pin.io.fileio import read_yaml, write_text_atomic
from gough_pin.measurement.devices import _number_table, rigid_point_motion
from gough_pin.pose import FloatArray, rotation_matrices

#: Column of the bar's reading in a measurement CSV, and of the station (1-based).
DISTANCE_COLUMN, STATION_COLUMN = "d", "station"


@dataclass(frozen=True, eq=False)
class BallbarDevice:
    """A ballbar with its platform ball at ``platform_ball_m (3,)`` (platform frame) and the
    table ball stations ``stations_m (S, 3)`` (base frame); ``row_stations (n,)``: the
    0-based station of each measurement record (``None``: every record at station 1, allowed
    only with one station)."""

    platform_ball_m: FloatArray
    stations_m: FloatArray
    row_stations: np.ndarray | None = None
    kind: str = "ballbar"

    base_unknown_by_default: ClassVar[bool] = True
    record_noun: ClassVar[str] = "distance"
    records_are_poses: ClassVar[bool] = False
    has_frame: ClassVar[bool] = False

    def __post_init__(self) -> None:
        ball = np.asarray(self.platform_ball_m, dtype=float)
        stations = np.asarray(self.stations_m, dtype=float)
        if ball.shape != (3,) or not np.all(np.isfinite(ball)):
            raise MeasurementError(f"the ballbar's platform ball must be 3 finite numbers [x, y, "
                                   f"z] (m), got {np.shape(self.platform_ball_m)}")
        if stations.ndim != 2 or stations.shape[1] != 3 or len(stations) < 1 or not np.all(
                np.isfinite(stations)):
            raise MeasurementError(f"the ballbar's stations must be S >= 1 finite points [x, y, "
                                   f"z] (m), got shape {stations.shape}")
        object.__setattr__(self, "platform_ball_m", ball)
        object.__setattr__(self, "stations_m", stations)
        if self.row_stations is not None:
            labels = np.asarray(self.row_stations)
            if labels.ndim != 1 or (labels.size and (
                    not np.issubdtype(labels.dtype, np.integer) or labels.min() < 0
                    or labels.max() >= len(stations))):
                raise MeasurementError(f"ballbar stations of the rows must be integers in 0.."
                                       f"{len(stations) - 1} (0-based), got {labels!r}")
            object.__setattr__(self, "row_stations", labels.astype(int))

    def __repr__(self) -> str:
        bound = "" if self.row_stations is None else f", {len(self.row_stations)} records"
        return (f"BallbarDevice(ball {np.round(self.platform_ball_m, 6).tolist()} m, "
                f"{self.n_stations} station(s){bound})")

    # ---------------------------------------------------------------- rows
    @property
    def n_stations(self) -> int:
        return len(self.stations_m)

    @property
    def rows(self) -> int:
        return 1

    @property
    def columns(self) -> tuple[str, ...]:
        return (DISTANCE_COLUMN,)

    @property
    def row_units(self) -> tuple[str, ...]:
        return ("m",)

    def _stations_of(self, n: int) -> np.ndarray:
        if self.row_stations is None:
            if self.n_stations > 1:
                raise MeasurementError(f"a ballbar with {self.n_stations} stations needs the "
                                       "station of every record (the CSV's station column)")
            return np.zeros(n, dtype=int)
        if len(self.row_stations) != n:
            raise MeasurementError(f"{n} poses for {len(self.row_stations)} ballbar records")
        return self.row_stations

    def _rows(self, poses: FloatArray, jacobians: bool = True, base: bool = False,
              platform: bool = False
              ) -> tuple[FloatArray, FloatArray | None, FloatArray | None]:
        """:meth:`rows_many` of this one ballbar at ``poses (n, 6)``, the batch axis dropped:
        the one-at-a-time calls below are this, so the formulas live once."""
        measured, twist, own = type(self).rows_many([self], poses[None], jacobians, base,
                                                     platform)
        return measured[0], None if twist is None else twist[0], None if own is None else own[0]

    def measure(self, poses: FloatArray) -> FloatArray:
        """Distances ``(n, 1)`` of the records at ``poses (n, 6)`` (m)."""
        return self._rows(poses, jacobians=False)[0]

    def residuals(self, measured: FloatArray, predicted: FloatArray) -> FloatArray:
        return measured - predicted

    def twist_jacobian(self, poses: FloatArray) -> FloatArray:
        """``(n, 1, 6)``: :math:`[u^T, ((R t) \\times u)^T]`."""
        return self._rows(poses)[1]

    @classmethod
    def rows_many(cls, devices: list[BallbarDevice], poses: FloatArray, jacobians: bool = True,
                  base: bool = True, platform: bool = True
                  ) -> tuple[FloatArray, FloatArray | None, FloatArray | None]:
        """:func:`~gough_pin.measurement.devices.rows_many` in one pass: ``T`` ballbars (the
        same records' stations, each its own ball centres) at poses ``(T, n, 6)``: distances
        :math:`|P + R t - c_s|`, rows :math:`[u^T, ((R t) \\times u)^T]` per twist,
        :math:`-u^T` in the station's columns, :math:`u^T R` per platform ball."""
        trials, n = poses.shape[:2]
        stations_of = devices[0]._stations_of(n)
        balls = np.array([d.platform_ball_m for d in devices])  # (T, 3)
        stations = np.array([d.stations_m for d in devices])  # (T, S, 3)
        rot = rotation_matrices(poses.reshape(-1, 6)[:, 3:]).reshape(trials, n, 3, 3)
        arm = (rot @ balls[:, None, :, None])[..., 0]  # R t (T, n, 3)
        bar = poses[..., :3] + arm - stations[:, stations_of]
        length = np.linalg.norm(bar, axis=2)
        measured = length[..., None]
        if not jacobians:
            return measured, None, None
        unit = bar / length[..., None]
        twist = np.concatenate([unit, np.cross(arm, unit)], axis=2)[:, :, None, :]
        columns = []
        if base:
            jac = np.zeros((trials, n, devices[0].n_stations, 3))
            jac[:, np.arange(n), stations_of] = -unit
            columns.append(jac.reshape(trials, n, 1, -1))
        if platform:
            columns.append(unit[..., None, :] @ rot)  # u^T R (T, n, 1, 3)
        own = np.concatenate(columns, axis=3) if columns else None
        return measured, twist, own

    # ---------------------------------------------------------------- base side: stations
    @property
    def base_unknown_names(self) -> tuple[str, ...]:
        return tuple(f"c{s + 1}_{axis}" for s in range(self.n_stations) for axis in "xyz")

    def base_unknowns(self, reference: Any = None) -> FloatArray:  # noqa: ARG002 - absolute
        return self.stations_m.reshape(-1).copy()

    def with_base_unknowns(self, vector: FloatArray) -> BallbarDevice:
        return BallbarDevice(self.platform_ball_m, np.asarray(vector, dtype=float).reshape(-1, 3),
                             self.row_stations)

    def base_unknown_jacobian(self, poses: FloatArray) -> FloatArray:
        """``(n, 1, 3S)``: :math:`-u^T` in the record's station's columns."""
        return self._rows(poses, base=True)[2]

    def base_prior_std(self, tolerance_m: float | None) -> FloatArray:
        return np.full(3 * self.n_stations, np.inf if tolerance_m is None else tolerance_m)

    def base_typical_step(self, length_m: float) -> FloatArray:
        return np.full(3 * self.n_stations, 1e-3 * length_m)

    @staticmethod
    def move_base_unknowns(vector: FloatArray, motion: pin.SE3) -> FloatArray:
        return _moved_points(vector, motion)

    @staticmethod
    def base_unknown_motion(vectors: FloatArray) -> FloatArray:
        """The table balls move as points: ``(T, 3S, 6)``."""
        return _points_motion(vectors)

    def fold_base_unknowns(self, vector: FloatArray) -> tuple[BallbarDevice, FloatArray]:
        return self.with_base_unknowns(vector), np.asarray(vector, dtype=float).copy()

    def registered(self, poses: FloatArray, measured: FloatArray) -> BallbarDevice:  # noqa: ARG002
        """The drawing's stations: a distance has no frame to register."""
        return self

    # ---------------------------------------------------------------- platform side: ball
    platform_unknown_names: ClassVar[tuple[str, ...]] = ("t_x", "t_y", "t_z")

    def platform_unknowns(self) -> FloatArray:
        return self.platform_ball_m.copy()

    def with_platform_unknowns(self, vector: FloatArray) -> BallbarDevice:
        return BallbarDevice(np.asarray(vector, dtype=float).reshape(3), self.stations_m,
                             self.row_stations)

    def platform_unknown_jacobian(self, poses: FloatArray) -> FloatArray:
        """``(n, 1, 3)``: :math:`u^T R`."""
        return self._rows(poses, platform=True)[2]

    def platform_prior_std(self, tolerance_m: float | None) -> FloatArray:
        return np.full(3, np.inf if tolerance_m is None else tolerance_m)

    @staticmethod
    def move_platform_unknowns(vector: FloatArray, motion: pin.SE3) -> FloatArray:
        return _moved_points(vector, motion)

    @staticmethod
    def platform_unknown_motion(vectors: FloatArray) -> FloatArray:
        """The platform ball moves as a point: ``(T, 3, 6)``."""
        return _points_motion(vectors)

    # ---------------------------------------------------------------- records
    @property
    def row_labels(self) -> np.ndarray | None:
        return self.row_stations

    def with_row_labels(self, labels: Any) -> BallbarDevice:
        return BallbarDevice(self.platform_ball_m, self.stations_m,
                             None if labels is None else np.asarray(labels, dtype=int))

    def take(self, rows: Any) -> BallbarDevice:
        if self.row_stations is None:
            return self
        return self.with_row_labels(self.row_stations[np.asarray(rows)])

    def experiment_labels(self, n_poses: int) -> tuple[np.ndarray, np.ndarray]:
        """Each planned pose measured at every station, pose-major: (pose of each record,
        station of each record)."""
        return (np.repeat(np.arange(n_poses), self.n_stations),
                np.tile(np.arange(self.n_stations), n_poses))

    def perturbed(self, rng: np.random.Generator, spread_m: float,
                  device_from_base: FloatArray) -> BallbarDevice:  # noqa: ARG002 - no frame
        """A simulated true ballbar: balls within ``spread_m`` of the drawing (uniform)."""
        stations = self.stations_m + rng.uniform(-spread_m, spread_m, self.stations_m.shape)
        ball = self.platform_ball_m + rng.uniform(-spread_m, spread_m, 3)
        return BallbarDevice(ball, stations, self.row_stations)

    def prediction_error(self, predicted: FloatArray, truth: FloatArray) -> FloatArray:
        """Distance error of each record (m)."""
        return np.abs(predicted - truth)[:, 0]

    # ---------------------------------------------------------------- files
    def to_dict(self) -> dict[str, Any]:
        return {"device": self.kind, "platform_ball": self.platform_ball_m.tolist(),
                "stations": self.stations_m.tolist()}

    @classmethod
    def from_dict(cls, data: dict[str, Any], where: str) -> BallbarDevice:
        if data.get("device", "ballbar") != "ballbar":
            raise MeasurementError(f"{where}: 'device' is {data.get('device')!r}, not 'ballbar'")
        for key in ("platform_ball", "stations"):
            if key not in data:
                raise MeasurementError(f"{where}: missing {key!r} (a ballbar file has "
                                       "platform_ball: [x, y, z] (platform frame, m) and "
                                       "stations: [[x, y, z], ...] (base frame, m))")
        ball = _number_table(data["platform_ball"], (3,), where, "platform_ball",
                             "[x, y, z] numbers (platform frame, m)")
        stations = data["stations"]
        count = len(stations) if isinstance(stations, list) and stations else 1
        return cls(ball, _number_table(stations, (count, 3), where, "stations",
                                       "a non-empty list of [x, y, z] numbers (base frame, m)"))

    @classmethod
    def from_cli(cls, path: str | None) -> BallbarDevice:
        """The nominal ballbar of ``--targets B.yaml``."""
        if not path:
            raise MeasurementError("--device ballbar needs --targets B.yaml (device: ballbar, "
                                   "platform_ball: [x, y, z] (platform frame, m), stations: "
                                   "[[x, y, z], ...] (base frame, m))")
        where = f"ballbar file {path}"
        data = read_yaml(path, "ballbar", MeasurementError)
        if not isinstance(data, dict):
            raise MeasurementError(f"{where}: expected a mapping (device: ballbar, "
                                   "platform_ball, stations)")
        return cls.from_dict(data, where)

    def read_rows(self, path: str | os.PathLike[str], geometry: Any, units: Any
                  ) -> tuple[FloatArray, FloatArray, Any, BallbarDevice]:
        """Readings ``(n, 6)``, distances ``(n, 1)``, the table and the ballbar bound to the
        rows' stations (column ``station``, 1-based; absent: station 1)."""
        from gough_pin.io.pose_table import read_pose_rows
        from gough_pin.measurement.measurements import READING_COLUMNS, check_reading_range

        table = read_pose_rows(path, (*READING_COLUMNS, DISTANCE_COLUMN), MeasurementError,
                               "measurement", with_pose=False, units=units,
                               text_columns=("kind", STATION_COLUMN))
        check_reading_range(geometry, table.values[:, :6], f"measurement file {path}",
                            table.lines)
        distances = table.values[:, 6:]
        bad = np.flatnonzero(distances[:, 0] <= 0)
        if bad.size:
            raise MeasurementError(f"measurement file {path} line {table.lines[bad[0]]}: "
                                   f"distance d = {distances[bad[0], 0]:g} m is not positive")
        cells = table.text[STATION_COLUMN]
        stations = np.zeros(len(distances), dtype=int)
        if cells is not None:
            for k, cell in enumerate(cells):
                try:
                    value = int(cell)
                except ValueError:
                    value = 0
                if not 1 <= value <= self.n_stations or str(value) != cell:
                    raise MeasurementError(
                        f"measurement file {path} line {table.lines[k]}: station {cell!r} is "
                        f"not a station number 1..{self.n_stations} (the ballbar file has "
                        f"{self.n_stations})")
                stations[k] = value - 1
        return table.values[:, :6], distances, table, self.with_row_labels(stations)

    def write_rows(self, path: str | os.PathLike[str], readings: FloatArray, rows: FloatArray,
                   kinds: tuple[str, ...] | None = None, units: Any = None) -> Path:
        """``L1..L6,station,d`` (lengths in ``units``; station 1-based), atomically."""
        from gough_pin.io.csv_table import SI
        from gough_pin.measurement.measurements import READING_COLUMNS

        units = SI if units is None else units
        size = units.length_m
        suffix = "" if units.length_name == "m" else f"_{units.length_name}"
        stations = self._stations_of(len(rows)) + 1
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow([*(["kind"] if kinds else []),
                         *(c + suffix for c in READING_COLUMNS), STATION_COLUMN,
                         DISTANCE_COLUMN + suffix])
        for k, (reading, row) in enumerate(zip(readings, rows)):
            writer.writerow([*([kinds[k]] if kinds else []),
                             *(repr(float(v) / size) for v in reading), int(stations[k]),
                             repr(float(row[0]) / size)])
        return write_text_atomic(path, buffer.getvalue())

    def drift_check(self, *args: Any) -> Any:  # noqa: ARG002
        raise MeasurementError("operator sheets (kind column, drift checks) are not supported "
                               "for a ballbar: its experiment is the plan at every station; "
                               "drop the kind column")

    @staticmethod
    def cli_unsupported(command: str) -> tuple[tuple[str, str, object, str], ...]:
        common = (("--device-frame", "device_frame", None, "a ballbar has no frame (it "
                   "measures distances); its table balls are always identified"),
                  ("--targets-known", "targets_known", False, "the platform ball is always "
                   "identified (fixed alone, rotations of the platform side about it stay "
                   "unseen)"))
        if command in ("plan", "simulate"):
            common += (("--sheet", "sheet", None, "an operator sheet lists pose steps; a "
                        "ballbar experiment is the plan measured at every station"),)
        return common

    def describe(self) -> dict[str, Any]:
        return {"measures": f"distance from the platform ball to the table ball "
                            f"({self.n_stations} station(s))",
                "columns": ["d"],
                "extra": {"platform_ball_m (platform frame, drawing)":
                          self.platform_ball_m.tolist(),
                          "stations_m (base frame, drawing)": self.stations_m.tolist()}}


def _moved_points(vector: FloatArray, motion: pin.SE3) -> FloatArray:
    points = np.asarray(vector, dtype=float).reshape(-1, 3)
    return (points @ motion.rotation.T + motion.translation).reshape(-1)


def _points_motion(vectors: FloatArray) -> FloatArray:
    vectors = np.asarray(vectors, dtype=float)
    return rigid_point_motion(vectors.reshape(len(vectors), -1, 3)).reshape(len(vectors), -1, 6)
