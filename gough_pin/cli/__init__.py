"""The ``gough-pin`` command line: one module per subcommand (urdf, import, summary, plan,
simulate, calibrate, compare, accuracy, predict, command, report, datums, view), the options
they share in :mod:`gough_pin.cli.options`.

Every subcommand prints a one-line error and exits 2 on bad input (``--debug`` shows the
traceback); every output file is written atomically.  A subcommand module has
``add_parser(add)`` (its options, its handler) and ``cmd_<name>(args)``; :data:`SUBCOMMANDS`
lists them in help order."""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import sys
from collections.abc import Callable, Sequence

import gough_pin
from gough_pin.cli.options import (  # noqa: F401  (re-exported: the CLI's public helpers)
    DefaultsFormatter,
    announce_long_fit,
    check_plan_fits,
)
from gough_pin.errors import GoughPinError

#: The subcommand modules of :mod:`gough_pin.cli`, in the order ``--help`` lists them.
SUBCOMMANDS = ("urdf", "import_", "summary", "plan", "simulate", "calibrate", "compare",
               "accuracy", "predict", "command", "report", "datums", "view")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="gough-pin",
        description="Calibration and measurement-pose planning for Gough/Stewart platforms.",
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    parser.add_argument("--version", action="version", version=gough_pin.__version__)
    sub = parser.add_subparsers(dest="command", required=True)

    def add(name: str, handler: Callable[[argparse.Namespace], int], help_text: str
            ) -> argparse.ArgumentParser:
        command = sub.add_parser(name, help=help_text, description=help_text,
                                 formatter_class=DefaultsFormatter)
        command.set_defaults(handler=handler)
        return command

    from gough_pin.cli import command, datums, report
    from gough_pin.cli.options import integer, number

    registrars: dict[str, Callable[[Callable[..., argparse.ArgumentParser]], object]] = {
        "command": command.add_command_parser,
        "report": lambda add: report.add_report_parser(add, integer),
        "datums": lambda add: datums.add_datums_parser(add, number)}
    for name in SUBCOMMANDS:
        register = registrars.get(name) or importlib.import_module(
            f"gough_pin.cli.{name}").add_parser
        register(add)
    return parser


def interrupted(exc: BaseException) -> bool:
    """Whether ``exc`` is a Ctrl-C: a ``KeyboardInterrupt``, or the ``ImportError`` a compiled
    extension raises when the interrupt lands in its initialisation (``initialization
    failed``, caused by the ``KeyboardInterrupt``)."""
    while exc is not None:
        if isinstance(exc, KeyboardInterrupt):
            return True
        exc = exc.__cause__ or exc.__context__
    return False


def main(argv: Sequence[str] | None = None,
         parser: argparse.ArgumentParser | None = None) -> int:
    """Parse ``argv`` and run its subcommand; ``parser`` is :func:`build_parser`'s (built here
    when not given)."""
    parser = parser or build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args))
    except KeyboardInterrupt:  # outputs are staged: nothing half-written is left behind
        print(f"gough-pin {args.command}: interrupted", file=sys.stderr)
        return 130
    except ImportError as exc:  # a subcommand's lazy import of a compiled extension
        if not interrupted(exc):
            raise
        print(f"gough-pin {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `gough-pin summary | head -1`: the reader has gone
        with contextlib.suppress(OSError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except (GoughPinError, OSError) as exc:  # bad input, or a file that cannot be written
        if args.debug:
            raise
        from gough_pin.kinematics.native import one_line  # native library texts span lines

        print(f"gough-pin {args.command}: error: {one_line(exc)}", file=sys.stderr)
        return 2
    except UnicodeDecodeError as exc:
        if args.debug:
            raise
        print(f"gough-pin {args.command}: error: an input file is not text (UTF-8): {exc}",
              file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
