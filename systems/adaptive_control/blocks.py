"""Joint-space model-reference adaptive controller (Tosunoglu 1986) as one Drake block.

See :class:`ModelReferenceAdaptiveController_` and :mod:`systems.adaptive_control.kernels`.
"""

import dataclasses as dc
import sys
from typing import List, Optional

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from systems.adaptive_control.kernels import (
    ErrorSystemDesign,
    error_system_design,
    per_unit_gains,
    pi_control,
    pi_gain_derivatives,
    structure4_control,
)
from systems.common.dynamics import model_for_scalar
from systems.common.kinematics import TASK_ROWS, jacobian, jdot_v, pose, task_error, task_rows
from systems.common.linalg import singular_values, solve_generic, values
from systems.common.sampling import check_period, declare_samples
from systems.common.scratch import ModelLaw, declare_workspace
from systems.common.validation import (
    ParameterError,
    as_finite_vector,
    one_of,
    record_or_fields,
    symmetric_positive_definite,
)

__all__ = [
    "ADAPTATIONS",
    "COORDINATES",
    "OUTPUTS",
    "MracParams",
    "ModelReferenceAdaptiveController_",
    "ModelReferenceAdaptiveController",
]

#: Adaptation laws (``adaptation``): structure 4 (3.69); ``pi``, the proportional-plus-
#: integral adaptation of the hyperstability design (I. D. Landau, *Adaptive Control: The
#: Model Reference Approach*, Marcel Dekker, 1979), beyond the thesis (its structures 1–3
#: are lost); none.
ADAPTATIONS = ("structure4", "pi", "none")
#: Coordinates of the error system: joint space, or the hand (chapter 4; the block's
#: ``params.coordinates``).
COORDINATES = ("joint", "hand")
#: What the ``control`` output is (``output``): motor voltages or joint torques.
OUTPUTS = ("voltage", "torque")


def _fail(field: str, expected: str, got) -> None:
    raise ParameterError(field, f"expected {expected}, got {got!r}")


def _choice(field: str, value, allowed) -> None:
    if value not in allowed:
        _fail(field, f"one of {sorted(allowed)}", value)


