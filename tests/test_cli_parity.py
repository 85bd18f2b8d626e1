"""No option is accepted and ignored: every option of every subcommand, with every instrument,
changes the result or is refused with a one-line error (exit 2).

The options are read from the argparse parser itself (every subparser's actions), the
instruments from the device registry (:data:`gough_pin.measurement.instruments.DEVICE_KINDS`), so a
new option or instrument joins the enumeration by itself: it fails here until this file says
which changed value to try (:data:`CHANGES`, or a choice picked automatically) or why it cannot
change a result (:data:`ALLOWED`), and, for an instrument, how to set it up
(:data:`INSTRUMENT_SETUPS`).

Each case runs the subcommand in-process (:func:`gough_pin.cli.main`) on a base command (small
N, few trials, 40 random candidates, on a non-bundled hexapod) and again with one option
changed, and compares what the command produced: every file it wrote (JSON with its echoes of
the inputs and its timings removed, text with the run's folder replaced) and its stdout
(timings and tables removed).  The base is run twice first: a nondeterministic base fails.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import re
import shutil
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from gough_pin.cli import build_parser, main
from gough_pin.measurement.instruments import DEVICE_KINDS

HERE = Path(__file__).resolve().parent
#: The hexapod every base command runs on (not the bundled one) and the "other" platform.
BASE_GEOMETRY = HERE / "geometries" / "paired_3_6.yaml"
OTHER_GEOMETRY = HERE / "geometries" / "small_instrument.yaml"

#: Subcommands whose result depends on the instrument (they take --device, or read a model
#: whose device file says what measured it).
INSTRUMENT_COMMANDS = ("plan", "simulate", "calibrate", "accuracy", "compare", "predict")

#: Options that cannot change a result on these runs, each with the reason.
ALLOWED: dict[tuple[str, str], str] = {
    # where the result goes: the test reads it there (a different name is the same result)
    ("*", "--out"): "names the output file the result is read from",
    ("view", "--html"): "names the output file the result is read from",
    # global, not per subcommand
    ("*", "--debug"): "shows a traceback on error; no result",
    # serving options of the live viewer: the static page the test reads does not depend on
    # them (test_viewer covers them live)
    ("view", "--seconds"): "how long the live viewer serves; the HTML page does not depend on it",
    ("view", "--host"): "where the live viewer listens; the HTML page does not depend on it",
    ("view", "--port"): "where the live viewer listens; the HTML page does not depend on it",
    # acts only on inputs these runs do not have
    ("calibrate", "--accept-poor-fit"): "acts only on a fit the goodness-of-fit test rejects "
                                        "(simulated data pass it; test_validation covers it)",
    ("command", "--skip-infeasible"): "acts only on infeasible rows (the poses here are "
                                      "feasible; test_command covers it)",
    ("import", "--axis-tolerance"): "acts only on a URDF whose joint axes have gaps (a "
                                    "written URDF has none; test_import covers it)",
    ("import", "--closures"): "an explicit closures file equal to the side file found by "
                              "default; another file is another robot (test_import)",
}

#: Subcommands not enumerated here, with the reason (each has its own option tests).
NOT_ENUMERATED = {
    "datums": "needs a tracker-measured datum set per run (tests/test_datums.py)",
    "view": "starts a meshcat server per run (tests/test_viewer.py, test_viz_annotations.py)",
}


#: The setups whose measurements and model are their own (the others share the pose's).
FORWARD_SETUPS = ("points", "pose/unknown-frame", "ballbar")


def plan_size(instrument: str, base: int = 12) -> int:
    """Poses of a plan: a ballbar reads one distance a record (2 stations), so its 51
    unknowns (39 gauge-free; 45 with the encoder gains) need at least 23 poses; the others
    take ``base``."""
    return base + 14 if instrument == "ballbar" else base


@dataclass
class Context:
    """The input files every case reads (made once, lazily)."""

    folder: Path
    bases: dict[tuple[str, str], Any] = field(default_factory=dict)

    def run(self, argv: list[str]) -> tuple[int, str, str]:
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(argv)
            except SystemExit as exc:  # argparse
                code = int(exc.code or 0)
        return code, out.getvalue(), err.getvalue()

    def must(self, argv: list[str]) -> None:
        code, _, err = self.run(argv)
        assert code == 0, f"fixture command failed: {' '.join(argv)}\n{err}"

    @cached_property
    def length(self) -> float:
        import gough_pin

        return gough_pin.load_platform(str(BASE_GEOMETRY)).length_scale_m

    def targets_file(self, name: str, scale: float) -> str:
        import gough_pin

        g = gough_pin.load_platform(str(BASE_GEOMETRY)).geometry
        radius = scale * float(np.linalg.norm(g.platform_anchors[:, :2], axis=1).max())
        path = self.folder / name
        path.write_text(yaml.safe_dump({"targets": [
            [float(radius * np.cos(a)), float(radius * np.sin(a)), 0.04 * self.length]
            for a in np.radians([10.0, 130.0, 250.0])]}))
        return str(path)

    @cached_property
    def targets(self) -> str:
        return self.targets_file("targets.yaml", 0.8)

    @cached_property
    def targets2(self) -> str:
        return self.targets_file("targets2.yaml", 0.5)

    def ballbar_file(self, name: str, shift: float) -> str:
        """A ballbar sized to the base geometry: 2 table balls at half the base radius, the
        platform ball off the platform centre; every ball moved by ``shift`` x the length
        (the same fixture drawn again)."""
        import gough_pin

        g = gough_pin.load_platform(str(BASE_GEOMETRY)).geometry
        radius = 0.5 * float(np.linalg.norm(g.base_anchors[:, :2], axis=1).mean())
        base_z = float(g.base_anchors[:, 2].mean()) + 0.05 * self.length
        move = shift * self.length
        path = self.folder / name
        path.write_text(yaml.safe_dump({
            "device": "ballbar",
            "platform_ball": [(0.1 + shift) * self.length, -0.05 * self.length,
                              0.08 * self.length],
            "stations": [[float(radius * np.cos(a) + move), float(radius * np.sin(a)),
                          base_z - move] for a in np.radians([20.0, 150.0])]}))
        return str(path)

    @cached_property
    def ballbar(self) -> str:
        return self.ballbar_file("ballbar.yaml", 0.0)

    @cached_property
    def ballbar2(self) -> str:
        return self.ballbar_file("ballbar2.yaml", 2e-3)

    def instrument_args(self, instrument: str) -> list[str]:
        return {"pose/per-leg": ["--estimator", "per-leg"], "pose/gls": ["--estimator", "gls"],
                "pose": [], "any": [], "pose/unknown-frame": ["--device", "pose", "--device-frame",
                                                   "unknown"],
                "points": ["--device", "points", "--targets", self.targets],
                "ballbar": ["--device", "ballbar", "--targets", self.ballbar]}[instrument]

    def device_args(self, instrument: str) -> list[str]:
        """The instrument's options without --estimator (for fixture commands)."""
        return [a for a in self.instrument_args(instrument)
                if a not in ("--estimator", "per-leg", "gls")]

    def plan(self, instrument: str) -> str:
        path = self.folder / f"plan_{instrument.replace('/', '_')}.json"
        if not path.exists():
            self.must(["plan", "--urdf", str(BASE_GEOMETRY), "-n", str(plan_size(instrument)),
                       "--candidates", "random:40", *self.instrument_args(instrument),
                       "--out", str(path)])
        return str(path)

    def measurements(self, instrument: str, seed: int = 0) -> str:
        kind = instrument if instrument in FORWARD_SETUPS else "pose"
        path = self.folder / f"meas_{kind.replace('/', '_')}_{seed}.csv"
        if not path.exists():
            self.must(["simulate", "--urdf", str(BASE_GEOMETRY), "--plan",
                       self.plan("pose/gls" if kind == "pose" else kind), "--trials", "2",
                       "--seed", str(seed), *self.device_args(kind),
                       "--out", str(self.folder / f"sim_{kind.replace('/', '_')}_{seed}.json"),
                       "--measurements-out", str(path)])
        return str(path)

    def model(self, instrument: str, seed: int = 0) -> str:
        kind = instrument if instrument in FORWARD_SETUPS else "pose"
        path = self.folder / f"model_{kind.replace('/', '_')}_{seed}.urdf"
        if not path.exists():
            self.must(["calibrate", "--urdf", str(BASE_GEOMETRY), "--measurements",
                       self.measurements(kind, seed), *self.device_args(kind),
                       "--out", str(path)])
        return str(path)

    def readings(self, seed: int) -> str:
        from gough_pin.io.plan_file import read_plan

        path = self.folder / f"readings_{seed}.csv"
        if not path.exists():
            _, payload = read_plan(self.plan("pose/gls"))
            readings = np.asarray(payload["readings"])[seed::2]
            path.write_text("L1,L2,L3,L4,L5,L6\n" + "\n".join(
                ",".join(f"{v:.9g}" for v in row) for row in readings) + "\n")
        return str(path)

    def poses_csv(self, seed: int) -> str:
        from gough_pin.io.plan_file import read_plan

        path = self.folder / f"poses_{seed}.csv"
        if not path.exists():
            import gough_pin

            poses, _ = read_plan(self.plan("pose/gls"))
            home = gough_pin.load_platform(str(BASE_GEOMETRY)).geometry.home_pose
            inside = home + 0.5 * (poses[seed::2] - home)  # off the stroke ends
            path.write_text("x,y,z,q1,q2,q3\n" + "\n".join(
                ",".join(f"{v:.9g}" for v in row) for row in inside) + "\n")
        return str(path)

    def sheet(self) -> str:
        path = self.folder / "sheet.csv"
        if not path.exists():
            self.must(["plan", "--urdf", str(BASE_GEOMETRY), "-n", "12", "--candidates",
                       "random:40", "--out", str(self.folder / "sheet_plan.json"),
                       "--sheet", str(path)])
        return str(path)

    def geometry_urdf(self, geometry: Path = BASE_GEOMETRY) -> str:
        path = self.folder / f"written_{geometry.stem}.urdf"
        if not path.exists():
            self.must(["urdf", "--geometry", str(geometry), "--out", str(path)])
        return str(path)


