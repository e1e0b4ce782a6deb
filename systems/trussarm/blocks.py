"""Trussarm blocks (Lee 2000, chapters 5 and 6): the kinematic arm, its actuator servos, a
Cartesian position sensor, the coarse (hyper-redundancy resolution) and fine positioning
layers, and the resolved-motion-rate integrator of the velocity-tracking study.

The two-layer tracking loop (thesis Figure 6.1)::

    CoarsePositioning ──command, command_rate──▶ FinePositioning ──command──▶ ActuatorServos
          (IK at control points,                   ▲        ▲                      │ lengths
           lengths ramped Δk/ΔT)                   │        │ configuration        ▼
    desired path ──────────────────────────────────┘        └──────────────── TrussarmArm
                                                   measured ◀── PositionSensor ◀─┘ tip_position

Coarse positioning alone (the thesis's "coarse control") wires the coarse command straight
to the servos: feedback is at joint level only (the servos' actuator lengths), so an arm
that differs from its model (its imperfections, a
:class:`~systems.trussarm.imperfections.RealArm`, or a :class:`LinearErrorModel`) misses
the path by that difference. Fine positioning measures the tip and corrects the actuator command by
``δk = (∂k/∂q) W_e⁻¹ [δv; 0]`` each sample (chapter 6: ``δv = v − v̂``, ``δq = W_e⁻¹ δv_e``,
``q ← q + δq``, iterated), i.e. an integral action on the Cartesian error through the
same extended Jacobian as the velocity-level redundancy resolution.

Every block is float only and validates its arguments at construction
(:class:`~systems.common.validation.ParameterError` naming the parameter); a block's tuning
parameters are one frozen record beside it (:class:`ServoParams`, :class:`SensorParams`,
:class:`FineParams`; the error model :class:`LinearErrorModel`), checked once when the
record is made, which the block takes as it is (or its fields as keywords, never both) and
keeps as ``block.params``. Joint coordinates are
stacked per module, ``q = [θ₁, φ₁, l₁, θ₂, …]`` (:mod:`systems.trussarm.chain`); actuator
lengths likewise, three per module (:mod:`systems.trussarm.geometry`).
"""

import dataclasses as dc
from typing import Optional

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from systems.common.sampling import declare_samples
from systems.trussarm import chain, geometry, redundancy
from systems.trussarm.imperfections import RealArm
from systems.common.validation import (
    ParameterError,
    as_finite_matrix,
    as_finite_vector,
    positive,
    record_or_fields,
    whole_number,
)

__all__ = [
    "LinearErrorModel",
    "ServoParams",
    "SensorParams",
    "FineParams",
    "TrussarmArm",
    "ActuatorServos",
    "PositionSensor",
    "CoarsePositioning",
    "FinePositioning",
    "RateResolution",
]

def _modules_of(name: str, q, modules: int) -> np.ndarray:
    return as_finite_vector(name, q, 3 * modules)


@dc.dataclass(frozen=True)
class LinearErrorModel:
    """The difference between the real arm and its kinematic model, as a linear function of
    the model's tip position: ``x_real = x + G (x − x_ref) + b``.

    The thesis fitted such a model to its measurements (chapter 6, "Trussarm model"); the
    fitted numbers are not in the text, so ``gain`` ``G`` (3×3), ``offset`` ``b`` (m) and
    ``reference`` ``x_ref`` (m) are for a user who has measured such a model. The shipped
    scenarios use none: their arm differs from the model by its imperfections
    (:mod:`systems.trussarm.imperfections`).
    """

    gain: tuple = ((0.0,) * 3,) * 3
    offset: tuple = (0.0, 0.0, 0.0)
    reference: tuple = (0.0, 0.0, 0.0)

    def __post_init__(self):
        G = as_finite_matrix("gain", self.gain)
        if G.shape != (3, 3):
            raise ParameterError("gain", f"expected a 3x3 matrix, got shape {G.shape}")
        as_finite_vector("offset", self.offset, 3)
        as_finite_vector("reference", self.reference, 3)

    def apply(self, x) -> np.ndarray:
        x = np.asarray(x, float)
        G = np.asarray(self.gain, float)
        return x + (x - np.asarray(self.reference, float)) @ G.T + np.asarray(self.offset, float)


