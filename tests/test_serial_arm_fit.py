"""The serial arm's calibration fit (gough_pin.calibration.serial_arm_fit) on the UR5 of
example-robot-data, against independent computations: central finite differences of the
arm's readings (its exact Jacobian), a simulated truth, scipy's Levenberg-Marquardt
(MINPACK, finite-difference Jacobian) and the undamped Gauss-Newton the notebook used before
(copied here as the reference)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import least_squares

from gough_pin.calibration.serial_arm_fit import SerialArmFit, fit_serial_arm
from gough_pin.errors import IdentifiabilityError, MeasurementError
from gough_pin.measurement.serial_arm import ArmModel, base_columns, load_arm

TARGET_M = np.array([0.0, 0.05, 0.10])
TRACKER = pin.SE3(pin.exp3(np.array([0.1, -0.2, 2.5])), np.array([2.0, 0.5, -0.3])).homogeneous
SIGMA_M = 1e-5


@pytest.fixture(scope="module")
def ur5() -> tuple[ArmModel, np.ndarray]:
    """The UR5 and its base columns (QR over 200 random configurations: 27)."""
    arm = load_arm()
    candidates = arm.random_configurations(200, seed=2)
    columns, rank = base_columns(arm.jacobian(candidates, TARGET_M, TRACKER).reshape(
        -1, arm.n_unknowns))
    assert rank == 27
    return arm, columns


def _truth(arm: ArmModel, columns: np.ndarray, scale: float, seed: int) -> np.ndarray:
    """Errors of ``scale`` (m / rad) on the base columns only: the fit can recover them."""
    theta = np.zeros(arm.n_unknowns)
    theta[columns] = np.random.default_rng(seed).normal(0.0, scale, len(columns))
    return theta


def _undamped_gauss_newton(arm: ArmModel, q: np.ndarray, measured: np.ndarray,
                           columns: np.ndarray, iterations: int = 20) -> np.ndarray:
    """The notebook's former fit (measurement/serial_arm.py before this branch), verbatim:
    undamped, unweighted, the estimated arm's first-order Jacobian, least-squares steps."""
    theta = np.zeros(arm.n_unknowns)
    n = 6 * arm.n_joints
    for _ in range(iterations):
        residual = (measured - arm.measure(theta, q, TARGET_M, TRACKER)).reshape(-1)
        current = ArmModel(arm.perturbed(theta), arm.tool_frame_id)
        frame = (pin.SE3(TRACKER) * pin.exp6(theta[-6:])).homogeneous
        jac = current.jacobian(q, TARGET_M + theta[n:n + 3], frame).reshape(-1, arm.n_unknowns)
        step = np.linalg.lstsq(jac[:, columns], residual, rcond=None)[0]
        theta[columns] += step
        if np.abs(step).max() < 1e-13:
            break
    return theta


def _scipy_fit(arm: ArmModel, q: np.ndarray, measured: np.ndarray, columns: np.ndarray,
               noise_m: np.ndarray | float) -> np.ndarray:
    """MINPACK's LM on the whitened residuals, 3-point finite differences, tight tolerances."""
    def residual(x: np.ndarray) -> np.ndarray:
        theta = np.zeros(arm.n_unknowns)
        theta[columns] = x
        return ((measured - arm.measure(theta, q, TARGET_M, TRACKER)) / noise_m).ravel()

    solution = least_squares(residual, np.zeros(len(columns)), jac="3-point", method="lm",
                             xtol=1e-15, ftol=1e-15, gtol=1e-15)
    theta = np.zeros(arm.n_unknowns)
    theta[columns] = solution.x
    return theta


def test_the_exact_jacobian_matches_finite_differences_off_the_drawing(ur5) -> None:
    """At errors of 1 cm / 10 mrad, ``jacobian_at`` equals central differences of
    ``measure``; the estimated arm's plain analytic Jacobian (first order in the errors, what
    the undamped fit stepped with) does not."""
    arm, _ = ur5
    theta = np.random.default_rng(0).normal(0.0, 1e-2, arm.n_unknowns)
    q = arm.random_configurations(5, seed=1)
    numeric = np.zeros((len(q), 3, arm.n_unknowns))
    for c in range(arm.n_unknowns):
        e = np.zeros(arm.n_unknowns)
        e[c] = 1e-6
        numeric[:, :, c] = (arm.measure(theta + e, q, TARGET_M, TRACKER)
                            - arm.measure(theta - e, q, TARGET_M, TRACKER)) / 2e-6
    assert np.abs(arm.jacobian_at(theta, q, TARGET_M, TRACKER) - numeric).max() < 1e-8
    n = 6 * arm.n_joints
    first_order = ArmModel(arm.perturbed(theta), arm.tool_frame_id).jacobian(
        q, TARGET_M + theta[n:n + 3], (pin.SE3(TRACKER) * pin.exp6(theta[-6:])).homogeneous)
    assert np.abs(first_order - numeric).max() > 1e-4
    np.testing.assert_allclose(arm.jacobian_at(np.zeros(arm.n_unknowns), q, TARGET_M, TRACKER),
                               arm.jacobian(q, TARGET_M, TRACKER), rtol=0, atol=1e-15)


def test_noise_free_readings_give_back_the_truth(ur5) -> None:
    arm, columns = ur5
    truth = _truth(arm, columns, 1e-3, seed=7)
    q = arm.random_configurations(30, seed=3)
    fit = fit_serial_arm(arm, q, arm.measure(truth, q, TARGET_M, TRACKER), TARGET_M, TRACKER,
                         columns, SIGMA_M)
    assert isinstance(fit, SerialArmFit) and fit.degrees_of_freedom == 90 - 27
    assert np.abs(fit.theta - truth).max() < 1e-12
    assert fit.chi_square < 1e-12 and fit.iterations <= 6