def base_command(ctx: Context, command: str, instrument: str, d: Path) -> list[str]:
    """The small run each option is changed on."""
    platform = ["--urdf", str(BASE_GEOMETRY)]
    inst = ctx.instrument_args(instrument)
    n = str(plan_size(instrument, 10))
    if command == "plan":
        return ["plan", *platform, "-n", n, "--candidates", "random:40", *inst,
                "--out", f"{d}/out.json"]
    if command == "simulate":
        return ["simulate", *platform, "--plan", ctx.plan(instrument), "--trials", "3", *inst,
                "--out", f"{d}/out.json"]
    if command == "calibrate":
        return ["calibrate", *platform, "--measurements", ctx.measurements(instrument), *inst,
                "--out", f"{d}/out.urdf"]
    if command == "accuracy":
        counts = "24:28:4" if instrument == "ballbar" else "10:14:4"
        return ["accuracy", *platform, "--counts", counts, "--candidates", "random:40",
                *inst, "--out", f"{d}/out.json"]
    if command == "compare":
        return ["compare", *platform, "-n", n, "--candidates", "random:40", "--trials", "3",
                "--methods", "random,detmax", *inst, "--out", f"{d}/out.json"]
    if command == "predict":
        return ["predict", "--model", ctx.model(instrument), "--readings", ctx.readings(0),
                "--out", f"{d}/out.csv"]
    if command == "summary":
        return ["summary", *platform]
    if command == "urdf":
        return ["urdf", "--geometry", str(BASE_GEOMETRY), "--out", f"{d}/out.urdf"]
    if command == "import":
        return ["import", "--urdf", ctx.geometry_urdf(), "--out", f"{d}/out.yaml"]
    if command == "command":
        return ["command", "--model", ctx.model("pose/gls"), "--poses", ctx.poses_csv(0),
                "--out", f"{d}/out.csv"]
    if command == "report":
        return ["report", "--calibration", ctx.model("pose/gls")[:-5] + ".report.json",
                "--out", f"{d}/out.html"]
    raise AssertionError(f"no base command for {command}: add one to base_command")