@dc.dataclass(frozen=True)
class ServoParams:
    """The parameters of :class:`ActuatorServos`, checked once, on construction: ``gain``
    ``K`` (1/s), the bandwidth of each actuator's position loop. The thesis's DMC servo
    loops are not modelled beyond a first-order loop, so the default 50 1/s is a guess
    (fast beside the 4 s between control points; configurable)."""

    gain: float = 50.0

    def __post_init__(self):
        positive("gain", self.gain)


@dc.dataclass(frozen=True)
class SensorParams:
    """The parameters of :class:`PositionSensor`, checked once, on construction:
    ``period`` (s) between noise draws, ``noise`` (m, standard deviation per axis; 0 = an
    exact sensor, the thesis's simulation's assumption) and the ``seed`` of the draws
    (the same seed, the same samples). The 0.1 s default is the fine layer's period (the
    thesis's 10 Hz reading); the thesis had no such sensor on the real arm."""

    period: float = 0.1
    noise: float = 0.0
    seed: int = 0

    def __post_init__(self):
        positive("period", self.period)
        try:
            noise = float(self.noise)
        except (TypeError, ValueError):
            noise = float("nan")
        if not (np.isfinite(noise) and noise >= 0):
            raise ParameterError("noise", f"expected a standard deviation >= 0 m, got "
                                          f"{self.noise!r}")
        whole_number("seed", self.seed, 0)


@dc.dataclass(frozen=True)
class FineParams:
    """The parameters of :class:`FinePositioning`, checked once, on construction:
    ``period`` (s) between corrections (the thesis's 0.1 s) and ``gain``, the fraction of
    the correction ``δk`` applied per sample, in (0, 1] (1 = the thesis's full step
    ``q ← q + δq``)."""

    period: float = 0.1
    gain: float = 1.0

    def __post_init__(self):
        positive("period", self.period)
        if not positive("gain", self.gain) <= 1.0:
            raise ParameterError("gain", f"expected a step fraction in (0, 1], got "
                                         f"{self.gain!r}")


class _ChainModel:
    """What every block shares: the chain's size, geometry, tool and task."""

    def __init__(self, modules, module_geometry, tool):
        self.modules = whole_number("modules", modules)
        self.geometry = geometry.check_geometry(module_geometry)
        self.tool = as_finite_vector("tool", tool, 3)
        self.p = 3 * self.modules

    def configuration(self, lengths, guess=None):
        """Module forward kinematics of every module at once: ``(q (3n), converged)``."""
        L = np.asarray(lengths, float).reshape(self.modules, 3)
        g = None if guess is None else np.asarray(guess, float).reshape(self.modules, 3)
        q, ok = geometry.module_from_actuators(L, self.geometry, q_guess=g)
        return q.reshape(-1), bool(np.all(ok))

    def lengths(self, q) -> np.ndarray:
        return geometry.actuator_lengths(np.asarray(q, float).reshape(self.modules, 3),
                                         self.geometry).reshape(-1)

    def actuator_jacobian(self, q) -> np.ndarray:
        """``∂k/∂q`` of the whole chain (block diagonal, 3n×3n)."""
        blocks = geometry.actuator_jacobian(np.asarray(q, float).reshape(self.modules, 3),
                                            self.geometry)
        out = np.zeros((self.p, self.p))
        for i, block in enumerate(blocks):
            out[3 * i:3 * i + 3, 3 * i:3 * i + 3] = block
        return out

    def tip(self, q) -> np.ndarray:
        x, _ = chain.forward_kinematics(np.asarray(q, float), tool=self.tool)
        return np.asarray(x, float)


