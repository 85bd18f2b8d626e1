"""The goodness of fit split into its data part and its prior part (gough_pin.calibration.
fit_checks.chi_square_parts): the expected value of each part, derived for the linearised MAP,
against the Monte Carlo mean of many seeded nonlinear fits (truth drawn from the prior, from a
prior 5x too loose and 2x too tight, data noise as stated and 3x it); the part the message
blames against the part that was made wrong; and the reviewer's scenario (a simulated spread
5x below the drawing's tolerance was reported as "data far less noisy than the stated noise")
through the CLI, on the bundled platform and on another one."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from fit_experiments import (
    GAUSSIAN,
    gaussian_experiments,
    rig_platform,
    tracker_goodness_of_fit,
)
from hexapods import geometry_file
from instruments import anchored_ballbar_file, anchored_targets_file

import gough_pin
from gough_pin.calibration.fit_checks import goodness_of_fit
from gough_pin.calibration.identification import identify_batch
from gough_pin.calibration.validation import inverse_linearization, validated_identify
from gough_pin.cli import main
from gough_pin.design.planner import plan
from gough_pin.kinematics import closed_form
from gough_pin.measurement.prior import default_perturbation, default_prior_std

TRIALS = 150


@pytest.fixture(scope="module", params=["default", "telescope"])
def rig(request):
    platform = rig_platform(request.param)
    return platform, plan(platform, 18).poses, default_prior_std(platform.geometry)


def _experiments(platform, poses, prior, noise_scale: float, spread_scale: float, seed: int):
    """``TRIALS`` seeded experiments: the truth drawn about the drawing with
    ``spread_scale`` x the prior std, gaussian noise ``noise_scale`` x the stated noise."""
    rng = np.random.default_rng(seed)
    true = platform.geometry.parameter_vector()[None] + rng.normal(
        0.0, 1.0, (TRIALS, 42)) * prior * spread_scale
    return gaussian_experiments(platform, poses, true, rng, noise_scale)


_FITS: dict = {}


def _fits(rig, noise_scale: float, spread_scale: float) -> list:
    """The goodness of fit of the seeded experiments' MAP fits (computed once per case)."""
    platform, poses, prior = rig
    key = (platform.geometry.length_scale_m, len(poses), noise_scale, spread_scale)
    if key not in _FITS:
        measured, readings = _experiments(platform, poses, prior, noise_scale, spread_scale,
                                          seed=int(10 * noise_scale + 100 * spread_scale))
        estimates, _ = identify_batch(platform.geometry, measured, readings, GAUSSIAN, prior)
        used = np.ones(len(poses), dtype=bool)
        _FITS[key] = [goodness_of_fit(inverse_linearization(
            platform.geometry, measured[k], readings[k], GAUSSIAN, prior, estimates[k]), used)
            for k in range(len(measured))]
    return _FITS[key]


#: (real noise / stated noise, real spread of the truth / prior std)
CASES = [(1.0, 1.0), (1.0, 0.2), (1.0, 2.0), (3.0, 1.0)]


@pytest.mark.parametrize("noise_scale,spread_scale", CASES)
def test_expected_parts_match_the_monte_carlo_means(rig, noise_scale, spread_scale):
    """E chi2_d = a^2 |M_dd|^2 + c^2 |M_dP|^2 (and the prior part alike), at a = c = 1
    m - tr H_dd and q - tr H_PP: each within 4 standard errors of the mean of 150 seeded
    nonlinear MAP fits; the scale estimates (the 2x2 system) recover a^2 and c^2 on average."""
    fits = _fits(rig, noise_scale, spread_scale)
    a2, c2 = noise_scale**2, spread_scale**2
    for name in ("data", "prior"):
        parts = [getattr(fit, name) for fit in fits]
        observed = np.array([part.chi2 for part in parts])
        predicted = np.mean([part.expected_at(a2, c2) for part in parts])
        error = observed.std(ddof=1) / np.sqrt(len(observed))
        assert abs(observed.mean() - predicted) < 4.0 * error, (name, observed.mean(),
                                                                predicted, error)
        scale2 = np.mean([part.scale2 for part in parts])
        assert scale2 == pytest.approx(a2 if name == "data" else c2, rel=0.15)
    for fit in fits:  # the closed forms at a = c = 1
        assert fit.data.expected == pytest.approx(fit.rows - fit.effective_parameters)
        assert fit.prior.expected == pytest.approx(fit.prior_rows - fit.prior_parameters)
        assert fit.data.expected + fit.prior.expected == pytest.approx(fit.dof)
    if (noise_scale, spread_scale) == (1.0, 1.0):  # the std is the spread of the part too
        for name in ("data", "prior"):
            observed = np.array([getattr(fit, name).chi2 for fit in fits])
            std = np.mean([getattr(fit, name).std for fit in fits])
            assert observed.std(ddof=1) == pytest.approx(std, rel=0.25)


