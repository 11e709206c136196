"""Sharper tests of :mod:`rftbench.linear` (issue 13, section 1: mutants the other tests let
survive).  Expected values are closed forms in the orthonormal eigenbasis :math:`\\psi_k`."""
from __future__ import annotations

import math

import numpy as np
import pytest

from rftbench.linear.theory import (LinearPeriodicSolution, linear_summary, mean_speed_modal,
                                    modal_coefficients, project, quadratic_forms, speed_modal,
                                    work_modal)
from rftbench.model import Eigenmode, Forcing, Harmonic, Params, ZERO, eigenmode_forcing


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


def _summary_forcing(K):
    r""":math:`A_1=\psi_1+0.5\psi_{K+1}`, :math:`B_1=0.3\psi_{K+2}` at :math:`\omega=\pi`
    (period 2, so a displacement per period is not the speed)."""
    return Forcing((Harmonic(1, Eigenmode(1) + 0.5 * Eigenmode(K + 1), 0.3 * Eigenmode(K + 2)),),
                   math.pi)


def test_linear_summary_fields_from_their_definitions():
    r"""Every field of :func:`linear_summary` against the function it is documented to come
    from, at :math:`\gamma=0.7` (the direct solution gets the same :math:`\gamma`), period 2,
    a known projection tail (:math:`\sqrt{0.5^2+0.3^2}`) and :math:`k_{max}=6`."""
    K, gamma = 6, 0.7
    f = _summary_forcing(K)
    out = linear_summary(f, Params(gamma=gamma), K)
    a, b, _ = modal_coefficients(f, K)
    direct = LinearPeriodicSolution(f, gamma)
    U_k, W_k = mean_speed_modal(a, b, f.omega, gamma), work_modal(a, b, f.omega)
    assert set(out) == {"k_max", "m_max", "mean_speed", "work", "mean_speed_converged",
                        "work_converged", "truncation_error", "work_truncation_error",
                        "projection_truncation_error", "displacement_per_period", "a", "b",
                        "n_cheb", "method"}
    assert (out["k_max"], out["m_max"], out["n_cheb"]) == (K, 1, 96)
    assert out["mean_speed"] == U_k and out["work"] == W_k
    assert out["mean_speed_converged"] == pytest.approx(direct.mean_speed, rel=1e-13)
    assert out["work_converged"] == pytest.approx(direct.work, rel=1e-13)
    assert out["truncation_error"] == pytest.approx(abs(U_k - direct.mean_speed), rel=1e-9)
    assert out["work_truncation_error"] == pytest.approx(abs(W_k - direct.work), rel=1e-9)
    assert 0 < out["work_truncation_error"] < 0.5 * direct.work   # |W_k - W|, not W_k + W
    assert out["projection_truncation_error"] == pytest.approx(math.hypot(0.5, 0.3), rel=1e-10)
    assert out["displacement_per_period"] == pytest.approx(2.0 * direct.mean_speed, rel=1e-13)
    assert out["a"] == a.tolist() and out["b"] == b.tolist()
    assert out["method"] == ("modal sum eq. swim_speed2/work at k_max; converged value by "
                             "Chebyshev BVP")
    # gamma enters U only (eq. swim_speed1), linearly
    out1 = linear_summary(f, Params(gamma=1.0), K)
    assert out["mean_speed_converged"] == pytest.approx(0.7 * out1["mean_speed_converged"],
                                                        rel=1e-12)
    assert out["work_converged"] == pytest.approx(out1["work_converged"], rel=1e-13)


def test_linear_summary_default_kmax_and_zero_forcing():
    """The default truncation is k_max = 12; no harmonic gives exact zeros (not a stand-in)."""
    assert linear_summary(_summary_forcing(12), Params())["k_max"] == 12
    out = linear_summary(Forcing((), 3.0), Params(), 5)
    assert (out["m_max"], out["mean_speed"], out["work"]) == (0, 0.0, 0.0)
    assert out["truncation_error"] == 0.0 and out["projection_truncation_error"] == 0.0


def _two_harmonics():
    r"""Harmonics m = 1 and m = 2 in the span of :math:`\psi_1..\psi_3` (the modal sums are
    then exact at :math:`k_{max}=3`)."""
    return Forcing((Harmonic(1, Eigenmode(1), 0.4 * Eigenmode(2)),
                    Harmonic(2, 0.5 * Eigenmode(3), -0.7 * Eigenmode(1))), 2 * math.pi)


def test_speed_history_of_two_harmonics_modal_equals_direct():
    r"""U(t) (eq. ``swim_speed1``) with two harmonics, each at its own frequency
    :math:`\omega m` and both summed: the modal history at :math:`k_{max}=3` equals the direct
    Chebyshev solve to 1e-12 of its scale (the cross terms m = 1, 2 oscillate at
    :math:`\omega` and :math:`3\omega`, so one harmonic alone, or m -> 1/m, differs at O(1))."""
    f = _two_harmonics()
    t = np.linspace(0.0, 1.0, 13)
    direct = LinearPeriodicSolution(f, 0.8).speed(t)
    modal = speed_modal(f, 0.8, 3, t)
    np.testing.assert_allclose(modal, direct, rtol=0, atol=1e-12 * np.max(np.abs(direct)))
    single = speed_modal(Forcing(f.harmonics[:1], f.omega), 0.8, 3, t)
    assert np.max(np.abs(single - direct)) > 0.05 * np.max(np.abs(direct))


