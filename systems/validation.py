"""Argument checks shared by every block and kernel.

Each check raises :class:`ValueError` whose message names the parameter and what was
expected, so bad input fails early and readably (DESIGN.md, "Block conventions").
"""

from __future__ import annotations

import numpy as np


def as_finite_vector(name: str, value, size: int | None = None) -> np.ndarray:
    """Return ``value`` as a 1-D float array, checking its length and finiteness."""
    try:
        x = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected a vector of numbers, got {value!r}") from exc
    if size is not None and x.size != size:
        raise ValueError(f"{name}: expected {size} values, got {x.size}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name}: expected finite values, got {x.tolist()}")
    return x


def as_square_matrix(name: str, value, size: int) -> np.ndarray:
    """Return ``value`` as a ``size``×``size`` float matrix.

    A scalar ``k`` means ``k I`` and a vector means ``diag(vector)``.
    """
    a = np.asarray(value, dtype=float)
    if a.ndim == 0:
        a = float(a) * np.eye(size)
    elif a.ndim == 1:
        if a.size != size:
            raise ValueError(f"{name}: expected {size} diagonal entries, got {a.size}")
        a = np.diag(a)
    if a.shape != (size, size):
        raise ValueError(f"{name}: expected a {size}x{size} matrix, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: expected finite entries")
    return a


def symmetric_positive_definite(name: str, value, size: int) -> np.ndarray:
    """Return ``value`` as a symmetric positive-definite ``size``×``size`` matrix or raise."""
    a = as_square_matrix(name, value, size)
    if not np.allclose(a, a.T, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(a).max())):
        raise ValueError(f"{name}: expected a symmetric matrix, got {a.tolist()}")
    eig_min = float(np.linalg.eigvalsh(a).min())
    if eig_min <= 0.0:
        raise ValueError(
            f"{name}: expected a positive-definite matrix, smallest eigenvalue is {eig_min:g}"
        )
    return a


def positive(name: str, value, allow_zero: bool = False) -> float:
    """Return ``value`` as a float that is > 0 (or >= 0 with ``allow_zero``)."""
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected a number, got {value!r}") from exc
    ok = (x >= 0.0) if allow_zero else (x > 0.0)
    if not np.isfinite(x) or not ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name}: expected a finite number {bound}, got {x!r}")
    return x


def one_of(name: str, value: str, allowed) -> str:
    """Return ``value`` if it is one of ``allowed``, else raise naming the choices."""
    if value not in allowed:
        raise ValueError(f"{name}: expected one of {sorted(allowed)}, got {value!r}")
    return value
