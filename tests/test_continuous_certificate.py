"""The certificate over the continuous workspace (independent checks by sampling)."""

from __future__ import annotations

import numpy as np
import pytest

from gough_pin.design.continuous_certificate import edge_poses, variance_at
from gough_pin.design.information import CandidateSet
from gough_pin.design.planner import plan
from gough_pin.kinematics.workspace_sampling import random_feasible_poses


@pytest.fixture(scope="module")
def corner_plan(platform):
    return plan(platform, 18)


def test_the_continuous_maximum_beats_sampling_and_the_candidates(platform, corner_plan):
    c = corner_plan.certificate
    candidates = CandidateSet.from_poses(platform.geometry, corner_plan.candidates.poses)
    inverse = np.linalg.inv(candidates.information(corner_plan.weights))
    on_candidates = candidates.variances(inverse).max()
    assert on_candidates == pytest.approx(c.max_variance, rel=1e-9)
    assert c.continuous_max_variance > 42.0  # the corner relaxation is not workspace-optimal
    # independent check: no feasible pose found by sampling exceeds what the search found
    samples = random_feasible_poses(platform, 20_000, seed=8)
    low, high = platform.geometry.reading_range
    margin = corner_plan.candidates.stroke_margin * (high - low)
    readings = platform.inverse_kinematics(samples)
    inside = ((readings >= low + margin) & (readings <= high - margin)).all(axis=1)
    sampled = variance_at(platform, inverse, samples[inside]).max()
    edges = variance_at(platform, inverse, edge_poses(platform, stroke_margin=0.005)).max()
    assert max(sampled, edges) <= c.continuous_max_variance + 1e-9
    assert c.continuous_efficiency_estimate == pytest.approx(
        c.exact_efficiency * 42.0 / c.continuous_max_variance)
    assert c.continuous_efficiency_estimate < c.exact_efficiency_bound
    assert not c.continuous_bound_proven  # the search alone proves nothing


def test_boundary_candidates_close_the_gap(platform, corner_plan):
    boundary = plan(platform, 18, candidates="boundary")
    assert "edge poses" in boundary.candidates.description
    assert boundary.certificate.continuous_max_variance < \
        corner_plan.certificate.continuous_max_variance
    assert boundary.observability.log_det > corner_plan.observability.log_det


def test_sqp_plans_never_claim_more_than_full_efficiency(platform):
    result = plan(platform, 10, method="sqp", n_starts=3, candidates="random:300")
    assert result.certificate.exact_efficiency <= 1.0 + 1e-9
    assert result.certificate.continuous_efficiency_estimate <= 1.0 + 1e-9
