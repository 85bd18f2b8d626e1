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
