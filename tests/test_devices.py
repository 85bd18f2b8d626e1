"""Measuring devices and the forward method: Jacobians against finite differences, gauge
freedoms, identification of a simulated rig with an unknown tracker frame and targets, encoder
gains, device plans (cvxpy as the independent reference) and their Monte Carlo."""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pinocchio as pin
import pytest

from gough_pin.calibration.device_experiments import (
    device_monte_carlo,
    perturbed_truth,
    simulate_measurements,
    true_poses,
)
from gough_pin.calibration.forward_identification import forward_identify
from gough_pin.design.device_information import DeviceRows, device_candidate_set, device_model
from gough_pin.design.joint_information import solve_d_optimal_joint
from gough_pin.design.planner import make_candidates, plan
from gough_pin.errors import IdentifiabilityError, MeasurementError
from gough_pin.kinematics import closed_form
from gough_pin.kinematics.workspace_sampling import random_feasible_poses
from gough_pin.measurement.devices import PointsDevice, PoseDevice, read_targets
from gough_pin.measurement.forward_model import ForwardModel, ParameterLayout
from gough_pin.measurement.gauge import _moved, align, gauge_basis
from gough_pin.measurement.simulation import NoiseModel

TARGETS = np.array([[0.25, 0.0, 0.03], [-0.12, 0.21, 0.03], [-0.12, -0.21, 0.03]])
NOISE = NoiseModel(position_m=1e-5, reading_m=1e-5, distribution="gaussian")
FRAME = pin.SE3(pin.exp3(np.array([0.3, -0.2, 2.0])), np.array([2.5, -1.0, 0.4])).homogeneous

DEVICES = {
    "points-3": (PointsDevice(TARGETS, FRAME), ParameterLayout(3, True, True, True)),
    "points-1": (PointsDevice(TARGETS[:1], FRAME), ParameterLayout(1, False, True, True)),
    "pose": (PoseDevice(FRAME), ParameterLayout(0, True, True, False)),
}


def _finite_difference(model: ForwardModel, theta, readings, poses, step=1e-7):
    columns = []
    for k in range(len(theta)):
        e = np.zeros(len(theta))
        e[k] = step
        plus, _ = model.predict(theta + e, readings, poses)
        minus, _ = model.predict(theta - e, readings, poses)
        columns.append(model.residuals(plus, minus) / (2 * step))
    return np.stack(columns, axis=2)


@pytest.mark.parametrize("name", list(DEVICES))
@pytest.mark.parametrize("platform_jacobian", ["pinocchio", "closed-form"])
def test_forward_method_jacobian_matches_finite_differences(platform, name,
                                                            platform_jacobian):
    device, layout = DEVICES[name]
    model = ForwardModel(platform.geometry, device, layout, platform_jacobian)
    poses = random_feasible_poses(platform, 6, seed=1)
    readings = platform.inverse_kinematics(poses)
    theta = model.initial_vector() + np.random.default_rng(0).normal(0, 1e-3, layout.size)
    theta[layout.frame_slice] = 0.0  # the frame is perturbed on the right, from zero
    _, at = model.predict(theta, readings, poses)
    analytic, reading_jacobian = model.jacobian(theta, readings, at)
    numeric = _finite_difference(model, theta, readings, at)
    assert np.abs(analytic - numeric).max() < 1e-7 * np.abs(analytic).max()
    plus, _ = model.predict(theta, readings + 1e-7 * np.eye(6)[2], at)
    minus, _ = model.predict(theta, readings - 1e-7 * np.eye(6)[2], at)
    assert np.abs(reading_jacobian[:, :, 2] - model.residuals(plus, minus) / 2e-7).max() < 1e-6


def test_pinocchio_and_closed_form_platform_jacobians_agree(platform):
    device, layout = DEVICES["points-3"]
    poses = random_feasible_poses(platform, 10, seed=4)
    readings = platform.inverse_kinematics(poses)
    jacobians = [ForwardModel(platform.geometry, device, layout, kind).jacobian(
        ForwardModel(platform.geometry, device, layout, kind).initial_vector(), readings,
        poses)[0] for kind in ("pinocchio", "closed-form")]
    assert np.abs(jacobians[0] - jacobians[1]).max() < 1e-12 * np.abs(jacobians[0]).max()


@pytest.mark.parametrize("name", list(DEVICES))
def test_gauge_motions_change_no_measurement(platform, name):
    device, layout = DEVICES[name]
    model = ForwardModel(platform.geometry, device, layout, "closed-form")
    poses = random_feasible_poses(platform, 8, seed=2)
    readings = platform.inverse_kinematics(poses)
    theta = model.initial_vector()
    basis = gauge_basis(model, theta)
    assert basis.shape[1] == {"points-3": 12, "points-1": 12, "pose": 6}[name]
    before, at = model.predict(theta, readings, poses)
    moved = _moved(model, theta, np.array([0.01, -0.02, 0.03, 0.05, -0.04, 0.1]),
                   np.array([0.02, 0.01, -0.01, -0.03, 0.02, 0.2]) if layout.targets else None)
    after, _ = model.predict(moved, readings, poses)
    assert np.abs(model.residuals(after, before)).max() < 1e-10
    jacobian = model.jacobian(theta, readings, at)[0]
    assert np.abs(jacobian @ basis).max() < 1e-6 * np.abs(jacobian).max()


