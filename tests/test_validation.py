"""Fit validation: goodness of fit against the noise model, outliers, hold-out poses."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gough_pin.calibration.identification import identify
from gough_pin.calibration.validation import validated_identify
from gough_pin.cli import main
from gough_pin.design.planner import plan
from gough_pin.measurement.measurements import write_measurements_csv
from gough_pin.measurement.simulation import NoiseModel, simulate_experiments


@pytest.fixture(scope="module")
def poses(platform):
    return plan(platform, 30, candidates="corners+random:300").poses


@pytest.fixture(scope="module")
def experiments(platform, poses):
    return simulate_experiments(platform.geometry, poses, 120, seed=21)


def test_chi_square_follows_its_law_under_the_noise_model(platform, experiments):
    # independent of the dof formula: p-values of correct fits are uniform on [0, 1]; the
    # statistic holds the prior term, so the prior is the simulation's (uniform +-5 mm)
    p_values, ratios = [], []
    for trial in range(120):
        _, validation = validated_identify(platform, experiments.measured_poses[trial],
                                           experiments.readings[trial],
                                           prior_std_m=5e-3 / np.sqrt(3.0))
        p_values.append(validation.p_value)
        ratios.append(validation.chi2 / validation.dof)
        assert not validation.dropped  # no false outliers (family-wise level 1e-3)
    p_values = np.array(p_values)
    assert np.mean(ratios) == pytest.approx(1.0, abs=0.05)
    assert 0.3 < np.median(p_values) < 0.7
    assert (p_values < 0.05).mean() < 0.12


def test_a_wild_reading_inside_the_stroke_is_dropped(platform, experiments):
    clean, _ = validated_identify(platform, experiments.measured_poses[0],
                                  experiments.readings[0])
    readings = experiments.readings[0].copy()
    readings[11, 4] += 0.02  # 20 mm off, still inside the 180 mm stroke
    robust, validation = validated_identify(platform, experiments.measured_poses[0], readings)
    assert validation.dropped == [11]  # the pose (its six equations), not the one equation
    assert not validation.poor
    shift = np.abs(robust.parameters - clean.parameters) / clean.predicted_std_m
    assert shift.max() < 1.0  # less than the noise
    naive = identify(platform, experiments.measured_poses[0], readings)  # no rejection
    assert (np.abs(naive.parameters - clean.parameters) / clean.predicted_std_m).max() > 3


def test_holdout_residuals_match_their_prediction(platform, experiments):
    # over many experiments, the mean squared hold-out residual equals the predicted one
    measured, predicted, drawing = [], [], []
    for trial in range(60):
        _, validation = validated_identify(platform, experiments.measured_poses[trial],
                                           experiments.readings[trial], holdout=6, seed=trial)
        measured.append(validation.holdout.residual_rms_m ** 2)
        predicted.append(validation.holdout.predicted_rms_m ** 2)
        drawing.append(validation.holdout.nominal_rms_m ** 2)
    assert np.sqrt(np.mean(measured) / np.mean(predicted)) == pytest.approx(1.0, abs=0.1)
    assert np.mean(drawing) > 100 * np.mean(measured)  # the drawing predicts far worse


def test_optimistic_noise_figures_are_a_poor_fit(platform, poses, tmp_path, capsys):
    noisy = NoiseModel(position_m=1e-4, reading_m=1e-4)
    sim = simulate_experiments(platform.geometry, poses, 1, seed=3, noise=noisy)
    _, validation = validated_identify(platform, sim.measured_poses[0], sim.readings[0])
    assert validation.poor and "everywhere" in validation.diagnosis
    _, honest = validated_identify(platform, sim.measured_poses[0], sim.readings[0],
                                   noise=noisy)
    assert not honest.poor
    csv = tmp_path / "m.csv"
    write_measurements_csv(csv, sim.measured_poses[0], sim.readings[0])
    out = tmp_path / "cal.urdf"
    assert main(["calibrate", "--measurements", str(csv), "--out", str(out)]) == 2
    error = capsys.readouterr().err
    assert "implausible under the noise model" in error and "--accept-poor-fit" in error
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.csv"]
    assert main(["calibrate", "--measurements", str(csv), "--out", str(out),
                 "--accept-poor-fit"]) == 0
    assert "poor fit accepted" in capsys.readouterr().err
    assert main(["calibrate", "--measurements", str(csv), "--out", str(out), "--position-noise",
                 "1e-4", "--reading-noise", "1e-4"]) == 0


def test_calibrate_reports_outliers_by_line_holdout_and_plots(platform, experiments, tmp_path,
                                                               capsys):
    held = np.random.default_rng(0).choice(30, 5, replace=False)  # the --holdout choice
    assert 8 not in held
    readings = experiments.readings[1].copy()
    readings[8, 2] += 0.02
    csv = tmp_path / "m.csv"
    write_measurements_csv(csv, experiments.measured_poses[1], readings)
    out = tmp_path / "cal.urdf"
    assert main(["calibrate", "--measurements", str(csv), "--out", str(out), "--holdout", "5",
                 "--plot", str(tmp_path / "residuals.png")]) == 0
    captured = capsys.readouterr()
    assert "line 10" in captured.err  # row 8 is line 10 of the file (header: line 1)
    report = json.loads((tmp_path / "cal.report.json").read_text())
    validation = report["validation"]
    assert validation["dropped_outliers"] == [{"row": 8, "line": 10}]
    assert validation["checks"]["removed_groups"] == [{"row": 8, "line": 10}]
    assert validation["checks"]["effective_parameters"] < 42
    assert len(validation["holdout"]["rows"]) == 5
    assert 0.5 < validation["holdout"]["ratio"] < 2.0
    assert (tmp_path / "residuals.png").read_bytes()[:4] == b"\x89PNG"
