"""Pieces every experiment family shares: its source document, config checks, initial
state, targets, generic metrics, and the look-up of runs by experiment and variant."""

from __future__ import annotations

import dataclasses as dc
import warnings
from typing import Dict, Mapping, Optional, Sequence, Tuple

import numpy as np

from diagrams import metrics as m
from diagrams.errors import ScenarioError
from diagrams.robots import ModelPerturbation, ScenarioWarning


@dc.dataclass(frozen=True)
class SourceDocument:
    """The document a family reproduces: ``key`` names its report section, ``title`` is
    the section heading and ``citation`` the bibliographic entry shown under it."""

    key: str
    title: str
    citation: str = ""


# ------------------------------------------------------------------- config checks


def fail(field: str, expected: str, got) -> None:
    """Raise the :class:`ScenarioError` of controller field ``field``."""
    raise ScenarioError(f"controller.{field}", f"expected {expected}, got {got!r}")


def check_choice(field: str, value, allowed) -> None:
    """``value`` must be one of ``allowed`` (the constant beside the kernel)."""
    if value not in allowed:
        fail(field, f"one of {sorted(allowed)}", value)


def check_period(field: str, value: float, allow_zero: bool) -> None:
    if not np.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
        fail(field, "a period >= 0 s (0 = continuous)" if allow_zero else "a period > 0 s",
             value)


def check_model(model: ModelPerturbation, field: str = "model") -> None:
    """The controller-model perturbation of a config (``controller.model``)."""
    if not (np.isfinite(model.mass_scale) and model.mass_scale > 0):
        fail(f"{field}.mass_scale", "a finite factor > 0", model.mass_scale)
    if not (np.isfinite(model.payload_kg) and model.payload_kg >= 0):
        fail(f"{field}.payload_kg", "a finite mass >= 0 kg", model.payload_kg)
    if len(model.payload_offset) != 3:
        fail(f"{field}.payload_offset", "3 values (m)", model.payload_offset)


# --------------------------------------------------------------- joints and targets


def joint_vector(values, unit: str, plant, field: str) -> np.ndarray:
    """Joint positions from the scenario's units (revolute in deg or rad) to SI."""
    q = np.asarray(values, float)
    if q.shape != (plant.num_positions(),):
        raise ScenarioError(field, f"expected {plant.num_positions()} joint values, "
                                   f"got {q.size}")
    if not np.all(np.isfinite(q)):
        raise ScenarioError(field, "expected finite values")
    if unit == "deg":
        q = q.copy()
        for index in plant.GetJointIndices():
            joint = plant.get_joint(index)
            if joint.num_positions() == 1 and joint.type_name() == "revolute":
                q[joint.position_start()] = np.deg2rad(q[joint.position_start()])
    return q


def check_joint_limits(q, plant, field: str, scenario) -> None:
    """Joint positions ``q`` (SI) inside ``plant``'s position limits, else the
    :class:`ScenarioError` of ``field``; with ``robot.joint_limits: warn`` a
    :class:`~diagrams.robots.ScenarioWarning` naming the scenario and ``field`` instead."""
    q = np.asarray(q, float)
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    tolerance = 1e-9 * np.maximum(1.0, np.abs(q))
    outside = np.nonzero((q < lower - tolerance) | (q > upper + tolerance))[0]
    if outside.size == 0:
        return
    i = int(outside[0])
    name, scale, unit = f"q[{i}]", 1.0, ""
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        if joint.num_positions() and joint.position_start() <= i < joint.position_start() \
                + joint.num_positions():
            name = joint.name()
            if joint.type_name() == "revolute":
                scale, unit = 180.0 / np.pi, " deg"
            elif joint.type_name() == "prismatic":
                unit = " m"
            break
    detail = (f"joint {name!r} at {q[i] * scale:.4g}{unit} is outside its limits "
              f"[{lower[i] * scale:.4g}, {upper[i] * scale:.4g}]{unit}")
    if scenario.robot.joint_limits == "warn":
        warnings.warn(ScenarioWarning(scenario.name, field, detail), stacklevel=2)
        return
    raise ScenarioError(field, f"{detail} (robot.joint_limits: warn runs it anyway)")


