"""Daney's Figures 3 and 4 reproduced: calibration error of random against selected poses.

* Figure 3: per-parameter mean error before calibration, after calibration with N random
  poses and after calibration with N selected poses (N = 18).
* Figure 4: mean error against the number of poses (8 to 50) for random and selected sets.

Data come back as dataclasses (JSON-ready with ``to_dict``); ``*_figure`` make the matplotlib
figures (lengths in the unit their values call for, parameters by name, legs and poses
numbered from 1) and ``plot_*`` write them (PNG, PDF or SVG) with matplotlib's Agg backend.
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
from gough_pin.kinematics.geometry import parameter_names
from gough_pin.kinematics.platform import Platform
from gough_pin.pose import FloatArray
from gough_pin.progress import progress
from gough_pin.units import display_unit_of
from gough_pin.viewer.plotting import label_log_axis, pyplot, save_png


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


def _parameter_axis(ax: Any, count: int = 42) -> None:
    """The 42 parameters by name on the x axis, legs separated by thin lines."""
    names = parameter_names()[:count]
    ax.set_xticks(np.arange(count), names, rotation=90, fontsize=7)
    ax.set_xlim(-0.7, count - 0.3)
    for k in range(7, count, 7):
        ax.axvline(k - 0.5, color="#bbbbbb", linewidth=0.6, zorder=0)
    ax.set_xlabel("kinematic parameter (a_i: base anchor, b_i: platform anchor, l_i: leg "
                  "offset; legs i = 1..6)")


def figure3_figure(data: Figure3) -> Any:
    """Grouped bars of the per-parameter mean error (log scale, unit by magnitude)."""
    plt = pyplot()
    per = data.to_dict()["per_parameter_mean_m"]
    band = data.random_band()
    unit, size = display_unit_of(np.concatenate([per["before"], per["random"],
                                                 per["selected"]]))
    index = np.arange(42)
    fig, ax = plt.subplots(figsize=(11, 4.8), dpi=110)
    for offset, (key, label, color) in enumerate(
            (("before", "before calibration", "#999999"),
             ("random", f"{data.random.n_poses} random poses", "#e07b00"),
             ("selected", f"{data.selected.n_poses} selected poses", "#1f5fbf"))):
        ax.bar(index + (offset - 1) * 0.28, np.array(per[key]) / size, width=0.28,
               label=label, color=color)
    ax.set_yscale("log")
    ax.set_ylabel(f"mean |parameter error| [{unit}]")
    if band:
        ax.axhspan(band["p10"] / size, band["p90"] / size, color="#e07b00", alpha=0.12,
                   label=f"mean error of {band['draws']} other random sets (10-90 %)")
        ax.axhline(band["median"] / size, color="#e07b00", linestyle="--", linewidth=1,
                   label="their median")
    ax.axhline(data.selected.after_mean / size, color="#1f5fbf", linestyle="--", linewidth=1,
               label="selected: mean")
    ratio = data.random.after_mean / data.selected.after_mean
    ax.set_title(f"Figure 3 reproduced: {data.random.trials} trials; selected poses reduce the "
                 f"error {ratio:.1f}x vs random")
    _parameter_axis(ax)
    label_log_axis(ax.yaxis)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.32), ncol=3, frameon=False,
              fontsize=8)
    fig.tight_layout()
    return fig


def plot_figure3(data: Figure3, path: str | os.PathLike[str]) -> Path:
    """Write :func:`figure3_figure`."""
    return save_png(figure3_figure(data), path)


def figure4_figure(data: Figure4) -> Any:
    """Mean error against number of poses (log scale, unit by magnitude)."""
    plt = pyplot()
    unit, size = display_unit_of([data.before_mean_m, *data.random_mean_m,
                                  *data.selected_mean_m])
    fig, ax = plt.subplots(figsize=(7, 4.2), dpi=110)
    ax.axhline(data.before_mean_m / size, color="#999999", linestyle="--",
               label="before calibration")
    ax.plot(data.counts, np.array(data.random_mean_m) / size, "o-", color="#e07b00", ms=3,
            label="random poses")
    ax.plot(data.counts, np.array(data.selected_mean_m) / size, "s-", color="#1f5fbf", ms=3,
            label="selected poses (convex + DETMAX on corners)")
    ax.set_yscale("log")
    label_log_axis(ax.yaxis)
    ax.set_xlabel("number of measurement poses N")
    ax.set_ylabel(f"mean |error| over the 42 parameters [{unit}]")
    ax.set_title("Figure 4 reproduced")
    ax.grid(which="both", alpha=0.25)
    ax.legend()
    fig.tight_layout()
    return fig


def plot_figure4(data: Figure4, path: str | os.PathLike[str]) -> Path:
    """Write :func:`figure4_figure`."""
    return save_png(figure4_figure(data), path)


def monte_carlo_figure(result: MonteCarloResult) -> Any:
    """Per parameter (by name): mean |error| after calibration, Monte Carlo std and predicted
    std, in the length unit their values call for (µm for a calibrated hexapod)."""
    plt = pyplot()
    index = np.arange(42)
    mean_after = result.errors_after.mean(axis=0)
    unit, size = display_unit_of(np.concatenate([mean_after, result.simulated_std,
                                                 result.predicted_std]))
    fig, ax = plt.subplots(figsize=(11, 4.6), dpi=110)
    ax.bar(index, mean_after / size, color="#1f5fbf", alpha=0.6,
           label="mean |error| after calibration")
    ax.plot(index, result.simulated_std / size, "o", color="#e07b00", label="Monte Carlo std")
    ax.plot(index, result.predicted_std / size, "_", color="k", ms=12, mew=2,
            label="predicted std (linearized)")
    ax.set_yscale("log")
    label_log_axis(ax.yaxis)
    _parameter_axis(ax)
    ax.set_ylabel(f"parameter error [{unit}]")
    ax.grid(axis="y", which="both", alpha=0.25)
    before_unit, before_size = display_unit_of([result.before_mean])
    ax.set_title(f"{result.trials} trials x {result.n_poses} poses: mean |parameter error| "
                 f"before {result.before_mean / before_size:.3g} {before_unit}, after "
                 f"{result.after_mean / size:.3g} {unit}")
    low, high = ax.get_ylim()
    ax.set_ylim(low, high * (high / low) ** 0.35)  # room for the legend above the bars
    label_log_axis(ax.yaxis)
    ax.legend(fontsize=8, ncol=3, loc="upper center")
    fig.tight_layout()
    return fig


def plot_monte_carlo(result: MonteCarloResult, path: str | os.PathLike[str]) -> Path:
    """Write :func:`monte_carlo_figure`."""
    return save_png(monte_carlo_figure(result), path)


def residuals_figure(validation: FitValidation, first_line: int | Sequence[int] = 2,
                     residuals_m: FloatArray | None = None) -> Any:
    r"""Residuals of every pose and leg (bars per pose, one colour per leg, legs 1..6): the
    leg-length residual in the unit its values call for (with ``residuals_m (N, 6)``,
    measured reading minus the calibrated model's) above, the normalized residual
    :math:`z = F / \sigma` (residual over the noise model's std) below, with a reference line
    at 6, poses removed as outliers shaded red and held-out poses grey; the title carries the
    goodness-of-fit test."""
    from gough_pin.calibration.validation import OUTLIER_Z, row_line

    plt = pyplot()
    z = validation.normalized
    rows = np.arange(z.shape[0])
    panels = [] if residuals_m is None else [np.asarray(residuals_m, dtype=float)]
    panels.append(z)
    fig, axes = plt.subplots(len(panels), 1, figsize=(max(7.0, 0.35 * len(rows) + 2),
                                                      3.6 * len(panels)), dpi=110,
                             squeeze=False)
    width = 0.8 / 6
    for ax, values in zip(axes[:, 0], panels):
        normalized = values is z
        unit, size = ("", 1.0) if normalized else display_unit_of(values)
        for leg in range(6):
            ax.bar(rows + (leg - 2.5) * width, values[:, leg] / size, width,
                   label=f"leg {leg + 1}")
        if validation.holdout is not None:
            for row in validation.holdout.rows:
                ax.axvspan(row - 0.45, row + 0.45, color="#dddddd", zorder=0)
        for row in validation.dropped:  # a removed pose: all six of its equations
            ax.axvspan(row - 0.45, row + 0.45, color="#f4c7c3", zorder=0)
        ax.axhline(0, color="k", linewidth=0.6)
        if normalized:
            for sign in (-1, 1):
                ax.axhline(sign * OUTLIER_Z, color="red", linestyle="--", linewidth=1)
            ax.set_yscale("symlog", linthresh=OUTLIER_Z)
            top = max(float(np.abs(z).max()), OUTLIER_Z)
            decades = [10.0**k for k in range(1, int(np.ceil(np.log10(top))) + 1)]
            ticks = [-d for d in decades[::-1]] + [-OUTLIER_Z, 0, OUTLIER_Z] + decades
            ax.set_yticks(ticks, [f"{v:g}" for v in ticks])
            ax.set_ylabel("normalized residual r/σ (dimensionless)")
        else:
            ax.set_ylabel(f"leg-length residual [{unit}]")
            ax.grid(axis="y", alpha=0.3)
        ax.set_xticks(rows, [str(row_line(r, first_line)) for r in rows], fontsize=7)
        ax.set_xlim(-0.7, len(rows) - 0.3)
        ax.set_xlabel("pose (measurement file line)"
                      if not isinstance(first_line, int) or first_line else "pose (row)")
        ax.legend(fontsize=7, ncol=6, loc="upper right")
    axes[0, 0].set_title(
        f"chi2/dof {validation.chi2 / max(validation.dof, 1e-300):.3g} "
        f"(p = {validation.p_value:.2g}); red: outlier poses removed (group "
        "test); grey: held out", fontsize=9)
    fig.tight_layout()
    return fig


def plot_residuals(validation: FitValidation, path: str | os.PathLike[str],
                   first_line: int | Sequence[int] = 2,
                   residuals_m: FloatArray | None = None) -> Path:
    """Write :func:`residuals_figure`."""
    return save_png(residuals_figure(validation, first_line, residuals_m), path)
