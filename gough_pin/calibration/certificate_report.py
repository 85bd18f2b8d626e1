r"""The calibration certificate: a self-contained HTML page (and its PDF) from ``cal.report.json``.

What a customer receives with a calibrated hexapod: the instrument and its noise model, the
plan the poses came from and its certificate, the identified parameters by name with their
expanded uncertainty :math:`U = k\,u` (:math:`k = 2`, about 95 % for a Gaussian estimate, GUM
6.2/6.3; :math:`u` the linearised posterior std of the fit), the correlation matrix
:math:`\rho_{ab} = C_{ab} / \sqrt{C_{aa} C_{bb}}`, the residuals of every pose in µm/µrad, the
outliers removed and why, the goodness-of-fit test and hold-out prediction, the predicted pose
accuracy over the workspace before (the drawing's tolerance, the prior) and after (the
posterior) calibration (:mod:`gough_pin.calibration.accuracy_maps`), identifiability, and the
provenance (command line, date, package versions, SHA-256 of the inputs).

Every picture is a matplotlib PNG inlined as base64
(:mod:`gough_pin.calibration.certificate_figures`), the style sheet is inline: the page loads
nothing from anywhere; the report's contents come through
:mod:`gough_pin.measurement.certificate_data`.  The PDF is the page printed by headless
Chromium (:mod:`gough_pin.calibration.certificate_pdf`).  Works for the inverse method (pose
instrument: residuals by pose and leg) and the forward method (pose or points device:
residuals by pose and coordinate/target); a section whose data the report does not hold says
so.
"""

from __future__ import annotations

import html
import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from gough_pin.calibration.certificate_figures import (
    accuracy_map_figure,
    correlation_figure,
    png_img,
    residual_figure,
    std_ratio_figure,
    uncertainty_figure,
)
from gough_pin.calibration.certificate_pdf import print_pdf
from gough_pin.io.fileio import write_text_atomic
from gough_pin.kinematics.geometry import N_PARAMETERS, Geometry
from gough_pin.measurement.certificate_data import (
    COVERAGE_K,
    CertificateData,
    ReportInputError,
    certificate_data,
    load_report,
)
from gough_pin.pose import FloatArray
from gough_pin.units import display_angle_unit, display_length_unit, display_unit_of

#: The page's sections, in order (the ids are the slugs of the titles).
SECTIONS = (
    "Summary",
    "Instrument and noise model",
    "Measurement plan and its certificate",
    "Identified parameters",
    "Correlation matrix",
    "Residuals",
    "Outliers removed",
    "Goodness of fit and hold-out",
    "Predicted pose accuracy over the workspace",
    "Identifiability",
    "Provenance",
)


def slug(title: str) -> str:
    return "".join(c if c.isalnum() else "-" for c in title.lower()).strip("-")


# ----------------------------------------------------------------------------- HTML helpers
def _e(value: object) -> str:
    return html.escape(str(value))


def _table(header: list[str], rows: list[list[object]], cls: str = "") -> str:
    head = "".join(f"<th>{_e(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{_e(c)}</td>" for c in row) + "</tr>" for row in rows)
    return f'<table class="{cls}"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'


def _none(text: str) -> str:
    return f'<p class="nodata">{_e(text)}</p>'


def _length(value_m: float, unit: tuple[str, float] | None = None, digits: int = 4) -> str:
    if value_m is None or not np.isfinite(value_m):
        return "–"
    name, size = unit or display_length_unit(value_m)
    return f"{value_m / size:.{digits}g} {name}"


def _angle(value_rad: float) -> str:
    name, size = display_angle_unit(value_rad)
    return f"{value_rad / size:.4g} {name}"


# ----------------------------------------------------------------------------- sections
def _summary(data: CertificateData, maps_stats: dict[str, Any] | None) -> str:
    report, record = data.report, data.record
    rows: list[list[object]] = [["calibration method", {
        "inverse": "inverse (leg-length equations, measured platform poses)",
        "forward": "forward (device measurements through the closed chain)"}[data.method]]]
    rows.append(["measurements", report.get("source") or report.get("measurements", "–")])
    if record:
        rows.append(["instrument", record["instrument"].get("kind", "–")])
        rows.append([f"{'distances' if _kind(data) == 'ballbar' else 'poses'} measured",
                     len(record["residuals"]["values"])])
        rows.append(["date (UTC)", record["provenance"]["date_utc"]])
    removed = _removed(data)
    rows.append([f"{_group_word(data)}s removed as outliers", ", ".join(
        f"line {line}" for _, line in removed) if removed else "none"])
    fit = _fit_numbers(data)
    if fit:
        rows.append(["goodness of fit", f"χ²/dof {fit['chi2_per_dof']:.3g}, p = "
                     f"{fit['p_value']:.3g}"])
    if maps_stats:
        for when in ("before", "after"):
            key = f"position_std_m_{when}"
            if key in maps_stats:
                rows.append([f"predicted position std over the map, {when}",
                             f"mean {_length(maps_stats[key]['mean'])}, max "
                             f"{_length(maps_stats[key]['max'])}"])
    text = _table(["", ""], rows, "keyvalue")
    warnings = report.get("warnings") or []
    if warnings:
        text += "<p><b>Warnings of the calibration:</b></p><ul>" + "".join(
            f"<li>{_e(w)}</li>" for w in warnings) + "</ul>"
    else:
        text += "<p>The calibration raised no warning.</p>"
    return text


