"""Closed-loop inverse kinematics (CLIK) and resolved-rate control as Drake blocks.

Sciavicco & Siciliano (1987); Chiaverini, Sciavicco & Siciliano (1991).  From the task
error of the end-effector frame E of a *model* plant,

.. math::

    e(q) = \\begin{bmatrix} e_o(R_d, R(q)) \\\\ p_d - p(q) \\end{bmatrix}_{\\text{rows}},
    \\tag{1}

(rows of ``[ω; v]`` selected by ``task``, :data:`systems.common.kinematics.TASK_ROWS`;
``e_o`` the :func:`systems.common.kinematics.orientation_error` of kind ``orientation_error``,
default ``"angle_axis"``), the joint rate is obtained by an inverse strategy
(:mod:`systems.singularity_robust.kernels`: pseudoinverse, damped least squares, modified pseudoinverse, …)
applied to the Jacobian ``J(q)`` (:func:`systems.common.kinematics.jacobian`, same rows):

.. math::

    \\dot q = J^{\\#}(q)\\,\\bigl(v_d + K e(q)\\bigr),   \\tag{2}

with ``v_d`` the task rows of ``desired_twist`` (feedforward; zero when that input is not
connected) and ``K`` a symmetric positive-definite gain (1/s).  For a strategy with
``uses_error_gain`` (the Jacobian transpose) the strategy receives the error ``e`` itself
and applies its own gain,

.. math::

    \\dot q = J^T(q)\\,K\\,e(q),   \\tag{3}

with no feedforward (eq. 6 of Chiaverini et al.: ``desired_twist`` and the block's ``K``
are then unused; ``½ eᵀ K e`` is a Lyapunov function for a constant target).

For the square nonsingular case with (2), an angle-axis orientation error and ``K = k I``,
``d/dt ½|e|² = −k|e|² + eᵀ(V_d − v_d)`` where ``V_d`` is the true rate of the reference
(the world-frame angle-axis error satisfies ``eᵀ ė_o = eᵀ(ω_d − ω)`` exactly), so
``|e(t)| ≤ max(|e(0)|, sup|V_d − v_d| / k)``: zero error growth with the feedforward,
a lag ≤ ``sup|V_d| / k`` without it.

:class:`ClosedLoopInverseKinematics`
    Integrates (2)/(3) in its own state ``q``: continuous (``period = 0``,
    ``q̇`` the time derivative of the state) or discrete (``period = T > 0``:
    ``q_{k+1} = q_k + T q̇_k``, the discrete CLIK; stable for (2) when
    ``T λ_max(K) < 2``, since ``J J^# ≼ I`` for the pseudoinverse and DLS).
:class:`ClosedLoopInverseKinematicsBank` (:class:`StrategyBank` inside)
    The sampled :class:`ClosedLoopInverseKinematics` of several strategies along one
    reference, all updated in one periodic event of one block: per sample the reference
    is read once, each configuration's pose and Jacobian are evaluated once, each
    strategy solves once, and the whole state (one discrete group) is written once; one
    output port ``<label>.<signal>`` per strategy and signal. What it computes and logs
    is bit for bit what one :class:`ClosedLoopInverseKinematics` per strategy computes
    and logs (tested); it costs a fraction of their per-sample overhead (the comparison
    of ``diagrams.experiments.singularity_robust`` uses it).
:class:`ResolvedRateController`
    The same law as a controller of a plant whose measured state ``[q; v]`` is an input;
    its ``commanded_velocity`` feeds a joint-velocity servo (e.g. ``τ = K_v (q̇_c − v)``
    + gravity) or a kinematic plant.

Both blocks are float only (the strategies use an SVD), validate every argument at
construction (:class:`~systems.common.validation.ParameterError` naming it), evaluate the law once
per context (continuous) or once per sample (sampled, all outputs held), and evaluate the
kinematics on their own model plant in two scratch Contexts of it, cache entries of the
block (:func:`systems.common.scratch.declare_workspace`, one pair per Context of the block): one
for the current ``q`` and a second one behind the strategy's ``jacobian_at(q) -> J``
(other configurations, e.g. for the modified pseudoinverse), so the current one is never
disturbed and two Contexts of one diagram share nothing.

``sigma_min`` is the strategy's ``σ_min(J)`` when it computed one, otherwise one SVD of
``J`` by the block.
"""

import dataclasses as dc
import functools
import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import (
    BasicVector,
    Diagram,
    DiagramBuilder,
    EventStatus,
    LeafSystem,
    ValueProducer,
)
from pydrake.systems.primitives import Demultiplexer

from systems.common.kinematics import (
    ORIENTATION_ERRORS,
    POSE_VECTOR_SIZE,
    check_frame,
    desired_pose_error,
    float_pose_errors,
    jacobian,
    task_rows,
)
from systems.common.linalg import singular_values
from systems.common.sampling import (check_period, declare_integrated_samples,
                                     declare_law_outputs, declare_samples)
from systems.common.scratch import declare_workspace
from systems.common.validation import (
    ParameterError,
    as_finite_vector,
    one_of,
    record_or_fields,
    symmetric_positive_definite,
)
from systems.singularity_robust.kernels import StrategyParams, make_strategy

