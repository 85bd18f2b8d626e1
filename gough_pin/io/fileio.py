"""Safe output files: atomic, through links, mode-preserving, and all-or-nothing in groups.

* A regular file is written to a temporary file beside it and renamed onto it
  (``os.replace``, atomic on POSIX): a reader sees the old file or the complete new one, and a
  failure leaves the old one untouched.
* The target is resolved through symbolic links first, so a link stays a link and its target
  is replaced; an existing file keeps its permission bits (a 600 file stays 600).
* An existing non-regular target (``/dev/null``, a FIFO, a socket) is never replaced by a
  regular file: the content is written into it directly, when everything else has succeeded.
* A directory as target, or a loop of symbolic links, is an
  :class:`~gough_pin.errors.OutputError` (a loop is never replaced by a regular file).
* An existing file keeps its owner and group (when the process may set them, e.g. as root)
  and its extended attributes (``user.*``, ACLs) besides its permission bits.
* The temporary name is short (``.gp-XXXXXXXX.tmp``), so any name the file system allows
  (255 bytes on most) can be written.
* Side files of a special output (``calibrate --out /dev/null``: the .closures.yaml, .yaml and
  .report.json) go into that same device or FIFO (:func:`side_output`), never beside it.
* Inside ``with output_group():`` every write is staged, and the group is committed (all
  renames) only when the block ends without an exception; otherwise every staged file is
  removed and no output of the command exists.  Commands that write several files
  (``calibrate``: URDF, side file, YAML, report) use one group.
* A group is published as a set: its renames run while holding an exclusive ``flock`` on
  every target directory (sorted, so two groups cannot deadlock), so two commands writing
  the same outputs at once leave one command's complete set, never a mix.  Writes into
  special files come first, outside the lock; an interruption there (Ctrl-C on a FIFO that
  has no reader) removes every temporary file.

Errors name the user's path, never the temporary file.
"""

from __future__ import annotations

import contextlib
import contextvars
import errno
import fcntl
import json
import os
import re
import shutil
import stat
import sys
import tempfile
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gough_pin.errors import OutputError


@dataclass
class _Staged:
    temporary: Path
    target: Path  # resolved through links
    user_path: Path
    special: bool  # an existing non-regular file: write into it, do not rename


@dataclass
class OutputGroup:
    """Files staged by the writes inside :func:`output_group`, committed together."""

    staged: list[_Staged] = field(default_factory=list)

    def commit(self) -> None:
        """Write the special targets (each opened once), then rename the regular ones into
        place under the directory locks; on any failure or interruption discard them all."""
        item = None
        try:
            specials: dict[str, list[_Staged]] = {}
            for item in self.staged:
                if item.special:
                    specials.setdefault(str(item.target), []).append(item)
            for items in specials.values():
                item = items[0]
                descriptor = descriptor_of(item.target)
                if descriptor is not None:  # write where the descriptor is (>> appends)
                    with contextlib.suppress(Exception):
                        sys.stdout.flush()
                        sys.stderr.flush()
                    sink_file = os.fdopen(os.dup(descriptor), "wb")
                else:
                    sink_file = item.target.open("wb")
                with sink_file as sink:
                    for item in items:
                        with item.temporary.open("rb") as source:
                            shutil.copyfileobj(source, sink)
            regular = [entry for entry in self.staged if not entry.special]
            with _locked_directories(entry.target.parent for entry in regular):
                for item in regular:
                    os.replace(item.temporary, item.target)
        except OSError as exc:
            self.discard()
            where = item.user_path if item is not None else "the outputs"
            raise OutputError(f"cannot write {where}: {exc.strerror or exc}") from None
        except BaseException:
            self.discard()
            raise
        self.discard()  # the special targets' temporary copies

    def discard(self) -> None:
        for item in self.staged:
            with contextlib.suppress(OSError):
                item.temporary.unlink()
        self.staged.clear()


#: Name of the lock file used where a directory itself cannot be locked (e.g. over NFS).
LOCK_FILE_NAME = ".gough-pin.lock"


@contextlib.contextmanager
def _locked_directories(directories: Iterable[Path]) -> Iterator[None]:
    """Hold an exclusive ``flock`` on each directory (sorted: no deadlock between groups).

    The directory itself is locked (nothing is left behind); where that is refused, a
    :data:`LOCK_FILE_NAME` file inside it is; where neither can be locked the renames still
    run (each one stays atomic)."""
    with contextlib.ExitStack() as stack:
        for directory in sorted({str(d) for d in directories}):
            for opener in (lambda d: os.open(d, os.O_RDONLY | os.O_DIRECTORY),
                           lambda d: os.open(os.path.join(d, LOCK_FILE_NAME),
                                             os.O_RDWR | os.O_CREAT, 0o666)):
                try:
                    fd = opener(directory)
                except OSError:
                    continue
                stack.callback(os.close, fd)
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX)
                    break
                except OSError:
                    continue
        yield


