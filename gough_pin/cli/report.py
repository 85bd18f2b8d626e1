"""``gough-pin report``: the calibration certificate (HTML, PDF), and what ``calibrate`` stores
for it (:mod:`gough_pin.calibration.certificate_record`).

Kept apart from :mod:`gough_pin.cli`, which registers the command and calls
:func:`inverse_certificate` / :func:`forward_certificate` from ``calibrate``.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from gough_pin.calibration.certificate_record import certificate_record
from gough_pin.io.fileio import check_distinct, output_group, require_suffix
from gough_pin.pose import FloatArray

EPILOG = ("example: gough-pin report --calibration cal.report.json --out cert.html --out "
          "cert.pdf")
def add_calibrate_options(calibrate: argparse.ArgumentParser) -> None:
    """``calibrate --plan``: the plan the poses came from (recorded for the certificate)."""
    calibrate.add_argument("--plan", help="the plan JSON the measured poses came from: its "
                           "method, indices and certificate go into the report (for "
                           "`gough-pin report`)")


def _calibrate_inputs(args: argparse.Namespace, platform: Any) -> dict[str, Any]:
    from gough_pin.kinematics.urdf import side_file_path

    inputs: dict[str, Any] = {"--measurements": args.measurements}
    urdf = getattr(args, "urdf", None)
    name = "--urdf" if urdf is not None else "bundled platform"
    source = urdf if urdf is not None else str(platform.source)
    if Path(source).is_file():
        inputs[name] = source
        if str(source).lower().endswith(".urdf"):
            inputs[f"{name} side file"] = side_file_path(source)
    for option in ("targets", "plan"):
        if getattr(args, option, None):
            inputs[f"--{option}"] = getattr(args, option)
    return inputs


def inverse_certificate(args: argparse.Namespace, platform: Any, poses: FloatArray,
                        readings: FloatArray, result: Any, validation: Any, noise: Any,
                        lines: Sequence[int]) -> dict[str, Any]:
    """The certificate record of an inverse-method calibration: leg-length residuals (measured
    reading minus the calibrated model's reading at the measured pose) of every pose;
    ``lines``: each pose's line in the measurement file."""
    from gough_pin.kinematics import closed_form

    g = result.geometry
    model = closed_form.readings(poses, g.base_anchors, g.platform_anchors, g.leg_offsets)
    held = [] if validation.holdout is None else list(validation.holdout.rows)
    return certificate_record(
        method="inverse",
        instrument={"kind": "pose", "measures": "platform pose x, y, z, q1, q2, q3 in the base "
                    "frame, and the six leg readings", "method": "inverse (leg-length "
                    "equations)", "estimator": result.estimator},
        noise=noise, nominal=platform.geometry, nominal_source=str(platform.source),
        inputs=_calibrate_inputs(args, platform),
        residual_columns=[f"leg {k + 1}" for k in range(6)],
        residuals=readings - model, residual_units=["m"] * 6, lines=lines,
        held_out=held, plan=getattr(args, "plan", None), prior_std_m=result.prior_std_m)


def _sides(device: Any, options: dict[str, Any]) -> dict[str, str]:
    """What the forward fit identified of the instrument: its frame and targets, or (an
    instrument with no frame: a ballbar) its base-side and platform-side unknowns."""
    if not device.has_frame:
        names = (device.base_unknown_names, device.platform_unknown_names)
        return {f"{side}-side unknowns": f"identified ({group[0]} .. {group[-1]})"
                for side, group in zip(("base", "platform"), names)}
    return {"device frame": "identified" if options["device_frame_unknown"]
            else "known (the base frame)",
            "targets": "identified" if options["targets_unknown"] and
            device.platform_unknown_names else "as drawn"}


def forward_certificate(args: argparse.Namespace, platform: Any, device: Any,
                        readings: FloatArray, rows: FloatArray, fit: Any,
                        held_rows: FloatArray, noise: Any, prior: Any, lines: Sequence[int]
                        ) -> dict[str, Any]:
    """The certificate record of a forward-method calibration (pose or points device):
    residuals measured minus predicted of every pose, the covariance over all unknowns and
    their nominal values; ``lines``: each pose's line in the measurement file."""
    from gough_pin.measurement.prior import resolve_prior

    predicted = fit.predict(readings)
    residuals = fit.model.residuals(rows, predicted)
    described = device.describe()  # the instrument's own columns, units and description
    columns, units = described["columns"], list(device.row_units)
    measures, extra_instrument = described["measures"], described["extra"]
    from gough_pin.cli.options import forward_options

    options = forward_options(args)
    return certificate_record(
        method="forward",
        instrument={"kind": device.kind, "measures": measures, "method": "forward (device "
                    "measurements through the closed chain)",
                    **_sides(device, options),
                    "encoder gains": "identified" if options["encoder_gains"] else "not "
                    "modelled", **extra_instrument},
        noise=noise, nominal=platform.geometry, nominal_source=str(platform.source),
        inputs=_calibrate_inputs(args, platform), residual_columns=columns, residuals=residuals,
        residual_units=units, lines=lines, held_out=[int(r) for r in held_rows],
        plan=getattr(args, "plan", None),
        prior_std_m=resolve_prior(platform.geometry, prior).std_m,
        extra={"covariance": np.asarray(fit.covariance).tolist(),
               "nominal_theta": fit.model.initial_vector().tolist()})


def cmd_report(args: argparse.Namespace) -> int:
    from gough_pin.calibration.certificate_report import (
        certificate_html,
        load_report,
        print_pdf,
        write_certificate_html,
    )

    outputs = list(dict.fromkeys(args.out))
    for out in outputs:
        require_suffix(out, (".html", ".htm", ".pdf"), "--out")
    check_distinct({"--calibration": args.calibration},
                   {f"--out {k + 1}": out for k, out in enumerate(outputs)})
    report = load_report(args.calibration)
    if report.get("certificate") is None:
        print(f"warning: {args.calibration} holds no certificate record (instrument, "
              "residuals, provenance): re-run gough-pin calibrate with this version for a "
              "full certificate; those sections say 'not recorded'", file=sys.stderr)
    page = certificate_html(report, report_path=str(args.calibration),
                            map_points=args.map_points)
    with output_group():
        for out in outputs:
            if Path(out).suffix.lower() == ".pdf":
                print_pdf(page, out)
            else:
                write_certificate_html(out, page)
    print(f"wrote {', '.join(outputs)}")
    return 0


def add_report_parser(add: Callable[..., argparse.ArgumentParser],
                      integer: Callable[[int], Callable[[str], int]]) -> None:
    """Register ``gough-pin report`` with :func:`gough_pin.cli.build_parser`'s ``add``."""
    report = add("report", cmd_report, "calibration certificate of a calibration report: "
                 "self-contained HTML and/or PDF (printed by headless Chromium)")
    report.epilog = EPILOG
    report.add_argument("--calibration", required=True,
                        help="the .report.json that gough-pin calibrate wrote")
    report.add_argument("--out", required=True, action="append",
                        help="certificate to write: .html (self-contained) or .pdf; repeat "
                        "for both")
    report.add_argument("--map-points", type=integer(5), default=25,
                        help="grid points per axis of the workspace accuracy maps")

