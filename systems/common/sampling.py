"""Sampled or continuous evaluation of a control law inside a LeafSystem, and the one way a
block of the project samples at a period or reports a failure from an event.

docs/architecture.md: a sampled controller declares a periodic discrete update and holds
its output between samples (zero-order hold); with period 0 the same block is continuous
(direct feedthrough), so the closed loop can be linearised.  Either way the law runs once
per context, whatever number of output ports the block has.

Every periodic discrete update of the blocks goes through :func:`declare_samples` (the
law outputs, the integrated kinematic samples, the sensors, references and steps built
on it); a failure a block detects inside such an event is returned as
:func:`event_failure` (``EventStatus.Failed``), never raised, and
:func:`diagrams.simulation.simulate` turns the simulator's report of it into the run's
``failed: …`` status.
"""

from __future__ import annotations

from typing import Callable, Optional, Sequence, Tuple

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import EventStatus, ValueProducer

from systems.common.validation import ParameterError

__all__ = ["check_period", "block_label", "event_failure", "failure_text", "declare_samples",
           "declare_law_outputs", "declare_integrated_samples"]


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


def failure_text(system, message: str) -> str:
    """``message`` with the block that failed named at the end of its first line:
    ``"<first line> in block <name> (<class>)"`` then any further lines, the words
    :func:`diagrams.simulation.simulate` reports a failed run with (its status keeps the
    first line)."""
    text = str(message).strip()
    if not text:
        raise ValueError("message: expected the reason of the failure, got an empty text")
    first, _, rest = text.partition("\n")
    return f"{first} in block {block_label(system)}" + (f"\n{rest}" if rest else "")


def block_label(system) -> str:
    """How a failure names a block: ``"<name> (<class>)"`` (the class alone when the
    system cannot give its name)."""
    try:
        return f"{system.get_name()} ({type(system).__name__})"
    except RuntimeError:
        return type(system).__name__


def event_failure(system, message: str) -> EventStatus:
    """The status an event handler of ``system`` returns when it detects a failure (a
    deadlock, a violated constraint): ``EventStatus.Failed`` with :func:`failure_text`.
    The simulator then stops with a ``RuntimeError`` ("Simulator stopped at time … because
    System failed with message: "…"") that :func:`diagrams.simulation.simulate` reads
    into the run's ``failed: …`` status.

    The status names no system (``None``): with pydrake 1.51.1,
    ``EventStatus.Failed(self, …)`` from a handler written in Python crashes the process
    (a segmentation fault after the handler returns, measured), while ``None`` is
    reported cleanly. The block's name travels in the message instead."""
    return EventStatus.Failed(None, failure_text(system, message))


def _status(system, failure: Optional[str]) -> EventStatus:
    if failure is None:
        return EventStatus.Succeeded()
    if not isinstance(failure, str):
        raise TypeError(f"a sample returns None or the text of a failure, got {failure!r}")
    return event_failure(system, failure)


def declare_samples(system, period: float, sample: Callable, *, offset: float = 0.0,
                    at_initialization: bool = True, name: str = "period") -> float:
    """The one way a block of the project updates its discrete state at a period: a
    periodic discrete update at ``t = offset + kT`` (``T = period > 0``, validated as the
    parameter ``name``) and, when ``at_initialization``, an initialization update, both
    calling ``sample(context, discrete_state)``.

    ``sample`` writes the new discrete state and returns ``None``, or the text of a
    failure it detected (e.g. a deadlock), which ends the simulation as
    :func:`event_failure` (the block named) instead of an exception raised inside the
    event.  ``discrete_state`` starts as a copy of the context's, so groups the sample
    does not write keep their values.  ``offset`` (s, finite; default 0) is the first
    periodic sample time: e.g. ``T`` for a block whose first correction is one period
    after the start, or an event time with a period longer than any run for a step that
    happens once.  Returns ``T``.
    """
    T = check_period(period, name, allow_zero=False)
    try:
        t0 = float(offset)
    except (TypeError, ValueError):
        raise ParameterError("offset", f"expected a time in seconds, got {offset!r}") from None
    if not np.isfinite(t0):
        raise ParameterError("offset", f"expected a finite time in seconds, got {offset!r}")

    def update(context, discrete_state):
        return _status(system, sample(context, discrete_state))

    system.DeclarePeriodicDiscreteUpdateEvent(period_sec=T, offset_sec=t0, update=update)
    if at_initialization:
        system.DeclareInitializationDiscreteUpdateEvent(update=update)
    return T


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

    declare_samples(system, period, update)
    for (name, _, _), (index, _, _) in zip(slices, groups):
        ports.append(system.DeclareStateOutputPort(name, index))
    return ports


def declare_integrated_samples(system, q_index: int, qdot_index: int, period: float,
                               sample: Callable) -> int:
    """A sampled kinematic loop: the discrete state group ``q_index`` steps
    ``q_k = q_{k−1} + T q̇_{k−1}`` at every ``t_k = kT`` (``q̇`` the group ``qdot_index``),
    and ``sample(context, discrete_state, q, start)`` then evaluates the law once at
    ``(q_k, inputs(t_k))`` and writes the new state (``q`` included; ``start`` is True for
    the sample of the initialization event, at ``q_0``); it returns ``None``, or the text
    of a failure it detected (:func:`declare_samples`: the run ends ``failed:``). The
    periodic event Drake also runs at the initial time does not step again: a clock group
    (the time of the last sample, ``-inf`` before any) tells it apart. The
    inverse-kinematics blocks of the project sample this way. Returns the clock group's index (reset it to ``-inf`` when
    the joints are set before a new initialization)."""
    T = check_period(period, allow_zero=False)
    clock = system.DeclareDiscreteState(np.array([-np.inf]))

    def initialize(context, discrete_state):
        failure = sample(context, discrete_state,
                         context.get_discrete_state(q_index).CopyToVector(), True)
        discrete_state.get_mutable_vector(clock).SetAtIndex(0, context.get_time())
        return _status(system, failure)

    def step(context, discrete_state):
        if context.get_time() <= context.get_discrete_state(clock).GetAtIndex(0):
            # already sampled at this time (initialization): keep the state
            discrete_state.SetFrom(context.get_discrete_state())
            return None
        q = context.get_discrete_state(q_index).value()
        qdot = context.get_discrete_state(qdot_index).value()
        failure = sample(context, discrete_state, q + T * qdot, False)
        discrete_state.get_mutable_vector(clock).SetAtIndex(0, context.get_time())
        return failure

    system.DeclareInitializationDiscreteUpdateEvent(update=initialize)
    declare_samples(system, T, step, at_initialization=False)
    return clock
