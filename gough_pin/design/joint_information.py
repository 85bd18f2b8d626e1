r"""Designs for the information the GLS estimator really has (not the block-diagonal surrogate).

A measured pose enters all six leg constraints, so with the joint estimator of
:mod:`gough_pin.calibration.identification` candidate :math:`k` contributes
:math:`J_k^TV_k^{-1}J_k` (rank six, full 42x42: cross-leg terms) instead of six independent
rank-one blocks.  With the whitened factor :math:`A_k = L_k^{-1}J_k` (:math:`V_k = L_kL_k^T`),

.. math::  M(w) = \sum_k w_k A_k^TA_k, \qquad d_k(w) = \mathrm{tr}(A_k M^{-1} A_k^T),

the Kiefer-Wolfowitz theorem holds as before (:math:`\max_k d_k \ge p = 42`, equality at the
D-optimum, efficiency :math:`\ge p/\max_k d_k`).

* **Relaxation**: Newton's method on a working set of candidates (gradient :math:`d_k`,
  Hessian :math:`-\lVert A_k M^{-1} A_l^T \rVert_F^2`), falling back to Titterington's
  multiplicative algorithm :math:`w_k \leftarrow w_k d_k / p` (monotone in
  :math:`\log\det M`) with Harman and Pronzato's (2007) elimination of candidates that cannot
  support the optimum; both stop when :math:`\max_k d_k \le p(1 + \text{tol})`;
  cvxpy's ``log_det`` of the 42x42 affine matrix is the independent reference in the tests.
* **Exact design**: DETMAX with rank-six updates,
  :math:`\log\det(M \pm A^TA) = \log\det M + \log\det(I_6 \pm A M^{-1} A^T)`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gough_pin.calibration.identification import pose_covariances
from gough_pin.calibration.jacobian import leg_jacobians, pose_major_rows
from gough_pin.calibration.simulation import PAPER_NOISE, NoiseModel
from gough_pin.errors import DesignError, SolverError
from gough_pin.geometry import N_PARAMETERS, Geometry
from gough_pin.pose import FloatArray

P = N_PARAMETERS


@dataclass(frozen=True)
class JointCandidateSet:
    """Candidates and their whitened factors :math:`A_k` ``(K, r, p)`` (the hexapod's pose
    rows: ``(K, 6, 42)``).  Nothing below depends on where the factors come from: a measuring
    device's forward-method rows (:mod:`gough_pin.design.device_information`) or a serial
    arm's regressor use the same relaxation, certificate and DETMAX."""

    poses: FloatArray
    factors: FloatArray

    @property
    def parameters(self) -> int:
        r""":math:`p`, the Kiefer-Wolfowitz bound :math:`\max_k d_k \ge p`."""
        return int(self.factors.shape[2])

    @classmethod
    def from_poses(cls, geometry: Geometry, poses: FloatArray, noise: NoiseModel = PAPER_NOISE
                   ) -> JointCandidateSet:
        rows = pose_major_rows(leg_jacobians(geometry, poses))  # (K, 6, 42)
        whitening = np.linalg.inv(np.linalg.cholesky(pose_covariances(geometry, poses, noise)))
        return cls(poses=poses, factors=whitening @ rows)

    @property
    def size(self) -> int:
        return int(self.poses.shape[0])

    def information(self, weights: FloatArray) -> FloatArray:
        r""":math:`M(w) = \sum_k w_k A_k^T A_k` (one BLAS product of the stacked rows)."""
        stacked = self.factors.reshape(-1, self.parameters)
        row_weights = np.repeat(np.asarray(weights, dtype=float), self.factors.shape[1])
        return (stacked * row_weights[:, None]).T @ stacked

    def information_of(self, indices: np.ndarray) -> FloatArray:
        rows = self.factors[np.asarray(indices, dtype=int)].reshape(-1, self.parameters)
        return rows.T @ rows

    def variances(self, inverse: FloatArray) -> FloatArray:
        r""":math:`d_k = \mathrm{tr}(A_k M^{-1} A_k^T)` for the inverse :math:`M^{-1}`."""
        stacked = self.factors.reshape(-1, self.parameters)
        return np.einsum("ia,ia->i", stacked @ inverse, stacked).reshape(
            self.size, -1).sum(axis=1)


