"""Issue 16 item 3, "one of each algorithm": by AST over gough_pin/, each algorithm below is
defined in one place.  Each is found by what its code does (a detector), not only by its name,
so a copy under another name is caught too; the expected places are listed with why.

Where a second copy exists that this branch did not remove, it is listed in ``NOT_YET_ONE``
with the reason: the test then fails when a further copy appears, or when the listed one goes
(so the list cannot rot).  ``test_the_detectors_catch_a_second_copy`` plants a copy of each
algorithm in a temporary tree and checks that the scan reports it."""

from __future__ import annotations

import ast
import shutil
from collections.abc import Callable
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "gough_pin"

SOLVES = {"solve", "_solve", "lstsq", "pinv", "cho_solve", "lu_solve", "solve_triangular"}
DETERMINANTS = {"slogdet", "log_det", "rank_gains", "swap_gains", "rank_update", "add_gains",
                "remove_losses", "_add_gains", "criterion_values", "_value"}


def _names(node: ast.AST) -> set[str]:
    """Every identifier and attribute name under ``node``."""
    out: set[str] = set()
    for child in ast.walk(node):
        if isinstance(child, ast.Name):
            out.add(child.id)
        elif isinstance(child, ast.Attribute):
            out.add(child.attr)
        elif isinstance(child, ast.arg):
            out.add(child.arg)
    return out


def _called(node: ast.AST) -> set[str]:
    """Names of the functions called under ``node`` (``np.linalg.solve`` -> ``solve``)."""
    out: set[str] = set()
    for child in ast.walk(node):
        if isinstance(child, ast.Call):
            func = child.func
            if isinstance(func, ast.Name):
                out.add(func.id)
            elif isinstance(func, ast.Attribute):
                out.add(func.attr)
    return out


def _loops(function: ast.AST) -> list[ast.AST]:
    return [n for n in ast.walk(function) if isinstance(n, (ast.For, ast.While))]


def damped_gauss_newton_loop(function: ast.FunctionDef) -> bool:
    """A loop that solves linear systems with a damping (Levenberg-Marquardt)."""
    return any(_called(loop) & SOLVES and any("damp" in n.lower() for n in _names(loop))
               for loop in _loops(function))


def gauss_newton_fit(function: ast.FunctionDef) -> bool:
    """A function named as a Gauss-Newton / LM fit (damped or not)."""
    name = function.name.lower()
    return "gauss_newton" in name or "levenberg" in name or "marquardt" in name


def exchange_loop(function: ast.FunctionDef) -> bool:
    """A loop picking the best candidate (argmax / argmin) by determinants: DETMAX, Fedorov
    exchanges, greedy additions (the one DETMAX keeps its argmax in small helpers, so only
    its Fedorov finish shows; a copy written inline, as bayesian.py's was, shows)."""
    return any(_called(loop) & {"argmax", "argmin"} and _names(loop) & DETERMINANTS
               for loop in _loops(function))


def log_det_of_a_matrix(function: ast.FunctionDef) -> bool:
    """``slogdet``, or the log of a Cholesky factor's diagonal."""
    called = _called(function)
    return "slogdet" in called or ("cholesky" in called and "log" in called
                                   and bool(called & {"diagonal", "diag"}))


def _is_o1_shape(node: ast.AST) -> bool:
    """``exp(x / (2 * p))``: Daney's O1 = det^(1/2p) / sqrt(N)."""
    if not (isinstance(node, ast.Call) and isinstance(node.func, (ast.Name, ast.Attribute))
            and (getattr(node.func, "id", None) or getattr(node.func, "attr", None)) == "exp"):
        return False
    return any(isinstance(arg, ast.BinOp) and isinstance(arg.op, ast.Div)
               and isinstance(arg.right, ast.BinOp) and isinstance(arg.right.op, ast.Mult)
               and any(isinstance(side, ast.Constant) and side.value == 2
                       for side in (arg.right.left, arg.right.right)) for arg in node.args)


def observability_indices(function: ast.FunctionDef) -> bool:
    """The O1 formula, or O2-O4 computed (a dict key / keyword ``O2``..``O4`` given an
    arithmetic value rather than read from elsewhere)."""
    for node in ast.walk(function):
        if _is_o1_shape(node):
            return True
        pairs: list[tuple[object, ast.AST]] = []
        if isinstance(node, ast.Dict):
            pairs = [(getattr(k, "value", None), v) for k, v in zip(node.keys, node.values,
                                                                    strict=True)]
        elif isinstance(node, ast.Call):
            pairs = [(k.arg, k.value) for k in node.keywords]
        for key, value in pairs:
            if key in ("O2", "O3", "O4") and any(
                    isinstance(n, ast.BinOp) or (isinstance(n, ast.Call) and _called(n) & {
                        "sqrt", "exp", "log", "min", "max"}) for n in ast.walk(value)):
                return True
    return False


