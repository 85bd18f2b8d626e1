r"""Monte Carlo validation of a pose set (Daney, section 7; Figures 3 and 4).

Each trial draws a true robot (nominal + perturbation), simulates noisy measurements at the
pose set, identifies the 42 parameters from the nominal geometry and records
:math:`|\hat p - p|`.  By default the identification uses the prior that the simulation
really has: the nominal geometry with std ``perturbation_m / sqrt(3)`` (the std of the uniform
perturbation), so "after" is the maximum a posteriori estimate and cannot be worse than
"before" in expectation; ``prior_std_m=None`` gives the paper's unregularized fit.  The
linearized prediction of :mod:`gough_pin.calibration.identification` gives the expected
per-parameter standard deviation to compare with.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from gough_pin.calibration.identification import check_identifiable, identify_batch
from gough_pin.errors import DesignError, ForwardKinematicsError, GoughPinError
from gough_pin.kinematics.geometry import N_PARAMETERS, Geometry, parameter_names
from gough_pin.kinematics.platform import Platform
from gough_pin.measurement.covariance import estimate_covariance
from gough_pin.measurement.jacobian import leg_jacobians
from gough_pin.measurement.observability import Observability, block_observability
from gough_pin.measurement.prior import default_perturbation, resolve_prior
from gough_pin.measurement.simulation import PAPER_NOISE, NoiseModel, simulate_experiments
from gough_pin.pose import FloatArray, as_pose_batch
from gough_pin.progress import progress

#: Daney's Figure 3 numbers [m]: (mean, std) of |error| over the 42 parameters.
PAPER_FIGURE3_M = {
    "before": (0.2705e-2, 0.1450e-2),
    "random_18": (0.0335e-2, 0.0444e-2),
    "selected_18": (0.0023e-2, 0.0017e-2),
}


@dataclass(frozen=True)
class MonteCarloResult:
    """Outcome of ``T`` simulated calibrations on one pose set (lengths in m).

    Attributes:
        errors_before: ``(T, 42)`` ``|p_nominal - p_true|``.
        errors_after: ``(T, 42)`` ``|p_estimated - p_true|``.
        simulated_std: ``(42,)`` standard deviation over trials of ``p_estimated - p_true``.
        predicted_std: ``(42,)`` linearized prediction of the same.
        prior_std: ``(42,)`` the prior std used, or ``None``.
        observability: indices of the pose set's Jacobian.
        n_poses, trials, seed: how it was run (``trials`` asked for).
        failed_trials: trials that failed (a simulated robot that cannot reach the
            commanded readings, a fit that did not converge); the statistics are over the
            others.
    """

    errors_before: FloatArray
    errors_after: FloatArray
    simulated_std: FloatArray
    predicted_std: FloatArray
    prior_std: FloatArray | None
    observability: Observability
    n_poses: int
    trials: int
    seed: int
    failed_trials: int = 0
    #: ``(completed,)`` the index of each completed trial (its seeded truth and noise), for
    #: paired comparisons of pose sets on the same trials.
    trial_index: np.ndarray | None = None

    @property
    def before_mean(self) -> float:
        return float(self.errors_before.mean())

    @property
    def before_std(self) -> float:
        return float(self.errors_before.std())

    @property
    def after_mean(self) -> float:
        return float(self.errors_after.mean())

    @property
    def after_std(self) -> float:
        return float(self.errors_after.std())

    @property
    def completed_trials(self) -> int:
        return self.trials - self.failed_trials

    @property
    def after_mean_ci95(self) -> tuple[float, float]:
        """95 % interval of the mean |error| after (normal approximation over the trials'
        mean errors, which are independent)."""
        return mean_interval(self.errors_after.mean(axis=1))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (lengths in m)."""
        return {
            "n_poses": self.n_poses,
            "trials": self.trials,
            "failed_trials": self.failed_trials,
            "completed_trials": self.completed_trials,
            "seed": self.seed,
            "before_mean_m": self.before_mean,
            "before_std_m": self.before_std,
            "after_mean_m": self.after_mean,
            "after_mean_ci95_m": list(self.after_mean_ci95),
            "after_std_m": self.after_std,
            "observability": self.observability.as_dict(),
            "per_parameter": {
                name: {
                    "mean_abs_error_before_m": float(before),
                    "mean_abs_error_after_m": float(after),
                    "simulated_std_m": float(sim),
                    "predicted_std_m": float(pred),
                }
                for name, before, after, sim, pred in zip(
                    parameter_names(), self.errors_before.mean(axis=0),
                    self.errors_after.mean(axis=0), self.simulated_std, self.predicted_std)
            },
        }

    def __repr__(self) -> str:
        return (f"MonteCarloResult({self.trials} trials x {self.n_poses} poses: before "
                f"{self.before_mean * 1e3:.4g} / {self.before_std * 1e3:.4g} mm, after "
                f"{self.after_mean * 1e3:.4g} / {self.after_std * 1e3:.4g} mm (mean / std))")


