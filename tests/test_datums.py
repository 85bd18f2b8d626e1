"""Customer datums: a calibrated geometry (gauge frames) re-expressed in the customer's base and
platform frames by registering tracker-measured datum nests.

The simulated truth's customer frames differ from the drawing's by known transforms, and the
calibrated geometry sits in a gauge frame that differs from both; the tracker (its own frame)
measures the nests with noise.  The re-expressed geometry must match the truth in the
customer's frames within k = 3 of the predicted registration uncertainty, and a Monte Carlo
checks that prediction; bad inputs fail with one-line errors naming what is wrong."""

from __future__ import annotations

import json
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml
from hexapods import scaled, telescope

import gough_pin
from gough_pin.calibration.datums import (
    NestMeasurements,
    customer_frames,
    read_datums,
    read_nest_measurements,
    register,
)
from gough_pin.cli import main
from gough_pin.errors import MeasurementError
from gough_pin.kinematics.geometry import Geometry
from gough_pin.pose import euler_from_rotation, rotation_matrices

NOISE_M = 2e-5


def _transform(seed: int, size: float) -> np.ndarray:
    rng = np.random.default_rng(seed)
    motion = pin.exp6(np.r_[rng.uniform(-1, 1, 3) * size, rng.uniform(-0.5, 0.5, 3)])
    return motion.homogeneous


def _apply(t: np.ndarray, points: np.ndarray) -> np.ndarray:
    return np.asarray(points) @ t[:3, :3].T + t[:3, 3]


