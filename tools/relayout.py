#!/usr/bin/env python3
r"""Move gough_pin's modules into its layers and rewrite every reference to them.

Re-runnable and idempotent: run it on any tree (the layout branch alone, or main after the
other branches merged), as often as wanted; a second run changes nothing.

    python tools/relayout.py                 # move (git mv) and rewrite
    python tools/relayout.py --dry-run       # say what would change, exit 1 if anything would
    python tools/relayout.py --extra map.txt # add entries (a merged branch's new modules)

The layers, lowest first (``tests/test_layers.py`` checks them on the AST import graph):

======================  ==========================================================  ==========
layer                   modules                                                     may import
======================  ==========================================================  ==========
core                    ``gough_pin.errors``, ``pose``, ``progress``, ``units``,    core
                        ``resources`` (stay at the top: the vocabulary every layer
                        shares, no kinematics in them)
io                      ``gough_pin.io``: fileio, xml_input, csv_table,             core
                        pose_table, plan_file
kinematics              ``gough_pin.kinematics``: geometry, closed_form, platform,  core, io
                        workspace, workspace_extremes, workspace_sampling,
                        feasibility, urdf, native, model_import/
package root            ``gough_pin`` (``load_platform``)                           the above
viewer                  ``gough_pin.viewer``: viz, viz_annotations,                 the above
                        meshcat_server, screenshot, plotting
measurement             ``gough_pin.measurement``: jacobian, simulation (the noise  core, io,
                        model and simulated readings), devices, forward_model,      kinematics,
                        forward_weights, gauge, observability, identifiability,     root
                        accuracy, certificate_data, measurements,
                        device_measurements, device_truth, prediction,
                        serial_arm, sheet (the operator's sheet and its drift
                        checks), ballbar (+ fitonce's prior, covariance)
design                  ``gough_pin.design`` (planning)                             the above,
                                                                                    viewer
calibration             ``gough_pin.calibration`` (fits, validation, Monte Carlo,   the above,
                        reports) + command (commanding a calibrated machine)        viewer
studies                 ``gough_pin.studies``: compare, bayesian_monte_carlo,       all below
                        sizing, sizing_plot, device_accuracy, device_compare
                        (planning + Monte Carlo)
command line            ``gough_pin.cli`` (+ ``cli_*``, ``entry``, ``__main__``)    everything
======================  ==========================================================  ==========

Design and calibration never import each other.  Judgement calls: ``pose`` stays in the core
(the pose convention and ``FloatArray``: the file formats in ``io`` need it, and the kinematics
need ``io``'s atomic files, so neither package could hold it without a package cycle);
``identifiability`` and ``accuracy`` go down to ``measurement`` (what a pose set can determine
and how well the calibrated machine will then be placed: the planner needs both, calibration
reports them); ``sheet`` (what the operator commands and the drift checks of the repeats) is
measurement, as the devices check their own drift with it; ``command`` goes up to
``calibration`` (it consumes a calibration).

Four edges need code to move, not modules (:data:`FUNCTION_MOVES`, done first): the workspace
sampler (``sampling_box``, ``random_feasible_poses``) leaves ``design/candidates.py`` for
``kinematics/workspace_sampling.py`` (measurement's accuracy and the viewer use it), and the
forward method's weights (``prior_for``, ``step_scale``, ``measurement_whitening``,
``DEFAULT_GAIN_STD``) leave ``calibration/forward_identification.py`` for
``measurement/forward_weights.py`` (the planner's device information uses them); and
``DeviceTruth`` (a simulated rig) leaves ``calibration/device_experiments.py`` for
``measurement/device_truth.py`` (the sheet simulates its experiment on one); and
``Candidates`` leaves ``design/planner.py`` for ``design/candidate_pool.py`` (fitonce's
candidate registry returns them and the planner parses its specs: a cycle otherwise).  The
definitions are cut as they are in the tree being converted (so a merged branch's edits to them
move with them), the new module gets the imports they use, the old one loses the imports only
they used, and every ``from old import name`` is rewritten like a moved name.

What is rewritten, in every tracked or untracked (not ignored) ``.py .ipynb .md .toml .cfg
.txt .yaml .yml`` file except this script:

* dotted names anywhere (imports, ``import x as y``, ``-m`` invocations, monkeypatch
  strings, ``:mod:`` references): ``gough_pin.calibration.devices.skew`` ->
  ``gough_pin.measurement.devices.skew``;
* paths ``gough_pin/calibration/devices.py`` and package paths ``gough_pin/model_import/``;
* ``from gough_pin import closed_form`` / ``from gough_pin.calibration import devices`` (a
  moved module imported from its parent), split into one statement per new parent;
* names moved between modules (:data:`SYMBOL_MOVES`), ``from old import a, b`` split: applied
  only where the new module exists and defines the name (so, on a tree without the branch
  that moves them, nothing);
* relative imports (``from .devices import x``, ``from . import devices``) in .py files.

A table entry whose source is missing and whose target exists has been moved already: only
its references are rewritten.  One whose source and target both exist is refused (reported,
nothing moved, exit 1).  One with neither is skipped.  Afterwards ``ruff check --select I
--fix`` sorts the rewritten import blocks (``--no-ruff`` skips it).

Extra mapping file: one entry per line, ``old.module new.module`` (a module or package) or
``old.module:name new.module`` (a name), ``#`` comments.
"""

from __future__ import annotations

