r"""A fit is not trusted until it is validated: goodness of fit, outliers, hold-out poses.

With the normalized residuals :math:`z_{ij} = F_{ij}(\hat p) / \sigma_{ij}` of the fit
(:mod:`gough_pin.calibration.identification`), under the noise model
:math:`\chi^2 = \sum z_{ij}^2` follows (to first order) a chi-square law with
:math:`\nu = n - p_{\mathrm{eff}}` degrees of freedom, :math:`n` the leg equations used and
:math:`p_{\mathrm{eff}} = \sum_i \mathrm{tr}\big((J_i^TW_iJ_i + S_i^{-2})^{-1} J_i^TW_iJ_i\big)`
the parameters the data actually determine (42 without a prior).  So:

* **Goodness of fit**: :math:`P(\chi^2_\nu \ge \chi^2) <` :data:`POOR_FIT_P_VALUE` is a poor
  fit: residuals far above the noise model (angles in degrees under radian headers, another
  platform's file, noise figures that are not the instrument's).
* **Outliers**: the leg equation with the largest :math:`|z|` above :data:`OUTLIER_Z` is
  dropped and the fit repeated (at most :data:`MAX_OUTLIER_FRACTION` of the equations); a
  single reading 20 mm off then no longer moves the estimate.  Each drop is reported with its
  row (file line) and leg.
* **Hold-out**: ``holdout`` poses are left out of the fit; their leg-length residuals are
  compared with what the fit predicts for them,
  :math:`\sigma^2_{pred} = \sigma^2_{noise} + g^T\mathrm{Cov}(\hat p)\,g`; an RMS ratio near 1
  says the calibrated model predicts poses it has not seen.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.stats import chi2 as chi_square

from gough_pin.calibration.identification import (
    FROM_GEOMETRY,
    IdentificationResult,
    PriorSpec,
    identify,
    pose_covariances,
    row_variances,
    validate_measurements,
)
from gough_pin.calibration.jacobian import (
    constraint_residuals,
    leg_jacobians,
    pose_major_rows,
)
from gough_pin.calibration.simulation import PAPER_NOISE, NoiseModel
from gough_pin.errors import IdentificationError
from gough_pin.geometry import N_LEGS, Geometry
from gough_pin.platform import Platform
from gough_pin.pose import FloatArray

#: A fit whose chi-square p-value is below this is implausible under the noise model.
POOR_FIT_P_VALUE = 1e-6
#: Normalized residual above which a leg equation is an outlier.
OUTLIER_Z = 6.0
#: At most this fraction of the leg equations are dropped as outliers.
MAX_OUTLIER_FRACTION = 0.1


@dataclass(frozen=True)
class HoldOut:
    """Prediction of poses left out of the fit (lengths in m).

    Attributes:
        rows: the held-out rows (0-based).
        residual_rms_m: RMS of their leg-length residuals under the calibrated model.
        predicted_rms_m: RMS the fit predicts for them (noise + parameter uncertainty).
        nominal_rms_m: the same residuals under the drawing, for comparison.
    """

    rows: list[int]
    residual_rms_m: float
    predicted_rms_m: float
    nominal_rms_m: float

    @property
    def ratio(self) -> float:
        return self.residual_rms_m / self.predicted_rms_m


def _given(first_line: int | Sequence[int]) -> bool:
    return bool(first_line) if isinstance(first_line, int) else len(first_line) > 0


def row_line(row: int, first_line: int | Sequence[int]) -> int:
    """The file line of ``row``: ``row + first_line``, or ``first_line[row]`` when every row's
    line is given (a file with comment lines, or rows left out of the fit)."""
    return row + first_line if isinstance(first_line, int) else int(first_line[row])


@dataclass(frozen=True)
class FitValidation:
    """The checks of one fit (module docstring).

    Attributes:
        chi2, dof, p_value: the goodness-of-fit test.
        normalized: ``(N, 6)`` normalized residuals :math:`z` of every row and leg (held-out
            rows included, at the final estimate).
        dropped: ``(row, leg)`` of the equations dropped as outliers (0-based row, 1-based leg).
        holdout: prediction of the held-out poses, or ``None``.
        diagnosis: what looks wrong, when the fit is poor.
    """

    chi2: float
    dof: float
    p_value: float
    normalized: FloatArray
    dropped: list[tuple[int, int]] = field(default_factory=list)
    holdout: HoldOut | None = None
    diagnosis: str = ""

    @property
    def poor(self) -> bool:
        return self.p_value < POOR_FIT_P_VALUE

    def as_dict(self, first_line: int | Sequence[int] = 0) -> dict[str, Any]:
        """JSON-ready; rows become file lines when ``first_line`` (the line of row 0, or every
        row's line) is given."""
        return {
            "chi2": self.chi2, "dof": self.dof, "p_value": self.p_value,
            "chi2_per_dof": self.chi2 / max(self.dof, 1e-300), "poor_fit": self.poor,
            "diagnosis": self.diagnosis,
            "dropped_outliers": [{"row": r, "leg": leg,
                                  "line": row_line(r, first_line) if _given(first_line) else None}
                                 for r, leg in self.dropped],
            "holdout": None if self.holdout is None else {
                "rows": self.holdout.rows, "residual_rms_m": self.holdout.residual_rms_m,
                "predicted_rms_m": self.holdout.predicted_rms_m,
                "nominal_rms_m": self.holdout.nominal_rms_m, "ratio": self.holdout.ratio},
        }

    def summary(self, first_line: int | Sequence[int] = 0) -> str:
        where = "line" if _given(first_line) else "row"
        lines = [f"goodness of fit: chi2 {self.chi2:.4g} for {self.dof:.1f} degrees of freedom "
                 f"(ratio {self.chi2 / max(self.dof, 1e-300):.3g}, p = {self.p_value:.3g})"
                 + (": POOR" if self.poor else "")]
        if self.dropped:
            listed = ", ".join(f"{where} {row_line(r, first_line)} leg {leg}"
                               for r, leg in self.dropped)
            lines.append(f"outliers dropped: {listed}")
        if self.holdout is not None:
            h = self.holdout
            lines.append(f"hold-out ({len(h.rows)} poses): residual rms {h.residual_rms_m:.3g} m "
                         f"vs {h.predicted_rms_m:.3g} m predicted (ratio {h.ratio:.3g}); "
                         f"the drawing gives {h.nominal_rms_m:.3g} m")
        if self.diagnosis:
            lines.append(self.diagnosis)
        return "\n".join(lines)


def constraint_covariances(geometry: Geometry, poses: FloatArray, readings: FloatArray,
                           noise: NoiseModel, keep: np.ndarray, estimator: str) -> FloatArray:
    """``(N, 6, 6)`` covariance of each pose's six constraints as the estimator models it
    (full for GLS, diagonal for per-leg), dropped equations removed."""
    if estimator == "gls":
        return pose_covariances(geometry, poses, noise, readings, keep=keep)
    variances = np.where(keep, row_variances(geometry, poses, noise, readings), 1e300)
    return np.einsum("kn,kj->nkj", variances, np.eye(N_LEGS))


def _effective_parameters(result: IdentificationResult, rows: FloatArray,
                          precision: FloatArray) -> float:
    r""":math:`\mathrm{tr}(C\,\sum_j J_j^TV_j^{-1}J_j)`: 42 without a prior."""
    if result.prior_std_m is None:
        return 42.0
    data = np.einsum("nia,nij,njb->ab", rows, precision, rows)
    return float(np.trace(result.covariance_m2 @ data))


def _diagnose(normalized: FloatArray, keep: np.ndarray, chi2: float, dof: float) -> str:
    z2 = np.where(keep, normalized**2, 0.0)
    per_row = z2.sum(axis=1)
    worst = np.argsort(per_row)[::-1]
    share = per_row[worst[:2]].sum() / max(z2.sum(), 1e-300)
    if share > 0.5:
        return (f"what looks wrong: rows {', '.join(str(int(r)) for r in worst[:2])} carry "
                f"{share:.0%} of the misfit: outliers (a wrong reading or pose in those rows)")
    scale = np.sqrt(chi2 / max(dof, 1e-300))
    return (f"what looks wrong: the residuals are {scale:.3g}x the noise model everywhere: "
            "wrong units (angles in degrees under q1..q3? readings in mm?), another platform's "
            "measurements, or noise figures (--position-noise, --angle-noise-deg, "
            "--reading-noise) below the instrument's")


def validated_identify(
    platform: Platform | Geometry,
    poses: ArrayLike,
    readings: ArrayLike,
    noise: NoiseModel = PAPER_NOISE,
    prior_std_m: PriorSpec = FROM_GEOMETRY,
    holdout: int = 0,
    seed: int = 0,
    reject_outliers: bool = True,
    estimator: str = "gls",
) -> tuple[IdentificationResult, FitValidation]:
    r"""Identify with outlier rejection, then test the fit and predict ``holdout`` poses
    (seeded choice) left out of it (module docstring).  With the GLS estimator the test uses
    each pose's full 6x6 constraint covariance, :math:`\chi^2 = \sum_j r_j^TV_j^{-1}r_j`,
    and outliers are judged on the marginal :math:`r_{ij}/\sqrt{V_{j,ii}}`."""
    nominal = platform.geometry if isinstance(platform, Platform) else platform
    poses, readings = validate_measurements(nominal, poses, readings)
    n = poses.shape[0]
    if holdout < 0 or holdout > n - 7:
        raise IdentificationError(f"--holdout {holdout}: keep at least 7 of the {n} poses for "
                                  "the fit")
    rng = np.random.default_rng(seed)
    held = np.sort(rng.choice(n, holdout, replace=False)) if holdout else np.zeros(0, int)
    keep = np.ones((N_LEGS, n), dtype=bool)
    keep[:, held] = False
    sigma = np.sqrt(row_variances(nominal, poses, noise, readings)).T  # (N, 6), marginal
    dropped: list[tuple[int, int]] = []
    budget = int(MAX_OUTLIER_FRACTION * keep.sum())
    while True:
        result = identify(nominal, poses, readings, noise, prior_std_m, keep=keep,
                          estimator=estimator)
        residuals = constraint_residuals(result.parameters, poses, readings).T  # (N, 6)
        normalized = residuals / sigma
        candidates = np.where(keep.T, np.abs(normalized), 0.0)
        row, leg = np.unravel_index(np.argmax(candidates), candidates.shape)
        if not reject_outliers or candidates[row, leg] <= OUTLIER_Z or len(dropped) >= budget:
            break
        keep[leg, row] = False
        dropped.append((int(row), int(leg) + 1))
    used = keep.T
    precision = np.linalg.inv(constraint_covariances(nominal, poses, readings, noise, keep,
                                                     estimator))
    kept_residuals = np.where(used, residuals, 0.0)
    chi2 = float(np.einsum("ni,nij,nj->", kept_residuals, precision, kept_residuals))
    rows = pose_major_rows(leg_jacobians(nominal, poses))
    dof = float(used.sum()) - _effective_parameters(result, rows, precision)
    p_value = float(chi_square.sf(chi2, dof)) if dof > 0 else 1.0
    held_out = None
    if held.size:
        model = nominal.with_parameters(result.parameters)
        residual = _leg_length_residual(model, poses[held], readings[held])
        drawing = _leg_length_residual(nominal, poses[held], readings[held])
        predicted = _predicted_residual_rms(result, nominal, poses, held, noise)
        held_out = HoldOut(rows=[int(r) for r in held],
                           residual_rms_m=float(np.sqrt(np.mean(residual**2))),
                           predicted_rms_m=predicted,
                           nominal_rms_m=float(np.sqrt(np.mean(drawing**2))))
    validation = FitValidation(chi2=chi2, dof=dof, p_value=p_value, normalized=normalized,
                               dropped=dropped, holdout=held_out)
    if validation.poor:
        validation = FitValidation(chi2, dof, p_value, normalized, dropped, held_out,
                                   _diagnose(normalized, used, chi2, dof))
    return result, validation


def _leg_length_residual(geometry: Geometry, poses: FloatArray, readings: FloatArray
                         ) -> FloatArray:
    from gough_pin import closed_form

    model = closed_form.readings(poses, geometry.base_anchors, geometry.platform_anchors,
                                 geometry.leg_offsets)
    return model - readings


def _predicted_residual_rms(result: IdentificationResult, nominal: Geometry, poses: FloatArray,
                            held: np.ndarray, noise: NoiseModel) -> float:
    """RMS leg-length residual the fit predicts on the held-out rows: noise plus parameter
    uncertainty, each converted from F (m²) to leg length by dividing by the leg length."""
    rows = pose_major_rows(leg_jacobians(nominal, poses[held]))  # (H, 6, 42)
    lengths = np.abs(leg_jacobians(nominal, poses[held])[:, :, 6]).T  # (H, 6): L + l
    parameter_var = np.einsum("nia,ab,nib->ni", rows, result.covariance_m2, rows)
    noise_var = row_variances(nominal, poses[held], noise).T
    return float(np.sqrt(np.mean((parameter_var + noise_var) / lengths**2)))


#: Lower-tail p-value below which the residuals are implausibly *small* for the noise model.
TOO_GOOD_P_VALUE = 1e-6


def lower_tail_p(chi2: float, dof: float) -> float:
    r""":math:`P(\chi^2_\nu \le \chi^2)`: tiny when the data are far less noisy than the stated
    noise model (noise figures too pessimistic; 1.0 when there are no degrees of freedom)."""
    return float(chi_square.cdf(chi2, dof)) if dof > 0 else 1.0


def too_good_warning(chi2: float, dof: float) -> str | None:
    r"""A warning when :math:`P(\chi^2_\nu \le \chi^2) <` :data:`TOO_GOOD_P_VALUE`: the
    residuals are :math:`\sqrt{\chi^2/\nu}` times the noise model, far below it.  The noise
    figures are then too pessimistic: the reported standard deviations are inflated by about
    :math:`1/\sqrt{\chi^2/\nu}`, and with a prior the fit leans on the drawing more than the
    data warrant.  ``None`` when the fit is not too good."""
    p_lower = lower_tail_p(chi2, dof)
    if p_lower >= TOO_GOOD_P_VALUE:
        return None
    scale = np.sqrt(chi2 / dof)
    return (f"the residuals are {scale:.3g}x the noise model (chi2/dof {chi2 / dof:.3g}, "
            f"lower-tail p = {p_lower:.2g}): the data are far less noisy than the stated noise "
            "(--position-noise, --angle-noise-deg, --reading-noise, --distribution are too "
            "pessimistic), so the reported std are inflated and a prior weighs too much; "
            "give the instrument's real figures")
