"""Inverse differential kinematics through singularities: ``q̇`` from a task velocity ``ẋ``.

Pure float kernels (NumPy/LAPACK) and small strategy objects after Chiaverini, Sciavicco
& Siciliano, "Control of robotic systems through singularities" [CSS1991]_.  Equation
numbers in parentheses are the paper's.  ``J`` is the m×n task Jacobian (any shape, any
rank unless a function says otherwise), ``ẋ`` an m-vector (a desired task velocity or,
for closed-loop inverse kinematics, ``ẋ = v_d + K_clik e``), and the SVD is written

.. math::

    J = U \\Sigma V^T = \\sum_{i=1}^{p} \\sigma_i u_i v_i^T, \\qquad
    p = \\min(m, n),\\ \\sigma_1 \\ge \\dots \\ge \\sigma_p \\ge 0

(the thin SVD; "σ_m" below means the last of these, σ_p).

Strategies (scenario name: class, law)
    * ``"transpose"``: :class:`Transpose`, ``q̇ = Jᵀ K e`` (6).
    * ``"pseudoinverse"``: :class:`Pseudoinverse`, ``q̇ = Σ_{i≤r} (1/σᵢ) vᵢ uᵢᵀ ẋ``
      (12)/(15).
    * ``"pseudoinverse_rows"``: :class:`PseudoinverseRows`,
      ``q̇ = J₁ᵀ (J₁JᵀJJ₁ᵀ)⁻¹ J₁Jᵀ ẋ`` (16)–(17), no SVD.
    * ``"modified_pseudoinverse"``: :class:`ModifiedPseudoinverse`,
      ``q̇ = J⁻ẋ + (I − J⁻J) q̇₀`` inside a region around a joint singularity (18)–(20).
    * ``"dls"``: :class:`DampedLeastSquares`, ``q̇ = Jᵀ(JJᵀ + λ²I)⁻¹ ẋ`` (21)–(23).
    * ``"dls_manipulability"``: :class:`ManipulabilityDamping`, λ from the manipulability
      (Nakamura & Hanafusa).
    * ``"dls_smallest_singular_value"``: :class:`SmallestSingularValueDamping`, λ from
      σ_min (Maciejewski & Klein).
    * ``"dls_selective"``: :class:`SelectiveDamping`, only ``σ_m`` damped.
    * ``"dls_region"``: :class:`RegionDamping`, λ from a joint angle, linear solve, no SVD.

Pure functions
    Over ``J``: :func:`jacobian_transpose`, :func:`pseudoinverse`,
    :func:`pseudoinverse_matrix`, :func:`pseudoinverse_rows`,
    :func:`pseudoinverse_rows_solve`, :func:`singular_row_space`,
    :func:`modified_pseudoinverse_matrix`, :func:`modified_pseudoinverse`,
    :func:`damped_least_squares` (SVD), :func:`dls_solve` (linear solve, no SVD),
    :func:`selective_damping`, :func:`manipulability`.
    Over the SVD ``(U, s, Vt)``: the per-singular-value gains :func:`pseudoinverse_gains`,
    :func:`dls_gains`, :func:`selective_gains`, applied with :func:`svd_apply`
    (``q̇ = V diag(g) Uᵀ ẋ``).
    Damping laws (plain floats): :func:`manipulability_damping`,
    :func:`smallest_singular_value_damping`, :func:`region_estimate`,
    :func:`region_damping`.

Checks and performance
    The strategies are built once (parameters validated there, :class:`ParameterError`
    naming the parameter) and their :meth:`InverseStrategy.solve` runs every controller
    sample with **no** validation: ``J`` must be a float ndarray of shape (m, n), ``xdot``
    a float m-vector and ``q`` a float n-vector.  The pure functions validate their
    arguments by default; ``check=False`` skips that.  One thin SVD (LAPACK ``gesdd``, the
    helper of :mod:`systems.resolved_acceleration.kernels`) is computed per solve by the SVD-based
    strategies and reused for σ_min, the damping and the solve; ``"transpose"``,
    ``"pseudoinverse_rows"`` and ``"dls_region"`` do no SVD at all.  Linear solves call
    LAPACK ``gesv`` directly (as :func:`numpy.linalg.solve` does, without its ~9 µs
    per-call overhead; the same :class:`numpy.linalg.LinAlgError` for a singular system).

Rank cut-off
    Undamped SVD solves treat ``σᵢ <= rcond·σ_max`` as zero (their direction is dropped,
    as in :func:`numpy.linalg.pinv`).  The pure functions default to
    ``rcond = max(m, n)·eps`` (NumPy's ``rtol=None`` / ``matrix_rank`` default; note that
    :func:`numpy.linalg.pinv` without arguments uses 1e-15), like
    :mod:`systems.resolved_acceleration.kernels`; the strategies :class:`Pseudoinverse` and
    :class:`ModifiedPseudoinverse` default to ``rcond = 1e-10``, a controller-sized cut.

References
----------
.. [CSS1991] S. Chiaverini, L. Sciavicco and B. Siciliano, "Control of robotic systems
   through singularities", in *Advanced Robot Control*, C. Canudas de Wit (ed.), Lecture
   Notes in Control and Information Sciences 162, Springer, 1991, pp. 285–295.
.. [NH1986] Y. Nakamura and H. Hanafusa, "Inverse kinematic solutions with singularity
   robustness for robot manipulator control", ASME J. Dynamic Systems, Measurement, and
   Control 108, 1986.
.. [MK1988] A. A. Maciejewski and C. A. Klein, "Numerical filtering for the operation of
   robotic manipulators through kinematically singular configurations", J. Robotic
   Systems 5(6), 1988.
"""

import dataclasses
import inspect
import math
from collections.abc import Callable
from typing import Optional

import numpy as np

# The thin-SVD helper (LAPACK gesdd without numpy.linalg.svd's per-call overhead, NumPy
# fallback on failure).  Shared with the resolved-acceleration kernels.
from systems.common.linalg import solve_float, thin_svd
from systems.common.validation import (
    finite,
    as_finite_matrix,
    ParameterError,
    as_finite_vector,
    one_of,
    positive,
    symmetric_positive_definite,
)

__all__ = [
    "InverseSolution",
    "InverseStrategy",
    "Transpose",
    "Pseudoinverse",
    "PseudoinverseRows",
    "ModifiedPseudoinverse",
    "DampedLeastSquares",
    "ManipulabilityDamping",
    "SmallestSingularValueDamping",
    "SelectiveDamping",
    "RegionDamping",
    "STRATEGIES",
    "StrategyParams",
    "make_strategy",
    "default_rcond",
    "svd_apply",
    "pseudoinverse_gains",
    "dls_gains",
    "selective_gains",
    "jacobian_transpose",
    "pseudoinverse",
    "pseudoinverse_matrix",
    "pseudoinverse_rows",
    "pseudoinverse_rows_solve",
    "singular_row_space",
    "modified_pseudoinverse_matrix",
    "modified_pseudoinverse",
    "linear_blend",
    "damped_least_squares",
    "dls_solve",
    "selective_damping",
    "manipulability",
    "manipulability_damping",
    "smallest_singular_value_damping",
    "region_estimate",
    "region_damping",
]

