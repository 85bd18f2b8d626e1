"""The certificate's pictures (matplotlib, inlined in the page as base64 PNG): correlation
matrix, expanded uncertainties, residuals, workspace accuracy maps, identifiability.

Every axis names its quantity and unit, the unit chosen by the values' magnitude
(:func:`gough_pin.units.display_unit_of`); parameters by name, legs and targets from 1.
"""

from __future__ import annotations

import base64
import io
import textwrap
from typing import Any

import numpy as np

from gough_pin.kinematics.geometry import N_PARAMETERS
from gough_pin.pose import FloatArray
from gough_pin.units import display_length_unit, display_unit_of
from gough_pin.viewer.plotting import label_log_axis, pyplot


def png_img(fig: Any) -> str:
    """``<img>`` with the figure as an inline base64 PNG; closes the figure."""
    plt = pyplot()
    buffer = io.BytesIO()
    try:
        fig.savefig(buffer, format="png", dpi=110)
    finally:
        plt.close(fig)
    data = base64.b64encode(buffer.getvalue()).decode("ascii")
    return f'<img class="figure" alt="figure" src="data:image/png;base64,{data}">'


def correlation_figure(names: list[str], covariance: FloatArray) -> Any:
    r"""The correlation matrix :math:`\rho` as a picture, every parameter named."""
    plt = pyplot()
    std = np.sqrt(np.clip(np.diag(covariance), 1e-300, None))
    rho = covariance / np.outer(std, std)
    n = len(names)
    size = min(11.0, max(6.0, 0.16 * n + 2.5))
    fig, ax = plt.subplots(figsize=(size + 1.2, size), dpi=110)
    image = ax.imshow(rho, cmap="RdBu_r", vmin=-1, vmax=1, interpolation="nearest")
    font = 7 if n <= 42 else 5.5
    ax.set_xticks(range(n), names, rotation=90, fontsize=font)
    ax.set_yticks(range(n), names, fontsize=font)
    if n >= N_PARAMETERS:
        for k in range(7, N_PARAMETERS, 7):  # the legs' blocks
            ax.axhline(k - 0.5, color="k", linewidth=0.5)
            ax.axvline(k - 0.5, color="k", linewidth=0.5)
    bar = fig.colorbar(image, ax=ax, fraction=0.046, pad=0.03)
    bar.set_label("correlation coefficient ρ (dimensionless)")
    ax.set_title("correlation of the identified parameters (lines: leg blocks)")
    fig.tight_layout()
    return fig


