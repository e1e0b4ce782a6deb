"""Model-reference adaptive control with DC-motor actuators (Tosunoglu 1986): the family.

Config ``!ModelReferenceAdaptive``; loop :func:`build_adaptive_loop` with the
reference-model robot of :func:`build_reference_model`; measures tracking errors, overshoot, voltages and the Lyapunov function; plots
joint responses, tracking errors and input voltages; checks the thesis's claims.

Lyapunov check along the nonlinear run: with ``z′`` defined by the error equation itself,
``ė₂ = K₁e₁ + K₂e₂ (+ K₃e₃) + z′``, i.e. ``z′ = θ̈_r − θ̈_p − (K₁e₁ + K₂e₂ + K₃e₃)`` from
the logged accelerations, ``V̇ = −eᵀQe + 2vᵀz′`` (3.72) holds at every instant; the logged
``V = eᵀPe`` differentiated numerically is compared with it, and outside the region
``‖e‖ ≤ 2 λ_max(P) ‖z′‖ / λ_min(Q)`` V must decrease.  The metrics count the samples
tested and those outside the region (``lyapunov_samples_tested``, ``_outside``,
``lyapunov_max_bound_ratio``); the decrease fraction is ``None`` when none lies outside.
In an adaptive run ``z′`` defined this way also holds the adaptive part's acceleration,
which enlarges the region so that no sample lies outside it; the check bites on the
fixed-model run ``three_link_initial_error_fixed_model`` (``z′`` the model mismatch
alone, the error starting outside the region).

Adaptive against fixed model: every adaptive scenario has a twin ``<name>_no_adaptation``
(variant ``<variant>_no_adaptation``, ``adaptation: none``, all else equal); the claim is
the ratio of their rms tracking errors (:func:`claims`).
"""


import dataclasses as dc
from typing import Callable, List, Optional, Sequence

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import DiscreteTimeDelay, Saturation

from diagrams import plots
from diagrams.actuator_data import MOTOR_TABLES
from diagrams.builders import Built, LoopStart, add_constant, begin_loop, check_state, finish_loop
from diagrams.errors import fields_of
from diagrams.experiments.common import (
    SourceDocument,
    check_choice,
    check_joint_limits,
    claim_row,
    clears,
    end_effector_name,
    fail,
    initial_state,
    joint_target,
    not_tested,
)
from diagrams.robots import ModelPerturbation, RobotSource, make_controller_model
from systems.adaptive_control import error_system_design, per_unit_gains
from systems.adaptive_controller import (
    ADAPTATIONS,
    COORDINATES,
    HandCoordinates,
    ModelReferenceAdaptiveController,
)
from systems.dc_motor import (
    ACTUATOR_MODELS,
    DcMotorSimplified,
    MotorVoltageForTorque,
    motor_block,
)
from systems.joint_control import PdGravityController
from systems.kinematics import TASK_ROWS, jacobian, jdot_v
from systems.payload import PayloadStep
from systems.validation import ParameterError

SOURCE = SourceDocument(
    "adaptive_control", "Tosunoglu 1986, model-reference adaptive control",
    "S. Tosunoglu, \u201cControl of robotic manipulators: a Lyapunov-based model-reference "
    "adaptive control approach\u201d (with DC-motor actuator dynamics and integral feedback), "
    "PhD thesis, University of Florida, 1986.")

#: Window (s) over which steady-state errors are averaged.
STEADY_STATE_WINDOW_S = 0.5

#: Default motor voltage rating (V) [G]: the thesis gives none.  About 1.5 times the
#: largest voltage the T3-776 motor data (table 6.8: R = 15 ohm, K_T = 135.6 N m/A on
#: joint 2) need to hold the arm against gravity (962 V on joint 2 at the initial pose).
DEFAULT_VOLTAGE_LIMIT_V = 1500.0


@dc.dataclass
class ReferenceRobot:
    """The reference-model robot of :class:`ModelReferenceAdaptive`: PD + gravity gains of
    its own reference-input law ``u_r`` (one value or one per joint, N·m/rad, N·m·s/rad),
    its payload (kg, at ``payload_frame``, default the end effector) and a payload step
    (kg, added at ``payload_step_time_s``). Its start joints are ``command.q`` (at rest)
    unless ``q0`` (degrees) is given."""

    K_P: List[float] = dc.field(default_factory=lambda: [2000.0])
    K_D: List[float] = dc.field(default_factory=lambda: [1000.0])
    payload_kg: float = 0.0
    payload_frame: str = ""
    payload_step_kg: float = 0.0
    payload_step_time_s: float = 0.0
    q0: List[float] = dc.field(default_factory=list)


