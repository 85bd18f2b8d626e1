r"""Designs for the information the GLS estimator really has (not the block-diagonal surrogate).

A measured pose enters all six leg constraints, so with the joint estimator of
:mod:`gough_pin.calibration.identification` candidate :math:`k` contributes
:math:`J_k^TV_k^{-1}J_k` (rank six, full 42x42: cross-leg terms) instead of six independent
rank-one blocks.  With the whitened factor :math:`A_k = L_k^{-1}J_k` (:math:`V_k = L_kL_k^T`),

.. math::  M(w) = \sum_k w_k A_k^TA_k, \qquad d_k(w) = \mathrm{tr}(A_k M^{-1} A_k^T),

the Kiefer-Wolfowitz theorem holds as before (:math:`\max_k d_k \ge p = 42`, equality at the
D-optimum, efficiency :math:`\ge p/\max_k d_k`).

* **Relaxation**: Titterington's multiplicative algorithm :math:`w_k \leftarrow w_k d_k / p`
  (monotone in :math:`\log\det M`) with Harman and Pronzato's (2007) elimination of
  candidates that cannot support the optimum, stopped when
  :math:`\max_k d_k \le p(1 + \text{tol})`;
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
    r"""Multiplicative D-optimal weights (module docstring), with the Harman-Pronzato
    elimination: a candidate whose variance falls below
    :math:`h = p(1 + \epsilon/2 - \sqrt{\epsilon(4 + \epsilon - 4/p)}/2)`,
    :math:`\epsilon = \max_k d_k / p - 1`, supports no D-optimal design and is dropped (its
    weight stays zero).  The stop test and the certificate use every candidate."""
    if candidates.size == 0:
        raise DesignError("the candidate set is empty")
    w = np.full(candidates.size, 1.0 / candidates.size)
    if not np.isfinite(log_det(candidates.information(w))):
        raise DesignError("the candidates cannot identify the parameters: even all of them "
                          "together give a singular information matrix")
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
