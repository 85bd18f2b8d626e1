r"""A fit is not trusted until it is validated: goodness of fit, outliers, hold-out poses.

The inverse method's pose fit goes through the one validation of every fit,
:func:`gough_pin.calibration.fit_checks.validate_fit` (the forward method's device fits use
the same, :func:`validated_forward_identify`):

* **Goodness of fit**: :math:`\chi^2 = \sum_j r_j^TV_j^{-1}r_j + (\hat p - p_0)^TS^{-2}
  (\hat p - p_0)` (data and prior) against :math:`\chi^2_\nu`, :math:`\nu = m + q - p`
  (the effective parameter count :math:`\mathrm{tr}\,H` evaluated at the fitted point; see
  :mod:`~gough_pin.calibration.fit_checks`); :math:`p <`
  :data:`~gough_pin.calibration.fit_checks.SIGNIFICANCE` is a poor fit: residuals far above
  the noise model (angles in degrees under radian headers, another platform's file, noise
  figures that are not the instrument's).  The test is on the total; its message says which
  part is off (:func:`part_diagnosis`): the data part (whitened data residuals, expected
  :math:`m - \mathrm{tr}\,H_{dd}`) says whether the data are noisier or less noisy than the
  stated noise, the prior part (expected :math:`q - \mathrm{tr}\,H_{PP}`) whether the prior
  is tighter or looser than the data show.
* **Outliers by pose**: a pose (its six leg equations, correlated by the pose noise) is one
  observation group; a robust fit, then Baarda's data snooping on the groups' leverage- and
  correlation-corrected statistics, removes whole poses and reports each by its row (file
  line), with the minimal detectable bias of every pose.  When the data cannot say which pose
  is wrong the fit is refused, naming the candidates.
* **Hold-out**: ``holdout`` poses are left out of the fit; their leg-length residuals are
  compared with what the fit predicts for them,
  :math:`\sigma^2_{pred} = \sigma^2_{noise} + g^T\mathrm{Cov}(\hat p)\,g`; an RMS ratio near 1
  says the calibrated model predicts poses it has not seen.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from gough_pin.calibration.fit_checks import (
    PRIOR_SIGMAS,
    REDUNDANCY_FLOOR,
    SIGNIFICANCE,
    UNPLACED,
    ChiSquarePart,
    FitChecks,
    GoodnessOfFit,
    LinearizedFit,
    describe_flagged,
    describe_groups,
    describe_unplaced,
    name_groups,
    validate_fit,
)
from gough_pin.calibration.identification import (
    IdentificationResult,
    identify,
    validate_measurements,
)
from gough_pin.errors import IdentificationError
from gough_pin.kinematics.geometry import N_LEGS, N_PARAMETERS, Geometry, parameter_names
from gough_pin.kinematics.platform import Platform
from gough_pin.measurement.covariance import pose_covariances, row_variances
from gough_pin.measurement.jacobian import constraint_residuals, leg_jacobians, pose_major_rows
from gough_pin.measurement.prior import FROM_GEOMETRY, PriorSpec, resolve_prior
from gough_pin.measurement.simulation import PAPER_NOISE, NoiseModel
from gough_pin.pose import FloatArray

#: A fit whose chi-square p-value is below this is implausible under the noise model (the one
#: threshold of every fit, inverse and forward).
POOR_FIT_P_VALUE = SIGNIFICANCE
#: Reference line of the residual plot (normalized residual); outliers are decided by the
#: group tests, not by this.
OUTLIER_Z = 6.0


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
    r"""The checks of one fit (module docstring).

    Attributes:
        chi2, dof, p_value: the goodness-of-fit test (data plus prior).
        normalized: ``(N, 6)`` normalized residuals :math:`F/\sigma` of every row and leg
            (held-out rows included, at the final estimate).
        dropped: rows (poses, 0-based) removed as outliers.
        holdout: prediction of the held-out poses, or ``None``.
        diagnosis: what looks wrong, when the fit is refused.
        checks: the full validation (group statistics, minimal detectable biases,
            candidates, estimates that moved from the prior).
    """

    chi2: float
    dof: float
    p_value: float
    normalized: FloatArray
    dropped: list[int] = field(default_factory=list)
    holdout: HoldOut | None = None
    diagnosis: str = ""
    checks: FitChecks | None = None

    @property
    def poor(self) -> bool:
        """Refused: a poor fit, or an outlier the data cannot place."""
        if self.checks is not None:
            return self.checks.refused
        return self.p_value < POOR_FIT_P_VALUE

    @property
    def effective_parameters(self) -> float:
        return float("nan") if self.checks is None else self.checks.fit.effective_parameters

    def warnings(self, first_line: int | Sequence[int] = 0) -> list[str]:
        """The estimates that moved more than 3 prior std from the drawing, and the poses
        the others do not check (:func:`redundancy_warning`)."""
        if self.checks is None:
            return []
        out = []
        if self.checks.moved:
            listed = ", ".join(f"{name} ({sigmas:+.1f} sigma)" for name, sigmas in
                               self.checks.moved)
            out.append(f"moved more than {PRIOR_SIGMAS:g} prior std from the drawing: "
                       f"{listed}: the drawing or the data is wrong")
        weak = redundancy_warning(self.checks, first_line)
        return out + ([weak] if weak else [])

    def as_dict(self, first_line: int | Sequence[int] = 0) -> dict[str, Any]:
        """JSON-ready; rows become file lines when ``first_line`` (the line of row 0, or every
        row's line) is given."""
        def line(r: int) -> int | None:
            return row_line(r, first_line) if _given(first_line) else None

        out = {
            "chi2": self.chi2, "dof": self.dof, "p_value": self.p_value,
            "chi2_per_dof": self.chi2 / max(self.dof, 1e-300), "poor_fit": self.poor,
            "diagnosis": self.diagnosis,
            "dropped_outliers": [{"row": r, "line": line(r)} for r in self.dropped],
            "holdout": None if self.holdout is None else {
                "rows": self.holdout.rows, "residual_rms_m": self.holdout.residual_rms_m,
                "predicted_rms_m": self.holdout.predicted_rms_m,
                "nominal_rms_m": self.holdout.nominal_rms_m, "ratio": self.holdout.ratio},
        }
        if self.checks is not None:
            out["checks"] = self.checks.as_dict(lambda g: {"row": g, "line": line(g)})
        return out

    def summary(self, first_line: int | Sequence[int] = 0) -> str:
        where = "line" if _given(first_line) else "row"
        effective = ("" if self.checks is None else
                     f", {self.checks.fit.effective_parameters:.1f} effective parameters")
        lines = [f"goodness of fit: chi2 {self.chi2:.4g} for {self.dof:.1f} degrees of freedom "
                 f"(ratio {self.chi2 / max(self.dof, 1e-300):.3g}, p = {self.p_value:.3g}"
                 f"{effective})" + (": POOR" if self.poor else "")]
        if self.checks is not None and part_figures(self.checks.fit):
            lines.append(f"  chi2 {part_figures(self.checks.fit)}")
        if self.dropped:
            listed = ", ".join(f"{where} {row_line(r, first_line)}" for r in self.dropped)
            lines.append(f"outlier poses removed: {listed}")
        if self.checks is not None:
            used = self.checks.groups.used
            if used.any():
                worst = float(np.max(np.where(used, self.checks.groups.mdb_rows.max(axis=1),
                                              0.0)))
                lines.append(f"minimal detectable error of one reading (alpha "
                             f"{SIGNIFICANCE:g} over the poses, power 0.8): at most "
                             f"{worst:.3g} m")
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


def inverse_linearization(nominal: Geometry, poses: FloatArray, readings: FloatArray,
                          noise: NoiseModel, prior_std_m: FloatArray | None,
                          parameters: FloatArray, estimator: str = "gls") -> LinearizedFit:
    r"""The inverse-method fit as the whitened linear problem of
    :mod:`gough_pin.calibration.fit_checks`: a group is a pose (its six leg equations),
    whitened by the estimator's own constraint covariance (at the drawing, as the fit weighs
    them), the Jacobian at the fitted ``parameters``, the unknowns scaled by the prior std
    (:math:`z = (\theta - \theta_0)/s`); a physical row is one leg reading [m]."""
    keep = np.ones((N_LEGS, poses.shape[0]), dtype=bool)
    covariance = constraint_covariances(nominal, poses, readings, noise, keep, estimator)
    white = np.linalg.inv(np.linalg.cholesky(covariance))  # (N, 6, 6)
    residual = np.einsum("nij,jn->ni", white,
                         constraint_residuals(parameters, poses, readings))
    fitted = nominal.with_parameters(parameters)
    rows = pose_major_rows(leg_jacobians(fitted, poses, readings))  # (N, 6, 42)
    scale = prior_std_m if prior_std_m is not None else np.full(
        N_PARAMETERS, 1e-3 * nominal.length_scale_m)
    jacobian = np.einsum("nij,nja->nia", white, rows) * scale[None, None, :]
    if prior_std_m is None:
        prior_residual, prior_jacobian, names = np.zeros(0), np.zeros((0, N_PARAMETERS)), ()
    else:
        prior_residual = (parameters - nominal.parameter_vector()) / prior_std_m
        prior_jacobian, names = np.eye(N_PARAMETERS), tuple(parameter_names())
    lengths = readings + fitted.leg_offsets[None, :]  # dF_ij / dL_ij = -(L_ij + l_i)
    row_to_white = -white * lengths[:, None, :]
    return LinearizedFit(residual, jacobian, prior_residual, prior_jacobian, names,
                         row_to_white, "m")


def _noise_diagnosis(fit: GoodnessOfFit) -> str:
    """The data are noisier than stated everywhere: the data part's scale and figures, and
    whether the prior is off too (without the opening "what looks wrong: ")."""
    scale = np.sqrt(fit.chi2 / max(fit.dof, 1e-300))
    figures, prior = "", ""
    if fit.data is not None:  # the data part alone, not the lumped chi2
        scale = np.sqrt(fit.data.scale2)
        figures = (f" (their part of chi2 is {fit.data.chi2:.4g} against "
                   f"{fit.data.expected:.4g} expected)")
        if fit.prior is not None:
            prior = "; " + (part_diagnosis(fit, "high", only="prior")
                            if "prior" in [p.name for p in fit.off_parts("high")] else
                            _not_blamed(fit.prior))
    return (f"the data are noisier than the stated noise: the residuals are "
            f"{scale:.3g}x the noise model everywhere{figures}: wrong units (angles in degrees "
            "under q1..q3? readings in mm?), another platform's measurements, or noise figures "
            "(--position-noise, --angle-noise-deg, --reading-noise) below the instrument's"
            + prior)


#: Share of the misfit in the two worst records above which it is not "everywhere".
CONCENTRATED_SHARE = 0.5


def diagnosis(checks: FitChecks, normalized: FloatArray, first_line: int | Sequence[int] = 0,
              what: str = "pose") -> str:
    """What looks wrong with a refused fit, in one line, groups named by file line
    (``first_line``: the line of row 0) or by 0-based row.  A group is named as the cause only
    when removing it and refitting is shown to leave a fit that passes
    (:func:`~gough_pin.calibration.fit_checks.place_misfit`); a misfit that could come from a
    group the data cannot test, or that no single group explains, is said to be unplaced."""
    label = _labeller(first_line)
    if checks.candidates:
        return (f"what looks wrong: {describe_groups(checks.candidates, label)}: one of these "
                f"{what}s is wrong and the data cannot say which (each of them alone explains "
                "the misfit); remeasure them, or remove the wrong one")
    if checks.untestable or checks.unverified:
        return (f"what looks wrong: "
                f"{describe_unplaced(checks.untestable, checks.unverified, label, what)}; add "
                f"{what}s (gough-pin plan) or a prior (--prior-std) so that each one is "
                "checked by the others")
    flagged = [int(g) for g in np.flatnonzero(checks.groups.flagged & checks.groups.used)]
    if not checks.outliers_tested and flagged and not checks.fit.poor:
        return (f"what looks wrong: {describe_flagged(flagged, label, what)}; remeasure "
                f"{'them' if len(flagged) > 1 else 'it'}, or validate with outlier rejection")
    used = np.ones(normalized.shape[0], dtype=bool)
    used[checks.removed + checks.held_out] = False
    off = [part.name for part in checks.fit.off_parts("high")]
    z2 = np.where(used[:, None], normalized**2, 0.0).sum(axis=1)
    share = np.sort(z2)[::-1][:2].sum() / max(z2.sum(), 1e-300)
    unplaced = checks.outliers_tested and checks.reason.startswith(UNPLACED)
    if unplaced and share <= CONCENTRATED_SHARE:  # the reason's outcome, then its two causes
        text = (f"what looks wrong: {describe_unplaced([], [], label, what)}: removing no "
                f"single {what} makes the fit pass; remeasure, or, if the noise model is "
                f"wrong: {_noise_diagnosis(checks.fit)}")
    elif off == ["prior"]:  # the data fit their noise: the drawing is off more than its prior
        text = "what looks wrong: " + part_diagnosis(checks.fit, "high")
    elif share > CONCENTRATED_SHARE and not checks.outliers_tested:
        text = (f"what looks wrong: {share:.0%} of the misfit is in two {what}s: outliers "
                "perhaps (the validation ran without outlier rejection: which is not tested)")
    elif share > CONCENTRATED_SHARE:  # not everywhere, yet no single record explains it
        text = (f"what looks wrong: the misfit cannot be placed: {share:.0%} of it is in two "
                f"{what}s, but removing no single {what} makes the fit pass (more than one "
                f"{what} wrong, or an error the others absorb); remeasure, or check the noise "
                "figures")
    else:
        text = "what looks wrong: " + _noise_diagnosis(checks.fit)
    if checks.removed:
        text += f" (already removed as outliers: {', '.join(label(g) for g in checks.removed)})"
    return text


def _labeller(first_line: int | Sequence[int]) -> Callable[[int], str]:
    """A group's name: ``"line 4"`` (its file line) or ``"row 2"`` (0-based)."""
    return lambda g: f"line {row_line(g, first_line)}" if _given(first_line) else f"row {g}"


def redundancy_warning(checks: FitChecks, first_line: int | Sequence[int] = 0,
                       what: str = "pose") -> str | None:
    r"""A warning naming the groups of an accepted fit that are not redundant
    (:meth:`~gough_pin.calibration.fit_checks.GroupTests.not_redundant`): an error in one of
    them up to its minimal detectable bias passes the outlier tests, and moves the estimates
    by up to its external reliability :math:`\sqrt{\lambda_0(1-\lambda_{\min})/
    \lambda_{\min}}` standard deviations.  ``None`` when every group is redundant."""
    weak = checks.groups.not_redundant()
    if not weak:
        return None
    mdb = float(np.max(checks.groups.mdb_rows[weak]))
    shift = float(np.max(checks.groups.shift_sigma[weak]))
    return (f"{name_groups(weak, _labeller(first_line), what)} not redundant (less than "
            f"{REDUNDANCY_FLOOR:.0%} of an error there shows in the residuals): an error of up to "
            f"{mdb:.3g} {checks.row_unit} in one reading of "
            f"{'them' if len(weak) > 1 else 'it'} passes the outlier tests and moves the "
            f"estimates by up to {shift:.3g} std; add {what}s (gough-pin plan) or a prior "
            "(--prior-std)")


def holdout_rows(n: int, holdout: int, seed: int, keep_at_least: int
                 ) -> tuple[np.ndarray, np.ndarray]:
    """The one hold-out rule of every fit: ``holdout`` of the ``n`` records chosen at random
    (seeded), the others fitted; at least ``keep_at_least`` must stay in the fit (the inverse
    method needs 7 poses for 42 parameters, a device fit with its prior 2).  Returns the
    fitted and the held-out rows, sorted."""
    if holdout < 0 or holdout > n - keep_at_least:
        raise IdentificationError(f"--holdout {holdout}: keep at least {keep_at_least} of the "
                                  f"{n} records for the fit")
    rng = np.random.default_rng(seed)
    held = np.sort(rng.choice(n, holdout, replace=False)) if holdout else np.zeros(0, int)
    return np.setdiff1d(np.arange(n), held), held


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
    first_line: int | Sequence[int] = 0,
) -> tuple[IdentificationResult, FitValidation]:
    r"""Identify with outlier rejection by pose, then test the fit and predict ``holdout``
    poses (seeded choice) left out of it (module docstring and
    :func:`gough_pin.calibration.fit_checks.validate_fit`).  ``first_line``: the file line of
    row 0, to name rows in the diagnosis (0: name 0-based rows)."""
    nominal = platform.geometry if isinstance(platform, Platform) else platform
    poses, readings = validate_measurements(nominal, poses, readings)
    n = poses.shape[0]
    held = holdout_rows(n, holdout, seed, keep_at_least=7)[1]
    held_mask = np.zeros(n, dtype=bool)
    held_mask[held] = True
    prior = resolve_prior(nominal, prior_std_m)

    def refit(weights: FloatArray) -> tuple[LinearizedFit, IdentificationResult]:
        keep = np.repeat((weights > 0)[None, :], N_LEGS, axis=0)
        result = identify(nominal, poses, readings, noise, prior, keep=keep,
                          estimator=estimator)
        return inverse_linearization(nominal, poses, readings, noise, prior.std_m,
                                     result.parameters, estimator), result

    checks, result = validate_fit(refit, n, held_mask, reject_outliers)
    sigma = np.sqrt(row_variances(nominal, poses, noise, readings)).T  # (N, 6), marginal
    normalized = constraint_residuals(result.parameters, poses, readings).T / sigma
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
    text = diagnosis(checks, normalized, first_line) if checks.refused else ""
    validation = FitValidation(chi2=checks.fit.chi2, dof=checks.fit.dof,
                               p_value=checks.fit.p_value, normalized=normalized,
                               dropped=checks.removed, holdout=held_out, diagnosis=text,
                               checks=checks)
    return result, validation


