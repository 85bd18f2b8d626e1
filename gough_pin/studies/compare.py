"""Compare planning methods on one candidate set: indices, certificates, time, Monte Carlo.

The table behind README's comparison: for each method, log det of the N-pose Jacobian,
O1-O4, D-efficiency against the relaxation bound, planning time, and the Monte Carlo error of
the 42 parameters after calibration with those poses.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from gough_pin.calibration.identification import ESTIMATORS
from gough_pin.calibration.monte_carlo import mean_interval, monte_carlo
from gough_pin.design.candidate_pool import Candidates
from gough_pin.design.criteria import check_criterion
from gough_pin.design.planner import METHODS, Plan, make_candidates, plan, with_vertices
from gough_pin.errors import DesignError, GoughPinError
from gough_pin.kinematics.platform import Platform
from gough_pin.measurement.simulation import PAPER_NOISE, NoiseModel
from gough_pin.progress import progress

#: Methods of :func:`gough_pin.design.planner.plan`; ``"method:criterion"`` picks a criterion
#: and ``"method@per-leg"`` calibrates the Monte Carlo with Daney's per-leg estimator instead
#: of the default joint GLS one.
DEFAULT_METHODS = ("random", "detmax", "convex", "convex-detmax", "convex-detmax@per-leg",
                   "convex-detmax:A", "convex-detmax:I", "sqp")


@dataclass(frozen=True)
class ComparisonRow:
    """One method's results (lengths in m)."""

    method: str
    candidates: str
    log_det: float
    O1: float
    O2: float
    O3: float
    O4: float
    d_efficiency: float
    d_efficiency_bound: float
    seconds: float
    mc_mean_m: float
    mc_std_m: float
    error: str = ""
    #: Monte Carlo trials that failed (counted, not fatal unless most fail).
    mc_failed_trials: int = 0
    #: 95 % interval of the mean error (normal approximation over the trials).
    mc_mean_ci95_m: tuple[float, float] = (float("nan"), float("nan"))
    #: mean error minus the first method's, paired on the same seeded trials (same truths,
    #: same noise draws), and its 95 % interval: a difference whose interval holds 0 is not
    #: resolved by this many trials.
    mc_paired_difference_m: float = float("nan")
    mc_paired_difference_ci95_m: tuple[float, float] = (float("nan"), float("nan"))

    @classmethod
    def of_failure(cls, method: str, candidates: str, error: str) -> ComparisonRow:
        """The row of a method whose plan or Monte Carlo failed: every figure NaN."""
        nan = float("nan")
        return cls(method, candidates, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan,
                   error=error)

    @property
    def failed(self) -> bool:
        return bool(self.error)


def compare_methods(
    platform: Platform,
    n: int = 18,
    candidates: str | Candidates = "corners",
    methods: tuple[str, ...] = DEFAULT_METHODS,
    trials: int = 1000,
    seed: int = 0,
    n_starts: int = 40,
    show_progress: bool | None = None,
    perturbation_m: float | None = None,
    noise: NoiseModel = PAPER_NOISE,
) -> tuple[list[ComparisonRow], dict[str, Plan]]:
    """Plan with each method on the same candidates and simulate each plan's calibration
    (robots perturbed by up to ``perturbation_m``; ``None``: the platform's default; measured
    with ``noise``).

    Every method is validated before any work starts; a method that fails at run time (a
    solver that cannot finish, too few candidates) becomes a row with its ``error`` and NaN
    figures, and the other rows are kept."""
    methods = validate_methods(methods)
    pool = candidates if isinstance(candidates, Candidates) else make_candidates(
        platform, candidates, seed=seed)
    if isinstance(candidates, str) and candidates == "corners" and pool.poses.shape[0] < n:
        pool = with_vertices(platform, pool, n, seed, pool.stroke_margin)
    rows, plans = [], {}
    reference: dict[int, float] | None = None  # the first method's per-trial mean error
    for method in progress(methods, "methods", total=len(methods), enabled=show_progress):
        spec, _, estimator = method.partition("@")
        name, _, criterion = spec.partition(":")
        try:
            result = plan(platform, n, candidates=pool, method=name,
                          criterion=criterion or "D", seed=seed, n_starts=n_starts)
            study = monte_carlo(platform, result.poses, trials=trials, seed=seed,
                                estimator=estimator or "gls", perturbation_m=perturbation_m,
                                noise=noise)
        except GoughPinError as exc:
            rows.append(ComparisonRow.of_failure(method, pool.description, str(exc)))
            continue
        o, c = result.observability, result.certificate
        per_trial = dict(zip(study.trial_index.tolist(), study.errors_after.mean(axis=1)))
        reference = per_trial if reference is None else reference
        common = sorted(set(per_trial) & set(reference))
        differences = np.array([per_trial[k] - reference[k] for k in common])
        paired = mean_interval(differences) if len(common) > 1 else (float("nan"),) * 2
        rows.append(ComparisonRow(
            method=method, candidates=pool.description, log_det=o.log_det, O1=o.O1, O2=o.O2,
            O3=o.O3, O4=o.O4, d_efficiency=c.exact_efficiency,
            d_efficiency_bound=c.exact_efficiency_bound, seconds=result.seconds,
            mc_mean_m=study.after_mean, mc_std_m=study.after_std,
            mc_failed_trials=study.failed_trials, mc_mean_ci95_m=study.after_mean_ci95,
            mc_paired_difference_m=float(differences.mean()) if len(common) else float("nan"),
            mc_paired_difference_ci95_m=paired))
        plans[method] = result
    return rows, plans


