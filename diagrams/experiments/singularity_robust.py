"""Inverse differential kinematics through singularities (Chiaverini, Sciavicco & Siciliano).

Config ``!DifferentialIk``; loop :func:`build_differential_ik_comparison`: one straight-line
task trajectory (:class:`systems.trajectories.CartesianLine`, from the start pose of
``initial.q`` to ``command.position``/``command.rpy``) fed to one closed-loop
inverse-kinematics integrator per strategy
(:class:`systems.differential_ik.ClosedLoopInverseKinematics`, each with its own
:mod:`systems.inverses` strategy), all in one diagram and one simulation, so every strategy
sees exactly the same reference. With a Meshcat, the arm is drawn at the joints of one of
them (``show``).

Metrics (``strategies``: one row per strategy)
    ``max_joint_speed`` (rad/s, largest ``|q̇_i|``), ``rms_tracking_error`` and
    ``max_tracking_error`` (m: the position part of the task error ``p_d − p``),
    ``max_orientation_error`` (rad, the norm of the orientation part, full tasks),
    ``final_tracking_error`` (m), ``max_joint_velocity_jump`` (rad/s: the largest
    ``‖q̇_k − q̇_{k−1}‖_∞`` between consecutive samples), ``max_damping``, ``min_sigma_min``
    and ``mean_step_cost_us`` (µs: wall time of one strategy evaluation, timed after the run
    on the logged configurations, :data:`COST_SAMPLES` of them), and ``status``
    (``ok`` or ``diverged``: joint speeds beyond :data:`SPEED_LIMIT`).
    Also ``min_abs_q_singular_deg`` per strategy when the scenario names the singular joint
    (``singular_joint``): how close each run came to it.
"""

import dataclasses as dc
import time
from typing import List, Optional

import numpy as np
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
)
from diagrams.robots import RobotSource, make_controller_model
from systems.differential_ik import ClosedLoopInverseKinematics
from systems.inverses import STRATEGIES, make_strategy
from systems.kinematics import ORIENTATION_ERRORS, TASK_ROWS, jacobian, task_rows
from systems.trajectories import TIME_LAWS, CartesianLine

SOURCE = SourceDocument(
    "singularity_robust",
    "Chiaverini, Sciavicco & Siciliano: inverse kinematics through singularities",
    "S. Chiaverini, L. Sciavicco and B. Siciliano, \u201cControl of robotic systems through "
    "singularities\u201d: Jacobian transpose, pseudoinverse and damped least-squares "
    "inverse differential kinematics, with variable and selective damping.")

#: A run whose joint speeds exceed this (rad/s) is stopped as diverged (the plain
#: pseudoinverse at an exact singularity), so it ends with a status, not an overflow.
SPEED_LIMIT = 1e4
#: Logged configurations on which the cost of one strategy evaluation is timed.
COST_SAMPLES = 200
#: The most strategies one comparison runs (each is an integrator of its own).
MAX_STRATEGIES = 32

#: Config fields → strategy parameters (with the unit conversion of angles in degrees).
_PARAMETER_OF = {"K": "K", "rcond": "rcond", "damping": "damping", "w0": "w0",
                 "damping_max": "damping_max", "epsilon": "epsilon", "joint": "joint",
                 "border_deg": "border", "use_sine": "use_sine"}


