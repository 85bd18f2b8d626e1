"""``view --targets`` with any instrument file: a ballbar drawn in a real meshcat scene, read
back from the scene tree of a real headless Chromium (positions, bar length, animation), and
seen in its screenshots; a pose device's frame; malformed files refused in one line."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import yaml
from browser import chromium, open_scene
from hexapods import ANY_HEXAPODS

import gough_pin
from gough_pin.cli import main
from gough_pin.kinematics.workspace_sampling import random_feasible_poses
from gough_pin.measurement.ballbar import BallbarDevice
from gough_pin.measurement.devices import PoseDevice, write_device
from gough_pin.viewer import viz_instruments
from gough_pin.viewer.viz import PlatformViewer, feasible_path

BALL = ["ballbar", "platform_ball"]


def _station(s):
    return ["ballbar", "stations", f"C{s + 1}"]


def _bar(s):
    return ["ballbar", "bars", f"C{s + 1}"]


def _ballbar_for(geometry) -> BallbarDevice:
    """A ballbar sized and placed for ``geometry`` (no absolute length): the platform ball
    above the platform anchors' centroid, two table balls beside the base, towards the
    default camera."""
    scale = geometry.length_scale_m
    ball = geometry.platform_anchors.mean(axis=0) + [0.02 * scale, -0.03 * scale, 0.1 * scale]
    centre = geometry.base_anchors.mean(axis=0)
    reach = 1.2 * float(np.linalg.norm(geometry.base_anchors - centre, axis=1).max())
    angles = np.radians([-20.0, -75.0])
    stations = centre + np.stack([reach * np.cos(angles), reach * np.sin(angles),
                                  np.full(2, 0.05 * scale)], axis=1)
    return BallbarDevice(ball, stations)


def _pinocchio_ball(platform, pose, ball_m):
    """The platform ball in the base frame from the Pinocchio model's platform frame at
    ``pose`` (the loop-closed configuration), not from the viewer's rotation formula."""
    data = platform.model.createData()
    pin.framesForwardKinematics(platform.model, data, platform.configuration(pose))
    return data.oMf[platform.platform_frame_id].act(np.asarray(ball_m, dtype=float))


READ_SCENE = """(paths) => {
  const root = viewer.scene_tree.find(["meshcat"]).object.parent;
  root.updateMatrixWorld(true);
  const inverse = root.matrixWorld.clone().invert();
  const camera = viewer.camera;
  camera.updateMatrixWorld(true);
  const canvas = viewer.renderer.domElement;
  const out = {};
  for (const p of paths) {
    const node = viewer.scene_tree.find(["meshcat", ...p]).object;
    const shape = viewer.scene_tree.find(["meshcat", ...p, "<object>"]).object;
    const relative = inverse.clone().multiply(node.matrixWorld);
    const at = node.position.clone().setFromMatrixPosition(node.matrixWorld).project(camera);
    const parameters = (shape.geometry && shape.geometry.parameters) || {};
    out[p.join("/")] = {
      matrix: Array.from(relative.elements), mesh: !!shape.isMesh,
      radius: parameters.radius !== undefined ? parameters.radius : parameters.radiusTop,
      height: parameters.height,
      pixel: [(at.x + 1) / 2 * canvas.clientWidth, (1 - at.y) / 2 * canvas.clientHeight]};
  }
  return out;
}"""
HAS_MESH = """(p) => !!viewer.scene_tree.find(["meshcat", ...p, "<object>"]).object.isMesh"""


def _browse(url, paths, shot, seek_s=None, legend=False, hide=None):
    """Open ``url`` in headless Chromium, wait for the first node's mesh, optionally pause
    the animation at ``seek_s``, read ``paths`` from the scene tree (matrices relative to
    the scene root, i.e. the viewer's up rotation times ours; shape sizes; pixel of each
    node's origin) and save a screenshot (with the node ``hide`` hidden: the same view
    without it); also the legend text and page errors."""
    errors = []
    with chromium() as browser:
        from PIL import Image

        page = open_scene(browser, url, errors)
        page.wait_for_function(HAS_MESH, arg=paths[0], timeout=60_000)
        text = ""
        if legend:
            text = page.text_content("#gough-pin-legend") or ""
            page.evaluate("document.getElementById('gough-pin-legend').remove()")
        if seek_s is not None:
            page.evaluate("t => { viewer.animator.pause(); viewer.animator.seek(t); }",
                          seek_s)
        page.wait_for_timeout(3000)  # textures and a few frames drawn
        scene = page.evaluate(READ_SCENE, paths)
        if hide is not None:
            page.evaluate("""(p) => { viewer.scene_tree.find(["meshcat", ...p]).object
                                      .visible = false; viewer.set_dirty(); }""", hide)
            page.wait_for_timeout(1000)
        page.screenshot(path=str(shot))
    pixels = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    matrices = {k: np.array(v["matrix"]).reshape(4, 4).T for k, v in scene.items()}
    return scene, matrices, pixels, text, errors


