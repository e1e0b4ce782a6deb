"""Joint PD with gravity compensation on any arm: the foundation's reference experiment."""

from __future__ import annotations

import numpy as np

from diagrams import metrics as m
from diagrams import plots
from diagrams.builders import begin_loop, build_joint_pd_loop
from diagrams.experiments.common import end_effector, initial_state, joint_metrics, joint_target
from diagrams.scenario import ScenarioError


def build(scenario, meshcat=None):
    c = scenario.controller
    source = scenario.robot.source()
    start = begin_loop(source, c.model, scenario.robot.gravity)
    plant, robot = start.plant, start.robot
    x0 = initial_state(scenario, plant, robot)
    q_d = joint_target(scenario, plant, robot)
    nq = plant.num_positions()
    if scenario.robot.end_effector or robot.end_effector:
        end_effector(scenario, robot)  # an unknown frame is an error even if unused
    gains = {}
    for field in ("K_P", "K_D"):
        value = np.asarray(getattr(c, field), float)
        if value.size not in (1, nq):
            raise ScenarioError(
                f"controller.{field}: expected 1 or {nq} gains, got {value.size}"
            )
        gains[field] = value[0] if value.size == 1 else value
    try:
        return build_joint_pd_loop(
            source, gains["K_P"], gains["K_D"], q_d, x0[:nq], x0[nq:],
            period=c.period, perturbation=c.model, gravity=scenario.robot.gravity,
            gravity_compensation=c.gravity_compensation,
            log_period=scenario.simulation.log_period, meshcat=meshcat, start=start,
        )
    except ValueError as exc:
        raise ScenarioError(f"controller.{exc}" if str(exc).startswith("K_") else str(exc)) \
            from None


def metrics(scenario, built, result) -> dict:
    nq = built.plant.num_positions()
    t, q, _ = m.split_state(result["state"], nq)
    q_d = built.parts["desired"].get_output_port().Eval(
        built.parts["desired"].CreateDefaultContext())[:nq]
    error = q - q_d
    out = {
        "final_joint_error_deg": float(np.rad2deg(np.max(np.abs(error[-1])))),
        "settling_time_s": m.settling_time(t, error, np.deg2rad(0.1)),
    }
    out.update(joint_metrics(result, nq))
    frame = _ee_frame(scenario, built)
    if frame is not None:
        plant = built.plant
        ctx = plant.CreateDefaultContext()
        plant.SetPositions(ctx, q_d)
        p_d = frame.CalcPoseInWorld(ctx).translation()
        plant.SetPositions(ctx, q[-1])
        out["final_position_error_m"] = float(
            np.linalg.norm(frame.CalcPoseInWorld(ctx).translation() - p_d))
    return out


def _ee_frame(scenario, built):
    name = scenario.robot.end_effector or built.robot.end_effector
    return built.robot.frame(name) if name else None


def figures(scenario, built, result) -> dict:
    nq = built.plant.num_positions()
    t, q, _ = m.split_state(result["state"], nq)
    q_d = built.parts["desired"].get_output_port().Eval(
        built.parts["desired"].CreateDefaultContext())[:nq]
    return {
        "joints": plots.joint_traces(t, q, "joint angle $q_i$ (deg)",
                                     f"{scenario.name}: joint angles", scale=180 / np.pi,
                                     target=q_d),
        "torques": plots.joint_traces(result["torque"].t, result["torque"].data,
                                      r"joint torque $\tau_i$ (N$\cdot$m)",
                                      f"{scenario.name}: joint torques",
                                      labels=[rf"$\tau_{j + 1}$" for j in range(nq)]),
    }