@dc.dataclass
class Strategy:
    """One inverse strategy of the comparison (``kind``: a name of
    :data:`systems.inverses.STRATEGIES`), with the parameters that kind takes: ``K``
    (transpose gain), ``rcond`` (pseudoinverse rank tolerance), ``damping`` (λ of ``dls``,
    or the constant λ of ``dls_selective``), ``w0`` and ``damping_max`` (manipulability
    threshold and λ₀), ``epsilon`` (σ_min threshold; for ``dls_region`` the threshold on
    the joint estimate σ̂ = |θ|, rad), ``joint`` (index of the singular joint, 0-based),
    ``border_deg`` (half-width of the singular region, degrees), ``use_sine`` (σ̂ =
    |sin θ|). ``label`` names its row (default: ``kind``)."""

    kind: str = "pseudoinverse"
    label: str = ""
    K: Optional[float] = None
    rcond: Optional[float] = None
    damping: Optional[float] = None
    w0: Optional[float] = None
    damping_max: Optional[float] = None
    epsilon: Optional[float] = None
    joint: Optional[int] = None
    border_deg: Optional[float] = None
    use_sine: Optional[bool] = None

    def name(self) -> str:
        return self.label or self.kind

    def parameters(self) -> dict:
        """The strategy's keyword parameters (SI units)."""
        out = {}
        for field, parameter in _PARAMETER_OF.items():
            value = getattr(self, field)
            if value is not None:
                out[parameter] = np.deg2rad(value) if field == "border_deg" else value
        return out


@dc.dataclass
class TrajectoryTiming:
    """Timing of the straight-line reference: it starts at ``start_time`` (s), lasts
    ``duration`` (s) and follows ``time_law`` (``quintic`` or ``linear``)."""

    duration: float = 4.0
    start_time: float = 0.5
    time_law: str = "quintic"


@dc.dataclass
class DifferentialIk:
    """Inverse differential kinematics compared strategy by strategy (``!DifferentialIk``).

    Each strategy drives its own closed-loop inverse-kinematics integrator
    ``q̇ = J⁻¹(v_d + K e)`` (the transpose: ``q̇ = Jᵀ K_t e``) along the same reference.
    ``task`` (rows), ``orientation_error`` (kind), ``K`` (CLIK gain, 1/s), ``period`` (s,
    the discrete CLIK sample; 0 = continuous), ``trajectory`` (timing), ``strategies`` (the
    list compared), ``singular_joint`` (index of the joint whose zero is the singularity of
    interest, e.g. 4 for the PUMA's θ5; -1 = none), ``show`` (the label drawn in an
    animation; default the first).
    """

    strategies: List[Strategy] = dc.field(default_factory=lambda: [Strategy()])
    task: str = "full"
    orientation_error: str = "angle_axis"
    K: float = 50.0
    period: float = 0.001
    trajectory: TrajectoryTiming = dc.field(default_factory=TrajectoryTiming)
    singular_joint: int = -1
    show: str = ""

    def validate(self) -> None:
        if not 1 <= len(self.strategies) <= MAX_STRATEGIES:
            fail("strategies", f"1 to {MAX_STRATEGIES} strategies", len(self.strategies))
        labels = [s.name() for s in self.strategies]
        for i, s in enumerate(self.strategies):
            check_choice(f"strategies[{i}].kind", s.kind, STRATEGIES)
            allowed = set(STRATEGIES[s.kind]._fields)
            for field, parameter in _PARAMETER_OF.items():
                if getattr(s, field) is not None and parameter not in allowed:
                    fail(f"strategies[{i}].{field}",
                         f"no value: {s.kind} takes {sorted(allowed)}", getattr(s, field))
            if labels.count(s.name()) > 1:
                fail(f"strategies[{i}].label", "a label no other strategy has", s.name())
            if not s.name().replace("_", "").replace("-", "").replace(".", "").isalnum():
                fail(f"strategies[{i}].label", "letters, digits, '_', '-' or '.'", s.name())
        check_choice("task", self.task, TASK_ROWS)
        check_choice("orientation_error", self.orientation_error, ORIENTATION_ERRORS)
        if not (np.isfinite(self.K) and self.K > 0):
            fail("K", "a gain > 0 (1/s)", self.K)
        check_period("period", self.period, allow_zero=True)
        t = self.trajectory
        if not (np.isfinite(t.duration) and t.duration > 0):
            fail("trajectory.duration", "a time > 0 s", t.duration)
        if not (np.isfinite(t.start_time) and t.start_time >= 0):
            fail("trajectory.start_time", "a time >= 0 s", t.start_time)
        check_choice("trajectory.time_law", t.time_law, TIME_LAWS)
        if self.show and self.show not in labels:
            fail("show", f"one of the strategy labels {labels}", self.show)
        if self.singular_joint < -1:
            fail("singular_joint", "a joint index >= 0 (or -1 for none)", self.singular_joint)
        self.make_strategies()  # the strategies' own checks of their parameters

    def make_strategies(self) -> list:
        """The strategy objects, in order (parameter errors name their field)."""
        out = []
        for i, s in enumerate(self.strategies):
            fields = {p: f for f, p in _PARAMETER_OF.items()}
            with fields_of(f"controller.strategies[{i}]", fields):
                out.append(make_strategy(s.kind, **s.parameters()))
        return out


