"""``gough-pin predict``: the poses (or the device's view) a calibrated model
predicts at leg readings, as a measurement CSV."""

from __future__ import annotations

import argparse
from collections.abc import Callable

import gough_pin
from gough_pin.cli.options import (
    UNITS_HELP,
)
from gough_pin.io.fileio import check_distinct, require_suffix

EPILOG = ("example: gough-pin predict --model calibrated.urdf --readings r.csv "
          "--out predicted.csv")


def add_parser(add: Callable[..., argparse.ArgumentParser]) -> argparse.ArgumentParser:
    """Register ``predict`` with the ``add(name, handler, help)`` of
    :func:`gough_pin.cli.build_parser`."""
    predict = add("predict", cmd_predict, "the poses a (calibrated) model predicts at leg "
                  "readings (forward kinematics), as a measurement CSV")
    predict.add_argument("--model", required=True, help="platform URDF (e.g. a calibrated one) "
                         "or geometry YAML")
    predict.add_argument("--readings", required=True, help="CSV with columns L1..L6 [m]")
    predict.add_argument("--out", required=True, help="CSV to write (.csv): x,y,z,q1,q2,q3 "
                         "(m, rad) and the readings")
    predict.add_argument("--units", help=UNITS_HELP + "; the output is written in them, the "
                         "unit in its header (x_mm, q1_deg)")
    predict.epilog = EPILOG
    return predict


def cmd_predict(args: argparse.Namespace) -> int:
    from gough_pin.measurement.measurements import read_readings_csv, write_measurements_csv
    from gough_pin.measurement.prediction import predict_poses

    require_suffix(args.out, (".csv",), "--out")
    inputs = {"--model": args.model, "--readings": args.readings}
    if str(args.model).lower().endswith(".urdf"):
        from gough_pin.kinematics.urdf import side_file_path

        inputs["its side file"] = side_file_path(args.model)
    from gough_pin.cli import devices as cli_devices
    from gough_pin.measurement.devices import device_file_path

    if str(args.model).lower().endswith(".urdf"):
        inputs["its device file"] = device_file_path(args.model)
    check_distinct(inputs, {"--out": args.out})
    platform = gough_pin.load_platform(args.model)
    from gough_pin.io.csv_table import parse_units

    units = parse_units(args.units)
    readings = read_readings_csv(args.readings, platform.geometry, units)
    if cli_devices.predict(platform, str(args.model), readings, args.out, units):
        return 0
    poses = predict_poses(platform, readings)
    write_measurements_csv(args.out, poses, readings, units=units)
    print(f"predicted {len(poses)} poses with {platform.source}; wrote {args.out}")
    return 0
