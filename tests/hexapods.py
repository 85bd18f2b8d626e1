"""Hexapods other than the bundled one, made for the tests (not renamed copies of ours).

Every command of the package must work on these, whatever their size and architecture:

* ``telescope``: a secondary-mirror-style hexapod, anchors 0.70 / 0.60 m from the axis, legs
  0.50 m, stroke +-14 mm (home at mid-stroke): the full 42-parameter model is barely
  identifiable from such small motions;
* ``vertical_horizontal``: three vertical and three horizontal (tangential) legs, legs 0.50 m,
  stroke +-14 mm: a very anisotropic information matrix;
* ``home_at_stroke_start``: the bundled anchors with the home pose lowered until every leg
  reads exactly its stroke start, as a CAD export at the "zero" position gives it;
* ``scaled(f)``: the bundled platform with every length multiplied by ``f`` (0.01: a
  micro-positioning stage; 100: a 60 m structure).

``python tests/hexapods.py`` rewrites ``tests/geometries/*.yaml`` (a test checks they match).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gough_pin.geometry import Geometry, circular_anchors, reference_geometry

GEOMETRY_DIR = Path(__file__).resolve().parent / "geometries"
STROKE_M = 0.014


def telescope() -> Geometry:
    """Telescope-like hexapod: legs 0.5 m, stroke +-14 mm, anchors 0.7 m from the axis."""
    base = circular_anchors(0.70, [-15, 15, 105, 135, 225, 255])
    platform = circular_anchors(0.60, [-45, 45, 75, 165, 195, 285])
    horizontal = np.linalg.norm(base[0, :2] - platform[0, :2])
    height = float(np.sqrt(0.5**2 - horizontal**2))
    return Geometry(
        base_anchors=base,
        platform_anchors=platform,
        leg_offsets=np.full(6, 0.5),
        reading_range=np.array([-STROKE_M, STROKE_M]),
        joint_limits_rad=np.radians([15.0, 15.0]),
        home_pose=np.array([0.0, 0.0, height, 0.0, 0.0, 0.0]),
        leg_diameter=0.04,
    )


def vertical_horizontal() -> Geometry:
    """Three vertical legs (z, tilts) and three horizontal tangential legs (x, y, yaw)."""
    radius, length = 0.35, 0.5
    vertical = circular_anchors(radius, [90, 210, 330])
    tangential_angles = np.radians([30, 150, 270])
    horizontal = circular_anchors(radius, np.degrees(tangential_angles))
    tangents = np.stack([-np.sin(tangential_angles), np.cos(tangential_angles),
                         np.zeros(3)], axis=1)
    base = np.vstack([vertical, horizontal + length * tangents + [0.0, 0.0, length]])
    platform = np.vstack([vertical, horizontal])
    return Geometry(
        base_anchors=base,
        platform_anchors=platform,
        leg_offsets=np.full(6, length),
        reading_range=np.array([-STROKE_M, STROKE_M]),
        joint_limits_rad=np.radians([10.0, 10.0]),
        home_pose=np.array([0.0, 0.0, length, 0.0, 0.0, 0.0]),
        leg_diameter=0.03,
    )


def home_at_stroke_start() -> Geometry:
    """The bundled anchors, home lowered so every leg reads exactly ``L_min`` (symmetric
    platform: one height does it for all six legs)."""
    g = reference_geometry()
    horizontal = np.linalg.norm(g.base_anchors[0, :2] - g.platform_anchors[0, :2])
    length = g.leg_offsets[0] + g.reading_range[0]
    height = float(np.sqrt(length**2 - horizontal**2))
    return Geometry(
        base_anchors=g.base_anchors, platform_anchors=g.platform_anchors,
        leg_offsets=g.leg_offsets, reading_range=g.reading_range,
        joint_limits_rad=g.joint_limits_rad,
        home_pose=np.array([0.0, 0.0, height, 0.0, 0.0, 0.0]), leg_diameter=g.leg_diameter)


def scaled(factor: float) -> Geometry:
    """The bundled platform with every length multiplied by ``factor``."""
    return reference_geometry().scaled(factor)


#: name -> builder, for parametrized tests.
HEXAPODS = {
    "telescope": telescope,
    "vertical_horizontal": vertical_horizontal,
    "home_at_stroke_start": home_at_stroke_start,
    "scaled_0.01": lambda: scaled(0.01),
    "scaled_100": lambda: scaled(100.0),
}


def geometry_file(name: str) -> Path:
    """The committed YAML of hexapod ``name``."""
    return GEOMETRY_DIR / f"{name}.yaml"


if __name__ == "__main__":
    GEOMETRY_DIR.mkdir(exist_ok=True)
    for hexapod_name, build in HEXAPODS.items():
        print(build().to_yaml(geometry_file(hexapod_name)))
