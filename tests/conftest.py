"""Shared fixtures: robot sources and small scenario helpers."""

import pytest

from diagrams.robots import RobotSource


@pytest.fixture
def puma():
    return RobotSource(name="puma560")
