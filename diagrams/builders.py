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

    def context(self, x0: Optional[Sequence[float]] = None):
        context = self.diagram.CreateDefaultContext()
        plant_context = self.plant.GetMyMutableContextFromRoot(context)
        self.plant.SetPositionsAndVelocities(
            plant_context, self.x0 if x0 is None else np.asarray(x0, float)
        )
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
               gravity=(0.0, 0.0, -9.81), end_effector: str = "") -> LoopStart:
    """A ``DiagramBuilder`` with the simulated plant, and the controller's model plant."""
    builder = DiagramBuilder()
    plant, scene_graph, loaded = add_robot_plant(builder, robot, gravity)
    model = make_controller_model(robot, perturbation, end_effector=end_effector,
                                  gravity=gravity)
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