def _leg_length_residual(geometry: Geometry, poses: FloatArray, readings: FloatArray
                         ) -> FloatArray:
    from gough_pin.kinematics import closed_form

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
    from scipy.stats import chi2 as chi_square

    return float(chi_square.cdf(chi2, dof)) if dof > 0 else 1.0


def part_figures(fit: GoodnessOfFit) -> str:
    """``"data part 30.9 (expected 41.2 +- 9.1), prior part 2.01 (expected 38.8 +- 8.8)"``:
    each part of chi2 against its mean and std when the noise and the prior are right
    (empty when the fit has no split)."""
    parts = [part for part in (fit.data, fit.prior) if part is not None]
    return ", ".join(f"{part.name} part {part.chi2:.4g} (expected {part.expected:.4g} +- "
                     f"{part.std:.2g})" for part in parts)


def part_diagnosis(fit: GoodnessOfFit, direction: str, only: str | None = None) -> str:
    """Which part of chi2 is off when the total went ``direction`` (``"high"``: a poor fit,
    ``"low"``: too good), in words, with the figures and what to do (module docstring);
    ``only="prior"``: that part's sentence alone."""
    sentences = []
    for part in fit.off_parts(direction):
        if only is not None and part.name != only:
            continue
        scale = np.sqrt(part.scale2)
        figures = f"its part of chi2 is {part.chi2:.4g} against {part.expected:.4g} expected"
        if part.name == "data" and direction == "high":
            sentences.append(
                f"the data are noisier than the stated noise: {figures} (about {scale:.3g}x "
                "the stated noise): the noise figures (--position-noise, --angle-noise-deg, "
                "--reading-noise, --distribution) are below the instrument's, or the model "
                "misses an error")
        elif part.name == "data":
            sentences.append(
                f"the data are far less noisy than the stated noise: {figures} (about "
                f"{scale:.3g}x the stated noise): --position-noise, --angle-noise-deg, "
                "--reading-noise, --distribution are too pessimistic, so the reported std are "
                "inflated and a prior weighs too much; give the instrument's real figures")
        elif direction == "high":
            sentences.append(
                f"the prior is tighter than the data show: {figures}: the parameters spread "
                f"about {scale:.3g}x the prior std about the drawing; give a --prior-std closer to "
                f"the real tolerance (about {scale:.3g}x the current one), or the drawing is "
                "not this platform's")
        else:
            sentences.append(
                f"the prior is looser than the data show: {figures}: the parameters spread "
                f"only about {scale:.3g}x the prior std about the drawing (the platform is built "
                "closer to the drawing than the prior says); a --prior-std closer to the real "
                f"tolerance (about {scale:.3g}x the current one) weighs the drawing right")
    others = [part for part in (fit.data, fit.prior) if part is not None and only is None
              and part.name not in {off.name for off in fit.off_parts(direction)}]
    sentences += [_not_blamed(part) for part in others]
    return "; ".join(sentences)


