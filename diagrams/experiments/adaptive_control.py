"""Model-reference adaptive control with DC-motor actuators (Tosunoglu 1986): the family.

Config ``!ModelReferenceAdaptive``; loop :func:`build_adaptive_loop` with the
reference-model robot of :func:`build_reference_model`; measures tracking errors, overshoot, voltages and the Lyapunov function; plots
joint responses, tracking errors and input voltages; declares the thesis's claims
(:data:`CLAIMS`).

Lyapunov check along the nonlinear run (:func:`lyapunov_check`): the disturbance ``z′`` of
``ė₂ = K₁e₁ + K₂e₂ (+ K₃e₃) + z′`` is computed from the models, not from the logged
accelerations (:func:`designed_mismatch`): the reference robot's acceleration from its own
dynamics at the sampled reference state, the plant's from its ``M``, ``C``, ``g`` and its
motor torque under the voltage the *designed* law (the scenario's K₁, K₂, K₃, from which
``P`` came) asks at the sampled inputs.  The logged ``V = eᵀPe`` differentiated
numerically is compared with ``−eᵀQe + 2vᵀz′`` (3.72): they agree (to the accuracy of the
numerical derivative) only when the controller implements its design; the falsifier is a
controller whose gains differ from it (``implemented_gain_scale``).  Outside the region
``‖e‖ ≤ 2 λ_max(P) ‖z′‖ / λ_min(Q)`` V must decrease.  The metrics count the samples
tested and those outside the region (``lyapunov_samples_tested``, ``_outside``,
``lyapunov_max_bound_ratio``); the decrease fraction is ``None`` when none lies outside.
In an adaptive run ``z′`` also holds the adaptive part's acceleration, which enlarges the
region so that no sample lies outside it; the check bites on the fixed-model run
``three_link_initial_error_fixed_model`` (``z′`` the model mismatch alone, the error
starting outside the region).  With held model terms (``refresh_rate_hz``) or a
measurement delay the logged ``V`` has kinks or steps at the refreshes/samples, and the
numerical derivative agrees less well (reported, not claimed).

The thesis's configuration: every thesis run has the simplified motors (``plant_actuator:
second_order``, armature inductance neglected, the thesis's order: 2n, plus n with the
integral feedback, 18 for the T3-776) and no voltage rating (the thesis states none).
Beside each adaptive thesis run a ``<variant>_third_order`` run has third-order motors
(inductances a guess), beyond the thesis; the summary figure ``model_order`` shows the
difference. Further beyond-the-thesis runs: ``plain_consistent_motors`` /
``50hz_consistent_motors`` (the motor constants made consistent, ``K_b = K_T`` at the
joint: :mod:`diagrams.actuator_data` explains the reading) and ``pi`` (the PI adaptation
of Landau 1979 in place of structure 4). :data:`COMPARISONS` puts the thesis's stated
numbers (offset, overshoots, the printed tables of ``P``) next to ours, each with what was
tried where it is not reproduced; the adaptation claims of :data:`TUNED_ADAPTIVE_RUNS`
are judged over a scan of the adaptation exponent ``k`` (:data:`ADAPTATION_EXPONENTS`).

Voltages and power: ``voltage_command`` is the controller's demand before the
``Saturation`` block (present only with a rating: ``voltage_limit`` or the motors'
``rating``), ``voltage`` what the motors get; the metrics report both
(``max_demanded_voltage_per_motor``, ``max_voltage_per_motor``), the time and fraction of
the run each motor is clipped (``saturated_time_s``, ``saturated_fraction_per_motor``: 0
without a rating), the largest clipped amount, and the armature current and electrical
power ``V i`` per motor (:func:`electrical`; the thesis's data draw about 90 kW on joint 2
holding the arm).

Task (:func:`task`): the plant settles onto the reference robot, its steady-state error
within a tenth of the run's largest joint travel; envelope (:func:`envelope`): the plant
never more than a turn from the reference robot.

Adaptive against fixed model: every adaptive scenario has a twin ``<name>_no_adaptation``
(variant ``<variant>_no_adaptation``, ``adaptation: none``, all else equal); the claims
(:data:`CLAIMS`) compare the ratio of their rms tracking errors.

Numerical noise of the claims' metrics, measured by running every scenario of the family
at RK3 accuracy 1e-6 (max step 10 ms) and tightened (accuracy 1e-9, max step 1 ms; the
same as ``bench/bench_claim_noise.py --only three_link`` / ``--only t3_776``): the
fixed/adaptive rms ratios moved by ≤ 6e-8 (relative), the steady-state errors by ≤ 1.5e-5
(the delayed T3-776 run; ≤ 2e-7 elsewhere), the tracking overshoots by ≤ 5e-8; the
Lyapunov run's count of samples outside the region (1546 of 1599) and its decrease
fraction did not change; all below :data:`diagrams.claims.NUMERICAL_NOISE_REL` (1e-4).
The scenarios ship at accuracy 1e-4 (about twice as fast): against 1e-6 the claims'
metrics move by at most 2e-4 of themselves and the Lyapunov counts not at all.
"""


import dataclasses as dc
import warnings
from typing import Callable, List, Optional, Sequence

import numpy as np
from pydrake.multibody.tree import JointIndex
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import DiscreteTimeDelay, Saturation

from diagrams import plots
from diagrams.actuator_data import (
    CONSTANT_MISMATCH_FACTOR, MOTOR_TABLES, Motors, preset_motors)
from diagrams.builders import Built, LoopStart, add_constant, begin_loop, check_state, finish_loop
from diagrams.errors import fields_of
from diagrams.claims import (
    Claim,
    Comparison,
    Condition,
    Falsifier,
    Quantity,
    Tuning,
    choice,
    document,
    noise,
    physical,
)
from diagrams.experiments.common import (
    SourceDocument,
    beyond_a_turn,
    check_choice,
    check_joint_limits,
    end_effector_name,
    fail,
    initial_state,
    joint_target,
    verdict,
)
from diagrams.robots import (
    ModelPerturbation, Robot, ScenarioWarning, describe_robot, make_controller_model)
from systems.adaptive_control.kernels import (
    error_system_design, lyapunov_weight_of, p_blocks, p_from_blocks, per_unit_gains)
from systems.adaptive_control.blocks import ModelReferenceAdaptiveController, MracParams
from systems.adaptive_control.dc_motor import (
    ACTUATOR_MODELS,
    DcMotorSimplified,
    MotorVoltageForTorque,
    motor_block,
)
from systems.joint_pd.blocks import PdGravityController, PdGravityParams
from systems.common.kinematics import jacobian, jdot_v
from systems.adaptive_control.payload import PayloadStep, PayloadStepParams
from systems.common.validation import ParameterError

SOURCE = SourceDocument(
    "adaptive_control", "Tosunoglu 1986, model-reference adaptive control",
    "S. Tosunoglu, \u201cControl of robotic manipulators: a Lyapunov-based model-reference "
    "adaptive control approach\u201d (with DC-motor actuator dynamics and integral feedback), "
    "PhD thesis, University of Florida, 1986.")

#: Window (s) over which steady-state errors are averaged.
STEADY_STATE_WINDOW_S = 0.5



@dc.dataclass(frozen=True)
class ReferenceRobot(PdGravityParams):
    """The reference-model robot of :class:`ModelReferenceAdaptive`, checked on
    construction: the record of its own reference-input law ``u_r``
    (:class:`~systems.joint_pd.blocks.PdGravityParams`: the PD + gravity gains ``K_P``,
    ``K_D``, one value or one per joint, N·m/rad, N·m·s/rad, defaults ours [G]; ``period``,
    ``gravity_compensation``), its payload (``payload_kg``, kg, at ``payload_frame``,
    default the end effector), a payload step (``payload_step``, the record of
    :class:`~systems.adaptive_control.payload.PayloadStep`: ``mass_kg`` added at
    ``t_step`` s, its weight only [G]; null or 0 kg = none) and its start joints ``q0``
    (degrees; empty: ``command.q``, at rest)."""

    K_P: List[float] = dc.field(default_factory=lambda: [2000.0])
    K_D: List[float] = dc.field(default_factory=lambda: [1000.0])
    payload_kg: float = 0.0
    payload_frame: str = ""
    payload_step: Optional[PayloadStepParams] = None
    q0: List[float] = dc.field(default_factory=list)

    def __post_init__(self):
        super().__post_init__()
        if not (np.isfinite(self.payload_kg) and self.payload_kg >= 0):
            raise ParameterError("payload_kg", f"expected a mass >= 0 kg, got {self.payload_kg!r}")
        if self.payload_step is not None and not isinstance(self.payload_step,
                                                            PayloadStepParams):
            raise ParameterError("payload_step", "expected a PayloadStepParams (mass_kg, "
                                 f"t_step) or none, got {self.payload_step!r}")