__all__ = ["ClikParams", "ClosedLoopInverseKinematics", "ResolvedRateController",
           "TaskRateLaw", "StrategyBank", "ClosedLoopInverseKinematicsBank", "BANK_SIGNALS"]


@dc.dataclass(frozen=True)
class ClikParams:
    """The parameters of the CLIK law (1)-(3) and of its sampling, checked once, on
    construction: what :class:`TaskRateLaw` and every block of this module take.

    ``task``: the rows of ``[ω; v]`` (a name of :data:`systems.common.kinematics.TASK_ROWS`,
    or from Python a sequence of row indices), m of them; ``orientation_error``: a name
    of :data:`systems.common.kinematics.ORIENTATION_ERRORS`; ``K``: the error gain of (2),
    symmetric positive definite m×m (1/s): a number means ``k I``, from Python also a
    vector (a diagonal) or a matrix (unused by a strategy with its own gain, eq. 3);
    ``period``: 0 = continuous, ``T > 0`` = sampled every ``T`` s
    (:class:`StrategyBank` needs ``T > 0``). The defaults (``K = 10`` 1/s, continuous)
    are choices of ours, configurable.

    The scenario's ``!DifferentialIk`` controller is this record plus the strategies and
    the line: its YAML keys ``task``, ``orientation_error``, ``K``, ``period`` are these
    fields.
    """

    task: str = "full"
    orientation_error: str = "angle_axis"
    K: float = 10.0
    period: float = 0.0

    def __post_init__(self):
        self.rows()
        one_of("orientation_error", self.orientation_error, ORIENTATION_ERRORS)
        self.gain_matrix()
        check_period(self.period)

    def rows(self) -> tuple:
        """The task's row indices (:func:`systems.common.kinematics.task_rows`)."""
        try:
            return task_rows(self.task)
        except ParameterError as exc:
            raise ParameterError("task", exc.detail) from None

    def gain_matrix(self) -> np.ndarray:
        """``K`` as the symmetric positive-definite m×m matrix of the task's m rows."""
        return symmetric_positive_definite("K", self.K, len(self.rows()))


def _strategy(entry, name: str):
    """The inverse strategy of ``entry``: a :class:`~systems.singularity_robust.kernels.StrategyParams`
    record (built by :func:`~systems.singularity_robust.kernels.make_strategy`, its errors
    named ``<name>.<field>``) or a strategy object itself."""
    if isinstance(entry, StrategyParams):
        try:
            return make_strategy(entry)
        except ParameterError as exc:
            raise ParameterError(f"{name}.{exc.parameter}", exc.detail) from None
    _check_strategy_callable(entry, name)
    return entry


def _check_strategy_callable(strategy, name: str) -> None:
    if not callable(getattr(strategy, "solve", None)):
        raise ParameterError(
            name, "expected an inverse strategy with a solve(J, xdot, q, "
            f"jacobian_at=None) method (systems.singularity_robust.kernels.make_strategy), got {strategy!r}")


def _check_strategy_gain(strategy, m: int, name: str) -> bool:
    """Whether ``strategy`` applies its own gain (eq. 3); its gain must then fit the m
    task rows."""
    uses_error_gain = bool(getattr(strategy, "uses_error_gain", False))
    if uses_error_gain:
        K_s = getattr(strategy, "K", None)
        if np.ndim(K_s) >= 1 and np.shape(K_s)[0] != m:
            raise ParameterError(
                name, f"the {getattr(strategy, 'name', 'strategy')!r} gain K has "
                f"size {np.shape(K_s)[0]}, the task has {m} rows")
    return uses_error_gain


