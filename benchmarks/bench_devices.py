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
* the device Monte Carlo (30 poses, 10 held out, 3 targets and a pose device, unknown frame,
  and a ballbar at 2 stations: 60 records):
  all trials through one batched damped Gauss-Newton vs the per-trial loop it replaced
  (benchmarks/device_monte_carlo_loop.py), same seeded rigs, medians of 3 in the same run.
  ``python benchmarks/bench_devices.py --monte-carlo`` runs only this part.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _timing import median_seconds  # noqa: E402

import gough_pin  # noqa: E402
from gough_pin.calibration.ballbar import BallbarDevice  # noqa: E402
from gough_pin.calibration.device_experiments import (  # noqa: E402
    perturbed_truth,
    simulate_measurements,
)
from gough_pin.calibration.devices import PointsDevice, PoseDevice  # noqa: E402
from gough_pin.calibration.forward_identification import forward_identify  # noqa: E402
from gough_pin.calibration.identification import identify  # noqa: E402
from gough_pin.calibration.simulation import NoiseModel  # noqa: E402
from gough_pin.design.candidates import random_feasible_poses  # noqa: E402
from gough_pin.design.planner import make_candidates, plan  # noqa: E402

TARGETS = np.array([[0.25, 0.0, 0.03], [-0.12, 0.21, 0.03], [-0.12, -0.21, 0.03]])
#: A ballbar on the bundled platform: the platform ball off centre, two table balls.
BALLBAR = BallbarDevice(np.array([0.07, -0.035, 0.055]),
                        np.array([[0.235, 0.085, 0.034], [-0.217, 0.125, 0.034]]))


def monte_carlo_rows(trials: int = 40) -> None:
    """Batched vs per-trial device Monte Carlo, same run, same seeded rigs."""
    from device_monte_carlo_loop import device_monte_carlo_loop

    from gough_pin.calibration.device_experiments import device_monte_carlo

    platform = gough_pin.load_platform()
    g = platform.geometry
    poses = random_feasible_poses(platform, 30, seed=2)
    held = random_feasible_poses(platform, 10, seed=3)
    print(f"device Monte Carlo, {trials} trials, 30 poses (median of 3):")
    for label, device in (("3 targets", PointsDevice(TARGETS)), ("pose device", PoseDevice()),
                          ("ballbar x 2", BALLBAR)):
        t_batched = median_seconds(lambda device=device: device_monte_carlo(
            g, device, poses, held, trials=trials, seed=0), 3)
        t_loop = median_seconds(lambda device=device: device_monte_carlo_loop(
            g, device, poses, held, trials=trials, seed=0), 3)
        print(f"  {label:12s} batched {1e3 * t_batched / trials:6.2f} ms/trial, per-trial loop "
              f"{1e3 * t_loop / trials:6.2f} ms/trial: {t_loop / t_batched:5.1f}x")


def main() -> None:
    if "--monte-carlo" in sys.argv[1:]:
        monte_carlo_rows()
        return
    monte_carlo_rows()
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

    from gough_pin.design.device_information import (
        DeviceRows,
        device_candidate_set,
        device_model,
    )
    from gough_pin.design.joint_information import (
        _multiplicative_d_optimal,
        _newton_d_optimal,
    )

    factor_map = DeviceRows(device_model(g, device), noise)
    print("block-factor D relaxation (3-target device): Newton working set vs multiplicative")
    for label, pool in (("64 corners", corners.poses),
                        ("1000 random", random_feasible_poses(platform, 1000, seed=8))):
        rows = device_candidate_set(factor_map, pool)
        start = np.full(rows.size, 1.0 / rows.size)
        newton = _newton_d_optimal(rows, start, 1e-5)
        multiplicative = _multiplicative_d_optimal(rows, start, 1e-5, 100_000)
        t_newton = median_seconds(lambda rows=rows, start=start: _newton_d_optimal(
            rows, start, 1e-5), 3)
        t_mult = median_seconds(lambda rows=rows, start=start: _multiplicative_d_optimal(
            rows, start, 1e-5, 100_000), 3)
        print(f"  {label:12s} Newton {t_newton:7.3f} s ({newton.iterations} it), "
              f"multiplicative {t_mult:7.3f} s ({multiplicative.iterations} it): "
              f"{t_mult / t_newton:5.1f}x; log det {newton.log_det:.7f} vs "
              f"{multiplicative.log_det:.7f}")


if __name__ == "__main__":
    main()