@dc.dataclass(frozen=True)
class MracParams:
    """The parameters of :class:`ModelReferenceAdaptiveController`, checked once, on
    construction (a :class:`~systems.common.validation.ParameterError` naming the field).

    Design: ``K1``, ``K2`` (negative, one per joint) and optional ``K3`` (integral
    feedback, positive; empty = none) place the error poles; ``Q`` (times I, > 0) is the
    Lyapunov weight (:func:`systems.adaptive_control.kernels.error_system_design`).

    Adaptation: ``adaptation`` (one of :data:`ADAPTATIONS`); ``R_gains``, ``S_gains``:
    three dimensionless per-unit gains each (the thesis's listed values, default the
    3-link simulation's ``R = (2, 3, 1)``, ``S = (2, 2, 1)`` [RM]), turned into SI
    matrices by :meth:`adaptation_gains` from the units of the signals: angles per rad,
    rates per rad/s, ``u_r`` and the adaptive output per ``voltage_base_V``, ``v`` per
    ``σ_max(C)`` (the ``v`` of a unit error) [G: the thesis's units are lost].
    ``adaptation_exponent`` ``k`` (within [-12, 12]): the adaptation matrices are ``10^k``
    times those of the gains (the thesis's ``Sᵢ = Rᵢ = 10^k I`` of the T3-776 runs, its
    ``k`` lost in the scan [G]; default 0). ``voltage_base_V``: the unit of ``u_r`` and
    the adaptive output (V, one value or one per motor, > 0; N·m for a torque output;
    empty: the motors' rating the block is given). Not a limit: a scale of the gains,
    which ``k`` absorbs (a base ×10 is the same loop as ``k`` + 0.5 with ``u_r`` per unit
    alike). A PI adaptation uses the same gains for its proportional part.

    Refresh: ``refresh_rate_hz``, the rate (> 0) of the model-based terms, null =
    continuous (the thesis's simulations: 6, 50, 200 Hz [V]).

    Hand: ``coordinates`` ``joint`` or ``hand`` (chapter 4: the error in the hand
    frame's ``task`` rows, a name of :data:`systems.common.kinematics.TASK_ROWS`, as many
    as joints; emergency stop when ``σ_min(J)`` falls below ``min_singular_value`` or the
    hand error exceeds ``stop_tolerance`` (m or rad) after ``stop_after_s`` s, 0 = never;
    the defaults are ours [G], the thesis stops the arm [V]).

    ``implemented_gain_scale``: factor (> 0) on K1, K2, K3 in the law the controller
    implements, while ``P`` (so ``v`` and ``V``) keeps the design (default 1: the
    controller is its design; another value is a controller that departs from the
    design, the falsifier of the Lyapunov identity (3.72)); the scaled gains must keep
    the error dynamics Hurwitz.

    The scenario's ``!ModelReferenceAdaptive`` controller is this record plus the loop's
    own settings: its YAML keys are these fields. What needs the arm or the motors (the
    number of joints, the hand frame, the rating) is checked by the block.
    """

    K1: List[float] = dc.field(default_factory=list)
    K2: List[float] = dc.field(default_factory=list)
    K3: List[float] = dc.field(default_factory=list)
    Q: float = 1.0
    adaptation: str = "structure4"
    R_gains: List[float] = dc.field(default_factory=lambda: [2.0, 3.0, 1.0])
    S_gains: List[float] = dc.field(default_factory=lambda: [2.0, 2.0, 1.0])
    adaptation_exponent: float = 0.0
    voltage_base_V: List[float] = dc.field(default_factory=list)
    refresh_rate_hz: Optional[float] = None
    coordinates: str = "joint"
    task: str = "position"
    min_singular_value: float = 1e-3
    stop_after_s: float = 0.0
    stop_tolerance: float = 1e-2
    implemented_gain_scale: float = 1.0

    def __post_init__(self):
        _choice("coordinates", self.coordinates, COORDINATES)
        _choice("task", self.task, TASK_ROWS)
        for field in ("min_singular_value", "stop_after_s", "stop_tolerance"):
            if not getattr(self, field) >= 0:
                _fail(field, "a value >= 0", getattr(self, field))
        n = len(self.K1)
        if not n or n != len(self.K2):
            _fail("K2", f"as many gains as K1 ({n})", self.K2)
        if len(self.K3) and len(self.K3) != n:
            _fail("K3", f"none or as many gains as K1 ({n})", self.K3)
        if not self.Q > 0:
            _fail("Q", "a weight > 0 (Q = weight x I)", self.Q)
        _choice("adaptation", self.adaptation, ADAPTATIONS)
        for field in ("R_gains", "S_gains"):
            values = getattr(self, field)
            if len(values) != 3 or not all(v > 0 for v in values):
                _fail(field, "three gains > 0", values)
        values = self.voltage_base_V
        if len(values) and (len(values) not in (1, n)
                            or not all(np.isfinite(v) and v > 0 for v in values)):
            _fail("voltage_base_V", f"one voltage > 0 V or one per motor ({n})", values)
        if not (np.isfinite(self.adaptation_exponent)
                and -12.0 <= self.adaptation_exponent <= 12.0):
            _fail("adaptation_exponent", "a finite exponent k within [-12, 12] (gains x 10^k)",
                  self.adaptation_exponent)
        scale = self.implemented_gain_scale
        if not (np.isfinite(scale) and scale > 0):
            _fail("implemented_gain_scale", "a factor > 0 (1 = the controller is its design)",
                  scale)
        if self.refresh_rate_hz is not None and not (
                np.isfinite(self.refresh_rate_hz) and self.refresh_rate_hz > 0):
            _fail("refresh_rate_hz", "a rate > 0 Hz (or null for continuous)",
                  self.refresh_rate_hz)
        design = self.design()  # the error system's own checks of K1, K2, K3 and Q
        if scale != 1.0:
            # the implemented gains must still give Hurwitz error dynamics
            try:
                error_system_design(scale * design.K1, scale * design.K2, design.Q,
                                    K3=None if design.K3 is None else scale * design.K3)
            except ParameterError as exc:
                raise ParameterError("implemented_gain_scale",
                                     f"{scale:g} x the design's gains: {exc}") from None

    def design(self) -> ErrorSystemDesign:
        """The :class:`~systems.adaptive_control.kernels.ErrorSystemDesign` of the gains."""
        return error_system_design(self.K1, self.K2, self.Q,
                                   K3=self.K3 if len(self.K3) else None)

    @property
    def refresh_period(self) -> float:
        """Seconds between refreshes of the model terms (0 = continuous)."""
        return 0.0 if self.refresh_rate_hz is None else 1.0 / self.refresh_rate_hz

    def voltage_base(self, n: int, rating=None) -> np.ndarray:
        """The unit of ``u_r`` and the adaptive output per motor (n values):
        ``voltage_base_V``, or where it is empty the motors' ``rating`` (one value or n;
        ``None``: none, an error naming ``voltage_base_V``)."""
        values = self.voltage_base_V if len(self.voltage_base_V) else rating
        if values is None or np.size(values) == 0:
            _fail("voltage_base_V", "the voltage unit of the per-unit adaptation gains (V) "
                  "when the motors have no rating (voltage_limit or the motors' rating)", [])
        values = np.asarray(values, float).reshape(-1)
        if values.size == 1:
            return np.full(n, values[0])
        if values.size != n:
            _fail("voltage_base_V", f"1 or {n} values", values.tolist())
        return values

    def adaptation_gains(self, design: ErrorSystemDesign, voltage_base):
        """SI ``(R₁, R₂, R₃), (S₁, S₂, S₃)`` of the per-unit ``R_gains``, ``S_gains``
        times ``10^k`` (``k`` = ``adaptation_exponent``)
        (:func:`systems.adaptive_control.kernels.per_unit_gains`): ``v`` per
        ``σ_max(C)`` of ``design``, angles per rad, rates per rad/s, ``u_r`` and the
        output per ``voltage_base`` (one per joint: :meth:`voltage_base`)."""
        v_unit = float(np.linalg.svd(design.C, compute_uv=False).max())
        scale = 10.0 ** float(self.adaptation_exponent)
        return per_unit_gains([scale * r for r in self.R_gains], [scale * g for g in self.S_gains],
                              v_unit=v_unit, u_unit=voltage_base)


