"""Every README benchmark row, timed on the baseline commit and on this checkout, same run.

Run: python benchmarks/compare_baseline.py [--repeats N] [--rows NAME,NAME...] [--baseline REV]

Issue 16's "no benchmark row slower than today beyond noise": "today" is commit
:data:`BASELINE_COMMIT` (the code when the issue was filed).  It is checked out into a
temporary ``git worktree add --detach`` (removed at exit) and run in a worker subprocess with
that worktree first on ``PYTHONPATH``; a second worker runs this checkout.  Both workers get
``OPENBLAS_NUM_THREADS=1`` (and the OpenMP / MKL equivalents) and start in ``/`` so nothing
else is imported.  The two workers compute the SAME workload: the same platform, seeds, sizes
and calls; the modules moved between the commits (``kinematics/``, ``measurement/``, ...) so
each row calls the equivalent public function on each side through a small adapter
(:func:`_pick` tries the current module first, then the baseline's).  The last column of the
table, "check", is a number from each side's result (a log det, a mean error, an iteration
count) that shows both did the same work.

Procedure: for each row both workers build its inputs (untimed) and run it once (warm-up,
untimed); then ``repeats`` timed samples are taken interleaved, baseline, current, current,
baseline, baseline, current, ...  (the order alternates: the same code run against itself,
``--baseline HEAD``, read up to 10 % slower in the second place of a pair).  A sample is the
time of ``inner`` back-to-back calls divided by ``inner`` (``inner`` makes a sample of a fast
row last ~0.1 s), measured as the worker's CPU time (``time.process_time``) and as wall
time.  The verdict uses the CPU time: with one BLAS thread a worker computes on one core,
and on this shared 2-core machine the wall time also counts the time it waited for a core
(the wall medians are printed beside it).  Printed: the median of each side, the ratio
current / baseline, and the spread.

Rule: the *spread* of a row is the larger of the two sides' interquartile range of its CPU
samples divided by that side's median; a row is **slower beyond noise** when
``ratio > 1 + spread``.  Such a row is marked ``slower?`` and re-measured at the end by a
second interleaved pass of ``repeats`` samples; it is ``SLOWER`` only if the second pass says
so too.

What each row times (bundled platform unless named; README row in brackets):

* ``fk_batch_10k``   forward_kinematics_batch of 10 000 feasible poses to 1e-10 [batched FK]
* ``ik_500k``        inverse_kinematics of 500 000 poses [IK throughput]
* ``calib_batch``    identify_batch, per-leg, 1000 trials x 18 poses, prior 5e-3/sqrt 3
                     [Monte Carlo 1000 x 18, batched Gauss-Newton]
* ``calib_batch_gls`` the same, joint GLS estimator
* ``mc_per_leg``     monte_carlo(1000 trials, 18 random poses), per-leg estimator
* ``mc_gls``         monte_carlo(1000 trials, 18 random poses), joint GLS (default)
                     [Monte Carlo wall time, GLS vs per-leg]
* ``plan_default``   plan(new Platform, 18): the whole default job, continuous certificate
                     included [plan ... bench_platforms]
* ``simulate_default`` monte_carlo of that plan's 18 poses, 1000 trials, noise 1e-5 m
* ``plan_vh`` / ``simulate_vh``  the same on tests/hexapods.py's ``vertical_horizontal``
* ``d_relax_500``    solve_d_optimal_fast on 500 random candidates [D-optimal weights]
* ``cvxpy_d_500``    solve_relaxation(..., "D") (cvxpy + Clarabel) on the same 500
* ``a_relax_500``    solve_a_optimal_fast on the same 500 [A-optimal weights]
* ``d_relax_1e5``    solve_d_optimal_fast on 10^5 random candidates [10^5 candidates, D]
* ``detmax_2000``    detmax (rank-one), 2000 candidates, 18 points, 3 random starts [DETMAX]
* ``cont_cert``      continuous_bound of the per-leg corner plan [continuous certificate]
* ``joint_d_corners`` solve_d_optimal_joint on the 64 corners' joint information
                     [joint-information D relaxation]
* ``forward_pin`` / ``forward_cf``  forward_identify, 60 poses x 3 tracker targets, 57
                     unknowns, Pinocchio's / the closed-form platform Jacobian; check = LM
                     iterations [forward-method identification]
* ``inverse_gls_60`` identify (GLS) on the same 60 poses measured as full poses
* ``device_mc_points`` / ``device_mc_pose``  device_monte_carlo, 40 trials x 30 poses, 10
                     held out, 3 targets / a pose device (baseline: its per-trial loop)
                     [device Monte Carlo]
* ``device_plan``    plan(30 poses, 3-target device, 64 corners, no continuous certificate)
                     [device plan]
* ``block_d_corners`` / ``block_d_1000``  solve_d_optimal_joint of the 3-target device rows on
                     the 64 corners / 1000 random poses [block-factor D relaxation]
* ``serial_arm_300`` solve_d_optimal_joint, UR5, 27 base parameters, 300 configurations
                     [serial arm]
* ``import_urdf``    import_urdf of tests/foreign_models' CAD-style hexapod [import]
* ``load_foreign``   load_platform of the same file
* ``csv_read_10k``   read_measurements_csv of a 10 000-row measurement CSV [reading a CSV]

Not compared: the Bayesian study (4 min, a statistical result), the proven continuous bound
(bench_certificate.py: a fixed 60 s budget, and not in the baseline), ``command_table`` (not in
the baseline), and the reference solvers the README divides by (scipy loops, picos) except
cvxpy, which our relaxation builds.
"""

