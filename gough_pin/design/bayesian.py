r"""Bayesian D-optimal designs: plan the poses for what the prior does not already know.

The MAP fit (:mod:`gough_pin.calibration.identification`) has the posterior precision

.. math::  B = \sum_{k \in \text{design}} F_k^T F_k + P, \qquad P = S^{-2}
           \;(\text{or } C^{-1} \text{ after a calibration}),

with :math:`F_k = L_k^{-1}J_k` ``(6, 42)`` the Jacobian rows of pose :math:`k` (Daney's eq. 6,
placed in their leg's 7 columns) whitened by the Cholesky factor of their noise covariance
:math:`V_k = L_kL_k^T` (the *whitened* rows: unit noise, the units in which :math:`P = S^{-2}`
adds to the data information; :math:`B^{-1}` is then the GLS posterior covariance).
Bayesian D maximises :math:`\log\det B`, i.e. minimises the volume of the posterior
ellipsoid.  Where the prior already pins a combination (a small-stroke
rig), a plain D plan spends poses on it; Bayesian D does not.

* **Relaxation** (cvxpy, the reference): weights :math:`w \ge 0,\ \sum w = 1`, maximise the
  concave :math:`\phi(w) = \log\det(N\,M(w) + P)`, :math:`M(w) = \sum_k w_k F_k^TF_k`.  Its
  gradient is :math:`\partial\phi/\partial w_k = N d_k`, :math:`d_k = \mathrm{tr}(B^{-1}F_k^T
  F_k)`, so concavity gives the certified gap :math:`\phi^* - \phi(w) \le N(\max_k d_k -
  \sum_k w_k d_k)`; any exact N-pose design has :math:`\log\det B \le \phi^*`.
* **Exact design**: the rounded relaxation (or, with ``method="detmax"``, a greedy start:
  the prior makes :math:`B` invertible from the first pose), then the package's one DETMAX
  (:func:`gough_pin.design.exact.detmax`, with :math:`P` as its ``prior_information``):
  exchanges and excursions with the rank-six updates of the determinant lemma
  :math:`\log\det(A + F_k^TF_k) = \log\det A + \log\det(I_6 + F_k A^{-1}F_k^T)` and
  Woodbury's inverse, finished by Fedorov exchanges until no swap gains more than 1e-10 (a
  one-exchange optimum).

Sequential re-planning (:func:`prior_after`): after a calibration, the next poses are planned
at the calibrated geometry (``X.yaml`` beside ``X.report.json``) with the posterior as the
prior, :math:`P = C^{-1}` (eigenvalues of :math:`C` floored at 1e-12 of the largest so that a
singular covariance gives a large, finite precision).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

import cvxpy as cp
import numpy as np

from gough_pin.design.exact import detmax, greedy_design, round_weights
from gough_pin.design.information import BlockFactorSet, log_det
from gough_pin.design.joint_information import whitened_rows
from gough_pin.errors import DesignError, SolverError
from gough_pin.kinematics.geometry import N_PARAMETERS, Geometry, parameter_names
from gough_pin.kinematics.platform import Platform
from gough_pin.measurement.jacobian import leg_jacobians
from gough_pin.measurement.observability import block_observability
from gough_pin.measurement.prior import default_prior_std
from gough_pin.measurement.simulation import PAPER_NOISE, NoiseModel
from gough_pin.pose import FloatArray

CRITERION = "bayes-D"
#: Above this many candidates ``convex-detmax`` skips the cvxpy relaxation (greedy start).
MAX_CVXPY_CANDIDATES = 1000


def prior_precision(prior_std_m: FloatArray | None = None, covariance_m2: FloatArray | None = None
                    ) -> FloatArray:
    """:math:`P` ``(42, 42)`` [m⁻²]: :math:`S^{-2}` of a std vector, or the (regularised)
    inverse of a covariance."""
    if covariance_m2 is not None:
        c = np.asarray(covariance_m2, dtype=float)
        if c.shape != (N_PARAMETERS, N_PARAMETERS) or not np.all(np.isfinite(c)):
            raise DesignError(f"the prior covariance must be a finite {N_PARAMETERS} x "
                              f"{N_PARAMETERS} matrix [m²], got shape {c.shape}")
        values, vectors = np.linalg.eigh((c + c.T) / 2)
        if values.max() <= 0:
            raise DesignError("the prior covariance has no positive eigenvalue")
        values = np.maximum(values, 1e-12 * values.max())
        return (vectors / values) @ vectors.T
    if prior_std_m is None:
        raise DesignError("Bayesian D needs a prior: a std vector or a covariance")
    std = np.broadcast_to(np.asarray(prior_std_m, dtype=float), (N_PARAMETERS,))
    if not np.all(np.isfinite(std)) or np.any(std <= 0):
        raise DesignError(f"prior std must be finite and > 0 m, got min {std.min():g}")
    return np.diag(1.0 / std**2)


def posterior_log_det(rows: FloatArray, precision: FloatArray) -> float:
    """:math:`\\log\\det(\\sum_k F_k^TF_k + P)` of an exact design's rows ``(N, 6, 42)``."""
    return log_det(np.einsum("kia,kib->ab", rows, rows) + precision)


