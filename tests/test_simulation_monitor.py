"""The run monitor checks the state at the logging period, not every step: a divergence is
still caught within one period, and the steps after the last check are checked at the end."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LinearSystem

from diagrams.simulation import simulate


def _growth(rate=1.0):
    """ẋ = rate·x: from x(0) = 1 it crosses a bound B at t = ln(B)/rate exactly."""
    builder = DiagramBuilder()
    sys_ = builder.AddSystem(LinearSystem(A=[[rate]], B=np.zeros((1, 0)),
                                          C=np.zeros((0, 1)), D=np.zeros((0, 0))))
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    sys_.GetMyMutableContextFromRoot(context).SetContinuousState([1.0])
    return diagram, context


@pytest.mark.parametrize("check_period", [0.0, 0.05, 0.5])
def test_bound_is_caught_within_one_check_period(check_period):
    diagram, context = _growth()
    bound = 1e3
    result = simulate(diagram, 20.0, context, state_bound=bound, max_step=0.01,
                      check_period=check_period)
    assert result.status.startswith("bound:")
    crossing = np.log(bound)
    assert crossing <= result.end_time_s <= crossing + check_period + 0.011


def test_steps_after_the_last_check_are_checked_at_the_end():
    diagram, context = _growth()
    # one check at t = 0, the next would be at t = 100: the end check catches e^8 > 1e3
    result = simulate(diagram, 8.0, context, state_bound=1e3, check_period=100.0)
    assert result.status.startswith("bound:") and result.end_time_s == pytest.approx(8.0)


def test_bad_check_period_names_it():
    diagram, context = _growth()
    with pytest.raises(ValueError, match="check_period"):
        simulate(diagram, 1.0, context, check_period=-1.0)