@dc.dataclass
class ModelReferenceAdaptive:
    """Lyapunov-based model-reference adaptive control, Tosunoglu 1986
    (``!ModelReferenceAdaptive``).

    ``K1``, ``K2`` (negative, per joint) and optional ``K3`` (integral feedback, positive)
    place the error poles; ``Q`` (times I) is the Lyapunov weight. ``adaptation``:
    ``structure4``, ``pi`` or ``none``; ``R_gains``, ``S_gains``: three dimensionless
    per-unit gains each (the thesis's listed values), turned into SI matrices by
    :func:`systems.adaptive_control.per_unit_gains` from the units of the signals: angles
    per rad, rates per rad/s, ``u_r`` and the adaptive voltage per ``voltage_limit``, ``v``
    per ``σ_max(C)`` (the ``v`` of a unit error) [G: the thesis's units are lost].
    ``voltage_limit``: the motors' voltage rating (V, one value or one per motor), a
    Drake ``Saturation`` block between the controller and the motors; the thesis gives no
    rating, so it is a guess [G] (default 1500 V: about 1.5 times the largest voltage the
    T3-776 motor data need to hold the arm against gravity, 962 V on joint 2 at the
    initial pose). ``refresh_rate_hz``: rate of the model-based terms (null = continuous; > 0).
    ``measurement_delay_s``, ``implementation_delay_s``: one-sample delays (0 = none).
    ``plant_actuator``: ``third_order`` or ``second_order`` motors on the plant.
    ``motors``: the motor tables (``t3_776`` or ``three_link``, tables 6.8/6.9).
    ``coordinates``: ``joint`` or ``hand`` (chapter 4: the error in the end-effector
    frame's ``task`` rows, as many as joints; emergency stop when ``σ_min(J)`` falls below
    ``min_singular_value`` or the hand error exceeds ``stop_tolerance`` after
    ``stop_after_s`` s, 0 = never).
    """

    K1: List[float] = dc.field(default_factory=list)
    K2: List[float] = dc.field(default_factory=list)
    K3: List[float] = dc.field(default_factory=list)
    Q: float = 1.0
    adaptation: str = "structure4"
    R_gains: List[float] = dc.field(default_factory=lambda: [2.0, 3.0, 1.0])
    S_gains: List[float] = dc.field(default_factory=lambda: [2.0, 2.0, 1.0])
    refresh_rate_hz: Optional[float] = None
    measurement_delay_s: float = 0.0
    implementation_delay_s: float = 0.0
    plant_actuator: str = "third_order"
    motors: str = "three_link"
    reference: ReferenceRobot = dc.field(default_factory=ReferenceRobot)
    coordinates: str = "joint"
    task: str = "position"
    min_singular_value: float = 1e-3
    stop_after_s: float = 0.0
    stop_tolerance: float = 1e-2
    voltage_limit: List[float] = dc.field(default_factory=lambda: [DEFAULT_VOLTAGE_LIMIT_V])

    def validate(self) -> None:
        check_choice("coordinates", self.coordinates, COORDINATES)
        check_choice("task", self.task, TASK_ROWS)
        for field in ("min_singular_value", "stop_after_s", "stop_tolerance"):
            if not getattr(self, field) >= 0:
                fail(field, "a value >= 0", getattr(self, field))
        if not self.K1 or len(self.K1) != len(self.K2):
            fail("K2", f"as many gains as K1 ({len(self.K1)})", self.K2)
        if self.K3 and len(self.K3) != len(self.K1):
            fail("K3", f"none or as many gains as K1 ({len(self.K1)})", self.K3)
        if not self.Q > 0:
            fail("Q", "a weight > 0 (Q = weight x I)", self.Q)
        check_choice("adaptation", self.adaptation, ADAPTATIONS)
        for field in ("R_gains", "S_gains"):
            values = getattr(self, field)
            if len(values) != 3 or not all(v > 0 for v in values):
                fail(field, "three gains > 0", values)
        limits = self.voltage_limit
        if (len(limits) not in (1, len(self.K1))
                or not all(np.isfinite(v) and v > 0 for v in limits)):
            fail("voltage_limit", f"one rating > 0 V or one per motor ({len(self.K1)})",
                 limits)
        if self.refresh_rate_hz is not None and not (
                np.isfinite(self.refresh_rate_hz) and self.refresh_rate_hz > 0):
            fail("refresh_rate_hz", "a rate > 0 Hz (or null for continuous)",
                 self.refresh_rate_hz)
        for field in ("measurement_delay_s", "implementation_delay_s"):
            if not getattr(self, field) >= 0:
                fail(field, "a delay >= 0 s", getattr(self, field))
        check_choice("plant_actuator", self.plant_actuator, ACTUATOR_MODELS)
        check_choice("motors", self.motors, MOTOR_TABLES)
        ref = self.reference
        for field in ("payload_kg", "payload_step_kg", "payload_step_time_s"):
            if not getattr(ref, field) >= 0:
                fail(f"reference.{field}", "a value >= 0", getattr(ref, field))
        for field in ("K_P", "K_D"):
            gains = getattr(ref, field)
            if len(gains) == 0 or min(gains) < 0:
                fail(f"reference.{field}", "one gain >= 0 or one per joint", gains)
        self.design()  # the error system's own checks of K1, K2, K3 and Q

    def design(self):
        """The :class:`~systems.adaptive_control.ErrorSystemDesign` of the gains."""
        with fields_of("controller"):
            return error_system_design(self.K1, self.K2, self.Q, K3=self.K3 or None)


CONFIG = ModelReferenceAdaptive


def design_of(c):
    """The :class:`~systems.adaptive_control.ErrorSystemDesign` of a config."""
    return c.design()


@dc.dataclass
class ReferenceModel:
    """The reference-model robot of :func:`build_adaptive_loop`.

    ``motors``: its (simplified) DC motors, whose rotor inertias ``motors.J`` are in its
    plant; ``q_command``: the commanded joints (rad); ``K_P``, ``K_D``: gains of its own
    reference-input law (per joint); ``q0``: its start joints (default ``q_command``, at
    rest); a payload of ``payload_kg`` at ``payload_frame`` (default: the end effector)
    and a further ``payload_step_kg`` from ``payload_step_time_s`` (its weight only [G]);
    ``law``: replaces the reference-input law (see :func:`build_reference_model`);
    ``voltage_limit``: the rating of its motors (V, one value or one per joint; ``None`` =
    unlimited), a ``Saturation`` of ``u_r`` so that the ideal robot only asks for motions
    its (and the plant's) motors can make.
    """

    motors: object
    q_command: Sequence[float]
    K_P: object = 1.0
    K_D: object = 1.0
    q0: Optional[Sequence[float]] = None
    payload_kg: float = 0.0
    payload_frame: str = ""
    payload_step_kg: float = 0.0
    payload_step_time_s: float = 0.0
    law: Optional[Callable] = None
    voltage_limit: Optional[Sequence[float]] = None


