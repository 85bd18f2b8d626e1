r"""Import a foreign hexapod URDF: identify the 42-parameter geometry from the model itself.

The model is assembled by :class:`~gough_pin.kinematics.model_import.closed_chain.ClosedChain` (the
package's own solver) from its zero configuration (prismatic joints moved inside their limits
if zero is not).  At that configuration, per leg (its chain found by
:func:`~gough_pin.kinematics.model_import.topology.analyse_topology`):

* a joint centre is where its rotation axes meet: for revolute axis lines
  :math:`(o_k, d_k)` (world), the least-squares point
  :math:`c = \arg\min_c \sum_k \lVert (I - d_k d_k^T)(c - o_k) \rVert^2`, its *gap* the largest
  distance from :math:`c` to an axis; a ball closure or spherical joint gives the point itself;
* base anchor :math:`a_i` = the base-side centre (root-link frame), platform anchor
  :math:`b_i = {}^{0}M_P^{-1} c_i` = the platform-side centre in the platform link's frame;
* the prismatic joint must run along the leg (the platform-side centre within the tolerance
  of its axis line through the base-side centre); with its coordinate :math:`q` and sign
  :math:`s = \pm 1` (+ when a larger :math:`q` lengthens the leg), the reading is
  :math:`L = s q`, the leg offset :math:`l_i = \lVert c_i - a_i \rVert - s q` and the reading
  range the joint's limits;
* the home pose is the platform link's pose at the assembled configuration.

Every value carries where it came from (:attr:`ImportedModel.provenance`), which
:func:`~gough_pin.kinematics.model_import.geometry_yaml.geometry_yaml_text` writes as YAML comments.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from gough_pin.errors import GeometryError, UnreachablePoseError, UrdfConventionError, shown
from gough_pin.io.xml_input import read_urdf_xml
from gough_pin.kinematics.geometry import Geometry
from gough_pin.kinematics.model_import.closed_chain import ClosedChain, frame_id
from gough_pin.kinematics.model_import.closures_file import ClosuresFile, read_closures
from gough_pin.kinematics.model_import.topology import (
    PRISMATIC_KINDS,
    Edge,
    Topology,
    analyse_topology,
)
from gough_pin.kinematics.native import native_call
from gough_pin.pose import FloatArray, euler_from_rotation, rotation_matrices

#: Largest accepted distance between a joint's axes (or a prismatic axis and the ball centre),
#: as a fraction of the mean leg length: 1 mm on a 1 m leg.  Nearly-meeting axes are accepted
#: and their gap reported.
AXIS_GAP_TOLERANCE = 1e-3
#: Scaled closure residual of an assembled configuration.
ASSEMBLY_TOLERANCE = 1e-12
#: Largest scaled closure gap at the zero configuration for it to count as meant-to-be
#: assembled (a CAD export), so that its gaps are reported as mismatches.
ZERO_CONFIGURATION_ASSEMBLED = 0.05
#: Cone half-angle written when the URDF gives no limit (ball closures) [deg].
UNLIMITED_CONE_DEG = 89.0


class ImportWarning(UserWarning):
    """Something in a foreign model was accepted but deserves a look (reported, not fatal)."""


@dataclass(frozen=True)
class JointCentre:
    """A leg's base-side or platform-side joint centre (world frame at assembly)."""

    point_world_m: FloatArray
    gap_m: float
    description: str


@dataclass(frozen=True)
class LegImport:
    """How one leg was read: its joints, centres, prismatic joint and reading sign."""

    leg: int
    base_centre: JointCentre
    platform_centre: JointCentre
    prismatic_joint: str
    prismatic_sign: float
    prismatic_gap_m: float
    length_at_assembly_m: float
    reading_at_assembly_m: float


