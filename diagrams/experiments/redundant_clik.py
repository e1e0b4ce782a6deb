"""Closed-loop inverse kinematics for redundant arms with task augmentation
(Sciavicco & Siciliano 1987).

Config ``!ConstrainedClik``; loop :func:`build_constrained_clik`: a straight-line task
reference (:class:`systems.common.trajectories.CartesianLine`, trapezoidal speed) tracked by the
extended-Jacobian CLIK block (:class:`systems.redundant_clik.blocks.RedundantClik`), whose
obstacle-avoidance and joint-limit constraints (:mod:`systems.redundant_clik.constraints`) are activated
when their threshold is violated and released when their error becomes negative. The
obstacles are convex shapes registered in a ``SceneGraph`` with the arm's collision
geometry, so the same constraint works on the planar four-link arm of the paper and on a
spatial arm (the xArm7).

Joint angles of the paper are given in its own convention (relative angles from the y
axis) through the robot catalogue's ``sciavicco_siciliano`` convention
(``initial.convention``, ``ConstraintConfig.convention``, ``report_convention``).

Metrics
    ``max_tracking_error_m``, ``final_tracking_error_m`` (‖x_d − x‖ of the task rows),
    ``min_obstacle_distance_m``, ``final_obstacle_distance_m`` (the first obstacle
    constraint's distance, enabled or only monitored), ``max_q_watch_deg`` /
    ``final_q_watch_deg`` (the watched joint in the report convention; for the paper's arm
    ``max_q3_deg``, ``final_q3_deg``), ``constraint_events`` (per constraint: activation
    and release times, s; flag changes ``switches`` and ``switch_fraction``; the
    ``first_activated_s``, ``last_released_s`` and ``excess_after_release``, see
    :func:`constraint_events`), ``obstacle_distances`` per obstacle constraint,
    ``obstacle_activation_s``, ``joint_limit_release_s`` and
    ``joint_limit_release_excess_deg`` (:func:`release_summary`: the order of the
    activation of the obstacle constraint and the release of the joint limit, and how far
    the joint moved inside its threshold once released), ``period_s``, ``alpha_per_s``,
    ``alpha_T`` and ``max_joint_speed``; ``obstacle_release_margin_m`` and
    ``joint_limit_release_margin_deg`` (the first enabled constraint of each kind, 0 in
    the paper's runs); with law (23) and an obstacle constraint that is activated,
    ``step_gain_at_activation`` and ``task_step_gain_at_activation``: the largest
    eigenvalue of ``T α W^½ J_e J_eᵀ W^½`` at the sample of its first activation, with
    the rows active there and with the task rows alone
    (:meth:`systems.redundant_clik.blocks.RedundantClik.step_gain`: above 2 the one-sample error
    map flips a direction with growing amplitude).

Task (:func:`task`): the end point within 1 cm of the line's end at the end of the run,
every enabled obstacle constraint kept clear of contact and every enabled joint limit not
passed. No envelope of its own (a kinematic loop: positions are bounded by the arm).

Sampling (the regime of the paper's figures)
    The paper samples at T = 1 ms with α = 1000, "the optimal choice of the feedback gain
    as the inverse of the sampling time" (case study, citing its ref. [12]): αT = 1. At
    αT = 1 the discrete step ``q⁺ = q + Tα J_eᵀ e_e`` is at the dead-beat gain of a unit
    row, and (measured) one sample with the obstacle row active puts its error below 0:
    the rule releases it, the next sample the task drives link 4 back and it is
    activated again. So in the case study as shipped the obstacle constraint switches
    at every sample while it acts (2,384 flag changes in run 2,
    2,779 in run 4; the joint limit 264 in run 4; 1,779 in the sampling study's 4 s copy
    of the 5 s run 4: the switching goes on at rest after the line's 3 s, one change a
    sample), at every T with α = 1/T (experiment
    ``planar_4link_clik_sampling``: run 4 at T = 0.25, 0.5, 1 and 2 ms with α = 1/T and
    with α = 1000). With α = 1000 at T ≤ 0.5 ms (αT ≤ 0.5) it is activated once and
    stays active, the closest approach is 22.7 mm instead of 13.0 mm and the largest
    tracking error 5.7 mm instead of 22 mm; at T = 2 ms, α = 1000 (αT = 2) the task loop
    itself is unstable (tracking error 0.35 m). The paper's figures are at αT = 1, the
    switching regime; its text reports no switching (the activation rule is stated, the
    flags are not drawn) and its statements (distance tending to d_o from below, q3
    braked, the joint limit released) hold in both regimes, which is why the claims are
    judged on the shipped αT = 1 runs and the switching is a claim of its own
    (``sciavicco87.sampling.chattering_is_alpha_T``, :func:`summary_figures`).

    Why (measured, ``step_gain_at_activation``): with the reference held over a sample the
    law maps the extended error to ``e_e⁺ ≈ (I − Tα J_e J_eᵀ W) e_e``; at the obstacle
    constraint's first activation in run 4 the largest eigenvalue of ``Tα W^½ J_e J_eᵀ
    W^½`` is 2.36 with both rows active at αT = 1 (1.35 for the task rows alone), so the
    active loop flips the row's error with growing amplitude and only the release bounds
    it: the switching is a limit cycle of an active loop that is unstable, not a want of
    hysteresis. At αT = 0.5 the same gain is 1.18 (every direction contracts: activated
    once); at αT = 2 (T = 2 ms, α = 1000) the task rows alone are at 2.23 (the task loop
    itself unstable).

    Release margin (beyond the paper; ``ConstraintConfig.release_margin``, 0 in every
    paper run): an active constraint is released only once its quantity is more than the
    margin beyond its threshold (m for an obstacle, deg for a joint limit). Run 4 at the
    paper's T and α with 3 mm on the obstacle constraint (25× the tip's motion in one
    sample, v_max T = 0.12 mm; scenario ``planar_4link_clik_both_release_margin``) still
    switches at the sample rate (1,237 flag changes against 1,779 without, the closest
    approach 12.0 mm against 13.0 mm): a wider band lets the flip grow further before the
    release (with 12 mm, 771 changes and a closest approach of 0.7 mm, in contact);
    with α = 500 (αT = 0.5) and the margin it is activated once
    (``sciavicco87.sampling.release_margin_keeps_switching``).

    The report prints the study as one table, a row per run (:func:`summary_tables`,
    ``sampling_periods``): T, α, αT, the release margin, both constraints' switches,
    the closest and final link-4 distances, the largest tracking error, the largest and
    final q3, the joint limit's release, both step gains and the regime, named from the
    row's numbers by :func:`regime`.
"""

import dataclasses as dc
from typing import List, Optional

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.systems.framework import DiagramBuilder

from diagrams import plots
from diagrams.builders import KinematicBuilt, add_command_inputs, add_kinematic_view, add_logger
from diagrams.claims import Claim, Condition, Falsifier, Quantity, document, physical
from diagrams.errors import ScenarioError, fields_of
from diagrams.experiments.common import (
    SourceDocument,
    end_effector_name,
    fail,
    initial_state,
    joint_convention,
    verdict,
)
from diagrams.robots import (ControllerModel, Robot, add_robot_plant, describe_robot,
                             make_controller_model)
from diagrams.tables import Column, SummaryTable
from systems.common.trajectories import TIME_LAWS, CartesianLine, trapezoid_accel_fraction
from systems.common.validation import ParameterError, one_of, positive
from systems.redundant_clik.blocks import RedundantClik, RedundantClikParams
from systems.redundant_clik.constraints import (
    ConstraintParams,
    JointLimit,
    ObstacleAvoidance,
    ObstacleParams,
    ProximityModel,
    add_obstacle,
)

SOURCE = SourceDocument(
    "redundant_clik",
    "Sciavicco & Siciliano 1987: CLIK for redundant arms with obstacle and joint-limit "
    "constraints",
    "L. Sciavicco and B. Siciliano, \u201cA dynamic solution to the inverse kinematic "
    "problem for redundant manipulators\u201d, Proc. IEEE International Conference on "
    "Robotics and Automation, Raleigh, 1987.")

#: The most obstacles (and constraint tasks) one scenario has.
MAX_TASKS = 32


@dc.dataclass(frozen=True)
class ConstraintConfig(ConstraintParams):
    """One constraint task (``constraints:``): the constraint's record
    (:class:`systems.redundant_clik.constraints.ConstraintParams`: ``kind``, ``name``; an
    obstacle's ``link``, ``obstacle``, ``threshold`` m, ``form``, ``margin``; a joint
    limit's ``joint``, ``limit_deg``, ``side``, ``threshold`` deg; ``gain``,
    ``release_margin``, beyond the paper, 0 in every run of the case study), checked on
    construction, and what is not the constraint's: ``convention``, the robot
    catalogue's joint convention a joint limit's angles are in (empty: the model's angles),
    and ``enabled`` (``false``: only monitored, for the metrics)."""

    convention: str = ""
    enabled: bool = True

    def __post_init__(self):
        super().__post_init__()
        if not isinstance(self.convention, str):
            raise ParameterError("convention", f"expected a convention's name, got "
                                               f"{self.convention!r}")
        if not isinstance(self.enabled, (bool, np.bool_)):
            raise ParameterError("enabled", f"expected true or false, got {self.enabled!r}")


