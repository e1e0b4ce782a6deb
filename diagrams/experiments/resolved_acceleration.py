"""Resolved-acceleration control through singularities (Wu & Lin 1996): RAC, DARAC, DRRAC.

A scenario gives the robot and its end-effector frame, a ``!ResolvedAcceleration``
controller, the initial joints and a task-space step command (``command.position`` in m
and, for tasks with angular rows, ``command.rpy`` in degrees (empty = identity);
without either the desired rotation is the identity).

Metrics
    ``final_position_error_m`` (end-effector to target, from the plant's own forward
    kinematics at the final state), ``end_position_error_m`` (its largest value over the
    final second, :data:`END_STATE_WINDOW_S`: what the end-state claims use),
    ``final_orientation_error_rad`` (tasks with angular
    rows), ``final_boundary_error_m`` when the target is unreachable by a boundary the robot
    catalogue knows for the end-effector frame (:class:`diagrams.robots.ReachBoundary`:
    the PUMA 560 wrist centre inside the singular cylinder ``x² + y² < 0.1501²``, the
    planar two-link tip beyond its reach of 1.0 m; the nearest reachable point is the
    target moved radially onto the cylinder at the same height; ``end_boundary_error_m``,
    the largest distance to it over the final second), ``boundary_touches`` (local minima of
    ``σ_min`` below ``damping.threshold``, the spec's count:
    :func:`diagrams.metrics.boundary_touches`), ``boundary_episodes`` (separate intervals
    with ``σ_min`` below the threshold, no merging), ``min_sigma_min``, ``final_sigma_min``, the generic joint metrics
    (``max_joint_speed``, ``residual_joint_speed`` and ``residual_joint_speed_max``: mean
    and largest ‖q̇‖ over the last 0.5 s, ``max_torque``)
    and, for six-joint arms with an angular task whose wrist has the counter-rotation
    singularity (axes 4 and 6 on one line at some ``q5``: the PUMA 560, the T3-776, not the
    UR5; :func:`counter_rotating_wrist`), ``q4_q6_counter_rotation``: the mean over the
    last second of ``(q̇4 − q̇6)/2`` (rad/s), i.e. the rate at which joints 4 and 6 spin in
    opposite directions.

Task (:func:`task`): the end effector within 1 cm of its goal (the target, or the nearest
reachable point of an unreachable one) over the final second, and within 0.01 rad of the
target orientation. No envelope of its own: the end effector's error is bounded by the
arm's reach, and a diverging run hits the state bound.
"""


import dataclasses as dc
from typing import Optional, Sequence

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.tree import RevoluteJoint

from diagrams import metrics as m
from diagrams import plots
from diagrams.builders import Built, LoopStart, add_constant, begin_loop, close_loop
from diagrams.errors import ScenarioError, fields_of
from diagrams.experiments.common import (
    SourceDocument,
    check_model,
    end_effector_name,
    initial_state,
    joint_metrics,
    verdict,
)
from diagrams.claims import Claim, Condition, Falsifier, Quantity, document, physical
from diagrams.robots import ModelPerturbation, Robot
from systems.common.kinematics import task_rows
from systems.resolved_acceleration.blocks import (
    ResolvedAccelerationController,
    ResolvedAccelerationParams,
    pose_vector,
)

SOURCE = SourceDocument(
    "resolved_acceleration", "Wu & Lin 1996, damped-rate resolved-acceleration control",
    "C.-H. Wu and C.-H. Lin, \u201cDamped-rate resolved-acceleration control for "
    "manipulators\u201d, Proc. 13th IFAC World Congress, San Francisco, 1996.")

