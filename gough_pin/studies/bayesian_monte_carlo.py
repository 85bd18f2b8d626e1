r"""Paired Monte Carlo of Bayesian D plans (:mod:`gough_pin.design.bayesian`) against
plain D and random ones, and of a second round planned after the first calibration.

Every pose set is calibrated on the same seeded true robots, drawn from the prior (uniform
:math:`\pm\delta` per parameter) and fitted by MAP with that prior (std
:math:`\delta/\sqrt3`), so differences between plans are paired; held-out poses measure the
position error the calibrated model leaves (linearised, :math:`A_X(\hat p - p)`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gough_pin.design.bayesian import (
    bayesian_design,
    plan_bayesian,
    prior_precision,
    whitened_rows,
)
from gough_pin.kinematics.geometry import N_PARAMETERS, Geometry
from gough_pin.kinematics.platform import Platform
from gough_pin.measurement.simulation import PAPER_NOISE, NoiseModel
from gough_pin.pose import FloatArray


@dataclass(frozen=True)
class PlanComparison:
    """Paired Monte Carlo of pose sets on the same seeded truths (lengths in m).

    Attributes:
        parameter_error: name -> ``(T,)`` mean |p̂ - p| over the 42 parameters per trial.
        pose_error: name -> ``(T,)`` mean position error at held-out poses per trial
            (linearised: :math:`A_X(\\hat p - p)`, :mod:`gough_pin.measurement.accuracy`).
        failed: name -> trials that failed (excluded from the pairs of every name).
    """

    parameter_error: dict[str, FloatArray]
    pose_error: dict[str, FloatArray]
    failed: dict[str, int]

    def paired_interval(self, a: str, b: str, which: str = "parameter") -> tuple[float, float]:
        """95 % interval of mean(error_a - error_b) over the trials both completed."""
        from gough_pin.calibration.monte_carlo import mean_interval

        table = self.parameter_error if which == "parameter" else self.pose_error
        diff = table[a] - table[b]
        return mean_interval(diff[np.isfinite(diff)])

    def mean(self, name: str, which: str = "parameter") -> float:
        table = self.parameter_error if which == "parameter" else self.pose_error
        return float(np.nanmean(table[name]))


def _measure(nominal: Geometry, true: FloatArray, poses: FloatArray, noise: NoiseModel,
             rng: np.random.Generator) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Robots ``true (T, 42)`` commanded with the nominal readings of ``poses``: measured
    poses, readings ``(T, N, 6)`` and which robots reached them ``(T,)``."""
    from gough_pin.kinematics import closed_form

    commanded = closed_form.readings(poses, nominal.base_anchors, nominal.platform_anchors,
                                     nominal.leg_offsets)
    reached_poses, residual = closed_form.forward_kinematics_many(
        true, commanded, poses, nominal.length_scale_m)
    reached = np.all(residual.reshape(true.shape[0], -1) < 1e-9 * nominal.length_scale_m,
                     axis=1)
    t, n = true.shape[0], poses.shape[0]
    pose_noise = np.concatenate([noise.sample(rng, (t, n, 3), noise.position_m),
                                 noise.sample(rng, (t, n, 3), noise.angle_rad)], axis=2)
    readings = commanded[None] + noise.sample(rng, (t, n, 6), noise.reading_m)
    return reached_poses + pose_noise, readings, reached


def _map_fit(nominal: Geometry, measured: FloatArray, readings: FloatArray, noise: NoiseModel,
             prior: FloatArray) -> FloatArray:
    """MAP estimates ``(T, 42)``, trial by trial after a batch failure (NaN rows)."""
    from gough_pin.calibration.identification import identify_batch
    from gough_pin.errors import GoughPinError

    try:
        return identify_batch(nominal, measured, readings, noise=noise, prior_std_m=prior)[0]
    except GoughPinError:
        out = np.full((len(measured), N_PARAMETERS), np.nan)
        for k in range(len(measured)):
            try:
                out[k] = identify_batch(nominal, measured[k:k + 1], readings[k:k + 1],
                                        noise=noise, prior_std_m=prior)[0][0]
            except GoughPinError:
                pass
        return out


def _errors(platform: Platform, estimates: FloatArray, true: FloatArray, held_out: FloatArray
            ) -> tuple[FloatArray, FloatArray]:
    from gough_pin.measurement.accuracy import pose_error_maps

    maps = pose_error_maps(platform, held_out)  # (H, 6, 42)
    error = estimates - true
    position = np.einsum("hra,ta->thr", maps[:, :3], error)
    return np.abs(error).mean(axis=1), np.linalg.norm(position, axis=2).mean(axis=1)


