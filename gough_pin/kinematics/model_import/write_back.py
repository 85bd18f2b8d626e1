r"""Write a calibrated geometry back into the user's own URDF (names, meshes, inertias kept).

A calibration of an imported model (:func:`~gough_pin.kinematics.model_import.import_urdf`) gives
new base anchors :math:`a'_i` (root-link frame), platform anchors :math:`b'_i` (platform-link frame)
and leg offsets :math:`l'_i`.  :func:`user_urdf_text` edits the user's URDF (read through
:func:`~gough_pin.io.xml_input.read_urdf_xml`, edited as an ``xml.etree`` tree) so that its closed
chain, assembled by the importer's own solver, has exactly that geometry.  Only joint
``<origin>`` elements change, plus, where the URDF leaves no other way, the ``<axis>`` of a
revolute whose child link is the platform link (below).

The edit works at the configuration :math:`q` the importer assembled.  The platform link
goes where the calibrated geometry's forward kinematics puts it at that configuration's
readings (:math:`{}^0M'_P`, so :math:`c'_i = {}^0M'_P\, b'_i`; it stays at
:math:`{}^0M_P` if that fails), so the prismatic coordinates keep their values (a CAD export
stays assembled at its zero configuration) up to round-off.  Per leg, with
:math:`u_i = (c_i - a_i)/\lVert c_i - a_i\rVert`, :math:`u'_i` likewise, and :math:`R_i` the
smallest rotation taking :math:`u_i` to :math:`u'_i`, every URDF link is given a new world
placement :math:`X\,{}^0M_{link}`:

* links of the leg between the base and the prismatic joint (and their fixed children):
  :math:`G_i(x) = a'_i + R_i (x - a_i)`, so the universal joint's axes meet at :math:`a'_i`;
* the prismatic joint's child: its frame :math:`G_i`-moved, at the new coordinate
  :math:`q'_i = s_i (\lVert c'_i - a'_i\rVert - l'_i)` (``s_i`` the importer's reading sign), so
  the reading range (the joint limits) is kept and the leg offset is :math:`l'_i`;
* links after it up to the platform, and the frames of the leg's closures (ball and weld,
  both sides): :math:`K_i(x) = c'_i + R_i (x - c_i)`, so the ball's axes meet (or its
  closure frames coincide) at :math:`c'_i`;
* the platform link and what is fixed to it: :math:`{}^0M'_P ({}^0M_P)^{-1}`;
* everything else (the root and what is fixed to it, joints outside the legs): unchanged.

Each joint's origin is then :math:`{}^{parent}M_{joint} = ({}^0M'_{parent})^{-1}\,
{}^0M'_{child}\, M(q')^{-1}` (:math:`M` the joint's own motion), rewritten only where it
changed.  A revolute whose child is the platform link (a ball made of revolutes, the last one
carrying the platform) has its axis through the platform link's origin; that line must pass
through :math:`b'_i`, so its ``<axis>`` becomes :math:`\pm b'_i/\lVert b'_i\rVert` in the
platform link's frame (the only way the platform frame, in which the :math:`b'_i` are given,
can stay the user's).  Revolute coordinates are kept, so the cone margins barely move.

Legs whose chain runs against the URDF tree (a joint's child on the base side) are refused
with a message naming the joint.  Mesh file names are written as they are: relative ones
resolve when the written URDF sits in the user's URDF folder.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import numpy as np
import pinocchio as pin

from gough_pin.errors import UrdfConventionError
from gough_pin.io.fileio import write_text_atomic
from gough_pin.io.xml_input import read_urdf_xml
from gough_pin.kinematics.geometry import Geometry
from gough_pin.kinematics.model_import.closed_chain import frame_id
from gough_pin.kinematics.model_import.importer import ImportedModel
from gough_pin.pose import FloatArray, euler_from_rotation, rotation_matrices


def _numbers(text: str | None, default: str) -> FloatArray:
    return np.array([float(v) for v in (text or default).split()], dtype=float)


def _smallest_rotation(u: FloatArray, v: FloatArray) -> FloatArray:
    """Rotation matrix taking unit vector ``u`` to unit vector ``v`` about ``u x v``."""
    axis = np.cross(u, v)
    sine, cosine = np.linalg.norm(axis), float(u @ v)
    if sine < 1e-15:
        return np.eye(3)
    return pin.exp3(axis / sine * np.arctan2(sine, cosine))


class _Urdf:
    """The URDF tree's joints by name and the links' parent joints."""

    def __init__(self, root: ElementTree.Element) -> None:
        self.joints = {j.get("name", ""): j for j in root.iter("joint")}
        self.parent_joint = {j.find("child").get("link"): name  # type: ignore[union-attr]
                             for name, j in self.joints.items()}
        self.links = [link.get("name", "") for link in root.iter("link")]

    def parent(self, joint: str) -> str:
        return self.joints[joint].find("parent").get("link")  # type: ignore[union-attr]

    def child(self, joint: str) -> str:
        return self.joints[joint].find("child").get("link")  # type: ignore[union-attr]

    def kind(self, joint: str) -> str:
        return self.joints[joint].get("type", "")

    def axis(self, joint: str) -> FloatArray:
        element = self.joints[joint].find("axis")
        axis = _numbers(None if element is None else element.get("xyz"), "1 0 0")
        return axis / np.linalg.norm(axis)


def _motion(kind: str, axis: FloatArray, q: float) -> pin.SE3:
    if kind in ("revolute", "continuous"):
        return pin.SE3(pin.exp3(axis * q), np.zeros(3))
    if kind == "prismatic":
        return pin.SE3(np.eye(3), axis * q)
    return pin.SE3.Identity()


def _coordinate(imported: ImportedModel, name: str, q: FloatArray) -> float:
    model = imported.model
    if not model.existJointName(name):
        return 0.0
    joint = model.joints[model.getJointId(name)]
    if joint.nq == 2:  # continuous: (cos, sin)
        return float(np.arctan2(q[joint.idx_q + 1], q[joint.idx_q]))
    return float(q[joint.idx_q]) if joint.nq == 1 else 0.0


def _link_of(urdf: _Urdf, name: str) -> str:
    """The URDF link a closure frame names (a link, or a fixed joint: its child link)."""
    if name in urdf.links:
        return name
    if name in urdf.joints:
        return urdf.child(name)
    raise UrdfConventionError(f"closure frame '{name}' is neither a link nor a joint of the "
                              "URDF: cannot write the calibration back")


def user_urdf_text(imported: ImportedModel, geometry: Geometry) -> str:
    """The user's URDF text with joint origins (and the platform revolute's axis) edited so
    that its imported geometry is ``geometry`` (module docstring)."""
    source = f"URDF file {imported.urdf_path}"
    _, root = read_urdf_xml(imported.urdf_path)
    urdf = _Urdf(root)
    model, q = imported.model, imported.q_assembled
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    old = {link: data.oMf[frame_id(model, link)].copy() for link in urdf.links}
    platform_old = data.oMf[frame_id(model, imported.platform_frame)].copy()
    world_from_platform = _platform_placement(imported, geometry, platform_old)
    platform_move = world_from_platform * platform_old.inverse()
    platform_group = _fixed_group(urdf, imported.platform_frame)

    explicit: dict[str, pin.SE3] = {}
    new_q: dict[str, float] = {}
    new_axis: dict[str, FloatArray] = {}
    chains = {model.names[e.index]: chain for chain in imported.topology.legs
              for e in chain if e.kind == "prismatic"}
    for i, leg in enumerate(imported.legs):
        a, c = leg.base_centre.point_world_m, leg.platform_centre.point_world_m
        a_new = geometry.base_anchors[i]
        b_new = geometry.platform_anchors[i]
        c_new = world_from_platform.act(b_new)
        rotation = _smallest_rotation((c - a) / np.linalg.norm(c - a),
                                      (c_new - a_new) / np.linalg.norm(c_new - a_new))
        base_move = pin.SE3(rotation, a_new - rotation @ a)
        tip_move = pin.SE3(rotation, c_new - rotation @ c)
        chain = chains[leg.prismatic_joint]
        split = next(k for k, e in enumerate(chain) if e.kind == "prismatic")
        for k, edge in enumerate(chain):
            if edge.kind == "ball-closure":
                closure = imported.closures.closures[edge.index]
                for name in (closure.frame_a, closure.frame_b):
                    explicit[_link_of(urdf, name)] = tip_move
                continue
            name = model.names[edge.index]
            if not edge.forward:
                raise UrdfConventionError(
                    f"{source}: leg {leg.leg}'s joint '{name}' has its child on the base side; "
                    "writing a calibration back supports legs that run from the base to the "
                    "platform along the URDF tree")
            child = urdf.child(name)
            if k < split:
                explicit[child] = base_move
            elif k == split:
                q_old = _coordinate(imported, name, q)
                length = float(np.linalg.norm(c_new - a_new))
                q_new = leg.prismatic_sign * (length - geometry.leg_offsets[i])
                new_q[name] = q_new
                frame = old[child] * _motion("prismatic", urdf.axis(name), q_old).inverse()
                explicit[child] = base_move * frame * _motion(
                    "prismatic", urdf.axis(name), q_new) * old[child].inverse()
            elif child in platform_group:
                if urdf.kind(name) not in ("revolute", "continuous"):
                    raise UrdfConventionError(
                        f"{source}: leg {leg.leg}'s joint '{name}' ({urdf.kind(name)}) carries "
                        "the platform link: only a revolute there can be re-aimed")
                target = (platform_move * old[child]).actInv(c_new)
                axis_old = old[child].rotation.T @ (
                    old[child].rotation @ urdf.axis(name))  # same axis, child frame
                direction = target / np.linalg.norm(target)
                new_axis[name] = direction if direction @ axis_old >= 0 else -direction
            else:
                explicit[child] = tip_move
    # weld / ball partners of moved frames outside the chains (a platform part's weld)
    for closure in imported.closures.closures:
        link_a, link_b = _link_of(urdf, closure.frame_a), _link_of(urdf, closure.frame_b)
        if link_a in explicit and link_b not in explicit:
            explicit[link_b] = explicit[link_a]
        elif link_b in explicit and link_a not in explicit:
            explicit[link_a] = explicit[link_b]
    for link in platform_group:  # the platform moves rigidly; its leg frames as their leg
        explicit.setdefault(link, platform_move)
    moves = _propagate(urdf, explicit, pin.SE3.Identity())
    new = {link: moves[link] * old[link] for link in urdf.links}
    for name, joint in urdf.joints.items():
        kind, axis = urdf.kind(name), urdf.axis(name)
        parent, child = urdf.parent(name), urdf.child(name)
        q_old = _coordinate(imported, name, q)
        q_new = new_q.get(name, q_old)
        unchanged = (moves[parent] is moves[child] and name not in new_q
                     and name not in new_axis)
        if unchanged:
            continue
        if name in new_axis:
            axis = new_axis[name]
            element = joint.find("axis")
            if element is None:
                element = ElementTree.SubElement(joint, "axis")
            element.set("xyz", _text(axis))
        origin = new[parent].inverse() * new[child] * _motion(kind, axis, q_new).inverse()
        element = joint.find("origin")
        if element is None:
            element = ElementTree.SubElement(joint, "origin")
        element.set("xyz", _text(origin.translation))
        element.set("rpy", _text(pin.rpy.matrixToRpy(origin.rotation)))
    text = ElementTree.tostring(root, encoding="unicode")
    return '<?xml version="1.0"?>\n' + text + ("\n" if not text.endswith("\n") else "")


def _platform_placement(imported: ImportedModel, geometry: Geometry,
                        platform_old: pin.SE3) -> pin.SE3:
    """The platform link's placement where the calibrated ``geometry`` puts it at the
    assembly's readings (forward kinematics from the old placement), so every prismatic
    coordinate keeps its value (a CAD export stays assembled at its zero configuration)."""
    from gough_pin.errors import GoughPinError
    from gough_pin.kinematics.platform import Platform

    readings = np.array([leg.reading_at_assembly_m for leg in imported.legs])
    guess = np.concatenate([platform_old.translation,
                            euler_from_rotation(platform_old.rotation[None])[0]])
    try:
        pose = Platform.from_geometry(geometry).forward_kinematics(readings, guess=guess)
    except GoughPinError:
        return platform_old  # the platform stays; the prismatic coordinates move instead
    return pin.SE3(rotation_matrices(pose[None, 3:])[0], np.asarray(pose[:3], dtype=float))


def _text(values: FloatArray) -> str:
    return " ".join(repr(float(v)) for v in values)


def _fixed_group(urdf: _Urdf, link: str) -> set[str]:
    """``link`` and every link joined to it by fixed joints (either way)."""
    group, frontier = {link}, [link]
    while frontier:
        current = frontier.pop()
        for name in urdf.joints:
            if urdf.kind(name) != "fixed":
                continue
            for here, there in ((urdf.parent(name), urdf.child(name)),
                                (urdf.child(name), urdf.parent(name))):
                if here == current and there not in group:
                    group.add(there)
                    frontier.append(there)
    return group


def _propagate(urdf: _Urdf, explicit: dict[str, pin.SE3],
               identity: pin.SE3) -> dict[str, pin.SE3]:
    """Every link's world move: its own (``explicit``), else its parent link's."""
    moves: dict[str, pin.SE3] = {}

    def move(link: str, depth: int = 0) -> pin.SE3:
        if link in moves:
            return moves[link]
        if link in explicit:
            result = explicit[link]
        elif link in urdf.parent_joint and depth < len(urdf.links):
            result = move(urdf.parent(urdf.parent_joint[link]), depth + 1)
        else:
            result = identity
        moves[link] = result
        return result

    for link in urdf.links:
        move(link)
    return moves


def write_user_model(imported: ImportedModel, geometry: Geometry,
                     urdf_path: str | os.PathLike[str],
                     closures_path: str | os.PathLike[str]) -> tuple[Path, Path]:
    """Write the user's URDF with the calibrated ``geometry`` (:func:`user_urdf_text`) and its
    closures file (the user's, as written: every key kept), atomically (inside the caller's
    :func:`~gough_pin.io.fileio.output_group` when there is one)."""
    text = user_urdf_text(imported, geometry)
    closures_source = Path(imported.closures.source.removeprefix("closures file "))
    closures_text = closures_source.read_text(encoding="utf-8")
    return (write_text_atomic(urdf_path, text), write_text_atomic(closures_path, closures_text))