from __future__ import annotations

import argparse
import atexit
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

BASELINE_COMMIT = "d3be0a7"
REPO = Path(__file__).resolve().parent.parent
TARGETS = [[0.25, 0.0, 0.03], [-0.12, 0.21, 0.03], [-0.12, -0.21, 0.03]]
THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


# --------------------------------------------------------------------------- worker side

def _pick(*places: str) -> object:
    """The first ``module:name`` of ``places`` that imports from this worker's own checkout
    (current layout first, then the baseline's flat one; a module found elsewhere, e.g. by an
    editable install of another checkout lending the subpackages the baseline lacks, is
    skipped)."""
    import importlib

    import gough_pin

    root = os.path.dirname(os.path.abspath(gough_pin.__file__))
    errors = []
    for place in places:
        module, name = place.split(":")
        try:
            found = importlib.import_module(module)
        except (ImportError, AttributeError) as error:
            errors.append(f"{place}: {error}")
            continue
        if not os.path.abspath(found.__file__).startswith(root + os.sep):
            errors.append(f"{place}: found outside this checkout ({found.__file__})")
            continue
        if hasattr(found, name):
            return getattr(found, name)
        errors.append(f"{place}: no {name}")
    raise ImportError("; ".join(errors))


def _random_poses(platform, count: int, seed: int):
    return _pick("gough_pin.kinematics.workspace_sampling:random_feasible_poses",
                 "gough_pin.design.candidates:random_feasible_poses")(platform, count, seed=seed)


def _noise(**kwargs):
    return _pick("gough_pin.measurement.simulation:NoiseModel",
                 "gough_pin.calibration.simulation:NoiseModel")(**kwargs)


def _devices():
    return (_pick("gough_pin.measurement.devices:PointsDevice",
                  "gough_pin.calibration.devices:PointsDevice"),
            _pick("gough_pin.measurement.devices:PoseDevice",
                  "gough_pin.calibration.devices:PoseDevice"))


def _hexapod(name: str):
    """A test hexapod from the side's own tests/hexapods.py (check: same geometry)."""
    import gough_pin

    tests = str(Path(gough_pin.__file__).resolve().parent.parent / "tests")
    if tests not in sys.path:
        sys.path.insert(0, tests)
    from hexapods import HEXAPODS

    return gough_pin.Platform.from_geometry(HEXAPODS[name]())


Row = tuple[Callable[[], object], int, Callable[[object], float]]


def _row_fk() -> Row:
    import gough_pin

    platform = gough_pin.load_platform()
    readings = platform.inverse_kinematics(_random_poses(platform, 10_000, 1))
    return (lambda: platform.forward_kinematics_batch(readings, tolerance_m=1e-10), 4,
            lambda poses: float(abs(poses).sum()))


def _row_ik() -> Row:
    import numpy as np

    import gough_pin

    platform = gough_pin.load_platform()
    poses = np.tile(_random_poses(platform, 20_000, 2), (25, 1))
    return lambda: platform.inverse_kinematics(poses), 1, lambda q: float(q.sum())


