"""The one validation of every fit (gough_pin.calibration.fit_checks), tried against brute
force: p-values uniform (KS), the effective parameter count against finite differences of the
nonlinear fit, the group statistic against the chi-square drop of a refit without the group,
the minimal detectable bias against its detection rate, and a gross error scanned over every
equation of a plan and every coordinate of a tracker data set."""

from __future__ import annotations

import re
from collections import Counter

import numpy as np
import pytest
from fit_experiments import (
    GAUSSIAN,
    gaussian_experiments,
    rig_platform,
    tracker_goodness_of_fit,
)
from scipy.stats import kstest

from gough_pin.calibration.device_experiments import perturbed_truth, simulate_measurements
from gough_pin.calibration.fit_checks import (
    SIGNIFICANCE,
    goodness_of_fit,
    group_tests,
)
from gough_pin.calibration.identification import identify, identify_batch
from gough_pin.calibration.validation import (
    inverse_linearization,
    validated_forward_identify,
    validated_identify,
)
from gough_pin.design.planner import plan
from gough_pin.kinematics import closed_form
from gough_pin.kinematics.workspace_sampling import random_feasible_poses
from gough_pin.measurement.devices import PointsDevice
from gough_pin.measurement.jacobian import leg_jacobians
from gough_pin.measurement.prior import default_prior_std
from gough_pin.measurement.simulation import simulate_experiments


@pytest.fixture(scope="module", params=["default", "telescope"])
def rig(request):
    """A rig, its 18-pose D plan, and 200 experiments whose truth is drawn from the prior
    (gaussian, the drawing's tolerance) with gaussian noise."""
    platform = rig_platform(request.param)
    g = platform.geometry
    poses = plan(platform, 18).poses
    prior = default_prior_std(g)
    rng = np.random.default_rng(1)
    trials = 200
    true = g.parameter_vector()[None] + rng.normal(0.0, 1.0, (trials, 42)) * prior
    measured, readings = gaussian_experiments(platform, poses, true, rng)
    return request.param, platform, poses, prior, measured, readings, true


def test_p_values_are_uniform_with_the_truth_drawn_from_the_prior(rig):
    name, platform, poses, prior, measured, readings, _ = rig
    estimates, _ = identify_batch(platform.geometry, measured, readings, GAUSSIAN, prior)
    p_values, effective = [], []
    for k in range(len(measured)):
        lin = inverse_linearization(platform.geometry, measured[k], readings[k], GAUSSIAN,
                                    prior, estimates[k])
        fit = goodness_of_fit(lin, np.ones(len(poses), dtype=bool))
        p_values.append(fit.p_value)
        effective.append(fit.effective_parameters)
        assert fit.dof == pytest.approx(6 * len(poses))  # m + q - p with q = p = 42
    assert kstest(p_values, "uniform").pvalue > 1e-3
    # what the data determine is below the 42 parameters, far below on the small stroke
    assert max(effective) < 42.0
    if name == "telescope":
        assert 20 < np.mean(effective) < 35
    # the validation reports the same statistic
    _, validation = validated_identify(platform, measured[0], readings[0], GAUSSIAN, prior)
    assert validation.p_value == pytest.approx(p_values[0], rel=1e-6)
    assert validation.effective_parameters == pytest.approx(effective[0], rel=1e-6)


def test_effective_count_equals_finite_differences_of_the_nonlinear_fit(rig):
    # generalized degrees of freedom: tr(dfit/dy) by moving every reading and refitting
    _, platform, poses, prior, measured, readings, _ = rig
    g = platform.geometry
    fit = identify(g, measured[0], readings[0], GAUSSIAN, prior)
    lin = inverse_linearization(g, measured[0], readings[0], GAUSSIAN, prior, fit.parameters)
    step = 0.05 * np.sqrt(GAUSSIAN.variances()[6])
    trace = 0.0
    for pose in range(len(poses)):
        change = np.empty((6, 6))
        for leg in range(6):
            moved = []
            for sign in (1.0, -1.0):
                shifted = readings[0].copy()
                shifted[pose, leg] += sign * step
                refit = identify(g, measured[0], shifted, GAUSSIAN, prior)
                moved.append(inverse_linearization(g, measured[0], shifted, GAUSSIAN, prior,
                                                   refit.parameters).residual[pose])
            change[:, leg] = (moved[0] - moved[1]) / (2 * step)
        unit = lin.row_to_white[pose]
        trace += np.trace((unit - change) @ np.linalg.inv(unit))
    analytic = goodness_of_fit(lin, np.ones(len(poses), dtype=bool)).effective_parameters
    assert analytic == pytest.approx(trace, rel=2e-3)
    assert analytic < 42.0


