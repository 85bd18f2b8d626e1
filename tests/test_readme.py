"""README's Python example runs as written (documentation that cannot lag the code)."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parent.parent / "README.md"


def test_readme_python_blocks_run(capsys) -> None:
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks, "README has no Python example"
    for block in blocks:
        exec(compile(block, "README.md", "exec"), {})
    out = capsys.readouterr().out
    assert "D-efficiency" in out and "MonteCarloResult" in out


def test_readme_whole_loop_runs_in_its_own_folder(tmp_path) -> None:
    import subprocess

    section = README.read_text().split("## The whole loop", 1)[1]
    block = re.search(r"```bash\n(.*?)```", section, flags=re.S).group(1)
    lines = [line for line in block.replace("\\\n", " ").splitlines() if line.strip()]
    batch = [line for line in lines if "--html" in line or "view" not in line]  # not the server
    subprocess.run(["bash", "-euo", "pipefail", "-c", "\n".join(batch)], cwd=tmp_path,
                   check=True, capture_output=True, timeout=600)
    made = sorted(p.name for p in (tmp_path / "loop").iterdir())
    assert {"plan.json", "report.json", "measured.csv", "measured.truth.yaml",
            "calibrated.urdf", "calibrated.closures.yaml", "calibrated.yaml",
            "calibrated.report.json", "plan.html", "sheet.csv", "readings.csv",
            "certificate.html"} <= set(made)
    assert [p.name for p in tmp_path.iterdir()] == ["loop"]  # nothing outside its folder


def test_readme_bring_your_own_model_runs(tmp_path) -> None:
    """The "Bring your own model" commands, from a folder holding the test models as a checkout
    does."""
    import shutil
    import subprocess

    section = README.read_text().split("## Bring your own model", 1)[1].split("\n## ", 1)[0]
    block = re.search(r"```bash\n(.*?)```", section, flags=re.S).group(1)
    shutil.copytree(README.parent / "tests" / "foreign", tmp_path / "tests" / "foreign")
    subprocess.run(["bash", "-euo", "pipefail", "-c", block], cwd=tmp_path, check=True,
                   capture_output=True, timeout=600)
    assert sorted(p.name for p in (tmp_path / "byom").iterdir()) == [
        "hexapod.yaml", "plan.html", "plan.json"]
    assert "# leg 1: universal joint of revolutes" in (tmp_path / "byom/hexapod.yaml").read_text()


def test_readme_measuring_device_commands_run(tmp_path) -> None:
    """The tracker example of "Measuring devices" runs as written, in its own folder."""
    import subprocess

    section = README.read_text().split("## Measuring devices", 1)[1].split("\n## ", 1)[0]
    block = re.search(r"```bash\n(.*?)```", section, flags=re.S).group(1)
    subprocess.run(["bash", "-euo", "pipefail", "-c", block], cwd=tmp_path, check=True,
                   capture_output=True, timeout=600)
    made = sorted(p.name for p in (tmp_path / "tracker").iterdir())
    assert {"targets.yaml", "plan.json", "report.json", "measured.csv", "calibrated.urdf",
            "calibrated.device.yaml", "calibrated.report.json"} <= set(made)