def _not_blamed(part: ChiSquarePart) -> str:
    """The sentence of a part that is not off (its tail at the other part's estimated scale
    is not small): "as stated" only when it is within 3 std of its own expectation; above
    that, its excess is what the other part's misfit explains, and it cannot be judged apart
    from it."""
    what = "the data noise" if part.name == "data" else "the prior"
    other = "prior" if part.name == "data" else "data"
    if part.chi2 - part.expected > 3.0 * part.std:
        return (f"{what} cannot be judged apart from the {other}'s misfit ({part}, what the "
                f"{other}'s misfit explains)")
    return f"{what} is as stated ({part})"


def too_good_warning(chi2: float, dof: float, fit: GoodnessOfFit | None = None
                     ) -> str | None:
    r"""A warning when :math:`P(\chi^2_\nu \le \chi^2) <` :data:`TOO_GOOD_P_VALUE`: the
    residuals are :math:`\sqrt{\chi^2/\nu}` times the noise model, far below it.  The noise
    figures are then too pessimistic: the reported standard deviations are inflated by about
    :math:`1/\sqrt{\chi^2/\nu}`, and with a prior the fit leans on the drawing more than the
    data warrant.  With the split ``fit`` the warning names the part that is low: the data
    (noise too pessimistic) or the prior (looser than the data show, the data noise as
    stated).  ``None`` when the fit is not too good."""
    p_lower = lower_tail_p(chi2, dof)
    if p_lower >= TOO_GOOD_P_VALUE:
        return None
    if fit is not None and fit.data is not None:
        return (f"chi2 is far below its degrees of freedom (chi2/dof {chi2 / dof:.3g}, "
                f"lower-tail p = {p_lower:.2g}): {part_diagnosis(fit, 'low')}")
    scale = np.sqrt(chi2 / dof)
    return (f"the residuals are {scale:.3g}x the noise model (chi2/dof {chi2 / dof:.3g}, "
            f"lower-tail p = {p_lower:.2g}): the data are far less noisy than the stated noise "
            "(--position-noise, --angle-noise-deg, --reading-noise, --distribution are too "
            "pessimistic), so the reported std are inflated and a prior weighs too much; "
            "give the instrument's real figures")


