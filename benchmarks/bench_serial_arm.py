"""The D relaxation of a serial arm's calibration design: gough_pin's solver vs picos.

Run: python benchmarks/bench_serial_arm.py   (needs picos: pip install picos)

UR5 from example-robot-data, tracker target on the tool, 27 base parameters (QR), 300 random
configurations (3 rows each): gough_pin's Newton working-set solver against the SDP/SOCP
formulation of FIGAROH (maximise det(sum w_k X_k)^(1/r) in picos on cvxopt; the problem is
built once and only its solve is timed), medians of 3; both optima are compared in log det.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import median_seconds  # noqa: E402

from gough_pin.design.joint_information import (  # noqa: E402
    JointCandidateSet,
    solve_d_optimal_joint,
)
from gough_pin.measurement.serial_arm import base_columns, load_arm  # noqa: E402


def main() -> None:
    import picos

    arm = load_arm()
    target = np.array([0.0, 0.05, 0.10])
    tracker = pin.SE3(pin.exp3(np.array([0.1, -0.2, 2.5])), np.array([2.0, 0.5, -0.3]))
    for count in (300, 800):
        q = arm.random_configurations(count, seed=2)
        regressor = arm.jacobian(q, target, tracker.homogeneous)
        columns, rank = base_columns(regressor.reshape(-1, arm.n_unknowns))
        rows = JointCandidateSet(poses=q, factors=regressor[:, :, columns] / 1e-5)
        ours = solve_d_optimal_joint(rows)
        t_ours = median_seconds(lambda rows=rows: solve_d_optimal_joint(rows), 3)
        if count > 300:
            print(f"{count} configurations: ours {t_ours:.3f} s (picos not run: minutes)")
            continue
        scale = np.linalg.inv(np.linalg.cholesky(rows.information(np.full(count, 1 / count))))
        blocks = [picos.Constant(f"X{k}", (a @ scale.T).T @ (a @ scale.T))
                  for k, a in enumerate(rows.factors)]

        problem = picos.Problem()  # built once: only the solve is timed
        w = picos.RealVariable("w", count, lower=0)
        problem.add_constraint(picos.sum(w) == 1)
        problem.set_objective("max", picos.DetRootN(picos.sum([w[k] * blocks[k]
                                                                for k in range(count)])))

        def solve_picos(problem: picos.Problem = problem) -> float:
            problem.solve(solver="cvxopt")
            return float(problem.value)

        value = solve_picos()
        t_picos = median_seconds(solve_picos, 3)
        picos_log_det = rank * np.log(value) - 2 * np.log(abs(np.linalg.det(scale)))
        print(f"{count} configurations, {rank} base parameters: ours {t_ours:.3f} s, picos "
              f"{t_picos:.2f} s ({t_picos / t_ours:.0f}x); log det ours {ours.log_det:.6f}, "
              f"picos {picos_log_det:.6f}")


if __name__ == "__main__":
    main()
