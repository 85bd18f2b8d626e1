"""The measuring-device side of the command line (``--device points``, ``--device-frame
unknown``): calibrate, simulate and predict by the forward method.

Kept apart from :mod:`gough_pin.cli` (which parses the options and calls these) so that the
inverse-method commands read as before.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from gough_pin.calibration.devices import (
    Device,
    PointsDevice,
    PoseDevice,
    device_file_path,
    read_device,
    read_encoder_gains,
    read_targets,
    write_device,
)
from gough_pin.calibration.simulation import NoiseModel
from gough_pin.errors import GoughPinError
from gough_pin.fileio import output_group, write_json_atomic
from gough_pin.platform import Platform
from gough_pin.pose import FloatArray
from gough_pin.units import format_length

#: chi2 p-value below which a device fit is refused as implausible under the noise model.
POOR_FIT_P = 1e-3


def device_of(args: argparse.Namespace) -> Device | None:
    """The device the options ask for; ``None`` for today's inverse method (pose device in the
    base frame, no encoder gains)."""
    kind = getattr(args, "device", "pose")
    if kind == "points":
        if not getattr(args, "targets", None):
            raise GoughPinError("--device points needs --targets T.yaml (targets: [[x, y, z], "
                                "...], platform frame, m)")
        return PointsDevice(read_targets(args.targets))
    if getattr(args, "targets", None):
        raise GoughPinError("--targets is for --device points")
    return PoseDevice() if uses_forward_method(args) else None


def forward_options(args: argparse.Namespace) -> dict[str, bool]:
    """Which unknowns the forward method estimates: the device frame (default: unknown for a
    points device, known for a pose device), the targets, the encoder gains."""
    frame = getattr(args, "device_frame", None)
    unknown = frame == "unknown" if frame is not None else getattr(args, "device", "pose") \
        == "points"
    return {"device_frame_unknown": unknown,
            "targets_unknown": not getattr(args, "targets_known", False),
            "encoder_gains": bool(getattr(args, "encoder_gains", False))}


def _split_holdout(n: int, holdout: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    if holdout == 0:
        return np.arange(n), np.arange(0)
    if holdout >= n - 1:
        raise GoughPinError(f"--holdout {holdout} leaves too few of the {n} poses to fit")
    order = np.random.default_rng(seed).permutation(n)
    return np.sort(order[holdout:]), np.sort(order[:holdout])


def calibrate(args: argparse.Namespace, platform: Platform, device: Device,
              noise: NoiseModel, prior: object) -> int:
    """``gough-pin calibrate`` for a measuring device (forward method)."""
    from scipy.stats import chi2

    from gough_pin.calibration.forward_identification import forward_identify
    from gough_pin.calibration.forward_model import ForwardModel
    from gough_pin.device_measurements import read_points_csv
    from gough_pin.errors import PoorFitError
    from gough_pin.measurements import read_measurements_csv
    from gough_pin.urdf import write_urdf

    stem = str(args.out)[:-5]
    if isinstance(device, PointsDevice):
        readings, rows = read_points_csv(args.measurements, device.n_targets, platform.geometry)
    else:
        rows, readings = read_measurements_csv(args.measurements)
    fit_rows, held_rows = _split_holdout(len(readings), args.holdout, args.seed)
    fit = forward_identify(platform.geometry, device, readings[fit_rows], rows[fit_rows],
                           noise, prior_std_m=prior, **forward_options(args))
    p_value = float(chi2.sf(fit.chi2_per_dof * fit.dof, fit.dof))
    poor = p_value < POOR_FIT_P
    warnings = []
    lines = [f"forward-method calibration ({device.kind} device, "
             f"{len(fit_rows)} poses, {len(fit.theta)} unknowns, gauge {fit.gauge_dimension}, "
             f"rank {fit.rank}): residual rms {format_length(fit.residual_rms)}, chi2/dof "
             f"{fit.chi2_per_dof:.3g} (p = {p_value:.2g}), {fit.iterations} iterations"]
    if fit.model.layout.gains:
        lines.append("encoder gains [ppm]: " + ", ".join(f"{1e6 * g:.0f}" for g in fit.gains))
    for weak in fit.weak:
        warnings.append(f"not determined by these poses: {weak}")
    holdout = {}
    if len(held_rows):
        model = ForwardModel(platform.geometry, fit.device, fit.model.layout, "closed-form")
        drawing = model.initial_vector()
        if model.layout.targets:
            drawing[model.layout.target_slice] = device.targets_m.reshape(-1)
        guess = np.tile(platform.geometry.home_pose, (len(held_rows), 1))
        measured = rows[held_rows]
        calibrated = fit.predict(readings[held_rows], guess)
        before = model.predict(drawing, readings[held_rows], guess)[0]
        error_after = float(np.sqrt(np.mean(fit.model.residuals(measured, calibrated) ** 2)))
        error_before = float(np.sqrt(np.mean(fit.model.residuals(measured, before) ** 2)))
        holdout = {"poses": len(held_rows), "rms_after_m": error_after,
                   "rms_drawing_m": error_before}
        lines.append(f"held-out {len(held_rows)} poses: rms prediction error "
                     f"{format_length(error_after)} (the drawing, in the fitted frame: "
                     f"{format_length(error_before)})")
        if error_after > error_before:
            warnings.append("the calibrated model predicts the held-out poses worse than the "
                            "drawing: do not use it (more or better poses, a prior)")
    if poor and not args.accept_poor_fit:
        raise PoorFitError(
            f"{args.measurements}: the fit is implausible under the noise model (chi2/dof "
            f"{fit.chi2_per_dof:.3g}, p = {p_value:.2g}): wrong noise figures, a moved target "
            "or unmodelled errors; nothing written (--accept-poor-fit writes it anyway)")
    if poor:
        warnings.append(f"poor fit accepted (chi2/dof {fit.chi2_per_dof:.3g})")
    report = {"device": device.kind, "measurements": str(args.measurements),
              "unknowns": list(fit.names), "theta": fit.theta.tolist(),
              "std": fit.std.tolist(), "residual_rms": fit.residual_rms,
              "chi2_per_dof": fit.chi2_per_dof, "p_value": p_value, "dof": fit.dof,
              "gauge_dimension": fit.gauge_dimension, "rank": fit.rank,
              "encoder_gains": fit.gains.tolist(), "holdout": holdout, "warnings": warnings,
              "text": "\n".join(lines)}
    for warning in warnings:
        print(f"warning: {warning}", file=sys.stderr)
    device_path = device_file_path(stem + ".urdf")
    with output_group():
        write_json_atomic(stem + ".report.json", report)
        fit.geometry.to_yaml(stem + ".yaml")
        write_urdf(fit.geometry, stem + ".urdf")
        write_device(fit.device, device_path, comment=f"from {args.measurements}",
                     encoder_gains=fit.gains)
    print("\n".join(lines))
    print(f"wrote {stem}.urdf (+ .closures.yaml), {stem}.yaml, {device_path.name} and "
          f"{stem}.report.json")
    return 0


def output_files(out: str) -> dict[str, object]:
    stem = str(out)[:-5]
    return {"device file": device_file_path(stem + ".urdf")}


def predict(platform: Platform, model_path: str, readings: FloatArray, out: str) -> bool:
    """Write the device measurement a calibrated model predicts, if the model has a device
    file; ``False`` when it has none (the caller predicts poses)."""
    from gough_pin.device_measurements import write_points_csv
    from gough_pin.measurements import write_measurements_csv
    from gough_pin.prediction import predict_poses

    path = device_file_path(model_path)
    if not Path(path).exists():
        return False
    device = read_device(path)
    # the robot goes where the true strokes (1 + gain) x reading take it; the device sees that
    rows = device.measure(predict_poses(platform, readings * (1 + read_encoder_gains(path))))
    if isinstance(device, PointsDevice):
        write_points_csv(out, readings, rows)
    else:
        write_measurements_csv(out, rows, readings)
    print(f"predicted the {device.kind} device's view of {len(rows)} reading sets with "
          f"{platform.source} and {path.name}; wrote {out}")
    return True


def uses_forward_method(args: argparse.Namespace) -> bool:
    """Whether the options ask for the forward method (a device other than the base-frame
    pose, or encoder gains), before any file is read."""
    options = forward_options(args)
    return getattr(args, "device", "pose") == "points" or options["device_frame_unknown"] \
        or options["encoder_gains"]


def true_device_path(true_geometry: str) -> str:
    """Where ``simulate`` puts the simulated device beside the true geometry:
    ``m.truth.yaml`` -> ``m.truth.device.yaml``."""
    return str(Path(true_geometry).with_suffix("")) + ".device.yaml"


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
    from gough_pin.design.candidates import random_feasible_poses
    from gough_pin.device_measurements import write_points_csv
    from gough_pin.measurements import write_measurements_csv

    # held-out poses away from singularities (as the vertex candidates): near one a rig a
    # millimetre off its drawing cannot reach the commanded readings
    drawn = random_feasible_poses(platform, 120, seed=args.seed + 7)
    home_conditioning = platform.conditioning(platform.geometry.home_pose[None])[0]
    held = drawn[platform.conditioning(drawn) >= 0.5 * home_conditioning][:30]
    held = drawn[:30] if len(held) < 10 else held
    options = forward_options(args)
    result = device_monte_carlo(platform.geometry, device, poses, held, trials=args.trials,
                                perturbation_m=args.perturbation, noise=noise,
                                encoder_gains=bool(options["encoder_gains"]), seed=args.seed,
                                prior_std_m=prior)
    report = {"device": device.kind, "plan": str(args.plan), **result.as_dict()}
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
        readings, measured = simulate_measurements(
            truth, platform.inverse_kinematics(poses), poses, noise, rng)
        truth_files = {"geometry": str(truth_path), "device": true_device_path(truth_path)}
        report["simulated_measurements"] = {"csv": str(args.measurements_out), **truth_files}
    with output_group():
        write_json_atomic(args.out, report)
        if args.measurements_out:
            truth.geometry.to_yaml(truth_files["geometry"])
            write_device(truth.device, truth_files["device"], comment="simulated truth",
                         encoder_gains=truth.gains)
            if isinstance(device, PointsDevice):
                write_points_csv(args.measurements_out, readings, measured)
            else:
                write_measurements_csv(args.measurements_out, measured, readings)
    print(f"{device.kind}-device Monte Carlo, {args.trials} trials x {len(poses)} poses: mean "
          f"|parameter error| {format_length(result.before_mean)} before, "
          f"{format_length(result.after_mean)} after (in the truth's gauge); held-out "
          f"prediction error {format_length(result.holdout_mean)} (drawing: "
          f"{format_length(float(result.holdout_before_m.mean()))})")
    print(f"wrote {args.out}" + (f" and {args.measurements_out}" if args.measurements_out
                                 else ""))
    return 0