#: The paper's boundary touches in example 1 (Wu & Lin 1996, Fig. 3; read from the plots).
PAPER_TOUCHES_EX1 = {"darac": 3, "drrac": 1}
#: Window (s) of the q4/q6 counter-rotation mean.
COUNTER_ROTATION_WINDOW_S = 1.0
#: How close the axes of joints 4 and 6 must come to one line for
#: :func:`counter_rotating_wrist` (angle between them, rad; distance of joint 6's axis
#: point from joint 4's axis, m). Guesses, to be raised for a file with coarsely rounded
#: numbers: a published file's rounded angles (``1.5708`` for π/2 is 3.7e-6 rad off)
#: pass, the UR5's 94.65 mm offset between its wrist axes (example-robot-data's
#: ``ur5_robot.urdf``, ``wrist_3_joint``) does not.
WRIST_COLLINEAR_RAD = 1e-4
WRIST_COLLINEAR_M = 1e-4
#: Window (s) at the end of a run over which end-state claims are evaluated
#: (``end_position_error_m``, ``end_boundary_error_m``: the largest values there).
END_STATE_WINDOW_S = 1.0


@dc.dataclass(frozen=True)
class ResolvedAcceleration(ResolvedAccelerationParams):
    """Resolved-acceleration control, Wu & Lin 1996 (``!ResolvedAcceleration``): the
    block's parameter record
    (:class:`~systems.resolved_acceleration.params.ResolvedAccelerationParams`: ``method``
    ``rac``/``darac``/``drrac``; ``task`` rows; ``orientation_error`` and
    ``orientation_scale``; the scalar task gains ``K_P``, ``K_D``, paper 64 and 16;
    ``period``, paper 3 ms, 0 = continuous, RAC and DARAC only; ``damping``
    ``wu_lin_eq26`` with ``rho_max``, ``sigma_0`` or ``constant`` with ``rho``;
    ``held_joints`` with ``hold_K_P``, ``hold_K_D``), checked on construction, and
    ``model``: how the controller's model differs from the plant.

    The paper's position-only examples (1 and 2) hold the PUMA's wrist, ``held_joints:
    [3, 4, 5]``: the spec allows the 3×3 wrist-centre Jacobian of joints 1–3 or the 3×6
    one with the wrist held, which for the wrist centre are the same solve. Empty (the
    default) leaves every joint to the task: with a position task the wrist is then free
    and, under DARAC, drifts (the ``free_wrist`` variants).
    """

    model: ModelPerturbation = dc.field(default_factory=ModelPerturbation)

    def __post_init__(self):
        super().__post_init__()
        check_model(self.model)

    def validate(self) -> None:
        """Nothing more: the record checked its fields when it was made."""


#: ``build`` simulates a discrete plant for ``simulation.plant_time_step`` > 0.
DISCRETE_PLANT = True
CONFIG = ResolvedAcceleration


@dc.dataclass(kw_only=True)
class ResolvedAccelerationBuilt(Built):
    """The resolved-acceleration loop: the controlled frame, the target pose, the
    damping schedule (its ``threshold`` defines a boundary touch) and the task rows."""

    end_effector: str
    X_WD: RigidTransform
    damping: object
    task: object


def build_resolved_acceleration_loop(
    robot: Robot,
    params: ResolvedAccelerationParams,
    end_effector: str,
    X_WD,
    q0: Sequence[float],
    v0: Optional[Sequence[float]] = None,
    *,
    perturbation: Optional[ModelPerturbation] = None,
    gravity=(0.0, 0.0, -9.81),
    log_period: float = 0.0,
    meshcat=None,
    start: Optional[LoopStart] = None,
) -> ResolvedAccelerationBuilt:
    """Plant + resolved-acceleration control (RAC/DARAC/DRRAC) to a constant pose ``X_WD``.

    The controller is :class:`systems.resolved_acceleration.blocks.ResolvedAccelerationController`
    on its own model plant, with ``params`` passed as is (a scenario's
    :class:`ResolvedAcceleration` is one); the desired pose is a constant
    ``desired_pose`` source (the 12-vector of :func:`systems.common.kinematics.pose_vector`).
    Loggers: ``state`` (plant ``[q; v]``), ``torque``, ``qdd_star``, ``sigma_min``, ``rho``
    and ``p_WE`` (controller outputs; sampled and held when ``params.period > 0``).
    The record's ``held_joints`` are held at their angles in ``q0``.
    """
    start = start or begin_loop(robot, perturbation, gravity, end_effector)
    model = start.model
    q0 = np.asarray(q0, float)
    held = list(params.held_joints)
    # the held joints' start angles (an index out of range is the block's error to raise)
    hold = q0[held] if held and all(0 <= j < q0.size for j in held) else None
    controller = start.builder.AddSystem(
        ResolvedAccelerationController(model.plant, model.context, end_effector, params,
                                       hold_positions=hold))
    desired = add_constant(start.builder, pose_vector(X_WD), "desired_pose")
    return close_loop(start, controller, desired, "desired_pose", q0, v0,
                      loggers=("qdd_star", "sigma_min", "rho", "p_WE"), log_period=log_period,
                      meshcat=meshcat, name="resolved_acceleration_loop",
                      built_type=ResolvedAccelerationBuilt, end_effector=end_effector,
                      X_WD=X_WD, damping=controller.damping, task=params.task)


