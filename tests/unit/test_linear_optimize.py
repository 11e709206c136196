"""The paper's linear optimal-forcing problems (eqs. ``optimization``, ``optimization2``).

IPOPT multistart vs closed forms, infeasibility of ``optimization2`` as printed, the two optima
used as cases 8 and 9, and input validation.
"""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from rftbench.cases import get_case
from rftbench.eigen import eigenvalues, psi_matrix
from rftbench.linear.optimize import (FEASIBILITY_TOL, MAX_NLP_MODES, _balanced_points, _J,
                                      _sign_fixed, closed_form_mean_speed, max_work_under_norms,
                                      norm_constrained_closed_form, norm_constrained_optima,
                                      parity_phase, solve_linear_optimum,
                                      work_and_norm_dual_bound, work_constrained_closed_form,
                                      work_range_under_norms)
from rftbench.linear.theory import (linear_summary, mean_speed_modal, modal_coefficients,
                                    quadratic_forms, work_modal)
from rftbench.model import Params

OMEGA = 2 * math.pi
#: relative agreement required between IPOPT's best start and the closed forms
RTOL = 1e-8


def rel_err(x, ref):
    return abs(x - ref) / abs(ref)


def stack(a, b):
    return np.concatenate([np.ravel(a), np.ravel(b)])


def work_only_minimum(m_max, k_max, work=1.0):
    """Smallest mean speed under :math:`c^TDc=w` by a route other than the library's: the
    smallest eigenvalue of :math:`D^{-1/2}QD^{-1/2}` (``numpy.linalg.eigvalsh`` on the
    symmetrically scaled forms; :func:`work_constrained_closed_form` solves the generalised
    problem with ``scipy.linalg.eigh(Q, D)``), times ``w``."""
    Q, D = quadratic_forms(m_max, k_max, OMEGA, 1.0)
    s = 1.0 / np.sqrt(np.diag(D))
    return work * np.linalg.eigvalsh(s[:, None] * Q * s[None, :])[0]


def lambda_1_mpmath():
    r""":math:`\lambda_1=\xi_1^4`, :math:`\cosh\xi_1\cos\xi_1=1` (eq. ``eigenvals``), by
    ``mpmath.findroot`` at 30 digits -- independent of :mod:`rftbench.eigen`."""
    import mpmath as mp

    with mp.workdps(30):
        return float(mp.findroot(lambda x: mp.cosh(x) * mp.cos(x) - 1, 4.73) ** 4)


# ------------------------------------------------------------------------------------------
# closed forms, independently recomputed
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("m_max,k_max,work", [(1, 12, 1.0), (3, 10, 1.0), (2, 6, 0.3)])
def test_work_only_closed_form_is_generalised_eigenvalue(m_max, k_max, work):
    cf = work_constrained_closed_form(m_max, k_max, work=work)
    assert rel_err(cf.mean_speed, work_only_minimum(m_max, k_max, work)) < 1e-12
    assert rel_err(work_modal(cf.a, cf.b, OMEGA), work) < 1e-12
    assert rel_err(mean_speed_modal(cf.a, cf.b, OMEGA, 1.0), cf.mean_speed) < 1e-12
    assert cf.multiplicity == 2


def test_norm_only_closed_form_attains_twice_lambda_min():
    Q, _ = quadratic_forms(1, 12, OMEGA, 1.0)
    lam = np.linalg.eigvalsh(Q)
    cf = norm_constrained_closed_form(1, 12)
    assert rel_err(cf.mean_speed, 2 * lam[0]) < 1e-14
    assert abs(np.sum(cf.a**2) - 1) < 1e-13 and abs(np.sum(cf.b**2) - 1) < 1e-13
    assert rel_err(mean_speed_modal(cf.a, cf.b, OMEGA, 1.0), 2 * lam[0]) < 1e-12
    # lambda_min is a double eigenvalue (J pair) well separated from the next one
    assert cf.multiplicity == 2 and cf.gap > 0.5 * abs(lam[0])


