"""The ``gough-pin`` command line: urdf, summary, plan, simulate, calibrate, view.

Every subcommand prints a one-line error and exits 2 on bad input (``--debug`` shows the
traceback); every output file is written atomically.
"""

from __future__ import annotations

import argparse
import signal
import sys
from collections.abc import Callable, Sequence

import numpy as np

import gough_pin
from gough_pin.errors import GoughPinError

EPILOG_EXAMPLES = {
    "urdf": "example: gough-pin urdf --geometry urdf/gough.yaml --out my_robot.urdf",
    "summary": "example: gough-pin summary --urdf urdf/gough.urdf",
    "plan": "example: gough-pin plan -n 18 --candidates random:10000 --out plan.json",
    "simulate": "example: gough-pin simulate --plan plan.json --trials 1000 --out report.json "
                "--measurements-out measured.csv",
    "calibrate": "example: gough-pin calibrate --measurements measured.csv --out calibrated.urdf",
    "view": "example: gough-pin view --plan plan.json --html plan.html",
    "compare": "example: gough-pin compare --candidates corners --trials 1000 --out cmp.json",
}


def _platform(args: argparse.Namespace) -> gough_pin.Platform:
    return gough_pin.load_platform(getattr(args, "urdf", None))


def cmd_urdf(args: argparse.Namespace) -> int:
    from gough_pin.geometry import Geometry
    from gough_pin.urdf import write_urdf

    geometry = Geometry.from_yaml(args.geometry)
    urdf, side = write_urdf(geometry, args.out)
    print(f"wrote {urdf} and {side}")
    return 0


def cmd_summary(args: argparse.Namespace) -> int:
    from gough_pin.design.candidates import corner_poses
    from gough_pin.geometry import POSE_COORDINATES
    from gough_pin.units import format_length

    platform = _platform(args)
    g = platform.geometry
    print(platform)
    stroke = g.stroke_m
    print(f"length scale (mean home leg) {format_length(platform.length_scale_m)}, stroke "
          f"{format_length(stroke)} ({format_length(g.reading_range[0], stroke)} .. "
          f"{format_length(g.reading_range[1], stroke)})")
    if g.parameter_std_m is not None:
        print(f"manufacturing tolerance (prior std) {format_length(g.parameter_std_m.max())}")
    workspace = platform.workspace()
    print(f"workspace extent over {workspace.poses.shape[0]} feasible poses explored from the "
          "readings (absolute; angles in deg):")
    extent = workspace.limits
    for k, name in enumerate(POSE_COORDINATES):
        low, high = extent[k]
        if k < 3:
            text = f"{format_length(low, stroke)} .. {format_length(high, stroke)}"
        else:
            text = f"{np.degrees(low):+.4g} .. {np.degrees(high):+.4g} deg"
        print(f"  {name:3s} {text}")
    if g.has_pose_limits:
        print("controller pose limits (relative to home):")
        for k, name in enumerate(POSE_COORDINATES):
            low, high = g.pose_limits[k]
            if np.isfinite(low) or np.isfinite(high):
                text = (f"{format_length(low, stroke)} .. {format_length(high, stroke)}" if k < 3
                        else f"{np.degrees(low):+.4g} .. {np.degrees(high):+.4g} deg")
                print(f"  {name:3s} {text}")
    home = g.home_pose
    readings = platform.inverse_kinematics(home)
    at_end = np.isclose(readings, g.reading_range[0], atol=1e-6 * stroke, rtol=0) | np.isclose(
        readings, g.reading_range[1], atol=1e-6 * stroke, rtol=0)
    if at_end.any():
        print(f"home pose: legs {', '.join(str(k + 1) for k in np.flatnonzero(at_end))} at a "
              "stroke end")
    print(f"home conditioning (inverse condition number): {platform.conditioning(home):.4f}")
    corners = corner_poses(platform)
    print(f"corners: {corners.n_corners_feasible} of {corners.n_corners} stroke-end reading "
          "vectors give a feasible pose")
    back = platform.forward_kinematics(readings)
    error = np.abs(back[:3] - home[:3]).max() / platform.length_scale_m
    print(f"round trip at home: |FK(IK(X)) - X| = {error:.2e} of the length scale, "
          f"{np.abs(back[3:] - home[3:]).max():.2e} rad")
    return 0


