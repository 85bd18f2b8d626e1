"""URDF writing, reading back the 42 parameters, and convention errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

import gough_pin
from gough_pin.errors import UrdfConventionError
from gough_pin.kinematics.geometry import reference_geometry
from gough_pin.kinematics.urdf import read_urdf, side_file_path, urdf_text, write_urdf


def _perturbed_geometry(seed: int = 3):
    g = reference_geometry()
    rng = np.random.default_rng(seed)
    return g.with_parameters(g.parameter_vector() + rng.uniform(-5e-3, 5e-3, 42))


def test_geometry_urdf_pinocchio_geometry_round_trip_is_exact(tmp_path: Path) -> None:
    g = _perturbed_geometry()
    urdf, side = write_urdf(g, tmp_path / "robot.urdf")
    assert side == side_file_path(urdf) and side.exists()
    loaded = read_urdf(urdf)
    assert loaded.geometry.allclose(g, atol=0.0)
    assert loaded.model.nq == 25 and loaded.model.nv == 24


def test_bundled_urdf_is_what_the_writer_produces() -> None:
    bundled = gough_pin.BUNDLED_DIR / "gough.urdf"
    assert bundled.read_text() == urdf_text(reference_geometry(), robot_name="gough")
    assert gough_pin.load_platform().geometry.allclose(reference_geometry(), 0.0)


def test_load_platform_from_yaml_urdf_and_bad_suffix(tmp_path: Path) -> None:
    g = _perturbed_geometry(5)
    g.to_yaml(tmp_path / "g.yaml")
    write_urdf(g, tmp_path / "g.urdf")
    assert gough_pin.load_platform(tmp_path / "g.yaml").geometry.allclose(g, 0.0)
    assert gough_pin.load_platform(tmp_path / "g.urdf").geometry.allclose(g, 0.0)
    with pytest.raises(UrdfConventionError, match="unknown platform file type '.txt'"):
        gough_pin.load_platform(tmp_path / "g.txt")


def _broken(tmp_path: Path, old: str, new: str, count: int = 1) -> Path:
    urdf, _ = write_urdf(reference_geometry(), tmp_path / "robot.urdf")
    text = urdf.read_text()
    assert old in text
    urdf.write_text(text.replace(old, new, count))
    return urdf


def test_missing_leg_joint_is_named(tmp_path: Path) -> None:
    urdf = _broken(tmp_path, 'name="leg6_prismatic"', 'name="leg6_slider"')
    with pytest.raises(UrdfConventionError, match="joint 'leg6_prismatic' is missing"):
        read_urdf(urdf)


def test_wrong_joint_type_is_named(tmp_path: Path) -> None:
    urdf = _broken(tmp_path, '<axis xyz="0 1 0"/>', '<axis xyz="0 0 1"/>')
    with pytest.raises(UrdfConventionError, match="joint 'leg1_u2' has type JointModelRZ"):
        read_urdf(urdf)
    urdf = _broken(tmp_path, 'type="floating"', 'type="fixed"')
    with pytest.raises(UrdfConventionError, match="joint 'platform_joint' is missing"):
        read_urdf(urdf)


def test_missing_closure_frame_is_named(tmp_path: Path) -> None:
    urdf, side = write_urdf(reference_geometry(), tmp_path / "robot.urdf")
    data = yaml.safe_load(side.read_text())
    data["closed_loop"][2][1] = "platform_anchor_9"
    side.write_text(yaml.safe_dump(data))
    with pytest.raises(UrdfConventionError, match="closure frame 'platform_anchor_9' is missing"):
        read_urdf(urdf)


def test_closure_on_the_wrong_leg_is_named(tmp_path: Path) -> None:
    urdf, side = write_urdf(reference_geometry(), tmp_path / "robot.urdf")
    data = yaml.safe_load(side.read_text())
    data["closed_loop"][0][0] = "leg2_tip"
    side.write_text(yaml.safe_dump(data))
    with pytest.raises(UrdfConventionError, match="'leg2_tip' must be on leg 1"):
        read_urdf(urdf)


def test_missing_side_file_and_bad_xml(tmp_path: Path) -> None:
    urdf, side = write_urdf(reference_geometry(), tmp_path / "robot.urdf")
    side.unlink()
    with pytest.raises(UrdfConventionError, match="side file robot.closures.yaml is missing"):
        read_urdf(urdf)
    write_urdf(reference_geometry(), urdf)
    urdf.write_text("<robot name='x'><link name='base'></robot")
    with pytest.raises(UrdfConventionError, match="not well-formed XML: unclosed token"):
        read_urdf(urdf)
    with pytest.raises(UrdfConventionError, match="does not exist"):
        read_urdf(tmp_path / "nowhere.urdf")


def test_side_file_with_too_few_closures(tmp_path: Path) -> None:
    urdf, side = write_urdf(reference_geometry(), tmp_path / "robot.urdf")
    data = yaml.safe_load(side.read_text())
    data["closed_loop"] = data["closed_loop"][:5]
    side.write_text(yaml.safe_dump(data))
    with pytest.raises(UrdfConventionError, match="must list 6 frame pairs"):
        read_urdf(urdf)


def test_follows_own_convention_agrees_with_a_full_parse(tmp_path):
    """The byte pre-check (no "platform_joint", no character reference: not ours) gives the
    answer of parsing every joint name, on the bundled URDF, the foreign test models, ours
    with the name written as character references, ours with platform_joint renamed, and a
    missing file."""
    import xml.etree.ElementTree as ElementTree

    from gough_pin.kinematics.urdf import (
        PLATFORM_JOINT,
        follows_own_convention,
        leg_joint_names,
    )

    here = Path(__file__).resolve().parent
    bundled = here.parent / "urdf" / "gough.urdf"
    text = bundled.read_text()
    referenced = tmp_path / "referenced.urdf"  # &#112; is "p": parsed, still ours
    referenced.write_text(text.replace(f'"{PLATFORM_JOINT}"', '"&#112;latform_joint"'))
    renamed = tmp_path / "renamed.urdf"
    renamed.write_text(text.replace(f'"{PLATFORM_JOINT}"', '"top_joint"'))
    files = [bundled, here / "foreign" / "cad_export" / "hexapod.urdf",
             here / "foreign" / "leg_chain" / "hexapod.urdf", referenced, renamed]
    wanted = {PLATFORM_JOINT} | {name for leg in range(1, 7) for name in leg_joint_names(leg)}
    answers = []
    for path in files:
        names = {joint.get("name") for joint in ElementTree.parse(path).getroot().iter("joint")}
        assert follows_own_convention(path) == (wanted <= names), path
        answers.append(wanted <= names)
    assert answers == [True, False, False, True, False]
    assert follows_own_convention(tmp_path / "missing.urdf") is False