def _motor_arrays(motor, n):
    """``D, K_T, R, K_b`` (length n each) of a duck-typed motor object, checked."""
    arrays = {}
    for name in ("D", "K_T", "R", "K_b"):
        if not hasattr(motor, name):
            raise ParameterError("motor", f"expected an object with attribute {name!r} "
                                 f"(per-joint D, K_T, R, K_b), got {type(motor).__name__}")
        value = np.asarray(getattr(motor, name), dtype=float).reshape(-1)
        if value.size == 1:
            value = np.full(n, value[0])
        arrays[name] = as_finite_vector(f"motor.{name}", value, n)
    for name in ("K_T", "R"):
        if np.any(arrays[name] <= 0):
            raise ParameterError(f"motor.{name}",
                                 f"expected values > 0, got {arrays[name].tolist()}")
    for name in ("D", "K_b"):
        if np.any(arrays[name] < 0):
            raise ParameterError(f"motor.{name}",
                                 f"expected values >= 0, got {arrays[name].tolist()}")
    return arrays


def _diagonal_or_none(M):
    """The diagonal of ``M`` when every off-diagonal entry is exactly 0, else ``None``.
    A matrix-vector product with such an ``M`` is the elementwise product with its
    diagonal to the last bit (each row sums one product and exact zeros)."""
    M = np.asarray(M, dtype=float)
    d = np.diag(M).copy()
    return d if np.array_equal(M, np.diag(d)) else None


def _gain_triple(name, gains, n):
    try:
        gains = tuple(gains)
    except TypeError as exc:
        raise ParameterError(name, "expected three matrices (for x_p1, x_p2, u_r)") from exc
    if len(gains) != 3:
        raise ParameterError(name, "expected three matrices (for x_p1, x_p2, u_r), "
                             f"got {len(gains)}")
    return tuple(symmetric_positive_definite(f"{name}[{i}]", g, n) for i, g in enumerate(gains))


#: This module, given to ``TemplateSystem.define`` (which otherwise inspects the call
#: stack to find it: tens of milliseconds per template at import).
_SCOPE = sys.modules[__name__]


@TemplateSystem.define("ModelReferenceAdaptiveController_", T_list=(float, AutoDiffXd),
                       scope=_SCOPE)