_EPS = float(np.finfo(float).eps)
_NAN = float("nan")


# =========================================================================== checks


def _check_rcond(rcond, shape) -> float:
    if rcond is None:
        return default_rcond(shape)
    return positive("rcond", rcond, allow_zero=True)


def _check_index(name: str, value) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ParameterError(name, f"expected a non-negative integer index, got {value!r}")
    if value < 0:
        raise ParameterError(name, f"expected a non-negative integer index, got {value!r}")
    return int(value)



def _check_bool(name: str, value) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise ParameterError(name, f"expected True or False, got {value!r}")
    return bool(value)


def _check_rows(rows, m: int | None = None):
    """``None`` or a tuple of distinct non-negative row indices (``< m`` when given)."""
    if rows is None:
        return None
    if isinstance(rows, (str, bytes)) or np.ndim(rows) != 1:
        raise ParameterError("rows", f"expected a sequence of row indices, got {rows!r}")
    out = tuple(_check_index("rows", r) for r in rows)
    if not out:
        raise ParameterError("rows", "expected at least one row index")
    if len(set(out)) != len(out):
        raise ParameterError("rows", f"expected distinct row indices, got {list(out)}")
    if m is not None and max(out) >= m:
        raise ParameterError("rows", f"expected indices < {m} (rows of J), got {list(out)}")
    return out


# ======================================================================== SVD level


def default_rcond(shape) -> float:
    """Default rank cut-off of the pure functions: ``max(m, n) · eps``."""
    return max(shape) * _EPS


def svd_apply(U: np.ndarray, gains: np.ndarray, Vt: np.ndarray, xdot: np.ndarray) -> np.ndarray:
    """``q̇ = Σᵢ gᵢ vᵢ uᵢᵀ ẋ = V diag(g) Uᵀ ẋ`` for the thin SVD ``J = U diag(s) Vt``.

    Every SVD-based law of this module is such a sum with its own gains ``g = g(σ)``:
    ``1/σ`` (pseudoinverse, (15)), ``σ/(σ²+λ²)`` (DLS, (23)), mixed (selective damping).
    """
    # (g ∘ (ẋᵀU)) Vt: ndarray.dot on 1-D left operands is the cheapest small-matrix path
    return (gains * xdot.dot(U)).dot(Vt)


def pseudoinverse_gains(s: np.ndarray, rcond: float) -> np.ndarray:
    """Gains ``1/σᵢ`` of the pseudoinverse (15), 0 for ``σᵢ <= rcond·σ_1`` (rank cut-off).

    ``s`` is the descending singular-value vector; the result is a new array.
    """
    tol = rcond * s[0]
    if s[-1] > tol:
        return 1.0 / s
    g = np.zeros_like(s)
    keep = s > tol
    np.divide(1.0, s, out=g, where=keep)
    return g


def dls_gains(s: np.ndarray, damping: float, rcond: float) -> np.ndarray:
    """Gains ``σᵢ/(σᵢ² + λ²)`` of damped least squares (23); at λ² = 0 the pseudoinverse
    gains with cut-off ``rcond`` (the limit λ → 0⁺ of (23))."""
    lam2 = damping * damping
    if lam2 > 0.0:
        return s / (s * s + lam2)
    return pseudoinverse_gains(s, rcond)


def selective_gains(s: np.ndarray, damping: float, rcond: float) -> np.ndarray:
    """Gains of selective damping: ``1/σᵢ`` for ``i < p`` and ``σ_p/(σ_p² + λ²)`` for the
    smallest singular value (pseudoinverse cut-off ``rcond`` on the undamped ones)."""
    g = pseudoinverse_gains(s, rcond)
    lam2 = damping * damping
    if lam2 > 0.0:
        sp = s[-1]
        g[-1] = sp / (sp * sp + lam2)
    return g


# ==================================================================== pure functions


def jacobian_transpose(J, error, K=1.0, *, check: bool = True) -> np.ndarray:
    """Jacobian-transpose law (6): ``q̇ = Jᵀ K e``.  Scenario ``"transpose"``.

    Parameters
    ----------
    J : (m, n) array
    error : (m,) array
        The task-space error ``e`` (or any task-space correction vector).
    K : float, (m,) array or (m, m) array
        Symmetric positive-definite gain: a scalar means ``k I``, a vector ``diag(K)``.
    check : bool
        Validate ``J``, ``error`` and ``K`` (SPD).  ``False``: ``K`` must already be a
        float or an (m,)/(m, m) float array.

    Returns
    -------
    (n,) ndarray
        With ``V = ½ eᵀKe`` and ``ė = −J q̇`` this gives ``V̇ = −‖q̇‖² ≤ 0``: ``q̇`` is a
        descent direction of the K-weighted error (for a scalar K also ``eᵀ J q̇ ≥ 0``).
    """
    if check:
        J = as_finite_matrix("J", J)
        error = as_finite_vector("error", error, J.shape[0])
        K = _gain_matrix("K", K, J.shape[0])
    return J.T @ _apply_gain(K, error)


def _gain_matrix(name, K, m):
    a = np.asarray(K, dtype=float) if not np.isscalar(K) else K
    if np.ndim(a) == 0:
        return positive(name, a)
    if np.ndim(a) == 1:
        v = as_finite_vector(name, a, m)
        if np.any(v <= 0.0):
            raise ParameterError(name, f"expected positive diagonal gains, got {v.tolist()}")
        return v
    return symmetric_positive_definite(name, a, m)


def _apply_gain(K, e):
    if isinstance(K, float) or np.ndim(K) <= 1:
        return K * e
    return K @ e


def pseudoinverse(J, xdot, rcond: float | None = None, *, check: bool = True) -> np.ndarray:
    """Moore–Penrose solution (12)/(15): ``q̇ = J† ẋ = Σ_{i≤r} (1/σᵢ) vᵢ uᵢᵀ ẋ``.

    Scenario ``"pseudoinverse"``.  ``r`` is the numerical rank: singular values
    ``σᵢ <= rcond·σ_1`` are treated as zero (default ``rcond = max(m, n)·eps``).  The
    minimum-norm least-squares solution of ``J q̇ = ẋ``; near a singularity its norm grows
    like ``1/σ_min``.
    """
    if check:
        J = as_finite_matrix("J", J)
        xdot = as_finite_vector("xdot", xdot, J.shape[0])
    rc = _check_rcond(rcond, J.shape) if check or rcond is None else rcond
    U, s, Vt = thin_svd(J)
    return svd_apply(U, pseudoinverse_gains(s, rc), Vt, xdot)


def pseudoinverse_matrix(J, rcond: float | None = None, *, check: bool = True) -> np.ndarray:
    """The Moore–Penrose pseudoinverse (15) ``J† = Σ_{i≤r} (1/σᵢ) vᵢ uᵢᵀ``, n×m.

    Same rank cut-off as :func:`pseudoinverse` (default ``rcond = max(m, n)·eps``); equal
    to ``numpy.linalg.pinv(J, rtol=rcond)``.
    """
    if check:
        J = as_finite_matrix("J", J)
    rc = _check_rcond(rcond, J.shape) if check or rcond is None else rcond
    U, s, Vt = thin_svd(J)
    return (Vt.T * pseudoinverse_gains(s, rc)) @ U.T


