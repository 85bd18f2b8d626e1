"""A picture of a plan: normalized leg readings of the chosen poses (Daney's Figure 2) and,
when the plan has them, the relaxation weights on the candidates with the chosen ones marked.
Poses, legs and candidates are numbered from 1 (the plan file's indices are 0-based)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from gough_pin.design.planner import Plan
from gough_pin.kinematics.geometry import Geometry
from gough_pin.units import display_unit_of
from gough_pin.viewer.plotting import pyplot, save_png


def _integer_ticks(count: int, most: int = 25) -> np.ndarray:
    """Tick positions 1..count (1-based), every k-th so that at most ``most`` show."""
    step = max(1, int(np.ceil(count / most)))
    return np.arange(1, count + 1, step)


def plan_figure(plan: Plan, geometry: Geometry) -> Any:
    """Readings scaled to 0 (shortest) .. 1 (longest) per pose and leg, and the weights."""
    plt = pyplot()
    low, high = geometry.reading_range
    normalized = (plan.readings - low) / (high - low)
    panels = 2 if plan.weights is not None else 1
    fig, axes = plt.subplots(1, panels, figsize=(5.8 * panels, 4.2), dpi=110, squeeze=False)
    ax = axes[0, 0]
    n = plan.n
    image = ax.imshow(normalized.T, aspect="auto", cmap="coolwarm", vmin=0, vmax=1,
                      interpolation="nearest", extent=(0.5, n + 0.5, 6.5, 0.5))
    ax.set_xticks(_integer_ticks(n, 12))
    ax.set_xlabel("pose (measurement order, from 1)")
    ax.set_ylabel("leg")
    ax.set_yticks(range(1, 7), [str(k) for k in range(1, 7)])
    ax.set_title(f"{n} poses ({plan.method}): normalized leg readings", fontsize=10)
    unit, size = display_unit_of([high - low])
    bar = fig.colorbar(image, ax=ax, ticks=[0, 0.25, 0.5, 0.75, 1.0])
    bar.set_label(f"reading: 0 = {low / size:.4g} {unit} (shortest) .. 1 = {high / size:.4g} "
                  f"{unit} (longest)", fontsize=8)
    if plan.weights is not None:
        ax = axes[0, 1]
        count = plan.weights.size
        numbers = np.arange(1, count + 1)
        ax.bar(numbers, plan.weights, color="#8a8a8a", label="relaxation weight")
        chosen, counts = np.unique(plan.candidate_indices, return_counts=True)
        ax.plot(chosen + 1, plan.weights[chosen], "v", color="#1f5fbf",
                label="chosen (" + ", ".join(f"x{c}" for c in sorted(set(counts))) + ")")
        ax.set_xlim(0.5, count + 0.5)
        ax.set_xticks(_integer_ticks(count, 12))
        ax.set_xlabel("candidate pose (numbered from 1)")
        ax.set_ylabel("relaxation weight (the weights sum to 1)")
        if plan.certificate is not None:
            ax.set_title(f"D-efficiency {plan.certificate.exact_efficiency:.4f} vs relaxation "
                         f"(certified >= {plan.certificate.efficiency_bound:.5f})", fontsize=9)
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def plot_plan(plan: Plan, geometry: Geometry, path: str | os.PathLike[str]) -> Path:
    """Write :func:`plan_figure` (PNG, PDF or SVG by the suffix)."""
    return save_png(plan_figure(plan, geometry), path)
