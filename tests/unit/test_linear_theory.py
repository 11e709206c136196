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


def test_case_values_are_stable():
    """Regression of our converged values (computed once, never from the paper)."""
    p = Params()
    got = {c: linear_summary(get_case(c).forcing, p, 12)["mean_speed_converged"]
           for c in ("3", "6", "7")}
    assert abs(got["6"] - (-0.017628875672471)) < 1e-12
    assert abs(got["7"] - 0.011841363270362) < 1e-12
    assert abs(got["3"] - 0.000144976259449) < 1e-12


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
