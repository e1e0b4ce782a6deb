"""Inverse differential kinematics through singularities (Chiaverini, Sciavicco & Siciliano).

Config ``!DifferentialIk``; loop :func:`build_differential_ik_comparison`: one straight-line
task trajectory (:class:`systems.common.trajectories.CartesianLine`, from the start pose of
``initial.q`` to ``command.position``/``command.rpy``) fed to one closed-loop
inverse-kinematics integrator per strategy, each with its own :mod:`systems.singularity_robust.kernels`
strategy, all in one diagram and one simulation, so every strategy sees exactly the same
reference. Sampled (``period > 0``, every shipped comparison) the integrators are one
block, :class:`systems.singularity_robust.blocks.ClosedLoopInverseKinematicsBank`, which updates
every strategy in one periodic event (the reference read once per sample, one pose and
Jacobian evaluation per configuration, the whole state written once) and logs, bit for
bit, what one :class:`systems.singularity_robust.blocks.ClosedLoopInverseKinematics` per strategy
logs (``tests/test_strategy_bank.py``); continuous (``period = 0``, from Python) it is
one such block per strategy. With a Meshcat, the arm is drawn at the joints of one of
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
    (``singular_joint``): how close each run came to it; and ``max_rate_residual_away``
    (every strategy but the transpose, :func:`rate_residual_away`): the largest task-space
    residual ``‖J q̇ − ẋ‖`` of the rate it returned, relative to the largest ``‖ẋ‖``, over
    the samples whose singular joint is at least :data:`AWAY_DEG` from 0 (0 for an exact
    inverse, up to rounding; ``λ²/(σ² + λ²)`` along a damped direction).

Task (:func:`task`): every damped strategy (all of them when none is damped) keeps its
rates bounded and ends within 1 cm of the line's end; a line ending outside the workspace
is not achieved. ``period`` must be > 0 (:class:`DifferentialIk`).
"""

import dataclasses as dc
import time
from typing import List

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.systems.framework import DiagramBuilder

from diagrams import plots
from diagrams.builders import (
    KinematicBuilt,
    add_command_inputs,
    add_kinematic_view,
    add_logger,
    add_split_logger,
)
from diagrams.claims import Claim, Condition, Falsifier, Quantity, Tuning, noise, physical
from diagrams.errors import ScenarioError, fields_of
from diagrams.experiments.common import (
    SourceDocument,
    end_effector_name,
    fail,
    initial_state,
    verdict,
)
from diagrams.robots import Robot, describe_robot, make_controller_model
from systems.singularity_robust.blocks import (
    ClikParams,
    ClosedLoopInverseKinematics,
    ClosedLoopInverseKinematicsBank,
)
from systems.singularity_robust.kernels import StrategyParams
from systems.common.kinematics import jacobian, task_rows
from systems.common.trajectories import TIME_LAWS, CartesianLine
from systems.common.validation import ParameterError, one_of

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
#: A sample is "away from the singular region" for ``max_rate_residual_away`` when the
#: singular joint (``singular_joint``) is at least this far from 0 (degrees): the half-width
#: of the singular region of the shipped modified pseudoinverse (``border_deg: 10``, the
#: region of eqs. 18-20).
AWAY_DEG = 10.0
#: The most strategies one comparison runs (each is an integrator of its own).
MAX_STRATEGIES = 32

@dc.dataclass(frozen=True)
class TrajectoryTiming:
    """Timing of the straight-line reference, checked on construction: it starts at
    ``start_time`` (s, >= 0), lasts ``duration`` (s, > 0) and follows ``time_law``
    (:data:`systems.common.trajectories.TIME_LAWS`: ``quintic``, ``linear``, …)."""

    duration: float = 4.0
    start_time: float = 0.5
    time_law: str = "quintic"

    def __post_init__(self):
        if not (np.isfinite(self.duration) and self.duration > 0):
            raise ParameterError("duration", f"expected a time > 0 s, got {self.duration!r}")
        if not (np.isfinite(self.start_time) and self.start_time >= 0):
            raise ParameterError("start_time", f"expected a time >= 0 s, got "
                                               f"{self.start_time!r}")
        one_of("time_law", self.time_law, TIME_LAWS)


