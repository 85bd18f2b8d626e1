"""The user's URDF visuals with every mesh path resolved, for the viewer, and nothing else read.

The viewer copies each mesh file (and a COLLADA mesh's texture images) into the page it
serves and into ``view --html``, and a URDF may come from anyone: a mesh name must not be a way
to put the user's own files into a page they then share.  So a mesh is read only when it lies,
after every symbolic link is resolved, inside one of the model's *roots*:

* the URDF's folder (relative paths, ``file://`` and absolute paths inside it);
* a package folder: ``package://<pkg>/<rest>`` (``<pkg>`` a plain folder name) is
  ``<dir>/<pkg>/<rest>``, or ``<dir>/<rest>`` when ``<dir>`` is named ``<pkg>``, for ``<dir>``
  each given package folder, each ``ROS_PACKAGE_PATH`` entry and the URDF's folder;
  and a ROS package (a folder holding ``package.xml``) named ``<pkg>`` that is one of the
  URDF's ancestors or a child of one.  The file must be inside the package folder it was found
  in (``package://pkg/../../x`` climbs out and is refused); absolute paths inside a given
  package folder or ``ROS_PACKAGE_PATH`` entry are read too (what xacro writes);

and has a format the viewer draws (:data:`MESH_SUFFIXES`).  A COLLADA mesh is parsed with
DOCTYPEs refused (:mod:`gough_pin.io.xml_input`), and each texture image its ``library_images``
names must be inside the same root and be an image (PNG, JPEG, GIF, BMP by its first bytes).

Anything else is an :class:`UnsafeMeshWarning` (a mesh outside the roots, a format not drawn,
a bad texture) or a :class:`MissingMeshWarning` (no such file), and the visual is drawn as a
box; Pinocchio would otherwise stop building any visual at a missing file.
"""

from __future__ import annotations

import os
import warnings
import xml.etree.ElementTree as ElementTree
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from gough_pin.errors import UrdfConventionError
from gough_pin.io.xml_input import parse_xml_text, read_urdf_xml

#: Mesh formats Pinocchio's meshcat viewer draws (by suffix, as it decides).
MESH_SUFFIXES = (".dae", ".obj", ".stl")
#: First bytes of the texture images a COLLADA mesh may embed.
IMAGE_SIGNATURES = (b"\x89PNG\r\n\x1a\n", b"\xff\xd8\xff", b"GIF87a", b"GIF89a", b"BM")
#: Largest COLLADA file parsed for its textures (bytes).
MAX_COLLADA_BYTES = 64 << 20


class MissingMeshWarning(UserWarning):
    """A mesh named in the URDF does not exist: a simple shape is drawn instead."""


class UnsafeMeshWarning(MissingMeshWarning):
    """A mesh named in the URDF lies outside the model's folder and package folders, has a
    format the viewer does not draw, or (COLLADA) names a texture outside them or one that is
    not an image: it is not read, and a box is drawn instead."""


@dataclass(frozen=True)
class MeshLookup:
    """Where a URDF mesh name leads: the file to read (resolved) and the root it lies in, or
    why it is not read (``unsafe``: it exists but may not be read)."""

    path: Path | None
    root: Path | None = None
    problem: str = ""
    unsafe: bool = False


def _inside(path: Path, root: Path) -> bool:
    """Whether the resolved ``path`` is ``root`` or below it (``root`` resolved)."""
    return path == root or root in path.parents


def _real(path: Path) -> Path:
    return Path(os.path.realpath(path))


def _given_dirs(package_dirs: Sequence[str | os.PathLike[str]]) -> list[Path]:
    dirs = [Path(d) for d in package_dirs]
    dirs += [Path(d) for d in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if d]
    return dirs


def _is_ros_package(folder: Path, name: str) -> bool:
    return folder.name == name and (folder / "package.xml").is_file()


def _package_dirs(package: str, urdf_dir: Path,
                  package_dirs: Sequence[str | os.PathLike[str]]) -> list[tuple[Path, Path]]:
    """``(package folder, root the file must be inside)`` candidates for ``package``."""
    candidates = []
    for folder in _given_dirs(package_dirs):
        for found in (folder / package, folder if folder.name == package else None):
            if found is not None and found.is_dir():
                candidates.append((found, _real(found)))
    for inside in (urdf_dir / package, urdf_dir if urdf_dir.name == package else None):
        if inside is not None and inside.is_dir():  # a symlink out of the folder is refused
            candidates.append((inside, _real(urdf_dir)))
    for ancestor in (urdf_dir, *urdf_dir.parents):
        for found in (ancestor, ancestor / package):
            if found.is_dir() and _is_ros_package(found, package):
                candidates.append((found, _real(found)))
    return candidates


def _check_file(path: Path, root: Path, filename: str) -> MeshLookup:
    real = _real(path)
    if not _inside(real, root):
        return MeshLookup(None, problem=f"'{filename}' leads to {real}, outside {root}: not "
                          "read", unsafe=True)
    if not real.is_file():
        return MeshLookup(None, problem=f"'{filename}' is not a file")
    if real.suffix.lower() not in MESH_SUFFIXES:
        return MeshLookup(None, problem=f"'{filename}' ({real.name}) is not a mesh format the "
                          f"viewer draws ({', '.join(MESH_SUFFIXES)}): not read", unsafe=True)
    return MeshLookup(real, root)


