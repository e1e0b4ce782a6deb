"""Inverse differential kinematics through singularities (systems/singularity_robust/kernels.py).

Chiaverini, Sciavicco & Siciliano, "Control of robotic systems through singularities";
equation numbers are the paper's, as in :mod:`systems.singularity_robust.kernels`.  Reference values are
computed independently here (``np.linalg.pinv``, ``np.linalg.svd``, normal equations with
``np.linalg.solve``).  Property tests use hypothesis with a fixed seed (``derandomize``)
over random Jacobians of shapes 2×2 … 6×7 (some tall), full-rank, exactly rank-deficient
(``J = A B`` with an inner dimension < min(m, n)) and nearly singular (σ_min down to 1e-8).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.linalg.lapack
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from systems.singularity_robust import kernels as inv
from systems.singularity_robust.kernels import (
    STRATEGIES,
    DampedLeastSquares,
    InverseSolution,
    InverseStrategy,
    ManipulabilityDamping,
    ModifiedPseudoinverse,
    Pseudoinverse,
    PseudoinverseRows,
    RegionDamping,
    SelectiveDamping,
    SmallestSingularValueDamping,
    Transpose,
    make_strategy,
)
from systems.resolved_acceleration.kernels import dls_inverse
from systems.common.validation import ParameterError

EPS = float(np.finfo(float).eps)
PROPERTY = settings(derandomize=True, max_examples=80, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])


# ----------------------------------------------------------------- generators


def _random_orthonormal(rng, k, size):
    Q, _ = np.linalg.qr(rng.standard_normal((size, k)))
    return Q


@st.composite
def jacobians(draw, kinds=("full", "deficient", "near"), tall=False, deficiency=None):
    """A random J and a description: shapes m in 2..6, n in m..7 (or 2..7 with ``tall``).

    ``deficient``: ``A B`` with inner dimension k < min(m, n) (``deficiency`` fixes
    ``min(m, n) - k``); ``near``: prescribed singular values in [0.5, 3] except the
    smallest, 10^-p with p in 3..8.  A random overall scale 10^[-1, 1].
    """
    m = draw(st.integers(2, 6))
    n = draw(st.integers(2 if tall else m, 7))
    kind = draw(st.sampled_from(kinds))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    p = min(m, n)
    if kind == "full":
        J = rng.standard_normal((m, n))
    elif kind == "deficient":
        k = p - deficiency if deficiency else draw(st.integers(1, p - 1))
        J = rng.standard_normal((m, k)) @ rng.standard_normal((k, n))
    else:
        s = np.sort(rng.uniform(0.5, 3.0, p))[::-1]
        s[-1] = 10.0 ** (-draw(st.integers(3, 8)))
        J = _random_orthonormal(rng, p, m) @ np.diag(s) @ _random_orthonormal(rng, p, n).T
    scale = 10.0 ** draw(st.floats(-1.0, 1.0))
    return J * scale, kind


def _vector(seed, size):
    return np.random.default_rng(seed).standard_normal(size)


SEEDS = st.integers(0, 2**32 - 1)


def _kappa(J, rcond):
    s = np.linalg.svd(J, compute_uv=False)
    kept = s[s > rcond * s[0]]
    return float(kept[0] / kept[-1])


# ------------------------------------------------------- (12)/(15) pseudoinverse


@PROPERTY
@given(jacobians(tall=True), st.sampled_from([None, 1e-10]))
def test_pseudoinverse_moore_penrose_conditions_and_pinv(case, rcond):
    J, kind = case
    if kind == "deficient":
        rcond = 1e-10  # exact rank deficiency: a cut well above rounding noise
    rc = inv.default_rcond(J.shape) if rcond is None else rcond
    P = inv.pseudoinverse_matrix(J, rcond)
    m, n = J.shape
    assert P.shape == (n, m)
    kappa = _kappa(J, rc)
    tol = 100 * max(m, n) * EPS * kappa
    nJ, nP = np.linalg.norm(J, 2), np.linalg.norm(P, 2)
    assert np.linalg.norm(J @ P @ J - J, 2) <= tol * nJ
    assert np.linalg.norm(P @ J @ P - P, 2) <= tol * nP
    JP, PJ = J @ P, P @ J
    assert np.linalg.norm(JP - JP.T, 2) <= tol
    assert np.linalg.norm(PJ - PJ.T, 2) <= tol
    assert np.linalg.norm(P - np.linalg.pinv(J, rtol=rc), 2) <= tol * nP
    # the vector form and the strategy give the same q̇
    xdot = _vector(m * 7 + n, m)
    qdot = inv.pseudoinverse(J, xdot, rcond)
    np.testing.assert_allclose(qdot, P @ xdot, rtol=0, atol=tol * nP * np.linalg.norm(xdot))
    sol = Pseudoinverse(rcond=rc).solve(J, xdot, np.zeros(n))
    np.testing.assert_allclose(sol.qdot, qdot, rtol=0, atol=1e-14 * nP * np.linalg.norm(xdot))
    assert sol.damping == 0.0
    assert sol.sigma_min == pytest.approx(np.linalg.svd(J, compute_uv=False)[-1],
                                          rel=1e-6, abs=1e-14 * nJ)


def test_pseudoinverse_drops_directions_below_rcond():
    J = np.diag([2.0, 1.0, 1e-12])
    xdot = np.array([1.0, 1.0, 1.0])
    np.testing.assert_allclose(inv.pseudoinverse(J, xdot, 1e-10), [0.5, 1.0, 0.0])
    np.testing.assert_allclose(inv.pseudoinverse(J, xdot), [0.5, 1.0, 1e12])
    np.testing.assert_array_equal(inv.pseudoinverse(np.zeros((2, 3)), [1.0, 2.0]), np.zeros(3))


# -------------------------------------------------------------- (16)–(17) rows


def _spanning_rows(J, rng, tol=1e-10):
    """Rows of J, in random order, chosen greedily until they span J's row space."""
    rank = np.linalg.matrix_rank(J, rtol=tol)
    rows = []
    for i in rng.permutation(J.shape[0]):
        if np.linalg.matrix_rank(J[rows + [i]], rtol=tol) > len(rows):
            rows.append(int(i))
        if len(rows) == rank:
            break
    return rows