#: The changed value of each option: a string (format fields: the Context's attributes, d: the
#: run's folder), or {instrument: value, "*": value}, or a callable (ctx, instrument) -> str.
#: ``None``: a flag.  Choices not listed here take the first choice that differs from the
#: base's value.
CHANGES: dict[str, Any] = {
    "--urdf": str(OTHER_GEOMETRY),
    "-n": {"ballbar": "25", "*": "11"},
    "--candidates": "random:30",
    "--units": "mm,deg",
    "--target-std": lambda c, i: str(0.05 * c.length),
    "--position-noise": "5e-5", "--angle-noise-deg": "0.05", "--reading-noise": "5e-5",
    "--targets": lambda c, i: c.ballbar2 if i == "ballbar" else c.targets2,
    "--device-frame": {"pose/unknown-frame": "known", "points": "known", "*": "unknown"},
    "--information": {"pose/gls": "per-leg", "*": "joint"},
    "--stroke-margin": "0.05",
    "--after": lambda c, i: c.model("pose/gls")[:-5] + ".report.json",
    "--prove-bound": "0.3",
    "--n-starts": "5",
    "--solver": "fast",  # auto is cvxpy up to 1000 candidates
    "--seed": "1",
    "--plot": "{d}/picture.png",
    "plan --sheet": "{d}/sheet.csv",
    "simulate --sheet": lambda c, i: c.sheet(),
    "--measurements-out": "{d}/measured.csv",
    "--truth-out": "{d}/truth.yaml",
    "--drift": lambda c, i: str(1e-4 * c.length),
    "--trials": "4",
    "--perturbation": lambda c, i: str(2e-3 * c.length),
    # looser than the default tolerance (0.42 % of the length): a tighter one is refused as a
    # poor fit by the simulated data, which spread by the default
    "--prior-std": lambda c, i: str(1e-2 * c.length),
    "import --urdf": lambda c, i: c.geometry_urdf(OTHER_GEOMETRY),
    "--measurements": lambda c, i: c.measurements(i, seed=1),
    "--holdout": "3",
    "calibrate --plan": lambda c, i: c.plan(i),
    "simulate --plan": lambda c, i: c.plan("pose/per-leg" if i == "pose/gls" else "pose/gls"),
    "--counts": {"ballbar": "24:32:8", "*": "10:18:8"},
    "--methods": "random,convex",
    "--model": lambda c, i: c.model(i, seed=1),
    "--readings": lambda c, i: c.readings(1),
    "predict --units": "mm",
    "command --units": "mm,deg",
    "--poses": lambda c, i: c.poses_csv(1),
    "--against": str(OTHER_GEOMETRY),
    "--calibration": lambda c, i: c.model("points")[:-5] + ".report.json",
    "--map-points": "9",
    "--geometry": str(OTHER_GEOMETRY),
}


