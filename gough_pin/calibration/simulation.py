r"""Simulated calibration experiments: a perturbed "true" robot and noisy measurements.

The true robot is the nominal geometry with every one of the 42 parameters moved by a seeded
random amount (default uniform in :math:`\pm 5` mm).  Each measured pose carries noise on its
position (default uniform :math:`\pm 0.01` mm per coordinate) and Euler angles (default uniform
:math:`\pm 0.01` deg each), and each reading on top of the true inverse kinematics (default
uniform :math:`\pm 0.01` mm).  Gaussian noise takes the same numbers as standard deviations.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from gough_pin import closed_form
from gough_pin.geometry import N_PARAMETERS, Geometry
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
    """``T`` simulated experiments on the same nominal poses.

    Attributes:
        true_parameters: ``(T, 42)`` the robots' real parameters [m].
        measured_poses: ``(T, N, 6)`` noisy pose measurements [m, rad].
        readings: ``(T, N, 6)`` noisy leg readings [m].
    """

    true_parameters: FloatArray
    measured_poses: FloatArray
    readings: FloatArray


def simulate_experiments(
    nominal: Geometry,
    poses: FloatArray,
    trials: int,
    seed: int = 0,
    perturbation_m: float = 5e-3,
    noise: NoiseModel = PAPER_NOISE,
) -> SimulatedExperiments:
    """Draw ``trials`` true robots and measure each at the commanded ``poses (N, 6)``.

    The true readings are the true robot's inverse kinematics at the true poses; the
    measurement system then reports the poses and readings with noise.
    """
    rng = np.random.default_rng(seed)
    n_poses = poses.shape[0]
    true = nominal.parameter_vector()[None, :] + rng.uniform(
        -perturbation_m, perturbation_m, size=(trials, N_PARAMETERS)
    )
    readings = np.empty((trials, n_poses, 6))
    for trial in range(trials):
        per_leg = true[trial].reshape(6, 7)
        readings[trial] = closed_form.readings(poses, per_leg[:, 0:3], per_leg[:, 3:6],
                                               per_leg[:, 6])
    pose_noise = np.concatenate(
        [noise.sample(rng, (trials, n_poses, 3), noise.position_m),
         noise.sample(rng, (trials, n_poses, 3), noise.angle_rad)], axis=2)
    reading_noise = noise.sample(rng, (trials, n_poses, 6), noise.reading_m)
    return SimulatedExperiments(
        true_parameters=true,
        measured_poses=poses[None] + pose_noise,
        readings=readings + reading_noise,
    )
