"""Progress bars for long studies: tqdm on a terminal, silent otherwise."""

from __future__ import annotations

import sys
from collections.abc import Iterable, Iterator
from typing import TypeVar

from tqdm.auto import tqdm

T = TypeVar("T")


def progress(items: Iterable[T], description: str, total: int | None = None,
             enabled: bool | None = None) -> Iterator[T]:
    """Wrap ``items`` in a tqdm bar on stderr when it is a terminal (or ``enabled=True``)."""
    show = sys.stderr.isatty() if enabled is None else enabled
    return iter(tqdm(items, desc=description, total=total, disable=not show, leave=False))


def progress_bar(total: int, description: str, unit: str = "it", enabled: bool = True) -> tqdm:
    """A manual tqdm bar (``with`` it, ``update(k)``), shown on a terminal when ``enabled``."""
    return tqdm(total=total, desc=description, unit=unit, leave=False,
                disable=not (enabled and sys.stderr.isatty()))