def _calibration_setup():
    import numpy as np

    import gough_pin

    simulate = _pick("gough_pin.measurement.simulation:simulate_experiments",
                     "gough_pin.calibration.simulation:simulate_experiments")
    platform = gough_pin.load_platform()
    poses = _random_poses(platform, 18, 0)
    return platform, poses, simulate(platform.geometry, poses, 1000, seed=1), \
        np.full(42, 5e-3 / np.sqrt(3))


def _row_calib_batch(estimator: str) -> Callable[[], Row]:
    def row() -> Row:
        from gough_pin.calibration import identify_batch

        platform, _, sim, prior = _calibration_setup()
        return (lambda: identify_batch(platform.geometry, sim.measured_poses, sim.readings,
                                       prior_std_m=prior, estimator=estimator), 1,
                lambda out: float(abs(out[0]).mean()))
    return row


def _row_mc(estimator: str) -> Callable[[], Row]:
    def row() -> Row:
        from gough_pin.calibration import monte_carlo

        platform, poses, _, _ = _calibration_setup()
        return (lambda: monte_carlo(platform, poses, trials=1000, seed=1, perturbation_m=5e-3,
                                    estimator=estimator, show_progress=False), 1,
                lambda result: float(result.after_mean))
    return row


def _platform_rows(name: str) -> tuple[Callable[[], Row], Callable[[], Row]]:
    def setup():
        import gough_pin

        if name == "default":
            platform = gough_pin.load_platform()
        else:
            platform = _hexapod(name)
        scale = platform.geometry.length_scale_m / \
            gough_pin.reference_geometry().length_scale_m
        return platform, scale

    def plan_row() -> Row:
        import gough_pin
        from gough_pin.design.planner import plan

        platform, _ = setup()
        return (lambda: plan(gough_pin.Platform.from_geometry(platform.geometry), 18), 1,
                lambda result: float(result.log_det if hasattr(result, "log_det")
                                     else result.poses.sum()))

    def simulate_row() -> Row:
        from gough_pin.calibration import monte_carlo
        from gough_pin.design.planner import plan

        platform, scale = setup()
        noise = _noise(position_m=1e-5 * scale, reading_m=1e-5 * scale)
        poses = plan(platform, 18).poses
        return (lambda: monte_carlo(platform, poses, trials=1000, perturbation_m=5e-3 * scale,
                                    noise=noise, show_progress=False), 1,
                lambda result: float(result.after_mean))

    return plan_row, simulate_row


def _candidates(count: int, seed: int):
    import gough_pin
    from gough_pin.design.information import CandidateSet

    platform = gough_pin.load_platform()
    return CandidateSet.from_poses(platform.geometry, _random_poses(platform, count, seed))


def _row_d_500() -> Row:
    from gough_pin.design.approximate import solve_d_optimal_fast

    small = _candidates(500, 1)
    return lambda: solve_d_optimal_fast(small), 20, lambda r: float(r.log_det)


def _row_cvxpy_500() -> Row:
    from gough_pin.design.relaxation import solve_relaxation

    small = _candidates(500, 1)
    return lambda: solve_relaxation(small, "D"), 1, lambda r: float(r.log_det)


def _row_a_500() -> Row:
    from gough_pin.design.approximate import solve_a_optimal_fast

    small = _candidates(500, 1)
    return lambda: solve_a_optimal_fast(small), 5, lambda r: float(r.weights.max())


def _row_d_1e5() -> Row:
    from gough_pin.design.approximate import solve_d_optimal_fast

    big = _candidates(100_000, 2)
    return lambda: solve_d_optimal_fast(big), 1, lambda r: float(r.log_det)


def _row_detmax() -> Row:
    import numpy as np

    from gough_pin.design.exact import detmax

    medium = _candidates(2000, 3)
    rng = np.random.default_rng(0)
    starts = [rng.choice(medium.size, 18, replace=False) for _ in range(3)]
    return (lambda: [detmax(medium, s, allow_repeats=False, max_excursion=1) for s in starts],
            2, lambda designs: float(sum(int(d.indices.sum()) for d in designs)))


def _corner_setup():
    import gough_pin
    from gough_pin.design.planner import make_candidates

    platform = gough_pin.load_platform()
    return platform, make_candidates(platform, "corners")


