"""Shared fixtures: robot sources and small scenario helpers."""

import warnings

import pytest

from diagrams.robots import RobotSource


@pytest.fixture
def puma():
    return RobotSource(name="puma560")


@pytest.fixture(autouse=True)
def _quiet_known_warnings():
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*collision mesh.*", category=RuntimeWarning)
        yield
