"""Hexapod URDFs in conventions other than gough_pin's, written for the import tests.

Each is built from a known :class:`~gough_pin.kinematics.geometry.Geometry` (so an import can be
checked against it) but looks like a model from elsewhere:

* ``leg_chain`` (a hand-written ROS-style model, French names): the platform ``plateau`` is
  the child of leg 1's chain through a ball joint made of three revolutes (the last one's
  origin at the platform centre, off the ball centre), legs 2-6 end in ball closures
  (``3d``); each universal joint's two revolutes have arbitrary frame orientations and axes;
  the prismatic joints carry the whole leg length (zero at the universal-joint centre); a
  fixed joint to an extra visual link; meshes by ``package://`` and by relative path;
* ``cad_export`` (what a CAD exporter writes, Onshape/Fusion style): every joint frame
  aligned with the world at the zero configuration, which is the assembled home pose, joint
  origins off the joint centres (along the axes), stroke-only prismatic joints (zero at home),
  the platform split into six parts, one per leg, welded (``6d``) to the main part, one STL
  mesh per part.  41 joints.

``python tests/foreign_models.py`` rewrites ``tests/foreign/`` (a test checks it matches).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin
import yaml
from hexapods import telescope

from gough_pin.kinematics.geometry import Geometry, reference_geometry
from gough_pin.pose import rotation_matrices

FOREIGN_DIR = Path(__file__).resolve().parent / "foreign"


def _f(values: np.ndarray) -> str:
    return " ".join(repr(float(v)) for v in np.atleast_1d(values))


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _perpendicular(u: np.ndarray, angle: float) -> np.ndarray:
    """A unit vector perpendicular to ``u``, at ``angle`` about it from a reference."""
    helper = np.array([0.0, 0.0, 1.0]) if abs(u[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = _unit(np.cross(u, helper))
    e2 = np.cross(u, e1)
    return np.cos(angle) * e1 + np.sin(angle) * e2


def _rotation(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return pin.exp3(rng.uniform(-1.2, 1.2, 3))


@dataclass
class UrdfBuilder:
    """Writes a URDF from joint frames given in the world at the assembled home
    configuration: each joint's origin is computed relative to its parent link there."""

    name: str
    root: str
    links: dict[str, pin.SE3] = field(default_factory=dict)
    visuals: dict[str, list[str]] = field(default_factory=dict)
    joints: list[str] = field(default_factory=list)
    materials: dict[str, tuple[float, ...]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.links[self.root] = pin.SE3.Identity()
        self.visuals[self.root] = []

    def joint(self, name: str, kind: str, parent: str, child: str, frame_world: pin.SE3,
              axis_world: np.ndarray | None = None, q_home: float = 0.0,
              limits: tuple[float, float] | None = None) -> None:
        """Joint ``name`` whose frame is ``frame_world`` at home (before its own motion
        ``q_home``), axis given in the world."""
        origin = self.links[parent].inverse() * frame_world
        rpy = pin.rpy.matrixToRpy(origin.rotation)
        text = (f'  <joint name="{name}" type="{kind}">\n'
                f'    <origin xyz="{_f(origin.translation)}" rpy="{_f(rpy)}"/>\n'
                f'    <parent link="{parent}"/><child link="{child}"/>\n')
        motion = pin.SE3.Identity()
        if axis_world is not None:
            axis_local = frame_world.rotation.T @ _unit(np.asarray(axis_world, dtype=float))
            text += f'    <axis xyz="{_f(axis_local)}"/>\n'
            if kind == "prismatic":
                motion = pin.SE3(np.eye(3), q_home * axis_local)
        if limits is not None:
            low, high = (float(v) for v in limits)
            text += f'    <limit lower="{low!r}" upper="{high!r}" effort="100" velocity="1"/>\n'
        self.joints.append(text + "  </joint>\n")
        self.links[child] = frame_world * motion
        self.visuals.setdefault(child, [])

    def mesh(self, link: str, filename: str, material: str, rgba: tuple[float, ...],
             at_world: np.ndarray | None = None, z_world: np.ndarray | None = None) -> None:
        """A mesh visual on ``link`` (placed at ``at_world``, default the link origin; its z
        axis along ``z_world``, default the world's)."""
        self.materials[material] = rgba
        link_frame = self.links[link]
        offset = np.zeros(3) if at_world is None else \
            link_frame.inverse().act(np.asarray(at_world, dtype=float))
        z_axis = _unit(np.array([0.0, 0.0, 1.0]) if z_world is None else np.asarray(z_world))
        x_axis = _perpendicular(z_axis, 0.0)
        world_rotation = np.stack([x_axis, np.cross(z_axis, x_axis), z_axis], axis=1)
        rpy = pin.rpy.matrixToRpy(link_frame.rotation.T @ world_rotation)
        self.visuals[link].append(
            f'    <visual>\n      <origin xyz="{_f(offset)}" rpy="{_f(rpy)}"/>\n'
            f'      <geometry><mesh filename="{filename}"/></geometry>\n'
            f'      <material name="{material}"/>\n    </visual>\n')

    def text(self) -> str:
        parts = [f'<?xml version="1.0"?>\n<robot name="{self.name}">\n']
        for name, rgba in self.materials.items():
            parts.append(f'  <material name="{name}"><color rgba="{_f(np.array(rgba))}"/>'
                         '</material>\n')
        for link, visuals in self.visuals.items():
            inertial = ('    <inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" '
                        'iyy="1e-3" iyz="0" izz="1e-3"/></inertial>\n') if link != self.root \
                else ""
            parts.append(f'  <link name="{link}">\n{inertial}{"".join(visuals)}  </link>\n')
        parts.extend(self.joints)
        parts.append("</robot>\n")
        return "".join(parts)


def box_stl(half_sizes: np.ndarray) -> str:
    """An ASCII STL box centred at the origin."""
    v = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * half_sizes
    faces = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1), (2, 3, 7),
             (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]
    lines = ["solid box"]
    for face in faces:
        normal = np.cross(v[face[1]] - v[face[0]], v[face[2]] - v[face[0]])
        normal = normal / np.linalg.norm(normal)
        lines += [f"  facet normal {_f(normal)}", "    outer loop"]
        lines += [f"      vertex {_f(v[i])}" for i in face]
        lines += ["    endloop", "  endfacet"]
    return "\n".join(lines + ["endsolid box"]) + "\n"


