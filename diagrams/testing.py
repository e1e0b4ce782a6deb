"""Assertions about simulation results, for use in your own (pytest) test suites.

Each ``assert_*`` function returns ``None`` when the property holds and raises
:class:`SimulationAssertionError` (a subclass of ``AssertionError``, so pytest reports it as
an ordinary failed assertion) otherwise. The message says what was expected and what
happened, with the time, the column (or joint name) and the value, e.g.::

    signal 'state' does not converge: column 1 is 0.8123 at t=2.0000 s, target -0.3 ± 0.001
    (error 1.112); last outside the tolerance at t=2.0000 s (the final sample)

Typical use::

    from diagrams.testing import assert_ok, assert_converges, assert_within_limits

    def test_pd_loop_settles():
        result = simulate(built.diagram, 3.0, built.context())
        assert_ok(result)
        assert_converges(result, target=q_desired, tol=1e-3, within_s=2.0, columns=[0, 1])
        assert_within_limits(result, q_lower, q_upper, columns=[0, 1],
                             names=["shoulder", "elbow"])

Signals are picked by logger name (``signal="state"``, the plant state ``[q; v]`` logged by
the builders), or passed directly as a :class:`~diagrams.simulation.Signal` (for instance
``result.state``, the diagram's whole continuous state). ``columns`` selects some of the
signal's columns: an ``int``, a sequence of ``int`` or a ``slice``. Bad arguments (unknown
logger, column out of range, wrongly sized limits) raise ``KeyError`` / ``ValueError``, not
``AssertionError``, so a broken test is not mistaken for a failing system.
"""

from __future__ import annotations

from typing import Optional, Sequence, Union

import numpy as np

from diagrams.analysis import lyapunov_along
from diagrams.simulation import Result, Signal

__all__ = [
    "SimulationAssertionError",
    "assert_ok",
    "assert_converges",
    "assert_within_limits",
    "assert_no_spike",
    "assert_lyapunov_decreasing",
    "assert_lyapunov_decreasing_along",
    "assert_stable_linearization",
    "get_signal",
    "select_columns",
]

Columns = Union[None, int, slice, Sequence[int]]


class SimulationAssertionError(AssertionError):
    """A property of a simulation result does not hold (raised by the ``assert_*`` functions)."""


# --------------------------------------------------------------------------------------------
# Selection helpers
# --------------------------------------------------------------------------------------------


def get_signal(result: Result, signal: Union[str, Signal] = "state") -> Signal:
    """The :class:`Signal` named ``signal`` in ``result`` (or ``signal`` itself if a Signal).

    Parameters
    ----------
    result
        A :class:`~diagrams.simulation.Result`.
    signal
        A logger name (a key of ``result.signals``) or a :class:`Signal`.

    Returns
    -------
    Signal

    Raises
    ------
    KeyError
        No logger of that name; the message lists the loggers the result has.
    TypeError
        ``signal`` is neither a string nor a Signal.
    """
    if isinstance(signal, Signal):
        return signal
    if not isinstance(signal, str):
        raise TypeError(f"signal: expected a logger name or a Signal, got {type(signal).__name__}")
    signals = getattr(result, "signals", None)
    if signals is None:
        raise TypeError(f"result: expected a simulation Result, got {type(result).__name__}")
    if signal not in signals:
        hint = ""
        if signal == "state" and getattr(result, "state", None) is not None:
            hint = " (for the recorded whole continuous state pass signal=result.state)"
        raise KeyError(
            f"no logger named {signal!r}; available loggers: {sorted(signals)}{hint}"
        )
    return signals[signal]


def select_columns(width: int, columns: Columns = None, what: str = "signal") -> np.ndarray:
    """Column indices (non-negative, in the given order) of a signal ``width`` columns wide.

    Parameters
    ----------
    width
        Number of columns of the signal.
    columns
        ``None`` (all), an ``int`` (negative counts from the end), a ``slice`` or a sequence
        of ``int``.
    what
        How to name the signal in error messages.

    Raises
    ------
    ValueError
        An index out of range, a non-integer index, or an empty selection.
    """
    if columns is None:
        idx = np.arange(width)
    elif isinstance(columns, slice):
        idx = np.arange(width)[columns]
    else:
        raw = [columns] if np.isscalar(columns) else list(columns)
        idx = []
        for c in raw:
            if isinstance(c, (bool, np.bool_)) or not isinstance(c, (int, np.integer)):
                raise ValueError(f"columns: expected integer column indices, got {c!r}")
            if not -width <= int(c) < width:
                raise ValueError(
                    f"columns: index {int(c)} out of range for {what} with {width} columns"
                )
            idx.append(int(c) % width)
        idx = np.asarray(idx, dtype=int)
    if idx.size == 0:
        raise ValueError(f"columns: selection {columns!r} of {what} ({width} columns) is empty")
    return idx