#: Options that can only act in a setting the base does not have: these arguments go into
#: both runs (the base so set, and the base so set with the option changed).
SETTINGS: dict[str, Any] = {
    # repeats act when the candidates are few for N: without them the plan is refused (a
    # ballbar: enough candidates that all of them identify its 39 gauge-free unknowns)
    "--allow-repeats": {"ballbar": [("-n", "30"), ("--candidates", "random:24")],
                        "*": [("-n", "20"), ("--candidates", "random:12")]},
}

#: The fast subset (run without -m slow): plan on the joint information, the options issue 16
#: found ignored.
FAST = ("--position-noise", "--distribution", "--solver", "--estimator", "--information",
        "--n-starts", "--units", "--stroke-margin", "--device-frame", "--targets-known")


def _parser_options() -> dict[str, list[argparse.Action]]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return {name: [a for a in sp._actions if a.option_strings and not isinstance(
        a, argparse._HelpAction)] for name, sp in sub.choices.items()}


#: How each instrument of the registry is run by these tests (a new kind needs a line here and
#: in Context.instrument_args).
INSTRUMENT_SETUPS = {"pose": ("pose/per-leg", "pose/gls", "pose/unknown-frame"),
                     "points": ("points",), "ballbar": ("ballbar",)}


def instruments_of(command: str, options: list[str]) -> list[str]:
    if command not in INSTRUMENT_COMMANDS:
        return ["any"]
    names = []
    for kind in DEVICE_KINDS:
        for name in INSTRUMENT_SETUPS.get(kind, (f"{kind}: no setup",)):
            if name in ("pose/per-leg", "pose/gls") and "--estimator" not in options:
                name = "pose"
            if name not in names:
                names.append(name)
    if command == "predict":  # the model's device file says what measured
        names = [n for n in names if n not in ("pose/per-leg",)]
        names = ["pose" if n == "pose/gls" else n for n in names]
    return names


