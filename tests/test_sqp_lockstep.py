"""The SQP addition step batched across starts (issue 18 item 7) against independent paths.

* the lockstep driver against ``scipy.optimize.minimize(method="SLSQP")`` run one start at a
  time on the same objective and constraints (same kernel: the endpoints must agree);
* the determinant-lemma criterion against the eigenvalue formulas of
  :mod:`gough_pin.design.criteria`;
* the continuous DETMAX result on issue 18's shapes: feasible, and its log det equal to a
  recomputation from the leg Jacobians with ``slogdet``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import minimize

import gough_pin
from gough_pin.design.criteria import criterion_values
from gough_pin.design.sqp import _lockstep_slsqp, _StencilEvaluator, continuous_detmax
from gough_pin.kinematics.workspace_sampling import random_feasible_poses
from gough_pin.measurement.jacobian import leg_jacobians

sys.path.insert(0, str(Path(__file__).resolve().parent))
from hexapods import ANY_HEXAPODS  # noqa: E402


def _platform(name: str) -> gough_pin.Platform:
    return gough_pin.Platform.from_geometry(ANY_HEXAPODS[name]())


def _setup(platform: gough_pin.Platform, criterion: str, n: int = 9, seed: int = 3):
    poses = random_feasible_poses(platform, n, seed=seed)
    rows = leg_jacobians(platform.geometry, poses)
    information = np.einsum("ina,inb->iab", rows, rows)
    scale = np.array([platform.length_scale_m] * 3 + [1.0] * 3)
    return information, scale, _StencilEvaluator(platform, information, n + 1, criterion, scale)


@pytest.mark.parametrize("name,criterion", [("small_instrument", "D"),
                                            ("octahedral_y_up_tight", "O1"),
                                            ("paired_3_6", "O2")])
def test_lockstep_slsqp_ends_where_scipy_minimize_ends(name, criterion):
    platform = _platform(name)
    _, scale, evaluate = _setup(platform, criterion)
    starts = random_feasible_poses(platform, 5, seed=11)
    references = evaluate.criterion_at(starts)
    box = platform.workspace().box
    lower, upper = box[:, 0] / scale, box[:, 1] / scale
    ends = _lockstep_slsqp(evaluate, starts / scale, references, lower, upper, maxiter=60,
                           ftol=1e-10)
    for start, reference, end in zip(starts, references, ends, strict=True):

        def objective(z, reference=reference):
            v, g, _, _ = evaluate(z[None])
            if not np.isfinite(v[0]) or not np.isfinite(g).all():
                return 1e12, np.zeros(6)
            if criterion == "D":
                return -(v[0] - reference), -g[0]
            return -v[0] / abs(reference), -g[0] / abs(reference)

        one = minimize(objective, start / scale, method="SLSQP", jac=True,
                       bounds=list(zip(lower, upper, strict=True)),
                       constraints=[{"type": "ineq", "fun": lambda z: evaluate(z[None])[2][0],
                                     "jac": lambda z: evaluate(z[None])[3][0]}],
                       options={"maxiter": 60, "ftol": 1e-10})
        assert np.allclose(end, one.x, rtol=0, atol=1e-9), (end, one.x)
        assert np.linalg.norm(end - start / scale) > 0  # it moved


@pytest.mark.parametrize("criterion", ["D", "O1"])
def test_determinant_lemma_matches_eigenvalue_criterion(criterion):
    platform = _platform("octahedral_y_up")
    information, _, evaluate = _setup(platform, criterion)
    poses = random_feasible_poses(platform, 40, seed=5)
    rows = leg_jacobians(platform.geometry, poses)
    independent = criterion_values(information[None] + np.einsum("ika,ikb->kiab", rows, rows),
                                   10, criterion)
    assert evaluate._inverse is not None  # the lemma path is the one tested
    assert np.allclose(evaluate.criterion_at(poses), independent, rtol=1e-10, atol=0)


def test_stencil_gradient_matches_central_differences():
    platform = _platform("small_instrument")
    _, scale, evaluate = _setup(platform, "D")
    z = random_feasible_poses(platform, 3, seed=2) / scale
    _, gradient, _, jacobian = evaluate(z)
    step = 1e-6
    for j in range(6):
        e = np.zeros(6)
        e[j] = step
        plus, minus = evaluate(z + e), evaluate(z - e)
        central = (plus[0] - minus[0]) / (2 * step)
        assert np.allclose(gradient[:, j], central, rtol=1e-4, atol=1e-6 * np.abs(central).max())
        central_margins = (plus[2] - minus[2]) / (2 * step)
        smooth = np.abs(jacobian[:, :, j] - central_margins) < 1e-3 * (
            1 + np.abs(central_margins))
        assert smooth.mean() > 0.95  # margins are min() of pieces: kinks allowed, rarely


@pytest.mark.parametrize("name", ["paired_3_6_tight", "small_instrument"])
def test_continuous_detmax_is_feasible_and_its_log_det_recomputes(name):
    platform = _platform(name)
    result = continuous_detmax(platform, 9, criterion="D", seed=0, n_starts=6,
                               max_iterations=3, show_progress=False)
    assert platform.is_feasible(result.poses).all()
    rows = leg_jacobians(platform.geometry, result.poses)
    signs, logdets = np.linalg.slogdet(np.einsum("ina,inb->iab", rows, rows))
    assert (signs > 0).all()
    assert result.log_det == pytest.approx(logdets.sum(), abs=1e-8)
    assert result.history[-1] >= result.history[0] - 1e-9


def test_patience_continues_daneys_detmax_and_never_loses_log_det():
    """Patience 1 is Daney's stopping rule; more patience runs the same iterations first (same
    seeded starts), then more, each of which can only keep or raise the criterion."""
    platform = _platform("paired_3_6")
    kwargs = dict(criterion="D", seed=2, n_starts=4, max_iterations=12, show_progress=False)
    daney = continuous_detmax(platform, 9, patience=1, **kwargs)
    patient = continuous_detmax(platform, 9, patience=3, **kwargs)
    assert patient.iterations >= daney.iterations
    assert patient.history[:len(daney.history)] == pytest.approx(daney.history, abs=1e-9)
    assert all(b >= a - 1e-9 for a, b in zip(patient.history, patient.history[1:]))
    assert patient.log_det >= daney.log_det - 1e-9
    assert platform.is_feasible(patient.poses).all()
