"""Shared fixtures: robot sources, and the shipped scenarios run once per session.

:func:`shipped_run` runs a shipped scenario as shipped (full length) once per test process
and keeps ``(built, result, metrics)``: the scenario tests that read a shipped run and the
claims' falsifier tests (``tests/test_falsifiers_<family>.py``) share one simulation of
each. The suite runs on two processes (pytest-xdist, ``--dist loadgroup`` in
``pyproject.toml``): every test module is one group (its module fixtures run once), and a
family's falsifier tests join the group of that family's scenario tests, after them, so
they find the runs those made.
"""

import pytest

from diagrams.execution import execute
from diagrams.robots import RobotSource
from diagrams.scenario import load_scenario

_SHIPPED = {}


def shipped_run(name: str):
    """``(built, result, metrics)`` of the shipped scenario ``name`` run as shipped, once
    per session (callers must not change what it returns)."""
    if name not in _SHIPPED:
        _SHIPPED[name] = execute(load_scenario(name))
    return _SHIPPED[name]


def shipped_runs_so_far() -> dict:
    """``{name: (built, result, metrics)}`` of the shipped runs made so far."""
    return dict(_SHIPPED)


#: The scenario tests whose shipped runs a family's falsifier tests reuse.
_FALSIFIER_GROUPS = {
    "test_falsifiers_resolved_acceleration": "test_resolved_acceleration_control",
    "test_falsifiers_singularity_robust": "test_singularity_robust_scenarios",
    "test_falsifiers_redundant_clik": "test_redundant_clik_scenarios",
    "test_falsifiers_trussarm": "test_trussarm_scenarios",
    "test_falsifiers_adaptive_control": "test_adaptive_scenarios",
}


def pytest_collection_modifyitems(session, config, items):
    """One xdist group per test module (a falsifier module in its family's group), and
    the falsifier tests after the others."""
    for item in items:
        module = item.module.__name__.rpartition(".")[2]
        item.add_marker(pytest.mark.xdist_group(_FALSIFIER_GROUPS.get(module, module)))
    last = [i for i in items if "test_falsifiers_" in i.module.__name__]
    items[:] = [i for i in items if i not in last] + last


@pytest.fixture
def puma():
    return RobotSource(name="puma560")