class TaskRateLaw:
    """The kernel shared by both blocks: eqs. (1)-(3) at a given ``q`` on a model plant.

    ``TaskRateLaw(model_plant, model_context, end_effector, strategy, params)`` (or the
    fields of ``params``, a :class:`ClikParams`, as keywords; its ``period`` is the
    block's, unused here) validates the model arguments and the strategy (see
    :class:`ClosedLoopInverseKinematics`); :meth:`evaluate` returns ``[q̇ (n); e (m);
    damping; σ_min; p_WE (3)]``.

    The kernel computes in Contexts of the model plant its caller passes (``context``,
    ``context_at``): in a block, the block's per-Context scratch from
    :meth:`declare_scratch`, so two Contexts of one diagram share nothing. Called without
    them it computes in the kernel's own pair of model Contexts, which every such caller
    shares: for analysis and tests at one state at a time, not for a block in a diagram
    (a fresh copy per call would cost a Context clone, some 70 µs, per sample).
    """

    def __init__(self, model_plant, model_context, end_effector, strategy, params=None,
                 **fields):
        params = record_or_fields(ClikParams, params, fields)
        if not isinstance(model_plant, MultibodyPlant):
            raise ParameterError(
                "model_plant", f"expected a float MultibodyPlant, got {type(model_plant).__name__}")
        if not model_plant.is_finalized():
            raise ParameterError("model_plant", "the model plant must be finalized")
        n = model_plant.num_positions()
        if model_plant.num_velocities() != n:
            raise ParameterError(
                "model_plant", "needs num_positions == num_velocities "
                f"(got {n} and {model_plant.num_velocities()})")
        try:
            model_plant.ValidateContext(model_context)
        except (RuntimeError, TypeError) as exc:
            raise ParameterError("model_context",
                                 "expected a context of the model plant") from exc
        check_frame(model_plant, end_effector, "end_effector")
        strategy = _strategy(strategy, "strategy")
        rows = params.rows()
        m = len(rows)
        self.K = params.gain_matrix()
        self.uses_error_gain = _check_strategy_gain(strategy, m, "strategy")
        self.params = params
        self.plant = model_plant
        self.n, self.m = n, m
        self.rows = rows
        self.strategy = strategy
        self.orientation_error = params.orientation_error
        self._rows = list(rows)
        d = float(self.K[0, 0])
        self._k = d if np.array_equal(self.K, d * np.eye(m)) else self.K
        self._frame = model_plant.GetFrameByName(end_effector)
        # The model's parameters; copied, never written after construction.
        self.prototype = model_plant.CreateDefaultContext()
        self.prototype.SetTimeStateAndParametersFrom(model_context)
        # the pair of callers that pass none (shared by all of them; see the class doc)
        self._unscoped = (self.prototype.Clone(), self.prototype.Clone())
        self.size = n + m + 5

    def declare_scratch(self, system):
        """Declare on ``system`` (the block using this kernel) the two per-Context scratch
        Contexts of the model (one cache entry); returns ``scratch(context) -> (context,
        context_at)`` for ``system``'s own Context, the pair to pass to :meth:`evaluate`."""
        prototype = self.prototype
        return declare_workspace(system, lambda: (prototype.Clone(), prototype.Clone()),
                                 "model contexts at q and for jacobian_at")

    def jacobian_at(self, q, context=None) -> np.ndarray:
        """``J(q)`` (task rows) in ``context`` (a Context of the model plant; the kernel's
        own second one when ``None``), whose positions it sets to ``q``."""
        context = self._unscoped[1] if context is None else context
        self.plant.SetPositions(context, q)
        return jacobian(self.plant, context, self._frame, self._rows, check=False)


    def error_and_jacobian(self, q, pose_d, context=None):
        """``(e, J, p_WE)`` at ``q`` for the desired 12-vector pose ``pose_d``, computed in
        ``context`` (a Context of the model plant; the kernel's own first one when
        ``None``), whose positions it sets to ``q``."""
        plant, frame = self.plant, self._frame
        pc = self._unscoped[0] if context is None else context
        plant.SetPositions(pc, q)
        X_WE = frame.CalcPoseInWorld(pc)
        e = desired_pose_error(pose_d, X_WE, self._rows, self.orientation_error)
        return e, jacobian(plant, pc, frame, self._rows, check=False), X_WE.translation()

    def evaluate(self, q, pose_d, twist_d=None, context=None, context_at=None) -> np.ndarray:
        """``[q̇; e; damping; σ_min; p_WE]`` at ``q`` (``twist_d``: the full 6-vector
        ``[ω; v]`` or ``None``), computed in the model Contexts ``context`` (at ``q``) and
        ``context_at`` (behind the strategy's ``jacobian_at``); the kernel's own for
        those not given."""
        e, J, p = self.error_and_jacobian(q, pose_d, context)
        if self.uses_error_gain:
            xdot = e  # eq. (3): the strategy applies its own gain, no feedforward
        else:
            xdot = self._k * e if isinstance(self._k, float) else self._k @ e
            if twist_d is not None:
                xdot = xdot + np.asarray(twist_d)[self._rows]
        jacobian_at = (self.jacobian_at if context_at is None
                       else functools.partial(self.jacobian_at, context=context_at))
        solution = self.strategy.solve(J, xdot, q, jacobian_at=jacobian_at)
        sigma_min = float(solution.sigma_min)
        if not np.isfinite(sigma_min):
            sigma_min = float(np.linalg.svd(J, compute_uv=False)[-1])
        out = np.empty(self.size)
        n, m = self.n, self.m
        out[:n] = solution.qdot
        out[n:n + m] = e
        out[n + m] = solution.damping
        out[n + m + 1] = sigma_min
        out[n + m + 2:] = p
        return out


def _law_outputs(n, m):
    return [("qdot", n), ("task_error", m), ("damping", 1), ("sigma_min", 1), ("p_WE", 3)]


class _LawBlock:
    """What every block of this module tells about itself, from its kernel ``_law`` and its
    ``_period``."""

    @property
    def period(self) -> float:
        """The sample period (s); 0 = continuous."""
        return self._period

    @property
    def law(self) -> TaskRateLaw:
        """The kernel (rows, gain, strategy, :meth:`TaskRateLaw.evaluate`); the bank's is
        its first strategy's, which validated the block's arguments."""
        return self._law

    @property
    def params(self) -> ClikParams:
        """The block's record, as given."""
        return self._law.params


