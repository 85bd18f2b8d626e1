"""Timing helper for the hand-run benchmarks: the median of repeated runs."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable


def median_seconds(run: Callable[[], object], repeats: int = 5,
                   clock: Callable[[], float] = time.perf_counter) -> float:
    """Median time of ``repeats`` calls by ``clock`` (wall time by default; pass
    ``time.process_time`` for this process's CPU time, less disturbed by the other users
    of a shared machine)."""
    times = []
    for _ in range(repeats):
        start = clock()
        run()
        times.append(clock() - start)
    return statistics.median(times)
