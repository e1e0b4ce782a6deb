"""Simulate a block diagram and collect what its loggers recorded.

:func:`simulate` runs a Drake ``Simulator`` on any Diagram, finds every ``VectorLogSink`` in
it (by name; a sink logging several signals side by side gives each under its own name,
:func:`logged_signals`) and returns their time series in a :class:`Result`, with a status
that says how the run ended. A run whose state becomes non-finite or leaves a bound stops there, with a
status such as ``"diverged: non-finite state at t=1.234 s"``, and the logs end at that time:
no NaN plots. A run also stops at its budgets, checked at every step (Drake's monitor): a
number of steps (``budget: more than … steps``) and wall-clock time (``budget: wall clock
…``, :func:`wall_clock_budget`); a numerical failure inside a block (a singular solve, an
overflow, raised) or a failure a block detects in an event (a deadlock, returned as
``EventStatus.Failed``, :func:`systems.common.sampling.event_failure`) ends it with ``failed: …``
naming the block (:func:`failure_message`). ``simulate(..., settings=
scenario.simulation)`` applies a scenario's ``simulation:`` settings as
:func:`diagrams.execution.execute` does (:func:`settings_options`).
"""

from __future__ import annotations

import dataclasses as dc
import re
import time
from typing import Callable, Dict, Optional

import numpy as np
from pydrake.systems.analysis import (
    ResetIntegratorFromFlags,
    Simulator,
)
from pydrake.systems.framework import EventStatus, System
from pydrake.systems.primitives import VectorLogSink

from systems.common.sampling import block_label

#: Wall-clock seconds after which :func:`simulate` judges a run's pace (or a fifth of
#: ``max_wall_s`` when that is shorter): a run that makes no progress (stuck at t ≈ 0 in
#: ever smaller steps) stops after this long, not after the whole ``max_wall_s``.
PACE_AFTER_S = 10.0
#: Exceptions of a block's computation that end a run with a ``failed:`` status naming
#: the block (numerical failures: a singular solve is a ``LinAlgError``, a ``ValueError``).
NUMERICAL_ERRORS = (RuntimeError, ArithmeticError, ValueError)

#: Integration schemes accepted by :func:`simulate` (Drake's names).
INTEGRATORS = ("runge_kutta2", "runge_kutta3", "runge_kutta5", "implicit_euler",
               "radau3", "semi_explicit_euler", "explicit_euler", "bogacki_shampine3",
               "velocity_implicit_euler")


@dc.dataclass
class Signal:
    """One logger's record: ``t`` (k,) and ``data`` (k, width), one row per sample."""

    t: np.ndarray
    data: np.ndarray

    def at(self, time_s: float) -> np.ndarray:
        """The sample nearest ``time_s``."""
        return self.data[int(np.argmin(np.abs(self.t - time_s)))]

    def final(self) -> np.ndarray:
        return self.data[-1]

    def window(self, start_s: float) -> "Signal":
        """Samples from ``start_s`` on (e.g. the last 0.5 s: ``window(t_end - 0.5)``)."""
        keep = self.t >= start_s
        return Signal(self.t[keep], self.data[keep])


@dc.dataclass
class Result:
    """What one simulation produced.

    ``signals`` maps each logger's name to its :class:`Signal`; ``state`` (optional) is the
    diagram's whole continuous state, the vector :func:`diagrams.analysis.linearize` uses.
    ``status`` is ``"ok"`` or why the run stopped early.
    """

    signals: Dict[str, Signal]
    status: str
    duration_s: float
    end_time_s: float
    wall_time_s: float
    state: Optional[Signal] = None
    #: whether the controller did its job, set by :func:`diagrams.execution.execute`
    #: (``"achieved"``, ``"not achieved: …"`` or ``"not judged: …"``); ``""`` from
    #: :func:`simulate` alone
    task: str = ""

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def __getitem__(self, name: str) -> Signal:
        try:
            return self.signals[name]
        except KeyError:
            raise KeyError(f"no logger named {name!r}; loggers: {sorted(self.signals)}") from None

    def arrays(self) -> Dict[str, np.ndarray]:
        """Flat ``name_t`` / ``name`` arrays, as written to ``timeseries.npz``."""
        out = {}
        for name, sig in self.signals.items():
            out[f"{name}_t"] = sig.t
            out[name] = sig.data
        if self.state is not None:
            out["state_t"] = self.state.t
            out["state"] = self.state.data
        return out


