"""Pieces every experiment family shares: initial state, targets, generic metrics."""

from __future__ import annotations

import numpy as np

from diagrams import metrics as m
from diagrams.scenario import ScenarioError, joint_vector


def initial_state(scenario, plant, robot) -> np.ndarray:
    """``[q0; v0]`` from ``scenario.initial`` (a named configuration, or values)."""
    init = scenario.initial
    nq, nv = plant.num_positions(), plant.num_velocities()
    if init.q and init.configuration:
        raise ScenarioError("initial: give either 'q' or 'configuration', not both")
    if init.configuration:
        q0 = _configuration(robot, init.configuration, "initial.configuration")
    elif init.q:
        q0 = joint_vector(init.q, init.unit, plant, "initial.q")
    else:
        q0 = np.zeros(nq)
    v0 = np.zeros(nv)
    if init.v:
        if len(init.v) != nv:
            raise ScenarioError(f"initial.v: expected {nv} joint velocities, got {len(init.v)}")
        v0 = np.asarray(init.v, float)
        if init.unit == "deg":
            v0 = np.deg2rad(v0)
    return np.concatenate([q0, v0])


def joint_target(scenario, plant, robot) -> np.ndarray:
    """The commanded joint positions (``command.q`` or ``command.configuration``)."""
    cmd = scenario.command
    if cmd.q and cmd.configuration:
        raise ScenarioError("command: give either 'q' or 'configuration', not both")
    if cmd.configuration:
        return _configuration(robot, cmd.configuration, "command.configuration")
    if cmd.q:
        return joint_vector(cmd.q, cmd.unit, plant, "command.q")
    raise ScenarioError("command.q: this controller needs a joint target (q or configuration)")


def _configuration(robot, name, field):
    try:
        return robot.configuration(name)
    except ValueError as exc:
        raise ScenarioError(f"{field}: {exc}") from None


def end_effector(scenario, robot):
    """The end-effector frame (``robot.end_effector`` or the named robot's default)."""
    name = scenario.robot.end_effector or robot.end_effector
    if not name:
        raise ScenarioError("robot.end_effector: this robot has no default; give a frame name")
    try:
        return robot.frame(name, "robot.end_effector")
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None


def joint_metrics(result, nq: int) -> dict:
    """Metrics every arm run has: peak joint speed and torque, residual speed."""
    t, q, v = m.split_state(result["state"], nq)
    out = {
        "max_joint_speed": m.max_abs(v),
        "residual_joint_speed": m.residual_speed(t, v, 0.5),
    }
    if "torque" in result.signals:
        out["max_torque"] = m.max_abs(result["torque"].data)
    return out
