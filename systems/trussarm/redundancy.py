"""Hyper-redundancy resolution of Trussarm's equivalent discrete model (Lee 2000, ch. 3–4, 6).

Source: Lee, "Kinematic control experiments with Trussarm", PhD thesis, Toronto 2000,
sections 3.1.2 (configuration optimisation, after Zanganeh, Lee & Hughes 1997), 3.3
(joint-limit avoidance by an exterior penalty), 4.1 (resolved-motion-rate control) and
chapter 6 (fine positioning); restated in the project's Trussarm notes, sections
"Redundancy resolution by configuration optimisation", "Joint (actuator) limits by
exterior penalty", "Velocity level" and "Two-layer control".  Thesis equation numbers are
given where the scanned text is readable; local ones are ``(R1)``, ``(R2)``, ….

Notation: ``n`` modules, ``p = 3n`` joint variables ``q`` (order and rotation convention
of :mod:`systems.trussarm.chain`), ``m = task.size`` kinematic constraints ``w(q) = v``
(:class:`systems.trussarm.chain.Task`: tool position, optionally 1–2 tool-axis rows),
``J = ∂w/∂q`` (m×p).  A goal may be given as the full ``v`` (m values) or, for a task
with orientation rows, as the 3-vector ``x_d`` (then ``v = [x_d; 0]``).

Cost (a guess)
--------------
The thesis's cost function (3.7) is lost in the scan.  :class:`QuadraticCost` proposes
``Z = ½ (q − q_h)ᵀ W (q − q_h)`` (R1), ``W = diag(weights)``, ``q_h`` the home
configuration of every module (θ = φ = 0, l = l₀).  The default weights normalise each
variable by its working half-range (guess): ``1/(50°)²`` for θ and φ, ``1/(0.07 m)²`` for l
(the module length spans about 0.396–0.536 m).  Both are configurable.  Any object with
``value(q)``, ``gradient(q)``, ``hessian(q)``, ``home`` and ``size`` can stand in for it.

Configuration optimisation (section 3.1.2)
------------------------------------------
Minimise ``Z(q)`` subject to ``w(q) = v``.  The Lagrangian ``L = Z + λᵀ(w − v)`` gives
the normality conditions (3.14)-(3.15),

.. math::  F(q, λ) = \\begin{bmatrix} ∇Z + Jᵀλ \\\\ w(q) − v \\end{bmatrix} = 0,   (R2)

``p + m`` equations, solved (as in the thesis) by Broyden's method
(:func:`_broyden`, written here after Press et al., *Numerical Recipes*, 1992, §9.7: the
"good" Broyden update, initial Jacobian the analytic Jacobian
``[[∇²Z + Σᵢ λᵢ ∇²wᵢ, Jᵀ], [J, 0]]`` of (R2), a backtracking line search on ``½‖F‖²``, and
re-initialisation of the Jacobian when the line search fails or progress stalls; λ starts
at the least-squares solution of ``Jᵀλ = −∇Z(q0)``).

Decision: a root of (R2) is accepted only if it is a constrained *minimum* (the Hessian of
the Lagrangian positive definite on the null space of ``J``).  Newton-like iterations from
far away land on saddles of Z on the constraint manifold as readily as on minima (with a
zero tool offset, about one random goal in six did), and a straight arm compressed along
its axis is a saddle (it buckles) that a symmetric start never leaves.  So
:func:`_lagrange_solve` tries, in order: Broyden straight to the goal; from a saddle, a
step along its most negative curvature (projected back onto ``w = v``) and Broyden again;
continuation in the goal from ``w(q0)`` to ``v`` in adaptive fractions (each fraction by
Broyden from the last solution, the way a rate controller follows the optimum); and the
same from ``q0`` offset along the saddle's descent direction.  The solution is still a
*local* optimum: it depends on ``q0`` (default: home).

``method="scipy"`` solves the same problem as an equality-constrained minimisation with
:func:`scipy.optimize.minimize` (SLSQP by default, or trust-constr) as an independent
baseline; its multipliers are the least-squares solution of ``Jᵀλ = −∇Z``, and its status
is ``"ok"`` when ``‖w − v‖ < 1e-8`` and ``max |∇Z + Jᵀλ| <= 1e-6`` (scipy's own flag is not
used: SLSQP sometimes reports success on a stalled cost far from a stationary point, or
its iteration limit at the optimum).

Reach.  In the equivalent model ``lᵢ`` has no bound, so every goal has a stationary point;
physically a module's translation ``‖rᵢ‖ = lᵢ cos(tilt/2)`` is at most ``l_max``, the
untilted module with every actuator at its shortest (:func:`max_module_length`; checked
numerically over 2·10⁵ random actuator settings within the stroke), so no goal farther than
``n l_max + ‖t‖`` from the base can be reached (a decision of this module; the notes do not
define reach).  Such goals return status ``"unreachable"`` without iterating.

Actuator limits by exterior penalty (section 3.3)
-------------------------------------------------
Every actuator extension ``k_j`` (3n of them, :func:`systems.trussarm.geometry.actuator_extensions`
per module) must satisfy ``|k_j| ≤ s`` (``s`` = ``geometry.stroke`` = 0.0762 m, (3.78)).
Pseudo-objective (3.79)-(3.80):

.. math::  Φ(q, r_p) = Z(q) + r_p \\sum_j \\max(0, |k_j| − s')^2,\\qquad s' = s − δ,   (R3)

with gradient ``∇Z + 2 r_p Σ_j max(0, |k_j| − s') sgn(k_j) ∇k_j``, ``∇k_j`` from
:func:`geometry.actuator_jacobian` (block diagonal per module, the chain rule of (3.82)).
Sequential unconstrained minimisation (SUMT, Vanderplaats 1984): minimise Φ subject to
``w = v`` (Broyden on the normality conditions of Φ, as (R2) with Z → Φ), starting from
the plain optimum; while some actuator exceeds ``s``, ``r_p ← γ r_p`` (γ = 3) and repeat
from the last solution.

Decisions and guesses:

* the first ``r_p`` (default 1, in cost units per m²) is a guess ("a small value"); with the
  default cost the penalty starts to matter near ``r_p ~ 1e2`` and a typical goal ends near
  ``r_p ~ 1e6–1e7`` after 12–16 stages;
* the margin ``δ`` (default 1e-6 m) is this module's addition: an exterior penalty only
  approaches its bound from outside (the violation falls like ``1/r_p``), so the penalty
  acts on ``s − δ`` and the true limit ``s`` is met (to the 1e-9 m tolerance) once the
  violation of ``s − δ`` is below δ, at ``r_p`` of the order of 1e7 instead of the ~1e10
  that 1e-9 m itself would need; ``δ = 0`` is the plain method;
* when a stage does not converge from the last solution, ``r_p`` backs off to the
  geometric mean with the last successful value (at most 8 times in a row);
* a stage that ends on a saddle of Φ (near a bifurcation of the penalised optimum, e.g.
  where the bending plane turns as the limits tighten) is kept as the next start;
* status ``"limits"`` when the violation has stopped falling (not halved while ``r_p``
  grew by γ³, with a penalty force ``2 r_p e`` already 1e3 times the cost gradient: for a
  feasible goal it falls like ``1/r_p``, for an infeasible one it tends to a constant);
* the Hessian of the penalty (for Broyden's initial Jacobian) uses ``∇²k_j`` from central
  differences of the analytic ``actuator_jacobian``;
* the thesis (3n equations, "stop when w(q) = 0") seems to have penalised the kinematic
  constraints too; here they stay equality constraints with multipliers.

Velocity level (section 4.1)
----------------------------
With ``W = Jᵀ`` (p×m) and ``z = ∇Z`` (p), partitioned by rows into ``W₁, z₁`` (the ``m``
joint variables listed in ``partition[0]``) and ``W₂, z₂`` (the other ``p − m``),
eliminating ``λ = −W₁⁻¹z₁`` from (3.14) gives the optimality condition (4.7)-(4.8)

.. math::  N(q) = z₂ − W₂ W₁^{-1} z₁ = 0 \\quad (p − m \\text{ equations}),     (R4)

which needs ``W₁`` invertible.  Differentiating ``[w − v; N] = 0`` in time:
``W_e q̇ = [v̇; 0]`` (4.9)-(4.11) with

.. math::  W_e = \\begin{bmatrix} J \\\\ ∂N/∂q \\end{bmatrix},\\qquad
           ∂N/∂q = M₂ − W₂W₁^{-1}M₁,\\quad M = ∇²Z − \\sum_i y_i ∇²w_i,\\ y = W₁^{-1}z₁  (R5)

(``M`` is the Hessian of the Lagrangian at ``λ = −y``; ``∇²wᵢ`` from
:func:`systems.trussarm.chain.constraint_hessian`, analytic).  The partition: by default the
``m`` joint variables whose columns of ``J`` a column-pivoted QR factorisation
(:func:`scipy.linalg.qr`, ``pivoting=True``) picks first at the cost's home configuration
(:func:`default_partition`; a block computes it once, at construction) so that ``W₁`` is as well
conditioned as a greedy choice can make it there; for a position task with the pen tool
that is module 1's ``(θ₁, φ₁, l₁)``.  The optimal manifold ``N = 0`` does not depend on
the partition (wherever ``W₁`` is invertible, ``N = 0`` ⇔ ``z ∈ range W``), only ``W_e``'s
rows do.

:func:`resolve_rates` returns ``q̇ = W_e⁻¹[v̇; 0]`` and :func:`fine_correction` the
fine-positioning step of chapter 6, ``δq = W_e⁻¹[δv; 0]`` (both by a linear solve).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.optimize

from systems.trussarm import chain, geometry as geo
from systems.trussarm.chain import Task
from systems.common.validation import ParameterError, one_of, positive, whole_number

__all__ = [
    "DEFAULT_ANGLE_RANGE",
    "DEFAULT_LENGTH_RANGE",
    "METHODS",
    "QuadraticCost",
    "Solution",
    "max_module_length",
    "reach",
    "normality_residual",
    "solve_configuration",
    "penalty",
    "solve_within_limits",
    "default_partition",
    "optimality_residual",
    "extended_jacobian",
    "resolve_rates",
    "fine_correction",
]

DEFAULT_ANGLE_RANGE = math.radians(50.0)
"""Half-range of θ and φ that normalises the default cost weights (rad, a guess)."""
DEFAULT_LENGTH_RANGE = 0.07
"""Half-range of l that normalises the default cost weights (m, a guess)."""

METHODS = ("broyden", "scipy")
SCIPY_METHODS = ("SLSQP", "trust-constr")

_LIMIT_TOL = 1e-9       # m: an actuator is within its stroke if |k| <= s + this
_CONSTRAINT_TOL = 1e-8  # ‖w − v‖ below which the kinematic constraints hold
_SCIPY_STATIONARITY = 1e-6  # max |∇Z + Jᵀλ| (least-squares λ) of an accepted scipy result


# --------------------------------------------------------------------------- cost

class _HomeAttribute:
    """``cost.home`` is the home configuration; ``QuadraticCost.home(modules, geometry)``
    (on the class) builds the default cost (the blocks use that spelling)."""

    def __get__(self, obj, cls):
        if obj is None:
            return cls.at_home
        return obj._home.copy()


class QuadraticCost:
    """``Z = ½ (q − q_h)ᵀ diag(weights) (q − q_h)`` (R1): a guess for the thesis's lost (3.7).

    ``weights`` (p values, > 0) and ``home`` (``q_h``, p values) are configurable; by
    default ``home`` is :func:`geometry.home_configuration` for every module and the
    weights are ``1/DEFAULT_ANGLE_RANGE²`` for θ, φ and ``1/DEFAULT_LENGTH_RANGE²`` for l
    (each variable normalised by its working half-range; a guess).  ``modules`` (default
    4, or inferred from ``weights``/``home``) sets ``p = 3·modules``.

    ``QuadraticCost.home(modules, geometry)`` (called on the class, same as
    :meth:`at_home`) is the default cost for ``modules`` modules of ``geometry``;
    ``cost.home`` on an instance is the array ``q_h``.
    """

    home = _HomeAttribute()

    def __init__(self, weights=None, home=None, modules: int | None = None,
                 geometry: geo.ModuleGeometry = geo.TRUSSARM_II):
        if modules is None:
            modules = chain.N_MODULES
            for name, a in (("weights", weights), ("home", home)):
                if a is not None:
                    size = np.size(a)
                    if size == 0 or size % 3:
                        raise ParameterError(name, f"expected 3n values (θ, φ, l per "
                                                   f"module), got {size}")
                    modules = size // 3
                    break
        p = 3 * whole_number("modules", modules)
        if home is None:
            h = np.tile(geo.home_configuration(geometry), p // 3)
        else:
            h = _vector("home", home, p)
        if weights is None:
            w = np.tile([DEFAULT_ANGLE_RANGE ** -2, DEFAULT_ANGLE_RANGE ** -2,
                         DEFAULT_LENGTH_RANGE ** -2], p // 3)
        else:
            w = _vector("weights", weights, p)
            if np.any(w <= 0.0):
                raise ParameterError("weights", f"expected weights > 0, got {w.tolist()}")
        self._home = h
        self._weights = w

    @classmethod
    def at_home(cls, modules: int = chain.N_MODULES,
                geometry: geo.ModuleGeometry = geo.TRUSSARM_II) -> "QuadraticCost":
        """The default cost for ``modules`` modules of ``geometry``."""
        return cls(modules=modules, geometry=geometry)

    @property
    def weights(self) -> np.ndarray:
        return self._weights.copy()

    @property
    def size(self) -> int:
        """``p``, the number of joint variables."""
        return self._home.size

    def value(self, q) -> float:
        e = np.asarray(q, float) - self._home
        return 0.5 * float(e @ (self._weights * e))

    def gradient(self, q) -> np.ndarray:
        return self._weights * (np.asarray(q, float) - self._home)

    def hessian(self, q) -> np.ndarray:
        return np.diag(self._weights)

    def __repr__(self):
        return (f"QuadraticCost(weights={self._weights.tolist()}, "
                f"home={self._home.tolist()})")


# --------------------------------------------------------------------------- helpers

def _vector(name, value, size):
    try:
        x = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ParameterError(name, f"expected a vector of numbers, got {value!r}") from exc
    if x.size != size:
        raise ParameterError(name, f"expected {size} values, got {x.size}")
    if not np.all(np.isfinite(x)):
        raise ParameterError(name, f"expected finite values, got {x.tolist()}")
    return x


def _check_problem(task, cost):
    if not isinstance(task, Task):
        raise ParameterError("task", f"expected a systems.trussarm.chain.Task, got "
                                     f"{type(task).__name__}")
    for attr in ("value", "gradient", "hessian", "home", "size"):
        if not hasattr(cost, attr):
            raise ParameterError("cost", f"expected a cost with value/gradient/hessian/home/"
                                         f"size (e.g. QuadraticCost), got {cost!r}")
    if cost.size != task.p:
        raise ParameterError("cost", f"the cost has {cost.size} variables, the task's "
                                     f"{task.modules} modules have {task.p}")
    return task, cost


def _goal(name, value, task):
    """``v`` (m values) from the full goal or, with orientation rows, the position alone."""
    try:
        v = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ParameterError(name, f"expected a vector of numbers, got {value!r}") from exc
    if v.size == 3 and task.size > 3:
        v = np.concatenate([v, np.zeros(task.size - 3)])
    if v.size != task.size:
        raise ParameterError(name, f"expected {task.size} values (or 3), got {v.size}")
    if not np.all(np.isfinite(v)):
        raise ParameterError(name, f"expected finite values, got {v.tolist()}")
    return v


def max_module_length(geometry: geo.ModuleGeometry = geo.TRUSSARM_II) -> float:
    """``l_max``: the untilted module with every actuator at its shortest (0.5364 m)."""
    g = geo.check_geometry(geometry)
    q, ok = geo.module_from_actuators([g.min_length] * 3, g)
    if not ok:
        raise ParameterError("geometry", "the module does not assemble with every actuator "
                                         "at its shortest")
    return float(q[2])


def reach(task: Task, geometry: geo.ModuleGeometry = geo.TRUSSARM_II) -> float:
    """``n l_max + ‖t‖``: no tool position farther from the base can be reached."""
    return task.modules * max_module_length(geometry) + float(np.linalg.norm(task.tool))


# --------------------------------------------------------------------------- Broyden

@dataclass
class _RootResult:
    y: np.ndarray
    f: np.ndarray
    converged: bool
    iterations: int
    jacobians: int
    message: str


def _broyden(F, jacobian, y0, tol, max_iterations, stall_ratio=0.9, stall_count=3):
    """Good Broyden with a backtracking line search (Numerical Recipes §9.7, written here).

    ``F(y) -> f`` (NaN/inf entries mark points outside the domain), ``jacobian(y)`` the
    analytic (or otherwise accurate) Jacobian used to initialise and re-initialise the
    approximation ``B``; converged when ``|fᵢ| <= tolᵢ`` for every row.  ``B`` is
    re-initialised when the line search fails with an updated ``B`` or when ``‖f‖`` has
    fallen by less than ``stall_ratio`` for ``stall_count`` consecutive iterations.
    """
    y = np.array(y0, float)
    f = F(y)
    if not np.all(np.isfinite(f)):
        return _RootResult(y, f, False, 0, 0, "the equations are not finite at the start")
    B = jacobian(y)
    jacobians, fresh, slow = 1, True, 0
    for iteration in range(max_iterations + 1):
        if np.all(np.abs(f) <= tol):
            return _RootResult(y, f, True, iteration, jacobians, "converged")
        if iteration == max_iterations:
            break
        try:
            s = np.linalg.solve(B, -f)
        except np.linalg.LinAlgError:
            s = np.full_like(f, np.nan)
        if not np.all(np.isfinite(s)):
            if fresh:
                return _RootResult(y, f, False, iteration, jacobians,
                                   "singular Jacobian of the normality conditions")
            B, fresh, slow = jacobian(y), True, 0
            jacobians += 1
            continue
        # Backtracking on g = ½‖f‖² (Armijo with the model slope −‖f‖², quadratic fits).
        g0 = 0.5 * float(f @ f)
        alpha, accepted = 1.0, False
        while alpha >= 1e-6:
            y_new = y + alpha * s
            f_new = F(y_new)
            g_new = 0.5 * float(f_new @ f_new) if np.all(np.isfinite(f_new)) else math.inf
            if g_new <= (1.0 - 2e-4 * alpha) * g0:
                accepted = True
                break
            if math.isfinite(g_new):
                # minimiser of the quadratic through g(0), slope −2 g0, g(α)
                trial = g0 * alpha ** 2 / (g_new - g0 + 2.0 * g0 * alpha)
            else:
                trial = 0.1 * alpha
            alpha = min(max(trial, 0.1 * alpha), 0.5 * alpha)
        if not accepted:
            if fresh:
                return _RootResult(y, f, False, iteration, jacobians,
                                   "line search failed with a fresh Jacobian (no descent)")
            B, fresh, slow = jacobian(y), True, 0
            jacobians += 1
            continue
        dy, df = y_new - y, f_new - f
        slow = slow + 1 if math.sqrt(g_new) > stall_ratio * math.sqrt(g0) else 0
        y, f = y_new, f_new
        if slow >= stall_count:
            B, fresh, slow = jacobian(y), True, 0
            jacobians += 1
        else:
            B = B + np.outer(df - B @ dy, dy) / float(dy @ dy)
            fresh = False
    return _RootResult(y, f, False, max_iterations, jacobians,
                       f"no convergence in {max_iterations} iterations "
                       f"(max |F| = {np.max(np.abs(f)):.3g})")


# --------------------------------------------------------------------------- solutions

@dataclass
class Solution:
    """Result of :func:`solve_configuration` / :func:`solve_within_limits`.

    ``status``: ``"ok"``; ``"unreachable"`` (beyond the arm's reach, or no convergence);
    ``"not_converged"`` (the plain solver stopped within reach); ``"limits"`` (the goal is
    reached only with some actuator beyond its stroke).  ``q`` and ``lam`` are the last
    iterate when the status is not ``"ok"``.  ``residual`` is ‖w(q) − v‖, ``cost`` is
    ``Z(q)`` (never the penalty), ``iterations`` counts Broyden (or scipy) iterations over
    every stage.  ``limit_excess`` is ``max_j |k_j| − stroke`` (m, < 0 inside the limits;
    NaN when no geometry was given or the module cannot assemble), ``r_p`` the last penalty
    parameter (0 for a plain solve), ``stages`` the number of penalty stages,
    ``jacobians`` the number of (re-)initialisations of Broyden's Jacobian, ``seconds``
    the wall time.
    """

    q: np.ndarray
    lam: np.ndarray
    status: str
    iterations: int
    cost: float
    residual: float
    message: str
    limit_excess: float = math.nan
    r_p: float = 0.0
    stages: int = 0
    jacobians: int = 0
    seconds: float = 0.0


def _extensions(q, geometry):
    """``(k (n, 3), ∂k/∂q (n, 3, 3))`` or ``None`` outside the modules' domain."""
    qm = q.reshape(-1, 3)
    if np.any(np.abs(qm[:, :2]) >= 0.5 * math.pi - 1e-9) or np.any(qm[:, 2] <= 0.0):
        return None
    k = geo.actuator_extensions(qm, geometry)
    if not np.all(np.isfinite(k)):
        return None
    return k, geo.actuator_jacobian(qm, geometry)


def _limit_excess(q, geometry):
    if geometry is None:
        return math.nan
    ext = _extensions(q, geometry)
    if ext is None:
        return math.nan
    return float(np.max(np.abs(ext[0]))) - geometry.stroke


def normality_residual(q, lam, goal, task: Task, cost) -> np.ndarray:
    """``F(q, λ)`` of (R2): ``[∇Z + Jᵀλ; w − v]`` (p + m values)."""
    task, cost = _check_problem(task, cost)
    q = _vector("q", q, task.p)
    lam = _vector("lam", lam, task.size)
    v = _goal("goal", goal, task)
    w, J, _ = chain.task_derivatives(q, task, 1)
    return np.concatenate([cost.gradient(q) + J.T @ lam, w - v])


def _lagrange_system(task, cost, v, extra=None):
    """``F`` and its Jacobian on ``y = [q; λ]`` for the cost plus an optional extra term
    ``extra(q, with_hessian) -> (gradient, hessian or None, value)`` (or ``None`` outside
    its domain)."""
    p = task.p

    def F(y):
        q, lam = y[:p], y[p:]
        w, J, _ = chain.task_derivatives(q, task, 1)
        g = cost.gradient(q) + J.T @ lam
        if extra is not None:
            e = extra(q, False)
            if e is None:
                return np.full(y.size, np.nan)
            g = g + e[0]
        return np.concatenate([g, w - v])

    def jac(y):
        q, lam = y[:p], y[p:]
        w, J, H = chain.task_derivatives(q, task, 2)
        Hq = cost.hessian(q) + np.einsum("i,ijk->jk", lam, H)
        if extra is not None:
            e = extra(q, True)
            if e is not None:
                Hq = Hq + e[1]
        m = J.shape[0]
        return np.block([[Hq, J.T], [J, np.zeros((m, m))]])

    return F, jac


def _reduced_hessian(y, task, cost, extra):
    """``(eigenvalues, directions)`` of the Hessian of the Lagrangian on the null space
    of ``J`` at ``y = [q; λ]`` (directions as columns in q-space), or ``None`` outside
    the domain of ``extra``."""
    p = task.p
    q, lam = y[:p], y[p:]
    _, J, H = chain.task_derivatives(q, task, 2)
    HL = cost.hessian(q) + np.einsum("i,ijk->jk", lam, H)
    if extra is not None:
        e = extra(q, True)
        if e is None:
            return None
        HL = HL + e[1]
    basis = scipy.linalg.null_space(J)
    reduced = basis.T @ HL @ basis
    values, vectors = np.linalg.eigh(0.5 * (reduced + reduced.T))
    return values, basis @ vectors


def _is_minimum(y, task, cost, extra):
    """Second-order sufficiency at a stationary point ``y = [q; λ]``: the Hessian of the
    Lagrangian is positive definite on the null space of ``J`` (a saddle of the
    Lagrangian also solves (R2))."""
    reduced = _reduced_hessian(y, task, cost, extra)
    return reduced is not None and (reduced[0].size == 0 or bool(reduced[0][0] > 0.0))


_ESCAPES = (0.05, 0.2)  # rad/m: start offsets along a saddle's descent direction
_DESCENTS = (0.05, 0.2, 0.5)  # rad/m: steps from a saddle along its descent direction
_MAX_BACKOFFS = 8       # consecutive failed penalty stages (r_p backed off) before giving up
_W1_RCOND = 1e-12       # σ_min/σ_max of W₁ below which it counts as singular


def _lagrange_solve(task, cost, v, y0, tol, max_iterations, extra=None, min_fraction=1e-3,
                    fallbacks=True):
    """Solve the normality conditions for ``v`` from ``y0`` by Broyden, accepting only a
    constrained minimum (strict second-order sufficiency, :func:`_is_minimum`).

    1. Broyden from ``y0`` straight to the goal.  If it ends on a stationary point that
       is not a minimum (Newton-like iterations find saddles of Z on the constraint
       manifold as readily as minima), a step from the saddle along its most negative
       curvature on the manifold (``ε`` in :data:`_DESCENTS`, either sign, pulled back onto
       ``w = v`` by minimum-norm Gauss–Newton steps, kept if the merit fell) and Broyden
       from there.
    2. If that fails: continuation in the goal, which moves from ``w(q0)`` to ``v`` in
       adaptive fractions (doubled after a success, halved after a failure, down to
       ``min_fraction``), each solved by Broyden from the previous solution, following
       the minimum continuously from the start as a rate controller would.
    3. If step 1 found a saddle (e.g. a straight arm, on the axis, compressed below its
       home height: it buckles, and a symmetric start never leaves the symmetric
       subspace), 1–2 are repeated from ``q0 + ε d`` (``ε`` in :data:`_ESCAPES`, ``d`` the
       saddle's most negative curvature direction on the manifold, max-norm 1).

    ``fallbacks=False`` (the penalty stages, which back off ``r_p`` instead) runs step 1
    only.  Returns ``(_RootResult, minimum)``; iterations and Jacobians summed over attempts.
    """
    p = task.p
    totals = [0, 0]

    def attempt(goal, y):
        F, jac = _lagrange_system(task, cost, goal, extra)
        r = _broyden(F, jac, y, tol, max_iterations)
        totals[0] += r.iterations
        totals[1] += r.jacobians
        return r, (r.converged and _is_minimum(r.y, task, cost, extra))

    def merit(q):
        if extra is None:
            return cost.value(q)
        e = extra(q, False)
        return math.inf if e is None else cost.value(q) + e[2]

    def project(q):
        """Back onto ``w(q) = v`` by minimum-norm Gauss–Newton steps (``None``: failed)."""
        for _ in range(30):
            w, J, _ = chain.task_derivatives(q, task, 1)
            if np.linalg.norm(w - v) < 1e-12:
                return q
            q = q - np.linalg.lstsq(J, w - v, rcond=None)[0]
            if not np.all(np.isfinite(q)):
                return None
        return None

    def descend(saddle):
        """Leave a saddle along its most negative curvature on the manifold: a start of
        lower merit on ``w = v``, then Broyden from there."""
        reduced = _reduced_hessian(saddle, task, cost, extra)
        if reduced is None or reduced[0].size == 0:
            return None
        d = reduced[1][:, 0] / np.max(np.abs(reduced[1][:, 0]))
        q_s, lam_s = saddle[:p], saddle[p:]
        level = merit(q_s)
        for eps in _DESCENTS:
            for sign in (1.0, -1.0):
                q_t = project(q_s + sign * eps * d)
                if q_t is None or not merit(q_t) < level:
                    continue
                r, ok = attempt(v, np.concatenate([q_t, lam_s]))
                if ok:
                    return r
        return None

    def from_start(y_start):
        r, ok = attempt(v, y_start)
        if ok:
            return r, True, None, "converged"
        saddle = r.y if r.converged else None
        if saddle is not None:
            r2 = descend(saddle)
            if r2 is not None:
                return r2, True, None, "converged after leaving a saddle"
        if not fallbacks:
            return r, False, saddle, ""
        direct = r
        w0 = chain.constraints(y_start[:p], task)
        y, s, ds, steps = np.array(y_start, float), 0.0, 0.25, 0
        while s < 1.0 and ds >= min_fraction:
            s_try = min(1.0, s + ds)
            r, ok = attempt(w0 + s_try * (v - w0), y)
            if ok:
                y, s, steps = r.y, s_try, steps + 1
                ds = min(2.0 * ds, 1.0)
            else:
                ds *= 0.5
        if s >= 1.0:
            return r, True, None, f"converged by continuation in the goal ({steps} steps)"
        return direct, False, saddle, f"continuation stopped at {s:.3g} of the way"

    r, ok, saddle, note = from_start(np.array(y0, float))
    first, first_note, first_saddle = r, note, saddle
    for eps in _ESCAPES:
        if ok or saddle is None or not fallbacks:
            break
        reduced = _reduced_hessian(saddle, task, cost, extra)
        if reduced is None or reduced[0].size == 0:
            break
        d = reduced[1][:, 0]
        q1 = y0[:p] + eps * d / np.max(np.abs(d))
        if extra is not None and extra(q1, False) is None:
            break
        r, ok, new_saddle, note = from_start(
            np.concatenate([q1, _initial_multipliers(q1, task, cost)]))
        if ok:
            note = f"{note}, after leaving a saddle (start offset {eps:g})"
        saddle = new_saddle if new_saddle is not None else saddle
    if ok:
        r.iterations, r.jacobians, r.message = totals[0], totals[1], note
        return r, True
    first.iterations, first.jacobians = totals[0], totals[1]
    if first_saddle is not None:  # first.converged stays True: a stationary point
        first.message = ("only a stationary point that is not a constrained minimum (a "
                         f"saddle) was found; {first_note}")
    elif first_note:
        first.message += f"; {first_note}"
    return first, False


def _initial_multipliers(q, task, cost):
    J = chain.constraint_jacobian(q, task)
    return np.linalg.lstsq(J.T, -cost.gradient(q), rcond=None)[0]


def _finish(q, lam, status, iterations, message, task, cost, v, geometry, start, **kw):
    w = chain.constraints(q, task)
    return Solution(q=np.array(q), lam=np.array(lam), status=status,
                    iterations=int(iterations), cost=float(cost.value(q)),
                    residual=float(np.linalg.norm(w - v)), message=message,
                    limit_excess=_limit_excess(q, geometry),
                    seconds=time.perf_counter() - start, **kw)


def _out_of_reach(v, task, geometry):
    if geometry is None:
        return None
    r = reach(task, geometry)
    d = float(np.linalg.norm(v[:3]))
    if d > r:
        return f"the goal is {d:.4g} m from the base, beyond the reach {r:.4g} m"
    return None


def solve_configuration(goal, task: Task, cost, q0=None, method: str = "broyden",
                        tol: float = 1e-10, max_iterations: int = 200,
                        geometry: geo.ModuleGeometry | None = geo.TRUSSARM_II,
                        scipy_method: str = "SLSQP") -> Solution:
    """The optimal configuration for ``goal`` (section 3.1.2): solve (R2) for ``(q, λ)``.

    ``goal``: ``v`` (m values, or the 3-vector position for a task with orientation rows);
    ``q0``: the starting configuration (default ``cost.home``); ``method``: ``"broyden"``
    (the thesis's; converged when every ``|Fᵢ| <= tol`` at a constrained minimum, see
    :func:`_lagrange_solve`) or ``"scipy"`` (:func:`scipy.optimize.minimize` with
    ``scipy_method`` ``"SLSQP"`` or ``"trust-constr"`` on ``min Z s.t. w = v``; status
    ``"ok"`` when ``‖w − v‖ < 1e-8`` and ``max |∇Z + Jᵀλ| <= 1e-6``).  ``max_iterations``
    bounds each Broyden run (scipy gets 5× as many, trust-constr 50×).

    ``geometry`` sets the reach (goals beyond :func:`reach` are ``"unreachable"``, without
    iterating; ``None``: no reach test) and ``Solution.limit_excess``; no actuator limit is
    imposed here (:func:`solve_within_limits` does that).  Status ``"not_converged"``: no
    constrained minimum was found from ``q0`` (the optimal branch may end at a fold on the
    way from ``q0``; a start nearer the goal, as a controller warm-starts, usually helps).
    A bad goal never raises; bad arguments raise :class:`ParameterError`.
    """
    start = time.perf_counter()
    task, cost = _check_problem(task, cost)
    v = _goal("goal", goal, task)
    q0 = np.array(cost.home, float) if q0 is None else _vector("q0", q0, task.p)
    one_of("method", method, METHODS)
    tol = positive("tol", tol)
    max_iterations = whole_number("max_iterations", max_iterations)
    if geometry is not None:
        geo.check_geometry(geometry)
    lam0 = _initial_multipliers(q0, task, cost)
    why = _out_of_reach(v, task, geometry)
    if why is not None:
        return _finish(q0, lam0, "unreachable", 0, why, task, cost, v, geometry, start)
    if method == "scipy":
        one_of("scipy_method", scipy_method, SCIPY_METHODS)
        return _solve_scipy(v, task, cost, q0, tol, max_iterations, geometry, scipy_method,
                            start)
    r, minimum = _lagrange_solve(task, cost, v, np.concatenate([q0, lam0]), tol,
                                 max_iterations)
    q, lam = r.y[:task.p], r.y[task.p:]
    status = "ok" if minimum else "not_converged"
    return _finish(q, lam, status, r.iterations, r.message, task, cost, v, geometry, start,
                   jacobians=r.jacobians)


def _solve_scipy(v, task, cost, q0, tol, max_iterations, geometry, scipy_method, start):
    def fun(q):
        return cost.value(q)

    def grad(q):
        return cost.gradient(q)

    def cons(q):
        return chain.constraints(q, task) - v

    def cons_jac(q):
        return chain.constraint_jacobian(q, task)

    try:
        if scipy_method == "SLSQP":
            res = scipy.optimize.minimize(
                fun, q0, jac=grad, method="SLSQP",
                constraints=[{"type": "eq", "fun": cons, "jac": cons_jac}],
                options={"ftol": 1e-16, "maxiter": 5 * max_iterations})
        else:
            def cons_hess(q, mult):
                return np.einsum("i,ijk->jk", mult, chain.constraint_hessian(q, task))

            nlc = scipy.optimize.NonlinearConstraint(cons, 0.0, 0.0, jac=cons_jac,
                                                     hess=cons_hess)
            res = scipy.optimize.minimize(
                fun, q0, jac=grad, hess=cost.hessian, method="trust-constr",
                constraints=[nlc],
                options={"gtol": tol, "xtol": 1e-14, "maxiter": 50 * max_iterations})
    except (ValueError, np.linalg.LinAlgError) as exc:  # scipy gave up on the problem
        return _finish(q0, _initial_multipliers(q0, task, cost), "not_converged", 0,
                       f"scipy failed: {exc}", task, cost, v, geometry, start)
    q = np.asarray(res.x, float)
    lam = _initial_multipliers(q, task, cost)
    residual = float(np.linalg.norm(cons(q)))
    stationarity = float(np.max(np.abs(cost.gradient(q) + cons_jac(q).T @ lam)))
    # scipy's own flag is not trusted: SLSQP can stop "successfully" on a small cost change
    # far from a stationary point, or hit its iteration limit at the optimum
    ok = residual < _CONSTRAINT_TOL and stationarity <= _SCIPY_STATIONARITY
    iterations = int(getattr(res, "nit", 0) or 0)
    return _finish(q, lam, "ok" if ok else "not_converged", iterations,
                   f"scipy {scipy_method}: {res.message} (max |∇Z + Jᵀλ| = "
                   f"{stationarity:.2g})", task, cost, v, geometry, start)


# --------------------------------------------------------------------------- limits

def _penalty_term(geometry, r_p, bound):
    """``extra(q, with_hessian)`` for (R3): gradient, Hessian and value of
    ``r_p Σ max(0, |k_j| − bound)²`` (``None`` outside the modules' domain)."""

    def extra(q, with_hessian):
        ext = _extensions(q, geometry)
        if ext is None:
            return None
        k, Jk = ext                                               # (n, 3), (n, 3, 3)
        e = np.maximum(0.0, np.abs(k) - bound)
        coef = 2.0 * r_p * e * np.sign(k)                         # (n, 3)
        grad = np.einsum("ia,iab->ib", coef, Jk).reshape(-1)
        value = r_p * float(np.sum(e * e))
        if not with_hessian:
            return grad, None, value
        n = k.shape[0]
        qm = q.reshape(n, 3)
        active = (e > 0.0).astype(float)
        blocks = 2.0 * r_p * np.einsum("ia,iab,iac->ibc", active, Jk, Jk)
        if np.any(e > 0.0):
            h = 1e-6
            d2k = np.zeros((n, 3, 3, 3))                          # [i, a, b, c]
            for c in range(3):
                dq = np.zeros(3)
                dq[c] = h
                plus, minus = _extensions(qm.reshape(-1) + np.tile(dq, n), geometry), \
                    _extensions(qm.reshape(-1) - np.tile(dq, n), geometry)
                if plus is None or minus is None:
                    continue
                d2k[..., c] = (plus[1] - minus[1]) / (2.0 * h)
            d2k = 0.5 * (d2k + np.swapaxes(d2k, -1, -2))
            blocks = blocks + np.einsum("ia,iabc->ibc", coef, d2k)
        H = scipy.linalg.block_diag(*blocks)
        return grad, H, value

    return extra


def penalty(q, r_p: float, geometry: geo.ModuleGeometry = geo.TRUSSARM_II,
            margin: float = 0.0) -> float:
    """The penalty ``r_p Σ_j max(0, |k_j| − (s − margin))²`` of (R3) at ``q`` (3n values).

    ``inf`` where a module cannot assemble.
    """
    g = geo.check_geometry(geometry)
    q = np.asarray(q, float).reshape(-1)
    if q.size % 3:
        raise ParameterError("q", f"expected 3n values, got {q.size}")
    ext = _extensions(q, g)
    if ext is None:
        return math.inf
    e = np.maximum(0.0, np.abs(ext[0]) - (g.stroke - margin))
    return float(r_p) * float(np.sum(e * e))


def solve_within_limits(goal, task: Task, cost, q0=None,
                        geometry: geo.ModuleGeometry = geo.TRUSSARM_II, r_p: float = 1.0,
                        gamma: float = 3.0, margin: float = 1e-6, tol: float = 1e-10,
                        max_iterations: int = 200, max_stages: int = 60,
                        r_p_max: float = 1e13) -> Solution:
    """The optimal configuration for ``goal`` with every actuator within its stroke (3.3).

    Exterior-penalty SUMT on (R3): first the plain optimum (:func:`solve_configuration`
    from ``q0``); while some actuator exceeds the stroke, minimise ``Φ(q, r_p)`` subject to
    ``w = v`` (Broyden on its normality conditions, warm-started) and multiply ``r_p`` by
    ``gamma``.  ``r_p`` is the first penalty parameter (cost units per m², a guess),
    ``margin`` the δ of (R3) (m, ≥ 0).

    Status ``"ok"``: every ``|k_j| <= stroke + 1e-9`` m and ``‖w − v‖ < 1e-8``;
    ``"limits"``: the constraints hold but the violation stops falling (it tends to a
    positive value when the goal lies outside the limited workspace), or ``r_p`` exceeds
    ``r_p_max`` or ``max_stages`` stages ran; ``"unreachable"``: beyond :func:`reach`, or
    no stage satisfies the constraints.  A bad goal never raises.
    """
    start = time.perf_counter()
    task, cost = _check_problem(task, cost)
    g = geo.check_geometry(geometry)
    v = _goal("goal", goal, task)
    q0 = np.array(cost.home, float) if q0 is None else _vector("q0", q0, task.p)
    r_p = positive("r_p", r_p)
    gamma = positive("gamma", gamma)
    if gamma <= 1.0:
        raise ParameterError("gamma", f"expected a growth factor > 1, got {gamma!r}")
    margin = positive("margin", margin, allow_zero=True)
    if margin >= g.stroke:
        raise ParameterError("margin", f"expected a margin below the stroke {g.stroke:g} m")
    tol = positive("tol", tol)
    max_iterations = whole_number("max_iterations", max_iterations)
    max_stages = whole_number("max_stages", max_stages)
    r_p_max = positive("r_p_max", r_p_max)

    plain = solve_configuration(v, task, cost, q0, tol=tol, max_iterations=max_iterations,
                                geometry=g)
    iterations, jacobians = plain.iterations, plain.jacobians
    if plain.status == "unreachable":
        plain.seconds = time.perf_counter() - start
        return plain

    def within(q, residual):
        excess = _limit_excess(q, g)
        return residual < _CONSTRAINT_TOL and math.isfinite(excess) and excess <= _LIMIT_TOL

    if plain.status == "ok" and within(plain.q, plain.residual):
        plain.message = "the plain optimum is within the actuator limits"
        plain.seconds = time.perf_counter() - start
        return plain
    plain_y = np.concatenate([plain.q, plain.lam])
    F_plain, _ = _lagrange_system(task, cost, v)
    stationary = bool(np.all(np.abs(F_plain(plain_y)) <= tol))  # a minimum, or a saddle
    if not stationary:
        plain.status = "unreachable"
        plain.message = f"no convergence of the plain optimisation: {plain.message}"
        plain.seconds = time.perf_counter() - start
        return plain
    if _extensions(plain.q, g) is not None:
        y = plain_y
    else:  # the plain optimum's modules cannot assemble: start the stages from q0
        y = np.concatenate([q0, _initial_multipliers(q0, task, cost)])
    bound = g.stroke - margin
    best = None              # last stage that satisfied the constraints
    history = []             # (r_p, max violation of the shifted bound) per converged stage
    stage, message, r_prev, backoffs, saddles = 0, "", 0.0, 0, 0
    r_p_start = r_p
    p = task.p
    while stage < max_stages and r_p <= r_p_max:
        stage += 1
        # gradient rows: roundoff grows with the penalty's curvature (~ r_p)
        row_tol = np.concatenate([np.full(p, max(tol, 1e-14 * r_p)), np.full(task.size, tol)])
        r, minimum = _lagrange_solve(task, cost, v, y, row_tol, max_iterations,
                                     _penalty_term(g, r_p, bound), fallbacks=False)
        iterations += r.iterations
        jacobians += r.jacobians
        # A stage may end on a saddle of Φ near a bifurcation of the penalised optimum
        # (e.g. where the bending plane turns as the limits tighten); it is kept as the
        # next start, and a larger r_p makes its descent direction stronger.
        saddles += 0 if minimum else int(r.converged)
        if not r.converged:
            # too large a jump in r_p for Broyden from the last solution: back off
            backoffs += 1
            message = f"penalty stage {stage} (r_p = {r_p:.3g}): {r.message}"
            if backoffs > _MAX_BACKOFFS or r_p < 1e-2 * r_p_start:
                break
            r_p = math.sqrt(r_prev * r_p) if r_prev > 0.0 else r_p / 10.0
            continue
        backoffs, r_prev = 0, r_p
        y = r.y
        q = y[:p]
        residual = float(np.linalg.norm(chain.constraints(q, task) - v))
        best = (y.copy(), r_p)
        if within(q, residual):
            note = f"; {saddles} stages ended on a saddle of Φ" if saddles else ""
            return _finish(q, y[p:], "ok", iterations,
                           f"within the limits after {stage} penalty stages "
                           f"(r_p = {r_p:.3g}){note}",
                           task, cost, v, g, start, r_p=r_p, stages=stage, jacobians=jacobians)
        excess = float(np.max(np.abs(_extensions(q, g)[0]))) - bound
        history.append((r_p, excess))
        # Feasible: once the penalty dominates, the violation falls like 1/r_p (the force
        # 2 r_p e tends to a multiplier); infeasible: it tends to a positive constant.  So
        # the violation "stopped falling" if it has not halved while r_p grew by γ³, with
        # a force already 1e3 times the cost gradient (not merely a weak penalty).
        earlier = [e for rr, e in history if rr <= r_p / gamma ** 3]
        force = 2.0 * r_p * excess
        strong = force > 1e3 * (1.0 + float(np.max(np.abs(cost.gradient(q)))))
        if strong and earlier and excess > 0.5 * earlier[-1]:
            message = (f"the actuator violation stopped falling ({excess:.3g} m beyond "
                       f"the shifted stroke at r_p = {r_p:.3g})")
            break
        r_p *= gamma
    else:
        message = f"no feasible configuration after {stage} penalty stages (r_p = {r_p:.3g})"
    if best is not None:
        yb, rb = best
        return _finish(yb[:p], yb[p:], "limits", iterations,
                       "reachable only beyond the actuator limits: " + message,
                       task, cost, v, g, start, r_p=rb, stages=stage, jacobians=jacobians)
    if plain.status == "ok":
        return _finish(plain.q, plain.lam, "limits", iterations,
                       "reachable only beyond the actuator limits: " + message,
                       task, cost, v, g, start, r_p=0.0, stages=stage, jacobians=jacobians)
    return _finish(y[:p], y[p:], "unreachable", iterations,
                   "no configuration satisfies the constraints: " + message,
                   task, cost, v, g, start, r_p=r_p, stages=stage, jacobians=jacobians)


# --------------------------------------------------------------------------- velocity level

def default_partition(task: Task, cost) -> tuple:
    """``(rows₁, rows₂)``: the ``m`` joint indices of ``W₁`` and the other ``p − m``.

    Chosen by column-pivoted QR of ``J`` at ``cost.home`` (the columns a greedy
    Gram–Schmidt with the largest remaining norm picks first), sorted: a function of the
    task and the cost alone (the blocks compute it once, at construction, and pass it).
    """
    task, cost = _check_problem(task, cost)
    J = chain.constraint_jacobian(np.asarray(cost.home, float), task)
    _, _, piv = scipy.linalg.qr(J, pivoting=True, mode="economic")
    rows1 = tuple(sorted(int(i) for i in piv[:task.size]))
    rows2 = tuple(i for i in range(task.p) if i not in rows1)
    return rows1, rows2


def _check_partition(partition, task, cost):
    if partition is None:
        return default_partition(task, cost)
    try:
        rows1 = tuple(int(i) for i in partition)
    except (TypeError, ValueError) as exc:
        raise ParameterError("partition", f"expected {task.size} joint indices") from exc
    if len(rows1) != task.size or len(set(rows1)) != len(rows1) or \
            any(not 0 <= i < task.p for i in rows1):
        raise ParameterError("partition", f"expected {task.size} distinct joint indices in "
                                          f"0..{task.p - 1}, got {rows1}")
    rows1 = tuple(sorted(rows1))
    return rows1, tuple(i for i in range(task.p) if i not in rows1)


def _velocity_terms(q, task, cost, partition, hessians):
    task, cost = _check_problem(task, cost)
    q = _vector("q", q, task.p)
    rows1, rows2 = _check_partition(partition, task, cost)
    w, J, H = chain.task_derivatives(q, task, 2 if hessians else 1)
    W = J.T
    z = cost.gradient(q)
    W1, W2 = W[list(rows1)], W[list(rows2)]
    sv = np.linalg.svd(W1, compute_uv=False)
    if not sv[-1] > _W1_RCOND * sv[0]:
        raise ParameterError("q", f"W₁ (rows {rows1} of (∂w/∂q)ᵀ) is singular here "
                                  f"(σ_min/σ_max = {sv[-1] / sv[0]:.2g}); choose another "
                                  "partition")
    y = np.linalg.solve(W1, z[list(rows1)])
    return dict(q=q, task=task, cost=cost, rows1=rows1, rows2=rows2, J=J, H=H, W1=W1,
                W2=W2, z=z, y=y)


def optimality_residual(q, task: Task, cost, partition=None) -> np.ndarray:
    """``N(q) = z₂ − W₂W₁⁻¹z₁`` of (R4) (p − m values; 0 on the optimal manifold)."""
    t = _velocity_terms(q, task, cost, partition, False)
    return t["z"][list(t["rows2"])] - t["W2"] @ t["y"]


def extended_jacobian(q, task: Task, cost, partition=None) -> np.ndarray:
    """``W_e = [∂w/∂q; ∂N/∂q]`` (p×p) of (4.11)/(R5), with analytic second derivatives.

    ``partition``: the ``m`` joint indices of ``W₁`` (default :func:`default_partition`).
    Raises :class:`ParameterError` (``"q"``) where ``W₁`` is singular.
    """
    t = _velocity_terms(q, task, cost, partition, True)
    M = t["cost"].hessian(t["q"]) - np.einsum("i,ijk->jk", t["y"], t["H"])
    M1, M2 = M[list(t["rows1"])], M[list(t["rows2"])]
    dN = M2 - t["W2"] @ np.linalg.solve(t["W1"], M1)
    return np.vstack([t["J"], dN])


def _rate_rhs(name, value, task):
    v = _goal(name, value, task)
    return np.concatenate([v, np.zeros(task.p - task.size)])


def resolve_rates(q, v_dot, task: Task, cost, partition=None) -> np.ndarray:
    """``q̇ = W_e⁻¹[v̇; 0]`` (4.12): the rates that move ``w`` at ``v̇`` on the optimal
    manifold (a linear solve; ``v_dot`` m values, or 3 for a task with orientation rows,
    whose axis rates are then 0)."""
    task, cost = _check_problem(task, cost)
    rhs = _rate_rhs("v_dot", v_dot, task)
    return np.linalg.solve(extended_jacobian(q, task, cost, partition), rhs)


def fine_correction(q, delta_v, task: Task, cost, partition=None) -> np.ndarray:
    """The fine-positioning step of chapter 6: ``δq = W_e⁻¹[δv; 0]`` with ``δv = v − v̂``
    (desired minus measured; m values, or 3 for a task with orientation rows)."""
    task, cost = _check_problem(task, cost)
    rhs = _rate_rhs("delta_v", delta_v, task)
    return np.linalg.solve(extended_jacobian(q, task, cost, partition), rhs)
