"""Design solvers: dedicated D solver vs cvxpy + Clarabel; 1e5 candidates; DETMAX updates.

Run: python benchmarks/bench_design.py            (everything, a few minutes)
     python benchmarks/bench_design.py --headline (the issue-16 rows: D relaxation on 500
        candidates vs cvxpy + Clarabel, DETMAX rank-one vs recomputed determinants, the joint
        and device relaxations; uses only names that exist before and after the refactor, so
        the same script times a baseline checkout with PYTHONPATH=<baseline>)
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import median_seconds  # noqa: E402

import gough_pin  # noqa: E402
from gough_pin.design.approximate import (  # noqa: E402
    solve_a_optimal_fast,
    solve_d_optimal_fast,
)
from gough_pin.design.certificate import variance_function  # noqa: E402
from gough_pin.design.exact import detmax, detmax_recomputed  # noqa: E402
from gough_pin.design.information import CandidateSet  # noqa: E402
from gough_pin.design.relaxation import solve_relaxation  # noqa: E402
from gough_pin.kinematics.workspace_sampling import random_feasible_poses  # noqa: E402


def main() -> None:
    platform = gough_pin.load_platform()
    g = platform.geometry
    small = CandidateSet.from_poses(g, random_feasible_poses(platform, 500, seed=1))
    fast, reference = solve_d_optimal_fast(small), solve_relaxation(small, "D")
    print(f"500 candidates: log det fast {fast.log_det:.9f}, cvxpy {reference.log_det:.9f}, "
          f"difference {fast.log_det - reference.log_det:.2e}")
    t_fast = median_seconds(lambda: solve_d_optimal_fast(small), 7)
    t_cvx = median_seconds(lambda: solve_relaxation(small, "D"), 5)
    print(f"500 candidates: fast {t_fast:.4f} s, cvxpy+Clarabel {t_cvx:.3f} s, "
          f"ratio {t_cvx / t_fast:.0f}x")

    fast_a, reference_a = solve_a_optimal_fast(small), solve_relaxation(small, "A")

    def trace_inverse(weights: np.ndarray) -> float:
        return float(np.trace(np.linalg.inv(small.information(weights)), axis1=1,
                              axis2=2).sum())

    t_fast_a = median_seconds(lambda: solve_a_optimal_fast(small), 7)
    t_cvx_a = median_seconds(lambda: solve_relaxation(small, "A"), 3)
    print(f"500 candidates, A: tr M^-1 fast {trace_inverse(fast_a.weights):.6f}, cvxpy "
          f"{trace_inverse(reference_a.weights):.6f}; fast {t_fast_a:.4f} s, cvxpy "
          f"{t_cvx_a:.3f} s, ratio {t_cvx_a / t_fast_a:.0f}x")

    start = time.perf_counter()
    big = CandidateSet.from_poses(g, random_feasible_poses(platform, 100_000, seed=2))
    print(f"1e5 candidates sampled in {time.perf_counter() - start:.1f} s")
    times = []
    for _ in range(3):
        start = time.perf_counter()
        result = solve_d_optimal_fast(big)
        times.append(time.perf_counter() - start)
    bound = 42 / variance_function(big, result.weights).max()
    print(f"1e5 candidates: certified D-efficiency >= {bound:.9f} in {np.median(times):.2f} s "
          f"(median of 3), support {result.support().size}")
    start = time.perf_counter()
    solve_a_optimal_fast(big)
    print(f"1e5 candidates, A-optimal (certified to 1e-9): {time.perf_counter() - start:.2f} s")

    rng = np.random.default_rng(0)
    medium = CandidateSet.from_poses(g, random_feasible_poses(platform, 2000, seed=3))
    starts = [rng.choice(medium.size, 18, replace=False) for _ in range(3)]
    t_rank = median_seconds(lambda: [detmax(medium, s, allow_repeats=False, max_excursion=1)
                                     for s in starts], 3)
    t_recomputed = median_seconds(lambda: [detmax_recomputed(medium, s, allow_repeats=False)
                                           for s in starts], 3)
    same = all(np.array_equal(detmax(medium, s, allow_repeats=False, max_excursion=1).indices,
                              detmax_recomputed(medium, s, allow_repeats=False).indices)
               for s in starts)
    print(f"DETMAX on 2000 candidates (3 starts): rank-one {t_rank:.3f} s, recomputed "
          f"determinants {t_recomputed:.3f} s, ratio {t_recomputed / t_rank:.1f}x, "
          f"same designs: {same}")


def certificates() -> None:
    """Continuous certificate and the joint-information relaxation on the default corners."""
    from gough_pin.design.continuous_certificate import continuous_bound
    from gough_pin.design.joint_information import JointCandidateSet, solve_d_optimal_joint
    from gough_pin.design.planner import make_candidates, plan

    platform = gough_pin.load_platform()
    pool = make_candidates(platform, "corners")
    base = plan(platform, 18, candidates=pool, continuous_certificate=False)
    candidates = CandidateSet.from_poses(platform.geometry, pool.poses)
    t_bound = median_seconds(lambda: continuous_bound(platform, candidates, base.weights,
                                                      stroke_margin=pool.stroke_margin), 5)
    t_plan = median_seconds(lambda: plan(platform, 18, candidates=pool,
                                         continuous_certificate=False), 5)
    joint = JointCandidateSet.from_poses(platform.geometry, pool.poses)
    t_joint = median_seconds(lambda: solve_d_optimal_joint(joint), 5)
    t_fast = median_seconds(lambda: solve_d_optimal_fast(candidates), 5)
    print(f"continuous certificate {t_bound:.2f} s ({t_bound / t_plan:.1f}x the plan without "
          f"it, {t_plan:.2f} s); joint D relaxation {t_joint:.2f} s vs per-leg dedicated "
          f"{t_fast:.3f} s ({t_joint / t_fast:.0f}x)")


def headline() -> None:
    """The rows issue 16 sets targets for, one line each (medians)."""
    platform = gough_pin.load_platform()
    g = platform.geometry
    small = CandidateSet.from_poses(g, random_feasible_poses(platform, 500, seed=1))
    fast, reference = solve_d_optimal_fast(small), solve_relaxation(small, "D")
    t_fast = median_seconds(lambda: solve_d_optimal_fast(small), 15)
    t_cvx = median_seconds(lambda: solve_relaxation(small, "D"), 5)
    print(f"D relaxation, 500 candidates: fast {t_fast:.4f} s, cvxpy+Clarabel {t_cvx:.3f} s, "
          f"ratio {t_cvx / t_fast:.0f}x (log det difference "
          f"{fast.log_det - reference.log_det:.1e})")
    rng = np.random.default_rng(0)
    medium = CandidateSet.from_poses(g, random_feasible_poses(platform, 2000, seed=3))
    starts = [rng.choice(medium.size, 18, replace=False) for _ in range(3)]
    t_rank = median_seconds(lambda: [detmax(medium, s, allow_repeats=False, max_excursion=1)
                                     for s in starts], 5)
    t_recomputed = median_seconds(lambda: [detmax_recomputed(medium, s, allow_repeats=False)
                                           for s in starts], 3)
    same = all(np.array_equal(detmax(medium, s, allow_repeats=False, max_excursion=1).indices,
                              detmax_recomputed(medium, s, allow_repeats=False).indices)
               for s in starts)
    print(f"DETMAX, 2000 candidates (3 starts): rank-one {t_rank:.4f} s, recomputed "
          f"{t_recomputed:.3f} s, ratio {t_recomputed / t_rank:.1f}x, same designs: {same}")

    from gough_pin.design.joint_information import JointCandidateSet, solve_d_optimal_joint
    from gough_pin.design.planner import make_candidates, plan
    from gough_pin.measurement.devices import PointsDevice

    pool = make_candidates(platform, "corners")
    joint = JointCandidateSet.from_poses(g, pool.poses)
    t_joint = median_seconds(lambda: solve_d_optimal_joint(joint), 7)
    big_joint = JointCandidateSet.from_poses(g, small.poses)
    t_big_joint = median_seconds(lambda: solve_d_optimal_joint(big_joint), 3)
    targets = np.array([[0.25, 0.0, 0.03], [-0.12, 0.21, 0.03], [-0.12, -0.21, 0.03]])
    t_plan = median_seconds(lambda: plan(platform, 18, candidates=pool,
                                         continuous_certificate=False), 5)
    t_device = median_seconds(lambda: plan(platform, 30, candidates=pool,
                                           device=PointsDevice(targets),
                                           continuous_certificate=False), 3)
    print(f"joint D relaxation: corners {t_joint:.4f} s, 500 random {t_big_joint:.3f} s; "
          f"per-leg plan (18 of the corners, no continuous certificate) {t_plan:.3f} s; "
          f"tracker-points plan (30) {t_device:.3f} s")


if __name__ == "__main__":
    if "--headline" in sys.argv:
        headline()
    else:
        main()
        certificates()