@dataclass(frozen=True)
class BayesianRelaxation:
    """Optimal weights of :math:`\\log\\det(N M(w) + P)`.

    Attributes:
        weights: ``(K,)`` summing to one.
        log_det: :math:`\\phi(w)`.
        gap_bound: certified :math:`\\phi^* - \\phi(w)` (module docstring), >= 0.
        solver: which solver.
    """

    weights: FloatArray
    log_det: float
    gap_bound: float
    solver: str


def relaxation_gap(rows: FloatArray, precision: FloatArray, weights: FloatArray, n: int
                   ) -> tuple[float, float]:
    """:math:`(\\phi(w), N(\\max_k d_k - \\sum_k w_k d_k))` of weights ``w``."""
    information = n * np.einsum("k,kia,kib->ab", weights, rows, rows) + precision
    inverse = np.linalg.inv(information)
    d = np.einsum("kia,ab,kib->k", rows, inverse, rows, optimize=True)
    return log_det(information), float(max(0.0, n * (d.max() - weights @ d)))


def solve_bayesian_relaxation(rows: FloatArray, precision: FloatArray, n: int
                              ) -> BayesianRelaxation:
    """cvxpy: maximise ``log_det(N M(w) + P)`` (affine in ``w`` plus a constant), in units
    whitened by :math:`T = (N M(u) + P)^{-1/2}` at the uniform design :math:`u` (Clarabel,
    then SCS)."""
    k = rows.shape[0]
    uniform = n * np.einsum("kia,kib->ab", rows, rows) / k + precision
    values, vectors = np.linalg.eigh(uniform)
    transform = (vectors * values**-0.5) @ vectors.T
    tr = np.einsum("ab,kib->kia", transform, rows)
    outer = np.einsum("kia,kib->abk", tr, tr).reshape(N_PARAMETERS**2, k)
    constant = transform @ precision @ transform
    w = cp.Variable(k, nonneg=True)
    matrix = cp.reshape(n * (outer @ w), (N_PARAMETERS, N_PARAMETERS), order="C") + constant
    problem = cp.Problem(cp.Maximize(cp.log_det((matrix + matrix.T) / 2)), [cp.sum(w) == 1])
    failures = []
    for name in ("CLARABEL", "SCS"):
        try:
            problem.solve(solver=name)
        except (cp.error.SolverError, ValueError) as exc:
            failures.append(f"{name}: {exc}")
            continue
        if problem.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) and w.value is not None:
            weights = np.clip(np.asarray(w.value, dtype=float), 0.0, None)
            weights /= weights.sum()
            value, gap = relaxation_gap(rows, precision, weights, n)
            return BayesianRelaxation(weights, value, gap, f"cvxpy/{name}")
        failures.append(f"{name}: status {problem.status}")
    raise SolverError(f"cvxpy could not solve the Bayesian D relaxation on {k} candidates "
                      f"({'; '.join(failures)})")


@dataclass(frozen=True)
class BayesianDesign:
    """An exact Bayesian D design on a candidate set.

    Attributes:
        indices: ``(N,)`` candidate indices.
        log_det: :math:`\\log\\det(\\sum F_k^TF_k + P)` [log m⁻⁸⁴].
        prior_log_det: :math:`\\log\\det P` (what the prior alone knows).
        relaxation: the relaxation (``None`` for the greedy start).
        history: log det along the DETMAX exchanges, starting with the start's.
    """

    indices: np.ndarray
    log_det: float
    prior_log_det: float
    relaxation: BayesianRelaxation | None
    history: list[float]

    @property
    def gain_over_prior(self) -> float:
        """:math:`\\log\\det B - \\log\\det P`: what the poses add (2x the information gain
        in nats)."""
        return self.log_det - self.prior_log_det


def bayesian_design(rows: FloatArray, precision: FloatArray, n: int,
                    method: str = "convex-detmax", allow_repeats: bool = False
                    ) -> BayesianDesign:
    """``method``: ``"convex-detmax"`` (relaxation, top-N rounding, DETMAX),
    ``"convex"`` (the rounding alone) or ``"detmax"`` (greedy start, DETMAX); above
    :data:`MAX_CVXPY_CANDIDATES` candidates ``convex-detmax`` starts greedy too (the 42 x 42
    log det cone grows with the candidates).  ``rows`` ``(K, r, 42)`` are the whitened
    :math:`F_k` (:func:`whitened_rows`); the rounding, greedy start and DETMAX are those of
    :mod:`gough_pin.design.exact`, with ``precision`` as the prior information."""
    if method not in ("convex-detmax", "convex", "detmax"):
        raise DesignError(f"Bayesian D supports the methods convex-detmax, convex and detmax; "
                          f"got {method!r}")
    if not allow_repeats and rows.shape[0] < n:
        raise DesignError(f"{n} distinct poses requested from {rows.shape[0]} candidates")
    # the candidates as block factors; DETMAX needs only their rows, not their poses
    candidates = BlockFactorSet(np.empty((rows.shape[0], 0)), rows)
    relaxation = None
    if method == "detmax" or (method == "convex-detmax" and rows.shape[0] > MAX_CVXPY_CANDIDATES):
        start = greedy_design(candidates, n, precision, allow_repeats)
    else:
        relaxation = solve_bayesian_relaxation(rows, precision, n)
        start = round_weights(relaxation.weights, n, allow_repeats)
    if method == "convex":
        indices = np.sort(start)
        value = posterior_log_det(rows[indices], precision)
        history = [value]
    else:
        exact = detmax(candidates, start, "D", allow_repeats, polish=True,
                       prior_information=precision)
        indices, value, history = exact.indices, exact.log_det, exact.history
    return BayesianDesign(indices, value, log_det(precision), relaxation, history)


