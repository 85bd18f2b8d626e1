"""Batched forward kinematics vs a per-pose scipy.optimize.root loop; IK throughput.

Run: python benchmarks/bench_kinematics.py   (figures go in README)
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy.optimize import root

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import median_seconds  # noqa: E402

import gough_pin  # noqa: E402
from gough_pin.kinematics import closed_form  # noqa: E402
from gough_pin.kinematics.workspace_sampling import random_feasible_poses  # noqa: E402


def main() -> None:
    platform = gough_pin.load_platform()
    g = platform.geometry
    poses = random_feasible_poses(platform, 10_000, seed=1)
    readings = platform.inverse_kinematics(poses)

    def batched() -> np.ndarray:
        return platform.forward_kinematics_batch(readings, tolerance_m=1e-10)

    def equations(pose: np.ndarray, target: np.ndarray) -> np.ndarray:
        return closed_form.readings(pose[None], g.base_anchors, g.platform_anchors,
                                    g.leg_offsets)[0] - target

    loop_count = 500  # the loop is timed on a subset and scaled per pose

    def looped() -> np.ndarray:
        out = np.empty((loop_count, 6))
        for k in range(loop_count):
            out[k] = root(equations, g.home_pose, args=(readings[k],), tol=1e-10).x
        return out

    assert np.abs(batched() - poses).max() < 1e-9
    assert np.abs(looped() - poses[:loop_count]).max() < 1e-8
    t_batch = median_seconds(batched, 5) / len(poses)
    t_loop = median_seconds(looped, 3) / loop_count
    print(f"FK batched (10 000 poses): {t_batch * 1e6:.2f} us/pose")
    print(f"FK scipy root loop:        {t_loop * 1e6:.1f} us/pose")
    print(f"FK speed-up: {t_loop / t_batch:.0f}x")

    many = random_feasible_poses(platform, 20_000, seed=2)
    many = np.tile(many, (50, 1))  # 1e6 poses
    t_ik = median_seconds(lambda: platform.inverse_kinematics(many), 5)
    print(f"IK throughput: {len(many) / t_ik:.3g} poses/s ({len(many)} poses in {t_ik:.3f} s)")


if __name__ == "__main__":
    main()
