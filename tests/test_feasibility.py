"""Feasibility margins against brute-force and hand-made violations."""

from __future__ import annotations

import numpy as np

from gough_pin.kinematics.feasibility import LEG_PAIRS, segment_distances


def test_segment_distance_against_dense_sampling() -> None:
    rng = np.random.default_rng(1)
    p1, q1, p2, q2 = rng.normal(size=(4, 300, 3))
    q1[:50] = p1[:50] + 1e-3 * (q1[:50] - p1[:50])  # short segment
    q2[50:100] = p2[50:100] + (q1[50:100] - p1[50:100])  # parallel segments
    closed = segment_distances(p1, q1, p2, q2)
    s = np.linspace(0, 1, 401)
    for k in range(300):
        a = p1[k] + s[:, None] * (q1[k] - p1[k])
        b = p2[k] + s[:, None] * (q2[k] - p2[k])
        brute = np.linalg.norm(a[:, None] - b[None], axis=2).min()
        assert closed[k] <= brute + 1e-12
        assert brute - closed[k] < 5e-3 * np.linalg.norm(q1[k] - p1[k] + q2[k] - p2[k]) + 1e-9


def test_home_is_feasible_and_violations_are_reported(platform) -> None:
    home = platform.geometry.home_pose
    assert platform.is_feasible(home)
    assert platform.feasibility(home).violations() == []
    low_pose = home + np.array([0, 0, -0.2, 0, 0, 0])
    messages = platform.feasibility(low_pose).violations()
    assert any("reading" in m and "out of range" in m for m in messages)
    tilted = home + np.array([0.15, 0, -0.05, 0, 0.0, 0])
    report = platform.feasibility(tilted)
    if not report.feasible[0]:
        assert report.violations()


def test_leg_clearance_matches_direct_distance(platform, feasible_poses) -> None:
    report = platform.feasibility(feasible_poses[:10])
    g = platform.geometry
    for k, pose in enumerate(feasible_poses[:10]):
        from scipy.spatial.transform import Rotation

        tips = pose[:3] + Rotation.from_euler("xyz", pose[3:]).apply(g.platform_anchors)
        for m, (i, j) in enumerate(LEG_PAIRS):
            s = np.linspace(0, 1, 201)
            a = g.base_anchors[i] + s[:, None] * (tips[i] - g.base_anchors[i])
            b = g.base_anchors[j] + s[:, None] * (tips[j] - g.base_anchors[j])
            brute = np.linalg.norm(a[:, None] - b[None], axis=2).min()
            assert abs(report.clearance_margin_m[k, m] + g.leg_diameter - brute) < 5e-3


def test_cone_violation_is_detected(platform) -> None:
    pose = platform.geometry.home_pose.copy()
    pose[4] = 0.9  # 52 deg pitch exceeds the 40 deg platform cones
    report = platform.feasibility(pose)
    assert report.platform_cone_margin_rad.min() < 0
    assert any("platform joint exceeds its cone" in m for m in report.violations())


def test_workspace_limits_are_reached_and_bound_the_workspace(platform) -> None:
    workspace = platform.workspace()
    limits, extremes = workspace.limits, workspace.extremes
    width = limits[:, 1] - limits[:, 0]
    for axis in range(6):
        for side, sign in enumerate((-1, 1)):
            pose = extremes[axis, side]
            assert platform.is_feasible(pose) and pose[axis] == limits[axis, side]
            beyond = pose.copy()
            beyond[axis] += sign * 1e-3 * width[axis]
            assert not platform.is_feasible(beyond)  # tight: the boundary is there
    # independent check: uniform draws in a much wider box never exceed the limits
    centre, half = limits.mean(axis=1), 0.8 * width
    draws = np.random.default_rng(11).uniform(centre - half, centre + half, size=(400_000, 6))
    feasible = draws[platform.is_feasible(draws)]
    assert len(feasible) > 100
    assert (feasible >= limits[:, 0]).all() and (feasible <= limits[:, 1]).all()


def test_fast_feasible_mask_equals_the_full_report(platform) -> None:
    from gough_pin.kinematics.workspace_sampling import sampling_box

    box = sampling_box(platform)
    draws = np.random.default_rng(3).uniform(box[:, 0], box[:, 1], size=(50_000, 6))
    mask = platform.is_feasible(draws)
    np.testing.assert_array_equal(mask, platform.feasibility(draws).feasible)
    assert 0 < mask.sum() < len(mask)


def test_shared_ends_equal_a_pairwise_loop_also_at_the_diameter() -> None:
    """shared_ends (index arrays built once, its own sum of squares) against a loop over the
    pairs with np.linalg.norm(axis=1) (the formula it replaced), on every test hexapod, with
    the leg diameter set to pairs' anchor distances exactly (not shared: strict <) and one ulp
    above (shared): the same flags even on the boundary."""
    from dataclasses import replace

    from hexapods import ANY_HEXAPODS, HEXAPODS

    from gough_pin.kinematics.feasibility import shared_ends

    checked = 0
    for build in {**HEXAPODS, **ANY_HEXAPODS}.values():
        try:
            geometry = build()
        except TypeError:  # scaled(f) needs its factor
            continue
        def norm(vector: np.ndarray) -> float:
            return float(np.linalg.norm(vector[None], axis=1)[0])

        distances = [norm(anchors[i] - anchors[j])
                     for anchors in (geometry.base_anchors, geometry.platform_anchors)
                     for i, j in LEG_PAIRS]
        for diameter in [geometry.leg_diameter, *distances[::4],
                         *np.nextafter(distances[::4], np.inf)]:
            shaped = replace(geometry, leg_diameter=float(diameter))
            base, platform = shared_ends(shaped)
            loop = [[norm(anchors[i] - anchors[j]) < diameter for i, j in LEG_PAIRS]
                    for anchors in (geometry.base_anchors, geometry.platform_anchors)]
            assert base.tolist() == loop[0] and platform.tolist() == loop[1]
            checked += 1
    assert checked > 50
