"""tools/relayout.py on a small git repository: it moves, rewrites every import form, leaves
alone what it must, and a second run changes nothing.

The module names here are made up (``gough_pin.alpha`` ...) so that running the real table
over the repository leaves this file as it is.
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def relayout():
    spec = importlib.util.spec_from_file_location("relayout", ROOT / "tools" / "relayout.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["relayout"] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    yield module
    del sys.modules["relayout"]


FILES = {
    "gough_pin/__init__.py": "",
    "gough_pin/errors.py": "class Oops(Exception):\n    pass\n",
    "gough_pin/alpha.py": "def f() -> int:\n    return 1\n",
    "gough_pin/pkg/__init__.py": '"""Old docstring."""\n\nfrom gough_pin.pkg.gamma import gamma\n',
    "gough_pin/pkg/beta.py": "def helper() -> int:\n    return 2\n\n\ndef other() -> int:\n"
                             "    return 3\n",
    "gough_pin/pkg/gamma.py": "from . import beta as b\nfrom .beta import helper\n\n\n"
                              "def gamma() -> int:\n    return helper() + b.other()\n",
    "gough_pin/user.py": (
        '"""Uses :mod:`gough_pin.alpha` and :func:`gough_pin.pkg.beta.helper`."""\n'
        "import gough_pin.alpha as al\n"
        "from gough_pin import alpha, errors\n"
        "from gough_pin.pkg import gamma\n"
        "from gough_pin.pkg.beta import (\n    helper,\n    other as o,\n)\n\n"
        "TARGET = \"gough_pin.alpha.f\"\n\n\n"
        "def total() -> int:\n"
        "    from gough_pin.pkg import gamma as module_gamma  # the function, re-exported\n"
        "    import gough_pin.alpha\n\n"
        "    return (al.f() + alpha.f() + gamma() + helper() + o() + module_gamma()\n"
        "            + gough_pin.alpha.f() + (errors.Oops is not None))\n"),
    "docs.md": "See `gough_pin/alpha.py` and gough_pin.pkg.beta.helper:\n\n```\n"
               "from gough_pin import alpha, errors\n```\n",
}


def _notebook() -> str:
    notebook = {"cells": [{"cell_type": "code", "execution_count": None, "metadata": {},
                           "outputs": [], "source": ["from gough_pin import alpha\n",
                                                     "alpha.f()"]}],
                "metadata": {}, "nbformat": 4, "nbformat_minor": 5}
    return json.dumps(notebook, indent=1, ensure_ascii=False) + "\n"


@pytest.fixture()
def repo(tmp_path):
    for relative, text in {**FILES, "nb.ipynb": _notebook()}.items():
        path = tmp_path / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    for command in (["init", "-q"], ["add", "-A"]):
        subprocess.run(["git", *command], cwd=tmp_path, check=True, capture_output=True)
    return tmp_path


def _total(root: Path) -> int:
    code = "import gough_pin.user as u; print(u.total())"
    done = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True,
                          text=True, env={**os.environ, "PYTHONPATH": str(root)})
    assert done.returncode == 0, done.stderr
    return int(done.stdout)


def _configure(monkeypatch, relayout, symbols=None):
    monkeypatch.setattr(relayout, "MOVES", {
        "gough_pin.alpha": "gough_pin.layer.alpha",
        "gough_pin.pkg.gamma": "gough_pin.layer.gamma",
        "gough_pin.never_was": "gough_pin.layer.never_was"})
    monkeypatch.setattr(relayout, "SYMBOL_MOVES", symbols or {})
    monkeypatch.setattr(relayout, "FUNCTION_MOVES", ())
    monkeypatch.setattr(relayout, "PACKAGE_DOCS", {"gough_pin.layer": "The layer."})


def test_moves_rewrite_every_form_and_a_second_run_changes_nothing(repo, relayout,
                                                                     monkeypatch, capsys):
    before = _total(repo)
    _configure(monkeypatch, relayout)
    assert relayout.main(["--root", str(repo), "--no-ruff"]) == 0
    out = capsys.readouterr().out
    assert "skipped: gough_pin.never_was -> gough_pin.layer.never_was: neither exists" in out
    assert not (repo / "gough_pin/alpha.py").exists()
    tracked = subprocess.run(["git", "ls-files"], cwd=repo, capture_output=True,
                             text=True).stdout.split()
    assert "gough_pin/layer/alpha.py" in tracked and "gough_pin/layer/gamma.py" in tracked
    assert (repo / "gough_pin/layer/__init__.py").read_text() == '"""The layer.\n"""\n'
    assert _total(repo) == before  # the rewritten tree runs and computes the same

    user = (repo / "gough_pin/user.py").read_text()
    assert "import gough_pin.layer.alpha as al\n" in user
    assert "from gough_pin.layer import alpha\nfrom gough_pin import errors\n" in user
    # the package re-exports a function under the moved module's name: that stays
    assert "from gough_pin.pkg import gamma\n" in user
    assert "from gough_pin.pkg import gamma as module_gamma  # the function" in user
    assert "    import gough_pin.layer.alpha\n" in user and "gough_pin.layer.alpha.f()" in user
    assert 'TARGET = "gough_pin.layer.alpha.f"' in user
    assert ":mod:`gough_pin.layer.alpha`" in user
    # the moved module's relative imports are written absolute, from where it was
    gamma = (repo / "gough_pin/layer/gamma.py").read_text()
    assert gamma.startswith("from gough_pin.pkg import beta as b\n"
                            "from gough_pin.pkg.beta import helper\n")
    assert (repo / "gough_pin/pkg/__init__.py").read_text().endswith(
        "from gough_pin.layer.gamma import gamma\n")
    docs = (repo / "docs.md").read_text()
    assert "`gough_pin/layer/alpha.py`" in docs and "gough_pin.pkg.beta.helper" in docs
    assert "from gough_pin.layer import alpha\nfrom gough_pin import errors\n" in docs
    cell = json.loads((repo / "nb.ipynb").read_text())["cells"][0]["source"]
    assert cell == ["from gough_pin.layer import alpha\n", "alpha.f()"]

    snapshot = {p: p.read_text() for p in repo.rglob("*") if p.is_file() and ".git" not in
                p.parts}
    assert relayout.main(["--root", str(repo), "--no-ruff", "--dry-run"]) == 0
    assert relayout.main(["--root", str(repo), "--no-ruff"]) == 0
    assert snapshot == {p: p.read_text() for p in repo.rglob("*") if p.is_file()
                        and ".git" not in p.parts}


def test_a_moved_name_is_rewritten_only_once_its_new_module_defines_it(repo, relayout,
                                                                        monkeypatch):
    symbols = {("gough_pin.pkg.beta", "helper"): ("gough_pin.lower.helpers",)}
    _configure(monkeypatch, relayout, symbols)
    assert relayout.main(["--root", str(repo), "--no-ruff"]) == 0
    assert "from gough_pin.pkg.beta import (\n    helper," in \
        (repo / "gough_pin/user.py").read_text()

    # the other branch moves the name: now the imports split, and the tree still runs
    (repo / "gough_pin/lower").mkdir()
    (repo / "gough_pin/lower/__init__.py").write_text("")
    (repo / "gough_pin/lower/helpers.py").write_text("def helper() -> int:\n    return 2\n")
    beta = repo / "gough_pin/pkg/beta.py"
    beta.write_text("def other() -> int:\n    return 3\n")
    gamma = repo / "gough_pin/layer/gamma.py"
    assert relayout.main(["--root", str(repo), "--no-ruff", "--dry-run"]) == 1
    assert relayout.main(["--root", str(repo), "--no-ruff"]) == 0
    user = (repo / "gough_pin/user.py").read_text()
    assert "from gough_pin.lower.helpers import helper\n" \
           "from gough_pin.pkg.beta import other as o\n" in user
    assert "from gough_pin.lower.helpers import helper\n" in gamma.read_text()
    assert "gough_pin.lower.helpers.helper" in (repo / "docs.md").read_text()
    assert _total(repo) == 1 + 1 + 5 + 2 + 3 + 5 + 1 + 1


def test_extra_mapping_file_and_refusal_when_both_exist(repo, relayout, monkeypatch, capsys):
    _configure(monkeypatch, relayout)
    extra = repo / "more.txt"
    extra.write_text("# a merged branch's module\ngough_pin.pkg.beta gough_pin.layer.beta\n")
    assert relayout.main(["--root", str(repo), "--no-ruff", "--extra", str(extra)]) == 0
    assert (repo / "gough_pin/layer/beta.py").exists()
    assert "from gough_pin.layer import beta as b\n" in \
        (repo / "gough_pin/layer/gamma.py").read_text()
    assert _total(repo) == 1 + 1 + 5 + 2 + 3 + 5 + 1 + 1
    (repo / "gough_pin/alpha.py").write_text("")  # an old module re-created by a merge
    capsys.readouterr()
    assert relayout.main(["--root", str(repo), "--no-ruff"]) == 1
    assert "REFUSED: gough_pin.alpha -> gough_pin.layer.alpha: both exist" in \
        capsys.readouterr().err


DELTA = """\"\"\"Scaling.\"\"\"

