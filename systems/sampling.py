"""Sampled or continuous evaluation of a control law inside a LeafSystem.

DESIGN.md: a sampled controller declares a periodic discrete update and holds its output
between samples (zero-order hold); with period 0 the same block is continuous
(direct feedthrough), so the closed loop can be linearised.
"""

from __future__ import annotations

from typing import Callable, Sequence, Tuple

import numpy as np
from pydrake.systems.framework import EventStatus


def check_period(period, name: str = "period", allow_zero: bool = True) -> float:
    """Validate a sample period in seconds (0 = continuous when ``allow_zero``)."""
    try:
        value = float(period)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected a number of seconds, got {period!r}") from exc
    if not np.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
        bound = ">= 0 (0 = continuous)" if allow_zero else "> 0"
        raise ValueError(f"{name}: expected a finite period {bound} s, got {period!r}")
    return value


def declare_law_outputs(
    system,
    outputs: Sequence[Tuple[str, int]],
    law: Callable,
    period: float,
):
    """Declare output ports computed together by ``law(context) -> 1-D array``.

    ``outputs`` lists ``(port_name, size)``; ``law`` returns their concatenation.
    ``period > 0``: the law runs at initialization and every ``period`` s into one discrete
    state that the ports slice (zero-order hold between samples).
    ``period == 0``: every port evaluates the law directly (continuous, direct feedthrough).
    Returns the list of output ports, in the order of ``outputs``.
    """
    period = check_period(period)
    offsets = np.cumsum([0] + [size for _, size in outputs])
    total = int(offsets[-1])
    ports = []
    if period == 0:
        for (name, size), start in zip(outputs, offsets[:-1]):
            def calc(context, output, start=int(start), size=int(size)):
                output.SetFromVector(law(context)[start:start + size])

            ports.append(system.DeclareVectorOutputPort(name, size, calc))
        return ports

    state_index = system.DeclareDiscreteState(total)

    def update(context, discrete_state):
        discrete_state.get_mutable_vector(state_index).SetFromVector(law(context))
        return EventStatus.Succeeded()

    system.DeclarePeriodicDiscreteUpdateEvent(period_sec=period, offset_sec=0.0, update=update)
    system.DeclareInitializationDiscreteUpdateEvent(update=update)
    for (name, size), start in zip(outputs, offsets[:-1]):
        def calc(context, output, start=int(start), size=int(size)):
            output.SetFromVector(context.get_discrete_state(state_index).CopyToVector()[start:start + size])

        ports.append(
            system.DeclareVectorOutputPort(
                name, size, calc,
                prerequisites_of_calc={system.discrete_state_ticket(state_index)},
            )
        )
    return ports