def _cyan(pixels):
    """The platform ball's cyan (0x00B4D2) under meshcat's lights: red well below green,
    green about blue (the sky-blue background and the blue platform plate have blue well
    above green)."""
    r, g, b = pixels[..., 0], pixels[..., 1], pixels[..., 2]
    return (g > 90) & (r < 0.5 * g) & (np.abs(g - b) < 45)


def _yellow_green(pixels):
    """The table balls' 0xA0D020: green high, red between half and most of it, blue low
    (the legs' orange has red above green, the nominal green has red below half)."""
    r, g, b = pixels[..., 0], pixels[..., 1], pixels[..., 2]
    return (g > 100) & (b < 0.45 * g) & (r > 0.45 * g) & (r < 0.95 * g)


def _near(mask, pixel, radius_px):
    rows, cols = np.ogrid[:mask.shape[0], :mask.shape[1]]
    disc = (cols - pixel[0]) ** 2 + (rows - pixel[1]) ** 2 <= radius_px**2
    return int((mask & disc).sum())


def _check_scene(viewer_up, device, platform, pose, scene, matrices):
    """The scene tree against the ballbar's own geometry at ``pose``: the platform ball at
    P + R t (from Pinocchio), the table balls at the stations, each bar from station to
    ball with the ballbar's reading as length."""
    up = viewer_up[:3, :3]
    scale = platform.length_scale_m
    ball = _pinocchio_ball(platform, pose, device.platform_ball_m)
    assert scene["/".join(BALL)]["mesh"]
    assert np.abs(matrices["/".join(BALL)][:3, 3] - up @ ball).max() < 1e-6 * max(scale, 1)
    for s, station in enumerate(device.stations_m):
        key = "/".join(_station(s))
        assert scene[key]["mesh"]
        assert np.abs(matrices[key][:3, 3] - up @ station).max() < 1e-6 * max(scale, 1)
        bar = matrices["/".join(_bar(s))]
        reading = BallbarDevice(device.platform_ball_m, device.stations_m,
                                np.array([s])).measure(pose[None])[0, 0]
        height = scene["/".join(_bar(s))]["height"]
        length = np.linalg.norm(bar[:3, 1]) * height  # the cylinder's axis is its y
        assert length == pytest.approx(reading, rel=1e-5)
        assert np.abs(bar[:3, 3] - up @ (ball + station) / 2).max() < 1e-6 * max(scale, 1)
        axis = bar[:3, 1] / np.linalg.norm(bar[:3, 1])
        assert abs(abs(axis @ (up @ (ball - station))) / reading - 1) < 1e-6


@pytest.mark.slow
@pytest.mark.parametrize("shape", ["default", "small_instrument"])
def test_ballbar_in_the_scene_tree_and_on_screen(shape, tmp_path):
    """On the bundled platform and on the small off-centre instrument: the scene tree holds
    the balls and bars where the ballbar's geometry puts them at a random feasible pose, the
    ball sizes are the same fraction of each platform, and the screenshot shows the cyan
    platform ball where it projects and the yellow-green table balls where they project
    (absent from the same view without the ballbar)."""
    platform = gough_pin.load_platform() if shape == "default" else \
        gough_pin.Platform.from_geometry(ANY_HEXAPODS[shape]())
    device = _ballbar_for(platform.geometry)
    pose = random_feasible_poses(platform, 3, seed=11)[1]
    paths = [BALL] + [_station(s) for s in range(2)] + [_bar(s) for s in range(2)]
    with PlatformViewer(platform) as viewer:
        viewer.display(pose)
        bare = _browse(viewer.url, [["plates", "platform"]], tmp_path / f"{shape}_bare.png")[2]
        viz_instruments.show_ballbar(viewer, device.platform_ball_m, device.stations_m)
        viewer.display(pose)
        scene, matrices, pixels, _, errors = _browse(viewer.url, paths,
                                                      tmp_path / f"{shape}_ballbar.png")
        _check_scene(viewer.up_rotation, device, platform, pose, scene, matrices)
        # the bars hidden: the ball's cyan alone where the ball projects
        viz_instruments.show_ballbar(viewer, device.platform_ball_m, device.stations_m,
                                     bar_stations=[])
        viewer.display(pose)
        _, _, balls_only, _, _ = _browse(viewer.url, paths[:3],
                                         tmp_path / f"{shape}_balls.png")
    assert [e for e in errors if "404" not in e] == []
    scale = platform.length_scale_m
    assert scene["/".join(BALL)]["radius"] == pytest.approx(
        viz_instruments.BALL_RADIUS * scale, rel=1e-6)
    assert scene["/".join(_bar(0))]["radius"] == pytest.approx(
        viz_instruments.BAR_RADIUS * scale, rel=1e-6)
    ball_px = scene["/".join(BALL)]["pixel"]
    assert _near(_cyan(balls_only), ball_px, 12) > 40, "no cyan ball where it projects"
    assert _near(_cyan(bare), ball_px, 12) < 5
    assert _cyan(pixels).sum() > _cyan(balls_only).sum() + 30, "the bars are not drawn"
    for s in range(2):
        at = scene["/".join(_station(s))]["pixel"]
        assert _near(_yellow_green(balls_only), at, 12) > 30, f"no table ball C{s + 1}"
        assert _near(_yellow_green(bare), at, 12) < 5