def log_det(information: FloatArray) -> float:
    sign, value = np.linalg.slogdet(information)
    return float(value) if sign > 0 else -np.inf


@dataclass(frozen=True)
class JointDesign:
    """D-optimal weights on a joint candidate set and their certificate."""

    weights: FloatArray
    log_det: float
    max_variance: float
    iterations: int

    parameters: int = P

    @property
    def efficiency_bound(self) -> float:
        return self.parameters / self.max_variance


def solve_d_optimal_joint(candidates: JointCandidateSet, tolerance: float = 1e-5,
                          max_iterations: int = 100_000) -> JointDesign:
    r"""D-optimal weights certified by Kiefer-Wolfowitz (:math:`\max_k d_k \le p(1 +
    \text{tol})`): :func:`_newton_d_optimal` (second order on a working set), with the
    multiplicative algorithm as the fallback if it stalls."""
    if candidates.size == 0:
        raise DesignError("the candidate set is empty")
    w = np.full(candidates.size, 1.0 / candidates.size)
    if not np.isfinite(log_det(candidates.information(w))):
        raise DesignError("the candidates cannot identify the parameters: even all of them "
                          "together give a singular information matrix")
    design = _newton_d_optimal(candidates, w, tolerance)
    if design is not None:
        return design
    return _multiplicative_d_optimal(candidates, w, tolerance, max_iterations)


#: Multiplicative steps before the Newton working set is chosen.
NEWTON_WARM_START = 20
NEWTON_MAX_ITERATIONS = 1000


