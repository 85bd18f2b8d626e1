r"""What a (calibrated) model predicts the device measures at given leg readings.

For each row of readings :math:`L` the platform pose :math:`X = \mathrm{FK}(L)` of the model,
by batched Newton on the closed-form leg equations from the home pose along a straight
continuation path in reading space (the working assembly branch, as for the workspace).  This is
how a calibration is checked on held-out data (compare with the measured poses) and how a
controller compensates (command the readings whose predicted pose is the wanted one).
"""

from __future__ import annotations

import numpy as np

from gough_pin.errors import ForwardKinematicsError, MeasurementError
from gough_pin.platform import Platform
from gough_pin.pose import FloatArray

#: Continuation steps from the home readings to the requested ones.
CONTINUATION_STEPS = 4


def predict_poses(platform: Platform, readings: FloatArray) -> FloatArray:
    """Poses ``(N, 6)`` [m, rad] of the model at readings ``(N, 6)`` [m]; a reading outside
    the reading range raises :class:`MeasurementError`, a row whose forward kinematics does not
    converge :class:`ForwardKinematicsError`, each naming the row."""
    low, high = platform.geometry.reading_range
    slack = 1e-6 * (high - low)
    outside = np.argwhere((readings < low - slack) | (readings > high + slack))
    if outside.size:
        row, leg = outside[0]
        raise MeasurementError(
            f"readings row {row}: L{leg + 1} = {readings[row, leg]:.6g} m is outside the "
            f"reading range [{low}, {high}] m: no pose of the robot reads that")
    home = platform.geometry.home_pose
    start = platform.inverse_kinematics(home)
    guess = np.tile(home, (readings.shape[0], 1))
    converged = np.ones(readings.shape[0], dtype=bool)
    residual = np.zeros(readings.shape[0])
    for step in range(1, CONTINUATION_STEPS + 2):
        fraction = step / (CONTINUATION_STEPS + 1)
        result = platform.solve_forward_batch(start + fraction * (readings - start), guess=guess)
        converged &= result.converged
        residual = result.residual_m
        guess = np.where(converged[:, None], result.poses, guess)
    if not converged.all():
        row = int(np.flatnonzero(~converged)[0])
        raise ForwardKinematicsError(
            f"readings row {row}: forward kinematics of {readings[row].tolist()} m did not "
            f"converge (residual {residual[row]:.3g} m): outside the workspace?",
            residual_m=float(residual[row]))
    return guess
