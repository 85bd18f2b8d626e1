"""Write back into the user's model: a calibration of an imported foreign URDF also writes the
user's URDF with calibrated joint origins (``X.user.urdf`` + ``X.user.closures.yaml``).

Checked on both foreign conventions of ``tests/foreign_models.py``: the written URDF,
re-imported by the importer (its own closed-chain solver), has the calibrated geometry to
1e-9 relative; the user's closed chain, posed by its solver at the calibrated geometry's
closed-form readings, closes at poses all over the workspace (an independent check: closed
form against the user's Pinocchio model); and the XML differs from the user's only in joint
origins (and the documented axis of a revolute carrying the platform link)."""

from __future__ import annotations

import warnings
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import numpy as np
import pytest
from foreign_models import MODELS, write_model

import gough_pin
from gough_pin.cli import main
from gough_pin.errors import UrdfConventionError
from gough_pin.kinematics.geometry import Geometry
from gough_pin.kinematics.model_import import import_urdf
from gough_pin.kinematics.model_import.write_back import user_urdf_text
from gough_pin.kinematics.workspace_sampling import random_feasible_poses

NAMES = list(MODELS)


def _relative_error(found: np.ndarray, expected: np.ndarray) -> float:
    return float(np.abs(found - expected).max() / np.abs(expected).max())


def _measurements(platform: gough_pin.Platform, truth: Geometry, path: Path, seed: int) -> None:
    """A measurement CSV of ``truth`` at 40 feasible poses of ``platform`` with Gaussian
    noise of the CLI's figures (position 1e-5 m, angles 0.01 deg, readings 1e-5 m)."""
    rng = np.random.default_rng(seed)
    poses = random_feasible_poses(platform, 40, seed=seed)
    readings = gough_pin.Platform.from_geometry(truth).inverse_kinematics(poses)
    noisy = poses + rng.normal(0.0, 1.0, poses.shape) * np.r_[[1e-5] * 3,
                                                              [np.radians(0.01)] * 3]
    noisy_readings = readings + rng.normal(0.0, 1e-5, readings.shape)
    header = "x,y,z,q1,q2,q3," + ",".join(f"L{k}" for k in range(1, 7))
    rows = [",".join(repr(float(v)) for v in row) for row in np.hstack([noisy, noisy_readings])]
    path.write_text(header + "\n" + "\n".join(rows) + "\n", encoding="utf-8")


def _without(element: ElementTree.Element, tags: tuple[str, ...]) -> str:
    copy = ElementTree.fromstring(ElementTree.tostring(element))
    for tag in tags:
        for child in copy.findall(tag):
            copy.remove(child)
    return ElementTree.tostring(copy, encoding="unicode")


FORWARD = ["--device", "pose", "--device-frame", "unknown"]  # the forward method's writer


@pytest.mark.parametrize("name, device", [(n, []) for n in NAMES] + [("leg_chain", FORWARD)],
                         ids=[*NAMES, "forward-pose-device"])
def test_calibration_written_back_into_user_urdf(tmp_path: Path, name: str,
                                                 device: list[str]) -> None:
    urdf = write_model(MODELS[name](), tmp_path / name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        platform = gough_pin.load_platform(urdf)
    nominal = platform.geometry
    rng = np.random.default_rng(11)
    scale = nominal.length_scale_m
    truth = nominal.with_parameters(nominal.parameter_vector()
                                    + rng.uniform(-1.0, 1.0, 42) * 2e-3 * scale)
    csv = tmp_path / "measured.csv"
    _measurements(platform, truth, csv, seed=5)
    out = urdf.parent / "cal.urdf"
    assert main(["calibrate", "--urdf", str(urdf), "--measurements", str(csv), "--out",
                 str(out), "--distribution", "gaussian", *device]) == 0
    calibrated = Geometry.from_yaml(urdf.parent / "cal.yaml")
    assert np.abs(calibrated.parameter_vector() - nominal.parameter_vector()).max() > \
        1e-4 * scale, "the calibration moved nothing: the test would prove nothing"
    user = urdf.parent / "cal.user.urdf"
    assert (urdf.parent / "cal.user.closures.yaml").read_text() == \
        urdf.with_name("hexapod.closures.yaml").read_text()
    back = import_urdf(user)
    assert back.warnings == ()
    for key in ("base_anchors", "platform_anchors", "leg_offsets", "reading_range"):
        assert _relative_error(getattr(back.geometry, key), getattr(calibrated, key)) < 1e-9, key

    # independent: the user's chain closes at the calibrated closed-form readings
    poses = random_feasible_poses(gough_pin.Platform.from_geometry(calibrated), 6, seed=2)
    readings = gough_pin.Platform.from_geometry(calibrated).inverse_kinematics(poses)
    for pose, reading in zip(poses, readings):
        back.configuration(pose, reading)  # raises if the closures cannot be met

    # XML: only joint origins differ (and the axis of a revolute carrying the platform link)
    original = ElementTree.parse(urdf).getroot()
    written = ElementTree.parse(user).getroot()
    assert [(e.tag, e.get("name")) for e in original] == [(e.tag, e.get("name")) for e in written]
    moved_origins, moved_axes = 0, []
    for before, after in zip(original, written):
        if before.tag != "joint":
            assert ElementTree.tostring(before) == ElementTree.tostring(after), before.get("name")
            continue
        assert _without(before, ("origin", "axis")) == _without(after, ("origin", "axis"))
        moved_origins += before.find("origin").attrib != after.find("origin").attrib
        axis_before, axis_after = before.find("axis"), after.find("axis")
        if axis_before is not None and axis_before.attrib != axis_after.attrib:
            moved_axes.append(after.find("child").get("link"))
    assert moved_origins >= 12
    assert set(moved_axes) <= {back.platform_frame}, moved_axes


def test_a_nominal_write_back_changes_nothing_that_matters(tmp_path: Path) -> None:
    """Writing the nominal geometry back reproduces the user's origins to rounding."""
    urdf = write_model(MODELS["leg_chain"](), tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        imported = import_urdf(urdf)
    written = ElementTree.fromstring(user_urdf_text(imported, imported.geometry))
    for before, after in zip(ElementTree.parse(urdf).getroot().iter("joint"),
                             written.iter("joint")):
        for key in ("xyz", "rpy"):
            old = np.array(before.find("origin").get(key).split(), dtype=float)
            new = np.array(after.find("origin").get(key).split(), dtype=float)
            assert np.abs(old - new).max() < 1e-9, (before.get("name"), key)


def test_a_leg_running_against_the_tree_is_refused_by_name(tmp_path: Path) -> None:
    urdf = write_model(MODELS["leg_chain"](), tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        imported = import_urdf(urdf)
    chain = imported.topology.legs[0]
    edge = next(e for e in chain if e.kind == "revolute")
    reversed_chain = tuple(type(e)(e.kind, e.index, e is not edge and e.forward) for e in chain)
    legs = (reversed_chain,) + imported.topology.legs[1:]
    object.__setattr__(imported.topology, "legs", legs)
    with pytest.raises(UrdfConventionError, match=r"joint '.*' has its child on the base side"):
        user_urdf_text(imported, imported.geometry)