def pseudoinverse_rows(J, rows=None, *, check: bool = True) -> np.ndarray:
    """Pseudoinverse without an SVD (16)–(17), n×m.  Scenario ``"pseudoinverse_rows"``.

    With a row selection ``P J = [J₁; J₂]`` where ``J₁`` (the rows ``rows`` of J, r×n)
    has full row rank ``r = rank(J)`` (so its rows span J's row space),

    .. math::

        J^\\dagger = J_1^T (J_1 J^T J J_1^T)^{-1} J_1 J^T.   \\tag{17}

    Computed with ``B = J J₁ᵀ`` (m×r) as ``J₁ᵀ (BᵀB)⁻¹ Bᵀ`` by an LU solve (LAPACK
    ``gesv``, the routine of :func:`numpy.linalg.solve`, called directly).
    ``rows=None`` (all rows, J₁ = J) is the full-row-rank form (16)
    ``J† = Jᵀ (J Jᵀ)⁻¹`` for ``m <= n`` and the full-column-rank form ``(JᵀJ)⁻¹ Jᵀ`` for
    a tall J (``m > n``, where J cannot have full row rank).

    Numerics: these are normal equations; the error grows like ``eps·cond(JJᵀ) =
    eps·κ(J)²`` for ``rows=None`` and like ``eps·κ(B)²`` for a row subset (about
    ``eps·κ(J)⁴``), against ``eps·κ(J)`` for the SVD form.  Use them for well-conditioned
    J.  If J₁ is exactly rank-deficient :class:`numpy.linalg.LinAlgError` is raised (with
    ``check=True``: :class:`ParameterError` naming ``rows``, or ``J`` for ``rows=None``).
    """
    return _rows_checked(J, None, rows, check, solve=False)


def pseudoinverse_rows_solve(J, xdot, rows=None, *, check: bool = True) -> np.ndarray:
    """``q̇ = J† ẋ`` by the SVD-free form (17) (see :func:`pseudoinverse_rows`), n-vector.

    Scenario ``"pseudoinverse_rows"``: ``q̇ = J₁ᵀ (J₁JᵀJJ₁ᵀ)⁻¹ J₁Jᵀ ẋ``; ``rows=None`` gives
    ``Jᵀ (J Jᵀ)⁻¹ ẋ`` (``m <= n``) or ``(JᵀJ)⁻¹ Jᵀ ẋ`` (``m > n``).
    """
    return _rows_checked(J, xdot, rows, check, solve=True)


def _rows_checked(J, xdot, rows, check: bool, solve: bool):
    """:func:`_rows_apply` (``solve``: to the vector ``xdot``; else the matrix J†), its
    arguments checked first (``check``: ``J``, ``xdot`` with ``solve``, ``rows``) and a
    rank-deficient J₁ then a :class:`ParameterError`."""
    if check:
        J = as_finite_matrix("J", J)
        if solve:
            xdot = as_finite_vector("xdot", xdot, J.shape[0])
        rows = _check_rows(rows, J.shape[0])
    try:
        return _rows_apply(J, xdot, rows)
    except np.linalg.LinAlgError as exc:
        if not check:
            raise
        raise ParameterError("J" if rows is None else "rows",
                             "the selected rows J1 are not of full row rank") from exc


def _rows_apply(J, xdot, rows):
    """(17) applied to ``xdot`` (a vector) or, for ``xdot=None``, the matrix J†."""
    m, n = J.shape
    if rows is None:
        if m <= n:
            rhs = np.eye(m) if xdot is None else xdot
            return J.T @ solve_float(J @ J.T, rhs)
        rhs = J.T if xdot is None else J.T @ xdot
        return solve_float(J.T @ J, rhs)
    J1 = J[list(rows)]
    B = J @ J1.T  # m×r;  J₁Jᵀ = Bᵀ,  J₁JᵀJJ₁ᵀ = BᵀB
    rhs = B.T if xdot is None else B.T @ xdot
    return J1.T @ solve_float(B.T @ B, rhs)


def singular_row_space(J_s, rank: int | None = None, rcond: float | None = None, *,
                       check: bool = True) -> np.ndarray:
    """``J̄₁ = V̄_rᵀ``: the first ``r`` right singular vectors of ``J_s`` (r×n, orthonormal rows).

    Used by (18): their span is the row space of the Jacobian ``J_s = J(q_s)`` at the
    singularity.  ``rank=None`` uses the numerical rank of ``J_s`` (singular values
    ``> rcond·σ_1``, default ``rcond = max(m, n)·eps``).
    """
    if check:
        J_s = as_finite_matrix("J_s", J_s)
        if rank is not None:
            rank = _check_index("rank", rank)
            if not 1 <= rank <= min(J_s.shape):
                raise ParameterError("rank", f"expected 1 <= rank <= {min(J_s.shape)}, "
                                     f"got {rank}")
    rc = _check_rcond(rcond, J_s.shape) if check or rcond is None else rcond
    _, s, Vt = thin_svd(J_s)
    if rank is None:
        rank = int(np.count_nonzero(s > rc * s[0]))
    return Vt[:rank]


def modified_pseudoinverse_matrix(J, J1_bar, *, check: bool = True) -> np.ndarray:
    """The modified pseudoinverse (18) ``J⁻ = J̄₁ᵀ (J̄₁ JᵀJ J̄₁ᵀ)⁻¹ J̄₁ Jᵀ``, n×m.

    Scenario ``"modified_pseudoinverse"``.  ``J̄₁`` (r×n, full row rank) spans the row
    space of J *at the singularity* (:func:`singular_row_space`).  With ``B = J J̄₁ᵀ``,
    ``J⁻ = J̄₁ᵀ (BᵀB)⁻¹ Bᵀ``; for orthonormal rows of ``J̄₁`` (``W = J̄₁ᵀ``) this is
    ``W (J W)†``: the least-squares solution of ``J q̇ = ẋ`` restricted to
    ``q̇ ∈ span(W)``, which stays bounded as J loses rank along the excluded direction.
    Invariant under ``J̄₁ → T J̄₁`` for any invertible T (only the span matters).
    """
    if check:
        J = as_finite_matrix("J", J)
        J1_bar = as_finite_matrix("J1_bar", J1_bar)
        if J1_bar.shape[1] != J.shape[1]:
            raise ParameterError("J1_bar", f"expected {J.shape[1]} columns, got "
                                 f"{J1_bar.shape[1]}")
    B = J @ J1_bar.T
    return J1_bar.T @ solve_float(B.T @ B, B.T)


