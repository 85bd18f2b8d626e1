"""Annotations for the meshcat view: a scale bar, target names, the nominal model as a ghost
over the calibrated one, and a legend of the colours (static HTML pages).

Kept apart from :mod:`gough_pin.viewer.viz` (which draws the platform) so that the two grow
independently; every function takes a :class:`~gough_pin.viewer.viz.PlatformViewer`.

meshcat 0.3.2 has no text object: a label is a thin box whose two large faces carry the text
as a PNG texture (rendered by matplotlib), standing upright (text up = world +z) and facing
-y, towards the default three-quarter camera.
"""

from __future__ import annotations

import html
import io
import math
from typing import Any

import meshcat.geometry as mg
import meshcat.transformations as mt
import numpy as np

from gough_pin.kinematics import closed_form
from gough_pin.kinematics.geometry import Geometry
from gough_pin.pose import FloatArray, rotation_matrices
from gough_pin.units import display_length_unit
from gough_pin.viewer.plotting import pyplot

#: Azimuth of the default camera seen from the scene centre (:meth:`PlatformViewer.
#: _frame_camera` puts it at [2, 1.1, 1.6] radii in meshcat's y-up camera frame, which is
#: world [2, -1.6, 1.1]: the camera frame's z is world -y).
CAMERA_AZIMUTH = math.atan2(-1.6, 2.0)
SCALE_COLOR = 0x222222
NOMINAL_COLOR = 0x20A040
#: Colours of the scene (from :mod:`gough_pin.viewer.viz`), for the legend.
LEGEND = (
    ("#1f5fbf", "chosen poses (frames: x red, y green, z blue)"),
    ("#8a8a8a", "candidate poses"),
    ("#d62020", "leg at a stroke end"),
    ("#d020d0", "tracker targets T1, T2, ..."),
    ("#20a040", "nominal model (drawing), legs as lines"),
    ("#222222", "scale bar"),
)


def round_length(target_m: float) -> float:
    """The 1, 2 or 5 times a power of ten closest below ``target_m`` (a scale bar's length)."""
    exponent = math.floor(math.log10(target_m))
    for mantissa in (5.0, 2.0, 1.0):
        value = mantissa * 10.0**exponent
        if value <= target_m:
            return value
    return 10.0**exponent


def format_scale(length_m: float) -> str:
    """``100 mm``, ``20 µm``: the bar's length in its own unit."""
    unit, size = display_length_unit(length_m)
    return f"{length_m / size:g} {unit}"


def text_png(text: str, color: str = "#111111") -> tuple[bytes, float]:
    """The text rendered on a transparent PNG, and the image's width / height."""
    plt = pyplot()
    fig = plt.figure(figsize=(0.36 * max(len(text), 1) + 0.4, 0.7), dpi=150)
    fig.text(0.5, 0.5, text, ha="center", va="center", fontsize=30, color=color,
             fontweight="bold", bbox={"boxstyle": "round,pad=0.15", "facecolor": "white",
                                      "edgecolor": "none", "alpha": 0.85})
    buffer = io.BytesIO()
    try:
        fig.savefig(buffer, format="png", transparent=True)
        width, height = fig.get_size_inches()
    finally:
        plt.close(fig)
    return buffer.getvalue(), float(width / height)


def label(viewer: Any, path: str, text: str, height_m: float, at_m: FloatArray,
          color: str = "#111111", face_camera: bool = True) -> None:
    """Put the text ``height_m`` tall at ``at_m`` (relative to the node's parent), turned
    towards the default camera (``face_camera``; else the parent's orientation)."""
    png, aspect = text_png(text, color)
    material = mg.MeshBasicMaterial(map=mg.ImageTexture(image=mg.PngImage(png)),
                                    transparent=True)
    viewer.viewer[path].set_object(mg.Box([aspect * height_m, 1e-3 * height_m, height_m]),
                                   material)
    viewer.viewer[path].set_transform(_facing_camera(at_m) if face_camera
                                      else mt.translation_matrix(np.asarray(at_m, float)))


def _facing_camera(at_m: FloatArray) -> FloatArray:
    """A transform at ``at_m`` whose local x runs across the default camera's view and whose
    local -y faces the camera (the readable face of a label)."""
    transform = mt.translation_matrix(np.asarray(at_m, dtype=float))
    transform[:3, :3] = mt.rotation_matrix(CAMERA_AZIMUTH + np.pi / 2, [0, 0, 1])[:3, :3]
    return transform


def show_scale_bar(viewer: Any) -> float:
    """A bar of a round length (about 40 % of the length scale) on the floor between the base
    and the camera, across the view, with its length written above it; returns the length
    [m]."""
    g = viewer.platform.geometry
    length = round_length(0.4 * viewer.scale_m)
    radius = 0.006 * viewer.scale_m
    centre = g.base_anchors.mean(axis=0)
    reach = float(np.linalg.norm(g.base_anchors - centre, axis=1).max()) + 0.25 * viewer.scale_m
    towards = np.array([math.cos(CAMERA_AZIMUTH), math.sin(CAMERA_AZIMUTH), 0.0])
    bar = viewer.viewer["annotations/scale_bar"]
    bar.set_transform(_facing_camera(centre + reach * towards))
    bar["bar"].set_object(mg.Box([length, radius, radius]),
                          mg.MeshLambertMaterial(color=SCALE_COLOR))
    for k, x in enumerate((-length / 2, length / 2)):  # end ticks
        bar[f"tick{k}"].set_object(mg.Box([radius, radius, 6 * radius]),
                                   mg.MeshLambertMaterial(color=SCALE_COLOR))
        bar[f"tick{k}"].set_transform(mt.translation_matrix([x, 0.0, 0.0]))
    label(viewer, "annotations/scale_bar/text", format_scale(length), 0.14 * viewer.scale_m,
          [0.0, 0.0, 0.1 * viewer.scale_m], face_camera=False)
    return length


