r"""Observability indices of a parameter Jacobian (Daney, section 3; Nahvi & Hollerbach).

From the singular values :math:`\sigma_1 \ge \dots \ge \sigma_L` of :math:`J` for :math:`m`
poses:

.. math::
    O_1 = \frac{(\sigma_1 \cdots \sigma_L)^{1/L}}{\sqrt m}, \quad
    O_2 = \frac{\sigma_L}{\sigma_1}, \quad O_3 = \sigma_L, \quad O_4 = \frac{\sigma_L^2}{\sigma_1}.

Also :math:`\log\det(J^TJ)`, :math:`\mathrm{tr}((J^TJ)^{-1})` (A-criterion) and
:math:`\sigma_{\min}`.  With the Jacobian of :mod:`gough_pin.measurement.jacobian` the singular
values are in metres (entries in m), so O1, O3 are in m, O4 in m and O2 dimensionless.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from gough_pin.pose import FloatArray

INDEX_NAMES = ("O1", "O2", "O3", "O4")


@dataclass(frozen=True)
class Observability:
    """Observability indices of one Jacobian."""

    O1: float
    O2: float
    O3: float
    O4: float
    log_det: float
    trace_inverse: float
    sigma_min: float

    def as_dict(self) -> dict[str, float]:
        return {key: float(value) for key, value in asdict(self).items()}

    def index(self, name: str) -> float:
        """One of ``O1..O4`` by name."""
        return float(getattr(self, name))


def o1_index(log_det: FloatArray, parameters: int, n_poses: int) -> FloatArray:
    r"""Daney's O1 :math:`= \det(M)^{1/2p} / \sqrt{N} = \exp(\log\det M / 2p) / \sqrt{N}`
    of information matrices :math:`M = J^TJ` with :math:`p` parameters at ``n_poses`` poses."""
    return np.exp(np.asarray(log_det) / (2 * parameters)) / np.sqrt(n_poses)


def index_values(eigenvalues: FloatArray, n_poses: int) -> dict[str, FloatArray]:
    r"""O1-O4, :math:`\log\det`, :math:`\mathrm{tr}\,M^{-1}` and :math:`\lambda_{\min}` from
    the eigenvalues ``(..., L)`` of information matrices :math:`M = J^TJ` (leading dims
    batched; :math:`\lambda = \sigma^2`).  The one place these formulas live: the design
    criteria (:mod:`gough_pin.design.criteria`) evaluate them too.  A non-positive smallest
    eigenvalue gives ``log_det = -inf``, O1 = 0 and ``trace_inverse = inf``."""
    eigenvalues = np.asarray(eigenvalues, dtype=float)
    smallest, largest = eigenvalues.min(axis=-1), eigenvalues.max(axis=-1)
    positive = smallest > 0
    safe = np.where(positive[..., None], eigenvalues, 1.0)
    log_det = np.where(positive, np.log(safe).sum(axis=-1), -np.inf)
    clipped = np.clip(smallest, 0.0, None)
    with np.errstate(divide="ignore", invalid="ignore"):
        return {
            "O1": o1_index(log_det, eigenvalues.shape[-1], n_poses),
            "O2": np.sqrt(clipped / largest),
            "O3": np.sqrt(clipped),
            "O4": clipped / np.sqrt(largest),
            "log_det": log_det,
            "trace_inverse": np.where(positive, (1.0 / safe).sum(axis=-1), np.inf),
            "lambda_min": smallest,
        }


def indices_from_singular_values(sigma: FloatArray, n_poses: int) -> Observability:
    """Indices from the ``L`` singular values (any order; zeros allowed) at ``n_poses`` poses."""
    sigma = np.asarray(sigma, dtype=float)
    values = index_values(sigma**2, n_poses)
    return Observability(
        O1=float(values["O1"]), O2=float(values["O2"]), O3=float(values["O3"]),
        O4=float(values["O4"]), log_det=float(values["log_det"]),
        trace_inverse=float(values["trace_inverse"]), sigma_min=float(sigma.min()),
    )


def observability(jacobian: FloatArray, n_poses: int) -> Observability:
    """Indices of ``jacobian`` (rows = constraints, L = its column count) at ``n_poses`` poses;
    a Jacobian with fewer rows than columns has zero singular values (O1 = O2 = O3 = 0)."""
    sigma = np.zeros(jacobian.shape[1])
    values = np.linalg.svd(jacobian, compute_uv=False)
    sigma[: values.size] = values[: sigma.size]
    return indices_from_singular_values(sigma, n_poses)


def block_observability(leg_blocks: FloatArray) -> Observability:
    """Indices of the block-diagonal 42-column Jacobian from per-leg blocks ``(6, N, 7)``:
    its singular values are the union of the blocks' (zeros included when N < 7)."""
    n_legs, n_poses, n_params = leg_blocks.shape
    sigma = np.zeros((n_legs, n_params))
    for leg, block in enumerate(leg_blocks):
        values = np.linalg.svd(block, compute_uv=False)
        sigma[leg, : values.size] = values
    return indices_from_singular_values(sigma.ravel(), n_poses)