def leaf_systems(diagram):
    """Every leaf system of ``diagram``, the sub-diagrams searched recursively."""
    for system in diagram.GetSystems():
        if hasattr(system, "GetSystems"):
            yield from leaf_systems(system)
        else:
            yield system


def logged_signals(name: str, sink, data: np.ndarray) -> list:
    """The signals ``(name, data)`` one logger's record holds: itself under its name, or,
    for a sink that logs several signals side by side (one with ``signal_columns``, a list
    of ``(signal name, column slice)``: :class:`diagrams.builders.SplitLogSink`), each
    signal's columns under its own name, as a logger of that signal alone records them
    (the same samples; a signal's record is cut at its own first non-finite sample)."""
    columns = getattr(sink, "signal_columns", None)
    if columns is None:
        return [(name, data)]
    # a sink inside a sub-diagram: its signals keep the sub-diagram's prefix ("loop/")
    prefix = name[:len(name) - len(sink.get_name())]
    return [(prefix + signal, np.ascontiguousarray(data[:, part]))
            for signal, part in columns]


def logged_names(diagram) -> list:
    """The names of the signals :func:`simulate` returns for ``diagram`` (every logger's,
    a split logger's signals each: :func:`logged_signals`), in the order it returns them."""
    out = []
    for name, sink in loggers(diagram).items():
        columns = getattr(sink, "signal_columns", None)
        prefix = name[:len(name) - len(sink.get_name())]
        out.extend([name] if columns is None else [prefix + c for c, _ in columns])
    return out


def loggers(diagram) -> Dict[str, VectorLogSink]:
    """Every ``VectorLogSink`` of ``diagram`` (searched recursively), by system name."""
    found = {}
    for system in diagram.GetSystems():
        if isinstance(system, VectorLogSink):
            found[system.get_name()] = system
        elif hasattr(system, "GetSystems"):
            for name, sink in loggers(system).items():
                found[f"{system.get_name()}/{name}"] = sink
    return found


def wall_clock_budget(elapsed_s: float, simulated_s: float, duration_s: float,
                      max_wall_s: float) -> Optional[str]:
    """Why a run that has simulated ``simulated_s`` of ``duration_s`` in ``elapsed_s`` of
    wall time is over its wall-clock budget ``max_wall_s``, else ``None``.

    The rule: from ``min(PACE_AFTER_S, max_wall_s / 5)`` of wall time on, a run stops as
    soon as its pace so far (simulated seconds per wall second) would make the whole run
    take longer than ``max_wall_s`` (``elapsed · duration / simulated > max_wall_s``); so
    it always stops by ``max_wall_s``, and a run stuck at t ≈ 0 stops after 10 s (it has
    then simulated less than ``10 / max_wall_s`` of its duration: 3.3 % at the default
    300 s)."""
    if elapsed_s < min(PACE_AFTER_S, max_wall_s / 5.0):
        return None
    if simulated_s >= duration_s:
        return None
    pace = elapsed_s * duration_s / simulated_s if simulated_s > 0 else float("inf")
    if pace <= max_wall_s:
        return None
    return (f"budget: wall clock: {simulated_s:.3g} of {duration_s:g} s simulated in "
            f"{elapsed_s:.3g} s, on pace for {pace:.3g} s, over the budget of "
            f"{max_wall_s:g} s (simulation.budget.max_wall_s)")


