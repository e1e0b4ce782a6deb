"""Controller parameter sets, one dataclass per controller family (YAML tags ``!Name``).

Each is part of the scenario schema (:mod:`diagrams.scenario`); ``validate()`` checks what
can be checked without the robot (signs, choices). Shape checks against the robot and
positive-definiteness happen when the block is built, with the same field names.
"""


import dataclasses as dc
from typing import List, Optional

import numpy as np

from diagrams.robots import ModelPerturbation


def _fail(field: str, expected: str, got) -> None:
    from diagrams.scenario import ScenarioError

    raise ScenarioError(f"controller.{field}: expected {expected}, got {got!r}")


def _check_period(value: float, allow_zero: bool, field: str = "period") -> None:
    if not np.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
        _fail(field, "a period >= 0 s (0 = continuous)" if allow_zero else "a period > 0 s",
              value)


def _check_model(model: ModelPerturbation) -> None:
    if not model.mass_scale > 0:
        _fail("model.mass_scale", "a factor > 0", model.mass_scale)
    if model.payload_kg < 0:
        _fail("model.payload_kg", "a mass >= 0 kg", model.payload_kg)
    if len(model.payload_offset) != 3:
        _fail("model.payload_offset", "3 values (m)", model.payload_offset)


@dc.dataclass
class JointPd:
    """Joint-space PD with gravity compensation (``!JointPd``).

    ``K_P``, ``K_D``: one value (times I) or one per joint (diagonal), N·m/rad and
    N·m·s/rad; ``period`` (s, 0 = continuous); ``model``: how the controller's model
    differs from the plant.
    """

    K_P: List[float] = dc.field(default_factory=lambda: [100.0])
    K_D: List[float] = dc.field(default_factory=lambda: [20.0])
    period: float = 0.0
    gravity_compensation: bool = True
    model: ModelPerturbation = dc.field(default_factory=ModelPerturbation)

    def validate(self) -> None:
        for field in ("K_P", "K_D"):
            if len(getattr(self, field)) == 0:
                _fail(field, "one gain or one per joint", getattr(self, field))
        _check_period(self.period, allow_zero=True)
        _check_model(self.model)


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
        from systems.kinematics import ORIENTATION_ERRORS, TASK_ROWS

        if self.method not in ("rac", "darac", "drrac"):
            _fail("method", "one of ['darac', 'drrac', 'rac']", self.method)
        if self.task not in TASK_ROWS:
            _fail("task", f"one of {sorted(TASK_ROWS)}", self.task)
        if self.orientation_error not in ORIENTATION_ERRORS:
            _fail("orientation_error", f"one of {list(ORIENTATION_ERRORS)}",
                  self.orientation_error)
        for field in ("K_P", "K_D"):
            if not getattr(self, field) > 0:
                _fail(field, "a gain > 0", getattr(self, field))
        _check_period(self.period, allow_zero=self.method != "drrac")
        if self.damping not in ("wu_lin_eq26", "constant"):
            _fail("damping", "one of ['constant', 'wu_lin_eq26']", self.damping)
        for field in ("rho_max", "sigma_0"):
            if not getattr(self, field) > 0:
                _fail(field, "a value > 0", getattr(self, field))
        if not self.rho >= 0:
            _fail("rho", "a value >= 0", self.rho)
        _check_model(self.model)


@dc.dataclass
class ReferenceRobot:
    """The reference-model robot of :class:`ModelReferenceAdaptive`: PD + gravity gains of
    its own reference-input law ``u_r`` (one value or one per joint, N·m/rad, N·m·s/rad),
    its payload (kg, at ``payload_frame``, default the end effector) and a payload step
    (kg, added at ``payload_step_time_s``). Its start joints are ``command.q`` (at rest)
    unless ``q0`` (degrees) is given."""

    K_P: List[float] = dc.field(default_factory=lambda: [2000.0])
    K_D: List[float] = dc.field(default_factory=lambda: [1000.0])
    payload_kg: float = 0.0
    payload_frame: str = ""
    payload_step_kg: float = 0.0
    payload_step_time_s: float = 0.0
    q0: List[float] = dc.field(default_factory=list)