def test_group_statistic_is_the_chi_square_drop_of_a_refit_without_the_group(platform):
    poses = plan(platform, 18).poses
    sim = simulate_experiments(platform.geometry, poses, 1, seed=4, noise=GAUSSIAN)
    measured, readings = sim.measured_poses[0], sim.readings[0].copy()
    readings[3, 1] += 2e-4  # a moderate error, to have one large statistic
    prior = default_prior_std(platform.geometry)
    used = np.ones(18, dtype=bool)

    def chi2_without(dropped: int | None) -> tuple[float, object]:
        keep = np.ones((6, 18), dtype=bool)
        mask = used.copy()
        if dropped is not None:
            keep[:, dropped] = False
            mask[dropped] = False
        fit = identify(platform.geometry, measured, readings, GAUSSIAN, prior, keep=keep)
        lin = inverse_linearization(platform.geometry, measured, readings, GAUSSIAN, prior,
                                    fit.parameters)
        return goodness_of_fit(lin, mask).chi2, lin

    full, lin = chi2_without(None)
    tests = group_tests(lin, used)
    for group in (3, 0, 11):
        drop = full - chi2_without(group)[0]
        assert tests.statistic[group] == pytest.approx(drop, rel=0.02, abs=0.05)
    assert tests.flagged[3] and tests.flagged.sum() == 1


def test_minimal_detectable_bias_is_detected_with_the_stated_power(platform):
    poses = plan(platform, 18).poses
    prior = default_prior_std(platform.geometry)
    sim = simulate_experiments(platform.geometry, poses, 160, seed=8, noise=GAUSSIAN)
    clean = identify(platform.geometry, sim.measured_poses[0], sim.readings[0], GAUSSIAN, prior)
    lin = inverse_linearization(platform.geometry, sim.measured_poses[0], sim.readings[0],
                                GAUSSIAN, prior, clean.parameters)
    pose, leg = 7, 2
    mdb = group_tests(lin, np.ones(18, dtype=bool)).mdb_rows[pose, leg]
    assert 0 < mdb < 1e-3
    readings = sim.readings.copy()
    readings[:, pose, leg] += mdb
    estimates, _ = identify_batch(platform.geometry, sim.measured_poses, readings, GAUSSIAN,
                                  prior)
    detected = [group_tests(inverse_linearization(platform.geometry, sim.measured_poses[k],
                                                  readings[k], GAUSSIAN, prior, estimates[k]),
                            np.ones(18, dtype=bool)).flagged[pose]
                for k in range(len(estimates))]
    assert np.mean(detected) == pytest.approx(0.8, abs=0.1)


#: An accepted fit's estimates must lie within this many of their own std of the truth
#: (the largest over the unknowns) unless the error was one the data cannot detect.
FEW_SIGMA = 5.0


def _outcome(checks, diagnosis: str, group: int, error: float, undetectable: bool,
             line: str) -> str:
    """The outcome of a gross error on ``group``; an AssertionError for a forbidden one: an
    innocent group named or removed, a refusal that neither names the true group nor says the
    misfit cannot be placed, an accepted fit off the truth by more than :data:`FEW_SIGMA`
    std when the error was detectable."""
    if checks.refused:
        if checks.candidates:
            assert group in checks.candidates, (group, checks.candidates, diagnosis)
            assert line in diagnosis, (line, diagnosis)
            return "refused naming it" if checks.candidates == [group] else \
                f"refused naming it among {len(checks.candidates)}"
        assert not checks.placed and "cannot be placed" in diagnosis, (group, diagnosis)
        assert "\n" not in diagnosis  # one line in the CLI
        return "refused: cannot be placed"
    assert set(checks.removed) <= {group}, (group, checks.removed)
    if error <= FEW_SIGMA:
        return "accepted, it removed" if checks.removed else "accepted, nothing removed"
    assert undetectable and not checks.removed, (group, error, checks.removed)
    return "accepted: below its detectable bias, warned"


@pytest.fixture(scope="module")
def scan_plans(platform):
    """The default 8-pose plan and the default 18-pose plan (redundant), one seeded
    experiment each."""
    out = {}
    for n in (8, 18):
        sim = simulate_experiments(platform.geometry, plan(platform, n).poses, 1, seed=9)
        out[n] = sim.measured_poses[0], sim.readings[0], sim.true_parameters[0]
    return out


