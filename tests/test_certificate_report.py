"""The calibration certificate (`gough-pin report`): what calibrate records for it, the page in
the real browser (every section, no page error, nothing loaded from outside, screenshots), the
PDF printed by Chromium (pages rendered by poppler, section text), and its numbers against
independent computations."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml
from browser import chromium
from hexapods import geometry_file

import gough_pin
from gough_pin.calibration.accuracy_maps import accuracy_maps, pose_std
from gough_pin.calibration.certificate_report import certificate_html, load_report
from gough_pin.cli import main
from gough_pin.kinematics.geometry import Geometry, parameter_names
from gough_pin.measurement.measurements import write_measurements_csv
from gough_pin.measurement.simulation import NoiseModel, simulate_experiments
from gough_pin.pose import rotation_matrices
from gough_pin.units import display_angle_unit, display_length_unit, display_unit_of

#: The sections issue 19 asks for, as the page must title them.
SECTION_TITLES = [
    "Summary", "Instrument and noise model", "Measurement plan and its certificate",
    "Identified parameters", "Correlation matrix", "Residuals", "Outliers removed",
    "Goodness of fit and hold-out", "Predicted pose accuracy over the workspace",
    "Identifiability", "Provenance",
]
OUTLIER_ROW, OUTLIER_LEG = 5, 3  # 0-based row (file line 7), 1-based leg


def _browser_check(html_path: Path, shots: Path) -> dict:
    """Load the page in headless Chromium at two widths: headings, errors, requests, images,
    full-page screenshots."""
    errors, requests, result = [], [], {}
    with chromium() as browser:
        for width in (800, 1280):
            page = browser.new_page(viewport={"width": width, "height": 900})
            page.on("pageerror", lambda error: errors.append(f"pageerror: {error}"))
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("request", lambda request: requests.append(request.url))
            page.goto(html_path.as_uri())
            page.wait_for_load_state("load")
            result["headings"] = [t.strip() for t in page.locator("h2").all_text_contents()]
            result["broken_images"] = page.evaluate(
                "[...document.images].filter(i => !i.complete || i.naturalWidth === 0)"
                ".length")
            result["images"] = page.evaluate("document.images.length")
            result["text"] = page.text_content("body")
            result[f"overflow_{width}"] = page.evaluate(
                "document.documentElement.scrollWidth - window.innerWidth")
            path = shots / f"certificate_{width}.png"
            page.screenshot(path=str(path), full_page=True)
            result[f"shot_{width}"] = path
            page.close()
    result["errors"], result["requests"] = errors, requests
    return result


def _pdf_pages(pdf: Path, out: Path) -> tuple[int, str, list[Path]]:
    if shutil.which("pdftoppm") is None:
        pytest.skip("poppler-utils is not installed (bash .ci/install)")
    info = subprocess.run(["pdfinfo", str(pdf)], capture_output=True, text=True, check=True)
    pages = int(next(line.split()[-1] for line in info.stdout.splitlines()
                     if line.startswith("Pages:")))
    text = subprocess.run(["pdftotext", "-layout", str(pdf), "-"], capture_output=True,
                          text=True, check=True).stdout
    subprocess.run(["pdftoppm", "-r", "40", "-png", str(pdf), str(out / "page")], check=True)
    return pages, text, sorted(out.glob("page-*.png"))


def _not_blank(png: Path) -> bool:
    from PIL import Image

    pixels = np.asarray(Image.open(png).convert("L"), dtype=float)
    # ink = any pixel clearly off white: at 40 dpi a sparse table of text is anti-aliased grey
    # (a page of one table measured 0.2 % below 128 but 2.2 % below 200; a blank page is 0)
    return pixels.std() > 5.0 and (pixels < 200).mean() > 0.002


@pytest.fixture(scope="module")
def inverse_calibration(tmp_path_factory):
    """plan -> simulated measurements with one bad reading -> calibrate (hold-out, --plan)."""
    tmp = tmp_path_factory.mktemp("inverse")
    platform = gough_pin.load_platform()
    plan = tmp / "plan.json"
    assert main(["plan", "-n", "20", "--out", str(plan)]) == 0
    poses = np.asarray(json.loads(plan.read_text())["poses"])
    noise = NoiseModel()
    one = simulate_experiments(platform.geometry, poses, 1, seed=3, noise=noise)
    readings = one.readings[0].copy()
    readings[OUTLIER_ROW, OUTLIER_LEG - 1] += 2e-3  # 2 mm off: 200 noise levels
    measured = tmp / "measured.csv"
    write_measurements_csv(measured, one.measured_poses[0], readings)
    out = tmp / "cal.urdf"
    assert main(["calibrate", "--measurements", str(measured), "--holdout", "3", "--plan",
                 str(plan), "--out", str(out)]) == 0
    return {"dir": tmp, "report": tmp / "cal.report.json", "urdf": out, "poses":
            one.measured_poses[0], "readings": readings, "plan": plan, "measured": measured}


def test_calibrate_records_residuals_that_pinocchio_reproduces(inverse_calibration):
    """The recorded leg residuals are measured reading minus the calibrated model's reading;
    Pinocchio's inverse kinematics of the written URDF gives the same numbers."""
    report = json.loads(inverse_calibration["report"].read_text())
    record = report["certificate"]
    residuals = np.asarray(record["residuals"]["values"])
    calibrated = gough_pin.load_platform(inverse_calibration["urdf"])
    independent = inverse_calibration["readings"] - calibrated.inverse_kinematics(
        inverse_calibration["poses"])
    assert np.abs(residuals - independent).max() < 1e-9
    assert abs(residuals[OUTLIER_ROW, OUTLIER_LEG - 1]) > 1e-3  # the bad reading stands out
    provenance = record["provenance"]
    digest = __import__("hashlib").sha256(inverse_calibration["measured"].read_bytes())
    assert provenance["inputs"]["--measurements"]["sha256"] == digest.hexdigest()
    assert provenance["command_line"][:2] == ["gough-pin", "calibrate"] or \
        provenance["command_line"][0] != ""
    assert record["plan"]["certificate"]["exact_efficiency"] > 0
    assert len(record["residuals"]["held_out_rows"]) == 3