@dc.dataclass(frozen=True)
class ModelReferenceAdaptive(MracParams):
    """Lyapunov-based model-reference adaptive control, Tosunoglu 1986
    (``!ModelReferenceAdaptive``): the controller's parameter record
    (:class:`~systems.adaptive_control.blocks.MracParams`: the design ``K1``, ``K2``,
    ``K3``, ``Q``; ``adaptation`` with its per-unit ``R_gains``, ``S_gains``,
    ``adaptation_exponent`` and ``voltage_base_V``; ``refresh_rate_hz``; ``coordinates``,
    ``task`` and the emergency stop; ``implemented_gain_scale``), checked on construction,
    plus what is not the controller's:

    ``measurement_delay_s``, ``implementation_delay_s``: one-sample delays (0 = none).
    ``plant_actuator``: ``third_order`` or ``second_order`` motors on the plant.
    ``voltage_limit``: the motors' voltage rating (V, one value or one per motor), a
    Drake ``Saturation`` block between the controller and the motors (empty: the motors'
    ``rating``; none there either: no limit, as in the thesis, which states no rating);
    it overrides the ratings, and is the unit of the gains where ``voltage_base_V`` is
    empty.
    Motors, per joint (:class:`diagrams.actuator_data.Motors`: motor-side SI values, gear
    ratio, rating): ``motors`` names a preset (``t3_776`` or ``three_link``: tables
    6.8/6.9, plant and reference model; empty = ``three_link``), or the scenario gives
    them inline: ``plant_motors`` (the arm's motors) and ``reference_motors`` (the
    reference robot's and the controller's model of them; default: ``plant_motors``), one
    value per joint each, not together with ``motors``. The plant's reflected rotor
    inertia is the motor data's ``J N²``: the builder writes ``J`` and ``N`` into the
    plant's joint actuators (Drake ``drake:rotor_inertia``, ``drake:gear_ratio``) wherever
    the robot file's ``rotor_inertia · gear_ratio²`` differs from it by more than 1e-9
    (relative), so a preset on its own robot runs on the file's values; the reference
    robot and the controller's model get ``J N²`` as their rotor inertias.
    ``reference``: the reference-model robot (:class:`ReferenceRobot`).
    """

    measurement_delay_s: float = 0.0
    implementation_delay_s: float = 0.0
    plant_actuator: str = "third_order"
    motors: str = ""
    plant_motors: Optional[Motors] = None
    reference_motors: Optional[Motors] = None
    reference: ReferenceRobot = dc.field(default_factory=ReferenceRobot)
    voltage_limit: List[float] = dc.field(default_factory=list)

    def __post_init__(self):
        super().__post_init__()
        n = len(self.K1)
        values = self.voltage_limit
        if len(values) and (len(values) not in (1, n)
                            or not all(np.isfinite(v) and v > 0 for v in values)):
            fail("voltage_limit", f"one rating > 0 V or one per motor ({n})", values)
        for field in ("measurement_delay_s", "implementation_delay_s"):
            value = getattr(self, field)
            if not (np.isfinite(value) and value >= 0):
                fail(field, "a delay >= 0 s", value)
        check_choice("plant_actuator", self.plant_actuator, ACTUATOR_MODELS)
        if self.motors:
            check_choice("motors", self.motors, MOTOR_TABLES)
        if self.plant_motors is not None and self.motors:
            fail("motors", "a preset or inline plant_motors, not both (leave motors out "
                 "with plant_motors)", self.motors)
        if self.reference_motors is not None and self.plant_motors is None:
            fail("plant_motors", "the plant's motors whenever reference_motors are given "
                 "(reference_motors alone would pair a preset with other motors)", None)
        for field in ("plant_motors", "reference_motors"):
            data = getattr(self, field)
            if data is not None:
                data.check(f"controller.{field}", n, count="one per joint, as many as K1")
        if not isinstance(self.reference, ReferenceRobot):
            fail("reference", "the reference robot's settings (K_P, K_D, payload_kg, ...)",
                 self.reference)

    def validate(self) -> None:
        """Nothing more: the record checked its fields when it was made."""


CONFIG = ModelReferenceAdaptive


@dc.dataclass(frozen=True)
class ReferenceModel:
    """The reference-model robot of :func:`build_adaptive_loop`: its settings ``params``
    (:class:`ReferenceRobot`, as the scenario gives them: its law's gains, payload, step,
    start) and what the builder resolves: ``motors``, its (simplified) DC motors
    (:class:`~systems.adaptive_control.dc_motor.DcMotorParameters` at the joints, whose
    rotor inertias ``motors.J`` are in its plant); ``q_command``: the commanded joints
    (rad); ``law``: replaces the reference-input law (see :func:`build_reference_model`);
    ``voltage_limit``: the rating of its motors (V, one value or one per joint; ``None`` =
    unlimited), a ``Saturation`` of ``u_r`` so that the ideal robot only asks for motions
    its (and the plant's) motors can make.
    """

    motors: object
    q_command: Sequence[float]
    params: ReferenceRobot = dc.field(default_factory=ReferenceRobot)
    law: Optional[Callable] = None
    voltage_limit: Optional[Sequence[float]] = None

    def start(self) -> np.ndarray:
        """The reference robot's start joints (rad): ``params.q0`` (deg) or the command."""
        q0 = self.params.q0
        return np.asarray(np.deg2rad(q0) if len(q0) else self.q_command, float)


def build_reference_model(robot: Robot, reference: ReferenceModel,
                          gravity=(0.0, 0.0, -9.81), *, export_command: bool = False):
    """The reference-model robot: the *ideal* manipulator as one sub-diagram.

    Its own nonlinear, coupled ``MultibodyPlant`` (nominal parameters, the reference motors'
    rotor inertias ``motors.J``, an optional payload), simplified DC motors with the
    reference parameters, and the reference input ``u_r`` that makes the ideal robot
    perform the commanded motion. The thesis leaves ``u_r`` to the task [G]; here it is the
    ideal robot's own PD + gravity law (:class:`~systems.joint_pd.blocks.PdGravityController`
    with the record ``reference.params``, passed as is) towards the commanded joints
    ``q_command``, turned into voltages for its motors (``MotorVoltageForTorque``); the
    payload step is a :class:`~systems.adaptive_control.payload.PayloadStep` with the
    record ``reference.params.payload_step``. Replace the law with
    ``reference.law``: a function ``law(model) -> LeafSystem`` given the ideal robot's own
    :class:`~diagrams.robots.ControllerModel`, returning a block with inputs
    ``estimated_state`` and ``desired_state`` (``[q_command; 0]``) and output
    ``generalized_force`` (e.g. a computed-torque law along a planned trajectory).

    Exported ports: output ``state`` (``x_r``), ``acceleration`` (``θ̈_r``) and
    ``reference_input`` (``u_r``, V). Returns ``(diagram, plant)``. ``export_command=True``:
    no ``command`` constant inside; the law's ``desired_state`` input (``[q_command; 0]``)
    is the sub-diagram's input port ``desired_state``.
    """
    ref, motors = reference.params, reference.motors
    perturbation = ModelPerturbation(payload_kg=ref.payload_kg, payload_frame=ref.payload_frame)
    robot = describe_robot(robot, read_meshes=False)  # read and checked once for both plants
    ideal = make_controller_model(robot, perturbation, gravity=gravity, rotor_inertia=motors.J)
    own_model = make_controller_model(robot, perturbation, gravity=gravity,
                                      rotor_inertia=motors.J)
    builder = DiagramBuilder()
    plant = builder.AddSystem(ideal.plant)
    plant.set_name("reference_plant")
    n = plant.num_velocities()
    law = builder.AddSystem(
        PdGravityController(own_model.plant, own_model.context, ref)
        if reference.law is None else reference.law(own_model))
    law.set_name("reference_law")
    to_voltage = builder.AddSystem(MotorVoltageForTorque(motors))
    u_r = to_voltage.GetOutputPort("voltage")
    if reference.voltage_limit is not None:
        limit = np.asarray(reference.voltage_limit, float).reshape(-1)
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
    state = plant.get_state_output_port()
    builder.Connect(state, law.GetInputPort("estimated_state"))
    if export_command:
        builder.ExportInput(law.GetInputPort("desired_state"), "desired_state")
    else:
        command = add_constant(builder, np.concatenate([np.asarray(reference.q_command, float),
                                                        np.zeros(n)]), "command")
        builder.Connect(command.get_output_port(), law.GetInputPort("desired_state"))
    builder.Connect(law.GetOutputPort("generalized_force"), to_voltage.GetInputPort("desired_force"))
    builder.Connect(state, to_voltage.GetInputPort("estimated_state"))
    builder.Connect(u_r, motor.GetInputPort("voltage"))
    builder.Connect(state, motor.GetInputPort("estimated_state"))
    builder.Connect(motor.GetOutputPort("generalized_force"),
                    plant.get_applied_generalized_force_input_port())
    if ref.payload_step is not None and ref.payload_step.mass_kg > 0:  # 0 kg: no step
        frame = ideal.robot.frame(ref.payload_frame or ideal.robot.end_effector,
                                  "reference.payload_frame")
        step = builder.AddSystem(PayloadStep(
            frame.body().index(), frame.GetFixedPoseInBodyFrame().translation(),
            ref.payload_step, gravity))
        builder.Connect(step.get_output_port(), plant.get_applied_spatial_force_input_port())
    builder.ExportOutput(state, "state")
    builder.ExportOutput(plant.get_generalized_acceleration_output_port(), "acceleration")
    builder.ExportOutput(u_r, "reference_input")
    diagram = builder.Build()
    diagram.set_name("reference_model")
    return diagram, plant


@dc.dataclass(kw_only=True)
class AdaptiveBuilt(Built):
    """The adaptive loop: the controller's record (``params``) and its error-system design,
    the reference-model sub-diagram and its plant, the plant's motors, the hand frame
    (``None``: joint space) and the motors' voltage ratings (V per motor, ``None``: no
    limit); for the Lyapunov check (:func:`designed_mismatch`): the plant's motor
    parameters, the controller's model of the arm with its motors, and the block's other
    arguments (``controller_options``: ``motor``, ``rating``, ``hand_frame``, ``output``)."""

    params: object
    design: object
    reference: object
    reference_plant: object
    motor: object
    hand_frame: Optional[str]
    voltage_limit: Optional[np.ndarray] = None
    plant_motors: object = None
    controller_model: object = None
    reference_motors: object = None
    controller_options: dict = dc.field(default_factory=dict)