def test_part_p_values_are_uniform_when_noise_and_prior_are_right(rig):
    """Each part's tail (Satterthwaite's scaled chi-square, the other part's scale at its
    estimate: an approximation) is uniform over seeded fits whose truth is drawn from the
    prior with the stated noise (KS)."""
    from scipy.stats import kstest

    fits = _fits(rig, 1.0, 1.0)
    for name in ("data", "prior"):
        p_values = [getattr(fit, name).p_high for fit in fits]
        assert kstest(p_values, "uniform").pvalue > 1e-3, name


@pytest.mark.parametrize("noise_scale,spread_scale,direction,blamed", [
    (3.0, 1.0, "high", "data"), (1.0, 2.0, "high", "prior"), (1.0, 0.2, "low", "prior")])
def test_the_part_blamed_is_the_part_made_wrong(rig, noise_scale, spread_scale, direction,
                                                blamed):
    """Over many seeded fits where one part was made wrong, the fits whose total test fires
    blame that part and only it."""
    fits = _fits(rig, noise_scale, spread_scale)
    names = [[part.name for part in fit.off_parts(direction)] for fit in fits]
    assert np.mean([found == [blamed] for found in names]) > 0.95, names


def test_data_3x_noisier_than_stated_is_refused_naming_the_data(rig):
    platform, poses, prior = rig
    measured, readings = _experiments(platform, poses, prior, 3.0, 1.0, seed=3)
    _, validation = validated_identify(platform, measured[0], readings[0], GAUSSIAN, prior)
    assert validation.poor
    assert "the data are noisier than the stated noise" in validation.diagnosis
    assert "the prior is tighter" not in validation.diagnosis


def test_a_prior_too_tight_is_refused_naming_the_prior(rig):
    platform, poses, prior = rig
    measured, readings = _experiments(platform, poses, prior, 1.0, 2.0, seed=5)
    _, validation = validated_identify(platform, measured[0], readings[0], GAUSSIAN, prior)
    assert validation.poor
    assert "the prior is tighter than the data show" in validation.diagnosis
    assert "noisier than the stated noise" not in validation.diagnosis


# ------------------------------------------------------- the reviewer's scenario, CLI
def _scenario(tmp_path: Path, capsys, platform_name: str, device: str, spread: float,
              extra: list[str] = ()) -> tuple[int, str, dict | None]:
    """simulate with the truth spread ``spread`` x the drawing's tolerance, then calibrate
    with the defaults; returns calibrate's exit code, its stderr and its report."""
    urdf = [] if platform_name == "default" else ["--urdf", str(geometry_file(platform_name))]
    geometry = gough_pin.load_platform(*([] if platform_name == "default" else
                                         [str(geometry_file(platform_name))])).geometry
    instrument = []
    if device in ("ballbar", "points"):
        made = anchored_ballbar_file if device == "ballbar" else anchored_targets_file
        instrument = ["--device", device, "--targets", str(made(tmp_path, geometry))]
    count = ["-n", "40"] if device == "ballbar" else []
    assert main(["plan", *urdf, *instrument, *count, "--out", str(tmp_path / "plan.json")]) == 0
    perturbation = spread * default_perturbation(geometry)
    assert main(["simulate", "--plan", str(tmp_path / "plan.json"), *urdf, *instrument,
                 "--trials", "2", "--perturbation", repr(perturbation), *extra, "--out",
                 str(tmp_path / "r.json"), "--measurements-out", str(tmp_path / "m.csv")]) == 0
    capsys.readouterr()
    code = main(["calibrate", *urdf, *instrument, "--measurements", str(tmp_path / "m.csv"),
                 "--out", str(tmp_path / "cal.urdf")])
    err = capsys.readouterr().err
    report = tmp_path / "cal.report.json"
    return code, err, json.loads(report.read_text()) if report.exists() else None


@pytest.mark.parametrize("platform_name", ["default", "small_instrument"])
@pytest.mark.parametrize("device", ["pose", "points", "ballbar"])
def test_a_spread_below_the_tolerance_is_not_blamed_on_the_data(tmp_path, capsys,
                                                                platform_name, device):
    """The reviewer's scenario (the bundled platform: --perturbation 1e-3 against the default
    2.887 mm prior std, a spread 0.2x the prior): the data noise is right, so no "less noisy"
    warning; when chi2 is low enough to warn, the warning names the loose prior."""
    code, err, report = _scenario(tmp_path, capsys, platform_name, device,
                                  spread=1e-3 / default_perturbation(
                                      gough_pin.load_platform().geometry))
    assert code == 0, err
    assert "less noisy" not in err
    validation = report["validation"]
    checks = validation.get("checks", validation)
    assert checks["chi2_prior"] < checks["chi2_prior_expected"]  # the prior part is low
    if "chi2 is far below" in err:
        assert "the prior is looser than the data show" in err
        assert "--prior-std" in err


@pytest.mark.parametrize("platform_name", ["default", "small_instrument"])
@pytest.mark.parametrize("device", ["pose", "ballbar"])
def test_data_3x_noisier_than_stated_still_blames_the_data(tmp_path, capsys, platform_name,
                                                           device):
    noisy = ["--position-noise", "3e-5", "--reading-noise", "3e-5"]
    if device == "pose":
        noisy += ["--angle-noise-deg", "0.03"]
    code, err, _ = _scenario(tmp_path, capsys, platform_name, device, spread=1.0, extra=noisy)
    assert code != 0
    assert "the data are noisier than the stated noise" in err


