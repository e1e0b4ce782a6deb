"""systems.common.linalg.solve_generic: LAPACK on the values, exact AutoDiffXd derivatives."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.math import inv

from systems.common.linalg import scalar_value, solve_generic, values
from systems.common.validation import ParameterError


def _autodiff_system(A, b):
    """A and b as AutoDiffXd with d/d(vec A (row-major), b) as the derivatives."""
    n = b.size
    z = InitializeAutoDiff(np.concatenate([A.reshape(-1), b])).reshape(-1)
    return z[:n * n].reshape(n, n), z[n * n:]


def _solve_of(z, n):
    return np.linalg.solve(z[:n * n].reshape(n, n), z[n * n:])


@pytest.mark.parametrize("n", [1, 3, 6])
def test_float_solve_is_numpy_solve(n):
    rng = np.random.default_rng(n)
    A, b = rng.normal(size=(n, n)) + 3.0 * np.eye(n), rng.normal(size=n)
    x = solve_generic(A, b)
    assert x.dtype == float
    np.testing.assert_array_equal(x, np.linalg.solve(A, b))


@pytest.mark.parametrize("n", [1, 3, 6])
def test_autodiff_solve_has_exact_derivatives(n):
    rng = np.random.default_rng(10 + n)
    A, b = rng.normal(size=(n, n)) + 3.0 * np.eye(n), rng.normal(size=n)
    A_ad, b_ad = _autodiff_system(A, b)
    x = solve_generic(A_ad, b_ad)
    assert x.dtype == object and x.shape == (n,)
    np.testing.assert_array_equal(ExtractValue(x).reshape(-1), np.linalg.solve(A, b))
    # analytic: dx/db = A⁻¹, dx/dA_ij = −A⁻¹ e_i x_j
    G = ExtractGradient(x)
    Ainv, xv = np.linalg.inv(A), np.linalg.solve(A, b)
    np.testing.assert_allclose(G[:, n * n:], Ainv, rtol=1e-12, atol=1e-12)
    dA = -np.einsum("ki,j->kij", Ainv, xv).reshape(n, n * n)
    np.testing.assert_allclose(G[:, :n * n], dA, rtol=1e-12, atol=1e-12)
    # and Drake's own AutoDiff inverse agrees
    np.testing.assert_allclose(ExtractGradient(inv(A_ad) @ b_ad), G, rtol=1e-9, atol=1e-12)
    # central differences
    z0, h = np.concatenate([A.reshape(-1), b]), 1e-6
    fd = np.column_stack([(_solve_of(z0 + h * e, n) - _solve_of(z0 - h * e, n)) / (2 * h)
                          for e in np.eye(z0.size)])
    np.testing.assert_allclose(G, fd, rtol=1e-6, atol=1e-7)


def test_mixed_float_and_autodiff_entries():
    A = np.array([[2.0, 1.0], [0.5, 3.0]])
    b = np.array([1.0, -1.0])
    A_ad = InitializeAutoDiff(A.reshape(-1)).reshape(2, 2)  # 4 derivatives
    A_mixed = A_ad.copy()
    A_mixed[0, 1] = 1.0  # a plain float among AutoDiffXd entries: zero derivatives
    x = solve_generic(A_mixed, b)
    G = ExtractGradient(x)
    assert G.shape == (2, 4)
    np.testing.assert_allclose(G[:, 1], 0.0, atol=0.0)  # d/dA_01 of a constant entry
    np.testing.assert_allclose(G, ExtractGradient(solve_generic(A_ad, b)) * [1, 0, 1, 1])
    # float A, AutoDiffXd b
    b_ad = np.array([AutoDiffXd(1.0, [1.0]), AutoDiffXd(-1.0, [0.0])], dtype=object)
    np.testing.assert_allclose(ExtractGradient(solve_generic(A, b_ad))[:, 0],
                               np.linalg.solve(A, [1.0, 0.0]))
    # no derivatives at all
    x0 = solve_generic(np.array([[AutoDiffXd(2.0)]], dtype=object), np.array([4.0]))
    assert x0.dtype == object and scalar_value(x0[0]) == 2.0
    assert x0[0].derivatives().size == 0


def test_bad_systems_raise_parameter_errors():
    with pytest.raises(ParameterError, match=r"^A: singular matrix$") as info:
        solve_generic(np.zeros((2, 2)), np.ones(2))
    assert info.value.parameter == "A"
    with pytest.raises(ParameterError, match=r"^A: expected a square matrix") as info:
        solve_generic(np.ones((2, 3)), np.ones(2))
    with pytest.raises(ParameterError, match=r"^b: expected 2 values to match A, got 3$"):
        solve_generic(np.eye(2), np.ones(3))


def test_values_of_float_and_autodiff_arrays():
    a = np.array([[AutoDiffXd(1.0, [1.0]), 2.0]], dtype=object)
    np.testing.assert_array_equal(values(a), [[1.0, 2.0]])
    assert values(a).dtype == float and values(a).shape == (1, 2)
    np.testing.assert_array_equal(values(np.arange(3)), [0.0, 1.0, 2.0])
    assert scalar_value(AutoDiffXd(1.5, [2.0])) == 1.5 and scalar_value(2) == 2.0


def test_singular_values_are_numpys():
    """Values-only LAPACK gesdd: the singular values numpy.linalg.svd computes (the same
    routine), descending, for square, wide, tall and rank-deficient matrices."""
    from systems.common.linalg import singular_values

    rng = np.random.default_rng(31)
    for shape in ((3, 3), (3, 6), (6, 2)):
        A = rng.normal(size=shape)
        s = singular_values(A)
        np.testing.assert_allclose(s, np.linalg.svd(A, compute_uv=False), rtol=1e-14)
        assert np.all(np.diff(s) <= 0)
    rank_one = np.outer([1.0, 2.0, 3.0], [4.0, 5.0])
    s = singular_values(rank_one)
    np.testing.assert_allclose(s, [np.sqrt(14.0 * 41.0), 0.0], atol=1e-12)
