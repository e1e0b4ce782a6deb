"""Stability analysis of a block diagram: linearisation, equilibria and Lyapunov functions.

The same Diagram that is simulated is linearised here, so an eigenvalue or a Lyapunov claim
and a time response come from one model.

* :func:`linearize` linearises a closed loop about the state in a context:

  - an all-continuous graph (continuous controller laws, ``period: 0``): ``ẋ ≈ A (x − x0)``
    by Drake's ``Linearize`` (automatic differentiation through the whole graph, after
    ``ToAutoDiffXd``) or, when a block is float-only (SVD-based damping schedules, Python
    blocks without scalar conversion), by central finite differences of the diagram's own
    time derivatives; ``method="autodiff"`` and ``method="finite_difference"`` force one
    (compare them to check a block's derivatives);
  - an all-discrete graph with one sample period (e.g. a sampled CLIK loop, whose arm is a
    discrete integrator): ``x⁺ ≈ x0⁺ + A (x − x0)``, the Jacobian of one period's update of
    the whole discrete state (every group of every block, in the order of the context's
    groups), by AutoDiff or central finite differences of the diagram's
    ``EvalUniquePeriodicDiscreteUpdate`` (Drake's ``Linearize`` takes a single discrete
    group only; the project's sampled blocks hold each output in a group of its own);
  - a sampled block in a graph with continuous state (a sampled controller on a continuous
    plant) is refused with an error naming the sampled blocks and their periods: Drake
    linearises neither mixed form, and the loop to analyse is the continuous one (each
    block's period 0: a scenario's ``controller.period: 0`` where its family allows it);
  - a discrete ``MultibodyPlant`` (``simulation.plant_time_step`` > 0) is refused too,
    naming the plant and its step (:func:`time_domain`): the loop to analyse has the
    continuous plant.

  It checks that its point is an equilibrium: the residual (``max |ẋ|``, or ``max |x⁺ − x|``
  over the entries the motion moves for a discrete graph, :func:`moved_entries`) is part
  of the result, and a point off equilibrium warns
  (:class:`NotAnEquilibriumWarning`, the default), raises (``equilibrium="require"``) or is
  first moved to an equilibrium (``equilibrium="find"``, :func:`find_equilibrium`).
* :func:`find_equilibrium` optionally settles the loop by simulation, then solves ``ẋ = 0``
  (or ``x⁺ = x``) by damped Newton steps on the linearisation.
* :func:`lyapunov` solves ``AᵀP + PA = −Q`` with Drake's ``RealContinuousLyapunovEquation``.
* :func:`lyapunov_along` evaluates ``V(x) = (x − x₀)ᵀ P (x − x₀)`` along a recorded
  trajectory (a :class:`~diagrams.simulation.Result` of ``simulate(...,
  record_state_period > 0)``).
"""

from __future__ import annotations

import dataclasses as dc
import warnings
from typing import List, Optional, Tuple

import numpy as np
from pydrake.autodiffutils import InitializeAutoDiff
from pydrake.math import RealContinuousLyapunovEquation
from pydrake.multibody.plant import MultibodyPlant_
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import InputPortSelection, OutputPortSelection
from pydrake.systems.primitives import Linearize

from systems.common.validation import symmetric_positive_definite

METHODS = ("auto", "autodiff", "finite_difference")
#: What :func:`linearize` does when its point is not an equilibrium (residual above
#: ``tolerance``): warn, raise, say nothing, or move to an equilibrium first.
EQUILIBRIUM_POLICIES = ("warn", "require", "ignore", "find")
#: The kinds of linearisation: ``ẋ = A x`` or ``x⁺ = A x`` (one sample period).
TIME_DOMAINS = ("continuous", "discrete")


class NotAnEquilibriumWarning(UserWarning):
    """:func:`linearize` was asked for a point that is not an equilibrium."""