def _row_cont_cert() -> Row:
    from gough_pin.design.continuous_certificate import continuous_bound
    from gough_pin.design.information import CandidateSet
    from gough_pin.design.planner import plan

    platform, pool = _corner_setup()
    base = plan(platform, 18, candidates=pool, continuous_certificate=False)
    candidates = CandidateSet.from_poses(platform.geometry, pool.poses)
    return (lambda: continuous_bound(platform, candidates, base.weights,
                                     stroke_margin=pool.stroke_margin), 1,
            lambda bound: float(getattr(bound, "max_variance", getattr(bound, "value", 0.0))))


def _row_joint_corners() -> Row:
    from gough_pin.design.joint_information import JointCandidateSet, solve_d_optimal_joint

    platform, pool = _corner_setup()
    joint = JointCandidateSet.from_poses(platform.geometry, pool.poses)
    return lambda: solve_d_optimal_joint(joint), 15, lambda r: float(r.log_det)


def _forward_setup():
    import numpy as np

    import gough_pin
    from gough_pin.calibration.device_experiments import perturbed_truth, simulate_measurements

    points_device, pose_device = _devices()
    platform = gough_pin.load_platform()
    g = platform.geometry
    noise = _noise(position_m=1e-5, reading_m=1e-5, distribution="gaussian")
    poses = _random_poses(platform, 60, 2)
    commanded = platform.inverse_kinematics(poses)
    rng = np.random.default_rng(0)
    device = points_device(np.array(TARGETS))
    truth = perturbed_truth(g, device, 1e-3, rng)
    readings, measured = simulate_measurements(truth, commanded, poses, noise, rng)
    pose_truth = perturbed_truth(g, pose_device(), 1e-3, rng, frame=np.eye(4))
    pose_readings, pose_rows = simulate_measurements(pose_truth, commanded, poses, noise, rng)
    return platform, device, noise, readings, measured, pose_readings, pose_rows


def _row_forward(kind: str) -> Callable[[], Row]:
    def row() -> Row:
        from gough_pin.calibration.forward_identification import forward_identify

        platform, device, noise, readings, measured, _, _ = _forward_setup()
        return (lambda: forward_identify(platform.geometry, device, readings, measured, noise,
                                         platform_jacobian=kind), 1 if kind == "pinocchio"
                else 3, lambda fit: float(fit.iterations))
    return row


def _row_inverse_60() -> Row:
    from gough_pin.calibration import identify

    platform, _, noise, _, _, pose_readings, pose_rows = _forward_setup()
    return (lambda: identify(platform, pose_rows, pose_readings, noise=noise), 10,
            lambda fit: float(abs(fit.parameters).sum()))


def _row_device_mc(kind: str) -> Callable[[], Row]:
    def row() -> Row:
        import numpy as np

        import gough_pin
        from gough_pin.calibration.device_experiments import device_monte_carlo

        points_device, pose_device = _devices()
        device = points_device(np.array(TARGETS)) if kind == "points" else pose_device()
        platform = gough_pin.load_platform()
        poses = _random_poses(platform, 30, 2)
        held = _random_poses(platform, 10, 3)
        return (lambda: device_monte_carlo(platform.geometry, device, poses, held, trials=40,
                                           seed=0), 1,
                lambda study: float(study.after_mean))
    return row


def _row_device_plan() -> Row:
    import numpy as np

    from gough_pin.design.planner import plan

    platform, pool = _corner_setup()
    device = _devices()[0](np.array(TARGETS))
    return (lambda: plan(platform, 30, candidates=pool, device=device,
                         continuous_certificate=False), 5,
            lambda result: float(result.poses.sum()))


def _row_block(which: str) -> Callable[[], Row]:
    def row() -> Row:
        import numpy as np

        from gough_pin.design.device_information import (
            DeviceRows,
            device_candidate_set,
            device_model,
        )
        from gough_pin.design.joint_information import solve_d_optimal_joint

        platform, pool = _corner_setup()
        device = _devices()[0](np.array(TARGETS))
        noise = _noise(position_m=1e-5, reading_m=1e-5, distribution="gaussian")
        factor_map = DeviceRows(device_model(platform.geometry, device), noise)
        poses = pool.poses if which == "corners" else _random_poses(platform, 1000, 8)
        rows = device_candidate_set(factor_map, poses)
        return (lambda: solve_d_optimal_joint(rows, tolerance=1e-5),
                5 if which == "corners" else 1, lambda r: float(r.log_det))
    return row


