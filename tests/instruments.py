"""Measuring instruments sized and placed for any geometry (no absolute length), shared by
the tests: the ballbar and tracker targets of the instrument tests, as objects or as the
YAML files the command line reads, and the readings CSV of ``predict`` / ``command``.

Two placements: :func:`scaled_ballbar` and :func:`targets_file` assume the z-up frames of
the bundled platform (heights along z); :func:`anchored_ballbar_file` and
:func:`anchored_targets_file` follow the anchors' best-fit planes, for models in any frame
with any up axis."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from gough_pin.kinematics.geometry import Geometry
from gough_pin.measurement.ballbar import BallbarDevice
from gough_pin.measurement.measurements import READING_COLUMNS


def scaled_ballbar(geometry: Geometry, stations: int = 2) -> BallbarDevice:
    """A ballbar scaled to the platform: ``stations`` (at most 3) table balls around the base
    at half its anchor radius, 5 % of the length scale above the base anchors, and a platform
    ball off the platform centre."""
    scale = geometry.length_scale_m
    radius = float(np.linalg.norm(geometry.base_anchors[:, :2], axis=1).mean())
    z = float(geometry.base_anchors[:, 2].mean()) + 0.05 * scale
    angles = np.radians([20.0, 150.0, 260.0])[:stations]
    table = [[0.5 * radius * np.cos(a), 0.5 * radius * np.sin(a), z] for a in angles]
    return BallbarDevice(np.array([0.1, -0.05, 0.08]) * scale, np.array(table))


def targets_file(folder: Path, geometry: Geometry, k: int = 3) -> Path:
    """``folder/targets.yaml``: ``k`` (at most 3) targets on the platform at 80 % of its
    anchor radius, 5 % of the length scale above it (platform frame)."""
    radius = 0.8 * float(np.linalg.norm(geometry.platform_anchors[:, :2], axis=1).max())
    angles = np.radians([0.0, 120.0, 240.0][:k])
    height = 0.05 * geometry.length_scale_m
    targets = [[radius * np.cos(a), radius * np.sin(a), height] for a in angles]
    path = folder / "targets.yaml"
    path.write_text(yaml.safe_dump({"targets": [[float(v) for v in t] for t in targets]}))
    return path


def anchored_targets_file(folder: Path, geometry: Geometry) -> Path:
    """``folder/targets.yaml``: three targets over the platform anchors' best-fit plane, at
    80 % of their largest distance from the centroid, 5 % of the length scale off the plane
    (platform frame)."""
    centre = geometry.platform_anchors.mean(axis=0)
    _, _, vt = np.linalg.svd(geometry.platform_anchors - centre)
    radius = 0.8 * np.linalg.norm(geometry.platform_anchors - centre, axis=1).max()
    points = [centre + radius * (np.cos(a) * vt[0] + np.sin(a) * vt[1])
              + 0.05 * geometry.length_scale_m * vt[2] for a in np.radians([0, 120, 240])]
    path = folder / "targets.yaml"
    path.write_text(yaml.safe_dump({"targets": [[float(v) for v in p] for p in points]}))
    return path


def anchored_ballbar_file(folder: Path, geometry: Geometry) -> Path:
    """``folder/ballbar.yaml``: two table balls in the base anchors' best-fit plane, half
    their mean radius from its centroid, and a platform ball off the platform anchors'
    centroid (30 % of their radius in the plane, 5 % of the length scale off it)."""
    base_centre = geometry.base_anchors.mean(axis=0)
    _, _, vb = np.linalg.svd(geometry.base_anchors - base_centre)
    radius = 0.5 * np.linalg.norm(geometry.base_anchors - base_centre, axis=1).mean()
    stations = [base_centre + radius * (np.cos(a) * vb[0] + np.sin(a) * vb[1])
                for a in np.radians([20, 150])]
    top_centre = geometry.platform_anchors.mean(axis=0)
    _, _, vp = np.linalg.svd(geometry.platform_anchors - top_centre)
    top_radius = np.linalg.norm(geometry.platform_anchors - top_centre, axis=1).mean()
    ball = top_centre + 0.3 * top_radius * vp[0] + 0.05 * geometry.length_scale_m * vp[2]
    path = folder / "ballbar.yaml"
    path.write_text(yaml.safe_dump({"device": "ballbar",
                                    "platform_ball": [float(v) for v in ball],
                                    "stations": [[float(v) for v in c] for c in stations]}))
    return path


def readings_csv(path: Path, readings: np.ndarray) -> Path:
    """``L1..L6`` rows of ``readings (n, 6)`` [m], full precision."""
    lines = [",".join(READING_COLUMNS)] + [",".join(repr(float(v)) for v in row)
                                             for row in readings]
    path.write_text("\n".join(lines) + "\n")
    return path
