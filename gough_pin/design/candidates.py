r"""Candidate measurement poses: the 64 stroke-end "corners", random feasible poses, CSV lists.

Corners (Daney, section 6): each of the :math:`2^6 = 64` reading vectors with every leg at
``L_min`` or ``L_max`` is solved by forward kinematics from several starting poses, each along a
straight continuation path in reading space, so that the assembly modes near the working one
are found; solutions are de-duplicated and infeasible ones discarded.
"""

from __future__ import annotations

import itertools
import os
from dataclasses import dataclass

import numpy as np

from gough_pin.errors import DesignError
from gough_pin.io.csv_table import SI, Units
from gough_pin.io.pose_table import read_pose_table
from gough_pin.kinematics.platform import Platform
from gough_pin.kinematics.workspace_sampling import random_feasible_poses
from gough_pin.pose import FloatArray

POSE_COLUMNS = ("x", "y", "z", "q1", "q2", "q3")


@dataclass(frozen=True)
class CornerCandidates:
    """Feasible corner poses and how they were found.

    Attributes:
        poses: ``(k, 6)`` feasible distinct poses [m, rad].
        corner_codes: ``(k, 6)`` bools, True where leg i is at ``L_max`` in that pose.
        n_corners: reading vectors tried (64).
        n_solved: distinct assembly solutions found (before the feasibility filter).
        n_corners_feasible: corners with at least one feasible solution.
    """

    poses: FloatArray
    corner_codes: np.ndarray
    n_corners: int
    n_solved: int
    n_corners_feasible: int

    def __repr__(self) -> str:
        return (f"CornerCandidates({self.poses.shape[0]} feasible poses from "
                f"{self.n_corners_feasible} of {self.n_corners} corners)")


def corner_poses(
    platform: Platform,
    n_starts: int = 8,
    continuation_steps: int = 4,
    seed: int = 0,
    dedupe_tolerance: float = 1e-6,
    stroke_margin: float = 0.0,
) -> CornerCandidates:
    """Forward kinematics of the 64 stroke-end reading vectors (see module docstring).

    ``stroke_margin`` (a fraction of the stroke) keeps every leg that far from its hard stops:
    the corners are ``L_min + m`` and ``L_max - m`` with ``m = stroke_margin * stroke``.
    Starts are the home pose plus ``n_starts - 1`` seeded random feasible poses.  Two solutions
    are the same pose when they differ by less than ``dedupe_tolerance`` relative (positions
    over the length scale, angles in rad).
    """
    geometry = platform.geometry
    pose_scale = np.array([platform.length_scale_m] * 3 + [1.0] * 3)
    if not 0.0 <= stroke_margin < 0.5:
        raise DesignError(f"stroke_margin must be a fraction of the stroke in [0, 0.5), got "
                          f"{stroke_margin}")
    low, high = geometry.reading_range
    margin = stroke_margin * (high - low)
    low, high = low + margin, high - margin
    codes = np.array(list(itertools.product([False, True], repeat=6)))
    targets = np.where(codes, high, low)
    starts = np.vstack([geometry.home_pose[None],
                        random_feasible_poses(platform, max(n_starts - 1, 0), seed=seed)])
    n_c, n_s = targets.shape[0], starts.shape[0]
    result = platform.solve_by_continuation(np.tile(targets, (n_s, 1)),
                                            guess=np.repeat(starts, n_c, axis=0),
                                            steps=continuation_steps)
    guess, converged = result.poses, result.converged
    corner_index = np.tile(np.arange(n_c), n_s)
    poses, owners = [], []
    for corner in range(n_c):
        solutions = guess[converged & (corner_index == corner)]
        distinct: list[FloatArray] = []
        for pose in solutions:
            if all(np.abs((pose - other) / pose_scale).max() > dedupe_tolerance
                   for other in distinct):
                distinct.append(pose)
        poses.extend(distinct)
        owners.extend([corner] * len(distinct))
    poses_array = np.array(poses).reshape(-1, 6)
    owners_array = np.array(owners, dtype=int)
    n_solved = poses_array.shape[0]
    feasible = platform.is_feasible(poses_array) if n_solved else np.zeros(0, dtype=bool)
    return CornerCandidates(
        poses=poses_array[feasible],
        corner_codes=codes[owners_array[feasible]],
        n_corners=n_c,
        n_solved=n_solved,
        n_corners_feasible=int(np.unique(owners_array[feasible]).size),
    )


def poses_from_csv(path: str | os.PathLike[str], units: Units = SI) -> FloatArray:
    """Read poses from a CSV with header ``x,y,z,q1,q2,q3`` (m, rad), units and quaternions
    as :mod:`gough_pin.io.csv_table` reads them.  A bad row raises :class:`DesignError` naming
    it."""
    return read_pose_table(path, (), DesignError, "candidate", units=units)


def readings_from_csv(path: str | os.PathLike[str], units: Units = SI) -> FloatArray | None:
    """The ``L1..L6`` columns ``(N, 6)`` [m] of a pose CSV that has them (a measurement file
    reused as candidates), else ``None``."""
    from gough_pin.io.pose_table import table_header
    from gough_pin.measurement.measurements import READING_COLUMNS

    if not all(table_header(path, DesignError, "candidate").has(c) for c in READING_COLUMNS):
        return None
    return read_pose_table(path, READING_COLUMNS, DesignError, "candidate", units=units)[:, 6:]
