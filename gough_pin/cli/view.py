"""``gough-pin view``: a meshcat view of a platform and a plan (live, or a static
HTML page)."""

from __future__ import annotations

import argparse
import signal
from collections.abc import Callable

import gough_pin
from gough_pin.cli.options import (
    PLATFORM_HELP,
    candidates_of,
    check_plan_fits,
    integer,
    number,
    platform_inputs,
    platform_of,
)
from gough_pin.io.fileio import check_distinct, output_group, require_suffix

EPILOG = "example: gough-pin view --plan plan.json --html plan.html"
#: The animation is bounded: 1000 frames a segment is already 33 s of video per segment.
MAX_STEPS = 1000


def add_parser(add: Callable[..., argparse.ArgumentParser]) -> argparse.ArgumentParser:
    """Register ``view`` with the ``add(name, handler, help)`` of
    :func:`gough_pin.cli.build_parser`."""
    view = add("view", cmd_view, "meshcat view of a platform and a plan (live or static HTML)")
    view.add_argument("--plan", help="plan JSON to show and animate")
    view.add_argument("--urdf", help=PLATFORM_HELP)
    view.add_argument("--html", help="write a self-contained HTML page (.html) instead of "
                      "serving")
    view.add_argument("--candidates", help="also show candidates: corners | random:K | file.csv")
    view.add_argument("--units", help="units of a --candidates CSV's unitless columns, e.g. "
                      "mm,deg (default m,rad; header suffixes such as x_mm win)")
    view.add_argument("--targets", help="also draw the measuring instrument: a targets YAML "
                      "(targets: [[x, y, z], ...], platform frame, m: tracker targets) or any "
                      "device file (device: points | ballbar | pose): a ballbar's platform "
                      "ball, table balls and bar, a pose device's platform frame")
    view.add_argument("--bar-station", type=integer(1, 10**6), metavar="K",
                      help="ballbar: draw the bar "
                      "to this station only (1-based; default: a bar to every station)")
    view.add_argument("--workspace", action="store_true", help="draw the workspace hull")
    view.add_argument("--nominal", help="also draw this model's legs (e.g. the drawing, when "
                      "--urdf is the calibrated model) as green lines where it puts them at "
                      "the same readings, at the displayed pose (use with --no-animate)")
    view.add_argument("--exaggerate", type=number(positive=True), default=1.0,
                      help="multiply the nominal-vs-drawn differences by this (mm on a metre "
                      "platform are invisible otherwise)")
    view.add_argument("--no-animate", action="store_true", help="no animation through the plan")
    view.add_argument("--steps", type=integer(1, MAX_STEPS), default=20,
                      help="animation frames per segment")
    view.add_argument("--seconds", type=number(), help="serve this long, then stop (default: "
                      "until Ctrl-C)")
    view.add_argument("--host", default="127.0.0.1", help="address the live viewer listens on "
                      "(0.0.0.0: every interface, visible to the network)")
    view.add_argument("--port", type=integer(1, 65535), default=7000,
                      help="first web port to try (the next free one is used)")
    view.epilog = EPILOG
    return view


class _Terminated(KeyboardInterrupt):
    """SIGTERM while viewing: unwinds like Ctrl-C (closing the server), but exits 0."""


def _raise_terminated(signum: int, frame: object) -> None:
    raise _Terminated


def cmd_view(args: argparse.Namespace) -> int:
    # a kill must still stop the meshcat server: turn SIGTERM into an exception before any
    # server exists, so the with-block below always closes it; Ctrl-C (KeyboardInterrupt)
    # goes on to main(): "interrupted", exit 130, as for every command
    previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        return _view(args)
    except _Terminated:
        return 0
    finally:
        signal.signal(signal.SIGTERM, previous)