class TrussarmArm(LeafSystem):
    """The kinematic Trussarm: actuator lengths in, tip position out.

    .. pydrake_system::

        name: TrussarmArm
        input_ports:
        - actuator_lengths
        output_ports:
        - configuration
        - tip_position
        - model_tip_position
        - assembled

    ``configuration`` (3n) is the equivalent discrete model's joint vector from the module
    forward kinematics of the lengths (numerical, :func:`geometry.module_from_actuators`):
    what the arm's encoders give a controller. ``model_tip_position`` (3) is the model's
    tip at that configuration, ``tip_position`` (3) the real arm's: the tip of
    ``real_arm`` (a :class:`~systems.trussarm.imperfections.RealArm`: its own module
    dimensions, actuator zeros and encoder rounding) for the same servo lengths, then
    ``error_model`` applied; equal to the model's when both are ``None``. ``assembled`` is
    1 when every module's lengths could be assembled (the Newton solves, the model's and
    the real arm's, converged), 0 otherwise (the other outputs then hold the home
    configuration, or the model's tip: never NaN). All outputs are direct feedthrough of
    the lengths, evaluated once per context (one cache entry) and a function of the
    lengths alone: each Newton solve starts from the untilted module of the mean length,
    not from an earlier evaluation, so no result depends on what was evaluated before.
    """

    def __init__(self, modules: int = 4, module_geometry=geometry.TRUSSARM_II,
                 tool=(0.0, 0.0, 0.0), error_model: Optional[LinearErrorModel] = None,
                 real_arm: Optional[RealArm] = None):
        super().__init__()
        self._model = _ChainModel(modules, module_geometry, tool)
        if error_model is not None and not isinstance(error_model, LinearErrorModel):
            raise ParameterError("error_model", f"expected a LinearErrorModel or None, "
                                                f"got {error_model!r}")
        if real_arm is not None and (not isinstance(real_arm, RealArm)
                                     or real_arm.modules != self._model.modules):
            raise ParameterError("real_arm", f"expected a RealArm of {self._model.modules} "
                                             f"modules or None, got {real_arm!r}")
        self._error = error_model
        self._real = real_arm
        p = self._model.p
        self._lengths = self.DeclareVectorInputPort("actuator_lengths", p)
        home = np.tile(geometry.home_configuration(module_geometry), self._model.modules)

        def calc(context, value):
            L = self._lengths.Eval(context)
            q, ok = self._model.configuration(L)  # from the untilted module: no history
            if not ok:  # lengths no module can take: report it, hold the home pose
                q = home
            x = self._model.tip(q)
            real = x
            if self._real is not None:
                x_real, assembled = self._real.tip(L, self._model.tool, guess=q)
                if assembled:
                    real = x_real
                ok = ok and assembled
            if self._error is not None:
                real = self._error.apply(real)
            value.set_value(np.concatenate([q, real, x, [1.0 if ok else 0.0]]))

        entry = self.DeclareCacheEntry(
            description="module forward kinematics and tip",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(np.zeros(p + 7)), calc=calc),
            prerequisites_of_calc={self.all_input_ports_ticket()})
        for name, start, size in (("configuration", 0, p), ("tip_position", p, 3),
                                  ("model_tip_position", p + 3, 3), ("assembled", p + 6, 1)):
            def out(context, output, start=start, stop=start + size):
                output.SetFromVector(entry.Eval(context)[start:stop])

            self.DeclareVectorOutputPort(name, size, out, prerequisites_of_calc={entry.ticket()})

    @property
    def modules(self) -> int:
        return self._model.modules


