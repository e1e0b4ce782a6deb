"""Closed-loop inverse kinematics of a redundant arm with constraint rows (float only).

Sciavicco & Siciliano (1987).  The task error of frame E of a *model* plant is
``e = x_d − x(q)`` (m rows of ``[ω; v]``, :data:`systems.common.kinematics.TASK_ROWS`, as in
:class:`systems.singularity_robust.blocks.TaskRateLaw`).  Every sample, each constraint of
:mod:`systems.redundant_clik.constraints` (obstacle avoidance, joint limit, or any object with the same
interface) is evaluated at ``q``: ``ConstraintRow(error e_c, row j_c, quantity s_c)``;
the :class:`~systems.redundant_clik.constraints.ConstraintManager` updates the active flags (activate
when ``e_c > 0``, release when ``e_c < 0``, or ``e_c < −r_c`` with the constraint's
optional ``release_error_margin`` ``r_c``; at most ``max_active = n − m`` by default) and
:func:`~systems.redundant_clik.constraints.extended_system` stacks the task and the active rows,

.. math::

    J_e = \\begin{bmatrix} J \\\\ j_{c_1} \\\\ \\vdots \\end{bmatrix},\\quad
    e_e = \\begin{bmatrix} e \\\\ e_{c_1} \\\\ \\vdots \\end{bmatrix},\\quad
    W = \\mathrm{diag}(1, \\dots, 1, k_{c_1}, \\dots).

Laws (``law``):

``"transpose"`` (the paper's eq. 23)
    ``q̇ = α J_eᵀ W e_e`` (no feedforward; α = 1000 at a 1-ms sample is the paper's "best
    discrete gain α = 1/T").
``"pseudoinverse"`` (eq. 10 on the extended system)
    ``q̇ = J_e† (ẏ_d + M W e_e)``, ``ẏ_d = [v_d; 0 … 0]`` (``v_d``: the task rows of
    ``desired_twist``), ``M = K`` (scalar, 1/s, default 1/T).  ``J_e†`` is the
    Moore–Penrose pseudoinverse (:func:`systems.singularity_robust.kernels.pseudoinverse`, rank cut-off
    ``σ ≤ 1e-10 σ_max``): for a full-row-rank ``J_e`` every active row obeys
    ``j_c q̇ = M k_c e_c`` exactly, so with ``T M k_c = 1`` an active constraint's error is
    driven to 0 in one sample (up to the second-order term of the kinematics).
``"null_space"``
    ``q̇ = J†(v_d + K e) + (I − J†J) z``, ``z = g Σ_{c active} k_c ∇s_c(q)``
    (``g = null_space_gain``, rad/s per unit gradient; ``∇s_c = constraint.gradient(q)``;
    ``J`` the task Jacobian only): the task error obeys the unconstrained CLIK law and the
    constraints act through the self-motion only.

Failures (the block's discrete update returns ``EventStatus.Failed`` with a one-line
message, :func:`systems.common.sampling.event_failure`, and raises nothing; the simulator stops
there and :func:`diagrams.simulation.simulate` ends the run with status ``"failed:
<message> in block <name> (RedundantClik) (t=… s)"``, the logs kept up to the last
sample):

* ``"obstacle inside link <body>: …"`` / ``"joint beyond its limit: …"`` /
  ``"constraint violated at the start: …"``: a constraint's quantity is ``≤ 0`` at the
  initialization sample;
* ``"over-constrained: …"``: a constraint wants activation but ``max_active`` constraints
  are already active (``ConstraintManager.saturated``);
* ``"deadlock: ‖q̇‖ = … rad/s with ‖e_e‖ = … at t = … s"`` (Remark 4): ``‖q̇‖ <
  deadlock_speed`` while ``‖e_e‖ > deadlock_error`` at every sample for ``deadlock_time``
  seconds.

With ``raise_on_failure=False`` the last two only set ``status`` (the saturated
constraints stay inactive, the stalled run goes on).
"""

import dataclasses as dc
import math
from typing import List, Optional

import numpy as np
from pydrake.systems.framework import LeafSystem

