"""``gough-pin summary``: the kinematics summary of a platform."""

from __future__ import annotations

import argparse
from collections.abc import Callable

import numpy as np

from gough_pin.cli.options import (
    PLATFORM_HELP,
    platform_of,
)

EPILOG = "example: gough-pin summary --urdf urdf/gough.urdf"


def add_parser(add: Callable[..., argparse.ArgumentParser]) -> argparse.ArgumentParser:
    """Register ``summary`` with the ``add(name, handler, help)`` of
    :func:`gough_pin.cli.build_parser`."""
    summary = add("summary", cmd_summary, "kinematics summary of a platform")
    summary.add_argument("--urdf", help=PLATFORM_HELP)
    summary.epilog = EPILOG
    return summary


def cmd_summary(args: argparse.Namespace) -> int:
    from gough_pin.design.candidates import corner_poses
    from gough_pin.kinematics.geometry import POSE_COORDINATES
    from gough_pin.units import format_length

    platform = platform_of(args)
    g = platform.geometry
    print(platform)
    stroke = g.stroke_m
    print(f"length scale (mean home leg) {format_length(platform.length_scale_m)}, stroke "
          f"{format_length(stroke)} ({format_length(g.reading_range[0], stroke)} .. "
          f"{format_length(g.reading_range[1], stroke)})")
    if g.parameter_std_m is not None:
        print(f"manufacturing tolerance (prior std) {format_length(g.parameter_std_m.max())}")
    from gough_pin.kinematics.workspace_extremes import optimised_extents

    workspace = platform.workspace()
    extents = optimised_extents(platform)
    print(f"workspace extent, each axis extreme by constrained optimisation (SLSQP on the "
          f"feasibility constraints from home, the extreme of {workspace.poses.shape[0]} "
          "feasible poses explored from the readings, and a line search; absolute; angles in "
          "deg), and what stops it:")

    def shown(value: float, k: int) -> str:
        return format_length(value, stroke) if k < 3 else f"{np.degrees(value):+.4g}"

    for k, (low, high) in enumerate(extents.extremes):
        unit = "" if k < 3 else " deg"
        print(f"  {low.coordinate:3s} {shown(low.value, k)} .. {shown(high.value, k)}{unit}  "
              f"(sampled {shown(low.sampled, k)} .. {shown(high.sampled, k)}); min: "
              f"{', '.join(low.stopped_by[:3]) or '?'}; max: "
              f"{', '.join(high.stopped_by[:3]) or '?'}")
    if g.has_pose_limits:
        print("controller pose limits (relative to home):")
        for k, name in enumerate(POSE_COORDINATES):
            low, high = g.pose_limits[k]
            if np.isfinite(low) or np.isfinite(high):
                text = (f"{format_length(low, stroke)} .. {format_length(high, stroke)}" if k < 3
                        else f"{np.degrees(low):+.4g} .. {np.degrees(high):+.4g} deg")
                print(f"  {name:3s} {text}")
    home = g.home_pose
    readings = platform.inverse_kinematics(home)
    at_end = np.isclose(readings, g.reading_range[0], atol=1e-6 * stroke, rtol=0) | np.isclose(
        readings, g.reading_range[1], atol=1e-6 * stroke, rtol=0)
    if at_end.any():
        print(f"home pose: legs {', '.join(str(k + 1) for k in np.flatnonzero(at_end))} at a "
              "stroke end")
    print(f"home conditioning (inverse condition number): {platform.conditioning(home):.4f}")
    corners = corner_poses(platform)
    print(f"corners: {corners.n_corners_feasible} of {corners.n_corners} stroke-end reading "
          "vectors give a feasible pose")
    back = platform.forward_kinematics(readings)
    error = np.abs(back[:3] - home[:3]).max() / platform.length_scale_m
    print(f"round trip at home: |FK(IK(X)) - X| = {error:.2e} of the length scale, "
          f"{np.abs(back[3:] - home[3:]).max():.2e} rad")
    return 0
