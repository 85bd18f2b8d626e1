r"""Forward-method identification: Levenberg-Marquardt on all unknowns through the closed chain.

Minimises the noise-weighted misfit of the device measurements plus the prior of the drawing,

.. math::  \Phi(\theta) = \sum_j \lVert W_j (y_j - \hat y(\theta, L_j)) \rVert^2
           + \lVert (\theta - \theta_0) / \sigma \rVert^2_{\text{finite } \sigma},

with :math:`W_j^T W_j = \Sigma_j^{-1}`, :math:`\Sigma_j = \sigma_y^2 I + \sigma_L^2 (dy/dL)
(dy/dL)^T` (reading noise reaches the measurement through the chain).  The per-leg decoupling
of the inverse method does not hold: every measured point depends on all 42 parameters.
The solver is the package's one damped Gauss-Newton
(:func:`gough_pin.calibration.fit.damped_gauss_newton`), on a batch of independent
experiments at once (:class:`ForwardBatch`; one fit is the batch of one, a Monte Carlo all
its trials).  Steps are taken in the gauge-free directions (:mod:`gough_pin.measurement.gauge`);
a device frame has no prior (it is registered to the data first, by Kabsch, and its
perturbation is folded back into it after every step, so the Jacobian is exact at each
iterate); every instrument enters through the protocol of
:mod:`gough_pin.measurement.devices` (its own base-side and platform-side unknowns, rows and
per-row settings such as a ballbar's stations).  The result carries the linearised posterior
covariance and an identifiability analysis by SVD of the scaled, whitened Jacobian: the gauge
dimension and the other combinations the data cannot fix.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field, replace

import numpy as np

from gough_pin.calibration.fit import DECREMENT_TOLERANCE, damped_gauss_newton
from gough_pin.calibration.fit_checks import LinearizedFit
from gough_pin.errors import GeometryError, IdentifiabilityError, MeasurementError
from gough_pin.kinematics import closed_form
from gough_pin.kinematics.geometry import Geometry
from gough_pin.measurement.devices import Device, rows_many
from gough_pin.measurement.forward_model import FK_TOLERANCE, ForwardModel, ParameterLayout
from gough_pin.measurement.forward_weights import measurement_whitening, prior_for, step_scale
from gough_pin.measurement.gauge import free_directions, free_directions_many, gauge_basis
from gough_pin.measurement.prior import DEFAULT_PRIOR_SPEC, PriorSpec, resolve_prior
from gough_pin.measurement.simulation import NoiseModel
from gough_pin.pose import FloatArray

#: Relative singular value below which a combination counts as unidentified.
UNIDENTIFIED_RCOND = 1e-8
#: Records (poses x problems) per block of the batched normal equations: one block's
#: temporaries stay in the CPU cache (40 trials x 30 poses of 3 targets in blocks of 10 trials:
#: 27 % faster than in one block; benchmarks/bench_devices.py --monte-carlo).
BLOCK_RECORDS = 300
#: What a forward fit that does not converge tells the user to do.
DIVERGENCE_ADVICE = ("these poses leave some combinations nearly undetermined and the fit "
                     "wanders along them; keep the drawing's prior (the default), add poses "
                     "with varied orientations, or plan them (gough-pin plan --device ...)")


@dataclass(frozen=True)
class WeakCombination:
    """A parameter combination the data do not determine: its singular value relative to the
    best-determined one, and its largest coefficients by name."""

    relative_singular_value: float
    terms: tuple[tuple[str, float], ...]

    def __str__(self) -> str:
        text = " ".join(f"{c:+.2f} {name}" for name, c in self.terms)
        return f"{text} (relative singular value {self.relative_singular_value:.1e})"


@dataclass(frozen=True)
class ForwardCalibration:
    """A forward-method fit: the calibrated geometry, device (frame, targets) and encoder
    gains; :math:`\\theta` relative to the nominal model; the posterior covariance
    (gauge-fixed); residual statistics; the identifiability analysis."""

    geometry: Geometry
    device: Device
    gains: FloatArray
    theta: FloatArray
    names: tuple[str, ...]
    covariance: FloatArray
    #: RMS of the raw residuals (m; the position rows of a pose device).
    residual_rms: float
    #: Whitened misfit per degree of freedom: about 1 when the noise model holds.
    chi2_per_dof: float
    dof: int
    iterations: int
    gauge_dimension: int
    rank: int
    weak: tuple[WeakCombination, ...]
    model: ForwardModel = field(repr=False)
    #: The whitened linear problem at the solution, every pose a group (its device rows),
    #: for :mod:`gough_pin.calibration.fit_checks`.
    linearized: LinearizedFit | None = field(default=None, repr=False)

    @property
    def std(self) -> FloatArray:
        return np.sqrt(np.clip(np.diag(self.covariance), 0.0, None))

    def predict(self, readings: FloatArray, guess: FloatArray | None = None,
                labels: object = None) -> FloatArray:
        """What the device would measure ``(n, m)`` at encoder ``readings (n, 6)`` with the
        calibrated robot, frame, targets and gains (how a held-out check or a controller uses
        the calibration); ``labels``: the rows' per-row settings (a ballbar's stations;
        default the fit's own, for an instrument that has them)."""
        readings = np.atleast_2d(np.asarray(readings, dtype=float))
        if guess is None:
            guess = np.tile(self.geometry.home_pose, (len(readings), 1))
        model = self.model
        if labels is not None:
            model = replace(model, device=model.device.with_row_labels(labels))
        return model.predict(self.theta, readings, guess)[0]

    def __repr__(self) -> str:
        return (f"ForwardCalibration({len(self.theta)} unknowns, gauge {self.gauge_dimension}, "
                f"rank {self.rank}, residual rms {self.residual_rms:.3g}, chi2/dof "
                f"{self.chi2_per_dof:.3g}, {self.iterations} iterations)")


