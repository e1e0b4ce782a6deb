"""Resolved-acceleration kernels: RAC, damped RAC (DARAC) and damped-rate RAC (DRRAC).

Pure float kernels (NumPy SVD) after Wu & Lin, "Damped-rate resolved-acceleration
control for manipulators", IFAC World Congress 1996.  Equation numbers refer to that
paper.

Task acceleration and computed torque
    ``[r̈; ω̇] = J q̈ + J̇ q̇`` (2); computed torque realises ``q̈ = q̈*`` (5).

Commanded task acceleration, eq. (6)
    ``a* = a_d + K_D (v_d − v) + K_P e − J̇ q̇`` with task error ``e``, task velocity
    ``v = J q̇`` and desired velocity/acceleration ``v_d``, ``a_d`` (zero for steps).
    :func:`commanded_task_acceleration`.

RAC, eq. (6)
    ``q̈* = J⁻¹ a*``; for a non-square or singular ``J`` the pseudoinverse ``J†`` is used.
    :func:`rac_acceleration`.

Damped least squares, eqs. (8)–(11)
    ``J_ρ# = (JᵀJ + ρ² I)⁻¹ Jᵀ = V diag(σᵢ / (σᵢ² + ρ²)) Uᵀ``, the minimiser of
    ``‖J x − b‖² + ρ² ‖x‖²``.  :func:`dls_inverse`.

DARAC, eq. (12)
    ``q̈* = J_ρ# a*``.  :func:`darac_acceleration`.

DRRAC, eqs. (19)–(24)
    Minimise ``‖J q̈* − a*‖² + ρ² ‖q̇*‖²`` (19) with ``q̈* = (q̇* − q̇)/δt`` (21); with
    ``ρ_r = ρ δt`` the zero-gradient condition is
    ``(JᵀJ + ρ_r² I) q̇* = JᵀJ q̇ + δt Jᵀ a*`` and the solution is (22)
    ``q̈* = (JᵀJ + ρ_r² I)⁻¹ Jᵀ (a* + J q̇/δt) − q̇/δt``, or equivalently (23)
    ``q̈* = (JᵀJ + ρ_r² I)⁻¹ Jᵀ a* − (ρ_r²/δt) (JᵀJ + ρ_r² I)⁻¹ q̇``: the DARAC term with
    damping ρ_r plus the correction (24)
    ``q̈*_c = −(1/δt) Σᵢ ρ_r²/(σᵢ² + ρ_r²) (vᵢᵀ q̇) vᵢ`` over *all* n right singular
    vectors (σᵢ = 0 for the null space of a wide J).  :func:`drrac_acceleration`,
    :func:`drrac_correction`.

Notes on the DRRAC correction
    * Along a right singular direction with σᵢ ≫ ρ_r the factor ρ_r²/(σᵢ²+ρ_r²) is
      O(ρ_r²/σᵢ²): far from singularities a square (or tall, full-rank) J gives
      DRRAC ≈ DARAC.  Along σᵢ ≪ ρ_r the factor is ≈ 1 and, with an ideal double
      integrator ``q̇⁺ = q̇ + δt q̈*``, the velocity along vᵢ is removed in one sample (25);
      what remains is the fraction σᵢ²/(σᵢ²+ρ_r²).
    * For a *wide* J (redundant arm, position-only task) the null-space directions have
      σᵢ = 0, so their factor is exactly 1 for every ρ_r > 0: DRRAC removes the
      self-motion velocity every sample, also far from singularities.  At ρ_r = 0 the
      kernels use the limit ρ_r → 0⁺, which is the minimum-norm solution of (19) without
      regularisation: ``q̈* = J† a* − (1/δt)(I − J†J) q̇``.

Damping
    ρ (DARAC) and ρ_r (DRRAC) come from a schedule of :mod:`systems.resolved_acceleration.damping` evaluated at
    ``σ_min`` (eq. 26).  :func:`resolve_acceleration` uses the schedule's output as ρ_r
    directly in DRRAC ("the same law"), it does not multiply it by δt.

Rank cut-off
    With zero damping (RAC, DARAC with ρ = 0, DRRAC with ρ_r = 0) singular values
    ``σᵢ <= rcond · σ_max`` are treated as exactly zero (their direction is dropped, as in
    :func:`numpy.linalg.pinv`); the default ``rcond`` is ``max(m, n) · eps``.  Hence RAC
    never raises on a singular J: it returns the minimum-norm least-squares solution, and
    for a nearly singular J it returns the (huge) exact inverse, which is the behaviour
    the paper sets out to fix.  With ρ > 0 no cut-off is applied.

Performance
    These kernels run at every controller sample (δt = 3 ms).  Public functions validate
    their arguments by default; pass ``check=False`` in a hot loop to skip validation
    (arguments must then already be float ndarrays of the right shapes, gains scalars or
    m×m matrices, and ``method`` one of :data:`METHODS`).  :func:`resolve_acceleration` performs a single SVD per call
    and reuses it for σ_min, the damping and the solve.
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np

from systems.singularity_robust.kernels import dls_gains, svd_apply
from systems.common.linalg import thin_svd
from systems.common.validation import (
    as_finite_matrix,
    ParameterError,
    as_finite_vector,
    one_of,
    positive,
    symmetric_positive_definite,
)

__all__ = [
    "METHODS",
    "ResolvedAcceleration",
    "smallest_singular_value",
    "commanded_task_acceleration",
    "dls_inverse",
    "rac_acceleration",
    "darac_acceleration",
    "drrac_acceleration",
    "drrac_correction",
    "resolve_acceleration",
]

#: Methods accepted by :func:`resolve_acceleration`.
METHODS = frozenset({"rac", "darac", "drrac"})

_EPS = float(np.finfo(float).eps)


class ResolvedAcceleration(NamedTuple):
    """Result of :func:`resolve_acceleration`."""

    qdd_star: np.ndarray
    """Commanded joint acceleration q̈* (length n)."""
    sigma_min: float
    """Smallest singular value of J (of its min(m, n) singular values)."""
    rho: float
    """Damping used: 0 for RAC, ρ for DARAC, ρ_r for DRRAC."""


# --------------------------------------------------------------------------- checks


def _check_rcond(rcond, J: np.ndarray) -> float:
    if rcond is None:
        return max(J.shape) * _EPS
    return positive("rcond", rcond, allow_zero=True)


# ------------------------------------------------------------- SVD-based internals


def _gains_and_keep(s: np.ndarray, rho: float, rcond: float):
    """Per-singular-value gains of the damped inverse and the 'kept' velocity fraction.

    ``gain = σ/(σ²+ρ²)`` (the DLS inverse) and ``keep = σ²/(σ²+ρ²)`` (``1 − keep`` is the
    DRRAC correction factor ρ²/(σ²+ρ²)).  At ρ = 0 (or ρ² underflowing) singular values
    at or below ``rcond·σ_max`` are treated as zero: gain 0 and keep 0.
    """
    gain = dls_gains(s, rho, rcond)  # the one DLS inverse, shared with systems.singularity_robust.kernels
    rho2 = rho * rho
    if rho2 > 0.0:
        return gain, (s * s) / (s * s + rho2)
    return gain, (s > rcond * s[0]).astype(float)


def _apply_inverse(U, gain, Vt, b):
    return svd_apply(U, gain, Vt, b)


def _drrac_from_svd(U, s, Vt, a_star, qdot, dt, rho_r, rcond):
    gain, keep = _gains_and_keep(s, rho_r, rcond)
    # Correction (24): −(1/δt) Σ_all ρ²/(σ²+ρ²)(vᵢᵀq̇)vᵢ = −(1/δt)(q̇ − V_thin diag(keep) V_thinᵀ q̇),
    # which also covers the null space of a wide J (factor 1) with the thin SVD only.
    kept = Vt.T @ (keep * (Vt @ qdot))
    return Vt.T @ (gain * (U.T @ a_star)) - (qdot - kept) / dt


# ------------------------------------------------------------------ public kernels


def smallest_singular_value(J) -> float:
    """Smallest of the min(m, n) singular values of the m×n matrix ``J``."""
    J = as_finite_matrix("J", J)
    return float(np.linalg.svd(J, compute_uv=False)[-1])


def commanded_task_acceleration(
    error,
    task_velocity,
    jdot_v,
    K_P,
    K_D,
    desired_velocity=None,
    desired_acceleration=None,
    *,
    check: bool = True,
) -> np.ndarray:
    """Commanded task acceleration of eq. (6).

    ``a* = a_d + K_D (v_d − v) + K_P e − J̇q̇``, all of length m = ``len(error)``.
    ``jdot_v`` is the bias term ``J̇ q̇``; ``desired_velocity`` and
    ``desired_acceleration`` default to zero (step commands).  With ``check=True`` the
    gains may be scalars (``k I``), diagonals or m×m matrices and must be symmetric
    positive definite; vectors must have length m and be finite.  With ``check=False``
    nothing is validated and the gains must be scalars or m×m arrays.

    Returns the m-vector ``a*``.
    """
    if check:
        e = as_finite_vector("error", error)
        m = e.size
        v = as_finite_vector("task_velocity", task_velocity, m)
        b = as_finite_vector("jdot_v", jdot_v, m)
        K_P = symmetric_positive_definite("K_P", K_P, m)
        K_D = symmetric_positive_definite("K_D", K_D, m)
        if desired_velocity is not None:
            desired_velocity = as_finite_vector("desired_velocity", desired_velocity, m)
        if desired_acceleration is not None:
            desired_acceleration = as_finite_vector(
                "desired_acceleration", desired_acceleration, m
            )
    else:
        e, v, b = error, task_velocity, jdot_v
    dv = -v if desired_velocity is None else desired_velocity - v
    a = np.dot(K_D, dv) + np.dot(K_P, e) - b
    if desired_acceleration is not None:
        a = a + desired_acceleration
    return a


def dls_inverse(J, rho: float, *, rcond: float | None = None, check: bool = True) -> np.ndarray:
    """Damped-least-squares inverse ``J_ρ# = (JᵀJ + ρ² I)⁻¹ Jᵀ`` (eqs. 8–11), n×m.

    Computed from the SVD as ``V diag(σ/(σ²+ρ²)) Uᵀ`` (no normal equations, so no
    squared condition number).  ``rho >= 0``; at ρ = 0 this is the pseudoinverse
    ``J†`` with the rank cut-off ``rcond`` (default ``max(m, n)·eps``).  Works for any
    m×n shape.
    """
    if check:
        J = as_finite_matrix("J", J)
        rho = positive("rho", rho, allow_zero=True)
    rc = _check_rcond(rcond, J) if check or rcond is None else rcond
    U, s, Vt = thin_svd(J)
    gain, _ = _gains_and_keep(s, rho, rc)
    return (Vt.T * gain) @ U.T


def rac_acceleration(J, a_star, *, rcond: float | None = None, check: bool = True) -> np.ndarray:
    """RAC joint acceleration ``q̈* = J⁻¹ a*`` (eq. 6), n-vector.

    Square invertible J gives ``J⁻¹ a*`` (to rounding); otherwise the pseudoinverse
    ``J† a*`` (minimum-norm least squares).  Singular values ``<= rcond·σ_max`` are
    treated as zero, so an exactly singular J does not raise; a nearly singular one gives
    very large accelerations (use DARAC/DRRAC there).
    """
    if check:
        J = as_finite_matrix("J", J)
        a_star = as_finite_vector("a_star", a_star, J.shape[0])
    rc = _check_rcond(rcond, J) if check or rcond is None else rcond
    U, s, Vt = thin_svd(J)
    gain, _ = _gains_and_keep(s, 0.0, rc)
    return _apply_inverse(U, gain, Vt, a_star)


def darac_acceleration(J, a_star, rho: float, *, check: bool = True) -> np.ndarray:
    """DARAC joint acceleration ``q̈* = J_ρ# a*`` (eq. 12), n-vector; ``rho >= 0``."""
    if check:
        J = as_finite_matrix("J", J)
        a_star = as_finite_vector("a_star", a_star, J.shape[0])
        rho = positive("rho", rho, allow_zero=True)
    U, s, Vt = thin_svd(J)
    gain, _ = _gains_and_keep(s, rho, max(J.shape) * _EPS)
    return _apply_inverse(U, gain, Vt, a_star)