@PROPERTY
@given(jacobians(kinds=("full",)), SEEDS)
def test_pseudoinverse_rows_equals_svd_form_for_full_row_rank(case, seed):
    J, _ = case
    m, n = J.shape
    kappa = _kappa(J, 1e-12)
    ref = np.linalg.pinv(J)
    tol = 100 * EPS * kappa**2 * np.linalg.norm(ref, 2)
    np.testing.assert_allclose(inv.pseudoinverse_rows(J), ref, rtol=0, atol=tol)
    # an explicit selection of all rows (any order) is the general form (17) with J₁ ~ J
    perm = [int(i) for i in np.random.default_rng(seed).permutation(m)]
    np.testing.assert_allclose(inv.pseudoinverse_rows(J, perm), ref, rtol=0,
                               atol=100 * EPS * kappa**4 * np.linalg.norm(ref, 2))
    xdot = _vector(seed, m)
    sol = PseudoinverseRows().solve(J, xdot, np.zeros(n))
    np.testing.assert_allclose(sol.qdot, ref @ xdot, rtol=0, atol=tol * np.linalg.norm(xdot))
    assert sol.damping == 0.0 and math.isnan(sol.sigma_min)
    np.testing.assert_allclose(inv.pseudoinverse_rows_solve(J, xdot), sol.qdot,
                               rtol=0, atol=1e-14 * np.linalg.norm(sol.qdot))


@PROPERTY
@given(jacobians(kinds=("deficient",), tall=True), SEEDS)
def test_pseudoinverse_rows_with_spanning_subset_for_rank_deficient_j(case, seed):
    J, _ = case
    rows = _spanning_rows(J, np.random.default_rng(seed))
    assert len(rows) < min(J.shape)
    ref = np.linalg.pinv(J, rtol=1e-10)
    B = J @ J[rows].T
    kappa_B = np.linalg.cond(B)
    tol = 100 * EPS * kappa_B**2 * np.linalg.norm(ref, 2)
    np.testing.assert_allclose(inv.pseudoinverse_rows(J, rows), ref, rtol=0, atol=tol)
    xdot = _vector(seed, J.shape[0])
    sol = PseudoinverseRows(rows=rows).solve(J, xdot, np.zeros(J.shape[1]))
    np.testing.assert_allclose(sol.qdot, ref @ xdot, rtol=0, atol=tol * np.linalg.norm(xdot))


def test_pseudoinverse_rows_tall_and_checked_errors():
    rng = np.random.default_rng(3)
    J = rng.standard_normal((6, 4))  # tall, full column rank: (JᵀJ)⁻¹Jᵀ
    np.testing.assert_allclose(inv.pseudoinverse_rows(J), np.linalg.pinv(J), atol=1e-12)
    J = rng.standard_normal((3, 5))
    J[1] = 0.0  # rows (0, 1) are not of full row rank: J₁ has a zero row
    with pytest.raises(ParameterError) as info:
        inv.pseudoinverse_rows(J, [0, 1])
    assert info.value.parameter == "rows"
    with pytest.raises(ParameterError) as info:
        inv.pseudoinverse_rows(J)
    assert info.value.parameter == "J"
    with pytest.raises(np.linalg.LinAlgError):  # unchecked: NumPy's error
        inv.pseudoinverse_rows_solve(J, np.ones(3), [0, 1], check=False)
    with pytest.raises(ParameterError) as info:
        inv.pseudoinverse_rows(J, [0, 3])
    assert info.value.parameter == "rows"


# ------------------------------------------------------------ (21)–(23) DLS


@PROPERTY
@given(jacobians(tall=True), st.floats(1e-3, 2.0), SEEDS)
def test_dls_solves_damped_normal_equations_and_gain_bound(case, lam, seed):
    J, _ = case
    m, n = J.shape
    xdot = _vector(seed, m)
    qdot = inv.damped_least_squares(J, xdot, lam)
    nJ = np.linalg.norm(J, 2)
    lhs = (J.T @ J + lam**2 * np.eye(n)) @ qdot
    scale = (nJ**2 + lam**2) * np.linalg.norm(qdot) + nJ * np.linalg.norm(xdot)
    assert np.linalg.norm(lhs - J.T @ xdot) <= 1e-13 * scale
    assert np.linalg.norm(qdot) <= np.linalg.norm(xdot) / (2 * lam) * (1 + 1e-12)
    np.testing.assert_allclose(dls_inverse(J, lam) @ xdot, qdot, rtol=0,
                               atol=1e-13 * np.linalg.norm(xdot) / lam)
    sol = DampedLeastSquares(lam).solve(J, xdot, np.zeros(n))
    np.testing.assert_array_equal(sol.qdot, qdot)
    assert sol.damping == lam
    # the SVD-free linear solve gives the same (to its squared condition number)
    s = np.linalg.svd(J, compute_uv=False)
    cond = (s[0] ** 2 + lam**2) / (s[-1] ** 2 + lam**2) if m <= n else (s[0] / lam) ** 2 + 1
    np.testing.assert_allclose(inv.dls_solve(J, xdot, lam), qdot, rtol=0,
                               atol=100 * EPS * cond * np.linalg.norm(xdot) / lam)


def test_dls_at_zero_damping_is_the_pseudoinverse():
    J = np.random.default_rng(1).standard_normal((4, 6))
    xdot = np.arange(4.0)
    np.testing.assert_allclose(inv.damped_least_squares(J, xdot, 0.0), np.linalg.pinv(J) @ xdot,
                               atol=1e-12)
    J = np.outer([1.0, 2.0, 3.0], [1.0, 0.0, 1.0, 0.0])  # rank 1: no division by zero
    np.testing.assert_allclose(DampedLeastSquares(0.0).solve(J, np.ones(3), None).qdot,
                               np.linalg.pinv(J) @ np.ones(3), atol=1e-12)


# ------------------------------------------------------------- selective damping


@PROPERTY
@given(jacobians(kinds=("full", "near", "deficient"), tall=True, deficiency=1),
       st.floats(1e-2, 1.0), SEEDS)