_ACTIVE: contextvars.ContextVar[OutputGroup | None] = contextvars.ContextVar(
    "gough_pin_output_group", default=None)


@contextlib.contextmanager
def output_group() -> Iterator[OutputGroup]:
    """Stage every output written inside the block; commit all at its end, or none."""
    group = OutputGroup()
    token = _ACTIVE.set(group)
    try:
        yield group
    except BaseException:
        group.discard()
        raise
    finally:
        _ACTIVE.reset(token)
    group.commit()


def _output_stat(path: str | os.PathLike[str]) -> os.stat_result | None:
    """``os.stat`` of an output path through its links; ``None`` when it does not exist yet.
    A loop of symbolic links raises :class:`OutputError`."""
    try:
        return os.stat(path)
    except (FileNotFoundError, NotADirectoryError):
        return None
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise OutputError(f"{path} is a loop of symbolic links (or a chain too long to "
                              "follow): fix the links or give another name") from None
        raise OutputError(f"cannot write {path}: {exc.strerror or exc}") from None


_DESCRIPTOR_PATH = re.compile(r"/(?:proc/(?:self|thread-self|(\d+))|dev)/fd/(\d+)")


def descriptor_of(path: str | os.PathLike[str]) -> int | None:
    """The open file descriptor of this process that ``path`` names (``/dev/stdout`` ->
    ``/proc/self/fd/1`` -> 1, ``/dev/fd/3``), following symbolic links; ``None`` for any
    other path."""
    current = os.path.abspath(path)
    for _ in range(40):
        match = _DESCRIPTOR_PATH.fullmatch(current)
        if match and match.group(1) in (None, str(os.getpid())):
            return int(match.group(2))
        if not os.path.islink(current):
            return None
        current = os.path.normpath(os.path.join(os.path.dirname(current),
                                                os.readlink(current)))
    return None


