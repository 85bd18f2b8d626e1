"""Plan N measurement poses for a platform: candidates -> relaxation -> rounding -> DETMAX.

Methods:

* ``convex-detmax`` (default): D-optimal relaxation on the candidates, rounded to N poses
  (the N largest weights; Pukelsheim's efficient rounding when repeats are allowed), DETMAX
  refinement with the chosen criterion, finished by Fedorov exchanges (D/O1);
* ``convex``: the rounding alone;
* ``detmax``: the paper's exchange algorithm from N random candidates (greedy baseline);
* ``sqp``: the paper's continuous DETMAX with SQP additions (no candidate set);
* ``random``: N random candidates (the baseline every plan should beat).

Every plan carries the Kiefer-Wolfowitz certificate of :mod:`gough_pin.design.certificate`.
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from gough_pin.design.approximate import solve_a_optimal_fast, solve_d_optimal_fast
from gough_pin.design.candidate_pool import Candidates
from gough_pin.design.candidate_specs import UNION, parse_candidates_spec
from gough_pin.design.candidates import poses_from_csv, readings_from_csv
from gough_pin.design.certificate import Certificate, assemble_certificate
from gough_pin.design.continuous_certificate import (
    continuous_bound,
    maximize_variance,
    variance_at,
    with_proven_bound,
)
from gough_pin.design.criteria import check_criterion, get_criterion
from gough_pin.design.exact import detmax, round_weights
from gough_pin.design.information import BlockFactorSet, CandidateSet, log_det
from gough_pin.design.joint_information import (
    JointCandidateSet,
    JointDesign,
    detmax_joint,
    solve_d_optimal_joint,
)
from gough_pin.design.proven_bound import JointVariance, PerLegVariance
from gough_pin.design.relaxation import ApproximateDesign, solve_relaxation
from gough_pin.design.sqp import continuous_detmax
from gough_pin.design.vertices import vertex_poses
from gough_pin.errors import DesignError, SolverError
from gough_pin.io.csv_table import SI, Units
from gough_pin.kinematics.geometry import PARAMETERS_PER_LEG
from gough_pin.kinematics.platform import Platform
from gough_pin.kinematics.workspace_sampling import random_feasible_poses
from gough_pin.measurement.accuracy import workspace_weights
from gough_pin.measurement.devices import Device
from gough_pin.measurement.identifiability import IdentifiabilityReport, identifiability
from gough_pin.measurement.jacobian import leg_jacobians
from gough_pin.measurement.observability import Observability, block_observability
from gough_pin.measurement.prior import default_prior_std
from gough_pin.measurement.simulation import PAPER_NOISE, NoiseModel
from gough_pin.pose import FloatArray

METHODS = ("convex-detmax", "convex", "detmax", "sqp", "random")
#: Above this many candidates the relaxation uses the dedicated solver instead of cvxpy.
CVXPY_MAX_CANDIDATES = 1000


#: Default stroke-end safety margin of the corner candidates, as a fraction of the stroke
#: (0.9 mm on the bundled 180 mm stroke): no leg is driven onto its hard stop.  Measured cost
#: on the bundled platform (18 poses, 1000 trials, GLS): mean parameter error +2.3 % at 0.5 %,
#: +4.0 % at 1 %, +9.5 % at 2 %, +32 % at 5 % (``python benchmarks/bench_margin.py``).
DEFAULT_STROKE_MARGIN = 0.005


def make_candidates(platform: Platform, spec: str | os.PathLike[str] | FloatArray = "corners",
                    seed: int = 0, stroke_margin: float = DEFAULT_STROKE_MARGIN,
                    units: Units = SI) -> Candidates:
    """A spec of the candidate registry (:mod:`gough_pin.design.candidate_specs`:
    ``"corners"``, ``"boundary"``, ``"vertices"``, ``"random:K"``, any registered generator,
    a CSV path), an array of poses, or a union of specs joined by ``+`` (e.g.
    ``"corners+random:10000"``) -> feasible candidates.  The corners keep
    ``stroke_margin`` (a fraction of the stroke) from the stroke ends; a CSV's unitless
    columns are in ``units`` (:mod:`gough_pin.io.csv_table`)."""
    if isinstance(spec, str) and UNION in spec:
        parts = [make_candidates(platform, term.text, seed=seed, stroke_margin=stroke_margin,
                                 units=units)
                 for term in parse_candidates_spec(spec)]  # every term checked first
        stacked = np.vstack([part.poses for part in parts])
        scale = np.array([platform.length_scale_m] * 3 + [1.0] * 3)
        _, first = np.unique(np.round(stacked / scale, 9), axis=0, return_index=True)
        keep = np.sort(first)  # the first occurrence of each pose, in the given order
        duplicates = stacked.shape[0] - keep.size
        return Candidates(stacked[keep], " + ".join(part.description for part in parts)
                          + (f" ({duplicates} duplicates removed)" if duplicates else ""),
                          sum(part.dropped_infeasible for part in parts))
    if isinstance(spec, np.ndarray):
        poses, description = np.asarray(spec, dtype=float), f"{len(spec)} given poses"
    else:  # one term of the registry's spec language (gough_pin.design.candidate_specs)
        (term,) = parse_candidates_spec(str(spec))
        if term.is_file:
            path = term.argument
            poses, description = poses_from_csv(path, units), f"file {path}"
            readings = readings_from_csv(path, units)
            if readings is not None:  # measured rows: the robot was commanded by these
                poses = _nominal_poses_of(platform, readings, poses)
                description += " (nominal poses of its readings)"
        else:
            generator = term.generator
            made = generator.make(platform, term.argument, seed=seed,
                                  stroke_margin=stroke_margin)
            if generator.feasible_by_construction:
                return made
            poses, description = np.asarray(made.poses, dtype=float), made.description
    poses = _onto_stroke_ends(platform, poses)
    report = platform.feasibility(poses)
    feasible = report.feasible
    if not feasible.any():
        raise DesignError(f"no feasible candidate among the {len(poses)} of {description} "
                          f"(pose 0: {'; '.join(report.violations(0)[:2])})")
    dropped = int((~feasible).sum())
    if dropped:
        first = int(np.flatnonzero(~feasible)[0])
        description += (f", {dropped} infeasible dropped (pose {first}: "
                        f"{report.violations(first)[0]})")
    return Candidates(poses[feasible], description, dropped)


#: Given poses (e.g. measured ones) whose readings overshoot a stroke end by at most this
#: fraction of the stroke are moved onto the stroke end (pose noise, not a real overshoot).
CANDIDATE_READING_TOLERANCE = 1e-3


def _nominal_poses_of(platform: Platform, readings: FloatArray, guess: FloatArray
                      ) -> FloatArray:
    """The nominal model's poses at measured readings (clipped into the stroke: sensor
    noise), from the measured poses; rows that do not converge keep the measured pose.

    A measured pose belongs to the real robot, which differs from the drawing by the very
    errors being calibrated (mm): as a nominal candidate it may read beyond the stroke.  The
    readings that were commanded are what the next experiment can repeat."""
    low, high = platform.geometry.reading_range
    result = platform.solve_forward_batch(np.clip(readings, low, high), guess=guess)
    return np.where(result.converged[:, None], result.poses, guess)


def _onto_stroke_ends(platform: Platform, poses: FloatArray) -> FloatArray:
    """Poses whose readings overshoot the stroke by at most
    :data:`CANDIDATE_READING_TOLERANCE` of it, moved by forward kinematics of the clipped
    readings (from the pose itself) onto the stroke end; the others unchanged."""
    low, high = platform.geometry.reading_range
    slack = CANDIDATE_READING_TOLERANCE * (high - low)
    readings = platform.inverse_kinematics(poses)
    over = ((readings < low) & (readings >= low - slack)) | (
        (readings > high) & (readings <= high + slack))
    rows = np.flatnonzero(over.any(axis=1))
    if rows.size == 0:
        return poses
    result = platform.solve_forward_batch(np.clip(readings[rows], low, high), guess=poses[rows])
    moved = poses.copy()
    ok = result.converged
    moved[rows[ok]] = result.poses[ok]
    return moved


@dataclass(frozen=True)
class Plan:
    """N poses to measure, with the evidence of how good they are.

    Attributes:
        poses: ``(N, 6)`` [m, rad].
        readings: ``(N, 6)`` nominal leg readings at those poses [m].
        candidate_indices: ``(N,)`` indices into the candidate set (``None`` for ``sqp``).
        weights: ``(K,)`` relaxation weights on the candidates (``None`` when not computed).
        observability: O1-O4, log det, A and E measures of the plan's Jacobian.
        certificate: Kiefer-Wolfowitz bounds (``None`` without candidates).
        method, criterion, seed, candidates: how the plan was made.
        seconds: planning time (candidate generation excluded).
        history: log det along the DETMAX (or SQP) exchanges.
        identifiability: what the plan can determine against the prior (the geometry's
            ``parameter_std_m`` or the default tolerance), under the paper's noise.
        relaxation_solver: which solver produced the relaxation (and the certificate's
            weights), e.g. after a fallback from the dedicated solver to cvxpy.
        device_kind: the measuring device planned for ("" for the pose instrument's
            inverse-method information).
    """

    poses: FloatArray
    readings: FloatArray
    candidate_indices: np.ndarray | None
    weights: FloatArray | None
    observability: Observability
    certificate: Certificate | None
    method: str
    criterion: str
    seed: int
    candidates: Candidates
    seconds: float
    history: list[float] = field(default_factory=list)
    identifiability: IdentifiabilityReport | None = None
    relaxation_solver: str = ""
    device_kind: str = ""

    @property
    def n(self) -> int:
        return int(self.poses.shape[0])

    def __repr__(self) -> str:
        return (f"Plan({self.n} poses, method={self.method!r}, criterion={self.criterion!r}, "
                f"log det {self.observability.log_det:.4f}"
                + ("" if self.certificate is None else
                   f", D-efficiency {self.certificate.exact_efficiency:.4f}") + ")")

    def to_dict(self, platform_source: str = "") -> dict[str, Any]:
        """The plan-file mapping (see :mod:`gough_pin.io.plan_file`)."""
        import cvxpy
        import pinocchio

        import gough_pin

        support = {} if self.weights is None else {
            str(int(k)): float(self.weights[k])
            for k in np.flatnonzero(self.weights > 1e-9 * self.weights.max())}
        return {
            "poses": self.poses.tolist(),
            "readings": self.readings.tolist(),
            "candidate_indices": None if self.candidate_indices is None
            else [int(k) for k in self.candidate_indices],
            "candidate_poses_count": int(self.candidates.poses.shape[0]),
            "weights": support,
            "observability": self.observability.as_dict(),
            "certificate": None if self.certificate is None else self.certificate.as_dict(),
            "history_log_det": [float(v) for v in self.history],
            "stroke_margin": self.candidates.stroke_margin,
            "identifiability": None if self.identifiability is None
            else self.identifiability.as_dict(),
            "provenance": {
                "platform": platform_source,
                "method": self.method,
                "criterion": self.criterion,
                "seed": self.seed,
                "n": self.n,
                "candidates": self.candidates.description,
                "candidates_dropped_infeasible": self.candidates.dropped_infeasible,
                "seconds": self.seconds,
                "relaxation_solver": self.relaxation_solver,
                "versions": {"gough_pin": gough_pin.__version__,
                             "pinocchio": pinocchio.__version__, "cvxpy": cvxpy.__version__,
                             "numpy": np.__version__},
            },
        }

    def summary(self) -> str:
        """A few lines for a terminal."""
        o = self.observability
        lines = [f"{self.n} poses by {self.method} ({self.criterion}) on "
                 f"{self.candidates.description}, {self.seconds:.2f} s",
                 f"  O1 {o.O1:.4g}  O2 {o.O2:.4g}  O3 {o.O3:.4g}  O4 {o.O4:.4g}  "
                 f"log det {o.log_det:.4f}"]
        if self.certificate is not None:
            c = self.certificate
            lines.append(f"  D-efficiency vs the relaxation {c.exact_efficiency:.4f}; vs the "
                         f"optimum over these candidates >= {c.exact_efficiency_bound:.4f} "
                         f"(relaxation certified >= {c.efficiency_bound:.6f}"
                         + (f", {self.relaxation_solver}" if self.relaxation_solver else "")
                         + ")")
            if np.isfinite(c.continuous_max_variance) or c.continuous_bound_proven:
                parameters = round(c.efficiency_bound * c.max_variance)  # p / max d * max d
                lines.append("  " + c.continuous_summary(parameters, not self.device_kind))
        if self.identifiability is not None:
            lines.append("  " + self.identifiability.summary().replace("\n", "\n  "))
        return "\n".join(lines)


def _checked_pool(platform: Platform, n: int,
                  candidates: str | os.PathLike[str] | FloatArray | Candidates, method: str,
                  seed: int, allow_repeats: bool, stroke_margin: float) -> Candidates:
    """Validate a plan request and make its candidates."""
    if method not in METHODS:
        raise DesignError(f"method must be one of {', '.join(METHODS)}; got {method!r}")
    if n < PARAMETERS_PER_LEG:
        raise DesignError(f"N = {n} poses cannot identify a leg's {PARAMETERS_PER_LEG} "
                          f"parameters: plan at least {PARAMETERS_PER_LEG} poses")
    pool = candidates if isinstance(candidates, Candidates) else make_candidates(
        platform, candidates, seed=seed, stroke_margin=stroke_margin)
    if isinstance(candidates, str) and candidates == "corners" and pool.poses.shape[0] < n:
        pool = with_vertices(platform, pool, n, seed, stroke_margin)
    if not allow_repeats and pool.poses.shape[0] < n and method != "sqp":
        raise DesignError(f"{n} distinct poses requested but only {pool.poses.shape[0]} "
                          f"feasible candidates in {pool.description}: add candidates (e.g. "
                          f"--candidates boundary, vertices or random:2000), use --method sqp, "
                          f"or {repeats_price(platform, pool, n, seed)}")
    return pool


def with_vertices(platform: Platform, pool: Candidates, n: int, seed: int,
                  stroke_margin: float) -> Candidates:
    """The corners ``pool``, too few for ``n`` poses, plus the vertices and edge points of
    the real feasible set (:mod:`gough_pin.design.vertices`), with a message saying so."""
    found = vertex_poses(platform, target=max(3 * n, 40), seed=seed, stroke_margin=stroke_margin)
    stacked = np.vstack([pool.poses, found.vertices, found.edges])
    scale = np.array([platform.length_scale_m] * 3 + [1.0] * 3)
    _, first = np.unique(np.round(stacked / scale, 6), axis=0, return_index=True)
    message = (f"{pool.description} too few for N = {n}: added {found.vertices.shape[0]} "
               f"vertices and {found.edges.shape[0]} edge points of the feasible set (six / "
               "five active constraints among reading bounds, pose limits and joint cones)")
    print(f"note: {message}", file=sys.stderr)
    return Candidates(stacked[np.sort(first)], message, pool.dropped_infeasible,
                      pool.stroke_margin)


def repeats_price(platform: Platform, pool: Candidates, n: int, seed: int) -> str:
    """What ``--allow-repeats`` costs here: the D-efficiency of the best repeats plan on
    ``pool`` against a distinct-pose plan on ``pool`` plus 2000 random feasible poses, both by
    relaxation, rounding and DETMAX (per-leg information)."""
    def best(poses: FloatArray, repeats: bool) -> float:
        rows = CandidateSet.from_poses(platform.geometry, poses)
        weights = relax(rows, "D").weights
        indices = detmax(rows, round_weights(weights, n, repeats), "D", repeats).indices
        return log_det(rows.information_of(indices))

    try:
        repeated = best(pool.poses, True)
        wider = np.vstack([pool.poses, random_feasible_poses(platform, 2000, seed=seed)])
        distinct = best(wider, False)
    except (DesignError, SolverError, np.linalg.LinAlgError) as exc:
        return f"--allow-repeats (its price could not be computed: {exc})"
    efficiency = float(np.exp((repeated - distinct) / (6 * PARAMETERS_PER_LEG)))
    return (f"--allow-repeats at a price: its best plan has D-efficiency {efficiency:.3g} "
            f"(log det {repeated:.4g}) against {distinct:.4g} for {n} distinct poses among "
            "these candidates plus 2000 random feasible ones")


def _block_design(rows: BlockFactorSet, n: int, method: str, seed: int,
                  allow_repeats: bool) -> tuple[JointDesign, np.ndarray, float, FloatArray]:
    """The exact design of a block-factor candidate set: relaxation, rounding (or a random
    start), DETMAX; returns the relaxation, the chosen indices, the planning time and
    :math:`M(w)^{-1}`."""
    start = time.perf_counter()
    relaxation = solve_d_optimal_joint(rows)
    if method in ("convex", "convex-detmax"):
        indices = round_weights(relaxation.weights, n, allow_repeats)
    else:
        rng = np.random.default_rng(seed)
        indices = np.sort(rng.choice(rows.size, n, replace=allow_repeats))
    if method in ("convex-detmax", "detmax"):
        indices = detmax_joint(rows, indices, allow_repeats)
    seconds = time.perf_counter() - start
    return relaxation, indices, seconds, np.linalg.inv(rows.information(relaxation.weights))


def _plan_joint(platform: Platform, n: int,
                candidates: str | os.PathLike[str] | FloatArray | Candidates, method: str,
                criterion: str, seed: int, allow_repeats: bool, stroke_margin: float,
                prove_bound_s: float = 0.0, noise: NoiseModel | None = None,
                continuous_certificate: bool = True) -> Plan:
    """:func:`plan` on the joint (GLS) information under ``noise`` (default the paper's):
    D criterion, candidate methods."""
    criterion = check_criterion(criterion)
    if criterion not in ("D", "O1") or method == "sqp":
        raise DesignError("planning on the joint information supports the D (O1) criterion "
                          "and the candidate methods (convex-detmax, convex, detmax, random)")
    pool = _checked_pool(platform, n, candidates, method, seed, allow_repeats, stroke_margin)
    noise = PAPER_NOISE if noise is None else noise
    joint = JointCandidateSet.from_poses(platform.geometry, pool.poses, noise)
    relaxation, indices, seconds, inverse = _block_design(joint, n, method, seed, allow_repeats)
    poses = pool.poses[indices]

    def joint_variance(candidate_poses: FloatArray) -> FloatArray:
        return JointCandidateSet.from_poses(platform.geometry, candidate_poses,
                                            noise).variances(inverse)

    bound = maximize_variance(platform, pool.poses, joint.variances(inverse), joint_variance,
                              stroke_margin=pool.stroke_margin) if continuous_certificate \
        else None
    certificate = assemble_certificate(joint, relaxation.weights, indices,
                                       None if bound is None else bound.max_variance,
                                       None if bound is None else bound.efficiency_bound)
    if prove_bound_s > 0 and bound is not None:
        certificate = with_proven_bound(
            certificate, platform, JointVariance(platform.geometry, inverse), joint_variance,
            bound, pool.stroke_margin, prove_bound_s)
    blocks = leg_jacobians(platform.geometry, poses)
    return Plan(poses=poses, readings=platform.inverse_kinematics(poses),
                candidate_indices=indices, weights=relaxation.weights,
                observability=block_observability(blocks), certificate=certificate,
                method=method, criterion=criterion, seed=seed, candidates=pool,
                seconds=seconds, identifiability=identifiability(
                    platform.geometry, poses, default_prior_std(platform.geometry), noise),
                relaxation_solver="joint information (multiplicative, KW-certified)")


def _plan_device(platform: Platform, n: int,
                 candidates: str | os.PathLike[str] | FloatArray | Candidates, method: str,
                 criterion: str, seed: int, allow_repeats: bool, stroke_margin: float,
                 device: Device, encoder_gains: bool, noise: NoiseModel | None,
                 continuous_certificate: bool = True, device_frame_unknown: bool = True,
                 targets_unknown: bool = True) -> Plan:
    """:func:`plan` for a measuring device (:mod:`gough_pin.design.device_information`): the
    forward-method information, D criterion, candidate methods, certified over the candidates
    and the continuous workspace."""
    from gough_pin.design.device_information import (
        DeviceRows,
        device_candidate_set,
        device_model,
    )
    from gough_pin.measurement.observability import observability

    criterion = check_criterion(criterion)
    if criterion not in ("D", "O1") or method == "sqp":
        raise DesignError("planning for a measuring device supports the D (O1) criterion and "
                          "the candidate methods (convex-detmax, convex, detmax, random)")
    pool = _checked_pool(platform, n, candidates, method, seed, allow_repeats, stroke_margin)
    factor_map = DeviceRows(device_model(platform.geometry, device, encoder_gains,
                                         device_frame_unknown, targets_unknown),
                            NoiseModel(distribution="gaussian") if noise is None else noise)
    rows = device_candidate_set(factor_map, pool.poses)
    p = rows.parameters
    if n * rows.factors.shape[1] < p:
        raise DesignError(f"N = {n} poses give {n * rows.factors.shape[1]} measurements for "
                          f"the {p} gauge-free unknowns of this device: plan at least "
                          f"{-(-p // rows.factors.shape[1])} poses")
    relaxation, indices, seconds, inverse = _block_design(rows, n, method, seed, allow_repeats)
    poses = pool.poses[indices]

    def variance(candidate_poses: FloatArray) -> FloatArray:
        return device_candidate_set(factor_map, candidate_poses).variances(inverse)

    continuous = float("nan")
    if continuous_certificate:
        continuous = maximize_variance(platform, pool.poses, rows.variances(inverse), variance,
                                       stroke_margin=pool.stroke_margin).max_variance
    certificate = assemble_certificate(rows, relaxation.weights, indices,
                                       continuous if continuous_certificate else None)
    stacked = rows.factors[indices].reshape(-1, p)
    return Plan(poses=poses, readings=platform.inverse_kinematics(poses),
                candidate_indices=indices, weights=relaxation.weights,
                observability=observability(stacked, n), certificate=certificate,
                method=method, criterion=criterion, seed=seed, candidates=pool,
                seconds=seconds, device_kind=device.kind,
                relaxation_solver=f"{device.kind} device information ({rows.factors.shape[1]} "
                f"{'rows' if device.records_are_poses else device.record_noun + 's'} per pose"
                f", {p} gauge-free unknowns; multiplicative, KW-certified)")


def _i_optimal_rows(platform: Platform, candidates: CandidateSet, seed: int) -> CandidateSet:
    """Rows :math:`\tilde g = Q_i^{-1/2} g` per leg (:mod:`gough_pin.measurement.accuracy`):
    A-optimal weights on them are I-optimal on the originals."""
    weights = workspace_weights(platform, seed=seed)
    transforms = []
    for q in weights:
        values, vectors = np.linalg.eigh(q + 1e-12 * np.trace(q) * np.eye(7))
        transforms.append(vectors @ np.diag(values ** -0.5) @ vectors.T)
    rows = np.einsum("iab,kib->kia", np.stack(transforms), candidates.rows)
    return CandidateSet(poses=candidates.poses, rows=rows)


def relax(candidate_set: CandidateSet, criterion: str = "D", solver: str = "auto"
          ) -> ApproximateDesign:
    """The relaxation: cvxpy for small sets, the dedicated solvers (D, A) for large ones.

    O1 is a monotone function of det, so O1 plans use the D relaxation; O3 = sqrt(lambda_min)
    is concave and its relaxation is the E problem; O2 = sigma_min / sigma_max is only
    quasi-concave and O4 = sigma_min^2 / sigma_max neither, so those two start from the D
    relaxation and rely on DETMAX.  E always uses cvxpy."""
    criterion = get_criterion(criterion).relaxation  # the registry's relaxation of each
    if solver == "auto":
        solver = "cvxpy" if (candidate_set.size <= CVXPY_MAX_CANDIDATES or criterion == "E") \
            else "fast"
    if solver == "fast":
        if criterion == "E":
            raise DesignError("the dedicated solvers handle the D and A criteria; use cvxpy "
                              "for E")
        try:
            return (solve_d_optimal_fast if criterion == "D" else solve_a_optimal_fast)(
                candidate_set)
        except SolverError as fast_failure:
            try:
                design = solve_relaxation(candidate_set, criterion)
            except SolverError as cvxpy_failure:
                raise SolverError(f"{fast_failure}; the cvxpy fallback failed too: "
                                  f"{cvxpy_failure}") from None
            return replace(design, solver=f"{design.solver} (fallback: the dedicated solver "
                           f"did not certify: {fast_failure})")
    if solver == "cvxpy":
        return solve_relaxation(candidate_set, criterion)
    raise DesignError(f"solver must be 'auto', 'cvxpy' or 'fast', got {solver!r}")


def plan(
    platform: Platform,
    n: int = 18,
    candidates: str | os.PathLike[str] | FloatArray | Candidates = "corners",
    method: str = "convex-detmax",
    criterion: str = "D",
    seed: int = 0,
    allow_repeats: bool = False,
    solver: str = "auto",
    n_starts: int = 40,
    stroke_margin: float = DEFAULT_STROKE_MARGIN,
    continuous_certificate: bool = True,
    information: str = "per-leg",
    device: Device | None = None,
    encoder_gains: bool = False,
    noise: NoiseModel | None = None,
    prove_bound_s: float = 0.0,
    device_frame_unknown: bool = True,
    targets_unknown: bool = True,
) -> Plan:
    """Plan ``n`` measurement poses (module docstring for the methods); ``stroke_margin``: the
    corner candidates' distance from the stroke ends, a fraction of the stroke;
    ``continuous_certificate``: also bound the efficiency over the continuous workspace
    (:mod:`gough_pin.design.continuous_certificate`, a few tenths of a second).  ``information``:
    ``"per-leg"`` (the block-diagonal surrogate, fast) or ``"joint"`` (what the GLS estimator
    has, :mod:`gough_pin.design.joint_information`; D/O1 only).  ``device``: plan for a
    measuring device (a :class:`~gough_pin.measurement.devices.PointsDevice` of tracker
    targets, or a pose device) with unknown frame (and targets, and ``encoder_gains``) on
    the forward-method information (:mod:`gough_pin.design.device_information`).
    ``prove_bound_s``: when positive, also *prove* an upper bound of the variance function
    over the continuous workspace by interval branch-and-bound within that many seconds
    (:mod:`gough_pin.design.proven_bound`; per-leg and joint information); without it the
    continuous figure is a local search's estimate.  ``noise``: the measurement noise the
    joint (``information="joint"``, also spelled ``"gls"``: the estimator it is the
    information of) and the device information are whitened with (default: the paper's; a
    device: gaussian); the per-leg plan is the paper's, on unweighted leg rows, and refuses
    one.  ``device_frame_unknown`` / ``targets_unknown``: which device unknowns the plan must
    determine (a device plan only)."""
    if device is not None:
        return _plan_device(platform, n, candidates, method, criterion, seed, allow_repeats,
                            stroke_margin, device, encoder_gains, noise, continuous_certificate,
                            device_frame_unknown, targets_unknown)
    if information in ("joint", "gls"):
        return _plan_joint(platform, n, candidates, method, criterion, seed, allow_repeats,
                           stroke_margin, prove_bound_s, noise, continuous_certificate)
    if information != "per-leg":
        raise DesignError(f"information must be 'per-leg' or 'joint' (= 'gls'), got "
                          f"{information!r}")
    if noise is not None:
        raise DesignError("the per-leg plan (the paper's) weighs every leg row alike: a noise "
                          "model does not enter it; plan on the joint (GLS) information "
                          "(information='joint') to weigh the rows by the noise")
    criterion = check_criterion(criterion)
    pool = _checked_pool(platform, n, candidates, method, seed, allow_repeats, stroke_margin)
    candidate_set = CandidateSet.from_poses(platform.geometry, pool.poses)
    start = time.perf_counter()
    rng = np.random.default_rng(seed)
    weights: FloatArray | None = None
    history: list[float] = []
    if method == "sqp":
        if criterion == "I":
            raise DesignError("the I criterion plans on candidates; use method convex-detmax "
                              "(or detmax) with criterion I, not sqp")
        result = continuous_detmax(platform, n, criterion=criterion, seed=seed,
                                   n_starts=n_starts)
        poses, indices, history = result.poses, None, result.history
    else:
        # I-optimality is A-optimality on rows transformed by Q_i^(-1/2) (calibration.accuracy)
        design_set, design_criterion = (_i_optimal_rows(platform, candidate_set, seed), "A") \
            if criterion == "I" else (candidate_set, criterion)
        if method in ("convex", "convex-detmax"):
            relaxation = relax(design_set, design_criterion, solver)
            weights = relaxation.weights
            indices = round_weights(weights, n, allow_repeats)
        else:
            indices = np.sort(rng.choice(candidate_set.size, n, replace=allow_repeats))
        if method in ("convex-detmax", "detmax"):
            exact = detmax(design_set, indices, design_criterion, allow_repeats,
                           polish=method == "convex-detmax")
            indices, history = exact.indices, exact.history
        poses = pool.poses[indices]
    seconds = time.perf_counter() - start
    blocks = leg_jacobians(platform.geometry, poses)
    d_weights, solver_name = (weights, relaxation.solver) if weights is not None and \
        criterion in ("D", "O1") else (None, "")
    if method == "sqp":  # not drawn from the candidates: certify against them plus its poses
        candidate_set = CandidateSet.from_poses(platform.geometry,
                                                np.vstack([pool.poses, poses]))
    if d_weights is None:  # the certificate needs the D-optimal weights: same solver choice
        d_relaxation = relax(candidate_set, "D", solver)
        d_weights, solver_name = d_relaxation.weights, d_relaxation.solver
    # sqp poses were appended to the candidates above: they are the certified design
    certified = indices if method != "sqp" else np.arange(pool.poses.shape[0],
                                                          candidate_set.size)
    bound = continuous_bound(platform, candidate_set, d_weights,
                             stroke_margin=pool.stroke_margin) if continuous_certificate else None
    certificate = assemble_certificate(
        candidate_set, d_weights, certified,
        None if bound is None else bound.max_variance,
        None if bound is None else bound.efficiency_bound)
    if bound is not None and prove_bound_s > 0:
        inverse = np.linalg.inv(candidate_set.information(d_weights))
        certificate = with_proven_bound(
            certificate, platform, PerLegVariance(platform.geometry, inverse),
            lambda x: variance_at(platform, inverse, x), bound, pool.stroke_margin,
            prove_bound_s)
    return Plan(
        poses=poses,
        readings=platform.inverse_kinematics(poses),
        candidate_indices=indices,
        weights=weights,
        observability=block_observability(blocks),
        certificate=certificate,
        method=method,
        criterion=criterion,
        seed=seed,
        candidates=pool,
        seconds=seconds,
        history=history,
        identifiability=identifiability(platform.geometry, poses,
                                        default_prior_std(platform.geometry)),
        relaxation_solver=solver_name,
    )
