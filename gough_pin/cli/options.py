"""Options and helpers shared by the subcommands: argparse types, the noise / device /
estimator option groups, the platform and candidates the options name, and the resource
checks run before any heavy work."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

import numpy as np

import gough_pin
from gough_pin.errors import GoughPinError

#: ``--angle-noise-deg`` default [deg] (the paper's).
DEFAULT_ANGLE_NOISE_DEG = 0.01
CANDIDATE_UNITS_HELP = ("units of a --candidates CSV's unitless columns, e.g. mm,deg "
                        "(default m,rad; header suffixes such as x_mm win)")


def platform_of(args: argparse.Namespace) -> gough_pin.Platform:
    return gough_pin.load_platform(getattr(args, "urdf", None))


def platform_inputs(args: argparse.Namespace) -> dict[str, object]:
    """The files that ``--urdf`` reads (the URDF and its side file, or a geometry YAML)."""
    from gough_pin.kinematics.urdf import side_file_path

    path = getattr(args, "urdf", None)
    if path is None:
        return {}
    files: dict[str, object] = {"--urdf": path}
    if str(path).lower().endswith(".urdf"):
        files["its side file"] = side_file_path(path)
    return files


def candidates_of(args: argparse.Namespace, platform: gough_pin.Platform) -> object:
    """``--candidates`` as given, or, with ``--units``, the candidates made here so that a
    CSV's unitless columns are read in those units (same seed and stroke margin as the
    planner would use)."""
    if getattr(args, "units", None) is None:
        return args.candidates
    if ".csv" not in str(args.candidates).lower():
        raise GoughPinError(f"--units {args.units} gives the units of a --candidates CSV's "
                            f"unitless columns; --candidates {args.candidates} reads no CSV")
    from gough_pin.design.planner import DEFAULT_STROKE_MARGIN, make_candidates
    from gough_pin.io.csv_table import parse_units

    return make_candidates(platform, args.candidates, seed=getattr(args, "seed", 0),
                           stroke_margin=getattr(args, "stroke_margin", DEFAULT_STROKE_MARGIN),
                           units=parse_units(args.units))


def noise_of(args: argparse.Namespace) -> object:
    from gough_pin.measurement.simulation import NoiseModel

    return NoiseModel(position_m=args.position_noise, angle_rad=np.radians(args.angle_noise_deg),
                      reading_m=args.reading_noise, distribution=args.distribution)


def check_plan_fits(platform: gough_pin.Platform, poses: np.ndarray, payload: dict,
                    plan_path: str) -> None:
    """Refuse a plan whose poses this platform cannot reach (angles in degrees, another
    platform's plan); warn when the plan records another platform file."""
    from gough_pin.errors import DesignError

    recorded = (payload.get("provenance") or {}).get("platform")
    if recorded and not recorded.startswith("<") and str(platform.source) != "<geometry>" \
            and recorded != str(platform.source):
        print(f"warning: plan {plan_path} was made for {recorded}, not for {platform.source}",
              file=sys.stderr)
    report = platform.feasibility(poses)
    bad = np.flatnonzero(~report.feasible)
    if bad.size:
        k = int(bad[0])
        raise DesignError(
            f"plan {plan_path}: pose {k} {np.round(poses[k], 6).tolist()} is not feasible on "
            f"this platform ({'; '.join(report.violations(k)[:2])}); {bad.size} of "
            f"{len(poses)} poses are not (angles in rad? a plan for another platform?)")


def check_plan_size(request: str, n_poses: int) -> None:
    """Refuse a plan of ``n_poses`` poses that cannot fit (:mod:`gough_pin.resources`)."""
    from gough_pin import resources

    resources.check_fits(request, n_poses, "poses", resources.plan_bytes,
                         cap=resources.MAX_PLAN_POSES)


def check_trials(trials: int, n_poses: int | None) -> None:
    """Refuse a Monte Carlo study that cannot fit: the work cap first (no file read yet),
    then the memory of ``trials`` x ``n_poses`` once the plan is known."""
    from gough_pin import resources

    if n_poses is None:
        resources.check_fits(f"--trials {trials:,}", trials, "trials", lambda t: 0,
                             cap=resources.MAX_TRIALS)
        return
    resources.check_fits(f"--trials {trials:,} x {n_poses} poses", trials, "trials",
                         lambda t: resources.monte_carlo_bytes(t, n_poses),
                         cap=resources.MAX_TRIALS)


def announce_long_fit(rows: int, seconds_per_row: float | None = None) -> None:
    """Before a long, silent fit (read and checked data): a line saying how long to expect
    (when it is about 10 s or more)."""
    from gough_pin import resources

    per_row = resources.CALIBRATION_SECONDS_PER_ROW if seconds_per_row is None \
        else seconds_per_row
    if rows * per_row >= resources.LONG_CALIBRATION_ROWS * resources.CALIBRATION_SECONDS_PER_ROW:
        print(f"calibrate: {rows:,} rows: expect about {rows * per_row:.0f} s",
              file=sys.stderr, flush=True)


def prior_arg(text: str) -> float | None:
    """``--prior-std``: a number of metres, or ``none`` for no prior."""
    if text.strip().lower() == "none":
        return None
    try:
        value = float(text)
    except ValueError:
        raise GoughPinError(f"--prior-std must be a length in m or 'none', got {text!r}") from None
    if not np.isfinite(value) or value <= 0:
        raise GoughPinError(f"--prior-std must be > 0 m, got {text!r}")
    return value


def add_estimator_option(command: argparse.ArgumentParser) -> None:
    command.add_argument("--estimator", default="gls", choices=["gls", "per-leg"],
                         help="gls: joint fit of the 42 parameters with each pose's 6x6 noise "
                         "covariance (the pose noise is shared by the six legs); per-leg: "
                         "Daney's six independent fits")


def add_device_options(command: argparse.ArgumentParser) -> None:
    from gough_pin.measurement.instruments import DEVICE_KINDS  # the instrument registry

    command.add_argument("--device", default="pose", choices=list(DEVICE_KINDS),
                         help="what the rig measures: the platform pose (measurement CSV "
                         "x..q3,L1..L6), or target points in the device's frame (points "
                         "CSV L1..L6,p1x,p1y,p1z,...; a laser tracker), or a ballbar's "
                         "distance (CSV L1..L6,d[,station]); all but the pose in the base "
                         "frame use the forward method")
    command.add_argument("--targets", help="the instrument's YAML: --device points: targets: "
                         "[[x, y, z], ...] (platform frame, m, from the fixture drawing); "
                         "--device ballbar: device: ballbar, platform_ball: [x, y, z] "
                         "(platform frame, m), stations: [[x, y, z], ...] (base frame, m)")
    command.add_argument("--device-frame", choices=["known", "unknown"],
                         help="is the device frame the base frame (known) or to be identified "
                         "(unknown)? default: unknown for points, known for pose")
    command.add_argument("--targets-known", action="store_true",
                         help="trust the targets' positions (default: identify them)")
    command.add_argument("--encoder-gains", action="store_true",
                         help="also identify six encoder scale factors (forward method)")


def add_noise_options(command: argparse.ArgumentParser) -> None:
    command.add_argument("--position-noise", type=number(), default=1e-5,
                         help="pose position noise [m]")
    command.add_argument("--angle-noise-deg", type=number(), default=DEFAULT_ANGLE_NOISE_DEG,
                         help="pose angle noise [deg]")
    command.add_argument("--reading-noise", type=number(), default=1e-5,
                         help="leg reading noise [m]")
    command.add_argument("--distribution", default="uniform", choices=["uniform", "gaussian"],
                         help="noise figures are half-widths (uniform) or std (gaussian)")


def integer(minimum: int, maximum: int | None = None) -> Callable[[str], int]:
    """argparse type: an integer in ``[minimum, maximum]``."""
    def parse(text: str) -> int:
        value = _integer_value(text)
        if value < minimum or (maximum is not None and value > maximum):
            bound = f">= {minimum}" if maximum is None else f"in [{minimum}, {maximum}]"
            raise argparse.ArgumentTypeError(f"must be {bound}, got {value}")
        return value
    return parse


def _integer_value(text: str) -> int:
    """An integer written as ``1000`` or ``1e6`` (an integral number in float notation)."""
    try:
        return int(text)
    except ValueError:
        pass
    try:
        number = float(text)
    except ValueError:
        number = float("nan")
    if not np.isfinite(number) or number != int(number):
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer")
    return int(number)


def number(positive: bool = False) -> Callable[[str], float]:
    """argparse type: a finite number >= 0 (> 0 when ``positive``)."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not np.isfinite(value) or value < 0 or (positive and value == 0):
            raise argparse.ArgumentTypeError(
                f"must be a finite number {'>' if positive else '>='} 0, got {text}")
        return value
    return parse


class DefaultsFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows ``(default: X)`` where there is a default worth showing (not None / False, and
    not already described in the help text)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if action.default in (None, False, argparse.SUPPRESS) or "default" in text:
            return text
        return super()._get_help_string(action)


def fraction(text: str) -> float:
    """argparse type: a fraction in [0, 0.5)."""
    value = number()(text)
    if value >= 0.5:
        raise argparse.ArgumentTypeError(f"must be a fraction in [0, 0.5), got {text}")
    return value


PLATFORM_HELP = "platform URDF or geometry YAML (default: the bundled platform)"

UNITS_HELP = ("units of the CSV's unitless columns: a length and/or an angle unit, e.g. "
              "mm,deg or um (default m,rad; header suffixes such as x_mm win)")


def forward_options(args: argparse.Namespace) -> dict[str, bool]:
    """Which unknowns the forward method estimates: the device frame (default: unknown for a
    points device, known for a pose device), the targets, the encoder gains."""
    from gough_pin.measurement.instruments import device_kinds

    frame = getattr(args, "device_frame", None)
    unknown = frame == "unknown" if frame is not None else device_kinds()[
        getattr(args, "device", "pose")].base_unknown_by_default
    return {"device_frame_unknown": unknown,
            "targets_unknown": not getattr(args, "targets_known", False),
            "encoder_gains": bool(getattr(args, "encoder_gains", False))}


def add_candidate_options(command: argparse.ArgumentParser) -> None:
    """``--candidates`` (help generated from the generator registry) and ``--units`` of its
    CSV: the pair ``plan``, ``compare`` and ``accuracy`` share."""
    from gough_pin.design.candidate_specs import candidates_help

    command.add_argument("--candidates", default="corners", help=candidates_help())
    command.add_argument("--units", help=CANDIDATE_UNITS_HELP)
