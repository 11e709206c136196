r"""Verification of the nonlinear optimal forcing (:mod:`rftbench.optimize`).

The NLP (IPOPT on the collocation of Thm. ``thm:periodic`` with the forcing coefficients as
decision variables) is checked against its linear limit (eqs. ``optimization``,
``optimization2``, closed forms of :mod:`rftbench.linear.optimize`), its constraints, its
starting point and an independent time-stepper.  Small sizes (N <= 16, K <= 16,
k_max <= 6) keep the file well under 90 s on two cores.  Deterministic (no random draws).
"""
from __future__ import annotations

import json

import numpy as np
import pytest

from rftbench import diagnostics as dg
from rftbench.cli import main
from rftbench.formulations import get_formulation
from rftbench.model import Params, eigenmode_forcing, straight
from rftbench.optimize import (OptimalForcingNLP, delta_modulo_time_shift, linear_start,
                               solve_nonlinear_optimum, time_shift, verify_by_time_stepping)
from rftbench.report.build import richardson

SMALL = dict(n=12, intervals=8, k_max=4)
MED = dict(n=16, intervals=16, k_max=6)
#: Work-only (eq. ``optimization`` analogue) checks.  k_max = 4: the work-only optimum puts its
#: energy in the highest modes, and N = K = 16 must resolve them.  (Measured: with k_max = 6 at
#: N = K = 16, W* = 1e-3, a single IPOPT step returns "success" at a forcing on the box
#: |c_k| = 1.5 A whose work at N = 32 is 0.50, not 1e-3: an artefact of under-resolution.)
WORK = dict(n=16, intervals=16, k_max=4)
W_STAR = 1e-3                                   # linear optimum amplitude A = 0.72


@pytest.fixture(scope="module")
def medium_optimum():
    """A = 1 with continuation 0.25, 0.5, 1 (N = K = 16, k_max = 6): ~5 s."""
    res = solve_nonlinear_optimum(amplitude=1.0, **MED)
    assert res.converged, [(s["amplitude"], s["return_status"]) for s in res.steps]
    return res


def test_small_amplitude_limit_is_the_linear_optimum():
    r"""$\bar U_{opt}(A)/A^2\to U^{lin}_{opt}$ (closed form, case 8): the remainder
    $r(A)=\bar U_{opt}/A^2-U^{lin}_{opt}$ is $r_0+cA^2$ with $r_0$ the (small) collocation
    error at N = 12, K = 8, so successive differences over A = 0.05, 0.1, 0.2 shrink by ~4;
    the coefficient change modulo time shift is $O(A^2)$ relative as well."""
    amps = (0.05, 0.1, 0.2)
    r, dc = [], []
    for A in amps:
        res = solve_nonlinear_optimum(amplitude=A, amplitudes=[A], **SMALL)
        assert res.converged, res.return_status
        U_unit = res.linear["U_unit"]
        r.append(res.mean_speed / A ** 2 - U_unit)
        dc.append(res.details["delta_modulo_time_shift"] / A)
    # the leading term: |r| is a small fraction of the linear optimum
    assert abs(r[0]) <= 5e-3 * abs(U_unit), (r, U_unit)
    ratio = (r[2] - r[1]) / (r[1] - r[0])
    assert 3.0 <= ratio <= 5.0, (r, ratio)                 # measured 4.0
    # nonlinear speeds are slower than A^2 U_lin: remainder of the sign of -U_lin
    assert r[2] > r[1] > r[0]
    ratio_c = dc[2] / dc[1]
    assert 3.0 <= ratio_c <= 5.0, dc                       # relative coefficient change ~ A^2


def test_optimum_satisfies_constraints(medium_optimum):
    res = medium_optimum
    A = res.amplitude
    assert abs(np.linalg.norm(res.a) ** 2 / A ** 2 - 1) <= 1e-9
    assert abs(np.linalg.norm(res.b) ** 2 / A ** 2 - 1) <= 1e-9
    for s in res.steps:
        assert s["status"] in ("success", "acceptable")
        assert s["constraint_violation"] <= 1e-9
        assert s["collocation_violation"] <= 1e-9