@dc.dataclass(frozen=True)
class LineTiming:
    """Timing of the straight-line reference: ``duration`` (s) from ``start_time`` (s),
    ``time_law`` (:data:`systems.common.trajectories.TIME_LAWS`: ``trapezoidal``, constant
    acceleration, cruise at ``peak_speed`` m/s, deceleration; ``quintic``; ``linear``),
    checked on construction."""

    duration: float = 3.0
    start_time: float = 0.0
    time_law: str = "trapezoidal"
    peak_speed: float = 0.12

    def __post_init__(self):
        try:
            positive("duration", self.duration)
        except ParameterError:
            raise ParameterError("duration", f"expected a time > 0 s, got "
                                             f"{self.duration!r}") from None
        try:
            positive("start_time", self.start_time, allow_zero=True)
        except ParameterError:
            raise ParameterError("start_time", f"expected a time >= 0 s, got "
                                               f"{self.start_time!r}") from None
        one_of("time_law", self.time_law, TIME_LAWS)
        if self.time_law == "trapezoidal":
            positive("peak_speed", self.peak_speed)


@dc.dataclass(frozen=True)
class ConstrainedClik(RedundantClikParams):
    """Closed-loop inverse kinematics of a redundant arm with constraint tasks
    (``!ConstrainedClik``): the block's parameter record
    (:class:`systems.redundant_clik.blocks.RedundantClikParams`: ``law``, ``transpose``
    eq. 23, ``pseudoinverse`` law (10) on the extended system or ``null_space``;
    ``alpha``, 1/s, paper 1000 = 1/T; ``K``, the other laws' gain, default 1/period;
    ``period``, s, paper 1 ms; ``task`` rows, ``orientation_error``, ``priority``
    (constraint names, highest first; default their order), ``max_active``, the deadlock
    test, ``null_space_gain``, ``raise_on_failure``), checked on construction, and what is
    not the block's: ``constraints`` (:class:`ConstraintConfig`), ``obstacles``
    (:class:`systems.redundant_clik.constraints.ObstacleParams`), the line's
    ``trajectory`` (:class:`LineTiming`), ``report_convention`` and ``watch_joint`` (the
    joint reported in metrics and figures, in that convention). Across the lists: at most
    :data:`MAX_TASKS` entries each, unique obstacle and constraint names, every
    constraint's obstacle and every priority name one of them.
    """

    constraints: List[ConstraintConfig] = dc.field(default_factory=list)
    obstacles: List[ObstacleParams] = dc.field(default_factory=list)
    trajectory: LineTiming = dc.field(default_factory=LineTiming)
    report_convention: str = ""
    watch_joint: int = -1

    def __post_init__(self):
        super().__post_init__()
        for field in ("obstacles", "constraints", "priority"):
            if len(getattr(self, field)) > MAX_TASKS:
                raise ParameterError(field, f"expected at most {MAX_TASKS} entries, got "
                                            f"{len(getattr(self, field))}")
        if isinstance(self.watch_joint, (bool, np.bool_)) or not isinstance(
                self.watch_joint, (int, np.integer)) or self.watch_joint < -1:
            raise ParameterError("watch_joint", f"expected a joint index >= 0 (or -1 for "
                                                f"none), got {self.watch_joint!r}")
        names = [o.name for o in self.obstacles]
        for i, name in enumerate(names):
            if name in names[:i]:
                raise ParameterError(f"obstacles[{i}].name", f"expected a name no other "
                                                             f"obstacle has, got {name!r}")
        labels = [c.label for c in self.constraints]
        for i, c in enumerate(self.constraints):
            if c.label in labels[:i]:
                raise ParameterError(f"constraints[{i}].name", f"expected a name no other "
                                                               f"constraint has, got {c.label!r}")
            if c.kind == "obstacle" and c.obstacle not in names:
                raise ParameterError(f"constraints[{i}].obstacle", f"expected one of the "
                                     f"obstacles {names}, got {c.obstacle!r}")
        for i, name in enumerate(self.priority):
            if name not in labels:
                raise ParameterError(f"priority[{i}]", f"expected one of the constraint "
                                                       f"names {labels}, got {name!r}")

    def validate(self) -> None:
        """Nothing more: the records checked their fields when they were made."""


CONFIG = ConstrainedClik


@dc.dataclass(kw_only=True)
class ConstrainedClikBuilt(KinematicBuilt):
    """The constrained-CLIK diagram: the reference poses, the block, the constraint
    objects (enabled ones in the block; monitored ones only evaluated along the run)."""

    X_0: RigidTransform
    X_1: RigidTransform
    end_effector: str
    task: object
    constraints: list
    monitored: list
    labels: List[str]
    proximity: Optional[ProximityModel]
    watch_joint: int
    convention: object
    period: float

    def shown_positions(self, result):
        """The integrator's logged joints (what an animation replays)."""
        return result["q"].t, result["q"].data


def _proximity(source: Robot, obstacles) -> Optional[ProximityModel]:
    """A plant + SceneGraph of the robot with the obstacles, for distance queries."""
    if not obstacles:
        return None
    builder = DiagramBuilder()
    plant, scene_graph, _ = add_robot_plant(builder, source)
    ids = {o.name: add_obstacle(plant, scene_graph, o.name, o.drake_shape(), o.pose())
           for o in obstacles}
    return ProximityModel(builder.Build(), plant, scene_graph, ids)


def _constraint(c: ConstraintConfig, where: str, proximity, robot, n: int):
    """The constraint object of the entry ``c`` at field ``where`` (its record passed as
    it is)."""
    with fields_of(where):
        if c.kind == "obstacle":
            return ObstacleAvoidance(proximity, c)
        convention = (joint_convention(robot, c.convention, f"{where}.convention")
                      if c.convention else None)
        return JointLimit(c, num_positions=n, convention=convention)


def described(source: Robot, params: ConstrainedClik, meshcat=None):
    """``source`` read and checked once (:func:`~diagrams.robots.describe_robot`) for
    every plant of the loop: with its meshes when one of them reads them (the obstacles'
    distance model, or the view drawn in ``meshcat``)."""
    return describe_robot(source, read_meshes=bool(params.obstacles) or meshcat is not None)


def build_constrained_clik(source: Robot, params: ConstrainedClik, q0, position,
                           rpy=(), *, end_effector: str = "",
                           model: Optional[ControllerModel] = None, meshcat=None,
                           export_command: bool = False) -> ConstrainedClikBuilt:
    """The constrained-CLIK loop (module docstring) of the robot ``source`` under
    ``params`` (a scenario's :class:`ConstrainedClik`, passed as it is to the block
    :class:`~systems.redundant_clik.blocks.RedundantClik`, each entry of
    ``params.constraints`` to its constraint object): from the joints ``q0`` (rad, the
    model's convention) a straight line of the end-effector frame (``params``'s
    ``trajectory``) to ``position`` (m) with the orientation ``rpy`` (deg; empty: the
    start's), of the frame ``end_effector`` (empty: the robot's default). ``model``: the
    controller's model of ``source`` when already made. ``source``: a
    :class:`~diagrams.robots.RobotSource` or its checked description, described here
    once (:func:`described`) for every plant of the loop.

    ``export_command=True``: the reference line is left out of the diagram, which takes
    it on the input ports ``desired_pose`` (the 12-vector of
    :func:`systems.common.kinematics.pose_vector`) and ``desired_twist``
    (``[ω; v]``, 6); the line (a trajectory: no fixed value reproduces the run) is kept as
    ``built.command_source``, whose ports of the same names wired to them give the same
    run. A bad value raises the :class:`ScenarioError` of its ``controller.`` field."""
    c = params
    source = described(source, params, meshcat)
    model = model or make_controller_model(source)
    plant, robot = model.plant, model.robot
    ee = end_effector or robot.end_effector
    n = plant.num_positions()
    q0 = np.asarray(q0, float)
    proximity = _proximity(source, c.obstacles)
    made = [_constraint(k, f"controller.constraints[{i}]", proximity, robot, n)
            for i, k in enumerate(c.constraints)]
    enabled = [m for m, k in zip(made, c.constraints) if k.enabled]
    monitored = [m for m, k in zip(made, c.constraints) if not k.enabled]
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q0)
    X_0 = plant.GetFrameByName(ee).CalcPoseInWorld(ctx)
    R = RotationMatrix(RollPitchYaw(np.deg2rad(rpy))) if len(rpy) else X_0.rotation()
    X_1 = RigidTransform(R, np.asarray(position, float))
    t = c.trajectory
    extra = {}
    if t.time_law == "trapezoidal":
        length = float(np.linalg.norm(X_1.translation() - X_0.translation()))
        with fields_of("controller.trajectory"):
            extra["accel_fraction"] = trapezoid_accel_fraction(length, t.duration, t.peak_speed)
    builder = DiagramBuilder()
    line = CartesianLine(X_0, X_1, t.duration, t.start_time, t.time_law, **extra)
    line.set_name("reference")
    reference = add_command_inputs(builder, line, ("desired_pose", "desired_twist"),
                                   export_command)
    with fields_of("controller"):
        clik = builder.AddSystem(RedundantClik(model.plant, model.context, ee, enabled, c,
                                               q0=q0))
    clik.set_name("controller")
    builder.Connect(reference["desired_pose"], clik.GetInputPort("desired_pose"))
    builder.Connect(reference["desired_twist"], clik.GetInputPort("desired_twist"))
    for port in ("q", "qdot", "task_error", "constraint_error", "constraint_quantity",
                 "active", "p_WE", "status"):
        add_logger(builder, clik.GetOutputPort(port), port, c.period)
    scene_graph = None
    if meshcat is not None:
        scene_graph = add_kinematic_view(
            builder, source, clik.GetOutputPort("q"), meshcat,
            [(o.name, o.drake_shape(), o.pose()) for o in c.obstacles])
    diagram = builder.Build()
    diagram.set_name("constrained_clik")
    convention = (joint_convention(robot, c.report_convention, "controller.report_convention")
                  if c.report_convention else None)
    if c.watch_joint >= n:
        fail("watch_joint", f"a joint index < {n} (or -1)", c.watch_joint)
    return ConstrainedClikBuilt(
        diagram=diagram, plant=plant, scene_graph=scene_graph, robot=robot, controller=clik,
        model=model, x0=np.concatenate([q0, np.zeros(plant.num_velocities())]),
        X_0=X_0, X_1=X_1, end_effector=ee, task=c.task, constraints=enabled,
        monitored=monitored, labels=[m.name for m in enabled], proximity=proximity,
        watch_joint=c.watch_joint, convention=convention, period=c.period, source=source,
        scene_extras=[(o.name, o.drake_shape(), o.pose()) for o in c.obstacles],
        command_source=line if export_command else None)