CONFIG = DifferentialIk


@dc.dataclass(kw_only=True)
class DifferentialIkBuilt(KinematicBuilt):
    """The comparison diagram: the reference poses, the integrators by label, and the
    strategies (the plant is the model used for kinematics; it is not simulated)."""

    X_0: RigidTransform
    X_1: RigidTransform
    end_effector: str
    task: object
    labels: List[str]
    strategies: list
    integrators: dict
    period: float
    singular_joint: int
    shown: str

    def shown_positions(self, result):
        """The joints of the strategy drawn in an animation (``show``)."""
        q = result[f"{self.shown}.q"]
        return q.t, q.data


def end_pose(scenario) -> RigidTransform:
    """The trajectory's end: ``command.position`` (m) and ``command.rpy`` (deg)."""
    cmd = scenario.command
    if not cmd.position:
        raise ScenarioError("command.position", "this controller needs the end position of "
                                                "the line (m)")
    if cmd.q or cmd.configuration:
        raise ScenarioError("command", "a differential-IK scenario takes 'position' and "
                                       "'rpy' (the end pose), not a joint target")
    R = RotationMatrix(RollPitchYaw(np.deg2rad(cmd.rpy))) if cmd.rpy else RotationMatrix()
    return RigidTransform(R, np.asarray(cmd.position, float))


def build_differential_ik_comparison(
    robot: RobotSource,
    end_effector: str,
    q0,
    X_1: RigidTransform,
    strategies,
    labels=None,
    *,
    task="full",
    K=50.0,
    orientation_error: str = "angle_axis",
    period: float = 0.001,
    duration: float = 4.0,
    start_time: float = 0.5,
    time_law: str = "quintic",
    singular_joint: int = -1,
    meshcat=None,
    show: int = 0,
) -> DifferentialIkBuilt:
    """One straight-line reference from the pose at ``q0`` to ``X_1``, tracked by one CLIK
    integrator per strategy (``strategies``: :mod:`systems.inverses` objects; ``labels``:
    their names, default the strategies' ``name``).

    Loggers per label ``L``: ``L.q``, ``L.qdot``, ``L.task_error``, ``L.damping``,
    ``L.sigma_min`` (sampled every ``period``, or every step when continuous); and
    ``desired_pose``. With ``meshcat``, the arm is drawn at the joints of strategy ``show``.
    """
    model = make_controller_model(robot, end_effector=end_effector)
    plant, ctx = model.plant, model.plant.CreateDefaultContext()
    q0 = np.asarray(q0, float)
    plant.SetPositions(ctx, q0)
    X_0 = plant.GetFrameByName(end_effector).CalcPoseInWorld(ctx)
    labels = list(labels) if labels is not None else [s.name for s in strategies]
    builder = DiagramBuilder()
    line = builder.AddSystem(CartesianLine(X_0, X_1, duration, start_time, time_law))
    line.set_name("reference")
    integrators = {}
    for label, strategy in zip(labels, strategies):
        clik = builder.AddSystem(ClosedLoopInverseKinematics(
            model.plant, model.context, end_effector, strategy, task=task, K=K,
            orientation_error=orientation_error, period=period, q0=q0))
        clik.set_name(f"clik_{label}")
        builder.Connect(line.GetOutputPort("desired_pose"), clik.GetInputPort("desired_pose"))
        builder.Connect(line.GetOutputPort("desired_twist"), clik.GetInputPort("desired_twist"))
        for port in ("q", "qdot", "task_error", "damping", "sigma_min"):
            add_logger(builder, clik.GetOutputPort(port), f"{label}.{port}", period)
        integrators[label] = clik
    add_logger(builder, line.GetOutputPort("desired_pose"), "desired_pose", period)
    scene_graph = None
    if meshcat is not None:
        scene_graph = add_kinematic_view(
            builder, robot, integrators[labels[show]].GetOutputPort("q"), meshcat)
    diagram = builder.Build()
    diagram.set_name("differential_ik_comparison")
    return DifferentialIkBuilt(
        diagram=diagram, plant=plant, scene_graph=scene_graph, robot=model.robot,
        controller=line, model=model, x0=np.concatenate([q0, np.zeros(plant.num_velocities())]),
        X_0=X_0, X_1=X_1, end_effector=end_effector, task=task, labels=labels,
        strategies=list(strategies), integrators=integrators, period=period,
        singular_joint=singular_joint, shown=labels[show], source=robot)


def build(scenario, meshcat=None) -> DifferentialIkBuilt:
    c = scenario.controller
    source = scenario.robot.source()
    model = make_controller_model(source)
    robot = model.robot
    ee = end_effector_name(scenario, robot)
    x0 = initial_state(scenario, model.plant, robot)
    n = model.plant.num_positions()
    if c.singular_joint >= n:
        fail("singular_joint", f"a joint index < {n} (or -1)", c.singular_joint)
    strategies = c.make_strategies()
    labels = [s.name() for s in c.strategies]
    with fields_of("controller", {"rows": "task", "orientation_error": "orientation_error"}):
        return build_differential_ik_comparison(
            source, ee, x0[:n], end_pose(scenario), strategies, labels, task=c.task, K=c.K,
            orientation_error=c.orientation_error, period=c.period,
            duration=c.trajectory.duration, start_time=c.trajectory.start_time,
            time_law=c.trajectory.time_law, singular_joint=c.singular_joint,
            meshcat=meshcat, show=labels.index(c.show) if c.show else 0)


# --------------------------------------------------------------------------- metrics


def _position_rows(task) -> list:
    """Indices, within the task error, of its position rows."""
    return [i for i, r in enumerate(task_rows(task)) if r >= 3]


def _orientation_rows(task) -> list:
    return [i for i, r in enumerate(task_rows(task)) if r < 3]


def step_cost_us(built: DifferentialIkBuilt, label: str, strategy, q_samples) -> float:
    """Mean wall time (µs) of one ``strategy.solve`` on the Jacobians at ``q_samples``."""
    plant, frame = built.plant, built.plant.GetFrameByName(built.end_effector)
    ctx = plant.CreateDefaultContext()
    rows = task_rows(built.task)
    other = plant.CreateDefaultContext()

    def jacobian_at(q):
        plant.SetPositions(other, q)
        return jacobian(plant, other, frame, rows)

    problems = []
    for q in q_samples:
        plant.SetPositions(ctx, q)
        problems.append((jacobian(plant, ctx, frame, rows), np.ones(len(rows)), q))
    start = time.perf_counter()
    for J, xdot, q in problems:
        strategy.solve(J, xdot, q, jacobian_at)
    return 1e6 * (time.perf_counter() - start) / max(len(problems), 1)


