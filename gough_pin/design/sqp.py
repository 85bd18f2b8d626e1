r"""Daney's own method: DETMAX whose addition step is a continuous constrained optimization.

From N random feasible poses: (2.3) find the pose :math:`X_{N+1}` maximizing the criterion of
the design plus that pose, by SQP (``scipy.optimize.minimize(method="SLSQP")``) from the best
third (criterion at the start) of ``n_starts`` (Daney: :math:`N_b = 40`) random feasible
starts, with the reading range, joint cones and leg clearance as inequality constraints;
(3) add it; (4) remove the pose whose removal leaves the best criterion; stop when the
removed pose is the one just added.

Speed (issue 18: under 20 s on any hexapod): the SLSQP runs of one addition step advance in
lockstep on scipy's reverse-communication kernel (:func:`_lockstep_slsqp`), so each round is
one batched evaluation of the criterion, the margins and their forward differences for all
runs that ask for one; for D and O1 the criterion of a candidate pose is the determinant lemma
on the design's factored blocks (:class:`_StencilEvaluator`).  The iterates are those of
``scipy.optimize.minimize(method="SLSQP")`` run one start at a time.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize._slsqplib import slsqp as _slsqp_kernel  # reverse communication, scipy >= 1.16

from gough_pin.design.criteria import check_criterion, criterion_values
from gough_pin.design.information import leg_rank_gains, log_det
from gough_pin.errors import DesignError
from gough_pin.kinematics.feasibility import FeasibilityReport
from gough_pin.kinematics.geometry import PARAMETERS_PER_LEG
from gough_pin.kinematics.platform import Platform
from gough_pin.kinematics.workspace_sampling import random_feasible_poses
from gough_pin.measurement.jacobian import leg_jacobians
from gough_pin.measurement.observability import o1_index
from gough_pin.pose import FloatArray
from gough_pin.progress import progress

#: SLSQP runs from the best ``1 / SQP_STARTS_FRACTION`` of the starts, at least
#: ``SQP_STARTS_MIN`` (ranked by the criterion at the start).  1: every start, as Daney does.
#: Measured on the default platform (18 poses, seeds 0-2): a third of the starts ends at log
#: det -69.4 ... -84.3 (main's 40 starts: -64.9 ... -60.7), half at -69.0 ... -63.1, all of
#: them at -61.6 ... -61.0 in 13 s (batched gradients; main: 20 s).
SQP_STARTS_FRACTION = 1
SQP_STARTS_MIN = 4
#: DETMAX stops after this many consecutive additions that are removed again (Daney: 1; each
#: retry draws fresh starts).  Measured (N = 18, D, seeds 0-4, mean final log det vs main's
#: patience 1): default platform -60.96 vs -61.94, small_instrument -175.88 vs -179.60,
#: octahedral_y_up 87.12 vs 86.77; patience 1 with the lockstep search alone was 2.1 lower on
#: the default platform (one seed stopped at -70.5).
SQP_PATIENCE = 2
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


def _scaled_margins(report: FeasibilityReport, length_scale_m: float, stroke_m: float
                    ) -> FloatArray:
    """``(n, m)`` every margin of every pose, dimensionless as
    :meth:`FeasibilityReport.margins` makes them (infinite columns kept: the caller drops
    them once for the whole batch)."""
    return np.concatenate([
        report.reading_margin_m / stroke_m, report.base_cone_margin_rad,
        report.platform_cone_margin_rad, report.clearance_margin_m / length_scale_m,
        report.pose_limit_margin[:, :3] / length_scale_m, report.pose_limit_margin[:, 3:]],
        axis=1)


class _StencilEvaluator:
    r"""The criterion, the feasibility margins and their forward-difference derivatives at
    many dimensionless points ``z`` at once: each point and its six neighbours
    :math:`z + h e_j` (:data:`FD_STEP`) go through one batched Jacobian, eigenvalue and
    feasibility call for the whole batch (the Python overhead of a call, not the
    arithmetic, is what a single 6-vector costs)."""

    def __init__(self, platform: Platform, information: FloatArray, n_after: int,
                 criterion: str, scale: FloatArray) -> None:
        self.platform, self.information = platform, information
        self.n_after, self.criterion, self.scale = n_after, criterion, scale
        self._inverse: FloatArray | None = None
        if criterion in ("D", "O1"):
            self._log_det = log_det(information)  # -inf unless positive definite
            if np.isfinite(self._log_det):  # else singular: the eigenvalue route
                self._inverse = np.linalg.inv(information)
        home = platform.feasibility(platform.geometry.home_pose[None])
        #: the finite margin columns (those of absent constraints, e.g. no pose limits, are
        #: infinite everywhere), fixed once so every run has the same constraint count
        self.columns = np.flatnonzero(np.isfinite(self._margins(home)[0]))

    def _margins(self, report: FeasibilityReport) -> FloatArray:
        return _scaled_margins(report, self.platform.length_scale_m,
                               self.platform.geometry.stroke_m)

    def criterion_at(self, poses: FloatArray) -> FloatArray:
        r"""The criterion of the design plus each pose ``(R, 6)``.  For D and O1 (functions
        of :math:`\log\det`) by the determinant lemma, :math:`\log\det(M_i + g_ig_i^T) =
        \log\det M_i + \log(1 + g_i^TM_i^{-1}g_i)` per leg, with :math:`M_i^{-1}` factored
        once per addition step: no eigenvalues per pose, and the finite differences see
        the change itself rather than the difference of two large log dets."""
        rows = leg_jacobians(self.platform.geometry, poses)  # (6, R, 7)
        if self._inverse is not None:
            with np.errstate(invalid="ignore", divide="ignore"):
                log_det = self._log_det + leg_rank_gains(rows, self._inverse)
            if self.criterion == "D":
                return log_det
            return o1_index(log_det, self.information.shape[0] * self.information.shape[1],
                            self.n_after)
        return criterion_values(self.information[None] + np.einsum("ika,ikb->kiab", rows, rows),
                                self.n_after, self.criterion)

    def __call__(self, z: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """For ``z (R, 6)``: criterion ``(R,)``, its gradient ``(R, 6)``, margins ``(R, m)``
        and their Jacobian ``(R, m, 6)``."""
        count = z.shape[0]
        stencil = (z[:, None, :] + np.vstack([np.zeros(6), FD_STEP * np.eye(6)])[None]) \
            * self.scale  # (R, 7, 6)
        poses = stencil.reshape(-1, 6)
        values = self.criterion_at(poses).reshape(count, 7)
        margins = self._margins(self.platform.feasibility(poses))[:, self.columns]
        margins = np.nan_to_num(margins, nan=-1.0, posinf=1e3, neginf=-1e3).reshape(count, 7, -1)
        return (values[:, 0], (values[:, 1:] - values[:, :1]) / FD_STEP, margins[:, 0],
                ((margins[:, 1:] - margins[:, :1]) / FD_STEP).transpose(0, 2, 1))


class _SlsqpRun:
    """One start's SLSQP state (scipy's reverse-communication Kraft solver)."""

    def __init__(self, x: FloatArray, lower: FloatArray, upper: FloatArray, constraints: int,
                 maxiter: int, ftol: float) -> None:
        n, m = x.size, constraints
        self.x = np.clip(x, lower, upper).astype(float)
        self.lower, self.upper = lower.copy(), upper.copy()
        self.state = {"acc": ftol, "alpha": 0.0, "f0": 0.0, "gs": 0.0, "h1": 0.0, "h2": 0.0,
                      "h3": 0.0, "h4": 0.0, "t": 0.0, "t0": 0.0, "tol": 10.0 * ftol,
                      "exact": 0, "inconsistent": 0, "reset": 0, "iter": 0,
                      "itermax": int(maxiter), "line": 0, "m": m, "meq": 0, "mode": 0, "n": n}
        self.indices = np.zeros(max(m + 2 * n + 2, 1), dtype=np.int32)
        size = n * (n + 1) // 2 + 3 * m * n + 9 * m + 8 * n * n + 35 * n + 28
        self.buffer = np.zeros(max(size, 1))
        self.mult = np.zeros(max(1, m + 2 * n + 2))
        self.C = np.zeros((max(1, m), n), order="F")
        self.d = np.zeros(max(1, m))
        self.fx, self.g = 0.0, np.zeros(n)

    def step(self) -> int:
        """Advance to the next evaluation request: 1 (f, c), -1 (gradients) or done."""
        _slsqp_kernel(self.state, self.fx, self.g, self.C, self.d, self.x, self.mult,
                      self.lower, self.upper, self.buffer, self.indices)
        return int(self.state["mode"])


def _lockstep_slsqp(evaluate: _StencilEvaluator, starts_z: FloatArray, references: FloatArray,
                    lower: FloatArray, upper: FloatArray, maxiter: int, ftol: float
                    ) -> FloatArray:
    """SLSQP from every start, all runs advanced in lockstep so that each round's requested
    evaluations are one batched call; the same iterates as ``scipy.optimize.minimize(...,
    method="SLSQP")`` run one start at a time (same kernel, same objective)."""
    objective_sign = evaluate.criterion == "D"

    def objective(values: FloatArray, gradients: FloatArray, reference: FloatArray
                  ) -> tuple[FloatArray, FloatArray]:
        if objective_sign:
            f, g = -(values - reference), -gradients
        else:
            f, g = -values / np.abs(reference), -gradients / np.abs(reference)[:, None]
        bad = ~np.isfinite(values) | ~np.isfinite(gradients).all(axis=1)
        return np.where(bad, 1e12, f), np.where(bad[:, None], 0.0, g)

    runs = [_SlsqpRun(z, lower, upper, evaluate.columns.size, maxiter, ftol) for z in starts_z]
    points = np.stack([run.x for run in runs])
    values, gradients, margins, jacobians = evaluate(points)
    f, g = objective(values, gradients, references)
    cached = {}
    for k, run in enumerate(runs):
        run.fx, run.g = float(f[k]), g[k].copy()
        run.d[:] = margins[k]
        run.C[:] = jacobians[k]
        cached[k] = (run.x.tobytes(), f[k], g[k], margins[k], jacobians[k])
    active = list(range(len(runs)))
    while active:
        requests = [(k, mode) for k in active if abs(mode := runs[k].step()) == 1]
        active = [k for k, _ in requests]
        fresh = [k for k in active if cached[k][0] != runs[k].x.tobytes()]
        if fresh:
            values, gradients, margins, jacobians = evaluate(np.stack([runs[k].x
                                                                       for k in fresh]))
            f, g = objective(values, gradients, references[fresh])
            for i, k in enumerate(fresh):
                cached[k] = (runs[k].x.tobytes(), f[i], g[i], margins[i], jacobians[i])
        for k, mode in requests:
            _, fk, gk, mk, jk = cached[k]
            run = runs[k]
            if mode == 1:
                run.fx = float(fk)
                run.d[:] = mk
            else:
                run.g = gk.copy()
                run.C[:] = jk
    return np.stack([run.x for run in runs])


def _best_addition(platform: Platform, information: FloatArray, n_after: int, criterion: str,
                   starts: FloatArray, box: FloatArray) -> FloatArray:
    """The SQP addition step.  SLSQP works on dimensionless variables (positions over the
    length scale, angles in rad), dimensionless margins and a normalized objective (log det
    minus its value at the start; other criteria divided by theirs), so its finite-difference
    steps and absolute tolerances mean the same on a 1 mm stage and on a 10 m simulator.

    All starts run in lockstep (:func:`_lockstep_slsqp`): one batched evaluation of the
    criterion, the margins and their finite differences per round for every run that asks
    for one, instead of one small call per run (3-4x less time on issue 18's shapes)."""
    scale = np.array([platform.length_scale_m] * 3 + [1.0] * 3)
    evaluate = _StencilEvaluator(platform, information, n_after, criterion, scale)
    # the criterion at every start in one batched call, then SLSQP from the best
    # 1 / SQP_STARTS_FRACTION of them (every start by default: fewer lose log det, see there)
    start_values = evaluate.criterion_at(starts)
    keep = max(SQP_STARTS_MIN, len(starts) // SQP_STARTS_FRACTION)
    order = np.argsort(np.where(np.isfinite(start_values), -start_values, np.inf))[:keep]
    usable = np.isfinite(start_values[order]) & ((criterion == "D") | (start_values[order] != 0))
    order = order[usable]
    if order.size:
        ends = _lockstep_slsqp(evaluate, starts[order] / scale, start_values[order],
                               box[:, 0] / scale, box[:, 1] / scale, maxiter=60, ftol=1e-10
                               ) * scale
        end_values = np.where(platform.is_feasible(ends), evaluate.criterion_at(ends), -np.inf)
        if np.isfinite(end_values).any():
            return ends[int(np.argmax(end_values))]
    # every SQP run ended infeasible: keep the best feasible start
    return starts[int(np.argmax(start_values))]


def continuous_detmax(
    platform: Platform,
    n: int = 18,
    criterion: str = "O1",
    seed: int = 0,
    n_starts: int = 40,
    max_iterations: int = 100,
    show_progress: bool | None = None,
    patience: int = SQP_PATIENCE,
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
    iterations = rejected = 0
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
            rejected += 1
            if rejected >= patience:  # Daney's rule is patience 1
                break
        else:
            rejected = 0
    value = float(criterion_values(information[None], n, criterion)[0])
    return ContinuousDesign(poses=poses, criterion=criterion, value=value,
                            log_det=log_det(information), iterations=iterations,
                            seconds=time.perf_counter() - start_time, history=history)