@dc.dataclass
class ModelReferenceAdaptive:
    """Lyapunov-based model-reference adaptive control, Tosunoglu 1986
    (``!ModelReferenceAdaptive``).

    ``K1``, ``K2`` (negative, per joint) and optional ``K3`` (integral feedback, positive)
    place the error poles; ``Q`` (times I) is the Lyapunov weight. ``adaptation``:
    ``structure4``, ``pi`` or ``none``; ``R_gains``, ``S_gains``: three scalars (times I)
    each. ``refresh_rate_hz``: rate of the model-based terms (null = continuous; > 0).
    ``measurement_delay_s``, ``implementation_delay_s``: one-sample delays (0 = none).
    ``plant_actuator``: ``third_order`` or ``second_order`` motors on the plant.
    ``motors``: the motor tables (``t3_776`` or ``three_link``, tables 6.8/6.9).
    ``coordinates``: ``joint`` or ``hand`` (chapter 4: the error in the end-effector
    frame's ``task`` rows, as many as joints; emergency stop when ``σ_min(J)`` falls below
    ``min_singular_value`` or the hand error exceeds ``stop_tolerance`` after
    ``stop_after_s`` s, 0 = never).
    """

    K1: List[float] = dc.field(default_factory=list)
    K2: List[float] = dc.field(default_factory=list)
    K3: List[float] = dc.field(default_factory=list)
    Q: float = 1.0
    adaptation: str = "structure4"
    R_gains: List[float] = dc.field(default_factory=lambda: [2.0, 3.0, 1.0])
    S_gains: List[float] = dc.field(default_factory=lambda: [2.0, 2.0, 1.0])
    refresh_rate_hz: Optional[float] = None
    measurement_delay_s: float = 0.0
    implementation_delay_s: float = 0.0
    plant_actuator: str = "third_order"
    motors: str = "three_link"
    reference: ReferenceRobot = dc.field(default_factory=ReferenceRobot)
    coordinates: str = "joint"
    task: str = "position"
    min_singular_value: float = 1e-3
    stop_after_s: float = 0.0
    stop_tolerance: float = 1e-2

    def validate(self) -> None:
        if self.coordinates not in ("joint", "hand"):
            _fail("coordinates", "'joint' or 'hand'", self.coordinates)
        from systems.kinematics import TASK_ROWS

        if self.task not in TASK_ROWS:
            _fail("task", f"one of {sorted(TASK_ROWS)}", self.task)
        for field in ("min_singular_value", "stop_after_s", "stop_tolerance"):
            if not getattr(self, field) >= 0:
                _fail(field, "a value >= 0", getattr(self, field))
        if not self.K1 or len(self.K1) != len(self.K2):
            _fail("K2", f"as many gains as K1 ({len(self.K1)})", self.K2)
        if self.K3 and len(self.K3) != len(self.K1):
            _fail("K3", f"none or as many gains as K1 ({len(self.K1)})", self.K3)
        if not self.Q > 0:
            _fail("Q", "a weight > 0 (Q = weight x I)", self.Q)
        if self.adaptation not in ("structure4", "pi", "none"):
            _fail("adaptation", "one of ['none', 'pi', 'structure4']", self.adaptation)
        for field in ("R_gains", "S_gains"):
            values = getattr(self, field)
            if len(values) != 3 or not all(v > 0 for v in values):
                _fail(field, "three gains > 0", values)
        if self.refresh_rate_hz is not None and not (
                np.isfinite(self.refresh_rate_hz) and self.refresh_rate_hz > 0):
            _fail("refresh_rate_hz", "a rate > 0 Hz (or null for continuous)",
                  self.refresh_rate_hz)
        for field in ("measurement_delay_s", "implementation_delay_s"):
            if not getattr(self, field) >= 0:
                _fail(field, "a delay >= 0 s", getattr(self, field))
        if self.plant_actuator not in ("third_order", "second_order"):
            _fail("plant_actuator", "'third_order' or 'second_order'", self.plant_actuator)
        from diagrams.actuator_data import MOTOR_TABLES

        if self.motors not in MOTOR_TABLES:
            _fail("motors", f"one of {sorted(MOTOR_TABLES)}", self.motors)
        ref = self.reference
        for field in ("payload_kg", "payload_step_kg", "payload_step_time_s"):
            if not getattr(ref, field) >= 0:
                _fail(f"reference.{field}", "a value >= 0", getattr(ref, field))


#: Every controller family's config, in the order of the YAML choice.
CONTROLLER_CONFIGS = (JointPd, ResolvedAcceleration, ModelReferenceAdaptive)