def test_selective_damping_damps_only_the_smallest_direction(case, lam, seed):
    J, _ = case
    m, n = J.shape
    xdot = _vector(seed, m)
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    qdot = inv.selective_damping(J, xdot, lam)
    c, b = Vt @ qdot, U.T @ xdot
    # the pseudoinverse components bᵢ/σᵢ along v₁ … v_{p−1}, exactly
    np.testing.assert_allclose(c[:-1], b[:-1] / s[:-1], rtol=0,
                               atol=1e-12 * np.linalg.norm(xdot) / s[-2] * s[0] / s[-2])
    q_pinv = inv.pseudoinverse(J, xdot)  # its large v_p part leaks rounding into the others
    np.testing.assert_allclose(c[:-1], (Vt @ q_pinv)[:-1], rtol=0,
                               atol=1e-12 * np.linalg.norm(xdot) / s[-2] * s[0] / s[-2]
                               + 100 * EPS * np.linalg.norm(q_pinv))
    # the smallest direction is damped: σ_p/(σ_p² + λ²) b_p, below b_p/σ_p and b_p/(2λ)
    sp = s[-1]
    tol = 1e-12 * np.linalg.norm(xdot) * s[0] / s[-2] ** 2
    assert c[-1] == pytest.approx(sp / (sp**2 + lam**2) * b[-1], abs=tol)
    assert abs(c[-1]) <= abs(b[-1]) * min(1 / (2 * lam), 1 / sp if sp > 0 else np.inf) + tol
    if m <= n and s[-1] > 1e-6 * s[0]:
        # = Jᵀ (JJᵀ + λ² u_m u_mᵀ)⁻¹ ẋ for a full-row-rank J
        u = U[:, -1]
        ref = J.T @ np.linalg.solve(J @ J.T + lam**2 * np.outer(u, u), xdot)
        np.testing.assert_allclose(qdot, ref, rtol=0,
                                   atol=1e-11 * (s[0] / s[-2]) ** 2 * np.linalg.norm(ref))
    sol = SelectiveDamping(damping=lam).solve(J, xdot, np.zeros(n))
    np.testing.assert_allclose(sol.qdot, qdot, rtol=0, atol=1e-14 * np.linalg.norm(qdot))
    assert sol.damping == lam


def test_selective_damping_with_maciejewski_klein_rule():
    rng = np.random.default_rng(5)
    U = _random_orthonormal(rng, 3, 3)
    V = _random_orthonormal(rng, 3, 5)
    eps = 0.1
    for sp, lam in [(0.5, 0.0), (0.07, math.sqrt(0.07 * 0.03)), (0.01, 0.05)]:
        J = U @ np.diag([2.0, 1.0, sp]) @ V.T
        sol = SelectiveDamping(epsilon=eps).solve(J, np.ones(3), np.zeros(5))
        assert sol.damping == pytest.approx(lam, abs=1e-12)
        assert sol.sigma_min == pytest.approx(sp)
        np.testing.assert_allclose(sol.qdot, inv.selective_damping(J, np.ones(3), lam),
                                   atol=1e-12)


# ------------------------------------------------- Maciejewski–Klein variable damping


@PROPERTY
@given(jacobians(tall=True), st.floats(1e-3, 1.0), SEEDS)
def test_smallest_singular_value_damping_gain_at_most_one_over_epsilon(case, eps, seed):
    J, _ = case
    m, n = J.shape
    xdot = _vector(seed, m)
    sol = SmallestSingularValueDamping(eps).solve(J, xdot, np.zeros(n))
    assert np.linalg.norm(sol.qdot) <= np.linalg.norm(xdot) / eps * (1 + 1e-10)
    s = np.linalg.svd(J, compute_uv=False)
    gains = s / (s**2 + sol.damping**2) if sol.damping > 0 else 1.0 / s
    assert gains.max() <= (1.0 / eps) * (1 + 1e-10)
    assert sol.sigma_min == pytest.approx(s[-1], rel=1e-6, abs=1e-14 * s[0])
    assert sol.damping == inv.smallest_singular_value_damping(sol.sigma_min, eps)
    np.testing.assert_allclose(sol.qdot, inv.damped_least_squares(J, xdot, sol.damping),
                               rtol=0, atol=1e-13 * np.linalg.norm(xdot) / eps)


@PROPERTY
@given(st.floats(1e-4, 10.0))
def test_smallest_singular_value_damping_is_continuous(eps):
    lam = inv.smallest_singular_value_damping
    for delta in (1e-6, 1e-9, 1e-12):
        d = delta * eps
        # at ε: a square-root cusp, λ(ε − d) = √((ε − d) d) ≤ √(ε d)
        assert lam(eps, eps) == 0.0
        assert lam(eps - d, eps) <= math.sqrt(eps * d) * (1 + 1e-3)  # (rounding of ε − d)
        # at ε/2: smooth
        assert abs(lam(eps / 2 - d, eps) - lam(eps / 2 + d, eps)) <= 2 * d + 1e-15 * eps
    assert lam(eps / 2, eps) == pytest.approx(eps / 2)
    assert lam(0.0, eps) == eps / 2
    assert lam(2 * eps, eps) == 0.0
    grid = np.linspace(0.0, 1.5 * eps, 301)
    values = np.array([lam(g, eps) for g in grid])
    assert np.all(np.diff(values) <= 1e-15 * eps)  # non-increasing in σ_min


# ------------------------------------------------- Nakamura–Hanafusa manipulability


@PROPERTY
@given(st.floats(1e-4, 10.0), st.floats(0.0, 2.0))
def test_manipulability_damping_law(w0, lam0):
    f = inv.manipulability_damping
    assert f(0.0, w0, lam0) == lam0
    assert f(w0, w0, lam0) == 0.0
    assert f(3 * w0, w0, lam0) == 0.0
    for delta in (1e-4, 1e-8):
        assert f(w0 * (1 - delta), w0, lam0) == pytest.approx(lam0 * delta**2, rel=1e-6,
                                                              abs=1e-300)
    values = [f(w, w0, lam0) for w in np.linspace(0, 1.2 * w0, 121)]
    assert np.all(np.diff(values) <= 0.0)