def _selected(result, signal, columns, names=None):
    """``(label, t, data (k, m), indices, column labels)`` with non-empty samples."""
    sig = get_signal(result, signal)
    label = f"signal {signal!r}" if isinstance(signal, str) else "signal"
    t = np.asarray(sig.t, float).reshape(-1)
    data = np.asarray(sig.data, float)
    if data.ndim == 1:
        data = data.reshape(len(t), -1) if len(t) else data.reshape(0, 1)
    if data.shape[0] != t.shape[0]:
        raise ValueError(f"{label}: {t.shape[0]} sample times but {data.shape[0]} data rows")
    idx = select_columns(data.shape[1], columns, label)
    if names is not None:
        names = [str(n) for n in names]
        if len(names) != idx.size:
            raise ValueError(
                f"names: expected {idx.size} names (one per selected column), got {len(names)}"
            )
        col_labels = [f"{n!r} (column {i})" for n, i in zip(names, idx)]
    else:
        col_labels = [f"column {i}" for i in idx]
    if t.size == 0:
        raise SimulationAssertionError(f"{label} has no samples; nothing to check")
    return label, t, data[:, idx], idx, col_labels


def _per_column(name: str, value, m: int) -> np.ndarray:
    """A scalar or an m-vector as an m-vector of floats."""
    arr = np.asarray(value, float)
    if arr.ndim == 0:
        return np.full(m, float(arr))
    arr = arr.reshape(-1)
    if arr.size != m:
        raise ValueError(
            f"{name}: expected a scalar or {m} values (one per selected column), got {arr.size}"
        )
    return arr


def _fmt_t(t: float) -> str:
    return f"t={t:.4f} s"


def _fmt(x: float) -> str:
    return f"{x:.6g}"


# --------------------------------------------------------------------------------------------
# Assertions
# --------------------------------------------------------------------------------------------


def assert_ok(result: Result) -> None:
    """Assert that the simulation ran to the end (``result.status == "ok"``).

    Parameters
    ----------
    result
        A :class:`~diagrams.simulation.Result`.

    Raises
    ------
    SimulationAssertionError
        The status is anything else; the message gives the status and where the run ended.
    """
    __tracebackhide__ = True
    if result.status != "ok":
        raise SimulationAssertionError(
            f"simulation did not finish: status {result.status!r} "
            f"(ended at t={result.end_time_s:.4f} s of {result.duration_s:g} s)"
        )


