"""Daney's Figures 3 and 4 reproduced: calibration error of random against selected poses.

* Figure 3: per-parameter mean error before calibration, after calibration with N random
  poses and after calibration with N selected poses (N = 18).
* Figure 4: mean error against the number of poses (8 to 50) for random and selected sets.

Data come back as dataclasses (JSON-ready with ``to_dict``); ``plot_*`` write PNG files with
matplotlib's Agg backend.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gough_pin.calibration.monte_carlo import PAPER_FIGURE3_M, MonteCarloResult, monte_carlo
from gough_pin.calibration.validation import FitValidation
from gough_pin.platform import Platform
from gough_pin.plotting import pyplot, save_png
from gough_pin.pose import FloatArray
from gough_pin.progress import progress


@dataclass(frozen=True)
class Figure3:
    """Figure 3 data: the two Monte Carlo studies (random and selected poses), and the
    mean error of many other random pose sets (one random draw is one sample of a wide
    distribution: the band says where it lies)."""

    random: MonteCarloResult
    selected: MonteCarloResult
    random_draws_m: list[float] = field(default_factory=list)

    def random_band(self) -> dict[str, float]:
        """Median and 10-90 % band of the mean error over :attr:`random_draws_m` [m]."""
        if not self.random_draws_m:
            return {}
        draws = np.array(self.random_draws_m)
        return {"draws": int(draws.size), "median": float(np.median(draws)),
                "p10": float(np.percentile(draws, 10)), "p90": float(np.percentile(draws, 90))}

    def to_dict(self) -> dict[str, Any]:
        return {
            "n_poses": self.random.n_poses,
            "trials": self.random.trials,
            "ours_m": {
                "before": [self.random.before_mean, self.random.before_std],
                "random": [self.random.after_mean, self.random.after_std],
                "selected": [self.selected.after_mean, self.selected.after_std],
            },
            "random_band_m": self.random_band(),
            "paper_m": {k: list(v) for k, v in PAPER_FIGURE3_M.items()},
            "improvement_random_over_selected": self.random.after_mean / self.selected.after_mean,
            "paper_improvement": PAPER_FIGURE3_M["random_18"][0] / PAPER_FIGURE3_M[
                "selected_18"][0],
            "observability": {"random": self.random.observability.as_dict(),
                              "selected": self.selected.observability.as_dict()},
            "per_parameter_mean_m": {
                "before": self.random.errors_before.mean(axis=0).tolist(),
                "random": self.random.errors_after.mean(axis=0).tolist(),
                "selected": self.selected.errors_after.mean(axis=0).tolist(),
            },
        }


def figure3(platform: Platform, random_poses: FloatArray, selected_poses: FloatArray,
            trials: int = 1000, seed: int = 0,
            other_random: Callable[[int], FloatArray] | None = None, draws: int = 60,
            draw_trials: int = 200) -> Figure3:
    """Monte Carlo of both pose sets with the same seed (same true robots and noise draws);
    with ``other_random(k)`` (the k-th other random pose set), also the mean error of
    ``draws`` of them (``draw_trials`` trials each) for the band."""
    band = [] if other_random is None else [
        monte_carlo(platform, other_random(k), trials=draw_trials, seed=seed).after_mean
        for k in progress(range(draws), "random pose sets", total=draws)]
    return Figure3(random=monte_carlo(platform, random_poses, trials=trials, seed=seed),
                   selected=monte_carlo(platform, selected_poses, trials=trials, seed=seed),
                   random_draws_m=band)


@dataclass(frozen=True)
class Figure4:
    """Mean |error| (m) after calibration against the number of poses."""

    counts: list[int]
    random_mean_m: list[float]
    selected_mean_m: list[float]
    before_mean_m: float

    def to_dict(self) -> dict[str, Any]:
        return {"counts": self.counts, "random_mean_m": self.random_mean_m,
                "selected_mean_m": self.selected_mean_m, "before_mean_m": self.before_mean_m}


def figure4(platform: Platform, random_poses: Callable[[int], FloatArray],
            selected_poses: Callable[[int], FloatArray], counts: Sequence[int] = range(8, 51),
            trials: int = 200, seed: int = 0, show_progress: bool | None = None) -> Figure4:
    """For each N in ``counts``: Monte Carlo of ``random_poses(N)`` and ``selected_poses(N)``."""
    random_means, selected_means, before = [], [], 0.0
    for n in progress(list(counts), "Figure 4", enabled=show_progress):
        random_study = monte_carlo(platform, random_poses(n), trials=trials, seed=seed)
        selected_study = monte_carlo(platform, selected_poses(n), trials=trials, seed=seed)
        random_means.append(random_study.after_mean)
        selected_means.append(selected_study.after_mean)
        before = random_study.before_mean
    return Figure4(counts=list(counts), random_mean_m=random_means,
                   selected_mean_m=selected_means, before_mean_m=before)


def plot_figure3(data: Figure3, path: str | os.PathLike[str]) -> Path:
    """Grouped bars of the per-parameter mean error (mm, log scale), PNG."""
    plt = pyplot()
    per = data.to_dict()["per_parameter_mean_m"]
    index = np.arange(42)
    fig, ax = plt.subplots(figsize=(11, 4.2), dpi=110)
    for offset, (key, label, color) in enumerate(
            (("before", "before calibration", "#999999"),
             ("random", f"{data.random.n_poses} random poses", "#e07b00"),
             ("selected", f"{data.selected.n_poses} selected poses", "#1f5fbf"))):
        ax.bar(index + (offset - 1) * 0.28, np.array(per[key]) * 1e3, width=0.28, label=label,
               color=color)
    ax.set_yscale("log")
    ax.set_xlabel("kinematic parameter (a_i, b_i, l_i per leg)")
    ax.set_ylabel("mean |error| [mm]")
    band = data.random_band()
    if band:
        ax.axhspan(band["p10"] * 1e3, band["p90"] * 1e3, color="#e07b00", alpha=0.12,
                   label=f"mean error of {band['draws']} other random sets (10-90 %)")
        ax.axhline(band["median"] * 1e3, color="#e07b00", linestyle="--", linewidth=1,
                   label="their median")
    ax.axhline(data.selected.after_mean * 1e3, color="#1f5fbf", linestyle="--", linewidth=1,
               label="selected: mean")
    ratio = data.random.after_mean / data.selected.after_mean
    ax.set_title(f"Figure 3 reproduced: {data.random.trials} trials; selected poses reduce the "
                 f"error {ratio:.1f}x vs random")
    ax.set_xticks(index[::7] + 3, [f"leg {k}" for k in range(1, 7)])
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=3, frameon=False)
    fig.tight_layout()
    return save_png(fig, path)


def plot_figure4(data: Figure4, path: str | os.PathLike[str]) -> Path:
    """Mean error against number of poses (mm, log scale), PNG."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.2), dpi=110)
    ax.axhline(data.before_mean_m * 1e3, color="#999999", linestyle="--",
               label="before calibration")
    ax.plot(data.counts, np.array(data.random_mean_m) * 1e3, "o-", color="#e07b00", ms=3,
            label="random poses")
    ax.plot(data.counts, np.array(data.selected_mean_m) * 1e3, "s-", color="#1f5fbf", ms=3,
            label="selected poses (convex + DETMAX on corners)")
    ax.set_yscale("log")
    ax.set_xlabel("number of measurement poses")
    ax.set_ylabel("mean |error| over 42 parameters [mm]")
    ax.set_title("Figure 4 reproduced")
    ax.legend()
    fig.tight_layout()
    return save_png(fig, path)


