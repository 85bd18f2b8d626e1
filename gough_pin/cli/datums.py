"""``gough-pin datums``: a calibrated model re-expressed in the customer's base and platform
frames, registered on tracker-measured datum nests (:mod:`gough_pin.calibration.datums`)."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path

import numpy as np

EPILOG = ("example: gough-pin datums --model cal.urdf --datums datums.yaml --nests nests.csv "
          "--nest-noise 1e-5 --out customer.yaml")


def add_datums_parser(add: Callable[..., argparse.ArgumentParser],
                      number: Callable[..., Callable[[str], float]]) -> argparse.ArgumentParser:
    """Register ``datums`` with the ``add(name, handler, help)`` of :func:`cli.build_parser`."""
    command = add("datums", cmd_datums, "express a calibrated geometry in the customer's base "
                  "and platform frames, registered on datum nests measured by the tracker")
    command.epilog = EPILOG
    command.add_argument("--model", required=True, help="calibrated platform (URDF or "
                         "geometry YAML, in the calibration's gauge frames)")
    command.add_argument("--device-file", help="the calibration's device file "
                         "(device_from_base: the tracker frame; default X.device.yaml beside "
                         "--model X.urdf/X.yaml if it exists, else the nests are in the base "
                         "frame)")
    command.add_argument("--datums", required=True, help="datums YAML: base: {name: [x, y, z]} "
                         "in the customer's base frame, platform: {name: [x, y, z]} in the "
                         "customer's platform (or tool) frame [m]; >= 3 each, not collinear; "
                         "no platform key: base datums only (e.g. a pose device's frame), "
                         "the platform frame kept")
    command.add_argument("--nests", required=True, help="CSV frame,name,x,y,z of the nests as "
                         "the tracker measured them (its frame, m); platform rows optionally "
                         "L1..L6: the readings they were measured at (default: the home pose)")
    command.add_argument("--nest-noise", type=number(positive=True), required=True,
                         help="tracker noise per axis on a nest (standard deviation, m)")
    command.add_argument("--out", required=True, help="geometry YAML in the customer's frames "
                         "(.yaml); X.datums.json (registrations, residuals per nest, "
                         "covariances) and, with a device file, X.device.yaml go beside it")
    return command


def cmd_datums(args: argparse.Namespace) -> int:
    import gough_pin
    from gough_pin.calibration.datums import (
        customer_frames,
        read_datums,
        read_nest_measurements,
    )
    from gough_pin.errors import MeasurementError
    from gough_pin.io.fileio import check_distinct, output_group, require_suffix, write_json_atomic
    from gough_pin.measurement.devices import write_device
    from gough_pin.measurement.instruments import read_device

    require_suffix(args.out, (".yaml", ".yml"), "--out")
    stem = str(args.out).rsplit(".", 1)[0]
    report_path, device_out = Path(stem + ".datums.json"), Path(stem + ".device.yaml")
    device_path = args.device_file
    if device_path is None:
        guess = Path(str(args.model).rsplit(".", 1)[0] + ".device.yaml")
        device_path = str(guess) if guess.exists() else None
    check_distinct({"--model": args.model, "--datums": args.datums, "--nests": args.nests,
                    "--device-file": device_path},
                   {"--out": args.out, "report": report_path, "device file": device_out})
    geometry = gough_pin.load_platform(args.model).geometry
    device = None if device_path is None else read_device(device_path)
    if device is not None and not device.has_frame:  # a ballbar: distances, no tracker frame
        raise MeasurementError(
            f"device file {device_path} is a {device.kind}: it has no device frame, so nests "
            "measured in a tracker's frame cannot be placed in the calibration's frames (which "
            f"a {device.kind} does not fix); pass the device file of a tracker calibration "
            "(--device pose or points) with --device-file")
    frame = np.eye(4) if device is None else device.device_from_base
    result = customer_frames(geometry, frame, read_datums(args.datums),
                             read_nest_measurements(args.nests), args.nest_noise)
    report = {"model": str(args.model), "device_file": device_path, "datums": str(args.datums),
              "nests": str(args.nests), "nest_noise_m": args.nest_noise, **result.as_dict()}
    with output_group():
        result.geometry.to_yaml(args.out)
        write_json_atomic(report_path, report)
        if device is not None:
            write_device(device.with_frame(result.device_from_base), device_out,
                         comment=f"device frame against the customer's base frame ({args.datums})")
    for reg in (result.base, result.platform):
        if not reg.names:
            print(f"{reg.frame}: no datums, the calibration's {reg.frame} frame kept")
            continue
        worst = int(np.argmax(np.linalg.norm(reg.residuals_m, axis=1)))
        print(f"{reg.frame}: {len(reg.names)} nests, residual RMS "
              f"{np.sqrt(np.mean(reg.residuals_m ** 2)) * 1e6:.3g} um (largest "
              f"{np.linalg.norm(reg.residuals_m[worst]) * 1e6:.3g} um at {reg.names[worst]}), "
              f"frame 1 sigma {np.sqrt(np.diag(reg.covariance)[:3]).max() * 1e6:.3g} um / "
              f"{np.sqrt(np.diag(reg.covariance)[3:]).max() * 1e6:.3g} urad")
    print(f"wrote {args.out} and {report_path}" + (f" and {device_out}" if device else ""))
    return 0
