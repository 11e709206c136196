"""Sharper tests of :mod:`rftbench.linear.optimize` (issue 13, section 1: mutants of the
seeded sample that the other tests let survive).

Expected values come from the definitions in the module docstring: the work matrix
:math:`D=\\operatorname{diag}(d,d)`, :math:`d_{m,k}=\\frac{\\lambda_k}{2}
\\frac{\\omega^2m^2}{\\omega^2m^2+\\lambda_k^2}` with :math:`\\lambda_k=\\beta_k^4`, and planted
coefficients, not numbers read from the code.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from rftbench.linear.optimize import LinearOptimum, solve_linear_optimum


def _planted(a, b, omega=2 * math.pi, gamma=1.0, **kw):
    a, b = np.asarray(a, float), np.asarray(b, float)
    fields = dict(m_max=a.shape[0], k_max=a.shape[1], work_constraint=True,
                  norm_constraint=False, work_target=0.5, status="Solve_Succeeded",
                  feasible=True, mean_speed=-1.25, work=0.5, a=a, b=b,
                  constraint_violation=1e-13, starts=({"start": 0, "objective": -1.25},),
                  best_start=0, a_priori_feasible=True, infeasibility=None,
                  work_range_under_norms=(0.01, 0.07), closed_form_mean_speed=-1.3,
                  dual_bound=None, seed=3, gamma=gamma, omega=omega)
    fields.update(kw)
    return LinearOptimum(**fields)


def test_energy_and_work_fractions_of_planted_coefficients():
    a = [[3.0, 0.0], [0.0, 1.0]]
    b = [[0.0, 4.0], [0.0, 0.0]]
    res = _planted(a, b, omega=math.pi, gamma=0.5)
    # energy: m=1 carries 9 + 16 = 25, m=2 carries 1
    np.testing.assert_allclose(res.energy_fraction(), [25 / 26, 1 / 26], rtol=1e-14)
    beta = np.array([4.730040744862704, 7.853204624095838])   # cos(b) cosh(b) = 1
    lam = beta**4
    d = np.array([[lam[k] / 2 * (math.pi * m)**2 / ((math.pi * m)**2 + lam[k]**2)
                   for k in range(2)] for m in (1, 2)])
    w = np.array([9 * d[0, 0] + 16 * d[0, 1], d[1, 1]])
    np.testing.assert_allclose(res.work_fraction(), w / w.sum(), rtol=1e-10)
    assert res.work_fraction()[1] > res.energy_fraction()[1]   # d grows with m


def test_as_dict_is_every_field_as_plain_data():
    a = [[3.0, 0.0], [0.0, 1.0]]
    b = [[0.0, 4.0], [0.0, 0.0]]
    res = _planted(a, b)
    out = res.as_dict()
    assert out == {
        "status": "Solve_Succeeded", "feasible": True, "mean_speed": -1.25, "work": 0.5,
        "constraint_violation": 1e-13, "a": a, "b": b, "m_max": 2, "k_max": 2,
        "work_constraint": True, "norm_constraint": False, "work_target": 0.5, "seed": 3,
        "gamma": 1.0, "omega": 2 * math.pi, "best_start": 0,
        "starts": [{"start": 0, "objective": -1.25}], "a_priori_feasible": True,
        "infeasibility": None, "min_work_under_norms": 0.01, "max_work_under_norms": 0.07,
        "closed_form_mean_speed": -1.3, "dual_bound": None,
        "energy_fraction_by_m": res.energy_fraction().tolist(),
        "work_fraction_by_m": res.work_fraction().tolist()}
    assert out["starts"][0] is not res.starts[0]            # copies, not the records
    assert res.max_work_under_norms == 0.07


def test_profiles_refuse_m_outside_one_to_m_max():
    res = _planted([[1.0, 0.0]], [[0.0, 1.0]])
    with pytest.raises(ValueError, match=r"^m must be <= m_max = 1, got 2$"):
        res.profiles(2)
    with pytest.raises(ValueError, match=r"^m must be an integer >= 1, got 0$"):
        res.profiles(0)
    A, B = res.profiles(1)
    assert A.name == "A_1" and B.name == "B_1"


def test_sign_rule_looks_at_all_of_a():
    """The largest-magnitude coefficient of ``a`` (the first half) is made positive, wherever
    in ``a`` it sits."""
    from rftbench.linear.optimize import _sign_fixed

    x = np.array([0.1, 0.2, -0.9, 0.3, 0.5, 0.6])          # a = (0.1, 0.2, -0.9)
    np.testing.assert_array_equal(_sign_fixed(x), -x)
    y = np.array([0.1, 0.9, 0.2, -5.0, 0.0, 0.0])           # b's entry does not count
    np.testing.assert_array_equal(_sign_fixed(y), y)


@pytest.mark.parametrize("gamma, omega", [(0.3, 3.0), (1.0, 5.0), (2.5, 2 * math.pi)])
def test_closed_forms_use_the_given_gamma_and_omega(gamma, omega):
    """Both closed forms from the quadratic forms of the same (gamma, omega): work only
    :math:`w\\mu_{min}(Q,D)`, norms only :math:`2\\lambda_{min}(Q)`."""
    import scipy.linalg

    from rftbench.linear.optimize import (closed_form_mean_speed, norm_constrained_closed_form,
                                          work_constrained_closed_form)
    from rftbench.linear.theory import quadratic_forms

    Q, D = quadratic_forms(2, 3, omega, gamma)
    mu = scipy.linalg.eigh(Q, D, eigvals_only=True)[0]
    lam = np.linalg.eigvalsh(Q)[0]
    w = 0.7
    assert closed_form_mean_speed(2, 3, norm_constraint=False, work=w, gamma=gamma,
                                  omega=omega) == pytest.approx(w * mu, rel=1e-12)
    assert closed_form_mean_speed(2, 3, work_constraint=False, gamma=gamma,
                                  omega=omega) == pytest.approx(2 * lam, rel=1e-12)
    nc = norm_constrained_closed_form(2, 3, gamma=gamma, omega=omega)
    assert nc.mean_speed == pytest.approx(2 * lam, rel=1e-12)
    assert nc.eigenvalue == pytest.approx(lam, rel=1e-12)
    wc = work_constrained_closed_form(2, 3, work=w, gamma=gamma, omega=omega)
    assert wc.eigenvalue == pytest.approx(mu, rel=1e-12)


def test_solver_defaults_are_the_documented_ones(monkeypatch):
    """Defaults ``work=1``, ``seed=0``, ``max_iter=500``, ``tol=1e-12`` reach the NLP."""
    import rftbench.linear.optimize as mod

    seen = []
    real = mod._solver

    def spy(*args):
        seen.append(args)
        return real(*args)

    monkeypatch.setattr(mod, "_solver", spy)
    res = mod.solve_linear_optimum(1, 3, norm_constraint=False, starts=1)
    assert res.work_target == 1.0 and res.seed == 0
    assert res.work == pytest.approx(1.0, rel=1e-9)
    (args,) = seen
    assert args[-3:] == (1.0, 500, 1e-12)


def test_bad_iteration_limit_and_no_constraint_messages():
    with pytest.raises(ValueError, match=r"^max_iter must be an integer >= 1, got 0$"):
        solve_linear_optimum(1, 3, max_iter=0)
    with pytest.raises(ValueError) as e:
        solve_linear_optimum(1, 3, work_constraint=False, norm_constraint=False)
    assert str(e.value) == ("at least one of work_constraint, norm_constraint must be on "
                            "(min U without constraints is unbounded)")


def test_multiplicity_counts_a_cluster_without_deprecated_numpy():
    """Eigenvalues equal to 1e-9 relative form one cluster; the gap is to the next distinct
    one; no numpy deprecation (``np.finfo(None)`` warns and will raise)."""
    import warnings

    from rftbench.linear.optimize import _multiplicity

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert _multiplicity(np.array([-2.0, -2.0 + 1e-12, 1.0])) == (2, pytest.approx(3.0))
        assert _multiplicity(np.array([0.0, 0.0])) == (2, math.inf)


def test_result_carries_its_problem_and_certificates_at_given_gamma_omega():
    """At :math:`\\gamma=0.5`, :math:`\\omega=3`: the recorded closed form (work only) and dual
    bound (both constraints) are those of the same (gamma, omega, work), and IPOPT attains
    them."""
    import scipy.linalg

    from rftbench.linear.optimize import work_and_norm_dual_bound, work_range_under_norms
    from rftbench.linear.theory import quadratic_forms

    gamma, omega, w = 0.5, 3.0, 0.6
    Q, D = quadratic_forms(1, 3, omega, gamma)
    mu = scipy.linalg.eigh(Q, D, eigvals_only=True)[0]
    res = solve_linear_optimum(1, 3, norm_constraint=False, work=w, gamma=gamma, omega=omega,
                               starts=2)
    assert res.work_constraint is True and res.norm_constraint is False
    assert res.closed_form_mean_speed == pytest.approx(w * mu, rel=1e-12)
    assert res.mean_speed == pytest.approx(w * mu, rel=1e-8)
    lo, hi = work_range_under_norms(1, 3, omega)
    w2 = 0.5 * (lo + hi)
    both = solve_linear_optimum(1, 3, work=w2, gamma=gamma, omega=omega, starts=4)
    assert both.work_constraint is True and both.norm_constraint is True
    dual = work_and_norm_dual_bound(1, 3, work=w2, gamma=gamma, omega=omega)
    assert both.dual_bound == pytest.approx(dual, rel=1e-12)
    assert both.mean_speed == pytest.approx(dual, rel=1e-8)


# --- added 2026-12-17 (wt13g) for the survivors of the fresh seed-14 sample ------------------

def test_size_and_tolerance_messages():
    from rftbench._util import InputError

    with pytest.raises(InputError, match=r"^m_max \* k_max must be <= 100 for the IPOPT problem, "
                                         r"got 101 \(use the closed forms for larger problems\)$"):
        solve_linear_optimum(1, 101, starts=1)
    with pytest.raises(InputError, match=r"^tol must be finite and > 0, got 0\.0$"):
        solve_linear_optimum(1, 3, tol=0.0, starts=1)


def test_no_dual_bound_at_the_end_of_the_work_range():
    r"""Both constraints: the work range on :math:`|a|=|b|=1` is
    :math:`[2\min_k d_k, 2\max_k d_k]` (``d`` = one half of diag D, eq. ``work``); at its lower
    end W = 2 min d the only feasible points are the lowest-:math:`d` modes, and no dual bound
    is given (only strictly inside the range)."""
    from rftbench.linear.theory import quadratic_forms

    _, D = quadratic_forms(1, 3, 2 * math.pi, 1.0)
    w_lo = 2.0 * float(np.diag(D)[:3].min())
    r = solve_linear_optimum(1, 3, work=w_lo, starts=2)
    assert r.dual_bound is None
    inside = solve_linear_optimum(1, 3, work=1.5 * w_lo, starts=2)
    assert inside.dual_bound is not None


def test_tilt_to_reaches_the_target_on_a_wide_spread_of_weights():
    r"""``_tilt_to(u, d, W)``: the unit vector :math:`\propto e^{\beta d}u` with
    :math:`\sum d_iu_i^2=W`, also when d spans six decades (d = 0 and 1e6, the work weights of
    a high mode at a large frequency): for :math:`u=(1,1)/\sqrt2` the weight on the second
    entry is W / 1e6 (closed form), to 1e-9."""
    from rftbench.linear.optimize import _tilt_to

    u = np.array([1.0, 1.0]) / math.sqrt(2.0)
    d = np.array([0.0, 1e6])
    y = _tilt_to(u, d, 3e5)
    assert np.linalg.norm(y) == pytest.approx(1.0, rel=1e-14)
    assert y[1] ** 2 == pytest.approx(0.3, rel=1e-9)
    assert d @ y ** 2 == pytest.approx(3e5, rel=1e-9)
