"""``gough-pin accuracy``: the predicted accuracy against the number of poses,
without and with repeats (no simulation)."""

from __future__ import annotations

import argparse
from collections.abc import Callable

from gough_pin.cli.options import (
    PLATFORM_HELP,
    add_candidate_options,
    add_device_options,
    add_noise_options,
    candidates_of,
    check_plan_size,
    forward_options,
    noise_of,
    platform_inputs,
    platform_of,
)
from gough_pin.errors import GoughPinError
from gough_pin.io.fileio import check_distinct, output_group, require_suffix
from gough_pin.units import format_length
from gough_pin.viewer.plotting import FIGURE_SUFFIXES

EPILOG = "example: gough-pin accuracy --counts 8:80:4 --out acc.json --plot acc.png"


def add_parser(add: Callable[..., argparse.ArgumentParser]) -> argparse.ArgumentParser:
    """Register ``accuracy`` with the ``add(name, handler, help)`` of
    :func:`gough_pin.cli.build_parser`."""
    accuracy = add("accuracy", cmd_accuracy, "predicted accuracy against the number of poses, "
                   "without and with repeats (no simulation)")
    accuracy.add_argument("--urdf", help=PLATFORM_HELP)
    accuracy.add_argument("--counts", default="8:80:4", help="FIRST:LAST:STEP numbers of poses")
    add_candidate_options(accuracy)
    accuracy.add_argument("--criterion", default="D", choices=["D", "A", "E", "I"],
                          help="design criterion of each plan")
    add_noise_options(accuracy)
    add_device_options(accuracy)
    accuracy.add_argument("--out", required=True, help="JSON to write (.json)")
    accuracy.add_argument("--plot", help="also write the curves (.png, .pdf or .svg)")
    accuracy.epilog = EPILOG
    return accuracy


def cmd_accuracy(args: argparse.Namespace) -> int:
    from gough_pin.io.fileio import write_json_atomic
    from gough_pin.studies.sizing import accuracy_curve

    require_suffix(args.out, (".json",), "--out")
    require_suffix(args.plot, FIGURE_SUFFIXES, "--plot")
    check_distinct({**platform_inputs(args), "--targets": args.targets},
                   {"--out": args.out, "--plot": args.plot})
    try:
        first, last, step = (int(v) for v in args.counts.split(":"))
    except ValueError:
        raise GoughPinError(f"--counts must be FIRST:LAST:STEP, got {args.counts!r}") from None
    if not 7 <= first <= last or step < 1:
        raise GoughPinError(f"--counts {args.counts}: need 7 <= FIRST <= LAST and STEP >= 1")
    check_plan_size(f"--counts {args.counts}", last)
    planned = 2 * sum(range(first, last + 1, step))  # distinct and with repeats
    from gough_pin import resources

    resources.check_fits(f"--counts {args.counts} ({planned:,} poses planned in all)", planned,
                         "poses planned in all", resources.plan_bytes,
                         cap=10 * resources.MAX_PLAN_POSES)
    platform = platform_of(args)
    from gough_pin.cli import devices as cli_devices

    device = cli_devices.device_of(args)
    if device is not None:
        cli_devices.refuse_unsupported(args, "accuracy")
        if args.criterion != "D":
            raise GoughPinError(f"--criterion {args.criterion} is not supported with a "
                                "measuring device: a device plan is D on the forward-method "
                                "information; leave it out")
    counts = range(first, last + 1, step)
    options = {} if device is None else forward_options(args)
    curve = accuracy_curve(platform, counts, candidates=candidates_of(args, platform),
                           criterion=args.criterion, noise=noise_of(args), device=device,
                           **options)
    with output_group():
        write_json_atomic(args.out, {"platform": str(platform.source),
                                     "device": None if device is None else device.kind,
                                     **curve.as_dict()})
        if args.plot:
            from gough_pin.studies.sizing_plot import plot_accuracy_curve

            plot_accuracy_curve(curve, args.plot)
    print("   N  distinct: mean std / pose error     with repeats: mean std / pose error")
    by_n = {a.n_poses: a for a in curve.distinct}
    for item in curve.repeats:
        d = by_n.get(item.n_poses)
        left = (f"{format_length(d.mean_parameter_std_m):>10} / {format_length(d.pose_error_m):>10}"
                if d else f"{'-':>10} / {'-':>10}")
        print(f"{item.n_poses:4d}  {left}     {format_length(item.mean_parameter_std_m):>10} / "
              f"{format_length(item.pose_error_m):>10}")
    if device is not None:
        note = gauge_note(device, options)
        if note:
            print(note)
    print(f"wrote {args.out}" + (f" and {args.plot}" if args.plot else ""))
    return 0


def gauge_note(device: object, options: dict[str, bool]) -> str:
    """One line when the instrument leaves frames free (its gauge): the parameter std and
    pose errors above are then in the frames of the gauge convention."""
    frames = [frame for frame, free in (
        ("base", options["device_frame_unknown"] and bool(device.base_unknown_names)),
        ("platform", options["targets_unknown"] and bool(device.platform_unknown_names)))
        if free]
    if not frames:
        return ""
    return (f"note: the {device.kind} device does not fix the machine's {' and '.join(frames)} "
            f"frame{'s' if len(frames) > 1 else ''} (gauge): the std and pose errors are in "
            "the frames of the gauge convention (those in which the anchors and the "
            "instrument's unknowns moved least from the drawing)")
