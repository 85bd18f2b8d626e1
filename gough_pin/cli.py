"""The ``gough-pin`` command line: urdf, summary, plan, simulate, calibrate, view.

Every subcommand prints a one-line error and exits 2 on bad input (``--debug`` shows the
traceback); every output file is written atomically.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

import numpy as np

import gough_pin
from gough_pin.errors import GoughPinError

EPILOG_EXAMPLES = {
    "urdf": "example: gough-pin urdf --geometry urdf/gough.yaml --out my_robot.urdf",
    "summary": "example: gough-pin summary --urdf urdf/gough.urdf",
}


def _platform(args: argparse.Namespace) -> gough_pin.Platform:
    return gough_pin.load_platform(getattr(args, "urdf", None))


def cmd_urdf(args: argparse.Namespace) -> int:
    from gough_pin.geometry import Geometry
    from gough_pin.urdf import write_urdf

    geometry = Geometry.from_yaml(args.geometry)
    urdf, side = write_urdf(geometry, args.out)
    print(f"wrote {urdf} and {side}")
    return 0


def cmd_summary(args: argparse.Namespace) -> int:
    from gough_pin.design.candidates import corner_poses

    platform = _platform(args)
    print(platform)
    limits = platform.workspace_limits(resolution=1e-4)
    names = ["x [m]", "y [m]", "z [m]", "q1 [rad]", "q2 [rad]", "q3 [rad]"]
    print("single-axis workspace limits around home:")
    for name, (low, high) in zip(names, limits):
        print(f"  {name:9s} {low:+.4f} .. {high:+.4f}")
    home = platform.geometry.home_pose
    print(f"home conditioning (inverse condition number): {platform.conditioning(home):.4f}")
    corners = corner_poses(platform)
    print(f"corners: {corners.n_corners_feasible} of {corners.n_corners} stroke-end reading "
          "vectors give a feasible pose")
    readings = platform.inverse_kinematics(home)
    back = platform.forward_kinematics(readings)
    print(f"round trip at home: |FK(IK(X)) - X| = {np.abs(back - home).max():.2e}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="gough-pin",
        description="Calibration and measurement-pose planning for Gough/Stewart platforms.",
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    parser.add_argument("--version", action="version", version=gough_pin.__version__)
    sub = parser.add_subparsers(dest="command", required=True)

    def add(name: str, handler: Callable[[argparse.Namespace], int], help_text: str
            ) -> argparse.ArgumentParser:
        command = sub.add_parser(name, help=help_text, description=help_text,
                                 epilog=EPILOG_EXAMPLES.get(name))
        command.set_defaults(handler=handler)
        return command

    urdf = add("urdf", cmd_urdf, "write the URDF and loop-closure side file of a geometry YAML")
    urdf.add_argument("--geometry", required=True, help="geometry YAML file")
    urdf.add_argument("--out", required=True, help="URDF to write (side file goes beside it)")

    summary = add("summary", cmd_summary, "kinematics summary of a platform")
    summary.add_argument("--urdf", help="platform URDF or geometry YAML (default: bundled)")

    for register in _EXTRA_COMMANDS:
        register(add)
    return parser


#: Later modules add their subcommands here (keeps cli.py free of their imports).
_EXTRA_COMMANDS: list[Callable[..., None]] = []


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args))
    except GoughPinError as exc:
        if args.debug:
            raise
        print(f"gough-pin {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
