r"""Simulated calibration experiments: the experiment that is really run.

The true robot is the nominal geometry with every one of the 42 parameters moved by a seeded
random amount (default uniform in :math:`\pm 5` mm).  A hexapod is commanded by leg readings,
not by poses: the plan's readings :math:`L^c_j` (the nominal inverse kinematics of its poses,
inside the stroke by construction) are sent to the true robot, which goes to the pose
:math:`X_j = \mathrm{FK}_{true}(L^c_j)` (closed-form Newton for all robots at once,
:func:`gough_pin.kinematics.closed_form.forward_kinematics_many`).  The measuring device then
reports
:math:`X_j` with noise on its position (default uniform :math:`\pm 0.01` mm per coordinate)
and Euler angles (default uniform :math:`\pm 0.01` deg each), and the leg sensors report
:math:`L^c_j` with noise (default uniform :math:`\pm 0.01` mm).  Gaussian noise takes the same
numbers as standard deviations.  (Putting the true robot at the nominal poses instead would
read up to a few mm beyond the stroke ends at the corner poses: an experiment that cannot be
run.)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from gough_pin.errors import ForwardKinematicsError
from gough_pin.kinematics import closed_form
from gough_pin.kinematics.geometry import N_PARAMETERS, Geometry
from gough_pin.pose import FloatArray

Distribution = Literal["uniform", "gaussian"]


@dataclass(frozen=True)
class NoiseModel:
    """Measurement noise: half-widths (uniform) or standard deviations (gaussian), SI units."""

    position_m: float = 1e-5
    angle_rad: float = float(np.radians(0.01))
    reading_m: float = 1e-5
    distribution: Distribution = "uniform"

    def variances(self) -> FloatArray:
        """Per-coordinate variances ``(7,)`` of ``[x, y, z, q1, q2, q3, L]``."""
        scale = 1.0 / 3.0 if self.distribution == "uniform" else 1.0
        amplitudes = [self.position_m] * 3 + [self.angle_rad] * 3 + [self.reading_m]
        return scale * np.array(amplitudes) ** 2

    def sample(self, rng: np.random.Generator, size: tuple[int, ...], amplitude: float
               ) -> FloatArray:
        if self.distribution == "uniform":
            return rng.uniform(-amplitude, amplitude, size=size)
        if self.distribution == "gaussian":
            return rng.normal(0.0, amplitude, size=size)
        raise ValueError(f"noise distribution must be 'uniform' or 'gaussian', got "
                         f"{self.distribution!r}")


#: Daney's simulation: 0.001 cm on positions and readings, 0.01 deg on Euler angles.
PAPER_NOISE = NoiseModel()


@dataclass(frozen=True)
class SimulatedExperiments:
    """``T`` simulated experiments with the same commanded readings.

    Attributes:
        true_parameters: ``(T, 42)`` the robots' real parameters [m].
        commanded_readings: ``(N, 6)`` the readings sent to every robot [m].
        true_poses: ``(T, N, 6)`` where each robot went [m, rad].
        measured_poses: ``(T, N, 6)`` noisy pose measurements [m, rad].
        readings: ``(T, N, 6)`` noisy leg readings [m].
    """

    true_parameters: FloatArray
    commanded_readings: FloatArray
    true_poses: FloatArray
    measured_poses: FloatArray
    readings: FloatArray
    #: ``(T,)`` whether the robot reached every commanded reading (forward kinematics
    #: converged); all True unless ``allow_failures``.
    reached: np.ndarray | None = None


def simulate_experiments(
    nominal: Geometry,
    poses: FloatArray,
    trials: int,
    seed: int = 0,
    perturbation_m: float | None = None,
    noise: NoiseModel = PAPER_NOISE,
    allow_failures: bool = False,
) -> SimulatedExperiments:
    """Draw ``trials`` true robots, command each with the nominal readings of the planned
    ``poses (N, 6)`` and measure where it went (module docstring).  ``perturbation_m``:
    half-width of the uniform parameter perturbation; ``None``: the platform's default
    (:func:`gough_pin.measurement.prior.default_perturbation`).  A robot that cannot
    reach the commanded readings raises :class:`ForwardKinematicsError`, or, with
    ``allow_failures``, is marked in ``reached`` (a Monte Carlo counts it and goes on)."""
    from gough_pin.measurement.prior import default_perturbation

    if perturbation_m is None:
        perturbation_m = default_perturbation(nominal)
    rng = np.random.default_rng(seed)
    n_poses = poses.shape[0]
    true = nominal.parameter_vector()[None, :] + rng.uniform(
        -perturbation_m, perturbation_m, size=(trials, N_PARAMETERS)
    )
    commanded = closed_form.readings(poses, nominal.base_anchors, nominal.platform_anchors,
                                     nominal.leg_offsets)
    true_poses, residual = closed_form.forward_kinematics_many(
        true, commanded, poses, nominal.length_scale_m)
    reached = np.all(residual.reshape(trials, -1) < 1e-9 * nominal.length_scale_m, axis=1)
    if not reached.all() and not allow_failures:
        raise ForwardKinematicsError(
            "a simulated robot cannot reach the commanded readings (forward kinematics "
            f"residual {np.nanmax(residual):.3g} m): the perturbation {perturbation_m:.3g} m "
            f"({perturbation_m / nominal.length_scale_m:.2%} of the {nominal.length_scale_m:.3g}"
            f" m legs, {perturbation_m / nominal.stroke_m:.1%} of the {nominal.stroke_m:.3g} m "
            "stroke) is too large for this platform or these poses; use a smaller "
            "--perturbation or drop the poses at the stroke ends",
            residual_m=float(np.nanmax(residual)))
    pose_noise = np.concatenate(
        [noise.sample(rng, (trials, n_poses, 3), noise.position_m),
         noise.sample(rng, (trials, n_poses, 3), noise.angle_rad)], axis=2)
    reading_noise = noise.sample(rng, (trials, n_poses, 6), noise.reading_m)
    return SimulatedExperiments(
        true_parameters=true,
        commanded_readings=commanded,
        true_poses=true_poses,
        measured_poses=true_poses + pose_noise,
        readings=commanded[None] + reading_noise,
        reached=reached,
    )
