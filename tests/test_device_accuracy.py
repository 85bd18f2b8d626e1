"""The predicted accuracy of a device calibration (design/device_information.py,
design/sizing.py) against the spread of real forward-method fits, and ``accuracy`` /
``compare`` with ``--device``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

import gough_pin
from gough_pin.calibration.device_experiments import simulate_measurements
from gough_pin.calibration.forward_identification import forward_identify
from gough_pin.cli import main
from gough_pin.design.device_information import DeviceRows, device_model
from gough_pin.design.device_information import device_covariance as rows_covariance
from gough_pin.kinematics.workspace_sampling import random_feasible_poses
from gough_pin.measurement.device_truth import DeviceTruth
from gough_pin.measurement.devices import PointsDevice, PoseDevice
from gough_pin.measurement.prior import default_prior_std
from gough_pin.measurement.simulation import NoiseModel


def device_covariance(platform, device, poses, noise, **options):
    """The planning covariance of ``device`` measuring ``poses`` (the forward fit's unknowns
    that ``options`` name)."""
    rows = DeviceRows(device_model(platform.geometry, device, **options), noise)
    return rows_covariance(rows, poses)


GEOMETRY = Path(__file__).resolve().parent / "geometries" / "paired_3_6.yaml"


@pytest.mark.slow
def test_predicted_std_matches_the_spread_of_real_fits():
    """Truths drawn from the prior, gaussian noise, the real Levenberg-Marquardt fit: the
    standardised errors (error / predicted std) have unit variance, parameter by parameter
    within the sampling error of 40 trials (a pose device in the known frame with encoder
    gains: no gauge, so the errors are comparable as they are)."""
    platform = gough_pin.load_platform(str(GEOMETRY))
    g = platform.geometry
    poses = random_feasible_poses(platform, 30, seed=4)
    noise = NoiseModel(position_m=2e-5, angle_rad=2e-5, reading_m=1e-5,
                       distribution="gaussian")
    device = PoseDevice()
    covariance = device_covariance(platform, device, poses, noise, encoder_gains=True,
                                   device_frame_unknown=False)
    std = np.sqrt(np.diag(covariance))[:42]
    prior = default_prior_std(g)
    rng = np.random.default_rng(11)
    errors = []
    for _ in range(40):
        true = g.parameter_vector() + rng.normal(size=42) * prior
        gains = rng.normal(size=6) * 1e-3  # the forward fit's gain prior (DEFAULT_GAIN_STD)
        truth = DeviceTruth(geometry=g.with_parameters(true), device=device, gains=gains)
        readings, measured = simulate_measurements(truth, platform.inverse_kinematics(poses),
                                                   poses, noise, rng)
        fit = forward_identify(g, device, readings, measured, noise,
                               device_frame_unknown=False, encoder_gains=True)
        errors.append((fit.geometry.parameter_vector() - true) / std)
    z2 = np.asarray(errors) ** 2
    # 40 x 42 standardised errors: the mean square is 1 within a few percent
    assert 0.85 < z2.mean() < 1.15
    # the prediction is not the prior: the data shrink the std of most parameters
    assert np.median(std / prior) < 0.9


def test_unknown_frame_covariance_is_the_fit_s(tmp_path):
    """With an unknown tracker frame (gauge fixed by the prior) the prediction at the drawing
    is the covariance the fit reports at its estimate, to the linearisation's accuracy."""
    platform = gough_pin.load_platform(str(GEOMETRY))
    g = platform.geometry
    radius = 0.8 * float(np.linalg.norm(g.platform_anchors[:, :2], axis=1).max())
    targets = np.array([[radius * np.cos(a), radius * np.sin(a), 0.03]
                        for a in np.radians([0, 120, 240])])
    device = PointsDevice(targets)
    poses = random_feasible_poses(platform, 20, seed=2)
    noise = NoiseModel(distribution="gaussian")
    predicted = device_covariance(platform, device, poses, noise)
    rng = np.random.default_rng(0)
    truth = DeviceTruth(geometry=g, device=device, gains=np.zeros(6))
    readings, measured = simulate_measurements(truth, platform.inverse_kinematics(poses),
                                               poses, noise, rng)
    fit = forward_identify(g, device, readings, measured, noise)
    ratio = np.sqrt(np.diag(predicted)) / fit.std
    assert predicted.shape == fit.covariance.shape
    assert np.all(np.abs(ratio - 1) < 0.02), ratio


def _targets(folder: Path) -> Path:
    g = gough_pin.load_platform(str(GEOMETRY)).geometry
    radius = 0.8 * float(np.linalg.norm(g.platform_anchors[:, :2], axis=1).max())
    path = folder / "targets.yaml"
    path.write_text(yaml.safe_dump({"targets": [
        [float(radius * np.cos(a)), float(radius * np.sin(a)), 0.03]
        for a in np.radians([0, 120, 240])]}))
    return path


def test_accuracy_with_a_device_falls_with_n_and_repeats(tmp_path, capsys):
    """``accuracy --device points``: the forward-method prediction of each N's device plan;
    more poses never predict worse (same candidates, D-optimal plans)."""
    out = tmp_path / "acc.json"
    assert main(["accuracy", "--urdf", str(GEOMETRY), "--counts", "10:20:5", "--candidates",
                 "random:60", "--device", "points", "--targets", str(_targets(tmp_path)),
                 "--out", str(out)]) == 0
    curve = json.loads(out.read_text())
    assert curve["device"] == "points"
    stds = [row["mean_parameter_std_m"] for row in curve["repeats"]]
    assert [row["n_poses"] for row in curve["repeats"]] == [10, 15, 20]
    assert all(later <= earlier * (1 + 1e-9) for earlier, later in zip(stds, stds[1:]))
    assert main(["accuracy", "--urdf", str(GEOMETRY), "--device", "points", "--targets",
                 str(tmp_path / "targets.yaml"), "--criterion", "A", "--out",
                 str(tmp_path / "a.json")]) == 2
    assert "--criterion A" in capsys.readouterr().err


def test_compare_with_a_device_refuses_what_a_device_plan_cannot_do(tmp_path, capsys):
    base = ["compare", "--urdf", str(GEOMETRY), "-n", "10", "--candidates", "random:40",
            "--trials", "2", "--device", "pose", "--device-frame", "unknown",
            "--out", str(tmp_path / "c.json")]
    for methods in ("sqp", "convex-detmax:A", "detmax@per-leg"):
        assert main([*base, "--methods", methods]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "measuring device" in err[0]
    assert main([*base, "--methods", "random,detmax"]) == 0
    rows = json.loads((tmp_path / "c.json").read_text())["rows"]
    assert [row["method"] for row in rows] == ["random", "detmax"]
    assert all(np.isfinite(row["mc_mean_m"]) for row in rows)
