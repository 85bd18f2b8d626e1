r"""Design criteria on per-leg information matrices, all to be *maximized*.

For an exact design of :math:`m` poses with per-leg information :math:`M_i = J_i^TJ_i`, the
singular values of the 42-column Jacobian are the square roots of the eigenvalues of all six
:math:`M_i`, so Daney's indices (see :mod:`gough_pin.calibration.observability`) follow from
``eigvalsh``: ``D`` = :math:`\log\det M`, ``A`` = :math:`-\mathrm{tr}\,M^{-1}`, ``E`` =
:math:`\lambda_{\min}`, ``O1`` = :math:`\exp(\log\det M/2p)/\sqrt m`, ``O2`` =
:math:`\sqrt{\lambda_{\min}/\lambda_{\max}}`, ``O3`` = :math:`\sqrt{\lambda_{\min}}`, ``O4`` =
:math:`\lambda_{\min}/\sqrt{\lambda_{\max}}`.
"""

from __future__ import annotations

import numpy as np

from gough_pin.errors import DesignError
from gough_pin.geometry import N_PARAMETERS
from gough_pin.pose import FloatArray

#: ``I`` (integrated pose-error variance over the workspace) is planned as A-optimality on
#: transformed rows by :mod:`gough_pin.design.planner`; :func:`criterion_values` has no ``I``.
CRITERIA = ("D", "A", "E", "I", "O1", "O2", "O3", "O4")


def check_criterion(name: str) -> str:
    upper = name.upper()
    if upper not in CRITERIA:
        raise DesignError(f"criterion must be one of {', '.join(CRITERIA)}; got {name!r}")
    return upper


def criterion_values(information: FloatArray, n_poses: int, name: str) -> FloatArray:
    """Criterion of information matrices ``(..., 6, 7, 7)`` (leading dims batched)."""
    name = check_criterion(name)
    eigenvalues = np.linalg.eigvalsh(information).reshape(*information.shape[:-3], -1)
    smallest = eigenvalues.min(axis=-1)
    largest = eigenvalues.max(axis=-1)
    positive = smallest > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        log_det = np.where(positive, np.log(np.where(positive, eigenvalues.T, 1.0).T).sum(axis=-1),
                           -np.inf)
        if name == "D":
            return log_det
        if name == "O1":
            return np.exp(log_det / (2 * N_PARAMETERS)) / np.sqrt(n_poses)
        if name == "A":
            return np.where(positive, -(1.0 / np.where(positive[..., None], eigenvalues, 1.0)
                                        ).sum(axis=-1), -np.inf)
        clipped = np.clip(smallest, 0.0, None)
        if name == "E":
            return smallest
        if name == "O2":
            return np.sqrt(clipped / largest)
        if name == "O3":
            return np.sqrt(clipped)
        return clipped / np.sqrt(largest)