@dataclass(frozen=True)
class AfterCalibration:
    """What a calibration report says for the next round: the calibrated geometry and the
    posterior covariance [m²]."""

    geometry: Geometry
    covariance_m2: FloatArray
    geometry_path: Path


def prior_after(report_path: str | os.PathLike[str]) -> AfterCalibration:
    """Read ``X.report.json`` (its ``covariance_m2``, or a forward-method report's geometry
    block) and ``X.yaml`` beside it (the calibrated geometry)."""
    from gough_pin.measurement.certificate_data import certificate_data, load_report

    path = Path(report_path)
    if not path.name.endswith(".report.json"):
        raise DesignError(f"--after {path}: expected the X.report.json that `gough-pin "
                          "calibrate --out X.urdf` writes")
    data = certificate_data(load_report(path))
    covariance = data.geometry_covariance_m2
    if list(data.names[:N_PARAMETERS]) != parameter_names():
        raise DesignError(f"--after {path}: the report's first {N_PARAMETERS} unknowns are not "
                          "the geometry's parameters")
    if covariance is None or covariance.shape != (N_PARAMETERS, N_PARAMETERS):
        raise DesignError(f"--after {path}: the report holds no {N_PARAMETERS} x "
                          f"{N_PARAMETERS} parameter covariance ('covariance_m2')")
    yaml_path = path.with_name(path.name[:-len(".report.json")] + ".yaml")
    if not yaml_path.is_file():
        raise DesignError(f"--after {path}: the calibrated geometry {yaml_path} beside it does "
                          "not exist")
    return AfterCalibration(Geometry.from_yaml(yaml_path), covariance, yaml_path)


def plan_bayesian(platform: Platform, n: int = 18, candidates: object = "corners",
                  method: str = "convex-detmax", seed: int = 0, allow_repeats: bool = False,
                  stroke_margin: float | None = None, noise: NoiseModel = PAPER_NOISE,
                  prior_std_m: FloatArray | None = None, covariance_m2: FloatArray | None = None
                  ):  # -> gough_pin.design.planner.Plan
    """A :class:`~gough_pin.design.planner.Plan` maximising :math:`\\log\\det(\\sum F_k^TF_k
    + P)` on the candidates; ``P`` from ``covariance_m2`` (a posterior), else ``prior_std_m``,
    else the geometry's tolerance (:func:`default_prior_std`).  Plan at the calibrated
    geometry by passing a platform built on it.  No Kiefer-Wolfowitz certificate (that is the
    plain D theorem); the relaxation's certified gap is in ``relaxation_solver``."""
    from gough_pin.design.planner import DEFAULT_STROKE_MARGIN, Plan, _checked_pool

    pool = _checked_pool(platform, n, candidates, method, seed, allow_repeats,
                         DEFAULT_STROKE_MARGIN if stroke_margin is None else stroke_margin)
    geometry = platform.geometry
    if covariance_m2 is None and prior_std_m is None:
        prior_std_m = default_prior_std(geometry)
    precision = prior_precision(prior_std_m, covariance_m2)
    start = time.perf_counter()
    rows = whitened_rows(geometry, pool.poses, noise)
    design = bayesian_design(rows, precision, n, method, allow_repeats)
    seconds = time.perf_counter() - start
    poses = pool.poses[design.indices]
    solver = "greedy + DETMAX" + (
        f" (no relaxation above {MAX_CVXPY_CANDIDATES} candidates)"
        if method != "detmax" else "") if design.relaxation is None else (
        f"{design.relaxation.solver}, relaxation log det {design.relaxation.log_det:.4f} "
        f"(certified gap <= {design.relaxation.gap_bound:.2g})")
    return Plan(poses=poses, readings=platform.inverse_kinematics(poses),
                candidate_indices=design.indices,
                weights=None if design.relaxation is None else design.relaxation.weights,
                observability=block_observability(leg_jacobians(geometry, poses)),
                certificate=None, method=method, criterion=CRITERION, seed=seed,
                candidates=pool, seconds=seconds, history=design.history,
                relaxation_solver=f"Bayesian D: posterior log det {design.log_det:.4f}, "
                f"{design.gain_over_prior:.4f} over the prior; {solver}")

