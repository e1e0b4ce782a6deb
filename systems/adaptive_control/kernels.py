"""Kernels of model-reference adaptive control with a Lyapunov-designed error system.

Tosunoglu, "Adaptive control of robotic manipulators", PhD dissertation, University of
Florida, 1986; equation numbers below are the thesis's.  The scanned thesis is incomplete,
so each piece carries a provenance tag: [V] stated in the surviving text, [RH]
reconstructed with high confidence (verbatim level), [RM] reconstructed with medium
confidence, [G] a guess standing in for a lost part.

Error-driven system (3.21)–(3.30), [RH]
    ``e = x_r − x_p = [e₁; e₂]`` (position and velocity errors), ``ė = A e + B z`` with
    ``A = [[0, I], [K₁, K₂]]``, ``B = [0; I]``, ``K₁``, ``K₂`` diagonal and negative, ``z``
    the model mismatch.  ``AᵀP + PA = −Q`` (``Q > 0``) and ``v = BᵀP e = P₂ᵀ e₁ + P₃ e₂``
    with ``P = [[P₁, P₂], [P₂ᵀ, P₃]]``; ``C = BᵀP`` makes the linear block strictly
    positive real (Lemma 3.1).

Integral feedback (3.109)–(3.127), [RH]
    Augmented error ``e_a = [e₁; e₂; e_a3]`` with ``ė_a3 = −e₁``,
    ``A_a = [[0, I, 0], [K₁, K₂, K₃], [−I, 0, 0]]``, ``B_a = [0; I; 0]``.  Per joint the
    characteristic polynomial is ``s³ − K₂ s² − K₁ s + K₃``; Routh: ``K₂ < 0`` and
    ``K₁ K₂ > K₃ > 0``.

Adaptation laws
    * Structure 4 (3.69), *reconstructed* from the Lyapunov function (3.71)–(3.72):
      ``u_p″ = K₁(t) x_p1 + K₂(t) x_p2 + K₃(t) u_r`` with ``K₁ = R₁ v x_p1ᵀ S₁``,
      ``K₂ = R₂ v x_p2ᵀ S₂``, ``K₃ = R₃ v u_rᵀ S₃`` — instantaneous, no states
      (:func:`structure4_gains`, :func:`structure4_control`).
    * Proportional-plus-integral adaptation of the same gains, a *guess* [G] standing in for
      the lost structures 1–3 (the classic Landau-type law, not the thesis's):
      ``Kᵢ(t) = ∫₀ᵗ Rᵢ v xᵢᵀ Sᵢ dτ + Rᵢ′ v xᵢᵀ Sᵢ′`` (:func:`pi_gain_derivatives`,
      :func:`pi_control`); its states are the three n×n integral gain matrices.

Units of the adaptation gains (:func:`per_unit_gains`) [G]
    The thesis's ``R = (2, 3, 1)``, ``S = (2, 2, 1)`` have lost their units.  Here they are
    dimensionless gains on *per-unit* signals: every signal is divided by its unit scale —
    joint angles by 1 rad, joint rates by 1 rad/s, the reference input ``u_r`` by the
    motor's voltage rating ``V̄`` (per joint), ``v`` by ``v̄ = σ_max(C)`` (the largest ``v``
    a unit error ``‖e‖ = 1`` can give) — and the adaptive voltage comes out per unit of
    ``V̄``.  In SI this is ``Rᵢ = rᵢ diag(V̄)/v̄`` and ``S₁ = s₁ I / (1 rad)²``,
    ``S₂ = s₂ I / (1 rad/s)²``, ``S₃ = s₃ diag(V̄)⁻²``.

All functions of the error, the signals and the gains are scalar-generic: they use only
``@``, ``*`` and ``np.outer`` and so work on ``AutoDiffXd`` object arrays.
"""

from __future__ import annotations

import dataclasses as dc
from typing import Optional, Sequence, Tuple

import numpy as np
from pydrake.math import RealContinuousLyapunovEquation

from systems.common.validation import ParameterError, positive, symmetric_positive_definite

__all__ = [
    "ErrorSystemDesign",
    "error_system_design",
    "structure4_gains",
    "structure4_control",
    "pi_gain_derivatives",
    "pi_control",
    "per_unit_gains",
]


