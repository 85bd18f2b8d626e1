"""Every picture names its quantities, their units (chosen by the values' magnitude), the
parameters, and numbers poses and legs from 1; log axes get several labelled ticks.

The figures are built from real computations (planner, Monte Carlo, fit), on the bundled
platform and on a 100x smaller one (whose errors need another unit)."""

from __future__ import annotations

import re

import numpy as np
import pytest
from hexapods import HEXAPODS

import gough_pin
from gough_pin.calibration.figures import (
    Figure3,
    Figure4,
    figure3_figure,
    figure4_figure,
    monte_carlo_figure,
    residuals_figure,
)
from gough_pin.calibration.monte_carlo import monte_carlo
from gough_pin.calibration.validation import validated_identify
from gough_pin.design.plan_plot import plan_figure
from gough_pin.design.planner import plan
from gough_pin.kinematics.geometry import parameter_names
from gough_pin.measurement.simulation import NoiseModel, simulate_experiments
from gough_pin.studies.sizing import accuracy_curve
from gough_pin.studies.sizing_plot import accuracy_curve_figure
from gough_pin.units import display_unit_of
from gough_pin.viewer.plotting import pyplot

UNIT = re.compile(r"\[(m|mm|µm|nm|rad|mrad|µrad)\]")


def _ticks(axis) -> list[str]:
    """The labels of the major ticks inside the axis' view (after a draw)."""
    axis.figure.canvas.draw()
    return [t.get_text() for t in axis.get_majorticklabels() if t.get_text().strip()]


def _unit_of(label: str) -> str:
    match = UNIT.search(label)
    assert match, f"no unit in {label!r}"
    return match.group(1)


@pytest.fixture(scope="module")
def bundled():
    return gough_pin.load_platform()


@pytest.fixture(scope="module")
def small():
    """The bundled platform 100x smaller (a micro-positioning stage), noise scaled too."""
    return gough_pin.Platform.from_geometry(HEXAPODS["scaled_0.01"]())


@pytest.fixture(scope="module")
def plans(bundled, small):
    return {name: plan(p, 14, continuous_certificate=False) for name, p in
            (("bundled", bundled), ("small", small))}


def _noise(platform):
    scale = platform.length_scale_m / gough_pin.load_platform().length_scale_m
    return NoiseModel(position_m=1e-5 * scale, reading_m=1e-5 * scale)


@pytest.mark.parametrize("name", ["bundled", "small"])
def test_monte_carlo_bars_are_in_the_unit_of_the_errors_with_parameter_names(
        name, bundled, small, plans):
    platform = {"bundled": bundled, "small": small}[name]
    result = monte_carlo(platform, plans[name].poses, trials=6, seed=1,
                         perturbation_m=5e-3 * platform.length_scale_m / 0.6,
                         noise=_noise(platform))
    fig = monte_carlo_figure(result)
    ax = fig.axes[0]
    unit = _unit_of(ax.get_ylabel())
    expected, size = display_unit_of(np.concatenate([result.errors_after.mean(axis=0),
                                                     result.simulated_std,
                                                     result.predicted_std]))
    assert unit == expected
    heights = np.array([bar.get_height() for bar in ax.patches])
    assert np.allclose(heights * size, result.errors_after.mean(axis=0))
    assert 1 <= heights.max() < 1000  # the largest bar reads between 1 and 1000 units
    assert [t.get_text() for t in ax.get_xticklabels()] == parameter_names()
    assert "kinematic parameter" in ax.get_xlabel()
    assert len(_ticks(ax.yaxis)) >= 3
    pyplot().close(fig)


def test_accuracy_curve_has_units_ticks_and_defines_pose_error(bundled):
    curve = accuracy_curve(bundled, [8, 12, 16], show_progress=False)
    fig = accuracy_curve_figure(curve)
    left, right = fig.axes[:2]
    for ax, field in ((left, "mean_parameter_std_m"), (right, "pose_error_m")):
        unit = _unit_of(ax.get_ylabel())
        expected, _ = display_unit_of([getattr(a, field)
                                       for a in curve.distinct + curve.repeats])
        assert unit == expected
        assert ax.get_xlabel().startswith("number of measurement poses")
        assert len(_ticks(ax.xaxis)) >= 3 and len(_ticks(ax.yaxis)) >= 3
    assert "pose error" in right.get_ylabel()
    texts = " ".join(t.get_text() for t in fig.texts)
    assert "pose error:" in texts and "RMS" in texts
    pyplot().close(fig)


