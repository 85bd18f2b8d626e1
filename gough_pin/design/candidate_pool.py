r"""A candidate set of measurement poses and where it came from: what the candidate
generators (:mod:`gough_pin.design.candidate_specs` with branch fitonce) return and the
planner (:mod:`gough_pin.design.planner`) takes, in a module of its own so that neither
imports the other.
"""

from __future__ import annotations

from dataclasses import dataclass

from gough_pin.pose import FloatArray


@dataclass(frozen=True)
class Candidates:
    """A candidate set and where it came from."""

    poses: FloatArray
    description: str
    dropped_infeasible: int = 0
    stroke_margin: float = 0.0