def target_pose(scenario) -> RigidTransform:
    cmd = scenario.command
    if not cmd.position:
        raise ScenarioError("command.position", "this controller needs a task-space target (m)")
    if cmd.q or cmd.configuration:
        raise ScenarioError("command", "a resolved-acceleration scenario takes 'position' "
                                       "(and 'rpy'), not a joint target")
    R = RotationMatrix(RollPitchYaw(np.deg2rad(cmd.rpy))) if cmd.rpy else RotationMatrix()
    return RigidTransform(R, np.asarray(cmd.position, float))


def build(scenario, meshcat=None, *,
          export_command: bool = False) -> ResolvedAccelerationBuilt:
    """The loop of the scenario; ``export_command=True``: the target pose is the loop's
    input port ``desired_pose`` (the 12-vector of ``pose_vector``)."""
    c = scenario.controller
    source = scenario.robot.source()
    start = begin_loop(source, c.model, scenario.robot.gravity,
                       scenario.robot.end_effector, export_command=export_command,
                       plant_time_step=scenario.simulation.plant_time_step,
                       plant_approximation=scenario.simulation.plant_approximation)
    plant, robot = start.plant, start.robot
    x0 = initial_state(scenario, plant, robot)
    nq = plant.num_positions()
    ee = end_effector_name(scenario, robot)
    X_WD = target_pose(scenario)
    with fields_of("controller"):
        return build_resolved_acceleration_loop(
            source, c, ee, X_WD, x0[:nq], x0[nq:], perturbation=c.model,
            gravity=scenario.robot.gravity, log_period=scenario.simulation.log_period,
            meshcat=meshcat, start=start,
        )


def nearest_reachable(built: ResolvedAccelerationBuilt):
    """The reachable point nearest the target by the robot catalogue's boundary of the
    end-effector frame (:class:`diagrams.robots.ReachBoundary`), else ``None``."""
    boundary = _boundary(built)
    return None if boundary is None else boundary.nearest_reachable(built.X_WD.translation())


def _boundary(built: ResolvedAccelerationBuilt):
    info = built.robot.info
    if info is None:
        return None
    position_task = not any(r < 3 for r in task_rows(built.task))
    return info.boundary_for(built.end_effector, position_task)


def _final_pose(built, q):
    plant = built.plant
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    return plant.GetFrameByName(built.end_effector).CalcPoseInWorld(ctx)


def _positions(built, qs) -> np.ndarray:
    """End-effector positions (plant kinematics) at the joint vectors ``qs``."""
    plant = built.plant
    ctx = plant.CreateDefaultContext()
    frame = plant.GetFrameByName(built.end_effector)
    out = np.empty((len(qs), 3))
    for k, q in enumerate(qs):
        plant.SetPositions(ctx, q)
        out[k] = frame.CalcPoseInWorld(ctx).translation()
    return out


