"""Sampled or continuous evaluation of a control law inside a LeafSystem.

docs/architecture.md: a sampled controller declares a periodic discrete update and holds
its output between samples (zero-order hold); with period 0 the same block is continuous
(direct feedthrough), so the closed loop can be linearised.  Either way the law runs once
per context, whatever number of output ports the block has.
"""

from __future__ import annotations

from typing import Callable, Sequence, Tuple

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import EventStatus, ValueProducer

from systems.validation import ParameterError

__all__ = ["check_period", "declare_law_outputs", "declare_integrated_samples"]


def check_period(period, name: str = "period", allow_zero: bool = True) -> float:
    """Validate a sample period in seconds (0 = continuous when ``allow_zero``)."""
    try:
        value = float(period)
    except (TypeError, ValueError) as exc:
        raise ParameterError(name, f"expected a number of seconds, got {period!r}") from exc
    if not np.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
        bound = ">= 0 (0 = continuous)" if allow_zero else "> 0"
        raise ParameterError(name, f"expected a finite period {bound} s, got {period!r}")
    return value


def declare_law_outputs(
    system,
    outputs: Sequence[Tuple[str, int]],
    law: Callable,
    period: float,
):
    """Declare output ports computed together by ``law(context) -> 1-D array``.

    ``outputs`` lists ``(port_name, size)``; ``law`` returns their concatenation as a new
    array (float or AutoDiffXd entries, as the system's scalar type), which the ports
    only read.

    ``period > 0``: the law runs at initialization and every ``period`` s into one discrete
    state group per port (zero-order hold between samples); each port is a state output
    port of its group (computed by Drake, no Python call; not direct feedthrough).

    ``period == 0``: continuous, direct feedthrough.  The law's value is one cache entry
    of the system (it depends on every source: inputs, time, state, parameters), so it is
    evaluated once per context however many ports are evaluated; the ports slice it.

    Returns the list of output ports, in the order of ``outputs``.
    """
    period = check_period(period)
    offsets = np.cumsum([0] + [size for _, size in outputs])
    total = int(offsets[-1])
    slices = [(name, int(size), int(start)) for (name, size), start in zip(outputs, offsets[:-1])]
    ports = []
    if period == 0:
        def calc_law(context, value):
            value.set_value(law(context))

        entry = system.DeclareCacheEntry(
            description=f"control law ({total} values: {', '.join(n for n, _ in outputs)})",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(np.zeros(total)), calc=calc_law),
            prerequisites_of_calc={system.all_sources_ticket()},
        )
        for name, size, start in slices:
            def calc(context, output, start=start, stop=start + size):
                output.SetFromVector(entry.Eval(context)[start:stop])

            ports.append(system.DeclareVectorOutputPort(
                name, size, calc, prerequisites_of_calc={entry.ticket()}))
        return ports

    # One discrete state group per output, each read by a state output port that Drake
    # computes in C++: a logger's publish or the plant's input evaluation calls no Python.
    groups = [(system.DeclareDiscreteState(size), start, start + size)
              for _, size, start in slices]

    def update(context, discrete_state):
        value = law(context)
        for index, start, stop in groups:
            discrete_state.set_value(index, value[start:stop])  # one binding call a group
        return EventStatus.Succeeded()

    system.DeclarePeriodicDiscreteUpdateEvent(period_sec=period, offset_sec=0.0, update=update)
    system.DeclareInitializationDiscreteUpdateEvent(update=update)
    for (name, _, _), (index, _, _) in zip(slices, groups):
        ports.append(system.DeclareStateOutputPort(name, index))
    return ports


def declare_integrated_samples(system, q_index: int, qdot_index: int, period: float,
                               sample: Callable) -> int:
    """A sampled kinematic loop: the discrete state group ``q_index`` steps
    ``q_k = q_{k−1} + T q̇_{k−1}`` at every ``t_k = kT`` (``q̇`` the group ``qdot_index``),
    and ``sample(context, discrete_state, q, start)`` then evaluates the law once at
    ``(q_k, inputs(t_k))`` and writes the new state (``q`` included; ``start`` is True for
    the sample of the initialization event, at ``q_0``). The periodic event Drake also
    runs at the initial time does not step again: a clock group (the time of the last
    sample, ``-inf`` before any) tells it apart. The inverse-kinematics blocks of the
    project sample this way. Returns the clock group's index (reset it to ``-inf`` when
    the joints are set before a new initialization)."""
    T = check_period(period, allow_zero=False)
    clock = system.DeclareDiscreteState(np.array([-np.inf]))

    def initialize(context, discrete_state):
        sample(context, discrete_state, context.get_discrete_state(q_index).CopyToVector(),
               True)
        discrete_state.get_mutable_vector(clock).SetAtIndex(0, context.get_time())
        return EventStatus.Succeeded()

    def step(context, discrete_state):
        if context.get_time() > context.get_discrete_state(clock).GetAtIndex(0):
            q = context.get_discrete_state(q_index).value()
            qdot = context.get_discrete_state(qdot_index).value()
            sample(context, discrete_state, q + T * qdot, False)
            discrete_state.get_mutable_vector(clock).SetAtIndex(0, context.get_time())
        else:  # already sampled at this time (initialization): keep the state
            discrete_state.SetFrom(context.get_discrete_state())
        return EventStatus.Succeeded()

    system.DeclareInitializationDiscreteUpdateEvent(update=initialize)
    system.DeclarePeriodicDiscreteUpdateEvent(period_sec=T, offset_sec=0.0, update=step)
    return clock
