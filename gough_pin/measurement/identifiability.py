r"""Identifiability of the 42 parameters from a pose set, against the prior (the tolerance).

For leg :math:`i` take the parameter Jacobian :math:`J_i` (eq. 6) with rows whitened by the
noise (:math:`W_i^{1/2}`, see :mod:`gough_pin.calibration.identification`) and columns scaled by
the prior std :math:`S_i = \mathrm{diag}(s_i)`: :math:`A_i = W_i^{1/2} J_i S_i`, dimensionless.
With its SVD :math:`A_i = U \Sigma V^T`, the posterior covariance in prior units is

.. math::  S_i^{-1}\,\mathrm{Cov}(\hat p_i)\,S_i^{-1} = (A_i^TA_i + I)^{-1}
           = V\,\mathrm{diag}\big(1 / (1 + \sigma_k^2)\big)\,V^T,

so a direction :math:`v_k` with :math:`\sigma_k \gg 1` is determined by the data, and one with
:math:`\sigma_k < 1` is determined mostly by the prior: the poses cannot see that parameter
combination (on a ±14 mm telescope hexapod, typically the anchors' positions along the legs
against the leg offsets).  Per parameter, the ratio posterior std / prior std says whether the
data improved it (< :data:`IMPROVED_RATIO`) or left it at the drawing
(> :data:`AT_PRIOR_RATIO`).  All of it is unchanged by a change of length unit.

For the joint GLS estimator (``estimator="gls"``, the default) the posterior/prior ratios come
from the full 42x42 information :math:`S\,(\sum_j J_j^TV_j^{-1}J_j)\,S`, cross-leg terms
included (they equal the GLS covariance's).  The weak combinations are still reported leg by
leg: the joint eigenvectors of a symmetric platform mix equivalent legs arbitrarily (near-equal
eigenvalues), which says nothing more and reads far worse.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from gough_pin.kinematics.geometry import LEG_PARAMETER_NAMES, N_LEGS, Geometry, parameter_names
from gough_pin.measurement.covariance import gls_covariance, row_variances
from gough_pin.measurement.jacobian import leg_jacobians
from gough_pin.measurement.simulation import PAPER_NOISE, NoiseModel
from gough_pin.pose import FloatArray

#: Posterior / prior std below which the data clearly improved a parameter.
IMPROVED_RATIO = 0.5
#: Posterior / prior std above which a parameter stayed (nearly) at the drawing.
AT_PRIOR_RATIO = 0.9


@dataclass(frozen=True)
class WeakDirection:
    """A parameter combination of one leg that the data determine less than the prior does.

    Attributes:
        leg: 1-based leg number.
        singular_value: :math:`\\sigma_k` of the scaled Jacobian (< 1).
        std_ratio: posterior / prior std along it, :math:`1/\\sqrt{1 + \\sigma_k^2}`.
        vector: ``(7,)`` unit combination in prior units (``LEG_PARAMETER_NAMES`` order).
    """

    leg: int
    singular_value: float
    std_ratio: float
    vector: FloatArray

    def describe(self, threshold: float = 0.25) -> str:
        """E.g. ``leg 2: 0.71 a2_z - 0.70 l2 (posterior/prior std 0.98)``; ``leg`` 0 (and a
        42-vector) for a combination of the joint analysis, which may span legs."""
        order = np.argsort(-np.abs(self.vector))
        sign = 1.0 if self.vector[order[0]] >= 0 else -1.0
        names = parameter_names() if self.vector.size == 42 else [
            f"{n[0]}{self.leg}{n[1:]}" for n in LEG_PARAMETER_NAMES]
        terms = []
        for k in order:
            weight = sign * self.vector[k]
            if abs(weight) < threshold and terms:
                break
            terms.append(f"{'-' if weight < 0 else '+'} {abs(weight):.2f} {names[k]}")
        text = " ".join(terms)
        text = text[2:] if text.startswith("+ ") else text
        where = f"leg {self.leg}" if self.leg else "legs " + ",".join(
            sorted({n[1] for n in (names[k] for k in order[:len(terms)])}))
        return f"{where}: {text} (posterior/prior std {self.std_ratio:.2f})"


@dataclass(frozen=True)
class IdentifiabilityReport:
    """What a pose set can determine (module docstring).

    Attributes:
        singular_values: ``(6, 7)`` per leg, descending, of the scaled Jacobian.
        prior_std_m: ``(42,)`` prior std [m].
        posterior_std_m: ``(42,)`` predicted posterior std [m].
        std_ratio: ``(42,)`` posterior / prior.
        weak_directions: combinations with :math:`\\sigma < 1`, weakest first.
    """

    singular_values: FloatArray
    prior_std_m: FloatArray
    posterior_std_m: FloatArray
    std_ratio: FloatArray
    weak_directions: list[WeakDirection]

    @property
    def improved(self) -> list[str]:
        """Parameters the data clearly improved (ratio < :data:`IMPROVED_RATIO`)."""
        return [n for n, r in zip(parameter_names(), self.std_ratio) if r < IMPROVED_RATIO]

    @property
    def at_prior(self) -> list[str]:
        """Parameters left (nearly) at the drawing (ratio > :data:`AT_PRIOR_RATIO`)."""
        return [n for n, r in zip(parameter_names(), self.std_ratio) if r > AT_PRIOR_RATIO]

    @property
    def well_determined(self) -> bool:
        """True when every parameter's posterior std is clearly below its prior."""
        return bool(np.all(self.std_ratio < IMPROVED_RATIO))

    def summary(self, limit: int = 4) -> str:
        lines = [f"identifiability: {len(self.improved)} of 42 parameters clearly improved by "
                 f"the data (posterior std < {IMPROVED_RATIO} prior), {len(self.at_prior)} "
                 f"stay at the drawing (> {AT_PRIOR_RATIO}); {len(self.weak_directions)} "
                 "parameter combination(s) weaker than the prior"]
        lines += [f"  {d.describe()}" for d in self.weak_directions[:limit]]
        if len(self.weak_directions) > limit:
            lines.append(f"  ... and {len(self.weak_directions) - limit} more")
        return "\n".join(lines)

    def as_dict(self) -> dict[str, Any]:
        return {
            "singular_values": self.singular_values.tolist(),
            "std_ratio": dict(zip(parameter_names(), self.std_ratio.tolist())),
            "prior_std_m": self.prior_std_m.tolist(),
            "posterior_std_m": self.posterior_std_m.tolist(),
            "improved": self.improved,
            "at_prior": self.at_prior,
            "weak_directions": [d.describe() for d in self.weak_directions],
        }


