"""Tip paths of the Trussarm experiments (Lee 2000, chapters 5 and 6), as data and as a block.

All paths lie in the arm's xz-plane (y = 0 relative to their centre), the plane of the
thesis's tracking and velocity-tracking runs. Units: metres, seconds.

:func:`square_control_points`
    The square of the tracking runs: side ``side`` (10 cm in the thesis) traversed
    clockwise as seen from −y (x to the right, z up) starting from the corner
    ``centre + (−side/2, 0, −side/2)`` (the thesis's "(−5, 0, −5) cm"), at ``speed``
    (1.25 cm/s), with ``points_per_side`` control points per side (2 in the thesis: 8
    control points 4 s apart).
:func:`circle_control_points`
    The circle of the tracking runs, ``xᵢ = c + r (cos Ωᵢ, 0, sin Ωᵢ)``, ``Ωᵢ = 2πi/n``,
    traversed at ``speed`` along the arc.
:class:`CircularReference`
    The velocity-tracking study's reference (thesis section 5.6): the circle traversed at
    the angular rate ``Ω̇``; outputs the exact position and velocity, and the velocity
    *held* at the ``n_t`` trajectory points (``Ωᵢ = 2πi/n_t``, the value at ``Ωᵢ`` used
    until ``Ωᵢ₊₁``), which is what a resolved-motion-rate controller driven by ``n_t``
    points receives.

Control points come with a leading dwell (the first point repeated): the arm settles at the
start, where the fine layer converges before the path begins (thesis chapter 6: fine
positioning acts once coarse positioning has brought the tip close to the target).
"""

import dataclasses as dc
from typing import List, Optional

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from systems.common.sampling import declare_samples
from systems.common.validation import (
    ParameterError,
    as_finite_vector,
    positive,
    record_or_fields,
    whole_number,
)

__all__ = ["square_control_points", "circle_control_points", "CircleParams",
           "CircularReference"]


#: The most control steps a dwell may hold the first point for: the coarse layer solves
#: the configuration of every control point when it is made (about 2 ms each), and a fast
#: path with a long dwell would otherwise ask for millions (or an array beyond memory).
MAX_DWELL_STEPS = 10_000


def _with_dwell(points: np.ndarray, step: float, dwell: float):
    """``(times, points)`` with the first point held ``dwell`` s (rounded up to whole
    steps, at most :data:`MAX_DWELL_STEPS`) before the path starts; consecutive points are
    ``step`` s apart."""
    if dwell < 0 or not np.isfinite(dwell):
        raise ParameterError("dwell", f"expected a finite time >= 0 s, got {dwell!r}")
    if not dwell / step <= MAX_DWELL_STEPS:
        raise ParameterError(
            "dwell", f"expected at most {MAX_DWELL_STEPS} control steps of dwell "
                     f"({MAX_DWELL_STEPS * step:.3g} s at {step:.3g} s a step: a slower path "
                     f"or a shorter dwell), got {dwell:g} s")
    repeats = int(np.ceil(dwell / step - 1e-12))
    points = np.vstack([np.repeat(points[:1], repeats, axis=0), points])
    return step * np.arange(len(points)), points


def square_control_points(centre, side: float = 0.10, speed: float = 0.0125,
                          points_per_side: int = 2, dwell: float = 0.0):
    """Control points ``(times (K,), points (K, 3))`` of the tracking square (see the
    module docstring); the last point closes the square on the first corner."""
    c = as_finite_vector("centre", centre, 3)
    side = positive("side", side)
    speed = positive("speed", speed)
    points_per_side = whole_number("points_per_side", points_per_side)
    h = side / 2
    corners = np.array([[-h, -h], [-h, h], [h, h], [h, -h], [-h, -h]])  # (x, z), clockwise
    xz = []
    for a, b in zip(corners[:-1], corners[1:]):
        for s in np.arange(points_per_side) / points_per_side:
            xz.append(a + s * (b - a))
    xz.append(corners[-1])
    xz = np.asarray(xz)
    points = c + np.column_stack([xz[:, 0], np.zeros(len(xz)), xz[:, 1]])
    step = side / points_per_side / speed
    return _with_dwell(points, step, dwell)