class ClosedLoopInverseKinematics(LeafSystem, _LawBlock):
    """Closed-loop inverse kinematics integrator with state ``q`` (float only).

    .. pydrake_system::

        name: ClosedLoopInverseKinematics
        input_ports:
        - desired_pose
        - desired_twist (optional)
        output_ports:
        - q
        - qdot
        - task_error
        - damping
        - sigma_min
        - p_WE

    Parameters
    ----------
    model_plant, model_context
        The model of the arm (finalized float ``MultibodyPlant``, ``num_positions ==
        num_velocities``) and a context holding its parameters (``model.plant``,
        ``model.context`` of :func:`diagrams.robots.make_controller_model`).
    end_effector : str
        Name of the task frame in ``model_plant``.
    strategy
        An inverse strategy (:func:`systems.singularity_robust.kernels.make_strategy`): ``solve(J, xdot, q,
        jacobian_at=None)`` returning ``qdot``, ``damping``, ``sigma_min`` (nan when not
        computed), and ``uses_error_gain``; or its record,
        :class:`~systems.singularity_robust.kernels.StrategyParams`.
    params : ClikParams
        ``task`` (the m rows of ``[ω; v]``), ``K`` (the m×m error gain, 1/s; unused by a
        ``uses_error_gain`` strategy, eq. 3), ``orientation_error`` and ``period`` (0:
        continuous state ``q`` with ``dq/dt = q̇``; ``T > 0``: discrete state updated
        ``q⁺ = q + T q̇`` every ``T`` s); or give its fields as keywords instead
        (``task=..., K=...``), never both.
    q0
        Initial joint positions (n); default: the positions in ``model_context``.  Also
        settable per context with :meth:`set_q` (before ``Simulator.Initialize``).

    Ports
    -----
    ``desired_pose`` (12, :func:`systems.common.kinematics.pose_vector`),
    ``desired_twist`` (6, ``[ω; v]`` in the world frame, optional: zero when not connected;
    the block selects the task rows).  Outputs ``q`` (n, the state), ``qdot`` (n, the rate
    (2)/(3) at the current state or sample), ``task_error`` (m, eq. 1), ``damping`` (1, the
    strategy's), ``sigma_min`` (1), ``p_WE`` (3, the frame's position at ``q``).

    Sampling
        ``period = 0``: the law is one cache entry (one evaluation per context); ``q`` reads
        the continuous state (not direct feedthrough), the other outputs are direct
        feedthrough of the inputs.  ``period = T``: at initialization the law is evaluated
        at ``q_0``; at every later sample ``t_k`` the state steps ``q_k = q_{k-1} + T
        q̇_{k-1}`` and the law is evaluated once at ``(q_k, inputs(t_k))``.  On
        ``[t_k, t_{k+1})`` every output holds the values of sample k (``q`` is ``q_k`` and
        ``qdot`` the rate applied over the interval), none is direct feedthrough.  The
        periodic event Drake also runs at the initial time does not step again.
    """

    def __init__(self, model_plant, model_context, end_effector, strategy, params=None, *,
                 q0=None, **fields):
        super().__init__()
        law = TaskRateLaw(model_plant, model_context, end_effector, strategy,
                          record_or_fields(ClikParams, params, fields))
        self._period = float(law.params.period)
        n, m = law.n, law.m
        if q0 is None:
            q0 = model_plant.GetPositions(model_context)
        q0 = as_finite_vector("q0", q0, n)
        self._law = law
        self._scratch = law.declare_scratch(self)
        self._n, self._m = n, m
        self.desired_pose = self.DeclareVectorInputPort("desired_pose", POSE_VECTOR_SIZE)
        self.desired_twist = self.DeclareVectorInputPort("desired_twist", 6)
        outputs = _law_outputs(n, m)
        offsets = np.cumsum([0] + [size for _, size in outputs])
        slices = [(name, int(size), int(start))
                  for (name, size), start in zip(outputs, offsets[:-1])]

        if self._period == 0.0:
            self._q_index = self.DeclareContinuousState(BasicVector(q0))

            def calc_law(context, value):
                q = context.get_continuous_state_vector().CopyToVector()
                value.set_value(self._evaluate(context, q))

            entry = self.DeclareCacheEntry(
                description="CLIK law (qdot, task_error, damping, sigma_min, p_WE)",
                value_producer=ValueProducer(
                    allocate=lambda: AbstractValue.Make(np.zeros(law.size)), calc=calc_law),
                prerequisites_of_calc={self.all_sources_ticket()},
            )
            self._entry = entry
            self.DeclareVectorOutputPort(
                "q", n, lambda context, output: output.SetFromVector(
                    context.get_continuous_state_vector().CopyToVector()),
                prerequisites_of_calc={self.xc_ticket()})
            for name, size, start in slices:
                def calc(context, output, start=start, stop=start + size):
                    output.SetFromVector(entry.Eval(context)[start:stop])

                self.DeclareVectorOutputPort(name, size, calc,
                                             prerequisites_of_calc={entry.ticket()})
            return

        self._entry = None
        self._q_index = self.DeclareDiscreteState(q0)
        # One discrete state group per held output, each read by a state output port that
        # Drake computes in C++ (a logger's publish calls no Python).
        groups = [(self.DeclareDiscreteState(size), start, start + size)
                  for _, size, start in slices]
        self._qdot_index = groups[0][0]
        qi = self._q_index

        def write(context, discrete_state, q, start):
            discrete_state.get_mutable_vector(qi).SetFromVector(q)
            value = self._evaluate(context, q)
            for index, begin, stop in groups:
                discrete_state.get_mutable_vector(index).SetFromVector(value[begin:stop])

        self._clock_index = declare_integrated_samples(self, qi, self._qdot_index,
                                                       self._period, write)
        self.DeclareStateOutputPort("q", qi)
        for (name, _, _), (index, _, _) in zip(slices, groups):
            self.DeclareStateOutputPort(name, index)

    def _evaluate(self, context, q):
        twist = self.desired_twist.Eval(context) if self.desired_twist.HasValue(context) else None
        return self._law.evaluate(q, self.desired_pose.Eval(context), twist,
                                  *self._scratch(context))

    def DoCalcTimeDerivatives(self, context, derivatives):
        derivatives.get_mutable_vector().SetFromVector(self._entry.Eval(context)[:self._n])

    def set_q(self, context, q) -> None:
        """Set the joint positions of this block's ``context`` (its own, e.g. from
        ``GetMyMutableContextFromRoot``).  Sampled: do it before ``Simulator.Initialize``,
        whose initialization event evaluates the law at the new ``q``."""
        q = as_finite_vector("q", q, self._n)
        if self._period == 0.0:
            context.get_mutable_continuous_state_vector().SetFromVector(q)
        else:
            context.get_mutable_discrete_state(self._q_index).SetFromVector(q)
            context.get_mutable_discrete_state(self._clock_index).SetAtIndex(0, -np.inf)

    def get_q(self, context) -> np.ndarray:
        """The joint positions held in this block's ``context``."""
        if self._period == 0.0:
            return context.get_continuous_state_vector().CopyToVector()
        return context.get_discrete_state(self._q_index).CopyToVector()