class ActuatorServos(LeafSystem):
    """The actuators' position servos, rate-limited: one state per actuator.

    .. pydrake_system::

        name: ActuatorServos
        input_ports:
        - command
        - command_rate (optional)
        output_ports:
        - lengths

    ``k̇ = sat(k̇_c + K (k_c − k), v_max)`` per actuator: a first-order position loop of
    bandwidth ``gain`` ``K`` (1/s) with the command's rate as feed-forward (zero when
    ``command_rate`` is not connected), saturated at ``speed_limits`` (m/s; the
    encoder-speed limits of :func:`systems.trussarm.measures.actuator_speed_limits`,
    for example). ``params``: the :class:`ServoParams` (``gain``), or its fields as
    keywords (``gain=...``). The thesis's DMC servo loops are not modelled beyond this.
    """

    def __init__(self, initial_lengths, speed_limits, params: Optional[ServoParams] = None,
                 **fields):
        super().__init__()
        self._params = record_or_fields(ServoParams, params, fields)
        k0 = as_finite_vector("initial_lengths", initial_lengths)
        self._limits = as_finite_vector("speed_limits", speed_limits, k0.size)
        if np.any(self._limits <= 0):
            raise ParameterError("speed_limits", "expected speeds > 0 m/s, got "
                                                 f"{self._limits.tolist()}")
        self._gain = float(self._params.gain)
        p = k0.size
        self._command = self.DeclareVectorInputPort("command", p)
        self._rate = self.DeclareVectorInputPort("command_rate", p)
        self.DeclareContinuousState(BasicVector(k0))
        self.DeclareVectorOutputPort(
            "lengths", p, lambda context, output: output.SetFromVector(
                context.get_continuous_state_vector().CopyToVector()),
            prerequisites_of_calc={self.xc_ticket()})

    def DoCalcTimeDerivatives(self, context, derivatives):
        k = context.get_continuous_state_vector().CopyToVector()
        rate = self._command.Eval(context) - k
        rate *= self._gain
        if self._rate.HasValue(context):
            rate += self._rate.Eval(context)
        np.clip(rate, -self._limits, self._limits, out=rate)
        derivatives.get_mutable_vector().SetFromVector(rate)

    @property
    def params(self) -> ServoParams:
        """The parameter record the block was built with."""
        return self._params


class PositionSensor(LeafSystem):
    """A global Cartesian position sensor: ``measured = position + noise``.

    .. pydrake_system::

        name: PositionSensor
        input_ports:
        - position
        output_ports:
        - measured

    ``measured`` is direct feedthrough of ``position`` (the sampling is done by the block
    that reads it, e.g. :class:`FinePositioning`, so a measurement and the reference it is
    compared with are taken at the same instant). ``params``, the :class:`SensorParams`
    (or its fields as keywords): ``noise`` (m, standard deviation per axis, default 0)
    adds Gaussian noise drawn afresh every ``period`` s from a fixed ``seed`` (the same
    run gives the same samples). The thesis had no such sensor on the real arm (chapter
    6.3 computed the tip from the arm model instead); its simulation assumed an exact one.
    """

    def __init__(self, params: Optional[SensorParams] = None, **fields):
        super().__init__()
        self._params = record_or_fields(SensorParams, params, fields)
        self._period = float(self._params.period)
        self._noise = float(self._params.noise)
        self._seed = int(self._params.seed)
        self._input = self.DeclareVectorInputPort("position", 3)
        self._held = self.DeclareDiscreteState(3)
        if self._noise > 0:
            def sample(context, discrete_state):
                step = int(round(context.get_time() / self._period))
                draw = np.random.default_rng([self._seed, step]).normal(0, self._noise, 3)
                discrete_state.get_mutable_vector(self._held).SetFromVector(draw)

            declare_samples(self, self._period, sample)
        self.DeclareVectorOutputPort(
            "measured", 3, lambda c, o: o.SetFromVector(
                self._input.Eval(c) + c.get_discrete_state(self._held).value()),
            prerequisites_of_calc={self._input.ticket(),
                                   self.discrete_state_ticket(self._held)})

    @property
    def params(self) -> SensorParams:
        """The parameter record the block was built with."""
        return self._params