def initial_state(scenario, plant, robot) -> np.ndarray:
    """``[q0; v0]`` from ``scenario.initial`` (a named configuration, or values)."""
    init = scenario.initial
    nq, nv = plant.num_positions(), plant.num_velocities()
    if init.q and init.configuration:
        raise ScenarioError("initial", "give either 'q' or 'configuration', not both")
    if init.configuration:
        q0 = _configuration(robot, init.configuration, "initial.configuration")
    elif init.q:
        q0 = joint_vector(init.q, init.unit, plant, "initial.q")
    else:
        q0 = np.zeros(nq)
    v0 = np.zeros(nv)
    if init.v:
        if len(init.v) != nv:
            raise ScenarioError("initial.v", f"expected {nv} joint velocities, got {len(init.v)}")
        v0 = np.asarray(init.v, float)
        if init.unit == "deg":
            v0 = np.deg2rad(v0)
    if init.convention:
        convention = joint_convention(robot, init.convention, "initial.convention")
        if init.configuration:
            raise ScenarioError("initial.convention", "applies to 'q', not to a named "
                                                      "configuration")
        q0 = convention.to_model(q0)
        v0 = np.asarray(convention.sign, float) * v0
    check_joint_limits(q0, plant, "initial.configuration" if init.configuration else "initial.q",
                       scenario)
    return np.concatenate([q0, v0])


def joint_convention(robot, name: str, field: str):
    """The robot catalogue's joint convention ``name`` (:class:`JointConvention`)."""
    table = robot.info.conventions if robot.info else {}
    if name not in table:
        raise ScenarioError(field, f"unknown joint convention {name!r} for this robot; "
                                   f"known: {sorted(table)}")
    return table[name]


def joint_target(scenario, plant, robot) -> np.ndarray:
    """The commanded joint positions (``command.q`` or ``command.configuration``)."""
    cmd = scenario.command
    if cmd.q and cmd.configuration:
        raise ScenarioError("command", "give either 'q' or 'configuration', not both")
    if cmd.configuration:
        q = _configuration(robot, cmd.configuration, "command.configuration")
        check_joint_limits(q, plant, "command.configuration", scenario)
        return q
    if cmd.q:
        q = joint_vector(cmd.q, cmd.unit, plant, "command.q")
        check_joint_limits(q, plant, "command.q", scenario)
        return q
    raise ScenarioError("command.q", "this controller needs a joint target (q or configuration)")


def _configuration(robot, name, field):
    return robot.configuration(name, field)


def end_effector_name(scenario, robot) -> str:
    """The end-effector frame's name (``robot.end_effector`` or the named robot's
    default), checked against the model."""
    name = scenario.robot.end_effector or robot.end_effector
    if not name:
        raise ScenarioError("robot.end_effector", "this robot has no default; give a frame name")
    robot.frame(name, "robot.end_effector")  # an unknown frame raises, naming the field
    return name


# -------------------------------------------------------------------------- metrics


def joint_metrics(result, nq: int) -> dict:
    """Metrics every arm run has: peak joint speed and torque, and the residual joint
    speed: the mean of ‖q̇‖ over the last 0.5 s (``residual_joint_speed``) and its
    largest value there (``residual_joint_speed_max``)."""
    t, q, v = m.split_state(result["state"], nq)
    out = {
        "max_joint_speed": m.max_abs(v),
        "residual_joint_speed": m.residual_speed(t, v, 0.5, "mean"),
        "residual_joint_speed_max": m.residual_speed(t, v, 0.5),
    }
    if "torque" in result.signals:
        out["max_torque"] = m.max_abs(result["torque"].data)
    return out


def end_effector_position(plant, frame_name: str, q) -> np.ndarray:
    """Position of frame ``frame_name`` at joints ``q``, from ``plant``'s own kinematics."""
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    return plant.GetFrameByName(frame_name).CalcPoseInWorld(ctx).translation()


# ------------------------------------------------------------- envelopes and tasks

#: A joint farther than this (deg) from where its controller should hold it has been spun
#: about its axis: the commanded joint motions of the shipped documents are at most 50°
#: (the T3-776's joints 4-6; the PD steps 20-30°), so an error beyond a full turn is an
#: unstable loop, not a tracking error.
TURN_DEG = 360.0


def beyond_a_turn(errors_deg: Sequence[float], what: str) -> Optional[str]:
    """The envelope reason of joint errors (deg) of which one exceeds :data:`TURN_DEG`,
    else ``None``; ``what`` names the error (e.g. ``"joint error"``)."""
    errors = np.abs(np.asarray(errors_deg, float))
    worst = float(np.max(errors)) if errors.size else 0.0
    if not worst > TURN_DEG:
        return None
    return (f"{what} reached {worst:.3g} deg, more than a turn ({TURN_DEG:g} deg; the "
            "documents' joint motions are at most 50 deg): the loop is unstable")


def verdict(failures: Sequence[str]) -> str:
    """A task verdict: ``achieved`` when ``failures`` is empty, else ``not achieved: `` and
    the failures (each a reason with its numbers), joined by ``; ``."""
    return "achieved" if not failures else "not achieved: " + "; ".join(failures)
