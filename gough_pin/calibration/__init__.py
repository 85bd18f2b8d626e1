"""Calibration: identification (the fit), validation, Monte Carlo, reports and
certificates, commanding the calibrated machine.

Layer rule: imports the core modules, gough_pin.io, kinematics, measurement, viewer
and the package root; never gough_pin.design (nor studies, cli)
(tests/test_layers.py).
"""

from gough_pin.calibration.identification import (
    IdentificationResult,
    check_identifiable,
    identify,
    identify_batch,
)
from gough_pin.calibration.monte_carlo import MonteCarloResult, monte_carlo
from gough_pin.measurement.covariance import predicted_std
from gough_pin.measurement.jacobian import leg_jacobians, parameter_jacobian
from gough_pin.measurement.observability import Observability, block_observability, observability
from gough_pin.measurement.simulation import NoiseModel, simulate_experiments

__all__ = [
    "IdentificationResult",
    "MonteCarloResult",
    "NoiseModel",
    "Observability",
    "block_observability",
    "check_identifiable",
    "identify",
    "identify_batch",
    "leg_jacobians",
    "monte_carlo",
    "observability",
    "parameter_jacobian",
    "predicted_std",
    "simulate_experiments",
]