class CoarsePositioning(LeafSystem):
    """Coarse positioning by hyper-redundancy resolution at control points (thesis 5.5, 6.1).

    .. pydrake_system::

        name: CoarsePositioning
        output_ports:
        - command
        - command_rate
        - desired_position
        - status

    The configuration optimisation with actuator limits
    (:func:`redundancy.solve_within_limits`) is solved for every control point at
    construction, in order, each warm-started from the solution before it (the first from
    the cost's home), up to the first point that cannot be reached: the plan is a function
    of the parameters alone, shared by every Context. At every control point ``t_j``
    (``times``, uniformly ``ΔT`` apart) the block ramps each actuator from its current to
    the next point's length at the constant speed ``Δk/ΔT`` (the thesis's DMC velocity
    commands): ``command`` (3n lengths, m) and ``command_rate`` (m/s). ``desired_position`` is the path between control points
    (straight segments at constant speed), the reference a tip sensor is compared with.
    ``status`` is 0 while every solve succeeded, else the index+1 of the first control
    point that could not be reached within the limits (the command then holds the last
    reachable configuration).

    ``initial_configuration()`` is the solution at the first control point (where the
    arm must start).
    """

    def __init__(self, times, points, modules: int = 4, module_geometry=geometry.TRUSSARM_II,
                 tool=(0.0, 0.0, 0.0), cost: Optional["redundancy.QuadraticCost"] = None):
        super().__init__()
        self._model = _ChainModel(modules, module_geometry, tool)
        t = as_finite_vector("times", times)
        pts = as_finite_matrix("points", points)
        if pts.shape != (t.size, 3) or t.size < 2:
            raise ParameterError("points", f"expected one 3-vector per time (>= 2), got "
                                           f"{pts.shape} for {t.size} times")
        dt = np.diff(t)
        if np.any(dt <= 0) or not np.allclose(dt, dt[0], rtol=1e-9, atol=1e-12):
            raise ParameterError("times", "expected increasing, uniformly spaced times")
        self._t, self._pts, self._dt = t, pts, float(dt[0])
        self._task = chain.Task(modules=self._model.modules, tool=tuple(self._model.tool))
        self._cost = cost if cost is not None else redundancy.QuadraticCost.home(
            self._model.modules, module_geometry)
        self._solutions = self._plan()
        if self._solutions[0] is None:
            raise ParameterError("points", f"the first control point {pts[0].tolist()} cannot "
                                           "be reached within the actuator limits")
        self._q0 = self._solutions[0]
        p = self._model.p
        # discrete state: [k_from (p), k_to (p), t_from, status]
        self._state = self.DeclareDiscreteState(2 * p + 2)
        # at initialization and at every control point t_j = t_0 + jΔT
        declare_samples(self, self._dt, self._advance, offset=float(t[0]), name="times")
        ticket = {self.discrete_state_ticket(self._state), self.time_ticket()}
        self.DeclareVectorOutputPort("command", p, self._command, prerequisites_of_calc=ticket)
        self.DeclareVectorOutputPort("command_rate", p, self._command_rate,
                                     prerequisites_of_calc=ticket)
        self.DeclareVectorOutputPort("desired_position", 3, self._desired,
                                     prerequisites_of_calc={self.time_ticket()})
        self.DeclareVectorOutputPort(
            "status", 1, lambda c, o: o.SetAtIndex(0, c.get_discrete_state(self._state)
                                                    .GetAtIndex(2 * p + 1)),
            prerequisites_of_calc={self.discrete_state_ticket(self._state)})

    def initial_configuration(self) -> np.ndarray:
        return self._q0.copy()

    def initial_lengths(self) -> np.ndarray:
        return self._model.lengths(self._q0)

    def desired_at(self, t) -> np.ndarray:
        """The path at times ``t`` (piecewise linear through the control points)."""
        t = np.clip(np.asarray(t, float), self._t[0], self._t[-1])
        return np.stack([np.interp(t, self._t, self._pts[:, i]) for i in range(3)], -1)

    def _plan(self) -> tuple:
        """The configuration of every control point (class docstring), ``None`` from the
        first point that is not reachable within the actuator limits on."""
        out, guess = [], self._cost.home
        for x in self._pts:
            solution = redundancy.solve_within_limits(x, self._task, self._cost, guess,
                                                      self._model.geometry)
            if solution.status != "ok":
                break
            out.append(solution.q)
            guess = solution.q
        return tuple(out) + (None,) * (len(self._pts) - len(out))

    def solution(self, j: int) -> Optional[np.ndarray]:
        """The configuration solved for control point ``j`` (``None``: not reachable, or
        after a point that is not)."""
        return None if self._solutions[j] is None else self._solutions[j].copy()

    def _index(self, time: float) -> int:
        return int(np.clip(np.floor((time - self._t[0]) / self._dt + 1e-9), 0,
                           self._t.size - 1))

    def _advance(self, context, discrete_state):
        """At control point ``j``: the ramp from the lengths reached to those of point
        ``j + 1`` (held at the last point, or after a point that could not be reached)."""
        p = self._model.p
        x = context.get_discrete_state(self._state).CopyToVector()
        j = self._index(context.get_time())
        status = x[2 * p + 1]
        k_from = self._model.lengths(self._q0) if j == 0 else x[p:2 * p]
        k_to = k_from
        if status == 0 and j + 1 < self._t.size:
            q_next = self._solutions[j + 1]
            if q_next is None:
                status = j + 2  # the index + 1 of the unreachable point
            else:
                k_to = self._model.lengths(q_next)
        new = np.concatenate([k_from, k_to, [self._t[j], status]])
        discrete_state.get_mutable_vector(self._state).SetFromVector(new)

    def _fraction(self, context, x):
        p = self._model.p
        return np.clip((context.get_time() - x[2 * p]) / self._dt, 0.0, 1.0)

    def _command(self, context, output):
        p = self._model.p
        x = context.get_discrete_state(self._state).value()
        s = self._fraction(context, x)
        output.SetFromVector(x[:p] + s * (x[p:2 * p] - x[:p]))

    def _command_rate(self, context, output):
        p = self._model.p
        x = context.get_discrete_state(self._state).value()
        moving = context.get_time() - x[2 * p] < self._dt
        output.SetFromVector((x[p:2 * p] - x[:p]) / self._dt if moving else np.zeros(p))

    def _desired(self, context, output):
        output.SetFromVector(self.desired_at(context.get_time()))