def test_work_and_norm_constraints():
    """Both constraints (analogue of eq. ``optimization2`` with a feasible W)."""
    W = 0.0105
    res = solve_nonlinear_optimum(amplitude=0.5, work=W, **SMALL)
    assert res.converged
    assert abs(res.work_per_period / W - 1) <= 1e-9
    assert abs(np.linalg.norm(res.a) - 0.5) <= 1e-9 and abs(np.linalg.norm(res.b) - 0.5) <= 1e-9


def test_work_only_with_time_shift_gauge():
    r"""Analogue of eq. ``optimization`` (no norm): W = target and the gauge |a| = |b|, at every
    continuation step (step j targets :math:`W^*(A_j/A)^2`)."""
    W = 1e-3
    res = solve_nonlinear_optimum(amplitude=None, work=W, norm_constraint=False, **SMALL)
    assert res.converged, [(s["amplitude"], s["return_status"]) for s in res.steps]
    assert abs(res.work_per_period / W - 1) <= 1e-9
    assert abs(np.linalg.norm(res.a) - np.linalg.norm(res.b)) <= 1e-8
    assert len(res.steps) > 1                         # the continuation is exercised
    for s in res.steps:
        target = W * (s["amplitude"] / res.amplitude) ** 2
        assert abs(s["work_per_period"] / target - 1) <= 1e-9, s
        assert abs(s["norm_a"] - s["norm_b"]) <= 1e-8 * s["norm_a"], s
        assert s["collocation_violation"] <= 1e-9, s
    lin = res.linear
    assert res.mean_speed <= lin["U"] * 0.9          # of the order of the linear optimum
    # (the linear optimum is not feasible here: its *nonlinear* work differs from W, so its
    # nonlinear speed is no lower bound; the norm-constrained tests make that comparison)
    assert abs(res.steps[-1]["nonlinear_work_of_linear_optimum"] / W - 1) > 1e-3


def _work_only(work, **grid):
    """Work-only optimum by one IPOPT solve from the linear optimum (no continuation)."""
    res = solve_nonlinear_optimum(amplitude=None, work=work, norm_constraint=False,
                                  amplitudes=[1.0], **grid)
    assert res.converged, (res.return_status, res.constraint_violation)
    return res


def _on_work_level(nlp, c, work, w=None, tol=1e-12, max_iter=30):
    r"""``(s c, evaluation, orbit)`` with :math:`s` solving the *nonlinear* :math:`W(sc)=W^*`.

    Fixed point :math:`s\leftarrow s\sqrt{W^*/W(sc)}` (:math:`W=s^2W_2+O(s^4)`, so it contracts
    by :math:`O(A^2)`), each :math:`W` from Newton on the periodic orbit (warm-started at ``w``).
    Speed and work are invariant under time shifts, so :math:`sc` is a feasible point of the
    work-only problem whatever its gauge."""
    s = 1.0
    for _ in range(max_iter):
        w, ok, viol, _ = nlp.newton_orbit(s * c, guess=w)
        assert ok, viol
        ev = nlp.evaluate(w, s * c)
        if abs(ev["work_per_period"] / work - 1) <= tol:
            return s * c, ev, w
        s *= np.sqrt(work / ev["work_per_period"])
    raise AssertionError(f"work level {work} not reached: W = {ev['work_per_period']}")


def _time_stepped_work(a, b, n, window=(2.0, 4.0), samples_per_period=100):
    r"""Nonlinear work per period :math:`W=-\int\!\!\int\partial_t\kappa_0(\kappa-\kappa_0)\,ds\,dt`
    (eq. ``work``, the optimiser's functional) measured on ``method_a`` from a straight fibre
    over ``window`` (whole periods after the transient): the :math:`s`-integral by the trapezoid
    on the curvature nodes (:func:`rftbench.diagnostics.curvature_with_ends`, second order), the
    :math:`t`-integral by the trapezoid on uniform samples (spectral for periodic data)."""
    forcing = eigenmode_forcing(np.asarray(a)[None, :], np.asarray(b)[None, :])
    params = Params()
    t_end = float(window[1])
    t_eval = np.linspace(0.0, t_end, int(round(t_end / params.period * samples_per_period)) + 1)
    tr = get_formulation("method_a")(n, params, forcing).solve(straight(), (0.0, t_end),
                                                               t_eval=t_eval, rtol=1e-9)
    assert tr.success
    s, k = dg.curvature_with_ends(tr)
    t = tr.t[:, None]
    power = -np.trapezoid((k - forcing.kappa0(s[None, :], t)) * forcing.kappa0_t(s[None, :], t),
                          s, axis=1)
    i1, i2 = dg.window_indices(tr.t, window)
    return float(np.mean(power[i1:i2])) * params.period