@pytest.mark.parametrize("m_max,k_max", [(1, 12), (2, 5)])
def test_quarter_period_shift_commutes_with_speed_and_work(m_max, k_max):
    Q, D = quadratic_forms(m_max, k_max, OMEGA, 1.0)
    n = 2 * m_max * k_max
    Jm = np.column_stack([_J(e) for e in np.eye(n)])
    np.testing.assert_allclose(Jm @ Q, Q @ Jm, atol=1e-15)
    np.testing.assert_allclose(Jm @ D, D @ Jm, atol=1e-15)
    np.testing.assert_array_equal(Jm @ Jm, -np.eye(n))


@settings(max_examples=20, deadline=None)
@given(theta=st.floats(0.0, 2 * math.pi))
def test_time_shifts_rotate_within_the_lambda_min_eigenspace(theta):
    Q, _ = quadratic_forms(1, 12, OMEGA, 1.0)
    lam, V = np.linalg.eigh(Q)
    v = V[:, 0]
    x = math.cos(theta) * v + math.sin(theta) * _J(v)
    assert abs(x @ x - 1) < 1e-13
    np.testing.assert_allclose(Q @ x, lam[0] * x, atol=1e-15)


def test_time_shift_of_forcing_is_the_rotation():
    """Forcing.time_shifted(c) acts on the m = 1 coefficients as the rotation by omega c."""
    case = norm_constrained_optima()[0]
    c = 0.0371
    a, b, _ = modal_coefficients(case.forcing.time_shifted(c), 12)
    ph = OMEGA * c
    x = stack(case.a, case.b)
    np.testing.assert_allclose(stack(a, b), math.cos(ph) * x + math.sin(ph) * _J(x), atol=1e-13)
    U = mean_speed_modal(a, b, OMEGA, 1.0)
    assert rel_err(U, case.mean_speed) < 1e-12


# ------------------------------------------------------------------------------------------
# IPOPT vs closed forms
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("m_max,k_max", [(1, 12), (3, 10)])
def test_ipopt_work_only_matches_closed_form(m_max, k_max):
    res = solve_linear_optimum(m_max, k_max, norm_constraint=False, work=1.0, starts=8, seed=1)
    ref = work_only_minimum(m_max, k_max)
    assert res.status == "Solve_Succeeded" and res.feasible
    assert rel_err(res.mean_speed, ref) < RTOL
    assert rel_err(res.closed_form_mean_speed, ref) < 1e-12
    assert abs(res.work - 1.0) <= FEASIBILITY_TOL
    assert res.mean_speed >= ref * (1 + 1e-12)        # cannot beat the global minimum


def test_ipopt_norm_only_matches_closed_form_and_lands_on_an_optimum():
    res = solve_linear_optimum(1, 12, work_constraint=False, starts=20, seed=0)
    Q, _ = quadratic_forms(1, 12, OMEGA, 1.0)
    ref = 2 * np.linalg.eigvalsh(Q)[0]
    assert res.status == "Solve_Succeeded" and res.feasible
    assert rel_err(res.mean_speed, ref) < RTOL
    assert abs(np.sum(res.a**2) - 1) <= FEASIBILITY_TOL
    assert abs(np.sum(res.b**2) - 1) <= FEASIBILITY_TOL
    # the IPOPT point is one of the four closed-form optima +-x8, +-x9
    x = stack(res.a, res.b)
    cands = [s * stack(c.a, c.b) for c in norm_constrained_optima() for s in (1, -1)]
    assert min(np.linalg.norm(x - y) for y in cands) < 1e-5


def test_optimization_m3_k10_uses_only_m1():
    """Eq. optimization, m_max=3, k_max=10, W=1 (subfig:optimize1): the optimum forces only m=1.

    Its speed is the minimum over the m = 1 forms alone (:func:`work_only_minimum` at
    m_max = 1; -4.5881377706 at W = 1): the higher harmonics, offered, are not used."""
    res = solve_linear_optimum(3, 10, norm_constraint=False, work=1.0, starts=20, seed=0)
    assert res.feasible
    assert rel_err(res.mean_speed, work_only_minimum(1, 10)) < RTOL
    frac = res.energy_fraction()
    assert frac[0] > 1 - 1e-12, frac
    assert res.work_fraction()[0] > 1 - 1e-12
    # the paper: A_1 "perfectly odd", B_1 "perfectly even" about s=1/2.  Up to a time shift this
    # holds to ~3e-5 in L2, not exactly (measured defects 2.7e-5, 1.4e-5).
    par = parity_phase(res.a[0], res.b[0])
    assert par["defect_A"] < 1e-4 and par["defect_B"] < 1e-4
    assert max(par["defect_A"], par["defect_B"]) > 1e-6