def modified_pseudoinverse(J, xdot, J1_bar, qdot0=None, *, check: bool = True) -> np.ndarray:
    """Joint velocities (19) ``q̇ = J⁻ ẋ + (I − J⁻J) q̇₀``, n-vector.

    Scenario ``"modified_pseudoinverse"``.  ``J⁻`` is (18) (see
    :func:`modified_pseudoinverse_matrix`); ``qdot0`` (n-vector, default 0) is the
    arbitrary joint velocity projected by ``I − J⁻J``, computed as
    ``q̇ = J⁻ (ẋ − J q̇₀) + q̇₀`` without forming any n×n matrix.
    :class:`ModifiedPseudoinverse` chooses ``q̇₀ = α J†(q_b) ẋ`` (20).
    """
    if check:
        J = as_finite_matrix("J", J)
        xdot = as_finite_vector("xdot", xdot, J.shape[0])
        J1_bar = as_finite_matrix("J1_bar", J1_bar)
        if J1_bar.shape[1] != J.shape[1]:
            raise ParameterError("J1_bar", f"expected {J.shape[1]} columns, got "
                                 f"{J1_bar.shape[1]}")
        if qdot0 is not None:
            qdot0 = as_finite_vector("qdot0", qdot0, J.shape[1])
    return _modified_apply(J, xdot, J1_bar, qdot0)


def _modified_apply(J, xdot, J1_bar, qdot0):
    B = J @ J1_bar.T
    r = xdot if qdot0 is None else xdot - J @ qdot0
    qdot = J1_bar.T @ solve_float(B.T @ B, B.T @ r)
    if qdot0 is not None:
        qdot += qdot0
    return qdot


def linear_blend(d: float) -> float:
    """Default interpolation factor of (20): ``α = d`` for ``d = |θ − θ_s| / θ_b ∈ [0, 1)``.

    The paper's own interpolation factor is not reproduced here (it is lost); this linear
    choice is this module's, with ``α = 0`` at the singularity and ``α → 1`` at the region
    border, which makes the law continuous there (see :class:`ModifiedPseudoinverse`).
    """
    return d


def damped_least_squares(J, xdot, damping: float, *, rcond: float | None = None,
                         check: bool = True) -> np.ndarray:
    """Damped least squares (21)–(23): ``q̇ = Jᵀ(JJᵀ + λ²I)⁻¹ ẋ = Σ σᵢ/(σᵢ²+λ²) vᵢuᵢᵀ ẋ``.

    Scenario ``"dls"``.  The minimiser of ``‖J q̇ − ẋ‖² + λ²‖q̇‖²``, i.e. the solution of
    ``(JᵀJ + λ²I) q̇ = Jᵀ ẋ``; every gain ``σ/(σ²+λ²) <= 1/(2λ)``.  Computed from the SVD
    (no squared condition number).  ``damping = λ >= 0``; at λ = 0 the pseudoinverse with
    cut-off ``rcond`` (default ``max(m, n)·eps``).  See :func:`dls_solve` for the
    SVD-free linear-solve form and :func:`systems.resolved_acceleration.kernels.dls_inverse` for
    the matrix.
    """
    if check:
        J = as_finite_matrix("J", J)
        xdot = as_finite_vector("xdot", xdot, J.shape[0])
        damping = positive("damping", damping, allow_zero=True)
    rc = _check_rcond(rcond, J.shape) if check or rcond is None else rcond
    U, s, Vt = thin_svd(J)
    return svd_apply(U, dls_gains(s, damping, rc), Vt, xdot)


def dls_solve(J, xdot, damping: float, *, check: bool = True) -> np.ndarray:
    """Damped least squares (21) by one linear solve, without an SVD, n-vector.

    For ``m <= n``: ``(JJᵀ + λ²I) y = ẋ``, ``q̇ = Jᵀ y`` (an m×m system); for ``m > n``
    the equivalent ``(JᵀJ + λ²I) q̇ = Jᵀ ẋ`` (n×n).  Used by ``"dls_region"``.  At λ = 0
    the system is singular for a rank-deficient J; only then (LAPACK reports an exactly
    singular matrix) the SVD pseudoinverse :func:`pseudoinverse` is returned instead.
    The normal equations square the condition number: with λ = 0 near a singularity the
    result is accurate only to about ``eps·κ(J)²`` (relative).
    """
    if check:
        J = as_finite_matrix("J", J)
        xdot = as_finite_vector("xdot", xdot, J.shape[0])
        damping = positive("damping", damping, allow_zero=True)
    return _dls_solve(J, xdot, damping)


def _dls_solve(J, xdot, damping):
    m, n = J.shape
    lam2 = damping * damping
    try:
        if m <= n:
            A = J @ J.T
            if lam2 > 0.0:
                A.flat[:: m + 1] += lam2
            return J.T @ solve_float(A, xdot)
        A = J.T @ J
        if lam2 > 0.0:
            A.flat[:: n + 1] += lam2
        return solve_float(A, J.T @ xdot)
    except np.linalg.LinAlgError:
        U, s, Vt = thin_svd(J)
        return svd_apply(U, dls_gains(s, damping, default_rcond(J.shape)), Vt, xdot)


def selective_damping(J, xdot, damping: float, *, rcond: float | None = None,
                      check: bool = True) -> np.ndarray:
    """Selective damping of the smallest singular direction, n-vector.

    Scenario ``"dls_selective"``:

    .. math::

        \\dot q = \\sum_{i<p} \\frac{1}{\\sigma_i} v_i u_i^T \\dot x
        + \\frac{\\sigma_p}{\\sigma_p^2 + \\lambda^2} v_p u_p^T \\dot x
        = J^T (J J^T + \\lambda^2 u_p u_p^T)^{-1} \\dot x

    (the last form for a full-row-rank J, p = m).  Along ``v₁ … v_{p−1}`` it is exactly
    the pseudoinverse (with cut-off ``rcond``, default ``max(m, n)·eps``), so only the
    direction that becomes singular is damped: a J losing rank in two directions at once
    still gets ``1/σ_{p−1}`` there.
    """
    if check:
        J = as_finite_matrix("J", J)
        xdot = as_finite_vector("xdot", xdot, J.shape[0])
        damping = positive("damping", damping, allow_zero=True)
    rc = _check_rcond(rcond, J.shape) if check or rcond is None else rcond
    U, s, Vt = thin_svd(J)
    return svd_apply(U, selective_gains(s, damping, rc), Vt, xdot)


def manipulability(J, *, check: bool = True) -> float:
    """Manipulability ``w = √det(JJᵀ) = Π σᵢ`` (product of the p = min(m, n) singular values).

    For a tall J (m > n) ``det(JJᵀ) = 0`` identically; the product of its n singular
    values, ``√det(JᵀJ)``, is returned instead (the measure that vanishes at J's own
    singularities), and :class:`ManipulabilityDamping` uses the same product.
    """
    if check:
        J = as_finite_matrix("J", J)
    return float(np.prod(np.linalg.svd(J, compute_uv=False)))


# ===================================================================== damping laws


def manipulability_damping(w: float, w0: float, damping_max: float) -> float:
    """Variable damping of Nakamura & Hanafusa [NH1986]_.  Scenario ``"dls_manipulability"``.

    .. math::

        \\lambda = \\begin{cases} \\lambda_0 (1 - w/w_0)^2 & w < w_0 \\\\
        0 & w \\ge w_0 \\end{cases}

    continuous (with zero slope) at ``w = w₀``, ``λ = λ₀`` at ``w = 0``.  No checks
    (``w0 > 0``, ``damping_max = λ₀ >= 0``).
    """
    if w >= w0:
        return 0.0
    t = 1.0 - w / w0
    return damping_max * t * t


