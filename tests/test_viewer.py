"""meshcat viewer with a real server and a real headless Chromium."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from gough_pin.cli import main
from gough_pin.design.planner import plan
from gough_pin.viewer.screenshot import ORANGE, RED, screenshot
from gough_pin.viewer.viz import PlatformViewer, feasible_path

pytestmark = pytest.mark.slow


@pytest.fixture
def viewer(platform):
    with PlatformViewer(platform) as v:
        yield v
    assert v.server.process.poll() is not None  # server really stopped


def test_live_viewer_renders_the_platform(viewer, platform, tmp_path):
    viewer.display(platform.geometry.home_pose)
    shot = screenshot(viewer.url, tmp_path / "live.png")
    assert shot.count(*ORANGE) > 800, "the legs' orange is missing from the live view"
    assert shot.count(*RED) < 50, "no leg is at a stroke limit at home"
    # meshcat's live page asks for a favicon the server does not have: nothing else may fail
    assert [e for e in shot.errors if "404" not in e] == []


def test_static_html_with_plan_and_limits(viewer, platform, tmp_path):
    result = plan(platform, 12)
    viewer.show_poses(result.candidates.poses, "candidates", chosen=False)
    viewer.show_poses(result.poses, "chosen")
    viewer.display(result.poses[0])  # a corner: every leg at a stroke end
    assert viewer.limits_reached(result.poses[0]).all()
    page = viewer.save_html(tmp_path / "plan.html")
    shot = screenshot(page.as_uri(), tmp_path / "static.png")
    assert shot.errors == []
    assert shot.count(*RED) > 500, "legs at a stroke limit must be drawn red"


def test_workspace_hull_is_drawn(viewer):
    before = len(viewer.static_html())
    viewer.show_workspace(samples=400, seed=1)
    assert len(viewer.static_html()) > before + 2_000  # the hull mesh is in the scene


def test_animation_is_embedded_and_paths_stay_feasible(viewer, platform, tmp_path):
    result = plan(platform, 8)
    path, report = feasible_path(platform, result.poses, steps=8)
    assert report.infeasible_segments == 0
    assert platform.is_feasible(path).all()
    still = len(viewer.static_html())
    report = viewer.animate(result.poses, steps_per_segment=8)
    assert report.frames == len(path)
    # the page embeds one keyframe per frame for every visual: it grows with the animation
    assert len(viewer.static_html()) > still + 500 * report.frames


def test_cli_view_html_and_live_leave_no_server(tmp_path, capsys, meshcat_servers):
    before = meshcat_servers()
    plan_path = tmp_path / "plan.json"
    assert main(["plan", "-n", "8", "--out", str(plan_path)]) == 0
    html = tmp_path / "plan.html"
    assert main(["view", "--plan", str(plan_path), "--html", str(html), "--steps", "4"]) == 0
    assert html.stat().st_size > 100_000
    assert main(["view", "--plan", str(plan_path), "--no-animate", "--seconds", "0"]) == 0
    assert "meshcat viewer at http://127.0.0.1:" in capsys.readouterr().out
    assert meshcat_servers() == before
    done = subprocess.run([sys.executable, "-m", "gough_pin.cli", "view", "--plan",
                           str(plan_path), "--html", str(tmp_path / "b.html"), "--steps", "2"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert meshcat_servers() == before


def test_killed_live_viewer_stops_its_server(tmp_path, meshcat_servers):
    before = meshcat_servers()
    plan_path = tmp_path / "plan.json"
    assert main(["plan", "-n", "8", "--out", str(plan_path)]) == 0
    process = subprocess.Popen([sys.executable, "-m", "gough_pin.cli", "view", "--plan",
                                str(plan_path), "--no-animate"], stdout=subprocess.PIPE,
                               text=True)
    try:
        for line in process.stdout:
            if "meshcat viewer at" in line:
                break
        assert len(meshcat_servers() - before) == 1
        process.terminate()
        assert process.wait(timeout=30) == 0
    finally:
        if process.poll() is None:
            process.kill()
    assert meshcat_servers() == before


def _leg_pixels(geometry, tmp_path, name):
    """Orange + red pixels of the static page of ``geometry`` at its first corner pose."""
    from gough_pin import Platform

    platform = Platform.from_geometry(geometry)
    corner = plan(platform, 7, method="random").poses[0]
    with PlatformViewer(platform) as v:
        v.show_poses([corner], "chosen")
        v.display(corner)
        page = v.save_html(tmp_path / f"{name}.html")
    shot = screenshot(page.as_uri(), tmp_path / f"{name}.png")
    assert shot.errors == []
    return shot.count(*ORANGE) + shot.count(*RED)


def test_the_view_does_not_depend_on_the_platform_size(platform, tmp_path):
    # camera, discs, sleeves and markers scale with the platform: a stage 100x smaller
    # must look the same (an absolute 8 mm marker or camera distance would fill or lose it)
    reference = _leg_pixels(platform.geometry, tmp_path, "default")
    small = _leg_pixels(platform.geometry.scaled(0.01), tmp_path, "small")
    assert reference > 800
    assert small == pytest.approx(reference, rel=0.15)


def test_pose_limits_bound_the_animation_and_are_drawn(platform):
    from gough_pin import Platform
    from gough_pin.kinematics.geometry import Geometry

    data = platform.geometry.to_dict()
    data["pose_limits"] = {"x": [-0.1, 0.1], "y": [-0.1, 0.1]}
    limited = Platform.from_geometry(Geometry.from_dict(data))
    poses = plan(limited, 10).poses
    path, report = feasible_path(limited, poses, steps=10)
    assert report.infeasible_segments == 0
    assert np.abs(path[:, :2] - limited.geometry.home_pose[:2]).max() <= 0.1
    with PlatformViewer(limited) as v:
        before = len(v.static_html())
        v.show_workspace(samples=300, seed=1)
        with_limits = len(v.static_html())
    with PlatformViewer(platform) as v:
        base = len(v.static_html())
        v.show_workspace(samples=300, seed=1)
        without = len(v.static_html())
    assert with_limits - before > without - base  # the limits box is in the scene too


GREEN = ((20, 90, 30), (90, 200, 110))  # the CAD model's plate parts (0.2, 0.6, 0.3), shaded


@pytest.mark.parametrize("name", ["leg_chain", "cad_export"])
def test_an_imported_model_is_drawn_with_the_users_meshes(name, tmp_path):
    from foreign_models import FOREIGN_DIR

    import gough_pin

    platform = gough_pin.load_platform(FOREIGN_DIR / name / "hexapod.urdf")
    result = plan(platform, 12)
    with PlatformViewer(platform) as viewer:
        assert viewer.missing_meshes == []
        names = {g.name for g in viewer.visual_model.geometryObjects}
        assert all(g.meshPath.endswith((".stl", ".obj")) for g in
                   viewer.visual_model.geometryObjects), names  # the user's meshes only
        viewer.show_poses(result.poses, "chosen")
        viewer.display(result.poses[0])  # a corner: all six legs red
        assert viewer.limits_reached(result.poses[0]).all()
        shot = screenshot(viewer.url, tmp_path / f"{name}.png")
    assert shot.count(*ORANGE) > 300, "the user's leg meshes are missing"
    assert shot.count(*RED) > 300, "the stroke-end sleeves are missing"
    if name == "cad_export":
        assert shot.count(*GREEN) > 1000, "the CAD plate meshes are missing"
    assert [e for e in shot.errors if "404" not in e] == []


def test_a_missing_mesh_is_a_warning_and_a_box(tmp_path):
    from foreign_models import leg_chain_model, write_model

    import gough_pin
    from gough_pin.kinematics.model_import.meshes import MissingMeshWarning

    urdf = write_model(leg_chain_model(), tmp_path / "model")
    (urdf.parent / "meshes" / "plateau.obj").unlink()
    platform = gough_pin.load_platform(urdf)
    with pytest.warns(MissingMeshWarning, match=r"mesh 'meshes/plateau.obj' not found"):
        viewer = PlatformViewer(platform)
    with viewer:
        assert viewer.missing_meshes == ["meshes/plateau.obj"]
        boxes = [g for g in viewer.visual_model.geometryObjects if not g.meshPath.endswith(
            (".stl", ".obj"))]
        assert len(boxes) == 1 and boxes[0].parentJoint == platform.imported.model.getJointId(
            "pied1_rotule_3")
        html = tmp_path / "view.html"
        viewer.save_html(html)
    shot = screenshot(html.as_uri(), tmp_path / "missing.png")
    assert shot.count(*ORANGE) > 300 and shot.errors == []


MAGENTA = ((150, 0, 150), (255, 90, 255))  # the targets' 0xD020D0, shaded


def test_tracker_targets_ride_on_the_platform(platform, tmp_path, capsys):
    targets = tmp_path / "targets.yaml"
    targets.write_text("targets: [[0.25, 0.0, 0.03], [-0.12, 0.21, 0.03], [-0.12, -0.21, 0.03]]\n")
    plan_file, html = tmp_path / "plan.json", tmp_path / "view.html"
    assert main(["plan", "-n", "30", "--device", "points", "--targets", str(targets),
                 "--out", str(plan_file)]) == 0
    assert main(["view", "--plan", str(plan_file), "--targets", str(targets), "--html",
                 str(html), "--steps", "2"]) == 0
    with PlatformViewer(platform) as viewer:
        viewer.show_targets([[0.25, 0.0, 0.03], [-0.12, 0.21, 0.03], [-0.12, -0.21, 0.03]])
        viewer.display(platform.geometry.home_pose)
        shot = screenshot(viewer.url, tmp_path / "targets.png")
        # they follow the displayed pose
        pose = platform.geometry.home_pose + np.array([0.02, 0.0, 0.01, 0.0, 0.0, 0.1])
        transform = viewer._target_transforms(pose)["targets/1"]
        expected = pose[:3] + np.array([0.25 * np.cos(0.1), 0.25 * np.sin(0.1), 0.03])
        assert np.abs(transform[:3, 3] - expected).max() < 1e-12
    with PlatformViewer(platform) as viewer:
        bare = screenshot(viewer.url, tmp_path / "bare.png")
    assert shot.count(*MAGENTA) > 100, "the targets are not drawn"
    assert bare.count(*MAGENTA) < 5
