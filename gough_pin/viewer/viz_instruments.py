r"""Measuring instruments drawn in the meshcat view: a ballbar (its platform ball riding on the
platform, its table balls fixed on the base, the bar between them) and a pose device (a frame
triad on the platform origin).  Tracker targets are :meth:`PlatformViewer.show_targets`.

The viewer sits below the measurement layer: these functions take plain arrays (the CLI reads
the instrument file through the registry and passes its geometry).  At a pose
:math:`(P, R)` the platform ball is at :math:`b = P + R\,t` (base frame) and the bar to table
ball :math:`c_s` has length :math:`\lVert b - c_s \rVert`, the ballbar's reading.  The bar is
a unit-height cylinder scaled along its axis to that length; animations carry the scale on
its own track (:func:`gough_pin.viewer.viz._set_frame_transform`).  Every size is a fraction
of the platform's length scale.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import meshcat.geometry as mg
import meshcat.transformations as mt
import numpy as np
from numpy.typing import ArrayLike

from gough_pin.errors import ViewerError
from gough_pin.pose import FloatArray, rotation_matrices

#: Colours of the ballbar: the platform ball and its bar(s) cyan, the table balls yellow-green.
BALL_COLOR = 0x00B4D2
BAR_COLOR = 0x008CA8
STATION_COLOR = 0xA0D020
#: Sizes as fractions of the platform's length scale.
BALL_RADIUS = 0.04
BAR_RADIUS = 0.008
FRAME_LENGTH = 0.25
#: The pose device's triad: x red, y green, z blue.
FRAME_COLORS = (0xE02020, 0x20B020, 0x2050E0)
#: Legend entries (colour, text) of what this module draws.
BALLBAR_LEGEND = (
    ("#00b4d2", "ballbar platform ball and bar"),
    ("#a0d020", "ballbar table balls (stations) C1, C2, ..."),
)
POSE_FRAME_LEGEND = (("#e02020", "pose device: measured platform frame (x red, y green, "
                                 "z blue)"),)


@dataclass(frozen=True)
class BallbarScene:
    """A drawn ballbar: the platform ball ``(3,)`` (platform frame), the table balls
    ``(S, 3)`` (base frame), the stations ``bar_stations`` (0-based) that get a bar, and the
    node names (meshcat paths under the viewer)."""

    platform_ball_m: FloatArray
    stations_m: FloatArray
    bar_stations: tuple[int, ...]

    ball_node: ClassVar[str] = "ballbar/platform_ball"

    @staticmethod
    def station_node(station: int) -> str:
        return f"ballbar/stations/C{station + 1}"

    @staticmethod
    def bar_node(station: int) -> str:
        return f"ballbar/bars/C{station + 1}"

    def ball_position(self, pose: FloatArray) -> FloatArray:
        """:math:`P + R t`, the platform ball in the base frame at ``pose (6,)``."""
        return pose[:3] + rotation_matrices(pose[None, 3:])[0] @ self.platform_ball_m

    def transforms(self, pose: FloatArray) -> dict[str, FloatArray]:
        """The moving nodes at ``pose``: the ball (a translation) and each bar (axis ``y``
        scaled to the ball-to-station distance, centred between the two balls)."""
        ball = self.ball_position(pose)
        result = {self.ball_node: mt.translation_matrix(ball)}
        for station in self.bar_stations:
            result[self.bar_node(station)] = bar_transform(self.stations_m[station], ball)
        return result


def bar_transform(start_m: FloatArray, stop_m: FloatArray) -> FloatArray:
    """``(4, 4)`` taking meshcat's unit cylinder (height 1 along ``y``, centred) onto the
    segment ``start -> stop``: columns ``[x, L y, z]`` with ``y`` the unit direction and
    ``L`` the length, origin the midpoint (a zero-length segment keeps ``y`` = world ``z``)."""
    axis = np.asarray(stop_m, dtype=float) - np.asarray(start_m, dtype=float)
    length = float(np.linalg.norm(axis))
    y_axis = axis / length if length > 0 else np.array([0.0, 0.0, 1.0])
    helper = np.array([0.0, 0.0, 1.0]) if abs(y_axis[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x_axis = np.cross(y_axis, helper)
    x_axis /= np.linalg.norm(x_axis)
    transform = np.eye(4)
    transform[:3, :3] = np.stack([x_axis, y_axis * max(length, 1e-12),
                                  np.cross(x_axis, y_axis)], axis=1)
    transform[:3, 3] = 0.5 * (np.asarray(start_m, dtype=float) + np.asarray(stop_m, dtype=float))
    return transform


def show_ballbar(viewer: Any, platform_ball_m: ArrayLike, stations_m: ArrayLike,
                 bar_stations: ArrayLike | None = None) -> BallbarScene:
    """Draw a ballbar on ``viewer`` (a :class:`~gough_pin.viewer.viz.PlatformViewer`): the
    platform ball (platform frame, m) riding with the platform, the table balls
    ``stations_m (S, 3)`` (base frame, m) fixed with their names C1, C2, ..., and a bar from
    the platform ball to each of ``bar_stations`` (0-based; default every station), at the
    displayed pose and in animations.  The camera keeps the balls in view."""
    from gough_pin.viewer.viz_annotations import label

    ball = np.asarray(platform_ball_m, dtype=float).reshape(-1)
    stations = np.atleast_2d(np.asarray(stations_m, dtype=float))
    if ball.shape != (3,) or stations.ndim != 2 or stations.shape[1] != 3 or not len(stations) \
            or not (np.isfinite(ball).all() and np.isfinite(stations).all()):
        raise ViewerError(f"a ballbar needs a finite platform ball [x, y, z] and stations "
                          f"(S, 3), got shapes {ball.shape} and {stations.shape}")
    chosen = tuple(range(len(stations))) if bar_stations is None else tuple(
        int(s) for s in np.atleast_1d(np.asarray(bar_stations)))
    bad = [s for s in chosen if not 0 <= s < len(stations)]
    if bad:
        raise ViewerError(f"ballbar bar to station {bad[0] + 1}: the ballbar has stations "
                          f"1..{len(stations)}")
    scene = BallbarScene(ball, stations, chosen)
    scale = viewer.scale_m
    viewer.viewer["ballbar"].delete()
    viewer.viewer[scene.ball_node].set_object(
        mg.Sphere(BALL_RADIUS * scale), mg.MeshLambertMaterial(color=BALL_COLOR))
    for station, centre in enumerate(stations):
        node = scene.station_node(station)
        viewer.viewer[node].set_object(mg.Sphere(BALL_RADIUS * scale),
                                       mg.MeshLambertMaterial(color=STATION_COLOR))
        viewer.viewer[node].set_transform(mt.translation_matrix(centre))
        label(viewer, f"{node}/name", f"C{station + 1}", 0.1 * scale,
              [0.0, 0.0, 0.08 * scale], color="#5a7a00")
    for station in chosen:
        viewer.viewer[scene.bar_node(station)].set_object(
            mg.Cylinder(1.0, BAR_RADIUS * scale), mg.MeshLambertMaterial(color=BAR_COLOR))
    viewer.ballbar = scene
    viewer.overlays["ballbar"] = scene.transforms
    _add_legend(viewer, BALLBAR_LEGEND)
    viewer.framed_base_points_m = np.vstack([viewer.framed_base_points_m, stations])
    viewer.framed_platform_points_m = np.vstack([viewer.framed_platform_points_m, ball[None]])
    viewer._frame_camera()
    viewer.display(getattr(viewer, "_pose", viewer.platform.geometry.home_pose))
    return scene


def show_pose_frame(viewer: Any) -> str:
    """A frame triad on the platform origin, riding with the platform: what a pose device
    measures.  Three cylinders (x red, y green, z blue; :data:`FRAME_LENGTH` of the length
    scale, so it is seen at any size), the camera keeping the origin in view.  Returns the
    triad's node."""
    node = "pose_device/frame"
    length, radius = FRAME_LENGTH * viewer.scale_m, BAR_RADIUS * viewer.scale_m
    viewer.viewer[node].delete()
    for axis, color in enumerate(FRAME_COLORS):
        direction = np.eye(3)[axis]
        arrow = bar_transform(np.zeros(3), length * direction)
        arrow[:3, 1] /= length  # the cylinder below has the arrow's length already
        viewer.viewer[f"{node}/{'xyz'[axis]}"].set_object(
            mg.Cylinder(length, radius), mg.MeshLambertMaterial(color=color))
        viewer.viewer[f"{node}/{'xyz'[axis]}"].set_transform(arrow)

    def transforms(pose: FloatArray) -> dict[str, FloatArray]:
        transform = np.eye(4)
        transform[:3, :3] = rotation_matrices(pose[None, 3:])[0]
        transform[:3, 3] = pose[:3]
        return {node: transform}

    viewer.overlays["pose_device"] = transforms
    _add_legend(viewer, POSE_FRAME_LEGEND)
    viewer.framed_platform_points_m = np.vstack([viewer.framed_platform_points_m,
                                                 np.zeros((1, 3))])
    viewer._frame_camera()
    viewer.display(getattr(viewer, "_pose", viewer.platform.geometry.home_pose))
    return node



def _add_legend(viewer: Any, entries: tuple[tuple[str, str], ...]) -> None:
    """Add ``entries`` to the viewer's overlay legend once (what the page's legend lists)."""
    for entry in entries:
        if entry not in viewer.overlay_legend:
            viewer.overlay_legend.append(entry)
