"""Builders: the generic half of every closed loop (plant, loggers, visualiser, ``Built``).

A family's loop builder (``build_*_loop`` in its module under :mod:`diagrams.experiments`)
starts with :func:`begin_loop` (a ``DiagramBuilder`` holding the simulated plant and the
controller's model), adds its blocks, and ends with :func:`close_loop` (a controller that
drives the plant directly) or :func:`finish_loop` (any other wiring, e.g. motors between
controller and plant). Both return a :class:`Built` (or a family's subclass of it, with
typed fields for what its metrics and figures need) whose ``diagram`` is what
:func:`diagrams.simulation.simulate` and :func:`diagrams.analysis.linearize` take.
Visualisation is added only when a ``meshcat`` is given.

Loops compose: every signal a loop logs (:func:`add_logger`) is also an output port of its
diagram, under the logger's name (``state``, ``torque``, ``voltage``, ``task_error``, …:
the names of each family are listed in ``docs/guide_compose.md``), so a built loop can be
added to a larger ``DiagramBuilder`` and its signals wired into other blocks. A loop made
with ``begin_loop(..., export_command=True)`` (or ``close_loop(..., export_command=True)``)
takes its command on an input port instead of a constant source inside it; where the
command is a trajectory, :func:`add_command_inputs` exports the trajectory's ports as inputs
and the family keeps the trajectory as ``Built.command_source`` for a larger diagram.
"""

from __future__ import annotations

import dataclasses as dc
from typing import Dict, Optional, Sequence

import numpy as np
from pydrake.geometry import MeshcatVisualizer, SceneGraph
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    ConstantVectorSource,
    LogVectorOutput,
    PassThrough,
    VectorLogSink,
)
from pydrake.systems.rendering import MultibodyPositionToGeometryPose

from diagrams.robots import (
    ControllerModel,
    LoadedRobot,
    ModelPerturbation,
    Robot,
    RobotDescription,
    add_robot,
    add_robot_plant,
    describe_robot,
    make_controller_model,
)
from systems.redundant_clik.constraints import add_obstacle
from systems.common.validation import as_finite_vector


