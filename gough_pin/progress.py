"""Progress of long work (sampling, compare, SQP, Monte Carlo, large CSV files).

On a terminal: a tqdm bar on stderr.  Otherwise (a log file, CI, a pipe): one plain line on
stderr every :data:`PERIOD_S` seconds, ``description: k/total (elapsed s)``, so a long run is
never silent; work shorter than that prints nothing.  ``enabled=False`` silences both.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterable, Iterator
from typing import TypeVar

from tqdm.auto import tqdm

T = TypeVar("T")
#: Seconds between two progress lines when stderr is not a terminal.
PERIOD_S = 5.0


class LineProgress:
    """A tqdm-like counter that prints a line every :data:`PERIOD_S` seconds."""

    def __init__(self, total: int | None, description: str, unit: str = "it") -> None:
        self.total, self.description, self.unit = total, description, unit
        self.n = 0
        self._start = self._last = time.monotonic()

    def update(self, count: int = 1) -> None:
        self.n += count
        now = time.monotonic()
        if now - self._last >= PERIOD_S:
            self._last = now
            of = f"/{self.total}" if self.total is not None else ""
            print(f"{self.description}: {self.n}{of} {self.unit} ({now - self._start:.0f} s)",
                  file=sys.stderr, flush=True)

    def __enter__(self) -> LineProgress:
        return self

    def __exit__(self, *exc: object) -> None:
        return None


def progress_bar(total: int | None, description: str, unit: str = "it",
                 enabled: bool | None = True) -> tqdm | LineProgress:
    """A manual counter (``with`` it, ``update(k)``, ``.n``): tqdm on a terminal, lines
    otherwise; silent (a disabled tqdm) when ``enabled`` is False."""
    if enabled is False:
        return tqdm(total=total, disable=True)
    if sys.stderr.isatty():
        return tqdm(total=total, desc=description, unit=unit, leave=False)
    return LineProgress(total, description, unit)


def progress(items: Iterable[T], description: str, total: int | None = None,
             enabled: bool | None = None) -> Iterator[T]:
    """Iterate ``items`` with a :func:`progress_bar`."""
    bar = progress_bar(total, description, enabled=enabled)
    with bar:
        for item in items:
            yield item
            bar.update(1)


def progress_lines(description: str) -> Callable[[int], None]:
    """``report(count)``: a progress line at most every :data:`PERIOD_S` s (any output)."""
    bar = LineProgress(None, description, "rows")

    def report(count: int) -> None:
        bar.update(count - bar.n)

    return report