from __future__ import annotations

import math
import os
from dataclasses import dataclass

#: The scale.
SCALE = 2.0


def scaled(x: float) -> float:
    return math.floor(x * SCALE)


def keep(x: float) -> float:
    return scaled(x) + len(os.sep)


@dataclass(frozen=True)
class Rig:
    \"\"\"A rig.\"\"\"

    size: float
"""


def test_definitions_move_with_their_imports_and_their_importers_follow(repo, relayout,
                                                                         monkeypatch):
    (repo / "gough_pin/pkg/delta.py").write_text(DELTA)
    (repo / "gough_pin/late.py").write_text(
        "def value() -> float:\n    from gough_pin.pkg.delta import SCALE, Rig, keep, scaled\n\n"
        "    return SCALE + keep(1.6) + scaled(2.6) + Rig(4.0).size\n")
    subprocess.run(["git", "add", "-A"], cwd=repo, check=True)
    code = "import gough_pin.late as m; print(m.value())"
    env = {**os.environ, "PYTHONPATH": str(repo)}

    def value() -> str:
        done = subprocess.run([sys.executable, "-c", code], cwd=repo, capture_output=True,
                              text=True, env=env)
        assert done.returncode == 0, done.stderr
        return done.stdout

    before = value()
    _configure(monkeypatch, relayout)
    monkeypatch.setattr(relayout, "FUNCTION_MOVES", (relayout.FunctionMove(
        "gough_pin.pkg.delta", ("SCALE", "scaled", "Rig", "absent"), "gough_pin.layer.scaling",
        "Scaled floors."),))
    assert relayout.main(["--root", str(repo), "--no-ruff"]) == 0
    assert value() == before
    scaling = (repo / "gough_pin/layer/scaling.py").read_text()
    assert scaling.startswith('r"""Scaled floors.\n"""\n\nfrom __future__ import annotations\n')
    assert "import math\n" in scaling and "import os" not in scaling
    assert "#: The scale.\nSCALE = 2.0\n" in scaling and "def scaled(" in scaling
    assert "from dataclasses import dataclass\n" in scaling
    assert "@dataclass(frozen=True)\nclass Rig:" in scaling
    delta = (repo / "gough_pin/pkg/delta.py").read_text()
    assert "import math" not in delta and "import os\n" in delta and "SCALE =" not in delta
    assert "dataclass" not in delta
    assert "from gough_pin.layer.scaling import scaled\n" in delta and "def keep(" in delta
    late = (repo / "gough_pin/late.py").read_text()
    assert "    from gough_pin.layer.scaling import SCALE, Rig, scaled\n" \
           "    from gough_pin.pkg.delta import keep\n" in late
    snapshot = {p: p.read_text() for p in repo.rglob("*.py")}
    assert relayout.main(["--root", str(repo), "--no-ruff"]) == 0
    assert snapshot == {p: p.read_text() for p in repo.rglob("*.py")}
