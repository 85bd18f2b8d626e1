"""Geometry <-> URDF and its loop-closure side file.

The URDF convention of gough_pin (``gough-pin urdf`` writes it, :func:`read_urdf` checks it):

* link ``base`` is the root (the base frame); a ``floating`` joint ``platform_joint`` carries
  link ``platform`` (the platform frame);
* fixed joints put links ``platform_anchor_<i>`` at :math:`b_i` on the platform (i = 1..6);
* leg ``i`` is a universal joint at :math:`a_i`: revolute ``leg<i>_u1`` (axis x, its origin at
  :math:`a_i`, rotated so that its z axis is the leg's home direction) then revolute
  ``leg<i>_u2`` (axis y), then prismatic ``leg<i>_prismatic`` (axis z) whose position is the
  sensor reading :math:`L_i`, then a fixed joint to link ``leg<i>_tip`` at :math:`z = l_i`;
* the six ball joints are loop closures, listed in the side file ``<stem>.closures.yaml``
  beside the URDF as frame pairs (``closed_loop: [[leg1_tip, platform_anchor_1], ...]``,
  ``type: 3d``).  The side file also holds what a URDF cannot: the reading range, joint cone
  limits, home pose and leg diameter.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import yaml

from gough_pin.errors import UrdfConventionError, shown
from gough_pin.io.fileio import (
    YamlRefusedError,
    load_yaml_text,
    side_output,
    write_text_atomic,
    yaml_problem,
)
from gough_pin.io.xml_input import read_urdf_xml
from gough_pin.kinematics.geometry import N_LEGS, OPTIONAL_KEYS, Geometry
from gough_pin.kinematics.native import native_call
from gough_pin.pose import FloatArray

PLATFORM_JOINT = "platform_joint"
SIDE_FILE_SUFFIX = ".closures.yaml"


def follows_own_convention(urdf_path: str | os.PathLike[str]) -> bool:
    """Whether a URDF is written in gough_pin's convention (``platform_joint`` and the legs'
    ``leg<i>_u1/u2/prismatic`` joints), so :func:`read_urdf` applies; any other URDF is
    imported (:mod:`gough_pin.kinematics.model_import`)."""
    try:  # a file without the joint's name (nor a character reference) cannot be ours: no
        # safe parse needed, the importer parses it anyway (the parse was a third of loading)
        raw = Path(urdf_path).read_bytes()
        if PLATFORM_JOINT.encode() not in raw and b"&#" not in raw:
            return False
    except OSError:
        return False  # read_urdf / the importer report the file itself
    try:
        _, root = read_urdf_xml(urdf_path)
    except (UrdfConventionError, OSError):
        return False  # read_urdf / the importer report the file itself
    names = {joint.get("name") for joint in root.iter("joint")}
    wanted = {PLATFORM_JOINT} | {name for leg in range(1, N_LEGS + 1)
                                 for name in leg_joint_names(leg)}
    return wanted <= names


def side_file_path(urdf_path: str | os.PathLike[str]) -> Path:
    """The loop-closure side file next to a URDF: ``gough.urdf`` -> ``gough.closures.yaml``."""
    path = Path(urdf_path)
    return path.with_name(path.stem + SIDE_FILE_SUFFIX)


def leg_joint_names(leg: int) -> tuple[str, str, str]:
    """Names of leg ``leg``'s (1-based) two revolute joints and prismatic joint."""
    return (f"leg{leg}_u1", f"leg{leg}_u2", f"leg{leg}_prismatic")


def tip_frame_name(leg: int) -> str:
    """Frame at the tip of leg ``leg`` (1-based): the ball-joint centre on the leg side."""
    return f"leg{leg}_tip"


def anchor_frame_name(leg: int) -> str:
    """Frame of platform anchor ``leg`` (1-based): the ball-joint centre on the platform side."""
    return f"platform_anchor_{leg}"