def plot_monte_carlo(result: MonteCarloResult, path: str | os.PathLike[str]) -> Path:
    """Per parameter: mean |error| after calibration, Monte Carlo std and predicted std (mm)."""
    plt = pyplot()
    index = np.arange(42)
    fig, ax = plt.subplots(figsize=(11, 4), dpi=110)
    ax.bar(index, result.errors_after.mean(axis=0) * 1e3, color="#1f5fbf", alpha=0.6,
           label="mean |error| after calibration")
    ax.plot(index, result.simulated_std * 1e3, "o", color="#e07b00", label="Monte Carlo std")
    ax.plot(index, result.predicted_std * 1e3, "_", color="k", ms=12, mew=2,
            label="predicted std (linearized)")
    ax.set_yscale("log")
    ax.set_xticks(index[::7] + 3, [f"leg {k}" for k in range(1, 7)])
    ax.set_ylabel("[mm]")
    ax.set_title(f"{result.trials} trials x {result.n_poses} poses: before "
                 f"{result.before_mean * 1e3:.3g} mm, after {result.after_mean * 1e3:.3g} mm "
                 "(mean |error|)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return save_png(fig, path)


def plot_residuals(validation: FitValidation, path: str | os.PathLike[str],
                   first_line: int = 2) -> Path:
    """Normalized residuals :math:`z = F / \\sigma` of every pose and leg (bars per pose, one
    colour per leg), a reference line at 6, poses removed as outliers shaded red and held-out
    poses grey; the title carries the goodness-of-fit test."""
    from gough_pin.calibration.validation import OUTLIER_Z

    plt = pyplot()
    z = validation.normalized
    rows = np.arange(z.shape[0])
    fig, ax = plt.subplots(figsize=(max(6.0, 0.35 * len(rows) + 2), 4), dpi=110)
    width = 0.8 / 6
    for leg in range(6):
        ax.bar(rows + (leg - 2.5) * width, z[:, leg], width, label=f"leg {leg + 1}")
    if validation.holdout is not None:
        for row in validation.holdout.rows:
            ax.axvspan(row - 0.45, row + 0.45, color="#dddddd", zorder=0)
    for row in validation.dropped:  # a removed pose: all six of its equations
        ax.axvspan(row - 0.45, row + 0.45, color="#f4c7c3", zorder=0)
    for sign in (-1, 1):
        ax.axhline(sign * OUTLIER_Z, color="red", linestyle="--", linewidth=1)
    ax.set_yscale("symlog", linthresh=OUTLIER_Z)
    top = max(float(np.abs(z).max()), OUTLIER_Z)
    decades = [10.0**k for k in range(1, int(np.ceil(np.log10(top))) + 1)]
    ax.set_yticks([-d for d in decades[::-1]] + [-OUTLIER_Z, 0, OUTLIER_Z] + decades)
    ax.set_yticklabels([f"{v:g}" for v in ([-d for d in decades[::-1]] +
                                           [-OUTLIER_Z, 0, OUTLIER_Z] + decades)])
    ax.set_xticks(rows, [str(r + first_line) for r in rows], fontsize=7)
    ax.set_xlabel("file line" if first_line else "row")
    ax.set_ylabel("residual / noise model")
    ax.set_title(f"chi2/dof {validation.chi2 / max(validation.dof, 1e-300):.3g} "
                 f"(p = {validation.p_value:.2g}); red: outlier poses removed; grey: held out",
                 fontsize=9)
    ax.legend(fontsize=7, ncol=6, loc="upper right")
    fig.tight_layout()
    return save_png(fig, path)
