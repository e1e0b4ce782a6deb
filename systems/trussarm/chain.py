"""Trussarm's equivalent discrete model: a chain of 3-DOF extensible gimbal modules.

Source: Lee, "Kinematic control experiments with Trussarm, a variable-geometry-truss
manipulator", PhD thesis, University of Toronto, 2000, section 3.1 (after Zanganeh, Lee &
Hughes 1997); restated in the project's Trussarm notes, section "Equivalent discrete
model".  Equation numbers in parentheses are the thesis's where the scanned text is
readable; the others are numbered locally ``(C1)``, ``(C2)``, ….

Joint vector and rotation convention (fixed project-wide)
--------------------------------------------------------
``n`` modules in series (default :data:`N_MODULES` = 4).  Module ``i`` has the variables
``(θᵢ, φᵢ, lᵢ)``: a universal joint (rotation ``θᵢ`` about the module's x axis, then
``φᵢ`` about the rotated y axis) and, by the module's symmetry about its actuator plane,
two coupled prismatic halves of length ``lᵢ/2`` each.  The stacked joint vector is

.. math::  q = [θ_1, φ_1, l_1,\\; θ_2, φ_2, l_2,\\; …,\\; θ_n, φ_n, l_n] ∈ R^{3n}.

Rotations are *active* (frame ``i`` relative to frame ``i−1``):

.. math::

    Q_i = R_x(θ_i) R_y(φ_i) =
    \\begin{bmatrix} cφ & 0 & sφ \\\\ sθ sφ & cθ & −sθ cφ \\\\ −cθ sφ & sθ & cθ cφ
    \\end{bmatrix},\\qquad Q_i k = [sφ, −sθ cφ, cθ cφ]^T.            (C1)

So a positive ``φ`` tilts the module's top toward +x and a positive ``θ`` toward −y.  (The
thesis's sentence "positive φ moves the tip toward −x" matches the passive matrices
``R_x(−θ)R_y(−φ)``; this project uses the active ones everywhere, the notes leave the choice
open.)

Chain (C2), with ``k = [0, 0, 1]ᵀ`` and the tool offset ``t`` expressed in the last frame:

.. math::

    r_i = \\tfrac{l_i}{2}(I + Q_i) k,\\qquad
    x = \\sum_{i=1}^{n} (Q_1 ⋯ Q_{i−1}) r_i + (Q_1 ⋯ Q_n) t,\\qquad
    R = Q_1 ⋯ Q_n.

So the universal joint of module ``i`` sits half its length, ``(lᵢ/2) k``, above the
module's base centre, between the two prismatic halves.  The tool frame is parallel to
the last module frame (the thesis's ``Q_t`` is ``I``); the
default tool offset is the thesis's pen, :data:`PEN_TOOL` = (−0.15, 0.28, 0) m; the
workspace and tracking code usually pass ``tool=(0, 0, 0)``.

Jacobian by the recursion of the notes (C3):

.. math::

    P_{n+1} = t,\\quad P_i = \\tfrac{l_i}{2}k + Q_i(\\tfrac{l_i}{2}k + P_{i+1}),\\quad x = P_1,

    ∂x/∂θ_j = A_j (∂Q_j/∂θ_j)(\\tfrac{l_j}{2}k + P_{j+1})\\;(\\text{same for } φ_j),\\quad
    ∂x/∂l_j = A_j\\,\\tfrac12 (I + Q_j) k,\\qquad A_j = Q_1 ⋯ Q_{j−1}.

The tool axis ``a = R k`` obeys the same recursion with every ``lᵢ`` replaced by 0 and
``t`` by ``k`` (``a = Q_1(Q_2(⋯Q_n k))``), so one kernel serves both; its ``l`` columns are 0.

Second derivatives (analytic, not automatic differentiation)
------------------------------------------------------------
For a point ``y`` of this nested form (``x`` or ``a``) and variables ``α`` of module ``i``,
``β`` of module ``j``:

* ``i = j``: ``∂²y/∂α∂β = A_i (∂²Q_i/∂α∂β)(s lᵢ/2 k + P_{i+1})`` for two angles,
  ``A_i (∂Q_i/∂α) (s k/2)`` for an angle and ``lᵢ``, 0 for ``lᵢ`` twice (``s`` = 1 for ``x``,
  0 for ``a``);
* ``i < j``: ``∂²y/∂α∂β = ω_α × ∂y/∂β`` if ``α`` is an angle, 0 if ``α = lᵢ``, where
  ``ω_{θ_i} = A_i e_x`` and ``ω_{φ_i} = A_{i+1} e_y`` are the joint axes in the base frame
  (because ``A_i (∂Q_i/∂α) Q_iᵀ A_iᵀ = [ω_α]_×``).  (C4)

All of it is checked against central finite differences in ``tests/test_trussarm_chain.py``.

Constraints
-----------
A :class:`Task` lists the kinematic constraints ``w(q)`` of the redundancy resolution
(section 3.1.2, the ``w``, ``v`` defined before (3.14)): the tool position, 3 rows,
always, then optionally the orientation rows ``h = E(R k − n_d)`` with ``E`` a selection
of rows of the 3×3 identity and ``n_d`` the desired tool axis.  ``w = [x; h]`` has ``m = task.size`` rows and the goal of a
task is ``v = [x_d; 0]``.  At most two orientation rows may be selected: ``R k`` is a unit
vector, so the three rows of ``∂(Rk)/∂q`` are always linearly dependent
(``(Rk)ᵀ ∂(Rk)/∂q = 0``) and a task with all three would make the Lagrange system singular.

Shapes: every function takes ``q`` of shape ``(..., 3n)`` (any leading batch shape) and is
pure numpy broadcasting over the batch; the only Python loops run over the ``n`` modules.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from systems.common.validation import ParameterError

__all__ = [
    "N_MODULES",
    "PEN_TOOL",
    "K",
    "Task",
    "split_joints",
    "module_rotation",
    "module_rotation_partial",
    "module_rotation_derivatives",
    "forward_kinematics",
    "position_jacobian",
    "position_hessian",
    "tool_axis",
    "axis_jacobian",
    "axis_hessian",
    "constraints",
    "constraint_jacobian",
    "constraint_hessian",
    "task_derivatives",
]

N_MODULES = 4
"""Trussarm Mark II has four modules."""

PEN_TOOL = (-0.15, 0.28, 0.0)
"""The thesis's pen offset ``t`` in the last module frame, m."""