def _allowed(command: str, option: str) -> str | None:
    return ALLOWED.get((command, option)) or ALLOWED.get(("*", option))


def cases() -> list[Any]:
    found = []
    for command, actions in _parser_options().items():
        if command in NOT_ENUMERATED:
            continue
        options = [a.option_strings[0] for a in actions]
        for instrument in instruments_of(command, options):
            for action in actions:
                option = action.option_strings[0]
                if _allowed(command, option):
                    continue
                fast = command == "plan" and instrument == "pose/gls" and option in FAST
                marks = () if fast else (pytest.mark.slow,)
                found.append(pytest.param(command, instrument, option,
                                          id=f"{command}-{instrument}-{option}", marks=marks))
    return found


def changed_value(ctx: Context, command: str, instrument: str, action: argparse.Action,
                  base: list[str], d: Path) -> list[str]:
    option = action.option_strings[0]
    if isinstance(action, argparse._StoreTrueAction):
        return [option]
    spec = CHANGES.get(f"{command} {option}", CHANGES.get(option))
    if spec is None and action.choices:
        current = base[base.index(option) + 1] if option in base else action.default
        value = next(str(c) for c in action.choices if str(c) != str(current))
        return [option, value]
    if spec is None:
        pytest.fail(f"{command} {option} ({instrument}): no changed value to try: add it to "
                    "CHANGES, or to ALLOWED with the reason it cannot change a result")
    if isinstance(spec, dict):
        spec = spec.get(instrument, spec.get("*"))
    value = spec(ctx, instrument) if callable(spec) else spec
    return [option, value.format(d=d)]


def with_option(base: list[str], change: list[str], action: argparse.Action) -> list[str]:
    """``base`` without its occurrence of the option, then the option as changed."""
    argv = list(base)
    for name in action.option_strings:
        while name in argv:
            k = argv.index(name)
            del argv[k:k + (1 if action.nargs == 0 else 2)]
    return argv + change


VOLATILE = {"seconds", "provenance", "versions", "command_line", "markdown"}


def _normal_json(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _normal_json(v) for k, v in value.items() if k not in VOLATILE}
    if isinstance(value, list):
        return [_normal_json(v) for v in value]
    return value


def fingerprint(d: Path, stdout: str) -> dict[str, Any]:
    """What a run produced, its echoes of the run's folder and its timings removed."""
    result: dict[str, Any] = {}
    for path in sorted(d.rglob("*")):
        if not path.is_file():
            continue
        name = str(path.relative_to(d))
        if path.suffix in (".png", ".pdf", ".svg"):
            result[name] = "<figure>"
            continue
        text = path.read_text().replace(str(d), "{d}")
        result[name] = _normal_json(json.loads(text)) if path.suffix == ".json" else text
    lines = [re.sub(r"\d+(\.\d+)? s\b", "<t> s", line.replace(str(d), "{d}"))
             for line in stdout.splitlines() if not line.startswith("|")]
    result["<stdout>"] = lines
    return result


@pytest.fixture(scope="module")
def ctx(tmp_path_factory: pytest.TempPathFactory) -> Context:
    return Context(tmp_path_factory.mktemp("parity"))