def build_reference_model(robot: RobotSource, reference: ReferenceModel,
                          gravity=(0.0, 0.0, -9.81)):
    """The reference-model robot: the *ideal* manipulator as one sub-diagram.

    Its own nonlinear, coupled ``MultibodyPlant`` (nominal parameters, the reference motors'
    rotor inertias ``motors.J``, an optional payload), simplified DC motors with the
    reference parameters, and the reference input ``u_r`` that makes the ideal robot
    perform the commanded motion. The thesis leaves ``u_r`` to the task [G]; here it is the
    ideal robot's own PD + gravity law towards the commanded joints ``q_command``, turned
    into voltages for its motors (``MotorVoltageForTorque``). Replace it with
    ``reference.law``: a function ``law(model) -> LeafSystem`` given the ideal robot's own
    :class:`~diagrams.robots.ControllerModel`, returning a block with inputs
    ``estimated_state`` and ``desired_state`` (``[q_command; 0]``) and output
    ``generalized_force`` (e.g. a computed-torque law along a planned trajectory).

    Exported ports: output ``state`` (``x_r``), ``acceleration`` (``θ̈_r``) and
    ``reference_input`` (``u_r``, V). Returns ``(diagram, plant)``.
    """
    ref, motors = reference, reference.motors
    perturbation = ModelPerturbation(payload_kg=ref.payload_kg, payload_frame=ref.payload_frame)
    ideal = make_controller_model(robot, perturbation, gravity=gravity, rotor_inertia=motors.J)
    own_model = make_controller_model(robot, perturbation, gravity=gravity,
                                      rotor_inertia=motors.J)
    builder = DiagramBuilder()
    plant = builder.AddSystem(ideal.plant)
    plant.set_name("reference_plant")
    n = plant.num_velocities()
    law = builder.AddSystem(
        PdGravityController(own_model.plant, own_model.context, ref.K_P, ref.K_D)
        if ref.law is None else ref.law(own_model))
    law.set_name("reference_law")
    to_voltage = builder.AddSystem(MotorVoltageForTorque(motors))
    u_r = to_voltage.GetOutputPort("voltage")
    if ref.voltage_limit is not None:
        limit = np.asarray(ref.voltage_limit, float).reshape(-1)
        limit = np.full(n, limit[0]) if limit.size == 1 else limit
        if limit.size != n or not np.all(np.isfinite(limit)) or np.any(limit <= 0):
            raise ParameterError("reference.voltage_limit", "expected one rating > 0 V or "
                                 f"{n}, got {limit.tolist()}")
        saturation = builder.AddSystem(Saturation(-limit, limit))
        saturation.set_name("reference_voltage_limit")
        builder.Connect(u_r, saturation.get_input_port())
        u_r = saturation.get_output_port()
    motor = builder.AddSystem(DcMotorSimplified(motors))
    motor.set_name("reference_motors")
    command = add_constant(builder, np.concatenate([np.asarray(ref.q_command, float),
                                                    np.zeros(n)]), "command")
    state = plant.get_state_output_port()
    builder.Connect(state, law.GetInputPort("estimated_state"))
    builder.Connect(command.get_output_port(), law.GetInputPort("desired_state"))
    builder.Connect(law.GetOutputPort("generalized_force"), to_voltage.GetInputPort("desired_force"))
    builder.Connect(state, to_voltage.GetInputPort("estimated_state"))
    builder.Connect(u_r, motor.GetInputPort("voltage"))
    builder.Connect(state, motor.GetInputPort("estimated_state"))
    builder.Connect(motor.GetOutputPort("generalized_force"),
                    plant.get_applied_generalized_force_input_port())
    if ref.payload_step_kg > 0:
        frame = ideal.robot.frame(ref.payload_frame or ideal.robot.end_effector,
                                  "reference.payload_frame")
        step = builder.AddSystem(PayloadStep(
            frame.body().index(), frame.GetFixedPoseInBodyFrame().translation(),
            ref.payload_step_kg, ref.payload_step_time_s, gravity))
        builder.Connect(step.get_output_port(), plant.get_applied_spatial_force_input_port())
    builder.ExportOutput(state, "state")
    builder.ExportOutput(plant.get_generalized_acceleration_output_port(), "acceleration")
    builder.ExportOutput(u_r, "reference_input")
    diagram = builder.Build()
    diagram.set_name("reference_model")
    return diagram, plant


@dc.dataclass(kw_only=True)
class AdaptiveBuilt(Built):
    """The adaptive loop: the error-system design, the reference-model sub-diagram and its
    plant, the plant's motors, the hand-coordinate settings (``None``: joint space) and
    the motors' voltage ratings (V per motor, ``None``: no limit)."""

    design: object
    reference: object
    reference_plant: object
    motor: object
    hand: Optional[HandCoordinates]
    voltage_limit: Optional[np.ndarray] = None


