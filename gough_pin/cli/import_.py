"""``gough-pin import``: the geometry of a foreign hexapod URDF (ROS, CAD export),
written as a commented geometry YAML."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

import gough_pin
from gough_pin.cli.options import (
    fraction,
)
from gough_pin.io.fileio import check_distinct, output_group, require_suffix

EPILOG = ("example: gough-pin import --urdf my_hexapod.urdf --closures "
          "my_hexapod.closures.yaml --out my_hexapod.yaml")


def add_parser(add: Callable[..., argparse.ArgumentParser]) -> argparse.ArgumentParser:
    """Register ``import`` with the ``add(name, handler, help)`` of
    :func:`gough_pin.cli.build_parser`."""
    imports = add("import", cmd_import, "identify the geometry of a foreign hexapod URDF (ROS, "
                  "CAD export) and write it as a commented geometry YAML")
    imports.add_argument("--urdf", required=True, help="the hexapod URDF (any convention)")
    imports.add_argument("--closures", help="its loop closures (closed_loop, type: 3d|6d; "
                         "default: <stem>.closures.yaml beside the URDF)")
    imports.add_argument("--out", required=True, help="geometry YAML to write")
    imports.add_argument("--axis-tolerance", type=fraction, default=1e-3,
                         help="largest gap between a joint's axes, as a fraction of the mean "
                         "leg length")
    imports.epilog = EPILOG
    return imports


def cmd_import(args: argparse.Namespace) -> int:
    import warnings

    from gough_pin.kinematics.model_import import import_urdf, write_geometry_yaml
    from gough_pin.kinematics.urdf import side_file_path
    from gough_pin.units import format_length

    require_suffix(args.out, (".yaml", ".yml"), "--out")
    inputs = {"--urdf": args.urdf}
    if args.closures is not None:
        inputs["--closures"] = args.closures
    else:  # the implied input: <stem>.closures.yaml beside the URDF
        inputs["its closures file"] = side_file_path(args.urdf)
    check_distinct(inputs, {"--out": args.out})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        imported = import_urdf(args.urdf, args.closures, axis_tolerance=args.axis_tolerance)
        gough_pin.Platform.from_imported(imported)  # the geometry must load (home feasible)
    for warning in caught:
        print(f"warning: {warning.message}", file=sys.stderr)
    g = imported.geometry
    print(f"{imported.urdf_path}: {imported.model.njoints - 1} moving joints, platform link "
          f"'{imported.platform_frame}'")
    for leg in imported.legs:
        gap = max(leg.base_centre.gap_m, leg.platform_centre.gap_m, leg.prismatic_gap_m)
        print(f"  leg {leg.leg}: prismatic '{leg.prismatic_joint}', base: "
              f"{leg.base_centre.description}; platform: {leg.platform_centre.description}; "
              f"largest axis gap {gap:.2g} m")
    with output_group():
        path = write_geometry_yaml(imported, args.out)
    shortest = float((g.leg_offsets + g.reading_range[0]).min())
    longest = float((g.leg_offsets + g.reading_range[1]).max())
    print(f"wrote {path} (leg lengths {format_length(shortest)} .. {format_length(longest)}); "
          f"next: gough-pin summary --urdf {args.urdf}")
    return 0