def _instrument(data: CertificateData) -> str:
    record = data.record
    if not record:
        return _none("Not recorded: this report was written before calibrate stored its "
                     "instrument and noise model (re-run gough-pin calibrate).")
    instrument = record["instrument"]
    rows = [[k.replace("_", " "), _format_value(v)] for k, v in instrument.items()]
    noise = record["noise"]
    kind = "half-width (uniform)" if noise["distribution"] == "uniform" else "std (gaussian)"
    rows += [["noise distribution", noise["distribution"]],
             [f"position noise, {kind}", _length(noise["position_m"])],
             [f"orientation noise, {kind}", f"{_angle(noise['angle_rad'])} "
              f"({np.degrees(noise['angle_rad']):.4g} deg)"],
             [f"leg reading noise, {kind}", _length(noise["reading_m"])]]
    prior = record.get("prior_std_m")
    if prior is not None:
        prior = np.asarray(prior)
        rows.append(["prior std of the parameters (the drawing's tolerance)",
                     _length(prior.min()) if np.allclose(prior, prior[0]) else
                     f"{_length(prior.min())} .. {_length(prior.max())}"])
    else:
        rows.append(["prior", "none (unregularized fit)"])
    rows.append(["nominal geometry", record.get("nominal_source") or "–"])
    return _table(["", ""], rows, "keyvalue")


def _format_value(value: object) -> str:
    if isinstance(value, list):
        return json.dumps(value)
    return str(value)


def _plan(data: CertificateData) -> str:
    plan = data.record.get("plan") if data.record else None
    if not plan:
        return _none("No plan recorded: calibrate was not given --plan, so the report does not "
                     "know which plan the poses came from.")
    rows: list[list[object]] = [["plan file", plan["path"]], ["poses in the plan",
                                                              plan["n_poses"]]]
    provenance = plan.get("provenance") or {}
    for key in ("method", "criterion", "candidates", "seed", "platform"):
        if key in provenance:
            rows.append([f"plan {key}", provenance[key]])
    observability = plan.get("observability") or {}
    for key, value in observability.items():
        rows.append([f"index {key}", f"{value:.5g}" if isinstance(value, float) else value])
    text = _table(["", ""], rows, "keyvalue")
    certificate = plan.get("certificate")
    if certificate:
        explain = {
            "exact_efficiency": "D-efficiency of the plan against the relaxation's optimum",
            "exact_efficiency_bound": "D-efficiency against the best N-pose plan over these "
                                      "candidates is at least",
            "efficiency_bound": "the relaxation is certified optimal to at least",
            "continuous_efficiency_bound": "D-efficiency over the continuous workspace is at "
                                           "least (proven by interval branch-and-bound; NaN: "
                                           "not proven)",
            "continuous_efficiency_estimate": "D-efficiency over the continuous workspace, "
                                              "estimated by a local search (not a bound)"}
        rows = [[explain.get(k, k.replace("_", " ")), f"{v:.6g}" if isinstance(v, float)
                 else v] for k, v in certificate.items()]
        text += "<h3>Certificate of the plan</h3>" + _table(["", ""], rows, "keyvalue")
    else:
        text += _none("The plan file carries no certificate (a plan from a method without "
                      "one, or a hand-written plan).")
    return text