class FinePositioning(LeafSystem):
    """Fine positioning from a global position sensor (thesis chapter 6), every ``period`` s.

    .. pydrake_system::

        name: FinePositioning
        input_ports:
        - coarse_command
        - desired_position
        - measured_position
        - configuration
        output_ports:
        - command
        - correction_norm

    At each sample: ``δv = v − v̂`` (desired minus measured tip), ``δq = W_e⁻¹ [δv; 0]``
    (:func:`redundancy.fine_correction` at the arm's measured ``configuration``), mapped to
    the actuators ``δk = (∂k/∂q) δq``, and accumulated, ``Δk ← Δk + gain·δk``: the
    thesis's iterated ``q ← q + δq`` applied once per sample while the coarse layer moves
    on. ``command = coarse_command + Δk``. ``params``: the :class:`FineParams` (``period``,
    ``gain``; 1 is the thesis's full step), or its fields as keywords.
    ``correction_norm`` is ‖Δk‖ (m). A sample whose correction cannot be computed (``W₁``
    singular at the measured configuration, or a non-finite measurement: the
    :class:`~systems.common.validation.ParameterError` of the kernel) ends the simulation as a
    failure of this block (:func:`systems.common.sampling.declare_samples`).
    """

    def __init__(self, modules: int, params: Optional[FineParams] = None,
                 module_geometry=geometry.TRUSSARM_II, tool=(0.0, 0.0, 0.0),
                 cost: Optional["redundancy.QuadraticCost"] = None, **fields):
        super().__init__()
        self._params = record_or_fields(FineParams, params, fields)
        self._model = _ChainModel(modules, module_geometry, tool)
        self._period = float(self._params.period)
        self._gain = float(self._params.gain)
        self._task = chain.Task(modules=self._model.modules, tool=tuple(self._model.tool))
        self._cost = cost if cost is not None else redundancy.QuadraticCost.home(
            self._model.modules, module_geometry)
        self._partition = redundancy.default_partition(self._task, self._cost)[0]
        p = self._model.p
        self._coarse = self.DeclareVectorInputPort("coarse_command", p)
        self._desired = self.DeclareVectorInputPort("desired_position", 3)
        self._measured = self.DeclareVectorInputPort("measured_position", 3)
        self._q = self.DeclareVectorInputPort("configuration", p)
        self._offset = self.DeclareDiscreteState(p)

        def correct(context, discrete_state):
            q = self._q.Eval(context)
            dv = self._desired.Eval(context) - self._measured.Eval(context)
            try:
                dq = redundancy.fine_correction(q, dv, self._task, self._cost,
                                                self._partition)
            except ParameterError as exc:  # W₁ singular, or a non-finite measurement
                return str(exc)
            dk = self._model.actuator_jacobian(q) @ dq
            offset = context.get_discrete_state(self._offset).CopyToVector()
            discrete_state.get_mutable_vector(self._offset).SetFromVector(
                offset + self._gain * dk)

        # the first correction one period after the start; the measurement and the
        # reference are read at the same sample time
        declare_samples(self, self._period, correct, offset=self._period,
                        at_initialization=False)
        self.DeclareVectorOutputPort(
            "command", p, lambda c, o: o.SetFromVector(
                self._coarse.Eval(c) + c.get_discrete_state(self._offset).value()),
            prerequisites_of_calc={self._coarse.ticket(),
                                   self.discrete_state_ticket(self._offset)})
        self.DeclareVectorOutputPort(
            "correction_norm", 1, lambda c, o: o.SetAtIndex(
                0, float(np.linalg.norm(c.get_discrete_state(self._offset).value()))),
            prerequisites_of_calc={self.discrete_state_ticket(self._offset)})

    @property
    def params(self) -> FineParams:
        """The parameter record the block was built with."""
        return self._params