def smallest_singular_value_damping(sigma_min: float, epsilon: float) -> float:
    """Variable damping of Maciejewski & Klein [MK1988]_.  Scenario
    ``"dls_smallest_singular_value"``.

    .. math::

        \\lambda = \\begin{cases} 0 & \\sigma_{min} \\ge \\varepsilon \\\\
        \\sqrt{\\sigma_{min}(\\varepsilon - \\sigma_{min})} & \\varepsilon/2 \\le
        \\sigma_{min} < \\varepsilon \\\\
        \\varepsilon/2 & \\sigma_{min} < \\varepsilon/2 \\end{cases}

    Continuous in σ_min (smoothly at ε/2; at ε with a square-root cusp,
    ``λ ≈ √(ε (ε − σ_min))``).  With this λ every gain ``σᵢ/(σᵢ² + λ²) <= 1/ε``: in the
    middle band the smallest gain equals ``1/ε`` exactly and the larger singular values lie
    outside the interval ``(ε − σ_min, σ_min)`` where the gain would exceed it.
    """
    if sigma_min >= epsilon:
        return 0.0
    if sigma_min >= 0.5 * epsilon:
        return math.sqrt(sigma_min * (epsilon - sigma_min))
    return 0.5 * epsilon


def region_estimate(theta: float, singular_value: float = 0.0, use_sine: bool = False) -> float:
    """Estimate ``σ̂`` of the distance to a singularity from one joint angle (no SVD).

    ``σ̂ = |θ_k − θ_s|``, or ``|sin(θ_k − θ_s)|`` with ``use_sine`` (``|sin θ₅|`` at the
    PUMA 560 wrist, θ_s = 0).  Used by ``"dls_region"``.
    """
    d = theta - singular_value
    return abs(math.sin(d)) if use_sine else abs(d)


def region_damping(sigma_hat: float, epsilon: float, damping_max: float) -> float:
    """Region-based damping of Chiaverini et al. [CSS1991]_.  Scenario ``"dls_region"``.

    .. math::

        \\lambda^2 = \\begin{cases} \\left(1 - (\\hat\\sigma/\\varepsilon)^2\\right)
        \\lambda_{max}^2 & \\hat\\sigma < \\varepsilon \\\\ 0 & \\text{otherwise}
        \\end{cases}

    Returns λ (≥ 0); continuous at ``σ̂ = ε`` (λ² is, λ has a square-root cusp there).
    """
    if sigma_hat >= epsilon:
        return 0.0
    t = sigma_hat / epsilon
    return damping_max * math.sqrt(1.0 - t * t)


# ======================================================================= strategies


@dataclasses.dataclass(frozen=True)
class InverseSolution:
    """Result of :meth:`InverseStrategy.solve`."""

    qdot: np.ndarray
    """Joint velocities q̇ (length n)."""
    damping: float
    """Damping λ used (0 for the undamped strategies, also for ``"transpose"``)."""
    sigma_min: float
    """Smallest singular value of J if the strategy computed it this call, else nan."""


class InverseStrategy:
    """Base class of the inverse strategies: ``solve(J, xdot, q, jacobian_at=None)``.

    Attributes
    ----------
    name : str
        The scenario name (a key of :data:`STRATEGIES`).
    uses_error_gain : bool
        True for ``"transpose"``: it multiplies the task-space vector it is given by its
        own gain K (``q̇ = Jᵀ K ẋ``), so the block passes the task correction itself;
        False for the others (``ẋ = v_d + K_clik e`` is inverted).
    parameter_names : tuple of str
        The names of the constructor's parameters (a class attribute, so a scenario
        reader can check which parameters a kind takes before building one);
        :attr:`parameters` maps each to the instance's value.

    Subclasses validate their parameters in ``__init__`` (raising
    :class:`~systems.common.validation.ParameterError` with the parameter's name);
    :meth:`solve` does no validation.  :attr:`parameters` returns the constructor
    arguments, so ``make_strategy(s.name, **s.parameters)`` rebuilds ``s``.
    """

    name: str = ""
    uses_error_gain: bool = False
    parameter_names: tuple = ()

    def solve(self, J: np.ndarray, xdot: np.ndarray, q: np.ndarray,
              jacobian_at: Callable[[np.ndarray], np.ndarray] | None = None
              ) -> InverseSolution:
        """Joint velocities for the task vector ``xdot`` at configuration ``q``.

        Parameters
        ----------
        J : (m, n) float ndarray
            Task Jacobian at ``q``.
        xdot : (m,) float ndarray
            Task velocity to realise (``"transpose"``: the task correction vector).
        q : (n,) float ndarray
            Joint positions (used by the joint-angle based strategies).
        jacobian_at : callable ``q -> J``, optional
            The task Jacobian at another configuration (needed by
            ``"modified_pseudoinverse"`` inside its region; ignored by the others).
        """
        raise NotImplementedError

    @property
    def parameters(self) -> dict:
        return {f: getattr(self, f) for f in self.parameter_names}

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.parameters.items())
        return f"{type(self).__name__}({args})"

    def _key(self) -> tuple:
        return tuple(tuple(np.ravel(v).tolist()) + (np.shape(v),) if isinstance(v, np.ndarray)
                     else v for v in self.parameters.values())

    def __eq__(self, other):
        if type(other) is not type(self):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self) -> int:
        return hash((type(self), self._key()))


class Transpose(InverseStrategy):
    """Jacobian transpose (6): ``q̇ = Jᵀ K e``.  Scenario ``"transpose"``.

    ``solve(J, xdot, q)`` returns ``Jᵀ K xdot``: the block passes the task-space
    correction vector (the error ``e``, or ``v_d + K_clik e``-like vector) as ``xdot``;
    ``uses_error_gain`` is True.  No SVD; ``damping = 0``, ``sigma_min = nan``.

    Parameters
    ----------
    K : float, (m,) or (m, m) array
        Symmetric positive-definite gain: scalar ``k > 0`` → ``k I``, vector of positive
        entries → ``diag(K)``, or a symmetric positive-definite matrix (its size must
        match the task; it is not known at construction).
    """

    name = "transpose"
    uses_error_gain = True
    parameter_names = ("K",)

    def __init__(self, K=1.0):
        if np.ndim(K) == 0:
            self.K = positive("K", K)
        elif np.ndim(K) == 1:
            v = as_finite_vector("K", K)
            if v.size == 0 or np.any(v <= 0.0):
                raise ParameterError("K", f"expected positive diagonal gains, got {v.tolist()}")
            self.K = v
        else:
            a = np.asarray(K, dtype=float) if np.ndim(K) == 2 else None
            if a is None or a.shape[0] != a.shape[1]:
                raise ParameterError("K", f"expected a scalar, vector or square matrix, "
                                     f"got shape {np.shape(K)}")
            self.K = symmetric_positive_definite("K", a, a.shape[0])
        self._matrix = isinstance(self.K, np.ndarray) and self.K.ndim == 2

    def solve(self, J, xdot, q, jacobian_at=None):
        Ke = self.K @ xdot if self._matrix else self.K * xdot
        return InverseSolution(J.T @ Ke, 0.0, _NAN)