@PROPERTY
@given(jacobians(tall=True), st.floats(1e-3, 2.0), st.floats(1e-3, 1.0), SEEDS)
def test_manipulability_damping_strategy(case, w0, lam0, seed):
    J, _ = case
    m, n = J.shape
    xdot = _vector(seed, m)
    s = np.linalg.svd(J, compute_uv=False)
    w = float(np.prod(s))
    if m <= n:
        assert w == pytest.approx(math.sqrt(max(np.linalg.det(J @ J.T), 0.0)),
                                  rel=1e-6, abs=10 * math.sqrt(EPS) * s[0] ** m)
    assert inv.manipulability(J) == pytest.approx(w, rel=1e-9, abs=1e-300)
    sol = ManipulabilityDamping(w0, lam0).solve(J, xdot, np.zeros(n))
    assert sol.damping == pytest.approx(inv.manipulability_damping(w, w0, lam0),
                                        rel=1e-9, abs=1e-15)
    if w >= w0 * (1 + 1e-9):
        assert sol.damping == 0.0
    if sol.damping > 0:
        np.testing.assert_allclose(
            sol.qdot, inv.damped_least_squares(J, xdot, sol.damping), rtol=0,
            atol=1e-9 * np.linalg.norm(xdot) / sol.damping)


# ----------------------------------------------------------- region-based damping


@PROPERTY
@given(jacobians(kinds=("full", "near"), tall=True), st.floats(-0.5, 0.5),
       st.floats(0.01, 0.5), st.floats(0.01, 1.0), st.booleans(), SEEDS)
def test_region_damping_is_dls_with_the_formula_damping_without_svd(
        case, theta, eps, lam_max, use_sine, seed):
    J, _ = case
    m, n = J.shape
    xdot = _vector(seed, m)
    q = _vector(seed + 1, n)
    k = seed % n
    theta_s = 0.1 if seed % 2 else 0.0
    q[k] = theta_s + theta
    offset = q[k] - theta_s  # as the strategy sees it (θ itself may round across ε)
    sigma_hat = abs(math.sin(offset)) if use_sine else abs(offset)
    lam2 = (1 - (sigma_hat / eps) ** 2) * lam_max**2 if sigma_hat < eps else 0.0
    strategy = RegionDamping(joint=k, epsilon=eps, damping_max=lam_max,
                             singular_value=theta_s, use_sine=use_sine)
    ref = inv.damped_least_squares(J, xdot, math.sqrt(lam2))  # SVD form, for reference
    with _no_svd():
        sol = strategy.solve(J, xdot, q)
    assert sol.damping == pytest.approx(math.sqrt(lam2), rel=1e-12, abs=1e-15)
    assert math.isnan(sol.sigma_min)
    s = np.linalg.svd(J, compute_uv=False)
    lam = sol.damping
    if lam > 0:
        cond = (s[0] ** 2 + lam**2) / ((s[-1] ** 2 if m <= n else 0.0) + lam**2)
        gain = 1 / (2 * lam) if lam > 0 else 1 / s[-1]
    else:
        cond, gain = (s[0] / s[-1]) ** 2, 1 / s[-1]
    np.testing.assert_allclose(sol.qdot, ref, rtol=0,
                               atol=100 * EPS * cond * gain * np.linalg.norm(xdot))


class _no_svd:
    """Make every SVD entry point raise inside the block."""

    def __enter__(self):
        self._mp = pytest.MonkeyPatch()

        def boom(*args, **kwargs):
            raise AssertionError("an SVD was computed")

        self._mp.setattr(np.linalg, "svd", boom)
        self._mp.setattr(np.linalg, "pinv", boom)
        self._mp.setattr(np.linalg, "lstsq", boom)
        self._mp.setattr(scipy.linalg.lapack, "dgesdd", boom)
        self._mp.setattr(inv, "thin_svd", boom)
        return self

    def __exit__(self, *exc):
        self._mp.undo()
        return False


def test_no_svd_guard_really_guards():
    with _no_svd(), pytest.raises(AssertionError, match="an SVD"):
        Pseudoinverse().solve(np.eye(2), np.ones(2), np.zeros(2))
    with _no_svd():  # the other SVD-free strategies
        Transpose(2.0).solve(np.eye(2), np.ones(2), np.zeros(2))
        PseudoinverseRows().solve(np.eye(2), np.ones(2), np.zeros(2))
        inv.dls_solve(np.ones((2, 3)), np.ones(2), 0.1)


@PROPERTY
@given(st.floats(1e-3, 1.0), st.floats(0.0, 2.0))
def test_region_damping_law_is_continuous_at_epsilon(eps, lam_max):
    f = inv.region_damping
    assert f(0.0, eps, lam_max) == lam_max
    assert f(eps, eps, lam_max) == 0.0
    assert f(2 * eps, eps, lam_max) == 0.0
    for delta in (1e-6, 1e-10):
        # λ² = (1 − (σ̂/ε)²) λ²_max is continuous (λ has a square-root cusp at ε)
        assert f(eps * (1 - delta), eps, lam_max) ** 2 <= 2 * delta * lam_max**2 * (1 + 1e-4)
    assert inv.region_estimate(-0.3) == 0.3
    assert inv.region_estimate(0.3 + 0.2, 0.2) == pytest.approx(0.3)
    assert inv.region_estimate(math.pi - 0.1, use_sine=True) == pytest.approx(math.sin(0.1))


def test_region_damping_outside_region_is_pseudoinverse_and_singular_fallback():
    J = np.random.default_rng(2).standard_normal((6, 6))
    q = np.array([0.0, 0.0, 0.0, 0.0, 0.3, 0.0])
    sol = RegionDamping(4, epsilon=0.1, damping_max=0.2).solve(J, np.ones(6), q)
    assert sol.damping == 0.0
    np.testing.assert_allclose(sol.qdot, np.linalg.solve(J, np.ones(6)), atol=1e-10)
    # an exactly singular JJᵀ at λ = 0 falls back to the SVD pseudoinverse
    Js = np.zeros((2, 3))
    Js[0, 0] = 1.0
    sol = RegionDamping(0, epsilon=0.1, damping_max=0.2).solve(Js, np.ones(2), np.ones(3))
    np.testing.assert_allclose(sol.qdot, [1.0, 0.0, 0.0])


# --------------------------------------------------------------- (6) transpose


