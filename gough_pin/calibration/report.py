"""The calibration report: what changed, how well it fits, how sure we are."""

from __future__ import annotations

from typing import Any

import numpy as np

from gough_pin.calibration.identification import IdentificationResult
from gough_pin.kinematics.geometry import Geometry, parameter_names
from gough_pin.measurement.identifiability import IMPROVED_RATIO, IdentifiabilityReport
from gough_pin.units import length_unit


def calibration_report(nominal: Geometry, result: IdentificationResult, source: str,
                       analysis: IdentifiabilityReport | None = None) -> dict[str, Any]:
    """JSON-ready report (lengths in m) with a short human-readable ``text`` and
    ``warnings`` (parameters the data did not clearly determine)."""
    change = result.parameters - nominal.parameter_vector()
    unit, size = length_unit(min(result.residual_rms_m.max(), result.predicted_std_m.min()))
    lines = [f"calibrated from {source}",
             f"leg  residual rms [{unit}]  residual max [{unit}]  largest change [{unit}]  "
             f"max std [{unit}]"]
    per_leg = change.reshape(6, 7)
    std = result.predicted_std_m.reshape(6, 7)
    for leg in range(6):
        lines.append(f"{leg + 1:>3}  {result.residual_rms_m[leg] / size:17.4f}  "
                     f"{result.residual_max_m[leg] / size:17.4f}  "
                     f"{np.abs(per_leg[leg]).max() / size:19.4f}  {std[leg].max() / size:12.5f}")
    warnings = []
    if analysis is not None:
        lines.append(analysis.summary())
        if not analysis.well_determined:
            weak = [n for n, r in zip(parameter_names(), analysis.std_ratio)
                    if r >= IMPROVED_RATIO]
            warnings.append(
                f"{len(weak)} of 42 parameters are not clearly determined by these poses "
                f"(predicted posterior std >= {IMPROVED_RATIO} x the prior std): they stay near "
                f"the drawing ({', '.join(weak[:8])}{', ...' if len(weak) > 8 else ''}); "
                "measure poses that move the legs more, or accept the drawing for them")
    elif result.prior_std_m is None:
        lines.append("no prior: an unregularized fit")
    return {
        "warnings": warnings,
        "identifiability": None if analysis is None else analysis.as_dict(),
        "prior_std_m": None if result.prior_std_m is None else result.prior_std_m.tolist(),
        "source": source,
        "parameters": {name: {"nominal_m": float(n), "identified_m": float(i),
                              "change_m": float(c), "predicted_std_m": float(s)}
                       for name, n, i, c, s in zip(parameter_names(), nominal.parameter_vector(),
                                                   result.parameters, change,
                                                   result.predicted_std_m)},
        "residual_rms_m": result.residual_rms_m.tolist(),
        "residual_max_m": result.residual_max_m.tolist(),
        "text": "\n".join(lines),
    }