def identifiability(geometry: Geometry, poses: FloatArray, prior_std_m: FloatArray,
                    noise: NoiseModel = PAPER_NOISE, estimator: str = "gls"
                    ) -> IdentifiabilityReport:
    """Identifiability of the parameters from ``poses (N, 6)`` given the prior std ``(42,)``,
    for the ``estimator``'s information (module docstring)."""
    if estimator == "gls":
        return _joint_identifiability(geometry, poses, np.asarray(prior_std_m, float), noise)
    jac = leg_jacobians(geometry, poses)  # (6, N, 7)
    whitening = 1.0 / np.sqrt(row_variances(geometry, poses, noise))
    prior = np.asarray(prior_std_m, dtype=float).reshape(N_LEGS, 7)
    scaled = jac * whitening[:, :, None] * prior[:, None, :]
    singular = np.zeros((N_LEGS, 7))
    ratio = np.empty((N_LEGS, 7))
    weak: list[WeakDirection] = []
    for leg in range(N_LEGS):
        # full V (7 x 7) even with fewer than 7 poses; never the N x N U (memory N^2)
        _, sigma, vt = np.linalg.svd(scaled[leg], full_matrices=scaled.shape[1] < 7)
        singular[leg, : sigma.size] = sigma
        shrink = 1.0 / (1.0 + singular[leg] ** 2)
        ratio[leg] = np.sqrt(np.einsum("ki,k,ki->i", vt, shrink, vt))
        for k in np.flatnonzero(singular[leg] < 1.0):
            weak.append(WeakDirection(leg=leg + 1, singular_value=float(singular[leg, k]),
                                      std_ratio=float(np.sqrt(shrink[k])), vector=vt[k]))
    weak.sort(key=lambda d: d.singular_value)
    flat_ratio = ratio.ravel()
    return IdentifiabilityReport(singular_values=singular, prior_std_m=prior.ravel(),
                                 posterior_std_m=flat_ratio * prior.ravel(),
                                 std_ratio=flat_ratio, weak_directions=weak)


def _joint_identifiability(geometry: Geometry, poses: FloatArray, prior_std_m: FloatArray,
                           noise: NoiseModel) -> IdentifiabilityReport:
    per_leg = identifiability(geometry, poses, prior_std_m, noise, estimator="per-leg")
    posterior = np.sqrt(np.diag(gls_covariance(geometry, poses, noise, prior_std_m)))
    return IdentifiabilityReport(singular_values=per_leg.singular_values,
                                 prior_std_m=prior_std_m, posterior_std_m=posterior,
                                 std_ratio=posterior / prior_std_m,
                                 weak_directions=per_leg.weak_directions)