@dc.dataclass(frozen=True)
class DifferentialIk(ClikParams):
    """Inverse differential kinematics compared strategy by strategy (``!DifferentialIk``).

    Each strategy drives its own closed-loop inverse-kinematics integrator
    ``q̇ = J⁻¹(v_d + K e)`` (the transpose: ``q̇ = Jᵀ K_t e``) along the same reference.
    The CLIK law's record (:class:`systems.singularity_robust.blocks.ClikParams`:
    ``task`` (rows), ``orientation_error`` (kind), ``K`` (CLIK gain, 1/s, default here
    50), ``period`` (s, the discrete CLIK sample, default here 0.001; > 0 here: the
    strategies share one simulation, and a continuous one would end at the first strategy
    that blows up; from Python, :func:`build_differential_ik_comparison` still takes 0)),
    checked on construction, and what is not the block's: ``strategies`` (the list
    compared, 1 to :data:`MAX_STRATEGIES` entries with distinct labels, each a
    :class:`systems.singularity_robust.kernels.StrategyParams`), ``trajectory`` (the
    line's :class:`TrajectoryTiming`), ``singular_joint`` (index of the joint whose zero
    is the singularity of interest, e.g. 4 for the PUMA's θ5; -1 = none), ``show`` (the
    label drawn in an animation; default the first).
    """

    K: float = 50.0
    period: float = 0.001
    strategies: List[StrategyParams] = dc.field(default_factory=lambda: [StrategyParams()])
    trajectory: TrajectoryTiming = dc.field(default_factory=TrajectoryTiming)
    singular_joint: int = -1
    show: str = ""

    def __post_init__(self):
        super().__post_init__()
        if self.period == 0:
            raise ParameterError(
                "period", "expected a sample period > 0 s (e.g. 0.001): the strategies share "
                "one simulation, and a continuous one ends at the first strategy whose rate "
                f"blows up (sampled, that strategy is marked diverged), got {self.period!r}")
        if not 1 <= len(self.strategies) <= MAX_STRATEGIES:
            raise ParameterError("strategies", f"expected 1 to {MAX_STRATEGIES} strategies, "
                                               f"got {len(self.strategies)}")
        labels = self.labels()
        for i, label in enumerate(labels):
            if label in labels[:i]:
                raise ParameterError(f"strategies[{i}].label", f"expected a label no other "
                                                               f"strategy has, got {label!r}")
        if self.show and self.show not in labels:
            raise ParameterError("show", f"expected one of the strategy labels {labels}, got "
                                         f"{self.show!r}")
        if self.singular_joint < -1:
            raise ParameterError("singular_joint", f"expected a joint index >= 0 (or -1 for "
                                                   f"none), got {self.singular_joint!r}")

    def labels(self) -> List[str]:
        """The strategies' labels, in order."""
        return [s.name() for s in self.strategies]

    def validate(self) -> None:
        """Nothing more: the records checked their fields when they were made."""


CONFIG = DifferentialIk