def cmd_plan(args: argparse.Namespace) -> int:
    from gough_pin.design.planner import plan
    from gough_pin.plan_file import write_plan

    platform = _platform(args)
    result = plan(platform, n=args.n, candidates=args.candidates, method=args.method,
                  criterion=args.criterion, seed=args.seed, allow_repeats=args.allow_repeats,
                  solver=args.solver, n_starts=args.n_starts)
    write_plan(args.out, result.to_dict(platform_source=str(platform.source)))
    print(result.summary())
    print(f"wrote {args.out}")
    if args.plot:
        from gough_pin.design.plan_plot import plot_plan

        plot_plan(result, platform.geometry, args.plot)
        print(f"wrote {args.plot}")
    return 0


def cmd_simulate(args: argparse.Namespace) -> int:
    from gough_pin.calibration.monte_carlo import PAPER_FIGURE3_M, monte_carlo
    from gough_pin.calibration.simulation import NoiseModel, simulate_experiments
    from gough_pin.fileio import write_json_atomic
    from gough_pin.measurements import write_measurements_csv
    from gough_pin.plan_file import read_plan

    platform = _platform(args)
    poses, _ = read_plan(args.plan)
    noise = NoiseModel(position_m=args.position_noise, angle_rad=np.radians(args.angle_noise_deg),
                       reading_m=args.reading_noise, distribution=args.distribution)
    prior = "perturbation" if args.prior_std is None else _prior_arg(args.prior_std)
    result = monte_carlo(platform, poses, trials=args.trials, seed=args.seed,
                         perturbation_m=args.perturbation, noise=noise, prior_std_m=prior)
    report = result.to_dict()
    if result.prior_std is not None:
        from gough_pin.calibration.identifiability import identifiability

        analysis = identifiability(platform.geometry, poses, result.prior_std, noise)
        report["identifiability"] = analysis.as_dict()
        print(analysis.summary())
    if result.after_mean > result.before_mean:
        print("warning: the calibration makes the parameters worse on average "
              f"({result.after_mean:.3g} m after vs {result.before_mean:.3g} m before): the "
              "poses cannot identify the full model; calibrate with a prior (--prior-std)",
              file=sys.stderr)
    report["paper_figure3_m"] = PAPER_FIGURE3_M
    report["plan"] = str(args.plan)
    if args.measurements_out:
        one = simulate_experiments(platform.geometry, poses, 1, seed=args.seed + 1,
                                   perturbation_m=args.perturbation, noise=noise)
        true_geometry = platform.geometry.with_parameters(one.true_parameters[0])
        truth = args.truth_out or str(args.measurements_out).rsplit(".", 1)[0] + ".truth.yaml"
        report["simulated_measurements"] = {"csv": str(args.measurements_out),
                                            "true_geometry": truth}
    write_json_atomic(args.out, report)
    if args.measurements_out:
        true_geometry.to_yaml(truth)
        write_measurements_csv(args.measurements_out, one.measured_poses[0], one.readings[0])
        print(f"wrote simulated measurements {args.measurements_out} (true robot in {truth})")
    print(result)
    print(f"wrote {args.out}")
    if args.plot:
        from gough_pin.calibration.figures import plot_monte_carlo

        plot_monte_carlo(result, args.plot)
        print(f"wrote {args.plot}")
    return 0


def cmd_calibrate(args: argparse.Namespace) -> int:
    from gough_pin.calibration.identifiability import identifiability
    from gough_pin.calibration.identification import identify
    from gough_pin.calibration.report import calibration_report
    from gough_pin.calibration.simulation import NoiseModel
    from gough_pin.fileio import write_json_atomic
    from gough_pin.measurements import read_measurements_csv
    from gough_pin.urdf import write_urdf

    platform = _platform(args)
    poses, readings = read_measurements_csv(args.measurements, platform.geometry)
    noise = NoiseModel(position_m=args.position_noise, angle_rad=np.radians(args.angle_noise_deg),
                       reading_m=args.reading_noise, distribution=args.distribution)
    prior = "geometry" if args.prior_std is None else _prior_arg(args.prior_std)
    result = identify(platform, poses, readings, noise=noise, prior_std_m=prior)
    analysis = None if result.prior_std_m is None else identifiability(
        platform.geometry, poses, result.prior_std_m, noise)
    report = calibration_report(platform.geometry, result, str(args.measurements), analysis)
    for warning in report["warnings"]:
        print(f"warning: {warning}", file=sys.stderr)
    out = args.out
    stem = str(out)[:-5] if str(out).endswith(".urdf") else str(out)
    yaml_path, report_path = stem + ".yaml", stem + ".report.json"
    write_json_atomic(report_path, report)
    result.geometry.to_yaml(yaml_path)
    write_urdf(result.geometry, stem + ".urdf")
    print(report["text"])
    print(f"wrote {stem}.urdf (+ .closures.yaml), {yaml_path} and {report_path}")
    return 0