K = np.array([0.0, 0.0, 1.0])
"""The module axis ``k``."""


# --------------------------------------------------------------------------- validation

def _as_q(q, name: str = "q") -> np.ndarray:
    try:
        a = np.asarray(q, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ParameterError(name, f"expected an array of numbers, got {q!r}") from exc
    if a.ndim == 0 or a.shape[-1] == 0 or a.shape[-1] % 3 != 0:
        raise ParameterError(
            name, f"expected shape (..., 3n) with n >= 1 modules [θ, φ, l per module], "
                  f"got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ParameterError(name, "expected finite values")
    return a


def _as_vector3(value, name: str) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ParameterError(name, f"expected 3 numbers, got {value!r}") from exc
    if a.shape != (3,):
        raise ParameterError(name, f"expected 3 numbers, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ParameterError(name, f"expected finite values, got {a.tolist()}")
    return a


# --------------------------------------------------------------------------- task

@dataclass(frozen=True)
class Task:
    """Which kinematic constraints ``w(q) = v`` a configuration must satisfy.

    Fields
    ------
    modules:
        Number of modules ``n`` (default :data:`N_MODULES`); configurations given with the
        task must have ``3n`` entries.
    tool:
        Tool offset ``t`` in the last module frame, m (default :data:`PEN_TOOL`).
    orientation_rows:
        Rows of ``E`` (indices into x, y, z of ``R k − n_d``), at most two, no repeats;
        ``()`` (default) is a position-only task.
    tool_axis:
        Desired tool axis ``n_d`` (normalised to a unit vector); default ``k``.

    ``size`` is ``m = 3 + len(orientation_rows)``; ``goal(position)`` is ``v = [x_d; 0]``.
    """

    modules: int = N_MODULES
    tool: tuple = PEN_TOOL
    orientation_rows: tuple = ()
    tool_axis: tuple = (0.0, 0.0, 1.0)
    _tool: np.ndarray = field(init=False, repr=False, compare=False)
    _axis: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        if (isinstance(self.modules, bool) or not isinstance(self.modules, (int, np.integer))
                or self.modules < 1):
            raise ParameterError("modules", f"expected a whole number >= 1, got {self.modules!r}")
        object.__setattr__(self, "modules", int(self.modules))
        tool = _as_vector3(self.tool, "tool")
        try:
            rows = tuple(int(r) for r in self.orientation_rows)
        except (TypeError, ValueError) as exc:
            raise ParameterError("orientation_rows",
                                 f"expected row indices in 0..2, got {self.orientation_rows!r}"
                                 ) from exc
        if any(r not in (0, 1, 2) for r in rows) or len(set(rows)) != len(rows):
            raise ParameterError("orientation_rows",
                                 f"expected distinct row indices in 0..2, got {rows}")
        if len(rows) > 2:
            raise ParameterError(
                "orientation_rows",
                "at most 2 rows: R k is a unit vector, so its three rows have dependent "
                "Jacobians and the Lagrange system would be singular")
        axis = _as_vector3(self.tool_axis, "tool_axis")
        norm = float(np.linalg.norm(axis))
        if norm < 1e-12:
            raise ParameterError("tool_axis", "expected a nonzero vector")
        axis = axis / norm
        object.__setattr__(self, "tool", tuple(float(v) for v in tool))
        object.__setattr__(self, "orientation_rows", rows)
        object.__setattr__(self, "tool_axis", tuple(float(v) for v in axis))
        object.__setattr__(self, "_tool", tool)
        object.__setattr__(self, "_axis", axis)

    @property
    def p(self) -> int:
        """Number of joint variables ``p = 3n``."""
        return 3 * self.modules

    @property
    def size(self) -> int:
        """Number of constraint rows ``m``."""
        return 3 + len(self.orientation_rows)

    def goal(self, position) -> np.ndarray:
        """The goal ``v = [x_d; 0]`` of this task for the tool position ``x_d``."""
        return np.concatenate([_as_vector3(position, "position"),
                               np.zeros(len(self.orientation_rows))])


# --------------------------------------------------------------------------- rotations

def split_joints(q):
    """``(θ, φ, l)``, each of shape ``(..., n)``, from ``q`` of shape ``(..., 3n)``."""
    a = _as_q(q)
    return a[..., 0::3], a[..., 1::3], a[..., 2::3]


def _rx(theta, order):
    c = np.cos(theta + order * np.pi / 2)
    s = np.sin(theta + order * np.pi / 2)
    out = np.zeros(np.shape(theta) + (3, 3))
    out[..., 0, 0] = 1.0 if order == 0 else 0.0
    out[..., 1, 1] = c
    out[..., 1, 2] = -s
    out[..., 2, 1] = s
    out[..., 2, 2] = c
    return out


def _ry(phi, order):
    c = np.cos(phi + order * np.pi / 2)
    s = np.sin(phi + order * np.pi / 2)
    out = np.zeros(np.shape(phi) + (3, 3))
    out[..., 1, 1] = 1.0 if order == 0 else 0.0
    out[..., 0, 0] = c
    out[..., 0, 2] = s
    out[..., 2, 0] = -s
    out[..., 2, 2] = c
    return out


def _rotation(theta, phi):
    """Q = R_x(θ)R_y(φ) written out (C1), batch ``theta.shape + (3, 3)``."""
    ct, st, cp, sp = np.cos(theta), np.sin(theta), np.cos(phi), np.sin(phi)
    out = np.empty(np.shape(theta) + (3, 3))
    out[..., 0, 0] = cp
    out[..., 0, 1] = 0.0
    out[..., 0, 2] = sp
    out[..., 1, 0] = st * sp
    out[..., 1, 1] = ct
    out[..., 1, 2] = -st * cp
    out[..., 2, 0] = -ct * sp
    out[..., 2, 1] = st
    out[..., 2, 2] = ct * cp
    return out


def _angles(theta, phi):
    try:
        t = np.asarray(theta, dtype=float)
        p = np.asarray(phi, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ParameterError("theta", "expected numbers") from exc
    if not np.all(np.isfinite(t)):
        raise ParameterError("theta", "expected finite values")
    if not np.all(np.isfinite(p)):
        raise ParameterError("phi", "expected finite values")
    try:
        return np.broadcast_arrays(t, p)
    except ValueError as exc:
        raise ParameterError("phi", f"shape {p.shape} does not broadcast with theta's "
                                    f"{t.shape}") from exc


def module_rotation(theta, phi) -> np.ndarray:
    """``Q = R_x(θ) R_y(φ)`` (C1), shape ``broadcast(θ, φ).shape + (3, 3)``."""
    t, p = _angles(theta, phi)
    return _rotation(t, p)


def module_rotation_partial(theta, phi, d_theta: int = 0, d_phi: int = 0) -> np.ndarray:
    """``∂^{a+b} Q / ∂θ^a ∂φ^b = R_x^{(a)}(θ) R_y^{(b)}(φ)`` for ``a = d_theta``, ``b = d_phi``."""
    for name, order in (("d_theta", d_theta), ("d_phi", d_phi)):
        if not isinstance(order, (int, np.integer)) or order < 0:
            raise ParameterError(name, f"expected an integer >= 0, got {order!r}")
    t, p = _angles(theta, phi)
    return _rx(t, int(d_theta)) @ _ry(p, int(d_phi))


def module_rotation_derivatives(theta, phi):
    """``(∂Q/∂θ, ∂Q/∂φ)``, each ``broadcast(θ, φ).shape + (3, 3)``."""
    t, p = _angles(theta, phi)
    return _rx(t, 1) @ _ry(p, 0), _rx(t, 0) @ _ry(p, 1)


# --------------------------------------------------------------------------- kernels

def _mv(M, v):
    """Batched matrix-vector product ``M v`` for ``M (..., 3, 3)``, ``v (..., 3)``.

    One configuration (a block's sample: ``M`` 3×3) takes the plain product, which costs
    less than half of ``einsum``'s parsing; batches (the workspace sweeps) take
    ``einsum``, twice as fast as a broadcast ``matmul`` there."""
    if M.ndim == 2 and v.ndim == 1:
        return M @ v
    return np.einsum("...ij,...j->...i", M, v)


def _cross(a, b):
    """``a × b`` over the last axis (length 3), broadcast: ``numpy.cross`` without its
    axis bookkeeping (about half its cost on the small arrays of one configuration)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def forward_kinematics(q, tool=PEN_TOOL):
    """Tool position ``x (..., 3)`` and orientation ``R (..., 3, 3)`` of the chain (C2).

    Pure broadcasting over the leading dimensions of ``q (..., 3n)``; memory is a few
    ``(..., 3, 3)`` arrays (the modules are visited one at a time).
    """
    a = _as_q(q)
    t = _as_vector3(tool, "tool")
    n = a.shape[-1] // 3
    batch = a.shape[:-1]
    x = np.zeros(batch + (3,))
    A = np.broadcast_to(np.eye(3), batch + (3, 3)).copy()
    for i in range(n):
        Qi = _rotation(a[..., 3 * i], a[..., 3 * i + 1])
        half = 0.5 * a[..., 3 * i + 2]
        r = Qi[..., :, 2] * half[..., None]      # (l/2) Q k
        r[..., 2] += half                         # + (l/2) k
        x += _mv(A, r)
        A = A @ Qi
    x += _mv(A, t)
    return x, A


def _point_derivatives(a: np.ndarray, tool: np.ndarray, with_lengths: bool, order: int):
    """Value, Jacobian and (order 2) Hessian of a nested chain point (C3), (C4).

    ``with_lengths`` True: the tool position ``x`` (tool offset ``tool``); False: the tool
    axis ``R tool`` (lengths ignored).  Returns ``y (..., 3)``, ``J (..., 3, p)`` and
    ``H (..., 3, p, p)`` (``None`` for order 1).
    """
    n = a.shape[-1] // 3
    p = 3 * n
    batch = a.shape[:-1]
    s = 1.0 if with_lengths else 0.0
    theta, phi, length = a[..., 0::3], a[..., 1::3], a[..., 2::3]
    Q = _rotation(theta, phi)                                    # (..., n, 3, 3)
    dQ = [_rx(theta, 1) @ _ry(phi, 0), _rx(theta, 0) @ _ry(phi, 1)]
    if order >= 2:
        ddQ = [[_rx(theta, 2) @ _ry(phi, 0), _rx(theta, 1) @ _ry(phi, 1)],
               [_rx(theta, 1) @ _ry(phi, 1), _rx(theta, 0) @ _ry(phi, 2)]]
    half_k = np.zeros(batch + (n, 3))
    half_k[..., 2] = s * 0.5 * length                            # s (l_i/2) k
    # Backward recursion: c_i = s(l_i/2)k + P_{i+1}, P_i = s(l_i/2)k + Q_i c_i.
    P = np.broadcast_to(tool, batch + (3,)).copy()
    c = [None] * n
    for i in reversed(range(n)):
        c[i] = half_k[..., i, :] + P
        P = half_k[..., i, :] + _mv(Q[..., i, :, :], c[i])
    y = P
    # Forward products A_i = Q_1 ... Q_{i-1}.
    A = [np.broadcast_to(np.eye(3), batch + (3, 3))]
    for i in range(n):
        A.append(A[i] @ Q[..., i, :, :])
    J = np.zeros(batch + (3, p))
    for i in range(n):
        for d in range(2):
            J[..., :, 3 * i + d] = _mv(A[i], _mv(dQ[d][..., i, :, :], c[i]))
        if with_lengths:
            J[..., :, 3 * i + 2] = 0.5 * _mv(A[i], K + Q[..., i, :, 2])
    if order < 2:
        return y, J, None
    H = np.zeros(batch + (3, p, p))
    half_unit = s * 0.5 * K
    for i in range(n):
        # Same module.
        for d in range(2):
            for e in range(2):
                H[..., :, 3 * i + d, 3 * i + e] = _mv(A[i], _mv(ddQ[d][e][..., i, :, :], c[i]))
            if with_lengths:
                col = _mv(A[i], _mv(dQ[d][..., i, :, :], np.broadcast_to(half_unit, batch + (3,))))
                H[..., :, 3 * i + d, 3 * i + 2] = col
                H[..., :, 3 * i + 2, 3 * i + d] = col
        # Later modules: omega_alpha x dy/dbeta.
        omegas = (A[i][..., :, 0], A[i + 1][..., :, 1])          # A_i e_x, A_{i+1} e_y
        for d in range(2):
            cross = _cross(omegas[d][..., None, :],
                           np.swapaxes(J[..., :, 3 * (i + 1):], -1, -2))  # (..., cols, 3)
            block = np.swapaxes(cross, -1, -2)                              # (..., 3, cols)
            H[..., :, 3 * i + d, 3 * (i + 1):] = block
            H[..., :, 3 * (i + 1):, 3 * i + d] = block
    return y, J, H


def position_jacobian(q, tool=PEN_TOOL) -> np.ndarray:
    """``∂x/∂q``, shape ``(..., 3, 3n)``, by the recursion (C3)."""
    return _point_derivatives(_as_q(q), _as_vector3(tool, "tool"), True, 1)[1]


def position_hessian(q, tool=PEN_TOOL) -> np.ndarray:
    """``∂²x/∂q²``, shape ``(..., 3, 3n, 3n)`` (``[..., r, a, b] = ∂²x_r/∂q_a∂q_b``), (C4)."""
    return _point_derivatives(_as_q(q), _as_vector3(tool, "tool"), True, 2)[2]


def tool_axis(q) -> np.ndarray:
    """``R k``, shape ``(..., 3)``."""
    return _point_derivatives(_as_q(q), K, False, 1)[0]


def axis_jacobian(q) -> np.ndarray:
    """``∂(R k)/∂q``, shape ``(..., 3, 3n)`` (the ``l`` columns are 0)."""
    return _point_derivatives(_as_q(q), K, False, 1)[1]


def axis_hessian(q) -> np.ndarray:
    """``∂²(R k)/∂q²``, shape ``(..., 3, 3n, 3n)``."""
    return _point_derivatives(_as_q(q), K, False, 2)[2]


def _check_task(task) -> Task:
    if not isinstance(task, Task):
        raise ParameterError("task", f"expected a Task, got {type(task).__name__}")
    return task


def task_derivatives(q, task: Task, order: int = 1):
    """``(w, ∂w/∂q, ∂²w/∂q²)`` of the task's constraints in one pass.

    Shapes ``(..., m)``, ``(..., m, p)`` and ``(..., m, p, p)``; the Hessian is ``None`` for
    ``order=1``.  ``w = [x; E(R k − n_d)]`` (section 3.1.2).
    """
    a = _as_q(q)
    task = _check_task(task)
    if a.shape[-1] != task.p:
        raise ParameterError("q", f"expected {task.p} joint values per configuration for "
                                  f"the task's {task.modules} modules, got {a.shape[-1]}")
    if order not in (1, 2):
        raise ParameterError("order", f"expected 1 or 2, got {order!r}")
    x, Jx, Hx = _point_derivatives(a, task._tool, True, order)
    rows = list(task.orientation_rows)
    if not rows:
        return x, Jx, Hx
    u, Ju, Hu = _point_derivatives(a, K, False, order)
    w = np.concatenate([x, u[..., rows] - task._axis[rows]], axis=-1)
    J = np.concatenate([Jx, Ju[..., rows, :]], axis=-2)
    H = None if Hx is None else np.concatenate([Hx, Hu[..., rows, :, :]], axis=-3)
    return w, J, H


def constraints(q, task: Task) -> np.ndarray:
    """``w(q) = [x; E(R k − n_d)]``, shape ``(..., m)``."""
    return task_derivatives(q, task, 1)[0]


def constraint_jacobian(q, task: Task) -> np.ndarray:
    """``∂w/∂q``, shape ``(..., m, 3n)`` (analytic)."""
    return task_derivatives(q, task, 1)[1]


def constraint_hessian(q, task: Task) -> np.ndarray:
    """``∂²w/∂q²``, shape ``(..., m, 3n, 3n)`` (analytic, (C4))."""
    return task_derivatives(q, task, 2)[2]
