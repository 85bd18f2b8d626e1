r"""The prior on the 42 geometric parameters: one :class:`Prior`, resolved once.

What is known of the real robot before measuring it is its drawing :math:`p^0` and a
manufacturing tolerance: the fit (MAP) adds the rows :math:`(p - p^0)/s` to the whitened
residuals (:mod:`gough_pin.calibration.fit`), the design adds :math:`S^{-2}` to the information.
Every function that takes a prior takes a :class:`Prior`, or a spec that :func:`resolve_prior`
turns into one, and nothing else resolves a spec.

**The one default** (:data:`DEFAULT_PRIOR_SPEC`, ``"geometry"``): the geometry's own tolerance
``parameter_std_m`` when its file gives one; else the platform-relative rule, a uniform
:math:`\pm p` on every parameter with :math:`p` :data:`DEFAULT_PERTURBATION_FRACTION` of the
length scale, i.e. the std :math:`p/\sqrt 3` (:data:`DEFAULT_PRIOR_FRACTION`).  ``simulate``
draws its robots from the same rule (:func:`default_perturbation`), so ``calibrate``'s default
prior is what ``simulate`` drew (issue 18): :math:`\sqrt 3\,` :func:`default_prior_std`
:math:`=` :func:`default_perturbation` on every platform (tested on three of different sizes).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from gough_pin.errors import MeasurementError
from gough_pin.kinematics.geometry import N_PARAMETERS, Geometry
from gough_pin.pose import FloatArray
from gough_pin.units import format_length

#: The one rule for the defaults relative to the platform: a simulated robot differs from its
#: drawing by a uniform ``+-p`` on every parameter with ``p`` this fraction of the length
#: scale (mean home leg length): Daney's 5 mm on his (the bundled) 0.6857 m legs, i.e.
#: 0.729 % (1.0 mm on a 0.14 m instrument, 20 mm on 2.8 m legs).
DEFAULT_PERTURBATION_FRACTION = 5e-3 / 0.6857015874739584
#: Default manufacturing tolerance when the geometry has no ``parameter_std_m``: the std of
#: that uniform spread, ``p / sqrt(3)`` (0.42 % of the length scale, 2.9 mm on the bundled
#: platform), so ``calibrate``'s prior is what ``simulate`` draws.
DEFAULT_PRIOR_FRACTION = DEFAULT_PERTURBATION_FRACTION / np.sqrt(3.0)
#: An explicit perturbation above this fraction of the stroke (or of the length scale,
#: :data:`MAX_PERTURBATION_OF_LENGTH`) is refused: anchors moved that far leave the home
#: readings outside the stroke or the robot unassemblable.
MAX_PERTURBATION_OF_STROKE = 0.5
MAX_PERTURBATION_OF_LENGTH = 0.05
#: Spec meaning "the geometry's parameter_std_m, else the platform-relative default".
FROM_GEOMETRY = "geometry"
#: Spec meaning "the simulated spread": ``perturbation / sqrt(3)`` (a Monte Carlo's prior, what
#: a user with that tolerance would give).
FROM_PERTURBATION = "perturbation"
#: The one default spec, used by every command and function that takes a prior.
DEFAULT_PRIOR_SPEC = FROM_GEOMETRY
#: Where a prior came from.
PRIOR_SOURCES = ("geometry", "default", "perturbation", "explicit", "posterior", "none")


@dataclass(frozen=True)
class Prior:
    """A resolved prior on the 42 parameters.

    Attributes:
        std_m: ``(42,)`` prior std [m] (:meth:`Geometry.parameter_vector` order), or ``None``:
            no prior (Daney's unregularized fit).
        source: one of :data:`PRIOR_SOURCES`: the geometry's tolerance, the platform-relative
            default, the simulated perturbation, explicit numbers, a posterior covariance, or
            none.
        covariance_m2: ``(42, 42)`` full covariance [m²] when the prior has one (a previous
            calibration's posterior), else ``None`` (independent parameters).
    """

    std_m: FloatArray | None
    source: str
    covariance_m2: FloatArray | None = None

    def __post_init__(self) -> None:
        if self.source not in PRIOR_SOURCES:
            raise ValueError(f"prior source must be one of {PRIOR_SOURCES}, got {self.source!r}")

    @property
    def is_none(self) -> bool:
        return self.std_m is None

    def __repr__(self) -> str:
        if self.std_m is None:
            return "Prior(none)"
        return (f"Prior({self.source}: std {format_length(float(self.std_m.min()))} to "
                f"{format_length(float(self.std_m.max()))})")


PriorSpec = Prior | ArrayLike | None | Literal["geometry", "perturbation"]


def default_prior_std(geometry: Geometry) -> FloatArray:
    """``(42,)`` prior std [m]: the geometry's ``parameter_std_m``, or
    :data:`DEFAULT_PRIOR_FRACTION` times the length scale."""
    if geometry.parameter_std_m is not None:
        return geometry.parameter_std_m.copy()
    return np.full(N_PARAMETERS, DEFAULT_PRIOR_FRACTION * geometry.length_scale_m)


def default_perturbation(geometry: Geometry) -> float:
    """The default half-width ``p`` [m] of ``simulate``'s uniform parameter perturbation:
    ``sqrt(3)`` times the geometry's mean ``parameter_std_m`` when it has one, else
    :data:`DEFAULT_PERTURBATION_FRACTION` of the length scale.  Its std ``p / sqrt(3)`` is
    :func:`default_prior_std` (exactly, for a uniform tolerance)."""
    if geometry.parameter_std_m is not None:
        return float(np.sqrt(3.0) * geometry.parameter_std_m.mean())
    return DEFAULT_PERTURBATION_FRACTION * geometry.length_scale_m


def check_perturbation(geometry: Geometry, perturbation_m: float | None,
                       explicit_prior: bool = False) -> float:
    """The perturbation to simulate: the default (:func:`default_perturbation`) for ``None``;
    an explicit one must be > 0 (0, robots exactly as drawn, only with an ``explicit_prior``:
    the default prior std is ``perturbation / sqrt(3)``, and a zero std pins every parameter
    to the drawing) and at most :data:`MAX_PERTURBATION_OF_STROKE` of the stroke
    and :data:`MAX_PERTURBATION_OF_LENGTH` of the length scale, else a
    :class:`MeasurementError` that says it in this platform's terms."""
    default = default_perturbation(geometry)
    if perturbation_m is None:
        return default
    p = float(perturbation_m)
    explain = (f"--perturbation {format_length(p)} is {p / geometry.length_scale_m:.2%} of this "
               f"platform's {format_length(geometry.length_scale_m)} legs and "
               f"{p / geometry.stroke_m:.1%} of its {format_length(geometry.stroke_m)} stroke")
    if p == 0 and explicit_prior:
        return p
    if p == 0:
        raise MeasurementError(
            "--perturbation 0: the default prior std is perturbation / sqrt(3) = 0, which pins "
            "every parameter to the drawing; give --prior-std (a length, or 'none') or a "
            "perturbation > 0")
    if not np.isfinite(p) or p < 0:
        raise MeasurementError(f"--perturbation must be a length > 0 m, got {p}")
    if p > MAX_PERTURBATION_OF_STROKE * geometry.stroke_m or \
            p > MAX_PERTURBATION_OF_LENGTH * geometry.length_scale_m:
        raise MeasurementError(
            f"{explain}: above {MAX_PERTURBATION_OF_LENGTH:.0%} of the legs or "
            f"{MAX_PERTURBATION_OF_STROKE:.0%} of the stroke the simulated robots leave the "
            f"stroke or cannot be assembled; the default here is {format_length(default)} "
            f"({DEFAULT_PERTURBATION_FRACTION:.2%} of the length scale)")
    return p


def resolve_prior(geometry: Geometry, spec: PriorSpec = DEFAULT_PRIOR_SPEC,
                  perturbation_m: float | None = None) -> Prior:
    """The :class:`Prior` that ``spec`` stands for: a :class:`Prior` (returned as is);
    ``"geometry"`` (:func:`default_prior_std`); ``"perturbation"`` (``perturbation_m /
    sqrt(3)``, default :func:`default_perturbation`: then the same as ``"geometry"`` for a
    geometry without a tolerance); one length or 42 [m]; ``None``: no prior.  Bad numbers
    raise :class:`MeasurementError`."""
    if isinstance(spec, Prior):
        return spec
    if spec is None:
        return Prior(None, "none")
    if isinstance(spec, str):
        if spec == FROM_GEOMETRY:
            return Prior(default_prior_std(geometry),
                         "default" if geometry.parameter_std_m is None else "geometry")
        if spec == FROM_PERTURBATION:
            p = default_perturbation(geometry) if perturbation_m is None else perturbation_m
            return Prior(np.full(N_PARAMETERS, float(p) / np.sqrt(3.0)), "perturbation")
        raise ValueError(f"prior spec must be numbers, None, {FROM_GEOMETRY!r} or "
                         f"{FROM_PERTURBATION!r}, got {spec!r}")
    std = np.broadcast_to(np.asarray(spec, dtype=float), (N_PARAMETERS,)).copy()
    if not np.all(np.isfinite(std)) or np.any(std <= 0):
        raise MeasurementError(f"prior std must be finite and > 0 m, got min {std.min():g}")
    return Prior(std, "explicit")