class ResolvedRateController(LeafSystem, _LawBlock):
    """Resolved-rate control: the CLIK law (2)/(3) at the measured ``q`` (float only).

    .. pydrake_system::

        name: ResolvedRateController
        input_ports:
        - estimated_state
        - desired_pose
        - desired_twist (optional)
        output_ports:
        - commanded_velocity
        - task_error
        - damping
        - sigma_min
        - p_WE

    Parameters are those of :class:`ClosedLoopInverseKinematics` without ``q0``
    (``params.period`` > 0: zero-order hold, the law runs at initialization and every ``period``
    s; 0: continuous, direct feedthrough, one evaluation per context —
    :func:`systems.common.sampling.declare_law_outputs`).

    Ports
    -----
    ``estimated_state`` (2n, ``[q; v]`` of the plant; only ``q`` is used),
    ``desired_pose`` (12), ``desired_twist`` (6, optional).  Outputs
    ``commanded_velocity`` (n, ``q̇_c``), ``task_error`` (m), ``damping`` (1),
    ``sigma_min`` (1), ``p_WE`` (3, of the model at the measured ``q``).
    """

    def __init__(self, model_plant, model_context, end_effector, strategy, params=None,
                 **fields):
        super().__init__()
        law = TaskRateLaw(model_plant, model_context, end_effector, strategy,
                          record_or_fields(ClikParams, params, fields))
        self._period = float(law.params.period)
        self._law = law
        self._scratch = law.declare_scratch(self)
        n, m = law.n, law.m
        self._n = n
        self.estimated_state = self.DeclareVectorInputPort("estimated_state", 2 * n)
        self.desired_pose = self.DeclareVectorInputPort("desired_pose", POSE_VECTOR_SIZE)
        self.desired_twist = self.DeclareVectorInputPort("desired_twist", 6)
        outputs = [("commanded_velocity", n)] + _law_outputs(n, m)[1:]
        declare_law_outputs(self, outputs, self._evaluate, self._period)

    def _evaluate(self, context):
        q = self.estimated_state.Eval(context)[:self._n]
        twist = self.desired_twist.Eval(context) if self.desired_twist.HasValue(context) else None
        return self._law.evaluate(q, self.desired_pose.Eval(context), twist,
                                  *self._scratch(context))



#: The signals of every strategy of a :class:`ClosedLoopInverseKinematicsBank`, in the
#: order of its state and output ports: ``q`` (n), then the law's outputs.
BANK_SIGNALS = ("q", "qdot", "task_error", "damping", "sigma_min", "p_WE")
#: The sample period (s) of a bank whose record's fields are given as keywords without
#: ``period`` (a bank is sampled; 1 ms, the shipped comparisons' period, a choice of ours).
BANK_PERIOD = 0.001


def _take_rows(rows, J):
    return J[rows, :]


