"""Linear swimming theory: modal sums vs direct BVP solve (eqs. coeffsCD, swim_speed1/2, work)."""
import math

import numpy as np
import pytest

from rftbench.cases import get_case
from rftbench.linear.theory import (LinearPeriodicSolution, coeffs_cd, linear_summary,
                                    mean_speed_modal, modal_coefficients, project, speed_modal,
                                    work_modal)
from rftbench.model import (Cos, Eigenmode, Params, Poly, Sin, eigenmode_forcing, two_mode,
                            travelling_wave)

TWO_PI = 2 * math.pi
GAMMA = 1.0


def _u_tol(value, rtol=1e-10, atol=1e-13):
    return atol + rtol * abs(value)


@pytest.mark.parametrize("case", ["1", "3", "6", "7"])
def test_speed_history_modal_vs_direct(case):
    """U(t) from the modal coefficients and from the Chebyshev BVP agree to 1e-10."""
    f = get_case(case).forcing
    t = np.linspace(0.0, 1.0, 9)
    direct = LinearPeriodicSolution(f, GAMMA).speed(t)
    modal = speed_modal(f, GAMMA, 400, t)
    scale = np.max(np.abs(direct)) + 1e-300
    err = np.max(np.abs(direct - modal))
    assert err <= 1e-10 * max(scale, 1e-3), (err, scale)


@pytest.mark.parametrize("case", ["3", "6", "7"])
def test_mean_speed_and_work_modal_sums_converge_to_direct(case):
    """The printed finite-mode sums (eqs. swim_speed2, work) converge to the direct values."""
    f = get_case(case).forcing
    sol = LinearPeriodicSolution(f, GAMMA)
    errs, Ks = [], (100, 200, 400, 800)
    for K in Ks:
        a, b, _ = modal_coefficients(f, K)
        errs.append(abs(mean_speed_modal(a, b, f.omega, GAMMA) - sol.mean_speed))
        assert abs(work_modal(a, b, f.omega) - sol.work) < 1e-6 * sol.work
    # Second-order algebraic convergence in K: the truncated expansion of F misses an O(1)
    # boundary layer of width 1/K, against which psi_k' ~ xi_k^2 s integrates to O(K^-2).
    slope = np.polyfit(np.log(Ks), np.log(errs), 1)[0]
    assert abs(slope - (-2.0)) < 0.15, (errs, slope)


def test_eigenmode_forcing_exact_solution():
    """For kappa0 = psi_k cos(wt) the lag is c psi_k with c, d of eq. coeffsCD."""
    a = np.zeros((1, 5)); b = np.zeros((1, 5))
    a[0, 2], b[0, 1] = 0.7, -0.4
    f = eigenmode_forcing(a, b, TWO_PI)
    c, d = coeffs_cd(a, b, TWO_PI)
    sol = LinearPeriodicSolution(f, GAMMA)
    s = np.linspace(0, 1, 33)
    for t in (0.0, 0.13, 0.5):
        expected = sum((c[0, k] * math.cos(TWO_PI * t) - d[0, k] * math.sin(TWO_PI * t))
                       * Eigenmode(k + 1)(s) for k in range(5))
        np.testing.assert_allclose(sol.kappa_bar(s, t), expected, atol=1e-13)
    # and the finite-mode sums are then exact
    assert abs(mean_speed_modal(a, b, TWO_PI, GAMMA) - sol.mean_speed) < 1e-15 + 1e-12 * abs(sol.mean_speed)
    assert abs(work_modal(a, b, TWO_PI) - sol.work) < 1e-12 * sol.work


def test_linear_pde_residual_of_direct_solution():
    """Independent check of the direct solve: residual of eq. theta_eqn2_2 by finite differences."""
    f = get_case("7").forcing
    sol = LinearPeriodicSolution(f, GAMMA)
    s = np.linspace(0.1, 0.9, 9)
    t, h = 0.3, 1e-4
    dkdt = (sol.kappa_bar(s, t + h) - sol.kappa_bar(s, t - h)) / (2 * h)
    resid = dkdt + sol.kappa_bar(s, t, 4) + f.kappa0_t(s, t)
    assert np.max(np.abs(resid)) < 1e-6 * np.max(np.abs(f.kappa0_t(s, t)))
    for end in (0.0, 1.0):
        assert abs(sol.kappa_bar(end, t)) < 1e-13
        assert abs(sol.kappa_bar(end, t, 1)) < 1e-12


def test_mean_speed_is_time_average_of_speed_history():
    f = get_case("6").forcing
    sol = LinearPeriodicSolution(f, GAMMA)
    t = np.linspace(0, 1, 64, endpoint=False)     # trapezoid is spectral for periodic U
    assert abs(np.mean(sol.speed(t)) - sol.mean_speed) < 1e-14


def test_travelling_wave_with_unit_wave_speed_has_U_equal_minus_gamma_W():
    """kappa0 = cos(2 pi (s - t)): (kappa0)_s = -kdot0, so U = -gamma W exactly (eq. swim_speed1)."""
    for gamma in (0.5, 1.0, 2.0):
        f = two_mode(Cos(TWO_PI), Sin(TWO_PI), normalize=True)          # = cos(2 pi (s - t))
        sol = LinearPeriodicSolution(f, gamma)
        assert abs(sol.mean_speed + gamma * sol.work) < 1e-14


