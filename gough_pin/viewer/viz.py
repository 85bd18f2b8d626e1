"""meshcat visualisation: the platform from its URDF visuals, candidate and chosen poses,
animated plans, and self-contained static HTML export.

The platform is drawn by Pinocchio's ``MeshcatVisualizer`` from a loop-closed configuration
(:meth:`Platform.configuration`), so the legs really meet the platform.  A platform imported
from a foreign URDF is drawn from that URDF, with the user's meshes (missing ones as boxes),
posed by solving its own closures at the legs' readings.  A leg whose reading
is within ``limit_tolerance_m`` of a stroke end is overlaid in red.  The meshcat server is
started on a free port and stopped by :meth:`PlatformViewer.close` (meshcat 0.3.2's own
``Visualizer.close()`` is broken); use the viewer as a context manager so no server outlives it.
"""

from __future__ import annotations

import contextlib
import io
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType

import meshcat
import meshcat.geometry as mg
import meshcat.transformations as mt
import numpy as np
import pinocchio as pin
from meshcat.animation import Animation
from numpy.typing import ArrayLike
from pinocchio.visualize import MeshcatVisualizer

from gough_pin.errors import ViewerError
from gough_pin.io.fileio import write_text_atomic
from gough_pin.kinematics.model_import.meshes import visual_urdf_xml
from gough_pin.kinematics.native import native_call
from gough_pin.kinematics.platform import Platform
from gough_pin.kinematics.urdf import urdf_text
from gough_pin.pose import FloatArray, as_pose_batch, rotation_matrices
from gough_pin.viewer.meshcat_server import ServerProcess, enable_ipv6, is_ipv6, start_server

ROOT = "gough"
LIMIT_COLOR = 0xD62020
CANDIDATE_COLOR = 0x8A8A8A
CHOSEN_COLOR = 0x1F5FBF
TARGET_COLOR = 0xD020D0
#: Where hidden overlays are parked during an animation (animations move, they cannot hide),
#: in length scales below the base.
PARKED_SCALES = 100.0
#: Default stroke-end highlight tolerance, as a fraction of the stroke: twice the corner
#: candidates' default safety margin, so a planned corner shows its legs at the ends.
LIMIT_TOLERANCE = 1e-2


def up_rotation(geometry) -> FloatArray:
    """``(4, 4)`` rotation taking the platform's up (the base anchors' best-fit plane normal,
    oriented towards the platform at home) to the view's +z: y-up or any-up worlds are seen
    upright."""
    base = geometry.base_anchors
    toward = geometry.home_pose[:3] + geometry.platform_anchors.mean(axis=0) @ \
        rotation_matrices(geometry.home_pose[None, 3:])[0].T - base.mean(axis=0)
    normal = _plane_normal(base, toward)
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(normal, z)
    sine, cosine = np.linalg.norm(axis), float(normal @ z)
    transform = np.eye(4)
    if sine < 1e-12:
        if cosine < 0:
            transform[:3, :3] = np.diag([1.0, -1.0, -1.0])
        return transform
    return mt.rotation_matrix(np.arctan2(sine, cosine), axis / sine)


def _plane_normal(points: FloatArray, toward: FloatArray) -> FloatArray:
    """Unit normal of the best-fit plane of ``points`` (least singular vector of the centred
    points), on the side of ``toward``; for collinear or coincident points, ``toward``."""
    centred = points - points.mean(axis=0)
    _, singular, vt = np.linalg.svd(centred)
    scale = max(float(singular[0]), 1e-300)
    normal = vt[2] if singular[1] > 1e-6 * scale else toward / np.linalg.norm(toward)
    return normal if normal @ toward >= 0 else -normal