@pytest.fixture(scope="module")
def work_optimum():
    """Work-only optimum at W* = 1e-3, N = K = 16, k_max = 4: ~1.5 s."""
    return _work_only(W_STAR, **WORK)


@pytest.fixture(scope="module")
def work_nlp(work_optimum):
    """The NLP of :func:`work_optimum` (same grid, reference forcing the linear optimum), for
    Newton solves at given coefficients."""
    lin = work_optimum.linear
    return OptimalForcingNLP(WORK["n"], WORK["intervals"], 3, "radau", WORK["k_max"],
                             np.concatenate([lin["a"], lin["b"]]))


def test_work_only_small_work_limit_is_the_linear_optimum():
    r"""As :math:`W^*\to0` the work-only optimum tends to the linear one (eq. ``optimization``,
    :func:`~rftbench.linear.optimize.solve_linear_optimum`): with :math:`A\propto\sqrt{W^*}`
    doubling (W* = 2.5e-5, 1e-4, 4e-4: A = 0.11, 0.23, 0.45), the speed remainder
    :math:`r=\bar U_{opt}/U^{lin}_{opt}(W^*)-1=r_0+cA^2` has successive differences in ratio
    ~4 (measured 3.98; exponent 2 in A) and the relative coefficient distance modulo time shift
    is :math:`O(A^2)` (ratios 4.3, 4.0).  The offset :math:`r_0` (collocation error) is
    ~1e-5."""
    r, dc = [], []
    for W in (2.5e-5, 1e-4, 4e-4):
        res = _work_only(W, **WORK)
        assert abs(res.work_per_period / W - 1) <= 1e-9
        lin = res.linear
        c_lin = np.concatenate([lin["a"], lin["b"]])
        r.append(res.mean_speed / lin["U"] - 1)
        dc.append(delta_modulo_time_shift(np.concatenate([res.a, res.b]), c_lin)[0]
                  / np.linalg.norm(c_lin))
    assert abs(r[0]) <= 1e-3, r                            # measured 1.1e-4
    ratio = (r[2] - r[1]) / (r[1] - r[0])
    assert 3.0 <= ratio <= 5.0, (r, ratio)
    assert r[2] < r[1] < r[0]                              # nonlinear saturation: slower
    assert 3.0 <= dc[1] / dc[0] <= 5.0 and 3.0 <= dc[2] / dc[1] <= 5.0, dc


def test_work_only_optimum_beats_the_rescaled_linear_optimum(work_optimum, work_nlp):
    r"""The linear optimum scaled onto the *nonlinear* work level :math:`W(sc^{lin})=W^*` is a
    feasible point (measured s = 1.0022), so the optimum must be at least as fast; measured gain
    1.1e-4 of the speed (the two forcings differ by 1.2 % modulo time shift).  The optimum's
    own coefficients re-solved by Newton reproduce its speed and work (s = 1)."""
    res = work_optimum
    c_opt = np.concatenate([res.a, res.b])
    c_own, ev_own, _ = _on_work_level(work_nlp, c_opt, W_STAR)
    assert np.linalg.norm(c_own - c_opt) <= 1e-9 * np.linalg.norm(c_opt)
    assert abs(ev_own["mean_speed"] / res.mean_speed - 1) <= 1e-9
    lin = res.linear
    c_feas, ev, _ = _on_work_level(work_nlp, np.concatenate([lin["a"], lin["b"]]), W_STAR)
    assert abs(ev["work_per_period"] / W_STAR - 1) <= 1e-12
    assert res.mean_speed <= ev["mean_speed"], (res.mean_speed, ev["mean_speed"])
    assert ev["mean_speed"] - res.mean_speed <= 1e-2 * abs(res.mean_speed)


