"""Calibration: parameter Jacobian, observability, simulation, identification, Monte Carlo."""

from gough_pin.calibration.identification import (
    IdentificationResult,
    check_identifiable,
    identify,
    identify_batch,
)
from gough_pin.calibration.jacobian import leg_jacobians, parameter_jacobian
from gough_pin.calibration.monte_carlo import MonteCarloResult, monte_carlo
from gough_pin.calibration.observability import Observability, block_observability, observability
from gough_pin.calibration.simulation import NoiseModel, simulate_experiments
from gough_pin.measurement.covariance import predicted_std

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