@dataclass
class ImportedModel:
    """A foreign URDF read as a Gough platform: the geometry, the user's own Pinocchio model
    (for visuals) and how to pose it (:meth:`configuration`)."""

    geometry: Geometry
    urdf_path: Path
    closures: ClosuresFile
    model: pin.Model
    chain: ClosedChain
    topology: Topology
    legs: tuple[LegImport, ...]
    platform_frame: str
    q_assembled: FloatArray
    zero_configuration_gaps: tuple[tuple[float, float], ...]
    provenance: dict[str, str]
    warnings: tuple[str, ...]
    _last_q: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._last_q = self.q_assembled.copy()
        self._platform_frame_id = frame_id(self.model, self.platform_frame)
        joints = [self.model.getJointId(leg.prismatic_joint) for leg in self.legs]
        self._prismatic_q = np.array([self.model.joints[j].idx_q for j in joints])
        self._prismatic_v = np.array([self.model.joints[j].idx_v for j in joints])
        self._signs = np.array([leg.prismatic_sign for leg in self.legs])

    def __repr__(self) -> str:
        return (f"ImportedModel({self.urdf_path.name}, {self.model.njoints - 1} joints, "
                f"platform '{self.platform_frame}', {len(self.warnings)} warning(s))")

    def configuration(self, pose: FloatArray, readings_m: FloatArray) -> FloatArray:
        """The user's model's configuration with the platform at ``pose`` (base frame) and
        the legs at ``readings_m``: the closures re-solved with the prismatic joints held,
        from the previous configuration (so a path is followed continuously)."""
        rotation = rotation_matrices(np.asarray(pose, dtype=float)[None, 3:])[0]
        target = pin.SE3(rotation, np.asarray(pose[:3], dtype=float))
        q = self._last_q.copy()
        q[self._prismatic_q] = self._signs * np.asarray(readings_m, dtype=float)
        result = self.chain.assemble(q, locked_v=self._prismatic_v,
                                     targets={self._platform_frame_id: target},
                                     tolerance=1e-10)
        if not result.converged:
            raise UnreachablePoseError(
                f"{self.urdf_path.name}: the model cannot be assembled at pose "
                f"{np.round(pose, 6).tolist()} (residual {result.residual_norm:.2g})")
        self._last_q = result.q
        return result.q


# ---------------------------------------------------------------------- geometry helpers
def _axis_world(model: pin.Model, data: pin.Data, joint_id: int) -> tuple[FloatArray, FloatArray]:
    """(point, unit direction) of a 1-dof joint's axis in the world frame (after
    :func:`pinocchio.computeJointJacobians`): the joint's motion column, LOCAL_WORLD_ALIGNED."""
    column = pin.getJointJacobian(model, data, joint_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
                                  )[:, model.joints[joint_id].idx_v]
    kind_revolute = np.linalg.norm(column[3:]) > 0.5
    direction = column[3:] if kind_revolute else column[:3]
    return data.oMi[joint_id].translation.copy(), direction / np.linalg.norm(direction)


def meeting_point(points: FloatArray, directions: FloatArray) -> tuple[FloatArray, float]:
    """Least-squares point of lines ``points + t directions`` and the largest distance to them
    (:class:`UrdfConventionError` if they are (nearly) parallel)."""
    projectors = np.eye(3)[None] - directions[:, :, None] * directions[:, None, :]
    normal = projectors.sum(axis=0)
    eigenvalues = np.linalg.eigvalsh(normal)
    if eigenvalues[0] < 1e-6 * eigenvalues[-1]:
        raise UrdfConventionError("axes are parallel: they meet at no point")
    centre = np.linalg.solve(normal, np.einsum("kij,kj->i", projectors, points))
    gaps = np.linalg.norm(np.einsum("kij,kj->ki", projectors, centre[None] - points), axis=1)
    return centre, float(gaps.max())


def _model_scale(model: pin.Model, data: pin.Data) -> float:
    positions = np.array([data.oMi[j].translation for j in range(model.njoints)])
    size = float(np.ptp(positions, axis=0).max()) if len(positions) > 1 else 0.0
    return size if size > 0 else 1.0