def disc_obj(radius: float, thickness: float, sides: int = 24) -> str:
    """A Wavefront OBJ prism (a disc) centred at the origin, axis z."""
    angles = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    lines = []
    for z in (-thickness / 2, thickness / 2):
        lines += [f"v {float(radius * np.cos(a))!r} {float(radius * np.sin(a))!r} {float(z)!r}"
                  for a in angles]
    lines.append(f"v 0 0 {float(-thickness / 2)!r}")
    lines.append(f"v 0 0 {float(thickness / 2)!r}")
    bottom, top = 2 * sides + 1, 2 * sides + 2
    for k in range(sides):
        a, b = k + 1, (k + 1) % sides + 1
        lines += [f"f {a} {b} {b + sides}", f"f {a} {b + sides} {a + sides}",
                  f"f {bottom} {b} {a}", f"f {top} {a + sides} {b + sides}"]
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class ForeignModel:
    """A written model: its files, the geometry it was built from, and the leg lengths at the
    reading limits (offset + range: the invariant an import must reproduce)."""

    urdf_text: str
    closures: dict
    files: dict[str, str]
    geometry: Geometry


def _home_legs(g: Geometry) -> tuple[np.ndarray, np.ndarray, np.ndarray, pin.SE3]:
    rot = rotation_matrices(g.home_pose[None, 3:])[0]
    tips = g.home_pose[:3] + g.platform_anchors @ rot.T
    vectors = tips - g.base_anchors
    return tips, np.linalg.norm(vectors, axis=1), vectors / np.linalg.norm(
        vectors, axis=1)[:, None], pin.SE3(rot, g.home_pose[:3].copy())