@pytest.mark.slow  # Chromium (pyproject: browser tests are 'slow')
def test_certificate_renders_every_section_in_chromium_and_as_pdf(inverse_calibration,
                                                                  tmp_path):
    html, pdf = tmp_path / "cert.html", tmp_path / "cert.pdf"
    assert main(["report", "--calibration", str(inverse_calibration["report"]), "--out",
                 str(html), "--out", str(pdf)]) == 0
    page = _browser_check(html, tmp_path)
    assert page["errors"] == []
    assert [h.split(". ", 1)[1] for h in page["headings"]] == SECTION_TITLES
    # self-contained: the page itself is the only request (pictures are data: URLs)
    assert all(u.startswith(("file:", "data:")) for u in page["requests"]), page["requests"]
    assert len({u for u in page["requests"] if u.startswith("file:")}) == 1
    assert page["images"] >= 5 and page["broken_images"] == 0
    text = page["text"]
    assert "not recorded" not in text.lower()
    for name in ("a1_x", "b6_z", "l6", "U (k = 2)", "µm"):
        assert name in text
    # the outlier pose is named (by file line in the table) and the rule that removed it
    assert "outlier: pose removed" in text and "T = rᵀ Q⁺ r" in text
    assert "Minimal detectable bias" in text and "effective parameters" in text
    assert page["overflow_1280"] <= 0
    for width in (800, 1280):
        assert _not_blank(page[f"shot_{width}"])
    pages, pdf_text, pngs = _pdf_pages(pdf, tmp_path)
    assert pages >= 2 and len(pngs) == pages
    for title in SECTION_TITLES:
        assert title in pdf_text, title
    assert all(_not_blank(p) for p in pngs[:-1])