@PROPERTY
@given(jacobians(tall=True), st.sampled_from(["scalar", "vector", "matrix"]), SEEDS)
def test_transpose_is_jt_k_e_and_a_descent_direction(case, kind, seed):
    J, _ = case
    m, n = J.shape
    rng = np.random.default_rng(seed)
    e = rng.standard_normal(m)
    if kind == "scalar":
        K = float(rng.uniform(0.1, 5.0))
        Km = K * np.eye(m)
    elif kind == "vector":
        K = rng.uniform(0.1, 5.0, m)
        Km = np.diag(K)
    else:
        A = rng.standard_normal((m, m))
        K = A @ A.T + 0.1 * np.eye(m)
        Km = K
    strategy = Transpose(K)
    assert strategy.uses_error_gain
    sol = strategy.solve(J, e, np.zeros(n))
    np.testing.assert_allclose(sol.qdot, J.T @ Km @ e, rtol=1e-12, atol=1e-12 * np.abs(J).max())
    np.testing.assert_array_equal(sol.qdot, inv.jacobian_transpose(J, e, K))
    assert sol.damping == 0.0 and math.isnan(sol.sigma_min)
    # V = ½ eᵀKe with ė = −J q̇: V̇ = −(Ke)ᵀ J q̇ = −‖q̇‖² ≤ 0
    assert (Km @ e) @ (J @ sol.qdot) == pytest.approx(sol.qdot @ sol.qdot, rel=1e-9, abs=1e-300)
    if kind == "scalar":
        assert e @ (J @ sol.qdot) >= 0.0


def test_only_transpose_uses_the_error_gain():
    assert [name for name, cls in STRATEGIES.items() if cls.uses_error_gain] == ["transpose"]


# -------------------------------------------- (18)–(20) modified pseudoinverse


def wrist_jacobian(q, theta_s=0.0, redundant=False):
    """Angular Jacobian of a Z-Y-Z spherical wrist; singular at q[1] = theta_s.

    Columns z0 = e_z, z1 = Rz(q0) e_y, z2 = Rz(q0) Ry(q1 − θ_s) e_z; σ = (√(1+c), 1,
    √(1−c)) with c = cos(q1 − θ_s).  ``redundant`` appends a fourth joint parallel to z0
    (a 3×4 J, still of rank 2 at the singularity).
    """
    a, b = q[0], q[1] - theta_s
    z0 = [0.0, 0.0, 1.0]
    z1 = [-math.sin(a), math.cos(a), 0.0]
    z2 = [math.cos(a) * math.sin(b), math.sin(a) * math.sin(b), math.cos(b)]
    cols = [z0, z1, z2] + ([z0] if redundant else [])
    return np.array(cols).T


WRISTS = [(0.0, False), (0.7, False), (-0.4, True)]


def _wrist_case(theta_s, redundant):
    def J_at(q):
        return wrist_jacobian(q, theta_s, redundant)
    return J_at, (4 if redundant else 3)


@pytest.mark.parametrize("theta_s, redundant", WRISTS)
@pytest.mark.parametrize("side", [1.0, -1.0])
def test_modified_pseudoinverse_is_continuous_at_the_border(theta_s, redundant, side):
    J_at, n = _wrist_case(theta_s, redundant)
    border = 0.2
    strategy = ModifiedPseudoinverse(joint=1, border=border, singular_value=theta_s)
    rng = np.random.default_rng(11)
    for _ in range(20):
        q = rng.uniform(-2, 2, n)
        xdot = rng.standard_normal(3)
        out_q, in_q = q.copy(), q.copy()
        out_q[1] = theta_s + side * (border + 1e-12)
        in_q[1] = theta_s + side * (border - 1e-12)
        q_out = strategy.solve(J_at(out_q), xdot, out_q, J_at).qdot
        q_in = strategy.solve(J_at(in_q), xdot, in_q, J_at).qdot
        assert np.linalg.norm(q_out - q_in) < 1e-9
        # exactly on the border the inside law is J⁻ẋ + (I − J⁻J)J†ẋ = J†ẋ
        on = q.copy()
        on[1] = theta_s + side * border
        J = J_at(on)
        J1 = inv.singular_row_space(J_at(np.where(np.arange(n) == 1, theta_s, on)), rcond=1e-10)
        pinv = np.linalg.pinv(J) @ xdot
        np.testing.assert_allclose(inv.modified_pseudoinverse(J, xdot, J1, pinv), pinv,
                                   atol=1e-12)


@pytest.mark.parametrize("theta_s, redundant", WRISTS)
def test_modified_pseudoinverse_sweep_has_no_jumps_and_is_pinv_outside(theta_s, redundant):
    J_at, n = _wrist_case(theta_s, redundant)
    border = 0.2
    strategy = ModifiedPseudoinverse(joint=1, border=border, singular_value=theta_s)
    q = np.array([0.4, 0.0, -0.8, 1.1][:n])
    xdot = np.array([0.3, -1.0, 0.5])
    h = 1e-4
    previous = None
    max_step = 0.0
    for t in np.arange(-2 * border, 2 * border + h / 2, h):
        q[1] = theta_s + t
        J = J_at(q)
        sol = strategy.solve(J, xdot, q, J_at)
        if abs(t) >= border:
            np.testing.assert_allclose(sol.qdot, np.linalg.pinv(J) @ xdot, atol=1e-12)
            assert sol.sigma_min == pytest.approx(np.linalg.svd(J, compute_uv=False)[-1])
        else:
            assert math.isnan(sol.sigma_min)
        assert sol.damping == 0.0
        if previous is not None:
            max_step = max(max_step, float(np.linalg.norm(sol.qdot - previous)))
        previous = sol.qdot
    # Lipschitz along the line (the plain pseudoinverse has |Δq̇| ~ 1e4 h near θ_s here)
    assert max_step < 10 * h


