"""The proven bound of the variance function over the continuous workspace, tried against
independent computations: pointwise numpy inside every interval, sampled poses inside every
box, and an adversarial multi-start search (random feasible starts + SLSQP, edge poses and
vertex poses) on three architectures, per-leg and joint information."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
from hexapods import HEXAPODS
from scipy.optimize import least_squares

import gough_pin
from gough_pin.design import interval as iv
from gough_pin.design.continuous_certificate import edge_poses, maximize_variance, variance_at
from gough_pin.design.information import CandidateSet
from gough_pin.design.joint_information import JointCandidateSet
from gough_pin.design.planner import plan
from gough_pin.design.proven_bound import (
    JointVariance,
    PerLegVariance,
    _enclose_legs,
    _taylor,
    _taylor2,
    outer_box,
    prove_upper_bound,
)
from gough_pin.kinematics.workspace_sampling import random_feasible_poses


def test_interval_operations_enclose_every_sampled_value():
    rng = np.random.default_rng(3)
    lo = rng.uniform(-7.0, 7.0, size=2000)
    hi = lo + rng.exponential(1.0, size=2000) * rng.choice([1e-9, 1e-3, 1.0, 5.0], size=2000)
    x = iv.Interval(lo, hi)
    other = iv.Interval(lo[::-1] - 1.0, hi[::-1] - 1.0)
    positive = iv.Interval(np.abs(lo) + 0.1, np.abs(lo) + 0.1 + (hi - lo))
    samples = lo + rng.uniform(size=(64, 2000)) * (hi - lo)
    samples = np.vstack([samples, lo, hi])
    other_samples = (lo[::-1] - 1.0) + rng.uniform(size=samples.shape) * (hi - lo)[::-1]
    positive_samples = positive.lo + rng.uniform(size=samples.shape) * (hi - lo)
    checks = [
        (iv.cos(x), np.cos(samples)), (iv.sin(x), np.sin(samples)),
        (x.square(), samples**2), (x * other, samples * other_samples),
        (x + other, samples + other_samples), (x - other, samples - other_samples),
        (positive.sqrt(), np.sqrt(positive_samples)),
        (x.divide_positive(positive), samples / positive_samples),
    ]
    for enclosure, values in checks:
        assert (values >= enclosure.lo).all() and (values <= enclosure.hi).all()
    # and tight: a cosine over a tiny interval is no wider than its true range plus the pad
    narrow = iv.cos(iv.Interval(np.array([0.3]), np.array([0.3 + 1e-9])))
    assert narrow.hi - narrow.lo < 1e-9 + 3 * iv.TRIG_PAD


def _platforms():
    return {"default": gough_pin.load_platform(),
            "telescope": gough_pin.Platform.from_geometry(HEXAPODS["telescope"]()),
            "vertical_horizontal": gough_pin.Platform.from_geometry(
                HEXAPODS["vertical_horizontal"]())}


@pytest.fixture(scope="module")
def platforms():
    return _platforms()


def _variance_models(platform, information):
    """The D-optimal relaxation's variance function (exact) and its enclosure."""
    geometry = platform.geometry
    if information == "per-leg":
        result = plan(platform, 18, continuous_certificate=False)
        inverse = np.linalg.inv(CandidateSet.from_poses(geometry, result.candidates.poses)
                                .information(result.weights))
        return result, PerLegVariance(geometry, inverse), lambda x: variance_at(
            platform, inverse, x)
    result = plan(platform, 18, information="joint")
    joint = JointCandidateSet.from_poses(geometry, result.candidates.poses)
    inverse = np.linalg.inv(joint.information(result.weights))
    return result, JointVariance(geometry, inverse), lambda x: JointCandidateSet.from_poses(
        geometry, x).variances(inverse)


