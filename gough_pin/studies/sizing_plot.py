"""The accuracy-against-N picture: distinct poses plateau, repeats keep falling as 1/sqrt(N).

Left: the mean over the 42 parameters of the predicted posterior std.  Right: the pose error,
defined as the RMS over seeded workspace poses of the predicted error of the pose reached
when the calibrated robot is commanded by leg readings, orientation weighted by the length
scale :math:`s` (:mod:`gough_pin.measurement.accuracy`):
:math:`\\bar e = \\sqrt{\\overline{\\sigma_P^2} + s^2\\,\\overline{\\sigma_\\theta^2}}`.
"""

from __future__ import annotations

import os
import textwrap
from pathlib import Path
from typing import Any

import numpy as np

from gough_pin.studies.sizing import AccuracyCurve
from gough_pin.units import display_unit_of
from gough_pin.viewer.plotting import label_log_axis, pyplot, save_png

#: What the right panel's quantity is (printed under the figure).
POSE_ERROR_DEFINITION = (
    "pose error: RMS over workspace poses of the predicted error of the pose reached when "
    "commanded by leg readings, sqrt(σ_P² + s² σ_θ²) (σ_P position, σ_θ orientation, s the "
    "mean home leg length); linearized, no simulation")


def accuracy_curve_figure(curve: AccuracyCurve) -> Any:
    """The figure (module docstring), one length unit per panel chosen by its values."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10.5, 4.4), dpi=110)
    reference = curve.repeats[0].mean_parameter_std_m
    for ax, field, label in ((axes[0], "mean_parameter_std_m", "mean parameter std"),
                             (axes[1], "pose_error_m", "pose error over the workspace")):
        everything = [getattr(a, field) for a in curve.distinct + curve.repeats]
        unit, size = display_unit_of(everything)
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
        _pad_decade(ax)
        label_log_axis(ax.xaxis)
        label_log_axis(ax.yaxis)
        ax.grid(which="both", alpha=0.25)
        ax.set_xlabel("number of measurement poses N")
        ax.set_ylabel(f"{label} [{unit}]")
        ax.legend(fontsize=8)
    unit, size = display_unit_of([reference])
    fig.suptitle("Predicted accuracy against N (linearized, no simulation): distinct poses "
                 f"flatten, repeats keep falling (at N = {curve.repeats[0].n_poses}: mean "
                 f"parameter std {reference / size:.4g} {unit})", fontsize=10)
    fig.text(0.5, 0.01, "\n".join(textwrap.wrap(POSE_ERROR_DEFINITION, 150)), ha="center",
             fontsize=7.5)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    return fig


def _pad_decade(ax: Any) -> None:
    """Widen a log axis that spans less than a factor 2.5 so it gets three labelled ticks."""
    for get, set_ in ((ax.get_xlim, ax.set_xlim), (ax.get_ylim, ax.set_ylim)):
        low, high = get()
        if high / low < 2.5:
            middle = np.sqrt(low * high)
            set_(middle / 1.6, middle * 1.6)


def plot_accuracy_curve(curve: AccuracyCurve, path: str | os.PathLike[str]) -> Path:
    """Write :func:`accuracy_curve_figure` (PNG, PDF or SVG by the suffix)."""
    return save_png(accuracy_curve_figure(curve), path)
