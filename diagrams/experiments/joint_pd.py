"""Joint PD with gravity compensation on any arm: the foundation's reference experiment.

Config ``!JointPd``; loop :func:`build_joint_pd_loop`. Metrics: ``final_joint_error_deg``
(largest joint error at the end), ``settling_time_s`` (to within 0.1°),
``final_position_error_m`` (end-effector distance to the target pose's position, when the
robot has an end-effector frame) and the generic joint metrics. Task (:func:`task`): every
joint ends within 0.1° of its target; envelope (:func:`envelope`): no joint error beyond a
turn.
"""


import dataclasses as dc
from typing import List, Optional, Sequence

import numpy as np

from diagrams import metrics as m
from diagrams import plots
from diagrams.builders import Built, LoopStart, add_constant, begin_loop, check_state, close_loop
from diagrams.errors import fields_of
from diagrams.experiments.common import (
    SourceDocument,
    beyond_a_turn,
    check_model,
    end_effector_name,
    end_effector_position,
    initial_state,
    joint_metrics,
    joint_target,
    verdict,
)
from diagrams.robots import ModelPerturbation, Robot
from systems.joint_pd.blocks import PdGravityController, PdGravityParams

SOURCE = SourceDocument(
    "foundation", "Foundation: joint-space PD with gravity compensation",
    "Reference experiment of the toolkit (PD plus gravity compensation, e.g. Spong, "
    "Hutchinson & Vidyasagar, Robot Modeling and Control, 2006, ch. 8).")


@dc.dataclass(frozen=True)
class JointPd(PdGravityParams):
    """Joint-space PD with gravity compensation (``!JointPd``): the block's parameter
    record (:class:`~systems.joint_pd.blocks.PdGravityParams`: ``K_P``, ``K_D``, one value
    or one per joint, N·m/rad and N·m·s/rad; ``period``, s, 0 = continuous;
    ``gravity_compensation``), checked on construction, and ``model``: how the
    controller's model differs from the plant.
    """

    model: ModelPerturbation = dc.field(default_factory=ModelPerturbation)

    def __post_init__(self):
        super().__post_init__()
        check_model(self.model)

    def validate(self) -> None:
        """Nothing more: the record checked its fields when it was made."""


#: ``build`` simulates a discrete plant for ``simulation.plant_time_step`` > 0.
DISCRETE_PLANT = True
CONFIG = JointPd


@dc.dataclass(kw_only=True)
class JointPdBuilt(Built):
    """The joint-PD loop; ``q_desired`` is the commanded joint vector (rad)."""

    q_desired: np.ndarray


def build_joint_pd_loop(
    robot: Robot,
    params: PdGravityParams,
    q_desired: Sequence[float],
    q0: Sequence[float],
    v0: Optional[Sequence[float]] = None,
    *,
    perturbation: Optional[ModelPerturbation] = None,
    gravity=(0.0, 0.0, -9.81),
    log_period: float = 0.0,
    meshcat=None,
    start: Optional[LoopStart] = None,
) -> JointPdBuilt:
    """Plant + joint PD with gravity compensation (:class:`PdGravityController` with
    ``params``, passed as is: a scenario's :class:`JointPd` is one).

    Loggers: ``state`` (plant ``[q; v]``), ``torque`` (controller output).
    """
    start = start or begin_loop(robot, perturbation, gravity)
    plant, model = start.plant, start.model
    controller = start.builder.AddSystem(PdGravityController(model.plant, model.context, params))
    q_desired = np.asarray(q_desired, float)
    x_desired = check_state("command.q", np.concatenate([q_desired,
                                                         np.zeros(plant.num_velocities())]),
                            plant)
    desired = add_constant(start.builder, x_desired, "desired_state")
    return close_loop(start, controller, desired, "desired_state", q0, v0,
                      log_period=log_period, meshcat=meshcat, name="joint_pd_loop",
                      built_type=JointPdBuilt, q_desired=q_desired)


def build(scenario, meshcat=None, *, export_command: bool = False) -> JointPdBuilt:
    """The PD loop of the scenario; ``export_command=True``: the command ``[q_d; 0]`` is
    the loop's input port ``desired_state`` (:func:`diagrams.builders.close_loop`)."""
    c = scenario.controller
    source = scenario.robot.source()
    start = begin_loop(source, c.model, scenario.robot.gravity, export_command=export_command,
                       plant_time_step=scenario.simulation.plant_time_step,
                       plant_approximation=scenario.simulation.plant_approximation)
    plant, robot = start.plant, start.robot
    x0 = initial_state(scenario, plant, robot)
    q_d = joint_target(scenario, plant, robot)
    nq = plant.num_positions()
    if scenario.robot.end_effector or robot.end_effector:
        end_effector_name(scenario, robot)  # an unknown frame is an error even if unused
    with fields_of("controller"):
        return build_joint_pd_loop(
            source, c, q_d, x0[:nq], x0[nq:], perturbation=c.model,
            gravity=scenario.robot.gravity, log_period=scenario.simulation.log_period,
            meshcat=meshcat, start=start,
        )


