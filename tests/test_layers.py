"""The layer rule of gough_pin, checked on its import graph (read from the source by ``ast``).

Layers, lowest first (``tools/relayout.py`` moves the modules into them)::

    core          gough_pin.errors, pose, progress, units, resources
    io            gough_pin.io.*
    kinematics    gough_pin.kinematics.*
    root          gough_pin (load_platform)
    viewer        gough_pin.viewer.*
    measurement   gough_pin.measurement.*
    design        gough_pin.design.*            } never each other
    calibration   gough_pin.calibration.*       }
    studies       gough_pin.studies.*
    cli           gough_pin.cli, gough_pin.cli.*, gough_pin.cli_*, entry, __main__

A module may import its own layer and those :data:`ALLOWED` lists for it.  Every
``import``/``from ... import`` of a gough_pin module is an edge, wherever it stands: at the top,
inside a function (a deferred import still needs the other module: it only moves the failure
to run time) or under ``if TYPE_CHECKING:`` (an annotation is a dependency of the reader).
``from gough_pin.x import y`` is an edge to ``gough_pin.x.y`` when that is a module, else to
``gough_pin.x``; relative imports are resolved.  The implicit import of a module's parent
package (``gough_pin/calibration/__init__.py`` runs before ``gough_pin.calibration.fit``) is
not an edge: a package's ``__init__`` re-exporting its own modules is no cycle.
"""

from __future__ import annotations

import ast
import functools
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

CORE = frozenset({"gough_pin.errors", "gough_pin.pose", "gough_pin.progress", "gough_pin.units",
                  "gough_pin.resources"})
PACKAGES = ("io", "kinematics", "viewer", "measurement", "design", "calibration", "studies")
_BELOW_MEASUREMENT = frozenset({"core", "io", "kinematics", "root"})
#: layer -> the layers its modules may import (their own included).
ALLOWED: dict[str, frozenset[str]] = {
    "core": frozenset({"core"}),
    "io": frozenset({"core", "io"}),
    "kinematics": frozenset({"core", "io", "kinematics"}),
    "root": frozenset({"core", "io", "kinematics", "root"}),
    "viewer": _BELOW_MEASUREMENT | {"viewer"},
    "measurement": _BELOW_MEASUREMENT | {"measurement"},
    "design": _BELOW_MEASUREMENT | {"viewer", "measurement", "design"},
    "calibration": _BELOW_MEASUREMENT | {"viewer", "measurement", "calibration"},
    "studies": _BELOW_MEASUREMENT | {"viewer", "measurement", "design", "calibration", "studies"},
    "cli": _BELOW_MEASUREMENT | {"viewer", "measurement", "design", "calibration", "studies",
                                 "cli"},
}

#: The prior and covariance helpers that branch ``fitonce`` moves out of
#: ``calibration/identification.py`` into ``measurement/prior.py`` / ``covariance.py``.  Until
#: those modules exist (this branch alone), importing these names from identification is the
#: one tolerated exception; once they exist, ``tools/relayout.py`` points every such import at
#: them and :func:`test_the_fitonce_exception_is_only_used_before_the_move` makes it strict.
FITONCE_MODULE = "gough_pin.calibration.identification"
FITONCE_NAMES = frozenset({
    "default_prior_std", "default_perturbation", "check_perturbation", "resolve_prior",
    "row_variances", "posterior_covariances", "predicted_std", "pose_covariances",
    "gls_covariance", "estimate_covariance"})
FITONCE_TARGETS = ("gough_pin/measurement/prior.py", "gough_pin/measurement/covariance.py")


@dataclass(frozen=True)
class Edge:
    """``importer`` imports ``imported`` (the names taken from it) at ``line``."""

    importer: str
    imported: str
    names: frozenset[str]
    line: int
    where: str  # "top", "function" or "type-checking"

    def __str__(self) -> str:
        names = ", ".join(sorted(self.names))
        return (f"{self.importer} -> {self.imported} ({names}; line {self.line}, "
                f"{self.where})")

    @property
    def fitonce(self) -> bool:
        """An import of the prior/covariance helpers from identification (see above)."""
        return self.imported == FITONCE_MODULE and bool(self.names) and \
            self.names <= FITONCE_NAMES


def modules_of(root: Path) -> dict[str, Path]:
    """Dotted name -> file of every module of the package under ``root``."""
    modules = {}
    for path in sorted((root / "gough_pin").rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        modules[".".join(parts)] = path
    return modules


@functools.cache
def _bound_names(init: Path | None, package: str) -> frozenset[str]:
    """Names a package's ``__init__`` binds to something else than its submodule (a function
    re-exported under its module's name): ``from package import name`` takes that."""
    if init is None or init.name != "__init__.py":
        return frozenset()
    names: set[str] = set()
    for node in ast.parse(init.read_text()).body:
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module != package:
            names.update(a.asname or a.name for a in node.names)
        elif isinstance(node, ast.FunctionDef | ast.ClassDef):
            names.add(node.name)
    return frozenset(names)


def _where(node: ast.AST, parents: dict[ast.AST, ast.AST]) -> str:
    where = "top"
    while node in parents:
        node = parents[node]
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda):
            return "function"
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            where = "type-checking"
    return where