class Pseudoinverse(InverseStrategy):
    """Moore–Penrose pseudoinverse (12)/(15): ``q̇ = Σ_{i≤r} (1/σᵢ) vᵢ uᵢᵀ ẋ``.

    Scenario ``"pseudoinverse"``.  One SVD per call; ``σᵢ <= rcond·σ_1`` are treated as
    zero.  ``damping = 0``, ``sigma_min = σ_p``.

    Parameters
    ----------
    rcond : float >= 0
        Relative rank cut-off (default 1e-10).
    """

    name = "pseudoinverse"
    parameter_names = ("rcond",)

    def __init__(self, rcond: float = 1e-10):
        self.rcond = positive("rcond", rcond, allow_zero=True)

    def solve(self, J, xdot, q, jacobian_at=None):
        U, s, Vt = thin_svd(J)
        return InverseSolution(svd_apply(U, pseudoinverse_gains(s, self.rcond), Vt, xdot),
                               0.0, float(s[-1]))


class PseudoinverseRows(InverseStrategy):
    """Pseudoinverse by the SVD-free form (16)–(17).  Scenario ``"pseudoinverse_rows"``.

    ``q̇ = J₁ᵀ (J₁ JᵀJ J₁ᵀ)⁻¹ J₁ Jᵀ ẋ`` with ``J₁`` the rows ``rows`` of J (full row rank,
    spanning J's row space); ``rows=None`` means ``q̇ = Jᵀ (JJᵀ)⁻¹ ẋ`` (full-row-rank J;
    ``(JᵀJ)⁻¹Jᵀẋ`` for a tall J).  Uses one LU solve (LAPACK ``gesv``, as
    :func:`numpy.linalg.solve`); an exactly singular system raises
    :class:`numpy.linalg.LinAlgError` (this strategy assumes J₁ is never singular).  ``damping = 0``, ``sigma_min = nan``.

    Parameters
    ----------
    rows : sequence of int or None
        Distinct row indices of J₁ (checked against m at the first solve only by
        NumPy's indexing).
    """

    name = "pseudoinverse_rows"
    parameter_names = ("rows",)

    def __init__(self, rows=None):
        self.rows = _check_rows(rows)
        self._index = None if self.rows is None else list(self.rows)

    def solve(self, J, xdot, q, jacobian_at=None):
        return InverseSolution(_rows_apply(J, xdot, self._index), 0.0, _NAN)


class ModifiedPseudoinverse(InverseStrategy):
    """Singular-region modified pseudoinverse (18)–(20).  Scenario ``"modified_pseudoinverse"``.

    Inside the region ``|θ − θ_s| < θ_b`` around the singular value θ_s of joint k the
    arm is treated as singular:

    .. math::

        J^- = \\bar J_1^T (\\bar J_1 J^T J \\bar J_1^T)^{-1} \\bar J_1 J^T, \\qquad  (18)

        \\dot q = J^- \\dot x + (I - J^- J)\\, \\dot q_0, \\qquad  (19)

        \\dot q_0 = \\alpha\\, J^\\dagger(q_b)\\, \\dot x. \\qquad  (20)

    * ``J̄₁ = V̄_rᵀ``: the first r right singular vectors of ``J_s = J(q_s)``, with
      ``q_s`` = ``q`` with joint k set to θ_s and ``r = rank`` (default: the numerical
      rank of J_s at ``rcond``, e.g. m − 1).  ``J⁻ ẋ`` is the least-squares solution
      restricted to J_s's row space, bounded at and near the singularity; at
      ``θ = θ_s`` it is ``J_s† ẋ``.
    * ``q_b`` = ``q`` with joint k at the region border on the same side,
      ``θ_s + sign(θ − θ_s) θ_b``; ``J†(q_b)`` is its pseudoinverse (cut-off ``rcond``).
    * ``α = blend(|θ − θ_s| / θ_b)``, by default :func:`linear_blend` (``α = |θ−θ_s|/θ_b``:
      0 at the singularity, 1 at the border).  The paper's interpolation factor is lost;
      the linear factor is this module's suggestion, replaceable by ``blend``.

    Outside the region (``|θ − θ_s| >= θ_b``) the law is the plain pseudoinverse
    ``J† ẋ`` (cut-off ``rcond``).

    Continuity at the border: there ``α = 1`` and ``q_b = q``, so
    ``q̇ = J⁻ẋ + (I − J⁻J) J†ẋ = J†ẋ + J⁻(I − JJ†)ẋ = J†ẋ``, because ``range(J J̄₁ᵀ) ⊆
    range(J)`` makes ``J⁻ (I − JJ†) = 0`` (for full-row-rank J simply ``JJ† = I``).  Any
    replacement ``blend`` needs ``blend(1) = 1`` to keep this.

    Inside the region ``solve`` calls ``jacobian_at`` twice (at ``q_s`` and, unless
    α = 0, at ``q_b``) and computes two SVDs (of J_s and J(q_b)) and one r×r solve; it
    reports ``sigma_min = nan`` there (J itself is not decomposed), and ``σ_p`` of J
    outside.  ``J`` must equal ``jacobian_at(q)``.  The angle is not wrapped.
    ``jacobian_at=None`` inside the region raises :class:`ParameterError`
    (``"jacobian_at"``).  ``damping = 0``.

    Parameters
    ----------
    joint : int >= 0
        Index k of the joint whose angle defines the region (4 for θ5 of the PUMA 560).
    border : float > 0
        Region half-width θ_b (rad).
    singular_value : float
        θ_s (rad), default 0 (the PUMA wrist: θ5 = 0).
    rank : int >= 1 or None
        r, the rank of J at the singularity; None: numerical rank of J_s.
    rcond : float >= 0
        Rank cut-off of the SVDs (default 1e-10).
    blend : callable ``d -> α`` or None
        Interpolation factor as a function of ``d = |θ − θ_s|/θ_b ∈ [0, 1)``
        (default :func:`linear_blend`).
    """

    name = "modified_pseudoinverse"
    parameter_names = ("joint", "border", "singular_value", "rank", "rcond", "blend")

    def __init__(self, joint: int, border: float, singular_value: float = 0.0,
                 rank: int | None = None, rcond: float = 1e-10,
                 blend: Callable[[float], float] | None = None):
        self.joint = _check_index("joint", joint)
        self.border = positive("border", border)
        self.singular_value = finite("singular_value", singular_value)
        if rank is not None:
            rank = _check_index("rank", rank)
            if rank < 1:
                raise ParameterError("rank", f"expected an integer >= 1 or None, got {rank}")
        self.rank = rank
        self.rcond = positive("rcond", rcond, allow_zero=True)
        if blend is None:
            blend = linear_blend
        elif not callable(blend):
            raise ParameterError("blend", f"expected a callable d -> alpha, got {blend!r}")
        self.blend = blend

    def row_space(self, J_s: np.ndarray) -> np.ndarray:
        """``J̄₁`` (r×n) from the Jacobian at the singularity (see :func:`singular_row_space`)."""
        _, s, Vt = thin_svd(J_s)
        r = self.rank
        if r is None:
            r = int(np.count_nonzero(s > self.rcond * s[0]))
        return Vt[:r]

    def solve(self, J, xdot, q, jacobian_at=None):
        k, ts = self.joint, self.singular_value
        offset = q[k] - ts
        d = abs(offset)
        if d >= self.border:
            U, s, Vt = thin_svd(J)
            return InverseSolution(
                svd_apply(U, pseudoinverse_gains(s, self.rcond), Vt, xdot), 0.0, float(s[-1]))
        if jacobian_at is None:
            raise ParameterError(
                "jacobian_at", "modified_pseudoinverse needs jacobian_at(q) inside its region")
        q_x = np.array(q, dtype=float)  # one scratch copy: q_s, then q_b
        q_x[k] = ts
        J1_bar = self.row_space(jacobian_at(q_x))
        alpha = float(self.blend(d / self.border))
        qdot0 = None
        if alpha != 0.0:
            q_x[k] = ts + math.copysign(self.border, offset)
            U, s, Vt = thin_svd(jacobian_at(q_x))
            qdot0 = svd_apply(U, pseudoinverse_gains(s, self.rcond), Vt, xdot)
            qdot0 *= alpha
        return InverseSolution(_modified_apply(J, xdot, J1_bar, qdot0), 0.0, _NAN)


