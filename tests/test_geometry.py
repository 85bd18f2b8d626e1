"""Geometry: file format, validation errors, parameter vector."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from gough_pin.errors import GeometryError
from gough_pin.kinematics.geometry import (
    Geometry,
    circular_anchors,
    parameter_names,
    reference_geometry,
)


def test_reference_geometry_matches_its_definition() -> None:
    g = reference_geometry()
    radii_base = np.linalg.norm(g.base_anchors, axis=1)
    radii_platform = np.linalg.norm(g.platform_anchors, axis=1)
    np.testing.assert_allclose(radii_base, 0.5)
    np.testing.assert_allclose(radii_platform, 0.3)
    angles = np.degrees(np.arctan2(g.base_anchors[:, 1], g.base_anchors[:, 0])) % 360
    np.testing.assert_allclose(angles, np.array([-10, 10, 110, 130, 230, 250]) % 360)
    angles = np.degrees(np.arctan2(g.platform_anchors[:, 1], g.platform_anchors[:, 0])) % 360
    np.testing.assert_allclose(angles, np.array([-50, 50, 70, 170, 190, 290]) % 360, atol=1e-12)


def test_yaml_round_trip(tmp_path) -> None:
    g = reference_geometry()
    path = g.to_yaml(tmp_path / "g.yaml")
    assert Geometry.from_yaml(path).allclose(g, atol=0.0)


def test_bundled_yaml_is_the_reference_geometry() -> None:
    from gough_pin import BUNDLED_DIR

    assert Geometry.from_yaml(BUNDLED_DIR / "gough.yaml").allclose(reference_geometry(), 0.0)


def test_parameter_vector_round_trip() -> None:
    g = reference_geometry()
    vector = g.parameter_vector()
    assert vector.shape == (42,)
    assert len(parameter_names()) == 42 and parameter_names()[6] == "l1"
    np.testing.assert_array_equal(vector[0:3], g.base_anchors[0])
    np.testing.assert_array_equal(vector[3:6], g.platform_anchors[0])
    assert vector[6] == g.leg_offsets[0]
    shifted = g.with_parameters(vector + 1e-3)
    np.testing.assert_allclose(shifted.parameter_vector(), vector + 1e-3)


def _data() -> dict:
    return reference_geometry().to_dict()


@pytest.mark.parametrize(
    ("key", "value", "fragment"),
    [
        ("base_anchors", [[0.0, 0.0, 0.0]] * 5, "'base_anchors' must have shape (6, 3)"),
        ("platform_anchors", [[0.1, 0.2]] * 6, "'platform_anchors' must have shape (6, 3)"),
        ("leg_offsets", [0.6, 0.6, float("nan"), 0.6, 0.6, 0.6], "'leg_offsets' holds a non-fin"),
        ("reading_range", [0.18, 0.0], "'reading_range' needs min < max"),
        ("reading_range", [0.1, 0.1], "'reading_range' needs min < max"),
        ("home_pose", [0, 0, 0.9, 0, 0, 0], "'home_pose': leg 1 reads"),
        ("home_pose", [0, 0, 0.6, 0], "'home_pose' must have shape (6,)"),
        ("leg_diameter", -0.01, "'leg_diameter' must be >= 0"),
        ("leg_diameter", "thick", "'leg_diameter' must hold numbers"),
        ("joint_limits_deg", {"base": 40.0}, "'joint_limits_deg' must be a mapping"),
        ("joint_limits_deg", {"base": 40.0, "platform": 95.0}, "(0, 90) deg"),
        ("base_anchors", "not a list", "'base_anchors' must hold numbers"),
    ],
)
def test_bad_geometry_names_the_key(key: str, value: object, fragment: str) -> None:
    data = _data()
    data[key] = value
    with pytest.raises(GeometryError) as info:
        Geometry.from_dict(data)
    assert fragment in str(info.value)


def test_missing_and_unknown_keys() -> None:
    data = _data()
    del data["leg_offsets"]
    with pytest.raises(GeometryError, match="missing geometry key.*leg_offsets"):
        Geometry.from_dict(data)
    data = _data()
    data["legs"] = 6
    with pytest.raises(GeometryError, match="unknown geometry key.*legs"):
        Geometry.from_dict(data)


def test_equal_angular_spacing_is_architecturally_singular() -> None:
    angles = [-10, 10, 110, 130, 230, 250]
    with pytest.raises(GeometryError, match="architecturally singular"):
        Geometry(circular_anchors(0.5, angles), circular_anchors(0.3, angles), np.full(6, 0.6))


def test_malformed_yaml_files(tmp_path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("base_anchors: [[1, 2, 3]\n  - oops: [")
    with pytest.raises(GeometryError, match="not valid YAML"):
        Geometry.from_yaml(bad)
    with pytest.raises(GeometryError, match="does not exist"):
        Geometry.from_yaml(tmp_path / "absent.yaml")
    listed = tmp_path / "list.yaml"
    listed.write_text(yaml.safe_dump([1, 2, 3]))
    with pytest.raises(GeometryError, match="expected a mapping"):
        Geometry.from_yaml(listed)
