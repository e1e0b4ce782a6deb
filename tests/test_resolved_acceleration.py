"""Mathematical checks of the RAC / DARAC / DRRAC kernels and damping schedules.

References are Wu & Lin, IFAC 1996, equation numbers as in
:mod:`systems.resolved_acceleration.kernels`.  Reference values are computed independently
here (normal equations with ``np.linalg.solve``, full SVD, ``np.linalg.pinv``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from systems.resolved_acceleration.damping import DAMPING_SCHEDULES, ConstantDamping, GaussianShoulderDamping
from systems.resolved_acceleration.kernels import (
    METHODS,
    commanded_task_acceleration,
    darac_acceleration,
    dls_inverse,
    drrac_acceleration,
    drrac_correction,
    rac_acceleration,
    resolve_acceleration,
    smallest_singular_value,
)

SHAPES = [(6, 6), (3, 6), (6, 7), (2, 3), (7, 4), (3, 3)]
DT = 0.003


def rel_err(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300))


def normal_eq_solution(J, b, rho):
    n = J.shape[1]
    return np.linalg.solve(J.T @ J + rho**2 * np.eye(n), J.T @ b)


@pytest.fixture
def rng():
    return np.random.default_rng(19960630)


# ----------------------------------------------------------------- DLS / DARAC


@pytest.mark.parametrize("shape", SHAPES)
def test_darac_satisfies_normal_equations_and_svd_form(rng, shape):
    m, n = shape
    for _ in range(5):
        J = rng.standard_normal(shape)
        a = rng.standard_normal(m)
        rho = float(rng.uniform(0.01, 2.0))
        qdd = darac_acceleration(J, a, rho)
        lhs = (J.T @ J + rho**2 * np.eye(n)) @ qdd
        assert rel_err(lhs, J.T @ a) < 1e-10
        U, s, Vt = np.linalg.svd(J, full_matrices=False)
        svd_form = Vt.T @ np.diag(s / (s**2 + rho**2)) @ U.T @ a
        assert rel_err(qdd, svd_form) < 1e-10
        assert rel_err(dls_inverse(J, rho) @ a, qdd) < 1e-10
        assert dls_inverse(J, rho).shape == (n, m)


@pytest.mark.parametrize("shape", SHAPES)
def test_dls_minimises_damped_cost(rng, shape):
    m, n = shape
    J = rng.standard_normal(shape)
    b = rng.standard_normal(m)
    rho = 0.3
    x = dls_inverse(J, rho) @ b

    def cost(y):
        return np.sum((J @ y - b) ** 2) + rho**2 * np.sum(y**2)

    c0 = cost(x)
    for _ in range(20):
        assert cost(x + 1e-3 * rng.standard_normal(n)) > c0


@pytest.mark.parametrize("shape", SHAPES)
def test_dls_tends_to_pseudoinverse(rng, shape):
    J = rng.standard_normal(shape)
    pinv = np.linalg.pinv(J)
    assert rel_err(dls_inverse(J, 0.0), pinv) < 1e-10
    # Continuity: the damped inverse converges to J† as ρ → 0 (error O(ρ²)).
    e1 = rel_err(dls_inverse(J, 1e-3), pinv)
    e2 = rel_err(dls_inverse(J, 1e-4), pinv)
    assert e2 < 1e-5 and e2 < e1 / 50


@pytest.mark.parametrize("shape", [(3, 6), (6, 7), (2, 3)])
def test_rac_on_wide_jacobian_is_pseudoinverse(rng, shape):
    m, n = shape
    J = rng.standard_normal(shape)
    a = rng.standard_normal(m)
    qdd = rac_acceleration(J, a)
    assert rel_err(J @ qdd, a) < 1e-10  # full row rank: task acceleration achieved
    Jp = dls_inverse(J, 0.0)
    assert rel_err(J @ Jp @ J, J) < 1e-10
    assert rel_err(qdd, np.linalg.pinv(J) @ a) < 1e-10


def test_rac_square_is_inverse_and_singular_does_not_raise(rng):
    J = rng.standard_normal((6, 6))
    a = rng.standard_normal(6)
    assert rel_err(rac_acceleration(J, a), np.linalg.solve(J, a)) < 1e-10
    Js = J.copy()
    Js[:, 2] = Js[:, 0]  # exactly rank deficient
    qdd = rac_acceleration(Js, a)
    assert np.all(np.isfinite(qdd))
    assert rel_err(qdd, np.linalg.pinv(Js) @ a) < 1e-8


# ------------------------------------------------------------------------ DRRAC


def drrac_eq22(J, a, qdot, dt, rho_r):
    n = J.shape[1]
    A = J.T @ J + rho_r**2 * np.eye(n)
    return np.linalg.solve(A, J.T @ (a + J @ qdot / dt)) - qdot / dt


def drrac_eq23(J, a, qdot, dt, rho_r):
    n = J.shape[1]
    A = J.T @ J + rho_r**2 * np.eye(n)
    return np.linalg.solve(A, J.T @ a) - (rho_r**2 / dt) * np.linalg.solve(A, qdot)


@pytest.mark.parametrize("shape", SHAPES)
def test_drrac_matches_eq22_eq23_and_darac_plus_eq24(rng, shape):
    m, n = shape
    for _ in range(5):
        J = rng.standard_normal(shape)
        a = rng.standard_normal(m)
        qdot = rng.standard_normal(n)
        # ρ_r not too small, so the normal-equation references are well conditioned.
        rho_r = float(rng.uniform(0.05, 1.0))
        qdd = drrac_acceleration(J, a, qdot, DT, rho_r)
        ref22 = drrac_eq22(J, a, qdot, DT, rho_r)
        ref23 = drrac_eq23(J, a, qdot, DT, rho_r)
        scale = np.linalg.norm(ref23)
        assert np.linalg.norm(qdd - ref23) / scale < 1e-10
        assert np.linalg.norm(qdd - ref22) / scale < 1e-10
        split = darac_acceleration(J, a, rho_r) + drrac_correction(J, qdot, DT, rho_r)
        assert np.linalg.norm(qdd - split) / scale < 1e-10
        # The optimality condition of (19)/(21): (JᵀJ + ρ_r² I) q̇* = JᵀJ q̇ + δt Jᵀ a*.
        qdot_star = qdot + DT * qdd
        lhs = (J.T @ J + rho_r**2 * np.eye(n)) @ qdot_star
        rhs = J.T @ J @ qdot + DT * J.T @ a
        assert rel_err(lhs, rhs) < 1e-10


@pytest.mark.parametrize("shape", [(6, 6), (3, 3), (7, 4)])
def test_drrac_correction_vanishes_as_rho_r_goes_to_zero(rng, shape):
    """Full column rank J: drrac − darac = correction = O(ρ_r²/σ²) → 0."""
    m, n = shape
    J = rng.standard_normal(shape)
    a = rng.standard_normal(m)
    qdot = rng.standard_normal(n)
    diffs = []
    rhos = [1e-2, 1e-3, 1e-4]
    for rho_r in rhos:
        d = drrac_acceleration(J, a, qdot, DT, rho_r) - darac_acceleration(J, a, rho_r)
        diffs.append(np.linalg.norm(d))
    # At least linear (in fact quadratic) decay: 10× smaller ρ_r ⇒ ≥ 10× smaller gap.
    assert diffs[1] < diffs[0] / 10 and diffs[2] < diffs[1] / 10
    sigma_min = smallest_singular_value(J)
    bound = rhos[-1] ** 2 / sigma_min**2 * np.linalg.norm(qdot) / DT
    assert diffs[-1] <= bound * (1 + 1e-9)
    # ρ_r = 0 exactly: DRRAC = RAC for a full-column-rank J.
    assert rel_err(drrac_acceleration(J, a, qdot, DT, 0.0), rac_acceleration(J, a)) < 1e-10


def test_drrac_far_from_singularity_is_darac(rng):
    # Well-conditioned square J (σ ∈ [1, 2]) with the paper's ρ_r scale 0.02.
    Q1, _ = np.linalg.qr(rng.standard_normal((6, 6)))
    Q2, _ = np.linalg.qr(rng.standard_normal((6, 6)))
    J = Q1 @ np.diag(np.linspace(1.0, 2.0, 6)) @ Q2.T
    a = 10 * rng.standard_normal(6)
    qdot = rng.standard_normal(6)
    corr = drrac_correction(J, qdot, DT, 0.02)
    # |q̈*_c| <= ρ_r²/(σ_min² + ρ_r²) |q̇|/δt
    assert np.linalg.norm(corr) <= 0.02**2 / (1 + 0.02**2) * np.linalg.norm(qdot) / DT + 1e-12
    qdd_darac = darac_acceleration(J, a, 0.02)
    qdd_drrac = drrac_acceleration(J, a, qdot, DT, 0.02)
    assert rel_err(qdd_drrac, qdd_darac) < 0.1
    assert rel_err(qdd_drrac - qdd_darac, corr) < 1e-10


def test_null_space_velocity_removed_in_one_step(rng):
    """Eq. (25): ideal double integrator, a* = 0, q̇ in the null space of a wide J."""
    J = rng.standard_normal((2, 3))
    _, _, Vt = np.linalg.svd(J, full_matrices=True)
    null = Vt[-1]
    qdot = 0.7 * null
    a = np.zeros(2)
    rho_r = 0.02
    qdd = drrac_acceleration(J, a, qdot, DT, rho_r)
    qdot_next = qdot + DT * qdd
    assert np.linalg.norm(qdot_next) < 1e-12
    # DARAC: q̈* = 0, so the self-motion persists.
    qdd_darac = darac_acceleration(J, a, rho_r)
    assert np.linalg.norm(qdd_darac) < 1e-14
    assert np.allclose(qdot + DT * qdd_darac, qdot)
    # Also via the dispatcher with a schedule, and in the ρ_r → 0⁺ limit.
    res = resolve_acceleration("drrac", J, a, qdot, DT, GaussianShoulderDamping())
    assert np.linalg.norm(qdot + DT * res.qdd_star) < 1e-12
    qdd0 = drrac_acceleration(J, a, qdot, DT, 0.0)
    assert np.linalg.norm(qdot + DT * qdd0) < 1e-12
    assert np.allclose(drrac_correction(J, qdot, DT, 0.0), qdd0, atol=1e-10)


@pytest.mark.parametrize("sigma", [1e-6, 1e-3, 0.01, 0.02, 0.1])
def test_near_singular_direction_residual_factor(rng, sigma):
    """Velocity along a right singular vector with small σ keeps σ²/(σ²+ρ_r²) of itself."""
    Q1, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    Q2, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    J = Q1 @ np.diag([1.5, 0.8, sigma]) @ Q2.T
    v = Q2[:, 2]
    rho_r = 0.02
    qdot = 0.5 * v
    qdot_next = qdot + DT * drrac_acceleration(J, np.zeros(3), qdot, DT, rho_r)
    expected = sigma**2 / (sigma**2 + rho_r**2)
    assert abs(v @ qdot_next - 0.5 * expected) < 1e-10
    assert np.linalg.norm(qdot_next - (v @ qdot_next) * v) < 1e-10


# ------------------------------------------------------------------ dispatcher


@pytest.mark.parametrize("shape", [(6, 6), (3, 6), (6, 7)])
def test_resolve_acceleration_dispatch(rng, shape):
    m, n = shape
    J = rng.standard_normal(shape)
    a = rng.standard_normal(m)
    qdot = rng.standard_normal(n)
    sched = GaussianShoulderDamping()
    smin = smallest_singular_value(J)
    assert smin == pytest.approx(np.linalg.svd(J, compute_uv=False).min(), rel=1e-12)
    r = resolve_acceleration("rac", J, a)
    assert r.rho == 0.0 and r.sigma_min == pytest.approx(smin, rel=1e-12)
    assert rel_err(r.qdd_star, rac_acceleration(J, a)) < 1e-12
    r = resolve_acceleration("darac", J, a, damping=sched)
    assert r.rho == sched(r.sigma_min)
    assert rel_err(r.qdd_star, darac_acceleration(J, a, r.rho)) < 1e-12
    r = resolve_acceleration("drrac", J, a, qdot, DT, sched)
    assert r.rho == sched(r.sigma_min)  # schedule output used as ρ_r directly
    assert rel_err(r.qdd_star, drrac_acceleration(J, a, qdot, DT, r.rho)) < 1e-12
    fast = resolve_acceleration("drrac", J, a, qdot, DT, sched, check=False)
    assert np.array_equal(fast.qdd_star, r.qdd_star)
    assert rel_err(resolve_acceleration("darac", J, a, damping=0.1).qdd_star,
                   darac_acceleration(J, a, 0.1)) < 1e-12
    assert METHODS == {"rac", "darac", "drrac"}


def test_resolve_acceleration_errors(rng):
    J = rng.standard_normal((3, 4))
    a = np.zeros(3)
    with pytest.raises(ValueError, match="method"):
        resolve_acceleration("dls", J, a)
    with pytest.raises(ValueError, match="damping"):
        resolve_acceleration("darac", J, a)
    with pytest.raises(ValueError, match="qdot"):
        resolve_acceleration("drrac", J, a, dt=DT, damping=0.01)
    with pytest.raises(ValueError, match="dt"):
        resolve_acceleration("drrac", J, a, np.zeros(4), damping=0.01)
    with pytest.raises(ValueError, match="dt"):
        resolve_acceleration("drrac", J, a, np.zeros(4), 0.0, 0.01)
    with pytest.raises(ValueError, match="a_star"):
        resolve_acceleration("rac", J, np.zeros(4))


# ------------------------------------------------------------- commanded a*


def test_commanded_task_acceleration(rng):
    m = 6
    e, v, b, vd, ad = (rng.standard_normal(m) for _ in range(5))
    a = commanded_task_acceleration(e, v, b, 64.0, 16.0)
    assert np.allclose(a, 16 * (-v) + 64 * e - b, rtol=1e-14, atol=1e-12)
    a = commanded_task_acceleration(e, v, b, 64 * np.eye(m), 16 * np.eye(m), vd, ad)
    assert np.allclose(a, ad + 16 * (vd - v) + 64 * e - b, rtol=1e-14, atol=1e-12)
    KP = np.diag(rng.uniform(1, 100, m))
    fast = commanded_task_acceleration(e, v, b, KP, 16 * np.eye(m), vd, ad, check=False)
    slow = commanded_task_acceleration(e, v, b, np.diag(KP), 16.0, vd, ad)
    assert np.allclose(fast, slow, rtol=1e-14, atol=1e-12)


def test_commanded_task_acceleration_errors():
    z = np.zeros(3)
    with pytest.raises(ValueError, match="task_velocity"):
        commanded_task_acceleration(z, np.zeros(4), z, 64.0, 16.0)
    with pytest.raises(ValueError, match="jdot_v"):
        commanded_task_acceleration(z, z, np.zeros(2), 64.0, 16.0)
    with pytest.raises(ValueError, match="K_P"):
        commanded_task_acceleration(z, z, z, np.diag([1.0, -1.0, 1.0]), 16.0)
    with pytest.raises(ValueError, match="K_P"):
        commanded_task_acceleration(z, z, z, np.array([[1.0, 2.0, 0], [0, 1, 0], [0, 0, 1]]), 16.0)
    with pytest.raises(ValueError, match="K_D"):
        commanded_task_acceleration(z, z, z, 64.0, 0.0)
    with pytest.raises(ValueError, match="desired_velocity"):
        commanded_task_acceleration(z, z, z, 64.0, 16.0, desired_velocity=np.zeros(2))
    with pytest.raises(ValueError, match="desired_acceleration"):
        commanded_task_acceleration(z, z, z, 64.0, 16.0, desired_acceleration=[np.nan] * 3)


def test_kernel_argument_errors(rng):
    J = rng.standard_normal((3, 5))
    with pytest.raises(ValueError, match="a_star"):
        darac_acceleration(J, np.zeros(5), 0.01)
    with pytest.raises(ValueError, match="a_star"):
        rac_acceleration(J, np.zeros(2))
    with pytest.raises(ValueError, match="a_star"):
        drrac_acceleration(J, np.zeros(5), np.zeros(5), DT, 0.01)
    with pytest.raises(ValueError, match="qdot"):
        drrac_acceleration(J, np.zeros(3), np.zeros(3), DT, 0.01)
    for bad_dt in (0.0, -DT, math.inf, math.nan):
        with pytest.raises(ValueError, match="dt"):
            drrac_acceleration(J, np.zeros(3), np.zeros(5), bad_dt, 0.01)
        with pytest.raises(ValueError, match="dt"):
            drrac_correction(J, np.zeros(5), bad_dt, 0.01)
    with pytest.raises(ValueError, match="rho"):
        darac_acceleration(J, np.zeros(3), -0.1)
    with pytest.raises(ValueError, match="rho_r"):
        drrac_acceleration(J, np.zeros(3), np.zeros(5), DT, -0.1)
    with pytest.raises(ValueError, match="rho"):
        dls_inverse(J, math.nan)
    with pytest.raises(ValueError, match="J"):
        dls_inverse(np.zeros(3), 0.1)
    with pytest.raises(ValueError, match="J"):
        smallest_singular_value([[1.0, math.inf]])


# ------------------------------------------------------------------ damping


def test_gaussian_shoulder_eq26():
    d = GaussianShoulderDamping()
    assert d.threshold == 0.02 and d.width == pytest.approx(1250.0)
    for s in (0.0, 1e-9, 0.01, 0.019999):
        assert d(s) == 0.02
    assert d(0.02) == pytest.approx(0.02, rel=1e-15)
    assert d(0.02 + 1e-9) == pytest.approx(0.02, rel=1e-12)  # continuous at the edge
    assert d(0.03) == pytest.approx(0.02 * math.exp(-1250 * 0.01**2), rel=1e-14)
    assert d(1.0) < 1e-200
    grid = np.linspace(0.0, 0.2, 2001)
    vals = np.array([d(s) for s in grid])
    assert np.all(np.diff(vals) <= 0.0)
    assert np.all(vals >= 0.0) and vals.max() == 0.02


def test_gaussian_non_piecewise_reading():
    d = GaussianShoulderDamping(piecewise=False)
    assert d(0.0) == 0.02
    assert d(0.03) == pytest.approx(0.02 * math.exp(-1250 * 0.03**2), rel=1e-14)
    assert d(d.threshold) == pytest.approx(0.02 * math.exp(-0.5), rel=1e-14)
    vals = np.array([d(s) for s in np.linspace(0, 0.2, 501)])
    assert np.all(np.diff(vals) <= 0.0)


def test_gaussian_custom_parameters_and_registry():
    d = GaussianShoulderDamping(rho_max=0.05, sigma_0=0.1, width=10.0)
    assert d.threshold == 0.1
    assert d(0.05) == 0.05
    assert d(0.3) == pytest.approx(0.05 * math.exp(-10 * 0.2**2))
    assert GaussianShoulderDamping(sigma_0=0.1).width == pytest.approx(50.0)
    assert DAMPING_SCHEDULES["wu_lin_eq26"] is GaussianShoulderDamping
    assert DAMPING_SCHEDULES["constant"] is ConstantDamping
    assert DAMPING_SCHEDULES["wu_lin_eq26"]() == GaussianShoulderDamping(0.02, 0.02)
    assert "piecewise=True" in repr(d)


def test_constant_damping():
    c = ConstantDamping(0.05)
    assert c(0.0) == c(1.0) == 0.05
    assert c.threshold == 0.0
    assert ConstantDamping(0.0)(0.3) == 0.0
    assert ConstantDamping(0.01, threshold=0.02).threshold == 0.02


@pytest.mark.parametrize(
    "factory, name",
    [
        (lambda: GaussianShoulderDamping(rho_max=0.0), "rho_max"),
        (lambda: GaussianShoulderDamping(rho_max=-1.0), "rho_max"),
        (lambda: GaussianShoulderDamping(sigma_0=math.nan), "sigma_0"),
        (lambda: GaussianShoulderDamping(sigma_0=0.0), "sigma_0"),
        (lambda: GaussianShoulderDamping(width=math.inf), "width"),
        (lambda: GaussianShoulderDamping(width=-2.0), "width"),
        (lambda: GaussianShoulderDamping(piecewise="yes"), "piecewise"),
        (lambda: ConstantDamping(-0.01), "rho"),
        (lambda: ConstantDamping(math.inf), "rho"),
        (lambda: ConstantDamping("a"), "rho"),
        (lambda: ConstantDamping(0.01, threshold=-1.0), "threshold"),
    ],
)
def test_damping_invalid_parameters(factory, name):
    with pytest.raises(ValueError, match=rf"^{name}:"):
        factory()


def test_resolve_acceleration_on_damping_plateau(rng):
    """Near a singularity (σ_min < 0.02) the schedule saturates: ρ = ρ_r = 0.02."""
    Q1, _ = np.linalg.qr(rng.standard_normal((6, 6)))
    Q2, _ = np.linalg.qr(rng.standard_normal((7, 7)))
    S = np.zeros((6, 7))
    S[np.arange(6), np.arange(6)] = [2.0, 1.5, 1.0, 0.7, 0.3, 0.005]
    J = Q1 @ S @ Q2.T
    a = rng.standard_normal(6)
    qdot = rng.standard_normal(7)
    sched = GaussianShoulderDamping()
    r = resolve_acceleration("drrac", J, a, qdot, DT, sched)
    assert r.sigma_min == pytest.approx(0.005, rel=1e-9)
    assert r.sigma_min < sched.threshold and r.rho == 0.02
    assert rel_err(r.qdd_star, drrac_eq23(J, a, qdot, DT, 0.02)) < 1e-9
    r = resolve_acceleration("darac", J, a, damping=sched)
    assert r.rho == 0.02
    assert rel_err(r.qdd_star, normal_eq_solution(J, a, 0.02)) < 1e-9
