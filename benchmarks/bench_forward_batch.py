"""Two batched forward-kinematics solvers, one robot: :meth:`Platform.solve_forward_batch`
(stops a row when its reading residual is below the tolerance) against
:func:`closed_form.forward_kinematics_many` (``T`` robots; stops a row after a Newton step
below 1e-10 length scales, steps capped at 0.3 length scales / rad), asked the same thing:
the poses of ``n`` reading sets of the bundled platform from home or from a nearby guess.

Prints, per case, the median CPU time (``time.process_time``, 7 repeats) of each, their
ratio, the rows whose convergence flags differ and the largest pose difference over the rows
both solve.  ``OMP_NUM_THREADS=1 python benchmarks/bench_forward_batch.py``."""

from __future__ import annotations

import os
import sys
import time

import numpy as np

import gough_pin
from gough_pin.kinematics import closed_form
from gough_pin.kinematics.workspace_sampling import random_feasible_poses

sys.path.insert(0, os.path.dirname(__file__))
from _timing import median_seconds  # noqa: E402


def main() -> None:
    platform = gough_pin.load_platform()
    g = platform.geometry
    scale = g.length_scale_m
    tolerance = 1e-12 * scale  # CLOSURE_TOLERANCE times the length scale
    parameters = g.parameter_vector()[None]
    rng = np.random.default_rng(0)
    for n, near in ((64, False), (64, True), (2000, False), (2000, True)):
        poses = random_feasible_poses(platform, n, seed=n)
        readings = platform.inverse_kinematics(poses)
        guess = poses + rng.normal(0, 1e-3, poses.shape) * np.r_[[scale] * 3, [1.0] * 3] \
            if near else np.tile(g.home_pose, (n, 1))

        def batch(readings: np.ndarray = readings, guess: np.ndarray = guess
                  ) -> tuple[np.ndarray, np.ndarray]:
            result = platform.solve_forward_batch(readings, guess=guess)
            return result.poses, result.converged

        def many(readings: np.ndarray = readings, guess: np.ndarray = guess
                 ) -> tuple[np.ndarray, np.ndarray]:
            found, residual = closed_form.forward_kinematics_many(parameters, readings, guess,
                                                                  scale, max_iterations=30)
            return found[0], residual[0] < tolerance

        (pa, ca), (pb, cb) = batch(), many()
        both = ca & cb
        diff = np.abs(pa[both] - pb[both])
        t_batch, t_many = (median_seconds(run, 7, time.process_time) for run in (batch, many))
        print(f"n={n:5d} guess={'near' if near else 'home'}: solve_forward_batch "
              f"{t_batch * 1e3:.3f} ms, forward_kinematics_many {t_many * 1e3:.3f} ms "
              f"(ratio many/batch {t_many / t_batch:.2f}); flags differ on "
              f"{int((ca != cb).sum())} rows; max |pose diff| {diff[:, :3].max() / scale:.2e} "
              f"length scales, {diff[:, 3:].max():.2e} rad; converged {int(ca.sum())}/{n}")


if __name__ == "__main__":
    main()