def _start_configuration(model: pin.Model, prismatic_ids: list[int]) -> FloatArray:
    """Zero configuration, with prismatic joints whose zero is outside their limits moved to
    mid-range (a prismatic joint carrying the whole leg length is 0 at a zero-length leg)."""
    q = pin.neutral(model)
    for joint_id in prismatic_ids:
        iq = model.joints[joint_id].idx_q
        low, high = model.lowerPositionLimit[iq], model.upperPositionLimit[iq]
        if np.isfinite(low) and np.isfinite(high) and not low <= 0.0 <= high:
            q[iq] = 0.5 * (low + high)
    return q


# ---------------------------------------------------------------------- the import
def import_urdf(urdf_path: str | os.PathLike[str],
                closures_path: str | os.PathLike[str] | None = None,
                axis_tolerance: float = AXIS_GAP_TOLERANCE) -> ImportedModel:
    """Read a foreign hexapod URDF with its closures file (default ``<stem>.closures.yaml``
    beside it) and identify its geometry (module docstring).  Errors name the URDF element;
    accepted oddities (axes that nearly meet, an open weld at the zero configuration, joints
    outside the legs) are :class:`ImportWarning` and listed in :attr:`ImportedModel.warnings`."""
    urdf_path = Path(urdf_path)
    if not urdf_path.is_file():
        raise UrdfConventionError(f"URDF file {urdf_path} does not exist")
    urdf_xml, urdf_root = read_urdf_xml(urdf_path)  # no DOCTYPE, sane joints: before Pinocchio
    if closures_path is None:
        closures_path = urdf_path.with_name(urdf_path.stem + ".closures.yaml")
        if not closures_path.exists():
            raise UrdfConventionError(
                f"{urdf_path}: closures file {closures_path.name} is missing beside the URDF "
                "(closed_loop: [[frameA, frameB], ...], type: 3d|6d; see README, 'Bring your "
                "own model')")
    closures = read_closures(closures_path)
    source = str(urdf_path)
    try:
        model = native_call(pin.buildModelFromXML, urdf_xml)  # the checked text, not the path
    except (RuntimeError, ValueError) as exc:
        raise UrdfConventionError(f"{urdf_path}: Pinocchio cannot parse the URDF: "
                                  f"{' '.join(str(exc).split())[:300]}") from None
    for closure in closures.closures:
        for name in (closure.frame_a, closure.frame_b):
            if not model.existFrame(name):
                raise UrdfConventionError(
                    f"{source}: closure frame '{name}' is not a link or frame of the URDF")
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    chain_solver = ClosedChain(model, closures.closures, _model_scale(model, data))
    zero_gaps = tuple(chain_solver.closure_errors(pin.neutral(model)))
    all_prismatic = [j for j in range(1, model.njoints)
                     if model.joints[j].shortname() in PRISMATIC_KINDS]
    result = chain_solver.assemble(_start_configuration(model, all_prismatic),
                                   tolerance=ASSEMBLY_TOLERANCE)
    _check_assembled(chain_solver, closures, result, source)
    topology = analyse_topology(model, closures.closures, source, closures.platform_link)
    notes: list[str] = []
    if topology.ignored_joints:
        notes.append(f"joints outside every leg, held at zero: {list(topology.ignored_joints)}")
    prismatic_edges = []
    for chain in topology.legs:
        found = [e for e in chain if e.kind == "prismatic"]
        if len(found) != 1:
            names = [_edge_name(model, closures, e) for e in chain]
            raise UrdfConventionError(
                f"{source}: leg chain {names} has {len(found)} prismatic joints; a U-P-S leg "
                "has one")
        prismatic_edges.append(found[0])
    legs_order = _leg_order(model, closures, _joint_order(urdf_root), prismatic_edges)
    chains = [topology.legs[k] for k in legs_order]
    prismatic_edges = [prismatic_edges[k] for k in legs_order]
    result = _within_strokes(model, chain_solver, closures, result,
                             [e.index for e in prismatic_edges], source)
    q = result.q
    notes.extend(_zero_configuration_notes(model, chain_solver, closures, zero_gaps))
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    pin.computeJointJacobians(model, data, q)

    platform_frame = _platform_frame(model, topology, closures)
    world_from_platform = data.oMf[frame_id(model, platform_frame)]
    legs = tuple(
        _read_leg(model, data, closures, chain, leg, q, source)
        for leg, chain in enumerate(chains, start=1))
    mean_length = float(np.mean([leg.length_at_assembly_m for leg in legs]))
    for leg in legs:
        for what, gap in (("base-side joint", leg.base_centre.gap_m),
                          ("platform-side joint", leg.platform_centre.gap_m),
                          ("prismatic axis", leg.prismatic_gap_m)):
            if gap > axis_tolerance * mean_length:
                raise UrdfConventionError(
                    f"{source}: leg {leg.leg}'s {what} axes miss each other by {gap:.3g} m "
                    f"(tolerance {axis_tolerance:g} of the mean leg length, "
                    f"{axis_tolerance * mean_length:.3g} m); prismatic joint "
                    f"'{leg.prismatic_joint}', {leg.base_centre.description}, "
                    f"{leg.platform_centre.description}")
            if gap > 1e-9 * mean_length:
                notes.append(f"leg {leg.leg}: {what} gap {gap:.3g} m (accepted)")
    geometry, provenance = _geometry(model, closures, legs, world_from_platform, q,
                                     chains, source)
    for note in notes:
        warnings.warn(f"{urdf_path.name}: {note}", ImportWarning, stacklevel=2)
    return ImportedModel(
        geometry=geometry, urdf_path=urdf_path, closures=closures, model=model,
        chain=chain_solver, topology=topology, legs=legs, platform_frame=platform_frame,
        q_assembled=q, zero_configuration_gaps=zero_gaps, provenance=provenance,
        warnings=tuple(notes))


