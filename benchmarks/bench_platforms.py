"""Plan and simulate on hexapods of other sizes and architectures, against the bundled one.

Run: python benchmarks/bench_platforms.py

Times are medians of repeats, as ratios to the bundled platform measured in the same run:
``plan`` is the whole default job (corner candidates by forward kinematics, workspace
exploration, relaxation, DETMAX, certificate, identifiability); ``simulate`` a 1000-trial
Monte Carlo of its 18 poses.  Then the small-stroke table for README: mean |error| before
calibration and after, without and with the prior (noise and perturbation scaled with the
platform, seed 0).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "tests"))
from _timing import median_seconds  # noqa: E402
from hexapods import HEXAPODS  # noqa: E402

import gough_pin  # noqa: E402
from gough_pin.calibration import monte_carlo  # noqa: E402
from gough_pin.design.planner import plan  # noqa: E402
from gough_pin.measurement.simulation import NoiseModel  # noqa: E402
from gough_pin.units import format_length  # noqa: E402


def _setup(name: str) -> tuple[gough_pin.Platform, float]:
    geometry = (gough_pin.reference_geometry() if name == "default" else HEXAPODS[name]())
    scale = geometry.length_scale_m / gough_pin.reference_geometry().length_scale_m
    return gough_pin.Platform.from_geometry(geometry), scale


def main() -> None:
    names = ["default", *HEXAPODS]
    rows = []
    for name in names:
        platform, scale = _setup(name)
        noise = NoiseModel(position_m=1e-5 * scale, reading_m=1e-5 * scale)

        def fresh_plan(platform: gough_pin.Platform = platform) -> object:
            # a new Platform each time: nothing cached from the previous repeat
            return plan(gough_pin.Platform.from_geometry(platform.geometry), 18)

        t_plan = median_seconds(fresh_plan, 5)
        poses = plan(platform, 18).poses
        def simulate(platform: gough_pin.Platform = platform, poses: np.ndarray = poses,
                     scale: float = scale, noise: NoiseModel = noise) -> object:
            return monte_carlo(platform, poses, trials=1000, perturbation_m=5e-3 * scale,
                               noise=noise)

        t_sim = median_seconds(simulate, 5)
        rows.append((name, t_plan, t_sim))
    base_plan, base_sim = rows[0][1], rows[0][2]
    print("| platform | plan [s] | vs default | simulate 1000 x 18 [s] | vs default |")
    print("|---|---|---|---|---|")
    for name, t_plan, t_sim in rows:
        print(f"| {name} | {t_plan:.2f} | {t_plan / base_plan:.2f}x | {t_sim:.2f} | "
              f"{t_sim / base_sim:.2f}x |")
    print()
    print("| platform | before | after, no prior | after, MAP with prior | parameters the "
          "18 poses clearly improve |")
    print("|---|---|---|---|---|")
    for name in names:
        platform, scale = _setup(name)
        noise = NoiseModel(position_m=1e-5 * scale, reading_m=1e-5 * scale)
        poses = plan(platform, 18)
        kwargs = dict(trials=1000, seed=0, perturbation_m=5e-3 * scale, noise=noise)
        free = monte_carlo(platform, poses.poses, prior_std_m=None, **kwargs)
        prior = monte_carlo(platform, poses.poses, **kwargs)
        improved = int(np.sum(prior.predicted_std < 0.5 * prior.prior_std))
        print(f"| {name} | {format_length(free.before_mean)} | "
              f"{format_length(free.after_mean)} | {format_length(prior.after_mean)} | "
              f"{improved} of 42 |")


if __name__ == "__main__":
    main()
