"""Damping schedules ρ(σ_min) for damped resolved-acceleration control.

A schedule maps the smallest singular value ``σ_min`` of the task Jacobian to a damping
factor ``ρ >= 0`` used by the damped-least-squares kernels of
:mod:`systems.resolved_acceleration.kernels` (Wu & Lin, IFAC 1996, eq. 26).

Every schedule has the same small interface:

``schedule(sigma_min: float) -> float``
    The damping factor.  It is evaluated once per controller sample, so it is plain
    Python arithmetic (``math.exp``), with no NumPy overhead and no argument checks.

``schedule.threshold: float``
    The ``σ_min`` below which the arm counts as being *on the damping boundary*.  Metrics
    count a "boundary touch" whenever ``sigma_min < schedule.threshold``.  For eq. (26)
    this is the plateau edge ``σ_0`` (0.02): below it the damping is saturated at
    ``ρ_max``.

How the output is used.  DARAC (eq. 12) uses the value as ρ in ``(JᵀJ + ρ² I)⁻¹ Jᵀ``.
DRRAC (eqs. 22–23) is damped with ``ρ_r = ρ δt``, but the paper schedules ρ_r "with the
same law" as ρ, so :func:`systems.resolved_acceleration.kernels.resolve_acceleration` uses the
schedule's output **as ρ_r directly** (it does *not* multiply it by δt).  To get
``ρ_r = ρ δt`` instead, build the schedule with ``rho_max`` (or ``rho``) scaled by δt.

:data:`DAMPING_SCHEDULES` maps names used in scenario files to the classes.
"""

from __future__ import annotations

import math
from types import MappingProxyType

from systems.common.validation import ParameterError, positive

__all__ = ["GaussianShoulderDamping", "ConstantDamping", "DAMPING_SCHEDULES"]


class GaussianShoulderDamping:
    """Eq. (26) of Wu & Lin (1996): a plateau at ``rho_max`` with a Gaussian shoulder.

    Piecewise reading (default, ``piecewise=True``)::

        ρ(σ) = ρ_max                               if σ < σ_0
        ρ(σ) = ρ_max · exp(−w (σ − σ_0)²)          otherwise

    Alternative (non-piecewise) reading, ``piecewise=False``::

        ρ(σ) = ρ_max · exp(−w σ²)

    with ``w = width``, by default ``1 / (2 σ_0²)`` (1250 for σ_0 = 0.02), i.e. a Gaussian
    whose standard deviation is σ_0.  Both readings are continuous and non-increasing in
    σ ≥ 0, and equal ρ_max at their left end (σ = σ_0, resp. σ = 0).

    ``threshold`` is ``σ_0`` in both readings: the plateau edge of the piecewise form
    (below it ρ is saturated), and one standard deviation of the Gaussian in the other
    (there ρ = ρ_max · e^{−1/2} with the default width).

    Parameters: ``rho_max > 0`` (0.02), ``sigma_0 > 0`` (0.02), ``width > 0`` or ``None``.
    Invalid values raise :class:`~systems.common.validation.ParameterError` naming the parameter.
    """

    __slots__ = ("rho_max", "sigma_0", "width", "piecewise", "threshold")

    def __init__(
        self,
        rho_max: float = 0.02,
        sigma_0: float = 0.02,
        width: float | None = None,
        piecewise: bool = True,
    ) -> None:
        self.rho_max = positive("rho_max", rho_max)
        self.sigma_0 = positive("sigma_0", sigma_0)
        if width is None:
            square = 2.0 * self.sigma_0 * self.sigma_0
            if square < 1e-300:  # 1/square would not be a number
                raise ParameterError("sigma_0", f"expected a value >= 1e-150, got {sigma_0!r}")
            width = 1.0 / square
        self.width = positive("width", width)
        if not isinstance(piecewise, bool):
            raise ParameterError("piecewise", f"expected True or False, got {piecewise!r}")
        self.piecewise = piecewise
        self.threshold = self.sigma_0

    def __call__(self, sigma_min: float) -> float:
        if self.piecewise:
            d = sigma_min - self.sigma_0
            if d < 0.0:
                return self.rho_max
            return self.rho_max * math.exp(-self.width * d * d)
        return self.rho_max * math.exp(-self.width * sigma_min * sigma_min)

    def __repr__(self) -> str:
        return (
            f"GaussianShoulderDamping(rho_max={self.rho_max!r}, sigma_0={self.sigma_0!r}, "
            f"width={self.width!r}, piecewise={self.piecewise!r})"
        )

    def __eq__(self, other) -> bool:
        if not isinstance(other, GaussianShoulderDamping):
            return NotImplemented
        return (self.rho_max, self.sigma_0, self.width, self.piecewise) == (
            other.rho_max,
            other.sigma_0,
            other.width,
            other.piecewise,
        )

    def __hash__(self) -> int:
        return hash((type(self), self.rho_max, self.sigma_0, self.width, self.piecewise))


class ConstantDamping:
    """ρ(σ) = ``rho`` for every σ (``rho >= 0``; 0 gives the undamped pseudoinverse).

    A constant schedule has no boundary of its own, so ``threshold`` defaults to 0.0 —
    ``sigma_min < 0`` never holds, so no boundary touches are counted.  Pass
    ``threshold`` explicitly to count touches against some σ_min level anyway.
    """

    __slots__ = ("rho", "threshold")

    def __init__(self, rho: float, threshold: float = 0.0) -> None:
        self.rho = positive("rho", rho, allow_zero=True)
        self.threshold = positive("threshold", threshold, allow_zero=True)

    def __call__(self, sigma_min: float) -> float:
        return self.rho

    def __repr__(self) -> str:
        return f"ConstantDamping(rho={self.rho!r}, threshold={self.threshold!r})"

    def __eq__(self, other) -> bool:
        if not isinstance(other, ConstantDamping):
            return NotImplemented
        return (self.rho, self.threshold) == (other.rho, other.threshold)

    def __hash__(self) -> int:
        return hash((type(self), self.rho, self.threshold))


#: Schedule classes by the name used in scenario files (read-only: the one list of names).
DAMPING_SCHEDULES = MappingProxyType({
    "wu_lin_eq26": GaussianShoulderDamping,
    "constant": ConstantDamping,
})
