"""Predicted accuracy without simulation, the I criterion and choosing N."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gough_pin.calibration import monte_carlo
from gough_pin.cli import main
from gough_pin.design.planner import make_candidates, plan
from gough_pin.kinematics import closed_form
from gough_pin.measurement.accuracy import pose_error_maps, predict_accuracy
from gough_pin.measurement.simulation import PAPER_NOISE
from gough_pin.pose import euler_rate_matrix
from gough_pin.studies.sizing import _predict, smallest_n


def test_pose_error_map_equals_forward_kinematics_differences(platform, feasible_poses):
    poses = feasible_poses[:5]
    readings = platform.inverse_kinematics(poses)
    delta = np.random.default_rng(1).normal(0.0, 1e-6, 42)
    nominal = platform.geometry.parameter_vector()
    moved, _ = closed_form.forward_kinematics_many((nominal + delta)[None], readings, poses,
                                                   platform.length_scale_m)
    change = moved[0] - poses
    # Euler-angle change -> rotation vector, the map's orientation coordinates
    twist = np.concatenate([change[:, :3], np.einsum(
        "nij,nj->ni", euler_rate_matrix(poses[:, 3:]), change[:, 3:])], axis=1)
    predicted = pose_error_maps(platform, poses) @ delta
    np.testing.assert_allclose(predicted, twist, rtol=1e-3, atol=1e-12)


def test_predicted_parameter_std_matches_monte_carlo(platform):
    poses = plan(platform, 18).poses
    study = monte_carlo(platform, poses, trials=1000, seed=4)
    predicted = predict_accuracy(platform, poses, prior_std_m=study.prior_std)
    assert predicted.mean_parameter_std_m == pytest.approx(study.simulated_std.mean(), rel=0.05)


def test_the_i_criterion_minimizes_the_workspace_pose_error(platform):
    errors = {}
    for criterion in ("D", "A", "I"):
        poses = plan(platform, 18, criterion=criterion).poses
        # the planner's information is the per-leg (block-diagonal) surrogate: judge it there
        errors[criterion] = predict_accuracy(platform, poses, samples=500,
                                             estimator="per-leg").pose_error_m
    assert errors["I"] < errors["A"] and errors["I"] < errors["D"]


def test_smallest_n_reaches_the_target_and_one_less_does_not(platform):
    pool = make_candidates(platform, "corners")
    reached = smallest_n(platform, 1.2e-4, candidates=pool)
    assert reached.mean_parameter_std_m <= 1.2e-4
    before = _predict(platform, pool, reached.n_poses - 1, False, "D", PAPER_NOISE)
    assert before.mean_parameter_std_m > 1.2e-4
    with pytest.raises(Exception, match="out of reach.*allow repeats"):
        smallest_n(platform, 1e-6, candidates=pool)


def test_accuracy_command_and_target_std(tmp_path, capsys):
    out = tmp_path / "acc.json"
    assert main(["accuracy", "--counts", "8:64:28", "--out", str(out), "--plot",
                 str(tmp_path / "acc.png")]) == 0
    data = json.loads(out.read_text())
    assert [row["n_poses"] for row in data["repeats"]] == [8, 36, 64]
    # 55 corners, too few for 64: the vertices of the feasible set are added (issue 18)
    assert [row["n_poses"] for row in data["distinct"]] == [8, 36, 64]
    assert "too few for N = 64: added" in capsys.readouterr().err
    stds = [row["mean_parameter_std_m"] for row in data["repeats"]]
    assert stds[0] > stds[1] > stds[2]
    assert (tmp_path / "acc.png").read_bytes()[:4] == b"\x89PNG"
    plan_path = tmp_path / "p.json"
    assert main(["plan", "--target-std", "1.2e-4", "--out", str(plan_path)]) == 0
    assert "poses reach a predicted mean parameter std" in capsys.readouterr().out
    assert 7 < len(json.loads(plan_path.read_text())["poses"]) < 55