def test_expanded_uncertainty_in_the_page_is_twice_the_covariance_std(inverse_calibration):
    """The U column is k = 2 times the square root of the covariance diagonal the report
    stores (a different field from the per-parameter std the table is built from)."""
    report = load_report(inverse_calibration["report"])
    page = certificate_html(report, map_points=7)
    covariance = np.asarray(report["covariance_m2"])
    expanded_um = 2e6 * np.sqrt(np.diag(covariance))
    for k in (0, 6, 20, 41):
        name = parameter_names()[k]
        row = page.split(f"<td>{name}</td>", 1)[1].split("</tr>", 1)[0]
        cells = [c.split("</td>")[0] for c in row.split("<td>")[1:]]
        assert float(cells[4]) == pytest.approx(expanded_um[k], rel=5e-3)


def test_accuracy_maps_match_finite_differences_of_forward_kinematics():
    """The predicted position/orientation std at a pose equals sqrt(tr(A C A^T)) with A from
    central differences of Pinocchio's forward kinematics at the pose's readings (another
    platform than the bundled one, a random covariance)."""
    geometry = Geometry.from_yaml(geometry_file("vertical_horizontal"))
    platform = gough_pin.Platform.from_geometry(geometry)
    rng = np.random.default_rng(5)
    root = rng.normal(size=(42, 42)) * 1e-5
    covariance = root @ root.T
    pose = geometry.home_pose.copy()
    pose[:3] += 0.002 * rng.normal(size=3)
    readings = platform.inverse_kinematics(pose)
    p0 = geometry.parameter_vector()
    step = 1e-7
    columns = []
    for k in range(42):
        ends = []
        for sign in (-1, 1):
            p = p0.copy()
            p[k] += sign * step
            moved = gough_pin.Platform.from_geometry(geometry.with_parameters(p))
            ends.append(moved.forward_kinematics(readings, guess=pose))
        rotation = rotation_matrices(ends[1][None, 3:])[0] @ rotation_matrices(
            ends[0][None, 3:])[0].T

        columns.append(np.concatenate([(ends[1][:3] - ends[0][:3]),
                                       pin.log3(rotation)]) / (2 * step))
    a = np.array(columns).T
    sigma = a @ covariance @ a.T
    position, orientation = pose_std(platform, pose[None, :], covariance)
    assert position[0] == pytest.approx(np.sqrt(np.trace(sigma[:3, :3])), rel=1e-4)
    assert orientation[0] == pytest.approx(np.sqrt(np.trace(sigma[3:, 3:])), rel=1e-4)
    maps = accuracy_maps(platform, covariance, 4 * covariance, points=7)
    ratio = maps.position_std_m["before"] / maps.position_std_m["after"]
    finite = np.isfinite(ratio)
    assert finite.sum() >= 9 and np.allclose(ratio[finite], 2.0)  # std scales as sqrt(C)


