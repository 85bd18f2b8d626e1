"""Forward-method identification and device planning on the bundled platform.

Run: python benchmarks/bench_devices.py

Medians of 5, as ratios to baselines measured in the same run:
* forward-method identification of 60 poses x 3 tracker targets (57 unknowns: geometry,
  tracker frame 4 length scales away, targets; Pinocchio's closed-chain Jacobian, and the
  closed-form one) vs the inverse method (GLS) on the same 60 poses measured as full poses;
* planning 30 poses for the 3-target device on the 64 corners (relaxation + DETMAX +
  certificate over the candidates; the continuous certificate separately) vs the default
  per-leg plan of 18 poses on the same corners;
* the block-factor D relaxation: Newton on a working set vs the multiplicative algorithm
  (with Harman-Pronzato elimination), on the corners and on 1000 random candidates;
* the device Monte Carlo (40 trials, 30 poses, 10 held out, 3 targets and a pose device,
  unknown frame, and a ballbar at 2 stations: 60 records): the batched one (rigs drawn ahead,
  one batched damped Gauss-Newton, batched scoring) vs the per-trial loop on this solver
  (benchmarks/device_monte_carlo_loop.py) and, for the points and pose devices, vs the
  per-trial loop it replaced (commit :data:`BASELINE_COMMIT` in a temporary git worktree, run
  in a subprocess; ``GOUGH_PIN_MAIN`` names another checkout; it has no ballbar), same seeded
  rigs, medians of 3 in the same run, once with
  ``OPENBLAS_NUM_THREADS=1`` and once with the default threads (each a fresh process).
  ``python benchmarks/bench_devices.py --monte-carlo`` runs only this part.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _timing import median_seconds  # noqa: E402

import gough_pin  # noqa: E402
from gough_pin.calibration.device_experiments import (  # noqa: E402
    perturbed_truth,
    simulate_measurements,
)
from gough_pin.calibration.forward_identification import forward_identify  # noqa: E402
from gough_pin.calibration.identification import identify  # noqa: E402
from gough_pin.design.planner import make_candidates, plan  # noqa: E402
from gough_pin.kinematics.workspace_sampling import random_feasible_poses  # noqa: E402
from gough_pin.measurement.ballbar import BallbarDevice  # noqa: E402
from gough_pin.measurement.devices import PointsDevice, PoseDevice  # noqa: E402
from gough_pin.measurement.simulation import NoiseModel  # noqa: E402

TARGETS = np.array([[0.25, 0.0, 0.03], [-0.12, 0.21, 0.03], [-0.12, -0.21, 0.03]])
#: A ballbar on the bundled platform: the platform ball off centre, two table balls.
BALLBAR = BallbarDevice(np.array([0.07, -0.035, 0.055]),
                        np.array([[0.235, 0.085, 0.034], [-0.217, 0.125, 0.034]]))


#: The last commit with the per-trial device Monte Carlo (the loop issue 16 replaced): its
#: code is checked out into a temporary git worktree and timed in a subprocess, unless
#: ``GOUGH_PIN_MAIN`` names a checkout to time instead.
BASELINE_COMMIT = "fa79b95"
MAIN_CHECKOUT = os.environ.get("GOUGH_PIN_MAIN", "")
MC_TRIALS, MC_REPEATS = 40, 3

#: Run in a subprocess with main's package first on the path: main's device Monte Carlo, the
#: same platform, poses and seed; prints the median seconds and the mean errors as JSON.
MAIN_SCRIPT = """
import json, statistics, sys, time
import numpy as np
import gough_pin
assert gough_pin.__file__.startswith(sys.argv[1]), gough_pin.__file__
from gough_pin.calibration.device_experiments import device_monte_carlo
import os
# the layered package, or the flat one of the baseline commit (decided by the checkout's own
# files: an editable install elsewhere could otherwise lend the missing subpackages)
if os.path.isdir(os.path.join(sys.argv[1], "gough_pin", "measurement")):
    from gough_pin.measurement.devices import PointsDevice, PoseDevice
    from gough_pin.kinematics.workspace_sampling import random_feasible_poses
else:
    from gough_pin.calibration.devices import PointsDevice, PoseDevice
    from gough_pin.design.candidates import random_feasible_poses
platform = gough_pin.load_platform()
g = platform.geometry
poses = random_feasible_poses(platform, 30, seed=2)
held = random_feasible_poses(platform, 10, seed=3)
device = PointsDevice(np.array(json.loads(sys.argv[3]))) if sys.argv[2] == "points" \
    else PoseDevice()