def _experiment(platform, device, n_poses=30, seed=0, gain_error=0.0, poses=None,
                noise=NOISE):
    rng = np.random.default_rng(seed)
    truth = perturbed_truth(platform.geometry, device, 1e-3, rng, gain_error=gain_error)
    if poses is None:
        poses = random_feasible_poses(platform, n_poses, seed=seed + 10)
    commanded = platform.inverse_kinematics(poses)
    readings, measured = simulate_measurements(truth, commanded, poses, noise, rng)
    return truth, readings, measured


def _truth_theta(fit, truth):
    from gough_pin.calibration.device_experiments import _truth_vector

    return _truth_vector(fit.model, truth)


def test_identification_recovers_a_rig_with_unknown_tracker_frame_and_targets(platform):
    nominal = PointsDevice(TARGETS)  # the tracker's frame is unknown: start from identity
    truth, readings, measured = _experiment(platform, nominal, n_poses=30)
    assert np.linalg.norm(truth.device.device_from_base[:3, 3]) > 2.0  # metres away
    fit = forward_identify(platform.geometry, nominal, readings, measured, NOISE)
    assert fit.gauge_dimension == 12 and fit.rank == len(fit.theta) - 12
    assert 0.6 < fit.chi2_per_dof < 1.4  # the residuals match the noise model
    reference = _truth_theta(fit, truth)
    aligned = align(fit.model, fit.theta, reference)
    errors = np.abs(aligned - reference)[:42]
    before = np.abs(platform.geometry.parameter_vector() - truth.geometry.parameter_vector())
    assert errors.mean() < 0.3 * before.mean()
    assert np.mean(errors / fit.std[:42] < 3.5) > 0.95  # consistent with the covariance
    # the tracker's frame itself is found, metres away and turned, to under 1 mm / 0.5 mrad
    # in the truth's gauge (in its own it differs by the convention's motion)
    frame = aligned[fit.model.layout.frame_slice] - reference[fit.model.layout.frame_slice]
    assert np.abs(frame[:3]).max() < 1e-3 and np.abs(frame[3:]).max() < 5e-4
    # held-out prediction at the noise level (10 um per coordinate), not mm
    held = random_feasible_poses(platform, 30, seed=77)
    commanded = platform.inverse_kinematics(held)
    real = truth.device.measure(true_poses(truth, commanded, held))
    predicted = fit.predict(commanded, held)
    error = np.linalg.norm((predicted - real).reshape(-1, 3), axis=1)
    assert error.mean() < 2e-5


def test_encoder_gains_hide_in_the_residuals_but_not_in_the_parameters(platform):
    """A 300 ppm scale error on the encoders: at 10 um noise chi2/dof stays below 1.6 (the
    residuals look fine), while at 2 um, estimating the gains cuts the parameter error by
    more than 40 % (README: measuring devices)."""
    nominal = PointsDevice(TARGETS)
    poses = plan(platform, 30, device=nominal, encoder_gains=True).poses
    errors = {True: [], False: []}
    for seed in range(2):
        for noise_m, check in ((1e-5, "chi2"), (2e-6, "errors")):
            noise = NoiseModel(position_m=noise_m, reading_m=noise_m, distribution="gaussian")
            truth, readings, measured = _experiment(platform, nominal, seed=seed,
                                                    gain_error=3e-4, poses=poses, noise=noise)
            for gains in (False, True):
                fit = forward_identify(platform.geometry, nominal, readings, measured, noise,
                                       encoder_gains=gains)
                if check == "chi2" and not gains:
                    assert fit.chi2_per_dof < 1.6
                if check == "errors":
                    reference = _truth_theta(fit, truth)
                    aligned = align(fit.model, fit.theta, reference)
                    errors[gains].append(np.abs(aligned - reference)[:42].mean())
                    if gains:
                        assert np.abs(fit.gains - truth.gains).max() < 5e-5
    assert np.mean(errors[True]) < 0.6 * np.mean(errors[False])


def test_the_pose_device_with_an_unknown_frame(platform):
    poses = plan(platform, 20, device=PoseDevice()).poses
    truth, readings, measured = _experiment(platform, PoseDevice(), seed=5, poses=poses)
    fit = forward_identify(platform.geometry, PoseDevice(), readings, measured, NOISE)
    assert fit.gauge_dimension == 6
    reference = _truth_theta(fit, truth)
    aligned = align(fit.model, fit.theta, reference)
    before = np.abs(platform.geometry.parameter_vector() - truth.geometry.parameter_vector())
    assert np.abs(aligned - reference)[:42].mean() < 0.3 * before.mean()


