"""Eigenpairs of L = d^4/ds^4 with clamped ends (eqs. eigenvals, L_efuns)."""
import math

import numpy as np
import pytest

from rftbench.eigen import (K_MAX_SUPPORTED, derivative_matrix, eigenvalues, gauss_legendre,
                            mass_matrix, psi, xi)

EPS = np.finfo(float).eps


def test_xi_solves_characteristic_equation_to_machine_precision():
    k = np.arange(1, 101)
    z = xi(k)
    # residual of cos(x) - sech(x), relative to the size of its derivative |sin x| ~ 1
    resid = np.cos(z) - 1.0 / np.cosh(z)
    assert np.all(np.abs(resid) <= 8 * EPS * z)
    # strictly increasing, one root per interval around (k + 1/2) pi
    assert np.all(np.diff(z) > 0)
    assert np.all(np.abs(z - (k + 0.5) * np.pi) < 0.02)


def test_paper_values_of_xi_and_lambda1():
    # eq. eigenvals prints xi_1 ~ 4.730, xi_2 ~ 7.853, xi_3 ~ 10.996; lambda_1 ~ 500
    np.testing.assert_allclose(xi([1, 2, 3]), [4.730, 7.853, 10.996], atol=5e-4)
    assert abs(eigenvalues(1)[0] - 500.0) < 1.0


def test_stable_form_equals_printed_form_where_printed_is_accurate():
    s = np.linspace(0, 1, 101)
    for k in range(1, 5):
        z = xi(k)
        printed = ((np.cos(z) - np.cosh(z)) * (np.cos(z * s) - np.cosh(z * s))
                   + (np.sin(z) + np.sinh(z)) * (np.sin(z * s) - np.sinh(z * s)))
        scale = np.cosh(z) - np.cos(z)
        # the printed form carries round-off of the cancelled terms ~ eps cosh(xi)^2 / scale
        np.testing.assert_allclose(printed / scale, psi(k, s), rtol=0,
                                   atol=50 * EPS * np.cosh(z) ** 2 / scale)


def test_printed_form_loses_accuracy_but_stable_form_does_not():
    # The printed formula cancels terms of size cosh(xi) ~ e^xi / 2: at k = 12 (xi ~ 39)
    # round-off of e^39 * eps ~ 1e1 swamps the O(1) function.
    k, s = 12, np.linspace(0, 1, 2001)
    z = xi(k)
    printed = ((np.cos(z) - np.cosh(z)) * (np.cos(z * s) - np.cosh(z * s))
               + (np.sin(z) + np.sinh(z)) * (np.sin(z * s) - np.sinh(z * s)))
    norm_printed = math.sqrt(np.trapezoid(printed**2, s))
    err_printed = np.max(np.abs(printed / norm_printed - psi(k, s)))
    assert err_printed > 1e-6
    assert np.max(np.abs(psi(k, s))) < 2.0


@pytest.mark.parametrize("k_max", [10, 100])
def test_orthonormality(k_max):
    """Full Gram matrices (measured max deviation from I: 1.2e-14, 2.2e-14)."""
    M = mass_matrix(k_max)
    assert np.max(np.abs(M - np.eye(k_max))) < 1e-12


def test_orthonormality_up_to_k_max_supported():
    """The modes at the top of the supported range, ``K_MAX_SUPPORTED`` = 2000, with low and
    middle ones (a subset: the full 2000 x 2000 Gram matrix takes 18 s; measured max deviation
    5.3e-13 there), on the Gauss rule that ``mass_matrix`` would use for k_max = 2000."""
    ks = [1, 2, 3, 999, 1000, K_MAX_SUPPORTED - 2, K_MAX_SUPPORTED - 1, K_MAX_SUPPORTED]
    s, w = gauss_legendre(4 * K_MAX_SUPPORTED + 96)
    P = np.stack([psi(k, s) for k in ks], axis=1)
    G = (P * w[:, None]).T @ P
    assert np.max(np.abs(G - np.eye(len(ks)))) < 1e-12, np.max(np.abs(G - np.eye(len(ks))))


def test_boundary_conditions_and_eigen_relation():
    s = np.array([0.0, 1.0])
    for k in (1, 2, 7, 30, 100):
        z = xi(k)
        # psi and psi_s vanish at both ends (relative to the scale xi^n of the n-th derivative)
        assert np.max(np.abs(psi(k, s))) < 1e-12
        assert np.max(np.abs(psi(k, s, 1))) / z < 1e-12
        # psi'''' = lambda psi at interior points
        x = np.linspace(0.05, 0.95, 19)
        np.testing.assert_allclose(psi(k, x, 4), z**4 * psi(k, x), atol=1e-11 * z**4)


def test_parity_about_midpoint():
    s = np.linspace(0, 1, 41)
    for k in range(1, 12):
        sign = 1.0 if k % 2 == 1 else -1.0   # odd k even about s = 1/2
        np.testing.assert_allclose(psi(k, 1 - s), sign * psi(k, s), atol=1e-12)


def test_derivative_matrix_antisymmetric_and_parity_selective():
    K = 30
    B = derivative_matrix(K)
    assert np.max(np.abs(B + B.T)) < 1e-11
    kk = np.arange(1, K + 1)
    same = (kk[:, None] % 2) == (kk[None, :] % 2)
    assert np.max(np.abs(B[same])) < 1e-11       # eq. vanish_int
    assert np.min(np.abs(B[~same])) > 1e-3


def test_derivative_matrix_against_independent_quadrature():
    # trapezoid on a fine grid (an independent quadrature), second order
    s = np.linspace(0, 1, 40001)
    for k, l in [(1, 2), (3, 8), (5, 2)]:
        ref = np.trapezoid(psi(k, s) * psi(l, s, 1), s)
        assert abs(derivative_matrix(10)[k - 1, l - 1] - ref) < 1e-7


def test_gauss_legendre_exactness():
    x, w = gauss_legendre(8)
    for p in range(16):
        assert abs(w @ x**p - 1.0 / (p + 1)) < 1e-15


@pytest.mark.parametrize("bad", [0, -1, 1.5, "3"])
def test_bad_mode_index(bad):
    with pytest.raises(ValueError):
        xi(bad)