# ---------------------------------------------- the clever traces against the brute force
def _brute_force_parts(lin, used):
    """Mean (a = c = 1), the weights of a^2 and c^2 and the std of each part from the
    explicit (m+q)^2 matrix M = I - H of the stacked [data; prior] problem."""
    rows = lin.jacobian[used].reshape(-1, lin.jacobian.shape[2])
    stacked = np.vstack([rows, lin.prior_jacobian])
    m = rows.shape[0]
    projector = np.eye(len(stacked)) - stacked @ np.linalg.pinv(stacked.T @ stacked,
                                                                rcond=1e-10) @ stacked.T
    out = {}
    for name, own in (("data", slice(0, m)), ("prior", slice(m, None))):
        block = projector[own]  # rows of this part: r_x = block @ e
        from_data, from_prior = np.sum(block[:, :m] ** 2), np.sum(block[:, m:] ** 2)
        covariance = block @ block.T
        out[name] = (np.trace(projector[own, own]), from_data, from_prior,
                     np.sqrt(2.0 * np.sum(covariance**2)))
    return out


def test_part_traces_equal_the_explicit_hat_matrix(rig):
    """The eigenvalue sums of chi_square_parts against M built in full, on the inverse fit and
    on a tracker fit whose 12 gauge directions only the prior pins."""
    from gough_pin.calibration.device_experiments import simulate_measurements, tracker_frame
    from gough_pin.calibration.forward_identification import forward_identify
    from gough_pin.kinematics.workspace_sampling import random_feasible_poses
    from gough_pin.measurement.device_truth import DeviceTruth
    from gough_pin.measurement.devices import PointsDevice

    platform, poses, prior = rig
    measured, readings = _experiments(platform, poses, prior, 1.0, 1.0, seed=11)
    estimate, _ = identify_batch(platform.geometry, measured[:1], readings[:1], GAUSSIAN, prior)
    linearized = [(inverse_linearization(platform.geometry, measured[0], readings[0], GAUSSIAN,
                                         prior, estimate[0]), len(poses))]
    g = platform.geometry
    targets = np.array([[0.2, 0.0, 0.04], [-0.1, 0.18, 0.04], [-0.1, -0.18, 0.04]]) * \
        g.length_scale_m
    device = PointsDevice(targets)
    tracker_poses = random_feasible_poses(platform, 12, seed=3)
    commanded = closed_form.readings(tracker_poses, g.base_anchors, g.platform_anchors,
                                     g.leg_offsets)
    rng = np.random.default_rng(0)
    std = float(np.mean(prior))
    truth = DeviceTruth(g.with_parameters(g.parameter_vector() + rng.normal(0.0, std, 42)),
                        device.with_frame(tracker_frame(g, rng)).with_targets(
                            targets + rng.normal(0.0, std, targets.shape)), np.zeros(6))
    shots, points = simulate_measurements(truth, commanded, tracker_poses, GAUSSIAN, rng)
    fit = forward_identify(g, device, shots, points, GAUSSIAN, prior_std_m=std,
                           target_std_m=std, platform_jacobian="closed-form")
    linearized.append((fit.linearized, 12))
    for lin, groups in linearized:
        for used in (np.ones(groups, dtype=bool), np.arange(groups) % 4 != 1):
            result = goodness_of_fit(lin, used)
            brute = _brute_force_parts(lin, used)
            for name in ("data", "prior"):
                part = getattr(result, name)
                mean, from_data, from_prior, std_part = brute[name]
                assert part.expected == pytest.approx(mean, rel=1e-6, abs=1e-6)
                assert part.from_data == pytest.approx(from_data, rel=1e-6, abs=1e-6)
                assert part.from_prior == pytest.approx(from_prior, rel=1e-6, abs=1e-6)
                assert part.std == pytest.approx(std_part, rel=1e-6)


@pytest.mark.parametrize("spread_scale", [1.0, 0.2])
def test_expected_parts_match_the_monte_carlo_means_of_tracker_fits(platform, spread_scale):
    """The same check on the forward method (a tracker in an unknown frame, targets
    identified): 80 seeded fits, the truth spread 1x and 0.2x the prior std."""
    std = 1e-3 * platform.geometry.length_scale_m
    fits = tracker_goodness_of_fit(platform, 80, spread_scale * std, std,
                                   np.random.default_rng(int(10 * spread_scale)))
    for name in ("data", "prior"):
        parts = [getattr(fit, name) for fit in fits]
        observed = np.array([part.chi2 for part in parts])
        predicted = np.mean([part.expected_at(1.0, spread_scale**2) for part in parts])
        error = observed.std(ddof=1) / np.sqrt(len(observed))
        assert abs(observed.mean() - predicted) < 4.0 * error, (name, observed.mean(),
                                                                predicted, error)