class Stability:
    """Whether a :class:`Linearization` is exponentially stable, usable both ways:
    ``if lin.is_stable:`` (no margin) and ``lin.is_stable(margin=0.5)`` (a ``bool``).

    Continuous: every eigenvalue has real part ``< −margin``. Discrete (period ``T``):
    every eigenvalue has modulus ``< exp(−margin·T)``, the same decay rate per second.
    Use ``bool(lin.is_stable)`` where a real ``bool`` is needed (``is True``, JSON).
    """

    __slots__ = ("_linearization",)

    def __init__(self, linearization: "Linearization"):
        self._linearization = linearization

    def __call__(self, margin: float = 0.0) -> bool:
        if not (np.isfinite(margin) and margin >= 0):
            raise ValueError(f"margin: expected a decay rate >= 0 (1/s), got {margin!r}")
        lin = self._linearization
        ev = lin.eigenvalues
        if lin.time == "discrete":
            return bool(np.all(np.abs(ev) < np.exp(-margin * lin.period)))
        return bool(np.all(ev.real < -margin))

    def __bool__(self) -> bool:
        return self()

    def __eq__(self, other):
        if isinstance(other, (bool, np.bool_)):
            return bool(self) == bool(other)
        return NotImplemented

    __hash__ = None

    def __repr__(self) -> str:
        return repr(bool(self))


@dc.dataclass
class Linearization:
    """The linearised loop about the operating point ``x0``.

    ``time == "continuous"``: ``ẋ ≈ A (x − x0)`` (``x`` the diagram's continuous state);
    ``"discrete"``: ``x⁺ ≈ x0⁺ + A (x − x0)`` over one sample ``period`` (``x`` the whole
    discrete state, the context's groups in order). ``method`` says how ``A`` was computed
    (``autodiff`` or ``finite_difference``); ``residual`` is how far ``x0`` is from an
    equilibrium (``max |ẋ|``, or ``max |x0⁺ − x0|`` over :func:`moved_entries`; ``nan``
    when not computed).
    """

    A: np.ndarray
    x0: np.ndarray
    method: str
    time: str = "continuous"
    period: float = 0.0
    residual: float = float("nan")

    @property
    def eigenvalues(self) -> np.ndarray:
        ev = np.linalg.eigvals(self.A)
        return ev[np.lexsort((ev.imag, ev.real))]

    @property
    def is_stable(self) -> Stability:
        """Truthy when exponentially stable; call it with a ``margin`` (decay rate, 1/s)."""
        return Stability(self)


# --------------------------------------------------------------------------------------------
# What kind of graph
# --------------------------------------------------------------------------------------------


def leaf_systems(diagram) -> list:
    """Every leaf system of ``diagram`` (sub-diagrams searched recursively)."""
    out = []
    for system in diagram.GetSystems():
        if hasattr(system, "GetSystems"):
            out.extend(leaf_systems(system))
        else:
            out.append(system)
    return out


def sampled_blocks(diagram) -> List[Tuple[str, str, Optional[float]]]:
    """``(name, type, period)`` of every block of ``diagram`` with discrete state; the
    period (s) of its periodic update, ``None`` when it has none or several."""
    context = diagram.CreateDefaultContext()
    found = []
    for system in leaf_systems(diagram):
        sub = system.GetMyContextFromRoot(context)
        size = sum(sub.get_discrete_state(i).size()
                   for i in range(sub.num_discrete_state_groups()))
        if not size:
            continue
        attribute = system.GetUniquePeriodicDiscreteUpdateAttribute()
        period = attribute.period_sec() if attribute is not None else None
        found.append((system.get_name(), type(system).__name__.split("_")[0], period))
    return found


def _describe(blocks) -> str:
    return ", ".join(f"{name} ({kind}, " + (f"period {period:g} s)" if period is not None
                                             else "no single period)")
                     for name, kind, period in blocks)


def discrete_state(context) -> np.ndarray:
    """The whole discrete state of ``context``: its groups joined in order."""
    groups = [context.get_discrete_state(i).value() for i in
              range(context.num_discrete_state_groups())]
    return np.concatenate(groups) if groups else np.zeros(0)


def set_discrete_state(context, x) -> None:
    """Set every discrete group of ``context`` from ``x`` (the layout of
    :func:`discrete_state`)."""
    start = 0
    for i in range(context.num_discrete_state_groups()):
        size = context.get_discrete_state(i).size()
        context.SetDiscreteState(i, np.asarray(x[start:start + size]))
        start += size


def discrete_plants(diagram) -> List[Tuple[str, float]]:
    """``(name, time_step)`` of every discrete ``MultibodyPlant`` in ``diagram``."""
    return [(system.get_name(), float(system.time_step())) for system in leaf_systems(diagram)
            if isinstance(system, MultibodyPlant_[float]) and system.time_step() > 0]


