r"""Predicted accuracy without simulation: parameters, and the platform pose over the workspace.

**Parameters.** The posterior covariance :math:`C_i = (J_i^TW_iJ_i + S_i^{-2})^{-1}` of
:mod:`gough_pin.calibration.identification` gives the mean parameter std
:math:`\frac1{42}\sum_k \sqrt{C_{kk}}` of a pose set (it matches the Monte Carlo, see the tests).

**Pose error.** After calibration the robot is commanded by readings; a parameter error
:math:`\delta p` moves the pose reached at readings :math:`L` by
:math:`\delta X = -J_{inv}(X)^{-1} D(X)\,\delta p`, with row :math:`i` of :math:`D`
:math:`g_i(X)^T / (L_i + l_i)` (from :math:`F_i(p, X, L) = 0`, :math:`\partial F_i /\partial X =
(L_i + l_i)\,J_{inv,i}`).  So the pose error covariance is
:math:`\Sigma_X = A_X C A_X^T`, :math:`A_X = J_{inv}^{-1} D`, in twist coordinates
:math:`[\delta P\ (m), \delta\theta\ (rad)]`.  Averaged over seeded feasible workspace poses,
with orientation weighted by the length scale :math:`s` (radians times metres),

.. math::  \bar e^2 = \frac1K\sum_X \mathrm{tr}(\Lambda\Sigma_X) = \mathrm{tr}(C\,Q), \qquad
           Q = \frac1K\sum_X A_X^T\Lambda A_X, \quad \Lambda = \mathrm{diag}(1,1,1,s^2,s^2,s^2).

With :math:`C` block diagonal (the per-leg estimator, and the planner's surrogate) only the
7x7 diagonal blocks :math:`Q_i` of :math:`Q` matter:
:math:`\mathrm{tr}(CQ) = \sum_i \mathrm{tr}(C_iQ_i)`.  Minimizing it over designs is the
I-optimal (integrated-variance) criterion; with the rows transformed as
:math:`\tilde g = Q_i^{-1/2} g` it *is* A-optimality, which is how the planner solves it.
The prediction itself uses the estimator's own covariance (full for GLS).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gough_pin.kinematics import closed_form
from gough_pin.kinematics.geometry import N_LEGS
from gough_pin.kinematics.platform import Platform
from gough_pin.measurement.covariance import estimate_covariance
from gough_pin.measurement.jacobian import leg_jacobians, pose_major_rows
from gough_pin.measurement.simulation import PAPER_NOISE, NoiseModel
from gough_pin.pose import FloatArray

#: Workspace poses over which the pose error is averaged.
WORKSPACE_SAMPLES = 500


def pose_error_maps(platform: Platform, poses: FloatArray) -> FloatArray:
    """:math:`A_X` ``(n, 6, 42)``: parameter error [m] -> pose error ``[dP (m), dtheta (rad)]``
    at the readings that reach ``poses`` under the nominal geometry."""
    g = platform.geometry
    rows = leg_jacobians(g, poses)  # (6, n, 7), g_i(X); column 6 is -(L + l)
    lengths = -rows[:, :, 6]  # L + l
    inverse_jacobian = closed_form.inverse_jacobian(poses, g.base_anchors, g.platform_anchors)
    d = pose_major_rows(rows / lengths[:, :, None])  # (n, 6, 42)
    return -np.linalg.solve(inverse_jacobian, d)


def workspace_weights(platform: Platform, samples: int = WORKSPACE_SAMPLES, seed: int = 0
                      ) -> FloatArray:
    """:math:`Q_i` ``(6, 7, 7)`` (module docstring) from ``samples`` seeded workspace poses."""
    from gough_pin.kinematics.workspace_sampling import random_feasible_poses

    poses = random_feasible_poses(platform, samples, seed=seed)
    maps = pose_error_maps(platform, poses)
    weight = np.array([1.0] * 3 + [platform.length_scale_m**2] * 3)
    q = np.einsum("nra,r,nrb->ab", maps, weight, maps) / samples
    return np.stack([q[7 * i:7 * i + 7, 7 * i:7 * i + 7] for i in range(N_LEGS)])


@dataclass(frozen=True)
class AccuracyPrediction:
    """Predicted accuracy of a calibration from a pose set (no simulation).

    Attributes:
        n_poses: poses in the set.
        mean_parameter_std_m: mean over the 42 parameters of the posterior std [m].
        pose_error_m: RMS pose error over the workspace,
            :math:`\\sqrt{\\mathrm{tr}(CQ)}` [m] (orientation weighted by the length scale).
        position_error_m: its position part alone [m].
        orientation_error_rad: its orientation part alone [rad].
    """

    n_poses: int
    mean_parameter_std_m: float
    pose_error_m: float
    position_error_m: float
    orientation_error_rad: float


def predict_accuracy(platform: Platform, poses: FloatArray, noise: NoiseModel = PAPER_NOISE,
                     prior_std_m: FloatArray | None = None, samples: int = 300, seed: int = 0,
                     estimator: str = "gls") -> AccuracyPrediction:
    """Predicted accuracy of calibrating ``platform`` from ``poses`` with ``estimator``
    (module docstring; for GLS, :math:`C` is the full 42x42 covariance)."""
    full = estimate_covariance(platform.geometry, poses, noise, prior_std_m,
                               estimator=estimator)
    return accuracy_from_covariance(platform, full, int(poses.shape[0]), samples, seed)


def accuracy_from_covariance(platform: Platform, full: FloatArray, n_poses: int,
                             samples: int = 300, seed: int = 0) -> AccuracyPrediction:
    """:class:`AccuracyPrediction` of a 42x42 parameter covariance ``full`` [m^2] (of any
    instrument's fit: for a measuring device, in its gauge convention) over ``samples``
    seeded workspace poses."""
    from gough_pin.kinematics.workspace_sampling import random_feasible_poses

    maps = pose_error_maps(platform, random_feasible_poses(platform, samples, seed=seed))
    sigma = np.einsum("nra,ab,nsb->nrs", maps, full, maps)  # (n, 6, 6)
    position = np.einsum("nii->n", sigma[:, :3, :3]).mean()
    orientation = np.einsum("nii->n", sigma[:, 3:, 3:]).mean()
    return AccuracyPrediction(
        n_poses=n_poses,
        mean_parameter_std_m=float(np.sqrt(np.diag(full)).mean()),
        pose_error_m=float(np.sqrt(position + platform.length_scale_m**2 * orientation)),
        position_error_m=float(np.sqrt(position)),
        orientation_error_rad=float(np.sqrt(orientation)))
