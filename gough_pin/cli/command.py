"""``gough-pin command``: the leg readings to command for desired poses, from a (calibrated)
model, every row checked (see :mod:`gough_pin.calibration.command`).

Refused rows are named by their line in the poses file.  By default one refused row refuses
the whole request (one error listing every refused line, nothing written): a controller fed
a table with holes would skip poses silently.  ``--skip-infeasible`` writes the feasible rows
(each with its input ``line``) and lists the refused ones on stderr.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from gough_pin.errors import GoughPinError, InfeasibleCommandError, PoseError
from gough_pin.io.csv_table import Units, parse_units
from gough_pin.pose import FloatArray
from gough_pin.units import format_length

if TYPE_CHECKING:  # the parser is built before any heavy import (start-up time, Ctrl-C)
    from gough_pin.calibration.command import CommandTable
    from gough_pin.kinematics.geometry import Geometry
    from gough_pin.kinematics.platform import Platform

EPILOG = ("example: gough-pin command --model calibrated.urdf --poses desired.csv --out "
          "readings.csv --correction")
#: Refused lines shown in the error (the count says how many more).
SHOWN_REFUSALS = 20


def add_command_parser(add: Callable[..., argparse.ArgumentParser]) -> argparse.ArgumentParser:
    """Register ``command`` with the ``add(name, handler, help)`` of :func:`cli.build_parser`."""
    command = add("command", cmd_command, "the leg readings to command for desired poses "
                  "(inverse kinematics of a calibrated model), every pose checked")
    command.epilog = EPILOG
    command.add_argument("--model", required=True, help="platform URDF (e.g. a calibrated "
                         "one) or geometry YAML")
    command.add_argument("--poses", required=True, help="CSV of desired poses: x,y,z and "
                         "q1,q2,q3 or qw,qx,qy,qz (units: --units or header suffixes)")
    command.add_argument("--out", required=True, help="CSV to write (.csv): line, the pose, "
                         "L1..L6 [, dL1..dL6] [, predicted accuracy], in --units")
    command.add_argument("--units", help="units of unitless columns, in and out: a length "
                         "and/or an angle unit, e.g. mm,deg (default m,rad)")
    against = command.add_mutually_exclusive_group()
    against.add_argument("--against", help="the drawing (URDF or geometry YAML): also write "
                         "dL1..dL6, calibrated minus drawing readings")
    against.add_argument("--correction", action="store_true", help="dL1..dL6 against the "
                         "nominal parameters recorded in the model's .report.json")
    command.add_argument("--skip-infeasible", action="store_true", help="write the feasible "
                         "rows and list the refused ones (default: refuse the whole file)")
    return command


def _report_path(model: str) -> Path | None:
    return Path(model[:-5] + ".report.json") if model.lower().endswith(".urdf") else None


def _read_report(path: Path) -> dict:
    try:
        report = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise GoughPinError(f"calibration report {path} is not valid JSON: {exc}") from None
    if not isinstance(report, dict):
        raise GoughPinError(f"calibration report {path} is not a JSON mapping")
    return report


def _nominal_from_report(platform: Platform, report: dict, path: Path) -> Geometry:
    """The drawing recorded in a calibration report (its ``nominal_m`` parameters) on the
    calibrated model's stroke, limits and frames."""
    from gough_pin.kinematics.geometry import parameter_names

    try:
        vector = np.array([float(report["parameters"][name]["nominal_m"])
                           for name in parameter_names()])
    except (KeyError, TypeError, ValueError):
        raise GoughPinError(f"--correction: {path} has no nominal parameters (not a report "
                            "of gough-pin calibrate by the inverse method); use --against "
                            "DRAWING") from None
    if not np.isfinite(vector).all():
        raise GoughPinError(f"--correction: {path} holds non-finite nominal parameters")
    return platform.geometry.with_parameters(vector)


def _covariance(report: dict | None) -> FloatArray | None:
    if report is None or "covariance_m2" not in report:
        return None
    try:
        covariance = np.asarray(report["covariance_m2"], dtype=float)
    except (TypeError, ValueError):
        return None
    ok = covariance.shape == (42, 42) and np.isfinite(covariance).all()
    return covariance if ok else None