def failing_block(exc: BaseException) -> str:
    """The name of the block (a Drake ``System``) whose computation raised ``exc``: the
    outermost frame of its traceback that is a method of a ``System``; ``""`` if none."""
    tb = exc.__traceback__
    while tb is not None:
        owner = tb.tb_frame.f_locals.get("self")
        if isinstance(owner, System):
            return block_label(owner)
        tb = tb.tb_next
    return ""


#: The simulator's report of an event that returned ``EventStatus.Failed`` without naming a
#: system (:func:`systems.common.sampling.event_failure`: the message names the block itself).
_EVENT_FAILED = re.compile(
    r'^Simulator stopped at time \S+ because System failed with message: "(.*)"$', re.S)


def failure_message(exc: BaseException) -> str:
    """The words of a ``failed:`` status for ``exc`` (the first line; never empty).

    A failure a block returned from an event (``EventStatus.Failed``, through
    :func:`systems.common.sampling.event_failure`) reaches here as the simulator's
    ``RuntimeError`` ("Simulator stopped at time … because System failed with message:
    "…""): the status is the block's message, which already ends its first line with
    ``in block <name> (<class>)``. Any other exception is its message followed by the
    block whose computation raised it (:func:`failing_block`), when one did."""
    text = str(exc).strip()
    event = _EVENT_FAILED.match(text)
    if event is not None:
        return event.group(1).strip().splitlines()[0]
    message = text.splitlines()[0] if text else type(exc).__name__
    block = failing_block(exc)
    return f"{message} in block {block}" if block else message


#: What :func:`simulate` uses for a setting that neither its keyword nor ``settings`` gives.
DEFAULTS = {"state_bound": 1e6, "integrator": "runge_kutta3", "accuracy": 1e-6,
            "max_step": 0.01, "check_period": 0.0, "max_steps": None, "max_wall_s": None}


def settings_options(settings) -> dict:
    """The :func:`simulate` keywords that a scenario's ``simulation:`` settings
    (:class:`diagrams.scenario.SimulationConfig`, or any object with its fields) stand for,
    as :func:`diagrams.execution.execute` applies them: ``integrator``, ``accuracy``,
    ``max_step``, ``state_bound``; the state checked at every ``log_period``
    (``check_period``); ``budget.max_steps`` and ``budget.max_wall_s``.

    (``log_period`` itself is the loggers' period, fixed when the loop is built: a
    family's ``build`` reads it from the scenario.)
    """
    missing = [name for name in ("integrator", "accuracy", "max_step", "state_bound",
                                 "log_period", "budget") if not hasattr(settings, name)]
    if missing:
        raise ValueError(f"settings: expected a scenario's simulation settings "
                         f"(diagrams.scenario.SimulationConfig), missing {missing} in "
                         f"{type(settings).__name__}")
    budget = settings.budget
    return {"integrator": settings.integrator, "accuracy": float(settings.accuracy),
            "max_step": float(settings.max_step), "state_bound": float(settings.state_bound),
            "check_period": float(settings.log_period),
            "max_steps": float(budget.max_steps), "max_wall_s": float(budget.max_wall_s)}


