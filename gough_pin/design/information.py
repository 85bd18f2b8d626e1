r"""The one information representation of every design: whitened block factors per candidate.

Candidate :math:`k` contributes a stack of whitened rows :math:`F_k` (``(r, p)``: six leg
constraints of a pose, :math:`3k` tracker coordinates, the six rows of a pose device, ...), so
a design with weights :math:`w` has information

.. math::  M(w) = \sum_k w_k F_k^TF_k, \qquad d_k(w) = \mathrm{tr}(F_k M^{-1} F_k^T),

and the Kiefer-Wolfowitz equivalence theorem holds (:math:`\max_k d_k \ge p`, equality at the
D-optimum, D-efficiency :math:`\ge p / \max_k d_k`).  :class:`BlockFactorSet` is that form;
every solver (:mod:`gough_pin.design.approximate`), DETMAX (:mod:`gough_pin.design.exact`) and
certificate (:mod:`gough_pin.design.certificate`) is written once against its methods.

**Per-leg fast path.**  With the block-diagonal surrogate of Daney's paper, pose :math:`k` gives
one row :math:`g_{ki}^T` (eq. 6, 7 entries) to leg :math:`i` only: :math:`F_k` is the
``(6, 42)`` block-diagonal matrix of the :math:`g_{ki}^T`, so :math:`M` is block diagonal,

.. math::  M(w) = \mathrm{diag}_i\, M_i(w), \qquad M_i(w) = \sum_k w_k\, g_{ki} g_{ki}^T,

:math:`\log\det M = \sum_i \log\det M_i` and :math:`d_k = \sum_i g_{ki}^T M_i^{-1} g_{ki}`.
:class:`CandidateSet` is that special case: it keeps :math:`M` as six ``7x7`` blocks
``(6, 7, 7)`` and computes every method blockwise (rank-one updates per leg); its
:attr:`~CandidateSet.factors` is the full ``(K, 6, 42)`` form, for reference computations.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from gough_pin.kinematics.geometry import N_PARAMETERS, Geometry
from gough_pin.pose import FloatArray

#: Candidates per chunk in the batched variance function (bounds the temporary memory).
CHUNK = 20000


def log_det(information: FloatArray) -> float:
    r""":math:`\log\det M` of a full ``(p, p)`` matrix or of a block-diagonal one given as its
    blocks ``(b, m, m)`` (the sum of the blocks' log-dets); ``-inf`` when not positive
    definite."""
    sign, value = np.linalg.slogdet(information)
    if np.any(sign <= 0):
        return -np.inf
    return float(np.sum(value))


def normalized_log_det(information: FloatArray, n_poses: int) -> float:
    """:math:`\\log\\det(M/N)` of an exact design of ``n_poses`` (comparable to a weight design)."""
    p = information.shape[-1] * (information.shape[0] if information.ndim == 3 else 1)
    return log_det(information) - p * np.log(n_poses)


def d_efficiency(log_det_design: float, log_det_reference: float,
                 parameters: int = N_PARAMETERS) -> float:
    """D-efficiency :math:`\\exp((\\log\\det M - \\log\\det M_{ref})/p)`."""
    return float(np.exp((log_det_design - log_det_reference) / parameters))


def leg_rank_gains(legs: FloatArray, inverse: FloatArray, sign: float = 1.0) -> FloatArray:
    r"""The determinant lemma on block-diagonal information, per leg (Sherman-Morrison):

    .. math::  \log\det(M \pm F_kF_k^T) - \log\det M
               = \sum_i \log(1 \pm g_{ki}^T M_i^{-1} g_{ki})

    for leg-major rows ``legs (6, n, 7)`` (:math:`g_{ki}`) and the blocks' inverses
    ``inverse (6, 7, 7)`` (:math:`M_i^{-1}`): ``(n,)``; for a removal (``sign < 0``),
    ``-inf`` where a block would not stay positive definite.  Used by
    :meth:`CandidateSet.rank_gains` (DETMAX) and by the SQP addition step's criterion
    (:mod:`gough_pin.design.sqp`)."""
    quad = ((legs @ inverse) * legs).sum(axis=2)  # (6, n)
    if sign > 0:
        return np.log1p(quad).sum(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(quad < 1 - 1e-12, np.log1p(-np.minimum(quad, 1 - 1e-12)),
                        -np.inf).sum(axis=0)


class BlockFactorSet:
    r"""Candidates and their whitened factors :math:`F_k` ``(K, r, p)`` (module docstring).

    Information matrices are ``(p, p)``.  Nothing here depends on where the factors come
    from: the hexapod's GLS pose rows, a measuring device's forward-method rows
    (:mod:`gough_pin.design.device_information`) or a serial arm's regressor."""

    #: ``True`` when :math:`M` is kept as per-leg blocks (:class:`CandidateSet`).
    block_diagonal = False

    def __init__(self, poses: FloatArray, factors: FloatArray) -> None:
        self.poses = poses
        self.factors = factors

    def __repr__(self) -> str:
        return (f"{type(self).__name__}({self.size} candidates, {self.rows_per_candidate} rows "
                f"each, {self.parameters} parameters)")

    @property
    def size(self) -> int:
        return int(self.poses.shape[0])

    @property
    def parameters(self) -> int:
        r""":math:`p`, the Kiefer-Wolfowitz bound :math:`\max_k d_k \ge p`."""
        return int(self.factors.shape[2])

    @property
    def rows_per_candidate(self) -> int:
        return int(self.factors.shape[1])

    def subset(self, indices: np.ndarray) -> BlockFactorSet:
        """The candidates ``indices`` as a set of the same kind."""
        index = np.asarray(indices, dtype=int)
        return BlockFactorSet(self.poses[index], self.factors[index])

    # --- information matrices -------------------------------------------------------------
    def information(self, weights: FloatArray) -> FloatArray:
        r""":math:`M(w) = \sum_k w_k F_k^T F_k` (one BLAS product of the stacked rows)."""
        root = np.sqrt(np.repeat(np.asarray(weights, dtype=float), self.rows_per_candidate))
        scaled = self.factors.reshape(-1, self.parameters) * root[:, None]  # weights >= 0
        return scaled.T @ scaled

    def information_of(self, indices: np.ndarray) -> FloatArray:
        """Information of an exact design (candidate indices, repeats counted)."""
        rows = self.factors[np.asarray(indices, dtype=int)].reshape(-1, self.parameters)
        return rows.T @ rows

    def outer_products(self) -> FloatArray:
        r""":math:`F_k^TF_k` of every candidate ``(K, p, p)`` (trial matrices of DETMAX)."""
        return self.factors.transpose(0, 2, 1) @ self.factors

    def eigenvalues(self, information: FloatArray) -> FloatArray:
        """Eigenvalues ``(..., p)`` of (batched) information matrices."""
        return np.linalg.eigvalsh(information)

    def log_det(self, information: FloatArray) -> float:
        return log_det(information)

    # --- the variance function and its Hessian -------------------------------------------
    def variances(self, kernel: FloatArray, subset: np.ndarray | None = None) -> FloatArray:
        r""":math:`\mathrm{tr}(F_k K F_k^T)` for every (or ``subset``) candidate; with
        :math:`K = M^{-1}` the variance function :math:`d_k`."""
        factors = self.factors if subset is None else self.factors[subset]
        stacked = factors.reshape(-1, self.parameters)
        return np.einsum("ia,ia->i", stacked @ kernel, stacked).reshape(
            factors.shape[0], -1).sum(axis=1)

    def pair_products(self, kernel_a: FloatArray, kernel_b: FloatArray, index: np.ndarray
                      ) -> FloatArray:
        r""":math:`\langle F_k K_a F_l^T, F_k K_b F_l^T\rangle_F` for ``k, l`` in ``index``
        (the Hessians of :mod:`gough_pin.design.approximate`)."""
        n, r = len(index), self.rows_per_candidate
        stacked = self.factors[index].reshape(-1, self.parameters)
        a = (stacked @ kernel_a @ stacked.T).reshape(n, r, n, r)
        b = a if kernel_b is kernel_a else (stacked @ kernel_b @ stacked.T).reshape(n, r, n, r)
        # einsum, not (a * b).sum(axis=(1, 3)): no (n, r, n, r) temporary and no reduction
        # over two strided axes, 3x faster (half of a block-factor relaxation's time)
        return np.einsum("kalb,kalb->kl", a, b)

    # --- rank-r updates (DETMAX) ----------------------------------------------------------
    def rank_gains(self, inverse: FloatArray, subset: np.ndarray | None = None,
                   sign: float = 1.0) -> FloatArray:
        r""":math:`\log\det(M \pm F_k^TF_k) - \log\det M = \log\det(I_r \pm F_k M^{-1}
        F_k^T)` (matrix determinant lemma) for every (or ``subset``) candidate; ``-inf`` when
        the update is not positive definite."""
        factors = self.factors if subset is None else self.factors[subset]
        projected = factors @ inverse @ factors.transpose(0, 2, 1)
        signs, values = np.linalg.slogdet(np.eye(self.rows_per_candidate) + sign * projected)
        return np.where(signs > 0, values, -np.inf)

    def rank_update(self, inverse: FloatArray, index: int, sign: float
                    ) -> tuple[FloatArray, float]:
        r"""Woodbury: :math:`(M \pm F^TF)^{-1} = M^{-1} \mp M^{-1}F^T(I \pm FM^{-1}F^T)^{-1}
        FM^{-1}`, and the log det change."""
        factor = self.factors[index]
        projected = factor @ inverse  # F M^-1, (r, p)
        capacitance = np.eye(factor.shape[0]) + sign * projected @ factor.T
        updated = inverse - sign * projected.T @ np.linalg.solve(capacitance, projected)
        return updated, float(np.linalg.slogdet(capacitance)[1])

    def swap_gains(self, inverse: FloatArray, design: np.ndarray) -> FloatArray:
        r"""``(N, K)`` log det change of swapping design point ``j`` for candidate ``k``:
        with :math:`U = [F_k; F_j]`, :math:`S = \mathrm{diag}(I, -I)`,
        :math:`\det(M + U^TSU)/\det M = \det(I_{2r} + SUM^{-1}U^T)`."""
        r = self.rows_per_candidate
        inner = self.factors @ inverse  # (K, r, p)
        g_kk = inner @ self.factors.transpose(0, 2, 1)  # (K, r, r)
        g_jj = g_kk[design]
        g_jk = np.einsum("jap,kbp->jkab", inner[design], self.factors)  # F_j M^-1 F_k^T
        n, k = len(design), self.size
        block = np.empty((n, k, 2 * r, 2 * r))
        block[:, :, :r, :r] = np.eye(r) + g_kk[None]
        block[:, :, :r, r:] = g_jk.transpose(0, 1, 3, 2)
        block[:, :, r:, :r] = -g_jk
        block[:, :, r:, r:] = np.eye(r) - g_jj[:, None]
        signs, values = np.linalg.slogdet(block)
        return np.where(signs > 0, values, -np.inf)


class CandidateSet(BlockFactorSet):
    """The block-diagonal fast path: candidate poses and their per-leg Jacobian rows.

    Attributes:
        poses: ``(K, 6)`` candidate poses [m, rad].
        rows: ``(K, 6, 7)`` row of each leg's parameter Jacobian at each candidate [m].

    Information matrices are the six ``7x7`` blocks ``(6, 7, 7)`` of the block-diagonal
    :math:`M`; every method of :class:`BlockFactorSet` is computed blockwise.
    """

    block_diagonal = True

    def __init__(self, poses: FloatArray, rows: FloatArray) -> None:  # noqa: D107
        self.poses = poses
        self.rows = rows

    @classmethod
    def from_poses(cls, geometry: Geometry, poses: FloatArray) -> CandidateSet:
        from gough_pin.measurement.jacobian import leg_jacobians

        return cls(poses=poses, rows=leg_jacobians(geometry, poses).transpose(1, 0, 2).copy())

    def __repr__(self) -> str:
        return f"CandidateSet({self.size} poses)"

    @cached_property
    def legs(self) -> FloatArray:
        """Leg-major rows ``(6, K, 7)``: every product below is one batched matmul."""
        return np.ascontiguousarray(self.rows.transpose(1, 0, 2))

    @cached_property
    def factors(self) -> FloatArray:  # type: ignore[override]
        """The full block-diagonal factors ``(K, 6, 42)`` (reference computations only)."""
        k, legs, m = self.rows.shape
        full = np.zeros((k, legs, legs * m))
        for leg in range(legs):
            full[:, leg, leg * m:(leg + 1) * m] = self.rows[:, leg]
        return full

    @property
    def parameters(self) -> int:
        return int(self.rows.shape[1] * self.rows.shape[2])

    @property
    def rows_per_candidate(self) -> int:
        return int(self.rows.shape[1])

    def subset(self, indices: np.ndarray) -> CandidateSet:
        index = np.asarray(indices, dtype=int)
        return CandidateSet(self.poses[index], self.rows[index])

    def information(self, weights: FloatArray) -> FloatArray:
        """Per-leg information matrices ``(6, 7, 7)`` of weights ``(K,)`` (or counts)."""
        legs = self.legs
        return (legs * np.asarray(weights, dtype=float)[None, :, None]).transpose(0, 2, 1) @ legs

    def information_of(self, indices: np.ndarray) -> FloatArray:
        """Per-leg information ``(6, 7, 7)`` of an exact design (candidate indices, repeats ok)."""
        rows = self.rows[np.asarray(indices, dtype=int)]
        return np.einsum("kia,kib->iab", rows, rows)

    def outer_products(self) -> FloatArray:
        return np.einsum("kia,kib->kiab", self.rows, self.rows)  # (K, 6, 7, 7)

    def eigenvalues(self, information: FloatArray) -> FloatArray:
        return np.linalg.eigvalsh(information).reshape(*information.shape[:-3], -1)

    def variances(self, kernel: FloatArray, subset: np.ndarray | None = None) -> FloatArray:
        """Variance function ``d_k = sum_i g_ki^T K_i g_ki`` (``K = M^{-1}``) for all (or
        ``subset``), chunked over candidates."""
        legs = self.legs if subset is None else self.legs[:, subset]
        return np.concatenate([np.einsum("ika,ika->k", legs[:, s:s + CHUNK] @ kernel,
                                         legs[:, s:s + CHUNK])
                               for s in range(0, legs.shape[1], CHUNK)])

    def pair_products(self, kernel_a: FloatArray, kernel_b: FloatArray, index: np.ndarray
                      ) -> FloatArray:
        legs = self.legs[:, index]
        a = (legs @ kernel_a) @ legs.transpose(0, 2, 1)  # g_k^T K_i g_l per leg
        b = a if kernel_b is kernel_a else (legs @ kernel_b) @ legs.transpose(0, 2, 1)
        return (a * b).sum(axis=0)

    def rank_gains(self, inverse: FloatArray, subset: np.ndarray | None = None,
                   sign: float = 1.0) -> FloatArray:
        """Sherman-Morrison per leg (:func:`leg_rank_gains`)."""
        return leg_rank_gains(self.legs if subset is None else self.legs[:, subset], inverse,
                              sign)

    def rank_update(self, inverse: FloatArray, index: int, sign: float
                    ) -> tuple[FloatArray, float]:
        g = self.rows[index]  # (6, 7)
        projected = np.einsum("iab,ib->ia", inverse, g)
        quad = np.einsum("ia,ia->i", projected, g)
        updated = inverse - sign * np.einsum("ia,ib->iab", projected, projected) / (
            1 + sign * quad)[:, None, None]
        return updated, float(np.log1p(sign * quad).sum())

    def swap_gains(self, inverse: FloatArray, design: np.ndarray) -> FloatArray:
        r"""Per leg :math:`\det(M_i + g_kg_k^T - g_jg_j^T)/\det M_i = (1 + a_k)(1 - a_j) +
        c_{jk}^2` with :math:`a = g^TM_i^{-1}g`, :math:`c_{jk} = g_j^TM_i^{-1}g_k`."""
        rows = self.rows
        projected = np.einsum("kia,iab->kib", rows, inverse)  # M^-1 g_k, (K, 6, 7)
        a_all = np.einsum("kib,kib->ki", projected, rows)  # (K, 6)
        cross = np.einsum("jib,kib->jki", projected[design], rows)  # (N, K, 6)
        ratio = (1 + a_all[None]) * (1 - a_all[design][:, None]) + cross**2
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where((ratio > 0).all(axis=2),
                            np.log(np.where(ratio > 0, ratio, 1.0)).sum(axis=2), -np.inf)
