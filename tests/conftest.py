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
    import subprocess

    done = subprocess.run(["pgrep", "-f", "meshcat.servers.zmqserver"], capture_output=True,
                          text=True)
    return {int(pid) for pid in done.stdout.split()}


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