def base_result(ctx: Context, command: str, instrument: str) -> dict[str, Any]:
    key = (command, instrument)
    if key not in ctx.bases:
        prints = []
        for k in range(2):  # twice: a nondeterministic base would make every option "change"
            d = ctx.folder / f"base_{command}_{instrument.replace('/', '_')}_{k}"
            shutil.rmtree(d, ignore_errors=True)
            d.mkdir()
            code, out, err = ctx.run(base_command(ctx, command, instrument, d))
            assert code == 0, f"base {command} ({instrument}) failed: {err}"
            prints.append(fingerprint(d, out))
        assert prints[0] == prints[1], f"base {command} ({instrument}) is not deterministic"
        ctx.bases[key] = prints[0]
    return ctx.bases[key]


@pytest.mark.parametrize(("command", "instrument", "option"), cases())
def test_every_option_changes_the_result_or_is_refused(ctx, tmp_path, command, instrument,
                                                       option):
    if ":" in instrument:
        pytest.fail(f"instrument {instrument}: add its setup to INSTRUMENT_SETUPS and "
                    "Context.instrument_args")
    action = next(a for a in _parser_options()[command] if a.option_strings[0] == option)
    d = tmp_path / "run"
    d.mkdir()
    argv = base_command(ctx, command, instrument, d)
    if option in SETTINGS:  # the base in the setting where the option can act
        setting = SETTINGS[option]
        setting = setting.get(instrument, setting["*"]) if isinstance(setting, dict) else setting
        for name, value in setting:
            other = next(a for a in _parser_options()[command] if name in a.option_strings)
            argv = with_option(argv, [name, value], other)
        set_base = tmp_path / "set_base"
        set_base.mkdir()
        code, out, err = ctx.run([x.replace(str(d), str(set_base)) for x in argv])
        assert code in (0, 2), f"base {' '.join(argv)} exited {code}: {err}"
        # a refused base counts: the option is what makes the command run
        base = fingerprint(set_base, out) if code == 0 else {"<refused>": err}
    else:
        base = base_result(ctx, command, instrument)
    changed = with_option(argv, changed_value(ctx, command, instrument, action, argv, d),
                          action)
    code, out, err = ctx.run(changed)
    if code == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"gough-pin {command}: error: "), \
            f"refused, but not with one line:\n{err}"
        print(f"PARITY {command} {instrument} {option}: refused: {lines[0]}")  # for -s audits
        return
    assert code == 0, f"{' '.join(changed)} exited {code}:\n{err}"
    assert fingerprint(d, out) != base, (
        f"{command} {option} ({instrument}) was accepted and changed nothing: "
        f"{' '.join(changed[len(argv) - 2:])}")
    print(f"PARITY {command} {instrument} {option}: changed")


def test_the_allow_list_names_real_options():
    """A stale allow-list entry (an option renamed or gone) is an error, not a silent pass."""
    options = _parser_options()
    for (command, option), reason in ALLOWED.items():
        assert reason
        if command == "*":
            assert option == "--debug" or any(option in [a.option_strings[0] for a in acts]
                                              for acts in options.values()), option
        else:
            assert option in [a.option_strings[0] for a in options[command]], (command, option)
    assert set(NOT_ENUMERATED) <= set(options)


def test_the_check_catches_an_ignored_option(ctx, tmp_path, monkeypatch):
    """The comparison is not vacuous: an option the handler ignores is reported."""
    import gough_pin.cli.summary as summary

    original = summary.add_parser

    def add_parser(add):
        parser = original(add)
        parser.add_argument("--ignored-knob", default="a")  # accepted, never read
        return parser

    monkeypatch.setattr(summary, "add_parser", add_parser)
    d = tmp_path / "run"
    d.mkdir()
    base = ["summary", "--urdf", str(BASE_GEOMETRY)]
    code, out, _ = ctx.run(base)
    code_changed, out_changed, _ = ctx.run([*base, "--ignored-knob", "b"])
    assert code == code_changed == 0
    assert fingerprint(d, out) == fingerprint(d, out_changed)  # what the parity test flags
    code_other, out_other, _ = ctx.run(["summary", "--urdf", str(OTHER_GEOMETRY)])
    assert code_other == 0 and fingerprint(d, out_other) != fingerprint(d, out)
