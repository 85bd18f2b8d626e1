"""The calibration report: what changed, how well it fits, how sure we are."""

from __future__ import annotations

from typing import Any

import numpy as np

from gough_pin.calibration.identification import IdentificationResult
from gough_pin.geometry import Geometry, parameter_names


def calibration_report(nominal: Geometry, result: IdentificationResult, source: str
                       ) -> dict[str, Any]:
    """JSON-ready report (lengths in m) with a short human-readable ``text``."""
    change = result.parameters - nominal.parameter_vector()
    lines = [f"calibrated from {source}",
             "leg  residual rms [mm]  residual max [mm]  largest change [mm]  max std [mm]"]
    per_leg = change.reshape(6, 7)
    std = result.predicted_std_m.reshape(6, 7)
    for leg in range(6):
        lines.append(f"{leg + 1:>3}  {result.residual_rms_m[leg] * 1e3:17.4f}  "
                     f"{result.residual_max_m[leg] * 1e3:17.4f}  "
                     f"{np.abs(per_leg[leg]).max() * 1e3:19.4f}  {std[leg].max() * 1e3:12.5f}")
    return {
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
