r"""Daney's own method: DETMAX whose addition step is a continuous constrained optimization.

From N random feasible poses: (2.3) find the pose :math:`X_{N+1}` maximizing the criterion of
the design plus that pose, by SQP (``scipy.optimize.minimize(method="SLSQP")``) from the best
third (criterion at the start) of ``n_starts`` (Daney: :math:`N_b = 40`) random feasible
starts, with the reading range, joint cones and leg clearance as inequality constraints;
(3) add it; (4) remove the pose whose removal leaves the best criterion; stop when the
removed pose is the one just added.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from gough_pin.calibration.jacobian import leg_jacobians
from gough_pin.design.candidates import random_feasible_poses
from gough_pin.design.criteria import check_criterion, criterion_values
from gough_pin.design.information import log_det
from gough_pin.errors import DesignError
from gough_pin.geometry import PARAMETERS_PER_LEG
from gough_pin.platform import Platform
from gough_pin.pose import FloatArray
from gough_pin.progress import progress

#: SLSQP runs from the best ``1 / SQP_STARTS_FRACTION`` of the starts, at least
#: ``SQP_STARTS_MIN`` (ranked by the criterion at the start).  1: every start, as Daney does.
#: Measured on the default platform (18 poses, seeds 0-2): a third of the starts ends at log
#: det -69.4 ... -84.3 (main's 40 starts: -64.9 ... -60.7), half at -69.0 ... -63.1, all of
#: them at -61.6 ... -61.0 in 13 s (batched gradients; main: 20 s).
SQP_STARTS_FRACTION = 1
SQP_STARTS_MIN = 4
#: Forward-difference step of the SQP gradients (dimensionless pose units), all six
#: neighbours evaluated in one batched call (several times faster than SLSQP's own
#: finite differences, one pose per call).
FD_STEP = 1.5e-8


@dataclass(frozen=True)
class ContinuousDesign:
    """Result of the continuous DETMAX: poses, criterion value, log det, iterations, time."""

    poses: FloatArray
    criterion: str
    value: float
    log_det: float
    iterations: int
    seconds: float
    history: list[float]


def _information(platform: Platform, poses: FloatArray) -> FloatArray:
    rows = leg_jacobians(platform.geometry, poses)  # (6, N, 7)
    return np.einsum("ina,inb->iab", rows, rows)


def _pose_outer(platform: Platform, pose: FloatArray) -> FloatArray:
    rows = leg_jacobians(platform.geometry, pose[None])[:, 0]  # (6, 7)
    return np.einsum("ia,ib->iab", rows, rows)


def _best_addition(platform: Platform, information: FloatArray, n_after: int, criterion: str,
                   starts: FloatArray, box: FloatArray) -> FloatArray:
    """The SQP addition step.  SLSQP works on dimensionless variables (positions over the
    length scale, angles in rad), dimensionless margins and a normalized objective (log det
    minus its value at the start; other criteria divided by theirs), so its finite-difference
    steps and absolute tolerances mean the same on a 1 mm stage and on a 10 m simulator."""
    scale = np.array([platform.length_scale_m] * 3 + [1.0] * 3)
    geometry = platform.geometry

    def value(z: FloatArray) -> float:
        return float(criterion_values((information + _pose_outer(platform, z * scale))[None],
                                      n_after, criterion)[0])

    def _stencil(z: FloatArray) -> FloatArray:  # z and its six forward-difference neighbours
        return (z[None] + np.vstack([np.zeros(6), FD_STEP * np.eye(6)])) * scale

    def values_and_gradient(z: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Criterion at z and its forward-difference gradient, in one batched evaluation."""
        rows = leg_jacobians(geometry, _stencil(z))  # (6, 7, 7)
        blocks = information[None] + np.einsum("ika,ikb->kiab", rows, rows)
        values = criterion_values(blocks, n_after, criterion)
        return values[0], (values[1:] - values[0]) / FD_STEP

    def margins_and_jacobian(z: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Margins at z and their forward-difference Jacobian, in one batched evaluation."""
        key = z.tobytes()
        if key not in cache:
            report = platform.feasibility(_stencil(z))
            values = np.stack([report.margins(i, platform.length_scale_m, geometry.stroke_m)
                               for i in range(7)])
            cache.clear()
            cache[key] = (values[0], ((values[1:] - values[0]) / FD_STEP).T)
        return cache[key]

    cache: dict[bytes, tuple[FloatArray, FloatArray]] = {}

    def margins(z: FloatArray) -> FloatArray:
        return margins_and_jacobian(z)[0]

    def margins_jacobian(z: FloatArray) -> FloatArray:
        return margins_and_jacobian(z)[1]

    best, best_value = None, -np.inf
    bounds = list(map(tuple, box / scale[:, None]))
    # the criterion at every start in one batched call, then SLSQP from the best
    # 1 / SQP_STARTS_FRACTION of them (every start by default: fewer lose log det, see there)
    rows = leg_jacobians(geometry, starts)
    start_values = criterion_values(information[None] + np.einsum("ika,ikb->kiab", rows, rows),
                                    n_after, criterion)
    keep = max(SQP_STARTS_MIN, len(starts) // SQP_STARTS_FRACTION)
    order = np.argsort(np.where(np.isfinite(start_values), -start_values, np.inf))
    for start in starts[order[:keep]]:
        reference = value(start / scale)
        if not np.isfinite(reference) or (criterion != "D" and reference == 0):
            continue

        def objective(z: FloatArray, reference: float = reference
                      ) -> tuple[float, FloatArray]:
            v, gradient = values_and_gradient(z)
            if not np.isfinite(v) or not np.all(np.isfinite(gradient)):
                return 1e12, np.zeros(6)
            if criterion == "D":
                return -(v - reference), -gradient
            return -v / abs(reference), -gradient / abs(reference)

        result = minimize(objective, start / scale, method="SLSQP", jac=True, bounds=bounds,
                          constraints=[{"type": "ineq", "fun": margins,
                                        "jac": margins_jacobian}],
                          options={"maxiter": 60, "ftol": 1e-10})
        pose = result.x * scale
        if not platform.is_feasible(pose):
            continue
        if value(result.x) > best_value:
            best, best_value = pose, value(result.x)
    if best is None:  # every SQP run ended infeasible: keep the best feasible start
        values = [value(s / scale) for s in starts]
        best = starts[int(np.argmax(values))]
    return best


def continuous_detmax(
    platform: Platform,
    n: int = 18,
    criterion: str = "O1",
    seed: int = 0,
    n_starts: int = 40,
    max_iterations: int = 100,
    show_progress: bool | None = None,
) -> ContinuousDesign:
    """Daney's DETMAX with SQP additions (module docstring)."""
    criterion = check_criterion(criterion)
    if n < PARAMETERS_PER_LEG:
        raise DesignError(f"a design needs at least {PARAMETERS_PER_LEG} poses; {n} requested")
    start_time = time.perf_counter()
    rng_seed = np.random.SeedSequence(seed)
    design_seed, starts_seed = rng_seed.spawn(2)
    box = platform.workspace().box
    poses = random_feasible_poses(platform, n, seed=int(design_seed.generate_state(1)[0]))
    # starts drawn ten iterations' worth at a time (DETMAX stops after ~20 iterations: drawing
    # all n_starts * max_iterations up front cost more than the SQP on small workspaces)
    block_seeds = starts_seed.spawn(-(-max_iterations // 10))
    start_blocks: dict[int, FloatArray] = {}

    def starts_of(iteration: int) -> FloatArray:
        block, row = divmod(iteration - 1, 10)
        if block not in start_blocks:
            start_blocks[block] = random_feasible_poses(
                platform, 10 * n_starts, seed=int(block_seeds[block].generate_state(1)[0]))
        return start_blocks[block][row * n_starts:(row + 1) * n_starts]
    information = _information(platform, poses)
    history = [log_det(information)]
    iterations = 0
    for iterations in progress(range(1, max_iterations + 1), "SQP DETMAX", total=max_iterations,
                               enabled=show_progress):
        starts = starts_of(iterations)
        added = _best_addition(platform, information, n + 1, criterion, starts, box)
        enlarged = np.vstack([poses, added[None]])
        information = information + _pose_outer(platform, added)
        outers = np.stack([_pose_outer(platform, x) for x in enlarged])
        values = criterion_values(information[None] - outers, n, criterion)
        removed = int(np.argmax(values))
        information = information - outers[removed]
        poses = np.delete(enlarged, removed, axis=0)
        history.append(log_det(information))
        if removed == n:  # the pose just added is the one removed
            break
    value = float(criterion_values(information[None], n, criterion)[0])
    return ContinuousDesign(poses=poses, criterion=criterion, value=value,
                            log_det=log_det(information), iterations=iterations,
                            seconds=time.perf_counter() - start_time, history=history)