def time_domain(diagram, context) -> str:
    """``"continuous"`` or ``"discrete"``: which linearisation ``diagram`` admits at
    ``context``; otherwise a ``ValueError`` that says why and what to do.

    A discrete ``MultibodyPlant`` (a scenario's ``simulation.plant_time_step`` > 0) is
    refused: its step is a numerical scheme of the arm (implicit damping, joint limits
    kept, the controller's samples moved one plant step), not the arm the stability
    claims are about; and Drake steps it by an unrestricted update, which the discrete
    linearisation here (``EvalUniquePeriodicDiscreteUpdate``) does not see. The loop to
    analyse is built with the continuous plant."""
    plants = discrete_plants(diagram)
    if plants:
        listed = ", ".join(f"{name} (time_step {step:g} s)" for name, step in plants)
        raise ValueError(
            f"diagram: has a discrete MultibodyPlant ({listed}); the analysis linearises the "
            "loop with the continuous plant: build it with plant_time_step 0 (in a "
            "scenario, simulation.plant_time_step: 0, the default)")
    if context.num_abstract_states():
        raise ValueError("diagram: has abstract states (a block keeps a Python object as "
                         "state); it cannot be linearised")
    continuous = context.num_continuous_states()
    discrete = discrete_state(context).size
    if continuous and discrete:
        blocks = sampled_blocks(diagram)
        raise ValueError(
            f"diagram: has discrete states (sampled blocks: {_describe(blocks)}) beside "
            f"{continuous} continuous states; Drake linearises an all-continuous or an "
            "all-discrete graph, not a sampled controller on a continuous plant. Linearise "
            "the continuous loop: build it with each sampled block's period 0 (in a "
            "scenario, controller.period: 0, where the family's law has a continuous form)")
    if discrete:
        if diagram.GetUniquePeriodicDiscreteUpdateAttribute() is None:
            raise ValueError(
                "diagram: its discrete blocks do not share one sample period and offset "
                f"({_describe(sampled_blocks(diagram))}); a discrete linearisation needs one")
        return "discrete"
    if not continuous:
        raise ValueError("diagram: has no state to linearise")
    return "continuous"


def _check_inputs(diagram, context) -> None:
    for i in range(diagram.num_input_ports()):
        port = diagram.get_input_port(i)
        if not port.HasValue(context):
            raise ValueError(
                f"context: the diagram's input port {port.get_name()!r} has no value; fix it "
                "at its operating value first (diagram.GetInputPort(name).FixValue(context, "
                "value))")


# --------------------------------------------------------------------------------------------
# The maps: ẋ = f(x) or x⁺ = g(x)
# --------------------------------------------------------------------------------------------


def _state_map(diagram, context, time: str):
    """``(x0, F)``: the state and ``F(x)`` = ``ẋ`` (continuous) or ``x⁺`` (discrete), each
    evaluated on a private copy of ``context``."""
    work = context.Clone()
    if time == "continuous":
        derivatives = diagram.AllocateTimeDerivatives()

        def f(x):
            work.SetContinuousState(x)
            diagram.CalcTimeDerivatives(work, derivatives)
            return derivatives.CopyToVector()

        return context.get_continuous_state_vector().CopyToVector(), f

    def g(x):
        set_discrete_state(work, x)
        update = diagram.EvalUniquePeriodicDiscreteUpdate(work)
        return np.concatenate([np.array(update.value(i), float)
                               for i in range(update.num_groups())])

    return discrete_state(context), g


def moved_entries(lin: "Linearization") -> np.ndarray:
    """Which entries of the state the loop's motion moves: all of a continuous state; of a
    discrete one, the entries whose update depends on the state (a nonzero row of ``A``).
    An entry that no state moves (a block's sample clock, a sampled input: a function of
    time and inputs alone) cannot rest at an equilibrium and is left out of the residual."""
    if lin.time == "continuous":
        return np.ones(lin.x0.size, bool)
    return np.any(lin.A != 0, axis=1)


def residual(diagram, context, method: str = "auto", step: float = 1e-6) -> float:
    """How far the state of ``context`` is from an equilibrium of ``diagram``: ``max |ẋ|``
    (continuous) or ``max |x⁺ − x|`` over one sample of the entries the motion moves
    (discrete, :func:`moved_entries`)."""
    return linearize(diagram, context, method, step, equilibrium="ignore").residual


def _gap(F, x0, time: str, moved) -> np.ndarray:
    value = F(x0) - (x0 if time == "discrete" else 0.0)
    return value[moved]


