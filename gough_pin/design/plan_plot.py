"""A picture of a plan: normalized leg readings of the chosen poses (Daney's Figure 2) and,
when the plan has them, the relaxation weights on the candidates with the chosen ones marked."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from gough_pin.design.planner import Plan
from gough_pin.geometry import Geometry
from gough_pin.plotting import pyplot, save_png


def plot_plan(plan: Plan, geometry: Geometry, path: str | os.PathLike[str]) -> Path:
    """Write a PNG: readings scaled to 0 (L_min) .. 1 (L_max) per pose and leg, and weights."""
    plt = pyplot()
    low, high = geometry.reading_range
    normalized = (plan.readings - low) / (high - low)
    panels = 2 if plan.weights is not None else 1
    fig, axes = plt.subplots(1, panels, figsize=(5.5 * panels, 4), dpi=110, squeeze=False)
    ax = axes[0, 0]
    image = ax.imshow(normalized.T, aspect="auto", cmap="coolwarm", vmin=0, vmax=1,
                      interpolation="nearest")
    ax.set_xlabel("pose")
    ax.set_ylabel("leg")
    ax.set_yticks(range(6), [str(k) for k in range(1, 7)])
    ax.set_title(f"{plan.n} poses ({plan.method}): normalized readings")
    fig.colorbar(image, ax=ax, label="0 = shortest, 1 = longest")
    if plan.weights is not None:
        ax = axes[0, 1]
        ax.bar(np.arange(plan.weights.size), plan.weights, color="#8a8a8a",
               label="relaxation weight")
        chosen, counts = np.unique(plan.candidate_indices, return_counts=True)
        ax.plot(chosen, plan.weights[chosen], "v", color="#1f5fbf",
                label="chosen (" + ", ".join(f"x{c}" for c in sorted(set(counts))) + ")")
        ax.set_xlabel("candidate")
        ax.set_ylabel("weight")
        if plan.certificate is not None:
            ax.set_title(f"D-efficiency {plan.certificate.exact_efficiency:.4f} vs relaxation "
                         f"(certified >= {plan.certificate.efficiency_bound:.5f})", fontsize=9)
        ax.legend(fontsize=8)
    fig.tight_layout()
    return save_png(fig, path)