def _frame_to_z(axis: FloatArray) -> FloatArray:
    """A rotation whose z column is the unit vector ``axis`` (x column in the base xz-plane)."""
    z_axis = axis / np.linalg.norm(axis)
    helper = np.array([0.0, 1.0, 0.0]) if abs(z_axis[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x_axis = np.cross(helper, z_axis)
    x_axis /= np.linalg.norm(x_axis)
    return np.stack([x_axis, np.cross(z_axis, x_axis), z_axis], axis=1)


def _f(value: float) -> str:
    return repr(float(value))


def _vec(values: FloatArray) -> str:
    return " ".join(_f(v) for v in values)


def _cylinder_visual(name: str, length: float, radius: float, z0: float, material: str) -> str:
    return (
        f'    <visual name="{name}">\n'
        f'      <origin xyz="0 0 {_f(z0 + length / 2)}" rpy="0 0 0"/>\n'
        f'      <geometry><cylinder radius="{_f(radius)}" length="{_f(length)}"/></geometry>\n'
        f'      <material name="{material}"/>\n'
        "    </visual>\n"
    )


_REVOLUTE_LIMIT = (
    '    <limit lower="-1.5707963267948966" upper="1.5707963267948966" '
    'effort="0" velocity="0"/>\n'
)
_INERTIAL = (
    "    <inertial><mass value=\"0.1\"/>"
    '<inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>\n'
)

MATERIALS = {
    "base_grey": (0.45, 0.45, 0.5, 1.0),
    "platform_blue": (0.2, 0.4, 0.85, 1.0),
    "leg_orange": (0.95, 0.45, 0.05, 1.0),
    "piston_silver": (0.8, 0.8, 0.82, 1.0),
}


def urdf_text(geometry: Geometry, robot_name: str = "gough_platform") -> str:
    """The URDF of ``geometry`` following the module's convention (floats at full precision)."""
    base_axes, _ = geometry.neutral_axes()
    low, high = geometry.reading_range
    # visual sizes are fractions of the platform's own length scale (a 1 mm stage and a 10 m
    # simulator look alike), and each disc lies in its anchors' plane, wherever the frame is
    scale = geometry.length_scale_m
    radius = geometry.leg_diameter / 2 if geometry.leg_diameter > 0 else 0.015 * scale
    base_radius = float(np.linalg.norm(geometry.base_anchors[:, :2], axis=1).max()) + 0.07 * scale
    platform_radius = float(np.linalg.norm(geometry.platform_anchors[:, :2], axis=1).max()) + \
        0.06 * scale
    base_thickness, platform_thickness = 0.03 * scale, 0.022 * scale
    base_top = float(geometry.base_anchors[:, 2].min())
    platform_middle = float(geometry.platform_anchors[:, 2].mean())
    parts = [f'<?xml version="1.0"?>\n<robot name="{robot_name}">\n']
    for name, rgba in MATERIALS.items():
        color = _vec(np.array(rgba))
        parts.append(f'  <material name="{name}"><color rgba="{color}"/></material>\n')
    parts.append('  <link name="base">\n')
    parts.append(_cylinder_visual("base_disc", base_thickness, base_radius,
                                  base_top - base_thickness, "base_grey"))
    parts.append("  </link>\n")
    parts.append(
        f'  <joint name="{PLATFORM_JOINT}" type="floating">\n'
        '    <parent link="base"/><child link="platform"/>\n'
        "  </joint>\n"
    )
    parts.append('  <link name="platform">\n' + _INERTIAL)
    parts.append(_cylinder_visual("platform_disc", platform_thickness, platform_radius,
                                  platform_middle - platform_thickness / 2, "platform_blue"))
    parts.append("  </link>\n")
    for leg in range(1, N_LEGS + 1):
        anchor = geometry.platform_anchors[leg - 1]
        parts.append(
            f'  <joint name="{anchor_frame_name(leg)}_joint" type="fixed">\n'
            f'    <origin xyz="{_vec(anchor)}" rpy="0 0 0"/>\n'
            f'    <parent link="platform"/><child link="{anchor_frame_name(leg)}"/>\n'
            "  </joint>\n"
            f'  <link name="{anchor_frame_name(leg)}"/>\n'
        )
    for leg in range(1, N_LEGS + 1):
        u1, u2, prismatic = leg_joint_names(leg)
        offset = float(geometry.leg_offsets[leg - 1])
        rpy = pin.rpy.matrixToRpy(_frame_to_z(base_axes[leg - 1]))
        cylinder_length = 0.7 * (offset + low)
        piston_length = offset + high - cylinder_length + 0.03 * scale
        parts.append(
            f'  <joint name="{u1}" type="revolute">\n'
            f'    <origin xyz="{_vec(geometry.base_anchors[leg - 1])}" rpy="{_vec(rpy)}"/>\n'
            f'    <parent link="base"/><child link="leg{leg}_cardan"/>\n'
            '    <axis xyz="1 0 0"/>\n'
            + _REVOLUTE_LIMIT +
            "  </joint>\n"
            f'  <link name="leg{leg}_cardan">\n{_INERTIAL}  </link>\n'
            f'  <joint name="{u2}" type="revolute">\n'
            '    <origin xyz="0 0 0" rpy="0 0 0"/>\n'
            f'    <parent link="leg{leg}_cardan"/><child link="leg{leg}_cylinder"/>\n'
            '    <axis xyz="0 1 0"/>\n'
            + _REVOLUTE_LIMIT +
            "  </joint>\n"
            f'  <link name="leg{leg}_cylinder">\n{_INERTIAL}'
            + _cylinder_visual(
                f"leg{leg}_cylinder_visual", cylinder_length, radius, 0.0, "leg_orange"
            )
            + "  </link>\n"
            f'  <joint name="{prismatic}" type="prismatic">\n'
            '    <origin xyz="0 0 0" rpy="0 0 0"/>\n'
            f'    <parent link="leg{leg}_cylinder"/><child link="leg{leg}_piston"/>\n'
            '    <axis xyz="0 0 1"/>\n'
            f'    <limit lower="{_f(low)}" upper="{_f(high)}" effort="0" velocity="0"/>\n'
            "  </joint>\n"
            f'  <link name="leg{leg}_piston">\n{_INERTIAL}'
            + _cylinder_visual(
                f"leg{leg}_piston_visual", piston_length, 0.6 * radius, offset - piston_length,
                "piston_silver",
            )
            + "  </link>\n"
            f'  <joint name="{tip_frame_name(leg)}_joint" type="fixed">\n'
            f'    <origin xyz="0 0 {_f(offset)}" rpy="0 0 0"/>\n'
            f'    <parent link="leg{leg}_piston"/><child link="{tip_frame_name(leg)}"/>\n'
            "  </joint>\n"
            f'  <link name="{tip_frame_name(leg)}"/>\n'
        )
    parts.append("</robot>\n")
    return "".join(parts)


def side_file_dict(geometry: Geometry) -> dict[str, Any]:
    """The loop-closure side file's mapping: closures plus what a URDF cannot hold."""
    data = geometry.to_dict()
    return {
        "closed_loop": [[tip_frame_name(leg), anchor_frame_name(leg)] for leg in range(1, 7)],
        "type": "3d",
        "reading_range": data["reading_range"],
        "joint_limits_deg": data["joint_limits_deg"],
        "home_pose": data["home_pose"],
        "leg_diameter": data["leg_diameter"],
        **geometry.optional_dict(),
    }


def write_urdf(geometry: Geometry, urdf_path: str | os.PathLike[str]) -> tuple[Path, Path]:
    """Write the URDF and its side file (both atomically); return their paths."""
    urdf_path = Path(urdf_path)
    side = side_output(urdf_path, side_file_path(urdf_path))  # /dev/null: both into it
    header = "# gough_pin loop closures and limits for " + urdf_path.name + " (SI; cones in deg)\n"
    write_text_atomic(side, header + yaml.safe_dump(side_file_dict(geometry), sort_keys=False,
                                                    default_flow_style=None))
    write_text_atomic(urdf_path, urdf_text(geometry, robot_name=urdf_path.stem))
    return urdf_path, side


@dataclass(frozen=True)
class UrdfModel:
    """A URDF read into Pinocchio under the gough_pin convention."""

    model: pin.Model
    geometry: Geometry
    urdf_path: Path
    #: Joint ids of each leg's (u1, u2, prismatic), legs 1..6.
    leg_joint_ids: tuple[tuple[int, int, int], ...]
    platform_joint_id: int
    #: Frame ids of (leg tip, platform anchor) per closure.
    closure_frame_ids: tuple[tuple[int, int], ...]


def _load_side_file(urdf_path: Path) -> dict[str, Any]:
    side = side_file_path(urdf_path)
    if not side.exists():
        raise UrdfConventionError(
            f"{urdf_path}: loop-closure side file {side.name} is missing beside the URDF "
            "(write both with `gough-pin urdf`)"
        )
    try:
        data = load_yaml_text(side.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise UrdfConventionError(f"side file {side} is not valid YAML: {yaml_problem(exc)}"
                                  ) from None
    except YamlRefusedError as exc:
        raise UrdfConventionError(f"side file {side}: {exc}") from None
    if not isinstance(data, dict) or "closed_loop" not in data:
        raise UrdfConventionError(f"side file {side}: missing key 'closed_loop'")
    if data.get("type", "3d") != "3d":
        raise UrdfConventionError(
            f"side file {side}: closure type {shown(data.get('type'))} unsupported (ball joints: "
            "'3d')"
        )
    loops = data["closed_loop"]
    if not isinstance(loops, list) or len(loops) != N_LEGS or not all(
        isinstance(pair, list) and len(pair) == 2 for pair in loops
    ):
        raise UrdfConventionError(
            f"side file {side}: 'closed_loop' must list 6 frame pairs [leg tip, platform anchor]"
        )
    return data


def _joint(model: pin.Model, name: str, urdf_path: Path, shortname: str) -> int:
    if not model.existJointName(name):
        raise UrdfConventionError(f"{urdf_path}: joint '{name}' is missing")
    joint_id = model.getJointId(name)
    kind = model.joints[joint_id].shortname()
    if kind != shortname:
        raise UrdfConventionError(
            f"{urdf_path}: joint '{name}' has type {kind}, expected {shortname}"
        )
    return joint_id


def _frame(model: pin.Model, name: str, source: Path) -> int:
    if not model.existFrame(name):
        raise UrdfConventionError(f"{source}: closure frame '{name}' is missing from the URDF")
    return model.getFrameId(name)


def read_urdf(urdf_path: str | os.PathLike[str]) -> UrdfModel:
    """Load a URDF and its side file into Pinocchio, check the convention, read back the
    42 parameters (:class:`UrdfConventionError` names the offending element)."""
    urdf_path = Path(urdf_path)
    if not urdf_path.exists():
        raise UrdfConventionError(f"URDF file {urdf_path} does not exist")
    side = _load_side_file(urdf_path)
    text, _ = read_urdf_xml(urdf_path)  # DOCTYPE refused before Pinocchio's parser sees it
    return urdf_model_from_xml(
        text, side, urdf_path,
        side_name=side_file_path(urdf_path).name,
    )


def model_from_geometry(geometry: Geometry) -> UrdfModel:
    """The Pinocchio model of ``geometry`` built from its URDF text, with no file written."""
    return urdf_model_from_xml(
        urdf_text(geometry), side_file_dict(geometry), Path("<geometry>"), side_name="<geometry>"
    )


def urdf_model_from_xml(
    xml: str, side: dict[str, Any], source: Path, side_name: str
) -> UrdfModel:
    """Parse URDF ``xml`` (named ``source`` in errors) with the side-file mapping ``side``."""
    urdf_path = source
    try:
        model = native_call(pin.buildModelFromXML, xml)
    except (RuntimeError, ValueError) as exc:
        raise UrdfConventionError(f"{urdf_path}: Pinocchio cannot parse the URDF: {exc}") from None
    platform_id = _joint(model, PLATFORM_JOINT, urdf_path, "JointModelFreeFlyer")
    leg_ids = []
    base_anchors = np.zeros((N_LEGS, 3))
    leg_offsets = np.zeros(N_LEGS)
    for leg in range(1, N_LEGS + 1):
        u1, u2, prismatic = leg_joint_names(leg)
        ids = (
            _joint(model, u1, urdf_path, "JointModelRX"),
            _joint(model, u2, urdf_path, "JointModelRY"),
            _joint(model, prismatic, urdf_path, "JointModelPZ"),
        )
        if model.parents[ids[0]] != 0:
            raise UrdfConventionError(f"{urdf_path}: joint '{u1}' must hang from link 'base'")
        if model.parents[ids[1]] != ids[0] or model.parents[ids[2]] != ids[1]:
            raise UrdfConventionError(
                f"{urdf_path}: leg {leg} must chain '{u1}' -> '{u2}' -> '{prismatic}'"
            )
        for joint_id, name in zip(ids[1:], (u2, prismatic)):
            if np.linalg.norm(model.jointPlacements[joint_id].translation) > 0:
                raise UrdfConventionError(
                    f"{urdf_path}: joint '{name}' must sit at the universal-joint centre "
                    "(origin xyz 0 0 0)"
                )
        base_anchors[leg - 1] = model.jointPlacements[ids[0]].translation
        leg_ids.append(ids)
    closure_ids = []
    platform_anchors = np.zeros((N_LEGS, 3))
    for leg, (tip_name, anchor_name) in enumerate(side["closed_loop"], start=1):
        tip_id = _frame(model, str(tip_name), urdf_path)
        anchor_id = _frame(model, str(anchor_name), urdf_path)
        tip, anchor = model.frames[tip_id], model.frames[anchor_id]
        if tip.parentJoint != leg_ids[leg - 1][2]:
            raise UrdfConventionError(
                f"{urdf_path}: closure frame '{tip_name}' must be on leg {leg}'s prismatic joint"
            )
        if anchor.parentJoint != platform_id:
            raise UrdfConventionError(
                f"{urdf_path}: closure frame '{anchor_name}' must be on the platform"
            )
        offset = tip.placement.translation
        if abs(offset[0]) > 0 or abs(offset[1]) > 0:
            raise UrdfConventionError(
                f"{urdf_path}: closure frame '{tip_name}' must lie on the leg axis (x = y = 0)"
            )
        leg_offsets[leg - 1] = offset[2]
        platform_anchors[leg - 1] = anchor.placement.translation
        closure_ids.append((tip_id, anchor_id))
    extras = {key: side.get(key) for key in ("reading_range", "joint_limits_deg", "home_pose",
                                             "leg_diameter")}
    missing = [key for key, value in extras.items() if value is None]
    if missing:
        raise UrdfConventionError(f"side file {side_name}: missing key(s) {missing}")
    geometry = Geometry.from_dict(
        {
            "base_anchors": base_anchors,
            "platform_anchors": platform_anchors,
            "leg_offsets": leg_offsets,
            **extras,
            **{key: side[key] for key in OPTIONAL_KEYS if key in side},
        },
        source=f"{urdf_path} with {side_name}",
    )
    return UrdfModel(
        model=model,
        geometry=geometry,
        urdf_path=urdf_path,
        leg_joint_ids=tuple(leg_ids),
        platform_joint_id=platform_id,
        closure_frame_ids=tuple(closure_ids),
    )