def build_adaptive_loop(
    robot: Robot,
    params: ModelReferenceAdaptive,
    plant_motors,
    reference: ReferenceModel,
    q0: Sequence[float],
    *,
    voltage_limit=None,
    hand_frame: Optional[str] = None,
    gravity=(0.0, 0.0, -9.81),
    log_period: float = 0.0,
    meshcat=None,
    start: Optional[LoopStart] = None,
) -> AdaptiveBuilt:
    """Model-reference adaptive control with DC-motor actuators (Tosunoglu 1986).

    ``params``: a :class:`ModelReferenceAdaptive` (a scenario's controller is one): the
    controller's record, passed as is to the block, and the loop's ``plant_actuator`` and
    delays; its motor data, ``reference`` and ``voltage_limit`` are the caller's to
    resolve (:func:`build` does) into ``plant_motors`` (joint-side
    :class:`~systems.adaptive_control.dc_motor.DcMotorParameters`), ``reference`` (a
    :class:`ReferenceModel`) and ``voltage_limit`` (V, one value or one per motor;
    ``None`` = none: the motors' rating, a Drake ``Saturation`` block ``|V| ≤ V̄`` right
    after the controller, and the unit of the per-unit gains where
    ``params.voltage_base_V`` is empty). ``hand_frame``: the hand frame in hand
    coordinates.

    Blocks: the arm plant (its reflected rotor inertias ``rotor_inertia · gear_ratio²``
    must be ``plant_motors.J``: :func:`fit_rotor_inertia`) driven by its motors
    (``params.plant_actuator``, one of
    :data:`systems.adaptive_control.dc_motor.ACTUATOR_MODELS`); the reference-model robot
    (:func:`build_reference_model` of ``reference``); the adaptive controller
    (:class:`systems.adaptive_control.blocks.ModelReferenceAdaptiveController` with
    ``params``) whose model of the arm is the reference robot's nominal description (the
    ideal manipulator it is asked to imitate: same payload and motors, without the later
    step). Optional measurement delay (plant state → controller) and implementation delay
    (controller → motors), as Drake ``DiscreteTimeDelay`` blocks of one sample.

    Loggers: ``state``, ``reference_state``, ``reference_acceleration``,
    ``plant_acceleration``, ``voltage`` (applied, after the saturation),
    ``voltage_command`` (the controller's output), ``torque``, ``error`` (the augmented
    error with integral feedback), ``v``, ``lyapunov``.
    """
    if not isinstance(params, ModelReferenceAdaptive):
        raise ParameterError("params", "expected a ModelReferenceAdaptive (the controller's "
                             f"record and the loop's settings), got {type(params).__name__}")
    start = start or begin_loop(robot, gravity=gravity, with_model=False)
    # the description begin_loop read and checked: every further plant is made from it
    robot = start.source if start.source is not None else robot
    builder, plant = start.builder, start.plant
    n = plant.num_velocities()
    reference_motors = reference.motors
    if reference_motors.n != n or plant_motors.n != n:
        raise ParameterError("motors", f"expected parameters for {n} joints, got "
                             f"{plant_motors.n} (plant) and {reference_motors.n} (reference)")
    J_plant = [a.default_rotor_inertia() * a.default_gear_ratio() ** 2
               for a in map(plant.get_joint_actuator, plant.GetJointActuatorIndices())]
    if len(J_plant) != n or not np.allclose(J_plant, plant_motors.J, rtol=1e-9):
        raise ParameterError("plant_motors.J", "expected the plant's reflected rotor "
                             f"inertias {np.round(J_plant, 6).tolist()} (kg m^2), got "
                             f"{np.round(plant_motors.J, 6).tolist()}")
    motor = builder.AddSystem(motor_block(plant_motors, params.plant_actuator))
    motor.set_name("plant_motors")
    reference_diagram, reference_plant = build_reference_model(
        robot, reference, gravity, export_command=start.export_command)
    builder.AddSystem(reference_diagram)
    commands = {}
    if start.export_command:  # the reference model's command, re-exported from the loop
        builder.ExportInput(reference_diagram.GetInputPort("desired_state"), "desired_state")
        commands["desired_state"] = np.concatenate([np.asarray(reference.q_command, float),
                                                    np.zeros(n)])
    model = make_controller_model(
        robot, ModelPerturbation(payload_kg=reference.params.payload_kg,
                                 payload_frame=reference.params.payload_frame),
        gravity=gravity, rotor_inertia=reference_motors.J)
    limit = None
    if voltage_limit is not None:
        limit = np.asarray(voltage_limit, float).reshape(-1)
        if limit.size == 1:
            limit = np.full(n, limit[0])
        if limit.size != n or not np.all(np.isfinite(limit)) or np.any(limit <= 0):
            raise ParameterError("voltage_limit", f"expected one rating > 0 V or {n}, got "
                                 f"{limit.tolist()}")
    options = dict(motor=reference_motors, rating=limit, hand_frame=hand_frame,
                   output="voltage")
    controller = builder.AddSystem(ModelReferenceAdaptiveController(
        model.plant, model.context, params, **options))
    controller.set_name("controller")
    design = controller.design
    delays = []
    measured = plant.get_state_output_port()
    if params.measurement_delay_s > 0:
        delay = builder.AddSystem(DiscreteTimeDelay(params.measurement_delay_s, 1, 2 * n))
        delay.set_name("measurement_delay")
        builder.Connect(measured, delay.get_input_port())
        measured = delay.get_output_port()
        delays.append(delay)
    command = controller.GetOutputPort("control")
    if limit is not None:
        saturation = builder.AddSystem(Saturation(-limit, limit))
        saturation.set_name("voltage_limit")
        builder.Connect(command, saturation.get_input_port())
        command = saturation.get_output_port()
    applied = command
    if params.implementation_delay_s > 0:
        delay = builder.AddSystem(DiscreteTimeDelay(params.implementation_delay_s, 1, n))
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
        # the controller's inputs and state, for the designed law of the Lyapunov check
        "measured_state": measured,
    }
    if controller.HasOutputPort("model_terms"):
        loggers["model_terms"] = controller.GetOutputPort("model_terms")
    if controller.HasOutputPort("controller_state"):
        loggers["controller_state"] = controller.GetOutputPort("controller_state")
    x0 = np.concatenate([np.asarray(q0, float), np.zeros(n)])
    r0 = reference.start()
    xr0 = check_state("reference initial", np.concatenate([r0, np.zeros(n)]), plant)
    x0 = check_state("initial", x0, plant)
    return finish_loop(
        start, controller, x0, loggers=loggers, log_period=log_period, meshcat=meshcat,
        name="adaptive_loop", built_type=AdaptiveBuilt, commands=commands,
        other_initial_states=[(reference_plant, xr0)]
        + [(d, np.concatenate([x0, x0])) for d in delays],
        params=params, design=design, reference=reference_diagram,
        reference_plant=reference_plant, motor=motor, hand_frame=controller.hand_frame,
        voltage_limit=limit, plant_motors=plant_motors, controller_model=model,
        reference_motors=reference_motors, controller_options=options)


def _per_joint(values, n, field):
    values = np.asarray(values, float)
    if values.size == 1:
        return np.full(n, values[0])
    if values.size != n:
        fail(field, f"1 or {n} values", values.tolist())
    return values


def motor_data(c, n: int):
    """``(plant, reference)`` :class:`~diagrams.actuator_data.Motors` of config ``c``
    for an arm of ``n`` joints: the preset ``c.motors`` (empty: ``three_link``) or the
    inline ``c.plant_motors`` and ``c.reference_motors`` (default: the plant's), checked
    (:class:`~diagrams.errors.ScenarioError` naming the field, e.g.
    ``controller.plant_motors.R[2]``)."""
    if c.plant_motors is None:
        name = c.motors or "three_link"
        plant, reference = preset_motors(name)
        if len(plant.J) != n:
            fail("motors", f"motors for the arm's {n} joints (the preset {name!r} has "
                 f"{len(plant.J)}; give the arm's own as plant_motors: {{J: [...], D: [...], "
                 "K_T: [...], R: [...], K_b: [...], L: [...], gear_ratio: [...], rating: "
                 "[...]})", name)
        return plant, reference
    c.plant_motors.check("controller.plant_motors", n)
    if c.reference_motors is None:
        return c.plant_motors, c.plant_motors
    c.reference_motors.check("controller.reference_motors", n)
    return c.plant_motors, c.reference_motors


def fit_rotor_inertia(plant, motors: Motors, field: str) -> None:
    """Make ``plant``'s reflected rotor inertias (``rotor_inertia · gear_ratio²`` of its
    joint actuators, in actuator order) those of ``motors`` (``J N²``): where the robot
    file's value differs by more than 1e-9 (relative), the actuator gets the motor's ``J``
    and ``N`` (Drake ``set_default_rotor_inertia``, ``set_default_gear_ratio``); a file
    that agrees keeps its values (a preset on its own robot). The controller's and the
    reference robot's models set rotor inertias only
    (:func:`diagrams.robots.make_controller_model`), so the file's gear ratios must be 1."""
    actuators = [plant.get_mutable_joint_actuator(i) for i in plant.GetJointActuatorIndices()]
    ratios = [a.default_gear_ratio() for a in actuators]
    if any(r != 1.0 for r in ratios):
        fail(field, "a robot file whose actuators have gear ratio 1 (the controller's model "
             f"takes the motors' reflected inertia as its rotor inertia), got {ratios}", field)
    reflected = np.asarray(motors.J, float) * np.asarray(motors.gear_ratio, float) ** 2
    for actuator, J, N, target in zip(actuators, motors.J, motors.gear_ratio, reflected):
        if not np.isclose(actuator.default_rotor_inertia(), target, rtol=1e-9, atol=0.0):
            actuator.set_default_rotor_inertia(float(J))
            actuator.set_default_gear_ratio(float(N))