import argparse
import ast
import io
import json
import re
import shutil
import subprocess
import sys
import tokenize
from dataclasses import dataclass, field
from pathlib import Path

#: old module (or package) -> new module.  Order does not matter.
MOVES: dict[str, str] = {
    # kinematics: the model, its kinematics, its workspace, loading it
    "gough_pin.geometry": "gough_pin.kinematics.geometry",
    "gough_pin.closed_form": "gough_pin.kinematics.closed_form",
    "gough_pin.platform": "gough_pin.kinematics.platform",
    "gough_pin.workspace": "gough_pin.kinematics.workspace",
    "gough_pin.workspace_extremes": "gough_pin.kinematics.workspace_extremes",
    "gough_pin.feasibility": "gough_pin.kinematics.feasibility",
    "gough_pin.urdf": "gough_pin.kinematics.urdf",
    "gough_pin.native": "gough_pin.kinematics.native",
    "gough_pin.model_import": "gough_pin.kinematics.model_import",
    # io: file formats and atomic writes
    "gough_pin.fileio": "gough_pin.io.fileio",
    "gough_pin.xml_input": "gough_pin.io.xml_input",
    "gough_pin.csv_table": "gough_pin.io.csv_table",
    "gough_pin.pose_table": "gough_pin.io.pose_table",
    "gough_pin.plan_file": "gough_pin.io.plan_file",
    # viewer: meshcat, headless screenshots, matplotlib
    "gough_pin.viz": "gough_pin.viewer.viz",
    "gough_pin.viz_annotations": "gough_pin.viewer.viz_annotations",
    "gough_pin.meshcat_server": "gough_pin.viewer.meshcat_server",
    "gough_pin.screenshot": "gough_pin.viewer.screenshot",
    "gough_pin.plotting": "gough_pin.viewer.plotting",
    # measurement: what the rig measures, its noise, its unknowns, what a pose set determines
    "gough_pin.calibration.jacobian": "gough_pin.measurement.jacobian",
    "gough_pin.calibration.simulation": "gough_pin.measurement.simulation",
    "gough_pin.calibration.devices": "gough_pin.measurement.devices",
    "gough_pin.calibration.forward_model": "gough_pin.measurement.forward_model",
    "gough_pin.calibration.gauge": "gough_pin.measurement.gauge",
    "gough_pin.calibration.observability": "gough_pin.measurement.observability",
    "gough_pin.calibration.identifiability": "gough_pin.measurement.identifiability",
    "gough_pin.calibration.accuracy": "gough_pin.measurement.accuracy",
    "gough_pin.calibration.certificate_data": "gough_pin.measurement.certificate_data",
    "gough_pin.measurements": "gough_pin.measurement.measurements",
    "gough_pin.device_measurements": "gough_pin.measurement.device_measurements",
    "gough_pin.prediction": "gough_pin.measurement.prediction",
    "gough_pin.serial_arm": "gough_pin.measurement.serial_arm",
    "gough_pin.sheet": "gough_pin.measurement.sheet",
    "gough_pin.calibration.ballbar": "gough_pin.measurement.ballbar",  # branch ballbar
    # calibration: what to do with a calibrated model
    "gough_pin.command": "gough_pin.calibration.command",
    # studies: planning combined with Monte Carlo / simulated calibrations
    "gough_pin.design.compare": "gough_pin.studies.compare",
    "gough_pin.design.bayesian_monte_carlo": "gough_pin.studies.bayesian_monte_carlo",
    "gough_pin.design.sizing": "gough_pin.studies.sizing",
    "gough_pin.design.sizing_plot": "gough_pin.studies.sizing_plot",
    "gough_pin.design.device_accuracy": "gough_pin.studies.device_accuracy",  # branch clisplit
    "gough_pin.design.device_compare": "gough_pin.studies.device_compare",  # branch clisplit
}

_PRIOR = ("gough_pin.measurement.prior", "gough_pin.measurement.covariance")
#: (old module, name) -> the modules it may have moved to (branch ``fitonce``); the first that
#: exists and defines the name wins, none: the reference is left alone.
SYMBOL_MOVES: dict[tuple[str, str], tuple[str, ...]] = {
    ("gough_pin.calibration.identification", name): _PRIOR
    for name in ("default_prior_std", "default_perturbation", "check_perturbation",
                 "resolve_prior", "row_variances", "posterior_covariances", "predicted_std",
                 "pose_covariances", "gls_covariance", "estimate_covariance")
}

