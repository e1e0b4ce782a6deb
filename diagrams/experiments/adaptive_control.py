"""Model-reference adaptive control with DC-motor actuators (Tosunoglu 1986): the family.

Config ``!ModelReferenceAdaptive``; loop :func:`build_adaptive_loop` with the
reference-model robot of :func:`build_reference_model`; measures tracking errors, overshoot, voltages and the Lyapunov function; plots
joint responses, tracking errors and input voltages; checks the thesis's claims.

Lyapunov check along the nonlinear run: with ``z′`` defined by the error equation itself,
``ė₂ = K₁e₁ + K₂e₂ (+ K₃e₃) + z′``, i.e. ``z′ = θ̈_r − θ̈_p − (K₁e₁ + K₂e₂ + K₃e₃)`` from
the logged accelerations, ``V̇ = −eᵀQe + 2vᵀz′`` (3.72) holds at every instant; the logged
``V = eᵀPe`` differentiated numerically is compared with it, and outside the region
``‖e‖ ≤ 2 λ_max(P) ‖z′‖ / λ_min(Q)`` V must decrease.
"""


import dataclasses as dc
from typing import Callable, List, Optional, Sequence

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import DiscreteTimeDelay

from diagrams import plots
from diagrams.actuator_data import MOTOR_TABLES
from diagrams.builders import Built, LoopStart, add_constant, begin_loop, check_state, finish_loop
from diagrams.errors import fields_of
from diagrams.experiments.common import (
    SourceDocument,
    check_choice,
    check_joint_limits,
    claim_row,
    end_effector_name,
    fail,
    initial_state,
    joint_target,
)
from diagrams.robots import ModelPerturbation, RobotSource, make_controller_model
from systems.adaptive_control import error_system_design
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
    ``structure4``, ``pi`` or ``none``; ``R_gains``, ``S_gains``: three scalars (times I)
    each. ``refresh_rate_hz``: rate of the model-based terms (null = continuous; > 0).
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
    ``law``: replaces the reference-input law (see :func:`build_reference_model`).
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
    motor = builder.AddSystem(DcMotorSimplified(motors))
    motor.set_name("reference_motors")
    command = add_constant(builder, np.concatenate([np.asarray(ref.q_command, float),
                                                    np.zeros(n)]), "command")
    state = plant.get_state_output_port()
    builder.Connect(state, law.GetInputPort("estimated_state"))
    builder.Connect(command.get_output_port(), law.GetInputPort("desired_state"))
    builder.Connect(law.GetOutputPort("generalized_force"), to_voltage.GetInputPort("desired_force"))
    builder.Connect(state, to_voltage.GetInputPort("estimated_state"))
    builder.Connect(to_voltage.GetOutputPort("voltage"), motor.GetInputPort("voltage"))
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
    builder.ExportOutput(to_voltage.GetOutputPort("voltage"), "reference_input")
    diagram = builder.Build()
    diagram.set_name("reference_model")
    return diagram, plant


@dc.dataclass(kw_only=True)
class AdaptiveBuilt(Built):
    """The adaptive loop: the error-system design, the reference-model sub-diagram and its
    plant, the plant's motors, and the hand-coordinate settings (``None``: joint space)."""

    design: object
    reference: object
    reference_plant: object
    motor: object
    hand: Optional[HandCoordinates]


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
    one sample.

    Loggers: ``state``, ``reference_state``, ``reference_acceleration``,
    ``plant_acceleration``, ``voltage``, ``torque``, ``error`` (the augmented error with
    integral feedback), ``v``, ``lyapunov``.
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
        "voltage": controller.GetOutputPort("control"),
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
        motor=motor, hand=controller_options.get("hand"))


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
    reference = ReferenceModel(
        motors=reference_motors, q_command=q_command, q0=reference_q0,
        K_P=_per_joint(ref.K_P, n, "reference.K_P"), K_D=_per_joint(ref.K_D, n, "reference.K_D"),
        payload_kg=ref.payload_kg, payload_frame=ref.payload_frame,
        payload_step_kg=ref.payload_step_kg, payload_step_time_s=ref.payload_step_time_s)
    with fields_of("controller", _FIELDS):
        return build_adaptive_loop(
            source, design, plant_motors, reference, x0[:n],
            plant_actuator=c.plant_actuator,
            measurement_delay_s=c.measurement_delay_s,
            implementation_delay_s=c.implementation_delay_s,
            gravity=scenario.robot.gravity, log_period=scenario.simulation.log_period,
            meshcat=meshcat, start=start,
            adaptation=c.adaptation, R_gains=tuple(c.R_gains), S_gains=tuple(c.S_gains),
            refresh_period=0.0 if c.refresh_rate_hz is None else 1.0 / c.refresh_rate_hz,
            hand=hand,
        )