def _newton_d_optimal(candidates: JointCandidateSet, w: FloatArray, tolerance: float
                      ) -> JointDesign | None:
    r"""Newton's method on a working set of candidates, ``None`` if it does not certify.

    With :math:`G_{kl} = A_k M^{-1} A_l^T`, the gradient of :math:`\log\det M(w)` is
    :math:`d_k` and its Hessian :math:`-\lVert G_{kl} \rVert_F^2`.  The working set starts as
    the :math:`3p` heaviest candidates after a few multiplicative steps; each iteration adds
    the worst violators of :math:`d_k \le p`, solves the equality-constrained Newton system
    on the set (the simplex's :math:`\sum w = 1`), and takes the longest step (halved until
    :math:`\log\det` increases) whose weights, clipped at zero, stay on the simplex."""
    factors = candidates.factors
    k_count, rows, p = factors.shape
    for _ in range(NEWTON_WARM_START):
        d = candidates.variances(np.linalg.inv(candidates.information(w)))
        w = w * d / p
        w /= w.sum()
    keep = np.argsort(-w)[:min(k_count, 3 * p)]
    w = np.zeros(k_count)
    w[keep] = 1.0 / len(keep)
    current = log_det(candidates.information(w))
    if not np.isfinite(current):
        return None
    for iteration in range(1, NEWTON_MAX_ITERATIONS + 1):
        inverse = np.linalg.inv(candidates.information(w))
        d = candidates.variances(inverse)
        if d.max() <= p * (1.0 + tolerance):
            return JointDesign(weights=w, log_det=current, max_variance=float(d.max()),
                               iterations=iteration, parameters=p)
        working = w > 0
        worst = np.argsort(-d)[:max(10, p // 2)]
        working[worst[d[worst] > p]] = True
        index = np.flatnonzero(working)
        stacked = factors[index].reshape(-1, p)
        blocks = (stacked @ inverse @ stacked.T).reshape(len(index), rows, len(index), rows)
        hessian = -(blocks**2).sum(axis=(1, 3))
        m = len(index)
        kkt = np.zeros((m + 1, m + 1))
        kkt[:m, :m] = hessian - 1e-12 * abs(np.trace(hessian)) / m * np.eye(m)
        kkt[:m, m] = kkt[m, :m] = 1.0
        step = np.linalg.lstsq(kkt, np.concatenate([-d[index], [0.0]]), rcond=None)[0][:m]
        length = 1.0
        while length > 1e-10:
            trial = w.copy()
            trial[index] = np.clip(w[index] + length * step, 0.0, None)
            trial /= trial.sum()
            value = log_det(candidates.information(trial))
            if value > current:
                break
            length /= 2.0
        else:
            trial = w * d / p  # no Newton progress: one multiplicative step
            trial /= trial.sum()
            value = log_det(candidates.information(trial))
            if not value > current:
                return None
        w, current = trial, value
        w[w < 1e-14 * w.max()] = 0.0
        w /= w.sum()
    return None


def _multiplicative_d_optimal(candidates: JointCandidateSet, w: FloatArray, tolerance: float,
                              max_iterations: int) -> JointDesign:
    r"""Multiplicative D-optimal weights (module docstring), with the Harman-Pronzato
    elimination: a candidate whose variance falls below
    :math:`h = p(1 + \epsilon/2 - \sqrt{\epsilon(4 + \epsilon - 4/p)}/2)`,
    :math:`\epsilon = \max_k d_k / p - 1`, supports no D-optimal design and is dropped (its
    weight stays zero).  The stop test and the certificate use every candidate."""
    d = np.zeros(candidates.size)
    p = candidates.parameters
    for iteration in range(1, max_iterations + 1):
        d = candidates.variances(np.linalg.inv(candidates.information(w)))
        if d.max() <= p * (1.0 + tolerance):
            return JointDesign(weights=w, log_det=log_det(candidates.information(w)),
                               max_variance=float(d.max()), iterations=iteration,
                               parameters=p)
        epsilon = d.max() / p - 1.0
        threshold = p * (1.0 + epsilon / 2.0 - np.sqrt(epsilon * (4.0 + epsilon - 4.0 / p))
                         / 2.0)
        w = np.where(d < threshold, 0.0, w * d / p)
        w /= w.sum()
    raise SolverError(f"the joint multiplicative D-optimal solver did not certify in "
                      f"{max_iterations} iterations (max variance / {p} = {d.max() / p:.6g})")


def detmax_joint(candidates: JointCandidateSet, start: np.ndarray, allow_repeats: bool = False,
                 max_iterations: int = 500) -> np.ndarray:
    """DETMAX on the joint information with rank-six updates (module docstring)."""
    design = [int(k) for k in start]
    information = candidates.information_of(np.array(design))
    if not np.isfinite(log_det(information)):
        raise DesignError("the starting design is singular: it cannot identify the parameters")
    eye = np.eye(candidates.factors.shape[1])
    for _ in range(max_iterations):
        inverse = np.linalg.inv(information)
        projected = candidates.factors @ inverse @ candidates.factors.transpose(0, 2, 1)
        gains = np.linalg.slogdet(eye + projected)[1]
        if not allow_repeats:
            gains[design] = -np.inf
        added = int(np.argmax(gains))
        enlarged = information + candidates.factors[added].T @ candidates.factors[added]
        inverse = np.linalg.inv(enlarged)
        members = np.array(design + [added])
        rows = candidates.factors[members]
        sign, losses = np.linalg.slogdet(eye - rows @ inverse @ rows.transpose(0, 2, 1))
        losses = np.where(sign > 0, losses, -np.inf)
        removed = int(np.argmax(losses))  # the removal that hurts least
        if removed == len(design):  # the point just added goes again: a local optimum
            break
        design = [int(k) for k in np.delete(members, removed)]
        information = enlarged - rows[removed].T @ rows[removed]
    return np.sort(np.array(design))