def build(scenario, meshcat=None, *, export_command: bool = False) -> AdaptiveBuilt:
    """The adaptive loop of the scenario; ``export_command=True``: the reference model's
    command ``[q_command; 0]`` is the loop's input port ``desired_state``
    (:func:`build_adaptive_loop`), fixed at the scenario's by ``built.context()``."""
    c = scenario.controller
    source = scenario.robot.source()
    start = begin_loop(source, gravity=scenario.robot.gravity, with_model=False,
                       export_command=export_command)
    plant, robot = start.plant, start.robot
    x0 = initial_state(scenario, plant, robot)
    n = plant.num_velocities()
    q_command = joint_target(scenario, plant, robot)
    if len(c.K1) != n:
        fail("K1", f"{n} gains (one per joint)", list(c.K1))
    plant_data, reference_data = motor_data(c, n)
    plant_motors, reference_motors = (d.joint_parameters() for d in (plant_data, reference_data))
    if c.plant_actuator == "third_order":
        for i, L in enumerate(plant_data.L):
            if not L > 0:
                fail(f"plant_motors.L[{i}]" if c.plant_motors is not None else "plant_actuator",
                     "an inductance > 0 H for plant_actuator third_order (second_order is "
                     "the L = 0 motor)", L)
    if c.plant_motors is not None:
        for field, data in (("plant_motors", c.plant_motors),
                            ("reference_motors", c.reference_motors)):
            bad = [] if data is None else data.constant_mismatch()
            if bad:
                i = bad[0]
                warnings.warn(ScenarioWarning(
                    scenario.name, f"controller.{field}.K_T[{i}]",
                    f"K_T = {data.K_T[i]:.4g} N m/A and K_b = {data.K_b[i]:.4g} V s/rad differ "
                    f"by more than x{CONSTANT_MISMATCH_FACTOR:g}; for an ideal DC motor they "
                    "are the same number in SI units (check the data sheet's conventions)"),
                    stacklevel=2)
    fit_rotor_inertia(plant, plant_data, "plant_motors" if c.plant_motors is not None
                      else "motors")
    ref = c.reference
    if ref.q0:
        if len(ref.q0) != n:
            fail("reference.q0", f"{n} joint values", list(ref.q0))
        check_joint_limits(np.deg2rad(ref.q0), plant, "controller.reference.q0", scenario)
    if c.voltage_limit:
        limit = reference_limit = _per_joint(c.voltage_limit, n, "voltage_limit")
    elif plant_data.rating:
        limit = np.asarray(plant_data.rating, float)
        reference_limit = (np.asarray(reference_data.rating, float) if reference_data.rating
                           else limit)
    else:
        limit = reference_limit = None  # no rating (the thesis states none): no Saturation
    reference = ReferenceModel(motors=reference_motors, q_command=q_command, params=ref,
                               voltage_limit=reference_limit)
    with fields_of("controller"):
        return build_adaptive_loop(
            source, c, plant_motors, reference, x0[:n], voltage_limit=limit,
            hand_frame=(end_effector_name(scenario, robot) if c.coordinates == "hand"
                        else None),
            gravity=scenario.robot.gravity, log_period=scenario.simulation.log_period,
            meshcat=meshcat, start=start,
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
    z = designed_mismatch(built, result)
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


def designed_mismatch(built, result):
    """The disturbance ``z′`` of the error system ``ė₂ = K₁e₁ + K₂e₂ (+ K₃e₃) + z′`` (the
    model mismatch of (3.72)–(3.74)) at every logged sample, computed from the models and
    the design, not from the logged accelerations::

        z′ = θ̈*_d − θ̈_p,      θ̈*_d = θ̈_r − (K₁e₁ + K₂e₂ (+ K₃e₃))   (the design's gains)

    * ``θ̈_r``: the reference robot's own dynamics (its ``M``, ``C``, ``g``, its simplified
      motors driven by its ``u_r``, its payload step) evaluated at the sampled reference
      state ``x_r`` and time (the reference sub-diagram's ``acceleration`` in a fresh
      context), with ``u_r`` the same evaluation's ``reference_input``;
    * ``V_d``: the *designed* controller's voltage: a copy of the controller block built
      from the scenario's design (``implemented_gain_scale`` 1, the other arguments as in
      the loop), evaluated at the sampled inputs (the measured plant state, ``x_r``, ``θ̈_r``,
      ``u_r``), with the loop controller's logged integral/adaptation state and held model
      terms, limited by the rating;
    * ``θ̈_p = M_p⁻¹(τ + τ_g − C v − d v)`` of the plant's ``M``, ``C``, ``g`` (and joint
      damping ``d``) at the sampled ``x_p``, with the plant's motor torque under ``V_d``:
      the logged motor torque ``K_T i − D θ̇`` (the third-order motor's current is a
      state) moved quasi-statically by ``(K_T/R)(V_d − V)`` for the difference between the
      designed and the applied voltage (0 when the controller is its design).

    When the controller implements its design, ``V_d = V`` and ``z′ = ė₂ − K e`` of the
    simulated motion, so ``V̇ = −eᵀQe + 2vᵀz′`` (3.72) agrees with the numerical
    derivative of the logged ``V`` to the accuracy of the differentiation; when its gains
    differ from the design ``P`` came from (``implemented_gain_scale`` ≠ 1), ``V_d ≠ V``
    and the identity fails by ``≈ 2vᵀ(K_d − K_c)e``. In hand coordinates (chapter 4)
    ``z′ = ẍ*_d − ẍ_p`` with ``ẍ = J θ̈ + J̇ θ̇`` of the hand frame."""
    design, n = built.design, built.design.n_joints
    e = result["error"].data
    t = result["state"].t
    x_p = result["state"].data
    x_r = result["reference_state"].data
    measured = result["measured_state"].data
    applied = result["voltage"].data
    torque = result["torque"].data
    terms = result["model_terms"].data if "model_terms" in result.signals else None
    xc = result["controller_state"].data if "controller_state" in result.signals else None
    model = built.controller_model
    twin = ModelReferenceAdaptiveController(
        model.plant, model.context, dc.replace(built.params, implemented_gain_scale=1.0),
        **built.controller_options)
    tctx = twin.CreateDefaultContext()
    ports = {name: twin.GetInputPort(name) for name in
             ("estimated_state", "reference_state", "reference_acceleration",
              "reference_input")}
    reference = built.reference
    rctx = reference.CreateDefaultContext()
    rplant = built.reference_plant
    rplant_ctx = reference.GetMutableSubsystemContext(rplant, rctx)
    plant = built.plant
    pctx = plant.CreateDefaultContext()
    damping = np.zeros(n)
    for i in range(plant.num_joints()):
        joint = plant.get_joint(JointIndex(i))
        if joint.num_velocities():
            damping[joint.velocity_start():joint.velocity_start() + joint.num_velocities()] \
                = joint.default_damping_vector()
    motors = built.plant_motors
    gain = motors.K_T / motors.R
    limit = built.voltage_limit
    qdd_r = np.empty((len(t), n))
    qdd_p = np.empty((len(t), n))
    for k in range(len(t)):
        rctx.SetTime(t[k])
        rplant.SetPositionsAndVelocities(rplant_ctx, x_r[k])
        qdd_r[k] = reference.GetOutputPort("acceleration").Eval(rctx)
        u_r = reference.GetOutputPort("reference_input").Eval(rctx)
        tctx.SetTime(t[k])
        for name, value in (("estimated_state", measured[k]), ("reference_state", x_r[k]),
                            ("reference_acceleration", qdd_r[k]), ("reference_input", u_r)):
            ports[name].FixValue(tctx, value)
        if xc is not None:
            tctx.SetContinuousState(xc[k])
        if terms is not None:
            tctx.SetDiscreteState(terms[k])
        V_d = twin.GetOutputPort("control").Eval(tctx)
        if limit is not None:
            V_d = np.clip(V_d, -limit, limit)
        tau = torque[k] + gain * (V_d - applied[k])
        plant.SetPositionsAndVelocities(pctx, x_p[k])
        M = plant.CalcMassMatrix(pctx)
        rhs = (tau + plant.CalcGravityGeneralizedForces(pctx) - plant.CalcBiasTerm(pctx)
               - damping * x_p[k, n:])
        qdd_p[k] = np.linalg.solve(M, rhs)
    if built.hand_frame is None:
        z = qdd_r - qdd_p
    else:
        z = (_task_acceleration(built, x_r, qdd_r) - _task_acceleration(built, x_p, qdd_p))
    K = [design.K1, design.K2] + ([design.K3] if design.augmented else [])
    for j, g in enumerate(K):
        z = z - e[:, j * n:(j + 1) * n] * np.asarray(g, float)
    return z


def _task_acceleration(built, states, accelerations):
    """``ẍ = J θ̈ + J̇ θ̇`` of the hand frame along logged joint states (hand coordinates)."""
    plant = built.plant
    ctx = plant.CreateDefaultContext()
    frame = built.robot.frame(built.hand_frame)
    rows = built.params.task
    out = np.empty((len(states), accelerations.shape[1]))
    for k, (x, qdd) in enumerate(zip(states, accelerations)):
        plant.SetPositionsAndVelocities(ctx, x)
        out[k] = jacobian(plant, ctx, frame, rows) @ qdd + jdot_v(plant, ctx, frame, rows)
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
    # np.gradient is one-sided at the ends: judge the interior samples (all of them for a
    # run stopped after two or three samples, which has no interior worth the name)
    interior = slice(1, -1) if len(tl) > 3 else slice(None)
    out_mask = outside[interior]
    decrease = Vdot[interior][out_mask] <= 1e-9 * max(1.0, np.abs(Vdot).max())
    scale = np.abs(bound[interior]) + 1e-12
    applied = np.abs(result["voltage"].data)
    limit = built.voltage_limit
    demanded_t = result["voltage_command"].t
    demanded = np.abs(result["voltage_command"].data)
    clipped = (np.zeros_like(demanded, bool) if limit is None else demanded > limit)
    # the share of the (uniformly spaced) log samples clipped, times the run's length
    span = float(demanded_t[-1] - demanded_t[0]) if demanded_t.size > 1 else 0.0
    # rms over the run of the logged (uniformly sampled) joint errors
    rms = np.sqrt(np.mean(e ** 2, axis=0))
    current, power = electrical(built, result)
    energy = np.trapezoid(power, result["torque"].t, axis=0)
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
        # the controller's demand, before the Saturation block (the motors get the clipped
        # voltage): its largest |V| per motor, the time and fraction of the run each motor
        # spends clipped, and the largest clipped amount (demand − rating)
        "max_voltage_command": float(demanded.max()),
        "max_demanded_voltage_per_motor": demanded.max(axis=0).tolist(),
        "saturated_fraction": float(np.mean(np.any(clipped, axis=1))),
        "saturated_fraction_per_motor": np.mean(clipped, axis=0).tolist(),
        "saturated_time_s": (np.mean(clipped, axis=0) * span).tolist(),
        "max_clipped_voltage_per_motor": (np.zeros(n) if limit is None else np.maximum(
            0.0, demanded.max(axis=0) - limit)).tolist(),
        "max_torque": float(np.max(np.abs(result["torque"].data))),
        # armature current i = (τ + D θ̇)/K_T and electrical power V·i per motor
        # (electrical): the power the thesis's motor data draw, whatever the rating
        "max_current_per_motor_A": np.max(np.abs(current), axis=0).tolist(),
        "max_electrical_power_per_motor_W": np.max(power, axis=0).tolist(),
        "max_total_electrical_power_W": float(np.max(np.sum(power, axis=1))),
        "electrical_energy_per_motor_J": energy.tolist(),
        "lyapunov_samples_tested": int(out_mask.size),
        "lyapunov_samples_outside": int(np.count_nonzero(out_mask)),
        "lyapunov_max_bound_ratio": float(ratio[interior].max()),
        # None when no sample lies outside the bound region (nothing to test)
        "lyapunov_decrease_fraction": float(np.mean(decrease)) if decrease.size else None,
        "lyapunov_bound_median_rel_error": float(np.median(
            np.abs(Vdot[interior] - bound[interior]) / scale)),
        "final_lyapunov": float(result["lyapunov"].data[-1, 0]),
        # the Lyapunov design of the run (AᵀP + PA = −Q): its weight and the per-joint
        # blocks of P named as in the thesis's (6.1)
        "lyapunov_Q_weight": float(np.max(np.diag(built.design.Q))),
        **{f"lyapunov_{name}_per_joint": values.tolist() for name, values
           in p_blocks(built.design.P, n).items()},
        "final_controller_error": float(np.max(np.abs(result["error"].data[-1, :n]))),
    }


