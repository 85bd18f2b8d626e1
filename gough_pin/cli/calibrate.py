"""``gough-pin calibrate``: identify the 42 parameters from measurements."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

import numpy as np

from gough_pin.cli.options import (
    PLATFORM_HELP,
    UNITS_HELP,
    add_device_options,
    add_estimator_option,
    add_noise_options,
    announce_long_fit,
    integer,
    noise_of,
    platform_inputs,
    platform_of,
    prior_arg,
)
from gough_pin.errors import GoughPinError
from gough_pin.io.fileio import check_distinct, output_group, require_suffix
from gough_pin.viewer.plotting import FIGURE_SUFFIXES

EPILOG = "example: gough-pin calibrate --measurements measured.csv --out calibrated.urdf"


def add_parser(add: Callable[..., argparse.ArgumentParser]) -> argparse.ArgumentParser:
    """Register ``calibrate`` with the ``add(name, handler, help)`` of
    :func:`gough_pin.cli.build_parser`."""
    seed = integer(0)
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
    add_noise_options(calibrate)
    add_device_options(calibrate)
    add_estimator_option(calibrate)
    calibrate.add_argument("--holdout", type=integer(0), default=0,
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
    from gough_pin.cli import report as cli_report

    cli_report.add_calibrate_options(calibrate)
    calibrate.epilog = EPILOG
    return calibrate


def cmd_calibrate(args: argparse.Namespace) -> int:
    from gough_pin.calibration.identification import MIN_POSES, distinct_pose_count
    from gough_pin.calibration.report import calibration_report
    from gough_pin.calibration.validation import validated_identify
    from gough_pin.errors import PoorFitError
    from gough_pin.io.fileio import write_json_atomic
    from gough_pin.kinematics.urdf import write_urdf
    from gough_pin.measurement.identifiability import identifiability

    require_suffix(args.out, (".urdf",), "--out")
    require_suffix(args.plot, FIGURE_SUFFIXES, "--plot")
    from gough_pin.cli import devices as cli_devices

    files = cli_devices.calibration_files(args.out)  # all into --out if it is /dev/null
    yaml_path, report_path = files["calibrated geometry"], files["report"]
    check_distinct({**platform_inputs(args), "--measurements": args.measurements,
                    "--targets": args.targets, "--plan": args.plan},
                   {**files, "--plot": args.plot})
    if args.seed != 0 and args.holdout == 0:
        raise GoughPinError("--seed chooses the --holdout poses: without --holdout there is "
                            "no choice to seed")
    _check_calibration_rows(args.measurements)
    platform = platform_of(args)
    noise = noise_of(args)
    prior = "geometry" if args.prior_std is None else prior_arg(args.prior_std)
    device = cli_devices.device_of(args)
    if device is not None:
        cli_devices.refuse_unsupported(args, "calibrate")
        return cli_devices.calibrate(args, platform, device, noise, prior)
    from gough_pin.io.csv_table import parse_units
    from gough_pin.measurement.sheet import read_fit_rows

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

    too_good = too_good_warning(validation.chi2, validation.dof,
                                None if validation.checks is None else validation.checks.fit)
    if too_good:
        report["warnings"].append(too_good)
    if validation.dropped:
        report["warnings"].append(
            f"{len(validation.dropped)} pose(s) removed as outliers (group test, robust "
            "start): " + ", ".join(f"line {lines[r]}" for r in validation.dropped))
    report["warnings"].extend(validation.warnings(lines))
    from gough_pin.cli import report as cli_report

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


def _check_calibration_rows(path: str) -> None:
    """Refuse a measurement file with more rows than fit (counted before it is parsed)."""
    from gough_pin import resources

    rows = resources.count_data_rows(path)
    resources.check_fits(f"--measurements {path} ({rows:,} rows)", rows, "rows",
                         resources.calibration_bytes, cap=resources.MAX_CALIBRATION_ROWS)