def _period(diagram, time: str) -> float:
    if time == "continuous":
        return 0.0
    return float(diagram.GetUniquePeriodicDiscreteUpdateAttribute().period_sec())


def linearize_autodiff(diagram, context) -> Linearization:
    """The Jacobian by automatic differentiation (the diagram converted to AutoDiffXd):
    Drake's ``Linearize`` for a continuous graph, one period's update for a discrete one.
    No equilibrium check."""
    time = time_domain(diagram, context)
    if time == "continuous":
        linear = Linearize(
            diagram,
            context,
            input_port_index=InputPortSelection.kNoInput,
            output_port_index=OutputPortSelection.kNoOutput,
            equilibrium_check_tolerance=float("inf"),
        )
        x0 = context.get_continuous_state_vector().CopyToVector()
        return Linearization(A=np.array(linear.A()), x0=x0, method="autodiff")
    ad = diagram.ToAutoDiffXd()
    ad_context = ad.CreateDefaultContext()
    ad_context.SetTimeStateAndParametersFrom(context)
    if diagram.num_input_ports():
        ad.FixInputPortsFrom(diagram, context, ad_context)
    x0 = discrete_state(context)
    set_discrete_state(ad_context, InitializeAutoDiff(x0).reshape(-1))
    update = ad.EvalUniquePeriodicDiscreteUpdate(ad_context)
    values = np.concatenate([update.value(i).reshape(-1) for i in range(update.num_groups())])
    A = np.zeros((x0.size, x0.size))
    for row, value in enumerate(values):  # an entry that no state moves has no derivatives
        derivative = value.derivatives()
        A[row, :derivative.size] = derivative
    return Linearization(A=np.asarray(A, float), x0=x0, method="autodiff", time="discrete",
                         period=_period(diagram, time))


def linearize_finite_difference(diagram, context, step: float = 1e-6) -> Linearization:
    """Central differences of the diagram's time derivatives (continuous) or of one
    period's discrete update (discrete), column by column; no equilibrium check."""
    if not (np.isfinite(step) and step > 0):
        raise ValueError(f"step: expected a finite step > 0, got {step!r}")
    time = time_domain(diagram, context)
    x0, F = _state_map(diagram, context, time)
    if not np.all(np.isfinite(x0)):
        bad = np.flatnonzero(~np.isfinite(x0))
        raise ValueError(f"context: state entries {bad.tolist()} are not finite (a block not "
                         "initialised yet?); linearise at a state reached by a run")
    n = x0.size
    A = np.zeros((n, n))
    for j in range(n):
        h = step * max(1.0, abs(x0[j]))
        xp, xm = x0.copy(), x0.copy()
        xp[j] += h
        xm[j] -= h
        A[:, j] = (F(xp) - F(xm)) / (2 * h)
    return Linearization(A=A, x0=x0, method="finite_difference", time=time,
                         period=_period(diagram, time))


def _jacobian(diagram, context, method: str, step: float) -> Linearization:
    if method == "finite_difference":
        return linearize_finite_difference(diagram, context, step)
    try:
        return linearize_autodiff(diagram, context)
    except (RuntimeError, TypeError) as exc:
        if method == "autodiff":
            raise RuntimeError(f"diagram: AutoDiff linearisation failed: {exc}") from exc
        return linearize_finite_difference(diagram, context, step)