def strategy_metrics(built: DifferentialIkBuilt, result, label: str, strategy) -> dict:
    q = result[f"{label}.q"].data
    qdot = result[f"{label}.qdot"].data
    e = result[f"{label}.task_error"].data
    pos = np.linalg.norm(e[:, _position_rows(built.task)], axis=1)
    out = {
        "max_joint_speed": float(np.max(np.abs(qdot))),
        "rms_tracking_error": float(np.sqrt(np.mean(pos ** 2))),
        "max_tracking_error": float(np.max(pos)),
        "final_tracking_error": float(pos[-1]),
    }
    if _orientation_rows(built.task):
        out["max_orientation_error"] = float(np.max(np.linalg.norm(
            e[:, _orientation_rows(built.task)], axis=1)))
    jumps = np.max(np.abs(np.diff(qdot, axis=0)), axis=1) if len(qdot) > 1 else np.zeros(1)
    out["max_joint_velocity_jump"] = float(np.max(jumps))
    out["max_damping"] = float(np.max(result[f"{label}.damping"].data))
    out["min_sigma_min"] = float(np.min(result[f"{label}.sigma_min"].data))
    if built.singular_joint >= 0:
        out["min_abs_q_singular_deg"] = float(np.rad2deg(np.min(np.abs(
            q[:, built.singular_joint]))))
    picks = np.linspace(0, len(q) - 1, min(COST_SAMPLES, len(q))).astype(int)
    out["mean_step_cost_us"] = step_cost_us(built, label, strategy, q[picks])
    out["status"] = "ok" if out["max_joint_speed"] < SPEED_LIMIT else "diverged"
    return out


def metrics(scenario, built: DifferentialIkBuilt, result) -> dict:
    table = {label: strategy_metrics(built, result, label, strategy)
             for label, strategy in zip(built.labels, built.strategies)}
    return {"strategies": table, "period_s": built.period,
            "trajectory_length_m": float(np.linalg.norm(built.X_1.translation()
                                                        - built.X_0.translation()))}


# --------------------------------------------------------------------------- figures


def figures(scenario, built: DifferentialIkBuilt, result) -> dict:
    fig, axes = plots.figure(3, 1, width=9.0, height=8.0, sharex=True, layout="constrained")
    for label in built.labels:
        qdot = result[f"{label}.qdot"]
        e = result[f"{label}.task_error"]
        pos = np.linalg.norm(e.data[:, _position_rows(built.task)], axis=1)
        axes[0, 0].semilogy(qdot.t, np.maximum(np.max(np.abs(qdot.data), axis=1), 1e-6),
                            label=label)
        axes[1, 0].semilogy(e.t, np.maximum(pos, 1e-12), label=label)
        if built.singular_joint >= 0:
            q = result[f"{label}.q"]
            axes[2, 0].plot(q.t, np.rad2deg(q.data[:, built.singular_joint]), label=label)
        else:
            axes[2, 0].plot(result[f"{label}.damping"].t,
                            result[f"{label}.damping"].data[:, 0], label=label)
    axes[0, 0].set(ylabel=r"$\max_i |\dot q_i|$ (rad/s)",
                   title=f"{scenario.name}: joint speeds and tracking error per strategy")
    axes[1, 0].set(ylabel=r"$\|p_d - p\|$ (m)")
    if built.singular_joint >= 0:
        axes[2, 0].set(ylabel=f"$q_{{{built.singular_joint + 1}}}$ (deg)")
    else:
        axes[2, 0].set(ylabel=r"damping $\lambda$")
    axes[2, 0].set_xlabel("time $t$ (s)")
    axes[0, 0].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return {"strategies": fig}


# ---------------------------------------------------------------------------- claims

#: The undamped strategies; every other one of the comparison is "damped" in the claims.
UNDAMPED = ("pseudoinverse", "pseudoinverse_rows")
#: Bound (m) on the tracking error of every damped strategy through the singularity:
#: the damped schemes give up accuracy only along the degenerate direction, and the CLIK
#: feedback recovers it once past the singularity.
DAMPED_ERROR_BOUND_M = 0.01


def _ratio(a, b) -> float:
    return a / max(b, 1e-300)


def _rows(m):
    return m.get("strategies", {}) if m else {}