@dc.dataclass(kw_only=True)
class DifferentialIkBuilt(KinematicBuilt):
    """The comparison diagram: the reference poses, the strategies' block (the bank of a
    sampled comparison, the integrators by label of a continuous one), and the
    strategies (the plant is the model used for kinematics; it is not simulated)."""

    X_0: RigidTransform
    X_1: RigidTransform
    end_effector: str
    task: object
    labels: List[str]
    strategies: list
    #: the per-strategy blocks by label (a continuous comparison, ``period = 0``; empty
    #: when sampled, where ``bank`` holds every strategy)
    integrators: dict
    #: the :class:`systems.singularity_robust.blocks.ClosedLoopInverseKinematicsBank` of a sampled
    #: comparison (``period > 0``), else ``None``
    bank: object
    period: float
    singular_joint: int
    shown: str
    #: the CLIK error gain ``K`` (m×m, 1/s) of every integrator
    K: np.ndarray = None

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
    robot: Robot,
    end_effector: str,
    q0,
    X_1: RigidTransform,
    params: ClikParams,
    strategies,
    timing: TrajectoryTiming = TrajectoryTiming(),
    *,
    singular_joint: int = -1,
    show: int = 0,
    meshcat=None,
    export_command: bool = False,
) -> DifferentialIkBuilt:
    """One straight-line reference (``timing``) from the pose at ``q0`` to ``X_1``, tracked
    by one CLIK integrator per strategy (``strategies``: records,
    :class:`systems.singularity_robust.kernels.StrategyParams`, labelled by their
    :meth:`~systems.singularity_robust.kernels.StrategyParams.name`) under the CLIK law's
    record ``params`` (a :class:`~systems.singularity_robust.blocks.ClikParams`, e.g. a
    scenario's :class:`DifferentialIk`), both passed as they are to the block.

    Loggers per label ``L``: ``L.q``, ``L.qdot``, ``L.task_error``, ``L.damping``,
    ``L.sigma_min`` (sampled every ``params.period``, or every step when continuous); and
    ``desired_pose``. With ``meshcat``, the arm is drawn at the joints of strategy ``show``
    (an index). ``singular_joint``: as :class:`DifferentialIk`'s (-1: none).

    ``export_command=True``: the line is left out of the diagram, which takes the reference
    on two input ports instead, ``desired_pose`` (the 12-vector of
    :func:`systems.common.kinematics.pose_vector`) and ``desired_twist``
    (``[ω; v]``, 6), each feeding every strategy's integrator; the line (a trajectory, so
    no fixed value reproduces the run) is kept as ``built.command_source``, whose ports of
    the same names wired to those inputs give the same run.
    """
    # read and checked once for every plant (with its meshes when the arm is drawn)
    robot = describe_robot(robot, read_meshes=meshcat is not None)
    model = make_controller_model(robot, end_effector=end_effector)
    plant, ctx = model.plant, model.plant.CreateDefaultContext()
    q0 = np.asarray(q0, float)
    plant.SetPositions(ctx, q0)
    X_0 = plant.GetFrameByName(end_effector).CalcPoseInWorld(ctx)
    strategies = list(strategies)
    labels = [s.name() for s in strategies]
    period = params.period
    builder = DiagramBuilder()
    line = CartesianLine(X_0, X_1, timing.duration, timing.start_time, timing.time_law)
    line.set_name("reference")
    reference = add_command_inputs(builder, line, ("desired_pose", "desired_twist"),
                                   export_command)
    integrators, bank = {}, None
    if period > 0:
        # every strategy in one block, sampled in one event (one reference read, one SVD
        # per strategy and sample); its ports are named "<label>.<signal>"
        bank = builder.AddSystem(ClosedLoopInverseKinematicsBank(
            model.plant, model.context, end_effector, strategies, params, q0=q0))
        bank.set_name("clik_bank")
        blocks = [(bank, f"{label}.") for label in labels]
        made = list(bank.strategies)
    else:
        made = []
        for label, strategy in zip(labels, strategies):
            clik = builder.AddSystem(ClosedLoopInverseKinematics(
                model.plant, model.context, end_effector, strategy, params, q0=q0))
            clik.set_name(f"clik_{label}")
            integrators[label] = clik
            made.append(clik.law.strategy)
        blocks = [(integrators[label], "") for label in labels]
    for block in dict.fromkeys(block for block, _ in blocks):
        builder.Connect(reference["desired_pose"], block.GetInputPort("desired_pose"))
        builder.Connect(reference["desired_twist"], block.GetInputPort("desired_twist"))
    logged = ("q", "qdot", "task_error", "damping", "sigma_min")
    if bank is not None:
        # one logger of the bank's state stands for the 5 per strategy (the same records
        # under the same names, diagrams.simulation.logged_signals); the ports are
        # exported as the per-signal loggers export theirs
        add_split_logger(builder, bank.GetOutputPort("state"), bank.signal_columns(logged),
                         "strategy_signals", period)
        for label in labels:
            for port in logged:
                builder.ExportOutput(bank.GetOutputPort(f"{label}.{port}"), f"{label}.{port}")
    else:
        for label, (block, prefix) in zip(labels, blocks):
            for port in logged:
                add_logger(builder, block.GetOutputPort(prefix + port), f"{label}.{port}",
                           period)
    add_logger(builder, reference["desired_pose"], "desired_pose", period)
    scene_graph = None
    if meshcat is not None:
        block, prefix = blocks[show]
        scene_graph = add_kinematic_view(builder, robot, block.GetOutputPort(prefix + "q"),
                                         meshcat)
    diagram = builder.Build()
    diagram.set_name("differential_ik_comparison")
    return DifferentialIkBuilt(
        diagram=diagram, plant=plant, scene_graph=scene_graph, robot=model.robot,
        controller=line, model=model, x0=np.concatenate([q0, np.zeros(plant.num_velocities())]),
        X_0=X_0, X_1=X_1, end_effector=end_effector, task=params.task, labels=labels,
        strategies=made, integrators=integrators, bank=bank, period=period,
        singular_joint=singular_joint, shown=labels[show], source=robot,
        K=params.gain_matrix(), command_source=line if export_command else None)