@pytest.mark.parametrize("scale", [1e-3, 1e-4])
def test_equals_scipy_and_the_former_undamped_fit_with_noise(ur5, scale: float) -> None:
    """10 µm noise: the same minimiser as MINPACK and as the former undamped Gauss-Newton
    (measured differences 1e-12, errors of the fit 1e-4 / 4e-5), and the chi-square is the
    one of the whitened residuals."""
    arm, columns = ur5
    truth = _truth(arm, columns, scale, seed=8)
    q = arm.random_configurations(30, seed=3)
    rng = np.random.default_rng(9)
    measured = arm.measure(truth, q, TARGET_M, TRACKER) + rng.normal(0.0, SIGMA_M, (30, 3))
    fit = fit_serial_arm(arm, q, measured, TARGET_M, TRACKER, columns, SIGMA_M)
    np.testing.assert_allclose(fit.theta, _scipy_fit(arm, q, measured, columns, SIGMA_M),
                               rtol=0, atol=1e-10)
    np.testing.assert_allclose(fit.theta, _undamped_gauss_newton(arm, q, measured, columns),
                               rtol=0, atol=1e-10)
    residual = (measured - arm.measure(fit.theta, q, TARGET_M, TRACKER)) / SIGMA_M
    assert fit.chi_square == pytest.approx(np.sum(residual ** 2), rel=1e-12)


def test_per_coordinate_noise_weights_the_rows(ur5) -> None:
    """A tracker 30x noisier along x: the weighted minimiser equals MINPACK's on the same
    whitened residuals, and is not the unweighted one."""
    arm, columns = ur5
    truth = _truth(arm, columns, 1e-3, seed=10)
    q = arm.random_configurations(40, seed=11)
    noise = np.tile([30 * SIGMA_M, SIGMA_M, SIGMA_M], (40, 1))
    measured = arm.measure(truth, q, TARGET_M, TRACKER) + np.random.default_rng(12).normal(
        0.0, noise)
    fit = fit_serial_arm(arm, q, measured, TARGET_M, TRACKER, columns, noise)
    np.testing.assert_allclose(fit.theta, _scipy_fit(arm, q, measured, columns, noise),
                               rtol=0, atol=1e-10)
    unweighted = fit_serial_arm(arm, q, measured, TARGET_M, TRACKER, columns, SIGMA_M)
    assert np.abs(unweighted.theta - fit.theta).max() > 1e-6


def test_the_chi_square_follows_its_distribution(ur5) -> None:
    """Over 16 seeded trials (base-only truths, 10 µm noise) the mean chi-square per degree
    of freedom is 1 within 4.4 standard deviations of its mean (0.045)."""
    arm, columns = ur5
    q = arm.random_configurations(30, seed=13)
    rng = np.random.default_rng(14)
    ratios = []
    for trial in range(16):
        truth = _truth(arm, columns, 1e-3, seed=100 + trial)
        measured = arm.measure(truth, q, TARGET_M, TRACKER) + rng.normal(0.0, SIGMA_M, (30, 3))
        fit = fit_serial_arm(arm, q, measured, TARGET_M, TRACKER, columns, SIGMA_M)
        ratios.append(fit.chi_square / fit.degrees_of_freedom)
    assert abs(np.mean(ratios) - 1.0) < 0.2, ratios


def test_malformed_inputs_name_themselves(ur5) -> None:
    arm, columns = ur5
    q = arm.random_configurations(10, seed=1)
    measured = arm.measure(np.zeros(arm.n_unknowns), q, TARGET_M, TRACKER)
    with pytest.raises(MeasurementError, match="measured_m"):
        fit_serial_arm(arm, q, measured[:-1], TARGET_M, TRACKER, columns, SIGMA_M)
    with pytest.raises(MeasurementError, match="q:"):
        fit_serial_arm(arm, q[:, :3], measured, TARGET_M, TRACKER, columns, SIGMA_M)
    with pytest.raises(MeasurementError, match="noise_std_m"):
        fit_serial_arm(arm, q, measured, TARGET_M, TRACKER, columns, 0.0)
    with pytest.raises(MeasurementError, match="noise_std_m"):
        fit_serial_arm(arm, q, measured, TARGET_M, TRACKER, columns, np.ones(4))
    with pytest.raises(MeasurementError, match="columns"):
        fit_serial_arm(arm, q, measured, TARGET_M, TRACKER, [0, 0, 1], SIGMA_M)
    with pytest.raises(MeasurementError, match="columns"):
        fit_serial_arm(arm, q, measured, TARGET_M, TRACKER, [arm.n_unknowns], SIGMA_M)
    with pytest.raises(IdentifiabilityError, match="3 configurations give 9 readings"):
        fit_serial_arm(arm, q[:3], measured[:3], TARGET_M, TRACKER, columns, SIGMA_M)
    q = arm.random_configurations(30, seed=1)  # 90 readings: enough, but not for all 45
    measured = arm.measure(np.zeros(arm.n_unknowns), q, TARGET_M, TRACKER)
    with pytest.raises(IdentifiabilityError, match="do not identify the 45 columns"):
        fit_serial_arm(arm, q, measured, TARGET_M, TRACKER, np.arange(arm.n_unknowns), SIGMA_M)
