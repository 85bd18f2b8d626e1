"""``gough-pin plan``: choose N measurement poses (:mod:`gough_pin.design.planner`)."""

from __future__ import annotations

import argparse
from collections.abc import Callable

import gough_pin
from gough_pin.cli.options import (
    PLATFORM_HELP,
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
from gough_pin.fileio import check_distinct, output_group, require_suffix
from gough_pin.plotting import FIGURE_SUFFIXES
from gough_pin.units import format_length

EPILOG = "example: gough-pin plan -n 18 --candidates random:10000 --out plan.json"


def add_parser(add: Callable[..., argparse.ArgumentParser]) -> argparse.ArgumentParser:
    """Register ``plan`` with the ``add(name, handler, help)`` of
    :func:`gough_pin.cli.build_parser`."""
    seed = integer(0)
    plan = add("plan", cmd_plan, "choose N measurement poses")
    plan.add_argument("--urdf", help=PLATFORM_HELP)
    plan.add_argument("-n", type=integer(1), default=18, help="number of poses")
    plan.add_argument("--candidates", default="corners",
                      help="corners | boundary | vertices | random:K | poses.csv, or a union "
                      "with +; corners too few for N fall back to the vertices of the "
                      "feasible set")
    plan.add_argument("--units", help="units of a --candidates CSV's unitless columns, e.g. "
                      "mm,deg (default m,rad; header suffixes such as x_mm win)")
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
    plan.add_argument("--stroke-margin", type=fraction, default=0.005,
                      help="keep the corner candidates' legs this fraction of the stroke "
                      "from the hard stops")
    plan.add_argument("--information", default="per-leg", choices=["per-leg", "joint"],
                      help="plan on the block-diagonal per-leg information (fast) or on the "
                      "joint information the GLS estimator has (D criterion)")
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
    plan.add_argument("--n-starts", type=integer(1), default=40,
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
    from gough_pin.plan_file import write_plan

    if args.criterion.upper() != "D" or args.prove_bound:
        raise DesignError("--bayesian/--after is Bayesian D (the criterion is D, on the joint "
                          "information; no Kiefer-Wolfowitz certificate to prove): drop "
                          "--criterion/--prove-bound")
    if with_device:
        raise DesignError("--bayesian/--after plan the inverse method (leg readings and "
                          "poses); not with a measuring device")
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
    from gough_pin.plan_file import write_plan

    platform = platform_of(args)
    candidates = candidates_of(args, platform)
    n = args.n
    if args.target_std is not None:
        from gough_pin.design.sizing import smallest_n

        reached = smallest_n(platform, args.target_std, candidates=candidates,
                             criterion=args.criterion, allow_repeats=args.allow_repeats,
                             noise=noise_of(args))
        n = reached.n_poses
        print(f"{n} poses reach a predicted mean parameter std of "
              f"{format_length(reached.mean_parameter_std_m)} <= "
              f"{format_length(args.target_std)} (pose error over the workspace "
              f"{format_length(reached.pose_error_m)})")
    from gough_pin.cli.devices import device_of, forward_options

    device = device_of(args)
    if device is not None:
        from gough_pin.cli.devices import refuse_unsupported

        refuse_unsupported(args, "plan")
    if args.bayesian or args.after:
        return _plan_bayesian_cli(args, platform, n, device is not None)
    result = plan(platform, n=n, candidates=candidates, method=args.method,
                  criterion=args.criterion, seed=args.seed, allow_repeats=args.allow_repeats,
                  solver=args.solver, n_starts=args.n_starts, stroke_margin=args.stroke_margin,
                  information=args.information, device=device,
                  encoder_gains=forward_options(args)["encoder_gains"],
                  noise=noise_of(args) if device is not None else None,
                  prove_bound_s=args.prove_bound)
    sheet = None
    if args.sheet:
        from gough_pin.sheet import make_sheet

        sheet = make_sheet(platform, result.poses)
    with output_group():
        write_plan(args.out, result.to_dict(platform_source=str(platform.source)))
        if args.plot:
            from gough_pin.design.plan_plot import plot_plan

            plot_plan(result, platform.geometry, args.plot)
        if sheet is not None:
            from gough_pin.sheet import write_sheet

            write_sheet(args.sheet, sheet)
    print(result.summary())
    print(f"wrote {args.out}" + (f" and {args.plot}" if args.plot else "")
          + (f" and the operator's sheet {args.sheet} ({len(sheet.kinds)} steps, the home "
             "pose at the start, middle and end as drift checks)" if sheet else ""))
    return 0
