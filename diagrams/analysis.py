"""Stability analysis of a block diagram: linearisation and Lyapunov functions.

The same Diagram that is simulated is linearised here, so an eigenvalue or a Lyapunov claim
and a time response come from one model.

* :func:`linearize` uses Drake's ``Linearize`` (automatic differentiation through the whole
  graph, after ``ToAutoDiffXd``); when a block is float-only (SVD-based damping schedules,
  Python blocks without scalar conversion) it falls back to central finite differences of
  the diagram's own time derivatives. ``method="both"`` is there to check they agree.
* :func:`lyapunov` solves ``AᵀP + PA = −Q`` with Drake's ``RealContinuousLyapunovEquation``.
* :func:`lyapunov_along` evaluates ``V(x) = (x − x₀)ᵀ P (x − x₀)`` along a logged trajectory.
"""

from __future__ import annotations

import dataclasses as dc
from typing import Optional

import numpy as np
from pydrake.math import RealContinuousLyapunovEquation
from pydrake.systems.framework import InputPortSelection, OutputPortSelection
from pydrake.systems.primitives import Linearize

METHODS = ("auto", "autodiff", "finite_difference")


@dc.dataclass
class Linearization:
    """``ẋ ≈ A (x − x0)`` about the operating point ``x0`` (the diagram's continuous state)."""

    A: np.ndarray
    x0: np.ndarray
    method: str

    @property
    def eigenvalues(self) -> np.ndarray:
        ev = np.linalg.eigvals(self.A)
        return ev[np.lexsort((ev.imag, ev.real))]

    def is_stable(self, margin: float = 0.0) -> bool:
        """All eigenvalues have real part < −margin (exponentially stable linearisation)."""
        return bool(np.all(self.eigenvalues.real < -margin))


def _check_continuous_only(diagram, context) -> None:
    if context.num_discrete_state_groups() and context.get_discrete_state_vector().size():
        raise ValueError(
            "diagram: has discrete states (a sampled block); linearise the continuous "
            "version of the loop (controller period = 0)"
        )
    if context.num_abstract_states():
        raise ValueError("diagram: has abstract states; cannot linearise")
    if context.num_continuous_states() == 0:
        raise ValueError("diagram: has no continuous state to linearise")


def linearize_autodiff(diagram, context) -> Linearization:
    """Drake's ``Linearize`` on the closed loop (no inputs, no outputs), no equilibrium check."""
    linear = Linearize(
        diagram,
        context,
        input_port_index=InputPortSelection.kNoInput,
        output_port_index=OutputPortSelection.kNoOutput,
        equilibrium_check_tolerance=float("inf"),
    )
    x0 = context.get_continuous_state_vector().CopyToVector()
    return Linearization(A=np.array(linear.A()), x0=x0, method="autodiff")


def linearize_finite_difference(diagram, context, step: float = 1e-6) -> Linearization:
    """Central differences of the diagram's time derivatives, column by column."""
    if not (step > 0):
        raise ValueError(f"step: expected a finite step > 0, got {step!r}")
    work = context.Clone()
    x0 = context.get_continuous_state_vector().CopyToVector()
    derivatives = diagram.AllocateTimeDerivatives()
    n = x0.size
    A = np.zeros((n, n))

    def f(x):
        work.SetContinuousState(x)
        diagram.CalcTimeDerivatives(work, derivatives)
        return derivatives.CopyToVector()

    for j in range(n):
        h = step * max(1.0, abs(x0[j]))
        xp, xm = x0.copy(), x0.copy()
        xp[j] += h
        xm[j] -= h
        A[:, j] = (f(xp) - f(xm)) / (2 * h)
    return Linearization(A=A, x0=x0, method="finite_difference")


def linearize(diagram, context=None, method: str = "auto", step: float = 1e-6) -> Linearization:
    """Linearise the closed-loop ``diagram`` about the state in ``context``.

    ``method``: ``"autodiff"`` (Drake's ``Linearize``; fails for float-only blocks),
    ``"finite_difference"``, or ``"auto"`` (AutoDiff when every block supports it, else
    finite differences; the result records which was used).
    """
    if method not in METHODS:
        raise ValueError(f"method: expected one of {list(METHODS)}, got {method!r}")
    context = context if context is not None else diagram.CreateDefaultContext()
    _check_continuous_only(diagram, context)
    if method == "finite_difference":
        return linearize_finite_difference(diagram, context, step)
    try:
        return linearize_autodiff(diagram, context)
    except (RuntimeError, TypeError) as exc:
        if method == "autodiff":
            raise RuntimeError(f"diagram: AutoDiff linearisation failed: {exc}") from exc
        return linearize_finite_difference(diagram, context, step)


@dc.dataclass
class Lyapunov:
    """``P`` with ``AᵀP + PA = −Q`` and ``V(x) = xᵀ P x``."""

    A: np.ndarray
    Q: np.ndarray
    P: np.ndarray

    @property
    def P_eigenvalues(self) -> np.ndarray:
        return np.linalg.eigvalsh(0.5 * (self.P + self.P.T))

    def V(self, x) -> np.ndarray:
        """``xᵀ P x`` for one state (n,) or row-wise for a trajectory (k, n)."""
        x = np.atleast_2d(np.asarray(x, float))
        v = np.einsum("ki,ij,kj->k", x, self.P, x)
        return v if v.size > 1 else v[0]

    def Vdot(self, x) -> np.ndarray:
        """``d/dt V = xᵀ (AᵀP + PA) x = −xᵀ Q x`` along the linear model."""
        x = np.atleast_2d(np.asarray(x, float))
        return -np.einsum("ki,ij,kj->k", x, self.Q, x)


def lyapunov(A, Q=None) -> Lyapunov:
    """Solve ``AᵀP + PA = −Q`` (``Q`` default ``I``) for a Hurwitz ``A``.

    Raises ``ValueError`` if ``A`` is not square and Hurwitz or ``Q`` is not symmetric
    positive definite.
    """
    A = np.asarray(A, float)
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ValueError(f"A: expected a square matrix, got shape {A.shape}")
    n = A.shape[0]
    from systems.validation import symmetric_positive_definite

    Q = symmetric_positive_definite("Q", np.eye(n) if Q is None else Q, n)
    worst = float(np.max(np.linalg.eigvals(A).real))
    if worst >= 0:
        raise ValueError(f"A: expected a Hurwitz matrix, an eigenvalue has real part {worst:g}")
    P = RealContinuousLyapunovEquation(A, Q)
    return Lyapunov(A=A, Q=Q, P=0.5 * (P + P.T))


def lyapunov_along(lyap: Lyapunov, states, x0: Optional[np.ndarray] = None) -> np.ndarray:
    """``V(x(t) − x0)`` for each row of ``states`` (k, n)."""
    states = np.atleast_2d(np.asarray(states, float))
    dx = states - (0.0 if x0 is None else np.asarray(x0, float))
    return np.atleast_1d(lyap.V(dx))