def test_work_only_optimum_is_stationary_on_the_work_level(work_optimum, work_nlp):
    r"""First- and second-order optimality without the multipliers: along seeded directions
    :math:`v\perp c,\,J_{\pi/2}c` (the radial and time-shift directions removed), the feasible
    curve :math:`c(t)=` (:math:`c+t|c|v` scaled onto :math:`W=W^*`) gives
    :math:`\bar U(c(\pm t))-\bar U_{opt}=\pm gt+ht^2\pm kt^3+\dots`.  With t = 0.005, 0.015
    the odd parts give the directional derivative :math:`g` (Richardson, the :math:`t^3` term
    removed): :math:`|g|/|\bar U|\le3\cdot10^{-4}` (measured <= 8.4e-6, the :math:`t^5`
    remainder: 1.3e-4 with t = 0.01, 0.03; the same check at the rescaled linear optimum, 1.2 %
    away, gives 9e-3 to 1.2e-2); the even parts are positive and scale as :math:`t^2`
    (ratio 9: a local minimum)."""
    res = work_optimum
    c = np.concatenate([res.a, res.b])
    U0 = res.mean_speed
    k = c.size // 2
    gauge = np.concatenate([-c[k:], c[:k]])                 # d/dphi of time_shift(c, phi)
    basis = np.linalg.qr(np.stack([c, gauge], axis=1))[0]
    rng = np.random.default_rng(0)
    steps = (0.005, 0.015)
    _, _, w0 = _on_work_level(work_nlp, c, W_STAR)
    for _ in range(3):
        v = rng.standard_normal(c.size)
        v -= basis @ (basis.T @ v)
        v *= np.linalg.norm(c) / np.linalg.norm(v)
        odd, even = [], []
        for t in steps:
            up, dn = (_on_work_level(work_nlp, c + sg * t * v, W_STAR, w=w0)[1]["mean_speed"]
                      for sg in (1.0, -1.0))
            odd.append((up - dn) / (2 * abs(U0)))
            even.append(((up + dn) / 2 - U0) / abs(U0))
        g = (27 * odd[0] - odd[1]) / (24 * steps[0])
        assert abs(g) <= 3e-4, (g, odd)
        assert even[0] > 0 and 7.0 <= even[1] / even[0] <= 11.0, even


def test_work_only_optimum_verified_by_time_stepping(work_optimum):
    r"""Issue 4: every optimum re-verified from a straight fibre, here the work-only one, for
    the speed *and* the constraint.  ``method_a`` at 128 and 256 segments, Richardson with the
    declared space order.  Measured: the speed agrees to 7.3e-5 and the work to 1.3e-5 relative
    — the N = 16 collocation's own errors (its speed and work at N = 32 differ by 7.7e-5 and
    1.28e-5); asserted 5e-4 and 1e-4."""
    res = work_optimum
    order = get_formulation("method_a").space_order
    v = [verify_by_time_stepping(res.a, res.b, n=n) for n in (128, 256)]
    assert all(x["status"] == "success" for x in v)
    U_ts = richardson(v[0]["mean_speed"], v[1]["mean_speed"], order)
    assert abs(U_ts / res.mean_speed - 1) <= 5e-4, (U_ts, res.mean_speed)
    W_ts = richardson(*(_time_stepped_work(res.a, res.b, n) for n in (128, 256)), order)
    assert abs(W_ts / W_STAR - 1) <= 1e-4, W_ts


