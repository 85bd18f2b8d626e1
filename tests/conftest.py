"""Shared fixtures: the default platform and seeded random feasible poses."""

from __future__ import annotations

import numpy as np
import pytest

import gough_pin
from gough_pin.kinematics.workspace_sampling import random_feasible_poses


@pytest.fixture(scope="session")
def platform() -> gough_pin.Platform:
    return gough_pin.load_platform()


@pytest.fixture(scope="session")
def feasible_poses(platform: gough_pin.Platform) -> np.ndarray:
    return random_feasible_poses(platform, 200, seed=7)


def _parent_pid(pid: int) -> int | None:
    """The parent of ``pid`` from /proc (``None`` when it has ended)."""
    from pathlib import Path

    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return int(stat.rsplit(")", 1)[1].split()[1])  # after "pid (comm) state"


def _descends_from_us(pid: int) -> bool:
    """Whether ``pid`` is this test process or one of its descendants."""
    import os

    me, seen = os.getpid(), set()
    while pid and pid not in seen:
        if pid == me:
            return True
        seen.add(pid)
        pid = _parent_pid(pid)
    return False


#: Servers once seen descending from this process: an orphan whose parent (a viewer a test
#: killed) is gone stays ours.
_OURS: set[int] = set()


def _meshcat_servers() -> set[int]:
    """PIDs of the running meshcat servers (meshcat's own or :mod:`gough_pin.viewer.meshcat_server`)
    that this test process started: its descendants, a gough_pin server whose ``--parent`` is
    one, or one seen as ours before its parent died. Other users' viewers on the same machine
    are not counted (nor stopped)."""
    from pathlib import Path

    pids = set()
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            command = (entry / "cmdline").read_bytes()
        except OSError:  # the process ended meanwhile
            continue
        if b"meshcat.servers.zmqserver" not in command and \
                b"gough_pin.viewer.meshcat_server" not in command:
            continue
        pid, words = int(entry.name), command.split(b"\0")
        parent = None
        if b"--parent" in words[:-1]:
            try:
                parent = int(words[words.index(b"--parent") + 1])
            except ValueError:
                parent = None
        if pid in _OURS or _descends_from_us(pid) or (parent and _descends_from_us(parent)):
            _OURS.add(pid)
            pids.add(pid)
    return pids


@pytest.fixture
def meshcat_servers():
    """A function returning the PIDs of the running meshcat servers."""
    return _meshcat_servers


@pytest.fixture(scope="session", autouse=True)
def no_meshcat_server_left_behind():
    """Every viewer a test (or notebook) starts must stop its meshcat server."""
    before = _meshcat_servers()
    yield
    leaked = _meshcat_servers() - before
    for pid in leaked:  # do not leave them running, then fail loudly
        import os
        import signal

        os.kill(pid, signal.SIGTERM)
    assert not leaked, f"meshcat servers left running: {sorted(leaked)}"