class DampedLeastSquares(InverseStrategy):
    """Damped least squares (21)–(23) with a constant λ.  Scenario ``"dls"``.

    ``q̇ = Jᵀ(JJᵀ + λ²I)⁻¹ ẋ = Σ σᵢ/(σᵢ² + λ²) vᵢ uᵢᵀ ẋ`` from one SVD (λ = 0: the
    pseudoinverse with cut-off ``max(m, n)·eps``).  ``sigma_min = σ_p``.

    Parameters
    ----------
    damping : float >= 0
        λ.
    """

    name = "dls"
    parameter_names = ("damping",)

    def __init__(self, damping: float):
        self.damping = positive("damping", damping, allow_zero=True)

    def solve(self, J, xdot, q, jacobian_at=None):
        U, s, Vt = thin_svd(J)
        g = dls_gains(s, self.damping, max(J.shape) * _EPS)
        return InverseSolution(svd_apply(U, g, Vt, xdot), self.damping, float(s[-1]))


class ManipulabilityDamping(InverseStrategy):
    """DLS with the manipulability-threshold damping of Nakamura & Hanafusa.

    Scenario ``"dls_manipulability"``.  ``w = √det(JJᵀ) = Π σᵢ`` (see
    :func:`manipulability` for tall J), ``λ = λ₀ (1 − w/w₀)²`` if ``w < w₀`` else 0
    (:func:`manipulability_damping`), then (23).  One SVD; ``sigma_min = σ_p``.

    Parameters
    ----------
    w0 : float > 0
        Manipulability threshold w₀.
    damping_max : float >= 0
        λ₀, the damping at ``w = 0``.
    """

    name = "dls_manipulability"
    parameter_names = ("w0", "damping_max")

    def __init__(self, w0: float, damping_max: float):
        self.w0 = positive("w0", w0)
        self.damping_max = positive("damping_max", damping_max, allow_zero=True)

    def solve(self, J, xdot, q, jacobian_at=None):
        U, s, Vt = thin_svd(J)
        lam = manipulability_damping(float(np.prod(s)), self.w0, self.damping_max)
        g = dls_gains(s, lam, max(J.shape) * _EPS)
        return InverseSolution(svd_apply(U, g, Vt, xdot), lam, float(s[-1]))


class SmallestSingularValueDamping(InverseStrategy):
    """DLS with the smallest-singular-value damping of Maciejewski & Klein.

    Scenario ``"dls_smallest_singular_value"``.  λ from
    :func:`smallest_singular_value_damping` (0 for ``σ_min >= ε``,
    ``√(σ_min(ε − σ_min))`` for ``ε/2 <= σ_min < ε``, ``ε/2`` below), then (23); every
    gain is at most ``1/ε``, so ``‖q̇‖ <= ‖ẋ‖/ε``.  One SVD; ``sigma_min = σ_p``.

    Parameters
    ----------
    epsilon : float > 0
        ε, the singular-value threshold.
    """

    name = "dls_smallest_singular_value"
    parameter_names = ("epsilon",)

    def __init__(self, epsilon: float):
        self.epsilon = positive("epsilon", epsilon)

    def solve(self, J, xdot, q, jacobian_at=None):
        U, s, Vt = thin_svd(J)
        sigma_min = float(s[-1])
        lam = smallest_singular_value_damping(sigma_min, self.epsilon)
        g = dls_gains(s, lam, max(J.shape) * _EPS)
        return InverseSolution(svd_apply(U, g, Vt, xdot), lam, sigma_min)


class SelectiveDamping(InverseStrategy):
    """Selective damping of the smallest singular direction.  Scenario ``"dls_selective"``.

    ``q̇ = Σ_{i<p} (1/σᵢ) vᵢ uᵢᵀ ẋ + σ_p/(σ_p² + λ²) v_p u_pᵀ ẋ``
    (``= Jᵀ(JJᵀ + λ² u_p u_pᵀ)⁻¹ ẋ``, :func:`selective_damping`), with λ by the
    Maciejewski–Klein rule on σ_p (``epsilon``) or a constant λ (``damping``): give
    exactly one.  The undamped directions use the pseudoinverse cut-off
    ``max(m, n)·eps``.  One SVD; ``sigma_min = σ_p``.

    Parameters
    ----------
    epsilon : float > 0, optional
        ε of :func:`smallest_singular_value_damping`.
    damping : float >= 0, optional
        A constant λ instead.
    """

    name = "dls_selective"
    parameter_names = ("epsilon", "damping")

    def __init__(self, epsilon: float | None = None, damping: float | None = None):
        if (epsilon is None) == (damping is None):
            raise ParameterError(
                "epsilon", "give exactly one of epsilon (Maciejewski-Klein rule) and damping "
                           f"(constant), got epsilon={epsilon!r}, damping={damping!r}")
        self.epsilon = None if epsilon is None else positive("epsilon", epsilon)
        self.damping = None if damping is None else positive("damping", damping,
                                                             allow_zero=True)

    def solve(self, J, xdot, q, jacobian_at=None):
        U, s, Vt = thin_svd(J)
        sigma_min = float(s[-1])
        lam = (self.damping if self.epsilon is None
               else smallest_singular_value_damping(sigma_min, self.epsilon))
        g = selective_gains(s, lam, max(J.shape) * _EPS)
        return InverseSolution(svd_apply(U, g, Vt, xdot), lam, sigma_min)