#: Docstring of each layer package's ``__init__.py`` (written when missing, replaced when
#: different).
PACKAGE_DOCS: dict[str, str] = {
    "gough_pin.io": (
        "File formats and atomic writes: YAML and XML input, CSV tables with units, pose\n"
        "tables, plan files.\n\n"
        "Layer rule: imports only the core modules (gough_pin.errors, pose, progress, units,\n"
        "resources) and itself; everything else may import it (tests/test_layers.py)."),
    "gough_pin.kinematics": (
        "The platform's model and kinematics: the 42-parameter geometry, URDF, the Pinocchio\n"
        "model with its closures (inverse and forward kinematics, Jacobians), feasibility, the\n"
        "workspace and its sampler, model import.\n\n"
        "Layer rule: imports only the core modules (gough_pin.errors, pose, progress, units,\n"
        "resources), gough_pin.io and itself (tests/test_layers.py)."),
    "gough_pin.viewer": (
        "Showing things: the meshcat viewer and its server, annotations, headless-Chromium\n"
        "screenshots, matplotlib on a headless machine.\n\n"
        "Layer rule: imports only the core modules, gough_pin.io, gough_pin.kinematics and the\n"
        "package root; design, calibration, studies and the command line may import it\n"
        "(tests/test_layers.py)."),
    "gough_pin.measurement": (
        "What the rig measures: the parameter Jacobian, the noise model and simulated readings,\n"
        "measuring devices and their forward model, gauge, observability, what a pose set can\n"
        "identify and how accurately the calibrated machine is then placed, measurement files,\n"
        "the operator's sheet.\n"
        "Everything planning (gough_pin.design) and fitting (gough_pin.calibration) share.\n\n"
        "Layer rule: imports only the core modules, gough_pin.io, gough_pin.kinematics, the\n"
        "package root and itself (tests/test_layers.py)."),
    "gough_pin.design": (
        "Measurement-pose planning: candidates, information, criteria, convex relaxation,\n"
        "rounding and DETMAX, certificates, the planner.\n\n"
        "Layer rule: imports the core modules, gough_pin.io, kinematics, measurement, viewer\n"
        "and the package root; never gough_pin.calibration (nor studies, cli)\n"
        "(tests/test_layers.py)."),
    "gough_pin.calibration": (
        "Calibration: identification (the fit), validation, Monte Carlo, reports and\n"
        "certificates, commanding the calibrated machine.\n\n"
        "Layer rule: imports the core modules, gough_pin.io, kinematics, measurement, viewer\n"
        "and the package root; never gough_pin.design (nor studies, cli)\n"
        "(tests/test_layers.py)."),
    "gough_pin.studies": (
        "Studies that combine planning with simulated calibrations: plan comparisons by Monte\n"
        "Carlo, sizing curves, the Bayesian design's Monte Carlo.\n\n"
        "Layer rule: may import everything but the command line (tests/test_layers.py)."),
}

SUFFIXES = (".py", ".ipynb", ".md", ".toml", ".cfg", ".txt", ".yaml", ".yml")
ROOT = Path(__file__).resolve().parent.parent


@dataclass
class Plan:
    """What one run does: the module moves to make, the rewrite tables, what was skipped."""

    modules: dict[str, str] = field(default_factory=dict)  # old -> new, for the rewrite
    moves: list[tuple[Path, Path]] = field(default_factory=list)  # files/dirs to git mv
    symbols: dict[tuple[str, str], str] = field(default_factory=dict)
    #: package -> names its ``__init__`` binds (read before the moves)
    bound: dict[str, set[str]] = field(default_factory=dict)
    skipped: list[str] = field(default_factory=list)
    refused: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class FunctionMove:
    """Top-level definitions cut from ``source`` into the module ``target`` (created with
    ``doc`` and the imports the moved code uses); importers of the names are rewritten."""

    source: str
    names: tuple[str, ...]
    target: str
    doc: str


#: Definitions that move between modules to break a layer edge.  Names a tree lacks are
#: skipped (``FEASIBILITY_SLICE`` and ``_feasible_in_slices`` come with branch designspeed).
FUNCTION_MOVES: tuple[FunctionMove, ...] = (
    FunctionMove(
        "gough_pin.design.candidates",
        ("FEASIBILITY_SLICE", "_feasible_in_slices", "sampling_box", "random_feasible_poses"),
        "gough_pin.kinematics.workspace_sampling",
        "Poses drawn uniformly on a platform's feasible workspace, by seeded rejection "
        "sampling.\n\nThe sampler every layer uses: candidate pools for planning "
        "(:mod:`gough_pin.design.candidates`),\nthe workspace average of the predicted "
        "accuracy (:mod:`gough_pin.measurement.accuracy`), the\nviewer's random poses.  It "
        "lives with the kinematics because it needs nothing but the platform's\nfeasibility "
        "test and its explored workspace (:mod:`gough_pin.kinematics.workspace`)."),
    FunctionMove(
        "gough_pin.design.planner", ("Candidates",), "gough_pin.design.candidate_pool",
        "A candidate set of measurement poses and where it came from: what the candidate\n"
        "generators (:mod:`gough_pin.design.candidate_specs` with branch fitonce) return and "
        "the\nplanner (:mod:`gough_pin.design.planner`) takes, in a module of its own so that "
        "neither\nimports the other."),
    FunctionMove(
        "gough_pin.calibration.device_experiments", ("DeviceTruth",),
        "gough_pin.measurement.device_truth",
        "A simulated real rig: the robot's true geometry and encoder gains, the device's true "
        "frame and\ntargets.  The operator's sheet (:mod:`gough_pin.measurement.sheet`) "
        "simulates its experiment on\none, the device Monte Carlo "
        "(:mod:`gough_pin.calibration.device_experiments`) draws them."),
    FunctionMove(
        "gough_pin.calibration.forward_identification",
        ("DEFAULT_GAIN_STD", "prior_for", "step_scale", "measurement_whitening"),
        "gough_pin.measurement.forward_weights",
        "The weights of the forward method: the prior std per unknown, the step metric and "
        "the\nwhitening of the device measurements.\n\nThe fit "
        "(:mod:`gough_pin.calibration.forward_identification`) and the planner's device\n"
        "information (:mod:`gough_pin.design.device_information`) weight the unknowns of a\n"
        ":class:`~gough_pin.measurement.forward_model.ForwardModel` the same way, so the "
        "weights live\nbelow both: the prior std (:func:`prior_for`), the scale of the step "
        "metric\n(:func:`step_scale`) and the per-pose whitening :math:`W_j`, :math:`W_j^T W_j "
        "= \\Sigma_j^{-1}`\n(:func:`measurement_whitening`)."),
)