def _parameters(data: CertificateData) -> str:
    expanded = data.expanded_uncertainty
    length_rows = [k for k, u in enumerate(data.units) if u == "m"]
    u_unit = display_unit_of(expanded[length_rows]) if length_rows else ("µm", 1e-6)
    change = data.values - data.nominal
    geometry_rows = [k for k in length_rows if k < N_PARAMETERS]
    c_unit = display_unit_of(change[geometry_rows]) if geometry_rows else ("µm", 1e-6)
    prior = data.prior_std_m
    rows = []
    for k, name in enumerate(data.names):
        unit = data.units[k]
        if name.startswith("frame_"):  # the device's placement: no drawing, no change
            if unit == "m":
                shown = ["–", f"{data.values[k] * 1e3:.4f}", "–",
                         f"{data.std[k] / u_unit[1]:.3g}", f"{expanded[k] / u_unit[1]:.3g}"]
            else:
                a_unit = display_angle_unit(expanded[k])
                shown = ["–", f"{data.values[k] * 1e3:.4f} mrad", "–",
                         f"{data.std[k] / a_unit[1]:.3g} {a_unit[0]}",
                         f"{expanded[k] / a_unit[1]:.3g} {a_unit[0]}"]
        elif unit == "m":
            nominal = f"{data.nominal[k] * 1e3:.4f}" if np.isfinite(data.nominal[k]) else "–"
            value = f"{data.values[k] * 1e3:.4f}"
            delta = f"{change[k] / c_unit[1]:+.4g}" if np.isfinite(change[k]) else "–"
            shown = [nominal, value, delta, f"{data.std[k] / u_unit[1]:.3g}",
                     f"{expanded[k] / u_unit[1]:.3g}"]
        elif unit == "rad":
            a_unit = display_angle_unit(expanded[k])
            shown = ["0", f"{data.values[k] * 1e3:.4g} mrad", f"{data.values[k] / a_unit[1]:+.4g}"
                     f" {a_unit[0]}", f"{data.std[k] / a_unit[1]:.3g} {a_unit[0]}",
                     f"{expanded[k] / a_unit[1]:.3g} {a_unit[0]}"]
        else:  # encoder gain, dimensionless
            shown = ["0", f"{data.values[k] * 1e6:.4g} ppm", f"{data.values[k] * 1e6:+.4g} ppm",
                     f"{data.std[k] * 1e6:.3g} ppm", f"{expanded[k] * 1e6:.3g} ppm"]
        prior_text = "–"
        if prior is not None and k < N_PARAMETERS:
            prior_text = f"{prior[k] / u_unit[1]:.4g}"
        rows.append([k + 1, name] + shown + [prior_text])
    header = ["#", "parameter", "nominal [mm]", "identified [mm]",
              f"change [{c_unit[0]}]", f"u (1σ) [{u_unit[0]}]",
              f"U (k = 2) [{u_unit[0]}]", f"prior std [{u_unit[0]}]"]
    text = ("<p>Names: <code>a{i}_x, a{i}_y, a{i}_z</code> the base anchor of leg i (base frame), "
            "<code>b{i}_*</code> its platform anchor (platform frame), <code>l{i}</code> its "
            "length offset (leg length = reading + l{i}); legs numbered from 1. "
            f"U = {COVERAGE_K:g} u, u the linearised posterior standard uncertainty of the fit "
            "under the stated noise model (coverage about 95 % for a Gaussian estimate). "
            "Rows in other units (gains) carry their unit in the cell; frame_v*, frame_w*: "
            "the device's placement in the base frame (translation and rotation vector of the "
            "twist from the nominal frame), which has no drawing; t{j}_*: the position of "
            "target j in the platform frame."
            + (" c{s}_*: the ballbar's table ball at station s (base frame); t_*: its platform "
               "ball (platform frame)." if _kind(data) == "ballbar" else "") + "</p>")
    text += _table(header, rows, "numbers")
    geometry_names = data.names[:N_PARAMETERS]
    text += png_img(uncertainty_figure(geometry_names, expanded[:N_PARAMETERS],
                                    None if prior is None else prior[:N_PARAMETERS]))
    return text


def _correlation(data: CertificateData) -> str:
    if data.covariance is None:
        return _none("The report holds no covariance matrix, so no correlation can be shown.")
    strongest = _strongest_correlations(data.names, data.covariance)
    text = png_img(correlation_figure(data.names, data.covariance))
    if strongest:
        text += "<p>Strongest correlations:</p>" + _table(
            ["parameter", "parameter", "ρ"], [[a, b, f"{r:+.3f}"] for a, b, r in strongest])
    return text


def _strongest_correlations(names: list[str], covariance: FloatArray, count: int = 6
                            ) -> list[tuple[str, str, float]]:
    std = np.sqrt(np.clip(np.diag(covariance), 1e-300, None))
    rho = covariance / np.outer(std, std)
    upper = np.triu_indices(len(names), 1)
    order = np.argsort(-np.abs(rho[upper]))[:count]
    return [(names[upper[0][k]], names[upper[1][k]], float(rho[upper][k])) for k in order]


def _residual_quantity(method: str, instrument: str) -> str:
    """What the length residuals are, for the picture's axis."""
    if method == "inverse":
        return "leg-length"
    return {"points": "target position", "ballbar": "distance"}.get(instrument, "position")


