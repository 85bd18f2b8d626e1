"""Plan files: the JSON that lists the poses to measure.

The minimal plan is ``{"poses": [[x, y, z, q1, q2, q3], ...]}`` (m, rad).  Plans written by
``gough-pin plan`` add ``readings``, ``candidate_indices``, ``weights``, ``observability``,
``certificate`` and ``provenance`` (platform file, method, seed, versions).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from gough_pin.errors import DesignError
from gough_pin.io.fileio import write_json_atomic
from gough_pin.pose import FloatArray


def read_plan(path: str | os.PathLike[str]) -> tuple[FloatArray, dict[str, Any]]:
    """Poses ``(N, 6)`` and the whole JSON mapping of a plan file."""
    path = Path(path)
    try:
        payload = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise DesignError(f"plan file {path} does not exist") from None
    except json.JSONDecodeError as exc:
        raise DesignError(f"plan file {path} is not valid JSON: {exc}") from None
    except UnicodeDecodeError:
        raise DesignError(f"plan file {path} is not a text (UTF-8 JSON) file") from None
    except IsADirectoryError:
        raise DesignError(f"plan file {path} is a directory") from None
    if not isinstance(payload, dict) or "poses" not in payload:
        raise DesignError(f"plan file {path}: missing key 'poses'")
    try:
        poses = np.asarray(payload["poses"], dtype=float)
    except (TypeError, ValueError):
        raise DesignError(f"plan file {path}: 'poses' must be a list of 6-number lists") from None
    if poses.ndim != 2 or poses.shape[1] != 6 or poses.shape[0] == 0:
        raise DesignError(f"plan file {path}: 'poses' must have shape (N, 6), got {poses.shape}")
    bad = ~np.isfinite(poses)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise DesignError(f"plan file {path}: pose {row} coordinate {col} is not finite")
    return poses, payload


def write_plan(path: str | os.PathLike[str], payload: dict[str, Any]) -> Path:
    """Write a plan mapping (must hold ``poses``) as JSON, atomically."""
    if "poses" not in payload:
        raise DesignError("a plan needs 'poses'")
    return write_json_atomic(path, payload)