@pytest.mark.parametrize("theta_s, redundant", WRISTS)
def test_modified_pseudoinverse_is_bounded_at_the_singularity(theta_s, redundant):
    J_at, n = _wrist_case(theta_s, redundant)
    border = 0.2
    strategy = ModifiedPseudoinverse(joint=1, border=border, singular_value=theta_s)
    q = np.array([0.4, 0.0, -0.8, 1.1][:n])
    xdot = np.array([0.3, -1.0, 0.5])
    q_b = q.copy()
    q_b[1] = theta_s + border
    Jb_pinv = np.linalg.norm(np.linalg.pinv(J_at(q_b)), 2)
    for d in [1e-2, 1e-4, 1e-6, 1e-8, 1e-10, 0.0]:
        q[1] = theta_s + d
        J = J_at(q)
        sol = strategy.solve(J, xdot, q, J_at)
        assert np.all(np.isfinite(sol.qdot))
        W = strategy.row_space(J_at(np.where(np.arange(n) == 1, theta_s, q))).T
        assert W.shape == (n, 2)
        # ‖q̇‖ ≤ ‖(JW)†‖ (1 + ‖J‖‖J_b†‖) ‖ẋ‖ + ‖J_b†‖ ‖ẋ‖, and a fixed number for this arm
        bound = (np.linalg.norm(np.linalg.pinv(J @ W), 2) * (1 + np.linalg.norm(J, 2) * Jb_pinv)
                 + Jb_pinv) * np.linalg.norm(xdot)
        assert np.linalg.norm(sol.qdot) <= bound * (1 + 1e-9)
        assert np.linalg.norm(sol.qdot) <= 5.0
        if d > 0:
            s = np.linalg.svd(J, compute_uv=False)
            U = np.linalg.svd(J)[0]
            plain = np.linalg.pinv(J, rtol=1e-14) @ xdot
            # the plain pseudoinverse grows like |u_mᵀẋ| / σ_min
            assert np.linalg.norm(plain) >= abs(U[:, 2] @ xdot) / s[-1] * (1 - 1e-6)
            if d <= 1e-4:
                assert np.linalg.norm(plain) > 1e3 * np.linalg.norm(sol.qdot)
        else:
            # at θ = θ_s: α = 0 and J⁻ = W (J_s W)† = J_s†
            np.testing.assert_allclose(sol.qdot, np.linalg.pinv(J, rtol=1e-10) @ xdot,
                                       atol=1e-12)


def test_modified_pseudoinverse_blend_is_replaceable_and_needs_jacobian_at():
    J_at, _ = _wrist_case(0.0, False)
    q = np.array([0.4, 0.05, -0.8])
    xdot = np.array([0.3, -1.0, 0.5])
    J = J_at(q)
    zero = ModifiedPseudoinverse(1, 0.2, blend=lambda d: 0.0).solve(J, xdot, q, J_at).qdot
    J1 = inv.singular_row_space(wrist_jacobian([0.4, 0.0, -0.8]), rank=2)
    np.testing.assert_allclose(zero, inv.modified_pseudoinverse_matrix(J, J1) @ xdot, atol=1e-12)
    one = ModifiedPseudoinverse(1, 0.2, blend=lambda d: 1.0).solve(J, xdot, q, J_at).qdot
    Jm = inv.modified_pseudoinverse_matrix(J, J1)
    qb = np.linalg.pinv(J_at(np.array([0.4, 0.2, -0.8]))) @ xdot
    np.testing.assert_allclose(one, Jm @ xdot + (np.eye(3) - Jm @ J) @ qb, atol=1e-12)
    linear = ModifiedPseudoinverse(1, 0.2).solve(J, xdot, q, J_at).qdot
    np.testing.assert_allclose(linear, Jm @ xdot + (np.eye(3) - Jm @ J) @ (0.25 * qb),
                               atol=1e-12)
    # J⁻ only depends on the span of J̄₁
    T = np.array([[2.0, 1.0], [0.5, -3.0]])
    np.testing.assert_allclose(inv.modified_pseudoinverse_matrix(J, T @ J1), Jm, atol=1e-12)
    with pytest.raises(ParameterError) as info:
        ModifiedPseudoinverse(1, 0.2).solve(J, xdot, q)
    assert info.value.parameter == "jacobian_at"
    q_out = np.array([0.4, 0.5, -0.8])  # outside the region it is not needed
    ModifiedPseudoinverse(1, 0.2).solve(J_at(q_out), xdot, q_out)


# --------------------------------------------------------------------- PUMA 560


@pytest.fixture(scope="module")
def puma_jacobian():
    from diagrams.robots import RobotSource, make_controller_model
    from systems.common.kinematics import jacobian

    model = make_controller_model(RobotSource(name="puma560"))
    plant = model.plant
    context = plant.CreateDefaultContext()
    frame = plant.GetFrameByName("wrist_center")

    def J_at(q):
        plant.SetPositions(context, q)
        return jacobian(plant, context, frame, "full")

    return J_at


PUMA_Q = np.array([0.3, -0.5, 0.8, 0.4, 0.0, 0.2])


def test_puma_wrist_singularity_with_modified_pseudoinverse(puma_jacobian):
    J_at = puma_jacobian
    q = PUMA_Q.copy()
    s = np.linalg.svd(J_at(q), compute_uv=False)
    assert s[-1] < 1e-12 * s[0] and s[-2] > 1e-2 * s[0]  # rank 5 at θ5 = 0
    border = np.deg2rad(5.0)
    strategy = make_strategy("modified_pseudoinverse", joint=4, border=border)
    xdot = np.array([0.1, -0.2, 0.3, 0.05, 0.1, -0.1])
    norms = []
    for theta5 in [0.0, 1e-9, 1e-6, 1e-3, -1e-3]:
        q[4] = theta5
        J = J_at(q)
        sol = strategy.solve(J, xdot, q, J_at)
        norms.append(np.linalg.norm(sol.qdot))
        if theta5 != 0.0:
            # the plain pseudoinverse grows like 1/σ_min ~ 1/|θ5|
            plain = np.linalg.norm(np.linalg.pinv(J, rtol=1e-14) @ xdot)
            assert plain > 0.01 / abs(theta5) * np.linalg.norm(xdot)
            assert plain > 1e-2 / abs(theta5) * norms[-1]
        else:  # at θ5 = 0: J⁻ = J_s†
            np.testing.assert_allclose(sol.qdot, np.linalg.pinv(J, rtol=1e-10) @ xdot,
                                       atol=1e-12)
    assert max(norms) < 5 * np.linalg.norm(xdot) / s[-2]
    for side in (1.0, -1.0):
        q_out, q_in = PUMA_Q.copy(), PUMA_Q.copy()
        q_out[4] = side * (border + 1e-12)
        q_in[4] = side * (border - 1e-12)
        jump = (strategy.solve(J_at(q_out), xdot, q_out, J_at).qdot
                - strategy.solve(J_at(q_in), xdot, q_in, J_at).qdot)
        assert np.linalg.norm(jump) < 1e-9