def _closed_form_mean_speed(exps, poly, omega, gamma):
    r"""Linear :math:`\langle U\rangle` of a single-harmonic forcing in closed form (mpmath, 30
    digits), independent of the Chebyshev BVP and of the eigen-expansion.

    Parameters
    ----------
    exps : list of (complex, complex)
        ``(d, k)`` terms :math:`d e^{ks}` of the complex profile :math:`\hat F`, where
        :math:`\kappa_0=\mathrm{Re}(\hat F(s)e^{i\omega t})`, i.e. :math:`\hat F=F_1-iF_2`.
    poly : list of complex
        Polynomial part :math:`\sum_j p_js^j` of :math:`\hat F`, degree <= 3.
    omega, gamma : float

    Returns
    -------
    float

    Notes
    -----
    The periodic lag of eq. ``theta_eqn2_2`` is :math:`\bar\kappa=\mathrm{Re}(Ke^{i\omega t})`
    with :math:`K_{ssss}+i\omega K=-i\omega\hat F`, :math:`K=K_s=0` at both ends: particular part
    :math:`-i\omega d/(k^4+i\omega)\,e^{ks}` per exponential and :math:`-p(s)` for the
    polynomial (:math:`p_{ssss}=0`), plus :math:`\sum_jc_je^{r_js}`, :math:`r_j^4=-i\omega`, from
    the 4x4 boundary system.  Eq. ``swim_speed1`` averaged over a period:
    :math:`\langle U\rangle=-\frac\gamma2\mathrm{Re}\int_0^1\hat F_s\bar K\,ds` (``mp.quad``).
    """
    import mpmath as mp

    with mp.workdps(30):
        iw = 1j * mp.mpf(omega)
        part = [(-iw * d / (k ** 4 + iw), k) for d, k in exps]
        roots = [mp.root(-iw, 4, j) for j in range(4)]

        def k_part(s, m):                     # m-th derivative of the particular lag
            v = sum(c * k ** m * mp.exp(k * s) for c, k in part)
            return v - sum(p * mp.ff(j, m) * s ** (j - m) for j, p in enumerate(poly) if j >= m)

        ends = [(0, 0), (1, 0), (0, 1), (1, 1)]
        M = mp.matrix([[r ** m * mp.exp(r * s) for r in roots] for s, m in ends])
        cc = mp.lu_solve(M, mp.matrix([-k_part(s, m) for s, m in ends]))

        def lag(s):
            return k_part(s, 0) + sum(cc[j] * mp.exp(roots[j] * s) for j in range(4))

        def f_s(s):
            return (sum(d * k * mp.exp(k * s) for d, k in exps)
                    + sum(j * p * s ** (j - 1) for j, p in enumerate(poly) if j))

        return float(-gamma / 2 * mp.re(mp.quad(lambda s: f_s(s) * mp.conj(lag(s)), [0, 0.5, 1])))


def test_case_values_match_the_closed_form_lag():
    """Cases 3, 6, 7: the converged linear speed (direct Chebyshev BVP) equals the closed form of
    :func:`_closed_form_mean_speed` (measured 1.2e-12, 2e-14, 1.7e-14 relative; case 3 is a small
    speed, 1.4e-4, from cancellation).  The forcing's profiles are read from ``kappa0`` at
    t = 0 and T/4 and the transcription is checked at random (s, t) first."""
    p = Params()
    tp = 2j * math.pi
    rng = np.random.default_rng(1)
    for name in ("3", "6", "7"):
        f = get_case(name).forcing
        wt = f.omega * rng.random(8)
        s = rng.random(8)

        def F1(x):
            return float(f.kappa0(np.array([x]), 0.0)[0])

        def F2(x):
            return float(f.kappa0(np.array([x]), 0.25 * TWO_PI / f.omega)[0])

        if name == "3":           # F1 = F2 = a (cos + sin)(2 pi s)
            a = F1(0.0)
            exps, poly = [(a * (1 - 1j) ** 2 / 2, tp), (a, -tp)], []
            mine = a * (np.cos(TWO_PI * s) + np.sin(TWO_PI * s)) * (np.cos(wt) + np.sin(wt))
        elif name == "6":         # F1 = a cos(2 pi s), F2 = b sin(2 pi s)
            a, b = F1(0.0), F2(0.25)
            exps, poly = [((a - b) / 2, tp), ((a + b) / 2, -tp)], []
            mine = a * np.cos(TWO_PI * s) * np.cos(wt) + b * np.sin(TWO_PI * s) * np.sin(wt)
        else:                     # F1 = a s^2, F2 = b (s - 1)^2
            a, b = F1(1.0), F2(0.0)
            exps, poly = [], [-1j * b, 2j * b, a - 1j * b]
            mine = a * s**2 * np.cos(wt) + b * (s - 1)**2 * np.sin(wt)
        np.testing.assert_allclose(f.kappa0(s, wt / f.omega), mine, rtol=0, atol=1e-14)
        U = _closed_form_mean_speed(exps, poly, f.omega, p.gamma)
        got = linear_summary(f, p, 12)["mean_speed_converged"]
        assert abs(got - U) <= _u_tol(U, rtol=1e-11, atol=1e-15), (name, got, U)


def test_projection_truncation_error_decays_like_inverse_sqrt_k_for_nonclamped_profiles():
    errs = [project(Cos(TWO_PI), K).truncation_error for K in (25, 50, 100, 200)]
    slope = np.polyfit(np.log([25, 50, 100, 200]), np.log(errs), 1)[0]
    assert -0.6 < slope < -0.4
    # a clamped profile (finite eigen-combination) is represented exactly
    assert project(Eigenmode(3) + 2 * Eigenmode(6), 10).truncation_error < 1e-12


def test_summary_reports_truncation():
    d = linear_summary(get_case("6").forcing, Params(), 12)
    assert d["truncation_error"] == pytest.approx(abs(d["mean_speed"] - d["mean_speed_converged"]))
    assert d["projection_truncation_error"] > 0.1
    assert d["k_max"] == 12 and d["m_max"] == 1
