r"""The contents of a calibration report in one shape for the certificate, whichever method
made it (:mod:`gough_pin.calibration.certificate_report`).

The inverse-method report (``parameters``, ``covariance_m2``, ``validation``) and the
forward-method report (``unknowns``, ``theta``, ``std``; its covariance in the certificate
record) become one :class:`CertificateData`; the expanded uncertainty is
:math:`U = k\,u` with :data:`COVERAGE_K` = 2 (GUM 6.2/6.3; :math:`u` the linearised posterior
std of the fit).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from gough_pin.errors import GoughPinError
from gough_pin.kinematics.geometry import N_PARAMETERS
from gough_pin.pose import FloatArray

COVERAGE_K = 2.0

class ReportInputError(GoughPinError, ValueError):
    """A calibration report that cannot be certified (missing, not JSON, not a report)."""


@dataclass(frozen=True)
class CertificateData:
    """The report's contents in one shape for both methods.

    ``values``/``nominal``/``std`` are in SI per :attr:`units` (``"m"``, ``"rad"`` or ``"1"``);
    ``covariance`` is over all unknowns; ``geometry_covariance_m2`` over the 42 parameters.
    """

    method: str  # "inverse" | "forward"
    names: list[str]
    units: list[str]
    nominal: FloatArray
    values: FloatArray
    std: FloatArray
    covariance: FloatArray | None
    prior_std_m: FloatArray | None
    report: dict[str, Any]
    record: dict[str, Any] | None

    @property
    def geometry_covariance_m2(self) -> FloatArray | None:
        if self.covariance is None:
            return None
        return self.covariance[:N_PARAMETERS, :N_PARAMETERS]

    @property
    def expanded_uncertainty(self) -> FloatArray:
        """:math:`U = k u` with :data:`COVERAGE_K`."""
        return COVERAGE_K * self.std


def _unit_of(name: str) -> str:
    if name.startswith("gain"):
        return "1"
    if name.startswith("frame_w"):
        return "rad"
    return "m"


def load_report(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The JSON of a calibration report, or :class:`ReportInputError` naming the file."""
    where = f"calibration report {path}"
    from gough_pin.io.fileio import read_text_file

    text = read_text_file(path, where, "UTF-8 JSON", ReportInputError)
    try:
        payload = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ReportInputError(f"{where} is not valid JSON: {exc}") from None
    if not isinstance(payload, dict) or not ("parameters" in payload or "unknowns" in payload):
        raise ReportInputError(f"{where} is not a calibration report (no 'parameters' or "
                               "'unknowns'): give the .report.json that `gough-pin calibrate` "
                               "writes beside the calibrated URDF")
    return payload


def certificate_data(report: dict[str, Any]) -> CertificateData:
    """Unify the inverse-method and forward-method reports."""
    record = report.get("certificate")
    if "parameters" in report:
        names = list(report["parameters"])
        table = report["parameters"]
        covariance = report.get("covariance_m2")
        prior = report.get("prior_std_m")
        return CertificateData(
            method="inverse", names=names, units=["m"] * len(names),
            nominal=np.array([table[n]["nominal_m"] for n in names]),
            values=np.array([table[n]["identified_m"] for n in names]),
            std=np.array([table[n]["predicted_std_m"] for n in names]),
            covariance=None if covariance is None else np.asarray(covariance, float),
            prior_std_m=None if prior is None else np.asarray(prior, float),
            report=report, record=record)
    names = list(report["unknowns"])
    values = np.asarray(report["theta"], float)
    nominal = np.asarray(record["nominal_theta"], float) if record and \
        "nominal_theta" in record else np.full(len(names), np.nan)
    covariance = record.get("covariance") if record else None
    prior = record.get("prior_std_m") if record else None
    return CertificateData(
        method="forward", names=names, units=[_unit_of(n) for n in names], nominal=nominal,
        values=values, std=np.asarray(report["std"], float),
        covariance=None if covariance is None else np.asarray(covariance, float),
        prior_std_m=None if prior is None else np.asarray(prior, float),
        report=report, record=record)