def drrac_acceleration(
    J, a_star, qdot, dt: float, rho_r: float, *, check: bool = True
) -> np.ndarray:
    """DRRAC joint acceleration (eqs. 22–23), n-vector.

    ``q̈* = (JᵀJ + ρ_r² I)⁻¹ Jᵀ a* − (ρ_r²/δt)(JᵀJ + ρ_r² I)⁻¹ q̇``, i.e. DARAC with
    damping ``rho_r`` plus :func:`drrac_correction`.  ``dt > 0`` is the sample period δt,
    ``rho_r >= 0`` the rate damping (at 0 the limit ρ_r → 0⁺ is used, see the module
    notes).  Computed from one thin SVD.
    """
    if check:
        J = as_finite_matrix("J", J)
        m, n = J.shape
        a_star = as_finite_vector("a_star", a_star, m)
        qdot = as_finite_vector("qdot", qdot, n)
        dt = positive("dt", dt)
        rho_r = positive("rho_r", rho_r, allow_zero=True)
    U, s, Vt = thin_svd(J)
    return _drrac_from_svd(U, s, Vt, a_star, qdot, dt, rho_r, max(J.shape) * _EPS)


def drrac_correction(J, qdot, dt: float, rho_r: float, *, check: bool = True) -> np.ndarray:
    """The DRRAC extra term of eq. (24), n-vector.

    ``q̈*_c = −(1/δt) Σᵢ ρ_r²/(σᵢ² + ρ_r²) (vᵢᵀ q̇) vᵢ`` over all n right singular
    vectors of J (full SVD; σᵢ = 0 beyond min(m, n)).  This is a separate evaluation
    from :func:`drrac_acceleration` (which uses the thin SVD), meant for tests and
    logging.  At ρ_r = 0 the limit ρ_r → 0⁺ is used: factor 1 on directions with
    ``σᵢ <= max(m, n)·eps·σ_max``, 0 elsewhere.
    """
    if check:
        J = as_finite_matrix("J", J)
        qdot = as_finite_vector("qdot", qdot, J.shape[1])
        dt = positive("dt", dt)
        rho_r = positive("rho_r", rho_r, allow_zero=True)
    n = J.shape[1]
    _, s, Vt = np.linalg.svd(J, full_matrices=True)
    sigma = np.zeros(n)
    sigma[: s.size] = s
    rho2 = rho_r * rho_r
    if rho2 > 0.0:
        factor = rho2 / (sigma * sigma + rho2)
    else:
        factor = (sigma <= max(J.shape) * _EPS * s[0]).astype(float)
    return -(Vt.T @ (factor * (Vt @ qdot))) / dt


