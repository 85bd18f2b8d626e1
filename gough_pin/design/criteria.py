r"""Design criteria as objects in one registry, all to be *maximized*.

For an exact design of :math:`m` poses with information :math:`M = J^TJ`, the singular values of
the Jacobian are the square roots of the eigenvalues of :math:`M` (of all six :math:`M_i` for
the per-leg blocks), so Daney's indices follow from ``eigvalsh`` through the one set of formulas
in :func:`gough_pin.measurement.observability.index_values`: ``D`` = :math:`\log\det M`, ``A`` =
:math:`-\mathrm{tr}\,M^{-1}`, ``E`` = :math:`\lambda_{\min}`, ``O1`` =
:math:`\exp(\log\det M/2p)/\sqrt m`, ``O2`` = :math:`\sqrt{\lambda_{\min}/\lambda_{\max}}`,
``O3`` = :math:`\sqrt{\lambda_{\min}}`, ``O4`` = :math:`\lambda_{\min}/\sqrt{\lambda_{\max}}`.

Each :class:`Criterion` names the relaxation that plans it (``relaxation``): O1 is a monotone
function of det (the D relaxation); O3 is concave in the E problem; O2 is only quasi-concave
and O4 neither, so they start from the D relaxation and rely on DETMAX.  ``I`` (integrated
pose-error variance over the workspace) is A-optimality on transformed rows
(:mod:`gough_pin.design.planner`); it has no value of its own on untransformed rows.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from gough_pin.errors import DesignError
from gough_pin.measurement.observability import index_values
from gough_pin.pose import FloatArray


@dataclass(frozen=True)
class Criterion:
    """A design criterion (to maximize) of information eigenvalues.

    Attributes:
        name: its name on the command line.
        relaxation: the convex relaxation that plans it (``"D"``, ``"A"`` or ``"E"``).
        help: one line for ``--help``.
        rank_updates: DETMAX may use the rank-one (determinant lemma) updates: the criterion
            is a monotone function of :math:`\\log\\det M` at fixed N.
    """

    name: str
    relaxation: str
    help: str
    rank_updates: bool
    _value: Callable[[dict[str, FloatArray]], FloatArray]

    def values(self, eigenvalues: FloatArray, n_poses: int) -> FloatArray:
        """The criterion of information matrices with eigenvalues ``(..., p)``."""
        return self._value(index_values(eigenvalues, n_poses))

    def value(self, information: FloatArray, n_poses: int, blocks: bool = False
              ) -> FloatArray:
        """The criterion of information matrices ``(..., p, p)``, or of block-diagonal ones
        given as their blocks ``(..., b, m, m)`` when ``blocks`` (the per-leg ``(6, 7, 7)``)."""
        eigenvalues = np.linalg.eigvalsh(information)
        if blocks:
            eigenvalues = eigenvalues.reshape(*information.shape[:-3], -1)
        return self.values(eigenvalues, n_poses)

    def __repr__(self) -> str:
        return f"Criterion({self.name}: {self.help})"


def _undefined(values: dict[str, FloatArray]) -> FloatArray:
    raise DesignError("the I criterion is A-optimality on the workspace-transformed rows; it "
                      "has no value on untransformed information matrices")


REGISTRY: dict[str, Criterion] = {c.name: c for c in (
    Criterion("D", "D", "maximize log det M (D-optimal; the paper's O1 is equivalent)", True,
              lambda v: v["log_det"]),
    Criterion("A", "A", "minimize tr M^-1 (the mean parameter variance)", False,
              lambda v: -v["trace_inverse"]),
    Criterion("E", "E", "maximize the smallest eigenvalue of M", False,
              lambda v: v["lambda_min"]),
    Criterion("I", "A", "minimize the pose-error variance integrated over the workspace", False,
              _undefined),
    Criterion("O1", "D", "maximize O1 = det(J^TJ)^(1/2p) / sqrt(N)", True, lambda v: v["O1"]),
    Criterion("O2", "D", "maximize O2 = sigma_min / sigma_max (inverse condition number)",
              False, lambda v: v["O2"]),
    Criterion("O3", "E", "maximize O3 = sigma_min", False, lambda v: v["O3"]),
    Criterion("O4", "D", "maximize O4 = sigma_min^2 / sigma_max (noise amplification)", False,
              lambda v: v["O4"]),
)}
CRITERIA = tuple(REGISTRY)


def check_criterion(name: str) -> str:
    upper = name.upper()
    if upper not in CRITERIA:
        raise DesignError(f"criterion must be one of {', '.join(CRITERIA)}; got {name!r}")
    return upper


def get_criterion(name: str) -> Criterion:
    """The registered criterion ``name`` (case-insensitive); :class:`DesignError` if unknown."""
    return REGISTRY[check_criterion(name)]


def criterion_values(information: FloatArray, n_poses: int, name: str) -> FloatArray:
    """Criterion of per-leg information matrices ``(..., 6, 7, 7)`` (leading dims batched)."""
    return get_criterion(name).value(information, n_poses, blocks=True)