def linearize(diagram, context=None, method: str = "auto", step: float = 1e-6, *,
              equilibrium: str = "warn", tolerance: float = 1e-6,
              settle_s: float = 0.0) -> Linearization:
    """Linearise the closed-loop ``diagram`` about the state in ``context`` (default: the
    diagram's default context).

    ``method``: ``"autodiff"`` (fails for float-only blocks), ``"finite_difference"``
    (central differences with relative ``step``), or ``"auto"`` (AutoDiff when every block
    supports it, else finite differences; the result records which was used).

    The graph decides the kind (:data:`TIME_DOMAINS`, see the module docstring): an
    all-continuous graph gives ``ẋ ≈ A (x − x0)``, an all-discrete graph with one sample
    period the one-period map ``x⁺ ≈ x0⁺ + A (x − x0)``; a sampled block on a continuous
    plant raises a ``ValueError`` naming the sampled blocks and their periods.

    ``equilibrium`` (:data:`EQUILIBRIUM_POLICIES`): what to do when the point's residual
    (``max |ẋ|`` or ``max |x⁺ − x|``, kept in ``Linearization.residual``) exceeds
    ``tolerance``: ``"warn"`` (a :class:`NotAnEquilibriumWarning`, then linearise there),
    ``"require"`` (``ValueError``), ``"ignore"``, or ``"find"`` (first move to an
    equilibrium with :func:`find_equilibrium`, settling ``settle_s`` s by simulation
    before the Newton steps; ``ValueError`` when none is found).
    """
    if method not in METHODS:
        raise ValueError(f"method: expected one of {list(METHODS)}, got {method!r}")
    if equilibrium not in EQUILIBRIUM_POLICIES:
        raise ValueError(f"equilibrium: expected one of {list(EQUILIBRIUM_POLICIES)}, got "
                         f"{equilibrium!r}")
    if not (np.isfinite(tolerance) and tolerance > 0):
        raise ValueError(f"tolerance: expected a residual > 0, got {tolerance!r}")
    context = context if context is not None else diagram.CreateDefaultContext()
    _check_inputs(diagram, context)
    time = time_domain(diagram, context)
    if equilibrium == "find":
        context = find_equilibrium(diagram, context, settle_s=settle_s, tolerance=tolerance,
                                   method=method, step=step)
    elif settle_s:
        raise ValueError("settle_s: only used with equilibrium='find'")
    lin = _jacobian(diagram, context, method, step)
    _, F = _state_map(diagram, context, time)
    gap = _gap(F, lin.x0, time, moved_entries(lin))
    lin.residual = float(np.max(np.abs(gap))) if gap.size else 0.0
    what = "max |x⁺ − x|" if time == "discrete" else "max |ẋ|"
    if lin.residual > tolerance and equilibrium in ("warn", "require"):
        message = (f"context: the point is not an equilibrium ({what} = {lin.residual:.3g} > "
                   f"tolerance {tolerance:g}); the linearisation describes the motion through "
                   "it, not the loop's stability about a rest point. Pass equilibrium='find' "
                   "(or find_equilibrium(diagram, context)) to linearise at an equilibrium")
        if equilibrium == "require":
            raise ValueError(message)
        warnings.warn(message, NotAnEquilibriumWarning, stacklevel=2)
    return lin


def find_equilibrium(diagram, context=None, *, settle_s: float = 0.0, tolerance: float = 1e-9,
                     max_iterations: int = 30, method: str = "auto", step: float = 1e-6):
    """A copy of ``context`` whose state is an equilibrium of ``diagram`` near its own:
    ``ẋ = 0`` (continuous) or ``x⁺ = x`` (discrete) to ``max`` residual ``tolerance``.

    First, when ``settle_s > 0``, the loop is simulated that long from the point (as a run
    would: initialization events, then the motion), which brings a stable loop close to its
    rest point; then damped Newton steps solve the residual with the linearisation's
    Jacobian (least squares where it is singular: an equilibrium that is not isolated,
    such as a converged adaptive estimate, gives the nearest one). Raises ``ValueError``
    when the residual does not reach ``tolerance`` within ``max_iterations`` steps.
    """
    if not (np.isfinite(settle_s) and settle_s >= 0):
        raise ValueError(f"settle_s: expected a time >= 0 s, got {settle_s!r}")
    if not (np.isfinite(tolerance) and tolerance > 0):
        raise ValueError(f"tolerance: expected a residual > 0, got {tolerance!r}")
    context = (context if context is not None else diagram.CreateDefaultContext()).Clone()
    _check_inputs(diagram, context)
    if settle_s > 0:
        simulator = Simulator(diagram, context)
        simulator.AdvanceTo(context.get_time() + settle_s)
        context = simulator.get_context().Clone()
    time = time_domain(diagram, context)
    x, F = _state_map(diagram, context, time)

    def put(state):
        if time == "continuous":
            context.SetContinuousState(state)
        else:
            set_discrete_state(context, state)

    lin = _jacobian(diagram, context, method, step)
    moved = moved_entries(lin)  # the entries solved for; the others are kept

    def G(state):
        return _gap(F, state, time, moved)

    g = G(x)
    for _ in range(max_iterations):
        if not g.size or np.max(np.abs(g)) <= tolerance:
            break
        J = lin.A - (np.eye(x.size) if time == "discrete" else 0.0)
        delta = np.zeros(x.size)
        delta[moved] = np.linalg.lstsq(J[np.ix_(moved, moved)], -g, rcond=None)[0]
        alpha, norm = 1.0, np.linalg.norm(g)
        while alpha > 1e-4:  # backtrack until the residual falls
            trial = x + alpha * delta
            g_trial = G(trial)
            if np.all(np.isfinite(g_trial)) and np.linalg.norm(g_trial) < norm:
                break
            alpha /= 2
        else:
            break
        x, g = trial, g_trial
        put(x)
        lin = _jacobian(diagram, context, method, step)
    gap = float(np.max(np.abs(g))) if g.size else 0.0
    if not gap <= tolerance:
        hint = "" if settle_s else "; settle first (settle_s=...) or start nearer one"
        raise ValueError(f"context: no equilibrium found from this point (residual {gap:.3g} "
                         f"after Newton steps, tolerance {tolerance:g}){hint}")
    put(x)
    return context


