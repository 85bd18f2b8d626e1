"""The ``gough-pin`` console entry point: Ctrl-C at any moment is one line and exit 130.

The command line needs Pinocchio, numpy and scipy, whose imports take most of a second.  A
Ctrl-C in that window used to print a ``KeyboardInterrupt`` traceback (or, swallowed by a
library's import, let the command run on and write its output).  This module imports nothing
heavy: it installs a SIGINT handler that prints ``gough-pin: interrupted`` and exits 130 at
once (nothing has been written yet), loads the command line and builds its parser under it
(the parser imports every subcommand module, and through them scipy.optimize: a Ctrl-C inside a
compiled extension's initialisation surfaces as ``ImportError: initialization failed`` caused by
the ``KeyboardInterrupt``, so that window must be guarded too), then restores Python's own
handler, so that a Ctrl-C during the command raises ``KeyboardInterrupt`` and
:func:`gough_pin.cli.main` discards the staged outputs before exiting 130.
"""

from __future__ import annotations

import os
import signal
import sys
from collections.abc import Sequence

#: Exit status of a command stopped by Ctrl-C (128 + SIGINT), as shells report it.
INTERRUPTED_EXIT = 130


def _interrupted_during_start_up(signum: int, frame: object) -> None:
    os.write(sys.stderr.fileno(), b"gough-pin: interrupted\n")
    os._exit(INTERRUPTED_EXIT)


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``gough-pin`` (:func:`gough_pin.cli.main`) with the start-up imports guarded."""
    previous = signal.getsignal(signal.SIGINT)
    if previous is signal.default_int_handler:  # not when the shell made us ignore SIGINT
        signal.signal(signal.SIGINT, _interrupted_during_start_up)
    try:
        import gough_pin.kinematics.platform  # noqa: F401  (Pinocchio, numpy, yaml: the slow imports)
        from gough_pin import cli

        parser = cli.build_parser()
    finally:
        signal.signal(signal.SIGINT, previous)
    try:
        return cli.main(argv, parser=parser)
    except KeyboardInterrupt:  # before a subcommand runs (argument parsing, --help)
        print("gough-pin: interrupted", file=sys.stderr)
        return INTERRUPTED_EXIT
