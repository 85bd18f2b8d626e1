"""The geometry YAML of an imported model, with comments saying where each value came from."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import yaml

from gough_pin.io.fileio import write_text_atomic
from gough_pin.kinematics.model_import.importer import ImportedModel


def _row(values: np.ndarray) -> str:
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"


class _NoAliasDumper(yaml.SafeDumper):
    """Writes a repeated value again instead of an ``&anchor`` / ``*alias`` pair."""

    def ignore_aliases(self, data: object) -> bool:
        return True


def _flow(value: object) -> str:
    """``value`` as one line of YAML flow style (a number, ``[...]`` or ``{...}``), to follow
    ``key:`` in the block mapping: ``yaml.safe_dump`` of a whole mapping of scalars writes a
    top-level ``{key: value}``, which cannot follow block keys."""
    text = yaml.dump([value], Dumper=_NoAliasDumper, default_flow_style=True,
                     width=1 << 30).strip()
    return text[1:-1]  # drop the wrapping list's brackets


def geometry_yaml_text(imported: ImportedModel) -> str:
    """The geometry file of ``imported`` (readable by :meth:`Geometry.from_yaml`), commented."""
    g, p = imported.geometry, imported.provenance
    worst_gap = max(max(leg.base_centre.gap_m, leg.platform_centre.gap_m, leg.prismatic_gap_m)
                    for leg in imported.legs)
    closure_gap = max(e[0] for e in imported.chain.closure_errors(imported.q_assembled))
    lines = [
        f"# gough_pin geometry imported from {imported.urdf_path.name} with "
        f"{Path(imported.closures.source.split(' ', 2)[-1]).name} (gough-pin import).",
        "# Lengths in m, home_pose in m and rad.  Base frame: the URDF's root link; platform "
        f"frame: link '{imported.platform_frame}'.",
        f"# Assembled by gough_pin's closed-chain solver: largest closure gap {closure_gap:.2g} m;"
        f" largest joint-axis gap {worst_gap:.2g} m.",
    ]
    lines += [f"# note: {note}" for note in imported.warnings]
    lines.append("base_anchors:  # universal-joint centres: where the base-side axes meet")
    for leg, row in zip(imported.legs, g.base_anchors):
        lines.append(f"  - {_row(row)}  # leg {leg.leg}: {leg.base_centre.description}, gap "
                     f"{leg.base_centre.gap_m:.2g} m")
    lines.append("platform_anchors:  # ball-joint centres, in the platform frame")
    for leg, row in zip(imported.legs, g.platform_anchors):
        lines.append(f"  - {_row(row)}  # leg {leg.leg}: {leg.platform_centre.description}, "
                     f"gap {leg.platform_centre.gap_m:.2g} m")
    lines.append(f"leg_offsets:  # {p['leg_offsets']}")
    for leg, offset in zip(imported.legs, g.leg_offsets):
        sign = "+" if leg.prismatic_sign > 0 else "-"
        lines.append(f"  - {float(offset)!r}  # leg {leg.leg}: reading = {sign}"
                     f"'{leg.prismatic_joint}', axis off the centres by "
                     f"{leg.prismatic_gap_m:.2g} m")
    lines.append(f"reading_range: {_row(g.reading_range)}  # {p['reading_range']}")
    base_deg, platform_deg = np.degrees(g.joint_limits_rad)
    lines.append("joint_limits_deg:")
    lines.append(f"  base: {float(base_deg)!r}  # {p['cone_base']}")
    lines.append(f"  platform: {float(platform_deg)!r}  # {p['cone_platform']}")
    lines.append(f"home_pose: {_row(g.home_pose)}  # {p['home_pose']}")
    lines.append(f"leg_diameter: {g.leg_diameter!r}  # {p['leg_diameter']}")
    optional = g.optional_dict()
    if optional:
        lines.append("# from the closures file:")
        lines += [f"{key}: {_flow(value)}" for key, value in optional.items()]
    return "\n".join(lines) + "\n"


def write_geometry_yaml(imported: ImportedModel, path: str | os.PathLike[str]) -> Path:
    """Write :func:`geometry_yaml_text` atomically."""
    return write_text_atomic(path, geometry_yaml_text(imported))
