"""The accuracy-against-N picture: distinct poses plateau, repeats keep falling as 1/sqrt(N)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from matplotlib.ticker import NullFormatter, ScalarFormatter

from gough_pin.design.sizing import AccuracyCurve
from gough_pin.plotting import pyplot, save_png
from gough_pin.units import format_length, length_unit


def plot_accuracy_curve(curve: AccuracyCurve, path: str | os.PathLike[str]) -> Path:
    """Mean parameter std and workspace pose error against N, both curves, log-log."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), dpi=110)
    reference = curve.repeats[0].mean_parameter_std_m
    unit, size = length_unit(min(a.pose_error_m for a in curve.repeats))
    for ax, field, label in ((axes[0], "mean_parameter_std_m", "mean parameter std"),
                             (axes[1], "pose_error_m", "pose error over the workspace")):
        for items, name, style in ((curve.distinct, "distinct poses", "o-"),
                                   (curve.repeats, "with repeats", "s-")):
            counts = np.array([a.n_poses for a in items])
            values = np.array([getattr(a, field) for a in items]) / size
            ax.plot(counts, values, style, ms=3, label=name)
        n0 = curve.repeats[0].n_poses
        counts = np.array([a.n_poses for a in curve.repeats])
        start = getattr(curve.repeats[0], field) / size
        ax.plot(counts, start * np.sqrt(n0 / counts), ":", color="grey", label="1/sqrt(N)")
        ax.set_xscale("log")
        ax.set_yscale("log")
        for axis in (ax.xaxis, ax.yaxis):  # plain numbers, no overlapping minor labels
            axis.set_major_formatter(ScalarFormatter())
            axis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("number of poses N")
        ax.set_ylabel(f"{label} [{unit}]")
        ax.legend(fontsize=8)
    fig.suptitle("Predicted accuracy against N (linearized, no simulation): distinct poses "
                 f"flatten, repeats keep falling (at N = {curve.repeats[0].n_poses}: "
                 f"{format_length(reference)})", fontsize=10)
    fig.tight_layout()
    return save_png(fig, path)
