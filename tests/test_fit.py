"""Issue 16 item 3 in part: one damped Gauss-Newton fit (gough_pin/calibration/fit.py), the
device Monte Carlo batched through it, one Prior resolved once (gough_pin/measurement)."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hexapods import scaled, small_instrument, telescope
from instruments import scaled_ballbar
from scipy.optimize import least_squares

import gough_pin
from gough_pin.calibration.device_experiments import (
    device_monte_carlo,
    perturbed_truth,
    simulate_measurements,
)
from gough_pin.calibration.fit import damped_gauss_newton
from gough_pin.calibration.forward_identification import forward_identify, forward_identify_many
from gough_pin.errors import IdentifiabilityError, IdentificationError, MeasurementError
from gough_pin.kinematics.workspace_sampling import random_feasible_poses
from gough_pin.measurement.devices import PointsDevice, PoseDevice
from gough_pin.measurement.forward_model import ForwardModel, ParameterLayout
from gough_pin.measurement.gauge import align, gauge_basis, gauge_basis_many
from gough_pin.measurement.prior import (
    Prior,
    default_perturbation,
    default_prior_std,
    resolve_prior,
)
from gough_pin.measurement.simulation import NoiseModel

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from device_monte_carlo_loop import device_monte_carlo_loop  # noqa: E402

TARGETS = np.array([[0.25, 0.0, 0.03], [-0.12, 0.21, 0.03], [-0.12, -0.21, 0.03]])


def _devices(geometry):
    return (PointsDevice(TARGETS), PoseDevice(), scaled_ballbar(geometry))


# ------------------------------------------------------------------ the solver
def _linear_problem(rng: np.random.Generator, k: int, m: int = 30, n: int = 5):
    """``k`` whitened linear least-squares problems with prior rows: r = [A x - y; (x - x0)/s]."""
    a = rng.normal(size=(k, m, n))
    y = rng.normal(size=(k, m))
    x0 = rng.normal(size=(k, n))
    s = rng.uniform(0.5, 2.0, size=(k, n))

    def evaluate(x):
        r_data = np.einsum("kmn,kn->km", a, x) - y
        r_prior = (x - x0) / s
        cost = (r_data**2).sum(-1) + (r_prior**2).sum(-1)
        normal = a.swapaxes(1, 2) @ a + np.stack([np.diag(1 / si**2) for si in s])
        gradient = np.einsum("kmn,km->kn", a, r_data) + r_prior / s
        return cost, normal, gradient

    stacked = [np.vstack([a[i], np.diag(1 / s[i])]) for i in range(k)]
    rhs = [np.concatenate([y[i], x0[i] / s[i]]) for i in range(k)]
    closed = np.stack([np.linalg.lstsq(stacked[i], rhs[i], rcond=None)[0] for i in range(k)])
    return evaluate, np.zeros((k, n)), closed


def test_linear_least_squares_reaches_the_closed_form_solution():
    evaluate, x0, closed = _linear_problem(np.random.default_rng(0), 4)
    fit = damped_gauss_newton(evaluate, x0)
    assert fit.converged.all()
    assert fit.iterations <= 3  # one Gauss-Newton step solves a linear problem
    np.testing.assert_allclose(fit.x, closed, rtol=1e-10, atol=1e-12)


def _exponential_problem(rng: np.random.Generator, k: int):
    """``k`` nonlinear fits of y = p0 exp(p1 t) + p2 (far from the start: damping needed),
    residuals whitened by the noise std 0.05 (the solver's chi-square contract)."""
    t = np.linspace(0.0, 2.0, 25)
    truth = np.column_stack([rng.uniform(1, 3, k), rng.uniform(-2.0, -0.8, k),
                             rng.uniform(-1, 1, k)])
    y = truth[:, :1] * np.exp(truth[:, 1:2] * t) + truth[:, 2:] + rng.normal(0, 0.05, (k, 25))

    def residual(p, i):
        return (p[0] * np.exp(p[1] * t) + p[2] - y[i]) / 0.05

    def jacobian(p):
        e = np.exp(p[1] * t)
        return np.column_stack([e, p[0] * t * e, np.ones_like(t)]) / 0.05

    def evaluate(x):
        r = np.stack([residual(p, i) for i, p in enumerate(x)])
        j = np.stack([jacobian(p) for p in x])
        with np.errstate(over="ignore", invalid="ignore"):
            cost = (r**2).sum(-1)
        return cost, j.swapaxes(1, 2) @ j, np.einsum("kmn,km->kn", j, r)

    return evaluate, residual, jacobian, y


def test_nonlinear_fit_matches_scipy_least_squares():
    k = 5
    evaluate, residual, jacobian, _ = _exponential_problem(np.random.default_rng(1), k)
    start = np.tile([1.0, -0.3, 0.5], (k, 1))
    fit = damped_gauss_newton(evaluate, start)
    assert fit.converged.all()
    for i in range(k):
        reference = least_squares(residual, start[i], jac=lambda p, i=i: jacobian(p),
                                  args=(i,), method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15)
        assert reference.success
        # MINPACK stops on its damped step a little short of the stationary point on this
        # flat valley (1e-6 relative): undamped Gauss-Newton steps (QR) finish its job
        polished = reference.x
        for _ in range(10):
            polished = polished + np.linalg.lstsq(jacobian(polished), -residual(polished, i),
                                                  rcond=None)[0]
        # the stopping rule (decrement <= 1e-12 (1 + cost)) puts the estimate within
        # sqrt(1e-12 cost) ~ 1e-5 standard deviations of the minimum
        j = jacobian(polished)
        std = np.sqrt(np.diag(np.linalg.inv(j.T @ j)))
        assert np.all(np.abs(fit.x[i] - polished) <= 1e-5 * std)
        # scipy's cost is half the sum of squares; equal up to round-off
        assert fit.cost[i] <= 2 * reference.cost * (1 + 1e-12)


def test_a_batch_of_k_is_k_single_solves():
    k = 6
    evaluate, _, _, _ = _exponential_problem(np.random.default_rng(2), k)
    start = np.tile([1.0, -0.3, 0.5], (k, 1))
    batch = damped_gauss_newton(evaluate, start)
    for i in range(k):
        def single(x, i=i):
            full = np.tile(batch.x, (1, 1))
            full[i] = x[0]
            cost, normal, gradient = evaluate(full)
            return cost[i:i + 1], normal[i:i + 1], gradient[i:i + 1]

        alone = damped_gauss_newton(single, start[i:i + 1])
        np.testing.assert_allclose(alone.x[0], batch.x[i], rtol=1e-12, atol=1e-14)


def test_divergence_raises_the_identification_error_with_the_advice():
    evaluate, _, _, _ = _exponential_problem(np.random.default_rng(1), 3)
    start = np.tile([1.0, -0.3, 0.5], (3, 1))
    with pytest.raises(IdentificationError, match="did not converge in 2 iterations.*add poses"):
        damped_gauss_newton(evaluate, start, max_iterations=2, advice="add poses")
    counted = damped_gauss_newton(evaluate, start, max_iterations=2, raise_on_failure=False)
    assert not counted.converged.all()


def test_a_singular_normal_matrix_raises_or_takes_the_minimum_norm_step():
    a = np.array([[1.0, 1.0], [2.0, 2.0], [3.0, 3.0]])  # x0 + x1 seen, x0 - x1 not
    y = np.array([1.0, 2.0, 3.0])

    def evaluate(x):
        r = x @ a.T - y
        return (r**2).sum(-1), np.broadcast_to(a.T @ a, (len(x), 2, 2)), r @ a

    with pytest.raises(IdentifiabilityError, match="singular"):
        damped_gauss_newton(evaluate, np.zeros((1, 2)))
    fit = damped_gauss_newton(evaluate, np.zeros((1, 2)), rank_rcond=1e-12)
    np.testing.assert_allclose(fit.x[0], [0.5, 0.5], atol=1e-12)  # minimum norm


def test_a_step_whose_model_fails_is_rejected_not_raised():
    """A non-finite trial cost (forward kinematics that does not close) is a rejected step:
    r = x^3 - 1 from 0.1, whose first Gauss-Newton step leaps to 33, where the model fails."""
    tried = []

    def evaluate(x):
        tried.extend(x[:, 0])
        r = x[:, 0] ** 3 - 1.0
        j = 3.0 * x[:, 0] ** 2
        cost = np.where(x[:, 0] > 5.0, np.inf, r**2)
        return cost, (j * j)[:, None, None], (j * r)[:, None]

    fit = damped_gauss_newton(evaluate, np.array([[0.1]]))
    assert max(tried) > 5.0  # the failing step was tried ...
    assert fit.converged.all() and abs(fit.x[0, 0] - 1.0) < 1e-6  # ... and the fit went on


# ------------------------------------------------------------------ the forward fit
def test_forward_fit_of_many_experiments_equals_the_single_fits(platform):
    g = platform.geometry
    noise = NoiseModel(position_m=1e-5, reading_m=1e-5, distribution="gaussian")
    poses = random_feasible_poses(platform, 25, seed=4)
    commanded = platform.inverse_kinematics(poses)
    rng = np.random.default_rng(3)
    for device in _devices(g):
        # the experiment's records: a pose each, or a ballbar's pose x station
        index, labels = device.experiment_labels(len(poses))
        device = device.with_row_labels(labels)
        data = [simulate_measurements(perturbed_truth(g, device, 1e-3, rng), commanded[index],
                                      poses[index], noise, rng) for _ in range(3)]
        many = forward_identify_many(g, device, np.array([d[0] for d in data]),
                                     np.array([d[1] for d in data]), noise)
        assert many.converged.all()
        for k, (readings, measured) in enumerate(data):
            single = forward_identify(g, device, readings, measured, noise,
                                      platform_jacobian="closed-form")
            # the same robot: compare in one gauge (the single fit's)
            aligned = align(single.model, many.theta[k], single.theta)
            np.testing.assert_allclose(aligned, single.theta, rtol=1e-6, atol=1e-9)


def test_batched_device_monte_carlo_agrees_with_the_per_trial_loop(platform):
    g = platform.geometry
    poses = random_feasible_poses(platform, 25, seed=2)
    held = random_feasible_poses(platform, 6, seed=3)
    for device in _devices(g):
        batched = device_monte_carlo(g, device, poses, held, trials=4, seed=5)
        loop, estimates = device_monte_carlo_loop(g, device, poses, held, trials=4, seed=5)
        assert batched.failed_trials == loop.failed_trials == 0
        np.testing.assert_allclose(batched.before_m, loop.before_m, rtol=1e-12)
        # the batch stops at MONTE_CARLO_DECREMENT_TOLERANCE (each estimate within ~5e-4
        # posterior sigma of its minimum), the loop at the single fit's: 1e-4 of the mean error
        np.testing.assert_allclose(batched.after_m, loop.after_m, rtol=1e-4)
        # prediction errors of ~10 um, differences of predictions ~0.5 m from the device: the
        # same to 1e-9 m (1e-9 of the predicted coordinates)
        np.testing.assert_allclose(batched.holdout_m, loop.holdout_m, rtol=0, atol=1e-9)
        # the drawing's errors (mm) are scored in the fitted frame: 1e-6 of them
        np.testing.assert_allclose(batched.holdout_before_m, loop.holdout_before_m, rtol=1e-6)
        assert all(e is not None for e in estimates)


def test_batched_gauge_directions_equal_the_finite_differences(platform):
    """The analytic batched gauge basis (each instrument's ``*_unknown_motion``) against the
    central differences of its exact gauge motions, for every instrument, at iterates off the
    drawing and, for a device frame, also at a perturbation not folded to zero."""
    g = platform.geometry
    rng = np.random.default_rng(8)
    frame = pin.exp6(rng.normal(size=6)).homogeneous  # a tracker anywhere, turned anyhow
    for device in (PointsDevice(TARGETS, frame), PoseDevice(frame), scaled_ballbar(g, 3)):
        layout = ParameterLayout.for_device(device, gains=True)
        model = ForwardModel(g, device, layout, "closed-form")
        thetas = model.initial_vector() + 1e-3 * rng.normal(size=(3, layout.size))
        for frame_part in (0.0, 0.2):
            if device.has_frame:
                thetas[:, layout.frame_slice] = frame_part * rng.normal(size=(3, 6))
            many = gauge_basis_many(model, thetas)
            assert many.shape == (3, layout.size, 6 * (layout.device_frame + layout.targets))
            for theta, basis in zip(thetas, many):
                np.testing.assert_allclose(basis, gauge_basis(model, theta), rtol=0,
                                           atol=1e-8)


# ------------------------------------------------------------------ the prior
@pytest.mark.parametrize("build", [telescope, small_instrument, lambda: scaled(100.0)],
                         ids=["telescope", "small_instrument", "scaled_100"])
def test_default_prior_is_the_default_perturbation_spread(build):
    """issue 18: calibrate's default prior std is the std of simulate's default uniform
    perturbation, p / sqrt(3), on platforms from a 0.14 m instrument to 100x the bundled one."""
    geometry = build()
    assert geometry.parameter_std_m is None
    p = default_perturbation(geometry)
    std = default_prior_std(geometry)
    np.testing.assert_allclose(std, p / np.sqrt(3.0), rtol=1e-14)
    # the independent computation: the std of the uniform draw itself
    draws = np.random.default_rng(0).uniform(-p, p, 400_000)
    assert abs(draws.std() / std[0] - 1) < 5e-3
    prior = resolve_prior(geometry)  # the one default spec
    assert prior.source == "default"
    np.testing.assert_array_equal(prior.std_m, std)
    mc = resolve_prior(geometry, "perturbation")  # a Monte Carlo's prior, default spread
    np.testing.assert_allclose(mc.std_m, prior.std_m, rtol=1e-14)


def test_resolve_prior_takes_every_spelling_and_refuses_bad_ones():
    g = gough_pin.load_platform().geometry
    assert resolve_prior(g, None) == Prior(None, "none") and resolve_prior(g, None).is_none
    explicit = resolve_prior(g, 1e-3)
    assert explicit.source == "explicit" and explicit.std_m.shape == (42,)
    assert resolve_prior(g, explicit) is explicit
    np.testing.assert_allclose(resolve_prior(g, "perturbation", 3e-3).std_m, 3e-3 / np.sqrt(3))
    with pytest.raises(MeasurementError, match="finite and > 0"):
        resolve_prior(g, -1e-3)
    with pytest.raises(ValueError, match="prior spec"):
        resolve_prior(g, "drawing")


def _definitions(name: str) -> list[Path]:
    found = []
    for path in (ROOT / "gough_pin").rglob("*.py"):
        tree = ast.parse(path.read_text())
        if any(isinstance(node, ast.FunctionDef) and node.name == name
               for node in ast.walk(tree)):
            found.append(path.relative_to(ROOT))
    return found


def test_the_prior_is_resolved_in_one_place():
    for name in ("resolve_prior", "default_prior_std", "default_perturbation",
                 "check_perturbation"):
        assert _definitions(name) == [Path("gough_pin/measurement/prior.py")], name
    for name in ("row_variances", "posterior_covariances", "predicted_std", "pose_covariances",
                 "gls_covariance", "estimate_covariance"):
        assert _definitions(name) == [Path("gough_pin/measurement/covariance.py")], name
    # nothing else turns the spec strings into a prior
    for path in (ROOT / "gough_pin").rglob("*.py"):
        if path.name == "prior.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Compare) and any(
                    isinstance(c, ast.Constant) and c.value in ("perturbation", "geometry")
                    for c in node.comparators) and isinstance(node.left, ast.Name) and \
                    "prior" in node.left.id:
                pytest.fail(f"{path.relative_to(ROOT)}:{node.lineno} resolves a prior spec")


def test_design_takes_the_prior_and_covariances_from_measurement():
    moved = {"resolve_prior", "default_prior_std", "default_perturbation", "check_perturbation",
             "row_variances", "posterior_covariances", "predicted_std", "pose_covariances",
             "gls_covariance", "estimate_covariance", "PriorSpec"}
    for path in (ROOT / "gough_pin" / "design").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module.startswith(
                    "gough_pin.calibration"):
                wrong = moved & {a.name for a in node.names}
                assert not wrong, f"{path.relative_to(ROOT)}:{node.lineno} imports {wrong}"
            if isinstance(node, ast.ImportFrom) and node.module in (
                    "gough_pin.measurement.prior", "gough_pin.measurement.covariance"):
                assert {a.name for a in node.names} <= moved | {"Prior", "DEFAULT_PRIOR_SPEC"}