def _row_serial_arm() -> Row:
    import numpy as np
    import pinocchio as pin

    from gough_pin.design.joint_information import JointCandidateSet, solve_d_optimal_joint

    load_arm = _pick("gough_pin.measurement.serial_arm:load_arm", "gough_pin.serial_arm:load_arm")
    base_columns = _pick("gough_pin.measurement.serial_arm:base_columns",
                         "gough_pin.serial_arm:base_columns")
    arm = load_arm()
    tracker = pin.SE3(pin.exp3(np.array([0.1, -0.2, 2.5])), np.array([2.0, 0.5, -0.3]))
    q = arm.random_configurations(300, seed=2)
    regressor = arm.jacobian(q, np.array([0.0, 0.05, 0.10]), tracker.homogeneous)
    columns, _ = base_columns(regressor.reshape(-1, arm.n_unknowns))
    rows = JointCandidateSet(poses=q, factors=regressor[:, :, columns] / 1e-5)
    return lambda: solve_d_optimal_joint(rows), 3, lambda r: float(r.log_det)


def _foreign_urdf() -> Path:
    # the current checkout's test model for both sides: the same input file
    return REPO / "tests" / "foreign" / "cad_export" / "hexapod.urdf"


def _row_import() -> Row:
    import warnings

    import_urdf = _pick("gough_pin.kinematics.model_import:import_urdf",
                        "gough_pin.model_import:import_urdf")
    warnings.simplefilter("ignore")
    urdf = _foreign_urdf()
    return (lambda: import_urdf(urdf), 10,
            lambda model: float(abs(model.geometry.parameter_vector()).sum()))


def _row_load_foreign() -> Row:
    import warnings

    import gough_pin

    warnings.simplefilter("ignore")
    urdf = _foreign_urdf()
    return (lambda: gough_pin.load_platform(urdf), 5,
            lambda platform: float(abs(platform.geometry.parameter_vector()).sum()))


def _row_csv() -> Row:
    import numpy as np

    import gough_pin

    read = _pick("gough_pin.measurement.measurements:read_measurements_csv",
                 "gough_pin.measurements:read_measurements_csv")
    write = _pick("gough_pin.measurement.measurements:write_measurements_csv",
                  "gough_pin.measurements:write_measurements_csv")
    platform = gough_pin.load_platform()
    poses = np.tile(_random_poses(platform, 1000, 1), (10, 1))
    folder = tempfile.mkdtemp()
    path = Path(folder) / "rows.csv"
    write(path, poses, platform.inverse_kinematics(poses))
    return lambda: read(path), 1, lambda out: float(out[0].sum())


_PLAN_DEFAULT, _SIMULATE_DEFAULT = _platform_rows("default")
_PLAN_VH, _SIMULATE_VH = _platform_rows("vertical_horizontal")