class RegionDamping(InverseStrategy):
    """Region-based damping without an online SVD (Chiaverini et al.).  Scenario ``"dls_region"``.

    ``σ̂ = |θ_k − θ_s|`` (or ``|sin(θ_k − θ_s)|`` with ``use_sine``) estimates the
    distance to the singularity (:func:`region_estimate`; ``|θ5|`` at the PUMA wrist),
    ``λ² = (1 − (σ̂/ε)²) λ²_max`` for ``σ̂ < ε`` else 0 (:func:`region_damping`), and DLS
    is solved by one linear solve ``(JJᵀ + λ²I) y = ẋ``, ``q̇ = Jᵀ y``
    (:func:`dls_solve`).  No SVD (except the fallback of :func:`dls_solve` for an exactly
    singular system at λ = 0); ``sigma_min = nan``.  Only the singularity of joint k is
    damped: others (shoulder, elbow) are not seen by σ̂.

    Parameters
    ----------
    joint : int >= 0
        Index k of the joint (4 for θ5 of the PUMA 560).
    epsilon : float > 0
        Region size ε in σ̂ units (rad, or sine).
    damping_max : float >= 0
        λ_max, the damping at σ̂ = 0.
    singular_value : float
        θ_s (rad), default 0.
    use_sine : bool
        Use ``|sin(θ_k − θ_s)|`` as σ̂.
    """

    name = "dls_region"
    parameter_names = ("joint", "epsilon", "damping_max", "singular_value", "use_sine")

    def __init__(self, joint: int, epsilon: float, damping_max: float,
                 singular_value: float = 0.0, use_sine: bool = False):
        self.joint = _check_index("joint", joint)
        self.epsilon = positive("epsilon", epsilon)
        self.damping_max = positive("damping_max", damping_max, allow_zero=True)
        self.singular_value = finite("singular_value", singular_value)
        self.use_sine = _check_bool("use_sine", use_sine)

    def damping_at(self, q) -> float:
        """λ at configuration ``q`` (from ``q[joint]`` only)."""
        sh = region_estimate(float(q[self.joint]), self.singular_value, self.use_sine)
        return region_damping(sh, self.epsilon, self.damping_max)

    def solve(self, J, xdot, q, jacobian_at=None):
        lam = self.damping_at(q)
        return InverseSolution(_dls_solve(J, xdot, lam), lam, _NAN)


#: Scenario name → strategy class.
STRATEGIES: dict[str, type] = {
    cls.name: cls
    for cls in (Transpose, Pseudoinverse, PseudoinverseRows, ModifiedPseudoinverse,
                DampedLeastSquares, ManipulabilityDamping, SmallestSingularValueDamping,
                SelectiveDamping, RegionDamping)
}


#: What a strategy entry's label may hold (besides letters and digits): it names the
#: entry's row in a table and its signals (``<label>.q``).
_LABEL_PUNCTUATION = "_-."
_NOT_ALNUM = str.maketrans("", "", _LABEL_PUNCTUATION)


@dataclasses.dataclass(frozen=True)
class StrategyParams:
    """One inverse strategy as a parameter record, checked once, on construction:
    ``kind`` (a name of :data:`STRATEGIES`) and the parameters that kind takes, every
    other one left ``None``: ``K`` (``transpose`` gain), ``rcond`` (pseudoinverse rank
    tolerance), ``damping`` (λ of ``dls``, or the constant λ of ``dls_selective``), ``w0``
    and ``damping_max`` (manipulability threshold and λ₀; λ_max of ``dls_region``),
    ``epsilon`` (σ_min threshold; for ``dls_region`` the threshold on the joint estimate
    σ̂ = |θ|, rad), ``joint`` (index of the singular joint, 0-based), ``border_deg``
    (half-width of the singular region, degrees), ``use_sine`` (σ̂ = |sin θ|); ``label``
    names the entry (its row and signals; default ``kind``).

    :func:`make_strategy` builds the strategy from it (the only place that reads these
    fields); a field ending in ``_deg`` is the strategy's parameter of the same name
    without it, in degrees (the strategy takes radians). The checks of the values are the
    strategy's own, run here once, their errors naming this record's field. An entry of
    a scenario's ``strategies:`` list (``!DifferentialIk``) is this record: its YAML keys
    are these fields.
    """

    kind: str = "pseudoinverse"
    label: str = ""
    K: Optional[float] = None
    rcond: Optional[float] = None
    damping: Optional[float] = None
    w0: Optional[float] = None
    damping_max: Optional[float] = None
    epsilon: Optional[float] = None
    joint: Optional[int] = None
    border_deg: Optional[float] = None
    use_sine: Optional[bool] = None

    def __post_init__(self):
        one_of("kind", self.kind, STRATEGIES)
        if not isinstance(self.label, str) or (
                self.label and not self.label.translate(_NOT_ALNUM).isalnum()):
            raise ParameterError("label", f"expected letters, digits, "
                                 f"{', '.join(repr(c) for c in _LABEL_PUNCTUATION)}, got "
                                 f"{self.label!r}")
        make_strategy(self)  # the strategy's own checks, once

    def name(self) -> str:
        """The entry's label, or its kind."""
        return self.label or self.kind

    def parameters(self) -> dict:
        """The strategy's keyword parameters (SI units): every field given but ``kind``
        and ``label``, a ``<name>_deg`` field as ``<name>`` in radians."""
        out = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name in ("kind", "label") or value is None:
                continue
            if f.name.endswith("_deg"):
                out[f.name[:-len("_deg")]] = np.deg2rad(value)
            else:
                out[f.name] = value
        return out

    def field_of(self, parameter: str) -> str:
        """The field holding the strategy's ``parameter`` (``border`` → ``border_deg``)."""
        return parameter if hasattr(self, parameter) or not hasattr(
            self, parameter + "_deg") else parameter + "_deg"


def make_strategy(name, **parameters) -> InverseStrategy:
    """Build the strategy registered as ``name`` in :data:`STRATEGIES` from keyword
    parameters, or the strategy of a :class:`StrategyParams` record ``name`` (no keywords
    then).

    Raises :class:`ParameterError` naming ``"strategy"`` for an unknown name, the
    parameter for an unknown or missing parameter, and the constructor's errors for bad
    values; for a record, naming the record's field.
    """
    if isinstance(name, StrategyParams):
        if parameters:
            raise ParameterError(next(iter(parameters)), "given beside a StrategyParams "
                                                         "(give one)")
        record = name
        try:
            return _make_strategy(record.kind, record.parameters())
        except ParameterError as exc:
            field = record.field_of(exc.parameter)
            detail = exc.detail if field == exc.parameter else (
                f"{exc.detail} (the strategy's {exc.parameter}, rad)")
            raise ParameterError(field, detail) from None
    return _make_strategy(name, parameters)


def _make_strategy(name, parameters: dict) -> InverseStrategy:
    try:
        cls = STRATEGIES[name]
    except (KeyError, TypeError):
        raise ParameterError("strategy", f"expected one of {sorted(STRATEGIES)}, got {name!r}"
                             ) from None
    sig = inspect.signature(cls.__init__)
    accepted = [p for p in sig.parameters if p != "self"]
    for key in parameters:
        if key not in accepted:
            raise ParameterError(key, f"not a parameter of strategy {name!r}; expected "
                                 f"one of {accepted}")
    for key, p in sig.parameters.items():
        if key != "self" and p.default is inspect.Parameter.empty and key not in parameters:
            raise ParameterError(key, f"required by strategy {name!r}")
    return cls(**parameters)