def d_relaxation_solver(function: ast.FunctionDef) -> bool:
    """A loop over the Kiefer-Wolfowitz variance function (``.variances`` or a Newton
    direction on the weights): a D-relaxation iteration."""
    return any(_called(loop) & {"variances", "_newton_direction", "variance_function"}
               for loop in _loops(function)) or "newton" in function.name.lower() and (
        "weights" in _names(function) or "w" in _names(function))


def certificate_assembly(function: ast.FunctionDef) -> bool:
    """Builds a :class:`~gough_pin.design.certificate.Certificate`."""
    return "Certificate" in _called(function)


def poor_fit_threshold(function: ast.FunctionDef) -> bool:
    """A p-value compared with a number written in place (the threshold must be the one
    named constant)."""
    for node in ast.walk(function):
        if isinstance(node, ast.Compare):
            sides = [node.left, *node.comparators]
            if any("p_value" in _names(s) or "pvalue" in _names(s) for s in sides) and any(
                    isinstance(s, ast.Constant) and isinstance(s.value, float) for s in sides):
                return True
    return False


def holdout_rule(function: ast.FunctionDef) -> bool:
    """Draws the held-out rows at random (the hold-out rule)."""
    names = {n.lower() for n in _names(function)} | {function.name.lower()}
    return bool(_called(function) & {"choice", "permutation", "shuffle"}) and any(
        "holdout" in n or "hold_out" in n for n in names)


Detector = Callable[[ast.FunctionDef], bool]
#: algorithm -> (detector, {"module.py:function": why it is that algorithm's one place}).
ONE_PLACE: dict[str, tuple[Detector, dict[str, str]]] = {
    "damped Gauss-Newton loop": (damped_gauss_newton_loop, {
        "calibration/fit.py:damped_gauss_newton": "the one fit solver",
        "kinematics/model_import/closed_chain.py:assemble":
            "not a fit: closes an imported model's loops (minimum-norm steps on the "
            "configuration manifold), below the calibration layer it cannot import",
    }),
    "Gauss-Newton fit by name": (gauss_newton_fit, {
        "calibration/fit.py:damped_gauss_newton": "the one fit solver",
    }),
    "DETMAX / exchange": (exchange_loop, {
        "design/exact.py:detmax_recomputed": "the benchmark baseline (recomputed "
                                             "determinants), not used by any planner",
        "design/exact.py:_fedorov_polish": "the one DETMAX's Fedorov-exchange finish",
        "design/sqp.py:continuous_detmax": "Daney's continuous DETMAX (--method sqp): "
                                           "additions by SQP over the workspace, not "
                                           "candidates",
    }),
    "log det of an information matrix": (log_det_of_a_matrix, {
        "design/information.py:log_det": "the one log det",
        "design/information.py:rank_gains": "determinant lemma (capacitance, r x r)",
        "design/information.py:rank_update": "determinant lemma (capacitance, r x r)",
        "design/information.py:swap_gains": "determinant lemma (capacitance, 2r x 2r)",
        "design/exact.py:detmax_recomputed": "the benchmark baseline that recomputes "
                                             "every trial determinant on purpose",
    }),
    "O1-O4 observability indices": (observability_indices, {
        "measurement/observability.py:o1_index": "the O1 formula",
        "measurement/observability.py:index_values": "O1-O4 from eigenvalues",
    }),
    "D-relaxation Newton solver": (d_relaxation_solver, {
        "design/approximate.py:_newton_on_support": "Newton on the working set",
        "design/approximate.py:_newton_entry": "the same solver's entry step: violating "
                                               "points brought back by one Newton step",
        "design/approximate.py:multiplicative_d_optimal": "the fallback member of the one "
                                                          "family",
    }),
    "certificate assembly": (certificate_assembly, {
        "design/certificate.py:assemble_certificate": "the one assembly",
    }),
    "poor-fit threshold": (poor_fit_threshold, {}),
    "hold-out rule": (holdout_rule, {
        "calibration/validation.py:holdout_rows": "the one hold-out rule (inverse and "
                                                  "device fits)",
    }),
}

#: Second copies found and not removed on this branch: "module.py:function" -> why.
NOT_YET_ONE: dict[str, dict[str, str]] = {}


def scan(package: Path, detector: Detector) -> set[str]:
    """``module.py:function`` of every function under ``package`` the detector flags."""
    found = set()
    for path in sorted(package.rglob("*.py")):
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and detector(node):
                found.add(f"{path.relative_to(package).as_posix()}:{node.name}")
    return found


def _resolve_expected(algorithm: str) -> set[str]:
    return set(ONE_PLACE[algorithm][1]) | set(NOT_YET_ONE.get(algorithm, {}))