def _residuals(data: CertificateData) -> str:
    record = data.record
    if not record:
        return _none("Not recorded: this report holds only per-leg residual summaries "
                     "(re-run gough-pin calibrate to store the residuals of every pose).") + \
            _residual_summary(data)
    res = record["residuals"]
    values = np.asarray(res["values"], float)
    columns, units = res["columns"], res["units"]
    held = res["held_out_rows"]
    lines = _lines(record)
    dropped = [row for row, _ in _removed(data)]
    group = _residual_quantity(data.method, record["instrument"].get("kind", ""))
    text = ""
    if data.method == "inverse":
        text += ("<p>Leg-length residual of each pose and leg: the measured reading minus the "
                 "reading the calibrated model gives at the measured pose.</p>")
    elif record["instrument"].get("kind") == "points":
        text += ("<p>Target residuals: each target's measured position minus the position the "
                 "calibrated robot, device frame and targets predict at the readings (device "
                 "frame); the table gives each target's distance |r|.</p>")
    elif record["instrument"].get("kind") == "ballbar":
        text += ("<p>Distance residuals: each measured bar reading d minus the distance between "
                 "the balls that the calibrated robot and balls predict at the readings (at the "
                 "record's station).</p>")
    else:
        text += ("<p>Pose residuals: measured minus predicted platform position (x, y, z) and "
                 "the rotation vector of R_measured R_predictedᵀ (rx, ry, rz).</p>")
    text += png_img(residual_figure(values, columns, units, lines, held, dropped, group))
    # the table: one row per pose
    shown_cols = _table_columns(values, columns, units, record)
    header = ["line"] + [f"{name} [{unit}]" for name, _, unit, _ in shown_cols] + ["note"]
    rows = []
    for r in range(values.shape[0]):
        cells: list[object] = [lines[r]]
        for name, getter, _, size in shown_cols:
            sign = "" if name.startswith("|") else "+"
            cells.append(f"{getter(values[r]) / size:{sign}.3g}")
        note = "held out" if r in held else ""
        if r in dropped:
            note = (note + "; " if note else "") + f"outlier: {_group_word(data)} removed"
        cells.append(note)
        rows.append(cells)
    text += _table(header, rows, "numbers small")
    fitted = [r for r in range(values.shape[0]) if r not in held and r not in dropped]
    summary = []
    for name, getter, unit, size in shown_cols:
        column = np.array([getter(values[r]) for r in fitted])
        summary.append([name, f"{np.sqrt(np.mean(column**2)) / size:.3g} {unit}",
                        f"{np.abs(column).max() / size:.3g} {unit}"])
    text += "<p>Over the fitted poses:</p>" + _table(["", "rms", "max |r|"], summary)
    return text


def _table_columns(values: FloatArray, columns: list[str], units: list[str],
                   record: dict[str, Any]) -> list[tuple[str, Any, str, float]]:
    """(name, value getter, unit name, unit size) of the residual table's columns."""
    if record["instrument"].get("kind") == "points" and record["method"] == "forward":
        k = len(columns) // 3
        distances = np.linalg.norm(values.reshape(len(values), k, 3), axis=2)
        unit, size = display_unit_of(distances)
        return [(f"|r| target {t + 1}", (lambda row, t=t: float(np.linalg.norm(
            row[3 * t:3 * t + 3]))), unit, size) for t in range(k)]
    shown = []
    for kind in ("m", "rad"):
        cols = [k for k, u in enumerate(units) if u == kind]
        if not cols:
            continue
        unit, size = display_unit_of(values[:, cols], "angle" if kind == "rad" else "length")
        shown += [(columns[c], (lambda row, c=c: float(row[c])), unit, size) for c in cols]
    return shown


def _residual_summary(data: CertificateData) -> str:
    report = data.report
    if "residual_rms_m" in report and isinstance(report["residual_rms_m"], list):
        rms = np.asarray(report["residual_rms_m"])
        peak = np.asarray(report.get("residual_max_m", rms))
        return _table(["leg", "residual rms", "residual max"],
                      [[k + 1, _length(rms[k]), _length(peak[k])] for k in range(len(rms))])
    if "residual_rms" in report:
        return f"<p>Residual rms {_e(_length(report['residual_rms']))}.</p>"
    return ""


def _lines(record: dict[str, Any]) -> list[int]:
    """Each residual row's file line (a record of version 1 stored only the first)."""
    res = record["residuals"]
    if "lines" in res:
        return [int(line) for line in res["lines"]]
    return [r + int(res.get("first_line", 2)) for r in range(len(res["values"]))]


def _checks(data: CertificateData) -> dict[str, Any] | None:
    """The group validation of :mod:`gough_pin.calibration.fit_checks` as the report stores
    it (inverse method: ``validation.checks``; forward method: ``validation``)."""
    validation = data.report.get("validation") or {}
    if data.method == "inverse":
        return validation.get("checks")
    return validation if "removed_groups" in validation else None


def _removed(data: CertificateData) -> list[tuple[int, int]]:
    """``(row, file line)`` of the poses (tracker shots) removed as outliers, in order."""
    checks = _checks(data)
    items = checks.get("removed_groups", []) if checks is not None else \
        (data.report.get("validation") or {}).get("dropped_outliers", [])
    lines = _lines(data.record) if data.record else None
    out: dict[int, int] = {}
    for item in items:
        row = int(item["row"]) if isinstance(item, dict) else int(item)
        line = item.get("line") if isinstance(item, dict) else None
        if lines is not None and row < len(lines):
            line = lines[row]
        out.setdefault(row, int(line) if line is not None else row)
    return list(out.items())


def _kind(data: CertificateData) -> str:
    """The instrument of a forward-method record ("" for the inverse method)."""
    if data.method != "forward" or not data.record:
        return ""
    return str(data.record["instrument"].get("kind", ""))


def _group_word(data: CertificateData) -> str:
    """What one observation group (one record of the measurement file) is."""
    return {"points": "tracker shot", "ballbar": "distance"}.get(_kind(data), "pose")


