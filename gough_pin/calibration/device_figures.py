r"""Figures of a measuring-device calibration and Monte Carlo, for any instrument.

Everything is drawn from what the instrument protocol declares
(:mod:`gough_pin.measurement.devices`): its row ``columns`` and ``row_units`` (one panel per
unit, so a pose device's radians are never on the metres' axis) and the whitened residuals of
the fit (:math:`z = W (y - \hat y)`, dimensionless), with the records removed as outliers and
held out marked by their measurement-file line.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from gough_pin.pose import FloatArray
from gough_pin.units import display_unit_of
from gough_pin.viewer.plotting import pyplot, save_png


def device_residuals_figure(residuals: FloatArray, whitened: FloatArray,
                            columns: Sequence[str], row_units: Sequence[str],
                            lines: Sequence[int], removed: Sequence[int] = (),
                            held_out: Sequence[int] = (), title: str = "") -> Any:
    """Residuals measured minus predicted ``(n, m)`` of every record, one panel per unit
    (m, rad; bars per column), and the whitened residuals ``(n, m)`` below with the outlier
    threshold; removed records shaded red, held-out grey; x: the record's file line."""
    from gough_pin.calibration.validation import OUTLIER_Z

    plt = pyplot()
    residuals, whitened = np.asarray(residuals, float), np.asarray(whitened, float)
    units = np.array(row_units)
    kinds = [u for u in ("m", "rad") if np.any(units == u)]
    rows = np.arange(len(residuals))
    fig, axes = plt.subplots(len(kinds) + 1, 1, squeeze=False, dpi=110,
                             figsize=(max(7.0, 0.12 * len(rows) + 3), 3.2 * (len(kinds) + 1)))
    panels = [(kind, residuals[:, units == kind]) for kind in kinds] + [("z", whitened)]
    for ax, (kind, values) in zip(axes[:, 0], panels):
        names = [c for c, u in zip(columns, units) if kind == "z" or u == kind]
        width = 0.8 / max(values.shape[1], 1)
        if kind == "m":
            shown, size = display_unit_of(values)
            label = f"residual [{shown}]"
        elif kind == "rad":
            shown, size = display_unit_of(values, "angle")
            label = f"residual [{shown}]"
        else:
            size, label = 1.0, "whitened residual r/σ (dimensionless)"
        for c in range(values.shape[1]):
            ax.bar(rows + (c - (values.shape[1] - 1) / 2) * width, values[:, c] / size, width,
                   label=names[c] if c < len(names) else None)
        for row in held_out:
            ax.axvspan(row - 0.45, row + 0.45, color="#dddddd", zorder=0)
        for row in removed:
            ax.axvspan(row - 0.45, row + 0.45, color="#f4c7c3", zorder=0)
        ax.axhline(0, color="k", linewidth=0.6)
        if kind == "z":
            for sign in (-1, 1):
                ax.axhline(sign * OUTLIER_Z, color="red", linestyle="--", linewidth=1)
            ax.set_yscale("symlog", linthresh=OUTLIER_Z)
        ax.set_ylabel(label)
        ax.grid(axis="y", alpha=0.3)
        step = max(1, len(rows) // 40)
        ax.set_xticks(rows[::step], [str(lines[r]) for r in rows[::step]], fontsize=7)
        ax.set_xlim(-0.7, len(rows) - 0.3)
        ax.set_xlabel("record (measurement file line)")
        if values.shape[1] <= 12:
            ax.legend(fontsize=7, ncol=min(values.shape[1], 6), loc="upper right")
    axes[0, 0].set_title((title + "; " if title else "") + "red: outliers removed; grey: held "
                         "out", fontsize=9)
    fig.tight_layout()
    return fig


def plot_device_residuals(path: str | os.PathLike[str], *args: Any, **kwargs: Any) -> Path:
    """Write :func:`device_residuals_figure`."""
    return save_png(device_residuals_figure(*args, **kwargs), path)


def device_monte_carlo_figure(result: Any, kind: str) -> Any:
    """Per trial of a :class:`~gough_pin.calibration.device_experiments.DeviceMonteCarlo`:
    the mean |parameter error| before and after calibration (left) and the held-out
    prediction error of the instrument's measurement, the drawing's and the calibrated
    model's (right), on log axes in the unit their values call for."""
    plt = pyplot()
    from matplotlib.ticker import MaxNLocator

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), dpi=110)
    trials = np.arange(1, len(result.after_m) + 1)
    for ax, (before, after, what) in zip(axes, (
            (result.before_m, result.after_m, "mean |parameter error|"),
            (result.holdout_before_m, result.holdout_m,
             "held-out distance error" if kind == "ballbar" else "held-out prediction error"))):
        unit, size = display_unit_of(np.concatenate([before, after]))
        ax.plot(trials, before / size, "o", color="#e07b00", label="drawing")
        ax.plot(trials, after / size, "s", color="#1f5fbf", label="calibrated")
        ax.set_yscale("log")
        ax.set_xlabel("trial")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_ylabel(f"{what} [{unit}]")
        ax.grid(which="both", alpha=0.25)
        ax.legend(fontsize=8)
    fig.suptitle(f"{kind} device Monte Carlo, {len(trials)} trials "
                 f"({result.failed_trials} failed)", fontsize=10)
    fig.tight_layout()
    return fig


def plot_device_monte_carlo(result: Any, kind: str, path: str | os.PathLike[str]) -> Path:
    """Write :func:`device_monte_carlo_figure`."""
    return save_png(device_monte_carlo_figure(result, kind), path)
