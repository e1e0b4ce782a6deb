"""Drake numeric parameters for a block's values that a sweep or an analysis may change per
Context (a gain matrix), without rebuilding the Diagram.

A value so declared lives in each Context (``Context.get_numeric_parameter``), starts at the
block's construction value (its parameter record's), is copied with the Context
(``Clone``, ``SetTimeStateAndParametersFrom``: the AutoDiff copy a linearisation makes sees
the float Context's value) and is read by the block's law at every evaluation. Two Contexts
of one Diagram can so hold two gains and be simulated side by side.
"""

import numpy as np
from pydrake.systems.framework import BasicVector_


def declare_matrix_parameter(system, T, matrix) -> int:
    """Declare ``matrix`` (a 2-D array) as a numeric parameter of ``system`` (scalar type
    ``T``), stored row-major; returns its index. Read it back with
    :func:`matrix_parameter`."""
    a = np.asarray(matrix, dtype=float)
    if a.ndim != 2:
        raise ValueError(f"matrix: expected a 2-D array, got shape {a.shape}")
    model = BasicVector_[T](a.size)
    model.SetFromVector(a.ravel())
    return system.DeclareNumericParameter(model)


def matrix_parameter(context, index: int, shape) -> np.ndarray:
    """The numeric parameter ``index`` of the block's ``context`` as a matrix of ``shape``
    (a copy: writing it changes nothing in ``context``)."""
    return context.get_numeric_parameter(index).CopyToVector().reshape(shape)


def set_matrix_parameter(context, index: int, matrix) -> None:
    """Write ``matrix`` (of the parameter's size) into the numeric parameter ``index`` of
    the block's ``context``."""
    a = np.asarray(matrix).ravel()
    parameter = context.get_mutable_numeric_parameter(index)
    if a.size != parameter.size():
        raise ValueError(f"matrix: expected {parameter.size()} values, got {a.size}")
    parameter.SetFromVector(a)
