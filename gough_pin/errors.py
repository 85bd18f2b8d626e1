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


class ResourceLimitError(GoughPinError, ValueError):
    """A request that cannot fit: its estimated memory is over the budget, or its size over a
    documented work limit (:mod:`gough_pin.resources`)."""


#: Longest echo of an offending value in an error message (characters).
SHOWN_LENGTH = 80


def shown(value: object, limit: int = SHOWN_LENGTH) -> str:
    """``repr(value)`` for an error message, at most ``limit`` characters (``...`` marks the
    cut).  Built by :mod:`reprlib`, which never formats more than a few items of a container,
    so a huge value read from a file (a million-item list, nested aliases) costs nothing to
    show and cannot flood the one-line error."""
    import reprlib

    short = reprlib.Repr()  # Python 3.11: no keyword arguments
    short.maxlevel = 3
    short.maxtuple = short.maxlist = short.maxarray = short.maxdict = short.maxset = 6
    short.maxfrozenset = short.maxdeque = 6
    short.maxstring = short.maxother = limit
    short.maxlong = 40
    text = " ".join(short.repr(value).split())  # a numpy array's repr spans lines
    return text if len(text) <= limit else text[:limit - 3] + "..."


class InfeasibleCommandError(GoughPinError, ValueError):
    """A desired pose cannot be commanded: its readings leave the stroke, a joint leaves its
    cone, legs collide or the pose is beyond the controller's limits.  ``rows`` are the
    refused rows (0-based) of the request."""

    def __init__(self, message: str, rows: tuple[int, ...] = ()) -> None:
        super().__init__(message)
        self.rows = rows
