"""Argument checks shared by every block and kernel.

Each check raises :class:`ParameterError` (a :class:`ValueError`) that carries the name of
the offending parameter as data (``exc.parameter``) next to what was expected
(``exc.detail``), so bad input fails early and readably and callers can map the error to
their own field names without parsing the message (docs/architecture.md, "Block
conventions").
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "ParameterError",
    "as_finite_vector",
    "as_square_matrix",
    "symmetric_positive_definite",
    "positive",
    "one_of",
    "as_finite_matrix",
    "as_finite_points",
    "finite",
    "whole_number",
    "record_or_fields",
]


class ParameterError(ValueError):
    """A parameter of a block or kernel has a bad value.

    ``ParameterError(parameter, detail)``: ``parameter`` is the parameter's name as the
    block or kernel spells it (``"K_P"``, ``"motor.R"``, ``"R_gains[1]"``), ``detail``
    says what was expected and what was given; ``str(exc)`` is ``"parameter: detail"``.
    """

    def __init__(self, parameter: str, detail: str):
        self.parameter = str(parameter)
        self.detail = str(detail)
        super().__init__(f"{self.parameter}: {self.detail}")

    def __reduce__(self):  # picklable across processes (the args are not the message)
        return (type(self), (self.parameter, self.detail))


def as_finite_vector(name: str, value, size: int | None = None) -> np.ndarray:
    """Return ``value`` as a 1-D float array, checking its length and finiteness."""
    try:
        x = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ParameterError(name, f"expected a vector of numbers, got {value!r}") from exc
    if size is not None and x.size != size:
        raise ParameterError(name, f"expected {size} values, got {x.size}")
    if not np.all(np.isfinite(x)):
        raise ParameterError(name, f"expected finite values, got {x.tolist()}")
    return x


def as_square_matrix(name: str, value, size: int) -> np.ndarray:
    """Return ``value`` as a ``size``×``size`` float matrix.

    A scalar ``k`` means ``k I`` and a vector means ``diag(vector)``.
    """
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ParameterError(name, f"expected a matrix of numbers, got {value!r}") from exc
    if a.ndim == 0:
        a = float(a) * np.eye(size)
    elif a.ndim == 1:
        if a.size != size:
            raise ParameterError(name, f"expected {size} diagonal entries, got {a.size}")
        a = np.diag(a)
    if a.shape != (size, size):
        raise ParameterError(name, f"expected a {size}x{size} matrix, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ParameterError(name, "expected finite entries")
    return a


def symmetric_positive_definite(name: str, value, size: int) -> np.ndarray:
    """Return ``value`` as a symmetric positive-definite ``size``×``size`` matrix or raise."""
    a = as_square_matrix(name, value, size)
    if not np.allclose(a, a.T, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(a).max())):
        raise ParameterError(name, f"expected a symmetric matrix, got {a.tolist()}")
    eig_min = float(np.linalg.eigvalsh(a).min())
    if eig_min <= 0.0:
        raise ParameterError(
            name, f"expected a positive-definite matrix, smallest eigenvalue is {eig_min:g}")
    return a


def positive(name: str, value, allow_zero: bool = False) -> float:
    """Return ``value`` as a float that is > 0 (or >= 0 with ``allow_zero``)."""
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise ParameterError(name, f"expected a number, got {value!r}") from exc
    ok = (x >= 0.0) if allow_zero else (x > 0.0)
    if not np.isfinite(x) or not ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise ParameterError(name, f"expected a finite number {bound}, got {x!r}")
    return x


def one_of(name: str, value: str, allowed) -> str:
    """Return ``value`` if it is one of ``allowed``, else raise naming the choices.

    ``allowed`` is one of the modules' choice constants (``METHODS``, ``TASK_ROWS``, …):
    a tuple, set or mapping of names.
    """
    try:
        ok = value in allowed
    except TypeError:  # unhashable value against a set or mapping
        ok = False
    if not ok:
        raise ParameterError(name, f"expected one of {sorted(allowed)}, got {value!r}")
    return value


def as_finite_matrix(name: str, value) -> np.ndarray:
    """Return ``value`` as a non-empty 2-D float array with finite entries (a Jacobian)."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ParameterError(name, f"expected a matrix of numbers, got {value!r}") from exc
    if a.ndim != 2 or a.shape[0] == 0 or a.shape[1] == 0:
        raise ParameterError(name, f"expected a non-empty 2-D matrix, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ParameterError(name, "expected finite entries")
    return a


def finite(name: str, value) -> float:
    """Return ``value`` as a finite float (any sign) or raise naming ``name``."""
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise ParameterError(name, f"expected a number, got {value!r}") from exc
    if not np.isfinite(x):
        raise ParameterError(name, f"expected a finite number, got {x!r}")
    return x


def as_finite_points(name: str, value, width: int = 3) -> np.ndarray:
    """Return ``value`` as a float array of shape ``(..., width)`` with finite entries
    (a batch of points, or of per-module triples)."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ParameterError(name, f"expected an array of numbers, got {value!r}") from exc
    if a.ndim == 0 or a.shape[-1] != width:
        raise ParameterError(name, f"expected an array of shape (..., {width}), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ParameterError(name, "expected finite values")
    return a


def whole_number(name: str, value, minimum: int = 1) -> int:
    """Return ``value`` as an ``int`` ``>= minimum`` (booleans and fractions refused)."""
    try:
        ok = not isinstance(value, bool) and int(value) == value and value >= minimum
    except (TypeError, ValueError, OverflowError):
        ok = False
    if not ok:
        raise ParameterError(name, f"expected a whole number >= {minimum}, got {value!r}")
    return int(value)


def record_or_fields(kind: type, record, fields: dict, name: str = "params"):
    """A block's parameter record: ``record`` (a ``kind``) as given, or one made of the
    block's keyword ``fields`` (``kind(**fields)``, which checks them), never both: a field
    given beside a record is a :class:`ParameterError` naming the field, anything else in
    place of a record one naming ``name``."""
    if record is None:
        return kind(**fields)
    if fields:
        raise ParameterError(next(iter(fields)), f"given beside {name} (give one)")
    if not isinstance(record, kind):
        raise ParameterError(name, f"expected a {kind.__name__}, got {record!r}")
    return record
