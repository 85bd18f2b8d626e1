"""The proven bound of the variance function over the continuous workspace, by platform.

Run: python benchmarks/bench_certificate.py [--budget 60] [--repeats 3]
For each platform and information (per-leg, joint): the 18-pose D plan on the corners (0.5 %
stroke margin), its relaxation's variance function; the local search's maximum (an estimate),
then the interval branch-and-bound of :mod:`gough_pin.design.proven_bound` within the budget:
the proven bound U, the best feasible value found, U / best (how loose), whether the gap closed
(2 %), boxes and seconds.  ``--repeats`` runs (the medians are printed; the default platform
gets ``--repeats``, the others one run).
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

import gough_pin
from gough_pin.design.continuous_certificate import maximize_variance
from gough_pin.design.proven_bound import prove_upper_bound

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from hexapods import HEXAPODS  # noqa: E402
from test_proven_bound import _variance_models as _models  # noqa: E402  (one definition)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=float, default=60.0, help="seconds per bound")
    parser.add_argument("--repeats", type=int, default=3, help="runs on the default platform")
    parser.add_argument("--only-default", action="store_true")
    parser.add_argument("--information", choices=["per-leg", "joint"], action="append",
                        help="only this information (repeatable; default both)")
    args = parser.parse_args()
    platforms = {"default": gough_pin.load_platform()}
    if not args.only_default:
        platforms.update({name: gough_pin.Platform.from_geometry(HEXAPODS[name]())
                          for name in ("telescope", "vertical_horizontal")})
    print(f"budget {args.budget:g} s\n\n| platform | information | search (estimate) | best found "
          "| proven U | U / best | gap closed | boxes | seconds |\n|---|---|---|---|---|---|---|"
          "---|---|")
    for name, platform in platforms.items():
        for information in args.information or ("per-leg", "joint"):
            result, enclosure, exact = _models(platform, information)
            margin = result.candidates.stroke_margin
            search = maximize_variance(platform, result.candidates.poses,
                                       exact(result.candidates.poses), exact,
                                       stroke_margin=margin)
            runs = [prove_upper_bound(platform, enclosure, exact, search.max_variance,
                                      search.pose, stroke_margin=margin,
                                      time_budget_s=args.budget)
                    for _ in range(args.repeats if name == "default" else 1)]
            upper = statistics.median(r.upper_bound for r in runs)
            best = statistics.median(r.best_variance for r in runs)
            print(f"| {name} | {information} | {search.max_variance:.2f} | {best:.2f} | "
                  f"{upper:.4g} | {upper / best:.2f} | "
                  f"{sum(r.gap_closed for r in runs)}/{len(runs)} | "
                  f"{statistics.median(r.boxes for r in runs):.0f} | "
                  f"{statistics.median(r.seconds for r in runs):.1f} |", flush=True)


if __name__ == "__main__":
    main()
