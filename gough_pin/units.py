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


#: Units for pictures and documents (``µ``, not ``u``), largest first.
_DISPLAY_LENGTHS = (("m", 1.0), ("mm", 1e-3), ("µm", 1e-6), ("nm", 1e-9))
_DISPLAY_ANGLES = (("rad", 1.0), ("mrad", 1e-3), ("µrad", 1e-6), ("nrad", 1e-9))


def _display_unit(reference: float, units: tuple[tuple[str, float], ...]) -> tuple[str, float]:
    reference = abs(float(reference))
    if not math.isfinite(reference) or reference == 0:
        return units[0] if not math.isfinite(reference) else units[2]
    for name, size in units:
        if reference >= size:
            return name, size
    return units[-1]


def display_length_unit(reference_m: float) -> tuple[str, float]:
    """``(name, metres per unit)`` for a picture or a table of lengths whose typical size is
    ``reference_m`` (e.g. the largest value shown): the largest of m, mm, µm, nm in which it
    is >= 1, so a 20 µm residual reads 20 µm and not 0.02 mm; zero reads in µm."""
    return _display_unit(reference_m, _DISPLAY_LENGTHS)


def display_angle_unit(reference_rad: float) -> tuple[str, float]:
    """``(name, radians per unit)`` as :func:`display_length_unit`: rad, mrad, µrad, nrad."""
    return _display_unit(reference_rad, _DISPLAY_ANGLES)


def display_unit_of(values: object, kind: str = "length") -> tuple[str, float]:
    """The display unit of an array of lengths (m) or angles (rad), from its largest finite
    magnitude (``kind``: ``"length"`` or ``"angle"``)."""
    import numpy as np

    array = np.abs(np.asarray(values, dtype=float))
    finite = array[np.isfinite(array)]
    reference = float(finite.max()) if finite.size else 0.0
    return display_angle_unit(reference) if kind == "angle" else display_length_unit(reference)
