"""Reading a large measurement CSV (the one reader under every table) and commanding many
poses: rows per second and peak memory.

Run: python benchmarks/bench_csv.py   (figures go in README)
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import median_seconds  # noqa: E402

import gough_pin  # noqa: E402
from gough_pin.calibration.command import command_table  # noqa: E402
from gough_pin.kinematics.workspace_sampling import random_feasible_poses  # noqa: E402
from gough_pin.measurement.measurements import read_measurements_csv, write_measurements_csv  # noqa: E402

ROWS = 200_000


def _peak_mb(statement: str) -> float:
    """Peak resident memory [MB] of a fresh interpreter running ``statement``."""
    code = ("import resource; "
            "from gough_pin.measurement.measurements import read_measurements_csv; "
            f"{statement}; print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)
    return int(done.stdout.split()[-1]) / 1024


def main() -> None:
    platform = gough_pin.load_platform()
    poses = np.tile(random_feasible_poses(platform, 1000, seed=1), (ROWS // 1000, 1))
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "big.csv"
        write_measurements_csv(path, poses, platform.inverse_kinematics(poses))
        seconds = median_seconds(lambda: read_measurements_csv(path), repeats=3)
        print(f"read {ROWS} rows ({path.stat().st_size / 1e6:.0f} MB): {seconds:.2f} s, "
              f"{ROWS / seconds:,.0f} rows/s; peak RSS of a fresh process: "
              f"{_peak_mb('pass'):.0f} MB importing, "
              f"{_peak_mb(f'read_measurements_csv({str(path)!r})'):.0f} MB reading")
    seconds = median_seconds(lambda: command_table(platform, poses[:100_000]), repeats=3)
    print(f"command_table (IK + every feasibility check) of 100000 poses: {seconds:.2f} s")


if __name__ == "__main__":
    main()