@dc.dataclass(kw_only=True)
class Built:
    """A closed-loop diagram and handles to its parts.

    ``x0`` is the plant's initial state ``[q; v]``; :meth:`context` returns a fresh root
    context with it set. ``model`` is the controller's model of the arm (``None`` when
    the controller builds its own). Families subclass it with the typed fields their
    metrics and figures read (a target, a frame name, a design), so nothing outside a
    block reads the block's private attributes.

    Ports: ``diagram`` has one output port per logger, of the same name and value
    (:func:`add_logger`): ``state`` (the plant's ``[q; v]``) and ``torque`` (the
    controller's joint torques, or the motors' for the adaptive family, whose actuation
    is ``voltage``) for every loop made by :func:`finish_loop`/:func:`close_loop`, plus
    the family's own (``task_error`` for the kinematic loops, ``error`` for the adaptive
    one: the list per family is in ``docs/guide_compose.md``; :meth:`output_names`). A
    loop built with ``export_command=True`` (every family's ``build(scenario,
    export_command=True)``) takes its command on input ports (:meth:`input_names`), which
    must be fixed or connected before a simulation: ``desired_state`` (joint PD; the
    adaptive family's reference-model command ``[q_command; 0]``), ``desired_pose``
    (resolved acceleration), ``desired_pose`` and ``desired_twist`` (``!DifferentialIk``,
    one pair feeding every strategy, and ``!ConstrainedClik``), ``command``,
    ``command_rate`` and ``desired_position`` (the Trussarm's tracking; ``held_velocity``
    and ``position`` in its velocity study, ``command`` in its performance study). Where
    the command is constant, :meth:`context` fixes it at the value the loop's own source
    would have given (``commands[name]``); where it is a trajectory, ``commands`` has no
    entry, :meth:`context` raises ``ValueError`` naming the input, and the trajectory
    block is :attr:`command_source`, to wire to those inputs in a larger diagram.
    """

    diagram: object
    plant: object
    scene_graph: object
    robot: LoadedRobot
    controller: object
    model: Optional[ControllerModel]
    x0: np.ndarray
    #: other systems of the diagram and their initial states: plants (e.g. a reference-model
    #: robot, ``[q; v]``) or discrete blocks (delay lines, their discrete state)
    other_initial_states: list = dc.field(default_factory=list)
    #: where the arm came from, as checked (:class:`~diagrams.robots.RobotDescription`;
    #: an animation redraws it from the logged joints)
    source: Optional[Robot] = None
    #: extra geometry an animation draws: ``(name, shape, X_WO)`` (e.g. obstacles)
    scene_extras: list = dc.field(default_factory=list)
    #: the diagram's exported command inputs (``export_command=True``) and the value of the
    #: source each replaces (the scenario's command), by input port name; empty otherwise
    commands: dict = dc.field(default_factory=dict)
    #: with ``export_command=True``, where the loop's command is a *trajectory* (a
    #: time-varying source, e.g. the reference line of the kinematic families): that
    #: source, not added to ``diagram``, whose output ports of the same names as the
    #: exported inputs that are not in :attr:`commands` reproduce the run once wired to
    #: them in a larger diagram (:func:`add_command_inputs`); ``None`` otherwise
    command_source: object = None

    def output_names(self) -> list:
        """The names of ``diagram``'s output ports (its loggers' names), in port order."""
        return [self.diagram.get_output_port(i).get_name()
                for i in range(self.diagram.num_output_ports())]

    def input_names(self) -> list:
        """The names of ``diagram``'s input ports (its exported commands), in port order."""
        return [self.diagram.get_input_port(i).get_name()
                for i in range(self.diagram.num_input_ports())]

    def fix_commands(self, context) -> None:
        """Fix each exported command input of ``diagram`` in its root ``context`` at the
        value in :attr:`commands` (what the loop's own source gave).

        Raises ``ValueError`` naming the inputs that replace a trajectory
        (:attr:`command_source`): no fixed value reproduces a time-varying command; wire
        ``command_source`` to them in a larger diagram, or take
        ``context(fix_commands=False)`` and fix them yourself."""
        moving = [name for name in self.input_names() if name not in self.commands]
        if moving:
            source = ("" if self.command_source is None
                      else f" of {self.command_source.get_name()!r} (built.command_source)")
            raise ValueError(
                f"commands: the input port(s) {moving} replace the time-varying "
                f"trajectory{source}, which no fixed value reproduces; connect "
                "built.command_source's outputs of the same names to them in a larger "
                "diagram, or use context(fix_commands=False) and fix them yourself")
        for name, value in self.commands.items():
            self.diagram.GetInputPort(name).FixValue(context, np.asarray(value, float))

    def shown_positions(self, result):
        """``(t, q)`` of the arm as logged in ``result`` (what an animation replays): the
        plant's ``state`` logger."""
        state = result["state"]
        return state.t, state.data[:, :self.plant.num_positions()]

    def add_view(self, builder, q_port, meshcat):
        """Add to ``builder`` what draws this arm in ``meshcat`` at the positions on
        ``q_port`` (the layout of :meth:`shown_positions`): the arm's geometry and the
        diagram's extra geometry (obstacles), by default. An animation replays a run
        through it; a family whose arm is not a robot file overrides it."""
        return add_kinematic_view(builder, self.source, q_port, meshcat, self.scene_extras)

    def context(self, x0: Optional[Sequence[float]] = None, *, fix_commands: bool = True):
        """A fresh root context of ``diagram``: the plant at ``x0`` (default: :attr:`x0`),
        the other systems at their initial states and, unless ``fix_commands=False``, the
        exported command inputs fixed at :attr:`commands` (:meth:`fix_commands`)."""
        context = self.diagram.CreateDefaultContext()
        if fix_commands:
            self.fix_commands(context)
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