@pytest.mark.parametrize("algorithm", list(ONE_PLACE))
def test_each_algorithm_is_defined_in_one_place(algorithm):
    detector, _ = ONE_PLACE[algorithm]
    found = scan(PACKAGE, detector)
    expected = _resolve_expected(algorithm)
    assert found == expected, (
        f"{algorithm}: unexpected {sorted(found - expected)} (a second copy? use the one in "
        f"{sorted(ONE_PLACE[algorithm][1])}); gone {sorted(expected - found)} (update the "
        "lists)")


def test_the_one_definitions_exist_by_name():
    """The canonical names are defined exactly once, where the lists say."""
    for name, where in [("damped_gauss_newton", "calibration/fit.py"),
                        ("detmax", "design/exact.py"), ("greedy_design", "design/exact.py"),
                        ("round_weights", "design/exact.py"),
                        ("log_det", "design/information.py"),
                        ("index_values", "measurement/observability.py"),
                        ("o1_index", "measurement/observability.py"),
                        ("assemble_certificate", "design/certificate.py"),
                        ("solve_d_optimal_fast", "design/approximate.py")]:
        places = sorted(
            path.relative_to(PACKAGE).as_posix() for path in PACKAGE.rglob("*.py")
            if any(isinstance(n, ast.FunctionDef) and n.name == name
                   for n in ast.parse(path.read_text()).body))
        assert places == [where], f"{name} defined in {places}"


def test_one_poor_fit_significance():
    """The p-value threshold is one named constant: ``fit_checks.SIGNIFICANCE`` (1e-3), with
    ``validation.POOR_FIT_P_VALUE`` an alias of it; the 1e-6 of validation is the
    lower tail (residuals implausibly *small*), another test."""
    constants = {}
    for path in PACKAGE.rglob("*.py"):
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(
                    node.targets[0], ast.Name):
                name = node.targets[0].id
                if "SIGNIFICANCE" in name or "P_VALUE" in name:
                    value = node.value
                    constants[f"{path.relative_to(PACKAGE).as_posix()}:{name}"] = (
                        value.value if isinstance(value, ast.Constant) else
                        getattr(value, "id", None))
    assert constants == {"calibration/fit_checks.py:SIGNIFICANCE": 1e-3,
                         "calibration/validation.py:POOR_FIT_P_VALUE": "SIGNIFICANCE",
                         "calibration/validation.py:TOO_GOOD_P_VALUE": 1e-6}, constants


COPIES = {
    "damped Gauss-Newton loop": '''
def my_fit(x, jac, res):
    lam = 1e-3
    for _ in range(10):
        damping = lam * 2
        x = x - np.linalg.solve(jac.T @ jac + damping * np.eye(3), jac.T @ res(x))
    return x
''',
    "Gauss-Newton fit by name": '''
def levenberg_fit(x):
    return x
''',
    "DETMAX / exchange": '''
def my_exchange(rows, design):
    for _ in range(5):
        gains = [np.linalg.slogdet(r.T @ r)[1] for r in rows]
        design[0] = int(np.argmax(gains))
    return design
''',
    "log det of an information matrix": '''
def logdet(m):
    c = np.linalg.cholesky(m)
    return 2 * np.log(np.diagonal(c)).sum()
''',
    "O1-O4 observability indices": '''
def my_indices(eig, n):
    return {"O2": np.sqrt(eig.min() / eig.max()), "O1": 0}
''',
    "D-relaxation Newton solver": '''
def my_relaxation(candidates, w):
    for _ in range(100):
        d = candidates.variances(np.linalg.inv(candidates.information(w)))
        w = w * d / d.size
    return w
''',
    "certificate assembly": '''
def my_certificate(c):
    return Certificate(max_variance=1.0)
''',
    "poor-fit threshold": '''
def poor(result):
    return result.p_value < 1e-6
''',
    "hold-out rule": '''
def pick(n, holdout, rng):
    return rng.permutation(n)[:holdout]
''',
}


def test_the_detectors_catch_a_second_copy(tmp_path):
    """A copy of each algorithm, planted in a copy of the package, is reported (and nothing
    else changes)."""
    assert set(COPIES) == set(ONE_PLACE)
    planted = tmp_path / "gough_pin"
    shutil.copytree(PACKAGE, planted, ignore=shutil.ignore_patterns("__pycache__"))
    (planted / "design" / "second_copy.py").write_text(
        "import numpy as np\n" + "\n".join(COPIES.values()))
    for algorithm, (detector, _) in ONE_PLACE.items():
        extra = scan(planted, detector) - _resolve_expected(algorithm)
        assert extra and all(e.startswith("design/second_copy.py:") for e in extra), (
            algorithm, extra)