def _zero_configuration_notes(model: pin.Model, chain_solver: ClosedChain,
                              closures: ClosuresFile,
                              zero_gaps: tuple[tuple[float, float], ...]) -> list[str]:
    """Closures left open at the zero configuration, when that configuration is meant to be
    assembled (a CAD export: every joint within its limits and every gap small), as notes."""
    q0 = pin.neutral(model)
    within = np.all((q0 >= model.lowerPositionLimit) & (q0 <= model.upperPositionLimit))
    scale = chain_solver.length_scale_m
    largest = max(g[0] / scale + g[1] for g in zero_gaps)
    if not within or largest > ZERO_CONFIGURATION_ASSEMBLED:
        return []
    notes = []
    for k, ((gap_m, gap_rad), closure) in enumerate(zip(zero_gaps, closures.closures), start=1):
        if gap_m > 1e-9 * scale or gap_rad > 1e-9:
            notes.append(
                f"closure {k} [{closure.frame_a}, {closure.frame_b}] ({closure.kind}) is open by "
                f"{gap_m:.3g} m / {np.degrees(gap_rad):.3g} deg at the model's zero "
                "configuration (a mismatch in the CAD file?); the solver closed it by moving "
                "the joints, and the geometry is that of the closed mechanism")
    return notes


def _check_assembled(chain_solver: ClosedChain, closures: ClosuresFile, result: Any,
                     source: str, when: str = "") -> None:
    if result.converged:
        return
    errors = chain_solver.closure_errors(result.q)
    worst = int(np.argmax([e[0] / chain_solver.length_scale_m + e[1] for e in errors]))
    c = closures.closures[worst]
    raise UrdfConventionError(
        f"{source}: the closures cannot be assembled{when}: closure {worst + 1} [{c.frame_a}, "
        f"{c.frame_b}] stays {errors[worst][0]:.3g} m / {np.degrees(errors[worst][1]):.3g} deg "
        f"apart after {result.iterations} iterations of the closed-chain solver")