def _bound(node: ast.stmt) -> set[str]:
    """Names a top-level statement defines."""
    if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
        return {node.name}
    if isinstance(node, ast.Assign):
        return {t.id for t in node.targets if isinstance(t, ast.Name)}
    if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
        return {node.target.id}
    return set()


def _used(tree: ast.AST) -> set[str]:
    return {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}


def _import_text(node: ast.Import | ast.ImportFrom, keep: set[str]) -> str:
    """The import statement with only the aliases whose bound name is in ``keep``."""
    aliases = [a for a in node.names
               if (a.asname or a.name.split(".")[0]) in keep]
    if not aliases:
        return ""
    if isinstance(node, ast.Import):
        return "".join(f"import {a.name}" + (f" as {a.asname}" if a.asname else "") + "\n"
                       for a in aliases)
    module = "." * node.level + (node.module or "")
    return Rewriter.format_from("", module, [(a.name, a.asname) for a in aliases]) + "\n"


def _span(lines: list[str], node: ast.stmt) -> tuple[int, int]:
    """0-based ``[first, last]`` lines of a statement with its decorators and the comment
    block right above it (``#:`` documentation of a constant)."""
    first = min([node.lineno] + [d.lineno for d in getattr(node, "decorator_list", [])]) - 1
    while first > 0 and lines[first - 1].lstrip().startswith("#"):
        first -= 1
    return first, node.end_lineno - 1


def move_functions(root: Path, move: FunctionMove, dry_run: bool) -> list[Path]:
    """Apply one :class:`FunctionMove` (nothing when the names are already in the target or
    not in the source); returns the files written."""
    source = existing(root, move.source)
    if source is None or source.is_dir():
        return []
    text = source.read_text()
    tree = ast.parse(text)
    lines = text.splitlines(keepends=True)
    blocks = [node for node in tree.body if _bound(node) & set(move.names)]
    if not blocks:
        return []
    moved = set().union(*(_bound(node) for node in blocks))
    print(f"move definitions: {move.source} -> {move.target}: {', '.join(sorted(moved))}")
    target_file, _ = module_path(root, move.target)
    if target_file.exists():
        sys.exit(f"relayout: {target_file} exists but {move.source} still defines "
                 f"{', '.join(sorted(moved))}: move them by hand")
    if dry_run:
        return [source]
    spans = [_span(lines, node) for node in blocks]
    moved_text = "\n\n".join("".join(lines[a:b + 1]).rstrip("\n") + "\n" for a, b in spans)
    imports = [n for n in tree.body if isinstance(n, ast.Import | ast.ImportFrom)
               and not (isinstance(n, ast.ImportFrom) and n.module == "__future__")]
    needed = _used(ast.parse(moved_text))
    header = "".join(_import_text(node, needed) for node in imports)
    others = {name for node in tree.body if node not in blocks for name in _bound(node)}
    missing = sorted(needed & others)
    if missing:  # module-level names the moved code uses and that stay: import them back
        print(f"warning: {move.target} imports {', '.join(missing)} from {move.source}",
              file=sys.stderr)
        header += Rewriter.format_from("", move.source, [(n, None) for n in missing]) + "\n"
    target_file.parent.mkdir(parents=True, exist_ok=True)
    target_file.write_text(f'r"""{move.doc}\n"""\n\nfrom __future__ import annotations\n\n'
                           f"{header}\n\n{moved_text}")

    keep = [True] * len(lines)
    for a, b in spans:
        keep[a:b + 1] = [False] * (b + 1 - a)
    rest = "".join(line for line, k in zip(lines, keep) if k)
    rest = re.sub(r"\n{4,}", "\n\n\n", rest)
    rest_tree = ast.parse(rest)
    used_after = _used(rest_tree)
    used_before = _used(tree)
    rest_lines = rest.splitlines(keepends=True)
    last_import = 0
    for node in rest_tree.body:  # drop the imports only the moved code used
        if not isinstance(node, ast.Import | ast.ImportFrom):
            continue
        last_import = node.end_lineno
        names = {a.asname or a.name.split(".")[0] for a in node.names}
        dropped = {n for n in names if n in used_before and n not in used_after}
        if dropped and not (isinstance(node, ast.ImportFrom) and node.module == "__future__"):
            replacement = _import_text(node, names - dropped)
            rest_lines[node.lineno - 1] = replacement
            for i in range(node.lineno, node.end_lineno):
                rest_lines[i] = ""
    still = sorted(moved & used_after)
    if still:
        rest_lines[last_import - 1] += Rewriter.format_from(
            "", move.target, [(n, None) for n in still]) + "\n"
    source.write_text("".join(rest_lines))
    return [source, target_file]


def module_path(root: Path, module: str) -> tuple[Path, Path]:
    """``(module file, package dir)`` a dotted module name can be."""
    rel = Path(*module.split("."))
    return root / rel.with_suffix(".py"), root / rel


def existing(root: Path, module: str) -> Path | None:
    file, package = module_path(root, module)
    if file.is_file():
        return file
    if (package / "__init__.py").is_file():
        return package
    return None