#: name -> (README row it reproduces, setup returning (run, inner, check))
ROWS: dict[str, tuple[str, Callable[[], Row]]] = {
    "fk_batch_10k": ("batched FK, 10 000 poses", _row_fk),
    "ik_500k": ("IK, 500 000 poses", _row_ik),
    "calib_batch": ("identify_batch per-leg, 1000 x 18", _row_calib_batch("per-leg")),
    "calib_batch_gls": ("identify_batch joint GLS, 1000 x 18", _row_calib_batch("gls")),
    "mc_per_leg": ("monte_carlo 1000 x 18, per-leg", _row_mc("per-leg")),
    "mc_gls": ("monte_carlo 1000 x 18, joint GLS", _row_mc("gls")),
    "plan_default": ("plan, bundled platform", _PLAN_DEFAULT),
    "simulate_default": ("simulate 1000 x 18, bundled", _SIMULATE_DEFAULT),
    "plan_vh": ("plan, vertical_horizontal", _PLAN_VH),
    "simulate_vh": ("simulate 1000 x 18, vertical_horizontal", _SIMULATE_VH),
    "d_relax_500": ("D relaxation, 500 candidates", _row_d_500),
    "cvxpy_d_500": ("cvxpy + Clarabel D, 500 candidates", _row_cvxpy_500),
    "a_relax_500": ("A relaxation, 500 candidates", _row_a_500),
    "d_relax_1e5": ("D relaxation, 1e5 candidates", _row_d_1e5),
    "detmax_2000": ("DETMAX rank-one, 2000 cand., 3 starts", _row_detmax),
    "cont_cert": ("continuous certificate, corners", _row_cont_cert),
    "joint_d_corners": ("joint D relaxation, 64 corners", _row_joint_corners),
    "forward_pin": ("forward id. 60 x 3 targets, Pinocchio J", _row_forward("pinocchio")),
    "forward_cf": ("forward id. 60 x 3 targets, closed form", _row_forward("closed-form")),
    "inverse_gls_60": ("inverse GLS, 60 full poses", _row_inverse_60),
    "device_mc_points": ("device MC 40 x 30, 3 targets", _row_device_mc("points")),
    "device_mc_pose": ("device MC 40 x 30, pose device", _row_device_mc("pose")),
    "device_plan": ("device plan, 30 of 64 corners", _row_device_plan),
    "block_d_corners": ("block-factor D, 64 corners", _row_block("corners")),
    "block_d_1000": ("block-factor D, 1000 random", _row_block("random")),
    "serial_arm_300": ("serial arm UR5, 300 configurations", _row_serial_arm),
    "import_urdf": ("import_urdf, CAD-style hexapod", _row_import),
    "load_foreign": ("load_platform, CAD-style hexapod", _row_load_foreign),
    "csv_read_10k": ("read a 10 000-row CSV", _row_csv),
}


def worker(root: str) -> None:
    """Serve requests on stdin, one JSON line each: ``{"setup": row}`` builds the row and runs
    it once (answer: its check), ``{"time": row}`` answers one timed sample [s per call]."""
    import gough_pin

    assert str(Path(gough_pin.__file__).resolve()).startswith(str(Path(root).resolve())), \
        gough_pin.__file__
    built: dict[str, Row] = {}
    print(json.dumps({"ready": gough_pin.__file__}), flush=True)
    for line in sys.stdin:
        request = json.loads(line)
        try:
            if "setup" in request:
                name = request["setup"]
                run, inner, check = ROWS[name][1]()
                built[name] = (run, inner, check)
                answer = {"check": check(run())}
            else:
                run, inner, _ = built[request["time"]]
                start, start_cpu = time.perf_counter(), time.process_time()
                for _ in range(inner):
                    run()
                answer = {"seconds": (time.perf_counter() - start) / inner,
                          "cpu_seconds": (time.process_time() - start_cpu) / inner}
        except Exception as error:  # reported as the row's failure, the run goes on
            answer = {"error": f"{type(error).__name__}: {error}"}
        print(json.dumps(answer), flush=True)


# --------------------------------------------------------------------------- parent side

class Worker:
    """A worker subprocess on one checkout."""

    def __init__(self, root: str) -> None:
        env = dict(os.environ, PYTHONPATH=root)
        for variable in THREAD_VARIABLES:
            env[variable] = "1"
        self.process = subprocess.Popen(
            [sys.executable, str(Path(__file__).resolve()), "--worker", root], env=env,
            cwd="/", stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        assert "ready" in self._read()

    def _read(self) -> dict:
        line = self.process.stdout.readline()
        if not line:
            raise RuntimeError("worker exited")
        return json.loads(line)

    def ask(self, request: dict) -> dict:
        self.process.stdin.write(json.dumps(request) + "\n")
        self.process.stdin.flush()
        return self._read()

    def close(self) -> None:
        self.process.stdin.close()
        self.process.wait()


def baseline_checkout(revision: str) -> str:
    """A temporary detached git worktree of ``revision`` (removed at exit)."""
    folder = os.path.join(tempfile.mkdtemp(), "baseline")
    subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", folder, revision],
                   check=True, capture_output=True)
    atexit.register(subprocess.run, ["git", "-C", str(REPO), "worktree", "remove", "--force",
                                     folder], capture_output=True)
    return folder


def relative_spread(samples: list[float]) -> float:
    """Interquartile range over the median."""
    q1, _, q3 = statistics.quantiles(samples, n=4, method="inclusive")
    return (q3 - q1) / statistics.median(samples)


