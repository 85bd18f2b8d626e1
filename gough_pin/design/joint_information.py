r"""Candidates for the information the GLS estimator really has (not the block-diagonal surrogate).

A measured pose enters all six leg constraints, so with the joint estimator of
:mod:`gough_pin.calibration.identification` candidate :math:`k` contributes
:math:`J_k^TV_k^{-1}J_k` (rank six, full 42x42: cross-leg terms) instead of six independent
rank-one blocks.  With the whitened factor :math:`A_k = L_k^{-1}J_k` (:math:`V_k = L_kL_k^T`),

.. math::  M(w) = \sum_k w_k A_k^TA_k, \qquad d_k(w) = \mathrm{tr}(A_k M^{-1} A_k^T),

the block-factor form of :mod:`gough_pin.design.information`.  Everything else is written once
for that form: the relaxation (:func:`gough_pin.design.approximate.solve_d_optimal_joint`:
Newton on a working set, the multiplicative algorithm as fallback: the one relaxation solver
family, whose per-leg block-diagonal case is a fast path of the same code), DETMAX with
rank-six updates (:func:`gough_pin.design.exact.detmax`) and the certificate
(:func:`gough_pin.design.certificate.assemble_certificate`).  The names below are kept for
the modules, notebooks and benchmarks that import them from here; no solver lives here.
"""

from __future__ import annotations

import numpy as np

from gough_pin.design.approximate import JointDesign, solve_d_optimal_joint
from gough_pin.design.exact import detmax
from gough_pin.design.information import BlockFactorSet, log_det
from gough_pin.kinematics.geometry import Geometry
from gough_pin.measurement.covariance import pose_covariances
from gough_pin.measurement.jacobian import leg_jacobians, pose_major_rows
from gough_pin.measurement.simulation import PAPER_NOISE, NoiseModel
from gough_pin.pose import FloatArray

__all__ = ["JointCandidateSet", "JointDesign", "detmax_joint", "log_det",
           "solve_d_optimal_joint", "whitened_rows"]


def whitened_rows(geometry: Geometry, poses: FloatArray, noise: NoiseModel = PAPER_NOISE
                  ) -> FloatArray:
    r"""``(K, 6, 42)`` rows :math:`F_k = L_k^{-1} J_k`: the pose's six constraint rows
    (:math:`J_k`, each leg's row in its 7 columns) whitened by the Cholesky factor of their
    covariance :math:`V_k = L_kL_k^T` under the noise (the measured pose enters all six legs,
    :func:`~gough_pin.measurement.covariance.pose_covariances`), so that
    :math:`\sum_k F_k^TF_k` is the information the joint (GLS) fit has, in m⁻² like a prior
    precision :math:`S^{-2}`.  The factors of :meth:`JointCandidateSet.from_poses` and the
    rows of the Bayesian design (:mod:`gough_pin.design.bayesian`)."""
    rows = pose_major_rows(leg_jacobians(geometry, poses))  # (K, 6, 42) [m]
    whitening = np.linalg.inv(np.linalg.cholesky(pose_covariances(geometry, poses, noise)))
    return whitening @ rows


class JointCandidateSet(BlockFactorSet):
    """Candidates and their whitened factors :math:`A_k` ``(K, r, p)`` (the hexapod's pose
    rows: ``(K, 6, 42)``)."""

    @classmethod
    def from_poses(cls, geometry: Geometry, poses: FloatArray, noise: NoiseModel = PAPER_NOISE
                   ) -> JointCandidateSet:
        """The candidates ``poses (K, 6)`` with their :func:`whitened_rows` as factors."""
        return cls(poses=poses, factors=whitened_rows(geometry, poses, noise))


def detmax_joint(candidates: BlockFactorSet, start: np.ndarray, allow_repeats: bool = False,
                 max_iterations: int = 500) -> np.ndarray:
    """DETMAX (simple exchange, rank-r updates) on block factors: the indices, sorted."""
    return detmax(candidates, start, "D", allow_repeats, max_iterations,
                  max_excursion=1).indices