def counter_rotating_wrist(plant) -> Optional[float]:
    """The angle of joint 5 (rad, within its limits) at which the axes of joints 4 and 6
    of the finalized ``plant`` (its 4th to 6th velocities, all revolute) lie on one line
    and point the same way, or ``None`` when there is none (another joint type, fewer
    than six joints, or a wrist whose axes never meet in one line: the UR5's).

    There, and only there, the wrist has the singularity ``q4_q6_counter_rotation``
    measures (Wu & Lin 1996, ex. 3: the PUMA 560 at ``q5 = 0``): a rotation about the
    common axis is made by ``q̇4 + q̇6`` alone, so ``q̇4 = −q̇6`` moves nothing (the
    null motion the damped rate stops and the undamped one lets run). On a wrist whose
    axes 4 and 6 only become parallel (the UR5's, offset by 94.65 mm) the null motion
    involves other joints and ``(q̇4 − q̇6)/2`` means nothing in particular. A geometric
    test of the model rather than a catalogue flag, so that a user's file is judged too.

    Only ``q5`` changes the relation of the two axes (joints 1–4 move both rigidly,
    joint 6 turns about its own axis): with ``a4``, ``a5``, ``a6`` the axis directions at
    ``q = 0``, ``a4 · a6(q5) = A cos q5 + B sin q5 + C`` (Rodrigues' formula) is largest
    at ``q5 = atan2(B, A)``, where the lines are then compared, within
    :data:`WRIST_COLLINEAR_RAD` and :data:`WRIST_COLLINEAR_M`.
    """
    joints = {}
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        if joint.num_velocities() > 0:
            joints[joint.velocity_start()] = joint
    if plant.num_velocities() < 6 or not all(
            isinstance(joints.get(k), RevoluteJoint) for k in (3, 4, 5)):
        return None
    j4, j5, j6 = joints[3], joints[4], joints[5]
    context = plant.CreateDefaultContext()

    def axis(joint):
        X = joint.frame_on_child().CalcPoseInWorld(context)
        return X.rotation().multiply(joint.revolute_axis()), X.translation()

    plant.SetPositions(context, np.zeros(plant.num_positions()))
    (a4, _), (a5, _), (a6, _) = axis(j4), axis(j5), axis(j6)
    A = a4 @ a6 - (a4 @ a5) * (a5 @ a6)
    B = a4 @ np.cross(a5, a6)
    q5 = float(np.arctan2(B, A))
    lower, upper = j5.position_lower_limits()[0], j5.position_upper_limits()[0]
    inside = [x for x in (q5, q5 - 2 * np.pi, q5 + 2 * np.pi) if lower <= x <= upper]
    if not inside:
        return None
    q = np.zeros(plant.num_positions())
    q[j5.position_start()] = inside[0]
    plant.SetPositions(context, q)
    (a4, p4), (a6, p6) = axis(j4), axis(j6)
    angle = float(np.arctan2(np.linalg.norm(np.cross(a4, a6)), a4 @ a6))
    offset = float(np.linalg.norm(np.cross(p6 - p4, a4)))
    if angle <= WRIST_COLLINEAR_RAD and offset <= WRIST_COLLINEAR_M:
        return inside[0]
    return None


def metrics(scenario, built, result) -> dict:
    nq = built.plant.num_positions()
    t, q, v = m.split_state(result["state"], nq)
    X_WD = built.X_WD
    rows = task_rows(built.task)
    X = _final_pose(built, q[-1])
    p_d = X_WD.translation()
    sel = [r - 3 for r in rows if r >= 3]
    out = {"final_position_error_m": float(np.linalg.norm((X.translation() - p_d)[sel]))}
    if any(r < 3 for r in rows):
        R_e = X_WD.rotation().multiply(X.rotation().inverse())
        out["final_orientation_error_rad"] = float(R_e.ToAngleAxis().angle())
    # End state over the final second (the claims' window): the largest distances there.
    end = t >= t[-1] - END_STATE_WINDOW_S
    p_end = _positions(built, q[end])
    out["end_position_error_m"] = float(np.max(np.linalg.norm((p_end - p_d)[:, sel], axis=1)))
    nearest = nearest_reachable(built)
    if nearest is not None:
        out["final_boundary_error_m"] = float(np.linalg.norm(X.translation() - nearest))
        out["end_boundary_error_m"] = float(np.max(np.linalg.norm(p_end - nearest, axis=1)))
        out["nearest_reachable_point_m"] = [float(x) for x in nearest]
    sigma = result["sigma_min"]
    threshold = built.damping.threshold
    out["boundary_touches"] = m.boundary_touches(sigma.data[:, 0], threshold)
    out["boundary_episodes"] = m.count_episodes(sigma.t, sigma.data[:, 0], threshold)
    out["min_sigma_min"] = float(np.min(sigma.data[:, 0]))
    out["final_sigma_min"] = float(sigma.data[-1, 0])
    out.update(joint_metrics(result, nq))
    if nq == 6 and any(r < 3 for r in rows) and counter_rotating_wrist(built.plant) is not None:
        keep = t >= t[-1] - COUNTER_ROTATION_WINDOW_S
        out["q4_q6_counter_rotation"] = float(np.mean((v[keep, 3] - v[keep, 5]) / 2.0))
    return out