def import_edges(root: Path) -> tuple[dict[str, Path], list[Edge], list[str]]:
    """``(modules, edges, unresolved)``: the graph, and imports naming no module."""
    modules = modules_of(root)
    edges: list[Edge] = []
    unresolved: list[str] = []
    for name, path in modules.items():
        tree = ast.parse(path.read_text(), filename=str(path))
        parents = {child: node for node in ast.walk(tree) for child in ast.iter_child_nodes(node)}
        is_package = path.name == "__init__.py"
        for node in ast.walk(tree):
            targets: list[tuple[str, frozenset[str]]] = []
            if isinstance(node, ast.Import):
                targets = [(a.name, frozenset()) for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = name.split(".") if is_package else name.split(".")[:-1]
                    base = base[: len(base) - node.level + 1]
                    module = ".".join(base + ([node.module] if node.module else []))
                else:
                    module = node.module or ""
                taken: list[str] = []
                for alias in node.names:
                    if f"{module}.{alias.name}" in modules and alias.name not in \
                            _bound_names(modules.get(module), module):
                        targets.append((f"{module}.{alias.name}", frozenset({"<module>"})))
                    else:
                        taken.append(alias.name)
                if taken:
                    targets.append((module, frozenset(taken)))
            for target, names in targets:
                if target != "gough_pin" and not target.startswith("gough_pin."):
                    continue
                if target not in modules:
                    unresolved.append(f"{name} line {node.lineno}: {target}")
                    continue
                if target != name:
                    edges.append(Edge(name, target, names, node.lineno, _where(node, parents)))
    return modules, edges, unresolved


def layer_of(module: str) -> str | None:
    """The layer of a module, ``None`` when it is in none (a module left at the top)."""
    if module in CORE:
        return "core"
    if module == "gough_pin":
        return "root"
    if module in ("gough_pin.entry", "gough_pin.__main__", "gough_pin.cli") or \
            module.startswith(("gough_pin.cli.", "gough_pin.cli_")):
        return "cli"
    for package in PACKAGES:
        if module == f"gough_pin.{package}" or module.startswith(f"gough_pin.{package}."):
            return package
    return None


def layer_violations(edges: list[Edge], exempt_fitonce: bool) -> list[str]:
    found = []
    for edge in edges:
        low, high = layer_of(edge.importer), layer_of(edge.imported)
        if low is None or high is None:
            continue  # reported by test_every_module_has_a_layer
        if high not in ALLOWED[low] and not (exempt_fitonce and edge.fitonce):
            found.append(f"{low} imports {high}: {edge}")
    return found


def cycles(edges: list[Edge], exempt_fitonce: bool) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan, iterative)."""
    graph: dict[str, set[str]] = {}
    for edge in edges:
        if not (exempt_fitonce and edge.fitonce):
            graph.setdefault(edge.importer, set()).add(edge.imported)
            graph.setdefault(edge.imported, set())
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            node, children = work[-1]
            for child in children:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                    break
                if child in on_stack:
                    low[node] = min(low[node], index[child])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        component.append(member)
                        if member == node:
                            break
                    if len(component) > 1:
                        found.append(sorted(component))
    return found


def _explain(component: list[str], edges: list[Edge]) -> str:
    members = set(component)
    inside = [str(e) for e in edges if e.importer in members and e.imported in members]
    return "cycle " + " <-> ".join(component) + ":\n    " + "\n    ".join(inside)


def _fitonce_moved(root: Path) -> bool:
    return any((root / target).exists() for target in FITONCE_TARGETS)


@pytest.fixture(scope="module")
def graph() -> tuple[dict[str, Path], list[Edge], list[str]]:
    return import_edges(ROOT)


# --------------------------------------------------------------------------- the rule


def test_every_module_has_a_layer(graph):
    modules, _, _ = graph
    homeless = [m for m in modules if layer_of(m) is None]
    assert homeless == [], ("modules in no layer (add them to tools/relayout.py's table or "
                            "--extra file and re-run it): " + ", ".join(homeless))


def test_every_import_names_a_module(graph):
    _, _, unresolved = graph
    assert unresolved == [], "imports of missing gough_pin modules:\n" + "\n".join(unresolved)


def test_each_layer_imports_only_the_layers_below(graph):
    _, edges, _ = graph
    found = layer_violations(edges, exempt_fitonce=not _fitonce_moved(ROOT))
    assert found == [], "layer violations:\n" + "\n".join(found)


def test_design_and_calibration_never_import_each_other(graph):
    _, edges, _ = graph
    exempt = not _fitonce_moved(ROOT)
    crossing = [str(e) for e in edges if not (exempt and e.fitonce)
                and {layer_of(e.importer), layer_of(e.imported)} == {"design", "calibration"}]
    assert crossing == [], "\n".join(crossing)


def test_no_import_cycles_outside_the_command_line(graph):
    _, edges, _ = graph
    found = [c for c in cycles(edges, exempt_fitonce=not _fitonce_moved(ROOT))
             if any(layer_of(m) != "cli" for m in c)]
    assert found == [], "\n".join(_explain(c, edges) for c in found)


def test_no_import_cycles_in_the_command_line(graph):
    _, edges, _ = graph
    found = [c for c in cycles(edges, exempt_fitonce=False) if all(layer_of(m) == "cli"
                                                                   for m in c)]
    assert found == [], "\n".join(_explain(c, edges) for c in found)


def test_the_fitonce_exception_is_only_used_before_the_move(graph):
    """Once measurement/prior.py or covariance.py exist, no module below calibration imports
    the helpers from identification any more (the relayout pointed them at the new modules)."""
    if not _fitonce_moved(ROOT):
        pytest.skip("branch fitonce not merged: measurement/prior.py, covariance.py missing")
    _, edges, _ = graph
    left = [str(e) for e in edges if e.imported == FITONCE_MODULE and e.names & FITONCE_NAMES
            and layer_of(e.importer) in ("design", "measurement")]
    assert left == [], "still imported from identification:\n" + "\n".join(left)


def test_every_module_imports_in_a_fresh_interpreter(graph):
    """The moved modules and rewritten imports load (an import rewritten wrong, a cycle that
    breaks at import time, a module-level name looked up in the old place)."""
    modules, _, _ = graph
    names = [m for m in modules if not m.endswith("__main__")]
    code = "import importlib, sys\nfor name in sys.argv[1:]:\n    importlib.import_module(name)\n"
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    result = subprocess.run([sys.executable, "-c", code, *names], cwd=ROOT, capture_output=True,
                            text=True, timeout=600, env=env)
    assert result.returncode == 0, result.stderr[-3000:]


# --------------------------------------------------------------------------- the checker


def _write(root: Path, files: dict[str, str]) -> None:
    for relative, text in files.items():
        path = root / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


def test_the_checker_finds_planted_violations_and_cycles(tmp_path):
    """A small tree with one violation of each kind: a design module importing calibration
    inside a function, kinematics importing measurement under TYPE_CHECKING back into a
    cycle, a relative import, an unknown module, a module in no layer."""
    _write(tmp_path, {
        "gough_pin/__init__.py": "",
        "gough_pin/errors.py": "",
        "gough_pin/stray.py": "from gough_pin import errors\n",
        "gough_pin/kinematics/__init__.py": "",
        "gough_pin/kinematics/platform.py": (
            "from typing import TYPE_CHECKING\n"
            "if TYPE_CHECKING:\n    from gough_pin.measurement.devices import Device\n"),
        "gough_pin/measurement/__init__.py": "",
        "gough_pin/measurement/devices.py": "from ..kinematics import platform\n",
        "gough_pin/design/__init__.py": "",
        "gough_pin/design/planner.py": (
            "from gough_pin.calibration.identification import default_prior_std\n"
            "def plan():\n    from gough_pin.calibration import fit\n"
            "    import gough_pin.nowhere\n"),
        "gough_pin/calibration/__init__.py": "",
        "gough_pin/calibration/identification.py": "",
        "gough_pin/calibration/fit.py": "",
    })
    modules, edges, unresolved = import_edges(tmp_path)
    assert [m for m in modules if layer_of(m) is None] == ["gough_pin.stray"]
    assert unresolved == ["gough_pin.design.planner line 4: gough_pin.nowhere"]
    relative = [e for e in edges if e.importer == "gough_pin.measurement.devices"]
    assert [(e.imported, e.where) for e in relative] == [("gough_pin.kinematics.platform",
                                                          "top")]
    strict = layer_violations(edges, exempt_fitonce=False)
    assert len(strict) == 3
    assert any("kinematics imports measurement" in v and "type-checking" in v for v in strict)
    assert any("design imports calibration" in v and "function" in v and "fit" in v
               for v in strict)
    lenient = layer_violations(edges, exempt_fitonce=True)
    assert len(lenient) == 2 and not any("default_prior_std" in v for v in lenient)
    assert cycles(edges, exempt_fitonce=False) == [["gough_pin.kinematics.platform",
                                                    "gough_pin.measurement.devices"]]


def test_the_cycle_finder_against_brute_force():
    """Tarjan's components against reachability by brute force on random graphs."""
    import random

    rng = random.Random(0)
    for trial in range(200):
        n = rng.randint(2, 9)
        nodes = [f"gough_pin.m{i}" for i in range(n)]
        pairs = [(a, b) for a in nodes for b in nodes if a != b and rng.random() < 0.2]
        edges = [Edge(a, b, frozenset(), 1, "top") for a, b in pairs]
        reach = {a: {b for x, b in pairs if x == a} for a in nodes}
        for _ in range(n):
            for a in nodes:
                reach[a] |= set().union(*(reach[b] for b in reach[a])) if reach[a] else set()
        expected = sorted(sorted(group) for group in {
            frozenset({a} | {b for b in nodes if b in reach[a] and a in reach[b]})
            for a in nodes if any(a in reach[b] for b in reach[a])})
        assert sorted(cycles(edges, exempt_fitonce=False)) == expected, (trial, pairs)