def _ee_frame(scenario, built) -> str:
    return scenario.robot.end_effector or built.robot.end_effector


def metrics(scenario, built: JointPdBuilt, result) -> dict:
    nq = built.plant.num_positions()
    t, q, _ = m.split_state(result["state"], nq)
    error = q - built.q_desired
    out = {
        "final_joint_error_deg": float(np.rad2deg(np.max(np.abs(error[-1])))),
        "settling_time_s": m.settling_time(t, error, np.deg2rad(0.1)),
    }
    out.update(joint_metrics(result, nq))
    frame = _ee_frame(scenario, built)
    if frame:
        p_d = end_effector_position(built.plant, frame, built.q_desired)
        p = end_effector_position(built.plant, frame, q[-1])
        out["final_position_error_m"] = float(np.linalg.norm(p - p_d))
    return out


#: The task of a PD step: the arm settles on the commanded joints, every joint within
#: this (deg) of its target at the end of the run: the band of ``settling_time_s``. With
#: gravity compensation and a matching model the steady state of PD is exact (the shipped
#: PUMA and UR5 runs end 0.001° and 0.008° off); 0.1° moves the PUMA's wrist centre by
#: about 1.5 mm (0.864 m arm), a tenth of a percent of its reach.
SETTLED_DEG = 0.1


def envelope(scenario, built: JointPdBuilt, result, metrics) -> Optional[str]:
    """A joint more than a turn from its target at any logged sample (unstable loop)."""
    nq = built.plant.num_positions()
    _, q, _ = m.split_state(result["state"], nq)
    return beyond_a_turn(np.rad2deg(q - built.q_desired), "joint error")


def task(scenario, built: JointPdBuilt, result, metrics) -> str:
    """Achieved when every joint ends within :data:`SETTLED_DEG` of its target."""
    error = metrics["final_joint_error_deg"]
    return verdict([] if error <= SETTLED_DEG else
                   [f"final joint error {error:.3g} deg > {SETTLED_DEG:g} deg (the settling "
                    "band)"])


#: Units of the metrics whose name carries none (:func:`diagrams.experiments.metric_unit`):
#: the generic joint metrics (:func:`diagrams.experiments.common.joint_metrics`) of an arm
#: whose joints are revolute (the shipped PUMA 560 and UR5); a prismatic joint's speed is
#: in m/s and its force in N.
METRIC_UNITS = {
    "max_joint_speed": "rad/s (m/s for a prismatic joint)",
    "residual_joint_speed": "rad/s (m/s for a prismatic joint)",
    "residual_joint_speed_max": "rad/s (m/s for a prismatic joint)",
    "max_torque": "N·m (N for a prismatic joint)",
}

#: The captions of :func:`figures`.
FIGURE_CAPTIONS = {
    "joints": ("Joint angles against time under joint PD with gravity compensation; each "
               "dashed line, in its joint's colour, is that joint's commanded angle."),
    "torques": ("Joint torques the PD-plus-gravity controller applies against time (N for "
                "a prismatic joint)."),
}


def _force_unit(plant) -> str:
    """``N·m``, or ``N·m or N`` when the arm has a prismatic joint."""
    kinds = {plant.get_joint(i).type_name() for i in plant.GetJointIndices()}
    return r"N$\cdot$m or N" if "prismatic" in kinds else r"N$\cdot$m"


def figures(scenario, built: JointPdBuilt, result) -> dict:
    nq = built.plant.num_positions()
    t, q, _ = m.split_state(result["state"], nq)
    joints = plots.joint_traces(t, q, "joint angle $q_i$ (deg)",
                                f"{scenario.name}: joint angles (dashed: targets)",
                                scale=180 / np.pi, target=built.q_desired)
    torques = plots.joint_traces(result["torque"].t, result["torque"].data,
                                 rf"joint torque $\tau_i$ ({_force_unit(built.plant)})",
                                 f"{scenario.name}: joint torques",
                                 labels=[rf"$\tau_{j + 1}$" for j in range(nq)])
    for fig in (joints, torques):
        plots.legend_beside(fig, fig.axes[0])
    return {"joints": joints, "torques": torques}