def _pose_matrix(pose: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = rotation_matrices(pose[None, 3:])[0]
    out[:3, 3] = pose[:3]
    return out


def _as_pose(matrix: np.ndarray) -> np.ndarray:
    return np.concatenate([matrix[:3, 3], euler_from_rotation(matrix[None, :3, :3])[0]])


class Scene:
    """A truth (drawing frames), its customer frames, a gauge frame for the calibration, a
    tracker frame and datum nests (customer frames)."""

    def __init__(self, truth: Geometry, seed: int = 0) -> None:
        s = truth.length_scale_m
        self.truth = truth
        self.customer_from_drawing_base = _transform(seed + 1, 0.3 * s)
        self.customer_from_drawing_platform = _transform(seed + 2, 0.1 * s)
        gauge_from_drawing_base = _transform(seed + 3, 0.01 * s)
        gauge_from_drawing_platform = _transform(seed + 4, 0.01 * s)
        self.device_from_gauge = _transform(seed + 5, 2.0 * s)
        home = _pose_matrix(truth.home_pose)
        self.gauge = replace(
            truth, base_anchors=_apply(gauge_from_drawing_base, truth.base_anchors),
            platform_anchors=_apply(gauge_from_drawing_platform, truth.platform_anchors),
            home_pose=_as_pose(gauge_from_drawing_base @ home
                               @ np.linalg.inv(gauge_from_drawing_platform)))
        radius_base = float(np.linalg.norm(truth.base_anchors[:, :2], axis=1).max())
        radius_top = float(np.linalg.norm(truth.platform_anchors[:, :2], axis=1).max())
        angles = np.radians([10.0, 130.0, 250.0, 300.0])
        ring = np.stack([np.cos(angles), np.sin(angles), np.zeros(4)], axis=1)
        self.datums = {
            "base": {f"B{k + 1}": _apply(self.customer_from_drawing_base,
                                         1.1 * radius_base * ring[k] + [0, 0, 0.01 * s])
                     for k in range(4)},
            "platform": {f"P{k + 1}": _apply(self.customer_from_drawing_platform,
                                             0.9 * radius_top * ring[k] + [0, 0, 0.02 * s])
                         for k in range(3)},
        }
        # where the nests are in the gauge base frame, platform at home
        self.gauge_from_customer_base = gauge_from_drawing_base @ np.linalg.inv(
            self.customer_from_drawing_base)
        home_gauge = _pose_matrix(self.gauge.home_pose)
        self.gauge_from_customer_platform_world = home_gauge @ gauge_from_drawing_platform @ \
            np.linalg.inv(self.customer_from_drawing_platform)

    def nests(self, rng: np.random.Generator, noise_m: float = NOISE_M) -> NestMeasurements:
        points = {}
        for frame, transform in (("base", self.gauge_from_customer_base),
                                 ("platform", self.gauge_from_customer_platform_world)):
            points[frame] = {
                name: _apply(self.device_from_gauge, _apply(transform, d))
                + rng.normal(0.0, noise_m, 3) for name, d in self.datums[frame].items()}
        return NestMeasurements(points, None)

    def expected(self) -> tuple[np.ndarray, np.ndarray]:
        return (_apply(self.customer_from_drawing_base, self.truth.base_anchors),
                _apply(self.customer_from_drawing_platform, self.truth.platform_anchors))


@pytest.mark.parametrize("truth", [telescope(), scaled(0.1)], ids=["telescope", "small"])
def test_registration_recovers_the_truth_in_the_customer_frames(truth: Geometry) -> None:
    scene = Scene(truth, seed=3)
    result = customer_frames(scene.gauge, scene.device_from_gauge, scene.datums,
                             scene.nests(np.random.default_rng(0)), NOISE_M)
    base, top = scene.expected()
    for found, expected, std in ((result.geometry.base_anchors, base, result.base_anchor_std_m),
                                 (result.geometry.platform_anchors, top,
                                  result.platform_anchor_std_m)):
        assert np.all(np.abs(found - expected) <= 3 * std), np.abs(found - expected) / std
    # frame-free parameters untouched; the home pose consistent with the anchors
    assert np.array_equal(result.geometry.leg_offsets, truth.leg_offsets)
    customer = gough_pin.Platform.from_geometry(result.geometry)
    readings = gough_pin.Platform.from_geometry(truth).inverse_kinematics(truth.home_pose)
    assert np.abs(customer.inverse_kinematics(result.geometry.home_pose) - readings).max() \
        < 1e-9 * truth.length_scale_m
    report = result.as_dict()
    assert set(report["base"]["residual_norm_m"]) == {"B1", "B2", "B3", "B4"}
    assert report["base"]["rms_m"] < 4 * NOISE_M


def test_predicted_uncertainty_matches_a_monte_carlo() -> None:
    """400 seeded nest sets: the anchors' error spread is the predicted one (within 15 %), and
    the errors normalised by it stay within k = 4.5 (a scan over every component)."""
    scene = Scene(telescope(), seed=7)
    base, top = scene.expected()
    errors, stds = [], None
    for trial in range(400):
        result = customer_frames(scene.gauge, scene.device_from_gauge, scene.datums,
                                 scene.nests(np.random.default_rng(100 + trial)), NOISE_M)
        errors.append(np.concatenate([(result.geometry.base_anchors - base).ravel(),
                                      (result.geometry.platform_anchors - top).ravel()]))
        stds = np.concatenate([result.base_anchor_std_m.ravel(),
                               result.platform_anchor_std_m.ravel()])
    errors = np.array(errors)
    ratio = errors.std(axis=0) / stds
    assert np.all((ratio > 0.85) & (ratio < 1.15)), ratio
    assert np.abs(errors / stds).max() < 4.5


def test_register_against_closed_form() -> None:
    """An exact transform is recovered to round-off; residuals are zero."""
    rng = np.random.default_rng(4)
    t = _transform(9, 1.0)
    datums = rng.normal(size=(5, 3))
    reg = register(datums, _apply(t, datums), 1e-5)
    assert np.abs(reg.matrix - t).max() < 1e-12
    assert np.abs(reg.residuals_m).max() < 1e-12


@pytest.mark.parametrize("datums, match", [
    (np.array([[0, 0, 0], [1, 0, 0.0]]), "at least 3 nests"),
    (np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0.0], [3, 0, 1e-6]]), "collinear"),
])
def test_bad_nest_sets_are_refused(datums: np.ndarray, match: str) -> None:
    with pytest.raises(MeasurementError, match=match):
        register(datums, datums, 1e-5)


def _files(tmp_path: Path, scene: Scene, drop: str | None = None, extra: bool = False
           ) -> tuple[Path, Path]:
    datums = tmp_path / "datums.yaml"
    datums.write_text(yaml.safe_dump({f: {n: p.tolist() for n, p in t.items()}
                                      for f, t in scene.datums.items()}))
    nests = scene.nests(np.random.default_rng(1))
    lines = ["frame,name,x,y,z"]
    for frame, table in nests.points.items():
        for name, p in table.items():
            if name != drop:
                lines.append(f"{frame},{name}," + ",".join(repr(float(v)) for v in p))
    if extra:
        lines.append("base,B9,0,0,0")
    measured = tmp_path / "nests.csv"
    measured.write_text("\n".join(lines) + "\n")
    return datums, measured