def build(scenario, meshcat=None, *, export_command: bool = False) -> DifferentialIkBuilt:
    """The comparison loop of a ``!DifferentialIk`` scenario; ``export_command``: see
    :func:`build_differential_ik_comparison` (inputs ``desired_pose``, ``desired_twist``)."""
    c = scenario.controller
    source = describe_robot(scenario.robot.source(), read_meshes=meshcat is not None)
    model = make_controller_model(source)
    robot = model.robot
    ee = end_effector_name(scenario, robot)
    x0 = initial_state(scenario, model.plant, robot)
    n = model.plant.num_positions()
    if c.singular_joint >= n:
        fail("singular_joint", f"a joint index < {n} (or -1)", c.singular_joint)
    with fields_of("controller"):
        return build_differential_ik_comparison(
            source, ee, x0[:n], end_pose(scenario), c, c.strategies, c.trajectory,
            singular_joint=c.singular_joint,
            show=c.labels().index(c.show) if c.show else 0, meshcat=meshcat,
            export_command=export_command)


# --------------------------------------------------------------------------- metrics


def position_rows(task) -> list:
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


def rate_residual_away(built: DifferentialIkBuilt, result, label: str,
                       away_deg: float = AWAY_DEG):
    """How exactly strategy ``label`` realised its task rate away from the singular region:
    ``max_k ‖J(q_k) q̇_k − ẋ_k‖ / max_k ‖ẋ_k‖`` over the logged samples ``k`` whose singular
    joint is at least ``away_deg`` from 0, where ``ẋ_k = v_d(t_k) + K e_k`` is the vector
    the strategy inverted at that sample (the reference's twist rows, the logged task error,
    the CLIK gain ``K``) and ``q̇_k`` the rate it returned. Dimensionless (task rows mix
    rad/s and m/s: the ratio is to the largest commanded rate of those samples).

    With a sampled CLIK (``period`` T > 0) a logger's value at ``t`` is the one held since
    the sample at ``t − T`` (Drake publishes before the discrete update due at the same
    time), so the reference is evaluated at ``max(t − T, 0)``. ``None`` for the transpose
    (it does not invert ``J``), without a singular joint, or with no sample away."""
    strategy = built.strategies[built.labels.index(label)]
    if getattr(strategy, "uses_error_gain", False) or built.singular_joint < 0:
        return None
    q, qdot = result[f"{label}.q"], result[f"{label}.qdot"]
    e = result[f"{label}.task_error"].data
    plant, frame = built.plant, built.plant.GetFrameByName(built.end_effector)
    ctx = plant.CreateDefaultContext()
    rows = list(task_rows(built.task))
    away = np.deg2rad(away_deg)
    residual, rate = [], []
    for t, q_k, qdot_k, e_k in zip(q.t, q.data, qdot.data, e):
        if abs(q_k[built.singular_joint]) < away or not (
                np.all(np.isfinite(q_k)) and np.all(np.isfinite(qdot_k))):
            continue
        plant.SetPositions(ctx, q_k)
        J = jacobian(plant, ctx, frame, rows)
        twist = built.controller.evaluate(max(t - built.period, 0.0))[12:18]
        xdot = built.K @ e_k + twist[rows]
        residual.append(float(np.linalg.norm(J @ qdot_k - xdot)))
        rate.append(float(np.linalg.norm(xdot)))
    if not rate or max(rate) == 0.0:
        return None
    return max(residual) / max(rate)


def strategy_metrics(built: DifferentialIkBuilt, result, label: str, strategy) -> dict:
    q = result[f"{label}.q"].data
    qdot = result[f"{label}.qdot"].data
    e = result[f"{label}.task_error"].data
    pos = np.linalg.norm(e[:, position_rows(built.task)], axis=1)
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
    residual = rate_residual_away(built, result, label)
    if residual is not None:
        out["max_rate_residual_away"] = residual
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


#: The strategy kinds that do not damp the inverse: the comparison's task is judged on the
#: others (the documents' robust inverses), or on every row when there are none.
_UNDAMPED_KINDS = ("pseudoinverse", "pseudoinverse_rows", "transpose")


