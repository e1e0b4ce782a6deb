"""Resolved-acceleration control through singularities (Wu & Lin 1996): RAC, DARAC, DRRAC.

A scenario gives the robot and its end-effector frame, a ``!ResolvedAcceleration``
controller, the initial joints and a task-space step command (``command.position`` in m
and, for tasks with angular rows, ``command.rpy`` in degrees (empty = identity);
without either the desired rotation is the identity).

Metrics
    ``final_position_error_m`` (end-effector to target, from the plant's own forward
    kinematics at the final state), ``final_orientation_error_rad`` (tasks with angular
    rows), ``final_boundary_error_m`` when the target is unreachable for the two known
    boundaries (PUMA 560 wrist centre inside the singular cylinder ``x² + y² < 0.1501²``:
    the nearest reachable point is the target moved radially onto the cylinder at the
    same height; planar two-link tip beyond the reach of 1.0 m: the target moved radially
    onto the reach circle), ``boundary_touches`` (separate episodes with
    ``σ_min < damping.threshold``; episodes less than :data:`TOUCH_MERGE_S` apart count
    once), ``min_sigma_min``, ``final_sigma_min``, the generic joint metrics
    (``max_joint_speed``, ``residual_joint_speed`` over the last 0.5 s, ``max_torque``)
    and, for six-joint arms with an angular task, ``q4_q6_counter_rotation``: the mean
    over the last second of ``(q̇4 − q̇6)/2`` (rad/s), i.e. the rate at which joints 4
    and 6 spin in opposite directions.
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from diagrams import metrics as m
from diagrams import plots
from diagrams.builders import begin_loop, build_resolved_acceleration_loop
from diagrams.experiments.common import end_effector, initial_state, joint_metrics
from diagrams.robots import RobotModelError
from diagrams.scenario import ScenarioError
from systems.damping import ConstantDamping, GaussianShoulderDamping
from systems.kinematics import task_rows

#: Radius of the PUMA 560 wrist-centre singular cylinder, d2 + d3 = 0.2435 − 0.0934 (m).
PUMA_SINGULAR_RADIUS = 0.1501
#: Reach of the planar two-link arm of Wu & Lin Fig. 1 (two 0.5 m links), m.
TWO_LINK_REACH = 1.0
#: Boundary-touch episodes closer than this (s) are merged (σ_min chattering on the level).
TOUCH_MERGE_S = 0.05
#: Window (s) of the q4/q6 counter-rotation mean.
COUNTER_ROTATION_WINDOW_S = 1.0


def damping_schedule(c):
    """The damping schedule of a :class:`~diagrams.controller_configs.ResolvedAcceleration`.

    ``constant`` counts boundary touches against ``sigma_0`` (a constant has no plateau
    edge of its own).
    """
    if c.damping == "constant":
        return ConstantDamping(c.rho, threshold=c.sigma_0)
    return GaussianShoulderDamping(rho_max=c.rho_max, sigma_0=c.sigma_0)


def target_pose(scenario) -> RigidTransform:
    cmd = scenario.command
    if not cmd.position:
        raise ScenarioError("command.position: this controller needs a task-space target (m)")
    if cmd.q or cmd.configuration:
        raise ScenarioError("command: a resolved-acceleration scenario takes 'position' "
                            "(and 'rpy'), not a joint target")
    R = RotationMatrix(RollPitchYaw(np.deg2rad(cmd.rpy))) if cmd.rpy else RotationMatrix()
    return RigidTransform(R, np.asarray(cmd.position, float))


def _ee_name(scenario, robot) -> str:
    return end_effector(scenario, robot).name()


def build(scenario, meshcat=None):
    c = scenario.controller
    source = scenario.robot.source()
    start = begin_loop(source, c.model, scenario.robot.gravity,
                       scenario.robot.end_effector)
    plant, robot = start.plant, start.robot
    x0 = initial_state(scenario, plant, robot)
    nq = plant.num_positions()
    ee = _ee_name(scenario, robot)
    X_WD = target_pose(scenario)
    try:
        return build_resolved_acceleration_loop(
            source, ee, X_WD, x0[:nq], x0[nq:],
            method=c.method, task=c.task, K_P=c.K_P, K_D=c.K_D, period=c.period,
            damping=damping_schedule(c), orientation=c.orientation_error,
            perturbation=c.model, gravity=scenario.robot.gravity,
            log_period=scenario.simulation.log_period, meshcat=meshcat, start=start,
        )
    except RobotModelError:
        raise
    except ValueError as exc:
        message = str(exc)
        field = message.split(":", 1)[0]
        if field in ("K_P", "K_D", "period", "method", "damping", "orientation"):
            field = {"orientation": "orientation_error"}.get(field, field)
            raise ScenarioError(f"controller.{field}:{message.split(':', 1)[1]}") from None
        if field == "end_effector":
            raise ScenarioError(f"robot.{message}") from None
        raise ScenarioError(message) from None


def nearest_reachable(scenario, built):
    """The reachable point nearest the target for the known boundaries, else ``None``."""
    p_d = np.asarray(scenario.command.position, float)
    name = scenario.robot.name
    ee = scenario.robot.end_effector or built.robot.end_effector
    rows = task_rows(scenario.controller.task)
    if name == "puma560" and ee == "wrist_center" and not any(r < 3 for r in rows):
        r = np.hypot(p_d[0], p_d[1])
        if 0 < r < PUMA_SINGULAR_RADIUS:
            return np.array([p_d[0] * PUMA_SINGULAR_RADIUS / r,
                             p_d[1] * PUMA_SINGULAR_RADIUS / r, p_d[2]])
    if name == "planar_2link" and ee == "tip":
        r = np.hypot(p_d[0], p_d[1])
        if r > TWO_LINK_REACH:
            return np.array([p_d[0] * TWO_LINK_REACH / r, p_d[1] * TWO_LINK_REACH / r, p_d[2]])
    return None


def _final_pose(built, q):
    plant = built.plant
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    frame = plant.GetFrameByName(built.controller._args["end_effector"])
    return frame.CalcPoseInWorld(ctx)


def metrics(scenario, built, result) -> dict:
    nq = built.plant.num_positions()
    t, q, v = m.split_state(result["state"], nq)
    X_WD = built.parts["X_WD"]
    rows = task_rows(scenario.controller.task)
    X = _final_pose(built, q[-1])
    p_d = X_WD.translation()
    sel = [r - 3 for r in rows if r >= 3]
    out = {"final_position_error_m": float(np.linalg.norm((X.translation() - p_d)[sel]))}
    if any(r < 3 for r in rows):
        R_e = X_WD.rotation().multiply(X.rotation().inverse())
        out["final_orientation_error_rad"] = float(R_e.ToAngleAxis().angle())
    nearest = nearest_reachable(scenario, built)
    if nearest is not None:
        out["final_boundary_error_m"] = float(np.linalg.norm(X.translation() - nearest))
        out["nearest_reachable_point_m"] = [float(x) for x in nearest]
    sigma = result["sigma_min"]
    threshold = built.controller.damping.threshold
    out["boundary_touches"] = m.count_episodes(sigma.t, sigma.data[:, 0], threshold,
                                               TOUCH_MERGE_S)
    out["min_sigma_min"] = float(np.min(sigma.data[:, 0]))
    out["final_sigma_min"] = float(sigma.data[-1, 0])
    out.update(joint_metrics(result, nq))
    if nq == 6 and any(r < 3 for r in rows):
        keep = t >= t[-1] - COUNTER_ROTATION_WINDOW_S
        out["q4_q6_counter_rotation"] = float(np.mean((v[keep, 3] - v[keep, 5]) / 2.0))
    return out


# ---------------------------------------------------------------------------- figures


def _boundary_circle(scenario):
    if scenario.robot.name == "puma560":
        return PUMA_SINGULAR_RADIUS, "singular circle $r = d_2 + d_3$"
    if scenario.robot.name == "planar_2link":
        return TWO_LINK_REACH, "workspace boundary $r = l_1 + l_2$"
    return None, ""


def _path_axes(ax, scenario, built, result, label=None):
    p = result["p_WE"].data
    radius, circle_label = _boundary_circle(scenario)
    if radius is not None:
        th = np.linspace(0, 2 * np.pi, 361)
        ax.plot(radius * np.cos(th), radius * np.sin(th), "k--", lw=0.9, label=circle_label)
    ax.plot(p[:, 0], p[:, 1], label=label or "end-effector path")
    ax.plot(p[0, 0], p[0, 1], "o", color="C2", label="start")
    p_d = built.parts["X_WD"].translation()
    ax.plot(p_d[0], p_d[1], "x", color="C3", ms=8, label="target")
    nearest = nearest_reachable(scenario, built)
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
    ax.axhline(built.controller.damping.threshold, color="k", ls="--", lw=0.8,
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

_EXAMPLES = "wu_lin_ex{}_{}"


def _metrics(outcomes, name):
    o = outcomes.get(name)
    if o is None or o.status != "ok" or not o.metrics:
        return None
    return o.metrics


def claims(outcomes_by_name) -> list:
    """Claim rows of Wu & Lin 1996 from the outcomes present (others are skipped)."""
    rows = []

    def row(reference, claim, measured, holds):
        rows.append({"section": "resolved_acceleration", "source": f"Wu & Lin 1996, {reference}",
            "claim": claim, "measured": measured, "holds": bool(holds)})
    dr1 = _metrics(outcomes_by_name, _EXAMPLES.format(1, "drrac"))
    da1 = _metrics(outcomes_by_name, _EXAMPLES.format(1, "darac"))
    if dr1:
        ok = dr1["final_position_error_m"] < 1e-3 and dr1["boundary_touches"] <= 1
        row("ex. 1, Fig. 3(b)",
            "DRRAC touches the singular circle once, slides along it and "
            "reaches the target without fluctuation",
            f"{dr1['boundary_touches']} touch(es), final error "
            f"{dr1['final_position_error_m'] * 1e3:.3g} mm",
            ok)
    if da1:
        ok = da1["boundary_touches"] >= 2
        row("ex. 1, Fig. 3(a)",
            "DARAC touches the singular circle several times (three in the "
            "paper) before reaching the target",
            f"{da1['boundary_touches']} touch(es), final error "
            f"{da1['final_position_error_m'] * 1e3:.3g} mm",
            ok)
    dr2 = _metrics(outcomes_by_name, _EXAMPLES.format(2, "drrac"))
    da2 = _metrics(outcomes_by_name, _EXAMPLES.format(2, "darac"))
    if dr2:
        ok = (dr2.get("final_boundary_error_m", np.inf) < 2e-3
              and dr2["residual_joint_speed"] < 1e-3)
        row("ex. 2, Fig. 4(b)",
            "DRRAC stops at the boundary point nearest the target "
            "(≈ (−0.1061, 0.1061, 0.8)) with joint velocities decaying to 0",
            f"{dr2.get('final_boundary_error_m', float('nan')) * 1e3:.3g}"
            f" mm from it, residual speed "
            f"{dr2['residual_joint_speed']:.3g} rad/s",
            ok)
    if da2:
        ref = dr2["residual_joint_speed"] if dr2 else None
        ok = da2["boundary_touches"] >= 2 or (
            ref is not None and da2["residual_joint_speed"] >= 10 * ref)
        row("ex. 2, Fig. 4(a)",
            "DARAC fluctuates around the workspace boundary",
            f"{da2['boundary_touches']} touch(es), residual speed "
            f"{da2['residual_joint_speed']:.3g} rad/s"
                                 + (f" (DRRAC {ref:.3g})" if ref is not None else ""),
            ok)
    dr3 = _metrics(outcomes_by_name, _EXAMPLES.format(3, "drrac"))
    da3 = _metrics(outcomes_by_name, _EXAMPLES.format(3, "darac"))
    if da3 and dr3:
        a, b = abs(da3["q4_q6_counter_rotation"]), abs(dr3["q4_q6_counter_rotation"])
        row("ex. 3, Fig. 5",
            "at the wrist singularity (q5 → 0) joints 4 and 6 keep rotating "
            "in opposite directions under DARAC; under DRRAC both stop",
            f"counter-rotation DARAC {a:.3g} rad/s, DRRAC {b:.3g} rad/s",
            a >= 10 * b and a > 0)
    return rows