def _diagonal_gain(name: str, value, n: Optional[int]) -> np.ndarray:
    """Per-joint diagonal gain as a vector: a vector, a diagonal matrix or (if n) a scalar."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ParameterError(
            name, f"expected per-joint gains (numbers), got {value!r}") from exc
    if a.ndim == 0:
        if n is None:
            raise ParameterError(name, "expected a vector or diagonal matrix of per-joint gains")
        a = np.full(n, float(a))
    elif a.ndim == 2:
        if a.shape[0] != a.shape[1] or np.any(a - np.diag(np.diag(a))):
            raise ParameterError(name, f"expected a diagonal matrix, got {a.tolist()}")
        a = np.diag(a).copy()
    elif a.ndim != 1:
        raise ParameterError(name, f"expected a vector or diagonal matrix, got shape {a.shape}")
    if a.size == 0:
        raise ParameterError(name, "expected at least one joint")
    if n is not None and a.size != n:
        raise ParameterError(name, f"expected {n} per-joint gains (one per joint of K1), "
                             f"got {a.size}")
    if not np.all(np.isfinite(a)):
        raise ParameterError(name, f"expected finite gains, got {a.tolist()}")
    a.setflags(write=False)
    return a


@dc.dataclass(frozen=True, eq=False)
class ErrorSystemDesign:
    """Lyapunov design of the error-driven system ``ė = A e + B z`` (3.21)–(3.30).

    Parameters
    ----------
    K1, K2
        Per-joint diagonal gains (vectors, or diagonal matrices; ``K2`` may be a scalar),
        negative so that ``A = [[0, I], [K₁, K₂]]`` is Hurwitz.
    Q
        Symmetric positive-definite weight of ``AᵀP + PA = −Q`` (2n×2n, or 3n×3n with
        ``K3``; a scalar ``q`` means ``q I``).
    K3
        Optional integral-feedback gains (3.109)–(3.127); the error state becomes
        ``e_a = [e₁; e₂; e_a3]`` (blocks of n, in this order) with ``ė_a3 = −e₁`` and
        ``A_a = [[0, I, 0], [K₁, K₂, K₃], [−I, 0, 0]]``.  With this state order and
        ``Q = 0.5 I`` the T3-776 table of ``P`` in the thesis is reproduced to 4 decimals.

    Attributes
    ----------
    P
        Solution of ``AᵀP + PA = −Q`` by Drake's ``RealContinuousLyapunovEquation``
        (symmetrised), the Lyapunov matrix of ``V = eᵀPe`` (3.71).

    Raises
    ------
    systems.common.validation.ParameterError
        Mismatched dimensions (names ``K2``, ``K3`` or ``Q``); a joint whose gains do not
        make its error dynamics Hurwitz (names the joint, the gain and the inequality:
        ``K1 < 0``, ``K2 < 0`` without ``K3``; Routh ``K2 < 0``, ``K1*K2 > K3``, ``K3 > 0``
        with it); ``Q`` not symmetric positive definite.
    """

    K1: np.ndarray
    K2: np.ndarray
    Q: np.ndarray
    K3: Optional[np.ndarray] = None
    P: np.ndarray = dc.field(init=False, repr=False)

    def __post_init__(self):
        K1 = _diagonal_gain("K1", self.K1, None)
        n = K1.size
        K2 = _diagonal_gain("K2", self.K2, n)
        K3 = None if self.K3 is None else _diagonal_gain("K3", self.K3, n)
        for j in range(n):
            joint = f"joint {j + 1}"
            if K3 is None:
                if not K1[j] < 0:
                    raise ParameterError(
                        "K1", f"{joint} gain {K1[j]:g} violates K1 < 0 (A must be Hurwitz)")
                if not K2[j] < 0:
                    raise ParameterError(
                        "K2", f"{joint} gain {K2[j]:g} violates K2 < 0 (A must be Hurwitz)")
            else:
                if not K2[j] < 0:
                    raise ParameterError(
                        "K2", f"{joint} gain {K2[j]:g} violates the Routh condition K2 < 0 "
                        "of s^3 - K2 s^2 - K1 s + K3")
                if not K3[j] > 0:
                    raise ParameterError(
                        "K3", f"{joint} gain {K3[j]:g} violates the Routh condition K3 > 0 "
                        "of s^3 - K2 s^2 - K1 s + K3")
                if not K1[j] * K2[j] > K3[j]:
                    raise ParameterError(
                        "K3", f"{joint} violates the Routh condition K1*K2 > K3 "
                        f"({K1[j]:g}*{K2[j]:g} = {K1[j] * K2[j]:g} <= {K3[j]:g})")
        m = (2 if K3 is None else 3) * n
        Q = symmetric_positive_definite("Q", self.Q, m)
        Q.setflags(write=False)
        object.__setattr__(self, "K1", K1)
        object.__setattr__(self, "K2", K2)
        object.__setattr__(self, "K3", K3)
        object.__setattr__(self, "Q", Q)
        P = RealContinuousLyapunovEquation(self.A, Q)
        P = 0.5 * (P + P.T)
        P.setflags(write=False)
        object.__setattr__(self, "P", P)

    # ------------------------------------------------------------------ structure
    @property
    def n_joints(self) -> int:
        return int(self.K1.size)

    @property
    def augmented(self) -> bool:
        """``True`` with integral feedback (``K3`` given)."""
        return self.K3 is not None

    @property
    def n_error(self) -> int:
        """Size of the (augmented) error state: 2n, or 3n with ``K3``."""
        return (3 if self.augmented else 2) * self.n_joints

    @property
    def A(self) -> np.ndarray:
        """``[[0, I], [K₁, K₂]]`` or, with ``K3``, ``[[0, I, 0], [K₁, K₂, K₃], [−I, 0, 0]]``."""
        I, Z = np.eye(self.n_joints), np.zeros((self.n_joints,) * 2)
        if not self.augmented:
            return np.block([[Z, I], [np.diag(self.K1), np.diag(self.K2)]])
        return np.block([
            [Z, I, Z],
            [np.diag(self.K1), np.diag(self.K2), np.diag(self.K3)],
            [-I, Z, Z],
        ])

    @property
    def B(self) -> np.ndarray:
        """``[0; I]`` or ``[0; I; 0]`` (the mismatch enters the velocity-error rows)."""
        n = self.n_joints
        B = np.zeros((self.n_error, n))
        B[n:2 * n] = np.eye(n)
        return B

    @property
    def C(self) -> np.ndarray:
        """``C = BᵀP`` (n × 2n or n × 3n): ``v = C e`` (Lemma 3.1)."""
        return self.B.T @ self.P

    @property
    def designed_eigenvalues(self) -> np.ndarray:
        """Eigenvalues of ``A`` (or ``A_a``), sorted by real then imaginary part.

        Returned as a real array when all are real (the thesis's designs are).
        """
        ev = np.linalg.eigvals(self.A)
        ev = ev[np.lexsort((ev.imag, ev.real))]
        return ev.real if np.all(np.abs(ev.imag) < 1e-9 * max(1.0, np.abs(ev).max())) else ev

    # ------------------------------------------------------------------ functions of e
    def _check_e(self, e) -> np.ndarray:
        e = np.asarray(e).reshape(-1)
        if e.size != self.n_error:
            raise ParameterError("e", f"expected {self.n_error} entries, got {e.size}")
        return e

    def v(self, e) -> np.ndarray:
        """``v = BᵀP e`` (= ``P₂ᵀ e₁ + P₃ e₂`` without integral feedback), scalar-generic."""
        return self.C @ self._check_e(e)

    def V(self, e):
        """``V = eᵀ P e``, the error part of the Lyapunov function (3.71)."""
        e = self._check_e(e)
        return e @ (self.P @ e)

    def Vdot_bound(self, e, z_prime):
        """``V̇ = −eᵀQe + 2 vᵀ z′`` (3.72), ``z′`` the model mismatch (n)."""
        e = self._check_e(e)
        z = np.asarray(z_prime).reshape(-1)
        if z.size != self.n_joints:
            raise ParameterError("z_prime", f"expected {self.n_joints} entries, got {z.size}")
        return -(e @ (self.Q @ e)) + 2.0 * (self.v(e) @ z)


#: The names of the per-joint blocks of ``P`` in the thesis's (6.1): ``P₁ … P₃`` for the
#: order-2n error system ``[[P₁, P₂], [P₂ᵀ, P₃]]``, ``P₁ … P₆`` for the augmented one
#: ``[[P₁, P₂, P₃], [P₂ᵀ, P₄, P₅], [P₃ᵀ, P₅ᵀ, P₆]]`` (row-major upper triangle).
P_BLOCK_NAMES = {2: ("P1", "P2", "P3"), 3: ("P1", "P2", "P3", "P4", "P5", "P6")}


def p_blocks(P: np.ndarray, n: int) -> dict:
    """``{name: per-joint diagonal}`` of the blocks of ``P`` (n-by-n each, the thesis's
    names :data:`P_BLOCK_NAMES`; the design's blocks are diagonal for diagonal gains)."""
    k = P.shape[0] // n
    pairs = [(i, j) for i in range(k) for j in range(i, k)]
    return {name: np.diag(P[i * n:(i + 1) * n, j * n:(j + 1) * n]).copy()
            for name, (i, j) in zip(P_BLOCK_NAMES[k], pairs)}


def lyapunov_weight_of(A: np.ndarray, P: np.ndarray) -> np.ndarray:
    """``Q = −(AᵀP + PA)``: the weight a given ``P`` solves the Lyapunov equation for
    (e.g. a printed table of ``P``: its rounding shows as a small departure of ``Q`` from
    the weight the table was computed for)."""
    return -(A.T @ P + P @ A)


def p_from_blocks(blocks: dict, n: int) -> np.ndarray:
    """The symmetric ``P`` of per-joint block diagonals ``{name: diagonal}`` (the inverse
    of :func:`p_blocks`)."""
    k = 3 if len(blocks) == 6 else 2
    P = np.zeros((k * n, k * n))
    pairs = [(i, j) for i in range(k) for j in range(i, k)]
    for name, (i, j) in zip(P_BLOCK_NAMES[k], pairs):
        block = np.diag(np.asarray(blocks[name], float))
        P[i * n:(i + 1) * n, j * n:(j + 1) * n] = block
        P[j * n:(j + 1) * n, i * n:(i + 1) * n] = block
    return P


def error_system_design(K1, K2, Q, K3=None) -> ErrorSystemDesign:
    """Build and check an :class:`ErrorSystemDesign` (see there for the parameters)."""
    return ErrorSystemDesign(K1=K1, K2=K2, Q=Q, K3=K3)


# ---------------------------------------------------------------------- adaptation laws
Triple = Tuple[np.ndarray, np.ndarray, np.ndarray]


def _signals(v, x1, x2, u_r):
    return [np.asarray(s).reshape(-1) for s in (v, x1, x2, u_r)]


def structure4_gains(v, x1, x2, u_r, R: Sequence, S: Sequence) -> Triple:
    """Structure-4 adaptive gains (3.69), reconstructed from (3.71)–(3.72).

    ``K₁ = R₁ v x_p1ᵀ S₁``, ``K₂ = R₂ v x_p2ᵀ S₂``, ``K₃ = R₃ v u_rᵀ S₃`` (each n×n), with
    ``R = (R₁, R₂, R₃)`` and ``S = (S₁, S₂, S₃)`` positive-definite n×n matrices.
    """
    v, x1, x2, u_r = _signals(v, x1, x2, u_r)
    return tuple(Ri @ np.outer(v, x) @ Si for Ri, Si, x in zip(R, S, (x1, x2, u_r)))


def structure4_control(v, x1, x2, u_r, R: Sequence, S: Sequence) -> np.ndarray:
    """``u_p″ = K₁ x_p1 + K₂ x_p2 + K₃ u_r`` with the structure-4 gains (3.69).

    Equivalently ``Σᵢ Rᵢ v (xᵢᵀ Sᵢ xᵢ)`` — instantaneous, no adaptation states.
    ``v = BᵀPe`` (n), ``x1 = q_p``, ``x2 = q̇_p``, ``u_r`` the reference input (n each).
    """
    v, x1, x2, u_r = _signals(v, x1, x2, u_r)
    u = None
    for Ri, Si, x in zip(R, S, (x1, x2, u_r)):
        term = (Ri @ v) * (x @ (Si @ x))
        u = term if u is None else u + term
    return u


def pi_gain_derivatives(v, x1, x2, u_r, R: Sequence, S: Sequence) -> Triple:
    """Integrands of the PI adaptation: ``d/dt K_Iᵢ = Rᵢ v xᵢᵀ Sᵢ`` (three n×n).

    The proportional-plus-integral law ``Kᵢ(t) = ∫₀ᵗ Rᵢ v xᵢᵀ Sᵢ dτ + Rᵢ′ v xᵢᵀ Sᵢ′`` is the
    classic one of the hyperstability design (I. D. Landau, *Adaptive Control: The Model
    Reference Approach*, 1979), not the thesis's lost structures 1–3; its states are the integral parts
    ``K_Iᵢ``, with ``x₁ = x_p1``, ``x₂ = x_p2``, ``x₃ = u_r``.
    """
    return structure4_gains(v, x1, x2, u_r, R, S)


def pi_control(K_integral: Sequence, v, x1, x2, u_r, R_prime: Sequence,
               S_prime: Sequence) -> np.ndarray:
    """``u_p″ = Σᵢ (K_Iᵢ + Rᵢ′ v xᵢᵀ Sᵢ′) xᵢ`` of the PI adaptation (Landau 1979, beyond the
    thesis).

    ``K_integral = (K_I1, K_I2, K_I3)`` are the integrated gains (n×n each).
    """
    v, x1, x2, u_r = _signals(v, x1, x2, u_r)
    u = structure4_control(v, x1, x2, u_r, R_prime, S_prime)
    for K, x in zip(K_integral, (x1, x2, u_r)):
        u = u + np.asarray(K) @ x
    return u


def per_unit_gains(r, s, *, v_unit: float, u_unit, x1_unit: float = 1.0,
                   x2_unit: float = 1.0) -> Tuple[Triple, Triple]:
    """SI adaptation matrices ``(R₁, R₂, R₃), (S₁, S₂, S₃)`` from per-unit gains [G].

    ``r = (r₁, r₂, r₃)`` and ``s = (s₁, s₂, s₃)`` are dimensionless (the thesis's listed
    values); the signals are measured in their unit scales: ``v`` in ``v_unit`` (e.g.
    ``σ_max(C)``, the ``v`` of a unit error), ``x₁ = q`` in ``x1_unit`` (rad), ``x₂ = q̇`` in
    ``x2_unit`` (rad/s), ``x₃ = u_r`` and the adaptive output ``u″`` in ``u_unit`` (the
    voltage rating: one value or one per joint).  Then ``u″ = Σᵢ Rᵢ v xᵢᵀ Sᵢ xᵢ`` with
    ``Rᵢ = rᵢ diag(u_unit) / v_unit``, ``S₁ = s₁ I / x1_unit²``, ``S₂ = s₂ I / x2_unit²``,
    ``S₃ = s₃ diag(u_unit)⁻²``: a unit error with every signal at its unit scale gives an
    adaptive voltage of ``rᵢ sᵢ`` times the rating per term.
    """
    r = np.asarray(r, dtype=float).reshape(-1)
    s = np.asarray(s, dtype=float).reshape(-1)
    for name, g in (("R_gains", r), ("S_gains", s)):
        if g.size != 3 or not np.all(np.isfinite(g)) or np.any(g <= 0):
            raise ParameterError(name, f"expected three finite gains > 0, got {g.tolist()}")
    u = np.asarray(u_unit, dtype=float).reshape(-1)
    if u.size == 0 or not np.all(np.isfinite(u)) or np.any(u <= 0):
        raise ParameterError("u_unit", f"expected voltage scales > 0, got {u.tolist()}")
    v_unit, x1_unit, x2_unit = (positive(name, value) for name, value in (
        ("v_unit", v_unit), ("x1_unit", x1_unit), ("x2_unit", x2_unit)))
    n = u.size
    U = np.diag(u)
    R = tuple(ri * U / v_unit for ri in r)
    S = (s[0] * np.eye(n) / x1_unit ** 2, s[1] * np.eye(n) / x2_unit ** 2,
         s[2] * np.diag(1.0 / u ** 2))
    return R, S
