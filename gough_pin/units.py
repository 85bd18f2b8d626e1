"""Lengths printed in a unit that fits the platform (m, mm, um or nm), never a fixed one.

A fixed "4 decimals in metres" prints a 2 mm stroke as 0.0020 and a 20 um error as 0.0000;
these helpers pick the unit from a reference length (the stroke, the noise, the error itself)
and keep four significant digits of it.
"""

from __future__ import annotations

import math

_UNITS = (("m", 1.0), ("mm", 1e-3), ("um", 1e-6), ("nm", 1e-9))


def length_unit(reference_m: float) -> tuple[str, float]:
    """``(name, metres per unit)``: the largest unit in which ``|reference_m| >= 1``."""
    reference = abs(float(reference_m))
    for name, size in _UNITS:
        if reference >= size:
            return name, size
    return _UNITS[-1]


def format_length(value_m: float, reference_m: float | None = None, digits: int = 4) -> str:
    """``value_m`` in the unit of ``reference_m`` (default: itself), ``digits`` significant
    digits of the reference, with the unit name: ``format_length(2e-5) == '20.00 um'``."""
    reference = value_m if reference_m is None else reference_m
    if reference == 0:
        return f"{value_m:.{digits - 1}g} m"
    name, size = length_unit(reference)
    scaled_reference = abs(reference) / size if reference else 1.0
    decimals = max(0, digits - 1 - int(math.floor(math.log10(max(scaled_reference, 1e-300)))))
    return f"{value_m / size:.{decimals}f} {name}"
