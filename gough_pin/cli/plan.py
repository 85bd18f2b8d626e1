"""``gough-pin plan``: choose N measurement poses (:mod:`gough_pin.design.planner`)."""

from __future__ import annotations

import argparse
from collections.abc import Callable

import gough_pin
from gough_pin.cli.options import (
    PLATFORM_HELP,
    add_candidate_options,
    add_device_options,
    add_noise_options,
    candidates_of,
    check_plan_size,
    fraction,
    integer,
    noise_of,
    number,
    platform_inputs,
    platform_of,
)
from gough_pin.io.fileio import check_distinct, output_group, require_suffix
from gough_pin.units import format_length
from gough_pin.viewer.plotting import FIGURE_SUFFIXES

EPILOG = "example: gough-pin plan -n 18 --candidates random:10000 --out plan.json"


def add_parser(add: Callable[..., argparse.ArgumentParser]) -> argparse.ArgumentParser:
    """Register ``plan`` with the ``add(name, handler, help)`` of
    :func:`gough_pin.cli.build_parser`."""
    seed = integer(0)
    plan = add("plan", cmd_plan, "choose N measurement poses")
    plan.add_argument("--urdf", help=PLATFORM_HELP)
    plan.add_argument("-n", type=integer(1), default=18, help="number of poses")
    add_candidate_options(plan)
    plan.add_argument("--method", default="convex-detmax",
                      choices=["convex-detmax", "convex", "detmax", "sqp", "random"],
                      help="planning method (README: Planning methods)")
    plan.add_argument("--criterion", default="D",
                      choices=["D", "A", "E", "I", "O1", "O2", "O3", "O4"],
                      help="design criterion (I: the predicted pose error averaged over the "
                      "workspace)")
    plan.add_argument("--solver", default="auto", choices=["auto", "cvxpy", "fast"],
                      help="relaxation (and certificate) solver; auto: cvxpy up to 1000 "
                      "candidates, then the dedicated D/A solvers, falling back to cvxpy")
    plan.add_argument("--target-std", type=number(positive=True),
                      help="choose N: the smallest number of poses whose predicted mean "
                      "parameter std is at most this [m] (overrides -n)")
    add_noise_options(plan)
    add_device_options(plan)
    plan.add_argument("--stroke-margin", type=fraction, default=DEFAULT_STROKE_MARGIN,
                      help="keep the corner candidates' legs this fraction of the stroke "
                      "from the hard stops")
    plan.add_argument("--estimator", choices=["per-leg", "gls"],
                      help="the estimator whose information the plan maximises: per-leg "
                      "(default; the paper's block-diagonal information, every leg row "
                      "alike, noise-free) or gls (the joint information of the GLS fit, "
                      "weighted by the noise options; D criterion)")
    plan.add_argument("--information", choices=["per-leg", "joint"],
                      help="deprecated name of --estimator (joint = gls)")
    plan.add_argument("--allow-repeats", action="store_true", help="allow a pose twice")
    plan.add_argument("--bayesian", action="store_true",
                      help="Bayesian D: maximise log det(sum F'F + S^-2), the posterior "
                      "precision with the geometry's tolerance as the prior (methods "
                      "convex-detmax, convex, detmax)")
    plan.add_argument("--after", metavar="X.report.json",
                      help="plan the next poses after a calibration: Bayesian D at the "
                      "calibrated geometry (X.yaml beside the report) with the report's "
                      "posterior covariance as the prior")
    plan.add_argument("--prove-bound", type=number(), default=0.0, metavar="SECONDS",
                      help="also prove an upper bound of the variance function over the "
                      "continuous workspace by interval branch-and-bound within SECONDS "
                      "(per-leg and joint information); without it the continuous figure is "
                      "a local search's estimate")
    plan.add_argument("--n-starts", type=integer(1), default=DEFAULT_N_STARTS,
                      help="SQP multistarts (method sqp)")
    plan.add_argument("--seed", type=seed, default=0, help="random seed")
    plan.add_argument("--out", default="plan.json", help="plan file to write (.json)")
    plan.add_argument("--plot", help="also write a picture of the plan (.png, .pdf or .svg)")
    plan.add_argument("--sheet", help="also write the operator's sheet (.csv): the readings "
                      "to command in measurement order, the home pose at the start, middle and "
                      "end as drift checks (column kind = measure / drift)")
    plan.epilog = EPILOG
    return plan


