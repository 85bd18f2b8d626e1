"""Bayesian D vs plain D on the ±14 mm telescope rig, and what a second round buys.

Truths drawn uniformly ±5 mm (the prior std 5 mm / sqrt(3) in the MAP fit), same seeds for
every plan; paired 95 % intervals of the differences.  ``python benchmarks/bench_bayesian.py
[TRIALS] [ROUND2_TRIALS]``."""

from __future__ import annotations

import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))
from hexapods import telescope  # noqa: E402

from gough_pin.design.bayesian import plan_bayesian  # noqa: E402
from gough_pin.design.planner import make_candidates, plan  # noqa: E402
from gough_pin.kinematics.platform import Platform  # noqa: E402
from gough_pin.studies.bayesian_monte_carlo import compare_plans, compare_second_round  # noqa


def main() -> None:
    trials = int(sys.argv[1]) if len(sys.argv) > 1 else 400
    trials2 = int(sys.argv[2]) if len(sys.argv) > 2 else 60
    rig = Platform.from_geometry(telescope())
    prior = np.full(42, 5e-3 / np.sqrt(3.0))
    pool = make_candidates(rig, "corners+random:300", seed=0)
    start = time.perf_counter()
    for n in (10, 18):
        sets = {"bayes-D": plan_bayesian(rig, n, pool, prior_std_m=prior).poses,
                "D": plan(rig, n, pool, continuous_certificate=False).poses,
                "random": pool.poses[np.random.default_rng(n).choice(len(pool.poses), n,
                                                                     replace=False)]}
        result = compare_plans(rig, sets, trials=trials, seed=0)
        for which, label in (("parameter", "mean |parameter error|"),
                             ("pose", "held-out position error")):
            means = ", ".join(f"{k} {result.mean(k, which) * 1e3:.4f}" for k in sets)
            lo, hi = result.paired_interval("bayes-D", "D", which)
            lo2, hi2 = result.paired_interval("bayes-D", "random", which)
            print(f"N={n} {label} [mm]: {means}; bayes-D - D 95% [{lo * 1e3:+.4f}, "
                  f"{hi * 1e3:+.4f}]; bayes-D - random [{lo2 * 1e3:+.4f}, {hi2 * 1e3:+.4f}]"
                  f" ({trials} trials, failed {result.failed})")
    r = compare_second_round(rig, 10, 10, trials=trials2, seed=0, candidates=pool)
    for which, label in (("parameter", "mean |parameter error|"),
                         ("pose", "held-out position error")):
        means = ", ".join(f"{k} {r.mean(k, which) * 1e3:.4f}" for k in r.parameter_error)
        parts = []
        for other in ("plain-D", "random", "round1"):
            lo, hi = r.paired_interval("after", other, which)
            parts.append(f"after - {other} [{lo * 1e3:+.4f}, {hi * 1e3:+.4f}]")
        print(f"round 2 (10 + 10) {label} [mm]: {means}; " + "; ".join(parts)
              + f" ({trials2} trials, failed {r.failed})")
    print(f"{time.perf_counter() - start:.1f} s")


if __name__ == "__main__":
    main()
