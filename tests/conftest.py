"""Shared fixtures: the default platform and seeded random feasible poses."""

from __future__ import annotations

import numpy as np
import pytest

import gough_pin
from gough_pin.design.candidates import random_feasible_poses


@pytest.fixture(scope="session")
def platform() -> gough_pin.Platform:
    return gough_pin.load_platform()


@pytest.fixture(scope="session")
def feasible_poses(platform: gough_pin.Platform) -> np.ndarray:
    return random_feasible_poses(platform, 200, seed=7)


def _meshcat_servers() -> set[int]:
    """PIDs of running meshcat servers (meshcat's own or :mod:`gough_pin.meshcat_server`),
    from /proc."""
    from pathlib import Path

    pids = set()
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            command = (entry / "cmdline").read_bytes()
        except OSError:  # the process ended meanwhile
            continue
        if b"meshcat.servers.zmqserver" in command or b"gough_pin.meshcat_server" in command:
            pids.add(int(entry.name))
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
