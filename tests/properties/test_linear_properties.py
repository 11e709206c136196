"""Property-based tests of the linear theory (obs:obs, symmetries, scaling, positivity).

Forcings are random eigenmode combinations (exact in the modal basis) or random two-mode
trigonometric/polynomial profiles.  Derivations of the expected behaviour:

* Reflection :math:`s\\mapsto1-s`: :math:`\\psi_k(1-s)=(-1)^{k+1}\\psi_k(s)`, so
  :math:`a_k\\mapsto(-1)^{k+1}a_k`; only pairs of opposite parity enter
  :math:`\\int\\psi_k\\psi_\\ell'` (eq. ``vanish_int``), each picking up a factor -1: the mean
  speed reverses, :math:`\\langle U\\rangle\\mapsto-\\langle U\\rangle`, and :math:`W` is unchanged.
* Time shift: a shift rotates each harmonic's (A, B) pair; :math:`\\langle U\\rangle`, :math:`W`
  are time averages, hence unchanged.
* Amplitude: :math:`\\langle U\\rangle` and :math:`W` are quadratic forms in the forcing.
"""
import math

import numpy as np
from hypothesis import given, strategies as st

from rftbench.linear.theory import (LinearPeriodicSolution, mean_speed_modal, modal_coefficients,
                                    quadratic_forms, work_modal)
from rftbench.eigen import mass_matrix, psi_matrix, gauss_legendre
from rftbench.model import Cos, Poly, Sin, eigenmode_forcing, two_mode

TWO_PI = 2 * math.pi
coef = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)


def coeff_arrays(m_max=2, k_max=6):
    return st.tuples(st.lists(coef, min_size=m_max * k_max, max_size=m_max * k_max),
                     st.lists(coef, min_size=m_max * k_max, max_size=m_max * k_max)).map(
        lambda ab: (np.reshape(ab[0], (m_max, k_max)), np.reshape(ab[1], (m_max, k_max))))


profiles = st.one_of(
    st.builds(lambda q: Cos(q * math.pi), st.integers(1, 6)),
    st.builds(lambda q: Sin(q * math.pi), st.integers(1, 6)),
    st.builds(lambda c: Poly(tuple(c)), st.lists(coef, min_size=1, max_size=4)),
)


def _tol(x, rtol=1e-9, atol=1e-14):
    return atol + rtol * abs(x)


@given(coeff_arrays(), st.sampled_from(["even", "odd"]))
def test_parity_rule(ab, parity):
    """obs:obs (2): both profiles even (odd k) or both odd (even k) about 1/2 => <U> = 0."""
    a, b = ab
    k = np.arange(1, a.shape[1] + 1)
    keep = (k % 2 == 1) if parity == "even" else (k % 2 == 0)
    a, b = a * keep, b * keep
    U = mean_speed_modal(a, b, TWO_PI, 1.0)
    assert abs(U) < 1e-14 * (1 + np.sum(a**2 + b**2))
    f = eigenmode_forcing(a, b, TWO_PI)
    assert abs(LinearPeriodicSolution(f).mean_speed) < 1e-13 * (1 + np.sum(a**2 + b**2))


@given(coeff_arrays(1, 8), st.sampled_from(["F1=0", "F2=0", "F1=F2", "F1=-F2"]))
def test_antisymmetric_term_vanishes(ab, rule):
    """obs:obs (3): F1 = 0, F2 = 0 or F1 = +-F2 kill the lambda_k/(omega m) term of swim_speed2."""
    a, _ = ab
    b = {"F1=0": a, "F2=0": np.zeros_like(a), "F1=F2": a, "F1=-F2": -a}[rule]
    if rule == "F1=0":
        a = np.zeros_like(a)
    Q, _ = quadratic_forms(1, a.shape[1], TWO_PI, 1.0)
    n = a.size
    x = np.concatenate([a.ravel(), b.ravel()])
    # the antisymmetric (a, b) block of Q carries the lambda/(omega m) term
    cross = x[:n] @ Q[:n, n:] @ x[n:] + x[n:] @ Q[n:, :n] @ x[:n]
    assert abs(cross) < 1e-13 * (1 + x @ x)