def uncertainty_figure(names: list[str], expanded: FloatArray, prior: FloatArray | None) -> Any:
    """Expanded uncertainty U (k = 2) of each length parameter, against the prior's 2σ."""
    plt = pyplot()
    unit, size = display_unit_of(np.concatenate([expanded, [] if prior is None else 2 * prior]))
    index = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(11, 4.2), dpi=110)
    ax.bar(index, expanded / size, color="#1f5fbf", label="after calibration: U (k = 2)")
    if prior is not None:
        ax.plot(index, 2 * prior[: len(names)] / size, "_", color="#999999", ms=9, mew=2,
                label="before (the drawing's tolerance): 2 × prior std")
    ax.set_yscale("log")
    label_log_axis(ax.yaxis)
    ax.set_xticks(index, names, rotation=90, fontsize=7)
    ax.set_xlim(-0.7, len(names) - 0.3)
    ax.set_xlabel("kinematic parameter (a_i: base anchor, b_i: platform anchor, l_i: leg "
                  "offset of leg i)")
    ax.set_ylabel(f"expanded uncertainty U [{unit}]")
    ax.grid(axis="y", which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def residual_figure(residuals: FloatArray, columns: list[str], units: list[str],
                    lines: list[int], held_out: list[int], dropped: list[int],
                    group: str) -> Any:
    """Residuals by pose (``lines``: each row's file line) and leg/coordinate, one panel per
    unit (µm, µrad); held-out rows shaded grey, ``dropped`` rows (poses or tracker shots
    removed whole as outliers) shaded red."""
    plt = pyplot()
    kinds = [u for u in ("m", "rad") if u in units]
    rows = np.arange(residuals.shape[0])
    fig, axes = plt.subplots(len(kinds), 1, figsize=(max(7.0, 0.3 * len(rows) + 3),
                                                    3.4 * len(kinds)), dpi=110, squeeze=False)
    for ax, kind in zip(axes[:, 0], kinds):
        cols = [k for k, u in enumerate(units) if u == kind]
        unit, size = display_unit_of(residuals[:, cols], "angle" if kind == "rad" else "length")
        width = 0.8 / len(cols)
        for j, col in enumerate(cols):
            ax.bar(rows + (j - (len(cols) - 1) / 2) * width, residuals[:, col] / size, width,
                   label=columns[col])
        for row in held_out:
            ax.axvspan(row - 0.45, row + 0.45, color="#dddddd", zorder=0)
        for row in dropped:  # a removed pose or shot: every one of its rows
            ax.axvspan(row - 0.45, row + 0.45, color="#f4c7c3", zorder=0)
        ax.axhline(0, color="k", linewidth=0.6)
        step = max(1, len(rows) // 40)
        ax.set_xticks(rows[::step], [str(lines[r]) for r in rows[::step]], fontsize=7)
        ax.set_xlim(-0.7, len(rows) - 0.3)
        ax.set_xlabel("pose (measurement file line)")
        quantity = "orientation residual" if kind == "rad" else f"{group} residual"
        ax.set_ylabel(f"{quantity} [{unit}]")
        ax.grid(axis="y", alpha=0.3)
        ax.legend(fontsize=7, ncol=min(len(cols), 9), loc="upper right")
    axes[0, 0].set_title("measured minus calibrated model; grey: held-out poses; red: poses "
                         "removed as outliers", fontsize=9)
    fig.tight_layout()
    return fig


def accuracy_map_figure(maps: Any) -> Any:
    """Position and orientation std maps before and after, one colour scale per map."""
    plt = pyplot()
    whens = list(maps.position_std_m)
    fig, axes = plt.subplots(2, len(whens), figsize=(5.2 * len(whens), 8.4), dpi=110,
                             squeeze=False)
    unit_x, size_x = display_length_unit(np.abs(np.concatenate([maps.x_m, maps.y_m])).max())
    extent = [maps.x_m[0] / size_x, maps.x_m[-1] / size_x, maps.y_m[0] / size_x,
              maps.y_m[-1] / size_x]
    titles = {"before": "before calibration (prior: the drawing's tolerance)",
              "after": "after calibration (posterior)"}
    for row, (quantity, data, kind) in enumerate(
            (("position std σ_P", maps.position_std_m, "length"),
             ("orientation std σ_θ", maps.orientation_std_rad, "angle"))):
        for col, when in enumerate(whens):
            ax = axes[row, col]
            unit, size = display_unit_of(data[when], kind)
            image = ax.imshow(data[when] / size, origin="lower", extent=extent, cmap="viridis",
                              aspect="equal")
            bar = fig.colorbar(image, ax=ax, fraction=0.046, pad=0.04)
            bar.set_label(f"{quantity} [{unit}]")
            ax.set_xlabel(f"platform x in the base frame [{unit_x}]")
            ax.set_ylabel(f"platform y in the base frame [{unit_x}]")
            ax.set_title(f"{quantity}\n{titles[when]}", fontsize=9)
    caption = (f"grid at the height z = {maps.z_m / size_x:.4g} {unit_x} and the home "
               "orientation; white: outside the workspace")
    fig.suptitle("\n".join(textwrap.wrap(caption, 60 * len(whens))), fontsize=9)
    fig.tight_layout()
    return fig


def std_ratio_figure(names: list[str], ratio: FloatArray) -> Any:
    """Posterior std over prior std of each parameter (1: the data taught nothing)."""
    plt = pyplot()
    from gough_pin.measurement.identifiability import AT_PRIOR_RATIO, IMPROVED_RATIO

    index = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(11, 3.8), dpi=110)
    colours = np.where(ratio < IMPROVED_RATIO, "#1f5fbf",
                       np.where(ratio > AT_PRIOR_RATIO, "#c0392b", "#e07b00"))
    ax.bar(index, ratio, color=colours)
    ax.axhline(IMPROVED_RATIO, color="#e07b00", linestyle="--", linewidth=1,
               label=f"clearly improved below {IMPROVED_RATIO}")
    ax.axhline(AT_PRIOR_RATIO, color="#c0392b", linestyle="--", linewidth=1,
               label=f"left at the drawing above {AT_PRIOR_RATIO}")
    ax.set_yscale("log")
    label_log_axis(ax.yaxis)
    ax.set_xticks(index, names, rotation=90, fontsize=7)
    ax.set_xlim(-0.7, len(names) - 0.3)
    ax.set_ylabel("posterior std / prior std (dimensionless)")
    ax.set_xlabel("kinematic parameter")
    ax.grid(axis="y", which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig
