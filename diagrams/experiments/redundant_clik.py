"""Closed-loop inverse kinematics for redundant arms with task augmentation
(Sciavicco & Siciliano 1987).

Config ``!ConstrainedClik``; loop :func:`build_constrained_clik`: a straight-line task
reference (:class:`systems.trajectories.CartesianLine`, trapezoidal speed) tracked by the
extended-Jacobian CLIK block (:class:`systems.redundant_clik.RedundantClik`), whose
obstacle-avoidance and joint-limit constraints (:mod:`systems.constraints`) are activated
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
    and release times, s), ``min_distance_m`` per obstacle constraint, ``max_joint_speed``
    and ``status``.
"""

import dataclasses as dc
from typing import List, Optional

import numpy as np
from pydrake.geometry import Box, Capsule, Cylinder, Sphere
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.systems.framework import DiagramBuilder

from diagrams import plots
from diagrams.builders import KinematicBuilt, add_kinematic_view, add_logger
from diagrams.errors import ScenarioError, fields_of
from diagrams.experiments.common import (
    SourceDocument,
    check_choice,
    check_period,
    claim_row,
    end_effector_name,
    fail,
    initial_state,
    joint_convention,
)
from diagrams.robots import RobotSource, add_robot_plant, make_controller_model
from systems.constraints import (
    JointLimit,
    ObstacleAvoidance,
    ProximityModel,
    add_obstacle,
)
from systems.kinematics import ORIENTATION_ERRORS, TASK_ROWS
from systems.redundant_clik import LAWS, RedundantClik
from systems.trajectories import TIME_LAWS, CartesianLine, trapezoid_accel_fraction

SOURCE = SourceDocument(
    "redundant_clik",
    "Sciavicco & Siciliano 1987: CLIK for redundant arms with obstacle and joint-limit "
    "constraints",
    "L. Sciavicco and B. Siciliano, \u201cA dynamic solution to the inverse kinematic "
    "problem for redundant manipulators\u201d, Proc. IEEE International Conference on "
    "Robotics and Automation, Raleigh, 1987.")

SHAPES = ("sphere", "box", "capsule", "cylinder")
CONSTRAINT_KINDS = ("obstacle", "joint_limit")
SIDES = ("upper", "lower")
#: The most obstacles (and constraint tasks) one scenario has.
MAX_TASKS = 32


@dc.dataclass
class ObstacleConfig:
    """A convex obstacle fixed in the world: ``shape`` (``sphere``: ``radius``; ``box``:
    ``size`` (3); ``capsule``/``cylinder``: ``radius``, ``length``), its ``position`` (m)
    and orientation ``rpy`` (deg)."""

    name: str = "obstacle"
    shape: str = "sphere"
    radius: float = 0.01
    length: float = 0.0
    size: List[float] = dc.field(default_factory=list)
    position: List[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.0])
    rpy: List[float] = dc.field(default_factory=list)

    def drake_shape(self):
        if self.shape == "sphere":
            return Sphere(self.radius)
        if self.shape == "box":
            return Box(*self.size)
        if self.shape == "capsule":
            return Capsule(self.radius, self.length)
        return Cylinder(self.radius, self.length)

    def pose(self) -> RigidTransform:
        R = RotationMatrix(RollPitchYaw(np.deg2rad(self.rpy))) if self.rpy else RotationMatrix()
        return RigidTransform(R, np.asarray(self.position, float))


@dc.dataclass
class ConstraintConfig:
    """One constraint task. ``kind: obstacle``: keep body ``link`` at least ``threshold``
    m from ``obstacle`` (error ``form``: ``linear`` d_o − ‖d‖ or ``quadratic``
    ½(d_o² − dᵀd), eqs. 13–15; ``margin`` m added to the geometric distance, e.g. the
    radii of a thin link capsule and a small obstacle sphere to measure from the link's
    axis to the obstacle's centre). ``kind: joint_limit``: joint ``joint`` (0-based) stays
    ``threshold`` deg inside its ``limit_deg`` on ``side`` (``upper``/``lower``), both in
    the robot convention ``convention`` (empty: the model's angles), eqs. 17–19.
    ``gain`` weighs the constraint's row; ``enabled: false`` only monitors it (metrics)."""

    kind: str = "obstacle"
    name: str = ""
    link: str = ""
    obstacle: str = ""
    threshold: float = 0.03
    form: str = "linear"
    margin: float = 0.0
    joint: int = -1
    limit_deg: float = 0.0
    side: str = "upper"
    convention: str = ""
    gain: float = 1.0
    enabled: bool = True

    def label(self) -> str:
        if self.name:
            return self.name
        if self.kind == "obstacle":
            return f"obstacle:{self.link}:{self.obstacle}"
        return f"joint_limit:{self.joint}:{self.side}"


@dc.dataclass
class LineTiming:
    """Timing of the straight-line reference: ``duration`` (s) from ``start_time`` (s),
    ``time_law`` (``trapezoidal``: constant acceleration, cruise at ``peak_speed`` m/s,
    deceleration; ``quintic``; ``linear``)."""

    duration: float = 3.0
    start_time: float = 0.0
    time_law: str = "trapezoidal"
    peak_speed: float = 0.12


@dc.dataclass
class ConstrainedClik:
    """Closed-loop inverse kinematics of a redundant arm with constraint tasks
    (``!ConstrainedClik``).

    ``law``: ``transpose`` (eq. 23, ``q̇ = α J_eᵀ W e_e``), ``pseudoinverse`` (law (10) on
    the extended system) or ``null_space`` (``q̇ = J†(ẋ_d + K e) + (I − J†J) z``, the
    constraints' distance gradients in the null space); ``alpha`` (1/s, paper: 1000 =
    1/T_s), ``K`` (the gain of the other laws; default 1/period), ``period`` (s, paper:
    1 ms), ``task`` rows, ``constraints``, ``obstacles``, ``priority`` (constraint names,
    highest first; default their order), ``trajectory``, ``report_convention`` and
    ``watch_joint`` (the joint reported in metrics and figures, in that convention).
    """

    law: str = "transpose"
    alpha: float = 1000.0
    K: Optional[float] = None
    task: str = "xy"
    orientation_error: str = "angle_axis"
    period: float = 0.001
    constraints: List[ConstraintConfig] = dc.field(default_factory=list)
    obstacles: List[ObstacleConfig] = dc.field(default_factory=list)
    priority: List[str] = dc.field(default_factory=list)
    trajectory: LineTiming = dc.field(default_factory=LineTiming)
    report_convention: str = ""
    watch_joint: int = -1

    def validate(self) -> None:
        check_choice("law", self.law, LAWS)
        check_choice("task", self.task, TASK_ROWS)
        check_choice("orientation_error", self.orientation_error, ORIENTATION_ERRORS)
        if not (np.isfinite(self.alpha) and self.alpha > 0):
            fail("alpha", "a gain > 0 (1/s)", self.alpha)
        if self.K is not None and not (np.isfinite(self.K) and self.K > 0):
            fail("K", "a gain > 0 (1/s) or null", self.K)
        check_period("period", self.period, allow_zero=False)
        for field in ("obstacles", "constraints", "priority"):
            if len(getattr(self, field)) > MAX_TASKS:
                fail(field, f"at most {MAX_TASKS} entries", len(getattr(self, field)))
        if self.watch_joint < -1:
            fail("watch_joint", "a joint index >= 0 (or -1 for none)", self.watch_joint)
        names = [o.name for o in self.obstacles]
        for i, o in enumerate(self.obstacles):
            where = f"obstacles[{i}]"
            check_choice(f"{where}.shape", o.shape, SHAPES)
            if names.count(o.name) > 1 or not o.name:
                fail(f"{where}.name", "a unique, non-empty name", o.name)
            if o.shape == "box":
                if len(o.size) != 3 or not all(np.isfinite(s) and s > 0 for s in o.size):
                    fail(f"{where}.size", "3 lengths > 0 (m)", o.size)
            elif not (np.isfinite(o.radius) and o.radius > 0):
                fail(f"{where}.radius", "a radius > 0 (m)", o.radius)
            if o.shape in ("capsule", "cylinder") and not (np.isfinite(o.length) and o.length > 0):
                fail(f"{where}.length", "a length > 0 (m)", o.length)
            if len(o.position) != 3 or not all(np.isfinite(o.position)):
                fail(f"{where}.position", "3 finite values (m)", o.position)
            if o.rpy and (len(o.rpy) != 3 or not all(np.isfinite(o.rpy))):
                fail(f"{where}.rpy", "3 finite angles (deg)", o.rpy)
        labels = [c.label() for c in self.constraints]
        for i, c in enumerate(self.constraints):
            where = f"constraints[{i}]"
            check_choice(f"{where}.kind", c.kind, CONSTRAINT_KINDS)
            if labels.count(c.label()) > 1:
                fail(f"{where}.name", "a name no other constraint has", c.label())
            if not (np.isfinite(c.threshold) and c.threshold > 0):
                fail(f"{where}.threshold", "a threshold > 0", c.threshold)
            if not (np.isfinite(c.gain) and c.gain > 0):
                fail(f"{where}.gain", "a gain > 0", c.gain)
            if c.kind == "obstacle":
                if c.obstacle not in names:
                    fail(f"{where}.obstacle", f"one of the obstacles {names}", c.obstacle)
                if not c.link:
                    fail(f"{where}.link", "the name of a body of the robot", c.link)
                check_choice(f"{where}.form", c.form, ("linear", "quadratic"))
                if not (np.isfinite(c.margin) and c.margin >= 0):
                    fail(f"{where}.margin", "a margin >= 0 (m)", c.margin)
            else:
                if c.joint < 0:
                    fail(f"{where}.joint", "a joint index >= 0", c.joint)
                check_choice(f"{where}.side", c.side, SIDES)
        for i, name in enumerate(self.priority):
            if name not in labels:
                fail(f"priority[{i}]", f"one of the constraint names {labels}", name)
        t = self.trajectory
        if not (np.isfinite(t.duration) and t.duration > 0):
            fail("trajectory.duration", "a time > 0 s", t.duration)
        if not (np.isfinite(t.start_time) and t.start_time >= 0):
            fail("trajectory.start_time", "a time >= 0 s", t.start_time)
        check_choice("trajectory.time_law", t.time_law, TIME_LAWS)
        if t.time_law == "trapezoidal" and not (np.isfinite(t.peak_speed) and t.peak_speed > 0):
            fail("trajectory.peak_speed", "a speed > 0 (m/s)", t.peak_speed)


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


def _proximity(source: RobotSource, obstacles) -> Optional[ProximityModel]:
    """A plant + SceneGraph of the robot with the obstacles, for distance queries."""
    if not obstacles:
        return None
    builder = DiagramBuilder()
    plant, scene_graph, _ = add_robot_plant(builder, source)
    ids = {o.name: add_obstacle(plant, scene_graph, o.name, o.drake_shape(), o.pose())
           for o in obstacles}
    return ProximityModel(builder.Build(), plant, scene_graph, ids)


def _constraint(c, index, proximity, robot, n):
    where = f"controller.constraints[{index}]"
    with fields_of(where):
        if c.kind == "obstacle":
            return ObstacleAvoidance(proximity, c.link, c.obstacle, c.threshold, form=c.form,
                                     gain=c.gain, margin=c.margin, name=c.label())
        if c.joint >= n:
            raise ScenarioError(f"{where}.joint", f"expected a joint index < {n}, got {c.joint}")
        limit, side, threshold = np.deg2rad(c.limit_deg), c.side, np.deg2rad(c.threshold)
        if c.convention:
            convention = joint_convention(robot, c.convention, f"{where}.convention")
            limit = float(convention.to_model(
                np.where(np.arange(n) == c.joint, limit, 0.0))[c.joint])
            if convention.sign[c.joint] < 0:
                side = "lower" if side == "upper" else "upper"
        return JointLimit(c.joint, limit, side=side, threshold=threshold, gain=c.gain,
                          name=c.label())


def build_constrained_clik(scenario, meshcat=None) -> ConstrainedClikBuilt:
    """The loop of a ``!ConstrainedClik`` scenario (see the module docstring)."""
    c = scenario.controller
    source = scenario.robot.source()
    model = make_controller_model(source)
    plant, robot = model.plant, model.robot
    ee = end_effector_name(scenario, robot)
    n = plant.num_positions()
    q0 = initial_state(scenario, plant, robot)[:n]
    proximity = _proximity(source, c.obstacles)
    made = [_constraint(k, i, proximity, robot, n) for i, k in enumerate(c.constraints)]
    enabled = [m for m, k in zip(made, c.constraints) if k.enabled]
    monitored = [m for m, k in zip(made, c.constraints) if not k.enabled]
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q0)
    X_0 = plant.GetFrameByName(ee).CalcPoseInWorld(ctx)
    cmd = scenario.command
    if not cmd.position:
        raise ScenarioError("command.position", "this controller needs the end point of the "
                                                "line (m)")
    R = RotationMatrix(RollPitchYaw(np.deg2rad(cmd.rpy))) if cmd.rpy else X_0.rotation()
    X_1 = RigidTransform(R, np.asarray(cmd.position, float))
    t = c.trajectory
    extra = {}
    if t.time_law == "trapezoidal":
        length = float(np.linalg.norm(X_1.translation() - X_0.translation()))
        with fields_of("controller.trajectory", {"peak_speed": "peak_speed",
                                                  "duration": "duration"}):
            extra["accel_fraction"] = trapezoid_accel_fraction(length, t.duration, t.peak_speed)
    builder = DiagramBuilder()
    line = builder.AddSystem(CartesianLine(X_0, X_1, t.duration, t.start_time, t.time_law,
                                           **extra))
    line.set_name("reference")
    priority = list(c.priority) or None
    with fields_of("controller", {"rows": "task"}):
        clik = builder.AddSystem(RedundantClik(
            model.plant, model.context, ee, enabled, task=c.task, law=c.law, alpha=c.alpha,
            K=c.K, orientation_error=c.orientation_error, period=c.period, q0=q0,
            priority=priority))
    clik.set_name("controller")
    builder.Connect(line.GetOutputPort("desired_pose"), clik.GetInputPort("desired_pose"))
    builder.Connect(line.GetOutputPort("desired_twist"), clik.GetInputPort("desired_twist"))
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
        scene_extras=[(o.name, o.drake_shape(), o.pose()) for o in c.obstacles])


def build(scenario, meshcat=None) -> ConstrainedClikBuilt:
    return build_constrained_clik(scenario, meshcat)


# --------------------------------------------------------------------------- metrics


def _reported_q(built, q):
    return built.convention.from_model(q) if built.convention is not None else q


def constraint_events(t, active, labels, period: float) -> dict:
    """Activation and release of each constraint from its logged 0/1 flag.

    The discrete rule (activate at e > 0, release at e < 0) makes a constraint held on its
    threshold switch at the sample rate; switches closer than two samples are one
    *episode*. Per constraint: ``episodes``, ``activated_s`` and ``released_s`` (the first
    and last time of each episode), ``switches`` (raw flag changes), ``active_time_s`` and
    ``active_at_end``.
    """
    out = {}
    for j, label in enumerate(labels):
        flag = active[:, j] > 0.5
        on_times = t[flag]
        episodes = []
        if on_times.size:
            gaps = np.nonzero(np.diff(on_times) > 2.5 * period)[0]
            starts = np.concatenate([[0], gaps + 1])
            ends = np.concatenate([gaps, [on_times.size - 1]])
            episodes = [(float(on_times[a]), float(on_times[b])) for a, b in zip(starts, ends)]
        at_end = bool(flag[-1])
        out[label] = {
            "episodes": len(episodes),
            "activated_s": [e[0] for e in episodes],
            "released_s": [e[1] + period for e in episodes[:len(episodes) - at_end]],
            "switches": int(np.count_nonzero(np.diff(flag.astype(int)))),
            "active_time_s": float(np.count_nonzero(flag) * period),
            "active_at_end": at_end,
        }
    return out


def distances_along(built, constraint, q) -> np.ndarray:
    """The constraint's quantity (distance or joint margin) at every logged ``q``."""
    return np.array([constraint.evaluate(qk).quantity for qk in q])


def metrics(scenario, built: ConstrainedClikBuilt, result) -> dict:
    t = result["q"].t
    q = result["q"].data
    e = result["task_error"].data
    err = np.linalg.norm(e, axis=1)
    out = {"max_tracking_error_m": float(np.max(err)),
           "final_tracking_error_m": float(err[-1]),
           "max_joint_speed": float(np.max(np.abs(result["qdot"].data)))}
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
    if built.labels:
        out["constraint_events"] = constraint_events(t, result["active"].data, built.labels,
                                                     built.period)
    return out


# --------------------------------------------------------------------------- figures


def figures(scenario, built: ConstrainedClikBuilt, result) -> dict:
    """The paper's Figs. 3-5: end-point tracking error, obstacle distance, watched joint."""
    t = result["q"].t
    q = result["q"].data
    rows = 2 + (built.watch_joint >= 0)
    fig, axes = plots.figure(rows, 1, width=6.4, height=2.4 * rows, sharex=True)
    axes[0, 0].plot(t, 1e3 * np.linalg.norm(result["task_error"].data, axis=1))
    axes[0, 0].set(ylabel="tracking error (mm)", title=scenario.name)
    for c in built.constraints + built.monitored:
        if isinstance(c, ObstacleAvoidance):
            axes[1, 0].plot(t, distances_along(built, c, q), label=c.name)
            axes[1, 0].axhline(c.threshold, color="k", ls="--", lw=0.8)
    axes[1, 0].set(ylabel="distance (m)")
    if any(isinstance(c, ObstacleAvoidance) for c in built.constraints + built.monitored):
        axes[1, 0].legend(fontsize=7)
    if built.watch_joint >= 0:
        qw = np.rad2deg(_reported_q(built, q)[:, built.watch_joint])
        axes[2, 0].plot(t, qw)
        axes[2, 0].set(ylabel=f"$q_{{{built.watch_joint + 1}}}$ (deg)")
    axes[-1, 0].set_xlabel("time $t$ (s)")
    return {"clik": fig}


# ---------------------------------------------------------------------------- claims

#: Tolerances of the case-study claims (the issue's acceptance figures).
DISTANCE_TOL_M = 1e-3
JOINT_TOL_DEG = 0.1


def claims(runs) -> list:
    """Claim rows of the four-link case study (experiment ``planar_4link_clik``)."""
    rows = []

    def row(reference, claim, measured, holds, condition, margin):
        rows.append(claim_row(SOURCE.key, f"Sciavicco & Siciliano 1987, {reference}", claim,
                              measured, holds, condition=condition, margin=margin))

    exp = "planar_4link_clik"
    free = runs.metrics(exp, "unconstrained")
    if free:
        row("Fig. 3, unconstrained",
            "without constraints link 4 collides with the obstacle and q3 passes −80°",
            f"closest approach {1e3 * free['min_obstacle_distance_m']:.3g} mm, "
            f"max q3 {free['max_q3_deg']:.4g}°",
            free["min_obstacle_distance_m"] < DISTANCE_TOL_M and free["max_q3_deg"] > -80,
            "min distance < 1 mm and max q3 > −80°",
            f"{1e3 * (DISTANCE_TOL_M - free['min_obstacle_distance_m']):.3g} mm, "
            f"{free['max_q3_deg'] + 80:.3g}°")
    obstacle = runs.metrics(exp, "obstacle")
    if obstacle:
        d_min, d_end = obstacle["min_obstacle_distance_m"], obstacle["final_obstacle_distance_m"]
        row("Fig. 4, obstacle constraint, law (23)",
            "the distance dips below d_o = 0.03 m, then tends to it without contact",
            f"min {1e3 * d_min:.3g} mm, final {1e3 * d_end:.4g} mm, tracking error "
            f"{1e3 * obstacle['max_tracking_error_m']:.3g} mm",
            0 < d_min < 0.03 and abs(d_end - 0.03) < DISTANCE_TOL_M,
            "0 < min < 30 mm and |final − 30 mm| < 1 mm",
            f"{1e3 * min(d_min, 0.03 - d_min):.3g} mm, "
            f"{1e3 * (DISTANCE_TOL_M - abs(d_end - 0.03)):.3g} mm")
    obstacle10 = runs.metrics(exp, "obstacle_law10")
    if obstacle10:
        row("law (10) on the extended system, obstacle",
            "the pseudoinverse-like law keeps the distance at d_o all along",
            f"min {1e3 * obstacle10['min_obstacle_distance_m']:.4g} mm, tracking error "
            f"{1e3 * obstacle10['max_tracking_error_m']:.3g} mm",
            obstacle10["min_obstacle_distance_m"] >= 0.03 - DISTANCE_TOL_M
            and obstacle10["max_tracking_error_m"] < 1e-3,
            "min distance ≥ 29 mm and tracking error < 1 mm",
            f"{1e3 * (obstacle10['min_obstacle_distance_m'] - 0.03 + DISTANCE_TOL_M):.3g} mm, "
            f"{1e3 * (1e-3 - obstacle10['max_tracking_error_m']):.3g} mm")
    limit = runs.metrics(exp, "joint_limit")
    if limit:
        row("Fig. 5, joint-limit constraint",
            "q3 is braked before −80° and tends to −82°; tracking error ≤ 2 mm",
            f"max q3 {limit['max_q3_deg']:.4g}°, final {limit['final_q3_deg']:.4g}°, "
            f"tracking error {1e3 * limit['max_tracking_error_m']:.3g} mm",
            limit["max_q3_deg"] <= -80 and abs(limit["final_q3_deg"] + 82) < JOINT_TOL_DEG
            and limit["max_tracking_error_m"] <= 2e-3,
            "max q3 ≤ −80°, |final q3 + 82°| < 0.1°, error ≤ 2 mm",
            f"{-80 - limit['max_q3_deg']:.3g}°, "
            f"{JOINT_TOL_DEG - abs(limit['final_q3_deg'] + 82):.3g}°, "
            f"{1e3 * (2e-3 - limit['max_tracking_error_m']):.3g} mm")
    both = runs.metrics(exp, "both")
    if both:
        events = both.get("constraint_events", {})
        released = any(v["released_s"] and not v["active_at_end"]
                       for k, v in events.items() if k.startswith("joint"))
        d_end = both["final_obstacle_distance_m"]
        row("both constraints, law (23)",
            "q3 stays below −80°, the obstacle distance tends to d_o without contact and the "
            "joint-limit constraint is released during the run",
            f"max q3 {both['max_q3_deg']:.4g}°, final distance {1e3 * d_end:.4g} mm, "
            f"joint limit released: {released}, tracking error "
            f"{1e3 * both['max_tracking_error_m']:.3g} mm",
            both["max_q3_deg"] <= -80 and abs(d_end - 0.03) < DISTANCE_TOL_M
            and both["min_obstacle_distance_m"] > 0 and released,
            "max q3 ≤ −80°, |final d − 30 mm| < 1 mm, min d > 0, released",
            f"{-80 - both['max_q3_deg']:.3g}°, "
            f"{1e3 * (DISTANCE_TOL_M - abs(d_end - 0.03)):.3g} mm, "
            f"{1e3 * both['min_obstacle_distance_m']:.3g} mm")
    both10 = runs.metrics(exp, "both_law10")
    if both10:
        row("law (10) on the extended system, both constraints",
            "both constraints hold all along",
            f"max q3 {both10['max_q3_deg']:.4g}°, min distance "
            f"{1e3 * both10['min_obstacle_distance_m']:.4g} mm",
            both10["max_q3_deg"] <= -80 + JOINT_TOL_DEG
            and both10["min_obstacle_distance_m"] >= 0.03 - DISTANCE_TOL_M,
            "max q3 ≤ −79.9°, min distance ≥ 29 mm",
            f"{-80 + JOINT_TOL_DEG - both10['max_q3_deg']:.3g}°, "
            f"{1e3 * (both10['min_obstacle_distance_m'] - 0.03 + DISTANCE_TOL_M):.3g} mm")
    free3d = runs.metrics("xarm7_clik_sphere", "unconstrained")
    kept3d = runs.metrics("xarm7_clik_sphere", "constrained")
    if free3d and kept3d:
        row("task augmentation on a spatial arm (xArm7, SceneGraph distances)",
            "the same obstacle constraint keeps a spatial arm's link out of a sphere its "
            "unconstrained motion passes through, without losing the tool path",
            f"closest approach {1e3 * free3d['min_obstacle_distance_m']:.3g} mm "
            f"unconstrained, {1e3 * kept3d['min_obstacle_distance_m']:.3g} mm constrained; "
            f"tracking error {1e3 * kept3d['max_tracking_error_m']:.3g} mm",
            free3d["min_obstacle_distance_m"] < 0
            and kept3d["min_obstacle_distance_m"] >= 0.03 - DISTANCE_TOL_M
            and kept3d["max_tracking_error_m"] < 1e-3,
            "unconstrained min < 0; constrained min ≥ 29 mm, error < 1 mm",
            f"{-1e3 * free3d['min_obstacle_distance_m']:.3g} mm, "
            f"{1e3 * (kept3d['min_obstacle_distance_m'] - 0.03 + DISTANCE_TOL_M):.3g} mm")
    return rows
