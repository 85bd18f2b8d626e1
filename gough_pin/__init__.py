"""gough_pin: kinematic calibration of Gough/Stewart platforms with Pinocchio.

Model (:mod:`gough_pin.kinematics.platform`), plan measurement poses (:mod:`gough_pin.design`),
calibrate (:mod:`gough_pin.calibration`) and show (:mod:`gough_pin.viewer.viz`).
"""

from __future__ import annotations

import importlib
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gough_pin.errors import GoughPinError, UrdfConventionError

if TYPE_CHECKING:
    from gough_pin.kinematics.geometry import Geometry, reference_geometry
    from gough_pin.kinematics.platform import Platform

#: Names imported on first use, so that ``import gough_pin`` (and the ``gough-pin`` command,
#: :mod:`gough_pin.entry`) can set up its Ctrl-C handling before Pinocchio and numpy load.
_LAZY = {"Geometry": "gough_pin.kinematics.geometry",
         "reference_geometry": "gough_pin.kinematics.geometry",
         "Platform": "gough_pin.kinematics.platform"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'gough_pin' has no attribute {name!r}")


__version__ = "0.1.0"

#: Folder of the bundled platform files (``urdf/`` at the top of a source checkout).
BUNDLED_DIR = Path(__file__).resolve().parent.parent / "urdf"
DEFAULT_URDF = BUNDLED_DIR / "gough.urdf"


def load_platform(path: str | os.PathLike[str] | None = None) -> Platform:
    """Load a platform: the bundled default (``None``), a URDF (``.urdf``, with its
    ``.closures.yaml`` beside it) or a geometry file (``.yaml`` / ``.yml``).

    A URDF in gough_pin's own convention is read directly; any other (ROS, CAD export) is
    imported by :func:`gough_pin.kinematics.model_import.import_urdf`, and the platform keeps the
    user's model for the viewer (:attr:`Platform.imported`)."""
    from gough_pin.kinematics.geometry import Geometry, reference_geometry
    from gough_pin.kinematics.platform import Platform

    if path is None:
        if DEFAULT_URDF.exists():
            return Platform.from_urdf(DEFAULT_URDF)
        return Platform.from_geometry(reference_geometry())
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".urdf":
        from gough_pin.kinematics.urdf import follows_own_convention

        if follows_own_convention(path) or not path.exists():
            return Platform.from_urdf(path)
        from gough_pin.kinematics.model_import import import_urdf

        return Platform.from_imported(import_urdf(path))
    if suffix in (".yaml", ".yml"):
        return Platform.from_geometry(Geometry.from_yaml(path))
    raise UrdfConventionError(
        f"{path}: unknown platform file type '{suffix}' (expected .urdf, .yaml or .yml)"
    )


__all__ = [
    "Geometry",
    "GoughPinError",
    "Platform",
    "__version__",
    "load_platform",
    "reference_geometry",
]
