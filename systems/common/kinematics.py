"""Task-space kinematics kernel: poses, Jacobians, bias accelerations and task errors.

Pure functions (no :class:`~pydrake.systems.framework.LeafSystem`) shared by the
controller blocks.  Every function works for a ``MultibodyPlant_[float]`` and for the
``MultibodyPlant_[AutoDiffXd]`` returned by ``plant.ToAutoDiffXd()``: only the plant's
own methods, :mod:`pydrake.math` scalar functions and numpy operations that act
elementwise on object arrays are used on state-dependent values (never
:mod:`numpy.linalg`), so derivatives propagate through them.

Task-vector convention
----------------------
The 6-row task vector follows Drake's spatial-velocity order,

.. math::

    \\mathbf{x} = [\\omega_x, \\omega_y, \\omega_z, v_x, v_y, v_z]^T,

angular rows first, then translational rows, all expressed in the world frame W.
Named subsets of these rows are listed in :data:`TASK_ROWS`.

Orientation errors
------------------
With the desired rotation :math:`R_d` and the current rotation :math:`R` (both
``R_WF``, world from frame), the error rotation is taken in the world frame,

.. math::

    R_e = R_d R^T = \\mathrm{Rot}(\\mathbf{u}, \\theta), \\qquad \\theta \\in [0, \\pi],
    \\tag{1}

so that an angular velocity :math:`\\omega_W = K e(R_d, R)` with :math:`K > 0`
rotates :math:`R` towards :math:`R_d`.  The four error vectors listed by Wu & Lin
(1996) [WuLin1996]_, see :func:`orientation_error`, and their first-order behaviour
near :math:`\\theta = 0` are

* ``"angle_axis"``: :math:`\\theta\\mathbf{u}` (2), ≈ :math:`\\theta\\mathbf{u}`;
* ``"rodrigues"``: :math:`\\mathbf{u}\\tan(\\theta/2)` (3), ≈ :math:`\\tfrac12\\theta\\mathbf{u}`;
* ``"lwp"``: :math:`\\mathbf{u}\\sin\\theta` (4), ≈ :math:`\\theta\\mathbf{u}`;
* ``"quaternion"``: :math:`\\mathbf{u}\\sin(\\theta/2)` (5), ≈ :math:`\\tfrac12\\theta\\mathbf{u}`.

References
----------
.. [WuLin1996] S.-L. Wu and S.-K. Lin, "Damped-rate resolved-acceleration control for
   manipulators", IFAC World Congress, 1996.  The four orientation errors are listed
   after its eq. (6); its task vector is ordered ``[r; ω]``, here it is ``[ω; r]``.
   The equations of this module are numbered (1)-(10) locally.
.. [LWP1980] J. Y. S. Luh, M. W. Walker and R. P. C. Paul, "Resolved-acceleration
   control of mechanical manipulators", IEEE Trans. Automatic Control AC-25(3), 1980.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from types import MappingProxyType

import math

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.math import RigidTransform_, RotationMatrix_, atan2, sqrt
from pydrake.multibody.tree import JacobianWrtVariable, ModelInstanceIndex

from systems.common.validation import ParameterError, one_of

__all__ = [
    "TASK_ROWS",
    "POSE_VECTOR_SIZE",
    "check_frame",
    "desired_pose_error",
    "float_pose_error",
    "float_pose_errors",
    "pose_from_vector",
    "pose_vector",
    "ORIENTATION_ERRORS",
    "task_rows",
    "float_quaternion",
    "pose",
    "jacobian",
    "jdot_v",
    "task_velocity",
    "orientation_error",
    "orientation_error_scale",
    "ORIENTATION_SCALES",
    "ORIENTATION_SMALL_ANGLE_GAIN",
    "position_error",
    "task_error",
]

#: Named subsets of the 6-row task vector ``[ωx, ωy, ωz, vx, vy, vz]``.
#: ``"planar"`` is the (yaw, x, y) task of an arm moving in the world x-y plane.
#: Read-only: the one list of row names.
TASK_ROWS: Mapping[str, tuple[int, ...]] = MappingProxyType({
    "full": (0, 1, 2, 3, 4, 5),
    "position": (3, 4, 5),
    "orientation": (0, 1, 2),
    "xy": (3, 4),
    "planar": (2, 3, 4),
})

#: Names accepted by :func:`orientation_error` (``kind``).
ORIENTATION_ERRORS: tuple[str, ...] = ("angle_axis", "rodrigues", "lwp", "quaternion")

#: ``de/dθ`` of each :func:`orientation_error` kind at ``θ = 0``: the half-angle forms
#: (``rodrigues``, ``quaternion``) are ≈ θu/2, so a loop ``ω̇ = K_P e − K_D ω`` built on
#: them has the small-angle stiffness ``K_P/2``, not ``K_P``.  Read-only.
ORIENTATION_SMALL_ANGLE_GAIN: Mapping[str, float] = MappingProxyType({
    "angle_axis": 1.0, "rodrigues": 0.5, "lwp": 1.0, "quaternion": 0.5})

#: How a controller scales the orientation error (:func:`orientation_error_scale`):
#: ``"unit_gain"`` divides each kind by its :data:`ORIENTATION_SMALL_ANGLE_GAIN` (so
#: every kind is ≈ θu near θ = 0 and the gains mean what they say: K_P = 64, K_D = 16
#: is the double pole at −8 in every direction); ``"as_defined"`` uses the vectors as
#: the paper prints them (halving the stiffness of the half-angle forms).
ORIENTATION_SCALES: tuple[str, ...] = ("unit_gain", "as_defined")


def orientation_error_scale(kind: str, scale: str = "unit_gain") -> float:
    """The factor a controller applies to :func:`orientation_error` of ``kind`` under the
    convention ``scale`` (:data:`ORIENTATION_SCALES`): ``1/(de/dθ at 0)`` for
    ``"unit_gain"``, 1 for ``"as_defined"``."""
    one_of("orientation", kind, ORIENTATION_ERRORS)
    one_of("orientation_scale", scale, ORIENTATION_SCALES)
    return 1.0 / ORIENTATION_SMALL_ANGLE_GAIN[kind] if scale == "unit_gain" else 1.0

# Below this value of ||q_v|| = sin(θ/2) the angle-axis vector is evaluated with a
# series in ||q_v||^2 instead of atan2(||q_v||, q_w) / ||q_v||  (see _angle_axis).
_SMALL_SIN_HALF_ANGLE = 1e-4

# Inputs to orientation_error must be rotations to this tolerance (on |RᵀR - I|).
_ROTATION_TOL = 1e-6

# Rodrigues parameters u tan(θ/2) = q_v / q_w are unbounded as θ → π (q_w → 0).
_RODRIGUES_MIN_QW = 1e-9


# --------------------------------------------------------------------------- rows


def task_rows(rows="full") -> tuple[int, ...]:
    """Resolve a row selection of the 6-row task vector.

    Parameters
    ----------
    rows : str or sequence of int
        A key of :data:`TASK_ROWS` (``"full"``, ``"position"``, ``"orientation"``,
        ``"xy"``, ``"planar"``) or an explicit, non-empty sequence of distinct row
        indices in ``0..5`` (0-2 angular, 3-5 translational).

    Returns
    -------
    tuple of int
        The selected row indices, in the order given.

    Raises
    ------
    systems.common.validation.ParameterError
        If ``rows`` is an unknown name, empty, contains a non-integer, an index
        outside ``0..5`` or a repeated index.
    """
    if isinstance(rows, str):
        one_of("rows", rows, TASK_ROWS)
        return TASK_ROWS[rows]
    if not isinstance(rows, (Sequence, np.ndarray)):
        raise ParameterError(
            "rows", f"expected a name in {sorted(TASK_ROWS)} or a sequence of row "
            f"indices in 0..5, got {rows!r}"
        )
    out = []
    for r in rows:
        if isinstance(r, (bool, np.bool_)) or not isinstance(r, (int, np.integer)):
            raise ParameterError("rows", f"expected integer row indices in 0..5, got {r!r}")
        if not 0 <= int(r) <= 5:
            raise ParameterError("rows", f"row index {int(r)} is outside 0..5")
        out.append(int(r))
    if not out:
        raise ParameterError("rows", "expected at least one row index, got an empty sequence")
    if len(set(out)) != len(out):
        raise ParameterError("rows", f"expected distinct row indices, got {out}")
    return tuple(out)


def _row_list(rows, check: bool) -> list:
    return list(task_rows(rows)) if check else list(rows)


# ---------------------------------------------------------------------- plant maps


def pose(plant, context, frame_E, frame_A=None):
    """Pose ``X_AE`` of frame E in frame A (default: the world frame, ``X_WE``).

    Parameters
    ----------
    plant : MultibodyPlant_[float] or MultibodyPlant_[AutoDiffXd]
    context : Context of ``plant``
    frame_E : Frame of ``plant``
    frame_A : Frame of ``plant``, optional
        Measured-in frame; ``plant.world_frame()`` when omitted.

    Returns
    -------
    RigidTransform_[T]
        ``frame_E.CalcPose(context, frame_A)``, with T the plant's scalar type.
    """
    if frame_A is None:
        frame_A = plant.world_frame()
    return frame_E.CalcPose(context, frame_A)


def jacobian(plant, context, frame_E, rows="full", *, check: bool = True) -> np.ndarray:
    """World-frame geometric Jacobian of frame E's origin, rows ``[angular; translational]``.

    The full Jacobian maps generalized velocities to the spatial velocity of E's
    origin measured and expressed in W,

    .. math::

        V_{WE} = \\begin{bmatrix} \\omega_{WE} \\\\ v_{WE_o} \\end{bmatrix} = J(q)\\, v,
        \\tag{6}

    computed with ``CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV,
    frame_E, [0, 0, 0], W, W)``; the ``rows`` of eq. (6) are returned.

    Parameters
    ----------
    plant, context, frame_E
        As in :func:`pose`.
    rows : str or sequence of int
        Row selection, see :func:`task_rows`.
    check : bool
        ``False`` skips resolving and checking ``rows``, which must then already be a
        sequence of valid indices (e.g. from :func:`task_rows`, for a control loop).

    Returns
    -------
    ndarray, shape (len(rows), nv)
        ``float`` for a float plant, ``object`` (AutoDiffXd) for an AutoDiff plant.
    """
    idx = _row_list(rows, check)
    world = plant.world_frame()
    J = plant.CalcJacobianSpatialVelocity(
        context, JacobianWrtVariable.kV, frame_E, np.zeros(3), world, world
    )
    return J[idx, :]


def jdot_v(plant, context, frame_E, rows="full", *, check: bool = True) -> np.ndarray:
    """Bias acceleration ``J̇ v`` of frame E's origin, rows ``[angular; translational]``.

    Differentiating eq. (6) in time gives the spatial acceleration

    .. math::

        A_{WE} = J(q)\\,\\dot v + \\dot J(q, v)\\, v,  \\tag{7}

    and ``J̇ v`` is the part that remains when :math:`\\dot v = 0`, returned by
    ``CalcBiasSpatialAcceleration`` (measured and expressed in W).

    Parameters
    ----------
    plant, context, frame_E
        As in :func:`pose`.
    rows : str or sequence of int
        Row selection, see :func:`task_rows`.
    check : bool
        As in :func:`jacobian`.

    Returns
    -------
    ndarray, shape (len(rows),)
    """
    idx = _row_list(rows, check)
    world = plant.world_frame()
    A = plant.CalcBiasSpatialAcceleration(
        context, JacobianWrtVariable.kV, frame_E, np.zeros(3), world, world
    )
    return np.asarray(A.get_coeffs())[idx]


def task_velocity(plant, context, frame_E, rows="full", *, check: bool = True) -> np.ndarray:
    """Task velocity ``J v`` of frame E's origin (eq. 6), rows selected.

    Evaluated as ``frame_E.CalcSpatialVelocityInWorld(context)``, which equals the
    product of :func:`jacobian` with the context's generalized velocities (``check`` as
    in :func:`jacobian`).

    Returns
    -------
    ndarray, shape (len(rows),)
    """
    idx = _row_list(rows, check)
    V = frame_E.CalcSpatialVelocityInWorld(context)
    return np.asarray(V.get_coeffs())[idx]


# ------------------------------------------------------------------ scalar helpers


def _value(x) -> float:
    """Float value of a float or AutoDiffXd scalar (for branching only)."""
    return x.value() if isinstance(x, AutoDiffXd) else float(x)


def _is_autodiff(a: np.ndarray) -> bool:
    return a.dtype == object


def _as_rotation_array(name: str, R) -> np.ndarray:
    """3×3 array (float or AutoDiffXd object array) of a rotation given in any form."""
    if hasattr(R, "matrix"):  # RotationMatrix_[T]
        M = np.asarray(R.matrix())
    else:
        M = np.asarray(R)
    if M.shape != (3, 3):
        raise ParameterError(
            name, f"expected a RotationMatrix or a 3x3 array, got shape {M.shape}")
    if M.dtype == object:
        scalars = (AutoDiffXd, float, int, np.floating, np.integer)
        if not all(isinstance(m, scalars) for m in M.flat):
            raise ParameterError(name, "expected float or AutoDiffXd entries")
        vals = np.array([_value(m) for m in M.flat])
    else:
        try:
            M = M.astype(float)
        except (TypeError, ValueError) as exc:
            raise ParameterError(name, "expected numeric entries") from exc
        vals = M.reshape(-1)
    if not np.all(np.isfinite(vals)):
        raise ParameterError(name, "expected finite entries")
    V = vals.reshape(3, 3)  # float values: checking them does not touch derivatives
    if np.abs(V.T @ V - np.eye(3)).max() > _ROTATION_TOL or np.linalg.det(V) <= 0.0:
        raise ParameterError(name, "expected a proper rotation matrix (RᵀR = I, det R = 1)")
    return M


def _rotation_array(R) -> np.ndarray:
    """3×3 array of a rotation given in any form, unchecked (``check=False``); the same
    array as :func:`_as_rotation_array` returns for a valid rotation."""
    M = np.asarray(R.matrix()) if hasattr(R, "matrix") else np.asarray(R)
    return M if M.dtype == object else M.astype(float)


def _to_autodiff(M: np.ndarray) -> np.ndarray:
    """Object array whose every entry is an AutoDiffXd (floats get empty gradients)."""
    return np.vectorize(lambda m: m if isinstance(m, AutoDiffXd) else AutoDiffXd(float(m)),
                        otypes=[object])(M)


def _error_quaternion(R_e: np.ndarray):
    """Unit quaternion ``(q_w, q_v)`` of ``R_e`` with ``q_w >= 0``.

    AutoDiffXd: ``RotationMatrix_[AutoDiffXd](R_e).ToQuaternion()`` (its branch between
    the trace and diagonal-element formulas is taken on values, and the derivatives of
    the chosen branch are exact). Float: :func:`float_quaternion`, the same formulas.
    """
    if _is_autodiff(R_e):
        q = RotationMatrix_[AutoDiffXd](_to_autodiff(R_e)).ToQuaternion()
        w, v = q.w(), np.asarray(q.xyz())
    else:
        w, v = float_quaternion(R_e)
    if _value(w) < 0.0:  # q and -q are the same rotation; pick the θ ∈ [0, π] one
        w, v = -w, -v
    return w, v


def float_quaternion(R_e: np.ndarray):
    """Unit quaternion ``(q_w, q_v)``, ``q_w >= 0``, of a float rotation matrix, in plain
    Python floats: the trace form when 1 + trace is the largest of the four candidates,
    else the form led by the largest diagonal entry (no cancellation in any branch),
    normalised. The same numbers as ``RotationMatrix(R_e).ToQuaternion()`` to rounding
    (tested), for a quarter to a fifth of the cost of the bindings: this runs every
    controller sample."""
    w, x, y, z = _unit_quaternion(R_e.tolist())
    return w, np.array((x, y, z))


def _unit_quaternion(m) -> tuple:
    """``(w, x, y, z)`` of :func:`float_quaternion` for ``R_e`` given as nested lists
    ``m`` (3×3), in Python floats, ``w >= 0``."""
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = m
    trace = m00 + m11 + m22
    if trace >= m00 and trace >= m11 and trace >= m22:
        w, x, y, z = 1.0 + trace, m21 - m12, m02 - m20, m10 - m01
    elif m00 >= m11 and m00 >= m22:
        w, x, y, z = m21 - m12, 1.0 - (trace - 2.0 * m00), m01 + m10, m02 + m20
    elif m11 >= m22:
        w, x, y, z = m02 - m20, m01 + m10, 1.0 - (trace - 2.0 * m11), m12 + m21
    else:
        w, x, y, z = m10 - m01, m02 + m20, m12 + m21, 1.0 - (trace - 2.0 * m22)
    scale = (-1.0 if w < 0.0 else 1.0) / math.sqrt(w * w + x * x + y * y + z * z)
    return w * scale, x * scale, y * scale, z * scale


def _angle_axis(w, v) -> np.ndarray:
    """Rotation vector ``θ u`` from a unit quaternion with ``w >= 0``.

    With ``s = ||q_v|| = sin(θ/2)`` and ``w = cos(θ/2)``,

    .. math::

        \\theta\\mathbf{u} = \\frac{2\\,\\mathrm{atan2}(s, w)}{s}\\, \\mathbf{q}_v.  \\tag{8}

    The factor :math:`f(s) = 2\\,\\mathrm{atan2}(s, w)/s` is smooth at ``s = 0`` but
    evaluating it literally there divides by zero and differentiates ``sqrt`` at 0
    (an infinite AutoDiff derivative).  For ``s < 1e-4`` it is replaced by its
    series in :math:`t = s^2 / w^2` (no square root, so smooth derivatives),

    .. math::

        f = \\frac{2}{w}\\left(1 - \\frac{t}{3} + \\frac{t^2}{5} - \\frac{t^3}{7}\\right)
            + O(t^4),   \\tag{9}

    whose truncation error (≈ 1e-32 relative) is far below double precision.
    """
    s2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
    if _value(s2) < _SMALL_SIN_HALF_ANGLE**2:
        t = s2 / (w * w)
        f = (2.0 / w) * (1.0 - t / 3.0 + t * t / 5.0 - t * t * t / 7.0)
    elif isinstance(s2, float):
        s = math.sqrt(s2)
        f = 2.0 * math.atan2(s, w) / s
    else:
        s = sqrt(s2)
        f = 2.0 * atan2(s, w) / s
    return f * v


# ------------------------------------------------------------------------- errors


def orientation_error(R_d, R, kind: str = "quaternion", *, check: bool = True) -> np.ndarray:
    """Orientation error vector of Wu & Lin (1996) between ``R_d`` and ``R``.

    With :math:`R_e = R_d R^T = \\mathrm{Rot}(\\mathbf{u}, \\theta)`, eq. (1),
    :math:`\\theta \\in [0, \\pi]`, and columns :math:`\\mathbf{n}, \\mathbf{s},
    \\mathbf{a}` of :math:`R` (:math:`\\mathbf{n}_d, \\mathbf{s}_d, \\mathbf{a}_d` of
    :math:`R_d`):

    * ``"angle_axis"``: :math:`e = \\theta\\mathbf{u}`  (2), via eqs. (8)-(9);
    * ``"rodrigues"``: :math:`e = \\mathbf{u}\\tan(\\theta/2) = \\mathbf{q}_v / q_w`  (3);
    * ``"lwp"`` (Luh-Walker-Paul):
      :math:`e = \\mathbf{u}\\sin\\theta = \\tfrac12(\\mathbf{n}\\times\\mathbf{n}_d
      + \\mathbf{s}\\times\\mathbf{s}_d + \\mathbf{a}\\times\\mathbf{a}_d)`  (4);
    * ``"quaternion"``: :math:`e = \\mathbf{u}\\sin(\\theta/2) = \\mathbf{q}_v`, the
      vector part of the unit quaternion of :math:`R_e` with :math:`q_w \\ge 0`  (5).

    All four are expressed in the world frame, vanish at :math:`R = R_d` and are
    smooth there (also for AutoDiffXd).  For a small error
    :math:`R = \\mathrm{Rot}(\\delta) R_d` one has :math:`R_e = \\mathrm{Rot}(-\\delta)`,
    so ``angle_axis`` and ``lwp`` are ≈ :math:`-\\delta` and ``rodrigues`` and
    ``quaternion`` are ≈ :math:`-\\delta/2`.

    Parameters
    ----------
    R_d, R : RotationMatrix_[T] or array_like, shape (3, 3)
        Desired and current rotations ``R_WF``; float or AutoDiffXd entries, mixed
        freely (the result is AutoDiffXd if either is).
    kind : str
        One of :data:`ORIENTATION_ERRORS`.
    check : bool
        ``False`` skips checking ``kind`` and that the inputs are rotations (for a control
        loop that validated ``kind`` at construction; the result is the same for valid
        arguments).  The ``rodrigues`` singularity at θ = π raises either way.

    Returns
    -------
    ndarray, shape (3,)

    Raises
    ------
    systems.common.validation.ParameterError
        For an unknown ``kind``, an input that is not a finite 3×3 rotation matrix
        (to 1e-6 in :math:`R^T R = I`, with :math:`\\det R > 0`), or for
        ``kind="rodrigues"`` when :math:`\\theta` is within ~2e-9 rad of
        :math:`\\pi`, where :math:`\\tan(\\theta/2)` is unbounded (raising is
        preferred to silently returning ``inf``).  Note that ``"lwp"`` and
        ``"quaternion"``/``"angle_axis"`` are finite at :math:`\\theta = \\pi`, but
        ``"lwp"`` vanishes there and the axis of the other two flips discontinuously.
    """
    if check:
        one_of("kind", kind, ORIENTATION_ERRORS)
        Md = _as_rotation_array("R_d", R_d)
        M = _as_rotation_array("R", R)
    else:
        Md, M = _rotation_array(R_d), _rotation_array(R)

    if kind == "lwp":
        # n × n_d, s × s_d, a × a_d: the rows of the column-wise cross product
        # (np.cross acts elementwise, so it also works on AutoDiffXd object arrays).
        c = np.cross(M.T, Md.T)
        return np.asarray(0.5 * (c[0] + c[1] + c[2]))

    w, v = _error_quaternion(Md @ M.T)
    return _error_from_quaternion(w, v, kind)


def _error_from_quaternion(w, v, kind: str):
    """The ``quaternion``, ``rodrigues`` or ``angle_axis`` error vector from the unit
    quaternion ``(w >= 0, v)`` of ``R_e = R_d Rᵀ``."""
    if kind == "quaternion":
        return v
    if kind == "rodrigues":
        if _value(w) < _RODRIGUES_MIN_QW:
            raise ParameterError(
                "kind", "'rodrigues' error u tan(θ/2) is unbounded at θ = π "
                f"(q_w = {_value(w):.3g}); use another kind for errors near π"
            )
        return v / w
    return _angle_axis(w, v)  # "angle_axis"


def position_error(p_d, p) -> np.ndarray:
    """Translational error ``p_d - p`` (3-vector, world frame).

    Parameters
    ----------
    p_d, p : array_like, shape (3,)
        Desired and current positions; float or AutoDiffXd entries.
    """
    a, b = np.asarray(p_d).reshape(-1), np.asarray(p).reshape(-1)
    for name, x in (("p_d", a), ("p", b)):
        if x.size != 3:
            raise ParameterError(name, f"expected 3 values, got {x.size}")
    return a - b


def task_error(X_WD, X_WE, rows="full", orientation: str = "quaternion", *,
               check: bool = True) -> np.ndarray:
    """Task-space error of pose ``X_WE`` relative to the desired pose ``X_WD``.

    .. math::

        e = \\begin{bmatrix} e_o(R_{WD}, R_{WE}) \\\\ p_{WD} - p_{WE}
            \\end{bmatrix}_{\\text{rows}},  \\tag{10}

    in the same ``[angular; translational]`` order as :func:`jacobian`, with
    :math:`e_o` the :func:`orientation_error` of kind ``orientation``.

    Parameters
    ----------
    X_WD, X_WE : RigidTransform_[T]
        Desired and current poses (float or AutoDiffXd, mixed freely).
    rows : str or sequence of int
        Row selection, see :func:`task_rows`.
    orientation : str
        One of :data:`ORIENTATION_ERRORS`; only evaluated if an angular row is
        selected.
    check : bool
        ``False`` skips checking ``rows`` (then a sequence of valid indices), ``orientation``
        and the rotations, as in :func:`jacobian` and :func:`orientation_error`.

    Returns
    -------
    ndarray, shape (len(rows),)
    """
    idx = _row_list(rows, check)
    if check:
        one_of("orientation", orientation, ORIENTATION_ERRORS)
    e_p = position_error(X_WD.translation(), X_WE.translation())
    if any(i < 3 for i in idx):
        e_o = orientation_error(X_WD.rotation(), X_WE.rotation(), orientation, check=check)
    else:
        e_o = np.zeros(3, dtype=e_p.dtype)
    e = np.concatenate([np.asarray(e_o), e_p])  # float + object -> object
    return e[idx]


def check_frame(plant, name, parameter: str = "frame") -> None:
    """Raise :class:`ParameterError` naming ``parameter`` unless ``plant`` has a frame
    ``name``; the message lists the frames (without Drake's generated joint frames)."""
    if isinstance(name, str) and plant.HasFrameNamed(name):
        return
    frames = sorted({plant.get_frame(i).name()
                     for k in range(plant.num_model_instances())
                     for i in plant.GetFrameIndices(ModelInstanceIndex(k))} - {""})
    frames = [f for f in frames if not f.endswith(("_parent", "_child"))]
    raise ParameterError(parameter, f"unknown frame {name!r} in the controller model; "
                                    f"frames: {frames}")


#: Size of the ``desired_pose`` input: position (3) + column-major rotation matrix (9).
POSE_VECTOR_SIZE = 12


def pose_vector(X_WD) -> np.ndarray:
    """The 12-vector ``[p_WD; vec(R_WD)]`` (column-major) of a ``RigidTransform``."""
    R = np.asarray(X_WD.rotation().matrix(), float)
    return np.concatenate([np.asarray(X_WD.translation(), float), R.reshape(-1, order="F")])


def pose_from_vector(x):
    """``(p_WD, R_WD)`` as arrays from a 12-vector of :func:`pose_vector`."""
    x = np.asarray(x)
    return x[:3], x[3:12].reshape(3, 3, order="F")


def float_pose_errors(R_d: np.ndarray, p_d, H: np.ndarray, orientation: str) -> np.ndarray:
    """The full task errors ``[e_o(R_d, R_i); p_d − p_i]`` (k×6) of k float poses given as
    their 4×4 matrices ``H`` (k×4×4, each ``RigidTransform.GetAsMatrix4()``: ``R_i =
    H[i, :3, :3]``, ``p_i = H[i, :3, 3]``) for one desired rotation ``R_d`` (3×3 float
    array) and position ``p_d`` (3 floats); ``orientation`` one of ``"angle_axis"``,
    ``"quaternion"``, ``"rodrigues"`` (not ``"lwp"``; unchecked).

    Row ``i`` is what :func:`desired_pose_error` (full rows) gives for pose ``i``, to the
    last bit (tested): the products ``R_d R_iᵀ`` in one stacked ``matmul`` (one BLAS
    product per pose, as there), then the arithmetic of its float path
    (:func:`_float_quaternion`, :func:`_angle_axis`) on plain Python floats, for less of
    the interpreter's time per pose, which a bank of strategies pays once per strategy and
    sample."""
    products = (R_d @ H[:, :3, :3].transpose(0, 2, 1)).tolist()
    rows = [_quaternion_error(m, orientation) for m in products]
    out = np.empty((len(rows), 6))
    out[:, :3] = rows
    np.subtract(p_d, H[:, :3, 3], out=out[:, 3:])
    return out


def float_pose_error(R_d: np.ndarray, p_d, H: np.ndarray, orientation: str) -> np.ndarray:
    """:func:`float_pose_errors` of one pose ``H`` (4×4): the 6-vector."""
    return float_pose_errors(R_d, p_d, H[None], orientation)[0]


def _quaternion_error(m, orientation: str) -> tuple:
    """The orientation error (3 floats) of ``R_e`` given as nested lists ``m`` (3×3),
    :func:`float_quaternion` then :func:`_error_from_quaternion` on Python floats."""
    w, x, y, z = _unit_quaternion(m)
    if orientation == "quaternion":
        return x, y, z
    if orientation == "rodrigues":
        if w < _RODRIGUES_MIN_QW:
            raise ParameterError(
                "kind", "'rodrigues' error u tan(θ/2) is unbounded at θ = π "
                f"(q_w = {w:.3g}); use another kind for errors near π")
        return x / w, y / w, z / w
    s2 = x * x + y * y + z * z  # angle_axis, eqs. (8)-(9) of _angle_axis
    if s2 < _SMALL_SIN_HALF_ANGLE**2:
        t = s2 / (w * w)
        f = (2.0 / w) * (1.0 - t / 3.0 + t * t / 5.0 - t * t * t / 7.0)
    else:
        s = math.sqrt(s2)
        f = 2.0 * math.atan2(s, w) / s
    return f * x, f * y, f * z


def desired_pose_error(pose_d, X_WE, rows, orientation: str,
                       orientation_scale: float = 1.0) -> np.ndarray:
    """The task error of pose ``X_WE`` for a desired pose given as the 12-vector of
    :func:`pose_vector` (a block's ``desired_pose`` input): the rows ``rows`` (a list of
    valid indices) of ``[s e_o(R_d, R); p_d − p]`` with ``s = orientation_scale`` (see
    :func:`orientation_error_scale`), the per-sample form of :func:`task_error`
    (no checks; the orientation error is evaluated only when an angular row is selected).
    Float or AutoDiffXd."""
    pose_d = np.asarray(pose_d)
    if (orientation != "lwp" and isinstance(X_WE, RigidTransform_[float])
            and pose_d.dtype != object and any(r < 3 for r in rows)):
        # Float hot path (every controller sample): the same formulas without the
        # bindings' round trips; tested against the general path below.
        H = X_WE.GetAsMatrix4()
        p = H[:3, 3]
        w, v = float_quaternion(pose_d[3:12].reshape(3, 3, order="F") @ H[:3, :3].T)
        out = np.empty(6)
        out[:3] = _error_from_quaternion(w, v, orientation)
        if orientation_scale != 1.0:
            out[:3] *= orientation_scale
        out[3:] = pose_d[:3] - p
        return out[rows]
    e_p = pose_d[:3] - X_WE.translation()
    if any(r < 3 for r in rows):
        _, R_d = pose_from_vector(pose_d)
        e_o = orientation_error(R_d, X_WE.rotation(), orientation, check=False)
        if orientation_scale != 1.0:
            e_o = orientation_scale * np.asarray(e_o)
        return np.concatenate([np.asarray(e_o), e_p])[rows]
    return e_p[[r - 3 for r in rows]]


def float_pose_error(rows, orientation: str, orientation_scale: float = 1.0):
    """The float form of :func:`desired_pose_error` for one block, its choices resolved
    once: returns ``error(pose_d, X_WE) -> (e, p_WE)``, the task error (the same numbers
    as ``desired_pose_error(pose_d, X_WE, rows, orientation, orientation_scale)``, tested)
    and the position ``p_WE`` (3) of ``X_WE`` (a ``RigidTransform``), for a
    ``desired_pose`` 12-vector of floats.  ``rows`` and ``orientation`` are checked here;
    the returned function checks nothing (it runs every controller sample)."""
    rows = list(task_rows(rows))
    one_of("orientation", orientation, ORIENTATION_ERRORS)
    scale = float(orientation_scale)
    if all(r >= 3 for r in rows):  # position rows only: no rotation is read
        if rows == [3, 4, 5]:
            def error(pose_d, X_WE):
                p = X_WE.translation()
                return pose_d[:3] - p, p
        else:
            index = [r - 3 for r in rows]

            def error(pose_d, X_WE):
                p = X_WE.translation()
                return (pose_d[:3] - p)[index], p
        return error
    if orientation == "lwp":
        def error(pose_d, X_WE):
            return (desired_pose_error(pose_d, X_WE, rows, orientation, scale),
                    X_WE.translation())
        return error
    every_row = rows == [0, 1, 2, 3, 4, 5]

    def error(pose_d, X_WE):
        H = X_WE.GetAsMatrix4()
        p = H[:3, 3]
        # R_e = R_d Rᵀ by np.dot: the BLAS product of ``@``, without its per-call overhead
        w, v = float_quaternion(np.dot(pose_d[3:12].reshape(3, 3, order="F"), H[:3, :3].T))
        out = np.empty(6)
        out[:3] = _error_from_quaternion(w, v, orientation)
        if scale != 1.0:
            out[:3] *= scale
        out[3:] = pose_d[:3] - p
        return (out if every_row else out[rows]), p
    return error