@dc.dataclass(kw_only=True)
class KinematicBuilt(Built):
    """A loop whose arm is a kinematic integrator (a block holding the joint state ``q``,
    started at ``x0``'s positions when it is built) instead of a simulated plant: ``plant``
    is the model used for kinematics and is not part of the diagram."""

    def context(self, x0: Optional[Sequence[float]] = None, *, fix_commands: bool = True):
        if x0 is not None:
            raise ValueError("x0: the integrator starts at the scenario's initial joints")
        context = self.diagram.CreateDefaultContext()
        if fix_commands:
            self.fix_commands(context)
        return context


def add_kinematic_view(builder, source: Robot, q_port, meshcat, obstacles=()):
    """Draw ``source`` at the joints of ``q_port`` in ``meshcat``, with ``obstacles``
    (``(name, shape, X_WO)`` triples): a plant used only for its geometry (not simulated),
    posed by ``MultibodyPositionToGeometryPose``. Returns the ``SceneGraph``."""
    scene_graph = builder.AddSystem(SceneGraph())
    shown = MultibodyPlant(0.0)
    shown.RegisterAsSourceForSceneGraph(scene_graph)
    add_robot(shown, source)
    for name, shape, X_WO in obstacles:
        add_obstacle(shown, scene_graph, name, shape, X_WO)
    shown.Finalize()
    to_pose = builder.AddSystem(MultibodyPositionToGeometryPose(shown))
    builder.Connect(q_port, to_pose.get_input_port())
    builder.Connect(to_pose.get_output_port(),
                    scene_graph.get_source_pose_port(shown.get_source_id()))
    add_meshcat_visualizer(builder, scene_graph, meshcat)
    return scene_graph


def add_logger(builder, port, name: str, period: float = 0.0, *, export: bool = True):
    """Log ``port`` into a ``VectorLogSink`` named ``name`` (period 0 = every step) and,
    unless ``export=False``, export ``port`` as an output port of the diagram ``builder``
    builds, also named ``name`` (its value at any time is the signal the logger samples),
    so the built loop can be wired into a larger diagram. An output port evaluates nothing
    until something reads it: exporting changes neither the state nor the run."""
    sink = LogVectorOutput(port, builder, publish_period=period)
    sink.set_name(name)
    if export:
        builder.ExportOutput(port, name)
    return sink


class SplitLogSink(VectorLogSink):
    """A ``VectorLogSink`` of one port that carries several signals side by side:
    ``signal_columns`` lists ``(signal name, column slice)``, and
    :func:`diagrams.simulation.simulate` returns each signal under its own name, as a
    logger of that signal alone records it. One logger instead of one per signal: each
    logger costs the simulation an event and a port evaluation per sample."""

    def __init__(self, size: int, publish_period: float, signal_columns):
        VectorLogSink.__init__(self, size, publish_period)
        self.signal_columns = [(str(name), part) for name, part in signal_columns]


def add_split_logger(builder, port, signal_columns, name: str, period: float = 0.0):
    """Log ``port`` into one :class:`SplitLogSink` named ``name`` (period 0 = every step)
    whose signals are ``signal_columns`` (``(signal name, column slice)`` pairs of the
    port's vector); nothing is exported (export the signals' own ports where the diagram
    should offer them)."""
    sink = builder.AddSystem(SplitLogSink(port.size(), period, signal_columns))
    sink.set_name(name)
    builder.Connect(port, sink.get_input_port())
    return sink


def add_constant(builder, value, name: str):
    """A ``ConstantVectorSource`` named ``name``."""
    source = builder.AddSystem(ConstantVectorSource(np.asarray(value, float)))
    source.set_name(name)
    return source


