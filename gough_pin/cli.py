"""The ``gough-pin`` command line: urdf, import, summary, plan, simulate, calibrate, view.

Every subcommand prints a one-line error and exits 2 on bad input (``--debug`` shows the
traceback); every output file is written atomically.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
from collections.abc import Callable, Sequence

import numpy as np

import gough_pin
from gough_pin.errors import GoughPinError
from gough_pin.fileio import check_distinct, output_group, require_suffix
from gough_pin.plotting import FIGURE_SUFFIXES
from gough_pin.units import format_length

EPILOG_EXAMPLES = {
    "urdf": "example: gough-pin urdf --geometry urdf/gough.yaml --out my_robot.urdf",
    "summary": "example: gough-pin summary --urdf urdf/gough.urdf",
    "import": "example: gough-pin import --urdf my_hexapod.urdf --closures "
              "my_hexapod.closures.yaml --out my_hexapod.yaml",
    "plan": "example: gough-pin plan -n 18 --candidates random:10000 --out plan.json",
    "simulate": "example: gough-pin simulate --plan plan.json --trials 1000 --out report.json "
                "--measurements-out measured.csv",
    "calibrate": "example: gough-pin calibrate --measurements measured.csv --out calibrated.urdf",
    "view": "example: gough-pin view --plan plan.json --html plan.html",
    "compare": "example: gough-pin compare --candidates corners --trials 1000 --out cmp.json",
    "predict": "example: gough-pin predict --model calibrated.urdf --readings r.csv "
               "--out predicted.csv",
    "accuracy": "example: gough-pin accuracy --counts 8:80:4 --out acc.json --plot acc.png",
}


def _platform(args: argparse.Namespace) -> gough_pin.Platform:
    return gough_pin.load_platform(getattr(args, "urdf", None))


def _platform_inputs(args: argparse.Namespace) -> dict[str, object]:
    """The files that ``--urdf`` reads (the URDF and its side file, or a geometry YAML)."""
    from gough_pin.urdf import side_file_path

    path = getattr(args, "urdf", None)
    if path is None:
        return {}
    files: dict[str, object] = {"--urdf": path}
    if str(path).lower().endswith(".urdf"):
        files["its side file"] = side_file_path(path)
    return files


def _candidates(args: argparse.Namespace, platform: gough_pin.Platform) -> object:
    """``--candidates`` as given, or, with ``--units``, the candidates made here so that a
    CSV's unitless columns are read in those units (same seed and stroke margin as the
    planner would use)."""
    if getattr(args, "units", None) is None:
        return args.candidates
    from gough_pin.csv_table import parse_units
    from gough_pin.design.planner import DEFAULT_STROKE_MARGIN, make_candidates

    return make_candidates(platform, args.candidates, seed=getattr(args, "seed", 0),
                           stroke_margin=getattr(args, "stroke_margin", DEFAULT_STROKE_MARGIN),
                           units=parse_units(args.units))


def _noise(args: argparse.Namespace) -> object:
    from gough_pin.calibration.simulation import NoiseModel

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


def cmd_urdf(args: argparse.Namespace) -> int:
    from gough_pin.fileio import side_output
    from gough_pin.geometry import Geometry
    from gough_pin.urdf import side_file_path, write_urdf

    require_suffix(args.out, (".urdf",), "--out")
    check_distinct({"--geometry": args.geometry},
                   {"--out": args.out, "side file": side_output(args.out,
                                                                 side_file_path(args.out))})
    geometry = Geometry.from_yaml(args.geometry)
    with output_group():
        urdf, side = write_urdf(geometry, args.out)
    print(f"wrote {urdf} and {side}")
    return 0


def cmd_import(args: argparse.Namespace) -> int:
    import warnings

    from gough_pin.model_import import import_urdf, write_geometry_yaml
    from gough_pin.units import format_length
    from gough_pin.urdf import side_file_path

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


def cmd_summary(args: argparse.Namespace) -> int:
    from gough_pin.design.candidates import corner_poses
    from gough_pin.geometry import POSE_COORDINATES
    from gough_pin.units import format_length

    platform = _platform(args)
    g = platform.geometry
    print(platform)
    stroke = g.stroke_m
    print(f"length scale (mean home leg) {format_length(platform.length_scale_m)}, stroke "
          f"{format_length(stroke)} ({format_length(g.reading_range[0], stroke)} .. "
          f"{format_length(g.reading_range[1], stroke)})")
    if g.parameter_std_m is not None:
        print(f"manufacturing tolerance (prior std) {format_length(g.parameter_std_m.max())}")
    from gough_pin.workspace_extremes import optimised_extents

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
    result = plan_bayesian(platform, n, _candidates(args, platform), method=args.method,
                           seed=args.seed, allow_repeats=args.allow_repeats,
                           stroke_margin=args.stroke_margin, noise=_noise(args),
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
    check_distinct({**_platform_inputs(args), "--candidates": candidates_file,
                    "--targets": args.targets}, {"--out": args.out, "--plot": args.plot,
                                                 "--sheet": args.sheet})
    _check_plan_size(f"-n {args.n:,}", args.n)
    from gough_pin.design.planner import plan  # after the size check: cvxpy takes a second
    from gough_pin.plan_file import write_plan

    platform = _platform(args)
    candidates = _candidates(args, platform)
    n = args.n
    if args.target_std is not None:
        from gough_pin.design.sizing import smallest_n

        reached = smallest_n(platform, args.target_std, candidates=candidates,
                             criterion=args.criterion, allow_repeats=args.allow_repeats,
                             noise=_noise(args))
        n = reached.n_poses
        print(f"{n} poses reach a predicted mean parameter std of "
              f"{format_length(reached.mean_parameter_std_m)} <= "
              f"{format_length(args.target_std)} (pose error over the workspace "
              f"{format_length(reached.pose_error_m)})")
    from gough_pin.cli_devices import device_of, forward_options

    device = device_of(args)
    if device is not None:
        from gough_pin.cli_devices import refuse_unsupported

        refuse_unsupported(args, "plan")
    if args.bayesian or args.after:
        return _plan_bayesian_cli(args, platform, n, device is not None)
    result = plan(platform, n=n, candidates=candidates, method=args.method,
                  criterion=args.criterion, seed=args.seed, allow_repeats=args.allow_repeats,
                  solver=args.solver, n_starts=args.n_starts, stroke_margin=args.stroke_margin,
                  information=args.information, device=device,
                  encoder_gains=forward_options(args)["encoder_gains"],
                  noise=_noise(args) if device is not None else None,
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


def cmd_simulate(args: argparse.Namespace) -> int:
    from gough_pin.calibration.monte_carlo import PAPER_FIGURE3_M, monte_carlo
    from gough_pin.calibration.simulation import simulate_experiments
    from gough_pin.fileio import write_json_atomic
    from gough_pin.measurements import write_measurements_csv
    from gough_pin.plan_file import read_plan

    _check_trials(args.trials, None)
    require_suffix(args.out, (".json",), "--out")
    require_suffix(args.measurements_out, (".csv",), "--measurements-out")
    require_suffix(args.truth_out, (".yaml", ".yml"), "--truth-out")
    require_suffix(args.plot, FIGURE_SUFFIXES, "--plot")
    truth = None
    if args.measurements_out:
        from gough_pin.fileio import side_output

        truth = args.truth_out or str(side_output(
            args.measurements_out, str(args.measurements_out).rsplit(".", 1)[0] + ".truth.yaml"))
    from gough_pin import cli_devices

    forward = cli_devices.uses_forward_method(args)
    true_device = cli_devices.true_device_path(truth) if truth and forward else None
    require_suffix(args.sheet, (".csv",), "--sheet")
    if args.drift and not args.sheet:
        raise GoughPinError("--drift simulates drift over an operator's sheet: give --sheet")
    if args.sheet and not args.measurements_out:
        raise GoughPinError("--sheet simulates the sheet's experiment into --measurements-out: "
                            "give --measurements-out")
    check_distinct({**_platform_inputs(args), "--plan": args.plan, "--targets": args.targets,
                    "--sheet": args.sheet},
                   {"--out": args.out, "--measurements-out": args.measurements_out,
                    "true geometry": truth, "true device": true_device, "--plot": args.plot})
    platform = _platform(args)
    poses, payload = read_plan(args.plan)
    _check_trials(args.trials, len(poses))
    check_plan_fits(platform, poses, payload, args.plan)
    from gough_pin.measurement.prior import check_perturbation

    args.perturbation = check_perturbation(platform.geometry, args.perturbation,
                                           explicit_prior=args.prior_std is not None)
    sheet = None
    if args.sheet:  # read (and refused) before the Monte Carlo, not after it
        from gough_pin.measurements import check_reading_range
        from gough_pin.sheet import read_sheet

        sheet = read_sheet(args.sheet)
        check_reading_range(platform.geometry, sheet.readings, f"sheet file {args.sheet}")
    noise = _noise(args)
    prior = "perturbation" if args.prior_std is None else _prior_arg(args.prior_std)
    device = cli_devices.device_of(args)
    if device is not None:
        cli_devices.refuse_unsupported(args, "simulate")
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
        from gough_pin.calibration.identifiability import identifiability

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
            from gough_pin.sheet import simulate_sheet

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


def cmd_calibrate(args: argparse.Namespace) -> int:
    from gough_pin.calibration.identifiability import identifiability
    from gough_pin.calibration.identification import MIN_POSES, distinct_pose_count
    from gough_pin.calibration.report import calibration_report
    from gough_pin.calibration.validation import validated_identify
    from gough_pin.errors import PoorFitError
    from gough_pin.fileio import write_json_atomic
    from gough_pin.urdf import write_urdf

    require_suffix(args.out, (".urdf",), "--out")
    require_suffix(args.plot, FIGURE_SUFFIXES, "--plot")
    from gough_pin import cli_devices

    files = cli_devices.calibration_files(args.out)  # all into --out if it is /dev/null
    yaml_path, report_path = files["calibrated geometry"], files["report"]
    check_distinct({**_platform_inputs(args), "--measurements": args.measurements,
                    "--targets": args.targets, "--plan": args.plan},
                   {**files, "--plot": args.plot})
    _check_calibration_rows(args.measurements)
    platform = _platform(args)
    noise = _noise(args)
    prior = "geometry" if args.prior_std is None else _prior_arg(args.prior_std)
    device = cli_devices.device_of(args)
    if device is not None:
        cli_devices.refuse_unsupported(args, "calibrate")
        return cli_devices.calibrate(args, platform, device, noise, prior)
    from gough_pin.csv_table import parse_units
    from gough_pin.sheet import read_fit_rows

    rows = read_fit_rows(args.measurements, platform.geometry, parse_units(args.units), noise)
    poses, readings, lines, drift = rows.poses, rows.readings, rows.lines, rows.drift
    announce_long_fit(len(poses))
    result, validation = validated_identify(platform, poses, readings, noise=noise,
                                            prior_std_m=prior, holdout=args.holdout,
                                            seed=args.seed, estimator=args.estimator,
                                            first_line=lines)
    if validation.poor and not args.accept_poor_fit:
        raise PoorFitError(
            f"{args.measurements}: the fit is implausible under the noise model (chi2/dof "
            f"{validation.chi2 / validation.dof:.3g}, p = {validation.p_value:.2g}); "
            f"{validation.diagnosis}{rows.drift_note()}; nothing written (--accept-poor-fit "
            "writes it anyway)")
    analysis = None if result.prior_std_m is None else identifiability(
        platform.geometry, poses, result.prior_std_m, noise, estimator=args.estimator)
    report = calibration_report(platform.geometry, result, str(args.measurements), analysis)
    report["validation"] = validation.as_dict(first_line=lines)
    report["estimator"] = result.estimator
    report["covariance_m2"] = result.covariance_m2.tolist()  # cross-leg terms (GLS) included
    report["text"] += "\n" + validation.summary(first_line=lines)
    if drift is not None:
        report["drift_check"] = drift.as_dict()
        report["text"] += "\n" + drift.summary()
        if drift.drifted:
            report["warnings"].append(drift.summary())
    if validation.poor:
        report["warnings"].append(f"poor fit accepted: {validation.diagnosis}")
    from gough_pin.calibration.validation import too_good_warning

    too_good = too_good_warning(validation.chi2, validation.dof)
    if too_good:
        report["warnings"].append(too_good)
    if validation.dropped:
        report["warnings"].append(
            f"{len(validation.dropped)} pose(s) removed as outliers (group test, robust "
            "start): " + ", ".join(f"line {lines[r]}" for r in validation.dropped))
    report["warnings"].extend(validation.warnings())
    from gough_pin import cli_report

    report["certificate"] = cli_report.inverse_certificate(args, platform, poses, readings,
                                                           result, validation, noise, lines)
    if distinct_pose_count(platform.geometry, poses) == MIN_POSES:
        report["warnings"].append(
            f"exactly {MIN_POSES} distinct poses for {MIN_POSES} parameters per leg: no "
            "redundancy, so the residuals are zero and say nothing about the noise or the fit; "
            "measure more poses")
    for warning in report["warnings"]:
        print(f"warning: {warning}", file=sys.stderr)
    with output_group():
        write_json_atomic(report_path, report)
        result.geometry.to_yaml(yaml_path)
        write_urdf(result.geometry, args.out)
        user_files = cli_devices.write_user_files(platform, result.geometry, files)
        if args.plot:
            from gough_pin.calibration.figures import plot_residuals

            plot_residuals(validation, args.plot, first_line=lines, residuals_m=np.asarray(
                report["certificate"]["residuals"]["values"]))
    print(report["text"])
    print(f"wrote {args.out} (+ {files['side file'].name}), {yaml_path} and {report_path}"
          + (f" and {args.plot}" if args.plot else "") + user_files)
    return 0


def _check_plan_size(request: str, n_poses: int) -> None:
    """Refuse a plan of ``n_poses`` poses that cannot fit (:mod:`gough_pin.resources`)."""
    from gough_pin import resources

    resources.check_fits(request, n_poses, "poses", resources.plan_bytes,
                         cap=resources.MAX_PLAN_POSES)


def _check_trials(trials: int, n_poses: int | None) -> None:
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


def _check_calibration_rows(path: str) -> None:
    """Refuse a measurement file with more rows than fit (counted before it is parsed)."""
    from gough_pin import resources

    rows = resources.count_data_rows(path)
    resources.check_fits(f"--measurements {path} ({rows:,} rows)", rows, "rows",
                         resources.calibration_bytes, cap=resources.MAX_CALIBRATION_ROWS)


def announce_long_fit(rows: int, seconds_per_row: float | None = None) -> None:
    """Before a long, silent fit (read and checked data): a line saying how long to expect
    (when it is about 10 s or more)."""
    from gough_pin import resources

    per_row = resources.CALIBRATION_SECONDS_PER_ROW if seconds_per_row is None \
        else seconds_per_row
    if rows * per_row >= resources.LONG_CALIBRATION_ROWS * resources.CALIBRATION_SECONDS_PER_ROW:
        print(f"calibrate: {rows:,} rows: expect about {rows * per_row:.0f} s",
              file=sys.stderr, flush=True)


def _prior_arg(text: str) -> float | None:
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


def _add_estimator_option(command: argparse.ArgumentParser) -> None:
    command.add_argument("--estimator", default="gls", choices=["gls", "per-leg"],
                         help="gls: joint fit of the 42 parameters with each pose's 6x6 noise "
                         "covariance (the pose noise is shared by the six legs); per-leg: "
                         "Daney's six independent fits")


def _add_device_options(command: argparse.ArgumentParser) -> None:
    from gough_pin.calibration.devices import DEVICE_KINDS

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


def _add_noise_options(command: argparse.ArgumentParser) -> None:
    command.add_argument("--position-noise", type=_number(), default=1e-5,
                         help="pose position noise [m]")
    command.add_argument("--angle-noise-deg", type=_number(), default=0.01,
                         help="pose angle noise [deg]")
    command.add_argument("--reading-noise", type=_number(), default=1e-5,
                         help="leg reading noise [m]")
    command.add_argument("--distribution", default="uniform", choices=["uniform", "gaussian"],
                         help="noise figures are half-widths (uniform) or std (gaussian)")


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
    from gough_pin.plan_file import read_plan
    from gough_pin.viz import PlatformViewer

    require_suffix(args.html, (".html", ".htm"), "--html")
    check_distinct({**_platform_inputs(args), "--plan": args.plan, "--targets": args.targets,
                    "--nominal": args.nominal}, {"--html": args.html})
    platform = _platform(args)
    poses, payload = read_plan(args.plan) if args.plan else (None, {})
    if poses is not None:
        check_plan_fits(platform, poses, payload, args.plan)
    targets = None
    if args.targets:
        from gough_pin.calibration.devices import read_targets

        targets = read_targets(args.targets)
    nominal = None if args.nominal is None else gough_pin.load_platform(args.nominal).geometry
    with PlatformViewer(platform, host=args.host, port=args.port) as viewer:
        if targets is not None:
            viewer.show_targets(targets)
        if args.candidates:
            from gough_pin.design.planner import make_candidates

            viewer.show_poses(_candidates(args, platform).poses if args.units else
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
        from gough_pin import viz_annotations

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


def cmd_accuracy(args: argparse.Namespace) -> int:
    from gough_pin.design.sizing import accuracy_curve
    from gough_pin.fileio import write_json_atomic

    require_suffix(args.out, (".json",), "--out")
    require_suffix(args.plot, FIGURE_SUFFIXES, "--plot")
    check_distinct({**_platform_inputs(args), "--targets": args.targets},
                   {"--out": args.out, "--plot": args.plot})
    try:
        first, last, step = (int(v) for v in args.counts.split(":"))
    except ValueError:
        raise GoughPinError(f"--counts must be FIRST:LAST:STEP, got {args.counts!r}") from None
    if not 7 <= first <= last or step < 1:
        raise GoughPinError(f"--counts {args.counts}: need 7 <= FIRST <= LAST and STEP >= 1")
    _check_plan_size(f"--counts {args.counts}", last)
    planned = 2 * sum(range(first, last + 1, step))  # distinct and with repeats
    from gough_pin import resources

    resources.check_fits(f"--counts {args.counts} ({planned:,} poses planned in all)", planned,
                         "poses planned in all", resources.plan_bytes,
                         cap=10 * resources.MAX_PLAN_POSES)
    platform = _platform(args)
    from gough_pin.cli_devices import device_of, forward_options, refuse_unsupported

    device = device_of(args)  # a measuring device: its forward-method plans and covariance
    if device is not None:
        refuse_unsupported(args, "accuracy")
    curve = accuracy_curve(platform, range(first, last + 1, step),
                           candidates=_candidates(args, platform),
                           criterion=args.criterion, noise=_noise(args), device=device,
                           encoder_gains=forward_options(args)["encoder_gains"])
    with output_group():
        write_json_atomic(args.out, {"platform": str(platform.source), **curve.as_dict()})
        if args.plot:
            from gough_pin.design.sizing_plot import plot_accuracy_curve

            plot_accuracy_curve(curve, args.plot)
    print("   N  distinct: mean std / pose error     with repeats: mean std / pose error")
    by_n = {a.n_poses: a for a in curve.distinct}
    for item in curve.repeats:
        d = by_n.get(item.n_poses)
        left = (f"{format_length(d.mean_parameter_std_m):>10} / {format_length(d.pose_error_m):>10}"
                if d else f"{'-':>10} / {'-':>10}")
        print(f"{item.n_poses:4d}  {left}     {format_length(item.mean_parameter_std_m):>10} / "
              f"{format_length(item.pose_error_m):>10}")
    print(f"wrote {args.out}" + (f" and {args.plot}" if args.plot else ""))
    return 0


def cmd_predict(args: argparse.Namespace) -> int:
    from gough_pin.measurements import read_readings_csv, write_measurements_csv
    from gough_pin.prediction import predict_poses

    require_suffix(args.out, (".csv",), "--out")
    inputs = {"--model": args.model, "--readings": args.readings}
    if str(args.model).lower().endswith(".urdf"):
        from gough_pin.urdf import side_file_path

        inputs["its side file"] = side_file_path(args.model)
    from gough_pin import cli_devices
    from gough_pin.calibration.devices import device_file_path

    if str(args.model).lower().endswith(".urdf"):
        inputs["its device file"] = device_file_path(args.model)
    check_distinct(inputs, {"--out": args.out})
    platform = gough_pin.load_platform(args.model)
    from gough_pin.csv_table import parse_units

    units = parse_units(args.units)
    readings = read_readings_csv(args.readings, platform.geometry, units)
    if cli_devices.predict(platform, str(args.model), readings, args.out, units):
        return 0
    poses = predict_poses(platform, readings)
    write_measurements_csv(args.out, poses, readings, units=units)
    print(f"predicted {len(poses)} poses with {platform.source}; wrote {args.out}")
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from gough_pin.design.compare import (
        compare_methods,
        markdown_table,
        rows_as_dicts,
        validate_methods,
    )
    from gough_pin.fileio import write_json_atomic

    require_suffix(args.out, (".json",), "--out")
    check_distinct(_platform_inputs(args), {"--out": args.out})
    methods = validate_methods([m.strip() for m in args.methods.split(",") if m.strip()])
    _check_plan_size(f"-n {args.n:,}", args.n)
    _check_trials(args.trials, args.n)
    platform = _platform(args)
    rows, _ = compare_methods(platform, args.n, candidates=_candidates(args, platform),
                              methods=methods,
                              trials=args.trials, seed=args.seed, n_starts=args.n_starts)
    if all(row.failed for row in rows):
        from gough_pin.errors import DesignError

        reasons = sorted({row.error for row in rows})
        raise DesignError(f"every method failed, nothing written: {'; '.join(reasons[:3])}"
                          + (f" (and {len(reasons) - 3} other reasons)" if len(reasons) > 3
                             else ""))
    table = markdown_table(rows)
    write_json_atomic(args.out, {"platform": str(platform.source), "rows": rows_as_dicts(rows),
                                 "markdown": table})
    print(table)
    print(f"wrote {args.out}")
    return 0


def _integer(minimum: int, maximum: int | None = None) -> Callable[[str], int]:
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


def _number(positive: bool = False) -> Callable[[str], float]:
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


class _DefaultsFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows ``(default: X)`` where there is a default worth showing (not None / False, and
    not already described in the help text)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if action.default in (None, False, argparse.SUPPRESS) or "default" in text:
            return text
        return super()._get_help_string(action)


def _fraction(text: str) -> float:
    """argparse type: a fraction in [0, 0.5)."""
    value = _number()(text)
    if value >= 0.5:
        raise argparse.ArgumentTypeError(f"must be a fraction in [0, 0.5), got {text}")
    return value


PLATFORM_HELP = "platform URDF or geometry YAML (default: the bundled platform)"
UNITS_HELP = ("units of the CSV's unitless columns: a length and/or an angle unit, e.g. "
              "mm,deg or um (default m,rad; header suffixes such as x_mm win)")
#: The animation is bounded: 1000 frames a segment is already 33 s of video per segment.
MAX_STEPS = 1000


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
                                 epilog=EPILOG_EXAMPLES.get(name),
                                 formatter_class=_DefaultsFormatter)
        command.set_defaults(handler=handler)
        return command

    seed = _integer(0)
    urdf = add("urdf", cmd_urdf, "write the URDF and loop-closure side file of a geometry YAML")
    urdf.add_argument("--geometry", required=True, help="geometry YAML file")
    urdf.add_argument("--out", required=True,
                      help="URDF to write (.urdf; the .closures.yaml side file goes beside it, "
                      "or into it when it is a device or FIFO such as /dev/null)")

    imports = add("import", cmd_import, "identify the geometry of a foreign hexapod URDF (ROS, "
                  "CAD export) and write it as a commented geometry YAML")
    imports.add_argument("--urdf", required=True, help="the hexapod URDF (any convention)")
    imports.add_argument("--closures", help="its loop closures (closed_loop, type: 3d|6d; "
                         "default: <stem>.closures.yaml beside the URDF)")
    imports.add_argument("--out", required=True, help="geometry YAML to write")
    imports.add_argument("--axis-tolerance", type=_fraction, default=1e-3,
                         help="largest gap between a joint's axes, as a fraction of the mean "
                         "leg length")

    summary = add("summary", cmd_summary, "kinematics summary of a platform")
    summary.add_argument("--urdf", help=PLATFORM_HELP)

    plan = add("plan", cmd_plan, "choose N measurement poses")
    plan.add_argument("--urdf", help=PLATFORM_HELP)
    plan.add_argument("-n", type=_integer(1), default=18, help="number of poses")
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
    plan.add_argument("--target-std", type=_number(positive=True),
                      help="choose N: the smallest number of poses whose predicted mean "
                      "parameter std is at most this [m] (overrides -n)")
    _add_noise_options(plan)
    _add_device_options(plan)
    plan.add_argument("--stroke-margin", type=_fraction, default=0.005,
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
    plan.add_argument("--prove-bound", type=_number(), default=0.0, metavar="SECONDS",
                      help="also prove an upper bound of the variance function over the "
                      "continuous workspace by interval branch-and-bound within SECONDS "
                      "(per-leg and joint information); without it the continuous figure is "
                      "a local search's estimate")
    plan.add_argument("--n-starts", type=_integer(1), default=40,
                      help="SQP multistarts (method sqp)")
    plan.add_argument("--seed", type=seed, default=0, help="random seed")
    plan.add_argument("--out", default="plan.json", help="plan file to write (.json)")
    plan.add_argument("--plot", help="also write a picture of the plan (.png, .pdf or .svg)")
    plan.add_argument("--sheet", help="also write the operator's sheet (.csv): the readings "
                      "to command in measurement order, the home pose at the start, middle and "
                      "end as drift checks (column kind = measure / drift)")

    simulate = add("simulate", cmd_simulate, "Monte Carlo calibration study of a plan")
    simulate.add_argument("--plan", required=True, help="plan JSON with 'poses'")
    simulate.add_argument("--urdf", help=PLATFORM_HELP)
    simulate.add_argument("--trials", type=_integer(2), default=1000, help="simulated robots")
    simulate.add_argument("--seed", type=seed, default=0, help="random seed")
    simulate.add_argument("--perturbation", type=_number(), default=None,
                          help="half-width of the uniform parameter perturbation [m] (default: "
                          "0.73 %% of the mean leg length, or sqrt(3) x the geometry's "
                          "parameter_std_m: the spread whose std is calibrate's default prior)")
    _add_noise_options(simulate)
    _add_device_options(simulate)
    _add_estimator_option(simulate)
    simulate.add_argument("--prior-std", help="prior std of the parameters [m] used by the "
                          "identification, or 'none' (default: perturbation / sqrt(3), the "
                          "simulated robots' real spread)")
    simulate.add_argument("--out", required=True, help="report JSON to write (.json)")
    simulate.add_argument("--measurements-out",
                          help="also write one simulated measurement CSV (.csv)")
    simulate.add_argument("--sheet", help="simulate this operator's sheet (plan --sheet) "
                          "for --measurements-out: its rows in order, drift checks included "
                          "(column kind kept)")
    simulate.add_argument("--drift", type=_number(), default=0.0,
                          help="with --sheet: the legs grow linearly in time by this much [m] "
                          "over the sheet (thermal drift), for the drift check")
    simulate.add_argument("--truth-out", help="where the simulated true geometry goes (.yaml; "
                          "default beside the measurements, or into them when they go to a "
                          "device or FIFO)")
    simulate.add_argument("--plot", help="also write a picture of the per-parameter accuracy "
                          "(.png, .pdf or .svg)")

    calibrate = add("calibrate", cmd_calibrate, "identify the 42 parameters from measurements")
    calibrate.add_argument("--measurements", required=True,
                           help="CSV with x,y,z,q1,q2,q3 (or qw,qx,qy,qz),L1..L6 (m, rad; "
                           "--units or header suffixes such as q1_deg, x_mm), or "
                           "L1..L6,p1x,p1y,p1z,... with --device points; an operator sheet's "
                           "kind column (measure/drift) gets its drift rows checked")
    calibrate.add_argument("--urdf", help="nominal platform: " + PLATFORM_HELP)
    calibrate.add_argument("--out", required=True,
                           help="calibrated URDF to write (.urdf; .closures.yaml, .yaml and "
                           ".report.json go beside it, and for a model imported from your own "
                           "URDF also X.user.urdf + X.user.closures.yaml: your URDF with the "
                           "calibrated joint origins, names, meshes and inertias kept; into "
                           "it, one after another, when it is a device or FIFO such as "
                           "/dev/null or /dev/stdout)")
    _add_noise_options(calibrate)
    _add_device_options(calibrate)
    _add_estimator_option(calibrate)
    calibrate.add_argument("--holdout", type=_integer(0), default=0,
                           help="leave this many poses (seeded choice) out of the fit and "
                           "report how well the calibration predicts them")
    calibrate.add_argument("--seed", type=seed, default=0, help="seed of the hold-out choice")
    calibrate.add_argument("--accept-poor-fit", action="store_true",
                           help="write the calibration even when the goodness-of-fit test "
                           "rejects it")
    calibrate.add_argument("--plot", help="also write the residual plot per pose and leg "
                           "(.png, .pdf or .svg)")
    calibrate.add_argument("--units", help=UNITS_HELP)
    calibrate.add_argument("--prior-std", help="manufacturing tolerance: prior std of every "
                           "parameter [m], or 'none' for an unregularized fit (default: the "
                           "geometry's parameter_std_m, else 0.42 %% of the mean leg length: "
                           "the std of simulate's default perturbation, 0.73 %% / sqrt(3))")
    from gough_pin import cli_report

    cli_report.add_calibrate_options(calibrate)

    compare = add("compare", cmd_compare, "compare planning methods: indices, certificate, time "
                  "and Monte Carlo error")
    compare.add_argument("--urdf", help=PLATFORM_HELP)
    compare.add_argument("-n", type=_integer(1), default=18, help="number of poses per plan")
    compare.add_argument("--candidates", default="corners",
                         help="corners | boundary | vertices | random:K | poses.csv, or a "
                         "union with +; corners too few for N fall back to the vertices "
                         "of the feasible set")
    compare.add_argument("--units", help="units of a --candidates CSV's unitless columns, e.g. "
                      "mm,deg (default m,rad; header suffixes such as x_mm win)")
    compare.add_argument("--methods", default="random,detmax,convex,convex-detmax,"
                         "convex-detmax@per-leg,convex-detmax:A,convex-detmax:I,sqp",
                         help="comma-separated methods; method:criterion picks a criterion, "
                         "method@per-leg the per-leg estimator for its Monte Carlo")
    compare.add_argument("--trials", type=_integer(2), default=1000,
                         help="Monte Carlo trials per method")
    compare.add_argument("--n-starts", type=_integer(1), default=40, help="SQP multistarts")
    compare.add_argument("--seed", type=seed, default=0, help="random seed")
    compare.add_argument("--out", required=True, help="JSON to write (.json)")

    accuracy = add("accuracy", cmd_accuracy, "predicted accuracy against the number of poses, "
                   "without and with repeats (no simulation)")
    accuracy.add_argument("--urdf", help=PLATFORM_HELP)
    accuracy.add_argument("--counts", default="8:80:4", help="FIRST:LAST:STEP numbers of poses")
    accuracy.add_argument("--candidates", default="corners",
                          help="corners | boundary | vertices | random:K | poses.csv, or a "
                          "union with +; corners too few for N fall back to the vertices "
                          "of the feasible set")
    accuracy.add_argument("--units", help="units of a --candidates CSV's unitless columns, e.g. "
                      "mm,deg (default m,rad; header suffixes such as x_mm win)")
    accuracy.add_argument("--criterion", default="D", choices=["D", "A", "E", "I"],
                          help="design criterion of each plan")
    _add_noise_options(accuracy)
    _add_device_options(accuracy)
    accuracy.add_argument("--out", required=True, help="JSON to write (.json)")
    accuracy.add_argument("--plot", help="also write the curves (.png, .pdf or .svg)")

    predict = add("predict", cmd_predict, "the poses a (calibrated) model predicts at leg "
                  "readings (forward kinematics), as a measurement CSV")
    predict.add_argument("--model", required=True, help="platform URDF (e.g. a calibrated one) "
                         "or geometry YAML")
    predict.add_argument("--readings", required=True, help="CSV with columns L1..L6 [m]")
    predict.add_argument("--out", required=True, help="CSV to write (.csv): x,y,z,q1,q2,q3 "
                         "(m, rad) and the readings")
    predict.add_argument("--units", help=UNITS_HELP + "; the output is written in them, the "
                         "unit in its header (x_mm, q1_deg)")

    from gough_pin.cli_command import add_command_parser

    add_command_parser(add)

    cli_report.add_report_parser(add, _integer)
    from gough_pin.cli_datums import add_datums_parser

    add_datums_parser(add, _number)

    view = add("view", cmd_view, "meshcat view of a platform and a plan (live or static HTML)")
    view.add_argument("--plan", help="plan JSON to show and animate")
    view.add_argument("--urdf", help=PLATFORM_HELP)
    view.add_argument("--html", help="write a self-contained HTML page (.html) instead of "
                      "serving")
    view.add_argument("--candidates", help="also show candidates: corners | random:K | file.csv")
    view.add_argument("--units", help="units of a --candidates CSV's unitless columns, e.g. "
                      "mm,deg (default m,rad; header suffixes such as x_mm win)")
    view.add_argument("--targets", help="also draw tracker targets on the platform: a targets "
                      "YAML (targets: [[x, y, z], ...], platform frame, m)")
    view.add_argument("--workspace", action="store_true", help="draw the workspace hull")
    view.add_argument("--nominal", help="also draw this model's legs (e.g. the drawing, when "
                      "--urdf is the calibrated model) as green lines where it puts them at "
                      "the same readings, at the displayed pose (use with --no-animate)")
    view.add_argument("--exaggerate", type=_number(positive=True), default=1.0,
                      help="multiply the nominal-vs-drawn differences by this (mm on a metre "
                      "platform are invisible otherwise)")
    view.add_argument("--no-animate", action="store_true", help="no animation through the plan")
    view.add_argument("--steps", type=_integer(1, MAX_STEPS), default=20,
                      help="animation frames per segment")
    view.add_argument("--seconds", type=_number(), help="serve this long, then stop (default: "
                      "until Ctrl-C)")
    view.add_argument("--host", default="127.0.0.1", help="address the live viewer listens on "
                      "(0.0.0.0: every interface, visible to the network)")
    view.add_argument("--port", type=_integer(1, 65535), default=7000,
                      help="first web port to try (the next free one is used)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args))
    except KeyboardInterrupt:  # outputs are staged: nothing half-written is left behind
        print(f"gough-pin {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `gough-pin summary | head -1`: the reader has gone
        with contextlib.suppress(OSError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except (GoughPinError, OSError) as exc:  # bad input, or a file that cannot be written
        if args.debug:
            raise
        from gough_pin.native import one_line  # native library texts span lines

        print(f"gough-pin {args.command}: error: {one_line(exc)}", file=sys.stderr)
        return 2
    except UnicodeDecodeError as exc:
        if args.debug:
            raise
        print(f"gough-pin {args.command}: error: an input file is not text (UTF-8): {exc}",
              file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