@pytest.mark.parametrize("information", ["per-leg", "joint"])
@pytest.mark.parametrize("name", ["default", "telescope", "vertical_horizontal"])
def test_box_bounds_hold_at_every_sampled_pose(platforms, name, information):
    platform = platforms[name]
    geometry = platform.geometry
    _, enclosure, exact = _variance_models(platform, information)
    rng = np.random.default_rng(11)
    centres = random_feasible_poses(platform, 60, seed=5)
    scale = np.array([geometry.length_scale_m] * 3 + [1.0] * 3)
    corners = np.array(list(itertools.product([0.0, 1.0], repeat=6)))
    finite = 0
    for half_width in (1e-4, 1e-3, 1e-2):
        lo, hi = centres - half_width * scale, centres + half_width * scale
        legs = _enclose_legs(geometry, lo, hi, 0.0)
        assert legs.possible.all()  # boxes around feasible poses are never discarded
        bound = enclosure.upper(legs, _taylor(geometry, legs.lo, legs.hi, legs),
                                lambda k, legs=legs: _taylor2(geometry, legs.lo[k], legs.hi[k],
                                                              legs.take(k)))[0]
        finite += np.isfinite(bound).sum()
        for trial in range(12):
            unit = corners[rng.integers(0, 64, size=60)] if trial < 4 else rng.uniform(
                size=lo.shape)
            # the contraction cuts only infeasible poses away ...
            anywhere = lo + unit * (hi - lo)
            feasible = platform.is_feasible(anywhere)
            slack = 1e-12 * scale  # lo + 1 * (hi - lo) may round one ulp past hi
            assert ((anywhere[feasible] >= legs.lo[feasible] - slack)
                    & (anywhere[feasible] <= legs.hi[feasible] + slack)).all()
            # ... and the bound holds on the contracted box, feasible or not
            inside = legs.lo + unit * (legs.hi - legs.lo)
            assert (exact(inside) <= bound).all()
    assert finite > 0  # the enclosure says something


@pytest.mark.parametrize("name", ["default", "telescope", "vertical_horizontal"])
def test_the_outer_box_holds_every_feasible_pose(platforms, name):
    platform = platforms[name]
    box = outer_box(platform.geometry)
    workspace = platform.workspace()
    poses = np.vstack([random_feasible_poses(platform, 500, seed=2), workspace.poses,
                       workspace.extremes.reshape(-1, 6)])
    assert ((poses >= box[:, 0]) & (poses <= box[:, 1])).all()


def _adversarial_maximum(platform, exact, stroke_margin, starts=40, seed=0):
    """Many random feasible starts and edge poses, SLSQP on each: the largest variance any
    of them reaches (an independent search, not the planner's)."""
    samples = random_feasible_poses(platform, 3000, seed=seed + 100)
    low, high = platform.geometry.reading_range
    margin = stroke_margin * (high - low)
    readings = platform.inverse_kinematics(samples)
    inside = ((readings >= low + margin) & (readings <= high - margin)).all(axis=1)
    samples = samples[inside]
    edges = edge_poses(platform, fractions=(0.1, 0.5, 0.9), stroke_margin=stroke_margin)
    pool = np.vstack([samples, edges])
    values = exact(pool)
    found = maximize_variance(platform, pool, values, exact, stroke_margin=stroke_margin,
                              top_candidates=starts, edges=np.empty((0, 6)), top_edges=0,
                              max_iterations=80)
    rng = np.random.default_rng(seed)
    spread = maximize_variance(platform, samples[rng.choice(len(samples), starts)],
                               exact(samples[rng.choice(len(samples), starts)]), exact,
                               stroke_margin=stroke_margin, top_candidates=starts,
                               edges=np.empty((0, 6)), top_edges=0, max_iterations=80)
    return max(found.max_variance, spread.max_variance, float(values.max()))


@pytest.mark.parametrize("information", ["per-leg", "joint"])
@pytest.mark.parametrize("name", ["default", "telescope", "vertical_horizontal"])
def test_no_feasible_pose_found_beats_the_proven_bound(platforms, name, information):
    platform = platforms[name]
    result, enclosure, exact = _variance_models(platform, information)
    margin = result.candidates.stroke_margin
    search = maximize_variance(platform, result.candidates.poses,
                               exact(result.candidates.poses), exact, stroke_margin=margin)
    proven = prove_upper_bound(platform, enclosure, exact, search.max_variance, search.pose,
                               stroke_margin=margin, time_budget_s=4.0)
    assert np.isfinite(proven.upper_bound)
    assert proven.best_variance >= search.max_variance
    assert platform.is_feasible(proven.best_pose)
    assert exact(proven.best_pose[None])[0] == pytest.approx(proven.best_variance, rel=1e-9)
    adversary = _adversarial_maximum(platform, exact, margin)
    assert adversary <= proven.upper_bound
    assert proven.best_variance <= proven.upper_bound