from systems.redundant_clik.constraints import ConstraintManager, extended_system
from systems.common.scratch import declare_scratch
from systems.singularity_robust.blocks import TaskRateLaw
from systems.singularity_robust.kernels import make_strategy, pseudoinverse, pseudoinverse_matrix
from systems.common.kinematics import ORIENTATION_ERRORS, POSE_VECTOR_SIZE, TASK_ROWS
from systems.common.sampling import check_period, declare_integrated_samples
from systems.common.validation import (
    ParameterError,
    as_finite_vector,
    one_of,
    positive,
    record_or_fields,
)

__all__ = ["LAWS", "STATUS", "RedundantClik", "RedundantClikParams"]

#: Laws accepted by ``RedundantClik(law=...)``.
LAWS: tuple[str, ...] = ("transpose", "pseudoinverse", "null_space")

#: Values of the ``status`` output.
STATUS = {"ok": 0, "deadlock": 1, "saturated": 2}

# Relative rank cut-off of the pseudoinverses (that of systems.singularity_robust.kernels.Pseudoinverse).
_RCOND = 1e-10


def _check_constraints(constraints, law):
    try:
        constraints = tuple(constraints)
    except TypeError:
        raise ParameterError("constraints", f"expected a sequence of constraints, got "
                             f"{constraints!r}") from None
    for i, c in enumerate(constraints):
        missing = [a for a in ("evaluate", "name", "gain", "threshold")
                   if not hasattr(c, a)]
        if law == "null_space" and not callable(getattr(c, "gradient", None)):
            missing.append("gradient")
        if missing or not callable(c.evaluate):
            raise ParameterError(
                "constraints", f"constraints[{i}] = {c!r} lacks {missing or ['evaluate()']} "
                "(expected an object with evaluate(q) -> ConstraintRow, gradient(q), name, "
                "gain, threshold: systems.redundant_clik.constraints)")
        try:
            positive("gain", c.gain)
        except ParameterError:
            raise ParameterError("constraints", f"constraints[{i}] ({c.name!r}): expected "
                                 f"a gain > 0, got {c.gain!r}") from None
    return constraints


def _start_violation(c, quantity) -> str:
    """The message of a constraint whose quantity is ``≤ 0`` at the start."""
    if hasattr(c, "body") and hasattr(c, "obstacle"):
        return (f"obstacle inside link {c.body}: {c.name!r} distance = {quantity:.4g} m "
                f"<= 0 at the start")
    if hasattr(c, "joint_index"):
        return (f"joint beyond its limit: {c.name!r} margin = {quantity:.4g} rad <= 0 at "
                f"the start")
    return f"constraint violated at the start: {c.name!r} quantity = {quantity:.4g} <= 0"