def leg_chain_model(g: Geometry | None = None) -> ForeignModel:
    """The ``leg_chain`` convention (module docstring), built from ``g`` (default: ours)."""
    g = reference_geometry() if g is None else g
    tips, lengths, units, world_from_platform = _home_legs(g)
    low, high = g.reading_range
    b = UrdfBuilder("hexapode_maison", "socle")
    b.mesh("socle", "package://hexa_description/meshes/socle.stl", "gris", (0.5, 0.5, 0.5, 1),
           at_world=np.array([0.0, 0.0, -0.02]))
    b.joint("socle_capot", "fixed", "socle", "capot",
            pin.SE3(_rotation(99), np.array([0.0, 0.0, -0.05])))
    b.mesh("capot", "package://hexa_description/meshes/capot.stl", "gris", (0.5, 0.5, 0.5, 1))
    for i in range(6):
        n = i + 1
        e1 = _perpendicular(units[i], 0.4 + 0.9 * i)
        e2 = np.cross(units[i], e1)
        a = g.base_anchors[i]
        b.joint(f"pied{n}_rot_a", "revolute", "socle", f"pied{n}_croisillon",
                pin.SE3(_rotation(10 + n), a), e1, limits=(-0.7, 0.7))
        b.joint(f"pied{n}_rot_b", "revolute", f"pied{n}_croisillon", f"pied{n}_corps",
                pin.SE3(_rotation(20 + n), a), e2, limits=(-0.7, 0.7))
        b.joint(f"pied{n}_verin", "prismatic", f"pied{n}_corps", f"pied{n}_tige",
                pin.SE3(_rotation(30 + n), a), units[i], q_home=lengths[i],
                limits=(g.leg_offsets[i] + low, g.leg_offsets[i] + high))
        b.mesh(f"pied{n}_corps", "meshes/verin.stl", "orange", (0.95, 0.45, 0.05, 1),
               at_world=a + 0.3 * lengths[i] * units[i], z_world=units[i])
        b.mesh(f"pied{n}_tige", "meshes/tige.stl", "argent", (0.8, 0.8, 0.82, 1),
               at_world=tips[i] - 0.25 * lengths[i] * units[i], z_world=units[i])
        if n == 1:
            axis_c = _unit(tips[0] - world_from_platform.translation)
            axis_a = _perpendicular(axis_c, 0.3)
            axis_b = _unit(np.cross(axis_c, axis_a) + 0.3 * axis_a)
            b.joint("pied1_rotule_1", "revolute", "pied1_tige", "pied1_rotule_a",
                    pin.SE3(_rotation(41), tips[0]), axis_a, limits=(-0.8, 0.8))
            b.joint("pied1_rotule_2", "revolute", "pied1_rotule_a", "pied1_rotule_b",
                    pin.SE3(_rotation(42), tips[0]), axis_b, limits=(-0.8, 0.8))
            b.joint("pied1_rotule_3", "revolute", "pied1_rotule_b", "plateau",
                    world_from_platform, axis_c, limits=(-0.8, 0.8))
            b.mesh("plateau", "meshes/plateau.obj", "bleu", (0.2, 0.4, 0.85, 1))
        else:
            b.joint(f"pied{n}_bout", "fixed", f"pied{n}_tige", f"pied{n}_rotule",
                    pin.SE3(_rotation(50 + n), tips[i]))
    for n in range(2, 7):
        b.joint(f"plateau_rotule_{n}", "fixed", "plateau", f"plateau_rotule_{n}",
                pin.SE3(_rotation(60 + n), tips[n - 1]))
    scale = g.length_scale_m
    radius = float(np.linalg.norm(g.platform_anchors[:, :2], axis=1).max())
    closures = {
        "closed_loop": [[f"pied{n}_rotule", f"plateau_rotule_{n}"] for n in range(2, 7)],
        "type": "3d",
        "name_mot": [f"pied{n}_verin" for n in range(1, 7)],
    }
    files = {
        "hexa_description/meshes/socle.stl": box_stl(np.array([0.6, 0.6, 0.02]) * scale),
        "hexa_description/meshes/capot.stl": box_stl(np.array([0.2, 0.2, 0.02]) * scale),
        "meshes/verin.stl": box_stl(np.array([0.025, 0.025, 0.25]) * scale),
        "meshes/tige.stl": box_stl(np.array([0.012, 0.012, 0.25]) * scale),
        "meshes/plateau.obj": disc_obj(radius + 0.05 * scale, 0.03 * scale),
    }
    return ForeignModel(b.text(), closures, files, g)


