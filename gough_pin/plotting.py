"""matplotlib on a headless machine: the Agg backend, and PNGs written atomically."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from gough_pin.fileio import atomic_path


def pyplot() -> Any:
    """``matplotlib.pyplot`` with the non-interactive Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_png(fig: Any, path: str | os.PathLike[str]) -> Path:
    """Save ``fig`` as PNG through a temporary file, then close it."""
    plt = pyplot()
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png")
    finally:
        plt.close(fig)
    return Path(path)
