"""Inputs as they come: every CSV variant reads (to the same SI numbers) or fails with its
own one-line message, through every reader (measurements, readings, candidates, desired poses,
sheets, points)."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

import gough_pin
from gough_pin.cli import main
from gough_pin.design.candidates import poses_from_csv
from gough_pin.errors import DesignError, GoughPinError, MeasurementError, PoseError
from gough_pin.io.csv_table import MAX_FIELD_CHARS, MAX_LINE_CHARS, parse_units
from gough_pin.io.pose_table import read_pose_rows
from gough_pin.kinematics.workspace_sampling import random_feasible_poses
from gough_pin.measurement.device_measurements import read_points_csv, write_points_csv
from gough_pin.measurement.measurements import read_measurements_csv, read_readings_csv

LEGS = [f"L{k}" for k in range(1, 7)]


@pytest.fixture(scope="module")
def table(platform) -> np.ndarray:
    """Six poses and their readings ``(6, 12)`` (m, rad) of the bundled platform."""
    poses = random_feasible_poses(platform, 6, seed=2)
    return np.concatenate([poses, platform.inverse_kinematics(poses)], axis=1)


def _text(header: list[str], rows: np.ndarray, delimiter: str = ",", before: str = "",
          decimal_comma: bool = False) -> str:
    def cell(v: float) -> str:
        text = repr(float(v))
        return text.replace(".", ",") if decimal_comma else text
    lines = [before + delimiter.join(header)] if before else [delimiter.join(header)]
    lines += [delimiter.join(cell(v) for v in row) for row in rows]
    return "\n".join(lines) + "\n"


def _write(tmp_path, text: str, name: str = "m.csv", encoding: str = "utf-8"):
    path = tmp_path / name
    path.write_bytes(text.encode(encoding))
    return path


SI_HEADER = ["x", "y", "z", "q1", "q2", "q3", *LEGS]


def _read(path, units: str | None = None) -> np.ndarray:
    poses, readings = read_measurements_csv(path, units=parse_units(units))
    return np.concatenate([poses, readings], axis=1)


@pytest.mark.parametrize("delimiter", [",", ";", "\t"])
def test_delimiters_read_alike(tmp_path, table, delimiter):
    path = _write(tmp_path, _text(SI_HEADER, table, delimiter))
    np.testing.assert_array_equal(_read(path), table)


def test_decimal_comma_with_semicolons(tmp_path, table):
    path = _write(tmp_path, _text(SI_HEADER, table, ";", decimal_comma=True))
    np.testing.assert_array_equal(_read(path), table)


def test_comments_bom_and_blank_lines_keep_file_line_numbers(tmp_path, table):
    text = _text(SI_HEADER, table)
    lines = text.splitlines()
    commented = ["# exported by the tracker", "   # operator: A.", "", lines[0], lines[1],
                 "# pause: coffee", "", *lines[2:]]
    path = _write(tmp_path, "\ufeff" + "\n".join(commented) + "\n")
    np.testing.assert_array_equal(_read(path), table)
    commented[7] = commented[7].replace(commented[7].split(",")[2], "abc", 1)
    bad = _write(tmp_path, "\n".join(commented) + "\n", "bad.csv")
    with pytest.raises(MeasurementError, match=r"line 8 column 'z': 'abc' is not a number"):
        _read(bad)


@pytest.mark.parametrize("header", [
    ["X", "Y", "Z", "Q1", "Q2", "Q3", "l1", "l2", "l3", "l4", "l5", "l6"],
    [" x ", "y", "z ", "q1", "q2", "q3", "leg1", "Leg 2", "leg_3", "LEG4", "reading5", "L 6"],
])
def test_header_aliases(tmp_path, table, header):
    path = _write(tmp_path, _text(header, table))
    np.testing.assert_array_equal(_read(path), table)


def _scaled(table: np.ndarray, length: float, angle: float) -> np.ndarray:
    out = table.copy()
    out[:, :3] /= length
    out[:, 3:6] /= angle
    out[:, 6:] /= length
    return out


@pytest.mark.parametrize(("units", "length", "angle"), [
    ("mm", 1e-3, 1.0), ("mm,deg", 1e-3, np.pi / 180), ("deg,um", 1e-6, np.pi / 180),
    ("µm", 1e-6, 1.0), ("m,deg", 1.0, np.pi / 180)])
def test_units_option(tmp_path, table, units, length, angle):
    path = _write(tmp_path, _text(SI_HEADER, _scaled(table, length, angle)))
    np.testing.assert_allclose(_read(path, units), table, rtol=1e-14, atol=1e-16)


def test_units_in_the_header_win_over_the_option(tmp_path, table):
    header = ["x [mm]", "y (mm)", "z_mm", "q1_deg", "q2 [deg]", "q3_deg",
              *[f"L{k} [µm]" for k in range(1, 7)]]
    values = table.copy()
    values[:, :3] *= 1e3
    values[:, 3:6] = np.degrees(values[:, 3:6])
    values[:, 6:] *= 1e6
    path = _write(tmp_path, _text(header, values))
    for units in (None, "mm,deg", "um,rad"):  # the header says what the file holds
        np.testing.assert_allclose(_read(path, units), table, rtol=1e-14, atol=1e-16)


@pytest.mark.parametrize("order", ["wxyz", "xyzw"])
def test_quaternion_columns_by_name(tmp_path, table, order):
    scalar_last = Rotation.from_euler("xyz", table[:, 3:6]).as_quat()  # independent: scipy
    by_axis = dict(zip("xyzw", scalar_last.T))
    if order == "wxyz":  # flip half the signs: q and -q are the same rotation
        by_axis = {k: v * np.array([1, -1, 1, -1, 1, -1]) for k, v in by_axis.items()}
    columns = np.stack([by_axis[a] for a in order], axis=1)
    values = np.concatenate([table[:, :3], columns, table[:, 6:]], axis=1)
    path = _write(tmp_path, _text(["x", "y", "z", *(f"q{a}" for a in order), *LEGS], values))
    np.testing.assert_allclose(_read(path), table, atol=1e-12)


@pytest.mark.parametrize(("header_change", "cells", "message"), [
    ({"q1": "qw"}, None, r"both Euler angles \(q2, q3\) and quaternion columns \(qw\): "
     "unsupported"),
    ({"q1": "qw", "q2": "qx", "q3": "qy"}, None, r"a partial quaternion, missing column\(s\) "
     r"\['qz'\]"),
    ({"q1": "rx", "q2": "ry", "q3": "rz"}, None, "angle columns rx,ry,rz are unsupported"),
    ({"q1": "roll", "q2": "pitch", "q3": "yaw"}, None, "roll,pitch,yaw are unsupported"),
    ({"y": "X"}, None, "columns 'x' and 'X' both give 'x'"),
    ({"q1": "q1_deg", "y": "q1"}, None, "columns 'q1' and 'q1_deg' both give 'q1'"),
    ({"x": "x [furlong]"}, None, "column 'x \\[furlong\\]' has unit 'furlong', not a length"),
    ({"q2": "q2 [mm]"}, None, "column 'q2 \\[mm\\]' has unit 'mm', not an angle unit"),
    ({"z": "zz"}, None, r"missing column\(s\) \['z'\]"),
    ({}, (2, 0, "1e308"), "line 4 column 'x': 1e308 is implausibly large"),
    ({}, (2, 7, "inf"), "line 4 column 'L2' is not finite"),
    ({}, (2, 7, "1e309"), "line 4 column 'L2' is not finite"),
    ({}, (1, 4, ""), "line 3 column 'q2': '' is not a number"),
    ({}, (3, 4, "1" * (MAX_FIELD_CHARS + 1)), f"line 5 column 'q2': a field of "
     f"{MAX_FIELD_CHARS + 1} characters"),
])
def test_faults_have_their_own_message(tmp_path, table, header_change, cells, message):
    header = [header_change.get(h, h) for h in SI_HEADER]
    rows = [[repr(float(v)) for v in row] for row in table]
    if cells is not None:
        row, col, value = cells
        rows[row][col] = value
    text = "\n".join([",".join(header), *(",".join(r) for r in rows)]) + "\n"
    with pytest.raises(MeasurementError, match=message):
        _read(_write(tmp_path, text))


def test_quaternion_of_wrong_norm(tmp_path, table):
    values = np.concatenate([table[:, :3], np.tile([1.0, 0.1, 0.0, 0.0], (6, 1)),
                             table[:, 6:]], axis=1)
    path = _write(tmp_path, _text(["x", "y", "z", "qw", "qx", "qy", "qz", *LEGS], values))
    with pytest.raises(MeasurementError, match=r"line 2: quaternion qw,qx,qy,qz has norm 1\.00499"):
        _read(path)


def test_ragged_rows_giant_lines_and_empty_files(tmp_path, table):
    text = _text(SI_HEADER, table).splitlines()
    longer = text[:3] + [text[3] + ",0.5"] + text[4:]
    with pytest.raises(MeasurementError, match="line 4 has 13 fields but the header "
                       r"\(line 1\) has 12"):
        _read(_write(tmp_path, "\n".join(longer) + "\n"))
    shorter = text[:2] + [text[2].rsplit(",", 1)[0]] + text[3:]
    with pytest.raises(MeasurementError, match="line 3 has 11 fields"):
        _read(_write(tmp_path, "\n".join(shorter) + "\n"))
    giant = text[:2] + ["1" * (MAX_LINE_CHARS + 10)] + text[2:]
    with pytest.raises(MeasurementError, match=f"line 3 is longer than {MAX_LINE_CHARS}"):
        _read(_write(tmp_path, "\n".join(giant) + "\n"))
    with pytest.raises(MeasurementError, match="holds no header"):
        _read(_write(tmp_path, "# only a comment\n\n"))
    with pytest.raises(MeasurementError, match="holds no row"):
        _read(_write(tmp_path, text[0] + "\n# nothing measured\n"))


def test_parse_units_errors():
    assert str(parse_units("MM,Deg")) == "mm,deg" and str(parse_units(None)) == "m,rad"
    with pytest.raises(GoughPinError, match="'furlong' is not a length unit"):
        parse_units("furlong")
    with pytest.raises(GoughPinError, match="'deg' is not a length unit .* or is given twice"):
        parse_units("deg,deg")


def test_every_reader_follows_the_same_rules(tmp_path, table):
    """One variant file (tab, comments, aliases, mm/deg in the header) through each reader."""
    header = ["# tracker export", "X_mm\tY_mm\tZ_mm\tQ1_deg\tQ2_deg\tQ3_deg\t"
              + "\t".join(f"leg{k}_mm" for k in range(1, 7))]
    values = table.copy()
    values[:, :3] *= 1e3
    values[:, 3:6] = np.degrees(values[:, 3:6])
    values[:, 6:] *= 1e3
    body = ["\t".join(repr(float(v)) for v in row) for row in values]
    path = _write(tmp_path, "\n".join([*header, *body]) + "\n")
    np.testing.assert_allclose(_read(path), table, rtol=1e-14, atol=1e-16)
    np.testing.assert_allclose(read_readings_csv(path), table[:, 6:], rtol=1e-14)
    np.testing.assert_allclose(poses_from_csv(path), table[:, :6], rtol=1e-14, atol=1e-16)
    desired = read_pose_rows(path, (), PoseError, "desired-pose")
    np.testing.assert_allclose(desired.values, table[:, :6], rtol=1e-14, atol=1e-16)
    np.testing.assert_array_equal(desired.lines, np.arange(3, 9))
    # and the same fault gets the same words from each (its own error type)
    broken = _write(tmp_path, "\n".join([*header, body[0] + "\t1"]) + "\n", "broken.csv")
    for reader, error in ((_read, MeasurementError), (read_readings_csv, MeasurementError),
                          (poses_from_csv, DesignError)):
        with pytest.raises(error, match="line 3 has 13 fields but the header"):
            reader(broken)


def _targets(tmp_path, k: int):
    path = tmp_path / "targets.yaml"
    path.write_text(yaml.safe_dump({"targets": [[0.05 * j, 0.02, 0.01] for j in range(k)]}))
    return path


def test_points_csv_faults_and_extra_targets(tmp_path, table, capsys):
    readings = table[:, 6:]
    rows = np.random.default_rng(0).uniform(-0.3, 0.3, (6, 9))
    good = write_points_csv(tmp_path / "p.csv", readings, rows)
    back = read_points_csv(good, 3)
    np.testing.assert_array_equal(back[1], rows)
    # more target columns than the targets file has: refused, not silently ignored
    with pytest.raises(MeasurementError, match=r"target\(s\) \[3\] but the targets file has 2"):
        read_points_csv(good, 2)
    text = good.read_text().splitlines()
    cases = {
        "longer.csv": (text[:2] + [text[2] + ",1"] + text[3:],
                       "line 3 has 16 fields but the header"),
        "huge.csv": (text[:3] + [text[3].replace(text[3].split(",")[7], "1e308", 1)] + text[4:],
                     "line 4 column 'p1y': 1e308 is implausibly large"),
        "giant.csv": (text[:2] + [text[2] + "9" * 3_000_000] + text[3:],
                      "line 3 is longer than"),
        "field.csv": (text[:2] + [text[2].replace(",", "," + "7" * 5000, 1)] + text[3:],
                      "line 3 column 'L2': a field of"),
    }
    targets = _targets(tmp_path, 3)
    for name, (lines, message) in cases.items():
        path = _write(tmp_path, "\n".join(lines) + "\n", name)
        out = tmp_path / "c.urdf"
        assert main(["calibrate", "--device", "points", "--targets", str(targets),
                     "--measurements", str(path), "--out", str(out)]) == 2, name
        error = capsys.readouterr().err
        assert message in error, (name, error[:300])
        assert len(error.strip().splitlines()) == 1 and "Traceback" not in error
        assert len(error) < 1000 and not out.exists()  # the giant field is not echoed
    two = _targets(tmp_path, 2)
    assert main(["calibrate", "--device", "points", "--targets", str(two), "--measurements",
                 str(good), "--out", str(tmp_path / "c.urdf")]) == 2
    assert "the targets file has 2 target(s)" in capsys.readouterr().err


def test_units_option_on_predict(tmp_path, capsys, table, platform):
    readings = _write(tmp_path, _text(LEGS, table[:, 6:] * 1e3), "r.csv")
    out_mm, out_m = tmp_path / "mm.csv", tmp_path / "m.csv"
    assert main(["predict", "--model", str(platform.source), "--readings", str(readings),
                 "--out", str(out_mm), "--units", "mm"]) == 0
    si = _write(tmp_path, _text(LEGS, table[:, 6:]), "si.csv")
    assert main(["predict", "--model", str(platform.source), "--readings", str(si),
                 "--out", str(out_m)]) == 0
    assert out_mm.read_text().startswith("x_mm,y_mm,z_mm,q1,q2,q3,L1_mm")
    np.testing.assert_allclose(_read(out_mm), _read(out_m), rtol=1e-12, atol=1e-15)
    # without --units the mm readings are far outside the range, and the error says units
    assert main(["predict", "--model", str(platform.source), "--readings", str(readings),
                 "--out", str(out_mm)]) == 2
    assert "unless --units or the header names a unit" in capsys.readouterr().err


def test_calibrate_with_units_gives_the_si_calibration(tmp_path, capsys):
    plan, measured = tmp_path / "plan.json", tmp_path / "m.csv"
    assert main(["plan", "-n", "16", "--out", str(plan)]) == 0
    assert main(["simulate", "--plan", str(plan), "--trials", "2", "--out",
                 str(tmp_path / "s.json"), "--measurements-out", str(measured)]) == 0
    poses, readings = read_measurements_csv(measured)
    converted = np.concatenate([poses[:, :3] * 1e3, np.degrees(poses[:, 3:]), readings * 1e3],
                               axis=1)
    in_mm = _write(tmp_path, _text(SI_HEADER, converted, ";", decimal_comma=True), "mm.csv")
    for source, extra, name in ((measured, [], "si.urdf"), (in_mm, ["--units", "mm,deg"],
                                                            "mm.urdf")):
        assert main(["calibrate", "--measurements", str(source), "--out",
                     str(tmp_path / name), *extra]) == 0
    si = gough_pin.load_platform(tmp_path / "si.urdf").geometry.parameter_vector()
    mm = gough_pin.load_platform(tmp_path / "mm.urdf").geometry.parameter_vector()
    np.testing.assert_allclose(mm, si, rtol=0, atol=1e-9)
    # the same file without --units: refused, and the message says why
    assert main(["calibrate", "--measurements", str(in_mm), "--out",
                 str(tmp_path / "x.urdf")]) == 2
    assert "far outside the reading range" in capsys.readouterr().err


def test_errors_do_not_echo_hostile_cells(tmp_path, table):
    header = ",".join(SI_HEADER)
    body = [",".join(repr(float(v)) for v in row) for row in table]
    long_name = _write(tmp_path, header + ",c" + "x" * 5000 + "\n"
                       + "\n".join(b + ",0" for b in body) + "\n", "name.csv")
    with pytest.raises(MeasurementError, match="line 1: a header name of 5001 characters"):
        _read(long_name)
    junk = "j" * (MAX_FIELD_CHARS - 10)
    bad = _write(tmp_path, header + "\n" + body[0].replace(body[0].split(",")[0], junk, 1)
                 + "\n", "junk.csv")
    with pytest.raises(MeasurementError, match=r"line 2 column 'x': 'j{40}\.\.\. \(990 "
                       r"characters\)' is not a number") as caught:
        _read(bad)
    assert len(str(caught.value)) < 300
    missing = _write(tmp_path, ",".join(["y"] * 1 + [f"c{k}" for k in range(3000)]) + "\n",
                     "wide.csv")
    with pytest.raises(MeasurementError, match=r"missing column\(s\)") as caught:
        _read(missing)
    assert len(str(caught.value)) < 600


def test_units_option_on_candidate_files(tmp_path, platform, capsys):
    """plan and accuracy read a --candidates CSV in --units: the same plan as from SI."""
    import json

    poses = random_feasible_poses(platform, 60, seed=4)
    si = _write(tmp_path, _text(["x", "y", "z", "q1", "q2", "q3"], poses), "si.csv")
    converted = np.concatenate([poses[:, :3] * 1e3, np.degrees(poses[:, 3:])], axis=1)
    mm = _write(tmp_path, _text(["x", "y", "z", "q1", "q2", "q3"], converted, "\t"), "mm.csv")
    plans = {}
    for name, extra in (("si", []), ("mm", ["--units", "mm,deg"])):
        out = tmp_path / f"{name}.json"
        assert main(["plan", "-n", "12", "--candidates", str(tmp_path / f"{name}.csv"),
                     *extra, "--out", str(out)]) == 0
        plans[name] = np.array(json.loads(out.read_text())["poses"])
    np.testing.assert_allclose(plans["mm"], plans["si"], rtol=1e-12, atol=1e-15)
    # without --units the mm file is another set of poses: none of them feasible
    assert main(["plan", "-n", "12", "--candidates", str(mm), "--out",
                 str(tmp_path / "x.json")]) == 2
    assert "no feasible candidate" in capsys.readouterr().err
    assert main(["accuracy", "--counts", "8:10:2", "--candidates", str(mm), "--units",
                 "mm,deg", "--out", str(tmp_path / "acc.json")]) == 0
    assert si.exists()