def cad_export_model(g: Geometry | None = None) -> ForeignModel:
    """The ``cad_export`` convention (module docstring), built from ``g`` (default: the
    telescope hexapod of ``tests/hexapods.py``)."""
    g = telescope() if g is None else g
    tips, lengths, units, world_from_platform = _home_legs(g)
    low, high = g.reading_range
    aligned = np.eye(3)  # every CAD joint frame parallel to the world at the zero position
    scale = g.length_scale_m
    b = UrdfBuilder("Hexapod_Assembly_v3", "world")
    b.joint("world_to_base", "fixed", "world", "base_link",
            pin.SE3(aligned, np.array([0.0, 0.0, -0.03 * scale])))
    b.mesh("base_link", "package://cad_hexapod/meshes/base_link.stl", "base_mat",
           (0.4, 0.4, 0.45, 1))
    base_half = float(np.linalg.norm(g.base_anchors[:, :2], axis=1).max()) + 0.1 * scale
    plate_half = float(np.linalg.norm(g.platform_anchors[:, :2], axis=1).max()) + 0.05 * scale
    files = {"cad_hexapod/meshes/base_link.stl": box_stl(np.array([base_half, base_half,
                                                                   0.02 * scale])),
             "cad_hexapod/meshes/top_plate.stl": box_stl(np.array([plate_half, plate_half,
                                                                   0.015 * scale])),
             "cad_hexapod/meshes/cylinder.stl": box_stl(np.array([0.02, 0.02, 0.45]) * scale)}
    closures = []
    joint = 0
    for i in range(6):
        n = i + 1
        e1 = _perpendicular(units[i], 1.1 * i)
        e2 = np.cross(units[i], e1)
        a = g.base_anchors[i]
        joint += 1
        b.joint(f"Revolute_{joint}", "revolute", "base_link", f"Cross_{n}",
                pin.SE3(aligned, a + 0.04 * scale * e1), e1, limits=(-0.6, 0.6))
        joint += 1
        b.joint(f"Revolute_{joint}", "revolute", f"Cross_{n}", f"Cylinder_{n}",
                pin.SE3(aligned, a - 0.03 * scale * e2), e2, limits=(-0.6, 0.6))
        b.mesh(f"Cylinder_{n}", "package://cad_hexapod/meshes/cylinder.stl", "body_mat",
               (0.9, 0.5, 0.1, 1), at_world=a + 0.45 * lengths[i] * units[i], z_world=units[i])
        reading = lengths[i] - g.leg_offsets[i]
        b.joint(f"Slider_{n}", "prismatic", f"Cylinder_{n}", f"Rod_{n}",
                pin.SE3(aligned, a + 0.2 * lengths[i] * units[i]), units[i],
                limits=(low - reading, high - reading))
        axis_c = _unit(tips[i] - world_from_platform.translation)
        axis_a = _perpendicular(axis_c, 0.5 + i)
        axis_b = _unit(np.cross(axis_c, axis_a) - 0.2 * axis_a)
        joint += 1
        b.joint(f"Revolute_{joint}", "revolute", f"Rod_{n}", f"Ball_{n}_a",
                pin.SE3(aligned, tips[i] + 0.02 * scale * axis_a), axis_a, limits=(-0.6, 0.6))
        joint += 1
        b.joint(f"Revolute_{joint}", "revolute", f"Ball_{n}_a", f"Ball_{n}_b",
                pin.SE3(aligned, tips[i] - 0.025 * scale * axis_b), axis_b, limits=(-0.6, 0.6))
        joint += 1
        part = "Top_Plate" if n == 1 else f"Top_Plate_{n}"
        # the ball's last axis runs through the platform centre; its origin is off the ball
        # centre (at the plate's centre for the main part, which carries the platform frame)
        origin = world_from_platform.translation if n == 1 else \
            tips[i] + 0.015 * scale * axis_c
        b.joint(f"Revolute_{joint}", "revolute", f"Ball_{n}_b", part,
                pin.SE3(world_from_platform.rotation, origin), axis_c, limits=(-0.6, 0.6))
        b.mesh(part, "package://cad_hexapod/meshes/top_plate.stl" if n == 1 else
               "package://cad_hexapod/meshes/plate_part.stl", "plate_mat", (0.2, 0.6, 0.3, 1),
               at_world=world_from_platform.translation if n == 1 else tips[i])
    for n in range(2, 7):
        frame = b.links[f"Top_Plate_{n}"]
        b.joint(f"Top_Plate_weld_{n}", "fixed", "Top_Plate", f"Top_Plate_closing_{n}", frame)
        closures.append([f"Top_Plate_{n}", f"Top_Plate_closing_{n}"])
    files["cad_hexapod/meshes/plate_part.stl"] = box_stl(np.array([0.04, 0.04, 0.01]) * scale)
    closures_file = {"closed_loop": closures, "type": ["6d"] * len(closures)}
    return ForeignModel(b.text(), closures_file, files, g)


MODELS = {"leg_chain": leg_chain_model, "cad_export": cad_export_model}


def write_model(model: ForeignModel, folder: Path, stem: str = "hexapod") -> Path:
    """Write the URDF, its closures file and meshes under ``folder``; return the URDF path."""
    folder.mkdir(parents=True, exist_ok=True)
    for relative, text in model.files.items():
        path = folder / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    urdf = folder / f"{stem}.urdf"
    urdf.write_text(model.urdf_text, encoding="utf-8")
    (folder / f"{stem}.closures.yaml").write_text(
        yaml.safe_dump(model.closures, sort_keys=False, default_flow_style=None),
        encoding="utf-8")
    return urdf


if __name__ == "__main__":
    for name, build in MODELS.items():
        print(write_model(build(), FOREIGN_DIR / name))