def task(scenario, built: DifferentialIkBuilt, result, metrics) -> str:
    """Achieved when every damped strategy of the comparison (every strategy when there is
    none: :data:`_UNDAMPED_KINDS`) kept its joint rates bounded (below
    :data:`SPEED_LIMIT`) and ended within :data:`DAMPED_ERROR_BOUND_M` (1 cm, 1 % of the
    arms' reach) of the line's end. The pseudoinverse blowing up at a singularity is what
    the comparison shows, not a failure of its task; a line ending outside the workspace
    is not achieved by any strategy."""
    kinds = {s.name(): s.kind for s in scenario.controller.strategies}
    rows = metrics["strategies"]
    judged = [k for k in rows if kinds.get(k) not in _UNDAMPED_KINDS] or list(rows)
    failures = []
    diverged = [k for k in judged if rows[k]["status"] != "ok"]
    if diverged:
        failures.append(f"joint rates over {SPEED_LIMIT:g} rad/s: {', '.join(diverged)}")
    off = {k: rows[k]["final_tracking_error"] for k in judged
           if not rows[k]["final_tracking_error"] <= DAMPED_ERROR_BOUND_M}
    if off:
        worst = max(off, key=off.get)
        failures.append(f"{len(off)} of {len(judged)} strategies end more than "
                        f"{1e3 * DAMPED_ERROR_BOUND_M:g} mm from the line's end (up to "
                        f"{1e3 * off[worst]:.4g} mm, {worst}; the line is "
                        f"{metrics['trajectory_length_m']:.3g} m long)")
    return verdict(failures)


# --------------------------------------------------------------------------- figures


#: Units of the strategy table's columns whose name carries none
#: (:func:`diagrams.experiments.metric_unit`). The arms' joints are revolute. The task
#: Jacobian of a ``full`` task maps joint rates (rad/s) to a linear (m/s) and an angular
#: (rad/s) velocity, so its singular values and the DLS damping λ (added to them,
#: ``σ/(σ² + λ²)``) mix ``m/rad`` and ``1``; a position task's are in ``m/rad``.
METRIC_UNITS = {
    "strategies.max_joint_speed": "rad/s",
    "strategies.rms_tracking_error": "m",
    "strategies.max_tracking_error": "m",
    "strategies.final_tracking_error": "m",
    "strategies.max_orientation_error": "rad",
    "strategies.max_joint_velocity_jump": "rad/s",
    "strategies.max_damping": "m/rad (mixed with 1 for angular task rows)",
    "strategies.min_sigma_min": "m/rad (mixed with 1 for angular task rows)",
    "strategies.max_rate_residual_away": "1 (relative to the largest ‖ẋ‖)",
    "strategies.status": "text",
}

#: The captions of :func:`figures`.
FIGURE_CAPTIONS = {
    "strategies": ("Every strategy along the same straight-line reference: the largest "
                   "joint speed (floored at 1e-6 rad/s for the log scale), the position "
                   "error ‖p_d − p‖ (floored at 1e-12 m) and the singular joint's angle "
                   "(or, without one, the damping λ) against time; line styles repeat "
                   "every four strategies, colours every ten."),
}

#: Line styles cycled over the strategies (nine share ten colours; equal strategies, e.g.
#: the two pseudoinverses, overlap: the style tells them apart).
_STYLES = ("-", "--", "-.", ":")


def _sigma_unit(built) -> str:
    return "m/rad and 1, mixed rows" if _orientation_rows(built.task) else "m/rad"


def figures(scenario, built: DifferentialIkBuilt, result) -> dict:
    fig, axes = plots.figure(3, 1, width=9.0, height=8.0, sharex=True, layout="constrained")
    for k, label in enumerate(built.labels):
        style = dict(label=label, ls=_STYLES[k % len(_STYLES)])
        qdot = result[f"{label}.qdot"]
        e = result[f"{label}.task_error"]
        pos = np.linalg.norm(e.data[:, position_rows(built.task)], axis=1)
        axes[0, 0].semilogy(qdot.t, np.maximum(np.max(np.abs(qdot.data), axis=1), 1e-6),
                            **style)
        axes[1, 0].semilogy(e.t, np.maximum(pos, 1e-12), **style)
        if built.singular_joint >= 0:
            q = result[f"{label}.q"]
            axes[2, 0].plot(q.t, np.rad2deg(q.data[:, built.singular_joint]), **style)
        else:
            axes[2, 0].plot(result[f"{label}.damping"].t,
                            result[f"{label}.damping"].data[:, 0], **style)
    axes[0, 0].set(ylabel=r"$\max_i |\dot q_i|$ (rad/s)",
                   title=f"{scenario.name}: joint speeds and tracking error per strategy")
    axes[1, 0].set(ylabel=r"$\|p_d - p\|$ (m)")
    if built.singular_joint >= 0:
        axes[2, 0].set(ylabel=f"$q_{{{built.singular_joint + 1}}}$ (deg)")
    else:
        axes[2, 0].set(ylabel=rf"damping $\lambda$ ({_sigma_unit(built)})")
    axes[2, 0].set_xlabel("time $t$ (s)")
    axes[0, 0].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return {"strategies": fig}