def _seconds(value: float) -> str:
    return f"{value * 1e3:.2f} ms" if value < 1 else f"{value:.3f} s"


def measure(baseline: Worker, current: Worker, name: str, repeats: int) -> dict:
    """``repeats`` interleaved samples of row ``name`` on both workers (already set up)."""
    wall: tuple[list[float], list[float]] = ([], [])
    cpu: tuple[list[float], list[float]] = ([], [])
    for repeat in range(repeats):
        # baseline, current, current, baseline, ...: the same code measured in both places of
        # a pair read up to 10 % slower in the second (`--baseline HEAD`)
        order = (0, 1) if repeat % 2 == 0 else (1, 0)
        for which in order:
            answer = (baseline, current)[which].ask({"time": name})
            wall[which].append(answer["seconds"])
            cpu[which].append(answer["cpu_seconds"])
    base, now = statistics.median(cpu[0]), statistics.median(cpu[1])
    spread = max(relative_spread(cpu[0]), relative_spread(cpu[1]))
    return {"base": base, "now": now, "ratio": now / base, "spread": spread,
            "slower": now / base > 1 + spread,
            "wall_ratio": statistics.median(wall[1]) / statistics.median(wall[0]),
            "wall_base": statistics.median(wall[0]), "wall_now": statistics.median(wall[1])}


HEADER = ("| row | what | baseline CPU | current CPU | current / baseline | spread | verdict | "
          "wall: baseline, current, ratio | check (baseline / current) |\n"
          "|---|---|---|---|---|---|---|---|---|")


def _line(name: str, m: dict, checks: str, verdict: str) -> str:
    return (f"| {name} | {ROWS[name][0]} | {_seconds(m['base'])} | {_seconds(m['now'])} | "
            f"{m['ratio']:.2f} | {m['spread']:.2f} | {verdict} | {_seconds(m['wall_base'])}, "
            f"{_seconds(m['wall_now'])}, {m['wall_ratio']:.2f} | {checks} |")


def compare(names: list[str], repeats: int, revision: str) -> None:
    baseline = Worker(baseline_checkout(revision))
    current = Worker(str(REPO))
    started = time.perf_counter()
    print(f"baseline {revision} vs this checkout ({REPO}); OPENBLAS_NUM_THREADS=1; "
          f"medians of {repeats} interleaved samples", flush=True)
    print(HEADER, flush=True)
    flagged: dict[str, str] = {}
    for name in names:
        setups = [side.ask({"setup": name}) for side in (baseline, current)]
        failed = [s["error"] for s in setups if "error" in s]
        if failed:
            print(f"| {name} | {ROWS[name][0]} | | | | | FAILED: {'; '.join(failed)} | | |",
                  flush=True)
            continue
        checks = f"{setups[0]['check']:.6g} / {setups[1]['check']:.6g}"
        m = measure(baseline, current, name, repeats)
        if m["slower"]:
            flagged[name] = checks
        print(_line(name, m, checks, "slower?" if m["slower"] else "ok"), flush=True)
    if flagged:
        print(f"\nre-measured (a second interleaved pass of {repeats}; SLOWER = slower beyond "
              "noise in both passes):", flush=True)
        print(HEADER, flush=True)
        for name, checks in flagged.items():
            m = measure(baseline, current, name, repeats)
            print(_line(name, m, checks, "SLOWER" if m["slower"] else "ok (noise)"),
                  flush=True)
    baseline.close()
    current.close()
    print(f"\nwall time {time.perf_counter() - started:.0f} s")


def main() -> None:
    if len(sys.argv) > 2 and sys.argv[1] == "--worker":
        worker(sys.argv[2])
        return
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--rows", default="", help="comma-separated row names (default all: "
                        + ", ".join(ROWS) + ")")
    parser.add_argument("--baseline", default=BASELINE_COMMIT, help="git revision to compare")
    args = parser.parse_args()
    names = [n for n in args.rows.split(",") if n] or list(ROWS)
    unknown = sorted(set(names) - set(ROWS))
    if unknown:
        parser.error(f"unknown rows {unknown}; known: {', '.join(ROWS)}")
    if args.repeats < 5:
        parser.error("--repeats must be at least 5 (the spread needs quartiles)")
    compare(names, args.repeats, args.baseline)


if __name__ == "__main__":
    main()