def _within_strokes(model: pin.Model, chain_solver: ClosedChain, closures: ClosuresFile,
                    result: Any, prismatic_ids: list[int], source: str) -> Any:
    """The assembly, or if a leg ended outside its limits (the free solve does not know
    them), the assembly with every leg held at mid-stroke (forward kinematics)."""
    iq = np.array([model.joints[j].idx_q for j in prismatic_ids])
    low, high = model.lowerPositionLimit[iq], model.upperPositionLimit[iq]
    if np.all((result.q[iq] >= low) & (result.q[iq] <= high)):
        return result
    q = result.q.copy()
    q[iq] = np.where(np.isfinite(low) & np.isfinite(high), 0.5 * (low + high), q[iq])
    held = chain_solver.assemble(q, locked_v=np.array([model.joints[j].idx_v
                                                       for j in prismatic_ids]),
                                 tolerance=ASSEMBLY_TOLERANCE)
    _check_assembled(chain_solver, closures, held, source, " with the legs at mid-stroke")
    return held


def _edge_name(model: pin.Model, closures: ClosuresFile, edge: Edge) -> str:
    if edge.kind == "ball-closure":
        c = closures.closures[edge.index]
        return f"ball [{c.frame_a}, {c.frame_b}]"
    return model.names[edge.index]


def _leg_order(model: pin.Model, closures: ClosuresFile, urdf_order: dict[str, int],
               prismatic_edges: list[Edge]) -> list[int]:
    """Legs numbered as ``name_mot`` lists their prismatic joints, else in the order the
    prismatic joints appear in the URDF file (``urdf_order``: joint name -> position)."""
    names = [model.names[e.index] for e in prismatic_edges]
    if closures.actuated_joints is None:
        return sorted(range(len(names)), key=lambda k: urdf_order.get(names[k], 0))
    wanted = list(closures.actuated_joints)
    if sorted(wanted) != sorted(names):
        raise UrdfConventionError(
            f"{closures.source}: 'name_mot' lists {shown(wanted)}, but the legs' prismatic "
            f"joints are {names}")
    return [names.index(name) for name in wanted]


def _joint_order(root: Any) -> dict[str, int]:
    """Joint name -> its position in the URDF file (its parsed ``root``; Pinocchio's joint ids
    follow its own tree walk, not the file)."""
    return {joint.get("name", ""): k for k, joint in enumerate(root.iter("joint"))}


def _platform_frame(model: pin.Model, topology: Topology, closures: ClosuresFile) -> str:
    if closures.platform_link is not None:
        return closures.platform_link
    # the link carried by the lowest joint of the platform body (its BODY frame)
    for joint_id in sorted(topology.platform_joints):
        for frame in model.frames:
            if frame.parentJoint == joint_id and frame.type == pin.FrameType.BODY:
                return frame.name
    raise UrdfConventionError("the platform body has no link frame")  # pragma: no cover