# ---------------------------------------------------------------------------- claims

#: The undamped strategies; every other one of the comparison but the transpose is
#: "damped" in the claims.
UNDAMPED = ("pseudoinverse", "pseudoinverse_rows")
#: Bound (m) on the tracking error of every damped strategy through the singularity:
#: 1 % of the arms' reach (PUMA 560 wrist centre a2 + d4 = 0.864 m from the shoulder, UR5
#: about 0.85 m), a deviation at which the line is still followed, two orders above the
#: arms' rated repeatability (±0.1 mm, Unimation PUMA 560 and Universal Robots UR5 data).
DAMPED_ERROR_BOUND_M = 0.01
#: Bound (m) on the error left once the line has ended: the rated repeatability of both
#: arms, ±0.1 mm: below it the arm is on the target for any practical purpose.
RECOVERED_ERROR_BOUND_M = 1e-4
#: The rows' indices in the shipped comparison files (``strategies:`` lists of
#: ``*_ik_*.yaml``), which the falsifiers edit (the claims themselves find rows by label);
#: ``tests/test_sr_trussarm_claims.py`` checks the files still have these kinds there.
STRATEGY_INDEX = {"pseudoinverse": 0, "modified_pseudoinverse": 2, "dls": 4,
                  "dls_manipulability": 5}
#: Peak |s̈|/|ṡ| of the quintic time law over a line of duration D is (10/√3)/(15/8)/D:
#: on the shipped 4 s lines a continuous joint rate changes by at most about 0.77e-3 of its
#: peak per 1 ms sample; a change of 10 % of the peak in one sample is a jump (two orders
#: above that).
JUMP_FRACTION = 0.1
_CSS = "Chiaverini, Sciavicco & Siciliano"
_ARMS = (("puma", "puma_ik", "PUMA 560"), ("ur5", "ur5_ik", "UR5"))


def _rows(m):
    return m.get("strategies", {}) if m else {}


def _damped(m) -> dict:
    return {k: v for k, v in _rows(m).items()
            if k not in UNDAMPED and not k.startswith("transpose")}


def _fastest_damped_speed(m) -> float:
    """The largest peak joint speed of the damped strategies: "every damped inverse is
    bounded" is judged on the worst (fastest) of them."""
    return max(v["max_joint_speed"] for v in _damped(m).values())


def _edit(kind: str, field: str, value) -> str:
    return f"controller.strategies[{STRATEGY_INDEX[kind]}].{field}={value}"


_DLS_OFF = ("DLS damping off (λ = 0: the plain pseudoinverse with a cut-off at rounding)",
            (_edit("dls", "damping", 0),))
_MANIPULABILITY_OFF = ("manipulability-based damping off (λ₀ = 0)",
                       (_edit("dls_manipulability", "damping_max", 0),))