def claims(runs) -> list:
    """Claim rows of the singularity-robust inverse comparison (experiment ``*_ik``,
    variants ``through_wrist``, ``near_wrist``, ``outside_workspace``)."""
    rows = []
    for arm in ("puma_ik", "ur5_ik"):
        through = _rows(runs.metrics(arm, "through_wrist"))
        who = "PUMA 560" if arm == "puma_ik" else "UR5"
        plain = through.get("pseudoinverse")
        damped = {k: v for k, v in through.items()
                  if k not in UNDAMPED and not k.startswith("transpose")}
        if plain and damped:
            worst = max(v["max_joint_speed"] for v in damped.values())
            ratio = plain["max_joint_speed"] / worst
            rows.append(claim_row(
                SOURCE.key, f"{who}, through the wrist singularity",
                "the pseudoinverse is exact but its joint rates blow up at the singularity; "
                "every damped inverse keeps them bounded (≥ 10× smaller)",
                f"peak joint speed {plain['max_joint_speed']:.3g} rad/s (pseudoinverse) vs "
                f"at most {worst:.3g} rad/s (damped): ratio {ratio:.3g}", ratio >= 10,
                condition="peak speed ratio ≥ 10", margin=f"×{ratio / 10:.3g}"))
            err = max(v["max_tracking_error"] for v in damped.values())
            rows.append(claim_row(
                SOURCE.key, f"{who}, through the wrist singularity",
                f"damping costs accuracy only near the singularity: every damped inverse "
                f"tracks within {DAMPED_ERROR_BOUND_M * 1e3:g} mm",
                f"largest tracking error of the damped inverses {err * 1e3:.3g} mm",
                err < DAMPED_ERROR_BOUND_M,
                condition=f"error < {DAMPED_ERROR_BOUND_M * 1e3:g} mm",
                margin=f"{(DAMPED_ERROR_BOUND_M - err) * 1e3:.3g} mm"))
        modified = through.get("modified_pseudoinverse")
        if plain and modified:
            rows.append(claim_row(
                SOURCE.key, f"{who}, eqs. (18)-(20)",
                "the singular-region modification removes the pseudoinverse's jump in "
                "joint velocities at the singularity",
                f"largest jump between samples {modified['max_joint_velocity_jump']:.3g} "
                f"rad/s vs {plain['max_joint_velocity_jump']:.3g} (pseudoinverse)",
                modified["max_joint_velocity_jump"] < plain["max_joint_velocity_jump"],
                condition="modified jump < pseudoinverse jump",
                margin="×{:.3g}".format(_ratio(plain["max_joint_velocity_jump"],
                                                modified["max_joint_velocity_jump"]))))
        near = _rows(runs.metrics(arm, "near_wrist"))
        if near.get("pseudoinverse") and near.get("dls"):
            p, d = near["pseudoinverse"], near["dls"]
            rows.append(claim_row(
                SOURCE.key, f"{who}, near the wrist singularity (eqs. 21-24)",
                "near a singularity DLS trades tracking accuracy for bounded joint rates",
                f"pseudoinverse {p['max_joint_speed']:.3g} rad/s, "
                f"{p['max_tracking_error'] * 1e3:.3g} mm; DLS {d['max_joint_speed']:.3g} "
                f"rad/s, {d['max_tracking_error'] * 1e3:.3g} mm",
                d["max_joint_speed"] < p["max_joint_speed"]
                and d["max_tracking_error"] > p["max_tracking_error"],
                condition="DLS slower and less accurate than the pseudoinverse",
                margin=f"speed ×{_ratio(p['max_joint_speed'], d['max_joint_speed']):.3g}, "
                       f"error ×{_ratio(d['max_tracking_error'], p['max_tracking_error']):.3g}"))
        outside = _rows(runs.metrics(arm, "outside_workspace"))
        if outside.get("pseudoinverse") and outside.get("dls"):
            p, d = outside["pseudoinverse"], outside["dls"]
            rows.append(claim_row(
                SOURCE.key, f"{who}, target outside the workspace",
                "with the target out of reach the pseudoinverse's rates grow without bound "
                "at the boundary while DLS stays bounded",
                f"peak joint speed {p['max_joint_speed']:.3g} rad/s (pseudoinverse) vs "
                f"{d['max_joint_speed']:.3g} (DLS)",
                p["max_joint_speed"] >= 10 * d["max_joint_speed"],
                condition="peak speed ratio ≥ 10",
                margin=f"×{p['max_joint_speed'] / d['max_joint_speed'] / 10:.3g}"))
    return rows
