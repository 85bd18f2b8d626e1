"""Exception types of gough_pin.

Every error names the input that is wrong and what is wrong with it, so a user can fix the
input without reading the code.  All derive from :class:`GoughPinError`, so a CLI or a caller
that does not care about the kind can catch one type.
"""

from __future__ import annotations


class GoughPinError(Exception):
    """Base class of every error raised on purpose by gough_pin."""


class GeometryError(GoughPinError, ValueError):
    """A geometry (YAML file or in-memory arrays) is malformed or architecturally singular."""


class UrdfConventionError(GoughPinError, ValueError):
    """A URDF or its loop-closure side file does not follow the gough_pin convention."""


class PoseError(GoughPinError, ValueError):
    """A pose array has the wrong shape or holds non-finite numbers."""


class UnreachablePoseError(GoughPinError, ValueError):
    """A pose cannot be assembled (e.g. a leg direction at a universal-joint singularity)."""


class ForwardKinematicsError(GoughPinError, RuntimeError):
    """Forward kinematics did not converge, or hit a singular Jacobian; carries the residual."""

    def __init__(self, message: str, residual_m: float | None = None) -> None:
        super().__init__(message)
        self.residual_m = residual_m


class MeasurementError(GoughPinError, ValueError):
    """Measured poses or readings are malformed (NaN, wrong column, out of range)."""


class IdentifiabilityError(GoughPinError, ValueError):
    """A pose set cannot identify a leg's parameters (too few poses, rank deficiency)."""


class IdentificationError(GoughPinError, RuntimeError):
    """Parameter identification did not converge."""


class DesignError(GoughPinError, ValueError):
    """A measurement-design request is impossible (N too small, no feasible candidate...)."""


class SolverError(GoughPinError, RuntimeError):
    """A numerical solver (cvxpy, the dedicated design solver) failed."""


class ViewerError(GoughPinError, RuntimeError):
    """The meshcat viewer could not be started or driven."""


class OutputError(GoughPinError, OSError):
    """An output file cannot be written as asked (a directory, a wrong suffix, the same file
    as an input, an unwritable place)."""


class PoorFitError(IdentificationError):
    """A fit that the goodness-of-fit test rejects: its residuals are implausible under the
    noise model (wrong units, another platform, outliers, optimistic noise figures)."""


class InfeasibleCommandError(GoughPinError, ValueError):
    """A desired pose cannot be commanded: its readings leave the stroke, a joint leaves its
    cone, legs collide or the pose is beyond the controller's limits.  ``rows`` are the
    refused rows (0-based) of the request."""

    def __init__(self, message: str, rows: tuple[int, ...] = ()) -> None:
        super().__init__(message)
        self.rows = rows