def _side_centre(model: pin.Model, data: pin.Data, closures: ClosuresFile,
                 edges: list[Edge], side: str, leg: int, source: str) -> JointCentre:
    points, directions, names = [], [], []
    ball: tuple[FloatArray, str] | None = None
    for edge in edges:
        if edge.kind == "revolute":
            point, direction = _axis_world(model, data, edge.index)
            points.append(point)
            directions.append(direction)
            names.append(model.names[edge.index])
        elif edge.kind == "ball-joint":
            ball = (data.oMi[edge.index].translation.copy(),
                    f"spherical joint '{model.names[edge.index]}'")
        elif edge.kind == "ball-closure":
            c = closures.closures[edge.index]
            pa = data.oMf[frame_id(model, c.frame_a)].translation
            pb = data.oMf[frame_id(model, c.frame_b)].translation
            ball = (0.5 * (pa + pb), f"ball closure [{c.frame_a}, {c.frame_b}]")
    if ball is None and len(points) < 2:
        raise UrdfConventionError(
            f"{source}: leg {leg}'s {side} joint has {len(points)} rotation axis "
            f"({names}): a universal joint needs two, a ball joint three or a 3d closure")
    if ball is not None:
        if not points:
            return JointCentre(ball[0], 0.0, ball[1])
        projectors = np.eye(3)[None] - np.array(directions)[:, :, None] * \
            np.array(directions)[:, None, :]
        gaps = np.linalg.norm(np.einsum("kij,kj->ki", projectors, ball[0][None] -
                                        np.array(points)), axis=1)
        return JointCentre(ball[0], float(gaps.max()), f"{ball[1]} with revolutes {names}")
    try:
        centre, gap = meeting_point(np.array(points), np.array(directions))
    except UrdfConventionError as exc:
        raise UrdfConventionError(f"{source}: leg {leg}'s {side} joint {names}: {exc}") from None
    kind = "universal joint" if len(points) == 2 else "ball joint"
    return JointCentre(centre, gap, f"{kind} of revolutes {names}")


def _read_leg(model: pin.Model, data: pin.Data, closures: ClosuresFile, chain: tuple[Edge, ...],
              leg: int, q: FloatArray, source: str) -> LegImport:
    split = next(k for k, e in enumerate(chain) if e.kind == "prismatic")
    prismatic = chain[split]
    base = _side_centre(model, data, closures, list(chain[:split]), "base-side", leg, source)
    top = _side_centre(model, data, closures, list(chain[split + 1:]), "platform-side", leg,
                       source)
    _, direction = _axis_world(model, data, prismatic.index)
    vector = top.point_world_m - base.point_world_m
    length = float(np.linalg.norm(vector))
    sign = float(np.sign(direction @ vector)) * (1.0 if prismatic.forward else -1.0)
    gap = float(np.linalg.norm(np.cross(vector, direction)))
    reading = sign * float(q[model.joints[prismatic.index].idx_q])
    return LegImport(leg=leg, base_centre=base, platform_centre=top,
                     prismatic_joint=model.names[prismatic.index], prismatic_sign=sign,
                     prismatic_gap_m=gap, length_at_assembly_m=length,
                     reading_at_assembly_m=reading)


def _cone_limit(model: pin.Model, q: FloatArray, joint_ids: list[int]) -> float | None:
    """Smallest angle any of ``joint_ids`` may still turn from ``q`` before a limit [deg]."""
    margins = []
    for joint_id in joint_ids:
        joint = model.joints[joint_id]
        if joint.nq != 1:
            continue
        iq = joint.idx_q
        low, high = model.lowerPositionLimit[iq], model.upperPositionLimit[iq]
        if np.isfinite(low) and np.isfinite(high) and high - low < 2 * np.pi:
            margins.append(min(q[iq] - low, high - q[iq]))
    return float(np.degrees(min(margins))) if margins else None