#: The task's tolerance on the end effector's distance to its goal (m) over the final
#: second (``end_position_error_m``, or ``end_boundary_error_m`` when the catalogue's
#: boundary makes the target unreachable: the goal is then the nearest reachable point):
#: 1 cm, the width of the damped band at σ_0 = 0.02 (Wu & Lin's eq. 26, the basis of the
#: example-2 claim): inside it the damped law trades accuracy for bounded rates by design;
#: 1 % of the 1 m paths. The shipped runs end within 2.3 mm (DARAC fluctuating at the
#: planar arm's reach) and 1.8 mm (DRRAC at the wrist singularity of example 3).
GOAL_TOLERANCE_M = 0.01
#: The same for the orientation (rad): 0.01 rad turns a point 1 m from the frame by 1 cm.
ORIENTATION_TOLERANCE_RAD = 0.01


def task(scenario, built: ResolvedAccelerationBuilt, result, metrics) -> str:
    """Achieved when the end effector is at its goal over the final second: the target,
    or the nearest reachable point when the robot catalogue's boundary puts the target out
    of reach (:data:`GOAL_TOLERANCE_M`), and, with angular rows, at the target
    orientation at the end (:data:`ORIENTATION_TOLERANCE_RAD`)."""
    failures = []
    if "end_boundary_error_m" in metrics:
        error, goal = metrics["end_boundary_error_m"], "the nearest reachable point"
    else:
        error, goal = metrics["end_position_error_m"], "the target"
    if not error <= GOAL_TOLERANCE_M:
        failures.append(f"end effector up to {1e3 * error:.3g} mm from {goal} over the final "
                        f"{END_STATE_WINDOW_S:g} s (> {1e3 * GOAL_TOLERANCE_M:g} mm)")
    angle = metrics.get("final_orientation_error_rad")
    if angle is not None and not angle <= ORIENTATION_TOLERANCE_RAD:
        failures.append(f"final orientation error {angle:.3g} rad "
                        f"(> {ORIENTATION_TOLERANCE_RAD:g} rad)")
    return verdict(failures)


# ---------------------------------------------------------------------------- figures


def _boundary_for_figure(built):
    """The catalogue boundary of the end-effector frame, whatever the task."""
    info = built.robot.info
    if info is None:
        return None
    return next((b for b in info.boundaries if b.frame == built.end_effector), None)


def _path_axes(ax, scenario, built, result, label=None):
    p = result["p_WE"].data
    boundary = _boundary_for_figure(built)
    if boundary is not None:
        th = np.linspace(0, 2 * np.pi, 361)
        ax.plot(boundary.radius * np.cos(th), boundary.radius * np.sin(th), "k--", lw=0.9,
                label=boundary.label)
    ax.plot(p[:, 0], p[:, 1], label=label or "end-effector path")
    ax.plot(p[0, 0], p[0, 1], "o", color="C2", label="start")
    p_d = built.X_WD.translation()
    ax.plot(p_d[0], p_d[1], "x", color="C3", ms=8, label="target")
    nearest = nearest_reachable(built)
    if nearest is not None:
        ax.plot(nearest[0], nearest[1], "+", color="C4", ms=9, label="nearest reachable")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("$x$ (m)")
    ax.set_ylabel("$y$ (m)")