def build_adaptive_loop(
    robot: RobotSource,
    design,
    plant_motors,
    reference: ReferenceModel,
    q0: Sequence[float],
    *,
    plant_actuator: str = "third_order",
    measurement_delay_s: float = 0.0,
    implementation_delay_s: float = 0.0,
    voltage_limit=None,
    gravity=(0.0, 0.0, -9.81),
    log_period: float = 0.0,
    meshcat=None,
    start: Optional[LoopStart] = None,
    **controller_options,
) -> AdaptiveBuilt:
    """Model-reference adaptive control with DC-motor actuators (Tosunoglu 1986).

    Blocks: the arm plant (rotor inertias from its file = ``plant_motors.J``) driven by its
    motors (``plant_actuator``, one of :data:`systems.dc_motor.ACTUATOR_MODELS`); the
    reference-model robot (:func:`build_reference_model` of ``reference``); the adaptive
    controller (:class:`systems.adaptive_controller.ModelReferenceAdaptiveController`,
    keyword ``controller_options``: ``adaptation``, ``R_gains``, ``S_gains``,
    ``refresh_period``, ``hand``) whose model of the arm is the reference robot's nominal
    description (the ideal manipulator it is asked to imitate: same payload and motors,
    without the later step). Optional measurement delay (plant state → controller) and
    implementation delay (controller → motors), as Drake ``DiscreteTimeDelay`` blocks of
    one sample. ``voltage_limit`` (V, one value or one per motor; ``None`` = none): the
    motors' rating, a Drake ``Saturation`` block ``|V| ≤ V̄`` right after the controller.

    Loggers: ``state``, ``reference_state``, ``reference_acceleration``,
    ``plant_acceleration``, ``voltage`` (applied, after the saturation),
    ``voltage_command`` (the controller's output), ``torque``, ``error`` (the augmented
    error with integral feedback), ``v``, ``lyapunov``.
    """
    for name, value in (("measurement_delay_s", measurement_delay_s),
                        ("implementation_delay_s", implementation_delay_s)):
        if not (np.isfinite(value) and value >= 0):
            raise ParameterError(name, f"expected a delay >= 0 s, got {value!r}")
    start = start or begin_loop(robot, gravity=gravity, with_model=False)
    builder, plant = start.builder, start.plant
    n = plant.num_velocities()
    reference_motors = reference.motors
    if reference_motors.n != n or plant_motors.n != n:
        raise ParameterError("motors", f"expected parameters for {n} joints, got "
                             f"{plant_motors.n} (plant) and {reference_motors.n} (reference)")
    J_plant = [plant.get_joint_actuator(i).default_rotor_inertia()
               for i in plant.GetJointActuatorIndices()]
    if len(J_plant) != n or not np.allclose(J_plant, plant_motors.J, rtol=1e-9):
        raise ParameterError("plant_motors.J", "expected the plant's rotor inertias "
                             f"{np.round(J_plant, 6).tolist()} (kg m^2), got "
                             f"{np.round(plant_motors.J, 6).tolist()}")
    motor = builder.AddSystem(motor_block(plant_motors, plant_actuator))
    motor.set_name("plant_motors")
    reference_diagram, reference_plant = build_reference_model(robot, reference, gravity)
    builder.AddSystem(reference_diagram)
    model = make_controller_model(
        robot, ModelPerturbation(payload_kg=reference.payload_kg,
                                 payload_frame=reference.payload_frame),
        gravity=gravity, rotor_inertia=reference_motors.J)
    controller = builder.AddSystem(ModelReferenceAdaptiveController(
        model.plant, model.context, design, motor=reference_motors, output="voltage",
        **controller_options))
    controller.set_name("controller")
    delays = []
    measured = plant.get_state_output_port()
    if measurement_delay_s > 0:
        delay = builder.AddSystem(DiscreteTimeDelay(measurement_delay_s, 1, 2 * n))
        delay.set_name("measurement_delay")
        builder.Connect(measured, delay.get_input_port())
        measured = delay.get_output_port()
        delays.append(delay)
    command = controller.GetOutputPort("control")
    limit = None
    if voltage_limit is not None:
        limit = np.asarray(voltage_limit, float).reshape(-1)
        if limit.size == 1:
            limit = np.full(n, limit[0])
        if limit.size != n or not np.all(np.isfinite(limit)) or np.any(limit <= 0):
            raise ParameterError("voltage_limit", f"expected one rating > 0 V or {n}, got "
                                 f"{limit.tolist()}")
        saturation = builder.AddSystem(Saturation(-limit, limit))
        saturation.set_name("voltage_limit")
        builder.Connect(command, saturation.get_input_port())
        command = saturation.get_output_port()
    applied = command
    if implementation_delay_s > 0:
        delay = builder.AddSystem(DiscreteTimeDelay(implementation_delay_s, 1, n))
        delay.set_name("implementation_delay")
        builder.Connect(command, delay.get_input_port())
        command = delay.get_output_port()
    builder.Connect(measured, controller.GetInputPort("estimated_state"))
    builder.Connect(reference_diagram.GetOutputPort("state"),
                    controller.GetInputPort("reference_state"))
    builder.Connect(reference_diagram.GetOutputPort("acceleration"),
                    controller.GetInputPort("reference_acceleration"))
    builder.Connect(reference_diagram.GetOutputPort("reference_input"),
                    controller.GetInputPort("reference_input"))
    builder.Connect(command, motor.GetInputPort("voltage"))
    builder.Connect(plant.get_state_output_port(), motor.GetInputPort("estimated_state"))
    builder.Connect(motor.GetOutputPort("generalized_force"),
                    plant.get_applied_generalized_force_input_port())
    error_port = "augmented_error" if design.augmented else "error"
    loggers = {
        "reference_state": reference_diagram.GetOutputPort("state"),
        "reference_acceleration": reference_diagram.GetOutputPort("acceleration"),
        "plant_acceleration": plant.get_generalized_acceleration_output_port(),
        "voltage": applied,
        "voltage_command": controller.GetOutputPort("control"),
        "torque": motor.GetOutputPort("generalized_force"),
        "error": controller.GetOutputPort(error_port),
        "v": controller.GetOutputPort("v"),
        "lyapunov": controller.GetOutputPort("lyapunov"),
    }
    x0 = np.concatenate([np.asarray(q0, float), np.zeros(n)])
    r0 = np.asarray(reference.q_command if reference.q0 is None else reference.q0, float)
    xr0 = check_state("reference initial", np.concatenate([r0, np.zeros(n)]), plant)
    x0 = check_state("initial", x0, plant)
    return finish_loop(
        start, controller, x0, loggers=loggers, log_period=log_period, meshcat=meshcat,
        name="adaptive_loop", built_type=AdaptiveBuilt,
        other_initial_states=[(reference_plant, xr0)]
        + [(d, np.concatenate([x0, x0])) for d in delays],
        design=design, reference=reference_diagram, reference_plant=reference_plant,
        motor=motor, hand=controller_options.get("hand"), voltage_limit=limit)


def _per_joint(values, n, field):
    values = np.asarray(values, float)
    if values.size == 1:
        return np.full(n, values[0])
    if values.size != n:
        fail(field, f"1 or {n} values", values.tolist())
    return values


#: Block parameter → config field, where the names differ.
_FIELDS = {"refresh_period": "refresh_rate_hz", "rows": "task", "hand.rows": "task",
           "actuator_model": "plant_actuator"}


def adaptation_gains(c, design, voltage_limit):
    """SI ``(R₁, R₂, R₃), (S₁, S₂, S₃)`` of config ``c``'s per-unit ``R_gains``,
    ``S_gains`` (:func:`systems.adaptive_control.per_unit_gains`): ``v`` per
    ``σ_max(C)``, angles per rad, rates per rad/s, ``u_r`` and the output per the motors'
    ``voltage_limit`` (V per joint)."""
    v_unit = float(np.linalg.svd(design.C, compute_uv=False).max())
    with fields_of("controller", {"u_unit": "voltage_limit"}):
        return per_unit_gains(c.R_gains, c.S_gains, v_unit=v_unit, u_unit=voltage_limit)