times, cpu = [], []
for _ in range(int(sys.argv[5])):
    start, start_cpu = time.perf_counter(), time.process_time()
    study = device_monte_carlo(g, device, poses, held, trials=int(sys.argv[4]), seed=0)
    times.append(time.perf_counter() - start)
    cpu.append(time.process_time() - start_cpu)
print(json.dumps({"seconds": statistics.median(times), "cpu_seconds": statistics.median(cpu),
                  "after_mean_m": study.after_mean, "holdout_mean_m": study.holdout_mean}))
"""


def main_loop_seconds(kind: str, trials: int, repeats: int) -> dict[str, float]:
    """Main's per-trial device Monte Carlo, timed in a subprocess (main's code, this
    process's environment: the same BLAS threads)."""
    checkout = MAIN_CHECKOUT or baseline_checkout()
    env = dict(os.environ, PYTHONPATH=checkout)
    out = subprocess.run([sys.executable, "-c", MAIN_SCRIPT, checkout, kind,
                          json.dumps(TARGETS.tolist()), str(trials), str(repeats)],
                         env=env, check=True, capture_output=True, text=True, cwd="/")
    return json.loads(out.stdout.strip().splitlines()[-1])


_BASELINE: list[str] = []


def baseline_checkout() -> str:
    """A temporary git worktree of :data:`BASELINE_COMMIT` (made once, removed at exit)."""
    if not _BASELINE:
        import atexit
        import tempfile

        repo = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        folder = os.path.join(tempfile.mkdtemp(), "baseline")
        subprocess.run(["git", "-C", repo, "worktree", "add", "--detach", folder,
                        BASELINE_COMMIT], check=True, capture_output=True)
        atexit.register(subprocess.run, ["git", "-C", repo, "worktree", "remove", "--force",
                                         folder], capture_output=True)
        _BASELINE.append(folder)
    return _BASELINE[0]


def wall_and_cpu(run, repeats: int) -> tuple[float, float]:
    """Medians of the wall time and of this process's CPU time of ``repeats`` calls (the CPU
    time is what a loaded machine disturbs least)."""
    import statistics
    import time

    wall, cpu = [], []
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        run()
        wall.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    return statistics.median(wall), statistics.median(cpu)


def monte_carlo_rows(trials: int = MC_TRIALS, repeats: int = MC_REPEATS) -> None:
    """Batched vs this branch's per-trial loop vs main's per-trial loop (a subprocess on
    main's checkout), same run, same seeded rigs, medians of ``repeats``."""
    from device_monte_carlo_loop import device_monte_carlo_loop

    from gough_pin.calibration.device_experiments import device_monte_carlo

    platform = gough_pin.load_platform()
    g = platform.geometry
    poses = random_feasible_poses(platform, 30, seed=2)
    held = random_feasible_poses(platform, 10, seed=3)
    threads = os.environ.get("OPENBLAS_NUM_THREADS", "default")
    print(f"device Monte Carlo, {trials} trials, 30 poses, 10 held out, OPENBLAS_NUM_THREADS="
          f"{threads} (median of {repeats}):")
    for label, kind, device in (("3 targets", "points", PointsDevice(TARGETS)),
                                ("pose device", "pose", PoseDevice()),
                                ("ballbar x 2", None, BALLBAR)):  # main has no ballbar
        batched = device_monte_carlo(g, device, poses, held, trials=trials, seed=0)
        t_batched, c_batched = wall_and_cpu(lambda device=device: device_monte_carlo(
            g, device, poses, held, trials=trials, seed=0), repeats)
        t_loop, c_loop = wall_and_cpu(lambda device=device: device_monte_carlo_loop(
            g, device, poses, held, trials=trials, seed=0), repeats)
        main = main_loop_seconds(kind, trials, repeats) if kind else None
        t_main, c_main = (main["seconds"], main["cpu_seconds"]) if main else (None, None)
        for what, batch, loop, reference in (("wall", t_batched, t_loop, t_main),
                                             ("CPU ", c_batched, c_loop, c_main)):
            versus_main = "" if reference is None else (
                f" | replaced loop {1e3 * reference / trials:6.2f} ms/trial "
                f"({reference / batch:5.1f}x)")
            print(f"  {label if what == 'wall' else '':12s} {what} batched "
                  f"{1e3 * batch / trials:6.2f} ms/trial | per-trial loop, this solver "
                  f"{1e3 * loop / trials:6.2f} ms/trial ({loop / batch:5.1f}x){versus_main}")
        if main is None:
            continue
        print(f"  {'':12s} mean error after: batched {batched.after_mean:.4g} m, main "
              f"{main['after_mean_m']:.4g} m; held-out {batched.holdout_mean:.4g} m, main "
              f"{main['holdout_mean_m']:.4g} m")