def build(scenario, meshcat=None, *, export_command: bool = False) -> ConstrainedClikBuilt:
    """The loop of a ``!ConstrainedClik`` scenario: :func:`build_constrained_clik` from
    the scenario's initial joints to its ``command.position`` (and ``command.rpy``)."""
    source = described(scenario.robot.source(), scenario.controller, meshcat)
    model = make_controller_model(source)
    ee = end_effector_name(scenario, model.robot)
    n = model.plant.num_positions()
    q0 = initial_state(scenario, model.plant, model.robot)[:n]
    cmd = scenario.command
    if not cmd.position:
        raise ScenarioError("command.position", "this controller needs the end point of the "
                                                "line (m)")
    return build_constrained_clik(source, scenario.controller, q0, cmd.position, cmd.rpy,
                                  end_effector=ee, model=model, meshcat=meshcat,
                                  export_command=export_command)


# --------------------------------------------------------------------------- metrics


def _reported_q(built, q):
    return built.convention.from_model(q) if built.convention is not None else q


def constraint_events(t, active, labels, period: float, quantities=None,
                      thresholds=None) -> dict:
    """Activation and release of each constraint from its logged 0/1 flag.

    The discrete rule (activate at e > 0, release at e < 0) makes a constraint held on its
    threshold switch at the sample rate when αT = 1 (module docstring, "Sampling"); switches
    closer than two samples are one *episode*. Per constraint: ``episodes``,
    ``activated_s`` and ``released_s`` (the first and last time of each episode),
    ``switches`` (raw flag changes), ``active_time_s``, ``active_at_end``,
    ``first_activated_s`` (``None``: never active), ``last_released_s`` (the release after
    which it stays inactive; ``None`` when never released or active at the end) and
    ``switch_fraction`` (``switches`` over the samples from the first activation to the
    end: about 1 for a flag that changes at every sample, 1/N for one switch in N
    samples; 0 when never active). With ``quantities`` (the logged ``constraint_quantity``,
    one column per label) and ``thresholds`` (one per label, same unit), also
    ``excess_after_release``: the largest ``quantity − threshold`` after the last release
    (how far the motion took the constraint's quantity inside its threshold once
    released; ``None`` when not released).
    """
    out = {}
    t = np.asarray(t, float)
    for j, label in enumerate(labels):
        flag = np.asarray(active)[:, j] > 0.5
        on_times = t[flag]
        episodes = []
        if on_times.size:
            gaps = np.nonzero(np.diff(on_times) > 2.5 * period)[0]
            starts = np.concatenate([[0], gaps + 1])
            ends = np.concatenate([gaps, [on_times.size - 1]])
            episodes = [(float(on_times[a]), float(on_times[b])) for a, b in zip(starts, ends)]
        at_end = bool(flag[-1])
        switches = int(np.count_nonzero(np.diff(flag.astype(int))))
        first = int(np.argmax(flag)) if flag.any() else None
        # the last sample at which the flag went from 1 to 0 and stayed 0
        last_off = None
        if flag.any() and not at_end:
            last_on = int(np.nonzero(flag)[0][-1])
            last_off = last_on + 1 if last_on + 1 < flag.size else None
        entry = {
            "episodes": len(episodes),
            "activated_s": [e[0] for e in episodes],
            "released_s": [e[1] + period for e in episodes[:len(episodes) - at_end]],
            "switches": switches,
            "active_time_s": float(np.count_nonzero(flag) * period),
            "active_at_end": at_end,
            "first_activated_s": float(t[first]) if first is not None else None,
            "last_released_s": float(t[last_off]) if last_off is not None else None,
            "switch_fraction": (switches / float(flag.size - first)
                                if first is not None else 0.0),
        }
        if quantities is not None and thresholds is not None:
            entry["excess_after_release"] = (
                float(np.max(np.asarray(quantities)[last_off:, j] - thresholds[j]))
                if last_off is not None else None)
        out[label] = entry
    return out


def release_summary(events: dict, obstacle: Optional[str], limit: Optional[str],
                    t_end: float) -> dict:
    """The case study's activation order as plain numbers (``metrics``), from
    :func:`constraint_events`: the obstacle constraint ``obstacle``'s first activation
    ``obstacle_activation_s`` and the joint-limit constraint ``limit``'s last release
    ``joint_limit_release_s`` (both the run's end time ``t_end`` when it never happens or
    the constraint is not enabled, so "release after activation" fails when either is
    missing), and ``joint_limit_release_excess_deg``: how far (deg) the joint moved inside
    its threshold after that release (0 when not released)."""
    e = events.get(obstacle) if obstacle is not None else None
    activated = e is not None and e["first_activated_s"] is not None
    e = events.get(limit) if limit is not None else None
    released = e is not None and e["last_released_s"] is not None
    return {
        "obstacle_activation_s": float(events[obstacle]["first_activated_s"]
                                       if activated else t_end),
        "joint_limit_release_s": float(e["last_released_s"] if released else t_end),
        "joint_limit_release_excess_deg": float(np.rad2deg(e["excess_after_release"])
                                                if released else 0.0),
    }


def distances_along(built, constraint, q) -> np.ndarray:
    """The constraint's quantity (distance or joint margin) at every logged ``q``."""
    return np.array([constraint.evaluate(qk).quantity for qk in q])


def metrics(scenario, built: ConstrainedClikBuilt, result) -> dict:
    t = result["q"].t
    q = result["q"].data
    e = result["task_error"].data
    err = np.linalg.norm(e, axis=1)
    alpha = float(built.controller.alpha)
    out = {"max_tracking_error_m": float(np.max(err)),
           "final_tracking_error_m": float(err[-1]),
           "max_joint_speed": float(np.max(np.abs(result["qdot"].data))),
           "period_s": float(built.period), "alpha_per_s": alpha,
           "alpha_T": alpha * float(built.period)}
    obstacles = [(c.name, distances_along(built, c, q)) for c in
                 built.constraints + built.monitored if isinstance(c, ObstacleAvoidance)]
    if obstacles:
        d = obstacles[0][1]
        out["min_obstacle_distance_m"] = float(np.min(d))
        out["final_obstacle_distance_m"] = float(d[-1])
        out["obstacle_distances"] = {name: {"min_m": float(np.min(v)), "final_m": float(v[-1])}
                                     for name, v in obstacles}
    if built.watch_joint >= 0:
        qw = np.rad2deg(_reported_q(built, q)[:, built.watch_joint])
        key = f"q{built.watch_joint + 1}"
        out[f"max_{key}_deg"] = float(np.max(qw))
        out[f"min_{key}_deg"] = float(np.min(qw))
        out[f"final_{key}_deg"] = float(qw[-1])
    events = {}
    if built.labels:
        events = constraint_events(t, result["active"].data, built.labels, built.period,
                                   result["constraint_quantity"].data,
                                   [c.threshold for c in built.constraints])
        out["constraint_events"] = events
    obstacle = next((c.name for c in built.constraints if isinstance(c, ObstacleAvoidance)),
                    None)
    limit = next((c.name for c in built.constraints if isinstance(c, JointLimit)), None)
    out.update(release_summary(events, obstacle, limit, float(t[-1])))
    first = {c.name: c for c in reversed(built.constraints)}
    if obstacle is not None:
        out["obstacle_release_margin_m"] = float(first[obstacle].release_margin)
    if limit is not None:
        out["joint_limit_release_margin_deg"] = float(np.rad2deg(first[limit].release_margin))
    start = events.get(obstacle, {}).get("first_activated_s") if obstacle else None
    if built.controller.law == "transpose" and start is not None:
        k = int(np.argmin(np.abs(t - start)))
        active = result["active"].data[k]
        out["step_gain_at_activation"] = built.controller.step_gain(q[k], active)
        out["task_step_gain_at_activation"] = built.controller.step_gain(
            q[k], np.zeros_like(active))
    return out