def show_target_names(viewer: Any) -> list[str]:
    """Names T1, T2, ... above the viewer's targets (children of the target nodes: they ride
    with the platform, animations included); returns the names."""
    if viewer.targets_m is None:
        return []
    names = [f"T{j + 1}" for j in range(len(viewer.targets_m))]
    for j, name in enumerate(names):
        label(viewer, f"targets/{j + 1}/name", name, 0.1 * viewer.scale_m,
              [0.0, 0.0, 0.08 * viewer.scale_m], color="#a010a0")
    return names


def nominal_leg_points(nominal: Geometry, calibrated: Geometry, pose: FloatArray,
                       exaggeration: float = 1.0) -> FloatArray:
    """``(12, 3)`` segment ends of the nominal model's legs where the nominal model puts them
    for the readings the calibrated model needs at ``pose`` (the controller believes the
    drawing: this is where the legs really are relative to where it thinks), with the
    difference from the calibrated legs multiplied by ``exaggeration``."""
    readings = closed_form.readings(pose[None, :], calibrated.base_anchors,
                                    calibrated.platform_anchors, calibrated.leg_offsets)[0]
    from gough_pin.kinematics.platform import Platform

    nominal_pose = Platform.from_geometry(nominal).forward_kinematics(readings, guess=pose)

    def legs(geometry: Geometry, at: FloatArray) -> FloatArray:
        rot = rotation_matrices(at[None, 3:])[0]
        top = at[:3] + geometry.platform_anchors @ rot.T
        return np.stack([geometry.base_anchors, top], axis=1).reshape(12, 3)

    calibrated_points = legs(calibrated, pose)
    return calibrated_points + exaggeration * (legs(nominal, nominal_pose) - calibrated_points)


def show_nominal(viewer: Any, nominal: Geometry, pose: FloatArray | None = None,
                 exaggeration: float = 1.0) -> FloatArray:
    """Overlay the nominal model's legs (green lines) on the drawn (calibrated) platform at
    ``pose`` (default: the displayed one); see :func:`nominal_leg_points`."""
    pose = getattr(viewer, "_pose", viewer.platform.geometry.home_pose) if pose is None \
        else np.asarray(pose, dtype=float)
    points = nominal_leg_points(nominal, viewer.platform.geometry, pose, exaggeration)
    viewer.viewer["annotations/nominal"].set_object(mg.LineSegments(
        mg.PointsGeometry(points.T), mg.LineBasicMaterial(color=NOMINAL_COLOR, linewidth=3)))
    text = "nominal (drawing)" + (f", differences x{exaggeration:g}" if exaggeration != 1
                                  else "")
    top = points[1::2].max(axis=0)
    label(viewer, "annotations/nominal_text", text, 0.09 * viewer.scale_m,
          [top[0], top[1], top[2] + 0.3 * viewer.scale_m], color="#158030")
    return points


def legend_html(entries: tuple[tuple[str, str], ...] = LEGEND) -> str:
    """A fixed legend box (HTML) for the top-left corner of a static page."""
    rows = "".join(
        f'<div><span style="display:inline-block;width:12px;height:12px;background:{c};'
        f'margin-right:6px;vertical-align:middle"></span>{html.escape(t)}</div>'
        for c, t in entries)
    return ('<div id="gough-pin-legend" style="position:fixed;top:8px;left:8px;z-index:10;'
            'background:rgba(255,255,255,0.85);padding:6px 10px;font:12px sans-serif;'
            f'border:1px solid #999;border-radius:4px">{rows}</div>')


def with_legend(page: str, entries: tuple[tuple[str, str], ...] = LEGEND) -> str:
    """The static meshcat page with :func:`legend_html` inserted after ``<body>``."""
    marker = page.find("<body")
    if marker < 0:
        return legend_html(entries) + page
    end = page.index(">", marker) + 1
    return page[:end] + legend_html(entries) + page[end:]


def annotate(viewer: Any, *, plan: bool, candidates: bool, nominal: Geometry | None = None,
             exaggeration: float = 1.0) -> tuple[tuple[str, str], ...]:
    """What ``gough-pin view`` adds to every view: the scale bar, the target names (when
    targets are shown), the nominal overlay (when given) at the displayed pose; returns the
    legend entries for what the scene shows."""
    show_scale_bar(viewer)
    show_target_names(viewer)
    if nominal is not None:
        show_nominal(viewer, nominal, exaggeration=exaggeration)
    shown = {"chosen": plan, "candidate": candidates, "leg at": True,
             "tracker": viewer.targets_m is not None, "nominal": nominal is not None,
             "scale": True}
    return tuple(entry for entry in LEGEND
                 if next(v for k, v in shown.items() if entry[1].startswith(k))
                 ) + tuple(getattr(viewer, "overlay_legend", ()))


def save_html(viewer: Any, path: str, entries: tuple[tuple[str, str], ...] = LEGEND) -> None:
    """Write the viewer's static page with the legend, atomically."""
    from gough_pin.io.fileio import write_text_atomic

    write_text_atomic(path, with_legend(viewer.static_html(), entries))