@pytest.mark.parametrize("work", [0.05, 0.001])
def test_both_constraints_feasible_work_is_solved_and_costs_speed(work):
    lo, hi = work_range_under_norms(1, 12)
    res = solve_linear_optimum(1, 12, work=work, starts=6, seed=2)
    assert lo < work < hi and res.a_priori_feasible
    assert res.status == "Solve_Succeeded" and res.feasible
    assert res.closed_form_mean_speed is None
    assert abs(res.work / work - 1) <= FEASIBILITY_TOL
    # certified: weak duality bounds every (independently solved) IPOPT start from below, and
    # the best start attains it
    assert all(s["objective"] >= res.dual_bound - 1e-10 * abs(res.dual_bound)
               for s in res.starts if s["feasible"])
    assert rel_err(res.mean_speed, res.dual_bound) < RTOL
    # an extra constraint cannot improve on the norm-only optimum (which has W = 0.0426)
    U_norm = norm_constrained_closed_form(1, 12).mean_speed
    assert U_norm < res.mean_speed < 0
    # every start was projected onto all three constraints before solving
    assert all(s["start_violation"] < 1e-10 for s in res.starts)


# ------------------------------------------------------------------------------------------
# optimization2 as printed is infeasible
# ------------------------------------------------------------------------------------------
def test_max_work_under_norms_is_twice_d11():
    r"""Closed form :math:`2d_{11}=\lambda_1\omega^2/(\omega^2+\lambda_1^2)` (0.0788554634) with
    :math:`\lambda_1` from :func:`lambda_1_mpmath`, not from :mod:`rftbench.eigen`."""
    lam1 = lambda_1_mpmath()
    assert rel_err(eigenvalues(1)[0], lam1) < 1e-15
    d11 = lam1 / 2 * OMEGA**2 / (OMEGA**2 + lam1**2)
    assert rel_err(max_work_under_norms(1, 12), 2 * d11) < 1e-14
    # no point of the norm sphere exceeds it (sampled), and a = b = e_1 attains it
    _, D = quadratic_forms(1, 12, OMEGA, 1.0)
    rng = np.random.default_rng(7)
    X = rng.standard_normal((2000, 24))
    X[:, :12] /= np.linalg.norm(X[:, :12], axis=1, keepdims=True)
    X[:, 12:] /= np.linalg.norm(X[:, 12:], axis=1, keepdims=True)
    W = np.einsum("ij,jk,ik->i", X, D, X)
    assert W.max() <= max_work_under_norms(1, 12)
    e1 = np.zeros(12)
    e1[0] = 1.0
    assert rel_err(work_modal(e1, e1, OMEGA), max_work_under_norms(1, 12)) < 1e-14


def test_printed_optimization2_is_infeasible_with_evidence():
    res = solve_linear_optimum(1, 12, work=1.0, starts=4, seed=0)
    Wmax = max_work_under_norms(1, 12)
    assert not res.a_priori_feasible and not res.feasible
    assert "outside" in res.infeasibility
    assert res.max_work_under_norms == Wmax < 1.0
    # IPOPT agrees independently, for every start
    assert res.status == "Infeasible_Problem_Detected"
    assert all(s["return_status"] == "Infeasible_Problem_Detected" for s in res.starts)
    # its least-infeasible point sits at the largest attainable W (a = b = +-e_1), not at W = 1:
    # never rescaled to match
    assert res.work <= Wmax * (1 + 1e-9) and rel_err(res.work, Wmax) < 1e-6
    assert rel_err(res.constraint_violation, 1 - Wmax) < 1e-6
    assert res.work_target == 1.0


@pytest.mark.parametrize("factor", [1 + 1e-6, 1e-2])
def test_infeasibility_detected_just_outside_the_range(factor):
    lo, hi = work_range_under_norms(1, 4)
    w = hi * factor if factor > 1 else lo * factor
    res = solve_linear_optimum(1, 4, work=w, starts=1)
    assert not res.a_priori_feasible and not res.feasible