@pytest.mark.slow
def test_cli_ballbar_file_animates_with_the_plan(tmp_path, capsys):
    """``view --plan P --targets B.yaml --html``: the page's legend names the ballbar, and in
    its animation (paused at frames of the path) the ball and bars follow the platform: at
    every checked frame the bar length is the ballbar's reading at that frame's pose."""
    platform = gough_pin.load_platform()
    device = _ballbar_for(platform.geometry)
    ballbar_file = write_device(device, tmp_path / "ballbar.device.yaml")  # registry format
    plan_file, html = tmp_path / "plan.json", tmp_path / "view.html"
    assert main(["plan", "-n", "8", "--out", str(plan_file)]) == 0
    steps = 3
    assert main(["view", "--plan", str(plan_file), "--targets", str(ballbar_file), "--html",
                 str(html), "--steps", str(steps)]) == 0
    from gough_pin.io.plan_file import read_plan

    path, _ = feasible_path(platform, read_plan(plan_file)[0], steps)
    paths = [BALL] + [_station(s) for s in range(2)] + [_bar(s) for s in range(2)]
    up = np.eye(4)
    with PlatformViewer(platform) as viewer:
        up = viewer.up_rotation
    for frame in (0, len(path) // 2, len(path) - 1):
        scene, matrices, pixels, legend, errors = _browse(
            html.as_uri(), paths, tmp_path / f"frame{frame}.png", seek_s=frame / 30.0,
            legend=True)
        assert errors == []
        _check_scene(up, device, platform, path[frame], scene, matrices)
        assert "ballbar platform ball and bar" in legend
        assert "table balls (stations)" in legend
        assert _cyan(pixels).sum() > 40 and _yellow_green(pixels).sum() > 40


@pytest.mark.slow
def test_pose_device_draws_the_platform_frame(tmp_path):
    """A pose device file on the small instrument (its platform origin far off the anchors):
    a triad riding on the platform origin (the scene node's transform is the Pinocchio
    platform placement at the displayed pose), sized to the platform, in view, and seen: red,
    and green pixels around where the origin projects, which the same view with the triad
    hidden does not have."""
    platform = gough_pin.Platform.from_geometry(ANY_HEXAPODS["small_instrument"]())
    model = _write_geometry(platform, tmp_path)
    pose_file = write_device(PoseDevice(), tmp_path / "pose.device.yaml")
    html = tmp_path / "pose.html"
    assert main(["view", "--urdf", str(model), "--targets", str(pose_file), "--no-animate",
                 "--html", str(html)]) == 0
    with PlatformViewer(platform) as viewer:
        up = viewer.up_rotation
    nodes = [["pose_device", "frame", "x"], ["pose_device", "frame"]]
    scene, matrices, pixels, legend, errors = _browse(html.as_uri(), nodes,
                                                      tmp_path / "pose.png", legend=True)
    _, _, bare, _, _ = _browse(html.as_uri(), nodes, tmp_path / "pose_hidden.png",
                               legend=True, hide=["pose_device"])
    data = platform.model.createData()
    pin.framesForwardKinematics(platform.model, data,
                                platform.configuration(platform.geometry.home_pose))
    expected = up @ data.oMf[platform.platform_frame_id].homogeneous
    assert np.abs(matrices["pose_device/frame"] - expected).max() < 1e-6
    assert "pose device" in legend and errors == []
    arrow = scene["pose_device/frame/x"]
    assert arrow["mesh"] and arrow["height"] == pytest.approx(
        viz_instruments.FRAME_LENGTH * platform.length_scale_m, rel=1e-6)
    at = scene["pose_device/frame"]["pixel"]
    assert 0 < at[0] < 800 and 0 < at[1] < 600, f"the platform origin is out of view: {at}"
    r, g, b = (pixels[..., k] for k in range(3))
    r0, g0, b0 = (bare[..., k] for k in range(3))
    for name, mask, mask_bare in (
            ("x red", (r > 150) & (g < 0.3 * r) & (b < 0.3 * r),
             (r0 > 150) & (g0 < 0.3 * r0) & (b0 < 0.3 * r0)),
            ("y green", (g > 120) & (r < 0.5 * g) & (b < 0.5 * g),
             (g0 > 120) & (r0 < 0.5 * g0) & (b0 < 0.5 * g0))):
        assert _near(mask, at, 60) > _near(mask_bare, at, 60) + 30, f"no {name} axis drawn"


def _write_geometry(platform, tmp_path):
    path = tmp_path / "hexapod.yaml"
    platform.geometry.to_yaml(path)
    return path


GOOD = {"device": "ballbar", "platform_ball": [0.0, 0.0, 0.05],
        "stations": [[0.4, 0.0, 0.0], [0.0, 0.4, 0.0]]}


@pytest.mark.parametrize("change, expected", [
    ({"stations": None}, "missing 'stations'"),
    ({"platform_ball": None}, "missing 'platform_ball'"),
    ({"platform_ball": [0.0, 0.1]}, "'platform_ball' must be [x, y, z]"),
    ({"stations": [[0.4, 0.0, 0.0], [0.0, 0.4]]}, "'stations' must be a non-empty list"),
    ({"stations": []}, "'stations' must be a non-empty list"),
    ({"stations": [[0.4, 0.0, ".inf"]]}, "'stations' must be"),
    ({"device": "laser"}, "'device' must be one of"),
])
def test_a_malformed_ballbar_file_is_one_line_naming_file_and_key(change, expected, tmp_path,
                                                                   capsys, meshcat_servers):
    before = meshcat_servers()
    data = {**GOOD, **change}
    data = {k: v for k, v in data.items() if v is not None}
    path = tmp_path / "ballbar.yaml"
    path.write_text(yaml.safe_dump(data))
    assert main(["view", "--targets", str(path), "--html", str(tmp_path / "v.html")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(path) in err and expected in err, err
    assert not (tmp_path / "v.html").exists()
    assert meshcat_servers() == before  # refused before any server started


@pytest.mark.parametrize("text, expected", [
    ("[1, 2, 3]\n", "expected 'device: <kind>'"),
    ("platform_ball: [0, 0, 0.05]\nstations: [[0.4, 0, 0]]\n", "expected 'device: <kind>'"),
    ("targets: [[0.1, 0.0]]\n", "'targets' must be a non-empty list"),
    ("device: ballbar\nplatform_ball: [0, 0, 0.05]\nstations: [[0.4, 0, 0]\n",
     "not valid YAML"),
])
def test_an_unreadable_instrument_file_is_one_line(text, expected, tmp_path, capsys):
    path = tmp_path / "instrument.yaml"
    path.write_text(text)
    assert main(["view", "--targets", str(path), "--html", str(tmp_path / "v.html")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(path) in err and expected in err, err


def test_bar_station_is_checked_against_the_file(tmp_path, capsys):
    path = tmp_path / "ballbar.yaml"
    path.write_text(yaml.safe_dump(GOOD))
    assert main(["view", "--targets", str(path), "--bar-station", "3", "--html",
                 str(tmp_path / "v.html")]) == 2
    err = capsys.readouterr().err.strip()
    assert "--bar-station 3" in err and "stations 1..2" in err and str(path) in err
    targets = tmp_path / "targets.yaml"
    targets.write_text("targets: [[0.1, 0.0, 0.0]]\n")
    assert main(["view", "--targets", str(targets), "--bar-station", "1", "--html",
                 str(tmp_path / "v.html")]) == 2
    assert "--bar-station is for a ballbar file" in capsys.readouterr().err
    assert main(["view", "--bar-station", "1", "--html", str(tmp_path / "v.html")]) == 2
    assert "--bar-station needs --targets" in capsys.readouterr().err
    assert not (tmp_path / "v.html").exists()


def test_the_scene_transforms_are_the_ballbar_geometry():
    """Pure geometry, no browser: over random poses of the small instrument, the ball node
    is at the Pinocchio platform frame applied to t and the bar's scaled axis is the reading
    of :class:`BallbarDevice` (a different code path: its lever arm)."""
    platform = gough_pin.Platform.from_geometry(ANY_HEXAPODS["small_instrument"]())
    device = _ballbar_for(platform.geometry)
    scene = viz_instruments.BallbarScene(device.platform_ball_m, device.stations_m, (0, 1))
    poses = random_feasible_poses(platform, 20, seed=3)
    for pose in poses:
        nodes = scene.transforms(pose)
        ball = _pinocchio_ball(platform, pose, device.platform_ball_m)
        assert np.abs(nodes[scene.ball_node][:3, 3] - ball).max() < 1e-12
        for s in range(2):
            reading = BallbarDevice(device.platform_ball_m, device.stations_m,
                                    np.array([s])).measure(pose[None])[0, 0]
            bar = nodes[scene.bar_node(s)]
            assert np.linalg.norm(bar[:3, 1]) == pytest.approx(reading, rel=1e-12)
            rigid = bar[:3, :3] / np.linalg.norm(bar[:3, :3], axis=0)
            assert np.abs(rigid.T @ rigid - np.eye(3)).max() < 1e-12
            assert np.linalg.det(rigid) == pytest.approx(1.0)


@pytest.mark.parametrize("kind", ["points", "ballbar", "pose", "bare targets"])
def test_every_registry_instrument_file_is_viewed(kind, tmp_path, capsys):
    """A device file of each instrument of the registry (as ``calibrate`` writes them, with
    encoder gains) and a bare targets file: ``view --targets`` draws it and the page's legend
    says what it drew (only that)."""
    from gough_pin.measurement.devices import PointsDevice

    geometry = gough_pin.load_platform().geometry
    ballbar = _ballbar_for(geometry)
    path = tmp_path / f"{kind.replace(' ', '_')}.yaml"
    if kind == "bare targets":
        path.write_text("targets: [[0.25, 0.0, 0.03], [-0.12, 0.21, 0.03]]\n")
    else:
        device = {"points": PointsDevice(np.array([[0.25, 0.0, 0.03], [-0.12, 0.21, 0.03]])),
                  "ballbar": ballbar, "pose": PoseDevice()}[kind]
        write_device(device, path, encoder_gains=np.full(6, 1e-5))
    html = tmp_path / "view.html"
    assert main(["view", "--targets", str(path), "--no-animate", "--html", str(html)]) == 0
    page = html.read_text()
    start = page.index('id="gough-pin-legend"')
    legend = page[start:page.index("</div></div>", start)]
    drawn = {"tracker targets": kind in ("points", "bare targets"),
             "ballbar platform ball": kind == "ballbar", "pose device": kind == "pose"}
    for text, expected in drawn.items():
        assert (text in legend) == expected, (text, legend)


def test_bar_transform_maps_the_unit_cylinder_onto_any_segment():
    """Random segments and the hard ones (along each axis, either way; almost vertical;
    tiny and huge): the unit cylinder's end centres (0, +-1/2, 0) land on the segment's ends
    and its cross-section stays a unit circle (only the axis is scaled)."""
    from gough_pin.viewer.viz_instruments import bar_transform

    rng = np.random.default_rng(5)
    directions = [*np.eye(3), *-np.eye(3), [1e-9, 0.0, 1.0], [0.0, -1e-7, -1.0],
                  *rng.normal(size=(200, 3))]
    for direction in directions:
        for length in (1e-6, 0.3, 40.0):
            start = rng.uniform(-2, 2, 3)
            stop = start + length * np.asarray(direction) / np.linalg.norm(direction)
            transform = bar_transform(start, stop)
            ends = transform @ np.array([[0, -0.5, 0, 1], [0, 0.5, 0, 1]]).T
            assert np.abs(ends[:3, 0] - start).max() < 1e-9 * max(1, length)
            assert np.abs(ends[:3, 1] - stop).max() < 1e-9 * max(1, length)
            cross = transform[:3, [0, 2]]
            assert np.abs(cross.T @ cross - np.eye(2)).max() < 1e-12
            assert abs(cross[:, 0] @ transform[:3, 1]) < 1e-9 * length