def is_special(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is written into, never replaced: an open file descriptor of this
    process (``/dev/stdout``, even redirected into a file: ``>> log`` appends to it), or an
    existing non-regular file that is not a directory (``/dev/null``, a FIFO)."""
    if descriptor_of(path) is not None:
        return True
    status = _output_stat(path)
    return status is not None and not stat.S_ISREG(status.st_mode) \
        and not stat.S_ISDIR(status.st_mode)


def side_output(main_path: str | os.PathLike[str], side_path: str | os.PathLike[str]) -> Path:
    """Where a side file derived from the output ``main_path`` goes: ``side_path``, or
    ``main_path`` itself when that is special (:func:`is_special`): all of a command's files
    then go into the device or FIFO one after another (``--out /dev/null`` discards them
    all) instead of landing beside it (``/dev/null`` -> ``/dev/null.closures.yaml``)."""
    return Path(main_path) if is_special(main_path) else Path(side_path)


def resolve_output(path: str | os.PathLike[str]) -> tuple[Path, bool]:
    """``(target, special)``: the path through links, and whether it is an existing
    non-regular file (device, FIFO; then the target is ``path`` itself, opened through its
    links, so ``/dev/stdout`` works).  A directory or a link loop raises
    :class:`OutputError`."""
    user = Path(path)
    status = _output_stat(user)
    if str(path).endswith(os.sep) or (status is not None and stat.S_ISDIR(status.st_mode)):
        raise OutputError(f"{path} is a directory: give a file name")
    if descriptor_of(user) is not None or (status is not None
                                            and not stat.S_ISREG(status.st_mode)):
        return user, True
    target = Path(os.path.realpath(user))
    if target.is_dir():
        raise OutputError(f"{path} is a directory: give a file name")
    return target, False


def _copy_metadata(existing: Path, temporary: str) -> None:
    """Give ``temporary`` the owner, group, extended attributes and permission bits of the
    ``existing`` file it replaces, as far as this process may set them."""
    status = existing.stat()
    try:
        os.chown(temporary, status.st_uid, status.st_gid)
    except OSError:
        with contextlib.suppress(OSError):
            os.chown(temporary, -1, status.st_gid)  # a group the user belongs to
    with contextlib.suppress(OSError):  # file systems without extended attributes
        for name in os.listxattr(existing):
            with contextlib.suppress(OSError):
                os.setxattr(temporary, name, os.getxattr(existing, name))
    os.chmod(temporary, stat.S_IMODE(status.st_mode))


def _stage(path: str | os.PathLike[str]) -> _Staged:
    target, special = resolve_output(path)
    directory = Path(tempfile.gettempdir()) if special else target.parent
    try:
        directory.mkdir(parents=True, exist_ok=True)
        # a short name: target.name may already be as long as the file system allows
        fd, name = tempfile.mkstemp(prefix=".gp-", suffix=".tmp", dir=directory)
    except OSError as exc:
        raise OutputError(f"cannot write {path}: {exc.strerror or exc}") from None
    os.close(fd)
    try:  # a name the file system refuses (too long) fails here: remove the temporary
        if not special and target.exists():
            _copy_metadata(target, name)
        elif not special:
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(name, 0o666 & ~umask)  # mkstemp makes 0600; new outputs get normal modes
    except OSError as exc:
        with contextlib.suppress(OSError):
            os.unlink(name)
        raise OutputError(f"cannot write {path}: {exc.strerror or exc}") from None
    return _Staged(Path(name), target, Path(path), special)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path to write ``path``'s content into (module docstring for what
    happens next); inside :func:`output_group` the file is only staged."""
    item = _stage(path)
    group = _ACTIVE.get()
    try:
        yield item.temporary
    except OSError as exc:
        with contextlib.suppress(OSError):
            item.temporary.unlink()
        raise OutputError(f"cannot write {path}: {exc.strerror or exc}") from None
    except BaseException:
        with contextlib.suppress(OSError):
            item.temporary.unlink()
        raise
    if group is not None:
        group.staged.append(item)
    else:
        single = OutputGroup([item])
        single.commit()


def write_text_atomic(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` to ``path`` safely (module docstring)."""
    with atomic_path(path) as tmp:
        with tmp.open("w", encoding="utf-8") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
    return Path(path)


def write_json_atomic(path: str | os.PathLike[str], payload: Any) -> Path:
    """Serialize ``payload`` as indented JSON and write it safely."""
    return write_text_atomic(path, json.dumps(payload, indent=2, sort_keys=False) + "\n")


def same_file(first: str | os.PathLike[str], second: str | os.PathLike[str]) -> bool:
    """True when two paths name one file (through links; also for files not yet written)."""
    a, b = Path(first), Path(second)
    if a.exists() and b.exists():
        return os.path.samefile(a, b)
    return os.path.realpath(a) == os.path.realpath(b)


def check_distinct(inputs: dict[str, Any], outputs: dict[str, Any]) -> None:
    """Raise :class:`OutputError` when an output is an input or another output of the same
    command (``simulate --plan p.json --out p.json`` would destroy the plan)."""
    named_inputs = [(k, v) for k, v in inputs.items() if v is not None]
    named_outputs = [(k, v) for k, v in outputs.items() if v is not None]
    for out_name, out_path in named_outputs:
        if is_special(out_path):
            continue  # /dev/null, /dev/stdout and FIFOs may take several outputs
        for in_name, in_path in named_inputs:
            if same_file(out_path, in_path):
                raise OutputError(f"{out_name} {out_path} is the same file as {in_name} "
                                  f"{in_path}: it would be overwritten; choose another name")
    for k, (name_a, path_a) in enumerate(named_outputs):
        for name_b, path_b in named_outputs[k + 1:]:
            if not is_special(path_a) and same_file(path_a, path_b):
                raise OutputError(f"{name_a} and {name_b} are the same file {path_a}: choose "
                                  "different names")


def require_suffix(path: str | os.PathLike[str] | None, suffixes: tuple[str, ...],
                   option: str) -> None:
    """Raise :class:`OutputError` unless ``path`` ends in one of ``suffixes`` (or is an
    existing non-regular file such as ``/dev/null``)."""
    if path is None:
        return
    if is_special(path):  # also refuses a loop of symbolic links, before any work
        return
    if str(path).endswith(os.sep) or Path(path).is_dir():
        raise OutputError(f"{option} {path} is a directory: give a file name")
    if Path(path).suffix.lower() not in suffixes:
        raise OutputError(f"{option} {path}: the file name must end in "
                          f"{' or '.join(suffixes)}")


#: Most nodes that YAML aliases (``*name``) may add to a document when expanded.  Our files
#: need a few hundred at most; a ~500-byte "billion laughs" of nested aliases expands to 10^9
#: and costs gigabytes as soon as anything (an error message, numpy) walks it.
MAX_ALIAS_EXPANSION = 10_000
#: Largest YAML text read (characters): a geometry, closures, targets or device file is a few
#: kilobytes; parsing a megabyte already takes seconds.
MAX_YAML_CHARS = 1 << 20


class YamlRefusedError(ValueError):
    """A YAML text refused before it is built: too large, an alias bomb, a recursive alias."""


def _expanded_size(root: Any) -> tuple[int, int]:
    """``(nodes, expanded)`` of a composed YAML node graph: distinct nodes, and nodes once
    every alias is replaced by a copy of its target (memoised, so the walk costs the distinct
    nodes only).  A node that contains itself is a :class:`YamlRefusedError`."""
    sizes: dict[int, int] = {}
    on_path: set[int] = set()
    stack: list[tuple[Any, bool]] = [(root, False)]
    while stack:
        node, children_done = stack.pop()
        key = id(node)
        if children_done:
            on_path.discard(key)
            children = _children(node)
            sizes[key] = 1 + sum(sizes[id(child)] for child in children)
            continue
        if key in sizes:
            continue
        if key in on_path:
            raise YamlRefusedError("an alias refers to a node that contains it (a "
                                   "recursive structure): refused")
        on_path.add(key)
        stack.append((node, True))
        for child in _children(node):
            if id(child) in on_path:
                raise YamlRefusedError("an alias refers to a node that contains it (a "
                                       "recursive structure): refused")
            if id(child) not in sizes:
                stack.append((child, False))
    return len(sizes), sizes[id(root)]


def _children(node: Any) -> list[Any]:
    import yaml

    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    if isinstance(node, yaml.MappingNode):
        return [item for pair in node.value for item in pair]
    return []


def load_yaml_text(text: str) -> Any:
    """``yaml.safe_load(text)`` (libyaml's parser when present), except that aliases adding
    more than :data:`MAX_ALIAS_EXPANSION` nodes (an alias bomb), a recursive alias or a text
    over :data:`MAX_YAML_CHARS` raise :class:`YamlRefusedError` after composing the node
    graph, before anything is built from it; invalid YAML raises :class:`yaml.YAMLError`.
    The one YAML loader of gough_pin."""
    import yaml

    if len(text) > MAX_YAML_CHARS:
        raise YamlRefusedError(f"it holds more than {MAX_YAML_CHARS} characters, far more "
                               "than any gough_pin YAML file: refused")
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        distinct, expanded = _expanded_size(node)
        if expanded - distinct > MAX_ALIAS_EXPANSION:
            raise YamlRefusedError(f"its aliases (*name) expand to more than "
                                   f"{MAX_ALIAS_EXPANSION} extra nodes (an alias bomb?): "
                                   "refused")
        return loader.construct_document(node)
    finally:
        loader.dispose()


def yaml_problem(exc: Exception) -> str:
    """A YAML error on one line: what is wrong and where (line, column), without the excerpt
    PyYAML quotes over several lines."""
    import yaml

    if isinstance(exc, yaml.MarkedYAMLError):
        mark = exc.problem_mark or exc.context_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        what = " ".join(str(part) for part in (exc.context, exc.problem) if part)
        return (" ".join(what.split()) or "invalid YAML")[:200] + where
    return " ".join(str(exc).split())[:200]


def read_text_file(path: str | os.PathLike[str], where: str, kind: str,
                   error: type[Exception], limit: int | None = None,
                   encoding: str = "utf-8") -> str:
    """The text of an input file (at most ``limit`` characters), or ``error`` with a message
    that starts with ``where`` (e.g. "calibration report r.json") and says what is wrong: it
    does not exist, is a directory, or is not a ``kind`` (e.g. "UTF-8 JSON") text file.  The one
    reader of our YAML, JSON and XML inputs."""
    try:
        with Path(path).open(encoding=encoding) as handle:
            return handle.read(-1 if limit is None else limit)
    except FileNotFoundError:
        raise error(f"{where} does not exist") from None
    except IsADirectoryError:
        raise error(f"{where} is a directory") from None
    except UnicodeDecodeError:
        raise error(f"{where} is not a text ({kind}) file") from None


def read_yaml(path: str | os.PathLike[str], what: str, error: type[Exception]) -> Any:
    """The YAML document of the ``what`` file at ``path``; a missing file, a directory, a
    binary file, invalid YAML or an alias bomb (:func:`load_yaml_text`) raise ``error`` with
    a one-line message naming the file."""
    import yaml

    where = f"{what} file {path}"
    text = read_text_file(path, where, "UTF-8 YAML", error, limit=MAX_YAML_CHARS + 1)
    try:
        return load_yaml_text(text)
    except yaml.YAMLError as exc:
        raise error(f"{where} is not valid YAML: {yaml_problem(exc)}") from None
    except YamlRefusedError as exc:
        raise error(f"{where}: {exc}") from None