def _prior_arg(text: str) -> float | None:
    """``--prior-std``: a number of metres, or ``none`` for no prior."""
    if text.strip().lower() == "none":
        return None
    try:
        value = float(text)
    except ValueError:
        raise GoughPinError(f"--prior-std must be a length in m or 'none', got {text!r}") from None
    if not np.isfinite(value) or value <= 0:
        raise GoughPinError(f"--prior-std must be > 0 m, got {text!r}")
    return value


def _add_noise_options(command: argparse.ArgumentParser) -> None:
    command.add_argument("--position-noise", type=float, default=1e-5,
                         help="pose position noise [m] (default 1e-5)")
    command.add_argument("--angle-noise-deg", type=float, default=0.01,
                         help="pose angle noise [deg] (default 0.01)")
    command.add_argument("--reading-noise", type=float, default=1e-5,
                         help="leg reading noise [m] (default 1e-5)")
    command.add_argument("--distribution", default="uniform", choices=["uniform", "gaussian"],
                         help="noise figures are half-widths (uniform) or std (gaussian)")


def _raise_interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def cmd_view(args: argparse.Namespace) -> int:
    # a kill must still stop the meshcat server: turn SIGTERM into KeyboardInterrupt before
    # any server exists, so the with-block below always closes it
    previous = signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        return _view(args)
    except KeyboardInterrupt:
        return 0
    finally:
        signal.signal(signal.SIGTERM, previous)