# ------------------------------------------------------------------------------------------
# multistart bookkeeping and determinism
# ------------------------------------------------------------------------------------------
def test_multistart_is_deterministic_and_records_every_start():
    kw = dict(work_constraint=False, starts=5)
    r1 = solve_linear_optimum(1, 6, seed=11, **kw)
    r2 = solve_linear_optimum(1, 6, seed=11, **kw)
    r3 = solve_linear_optimum(1, 6, seed=12, **kw)
    assert r1.starts == r2.starts
    np.testing.assert_array_equal(r1.a, r2.a)
    np.testing.assert_array_equal(r1.b, r2.b)
    assert [s["start_objective"] for s in r1.starts] != [s["start_objective"] for s in r3.starts]
    assert len(r1.starts) == 5
    keys = {"start", "return_status", "success", "iterations", "objective", "work",
            "constraint_violation", "feasible", "start_objective", "start_violation"}
    for i, s in enumerate(r1.starts):
        assert keys <= set(s) and s["start"] == i
        assert isinstance(s["return_status"], str) and s["return_status"]
        assert 0 < s["iterations"] < 500
        assert s["start_violation"] < 1e-12       # projected onto the norms
    best = min((s for s in r1.starts if s["feasible"]), key=lambda s: s["objective"])
    assert r1.best_start == best["start"] and r1.mean_speed == best["objective"]


def test_profiles_evaluate_the_eigenmode_sums():
    res = solve_linear_optimum(2, 4, norm_constraint=False, starts=2, seed=0)
    s = np.linspace(0, 1, 9)
    P = psi_matrix(4, s)
    np.testing.assert_allclose(res.A(s), P @ res.a[0], atol=1e-12)
    np.testing.assert_allclose(res.B(s, m=2), P @ res.b[1], atol=1e-12)
    a, b, _ = modal_coefficients(res.forcing, 4, 2)
    np.testing.assert_allclose(stack(a, b), stack(res.a, res.b), atol=1e-12)


# ------------------------------------------------------------------------------------------
# the two optima: cases 8 and 9
# ------------------------------------------------------------------------------------------
def test_cases_8_9_are_two_distinct_optima_with_equal_speed():
    c8, c9 = norm_constrained_optima()
    Q, _ = quadratic_forms(1, 12, OMEGA, 1.0)
    lam = np.linalg.eigvalsh(Q)[0]
    assert (c8.case, c9.case) == ("8", "9")
    for c in (c8, c9):
        assert abs(np.sum(c.a**2) - 1) < 1e-13 and abs(np.sum(c.b**2) - 1) < 1e-13
        assert rel_err(c.mean_speed, 2 * lam) < 1e-12
    assert abs(c8.mean_speed - c9.mean_speed) < 1e-10
    x8, x9 = stack(c8.a, c8.b), stack(c9.a, c9.b)
    assert min(np.linalg.norm(x8 - x9), np.linalg.norm(x8 + x9)) > 1.0   # not a sign flip
    # ... but a quarter-period time shift: x9 = J x8
    np.testing.assert_allclose(x9, _J(x8), atol=1e-14)


def test_cases_8_9_parity_and_ordering():
    c8, c9 = norm_constrained_optima()
    assert c8.parity == "A odd, B even" and c9.parity == "A even, B odd"
    # near-definite, not exact, parity (measured wrong-parity L2 parts 5.5e-3)
    for c in (c8, c9):
        assert 1e-4 < max(c.parity_defect) < 1e-2
    s = np.linspace(0, 1, 21)
    np.testing.assert_allclose(c8.A(1 - s), -c8.A(s), atol=0.03)
    np.testing.assert_allclose(c8.B(1 - s), c8.B(s), atol=0.03)


