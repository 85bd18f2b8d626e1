"""Messages of the native (C++) libraries behind Pinocchio, on one line.

urdfdom (the URDF parser) and assimp (the mesh loader behind ``buildGeomFromUrdf``) print
their diagnostics straight onto file descriptor 2, over several lines::

    Error:   Failed to build tree: Joint [j1] is missing a parent and/or child link ...
             at line 262 in /project/urdfdom/urdf_parser/src/model.cpp

and Pinocchio then raises a vaguer exception ("does not contain a valid URDF model").
:func:`native_call` captures that output during the call and folds it into the exception (or,
when the call succeeds, reprints it as one ``warning:`` line per message), so that the command
line's error stays one line that says what is wrong.
"""

from __future__ import annotations

import contextlib
import os
import re
import sys
import tempfile
from collections.abc import Callable
from typing import TypeVar

T = TypeVar("T")

#: The source location urdfdom / console_bridge append to each message.
_SOURCE_LOCATION = re.compile(r"\s*at line \d+ in \S+")
#: The source location coal (hpp-fcl) puts before its mesh loader's message.
_COAL_LOCATION = re.compile(r"From file:\s*\S+\s+in function:.*?at line:\s*\d+\s*"
                            r"message:\s*", re.DOTALL)
#: At most this many characters of native output go into one message.
MAX_NATIVE_TEXT = 500


def one_line(text: object) -> str:
    """``text`` with every run of whitespace (newlines included) made one space."""
    return " ".join(str(text).split())


def native_messages(text: str) -> list[str]:
    """The messages in a native library's stderr ``text``: a message starts on an
    unindented line, indented lines continue it; each is one line, source location dropped."""
    messages: list[str] = []
    for line in text.splitlines():
        if not line.strip():
            continue
        if line[:1].isspace() and messages:
            messages[-1] += " " + line
        else:
            messages.append(line)
    cleaned = (one_line(_SOURCE_LOCATION.sub("", message)) for message in messages)
    return [message[:MAX_NATIVE_TEXT] for message in cleaned if message]


def native_call(function: Callable[..., T], *args: object) -> T:
    """``function(*args)`` with file descriptor 2 captured (module docstring).  A
    ``RuntimeError`` / ``ValueError`` is raised again, same type, with the captured messages
    appended and on one line."""
    with contextlib.suppress(Exception):
        sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:  # no stderr to capture
        return function(*args)
    with tempfile.TemporaryFile() as capture:
        os.dup2(capture.fileno(), 2)
        try:
            result = function(*args)
        except (RuntimeError, ValueError) as exc:
            failure: BaseException | None = exc
        else:
            failure = None
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            capture.seek(0)
            said = native_messages(capture.read(64 * MAX_NATIVE_TEXT).decode("utf-8",
                                                                             "replace"))
    if failure is not None:
        details = "; ".join(said)
        message = one_line(_COAL_LOCATION.sub("", str(failure))) + (
            f" ({details})" if details else "")
        raise type(failure)(message) from None
    for message in said:
        print(f"warning: {message}", file=sys.stderr)
    return result
