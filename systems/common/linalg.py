"""Scalar-generic dense linear algebra for the blocks (float or AutoDiffXd entries).

:func:`solve_generic` solves ``A x = b`` with LAPACK (:func:`numpy.linalg.solve`) on the
values; for AutoDiffXd entries the derivatives follow from differentiating ``A x = b``,
``dx = A⁻¹ (db − dA x)``, solved with the same LAPACK call on the gradient columns (exact
first derivatives wherever ``A`` is non-singular; the approach of Drake's C++
``drake::math::LinearSolve``).  The pieces come from :mod:`pydrake.autodiffutils`
(``ExtractValue``, ``ExtractGradient``, ``InitializeAutoDiff``).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack as _lapack
from pydrake.autodiffutils import (
    AutoDiffXd,
    ExtractGradient,
    ExtractValue,
    InitializeAutoDiff,
)

from systems.common.validation import ParameterError

__all__ = ["solve_generic", "scalar_value", "values", "thin_svd", "singular_values",
           "solve_float"]


def thin_svd(J: np.ndarray):
    """Thin SVD ``J = U diag(s) Vt`` (s descending) of a float matrix, via LAPACK gesdd.

    Calling the LAPACK wrapper skips some of ``numpy.linalg.svd``'s per-call overhead
    (this runs every controller sample); if gesdd reports a failure it falls back to
    NumPy, which retries and raises :class:`numpy.linalg.LinAlgError` if it must.
    """
    U, s, Vt, info = _lapack.dgesdd(J, compute_uv=1, full_matrices=0)
    if info != 0:
        return np.linalg.svd(J, full_matrices=False)
    return U, s, Vt


def singular_values(J: np.ndarray) -> np.ndarray:
    """The singular values of a float matrix, descending, without the vectors: LAPACK
    gesdd with ``jobz = 'N'``, the routine ``numpy.linalg.svd(J, compute_uv=False)`` calls,
    without its per-call overhead (about 4 µs instead of 9 µs for 6×6; the same values,
    tested). If gesdd reports a failure it falls back to NumPy, which raises
    :class:`numpy.linalg.LinAlgError` if it must."""
    _, s, _, info = _lapack.dgesdd(J, compute_uv=0)
    if info != 0:
        return np.linalg.svd(J, compute_uv=False)
    return s


def solve_float(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``A x = b`` for float arrays by LAPACK ``gesv`` (LU), the routine
    :func:`numpy.linalg.solve` calls, without its per-call overhead (~1 µs instead of
    ~9 µs for 6×6). Same failure mode: :class:`numpy.linalg.LinAlgError` for an exactly
    singular ``A``. ``b`` may be a vector or a matrix.
    """
    _, _, x, info = _lapack.dgesv(A, b)
    if info > 0:
        raise np.linalg.LinAlgError("Singular matrix")
    if info < 0:  # a bad argument (cannot happen for float arrays): let NumPy say why
        return np.linalg.solve(A, b)
    return x


def scalar_value(x) -> float:
    """Float value of a float or AutoDiffXd scalar."""
    return x.value() if isinstance(x, AutoDiffXd) else float(x)


def values(a) -> np.ndarray:
    """Float array of the values of an array of float or AutoDiffXd entries."""
    a = np.asarray(a)
    if a.dtype != object:
        return a.astype(float, copy=False)
    return np.asarray(ExtractValue(a), dtype=float).reshape(a.shape)


def solve_generic(A, b) -> np.ndarray:
    """Solve ``A x = b`` for a square ``A`` and a vector ``b`` with float or AutoDiffXd
    entries (mixed freely).

    Float inputs give ``numpy.linalg.solve(A, b)``.  With AutoDiffXd entries the result is
    an AutoDiffXd object array whose values are that float solve on the values and whose
    derivatives are ``A⁻¹ (db − dA x)`` (exact).  Raises :class:`ParameterError` naming
    ``A`` for a non-square or singular ``A`` and ``b`` for a size mismatch.
    """
    A = np.asarray(A)
    b = np.asarray(b).reshape(-1)
    n = A.shape[0] if A.ndim == 2 else -1
    if A.ndim != 2 or A.shape != (n, n):
        raise ParameterError("A", f"expected a square matrix, got shape {A.shape}")
    if b.size != n:
        raise ParameterError("b", f"expected {n} values to match A, got {b.size}")
    autodiff = A.dtype == object or b.dtype == object
    A_value = values(A)
    b_value = values(b)
    try:
        x = np.linalg.solve(A_value, b_value)
    except np.linalg.LinAlgError as exc:
        raise ParameterError("A", "singular matrix") from exc
    if not autodiff:
        return x
    # Gradients of [vec(A) (column-major, as Eigen stores it); b]: one row per entry, one
    # column per derivative direction (an entry without derivatives is a zero row).
    grad = ExtractGradient(np.concatenate([A.reshape(-1, order="F"), b]).astype(object))
    dA, db = grad[:n * n], grad[n * n:]
    k = grad.shape[1]
    dA_x = np.einsum("ijk,j->ik", dA.reshape((n, n, k), order="F"), x)
    dx = np.linalg.solve(A_value, db - dA_x)
    return InitializeAutoDiff(x, dx).reshape(-1)
