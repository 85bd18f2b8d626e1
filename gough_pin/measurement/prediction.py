r"""What a (calibrated) model predicts the device measures at given leg readings.

For each row of readings :math:`L` the platform pose :math:`X = \mathrm{FK}(L)` of the model,
by batched Newton on the closed-form leg equations from the home pose along a straight
continuation path in reading space (the working assembly branch, as for the workspace).  This is
how a calibration is checked on held-out data (compare with the measured poses).  The inverse
question, which readings to command for a wanted pose, is :mod:`gough_pin.calibration.command`
(``gough-pin command``).
"""

from __future__ import annotations

import numpy as np

from gough_pin.errors import ForwardKinematicsError, MeasurementError
from gough_pin.kinematics.platform import Platform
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
    result = platform.solve_by_continuation(readings, steps=CONTINUATION_STEPS)
    if not result.converged.all():
        row = int(np.flatnonzero(~result.converged)[0])
        raise ForwardKinematicsError(
            f"readings row {row}: forward kinematics of {readings[row].tolist()} m did not "
            f"converge (residual {result.residual_m[row]:.3g} m): outside the workspace?",
            residual_m=float(result.residual_m[row]))
    return result.poses