def _geometry(model: pin.Model, closures: ClosuresFile, legs: tuple[LegImport, ...],
              world_from_platform: pin.SE3, q: FloatArray, chains: list[tuple[Edge, ...]],
              source: str) -> tuple[Geometry, dict[str, str]]:
    overrides = closures.overrides
    provenance: dict[str, str] = {}
    platform_inverse = world_from_platform.inverse()
    base_anchors = np.array([leg.base_centre.point_world_m for leg in legs])
    platform_anchors = np.array([platform_inverse.act(leg.platform_centre.point_world_m)
                                 for leg in legs])
    leg_offsets = np.array([leg.length_at_assembly_m - leg.reading_at_assembly_m for leg in legs])
    ranges = []
    for leg in legs:
        iq = model.joints[model.getJointId(leg.prismatic_joint)].idx_q
        limits = leg.prismatic_sign * np.array([model.lowerPositionLimit[iq],
                                                model.upperPositionLimit[iq]])
        ranges.append(np.sort(limits))
    ranges_arr = np.array(ranges)
    if "reading_range" in overrides:
        reading_range = overrides["reading_range"]
        provenance["reading_range"] = "from the closures file"
    else:
        if not np.all(np.isfinite(ranges_arr)) or np.abs(ranges_arr).max() > 1e6:
            raise UrdfConventionError(
                f"{source}: prismatic joints have no finite limits; give 'reading_range' in the "
                "closures file")
        stroke = float(np.min(ranges_arr[:, 1] - ranges_arr[:, 0]))
        if np.ptp(ranges_arr, axis=0).max() > 1e-9 * stroke:
            table = {leg.prismatic_joint: r.tolist() for leg, r in zip(legs, ranges_arr)}
            raise UrdfConventionError(
                f"{source}: the prismatic joints' limits differ ({table}); gough_pin has one "
                "reading range for all legs: give 'reading_range' in the closures file")
        reading_range = ranges_arr[0].tolist()
        provenance["reading_range"] = "the prismatic joints' limits in the URDF (all six equal)"
    provenance["leg_offsets"] = "ball-to-universal centre distance minus the reading"
    base_revolutes = [e.index for chain in chains for e in chain[:_split(chain)]
                      if e.kind == "revolute"]
    top_revolutes = [e.index for chain in chains for e in chain[_split(chain) + 1:]
                     if e.kind == "revolute"]
    cones = {}
    for side, joint_ids, edges in (("base", base_revolutes, [c[:_split(c)] for c in chains]),
                                   ("platform", top_revolutes,
                                    [c[_split(c) + 1:] for c in chains])):
        has_ball = any(e.kind != "revolute" for chain in edges for e in chain)
        limit = None if has_ball else _cone_limit(model, q, joint_ids)
        if limit is None or limit <= 0:
            cones[side] = UNLIMITED_CONE_DEG
            provenance[f"cone_{side}"] = (f"{side} joints have no usable limits in the URDF: "
                                          f"{UNLIMITED_CONE_DEG:g} deg placeholder, set the "
                                          "real cone")
        else:
            cones[side] = min(limit, UNLIMITED_CONE_DEG)
            provenance[f"cone_{side}"] = (f"smallest margin of the {side} revolutes' limits "
                                          "at home")
    joint_limits = overrides.get("joint_limits_deg", cones)
    if "joint_limits_deg" in overrides:
        provenance["cone_base"] = provenance["cone_platform"] = "from the closures file"
    rotation = world_from_platform.rotation
    home = np.concatenate([world_from_platform.translation, euler_from_rotation(rotation[None])[0]])
    provenance["home_pose"] = "the platform link's pose at the assembled configuration"
    if "home_pose" in overrides:
        home = overrides["home_pose"]
        provenance["home_pose"] = "from the closures file"
    provenance["leg_diameter"] = "not in the URDF: legs are not checked for interference"
    diameter = overrides.get("leg_diameter", 0.0)
    if "leg_diameter" in overrides:
        provenance["leg_diameter"] = "from the closures file"
    data = {
        "base_anchors": base_anchors, "platform_anchors": platform_anchors,
        "leg_offsets": leg_offsets, "reading_range": reading_range,
        "joint_limits_deg": joint_limits, "home_pose": home, "leg_diameter": diameter,
        **{k: v for k, v in overrides.items()
           if k not in ("reading_range", "joint_limits_deg", "home_pose", "leg_diameter")},
    }
    try:
        geometry = Geometry.from_dict(data, source=f"geometry imported from {source}")
    except GeometryError as exc:
        raise UrdfConventionError(str(exc)) from None
    return geometry, provenance


def _split(chain: tuple[Edge, ...]) -> int:
    return next(k for k, e in enumerate(chain) if e.kind == "prismatic")

