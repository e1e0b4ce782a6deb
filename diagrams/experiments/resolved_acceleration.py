"""Resolved-acceleration control through singularities (Wu & Lin 1996): RAC, DARAC, DRRAC.

A scenario gives the robot and its end-effector frame, a ``!ResolvedAcceleration``
controller, the initial joints and a task-space step command (``command.position`` in m
and, for tasks with angular rows, ``command.rpy`` in degrees (empty = identity);
without either the desired rotation is the identity).

Metrics
    ``final_position_error_m`` (end-effector to target, from the plant's own forward
    kinematics at the final state), ``final_orientation_error_rad`` (tasks with angular
    rows), ``final_boundary_error_m`` when the target is unreachable by a boundary the robot
    catalogue knows for the end-effector frame (:class:`diagrams.robots.ReachBoundary`:
    the PUMA 560 wrist centre inside the singular cylinder ``x² + y² < 0.1501²``, the
    planar two-link tip beyond its reach of 1.0 m; the nearest reachable point is the
    target moved radially onto the cylinder at the same height), ``boundary_touches`` (local minima of
    ``σ_min`` below ``damping.threshold``, the spec's count:
    :func:`diagrams.metrics.boundary_touches`), ``boundary_episodes`` (separate intervals
    with ``σ_min`` below the threshold, no merging), ``min_sigma_min``, ``final_sigma_min``, the generic joint metrics
    (``max_joint_speed``, ``residual_joint_speed`` and ``residual_joint_speed_max``: mean
    and largest ‖q̇‖ over the last 0.5 s, ``max_torque``)
    and, for six-joint arms with an angular task, ``q4_q6_counter_rotation``: the mean
    over the last second of ``(q̇4 − q̇6)/2`` (rad/s), i.e. the rate at which joints 4
    and 6 spin in opposite directions.
"""


import dataclasses as dc
from typing import Optional, Sequence

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from diagrams import metrics as m
from diagrams import plots
from diagrams.builders import Built, LoopStart, add_constant, begin_loop, close_loop
from diagrams.errors import ScenarioError, fields_of
from diagrams.experiments.common import (
    SourceDocument,
    check_choice,
    check_model,
    check_period,
    claim_row,
    end_effector_name,
    fail,
    initial_state,
    joint_metrics,
)
from diagrams.robots import ModelPerturbation, RobotSource
from systems.damping import DAMPING_SCHEDULES, ConstantDamping, GaussianShoulderDamping
from systems.kinematics import ORIENTATION_ERRORS, TASK_ROWS, task_rows
from systems.resolved_acceleration import METHODS
from systems.resolved_acceleration_control import ResolvedAccelerationController, pose_vector

SOURCE = SourceDocument(
    "resolved_acceleration", "Wu & Lin 1996, damped-rate resolved-acceleration control",
    "C.-H. Wu and C.-H. Lin, \u201cDamped-rate resolved-acceleration control for "
    "manipulators\u201d, Proc. 13th IFAC World Congress, San Francisco, 1996.")

#: The paper's boundary touches in example 1 (Wu & Lin 1996, Fig. 3; read from the plots).
PAPER_TOUCHES_EX1 = {"darac": 3, "drrac": 1}
#: Window (s) of the q4/q6 counter-rotation mean.
COUNTER_ROTATION_WINDOW_S = 1.0