def test_puma_wrist_region_damping_is_bounded(puma_jacobian):
    J_at = puma_jacobian
    q = PUMA_Q.copy()
    strategy = RegionDamping(joint=4, epsilon=np.deg2rad(5.0), damping_max=0.05)
    xdot = np.array([0.1, -0.2, 0.3, 0.05, 0.1, -0.1])
    for theta5 in [0.0, 1e-6, 1e-3, 0.05]:
        q[4] = theta5
        sol = strategy.solve(J_at(q), xdot, q)
        assert sol.damping == pytest.approx(inv.region_damping(theta5, np.deg2rad(5.0), 0.05))
        assert np.linalg.norm(sol.qdot) <= np.linalg.norm(xdot) / (2 * sol.damping) * (1 + 1e-9)


# --------------------------------------------------------- interface and registry


def test_registry_names_docstrings_and_round_trip():
    assert set(STRATEGIES) == {
        "transpose", "pseudoinverse", "pseudoinverse_rows", "modified_pseudoinverse", "dls",
        "dls_manipulability", "dls_smallest_singular_value", "dls_selective", "dls_region"}
    examples = {
        "transpose": {"K": [1.0, 2.0, 3.0]},
        "pseudoinverse": {"rcond": 1e-8},
        "pseudoinverse_rows": {"rows": [2, 0]},
        "modified_pseudoinverse": {"joint": 1, "border": 0.1},
        "dls": {"damping": 0.1},
        "dls_manipulability": {"w0": 0.1, "damping_max": 0.2},
        "dls_smallest_singular_value": {"epsilon": 0.1},
        "dls_selective": {"epsilon": 0.1},
        "dls_region": {"joint": 1, "epsilon": 0.1, "damping_max": 0.2, "use_sine": True},
    }
    J = wrist_jacobian([0.3, 0.5, 0.1])
    for name, cls in STRATEGIES.items():
        assert cls.name == name and issubclass(cls, InverseStrategy)
        assert f'"{name}"' in cls.__doc__
        strategy = make_strategy(name, **examples[name])
        assert isinstance(strategy, cls)
        rebuilt = make_strategy(name, **strategy.parameters)
        assert rebuilt == strategy and hash(rebuilt) == hash(strategy)
        assert repr(strategy).startswith(cls.__name__ + "(")
        sol = strategy.solve(J, np.array([0.1, 0.2, 0.3]), np.array([0.3, 0.5, 0.1]),
                             wrist_jacobian)
        assert isinstance(sol, InverseSolution) and sol.qdot.shape == (3,)
        assert sol.qdot.dtype == float and np.all(np.isfinite(sol.qdot))
    for fname in inv.__all__:
        assert getattr(inv, fname).__doc__, fname
    with pytest.raises(dataclasses.FrozenInstanceError):
        sol.damping = 1.0


def test_checked_and_unchecked_pure_functions_agree():
    rng = np.random.default_rng(9)
    J = rng.standard_normal((4, 6))
    x = rng.standard_normal(4)
    J1 = inv.singular_row_space(J, rank=3)
    for f, args in [(inv.jacobian_transpose, (J, x, 2.0)), (inv.pseudoinverse, (J, x)),
                    (inv.pseudoinverse_rows_solve, (J, x, [1, 2, 0, 3])),
                    (inv.damped_least_squares, (J, x, 0.1)), (inv.dls_solve, (J, x, 0.1)),
                    (inv.selective_damping, (J, x, 0.1)),
                    (inv.modified_pseudoinverse, (J, x, J1, np.ones(6)))]:
        np.testing.assert_array_equal(f(*args, check=False), f(*args))
    np.testing.assert_array_equal(inv.pseudoinverse_matrix(J, check=False),
                                  inv.pseudoinverse_matrix(J))