def electrical(built, result):
    """``(i, P)``: the armature current and electrical power ``P = V i`` of each plant
    motor at the logged samples (rows), from the logged motor torque ``τ = K_T i − D θ̇``
    (:class:`systems.adaptive_control.dc_motor` output ``generalized_force``), the plant's joint rates and
    the applied voltage; exact for both motor models (the third-order motor's ``i`` is its
    state, the simplified one's ``(V − K_b θ̇)/R``)."""
    n = built.plant.num_velocities()
    motors = built.plant_motors
    t = result["torque"].t
    state = result["state"]
    rates = np.column_stack([np.interp(t, state.t, state.data[:, n + j]) for j in range(n)])
    voltage = result["voltage"]
    volts = np.column_stack([np.interp(t, voltage.t, voltage.data[:, j]) for j in range(n)])
    current = (result["torque"].data + np.asarray(motors.D) * rates) / np.asarray(motors.K_T)
    return current, volts * current


#: The task: the plant settles onto the reference robot, its steady-state error (mean
#: |q_r − q_p| over the last :data:`STEADY_STATE_WINDOW_S`) within this fraction of the
#: run's largest joint travel (command − start, of the plant or of the reference robot):
#: a tenth of the motion. The thesis's fixed-model mismatch left 45° on a joint; the
#: shipped fixed-model twins keep about 2° of their 35° travel (6 %), the adaptive and
#: integral runs under 0.6°.
STEADY_STATE_FRACTION = 0.1
#: ... and at least this (deg), for a run whose start is its command: the smallest offset
#: the claims call visible (:data:`OFFSET_MIN_DEG`).
STEADY_STATE_FLOOR_DEG = 0.1


def envelope(scenario, built, result, metrics) -> Optional[str]:
    """A joint of the plant more than a turn from the reference robot's (unstable loop)."""
    return beyond_a_turn(metrics["max_tracking_error_deg"], "tracking error")


def task(scenario, built, result, metrics) -> str:
    """Achieved when the steady-state error is within :data:`STEADY_STATE_FRACTION` of the
    largest joint travel (at least :data:`STEADY_STATE_FLOOR_DEG`)."""
    n = built.plant.num_velocities()
    q_c = np.rad2deg(joint_target(scenario, built.plant, built.robot))
    starts = (result["state"].data[0, :n], result["reference_state"].data[0, :n])
    travel = max(float(np.max(np.abs(q_c - np.rad2deg(q)))) for q in starts)
    bound = max(STEADY_STATE_FRACTION * travel, STEADY_STATE_FLOOR_DEG)
    error = metrics["max_steady_state_error_deg"]
    return verdict([] if error <= bound else
                   [f"steady-state error {error:.3g} deg > {bound:.3g} deg "
                    f"({STEADY_STATE_FRACTION:g} of the {travel:.3g} deg travel)"])


def discrepancy(c) -> str:
    """The plant/model discrepancy of config ``c`` in words (for the claim rows)."""
    ref = c.reference
    parts = []
    if ref.payload_kg > 0:
        parts.append(f"model payload {ref.payload_kg:.4g} kg, plant none")
    if ref.payload_step is not None and ref.payload_step.mass_kg > 0:
        parts.append(f"+{ref.payload_step.mass_kg:.4g} kg on the reference robot from "
                     f"t = {ref.payload_step.t_step:g} s")
    if c.plant_motors is None:
        parts.append("motors table 6.9 (model) vs 6.8 (plant)")  # the presets (thesis)
    elif c.reference_motors is not None and c.reference_motors != c.plant_motors:
        parts.append("inline motors: reference_motors (model) vs plant_motors (plant)")
    else:
        parts.append("inline motors, the same in the model and the plant")
    return "; ".join(parts)


#: Units of the metrics whose name carries none (:func:`diagrams.experiments.metric_unit`).
#: The arms' joints are revolute and every motor is a voltage-driven DC motor. The
#: controller's error ``e = [e₁; e₂ (; e₃)]`` holds the position error, its rate (and its
#: integral) in joint (rad) or hand (m) coordinates, so ``V = eᵀPe`` mixes their units.
METRIC_UNITS = {
    "adaptation": "text",
    "discrepancy": "text",
    "max_voltage": "V",
    "max_voltage_per_motor": "V",
    "voltage_limit": "V",
    "max_voltage_command": "V",
    "max_demanded_voltage_per_motor": "V",
    "max_clipped_voltage_per_motor": "V",
    "saturated_fraction_per_motor": "1",
    "max_torque": "N·m",
    "max_current_per_motor_A": "A",
    "max_electrical_power_per_motor_W": "W",
    "max_total_electrical_power_W": "W",
    "electrical_energy_per_motor_J": "J",
    "lyapunov_samples_tested": "count",
    "lyapunov_samples_outside": "count",
    "lyapunov_bound_median_rel_error": "1",
    "final_lyapunov": "mixed (eᵀPe; e in rad, rad/s or m, m/s)",
    "lyapunov_Q_weight": "1 (Q = weight × I)",
    **{f"lyapunov_P{i}_per_joint": "mixed (a block of P)" for i in range(1, 7)},
    "final_controller_error": "rad (m in hand coordinates)",
}

#: The captions of :func:`figures` and :func:`summary_figures`.
FIGURE_CAPTIONS = {
    "response": ("Joint angles of the plant (solid) and of the reference model (dashed, same "
                 "colour); the tracking errors q_r − q_p; the motor voltages applied "
                 "(solid) and demanded by the controller before the saturation (dashed), "
                 "with the voltage rating ±V_max (black dotted)."),
    "lyapunov": ("The rate of the Lyapunov function V = eᵀPe: differentiated numerically "
                 "from the logged V (solid) and computed as −eᵀQe + 2vᵀz′ from the models "
                 "(dashed); the two agree when the controller implements its design."),
    "runs_three_link_mrac": ("One panel per run of the three-link arm (variants without "
                             "'_no_adaptation' adapt; their twins do not), sharing the log "
                             "axis: per joint, the rms (blue) and largest (orange) tracking "
                             "error |q_r − q_p|."),
    "model_order": ("The thesis's runs, simplified motors (L = 0, blue), against the same runs "
                    "with third-order motors (inductances a guess, red): total rms tracking "
                    "error and largest tracking error |q_r − q_p|, log scale. A run whose "
                    "third-order twin diverged (the delay runs: the inductance's lag with the "
                    "1 ms delay, unstable as intended) has no pair and is left out."),
    "runs_t3_776_mrac": ("One panel per run of the T3-776 arm at each model refresh rate "
                         "(and with a measurement delay), adaptive and fixed-model twins, "
                         "sharing the log axis: per joint, the rms (blue) and largest "
                         "(orange) tracking error |q_r − q_p|."),
}

#: The shipped runs drawn as small multiples, per experiment (:data:`SMALL_MULTIPLES`).
MULTIPLE_VARIANTS = {
    "three_link_mrac": ("plain", "plain_no_adaptation", "initial_error_fixed_model",
                        "integral", "integral_no_adaptation", "integral_same_gains",
                        "integral_same_gains_no_adaptation", "refresh6",
                        "refresh6_no_adaptation", "hand", "hand_no_adaptation"),
    "t3_776_mrac": ("200hz", "200hz_no_adaptation", "50hz", "50hz_no_adaptation", "5hz",
                    "5hz_no_adaptation", "delay", "delay_no_adaptation",
                    "implementation_delay", "implementation_delay_no_adaptation",
                    "initial_error", "initial_error_no_adaptation"),
}

#: The experiments whose runs the report draws as one figure of small multiples.
SMALL_MULTIPLES = {experiment: f"runs_{experiment}" for experiment in MULTIPLE_VARIANTS}


def _legend_below(ax, n: int) -> None:
    """The legend of ``ax`` under its axes (outside the data), in up to three columns."""
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), ncols=min(n, 3),
              borderaxespad=0.0)


def figures(scenario, built, result) -> dict:
    n = built.plant.num_velocities()
    t = result["state"].t
    deg = 180.0 / np.pi
    fig, axes = plots.figure(1, 3, width=13.0, height=4.2, layout="constrained")
    fig.suptitle(scenario.name)
    ax = axes[0, 0]
    for j in range(n):
        line, = ax.plot(t, result["state"].data[:, j] * deg, label=f"$q_{{p{j + 1}}}$")
        ax.plot(result["reference_state"].t, result["reference_state"].data[:, j] * deg, "--",
                color=line.get_color(), lw=0.9)
    ax.set(xlabel="time $t$ (s)", ylabel="joint angle (deg)",
           title="plant (solid), reference model (dashed)")
    _legend_below(ax, n)
    ax = axes[0, 1]
    joint_error = result["reference_state"].data[:, :n] - result["state"].data[:, :n]
    for j in range(n):
        ax.plot(t, joint_error[:, j] * deg, label=f"$e_{{{j + 1}}}$")
    ax.set(xlabel="time $t$ (s)", ylabel=r"tracking error $e_1 = q_r - q_p$ (deg)",
           title="tracking errors")
    _legend_below(ax, n)
    ax = axes[0, 2]
    for j in range(n):
        line, = ax.plot(result["voltage"].t, result["voltage"].data[:, j],
                        label=f"$V_{{{j + 1}}}$")
        ax.plot(result["voltage_command"].t, result["voltage_command"].data[:, j], "--",
                color=line.get_color(), lw=0.8)
    if built.voltage_limit is not None:
        for sign in (1.0, -1.0):
            ax.axhline(sign * float(np.max(built.voltage_limit)), color="k", ls=":", lw=0.8,
                       label="rating" if sign > 0 else None)
    ax.set(xlabel="time $t$ (s)", ylabel="voltage (V)",
           title="applied (solid), demanded (dashed)")
    _legend_below(ax, n + (built.voltage_limit is not None))
    fig2, axes2 = plots.figure(width=6.4, height=3.8)
    tl, Vdot, bound, _ = lyapunov_check(built, result)
    ax = axes2[0, 0]
    ax.plot(tl, Vdot, label=r"$\dot V$ (numerical, from logged $V = e^T P e$)")
    ax.plot(tl, bound, "--", label=r"$-e^T Q e + 2 v^T z'$")
    ax.set(xlabel="time $t$ (s)", ylabel=r"$\dot V$ (unit of $V$ per s)",
           title=f"{scenario.name}: Lyapunov rate")
    _legend_below(ax, 2)
    fig2.set_layout_engine("constrained")
    return {"response": fig, "lyapunov": fig2}


