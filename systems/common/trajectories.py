"""Task-space reference trajectories: a straight Cartesian line between two poses.

:class:`CartesianLine` moves a frame from pose ``X_0`` to pose ``X_1`` along a path
parameter ``s ∈ [0, 1]``:

.. math::

    p(s) = p_0 + s\\,(p_1 - p_0), \\qquad
    R(s) = R_0\\,\\mathrm{Rot}(s\\,\\theta\\,\\mathbf{u}), \\quad
    R_0^T R_1 = \\mathrm{Rot}(\\theta\\,\\mathbf{u}),\\ \\theta \\in [0, \\pi],   \\tag{1}

i.e. the position is interpolated linearly and the orientation by spherical linear
interpolation (slerp, the shortest great arc of the unit quaternions; for θ = π, where the
shortest arc is not unique, the axis Drake's ``ToAngleAxis`` returns is used).  The
rotation axis is fixed in the world, ``ω̂ = R_0 u`` (``R(s) = Rot(s θ R_0 u) R_0``), so the
task twist and acceleration (world frame, rows ``[ω; v]`` as in :mod:`systems.common.kinematics`)
are

.. math::

    V(s, \\dot s) = \\begin{bmatrix} \\theta R_0 \\mathbf{u} \\\\ p_1 - p_0 \\end{bmatrix}
    \\dot s, \\qquad
    \\dot V = \\begin{bmatrix} \\theta R_0 \\mathbf{u} \\\\ p_1 - p_0 \\end{bmatrix}
    \\ddot s.   \\tag{2}

The time law ``s(t)`` (:data:`TIME_LAWS`) goes from 0 at ``start_time`` to 1 at
``start_time + duration`` and is held outside that interval (0 before, 1 after):

* ``"quintic"`` (default): ``s = 10τ³ − 15τ⁴ + 6τ⁵``, ``τ = (t − t_0)/duration``: zero
  velocity and acceleration at both ends; peak ``ṡ = 15/(8 duration)`` at mid-time;
* ``"linear"``: ``s = τ``: constant speed ``1/duration`` (velocity jumps at the ends);
* ``"trapezoidal"``: constant acceleration for the first fraction ``f`` of the duration
  (``accel_fraction``, ``0 < f ≤ 0.5``, default 1/3), constant speed, then constant
  deceleration for the last fraction ``f``:

  .. math::

      s = \\frac{1}{1 - f}\\begin{cases}
          \\tau^2 / (2f) & \\tau < f \\\\
          \\tau - f/2 & f \\le \\tau \\le 1 - f \\\\
          1 - f - (1 - \\tau)^2 / (2f) & \\tau > 1 - f
      \\end{cases}

  peak ``ṡ = 1/((1 − f) duration)``, ``|s̈| = 1/(f (1 − f) duration²)`` (``ṡ`` continuous,
  ``s̈`` piecewise constant; ``f = 0.5`` is the triangular profile).
  :func:`trapezoid_accel_fraction` gives ``f`` for a path of a given length, duration and
  peak speed (``f = 1 − length/(peak_speed · duration)``).

Pure functions :func:`line_pose`, :func:`line_twist`, :func:`line_acceleration` and
:func:`time_law` give the same values as the block, for tests and for open-loop use.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import LeafSystem, ValueProducer

from systems.common.kinematics import POSE_VECTOR_SIZE, pose_vector
from systems.common.validation import ParameterError, finite, one_of, positive

__all__ = [
    "TIME_LAWS",
    "CartesianLine",
    "line_acceleration",
    "line_pose",
    "line_twist",
    "time_law",
    "trapezoid_accel_fraction",
]

#: Names accepted by ``time_law`` / ``CartesianLine(time_law=...)``.
TIME_LAWS: tuple[str, ...] = ("quintic", "linear", "trapezoidal")

#: ``accel_fraction`` of the ``"trapezoidal"`` law when none is given (equal thirds).
DEFAULT_ACCEL_FRACTION = 1.0 / 3.0

# Below this angle (rad) R_0ᵀR_1 counts as the identity (no rotation along the line).
_NO_ROTATION = 1e-14


def _check_pose(name: str, X) -> RigidTransform:
    if not isinstance(X, RigidTransform):
        raise ParameterError(name, f"expected a pydrake RigidTransform, got {type(X).__name__}")
    M = X.GetAsMatrix4()
    if not np.all(np.isfinite(M)):
        raise ParameterError(name, "expected finite entries")
    R = M[:3, :3]
    if np.abs(R.T @ R - np.eye(3)).max() > 1e-9 or np.linalg.det(R) <= 0.0:
        raise ParameterError(name, "expected a proper rotation (RᵀR = I, det R = 1)")
    return X


class _Line:
    """Precomputed quantities of the line ``X_0 → X_1`` (eqs. 1-2)."""

    __slots__ = ("R0", "X0", "X1", "axis_W", "dp", "p0", "rate", "theta", "u")

    def __init__(self, X0: RigidTransform, X1: RigidTransform):
        self.X0, self.X1 = X0, X1
        self.p0 = np.asarray(X0.translation(), float)
        self.dp = np.asarray(X1.translation(), float) - self.p0
        self.R0 = X0.rotation()
        aa = (X0.rotation().inverse() @ X1.rotation()).ToAngleAxis()
        self.theta = float(aa.angle())
        self.u = np.asarray(aa.axis(), float)
        if self.theta < _NO_ROTATION:
            self.theta, self.u = 0.0, np.array([0.0, 0.0, 1.0])
        # d/ds of the task vector: [θ R_0 u; p_1 − p_0] (eq. 2).
        self.axis_W = self.theta * (self.R0.matrix() @ self.u)
        self.rate = np.concatenate([self.axis_W, self.dp])

    def pose(self, s: float) -> RigidTransform:
        if s == 0.0:
            return self.X0
        if s == 1.0:
            return self.X1
        R = self.R0 @ RotationMatrix(AngleAxis(s * self.theta, self.u))
        return RigidTransform(R, self.p0 + s * self.dp)


def _check_s(s) -> float:
    try:
        value = float(s)
    except (TypeError, ValueError) as exc:
        raise ParameterError("s", f"expected a number in [0, 1], got {s!r}") from exc
    if not 0.0 <= value <= 1.0:
        raise ParameterError("s", f"expected a number in [0, 1], got {s!r}")
    return value


def line_pose(X0, X1, s) -> RigidTransform:
    """Pose at path parameter ``s ∈ [0, 1]`` of the line ``X0 → X1`` (eq. 1); exactly
    ``X0`` at ``s = 0`` and ``X1`` at ``s = 1``."""
    line = _Line(_check_pose("X0", X0), _check_pose("X1", X1))
    return line.pose(_check_s(s))


def line_twist(X0, X1, s, sdot) -> np.ndarray:
    """World twist ``[ω; v]`` (6) at ``s`` moving at ``ṡ = sdot`` (eq. 2; independent of
    ``s``, which is only checked)."""
    _check_s(s)
    line = _Line(_check_pose("X0", X0), _check_pose("X1", X1))
    return line.rate * float(sdot)


def line_acceleration(X0, X1, s, sdot, sddot) -> np.ndarray:
    """World spatial acceleration ``[ω̇; v̇]`` (6) of the moving frame's origin (eq. 2): the
    axis is fixed, so it is the twist direction times ``s̈`` (``sdot`` is unused)."""
    _check_s(s)
    line = _Line(_check_pose("X0", X0), _check_pose("X1", X1))
    return line.rate * float(sddot)


def _time_law(kind: str, t: float, start_time: float, duration: float,
              accel_fraction: float = DEFAULT_ACCEL_FRACTION):
    tau = (t - start_time) / duration
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0
    if kind == "linear":
        return tau, 1.0 / duration, 0.0
    if kind == "trapezoidal":
        f = accel_fraction
        peak = 1.0 / (1.0 - f)        # ds/dτ while cruising
        acc = peak / f                # |d²s/dτ²| while accelerating / decelerating
        if tau < f:
            s, ds, dds = 0.5 * acc * tau * tau, acc * tau, acc
        elif tau <= 1.0 - f:
            s, ds, dds = peak * (tau - 0.5 * f), peak, 0.0
        else:
            r = 1.0 - tau
            s, ds, dds = 1.0 - 0.5 * acc * r * r, acc * r, -acc
        return s, ds / duration, dds / (duration * duration)
    t2 = tau * tau
    s = t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2)
    ds = 30.0 * t2 * (1.0 - 2.0 * tau + t2)           # 30τ²(1 − τ)²
    dds = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2)  # 60τ(1 − τ)(1 − 2τ)
    return s, ds / duration, dds / (duration * duration)


def _check_accel_fraction(kind: str, accel_fraction) -> float:
    """The ``accel_fraction`` to use with time law ``kind`` (``None``: the default)."""
    if accel_fraction is None:
        return DEFAULT_ACCEL_FRACTION
    if kind != "trapezoidal":
        raise ParameterError(
            "accel_fraction", f"only the 'trapezoidal' time law takes it (time law {kind!r})")
    try:
        f = float(accel_fraction)
    except (TypeError, ValueError) as exc:
        raise ParameterError("accel_fraction",
                             f"expected a number in (0, 0.5], got {accel_fraction!r}") from exc
    if not (np.isfinite(f) and 0.0 < f <= 0.5):
        raise ParameterError("accel_fraction",
                             f"expected a number in (0, 0.5], got {accel_fraction!r}")
    return f


def time_law(kind: str, t, start_time: float = 0.0, duration: float = 1.0,
             accel_fraction=None):
    """``(s, ṡ, s̈)`` of time law ``kind`` (:data:`TIME_LAWS`) at time ``t``.

    ``accel_fraction`` (``"trapezoidal"`` only; default 1/3): the fraction of ``duration``
    spent accelerating (and decelerating), ``0 < f ≤ 0.5``.
    """
    one_of("time_law", kind, TIME_LAWS)
    duration = positive("duration", duration)
    start_time = finite("start_time", start_time)
    f = _check_accel_fraction(kind, accel_fraction)
    return _time_law(kind, float(t), start_time, duration, f)


def trapezoid_accel_fraction(length, duration, peak_speed) -> float:
    """``accel_fraction`` of the trapezoidal law covering ``length`` (m, or rad) in
    ``duration`` (s) with cruising speed ``peak_speed``: ``f = 1 − length/(peak_speed ·
    duration)``.

    Needs ``length < peak_speed · duration ≤ 2 length`` (at ``peak_speed · duration =
    length`` the speed would be constant — the ``"linear"`` law —, above ``2 length`` the
    peak is never reached).  Sciavicco & Siciliano's path, 0.24535 m in 3 s at 0.12 m/s:
    ``f = 0.31847``, an acceleration time of 0.9554 s.
    """
    length = positive("length", length)
    duration = positive("duration", duration)
    peak_speed = positive("peak_speed", peak_speed)
    travel = peak_speed * duration
    if travel <= length:
        raise ParameterError(
            "peak_speed", f"peak_speed · duration = {travel:g} must exceed the length "
            f"{length:g} (a slower peak cannot cover it; equal is the 'linear' law)")
    if travel > 2.0 * length:
        raise ParameterError(
            "peak_speed", f"peak_speed · duration = {travel:g} exceeds twice the length "
            f"{length:g}: the peak speed is never reached (at most {2 * length / duration:g})")
    return min(0.5, 1.0 - length / travel)



class CartesianLine(LeafSystem):
    """A straight-line task trajectory from ``X_0`` to ``X_1`` (float only).

    .. pydrake_system::

        name: CartesianLine
        output_ports:
        - desired_pose
        - desired_twist
        - desired_acceleration

    Parameters
    ----------
    X_0, X_1 : RigidTransform
        Start and end poses of the frame in the world.
    duration : float
        Time (s) to go from ``X_0`` to ``X_1``, > 0.
    start_time : float
        Time (s) at which the motion starts; the pose is ``X_0`` before and ``X_1`` after
        ``start_time + duration``.
    time_law : str
        ``"quintic"`` (default), ``"linear"`` or ``"trapezoidal"``, see the module
        docstring.
    accel_fraction : float, optional
        ``"trapezoidal"`` only: the fraction of ``duration`` spent accelerating (and
        decelerating), ``0 < f ≤ 0.5``, default 1/3 (:func:`trapezoid_accel_fraction`
        computes it from a peak speed).

    Ports
    -----
    ``desired_pose`` (12): ``[p; vec(R)]`` column-major, the format of
    :func:`systems.common.kinematics.pose_vector`; ``desired_twist`` (6) and
    ``desired_acceleration`` (6): ``[ω; v]`` and its derivative in the world frame
    (eq. 2).  All three depend on time only and are computed together, once per context
    (one cache entry).
    """

    def __init__(self, X_0, X_1, duration, start_time=0.0, time_law="quintic",
                 accel_fraction=None):
        super().__init__()
        self._line = _Line(_check_pose("X_0", X_0), _check_pose("X_1", X_1))
        self._duration = positive("duration", duration)
        self._start_time = finite("start_time", start_time)
        self._time_law = one_of("time_law", time_law, TIME_LAWS)
        self._accel_fraction = _check_accel_fraction(time_law, accel_fraction)

        def calc(context, value):
            value.set_value(self.evaluate(context.get_time()))

        total = POSE_VECTOR_SIZE + 12
        entry = self.DeclareCacheEntry(
            description="line reference (pose, twist, acceleration)",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(np.zeros(total)), calc=calc),
            prerequisites_of_calc={self.time_ticket()},
        )
        for name, start, size in (("desired_pose", 0, POSE_VECTOR_SIZE),
                                  ("desired_twist", POSE_VECTOR_SIZE, 6),
                                  ("desired_acceleration", POSE_VECTOR_SIZE + 6, 6)):
            def out(context, output, start=start, stop=start + size):
                output.SetFromVector(entry.Eval(context)[start:stop])

            self.DeclareVectorOutputPort(name, size, out,
                                         prerequisites_of_calc={entry.ticket()})

    @property
    def duration(self) -> float:
        return self._duration

    @property
    def start_time(self) -> float:
        return self._start_time

    @property
    def end_time(self) -> float:
        return self._start_time + self._duration

    def path_parameter(self, t: float):
        """``(s, ṡ, s̈)`` at time ``t``."""
        return _time_law(self._time_law, float(t), self._start_time, self._duration,
                         self._accel_fraction)

    @property
    def accel_fraction(self) -> float:
        """The ``"trapezoidal"`` law's fraction ``f`` (the default 1/3 for the others,
        where it is unused)."""
        return self._accel_fraction

    def pose(self, t: float) -> RigidTransform:
        """The desired pose at time ``t``."""
        return self._line.pose(self.path_parameter(t)[0])

    def max_speed(self) -> float:
        """``max_t |V(t)|`` (2-norm of ``[ω; v]``, mixed rad/s and m/s)."""
        peak = {"quintic": 15.0 / 8.0, "linear": 1.0,
                "trapezoidal": 1.0 / (1.0 - self._accel_fraction)}[self._time_law]
        return float(np.linalg.norm(self._line.rate)) * peak / self._duration

    def evaluate(self, t: float) -> np.ndarray:
        """``[desired_pose (12); desired_twist (6); desired_acceleration (6)]`` at ``t``."""
        s, sdot, sddot = self.path_parameter(t)
        rate = self._line.rate
        return np.concatenate([pose_vector(self._line.pose(s)), rate * sdot, rate * sddot])