def validated_forward_identify(nominal: Geometry, device: Any, readings: FloatArray,
                               measured: FloatArray, noise: NoiseModel | None = None,
                               held_out: np.ndarray | None = None,
                               reject_outliers: bool = True,
                               first_line: int | Sequence[int] = 0,
                               **options: Any) -> tuple[Any, FitChecks, str]:
    """The forward method's device fit (pose device or tracker points) through the same
    validation as the pose fit: a group is a pose's device rows (a tracker shot), removed
    whole; ``held_out (n,)`` bools: poses kept out of the fit (hold-out); ``options`` go to
    :func:`~gough_pin.calibration.forward_identification.forward_identify`.  Returns the
    final :class:`~gough_pin.calibration.forward_identification.ForwardCalibration` (fitted
    without the removed and held-out poses), the checks and, when refused, the diagnosis."""
    from gough_pin.calibration.forward_identification import forward_identify

    readings = np.asarray(readings, dtype=float)
    measured = np.asarray(measured, dtype=float)

    def refit(weights: FloatArray) -> tuple[LinearizedFit, Any]:
        fit = forward_identify(nominal, device, readings, measured, noise,
                               pose_weights=weights, **options)
        return fit.linearized, fit

    checks, fit = validate_fit(refit, len(readings), held_out, reject_outliers)
    text = ""
    if checks.refused:
        whitened = fit.linearized.residual
        text = diagnosis(checks, whitened, first_line,
                         what=getattr(device, "record_noun", "pose"))
    return fit, checks, text
