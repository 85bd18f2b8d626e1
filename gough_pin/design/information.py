r"""Information matrices of candidate poses for the block-diagonal calibration Jacobian.

Candidate :math:`k` contributes one row :math:`g_{ki}^T` (Daney's eq. 6, 7 entries) to leg
:math:`i`'s Jacobian.  A design with weights :math:`w` has block-diagonal information matrix

.. math::  M(w) = \mathrm{diag}_i\, M_i(w), \qquad M_i(w) = \sum_k w_k\, g_{ki} g_{ki}^T,

so :math:`\log\det M = \sum_i \log\det M_i` and the variance function of the Kiefer-Wolfowitz
equivalence theorem is :math:`d_k(w) = \mathrm{tr}(M^{-1} J_k^TJ_k) = \sum_i g_{ki}^T M_i^{-1}
g_{ki}`, with :math:`\max_k d_k(w) \ge p = 42` and equality exactly at the D-optimum.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gough_pin.calibration.jacobian import leg_jacobians
from gough_pin.geometry import N_PARAMETERS, Geometry
from gough_pin.pose import FloatArray


@dataclass(frozen=True)
class CandidateSet:
    """Candidate poses and their Jacobian rows.

    Attributes:
        poses: ``(K, 6)`` candidate poses [m, rad].
        rows: ``(K, 6, 7)`` row of each leg's parameter Jacobian at each candidate [m].
    """

    poses: FloatArray
    rows: FloatArray

    @classmethod
    def from_poses(cls, geometry: Geometry, poses: FloatArray) -> CandidateSet:
        return cls(poses=poses, rows=leg_jacobians(geometry, poses).transpose(1, 0, 2).copy())

    @property
    def size(self) -> int:
        return self.poses.shape[0]

    def __repr__(self) -> str:
        return f"CandidateSet({self.size} poses)"

    def information(self, weights: FloatArray) -> FloatArray:
        """Per-leg information matrices ``(6, 7, 7)`` of weights ``(K,)`` (or counts)."""
        return np.einsum("k,kia,kib->iab", weights, self.rows, self.rows)

    def information_of(self, indices: np.ndarray) -> FloatArray:
        """Per-leg information ``(6, 7, 7)`` of an exact design (candidate indices, repeats ok)."""
        rows = self.rows[np.asarray(indices, dtype=int)]
        return np.einsum("kia,kib->iab", rows, rows)

    def variances(self, inverse_information: FloatArray, subset: np.ndarray | None = None
                  ) -> FloatArray:
        """Variance function ``d_k = sum_i g_ki^T M_i^{-1} g_ki`` for all (or ``subset``)."""
        rows = self.rows if subset is None else self.rows[subset]
        return np.einsum("kia,iab,kib->k", rows, inverse_information, rows, optimize=True)


def log_det(information: FloatArray) -> float:
    """:math:`\\log\\det M = \\sum_i \\log\\det M_i`; ``-inf`` when a block is singular."""
    sign, value = np.linalg.slogdet(information)
    if np.any(sign <= 0):
        return -np.inf
    return float(value.sum())


def normalized_log_det(information: FloatArray, n_poses: int) -> float:
    """:math:`\\log\\det(M/N)` of an exact design of ``n_poses`` (comparable to a weight design)."""
    return log_det(information) - N_PARAMETERS * np.log(n_poses)


def d_efficiency(log_det_design: float, log_det_reference: float) -> float:
    """D-efficiency :math:`\\exp((\\log\\det M - \\log\\det M_{ref})/p)`, p = 42."""
    return float(np.exp((log_det_design - log_det_reference) / N_PARAMETERS))