def _held_out_count(holdout: dict[str, Any]) -> int:
    """How many rows (records of the instrument: poses, tracker shots, ballbar distances) a
    device report's hold-out kept out of the fit; reports written before ``count`` called it
    ``poses`` whatever the instrument."""
    if "count" in holdout:
        return int(holdout["count"])
    return int(holdout["poses"])


def _group_members(data: CertificateData) -> str:
    if data.method == "inverse":
        return "its six leg-length equations"
    if _group_word(data) == "tracker shot":
        return "the coordinates of every target seen at one pose"
    if _group_word(data) == "distance":
        return "one reading of the bar, at one pose and station"
    return "its six measured pose components"


def _largest_residual(data: CertificateData, row: int) -> str:
    """The largest residual of one pose, with the leg/coordinate it is in."""
    if not data.record:
        return "–"
    res = data.record["residuals"]
    values = np.asarray(res["values"][row], float)
    lengths = [k for k, u in enumerate(res["units"]) if u == "m"]
    if not lengths:
        return "–"
    worst = max(lengths, key=lambda k: abs(values[k]))
    return f"{_length(values[worst])} ({res['columns'][worst]})"


def _finite(values: list[float | None]) -> FloatArray:
    return np.array([v for v in values if v is not None and np.isfinite(v)], float)


def _largest_of(values: list[float | None], unit: str) -> str:
    finite = _finite(values)
    return "–" if not finite.size else (_length if unit == "m" else _angle)(float(finite.max()))


def _mdb_text(values: list[float | None], unit: str) -> str:
    """Median and largest minimal detectable error (``unit`` ``"m"`` or ``"rad"``)."""
    finite = _finite(values)
    if not finite.size:
        return "–"
    shown = _length if unit == "m" else _angle
    return f"median {shown(float(np.median(finite)))}, largest {shown(float(finite.max()))}"


def _outliers(data: CertificateData) -> str:
    validation = data.report.get("validation")
    if validation is None:
        return _none("The report holds no validation, so the outlier screening is unknown.")
    from scipy.stats import chi2 as chi_square

    from gough_pin.calibration.fit_checks import (
        MAX_REMOVED_FRACTION,
        POWER,
        SIGNIFICANCE,
        describe_unplaced,
    )

    word, checks = _group_word(data), _checks(data)
    count = len(checks["group_statistic"]) if checks else None
    among = f"the {count} {word}s" if count else f"the {word}s"
    rule = (f"<p>Rule: each {word} ({_group_members(data)}) is one observation group, tested "
            "as a whole on its residuals standardized by the residual covariance "
            "Q = I − J N⁺ Jᵀ of the fit (leverage and the correlation of its rows included): "
            f"T = rᵀ Q⁺ r ~ χ²(rank Q), the drop of χ² when the {word} is left out. A {word} "
            f"whose T exceeds the critical value at the level {SIGNIFICANCE:g} shared among "
            f"{among} (Bonferroni) is removed and the fit repeated, starting from a robust fit "
            f"(Huber, then Tukey weights per {word}) so that one gross error cannot mask "
            f"another; a removed {word} that fits again is re-admitted; at most "
            f"{MAX_REMOVED_FRACTION:.0%} of them are removed.</p>")
    removed = _removed(data)
    if not removed:
        text = rule + f"<p>None removed: every {word} passes its test.</p>"
    else:
        rows = []
        for row, line in removed:
            cells: list[object] = [line, _largest_residual(data, row)]
            if checks:
                t, dof = checks["group_statistic"][row], checks["group_dof"][row]
                cells += [f"{t:.4g}", dof, f"{chi_square.isf(SIGNIFICANCE / count, dof):.4g}"]
            else:
                cells += ["–", "–", "–"]
            rows.append(cells)
        text = rule + _table(["file line", "largest residual at the final estimate",
                              f"T of the {word} (prediction statistic, left out)", "dof",
                              "critical value"], rows)
    if not checks:
        return text
    if checks.get("candidate_groups"):
        names = ", ".join(f"line {c['line'] if isinstance(c, dict) else c}"
                          for c in checks["candidate_groups"])
        text += (f"<p><b>Not resolved:</b> one of {_e(names)} is wrong and the data cannot "
                 f"say which ({_e(checks.get('reason', ''))}).</p>")
    untestable = checks.get("untestable_groups") or []
    unverified = checks.get("unverified_groups") or []
    if untestable or unverified:  # the misfit could come from a group no other data check
        named = [c["line"] if isinstance(c, dict) else c for c in untestable + unverified]
        first = len(untestable)
        text += ("<p><b>Not resolved:</b> " + _e(describe_unplaced(
            list(range(first)), list(range(first, len(named))),
            lambda k: f"line {named[k]}", word)) + ".</p>")
    held = set(data.record["residuals"]["held_out_rows"]) if data.record else set()
    out = {row for row, _ in removed} | held
    fitted = [g for g in range(count) if g not in out]
    lines = _lines(data.record) if data.record else list(range(count))
    ratio = {g: checks["group_statistic"][g] / checks["group_critical"][g] for g in fitted
             if checks["group_critical"][g] not in (None, 0)}
    closest = sorted(ratio, key=lambda g: -ratio[g])[:5]
    units = data.record["residuals"]["units"] if data.record else ["m"] * len(
        checks["mdb_rows"][0] if checks["mdb_rows"] else [])
    rows = []
    for g in closest:
        mdb = checks["mdb_rows"][g]
        single = "; ".join(_largest_of([mdb[k] for k, u in enumerate(units) if u == kind],
                                       kind) for kind in ("m", "rad") if kind in units)
        sigma = checks["mdb_sigma"][g]
        rows.append([lines[g], f"{checks['group_statistic'][g]:.4g}", checks["group_dof"][g],
                     f"{checks['group_critical'][g]:.4g}", f"{ratio[g]:.3g}",
                     "–" if sigma is None else f"{sigma:.3g}", single])
    text += (f"<h3>Group tests of the fitted {word}s</h3><p>The {len(closest)} {word}s closest "
             "to removal (T over its critical value; 1 would remove it):</p>")
    text += _table(["file line", "T", "dof", "critical value", "T / critical",
                    "minimal detectable bias, worst direction [σ]",
                    "largest minimal detectable error of one "
                    + ("distance" if word == "distance" else "coordinate"
                       if data.method == "forward" else "leg reading")],
                   rows, "numbers")
    mdb = [[row[k] for g, row in enumerate(checks["mdb_rows"]) if g in fitted]
           for k in range(len(units))]
    one = ("a distance" if word == "distance" else "a coordinate" if data.method == "forward"
           else "a leg reading")
    parts = [f"{one}"
             f"{' (angles)' if kind == 'rad' else ''}: "
             f"{_mdb_text([v for k, u in enumerate(units) if u == kind for v in mdb[k]], kind)}"
             for kind in ("m", "rad") if kind in units]
    text += (f"<p>Minimal detectable bias (Baarda; the level above, power {POWER:g}): the "
             f"smallest error of one {word} its test detects with probability {POWER:g}. "
             "Along its worst direction, in noise standard deviations (table), and for a "
             f"single one over the fitted {word}s: {_e('; '.join(parts))}. A smaller "
             "error can pass unnoticed; it then shows only in the residuals and the "
             "goodness of fit.</p>")
    return text