def lyapunov_check(built, result):
    """``(t, V̇_numeric, V̇_bound, outside)`` along the run (see the module docstring).

    ``outside`` marks the samples with ``‖e‖ > 2 λ_max(P) ‖z′‖ / λ_min(Q)``.
    """
    design = built.design
    n = design.n_joints
    t = result["lyapunov"].t
    V = result["lyapunov"].data[:, 0]
    e = result["error"].data
    v = result["v"].data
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
    Q = design.Q
    bound = -np.einsum("ki,ij,kj->k", e, Q, e) + 2.0 * np.einsum("ki,ki->k", v, z)
    Vdot = np.gradient(V, t)
    P_max = float(np.linalg.eigvalsh(design.P).max())
    Q_min = float(np.linalg.eigvalsh(Q).min())
    outside = np.linalg.norm(e, axis=1) > 2.0 * P_max * np.linalg.norm(z, axis=1) / Q_min
    return t, Vdot, bound, outside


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
    e0 = e[0]
    overshoot = np.maximum(0.0, np.max(-e * np.sign(np.where(e0 == 0, 1.0, e0)), axis=0))
    tl, Vdot, bound, outside = lyapunov_check(built, result)
    interior = slice(1, -1)  # np.gradient is one-sided at the ends
    out_mask = outside[interior]
    decrease = Vdot[interior][out_mask] <= 1e-9 * max(1.0, np.abs(Vdot).max())
    scale = np.abs(bound[interior]) + 1e-12
    return {
        "max_tracking_error_deg": np.max(np.abs(e), axis=0).tolist(),
        "steady_state_error_deg": np.mean(np.abs(e[keep]), axis=0).tolist(),
        "max_steady_state_error_deg": float(np.max(np.mean(np.abs(e[keep]), axis=0))),
        "overshoot_deg": overshoot.tolist(),
        "max_overshoot_deg": float(overshoot.max()),
        "max_voltage": float(np.max(np.abs(result["voltage"].data))),
        "max_torque": float(np.max(np.abs(result["torque"].data))),
        "lyapunov_decrease_fraction": float(np.mean(decrease)) if decrease.size else 1.0,
        "lyapunov_bound_median_rel_error": float(np.median(
            np.abs(Vdot[interior] - bound[interior]) / scale)),
        "final_lyapunov": float(result["lyapunov"].data[-1, 0]),
        "final_controller_error": float(np.max(np.abs(result["error"].data[-1, :n]))),
    }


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
    ax.set(xlabel="time $t$ (s)", ylabel="input voltage (V)", title="actuator inputs")
    ax.legend(ncols=min(n, 3))
    fig2, axes2 = plots.figure()
    tl, Vdot, bound, _ = lyapunov_check(built, result)
    ax = axes2[0, 0]
    ax.plot(tl, Vdot, label=r"$\dot V$ (numerical, from logged $V = e^T P e$)")
    ax.plot(tl, bound, "--", label=r"$-e^T Q e + 2 v^T z'$")
    ax.set(xlabel="time $t$ (s)", ylabel=r"$\dot V$", title=f"{scenario.name}: Lyapunov rate")
    ax.legend()
    return {"response": fig, "lyapunov": fig2}


def claims(runs) -> list:
    """Claim rows of Tosunoglu 1986 from the runs present (by ``experiment``/``variant``:
    ``three_link_mrac`` variants ``plain``/``integral``; ``t3_776_mrac`` variants
    ``50hz``, ``200hz``, ``delay``)."""
    rows = []

    def row(reference, claim, measured, holds):
        rows.append(claim_row(SOURCE.key, f"Tosunoglu 1986, {reference}", claim, measured,
                              holds))

    plain = runs.metrics("three_link_mrac", "plain")
    integral = runs.metrics("three_link_mrac", "integral")
    if plain and integral:
        a, b = plain["max_steady_state_error_deg"], integral["max_steady_state_error_deg"]
        row("ch. 3, 3-link simulations",
            "with a parameter mismatch a steady-state offset remains without integral "
            "feedback; the integral feedback removes it",
            f"largest steady-state error {a:.3g} deg without, {b:.3g} deg with",
            a > 0.1 and b < 0.1)
    t3 = {k: runs.metrics("t3_776_mrac", k) for k in ("50hz", "200hz", "delay")}
    for key, m in t3.items():
        if m:
            row(f"ch. 6, T3-776 ({key})",
                "with the payload discrepancy the system stays stable, tracks the reference "
                "and the steady-state error vanishes with integral feedback",
                f"largest steady-state error {m['max_steady_state_error_deg']:.3g} deg, "
                f"V decreasing outside the bound region in "
                f"{100 * m['lyapunov_decrease_fraction']:.1f} % of samples",
                m["max_steady_state_error_deg"] < 0.1 and m["lyapunov_decrease_fraction"] > 0.99)
    if t3["50hz"] and t3["200hz"]:
        a, b = t3["50hz"]["max_overshoot_deg"], t3["200hz"]["max_overshoot_deg"]
        row("ch. 6, Figs. 6.15-6.20",
            "refreshing the nonlinear terms at 200 Hz instead of 50 Hz gives a smoother "
            "response with smaller overshoot",
            f"peak overshoot {a:.3g} deg at 50 Hz, {b:.3g} deg at 200 Hz", b <= a)
    return rows
