"""The loop-closure file of a foreign URDF (``<stem>.closures.yaml`` beside it).

The convention of Gepetto's example-parallel-robots::

    closed_loop: [[leg2_tip, plate_ball_2], [plate_copy_3, plate], ...]  # frame pairs
    type: [3d, 6d, ...]        # or one value for all: 3d = ball (points coincide),
                               # 6d = weld (frames coincide)
    name_mot: [leg1_slide, ...] # optional: the six actuated (prismatic) joints, leg order

plus optional keys of gough_pin: ``platform`` (the link whose frame is the platform frame;
default: the link of the body where the six legs meet), and overrides of what a URDF cannot
say or says differently: ``reading_range``, ``joint_limits_deg``, ``home_pose``,
``leg_diameter`` and the optional geometry keys (``parameter_std_m``, ``pose_limits``, cone
axes).  ``joint_name`` / ``joint_type`` of the Gepetto files are accepted and unused.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

from gough_pin.errors import UrdfConventionError, shown
from gough_pin.io.fileio import read_yaml
from gough_pin.kinematics.geometry import OPTIONAL_KEYS
from gough_pin.kinematics.model_import.closed_chain import CLOSURE_KINDS, Closure

OVERRIDE_KEYS = ("reading_range", "joint_limits_deg", "home_pose", "leg_diameter",
                 *OPTIONAL_KEYS)
_IGNORED_KEYS = ("joint_name", "joint_type")
_KNOWN_KEYS = ("closed_loop", "type", "name_mot", "platform", *OVERRIDE_KEYS, *_IGNORED_KEYS)
#: Most closures a file may declare: a hexapod has six ball joints, a CAD export a few welds
#: per leg more; thousands would only make the closed-chain solver crawl.
MAX_CLOSURES = 1000


@dataclass(frozen=True)
class ClosuresFile:
    """A parsed closures file: closures, actuated joint names, platform link, overrides."""

    closures: tuple[Closure, ...]
    source: str
    actuated_joints: tuple[str, ...] | None = None
    platform_link: str | None = None
    overrides: dict[str, Any] = field(default_factory=dict)


def _names(value: Any, key: str, source: str) -> list[str]:
    if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
        raise UrdfConventionError(f"{source}: '{key}' must be a list of names, got "
                                  f"{shown(value)}")
    return value


def parse_closures(data: Any, source: str) -> ClosuresFile:
    """Check and parse the closures mapping ``data`` read from ``source``."""
    if not isinstance(data, dict):
        raise UrdfConventionError(f"{source}: expected a mapping with key 'closed_loop'")
    unknown = sorted(set(data) - set(_KNOWN_KEYS))
    if unknown:
        raise UrdfConventionError(
            f"{source}: unknown key(s) {shown(unknown)} (known: {', '.join(_KNOWN_KEYS)})")
    if "closed_loop" not in data:
        raise UrdfConventionError(f"{source}: missing key 'closed_loop' (frame pairs)")
    pairs = data["closed_loop"]
    if isinstance(pairs, list) and len(pairs) > MAX_CLOSURES:
        raise UrdfConventionError(f"{source}: 'closed_loop' lists {len(pairs)} closures, more "
                                  f"than {MAX_CLOSURES}: refused")
    if not isinstance(pairs, list) or not pairs or not all(
            isinstance(p, list) and len(p) == 2 and all(isinstance(n, str) and n for n in p)
            for p in pairs):
        raise UrdfConventionError(
            f"{source}: 'closed_loop' must be a non-empty list of [frameA, frameB] name pairs")
    kinds = data.get("type", "3d")
    kinds = [kinds] * len(pairs) if isinstance(kinds, str) else kinds
    if not isinstance(kinds, list) or len(kinds) != len(pairs):
        raise UrdfConventionError(
            f"{source}: 'type' must be one of {CLOSURE_KINDS} or a list of them, one per "
            f"closure ({len(pairs)}); got {shown(data.get('type'))}")
    closures = []
    for k, ((frame_a, frame_b), kind) in enumerate(zip(pairs, kinds), start=1):
        kind_text = str(kind).lower()
        if kind_text not in CLOSURE_KINDS:
            raise UrdfConventionError(
                f"{source}: closure {k} [{frame_a}, {frame_b}] has type {shown(kind)}; "
                f"expected 3d (ball) or 6d (weld)")
        closures.append(Closure(frame_a, frame_b, kind_text))
    actuated = data.get("name_mot")
    if actuated is not None:
        actuated = tuple(_names(actuated, "name_mot", source))
    platform = data.get("platform")
    if platform is not None and not (isinstance(platform, str) and platform):
        raise UrdfConventionError(f"{source}: 'platform' must be a link name, got "
                                  f"{shown(platform)}")
    return ClosuresFile(
        closures=tuple(closures), source=source, actuated_joints=actuated,
        platform_link=platform,
        overrides={key: data[key] for key in OVERRIDE_KEYS if key in data})


def read_closures(path: str | os.PathLike[str]) -> ClosuresFile:
    """Read a closures YAML file (format in the module docstring)."""
    source = f"closures file {path}"
    data = read_yaml(path, "closures", UrdfConventionError)
    return parse_closures(data, source)
