"""The measuring-device side of the command line (``--device points``, ``--device-frame
unknown``): calibrate, simulate and predict by the forward method.

Kept apart from :mod:`gough_pin.cli` (which parses the options and calls these) so that the
inverse-method commands read as before.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from gough_pin.cli.options import forward_options
from gough_pin.errors import GoughPinError
from gough_pin.io.fileio import output_group, write_json_atomic
from gough_pin.kinematics.geometry import Geometry
from gough_pin.kinematics.platform import Platform
from gough_pin.measurement.devices import (
    Device,
    device_file_path,
    read_encoder_gains,
    write_device,
)
from gough_pin.measurement.instruments import device_kinds, read_device
from gough_pin.measurement.simulation import NoiseModel
from gough_pin.pose import FloatArray
from gough_pin.units import format_length


def device_of(args: argparse.Namespace) -> Device | None:
    """The device the options ask for; ``None`` for today's inverse method (pose device in the
    base frame, no encoder gains)."""
    kind = getattr(args, "device", "pose")
    device = device_kinds()[kind].from_cli(getattr(args, "targets", None))
    from gough_pin.cli.options import DEFAULT_ANGLE_NOISE_DEG

    if "rad" not in device.row_units and getattr(
            args, "angle_noise_deg", DEFAULT_ANGLE_NOISE_DEG) != DEFAULT_ANGLE_NOISE_DEG:
        raise GoughPinError(f"--angle-noise-deg: a {kind} device measures no angles (its rows "
                            "are lengths, with --position-noise); leave it out")
    if getattr(args, "targets_known", False) and not device.platform_unknown_names:
        raise GoughPinError(f"--targets-known is for --device points (a {kind} device has no "
                            "targets)")
    return device if uses_forward_method(args) else None


def refuse_known_unknowns(args: argparse.Namespace, command: str) -> None:
    """The device Monte Carlo (:func:`~gough_pin.calibration.device_experiments.
    device_monte_carlo`) identifies the device frame and the targets: refuse, with one line,
    ``--device-frame known`` / ``--targets-known`` for the commands that run it."""
    options = forward_options(args)
    frame = "--device-frame known" if getattr(args, "device_frame", None) else \
        "a known device frame (the pose device's default: give --device-frame unknown)"
    for option, known in ((frame, not options["device_frame_unknown"]),
                          ("--targets-known", getattr(args, "targets_known", False))):
        if known:
            raise GoughPinError(f"{command} with a measuring device: {option} is not supported "
                                "(the device Monte Carlo identifies the device frame and the "
                                "targets); leave it out")


#: Options of the inverse method's path that a measuring device does not honour (yet), by
#: command: (option, attribute, its default, why).  A device run with one of them set is
#: refused, never run with the option silently ignored.
DEVICE_UNSUPPORTED: dict[str, tuple[tuple[str, str, object, str], ...]] = {
    "plan": (("--prove-bound", "prove_bound", 0.0, "the proven bound covers the pose "
              "instrument's per-leg and joint information only"),
             ("--information", "information", None, "a device plan is always on its own "
              "forward-method information"),
             ("--estimator", "estimator", None, "a device plan is always on its own "
              "forward-method information"),
             ("--solver", "solver", "auto", "the device information has its own relaxation "
              "(Newton + multiplicative, KW-certified)"),
             ("--n-starts", "n_starts", 40, "a device plan has no sqp method"),
             ("--target-std", "target_std", None, "the sizing predicts the pose instrument's "
              "accuracy; give -n")),
    "simulate": (("--estimator", "estimator", "gls", "a device is fitted by the forward "
                  "method"),),
    "calibrate": (("--estimator", "estimator", "gls", "a device is fitted by the forward "
                   "method"),),
}


def refuse_unsupported(args: argparse.Namespace, command: str) -> None:
    """Refuse, with one line, an option :data:`DEVICE_UNSUPPORTED` lists for ``command``."""
    kind = getattr(args, "device", "pose")
    own = device_kinds()[kind].cli_unsupported(command)  # the instrument's own refusals
    for option, attribute, default, why in (*own, *DEVICE_UNSUPPORTED.get(command, ())):
        value = getattr(args, attribute, default)
        if value != default and value is not None and value is not False:
            frame = " --device-frame unknown" if device_kinds()[kind].has_frame and \
                forward_options(args)["device_frame_unknown"] else ""
            raise GoughPinError(f"{option} is not supported with a measuring device "
                                f"(--device {getattr(args, 'device', 'pose')}{frame}): {why}; "
                                "leave it out")


def calibrate(args: argparse.Namespace, platform: Platform, device: Device,
              noise: NoiseModel, prior: object) -> int:
    """``gough-pin calibrate`` for a measuring device (forward method), validated as the pose
    fit is (:func:`~gough_pin.calibration.validation.validated_forward_identify`): outlier
    poses (tracker shots) removed and named by CSV line, one poor-fit threshold."""
    from gough_pin.calibration.validation import (
        holdout_rows,
        redundancy_warning,
        row_line,
        too_good_warning,
        validated_forward_identify,
    )
    from gough_pin.errors import PoorFitError
    from gough_pin.kinematics.urdf import write_urdf
    from gough_pin.measurement.forward_model import ForwardModel

    files = calibration_files(args.out)
    from gough_pin.io.csv_table import parse_units
    from gough_pin.measurement.sheet import check_kinds, fitted_rows

    units = parse_units(getattr(args, "units", None))
    _check_device_rows(args, device)
    # the instrument reads its own CSV; the device comes back bound to the rows (stations)
    readings, rows, table, device = device.read_rows(args.measurements, platform.geometry,
                                                     units)
    kinds = table.text["kind"]
    drift = None
    file_lines = np.asarray(table.lines)
    if kinds is not None:  # an operator sheet's run: check the repeats, fit each pose once
        kinds = check_kinds(kinds, table.lines, f"measurement file {args.measurements}")
        drift = device.drift_check(rows, readings, kinds, table.lines, noise)
        keep = fitted_rows(kinds, len(kinds))
        rows, readings, file_lines = rows[keep], readings[keep], file_lines[keep]
        device = device.take(keep)
    fit_rows, held_rows = holdout_rows(len(readings), args.holdout, args.seed,
                                       keep_at_least=2)
    from gough_pin import resources
    from gough_pin.cli.options import announce_long_fit

    announce_long_fit(len(readings), resources.DEVICE_SECONDS_PER_ROW)
    held_mask = np.zeros(len(readings), dtype=bool)
    held_mask[held_rows] = True
    first_line = [int(line) for line in file_lines]  # every fitted row's line in the file
    fit, checks, diagnosis = validated_forward_identify(
        platform.geometry, device, readings, rows, noise, held_out=held_mask,
        first_line=first_line, prior_std_m=prior, **forward_options(args))
    gof = checks.fit
    p_value = gof.p_value
    poor = checks.refused
    check_device_data(fit, readings[fit_rows], platform, prior is None, args.measurements,
                      labels=device.take(fit_rows).row_labels)
    warnings = []
    too_good = too_good_warning(gof.chi2, gof.dof, gof)
    if too_good:
        warnings.append(too_good)
    used = len(fit_rows) - len(checks.removed)
    records = "poses" if device.records_are_poses else f"{device.record_noun}s"
    lines = [f"forward-method calibration ({device.kind} device, "
             f"{used} {records}, {len(fit.theta)} unknowns, gauge {fit.gauge_dimension}, "
             f"rank {fit.rank}): residual rms {format_length(fit.residual_rms)}, chi2 "
             f"{gof.chi2:.4g} for {gof.dof:.1f} degrees of freedom (data and prior; "
             f"{gof.effective_parameters:.1f} effective parameters, p = {p_value:.2g}), "
             f"{fit.iterations} iterations"]
    from gough_pin.calibration.validation import part_figures

    if part_figures(gof):
        lines.append(f"  chi2 {part_figures(gof)}")
    if checks.removed:
        listed = ", ".join(f"line {row_line(g, first_line)}" for g in checks.removed)
        lines.append(f"outlier {device.record_noun}s removed: {listed}")
        warnings.append(f"{len(checks.removed)} {device.record_noun}(s) removed as outliers: "
                        f"{listed}")
    if fit.model.layout.gains:
        lines.append("encoder gains [ppm]: " + ", ".join(f"{1e6 * g:.0f}" for g in fit.gains))
    for weak in fit.weak:
        warnings.append(f"not determined by these poses: {weak}")
    weak_records = redundancy_warning(checks, first_line, device.record_noun)
    if weak_records:
        warnings.append(weak_records)
    if checks.moved:
        warnings.append("moved more than 3 prior std from the drawing: " + ", ".join(
            f"{name} ({sigmas:+.1f} sigma)" for name, sigmas in checks.moved)
            + ": the drawing or the data is wrong")
    holdout = {}
    if len(held_rows):
        from gough_pin.calibration.device_experiments import drawing_vector

        labels = device.take(held_rows).row_labels
        model = ForwardModel(platform.geometry, fit.device.with_row_labels(labels),
                             fit.model.layout, "closed-form")
        drawing = drawing_vector(model, device.take(held_rows))
        guess = np.tile(platform.geometry.home_pose, (len(held_rows), 1))
        measured = rows[held_rows]
        calibrated = fit.predict(readings[held_rows], guess, labels=labels)
        before = model.predict(drawing, readings[held_rows], guess)[0]
        after = fit.model.residuals(measured, calibrated)
        drawn = fit.model.residuals(measured, before)
        # each row type in its own unit: a pose device's rotation rows (rad) are never
        # averaged with its position rows (m)
        units_of_rows = np.array(device.row_units)
        position, angle = units_of_rows == "m", units_of_rows == "rad"
        error_after = float(np.sqrt(np.mean(after[:, position] ** 2)))
        error_before = float(np.sqrt(np.mean(drawn[:, position] ** 2)))
        # what a held-out row is depends on the instrument (a pose, a tracker shot, a
        # ballbar distance): the count says so; "poses" only where a row is one pose
        holdout = {"rows": [int(r) for r in held_rows],
                   "lines": [row_line(int(r), first_line) for r in held_rows],
                   "row_kind": device.record_noun, "count": len(held_rows),
                   **({"poses": len(held_rows)} if device.records_are_poses else {}),
                   "rms_after_m": error_after, "rms_drawing_m": error_before}
        what = ("position prediction error" if angle.any() else "prediction error"
                if device.records_are_poses else f"{device.record_noun} error")
        frame = ", in the fitted frame" if device.has_frame else ""
        text = (f"held-out {len(held_rows)} {records}: rms {what} "
                f"{format_length(error_after)} (the drawing{frame}: "
                f"{format_length(error_before)})")
        if angle.any():
            angle_after = float(np.sqrt(np.mean(after[:, angle] ** 2)))
            angle_before = float(np.sqrt(np.mean(drawn[:, angle] ** 2)))
            holdout.update(rms_angle_after_rad=angle_after, rms_angle_drawing_rad=angle_before)
            text += (f"; rms orientation error {1e6 * angle_after:.4g} urad (the drawing: "
                     f"{1e6 * angle_before:.4g} urad)")
        lines.append(text)
        if error_after > error_before:
            warnings.append(f"the calibrated model predicts the held-out {records} worse "
                            "than the drawing: do not use it (more or better poses, a prior)")
    if poor and not args.accept_poor_fit:
        raise PoorFitError(
            f"{args.measurements}: the fit is implausible under the noise model (chi2/dof "
            f"{gof.chi2 / max(gof.dof, 1e-300):.3g}, p = {p_value:.2g}); {diagnosis} (or a "
            "moved target, unmodelled errors); nothing written (--accept-poor-fit writes it "
            "anyway)")
    if poor:
        warnings.append(f"poor fit accepted: {diagnosis}")
    report = {"device": device.kind, "measurements": str(args.measurements),
              "unknowns": list(fit.names), "theta": fit.theta.tolist(),
              "std": fit.std.tolist(), "residual_rms": fit.residual_rms,
              "chi2_per_dof": gof.chi2 / max(gof.dof, 1e-300), "p_value": p_value,
              "dof": gof.dof,
              "validation": checks.as_dict(lambda g: {"row": g,
                                                       "line": row_line(g, first_line)}),
              "gauge_dimension": fit.gauge_dimension, "rank": fit.rank,
              # the frames the fit leaves free (their rigid motions change no reading)
              "gauge_frames": [frame for frame, free in (
                  ("base", fit.model.layout.device_frame),
                  ("platform", fit.model.layout.targets)) if free],
              "encoder_gains": fit.gains.tolist(), "holdout": holdout, "warnings": warnings,
              "text": "\n".join(lines)}
    if drift is not None:
        report["drift_check"] = drift.as_dict()
        lines.append(drift.summary())
        report["text"] = "\n".join(lines)
        if drift.drifted:
            warnings.append(drift.summary())
    from gough_pin.cli.report import forward_certificate

    report["certificate"] = forward_certificate(args, platform, device, readings, rows, fit,
                                                held_rows, noise, prior, first_line)
    for warning in warnings:
        print(f"warning: {warning}", file=sys.stderr)
    device_path = files["device file"]
    with output_group():
        write_json_atomic(files["report"], report)
        fit.geometry.to_yaml(files["calibrated geometry"])
        write_urdf(fit.geometry, args.out)
        write_device(fit.device, device_path, comment=f"from {args.measurements}",
                     encoder_gains=fit.gains)
        user_files = write_user_files(platform, fit.geometry, files)
        if getattr(args, "plot", None):
            _plot_residuals(args.plot, fit, device, readings, rows, checks, first_line,
                            held_rows, lines[0])
    print("\n".join(lines))
    print(f"wrote {args.out} (+ {files['side file'].name}), {files['calibrated geometry']}, "
          f"{device_path.name} and {files['report']}{user_files}"
          + (f" and {args.plot}" if getattr(args, "plot", None) else ""))
    return 0


def _plot_residuals(path: str, fit: object, device: Device, readings: FloatArray,
                    rows: FloatArray, checks: object, first_line: list[int],
                    held_rows: FloatArray, title: str) -> None:
    """``calibrate --plot`` for any instrument: residuals in each row unit and whitened."""
    from gough_pin.calibration.device_figures import plot_device_residuals

    residuals = fit.model.residuals(rows, fit.predict(readings))
    plot_device_residuals(path, residuals, fit.linearized.residual, device.columns,
                          device.row_units, first_line, removed=checks.removed,
                          held_out=[int(r) for r in held_rows],
                          title=title.split(":")[0])


def calibration_files(out: str) -> dict[str, Path]:
    """The files ``calibrate --out X.urdf`` writes, by role: the URDF itself (its name as
    given, ``X.URDF`` stays ``X.URDF``), ``X.closures.yaml``, ``X.yaml``, ``X.report.json``
    (forward method) ``X.device.yaml`` and (a model imported from the user's URDF)
    ``X.user.urdf`` + ``X.user.closures.yaml``; all of them ``--out`` itself when that is a
    device or FIFO (``--out /dev/null`` writes nothing anywhere else)."""
    from gough_pin.io.fileio import side_output
    from gough_pin.kinematics.urdf import side_file_path

    stem = str(out)[:-len(".urdf")]
    derived = {"side file": side_file_path(out), "calibrated geometry": stem + ".yaml",
               "report": stem + ".report.json", "device file": device_file_path(out),
               "user URDF": stem + ".user.urdf", "user closures": stem + ".user.closures.yaml"}
    return {"--out": Path(out), **{role: side_output(out, path)
                                   for role, path in derived.items()}}


def write_user_files(platform: Platform, geometry: Geometry, files: dict[str, Path]) -> str:
    """For a platform imported from the user's URDF: the user's URDF with the calibrated
    joint origins and its closures file (:mod:`gough_pin.kinematics.model_import.write_back`),
    written in the caller's output group; the text naming them for the "wrote" line ("" if none)."""
    if platform.imported is None:
        return ""
    from gough_pin.kinematics.model_import.write_back import write_user_model

    write_user_model(platform.imported, geometry, files["user URDF"], files["user closures"])
    return f" and the user's model {files['user URDF']} (+ {files['user closures'].name})"


def _check_device_rows(args: argparse.Namespace, device: Device) -> None:
    """Refuse a device measurement file with more poses than the forward fit can take
    (:mod:`gough_pin.resources`), counted before it is parsed."""
    from gough_pin import resources
    from gough_pin.measurement.forward_model import ParameterLayout

    options = forward_options(args)
    unknowns = ParameterLayout.for_device(device, options["encoder_gains"],
                                          options["device_frame_unknown"],
                                          options["targets_unknown"]).size
    count = resources.count_data_rows(args.measurements)
    resources.check_fits(
        f"--measurements {args.measurements} ({count:,} poses, {device.kind} device)", count,
        "poses", lambda n: resources.device_calibration_bytes(n, device.rows, unknowns),
        cap=resources.MAX_DEVICE_CALIBRATION_ROWS)


def minimum_device_poses(unknowns: int, rows_per_pose: int) -> int:
    """Fewest distinct poses a forward-method calibration accepts: enough that the data alone
    could determine the gauge-free unknowns (``unknowns / rows_per_pose``, rounded up), and
    never fewer than the inverse method's 7 (each leg has 7 parameters)."""
    from gough_pin.calibration.identification import MIN_POSES

    return max(MIN_POSES, -(-unknowns // rows_per_pose))


def check_device_data(fit: object, readings: FloatArray, platform: Platform, no_prior: bool,
                      source: str, labels: object = None) -> None:
    """Refuse a forward-method calibration the data cannot carry (README, Limits):

    * fewer distinct poses (reading vectors) than :func:`minimum_device_poses`: whatever the
      prior, the result would be the drawing with a few combinations moved;
    * without a prior, a data rank below the gauge-free unknowns: the unregularized fit is
      arbitrary along the missing combinations.

    With a prior and enough poses a rank-deficient set is a legitimate MAP estimate: the
    combinations the data miss stay at the drawing and are reported as warnings."""
    from gough_pin.errors import IdentifiabilityError

    unknowns = len(fit.theta) - fit.gauge_dimension
    rows = fit.model.device.rows
    scale = platform.geometry.stroke_m
    keys = np.round(readings / scale, 9)
    if labels is not None:  # a ballbar: the same readings at another station is another row
        keys = np.column_stack([keys, np.asarray(labels, dtype=float)])
    distinct = int(np.unique(keys, axis=0).shape[0])
    needed = minimum_device_poses(unknowns, rows)
    if distinct < needed:
        raise IdentifiabilityError(
            f"{source}: {distinct} distinct pose(s) (reading vectors) for {unknowns} gauge-free "
            f"unknowns at {rows} measurements a pose: a calibration needs at least {needed} "
            "distinct poses, prior or not (the data fix only "
            f"{fit.rank} of {unknowns} combinations); nothing written")
    if no_prior and fit.rank < unknowns:
        raise IdentifiabilityError(
            f"{source}: the data determine {fit.rank} of the {unknowns} gauge-free unknowns and "
            "there is no prior (--prior-std none): the fit is arbitrary along the others; add "
            "poses with varied orientations or calibrate with the drawing's prior; nothing "
            "written")


def predict(platform: Platform, model_path: str, readings: FloatArray, out: str,
            units: object = None) -> bool:
    """Write the device measurement a calibrated model predicts (in ``units``, a
    :class:`~gough_pin.io.csv_table.Units`; default SI), if the model has a device file;
    ``False`` when it has none (the caller predicts poses)."""
    from gough_pin.io.csv_table import SI

    units = SI if units is None else units
    from gough_pin.measurement.prediction import predict_poses

    path = device_file_path(model_path)
    if not Path(path).exists():
        return False
    device = read_device(path)
    # the robot goes where the true strokes (1 + gain) x reading take it; the device sees that
    poses = predict_poses(platform, readings * (1 + read_encoder_gains(path)))
    count = len(readings)
    index, labels = device.experiment_labels(count)  # a ballbar: at every station
    device = device.with_row_labels(labels)
    rows = device.measure(poses[index])
    device.write_rows(out, readings[index], rows, units=units)
    what = f"the {device.kind} device's view of {count} reading sets"
    if not device.records_are_poses:  # a ballbar: one distance per reading set and station
        what = (f"{len(index)} {device.record_noun}s of the {device.kind} ({count} reading "
                f"sets at each of {len(index) // max(count, 1)} stations)")
    print(f"predicted {what} with {platform.source} and {path.name}; wrote {out}")
    return True


def uses_forward_method(args: argparse.Namespace) -> bool:
    """Whether the options ask for the forward method (a device other than the base-frame
    pose, or encoder gains), before any file is read."""
    options = forward_options(args)
    return getattr(args, "device", "pose") != "pose" or options["device_frame_unknown"] \
        or options["encoder_gains"]


def true_device_path(true_geometry: str) -> str:
    """Where ``simulate`` puts the simulated device beside the true geometry:
    ``m.truth.yaml`` -> ``m.truth.device.yaml``."""
    from gough_pin.io.fileio import side_output

    return str(side_output(true_geometry,
                           str(Path(true_geometry).with_suffix("")) + ".device.yaml"))


def device_holdout_poses(platform: Platform, seed: int) -> FloatArray:
    """The held-out poses the device Monte Carlo scores its predictions at: up to 30 random
    feasible poses away from singularities (as the vertex candidates; near one a rig a
    millimetre off its drawing cannot reach the commanded readings)."""
    from gough_pin.kinematics.workspace_sampling import random_feasible_poses

    drawn = random_feasible_poses(platform, 120, seed=seed + 7)
    home_conditioning = platform.conditioning(platform.geometry.home_pose[None])[0]
    held = drawn[platform.conditioning(drawn) >= 0.5 * home_conditioning][:30]
    return drawn[:30] if len(held) < 10 else held


def simulate(args: argparse.Namespace, platform: Platform, device: Device, poses: FloatArray,
             noise: NoiseModel, prior: object, truth_path: str | None) -> int:
    """``gough-pin simulate`` for a measuring device: forward-method Monte Carlo (``prior``
    as :func:`~gough_pin.calibration.device_experiments.device_monte_carlo` takes it); one
    simulated experiment to ``--measurements-out``, its truth to ``truth_path`` and beside."""
    from gough_pin.calibration.device_experiments import (
        device_monte_carlo,
        perturbed_truth,
        simulate_measurements,
    )

    held = device_holdout_poses(platform, args.seed)
    options = forward_options(args)
    result = device_monte_carlo(platform.geometry, device, poses, held, trials=args.trials,
                                perturbation_m=args.perturbation, noise=noise,
                                encoder_gains=bool(options["encoder_gains"]), seed=args.seed,
                                prior_std_m=prior)
    report = {"device": device.kind, "plan": str(args.plan), **result.as_dict()}
    if result.failed_trials:
        print(f"warning: {result.failed_trials} of {args.trials} trials failed (a simulated "
              "rig could not reach the commanded readings, or its fit did not converge); the "
              f"statistics are over the other {args.trials - result.failed_trials}",
              file=sys.stderr)
    if result.after_mean > result.before_mean:
        print("warning: the calibration makes the parameters worse on average "
              f"({format_length(result.after_mean)} after vs "
              f"{format_length(result.before_mean)} before): these poses cannot identify the "
              "full model with this device (more poses, more targets, a tighter prior)",
              file=sys.stderr)
    truth_files = {}
    if args.measurements_out:
        rng = np.random.default_rng(args.seed + 1)
        truth = perturbed_truth(platform.geometry, device, args.perturbation, rng)
        kinds = None
        if getattr(args, "sheet", None):  # the sheet's rows in order, drift checks included
            from gough_pin.measurement.sheet import read_sheet, simulate_device_sheet

            sheet = read_sheet(args.sheet)
            readings, measured = simulate_device_sheet(truth, sheet, noise, rng,
                                                       getattr(args, "drift", 0.0))
            kinds = sheet.kinds
        else:  # the plan's records (a ballbar: every pose at every station)
            index, labels = device.experiment_labels(len(poses))
            truth = replace(truth, device=truth.device.with_row_labels(labels))
            readings, measured = simulate_measurements(
                truth, platform.inverse_kinematics(poses)[index], poses[index], noise, rng)
        truth_files = {"geometry": str(truth_path), "device": true_device_path(truth_path)}
        report["simulated_measurements"] = {"csv": str(args.measurements_out), **truth_files}
    with output_group():
        write_json_atomic(args.out, report)
        if args.measurements_out:
            truth.geometry.to_yaml(truth_files["geometry"])
            write_device(truth.device, truth_files["device"], comment="simulated truth",
                         encoder_gains=truth.gains)
            truth.device.write_rows(args.measurements_out, readings, measured, kinds)
        if getattr(args, "plot", None):
            from gough_pin.calibration.device_figures import plot_device_monte_carlo

            plot_device_monte_carlo(result, device.kind, args.plot)
    experiment = f"{len(poses)} poses"
    if not device.records_are_poses:  # a ballbar: every pose at every station
        records = len(device.experiment_labels(len(poses))[0])
        experiment += f" ({records} {device.record_noun}s: every pose at each station)"
    error = "prediction error" if device.records_are_poses else f"{device.record_noun} error"
    print(f"{device.kind}-device Monte Carlo, {args.trials} trials x {experiment}: mean "
          f"|parameter error| {format_length(result.before_mean)} before, "
          f"{format_length(result.after_mean)} after (in the truth's gauge); held-out "
          f"{error} {format_length(result.holdout_mean)} (drawing: "
          f"{format_length(float(result.holdout_before_m.mean()))})")
    print(f"wrote {args.out}" + (f" and {args.measurements_out}" if args.measurements_out
                                 else "") + (f" and {args.plot}" if getattr(args, "plot", None)
                                             else ""))
    return 0