def assert_converges(
    result: Result,
    target,
    tol,
    within_s: Optional[float] = None,
    signal: Union[str, Signal] = "state",
    columns: Columns = None,
    names: Optional[Sequence[str]] = None,
) -> None:
    """Assert that selected columns of a signal reach ``target`` and stay within ``tol``.

    The error is measured column by column, ``|value - target| <= tol`` for every selected
    column, i.e. the ∞-norm of the error vector is at most ``tol`` (``tol`` may also be one
    value per column).

    Parameters
    ----------
    result
        A :class:`~diagrams.simulation.Result`. It must have status ``"ok"``: convergence of
        a run that stopped early is not established.
    target
        A scalar or one value per selected column.
    tol
        Tolerance (> 0), a scalar or one per selected column.
    within_s
        If given, every sample at or after this time (same time base as the signal, i.e.
        the simulation time) must be within the tolerance, and the signal must reach this
        time. If ``None``, the final sample must be within the tolerance.
    signal
        Logger name or :class:`Signal` (e.g. ``result.state``).
    columns
        Which columns to check (default: all).
    names
        Optional labels for the selected columns, used in messages.

    Raises
    ------
    SimulationAssertionError
        Not converged. The message names the worst column at the last sample outside the
        tolerance, its value, the target and tolerance, and the time of that last violation.
    KeyError, ValueError
        Unknown logger, bad column selection, wrongly sized ``target``/``tol``.
    """
    __tracebackhide__ = True
    label, t, data, idx, col_labels = _selected(result, signal, columns, names)
    m = idx.size
    target = _per_column("target", target, m)
    tol = _per_column("tol", tol, m)
    if not np.all(np.isfinite(target)):
        raise ValueError("target: expected finite values")
    if not np.all(tol > 0) or not np.all(np.isfinite(tol)):
        raise ValueError(f"tol: expected finite tolerances > 0, got {tol}")
    if result.status != "ok":
        raise SimulationAssertionError(
            f"{label} cannot be shown to converge: the run did not finish "
            f"(status {result.status!r}, ended at t={result.end_time_s:.4f} s)"
        )
    error = np.abs(data - target)
    ratio = np.where(np.isfinite(error), error / tol, np.inf)
    outside = np.any(ratio > 1.0, axis=1)
    if within_s is not None:
        within_s = float(within_s)
        if t[-1] < within_s:
            raise SimulationAssertionError(
                f"{label} cannot be shown to converge from t={within_s:g} s: "
                f"its samples end at {_fmt_t(t[-1])}"
            )
        checked = t >= within_s
        where = f"from t={within_s:g} s on"
    else:
        checked = np.zeros(t.size, bool)
        checked[-1] = True
        where = f"by the end ({_fmt_t(t[-1])})"
    bad = np.nonzero(outside & checked)[0]
    if bad.size == 0:
        return
    last = int(bad[-1])
    j = int(np.argmax(ratio[last]))
    inside_after = np.nonzero(outside)[0]
    if inside_after[-1] == t.size - 1:
        settle = "it is still outside the tolerance at the final sample"
    else:
        settle = f"it stays within the tolerance only from {_fmt_t(t[inside_after[-1] + 1])}"
    raise SimulationAssertionError(
        f"{label} does not converge {where}: {col_labels[j]} is {_fmt(data[last, j])} at "
        f"{_fmt_t(t[last])}, target {_fmt(target[j])} ± {_fmt(tol[j])} (∞-norm; error "
        f"{_fmt(error[last, j])}); last outside the tolerance at {_fmt_t(t[last])} "
        f"({bad.size} checked samples outside); {settle}"
    )


def assert_within_limits(
    result: Result,
    lower=None,
    upper=None,
    signal: Union[str, Signal] = "state",
    columns: Columns = None,
    names: Optional[Sequence[str]] = None,
) -> None:
    """Assert ``lower <= value <= upper`` for every sample of the selected columns.

    Parameters
    ----------
    result
        A :class:`~diagrams.simulation.Result` (only the recorded samples are checked).
    lower, upper
        Limits, a scalar or one per selected column; ``None`` (or ``±inf``) for no limit on
        that side. E.g. joint limits with ``columns=range(nq)`` of the ``"state"`` logger.
    signal
        Logger name or :class:`Signal`.
    columns
        Which columns to check (default: all).
    names
        Labels for the selected columns (e.g. joint names), used in the message.

    Raises
    ------
    SimulationAssertionError
        A value (or a non-finite value) outside the limits. The message gives the first
        violation: its time, joint (name or column), value and the limit crossed, plus the
        number of violating samples.
    """
    __tracebackhide__ = True
    label, t, data, idx, col_labels = _selected(result, signal, columns, names)
    m = idx.size
    lo = _per_column("lower", -np.inf if lower is None else lower, m)
    hi = _per_column("upper", np.inf if upper is None else upper, m)
    if np.any(np.isnan(lo)) or np.any(np.isnan(hi)) or np.any(lo > hi):
        raise ValueError(f"lower/upper: expected lower <= upper, got {lo} and {hi}")
    below = data < lo
    above = data > hi
    nonfinite = ~np.isfinite(data)
    violation = below | above | nonfinite
    rows = np.nonzero(np.any(violation, axis=1))[0]
    if rows.size == 0:
        return
    i = int(rows[0])
    j = int(np.nonzero(violation[i])[0][0])
    value = data[i, j]
    if nonfinite[i, j] and not (below[i, j] or above[i, j]):
        what = f"is not finite ({value})"
    elif below[i, j]:
        what = f"is {_fmt(value)}, below the lower limit {_fmt(lo[j])}"
    else:
        what = f"is {_fmt(value)}, above the upper limit {_fmt(hi[j])}"
    raise SimulationAssertionError(
        f"{label} leaves its limits: first at {_fmt_t(t[i])}, {col_labels[j]} {what} "
        f"(limits [{_fmt(lo[j])}, {_fmt(hi[j])}]; {rows.size} of {t.size} samples violate)"
    )