def resolve_acceleration(
    method: str,
    J,
    a_star,
    qdot=None,
    dt: float | None = None,
    damping: Callable[[float], float] | float | None = None,
    *,
    check: bool = True,
) -> ResolvedAcceleration:
    """Joint acceleration q̈* by ``method`` in {"rac", "darac", "drrac"}, with one SVD.

    ``damping`` is a schedule from :mod:`systems.resolved_acceleration.damping` (any callable
    ``σ_min -> ρ``) or a constant number; it is required for "darac" and "drrac" and
    ignored for "rac".  "drrac" also needs ``qdot`` (length n) and ``dt > 0``.

    * "rac": ``q̈* = J† a*`` (eq. 6), ``rho = 0``.
    * "darac": ``ρ = damping(σ_min)``, ``q̈* = J_ρ# a*`` (eq. 12).
    * "drrac": ``ρ_r = damping(σ_min)`` — the schedule's output is used as ρ_r directly
      (the paper's "same law"), not as ρ with ρ_r = ρ δt — and q̈* from eq. (23).

    Returns ``ResolvedAcceleration(qdd_star, sigma_min, rho)``.
    """
    if check:
        one_of("method", method, METHODS)
        J = as_finite_matrix("J", J)
        m, n = J.shape
        a_star = as_finite_vector("a_star", a_star, m)
        if method != "rac" and damping is None:
            raise ParameterError(
                "damping", f"a damping schedule is required for method {method!r}")
        if method == "drrac":
            if qdot is None:
                raise ParameterError(
                    "qdot", "the joint velocity is required for method 'drrac'")
            if dt is None:
                raise ParameterError("dt", "the sample period is required for method 'drrac'")
            qdot = as_finite_vector("qdot", qdot, n)
            dt = positive("dt", dt)
    U, s, Vt = thin_svd(J)
    sigma_min = float(s[-1])
    rcond = max(J.shape) * _EPS
    if method == "rac":
        gain, _ = _gains_and_keep(s, 0.0, rcond)
        return ResolvedAcceleration(_apply_inverse(U, gain, Vt, a_star), sigma_min, 0.0)
    rho = float(damping(sigma_min)) if callable(damping) else float(damping)
    if check:
        rho = positive("damping", rho, allow_zero=True)
    if method == "darac":
        gain, _ = _gains_and_keep(s, rho, rcond)
        return ResolvedAcceleration(_apply_inverse(U, gain, Vt, a_star), sigma_min, rho)
    qdd = _drrac_from_svd(U, s, Vt, a_star, qdot, dt, rho, rcond)
    return ResolvedAcceleration(qdd, sigma_min, rho)