#: The task's tolerance on the end point's final distance to the line's end (m): 1 cm,
#: under 1 % of the planar arm's 1.2 m reach (four 0.3 m links) and 1.4 % of the xArm7's
#: 0.7 m. The steady-state error of the laws is zero (remark on law (9)); the shipped
#: runs end within 3.3 mm (T = 2 ms, αT = 1, still switching at the obstacle), while the
#: unstable αT = 2 run ends 0.27 m off.
FINAL_ERROR_TOLERANCE_M = 0.01
#: A joint-limit constraint is kept when its joint never passes the limit by more than
#: this (deg): 0.1°, which moves the end of the planar arm's link 4 (0.6 m from joint 3)
#: by 1 mm (the claims' ``JOINT_TOL_DEG``).
LIMIT_TOLERANCE_DEG = 0.1


def task(scenario, built: ConstrainedClikBuilt, result, metrics) -> str:
    """Achieved when the end point ends within :data:`FINAL_ERROR_TOLERANCE_M` of the line's
    end and every enabled constraint was kept along the run: an obstacle never touched
    (the constraint's quantity minus its ``margin``, the signed distance between the
    surfaces, stays > 0) and a joint never past its limit (by more than
    :data:`LIMIT_TOLERANCE_DEG`). Monitored (disabled) constraints are not judged."""
    failures = []
    final = metrics["final_tracking_error_m"]
    if not final <= FINAL_ERROR_TOLERANCE_M:
        failures.append(f"final tracking error {1e3 * final:.3g} mm "
                        f"(> {1e3 * FINAL_ERROR_TOLERANCE_M:g} mm)")
    q = result["q"].data
    for c in built.constraints:
        quantity = distances_along(built, c, q)
        if isinstance(c, ObstacleAvoidance):
            gap = float(np.min(quantity)) - c.margin
            if not gap > 0:
                failures.append(f"{c.name}: the link touches the obstacle (signed distance "
                                f"of the surfaces {1e3 * gap:.3g} mm at the closest)")
        elif isinstance(c, JointLimit):
            past = -float(np.rad2deg(np.min(quantity)))
            if past > LIMIT_TOLERANCE_DEG:
                failures.append(f"{c.name}: the joint passes its limit by {past:.3g} deg "
                                f"(> {LIMIT_TOLERANCE_DEG:g} deg)")
    return verdict(failures)


# --------------------------------------------------------------------------- figures


#: Units of the metrics whose name carries none (:func:`diagrams.experiments.metric_unit`);
#: ``constraint_events`` columns are per constraint: an obstacle's quantity is a distance
#: (m), a joint limit's a joint angle (rad; the arms' joints are revolute).
METRIC_UNITS = {
    "alpha_T": "1",
    "max_joint_speed": "rad/s",
    "constraint_events": "per constraint",
    "constraint_events.episodes": "count",
    "constraint_events.switches": "count",
    "constraint_events.active_at_end": "true/false",
    "constraint_events.excess_after_release": "m (obstacle) or rad (joint limit)",
    "obstacle_distances": "per obstacle constraint",
    "step_gain_at_activation": "1",
    "task_step_gain_at_activation": "1",
}

#: The captions of :func:`figures` and :func:`summary_figures`.
FIGURE_CAPTIONS = {
    "clik": ("The end point's tracking error, each obstacle constraint's distance (the "
             "dashed line is its threshold d_o) and the watched joint against time. Where a "
             "trace looks like a solid band it chatters: with αT = 1 the active constraint "
             "is released and activated again at every sample (module docstring, "
             "'Sampling'), so the trace alternates between two values faster than the "
             "picture resolves."),
    "sampling": ("Run 4 (both constraints) against the sample period T, with α = 1/T "
                 "(circles) and α = 1000 1/s (squares): the obstacle constraint's flag "
                 "changes (0 drawn as 0.5 on the log scale), the closest and the final "
                 "link-4–obstacle distance with the threshold d_o = 30 mm (black dashed) and "
                 "contact at 6 mm (red dashed), the largest tracking error, and the largest "
                 "and final q3 with the activation threshold −82° (black dashed) and the "
                 "mechanical limit −80° (red dashed)."),
    "runs_planar_4link_clik": ("One panel per run of the case study (law (9) unless "
                               "'law10'), sharing the log distance axis: the largest and "
                               "final tracking errors, the closest approach of link 4 to the "
                               "obstacle and its final distance; the dashed line is the "
                               "threshold d_o = 30 mm, the dotted line contact (6 mm)."),
    "runs_planar_4link_clik_sampling": ("One panel per run of the sampling study (run 4 at "
                                        "sample period T and gain α), as the case study's "
                                        "panels: the largest and final tracking errors, the "
                                        "closest and final link-4–obstacle distances; dashed: "
                                        "d_o = 30 mm, dotted: contact (6 mm)."),
}

#: The experiments whose runs the report draws as one figure of small multiples
#: (:func:`summary_figures`).
SMALL_MULTIPLES = {"planar_4link_clik": "runs_planar_4link_clik",
                   "planar_4link_clik_sampling": "runs_planar_4link_clik_sampling"}

#: The case study's runs (experiment ``planar_4link_clik``), in the paper's order.
CASE_STUDY_VARIANTS = ("unconstrained", "obstacle", "joint_limit", "both", "obstacle_law10",
                       "both_law10")


def figures(scenario, built: ConstrainedClikBuilt, result) -> dict:
    """The paper's Figs. 3-5: end-point tracking error, obstacle distance, watched joint."""
    t = result["q"].t
    q = result["q"].data
    rows = 2 + (built.watch_joint >= 0)
    fig, axes = plots.figure(rows, 1, width=6.4, height=2.4 * rows, sharex=True)
    axes[0, 0].plot(t, 1e3 * np.linalg.norm(result["task_error"].data, axis=1))
    axes[0, 0].set(ylabel="tracking error (mm)", title=scenario.name)
    obstacles = [c for c in built.constraints + built.monitored
                 if isinstance(c, ObstacleAvoidance)]
    for k, c in enumerate(obstacles):
        line, = axes[1, 0].plot(t, distances_along(built, c, q), label=c.name)
        axes[1, 0].axhline(c.threshold, color=line.get_color(), ls="--", lw=0.8,
                           label=f"threshold $d_o$ = {c.threshold:g} m"
                           if len(obstacles) == 1 else f"$d_o$ of {c.name}")
    axes[1, 0].set(ylabel="distance (m)")
    if obstacles:
        plots.legend_beside(fig, axes[1, 0], fontsize=7)
    if built.watch_joint >= 0:
        qw = np.rad2deg(_reported_q(built, q)[:, built.watch_joint])
        axes[2, 0].plot(t, qw)
        axes[2, 0].set(ylabel=f"$q_{{{built.watch_joint + 1}}}$ (deg)")
    axes[-1, 0].set_xlabel("time $t$ (s)")
    return {"clik": fig}