def _vertex_poses(platform, stroke_margin, on_stroke=4, starts=2, seed=0):
    """Poses with ``on_stroke`` legs at a stroke end and the others on their platform cones
    (the issue's counterexample family), by least squares from random feasible starts; kept
    when feasible up to round-off on the cones (1e-12 rad)."""
    from gough_pin.kinematics import closed_form
    from gough_pin.pose import rotation_matrices

    geometry = platform.geometry
    low, high = geometry.reading_range
    margin = stroke_margin * (high - low)
    ends = (low + margin, high - margin)
    _, platform_axes = geometry.neutral_axes()
    limit = geometry.joint_limits_rad[1]
    scale = np.array([geometry.length_scale_m] * 3 + [1.0] * 3)
    initial = random_feasible_poses(platform, starts, seed=seed)
    found = []
    for legs in itertools.combinations(range(6), on_stroke):
        cones = [k for k in range(6) if k not in legs]
        for code in itertools.product(ends, repeat=on_stroke):
            def residual(z, legs=legs, code=code, cones=cones):
                pose = (z * scale)[None]
                vectors, _ = closed_form.leg_vectors(pose, geometry.base_anchors,
                                                     geometry.platform_anchors)
                lengths = np.linalg.norm(vectors[0], axis=1)
                local = vectors[0] @ rotation_matrices(pose[:, 3:])[0]  # rows R^T d_i
                cosines = np.einsum("ki,ki->k", local, platform_axes) / lengths
                angles = np.arccos(np.clip(cosines, -1.0, 1.0))
                readings = lengths - geometry.leg_offsets
                return np.concatenate([(readings[list(legs)] - np.array(code)) / (high - low),
                                       angles[cones] - limit])
            for start in initial:
                solution = least_squares(residual, start / scale, xtol=1e-14, ftol=1e-14,
                                         gtol=1e-14, max_nfev=200)
                if solution.cost < 1e-20:
                    found.append(solution.x * scale)
    if not found:
        return np.empty((0, 6))
    poses = np.array(found)
    report = platform.feasibility(poses)
    readings = report.readings_m
    ok = ((readings >= low + margin - 1e-9 * (high - low))
          & (readings <= high - margin + 1e-9 * (high - low))).all(axis=1)
    ok &= (report.base_cone_margin_rad.min(axis=1) >= -1e-12)
    ok &= (report.platform_cone_margin_rad.min(axis=1) >= -1e-12)
    ok &= (report.clearance_margin_m.min(axis=1) >= 0.0)
    ok &= (report.pose_limit_margin.min(axis=1) >= 0.0)
    return poses[ok]


def test_the_issue_counterexample_is_under_the_proven_bound(platforms):
    """Joint information, default platform: the vertex poses (four legs at stroke ends, two
    on their platform cones) beat the local search's value, so it is no bound; the proven
    bound is above every one of them."""
    platform = platforms["default"]
    result, enclosure, exact = _variance_models(platform, "joint")
    margin = result.candidates.stroke_margin
    vertices = _vertex_poses(platform, margin)
    assert len(vertices) >= 1
    worst = float(exact(vertices).max())
    certificate = result.certificate
    assert worst > certificate.continuous_max_variance  # the search is not a bound
    search = maximize_variance(platform, result.candidates.poses,
                               exact(result.candidates.poses), exact, stroke_margin=margin)
    proven = prove_upper_bound(platform, enclosure, exact, search.max_variance, search.pose,
                               stroke_margin=margin, time_budget_s=4.0)
    assert worst <= proven.upper_bound


def test_plans_print_the_search_as_an_estimate_and_the_proof_with_a_bound(platforms):
    platform = platforms["vertical_horizontal"]
    estimate = plan(platform, 18)
    line = [t for t in estimate.summary().splitlines() if "continuous" in t][0]
    assert ">=" not in line and "estimate" in line
    c = estimate.certificate
    assert not c.continuous_bound_proven and np.isnan(c.continuous_efficiency_bound)
    assert c.as_dict()["continuous_bound_proven"] is False
    proven = plan(platform, 18, prove_bound_s=3.0)
    c = proven.certificate
    assert c.continuous_bound_proven
    assert c.continuous_variance_bound >= c.continuous_max_variance
    assert c.continuous_efficiency_bound == pytest.approx(
        c.exact_efficiency * 42.0 / c.continuous_variance_bound)
    assert c.continuous_efficiency_bound <= c.continuous_efficiency_estimate
    line = [t for t in proven.summary().splitlines() if "continuous" in t][0]
    assert "<=" in line and ">=" in line and "proven" in line
    assert proven.to_dict()["certificate"]["continuous_bound_proven"] is True


