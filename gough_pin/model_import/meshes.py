"""The user's URDF visuals with every mesh path resolved, for the viewer.

``package://<pkg>/<rest>`` is looked up in the given package folders, the URDF's folder and its
parents (``<dir>/<pkg>/<rest>``, or ``<dir>/<rest>`` when ``<dir>`` is named ``<pkg>``) and
``ROS_PACKAGE_PATH``; ``file://`` and relative paths are taken from the URDF's folder.  A mesh
that cannot be found is a :class:`MissingMeshWarning` and is drawn as a box (a missing file
would otherwise stop Pinocchio from building any visual).
"""

from __future__ import annotations

import os
import warnings
import xml.etree.ElementTree as ElementTree
from collections.abc import Sequence
from pathlib import Path


class MissingMeshWarning(UserWarning):
    """A mesh named in the URDF does not exist: a simple shape is drawn instead."""


def _package_roots(urdf_dir: Path, package_dirs: Sequence[str | os.PathLike[str]]) -> list[Path]:
    roots = [Path(d) for d in package_dirs]
    roots += [urdf_dir, *urdf_dir.parents]
    roots += [Path(d) for d in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if d]
    return roots


def resolve_mesh(filename: str, urdf_dir: Path,
                 package_dirs: Sequence[str | os.PathLike[str]] = ()) -> Path | None:
    """The file a URDF mesh ``filename`` refers to, or ``None`` if it does not exist."""
    if filename.startswith("package://"):
        package, _, rest = filename[len("package://"):].partition("/")
        for root in _package_roots(urdf_dir, package_dirs):
            for candidate in (root / package / rest, root / rest if root.name == package
                              else None):
                if candidate is not None and candidate.is_file():
                    return candidate.resolve()
        return None
    path = Path(filename[len("file://"):] if filename.startswith("file://") else filename)
    path = path if path.is_absolute() else urdf_dir / path
    return path.resolve() if path.is_file() else None


def visual_urdf_xml(urdf_path: Path, fallback_size_m: float,
                    package_dirs: Sequence[str | os.PathLike[str]] = ()) -> tuple[str, list[str]]:
    """The URDF text with absolute mesh paths, missing meshes replaced by boxes of
    ``fallback_size_m``; also the list of missing mesh names (each one warned)."""
    tree = ElementTree.parse(urdf_path)
    missing = []
    for geometry in tree.getroot().iter("geometry"):
        mesh = geometry.find("mesh")
        if mesh is None:
            continue
        filename = mesh.get("filename", "")
        found = resolve_mesh(filename, urdf_path.parent, package_dirs)
        if found is not None:
            mesh.set("filename", str(found))
            continue
        missing.append(filename)
        warnings.warn(f"{urdf_path.name}: mesh '{filename}' not found (looked in the URDF's "
                      "folder, its parents, the package folders and ROS_PACKAGE_PATH); drawn "
                      "as a box", MissingMeshWarning, stacklevel=3)
        geometry.remove(mesh)
        size = repr(float(fallback_size_m))
        ElementTree.SubElement(geometry, "box", {"size": f"{size} {size} {size}"})
    return ElementTree.tostring(tree.getroot(), encoding="unicode"), missing
