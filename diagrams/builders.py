"""Builders: wire a plant, a controller block, sources and loggers into a Diagram.

Small ``add_*`` helpers add one piece to a ``DiagramBuilder`` and return it; the
``build_*`` functions assemble a whole closed loop and return a :class:`Built` whose
``diagram`` is what :func:`diagrams.simulation.simulate` and
:func:`diagrams.analysis.linearize` take. Visualisation is added only when a ``meshcat``
is given.
"""

from __future__ import annotations

import dataclasses as dc
from typing import Dict, Optional, Sequence

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from diagrams.robots import (
    ControllerModel,
    LoadedRobot,
    ModelPerturbation,
    RobotSource,
    add_robot_plant,
    make_controller_model,
)
from systems.joint_control import PdGravityController


@dc.dataclass
class Built:
    """A closed-loop diagram and handles to its parts.

    ``x0`` is the plant's initial state ``[q; v]``; :meth:`context` returns a fresh root
    context with it set.
    """

    diagram: object
    plant: object
    robot: LoadedRobot
    controller: object
    model: ControllerModel
    x0: np.ndarray
    parts: Dict[str, object] = dc.field(default_factory=dict)
    #: other plants of the diagram and their initial states (e.g. a reference-model robot),
    #: or discrete blocks (delay lines) and their initial discrete state
    other_initial_states: list = dc.field(default_factory=list)

    def context(self, x0: Optional[Sequence[float]] = None):
        context = self.diagram.CreateDefaultContext()
        plant_context = self.plant.GetMyMutableContextFromRoot(context)
        self.plant.SetPositionsAndVelocities(
            plant_context, self.x0 if x0 is None else np.asarray(x0, float)
        )
        for system, state in self.other_initial_states:
            sub = system.GetMyMutableContextFromRoot(context)
            if hasattr(system, "SetPositionsAndVelocities"):
                system.SetPositionsAndVelocities(sub, state)
            else:  # a delay line: its samples start at the initial value, not at zero
                sub.SetDiscreteState(np.asarray(state, float))
        return context


def add_logger(builder, port, name: str, period: float = 0.0):
    """Log ``port`` into a ``VectorLogSink`` named ``name`` (period 0 = every step)."""
    sink = LogVectorOutput(port, builder, publish_period=period)
    sink.set_name(name)
    return sink


def add_constant(builder, value, name: str):
    source = builder.AddSystem(ConstantVectorSource(np.asarray(value, float)))
    source.set_name(name)
    return source


def add_meshcat_visualizer(builder, scene_graph, meshcat):
    """Draw the scene in ``meshcat`` (only called when a Meshcat is given)."""
    from pydrake.geometry import MeshcatVisualizer

    return MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat)


def check_state(name: str, value, plant) -> np.ndarray:
    """A plant state ``[q; v]`` of the right size, finite."""
    from systems.validation import as_finite_vector

    return as_finite_vector(name, value, plant.num_positions() + plant.num_velocities())


@dc.dataclass
class LoopStart:
    """The first half of a closed loop: a builder holding the plant, and the controller's
    model. A family makes one with :func:`begin_loop`, reads joint counts and named
    configurations from ``plant``/``robot`` to size its targets, then hands it to a
    ``build_*`` function, so the robot file is parsed once per plant."""

    builder: object
    plant: object
    scene_graph: object
    robot: LoadedRobot
    model: ControllerModel


def begin_loop(robot: RobotSource, perturbation: Optional[ModelPerturbation] = None,
               gravity=(0.0, 0.0, -9.81), end_effector: str = "",
               with_model: bool = True) -> LoopStart:
    """A ``DiagramBuilder`` with the simulated plant, and the controller's model plant
    (``None`` with ``with_model=False``, for builders that make their own models)."""
    builder = DiagramBuilder()
    plant, scene_graph, loaded = add_robot_plant(builder, robot, gravity)
    model = (make_controller_model(robot, perturbation, end_effector=end_effector,
                                   gravity=gravity) if with_model else None)
    return LoopStart(builder, plant, scene_graph, loaded, model)