def compare_plans(platform: Platform, pose_sets: dict[str, FloatArray], trials: int = 100,
                  seed: int = 0, perturbation_m: float = 5e-3, noise: NoiseModel = PAPER_NOISE,
                  held_out: int = 200) -> PlanComparison:
    """Each pose set calibrated on the same ``trials`` true robots (uniform ±perturbation,
    the prior std ``perturbation/sqrt(3)`` in the MAP fit) and the same held-out poses."""
    from gough_pin.kinematics.workspace_sampling import random_feasible_poses

    nominal = platform.geometry
    rng = np.random.default_rng(seed)
    true = nominal.parameter_vector()[None] + rng.uniform(-perturbation_m, perturbation_m,
                                                          (trials, N_PARAMETERS))
    prior = np.full(N_PARAMETERS, perturbation_m / np.sqrt(3.0))
    test_poses = random_feasible_poses(platform, held_out, seed=seed + 1)
    parameter, pose, failed = {}, {}, {}
    for k, (name, poses) in enumerate(pose_sets.items()):
        measured, readings, reached = _measure(nominal, true, poses, noise,
                                               np.random.default_rng([seed, k]))
        estimates = np.full_like(true, np.nan)
        estimates[reached] = _map_fit(nominal, measured[reached], readings[reached], noise,
                                      prior)
        parameter[name], pose[name] = _errors(platform, estimates, true, test_poses)
        failed[name] = int((~np.isfinite(parameter[name])).sum())
    return PlanComparison(parameter, pose, failed)


def compare_second_round(platform: Platform, n1: int, n2: int, trials: int = 20, seed: int = 0,
                         perturbation_m: float = 5e-3, noise: NoiseModel = PAPER_NOISE,
                         candidates: object = "corners", held_out: int = 200
                         ) -> PlanComparison:
    """Round 1: ``n1`` Bayesian D poses, MAP calibration.  Round 2: ``n2`` more poses,
    chosen (a) ``after``: Bayesian D at each trial's calibrated geometry with its posterior
    covariance as the prior (``plan --after``), (b) ``plain-D``: plain D at the nominal,
    (c) ``random``: random candidates; then the MAP fit of all ``n1 + n2`` poses from the
    drawing.  Also ``round1`` (the first round alone).  Same truths and noise for all."""
    from gough_pin.design.planner import make_candidates, plan
    from gough_pin.measurement.covariance import gls_covariance

    nominal = platform.geometry
    rng = np.random.default_rng(seed)
    true = nominal.parameter_vector()[None] + rng.uniform(-perturbation_m, perturbation_m,
                                                          (trials, N_PARAMETERS))
    prior = np.full(N_PARAMETERS, perturbation_m / np.sqrt(3.0))
    from gough_pin.design.candidate_pool import Candidates

    pool = candidates if isinstance(candidates, Candidates) else make_candidates(
        platform, candidates, seed=seed)
    first = plan_bayesian(platform, n1, pool, method="detmax", noise=noise,
                          prior_std_m=prior).poses
    plain = plan(platform, n2, pool, continuous_certificate=False).poses
    random_rng = np.random.default_rng([seed, 99])
    measured1, readings1, reached1 = _measure(nominal, true, first, noise,
                                              np.random.default_rng([seed, 1]))
    estimates1 = np.full_like(true, np.nan)
    estimates1[reached1] = _map_fit(nominal, measured1[reached1], readings1[reached1], noise,
                                    prior)
    from gough_pin.kinematics.workspace_sampling import random_feasible_poses

    test_poses = random_feasible_poses(platform, held_out, seed=seed + 1)
    names = ("round1", "after", "plain-D", "random")
    estimates = {name: np.full_like(true, np.nan) for name in names}
    estimates["round1"] = estimates1
    for t in range(trials):
        if not np.all(np.isfinite(estimates1[t])):
            continue
        calibrated = nominal.with_parameters(estimates1[t])
        covariance = gls_covariance(calibrated, measured1[t], noise, prior)
        # the candidates are commanded by their nominal readings, so they stay candidates
        # even where the calibrated model puts them a reading beyond the stroke
        rows = whitened_rows(calibrated, pool.poses, noise)
        after = pool.poses[bayesian_design(rows, prior_precision(covariance_m2=covariance), n2,
                                           "detmax").indices]
        second = {"after": after, "plain-D": plain,
                  "random": pool.poses[random_rng.choice(pool.poses.shape[0], n2,
                                                         replace=False)]}
        for name, poses2 in second.items():
            measured2, readings2, reached2 = _measure(
                nominal, true[t:t + 1], poses2, noise, np.random.default_rng([seed, t, 7]))
            if not reached2[0]:
                continue
            both_m = np.concatenate([measured1[t:t + 1], measured2], axis=1)
            both_r = np.concatenate([readings1[t:t + 1], readings2], axis=1)
            estimates[name][t] = _map_fit(nominal, both_m, both_r, noise, prior)[0]
    parameter, pose, failed = {}, {}, {}
    for name in names:
        parameter[name], pose[name] = _errors(platform, estimates[name], true, test_poses)
        failed[name] = int((~np.isfinite(parameter[name])).sum())
    return PlanComparison(parameter, pose, failed)
