"""Armature-controlled DC motors, one per joint, direct drive (gear ratio 1).

The actuators of Tosunoglu 1986 (see :mod:`systems.adaptive_control.kernels`): the thesis's
chapter 5 is missing from the scan, so this is the standard armature-controlled DC motor
[G].

Per joint, in the arm's joint coordinates (θ = q, θ̇ = v):

* electrical part (this block):  ``L di/dt = V − R i − K_b θ̇``
* mechanical part (arm plant + this block's torque):
  ``(A_p(q) + J_m) θ̈ + D θ̇ + g + f = K_T i``

The rotor inertia ``J_m`` is **not** in the blocks: it belongs to the arm plant as the
reflected rotor inertia of the joint actuator (Drake ``drake:rotor_inertia``, gear ratio 1),
so that the plant's mass matrix is ``A_p(q) + J_m``. :class:`DcMotorParameters` carries
``J`` so that plants and the controllers' models can be built from the same data.
The viscous damping ``D`` of the motor *is* in the block's torque::

    third order   τ = K_T i − D θ̇                      (state i, initial 0)
    simplified    τ = (K_T / R)(V − K_b θ̇) − D θ̇        (L = 0, no state)

With L = 0 the joint equation becomes
``(A_p + J_m) θ̈ + (D + K_T K_b / R) θ̇ + g + f = (K_T / R) V``.

Units are SI throughout: J kg·m², D N·m·s/rad, K_T N·m/A, R Ω, K_b V·s/rad, L H.
"""

from __future__ import annotations

import dataclasses as dc
import sys

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from systems.common.validation import (
    ParameterError,
    as_finite_vector,
    one_of,
    record_or_fields,
)

#: 1 lbf·ft in N·m.
LBF_FT_TO_N_M = 1.3558179483
#: 1 lbm·ft² in kg·m².
LBM_FT2_TO_KG_M2 = 0.0421401101

_FIELDS = ("J", "D", "K_T", "R", "K_b", "L")

#: Motor models (:func:`motor_block`): ``"third_order"`` is :class:`DcMotor` (armature
#: current state, needs L > 0), ``"second_order"`` is :class:`DcMotorSimplified` (L = 0).
ACTUATOR_MODELS = ("third_order", "second_order")


@dc.dataclass(frozen=True, eq=False)
class DcMotorParameters:
    """Per-joint DC-motor parameters (SI), each a length-n array.

    Attributes
    ----------
    J
        Rotor inertia (kg·m²), reflected to the joint (gear ratio 1). Not used by the
        blocks: put it into the plant's actuator rotor inertia and the controllers' models.
    D
        Viscous damping (N·m·s/rad), ≥ 0.
    K_T
        Torque constant (N·m/A), > 0.
    R
        Armature resistance (Ω), > 0.
    K_b
        Back-EMF constant (V·s/rad), ≥ 0.
    L
        Armature inductance (H), ≥ 0 (0 = the simplified, second-order motor).
    """

    J: np.ndarray
    D: np.ndarray
    K_T: np.ndarray
    R: np.ndarray
    K_b: np.ndarray
    L: np.ndarray

    def __post_init__(self):
        values = {name: as_finite_vector(name, getattr(self, name)) for name in _FIELDS}
        sizes = {name: v.size for name, v in values.items()}
        if len(set(sizes.values())) != 1:
            raise ParameterError(
                "DcMotorParameters", "all fields need the same length (one entry per joint), "
                f"got {sizes}"
            )
        if sizes["J"] == 0:
            raise ParameterError("J", "expected at least one joint, got an empty vector")
        for name in ("J", "D", "K_b", "L"):
            if np.any(values[name] < 0):
                raise ParameterError(name, f"expected values >= 0, got {values[name].tolist()}")
        for name in ("K_T", "R"):
            if np.any(values[name] <= 0):
                raise ParameterError(name, f"expected values > 0, got {values[name].tolist()}")
        for name, v in values.items():
            v.setflags(write=False)
            object.__setattr__(self, name, v)

    @property
    def n(self) -> int:
        """Number of joints (motors)."""
        return int(self.R.size)

    def with_inductance(self, L) -> "DcMotorParameters":
        """A copy with inductance ``L`` (H): a scalar for every joint or a length-n vector."""
        if np.ndim(L) == 0:
            L = np.full(self.n, as_finite_vector("L", L, size=1)[0])
        return dc.replace(self, L=as_finite_vector("L", L, size=self.n))

    def simplified(self) -> "DcMotorParameters":
        """A copy with L = 0 (the second-order motor model)."""
        return self.with_inductance(0.0)

    def subset(self, indices) -> "DcMotorParameters":
        """The motors of the joints ``indices`` (e.g. ``range(3)``), in that order."""
        idx = np.asarray(list(indices), dtype=int)
        return DcMotorParameters(**{name: getattr(self, name)[idx] for name in _FIELDS})

    @classmethod
    def from_imperial(cls, J_lbm_ft2, D_lbf_ft_per_rad_s, K_T_lbf_ft_per_A, R_ohm,
                      K_b_V_per_rad_s, L_H) -> "DcMotorParameters":
        """Parameters from imperial units: J in lbm·ft², D in lbf·ft/(rad/s), K_T in
        lbf·ft/A (R Ω, K_b V/(rad/s) and L H are already SI)."""
        return cls(
            J=as_finite_vector("J", J_lbm_ft2) * LBM_FT2_TO_KG_M2,
            D=as_finite_vector("D", D_lbf_ft_per_rad_s) * LBF_FT_TO_N_M,
            K_T=as_finite_vector("K_T", K_T_lbf_ft_per_A) * LBF_FT_TO_N_M,
            R=R_ohm,
            K_b=K_b_V_per_rad_s,
            L=L_H,
        )