def test_the_cli_proves_on_request(tmp_path):
    import json
    import os
    import subprocess
    import sys

    from hexapods import geometry_file

    out = tmp_path / "plan.json"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(Path(__file__).resolve().parents[1]), os.environ.get("PYTHONPATH", "")])}
    done = subprocess.run([sys.executable, "-m", "gough_pin.cli", "plan", "--urdf",
                           str(geometry_file("vertical_horizontal")), "--prove-bound", "2",
                           "--out", str(out)], capture_output=True, text=True, env=env,
                          check=False)
    assert done.returncode == 0, done.stderr
    line = [t for t in done.stdout.splitlines() if "continuous" in t][0]
    assert "(proven)" in line and "<=" in line
    certificate = json.loads(out.read_text())["certificate"]
    assert certificate["continuous_bound_proven"] is True
    assert certificate["continuous_variance_bound"] >= certificate["continuous_max_variance"]
    refused = subprocess.run([sys.executable, "-m", "gough_pin.cli", "plan", "--prove-bound",
                              "-1", "--out", str(tmp_path / "x.json")], capture_output=True,
                             text=True, env=env, check=False)
    assert refused.returncode == 2 and "--prove-bound" in refused.stderr


@pytest.mark.slow
def test_the_bound_closes_on_a_small_stroke_rig_above_what_the_search_misses(platforms):
    """Three vertical and three horizontal legs, per-leg information: the branch-and-bound
    closes its gap (5 %) within a box budget, far above the local search's value (so that
    value is no bound), and its best pose is feasible."""
    platform = platforms["vertical_horizontal"]
    result, enclosure, exact = _variance_models(platform, "per-leg")
    margin = result.candidates.stroke_margin
    search = maximize_variance(platform, result.candidates.poses,
                               exact(result.candidates.poses), exact, stroke_margin=margin)
    proven = prove_upper_bound(platform, enclosure, exact, search.max_variance, search.pose,
                               stroke_margin=margin, tolerance=0.05, time_budget_s=600.0,
                               max_boxes=400_000)
    assert proven.gap_closed
    assert proven.upper_bound <= 1.05 * proven.best_variance
    assert proven.best_variance > 1.1 * search.max_variance
    assert platform.is_feasible(proven.best_pose)


@pytest.mark.parametrize("half_width", [1e-4, 1e-2, 5e-2])
def test_the_angle_columns_enclosure_holds_every_sampled_pose(platforms, half_width):
    """The Taylor enclosure of the pose-noise gradients' angle columns, against the closed
    form ((R b) x d)^T E(q) at poses sampled in each box (vertices included)."""
    from gough_pin.design.proven_bound import _angle_columns_taylor
    from gough_pin.kinematics import closed_form
    from gough_pin.pose import euler_rate_matrix

    platform = platforms["default"]
    geometry = platform.geometry
    centres = random_feasible_poses(platform, 50, seed=1)
    scale = np.array([geometry.length_scale_m] * 3 + [1.0] * 3)
    legs = _enclose_legs(geometry, centres - half_width * scale, centres + half_width * scale,
                         0.0)
    columns = _angle_columns_taylor(geometry, legs)
    rng = np.random.default_rng(4)
    for trial in range(40):
        unit = rng.integers(0, 2, size=centres.shape) if trial < 10 else rng.uniform(
            size=centres.shape)
        poses = legs.lo + unit * (legs.hi - legs.lo)
        vectors, rotated = closed_form.leg_vectors(poses, geometry.base_anchors,
                                                   geometry.platform_anchors)
        exact = np.einsum("nki,nij->nkj", np.cross(rotated, vectors),
                          euler_rate_matrix(poses[:, 3:]))
        for k in range(3):
            assert (exact[..., k] >= columns[k].lo).all()
            assert (exact[..., k] <= columns[k].hi).all()