@dc.dataclass(frozen=True)
class RedundantClikParams:
    """The parameters of :class:`RedundantClik`, checked once, on construction.

    ``law`` (:data:`LAWS`, module docstring); ``alpha`` (1/s, > 0): α of
    ``"transpose"`` (the paper's 1000 = 1/T); ``K`` (1/s, > 0, or ``None``: ``1/period``):
    M of ``"pseudoinverse"``, K of ``"null_space"``; ``task`` (the rows,
    :data:`systems.common.kinematics.TASK_ROWS`) and ``orientation_error``
    (:data:`~systems.common.kinematics.ORIENTATION_ERRORS`) as
    :class:`systems.singularity_robust.blocks.TaskRateLaw`; ``period`` (s, > 0, the
    paper's 1 ms): ``q⁺ = q + T q̇``; ``priority``: constraint names, highest first
    (:class:`~systems.redundant_clik.constraints.ConstraintManager`; empty: their order);
    ``max_active``: at most this many active constraint rows, ``0 ≤ max_active ≤ n − m``
    (``None``: ``n − m``, the redundancy; checked against the arm by
    :meth:`max_active_for`); deadlock when ``‖q̇‖ < deadlock_speed`` (rad/s, > 0) and
    ``‖e_e‖ > deadlock_error`` (>= 0) at every sample for ``deadlock_time`` s (>= 0)
    (Remark 4; the defaults 1e-6, 1e-3 and 0.05 are readings of ours, configurable);
    ``null_space_gain`` (> 0, rad/s per unit gradient): g of ``"null_space"`` (default 1, a
    choice of ours); ``raise_on_failure``: deadlock and over-constraint end the run as
    failures (``False``: they only set ``status``).

    The scenario's ``!ConstrainedClik`` controller is this record plus the constraint
    tasks, the obstacles and the line: its YAML keys are these fields.
    """

    law: str = "transpose"
    alpha: float = 1000.0
    K: Optional[float] = None
    task: str = "xy"
    orientation_error: str = "angle_axis"
    period: float = 0.001
    priority: List[str] = dc.field(default_factory=list)
    max_active: Optional[int] = None
    deadlock_speed: float = 1e-6
    deadlock_error: float = 1e-3
    deadlock_time: float = 0.05
    null_space_gain: float = 1.0
    raise_on_failure: bool = True

    def __post_init__(self):
        one_of("law", self.law, LAWS)
        positive("alpha", self.alpha)
        if self.K is not None:
            positive("K", self.K)
        one_of("task", self.task, TASK_ROWS)
        one_of("orientation_error", self.orientation_error, ORIENTATION_ERRORS)
        check_period(self.period, allow_zero=False)
        if isinstance(self.priority, str) or not all(isinstance(p, str) for p in self.priority):
            raise ParameterError("priority", f"expected a list of constraint names, got "
                                             f"{self.priority!r}")
        if self.max_active is not None and (
                isinstance(self.max_active, (bool, np.bool_))
                or not isinstance(self.max_active, (int, np.integer)) or self.max_active < 0):
            raise ParameterError("max_active", f"expected an integer >= 0 or null (n − m), "
                                               f"got {self.max_active!r}")
        positive("deadlock_speed", self.deadlock_speed)
        positive("deadlock_error", self.deadlock_error, allow_zero=True)
        positive("deadlock_time", self.deadlock_time, allow_zero=True)
        positive("null_space_gain", self.null_space_gain)
        if not isinstance(self.raise_on_failure, (bool, np.bool_)):
            raise ParameterError("raise_on_failure", f"expected True or False, got "
                                 f"{self.raise_on_failure!r}")

    def scalar_gain(self) -> float:
        """The scalar K (M): ``K``, or ``1/period``."""
        return 1.0 / self.period if self.K is None else float(self.K)

    def max_active_for(self, n: int, m: int) -> int:
        """``max_active`` for an arm of ``n`` joints and ``m`` task rows (``None``: ``n −
        m``), which must be in ``[0, n − m]``."""
        if self.max_active is None:
            return n - m
        if not self.max_active <= n - m:
            raise ParameterError("max_active", f"expected an integer in [0, n − m = {n - m}], "
                                               f"got {self.max_active!r}")
        return int(self.max_active)