# --- kernels (elementwise; float or AutoDiffXd object arrays) ------------------------------

def current_derivative(p: DcMotorParameters, V, i, qdot):
    """``di/dt = (V − R i − K_b θ̇) / L`` (requires L > 0)."""
    return (V - p.R * i - p.K_b * qdot) / p.L


def motor_torque(p: DcMotorParameters, i, qdot):
    """``τ = K_T i − D θ̇`` of the third-order motor."""
    return p.K_T * i - p.D * qdot


def simplified_current(p: DcMotorParameters, V, qdot):
    """``i = (V − K_b θ̇) / R``: the current of the L = 0 motor."""
    return (V - p.K_b * qdot) / p.R


def simplified_torque(p: DcMotorParameters, V, qdot):
    """``τ = (K_T / R)(V − K_b θ̇) − D θ̇`` of the simplified (L = 0) motor."""
    return p.K_T * simplified_current(p, V, qdot) - p.D * qdot


def voltage_for_torque(p: DcMotorParameters, tau, qdot):
    """The voltage that makes the simplified motor deliver ``τ``: the inverse of
    :func:`simplified_torque`, ``V = (R / K_T)(τ + D θ̇) + K_b θ̇``."""
    return p.R / p.K_T * (tau + p.D * qdot) + p.K_b * qdot


def _check_parameters(parameters=None, fields=None) -> DcMotorParameters:
    """The block's record: ``parameters`` (a :class:`DcMotorParameters`) or one made of
    its ``fields`` (keywords ``J=..., D=..., ...``), never both."""
    if parameters is None and not fields:  # the motor has no default parameters
        raise ParameterError("parameters", "expected a DcMotorParameters, got None")
    return record_or_fields(DcMotorParameters, parameters, fields or {}, "parameters")


# --- blocks --------------------------------------------------------------------------------

#: This module, given to ``TemplateSystem.define`` (which otherwise inspects the call
#: stack to find it: tens of milliseconds per template at import).
_SCOPE = sys.modules[__name__]


@TemplateSystem.define("DcMotor_", T_list=(float, AutoDiffXd),
                       scope=_SCOPE)
def DcMotor_(T):
    class Impl(LeafSystem_[T]):
        """Third-order armature-controlled DC motors (one per joint, direct drive).

        .. pydrake_system::

            name: DcMotor
            input_ports:
            - voltage
            - estimated_state
            output_ports:
            - generalized_force
            - current

        Continuous state: the armature currents ``i`` (n, initial 0).
        ``L di/dt = V − R i − K_b θ̇``; output ``τ = K_T i − D θ̇`` with ``θ̇`` the
        velocity half of ``estimated_state = [q; v]`` (2n). ``current`` is ``i``.
        The rotor inertia ``J`` is not applied here: it belongs to the arm plant
        (actuator rotor inertia, gear ratio 1).

        Parameters
        ----------
        parameters
            :class:`DcMotorParameters` with every ``L > 0`` (for ``L = 0`` use
            :class:`DcMotorSimplified`), or its fields as keywords instead.
        """

        def _construct(self, parameters=None, converter=None, **fields):
            LeafSystem_[T].__init__(self, converter)
            p = _check_parameters(parameters, fields)
            if np.any(p.L <= 0):
                raise ParameterError(
                    "L", f"DcMotor needs inductances > 0, got {p.L.tolist()}; "
                    "for L = 0 use DcMotorSimplified (or parameters.simplified())"
                )
            self._p = p
            n = p.n
            self._n = n
            self.voltage = self.DeclareVectorInputPort("voltage", n)
            self.estimated_state = self.DeclareVectorInputPort("estimated_state", 2 * n)
            self.DeclareContinuousState(n)
            self.generalized_force = self.DeclareVectorOutputPort(
                "generalized_force", n, self._calc_torque,
                prerequisites_of_calc={
                    self.xc_ticket(), self.estimated_state.ticket(),
                },
            )
            self.current = self.DeclareVectorOutputPort(
                "current", n, self._calc_current, prerequisites_of_calc={self.xc_ticket()}
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._p, converter=converter)

        @property
        def parameters(self) -> DcMotorParameters:
            """The parameter record the block was built with (also :attr:`params`)."""
            return self._p

        params = parameters

        def _velocity(self, context):
            return self.estimated_state.Eval(context)[self._n:]

        def _current(self, context):
            return context.get_continuous_state_vector().CopyToVector()

        def DoCalcTimeDerivatives(self, context, derivatives):
            di = current_derivative(
                self._p, self.voltage.Eval(context), self._current(context),
                self._velocity(context),
            )
            derivatives.get_mutable_vector().SetFromVector(di)

        def _calc_torque(self, context, output):
            output.SetFromVector(
                motor_torque(self._p, self._current(context), self._velocity(context))
            )

        def _calc_current(self, context, output):
            output.SetFromVector(self._current(context))

    return Impl