def ModelReferenceAdaptiveController_(T):
    class Impl(LeafSystem_[T], ModelLaw):
        """Model-reference adaptive control with optional integral feedback (Tosunoglu 1986).

        .. pydrake_system::

            name: ModelReferenceAdaptiveController
            input_ports:
            - estimated_state
            - reference_state
            - reference_acceleration
            - reference_input
            output_ports:
            - control
            - error
            - augmented_error
            - v
            - lyapunov
            - model_terms
            - controller_state

        (``augmented_error`` only with integral feedback, ``params.K3`` given;
        ``model_terms``, the held ``[vec M; Cv; τ_g]``, only with ``refresh_period > 0``;
        ``controller_state``, the continuous state, only when there is one.)

        Plant (voltage output, simplified DC motors [G], see :mod:`systems.adaptive_control.dc_motor`)::

            (A_p(q) + J_m) θ̈ + (D + K_T K_b / R) θ̇ + g + f = (K_T / R) V

        The rotor inertia ``J_m`` is in the model plant as reflected rotor inertia, so its
        ``CalcMassMatrix`` is ``Â + Ĵ``; ``g + f`` is ``Cv − τ_g`` in Drake's sign
        (``M v̇ + Cv = τ_g + τ``).  With ``output="torque"`` the arm is driven by torques
        and the motor terms are omitted.

        Law, with ``e = x_r − x_p = [e₁; e₂]`` (e₁ = θ_r − θ_p, e₂ = θ̇_r − θ̇_p), the
        integral state ``e_a3`` (``ė_a3 = −e₁``, only with ``K3``) and
        ``e_a = [e₁; e₂; e_a3]``:

        * desired plant acceleration ``θ̈_p* = θ̈_r − (K₁ e₁ + K₂ e₂ [+ K₃ e_a3])``; if the
          plant follows it, ``ė₂ = θ̈_r − θ̈_p = K₁ e₁ + K₂ e₂ + K₃ e_a3``, i.e. ``ė = A e``
          (``ė_a = A_a e_a``);
        * model-based part ``u_p′ = (R/K_T)[M θ̈_p* + (D + K_T K_b/R) θ̇_p + Cv − τ_g]``
          (voltage) or ``u_p′ = M θ̈_p* + Cv − τ_g`` (torque); the model plant's own force
          elements (e.g. URDF joint damping) are *not* compensated — viscous friction is the
          motor's ``D``;
        * adaptive part ``u_p″`` (added in the units of the output): ``"structure4"``
          ``Σᵢ Rᵢ v xᵢᵀ Sᵢ xᵢ`` with ``x₁ = q_p``, ``x₂ = θ̇_p``, ``x₃ = u_r``, ``v = BᵀP e_a``
          (3.69); ``"pi"`` ``Σᵢ (K_Iᵢ + Rᵢ′ v xᵢᵀ Sᵢ′) xᵢ`` with ``K̇_Iᵢ = Rᵢ v xᵢᵀ Sᵢ``
          (continuous states, initial 0); ``"none"`` 0;
        * ``u_p = u_p′ + u_p″``.

        Provenance (tags as in :mod:`systems.adaptive_control.kernels`): the error system,
        ``v = BᵀPe``, the integral feedback and the plant/reference-model structure are
        verbatim-level reconstructions [RH]; structure 4 is reconstructed from the
        Lyapunov function (3.71)–(3.72) [RH/RM]; the form of ``u_p′`` (exact model-based
        cancellation giving ``ė = Ae``) is its stated purpose, written out here; the PI
        adaptation is Landau's (1979) proportional-plus-integral law, offered beyond the
        thesis, and the simplified DC-motor voltage form a guess [G] (the thesis's
        structures 1–3 and chapter 5 are lost); the refresh of the nonlinear terms at a
        fixed rate follows the simulations (6 Hz / 50 Hz / 200 Hz) [V].

        Refresh
            ``refresh_period > 0``: ``M``, ``Cv`` and ``τ_g`` of the model are computed from
            the current ``x_p`` at initialization and every ``refresh_period`` s into a
            discrete state (n² + 2n, ``M`` row-major) and held; ``θ̈_p*``, the motor terms
            and the adaptation are evaluated continuously with the held terms.
            ``refresh_period == 0``: everything is evaluated at each evaluation.

        State
            Continuous: ``[e_a3 (n, with K3); vec K_I1; vec K_I2; vec K_I3 (n² each, row
            major, with "pi")]``, all initially 0.  Discrete: the held model terms (with
            ``refresh_period > 0``).

        Parameters
        ----------
        model_plant, model_context
            The controller's model of the arm (float ``MultibodyPlant``, n positions =
            n velocities) and a context holding its parameters.
        params : MracParams
            The design (``K1``, ``K2``, ``K3``, ``Q``: an n-joint
            :class:`~systems.adaptive_control.kernels.ErrorSystemDesign`), the adaptation
            and its per-unit gains, the refresh rate of the model terms, the coordinates
            (joint or hand, with the emergency-stop settings) and the implemented gain
            scale; or give its fields as keywords instead (``K1=..., K2=...``), never both.
            The law's ``R``, ``S`` are :meth:`MracParams.adaptation_gains` (SI); with
            ``refresh_rate_hz`` the model terms are held ``1 / refresh_rate_hz`` s; with
            ``implemented_gain_scale`` ≠ 1 the law implements that factor on ``K₁, K₂
            (, K₃)`` while ``P``, ``v`` and ``V`` keep the design; in hand coordinates
            ``e`` is the task-space error ``[e_x; ẋ_r − ẋ_p]`` of the hand frame between
            the reference robot's and the plant's joint states, ``θ̈* = J_p⁻¹(ẍ_r − K e −
            J̇_p θ̇_p)`` replaces ``θ̈_r − K e``, and the adaptive part uses ``J_pᵀ v`` [G].
        motor
            Any object with per-joint arrays ``D``, ``K_T``, ``R``, ``K_b`` (e.g.
            :class:`systems.adaptive_control.dc_motor.DcMotorParameters`); required for
            ``output="voltage"``, ignored for ``"torque"``.
        rating
            The motors' voltage rating (V, one value or one per motor; ``None``: none):
            the unit of the per-unit gains where ``params.voltage_base_V`` is empty
            (:meth:`MracParams.voltage_base`).
        hand_frame
            The hand frame of the controller's model (a frame name), required in hand
            coordinates, ignored in joint space.
        output
            ``"voltage"`` (default) or ``"torque"``.
        """

        def _construct(self, model_plant, model_context, params=None, *, motor=None,
                       rating=None, hand_frame=None, output="voltage", converter=None,
                       **fields):
            LeafSystem_[T].__init__(self, converter)
            params = record_or_fields(MracParams, params, fields)
            self._params = params
            self._rating = rating
            self._hand_frame = hand_frame
            n = model_plant.num_velocities()
            # the hand settings (frame, rows, emergency stop) are the record's
            self._hand = params if params.coordinates == "hand" else None
            if model_plant.num_positions() != n:
                raise ParameterError(
                    "model_plant", "joint-space control needs num_positions == num_velocities "
                    f"(got {model_plant.num_positions()} and {n})")
            design = params.design()
            self._hand_rows = None if self._hand is None else list(task_rows(params.task))
            m_task = n if self._hand is None else len(self._hand_rows)
            if self._hand is not None and m_task != n:
                raise ParameterError(
                    "task", f"hand coordinates need as many task rows as joints ({n}), "
                    f"got {m_task}")
            if design.n_joints != n:
                raise ParameterError(
                    "K1", f"has {design.n_joints} gains, the model plant has {n} joints")
            self._adaptation = params.adaptation
            self._output = one_of("output", output, OUTPUTS)
            self._refresh = check_period(params.refresh_period, "refresh_rate_hz")
            R_si, S_si = params.adaptation_gains(design, params.voltage_base(n, rating))
            self._R = _gain_triple("R_gains", R_si, n)
            self._S = _gain_triple("S_gains", S_si, n)
            self._Rp = self._R  # the PI adaptation's proportional gains: the same
            self._Sp = self._S
            if self._output == "voltage":
                if motor is None:
                    raise ParameterError("motor", 'required for output="voltage"')
                m = _motor_arrays(motor, n)
                self._gain_V = m["R"] / m["K_T"]                      # R/K_T
                self._damping = m["D"] + m["K_T"] * m["K_b"] / m["R"]  # D + K_T K_b/R
            else:
                self._gain_V = None
                self._damping = None
            self._motor = motor
            self._design = design
            self._float_model = (model_plant, model_context)
            # The model's Context (its parameters) is the prototype of per-Context scratch
            # copies (one cache entry): each Context of this block sets the plant's (and,
            # in hand coordinates, the reference robot's) state in its own copies,
            # ``self._scratch(context)`` = (at x_p,) or (at x_p, at x_r).
            self._plant, prototype = model_for_scalar(model_plant, model_context, T)
            self._n = n
            copies = 1
            if self._hand is not None:
                if not (isinstance(hand_frame, str) and self._plant.HasFrameNamed(hand_frame)):
                    raise ParameterError("hand_frame", f"unknown frame {hand_frame!r} (hand "
                                         "coordinates need the hand frame of the model)")
                self._frame = self._plant.GetFrameByName(hand_frame)
                copies = 2
            self._scratch = declare_workspace(
                self, lambda: tuple(prototype.Clone() for _ in range(copies)),
                "model contexts at x_p (and x_r)")
            self._C = design.C
            self._P = design.P
            gain_scale = float(params.implemented_gain_scale)
            self._gain_scale = gain_scale
            self._K1 = np.diag(gain_scale * design.K1)
            self._K2 = np.diag(gain_scale * design.K2)
            self._K3 = None if design.K3 is None else np.diag(gain_scale * design.K3)
            # The float law's constants: the (diagonal) feedback gains as vectors, and the
            # adaptation matrices as their diagonals where they are diagonal (the
            # per-unit gains are), else as matrices (see _diagonal_or_none).
            self._k1 = gain_scale * design.K1
            self._k2 = gain_scale * design.K2
            self._k3 = None if design.K3 is None else gain_scale * design.K3
            R_used, S_used = ((self._Rp, self._Sp) if self._adaptation == "pi"
                              else (self._R, self._S))
            self._adaptive_terms = tuple(
                (_diagonal_or_none(Ri), Ri, _diagonal_or_none(Si), Si)
                for Ri, Si in zip(R_used, S_used))

            self.estimated_state = self.DeclareVectorInputPort("estimated_state", 2 * n)
            self.reference_state = self.DeclareVectorInputPort("reference_state", 2 * n)
            self.reference_acceleration = self.DeclareVectorInputPort(
                "reference_acceleration", n)
            self.reference_input = self.DeclareVectorInputPort("reference_input", n)
            if self._hand is not None:
                # Hand kinematics of plant and reference robot: computed once per context
                # and shared by the law, the error outputs and the PI derivatives.
                self._hand_entry = self.DeclareCacheEntry(
                    description="hand kinematics (e, J_p, J̇_p θ̇_p, ẍ_r)",
                    value_producer=ValueProducer(
                        allocate=lambda: AbstractValue.Make(()),
                        calc=self._calc_hand_kinematics),
                    prerequisites_of_calc={self.estimated_state.ticket(),
                                           self.reference_state.ticket(),
                                           self.reference_acceleration.ticket()},
                )

            self._n_integral = n if design.augmented else 0
            self._n_pi = 3 * n * n if self._adaptation == "pi" else 0
            n_xc = self._n_integral + self._n_pi
            if n_xc:
                self.DeclareContinuousState(n_xc)

            self._held = None
            if self._refresh > 0:
                self._held = self.DeclareDiscreteState(n * n + 2 * n)
                declare_samples(self, self._refresh, self._refresh_update,
                                name="refresh_period")

            self.control = self.DeclareVectorOutputPort("control", n, self._calc_control)
            self.error = self.DeclareVectorOutputPort("error", 2 * n, self._calc_error)
            self.augmented_error = None
            if design.augmented:
                self.augmented_error = self.DeclareVectorOutputPort(
                    "augmented_error", 3 * n, self._calc_augmented_error)
            self.v = self.DeclareVectorOutputPort("v", n, self._calc_v)
            self.lyapunov = self.DeclareVectorOutputPort("lyapunov", 1, self._calc_lyapunov)
            self.model_terms = None
            if self._held is not None:
                self.model_terms = self.DeclareStateOutputPort("model_terms", self._held)
            self.controller_state = None
            if n_xc:
                self.controller_state = self.DeclareVectorOutputPort(
                    "controller_state", n_xc, self._calc_controller_state,
                    prerequisites_of_calc={self.xc_ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(
                self, *other._float_model, other._params, motor=other._motor,
                rating=other._rating, hand_frame=other._hand_frame, output=other._output,
                converter=converter)

        # ------------------------------------------------------------ accessors
        @property
        def params(self) -> MracParams:
            """The parameter record the block was built with."""
            return self._params

        @property
        def design(self) -> ErrorSystemDesign:
            return self._design

        @property
        def hand_frame(self):
            """The hand frame's name in hand coordinates, ``None`` in joint space."""
            return None if self._hand is None else self._hand_frame

        @property
        def gain_scale(self) -> float:
            """Factor on the design's gains in the implemented law (1: the design)."""
            return self._gain_scale

        @property
        def refresh_period(self) -> float:
            return self._refresh

        @property
        def coordinates(self) -> str:
            """``"joint"`` or ``"hand"`` (one of :data:`COORDINATES`)."""
            return COORDINATES[0] if self._hand is None else COORDINATES[1]

        # ------------------------------------------------------------ pieces
        def _xc(self, context):
            if self._n_integral + self._n_pi == 0:
                return np.zeros(0)
            return context.get_continuous_state_vector().CopyToVector()

        def _error_parts(self, context):
            """``(x_p, e (2n), e_a (2n or 3n))``."""
            x_p = self.estimated_state.Eval(context)
            if self._hand is None:
                e = self.reference_state.Eval(context) - x_p
            else:
                e = self._hand_kinematics(context)[0]
            if self._n_integral:
                e_a = np.concatenate([e, self._xc(context)[:self._n]])
            else:
                e_a = e
            return x_p, e, e_a

        def _hand_kinematics(self, context):
            """Hand coordinates (chapter 4): ``(e, J_p, J̇_p θ̇_p, ẍ_r)`` with
            ``e = [e_x; ẋ_r − ẋ_p]``, the pose error ``e_x`` (position, and the orientation
            error ``½ Σ u_p × u_r``), and the pieces of the law: ``J_p``, ``J̇_p θ̇_p`` and
            the reference hand acceleration ``ẍ_r = J_r θ̈_r + J̇_r θ̇_r``.  A cache entry:
            evaluated once per context (read-only arrays for the callers)."""
            return self._hand_entry.Eval(context)

        def _calc_hand_kinematics(self, context, value):
            n, plant = self._n, self._plant
            x_p = self.estimated_state.Eval(context)
            x_r = self.reference_state.Eval(context)
            pc, rc = self._scratch(context)
            plant.SetPositionsAndVelocities(pc, x_p)
            plant.SetPositionsAndVelocities(rc, x_r)
            X_p = pose(plant, pc, self._frame)
            X_r = pose(plant, rc, self._frame)
            rows = self._hand_rows
            J_p = jacobian(plant, pc, self._frame, rows, check=False)
            J_r = jacobian(plant, rc, self._frame, rows, check=False)
            e1 = task_error(X_r, X_p, rows, orientation="lwp", check=False)
            e2 = J_r @ x_r[n:] - J_p @ x_p[n:]
            xdd_r = (J_r @ self.reference_acceleration.Eval(context)
                     + jdot_v(plant, rc, self._frame, rows, check=False))
            bias_p = jdot_v(plant, pc, self._frame, rows, check=False)
            value.set_value((np.concatenate([e1, e2]), J_p, bias_p, xdd_r))

        def _emergency_stop(self, context, e, J_p):
            hand = self._hand
            sigma = singular_values(values(J_p))
            if sigma[-1] < hand.min_singular_value:
                raise RuntimeError(
                    f"emergency stop: hand Jacobian nearly singular (sigma_min = "
                    f"{sigma[-1]:.3g} < {hand.min_singular_value:g}) at t = "
                    f"{context.get_time():.3f} s: keep singular configurations out of the "
                    "commands")
            if hand.stop_after_s > 0 and context.get_time() > hand.stop_after_s:
                size = float(np.max(np.abs(values(e[:self._n]))))
                if size > hand.stop_tolerance:
                    raise RuntimeError(
                        f"emergency stop: hand error {size:.3g} still above "
                        f"{hand.stop_tolerance:g} after {hand.stop_after_s:g} s")

        def _pi_gains(self, context):
            n = self._n
            k = self._xc(context)[self._n_integral:]
            return tuple(k[i * n * n:(i + 1) * n * n].reshape(n, n) for i in range(3))

        def _model_terms(self, context, x_p):
            """``(M, Cv, τ_g)``: held (refresh > 0) or at ``x_p`` now."""
            n = self._n
            if self._held is not None:
                h = context.get_discrete_state(self._held).CopyToVector()
                return h[:n * n].reshape(n, n), h[n * n:n * n + n], h[n * n + n:]
            plant, pc = self._plant, self._scratch(context)[0]
            plant.SetPositionsAndVelocities(pc, x_p)
            return (plant.CalcMassMatrix(pc), plant.CalcBiasTerm(pc),
                    plant.CalcGravityGeneralizedForces(pc))

        def _refresh_update(self, context, discrete_state):
            x_p = self.estimated_state.Eval(context)
            plant, pc = self._plant, self._scratch(context)[0]
            plant.SetPositionsAndVelocities(pc, x_p)
            M = plant.CalcMassMatrix(pc)
            Cv = plant.CalcBiasTerm(pc)
            tau_g = plant.CalcGravityGeneralizedForces(pc)
            discrete_state.get_mutable_vector(self._held).SetFromVector(
                np.concatenate([np.asarray(M).reshape(-1), Cv, tau_g]))

        def _adaptive_part(self, context, x_p, v):
            n = self._n
            if self._adaptation == "none":
                return None
            u_r = self.reference_input.Eval(context)
            x1, x2 = x_p[:n], x_p[n:]
            if self._adaptation == "structure4":
                return structure4_control(v, x1, x2, u_r, self._R, self._S)
            return pi_control(self._pi_gains(context), v, x1, x2, u_r, self._Rp, self._Sp)

        def _law_float(self, context):
            """The law for ``T = float``: the arithmetic of :meth:`_law_generic` (the same
            operations in the same order, the diagonal gains' products elementwise: the
            same numbers), with the choices resolved at construction and the pieces
            inlined (each input and state read once, no per-sample dispatch); products are
            ``ndarray.dot``, the BLAS call ``@`` makes for a third of its per-call cost."""
            n = self._n
            x_p = self.estimated_state.Eval(context)
            hand = self._hand
            if hand is None:
                e = self.reference_state.Eval(context) - x_p
            else:
                e, J_p, bias_p, xdd_r = self._hand_kinematics(context)
            xc = (context.get_continuous_state_vector().CopyToVector()
                  if self._n_integral + self._n_pi else None)
            feedback = self._k1 * e[:n] + self._k2 * e[n:]
            if self._n_integral:
                e_a = np.concatenate([e, xc[:n]])
                feedback = feedback + self._k3 * e_a[2 * n:]
            else:
                e_a = e
            if hand is None:
                qdd_star = self.reference_acceleration.Eval(context) - feedback
            else:
                self._emergency_stop(context, e, J_p)
                # θ̈* = J_p⁻¹ (ẍ_p* − J̇_p θ̇_p) with ẍ_p* = ẍ_r − feedback
                qdd_star = np.linalg.solve(J_p, xdd_r - feedback - bias_p)
            if self._held is not None:
                h = context.get_discrete_state(self._held).get_value()
                M, Cv, tau_g = h[:n * n].reshape(n, n), h[n * n:n * n + n], h[n * n + n:]
            else:
                plant, pc = self._plant, self._scratch(context)[0]
                plant.SetPositionsAndVelocities(pc, x_p)
                M = plant.CalcMassMatrix(pc)
                Cv = plant.CalcBiasTerm(pc)
                tau_g = plant.CalcGravityGeneralizedForces(pc)
            qdot = x_p[n:]
            torque = M.dot(qdd_star) + Cv - tau_g
            if self._output == "voltage":
                u = self._gain_V * (torque + self._damping * qdot)
            else:
                u = torque
            adaptation = self._adaptation
            if adaptation == "none":
                return u
            v = self._C.dot(e_a)
            if hand is not None:  # the task-space v acts on the joints through J_pᵀ [G]
                v = J_p.T.dot(v)
            u_r = self.reference_input.Eval(context)
            signals = (x_p[:n], qdot, u_r)
            # structure 4 (structure4_control): Σᵢ (Rᵢ v)(xᵢᵀ Sᵢ xᵢ)
            u2 = None
            for (r, Ri, s, Si), x in zip(self._adaptive_terms, signals):
                term = (Ri.dot(v) if r is None else r * v) * (
                    x.dot(Si.dot(x) if s is None else s * x))
                u2 = term if u2 is None else u2 + term
            if adaptation == "pi":  # pi_control: + Σᵢ K_Iᵢ xᵢ
                k = xc[self._n_integral:]
                for i, x in enumerate(signals):
                    u2 = u2 + k[i * n * n:(i + 1) * n * n].reshape(n, n).dot(x)
            return u + u2

        def _law_generic(self, context):
            """The law for any scalar type built on the kernels (matrix gains,
            :func:`structure4_control`, :func:`pi_control`): the law of ``AutoDiffXd``
            blocks, and for floats the reference the float law is tested against."""
            n = self._n
            x_p, e, e_a = self._error_parts(context)
            e1, e2 = e[:n], e[n:]
            feedback = self._K1 @ e1 + self._K2 @ e2
            if self._K3 is not None:
                feedback = feedback + self._K3 @ e_a[2 * n:]
            if self._hand is None:
                qdd_star = self.reference_acceleration.Eval(context) - feedback
                J_p = None
            else:
                _, J_p, bias_p, xdd_r = self._hand_kinematics(context)
                self._emergency_stop(context, e, J_p)
                # θ̈* = J_p⁻¹ (ẍ_p* − J̇_p θ̇_p) with ẍ_p* = ẍ_r − feedback
                rhs = xdd_r - feedback - bias_p
                qdd_star = (np.linalg.solve(J_p, rhs) if T is float
                            else solve_generic(J_p, rhs))
            M, Cv, tau_g = self._model_terms(context, x_p)
            qdot = x_p[n:]
            torque = M @ qdd_star + Cv - tau_g
            if self._output == "voltage":
                u = self._gain_V * (torque + self._damping * qdot)
            else:
                u = torque
            v = self._C @ e_a
            # hand coordinates: the task-space v acts on the joints through J_pᵀ [G]
            u2 = self._adaptive_part(context, x_p, v if J_p is None else J_p.T @ v)
            return u if u2 is None else u + u2

        _law = _law_float if T is float else _law_generic

        def reference_law(self, context):
            """The law composed of the kernels' calls (the AutoDiff law): for ``T = float``
            the reference that :meth:`evaluate_law`'s inlined arithmetic equals bit for bit
            (the tests compare them at random states)."""
            return self._law_generic(context)

        # ------------------------------------------------------------ outputs
        def _calc_control(self, context, output):
            output.SetFromVector(self._law(context))

        def _calc_error(self, context, output):
            output.SetFromVector(self._error_parts(context)[1])

        def _calc_augmented_error(self, context, output):
            output.SetFromVector(self._error_parts(context)[2])

        def _calc_v(self, context, output):
            output.SetFromVector(self._C @ self._error_parts(context)[2])

        def _calc_controller_state(self, context, output):
            output.SetFromVector(self._xc(context))

        def _calc_lyapunov(self, context, output):
            e_a = self._error_parts(context)[2]
            output.SetFromVector([e_a @ (self._P @ e_a)])

        def DoCalcTimeDerivatives(self, context, derivatives):
            n = self._n
            if self._n_integral and not self._n_pi:
                # integral feedback alone: ė_a3 = −e₁ (no e_a, no list to join)
                if self._hand is None:
                    e1 = (self.reference_state.Eval(context)[:n]
                          - self.estimated_state.Eval(context)[:n])
                else:
                    e1 = self._hand_kinematics(context)[0][:n]
                derivatives.get_mutable_vector().SetFromVector(-e1)
                return
            x_p, e, e_a = self._error_parts(context)
            parts = []
            if self._n_integral:
                parts.append(-e[:n])
            if self._n_pi:
                v = self._C @ e_a
                if self._hand is not None:
                    v = self._hand_kinematics(context)[1].T @ v
                dK = pi_gain_derivatives(v, x_p[:n], x_p[n:], self.reference_input.Eval(context),
                                         self._R, self._S)
                parts.extend(np.asarray(k).reshape(-1) for k in dK)
            if parts:
                derivatives.get_mutable_vector().SetFromVector(np.concatenate(parts))

    return Impl


ModelReferenceAdaptiveController = ModelReferenceAdaptiveController_[None]