def build(scenario, meshcat=None) -> AdaptiveBuilt:
    c = scenario.controller
    source = scenario.robot.source()
    start = begin_loop(source, gravity=scenario.robot.gravity, with_model=False)
    plant, robot = start.plant, start.robot
    x0 = initial_state(scenario, plant, robot)
    n = plant.num_velocities()
    q_command = joint_target(scenario, plant, robot)
    design = c.design()
    if design.n_joints != n:
        fail("K1", f"{n} gains (one per joint)", list(c.K1))
    plant_motors, reference_motors = (f() for f in MOTOR_TABLES[c.motors])
    ref = c.reference
    reference_q0 = None
    if ref.q0:
        if len(ref.q0) != n:
            fail("reference.q0", f"{n} joint values", list(ref.q0))
        reference_q0 = np.deg2rad(ref.q0)
        check_joint_limits(reference_q0, plant, "controller.reference.q0", scenario)
    hand = None
    if c.coordinates == "hand":
        hand = HandCoordinates(frame=end_effector_name(scenario, robot), rows=c.task,
                               min_singular_value=c.min_singular_value,
                               stop_after_s=c.stop_after_s, stop_tolerance=c.stop_tolerance)
    limit = _per_joint(c.voltage_limit, n, "voltage_limit")
    reference = ReferenceModel(
        motors=reference_motors, q_command=q_command, q0=reference_q0,
        K_P=_per_joint(ref.K_P, n, "reference.K_P"), K_D=_per_joint(ref.K_D, n, "reference.K_D"),
        payload_kg=ref.payload_kg, payload_frame=ref.payload_frame,
        payload_step_kg=ref.payload_step_kg, payload_step_time_s=ref.payload_step_time_s,
        voltage_limit=limit)
    R_si, S_si = adaptation_gains(c, design, limit)
    with fields_of("controller", _FIELDS):
        return build_adaptive_loop(
            source, design, plant_motors, reference, x0[:n],
            plant_actuator=c.plant_actuator,
            measurement_delay_s=c.measurement_delay_s,
            implementation_delay_s=c.implementation_delay_s,
            voltage_limit=limit,
            gravity=scenario.robot.gravity, log_period=scenario.simulation.log_period,
            meshcat=meshcat, start=start,
            adaptation=c.adaptation, R_gains=R_si, S_gains=S_si,
            refresh_period=0.0 if c.refresh_rate_hz is None else 1.0 / c.refresh_rate_hz,
            hand=hand,
        )


def lyapunov_check(built, result, with_ratio=False):
    """``(t, V̇_numeric, V̇_bound, outside)`` along the run (see the module docstring);
    with ``with_ratio`` also ``ratio = ‖e‖ / (2 λ_max(P) ‖z′‖ / λ_min(Q))``.

    ``outside`` marks the samples with ``ratio > 1``: ``‖e‖ > 2 λ_max(P) ‖z′‖ / λ_min(Q)``,
    where ``V̇ < 0`` is guaranteed.
    """
    design = built.design
    t = result["lyapunov"].t
    V = result["lyapunov"].data[:, 0]
    e = result["error"].data
    v = result["v"].data
    z = _mismatch(built, result)
    Q = design.Q
    bound = -np.einsum("ki,ij,kj->k", e, Q, e) + 2.0 * np.einsum("ki,ki->k", v, z)
    Vdot = np.gradient(V, t)
    P_max = float(np.linalg.eigvalsh(design.P).max())
    Q_min = float(np.linalg.eigvalsh(Q).min())
    ratio = np.linalg.norm(e, axis=1) * Q_min / np.maximum(
        2.0 * P_max * np.linalg.norm(z, axis=1), 1e-300)
    outside = ratio > 1.0
    if with_ratio:
        return t, Vdot, bound, outside, ratio
    return t, Vdot, bound, outside


def _mismatch(built, result):
    """``z′ = θ̈_r − θ̈_p − (K₁e₁ + K₂e₂ (+ K₃e₃))`` from the logged accelerations (in
    hand coordinates, of the hand frame)."""
    design = built.design
    n = design.n_joints
    e = result["error"].data
    z = result["reference_acceleration"].data - result["plant_acceleration"].data
    hand = built.hand
    if hand is not None:
        z = _task_acceleration(built, hand, result["reference_state"].data,
                               result["reference_acceleration"].data) \
            - _task_acceleration(built, hand, result["state"].data,
                                 result["plant_acceleration"].data)
    K = [design.K1, design.K2] + ([design.K3] if design.augmented else [])
    for j, gain in enumerate(K):
        gain = np.asarray(gain, float)
        gain = np.diag(gain) if gain.ndim == 1 else gain
        z = z - e[:, j * n:(j + 1) * n] @ gain.T
    return z


def _task_acceleration(built, hand, states, accelerations):
    """``ẍ = J θ̈ + J̇ θ̇`` of the hand frame along logged joint states (hand coordinates)."""
    plant = built.plant
    ctx = plant.CreateDefaultContext()
    frame = built.robot.frame(hand.frame)
    out = np.empty((len(states), accelerations.shape[1]))
    for k, (x, qdd) in enumerate(zip(states, accelerations)):
        plant.SetPositionsAndVelocities(ctx, x)
        out[k] = jacobian(plant, ctx, frame, hand.rows) @ qdd + jdot_v(plant, ctx, frame, hand.rows)
    return out


def metrics(scenario, built, result) -> dict:
    n = built.plant.num_velocities()
    # joint-space tracking error q_r − q_p (deg), whatever coordinates the controller uses
    t = result["state"].t
    e = np.rad2deg(result["reference_state"].data[:, :n] - result["state"].data[:, :n])
    keep = t >= t[-1] - STEADY_STATE_WINDOW_S
    # overshoot of the plant past the commanded joints, in the direction of its motion
    q = np.rad2deg(result["state"].data[:, :n])
    q_c = np.rad2deg(joint_target(scenario, built.plant, built.robot))
    direction = np.sign(q_c - q[0])
    direction = np.where(direction == 0, 1.0, direction)
    overshoot = np.maximum(0.0, np.max((q - q_c) * direction, axis=0))
    q_r = np.rad2deg(result["reference_state"].data[:, :n])
    overshoot_r = np.maximum(0.0, np.max((q_r - q_c) * direction, axis=0))
    # overshoot of the ideal response: the plant ahead of the reference robot
    tracking_overshoot = np.maximum(0.0, np.max((q - q_r) * direction, axis=0))
    tl, Vdot, bound, outside, ratio = lyapunov_check(built, result, with_ratio=True)
    interior = slice(1, -1)  # np.gradient is one-sided at the ends
    out_mask = outside[interior]
    decrease = Vdot[interior][out_mask] <= 1e-9 * max(1.0, np.abs(Vdot).max())
    scale = np.abs(bound[interior]) + 1e-12
    applied = np.abs(result["voltage"].data)
    limit = built.voltage_limit
    # rms over the run of the logged (uniformly sampled) joint errors
    rms = np.sqrt(np.mean(e ** 2, axis=0))
    return {
        "adaptation": scenario.controller.adaptation,
        "discrepancy": discrepancy(scenario.controller),
        "rms_tracking_error_deg": rms.tolist(),
        "total_rms_tracking_error_deg": float(np.sqrt(np.sum(rms ** 2))),
        "max_tracking_error_deg": np.max(np.abs(e), axis=0).tolist(),
        "steady_state_error_deg": np.mean(np.abs(e[keep]), axis=0).tolist(),
        "max_steady_state_error_deg": float(np.max(np.mean(np.abs(e[keep]), axis=0))),
        # past the command in the direction of motion (includes the reference robot's own)
        "overshoot_deg": overshoot.tolist(),
        "max_overshoot_deg": float(overshoot.max()),
        "reference_overshoot_deg": overshoot_r.tolist(),
        "tracking_overshoot_deg": tracking_overshoot.tolist(),
        "max_tracking_overshoot_deg": float(tracking_overshoot.max()),
        "max_voltage": float(applied.max()),
        "max_voltage_per_motor": applied.max(axis=0).tolist(),
        "voltage_limit": None if limit is None else limit.tolist(),
        "max_voltage_command": float(np.max(np.abs(result["voltage_command"].data))),
        "saturated_fraction": (0.0 if limit is None else float(np.mean(np.any(
            np.abs(result["voltage_command"].data) > limit, axis=1)))),
        "max_torque": float(np.max(np.abs(result["torque"].data))),
        "lyapunov_samples_tested": int(out_mask.size),
        "lyapunov_samples_outside": int(np.count_nonzero(out_mask)),
        "lyapunov_max_bound_ratio": float(ratio[interior].max()),
        # None when no sample lies outside the bound region (nothing to test)
        "lyapunov_decrease_fraction": float(np.mean(decrease)) if decrease.size else None,
        "lyapunov_bound_median_rel_error": float(np.median(
            np.abs(Vdot[interior] - bound[interior]) / scale)),
        "final_lyapunov": float(result["lyapunov"].data[-1, 0]),
        "final_controller_error": float(np.max(np.abs(result["error"].data[-1, :n]))),
    }