def _error_panels(runs, experiment: str, variants):
    """Small multiples of the runs of ``experiment`` found: one panel per run (titled by
    its variant, at most three per row, shared axes), the per-joint rms and largest
    tracking errors (deg, log scale)."""
    found = [(v, runs.metrics(experiment, v)) for v in variants]
    found = [(v, m) for v, m in found
             if m and m.get("rms_tracking_error_deg") and m.get("max_tracking_error_deg")]
    if not found:
        return None
    ncols = min(3, len(found))
    nrows = -(-len(found) // ncols)
    fig, axes = plots.figure(nrows, ncols, width=3.4 * ncols, height=2.4 * nrows + 0.6,
                             layout="constrained", sharex=True, sharey=True)
    floor = 1e-6  # deg: the axis floor for a zero error
    for ax, (variant, m) in zip(axes.flat, found):
        rms = np.maximum(np.asarray(m["rms_tracking_error_deg"], float), floor)
        top = np.maximum(np.asarray(m["max_tracking_error_deg"], float), floor)
        x = np.arange(1, rms.size + 1)
        ax.bar(x - 0.2, rms, width=0.4, color="C0", label="rms")
        ax.bar(x + 0.2, top, width=0.4, color="C1", label="largest")
        ax.set(yscale="log", title=variant, xticks=x)
    for ax in axes[:, 0]:
        ax.set_ylabel("tracking error (deg)")
    for ax in axes[-1]:
        ax.set_xlabel("joint (index $j$)")
    plots.drop_empty(axes, len(found))
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=2)
    fig.suptitle(f"{experiment}: one panel per run")
    return fig


#: Suffixes of the variants beyond the thesis, with what they change (no fixed-model twin).
BEYOND_THE_THESIS = {"_third_order": "third-order motors (L > 0)",
                     "_consistent_motors": "motor constants K_b = K_T (gear reading)"}
#: Beyond-the-thesis adaptive runs with a fixed-model twin of another name:
#: ``(experiment, variant): twin variant``.
BEYOND_THE_THESIS_TWINS = {("three_link_mrac", "pi"): "plain_no_adaptation"}


def beyond_the_thesis(experiment: str, variant: str) -> bool:
    """Whether ``(experiment, variant)`` is a run beyond the thesis (another motor model,
    other motor constants or another adaptation law than the thesis's own runs)."""
    return (any(variant.endswith(suffix) for suffix in BEYOND_THE_THESIS)
            or (experiment, variant) in BEYOND_THE_THESIS_TWINS)


def _model_order_figure(runs):
    """The thesis's runs (L = 0 motors) against their third-order twins
    (``<variant>_third_order``): per run, the total rms tracking error and the largest
    tracking error, both models side by side."""
    pairs = []
    for experiment, variant in ADAPTIVE_RUNS:
        a = runs.metrics(experiment, variant)
        b = runs.metrics(experiment, variant + "_third_order")
        if a and b:
            pairs.append((f"{_short(experiment)} {variant}", a, b))
    if not pairs:
        return None
    fig, axes = plots.figure(1, 2, width=11.0, height=4.2, layout="constrained")
    x = np.arange(len(pairs))
    largest = lambda m: max(m["max_tracking_error_deg"])  # noqa: E731
    for ax, of, label in ((axes[0, 0], lambda m: m["total_rms_tracking_error_deg"],
                           "total rms tracking error (deg)"),
                          (axes[0, 1], largest, "largest tracking error |q_r − q_p| (deg)")):
        for dx, index, colour, name in ((-0.2, 1, "C0", "L = 0 (thesis)"),
                                        (0.2, 2, "C3", "third order (L > 0)")):
            values = [max(float(of(p[index])), 1e-6) for p in pairs]
            ax.bar(x + dx, values, width=0.4, color=colour, label=name)
        ax.set(ylabel=label, yscale="log", xticks=x)
        ax.set_xticklabels([p[0] for p in pairs], fontsize=7, rotation=35, ha="right")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=2)
    fig.suptitle("Model order: the thesis's simplified motors against third-order motors")
    return fig


def summary_figures(runs) -> dict:
    """Small multiples of the runs of each experiment of :data:`SMALL_MULTIPLES` found in
    the report (:func:`_error_panels`), and the model-order comparison
    (:func:`_model_order_figure`)."""
    out = {}
    for experiment, name in SMALL_MULTIPLES.items():
        fig = _error_panels(runs, experiment, MULTIPLE_VARIANTS[experiment])
        if fig is not None:
            out[name] = fig
    fig = _model_order_figure(runs)
    if fig is not None:
        out["model_order"] = fig
    return out


_T = "Tosunoglu 1986"

#: Adaptive against fixed model: the fixed-model twin's total rms tracking error
#: ``√Σⱼ rmsⱼ²`` must be at least this many times the adaptive run's (a 20 % smaller
#: error with adaptation). Our choice: the thesis states that the adaptation reduces the
#: error the discrepancy causes without a number (its comparison figures are lost); the
#: representative claims declare a :class:`~diagrams.claims.Tuning` over the adaptation
#: gains, the value of ours the reduction depends on.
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
#: The same as a bound on the share of those samples on which V does not decrease.
LYAPUNOV_NOT_DECREASING_MAX = 1.0 - LYAPUNOV_DECREASE_MIN
#: The numerical V̇ (``np.gradient`` of the logged V) and ``−eᵀQe + 2vᵀz′`` must agree
#: to this median relative difference: 25 times the 4e-5 the second-order difference of
#: the 5 ms log leaves on the fixed-model run (4.2e-5 shipped, the same at accuracy 1e-6).
LYAPUNOV_IDENTITY_MAX_REL = 1e-3
#: A refresh-rate effect is "visible" when the peak tracking overshoot at the lower rate
#: exceeds the one at 200 Hz by more than this fraction of the latter.
REFRESH_VISIBLE_REL = 0.1

#: (experiment, variant) of the adaptive runs that have a ``<variant>_no_adaptation`` twin.
ADAPTIVE_RUNS = (("three_link_mrac", "plain"), ("three_link_mrac", "integral"),
                 ("three_link_mrac", "integral_same_gains"), ("three_link_mrac", "hand"),
                 ("three_link_mrac", "refresh6"), ("t3_776_mrac", "50hz"),
                 ("t3_776_mrac", "200hz"), ("t3_776_mrac", "5hz"),
                 ("t3_776_mrac", "delay"), ("t3_776_mrac", "implementation_delay"),
                 ("t3_776_mrac", "initial_error"))
#: The T3-776 runs of the thesis's disturbance studies (ch. 6: "in all cases system
#: stability is preserved, reference trajectory is tracked, and steady-state error is
#: eliminated with the disturbance rejection feature"), by disturbance.
DISTURBANCE_RUNS = {"plant/model parameter discrepancy": "50hz",
                    "different initial positions": "initial_error",
                    "measurement delay": "delay",
                    "delay in control law implementation": "implementation_delay"}
#: The T3-776 runs whose steady-state error must vanish (the disturbances, and the other
#: refresh rates).
STEADY_STATE_RUNS = ("50hz", "200hz", "5hz", "delay", "implementation_delay",
                     "initial_error")
#: The adaptation claims judged over a scan of the adaptation exponent ``k`` (the 3-link
#: and T3-776 representatives, the latter with and without the measurement delay; all
#: nine would be 81 more runs of the main job).
TUNED_ADAPTIVE_RUNS = (("three_link_mrac", "plain"), ("t3_776_mrac", "50hz"),
                       ("t3_776_mrac", "delay"))
#: The scan of the adaptation exponent ``k`` (``adaptation_exponent``: gains × 10^k):
#: −3 … +1 in steps of 0.5, the thesis's ``Sᵢ = Rᵢ = 10^k I`` with ``k`` lost.
ADAPTATION_EXPONENTS = tuple(np.round(np.arange(-3.0, 1.0 + 1e-9, 0.5), 1).tolist())


def twin_variant(variant: str) -> str:
    """The variant of an adaptive run's fixed-model twin (``adaptation: none``)."""
    return f"{variant}_no_adaptation"


def _short(experiment: str) -> str:
    return {"three_link_mrac": "three_link", "t3_776_mrac": "t3_776"}[experiment]


def _chapter(experiment: str) -> str:
    return ("ch. 3, 3-link simulations" if experiment == "three_link_mrac"
            else "ch. 6, T3-776 simulations")


def _fmt(values, digits=4):
    return "[" + ", ".join(f"{float(v):.{digits}g}" for v in values) + "]"