def test_bad_measurements_are_refused(platform):
    nominal = PointsDevice(TARGETS)
    _, readings, measured = _experiment(platform, nominal, n_poses=30)
    broken = measured.copy()
    broken[4, 2] = np.nan
    with pytest.raises(MeasurementError, match="measurements row 4 column 3 is not finite"):
        forward_identify(platform.geometry, nominal, readings, broken, NOISE)
    with pytest.raises(MeasurementError, match=r"must be \(n, 9\)"):
        forward_identify(platform.geometry, nominal, readings, measured[:, :6], NOISE)
    with pytest.raises(IdentifiabilityError, match="gauge-free unknowns"):
        forward_identify(platform.geometry, nominal, readings[:4], measured[:4], NOISE,
                         prior_std_m=None)


def test_targets_file_errors_name_the_file(tmp_path):
    good = tmp_path / "t.yaml"
    good.write_text("targets: [[0.1, 0, 0.02], [0, 0.1, 0.02]]\n")
    assert read_targets(good).shape == (2, 3)
    for text, message in (("targets: []\n", "non-empty list"),
                          ("points: [[0, 0, 0]]\n", "key 'targets'"),
                          ("targets: [[0, 0]]\n", r"\[x, y, z\]"),
                          ("targets: [[0, 0, .nan]]\n", "non-finite")):
        bad = tmp_path / "bad.yaml"
        bad.write_text(text)
        with pytest.raises(MeasurementError, match=message):
            read_targets(bad)


def test_device_relaxation_matches_cvxpy(platform):
    pool = make_candidates(platform, "corners")
    rows = device_candidate_set(DeviceRows(device_model(platform.geometry,
                                                        PointsDevice(TARGETS[:1])), NOISE),
                                pool.poses)
    design = solve_d_optimal_joint(rows)
    p = rows.parameters
    assert design.efficiency_bound >= 1 - 1e-5
    whitening = np.linalg.inv(np.linalg.cholesky(rows.information(np.full(rows.size,
                                                                          1 / rows.size))))
    factors = rows.factors @ whitening.T
    w = cp.Variable(rows.size, nonneg=True)
    outer = np.einsum("kra,krb->kab", factors, factors).reshape(rows.size, -1)
    information = cp.reshape(outer.T @ w, (p, p), order="C")
    problem = cp.Problem(cp.Maximize(cp.log_det(information)), [cp.sum(w) == 1])
    problem.solve(solver=cp.CLARABEL)
    assert problem.status == cp.OPTIMAL
    reference = problem.value - 2 * np.log(np.abs(np.linalg.det(whitening)))
    assert design.log_det <= reference + 1e-3
    assert design.log_det >= reference - p * np.log(1 / design.efficiency_bound) - 1e-3


def test_a_device_plan_beats_random_poses(platform):
    device = PointsDevice(TARGETS)
    planned = plan(platform, 30, device=device)
    assert planned.certificate.efficiency_bound >= 1 - 1e-5
    assert planned.certificate.exact_efficiency_bound > 0.85
    assert planned.certificate.continuous_efficiency_estimate > 0.5
    held = random_feasible_poses(platform, 20, seed=99)
    random = random_feasible_poses(platform, 30, seed=5)
    results = {name: device_monte_carlo(platform.geometry, device, poses, held, trials=6,
                                        noise=NOISE, seed=1)
               for name, poses in (("planned", planned.poses), ("random", random))}
    assert results["planned"].after_mean < 0.7 * results["random"].after_mean
    assert results["planned"].holdout_mean < results["random"].holdout_mean
    assert results["planned"].holdout_mean < 2e-5 < results["planned"].holdout_before_m.min()


def test_true_poses_follow_the_commanded_readings(platform):
    """The simulated robot goes where its true geometry takes the commanded readings."""
    truth = perturbed_truth(platform.geometry, PointsDevice(TARGETS), 1e-3,
                            np.random.default_rng(0), gain_error=3e-4)
    poses = random_feasible_poses(platform, 5, seed=3)
    commanded = platform.inverse_kinematics(poses)
    reached = true_poses(truth, commanded, poses)
    g = truth.geometry
    lengths = closed_form.readings(reached, g.base_anchors, g.platform_anchors, g.leg_offsets)
    assert np.abs(lengths - commanded * (1 + truth.gains)).max() < 1e-10


def test_combinations_the_poses_cannot_see_are_reported_by_name(platform):
    """One target and translations only: beyond the 12 gauge motions, a combination of base
    and platform anchors stays undetermined; the prior holds it and the fit names it."""
    poses = random_feasible_poses(platform, 40, seed=3)
    poses[:, 3:] = 0.0
    poses = poses[platform.is_feasible(poses)]
    device = PointsDevice(TARGETS[:1])
    _, readings, measured = _experiment(platform, device, poses=poses)
    fit = forward_identify(platform.geometry, device, readings, measured, NOISE)
    assert fit.gauge_dimension == 12 and fit.rank < len(fit.theta) - 12
    assert fit.weak and all(name in fit.names for w in fit.weak for name, _ in w.terms)
    assert "relative singular value" in str(fit.weak[0])