class RedundantClik(LeafSystem):
    """Sampled CLIK of a redundant arm with obstacle / joint-limit rows (float only).

    .. pydrake_system::

        name: RedundantClik
        input_ports:
        - desired_pose
        - desired_twist (optional)
        output_ports:
        - q
        - qdot
        - task_error
        - constraint_error
        - constraint_quantity
        - active
        - p_WE
        - status

    Parameters
    ----------
    model_plant, model_context, end_effector
        As :class:`systems.singularity_robust.blocks.ClosedLoopInverseKinematics` (validated by
        :class:`~systems.singularity_robust.blocks.TaskRateLaw`).
    constraints : sequence
        k constraint objects (:class:`systems.redundant_clik.constraints.ObstacleAvoidance`,
        :class:`~systems.redundant_clik.constraints.JointLimit`, or the same interface): ``name``,
        ``gain`` (> 0), ``threshold``, ``evaluate(q) -> ConstraintRow``, ``gradient(q)``
        (needed by ``"null_space"``), optionally ``release_error_margin`` (``>= 0``, the
        unit of its error; absent: 0, the paper's release rule) and ``proximity`` (a
        model with a ``context`` prototype, :class:`~systems.redundant_clik.constraints.ProximityModel`:
        the block keeps a copy of it per Context, :func:`systems.common.scratch.declare_scratch`,
        and calls ``evaluate(q, context)`` / ``gradient(q, context)`` with that copy, so
        no query state is shared between Contexts).  May be empty.
    params : RedundantClikParams
        The law, its gains and period, the task rows, the activation's priority and
        bound, the deadlock test; or give its fields as keywords instead (``law=...,
        alpha=...``), never both.
    q0 : (n,), optional
        Initial joints (default: the positions in ``model_context``); also :meth:`set_q`.

    Ports
    -----
    ``desired_pose`` (12, :func:`systems.common.kinematics.pose_vector`),
    ``desired_twist`` (6, ``[ω; v]``, optional, zero when not connected; feedforward of
    ``"pseudoinverse"`` and ``"null_space"``).  Outputs: ``q`` (n), ``qdot`` (n, the rate
    applied over the sample), ``task_error`` (m), ``constraint_error`` (k, ``e_c``),
    ``constraint_quantity`` (k, distances in m / joint margins in rad), ``active`` (k,
    0/1), ``p_WE`` (3), ``status`` (1: :data:`STATUS`; 1 marks a stall in progress —
    the deadlock condition holds —, 2 a saturated manager, seen with
    ``raise_on_failure=False``).

    Sampling (as ``ClosedLoopInverseKinematics`` with ``period = T``)
        At initialization the law is evaluated once at ``q_0`` (and the constraints'
        quantities are checked); at every later sample ``t_k`` the state steps ``q_k =
        q_{k−1} + T q̇_{k−1}`` and the law (kinematics, every ``evaluate``, one manager
        update, the extended system, the law) runs once at ``(q_k, inputs(t_k))``.  All
        outputs hold the values of sample k on ``[t_k, t_{k+1})``; none is direct
        feedthrough.  The periodic event Drake also runs at the initial time does not
        step again.
    """

    def __init__(self, model_plant, model_context, end_effector, constraints, params=None, *,
                 q0=None, **fields):
        super().__init__()
        params = record_or_fields(RedundantClikParams, params, fields)
        self._params = params
        self._law_name = params.law
        # The kinematics (pose, J rows, e) and the validation of the model arguments; the
        # strategy, K and period of the kernel are unused.
        kin = TaskRateLaw(model_plant, model_context, end_effector,
                          make_strategy("pseudoinverse"), task=params.task,
                          orientation_error=params.orientation_error)
        self._period = T = float(params.period)
        self._alpha = float(params.alpha)
        self._K = params.scalar_gain()
        n, m = kin.n, kin.m
        max_active = params.max_active_for(n, m)
        constraints = _check_constraints(constraints, params.law)
        margins = []
        for i, c in enumerate(constraints):
            r = getattr(c, "release_error_margin", 0.0)
            try:
                margins.append(positive("release_error_margin", r, allow_zero=True))
            except ParameterError:
                raise ParameterError("constraints", f"constraints[{i}] ({c.name!r}): expected "
                                     f"a release_error_margin >= 0, got {r!r}") from None
        self._manager = ConstraintManager(constraints, max_active, list(params.priority) or None,
                                          margins)
        self._deadlock_speed = float(params.deadlock_speed)
        self._deadlock_error = float(params.deadlock_error)
        self._deadlock_time = float(params.deadlock_time)
        self._null_gain = float(params.null_space_gain)
        self._raise = bool(params.raise_on_failure)
        if q0 is None:
            q0 = model_plant.GetPositions(model_context)
        q0 = as_finite_vector("q0", q0, n)
        k = len(constraints)
        for i, c in enumerate(constraints):  # one evaluation each: the row size
            try:
                row = np.asarray(c.evaluate(q0).row, dtype=float).reshape(-1)
            except Exception as exc:  # reported as the constraint's (parameter's) fault
                raise ParameterError("constraints", f"constraints[{i}] ({c.name!r}).evaluate"
                                     f"(q0) failed: {exc}") from exc
            if row.size != n:
                raise ParameterError("constraints", f"constraints[{i}] ({c.name!r}) has a "
                                     f"row of {row.size} entries, the model has {n} positions")
        self._kin = kin
        self._kin_scratch = kin.declare_scratch(self)  # the model's Contexts, per Context
        self._constraints = constraints
        # a per-Context copy of every proximity model's Context the constraints query in
        models = {}
        for c in constraints:
            model = getattr(c, "proximity", None)
            if model is not None and id(model) not in models:
                models[id(model)] = declare_scratch(self, model.context,
                                                    f"proximity context {len(models)}")
        self._scratch_of = tuple(models.get(id(getattr(c, "proximity", None))) for c in
                                 constraints)
        self._gains = np.array([float(c.gain) for c in constraints])
        self._n, self._m, self._k = n, m, k
        self._rows_d = list(kin.rows)
        self._eye = np.eye(n)

        self.desired_pose = self.DeclareVectorInputPort("desired_pose", POSE_VECTOR_SIZE)
        self.desired_twist = self.DeclareVectorInputPort("desired_twist", 6)

        outputs = [("qdot", n), ("task_error", m), ("constraint_error", k),
                   ("constraint_quantity", k), ("p_WE", 3), ("status", 1)]
        self._q_index = qi = self.DeclareDiscreteState(q0)
        self._active_index = ai = self.DeclareDiscreteState(k)
        # One discrete state group per held output, each read by a state output port that
        # Drake computes in C++ (a logger's publish calls no Python).
        self._groups = {name: self.DeclareDiscreteState(size) for name, size in outputs}
        # [stalled (0/1), stall start (s)]
        self._stall_index = self.DeclareDiscreteState(np.array([0.0, 0.0]))
        self._clock_index = declare_integrated_samples(self, qi, self._groups["qdot"], T,
                                                       self._sample)
        self.DeclareStateOutputPort("q", qi)
        self.DeclareStateOutputPort("active", ai)
        for name, _ in outputs:
            self.DeclareStateOutputPort(name, self._groups[name])

    # ------------------------------------------------------------------ one sample

    def _sample(self, context, discrete_state, q, start):
        """Evaluate the law once at ``q`` and the inputs of ``context``; write the state.
        Returns ``None``, or the message of a failure (module docstring), which
        :func:`systems.common.sampling.declare_integrated_samples` returns as the event's
        ``EventStatus.Failed``."""
        n, m, t = self._n, self._m, context.get_time()
        twist = self.desired_twist.Eval(context) if self.desired_twist.HasValue(context) else None
        e, J, p = self._kin.error_and_jacobian(q, self.desired_pose.Eval(context),
                                               self._kin_scratch(context)[0])
        scratch = [None if s is None else s(context) for s in self._scratch_of]
        rows = [c.evaluate(q, *(() if ctx is None else (ctx,)))
                for c, ctx in zip(self._constraints, scratch)]
        errors = np.array([r.error for r in rows])
        quantities = np.array([r.quantity for r in rows])

        manager = self._manager
        # The flags live in the context; the manager only applies the switching rule.
        step = manager.step(context.get_discrete_state(self._active_index).value(), errors,
                            quantities if start else None)
        active = step.active
        if start and step.violated:
            i = manager.names.index(step.violated[0])
            return _start_violation(self._constraints[i], quantities[i])
        status = STATUS["ok"]
        if step.saturated:
            if self._raise:
                return (f"over-constrained: {', '.join(step.saturated)} want(s) activation "
                        f"but max_active = {manager.max_active} constraint(s) are active "
                        f"({', '.join(manager.names_of(active)) or 'none'}) at t = {t:.4f} s")
            status = STATUS["saturated"]
        chosen = [i for i, a in enumerate(active) if a]
        if chosen:
            J_e, e_e, W = extended_system(J, e, [rows[i] for i in chosen], self._gains[chosen])
            We = W @ e_e
        else:  # no active row: the extended system is the task (W = I)
            J_e, e_e, We = J, e, e

        law = self._law_name
        if law == "transpose":
            qdot = self._alpha * (J_e.T @ We)
        elif law == "pseudoinverse":
            y = self._K * We
            if twist is not None:
                y[:m] += twist[self._rows_d]
            qdot = pseudoinverse(J_e, y, _RCOND, check=False)
        else:
            xdot = self._K * e
            if twist is not None:
                xdot = xdot + twist[self._rows_d]
            J_pinv = pseudoinverse_matrix(J, _RCOND, check=False)
            qdot = J_pinv @ xdot
            if chosen:
                z = np.zeros(n)
                for i in chosen:
                    ctx = () if scratch[i] is None else (scratch[i],)
                    z += self._gains[i] * np.asarray(self._constraints[i].gradient(q, *ctx),
                                                     float)
                qdot = qdot + (self._eye - J_pinv @ J) @ (self._null_gain * z)

        stall = context.get_discrete_state(self._stall_index).value()
        speed, size = math.sqrt(qdot.dot(qdot)), math.sqrt(e_e.dot(e_e))
        stalled = speed < self._deadlock_speed and size > self._deadlock_error
        since = (stall[1] if stall[0] and not start else t) if stalled else 0.0
        if stalled:
            if self._raise and t - since >= self._deadlock_time * (1.0 - 1e-9):
                return (f"deadlock: ‖q̇‖ = {speed:.3g} rad/s with ‖e_e‖ = {size:.3g} at "
                        f"t = {t:.4f} s (stalled since t = {since:.4f} s)")
            if status == STATUS["ok"]:
                status = STATUS["deadlock"]

        held = self._groups
        for name, value in (("qdot", qdot), ("task_error", e), ("constraint_error", errors),
                            ("constraint_quantity", quantities), ("p_WE", p)):
            discrete_state.get_mutable_vector(held[name]).SetFromVector(value)
        discrete_state.get_mutable_vector(held["status"]).SetAtIndex(0, status)
        discrete_state.get_mutable_vector(self._q_index).SetFromVector(q)
        discrete_state.get_mutable_vector(self._active_index).SetFromVector(
            np.asarray(active, dtype=float))
        discrete_state.get_mutable_vector(self._stall_index).SetFromVector(
            [1.0 if stalled else 0.0, since])

    # ------------------------------------------------------------------ accessors

    @property
    def params(self) -> RedundantClikParams:
        """The parameter record the block was built with."""
        return self._params

    @property
    def period(self) -> float:
        return self._period

    @property
    def law(self) -> str:
        return self._law_name

    @property
    def constraints(self) -> tuple:
        return self._constraints

    @property
    def manager(self) -> ConstraintManager:
        """The activation rule (the flags are the ``active`` state of the Context)."""
        return self._manager

    @property
    def max_active(self) -> int:
        return self._manager.max_active

    @property
    def gain(self) -> float:
        """The scalar K (M) of ``"pseudoinverse"`` / ``"null_space"``."""
        return self._K

    @property
    def alpha(self) -> float:
        return self._alpha

    def step_gain(self, q, active) -> float:
        """The largest eigenvalue of ``T α W^½ J_e J_eᵀ W^½`` at ``q`` with the constraints
        flagged in ``active`` (one truth value per constraint; none: the task rows alone),
        for the ``"transpose"`` law (a ``ParameterError`` for the others).

        With the reference held over one sample, the law ``q⁺ = q + T α J_eᵀ W e_e`` maps
        the extended error to ``e_e⁺ ≈ (I − T α J_e J_eᵀ W) e_e`` (first order in the
        step; ``ė_c = −j_c q̇`` for every row, module :mod:`systems.redundant_clik.constraints`). Its
        eigenvalues are ``1 − T α λ`` with ``λ`` those of the symmetric ``W^½ J_e J_eᵀ
        W^½``: the map contracts every direction while this gain is below 2 (dead-beat on
        a direction at 1) and flips one with growing amplitude above 2."""
        if self._law_name != "transpose":
            raise ParameterError("law", f"step_gain is that of law 'transpose', this block "
                                        f"runs {self._law_name!r}")
        q = as_finite_vector("q", q, self._n)
        flags = [bool(a) for a in np.asarray(active, dtype=float).reshape(-1) > 0.5]
        if len(flags) != self._k:
            raise ParameterError("active", f"expected {self._k} flags, got {len(flags)}")
        J = self._kin.jacobian_at(q)
        rows = [np.asarray(c.evaluate(q).row, float) for c, a in zip(self._constraints, flags)
                if a]
        w = np.concatenate([np.ones(self._m), self._gains[np.array(flags, dtype=bool)]])
        J_e = np.vstack([J, *rows]) if rows else J
        M = np.sqrt(w)[:, None] * (J_e @ J_e.T) * np.sqrt(w)[None, :]
        return float(self._period * self._alpha * np.linalg.eigvalsh(M)[-1])

    def set_q(self, context, q) -> None:
        """Set the joints of this block's ``context`` before ``Simulator.Initialize``
        (which evaluates the law at the new ``q``); the active flags are cleared."""
        q = as_finite_vector("q", q, self._n)
        context.get_mutable_discrete_state(self._q_index).SetFromVector(q)
        context.get_mutable_discrete_state(self._active_index).SetFromVector(np.zeros(self._k))
        context.get_mutable_discrete_state(self._stall_index).SetFromVector([0.0, 0.0])
        context.get_mutable_discrete_state(self._clock_index).SetAtIndex(0, -np.inf)

    def get_q(self, context) -> np.ndarray:
        return context.get_discrete_state(self._q_index).CopyToVector()