class StrategyBank(LeafSystem, _LawBlock):
    """The discrete CLIK (2)/(3) of several inverse strategies along one reference, all
    sampled in one periodic event of this one block (float only).

    .. pydrake_system::

        name: StrategyBank
        input_ports:
        - desired_pose
        - desired_twist (optional)
        output_ports:
        - state

    What :class:`ClosedLoopInverseKinematics` (``period = T > 0``) computes for one
    strategy, for ``k`` of them at once: strategy ``i`` integrates its own ``q_i``,
    ``q_i⁺ = q_i + T q̇_i``, with ``q̇_i`` its strategy's rate at ``(q_i, inputs(t_k))``.
    Per sample the reference is read once (it is the same for every strategy), each
    configuration is evaluated once in the block's per-Context scratch Context of the model
    (pose, task error, Jacobian: :meth:`evaluate`), each strategy solves once (an
    SVD-based strategy decomposes ``J`` once and reports ``σ_min`` from it; for the others
    the block computes the singular values alone, LAPACK ``gesdd`` without vectors), and
    the whole state is written once. The samples and their timing are those of
    :func:`systems.common.sampling.declare_integrated_samples` (initialization at ``q_0``; the
    periodic event Drake also runs at the initial time does not step again).

    State: one discrete group, signal by signal and within a signal strategy by strategy,
    ``[Q (k·n); Q̇ (k·n); E (k·m); λ (k); σ_min (k); P (k·3); t_last]`` (``t_last`` the
    time of the last sample, ``-inf`` before any), read by one state output port
    ``state`` (computed by Drake, no Python call). :class:`ClosedLoopInverseKinematicsBank`
    splits it into one port per strategy and signal.

    Parameters are those of :class:`ClosedLoopInverseKinematics` with ``strategies`` (a
    sequence of strategies or their records, 1 or more) for ``strategy``, a
    ``params.period > 0`` (fields given as keywords: :data:`BANK_PERIOD` unless given),
    and ``q0`` an n-vector (every strategy starts there) or a k×n array (one row per
    strategy); default the positions in ``model_context``.
    """

    def __init__(self, model_plant, model_context, end_effector, strategies, params=None, *,
                 q0=None, **fields):
        super().__init__()
        if params is None:
            fields = {"period": BANK_PERIOD, **fields}
        params = record_or_fields(ClikParams, params, fields)
        if isinstance(strategies, (str, bytes)) or not hasattr(strategies, "__len__"):
            raise ParameterError("strategies", f"expected a sequence of inverse strategies, "
                                 f"got {strategies!r}")
        entries = tuple(strategies)
        if not entries:
            raise ParameterError("strategies", "expected at least one inverse strategy")
        strategies = tuple(_strategy(s, f"strategies[{i}]") for i, s in enumerate(entries))
        m = len(params.rows())
        self._uses_error_gain = tuple(_check_strategy_gain(s, m, f"strategies[{i}]")
                                      for i, s in enumerate(strategies))
        # the kernel validates the model and the frame
        law = TaskRateLaw(model_plant, model_context, end_effector, strategies[0], params)
        self._period = check_period(params.period, allow_zero=False)
        self._entries = entries
        n, k = law.n, len(strategies)
        if q0 is None:
            q0 = model_plant.GetPositions(model_context)
        q0 = np.asarray(q0, dtype=float) if not isinstance(q0, np.ndarray) else q0
        if np.ndim(q0) == 2:
            if np.shape(q0) != (k, n) or not np.all(np.isfinite(q0)):
                raise ParameterError("q0", f"expected an n-vector or a {k}x{n} array of "
                                     f"finite joint positions, got shape {np.shape(q0)}")
            Q0 = np.array(q0, dtype=float)
        else:
            Q0 = np.tile(as_finite_vector("q0", q0, n), (k, 1))
        self._law = law
        self._strategies = strategies
        self._plant = model_plant
        self._frame = law._frame
        self._world = model_plant.world_frame()
        self._origin = np.zeros(3)
        self._rows = np.array(law.rows, dtype=np.intp)
        self._full = tuple(law.rows) == tuple(range(6))
        # the task rows of a Jacobian as a new row-major array (Drake returns a
        # column-major one): the arrays, and so the products, of TaskRateLaw's
        # ``J[rows, :]``, for less (a copy when every row is taken)
        self._select = (np.ndarray.copy if self._full
                        else functools.partial(_take_rows, self._rows))
        # the float path of desired_pose_error (kinematics.float_pose_error) serves a task
        # with an angular row and a quaternion-based error kind; the others take the
        # general function
        self._fast_error = law.orientation_error != "lwp" and any(r < 3 for r in law.rows)
        self._orientation_error = law.orientation_error
        self._k = law._k
        self._n, self._m, self._count = n, m, k
        kn = k * n
        self._sizes = {"q": n, "qdot": n, "task_error": m, "damping": 1, "sigma_min": 1,
                       "p_WE": 3}
        # offsets of each signal's block in the state; the law's values start at kn
        starts, at = {}, 0
        for name in BANK_SIGNALS:
            starts[name] = at
            at += k * self._sizes[name]
        self._starts = starts
        self._values_size = at - kn
        self._size = at + 1  # + the time of the last sample
        x0 = np.zeros(self._size)
        x0[:kn] = Q0.reshape(-1)
        x0[-1] = -np.inf
        self._state = self.DeclareDiscreteState(x0)
        prototype = law.prototype
        self._scratch = declare_workspace(
            self, lambda: (prototype.Clone(), prototype.Clone()),
            "model contexts at each strategy's q and for jacobian_at")
        self.desired_pose = self.DeclareVectorInputPort("desired_pose", POSE_VECTOR_SIZE)
        self.desired_twist = self.DeclareVectorInputPort("desired_twist", 6)
        self.DeclareStateOutputPort("state", self._state)
        declare_samples(self, self._period, self._sample)

    # ------------------------------------------------------------------ the sample

    def evaluate(self, Q, pose_d, twist_d=None, contexts=None) -> np.ndarray:
        """The law of every strategy at its own configuration: for ``Q`` (k×n, row ``i``
        strategy ``i``'s joints), the desired 12-vector pose ``pose_d`` and twist
        ``twist_d`` (``[ω; v]``, 6, or ``None``: no feedforward), the values
        ``[Q̇ (k·n); E (k·m); λ (k); σ_min (k); P (k·3)]`` (row by row), what
        :meth:`TaskRateLaw.evaluate` gives strategy by strategy. ``contexts``: the pair of
        model Contexts to compute in (the block's per-Context scratch; the kernel's own
        pair, shared, when ``None``)."""
        plant, frame, world, origin = self._plant, self._frame, self._world, self._origin
        ctx, ctx_at = self._law._unscoped if contexts is None else contexts
        rows, gain, select = self._rows, self._k, self._select
        kV = JacobianWrtVariable.kV
        pose_d = np.asarray(pose_d, dtype=float)
        # one evaluation of the model per configuration: pose and Jacobian (the row
        # selection also copies the column-major array Drake returns into the row-major
        # one the strategies' products were written, and tested, with)
        poses, jacobians = [], []
        for q in Q:
            plant.SetPositions(ctx, q)
            X_WE = frame.CalcPoseInWorld(ctx)
            poses.append(X_WE.GetAsMatrix4() if self._fast_error else X_WE)
            jacobians.append(select(plant.CalcJacobianSpatialVelocity(
                ctx, kV, frame, origin, world, world)))
        if self._fast_error:
            H = np.array(poses)
            P = H[:, :3, 3]
            E = float_pose_errors(pose_d[3:12].reshape(3, 3, order="F"), pose_d[:3].tolist(),
                                  H, self._orientation_error)
            if not self._full:
                E = E[:, rows]
        else:
            P = np.array([X.translation() for X in poses])
            E = np.array([desired_pose_error(pose_d, X, rows, self._orientation_error)
                          for X in poses])
        # the task rates inverted (eq. 2; a strategy with its own gain takes e, eq. 3)
        if isinstance(gain, float):
            Xdot = gain * E
        else:
            Xdot = np.array([gain @ e for e in E])
        if twist_d is not None:
            Xdot = Xdot + np.asarray(twist_d)[rows]

        def jacobian_at(q):
            plant.SetPositions(ctx_at, q)
            return select(plant.CalcJacobianSpatialVelocity(ctx_at, kV, frame, origin,
                                                            world, world))

        qdots, damping, sigma = [], [], []
        for i, strategy in enumerate(self._strategies):
            J = jacobians[i]
            xdot = E[i] if self._uses_error_gain[i] else Xdot[i]
            solution = strategy.solve(J, xdot, Q[i], jacobian_at=jacobian_at)
            sigma_min = float(solution.sigma_min)
            if not math.isfinite(sigma_min):
                sigma_min = float(singular_values(J)[-1])
            qdots.append(solution.qdot)
            damping.append(solution.damping)
            sigma.append(sigma_min)
        return np.concatenate((np.concatenate(qdots), E.reshape(-1), damping, sigma,
                               P.reshape(-1)))

    def _write(self, context, discrete_state, Q):
        twist = (self.desired_twist.Eval(context) if self.desired_twist.HasValue(context)
                 else None)
        q = Q.reshape(-1).copy()  # the state as sampled, whatever a strategy does with q
        values = self.evaluate(Q, self.desired_pose.Eval(context), twist,
                               self._scratch(context))
        discrete_state.set_value(np.concatenate((q, values, (context.get_time(),))))

    def _sample(self, context, discrete_state):
        """Initialization (the last sample's time still −∞): the law at the initial
        joints; a periodic sample after the last one: one step of every strategy, then
        the law; a periodic sample at the time of the last one (the initial time, which
        Drake samples twice): the state kept."""
        x = context.get_discrete_state(self._state).value()
        kn = self._count * self._n
        if x[-1] == -np.inf:
            self._write(context, discrete_state, np.array(x[:kn]).reshape(self._count, self._n))
        elif context.get_time() > x[-1]:
            Q = x[:kn] + self._period * x[kn:2 * kn]
            self._write(context, discrete_state, Q.reshape(self._count, self._n))
        else:
            discrete_state.SetFrom(context.get_discrete_state())

    # ------------------------------------------------------------------ access

    @property
    def strategies(self) -> tuple:
        return self._strategies

    @property
    def entries(self) -> tuple:
        """The strategies as given (records or strategy objects), in order."""
        return self._entries


    def signal_sizes(self) -> list:
        """``(strategy index, signal, size)`` of every segment of the state output, in
        order (the time of the last sample, the last value, is not listed)."""
        return [(i, name, self._sizes[name]) for name in BANK_SIGNALS
                for i in range(self._count)]

    def set_q(self, context, Q) -> None:
        """Set the joint positions of this block's ``context``: an n-vector for every
        strategy or a k×n array (row ``i`` strategy ``i``). Do it before
        ``Simulator.Initialize``, whose initialization event evaluates the laws there."""
        Q = np.asarray(Q, dtype=float)
        k, n = self._count, self._n
        if Q.shape == (n,):
            Q = np.tile(Q, (k, 1))
        if Q.shape != (k, n) or not np.all(np.isfinite(Q)):
            raise ParameterError("q", f"expected an n-vector or a {k}x{n} array of finite "
                                 f"joint positions, got shape {Q.shape}")
        x = context.get_discrete_state(self._state).CopyToVector()
        x[:k * n] = Q.reshape(-1)
        x[-1] = -np.inf
        context.get_mutable_discrete_state(self._state).SetFromVector(x)

    def get_q(self, context) -> np.ndarray:
        """The joint positions held in this block's ``context`` (k×n, row by strategy)."""
        x = context.get_discrete_state(self._state).value()
        return np.array(x[:self._count * self._n]).reshape(self._count, self._n)


