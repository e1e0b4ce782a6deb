"""Pieces every experiment family shares: its source document, config checks, initial
state, targets, generic metrics, and the look-up of runs by experiment and variant."""

from __future__ import annotations

import dataclasses as dc
import warnings
from typing import Dict, Mapping, Optional, Tuple

import numpy as np

from diagrams import metrics as m
from diagrams.errors import ScenarioError
from diagrams.robots import ModelPerturbation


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
    :class:`ScenarioError` of ``field``; with ``robot.joint_limits: warn`` a warning
    instead."""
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
        warnings.warn(f"{field}: {detail}", RuntimeWarning, stacklevel=2)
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


# --------------------------------------------------------------------------- claims


class Runs:
    """The successful runs of a report, found by the ``experiment`` and ``variant``
    declared in their scenario files (never by file name).

    ``runs.metrics("wu_lin_ex1", "drrac")`` is the metrics dict of that run, or ``None``
    when it did not run or failed.
    """

    def __init__(self, outcomes):
        self._by_key: Dict[tuple, Mapping] = {}
        for o in outcomes:
            if o.status == "ok" and o.metrics and o.experiment:
                self._by_key.setdefault((o.experiment, o.variant), o.metrics)

    def metrics(self, experiment: str, variant: str = "") -> Optional[Mapping]:
        return self._by_key.get((experiment, variant))


#: Numerical noise of the metrics claims are judged on, relative: the largest relative
#: change of a claim's metric between a scenario's shipped integration and one 1000×
#: tighter with 10× smaller steps.  Measured on the Wu & Lin runs (shipped at RK3, accuracy
#: 1e-4) at 6e-5; ``bench/bench_claim_noise.py`` remeasures any family, and
#: ``tests/test_wu_lin_measures.py`` checks every Wu & Lin scenario against this bound.
#: Runs are deterministic: the same scenario on the same machine gives bit-identical
#: metrics, so run-to-run noise is zero.
NUMERICAL_NOISE_REL = 1e-4
#: A claim holds only when its measurement clears the threshold by more than this many
#: times the numerical noise (:func:`clears`).
NOISE_FACTOR = 10.0


def clears(value: float, threshold: float, *, below: bool = False,
           atol: float = 0.0) -> Tuple[bool, float]:
    """``(holds, margin)`` of the test ``value > threshold`` (``below``: ``value <
    threshold``), where ``margin`` is the signed distance past the threshold and the test
    holds only when the margin exceeds the noise band ``NOISE_FACTOR ×
    (NUMERICAL_NOISE_REL × max(|value|, |threshold|) + atol)``: a difference inside the
    numerical noise never holds.  ``atol``: an absolute noise floor (for metrics near 0)."""
    value, threshold = float(value), float(threshold)
    margin = threshold - value if below else value - threshold
    band = NOISE_FACTOR * (NUMERICAL_NOISE_REL * max(abs(value), abs(threshold)) + atol)
    return bool(np.isfinite(margin) and margin > band), margin


def claim_row(section: str, source: str, claim: str, measured: str,
              holds: Optional[bool], *, condition: str = "", margin: str = "") -> dict:
    """One row of a report's claim table: the claim, where the paper makes it, what was
    measured and whether it holds; ``condition`` states the test applied (thresholds),
    ``margin`` how far the measurement is from failing it.  ``holds=None``: not tested
    (``measured`` says why; see :func:`not_tested`)."""
    return {"section": section, "source": source, "claim": claim, "measured": measured,
            "holds": None if holds is None else bool(holds), "condition": condition,
            "margin": margin}


def not_tested(section: str, source: str, claim: str, needs, runs, *,
               condition: str = "") -> dict:
    """The row of a claim that cannot be tested because runs it needs are missing:
    ``needs`` = ``[(experiment, variant), ...]``; the row names those absent or failed."""
    missing = [f"{e}/{v}" if v else e for e, v in needs if runs.metrics(e, v) is None]
    return claim_row(section, source, claim,
                     "not tested: no successful run of " + ", ".join(missing), None,
                     condition=condition)