def _whitened(model: ForwardModel, theta: FloatArray, measured: FloatArray,
              readings: FloatArray, guess: FloatArray, noise: NoiseModel
              ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Whitened residuals ``(n m)``, Jacobian ``(n m, p)`` (of the prediction), poses and
    the per-pose whitening ``(n, m, m)``."""
    predicted, poses = model.predict(theta, readings, guess)
    jac, reading_jac = model.jacobian(theta, readings, poses)
    residual = model.residuals(measured, predicted)
    inverse_chol = measurement_whitening(model, reading_jac, noise)
    r = np.einsum("nij,nj->ni", inverse_chol, residual).reshape(-1)
    a = np.einsum("nij,njp->nip", inverse_chol, jac).reshape(-1, jac.shape[2])
    return r, a, poses, inverse_chol


def _register_frame(model: ForwardModel, measured: FloatArray, readings: FloatArray,
                    guess: FloatArray, poses: FloatArray | None = None) -> ForwardModel:
    """The model with its device frame registered to the data (nominal geometry and
    targets), when that frame is unknown; ``poses``: the drawing's forward kinematics at
    ``readings`` when already solved."""
    if not model.layout.device_frame:
        return model
    if poses is None:
        poses = model.poses(model.initial_vector(), readings, guess)
    return ForwardModel(model.nominal, model.device.registered(poses, measured), model.layout,
                        model.platform_jacobian)


class ForwardBatch:
    """``T`` independent forward-method problems (the same nominal, device and unknowns; each
    its own registered device frame, readings and measurements) as the
    :func:`~gough_pin.calibration.fit.damped_gauss_newton` callbacks.

    The iterate ``x (T, p)`` holds each problem's :math:`\\theta` with its instrument's
    base-side unknowns relative to that problem's registered device (a frame perturbation; a
    ballbar's table balls, absolute); :meth:`evaluate` folds them into the device first (so the
    Jacobian is exact), and steps in the gauge-free scaled directions :math:`S N`
    (:mod:`~gough_pin.measurement.gauge`, analytic through each instrument's
    ``*_unknown_motion``); :meth:`retract` takes the base-side step in the folded device (a
    frame step composed on the right) and expresses it relative to the registered one again.
    Forward kinematics runs for all problems at once; a problem whose forward kinematics does
    not close gets an infinite cost (a rejected step)."""

    def __init__(self, models: list[ForwardModel], readings: FloatArray, measured: FloatArray,
                 guess: FloatArray, noise: NoiseModel, prior_rows: FloatArray,
                 prior_mean: FloatArray, scale: FloatArray, pose_weights: FloatArray,
                 check_geometry: bool = False) -> None:
        self.models = models
        #: reject an iterate whose geometry is not a valid platform (home pose infeasible) as
        #: a step that does not close (one user fit: a wrong-units run must end in the poor-fit
        #: diagnosis, not a geometry error; a Monte Carlo of feasible rigs skips this check,
        #: about 1 ms per problem and iteration)
        self.check_geometry = check_geometry
        self.readings = readings  # (T, n, 6)
        self.measured = measured  # (T, n, m)
        self.guess = guess  # (T, n, 6)
        self.noise = noise
        self.prior_rows = prior_rows
        self.prior_mean = prior_mean
        self.scale = scale
        self.pose_weights = pose_weights  # (T, n): each pose's rows weigh w Sigma^-1
        self.length_scale_m = models[0].nominal.length_scale_m

    def folded(self, x: FloatArray) -> tuple[FloatArray, list[ForwardModel]]:
        """Each problem's iterate with its base-side perturbation folded into its device (the
        last answer is kept: :meth:`evaluate` and :meth:`retract` fold the same iterate)."""
        cached = getattr(self, "_folded_cache", None)
        if cached is not None and cached[0].shape == x.shape and np.array_equal(cached[0], x):
            return cached[1].copy(), cached[2]
        thetas, models = [], []
        for theta, model in zip(x, self.models):
            theta, model = _fold_frame(theta, model)
            thetas.append(theta)
            models.append(model)
        result = np.array(thetas)
        self._folded_cache = (np.array(x, copy=True), result, models)
        return result.copy(), models

    def bases(self, thetas: FloatArray, models: list[ForwardModel]) -> FloatArray:
        """The scaled gauge-free directions ``(T, p, f)`` (the last answer is kept:
        :meth:`evaluate` and :meth:`retract` use the same iterate's)."""
        cached = getattr(self, "_bases_cache", None)
        if cached is not None and np.array_equal(cached[0], thetas):
            return cached[1]
        # analytic and batched: the iterates are folded (frame perturbation zero)
        basis = free_directions_many(models[0], thetas, self.scale) * \
            self.scale[None, :, None]
        self._bases_cache = (thetas.copy(), basis)
        return basis

    def poses(self, thetas: FloatArray, models: list[ForwardModel]
              ) -> tuple[FloatArray, np.ndarray]:
        """Forward kinematics ``(T, n, 6)`` of every problem, and which closed."""
        layout = models[0].layout
        gains = thetas[:, layout.gain_slice] if layout.gains else np.zeros((len(thetas), 6))
        # Newton from the last evaluated iterate's poses (a step away), else the guess
        start = getattr(self, "_last_poses", None)
        start = self.guess if start is None else start
        poses, residual = closed_form.forward_kinematics_many(
            thetas[:, layout.geometry], self.readings * (1.0 + gains)[:, None, :], start,
            self.length_scale_m)
        closed = np.all(residual <= FK_TOLERANCE * self.length_scale_m, axis=1)
        self._last_poses = np.where(closed[:, None, None], poses, self.guess)
        return poses, closed

    def normal_equations(self, thetas: FloatArray, models: list[ForwardModel],
                         poses: FloatArray, closed: np.ndarray
                         ) -> tuple[FloatArray, FloatArray, FloatArray]:
        r"""The data's cost ``(T,)``, normal matrix :math:`A^T A` ``(T, p, p)`` and
        :math:`A^T r` ``(T, p)`` in :math:`\theta` of every problem (zero for one whose forward
        kinematics did not close), batched over problems and poses.

        Per pose, with the whitening :math:`W = L^{-1}` of :math:`\Sigma =
        \mathrm{diag}(\sigma_y^2) + \sigma_L^2 (dy/dL)(dy/dL)^T`
        (:func:`measurement_whitening`), the whitened Jacobian of the
        prediction is :math:`A = [B C \mid W O]`: :math:`B = -W V J_X` ``(m, 6)`` (the device's
        view :math:`V` of the platform twist, :math:`J_X = J_{inv}^{-1}`), :math:`C =
        \partial h/\partial\theta` whose row :math:`i` has only leg :math:`i`'s 7 (8 with
        a gain) nonzeros :math:`c_i` (:meth:`ForwardModel.closure_leg_rows_many`), :math:`O`
        the device's own columns.  So the geometric block is
        :math:`\sum_n c_{ni}^T (B^T B)_{ij} c_{nj}` leg pair by leg pair, never a dense
        :math:`m \times p` product (and no threaded BLAS on these small matrices); and every
        product is :math:`X^T W^T W Y = X^T (w \Sigma^{-1}) Y` (``w``: the pose's weight), so
        :math:`W` itself is never formed.  The
        device's rows come from :func:`~gough_pin.measurement.devices.rows_many` (each problem
        its own fitted instrument, all at once where the instrument is vectorised)."""
        trials, n = poses.shape[:2]
        block = max(1, BLOCK_RECORDS // max(n, 1))
        parts = [self._normal_equations(thetas[s], models[s], poses[s], closed[s], s)
                 for s in (slice(k, k + block) for k in range(0, trials, block))]
        cost, normal, gradient = (np.concatenate(part) for part in zip(*parts))
        return cost, normal, gradient

    def _normal_equations(self, thetas: FloatArray, models: list[ForwardModel],
                          poses: FloatArray, closed: np.ndarray, problems: slice
                          ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """:meth:`normal_equations` of the problems ``problems`` (a block)."""
        trials, n = poses.shape[:2]
        model = models[0]
        layout = model.layout
        poses = np.where(closed[:, None, None], poses, self.guess[problems])  # finite placeholders
        leg_jacobians = closed_form.leg_jacobians_many(poses, thetas[:, layout.geometry])
        inverse = leg_jacobians[0]
        legs, leg_index = model.closure_leg_rows_many(thetas, poses, self.readings[problems],
                                                     leg_jacobians)
        m = model.rows
        own_index = np.arange(layout.gain_slice.stop, layout.size)
        devices = [problem.device_at(theta) for problem, theta in zip(models, thetas)]
        predicted, views, own = rows_many(devices, poses, base=layout.device_frame,
                                          platform=layout.targets)
        if own is None:
            own = np.empty((trials, n, m, 0))
        residual = model.residuals(self.measured[problems].reshape(-1, m),
                                   predicted.reshape(-1, m)).reshape(trials, n, m)
        # V J_X = V J_inv^{-1} (leg rates -> device rows) by stacked solves
        view_twist = np.linalg.solve(inverse.swapaxes(2, 3), views.swapaxes(2, 3)).swapaxes(
            2, 3)  # (T, n, m, 6)
        gains = thetas[:, layout.gain_slice] if layout.gains else np.zeros((trials, 6))
        reading_jac = view_twist * (1.0 + gains)[:, None, None, :]
        variances = self.noise.variances()
        base = np.where(np.array(model.device.row_units) == "rad", variances[3], variances[0])
        covariance = variances[6] * (reading_jac @ reading_jac.swapaxes(2, 3)) + np.diag(base)
        # the products below need only the weighted precision w Sigma^-1 = W^T W, never W
        precision = np.linalg.inv(covariance) * np.where(
            closed[:, None], self.pose_weights[problems], 0.0)[..., None, None]  # (T, n, m, m)
        view_precision = view_twist.swapaxes(2, 3) @ precision  # (V J_X)^T W^T W (T, n, 6, m)
        own_precision = own.swapaxes(2, 3) @ precision  # O^T W^T W (T, n, q, m)
        chain_chain = view_precision @ view_twist  # B^T B (T, n, 6, 6)
        legs_by_leg = legs.transpose(0, 2, 3, 1)  # (T, i, a, n): sums over poses as matmuls
        # leg pair (i, j): sum_n c_ni^T (B^T B)_nij c_nj, as (k x n) @ (n x 6k) products
        scaled = chain_chain[..., None] * legs[:, :, None, :, :]  # (T, n, i, j, b)
        width = legs.shape[3]
        leg_pairs = legs_by_leg @ scaled.transpose(0, 2, 1, 3, 4).reshape(
            trials, 6, n, 6 * width)  # (T, i, a, j b)
        cross = legs_by_leg @ -(view_precision @ own).swapaxes(1, 2)  # B^T W O (T, i, a, q)
        leg_gradient = (legs_by_leg @ -(view_precision @ residual[..., None]).swapaxes(
            1, 2))[..., 0]  # (T, i, a)
        k = leg_index.size
        flat = leg_index.reshape(-1)
        normal = np.zeros((trials, layout.size, layout.size))
        normal[:, flat[:, None], flat[None, :]] = leg_pairs.reshape(trials, k, k)
        if len(own_index):
            cross = cross.reshape(trials, k, -1)
            normal[:, flat[:, None], own_index[None, :]] = cross
            normal[:, own_index[:, None], flat[None, :]] = cross.swapaxes(1, 2)
            q = len(own_index)  # O^T W^T W O summed over poses: one (q x n m) @ (n m x q)
            normal[:, own_index[:, None], own_index[None, :]] = own_precision.transpose(
                0, 2, 1, 3).reshape(trials, q, n * m) @ own.reshape(trials, n * m, q)
        gradient = np.zeros((trials, layout.size))
        gradient[:, flat] = leg_gradient.reshape(trials, k)
        if len(own_index):
            gradient[:, own_index] = (own_precision.transpose(0, 2, 1, 3).reshape(
                trials, -1, n * m) @ residual.reshape(trials, n * m, 1))[..., 0]
        cost = (residual[..., None, :] @ precision @ residual[..., None])[..., 0, 0].sum(1)
        return cost, normal, gradient

    def evaluate_rows(self, x: FloatArray, rows: np.ndarray
                      ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """:meth:`evaluate` of the problems ``rows`` only, at ``x (len(rows), p)`` (the
        damped Gauss-Newton's ``evaluate_rows``: the converged problems cost nothing)."""
        sub = copy.copy(self)
        sub.models = [self.models[r] for r in rows]
        sub.readings, sub.measured = self.readings[rows], self.measured[rows]
        sub.guess, sub.pose_weights = self.guess[rows], self.pose_weights[rows]
        last = getattr(self, "_last_poses", None)
        sub._last_poses = None if last is None else last[rows]
        sub._folded_cache = sub._bases_cache = None
        result = sub.evaluate(x)
        if last is not None:  # where these problems' forward kinematics start next time
            last[rows] = sub._last_poses
        return result

    def evaluate(self, x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        thetas, models = self.folded(x)
        poses, closed = self.poses(thetas, models)
        if self.check_geometry:
            from gough_pin.kinematics.feasibility import feasible_mask

            for t, model in enumerate(models):
                try:  # a valid geometry whose home pose is feasible (what a Platform needs)
                    geometry = model.geometry_at(thetas[t])
                    ok = bool(feasible_mask(geometry, geometry.home_pose[None])[0])
                except GeometryError:  # an iterate off the valid geometries
                    ok = False
                closed[t] = closed[t] and ok
        basis = self.bases(thetas, models)  # (T, p, f)
        data_cost, normal_p, gradient_p = self.normal_equations(thetas, models, poses, closed)
        # residual = y - yhat, the reduced Jacobian -A S N: normal N^T S A^T A S N, half
        # gradient -N^T S A^T r; the prior rows add their own
        basis_t = basis.swapaxes(1, 2)
        prior_r = self.prior_rows * (thetas - self.prior_mean)
        prior_reduced = self.prior_rows[None, :, None] * basis
        normal = basis_t @ normal_p @ basis + prior_reduced.swapaxes(1, 2) @ prior_reduced
        gradient = -(basis_t @ gradient_p[..., None])[..., 0] + np.einsum(
            "tpf,tp->tf", prior_reduced, prior_r)
        cost = np.where(closed, data_cost + (prior_r * prior_r).sum(1), np.inf)
        return cost, normal, gradient

    def retract(self, x: FloatArray, step: FloatArray) -> FloatArray:
        thetas, models = self.folded(x)
        moved = thetas + np.einsum("tpf,tf->tp", self.bases(thetas, models), step)
        layout = self.models[0].layout
        if layout.device_frame:  # the base-side step taken from the folded device (a frame
            # step composed on the right), expressed relative to the registered device
            for t, (model, registered) in enumerate(zip(models, self.models)):
                moved[t, layout.frame_slice] = model.device_at(moved[t]).base_unknowns(
                    reference=registered.device)
        return moved


def forward_identify(nominal: Geometry, device: Device, readings: FloatArray,
                     measured: FloatArray, noise: NoiseModel | None = None,
                     device_frame_unknown: bool = True, targets_unknown: bool = True,
                     encoder_gains: bool = False,
                     prior_std_m: PriorSpec = DEFAULT_PRIOR_SPEC,
                     target_std_m: float | None = None, platform_jacobian: str = "pinocchio",
                     max_iterations: int = 100, pose_weights: FloatArray | None = None
                     ) -> ForwardCalibration:
    """Identify geometry, device frame, targets (and gains) from measured ``readings (n, 6)``
    and device rows ``measured (n, m)`` (module docstring).

    ``prior_std_m``: ``"geometry"`` (the drawing's ``parameter_std_m``, else 0.42 % of the leg
    length), an array of 42 stds, or ``None`` (unregularized); ``target_std_m``: the targets'
    fixture tolerance (default: the geometry prior's mean).  ``pose_weights (n,)`` in [0, 1]
    weigh each pose's rows (0: left out, as an outlier or a held-out pose; default 1)."""
    readings = np.asarray(readings, dtype=float)
    measured = np.asarray(measured, dtype=float)
    if readings.ndim != 2 or readings.shape[1] != 6:
        raise MeasurementError(f"readings must be (n, 6) (m), got {readings.shape}")
    if measured.shape != (len(readings), device.rows):
        raise MeasurementError(f"measurements must be (n, {device.rows}) for this device "
                               f"({', '.join(device.columns)}), got {measured.shape}")
    for name, array in (("readings", readings), ("measurements", measured)):
        bad = np.argwhere(~np.isfinite(array))
        if bad.size:
            raise MeasurementError(f"{name} row {bad[0][0]} column {bad[0][1] + 1} is not "
                                   f"finite")
    noise = NoiseModel() if noise is None else noise
    model, prior_geometry, target_std_m = _setup(
        nominal, device, encoder_gains, device_frame_unknown, targets_unknown,
        platform_jacobian, prior_std_m, target_std_m)
    layout = model.layout
    guess = np.tile(nominal.home_pose, (len(readings), 1))
    guess = model.poses(model.initial_vector(), readings, guess)  # nominal FK as the guess
    model = _register_frame(model, measured, readings, guess)
    prior_std = prior_for(model, prior_geometry, target_std_m)
    scale = step_scale(model, prior_std)
    prior_mean = model.initial_vector()
    has_prior = np.isfinite(prior_std)
    weights = np.ones(len(readings)) if pose_weights is None else np.asarray(pose_weights,
                                                                              dtype=float)
    if weights.shape != (len(readings),) or np.any(weights < 0) or np.any(weights > 1):
        raise MeasurementError(f"pose weights must be {len(readings)} numbers in [0, 1]")
    row_weights = np.sqrt(np.repeat(weights, device.rows))  # of the whitened rows
    n_data = int(np.count_nonzero(weights)) * device.rows
    free_count = layout.size - gauge_basis(model, prior_mean).shape[1]
    if n_data + int(has_prior.sum()) < free_count:
        raise IdentifiabilityError(
            f"{len(readings)} poses give {n_data} measurements for {free_count} gauge-free "
            "unknowns: measure more poses (or calibrate with a prior)")

    prior_rows = np.where(has_prior, 1.0 / np.where(has_prior, prior_std, 1.0), 0.0)
    problem = ForwardBatch([model], readings[None], measured[None], guess[None], noise,
                           prior_rows, prior_mean, scale, weights[None], check_geometry=True)
    solution = damped_gauss_newton(problem.evaluate, prior_mean[None], max_iterations,
                                   retract=problem.retract,
                                   rank_rcond=_rank_rcond(prior_geometry),
                                   advice=DIVERGENCE_ADVICE)
    iterations = solution.iterations
    theta, model = _fold_frame(solution.x[0], model)
    poses = model.poses(theta, readings, guess)
    r, a, _, _ = _whitened(model, theta, measured, readings, poses, noise)
    r, a = r * row_weights, a * row_weights[:, None]
    predicted, _ = model.predict(theta, readings, poses)
    raw = model.residuals(measured, predicted)[weights > 0]
    raw = raw[:, np.array(device.row_units) == "m"]  # the length rows only: rms in metres
    r_all, a_all, _, whitening = _whitened(model, theta, measured, readings, poses, noise)
    fit = _result(model, theta, r, a, prior_rows, scale, iterations, device, n_data,
                  float(np.sqrt(np.mean(raw**2))))
    return replace(fit, linearized=_linearized(model, theta, r_all, a_all, whitening,
                                               prior_rows * (theta - prior_mean), prior_rows,
                                               scale, len(readings)))


def _linearized(model: ForwardModel, theta: FloatArray, r: FloatArray, a: FloatArray,
                whitening: FloatArray, prior_r: FloatArray, prior_rows: FloatArray,
                scale: FloatArray, n_poses: int) -> LinearizedFit:
    """The fit as the whitened linear problem of :mod:`~gough_pin.calibration.fit_checks`:
    the free (scaled) directions, and the gauge directions too, which the data cannot see but
    the prior pins (the full MAP picks, along each gauge orbit, the point nearest the drawing
    in the prior's metric: the prior residual is taken there, and the gauge counts among the
    unknowns the prior determines)."""
    basis = free_directions(model, theta, scale) * scale[:, None]
    gauge = gauge_basis(model, theta)
    has_prior = prior_rows > 0
    prior_gauge = (prior_rows[:, None] * gauge)[has_prior]
    norms = np.linalg.norm(prior_gauge, axis=0)
    seen = norms > 0
    gauge, prior_gauge = gauge[:, seen] / norms[seen], prior_gauge[:, seen] / norms[seen]
    prior_residual = prior_r[has_prior]
    if prior_gauge.shape[1]:  # the prior residual at its minimum along the gauge orbit
        prior_residual = prior_residual - prior_gauge @ np.linalg.lstsq(
            prior_gauge, prior_residual, rcond=None)[0]
    columns = np.concatenate([basis, gauge], axis=1)
    rows = whitening.shape[1]
    names = model.layout.names()
    return LinearizedFit(
        residual=r.reshape(n_poses, rows), jacobian=(-a @ columns).reshape(n_poses, rows, -1),
        prior_residual=prior_residual,
        prior_jacobian=np.concatenate([(prior_rows[:, None] * basis)[has_prior], prior_gauge],
                                      axis=1),
        prior_names=tuple(n for n, h in zip(names, has_prior) if h),
        row_to_white=whitening,
        row_unit="m" if set(model.device.row_units) == {"m"} else "m or rad")


def _fold_frame(theta: FloatArray, model: ForwardModel) -> tuple[FloatArray, ForwardModel]:
    """Fold the device-frame perturbation into the model's frame (delta back to zero)."""
    layout = model.layout
    if not layout.device_frame:
        return theta, model
    device, folded = model.device.fold_base_unknowns(theta[layout.frame_slice])
    theta = theta.copy()
    theta[layout.frame_slice] = folded
    refreshed = ForwardModel(model.nominal, device, layout, model.platform_jacobian)
    return theta, refreshed


def _result(model: ForwardModel, theta: FloatArray, r: FloatArray, a: FloatArray,
            prior_rows: FloatArray, scale: FloatArray, iterations: int,
            nominal_device: Device, n_data: int, residual_rms: float) -> ForwardCalibration:
    basis = free_directions(model, theta, scale)
    scaled = -a @ (basis * scale[:, None])
    normal = scaled.T @ scaled + ((prior_rows[:, None] * scale[:, None]) * basis).T @ (
        (prior_rows[:, None] * scale[:, None]) * basis)
    covariance_z = np.linalg.pinv(normal)
    covariance = (basis * scale[:, None]) @ covariance_z @ (basis * scale[:, None]).T
    singular, vectors = np.linalg.svd(scaled, full_matrices=False)[1:]
    rank = int(np.sum(singular > UNIDENTIFIED_RCOND * singular[0]))
    names = model.layout.names()
    weak = []
    for k in range(rank, len(singular)):
        direction = (basis @ vectors[k]) * 1.0
        order = np.argsort(-np.abs(direction))[:3]
        weak.append(WeakCombination(float(singular[k] / singular[0]),
                                    tuple((names[i], float(direction[i])) for i in order)))
    gauge = model.layout.size - basis.shape[1]
    dof = max(n_data - (model.layout.size - gauge), 1)
    device = model.device_at(theta)
    relative = theta.copy()
    if model.layout.device_frame:  # theta's frame part relative to the nominal device frame
        relative[model.layout.frame_slice] = device.base_unknowns(reference=nominal_device)
    return ForwardCalibration(
        geometry=model.geometry_at(theta), device=device, gains=model.gains(theta).copy(),
        theta=relative, names=tuple(names), covariance=covariance,
        residual_rms=residual_rms, chi2_per_dof=float(r @ r / dof), dof=dof,
        iterations=iterations, gauge_dimension=gauge, rank=rank, weak=tuple(weak),
        model=ForwardModel(model.nominal, nominal_device, model.layout, model.platform_jacobian))


@dataclass(frozen=True)
class ForwardEstimates:
    """The forward-method estimates of ``T`` independent experiments fitted together
    (:func:`forward_identify_many`; what a Monte Carlo needs, without the per-fit analysis of
    :class:`ForwardCalibration`).

    ``theta (T, p)``: each estimate with its frame relative to the nominal device (as
    :attr:`ForwardCalibration.theta`); ``models``: per trial, the model whose device is the
    fitted one (frame folded in), at ``theta_folded (T, p)``; ``converged (T,)``."""

    model: ForwardModel
    theta: FloatArray
    theta_folded: FloatArray
    models: tuple[ForwardModel, ...]
    converged: np.ndarray
    iterations: int

    def predict(self, trial: int, readings: FloatArray, guess: FloatArray,
                labels: object = None) -> FloatArray:
        """What trial ``trial``'s calibration predicts the device measures at ``readings``;
        ``labels``: the rows' per-row settings (a ballbar's stations; default the fit's own,
        as :meth:`ForwardCalibration.predict`)."""
        model = self.models[trial]
        if labels is not None:
            model = replace(model, device=model.device.with_row_labels(labels))
        return model.predict(self.theta_folded[trial], readings, guess)[0]


def forward_identify_many(nominal: Geometry, device: Device, readings: FloatArray,
                          measured: FloatArray, noise: NoiseModel,
                          device_frame_unknown: bool = True, targets_unknown: bool = True,
                          encoder_gains: bool = False,
                          prior_std_m: PriorSpec = DEFAULT_PRIOR_SPEC,
                          target_std_m: float | None = None,
                          platform_jacobian: str = "closed-form", max_iterations: int = 100,
                          near: FloatArray | None = None,
                          decrement_tolerance: float = DECREMENT_TOLERANCE) -> ForwardEstimates:
    """:func:`forward_identify` of ``T`` experiments at once: readings ``(T, n, 6)`` and
    device rows ``(T, n, m)`` (the same poses commanded, each experiment its own rig, so its
    own registered device frame), through one batched damped Gauss-Newton.  Experiments that
    do not converge are flagged in ``converged``, not raised.  ``near (n, 6)``: the poses the
    readings were commanded at, where the drawing's forward kinematics starts (default: the
    home pose); ``decrement_tolerance``: the fit's stopping rule
    (:func:`~gough_pin.calibration.fit.damped_gauss_newton`)."""
    readings = np.asarray(readings, dtype=float)
    measured = np.asarray(measured, dtype=float)
    trials, n = readings.shape[:2]
    model, prior_geometry, target_std_m = _setup(
        nominal, device, encoder_gains, device_frame_unknown, targets_unknown,
        platform_jacobian, prior_std_m, target_std_m)
    layout = model.layout
    start = model.initial_vector()
    near = np.tile(nominal.home_pose, (n, 1)) if near is None else np.asarray(near, float)
    guess, residual = closed_form.forward_kinematics_many(
        np.tile(start[layout.geometry], (trials, 1)), readings, near, nominal.length_scale_m)
    closed = np.all(residual <= FK_TOLERANCE * nominal.length_scale_m, axis=1)
    models = []
    for t in range(trials):  # the drawing's poses are the ones just solved for every trial
        models.append(_register_frame(model, measured[t], readings[t], guess[t],
                                      poses=guess[t] if closed[t] else None))
    prior_std = prior_for(model, prior_geometry, target_std_m)
    scale = step_scale(model, prior_std)
    has_prior = np.isfinite(prior_std)
    prior_rows = np.where(has_prior, 1.0 / np.where(has_prior, prior_std, 1.0), 0.0)
    problem = ForwardBatch(models, readings, measured, guess, noise, prior_rows, start, scale,
                           np.ones((trials, n)))
    solution = damped_gauss_newton(problem.evaluate, np.tile(start, (trials, 1)),
                                   max_iterations, retract=problem.retract,
                                   rank_rcond=_rank_rcond(prior_geometry),
                                   raise_on_failure=False,
                                   advice=DIVERGENCE_ADVICE,
                                   decrement_tolerance=decrement_tolerance,
                                   evaluate_rows=problem.evaluate_rows)
    folded, fitted = problem.folded(solution.x)
    relative = folded.copy()
    if layout.device_frame:  # the base side relative to the nominal device (as _result)
        for t, m in enumerate(fitted):
            relative[t, layout.frame_slice] = m.device.base_unknowns(reference=device)
    return ForwardEstimates(model=model, theta=relative, theta_folded=folded,
                            models=tuple(fitted), converged=solution.converged & closed,
                            iterations=solution.iterations)


def _rank_rcond(prior_geometry: FloatArray | None) -> float | None:
    """Without a prior some combinations may be unseen: minimum-norm steps (an
    eigendecomposition); with one the reduced normal matrix is regular (the prior rows see
    every geometric and target direction, the data the frame): a plain solve, much faster."""
    return UNIDENTIFIED_RCOND**2 if prior_geometry is None else None


def _setup(nominal: Geometry, device: Device, encoder_gains: bool, device_frame_unknown: bool,
           targets_unknown: bool, platform_jacobian: str, prior_std_m: PriorSpec,
           target_std_m: float | None) -> tuple[ForwardModel, FloatArray | None, float | None]:
    """The forward model of one fit (or a batch of them), the 42 geometric prior stds (``None``:
    no prior) and the targets' prior std (default: the geometric stds' mean)."""
    layout = ParameterLayout.for_device(device, encoder_gains, device_frame_unknown,
                                        targets_unknown)
    model = ForwardModel(nominal, device, layout, platform_jacobian)
    prior_geometry = resolve_prior(nominal, prior_std_m).std_m
    if target_std_m is None and prior_geometry is not None:
        target_std_m = float(np.mean(prior_geometry))
    return model, prior_geometry, target_std_m