#: Units of the metrics whose name carries none (:func:`diagrams.experiments.metric_unit`).
#: ``σ_min`` is the smallest singular value of the task Jacobian (rows ``m/s`` and, for
#: angular rows, ``rad/s`` per joint rate in ``rad/s``): ``m/rad`` for a position task; with
#: angular rows the value mixes ``m/rad`` and ``1``.
METRIC_UNITS = {
    "boundary_touches": "count",
    "boundary_episodes": "count",
    "min_sigma_min": "m/rad (mixed with 1 for angular task rows)",
    "final_sigma_min": "m/rad (mixed with 1 for angular task rows)",
    "q4_q6_counter_rotation": "rad/s",
    "max_joint_speed": "rad/s",
    "residual_joint_speed": "rad/s",
    "residual_joint_speed_max": "rad/s",
    "max_torque": "N·m",
}

#: The captions of :func:`figures`.
FIGURE_CAPTIONS = {
    "path_xy": ("The end effector's path projected on the x–y plane, from its start (green "
                "dot) towards the target (red cross); the dashed circle is the robot "
                "catalogue's boundary (the singular circle or the workspace's edge) and the "
                "purple plus, when drawn, the reachable point nearest an unreachable "
                "target."),
    "wrist_joints": ("The wrist joints q4, q5, q6 of the 6-joint arm against time."),
    "joints": "Every joint angle against time.",
    "sigma_min": ("The task Jacobian's smallest singular value σ_min and the damping ρ (ρ_r "
                  "for DRRAC) against time; the dashed line is the damping threshold σ_0 "
                  "below which the damping acts (eq. 26), each dip under it a boundary "
                  "touch."),
}


def _sigma_unit(built) -> str:
    """The unit of the task Jacobian's singular values: m/rad for a position task."""
    angular = any(r < 3 for r in task_rows(built.task))
    return "m/rad and 1, mixed rows" if angular else "m/rad"


def figures(scenario, built, result) -> dict:
    c = scenario.controller
    nq = built.plant.num_positions()
    t, q, _ = m.split_state(result["state"], nq)
    fig, axes = plots.figure(width=6.6, height=4.4)
    _path_axes(axes[0, 0], scenario, built, result)
    axes[0, 0].set_title(f"{scenario.name}:\n{c.method.upper()} path, x–y projection")
    plots.legend_beside(fig, axes[0, 0])
    figs = {"path_xy": fig}
    if nq == 6:
        figs["wrist_joints"] = plots.joint_traces(
            t, q[:, 3:6], "joint angle (deg)", f"{scenario.name}: wrist joints, "
            f"{c.method.upper()}", labels=["$q_4$", "$q_5$", "$q_6$"], scale=180 / np.pi)
        plots.legend_beside(figs["wrist_joints"], figs["wrist_joints"].axes[0])
    else:
        figs["joints"] = plots.joint_traces(t, q, "joint angle (deg)",
                                            f"{scenario.name}: joints", scale=180 / np.pi)
        plots.legend_beside(figs["joints"], figs["joints"].axes[0])
    sigma = result["sigma_min"]
    fig, axes = plots.figure(height=3.4)
    ax = axes[0, 0]
    ax.plot(sigma.t, sigma.data[:, 0], label=r"$\sigma_{min}(J)$")
    ax.axhline(built.damping.threshold, color="k", ls="--", lw=0.8,
               label=r"damping threshold $\sigma_0$")
    ax.plot(result["rho"].t, result["rho"].data[:, 0], ls="-.",
            label=r"$\rho$ ($\rho_r$ for DRRAC)")
    ax.set_xlabel("time $t$ (s)")
    ax.set_ylabel(f"σ_min, damping ({_sigma_unit(built)})")
    ax.set_title(f"{scenario.name}:\nsmallest singular value and damping")
    plots.legend_beside(fig, ax)
    figs["sigma_min"] = fig
    return figs


def comparison_figure(runs):
    """Side-by-side x–y paths of several runs: ``runs`` = ``{label: (scenario, built,
    result)}`` (e.g. DARAC and DRRAC of one example, as in the paper's Figs. 3–4), at most
    three per row, sharing their axes."""
    ncols = min(3, len(runs))
    nrows = -(-len(runs) // ncols)
    fig, axes = plots.figure(nrows, ncols, width=4.4 * ncols, height=4.2 * nrows,
                             layout="constrained", sharex=True, sharey=True)
    for ax, (label, (scenario, built, result)) in zip(axes.flat, runs.items()):
        _path_axes(ax, scenario, built, result)
        ax.set_aspect("equal", adjustable="box")  # "datalim" is refused on shared axes
        ax.set_title(label)
    for ax in axes.flat[len(runs):]:
        ax.set_visible(False)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=min(len(labels), 5))
    return fig


