r"""Sharper tests of :mod:`rftbench.optimize` (issue 13, mutation testing), on small NLPs.

The pre-existing tests of the nonlinear optimum solve at N = K >= 12 (up to 30 s each); these
use Chebyshev N = 8, K = 4 intervals, k_max = 2 (N = 8 resolves two modes), where one
continuation step costs ~1-2 s, and each test does its own run (a shared fixture would be
attributed by mutmut to the first test only).  Expected values are independent of the code
paths under test: closed forms of the norm-constrained linear optimum (:math:`|a|=|b|=A`,
so :math:`|c_{lin}|=\sqrt2A`), the projection identity
:math:`\bar U=\mathbf V\cdot\mathbf e(\bar\theta)`, the closed-form phase of
:func:`delta_modulo_time_shift` checked by its minimality, planted solver outputs
(monkeypatched ``_run_ipopt``) and the documented defaults and messages.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from rftbench import optimize as opt
from rftbench._util import InputError, Status

TINY = dict(n=8, intervals=4, k_max=2, solver="ipopt")   # the IPOPT path (reduced: test_optimize_reduced.py)


def test_input_messages():
    with pytest.raises(InputError, match="^without the norm constraint the amplitude is fixed by "
                                         "--work; do not pass --amplitude$"):
        opt.solve_nonlinear_optimum(norm_constraint=False, work=1e-3, amplitude=0.5, **TINY)
    for amps in ([], [0.1, math.nan, 0.5], [0.1, -0.2, 0.5]):
        with pytest.raises(InputError, match="^continuation amplitudes must be finite and > 0$"):
            opt.solve_nonlinear_optimum(amplitude=0.5, amplitudes=amps, **TINY)


def test_documented_defaults_reach_the_nlp(monkeypatch):
    """``solve_nonlinear_optimum()`` builds the NLP of N = K = 16, Radau d = 3, k_max = 6,
    gamma = 1, omega = 2 pi (the signature's defaults), for the case-8 coefficients at A = 1."""
    seen = {}

    class Stop(Exception):
        pass

    def fake(*args):
        seen["args"] = args
        raise Stop

    monkeypatch.setattr(opt, "cached_nlp", fake)
    with pytest.raises(Stop):
        opt.solve_nonlinear_optimum()
    n, K, d, scheme, k_max, c, gamma, omega, ad, m_max = seen["args"]
    assert (n, K, d, scheme, k_max, gamma, omega, ad, m_max) == (16, 16, 3, "radau", 6, 1.0, 2 * math.pi, "mx", 1)
    assert np.linalg.norm(c[:6]) == pytest.approx(1.0, rel=1e-14)
    assert np.linalg.norm(c[6:]) == pytest.approx(1.0, rel=1e-14)


def test_two_step_continuation_records_and_progress(monkeypatch):
    r"""A = 0.5 by the continuation [0.25, 0.5] with the phase gauge (stage 1, shift onto
    :math:`|a|=|b|`, polish): every step an optimum on the stated constraints, its records
    consistent with closed forms, and progress reported per step and every 10 IPOPT
    iterations (each step takes > 10 here: measured 7 + 19 and 3 + 19).

    The Newton re-solve after the shift starts from the stage-1 orbit shifted in time by
    :math:`\phi/\omega`: its scaled violation at the shifted coefficients is the collocation
    polynomials' interpolation error (measured 1.1e-7 and 8.9e-7; a shift by
    :math:`\phi\omega` instead gave 1.1e-4 and 1.7e-4)."""
    from rftbench.collocation import PeriodicCollocation

    shifted, guess_violations = [], []
    real_tsg, real_newton = PeriodicCollocation.time_shifted_guess, opt.OptimalForcingNLP.newton_orbit

    def tsg(self, w, dt, p):
        shifted.append(real_tsg(self, w, dt, p))
        return shifted[-1]

    def newton(self, c, guess=None, **kw):
        if guess is not None and any(guess is g for g in shifted):
            guess_violations.append(self.scaled_violation(guess, c))
        return real_newton(self, c, guess=guess, **kw)

    monkeypatch.setattr(PeriodicCollocation, "time_shifted_guess", tsg)
    monkeypatch.setattr(opt.OptimalForcingNLP, "newton_orbit", newton)
    msgs = []
    r = opt.solve_nonlinear_optimum(amplitude=0.5, progress=msgs.append, **TINY)
    assert len(guess_violations) == 2 and max(guess_violations) <= 1e-5, guess_violations
    assert r.status is Status.SUCCESS and r.converged
    assert [s["amplitude"] for s in r.steps] == pytest.approx([0.25, 0.5], rel=1e-12)
    lin_c = np.concatenate([r.linear["a"], r.linear["b"]])
    for j, s in enumerate(r.steps):
        A = s["amplitude"]
        assert s["status"] is Status.SUCCESS and s["return_status"] == "Solve_Succeeded"
        assert s["phase_gauge_return_status"] == "Solve_Succeeded" and "shift_to_gauge" in s
        assert s["iterations"] == s["phase_gauge_iterations"] + s["polish_iterations"]
        assert 0.0 <= s["collocation_violation"] <= 1e-9
        assert s["norm_a"] == pytest.approx(A, rel=1e-9) and s["norm_b"] == pytest.approx(A, rel=1e-9)
        c = np.array(s["a"] + s["b"])
        c_lin = lin_c * (A / r.amplitude)
        # |c_lin| = sqrt(2) A: the linear optimum has |a| = |b| = A
        assert s["relative_delta_coefficients"] == pytest.approx(
            s["delta_coefficients"] / (math.sqrt(2) * A), rel=1e-9)
        phi = s["phase_shift"]
        dist = np.linalg.norm(opt.time_shift(c, phi) - c_lin)
        assert dist == pytest.approx(s["delta_modulo_time_shift"], rel=1e-9, abs=1e-15)
        assert all(np.linalg.norm(opt.time_shift(c, phi + d) - c_lin) > dist for d in (-1e-3, 1e-3))
        assert abs(phi) > 1e-3                     # the optimum is a shifted forcing here
        assert [m for m in msgs if m.startswith(f"step {j + 1}/2: amplitude ")]
    assert sum(r.steps[k]["iterations"] for k in range(2)) == r.iterations
    # the second step's stage 1 is warm-started (previous multipliers, mu_init 1e-6): fewer
    # iterations than the cold first one (measured 3 vs 7; with mu_init ~1 it took 8)
    assert r.steps[1]["phase_gauge_iterations"] < r.steps[0]["phase_gauge_iterations"]
    # both polishes are cold starts next to their optimum, multipliers by least squares: alike
    # (measured 19 and 19; the second one warm-started from zero multipliers took 29)
    assert r.steps[1]["polish_iterations"] <= 1.25 * r.steps[0]["polish_iterations"]
    its = [m for m in msgs if m.startswith("    IPOPT iteration ")]
    assert its and all(int(m.split()[2].rstrip(":")) % 10 == 0 for m in its)
    vx, vy = r.details["mean_velocity"]
    th = r.details["mean_orientation"]
    assert vx * math.cos(th) + vy * math.sin(th) == pytest.approx(r.mean_speed, rel=1e-12)
    assert math.hypot(vx, vy) == pytest.approx(r.details["speed_magnitude"], rel=1e-12)


def test_a_failed_step_is_recorded_failed():
    """One IPOPT iteration per stage: not an optimum; the step record and the result say
    ``failed`` (the numbers are kept), and the continuation stops there."""
    r = opt.solve_nonlinear_optimum(amplitude=0.5, max_iter=1, **TINY)
    assert r.status is Status.FAILED and not r.converged
    assert len(r.steps) == 1 and r.steps[0]["status"] is Status.FAILED
    assert r.steps[0]["return_status"] == r.return_status == "Maximum_Iterations_Exceeded"
    assert math.isfinite(r.mean_speed)


def test_a_point_on_the_safeguard_box_is_not_an_optimum(monkeypatch):
    r"""Planted: the stated NLP's solution moved onto the safeguard box, one coefficient at
    exactly :math:`(1-10^{-6})\cdot1.001A` (the rejection threshold, inclusive); IPOPT's
    ``Solve_Succeeded`` is then rejected with the reason."""
    real = opt._run_ipopt

    def planted(S, nlp, w0, c0, q, lbx, lam, verbose, timing):
        sol, st = real(S, nlp, w0, c0, q, lbx, lam, verbose, timing)
        if len(q) == 3:           # the stated NLP (stage 1 also carries the phase row t)
            nw, k = nlp.pc.nw, nlp.k_max
            x = np.asarray(sol["x"]).ravel().copy()
            box = -lbx[nw]
            i = nw + int(np.argmax(np.abs(x[nw:nw + 2 * k])))
            x[i] = math.copysign((1.0 - 1e-6) * box, x[i])
            sol = dict(sol, x=x)
        return sol, st

    monkeypatch.setattr(opt, "_run_ipopt", planted)
    r = opt.solve_nonlinear_optimum(amplitude=0.25, **TINY)
    s = r.steps[-1]
    assert r.status is Status.FAILED and s["status"] is Status.FAILED
    assert s["return_status"] == f"Solve_Succeeded; rejected: coefficient box |c_k| <= {1.001 * 0.25:.4g} active"


def test_a_failed_ipopt_return_is_failed_even_when_feasible(monkeypatch):
    """Planted: IPOPT's return status of the stated NLP replaced by
    ``Maximum_Iterations_Exceeded`` at its (feasible, optimal) point: the step is ``failed``
    because of the return status alone (its constraint violation is below the tolerance)."""
    real = opt._run_ipopt

    def planted(S, nlp, w0, c0, q, lbx, lam, verbose, timing):
        sol, st = real(S, nlp, w0, c0, q, lbx, lam, verbose, timing)
        if len(q) == 3:
            st = dict(st, return_status="Maximum_Iterations_Exceeded")
        return sol, st

    monkeypatch.setattr(opt, "_run_ipopt", planted)
    r = opt.solve_nonlinear_optimum(amplitude=0.25, **TINY)
    s = r.steps[-1]
    assert s["constraint_violation"] <= 1e-9
    assert s["status"] is Status.FAILED and r.status is Status.FAILED
    assert s["return_status"] == r.return_status == "Maximum_Iterations_Exceeded"


def test_adaptive_without_the_cache_and_verification_by_time_stepping(monkeypatch):
    """``cache=False`` holds for the adaptive direct step too (no NLP enters the cache);
    the time-stepper's verification of the optimum (method_a, N = 16, one period after one
    period of transient) returns the window's centroid displacement, whose projection on the
    mean orientation per unit time is the reported speed; windows of no or partial periods
    are refused."""
    opt.clear_nlp_cache()
    r = opt.solve_nonlinear_optimum(amplitude=0.25, amplitudes="adaptive", cache=False, **TINY)
    assert len(opt._NLP_CACHE) == 0
    assert r.converged and len(r.steps) == 1 and r.details["adaptive"]["fallback"] is False
    v = opt.verify_by_time_stepping(r.a, r.b, n=16, window=(1.0, 2.0), samples_per_period=20)
    assert v["status"] is Status.SUCCESS and v["window"] == [1.0, 2.0]
    D, th = v["displacement_window"], v["mean_orientation"]
    assert D[0] * math.cos(th) + D[1] * math.sin(th) == pytest.approx(v["mean_speed"], rel=1e-9)
    assert math.hypot(*D) == pytest.approx(v["speed_magnitude"], rel=1e-9)
    assert v["mean_speed"] < 0 and abs(v["mean_speed"] / r.mean_speed - 1) < 0.05   # N = 8 vs 16
    for bad in ((1.0, 2.5), (1.0, 1.0)):
        with pytest.raises(InputError, match="must span whole periods"):
            opt.verify_by_time_stepping(r.a, r.b, n=16, window=bad)


def test_solvers_with_a_progress_callback_are_not_kept():
    """An IPOPT instance built with an iteration callback is not cached (the NLP may outlive
    the callback); one without is built once per constraint set and options."""
    c = np.array([0.2, 0.1, 0.1, -0.2])
    nlp = opt.OptimalForcingNLP(8, 4, 3, "radau", 2, c)
    cb = opt._ipopt_iterations_callback(lambda s: None)(nlp.pc.nw + 7, nlp.pc.nw + 5)
    nlp.nlp_solver(True, False, {"iteration_callback": cb})
    assert nlp._nlp_solvers == {}
    S = nlp.nlp_solver(True, False, {})
    assert len(nlp._nlp_solvers) == 1 and nlp.nlp_solver(True, False, {}) is S


# --- added 2026-12-17 (wt13g) for the survivors of the fresh seed-14 sample ------------------

def test_zero_amplitude_is_refused():
    with pytest.raises(InputError, match=r"^amplitude must be finite and > 0, got 0\.0$"):
        opt.solve_nonlinear_optimum(amplitude=0.0, **TINY)


@pytest.mark.parametrize("k_max, gamma, omega", [(2, 1.0, 2 * math.pi), (3, 0.7, 3.0)])
def test_linear_starts_against_the_generalised_eigenvalue(k_max, gamma, omega):
    r"""Work only: the linear optimum of :math:`U=c^TQc` at :math:`c^TDc=W` is
    :math:`U=\lambda_{min}W`, :math:`\lambda_{min}` the least generalised eigenvalue of the
    symmetric parts of :math:`(Q, D)` (scipy's ``eigh``, not the IPOPT multistart of the code),
    returned time-shifted to :math:`|a|=|b|`.  Norm + work: the unit-norm optimum at
    :math:`W/A^2`, scaled to :math:`|a|=|b|=A`, has the target work, and its speed lies between
    the norm-only optimum (case 8) and the work-only bound :math:`\lambda_{min}W`."""
    import scipy.linalg as sl

    from rftbench.linear.theory import quadratic_forms

    Q, D = quadratic_forms(1, k_max, omega, gamma)
    lam = sl.eigh(0.5 * (Q + Q.T), 0.5 * (D + D.T), eigvals_only=True)[0]
    W = 2e-3
    r = opt.linear_start(k_max, None, W, False, gamma=gamma, omega=omega)
    x = np.concatenate([r["a"], r["b"]])
    assert x @ D @ x == pytest.approx(W, rel=1e-8)
    assert x @ Q @ x == pytest.approx(lam * W, rel=1e-8)
    assert np.linalg.norm(r["a"]) == pytest.approx(np.linalg.norm(r["b"]), rel=1e-12)
    A = 0.5
    only = opt.linear_start(k_max, A, None, True, gamma=gamma, omega=omega)
    Wt = 0.9 * only["W"]
    r = opt.linear_start(k_max, A, Wt, True, gamma=gamma, omega=omega)
    x = np.concatenate([r["a"], r["b"]])
    assert x @ D @ x == pytest.approx(Wt, rel=1e-8)
    assert np.linalg.norm(r["a"]) == pytest.approx(A, rel=1e-12)
    assert np.linalg.norm(r["b"]) == pytest.approx(A, rel=1e-12)
    assert only["U"] <= x @ Q @ x <= 0.0 and lam * Wt <= x @ Q @ x


def test_nlp_and_verification_at_another_frequency():
    r"""At :math:`\omega=4\pi` (period :math:`T=1/2`) the NLP's orbit of a small forcing
    (:math:`\varepsilon=10^{-3}`) has the linear theory's speed :math:`c^TQc` and work
    :math:`T\,c^TDc` per period (quadratic forms at that :math:`\omega`; eq. ``work`` is the
    mean work per unit time; measured relative differences 3.4e-4 and 1.2e-4 at N = 8, K = 4,
    2.5e-5 and 1.4e-5 at N = 12: the space grid's), and the time-stepper's verification
    accepts a window of one such period."""
    from rftbench.linear.theory import quadratic_forms

    om, eps = 4 * math.pi, 1e-3
    c = np.array([0.3, -0.2, 0.1, 0.25])
    Q, D = quadratic_forms(1, 2, om, 1.0)
    nlp = opt.OptimalForcingNLP(8, 4, 3, "radau", 2, c, omega=om)
    w, ok, _, _ = nlp.newton_orbit(eps * c)
    assert ok
    ev = nlp.evaluate(w, eps * c)
    assert ev["mean_speed"] / eps ** 2 == pytest.approx(c @ Q @ c, rel=1e-3)
    assert ev["work_per_period"] / eps ** 2 == pytest.approx(0.5 * (c @ D @ c), rel=1e-3)
    v = opt.verify_by_time_stepping(c[:2], c[2:], n=8, window=(0.5, 1.0), omega=om,
                                    samples_per_period=10)
    assert v["status"] is Status.SUCCESS and v["window"] == [0.5, 1.0]


def test_hessian_blocks_are_built_once():
    nlp = opt.OptimalForcingNLP(8, 4, 3, "radau", 2, np.array([0.2, 0.1, 0.1, -0.2]))
    assert nlp._hessian_blocks() is nlp._hessian_blocks()


def test_as_dict_of_a_planted_result():
    """Every field reaches ``as_dict`` under its documented key (planted distinct values);
    the linear optimum without its matrices Q, D; ``details`` merged at the top level."""
    r = opt.NonlinearOptimum(
        status=Status.SUCCESS, return_status="Solve_Succeeded", iterations=7,
        constraint_violation=1e-11, mean_speed=-0.01, work_per_period=0.02,
        a=np.array([0.1, 0.2]), b=np.array([0.3, 0.4]), amplitude=0.5, n=8, intervals=4,
        degree=3, scheme="radau", k_max=2, norm_constraint=True, work_target=None,
        linear={"a": np.array([1.0, 2.0]), "U": -0.5, "Q": np.eye(2), "D": np.eye(2)},
        steps=[{"amplitude": 0.5}], wall_time_s=1.5, details={"extra": 3})
    assert r.as_dict() == {
        "status": Status.SUCCESS, "return_status": "Solve_Succeeded", "iterations": 7,
        "constraint_violation": 1e-11, "mean_speed": -0.01, "work_per_period": 0.02,
        "a": [0.1, 0.2], "b": [0.3, 0.4], "amplitude": 0.5, "n": 8, "intervals": 4,
        "degree": 3, "scheme": "radau", "k_max": 2, "m_max": 1, "norm_constraint": True,
        "work_target": None, "wall_time_s": 1.5, "steps": [{"amplitude": 0.5}],
        "linear_optimum": {"a": [1.0, 2.0], "U": -0.5}, "extra": 3}


def test_work_target_of_a_continuation_step_and_verbose_ipopt(monkeypatch, capfd):
    r"""Norm + work constraint, continuation [0.25, 0.5]: step j's work target is
    :math:`W(A_j/A)^2` (the work scales with the amplitude squared), so the first step's
    optimum has a quarter of the work.  ``verbose=True`` lets every IPOPT solve (stage 1
    and polish) print its log: one ``EXIT:`` line per ``_run_ipopt`` call."""
    A = 0.5
    W = 0.9 * opt.linear_start(2, A, None, True)["W"]
    calls = []
    real = opt._run_ipopt

    def spy(*args):
        calls.append(1)
        return real(*args)

    monkeypatch.setattr(opt, "_run_ipopt", spy)
    capfd.readouterr()
    r = opt.solve_nonlinear_optimum(amplitude=A, work=W, amplitudes=[0.25, 0.5], verbose=True,
                                    **TINY)
    out = capfd.readouterr().out
    assert r.converged and len(r.steps) == 2
    assert r.steps[0]["work_per_period"] == pytest.approx(W / 4, rel=1e-7)
    assert r.steps[1]["work_per_period"] == pytest.approx(W, rel=1e-7)
    assert len(calls) >= 3 and out.count("EXIT:") == len(calls)


def test_a_non_finite_ipopt_point_is_a_failed_status(monkeypatch):
    """Planted: IPOPT returns NaN coefficients; the step is ``failed`` with a NaN speed (a
    status, not a crash)."""
    real = opt._run_ipopt

    def planted(S, nlp, w0, c0, q, lbx, lam, verbose, timing):
        sol, st = real(S, nlp, w0, c0, q, lbx, lam, verbose, timing)
        if len(q) == 3:
            x = np.asarray(sol["x"]).ravel().copy()
            x[nlp.pc.nw] = math.nan
            sol = dict(sol, x=x)
        return sol, st

    monkeypatch.setattr(opt, "_run_ipopt", planted)
    r = opt.solve_nonlinear_optimum(amplitude=0.25, **TINY)
    assert r.status is Status.FAILED and r.steps[-1]["status"] is Status.FAILED
    assert math.isnan(r.mean_speed)


@pytest.mark.parametrize("om", [math.pi, 2 * math.pi, 3 * math.pi])
def test_small_work_target_at_another_frequency_matches_the_linear_optimum(om):
    r"""Work only, :math:`W^*=10^{-4}` (linear regime): the nonlinear optimum's speed is the
    linear optimum's :math:`\lambda_{min}W^*` within 1 % at every :math:`\omega` (N = 8, K = 4),
    and its mean power (work per period / T) is :math:`W^*` (eq. ``work``: mean work per unit
    time).  Before the fix (2026-12-17) the NLP constrained the work per period to :math:`W^*`:
    at :math:`\omega=\pi` the speed ratio was 0.5003."""
    W = 1e-4
    r = opt.solve_nonlinear_optimum(norm_constraint=False, amplitude=None, work=W, omega=om, **TINY)
    assert r.converged
    assert r.work_per_period / (2 * math.pi / om) == pytest.approx(W, rel=1e-6)
    assert r.details["mean_power"] == pytest.approx(W, rel=1e-6)
    assert r.steps[-1]["mean_power"] == r.details["mean_power"]
    assert abs(r.mean_speed / r.linear["U"] - 1) < 0.01