def _plan_bayesian_cli(args: argparse.Namespace, platform: gough_pin.Platform, n: int,
                       with_device: bool) -> int:
    """``plan --bayesian`` / ``plan --after X.report.json``
    (:mod:`gough_pin.design.bayesian`): at the calibrated geometry with its posterior."""
    from gough_pin.design.bayesian import plan_bayesian, prior_after
    from gough_pin.errors import DesignError
    from gough_pin.io.plan_file import write_plan

    if args.criterion.upper() != "D" or args.prove_bound:
        raise DesignError("--bayesian/--after is Bayesian D (the criterion is D, on the joint "
                          "information; no Kiefer-Wolfowitz certificate to prove): drop "
                          "--criterion/--prove-bound")
    if with_device:
        raise DesignError("--bayesian/--after plan the inverse method (leg readings and "
                          "poses); not with a measuring device")
    for option, given, why in (
            ("--estimator per-leg", plan_estimator(args) == "per-leg" and (
                args.estimator or args.information), "it is on the joint (GLS) information"),
            ("--solver", args.solver != "auto", "it has its own relaxation"),
            ("--n-starts", args.n_starts != DEFAULT_N_STARTS, "it has no sqp method"),
            ("--plot", args.plot, "the plan picture is drawn for the optimal designs"),
            ("--sheet", args.sheet, "make the sheet from a plain plan")):
        if given:
            raise DesignError(f"{option} is not supported with --bayesian/--after: {why}; "
                              "leave it out")
    covariance, source = None, str(platform.source)
    if args.after:
        after = prior_after(args.after)
        platform = gough_pin.Platform.from_geometry(after.geometry)
        covariance, source = after.covariance_m2, str(after.geometry_path)
    result = plan_bayesian(platform, n, candidates_of(args, platform), method=args.method,
                           seed=args.seed, allow_repeats=args.allow_repeats,
                           stroke_margin=args.stroke_margin, noise=noise_of(args),
                           covariance_m2=covariance)
    payload = result.to_dict(platform_source=source)
    payload["bayesian"] = {"after": args.after, "summary": result.relaxation_solver}
    with output_group():
        write_plan(args.out, payload)
    print(result.summary())
    print("  " + result.relaxation_solver)
    print(f"wrote {args.out}")
    return 0


#: ``--stroke-margin`` default (a fraction of the stroke; design.planner's).
DEFAULT_STROKE_MARGIN = 0.005
#: ``--n-starts`` default (SQP multistarts).
DEFAULT_N_STARTS = 40
#: The noise options and their defaults (a value other than the default is "given").
NOISE_DEFAULTS = {"--position-noise": ("position_noise", 1e-5),
                  "--angle-noise-deg": ("angle_noise_deg", 0.01),
                  "--reading-noise": ("reading_noise", 1e-5),
                  "--distribution": ("distribution", "uniform")}


def plan_estimator(args: argparse.Namespace) -> str:
    """``--estimator`` (``per-leg``, the default: the paper's plan; ``gls``: on the joint
    information the GLS estimator has), or its deprecated alias ``--information``
    (``joint`` = ``gls``); both given and disagreeing is refused."""
    from gough_pin.errors import DesignError

    alias = {"per-leg": "per-leg", "joint": "gls"}.get(args.information)
    if args.estimator and alias and args.estimator != alias:
        raise DesignError(f"--estimator {args.estimator} and --information {args.information} "
                          "disagree (--information is the deprecated name of --estimator: "
                          "joint = gls); give --estimator only")
    return args.estimator or alias or "per-leg"


def given_noise(args: argparse.Namespace) -> list[str]:
    """The noise options set to something other than their default."""
    return [option for option, (attribute, default) in NOISE_DEFAULTS.items()
            if getattr(args, attribute) != default]


