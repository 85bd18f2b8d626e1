"""Untrusted XML in: URDF and COLLADA files checked before any C++ parser sees them.

A model file comes from elsewhere (a vendor, a CAD export, a download), and the native URDF
and mesh parsers are not built for hostile input: nested entities in a robot name ("billion
laughs") crashed the URDF parser with SIGSEGV, external entities name local files.  So every
URDF gough_pin reads (:func:`read_urdf_xml`), and every COLLADA mesh the viewer draws, is first
parsed by ``defusedxml`` with document type declarations refused: no DOCTYPE, hence no entity
of any kind.  URDFs never need one.  The URDF's joints are also checked for what the native
parser accepts and the maths cannot use: a zero or non-finite rotation/translation axis, and
limits with ``lower > upper``.  Each problem is a one-line error naming the file (and the
joint).  The native parser is then given the checked text, not the path, so it reads exactly
what was checked.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ElementTree

import defusedxml
import defusedxml.ElementTree as SafeElementTree

from gough_pin.errors import UrdfConventionError

#: URDF joint types whose ``<axis>`` is used (fixed and floating joints ignore theirs, and
#: CAD exporters write ``<axis xyz="0 0 0"/>`` on fixed joints).
AXIS_JOINT_TYPES = ("revolute", "continuous", "prismatic", "planar")


def parse_xml_text(text: str | bytes, source: str,
                   error: type[Exception] = UrdfConventionError) -> ElementTree.Element:
    """The root element of XML ``text`` (named ``source`` in errors); a DOCTYPE (entities,
    external references) or malformed XML raise ``error`` with a one-line message."""
    try:
        return SafeElementTree.fromstring(text, forbid_dtd=True, forbid_entities=True,
                                          forbid_external=True)
    except defusedxml.DTDForbidden:
        raise error(f"{source} declares a DOCTYPE (entity declarations, external entities): "
                    "refused, a model file needs none; remove the <!DOCTYPE ...> block"
                    ) from None
    except defusedxml.DefusedXmlException as exc:  # entities / external refs (no DTD: rare)
        raise error(f"{source}: refused XML construct ({type(exc).__name__})") from None
    except ElementTree.ParseError as exc:
        raise error(f"{source} is not well-formed XML: {' '.join(str(exc).split())}") from None


def read_xml_file(path: str | os.PathLike[str], what: str,
                  error: type[Exception] = UrdfConventionError
                  ) -> tuple[str, ElementTree.Element]:
    """``(text, root)`` of the ``what`` XML file at ``path`` (:func:`parse_xml_text`); a
    missing, binary or non-UTF-8 file raises ``error`` naming it."""
    source = f"{what} file {path}"
    from gough_pin.io.fileio import read_text_file

    text = read_text_file(path, source, "UTF-8 XML", error, encoding="utf-8-sig")  # BOM dropped
    if "\x00" in text:
        raise error(f"{source} is not a text (UTF-8 XML) file (it holds NUL bytes)")
    return text, parse_xml_text(text, source, error)


def _numbers(text: str | None) -> list[float] | None:
    try:
        return [float(v) for v in (text or "").split()]
    except ValueError:
        return None


def check_urdf_joints(root: ElementTree.Element, source: str) -> None:
    """Refuse joints the kinematics cannot use: an ``<axis>`` that is not three finite
    numbers of non-zero length, ``<limit>`` bounds that are not numbers, NaN, or
    ``lower > upper`` (:class:`UrdfConventionError` naming the joint)."""
    for joint in root.iter("joint"):
        name = joint.get("name", "?")
        kind = joint.get("type", "")
        axis = joint.find("axis")
        if axis is not None and kind in AXIS_JOINT_TYPES:
            xyz = _numbers(axis.get("xyz", "1 0 0"))
            if xyz is None or len(xyz) != 3 or not all(math.isfinite(v) for v in xyz):
                raise UrdfConventionError(
                    f"{source}: joint '{name}' ({kind}) has axis xyz=\"{axis.get('xyz')!s:.40}\""
                    "; expected three finite numbers")
            if math.hypot(*xyz) == 0.0:
                raise UrdfConventionError(
                    f"{source}: joint '{name}' ({kind}) has a zero axis (xyz=\"0 0 0\"): it "
                    "moves along no direction; give the joint's axis")
        limit = joint.find("limit")
        if limit is None or kind not in ("revolute", "prismatic"):
            continue
        bounds = {}
        for key in ("lower", "upper"):
            value = _numbers(limit.get(key, "0"))
            if value is None or len(value) != 1 or math.isnan(value[0]):
                raise UrdfConventionError(
                    f"{source}: joint '{name}' has limit {key}=\"{limit.get(key)!s:.40}\"; "
                    "expected a number")
            bounds[key] = value[0]
        if bounds["lower"] > bounds["upper"]:
            raise UrdfConventionError(
                f"{source}: joint '{name}' ({kind}) has limit lower {bounds['lower']:g} > "
                f"upper {bounds['upper']:g}; swap them")


def read_urdf_xml(path: str | os.PathLike[str]) -> tuple[str, ElementTree.Element]:
    """``(text, root)`` of the URDF at ``path``, parsed safely and its joints checked
    (module docstring); give the native parser ``text``."""
    text, root = read_xml_file(path, "URDF")
    if root.tag != "robot":
        raise UrdfConventionError(f"URDF file {path}: the root element is <{root.tag:.40}>, "
                                  "expected <robot>")
    check_urdf_joints(root, f"URDF file {path}")
    return text, root