def assert_no_spike(
    result: Result,
    limit,
    signal: Union[str, Signal] = "state",
    columns: Columns = None,
    names: Optional[Sequence[str]] = None,
) -> None:
    """Assert ``|value| <= limit`` at every sample of the selected columns (no peaks).

    E.g. joint-speed peaks: ``assert_no_spike(result, 5.0, columns=range(nq, 2 * nq))``.

    Parameters
    ----------
    result
        A :class:`~diagrams.simulation.Result`.
    limit
        Largest allowed magnitude (>= 0), a scalar or one per selected column.
    signal, columns, names
        As for :func:`assert_within_limits`.

    Raises
    ------
    SimulationAssertionError
        Some ``|value|`` above ``limit`` (or non-finite). The message gives the first such
        sample's time, column and value, and the overall peak.
    """
    __tracebackhide__ = True
    label, t, data, idx, col_labels = _selected(result, signal, columns, names)
    limit = _per_column("limit", limit, idx.size)
    if np.any(np.isnan(limit)) or np.any(limit < 0):
        raise ValueError(f"limit: expected magnitudes >= 0, got {limit}")
    mag = np.where(np.isfinite(data), np.abs(data), np.inf)
    over = mag > limit
    rows = np.nonzero(np.any(over, axis=1))[0]
    if rows.size == 0:
        return
    i = int(rows[0])
    j = int(np.nonzero(over[i])[0][0])
    ratio = mag / np.where(limit > 0, limit, np.finfo(float).tiny)
    pi, pj = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
    raise SimulationAssertionError(
        f"{label} has a spike: at {_fmt_t(t[i])} {col_labels[j]} is {_fmt(data[i, j])}, "
        f"|value| above the limit {_fmt(limit[j])}; peak {_fmt(data[pi, pj])} in "
        f"{col_labels[pj]} at {_fmt_t(t[pi])} ({rows.size} of {t.size} samples over)"
    )


def assert_lyapunov_decreasing(V_t, V, bound: float = 0.0, tolerance: float = 1e-9) -> None:
    """Assert that a Lyapunov function's samples never increase outside ``{V <= bound}``.

    Between consecutive samples ``k`` and ``k+1`` an increase ``V[k+1] - V[k] > tolerance``
    is a violation when ``V[k+1] > bound``: V may wander inside the bound region (ultimate
    boundedness, numerical noise near zero) but not grow outside it, nor leave it.

    Parameters
    ----------
    V_t
        Sample times (k,).
    V
        Values (k,), e.g. from :func:`diagrams.analysis.lyapunov_along`.
    bound
        Size of the region where increases are allowed (0: V must never increase).
    tolerance
        Absolute increase tolerated per step (for a relative one pass e.g. ``1e-9 * V[0]``).

    Raises
    ------
    SimulationAssertionError
        The message gives the first time V increased outside the bound and by how much, the
        number of such steps and the largest increase. Non-finite V also fails.
    ValueError
        Mismatched or non-1-D inputs, negative ``tolerance``.
    """
    __tracebackhide__ = True
    t = np.asarray(V_t, float).reshape(-1)
    v = np.asarray(V, float)
    if v.ndim != 1:
        v = v.reshape(-1) if v.size == t.size else v
    if v.ndim != 1 or v.size != t.size:
        raise ValueError(f"V_t, V: expected two 1-D arrays of equal length, got "
                         f"{np.shape(V_t)} and {np.shape(V)}")
    if not tolerance >= 0:
        raise ValueError(f"tolerance: expected >= 0, got {tolerance!r}")
    if v.size == 0:
        raise SimulationAssertionError("V has no samples; nothing to check")
    nonfinite = np.nonzero(~np.isfinite(v))[0]
    if nonfinite.size:
        k = int(nonfinite[0])
        raise SimulationAssertionError(f"V is not finite at {_fmt_t(t[k])}: {v[k]}")
    dv = np.diff(v)
    bad = np.nonzero((dv > tolerance) & (v[1:] > bound))[0]
    if bad.size == 0:
        return
    k = int(bad[0])
    worst = int(bad[np.argmax(dv[bad])])
    region = f" outside the bound V <= {_fmt(bound)}" if bound > 0 else ""
    raise SimulationAssertionError(
        f"V increased{region} at {_fmt_t(t[k + 1])}: from {_fmt(v[k])} at {_fmt_t(t[k])} "
        f"to {_fmt(v[k + 1])}, by {_fmt(dv[k])} (tolerance {_fmt(tolerance)}); "
        f"{bad.size} increasing steps, largest {_fmt(dv[worst])} at {_fmt_t(t[worst + 1])}"
    )


