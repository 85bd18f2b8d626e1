"""Every command on hexapods other than the bundled one: other sizes, strokes, architectures
and home poses (``tests/hexapods.py``).  Nothing may depend on the bundled platform's scale."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from hexapods import HEXAPODS, geometry_file

import gough_pin
from gough_pin.calibration import monte_carlo
from gough_pin.calibration.identification import identify
from gough_pin.cli import main
from gough_pin.design.information import CandidateSet
from gough_pin.design.planner import METHODS, make_candidates, plan, relax
from gough_pin.errors import DesignError, GeometryError
from gough_pin.kinematics.geometry import Geometry, reference_geometry
from gough_pin.measurement.covariance import predicted_std
from gough_pin.measurement.identifiability import identifiability
from gough_pin.measurement.prior import default_prior_std
from gough_pin.measurement.simulation import NoiseModel, simulate_experiments
from gough_pin.studies.compare import compare_methods

NAMES = list(HEXAPODS)


@pytest.fixture(scope="module", params=NAMES)
def hexapod(request):
    return request.param, gough_pin.Platform.from_geometry(HEXAPODS[request.param]())


def _scale(geometry: Geometry) -> float:
    """Length ratio to the bundled platform (noise and perturbation scale with it)."""
    return geometry.length_scale_m / reference_geometry().length_scale_m


def test_committed_geometry_files_match_their_builders():
    for name, build in HEXAPODS.items():
        assert Geometry.from_yaml(geometry_file(name)).allclose(build(), atol=0)


def test_summary_plan_simulate_calibrate_from_the_command_line(hexapod, tmp_path, capsys):
    name, platform = hexapod
    geometry = str(geometry_file(name))
    s = _scale(platform.geometry)
    assert main(["summary", "--urdf", geometry]) == 0
    assert "workspace extent" in capsys.readouterr().out
    plan_file = tmp_path / "plan.json"
    assert main(["plan", "--urdf", geometry, "--out", str(plan_file)]) == 0
    report = tmp_path / "report.json"
    measured = tmp_path / "measured.csv"
    assert main(["simulate", "--urdf", geometry, "--plan", str(plan_file), "--trials", "200",
                 "--perturbation", str(5e-3 * s), "--position-noise", str(1e-5 * s),
                 "--reading-noise", str(1e-5 * s), "--out", str(report),
                 "--measurements-out", str(measured)]) == 0
    study = json.loads(report.read_text())
    assert study["after_mean_m"] <= study["before_mean_m"]  # never worse than the drawing
    out = tmp_path / "cal.urdf"
    assert main(["calibrate", "--urdf", geometry, "--measurements", str(measured),
                 "--position-noise", str(1e-5 * s), "--reading-noise", str(1e-5 * s),
                 "--prior-std", str(5e-3 * s / np.sqrt(3)), "--out", str(out)]) == 0
    calibrated = gough_pin.load_platform(out)
    truth = Geometry.from_yaml(tmp_path / "measured.truth.yaml").parameter_vector()
    nominal = platform.geometry.parameter_vector()
    after = np.abs(calibrated.geometry.parameter_vector() - truth).mean()
    assert after < np.abs(nominal - truth).mean()


@pytest.mark.parametrize("method", METHODS)
def test_every_method_plans(hexapod, method):
    _, platform = hexapod
    result = plan(platform, 8, method=method, n_starts=3)
    assert platform.is_feasible(result.poses).all()
    assert result.certificate.exact_efficiency <= 1 + 1e-9 or method == "sqp"
    assert np.isfinite(result.observability.log_det)


@pytest.mark.parametrize("criterion", ["D", "A", "E", "O1", "O2", "O3", "O4"])
def test_every_criterion_plans(hexapod, criterion):
    _, platform = hexapod
    result = plan(platform, 12, criterion=criterion)
    assert platform.is_feasible(result.poses).all()
    assert 0 < result.certificate.efficiency_bound <= 1 + 1e-9
    assert result.identifiability is not None


def test_prior_keeps_small_stroke_calibration_better_than_the_drawing():
    platform = gough_pin.Platform.from_geometry(HEXAPODS["telescope"]())
    poses = plan(platform, 18).poses
    without = monte_carlo(platform, poses, trials=300, seed=1, prior_std_m=None)
    with_prior = monte_carlo(platform, poses, trials=300, seed=1)
    assert without.after_mean > without.before_mean  # the unregularized fit is worse ...
    assert with_prior.after_mean < with_prior.before_mean  # ... the MAP fit is not
    # and the identifiability analysis names what the poses cannot see
    analysis = identifiability(platform.geometry, poses, with_prior.prior_std)
    assert not analysis.well_determined and analysis.weak_directions
    assert analysis.weak_directions[0].singular_value < 1
    # the per-leg analysis (SVD) equals the independent per-leg normal-matrix inverse, and the
    # default one the GLS estimator's covariance
    per_leg = identifiability(platform.geometry, poses, with_prior.prior_std,
                              estimator="per-leg")
    np.testing.assert_allclose(per_leg.posterior_std_m,
                               predicted_std(platform.geometry, poses,
                                             prior_std_m=with_prior.prior_std), rtol=1e-8)
    np.testing.assert_allclose(analysis.posterior_std_m, with_prior.predicted_std, rtol=1e-8)
    # and the Monte Carlo confirms the posterior std (the prior is the simulation's truth)
    np.testing.assert_allclose(with_prior.simulated_std, with_prior.predicted_std, rtol=0.2)


@pytest.mark.parametrize("factor", [1e-3, 1e3])
def test_results_are_scale_invariant(platform, factor):
    base = plan(platform, 18)
    scaled_platform = gough_pin.Platform.from_geometry(platform.geometry.scaled(factor))
    scaled = plan(scaled_platform, 18)
    np.testing.assert_array_equal(np.sort(scaled.candidate_indices),
                                  np.sort(base.candidate_indices))
    stretch = np.array([factor] * 3 + [1.0] * 3)
    np.testing.assert_allclose(scaled.poses, base.poses * stretch, rtol=1e-8,
                               atol=1e-9 * factor)
    noise = NoiseModel(position_m=1e-5 * factor, reading_m=1e-5 * factor)
    reference = monte_carlo(platform, base.poses, trials=100, seed=2)
    study = monte_carlo(scaled_platform, scaled.poses, trials=100, seed=2,
                        perturbation_m=5e-3 * factor, noise=noise)
    assert study.after_mean / factor == pytest.approx(reference.after_mean, rel=1e-6)
    assert study.before_mean / factor == pytest.approx(reference.before_mean, rel=1e-9)


def test_home_at_a_stroke_end_samples_the_whole_workspace():
    low_home = gough_pin.Platform.from_geometry(HEXAPODS["home_at_stroke_start"]())
    readings = low_home.inverse_kinematics(low_home.geometry.home_pose)
    assert np.allclose(readings, low_home.geometry.reading_range[0], atol=1e-12)
    candidates = make_candidates(low_home, "random:2000").poses
    limits = low_home.workspace_limits()
    # the samples spread over the workspace, not over a slice through home
    spread = (candidates.max(axis=0) - candidates.min(axis=0)) / (limits[:, 1] - limits[:, 0])
    assert np.all(spread > 0.6), spread
    assert np.abs(candidates[:, [0, 3, 4]]).max(axis=0).min() > 0
    # and a reading a hair beyond the stroke end at home is round-off, not an error
    data = low_home.geometry.to_dict()
    data["home_pose"][2] -= 1e-9
    Geometry.from_dict(data)
    data["home_pose"][2] -= 1e-3
    with pytest.raises(GeometryError, match="home_pose"):
        Geometry.from_dict(data)


def test_controller_pose_limits_are_honoured_everywhere(platform, tmp_path, capsys):
    data = platform.geometry.to_dict()
    data["pose_limits"] = {"x": [-0.1, 0.1], "q3": [-0.3, 0.3]}
    path = tmp_path / "limited.yaml"
    path.write_text(yaml.safe_dump(data))
    limited = gough_pin.load_platform(path)
    home = limited.geometry.home_pose
    outside = home + [0.11, 0, 0, 0, 0, 0]
    assert platform.is_feasible(outside) and not limited.is_feasible(outside)
    assert "beyond the controller's pose limit" in limited.feasibility(outside).violations()[0]
    for spec in ("corners", "random:500"):
        poses = make_candidates(limited, spec).poses
        assert np.all(np.abs(poses[:, 0] - home[0]) <= 0.1)
        assert np.all(np.abs(poses[:, 5] - home[5]) <= 0.3)
    assert make_candidates(limited, "corners").poses.shape[0] < make_candidates(
        platform, "corners").poses.shape[0]
    sqp = plan(limited, 8, method="sqp", n_starts=3)
    assert limited.is_feasible(sqp.poses).all()
    workspace = limited.workspace_limits()
    assert workspace[0, 1] <= 0.1 + 1e-12 and workspace[5, 0] >= -0.3 - 1e-12
    assert main(["summary", "--urdf", str(path)]) == 0
    assert "controller pose limits" in capsys.readouterr().out
    # through the URDF side file and back
    from gough_pin.kinematics.urdf import write_urdf

    urdf, _ = write_urdf(limited.geometry, tmp_path / "limited.urdf")
    assert gough_pin.load_platform(urdf).geometry.allclose(limited.geometry, atol=0)


def test_cone_axes_survive_a_moved_home_pose(platform):
    base_axes, platform_axes = platform.geometry.neutral_axes()
    data = platform.geometry.to_dict()
    data["base_cone_axes"] = base_axes.tolist()
    data["platform_cone_axes"] = platform_axes.tolist()
    data["home_pose"] = [0.0, 0.0, 0.55, 0.0, 0.0, 0.0]
    moved = Geometry.from_dict(data)
    np.testing.assert_allclose(moved.neutral_axes()[0], base_axes, atol=1e-15)
    without = Geometry.from_dict({k: v for k, v in data.items() if "cone" not in k})
    assert not np.allclose(without.neutral_axes()[0], base_axes)


def test_the_fast_solver_falls_back_to_cvxpy_and_says_so(monkeypatch):
    from gough_pin.design import approximate

    platform = gough_pin.Platform.from_geometry(HEXAPODS["vertical_horizontal"]())
    candidates = CandidateSet.from_poses(platform.geometry, make_candidates(platform).poses)
    reference = relax(candidates, "A", "cvxpy")
    first = relax(candidates, "A", "fast")  # at the edge of what it certifies (1e-9)

    def trace(weights: np.ndarray) -> float:
        return float(np.trace(np.linalg.inv(candidates.information(weights)), axis1=1,
                              axis2=2).sum())

    if first.solver.startswith("fast"):  # certified: at least as good as cvxpy's
        assert trace(first.weights) <= trace(reference.weights) * (1 + 1e-8)
    else:
        assert "fallback" in first.solver and first.solver.startswith("cvxpy")
    # a solver that gives up at its first uncertified round: the real fallback path
    monkeypatch.setattr(approximate, "STALL_ROUNDS", 0)
    design = relax(candidates, "A", "fast")
    assert "fallback" in design.solver and design.solver.startswith("cvxpy")
    np.testing.assert_allclose(design.weights, reference.weights, atol=1e-6)
    monkeypatch.undo()
    # --solver governs the certificate too: an A plan's D certificate comes from cvxpy here
    result = plan(platform, 12, criterion="A", solver="cvxpy")
    assert result.relaxation_solver.startswith("cvxpy")


def test_compare_keeps_the_rows_that_worked(platform):
    with pytest.raises(DesignError, match="method must be one of"):
        compare_methods(platform, methods=("convex", "greedy"))  # refused before any work
    with pytest.raises(DesignError, match="no method"):
        compare_methods(platform, methods=())
    rows, plans = compare_methods(platform, n=40, candidates="corners",
                                  methods=("convex", "convex:A"), trials=20)
    assert [r.failed for r in rows] == [False, False]
    # given candidates too few for N fail with the price of repeats (the default "corners"
    # would fall back to the vertices of the feasible set, tests/test_anyhex.py)
    rows, _ = compare_methods(platform, n=60, candidates=make_candidates(platform, "corners"),
                              methods=("convex", "random"), trials=20)
    assert all(r.failed and "distinct poses requested" in r.error
               and "D-efficiency" in r.error for r in rows)


def test_gauss_newton_converges_on_metre_scale_ill_conditioned_problems():
    # the absolute 1e-13 m step tolerance never converged here; the decrement criterion does
    platform = gough_pin.Platform.from_geometry(HEXAPODS["scaled_100"]())
    poses = plan(platform, 18).poses
    noise = NoiseModel(position_m=1e-3, reading_m=1e-3)
    sim = simulate_experiments(platform.geometry, poses, 1, seed=3, perturbation_m=0.5,
                               noise=noise)
    for prior in (None, "geometry"):
        result = identify(platform, sim.measured_poses[0], sim.readings[0], noise=noise,
                          prior_std_m=prior, estimator="per-leg")
        lm = identify(platform, sim.measured_poses[0], sim.readings[0], noise=noise,
                      prior_std_m=prior, method="lm", estimator="per-leg")
        assert np.all(np.abs(result.parameters - lm.parameters) < 1e-4 * lm.predicted_std_m)
    assert default_prior_std(platform.geometry)[0] == pytest.approx(
        100 * default_prior_std(reference_geometry())[0])
