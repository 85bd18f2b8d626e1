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
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import ArrayLike

from gough_pin import closed_form
from gough_pin.errors import GeometryError
from gough_pin.fileio import write_text_atomic
from gough_pin.pose import FloatArray, rotation_matrices

N_LEGS = 6
PARAMETERS_PER_LEG = 7
N_PARAMETERS = N_LEGS * PARAMETERS_PER_LEG
#: Names of the 7 parameters of leg i, in the order of :meth:`Geometry.parameter_vector`.
LEG_PARAMETER_NAMES = ("a_x", "a_y", "a_z", "b_x", "b_y", "b_z", "l")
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
    """

    base_anchors: FloatArray
    platform_anchors: FloatArray
    leg_offsets: FloatArray
    reading_range: FloatArray = field(default_factory=lambda: np.array([0.0, 0.18]))
    joint_limits_rad: FloatArray = field(default_factory=lambda: np.radians([40.0, 40.0]))
    home_pose: FloatArray = field(default_factory=lambda: np.array([0.0, 0.0, 0.6, 0, 0, 0]))
    leg_diameter: float = 0.03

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
        home = self.home_pose[None, :]
        home_readings = closed_form.readings(
            home, self.base_anchors, self.platform_anchors, self.leg_offsets
        )[0]
        outside = np.flatnonzero((home_readings < low) | (home_readings > high))
        if outside.size:
            leg = int(outside[0])
            raise GeometryError(
                f"geometry key 'home_pose': leg {leg + 1} reads {home_readings[leg]:.6g} m at "
                f"the home pose, outside reading_range [{low}, {high}] m"
            )
        jac = closed_form.inverse_jacobian(home, self.base_anchors, self.platform_anchors)[0]
        singular_values = np.linalg.svd(jac, compute_uv=False)
        rcond = singular_values[-1] / singular_values[0]
        if rcond < SINGULARITY_RCOND:
            raise GeometryError(
                "geometry is architecturally singular: the inverse Jacobian at 'home_pose' has "
                f"reciprocal condition number {rcond:.2e} < {SINGULARITY_RCOND:g} (check "
                "'base_anchors' and 'platform_anchors': e.g. equal angular spacing on base and "
                "platform gives a singular platform)"
            )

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

    # ----------------------------------------------------------------- parameter vector
    def parameter_vector(self) -> FloatArray:
        """The 42 parameters, leg by leg: ``[a_1, b_1, l_1, ..., a_6, b_6, l_6]`` [m]."""
        per_leg = np.concatenate(
            [self.base_anchors, self.platform_anchors, self.leg_offsets[:, None]], axis=1
        )
        return per_leg.reshape(-1).copy()

    def with_parameters(self, parameters: ArrayLike) -> Geometry:
        """A copy with the 42 kinematic parameters replaced (same range, limits, home pose)."""
        per_leg = _array(parameters, "parameters", (N_PARAMETERS,)).reshape(N_LEGS, 7)
        return Geometry(
            base_anchors=per_leg[:, 0:3],
            platform_anchors=per_leg[:, 3:6],
            leg_offsets=per_leg[:, 6],
            reading_range=self.reading_range,
            joint_limits_rad=self.joint_limits_rad,
            home_pose=self.home_pose,
            leg_diameter=self.leg_diameter,
        )

    # ----------------------------------------------------------------- derived quantities
    def neutral_axes(self) -> tuple[FloatArray, FloatArray]:
        """Unit neutral axes of the joints: base (``(6, 3)``, base frame) and platform
        (``(6, 3)``, platform frame): the leg directions at the home pose."""
        legs, _ = closed_form.leg_vectors(
            self.home_pose[None, :], self.base_anchors, self.platform_anchors
        )
        base_axes = legs[0] / np.linalg.norm(legs[0], axis=1, keepdims=True)
        rot_home = rotation_matrices(self.home_pose[None, 3:])[0]
        return base_axes, base_axes @ rot_home

    def allclose(self, other: Geometry, atol: float = 1e-12) -> bool:
        """True when every field of ``other`` matches to ``atol``."""
        pairs = [
            (self.parameter_vector(), other.parameter_vector()),
            (self.reading_range, other.reading_range),
            (self.joint_limits_rad, other.joint_limits_rad),
            (self.home_pose, other.home_pose),
            (np.array([self.leg_diameter]), np.array([other.leg_diameter])),
        ]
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
        }

    @classmethod
    def from_dict(cls, data: Any, source: str = "geometry") -> Geometry:
        """Build from the YAML mapping; a missing or malformed key raises :class:`GeometryError`."""
        if not isinstance(data, dict):
            raise GeometryError(f"{source}: expected a mapping with keys {list(REQUIRED_KEYS)}")
        missing = [key for key in REQUIRED_KEYS if key not in data]
        if missing:
            raise GeometryError(f"{source}: missing geometry key(s) {missing}")
        unknown = sorted(set(data) - set(REQUIRED_KEYS))
        if unknown:
            raise GeometryError(f"{source}: unknown geometry key(s) {unknown}")
        limits = data["joint_limits_deg"]
        if not isinstance(limits, dict) or set(limits) != {"base", "platform"}:
            raise GeometryError(
                f"{source}: geometry key 'joint_limits_deg' must be a mapping "
                f"{{base: deg, platform: deg}}, got {limits!r}"
            )
        try:
            diameter = float(data["leg_diameter"])
        except (TypeError, ValueError) as exc:
            raise GeometryError(f"{source}: geometry key 'leg_diameter' must be a number") from exc
        try:
            return cls(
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
            data = yaml.safe_load(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise GeometryError(f"geometry file {path} does not exist") from None
        except yaml.YAMLError as exc:
            raise GeometryError(f"geometry file {path} is not valid YAML: {exc}") from None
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