class RateResolution(LeafSystem):
    """Resolved-motion-rate control of the equivalent model (thesis 4.1, 5.6).

    .. pydrake_system::

        name: RateResolution
        input_ports:
        - desired_velocity
        output_ports:
        - configuration
        - tip_position

    A continuous state ``q`` (3n) with ``q̇ = W_e⁻¹ [v̇; 0]`` (:func:`redundancy.resolve_rates`:
    the tip moves at ``desired_velocity`` and the configuration stays on the optimal
    manifold ``N(q) = 0`` of the quadratic cost). There is no position feedback: an error in
    the commanded velocity (e.g. a velocity held between trajectory points) accumulates,
    which is what the thesis's velocity-tracking study measures. No actuator limits are
    applied (the study is of the equivalent discrete model).
    """

    def __init__(self, q0, modules: int = 4, module_geometry=geometry.TRUSSARM_II,
                 tool=(0.0, 0.0, 0.0), cost: Optional["redundancy.QuadraticCost"] = None):
        super().__init__()
        self._model = _ChainModel(modules, module_geometry, tool)
        q0 = _modules_of("q0", q0, self._model.modules)
        self._task = chain.Task(modules=self._model.modules, tool=tuple(self._model.tool))
        self._cost = cost if cost is not None else redundancy.QuadraticCost.home(
            self._model.modules, module_geometry)
        self._partition = redundancy.default_partition(self._task, self._cost)[0]
        self._v = self.DeclareVectorInputPort("desired_velocity", 3)
        self.DeclareContinuousState(BasicVector(q0))
        self.DeclareVectorOutputPort(
            "configuration", self._model.p, lambda c, o: o.SetFromVector(
                c.get_continuous_state_vector().CopyToVector()),
            prerequisites_of_calc={self.xc_ticket()})
        self.DeclareVectorOutputPort(
            "tip_position", 3, lambda c, o: o.SetFromVector(
                self._model.tip(c.get_continuous_state_vector().CopyToVector())),
            prerequisites_of_calc={self.xc_ticket()})

    def DoCalcTimeDerivatives(self, context, derivatives):
        q = context.get_continuous_state_vector().CopyToVector()
        qdot = redundancy.resolve_rates(q, self._v.Eval(context), self._task, self._cost,
                                        self._partition)
        derivatives.get_mutable_vector().SetFromVector(qdot)