@pytest.mark.slow
@pytest.mark.parametrize("n, with_prior", [(8, False), (18, False), (18, True)])
@pytest.mark.parametrize("size", [0.02, 0.002])
def test_a_gross_reading_error_on_every_equation_is_removed_or_refused_honestly(
        platform, scan_plans, n, with_prior, size):
    """A reading error on every leg of every pose: the fit removes that pose, or refuses
    naming it (alone, or among poses each of which explains the misfit), or says the misfit
    cannot be placed; it never names or removes another pose, and an accepted fit is within
    a few std of the truth unless the error is below its pose's detectable bias and that
    pose is warned of as not redundant."""
    measured, readings, truth = scan_plans[n]
    prior = {} if with_prior else {"prior_std_m": None}
    _, clean = validated_identify(platform, measured, readings, first_line=2, **prior)
    assert not clean.poor and not clean.dropped
    weak = set(clean.checks.groups.not_redundant())
    assert bool(weak) == (n == 8)  # 8 poses and no prior check each other badly
    outcome = Counter()
    for row in range(n):
        for leg in range(6):
            wrong = readings.copy()
            wrong[row, leg] += size
            result, validation = validated_identify(platform, measured, wrong, first_line=2,
                                                    **prior)
            error = float(np.max(np.abs(result.parameters - truth) / result.predicted_std_m))
            line = f"line {row + 2}"
            undetectable = (size < clean.checks.groups.mdb_rows[row, leg] and row in weak
                            and re.search(rf"{line}\b", " ".join(validation.warnings(2)))
                            is not None)
            outcome[_outcome(validation.checks, validation.diagnosis, row, error,
                             undetectable, line)] += 1
    print(f"{size * 1e3:g} mm on each of the {6 * n} equations, {n} poses, "
          f"{'prior' if with_prior else 'no prior'}: {dict(outcome)}")
    if n == 18:  # redundant: every error is placed and removed
        assert outcome["accepted, it removed"] >= 0.95 * 6 * n


def test_a_pose_half_a_millimetre_off_removes_only_that_pose(platform):
    poses = plan(platform, 18).poses
    sim = simulate_experiments(platform.geometry, poses, 1, seed=6)
    for row in range(18):  # every pose, one of its position coordinates 0.5 mm off
        measured = sim.measured_poses[0].copy()
        measured[row, row % 3] += 5e-4
        _, validation = validated_identify(platform, measured, sim.readings[0])
        assert set(validation.dropped) <= {row}, row
        assert not validation.poor


def test_a_wrong_drawing_is_named(platform):
    from gough_pin.kinematics.geometry import parameter_names

    g = platform.geometry
    poses = plan(platform, 18).poses
    prior = default_prior_std(g)
    true = g.parameter_vector().copy()
    true[9] += 6 * prior[9]  # one parameter of the drawing 6 tolerances off
    measured, readings = gaussian_experiments(platform, poses, true[None],
                                              np.random.default_rng(2))
    measured, readings = measured[0], readings[0]
    _, validation = validated_identify(platform, measured, readings, GAUSSIAN, prior)
    moved = dict(validation.checks.moved)
    assert list(moved) == [parameter_names()[9]]
    assert moved[parameter_names()[9]] == pytest.approx(6.0, abs=0.5)
    assert "the drawing or the data is wrong" in validation.warnings()[0]
    _, honest = validated_identify(platform, measured, readings, GAUSSIAN, prior * 3)
    assert not honest.checks.moved


def test_the_default_8_pose_plan_never_names_an_innocent_pose(platform, scan_plans):
    # the defect: a 20 mm error on leg 1 of pose 3 was refused naming rows 0 and 1 ("56 %
    # of the misfit"); an error on pose 2 could explain it as well, and pose 2 is not
    # redundant for leg 1: the misfit cannot be placed
    measured, readings, _ = scan_plans[8]
    wrong = readings.copy()
    wrong[3, 0] += 0.02
    _, validation = validated_identify(platform, measured, wrong, prior_std_m=None,
                                       first_line=2)
    checks = validation.checks
    assert validation.poor and not checks.candidates and not checks.placed
    assert checks.untestable == [2] and not checks.removed
    assert "cannot be placed" in validation.diagnosis and "line 4" in validation.diagnosis
    assert "of the misfit" not in validation.diagnosis  # no rows named by their share
    # untestable (without it the fit loses rank), which is not GroupTests' "not redundant"
    assert ("pose line 4 cannot be tested: without it the fit loses rank or fails"
            in validation.diagnosis) and "not redundant" not in validation.diagnosis
    # independently: without pose 2, leg 1's seven parameters are all but undetermined (its
    # 7 x 7 leg Jacobian of the other poses has a condition number above 1e3); its error
    # would be absorbed by the fit
    rest = np.delete(leg_jacobians(platform.geometry, measured, wrong)[0], 2, axis=0)
    singular = np.linalg.svd(rest, compute_uv=False)
    assert singular[-1] / singular[0] < 1e-3


