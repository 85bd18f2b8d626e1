r"""What a request costs, estimated before the work starts, and the limits it must fit in.

Every command with a requested size (``plan -n``, ``simulate --trials``, ``compare -n
--trials``, ``accuracy --counts``, ``calibrate`` of an N-row file) calls :func:`check_fits`
first, so a request that cannot fit is refused in well under a second with one line that says
the limit and the largest size that fits, instead of running for minutes and then failing.

Two limits:

* **Memory**: the peak memory of the work is linear in its size,
  :math:`\text{bytes} \approx b_0 + b_1\,\text{size}`.  The per-unit bytes :math:`b_1` are
  those of the arrays the work allocates (counted in :func:`monte_carlo_bytes` and the others;
  checked against ``tracemalloc`` peaks and the child's peak RSS by
  ``tests/test_faults_limits.py``, which keeps them upper bounds within a factor 3).  The
  budget is :data:`MEMORY_FRACTION` of ``MemAvailable`` in ``/proc/meminfo`` (the memory the
  kernel can hand out without swapping), or ``$GOUGH_PIN_MEMORY_LIMIT`` bytes when set (a
  shared machine, a container; suffixes k, M, G accepted).  Without ``/proc/meminfo`` (not
  Linux) only the work caps apply.
* **Work**: documented caps on sizes past which the answer does not improve while the run
  time grows linearly (:data:`MAX_TRIALS`, :data:`MAX_PLAN_POSES`,
  :data:`MAX_CALIBRATION_ROWS`, :data:`MAX_DEVICE_CALIBRATION_ROWS`); the figures are
  measured on the bundled platform (README, Limits).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from gough_pin.errors import ResourceLimitError

#: Share of MemAvailable one command may plan to use (other processes, the OS cache, numpy's
#: temporaries beyond the estimate).
MEMORY_FRACTION = 0.5
#: Environment variable that sets the memory budget in bytes (overrides MemAvailable).
MEMORY_LIMIT_ENV = "GOUGH_PIN_MEMORY_LIMIT"
#: Monte Carlo trials per study: the standard error of a mean over T trials falls as
#: 1/sqrt(T), 0.3 % at 10^5; more only costs time (about 0.5 ms a trial at 18 poses).
MAX_TRIALS = 100_000
#: Poses in one plan (about 0.25 ms and 11 kB a pose): far beyond any measurement campaign.
MAX_PLAN_POSES = 100_000
#: Rows (poses) of one calibration file: about 0.2 ms and 5 kB a row, and the outlier loop
#: refits up to 10 % of them; 10^5 rows is hours of measurements at 10 Hz.
MAX_CALIBRATION_ROWS = 100_000

#: Poses of one forward-method (device) calibration: the fit through the closed chain costs
#: about 30 ms a pose (1000 poses: 34 s on a loaded 2-core machine), 10^4 poses 5 minutes.
MAX_DEVICE_CALIBRATION_ROWS = 10_000
#: Forward-method calibration time a pose [s].
DEVICE_SECONDS_PER_ROW = 3e-2
#: Calibration time a row [s]: 10^5 rows took 107 s on a loaded 2-core machine.
CALIBRATION_SECONDS_PER_ROW = 1.1e-3
#: From this many rows ``calibrate`` first says how long the fit will take (about 10 s).
LONG_CALIBRATION_ROWS = 10_000

#: Fixed memory of a command beyond its size-dependent arrays [bytes]: the interpreter with
#: numpy, scipy, Pinocchio and cvxpy loaded (about 200 MB of RSS), the model, the candidate
#: set and temporaries of fixed size.
BASE_BYTES = 256 * 2**20
#: Identification batches of the Monte Carlo (:func:`gough_pin.calibration.monte_carlo.
#: monte_carlo` ``chunk``).
MONTE_CARLO_CHUNK = 250
_FLOAT = 8


def monte_carlo_bytes(trials: int, n_poses: int) -> int:
    r"""Peak bytes of a Monte Carlo study (:func:`~gough_pin.calibration.monte_carlo.
    monte_carlo`) of ``trials`` robots at ``n_poses`` poses.

    Kept for every trial: true parameters, estimates, errors before and after (4 x 42 floats)
    and the simulated poses, measured poses, readings (3 x 6 floats a pose).  Peak on top, in
    :func:`~gough_pin.kinematics.closed_form.forward_kinematics_many` for all trials at once, per
    pose: rotations and Euler-rate matrices (2 x 9), the six rotated anchors, legs, unit vectors and
    the cross products (4 x 18), the 6 x 6 Jacobian, its concatenation and LU copy (3 x 36),
    readings, errors, steps and the noise samples (about 6 x 6): about 240 floats; and one
    identification chunk of :data:`MONTE_CARLO_CHUNK` trials (the 6 x 42 whitened Jacobian
    and its temporaries, about 4 x 252 floats a pose)."""
    per_trial = 4 * 42 + n_poses * (3 * 6 + 240)
    chunk = min(trials, MONTE_CARLO_CHUNK) * n_poses * 4 * 252
    return BASE_BYTES + _FLOAT * (trials * per_trial + chunk)


def calibration_bytes(rows: int) -> int:
    r"""Peak bytes of an inverse-method calibration (:func:`~gough_pin.calibration.validation.
    validated_identify`) of ``rows`` poses: per row, the pose's 6 x 42 Jacobian rows, whitened
    and its 6 x 6 covariance, precision and whitening (about 2 x 252 + 4 x 36 floats), the
    normalized residuals and masks, and the group validation's linearization (another 6 x 42
    Jacobian, the 6 x 6 leverage, Q_gg and its eigenvectors of every pose): measured 6.9 kB a
    row (tracemalloc, 1000 to 4000 rows), counted as 1100 floats (8.8 kB)."""
    return BASE_BYTES + _FLOAT * 1100 * rows


def device_calibration_bytes(rows: int, rows_per_pose: int, unknowns: int) -> int:
    r"""Peak bytes of a forward-method calibration (:func:`~gough_pin.calibration.
    forward_identification.forward_identify`) of ``rows`` poses: the whitened Jacobian
    :math:`(m\,\text{rows}, p)` and its gauge-reduced copy, each held twice across a step
    (current and trial), and the chain's per-pose solves: about
    :math:`6\,m\,p` floats a pose (25 kB for three targets, :math:`m = 9`, :math:`p = 57`;
    17 kB measured with tracemalloc)."""
    return BASE_BYTES + _FLOAT * 6 * rows_per_pose * unknowns * rows


def plan_bytes(n_poses: int) -> int:
    """Peak bytes of a plan of ``n_poses`` poses beyond the candidate set: the DETMAX and
    certificate rows (6 x 7 per leg block), the identifiability and feasibility of the chosen
    poses (Pinocchio data included), and the plan's block factors (6 x 42 a pose, in the one
    information representation of :mod:`gough_pin.design.information`): 24 kB a pose
    measured as the child's peak RSS (tests/test_faults_limits.py), counted as 4000 floats
    (32 kB)."""
    return BASE_BYTES + _FLOAT * 4000 * n_poses


def available_bytes() -> int | None:
    """``MemAvailable`` of ``/proc/meminfo`` in bytes, or ``None`` when there is none."""
    try:
        text = Path("/proc/meminfo").read_text()
    except OSError:
        return None
    for line in text.splitlines():
        if line.startswith("MemAvailable:"):
            fields = line.split()
            return int(fields[1]) * 1024
    return None


def _parse_bytes(text: str) -> int:
    units = {"k": 2**10, "m": 2**20, "g": 2**30, "t": 2**40}
    value = text.strip().lower().removesuffix("b")
    scale = units.get(value[-1:], 1)
    if value[-1:] in units:
        value = value[:-1]
    try:
        number = float(value) * scale
    except ValueError:
        number = -1.0
    if not number > 0 or number != number:
        raise ResourceLimitError(f"${MEMORY_LIMIT_ENV} must be a number of bytes (k, M, G "
                                 f"suffixes accepted), got {text!r}")
    return int(number)


@dataclass(frozen=True)
class MemoryBudget:
    """The memory a command may use [bytes] and where that figure comes from."""

    bytes: int | None
    source: str


def memory_budget() -> MemoryBudget:
    """``$GOUGH_PIN_MEMORY_LIMIT``, else :data:`MEMORY_FRACTION` of MemAvailable."""
    override = os.environ.get(MEMORY_LIMIT_ENV)
    if override:
        return MemoryBudget(_parse_bytes(override), f"${MEMORY_LIMIT_ENV}")
    available = available_bytes()
    if available is None:
        return MemoryBudget(None, "no /proc/meminfo")
    return MemoryBudget(int(MEMORY_FRACTION * available),
                        f"{MEMORY_FRACTION:.0%} of the {format_bytes(available)} available; "
                        f"${MEMORY_LIMIT_ENV} sets it")


def format_bytes(count: float) -> str:
    """``1.5 GB``-style (powers of 1024)."""
    for unit in ("B", "kB", "MB", "GB", "TB", "PB"):
        if abs(count) < 1024 or unit == "PB":
            return f"{count:.3g} {unit}" if unit != "B" else f"{int(count)} B"
        count /= 1024
    return f"{count:.3g} PB"  # pragma: no cover


def check_fits(request: str, size: int, unit: str, bytes_for: object,
               cap: int | None = None) -> None:
    """Refuse ``size`` units of work (``request`` says which option, e.g. ``"--trials
    1000000"``) above the work ``cap`` or whose memory ``bytes_for(size)`` exceeds the
    budget; the message gives the limit and the largest size that fits.

    ``bytes_for`` is increasing in the size (linear), so the largest size that fits is found
    by bisection on it."""
    if cap is not None and size > cap:
        raise ResourceLimitError(f"{request}: at most {cap:,} {unit} (a documented work limit: "
                                 f"README, Limits); ask for fewer")
    budget = memory_budget()
    if budget.bytes is None:
        return
    need = bytes_for(size)  # type: ignore[operator]
    if need <= budget.bytes:
        return
    low, high = 0, size  # bytes_for(low) fits or low = 0; bytes_for(high) does not
    while high - low > 1:
        middle = (low + high) // 2
        if bytes_for(middle) <= budget.bytes:  # type: ignore[operator]
            low = middle
        else:
            high = middle
    fits = f"at most {low:,} {unit} fit" if low > 0 else "nothing of this kind fits"
    raise ResourceLimitError(f"{request}: needs about {format_bytes(need)} of memory, over "
                             f"the limit of {format_bytes(budget.bytes)} ({budget.source}); "
                             f"{fits}")


def count_data_rows(path: str | os.PathLike[str]) -> int:
    """Lines of a CSV file after its header, counted in 1 MB binary blocks (no parsing): an
    upper bound on its data rows, cheap enough to run before reading it (about 0.1 s for
    100 MB).  0 when the file cannot be opened (the reader reports that)."""
    if not Path(path).is_file():  # a FIFO, a device: the reader deals with it
        return 0
    try:
        with open(path, "rb") as stream:
            lines, last = 0, b"\n"
            while block := stream.read(2**20):
                lines += block.count(b"\n")
                last = block[-1:]
    except OSError:
        return 0
    if last != b"\n":
        lines += 1
    return max(lines - 1, 0)