def _arm_claims(arm: str, experiment: str, who: str) -> tuple:
    key = f"{SOURCE.key}.{arm}"
    through = (experiment, "through_wrist")
    speed = lambda m, label, alias: m[alias]["strategies"][label]["max_joint_speed"]  # noqa
    return (
        Claim(
            key=f"{key}.through_wrist.pseudoinverse_exact_away", section=SOURCE.key,
            source=f"{_CSS}, eqs. (12)-(15); {who}, line through the wrist singularity",
            statement=("the pseudoinverse is exact away from the singularity: the rate it "
                       "returns realises the commanded task rate, J q̇ = ẋ, to rounding"),
            runs={"through": through},
            conditions=(Condition(
                Quantity(f"max ‖J q̇ − ẋ‖ / max ‖ẋ‖ of the pseudoinverse, |q5| ≥ "
                         f"{AWAY_DEG:g}°", "",
                         lambda m: m["through"]["strategies"]["pseudoinverse"]
                         ["max_rate_residual_away"]),
                "<", 1e-9,
                noise("double precision: an SVD solve is backward stable, residual ≲ "
                      "n·eps·cond(J)·‖ẋ‖ ≈ 6 · 2.2e-16 · 1e2 ≈ 1e-13 for |q5| ≥ 10° "
                      "(σ_max ≈ 2, σ_min ≳ 0.02); 1e-9 leaves four orders for accumulated "
                      "rounding and is far below any damping (λ²/(σ²+λ²) ≈ 1e-3 at "
                      "σ = 1.6 for the smallest λ = 0.05 shipped)")),),
            detail=lambda m: "DLS {:.3g}, DLS manipulability {:.3g}".format(
                m["through"]["strategies"]["dls"]["max_rate_residual_away"],
                m["through"]["strategies"]["dls_manipulability"]["max_rate_residual_away"]),
            falsifiers=(
                Falsifier("the pseudoinverse's row replaced by DLS (λ = 0.05) under its label",
                          {"through": (_edit("pseudoinverse", "kind", "dls"),
                                       _edit("pseudoinverse", "damping", 0.05),
                                       _edit("pseudoinverse", "label", "pseudoinverse"))}),
                Falsifier("the pseudoinverse's rank cut-off raised to 0.1 σ_max (its smallest "
                          "directions dropped)",
                          {"through": (_edit("pseudoinverse", "rcond", 0.1),)}))),
        Claim(
            key=f"{key}.through_wrist.damped_rates_bounded", section=SOURCE.key,
            source=f"{_CSS}, eqs. (15), (21)-(24); {who}, line through the wrist singularity",
            statement=("the pseudoinverse's joint rates blow up at the singularity; every "
                       "damped inverse keeps them bounded, the fastest of them an order of "
                       "magnitude below"),
            runs={"through": through},
            conditions=(Condition(
                Quantity("peak joint speed, pseudoinverse / fastest damped inverse", "",
                         lambda m: speed(m, "pseudoinverse", "through")
                         / max(_fastest_damped_speed(m["through"]), 1e-300)),
                ">=", 10.0,
                physical("an order of magnitude: a blow-up against a bounded rate, not a "
                         "difference of tuning between inverses")),),
            detail=lambda m: "pseudoinverse {:.3g} rad/s, fastest damped {:.3g} rad/s".format(
                speed(m, "pseudoinverse", "through"), _fastest_damped_speed(m["through"])),
            falsifiers=(Falsifier(_DLS_OFF[0], {"through": _DLS_OFF[1]}),
                        Falsifier(_MANIPULABILITY_OFF[0],
                                  {"through": _MANIPULABILITY_OFF[1]}))),
        Claim(
            key=f"{key}.through_wrist.damped_accuracy", section=SOURCE.key,
            source=f"{_CSS}, eqs. (21)-(24) and the CLIK feedback; {who}",
            statement=("damping costs accuracy only near the singularity: every damped inverse "
                       f"tracks within {DAMPED_ERROR_BOUND_M * 1e3:g} mm through it and is back "
                       f"within {RECOVERED_ERROR_BOUND_M * 1e3:g} mm at the end"),
            runs={"through": through},
            conditions=(
                Condition(Quantity("largest position error of the damped inverses", "mm",
                                   lambda m: 1e3 * max(v["max_tracking_error"] for v in
                                                       _damped(m["through"]).values())),
                          "<", 1e3 * DAMPED_ERROR_BOUND_M,
                          physical("1 % of the arm's reach (PUMA wrist centre 0.864 m, UR5 "
                                   "0.85 m): still on the line (DAMPED_ERROR_BOUND_M)")),
                Condition(Quantity("largest final position error of the damped inverses",
                                   "mm", lambda m: 1e3 * max(
                                       v["final_tracking_error"]
                                       for v in _damped(m["through"]).values())),
                          "<", 1e3 * RECOVERED_ERROR_BOUND_M,
                          physical("±0.1 mm, the arms' rated repeatability "
                                   "(RECOVERED_ERROR_BOUND_M)"))),
            falsifiers=(Falsifier("the CLIK feedback removed (K = 1e-6 1/s): nothing "
                                  "recovers what damping gave up",
                                  {"through": ("controller.K=1e-6",)}),)),
        Claim(
            key=f"{key}.through_wrist.modified_removes_jump", section=SOURCE.key,
            source=f"{_CSS}, eqs. (18)-(20); {who}",
            statement=("the singular-region modification removes the pseudoinverse's jump in "
                       "joint velocities at the singularity"),
            runs={"through": through},
            conditions=(
                Condition(Quantity("largest jump between samples, pseudoinverse / modified",
                                   "", lambda m: m["through"]["strategies"]["pseudoinverse"]
                                   ["max_joint_velocity_jump"] / max(
                                       m["through"]["strategies"]["modified_pseudoinverse"]
                                       ["max_joint_velocity_jump"], 1e-300)),
                          ">=", 10.0,
                          physical("an order of magnitude: the jump removed, not reduced")),
                Condition(Quantity("largest jump between samples / peak joint speed, "
                                   "modified pseudoinverse", "",
                                   lambda m: m["through"]["strategies"]
                                   ["modified_pseudoinverse"]["max_joint_velocity_jump"]
                                   / max(speed(m, "modified_pseudoinverse", "through"),
                                         1e-300)),
                          "<", JUMP_FRACTION,
                          physical("a continuous rate on the 4 s quintic line changes by "
                                   "≈ 0.8e-3 of its peak per 1 ms sample; 10 % of the peak "
                                   "in one sample is a jump (JUMP_FRACTION)"))),
            falsifiers=(Falsifier("the singular region shrunk to 1e-6 deg (the plain "
                                  "pseudoinverse everywhere)",
                                  {"through": (_edit("modified_pseudoinverse", "border_deg",
                                                     1e-6),)}),)),
        Claim(
            key=f"{key}.near_wrist.dls_trades_accuracy", section=SOURCE.key,
            source=f"{_CSS}, eqs. (21)-(24); {who}, line 2° from the wrist singularity",
            statement="near a singularity DLS trades tracking accuracy for bounded joint rates",
            runs={"near": (experiment, "near_wrist")},
            conditions=(
                Condition(Quantity("peak joint speed, pseudoinverse / DLS", "",
                                   lambda m: speed(m, "pseudoinverse", "near")
                                   / max(speed(m, "dls", "near"), 1e-300)),
                          ">=", 2.0,
                          physical("eq. (23): where σ ≤ λ the damped gain σ/(σ²+λ²) is at "
                                   "most half the pseudoinverse's 1/σ; the near line has "
                                   "σ_min below λ = 0.05")),
                Condition(Quantity("largest position error, DLS / pseudoinverse", "",
                                   lambda m: m["near"]["strategies"]["dls"]
                                   ["max_tracking_error"] / max(
                                       m["near"]["strategies"]["pseudoinverse"]
                                       ["max_tracking_error"], 1e-300)),
                          ">=", 10.0,
                          physical("an order of magnitude: accuracy given up, not a "
                                   "rounding difference"))),
            falsifiers=(Falsifier(_DLS_OFF[0], {"near": _DLS_OFF[1]}),),
            tuning=(Tuning(f"controller.strategies[{STRATEGY_INDEX['dls']}].damping",
                           ("near",),
                           why="λ = 0.05 is ours (the documents give the law, not the "
                               "value): the trade must not hinge on it"),)),
        Claim(
            key=f"{key}.outside_workspace.dls_bounded", section=SOURCE.key,
            source=f"{_CSS}, eqs. (21)-(24); {who}, target outside the workspace",
            statement=("with the target out of reach the pseudoinverse's rates grow without "
                       "bound at the boundary while DLS stays bounded"),
            runs={"outside": (experiment, "outside_workspace")},
            conditions=(
                Condition(Quantity("peak joint speed, pseudoinverse / DLS", "",
                                   lambda m: speed(m, "pseudoinverse", "outside")
                                   / max(speed(m, "dls", "outside"), 1e-300)),
                          ">=", 10.0,
                          physical("an order of magnitude: a blow-up against a bounded "
                                   "rate")),
                Condition(Quantity("peak joint speed, DLS", "rad/s",
                                   lambda m: speed(m, "dls", "outside")),
                          "<", SPEED_LIMIT,
                          physical(f"{SPEED_LIMIT:g} rad/s (SPEED_LIMIT, the family's mark of "
                                   "a diverged row): no joint rate of an arm"))),
            falsifiers=(Falsifier(_DLS_OFF[0], {"outside": _DLS_OFF[1]}),)),
    )


#: The claims of the singularity-robust comparison (:mod:`diagrams.claims`), found by
#: ``experiment`` (``puma_ik``, ``ur5_ik``) and ``variant`` (``through_wrist``,
#: ``near_wrist``, ``outside_workspace``). The damping parameters (λ = 0.05, ε = 0.1,
#: w₀ = 0.02) are the shipped values, ours; the claims are about damping against none, and
#: each falsifier turns the damping (or the region, or the feedback) off. The near-wrist
#: trade of accuracy for bounded rates depends on λ itself (σ_min against λ), so it is also
#: judged over λ × 0.3 … × 3 (a Tuning).
CLAIMS = tuple(c for arm in _ARMS for c in _arm_claims(*arm))
