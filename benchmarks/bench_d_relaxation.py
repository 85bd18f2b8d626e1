"""The dedicated D relaxation against cvxpy + Clarabel and against main's solver, one process.

Run: python benchmarks/bench_d_relaxation.py [--main /work/main] [--repeats 15]

Issue 16's row (500 random feasible candidates of the bundled platform, seed 1): medians of
``--repeats`` interleaved runs of this checkout's ``solve_d_optimal_fast``, main's (its
``gough_pin/design/approximate.py`` loaded from ``--main`` under another name; it imports the
unchanged information and relaxation modules) and cvxpy + Clarabel, then the certificates
(max variance / 42 - 1) and log dets of all three.  Also the same solvers on 500 candidates of
the test hexapods (issue 18's shapes and the anisotropic ones).
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))

import gough_pin  # noqa: E402
from gough_pin.design.approximate import solve_d_optimal_fast  # noqa: E402
from gough_pin.design.certificate import variance_function  # noqa: E402
from gough_pin.design.information import CandidateSet  # noqa: E402
from gough_pin.design.relaxation import solve_relaxation  # noqa: E402
from gough_pin.errors import SolverError  # noqa: E402
from gough_pin.kinematics.workspace_sampling import random_feasible_poses  # noqa: E402


def _main_solver(main_root: Path):
    spec = importlib.util.spec_from_file_location(
        "main_approximate", main_root / "gough_pin" / "design" / "approximate.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["main_approximate"] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module.solve_d_optimal_fast


def _seconds(run) -> float:
    start = time.perf_counter()
    run()
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--main", type=Path, default=Path("/work/main"))
    parser.add_argument("--repeats", type=int, default=15)
    args = parser.parse_args()
    main_fast = _main_solver(args.main)
    platform = gough_pin.load_platform()
    small = CandidateSet.from_poses(platform.geometry,
                                    random_feasible_poses(platform, 500, seed=1))
    solvers = {"this": lambda: solve_d_optimal_fast(small), "main": lambda: main_fast(small),
               "cvxpy": lambda: solve_relaxation(small, "D")}
    times: dict[str, list[float]] = {name: [] for name in solvers}
    for repeat in range(args.repeats):
        for name, run in solvers.items():
            if name != "cvxpy" or repeat < max(3, args.repeats // 3):
                times[name].append(_seconds(run))
    median = {name: statistics.median(values) for name, values in times.items()}
    print(f"D relaxation, 500 candidates (medians of {args.repeats}, cvxpy of "
          f"{len(times['cvxpy'])}, interleaved):")
    for name in ("this", "main"):
        print(f"  {name}: {median[name]:.4f} s, cvxpy+Clarabel {median['cvxpy']:.3f} s, "
              f"ratio {median['cvxpy'] / median[name]:.0f}x")
    print(f"  this vs main: {median['main'] / median['this']:.2f}x faster")
    for name, run in solvers.items():
        design = run()
        gap = variance_function(small, design.weights).max() / 42 - 1
        print(f"  {name}: log det {design.log_det:.10f}, max d / p - 1 = {gap:.2e}")

    from hexapods import ANY_HEXAPODS, HEXAPODS
    print("\n500 random candidates per platform: this / main seconds (median of 5), "
          "Newton iterations, max d / p - 1")
    for name, build in {**ANY_HEXAPODS, **HEXAPODS}.items():
        try:
            shape = gough_pin.Platform.from_geometry(build())
        except TypeError:  # scaled(f) needs its factor
            continue
        candidates = CandidateSet.from_poses(shape.geometry,
                                             random_feasible_poses(shape, 500, seed=1))
        row = []
        for solver in (solve_d_optimal_fast, main_fast):
            try:
                design = solver(candidates)
                seconds = statistics.median(_seconds(lambda s=solver, c=candidates: s(c))
                                            for _ in range(5))
                gap = variance_function(candidates, design.weights).max() / 42 - 1
                row.append(f"{seconds:.4f} s, {design.iterations} it, {gap:.1e}")
            except SolverError:
                row.append("stalled (the planner falls back to cvxpy)")
        print(f"  {name:24s} {row[0]:32s} | {row[1]}")


if __name__ == "__main__":
    main()
