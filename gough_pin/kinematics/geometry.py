r"""The 42-parameter geometry of a Gough platform, its YAML file format and validation.

Daney's kinematic model has, per leg :math:`i = 1..6`, a base anchor :math:`a_i` (base frame),
a platform anchor :math:`b_i` (platform frame) and a leg offset :math:`l_i`, related to the
sensor reading :math:`L_i` at pose :math:`(P, R)` by

.. math::  \| P + R\,b_i - a_i \| = L_i + l_i .

Besides these 42 parameters a geometry holds what a user of the real machine needs: the reading
range, the joint cone limits and leg diameter (feasibility) and the home pose.

YAML format (all lengths in metres, the home pose in m and rad, joint limits in degrees)::

    base_anchors:        # 6 x 3, base frame
      - [0.4924, -0.0868, 0.0]
      ...
    platform_anchors:    # 6 x 3, platform frame
      - [0.1928, -0.2298, 0.0]
      ...
    leg_offsets: [0.6, 0.6, 0.6, 0.6, 0.6, 0.6]
    reading_range: [0.0, 0.18]     # [L_min, L_max]
    joint_limits_deg: {base: 40.0, platform: 40.0}
    home_pose: [0.0, 0.0, 0.6, 0.0, 0.0, 0.0]
    leg_diameter: 0.03

Optional keys:

* ``parameter_std_m``: the manufacturing tolerance, as the prior standard deviation of every
  parameter (one number, or 42 in :func:`parameter_names` order) [m]; calibration is then
  maximum a posteriori with the drawing as prior mean (see
  :mod:`gough_pin.calibration.identification`).
* ``pose_limits``: controller (Cartesian "machine" / "user") limits, any subset of
  ``{x: [lo, hi], y: ..., z: ..., q1: ..., q2: ..., q3: ...}`` in m and rad, *relative to the
  home pose*: a pose is feasible only when ``lo <= X_k - home_k <= hi``.
* ``base_cone_axes`` / ``platform_cone_axes``: ``6 x 3`` neutral axes of the joints' cones
  (base frame / platform frame; normalized on load).  Default: the leg directions at the home
  pose, so a CAD model's joint axes survive a moved home pose only when given here.

The home-pose check accepts readings up to :data:`HOME_READING_TOLERANCE` times the stroke
outside the reading range (a CAD export at a stroke end reads -1e-9 m, not 0).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import ArrayLike

from gough_pin.errors import GeometryError, shown
from gough_pin.io.fileio import YamlRefusedError, load_yaml_text, write_text_atomic, yaml_problem
from gough_pin.kinematics import closed_form
from gough_pin.pose import FloatArray, rotation_matrices

N_LEGS = 6
PARAMETERS_PER_LEG = 7
N_PARAMETERS = N_LEGS * PARAMETERS_PER_LEG
#: Names of the 7 parameters of leg i, in the order of :meth:`Geometry.parameter_vector`.
LEG_PARAMETER_NAMES = ("a_x", "a_y", "a_z", "b_x", "b_y", "b_z", "l")
#: Home readings may lie this fraction of the stroke outside the reading range (round-off).
HOME_READING_TOLERANCE = 1e-6
#: Names of the pose coordinates, as used by ``pose_limits``.
POSE_COORDINATES = ("x", "y", "z", "q1", "q2", "q3")
#: Reciprocal condition number of the home-pose inverse Jacobian below which a geometry is
#: rejected as architecturally singular.
SINGULARITY_RCOND = 1e-6

REQUIRED_KEYS = (
    "base_anchors",
    "platform_anchors",
    "leg_offsets",
    "reading_range",
    "joint_limits_deg",
    "home_pose",
    "leg_diameter",
)
OPTIONAL_KEYS = ("parameter_std_m", "pose_limits", "base_cone_axes", "platform_cone_axes")


def parameter_names() -> list[str]:
    """Names ``a1_x ... l6`` of the 42 parameters in :meth:`Geometry.parameter_vector` order."""
    return [
        f"{name[0]}{leg + 1}{name[1:]}" for leg in range(N_LEGS) for name in LEG_PARAMETER_NAMES
    ]


def _array(value: Any, key: str, shape: tuple[int, ...]) -> FloatArray:
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise GeometryError(
            f"geometry key '{key}' must be numbers of shape {shape}: {exc}"
        ) from exc
    if array.shape != shape:
        raise GeometryError(
            f"geometry key '{key}' must have shape {shape}, got shape {array.shape}"
        )
    if not np.all(np.isfinite(array)):
        raise GeometryError(f"geometry key '{key}' holds a non-finite number: {array.tolist()}")
    return array


def _check_numbers(value: Any, where: str) -> None:
    """Refuse booleans, strings and other non-numbers anywhere in a (nested) YAML value:
    ``numpy.asarray`` would quietly turn ``true`` into 1.0 and ``"0.5"`` into 0.5."""
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in "fiu":
            raise GeometryError(f"{where} must hold numbers, got {value.dtype} values")
        return
    items = value if isinstance(value, (list, tuple)) else [value]
    for item in items:
        if isinstance(item, (list, tuple, np.ndarray)):
            _check_numbers(item, where)
        elif isinstance(item, (bool, np.bool_)) or not isinstance(item, (int, float,
                                                                         np.number)):
            raise GeometryError(f"{where} must hold numbers, got {shown(item)}")


def _number_or_list(value: Any, key: str) -> Any:
    """A YAML number or list of numbers (booleans and strings are refused)."""
    if value is None:
        return None
    items = value if isinstance(value, list) else [value]
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in items):
        raise GeometryError(f"geometry key '{key}' must be a number or a list of numbers, got "
                            f"{shown(value)}")
    return value


def _pose_limits(value: Any) -> FloatArray:
    """``pose_limits`` mapping -> ``(6, 2)`` array (``-inf, inf`` where not given)."""
    limits = np.tile([-np.inf, np.inf], (6, 1))
    if value is None:
        return limits
    if not isinstance(value, dict) or not set(value) <= set(POSE_COORDINATES):
        raise GeometryError(
            f"geometry key 'pose_limits' must be a mapping with keys among "
            f"{list(POSE_COORDINATES)}, each [lo, hi] (m, rad, relative to home); got "
            f"{shown(value)}")
    for name, pair in value.items():
        pair = _number_or_list(pair, f"pose_limits.{name}")
        if not isinstance(pair, list) or len(pair) != 2:
            raise GeometryError(f"geometry key 'pose_limits.{name}' must be [lo, hi], got "
                                f"{shown(pair)}")
        limits[POSE_COORDINATES.index(name)] = pair
    return limits


@dataclass(frozen=True)
class _HomeChecks:
    r"""The parameter-dependent checks of :meth:`Geometry._validate` for ``T`` rigs at once.

    Attributes:
        readings: ``(T, 6)`` readings at each rig's home pose [m].
        outside: ``(T, 6)`` True where a reading lies more than :data:`HOME_READING_TOLERANCE`
            strokes outside the reading range.
        rcond: ``(T,)`` reciprocal condition number :math:`\sigma_{min} / \sigma_{max}` of
            the inverse Jacobian at home (NaN for a degenerate leg: not rejected here).
    """

    readings: FloatArray
    outside: FloatArray
    rcond: FloatArray

    @property
    def passed(self) -> FloatArray:
        """``(T,)`` True where the home readings are in range and home is not singular."""
        return ~self.outside.any(axis=1) & ~(self.rcond < SINGULARITY_RCOND)


def _home_checks(per_leg: FloatArray, homes: FloatArray, reading_range: FloatArray
                 ) -> _HomeChecks:
    r"""Home readings in range and home regular, for rigs ``per_leg`` ``(T, 6, 7)`` (leg by
    leg ``[a, b, l]``, finite) at home poses ``homes`` ``(T, 6)``: the one statement of the
    rule, used by :meth:`Geometry._validate` (a batch of one) and
    :meth:`Geometry.with_parameters_many`.  A reading :math:`L_i = \|P + R b_i - a_i\| - l_i`
    is outside when :math:`L_i < L_{min} - s` or :math:`L_i > L_{max} + s`, with
    :math:`s` = :data:`HOME_READING_TOLERANCE` :math:`(L_{max} - L_{min})`."""
    rotated = per_leg[:, :, 3:6] @ rotation_matrices(homes[:, 3:]).swapaxes(1, 2)
    readings = np.linalg.norm(rotated + homes[:, None, :3] - per_leg[:, :, 0:3], axis=2) - \
        per_leg[:, :, 6]
    low, high = reading_range
    slack = HOME_READING_TOLERANCE * (high - low)
    outside = (readings < low - slack) | (readings > high + slack)
    singular = np.linalg.svd(closed_form.inverse_jacobian_many(
        homes[:, None], per_leg[:, :, 0:3], per_leg[:, :, 3:6])[:, 0], compute_uv=False)
    return _HomeChecks(readings, outside, singular[:, -1] / singular[:, 0])


@dataclass(frozen=True, eq=False)
class Geometry:
    """Kinematic geometry of a six-leg Gough platform (SI units).

    Attributes:
        base_anchors: ``(6, 3)`` base anchors :math:`a_i` in the base frame [m].
        platform_anchors: ``(6, 3)`` platform anchors :math:`b_i` in the platform frame [m].
        leg_offsets: ``(6,)`` offsets :math:`l_i`: leg length = reading + offset [m].
        reading_range: ``(2,)`` ``[L_min, L_max]`` of every leg's sensor reading [m].
        joint_limits_rad: ``(2,)`` cone half-angles ``[base, platform]``: the largest angle
            between a leg and its joint's neutral axis (the leg direction at the home pose) [rad].
        home_pose: ``(6,)`` the home pose ``[x, y, z, q1, q2, q3]`` [m, rad].
        leg_diameter: legs closer than this (segment to segment) collide [m].
        parameter_std_m: ``(42,)`` prior standard deviation of each parameter (manufacturing
            tolerance) [m], or ``None`` when the file gives none.
        pose_limits: ``(6, 2)`` controller limits ``[lo, hi]`` of ``X - home`` per coordinate
            [m, rad]; ``-inf`` / ``inf`` where unlimited.
        base_cone_axes: ``(6, 3)`` unit neutral axes of the base joints (base frame), or
            ``None``: the leg directions at home.
        platform_cone_axes: ``(6, 3)`` same for the platform joints (platform frame).
    """

    base_anchors: FloatArray
    platform_anchors: FloatArray
    leg_offsets: FloatArray
    reading_range: FloatArray = field(default_factory=lambda: np.array([0.0, 0.18]))
    joint_limits_rad: FloatArray = field(default_factory=lambda: np.radians([40.0, 40.0]))
    home_pose: FloatArray = field(default_factory=lambda: np.array([0.0, 0.0, 0.6, 0, 0, 0]))
    leg_diameter: float = 0.03
    parameter_std_m: FloatArray | None = None
    pose_limits: FloatArray = field(
        default_factory=lambda: np.tile([-np.inf, np.inf], (6, 1)))
    base_cone_axes: FloatArray | None = None
    platform_cone_axes: FloatArray | None = None

    def __post_init__(self) -> None:
        fields = {
            "base_anchors": (N_LEGS, 3),
            "platform_anchors": (N_LEGS, 3),
            "leg_offsets": (N_LEGS,),
            "reading_range": (2,),
            "joint_limits_rad": (2,),
            "home_pose": (6,),
        }
        for key, shape in fields.items():
            array = _array(getattr(self, key), key, shape)
            object.__setattr__(self, key, array)
        diameter = float(self.leg_diameter)
        if not np.isfinite(diameter) or diameter < 0:
            raise GeometryError(f"geometry key 'leg_diameter' must be >= 0 m, got {diameter}")
        object.__setattr__(self, "leg_diameter", diameter)
        if self.parameter_std_m is not None:
            std = np.asarray(self.parameter_std_m, dtype=float)
            std = np.full(N_PARAMETERS, float(std)) if std.ndim == 0 else std
            std = _array(std, "parameter_std_m", (N_PARAMETERS,))
            if np.any(std <= 0):
                raise GeometryError("geometry key 'parameter_std_m' must be > 0 m, got "
                                    f"{std.min():g}")
            object.__setattr__(self, "parameter_std_m", std)
        limits = np.array(self.pose_limits, dtype=float)
        if limits.shape != (6, 2) or np.isnan(limits).any():
            raise GeometryError(f"geometry key 'pose_limits' must be (6, 2) [lo, hi], got "
                                f"{limits.tolist()}")
        bad = np.flatnonzero(~(limits[:, 0] <= 0) | ~(limits[:, 1] >= 0))
        if bad.size:
            k = int(bad[0])
            raise GeometryError(
                f"geometry key 'pose_limits': {POSE_COORDINATES[k]} limits "
                f"{limits[k].tolist()} must hold the home pose (lo <= 0 <= hi, relative to home)")
        object.__setattr__(self, "pose_limits", limits)
        for key in ("base_cone_axes", "platform_cone_axes"):
            value = getattr(self, key)
            if value is None:
                continue
            axes = _array(value, key, (N_LEGS, 3))
            norms = np.linalg.norm(axes, axis=1)
            if np.any(norms < 1e-12):
                raise GeometryError(f"geometry key '{key}': leg {int(np.argmin(norms)) + 1} "
                                    "has a zero axis")
            object.__setattr__(self, key, axes / norms[:, None])
        self._validate()

    def _validate(self) -> None:
        low, high = self.reading_range
        if not low < high:
            raise GeometryError(
                f"geometry key 'reading_range' needs min < max, got [{low}, {high}] m"
            )
        limits = self.joint_limits_rad
        if np.any(limits <= 0) or np.any(limits >= np.pi / 2):
            raise GeometryError(
                "geometry key 'joint_limits_deg' must lie in (0, 90) deg, got "
                f"{np.degrees(limits).tolist()}"
            )
        checks = _home_checks(self.parameter_vector().reshape(1, N_LEGS, PARAMETERS_PER_LEG),
                              self.home_pose[None], self.reading_range)
        outside = np.flatnonzero(checks.outside[0])
        if outside.size:
            leg = int(outside[0])
            raise GeometryError(
                f"geometry key 'home_pose': leg {leg + 1} reads {checks.readings[0, leg]:.6g} m "
                f"at the home pose, outside reading_range [{low}, {high}] m"
            )
        rcond = checks.rcond[0]
        if rcond < SINGULARITY_RCOND:
            raise GeometryError(
                "geometry is architecturally singular: the inverse Jacobian at 'home_pose' has "
                f"reciprocal condition number {rcond:.2e} < {SINGULARITY_RCOND:g} (check "
                "'base_anchors' and 'platform_anchors': e.g. equal angular spacing on base and "
                "platform gives a singular platform)"
            )

    # ----------------------------------------------------------------- scales
    @property
    def stroke_m(self) -> float:
        """``L_max - L_min`` [m]."""
        return float(self.reading_range[1] - self.reading_range[0])

    @property
    def length_scale_m(self) -> float:
        """The platform's own length scale: mean leg length at the home pose [m].  Every
        tolerance that would otherwise be absolute is a fraction of this (or of the stroke)."""
        legs, _ = closed_form.leg_vectors(self.home_pose[None], self.base_anchors,
                                          self.platform_anchors)
        return float(np.linalg.norm(legs[0], axis=1).mean())

    @property
    def has_pose_limits(self) -> bool:
        return bool(np.isfinite(self.pose_limits).any())

    def scaled(self, factor: float) -> Geometry:
        """The same platform with every length multiplied by ``factor`` (angles unchanged)."""
        factor = float(factor)
        if not np.isfinite(factor) or factor <= 0:
            raise GeometryError(f"scale factor must be a positive number, got {factor}")
        home = self.home_pose.copy()
        home[:3] *= factor
        limits = self.pose_limits.copy()
        limits[:3] *= factor
        return replace(
            self, base_anchors=self.base_anchors * factor,
            platform_anchors=self.platform_anchors * factor,
            leg_offsets=self.leg_offsets * factor, reading_range=self.reading_range * factor,
            home_pose=home, leg_diameter=self.leg_diameter * factor,
            parameter_std_m=None if self.parameter_std_m is None
            else self.parameter_std_m * factor, pose_limits=limits)

    def implausible_reading(self, readings: FloatArray) -> tuple[int, int] | None:
        """(row, leg) of the first reading more than one stroke outside the reading range
        (a sign of wrong units or a wrong column), or ``None``."""
        low, high = self.reading_range
        stroke = high - low
        far = (readings < low - stroke) | (readings > high + stroke)
        if not far.any():
            return None
        row, leg = np.argwhere(far)[0]
        return int(row), int(leg)

    def implausible_pose(self, poses: FloatArray, readings: FloatArray
                         ) -> tuple[int, int, float, float] | None:
        """``(row, leg, leg-length mismatch, limit)`` of the first measured row whose reading
        differs from the nominal leg length at its measured pose by more than half the stroke
        or 5 % of the length scale (no manufacturing error does that: a wrong pose, unit or
        platform), or ``None``."""
        model = closed_form.readings(poses, self.base_anchors, self.platform_anchors,
                                     self.leg_offsets)
        mismatch = np.abs(model - readings)
        limit = max(0.5 * self.stroke_m, 0.05 * self.length_scale_m)
        bad = np.argwhere(mismatch > limit)
        if bad.size == 0:
            return None
        row, leg = bad[0]
        return int(row), int(leg), float(mismatch[row, leg]), limit

    # ----------------------------------------------------------------- parameter vector
    def parameter_vector(self) -> FloatArray:
        """The 42 parameters, leg by leg: ``[a_1, b_1, l_1, ..., a_6, b_6, l_6]`` [m]."""
        per_leg = np.concatenate(
            [self.base_anchors, self.platform_anchors, self.leg_offsets[:, None]], axis=1
        )
        return per_leg.reshape(-1).copy()

    def with_parameters(self, parameters: ArrayLike) -> Geometry:
        """A copy with the 42 kinematic parameters replaced (same range, limits, cone axes).

        The home pose becomes the pose that the new robot takes at this geometry's home
        *readings* (Newton on the closed-form leg equations): a robot goes home by commanding
        readings, so a calibrated (or simulated true) robot's home is where those readings put
        it, and its home readings stay in range even when home sits at a stroke end.
        """
        per_leg = _array(parameters, "parameters", (N_PARAMETERS,)).reshape(N_LEGS, 7)
        base_axes, platform_axes = self.neutral_axes()
        target = closed_form.readings(self.home_pose[None], self.base_anchors,
                                      self.platform_anchors, self.leg_offsets)
        home = closed_form.forward_kinematics_many(per_leg.reshape(1, -1), target,
                                                   self.home_pose[None], self.length_scale_m
                                                   )[0][0, 0]
        return replace(
            self, base_anchors=per_leg[:, 0:3], platform_anchors=per_leg[:, 3:6],
            leg_offsets=per_leg[:, 6], base_cone_axes=base_axes,
            platform_cone_axes=platform_axes, home_pose=home)

    def with_parameters_many(self, parameters: ArrayLike) -> list[Geometry | None]:
        """:meth:`with_parameters` of ``T`` parameter vectors ``(T, 42)`` at once (a Monte
        Carlo's rigs): the new homes by one batched Newton, and the checks of construction that
        depend on the parameters batched (finite numbers, the home readings in range, the
        inverse Jacobian at home regular); ``None`` where :meth:`with_parameters` would raise.
        The other fields are this geometry's, already checked."""
        parameters = np.asarray(parameters, dtype=float).reshape(-1, N_PARAMETERS)
        trials = len(parameters)
        per_leg = parameters.reshape(trials, N_LEGS, 7)
        base_axes, platform_axes = self.neutral_axes()
        base_axes = base_axes / np.linalg.norm(base_axes, axis=1, keepdims=True)
        platform_axes = platform_axes / np.linalg.norm(platform_axes, axis=1, keepdims=True)
        target = closed_form.readings(self.home_pose[None], self.base_anchors,
                                      self.platform_anchors, self.leg_offsets)
        homes = closed_form.forward_kinematics_many(parameters, target, self.home_pose[None],
                                                    self.length_scale_m)[0][:, 0]
        finite = np.isfinite(parameters).all(axis=1) & np.isfinite(homes).all(axis=1)
        legs = np.where(finite[:, None, None], per_leg,
                        self.parameter_vector().reshape(N_LEGS, 7))  # finite placeholders
        at = np.where(finite[:, None], homes, self.home_pose)
        checks = _home_checks(legs, at, self.reading_range)
        passed = finite & checks.passed
        geometries: list[Geometry | None] = []
        for k in range(trials):
            if not passed[k]:
                geometries.append(None)
                continue
            rig = object.__new__(Geometry)  # _home_checks above: what _validate checks of them
            rig.__dict__.update(self.__dict__)
            for key, value in (("base_anchors", per_leg[k, :, 0:3]),
                               ("platform_anchors", per_leg[k, :, 3:6]),
                               ("leg_offsets", per_leg[k, :, 6]), ("home_pose", homes[k]),
                               ("base_cone_axes", base_axes),
                               ("platform_cone_axes", platform_axes)):
                object.__setattr__(rig, key, value)
            geometries.append(rig)
        return geometries

    # ----------------------------------------------------------------- derived quantities
    def neutral_axes(self) -> tuple[FloatArray, FloatArray]:
        """Unit neutral axes of the joints: base (``(6, 3)``, base frame) and platform
        (``(6, 3)``, platform frame): the ``*_cone_axes`` keys, or by default the leg
        directions at the home pose."""
        if self.base_cone_axes is not None and self.platform_cone_axes is not None:
            return self.base_cone_axes, self.platform_cone_axes
        legs, _ = closed_form.leg_vectors(
            self.home_pose[None, :], self.base_anchors, self.platform_anchors
        )
        base_axes = legs[0] / np.linalg.norm(legs[0], axis=1, keepdims=True)
        rot_home = rotation_matrices(self.home_pose[None, 3:])[0]
        return (base_axes if self.base_cone_axes is None else self.base_cone_axes,
                base_axes @ rot_home if self.platform_cone_axes is None
                else self.platform_cone_axes)

    def allclose(self, other: Geometry, atol: float = 1e-12) -> bool:
        """True when every field of ``other`` matches to ``atol``."""
        pairs = [
            (self.parameter_vector(), other.parameter_vector()),
            (self.reading_range, other.reading_range),
            (self.joint_limits_rad, other.joint_limits_rad),
            (self.home_pose, other.home_pose),
            (np.array([self.leg_diameter]), np.array([other.leg_diameter])),
            (self.pose_limits, other.pose_limits),
            *zip(self.neutral_axes(), other.neutral_axes()),
        ]
        if (self.parameter_std_m is None) != (other.parameter_std_m is None):
            return False
        if self.parameter_std_m is not None:
            pairs.append((self.parameter_std_m, other.parameter_std_m))
        return all(np.allclose(a, b, atol=atol, rtol=0) for a, b in pairs)

    def __repr__(self) -> str:
        radius_base = np.linalg.norm(self.base_anchors[:, :2], axis=1).mean()
        radius_platform = np.linalg.norm(self.platform_anchors[:, :2], axis=1).mean()
        return (
            f"Geometry(base radius {radius_base:.4g} m, platform radius {radius_platform:.4g} m, "
            f"leg offsets {self.leg_offsets.mean():.4g} m, readings "
            f"[{self.reading_range[0]:.4g}, {self.reading_range[1]:.4g}] m, home "
            f"{np.array2string(self.home_pose, precision=4)})"
        )

    # ----------------------------------------------------------------- file format
    def to_dict(self) -> dict[str, Any]:
        """The YAML mapping (plain lists and floats)."""
        return {
            "base_anchors": self.base_anchors.tolist(),
            "platform_anchors": self.platform_anchors.tolist(),
            "leg_offsets": self.leg_offsets.tolist(),
            "reading_range": self.reading_range.tolist(),
            "joint_limits_deg": {
                "base": float(np.degrees(self.joint_limits_rad[0])),
                "platform": float(np.degrees(self.joint_limits_rad[1])),
            },
            "home_pose": self.home_pose.tolist(),
            "leg_diameter": self.leg_diameter,
            **self.optional_dict(),
        }

    def optional_dict(self) -> dict[str, Any]:
        """The optional keys that are set (module docstring)."""
        data: dict[str, Any] = {}
        if self.parameter_std_m is not None:
            std = self.parameter_std_m
            data["parameter_std_m"] = float(std[0]) if np.all(std == std[0]) else std.tolist()
        if self.has_pose_limits:
            data["pose_limits"] = {
                name: [float(lo), float(hi)]
                for name, (lo, hi) in zip(POSE_COORDINATES, self.pose_limits)
                if np.isfinite(lo) or np.isfinite(hi)}
        for key in ("base_cone_axes", "platform_cone_axes"):
            if getattr(self, key) is not None:
                data[key] = getattr(self, key).tolist()
        return data

    @classmethod
    def from_dict(cls, data: Any, source: str = "geometry") -> Geometry:
        """Build from the YAML mapping; a missing or malformed key raises :class:`GeometryError`."""
        if not isinstance(data, dict):
            raise GeometryError(f"{source}: expected a mapping with keys {list(REQUIRED_KEYS)}")
        missing = [key for key in REQUIRED_KEYS if key not in data]
        if missing:
            raise GeometryError(f"{source}: missing geometry key(s) {missing}")
        unknown = sorted(set(data) - set(REQUIRED_KEYS) - set(OPTIONAL_KEYS))
        if unknown:
            raise GeometryError(f"{source}: unknown geometry key(s) {shown(unknown)}")
        for key in ("base_anchors", "platform_anchors", "leg_offsets", "reading_range",
                    "home_pose", "leg_diameter", "base_cone_axes", "platform_cone_axes"):
            if key in data:
                _check_numbers(data[key], f"{source}: geometry key '{key}'")
        limits = data["joint_limits_deg"]
        if isinstance(limits, dict):
            _check_numbers(list(limits.values()), f"{source}: geometry key 'joint_limits_deg'")
        if not isinstance(limits, dict) or set(limits) != {"base", "platform"}:
            raise GeometryError(
                f"{source}: geometry key 'joint_limits_deg' must be a mapping "
                f"{{base: deg, platform: deg}}, got {shown(limits)}"
            )
        try:
            diameter = float(data["leg_diameter"])
        except (TypeError, ValueError) as exc:
            raise GeometryError(f"{source}: geometry key 'leg_diameter' must be a number") from exc
        try:
            return cls(
                parameter_std_m=_number_or_list(data.get("parameter_std_m"),
                                                "parameter_std_m"),
                pose_limits=_pose_limits(data.get("pose_limits")),
                base_cone_axes=data.get("base_cone_axes"),
                platform_cone_axes=data.get("platform_cone_axes"),
                base_anchors=data["base_anchors"],
                platform_anchors=data["platform_anchors"],
                leg_offsets=data["leg_offsets"],
                reading_range=data["reading_range"],
                joint_limits_rad=np.radians(
                    _array([limits["base"], limits["platform"]], "joint_limits_deg", (2,))
                ),
                home_pose=data["home_pose"],
                leg_diameter=diameter,
            )
        except GeometryError as exc:
            raise GeometryError(f"{source}: {exc}") from None

    @classmethod
    def from_yaml(cls, path: str | os.PathLike[str]) -> Geometry:
        """Read a geometry YAML file (format in the module docstring)."""
        path = Path(path)
        try:
            data = load_yaml_text(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise GeometryError(f"geometry file {path} does not exist") from None
        except yaml.YAMLError as exc:
            raise GeometryError(f"geometry file {path} is not valid YAML: {yaml_problem(exc)}"
                                ) from None
        except YamlRefusedError as exc:
            raise GeometryError(f"geometry file {path}: {exc}") from None
        except UnicodeDecodeError:
            raise GeometryError(f"geometry file {path} is not a text (UTF-8 YAML) file") from None
        except IsADirectoryError:
            raise GeometryError(f"geometry file {path} is a directory") from None
        return cls.from_dict(data, source=f"geometry file {path}")

    def to_yaml(self, path: str | os.PathLike[str]) -> Path:
        """Write the geometry as YAML, atomically."""
        header = "# gough_pin geometry: lengths in m, home_pose in m and rad\n"
        text = header + yaml.safe_dump(self.to_dict(), sort_keys=False, default_flow_style=None)
        return write_text_atomic(path, text)


def circular_anchors(radius_m: float, angles_deg: ArrayLike, height_m: float = 0.0) -> FloatArray:
    """Anchors ``(6, 3)`` on a circle of radius ``radius_m`` at ``angles_deg``, plane z = height."""
    angles = np.radians(np.asarray(angles_deg, dtype=float))
    return np.stack(
        [radius_m * np.cos(angles), radius_m * np.sin(angles), np.full_like(angles, height_m)],
        axis=1,
    )


def reference_geometry() -> Geometry:
    """The bundled "reference hexapod" (``urdf/gough.yaml``).

    Base anchors on a 0.50 m circle at -10, 10, 110, 130, 230, 250 deg; platform anchors on a
    0.30 m circle at -50, 50, 70, 170, 190, 290 deg; offsets 0.60 m, readings [0, 0.18] m,
    40 deg cones, 0.03 m legs, home pose z = 0.6 m.
    """
    return Geometry(
        base_anchors=circular_anchors(0.50, [-10, 10, 110, 130, 230, 250]),
        platform_anchors=circular_anchors(0.30, [-50, 50, 70, 170, 190, 290]),
        leg_offsets=np.full(N_LEGS, 0.60),
        reading_range=np.array([0.0, 0.18]),
        joint_limits_rad=np.radians([40.0, 40.0]),
        home_pose=np.array([0.0, 0.0, 0.6, 0.0, 0.0, 0.0]),
        leg_diameter=0.03,
    )