# --------------------------------------------------------------------------------------------
# Lyapunov
# --------------------------------------------------------------------------------------------


@dc.dataclass
class Lyapunov:
    """``P`` with ``AᵀP + PA = −Q`` and ``V(x) = xᵀ P x``."""

    A: np.ndarray
    Q: np.ndarray
    P: np.ndarray

    @property
    def P_eigenvalues(self) -> np.ndarray:
        return np.linalg.eigvalsh(0.5 * (self.P + self.P.T))

    def V(self, x) -> np.ndarray:
        """``xᵀ P x`` for one state (n,) or row-wise for a trajectory (k, n)."""
        x = np.atleast_2d(np.asarray(x, float))
        v = np.einsum("ki,ij,kj->k", x, self.P, x)
        return v if v.size > 1 else v[0]

    def Vdot(self, x) -> np.ndarray:
        """``d/dt V = xᵀ (AᵀP + PA) x = −xᵀ Q x`` along the linear model."""
        x = np.atleast_2d(np.asarray(x, float))
        return -np.einsum("ki,ij,kj->k", x, self.Q, x)


def lyapunov(A, Q=None) -> Lyapunov:
    """Solve ``AᵀP + PA = −Q`` (``Q`` default ``I``) for a Hurwitz ``A`` (a continuous
    linearisation: pass ``Linearization.A``).

    Raises ``ValueError`` if ``A`` is not square and Hurwitz or ``Q`` is not symmetric
    positive definite.
    """
    if isinstance(A, Linearization):
        if A.time != "continuous":
            raise ValueError("A: a discrete linearisation; lyapunov solves the continuous "
                             "equation AᵀP + PA = −Q")
        A = A.A
    A = np.asarray(A, float)
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ValueError(f"A: expected a square matrix, got shape {A.shape}")
    n = A.shape[0]
    Q = symmetric_positive_definite("Q", np.eye(n) if Q is None else Q, n)
    worst = float(np.max(np.linalg.eigvals(A).real))
    if worst >= 0:
        raise ValueError(f"A: expected a Hurwitz matrix, an eigenvalue has real part {worst:g}")
    P = RealContinuousLyapunovEquation(A, Q)
    return Lyapunov(A=A, Q=Q, P=0.5 * (P + P.T))


def lyapunov_along(lyap: Lyapunov, states, x0: Optional[np.ndarray] = None) -> np.ndarray:
    """``V(x(t) − x0)`` for each recorded state.

    ``states``: a :class:`~diagrams.simulation.Result` (its ``state``, recorded by
    ``simulate(..., record_state_period > 0)``), a :class:`~diagrams.simulation.Signal`, or
    an array (k, n). A run without recorded state raises a ``ValueError`` that says how to
    record it.
    """
    if hasattr(states, "signals") and hasattr(states, "status"):  # a Result
        states = states.state
    if states is not None and hasattr(states, "data") and hasattr(states, "t"):  # a Signal
        states = states.data
    if states is None or np.size(states) == 0:
        raise ValueError(
            "states: the run has no recorded state; simulate with record_state_period > 0, "
            "e.g. simulate(diagram, duration, context, record_state_period=0.005), and pass "
            "the result (or result.state)")
    states = np.atleast_2d(np.asarray(states, float))
    n = np.shape(lyap.P)[0]
    if states.shape[1] != n:
        raise ValueError(f"states: {states.shape[1]} entries per state, but P is {n}x{n}")
    dx = states - (0.0 if x0 is None else np.asarray(x0, float))
    return np.atleast_1d(lyap.V(dx))