def unfixed_frames(report: dict | None) -> tuple[str, ...]:
    """The frames a calibration report leaves unfixed (its gauge): ``gauge_frames``, or for a
    report written before that key, what its certificate says the fit identified (a device
    frame: the base frame is free; targets: the platform frame)."""
    if report is None or not report.get("device"):
        return ()
    if isinstance(report.get("gauge_frames"), list):
        return tuple(str(f) for f in report["gauge_frames"])
    instrument = (report.get("certificate") or {}).get("instrument") or {}
    return tuple(frame for frame, keys in (("base", ("device frame", "base-side unknowns")),
                                           ("platform", ("targets", "platform-side unknowns")))
                 if any(str(instrument.get(key, "")).startswith("identified") for key in keys))


def _geometry_covariance(report: dict | None) -> FloatArray | None:
    """The fit's 42 x 42 covariance of the parameters: the inverse method's ``covariance_m2``,
    or the geometry block of a forward-method certificate's covariance over its unknowns."""
    inverse = _covariance(report)
    if inverse is not None or report is None:
        return inverse
    from gough_pin.kinematics.geometry import parameter_names

    try:
        names = list(report["unknowns"])
        covariance = np.asarray(report["certificate"]["covariance"], dtype=float)
        index = [names.index(name) for name in parameter_names()]
        block = covariance[np.ix_(index, index)]
    except (KeyError, TypeError, ValueError, IndexError):
        return None
    return block if np.isfinite(block).all() else None


def _frames_note(report: dict, frames: tuple[str, ...], table: CommandTable) -> str:
    """One line: which frames the calibration leaves free and what was done about them."""
    which = " and ".join(frames)
    free = (f"a {report['device']} calibration does not fix the machine's {which} "
            f"frame{'s' if len(frames) > 1 else ''} (gauge)")
    if table.alignment is None:
        return (f"note: {free}: L1..L6 are in the calibrated model's own frames, which may "
                "differ from the drawing's by a rigid motion; --against DRAWING gives the "
                "correction with it removed")
    moved = ", ".join(f"{f} {format_length(table.alignment.size(f)[0])} / "
                      f"{1e3 * table.alignment.size(f)[1]:.3g} mrad" for f in frames)
    return (f"note: {free}: dL1..dL6 compare the calibrated geometry with the drawing after "
            f"moving th{'ose' if len(frames) > 1 else 'at'} frame{'s' if len(frames) > 1 else ''}"
            f" onto the drawing's (best fit of the anchors, {moved}), so they hold the "
            "geometric correction only; L1..L6 are in the calibrated model's own frames")


def _suffix(name: str, unit: str, si: str) -> str:
    return name if unit == si else f"{name}_{unit}"


def _table_text(lines: np.ndarray, table: CommandTable, units: Units,
                position_std: FloatArray | None, angle_std: FloatArray | None,
                keep: np.ndarray) -> str:
    """The output CSV: one row per kept desired pose, in ``units``."""
    length, angle = units.length_m, units.angle_rad
    lu, au = units.length_name, units.angle_name
    header = ["line", *(_suffix(c, lu, "m") for c in "xyz"),
              *(_suffix(f"q{k}", au, "rad") for k in (1, 2, 3)),
              *(_suffix(f"L{k}", lu, "m") for k in range(1, 7))]
    if table.correction_m is not None:
        header += [_suffix(f"dL{k}", lu, "m") for k in range(1, 7)]
    if position_std is not None:
        header += [_suffix("position_std", lu, "m"), _suffix("angle_std", au, "rad")]
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    for k in keep:
        pose = table.poses[k]
        row = [int(lines[k]), *(pose[:3] / length), *(pose[3:] / angle),
               *(table.readings[k] / length)]
        if table.correction_m is not None:
            row += list(table.correction_m[k] / length)
        if position_std is not None:
            row += [position_std[k] / length, angle_std[k] / angle]
        writer.writerow([row[0], *(repr(float(v)) for v in row[1:])])
    return buffer.getvalue()


