"""Issue 18, any hexapod second round: paired pivots, off-centre frames, y-up worlds, limited
workspaces (``tests/hexapods.py``: ``ANY_HEXAPODS``)."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from hexapods import ANY_HEXAPODS, CORNER_ROTATIONS, corner_rotations, geometry_file
from instruments import anchored_ballbar_file, anchored_targets_file
from scipy import stats

import gough_pin
from gough_pin.cli import main
from gough_pin.design.candidates import corner_poses
from gough_pin.design.planner import plan
from gough_pin.design.vertices import Constraints, vertex_poses
from gough_pin.errors import DesignError
from gough_pin.kinematics.feasibility import LEG_PAIRS, shared_ends
from gough_pin.kinematics.geometry import Geometry
from gough_pin.kinematics.workspace_sampling import random_feasible_poses
from gough_pin.measurement.prior import default_perturbation, default_prior_std
from gough_pin.measurement.simulation import simulate_experiments

NAMES = list(ANY_HEXAPODS)
BASE_NAMES = list(CORNER_ROTATIONS)


@pytest.fixture(scope="module", params=NAMES)
def any_hexapod(request):
    return request.param, gough_pin.Platform.from_geometry(ANY_HEXAPODS[request.param]())


def test_committed_geometry_files_match_their_builders():
    for name, build in ANY_HEXAPODS.items():
        assert Geometry.from_yaml(geometry_file(name)).allclose(build(), atol=0)


def test_models_are_valid_and_home_is_feasible(any_hexapod):
    name, platform = any_hexapod
    g = platform.geometry
    assert platform.is_feasible(g.home_pose)
    assert platform.conditioning(g.home_pose[None])[0] > 1e-3
    if name in ("paired_3_6", "paired_3_6_tight"):
        assert g.leg_diameter == pytest.approx(0.0508)  # the real 2-inch legs
        assert 0.7 < g.length_scale_m < 0.8
    if name.startswith("octahedral"):
        assert 2.6 < g.length_scale_m < 3.0
        assert np.ptp(g.base_anchors[:, 1]) > 0.5  # pivots at two heights along y (up)
    if name.startswith("small_instrument"):
        assert g.stroke_m == pytest.approx(0.035)
        centroid = g.platform_anchors.mean(axis=0)
        assert np.linalg.norm(centroid) > 3 * np.linalg.norm(g.platform_anchors - centroid,
                                                             axis=1).max()


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow)
                                  if n.startswith("octahedral") else n for n in BASE_NAMES])
def test_tight_limits_are_a_third_of_what_the_corners_reach(name):
    reach = corner_rotations(ANY_HEXAPODS[name]())
    np.testing.assert_allclose(reach, CORNER_ROTATIONS[name], atol=1e-4)
    tight = ANY_HEXAPODS[f"{name}_tight"]()
    np.testing.assert_allclose(tight.pose_limits[3:], np.asarray(CORNER_ROTATIONS[name]) / 3)
    # and the corners left under those limits are too few for the default 18 poses
    corners = corner_poses(gough_pin.Platform.from_geometry(tight), stroke_margin=0.005)
    assert corners.poses.shape[0] < 18


# ----------------------------------------------------------------------------- B: clearance
def _brute_clearance(a1, t1, a2, t2, diameter, shared_at_first_end, samples=160):
    """Smallest distance between points of the two segments, those within the neighbourhood
    ``d / sin(angle)`` of a shared first end left out (``inf`` when nothing is left)."""
    s = np.linspace(0.0, 1.0, samples)
    p = a1 + s[:, None] * (t1 - a1)
    q = a2 + s[:, None] * (t2 - a2)
    if shared_at_first_end:
        u, v = t1 - a1, t2 - a2
        sine = np.linalg.norm(np.cross(u, v)) / (np.linalg.norm(u) * np.linalg.norm(v))
        cut = diameter / max(sine, 1e-300)
        p = p[s * np.linalg.norm(u) >= cut]
        q = q[s * np.linalg.norm(v) >= cut]
        if p.size == 0 or q.size == 0:
            return -np.inf
    return np.linalg.norm(p[:, None] - q[None], axis=2).min()


@pytest.mark.parametrize("name", ["paired_3_6", "octahedral_y_up"])
def test_real_leg_diameter_works_at_home_on_3_6_and_6_3(name):
    geometry = ANY_HEXAPODS[name]()  # 3-6 (shared base pivots) and 6-3 (shared platform)
    base, at_platform = shared_ends(geometry)
    assert (base if name == "paired_3_6" else at_platform).sum() == 3
    platform = gough_pin.Platform.from_geometry(geometry)
    report = platform.feasibility(geometry.home_pose)
    assert report.feasible[0] and report.clearance_margin_m.min() > 0


def test_clearance_against_brute_force_and_a_real_crossing_is_detected():
    geometry = replace(ANY_HEXAPODS["paired_3_6"](), leg_diameter=0.06)
    platform = gough_pin.Platform.from_geometry(geometry)
    rng = np.random.default_rng(3)
    poses = geometry.home_pose + rng.uniform(-1, 1, (60, 6)) * [0.2, 0.2, 0.15, 0.6, 0.6, 1.2]
    poses = np.vstack([poses, geometry.home_pose + [0, 0, 0, 0, 0, 2.0]])  # legs cross
    margins = platform.feasibility(poses).clearance_margin_m
    shared_base, shared_platform = shared_ends(geometry)
    assert shared_base.sum() == 3 and not shared_platform.any()
    legs = poses[:, None, :3] + np.einsum(
        "nij,kj->nki", gough_pin.pose.rotation_matrices(poses[:, 3:]),
        geometry.platform_anchors)
    checked = crossings = 0
    for n in range(poses.shape[0]):
        for pair, (i, j) in enumerate(LEG_PAIRS):
            brute = _brute_clearance(geometry.base_anchors[i], legs[n, i],
                                     geometry.base_anchors[j], legs[n, j],
                                     geometry.leg_diameter, shared_base[pair]) \
                - geometry.leg_diameter
            if abs(brute) < 3e-3 or abs(margins[n, pair]) < 3e-3:
                continue  # too close to call at this sampling
            checked += 1
            assert (brute > 0) == (margins[n, pair] > 0), (n, i, j, brute, margins[n, pair])
            crossings += (not shared_base[pair]) and brute < 0
    assert checked > 500 and crossings > 0  # real crossings between legs were seen
    assert margins[-1].min() < 0  # the twisted platform: crossing legs are not waved through


# ----------------------------------------------------------------------------- C: defaults
def test_simulate_spread_equals_calibrate_prior_on_the_small_instrument(tmp_path, capsys):
    geometry = ANY_HEXAPODS["small_instrument"]()
    platform = gough_pin.Platform.from_geometry(geometry)
    p = default_perturbation(geometry)
    assert p == pytest.approx(7.2918e-3 * geometry.length_scale_m, rel=1e-4)
    np.testing.assert_allclose(default_prior_std(geometry), p / np.sqrt(3.0), rtol=1e-12)
    poses = plan(platform, 18, continuous_certificate=False).poses
    drawn = simulate_experiments(geometry, poses, 40, seed=2)
    errors = (drawn.true_parameters - geometry.parameter_vector()).ravel()
    assert stats.kstest(errors, "uniform", args=(-p, 2 * p)).pvalue > 1e-3
    assert errors.std() == pytest.approx(default_prior_std(geometry)[0], rel=0.05)
    # simulate and calibrate with their defaults, from the command line
    urdf = str(geometry_file("small_instrument"))
    plan_file, measured = tmp_path / "plan.json", tmp_path / "m.csv"
    assert main(["plan", "--urdf", urdf, "--out", str(plan_file)]) == 0
    assert main(["simulate", "--urdf", urdf, "--plan", str(plan_file), "--trials", "50",
                 "--out", str(tmp_path / "r.json"), "--measurements-out", str(measured)]) == 0
    report = json.loads((tmp_path / "r.json").read_text())
    assert report["after_mean_m"] < report["before_mean_m"]
    assert main(["calibrate", "--urdf", urdf, "--measurements", str(measured), "--out",
                 str(tmp_path / "cal.urdf")]) == 0
    capsys.readouterr()
    # an explicit perturbation too large for this platform is explained in its own terms
    assert main(["simulate", "--urdf", urdf, "--plan", str(plan_file), "--trials", "5",
                 "--perturbation", "0.02", "--out", str(tmp_path / "x.json")]) == 2
    err = capsys.readouterr().err
    assert "of this platform's" in err and "stroke" in err and not (tmp_path / "x.json").exists()


# ----------------------------------------------------------------------------- D: candidates
@pytest.mark.parametrize("name", ["paired_3_6", "paired_3_6_tight", "small_instrument_tight",
                                  "octahedral_y_up_tight"])
def test_default_plan_succeeds_from_the_vertices_of_the_feasible_set(name):
    platform = gough_pin.Platform.from_geometry(ANY_HEXAPODS[name]())
    result = plan(platform, 18, continuous_certificate=False)
    assert "vertices" in result.candidates.description
    assert platform.is_feasible(result.poses).all()
    assert np.unique(result.candidate_indices).size == 18
    assert np.isfinite(result.observability.log_det)


@pytest.mark.parametrize("name", ["paired_3_6_tight", "small_instrument"])
def test_vertices_have_six_active_constraints_and_are_feasible(name):
    platform = gough_pin.Platform.from_geometry(ANY_HEXAPODS[name]())
    found = vertex_poses(platform, target=20)
    assert found.vertices.shape[0] >= 10
    assert platform.is_feasible(found.poses).all()
    # independent count of active constraints from the feasibility report's margins
    report = platform.feasibility(found.vertices)
    g = platform.geometry
    active = (np.abs(report.reading_margin_m) < 1e-7 * g.stroke_m).sum(axis=1) \
        + (np.abs(report.base_cone_margin_rad) < 1e-7).sum(axis=1) \
        + (np.abs(report.platform_cone_margin_rad) < 1e-7).sum(axis=1) \
        + (np.abs(report.pose_limit_margin) < 1e-7 * np.array(
            [g.length_scale_m] * 3 + [1.0] * 3)).sum(axis=1)
    assert np.all(active >= 6), active
    # edge points: five active constraints exactly
    values = Constraints.of(platform).values(found.edges)
    assert np.all((np.abs(values) < 1e-7).sum(axis=1) == 5)


def test_too_few_candidates_price_the_repeats():
    platform = gough_pin.Platform.from_geometry(ANY_HEXAPODS["paired_3_6"]())
    few = random_feasible_poses(platform, 10, seed=4)
    with pytest.raises(DesignError, match=r"--allow-repeats at a price: .*D-efficiency"):
        plan(platform, 18, candidates=few, continuous_certificate=False)


def test_sqp_needs_no_candidates():
    platform = gough_pin.Platform.from_geometry(ANY_HEXAPODS["paired_3_6_tight"]())
    few = random_feasible_poses(platform, 3, seed=5)
    result = plan(platform, 8, candidates=few, method="sqp", n_starts=2,
                  continuous_certificate=False)
    assert result.n == 8 and platform.is_feasible(result.poses).all()


# ----------------------------------------------------------------------------- E: extents
def _line_search_from_home(platform, k, sign, resolution=1e-6):
    """Independent bisection of the largest feasible step from home along axis ``k``."""
    home = platform.geometry.home_pose
    direction = np.zeros(6)
    direction[k] = sign
    low, high = 0.0, 1e-3
    while platform.is_feasible(home + high * direction) and high < 1e3:
        low, high = high, 2 * high
    while high - low > resolution * max(high, 1e-9):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if platform.is_feasible(home + mid * direction) else (low, mid)
    return home[k] + sign * low


@pytest.mark.parametrize("name", ["paired_3_6", "small_instrument_tight"])
def test_optimised_extremes_are_feasible_and_beat_sampling_and_line_search(name):
    from gough_pin.kinematics.workspace_extremes import optimised_extents

    platform = gough_pin.Platform.from_geometry(ANY_HEXAPODS[name]())
    extents = optimised_extents(platform)
    limits = platform.workspace_limits()
    improved = 0
    for k, pair in enumerate(extents.extremes):
        for side, (extreme, sign) in enumerate(zip(pair, (-1.0, 1.0))):
            assert platform.is_feasible(extreme.pose) and extreme.pose[k] == extreme.value
            assert sign * extreme.value >= sign * limits[k, side] - 1e-12
            assert sign * extreme.value >= sign * _line_search_from_home(platform, k, sign) \
                - 1e-6 * max(abs(extreme.value), 1.0)
            assert extreme.stopped_by  # something stops it, named
            improved += sign * (extreme.value - limits[k, side]) > 1e-4 * platform.length_scale_m
    assert improved >= 3  # sampling really underestimates somewhere


# ----------------------------------------------------------------------------- F: viewer
@pytest.mark.slow
@pytest.mark.parametrize("name", ["small_instrument", "octahedral_y_up"])
def test_viewer_shows_all_six_legs_on_off_centre_and_y_up_models(name, tmp_path):
    from gough_pin.viewer.screenshot import ORANGE, screenshot
    from gough_pin.viewer.viz import PlatformViewer, up_rotation

    platform = gough_pin.Platform.from_geometry(ANY_HEXAPODS[name]())
    up = up_rotation(platform.geometry)[:3, :3]
    if name == "octahedral_y_up":  # the world's y is the view's up
        np.testing.assert_allclose(up @ [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], atol=1e-9)
    poses = vertex_poses(platform, target=8, edges=False).vertices
    with PlatformViewer(platform) as viewer:
        viewer.show_poses(poses)
        shot = screenshot(viewer.save_html(tmp_path / "all.html").as_uri(), tmp_path / "a.png")
        assert shot.errors == []
        everything = shot.count(*ORANGE)
        alone = []
        for leg in range(6):
            viewer.set_legs_visible(np.arange(6) == leg)
            page = viewer.save_html(tmp_path / f"leg{leg + 1}.html")
            alone.append(screenshot(page.as_uri(), tmp_path / f"leg{leg + 1}.png").count(*ORANGE))
    assert min(alone) > 100, alone  # every leg, alone, is on screen and big enough to see
    assert everything > 600 and sum(alone) >= everything  # (legs may hide one another)


# ----------------------------------------------------------------------------- every command
@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_every_command_with_its_defaults(name, tmp_path, capsys):
    urdf = str(geometry_file(name))
    assert main(["summary", "--urdf", urdf]) == 0
    out = capsys.readouterr().out
    assert "what stops it" in out and ("reading range" in out or "cone" in out)
    plan_file = tmp_path / "plan.json"
    assert main(["plan", "--urdf", urdf, "--out", str(plan_file)]) == 0
    for extra in (["--criterion", "A"], ["--method", "detmax"], ["--method", "random"]):
        assert main(["plan", "--urdf", urdf, "-n", "12", "--out", str(tmp_path / "p2.json"),
                     *extra]) == 0, extra
    measured = tmp_path / "m.csv"
    assert main(["simulate", "--urdf", urdf, "--plan", str(plan_file), "--trials", "20",
                 "--out", str(tmp_path / "r.json"), "--measurements-out", str(measured)]) == 0
    study = json.loads((tmp_path / "r.json").read_text())
    assert study["after_mean_m"] < study["before_mean_m"]
    cal = tmp_path / "cal.urdf"
    assert main(["calibrate", "--urdf", urdf, "--measurements", str(measured), "--out",
                 str(cal)]) == 0
    readings = tmp_path / "readings.csv"
    readings.write_text(measured.read_text())
    assert main(["predict", "--model", str(cal), "--readings", str(readings), "--out",
                 str(tmp_path / "pred.csv")]) == 0
    assert main(["compare", "--urdf", urdf, "--trials", "10", "--methods",
                 "random,convex-detmax", "--out", str(tmp_path / "cmp.json")]) == 0
    rows = json.loads((tmp_path / "cmp.json").read_text())
    assert not any(row.get("error") for row in rows.get("rows", [])), rows
    assert main(["accuracy", "--urdf", urdf, "--counts", "8:24:8", "--out",
                 str(tmp_path / "acc.json")]) == 0
    capsys.readouterr()


# ----------------------------------------------------------------------------- G: tracker
@pytest.mark.slow
@pytest.mark.parametrize("instrument", ["points", "ballbar", "pose-unknown-frame"])
@pytest.mark.parametrize("name", ["paired_3_6", "small_instrument", "octahedral_y_up"])
def test_tracker_device_with_defaults_or_a_clear_error(name, instrument, tmp_path, capsys):
    """Every measuring device (tracker targets, a ballbar, a pose probe in an unknown frame) on
    the shapes that broke defaults: plan, simulate and calibrate with defaults work, or refuse
    in one line saying what to do."""
    geometry = ANY_HEXAPODS[name]()
    urdf = str(geometry_file(name))
    if instrument == "pose-unknown-frame":  # a 6-DoF probe in its own frame
        device = ["--device", "pose", "--device-frame", "unknown"]
    else:
        made = anchored_targets_file if instrument == "points" else anchored_ballbar_file
        device = ["--device", instrument, "--targets", str(made(tmp_path, geometry))]
    plan_file = tmp_path / "plan.json"
    assert main(["plan", "--urdf", urdf, "-n", "30", *device, "--out", str(plan_file)]) == 0
    completed = 0
    for seed in range(3):
        report, measured = tmp_path / f"r{seed}.json", tmp_path / f"m{seed}.csv"
        code = main(["simulate", "--urdf", urdf, "--plan", str(plan_file), *device,
                     "--trials", "2", "--seed", str(seed), "--out", str(report),
                     "--measurements-out", str(measured)])
        err = capsys.readouterr().err
        if code == 2:  # refused, with what to do: never nonsense figures
            assert "use a smaller --perturbation" in err or "plan" in err, err
            continue
        assert code == 0, err
        study = json.loads(report.read_text())
        assert study["after_mean_m"] < study["before_mean_m"] < 0.05 * geometry.length_scale_m
        assert study["holdout_mean_m"] < study["holdout_before_mean_m"]
        code = main(["calibrate", "--urdf", urdf, *device, "--measurements", str(measured),
                     "--out", str(tmp_path / f"c{seed}.urdf")])
        assert code in (0, 2), capsys.readouterr().err
        completed += 1
    assert completed, "every seed was refused: the defaults do not work on this shape"
    # a perturbation the big machine cannot take is an error in its own terms, not a traceback
    if name == "octahedral_y_up":
        assert main(["simulate", "--urdf", urdf, "--plan", str(plan_file), *device, "--trials",
                     "2", "--perturbation", "0.03", "--out", str(tmp_path / "x.json")]) == 2
        assert "--perturbation" in capsys.readouterr().err