@dc.dataclass
class ResolvedAcceleration:
    """Resolved-acceleration control, Wu & Lin 1996 (``!ResolvedAcceleration``).

    ``method``: ``rac`` (exact/pseudo inverse, eq. 6), ``darac`` (damped least squares on
    accelerations, eq. 12) or ``drrac`` (damped rate, eq. 23). ``task``: rows of the task
    (``position``, ``orientation``, ``full``, ``xy`` or ``planar``). ``K_P``, ``K_D``:
    scalar task gains (times I; paper: 64 and 16). ``period``: sample period (paper: 3 ms;
    0 = continuous, RAC only). ``damping``: ``wu_lin_eq26`` (eq. 26, parameters
    ``rho_max``, ``sigma_0``) or ``constant`` (``rho``).
    """

    method: str = "drrac"
    task: str = "position"
    orientation_error: str = "quaternion"
    K_P: float = 64.0
    K_D: float = 16.0
    period: float = 0.003
    damping: str = "wu_lin_eq26"
    rho_max: float = 0.02
    sigma_0: float = 0.02
    rho: float = 0.02
    model: ModelPerturbation = dc.field(default_factory=ModelPerturbation)

    def validate(self) -> None:
        check_choice("method", self.method, METHODS)
        check_choice("task", self.task, TASK_ROWS)
        check_choice("orientation_error", self.orientation_error, ORIENTATION_ERRORS)
        for field in ("K_P", "K_D"):
            if not getattr(self, field) > 0:
                fail(field, "a gain > 0", getattr(self, field))
        check_period("period", self.period, allow_zero=self.method != "drrac")
        check_choice("damping", self.damping, DAMPING_SCHEDULES)
        for field in ("rho_max", "sigma_0"):
            if not getattr(self, field) > 0:
                fail(field, "a value > 0", getattr(self, field))
        if not self.rho >= 0:
            fail("rho", "a value >= 0", self.rho)
        with fields_of("controller"):
            self.damping_schedule()  # the schedule's own checks (e.g. a tiny sigma_0)
        check_model(self.model)

    def damping_schedule(self):
        """The damping schedule object (:mod:`systems.damping`).

        ``constant`` counts boundary touches against ``sigma_0`` (a constant has no
        plateau edge of its own).
        """
        if self.damping == "constant":
            return ConstantDamping(self.rho, threshold=self.sigma_0)
        return GaussianShoulderDamping(rho_max=self.rho_max, sigma_0=self.sigma_0)


CONFIG = ResolvedAcceleration

#: Block parameter → config field, where the names differ.
_FIELDS = {"orientation": "orientation_error", "rows": "task"}


@dc.dataclass(kw_only=True)
class ResolvedAccelerationBuilt(Built):
    """The resolved-acceleration loop: the controlled frame, the target pose and the
    damping schedule (its ``threshold`` defines a boundary touch)."""

    end_effector: str
    X_WD: RigidTransform
    damping: object
    task: object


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
) -> ResolvedAccelerationBuilt:
    """Plant + resolved-acceleration control (RAC/DARAC/DRRAC) to a constant pose ``X_WD``.

    The controller is :class:`systems.resolved_acceleration_control.ResolvedAccelerationController`
    on its own model plant; the desired pose is a constant ``desired_pose`` source (the
    12-vector of :func:`systems.resolved_acceleration_control.pose_vector`).
    Loggers: ``state`` (plant ``[q; v]``), ``torque``, ``qdd_star``, ``sigma_min``, ``rho``
    and ``p_WE`` (controller outputs; sampled and held when ``period > 0``).
    """
    start = start or begin_loop(robot, perturbation, gravity, end_effector)
    model = start.model
    damping = GaussianShoulderDamping() if damping is None else damping
    controller = start.builder.AddSystem(
        ResolvedAccelerationController(
            model.plant, model.context, end_effector, method=method, task=task, K_P=K_P,
            K_D=K_D, period=period, damping=damping, orientation=orientation,
        )
    )
    desired = add_constant(start.builder, pose_vector(X_WD), "desired_pose")
    return close_loop(start, controller, desired, "desired_pose", q0, v0,
                      loggers=("qdd_star", "sigma_min", "rho", "p_WE"), log_period=log_period,
                      meshcat=meshcat, name="resolved_acceleration_loop",
                      built_type=ResolvedAccelerationBuilt, end_effector=end_effector,
                      X_WD=X_WD, damping=damping, task=task)


def target_pose(scenario) -> RigidTransform:
    cmd = scenario.command
    if not cmd.position:
        raise ScenarioError("command.position", "this controller needs a task-space target (m)")
    if cmd.q or cmd.configuration:
        raise ScenarioError("command", "a resolved-acceleration scenario takes 'position' "
                                       "(and 'rpy'), not a joint target")
    R = RotationMatrix(RollPitchYaw(np.deg2rad(cmd.rpy))) if cmd.rpy else RotationMatrix()
    return RigidTransform(R, np.asarray(cmd.position, float))