def test_optimum_beats_linear_optimum_evaluated_nonlinearly(medium_optimum):
    """IPOPT starts at the (scaled) linear optimum, so the optimum is at least as fast; at
    A = 1 the measured gain is ~0.1 % of the speed (nonlinear speed ~3.5 % below A^2 U_lin)."""
    for s in medium_optimum.steps:
        U, Ulin_nl = s["mean_speed"], s["nonlinear_speed_of_linear_optimum"]
        assert U <= Ulin_nl, s
        assert abs(U - Ulin_nl) <= 0.01 * abs(U)            # a small improvement
        assert abs(U) < abs(s["linear_optimum_speed"])        # nonlinear saturation


def test_time_shift_helpers():
    c = np.array([1.0, 0.2, -0.3, 0.5])
    assert np.allclose(time_shift(time_shift(c, 0.4), -0.4), c)
    d, phi = delta_modulo_time_shift(time_shift(c, 0.7), c)
    assert d <= 1e-12 and abs(phi + 0.7) <= 1e-12
    lin = linear_start(4, None, 1e-3, False)          # work-only start is gauged
    assert abs(np.linalg.norm(lin["a"]) - np.linalg.norm(lin["b"])) <= 1e-10


def test_time_stepper_reproduces_the_optimised_speed(medium_optimum):
    r"""method_a from a straight fibre, window [2, 4] (two periods after the transient),
    N = 128, 256 and Richardson (second order in space).  Measured: relative agreement
    ~4e-4 with the N = 16, K = 16 collocation optimum; asserted 2e-3."""
    res = medium_optimum
    v = [verify_by_time_stepping(res.a, res.b, n=n) for n in (128, 256)]
    assert all(x["status"] == "success" for x in v)
    rich = v[1]["mean_speed"] + (v[1]["mean_speed"] - v[0]["mean_speed"]) / 3.0
    assert abs(rich - res.mean_speed) <= 2e-3 * abs(res.mean_speed), (rich, res.mean_speed)
    assert abs(v[1]["speed_magnitude"] - abs(v[1]["mean_speed"])) <= 1e-3 * abs(v[1]["mean_speed"])


def test_forced_failure_is_a_status_not_an_exception():
    res = solve_nonlinear_optimum(amplitude=0.5, max_iter=1, **SMALL)
    assert res.status == "failed" and not res.converged
    assert res.steps[-1]["return_status"] == "Maximum_Iterations_Exceeded"
    assert len(res.steps) == 1                        # the continuation stops at the failure
    d = res.as_dict()
    assert d["status"] == "failed"


@pytest.mark.parametrize("bad", [dict(n=4), dict(k_max=0), dict(amplitude=float("nan")),
                                 dict(amplitude=-1.0), dict(work=-1.0), dict(work=float("inf")),
                                 dict(norm_constraint=False, amplitude=None),
                                 dict(norm_constraint=False, amplitude=1.0, work=1e-3)])
def test_bad_input_raises_value_error(bad):
    kw = dict(SMALL, amplitude=1.0)
    kw.update(bad)
    with pytest.raises(ValueError):
        solve_nonlinear_optimum(**kw)


def test_cli_json_and_exit_codes(capfd):
    rc = main(["optimize", "--n", "12", "--intervals", "8", "--k-max", "4", "--amplitude", "0.5",
               "--verify-n", "64", "--json"])
    out, err = capfd.readouterr()
    assert rc == 0 and err == ""
    d = json.loads(out.strip().splitlines()[-1])
    for key in ("status", "mean_speed", "work_per_period", "a", "b", "verified_mean_speed",
                "wall_time_s", "iterations", "constraint_violation", "n", "intervals", "k_max",
                "amplitude"):
        assert key in d, key
    assert d["status"] == "success" and d["solver_status"] == "Newton_KKT_Converged" and len(d["a"]) == 4
    assert abs(d["verified_mean_speed"] - d["mean_speed"]) <= 5e-3 * abs(d["mean_speed"])
    for argv in (["optimize", "--n", "4"], ["optimize", "--k-max", "0"],
                 ["optimize", "--amplitude", "nan"], ["optimize", "--amplitude", "-1"],
                 ["optimize", "--work", "-2"], ["optimize", "--no-norm-constraint"]):
        rc = main(argv)
        out, err = capfd.readouterr()
        assert rc == 2 and out == "" and len(err.strip().splitlines()) == 1, (argv, err)
