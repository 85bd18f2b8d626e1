"""Monte Carlo of 1000 trials x 18 poses: batched Gauss-Newton vs per-trial, per-leg loops.

Baselines, on the same simulated data and with identical estimates checked:
* ``least_squares`` with its default finite-difference Jacobian (the naive loop);
* ``least_squares(method="lm")`` with the analytic Jacobian (gough_pin's own per-leg path).
Run: python benchmarks/bench_calibration.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import median_seconds  # noqa: E402

import gough_pin  # noqa: E402
from gough_pin.calibration import identify, identify_batch, monte_carlo  # noqa: E402
from gough_pin.kinematics.workspace_sampling import random_feasible_poses  # noqa: E402
from gough_pin.measurement.covariance import row_variances  # noqa: E402
from gough_pin.measurement.jacobian import constraint_residuals  # noqa: E402
from gough_pin.measurement.simulation import PAPER_NOISE, simulate_experiments  # noqa: E402

PRIOR = np.full(42, 5e-3 / np.sqrt(3))  # the Monte Carlo's default prior


def naive_trial(nominal, poses, readings) -> np.ndarray:
    """Per-leg least_squares with scipy's default options (2-point Jacobian, TRF) on the
    same cost: noise-weighted residuals plus the prior rows."""
    start = nominal.parameter_vector().reshape(6, 7)
    weights = 1.0 / np.sqrt(row_variances(nominal, poses, PAPER_NOISE, readings))
    out = np.empty((6, 7))
    for leg in range(6):
        def fun(p, leg=leg):
            full = nominal.parameter_vector().copy()
            full[7 * leg: 7 * leg + 7] = p
            data = constraint_residuals(full, poses, readings)[leg] * weights[leg]
            return np.concatenate([data, (p - start[leg]) / PRIOR[7 * leg: 7 * leg + 7]])

        out[leg] = least_squares(fun, start[leg], xtol=1e-15, ftol=1e-15, gtol=1e-15).x
    return out.ravel()


def main() -> None:
    platform = gough_pin.load_platform()
    nominal = platform.geometry
    poses = random_feasible_poses(platform, 18, seed=0)
    sim = simulate_experiments(nominal, poses, 1000, seed=1)
    batched, _ = identify_batch(nominal, sim.measured_poses, sim.readings, prior_std_m=PRIOR,
                                estimator="per-leg")
    subset = 40

    def lm_trial(t: int) -> np.ndarray:
        return identify(nominal, sim.measured_poses[t], sim.readings[t], prior_std_m=PRIOR,
                        method="lm", estimator="per-leg").parameters

    naive = np.array([naive_trial(nominal, sim.measured_poses[t], sim.readings[t])
                      for t in range(subset)])
    lm = np.array([lm_trial(t) for t in range(subset)])
    print(f"max |batched - LM loop| = {np.abs(batched[:subset] - lm).max():.2e} m, "
          f"max |batched - naive loop| = {np.abs(batched[:subset] - naive).max():.2e} m")

    t_batch = median_seconds(
        lambda: identify_batch(nominal, sim.measured_poses, sim.readings, prior_std_m=PRIOR,
                               estimator="per-leg"), 5) / 1000
    t_naive = median_seconds(lambda: [naive_trial(nominal, sim.measured_poses[t],
                                                  sim.readings[t]) for t in range(subset)],
                             3) / subset
    t_lm = median_seconds(lambda: [lm_trial(t) for t in range(subset)], 3) / subset
    print(f"per trial: batched GN {t_batch * 1e3:.3f} ms, LM analytic loop {t_lm * 1e3:.2f} ms, "
          f"naive least_squares loop {t_naive * 1e3:.1f} ms")
    print(f"speed-up vs naive loop: {t_naive / t_batch:.0f}x; vs analytic LM loop: "
          f"{t_lm / t_batch:.0f}x")
    wall = median_seconds(lambda: monte_carlo(platform, poses, trials=1000, seed=1,
                                              estimator="per-leg"), 5)
    gls = median_seconds(lambda: monte_carlo(platform, poses, trials=1000, seed=1), 5)
    print(f"monte_carlo(1000 trials x 18 poses) wall time: per-leg {wall:.3f} s, joint GLS "
          f"(default) {gls:.3f} s ({gls / wall:.1f}x the per-leg one)")


if __name__ == "__main__":
    main()