def defines(path: Path, name: str) -> bool:
    """True when the module file defines ``name`` at its top level (def, class, assignment)."""
    if path.is_dir():
        path = path / "__init__.py"
    tree = ast.parse(path.read_text())
    for node in tree.body:
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            if node.name == name:
                return True
        elif isinstance(node, ast.Assign):
            if any(isinstance(t, ast.Name) and t.id == name for t in node.targets):
                return True
        elif isinstance(node, ast.AnnAssign):
            if isinstance(node.target, ast.Name) and node.target.id == name:
                return True
    return False


def bound_names(init: Path, package: str) -> set[str]:
    """Names a package's ``__init__.py`` binds to something other than its own submodule (a
    function re-exported under a module's name, ``observability`` in
    ``gough_pin.calibration``): ``from package import name`` then takes that, not the module."""
    if not init.is_file():
        return set()
    names: set[str] = set()
    for node in ast.parse(init.read_text()).body:
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module != package:
            names.update(a.asname or a.name for a in node.names)
        elif isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            names.add(node.name)
        elif isinstance(node, ast.Assign):
            names.update(t.id for t in node.targets if isinstance(t, ast.Name))
    return names


def read_extra(paths: list[Path]) -> tuple[dict[str, str], dict[tuple[str, str], tuple[str, ...]]]:
    modules: dict[str, str] = {}
    symbols: dict[tuple[str, str], tuple[str, ...]] = {}
    for path in paths:
        for number, line in enumerate(path.read_text().splitlines(), 1):
            line = line.split("#", 1)[0].strip()
            if not line:
                continue
            parts = line.split()
            if len(parts) != 2:
                sys.exit(f"{path}:{number}: expected 'old new', got {line!r}")
            old, new = parts
            if ":" in old:
                module, name = old.split(":", 1)
                symbols[(module, name)] = (new,)
            else:
                modules[old] = new
    return modules, symbols


def make_plan(root: Path, moves: dict[str, str],
              symbol_moves: dict[tuple[str, str], tuple[str, ...]]) -> Plan:
    plan = Plan()
    for init in sorted((root / "gough_pin").rglob("__init__.py")):
        package = ".".join(init.parent.relative_to(root).parts)
        plan.bound[package] = bound_names(init, package)
    for old, new in sorted(moves.items()):
        source, target = existing(root, old), existing(root, new)
        if source is not None and target is not None:
            plan.refused.append(f"{old} -> {new}: both exist")
            continue
        if source is None and target is None:
            plan.skipped.append(f"{old} -> {new}: neither exists")
            continue
        if source is not None:
            file, package = module_path(root, new)
            plan.moves.append((source, file if source.is_file() else package))
        plan.modules[old] = new
    waiting: dict[tuple[str, ...], list[str]] = {}
    for (module, name), candidates in sorted(symbol_moves.items()):
        for candidate in candidates:
            path = existing(root, candidate)
            if path is not None and defines(path, name):
                plan.symbols[(module, name)] = candidate
                break
        else:
            waiting.setdefault(candidates, []).append(f"{module}:{name}")
    for candidates, names in waiting.items():
        plan.skipped.append(f"{len(names)} names: no module of {', '.join(candidates)} "
                            f"defines them yet ({', '.join(names)})")
    return plan


def check_table(modules: dict[str, str]) -> None:
    """Refuse a table whose new names would be rewritten again (the run would not be
    idempotent): no new name may contain an old one at a dotted-name boundary."""
    pattern = dotted_pattern(modules)
    for old, new in modules.items():
        if pattern.search(new):
            sys.exit(f"relayout table: {old} -> {new}: the new name matches an old one")


def dotted_pattern(names: dict[str, str] | set[str]) -> re.Pattern[str]:
    alternatives = "|".join(re.escape(n) for n in sorted(names, key=len, reverse=True))
    return re.compile(rf"(?<![\w.])({alternatives})(?!\w)")


# --------------------------------------------------------------------------- rewriting


