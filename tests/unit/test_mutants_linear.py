"""Sharper tests of :mod:`rftbench.linear` (issue 13, section 1: mutants the other tests let
survive).  Expected values are closed forms in the orthonormal eigenbasis :math:`\\psi_k`."""
from __future__ import annotations

import math

import numpy as np
import pytest

from rftbench.linear.theory import modal_coefficients, project
from rftbench.model import Eigenmode, Forcing, Harmonic, ZERO


def test_truncation_error_of_a_known_tail():
    r""":math:`A_1=\psi_1+0.5\psi_{K+1}`, :math:`B_1=0.3\psi_{K+2}` projected on
    :math:`\psi_1..\psi_K`: the :math:`L^2` truncation errors are exactly 0.5 and 0.3
    (orthonormality), and the coefficients are :math:`e_1` and 0."""
    K = 6
    A = Eigenmode(1) + 0.5 * Eigenmode(K + 1)
    B = 0.3 * Eigenmode(K + 2)
    p = project(A, K)
    assert p.truncation_error == pytest.approx(0.5, rel=1e-12)
    assert p.l2_norm == pytest.approx(math.hypot(1.0, 0.5), rel=1e-12)
    a, b, tr = modal_coefficients(Forcing((Harmonic(1, A, B),)), K)
    np.testing.assert_allclose(a, np.eye(1, K), atol=1e-13)
    np.testing.assert_allclose(b, 0.0, atol=1e-13)
    np.testing.assert_allclose(tr, [[0.5, 0.3]], rtol=1e-12)


def test_truncation_errors_of_two_harmonics_with_one_m_add_in_quadrature():
    """Two harmonics with the same m (a Forcing may hold both): coefficients add, truncation
    errors of the separate profiles add in quadrature (an upper bound, stated as the rule)."""
    K = 4
    h1 = Harmonic(2, 0.6 * Eigenmode(K + 1), ZERO)
    h2 = Harmonic(2, 0.8 * Eigenmode(K + 3) + Eigenmode(2), ZERO)
    a, b, tr = modal_coefficients(Forcing((h1, h2)), K)
    assert a.shape == (2, K)
    np.testing.assert_allclose(a[1], [0.0, 1.0, 0.0, 0.0], atol=1e-13)
    np.testing.assert_allclose(tr, [[0.0, 0.0], [1.0, 0.0]], atol=1e-12)