def monte_carlo(
    platform: Platform,
    poses: ArrayLike,
    trials: int = 1000,
    seed: int = 0,
    perturbation_m: float | None = None,
    noise: NoiseModel = PAPER_NOISE,
    chunk: int = 250,
    show_progress: bool | None = None,
    prior_std_m: ArrayLike | None | str = "perturbation",
    estimator: str = "gls",
) -> MonteCarloResult:
    """Simulate ``trials`` calibrations of ``platform`` measured at ``poses (N, 6)``.

    ``perturbation_m``: half-width of the uniform perturbation, ``None``: the platform's
    default (:func:`~gough_pin.measurement.prior.default_perturbation`).
    ``prior_std_m``: ``"perturbation"`` (default, ``perturbation_m / sqrt(3)``), numbers [m],
    ``"geometry"`` (the geometry's tolerance) or ``None`` (no prior, the paper's method).
    ``estimator``: ``"gls"`` (joint, default) or ``"per-leg"`` (Daney's)."""
    if trials < 2:
        raise DesignError(f"a Monte Carlo study needs at least 2 trials, got {trials}")
    poses, _ = as_pose_batch(poses, "poses")
    nominal = platform.geometry
    if perturbation_m is None:
        perturbation_m = default_perturbation(nominal)
    prior = resolve_prior(nominal, prior_std_m, perturbation_m).std_m
    check_identifiable(nominal, poses, with_prior=prior is not None)
    simulated = simulate_experiments(nominal, poses, trials, seed=seed,
                                     perturbation_m=perturbation_m, noise=noise,
                                     allow_failures=True)
    estimates = np.full_like(simulated.true_parameters, np.nan)
    good = np.flatnonzero(simulated.reached)
    starts = range(0, len(good), chunk)
    for start in progress(starts, "Monte Carlo", total=len(starts), enabled=show_progress):
        rows = good[start:start + chunk]
        estimates[rows] = _identify_surviving(nominal, simulated.measured_poses[rows],
                                              simulated.readings[rows], noise, prior,
                                              estimator)
    ok = np.all(np.isfinite(estimates), axis=1)
    check_failures(int((~ok).sum()), trials, "Monte Carlo",
                   f"a simulated robot cannot reach the commanded readings (perturbation "
                   f"{perturbation_m:g} m on this platform) or its fit did not converge")
    error = estimates[ok] - simulated.true_parameters[ok]
    return MonteCarloResult(
        errors_before=np.abs(nominal.parameter_vector()[None] - simulated.true_parameters[ok]),
        errors_after=np.abs(error),
        simulated_std=error.std(axis=0, ddof=1),
        predicted_std=np.sqrt(np.diag(estimate_covariance(nominal, poses, noise, prior,
                                                          estimator=estimator))),
        prior_std=prior,
        observability=block_observability(leg_jacobians(nominal, poses)),
        n_poses=poses.shape[0],
        trials=trials,
        seed=seed,
        failed_trials=int((~ok).sum()),
        trial_index=np.flatnonzero(ok),
    )


#: A Monte Carlo is fatal only when more than this fraction of its trials fail.
MAX_FAILED_FRACTION = 0.5


def check_failures(failed: int, trials: int, what: str, why: str) -> None:
    """Raise when most trials failed (more than :data:`MAX_FAILED_FRACTION`); a few failed
    trials are counted and reported, not fatal."""
    if failed > MAX_FAILED_FRACTION * trials:
        raise ForwardKinematicsError(
            f"{what}: {failed} of {trials} trials failed ({why}): reduce the perturbation "
            "(--perturbation) or use poses further from the workspace boundary")


def mean_interval(values: FloatArray, level: float = 0.95) -> tuple[float, float]:
    """Normal-approximation interval of the mean of independent ``values``."""
    from scipy.stats import norm

    values = np.asarray(values, dtype=float)
    half = float(norm.ppf(0.5 + level / 2) * values.std(ddof=1) / np.sqrt(len(values))) \
        if len(values) > 1 else float("nan")
    centre = float(values.mean())
    return centre - half, centre + half


def _identify_surviving(nominal: Geometry, measured: FloatArray, readings: FloatArray,
                        noise: NoiseModel, prior: FloatArray | None, estimator: str
                        ) -> FloatArray:
    """Batched estimates ``(T, 42)``; when the batch does not converge, trial by trial, a
    failed trial's row NaN."""
    try:
        return identify_batch(nominal, measured, readings, noise=noise, prior_std_m=prior,
                              estimator=estimator)[0]
    except GoughPinError:
        out = np.full((len(measured), N_PARAMETERS), np.nan)
        for k in range(len(measured)):
            try:
                out[k] = identify_batch(nominal, measured[k:k + 1], readings[k:k + 1],
                                        noise=noise, prior_std_m=prior,
                                        estimator=estimator)[0][0]
            except GoughPinError:
                pass
        return out