def close_loop(builder, plant, scene_graph, loaded, model, controller, desired, desired_port: str,
               q0, v0, *, loggers=(), log_period: float = 0.0, meshcat=None,
               name: str = "loop", parts=None) -> Built:
    """Wire ``plant → controller → plant`` with a ``desired`` source, add loggers, build.

    The controller must have an ``estimated_state`` input, an input ``desired_port`` fed
    by ``desired`` and a ``generalized_force`` output. Loggers: ``state`` (plant
    ``[q; v]``), ``torque`` and each controller output named in ``loggers``.
    """
    controller.set_name("controller")
    builder.Connect(plant.get_state_output_port(), controller.GetInputPort("estimated_state"))
    builder.Connect(desired.get_output_port(), controller.GetInputPort(desired_port))
    builder.Connect(controller.GetOutputPort("generalized_force"),
                    plant.get_applied_generalized_force_input_port())
    add_logger(builder, plant.get_state_output_port(), "state", log_period)
    add_logger(builder, controller.GetOutputPort("generalized_force"), "torque", log_period)
    for port in loggers:
        add_logger(builder, controller.GetOutputPort(port), port, log_period)
    if meshcat is not None:
        add_meshcat_visualizer(builder, scene_graph, meshcat)
    diagram = builder.Build()
    diagram.set_name(name)
    v0 = np.zeros(plant.num_velocities()) if v0 is None else v0
    x0 = check_state("initial", np.concatenate([np.asarray(q0, float), np.asarray(v0, float)]),
                     plant)
    all_parts = {"scene_graph": scene_graph, "desired": desired}
    all_parts.update(parts or {})
    return Built(diagram=diagram, plant=plant, robot=loaded, controller=controller, model=model,
                 x0=x0, parts=all_parts)


def build_joint_pd_loop(
    robot: RobotSource,
    K_P,
    K_D,
    q_desired: Sequence[float],
    q0: Sequence[float],
    v0: Optional[Sequence[float]] = None,
    *,
    period: float = 0.0,
    perturbation: Optional[ModelPerturbation] = None,
    gravity=(0.0, 0.0, -9.81),
    gravity_compensation: bool = True,
    log_period: float = 0.0,
    meshcat=None,
    start: Optional[LoopStart] = None,
) -> Built:
    """Plant + joint PD with gravity compensation (:class:`PdGravityController`).

    Loggers: ``state`` (plant ``[q; v]``), ``torque`` (controller output).
    """
    start = start or begin_loop(robot, perturbation, gravity)
    builder, plant, scene_graph, loaded, model = (
        start.builder, start.plant, start.scene_graph, start.robot, start.model)
    nv = plant.num_velocities()
    controller = builder.AddSystem(
        PdGravityController(model.plant, model.context, K_P, K_D, period, gravity_compensation)
    )
    x_desired = np.concatenate([np.asarray(q_desired, float), np.zeros(nv)])
    x_desired = check_state("command.q", x_desired, plant)
    desired = add_constant(builder, x_desired, "desired_state")
    return close_loop(builder, plant, scene_graph, loaded, model, controller, desired,
                      "desired_state", q0, v0, log_period=log_period, meshcat=meshcat,
                      name="joint_pd_loop")