@pytest.fixture(scope="module")
def points_calibration(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("points")
    g = gough_pin.load_platform().geometry
    radius = 0.8 * float(np.linalg.norm(g.platform_anchors[:, :2], axis=1).max())
    height = 0.05 * g.length_scale_m
    targets = tmp / "targets.yaml"
    targets.write_text(yaml.safe_dump({"targets": [
        [float(radius * np.cos(a)), float(radius * np.sin(a)), float(height)]
        for a in np.radians([0.0, 120.0, 240.0])]}))
    plan, study, measured = tmp / "plan.json", tmp / "study.json", tmp / "measured.csv"
    assert main(["plan", "-n", "24", "--device", "points", "--targets", str(targets),
                 "--out", str(plan)]) == 0
    assert main(["simulate", "--plan", str(plan), "--device", "points", "--targets",
                 str(targets), "--trials", "2", "--distribution", "gaussian",
                 "--perturbation", "1e-3", "--out", str(study), "--measurements-out",
                 str(measured)]) == 0
    out = tmp / "cal.urdf"
    assert main(["calibrate", "--device", "points", "--targets", str(targets),
                 "--measurements", str(measured), "--distribution", "gaussian",
                 "--holdout", "4", "--out", str(out)]) == 0
    return tmp / "cal.report.json"


@pytest.mark.slow  # Chromium (pyproject: browser tests are 'slow')
def test_points_device_certificate_shows_residuals_by_target(points_calibration, tmp_path):
    report = json.loads(points_calibration.read_text())
    record = report["certificate"]
    residuals = np.asarray(record["residuals"]["values"])
    fitted = np.setdiff1d(np.arange(len(residuals)), record["residuals"]["held_out_rows"])
    # the fit's own residual rms, computed inside forward_identify
    assert np.sqrt(np.mean(residuals[fitted] ** 2)) == pytest.approx(report["residual_rms"],
                                                                    rel=1e-3)
    assert len(record["covariance"]) == len(report["unknowns"])
    html = tmp_path / "cert.html"
    assert main(["report", "--calibration", str(points_calibration), "--out", str(html)]) == 0
    page = _browser_check(html, tmp_path)
    assert page["errors"] == []
    assert [h.split(". ", 1)[1] for h in page["headings"]] == SECTION_TITLES
    text = page["text"]
    for phrase in ("|r| target 1", "|r| target 3", "None removed: every tracker shot passes",
                   "Minimal detectable bias", "frame_wz", "t3_z",
                   "gauge dimension", "No plan recorded"):
        assert phrase in text, phrase
    assert _not_blank(page["shot_1280"])


def _section(page: str, title: str) -> str:
    from gough_pin.calibration.certificate_report import slug

    return page.split(f'<section id="{slug(title)}">', 1)[1].split("</section>", 1)[0]


def _rows(html_table: str) -> list[list[str]]:
    body = html_table.split("<tbody>", 1)[1].split("</tbody>", 1)[0]
    return [[c.split("</td>")[0] for c in row.split("<td>")[1:]]
            for row in body.split("<tr>")[1:]]


def _outlier_page(report: dict, lines: list[int]) -> None:
    """The removed pose is the bad one, named by its file line in the outlier and residual
    tables; its test statistic, recomputed from the stored group statistics, is over the
    critical value, and no fitted pose is."""
    from scipy.stats import chi2

    checks = report["validation"]["checks"]
    page = certificate_html(report, map_points=5)
    outliers = _section(page, "Outliers removed")
    removed = _rows(outliers.split("</table>", 1)[0])
    assert [int(r[0]) for r in removed] == [lines[OUTLIER_ROW]]
    assert f"(leg {OUTLIER_LEG})" in removed[0][1]
    critical = chi2.isf(1e-3 / len(lines), 6)
    assert float(removed[0][2]) > critical
    assert float(removed[0][4]) == pytest.approx(critical, rel=1e-3)
    fitted = [g for g in range(len(lines)) if g != OUTLIER_ROW and g not in
              report["certificate"]["residuals"]["held_out_rows"]]
    closest = _rows(outliers.split("</table>", 2)[1])
    worst = max(fitted, key=lambda g: checks["group_statistic"][g])
    assert int(closest[0][0]) == lines[worst]
    assert float(closest[0][4]) < 1.0
    residuals = _rows(_section(page, "Residuals").split("</table>", 1)[0])
    noted = [int(r[0]) for r in residuals if "outlier: pose removed" in r[-1]]
    assert noted == [lines[OUTLIER_ROW]]
    assert [int(r[0]) for r in residuals] == lines


def test_outlier_pose_is_named_by_its_file_line_with_its_group_test(inverse_calibration):
    report = json.loads(inverse_calibration["report"].read_text())
    _outlier_page(report, list(range(2, 2 + len(inverse_calibration["poses"]))))


def test_outlier_lines_follow_comment_lines_in_the_measurement_file(inverse_calibration,
                                                                   tmp_path):
    """Comment and blank lines in the CSV: rows are named by their real file lines."""
    text = inverse_calibration["measured"].read_text().splitlines()
    header, rows = text[0], text[1:]
    edited = [header, "# taken on Monday", ""] + rows[:OUTLIER_ROW] + ["# after lunch"] + \
        rows[OUTLIER_ROW:]
    measured = tmp_path / "measured.csv"
    measured.write_text("\n".join(edited) + "\n")
    lines = [k + 1 for k, line in enumerate(edited) if k > 0 and line and
             not line.startswith("#")]
    assert main(["calibrate", "--measurements", str(measured), "--out",
                 str(tmp_path / "cal.urdf")]) == 0
    report = json.loads((tmp_path / "cal.report.json").read_text())
    assert report["certificate"]["residuals"]["lines"] == lines
    assert lines[OUTLIER_ROW] == OUTLIER_ROW + 5
    _outlier_page(report, lines)


def test_a_report_without_record_says_what_is_missing(inverse_calibration, tmp_path):
    report = json.loads(inverse_calibration["report"].read_text())
    del report["certificate"]
    page = certificate_html(report)
    assert page.count("Not recorded") >= 3 and "Correlation matrix" in page


@pytest.mark.parametrize("content, message", [
    (None, "does not exist"), ("{", "not valid JSON"), ('{"a": 1}', "not a calibration report")])
def test_bad_reports_are_one_line_errors(tmp_path, capsys, content, message):
    path = tmp_path / "r.json"
    if content is not None:
        path.write_text(content)
    assert main(["report", "--calibration", str(path), "--out", str(tmp_path / "c.html")]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "c.html").exists()


def test_report_refuses_an_unknown_output_format(inverse_calibration, tmp_path, capsys):
    assert main(["report", "--calibration", str(inverse_calibration["report"]), "--out",
                 str(tmp_path / "c.docx")]) == 2
    assert ".html or .htm or .pdf" in capsys.readouterr().err


@pytest.mark.parametrize("value", [3e-10, 7e-9, 2e-6, 9.99e-4, 1e-3, 0.5, 3.0, 40.0])
def test_display_units_put_the_value_in_one_to_a_thousand(value):
    """Brute force: the chosen unit is the largest whose value is >= 1 (nm at the bottom)."""
    for helper, names in ((display_length_unit, ("m", "mm", "µm", "nm")),
                          (display_angle_unit, ("rad", "mrad", "µrad", "nrad"))):
        name, size = helper(value)
        expected = next((k for k, s in enumerate((1.0, 1e-3, 1e-6, 1e-9)) if value >= s), 3)
        assert name == names[expected]
        assert value / size >= 1 or expected == 3
        assert value / size < 1000 or expected == 0


def test_pose_device_certificate_shows_micrometres_and_microradians(inverse_calibration,
                                                                     tmp_path):
    """Forward method with a pose device in an unknown frame: residuals by pose and
    coordinate, positions and rotations each in the unit their size calls for; the pose with
    the 2 mm bad reading is removed whole (the same group validation as the inverse method)
    and named by its file line; the position rows' rms over the fitted poses is the fit's
    own."""
    out = tmp_path / "cal.urdf"
    assert main(["calibrate", "--measurements", str(inverse_calibration["measured"]),
                 "--device-frame", "unknown", "--accept-poor-fit", "--out", str(out)]) == 0
    report = json.loads((tmp_path / "cal.report.json").read_text())
    residuals = report["certificate"]["residuals"]
    assert residuals["columns"] == ["x", "y", "z", "rx", "ry", "rz"]
    assert residuals["units"] == ["m"] * 3 + ["rad"] * 3
    values = np.asarray(residuals["values"])
    removed = [g["row"] for g in report["validation"]["removed_groups"]]
    assert removed == [OUTLIER_ROW]
    fitted = np.setdiff1d(np.arange(len(values)), removed)
    assert np.sqrt(np.mean(values[fitted, :3] ** 2)) == pytest.approx(report["residual_rms"],
                                                                      rel=1e-3)
    page = certificate_html(report, map_points=7)
    table = _rows(_section(page, "Outliers removed").split("</table>", 1)[0])
    assert [int(r[0]) for r in table] == [OUTLIER_ROW + 2]
    length_unit = display_unit_of(values[:, :3])[0]
    angle_unit = display_unit_of(values[:, 3:], "angle")[0]
    assert length_unit in ("µm", "mm") and angle_unit in ("µrad", "mrad")
    for phrase in (f"x [{length_unit}]", f"rz [{angle_unit}]", "rotation vector of R_measured",
                   "frame_wz"):
        assert phrase in page, phrase


def test_an_unregularized_fit_says_there_is_no_before(inverse_calibration, tmp_path):
    out = tmp_path / "cal.urdf"
    assert main(["calibrate", "--measurements", str(inverse_calibration["measured"]),
                 "--prior-std", "none", "--accept-poor-fit", "--out", str(out)]) == 0
    page = certificate_html(load_report(tmp_path / "cal.report.json"), map_points=7)
    assert "No map before calibration" in page and "No identifiability analysis" in page
    assert "No plan recorded" in page and "No hold-out" in page


@pytest.mark.parametrize("name", ["home_at_stroke_start", "telescope"])
def test_certificate_of_other_platforms_has_maps_and_names_weak_parameters(name, tmp_path):
    """Another platform (home at a stroke end: the grid moves to mid-workspace height; a
    telescope hexapod: parameters left at the drawing are named)."""
    geometry = str(geometry_file(name))
    plan, measured = tmp_path / "plan.json", tmp_path / "m.csv"
    assert main(["plan", "--urdf", geometry, "-n", "16", "--out", str(plan)]) == 0
    assert main(["simulate", "--urdf", geometry, "--plan", str(plan), "--trials", "2",
                 "--perturbation", "2e-4", "--out", str(tmp_path / "s.json"),
                 "--measurements-out", str(measured)]) == 0
    assert main(["calibrate", "--urdf", geometry, "--measurements", str(measured),
                 "--accept-poor-fit", "--out", str(tmp_path / "cal.urdf")]) == 0
    report = load_report(tmp_path / "cal.report.json")
    page = certificate_html(report, map_points=9)
    assert "No pose of the grid" not in page and "Not recorded" not in page
    from gough_pin.calibration.accuracy_maps import accuracy_maps as maps_of

    record = report["certificate"]
    platform = gough_pin.Platform.from_geometry(Geometry.from_dict(record["nominal_geometry"]))
    maps = maps_of(platform, np.asarray(report["covariance_m2"]),
                   np.diag(np.asarray(record["prior_std_m"]) ** 2), points=9)
    stats = maps.statistics()
    assert stats["position_std_m_after"]["poses"] >= 9
    assert stats["position_std_m_after"]["max"] < stats["position_std_m_before"]["mean"]
    at_prior = report["identifiability"]["at_prior"]
    assert all(p in page for p in at_prior)


def test_the_certificates_uncertainties_hold_in_simulation():
    """Try to break the certificate's numbers: over simulated robots drawn from the prior
    and Gaussian noise, |p_hat - p_true| <= U (k = 2) for about 95 % of the parameters, and
    the pose the calibrated robot reaches when commanded by the estimate's readings misses
    by the predicted sigma_P / sigma_theta (RMS over the robots)."""
    from gough_pin.calibration.identification import identify
    from gough_pin.design.planner import plan
    from gough_pin.kinematics import closed_form
    from gough_pin.kinematics.workspace_sampling import random_feasible_poses

    platform = gough_pin.load_platform()
    g = platform.geometry
    poses = plan(platform, 20, continuous_certificate=False).poses
    noise = NoiseModel(distribution="gaussian")
    half_width = 1e-3
    trials = 150
    sim = simulate_experiments(g, poses, trials, seed=11, perturbation_m=half_width,
                               noise=noise)
    targets = random_feasible_poses(platform, 4, seed=12)
    inside, position_sq, angle_sq, predicted_p, predicted_o = [], [], [], [], []
    for t in range(trials):
        result = identify(g, sim.measured_poses[t], sim.readings[t], noise,
                          prior_std_m=half_width / np.sqrt(3))
        error = result.parameters - sim.true_parameters[t]
        inside.append(np.abs(error) <= 2 * np.sqrt(np.diag(result.covariance_m2)))
        est = result.geometry
        commanded = closed_form.readings(targets, est.base_anchors, est.platform_anchors,
                                         est.leg_offsets)
        reached, _ = closed_form.forward_kinematics_many(
            sim.true_parameters[t:t + 1], commanded, targets, g.length_scale_m)
        reached = reached[0]
        position_sq.append(np.sum((reached[:, :3] - targets[:, :3]) ** 2, axis=1))
        rot = rotation_matrices(reached[:, 3:]) @ np.transpose(rotation_matrices(
            targets[:, 3:]), (0, 2, 1))
        angle_sq.append([np.sum(pin.log3(r) ** 2) for r in rot])
        p, o = pose_std(platform, targets, result.covariance_m2)
        predicted_p.append(p**2)
        predicted_o.append(o**2)
    coverage = float(np.mean(inside))
    assert 0.93 <= coverage <= 0.975, coverage
    ratio_p = np.sqrt(np.mean(position_sq, axis=0) / np.mean(predicted_p, axis=0))
    ratio_o = np.sqrt(np.mean(angle_sq, axis=0) / np.mean(predicted_o, axis=0))
    assert np.all((ratio_p > 0.85) & (ratio_p < 1.18)), ratio_p
    assert np.all((ratio_o > 0.85) & (ratio_o < 1.18)), ratio_o


def test_no_browser_no_pdf_and_no_half_written_outputs(inverse_calibration, tmp_path,
                                                       monkeypatch, capsys):
    """Without Chromium the PDF fails with one line, and the HTML of the same command is not
    left behind (the outputs are written all or nothing)."""
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    html, pdf = tmp_path / "c.html", tmp_path / "c.pdf"
    assert main(["report", "--calibration", str(inverse_calibration["report"]), "--out",
                 str(html), "--out", str(pdf)]) == 2
    assert "chromium" in capsys.readouterr().err
    assert not html.exists() and not pdf.exists()


def test_a_misfit_that_cannot_be_placed_is_said_so_in_one_line_and_in_the_certificate(
        tmp_path, capsys):
    """The default 8-pose plan without a prior, 20 mm on leg 1 of pose 3 (line 5): pose 2
    (line 4) cannot be tested (without it leg 1 loses rank), so no pose can be named as the
    cause."""
    from gough_pin.design.planner import plan
    from gough_pin.measurement.measurements import write_measurements_csv
    from gough_pin.measurement.simulation import simulate_experiments

    platform = gough_pin.load_platform()
    sim = simulate_experiments(platform.geometry, plan(platform, 8).poses, 1, seed=9)
    readings = sim.readings[0].copy()
    readings[3, 0] += 0.02
    measured = write_measurements_csv(tmp_path / "m.csv", sim.measured_poses[0], readings)
    argv = ["calibrate", "--measurements", str(measured), "--prior-std", "none", "--out",
            str(tmp_path / "cal.urdf")]
    assert main(argv) != 0
    error = capsys.readouterr().err.strip()
    assert "cannot be placed: pose line 4 cannot be tested" in error and "\n" not in error
    assert main([*argv, "--accept-poor-fit"]) == 0
    page = certificate_html(load_report(tmp_path / "cal.report.json"), map_points=5)
    assert "Not resolved:</b> the misfit cannot be placed: pose line 4 cannot be tested" in page
