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

``max_examples`` per test: 20 where each example is a direct BVP solve (or two), more for the
cheap algebraic identities.
"""
import math

import numpy as np
from hypothesis import given, settings, strategies as st

from rftbench.linear.theory import (LinearPeriodicSolution, mean_speed_modal, modal_coefficients,
                                    work_modal)
from rftbench.eigen import derivative_matrix, eigenvalues, gauss_legendre, psi_matrix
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


@settings(max_examples=20)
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


def _speed_terms(a, b, omega, gamma):
    r"""The two parts of eq. ``swim_speed2`` for one harmonic, summed here from the rates and
    :math:`B_{k\ell}=\int\psi_k\psi_\ell'` (not through ``quadratic_forms``):
    :math:`\frac\gamma2\sum_{k\ell}r_kB_{k\ell}(a_ka_\ell+b_kb_\ell)` and the
    :math:`\lambda_k/(\omega m)` term :math:`\frac\gamma2\sum_{k\ell}r_k\frac{\lambda_k}{\omega}
    B_{k\ell}(a_kb_\ell-b_ka_\ell)`, :math:`r_k=\omega^2/(\omega^2+\lambda_k^2)`."""
    k = a.size
    lam = eigenvalues(k)
    r = omega**2 / (omega**2 + lam**2)
    B = derivative_matrix(k)
    sym = 0.5 * gamma * sum(r[i] * B[i, j] * (a[i] * a[j] + b[i] * b[j])
                            for i in range(k) for j in range(k))
    lam_term = 0.5 * gamma * sum(r[i] * lam[i] / omega * B[i, j] * (a[i] * b[j] - b[i] * a[j])
                                 for i in range(k) for j in range(k))
    return sym, lam_term


@settings(max_examples=25)
@given(coeff_arrays(1, 8), coef, st.sampled_from(["F1=0", "F2=0", "F1=F2", "F1=-F2", "any"]))
def test_lambda_term_and_mean_speed(ab, c, rule):
    """obs:obs (3): F1 = 0, F2 = 0 or F1 = +-F2 kill the lambda_k/(omega m) term of
    swim_speed2.  Checked on the mean speed itself: the direct BVP solve
    (``LinearPeriodicSolution``, no modal sums) of the eigenmode forcing equals the symmetric
    part alone under each rule, and the sum of both parts for independent F1, F2 (``any``),
    where the lambda term is not small (``test_lambda_term_is_not_negligible``)."""
    a, b = (np.asarray(x)[0] for x in ab)
    a, b = {"F1=0": (0 * a, b), "F2=0": (a, 0 * b), "F1=F2": (a, a), "F1=-F2": (a, -a),
            "any": (a, c * b)}[rule]
    sym, lam_term = _speed_terms(a, b, TWO_PI, 1.0)
    U = LinearPeriodicSolution(eigenmode_forcing(a[None], b[None], TWO_PI)).mean_speed
    scale = 1e-12 * (1 + np.sum(a**2 + b**2))
    if rule != "any":
        assert abs(lam_term) <= scale
    assert abs(U - (sym + lam_term)) <= 10 * scale, (U, sym, lam_term)
    assert abs(mean_speed_modal(a[None], b[None], TWO_PI, 1.0) - U) <= 10 * scale


def test_lambda_term_is_not_negligible():
    """The check above can fail: for psi_1, psi_2 in quadrature (a = e_1, b = e_2) the lambda
    term is the whole mean speed (measured -0.02373 vs a symmetric part of 4e-21; the direct
    solve agrees to 1.5e-16)."""
    a, b = np.eye(8)[0], np.eye(8)[1]
    sym, lam_term = _speed_terms(a, b, TWO_PI, 1.0)
    U = LinearPeriodicSolution(eigenmode_forcing(a[None], b[None], TWO_PI)).mean_speed
    assert abs(lam_term) > 1e6 * abs(U - sym - lam_term) and abs(lam_term) > 1e-3, (U, sym, lam_term)


@settings(max_examples=20)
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


@settings(max_examples=20)
@given(profiles, profiles, st.floats(0.01, 10.0))
def test_quadratic_scaling_in_amplitude(F1, F2, eps):
    f = two_mode(F1, F2, normalize=True)
    sol, big = LinearPeriodicSolution(f), LinearPeriodicSolution(f.scaled(eps))
    # round-off scale of the quadratures: the integrals of |integrand| (cancellation-free)
    su, sw = _abs_integrals(sol)
    assert abs(big.mean_speed - eps**2 * sol.mean_speed) <= 1e-12 * eps**2 * su + 1e-300
    assert abs(big.work - eps**2 * sol.work) <= 1e-12 * eps**2 * sw + 1e-300


@settings(max_examples=15)
@given(coeff_arrays())
def test_work_modal_equals_direct_solve(ab):
    r"""eq. ``work``: the closed-form modal work equals the direct solve's
    :math:`-\int\langle\dot\kappa_0\bar\kappa\rangle` (an independent computation, not
    non-negative by construction) for eigenmode forcings, exact in the modal basis."""
    a, b = ab
    W = work_modal(a, b, TWO_PI)
    direct = LinearPeriodicSolution(eigenmode_forcing(a, b, TWO_PI)).work
    assert abs(W - direct) <= 1e-11 * (1 + W), (W, direct)


@settings(max_examples=15)
@given(profiles, profiles, st.floats(0.1, 10.0))
def test_work_positive_for_forcings_outside_the_modal_basis(F1, F2, eps):
    r"""On profiles that are not finite eigenmode sums (cosines, sines, polynomials: every mode
    excited), the direct solve's work is positive, and it is the limit of the modal work of the
    forcing's projection (k_max = 60: the truncated sum is a lower bound, the tail
    :math:`\sum_{k>60}\lambda_kr_k(a_k^2+b_k^2)/2` being non-negative)."""
    f = two_mode(F1, F2, normalize=True).scaled(eps)
    W = LinearPeriodicSolution(f).work
    a, b, _ = modal_coefficients(f, 60, m_max=1)
    W60 = work_modal(a, b, f.omega)
    assert W > 0.0
    assert W60 <= W * (1 + 1e-9) and W60 >= 0.5 * W, (W60, W)


@settings(max_examples=20)
@given(profiles, profiles, st.floats(-3.0, 3.0))
def test_time_shift_invariance(F1, F2, c):
    f = two_mode(F1, F2, normalize=True)
    sol, sh = LinearPeriodicSolution(f), LinearPeriodicSolution(f.time_shifted(c))
    assert abs(sh.mean_speed - sol.mean_speed) < _tol(sol.mean_speed, atol=1e-15)
    assert abs(sh.work - sol.work) < _tol(sol.work, atol=1e-15)
    # and the speed history is shifted: U_c(t) = U(t + c)
    t = np.linspace(0, 1, 5)
    np.testing.assert_allclose(sh.speed(t), sol.speed(t + c), atol=1e-13)


@settings(max_examples=60)
@given(st.integers(1, 100), st.integers(1, 100))
def test_orthonormality_random_pairs(k, l):
    s, w = gauss_legendre(4 * 100 + 96)
    P = psi_matrix(max(k, l), s)
    ip = w @ (P[:, k - 1] * P[:, l - 1])
    assert abs(ip - (1.0 if k == l else 0.0)) < 1e-12


@settings(max_examples=30)
@given(coeff_arrays(2, 5))
def test_modal_projection_recovers_eigen_coefficients(ab):
    a, b = ab
    f = eigenmode_forcing(a, b, TWO_PI)
    a2, b2, tr = modal_coefficients(f, 5, m_max=2)
    np.testing.assert_allclose(a2, a, atol=1e-12)
    np.testing.assert_allclose(b2, b, atol=1e-12)
    assert np.all(tr < 1e-11)
