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

Issue 18's shapes (:data:`ANY_HEXAPODS`), each also as ``<name>_tight`` with controller
rotation limits a third of what its stroke-end corners reach:

* ``paired_3_6``: a 3-6 CNC layout, base joints coincident in pairs, legs 0.765 m, real
  2-inch legs;
* ``octahedral_y_up``: an octahedral machine tool, world y up, base pivots paired at two
  heights and meeting at shared platform pivots, legs 2.6-3.0 m;
* ``small_instrument``: a small irregular 6-6, struts ~0.14 m, stroke 35 mm, anchors far off
  the frames' origins on a tilted base plane, home rotated.

``python tests/hexapods.py`` rewrites ``tests/geometries/*.yaml`` (a test checks they match).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from gough_pin.kinematics.geometry import Geometry, circular_anchors, reference_geometry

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


# --------------------------------------------------------------------------- issue 18 shapes
def _offsets_for_home(base: np.ndarray, platform: np.ndarray, home: np.ndarray,
                      home_reading_m: float) -> np.ndarray:
    """Leg offsets that make every leg read ``home_reading_m`` at ``home``."""
    from gough_pin.kinematics import closed_form

    legs, _ = closed_form.leg_vectors(home[None], base, platform)
    return np.linalg.norm(legs[0], axis=1) - home_reading_m


def paired_3_6() -> Geometry:
    """A 3-6 CNC-style hexapod: the base joints coincide in pairs (three pivots on a 0.55 m
    circle, each shared by two legs), platform anchors on a 0.20 m circle, legs 0.765 m at
    home (mid-stroke of 0.20 m), the real 2-inch legs (0.0508 m)."""
    base = np.repeat(circular_anchors(0.55, [0, 120, 240]), 2, axis=0)
    platform = circular_anchors(0.20, [-50, 50, 70, 170, 190, 290])
    home = np.array([0.0, 0.0, 0.62, 0.0, 0.0, 0.0])
    return Geometry(
        base_anchors=base, platform_anchors=platform,
        leg_offsets=_offsets_for_home(base, platform, home, 0.10),
        reading_range=np.array([0.0, 0.20]), joint_limits_rad=np.radians([40.0, 40.0]),
        home_pose=home, leg_diameter=0.0508)


def octahedral_y_up() -> Geometry:
    """An octahedral machine tool in a y-up world: three pillars on a 2.0 m circle of the
    x-z plane, each with two base pivots 0.6 m apart in height (y = 0 and 0.6 m) whose legs
    meet at one platform pivot (three pivots on a 0.8 m circle, 60 deg off the pillars), legs
    2.58 / 3.05 m at home (mid-stroke of 0.8 m), 0.12 m legs.  Paired legs can only be
    assembled with ``|L1 - L2| <= 0.6 m``: most stroke-end corners do not exist.  The nearly
    parallel paired legs (12 deg) amplify build errors into pose errors about 20 times: the
    drawing states its tolerance (0.2 mm, a machine tool's), not 0.73 % of 2.8 m legs (20 mm,
    which the simulated machines cannot even assemble at the commanded readings)."""
    base, platform = [], []
    for k in range(3):
        pillar, pivot = np.radians(120.0 * k), np.radians(120.0 * k + 60.0)
        for height in (0.0, 0.6):
            base.append([2.0 * np.cos(pillar), height, 2.0 * np.sin(pillar)])
            platform.append([0.8 * np.cos(pivot), 0.0, 0.8 * np.sin(pivot)])
    base_array, platform_array = np.array(base), np.array(platform)
    home = np.array([0.0, 2.5, 0.0, 0.0, 0.0, 0.0])
    return Geometry(
        base_anchors=base_array, platform_anchors=platform_array,
        leg_offsets=_offsets_for_home(base_array, platform_array, home, 0.40),
        reading_range=np.array([0.0, 0.80]), joint_limits_rad=np.radians([45.0, 45.0]),
        home_pose=home, leg_diameter=0.12, parameter_std_m=2e-4)


def small_instrument() -> Geometry:
    """A small irregular 6-6 instrument hexapod: struts 0.134-0.144 m, stroke 35 mm (home at
    mid-stroke), irregular anchor angles and radii, the base anchors on a plane tilted by
    (8, -5) deg around (0.35, -0.22, 0.08) m of the base frame, the platform anchors around
    (-0.18, 0.27, 0.04) m of the platform frame, home rotated (0.04, -0.03, 0.35) rad: anchors
    far off both frames' origins."""
    from scipy.spatial.transform import Rotation

    tilt = Rotation.from_euler("xyz", [8.0, -5.0, 0.0], degrees=True).as_matrix()
    base_centre = np.array([0.35, -0.22, 0.08])
    angles_b = np.radians([-14, 17, 101, 133, 226, 262])
    radii_b = np.array([0.075, 0.070, 0.078, 0.072, 0.069, 0.076])
    base = base_centre + np.stack([radii_b * np.cos(angles_b), radii_b * np.sin(angles_b),
                                   np.zeros(6)], axis=1) @ tilt.T
    platform_centre = np.array([-0.18, 0.27, 0.04])
    angles_p = np.radians(np.array([-47, 44, 76, 162, 197, 283]) - 20.0)
    radii_p = np.array([0.046, 0.050, 0.044, 0.048, 0.045, 0.047])
    platform = platform_centre + np.stack([radii_p * np.cos(angles_p),
                                           radii_p * np.sin(angles_p), np.zeros(6)], axis=1)
    rotation = np.array([0.04, -0.03, 0.35])
    position = base_centre + 0.135 * tilt[:, 2] - Rotation.from_euler(
        "xyz", rotation).as_matrix() @ platform_centre
    home = np.concatenate([position, rotation])
    return Geometry(
        base_anchors=base, platform_anchors=platform,
        leg_offsets=_offsets_for_home(base, platform, home, 0.0175),
        reading_range=np.array([0.0, 0.035]), joint_limits_rad=np.radians([40.0, 40.0]),
        home_pose=home, leg_diameter=0.008)


#: ``[lo, hi]`` of q1, q2, q3 - home over the feasible stroke-end corners of each shape
#: (stroke margin 0.5 %), rad: ``python tests/hexapods.py --corner-rotations`` prints them.
CORNER_ROTATIONS = {
    "paired_3_6": [[-0.2917, 0.2917], [-0.3337, 0.272], [-0.0242, 0.0242]],
    "octahedral_y_up": [[-0.4435, 0.503], [-0.3116, 0.3267], [-0.5473, 0.5437]],
    "small_instrument": [[-0.4711, 0.3626], [-0.2933, 0.4207], [-0.6532, 0.5884]],
}


def tight_limits(geometry: Geometry, corner_rotations: np.ndarray) -> Geometry:
    """``geometry`` with controller rotation limits a third of what its corners reach."""
    limits = np.tile([-np.inf, np.inf], (6, 1))
    limits[3:] = np.asarray(corner_rotations) / 3.0
    return replace(geometry, pose_limits=limits)


#: The shapes of issue 18 ("any hexapod, second round"), each also with tight pose limits.
ANY_HEXAPODS = {
    "paired_3_6": paired_3_6,
    "octahedral_y_up": octahedral_y_up,
    "small_instrument": small_instrument,
}
ANY_HEXAPODS.update({
    f"{name}_tight": (lambda name=name, build=build: tight_limits(build(),
                                                                  CORNER_ROTATIONS[name]))
    for name, build in list(ANY_HEXAPODS.items())})


def corner_rotations(geometry: Geometry) -> np.ndarray:
    """``(3, 2)`` ``[lo, hi]`` of q1, q2, q3 - home over the feasible corners [rad]."""
    import gough_pin
    from gough_pin.design.candidates import corner_poses

    corners = corner_poses(gough_pin.Platform.from_geometry(geometry), stroke_margin=0.005)
    relative = corners.poses[:, 3:] - geometry.home_pose[3:]
    return np.stack([relative.min(axis=0), relative.max(axis=0)], axis=1)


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
    import sys

    if "--corner-rotations" in sys.argv:
        for hexapod_name in CORNER_ROTATIONS:
            print(hexapod_name, corner_rotations(ANY_HEXAPODS[hexapod_name]()).round(4).tolist())
        raise SystemExit(0)
    GEOMETRY_DIR.mkdir(exist_ok=True)
    for hexapod_name, build in {**HEXAPODS, **ANY_HEXAPODS}.items():
        print(build().to_yaml(geometry_file(hexapod_name)))
