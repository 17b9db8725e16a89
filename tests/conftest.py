"""Fixtures: real models loaded once per session."""

from __future__ import annotations

import pytest

from robot_models.arm import Arm
from robot_models.hand import Hand
from robot_models.registry import load_arm, load_hand


@pytest.fixture(scope="session")
def utah() -> Hand:
    return load_hand("utah_mit")


@pytest.fixture(scope="session")
def allegro() -> Hand:
    return load_hand("allegro")


@pytest.fixture(scope="session")
def puma() -> Arm:
    return load_arm("puma560")


@pytest.fixture(scope="session", params=["utah_mit", "allegro"])
def any_hand(request: pytest.FixtureRequest) -> Hand:
    return load_hand(request.param)


@pytest.fixture(scope="session", params=["puma560", "panda", "ur5"])
def any_arm(request: pytest.FixtureRequest) -> Arm:
    return load_arm(request.param)


@pytest.fixture(scope="session")
def workspace_cache(tmp_path_factory: pytest.TempPathFactory):
    """A session cache folder for workspace models (2^16 samples: quick to build)."""
    from robot_models.workspace import BuildParameters

    return tmp_path_factory.mktemp("workspaces"), BuildParameters(samples=2**16)