def build(scenario, meshcat=None) -> ResolvedAccelerationBuilt:
    c = scenario.controller
    source = scenario.robot.source()
    start = begin_loop(source, c.model, scenario.robot.gravity,
                       scenario.robot.end_effector)
    plant, robot = start.plant, start.robot
    x0 = initial_state(scenario, plant, robot)
    nq = plant.num_positions()
    ee = end_effector_name(scenario, robot)
    X_WD = target_pose(scenario)
    with fields_of("controller", _FIELDS):
        return build_resolved_acceleration_loop(
            source, ee, X_WD, x0[:nq], x0[nq:],
            method=c.method, task=c.task, K_P=c.K_P, K_D=c.K_D, period=c.period,
            damping=c.damping_schedule(), orientation=c.orientation_error,
            perturbation=c.model, gravity=scenario.robot.gravity,
            log_period=scenario.simulation.log_period, meshcat=meshcat, start=start,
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
    nearest = nearest_reachable(built)
    if nearest is not None:
        out["final_boundary_error_m"] = float(np.linalg.norm(X.translation() - nearest))
        out["nearest_reachable_point_m"] = [float(x) for x in nearest]
    sigma = result["sigma_min"]
    threshold = built.damping.threshold
    out["boundary_touches"] = m.boundary_touches(sigma.data[:, 0], threshold)
    out["boundary_episodes"] = m.count_episodes(sigma.t, sigma.data[:, 0], threshold)
    out["min_sigma_min"] = float(np.min(sigma.data[:, 0]))
    out["final_sigma_min"] = float(sigma.data[-1, 0])
    out.update(joint_metrics(result, nq))
    if nq == 6 and any(r < 3 for r in rows):
        keep = t >= t[-1] - COUNTER_ROTATION_WINDOW_S
        out["q4_q6_counter_rotation"] = float(np.mean((v[keep, 3] - v[keep, 5]) / 2.0))
    return out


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


def figures(scenario, built, result) -> dict:
    c = scenario.controller
    nq = built.plant.num_positions()
    t, q, _ = m.split_state(result["state"], nq)
    fig, axes = plots.figure(width=4.8, height=4.4)
    _path_axes(axes[0, 0], scenario, built, result)
    axes[0, 0].set_title(f"{scenario.name}: {c.method.upper()} path, x–y projection")
    axes[0, 0].legend(loc="best")
    figs = {"path_xy": fig}
    if nq == 6:
        figs["wrist_joints"] = plots.joint_traces(
            t, q[:, 3:6], "joint angle (deg)", f"{scenario.name}: wrist joints, "
            f"{c.method.upper()}", labels=["$q_4$", "$q_5$", "$q_6$"], scale=180 / np.pi)
    else:
        figs["joints"] = plots.joint_traces(t, q, "joint angle (deg)",
                                            f"{scenario.name}: joints", scale=180 / np.pi)
    sigma = result["sigma_min"]
    fig, axes = plots.figure(height=3.0)
    ax = axes[0, 0]
    ax.plot(sigma.t, sigma.data[:, 0], label=r"$\sigma_{min}(J)$")
    ax.axhline(built.damping.threshold, color="k", ls="--", lw=0.8,
               label="damping threshold")
    ax.plot(result["rho"].t, result["rho"].data[:, 0], label=r"$\rho$ ($\rho_r$ for DRRAC)")
    ax.set_xlabel("time $t$ (s)")
    ax.set_ylabel("singular value, damping")
    ax.set_title(f"{scenario.name}: smallest singular value and damping")
    ax.legend(loc="best")
    figs["sigma_min"] = fig
    return figs


def comparison_figure(runs):
    """Side-by-side x–y paths of several runs: ``runs`` = ``{label: (scenario, built,
    result)}`` (e.g. DARAC and DRRAC of one example, as in the paper's Figs. 3–4)."""
    fig, axes = plots.figure(1, len(runs), width=4.4 * len(runs), height=4.2)
    for ax, (label, (scenario, built, result)) in zip(axes[0], runs.items()):
        _path_axes(ax, scenario, built, result)
        ax.set_title(label)
    axes[0, 0].legend(loc="best")
    return fig


# ----------------------------------------------------------------------------- claims


def claims(runs) -> list:
    """Claim rows of Wu & Lin 1996 from the runs present (by ``experiment``/``variant``:
    ``wu_lin_ex1``…``wu_lin_ex3``, variants ``darac``/``drrac``; absent runs are skipped)."""
    rows = []

    def row(reference, claim, measured, holds, condition="", margin=""):
        rows.append(claim_row(SOURCE.key, f"Wu & Lin 1996, {reference}", claim, measured,
                              holds, condition=condition, margin=margin))

    dr1, da1 = runs.metrics("wu_lin_ex1", "drrac"), runs.metrics("wu_lin_ex1", "darac")
    if dr1:
        touches, error = dr1["boundary_touches"], dr1["final_position_error_m"]
        rows.append(claim_row(
            SOURCE.key, "Wu & Lin 1996, ex. 1, Fig. 3(b)",
            "DRRAC touches the singular circle once, slides along it and reaches the target "
            "without fluctuation",
            f"{touches} touch(es) (paper: {PAPER_TOUCHES_EX1['drrac']}), final error "
            f"{error * 1e3:.3g} mm", error < 1e-3 and touches == 1,
            condition="exactly 1 local minimum of σ_min below the threshold; final error "
                      "< 1 mm",
            margin=f"{(1e-3 - error) * 1e3:.3g} mm"))
    if da1 and dr1:
        a, b = da1["boundary_touches"], dr1["boundary_touches"]
        rows.append(claim_row(
            SOURCE.key, "Wu & Lin 1996, ex. 1, Fig. 3(a) vs 3(b)",
            "DARAC touches the singular circle several times before reaching the target, "
            "DRRAC once",
            f"DARAC {a} touches (paper: {PAPER_TOUCHES_EX1['darac']}), DRRAC {b} (paper: "
            f"{PAPER_TOUCHES_EX1['drrac']}); DARAC final error "
            f"{da1['final_position_error_m'] * 1e3:.3g} mm",
            a >= 2 and b == 1,
            condition="DARAC ≥ 2 and DRRAC = 1 local minima of σ_min below the threshold",
            margin=f"{a - 2} touch(es) above the condition"))
    dr2, da2 = runs.metrics("wu_lin_ex2", "drrac"), runs.metrics("wu_lin_ex2", "darac")
    if dr2:
        ok = (dr2.get("final_boundary_error_m", np.inf) < 2e-3
              and dr2["residual_joint_speed"] < 1e-3)
        row("ex. 2, Fig. 4(b)",
            "DRRAC stops at the boundary point nearest the target "
            "(≈ (−0.1061, 0.1061, 0.8)) with joint velocities decaying to 0",
            f"{dr2.get('final_boundary_error_m', float('nan')) * 1e3:.3g}"
            f" mm from it, residual speed "
            f"{dr2['residual_joint_speed']:.3g} rad/s",
            ok, "final distance to that point < 2 mm; mean ‖q̇‖ over the last 0.5 s "
                "< 1e-3 rad/s",
            f"{(2e-3 - dr2.get('final_boundary_error_m', np.inf)) * 1e3:.3g} mm, "
            f"{1e-3 - dr2['residual_joint_speed']:.3g} rad/s")
    if da2:
        ref = dr2["residual_joint_speed"] if dr2 else None
        ok = da2["boundary_touches"] >= 2 or (
            ref is not None and da2["residual_joint_speed"] >= 10 * ref)
        row("ex. 2, Fig. 4(a)",
            "DARAC fluctuates around the workspace boundary",
            f"{da2['boundary_touches']} touch(es), residual speed "
            f"{da2['residual_joint_speed']:.3g} rad/s"
            + (f" (DRRAC {ref:.3g})" if ref is not None else ""),
            ok, "≥ 2 local minima of σ_min below the threshold, or a residual speed ≥ 10× "
                "DRRAC's",
            f"{da2['boundary_touches'] - 2} touch(es)"
            + (f", {da2['residual_joint_speed'] / max(ref, 1e-300):.3g}× DRRAC's speed"
               if ref is not None else ""))
    dr3, da3 = runs.metrics("wu_lin_ex3", "drrac"), runs.metrics("wu_lin_ex3", "darac")
    if da3 and dr3:
        a, b = abs(da3["q4_q6_counter_rotation"]), abs(dr3["q4_q6_counter_rotation"])
        row("ex. 3, Fig. 5",
            "at the wrist singularity (q5 → 0) joints 4 and 6 keep rotating "
            "in opposite directions under DARAC; under DRRAC both stop",
            f"counter-rotation DARAC {a:.3g} rad/s, DRRAC {b:.3g} rad/s",
            a >= 10 * b and a > 0,
            "mean (q̇4 − q̇6)/2 over the last second: DARAC ≥ 10× DRRAC",
            f"{a / b:.3g}× (needs 10×)" if b > 0 else "DRRAC exactly 0")
    return rows