def refuse_ignored_plan_options(args: argparse.Namespace, estimator: str) -> None:
    """Refuse, with one line, a pose-instrument plan option that would change nothing."""
    from gough_pin.errors import DesignError

    noise = given_noise(args)
    if noise and estimator == "per-leg" and args.target_std is None:
        raise DesignError(f"{', '.join(noise)}: the per-leg plan (the paper's) weighs every leg "
                          "row alike, so the noise does not enter it; --estimator gls plans on "
                          "the joint information weighted by the noise (or --target-std sizes "
                          "N by the noise)")
    if estimator == "gls" and args.solver != "auto":
        raise DesignError("--solver chooses the per-leg relaxation's solver; the joint (GLS) "
                          "information has its own (Newton + multiplicative, KW-certified): "
                          "leave it out")
    if args.n_starts != DEFAULT_N_STARTS and args.method != "sqp":
        raise DesignError(f"--n-starts is the number of SQP multistarts: it needs --method "
                          f"sqp, not {args.method}")


def cmd_plan(args: argparse.Namespace) -> int:
    require_suffix(args.out, (".json",), "--out")
    require_suffix(args.plot, FIGURE_SUFFIXES, "--plot")
    candidates_file = args.candidates if str(args.candidates).lower().endswith(".csv") else None
    require_suffix(args.sheet, (".csv",), "--sheet")
    check_distinct({**platform_inputs(args), "--candidates": candidates_file,
                    "--targets": args.targets}, {"--out": args.out, "--plot": args.plot,
                                                 "--sheet": args.sheet})
    check_plan_size(f"-n {args.n:,}", args.n)
    from gough_pin.design.planner import plan  # after the size check: cvxpy takes a second
    from gough_pin.io.plan_file import write_plan

    platform = platform_of(args)
    from gough_pin.cli.devices import device_of
    from gough_pin.cli.options import forward_options

    device = device_of(args)
    estimator = plan_estimator(args)
    if device is not None:
        from gough_pin.cli.devices import refuse_unsupported

        refuse_unsupported(args, "plan")
    elif not (args.bayesian or args.after):
        refuse_ignored_plan_options(args, estimator)
    if args.stroke_margin != DEFAULT_STROKE_MARGIN and not any(
            part.strip() in ("corners", "boundary", "vertices")
            for part in str(args.candidates).split("+")):
        from gough_pin.errors import DesignError

        raise DesignError(f"--stroke-margin keeps the corner, boundary and vertex candidates "
                          f"from the stroke ends; --candidates {args.candidates} has none of "
                          "them")
    candidates = candidates_of(args, platform)
    n = args.n
    if args.target_std is not None:
        from gough_pin.studies.sizing import smallest_n

        reached = smallest_n(platform, args.target_std, candidates=candidates,
                             criterion=args.criterion, allow_repeats=args.allow_repeats,
                             noise=noise_of(args))
        n = reached.n_poses
        print(f"{n} poses reach a predicted mean parameter std of "
              f"{format_length(reached.mean_parameter_std_m)} <= "
              f"{format_length(args.target_std)} (pose error over the workspace "
              f"{format_length(reached.pose_error_m)})")
    if args.bayesian or args.after:
        return _plan_bayesian_cli(args, platform, n, device is not None)
    options = forward_options(args)
    result = plan(platform, n=n, candidates=candidates, method=args.method,
                  criterion=args.criterion, seed=args.seed, allow_repeats=args.allow_repeats,
                  solver=args.solver, n_starts=args.n_starts, stroke_margin=args.stroke_margin,
                  information="joint" if estimator == "gls" else "per-leg", device=device,
                  encoder_gains=options["encoder_gains"],
                  noise=noise_of(args) if device is not None or estimator == "gls" else None,
                  prove_bound_s=args.prove_bound,
                  device_frame_unknown=options["device_frame_unknown"],
                  targets_unknown=options["targets_unknown"])
    sheet = None
    if args.sheet:
        from gough_pin.measurement.sheet import make_sheet

        sheet = make_sheet(platform, result.poses)
    with output_group():
        write_plan(args.out, result.to_dict(platform_source=str(platform.source)))
        if args.plot:
            from gough_pin.design.plan_plot import plot_plan

            plot_plan(result, platform.geometry, args.plot)
        if sheet is not None:
            from gough_pin.measurement.sheet import write_sheet

            write_sheet(args.sheet, sheet)
    print(result.summary())
    print(f"wrote {args.out}" + (f" and {args.plot}" if args.plot else "")
          + (f" and the operator's sheet {args.sheet} ({len(sheet.kinds)} steps, the home "
             "pose at the start, middle and end as drift checks)" if sheet else ""))
    return 0