def validate_methods(methods: tuple[str, ...] | list[str]) -> tuple[str, ...]:
    """Check ``"method"`` / ``"method:criterion"`` names; raise :class:`DesignError` on the first
    bad one or on an empty list."""
    methods = tuple(methods)
    if not methods:
        raise DesignError(f"no method to compare: give some of {', '.join(METHODS)}")
    for method in methods:
        spec, _, estimator = method.partition("@")
        name, _, criterion = spec.partition(":")
        if name not in METHODS:
            raise DesignError(f"method must be one of {', '.join(METHODS)} (optionally "
                              f"method:criterion and @estimator); got {method!r}")
        if criterion:
            check_criterion(criterion)
        if estimator and estimator not in ESTIMATORS:
            raise DesignError(f"{method!r}: the estimator after @ must be one of "
                              f"{', '.join(ESTIMATORS)}")
    return methods


def markdown_table(rows: list[ComparisonRow]) -> str:
    """Rows as a Markdown table (errors in mm), with the Monte Carlo mean's 95 % interval and
    the paired difference (same seeded robots) to the first method, with its 95 % interval."""
    header = ("| candidates | method | log det | O1 | O2 | O3 | O4 | D-eff. vs relaxation | "
              "time [s] | MC error mean / std [mm] | mean, 95 % interval [mm] | "
              "minus the first method, paired, 95 % [mm] |\n"
              "|---|---|---|---|---|---|---|---|---|---|---|---|")
    lines = [header]

    def interval(bounds: tuple[float, float]) -> str:
        return f"[{bounds[0] * 1e3:.4f}, {bounds[1] * 1e3:.4f}]"

    for k, r in enumerate(rows):
        if r.failed:
            lines.append(f"| {r.candidates} | {r.method} | failed: {r.error} |||||||||||")
            continue
        paired = "(reference)" if k == 0 else (
            f"{r.mc_paired_difference_m * 1e3:+.4f} {interval(r.mc_paired_difference_ci95_m)}"
            if np.isfinite(r.mc_paired_difference_m) else "n/a")
        lines.append(
            f"| {r.candidates} | {r.method} | {r.log_det:.2f} | {r.O1:.4f} | {r.O2:.5f} | "
            f"{r.O3:.4f} | {r.O4:.2e} | {r.d_efficiency:.4f} | {r.seconds:.2f} | "
            f"{r.mc_mean_m * 1e3:.4f} / {r.mc_std_m * 1e3:.4f} | "
            f"{interval(r.mc_mean_ci95_m)} | {paired} |")
    return "\n".join(lines)


def rows_as_dicts(rows: list[ComparisonRow]) -> list[dict[str, float | str]]:
    return [{k: (float(v) if isinstance(v, (float, np.floating)) else v)
             for k, v in asdict(r).items()} for r in rows]