def test_sign_rule_and_basis_independence():
    """The pair does not depend on which vector of the eigenspace the construction starts from."""
    Q, _ = quadratic_forms(1, 12, OMEGA, 1.0)
    _, V = np.linalg.eigh(Q)
    ref = sorted(tuple(np.round(_sign_fixed(x), 12)) for x in _balanced_points(V[:, 0]))
    for phi in (0.3, 1.9, -2.5):
        v = math.cos(phi) * V[:, 0] + math.sin(phi) * _J(V[:, 0])
        got = sorted(tuple(np.round(_sign_fixed(x), 12)) for x in _balanced_points(v))
        np.testing.assert_allclose(np.array(got), np.array(ref), atol=1e-11)
    for c in norm_constrained_optima():
        assert c.a[np.argmax(np.abs(c.a))] > 0


def test_case_forcings_realise_the_optimum_and_literal_reading_swims_right():
    c8, c9 = norm_constrained_optima()
    f8 = get_case("8").forcing
    a, b, tr = modal_coefficients(f8, 12)
    np.testing.assert_allclose(stack(a, b), stack(c8.a, c8.b), atol=1e-12)   # A1, B1 exactly
    assert np.max(tr) < 1e-10
    lin = linear_summary(f8, Params(), 12)        # direct Chebyshev BVP, no eigen-expansion
    assert rel_err(lin["mean_speed_converged"], c8.mean_speed) < 1e-10
    assert rel_err(lin["work_converged"], c8.work) < 1e-10
    # the literal F2 = B1 reading flips b and swims rightward
    a, b, _ = modal_coefficients(c9.literal_forcing, 12)
    np.testing.assert_allclose(stack(a, b), stack(c9.a, -c9.b), atol=1e-12)
    U_lit = mean_speed_modal(a, b, OMEGA, 1.0)
    assert U_lit > 0 and rel_err(U_lit, c9.mean_speed_literal) < 1e-12
    assert rel_err(U_lit, -c9.mean_speed) < 1e-3       # differs only by the r-term
    np.testing.assert_allclose(modal_coefficients(get_case("9").forcing, 12)[0][0], c9.a,
                               atol=1e-12)


def test_paper_speed_is_four_times_ours():
    """Reported discrepancy: fig:optimize prints -0.1008; ours is -0.02522 (ratio 3.997).

    Ours by two routes: the closed-form optimum (2 lambda_min of the modal form) and the
    direct Chebyshev BVP of case 8's forcing (no eigen-expansion)."""
    U = norm_constrained_optima()[0].mean_speed
    U_direct = linear_summary(get_case("8").forcing, Params(), 12)["mean_speed_converged"]
    assert rel_err(U, U_direct) < 1e-10
    assert abs(-0.1008 / U_direct - 4.0) < 5e-3


# ------------------------------------------------------------------------------------------
# validation
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("kwargs,match", [
    (dict(m_max=0, k_max=12), "m_max"),
    (dict(m_max=1, k_max=0), "k_max"),
    (dict(m_max=True, k_max=4), "m_max"),
    (dict(m_max=1, k_max=4, starts=0), "starts"),
    (dict(m_max=1, k_max=4, work=float("nan")), "work"),
    (dict(m_max=1, k_max=4, work=float("inf")), "work"),
    (dict(m_max=1, k_max=4, work=-1.0), "work"),
    (dict(m_max=1, k_max=4, work="a lot"), "work"),
    (dict(m_max=1, k_max=4, seed=-1), "seed"),
    (dict(m_max=1, k_max=4, work_constraint=False, norm_constraint=False), "unbounded"),
    (dict(m_max=1, k_max=MAX_NLP_MODES + 1), "m_max \\* k_max"),
    (dict(m_max=1, k_max=4, gamma=-2.0), "gamma"),
])
def test_invalid_inputs_raise_one_line_value_errors(kwargs, match):
    with pytest.raises(ValueError, match=match) as exc:
        solve_linear_optimum(**kwargs)
    assert "\n" not in str(exc.value)


def test_closed_form_validation():
    with pytest.raises(ValueError, match="unbounded"):
        closed_form_mean_speed(1, 4, work_constraint=False, norm_constraint=False)
    assert closed_form_mean_speed(1, 4) is None
    with pytest.raises(ValueError, match="k_max must be >= 2"):
        norm_constrained_optima(1)
    with pytest.raises(ValueError, match="k_max"):
        work_range_under_norms(1, 2001)
    with pytest.raises(ValueError, match="infeasible"):
        work_and_norm_dual_bound(1, 12, work=1.0)