def test_cli_writes_the_geometry_in_the_customer_frames(tmp_path: Path) -> None:
    scene = Scene(telescope(), seed=3)
    model = tmp_path / "cal.yaml"
    scene.gauge.to_yaml(model)
    device = tmp_path / "cal.device.yaml"
    device.write_text(yaml.safe_dump({"device": "pose",
                                      "device_from_base": scene.device_from_gauge.tolist()}))
    datums, nests = _files(tmp_path, scene)
    out = tmp_path / "customer.yaml"
    assert main(["datums", "--model", str(model), "--device-file", str(device), "--datums",
                 str(datums), "--nests", str(nests), "--nest-noise", str(NOISE_M), "--out",
                 str(out)]) == 0
    written = Geometry.from_yaml(out)
    report = json.loads(out.with_name("customer.datums.json").read_text())
    base, _ = scene.expected()
    std = np.array(report["base_anchor_registration_std_m"])
    assert np.all(np.abs(written.base_anchors - base) <= 3 * std)


@pytest.mark.parametrize("drop, extra, match", [
    ("B2", False, None),          # 3 base nests left: fine
    ("P1", False, "platform: 2 nest"),
    (None, True, r"\['B9'\] were measured but are not in the datums"),
])
def test_cli_bad_nests_give_one_line(tmp_path: Path, capsys, drop, extra, match) -> None:
    scene = Scene(telescope(), seed=3)
    model = tmp_path / "cal.yaml"
    scene.gauge.to_yaml(model)
    device = tmp_path / "cal.device.yaml"
    device.write_text(yaml.safe_dump({"device": "pose",
                                      "device_from_base": scene.device_from_gauge.tolist()}))
    datums, nests = _files(tmp_path, scene, drop=drop, extra=extra)
    code = main(["datums", "--model", str(model), "--device-file", str(device), "--datums",
                 str(datums), "--nests", str(nests), "--nest-noise", str(NOISE_M), "--out",
                 str(tmp_path / "c.yaml")])
    if match is None:
        assert code == 0
        return
    err = capsys.readouterr().err.strip()
    assert code == 2 and "\n" not in err
    assert re.search(match, err), err
    assert not (tmp_path / "c.yaml").exists()


def test_datums_file_errors(tmp_path: Path) -> None:
    bad = tmp_path / "d.yaml"
    bad.write_text("base: {B1: [0, 0]}\nplatform: {}\n")
    with pytest.raises(MeasurementError, match="base nest 'B1' must be"):
        read_datums(bad)
    bad.write_text("platform: {}\n")
    with pytest.raises(MeasurementError, match="expected the keys 'base' and"):
        read_datums(bad)
    csv = tmp_path / "n.csv"
    csv.write_text("frame,name,x,y\nbase,B1,0,0\n")
    with pytest.raises(MeasurementError, match=r"missing column\(s\) \['z'\]"):
        read_nest_measurements(csv)


def test_pose_device_registered_to_base_datums_only(tmp_path: Path) -> None:
    """No platform datums: the base (and the device frame) go to the customer's base frame,
    the platform frame stays; the device maps customer base points where it mapped gauge ones."""
    scene = Scene(telescope(), seed=5)
    scene.datums = {"base": scene.datums["base"], "platform": {}}
    nests = scene.nests(np.random.default_rng(2))
    result = customer_frames(scene.gauge, scene.device_from_gauge, scene.datums, nests, NOISE_M)
    base, _ = scene.expected()
    assert np.all(np.abs(result.geometry.base_anchors - base) <= 3 * result.base_anchor_std_m)
    assert np.array_equal(result.geometry.platform_anchors, scene.gauge.platform_anchors)
    points = scene.gauge.base_anchors
    in_device = _apply(scene.device_from_gauge, points)
    via_customer = _apply(result.device_from_base, result.base.to_customer(points))
    assert np.abs(in_device - via_customer).max() < 1e-12 * scene.truth.length_scale_m * 1e3
    model = tmp_path / "cal.yaml"
    scene.gauge.to_yaml(model)
    (tmp_path / "cal.device.yaml").write_text(yaml.safe_dump(
        {"device": "pose", "device_from_base": scene.device_from_gauge.tolist()}))
    datums = tmp_path / "datums.yaml"
    datums.write_text(yaml.safe_dump({"base": {n: p.tolist()
                                               for n, p in scene.datums["base"].items()}}))
    measured = tmp_path / "nests.csv"
    measured.write_text("frame,name,x,y,z\n" + "".join(
        f"base,{n}," + ",".join(repr(float(v)) for v in p) + "\n"
        for n, p in nests.points["base"].items()))
    out = tmp_path / "customer.yaml"
    assert main(["datums", "--model", str(model), "--datums", str(datums), "--nests",
                 str(measured), "--nest-noise", str(NOISE_M), "--out", str(out)]) == 0
    device = yaml.safe_load((tmp_path / "customer.device.yaml").read_text())
    assert np.abs(np.array(device["device_from_base"]) - result.device_from_base).max() < 1e-12


