"""``gough-pin simulate``: the Monte Carlo calibration study of a plan."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

from gough_pin.cli.options import (
    PLATFORM_HELP,
    add_device_options,
    add_estimator_option,
    add_noise_options,
    check_plan_fits,
    check_trials,
    integer,
    noise_of,
    number,
    platform_inputs,
    platform_of,
    prior_arg,
)
from gough_pin.errors import GoughPinError
from gough_pin.io.fileio import check_distinct, output_group, require_suffix
from gough_pin.units import format_length
from gough_pin.viewer.plotting import FIGURE_SUFFIXES

EPILOG = ("example: gough-pin simulate --plan plan.json --trials 1000 --out report.json "
          "--measurements-out measured.csv")


def add_parser(add: Callable[..., argparse.ArgumentParser]) -> argparse.ArgumentParser:
    """Register ``simulate`` with the ``add(name, handler, help)`` of
    :func:`gough_pin.cli.build_parser`."""
    seed = integer(0)
    simulate = add("simulate", cmd_simulate, "Monte Carlo calibration study of a plan")
    simulate.add_argument("--plan", required=True, help="plan JSON with 'poses'")
    simulate.add_argument("--urdf", help=PLATFORM_HELP)
    simulate.add_argument("--trials", type=integer(2), default=1000, help="simulated robots")
    simulate.add_argument("--seed", type=seed, default=0, help="random seed")
    simulate.add_argument("--perturbation", type=number(), default=None,
                          help="half-width of the uniform parameter perturbation [m] (default: "
                          "0.73 %% of the mean leg length, or sqrt(3) x the geometry's "
                          "parameter_std_m: the spread whose std is calibrate's default prior)")
    add_noise_options(simulate)
    add_device_options(simulate)
    add_estimator_option(simulate)
    simulate.add_argument("--prior-std", help="prior std of the parameters [m] used by the "
                          "identification, or 'none' (default: perturbation / sqrt(3), the "
                          "simulated robots' real spread)")
    simulate.add_argument("--out", required=True, help="report JSON to write (.json)")
    simulate.add_argument("--measurements-out",
                          help="also write one simulated measurement CSV (.csv)")
    simulate.add_argument("--sheet", help="simulate this operator's sheet (plan --sheet) "
                          "for --measurements-out: its rows in order, drift checks included "
                          "(column kind kept)")
    simulate.add_argument("--drift", type=number(), default=0.0,
                          help="with --sheet: the legs grow linearly in time by this much [m] "
                          "over the sheet (thermal drift), for the drift check")
    simulate.add_argument("--truth-out", help="where the simulated true geometry goes (.yaml; "
                          "default beside the measurements, or into them when they go to a "
                          "device or FIFO)")
    simulate.add_argument("--plot", help="also write a picture of the per-parameter accuracy "
                          "(.png, .pdf or .svg)")
    simulate.epilog = EPILOG
    return simulate


def cmd_simulate(args: argparse.Namespace) -> int:
    from gough_pin.calibration.monte_carlo import PAPER_FIGURE3_M, monte_carlo
    from gough_pin.io.fileio import write_json_atomic
    from gough_pin.io.plan_file import read_plan
    from gough_pin.measurement.measurements import write_measurements_csv
    from gough_pin.measurement.simulation import simulate_experiments

    check_trials(args.trials, None)
    require_suffix(args.out, (".json",), "--out")
    require_suffix(args.measurements_out, (".csv",), "--measurements-out")
    require_suffix(args.truth_out, (".yaml", ".yml"), "--truth-out")
    require_suffix(args.plot, FIGURE_SUFFIXES, "--plot")
    truth = None
    if args.measurements_out:
        from gough_pin.io.fileio import side_output

        truth = args.truth_out or str(side_output(
            args.measurements_out, str(args.measurements_out).rsplit(".", 1)[0] + ".truth.yaml"))
    from gough_pin.cli import devices as cli_devices

    forward = cli_devices.uses_forward_method(args)
    true_device = cli_devices.true_device_path(truth) if truth and forward else None
    require_suffix(args.sheet, (".csv",), "--sheet")
    if args.drift and not args.sheet:
        raise GoughPinError("--drift simulates drift over an operator's sheet: give --sheet")
    if args.truth_out and not args.measurements_out:
        raise GoughPinError("--truth-out is where the true robot of --measurements-out goes: "
                            "give --measurements-out")
    if args.sheet and not args.measurements_out:
        raise GoughPinError("--sheet simulates the sheet's experiment into --measurements-out: "
                            "give --measurements-out")
    check_distinct({**platform_inputs(args), "--plan": args.plan, "--targets": args.targets,
                    "--sheet": args.sheet},
                   {"--out": args.out, "--measurements-out": args.measurements_out,
                    "true geometry": truth, "true device": true_device, "--plot": args.plot})
    platform = platform_of(args)
    poses, payload = read_plan(args.plan)
    check_trials(args.trials, len(poses))
    check_plan_fits(platform, poses, payload, args.plan)
    from gough_pin.measurement.prior import check_perturbation

    args.perturbation = check_perturbation(platform.geometry, args.perturbation,
                                           explicit_prior=args.prior_std is not None)
    sheet = None
    if args.sheet:  # read (and refused) before the Monte Carlo, not after it
        from gough_pin.measurement.measurements import check_reading_range
        from gough_pin.measurement.sheet import read_sheet

        sheet = read_sheet(args.sheet)
        check_reading_range(platform.geometry, sheet.readings, f"sheet file {args.sheet}")
    noise = noise_of(args)
    prior = "perturbation" if args.prior_std is None else prior_arg(args.prior_std)
    device = cli_devices.device_of(args)
    if device is not None:
        cli_devices.refuse_unsupported(args, "simulate")
        cli_devices.refuse_known_unknowns(args, "simulate")
        return cli_devices.simulate(args, platform, device, poses, noise, prior, truth)
    result = monte_carlo(platform, poses, trials=args.trials, seed=args.seed,
                         perturbation_m=args.perturbation, noise=noise, prior_std_m=prior,
                         estimator=args.estimator)
    report = result.to_dict()
    if result.failed_trials:
        print(f"warning: {result.failed_trials} of {result.trials} trials failed (a simulated "
              "robot could not reach the commanded readings, or its fit did not converge); the "
              f"statistics are over the other {result.completed_trials}", file=sys.stderr)
    from gough_pin.measurement.covariance import estimate_covariance

    report["estimator"] = args.estimator
    report["predicted_covariance_m2"] = estimate_covariance(
        platform.geometry, poses, noise, result.prior_std, estimator=args.estimator).tolist()
    if result.prior_std is not None:
        from gough_pin.measurement.identifiability import identifiability

        analysis = identifiability(platform.geometry, poses, result.prior_std, noise,
                                   estimator=args.estimator)
        report["identifiability"] = analysis.as_dict()
        print(analysis.summary())
    if result.after_mean > result.before_mean:
        print("warning: the calibration makes the parameters worse on average "
              f"({result.after_mean:.3g} m after vs {result.before_mean:.3g} m before): the "
              "poses cannot identify the full model; calibrate with a prior (--prior-std)",
              file=sys.stderr)
    report["paper_figure3_m"] = PAPER_FIGURE3_M
    report["plan"] = str(args.plan)
    if args.measurements_out:
        if sheet is not None:  # the sheet's experiment: its rows in order, drift checks
            from gough_pin.measurement.sheet import simulate_sheet

            one = simulate_sheet(platform, sheet, seed=args.seed + 1,
                                 perturbation_m=args.perturbation, noise=noise,
                                 drift_m=args.drift)
        else:
            one = simulate_experiments(platform.geometry, poses, 1, seed=args.seed + 1,
                                       perturbation_m=args.perturbation, noise=noise)
        true_geometry = platform.geometry.with_parameters(one.true_parameters[0])
        report["simulated_measurements"] = {"csv": str(args.measurements_out),
                                            "true_geometry": truth}
    with output_group():
        write_json_atomic(args.out, report)
        if args.measurements_out:
            true_geometry.to_yaml(truth)
            write_measurements_csv(args.measurements_out, one.measured_poses[0],
                                   one.readings[0], kinds=getattr(one, "kinds", None))
        if args.plot:
            from gough_pin.calibration.figures import plot_monte_carlo

            plot_monte_carlo(result, args.plot)
    print(f"Monte Carlo, {result.trials} trials x {result.n_poses} poses: mean |parameter "
          f"error| {format_length(result.before_mean)} before calibration, "
          f"{format_length(result.after_mean)} after (std {format_length(result.after_std)})")
    if args.measurements_out:
        print(f"wrote simulated measurements {args.measurements_out} (true robot in {truth})")
    print(f"wrote {args.out}" + (f" and {args.plot}" if args.plot else ""))
    return 0