def _view(args: argparse.Namespace) -> int:
    import time

    from gough_pin.plan_file import read_plan
    from gough_pin.viz import PlatformViewer

    platform = _platform(args)
    poses, payload = read_plan(args.plan) if args.plan else (None, {})
    with PlatformViewer(platform) as viewer:
        if poses is not None:
            count = payload.get("candidate_poses_count")
            if args.candidates:
                from gough_pin.design.planner import make_candidates

                viewer.show_poses(make_candidates(platform, args.candidates).poses,
                                  "candidates", chosen=False)
            viewer.show_poses(poses, "chosen")
            viewer.display(poses[0])
            if args.workspace:
                viewer.show_workspace()
            if not args.no_animate:
                report = viewer.animate(poses, steps_per_segment=args.steps)
                print(f"animation: {report.frames} frames, {report.via_home} segments via home, "
                      f"{report.infeasible_segments} infeasible"
                      + (f" ({count} candidates in the plan's set)" if count else ""))
        if args.html:
            viewer.save_html(args.html)
            print(f"wrote {args.html}")
            return 0
        print(f"meshcat viewer at {viewer.url} (Ctrl-C to stop)", flush=True)
        if args.seconds is None:
            while True:
                time.sleep(1.0)
        time.sleep(args.seconds)
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from gough_pin.design.compare import compare_methods, markdown_table, rows_as_dicts
    from gough_pin.fileio import write_json_atomic

    platform = _platform(args)
    methods = tuple(m.strip() for m in args.methods.split(",") if m.strip())
    rows, _ = compare_methods(platform, args.n, candidates=args.candidates, methods=methods,
                              trials=args.trials, seed=args.seed, n_starts=args.n_starts)
    table = markdown_table(rows)
    write_json_atomic(args.out, {"platform": str(platform.source), "rows": rows_as_dicts(rows),
                                 "markdown": table})
    print(table)
    print(f"wrote {args.out}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="gough-pin",
        description="Calibration and measurement-pose planning for Gough/Stewart platforms.",
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    parser.add_argument("--version", action="version", version=gough_pin.__version__)
    sub = parser.add_subparsers(dest="command", required=True)

    def add(name: str, handler: Callable[[argparse.Namespace], int], help_text: str
            ) -> argparse.ArgumentParser:
        command = sub.add_parser(name, help=help_text, description=help_text,
                                 epilog=EPILOG_EXAMPLES.get(name))
        command.set_defaults(handler=handler)
        return command

    urdf = add("urdf", cmd_urdf, "write the URDF and loop-closure side file of a geometry YAML")
    urdf.add_argument("--geometry", required=True, help="geometry YAML file")
    urdf.add_argument("--out", required=True, help="URDF to write (side file goes beside it)")

    summary = add("summary", cmd_summary, "kinematics summary of a platform")
    summary.add_argument("--urdf", help="platform URDF or geometry YAML (default: bundled)")

    plan = add("plan", cmd_plan, "choose N measurement poses (default: 18 on the corners)")
    plan.add_argument("--urdf", help="platform URDF or geometry YAML (default: bundled)")
    plan.add_argument("-n", type=int, default=18, help="number of poses (default 18)")
    plan.add_argument("--candidates", default="corners",
                      help="corners | random:K | poses.csv, or a union with + "
                      "(default corners)")
    plan.add_argument("--method", default="convex-detmax",
                      choices=["convex-detmax", "convex", "detmax", "sqp", "random"])
    plan.add_argument("--criterion", default="D", choices=["D", "A", "E", "O1", "O2", "O3", "O4"])
    plan.add_argument("--solver", default="auto", choices=["auto", "cvxpy", "fast"],
                      help="relaxation solver (auto: cvxpy up to 1000 candidates, "
                      "then the dedicated D/A solvers)")
    plan.add_argument("--allow-repeats", action="store_true", help="allow a pose twice")
    plan.add_argument("--n-starts", type=int, default=40, help="SQP multistarts (method sqp)")
    plan.add_argument("--seed", type=int, default=0)
    plan.add_argument("--out", default="plan.json", help="plan file to write (default plan.json)")
    plan.add_argument("--plot", help="also write a PNG of the plan (readings, weights)")

    simulate = add("simulate", cmd_simulate, "Monte Carlo calibration study of a plan")
    simulate.add_argument("--plan", required=True, help="plan JSON with 'poses'")
    simulate.add_argument("--urdf", help="platform URDF or geometry YAML (default: bundled)")
    simulate.add_argument("--trials", type=int, default=1000)
    simulate.add_argument("--seed", type=int, default=0)
    simulate.add_argument("--perturbation", type=float, default=5e-3,
                          help="half-width of the parameter perturbation [m] (default 5e-3)")
    _add_noise_options(simulate)
    simulate.add_argument("--prior-std", help="prior std of the parameters [m] used by the "
                          "identification, or 'none' (default: perturbation / sqrt(3), the "
                          "simulated robots' real spread)")
    simulate.add_argument("--out", required=True, help="report JSON to write")
    simulate.add_argument("--measurements-out", help="also write one simulated measurement CSV")
    simulate.add_argument("--truth-out", help="where the simulated true geometry goes (YAML)")
    simulate.add_argument("--plot", help="also write a PNG of the per-parameter accuracy")

    calibrate = add("calibrate", cmd_calibrate, "identify the 42 parameters from measurements")
    calibrate.add_argument("--measurements", required=True,
                           help="CSV with x,y,z,q1,q2,q3,L1..L6 (m, rad; q*_deg for degrees)")
    calibrate.add_argument("--urdf", help="nominal platform URDF or geometry YAML (default: "
                           "bundled)")
    calibrate.add_argument("--out", required=True, help="calibrated URDF to write")
    _add_noise_options(calibrate)
    calibrate.add_argument("--prior-std", help="manufacturing tolerance: prior std of every "
                           "parameter [m], or 'none' for an unregularized fit (default: the "
                           "geometry's parameter_std_m, else 0.5 %% of the mean leg length)")

    compare = add("compare", cmd_compare, "compare planning methods: indices, certificate, time "
                  "and Monte Carlo error")
    compare.add_argument("--urdf", help="platform URDF or geometry YAML (default: bundled)")
    compare.add_argument("-n", type=int, default=18)
    compare.add_argument("--candidates", default="corners")
    compare.add_argument("--methods", default="random,detmax,convex,convex-detmax,"
                         "convex-detmax:A,sqp",
                         help="comma-separated methods; method:criterion picks a criterion")
    compare.add_argument("--trials", type=int, default=1000)
    compare.add_argument("--n-starts", type=int, default=40, help="SQP multistarts")
    compare.add_argument("--seed", type=int, default=0)
    compare.add_argument("--out", required=True, help="JSON to write")

    view = add("view", cmd_view, "meshcat view of a platform and a plan (live or static HTML)")
    view.add_argument("--plan", help="plan JSON to show and animate")
    view.add_argument("--urdf", help="platform URDF or geometry YAML (default: bundled)")
    view.add_argument("--html", help="write a self-contained HTML page instead of serving")
    view.add_argument("--candidates", help="also show candidates: corners | random:K | file.csv")
    view.add_argument("--workspace", action="store_true", help="draw the workspace hull")
    view.add_argument("--no-animate", action="store_true", help="no animation through the plan")
    view.add_argument("--steps", type=int, default=20, help="animation frames per segment")
    view.add_argument("--seconds", type=float, help="serve this long, then stop (default: "
                      "until Ctrl-C)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args))
    except (GoughPinError, OSError) as exc:  # bad input, or a file that cannot be written
        if args.debug:
            raise
        print(f"gough-pin {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