def discrepancy(c) -> str:
    """The plant/model discrepancy of config ``c`` in words (for the claim rows)."""
    ref = c.reference
    parts = []
    if ref.payload_kg > 0:
        parts.append(f"model payload {ref.payload_kg:.4g} kg, plant none")
    if ref.payload_step_kg > 0:
        parts.append(f"+{ref.payload_step_kg:.4g} kg on the reference robot from "
                     f"t = {ref.payload_step_time_s:g} s")
    parts.append("motors table 6.9 (model) vs 6.8 (plant)")
    return "; ".join(parts)


def figures(scenario, built, result) -> dict:
    n = built.plant.num_velocities()
    t = result["state"].t
    deg = 180.0 / np.pi
    fig, axes = plots.figure(1, 3, width=13.0, height=3.6)
    ax = axes[0, 0]
    for j in range(n):
        line, = ax.plot(t, result["state"].data[:, j] * deg, label=f"$q_{{p{j + 1}}}$")
        ax.plot(result["reference_state"].t, result["reference_state"].data[:, j] * deg, "--",
                color=line.get_color(), lw=0.9)
    ax.set(xlabel="time $t$ (s)", ylabel="joint angle (deg)",
           title="plant (solid) and reference model (dashed)")
    ax.legend(ncols=min(n, 3))
    ax = axes[0, 1]
    joint_error = result["reference_state"].data[:, :n] - result["state"].data[:, :n]
    for j in range(n):
        ax.plot(t, joint_error[:, j] * deg, label=f"$e_{{{j + 1}}}$")
    ax.set(xlabel="time $t$ (s)", ylabel=r"tracking error $e_1 = q_r - q_p$ (deg)",
           title="tracking errors")
    ax.legend(ncols=min(n, 3))
    ax = axes[0, 2]
    for j in range(n):
        ax.plot(result["voltage"].t, result["voltage"].data[:, j], label=f"$V_{{{j + 1}}}$")
    if built.voltage_limit is not None:
        for sign in (1.0, -1.0):
            ax.axhline(sign * float(np.max(built.voltage_limit)), color="k", ls=":", lw=0.8)
    ax.set(xlabel="time $t$ (s)", ylabel="applied voltage (V)",
           title="actuator inputs (dotted: rating)")
    ax.legend(ncols=min(n, 3))
    fig2, axes2 = plots.figure()
    tl, Vdot, bound, _ = lyapunov_check(built, result)
    ax = axes2[0, 0]
    ax.plot(tl, Vdot, label=r"$\dot V$ (numerical, from logged $V = e^T P e$)")
    ax.plot(tl, bound, "--", label=r"$-e^T Q e + 2 v^T z'$")
    ax.set(xlabel="time $t$ (s)", ylabel=r"$\dot V$", title=f"{scenario.name}: Lyapunov rate")
    ax.legend()
    return {"response": fig, "lyapunov": fig2}


#: Adaptive against fixed model: the fixed-model twin's total rms tracking error must be at
#: least this many times the adaptive run's (a 20 % smaller error), far above the numerical
#: noise of the ratio (see :func:`claims`).
ADAPTATION_RATIO_MIN = 1.25
#: Integral feedback: the offset without it must exceed this (deg) and be at least
#: :data:`INTEGRAL_OFFSET_RATIO_MIN` times the offset with it.
OFFSET_MIN_DEG = 0.1
INTEGRAL_OFFSET_RATIO_MIN = 10.0
#: Steady-state error (deg) below which the T3-776 "error vanishes" claim holds (a limit
#: cycle, e.g. the 0.13 deg one of the delayed loop with R = S = I, does not pass).
T3_STEADY_STATE_MAX_DEG = 0.01
#: The Lyapunov check bites only on a run with at least this fraction of its samples
#: outside the bound region; V must decrease on at least LYAPUNOV_DECREASE_MIN of them.
LYAPUNOV_OUTSIDE_MIN = 0.1
LYAPUNOV_DECREASE_MIN = 0.99
#: A refresh-rate effect is "visible" when the peak tracking overshoot at the lower rate
#: exceeds the one at 200 Hz by more than this fraction of the latter (and the noise).
REFRESH_VISIBLE_REL = 0.1

#: (experiment, variant) of the adaptive runs that have a ``<variant>_no_adaptation`` twin.
ADAPTIVE_RUNS = (("three_link_mrac", "plain"), ("three_link_mrac", "integral"),
                 ("three_link_mrac", "integral_same_gains"), ("three_link_mrac", "hand"),
                 ("three_link_mrac", "refresh6"), ("t3_776_mrac", "50hz"),
                 ("t3_776_mrac", "200hz"), ("t3_776_mrac", "5hz"),
                 ("t3_776_mrac", "delay"))