@given(coeff_arrays())
def test_reflection_reverses_speed_and_keeps_work(ab):
    a, b = ab
    f = eigenmode_forcing(a, b, TWO_PI)
    sol, ref = LinearPeriodicSolution(f), LinearPeriodicSolution(f.reflected())
    assert abs(ref.mean_speed + sol.mean_speed) < _tol(sol.mean_speed, atol=1e-14)
    assert abs(ref.work - sol.work) < _tol(sol.work)


def _abs_integrals(sol):
    """gamma/2 sum_m int |F_m'| |K_m| ds and 1/2 sum_m omega m int |F_m| |K_m| ds."""
    su = sw = 0.0
    for wm, s, w, Fh, Fh_s, K in sol._integrals():
        su += 0.5 * sol.gamma * (w @ (np.abs(Fh_s) * np.abs(K)))
        sw += 0.5 * wm * (w @ (np.abs(Fh) * np.abs(K)))
    return su, sw


@given(profiles, profiles, st.floats(0.01, 10.0))
def test_quadratic_scaling_in_amplitude(F1, F2, eps):
    f = two_mode(F1, F2, normalize=True)
    sol, big = LinearPeriodicSolution(f), LinearPeriodicSolution(f.scaled(eps))
    # round-off scale of the quadratures: the integrals of |integrand| (cancellation-free)
    su, sw = _abs_integrals(sol)
    assert abs(big.mean_speed - eps**2 * sol.mean_speed) <= 1e-12 * eps**2 * su + 1e-300
    assert abs(big.work - eps**2 * sol.work) <= 1e-12 * eps**2 * sw + 1e-300


@given(coeff_arrays())
def test_work_nonnegative_zero_only_for_zero_forcing(ab):
    a, b = ab
    W = work_modal(a, b, TWO_PI)
    total = np.sum(a**2 + b**2)
    assert W >= 0.0
    if total > 1e-12:
        assert W > 0.0
    assert work_modal(np.zeros_like(a), np.zeros_like(b), TWO_PI) == 0.0
    f = eigenmode_forcing(a, b, TWO_PI)
    assert LinearPeriodicSolution(f).work >= -1e-16


@given(profiles, profiles, st.floats(-3.0, 3.0))
def test_time_shift_invariance(F1, F2, c):
    f = two_mode(F1, F2, normalize=True)
    sol, sh = LinearPeriodicSolution(f), LinearPeriodicSolution(f.time_shifted(c))
    assert abs(sh.mean_speed - sol.mean_speed) < _tol(sol.mean_speed, atol=1e-15)
    assert abs(sh.work - sol.work) < _tol(sol.work, atol=1e-15)
    # and the speed history is shifted: U_c(t) = U(t + c)
    t = np.linspace(0, 1, 5)
    np.testing.assert_allclose(sh.speed(t), sol.speed(t + c), atol=1e-13)


@given(st.integers(1, 100), st.integers(1, 100))
def test_orthonormality_random_pairs(k, l):
    s, w = gauss_legendre(4 * 100 + 96)
    P = psi_matrix(max(k, l), s)
    ip = w @ (P[:, k - 1] * P[:, l - 1])
    assert abs(ip - (1.0 if k == l else 0.0)) < 1e-12


@given(coeff_arrays(2, 5))
def test_modal_projection_recovers_eigen_coefficients(ab):
    a, b = ab
    f = eigenmode_forcing(a, b, TWO_PI)
    a2, b2, tr = modal_coefficients(f, 5, m_max=2)
    np.testing.assert_allclose(a2, a, atol=1e-12)
    np.testing.assert_allclose(b2, b, atol=1e-12)
    assert np.all(tr < 1e-11)
