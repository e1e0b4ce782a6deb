"""Builders: the generic half of every closed loop (plant, loggers, visualiser, ``Built``).

A family's loop builder (``build_*_loop`` in its module under :mod:`diagrams.experiments`)
starts with :func:`begin_loop` (a ``DiagramBuilder`` holding the simulated plant and the
controller's model), adds its blocks, and ends with :func:`close_loop` (a controller that
drives the plant directly) or :func:`finish_loop` (any other wiring, e.g. motors between
controller and plant). Both return a :class:`Built` (or a family's subclass of it, with
typed fields for what its metrics and figures need) whose ``diagram`` is what
:func:`diagrams.simulation.simulate` and :func:`diagrams.analysis.linearize` take.
Visualisation is added only when a ``meshcat`` is given.
"""

from __future__ import annotations

import dataclasses as dc
from typing import Dict, Optional, Sequence

import numpy as np
from pydrake.geometry import MeshcatVisualizer, SceneGraph
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput
from pydrake.systems.rendering import MultibodyPositionToGeometryPose

from diagrams.robots import (
    ControllerModel,
    LoadedRobot,
    ModelPerturbation,
    RobotSource,
    add_robot,
    add_robot_plant,
    make_controller_model,
)
from systems.constraints import add_obstacle
from systems.validation import as_finite_vector


@dc.dataclass(kw_only=True)
class Built:
    """A closed-loop diagram and handles to its parts.

    ``x0`` is the plant's initial state ``[q; v]``; :meth:`context` returns a fresh root
    context with it set. ``model`` is the controller's model of the arm (``None`` when
    the controller builds its own). Families subclass it with the typed fields their
    metrics and figures read (a target, a frame name, a design), so nothing outside a
    block reads the block's private attributes.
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
    #: where the arm came from (an animation redraws it from the logged joints)
    source: Optional[RobotSource] = None
    #: extra geometry an animation draws: ``(name, shape, X_WO)`` (e.g. obstacles)
    scene_extras: list = dc.field(default_factory=list)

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


@dc.dataclass(kw_only=True)
class KinematicBuilt(Built):
    """A loop whose arm is a kinematic integrator (a block holding the joint state ``q``,
    started at ``x0``'s positions when it is built) instead of a simulated plant: ``plant``
    is the model used for kinematics and is not part of the diagram."""

    def context(self, x0: Optional[Sequence[float]] = None):
        if x0 is not None:
            raise ValueError("x0: the integrator starts at the scenario's initial joints")
        return self.diagram.CreateDefaultContext()


def add_kinematic_view(builder, source: RobotSource, q_port, meshcat, obstacles=()):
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


def add_logger(builder, port, name: str, period: float = 0.0):
    """Log ``port`` into a ``VectorLogSink`` named ``name`` (period 0 = every step)."""
    sink = LogVectorOutput(port, builder, publish_period=period)
    sink.set_name(name)
    return sink


def add_constant(builder, value, name: str):
    """A ``ConstantVectorSource`` named ``name``."""
    source = builder.AddSystem(ConstantVectorSource(np.asarray(value, float)))
    source.set_name(name)
    return source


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
    ``build_*_loop``, so the robot file is parsed once per plant."""

    builder: object
    plant: object
    scene_graph: object
    robot: LoadedRobot
    model: Optional[ControllerModel]
    source: Optional[RobotSource] = None


def begin_loop(robot: RobotSource, perturbation: Optional[ModelPerturbation] = None,
               gravity=(0.0, 0.0, -9.81), end_effector: str = "",
               with_model: bool = True) -> LoopStart:
    """A ``DiagramBuilder`` with the simulated plant, and the controller's model plant
    (``None`` with ``with_model=False``, for builders that make their own models)."""
    builder = DiagramBuilder()
    plant, scene_graph, loaded = add_robot_plant(builder, robot, gravity)
    model = (make_controller_model(robot, perturbation, end_effector=end_effector,
                                   gravity=gravity) if with_model else None)
    return LoopStart(builder, plant, scene_graph, loaded, model, robot)


def finish_loop(start: LoopStart, controller, x0, *, loggers: Dict[str, object],
                log_period: float = 0.0, meshcat=None, name: str = "loop",
                built_type=Built, other_initial_states=(), **fields) -> Built:
    """Log the plant state and ``loggers`` (``{name: output port}``), add the visualiser,
    build the diagram and return ``built_type(...)`` with ``fields``.

    ``x0`` is the plant's initial state ``[q; v]`` (checked for size and finiteness).
    """
    builder, plant = start.builder, start.plant
    add_logger(builder, plant.get_state_output_port(), "state", log_period)
    for logger_name, port in loggers.items():
        add_logger(builder, port, logger_name, log_period)
    if meshcat is not None:
        add_meshcat_visualizer(builder, start.scene_graph, meshcat)
    diagram = builder.Build()
    diagram.set_name(name)
    return built_type(diagram=diagram, plant=plant, scene_graph=start.scene_graph,
                      robot=start.robot, controller=controller, model=start.model,
                      x0=check_state("initial", x0, plant), source=start.source,
                      other_initial_states=list(other_initial_states), **fields)


def close_loop(start: LoopStart, controller, desired, desired_port: str, q0, v0=None, *,
               loggers=(), log_period: float = 0.0, meshcat=None, name: str = "loop",
               built_type=Built, **fields) -> Built:
    """Wire ``plant → controller → plant`` with a ``desired`` source, then
    :func:`finish_loop`.

    The controller must have an ``estimated_state`` input, an input ``desired_port`` fed
    by ``desired`` and a ``generalized_force`` output. Loggers: ``state`` (plant
    ``[q; v]``), ``torque`` and each controller output named in ``loggers``.
    """
    builder, plant = start.builder, start.plant
    controller.set_name("controller")
    builder.Connect(plant.get_state_output_port(), controller.GetInputPort("estimated_state"))
    builder.Connect(desired.get_output_port(), controller.GetInputPort(desired_port))
    builder.Connect(controller.GetOutputPort("generalized_force"),
                    plant.get_applied_generalized_force_input_port())
    ports = {"torque": controller.GetOutputPort("generalized_force")}
    ports.update({port: controller.GetOutputPort(port) for port in loggers})
    v0 = np.zeros(plant.num_velocities()) if v0 is None else np.asarray(v0, float)
    x0 = np.concatenate([np.asarray(q0, float).reshape(-1), v0.reshape(-1)])
    return finish_loop(start, controller, x0, loggers=ports, log_period=log_period,
                       meshcat=meshcat, name=name, built_type=built_type, **fields)