def test_speed_history_at_integer_times_is_not_truncated():
    """Times given as integers (t = 1, 2 at omega = 1) give the float history: the output
    array is float, not the integer dtype of t (whose accumulation would truncate |U| < 1
    to 0)."""
    f = Forcing(_two_harmonics().harmonics, 1.0)
    u_int = speed_modal(f, 1.0, 3, [1, 2])
    u_flt = speed_modal(f, 1.0, 3, [1.0, 2.0])
    assert u_int.dtype == np.float64
    np.testing.assert_allclose(u_int, u_flt, rtol=1e-14)
    assert np.min(np.abs(u_flt)) > 1e-3


def test_kappa_bar_shape_is_the_broadcast_of_s_and_t_even_without_harmonics():
    """With no harmonic the lag is identically zero, with the broadcast shape of (s, t) (the
    same shape as with harmonics: a caller's array arithmetic must not depend on the forcing)."""
    s, t = np.linspace(0.0, 1.0, 5), np.array([[0.1], [0.2], [0.3]])
    for f in (Forcing((), 2 * math.pi), _two_harmonics()):
        sol = LinearPeriodicSolution(f)
        assert sol.kappa_bar(s, 0.3).shape == (5,)
        assert sol.kappa_bar(0.5, t[:, 0]).shape == (3,)
        assert sol.kappa_bar(s, t, deriv=1).shape == (3, 5)
    assert np.all(LinearPeriodicSolution(Forcing((), 2 * math.pi)).kappa_bar(s, t) == 0.0)


def test_quadratic_forms_reproduce_the_modal_sums():
    r"""``quadratic_forms`` (the matrices the linear optimisation uses) for random
    coefficients, m_max = 2, k_max = 5, :math:`\omega=3`, :math:`\gamma=0.6` (seed 3): the
    forcing :math:`\sum a_{m,k}\psi_k\cos+\dots` lies in the span of :math:`\psi_1..\psi_5`,
    so :math:`x^TQx` is its exact mean speed, checked against the direct Chebyshev solve
    (:math:`x^TQx` is ``mean_speed_modal`` by construction), and :math:`x^TDx` equals
    ``work_modal`` (an independent sum) and the direct work; Q symmetric, D diagonal, > 0."""
    rng = np.random.default_rng(3)
    a, b = rng.standard_normal((2, 5)), rng.standard_normal((2, 5))
    Q, D = quadratic_forms(2, 5, 3.0, 0.6)
    x = np.concatenate([a.ravel(), b.ravel()])
    direct = LinearPeriodicSolution(eigenmode_forcing(a, b, 3.0), 0.6)
    assert x @ Q @ x == pytest.approx(direct.mean_speed, rel=1e-10)
    assert x @ D @ x == pytest.approx(work_modal(a, b, 3.0), rel=1e-13)
    assert x @ D @ x == pytest.approx(direct.work, rel=1e-10)
    np.testing.assert_array_equal(Q, Q.T)
    assert np.all(np.diag(D) > 0) and np.count_nonzero(D - np.diag(np.diag(D))) == 0


def test_modal_coefficients_sum_same_m_harmonics_and_skip_only_those_above_m_max():
    r"""Two harmonics with m = 2 whose in-span parts differ (:math:`A=\psi_1` and
    :math:`A=0.5\psi_2`, :math:`B=\psi_3` and :math:`B=-\psi_3`) add their coefficients; with
    ``m_max = 2`` a harmonic m = 3 listed *first* is skipped and the ones after it still
    count."""
    K = 4
    f = Forcing((Harmonic(3, Eigenmode(4), ZERO), Harmonic(2, Eigenmode(1), Eigenmode(3)),
                 Harmonic(1, ZERO, 2.0 * Eigenmode(2)),
                 Harmonic(2, 0.5 * Eigenmode(2), -1.0 * Eigenmode(3))))
    a, b, tr = modal_coefficients(f, K, m_max=2)
    np.testing.assert_allclose(a, [[0, 0, 0, 0], [1, 0.5, 0, 0]], atol=1e-13)
    np.testing.assert_allclose(b, [[0, 2, 0, 0], [0, 0, 0, 0]], atol=1e-13)
    np.testing.assert_allclose(tr, 0.0, atol=1e-12)


def test_direct_solve_satisfies_its_collocation_equations_when_underresolved():
    r"""The Chebyshev solve (``_solve_bvp``) at a deliberately low degree, ``n_cheb = 8``, for
    :math:`\hat F=\psi_3+0.5i\,\psi_2`: the collocation solution satisfies
    :math:`\hat K''''+i\omega m\hat K=-i\omega m\hat F` at its n + 1 Gauss-Chebyshev nodes
    and :math:`\hat K=\hat K'=0` at both ends to round-off (1e-9 of the largest term and 1e-12
    of max|K|; measured 1.0e-15 and 2.5e-13), although it is 1e-3 (relative) off the converged
    lag (every coefficient counts: a dropped or an added one breaks the equations)."""
    from rftbench.linear.theory import _cheb_system

    f = Forcing((Harmonic(1, Eigenmode(3), 0.5 * Eigenmode(2)),), 2 * math.pi)
    sol = LinearPeriodicSolution(f, n_cheb=8)
    (h, wm, K), = sol.modes
    s = _cheb_system(8)[0]
    F = h.A(s) + 1j * h.B(s)
    res = K(s, 4) + 1j * wm * K(s) + 1j * wm * F
    scale = np.max(np.abs(K(s, 4)))
    assert np.max(np.abs(res)) <= 1e-9 * scale
    ends = np.array([K(0.0), K(1.0), K(0.0, 1), K(1.0, 1)])
    assert np.max(np.abs(ends)) <= 1e-12 * np.max(np.abs(K(s)))
    fine = LinearPeriodicSolution(f).modes[0][2]
    assert np.max(np.abs(fine(s) - K(s))) > 1e-6 * np.max(np.abs(fine(s)))