def _adaptation_claim(experiment, variant, twin=None):
    twin = twin or twin_variant(variant)
    tuned = (experiment, variant) in TUNED_ADAPTIVE_RUNS
    beyond = beyond_the_thesis(experiment, variant)
    source = (f"{_T}, {_chapter(experiment)} ({variant}): adaptive vs fixed model"
              if not beyond else
              f"beyond the thesis: {variant} adaptation (Landau 1979) on the "
              f"{_chapter(experiment)}")
    scan = ()
    if tuned:
        shipped = 0.0  # the shipped runs' adaptation_exponent (tested against the files)
        scan = (Tuning(
            "controller.adaptation_exponent", ("adaptive",), values=ADAPTATION_EXPONENTS,
            scan=True, shipped=shipped, label="k",
            why=("the thesis's S_i = R_i = 10^k I with k lost in the scan: the claim is "
                 "judged at every k of -3 ... +1 (step 0.5); a probe that fails (unstable) "
                 "does not hold; the row names the range of k where adaptation helps")),)
    return Claim(
        key=f"tosunoglu.{_short(experiment)}.{variant}.adaptation_helps", section=SOURCE.key,
        source=source,
        statement=("the adaptation reduces the tracking error caused by the plant/model "
                   f"discrepancy ({variant} run against its fixed-model twin {twin})"),
        runs={"adaptive": (experiment, variant), "fixed": (experiment, twin)},
        conditions=(
            Condition(Quantity("total rms tracking error √Σ rms_j², fixed model / adaptive",
                               "", lambda m: m["fixed"]["total_rms_tracking_error_deg"]
                               / m["adaptive"]["total_rms_tracking_error_deg"]),
                      ">=", ADAPTATION_RATIO_MIN,
                      choice(f"{ADAPTATION_RATIO_MIN:g}: a 20 % smaller rms error with "
                             "adaptation, ours (the thesis states the reduction without a "
                             "number; its comparison figures are lost)"
                             + ("; judged over the adaptation exponent k (scan)" if tuned
                                else "; the scan over the adaptation exponent k is declared "
                                     "on the representative runs (3-link plain, T3-776 "
                                     "50 Hz, delay)"))),),
        detail=lambda m: (
            f"rms tracking error {m['adaptive']['total_rms_tracking_error_deg']:.4g} deg "
            f"adaptive, {m['fixed']['total_rms_tracking_error_deg']:.4g} deg fixed model; "
            f"per joint {_fmt(m['adaptive']['rms_tracking_error_deg'], 3)} vs "
            f"{_fmt(m['fixed']['rms_tracking_error_deg'], 3)} deg; discrepancy: "
            f"{m['adaptive'].get('discrepancy', 'see the scenario')}"),
        falsifiers=(
            # (adaptation: none would make the adaptive run its twin, already run: the
            # adaptation gains scaled down leave the adaptive law in place, inert)
            Falsifier("adaptation gains ×1e-12 in the adaptive run (adaptation_exponent "
                      "-12)", {"adaptive": ("controller.adaptation_exponent=-12.0",)}),),
        tuning=scan)


def _integral_claim(suffix, label):
    return Claim(
        key=f"tosunoglu.three_link.integral_removes_offset{suffix}", section=SOURCE.key,
        source=f"{_T}, ch. 3, (3.109)-(3.127) and the 3-link simulations ({label})",
        statement=("with a parameter mismatch a steady-state offset remains without "
                   "integral feedback; the integral feedback removes it (same K1, K2 in "
                   f"both runs, {label})"),
        runs={"plain": ("three_link_mrac", "plain" + suffix),
              "integral": ("three_link_mrac", "integral_same_gains" + suffix)},
        conditions=(
            Condition(Quantity("largest steady-state error without integral feedback", "deg",
                               lambda m: m["plain"]["max_steady_state_error_deg"]),
                      ">", OFFSET_MIN_DEG,
                      physical(f"{OFFSET_MIN_DEG:g} deg: an offset visible at the plots' "
                               "scale, 1e4× the numerical noise of the metric (the thesis's "
                               "own mismatch left 45 deg on joint 3)")),
            Condition(Quantity("steady-state error without / with integral feedback", "",
                               lambda m: m["plain"]["max_steady_state_error_deg"]
                               / max(m["integral"]["max_steady_state_error_deg"], 1e-12)),
                      ">=", INTEGRAL_OFFSET_RATIO_MIN,
                      physical(f"{INTEGRAL_OFFSET_RATIO_MIN:g}: 'removes' read as an order of "
                               "magnitude; the integrator's steady state is e = 0 "
                               "((3.109)-(3.127)), so what remains is its slow last decay"))),
        detail=lambda m: (
            f"steady-state error per joint {_fmt(m['plain']['steady_state_error_deg'], 3)} deg "
            f"without, {_fmt(m['integral']['steady_state_error_deg'], 3)} deg with"),
        falsifiers=(Falsifier("the integral feedback off in the integral run (K3 removed: "
                              "it becomes the plain run)",
                              {"integral": ("controller.K3=[]",)}),))


def _steady_state_claim(variant):
    return Claim(
        key=f"tosunoglu.t3_776.{variant}.steady_state_error_vanishes", section=SOURCE.key,
        source=f"{_T}, ch. 6, T3-776 ({variant})",
        statement=("with the payload discrepancy the system stays stable, tracks the "
                   "reference and the steady-state error vanishes with integral feedback"),
        runs={"run": ("t3_776_mrac", variant)},
        conditions=(
            Condition(Quantity(f"largest steady-state error (mean |e| over the last "
                               f"{STEADY_STATE_WINDOW_S:g} s)", "deg",
                               lambda m: m["run"]["max_steady_state_error_deg"]),
                      "<", T3_STEADY_STATE_MAX_DEG,
                      physical(f"{T3_STEADY_STATE_MAX_DEG:g} deg: 1/90 of the 0.9 deg "
                               "overshoot the thesis reports on joint 6, below its plots' "
                               "resolution; a 0.13 deg limit cycle does not pass")),),
        detail=lambda m: (f"steady-state error per joint "
                          f"{_fmt(m['run']['steady_state_error_deg'], 3)} deg; largest "
                          f"tracking error {max(m['run']['max_tracking_error_deg']):.3g} deg"),
        falsifiers=(Falsifier("the integral feedback off (K3 removed)",
                              {"run": ("controller.K3=[]",)}),))


def _refresh_claim(key, rate, reference):
    return Claim(
        key=f"tosunoglu.t3_776.refresh_{key}_vs_200hz", section=SOURCE.key,
        source=f"{_T}, {reference}",
        statement=(f"refreshing the nonlinear terms at 200 Hz instead of {rate} Hz gives a "
                   "smoother response with smaller overshoot"),
        runs={"low": ("t3_776_mrac", key), "high": ("t3_776_mrac", "200hz")},
        conditions=(
            Condition(Quantity(f"peak overshoot of the reference robot's motion, {rate} Hz / "
                               "200 Hz", "", lambda m: m["low"]["max_tracking_overshoot_deg"]
                               / m["high"]["max_tracking_overshoot_deg"]),
                      ">", 1.0 + REFRESH_VISIBLE_REL,
                      choice(f"{1 + REFRESH_VISIBLE_REL:g}: a difference of "
                             f"{100 * REFRESH_VISIBLE_REL:g} %, ours, for 'visibly smaller' "
                             "(the thesis gives 0.9 deg on joint 6 at 50 Hz, no number at "
                             "200 Hz); no tuning: the refresh rate, the only value it "
                             "depends on, is the claim's own variable")),),
        detail=lambda m: (
            f"peak (q_p − q_r)·sign(motion) {m['low']['max_tracking_overshoot_deg']:.4g} deg "
            f"at {rate} Hz, {m['high']['max_tracking_overshoot_deg']:.4g} deg at 200 Hz; "
            f"overshoot past the command {m['low']['max_overshoot_deg']:.4g} / "
            f"{m['high']['max_overshoot_deg']:.4g} deg (the reference robot's own). The "
            "reflected rotor inertias dominate M(q), which barely changes between refreshes"),
        falsifiers=(Falsifier(f"the rates made equal: the {rate} Hz run refreshed at 200 Hz",
                              {"low": ("controller.refresh_rate_hz=200.0",)}),))


def _not_decreasing(m):
    f = m["run"]["lyapunov_decrease_fraction"]
    return float("nan") if f is None else 1.0 - float(f)


LYAPUNOV_CLAIM = Claim(
    key="tosunoglu.three_link.lyapunov_decreases_outside_region", section=SOURCE.key,
    source=f"{_T}, ch. 3, (3.71)-(3.74)",
    statement=("V̇ = −eᵀQe + 2vᵀz′ (3.72), and outside the region ‖e‖ ≤ 2 λmax(P) ‖z′‖ / "
               "λmin(Q) the Lyapunov function decreases (fixed model, the plant starting "
               "5-35 deg from the reference robot)"),
    runs={"run": ("three_link_mrac", "initial_error_fixed_model")},
    conditions=(
        Condition(Quantity("share of the samples outside the bound region", "",
                           lambda m: m["run"]["lyapunov_samples_outside"]
                           / max(m["run"]["lyapunov_samples_tested"], 1)),
                  ">=", LYAPUNOV_OUTSIDE_MIN,
                  choice(f"{LYAPUNOV_OUTSIDE_MIN:g}: the test needs samples outside the "
                         "region to bite (a tenth of the run, > 150 samples); a "
                         "precondition, not a tuned value, so no tuning")),
        Condition(Quantity("share of those on which V does not decrease", "",
                           _not_decreasing),
                  "<=", LYAPUNOV_NOT_DECREASING_MAX,
                  document(f"(3.72)-(3.74): outside the region V̇ < 0 at every instant; "
                           f"{100 * LYAPUNOV_NOT_DECREASING_MAX:g} % allowance for the "
                           "one-sample smoothing of the numerical derivative at its edge")),
        Condition(Quantity("median |V̇ numerical − (−eᵀQe + 2vᵀz′)| / |−eᵀQe + 2vᵀz′|", "",
                           lambda m: m["run"]["lyapunov_bound_median_rel_error"]),
                  "<", LYAPUNOV_IDENTITY_MAX_REL,
                  noise(f"{LYAPUNOV_IDENTITY_MAX_REL:g}: 25× the 4e-5 the numerical "
                        "derivative of the 5 ms log leaves (z′ from the plant's and the "
                        "reference robot's models and the designed law, not from the logged "
                        "accelerations: designed_mismatch)"))),
    detail=lambda m: (
        f"{m['run']['lyapunov_samples_outside']} of {m['run']['lyapunov_samples_tested']} "
        f"samples outside the region (largest ratio {m['run']['lyapunov_max_bound_ratio']:.3g})"),
    falsifiers=(Falsifier("a controller whose gains differ from the design P came from: "
                          "K1, K2 ×0.5 in the law, P, v and V kept (implemented_gain_scale)",
                          {"run": ("controller.implemented_gain_scale=0.5",)}),))


CLAIMS = (
    tuple(_adaptation_claim(e, v) for e, v in ADAPTIVE_RUNS)
    + tuple(_adaptation_claim(e, v, twin) for (e, v), twin in BEYOND_THE_THESIS_TWINS.items())
    + (_integral_claim("", "adaptive"), _integral_claim("_no_adaptation", "fixed model"))
    + tuple(_steady_state_claim(v) for v in STEADY_STATE_RUNS)
    + (_refresh_claim("50hz", 50, "ch. 6, Figs. 6.15-6.20"),
       _refresh_claim("5hz", 5, "ch. 6, refresh rate (5 Hz, beyond the thesis)"),
       LYAPUNOV_CLAIM)
)