def add_command_inputs(builder, source, names: Sequence[str], export: bool) -> dict:
    """The ports carrying a family's time-varying command: ``{name: output port}`` for
    the output ports ``names`` of the trajectory block ``source``.

    ``export=False``: ``source`` is added to ``builder`` and its own ports are returned.
    ``export=True``: ``source`` is left out; each name becomes an input port of the diagram
    ``builder`` builds, through a ``PassThrough`` (named ``<name>_input``) whose output is
    returned, so every block (and logger) the source fed reads the input instead, and one
    input can feed several blocks. The family keeps ``source`` as
    :attr:`Built.command_source`: wired to those inputs in a larger diagram it reproduces
    the run exactly (a pass-through changes no value)."""
    if not export:
        if source not in builder.GetSystems():
            builder.AddSystem(source)
        return {name: source.GetOutputPort(name) for name in names}
    ports = {}
    for name in names:
        passthrough = builder.AddSystem(PassThrough(source.GetOutputPort(name).size()))
        passthrough.set_name(f"{name}_input")
        builder.ExportInput(passthrough.get_input_port(), name)
        ports[name] = passthrough.get_output_port()
    return ports


def add_meshcat_visualizer(builder, scene_graph, meshcat):
    """Draw the scene in ``meshcat`` (only called when a Meshcat is given)."""
    return MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat)


def check_state(name: str, value, plant) -> np.ndarray:
    """A plant state ``[q; v]`` of the right size, finite."""
    return as_finite_vector(name, value, plant.num_positions() + plant.num_velocities())


@dc.dataclass
class LoopStart:
    """The first half of a closed loop: a builder holding the plant, and the controller's
    model. A family makes one with :func:`begin_loop`, reads joint counts and named
    configurations from ``plant``/``robot`` to size its targets, then hands it to its
    ``build_*_loop``. ``source`` is the robot's checked description
    (:class:`~diagrams.robots.RobotDescription`), which every further plant of the loop
    is made from, so the robot's file is read and checked once per loop. With ``export_command``,
    :func:`close_loop` exports the controller's command input as an input port of the
    diagram instead of connecting the family's command source to it."""

    builder: object
    plant: object
    scene_graph: object
    robot: LoadedRobot
    model: Optional[ControllerModel]
    source: Optional[RobotDescription] = None
    export_command: bool = False


def begin_loop(robot: Robot, perturbation: Optional[ModelPerturbation] = None,
               gravity=(0.0, 0.0, -9.81), end_effector: str = "",
               with_model: bool = True, export_command: bool = False,
               plant_time_step: float = 0.0, plant_approximation: str = "tamsi") -> LoopStart:
    """A ``DiagramBuilder`` with the simulated plant, and the controller's model plant
    (``None`` with ``with_model=False``, for builders that make their own models).

    ``plant_time_step``: 0 (the default) for a continuous simulated plant, else the step
    (s) of a discrete one solved by ``plant_approximation``
    (:func:`diagrams.robots.add_robot_plant`; a scenario's ``simulation.plant_time_step``
    and ``simulation.plant_approximation``). The controller's model is continuous either
    way (it is only evaluated, never stepped).

    ``export_command=True``: the loop :func:`close_loop` builds from it takes its command
    on an input port (named as the controller's command input, e.g. ``desired_state``)
    instead of the family's constant source; e.g. ``build_joint_pd_loop(..., start=
    begin_loop(robot, export_command=True))``."""
    robot = describe_robot(robot)  # read and checked once, for every plant below
    builder = DiagramBuilder()
    plant, scene_graph, loaded = add_robot_plant(builder, robot, gravity, plant_time_step,
                                                 plant_approximation)
    model = (make_controller_model(robot, perturbation, end_effector=end_effector,
                                   gravity=gravity) if with_model else None)
    return LoopStart(builder, plant, scene_graph, loaded, model, robot,
                     export_command=bool(export_command))