def build_resolved_acceleration_loop(
    robot: RobotSource,
    end_effector: str,
    X_WD,
    q0: Sequence[float],
    v0: Optional[Sequence[float]] = None,
    *,
    method: str = "drrac",
    task="position",
    K_P=64.0,
    K_D=16.0,
    period: float = 0.003,
    damping=None,
    orientation: str = "quaternion",
    perturbation: Optional[ModelPerturbation] = None,
    gravity=(0.0, 0.0, -9.81),
    log_period: float = 0.0,
    meshcat=None,
    start: Optional[LoopStart] = None,
) -> Built:
    """Plant + resolved-acceleration control (RAC/DARAC/DRRAC) to a constant pose ``X_WD``.

    The controller is :class:`systems.resolved_acceleration_control.ResolvedAccelerationController`
    on its own model plant; the desired pose is a constant ``desired_pose`` source (the
    12-vector of :func:`systems.resolved_acceleration_control.pose_vector`).
    Loggers: ``state`` (plant ``[q; v]``), ``torque``, ``qdd_star``, ``sigma_min``, ``rho``
    and ``p_WE`` (controller outputs; sampled and held when ``period > 0``).
    """
    from systems.resolved_acceleration_control import (
        ResolvedAccelerationController,
        pose_vector,
    )

    start = start or begin_loop(robot, perturbation, gravity, end_effector)
    builder, plant, scene_graph, loaded, model = (
        start.builder, start.plant, start.scene_graph, start.robot, start.model)
    controller = builder.AddSystem(
        ResolvedAccelerationController(
            model.plant, model.context, end_effector, method=method, task=task, K_P=K_P,
            K_D=K_D, period=period, damping=damping, orientation=orientation,
        )
    )
    desired = add_constant(builder, pose_vector(X_WD), "desired_pose")
    return close_loop(builder, plant, scene_graph, loaded, model, controller, desired,
                      "desired_pose", q0, v0, loggers=("qdd_star", "sigma_min", "rho", "p_WE"),
                      log_period=log_period, meshcat=meshcat, name="resolved_acceleration_loop",
                      parts={"X_WD": X_WD})


def build_reference_model(robot: RobotSource, motors, q_command, K_P, K_D, *,
                          payload_kg: float = 0.0, payload_frame: str = "",
                          payload_step_kg: float = 0.0, payload_step_time_s: float = 0.0,
                          gravity=(0.0, 0.0, -9.81), law=None):
    """The reference-model robot: the *ideal* manipulator as one sub-diagram.

    Its own nonlinear, coupled ``MultibodyPlant`` (nominal parameters, the reference motors'
    rotor inertias ``motors.J``, an optional payload), simplified DC motors with the
    reference parameters, and the reference input ``u_r`` that makes the ideal robot
    perform the commanded motion. The thesis leaves ``u_r`` to the task [G]; here it is the
    ideal robot's own PD + gravity law towards the commanded joints ``q_command``, turned
    into voltages for its motors (``MotorVoltageForTorque``). Replace it with ``law``: a
    function ``law(model) -> LeafSystem`` given the ideal robot's own
    :class:`~diagrams.robots.ControllerModel`, returning a block with inputs
    ``estimated_state`` and ``desired_state`` (``[q_command; 0]``) and output
    ``generalized_force`` (e.g. a computed-torque law along a planned trajectory).

    Exported ports: output ``state`` (``x_r``), ``acceleration`` (``θ̈_r``) and
    ``reference_input`` (``u_r``, V). Returns ``(diagram, plant)``.
    """
    from pydrake.systems.framework import DiagramBuilder as _Builder

    from systems.dc_motor import DcMotorSimplified, MotorVoltageForTorque
    from systems.payload import PayloadStep

    perturbation = ModelPerturbation(payload_kg=payload_kg, payload_frame=payload_frame)
    ideal = make_controller_model(robot, perturbation, gravity=gravity, rotor_inertia=motors.J)
    own_model = make_controller_model(robot, perturbation, gravity=gravity,
                                      rotor_inertia=motors.J)
    builder = _Builder()
    plant = builder.AddSystem(ideal.plant)
    plant.set_name("reference_plant")
    n = plant.num_velocities()
    law = builder.AddSystem(
        PdGravityController(own_model.plant, own_model.context, K_P, K_D) if law is None
        else law(own_model))
    law.set_name("reference_law")
    to_voltage = builder.AddSystem(MotorVoltageForTorque(motors))
    motor = builder.AddSystem(DcMotorSimplified(motors))
    motor.set_name("reference_motors")
    command = add_constant(builder, np.concatenate([np.asarray(q_command, float), np.zeros(n)]),
                           "command")
    state = plant.get_state_output_port()
    builder.Connect(state, law.GetInputPort("estimated_state"))
    builder.Connect(command.get_output_port(), law.GetInputPort("desired_state"))
    builder.Connect(law.GetOutputPort("generalized_force"), to_voltage.GetInputPort("desired_force"))
    builder.Connect(state, to_voltage.GetInputPort("estimated_state"))
    builder.Connect(to_voltage.GetOutputPort("voltage"), motor.GetInputPort("voltage"))
    builder.Connect(state, motor.GetInputPort("estimated_state"))
    builder.Connect(motor.GetOutputPort("generalized_force"),
                    plant.get_applied_generalized_force_input_port())
    if payload_step_kg > 0:
        frame = ideal.robot.frame(payload_frame or ideal.robot.end_effector,
                                  "reference.payload_frame")
        step = builder.AddSystem(PayloadStep(
            frame.body().index(), frame.GetFixedPoseInBodyFrame().translation(),
            payload_step_kg, payload_step_time_s, gravity))
        builder.Connect(step.get_output_port(), plant.get_applied_spatial_force_input_port())
    builder.ExportOutput(state, "state")
    builder.ExportOutput(plant.get_generalized_acceleration_output_port(), "acceleration")
    builder.ExportOutput(to_voltage.GetOutputPort("voltage"), "reference_input")
    diagram = builder.Build()
    diagram.set_name("reference_model")
    return diagram, plant


