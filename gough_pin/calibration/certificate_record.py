"""What ``calibrate`` stores in ``cal.report.json`` so that a certificate can be printed later.

The calibration report holds the identified values, their covariance and the fit statistics;
the certificate (:mod:`gough_pin.calibration.certificate_report`) also needs what the
calibration was made *from*: the instrument and its noise model, the nominal geometry (to map
the parameter covariance to pose accuracy over the workspace), the residuals of every pose,
the plan the poses came from, and the provenance (command line, date, package versions, the
SHA-256 of every input file).  :func:`certificate_record` gathers them under the report's
``"certificate"`` key; lengths in m, angles in rad.
"""

from __future__ import annotations

import datetime
import hashlib
import os
import platform as python_platform
import sys
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from gough_pin.kinematics.geometry import Geometry
from gough_pin.measurement.simulation import NoiseModel
from gough_pin.pose import FloatArray

#: Key of the record in the calibration report.
CERTIFICATE_KEY = "certificate"
#: Version of the record's layout (bumped when a field changes meaning).
RECORD_VERSION = 2  # 2: every row's file line ('lines') instead of 'first_line'


def sha256_of(path: str | os.PathLike[str]) -> str | None:
    """Hex SHA-256 of a file's bytes, ``None`` when it does not exist."""
    try:
        with Path(path).open("rb") as handle:
            return hashlib.file_digest(handle, "sha256").hexdigest()
    except (FileNotFoundError, IsADirectoryError):
        return None


def package_versions() -> dict[str, str]:
    """Versions of Python and of the packages a calibration's numbers depend on."""
    from importlib import metadata

    versions = {"python": python_platform.python_version()}
    for name in ("gough_pin", "pin", "numpy", "scipy", "cvxpy", "matplotlib"):
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def plan_summary(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The parts of a plan file a certificate shows: its provenance (method, criterion,
    candidates), indices, certificate and identifiability, with the file's path and hash."""
    from gough_pin.io.plan_file import read_plan

    poses, payload = read_plan(path)
    return {"path": str(path), "sha256": sha256_of(path), "n_poses": int(len(poses)),
            "provenance": payload.get("provenance"),
            "observability": payload.get("observability"),
            "certificate": payload.get("certificate"),
            "identifiability": payload.get("identifiability"),
            "poses": poses.tolist()}


def _command_line(argv: list[str]) -> list[str]:
    """The command as typed: the program's name without its install path."""
    if not argv:
        return []
    program = Path(argv[0]).name
    return ["gough-pin" if program in ("gough-pin", "cli.py", "__main__.py") else program,
            *argv[1:]]


def certificate_record(*, method: str, instrument: dict[str, Any], noise: NoiseModel,
                       nominal: Geometry, inputs: dict[str, str | os.PathLike[str] | None],
                       residual_columns: list[str], residuals: FloatArray,
                       residual_units: list[str], lines: Sequence[int], held_out: list[int],
                       plan: str | os.PathLike[str] | None = None,
                       nominal_source: str | None = None,
                       prior_std_m: FloatArray | None = None,
                       extra: dict[str, Any] | None = None,
                       argv: list[str] | None = None) -> dict[str, Any]:
    """The JSON-ready record (module docstring).

    Args:
        method: ``"inverse"`` (leg-length residuals by pose and leg) or ``"forward"``
            (device residuals by pose and target/coordinate).
        instrument: what measured (``kind`` and its options), shown as given.
        noise: the noise model the fit weighted with.
        nominal: the drawing the calibration started from.
        inputs: option name -> input file (``None`` entries are skipped); each gets a hash.
        residual_columns, residuals, residual_units: ``(N, m)`` residuals at the estimate
            (measured minus model) of every row, held-out rows included, the column names and
            their units (``"m"`` or ``"rad"``).
        lines: the file line of every row (rows are named by file line in the certificate;
            a file with comment lines or an operator sheet's drift repeats is not contiguous).
        held_out: the rows left out of the fit (0-based).
        plan: the plan file the poses came from, if known.
        nominal_source: where the drawing was read from (the platform's source).
        prior_std_m: the prior std (42,) of the geometry parameters, ``None`` for no prior.
        extra: further fields (e.g. the forward fit's covariance over all its unknowns).
        argv: the command line (default: ``sys.argv``).
    """
    residuals = np.asarray(residuals, dtype=float)
    lines = [int(line) for line in lines]
    if len(lines) != len(residuals):
        raise ValueError(f"{len(lines)} file lines for {len(residuals)} residual rows")
    files = {option: {"path": str(path), "sha256": sha256_of(path)}
             for option, path in inputs.items() if path is not None}
    return {
        "record_version": RECORD_VERSION,
        "method": method,
        "instrument": instrument,
        "noise": asdict(noise),
        "nominal_geometry": nominal.to_dict(),
        "nominal_source": nominal_source,
        "prior_std_m": None if prior_std_m is None else np.asarray(prior_std_m).tolist(),
        "residuals": {"columns": list(residual_columns), "units": list(residual_units),
                      "values": residuals.tolist(), "lines": lines,
                      "held_out_rows": [int(r) for r in held_out]},
        "plan": None if plan is None else plan_summary(plan),
        "provenance": {
            "command_line": _command_line(sys.argv if argv is None else argv),
            "working_directory": os.getcwd(),
            "date_utc": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
            "versions": package_versions(),
            "inputs": files,
        },
        **(extra or {}),
    }
