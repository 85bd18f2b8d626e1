"""matplotlib on a headless machine: the Agg backend, and PNGs written atomically."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from gough_pin.io.fileio import atomic_path, require_suffix


def pyplot() -> Any:
    """``matplotlib.pyplot`` with the non-interactive Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


#: Figure formats chosen by the file name's suffix.
FIGURE_SUFFIXES = (".png", ".pdf", ".svg")


def save_png(fig: Any, path: str | os.PathLike[str]) -> Path:
    """Save ``fig`` safely (:mod:`gough_pin.io.fileio`) in the format its suffix names (PNG, PDF
    or SVG; another suffix is an :class:`~gough_pin.errors.OutputError`), then close it."""
    plt = pyplot()
    try:
        require_suffix(path, FIGURE_SUFFIXES, "figure")
        suffix = Path(path).suffix.lower()
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format=suffix[1:] if suffix in FIGURE_SUFFIXES else "png")
    finally:
        plt.close(fig)
    return Path(path)


def label_log_axis(axis: Any) -> None:
    """Plain-number tick labels on a log-scale axis (``0.05, 0.1, 0.2, 0.5``, not ``10⁻¹``):
    at every integer multiple of the decade when the axis spans about one decade or less, at
    1, 2, 5 times each decade up to four decades, else at each decade, so that a short range
    still gets several labelled ticks (call it after the data are plotted)."""
    import numpy as np
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    low, high = sorted(axis.get_view_interval())
    decades = np.log10(max(high, 1e-300) / max(low, 1e-300))
    subs: tuple[float, ...] = (1.0,)
    if decades <= 1.3:
        subs = tuple(float(k) for k in range(1, 10))
    elif decades <= 4:
        subs = (1.0, 2.0, 5.0)
    axis.set_major_locator(LogLocator(base=10, subs=subs))
    axis.set_major_formatter(FuncFormatter(lambda value, _: f"{value:g}"))
    axis.set_minor_formatter(NullFormatter())