class Rewriter:
    """The text rewrite of one tree: moved modules and moved names."""

    def __init__(self, plan: Plan, packages: set[str]) -> None:
        self.modules = plan.modules
        self.symbols = plan.symbols
        self.bound = plan.bound
        self.packages = packages  # new package names, to resolve relative imports
        dotted = dict(self.modules)
        for (module, name), new in self.symbols.items():
            dotted[f"{module}.{name}"] = f"{new}.{name}"
        self.dotted = dotted
        self.dotted_re = dotted_pattern(dotted) if dotted else None
        paths: dict[str, str] = {}
        for old, new in self.modules.items():
            paths[old.replace(".", "/")] = new.replace(".", "/")
        self.paths = paths
        if paths:
            alternatives = "|".join(re.escape(p) for p in sorted(paths, key=len, reverse=True))
            self.path_re = re.compile(rf"(?<![\w./])({alternatives})(?=\.py\b|/)")
        else:
            self.path_re = None

    # -- names
    def new_module(self, module: str) -> str:
        """The new name of a module, or of a module inside a moved package."""
        if module in self.modules:
            return self.modules[module]
        for old, new in self.modules.items():
            if module.startswith(old + "."):
                return new + module[len(old):]
        return module

    def split_from_import(self, module: str, names: list[tuple[str, str | None]]
                          ) -> list[tuple[str, list[tuple[str, str | None]]]]:
        """``from module import names`` as ``[(new module, names)]``, in first-seen order."""
        groups: dict[str, list[tuple[str, str | None]]] = {}
        for name, asname in names:
            full = f"{module}.{name}"
            if self.new_module(full) != full and name not in self.bound.get(module, ()):
                # a moved module imported from its parent
                parent, _, last = self.new_module(full).rpartition(".")
                groups.setdefault(parent, []).append(
                    (last, asname if asname or last == name else name))
            elif (module, name) in self.symbols:
                groups.setdefault(self.symbols[(module, name)], []).append((name, asname))
            else:
                groups.setdefault(self.new_module(module), []).append((name, asname))
        return list(groups.items())

    @staticmethod
    def format_from(indent: str, module: str, names: list[tuple[str, str | None]]) -> str:
        parts = [n if a is None else f"{n} as {a}" for n, a in names]
        line = f"{indent}from {module} import {', '.join(parts)}"
        if len(line) <= 100:
            return line
        body = "".join(f"{indent}    {p},\n" for p in parts)
        return f"{indent}from {module} import (\n{body}{indent})"

    # -- python source
    def python(self, text: str, module_name: str | None) -> str:
        """Rewrite the ``from`` imports of Python source (moved modules imported from their
        parent, moved names, relative imports), then every dotted name and path."""
        try:
            tree = ast.parse(text)
        except SyntaxError:
            return self.plain(text)
        lines = text.splitlines(keepends=True)
        edits: list[tuple[int, int, str]] = []
        for node in ast.walk(tree):
            if not isinstance(node, ast.ImportFrom):
                continue
            module = self.absolute(node, module_name)
            if module is None or not (module == "gough_pin" or module.startswith("gough_pin.")):
                continue
            names = [(a.name, a.asname) for a in node.names]
            if names == [("*", None)]:
                continue
            groups = self.split_from_import(module, names)
            if node.level == 0 and groups == [(module, names)]:
                continue  # unchanged, or only the dotted rewrite (done below) applies
            first, last = node.lineno - 1, node.end_lineno - 1
            before = lines[first][: node.col_offset]
            after = lines[last][node.end_col_offset:]
            if before.strip() or (after.strip() and not after.lstrip().startswith("#")):
                continue  # shares its line with other code: leave it to the dotted rewrite
            comment = after.rstrip("\n")
            if node.level:  # relative import: write it absolute, with the new names
                groups = [(self.new_module(m), n) for m, n in groups]
            statements = "\n".join(self.format_from(before, m, n) for m, n in groups)
            edits.append((first, last, statements + comment + "\n"))
        for first, last, replacement in sorted(edits, reverse=True):
            lines[first:last + 1] = [replacement]
        return self.plain("".join(lines))

    def absolute(self, node: ast.ImportFrom, module_name: str | None) -> str | None:
        if node.level == 0:
            return node.module
        if module_name is None:
            return None
        base = module_name.split(".")
        base = base[: len(base) - node.level]
        return ".".join(base + ([node.module] if node.module else []))

    # -- any text
    def plain(self, text: str) -> str:
        """Dotted names, paths, and one-line ``from gough_pin... import`` statements (as in
        Markdown code blocks)."""
        text = self.from_lines(text)
        if self.dotted_re is not None:
            text = self.dotted_re.sub(lambda m: self.dotted[m.group(1)], text)
        if self.path_re is not None:
            text = self.path_re.sub(lambda m: self.paths[m.group(1)], text)
        return text

    FROM_LINE = re.compile(r"^([ \t]*)from (gough_pin(?:\.\w+)*) import ([\w ,]+?)[ \t]*$",
                           re.MULTILINE)

    def from_lines(self, text: str) -> str:
        def replace(match: re.Match[str]) -> str:
            indent, module, names_text = match.groups()
            names: list[tuple[str, str | None]] = []
            for part in names_text.split(","):
                words = part.split()
                if len(words) == 1:
                    names.append((words[0], None))
                elif len(words) == 3 and words[1] == "as":
                    names.append((words[0], words[2]))
                else:
                    return match.group(0)
            groups = self.split_from_import(module, names)
            if groups == [(module, names)]:
                return match.group(0)
            return "\n".join(self.format_from(indent, m, n) for m, n in groups)

        return self.FROM_LINE.sub(replace, text)

    def notebook(self, text: str) -> str:
        notebook = json.loads(text)
        if json.dumps(notebook, indent=1, ensure_ascii=False) + "\n" != text:
            return self.plain(text)  # not in nbformat's layout: rewrite the raw text only
        for cell in notebook.get("cells", []):
            source = cell.get("source", [])
            joined = "".join(source) if isinstance(source, list) else source
            new = self.python(joined, None) if cell.get("cell_type") == "code" else \
                self.plain(joined)
            if new != joined:
                cell["source"] = new.splitlines(keepends=True) if isinstance(source, list) \
                    else new
            for output in cell.get("outputs", []):
                if "text" in output:
                    old = "".join(output["text"])
                    out = self.plain(old)
                    if out != old:
                        output["text"] = out.splitlines(keepends=True)
        return json.dumps(notebook, indent=1, ensure_ascii=False) + "\n"


LINE_LENGTH = 100
_LIST_START = re.compile(r"^\s*([-*+]\s|\.\.|:|>>>|\d+\.\s|\||=+\s|$)")
_QUOTES = ('"""', "'''")