def _fit_numbers(data: CertificateData) -> dict[str, float] | None:
    report = data.report
    if data.method == "inverse":
        v = report.get("validation")
        if not v:
            return None
        return {"chi2": v["chi2"], "dof": v["dof"], "chi2_per_dof": v["chi2_per_dof"],
                "p_value": v["p_value"]}
    if "chi2_per_dof" not in report:
        return None
    return {"chi2": report["chi2_per_dof"] * report["dof"], "dof": report["dof"],
            "chi2_per_dof": report["chi2_per_dof"], "p_value": report["p_value"]}


def _fit(data: CertificateData) -> str:
    fit = _fit_numbers(data)
    if fit is None:
        return _none("The report holds no goodness-of-fit test.")
    rows = [["χ² (noise-weighted misfit)", f"{fit['chi2']:.4g}"],
            ["degrees of freedom", f"{fit['dof']:.4g}"],
            ["χ² / dof (about 1 when the noise model holds)", f"{fit['chi2_per_dof']:.3g}"],
            ["p-value P(χ²_dof ≥ χ²)", f"{fit['p_value']:.3g}"]]
    checks = _checks(data)
    if checks:
        from gough_pin.calibration.fit_checks import SIGNIFICANCE

        rows[0][0] = "χ² (noise-weighted misfit of the data, plus the prior's)"
        rows += [["χ² of the data / of the prior", f"{checks['chi2_data']:.4g} / "
                  f"{checks['chi2_prior']:.4g}"],
                 ["data rows m / prior rows q", f"{checks['data_rows']} / "
                  f"{checks['prior_rows']}"],
                 ["unknowns determined p (dof = m + q − p)", checks["rank"]],
                 ["effective parameters tr H (what the data determine)",
                  f"{checks['effective_parameters']:.4g}"],
                 ["determined by the prior tr H_prior", f"{checks['prior_parameters']:.4g}"],
                 ["poor fit (refused) below", f"p = {SIGNIFICANCE:g}"]]
        moved = checks.get("moved_from_prior") or []
        if moved:
            rows.append(["estimates more than 3 prior σ from the drawing",
                         ", ".join(f"{m['unknown']} ({m['prior_sigmas']:+.1f} σ)"
                                   for m in moved)])
        if checks.get("refused"):
            rows.append(["refused (accepted with --accept-poor-fit)", checks.get("reason")
                         or "poor fit"])
    text = _table(["", ""], rows, "keyvalue")
    report = data.report
    if data.method == "inverse":
        holdout = (report.get("validation") or {}).get("holdout")
        if holdout:
            text += "<h3>Hold-out</h3>" + _table(["", ""], [
                ["poses held out of the fit", len(holdout["rows"])],
                ["leg-length residual rms, calibrated model", _length(holdout["residual_rms_m"])],
                ["rms the fit predicts (noise + parameter uncertainty)",
                 _length(holdout["predicted_rms_m"])],
                ["ratio (about 1: the model predicts poses it has not seen)",
                 f"{holdout['ratio']:.3g}"],
                ["the drawing (nominal model)", _length(holdout["nominal_rms_m"])]], "keyvalue")
        else:
            text += _none("No hold-out: calibrate ran without --holdout.")
    else:
        holdout = report.get("holdout")
        if holdout:
            ballbar = _kind(data) == "ballbar"  # distances: no frame, no position
            text += "<h3>Hold-out</h3>" + _table(["", ""], [
                [f"{_group_word(data)}s held out of the fit", _held_out_count(holdout)],
                [f"rms {'distance' if ballbar else 'prediction'} error, calibrated model",
                 _length(holdout["rms_after_m"])],
                ["the drawing" if ballbar else "the drawing, in the fitted frame",
                 _length(holdout["rms_drawing_m"])]],
                "keyvalue")
        else:
            text += _none("No hold-out: calibrate ran without --holdout.")
    return text


