"""``plan --method sqp`` on issue 18's shapes, this checkout against main's code, same run.

Run: python benchmarks/bench_sqp.py [--repeats 3] [--main /work/main] [--skip-quality]

1. Wall (and CPU user) seconds of ``gough-pin plan --urdf tests/geometries/<shape>.yaml
   --method sqp`` (N = 18, the CLI defaults) on each shape of ``ANY_HEXAPODS``: the median of
   ``--repeats`` runs, this checkout and ``--main`` alternated in each repeat (each in its own
   process, ``PYTHONPATH`` pointing at the code measured).
2. Quality: the final log det of :func:`gough_pin.design.sqp.continuous_detmax` (N = 18,
   criterion D, Daney's 40 starts) over seeds 0-4 on the bundled platform and two shapes,
   for both codes.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT / "tests"))
from hexapods import ANY_HEXAPODS  # noqa: E402

QUALITY_PLATFORMS = ("default", "small_instrument", "octahedral_y_up")
QUALITY_CODE = """
import json, sys
sys.path.insert(0, {tests!r})
import gough_pin
from hexapods import ANY_HEXAPODS
from gough_pin.design.sqp import continuous_detmax
out = {{}}
for name in {names!r}:
    geometry = gough_pin.reference_geometry() if name == "default" else ANY_HEXAPODS[name]()
    platform = gough_pin.Platform.from_geometry(geometry)
    out[name] = [continuous_detmax(platform, 18, criterion="D", seed=seed,
                                   show_progress=False).log_det for seed in range(5)]
print(json.dumps(out))
"""


def _environment(code_root: Path) -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(code_root)}


def _check_imports(code_root: Path) -> None:
    """Each subprocess must import the code it is meant to measure."""
    with tempfile.TemporaryDirectory() as empty:
        where = subprocess.run(
            [sys.executable, "-c", "import gough_pin; print(gough_pin.__file__)"],
            env=_environment(code_root), check=True, capture_output=True, text=True,
            cwd=empty).stdout.strip()
    if not Path(where).resolve().is_relative_to(code_root.resolve()):
        raise SystemExit(f"PYTHONPATH={code_root} imports gough_pin from {where}")


def _timed_plan(code_root: Path, shape: str, out_dir: Path) -> tuple[float, float]:
    """Wall and CPU-user seconds of one ``plan --method sqp`` process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "gough_pin.cli", "plan", "--urdf",
                    str(ROOT / "tests" / "geometries" / f"{shape}.yaml"), "--method", "sqp",
                    "--out", str(out_dir / f"{shape}.json")],
                   env=_environment(code_root), check=True, capture_output=True,
                   cwd=out_dir)  # not ROOT: ``python -m`` puts the cwd first on sys.path
    wall = time.perf_counter() - start
    return wall, resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime - before


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--main", type=Path, default=Path("/work/main"))
    parser.add_argument("--skip-quality", action="store_true")
    args = parser.parse_args()
    codes = {"this": ROOT, "main": args.main}
    for root in codes.values():
        _check_imports(root)
    times: dict[tuple[str, str], list[tuple[float, float]]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.repeats):
            for shape in ANY_HEXAPODS:
                for label, root in codes.items():
                    out = Path(tmp) / label
                    out.mkdir(exist_ok=True)
                    times.setdefault((shape, label), []).append(_timed_plan(root, shape, out))
    print(f"plan --method sqp (N = 18), median of {args.repeats}: wall s (CPU user s)")
    print("| shape | this | main | main / this |")
    print("|---|---|---|---|")
    for shape in ANY_HEXAPODS:
        this = [statistics.median(v) for v in zip(*times[(shape, "this")], strict=True)]
        base = [statistics.median(v) for v in zip(*times[(shape, "main")], strict=True)]
        print(f"| {shape} | {this[0]:.1f} s ({this[1]:.1f} s) | {base[0]:.1f} s "
              f"({base[1]:.1f} s) | {base[0] / this[0]:.2f}x |")
    if args.skip_quality:
        return
    print("\ncontinuous_detmax log det (N = 18, D, 40 starts), seeds 0-4")
    code = QUALITY_CODE.format(tests=str(ROOT / "tests"), names=list(QUALITY_PLATFORMS))
    results = {}
    for label, root in codes.items():
        with tempfile.TemporaryDirectory() as empty:  # ``-c`` puts the cwd on sys.path
            done = subprocess.run([sys.executable, "-c", code], env=_environment(root),
                                  check=True, capture_output=True, text=True, cwd=empty)
        results[label] = json.loads(done.stdout.strip().splitlines()[-1])
    print("| platform | this: seeds 0-4 | main: seeds 0-4 | worst this - main (per seed) "
          "| mean this - main |")
    print("|---|---|---|---|---|")
    for name in QUALITY_PLATFORMS:
        this, base = results["this"][name], results["main"][name]
        differences = [a - b for a, b in zip(this, base, strict=True)]
        print(f"| {name} | {' '.join(f'{v:.2f}' for v in this)} | "
              f"{' '.join(f'{v:.2f}' for v in base)} | {min(differences):+.2f} | "
              f"{statistics.mean(differences):+.2f} |")


if __name__ == "__main__":
    main()
