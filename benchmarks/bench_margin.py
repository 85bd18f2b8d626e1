"""What the stroke-end safety margin of the corner candidates costs in accuracy.

Run: python benchmarks/bench_margin.py
Bundled platform, 18 convex-detmax D poses on the corners at each margin, 1000 Monte Carlo
trials (seed 0, the paper's noise): mean |parameter error| and its ratio to no margin.
"""

from __future__ import annotations

import gough_pin
from gough_pin.calibration import monte_carlo
from gough_pin.design.planner import make_candidates, plan
from gough_pin.units import format_length


def main() -> None:
    platform = gough_pin.load_platform()
    errors = {}
    print("| stroke margin | log det | mean error | vs no margin |\n|---|---|---|---|")
    for margin in (0.0, 0.005, 0.01, 0.02, 0.05):
        pool = make_candidates(platform, "corners", stroke_margin=margin)
        result = plan(platform, 18, candidates=pool)
        errors[margin] = monte_carlo(platform, result.poses, trials=1000, seed=0).after_mean
        print(f"| {margin:.1%} | {result.observability.log_det:.2f} | "
              f"{format_length(errors[margin])} | {errors[margin] / errors[0.0]:.3f} |")


if __name__ == "__main__":
    main()