def _accuracy(data: CertificateData, maps: Any | None, why_not: str) -> str:
    if maps is None:
        return _none(why_not)
    stats = maps.statistics()
    if not stats:
        return _none("No pose of the grid is feasible on this platform: no map.")
    rows = []
    for when in ("before", "after"):
        p, o = stats.get(f"position_std_m_{when}"), stats.get(f"orientation_std_rad_{when}")
        if p:
            rows.append([when, _length(p["mean"]), _length(p["max"]), _angle(o["mean"]),
                         _angle(o["max"]), p["poses"]])
    text = ("<p>σ_P: the RMS position error (square root of the sum of the x, y, z variances) "
            "and σ_θ the RMS orientation error of the pose the robot reaches when commanded by "
            "its leg readings, predicted from the parameter covariance (before: the prior, the "
            "drawing's tolerance; after: the calibration's posterior), linearised; the "
            "measurement noise of the instrument is not included.</p>")
    if data.method == "forward":
        text += ("<p>Forward method: the covariance of the 42 geometry parameters in the "
                 "calibration's gauge; device frame, targets and encoder gains are not part "
                 "of the map.</p>")
    if _kind(data) == "ballbar":
        text += ("<p>A ballbar fixes neither the base nor the platform frame: these are the "
                 "pose errors in the frames of the calibration's gauge convention (those in "
                 "which the anchors and balls moved least from the drawing), not in frames "
                 "measured on the machine (only an instrument that sees them, e.g. a tracker "
                 "registered on datums, fixes those).</p>")
    text += _table(["", "mean σ_P", "max σ_P", "mean σ_θ", "max σ_θ", "grid poses"], rows)
    if "before" not in maps.position_std_m:
        text += _none("No map before calibration: the fit had no prior, so the report does "
                      "not know the drawing's tolerance (calibrate with --prior-std for one).")
    text += png_img(accuracy_map_figure(maps))
    return text


def _identifiability(data: CertificateData) -> str:
    text = ""
    analysis = data.report.get("identifiability")
    if data.method == "inverse":
        if not analysis:
            return _none("No identifiability analysis: the fit had no prior (an unregularized "
                         "fit has no prior to compare the posterior with).")
        improved, at_prior = analysis.get("improved", []), analysis.get("at_prior", [])
        text += (f"<p>{len(improved)} of {N_PARAMETERS} parameters clearly improved by the "
                 f"data; {len(at_prior)} stay at the drawing"
                 + (f" ({_e(', '.join(at_prior))})" if at_prior else "") + ".</p>")
        weak = analysis.get("weak_directions", [])
        if weak:
            text += "<p>Combinations weaker than the prior:</p><ul>" + "".join(
                f"<li><code>{_e(w)}</code></li>" for w in weak[:12]) + "</ul>"
        ratio_map = analysis.get("std_ratio", {})
        names = list(ratio_map)
        text += png_img(std_ratio_figure(names, np.array([ratio_map[n] for n in names])))
        return text
    report = data.report
    text += _table(["", ""], [["unknowns", len(data.names)],
                              ["gauge dimension (directions no measurement can see)",
                               report.get("gauge_dimension", "–")],
                              ["rank of the whitened Jacobian", report.get("rank", "–")]],
                   "keyvalue")
    weak = [w for w in report.get("warnings", []) if w.startswith("not determined")]
    text += ("<ul>" + "".join(f"<li><code>{_e(w)}</code></li>" for w in weak) + "</ul>"
             if weak else "<p>Every gauge-free combination is determined by the data.</p>")
    if data.prior_std_m is not None:
        names = data.names[:N_PARAMETERS]
        text += png_img(std_ratio_figure(names, data.std[:N_PARAMETERS] / data.prior_std_m))
    return text