def monte_carlo_both_threadings() -> None:
    """:func:`monte_carlo_rows` in two fresh processes: one BLAS thread, and the default."""
    for threads in ("1", None):
        env = dict(os.environ)
        env.pop("OPENBLAS_NUM_THREADS", None)
        if threads is not None:
            env["OPENBLAS_NUM_THREADS"] = threads
        subprocess.run([sys.executable, __file__, "--monte-carlo-here"], env=env, check=True)


def main() -> None:
    if "--monte-carlo-here" in sys.argv[1:]:
        monte_carlo_rows()
        return
    if "--monte-carlo" in sys.argv[1:]:
        monte_carlo_both_threadings()
        return
    monte_carlo_both_threadings()
    platform = gough_pin.load_platform()
    g = platform.geometry
    noise = NoiseModel(position_m=1e-5, reading_m=1e-5, distribution="gaussian")
    poses = random_feasible_poses(platform, 60, seed=2)
    commanded = platform.inverse_kinematics(poses)
    rng = np.random.default_rng(0)
    device = PointsDevice(TARGETS)
    truth = perturbed_truth(g, device, 1e-3, rng)
    readings, measured = simulate_measurements(truth, commanded, poses, noise, rng)
    pose_truth = perturbed_truth(g, PoseDevice(), 1e-3, rng, frame=np.eye(4))
    pose_readings, pose_rows = simulate_measurements(pose_truth, commanded, poses, noise, rng)

    fits = {}
    for kind in ("pinocchio", "closed-form"):
        fits[kind] = median_seconds(lambda kind=kind: forward_identify(
            g, device, readings, measured, noise, platform_jacobian=kind), 5)
    t_inverse = median_seconds(lambda: identify(platform, pose_rows, pose_readings,
                                                noise=noise), 5)
    iterations = forward_identify(g, device, readings, measured, noise).iterations
    print(f"forward method, 60 poses x 3 targets, 57 unknowns ({iterations} LM iterations):")
    for kind, seconds in fits.items():
        print(f"  {kind:12s} platform Jacobian: {seconds:6.3f} s  "
              f"({seconds / t_inverse:5.1f}x the inverse method's {t_inverse:.3f} s)")

    corners = make_candidates(platform, "corners")
    t_device = median_seconds(lambda: plan(platform, 30, candidates=corners, device=device,
                                           continuous_certificate=False), 5)
    t_device_cc = median_seconds(lambda: plan(platform, 30, candidates=corners, device=device),
                                 5)
    t_per_leg = median_seconds(lambda: plan(platform, 18, candidates=corners,
                                            continuous_certificate=False), 5)
    print("plan on the 64 corners:")
    print(f"  3-target device, 30 poses:            {t_device:6.3f} s "
          f"({t_device / t_per_leg:4.1f}x the per-leg plan's {t_per_leg:.3f} s)")
    print(f"  ... with the continuous certificate:  {t_device_cc:6.3f} s")

    from gough_pin.design.approximate import multiplicative_d_optimal, solve_d_optimal_fast
    from gough_pin.design.device_information import (
        DeviceRows,
        device_candidate_set,
        device_model,
    )

    factor_map = DeviceRows(device_model(g, device), noise)
    print("block-factor D relaxation (3-target device): Newton working set vs multiplicative")
    for label, pool in (("64 corners", corners.poses),
                        ("1000 random", random_feasible_poses(platform, 1000, seed=8))):
        rows = device_candidate_set(factor_map, pool)
        start = np.full(rows.size, 1.0 / rows.size)
        newton = solve_d_optimal_fast(rows, tolerance=1e-5)
        multiplicative = multiplicative_d_optimal(rows, start, 1e-5, 100_000)
        t_newton = median_seconds(lambda rows=rows: solve_d_optimal_fast(rows, tolerance=1e-5),
                                  3)
        t_mult = median_seconds(lambda rows=rows, start=start: multiplicative_d_optimal(
            rows, start, 1e-5, 100_000), 3)
        print(f"  {label:12s} Newton {t_newton:7.3f} s ({newton.iterations} it), "
              f"multiplicative {t_mult:7.3f} s ({multiplicative.iterations} it): "
              f"{t_mult / t_newton:5.1f}x; log det {newton.log_det:.7f} vs "
              f"{multiplicative.log_det:.7f}")


if __name__ == "__main__":
    main()