def test_residual_plot_in_micrometres_and_normalized_legs_from_one(bundled, plans):
    platform = bundled
    poses = plans["bundled"].poses
    one = simulate_experiments(platform.geometry, poses, 1, seed=4)
    result, validation = validated_identify(platform, one.measured_poses[0], one.readings[0])
    from gough_pin.kinematics import closed_form

    g = result.geometry
    residuals = one.readings[0] - closed_form.readings(one.measured_poses[0], g.base_anchors,
                                                       g.platform_anchors, g.leg_offsets)
    fig = residuals_figure(validation, first_line=2, residuals_m=residuals)
    top, bottom = fig.axes[:2]
    assert _unit_of(top.get_ylabel()) == display_unit_of(residuals)[0] == "µm"
    assert "leg-length residual" in top.get_ylabel()
    assert "normalized" in bottom.get_ylabel()
    for ax in (top, bottom):
        assert ax.get_legend_handles_labels()[1] == [f"leg {k}" for k in range(1, 7)]
        labels = [t.get_text() for t in ax.get_xticklabels()]
        assert labels[0] == "2" and labels[-1] == str(len(poses) + 1)  # file lines
        assert len(_ticks(ax.yaxis)) >= 3
    pyplot().close(fig)


def test_plan_plot_numbers_poses_legs_and_candidates_from_one(bundled, plans):
    result = plans["bundled"]
    fig = plan_figure(result, bundled.geometry)
    readings_ax, weights_ax, colour_bar = fig.axes[0], fig.axes[1], fig.axes[2]
    pose_ticks = _ticks(readings_ax.xaxis)
    assert pose_ticks[0] == "1" and int(pose_ticks[-1]) <= result.n
    assert _ticks(readings_ax.yaxis) == [str(k) for k in range(1, 7)]
    assert "from 1" in readings_ax.get_xlabel() and readings_ax.get_ylabel() == "leg"
    # the colour bar says what 0 and 1 are, with a unit
    assert re.search(r"0 = [-\d.]+ (m|mm|µm|nm) .*1 = [-\d.]+ (m|mm|µm|nm)",
                     colour_bar.get_ylabel())
    assert _ticks(weights_ax.xaxis)[0] == "1" and "from 1" in weights_ax.get_xlabel()
    assert len(_ticks(weights_ax.yaxis)) >= 3
    # the chosen markers sit on the 1-based candidate numbers
    chosen = weights_ax.lines[0].get_xdata()
    assert np.array_equal(np.sort(chosen), np.unique(result.candidate_indices) + 1)
    pyplot().close(fig)


def test_figures_3_and_4_use_units_by_magnitude_and_name_parameters(bundled, plans):
    poses = plans["bundled"].poses
    random_poses = gough_pin.kinematics.workspace_sampling.random_feasible_poses(bundled,
                                                                                 len(poses),
                                                                     seed=3)
    selected = monte_carlo(bundled, poses, trials=5, seed=0)
    random = monte_carlo(bundled, random_poses, trials=5, seed=0)
    fig = figure3_figure(Figure3(random=random, selected=selected))
    ax = fig.axes[0]
    assert _unit_of(ax.get_ylabel()) == display_unit_of(np.concatenate([
        random.errors_before.mean(axis=0), random.errors_after.mean(axis=0),
        selected.errors_after.mean(axis=0)]))[0]
    assert [t.get_text() for t in ax.get_xticklabels()] == parameter_names()
    assert len(_ticks(ax.yaxis)) >= 3
    pyplot().close(fig)
    data = Figure4(counts=[14, 20], random_mean_m=[random.after_mean, random.after_mean / 2],
                   selected_mean_m=[selected.after_mean, selected.after_mean / 2],
                   before_mean_m=selected.before_mean)
    fig = figure4_figure(data)
    ax = fig.axes[0]
    assert _unit_of(ax.get_ylabel()) == display_unit_of([data.before_mean_m])[0]
    assert len(_ticks(ax.yaxis)) >= 3 and len(_ticks(ax.xaxis)) >= 3
    pyplot().close(fig)