# ----------------------------------------------------------------------------- claims

_WL = "Wu & Lin 1996"


def _touches(alias):
    return Quantity(f"σ_min touches ({alias})", "", lambda m: m[alias]["boundary_touches"],
                    discrete=True)


def _speed_ratio(a, b):
    return lambda m: m[a]["residual_joint_speed"] / max(m[b]["residual_joint_speed"], 1e-300)


#: The claims of Wu & Lin 1996 (:mod:`diagrams.claims`), found by ``experiment``/``variant``
#: (``wu_lin_ex1``…``wu_lin_ex3``, variants ``darac``/``drrac``). End-state claims use the
#: final second (``end_position_error_m``, ``end_boundary_error_m``) and the last 0.5 s
#: (``residual_joint_speed``); touch counts are integers and were the same at accuracy
#: 1e-6 and 1e-9 in every example. The damping law (eq. 26: ρ_max = σ_0 = 0.02) and the
#: gains (K_P = 64, K_D = 16) are the paper's, so no claim declares a tuning range.
CLAIMS = (
    Claim(
        key="wu_lin.ex1.drrac_one_touch", section=SOURCE.key,
        source=f"{_WL}, ex. 1, Fig. 3(b)",
        statement=("DRRAC touches the singular circle once, slides along it and reaches the "
                   "target without fluctuation"),
        runs={"drrac": ("wu_lin_ex1", "drrac")},
        conditions=(
            Condition(_touches("drrac"), "==", 1,
                      document(f"{_WL}, Fig. 3(b): one touch "
                               f"(PAPER_TOUCHES_EX1 = {PAPER_TOUCHES_EX1['drrac']})")),
            Condition(Quantity("largest position error over the final second", "mm",
                               lambda m: 1e3 * m["drrac"]["end_position_error_m"]),
                      "<", 1.0,
                      physical("1 mm: 0.1 % of the 1 m path, below the resolution of the "
                               "paper's plots (Fig. 3(b) ends on the target)"))),
        falsifiers=(Falsifier("DRRAC's damped rate removed: the same run under DARAC",
                              {"drrac": ("controller.method=darac",)}),)),
    Claim(
        key="wu_lin.ex1.darac_several_touches", section=SOURCE.key,
        source=f"{_WL}, ex. 1, Fig. 3(a) vs 3(b)",
        statement=("DARAC touches the singular circle several times before reaching the "
                   "target, DRRAC once"),
        runs={"darac": ("wu_lin_ex1", "darac"), "drrac": ("wu_lin_ex1", "drrac")},
        conditions=(
            Condition(_touches("darac"), ">=", 2,
                      document(f"{_WL}, Fig. 3(a): several touches (read as "
                               f"{PAPER_TOUCHES_EX1['darac']})")),
            Condition(_touches("drrac"), "==", 1, document(f"{_WL}, Fig. 3(b): one touch"))),
        detail=lambda m: (f"DARAC end error {1e3 * m['darac']['end_position_error_m']:.3g} mm"),
        falsifiers=(Falsifier("the DARAC run given DRRAC's damped rate",
                              {"darac": ("controller.method=drrac",)}),)),
    Claim(
        key="wu_lin.ex1.free_wrist_keeps_moving", section=SOURCE.key,
        source="spec (resolved_acceleration, position tasks), ex. 1",
        statement=("position task with the wrist free (3×6 Jacobian, joints 4–6 unused): "
                   "under DARAC the wrist keeps the velocity it picks up near the singular "
                   "circle; held (the spec's option, used by examples 1–2) it comes to rest"),
        runs={"free": ("wu_lin_ex1", "darac_free_wrist"), "held": ("wu_lin_ex1", "darac")},
        conditions=(
            Condition(Quantity("mean ‖q̇‖ over the last 0.5 s, wrist free", "rad/s",
                               lambda m: m["free"]["residual_joint_speed"]), ">", 1e-2,
                      physical("1e-2 rad/s: 0.6 deg/s, a motion visible in 0.5 s")),
            Condition(Quantity("mean ‖q̇‖ over the last 0.5 s, wrist held", "rad/s",
                               lambda m: m["held"]["residual_joint_speed"]), "<", 1e-3,
                      physical("1e-3 rad/s: 0.06 deg/s, at rest at the scale of the task"))),
        falsifiers=(Falsifier("the free wrist held by the joint PD, as in the other run",
                              {"free": ("controller.held_joints=[3,4,5]",)}),)),
    Claim(
        key="wu_lin.ex2.drrac_stops_at_boundary", section=SOURCE.key,
        source=f"{_WL}, ex. 2, Fig. 4(b)",
        statement=("DRRAC stops at the boundary point nearest the target "
                   "(≈ (−0.1061, 0.1061, 0.8)) with joint velocities decaying to 0"),
        runs={"drrac": ("wu_lin_ex2", "drrac")},
        conditions=(
            Condition(Quantity("largest distance to the nearest boundary point over the "
                               "final second", "mm",
                               lambda m: 1e3 * m["drrac"]["end_boundary_error_m"]), "<", 2.0,
                      physical("2 mm: the width of the damped band at σ_0 = 0.02 is about "
                               "1 cm; 2 mm is inside it, below the plots' resolution")),
            Condition(Quantity("mean ‖q̇‖ over the last 0.5 s", "rad/s",
                               lambda m: m["drrac"]["residual_joint_speed"]), "<", 1e-3,
                      physical("1e-3 rad/s: at rest at the scale of the task"))),
        falsifiers=(Falsifier("DRRAC's damped rate removed: the same run under DARAC",
                              {"drrac": ("controller.method=darac",)}),)),
    Claim(
        key="wu_lin.ex2.darac_fluctuates", section=SOURCE.key,
        source=f"{_WL}, ex. 2, Fig. 4(a)",
        statement="DARAC fluctuates around the workspace boundary (DRRAC comes to rest)",
        runs={"darac": ("wu_lin_ex2", "darac"), "drrac": ("wu_lin_ex2", "drrac")},
        conditions=(
            Condition(Quantity("residual speed DARAC / DRRAC", "",
                               _speed_ratio("darac", "drrac")), ">", 10.0,
                      physical("an order of magnitude: a fluctuation against a rest, not a "
                               "difference of decay rates")),),
        detail=lambda m: (f"DARAC {m['darac']['boundary_touches']} touch(es), residual speed "
                          f"{m['darac']['residual_joint_speed']:.3g} rad/s, DRRAC "
                          f"{m['drrac']['residual_joint_speed']:.3g} rad/s"),
        falsifiers=(Falsifier("the DARAC run given DRRAC's damped rate",
                              {"darac": ("controller.method=drrac",)}),)),
    Claim(
        key="wu_lin.ex3.wrist_counter_rotation", section=SOURCE.key,
        source=f"{_WL}, ex. 3, Fig. 5",
        statement=("at the wrist singularity (q5 → 0) joints 4 and 6 keep rotating in "
                   "opposite directions under DARAC; under DRRAC both stop"),
        runs={"darac": ("wu_lin_ex3", "darac"), "drrac": ("wu_lin_ex3", "drrac")},
        conditions=(
            Condition(Quantity("|mean (q̇4 − q̇6)/2| over the last second, DARAC / DRRAC",
                               "", lambda m: abs(m["darac"]["q4_q6_counter_rotation"])
                               / max(abs(m["drrac"]["q4_q6_counter_rotation"]), 1e-300)),
                      ">", 10.0,
                      physical("an order of magnitude: a rotation that persists against "
                               "one that stops")),),
        detail=lambda m: (f"counter-rotation DARAC "
                          f"{abs(m['darac']['q4_q6_counter_rotation']):.3g} rad/s, DRRAC "
                          f"{abs(m['drrac']['q4_q6_counter_rotation']):.3g} rad/s"),
        falsifiers=(Falsifier("the DARAC run given DRRAC's damped rate",
                              {"darac": ("controller.method=drrac",)}),)),
)