def locate_mesh(filename: str, urdf_dir: Path,
                package_dirs: Sequence[str | os.PathLike[str]] = ()) -> MeshLookup:
    """Where URDF mesh ``filename`` leads (module docstring for the rules)."""
    urdf_dir = Path(os.path.abspath(urdf_dir))
    if filename.startswith("package://"):
        package, _, rest = filename[len("package://"):].partition("/")
        if package in ("", ".", "..") or "\\" in package or "\x00" in filename:
            return MeshLookup(None, problem=f"'{filename}': '{package}' is not a package name",
                              unsafe=True)
        refused = None
        for folder, root in _package_dirs(package, urdf_dir, package_dirs):
            candidate = folder / rest
            if not os.path.lexists(candidate):
                continue
            found = _check_file(candidate, root, filename)
            if found.path is not None:
                return found
            refused = refused or found
        return refused or MeshLookup(None, problem=f"'{filename}' not found (looked in the "
                                     "URDF's folder, ROS packages around it, the package "
                                     "folders and ROS_PACKAGE_PATH)")
    if "\x00" in filename:
        return MeshLookup(None, problem="a mesh name holds a NUL byte", unsafe=True)
    path = Path(filename[len("file://"):] if filename.startswith("file://") else filename)
    path = path if path.is_absolute() else urdf_dir / path
    if not os.path.lexists(path):
        return MeshLookup(None, problem=f"'{filename}' not found")
    roots = [_real(urdf_dir)] + [_real(d) for d in _given_dirs(package_dirs) if d.is_dir()]
    found = MeshLookup(None)
    for root in roots:
        found = _check_file(path, root, filename)
        if found.path is not None or not found.unsafe or "outside" not in found.problem:
            return found
    return MeshLookup(None, problem=f"'{filename}' leads to {_real(path)}, outside the URDF's "
                      "folder and the package folders: not read", unsafe=True)


def resolve_mesh(filename: str, urdf_dir: Path,
                 package_dirs: Sequence[str | os.PathLike[str]] = ()) -> Path | None:
    """The file a URDF mesh ``filename`` refers to, or ``None`` if it does not exist or may
    not be read (:func:`locate_mesh`)."""
    return locate_mesh(filename, urdf_dir, package_dirs).path


def collada_problem(path: Path, root: Path) -> str:
    """Why a COLLADA mesh may not be drawn ('' if it may): a DOCTYPE, malformed XML, or a
    texture of its ``library_images`` outside ``root`` or not an image.  Textures are looked
    up as Pinocchio's viewer does (the text of each ``init_from``, relative to the mesh's
    folder), so what is checked is what it would read."""
    if path.stat().st_size > MAX_COLLADA_BYTES:
        return f"{path.name} is larger than {MAX_COLLADA_BYTES >> 20} MB"
    try:
        document = parse_xml_text(path.read_bytes(), f"COLLADA mesh {path.name}")
    except UrdfConventionError as exc:
        return str(exc)
    for library in document.iter():
        if not library.tag.endswith("library_images"):
            continue
        for element in library.iter():
            if "init_from" not in element.tag:
                continue
            if element.text is None or not element.text.strip():  # e.g. 1.5's <ref> form
                return f"{path.name} names a texture in a form the viewer cannot read"
            image = Path(element.text)
            image = _real(image if image.is_absolute() else path.parent / image)
            shown_name = element.text.strip()[:80]
            if not _inside(image, root):
                return f"{path.name} names texture '{shown_name}' outside {root}"
            if not image.is_file():
                return f"{path.name} names texture '{shown_name}', which does not exist"
            with image.open("rb") as handle:
                head = handle.read(8)
            if not head.startswith(IMAGE_SIGNATURES):
                return (f"{path.name} names texture '{shown_name}', which is not an image "
                        "(PNG, JPEG, GIF or BMP)")
    return ""


def visual_urdf_xml(urdf_path: Path, fallback_size_m: float,
                    package_dirs: Sequence[str | os.PathLike[str]] = ()) -> tuple[str, list[str]]:
    """The URDF text with absolute mesh paths, meshes that are missing or may not be read
    replaced by boxes of ``fallback_size_m``; also the list of those mesh names (each one
    warned: :class:`MissingMeshWarning` or :class:`UnsafeMeshWarning`)."""
    _, root = read_urdf_xml(urdf_path)
    missing = []
    for geometry in root.iter("geometry"):
        mesh = geometry.find("mesh")
        if mesh is None:
            continue
        filename = mesh.get("filename", "")
        found = locate_mesh(filename, urdf_path.parent, package_dirs)
        problem, unsafe = found.problem, found.unsafe
        if found.path is not None and found.path.suffix.lower() == ".dae":
            problem = collada_problem(found.path, found.root)
            unsafe = bool(problem)
        if found.path is not None and not problem:
            mesh.set("filename", str(found.path))
            continue
        missing.append(filename)
        if unsafe:
            warnings.warn(f"{urdf_path.name}: mesh {problem}; drawn as a box (meshes are read "
                          "only inside the URDF's folder and its package folders)",
                          UnsafeMeshWarning, stacklevel=3)
        else:
            warnings.warn(f"{urdf_path.name}: mesh '{filename}' not found (looked in the URDF's "
                          "folder, ROS packages around it, the package folders and "
                          "ROS_PACKAGE_PATH); drawn as a box", MissingMeshWarning, stacklevel=3)
        geometry.remove(mesh)
        size = repr(float(fallback_size_m))
        ElementTree.SubElement(geometry, "box", {"size": f"{size} {size} {size}"})
    return ElementTree.tostring(root, encoding="unicode"), missing