# ----------------------------------------------------------------------------- the thesis's numbers

#: The thesis's tables of ``P`` (its (6.1)/(6.3) block names, per-joint diagonal values)
#: with the weight ``Q`` its text states: the 3-link arm (ch. 6, (6.3): Q = 5 I) and the
#: T3-776 (ch. 6: "Q is chosen 18 x 18 identity matrix"). The 3-link table solves
#: ``AᵀP + PA = −Q`` for its stated Q; the T3-776 table solves it for ``Q = ½ I`` (every
#: entry is half the solution for Q = I, :func:`q_factor_derivation`): an open factor of 2
#: between the text and the printed table; the shipped T3-776 runs use ``Q = 0.5``, which
#: reproduces the table to its 4 decimals.
THESIS_P_TABLES = {
    "three_link_mrac": {"Q": 5.0, "joints": (1, 3), "P": {
        "P1": (5.3968, 5.8750), "P2": (0.1852, 0.1250), "P3": (0.2557, 0.2188)}},
    "t3_776_mrac": {"Q": 1.0, "joints": (1, 4), "P": {
        "P1": (1.5154, 2.1289), "P2": (0.0165, 0.0194), "P3": (-1.0552, -2.4528),
        "P4": (0.0157, 0.0122), "P5": (-0.0040, -0.0013), "P6": (1.3543, 4.0255)}},
}


def q_factor_derivation(K1, K2, K3, table: dict) -> dict:
    """Why ``Q = 0.5 I`` reproduces the T3-776 table the thesis states for ``Q = I``.

    ``P`` is linear in ``Q`` (``AᵀP + PA = −Q``), so a table computed for another weight
    differs from ours by that factor in every entry. The derivation computes, per joint
    group (one joint of each distinct gain: ``K1[g]``, ``K2[g]``, ``K3[g]``; ``K3`` None
    without integral feedback), the weight the printed table solves,
    ``Q_t = −(AᵀP_t + P_tA)`` of the joint's error system, and the ratio of the table to
    our ``P`` for ``Q = I``. A permutation of the state (another ordering) only permutes
    ``P``'s entries, and a scaling of a state ``x → D x`` maps ``P`` to ``D⁻¹PD⁻¹``,
    which leaves the ``(e₁, e₁)`` entry ``P₁`` unchanged when ``e₁`` is not scaled; a
    uniform factor on every entry, ``P₁`` included, is only a factor on ``Q``. Returns
    ``{"weights": [diag(Q_t) per group], "ratios": [table / P(Q = I) per group]}``."""
    names = list(table)
    groups = len(next(iter(table.values())))
    weights, ratios = [], []
    for g in range(groups):
        ours = error_system_design([K1[g]], [K2[g]], 1.0,
                                   K3=None if K3 is None else [K3[g]])
        P_t = p_from_blocks({name: [table[name][g]] for name in names}, 1)
        weights.append(np.diag(lyapunov_weight_of(ours.A, P_t)).tolist())
        P_1 = p_blocks(ours.P, 1)
        ratios.append([table[name][g] / float(P_1[name][0]) for name in names])
    return {"weights": weights, "ratios": ratios}


def _joint_value(key, j):
    return lambda m: float(m["run"][key][j])


def _p_at_stated_q(name, j, q_stated):
    # P is linear in Q: our P at the thesis's stated weight from the run's design
    return lambda m: (float(m["run"][f"lyapunov_{name}_per_joint"][j]) * q_stated
                      / float(m["run"]["lyapunov_Q_weight"]))


_OFFSET_NOTE = (
    "Not reproduced; tried (L = 0 motors, no rating): the model's payload 0-960 kg gives "
    "0-3.7 deg on joint 3 (fixed model 0-8.9 deg), the plant's link masses x0.5-x3 at most "
    "1.7 deg (fixed model 9.9 deg). The model-based law leaves e1 = K1^-1 M^-1 dtau_g "
    "(tests/test_adaptive_scenarios.py checks it on the fixed-model run): with K1 = -20 a "
    "45 deg offset needs M^-1 dtau_g = 15.7 rad/s^2 on joint 3, about 8400 N m with the "
    "536 kg m^2 of joint 3 (210 of them the reflected rotor of table 6.8 with our exponent "
    "k = 2), four times the whole 2150 N m gravity torque of joint 3 at the command. No "
    "mass discrepancy of this arm gives 45 deg; the thesis's 3-link tables are lost, and "
    "its discrepancy (or arm) must have been of another kind. The 60 kg payload is our "
    "choice, not a reconstruction.")

_REFERENCE_NOTE = (
    "Most of it is the reference robot's own motion past the command (1.128 deg on joint 6 "
    "at every reference joint 2 of 55-100 deg), set by its PD gains, which are ours [G]; "
    "the plant adds 0.07 deg. Reference joint 2 (lost) cannot be reconstructed from this "
    "number: joint 6's overshoot does not depend on it (joint 3's goes 0.38-0.67 deg).")


def _thesis_comparisons():
    out = []
    key = SOURCE.key
    plain = {"run": ("three_link_mrac", "plain")}
    out += [
        Comparison("tosunoglu.three_link.plain.offset_joint3", key,
                   f"{_T}, Fig. 6.11c (text p. 173)",
                   "steady-state offset, joint 3, no integral feedback", "deg", 45.0,
                   plain, _joint_value("steady_state_error_deg", 2), note=_OFFSET_NOTE),
        Comparison("tosunoglu.three_link.plain.overshoot_joint3", key,
                   f"{_T}, Fig. 6.11c (\"more than 9 deg overshoot\")",
                   "overshoot past the command, joint 3, no integral feedback", "deg", 9.0,
                   plain, _joint_value("overshoot_deg", 2), relation=">=",
                   note="A lower bound in the text; ours is the plant's largest excursion "
                        "past the command in the direction of motion."),
        Comparison("tosunoglu.three_link.plain.overshoot_joint2", key,
                   f"{_T}, Fig. 6.11b (\"about 15 deg overshoot\")",
                   "overshoot past the command, joint 2, no integral feedback", "deg", 15.0,
                   plain, _joint_value("overshoot_deg", 1),
                   note="The same discrepancy as the offset; a larger payload raises it "
                        "(14 deg at 960 kg) but not the offset to 45 deg."),
        Comparison("tosunoglu.three_link.plain.overshoot_joint1", key,
                   f"{_T}, Figs. 6.11a and 6.2a (\"introduces 13 deg overshoot compared to "
                   "the case with integral feedback\")",
                   "overshoot past the command, joint 1, no integral feedback", "deg", 13.0,
                   plain, _joint_value("overshoot_deg", 0),
                   note="Read as joint 1's overshoot without integral feedback (the "
                        "sentence also admits the difference to the integral run, 0.002 deg "
                        "here). Joint 1 moves 5 deg and carries no gravity torque."),
        Comparison("tosunoglu.t3_776.50hz.overshoot_joint6", key,
                   f"{_T}, Figs. 6.15-6.16 (\"joint 6 ... 0.9 deg overshoot with 50 Hz\")",
                   "overshoot past the command, joint 6, 50 Hz refresh", "deg", 0.9,
                   {"run": ("t3_776_mrac", "50hz")}, _joint_value("overshoot_deg", 5),
                   note=_REFERENCE_NOTE),
        Comparison("tosunoglu.t3_776.50hz.overshoot_joint3", key,
                   f"{_T}, Figs. 6.15-6.16 (the scan's word order also reads joint 3)",
                   "overshoot past the command, joint 3, 50 Hz refresh", "deg", 0.9,
                   {"run": ("t3_776_mrac", "50hz")}, _joint_value("overshoot_deg", 2),
                   note="The alternative reading of the scanned sentence; see joint 6."),
    ]
    aliases = {kind: f"d{i}" for i, kind in enumerate(DISTURBANCE_RUNS)}
    out.append(Comparison(
        "tosunoglu.t3_776.disturbances.stable_and_offset_free", key,
        f"{_T}, ch. 6 and abstract (\"in all cases system stability is preserved, "
        "reference trajectory is tracked, and steady-state error is eliminated\")",
        f"disturbance kinds whose run ends with a steady-state error below "
        f"{T3_STEADY_STATE_MAX_DEG:g} deg (of {len(DISTURBANCE_RUNS)}: "
        + ", ".join(DISTURBANCE_RUNS) + ")", "count", float(len(DISTURBANCE_RUNS)),
        {aliases[kind]: ("t3_776_mrac", v) for kind, v in DISTURBANCE_RUNS.items()},
        lambda m: float(sum(max(m[a]["steady_state_error_deg"]) < T3_STEADY_STATE_MAX_DEG
                            for a in aliases.values())),
        factor=1.01,
        note=("A run that diverges is not a successful run, so the row is then not tested "
              "(the run's status names it). Amounts of the initial-position and "
              "implementation-delay disturbances are lost in the scan [G]: 5 deg on every "
              "joint, one 1 ms sample. The per-run steady-state claims give the values.")))
    for experiment, variant, label in (("three_link_mrac", "plain", "(6.3)"),
                                       ("t3_776_mrac", "50hz", "ch. 6, p. 189")):
        data = THESIS_P_TABLES[experiment]
        for name, values in data["P"].items():
            for g, (joint, value) in enumerate(zip(data["joints"], values)):
                stated = data["Q"]
                factor_note = ("The table solves A^T P + P A = -Q for its stated Q."
                               if experiment == "three_link_mrac" else
                               "Every entry of the printed table is half our P for the "
                               "stated Q = I: the table solves the equation for Q = 0.5 I "
                               "(q_factor_derivation; tests/test_tosunoglu_fidelity.py). "
                               "No state ordering or scaling gives a uniform factor, so "
                               "either the stated Q or the table carries a factor 2 (the "
                               "shipped runs use Q = 0.5 I, the table). Open.")
                out.append(Comparison(
                    f"tosunoglu.{_short(experiment)}.P.{name}.joint{joint}", key,
                    f"{_T}, {label}: table of P for Q = {stated:g} I",
                    f"{name}, joint {joint}, at the stated Q = {stated:g} I", "", value,
                    {"run": (experiment, variant)},
                    _p_at_stated_q(name, joint - 1, stated), factor=1.01,
                    note=factor_note))
    return tuple(out)


#: The thesis's stated numbers next to ours (:class:`diagrams.claims.Comparison`).
COMPARISONS = _thesis_comparisons()