INVALID = [
    (Transpose, {"K": 0.0}, "K"),
    (Transpose, {"K": -1.0}, "K"),
    (Transpose, {"K": float("nan")}, "K"),
    (Transpose, {"K": float("inf")}, "K"),
    (Transpose, {"K": [1.0, -1.0]}, "K"),
    (Transpose, {"K": [1.0, float("nan")]}, "K"),
    (Transpose, {"K": [[1.0, 2.0], [0.0, 1.0]]}, "K"),   # not symmetric
    (Transpose, {"K": [[1.0, 0.0], [0.0, -1.0]]}, "K"),  # not positive definite
    (Transpose, {"K": [[1.0, 0.0, 0.0]]}, "K"),          # not square
    (Transpose, {"K": "a"}, "K"),
    (Pseudoinverse, {"rcond": -1e-3}, "rcond"),
    (Pseudoinverse, {"rcond": float("nan")}, "rcond"),
    (PseudoinverseRows, {"rows": []}, "rows"),
    (PseudoinverseRows, {"rows": [0, 0]}, "rows"),
    (PseudoinverseRows, {"rows": [-1]}, "rows"),
    (PseudoinverseRows, {"rows": [0.5]}, "rows"),
    (PseudoinverseRows, {"rows": "01"}, "rows"),
    (PseudoinverseRows, {"rows": [[0, 1]]}, "rows"),
    (ModifiedPseudoinverse, {"joint": 1.5, "border": 0.1}, "joint"),
    (ModifiedPseudoinverse, {"joint": 4.0, "border": 0.1}, "joint"),
    (ModifiedPseudoinverse, {"joint": -1, "border": 0.1}, "joint"),
    (ModifiedPseudoinverse, {"joint": True, "border": 0.1}, "joint"),
    (ModifiedPseudoinverse, {"joint": "4", "border": 0.1}, "joint"),
    (ModifiedPseudoinverse, {"joint": 4, "border": 0.0}, "border"),
    (ModifiedPseudoinverse, {"joint": 4, "border": -0.1}, "border"),
    (ModifiedPseudoinverse, {"joint": 4, "border": float("nan")}, "border"),
    (ModifiedPseudoinverse, {"joint": 4, "border": float("inf")}, "border"),
    (ModifiedPseudoinverse, {"joint": 4, "border": 0.1, "singular_value": float("nan")},
     "singular_value"),
    (ModifiedPseudoinverse, {"joint": 4, "border": 0.1, "singular_value": float("-inf")},
     "singular_value"),
    (ModifiedPseudoinverse, {"joint": 4, "border": 0.1, "rank": 0}, "rank"),
    (ModifiedPseudoinverse, {"joint": 4, "border": 0.1, "rank": 2.5}, "rank"),
    (ModifiedPseudoinverse, {"joint": 4, "border": 0.1, "rcond": -1.0}, "rcond"),
    (ModifiedPseudoinverse, {"joint": 4, "border": 0.1, "blend": 3.0}, "blend"),
    (DampedLeastSquares, {"damping": -0.1}, "damping"),
    (DampedLeastSquares, {"damping": float("nan")}, "damping"),
    (DampedLeastSquares, {"damping": float("inf")}, "damping"),
    (ManipulabilityDamping, {"w0": 0.0, "damping_max": 0.1}, "w0"),
    (ManipulabilityDamping, {"w0": -1.0, "damping_max": 0.1}, "w0"),
    (ManipulabilityDamping, {"w0": float("nan"), "damping_max": 0.1}, "w0"),
    (ManipulabilityDamping, {"w0": 0.1, "damping_max": -0.1}, "damping_max"),
    (ManipulabilityDamping, {"w0": 0.1, "damping_max": float("inf")}, "damping_max"),
    (SmallestSingularValueDamping, {"epsilon": 0.0}, "epsilon"),
    (SmallestSingularValueDamping, {"epsilon": -0.1}, "epsilon"),
    (SmallestSingularValueDamping, {"epsilon": float("nan")}, "epsilon"),
    (SelectiveDamping, {"epsilon": 0.0}, "epsilon"),
    (SelectiveDamping, {"epsilon": float("inf")}, "epsilon"),
    (SelectiveDamping, {"damping": -1.0}, "damping"),
    (SelectiveDamping, {}, "epsilon"),
    (SelectiveDamping, {"epsilon": 0.1, "damping": 0.1}, "epsilon"),
    (RegionDamping, {"joint": 2.0, "epsilon": 0.1, "damping_max": 0.1}, "joint"),
    (RegionDamping, {"joint": -2, "epsilon": 0.1, "damping_max": 0.1}, "joint"),
    (RegionDamping, {"joint": 4, "epsilon": 0.0, "damping_max": 0.1}, "epsilon"),
    (RegionDamping, {"joint": 4, "epsilon": float("nan"), "damping_max": 0.1}, "epsilon"),
    (RegionDamping, {"joint": 4, "epsilon": 0.1, "damping_max": -0.1}, "damping_max"),
    (RegionDamping, {"joint": 4, "epsilon": 0.1, "damping_max": 0.1, "singular_value": float("inf")},
     "singular_value"),
    (RegionDamping, {"joint": 4, "epsilon": 0.1, "damping_max": 0.1, "use_sine": "yes"}, "use_sine"),
]


@pytest.mark.parametrize("cls, kwargs, parameter", INVALID,
                         ids=[f"{c.name}-{p}-{i}" for i, (c, _, p) in enumerate(INVALID)])
def test_invalid_parameters_raise_parameter_error(cls, kwargs, parameter):
    with pytest.raises(ParameterError) as info:
        cls(**kwargs)
    assert info.value.parameter == parameter
    assert isinstance(info.value, ValueError)
    with pytest.raises(ParameterError) as info:
        make_strategy(cls.name, **kwargs)
    assert info.value.parameter == parameter


@pytest.mark.parametrize("name, kwargs, parameter", [
    ("nope", {}, "strategy"),
    ("", {}, "strategy"),
    (None, {}, "strategy"),
    ("dls", {}, "damping"),                      # missing
    ("dls", {"damping": 0.1, "lam": 1.0}, "lam"),  # unknown
    ("dls_region", {"joint": 4, "epsilon": 0.1}, "damping_max"),
    ("modified_pseudoinverse", {"border": 0.1}, "joint"),
])
def test_make_strategy_errors(name, kwargs, parameter):
    with pytest.raises(ParameterError) as info:
        make_strategy(name, **kwargs)
    assert info.value.parameter == parameter


@pytest.mark.parametrize("call, parameter", [
    (lambda: inv.pseudoinverse(np.ones(3), np.ones(3)), "J"),
    (lambda: inv.pseudoinverse(np.full((2, 2), np.nan), np.ones(2)), "J"),
    (lambda: inv.pseudoinverse(np.ones((2, 3)), np.ones(3)), "xdot"),
    (lambda: inv.pseudoinverse(np.ones((2, 3)), np.ones(2), rcond=-1.0), "rcond"),
    (lambda: inv.damped_least_squares(np.ones((2, 3)), np.ones(2), -1.0), "damping"),
    (lambda: inv.dls_solve(np.ones((2, 3)), np.ones(2), float("nan")), "damping"),
    (lambda: inv.selective_damping(np.ones((2, 3)), [1.0, np.inf], 0.1), "xdot"),
    (lambda: inv.jacobian_transpose(np.ones((2, 3)), np.ones(2), [[1.0, 2.0], [2.0, 1.0]]),
     "K"),
    (lambda: inv.jacobian_transpose(np.ones((2, 3)), np.ones(2), [1.0, 2.0, 3.0]), "K"),
    (lambda: inv.pseudoinverse_rows(np.ones((2, 3)), [2]), "rows"),
    (lambda: inv.singular_row_space(np.ones((2, 3)), rank=3), "rank"),
    (lambda: inv.modified_pseudoinverse_matrix(np.ones((2, 3)), np.ones((1, 2))), "J1_bar"),
    (lambda: inv.modified_pseudoinverse(np.eye(2), np.ones(2), np.eye(2), np.ones(3)), "qdot0"),
])
def test_pure_function_checks(call, parameter):
    with pytest.raises(ParameterError) as info:
        call()
    assert info.value.parameter == parameter
