"""Bayesian D designs (gough_pin.design.bayesian) against independent numpy computations."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from gough_pin.design.bayesian import (
    bayesian_design,
    plan_bayesian,
    prior_after,
    prior_precision,
    whitened_rows,
)
from gough_pin.design.planner import make_candidates, plan
from gough_pin.errors import DesignError
from gough_pin.kinematics.platform import Platform
from gough_pin.measurement.covariance import gls_covariance
from gough_pin.studies.bayesian_monte_carlo import compare_plans, compare_second_round

sys.path.insert(0, os.path.dirname(__file__))
from hexapods import telescope  # noqa: E402

PERTURBATION = 5e-3
PRIOR = np.full(42, PERTURBATION / np.sqrt(3.0))


@pytest.fixture(scope="module")
def rig() -> Platform:
    return Platform.from_geometry(telescope())


def independent_posterior_log_det(platform: Platform, poses: np.ndarray,
                                  prior_std: np.ndarray) -> float:
    """-log det of the GLS posterior covariance (measurement.covariance.gls_covariance: the joint
    fit's covariance, by explicit inverses of the pose covariances)."""
    sign, value = np.linalg.slogdet(gls_covariance(platform.geometry, poses,
                                                   prior_std_m=prior_std))
    assert sign > 0
    return -float(value)


@pytest.mark.parametrize("n", [10, 18])
def test_bayes_d_posterior_log_det_beats_plain_d(rig: Platform, n: int) -> None:
    """On the ±14 mm telescope, the Bayesian D plan's posterior precision has a larger log
    det than the plain D plan's and than random plans, recomputed with numpy."""
    pool = make_candidates(rig, "corners+random:200", seed=3)
    bayes = plan_bayesian(rig, n, pool, prior_std_m=PRIOR)
    plain = plan(rig, n, pool, continuous_certificate=False)
    b = independent_posterior_log_det(rig, bayes.poses, PRIOR)
    d = independent_posterior_log_det(rig, plain.poses, PRIOR)
    assert b >= d - 1e-9
    assert b == pytest.approx(bayes.history[-1], abs=1e-6)
    rng = np.random.default_rng(0)
    for _ in range(20):
        random = pool.poses[rng.choice(pool.poses.shape[0], n, replace=False)]
        assert independent_posterior_log_det(rig, random, PRIOR) < b


def test_exact_design_below_certified_relaxation_and_one_exchange_optimal(rig: Platform
                                                                          ) -> None:
    """The relaxation's certified gap bounds every exact design; brute force over every
    single swap finds no improvement of the exchanged design."""
    pool = make_candidates(rig, "corners", seed=0)
    rows = whitened_rows(rig.geometry, pool.poses)
    precision = prior_precision(PRIOR)
    n = 12
    design = bayesian_design(rows, precision, n)
    relaxation = design.relaxation
    assert relaxation is not None and relaxation.gap_bound < 1e-2
    assert design.log_det <= relaxation.log_det + relaxation.gap_bound + 1e-8

    def value(indices: np.ndarray) -> float:
        f = rows[indices].reshape(-1, 42)
        return float(np.linalg.slogdet(f.T @ f + precision)[1])

    assert design.log_det == pytest.approx(value(design.indices), abs=1e-8)
    best = value(design.indices)
    for position in range(n):
        for k in range(rows.shape[0]):
            if k in design.indices:
                continue
            trial = design.indices.copy()
            trial[position] = k
            assert value(trial) <= best + 1e-9
    # the greedy start + exchanges reaches the same neighbourhood
    greedy = bayesian_design(rows, precision, n, method="detmax")
    assert greedy.log_det <= relaxation.log_det + relaxation.gap_bound + 1e-8


def test_prior_precision_regularises_a_singular_covariance() -> None:
    c = np.diag(np.r_[np.full(41, 1e-6), 0.0])
    p = prior_precision(covariance_m2=c)
    assert np.all(np.isfinite(p)) and np.linalg.eigvalsh(p).min() > 0
    np.testing.assert_allclose(p[:41, :41], np.eye(41) * 1e6, rtol=1e-9)
    with pytest.raises(DesignError, match="42 x 42"):
        prior_precision(covariance_m2=np.eye(3))
    with pytest.raises(DesignError, match="prior std"):
        prior_precision(np.zeros(42))


def test_paired_monte_carlo_runs_and_pairs(rig: Platform) -> None:
    """Same truths for both plans: a plan compared with itself has a zero paired
    difference; the MAP fit beats the drawing (mean |error| below the prior's 2.5 mm)."""
    poses = plan_bayesian(rig, 14, prior_std_m=PRIOR, method="detmax").poses
    result = compare_plans(rig, {"a": poses, "b": poses.copy()}, trials=12, seed=1)
    low, high = result.paired_interval("a", "b")
    # the noise differs between the two (seeded per plan), the truths do not
    assert result.mean("a") < PERTURBATION / 2
    assert low < 0.1e-3 and high > -0.1e-3


def test_second_round_after_beats_the_first_round(rig: Platform) -> None:
    """A second round of poses (any choice) lowers the error of the first round on the same
    robots (parameters and held-out poses), no trial failing."""
    result = compare_second_round(rig, 10, 10, trials=6, seed=2)
    assert all(v == 0 for v in result.failed.values())
    assert result.mean("after") < result.mean("round1")
    assert result.mean("after", "pose") < result.mean("round1", "pose")


def test_cli_plan_after_report(rig: Platform, tmp_path) -> None:
    """plan --after X.report.json reads X.yaml and the covariance; it plans at the
    calibrated geometry with the posterior prior (same log det as the API)."""
    geometry = rig.geometry.with_parameters(rig.geometry.parameter_vector() + 1e-4)
    geometry.to_yaml(tmp_path / "cal.yaml")
    # the prior geometry, written as the platform the next plan starts from
    poses = make_candidates(rig, "corners").poses[:12]
    covariance = gls_covariance(geometry, poses, prior_std_m=PRIOR)
    from gough_pin.kinematics.geometry import parameter_names

    table = {name: {"nominal_m": 0.0, "identified_m": 0.0, "predicted_std_m": 1e-3}
             for name in parameter_names()}
    (tmp_path / "cal.report.json").write_text(json.dumps(
        {"parameters": table, "covariance_m2": covariance.tolist()}))
    (tmp_path / "bad.yaml").write_text((tmp_path / "cal.yaml").read_text())
    (tmp_path / "bad.report.json").write_text(json.dumps(
        {"parameters": dict(reversed(table.items())), "covariance_m2": covariance.tolist()}))
    with pytest.raises(DesignError, match="not the geometry's parameters"):
        prior_after(tmp_path / "bad.report.json")
    (tmp_path / "bad.report.json").write_text(json.dumps({"parameters": table}))
    with pytest.raises(DesignError, match="covariance"):
        prior_after(tmp_path / "bad.report.json")
    env = {**os.environ, "PYTHONPATH": os.getcwd()}
    out = tmp_path / "next.json"
    run = subprocess.run([sys.executable, "-m", "gough_pin.cli", "plan", "--urdf",
                          str(tmp_path / "cal.yaml"), "--after",
                          str(tmp_path / "cal.report.json"), "-n", "8", "--method", "detmax",
                          "--out", str(out)], capture_output=True, text=True, env=env,
                         timeout=300)
    assert run.returncode == 0, run.stderr
    payload = json.loads(out.read_text())
    after = prior_after(tmp_path / "cal.report.json")
    api = plan_bayesian(Platform.from_geometry(after.geometry), 8, method="detmax",
                        covariance_m2=after.covariance_m2)
    np.testing.assert_allclose(np.array(payload["poses"]), api.poses, atol=1e-12)
    # the posterior as the prior: log det(F'F + C^-1) recomputed independently
    rows = whitened_rows(after.geometry, api.poses).reshape(-1, 42)
    expected = np.linalg.slogdet(rows.T @ rows + np.linalg.inv(covariance))[1]
    assert api.history[-1] == pytest.approx(expected, rel=1e-6)
    bad = subprocess.run([sys.executable, "-m", "gough_pin.cli", "plan", "--after",
                          str(tmp_path / "nothing.report.json"), "--out",
                          str(tmp_path / "x.json")], capture_output=True, text=True, env=env,
                         timeout=120)
    assert bad.returncode == 2 and "nothing.report.json" in bad.stderr
    assert not (tmp_path / "x.json").exists()


def test_plan_after_a_real_calibration(tmp_path, capsys) -> None:
    """plan -> simulate -> calibrate -> plan --after: the second plan is Bayesian D at the
    calibrated geometry with the report's covariance (recomputed here with numpy), its
    poses feasible for the calibrated robot, and it adds information the first lacks."""
    import gough_pin
    from gough_pin.cli import main

    first, measured = tmp_path / "plan.json", tmp_path / "measured.csv"
    assert main(["plan", "-n", "10", "--bayesian", "--method", "detmax", "--out",
                 str(first)]) == 0
    assert main(["simulate", "--plan", str(first), "--trials", "2", "--out",
                 str(tmp_path / "mc.json"), "--measurements-out", str(measured)]) == 0
    assert main(["calibrate", "--measurements", str(measured), "--out",
                 str(tmp_path / "cal.urdf")]) == 0
    second = tmp_path / "next.json"
    assert main(["plan", "-n", "8", "--after", str(tmp_path / "cal.report.json"),
                 "--method", "detmax", "--out", str(second)]) == 0
    report = json.loads((tmp_path / "cal.report.json").read_text())
    covariance = np.asarray(report["covariance_m2"])
    calibrated = gough_pin.load_platform(tmp_path / "cal.yaml")
    poses = np.asarray(json.loads(second.read_text())["poses"])
    assert calibrated.feasibility(poses).feasible.all()
    rows = whitened_rows(calibrated.geometry, poses).reshape(-1, 42)
    after = np.linalg.slogdet(rows.T @ rows + np.linalg.inv(covariance))[1]
    assert f"posterior log det {after:.4f}" in capsys.readouterr().out
    assert after > -np.linalg.slogdet(covariance)[1] + 1.0  # the round adds information


def test_large_candidate_sets_start_greedy(rig: Platform, monkeypatch) -> None:
    """Above MAX_CVXPY_CANDIDATES convex-detmax skips cvxpy and says so; the greedy +
    exchange design then equals the detmax method's."""
    import gough_pin.design.bayesian as bayesian

    monkeypatch.setattr(bayesian, "MAX_CVXPY_CANDIDATES", 10)
    big = plan_bayesian(rig, 8, "corners", prior_std_m=PRIOR)
    assert big.weights is None and "no relaxation above 10" in big.relaxation_solver
    greedy = plan_bayesian(rig, 8, "corners", method="detmax", prior_std_m=PRIOR)
    np.testing.assert_allclose(big.poses, greedy.poses)


@pytest.mark.parametrize("extra, message", [
    (["--criterion", "A"], "drop --criterion"),
    (["--method", "sqp"], "methods convex-detmax, convex and detmax"),
])
def test_cli_bayesian_refuses_what_it_does_not_do(tmp_path, capsys, extra, message) -> None:
    from gough_pin.cli import main

    out = tmp_path / "p.json"
    assert main(["plan", "--bayesian", "--out", str(out), *extra]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()