def circle_control_points(centre, radius: float = 0.10, speed: float = 0.0125,
                          points: int = 8, dwell: float = 0.0):
    """Control points ``(times, points)`` of the tracking circle, ``points`` per turn
    (Ωᵢ = 2πi/points, the last point closing the circle), ``speed`` along the arc (m/s);
    the points are joined by chords."""
    c = as_finite_vector("centre", centre, 3)
    radius = positive("radius", radius)
    speed = positive("speed", speed)
    points = whole_number("points", points, 3)
    omega = 2 * np.pi * np.arange(points + 1) / points
    xyz = c + radius * np.column_stack([np.cos(omega), np.zeros_like(omega), np.sin(omega)])
    step = 2 * np.pi * radius / points / speed
    return _with_dwell(xyz, step, dwell)


#: The most trajectory points of a :class:`CircularReference`: one sample per point, and
#: the thesis's largest n_t is 1,000; the bound keeps a run to minutes (a choice).
MAX_POINTS = 10_000


@dc.dataclass(frozen=True)
class CircleParams:
    """The parameters of :class:`CircularReference`, checked once, on construction: the
    circle ``c + r (cos Ωt, 0, sin Ωt)`` with ``centre`` c (m), ``radius`` r (m), ``rate``
    Ω̇ (rad/s) and the number of trajectory ``points`` n_t (3 to :data:`MAX_POINTS`). The
    defaults are the thesis's velocity-tracking circle (section 5.6: c = (0, 0, 1.75) m,
    r = 0.4 m, 1 rad/s) at its smallest n_t, 20."""

    centre: List[float] = dc.field(default_factory=lambda: [0.0, 0.0, 1.75])
    radius: float = 0.4
    rate: float = 1.0
    points: int = 20

    def __post_init__(self):
        as_finite_vector("centre", self.centre, 3)
        positive("radius", self.radius)
        positive("rate", self.rate)
        if whole_number("points", self.points, 3) > MAX_POINTS:
            raise ParameterError("points", f"expected a whole number in 3..{MAX_POINTS}, got "
                                           f"{self.points!r}")


class CircularReference(LeafSystem):
    """The velocity-tracking reference: ``x_d(t) = c + r (cos Ωt, 0, sin Ωt)``.

    .. pydrake_system::

        name: CircularReference
        output_ports:
        - position
        - velocity
        - held_velocity

    ``position`` and ``velocity`` are exact at ``t``; ``held_velocity`` is the velocity at
    the last of the ``points`` trajectory points passed, ``Ωᵢ = 2πi/points ≤ Ωt``
    (a zero-order hold in Ω; the thesis's ``n_t``). ``rate`` is ``Ω̇`` (rad/s).
    ``params``: the :class:`CircleParams`, or its fields as keywords (never both).
    """

    def __init__(self, params: Optional[CircleParams] = None, **fields):
        super().__init__()
        params = record_or_fields(CircleParams, params, fields)
        self._params = params
        self._c = np.asarray(params.centre, float)
        self._r = float(params.radius)
        self._w = float(params.rate)
        self._n = int(params.points)
        self.DeclareVectorOutputPort("position", 3, self._position,
                                     prerequisites_of_calc={self.time_ticket()})
        self.DeclareVectorOutputPort("velocity", 3, self._velocity,
                                     prerequisites_of_calc={self.time_ticket()})
        # the held velocity is a discrete state sampled at the trajectory points, so the
        # simulator steps exactly to each switch instead of bracketing a jump
        self._held_index = self.DeclareDiscreteState(3)
        declare_samples(self, self.period, self._sample)
        self.DeclareStateOutputPort("held_velocity", self._held_index)

    @property
    def params(self) -> CircleParams:
        """The parameter record the block was built with."""
        return self._params

    @property
    def period(self) -> float:
        """Time between trajectory points (s): ``2π / (points Ω̇)``."""
        return 2 * np.pi / (self._n * self._w)

    def position_at(self, t):
        a = self._w * np.asarray(t, float)
        return self._c + self._r * np.stack([np.cos(a), np.zeros_like(a), np.sin(a)], -1)

    def velocity_at(self, t):
        a = self._w * np.asarray(t, float)
        return self._r * self._w * np.stack([-np.sin(a), np.zeros_like(a), np.cos(a)], -1)

    def held_velocity_at(self, t):
        i = np.floor(np.asarray(t, float) / self.period + 1e-9)
        return self.velocity_at(i * self.period)

    def _position(self, context, output: BasicVector):
        output.SetFromVector(self.position_at(context.get_time()))

    def _velocity(self, context, output: BasicVector):
        output.SetFromVector(self.velocity_at(context.get_time()))

    def _sample(self, context, discrete_state):
        discrete_state.get_mutable_vector(self._held_index).SetFromVector(
            self.held_velocity_at(context.get_time()))