def wrap_long_lines(text: str, before: str) -> str:
    """Re-wrap the lines a rewrite made longer than :data:`LINE_LENGTH` (lines already long
    before are left alone): prose in a docstring or a comment breaks at its last space that
    fits and the rest joins the next line of the same paragraph (or a new line); code breaks
    after its last comma that fits inside brackets, the rest aligned after the bracket.  A line
    with neither stays long (a warning says which)."""
    was_long = {line for line in before.splitlines() if len(line) > LINE_LENGTH}
    for _ in range(500):
        lines = text.splitlines(keepends=True)
        long = [i for i, line in enumerate(lines)
                if len(line.rstrip("\n")) > LINE_LENGTH and line.rstrip("\n") not in was_long]
        if not long:
            return text
        new = _wrap_one(lines, long[0])
        if new is None:
            was_long.add(lines[long[0]].rstrip("\n"))
            if lines[long[0]].lstrip().startswith("from ") or "# noqa" in lines[long[0]]:
                continue  # an import (ruff's import sorting wraps it), a pragma (ruff allows)
            print(f"warning: line stays over {LINE_LENGTH} characters: "
                  f"{lines[long[0]].strip()[:80]}...", file=sys.stderr)
            continue
        text = "".join(new)
    return text


def _wrap_one(lines: list[str], i: int) -> list[str] | None:
    try:
        tokens = list(tokenize.generate_tokens(io.StringIO("".join(lines)).readline))
    except (tokenize.TokenError, SyntaxError):
        return None
    row = i + 1
    line = lines[i].rstrip("\n")
    depth: list[tuple[int, int]] = []  # (row, column) of the brackets open
    comma = None
    for token in tokens:
        (srow, scol), (erow, ecol) = token.start, token.end
        if srow > row:
            break
        if token.type == tokenize.STRING and srow < erow and srow <= row <= erow:
            return _wrap_prose(lines, i, token)
        if token.type == tokenize.STRING and srow == erow == row and \
                line[:scol].strip() == "" and token.string.startswith(_QUOTES):
            cut = _break(line, scol + 3)  # a one-line docstring becomes two lines
            if cut is None:
                return None
            return lines[:i] + [line[:cut].rstrip() + "\n",
                                " " * scol + line[cut + 1:] + "\n"] + lines[i + 1:]
        if token.type == tokenize.COMMENT and srow == row and not line[:scol].strip():
            return _wrap_comment(lines, i, scol)
        if token.type == tokenize.OP:
            if token.string in "([{":
                depth.append((srow, scol))
            elif token.string in ")]}" and depth:
                depth.pop()
            elif token.string == "," and srow == row and ecol <= LINE_LENGTH and depth:
                comma = (ecol, depth[-1][1] if depth[-1][0] == row else None)
    if comma is None:
        return None
    column, bracket = comma
    rest = line[column:].lstrip()
    if not rest or rest.startswith("#"):
        return None
    indent = bracket + 1 if bracket is not None else len(line) - len(line.lstrip()) + 4
    return lines[:i] + [line[:column] + "\n", " " * indent + rest + "\n"] + lines[i + 1:]


def _break(line: str, start: int) -> int | None:
    """Index of the last space that leaves the line within the limit, after ``start``."""
    cut = line.rfind(" ", start + 1, LINE_LENGTH + 1)
    return cut if cut > start else None


def _wrap_prose(lines: list[str], i: int, token: tokenize.TokenInfo) -> list[str] | None:
    srow, scol = token.start
    erow = token.end[0]
    line = lines[i].rstrip("\n")
    if i + 1 == srow:
        opening = min((line.find(q, scol) for q in _QUOTES if line.find(q, scol) >= 0),
                      default=-1)
        if opening < 0:
            return None
        start = opening + 3
        body = [lines[r - 1] for r in range(srow + 1, erow + 1) if lines[r - 1].strip()]
        indent = (len(body[0]) - len(body[0].lstrip())) if body else scol
    else:
        indent = len(line) - len(line.lstrip())
        start = indent
    cut = _break(line, start)
    if cut is None:
        return None
    head, tail = line[:cut].rstrip(), line[cut + 1:]
    following = lines[i + 1].rstrip("\n") if i + 1 < len(lines) else ""
    joins = (i + 2 <= erow and following.strip() and not following.strip().startswith(_QUOTES)
             and not _LIST_START.match(following) and not tail.endswith(_QUOTES)
             and len(following) - len(following.lstrip()) == indent)
    if joins:
        return lines[:i] + [head + "\n", " " * indent + tail + " " + following.lstrip() + "\n"
                            ] + lines[i + 2:]
    return lines[:i] + [head + "\n", " " * indent + tail + "\n"] + lines[i + 1:]


def _wrap_comment(lines: list[str], i: int, column: int) -> list[str] | None:
    line = lines[i].rstrip("\n")
    marker = "#: " if line[column:].startswith("#: ") else "# "
    prefix = line[:column] + marker
    cut = _break(line, len(prefix) - 1)
    if cut is None:
        return None
    head, tail = line[:cut].rstrip(), line[cut + 1:]
    following = lines[i + 1].rstrip("\n") if i + 1 < len(lines) else ""
    if following.startswith(prefix) and following[len(prefix):].strip():
        return lines[:i] + [head + "\n", prefix + tail + " " + following[len(prefix):] + "\n"
                            ] + lines[i + 2:]
    return lines[:i] + [head + "\n", prefix + tail + "\n"] + lines[i + 1:]


