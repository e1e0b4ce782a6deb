"""The parameter record of the resolved-acceleration controller (Wu & Lin 1996).

:class:`ResolvedAccelerationParams` is what
:class:`systems.resolved_acceleration.blocks.ResolvedAccelerationController` is
parameterised by: one frozen dataclass, checked once, on construction, each error a
:class:`~systems.common.validation.ParameterError` naming the field. The scenario's
``!ResolvedAcceleration`` controller is this record (plus the model perturbation), so its
YAML keys are these fields. What needs the arm (a held joint index within the arm, the
hold angles) is checked by :meth:`ResolvedAccelerationParams.hold`, which the block calls
with the arm's number of joints.

The damping schedule is not a nested record: it is made from the record's own fields
(``damping``, ``rho_max``, ``sigma_0``, ``rho``) by
:meth:`ResolvedAccelerationParams.damping_schedule`, the one place that builds it, so the
scenario files keep their flat keys.
"""

import dataclasses as dc
from typing import List, Optional

import numpy as np

from systems.common.kinematics import ORIENTATION_ERRORS, ORIENTATION_SCALES, task_rows
from systems.common.sampling import check_period
from systems.common.validation import (
    ParameterError,
    as_finite_vector,
    one_of,
    positive,
    symmetric_positive_definite,
)
from systems.resolved_acceleration.damping import (
    DAMPING_SCHEDULES,
    ConstantDamping,
    GaussianShoulderDamping,
)
from systems.resolved_acceleration.kernels import METHODS

__all__ = ["ResolvedAccelerationParams", "scalar_or_matrix"]


def scalar_or_matrix(K):
    """``k`` when the m×m gain ``K`` is ``k I`` (cheaper in the hot path), else ``K``."""
    d = float(K[0, 0])
    if np.array_equal(K, d * np.eye(K.shape[0])):
        return d
    return K