@pytest.fixture(scope="module")
def tracker(platform):
    """A points device with three targets, 12 poses, one simulated experiment."""
    g = platform.geometry
    scale = g.length_scale_m
    targets = np.array([[0.2, 0.0, 0.04], [-0.1, 0.18, 0.04], [-0.1, -0.18, 0.04]]) * scale
    device = PointsDevice(targets)
    poses = random_feasible_poses(platform, 12, seed=3)
    rng = np.random.default_rng(0)
    perturbation = 1e-3
    truth = perturbed_truth(g, device, perturbation, rng)
    commanded = closed_form.readings(poses, g.base_anchors, g.platform_anchors, g.leg_offsets)
    readings, measured = simulate_measurements(truth, commanded, poses, GAUSSIAN, rng)
    options = {"prior_std_m": perturbation / np.sqrt(3.0),
               "target_std_m": perturbation / np.sqrt(3.0), "platform_jacobian": "closed-form"}
    return device, readings, measured, truth, options


@pytest.mark.slow
def test_a_2_mm_error_on_every_tracker_coordinate_is_removed_or_refused_honestly(platform,
                                                                                tracker):
    from gough_pin.calibration.device_experiments import _truth_vector
    from gough_pin.measurement.gauge import align

    device, readings, measured, truth, options = tracker
    g = platform.geometry

    def error(fit) -> float:
        reference = _truth_vector(fit.model, truth)
        aligned = align(fit.model, fit.theta, reference)
        return float(np.max(np.abs(aligned[:42] - reference[:42]) / fit.std[:42]))

    clean, checks, _ = validated_forward_identify(g, device, readings, measured, GAUSSIAN,
                                                  **options)
    assert not checks.refused and not checks.removed and not checks.groups.not_redundant()
    outcome = Counter()
    for row in range(measured.shape[0]):
        for column in range(measured.shape[1]):
            wrong = measured.copy()
            wrong[row, column] += 2e-3
            fit, checks, text = validated_forward_identify(g, device, readings, wrong, GAUSSIAN,
                                                           first_line=2, **options)
            outcome[_outcome(checks, text, row, error(fit), False, f"line {row + 2}")] += 1
    print(f"2 mm on each of the {measured.size} tracker coordinates: {dict(outcome)}")
    assert outcome["accepted, it removed"] >= 0.9 * measured.size


def test_a_shot_half_a_millimetre_off_removes_only_that_shot(platform, tracker):
    device, readings, measured, _, options = tracker
    wrong = measured.copy()
    wrong[4, 1] += 5e-4
    _, checks, _ = validated_forward_identify(platform.geometry, device, readings, wrong,
                                              GAUSSIAN, **options)
    assert checks.removed == [4] and not checks.refused


def test_ambiguous_outliers_are_refused_naming_the_candidates(platform):
    # 8 poses and no prior: one redundant equation per leg, so a gross reading error is
    # explained as well by removing any one of the poses: the data cannot say which (on a
    # plan where every pose is redundant for every leg: greedy + DETMAX's; the default plan's
    # symmetric pairs leave poses without which a leg is all but undetermined, and there the
    # misfit cannot be placed: checked at the end)
    poses = plan(platform, 8, method="detmax").poses
    sim = simulate_experiments(platform.geometry, poses, 1, seed=9)
    readings = sim.readings[0].copy()
    readings[3, 0] += 0.02
    _, validation = validated_identify(platform, sim.measured_poses[0], readings,
                                       prior_std_m=None, first_line=2)
    assert validation.poor
    assert validation.checks.candidates == list(range(8))
    assert "line 5" in validation.diagnosis and "cannot say which" in validation.diagnosis
    # with the prior (the drawing's tolerance) the same error is placed and removed
    _, placed = validated_identify(platform, sim.measured_poses[0], readings)
    assert placed.dropped == [3] and not placed.poor
    # the default plan without the prior: refused all the same
    poses = plan(platform, 8).poses
    sim = simulate_experiments(platform.geometry, poses, 1, seed=9)
    readings = sim.readings[0].copy()
    readings[3, 0] += 0.02
    _, default = validated_identify(platform, sim.measured_poses[0], readings,
                                    prior_std_m=None, first_line=2)
    assert default.poor and default.checks.refused and not default.checks.candidates
    assert "cannot be placed" in default.diagnosis