def _distance_panels(runs, experiment: str, variants) -> Optional[object]:
    """Small multiples, one panel per run of ``experiment`` found (titled by its variant,
    at most three per row, shared axes): its largest and final tracking errors and its
    closest and final obstacle distances (mm, log scale), with d_o and contact."""
    found = [(v, runs.metrics(experiment, v)) for v in variants]
    found = [(v, m) for v, m in found if m]
    if not found:
        return None
    ncols = min(3, len(found))
    nrows = -(-len(found) // ncols)
    fig, axes = plots.figure(nrows, ncols, width=3.4 * ncols, height=2.7 * nrows + 0.6,
                             layout="constrained", sharex=True, sharey=True)
    names = ("max error", "final error", "closest", "final dist.")
    keys = ("max_tracking_error_m", "final_tracking_error_m", "min_obstacle_distance_m",
            "final_obstacle_distance_m")
    x = np.arange(len(keys))
    floor = 1e-4  # mm: a zero (or rounding-level) error is drawn at the floor of the axis
    for ax, (variant, m) in zip(axes.flat, found):
        values = [1e3 * m[k] if m.get(k) is not None else np.nan for k in keys]
        ax.bar(x, np.maximum(values, floor), color=["C0", "C0", "C1", "C1"])
        ax.axhline(1e3 * D_O_M, color="k", ls="--", lw=0.8)
        ax.axhline(1e3 * CONTACT_M, color="C3", ls=":", lw=0.9)
        ax.set(yscale="log", title=variant)
        ax.set_xticks(x, names, fontsize=7, rotation=30)
    for ax in axes[:, 0]:
        ax.set_ylabel("error, distance (mm)")
    for ax in axes[-1]:
        ax.set_xlabel("quantity (mm)")
    plots.drop_empty(axes, len(found))
    fig.suptitle(f"{experiment}: one panel per run (dashed: $d_o$ = 30 mm, dotted: contact)")
    return fig


#: The runs of the sampling study (experiment ``planar_4link_clik_sampling``): the variant
#: of each (T in ms, series); T = 1 ms belongs to both series (alpha = 1000 = 1/T).
#: The runs of the sampling study beyond the paper (a release margin, module docstring,
#: "Sampling"): their variants.
RELEASE_MARGIN_RUNS = ("T1ms_release_margin",)

SAMPLING_RUNS = (("T0p25ms_aT1", 0.25, "aT1"), ("T0p5ms_aT1", 0.5, "aT1"),
                 ("T1ms", 1.0, "aT1"), ("T2ms_aT1", 2.0, "aT1"),
                 ("T0p25ms_a1000", 0.25, "a1000"), ("T0p5ms_a1000", 0.5, "a1000"),
                 ("T1ms", 1.0, "a1000"), ("T2ms_a1000", 2.0, "a1000"))


def sampling_table(runs) -> dict:
    """``{series: [(T_ms, metrics), ...]}`` of the sampling study's successful runs
    (``aT1``: alpha = 1/T; ``a1000``: alpha = 1000), in order of T."""
    out = {"aT1": [], "a1000": []}
    for variant, T_ms, series in SAMPLING_RUNS:
        m = runs.metrics("planar_4link_clik_sampling", variant)
        if m:
            out[series].append((T_ms, m))
    return out


def summary_figures(runs) -> dict:
    """Run 4 against the sample period T (experiment ``planar_4link_clik_sampling``): the
    obstacle constraint's switches, the closest approach and the final distance, the
    largest tracking error, and the joint limit (largest and final q3, the time of its
    release), with alpha = 1/T and with alpha = 1000 (``sampling``); and the small
    multiples of :data:`SMALL_MULTIPLES`, one panel per run found of the case study
    (:data:`CASE_STUDY_VARIANTS`) and of the sampling study (:data:`SAMPLING_RUNS`)."""
    out = {}
    for experiment, variants in (("planar_4link_clik", CASE_STUDY_VARIANTS),
                                 ("planar_4link_clik_sampling",
                                  tuple(dict.fromkeys(v for v, _, _ in SAMPLING_RUNS)))):
        fig = _distance_panels(runs, experiment, variants)
        if fig is not None:
            out[SMALL_MULTIPLES[experiment]] = fig
    table = sampling_table(runs)
    if not any(table.values()):
        return out
    fig, axes = plots.figure(2, 2, width=10.0, height=6.4, sharex=True)
    style = {"aT1": dict(marker="o", label="α = 1/T (αT = 1)"),
             "a1000": dict(marker="s", ls="--", label="α = 1000 1/s")}

    def events(m, name):
        return m.get("constraint_events", {}).get(name, {})

    for series, rows in table.items():
        if not rows:
            continue
        T = np.array([r[0] for r in rows])
        ms = [r[1] for r in rows]
        kw = style[series]
        axes[0, 0].plot(T, [max(events(m, "obstacle_link4").get("switches", 0), 0.5)
                            for m in ms], **kw)
        axes[0, 1].plot(T, [1e3 * m["min_obstacle_distance_m"] for m in ms],
                        label=f"closest, {kw['label']}", marker=kw["marker"],
                        ls=kw.get("ls", "-"))
        axes[0, 1].plot(T, [1e3 * m["final_obstacle_distance_m"] for m in ms],
                        label=f"final, {kw['label']}", marker=kw["marker"], ls=":")
        axes[1, 0].plot(T, [1e3 * m["max_tracking_error_m"] for m in ms], **kw)
        axes[1, 1].plot(T, [m["max_q3_deg"] for m in ms], label=f"max q3, {kw['label']}",
                        marker=kw["marker"], ls=kw.get("ls", "-"))
        axes[1, 1].plot(T, [m["final_q3_deg"] for m in ms], label=f"final q3, {kw['label']}",
                        marker=kw["marker"], ls=":")
    axes[0, 0].set(yscale="log", ylabel="obstacle-constraint switches (count)",
                   title="run 4 against the sample period")
    axes[0, 1].axhline(1e3 * D_O_M, color="k", lw=0.8, ls="--", label="$d_o$ = 30 mm")
    axes[0, 1].axhline(1e3 * CONTACT_M, color="C3", lw=0.8, ls="--", label="contact, 6 mm")
    axes[0, 1].set(ylabel="link 4 – obstacle distance (mm)", title="obstacle distance")
    axes[1, 0].set(yscale="log", ylabel="max tracking error (mm)", title="tracking error")
    axes[1, 1].axhline(Q3_LIMIT_DEG, color="C3", lw=0.8, ls="--", label="limit −80°")
    axes[1, 1].axhline(Q3_THRESHOLD_DEG, color="k", lw=0.8, ls="--", label="threshold −82°")
    axes[1, 1].set(ylabel="$q_3$ (deg)", title="joint 3")
    for ax in axes.flat:
        ax.set_xscale("log", base=2)
    for ax in axes[:, 1]:
        ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    axes[0, 0].legend(fontsize=6, loc="lower left")
    fig.set_layout_engine("constrained")
    for ax in axes[1]:
        ax.set_xlabel("sample period $T$ (ms)")
    out["sampling"] = fig
    return out


def line_to_obstacle_m() -> float:
    """The distance (m) from the case study's obstacle point c to the tip's straight line
    (the scenarios' line from (0.5598, −0.15) to (0.8, −0.2) m, c = (0.7, −0.28) m)."""
    p0, p1, c = np.array(LINE_START_M), np.array(LINE_END_M), np.array(OBSTACLE_C_M)
    u = (p1 - p0) / np.linalg.norm(p1 - p0)
    d = c - p0
    return float(abs(u[0] * d[1] - u[1] * d[0]))


#: The regimes of the period table (:func:`regime`), in the order they are tested.
REGIMES = ("task loop unstable", "switching at the sample rate", "activated once",
           "switching at the motion's rate")


def regime(m: dict) -> str:
    """The regime of a run of the sampling study, from its metrics: ``task loop
    unstable`` when the largest tracking error exceeds :func:`line_to_obstacle_m` (the
    end point may be where the obstacle is: the line is no longer tracked); ``switching
    at the sample rate`` when the obstacle constraint's ``switch_fraction`` is at least
    :data:`CHATTER_FRACTION`; ``activated once`` when its flag changes at most twice (one
    activation, at most one release: the paper's rule); else ``switching at the
    motion's rate``."""
    events = m.get("constraint_events", {}).get("obstacle_link4", {})
    if m["max_tracking_error_m"] > line_to_obstacle_m():
        return REGIMES[0]
    if events.get("switch_fraction", 0.0) >= CHATTER_FRACTION:
        return REGIMES[1]
    if events.get("switches", 0) <= 2:
        return REGIMES[2]
    return REGIMES[3]


#: The columns of the period table (:func:`summary_tables`).
PERIOD_COLUMNS = (
    Column("run"), Column("T", "ms"), Column("α", "1/s"), Column("αT", "1"),
    Column("release margin", "mm"),
    Column("obstacle switches", "count"), Column("switch fraction", "1", 3),
    Column("joint-limit switches", "count"),
    Column("closest link-4 distance", "mm"), Column("final link-4 distance", "mm"),
    Column("largest tracking error", "mm"), Column("largest q3", "deg"),
    Column("final q3", "deg"), Column("q3 release", "s"),
    Column("step gain, rows active", "1", 3), Column("step gain, task rows", "1", 3),
    Column("regime"))


def _period_row(variant: str, m: dict) -> tuple:
    events = m.get("constraint_events", {})
    obstacle, limit = events.get("obstacle_link4", {}), events.get("joint_limit_q3", {})
    return (variant, 1e3 * m["period_s"], m["alpha_per_s"], m["alpha_T"],
            1e3 * m.get("obstacle_release_margin_m", 0.0),
            obstacle.get("switches"), obstacle.get("switch_fraction"), limit.get("switches"),
            1e3 * m["min_obstacle_distance_m"], 1e3 * m["final_obstacle_distance_m"],
            1e3 * m["max_tracking_error_m"], m["max_q3_deg"], m["final_q3_deg"],
            limit.get("last_released_s"), m.get("step_gain_at_activation"),
            m.get("task_step_gain_at_activation"), regime(m))


def summary_tables(runs) -> dict:
    """The sampling study as one table (``sampling_periods``): a row per run of
    :data:`SAMPLING_RUNS` found (T = 1 ms once) and of :data:`RELEASE_MARGIN_RUNS`, with
    the run's numbers and its :func:`regime`, derived from them."""
    rows = []
    variants = [*dict.fromkeys(v for v, _, _ in SAMPLING_RUNS), *RELEASE_MARGIN_RUNS]
    for variant in variants:
        m = runs.metrics(_SAMPLING, variant)
        if m:
            rows.append(_period_row(variant, m))
    if not rows:
        return {}
    caption = ("Run 4 (both constraints, law (23)) against the sample period T and the "
               "gain α (experiment planar_4link_clik_sampling)")
    note = (f"Regime, from the row's numbers: 'task loop unstable' when the largest "
            f"tracking error exceeds {1e3 * line_to_obstacle_m():.1f} mm (the distance "
            f"from the obstacle c to the line: the end point may be where c is); else "
            f"'switching at the sample rate' when the obstacle constraint's flag changes "
            f"at a fraction >= {CHATTER_FRACTION:g} of the samples from its activation; "
            f"'activated once' when it changes at most twice; else 'switching at the "
            f"motion's rate'. Step gain: the largest eigenvalue of T α J_e W J_eᵀ at the "
            f"obstacle constraint's first activation (with the rows active there, and "
            f"with the task rows alone); above 2 the sampled law flips that direction "
            f"with growing amplitude, and only the release of the row bounds it. Release "
            f"margin: the obstacle constraint is released only once the distance exceeds "
            f"d_o by it (0: the paper's rule). q3 release: the last release of the "
            f"joint-limit constraint ('—': never released or active at the end).")
    return {"sampling_periods": SummaryTable(caption, PERIOD_COLUMNS, tuple(rows), note)}


# ---------------------------------------------------------------------------- claims

_SS = "Sciavicco & Siciliano 1987"
#: The case study's numbers (Sciavicco & Siciliano 1987, "Case study"): obstacle threshold
#: d_o = 0.03 m on link 4, mechanical limit q3 <= -80 deg with a 2 deg threshold (the
#: constraint activates above -82 deg), v_max = 0.12 m/s, alpha = 1000 1/s.
D_O_M = 0.03
Q3_LIMIT_DEG = -80.0
Q3_THRESHOLD_DEG = -82.0
V_MAX_M_S = 0.12
ALPHA_PAPER = 1000.0
#: The case study's line (the tip from LINE_START_M to LINE_END_M, m) and obstacle point c
#: (m), as the scenarios give them.
LINE_START_M = (0.5598, -0.15)
LINE_END_M = (0.8, -0.2)
OBSTACLE_C_M = (0.7, -0.28)
#: Contact of link 4 with the obstacle: the modelled link is a 5 mm capsule and the
#: obstacle a 1 mm sphere (the scenarios' ``margin: 0.006``), so their surfaces touch when
#: the link's axis is 6 mm from c.
CONTACT_M = 0.006
#: "Tends to d_o": within 1 mm, the size (diameter 2 mm) of the sphere that stands for the
#: paper's point obstacle.
DISTANCE_TOL_M = 1e-3
#: "Tends to -82 deg" / "on the threshold": within 0.1 deg; turning joint 3 by 0.1 deg moves
#: the end of link 4 (0.6 m from joint 3) by 1 mm, DISTANCE_TOL_M.
JOINT_TOL_DEG = 0.1
#: The bounded tracking error of law (9) scales as ||x_d'|| / alpha (remark on law (9):
#: "the maximum tracking position error will depend directly on ||x_d'|| and inversely on
#: alpha; the steady-state error is identically zero"): v_max / alpha = 0.12 mm.
MOTION_ERROR_SCALE_M = V_MAX_M_S / ALPHA_PAPER
#: "Tracking maintained": within an order of magnitude of the unconstrained run's error.
TRACKING_RATIO = 10.0
#: A constraint whose flag changes at half or more of its samples switches at the
#: sampling rate (a period of at most 4 samples), not at the time scale of the motion
#: (the line lasts 3000 samples at 1 ms).
CHATTER_FRACTION = 0.5

_EXP = "planar_4link_clik"
_SAMPLING = "planar_4link_clik_sampling"
_OBSTACLE_OFF = "controller.constraints[0].enabled=false"
_OBSTACLE_ON = "controller.constraints[0].enabled=true"
_LIMIT_OFF = "controller.constraints[1].enabled=false"
_LIMIT_ON = "controller.constraints[1].enabled=true"


def _mm(alias, key, name):
    return Quantity(f"{name} ({alias})", "mm", lambda m: 1e3 * m[alias][key])


def _min_distance(alias):
    return _mm(alias, "min_obstacle_distance_m", "closest approach of link 4 to c")


def _final_off_threshold(alias):
    return Quantity(f"|final distance − d_o| ({alias})", "mm",
                    lambda m: 1e3 * abs(m[alias]["final_obstacle_distance_m"] - D_O_M))


def _q3_past_limit(alias):
    """max q3 − (−80°): > 0 when q3 passes its mechanical limit."""
    return Quantity(f"largest q3 − (−80°) ({alias})", "deg",
                    lambda m: m[alias]["max_q3_deg"] - Q3_LIMIT_DEG)


def _tracking_ratio(alias, free="free"):
    return Quantity(f"max tracking error, {alias} / unconstrained", "",
                    lambda m: m[alias]["max_tracking_error_m"]
                    / m[free]["max_tracking_error_m"])


def _switch_fraction(alias):
    return Quantity(f"obstacle-constraint switches per sample from its activation ({alias})",
                    "", lambda m: m[alias]["constraint_events"]["obstacle_link4"]
                    ["switch_fraction"])


def _switches(alias):
    return Quantity(f"obstacle-constraint flag changes ({alias})", "",
                    lambda m: m[alias]["constraint_events"]["obstacle_link4"]["switches"],
                    discrete=True)


_CONTACT = physical("6 mm: link 4 is a 5 mm capsule and c a 1 mm sphere (margin 0.006 in "
                    "the scenarios), so their surfaces touch at 6 mm from the link's axis")
_TENDS = physical("1 mm: the size of the 1 mm-radius sphere standing for the paper's point "
                  "obstacle c (DISTANCE_TOL_M)")
_LIMIT = document(f"{_SS}, case study: mechanical limit q3 ≤ −80° (paper convention)")
_STEADY = document(f"{_SS}, remark on law (9), carried to (23) (\"the end effector "
                   "trajectory is still tracked as in (9)\"): the error bound scales as "
                   "‖ẋ_d‖/α, here v_max/α = 0.12 m/s / 1000 1/s = 0.12 mm, and the "
                   "steady-state (ẋ_d = 0) error is identically zero; 2 s after the line "
                   "ends it must be below the error scale of the motion")
_MAINTAINED = document(f"{_SS}, case study: \"the end point tracking performance remains "
                       "satisfactory (Fig. 3)\" (run 2), \"is maintained (Fig. 3)\" (runs 3, "
                       "4); Fig. 3 draws the four runs' errors and is lost in the text, so "
                       "\"maintained\" is read as within an order of magnitude (10×) of the "
                       "unconstrained run's error")

#: The claims of Sciavicco & Siciliano 1987 (:mod:`diagrams.claims`), found by
#: ``experiment``/``variant``: ``planar_4link_clik`` (the four runs of the case study,
#: variants ``unconstrained``, ``obstacle``, ``joint_limit``, ``both``, and law (10)
#: ``obstacle_law10``, ``both_law10``), ``planar_4link_clik_sampling`` (run 4 at other
#: sample periods, see the module docstring, "Sampling") and ``xarm7_clik_sphere``. The
#: gains and thresholds of the runs are the paper's (alpha = 1000, T = 1 ms, d_o = 0.03 m,
#: 2 deg), so no claim declares a tuning range; the sampling study varies T and alpha.
CLAIMS = (
    Claim(
        key="sciavicco87.run1.collides_and_passes_limit", section=SOURCE.key,
        source=f"{_SS}, case study, first set (Figs. 3–5)",
        statement=("without constraints (law (9), α = 1000) the fourth link collides with "
                   "the obstacle and q3 exceeds −80°"),
        runs={"free": (_EXP, "unconstrained")},
        conditions=(
            Condition(_min_distance("free"), "<", 1e3 * CONTACT_M, _CONTACT),
            Condition(_q3_past_limit("free"), ">", 0.0, _LIMIT)),
        detail=lambda m: (f"max tracking error "
                          f"{1e3 * m['free']['max_tracking_error_m']:.3g} mm"),
        falsifiers=(
            Falsifier("the obstacle constraint on (run 2)", {"free": (_OBSTACLE_ON,)}),
            Falsifier("the joint-limit constraint on (run 3)", {"free": (_LIMIT_ON,)}))),
    Claim(
        key="sciavicco87.run2.distance_tends_to_threshold", section=SOURCE.key,
        source=f"{_SS}, case study, second set (Fig. 4, Fig. 5)",
        statement=("with the obstacle constraint (law (23)) the obstacle is avoided: ‖d₄‖ "
                   "goes below d_o = 0.03 m, then tends asymptotically to it; the joint "
                   "limit is still violated"),
        runs={"obs": (_EXP, "obstacle")},
        conditions=(
            Condition(_min_distance("obs"), "<", 1e3 * D_O_M,
                      document(f"{_SS}, case study: ‖d₄‖ goes below d_o = 0.03 m")),
            Condition(_min_distance("obs"), ">", 1e3 * CONTACT_M, _CONTACT),
            Condition(_final_off_threshold("obs"), "<", 1e3 * DISTANCE_TOL_M, _TENDS),
            Condition(_q3_past_limit("obs"), ">", 0.0,
                      document(f"{_SS}, case study: \"the constraint on the third joint "
                               "variable, however, is still violated (Fig. 5)\"; limit "
                               "q3 ≤ −80°"))),
        falsifiers=(
            Falsifier("the obstacle constraint off (run 1)", {"obs": (_OBSTACLE_OFF,)}),
            Falsifier("the activation threshold d_o halved to 0.015 m",
                      {"obs": ("controller.constraints[0].threshold=0.015",)}))),
    Claim(
        key="sciavicco87.run3.joint_braked_at_threshold", section=SOURCE.key,
        source=f"{_SS}, case study, third set (Figs. 3, 5)",
        statement=("with the joint-limit constraint q3 is braked against passing the limit "
                   "−80° and tends asymptotically to −82°; the end point tracking is "
                   "maintained"),
        runs={"lim": (_EXP, "joint_limit"), "free": (_EXP, "unconstrained")},
        conditions=(
            Condition(_q3_past_limit("lim"), "<", 0.0, _LIMIT),
            Condition(Quantity("|final q3 − (−82°)| (lim)", "deg",
                               lambda m: abs(m["lim"]["final_q3_deg"] - Q3_THRESHOLD_DEG)),
                      "<", JOINT_TOL_DEG,
                      physical("0.1°: moves the end of link 4 by at most 1 mm (0.6 m from "
                               "joint 3), DISTANCE_TOL_M; the paper's threshold is 2°")),
            Condition(_tracking_ratio("lim"), "<", TRACKING_RATIO, _MAINTAINED)),
        detail=lambda m: (f"max tracking error "
                          f"{1e3 * m['lim']['max_tracking_error_m']:.3g} mm"),
        falsifiers=(
            Falsifier("the joint-limit constraint off (run 1)", {"lim": (_LIMIT_OFF,)}),
            Falsifier("the activation threshold doubled to 4°",
                      {"lim": ("controller.constraints[1].threshold=4",)}))),
    Claim(
        key="sciavicco87.run4.constraints_met", section=SOURCE.key,
        source=f"{_SS}, case study, fourth set (Figs. 4, 5)",
        statement=("with both constraints q3 stays inside its limit and the obstacle "
                   "constraint is asymptotically met, without contact"),
        runs={"both": (_EXP, "both")},
        conditions=(
            Condition(_q3_past_limit("both"), "<", 0.0, _LIMIT),
            Condition(_min_distance("both"), ">", 1e3 * CONTACT_M, _CONTACT),
            Condition(_final_off_threshold("both"), "<", 1e3 * DISTANCE_TOL_M, _TENDS)),
        falsifiers=(
            Falsifier("the obstacle constraint off (run 3)", {"both": (_OBSTACLE_OFF,)}),
            Falsifier("the joint-limit constraint off (run 2)", {"both": (_LIMIT_OFF,)}))),
    Claim(
        key="sciavicco87.run4.release_follows_obstacle", section=SOURCE.key,
        source=f"{_SS}, case study, fourth set (Fig. 5)",
        statement=("with both constraints the joint-limit constraint is released as the end "
                   "point trajectory drives q3 away from the limit, due to the activation "
                   "of the obstacle constraint meanwhile; with the joint limit alone q3 "
                   "stays on its threshold"),
        runs={"both": (_EXP, "both"), "lim": (_EXP, "joint_limit")},
        conditions=(
            Condition(Quantity("joint-limit release − obstacle activation (both)", "s",
                               lambda m: m["both"]["joint_limit_release_s"]
                               - m["both"]["obstacle_activation_s"]), ">", 0.0,
                      document(f"{_SS}, case study: the release is \"due to the activation "
                               "of the obstacle constraint meanwhile\": it follows it")),
            Condition(Quantity("q3 inside its threshold after the release (both)", "deg",
                               lambda m: m["both"]["joint_limit_release_excess_deg"]),
                      ">", JOINT_TOL_DEG,
                      physical("0.1°: farther than the tolerance of 'on the threshold' "
                               "(JOINT_TOL_DEG, claim run3): the motion drives q3 away")),
            Condition(Quantity("q3 inside its threshold after the release (lim)", "deg",
                               lambda m: m["lim"]["joint_limit_release_excess_deg"]),
                      "<", JOINT_TOL_DEG,
                      physical("0.1°, JOINT_TOL_DEG: the joint-limit-only run's release "
                               "(once q3 has settled on −82°) leaves q3 on its threshold"))),
        detail=lambda m: (f"run 4: obstacle activated at {m['both']['obstacle_activation_s']:.4g}"
                          f" s, joint limit released at {m['both']['joint_limit_release_s']:.4g}"
                          f" s, final q3 {m['both']['final_q3_deg']:.4g}°; joint limit "
                          f"alone: released at {m['lim']['joint_limit_release_s']:.4g} s, "
                          f"final q3 {m['lim']['final_q3_deg']:.4g}°"),
        falsifiers=(
            Falsifier("run 4 without the obstacle constraint (it is run 3)",
                      {"both": (_OBSTACLE_OFF,)}),
            Falsifier("run 3 given the obstacle constraint (it is run 4)",
                      {"lim": (_OBSTACLE_ON,)}))),
    Claim(
        key="sciavicco87.tracking.steady_state_zero", section=SOURCE.key,
        source=f"{_SS}, remark on law (9); overall solution (law (23)); case study, Fig. 3",
        statement=("with the constraints active law (23) keeps a bounded, not null, "
                   "tracking error during the motion, and the steady-state error is zero"),
        runs={"obs": (_EXP, "obstacle"), "both": (_EXP, "both")},
        conditions=(
            Condition(_mm("obs", "final_tracking_error_m", "tracking error 2 s after the "
                          "line ends"), "<", 1e3 * MOTION_ERROR_SCALE_M, _STEADY),
            Condition(_mm("both", "final_tracking_error_m", "tracking error 2 s after the "
                          "line ends"), "<", 1e3 * MOTION_ERROR_SCALE_M, _STEADY)),
        detail=lambda m: (f"max tracking error {1e3 * m['obs']['max_tracking_error_m']:.3g} "
                          f"mm (run 2), {1e3 * m['both']['max_tracking_error_m']:.3g} mm "
                          "(run 4)"),
        falsifiers=(
            Falsifier("the feedback that drives the error to zero 1000× weaker (α = 1)",
                      {"obs": ("controller.alpha=1",), "both": ("controller.alpha=1",)}),
            Falsifier("no rest: the runs end at 2.5 s, during the constrained motion",
                      {"obs": ("duration=2.5",), "both": ("duration=2.5",)}))),
    Claim(
        key="sciavicco87.tracking.maintained_under_constraints", section=SOURCE.key,
        source=f"{_SS}, case study, second and fourth sets (Fig. 3)",
        statement=("with the obstacle constraint (alone or with the joint limit) the end "
                   "point tracking performance remains satisfactory / is maintained"),
        runs={"obs": (_EXP, "obstacle"), "both": (_EXP, "both"),
              "free": (_EXP, "unconstrained")},
        conditions=(
            Condition(_tracking_ratio("obs"), "<", TRACKING_RATIO, _MAINTAINED),
            Condition(_tracking_ratio("both"), "<", TRACKING_RATIO, _MAINTAINED)),
        detail=lambda m: (f"max tracking error {1e3 * m['obs']['max_tracking_error_m']:.3g} "
                          f"mm (run 2), {1e3 * m['both']['max_tracking_error_m']:.3g} mm "
                          f"(run 4), {1e3 * m['free']['max_tracking_error_m']:.3g} mm "
                          "(run 1); at αT = 1 most of it is the constraint's switching "
                          "(see the sampling claim)"),
        falsifiers=(
            Falsifier("the feedback 1000× weaker (α = 1)",
                      {"obs": ("controller.alpha=1",), "both": ("controller.alpha=1",)}),)),
    Claim(
        key="sciavicco87.law10.obstacle_held", section=SOURCE.key,
        source=f"{_SS}, law (10) applied to the extended system (spec: 'meets all "
               "constraints exactly')",
        statement=("law (10) on the extended system keeps the obstacle distance at d_o all "
                   "along, with a tracking error far below that of law (9)"),
        runs={"l10": (_EXP, "obstacle_law10")},
        conditions=(
            Condition(Quantity("d_o − closest approach (l10)", "mm",
                               lambda m: 1e3 * (D_O_M - m["l10"]["min_obstacle_distance_m"])),
                      "<", 1e3 * DISTANCE_TOL_M, _TENDS),
            Condition(_mm("l10", "max_tracking_error_m", "max tracking error"), "<",
                      1e3 * MOTION_ERROR_SCALE_M,
                      document(f"{_SS}, remark on law (9): its error scale v_max/α = "
                               "0.12 mm; law (10) adds the feedforward ẋ_d, so it must "
                               "stay below it"))),
        falsifiers=(
            Falsifier("law (23) (the transpose) instead of law (10)",
                      {"l10": ("controller.law=transpose",)}),
            Falsifier("the obstacle constraint off", {"l10": (_OBSTACLE_OFF,)}))),
    Claim(
        key="sciavicco87.law10.both_held", section=SOURCE.key,
        source=f"{_SS}, law (10) applied to the extended system (spec: 'meets all "
               "constraints exactly')",
        statement=("law (10) on the extended system holds q3 on −82° and the obstacle "
                   "distance at d_o all along"),
        runs={"b10": (_EXP, "both_law10")},
        conditions=(
            Condition(Quantity("|max q3 − (−82°)| (b10)", "deg",
                               lambda m: abs(m["b10"]["max_q3_deg"] - Q3_THRESHOLD_DEG)),
                      "<", JOINT_TOL_DEG,
                      physical("0.1°, JOINT_TOL_DEG (1 mm at the end of link 4)")),
            Condition(Quantity("d_o − closest approach (b10)", "mm",
                               lambda m: 1e3 * (D_O_M - m["b10"]["min_obstacle_distance_m"])),
                      "<", 1e3 * DISTANCE_TOL_M, _TENDS)),
        falsifiers=(
            Falsifier("law (23) (the transpose) instead of law (10)",
                      {"b10": ("controller.law=transpose",)}),
            Falsifier("the joint-limit constraint off", {"b10": (_LIMIT_OFF,)}))),
    Claim(
        key="sciavicco87.xarm7.sphere_avoided", section=SOURCE.key,
        source=f"{_SS}, task augmentation with convex obstacles in 3-D (spheres)",
        statement=("the same obstacle constraint keeps a spatial arm's forearm out of a "
                   "sphere its unconstrained motion passes through, without losing the "
                   "tool path"),
        runs={"free": ("xarm7_clik_sphere", "unconstrained"),
              "kept": ("xarm7_clik_sphere", "constrained")},
        conditions=(
            Condition(_mm("free", "min_obstacle_distance_m", "signed distance forearm–sphere"),
                      "<", 0.0, physical("0: a negative signed distance is penetration")),
            Condition(Quantity("threshold − closest approach (kept)", "mm",
                               lambda m: 1e3 * (0.03 - m["kept"]["min_obstacle_distance_m"])),
                      "<", 1e3 * DISTANCE_TOL_M,
                      physical("1 mm of the 3 cm threshold (DISTANCE_TOL_M)")),
            Condition(_mm("kept", "max_tracking_error_m", "max tracking error"), "<", 0.1,
                      physical("0.1 mm: the tool path of 0.3 m kept to 3e-4 of its length "
                               "(law (10) with feedforward)"))),
        falsifiers=(
            Falsifier("both obstacle constraints off",
                      {"kept": (_OBSTACLE_OFF, "controller.constraints[1].enabled=false")}),)),
    Claim(
        key="sciavicco87.sampling.chattering_is_alpha_T", section=SOURCE.key,
        source=(f"{_SS}, case study (T = 1 ms, α = 1000: \"the optimal choice of the "
                "feedback gain as the inverse of the sampling time\") and activation rule "
                "(\"overall solution\"); measured here"),
        statement=("the obstacle constraint switching on and off at the sampling rate is a "
                   "property of the discretisation at αT = 1 (dead-beat on the constraint "
                   "row), not of the law: at αT = 1 it happens at every T from 0.25 to "
                   "2 ms, with α = 1000 at T ≤ 0.5 ms (αT ≤ 0.5) the constraint is "
                   "activated once and stays active"),
        runs={"T0p25_aT1": (_SAMPLING, "T0p25ms_aT1"), "T0p5_aT1": (_SAMPLING, "T0p5ms_aT1"),
              "T1": (_SAMPLING, "T1ms"), "T2_aT1": (_SAMPLING, "T2ms_aT1"),
              "T0p25_a1000": (_SAMPLING, "T0p25ms_a1000"),
              "T0p5_a1000": (_SAMPLING, "T0p5ms_a1000")},
        conditions=tuple(
            Condition(_switch_fraction(a), ">=", CHATTER_FRACTION,
                      physical("0.5: the flag changes at least every other sample (a "
                               "period of at most 4 samples), the sampling rate; the line "
                               "lasts 12000 to 1500 samples"))
            for a in ("T0p25_aT1", "T0p5_aT1", "T1", "T2_aT1")) + tuple(
            Condition(_switches(a), "<=", 2,
                      document(f"{_SS}, overall solution: a constraint is activated when "
                               "its threshold is violated and released when its error "
                               "becomes negative: one activation, at most one release"))
            for a in ("T0p25_a1000", "T0p5_a1000")),
        detail=lambda m: "; ".join(
            f"{a}: {m[a]['constraint_events']['obstacle_link4']['switches']} switches, "
            f"max error {1e3 * m[a]['max_tracking_error_m']:.3g} mm"
            for a in ("T0p25_aT1", "T0p5_aT1", "T1", "T2_aT1", "T0p25_a1000", "T0p5_a1000")),
        falsifiers=(
            Falsifier("αT = 1 → 0.5 at T = 0.5 ms (α = 2000 → 1000)",
                      {"T0p5_aT1": ("controller.alpha=1000",)}),
            Falsifier("αT = 0.5 → 1 at T = 0.5 ms (α = 1000 → 2000)",
                      {"T0p5_a1000": ("controller.alpha=2000",)}))),
    Claim(
        key="sciavicco87.sampling.release_margin_keeps_switching", section=SOURCE.key,
        source=(f"{_SS}, activation rule (\"overall solution\") and case study (T = 1 ms, "
                "α = 1000); beyond the paper: a release margin the paper does not have, "
                "measured here"),
        statement=("the switching at αT = 1 is not a want of hysteresis: with the obstacle "
                   "constraint released only 3 mm beyond d_o (25× the tip's motion in one "
                   "sample, v_max T = 0.12 mm) it still switches at the sampling rate, "
                   "because with its row active the sampled law's step gain (largest "
                   "eigenvalue of T α J_e W J_eᵀ) exceeds 2: the row's error flips sign "
                   "with growing amplitude until it leaves the band; link 4 stays clear of "
                   "the obstacle"),
        runs={"rm": (_SAMPLING, "T1ms_release_margin")},
        conditions=(
            Condition(_switch_fraction("rm"), ">=", CHATTER_FRACTION,
                      physical("0.5: the flag changes at least every other sample (as the "
                               "sampling claim)")),
            Condition(Quantity("step gain at the obstacle constraint's activation (rm)", "",
                               lambda m: m["rm"]["step_gain_at_activation"]), ">", 2.0,
                      physical("2: the one-sample error map I − T α J_e J_eᵀ W then has an "
                               "eigenvalue below −1 (a flip that grows); below 2 every "
                               "direction contracts")),
            Condition(_min_distance("rm"), ">", 1e3 * CONTACT_M, _CONTACT)),
        detail=lambda m: (f"{m['rm']['constraint_events']['obstacle_link4']['switches']} "
                          f"switches with a {1e3 * m['rm']['obstacle_release_margin_m']:g} mm "
                          f"release margin; step gain {m['rm']['step_gain_at_activation']:.3g}"
                          f" (task rows alone {m['rm']['task_step_gain_at_activation']:.3g})"),
        falsifiers=(
            Falsifier("αT = 1 → 0.5 with the margin kept (α = 1000 → 500): step gain below 2",
                      {"rm": ("controller.alpha=500",)}),)),
)
