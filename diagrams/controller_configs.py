"""Controller parameter sets, one dataclass per controller family (YAML tags ``!Name``).

Each is part of the scenario schema (:mod:`diagrams.scenario`); ``validate()`` checks what
can be checked without the robot (signs, choices). Shape checks against the robot and
positive-definiteness happen when the block is built, with the same field names.
"""


import dataclasses as dc
from typing import List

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


#: Every controller family's config, in the order of the YAML choice.
CONTROLLER_CONFIGS = (JointPd, ResolvedAcceleration)