def test_the_poor_fit_threshold_is_one_for_both_paths():
    from gough_pin.calibration import validation
    from gough_pin.cli import devices as cli_devices

    assert validation.POOR_FIT_P_VALUE == SIGNIFICANCE
    assert not hasattr(cli_devices, "POOR_FIT_P")


def test_device_fit_p_values_are_uniform_with_the_truth_drawn_from_the_prior(platform):
    # the tracker's 12 gauge freedoms are pinned by the prior (the point of each gauge orbit
    # nearest the drawing): counted among the unknowns, the prior residual taken there
    p_values = []
    for result in tracker_goodness_of_fit(platform, 100, 1e-3, 1e-3, np.random.default_rng(0)):
        assert result.rank == 57  # 45 gauge-free unknowns + 12 gauge directions
        assert result.effective_parameters < 45
        p_values.append(result.p_value)
    assert kstest(p_values, "uniform").pvalue > 1e-3


def test_calibrate_names_a_bad_tracker_shot_by_line(platform, tracker, tmp_path, capsys):
    import json

    import yaml

    from gough_pin.cli import main
    from gough_pin.measurement.device_measurements import write_points_csv

    device, readings, measured, _, _ = tracker
    targets = tmp_path / "targets.yaml"
    targets.write_text(yaml.safe_dump({"targets": device.targets_m.tolist()}))
    wrong = measured.copy()
    wrong[6, 4] += 2e-3  # one coordinate of row 6 (line 8), 2 mm off
    csv = tmp_path / "points.csv"
    write_points_csv(csv, readings, wrong)
    out = tmp_path / "cal.urdf"
    prior = str(1e-3 / np.sqrt(3.0))
    assert main(["calibrate", "--device", "points", "--targets", str(targets),
                 "--measurements", str(csv), "--out", str(out), "--prior-std", prior,
                 "--position-noise", "1e-5", "--reading-noise", "1e-5",
                 "--distribution", "gaussian"]) == 0
    captured = capsys.readouterr()
    assert "removed as outliers: line 8" in captured.err
    report = json.loads((tmp_path / "cal.report.json").read_text())
    assert report["validation"]["removed_groups"] == [{"row": 6, "line": 8}]
    assert report["validation"]["effective_parameters"] < report["validation"]["rank"]
    assert not report["validation"]["refused"]


def test_pose_device_in_an_unknown_frame_drops_the_bad_pose(platform):
    from gough_pin.measurement.devices import PoseDevice

    g = platform.geometry
    poses = random_feasible_poses(platform, 20, seed=11)
    rng = np.random.default_rng(3)
    truth = perturbed_truth(g, PoseDevice(), 1e-3, rng)
    commanded = closed_form.readings(poses, g.base_anchors, g.platform_anchors, g.leg_offsets)
    readings, measured = simulate_measurements(truth, commanded, poses, GAUSSIAN, rng)
    options = {"prior_std_m": 1e-3 / np.sqrt(3.0), "platform_jacobian": "closed-form"}
    _, clean, _ = validated_forward_identify(g, PoseDevice(), readings, measured, GAUSSIAN,
                                             **options)
    assert not clean.refused and not clean.removed
    wrong = measured.copy()
    wrong[13, 4] += 2e-3  # one orientation component 2 mrad off
    _, checks, _ = validated_forward_identify(g, PoseDevice(), readings, wrong, GAUSSIAN,
                                              **options)
    assert checks.removed == [13] and not checks.refused


