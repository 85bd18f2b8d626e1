"""Bring your own model: foreign URDFs (``tests/foreign_models.py``) imported, checked against
the geometry they were built from, loaded, posed, planned and viewed; bad models refused with
the element named."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml
from foreign_models import (
    FOREIGN_DIR,
    MODELS,
    _home_legs,
    _rotation,
    leg_chain_model,
    write_model,
)

import gough_pin
from gough_pin.cli import main
from gough_pin.design.planner import plan
from gough_pin.errors import UrdfConventionError
from gough_pin.kinematics.geometry import Geometry
from gough_pin.kinematics.model_import import ImportWarning, import_urdf, read_closures
from gough_pin.kinematics.model_import.closed_chain import frame_id
from gough_pin.kinematics.model_import.meshes import resolve_mesh
from gough_pin.kinematics.workspace_sampling import random_feasible_poses
from gough_pin.pose import rotation_matrices

NAMES = list(MODELS)
TOLERANCE_M = 1e-6


def _urdf(name: str) -> Path:
    return FOREIGN_DIR / name / "hexapod.urdf"


def _written(tmp_path: Path, name: str, edit=None, closures_edit=None) -> Path:
    """A copy of foreign model ``name`` under ``tmp_path``, its URDF text and closures
    mapping passed through ``edit`` / ``closures_edit``."""
    model = MODELS[name]()
    urdf = write_model(model, tmp_path / name)
    if edit is not None:
        text = edit(urdf.read_text())
        assert text != model.urdf_text, "the edit changed nothing"
        urdf.write_text(text)
    if closures_edit is not None:
        side = urdf.with_name("hexapod.closures.yaml")
        side.write_text(yaml.safe_dump(closures_edit(yaml.safe_load(side.read_text()))))
    return urdf


def _lengths_at_limits(g: Geometry) -> np.ndarray:
    """Leg lengths at both reading limits: what the drawing fixes whatever the reading zero."""
    return g.leg_offsets[:, None] + g.reading_range[None, :]


def test_committed_foreign_models_match_their_builders(tmp_path):
    for name, build in MODELS.items():
        fresh = write_model(build(), tmp_path / name)
        for path in fresh.parent.rglob("*"):
            if path.is_file():
                committed = FOREIGN_DIR / name / path.relative_to(fresh.parent)
                assert committed.read_text() == path.read_text(), committed


@pytest.mark.parametrize("name", NAMES)
def test_import_recovers_the_geometry_the_model_was_built_from(name):
    truth = MODELS[name]().geometry
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a clean model imports without a warning
        imported = import_urdf(_urdf(name))
    g = imported.geometry
    assert np.abs(g.base_anchors - truth.base_anchors).max() < TOLERANCE_M
    assert np.abs(g.platform_anchors - truth.platform_anchors).max() < TOLERANCE_M
    assert np.abs(_lengths_at_limits(g) - _lengths_at_limits(truth)).max() < TOLERANCE_M
    assert all(leg.prismatic_sign == 1.0 for leg in imported.legs)


def test_whole_length_and_stroke_only_prismatic_joints_give_their_own_offsets():
    chain, cad = (import_urdf(_urdf(n)).geometry for n in ("leg_chain", "cad_export"))
    # whole length: the reading is the ball-to-universal distance, the offset is zero
    assert np.abs(chain.leg_offsets).max() < TOLERANCE_M
    assert chain.reading_range[0] == pytest.approx(0.6)
    # stroke only, zero at the CAD's home: the offset is the home leg length
    cad_truth = MODELS["cad_export"]().geometry
    assert cad.reading_range[0] < 0 < cad.reading_range[1]
    assert cad.leg_offsets == pytest.approx(cad_truth.leg_offsets, abs=TOLERANCE_M)


@pytest.mark.parametrize("name", NAMES)
def test_the_users_model_is_posed_by_its_own_closures(name):
    """Independent check of the identified geometry: the user's Pinocchio model, with its
    prismatic joints at our closed-form IK readings and its closures solved, puts the platform
    link at the pose and every closure shut."""
    platform = gough_pin.load_platform(_urdf(name))
    imported = platform.imported
    assert imported is not None and imported.urdf_path == _urdf(name)
    model, data = imported.model, imported.model.createData()
    poses = random_feasible_poses(platform, 5, seed=3)
    for pose in poses:
        readings = platform.inverse_kinematics(pose)
        q = imported.configuration(pose, readings)
        pin.framesForwardKinematics(model, data, q)
        placement = data.oMf[frame_id(model, imported.platform_frame)]
        assert np.abs(placement.translation - pose[:3]).max() < TOLERANCE_M
        assert np.abs(placement.rotation - rotation_matrices(pose[None, 3:])[0]).max() < 1e-6
        for leg, reading in zip(imported.legs, readings):
            joint = model.joints[model.getJointId(leg.prismatic_joint)]
            assert q[joint.idx_q] == pytest.approx(reading, abs=1e-12)
        assert max(e[0] for e in imported.chain.closure_errors(q)) < TOLERANCE_M
        # and our forward kinematics from those readings finds the same pose
        assert np.abs(platform.forward_kinematics(readings, guess=pose) - pose).max() < 1e-9


@pytest.mark.parametrize("name", NAMES)
def test_import_command_writes_a_commented_geometry_that_loads(name, tmp_path, capsys):
    out = tmp_path / "imported.yaml"
    assert main(["import", "--urdf", str(_urdf(name)), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "leg 6: prismatic" in printed and str(out) in printed
    text = out.read_text()
    assert "# leg 1: universal joint of revolutes" in text
    assert "reading_range:" in text and "# the prismatic joints' limits" in text
    loaded = Geometry.from_yaml(out)
    assert loaded.allclose(import_urdf(_urdf(name)).geometry, atol=0)
    # the geometry file then drives every command, like any other
    assert main(["summary", "--urdf", str(out)]) == 0


@pytest.mark.parametrize("name", NAMES)
def test_imported_models_are_planned(name, tmp_path):
    platform = gough_pin.load_platform(_urdf(name))
    result = plan(platform, 12, seed=0)
    assert len(result.poses) == 12 and platform.is_feasible(result.poses).all()
    assert result.certificate.efficiency_bound > 0.999  # the relaxation is certified
    assert result.certificate.exact_efficiency_bound > 0.7
    out = tmp_path / "plan.json"
    assert main(["plan", "--urdf", str(_urdf(name)), "-n", "12", "--out", str(out)]) == 0
    assert json.loads(out.read_text())["provenance"]["platform"] == str(_urdf(name))


def test_gepetto_closure_types_and_motor_names_are_read():
    closures = read_closures(FOREIGN_DIR / "cad_export" / "hexapod.closures.yaml")
    assert {c.kind for c in closures.closures} == {"6d"}
    chain = read_closures(FOREIGN_DIR / "leg_chain" / "hexapod.closures.yaml")
    assert chain.actuated_joints == tuple(f"pied{n}_verin" for n in range(1, 7))


def test_motor_names_number_the_legs(tmp_path):
    order = [4, 1, 2, 3, 6, 5]
    urdf = _written(tmp_path, "leg_chain", closures_edit=lambda c: {
        **c, "name_mot": [f"pied{n}_verin" for n in order]})
    g = import_urdf(urdf).geometry
    truth = leg_chain_model().geometry
    assert np.abs(g.base_anchors - truth.base_anchors[[n - 1 for n in order]]).max() < 1e-9


def test_platform_link_can_be_named_and_overrides_apply(tmp_path):
    urdf = _written(tmp_path, "leg_chain", closures_edit=lambda c: {
        **c, "platform": "plateau", "leg_diameter": 0.025,
        "joint_limits_deg": {"base": 35.0, "platform": 45.0}})
    g = import_urdf(urdf).geometry
    assert g.leg_diameter == 0.025
    assert np.degrees(g.joint_limits_rad) == pytest.approx([35.0, 45.0])


def test_nearly_meeting_axes_are_accepted_and_their_gap_reported(tmp_path):
    """Shift leg 3's second universal-joint axis by 20 um along the leg (the two axes'
    common perpendicular): the axes are then 20 um apart, the centre is midway, 10 um from
    each (the least-squares point of two skew lines)."""
    truth = leg_chain_model().geometry
    _, _, units, _ = _home_legs(truth)
    shift_m = 2e-5
    local = _rotation(13).T @ units[2] * shift_m  # in the first cardan link's frame

    def shift(text):
        before = '<joint name="pied3_rot_b" type="revolute">\n    <origin xyz="0.0 0.0 0.0"'
        assert before in text
        moved = " ".join(repr(float(v)) for v in local)
        return text.replace(before, before.replace('xyz="0.0 0.0 0.0"', f'xyz="{moved}"'))

    with pytest.warns(ImportWarning, match=r"leg 3: base-side joint gap 1e-05 m \(accepted\)"):
        imported = import_urdf(_written(tmp_path, "leg_chain", edit=shift))
    assert imported.legs[2].base_centre.gap_m == pytest.approx(shift_m / 2, rel=1e-6)
    # midway along the perpendicular (which turns with the first axis' small angle at the
    # assembled configuration: hence 1 % of the shift, not round-off)
    expected = truth.base_anchors[2] + units[2] * shift_m / 2
    assert np.abs(imported.geometry.base_anchors[2] - expected).max() < 0.01 * shift_m


def test_axes_that_do_not_meet_are_refused_with_their_gap(tmp_path):
    def shift(text):
        before = '<joint name="pied3_rot_b" type="revolute">\n    <origin xyz="0.0 0.0 0.0"'
        return text.replace(before, before.replace('xyz="0.0 0.0 0.0"', 'xyz="0.05 0.0 0.0"'))

    with pytest.raises(UrdfConventionError, match=r"leg 3's base-side joint axes miss each "
                       r"other by 0\.0[0-9]+ m.*pied3_rot_a"):
        import_urdf(_written(tmp_path, "leg_chain", edit=shift))


def test_a_weld_mismatch_in_the_cad_file_is_reported_with_its_size(tmp_path):
    def open_weld(text):  # the CAD's weld frame of part 3 is 1 mm off
        start = text.index('<joint name="Top_Plate_weld_3"')
        origin = text.index('xyz="', start) + len('xyz="')
        x_end = text.index(" ", origin)
        x = float(text[origin:x_end])
        return text[:origin] + repr(x + 1e-3) + text[x_end:]

    with pytest.warns(ImportWarning, match=r"closure 2 \[Top_Plate_3, Top_Plate_closing_3\] "
                      r"\(6d\) is open by 0\.001 m"):
        imported = import_urdf(_written(tmp_path, "cad_export", edit=open_weld))
    truth = MODELS["cad_export"]().geometry
    moved = np.linalg.norm(imported.geometry.platform_anchors - truth.platform_anchors, axis=1)
    assert moved[2] == pytest.approx(1e-3, rel=1e-6)  # the closed mechanism's anchor
    assert np.delete(moved, 2).max() < TOLERANCE_M


def test_a_leg_that_is_not_u_p_s_is_refused(tmp_path):
    def weld_slider(text):
        return text.replace('<joint name="pied2_verin" type="prismatic">',
                            '<joint name="pied2_verin" type="fixed">')

    with pytest.raises(UrdfConventionError, match=r"has 0 prismatic joints"):
        import_urdf(_written(tmp_path, "leg_chain", edit=weld_slider))


def test_closures_that_cannot_be_assembled_are_refused(tmp_path):
    # a ball between the first cardan link (turning about an axis through a_2) and a point of
    # the base at another distance from that axis: no joint motion can close it
    urdf = _written(tmp_path, "leg_chain", closures_edit=lambda c: {
        **c, "closed_loop": c["closed_loop"] + [["pied2_croisillon", "capot"]],
        "type": "3d"})
    with pytest.raises(UrdfConventionError, match=r"cannot be assembled: closure 6 "
                       r"\[pied2_croisillon, capot\] stays"):
        import_urdf(urdf)


def test_bad_closure_files_are_refused_by_name(tmp_path):
    cases = [
        (lambda c: {**c, "type": "4d"}, r"type '4d'; expected 3d \(ball\) or 6d \(weld\)"),
        (lambda c: {**c, "closed_loop": [["nowhere", "plateau_rotule_2"]]},
         r"closure frame 'nowhere' is not a link or frame"),
        (lambda c: {**c, "colour": "red"}, r"unknown key\(s\) \['colour'\]"),
        (lambda c: {**c, "type": ["3d", "3d"]}, r"one per closure \(5\)"),
        (lambda c: {**c, "name_mot": ["pied1_verin"]}, r"'name_mot' lists \['pied1_verin'\]"),
    ]
    for k, (edit, message) in enumerate(cases):
        urdf = _written(tmp_path / str(k), "leg_chain", closures_edit=edit)
        with pytest.raises(UrdfConventionError, match=message):
            import_urdf(urdf)
    lonely = tmp_path / "lonely.urdf"
    lonely.write_text(MODELS["leg_chain"]().urdf_text)
    with pytest.raises(UrdfConventionError, match=r"closures file lonely.closures.yaml is "
                       "missing"):
        gough_pin.load_platform(lonely)


def test_different_stroke_limits_need_a_reading_range(tmp_path):
    def longer(text):
        start = text.index('<joint name="pied4_verin"')
        limit = text.index('upper="', start) + len('upper="')
        end = text.index('"', limit)
        return text[:limit] + repr(float(text[limit:end]) + 0.01) + text[end:]

    with pytest.raises(UrdfConventionError, match=r"limits differ.*give 'reading_range'"):
        import_urdf(_written(tmp_path / "a", "leg_chain", edit=longer))
    urdf = _written(tmp_path / "b", "leg_chain", edit=longer,
                    closures_edit=lambda c: {**c, "reading_range": [0.6, 0.78]})
    assert import_urdf(urdf).geometry.reading_range.tolist() == [0.6, 0.78]


def test_mesh_paths_are_resolved_from_packages_and_relative_paths(tmp_path):
    folder = FOREIGN_DIR / "leg_chain"
    assert resolve_mesh("package://hexa_description/meshes/socle.stl", folder) == \
        (folder / "hexa_description" / "meshes" / "socle.stl").resolve()
    assert resolve_mesh("meshes/plateau.obj", folder) == (folder / "meshes/plateau.obj").resolve()
    inside = folder / "hexa_description"  # a package folder given by its own name
    assert resolve_mesh("package://hexa_description/meshes/socle.stl", tmp_path,
                        [inside]) is not None
    assert resolve_mesh("package://hexa_description/nothing.stl", folder) is None


@pytest.mark.parametrize("factor", [0.01, 100.0])
def test_import_does_not_depend_on_the_model_size(factor, tmp_path):
    """The leg-chain model of a 100x smaller stage and of a 100x larger structure: tolerances
    are relative to the model, so both import to round-off."""
    from gough_pin.kinematics.geometry import reference_geometry

    truth = reference_geometry().scaled(factor)
    urdf = write_model(leg_chain_model(truth), tmp_path / "model")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        g = import_urdf(urdf).geometry
    scale = truth.length_scale_m
    assert np.abs(g.base_anchors - truth.base_anchors).max() < 1e-9 * scale
    assert np.abs(g.platform_anchors - truth.platform_anchors).max() < 1e-9 * scale
    assert np.abs(_lengths_at_limits(g) - _lengths_at_limits(truth)).max() < 1e-9 * scale
    gough_pin.Platform.from_geometry(g)  # and it loads (home feasible)


def test_a_prismatic_axis_pointing_down_the_leg_reads_with_its_sign(tmp_path):
    """Leg 2's slider axis flipped (and its limits with it): the joint coordinate is minus the
    reading; the geometry is the same and the user's model is posed with q = -L."""
    import re

    def flip(text):
        start = text.index('<joint name="pied2_verin"')
        end = text.index("</joint>", start)
        block = text[start:end]
        axis = re.search(r'<axis xyz="([^"]+)"/>', block)
        flipped_axis = " ".join(repr(-float(v)) for v in axis.group(1).split())
        limit = re.search(r'<limit lower="([^"]+)" upper="([^"]+)"', block)
        low, high = float(limit.group(1)), float(limit.group(2))
        block = block.replace(axis.group(0), f'<axis xyz="{flipped_axis}"/>').replace(
            limit.group(0), f'<limit lower="{-high!r}" upper="{-low!r}"')
        return text[:start] + block + text[end:]

    urdf = _written(tmp_path, "leg_chain", edit=flip)
    platform = gough_pin.load_platform(urdf)
    imported = platform.imported
    assert [leg.prismatic_sign for leg in imported.legs] == [1, -1, 1, 1, 1, 1]
    truth = leg_chain_model().geometry
    assert np.abs(_lengths_at_limits(imported.geometry) - _lengths_at_limits(truth)).max() < \
        TOLERANCE_M
    pose = random_feasible_poses(platform, 1, seed=8)[0]
    readings = platform.inverse_kinematics(pose)
    q = imported.configuration(pose, readings)
    joint = imported.model.joints[imported.model.getJointId("pied2_verin")]
    assert q[joint.idx_q] == pytest.approx(-readings[1], abs=1e-12)
    assert max(e[0] for e in imported.chain.closure_errors(q)) < TOLERANCE_M


def test_import_of_a_model_whose_home_sits_at_a_stroke_end(tmp_path):
    from hexapods import home_at_stroke_start

    truth = home_at_stroke_start()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        imported = import_urdf(write_model(leg_chain_model(truth), tmp_path / "model"))
    g = imported.geometry
    assert np.abs(g.base_anchors - truth.base_anchors).max() < TOLERANCE_M
    assert np.abs(_lengths_at_limits(g) - _lengths_at_limits(truth)).max() < TOLERANCE_M
    platform = gough_pin.Platform.from_imported(imported)
    assert platform.is_feasible(g.home_pose)