@TemplateSystem.define("DcMotorSimplified_", T_list=(float, AutoDiffXd),
                       scope=_SCOPE)
def DcMotorSimplified_(T):
    class Impl(LeafSystem_[T]):
        """Simplified (second-order, L = 0) DC motors: no state, direct feedthrough.

        .. pydrake_system::

            name: DcMotorSimplified
            input_ports:
            - voltage
            - estimated_state
            output_ports:
            - generalized_force
            - current

        ``τ = (K_T / R)(V − K_b θ̇) − D θ̇`` and ``current = (V − K_b θ̇) / R`` (for
        logging), ``θ̇`` the velocity half of ``estimated_state = [q; v]`` (2n).
        The inductances in ``parameters`` are ignored. The rotor inertia ``J`` belongs to
        the arm plant.

        Parameters
        ----------
        parameters
            :class:`DcMotorParameters`, or its fields as keywords instead.
        """

        def _construct(self, parameters=None, converter=None, **fields):
            LeafSystem_[T].__init__(self, converter)
            p = _check_parameters(parameters, fields)
            self._p = p
            n = p.n
            self._n = n
            self.voltage = self.DeclareVectorInputPort("voltage", n)
            self.estimated_state = self.DeclareVectorInputPort("estimated_state", 2 * n)
            inputs = {self.voltage.ticket(), self.estimated_state.ticket()}
            self.generalized_force = self.DeclareVectorOutputPort(
                "generalized_force", n, self._calc_torque, prerequisites_of_calc=inputs
            )
            self.current = self.DeclareVectorOutputPort(
                "current", n, self._calc_current, prerequisites_of_calc=inputs
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._p, converter=converter)

        @property
        def parameters(self) -> DcMotorParameters:
            """The parameter record the block was built with (also :attr:`params`)."""
            return self._p

        params = parameters

        def _inputs(self, context):
            return self.voltage.Eval(context), self.estimated_state.Eval(context)[self._n:]

        def _calc_torque(self, context, output):
            output.SetFromVector(simplified_torque(self._p, *self._inputs(context)))

        def _calc_current(self, context, output):
            output.SetFromVector(simplified_current(self._p, *self._inputs(context)))

    return Impl


DcMotor = DcMotor_[None]
DcMotorSimplified = DcMotorSimplified_[None]


def motor_block(parameters, actuator_model: str = "third_order"):
    """The motor block of ``actuator_model`` (one of :data:`ACTUATOR_MODELS`):
    :class:`DcMotor` for ``"third_order"``, :class:`DcMotorSimplified` for
    ``"second_order"``.  Raises :class:`~systems.common.validation.ParameterError` naming
    ``actuator_model`` (or the motor parameter at fault)."""
    one_of("actuator_model", actuator_model, ACTUATOR_MODELS)
    if actuator_model == "third_order":
        return DcMotor(parameters)
    return DcMotorSimplified(parameters)


@TemplateSystem.define("MotorVoltageForTorque_", T_list=(float, AutoDiffXd),
                       scope=_SCOPE)
def MotorVoltageForTorque_(T):
    class Impl(LeafSystem_[T]):
        """Voltage command that makes the simplified motor apply a desired torque.

        ``V = (R / K_T)(τ + D θ̇) + K_b θ̇`` (:func:`voltage_for_torque`): puts a torque-level
        law (e.g. PD + gravity compensation) in front of a motor that takes voltages.

        .. pydrake_system::

            name: MotorVoltageForTorque
            input_ports:
            - desired_force
            - estimated_state
            output_ports:
            - voltage
        """

        def _construct(self, parameters=None, converter=None, **fields):
            LeafSystem_[T].__init__(self, converter)
            self._p = _check_parameters(parameters, fields)
            n = self._p.n
            self.desired_force = self.DeclareVectorInputPort("desired_force", n)
            self.estimated_state = self.DeclareVectorInputPort("estimated_state", 2 * n)
            self.DeclareVectorOutputPort("voltage", n, self._calc)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._p, converter=converter)

        @property
        def params(self) -> DcMotorParameters:
            """The parameter record the block was built with."""
            return self._p

        def _calc(self, context, output):
            n = self._p.n
            qdot = self.estimated_state.Eval(context)[n:]
            output.SetFromVector(
                voltage_for_torque(self._p, self.desired_force.Eval(context), qdot))

    return Impl


MotorVoltageForTorque = MotorVoltageForTorque_[None]
