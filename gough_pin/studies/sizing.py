r"""How many poses: predicted accuracy against N, and the smallest N that reaches a target.

For each N the planner's default design is made and its accuracy predicted without simulation
(:func:`gough_pin.measurement.accuracy.predict_accuracy`).  Two curves:

* **distinct poses** (``allow_repeats=False``): once every informative corner is in the
  design, more poses must come from less informative candidates, so the error flattens (the
  plateau of Daney's Figure 4);
* **with repeats** (``allow_repeats=True``): the best poses are measured again; the
  information grows like N, so the error keeps falling like :math:`1/\sqrt N`.  Repeats help
  when measuring a pose again costs less than finding a new informative one, and as long as
  the noise of repeated measurements is independent (drift and systematic errors are not
  averaged away by repeats).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from gough_pin.design.candidate_pool import Candidates
from gough_pin.design.planner import make_candidates, plan, with_vertices
from gough_pin.errors import DesignError
from gough_pin.kinematics.geometry import N_PARAMETERS, PARAMETERS_PER_LEG
from gough_pin.kinematics.platform import Platform
from gough_pin.measurement.accuracy import (
    AccuracyPrediction,
    accuracy_from_covariance,
    predict_accuracy,
)
from gough_pin.measurement.prior import default_prior_std
from gough_pin.measurement.simulation import PAPER_NOISE, NoiseModel
from gough_pin.progress import progress


@dataclass(frozen=True)
class AccuracyCurve:
    """Predicted accuracy against N, without and with repeats."""

    distinct: list[AccuracyPrediction]
    repeats: list[AccuracyPrediction]

    def as_dict(self) -> dict[str, list[dict[str, float]]]:
        def rows(items: list[AccuracyPrediction]) -> list[dict[str, float]]:
            return [vars(item) for item in items]

        return {"distinct": rows(self.distinct), "repeats": rows(self.repeats)}


def _predict(platform: Platform, pool: Candidates, n: int, allow_repeats: bool,
             criterion: str, noise: NoiseModel) -> AccuracyPrediction:
    # the dedicated (Kiefer-Wolfowitz-certified, cvxpy as fallback) relaxation: one plan per
    # N and per repeats setting, where compiling cvxpy each time dominated
    result = plan(platform, n, candidates=pool, criterion=criterion,
                  allow_repeats=allow_repeats, continuous_certificate=False,
                  solver="fast" if criterion in ("D", "A") else "auto")
    return predict_accuracy(platform, result.poses, noise, default_prior_std(platform.geometry))


def _predict_device(platform: Platform, pool: Candidates, n: int, allow_repeats: bool,
                    criterion: str, noise: NoiseModel, device: Any, options: dict[str, bool],
                    refusals: list[str]) -> AccuracyPrediction | None:
    """:func:`_predict` for a measuring device: its D-optimal plan, the forward fit's
    linearised covariance at the drawing (:func:`~gough_pin.design.device_information.
    device_covariance`), its 42 geometric parameters (in the gauge convention of
    :mod:`gough_pin.measurement.gauge`) mapped to pose errors over the workspace; ``None``
    when N poses are too few for the device's unknowns (the planner's reason appended to
    ``refusals``).  ``options``: which unknowns the
    forward fit estimates (``encoder_gains``, ``device_frame_unknown``, ``targets_unknown``)."""
    from gough_pin.design.device_information import DeviceRows, device_covariance, device_model

    try:
        result = plan(platform, n, candidates=pool, criterion=criterion,
                      allow_repeats=allow_repeats, continuous_certificate=False,
                      device=device, noise=noise, **options)
    except DesignError as exc:  # too few poses for this device's unknowns
        refusals.append(str(exc))
        return None
    rows = DeviceRows(device_model(platform.geometry, device, **options), noise)
    covariance = device_covariance(rows, result.poses)[:N_PARAMETERS, :N_PARAMETERS]
    return accuracy_from_covariance(platform, covariance, int(result.poses.shape[0]))


def accuracy_curve(platform: Platform, counts: Sequence[int],
                   candidates: str | Candidates = "corners",
                   criterion: str = "D", noise: NoiseModel = PAPER_NOISE,
                   show_progress: bool | None = None, device: Any = None,
                   encoder_gains: bool = False, device_frame_unknown: bool = True,
                   targets_unknown: bool = True) -> AccuracyCurve:
    """Predicted accuracy for each N in ``counts``, without and with repeats (module
    docstring); N beyond the candidate count is skipped for distinct poses.  ``device``: a
    measuring instrument (:mod:`gough_pin.measurement.devices`), planned and predicted by the
    forward method (D criterion) with the unknowns the other options name; N too few for its
    unknowns is skipped."""
    if device is not None and criterion != "D":
        raise DesignError(f"criterion {criterion} is not supported with a measuring device: a "
                          "device plan is D on the forward-method information")
    pool = candidates if isinstance(candidates, Candidates) else make_candidates(platform,
                                                                               candidates)
    largest = max(counts, default=0)
    if isinstance(candidates, str) and candidates == "corners" and pool.poses.shape[0] < largest:
        pool = with_vertices(platform, pool, largest, 0, pool.stroke_margin)
    options = {"encoder_gains": encoder_gains, "device_frame_unknown": device_frame_unknown,
               "targets_unknown": targets_unknown}

    refusals: list[str] = []  # why a device plan of N poses was refused

    def at(n: int, allow_repeats: bool) -> AccuracyPrediction | None:
        if device is None:
            return _predict(platform, pool, n, allow_repeats, criterion, noise)
        return _predict_device(platform, pool, n, allow_repeats, criterion, noise, device,
                               options, refusals)

    distinct, repeats = [], []
    for n in progress(list(counts), "accuracy against N", total=len(counts),
                      enabled=show_progress):
        if n <= pool.poses.shape[0]:
            distinct.append(at(n, False))
        repeats.append(at(n, True))
    distinct = [item for item in distinct if item is not None]
    repeats = [item for item in repeats if item is not None]
    if not repeats:
        raise DesignError(f"no N in {list(counts)} is enough for the {device.kind} device's "
                          f"unknowns ({refusals[-1] if refusals else 'every plan refused'}): "
                          "give larger --counts")
    return AccuracyCurve(distinct=distinct, repeats=repeats)


def smallest_n(platform: Platform, target_std_m: float, candidates: str | Candidates = "corners",
               criterion: str = "D", allow_repeats: bool = False,
               noise: NoiseModel = PAPER_NOISE, max_n: int = 2000) -> AccuracyPrediction:
    """The smallest N whose planned design has a predicted mean parameter std at most
    ``target_std_m`` [m] (doubling, then bisection; the predicted std falls with N)."""
    if not np.isfinite(target_std_m) or target_std_m <= 0:
        raise DesignError(f"target std must be > 0 m, got {target_std_m}")
    pool = candidates if isinstance(candidates, Candidates) else make_candidates(
        platform, candidates)
    limit = max_n if allow_repeats else min(max_n, pool.poses.shape[0])

    def at(n: int) -> AccuracyPrediction:
        return _predict(platform, pool, n, allow_repeats, criterion, noise)

    low, high = PARAMETERS_PER_LEG, PARAMETERS_PER_LEG
    best = at(high)
    while best.mean_parameter_std_m > target_std_m:
        if high >= limit:
            raise DesignError(
                f"a predicted mean parameter std of {target_std_m:.3g} m is out of reach: "
                f"{high} poses give {best.mean_parameter_std_m:.3g} m"
                + ("" if allow_repeats else " with distinct candidates (allow repeats or add "
                   "candidates)"))
        low, high = high, min(2 * high, limit)
        best = at(high)
    while high - low > 1:
        middle = (low + high) // 2
        trial = at(middle)
        if trial.mean_parameter_std_m <= target_std_m:
            high, best = middle, trial
        else:
            low = middle
    return best