def twin_variant(variant: str) -> str:
    """The variant of an adaptive run's fixed-model twin (``adaptation: none``)."""
    return f"{variant}_no_adaptation"


def claims(runs) -> list:
    """Claim rows of Tosunoglu 1986 from the runs present (by ``experiment``/``variant``);
    a claim whose runs are missing or failed is a *not tested* row naming them.

    * Adaptation matters: each run of :data:`ADAPTIVE_RUNS` against its fixed-model twin
      (``<variant>_no_adaptation``: the same scenario and discrepancy, ``adaptation:
      none``): ratio of the total rms tracking errors ``√Σⱼ rmsⱼ²`` (fixed / adaptive)
      ``≥`` :data:`ADAPTATION_RATIO_MIN`; and in both runs the applied voltages stay
      within the rating (``max_voltage ≤ voltage_limit``, the saturation block).
    * Integral feedback with the same K₁, K₂ (``plain`` against ``integral_same_gains``,
      and their twins): the offset without ``>`` :data:`OFFSET_MIN_DEG` and ``≥``
      :data:`INTEGRAL_OFFSET_RATIO_MIN` times the offset with it.
    * T3-776 (``50hz``, ``200hz``, ``5hz``, ``delay``): steady-state error ``<``
      :data:`T3_STEADY_STATE_MAX_DEG`.
    * Refresh rate (``50hz``, and the lower ``5hz``, against ``200hz``): the plant's peak
      overshoot of the reference robot's motion (``max (q_p − q_r)·sign(q_c − q_p(0))``,
      the plant ahead of the ideal response; the overshoot past the command is the
      reference robot's own, the same at every rate) at the lower
      rate exceeds the 200 Hz one by more than
      :data:`REFRESH_VISIBLE_REL` of it (a visible difference). In this model the
      reflected rotor inertias dominate ``M(q)``, which barely changes between refreshes:
      50 Hz against 200 Hz does not pass, 5 Hz does.
    * Lyapunov rate (3.72) on the fixed-model run ``initial_error_fixed_model`` (there
      ``z′`` is the model mismatch alone; in an adaptive run it also holds the adaptive
      part, and no sample lies outside the region): at least
      :data:`LYAPUNOV_OUTSIDE_MIN` of the samples outside the bound region, ``V``
      decreasing on ``≥`` :data:`LYAPUNOV_DECREASE_MIN` of them, and the numerical ``V̇``
      equal to ``−eᵀQe + 2vᵀz′`` (median relative difference ``< 1e-3``).

    Numerical noise, measured by running every scenario of the family twice, at RK3
    accuracy 1e-6 (max step 10 ms) and tightened (accuracy 1e-9, max step 1 ms; the
    same as ``bench/bench_claim_noise.py --only three_link`` / ``--only t3_776``), and
    comparing the claim metrics: the fixed/adaptive rms ratios moved by ≤ 6e-8
    (relative), the total rms errors by ≤ 6e-8, the steady-state errors by ≤ 1.5e-5
    (the delayed T3-776 run; ≤ 2e-7 elsewhere), the overshoots by ≤ 1e-6, the tracking
    overshoots of the refresh claim by ≤ 5e-8; the Lyapunov run's count of samples
    outside the region (1546 of 1599) and its decrease fraction did not change.  All are
    below :data:`~diagrams.experiments.common.NUMERICAL_NOISE_REL` (1e-4); runs are
    deterministic (no run-to-run noise).  Each test holds only when its margin exceeds
    ``NOISE_FACTOR`` times that noise (:func:`~diagrams.experiments.common.clears`); the
    thresholds above lie orders of magnitude beyond it.  The scenarios ship at accuracy
    1e-4 (about twice as fast): against 1e-6 the claims' metrics move by at most 2e-4 of
    themselves (the delayed run's steady-state error, 2e-7 deg against a 0.01 deg
    threshold) and the Lyapunov counts not at all; a test checks three scenarios against
    the noise band of ``clears``.
    """
    rows = []

    def row(reference, claim, measured, holds, condition, margin):
        rows.append(claim_row(SOURCE.key, f"Tosunoglu 1986, {reference}", claim, measured,
                              holds, condition=condition, margin=margin))

    def missing(reference, claim, *needs):
        rows.append(not_tested(SOURCE.key, f"Tosunoglu 1986, {reference}", claim, needs,
                               runs))

    def total(m):
        return float(np.sqrt(np.sum(np.square(m["rms_tracking_error_deg"]))))

    for experiment, variant in ADAPTIVE_RUNS:
        a = runs.metrics(experiment, variant)
        b = runs.metrics(experiment, twin_variant(variant))
        if not (a and b):
            missing(f"ch. 3/6, {experiment} {variant}: adaptive vs fixed model",
                    "the adaptation reduces the tracking error caused by the plant/model "
                    "discrepancy, with the motor voltages within their rating",
                    (experiment, variant), (experiment, twin_variant(variant)))
            continue
        ea, eb = total(a), total(b)
        ratio = eb / ea if ea > 0 else float("inf")
        ok_ratio, margin = clears(ratio, ADAPTATION_RATIO_MIN)
        over = [max(np.asarray(m["max_voltage_per_motor"]) - np.asarray(m["voltage_limit"]))
                for m in (a, b)]
        ok_v = all(o <= 0 for o in over)
        row(f"ch. 3/6, {experiment} {variant}: adaptive vs fixed model",
            "the adaptation reduces the tracking error caused by the plant/model "
            f"discrepancy ({a.get('discrepancy', 'see the scenario')}), with the motor "
            "voltages within their rating",
            f"rms tracking error {ea:.3g} deg adaptive, {eb:.3g} deg fixed model (ratio "
            f"{ratio:.3g}; per joint {np.round(a['rms_tracking_error_deg'], 3).tolist()} vs "
            f"{np.round(b['rms_tracking_error_deg'], 3).tolist()}); max |V| "
            f"{a['max_voltage']:.4g} / {b['max_voltage']:.4g} V, rating "
            f"{max(a['voltage_limit']):.4g} V",
            ok_ratio and ok_v,
            f"fixed/adaptive ratio of √Σ rms_j² ≥ {ADAPTATION_RATIO_MIN:g}; max |V| ≤ "
            "voltage_limit per motor in both runs",
            f"ratio {margin:+.3g} above {ADAPTATION_RATIO_MIN:g}; largest |V| − rating "
            f"{max(over):+.3g} V (≤ 0: the saturation block holds it)")

    for suffix, label in (("", "adaptive"), ("_no_adaptation", "fixed model")):
        plain = runs.metrics("three_link_mrac", "plain" + suffix)
        integral = runs.metrics("three_link_mrac", "integral_same_gains" + suffix)
        if not (plain and integral):
            missing(f"ch. 3, 3-link simulations ({label})",
                    "with a parameter mismatch a steady-state offset remains without "
                    "integral feedback; the integral feedback removes it (same K1, K2 in "
                    "both runs)", ("three_link_mrac", "plain" + suffix),
                    ("three_link_mrac", "integral_same_gains" + suffix))
            continue
        a, b = plain["max_steady_state_error_deg"], integral["max_steady_state_error_deg"]
        ok_a, margin_a = clears(a, OFFSET_MIN_DEG)
        ok_r, margin_r = clears(a / max(b, 1e-12), INTEGRAL_OFFSET_RATIO_MIN)
        row(f"ch. 3, 3-link simulations ({label})",
            "with a parameter mismatch a steady-state offset remains without integral "
            "feedback; the integral feedback removes it (same K1, K2 in both runs)",
            f"largest steady-state error {a:.3g} deg without, {b:.3g} deg with "
            f"(ratio {a / max(b, 1e-12):.3g})",
            ok_a and ok_r,
            f"offset without > {OFFSET_MIN_DEG:g} deg and ≥ {INTEGRAL_OFFSET_RATIO_MIN:g}× "
            "the offset with",
            f"{margin_a:+.3g} deg; ratio {margin_r:+.3g} above {INTEGRAL_OFFSET_RATIO_MIN:g}")

    t3 = {k: runs.metrics("t3_776_mrac", k) for k in ("50hz", "200hz", "5hz", "delay")}
    for key, m in t3.items():
        if not m:
            missing(f"ch. 6, T3-776 ({key})",
                    "with the payload discrepancy the system stays stable, tracks the "
                    "reference and the steady-state error vanishes with integral feedback",
                    ("t3_776_mrac", key))
        else:
            e = m["max_steady_state_error_deg"]
            ok, margin = clears(e, T3_STEADY_STATE_MAX_DEG, below=True)
            row(f"ch. 6, T3-776 ({key})",
                "with the payload discrepancy the system stays stable, tracks the reference "
                "and the steady-state error vanishes with integral feedback",
                f"largest steady-state error {e:.3g} deg (mean |e| over the last "
                f"{STEADY_STATE_WINDOW_S:g} s)", ok,
                f"steady-state error < {T3_STEADY_STATE_MAX_DEG:g} deg on every joint",
                f"{margin:.3g} deg")
    for key, rate, reference in (("50hz", 50, "ch. 6, Figs. 6.15-6.20"),
                                 ("5hz", 5, "ch. 6, refresh rate (5 Hz, beyond the thesis)")):
        if not (t3[key] and t3["200hz"]):
            missing(reference, f"refreshing the nonlinear terms at 200 Hz instead of {rate} "
                    "Hz gives a smoother response with smaller overshoot",
                    ("t3_776_mrac", key), ("t3_776_mrac", "200hz"))
            continue
        a, b = (t3[k]["max_tracking_overshoot_deg"] for k in (key, "200hz"))
        threshold = REFRESH_VISIBLE_REL * b
        ok, margin = clears(a - b, threshold)
        row(reference,
            f"refreshing the nonlinear terms at 200 Hz instead of {rate} Hz gives a "
            "smoother response with smaller overshoot",
            f"peak overshoot of the reference robot's motion {a:.4g} deg at {rate} Hz, "
            f"{b:.4g} deg at 200 Hz (difference {a - b:.3g} deg, {100 * (a - b) / b:.3g} %); "
            f"overshoot past the command {t3[key]['max_overshoot_deg']:.4g} / "
            f"{t3['200hz']['max_overshoot_deg']:.4g} deg (the reference robot's own)", ok,
            f"peak (q_p − q_r)·sign(motion) at {rate} Hz − at 200 Hz > "
            f"{100 * REFRESH_VISIBLE_REL:g} % "
            "of the 200 Hz value",
            f"{margin:+.3g} deg")

    lyap = runs.metrics("three_link_mrac", "initial_error_fixed_model")
    if not lyap:
        missing("ch. 3, (3.71)-(3.74)", "outside the region ‖e‖ ≤ 2 λmax(P) ‖z′‖ / λmin(Q) "
                "the Lyapunov function decreases (fixed model, the plant starting 5-35 deg "
                "from the reference robot)", ("three_link_mrac", "initial_error_fixed_model"))
    else:
        tested, outside = lyap["lyapunov_samples_tested"], lyap["lyapunov_samples_outside"]
        fraction = lyap["lyapunov_decrease_fraction"]
        share = outside / max(tested, 1)
        ok_o, margin_o = clears(share, LYAPUNOV_OUTSIDE_MIN)
        ok_d = fraction is not None and fraction >= LYAPUNOV_DECREASE_MIN
        rel = lyap["lyapunov_bound_median_rel_error"]
        row("ch. 3, (3.71)-(3.74)",
            "outside the region ‖e‖ ≤ 2 λmax(P) ‖z′‖ / λmin(Q) the Lyapunov function "
            "decreases (fixed model, the plant starting 5-35 deg from the reference robot)",
            f"{outside} of {tested} samples outside the region (largest ratio "
            f"{lyap['lyapunov_max_bound_ratio']:.3g}), V decreasing on "
            + ("none" if fraction is None else f"{100 * fraction:.1f} %")
            + f" of them; V̇ vs −eᵀQe + 2vᵀz′ median relative difference {rel:.2g}",
            ok_o and ok_d and rel < 1e-3,
            f"≥ {100 * LYAPUNOV_OUTSIDE_MIN:g} % of samples outside; V decreasing on "
            f"≥ {100 * LYAPUNOV_DECREASE_MIN:g} % of those; median relative difference "
            "< 1e-3",
            f"{100 * margin_o:+.3g} % of samples; decrease "
            + ("n/a" if fraction is None
               else f"{100 * (fraction - LYAPUNOV_DECREASE_MIN):+.3g} %"))
    return rows