def plate_mesh(anchors: FloatArray, toward: FloatArray, margin_m: float, thickness_m: float,
               side: float) -> tuple[FloatArray, np.ndarray]:
    """A plate fitted to its anchors ``(6, 3)`` (their frame): centroid, best-fit plane
    normal (towards ``toward``), outline the convex hull of the anchors in that plane pushed
    out by ``margin_m``, extruded by ``thickness_m`` (``side -1``: under the lowest anchor,
    ``0``: centred on the anchor plane).  Returns vertices ``(2m + 2, 3)`` and triangles
    ``(4m, 3)``."""
    from scipy.spatial import ConvexHull, QhullError

    centroid = anchors.mean(axis=0)
    normal = _plane_normal(anchors, toward)
    helper = np.eye(3)[int(np.argmin(np.abs(normal)))]
    e1 = np.cross(normal, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(normal, e1)
    planar = (anchors - centroid) @ np.stack([e1, e2], axis=1)
    try:
        outline = planar[ConvexHull(planar).vertices]
    except (QhullError, ValueError):  # collinear / coincident anchors: a disc around them
        angles = np.linspace(0, 2 * np.pi, 24, endpoint=False)
        outline = np.stack([np.cos(angles), np.sin(angles)], axis=1) * max(
            float(np.linalg.norm(planar, axis=1).max()), margin_m)
    radii = np.linalg.norm(outline, axis=1, keepdims=True)
    outline = outline + margin_m * outline / np.maximum(radii, 1e-300)
    ring = centroid + outline @ np.stack([e1, e2])
    if side < 0:  # under the lowest anchor (pivots at several heights hang on the plate)
        low = ring + normal * (float(((anchors - centroid) @ normal).min()) - thickness_m)
    else:
        low = ring - normal * 0.5 * thickness_m
    high = low + normal * thickness_m
    m = ring.shape[0]
    vertices = np.vstack([low, high, [low.mean(axis=0)], [high.mean(axis=0)]])
    faces = []
    for i in range(m):
        j = (i + 1) % m
        faces += [[i, j, m + j], [i, m + j, m + i],  # side
                  [2 * m, j, i], [2 * m + 1, m + i, m + j]]  # bottom, top fans
    return vertices, np.array(faces, dtype=np.uint32)


def _drop_generated_discs(visual_model: pin.GeometryModel) -> bool:
    """Remove the generated URDF's base and platform discs (cylinders centred on the frames'
    origins) so that fitted plates replace them; ``True`` when they were there."""
    names = [g.name for g in visual_model.geometryObjects
             if g.name in ("base_0", "platform_0") and type(g.geometry).__name__ == "Cylinder"]
    for name in names:
        visual_model.removeGeometryObject(name)
    return len(names) == 2


@dataclass(frozen=True)
class PathReport:
    """How an animation moved between plan poses: frames, segments routed via the home pose,
    segments left infeasible (drawn anyway, in order)."""

    frames: int
    via_home: int
    infeasible_segments: int


def _segment(start: FloatArray, stop: FloatArray, steps: int) -> FloatArray:
    fractions = np.linspace(0.0, 1.0, steps + 1)[1:]
    return start[None] + fractions[:, None] * (stop - start)[None]


def feasible_path(platform: Platform, poses: FloatArray, steps: int = 20
                  ) -> tuple[FloatArray, PathReport]:
    """Poses visiting ``poses`` in order, interpolated in pose space; a segment that leaves the
    workspace is routed through the home pose instead."""
    home = platform.geometry.home_pose
    path = [poses[0][None]]
    via_home = infeasible = 0
    for start, stop in zip(poses[:-1], poses[1:]):
        direct = _segment(start, stop, steps)
        if platform.is_feasible(direct).all():
            path.append(direct)
            continue
        detour = np.vstack([_segment(start, home, steps), _segment(home, stop, steps)])
        if platform.is_feasible(detour).all():
            via_home += 1
            path.append(detour)
        else:
            infeasible += 1
            path.append(direct)
    full = np.vstack(path)
    return full, PathReport(frames=len(full), via_home=via_home, infeasible_segments=infeasible)


def _set_frame_transform(frame: object, transform: FloatArray) -> None:
    """An animation frame's transform that may carry a scale (``R diag(s)``): meshcat 0.3.2's
    ``set_transform`` keeps position and rotation only (its quaternion of a scaled matrix is
    wrong), so the scale goes on its own track, written on every frame (a track with gaps
    would interpolate across them)."""
    scale = np.linalg.norm(transform[:3, :3], axis=0)
    rigid = transform.copy()
    rigid[:3, :3] = transform[:3, :3] / scale
    frame.set_transform(rigid)  # type: ignore[attr-defined]
    frame.set_property("scale", "vector3", scale.tolist())  # type: ignore[attr-defined]


class PlatformViewer:
    """A meshcat viewer of one platform (starts its own meshcat server)."""

    def __init__(self, platform: Platform, limit_tolerance_m: float | None = None,
                 host: str = "127.0.0.1", port: int = 7000) -> None:
        """``limit_tolerance_m``: a leg this close to a stroke end is drawn red (default
        :data:`LIMIT_TOLERANCE` of the stroke).  Every size (markers, sleeves, camera) is
        relative to the platform's length scale.  The server listens on ``host`` only (the
        loopback by default), from ``port`` on, and dies with this process
        (:mod:`gough_pin.viewer.meshcat_server`)."""
        self.platform = platform
        self.scale_m = platform.length_scale_m
        self.limit_tolerance_m = (LIMIT_TOLERANCE * platform.geometry.stroke_m
                                  if limit_tolerance_m is None else limit_tolerance_m)
        self.parked = np.array([0.0, 0.0, -PARKED_SCALES * self.scale_m])
        self.missing_meshes: list[str] = []
        imported = platform.imported
        if imported is not None:  # the user's own model and meshes, posed by its closures
            model = imported.model
            xml, self.missing_meshes = visual_urdf_xml(imported.urdf_path, 0.05 * self.scale_m)
        elif platform.source.exists():  # our convention, maybe with the user's meshes
            model = platform.model
            xml, self.missing_meshes = visual_urdf_xml(platform.source, 0.05 * self.scale_m)
        else:
            model = platform.model
            xml = urdf_text(platform.geometry)
        self._model = model
        #: Tracker targets drawn on the platform (platform frame, m), see :meth:`show_targets`.
        self.targets_m: FloatArray | None = None
        #: Other things riding with the pose (e.g. a ballbar, :mod:`gough_pin.viewer.
        #: viz_instruments`): name -> (pose -> {node: 4x4 transform, maybe with a scale}),
        #: applied by :meth:`display` and :meth:`animate`.
        self.overlays: dict[str, Callable[[FloatArray], dict[str, FloatArray]]] = {}
        #: Their legend entries (colour, text), added to the page's legend.
        self.overlay_legend: list[tuple[str, str]] = []
        #: Points the camera keeps in view besides the anchors: base frame, and platform
        #: frame (seen at home and at the shown poses), m.
        self.framed_base_points_m = np.zeros((0, 3))
        self.framed_platform_points_m = np.zeros((0, 3))
        self.server: ServerProcess | None = None
        try:
            self.visual_model = native_call(pin.buildGeomFromUrdfString, model, xml,
                                            pin.GeometryType.VISUAL)
            self._fitted_plates = imported is None and _drop_generated_discs(self.visual_model)
            self.viz = MeshcatVisualizer(model, self.visual_model, self.visual_model)
            self.server = start_server(host=host, port=port)
            if is_ipv6(host):
                enable_ipv6(meshcat.visualizer.ViewerWindow.context)
            with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints "open ... URL"
                self.viz.initViewer(viewer=meshcat.Visualizer(zmq_url=self.server.zmq_url),
                                    open=False)
        except Exception as exc:  # meshcat server or geometry failure: say which
            if self.server is not None:
                self.server.process.kill()
            raise ViewerError(f"could not start the meshcat viewer: {exc}") from exc
        self.viewer: meshcat.Visualizer = self.viz.viewer
        self.viz.loadViewerModel(rootNodeName=ROOT)
        self._closed = False
        self.up_rotation = up_rotation(platform.geometry)
        self.viewer.set_transform(self.up_rotation)  # the platform's up is the view's up
        if self._fitted_plates:
            self._add_plates()
        self._frame_camera()
        self._add_limit_overlays()
        self.display(platform.geometry.home_pose)

    # ------------------------------------------------------------------ lifecycle
    @property
    def url(self) -> str:
        """The live viewer's web address."""
        return self.viewer.url()

    def close(self) -> None:
        """Stop the meshcat server and close the socket (idempotent)."""
        if self._closed or not hasattr(self, "viewer"):
            return
        self._closed = True
        window = self.viewer.window
        process = self.server.process if self.server is not None else None
        if process is not None and process.poll() is None:
            process.terminate()
            try:
                process.wait(timeout=5)
            except Exception:  # noqa: BLE001 - a stuck server is killed
                process.kill()
                process.wait(timeout=5)
        window.zmq_socket.close(linger=0)

    def __enter__(self) -> PlatformViewer:
        return self

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None,
                 traceback: TracebackType | None) -> None:
        self.close()

    def __del__(self) -> None:  # last resort; prefer close() or a with-block
        try:
            self.close()
        except Exception:  # noqa: BLE001
            pass

    # ------------------------------------------------------------------ drawing
    def _add_plates(self) -> None:
        """Base and platform plates fitted to their anchors (:func:`plate_mesh`): the base
        plate under its anchors (away from the platform), the platform plate through its
        anchors; sizes are fractions of the length scale."""
        g = self.platform.geometry
        toward = g.home_pose[:3] + g.platform_anchors.mean(axis=0) @ rotation_matrices(
            g.home_pose[None, 3:])[0].T - g.base_anchors.mean(axis=0)
        for name, anchors, thickness, color, side in (
                ("base", g.base_anchors, 0.03, 0x73737F, -1.0),
                ("platform", g.platform_anchors, 0.022, 0x3366D9, 0.0)):
            reference = toward if name == "base" else toward @ rotation_matrices(
                g.home_pose[None, 3:])[0]
            vertices, faces = plate_mesh(anchors, reference, 0.06 * self.scale_m,
                                         thickness * self.scale_m, side)
            self.viewer[f"plates/{name}"].set_object(
                mg.TriangularMeshGeometry(vertices, faces),
                mg.MeshLambertMaterial(color=color))

    def _plate_transform(self, pose: FloatArray) -> FloatArray:
        transform = np.eye(4)
        transform[:3, :3] = rotation_matrices(pose[None, 3:])[0]
        transform[:3, 3] = pose[:3]
        return transform

    def _frame_camera(self, poses: FloatArray | None = None) -> None:
        """Aim the default camera at the centre of every anchor (base, and platform at home
        and at ``poses``, e.g. the plan), from a three-quarter view far enough to see all of
        it, in the view's up-rotated frame."""
        g = self.platform.geometry
        batch = g.home_pose[None] if poses is None else np.vstack([g.home_pose[None], poses])
        rot = rotation_matrices(batch[:, 3:])
        riding = np.vstack([g.platform_anchors, self.framed_platform_points_m])
        tips = batch[:, None, :3] + np.einsum("nij,kj->nki", rot, riding)
        points = np.vstack([g.base_anchors, self.framed_base_points_m, tips.reshape(-1, 3)]
                           ) @ self.up_rotation[:3, :3].T
        centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
        radius = float(np.linalg.norm(points - centre, axis=1).max())
        self.viewer["/Cameras/default"].set_transform(mt.translation_matrix(centre))
        # the camera's own frame is y-up: [forward-right, up, right]
        self.viewer["/Cameras/default/rotated/<object>"].set_property(
            "position", [2.0 * radius, 1.1 * radius, 1.6 * radius])

    def _add_limit_overlays(self) -> None:
        g = self.platform.geometry
        radius = max(g.leg_diameter, 0.03 * self.scale_m) * 0.75
        sleeve = 0.8 * float((g.leg_offsets + g.reading_range[0]).min())
        for leg in range(6):
            self.viewer[f"limits/leg{leg + 1}"].set_object(
                mg.Cylinder(sleeve, radius), mg.MeshLambertMaterial(color=LIMIT_COLOR))
            self.viewer[f"limits/leg{leg + 1}"].set_transform(mt.translation_matrix(self.parked))

    def configuration(self, pose: FloatArray) -> FloatArray:
        """The drawn model's configuration at ``pose``: the platform's own (closed form), or
        for an imported model its closures solved with the legs at the pose's readings."""
        imported = self.platform.imported
        if imported is None:
            return self.platform.configuration(pose)
        return imported.configuration(pose, self.platform.inverse_kinematics(pose))

    def _geometry_transforms(self, q: FloatArray) -> dict[str, FloatArray]:
        model, data = self._model, self.viz.data
        pin.forwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, self.visual_model, self.viz.visual_data)
        transforms = {}
        for geometry in self.visual_model.geometryObjects:
            name = self.viz.getViewerNodeName(geometry, pin.GeometryType.VISUAL)
            placement = self.viz.visual_data.oMg[self.visual_model.getGeometryId(geometry.name)]
            transforms[name] = placement.homogeneous
        return transforms

    def _limit_transforms(self, pose: FloatArray) -> list[FloatArray]:
        """Per leg: the red sleeve's transform (centred on the leg if at a limit, else parked).

        The sleeve has a fixed length shorter than the shortest leg, so it never needs scaling
        (meshcat animation tracks carry position and rotation only)."""
        g = self.platform.geometry
        rot = rotation_matrices(pose[None, 3:])[0]
        tips = pose[:3] + g.platform_anchors @ rot.T
        readings = self.platform.inverse_kinematics(pose)
        low, high = g.reading_range
        at_limit = (readings - low < self.limit_tolerance_m) | (
            high - readings < self.limit_tolerance_m)
        result = []
        for leg in range(6):
            if not at_limit[leg]:
                result.append(mt.translation_matrix(self.parked))
                continue
            axis = tips[leg] - g.base_anchors[leg]
            y_axis = axis / np.linalg.norm(axis)  # meshcat cylinders run along their y axis
            helper = np.array([0.0, 0.0, 1.0]) if abs(y_axis[2]) < 0.9 else np.array([1, 0, 0.0])
            x_axis = np.cross(y_axis, helper)
            x_axis /= np.linalg.norm(x_axis)
            transform = np.eye(4)
            transform[:3, :3] = np.stack([x_axis, y_axis, np.cross(x_axis, y_axis)], axis=1)
            transform[:3, 3] = g.base_anchors[leg] + axis / 2
            result.append(transform)
        return result

    def set_legs_visible(self, visible: ArrayLike) -> None:
        """Show or hide each leg's visuals (``(6,)`` bools), e.g. to check each is in view."""
        flags = np.broadcast_to(np.asarray(visible, dtype=bool), (6,))
        for geometry in self.visual_model.geometryObjects:
            for leg in range(6):
                if geometry.name.startswith(f"leg{leg + 1}_"):
                    name = self.viz.getViewerNodeName(geometry, pin.GeometryType.VISUAL)
                    self.viewer[name].set_property("visible", bool(flags[leg]))

    def limits_reached(self, pose: ArrayLike) -> np.ndarray:
        """``(6,)`` True for legs drawn red at ``pose`` (reading within tolerance of a limit)."""
        return np.array([t[2, 3] != self.parked[2] for t in self._limit_transforms(
            as_pose_batch(pose)[0][0])])

    def display(self, pose: ArrayLike) -> None:
        """Show the platform at ``pose`` (legs at a stroke limit in red, targets if any)."""
        batch, _ = as_pose_batch(pose)
        self.viz.display(self.configuration(batch[0]))
        if self._fitted_plates:
            self.viewer["plates/platform"].set_transform(self._plate_transform(batch[0]))
        for leg, transform in enumerate(self._limit_transforms(batch[0])):
            self.viewer[f"limits/leg{leg + 1}"].set_transform(transform)
        for name, transform in self._moving_transforms(batch[0]).items():
            self.viewer[name].set_transform(transform)
        self._pose = batch[0]

    def show_targets(self, targets_m: ArrayLike) -> None:
        """Draw tracker targets (``(k, 3)``, platform frame, m) as magenta balls riding on the
        platform (2.5 % of the length scale), at the displayed pose and in animations."""
        targets = np.atleast_2d(np.asarray(targets_m, dtype=float))
        self.viewer["targets"].delete()
        self.targets_m = targets
        for j in range(len(targets)):
            self.viewer[f"targets/{j + 1}"].set_object(
                mg.Sphere(0.025 * self.scale_m), mg.MeshLambertMaterial(color=TARGET_COLOR))
        self.display(getattr(self, "_pose", self.platform.geometry.home_pose))

    def _target_transforms(self, pose: FloatArray) -> dict[str, FloatArray]:
        if self.targets_m is None:
            return {}
        rot = rotation_matrices(pose[None, 3:])[0]
        points = pose[:3] + self.targets_m @ rot.T
        return {f"targets/{j + 1}": mt.translation_matrix(point)
                for j, point in enumerate(points)}

    def _moving_transforms(self, pose: FloatArray) -> dict[str, FloatArray]:
        """Every node that rides with ``pose``: the targets and the :attr:`overlays`."""
        transforms = self._target_transforms(pose)
        for overlay in self.overlays.values():
            transforms.update(overlay(pose))
        return transforms

    def show_poses(self, poses: ArrayLike, name: str = "chosen", chosen: bool = True,
                   scale: float | None = None) -> None:
        """Mark poses: chosen ones as frames (x red, y green, z blue) on a blue dot,
        candidates as grey dots.  ``scale``: triad length [m], default 9 % of the length
        scale; dots are 1.2 % (chosen) and 0.7 % (candidates) of it."""
        batch, _ = as_pose_batch(poses)
        rotations = rotation_matrices(batch[:, 3:])
        self.viewer[name].delete()
        color = CHOSEN_COLOR if chosen else CANDIDATE_COLOR
        scale = 0.09 * self.scale_m if scale is None else scale
        radius = (0.012 if chosen else 0.007) * self.scale_m
        for k, (pose, rot) in enumerate(zip(batch, rotations)):
            transform = np.eye(4)
            transform[:3, :3], transform[:3, 3] = rot, pose[:3]
            node = self.viewer[f"{name}/{k}"]
            node["dot"].set_object(mg.Sphere(radius), mg.MeshLambertMaterial(color=color))
            if chosen:
                node["frame"].set_object(mg.triad(scale))
            node.set_transform(transform)
        if chosen:
            self._frame_camera(batch)

    def show_workspace(self, samples: int = 4000, seed: int = 0) -> None:
        """The hull of reachable platform positions (random feasible poses), as a wireframe,
        and the controller's position limits (``pose_limits``) as a red wireframe box."""
        from scipy.spatial import ConvexHull

        from gough_pin.kinematics.workspace_sampling import random_feasible_poses

        positions = random_feasible_poses(self.platform, samples, seed=seed)[:, :3]
        hull = ConvexHull(positions)
        self.viewer["workspace"].set_object(
            mg.TriangularMeshGeometry(positions, hull.simplices),
            mg.MeshBasicMaterial(color=0x44AA66, wireframe=True, opacity=0.35,
                                 transparent=True))
        g = self.platform.geometry
        if np.isfinite(g.pose_limits[:3]).any():  # the controller's position limits as a box
            box = g.home_pose[:3, None] + g.pose_limits[:3]
            box = np.where(np.isfinite(box), box, np.stack([positions.min(axis=0),
                                                            positions.max(axis=0)], axis=1))
            self.viewer["pose_limits"].set_object(
                mg.Box(box[:, 1] - box[:, 0]),
                mg.MeshBasicMaterial(color=LIMIT_COLOR, wireframe=True, opacity=0.5,
                                     transparent=True))
            self.viewer["pose_limits"].set_transform(mt.translation_matrix(box.mean(axis=1)))

    def animate(self, poses: ArrayLike, steps_per_segment: int = 20, fps: int = 30
                ) -> PathReport:
        """Animate the platform through ``poses`` along feasible paths; returns the path report.
        The animation plays in the live viewer and is embedded in :meth:`static_html`."""
        batch, _ = as_pose_batch(poses)
        path, report = feasible_path(self.platform, batch, steps_per_segment)
        animation = Animation(default_framerate=fps)
        for frame_index, pose in enumerate(path):
            q = self.configuration(pose)
            with animation.at_frame(self.viewer, frame_index) as frame:
                for name, transform in self._geometry_transforms(q).items():
                    frame[name].set_transform(transform)
                for leg, transform in enumerate(self._limit_transforms(pose)):
                    frame[f"limits/leg{leg + 1}"].set_transform(transform)
                for name, transform in self._target_transforms(pose).items():
                    frame[name].set_transform(transform)
                for overlay in self.overlays.values():
                    for name, transform in overlay(pose).items():
                        _set_frame_transform(frame[name], transform)
                if self._fitted_plates:
                    frame["plates/platform"].set_transform(self._plate_transform(pose))
        self._frame_camera(path)
        self.viewer.set_animation(animation, play=True, repetitions=0)
        return report

    def static_html(self) -> str:
        """A self-contained HTML page of the current scene (animation included)."""
        return self.viewer.static_html()

    def save_html(self, path: str | os.PathLike[str]) -> Path:
        """Write :meth:`static_html` atomically."""
        return write_text_atomic(path, self.static_html())