@dc.dataclass(frozen=True)
class ResolvedAccelerationParams:
    """The parameters of the resolved-acceleration controller, checked on construction.

    ``method``: ``rac`` (exact/pseudo inverse, eq. 6), ``darac`` (damped least squares on
    accelerations, eq. 12) or ``drrac`` (damped rate, eq. 23).

    ``task``: the rows of the task, a name of
    :data:`systems.common.kinematics.TASK_ROWS` (``position``, ``orientation``, ``full``,
    ``xy``, ``planar``; from Python also a sequence of row indices of ``[ω; v]``).

    ``orientation_error``: the orientation error's kind
    (:data:`systems.common.kinematics.ORIENTATION_ERRORS`); ``orientation_scale``:
    ``unit_gain`` (the half-angle errors, ``quaternion`` and ``rodrigues``, doubled so that
    K_P is the small-angle rotational stiffness: 64/16 is the spec's double pole at −8) or
    ``as_defined`` (the vectors as printed, stiffness K_P/2).

    ``K_P``, ``K_D``: the task gains (paper: 64 and 16), one value times I; from Python
    also one per task row (a diagonal) or a symmetric positive-definite m×m matrix, m the
    number of task rows.

    ``period``: sample period δt (s, zero-order hold; paper: 3 ms); 0 = continuous, not for
    DRRAC, whose rate damping is a step over δt (eq. 21).

    ``damping``: the schedule ρ(σ_min), ``wu_lin_eq26`` (eq. 26 with ``rho_max`` and
    ``sigma_0``) or ``constant`` (``rho``; boundary touches counted against ``sigma_0``):
    :meth:`damping_schedule`. Every one of the three values is checked whichever schedule
    is chosen (``rho_max``, ``sigma_0`` > 0, ``rho`` >= 0). From Python, ``damping`` may
    also be a schedule of one's own (a callable ``σ_min -> ρ`` with a ``threshold``
    attribute, e.g. a ``GaussianShoulderDamping`` with another ``width``), used as is.
    Unused by RAC.

    ``held_joints``: 0-based indices of joints held at their initial angles by a
    joint-space PD (gains ``hold_K_P``, ``hold_K_D``; omitted: the task's K_P and K_D,
    which must then be scalars) instead of serving the task. The paper's position-only
    examples (1 and 2) hold the PUMA's wrist, ``[3, 4, 5]``.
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
    orientation_scale: str = "unit_gain"
    held_joints: List[int] = dc.field(default_factory=list)
    hold_K_P: Optional[float] = None
    hold_K_D: Optional[float] = None

    def __post_init__(self):
        one_of("method", self.method, METHODS)
        self.rows()
        one_of("orientation_error", self.orientation_error, ORIENTATION_ERRORS)
        one_of("orientation_scale", self.orientation_scale, ORIENTATION_SCALES)
        self.gain_matrices()
        check_period(self.period)
        if self.method == "drrac" and self.period == 0:
            raise ParameterError(
                "period", "expected a period > 0 s for DRRAC: its rate damping is a step "
                "over the sample period δt (Wu & Lin 1996, eq. 21), so the law has no "
                "continuous form; a loop to linearise: method: darac (or rac) with period: 0")
        if isinstance(self.damping, str):
            one_of("damping", self.damping, DAMPING_SCHEDULES)
        elif not (callable(self.damping) and hasattr(self.damping, "threshold")):
            raise ParameterError("damping", "expected a schedule name or, from Python, a "
                                 "schedule sigma_min -> rho with a threshold attribute, got "
                                 f"{self.damping!r}")
        # each schedule checks its own values (e.g. a sigma_0 too small to square)
        GaussianShoulderDamping(rho_max=self.rho_max, sigma_0=self.sigma_0)
        ConstantDamping(self.rho, threshold=self.sigma_0)
        held = self.held_joints
        if (isinstance(held, (str, bytes)) or not hasattr(held, "__len__")
                or any(isinstance(j, (bool, np.bool_)) or not isinstance(j, (int, np.integer))
                       or j < 0 for j in held)
                or len(set(held)) != len(held)):
            raise ParameterError("held_joints", "expected distinct joint indices >= 0 "
                                                f"(0-based), got {held!r}")
        self.hold_gains()

    def rows(self) -> tuple:
        """The task's row indices of ``[ω; v]``."""
        try:
            return task_rows(self.task)
        except ParameterError as exc:
            raise ParameterError("task", exc.detail) from None

    def gain_matrices(self):
        """``(K_P, K_D)`` as symmetric positive-definite m×m matrices, m the number of task
        rows: one value means that value times I."""
        m = len(self.rows())
        return tuple(symmetric_positive_definite(name, getattr(self, name), m)
                     for name in ("K_P", "K_D"))

    def hold_gains(self):
        """``(k_p, k_d)`` of the joint hold: ``hold_K_P``, ``hold_K_D``, or when omitted
        the task's gains, which must then be scalars (``k I``). ``(0.0, 0.0)`` without
        held joints (no hold)."""
        given = [positive(name, value) if value is not None else None
                 for name, value in (("hold_K_P", self.hold_K_P), ("hold_K_D", self.hold_K_D))]
        if not len(self.held_joints):
            return 0.0, 0.0
        gains = []
        for name, value, task_gain in zip(("hold_K_P", "hold_K_D"), given,
                                          self.gain_matrices()):
            if value is None:
                value = scalar_or_matrix(task_gain)
                if not isinstance(value, float):
                    raise ParameterError(name, "needed when the task gain is not a scalar")
            gains.append(value)
        return tuple(gains)

    def hold(self, n: int, hold_positions=None):
        """``(held indices, hold angles or None)`` for an ``n``-joint arm: every held index
        within the arm, at least one joint left to the task, and one angle (rad, finite)
        per held joint in ``hold_positions`` (which is given exactly when joints are
        held)."""
        held = [int(j) for j in self.held_joints]
        if any(j >= n for j in held):
            raise ParameterError("held_joints", f"expected distinct indices in 0..{n - 1}, "
                                                f"got {list(self.held_joints)}")
        if held and len(held) == n:
            raise ParameterError("held_joints", "at least one joint must serve the task")
        if not held:
            if hold_positions is not None:
                raise ParameterError("hold_positions", "given without held_joints")
            return [], None
        if hold_positions is None:
            raise ParameterError("hold_positions", f"needs {len(held)} angles (rad), one per "
                                                   "held joint")
        return held, as_finite_vector("hold_positions", hold_positions, len(held))

    def damping_schedule(self):
        """The damping schedule ``σ_min -> ρ`` with its ``threshold``
        (:mod:`systems.resolved_acceleration.damping`): eq. (26) with ``rho_max`` and
        ``sigma_0``, or the constant ``rho``, which counts boundary touches against
        ``sigma_0`` (a constant has no plateau edge of its own)."""
        if not isinstance(self.damping, str):  # a schedule of the user's own
            return self.damping
        if self.damping == "constant":
            return ConstantDamping(self.rho, threshold=self.sigma_0)
        return GaussianShoulderDamping(rho_max=self.rho_max, sigma_0=self.sigma_0)
