"""Import of a foreign hexapod URDF (the CAD-style test model: 36 moving + 6 fixed joints).

Run: python benchmarks/bench_import.py

Medians of 7: the whole import (parse, closed-chain assembly, topology, identification) as a
ratio to Pinocchio parsing the same URDF alone (``buildModelFromUrdf``), and to loading the
bundled platform in gough_pin's own convention, both measured in the same run.
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "tests"))
import pinocchio as pin  # noqa: E402
from _timing import median_seconds  # noqa: E402
from foreign_models import FOREIGN_DIR  # noqa: E402

import gough_pin  # noqa: E402
from gough_pin.kinematics.model_import import import_urdf  # noqa: E402


def main() -> None:
    urdf = FOREIGN_DIR / "cad_export" / "hexapod.urdf"
    text = urdf.read_text()
    joints = text.count("<joint ")
    warnings.simplefilter("ignore")
    t_parse = median_seconds(lambda: pin.buildModelFromUrdf(str(urdf)), 7)
    t_import = median_seconds(lambda: import_urdf(urdf), 7)
    t_load = median_seconds(lambda: gough_pin.load_platform(urdf), 7)
    t_own = median_seconds(lambda: gough_pin.load_platform(), 7)
    print(f"URDF joints: {joints} ({pin.buildModelFromUrdf(str(urdf)).njoints - 1} moving)")
    print(f"pinocchio parse:         {t_parse * 1e3:8.2f} ms (baseline)")
    print(f"import_urdf:             {t_import * 1e3:8.2f} ms  {t_import / t_parse:6.1f}x parse")
    print(f"load_platform:           {t_load * 1e3:8.2f} ms  {t_load / t_own:6.1f}x loading the "
          f"bundled URDF ({t_own * 1e3:.2f} ms; import + our model + home check)")


if __name__ == "__main__":
    main()