def simulate(
    diagram,
    duration: float,
    context=None,
    *,
    settings=None,
    state_bound: Optional[float] = None,
    integrator: Optional[str] = None,
    accuracy: Optional[float] = None,
    max_step: Optional[float] = None,
    record_state_period: float = 0.0,
    max_steps: Optional[float] = None,
    progress: Optional[Callable[[float], None]] = None,
    progress_interval_s: float = 5.0,
    check_period: Optional[float] = None,
    max_wall_s: Optional[float] = None,
) -> Result:
    """Simulate ``diagram`` for ``duration`` seconds from ``context`` (default: its default).

    Parameters
    ----------
    settings
        A scenario's ``simulation:`` settings (``scenario.simulation``, a
        :class:`diagrams.scenario.SimulationConfig`), applied as
        :func:`diagrams.execution.execute` applies them (:func:`settings_options`):
        integrator, accuracy, maximum step, state bound, the state checked at the logging
        period, the budgets of steps, wall clock and (``budget.max_duration_s``) duration.
        A keyword below given explicitly overrides its setting; without ``settings`` the
        defaults are :data:`DEFAULTS`.
    state_bound
        The run stops with a ``"bound: ..."`` status when any continuous or discrete state
        entry exceeds this in magnitude (and ``"diverged: ..."`` when one is non-finite).
        Default 1e6.
    integrator, accuracy, max_step
        Drake integration scheme (:data:`INTEGRATORS`, default ``runge_kutta3``), its
        target accuracy (for error-controlled schemes, default 1e-6) and its maximum step
        (s, default 0.01).
    record_state_period
        If > 0, the diagram's whole continuous state is recorded at about this period into
        ``Result.state`` (for Lyapunov functions along the trajectory).
    max_steps
        The run stops with a ``"budget: ..."`` status after this many simulator steps.
    max_wall_s
        The wall-clock budget (s): the run stops with a ``"budget: wall clock ..."``
        status when its pace would take it over this (:func:`wall_clock_budget`).
    progress
        Called with the simulated time every ``progress_interval_s`` of wall time (the
        first time after that long: a short run never calls it).
    check_period
        The state is checked against ``state_bound`` (and for non-finite entries) at the
        first step past every ``check_period`` s of simulated time; 0 (the default) checks
        every step. Scenarios check at their logging period: a step costs a few
        microseconds instead of the copy and scan of the whole state (tens of
        microseconds), and a divergence is still caught within one logging period
        (non-finite logged samples are cut and reported in any case).
    """
    given = {"state_bound": state_bound, "integrator": integrator, "accuracy": accuracy,
             "max_step": max_step, "check_period": check_period, "max_steps": max_steps,
             "max_wall_s": max_wall_s}
    options = dict(DEFAULTS)
    if settings is not None:
        options.update(settings_options(settings))
        longest = float(settings.budget.max_duration_s)
        if duration > longest:
            raise ValueError(f"duration: {duration:g} s is over the settings' budget of "
                             f"{longest:g} s (simulation.budget.max_duration_s)")
    options.update({name: value for name, value in given.items() if value is not None})
    state_bound, integrator, accuracy = (options["state_bound"], options["integrator"],
                                         options["accuracy"])
    max_step, check_period = options["max_step"], options["check_period"]
    max_steps, max_wall_s = options["max_steps"], options["max_wall_s"]
    if not (np.isfinite(duration) and duration > 0):
        raise ValueError(f"duration: expected a finite time > 0 s, got {duration!r}")
    if integrator not in INTEGRATORS:
        raise ValueError(f"integrator: expected one of {list(INTEGRATORS)}, got {integrator!r}")
    simulator = Simulator(diagram, context if context is not None else None)
    if context is None:
        context = simulator.get_mutable_context()
    ResetIntegratorFromFlags(simulator, integrator, max_step)
    integ = simulator.get_mutable_integrator()
    try:
        integ.set_target_accuracy(accuracy)
    except RuntimeError:
        pass  # fixed-step scheme: no error control
    root = simulator.get_context()
    t0 = root.get_time()
    failure = {"status": "ok"}
    recorded_t, recorded_x = [], []
    next_record = [t0]
    steps = [0]
    next_progress = [time.perf_counter() + progress_interval_s]
    next_check = [t0]
    check_period = float(check_period)
    if not (np.isfinite(check_period) and check_period >= 0):
        raise ValueError(f"check_period: expected a time >= 0 s, got {check_period!r}")
    if max_wall_s is not None and not (np.isfinite(max_wall_s) and max_wall_s > 0):
        raise ValueError(f"max_wall_s: expected a time > 0 s, got {max_wall_s!r}")
    start = [time.perf_counter()]
    # the pace is judged from this much wall time on (before it, one comparison a step)
    judge_after = (min(PACE_AFTER_S, max_wall_s / 5.0) if max_wall_s is not None
                   else float("inf"))

    groups = range(root.num_discrete_state_groups())

    def state_failure(ctx) -> Optional[str]:
        # One scan of the whole state (a diagram of many blocks has many small discrete
        # groups: joined first, one max instead of one per group). A NaN makes the max
        # NaN, which fails the comparison and is then reported as non-finite.
        x = np.concatenate([ctx.get_continuous_state_vector().CopyToVector()]
                           + [ctx.get_discrete_state(i).value() for i in groups])
        if not x.size:
            return None
        peak = np.max(np.abs(x))
        if peak <= state_bound:
            return None
        if not np.all(np.isfinite(x)):
            return f"diverged: non-finite state at t={ctx.get_time():.4f} s"
        return (f"bound: |state| = {peak:.3g} exceeded {state_bound:g} "
                f"at t={ctx.get_time():.4f} s")

    def monitor(ctx):
        steps[0] += 1
        if max_steps is not None and steps[0] > max_steps:
            failure["status"] = (f"budget: more than {max_steps:.3g} steps at "
                                 f"t={ctx.get_time():.4f} s (simulation.budget.max_steps)")
            return EventStatus.ReachedTermination(diagram, failure["status"])
        now = time.perf_counter()
        if progress is not None and now >= next_progress[0]:
            progress(ctx.get_time() - t0)
            next_progress[0] = now + progress_interval_s
        t = ctx.get_time()
        if now - start[0] >= judge_after:
            message = wall_clock_budget(now - start[0], t - t0, duration, max_wall_s)
            if message is not None:
                failure["status"] = f"{message} at t={t:.4g} s"
                return EventStatus.ReachedTermination(diagram, failure["status"])
        if t >= next_check[0]:
            next_check[0] = t + check_period
            message = state_failure(ctx)
            if message is not None:
                failure["status"] = message
                return EventStatus.ReachedTermination(diagram, message)
        if record_state_period > 0 and t >= next_record[0]:
            recorded_t.append(t)
            recorded_x.append(ctx.get_continuous_state_vector().CopyToVector())
            next_record[0] = t + record_state_period
        return EventStatus.Succeeded()

    simulator.set_monitor(monitor)
    start[0] = time.perf_counter()
    try:
        simulator.Initialize()
        simulator.AdvanceTo(t0 + duration)
        if failure["status"] == "ok" and check_period > 0:  # the steps after the last check
            failure["status"] = state_failure(root) or "ok"
    except NUMERICAL_ERRORS as exc:
        failure["status"] = f"failed: {failure_message(exc)} (t={root.get_time():.4f} s)"
    wall = time.perf_counter() - start[0]
    signals = {}
    for name, sink in loggers(diagram).items():
        log = sink.FindLog(root)
        times, logged = log.sample_times().copy(), log.data().T.copy()
        parts = logged_signals(name, sink, logged)
        for name, data in parts:
            t = times.copy() if len(parts) > 1 else times  # each signal its own arrays
            finite = np.all(np.isfinite(data), axis=1) if data.size else np.ones(len(t), bool)
            if not np.all(finite):
                cut = int(np.argmin(finite))
                t, data = t[:cut], data[:cut]
                if failure["status"] == "ok":
                    failure["status"] = (f"diverged: non-finite {name} at "
                                         f"t={log.sample_times()[cut]:.4f} s")
            signals[name] = Signal(t, data)
    state = None
    if recorded_t:
        state = Signal(np.asarray(recorded_t), np.asarray(recorded_x))
    return Result(signals=signals, status=failure["status"], duration_s=float(duration),
                  end_time_s=float(root.get_time() - t0), wall_time_s=wall, state=state)