def test_without_outlier_rejection_a_failing_pose_is_refused_naming_it(platform, scan_plans):
    """reject_outliers=False, 18 poses, leg 1 of pose 3 at 1.5x its minimal detectable bias:
    the global test passes, pose 3 fails its own test; the fit is refused naming pose 3
    (line 5) and saying rejection is off, not blaming the noise figures."""
    measured, readings, _ = scan_plans[18]
    _, clean = validated_identify(platform, measured, readings)
    wrong = readings.copy()
    wrong[3, 0] += 1.5 * clean.checks.groups.mdb_rows[3, 0]
    _, validation = validated_identify(platform, measured, wrong, reject_outliers=False,
                                       first_line=2)
    checks = validation.checks
    assert not checks.fit.poor  # independently: the global test alone passes
    assert list(np.flatnonzero(checks.groups.flagged & checks.groups.used)) == [3]
    assert checks.refused and not checks.removed
    assert "group 3 " in checks.reason and "outlier rejection is off" in checks.reason
    assert "line 5" in validation.diagnosis and "outlier rejection is off" in validation.diagnosis
    assert "noisier" not in validation.diagnosis and "units" not in validation.diagnosis


def test_a_misfit_no_single_pose_explains_is_diagnosed_as_unplaced(platform, scan_plans):
    """The default 8-pose plan with the prior, 20 mm on leg 3 of pose 0 and leg 4 of pose 1:
    no single pose explains the misfit; the reason says it cannot be placed and so does the
    diagnosis (the noise figures or units only as the other cause the reason names), and a
    prior part hundreds of times its expectation is not called "as stated"."""
    from gough_pin.calibration.validation import part_diagnosis

    measured, readings, _ = scan_plans[8]
    wrong = readings.copy()
    wrong[0, 2] += 0.02
    wrong[1, 3] += 0.02
    _, validation = validated_identify(platform, measured, wrong, first_line=2)
    checks = validation.checks
    assert checks.refused and not checks.placed and not checks.candidates
    assert checks.reason.startswith("the misfit cannot be placed")
    # the diagnosis opens with the reason's outcome; the noise model is only its other cause
    assert validation.diagnosis.startswith("what looks wrong: the misfit cannot be placed: no "
                                           "single pose explains it")
    assert "if the noise model is wrong: the data are noisier" in validation.diagnosis
    prior = checks.fit.prior
    assert prior.chi2 > 100 * prior.expected  # independently: far from its expectation
    assert "as stated" not in validation.diagnosis
    assert "the prior is as stated" not in part_diagnosis(checks.fit, "high")


def test_a_first_fit_that_does_not_converge_with_the_prior_does_not_advise_the_prior():
    """paired_3_6, its 8-pose plan, 20 mm on leg 4 of pose 1 and the default prior: the fit
    does not converge; the advice must not be to calibrate with the prior already in use."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from hexapods import ANY_HEXAPODS, HEXAPODS

    from gough_pin.errors import IdentificationError
    from gough_pin.kinematics.platform import Platform

    platform = Platform.from_geometry({**HEXAPODS, **ANY_HEXAPODS}["paired_3_6"]())
    sim = simulate_experiments(platform.geometry, plan(platform, 8).poses, 1, seed=9)
    wrong = sim.readings[0].copy()
    wrong[1, 3] += 0.02
    with pytest.raises(IdentificationError) as raised:
        validated_identify(platform, sim.measured_poses[0], wrong)
    assert "drawing's prior" not in str(raised.value)
    assert "gross error" in str(raised.value)


@pytest.mark.parametrize("failure", ["GeometryError", "MeasurementError"])
def test_a_refit_raising_without_a_pose_marks_it_untestable(platform, scan_plans, failure):
    """The real pose fit of the 18-pose plan with the prior, 2 mm on leg 1 of pose 3 (which
    the validation otherwise removes), wrapped so that every refit without pose 3 raises
    ``failure`` (an impossible geometry, a refused measurement): the validation does not
    crash; pose 3 cannot be removed or tested, and the misfit cannot be placed."""
    from gough_pin import errors
    from gough_pin.calibration.fit_checks import validate_fit
    from gough_pin.measurement.simulation import PAPER_NOISE

    measured, readings, _ = scan_plans[18]
    wrong = readings.copy()
    wrong[3, 0] += 2e-3
    prior = default_prior_std(platform.geometry)

    def refit(weights):
        if weights[3] == 0:
            raise getattr(errors, failure)("the refit without pose 3 failed")
        keep = np.repeat((weights > 0)[None, :], 6, axis=0)
        result = identify(platform.geometry, measured, wrong, PAPER_NOISE, prior, keep=keep)
        return inverse_linearization(platform.geometry, measured, wrong, PAPER_NOISE, prior,
                                     result.parameters), result

    checks, _ = validate_fit(refit, 18)
    assert checks.refused and not checks.placed and 3 not in checks.removed
    assert checks.untestable == [3]
    assert checks.reason.startswith("the misfit cannot be placed")