def build_adaptive_loop(
    robot: RobotSource,
    design,
    plant_motors,
    reference_motors,
    q0: Sequence[float],
    q_command: Sequence[float],
    *,
    reference_q0: Optional[Sequence[float]] = None,
    reference_K_P=None,
    reference_K_D=None,
    plant_actuator: str = "third_order",
    adaptation: str = "structure4",
    R_gains=(2.0, 3.0, 1.0),
    S_gains=(2.0, 2.0, 1.0),
    refresh_period: float = 0.0,
    measurement_delay_s: float = 0.0,
    implementation_delay_s: float = 0.0,
    reference_payload_kg: float = 0.0,
    payload_frame: str = "",
    payload_step_kg: float = 0.0,
    payload_step_time_s: float = 0.0,
    gravity=(0.0, 0.0, -9.81),
    log_period: float = 0.0,
    meshcat=None,
    start: Optional[LoopStart] = None,
    hand=None,
) -> Built:
    """Model-reference adaptive control with DC-motor actuators (Tosunoglu 1986).

    Blocks: the arm plant (rotor inertias from its file = ``plant_motors.J``) driven by its
    motors (``DcMotor``, third order, or ``DcMotorSimplified``); the reference-model robot
    (:func:`build_reference_model`, with ``reference_motors``, a payload of
    ``reference_payload_kg`` and a further ``payload_step_kg`` from ``payload_step_time_s``);
    the adaptive controller (:class:`systems.adaptive_controller.ModelReferenceAdaptiveController`)
    whose model of the arm is the reference robot's nominal description (the ideal
    manipulator it is asked to imitate: same payload and motors, without the later step).
    ``hand``: the controller's hand-coordinate version (a
    :class:`systems.adaptive_controller.HandCoordinates`), else joint space.
    Optional measurement delay (plant state → controller) and implementation delay
    (controller → motors), as Drake ``DiscreteTimeDelay`` blocks of one sample.

    Loggers: ``state``, ``reference_state``, ``reference_acceleration``,
    ``plant_acceleration``, ``voltage``, ``torque``, ``error`` (the augmented error with
    integral feedback), ``v``, ``lyapunov``.
    """
    from pydrake.systems.primitives import DiscreteTimeDelay

    from systems.adaptive_controller import ModelReferenceAdaptiveController
    from systems.dc_motor import DcMotor, DcMotorSimplified

    if plant_actuator not in ("third_order", "second_order"):
        raise ValueError(f"plant_actuator: expected 'third_order' or 'second_order', "
                         f"got {plant_actuator!r}")
    for name, value in (("measurement_delay_s", measurement_delay_s),
                        ("implementation_delay_s", implementation_delay_s)):
        if not (np.isfinite(value) and value >= 0):
            raise ValueError(f"{name}: expected a delay >= 0 s, got {value!r}")
    start = start or begin_loop(robot, gravity=gravity, with_model=False)
    builder, plant, scene_graph, loaded = start.builder, start.plant, start.scene_graph, start.robot
    n = plant.num_velocities()
    if reference_motors.n != n or plant_motors.n != n:
        raise ValueError(f"motors: expected parameters for {n} joints, got "
                         f"{plant_motors.n} (plant) and {reference_motors.n} (reference)")
    J_plant = [plant.get_joint_actuator(i).default_rotor_inertia()
               for i in plant.GetJointActuatorIndices()]
    if len(J_plant) != n or not np.allclose(J_plant, plant_motors.J, rtol=1e-9):
        raise ValueError("plant_motors.J: expected the plant's rotor inertias "
                         f"{np.round(J_plant, 6).tolist()} (kg m^2), got "
                         f"{np.round(plant_motors.J, 6).tolist()}")
    motor = builder.AddSystem(DcMotor(plant_motors) if plant_actuator == "third_order"
                              else DcMotorSimplified(plant_motors))
    motor.set_name("plant_motors")
    q_command = np.asarray(q_command, float)
    K_P_r = np.full(n, 1.0) if reference_K_P is None else reference_K_P
    K_D_r = np.full(n, 1.0) if reference_K_D is None else reference_K_D
    reference, reference_plant = build_reference_model(
        robot, reference_motors, q_command, K_P_r, K_D_r, payload_kg=reference_payload_kg,
        payload_frame=payload_frame, payload_step_kg=payload_step_kg,
        payload_step_time_s=payload_step_time_s, gravity=gravity)
    builder.AddSystem(reference)
    model = make_controller_model(
        robot, ModelPerturbation(payload_kg=reference_payload_kg, payload_frame=payload_frame),
        gravity=gravity, rotor_inertia=reference_motors.J)
    controller = builder.AddSystem(ModelReferenceAdaptiveController(
        model.plant, model.context, design, motor=reference_motors, adaptation=adaptation,
        R_gains=R_gains, S_gains=S_gains, refresh_period=refresh_period, output="voltage",
        hand=hand))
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
    builder.Connect(reference.GetOutputPort("state"), controller.GetInputPort("reference_state"))
    builder.Connect(reference.GetOutputPort("acceleration"),
                    controller.GetInputPort("reference_acceleration"))
    builder.Connect(reference.GetOutputPort("reference_input"),
                    controller.GetInputPort("reference_input"))
    builder.Connect(command, motor.GetInputPort("voltage"))
    builder.Connect(plant.get_state_output_port(), motor.GetInputPort("estimated_state"))
    builder.Connect(motor.GetOutputPort("generalized_force"),
                    plant.get_applied_generalized_force_input_port())
    add_logger(builder, plant.get_state_output_port(), "state", log_period)
    add_logger(builder, reference.GetOutputPort("state"), "reference_state", log_period)
    add_logger(builder, reference.GetOutputPort("acceleration"), "reference_acceleration",
               log_period)
    add_logger(builder, plant.get_generalized_acceleration_output_port(), "plant_acceleration",
               log_period)
    add_logger(builder, controller.GetOutputPort("control"), "voltage", log_period)
    add_logger(builder, motor.GetOutputPort("generalized_force"), "torque", log_period)
    error_port = "augmented_error" if design.augmented else "error"
    add_logger(builder, controller.GetOutputPort(error_port), "error", log_period)
    add_logger(builder, controller.GetOutputPort("v"), "v", log_period)
    add_logger(builder, controller.GetOutputPort("lyapunov"), "lyapunov", log_period)
    if meshcat is not None:
        add_meshcat_visualizer(builder, scene_graph, meshcat)
    diagram = builder.Build()
    diagram.set_name("adaptive_loop")
    x0 = check_state("initial", np.concatenate([np.asarray(q0, float), np.zeros(n)]), plant)
    r0 = q_command if reference_q0 is None else np.asarray(reference_q0, float)
    xr0 = check_state("reference initial", np.concatenate([r0, np.zeros(n)]), plant)
    return Built(diagram=diagram, plant=plant, robot=loaded, controller=controller, model=model,
                 x0=x0, parts={"scene_graph": scene_graph, "reference": reference,
                               "reference_plant": reference_plant, "motor": motor,
                               "design": design},
                 other_initial_states=[(reference_plant, xr0)]
                 + [(d, np.concatenate([x0, x0])) for d in delays])