def cmd_command(args: argparse.Namespace) -> int:
    import gough_pin
    from gough_pin.calibration.command import command_table, predicted_pose_std
    from gough_pin.io.fileio import check_distinct, output_group, require_suffix, write_text_atomic
    from gough_pin.io.pose_table import read_pose_rows

    require_suffix(args.out, (".csv",), "--out")
    units = parse_units(args.units)
    model = str(args.model)
    report_path = _report_path(model)
    inputs: dict[str, object] = {"--model": args.model, "--poses": args.poses,
                                 "--against": args.against}
    if model.lower().endswith(".urdf"):
        from gough_pin.kinematics.urdf import side_file_path
        from gough_pin.measurement.devices import device_file_path

        inputs.update({"its side file": side_file_path(model), "its report": report_path,
                       "its device file": device_file_path(model)})
    check_distinct(inputs, {"--out": args.out})
    platform = gough_pin.load_platform(args.model)
    report = _read_report(report_path) if report_path and report_path.is_file() else None
    if args.correction and report is None:
        raise GoughPinError(f"--correction needs the model's calibration report "
                            f"{report_path or '<model>.report.json'}; use --against DRAWING")
    drawing = None
    if args.against:
        drawing = gough_pin.load_platform(args.against).geometry
    elif args.correction:
        drawing = _nominal_from_report(platform, report, report_path)
    rows = read_pose_rows(args.poses, (), PoseError, "desired-pose", units=units)
    frames = unfixed_frames(report)
    table = command_table(platform, rows.values, drawing, unfixed_frames=frames)
    refused = table.refused
    if refused.size:
        listed = "; ".join(f"line {rows.lines[k]}: {', '.join(table.violations[k][:2])}"
                           for k in refused[:SHOWN_REFUSALS])
        more = (f"; and {refused.size - SHOWN_REFUSALS} more line(s)"
                if refused.size > SHOWN_REFUSALS else "")
        text = (f"{args.poses}: {refused.size} of {len(rows.lines)} desired pose(s) cannot be "
                f"commanded on {platform.source}: {listed}{more}")
        if not args.skip_infeasible or refused.size == len(rows.lines):
            raise InfeasibleCommandError(
                text + ("" if args.skip_infeasible else
                        "; nothing written (--skip-infeasible writes the others)"),
                rows=tuple(int(k) for k in refused))
        print(f"warning: {text}; skipped", file=sys.stderr)
    keep = np.flatnonzero(table.feasible)
    covariance = _covariance(report)
    position_std = angle_std = None
    if covariance is not None:
        position_std, angle_std = predicted_pose_std(platform, table.poses, covariance)
    with output_group():
        write_text_atomic(args.out, _table_text(rows.lines, table, units, position_std,
                                                angle_std, keep))
    notes = [f"{len(keep)} pose(s) commanded with {platform.source}"]
    if table.correction_m is not None:
        notes.append(_largest_correction(platform, drawing, table, keep, frames,
                                         _geometry_covariance(report)))
    if position_std is not None:
        worst = float(position_std[keep].max())
        notes.append(f"predicted RMS position error {format_length(worst)} at worst (x3 for a "
                     "k = 3 bound)")
    elif frames:  # a pose error in frames no measurement fixed is not defined
        plural = len(frames) > 1
        notes.append(f"no predicted pose accuracy (the {' and '.join(frames)} "
                     f"frame{'s' if plural else ''} of this {report['device']} calibration "
                     f"{'are' if plural else 'is'} free: see the note below)")
    elif report is not None and report.get("device"):  # a forward-method report (e.g. a
        # ballbar): its geometry covariance is in a gauge the device cannot see
        notes.append(f"no predicted accuracy (the model's report is a forward-method "
                     f"calibration with a {report['device']} device: it holds no 42-parameter "
                     "covariance of the base-frame pose)")
    else:
        notes.append("no predicted accuracy (the model has no calibration report with a "
                     "parameter covariance beside it)")
    print("; ".join(notes) + f"; wrote {args.out}"
          + ("" if units.is_si else f" (lengths in {units.length_name}, angles in "
             f"{units.angle_name})"))
    if frames:
        print(_frames_note(report, frames, table))
    return 0


def _largest_correction(platform: Platform, drawing: Geometry, table: CommandTable,
                        keep: np.ndarray, frames: tuple[str, ...],
                        covariance: FloatArray | None) -> str:
    """The note "largest correction against the drawing X (1 sigma Y)": the largest |dL|
    over the kept rows and, with the fit's covariance, its standard deviation there."""
    from gough_pin.calibration.command import correction_std

    magnitude = np.abs(table.correction_m[keep])
    row, leg = np.unravel_index(int(np.argmax(magnitude)), magnitude.shape)
    text = f"largest correction against the drawing {format_length(float(magnitude[row, leg]))}"
    if covariance is not None:
        std = correction_std(platform.geometry.parameter_vector(), drawing,
                             table.poses[keep[row]][None], frames, covariance)[0, leg]
        text += f" (1 sigma {format_length(float(std))}, from the calibration's covariance)"
    return text