def finish_loop(start: LoopStart, controller, x0, *, loggers: Dict[str, object],
                log_period: float = 0.0, meshcat=None, name: str = "loop",
                built_type=Built, other_initial_states=(), commands=None,
                **fields) -> Built:
    """Log the plant state and ``loggers`` (``{name: output port}``), add the visualiser,
    build the diagram and return ``built_type(...)`` with ``fields``.

    ``x0`` is the plant's initial state ``[q; v]`` (checked for size and finiteness).
    Each logged signal is also an output port of the diagram, of the logger's name:
    ``state`` and each key of ``loggers`` (:func:`add_logger`). ``commands``: the input
    ports the family exported on ``start.builder`` (``builder.ExportInput``) and the value
    each takes in :meth:`Built.context` (``{name: value}``); each must be an input port
    of the built diagram.
    """
    builder, plant = start.builder, start.plant
    add_logger(builder, plant.get_state_output_port(), "state", log_period)
    for logger_name, port in loggers.items():
        add_logger(builder, port, logger_name, log_period)
    if meshcat is not None:
        add_meshcat_visualizer(builder, start.scene_graph, meshcat)
    diagram = builder.Build()
    diagram.set_name(name)
    commands = dict(commands or {})
    for port_name in commands:
        if not diagram.HasInputPort(port_name):
            inputs = [diagram.get_input_port(i).get_name()
                      for i in range(diagram.num_input_ports())]
            raise ValueError(f"commands: {port_name!r} is not an input port of the loop "
                             f"(its inputs: {inputs})")
    return built_type(diagram=diagram, plant=plant, scene_graph=start.scene_graph,
                      robot=start.robot, controller=controller, model=start.model,
                      x0=check_state("initial", x0, plant), source=start.source,
                      other_initial_states=list(other_initial_states), commands=commands,
                      **fields)


def close_loop(start: LoopStart, controller, desired, desired_port: str, q0, v0=None, *,
               loggers=(), log_period: float = 0.0, meshcat=None, name: str = "loop",
               built_type=Built, export_command: Optional[bool] = None, **fields) -> Built:
    """Wire ``plant → controller → plant`` with a ``desired`` source, then
    :func:`finish_loop`.

    The controller must have an ``estimated_state`` input, an input ``desired_port`` fed
    by ``desired`` and a ``generalized_force`` output. Loggers, each also an output port
    of the same name: ``state`` (plant ``[q; v]``), ``torque`` and each controller output
    named in ``loggers``.

    ``export_command`` (default: ``start.export_command``): instead of connecting
    ``desired``, remove it from the builder and export the controller's ``desired_port``
    as the diagram's input port ``desired_port``; the value ``desired`` had (a
    ``ConstantVectorSource``'s) is kept in ``Built.commands[desired_port]``, which
    :meth:`Built.context` fixes on that input.
    """
    builder, plant = start.builder, start.plant
    controller.set_name("controller")
    builder.Connect(plant.get_state_output_port(), controller.GetInputPort("estimated_state"))
    export = start.export_command if export_command is None else bool(export_command)
    commands = {}
    if export:
        if not isinstance(desired, ConstantVectorSource):
            raise ValueError(f"export_command: the command source {desired.get_name()!r} is a "
                             f"{type(desired).__name__}, not a constant; connect the "
                             "controller's input yourself and pass the loop to finish_loop")
        source_context = desired.CreateDefaultContext()  # kept alive while it is read
        commands[desired_port] = np.array(
            desired.get_source_value(source_context).get_value(), dtype=float, copy=True)
        builder.RemoveSystem(desired)
        builder.ExportInput(controller.GetInputPort(desired_port), desired_port)
    else:
        builder.Connect(desired.get_output_port(), controller.GetInputPort(desired_port))
    builder.Connect(controller.GetOutputPort("generalized_force"),
                    plant.get_applied_generalized_force_input_port())
    ports = {"torque": controller.GetOutputPort("generalized_force")}
    ports.update({port: controller.GetOutputPort(port) for port in loggers})
    v0 = np.zeros(plant.num_velocities()) if v0 is None else np.asarray(v0, float)
    x0 = np.concatenate([np.asarray(q0, float).reshape(-1), v0.reshape(-1)])
    return finish_loop(start, controller, x0, loggers=ports, log_period=log_period,
                       meshcat=meshcat, name=name, built_type=built_type, commands=commands,
                       **fields)
