"""Compare planning methods for a measuring device: the rows of :mod:`gough_pin.studies.compare`
with the device plan (D on the forward-method information) and the device Monte Carlo
(:func:`~gough_pin.calibration.device_experiments.device_monte_carlo`).

Only the candidate methods plan for a device (random, detmax, convex, convex-detmax) and only
the D criterion; ``method@per-leg`` (an estimator of the pose instrument) has no meaning here.
Every method's Monte Carlo uses the same seed: with the same number of poses the trials draw
the same rigs and noise, so the difference to the first method is paired trial by trial
(when no trial of either failed; otherwise it is left out, NaN).
"""

from __future__ import annotations

import numpy as np

from gough_pin.calibration.device_experiments import device_monte_carlo
from gough_pin.calibration.monte_carlo import mean_interval
from gough_pin.design.candidate_pool import Candidates
from gough_pin.design.planner import make_candidates, plan, with_vertices
from gough_pin.errors import DesignError, GoughPinError
from gough_pin.kinematics.platform import Platform
from gough_pin.measurement.devices import Device
from gough_pin.measurement.simulation import NoiseModel
from gough_pin.pose import FloatArray
from gough_pin.progress import progress
from gough_pin.studies.compare import ComparisonRow

#: The methods that plan for a device (candidate methods, D criterion).
DEVICE_METHODS = ("random", "detmax", "convex", "convex-detmax")


def check_device_methods(methods: tuple[str, ...]) -> None:
    """Refuse a method a device plan cannot run (sqp, another criterion, an estimator)."""
    for method in methods:
        spec, at, _ = method.partition("@")
        name, colon, criterion = spec.partition(":")
        if at or name not in DEVICE_METHODS or (colon and criterion.upper() not in ("D", "O1")):
            raise DesignError(f"method {method!r} does not plan for a measuring device: a device "
                              f"plan is D on the forward-method information, by one of "
                              f"{', '.join(DEVICE_METHODS)} (no :criterion, no @estimator)")


def compare_device_methods(platform: Platform, device: Device, holdout_poses: FloatArray,
                           n: int, candidates: str | Candidates, methods: tuple[str, ...],
                           trials: int, seed: int, noise: NoiseModel,
                           encoder_gains: bool = False, perturbation_m: float | None = None,
                           prior_std_m: str | float | None = "perturbation",
                           show_progress: bool | None = None) -> list[ComparisonRow]:
    """One :class:`~gough_pin.studies.compare.ComparisonRow` per method (module docstring);
    ``mc_*``: the mean |parameter error| after calibration, in the truth's gauge."""
    check_device_methods(methods)
    pool = candidates if isinstance(candidates, Candidates) else make_candidates(
        platform, candidates, seed=seed)
    if isinstance(candidates, str) and candidates == "corners" and pool.poses.shape[0] < n:
        pool = with_vertices(platform, pool, n, seed, pool.stroke_margin)
    rows: list[ComparisonRow] = []
    reference = None
    for method in progress(methods, "methods", total=len(methods), enabled=show_progress):
        name = method.partition(":")[0]
        try:
            result = plan(platform, n, candidates=pool, method=name, seed=seed, device=device,
                          encoder_gains=encoder_gains, noise=noise)
            study = device_monte_carlo(platform.geometry, device, result.poses, holdout_poses,
                                       trials=trials, perturbation_m=perturbation_m,
                                       noise=noise, encoder_gains=encoder_gains, seed=seed,
                                       prior_std_m=prior_std_m)
        except GoughPinError as exc:
            rows.append(ComparisonRow.of_failure(method, pool.description, str(exc)))
            continue
        paired = study.after_m if study.failed_trials == 0 else None
        reference = paired if reference is None and not rows else reference
        difference, interval = float("nan"), (float("nan"), float("nan"))
        if paired is not None and reference is not None and len(paired) == len(reference):
            differences = paired - reference
            difference, interval = float(differences.mean()), mean_interval(differences)
        o, c = result.observability, result.certificate
        rows.append(ComparisonRow(
            method=method, candidates=pool.description, log_det=o.log_det, O1=o.O1, O2=o.O2,
            O3=o.O3, O4=o.O4, d_efficiency=c.exact_efficiency,
            d_efficiency_bound=c.exact_efficiency_bound, seconds=result.seconds,
            mc_mean_m=study.after_mean, mc_std_m=float(np.std(study.after_m)),
            mc_failed_trials=study.failed_trials, mc_mean_ci95_m=mean_interval(study.after_m),
            mc_paired_difference_m=difference, mc_paired_difference_ci95_m=interval))
    return rows