class ClosedLoopInverseKinematicsBank(Diagram):
    """:class:`StrategyBank` with its state split into one output port per strategy and
    signal (a ``Demultiplexer``, in C++: reading a port calls no Python).

    .. pydrake_system::

        name: ClosedLoopInverseKinematicsBank
        input_ports:
        - desired_pose
        - desired_twist (optional)
        output_ports:
        - <label>.q
        - <label>.qdot
        - <label>.task_error
        - <label>.damping
        - <label>.sigma_min
        - <label>.p_WE
        - state

    ``labels`` names the strategies (distinct; default each record's
    :meth:`~systems.singularity_robust.kernels.StrategyParams.name`, or a strategy
    object's ``name``), the other parameters are :class:`StrategyBank`'s. Port ``<label>.<signal>`` holds what port
    ``<signal>`` of a :class:`ClosedLoopInverseKinematics` with that strategy (and the
    same sampled ``period``) holds, sample for sample. Port ``state`` is the bank's whole
    state; :meth:`signal_columns` says where each signal lies in it (one logger of it can
    stand for one per signal: :class:`diagrams.builders.SplitLogSink`).
    """

    def __init__(self, model_plant, model_context, end_effector, strategies, params=None, *,
                 labels=None, q0=None, **fields):
        Diagram.__init__(self)
        bank = StrategyBank(model_plant, model_context, end_effector, strategies, params,
                            q0=q0, **fields)
        bank.set_name("strategies")
        if labels is None:
            labels = [e.name() if isinstance(e, StrategyParams) else getattr(s, "name", "")
                      for e, s in zip(bank.entries, bank.strategies)]
        labels = [str(label) for label in labels]
        if len(labels) != len(bank.strategies):
            raise ParameterError("labels", f"expected {len(bank.strategies)} labels, one per "
                                 f"strategy, got {len(labels)}")
        if len(set(labels)) != len(labels) or not all(labels):
            raise ParameterError("labels", f"expected distinct, non-empty labels, got "
                                 f"{labels}")
        builder = DiagramBuilder()
        builder.AddSystem(bank)
        segments = bank.signal_sizes()
        split = builder.AddSystem(Demultiplexer([size for _, _, size in segments] + [1]))
        split.set_name("signals")
        builder.Connect(bank.get_output_port(), split.get_input_port())
        builder.ExportInput(bank.desired_pose, "desired_pose")
        builder.ExportInput(bank.desired_twist, "desired_twist")
        for j, (i, name, _) in enumerate(segments):
            builder.ExportOutput(split.get_output_port(j), f"{labels[i]}.{name}")
        builder.ExportOutput(bank.get_output_port(), "state")
        self._bank = bank
        self._labels = tuple(labels)
        builder.BuildInto(self)

    def signal_columns(self, signals=BANK_SIGNALS) -> list:
        """``(f"{label}.{signal}", column slice)`` of each strategy's ``signals`` in the
        vector of port ``state`` (:class:`StrategyBank`'s layout), strategy by strategy:
        what a logger of ``state`` holds of port ``<label>.<signal>``."""
        bank = self._bank
        out = []
        for i, label in enumerate(self._labels):
            for signal in signals:
                size = bank._sizes[signal]
                start = bank._starts[signal] + i * size
                out.append((f"{label}.{signal}", slice(start, start + size)))
        return out

    @property
    def bank(self) -> StrategyBank:
        """The leaf block holding the state and sampling every strategy."""
        return self._bank

    @property
    def labels(self) -> tuple:
        return self._labels

    @property
    def strategies(self) -> tuple:
        return self._bank.strategies

    @property
    def entries(self) -> tuple:
        """:attr:`StrategyBank.entries`."""
        return self._bank.entries

    @property
    def params(self) -> ClikParams:
        """The block's record, as given."""
        return self._bank.params

    @property
    def period(self) -> float:
        return self._bank.period

    def set_q(self, context, Q) -> None:
        """:meth:`StrategyBank.set_q` in this diagram's ``context``."""
        self._bank.set_q(self.GetMutableSubsystemContext(self._bank, context), Q)

    def get_q(self, context) -> np.ndarray:
        """:meth:`StrategyBank.get_q` in this diagram's ``context`` (k×n)."""
        return self._bank.get_q(self.GetSubsystemContext(self._bank, context))
