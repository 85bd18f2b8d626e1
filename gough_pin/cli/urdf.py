"""``gough-pin urdf``: the URDF and loop-closure side file of a geometry YAML."""

from __future__ import annotations

import argparse
from collections.abc import Callable

from gough_pin.io.fileio import check_distinct, output_group, require_suffix

EPILOG = "example: gough-pin urdf --geometry urdf/gough.yaml --out my_robot.urdf"


def add_parser(add: Callable[..., argparse.ArgumentParser]) -> argparse.ArgumentParser:
    """Register ``urdf`` with the ``add(name, handler, help)`` of
    :func:`gough_pin.cli.build_parser`."""
    urdf = add("urdf", cmd_urdf, "write the URDF and loop-closure side file of a geometry YAML")
    urdf.add_argument("--geometry", required=True, help="geometry YAML file")
    urdf.add_argument("--out", required=True,
                      help="URDF to write (.urdf; the .closures.yaml side file goes beside it, "
                      "or into it when it is a device or FIFO such as /dev/null)")
    urdf.epilog = EPILOG
    return urdf


def cmd_urdf(args: argparse.Namespace) -> int:
    from gough_pin.io.fileio import side_output
    from gough_pin.kinematics.geometry import Geometry
    from gough_pin.kinematics.urdf import side_file_path, write_urdf

    require_suffix(args.out, (".urdf",), "--out")
    check_distinct({"--geometry": args.geometry},
                   {"--out": args.out, "side file": side_output(args.out,
                                                                 side_file_path(args.out))})
    geometry = Geometry.from_yaml(args.geometry)
    with output_group():
        urdf, side = write_urdf(geometry, args.out)
    print(f"wrote {urdf} and {side}")
    return 0