def assert_lyapunov_decreasing_along(
    result: Result,
    lyapunov,
    x0=None,
    bound: float = 0.0,
    tolerance: float = 1e-9,
) -> None:
    """:func:`assert_lyapunov_decreasing` for ``V(x(t) - x0)`` along ``result.state``.

    Parameters
    ----------
    result
        A result of ``simulate(..., record_state_period>0)`` (``result.state`` is the
        diagram's whole continuous state).
    lyapunov
        A :class:`~diagrams.analysis.Lyapunov` (anything with ``V(x)`` and ``P``).
    x0
        Operating point (e.g. ``Linearization.x0``); default zero.
    bound, tolerance
        As for :func:`assert_lyapunov_decreasing`.

    Raises
    ------
    ValueError
        The result has no recorded state, or its width does not match ``P``.
    SimulationAssertionError
        V increases outside the bound.
    """
    __tracebackhide__ = True
    state = getattr(result, "state", None)
    if state is None or len(state.t) == 0:
        raise ValueError(
            "result has no recorded state: run simulate(..., record_state_period>0) to "
            "record the diagram's continuous state for a Lyapunov check"
        )
    data = np.atleast_2d(np.asarray(state.data, float))
    n = np.shape(lyapunov.P)[0]
    if data.shape[1] != n:
        raise ValueError(f"lyapunov: P is {n}x{n} but the recorded state has {data.shape[1]} "
                         "entries")
    if x0 is not None and np.size(x0) != n:
        raise ValueError(f"x0: expected {n} entries, got {np.size(x0)}")
    assert_lyapunov_decreasing(state.t, lyapunov_along(lyapunov, data, x0), bound, tolerance)


def _fmt_complex(z: complex) -> str:
    if z.imag == 0:
        return _fmt(z.real)
    return f"{z.real:.6g}{z.imag:+.6g}j"


def assert_stable_linearization(linearization, margin: float = 0.0) -> None:
    """Assert the linearisation is exponentially stable with decay rate ``margin`` (1/s).

    Continuous (a square matrix ``A``, or a :class:`~diagrams.analysis.Linearization` with
    ``time == "continuous"``): every eigenvalue has real part ``< -margin``. Discrete (a
    ``Linearization`` of a sampled graph, period ``T``): every eigenvalue has modulus
    ``< exp(-margin T)``.

    Parameters
    ----------
    linearization
        A :class:`~diagrams.analysis.Linearization` (or a square matrix ``A``).
    margin
        Required stability margin (>= 0), a decay rate in 1/s.

    Raises
    ------
    SimulationAssertionError
        The message lists the offending eigenvalues (and the linearisation method).
    """
    __tracebackhide__ = True
    discrete = getattr(linearization, "time", "continuous") == "discrete"
    if hasattr(linearization, "eigenvalues"):
        ev = np.asarray(linearization.eigenvalues)
        method = getattr(linearization, "method", None)
    else:
        A = np.asarray(linearization, float)
        if A.ndim != 2 or A.shape[0] != A.shape[1]:
            raise ValueError(f"linearization: expected a Linearization or a square matrix, "
                             f"got shape {A.shape}")
        ev = np.linalg.eigvals(A)
        method = None
    if not margin >= 0:
        raise ValueError(f"margin: expected >= 0, got {margin!r}")
    how = f" (method {method!r})" if method else ""
    if discrete:
        radius = float(np.exp(-margin * linearization.period))
        offending = ev[~(np.abs(ev) < radius)]
        if offending.size == 0:
            return
        offending = offending[np.argsort(-np.abs(offending))]
        raise SimulationAssertionError(
            f"discrete linearisation{how} is not stable with margin {margin:g}: "
            f"{offending.size} of {ev.size} eigenvalues have modulus >= {radius:.6g} "
            f"(period {linearization.period:g} s): "
            f"[{', '.join(_fmt_complex(z) for z in offending)}]"
        )
    offending = ev[~(ev.real < -margin)]
    if offending.size == 0:
        return
    offending = offending[np.argsort(-offending.real)]
    raise SimulationAssertionError(
        f"linearisation{how} is not stable with margin {margin:g}: {offending.size} of "
        f"{ev.size} eigenvalues have real part >= {(-margin if margin else 0.0):g}: "
        f"[{', '.join(_fmt_complex(z) for z in offending)}]"
    )