def _view(args: argparse.Namespace) -> int:
    from gough_pin.io.plan_file import read_plan
    from gough_pin.viewer.viz import PlatformViewer

    require_suffix(args.html, (".html", ".htm"), "--html")
    check_distinct({**platform_inputs(args), "--plan": args.plan, "--targets": args.targets,
                    "--nominal": args.nominal}, {"--html": args.html})
    platform = platform_of(args)
    poses, payload = read_plan(args.plan) if args.plan else (None, {})
    if poses is not None:
        check_plan_fits(platform, poses, payload, args.plan)
    if args.bar_station is not None and not args.targets:
        from gough_pin.errors import MeasurementError

        raise MeasurementError("--bar-station needs --targets B.yaml (a ballbar file)")
    instrument = _instrument_of(args) if args.targets else None
    nominal = None if args.nominal is None else gough_pin.load_platform(args.nominal).geometry
    with PlatformViewer(platform, host=args.host, port=args.port) as viewer:
        if instrument is not None:
            instrument(viewer)
        if args.candidates:
            from gough_pin.design.planner import make_candidates

            viewer.show_poses(candidates_of(args, platform).poses if args.units else
                              make_candidates(platform, args.candidates).poses, "candidates",
                              chosen=False)
        if args.workspace:
            viewer.show_workspace()
        if poses is not None:
            count = payload.get("candidate_poses_count")
            viewer.show_poses(poses, "chosen")
            viewer.display(poses[0])
            if not args.no_animate:
                report = viewer.animate(poses, steps_per_segment=args.steps)
                print(f"animation: {report.frames} frames through {len(poses)} poses; "
                      f"{report.via_home} of {len(poses) - 1} segments go via the home pose "
                      "(the straight path between two poses left the workspace), "
                      f"{report.infeasible_segments} stay infeasible either way"
                      + (f" ({count} candidates in the plan's set)" if count else ""))
        from gough_pin.viewer import viz_annotations

        legend = viz_annotations.annotate(
            viewer, plan=poses is not None, candidates=bool(args.candidates), nominal=nominal,
            exaggeration=args.exaggerate)
        if args.html:
            with output_group():
                viz_annotations.save_html(viewer, args.html, legend)
            print(f"wrote {args.html}")
            return 0
        where = "" if args.host in ("127.0.0.1", "localhost", "::1") else \
            f" (listening on {args.host}: visible to the network)"
        print(f"meshcat viewer at {viewer.url}{where} (Ctrl-C to stop)", flush=True)
        _serve(viewer, args.seconds)
    return 0


def _instrument_of(args: argparse.Namespace) -> Callable[[object], None]:
    """What ``--targets`` draws, read through the instrument registry (before any server
    starts, so a bad file is one line): tracker targets, a ballbar, a pose device's frame."""
    import numpy as np

    from gough_pin.errors import MeasurementError
    from gough_pin.measurement.instruments import read_instrument_file
    from gough_pin.viewer import viz_instruments

    device = read_instrument_file(args.targets)
    kind = getattr(device, "kind", type(device).__name__)
    if args.bar_station is not None and kind != "ballbar":
        raise MeasurementError(f"--bar-station is for a ballbar file; {args.targets} is a "
                               f"{kind!r} instrument")
    if kind == "points":
        targets = np.asarray(device.targets_m, dtype=float)  # type: ignore[attr-defined]
        return lambda viewer: viewer.show_targets(targets)  # type: ignore[attr-defined]
    if kind == "ballbar":
        ball = np.asarray(device.platform_ball_m)  # type: ignore[attr-defined]
        stations = np.asarray(device.stations_m)  # type: ignore[attr-defined]
        if args.bar_station is not None and args.bar_station > len(stations):
            raise MeasurementError(f"--bar-station {args.bar_station}: ballbar file "
                                   f"{args.targets} has stations 1..{len(stations)}")
        chosen = None if args.bar_station is None else [args.bar_station - 1]
        return lambda viewer: viz_instruments.show_ballbar(viewer, ball, stations, chosen)
    if kind == "pose":
        return viz_instruments.show_pose_frame
    raise MeasurementError(f"instrument file {args.targets}: the viewer cannot draw a {kind!r} "
                           "instrument (it draws points, ballbar and pose devices)")


#: How often a live ``view`` checks that its meshcat server is still running [s].
SERVER_POLL_S = 0.5


def _serve(viewer: object, seconds: float | None) -> None:
    """Wait ``seconds`` (``None``: until Ctrl-C) while the meshcat server runs; a server that
    dies (killed, crashed) ends the command with a one-line :class:`ViewerError`."""
    import time

    from gough_pin.errors import ViewerError

    deadline = None if seconds is None else time.monotonic() + seconds
    while deadline is None or time.monotonic() < deadline:
        left = SERVER_POLL_S if deadline is None else min(SERVER_POLL_S,
                                                          deadline - time.monotonic())
        time.sleep(max(left, 0.0))
        process = viewer.server.process  # type: ignore[attr-defined]
        code = process.poll()
        if code is not None:
            raise ViewerError(f"the meshcat server (pid {process.pid}) stopped with exit code "
                              f"{code} while serving: the live view is gone; run gough-pin "
                              "view again")