def test_round_trip_forward_calibration_then_datums(tmp_path: Path) -> None:
    """Simulated truth -> tracker calibration (points device, unknown tracker frame) -> datum
    nests measured by the same tracker -> ``gough-pin datums``: the anchors in the customer's
    frames lie within k = 3 of the combined 1σ (calibration + registration, per anchor norm;
    an estimate: the two are taken as independent)."""
    from gough_pin.measurement.instruments import read_device

    targets = tmp_path / "targets.yaml"
    targets.write_text("targets: [[0.05, 0.0, 0.02], [-0.03, 0.05, 0.02], "
                       "[-0.03, -0.05, 0.03]]\n")
    plan_file, measured = tmp_path / "plan.json", tmp_path / "m.csv"
    assert main(["plan", "-n", "20", "--out", str(plan_file)]) == 0
    assert main(["simulate", "--plan", str(plan_file), "--device", "points", "--targets",
                 str(targets), "--trials", "2", "--measurements-out", str(measured),
                 "--out", str(tmp_path / "s.json")]) == 0
    cal = tmp_path / "cal.urdf"
    assert main(["calibrate", "--device", "points", "--targets", str(targets),
                 "--measurements", str(measured), "--out", str(cal)]) == 0
    truth = Geometry.from_yaml(tmp_path / "m.truth.yaml")
    tracker = read_device(tmp_path / "m.truth.device.yaml").device_from_base
    calibrated = gough_pin.load_platform(cal).geometry
    s = truth.length_scale_m
    customer_base, customer_platform = _transform(21, 0.3 * s), _transform(22, 0.1 * s)
    rng = np.random.default_rng(8)
    base_points = truth.base_anchors * 1.2 + [0, 0, 0.01 * s]
    platform_points = truth.platform_anchors[::2] * 0.8 + [0, 0, 0.02 * s]
    readings = gough_pin.Platform.from_geometry(calibrated).inverse_kinematics(
        calibrated.home_pose)
    pose = _pose_matrix(gough_pin.Platform.from_geometry(truth).forward_kinematics(readings))
    datums = {"base": {f"B{k}": p for k, p in enumerate(_apply(customer_base, base_points))},
              "platform": {f"P{k}": p for k, p in enumerate(_apply(customer_platform,
                                                                   platform_points))}}
    (tmp_path / "datums.yaml").write_text(yaml.safe_dump(
        {f: {n: p.tolist() for n, p in t.items()} for f, t in datums.items()}))
    seen = {"base": _apply(tracker, base_points),
            "platform": _apply(tracker, _apply(pose, platform_points))}
    lines = ["frame,name,x,y,z"] + [
        f"{frame},{frame[0].upper()}{k}," + ",".join(repr(float(v)) for v in
                                                    p + rng.normal(0, NOISE_M, 3))
        for frame in ("base", "platform") for k, p in enumerate(seen[frame])]
    (tmp_path / "nests.csv").write_text("\n".join(lines) + "\n")
    out = tmp_path / "customer.yaml"
    assert main(["datums", "--model", str(cal), "--datums", str(tmp_path / "datums.yaml"),
                 "--nests", str(tmp_path / "nests.csv"), "--nest-noise", str(NOISE_M),
                 "--out", str(out)]) == 0
    found = Geometry.from_yaml(out)
    report = json.loads(out.with_name("customer.datums.json").read_text())
    cal_report = json.loads(cal.with_name("cal.report.json").read_text())
    std = dict(zip(cal_report["unknowns"], cal_report["std"]))
    for key, frame, customer in (("a", "base", customer_base),
                                 ("b", "platform", customer_platform)):
        expected = _apply(customer, getattr(truth, f"{frame}_anchors"))
        registration = np.array(report[f"{frame}_anchor_registration_std_m"])
        for i in range(6):
            calibration = np.array([std[f"{key}{i + 1}_{c}"] for c in "xyz"])
            bound = 3 * np.sqrt(np.sum(calibration ** 2) + np.sum(registration[i] ** 2))
            error = np.linalg.norm(getattr(found, f"{frame}_anchors")[i] - expected[i])
            assert error <= bound, (frame, i, error, bound)
