"""Viewer annotations: the scale bar's round length, the nominal overlay's geometry, and the
annotated page in headless Chromium (legend in the DOM, scale bar, target names and nominal
legs drawn)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from browser import chromium, open_scene
from hexapods import HEXAPODS

import gough_pin
from gough_pin.cli import main
from gough_pin.viewer.viz_annotations import format_scale, nominal_leg_points, round_length


@pytest.mark.parametrize("seed", range(5))
def test_round_length_is_the_largest_1_2_5_value_not_above_the_target(seed):
    rng = np.random.default_rng(seed)
    for target in 10.0 ** rng.uniform(-7, 3, size=200):
        value = round_length(target)
        candidates = [m * 10.0**k for k in range(-9, 5) for m in (1, 2, 5)]
        best = max(c for c in candidates if c <= target * (1 + 1e-12))
        assert value == pytest.approx(best, rel=1e-9)


def test_scale_text_uses_the_unit_of_its_length():
    assert format_scale(0.2) == "200 mm" and format_scale(5e-5) == "50 µm"
    assert format_scale(2.0) == "2 m"


def test_nominal_legs_close_at_the_calibrated_readings():
    """The overlay's legs are the nominal model's at the readings the calibrated model needs
    for the pose: each has length reading + nominal offset (closure of the drawing); equal
    models overlay exactly; the exaggeration scales the difference."""
    nominal = HEXAPODS["vertical_horizontal"]()
    rng = np.random.default_rng(0)
    calibrated = nominal.with_parameters(nominal.parameter_vector()
                                         + rng.uniform(-5e-4, 5e-4, 42))
    pose = nominal.home_pose + np.array([0.002, -0.001, 0.001, 0.003, -0.002, 0.004])
    readings = gough_pin.Platform.from_geometry(calibrated).inverse_kinematics(pose)
    points = nominal_leg_points(nominal, calibrated, pose).reshape(6, 2, 3)
    lengths = np.linalg.norm(points[:, 1] - points[:, 0], axis=1)
    assert np.allclose(lengths, readings + nominal.leg_offsets, atol=1e-9)
    assert np.allclose(points[:, 0], nominal.base_anchors)
    same = nominal_leg_points(calibrated, calibrated, pose)
    ten = nominal_leg_points(nominal, calibrated, pose, exaggeration=10.0)
    assert np.allclose(ten - same, 10 * (points.reshape(12, 3) - same), atol=1e-12)


def _render(html, shots, name):
    errors = []
    with chromium() as browser:
        from PIL import Image

        page = open_scene(browser, html.as_uri(), errors)
        legend = page.text_content("#gough-pin-legend") or ""
        page.evaluate("document.getElementById('gough-pin-legend').remove()")
        path = shots / f"{name}.png"
        # the scene loads asynchronously: wait until two shots 2 s apart are identical
        # (textures decoded, everything drawn), at most a minute on a loaded machine
        page.wait_for_timeout(3000)
        previous = page.screenshot()
        for _ in range(30):
            page.wait_for_timeout(2000)
            current = page.screenshot()
            if current == previous:
                break
            previous = current
        path.write_bytes(current)
    return np.asarray(Image.open(path).convert("RGB")).astype(int), legend, errors


def _count(pixels, low, high):
    return int(((pixels >= np.array(low)) & (pixels <= np.array(high))).all(axis=2).sum())


@pytest.mark.slow
def test_annotated_view_in_chromium(tmp_path):
    nominal = gough_pin.load_platform().geometry
    rng = np.random.default_rng(1)
    calibrated = nominal.with_parameters(nominal.parameter_vector()
                                         + rng.uniform(-2e-3, 2e-3, 42))
    model = tmp_path / "calibrated.yaml"
    calibrated.to_yaml(model)
    targets = tmp_path / "targets.yaml"
    radius = 0.8 * float(np.linalg.norm(nominal.platform_anchors[:, :2], axis=1).max())
    targets.write_text(yaml.safe_dump({"targets": [
        [float(radius * math.cos(a)), float(radius * math.sin(a)), 0.03]
        for a in np.radians([0.0, 120.0, 240.0])]}))
    plain, annotated = tmp_path / "plain.html", tmp_path / "annotated.html"
    assert main(["view", "--urdf", str(model), "--no-animate", "--html", str(plain)]) == 0
    assert main(["view", "--urdf", str(model), "--no-animate", "--targets", str(targets),
                 "--nominal", str(gough_pin.load_platform().source), "--exaggerate", "20",
                 "--html", str(annotated)]) == 0
    base, base_legend, base_errors = _render(plain, tmp_path, "plain")
    full, legend, errors = _render(annotated, tmp_path, "annotated")
    assert base_errors == [] and errors == []
    assert "scale bar" in base_legend and "nominal" not in base_legend
    for entry in ("nominal model", "tracker targets", "scale bar", "stroke end"):
        assert entry in legend
    # the scale bar and its text are the only near-black things in the scene
    assert _count(base, (0, 0, 0), (60, 60, 60)) > 40
    # the nominal legs: green lines that the plain view does not have
    green = ((10, 120, 30), (80, 200, 110))
    assert _count(full, *green) > _count(base, *green) + 100
    # the targets' names: white label boxes above the platform
    white = ((225, 225, 225), (255, 255, 255))
    assert _count(full, *white) > _count(base, *white) + 200