def module_name_of(root: Path, path: Path, origin: dict[Path, Path]) -> str | None:
    """The dotted name a Python file had before the moves (relative imports resolve from it);
    a package's ``__init__`` ends in ``.__init__`` so that one level up is the package."""
    rel = origin.get(path, path).relative_to(root)
    if rel.parts[0] != "gough_pin" or rel.suffix != ".py":
        return None
    parts = list(rel.with_suffix("").parts)
    return ".".join(parts if parts[-1] != "__init__" else parts[:-1] + ["__init__"])


def tree_files(root: Path, exclude: set[Path]) -> list[Path]:
    listed = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=root,
        check=True, capture_output=True, text=True).stdout.split("\0")
    files = []
    for name in sorted(set(listed)):
        path = root / name
        if name and path.suffix in SUFFIXES and path.is_file() and path.resolve() not in exclude:
            files.append(path)
    return files


# --------------------------------------------------------------------------- applying


def git_mv(root: Path, source: Path, target: Path) -> None:
    target.parent.mkdir(parents=True, exist_ok=True)
    tracked = subprocess.run(["git", "ls-files", "--error-unmatch", str(source)], cwd=root,
                             capture_output=True).returncode == 0
    if tracked:
        subprocess.run(["git", "mv", str(source), str(target)], cwd=root, check=True)
    else:
        shutil.move(str(source), str(target))


def package_init(root: Path, package: str, doc: str) -> tuple[Path, str, str]:
    """``(path, old text, new text)`` of a layer package's ``__init__.py`` with its docstring."""
    path = root / Path(*package.split(".")) / "__init__.py"
    old = path.read_text() if path.exists() else ""
    docstring = f'"""{doc}\n"""\n'
    if not old:
        return path, old, docstring
    tree = ast.parse(old)
    first = tree.body[0] if tree.body else None
    if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) and isinstance(
            first.value.value, str):
        lines = old.splitlines(keepends=True)
        rest = "".join(lines[first.end_lineno:])
        return path, old, docstring + rest
    return path, old, docstring + "\n" + old


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--root", type=Path, default=ROOT, help="the repository (default: "
                        "the one holding this script)")
    parser.add_argument("--extra", type=Path, action="append", default=[],
                        help="extra mapping file ('old new' or 'old:name new' per line)")
    parser.add_argument("--dry-run", action="store_true",
                        help="change nothing; exit 1 when a run would change something")
    parser.add_argument("--no-ruff", action="store_true", help="do not sort imports with ruff")
    args = parser.parse_args(argv)
    root = args.root.resolve()
    extra_modules, extra_symbols = read_extra(args.extra)
    moves = {**MOVES, **extra_modules}
    symbol_moves = {**SYMBOL_MOVES, **extra_symbols}
    check_table(moves)
    changed: list[Path] = []
    for move in FUNCTION_MOVES:
        changed += move_functions(root, move, args.dry_run)
        for name in move.names:
            symbol_moves.setdefault((move.source, name), (move.target,))
    plan = make_plan(root, moves, symbol_moves)
    for line in plan.skipped:
        print(f"skipped: {line}")
    for line in plan.refused:
        print(f"REFUSED: {line}", file=sys.stderr)

    origin: dict[Path, Path] = {}  # file after the moves -> where it was
    for source, target in plan.moves:
        if source.is_dir():
            for file in source.rglob("*.py"):
                origin[target / file.relative_to(source)] = file
        else:
            origin[target] = source
        print(f"move: {source.relative_to(root)} -> {target.relative_to(root)}")
        if not args.dry_run:
            git_mv(root, source, target)
        changed.append(target)
    packages = set(PACKAGE_DOCS) | {new.rpartition(".")[0] for new in moves.values()}
    for package in sorted(packages):
        if package == "gough_pin":
            continue
        doc = PACKAGE_DOCS.get(package)
        init = root / Path(*package.split(".")) / "__init__.py"
        if doc is None:
            if not init.exists():
                print(f"create: {init.relative_to(root)}")
                if not args.dry_run:
                    init.parent.mkdir(parents=True, exist_ok=True)
                    init.write_text(f'"""{package.rpartition(".")[2]}."""\n')
            continue
        path, old, new = package_init(root, package, doc)
        if old != new:
            print(f"docstring: {path.relative_to(root)}")
            if not args.dry_run:
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_text(new)
                changed.append(path)

    rewriter = Rewriter(plan, packages)
    exclude = {Path(__file__).resolve(), *(p.resolve() for p in args.extra)}
    files = tree_files(root, exclude)  # a dry run reads them where they are now
    rewritten = []
    for path in files:
        text = path.read_text()
        if path.suffix == ".py":
            new = rewriter.python(text, module_name_of(root, path, origin))
            if new != text:
                new = wrap_long_lines(new, text)
        elif path.suffix == ".ipynb":
            new = rewriter.notebook(text)
        else:
            new = rewriter.plain(text)
        if new != text:
            rewritten.append(path)
            if not args.dry_run:
                path.write_text(new)
    for path in rewritten:
        print(f"rewrite: {path.relative_to(root)}")
    py = [str(p) for p in rewritten + changed if p.suffix in (".py", ".ipynb") and p.exists()]
    if py and not args.dry_run and not args.no_ruff and shutil.which("ruff"):
        subprocess.run(["ruff", "check", "--quiet", "--select", "I", "--fix", *py], cwd=root,
                       check=False)
    if plan.refused:
        return 1
    if args.dry_run and (plan.moves or rewritten or changed):
        return 1
    print(f"relayout: {len(plan.moves)} moved, {len(rewritten)} files rewritten")
    return 0


if __name__ == "__main__":
    sys.exit(main())
