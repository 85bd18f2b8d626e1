r"""A simulated real rig: the robot's true geometry and encoder gains, the device's true frame and
targets.  The operator's sheet (:mod:`gough_pin.measurement.sheet`) simulates its experiment on
one, the device Monte Carlo (:mod:`gough_pin.calibration.device_experiments`) draws them.
"""

from __future__ import annotations

from dataclasses import dataclass

from gough_pin.kinematics.geometry import Geometry
from gough_pin.measurement.devices import Device
from gough_pin.pose import FloatArray


@dataclass(frozen=True)
class DeviceTruth:
    """A simulated real rig: the robot's true geometry and gains, the device's true frame and
    targets."""

    geometry: Geometry
    device: Device
    gains: FloatArray