def _provenance(data: CertificateData, report_path: str | None) -> str:
    record = data.record
    rows: list[list[object]] = []
    if report_path is not None:
        from gough_pin.calibration.certificate_record import sha256_of

        rows.append(["calibration report", f"{report_path} (sha256 {sha256_of(report_path)})"])
    if not record:
        return _table(["", ""], rows, "keyvalue") + _none(
            "No provenance recorded: the report predates the certificate record (re-run "
            "gough-pin calibrate).")
    provenance = record["provenance"]
    rows += [["date of the calibration (UTC)", provenance["date_utc"]],
             ["command line", " ".join(provenance["command_line"])],
             ["working directory", provenance["working_directory"]]]
    text = _table(["", ""], rows, "keyvalue")
    text += "<h3>Input files</h3>" + _table(
        ["option", "file", "SHA-256"],
        [[k, v["path"], v["sha256"] or "missing"] for k, v in provenance["inputs"].items()],
        "small")
    text += "<h3>Package versions</h3>" + _table(
        ["package", "version"], [[k, v] for k, v in provenance["versions"].items()])
    return text


STYLE = """
body { font-family: "DejaVu Sans", Arial, sans-serif; margin: 24px auto; max-width: 1150px;
       padding: 0 16px;
       color: #222; font-size: 14px; }
h1 { font-size: 24px; border-bottom: 2px solid #1f5fbf; padding-bottom: 6px; }
h2 { font-size: 19px; color: #1f5fbf; margin-top: 28px; border-bottom: 1px solid #ccc; }
h3 { font-size: 15px; }
table { border-collapse: collapse; margin: 8px 0; }
th, td { border: 1px solid #ccc; padding: 2px 8px; text-align: left; }
th { background: #eef2fa; }
table.numbers td, table.numbers th { text-align: right; font-variant-numeric: tabular-nums; }
table.small { font-size: 11px; }
table.keyvalue thead { display: none; }
table.keyvalue td:first-child { color: #555; }
.nodata { color: #8a5a00; background: #fff6e0; padding: 6px 10px; border-left: 4px solid #e0a000; }
img.figure { max-width: 100%; height: auto; display: block; margin: 10px 0; }
code { font-size: 12px; }
nav ol { columns: 2; }
@page { size: A4; margin: 12mm; }
@media print {
  h3, section > p:first-of-type { break-after: avoid; }
  body { margin: 0; padding: 0; max-width: none; font-size: 11px; }
  h2 { break-after: avoid; }
  img.figure, table { break-inside: avoid; }
  nav { display: none; }
}
"""


def certificate_html(report: dict[str, Any], report_path: str | None = None,
                     map_points: int = 25) -> str:
    """The certificate page (module docstring) of a calibration report mapping."""
    data = certificate_data(report)
    maps, why_not = None, ""
    covariance = data.geometry_covariance_m2
    if data.record is None:
        why_not = ("Not recorded: the report predates the certificate record, so the nominal "
                   "geometry the maps need is unknown (re-run gough-pin calibrate).")
    elif covariance is None:
        why_not = "The report holds no parameter covariance: no accuracy can be predicted."
    else:
        import gough_pin
        from gough_pin.calibration.accuracy_maps import accuracy_maps

        nominal = Geometry.from_dict(data.record["nominal_geometry"], source="report's nominal")
        platform = gough_pin.Platform.from_geometry(nominal)
        prior = data.prior_std_m
        maps = accuracy_maps(platform, covariance, None if prior is None else np.diag(prior**2),
                             points=map_points)
    builders = {
        "Summary": lambda: _summary(data, None if maps is None else maps.statistics()),
        "Instrument and noise model": lambda: _instrument(data),
        "Measurement plan and its certificate": lambda: _plan(data),
        "Identified parameters": lambda: _parameters(data),
        "Correlation matrix": lambda: _correlation(data),
        "Residuals": lambda: _residuals(data),
        "Outliers removed": lambda: _outliers(data),
        "Goodness of fit and hold-out": lambda: _fit(data),
        "Predicted pose accuracy over the workspace": lambda: _accuracy(data, maps, why_not),
        "Identifiability": lambda: _identifiability(data),
        "Provenance": lambda: _provenance(data, report_path),
    }
    body = []
    for number, title in enumerate(SECTIONS, start=1):
        body.append(f'<section id="{slug(title)}"><h2>{number}. {_e(title)}</h2>'
                    f"{builders[title]()}</section>")
    nav = "<nav><ol>" + "".join(f'<li><a href="#{slug(t)}">{_e(t)}</a></li>'
                                for t in SECTIONS) + "</ol></nav>"
    title = f"Calibration certificate: {_e(report.get('source') or report.get('measurements'))}"
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
            f"<title>{title}</title><style>{STYLE}</style></head><body>"
            f"<h1>{title}</h1>{nav}{''.join(body)}"
            f'<p class="small">Made by gough_pin ({_e(_version())}).</p></body></html>\n')


def _version() -> str:
    import gough_pin

    return f"gough_pin {gough_pin.__version__}"


def write_certificate_html(path: str | os.PathLike[str], page: str) -> Path:
    """Write the page atomically."""
    return write_text_atomic(path, page)


__all__ = ["SECTIONS", "CertificateData", "ReportInputError", "certificate_data",
           "certificate_html", "load_report", "print_pdf", "write_certificate_html"]
