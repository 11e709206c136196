r"""General sharp tests of :mod:`rftbench.optimize` (issue 13, mutation testing, round 15).

``test_mutants_optimize.py`` was written against the survivors of two samples (seeds 13, 14);
these tests cover the module's categories as a whole, so that a fresh sample is caught too:

* every field of a continuation step record, of the result and of its ``details`` against an
  independent computation: the speeds and works by the transcription's own outputs
  (:meth:`PeriodicCollocation.outputs`, a second implementation of eq. ``basepoint``, the mean
  orientation and eq. ``work``) on a separately built NLP, the linear numbers by
  :func:`rftbench.linear.theory.quadratic_forms`, the distance modulo time shifts by a scan,
  IPOPT's own statistics and solutions captured by a spy on ``_run_ipopt``;
* the options of every path reaching IPOPT (spies on ``nlp_solver`` and ``casadi.nlpsol``),
  the documented defaults of :meth:`OptimalForcingNLP.nlp_solver` and the step's parameters
  (amplitude, work target, objective scale, phase row, box);
* the NLP's constraints, objective, explicit Jacobian and assembled Lagrangian Hessian against
  written-out formulas and CasADi's automatic derivatives for all six constraint sets x gauges;
* every fallback and rejection branch by planted failures (monkeypatched solver outputs);
* the small helpers (time shifts, gauge shift, continuation amplitudes, input messages, the
  IPOPT progress callback, the time-stepper verification with a stand-in formulation).

Sizes as in ``test_mutants_optimize.py``: N = 8, K = 4, k_max = 2 (each solve ~0.5-2 s); each
test does its own runs (a shared fixture would be attributed by mutmut to its first test).
"""
from __future__ import annotations

import math
import re

import casadi as ca
import numpy as np
import pytest

from rftbench import optimize as opt
from rftbench._util import InputError, Status
from rftbench.linear.theory import quadratic_forms

TINY = dict(n=8, intervals=4, k_max=2, solver="ipopt")   # the IPOPT path (reduced: test_optimize_reduced.py)
NW_AUX = 3                      # the three auxiliary scalars (d_x, d_y, thbar) after c


class _Spy:
    """Records the calls of ``_run_ipopt`` (its arguments and IPOPT's solution and stats),
    of ``OptimalForcingNLP.nlp_solver`` (the options) and ``newton_orbit`` (arguments and
    results) while calling the real functions."""

    def __init__(self, monkeypatch):
        self.ipopt, self.solvers, self.newton = [], [], []
        real_run, real_solver = opt._run_ipopt, opt.OptimalForcingNLP.nlp_solver
        real_newton = opt.OptimalForcingNLP.newton_orbit

        def run(S, nlp, w0, c0, q, lbx, lam, verbose, timing):
            sol, st = real_run(S, nlp, w0, c0, q, lbx, lam, verbose, timing)
            self.ipopt.append(dict(nlp=nlp, w0=np.array(w0), c0=np.array(c0), q=list(q),
                                   lbx=np.array(lbx), lam=lam, verbose=verbose,
                                   x=np.asarray(sol["x"]).ravel(), g=np.asarray(sol["g"]).ravel(),
                                   lam_g=np.asarray(sol["lam_g"]).ravel(),
                                   lam_x=np.asarray(sol["lam_x"]).ravel(), st=dict(st)))
            return sol, st

        def solver(nlp, norm_constraint, work_constraint, opts):
            self.solvers.append((norm_constraint, work_constraint, dict(opts)))
            return real_solver(nlp, norm_constraint, work_constraint, opts)

        def newton(nlp, c, guess=None, **kw):
            out = real_newton(nlp, c, guess=guess, **kw)
            self.newton.append(dict(c=np.array(c), guess=None if guess is None else np.array(guess),
                                    out=out))
            return out

        monkeypatch.setattr(opt, "_run_ipopt", run)
        monkeypatch.setattr(opt.OptimalForcingNLP, "nlp_solver", solver)
        monkeypatch.setattr(opt.OptimalForcingNLP, "newton_orbit", newton)


_TRANSCRIPTIONS: dict = {}


def _outputs(c, gamma=1.0, omega=2 * math.pi):
    """Speed, work, mean velocity and orientation of the periodic orbit of forcing ``c`` by
    the transcription alone (its own Newton solve and :meth:`PeriodicCollocation.outputs`,
    not the NLP's functionals): one transcription per (gamma, omega), its forcing replaced."""
    from rftbench.collocation import Collocation, PeriodicCollocation, PeriodicFilamentProblem
    from rftbench.model import Params, eigenmode_forcing

    c = np.asarray(c, dtype=float)
    forcing = eigenmode_forcing(c[None, :2], c[None, 2:], omega)
    if (gamma, omega) not in _TRANSCRIPTIONS:
        prob = PeriodicFilamentProblem(forcing, Params(gamma=gamma, omega=omega), 8)
        _TRANSCRIPTIONS[gamma, omega] = PeriodicCollocation(prob, Collocation(4, 3, "radau"))
    pc = _TRANSCRIPTIONS[gamma, omega]
    pc.set_forcing(forcing)
    sol = pc.solve(tol=1e-11)
    assert sol.converged, sol.return_status
    return sol.outputs


def _min_distance_scan(c, c_ref):
    """:math:`\\min_\\phi|J_\\phi c-c_{ref}|` and its argument by a grid scan + golden
    refinement (not the closed form of the code)."""
    from scipy.optimize import minimize_scalar

    f = lambda p: np.linalg.norm(opt.time_shift(c, p) - c_ref)         # noqa: E731
    grid = np.linspace(-math.pi, math.pi, 721)
    p0 = grid[int(np.argmin([f(p) for p in grid]))]
    res = minimize_scalar(f, bracket=(p0 - 9e-3, p0, p0 + 9e-3), tol=1e-12)
    return float(res.fun), float(res.x)


def _smallest_gauge_root(c):
    r"""The smallest :math:`|\phi|` with :math:`|a(\phi)|=|b(\phi)|` (sign changes of
    :math:`|a|^2-|b|^2` on a grid of spacing 1e-3, written out)."""
    k = c.size // 2
    p = np.linspace(-math.pi, math.pi, 6284)[:, None]
    a, b = np.cos(p) * c[:k] - np.sin(p) * c[k:], np.sin(p) * c[:k] + np.cos(p) * c[k:]
    f = np.sum(a * a, axis=1) - np.sum(b * b, axis=1)
    i = np.flatnonzero(np.sign(f[1:]) != np.sign(f[:-1]))
    return float(np.min(np.abs(p[i, 0])))


# --- the continuation's records, the result and its details ---------------------------------

def test_phase_gauge_continuation_every_field_and_option(monkeypatch):
    r"""Norm constraint, phase gauge, continuation ``[0.1, 0.2, 0.9]`` to A = 0.3 (the last
    amplitude is replaced by the target), gamma = 0.8 and non-default solver options.

    Checked against independent computations: each step's speeds and works by the
    transcription's outputs of the orbit re-solved at the step's coefficients (to 1e-7
    relative, the scale of the step's constraint tolerance 1e-8; measured <= 7.5e-13), the
    linear numbers by the quadratic forms, the coefficient distances by a scan (measured
    agreement 6e-14 relative, the phase to 3e-10 rad; asserted 1e-6 and 1e-5),
    the iterations, violations and timing by IPOPT's captured statistics; the options and
    parameters every IPOPT call receives; the Newton start guesses; the progress lines."""
    A, amps, gamma = 0.3, [0.1, 0.2, 0.3], 0.8
    spy, msgs = _Spy(monkeypatch), []
    r = opt.solve_nonlinear_optimum(amplitude=A, amplitudes=[0.1, 0.2, 0.9], gamma=gamma, tol=1e-8,
                                    constraint_tol=1e-8, max_iter=150, bound_factor=50.0,
                                    max_wall_time=1e3, lbfgs_history=7, start_mu=1e-4,
                                    progress=msgs.append, **TINY)
    k = 2
    Q, D = quadratic_forms(1, k, 2 * math.pi, gamma)
    c_lin = np.concatenate([r.linear["a"], r.linear["b"]])
    # the linear start: case 8 at the target, |a| = |b| = A
    assert np.linalg.norm(r.linear["a"]) == pytest.approx(A, rel=1e-12)
    assert np.linalg.norm(r.linear["b"]) == pytest.approx(A, rel=1e-12)
    assert r.linear["U"] == pytest.approx(c_lin @ Q @ c_lin, rel=1e-12)
    assert r.linear["W"] == pytest.approx(c_lin @ D @ c_lin, rel=1e-12)
    assert r.linear["U_unit"] == pytest.approx(r.linear["U"] / A ** 2, rel=1e-12)

    assert r.status is Status.SUCCESS and r.converged
    assert [s["amplitude"] for s in r.steps] == pytest.approx(amps, rel=1e-14)
    amps = [s["amplitude"] for s in r.steps]
    A = r.linear["amplitude"]                  # the target: sqrt((|a|^2 + |b|^2) / 2)
    assert len(spy.ipopt) == 6 and len(spy.solvers) == 6
    nw = spy.ipopt[0]["nlp"].pc.nw
    c_prev = w_prev = None
    for j, (s, Aj) in enumerate(zip(r.steps, amps)):
        st1, st2 = spy.ipopt[2 * j], spy.ipopt[2 * j + 1]
        sig = Aj / A
        c_lin_j = c_lin * sig
        # --- the options of the two stages
        o1, o2 = spy.solvers[2 * j][2], spy.solvers[2 * j + 1][2]
        assert spy.solvers[2 * j][:2] == spy.solvers[2 * j + 1][:2] == (True, False)
        for o in (o1, o2):
            assert (o["max_iter"], o["tol"], o["constraint_tol"], o["verbose"], o["lbfgs_history"],
                    o["hessian"], o["max_wall_time"]) == (150, 1e-8, 1e-8, False, 7, "exact", 1e3)
            assert o["iteration_callback"] is not None
        assert o1["gauge"] == "phase" and o1["warm"] is (j > 0)
        assert o1["mu_init"] == (1e-4 if j == 0 else None)
        assert o2["polish"] is True and o2["warm"] is False and o2.get("gauge", "norm") == "norm"
        # --- the starts: scaled linear optimum, then the previous optimum scaled by A_j/A_{j-1}
        c0 = c_lin_j if j == 0 else c_prev * (Aj / amps[j - 1])
        np.testing.assert_allclose(st1["c0"], c0, rtol=1e-13, atol=1e-15)
        first = [n for n in spy.newton if np.allclose(n["c"], c0, rtol=1e-13, atol=1e-15)][0]
        if j == 0:
            assert first["guess"] is None
        else:
            np.testing.assert_allclose(first["guess"], w_prev * (Aj / amps[j - 1]), rtol=1e-13)
        np.testing.assert_allclose(st1["w0"], first["out"][0], rtol=0, atol=0)
        # --- the step's NLP parameters: A_j^2, W of the scaled linear optimum, |U_lin| A_j^2,
        # the phase row t / |t|^2, t = (-b0, a0)
        U_lin_j = r.linear["U_unit"] * Aj ** 2
        assert st2["q"] == pytest.approx([Aj ** 2, r.linear["W"] * sig ** 2, abs(U_lin_j)], rel=1e-13)
        t = np.concatenate([-c0[k:], c0[:k]])
        assert st1["q"] == pytest.approx(st2["q"] + list(t / (t @ t)), rel=1e-13)
        # --- the box (set at the step's Newton start, for both stages): |w_i| <= 50 max|w0|,
        # |c_k| <= 1.001 A_j, the auxiliary scalars unbounded
        for call in (st1, st2):
            lbx = call["lbx"]
            assert lbx.size == nw + 2 * k + NW_AUX
            np.testing.assert_allclose(lbx[:nw], -50.0 * np.max(np.abs(st1["w0"])), rtol=1e-15)
            np.testing.assert_allclose(lbx[nw:nw + 2 * k], -1.001 * Aj, rtol=1e-15)
            assert np.all(lbx[nw + 2 * k:] == -np.inf)
        # --- multipliers: stage 1 warm from the previous stage 1, the polish from none
        if j == 0:
            assert st1["lam"] is None
        else:
            prev = spy.ipopt[2 * j - 2]
            np.testing.assert_array_equal(st1["lam"][0], prev["lam_g"])
            np.testing.assert_array_equal(st1["lam"][1], prev["lam_x"])
        assert st2["lam"] is None
        # --- stage 2 starts from the stage-1 optimum shifted onto |a| = |b| (smallest shift)
        c1 = st1["x"][nw:nw + 2 * k]
        phi = s["shift_to_gauge"]
        np.testing.assert_allclose(st2["c0"], opt.time_shift(c1, phi), rtol=1e-13, atol=1e-15)
        assert abs(phi) <= _smallest_gauge_root(c1) + 1e-3
        # --- statuses and iterations from IPOPT's own statistics
        assert s["phase_gauge_return_status"] == st1["st"]["return_status"] == "Solve_Succeeded"
        assert s["return_status"] == st2["st"]["return_status"] == "Solve_Succeeded"
        assert s["status"] is Status.SUCCESS
        assert s["phase_gauge_iterations"] == st1["st"]["iter_count"]
        assert s["polish_iterations"] == st2["st"]["iter_count"]
        assert s["iterations"] == st1["st"]["iter_count"] + st2["st"]["iter_count"]
        assert s["constraint_violation"] == np.max(np.abs(st2["g"])) <= 1e-8
        assert s["collocation_violation"] == pytest.approx(np.max(np.abs(st2["g"][:nw])),
                                                           rel=1e-6, abs=1e-13)
        # --- the step's coefficients are the polish's solution
        c = st2["x"][nw:nw + 2 * k]
        assert s["a"] == c[:k].tolist() and s["b"] == c[k:].tolist()
        assert s["norm_a"] == pytest.approx(math.sqrt(c[:k] @ c[:k]), rel=1e-15)
        assert s["norm_b"] == pytest.approx(math.sqrt(c[k:] @ c[k:]), rel=1e-15)
        # --- speeds and works: the orbit re-solved at c, by the transcription's outputs
        out = _outputs(c, gamma)
        assert s["mean_speed"] == pytest.approx(out["mean_speed_body"], rel=1e-7)
        assert s["work_per_period"] == pytest.approx(out["work_per_period"], rel=1e-7)
        assert s["speed_magnitude"] == pytest.approx(out["speed_magnitude"], rel=1e-7)
        out_lin = _outputs(c_lin_j, gamma)
        assert s["nonlinear_speed_of_linear_optimum"] == pytest.approx(out_lin["mean_speed_body"],
                                                                       rel=1e-9)
        assert s["nonlinear_work_of_linear_optimum"] == pytest.approx(out_lin["work_per_period"],
                                                                      rel=1e-9)
        assert s["linear_speed_of_coefficients"] == pytest.approx(c @ Q @ c, rel=1e-12)
        assert s["linear_work_of_coefficients"] == pytest.approx(c @ D @ c, rel=1e-12)
        assert s["linear_optimum_speed"] == pytest.approx(c_lin_j @ Q @ c_lin_j, rel=1e-12)
        assert s["linear_optimum_work"] == pytest.approx(c_lin_j @ D @ c_lin_j, rel=1e-12)
        # --- distances to the scaled linear optimum
        assert s["delta_coefficients"] == pytest.approx(np.linalg.norm(c - c_lin_j), rel=1e-12)
        assert s["relative_delta_coefficients"] == pytest.approx(
            np.linalg.norm(c - c_lin_j) / (math.sqrt(2) * Aj), rel=1e-9)
        dmin, pmin = _min_distance_scan(c, c_lin_j)
        assert s["delta_modulo_time_shift"] == pytest.approx(dmin, rel=1e-6, abs=1e-12)
        assert s["phase_shift"] == pytest.approx(pmin, abs=1e-5)
        assert s["newton_start_converged"] is True
        assert 0.0 < s["wall_time_s"] < r.wall_time_s
        # --- progress: one line before and one after the step (the start's Newton numbers)
        _, nok, nviol, nit = first["out"]
        assert f"step {j + 1}/3: amplitude {Aj:.4g} (Newton start: ok, {nit} it, violation " \
               f"{nviol:.2e})" in msgs
        assert (f"  -> success (Solve_Succeeded, {st2['st']['iter_count']} it, violation "
                f"{s['constraint_violation']:.2e}): U = {s['mean_speed']:.8g} (linear optimum "
                f"{U_lin_j:.8g})") in msgs
        c_prev, w_prev = c, st2["x"][:nw]
    # --- the result: the last step, IPOPT's totals, the inputs
    last, fin = r.steps[-1], spy.ipopt[-1]
    assert (r.n, r.intervals, r.degree, r.scheme, r.k_max, r.norm_constraint, r.work_target) == \
        (8, 4, 3, "radau", 2, True, None)
    assert r.amplitude == amps[-1] == A and r.return_status == "Solve_Succeeded"
    assert r.iterations == sum(call["st"]["iter_count"] for call in spy.ipopt)
    assert (r.constraint_violation, r.mean_speed, r.work_per_period) == \
        (last["constraint_violation"], last["mean_speed"], last["work_per_period"])
    assert r.a.tolist() == last["a"] and r.b.tolist() == last["b"]
    np.testing.assert_array_equal(r.w, fin["x"][:nw])
    assert sum(s["wall_time_s"] for s in r.steps) <= r.wall_time_s
    dt = r.details
    out = _outputs(fin["x"][nw:nw + 2 * k], gamma)
    assert dt["mean_velocity"] == pytest.approx(np.array(out["displacement_per_period"])
                                                / out["period"], rel=1e-6)
    assert dt["mean_orientation"] == pytest.approx(out["mean_orientation"], rel=1e-6)
    for key in ("speed_magnitude", "linear_speed_of_coefficients", "linear_optimum_speed",
                "nonlinear_speed_of_linear_optimum", "delta_coefficients", "delta_modulo_time_shift"):
        assert dt[key] == last[key], key
    assert dt["n_unknowns"] == nw + 2 * k + NW_AUX == fin["x"].size
    assert (dt["gamma"], dt["omega"]) == (gamma, 2 * math.pi)
    assert dt["objective"] == "minimise D.e(thbar)/T (negative = leftward)"
    timing = {}
    for call in spy.ipopt:
        for key, v in call["st"].items():
            if key.startswith(("t_wall_", "t_proc_")):
                timing[key] = timing.get(key, 0.0) + float(v)
    assert dt["ipopt_timing_s"] == pytest.approx(timing, rel=1e-12) and timing


@pytest.mark.parametrize("norm_constraint", [False, True])
def test_work_constrained_step_records_and_progress(monkeypatch, norm_constraint):
    r"""Work only (gauge ``norm`` by ``auto``: the stated NLP once, box 1.5 A) and norm +
    work with ``gauge='norm'`` (box 1.001 A): one step at the target, with progress (the
    progress callback's constraint count differs per constraint set; a wrong one makes
    CasADi refuse the callback).  The work constraint holds (W = W* to 1e-7) and the
    parameters are :math:`(A^2,W^*,|U^{lin}|)`; no phase-gauge fields are recorded."""
    spy, msgs = _Spy(monkeypatch), []
    if norm_constraint:
        A = 0.25
        W = 0.9 * opt.linear_start(2, A, None, True)["W"]
        r = opt.solve_nonlinear_optimum(amplitude=A, work=W, gauge="norm", amplitudes=[A],
                                        progress=msgs.append, **TINY)
    else:
        W = 1e-3
        r = opt.solve_nonlinear_optimum(norm_constraint=False, amplitude=None, work=W,
                                        progress=msgs.append, **TINY)
    Q, D = quadratic_forms(1, 2, 2 * math.pi, 1.0)
    c_lin = np.concatenate([r.linear["a"], r.linear["b"]])
    A = r.linear["amplitude"]
    assert A == pytest.approx(math.sqrt(0.5 * (c_lin @ c_lin)), rel=1e-14)
    assert r.linear["W"] == pytest.approx(W, rel=1e-7)
    assert r.converged and len(r.steps) == 1 and len(spy.ipopt) == 1
    s, call = r.steps[0], spy.ipopt[0]
    assert r.work_target == W and r.norm_constraint is norm_constraint and r.amplitude == A
    assert "gauge" not in spy.solvers[0][2] and spy.solvers[0][:2] == (norm_constraint, True)
    assert call["q"] == pytest.approx([A ** 2, W, abs(c_lin @ Q @ c_lin)], rel=1e-12)
    nw = call["nlp"].pc.nw
    np.testing.assert_allclose(call["lbx"][nw:nw + 4], -(1.001 if norm_constraint else 1.5) * A,
                               rtol=1e-15)
    assert np.all(np.isinf(call["lbx"][:nw]))          # bound_factor None: no box on the orbit
    for key in ("phase_gauge_return_status", "phase_gauge_iterations", "polish_iterations",
                "shift_to_gauge"):
        assert key not in s
    assert s["iterations"] == call["st"]["iter_count"] == r.iterations
    c = call["x"][nw:nw + 4]
    out = _outputs(c)
    assert s["work_per_period"] == pytest.approx(W, rel=1e-7)
    assert s["work_per_period"] == pytest.approx(out["work_per_period"], rel=1e-7)
    assert s["mean_speed"] == pytest.approx(out["mean_speed_body"], rel=1e-7)
    assert s["linear_optimum_work"] == pytest.approx(c_lin @ D @ c_lin, rel=1e-12)
    assert s["linear_optimum_speed"] == pytest.approx(c_lin @ Q @ c_lin, rel=1e-12)
    assert msgs[0].startswith("step 1/1: amplitude ") and msgs[-1].startswith("  -> success (")


# --- the adaptive direct step: arguments of the two attempts --------------------------------

def test_adaptive_passes_every_option_and_falls_back(monkeypatch):
    r"""``amplitudes='adaptive'``: the direct attempt gets every argument of the call, the
    resolved gauge, ``amplitudes=[1.0]``, ``min(max_iter, ADAPTIVE_MAX_ITER)`` and
    ``tol * ADAPTIVE_TOL_FACTOR``; when it is not an optimum the default sequence runs with
    the caller's ``max_iter``/``tol``; ``details['adaptive']`` records the direct attempt.
    Planted results (no solve): the recursive calls go to a recorder."""
    real = opt.solve_nonlinear_optimum
    calls = []

    def planted(status, amp, its):
        return opt.NonlinearOptimum(status, f"ret-{its}", its, 0.0, -1.0, 1.0, np.zeros(2),
                                    np.zeros(2), amp, 8, 4, 2, "legendre", 2, True, None, {}, [],
                                    0.0, {})

    def fake(**kw):
        calls.append(kw)
        return planted(Status.FAILED, 0.3, 11) if len(calls) == 1 else planted(Status.SUCCESS, 0.3, 22)

    monkeypatch.setattr(opt, "solve_nonlinear_optimum", fake)
    prog = lambda m: None                                                # noqa: E731
    given = dict(n=8, intervals=4, k_max=2, amplitude=0.3, work=None, norm_constraint=True,
                 degree=2, scheme="legendre", constraint_tol=2e-9, gamma=0.9, omega=5.0,
                 progress=prog, verbose=True, max_wall_time=77.0, bound_factor=3.0,
                 hessian="limited-memory", lbfgs_history=9, cache=False, hessian_ad="sx",
                 start_mu=1e-3, m_max=1)
    r = real(amplitudes="adaptive", max_iter=500, tol=1e-6, gauge="auto", **given)
    assert len(calls) == 2
    want = dict(given, gauge="phase", solver="ipopt")      # limited-memory: IPOPT's only
    direct, seq = calls
    assert direct == dict(want, amplitudes=[1.0], max_iter=opt.ADAPTIVE_MAX_ITER,
                          tol=1e-6 * opt.ADAPTIVE_TOL_FACTOR)
    assert seq == dict(want, max_iter=500, tol=1e-6)
    assert r.status is Status.SUCCESS and r.iterations == 22
    assert r.details["adaptive"] == {"amplitudes": [0.3], "status": "failed",
                                     "return_status": "ret-11", "iterations": 11, "fallback": True}
    assert r.wall_time_s > 0.0
    # a converged direct step is the result; max_iter below the cap is kept
    calls.clear()
    monkeypatch.setattr(opt, "solve_nonlinear_optimum",
                        lambda **kw: calls.append(kw) or planted(Status.ACCEPTABLE, 0.3, 5))
    r = real(amplitudes="adaptive", max_iter=20, tol=1e-6, gauge="norm", **given)
    assert len(calls) == 1 and calls[0]["max_iter"] == 20 and calls[0]["gauge"] == "norm"
    assert r.status is Status.ACCEPTABLE and r.details["adaptive"]["fallback"] is False
    assert r.details["adaptive"]["status"] == "acceptable"


# --- planted solver outcomes: every branch of a step --------------------------------------

def _planted_run(monkeypatch, edit):
    """``_run_ipopt`` whose result of the stated NLP (``len(q) == 3``; or of the phase stage
    with ``stage1=True`` in ``edit``'s signature) is edited by ``edit(sol, st, nlp, stage1)``."""
    real = opt._run_ipopt

    def run(S, nlp, w0, c0, q, lbx, lam, verbose, timing):
        sol, st = real(S, nlp, w0, c0, q, lbx, lam, verbose, timing)
        sol = {key: np.asarray(v).ravel().copy() for key, v in sol.items()}
        return edit(sol, dict(st), nlp, len(q) > 3)

    monkeypatch.setattr(opt, "_run_ipopt", run)


def test_acceptable_ipopt_level_is_an_acceptable_optimum(monkeypatch):
    """Planted: ``Solved_To_Acceptable_Level`` after 0 iterations (a start already at the
    optimum): an ``acceptable`` optimum, 0 iterations counted."""
    _planted_run(monkeypatch, lambda sol, st, nlp, s1: (
        sol, dict(st, return_status="Solved_To_Acceptable_Level", iter_count=0)))
    r = opt.solve_nonlinear_optimum(amplitude=0.25, gauge="norm", **TINY)
    assert r.status is Status.ACCEPTABLE and r.converged and r.steps[0]["status"] is Status.ACCEPTABLE
    assert r.return_status == "Solved_To_Acceptable_Level"
    assert r.iterations == r.steps[0]["iterations"] == 0


@pytest.mark.parametrize("planted, status, viol", [(2e-9, Status.FAILED, 2e-9),
                                                   (1e-9, Status.SUCCESS, 1e-9),
                                                   (math.nan, Status.FAILED, math.inf)])
def test_violation_against_the_tolerance(monkeypatch, planted, status, viol):
    """Planted: one constraint value (the last row) at ``Solve_Succeeded``: twice the default
    ``constraint_tol`` 1e-9 is ``failed``, exactly 1e-9 an optimum (``<=``), NaN an infinite
    violation and ``failed``."""
    def edit(sol, st, nlp, s1):
        sol["g"][-1] = planted
        return sol, st
    _planted_run(monkeypatch, edit)
    r = opt.solve_nonlinear_optimum(amplitude=0.25, gauge="norm", **TINY)
    s = r.steps[0]
    assert s["constraint_violation"] == viol and s["return_status"] == "Solve_Succeeded"
    assert s["status"] is status and r.status is status and r.constraint_violation == viol


def test_negative_work_is_rejected(monkeypatch):
    """Planted: the stated NLP's point evaluated with zero work per period (W <= 0 is not
    an orbit of the model): ``failed`` with the reason."""
    real_eval = opt.OptimalForcingNLP.evaluate
    flag = {}

    def edit(sol, st, nlp, s1):
        flag["x"] = sol["x"][nlp.pc.nw:nlp.pc.nw + 4].copy()
        return sol, st

    def evaluate(nlp, w, c):
        ev = real_eval(nlp, w, c)
        if "x" in flag and np.array_equal(np.asarray(c), flag["x"]):
            ev["work_per_period"] = 0.0
        return ev

    _planted_run(monkeypatch, edit)
    monkeypatch.setattr(opt.OptimalForcingNLP, "evaluate", evaluate)
    r = opt.solve_nonlinear_optimum(amplitude=0.25, gauge="norm", **TINY)
    s = r.steps[0]
    assert s["status"] is Status.FAILED and r.status is Status.FAILED
    assert s["return_status"] == "Solve_Succeeded; rejected: work per period 0 <= 0"
    assert s["work_per_period"] == 0.0


def test_a_non_finite_point_records_no_orbit_numbers(monkeypatch):
    """Planted: a NaN coefficient in IPOPT's point: speed and work NaN, the collocation
    violation infinite, no speed magnitude, and no mean velocity or orientation in the
    details (the work test rejects it: NaN is not > 0)."""
    def edit(sol, st, nlp, s1):
        sol["x"][nlp.pc.nw] = math.nan
        return sol, st
    _planted_run(monkeypatch, edit)
    r = opt.solve_nonlinear_optimum(amplitude=0.25, gauge="norm", **TINY)
    s = r.steps[0]
    assert math.isnan(s["mean_speed"]) and math.isnan(s["work_per_period"])
    assert s["collocation_violation"] == math.inf and "speed_magnitude" not in s
    assert s["return_status"] == "Solve_Succeeded; rejected: work per period nan <= 0"
    assert r.details["mean_velocity"] is None and r.details["mean_orientation"] is None
    assert r.details["speed_magnitude"] is None and r.status is Status.FAILED


def test_a_failed_first_step_stops_the_continuation(monkeypatch):
    """Planted: the first of two steps ``Maximum_Iterations_Exceeded``: one step recorded,
    the result ``failed`` with that step's numbers."""
    _planted_run(monkeypatch, lambda sol, st, nlp, s1: (
        sol, dict(st, return_status="Maximum_Iterations_Exceeded")))
    r = opt.solve_nonlinear_optimum(amplitude=0.5, gauge="norm", **TINY)
    assert len(r.steps) == 1 and r.steps[0]["amplitude"] == 0.25
    assert r.status is Status.FAILED and r.amplitude == 0.25
    assert r.mean_speed == r.steps[0]["mean_speed"] and math.isfinite(r.mean_speed)


def test_a_failed_phase_stage_solves_the_stated_nlp_from_the_start(monkeypatch):
    """Planted: stage 1 (phase condition) returns ``Maximum_Iterations_Exceeded`` after 0
    iterations (as after a wall-time stop): no shift, the stated NLP is solved from the step's
    start with the ordinary (not polish) options, and the step counts both stages'
    iterations."""
    spy = _Spy(monkeypatch)
    real = opt._run_ipopt

    def run(S, nlp, w0, c0, q, lbx, lam, verbose, timing):
        sol, st = real(S, nlp, w0, c0, q, lbx, lam, verbose, timing)
        return sol, (dict(st, return_status="Maximum_Iterations_Exceeded", iter_count=0)
                     if len(q) > 3 else st)

    monkeypatch.setattr(opt, "_run_ipopt", run)
    r = opt.solve_nonlinear_optimum(amplitude=0.25, **TINY)
    s = r.steps[0]
    assert s["phase_gauge_return_status"] == "Maximum_Iterations_Exceeded"
    assert "shift_to_gauge" not in s
    assert len(spy.ipopt) == 2
    np.testing.assert_array_equal(spy.ipopt[1]["c0"], spy.ipopt[0]["c0"])
    np.testing.assert_array_equal(spy.ipopt[1]["w0"], spy.ipopt[0]["w0"])
    assert "polish" not in spy.solvers[1][2] and spy.solvers[1][2]["warm"] is False
    its = spy.ipopt[1]["st"]["iter_count"]          # the stated NLP's; stage 1 planted 0
    assert s["phase_gauge_iterations"] == 0 and s["polish_iterations"] == its
    assert s["iterations"] == r.iterations == its
    assert r.converged


def test_a_failed_newton_after_the_shift_skips_the_polish(monkeypatch):
    """Planted: the Newton re-solve from the time-shifted orbit fails: the stated NLP is
    solved from the step's start (not the shifted point), ``shift_to_gauge`` recorded."""
    spy = _Spy(monkeypatch)
    from rftbench.collocation import PeriodicCollocation

    real_tsg, shifted = PeriodicCollocation.time_shifted_guess, []
    spy_newton = opt.OptimalForcingNLP.newton_orbit

    def tsg(self, w, dt, p):
        shifted.append(real_tsg(self, w, dt, p))
        return shifted[-1]

    def newton(nlp, c, guess=None, **kw):
        w, ok, v, it = spy_newton(nlp, c, guess=guess, **kw)
        return (w, False, v, it) if any(guess is g for g in shifted) else (w, ok, v, it)

    monkeypatch.setattr(PeriodicCollocation, "time_shifted_guess", tsg)
    monkeypatch.setattr(opt.OptimalForcingNLP, "newton_orbit", newton)
    r = opt.solve_nonlinear_optimum(amplitude=0.25, **TINY)
    s = r.steps[0]
    assert len(shifted) == 1 and "shift_to_gauge" in s
    np.testing.assert_array_equal(spy.ipopt[1]["c0"], spy.ipopt[0]["c0"])
    assert "polish" not in spy.solvers[1][2]
    assert r.converged


def test_newton_start_falls_back_to_the_linear_guess(monkeypatch):
    """Planted: the Newton start from the previous orbit (step 2) fails; the start is then
    re-solved from the linear guess (``guess=None``) and used.  If both fail the step
    records ``newton_start_converged = False`` and the progress line says FAILED."""
    spy = _Spy(monkeypatch)
    spy_newton = opt.OptimalForcingNLP.newton_orbit
    failed = []

    def newton(nlp, c, guess=None, **kw):
        w, ok, v, it = spy_newton(nlp, c, guess=guess, **kw)
        if guess is not None and not failed:       # step 2's start from the previous orbit
            failed.append(1)
            return w, False, 1.0, it
        return w, ok, v, it

    monkeypatch.setattr(opt.OptimalForcingNLP, "newton_orbit", newton)
    r = opt.solve_nonlinear_optimum(amplitude=0.5, gauge="norm", **TINY)
    assert r.converged and r.steps[1]["newton_start_converged"] is True
    step2 = [n for n in spy.newton if np.allclose(n["c"], spy.ipopt[1]["c0"])]
    assert step2[0]["guess"] is not None and step2[1]["guess"] is None
    np.testing.assert_array_equal(spy.ipopt[1]["w0"], step2[1]["out"][0])

    msgs = []
    monkeypatch.setattr(opt.OptimalForcingNLP, "newton_orbit",
                        lambda nlp, c, guess=None, **kw: (lambda o: (o[0], False, 0.5, o[3]))(
                            spy_newton(nlp, c, guess=guess, **kw)))
    r = opt.solve_nonlinear_optimum(amplitude=0.25, gauge="norm", progress=msgs.append, **TINY)
    s = r.steps[0]
    assert s["newton_start_converged"] is False
    assert math.isnan(s["nonlinear_speed_of_linear_optimum"])
    assert math.isnan(s["nonlinear_work_of_linear_optimum"])
    assert "(Newton start: FAILED, " in msgs[0] and "violation 5.00e-01)" in msgs[0]


def test_inputs_checked_before_any_build(monkeypatch):
    """Every input message (exact text) and the norm constraint's default amplitude 1."""
    def stop(*a):
        raise AssertionError("no NLP may be built for bad input")
    monkeypatch.setattr(opt, "cached_nlp", stop)
    cases = [(dict(n=7), r"^n must be an integer >= 8, got 7$"),
             (dict(n=True), r"^n must be an integer >= 8, got True$"),
             (dict(n=8.5), r"^n must be an integer >= 8, got 8\.5$"),
             (dict(intervals=1), r"^intervals must be an integer >= 2, got 1$"),
             (dict(k_max=0), r"^k_max must be an integer >= 1, got 0$"),
             (dict(degree=0), r"^degree must be an integer >= 1, got 0$"),
             (dict(norm_constraint=False, amplitude=None),
              r"^no constraint: give --work and/or keep the norm constraint \(the speed is "
              r"unbounded otherwise\)$"),
             (dict(work=0.0), r"^work must be finite and > 0, got 0\.0$"),
             (dict(work=math.inf), r"^work must be finite and > 0, got inf$"),
             (dict(amplitude=math.nan), r"^amplitude must be finite and > 0, got nan$"),
             (dict(k_max=1), r"^k_max must be >= 2 with the norm constraint \(U = 0 for "
                             r"k_max = 1\)$"),
             (dict(gauge="x"), r"^gauge must be one of auto, norm, phase, got 'x'$"),
             (dict(amplitudes="fast"),
              r"^amplitudes must be a list of floats or 'adaptive', got 'fast'$")]
    for kw, msg in cases:
        with pytest.raises(InputError, match=msg):
            opt.solve_nonlinear_optimum(**{**TINY, "amplitude": 0.25, **kw})
    seen = {}

    class Stop(Exception):
        pass

    def fake(*args):
        seen["c"] = args[5]
        raise Stop
    monkeypatch.setattr(opt, "cached_nlp", fake)
    with pytest.raises(Stop):
        opt.solve_nonlinear_optimum(amplitude=None, **TINY)
    assert np.linalg.norm(seen["c"][:2]) == pytest.approx(1.0, rel=1e-14)
    # cache=False builds afresh, the class itself
    monkeypatch.setattr(opt, "OptimalForcingNLP", fake)
    with pytest.raises(Stop):
        opt.solve_nonlinear_optimum(amplitude=0.5, cache=False, **TINY)
    assert np.linalg.norm(seen["c"][:2]) == pytest.approx(0.5, rel=1e-14)


def test_documented_solver_defaults_and_arguments_reach_the_nlp(monkeypatch):
    r"""The signature's solver defaults reach the first IPOPT build (phase gauge by ``auto``
    with the norm constraint; ``max_iter`` 300, ``tol`` 1e-7, constraint tolerance 1e-9, quiet,
    the exact Hessian, 20 limited-memory pairs, ``mu_init`` = :data:`START_MU_INIT` = 1e-5, no
    wall-time limit, no box on the orbit, the cache); given ``gamma``, ``omega``, discretisation
    and ``hessian_ad`` reach the linear start and the NLP build (``cache=False``: the class)."""
    class Stop(Exception):
        pass

    spy = _Spy(monkeypatch)

    def stop(S, nlp, w0, c0, q, lbx, lam, verbose, timing):
        spy.ipopt.append(dict(lbx=np.array(lbx), nw=nlp.pc.nw, verbose=verbose))
        raise Stop

    monkeypatch.setattr(opt, "_run_ipopt", stop)
    opt.clear_nlp_cache()
    with pytest.raises(Stop):
        opt.solve_nonlinear_optimum(amplitude=0.25, **TINY)
    assert opt.START_MU_INIT == 1e-5
    o = spy.solvers[0][2]
    assert {key: o[key] for key in ("max_iter", "tol", "constraint_tol", "verbose", "hessian",
                                    "lbfgs_history", "gauge", "mu_init", "warm",
                                    "iteration_callback")} == \
        {"max_iter": 300, "tol": 1e-7, "constraint_tol": 1e-9, "verbose": False, "hessian": "exact",
         "lbfgs_history": 20, "gauge": "phase", "mu_init": 1e-5, "warm": False,
         "iteration_callback": None}
    assert "max_wall_time" not in o and spy.solvers[0][:2] == (True, False)
    call = spy.ipopt[0]
    assert np.all(call["lbx"][:call["nw"]] == -np.inf) and call["verbose"] is False
    assert len(opt._NLP_CACHE) == 1

    seen = {}
    real_ls = opt.linear_start

    def ls(*args):
        seen["ls"] = args
        return real_ls(*args)

    def build(*args):
        seen["nlp"] = args
        raise Stop

    monkeypatch.setattr(opt, "linear_start", ls)
    monkeypatch.setattr(opt, "OptimalForcingNLP", build)
    with pytest.raises(Stop):
        opt.solve_nonlinear_optimum(n=9, intervals=5, k_max=2, degree=2, scheme="legendre",
                                    amplitude=0.25, gamma=0.8, omega=5.0, hessian_ad="sx",
                                    cache=False)
    assert seen["ls"] == (2, 0.25, None, True, 0.8, 5.0, 1)
    args = seen["nlp"]
    assert args[:5] == (9, 5, 2, "legendre", 2) and args[6:] == (0.8, 5.0, "sx", 1)
    lin = real_ls(2, 0.25, None, True, 0.8, 5.0)
    np.testing.assert_array_equal(args[5], np.concatenate([lin["a"], lin["b"]]))
    for amps in ([0.1, 0.0, 0.25], [0.1, math.inf]):
        with pytest.raises(InputError, match="^continuation amplitudes must be finite and > 0$"):
            opt.solve_nonlinear_optimum(amplitude=0.25, amplitudes=amps, **TINY)


def test_resolution_message_names_the_n_needed():
    r"""k_max = 3 at N = 8: refused with the first unresolved rate's error, that of
    :math:`\psi_{k_{max}}`, and the least N resolving three modes (found here by a scan of
    :func:`resolved_modes`)."""
    kr, rel = opt.resolved_modes(8)
    n_min = next(n for n in range(9, 40) if opt.resolved_modes(n)[0] >= 3)
    msg = (f"k_max = 3 is not resolved at N = 8: the discrete relaxation rate of psi_{kr + 1} is "
           f"off by {rel[kr]:.2g} relative (of psi_3: {rel[2]:.2g}); N = 8 resolves k_max <= {kr} "
           f"(rates within 0.01); k_max = 3 needs N >= {n_min}")
    assert kr == 2
    with pytest.raises(InputError, match="^" + re.escape(msg) + "$"):
        opt.solve_nonlinear_optimum(n=8, intervals=4, k_max=3, amplitude=0.25)


# --- the NLP itself ------------------------------------------------------------------------

_NLPS: dict = {}


def _nlp_at(omega):
    """The N = 8, K = 4, k_max = 2 NLP at ``omega`` with the orbit of a forcing of amplitude
    ~0.6 (nonlinear), built once per test session (a module-level memo, not a fixture: each
    test that reads it also calls the code under test itself)."""
    if omega not in _NLPS:
        c = np.array([0.6, -0.5, 0.4, 0.7])
        nlp = opt.OptimalForcingNLP(8, 4, 3, "radau", 2, c, omega=omega)
        w, ok, viol, _ = nlp.newton_orbit(c)
        assert ok and viol <= 1e-10
        _NLPS[omega] = (nlp, w, c)
    return _NLPS[omega]


@pytest.fixture
def nlp_and_orbit():
    return _nlp_at(2 * math.pi)


@pytest.mark.parametrize("omega", [2 * math.pi, 3.0])
def test_functionals_against_the_transcription_outputs(omega):
    r"""At A ~ 0.6 (nonlinear) the NLP's speed, mean velocity, orientation and speed
    magnitude (and at omega = 2 pi the work per period) equal the transcription's
    :meth:`outputs` of the same orbit (a second implementation: ``centroid_velocity``,
    ``mean_angle``, ``integrands``) to 1e-12, at T = 1 and at T = 2 pi / 3; :math:`p=Mc` is
    the transcription's parameter vector of that forcing."""
    nlp, w, c = _nlp_at(omega)
    ev, out = nlp.evaluate(w, c), nlp.pc.outputs(w)
    T = out["period"]
    assert T == pytest.approx(2 * math.pi / omega, rel=1e-15)
    assert ev["mean_speed"] == pytest.approx(out["mean_speed_body"], rel=1e-12)
    if omega == 2 * math.pi:
        assert ev["work_per_period"] == pytest.approx(out["work_per_period"], rel=1e-12)
    assert ev["mean_velocity"] == pytest.approx([v / T for v in out["displacement_per_period"]],
                                                rel=1e-12)
    assert ev["mean_orientation"] == pytest.approx(out["mean_orientation"], rel=1e-12)
    assert ev["speed_magnitude"] == pytest.approx(out["speed_magnitude"], rel=1e-12)
    np.testing.assert_allclose(nlp.params_of(c), nlp.pc.parameters(), rtol=1e-13, atol=1e-13)
    assert nlp.scaled_violation(w, c) <= 1e-10
    assert nlp.scaled_violation(np.full_like(w, np.nan), c) == math.inf


@pytest.mark.parametrize("norm_constraint, work_constraint, gauge, omega",
                         [(True, False, "norm", 2 * math.pi), (True, True, "norm", 2 * math.pi),
                          (False, True, "norm", 2 * math.pi), (True, False, "phase", 2 * math.pi),
                          (True, True, "phase", 2 * math.pi), (False, True, "phase", 2 * math.pi),
                          (True, False, "norm", 3.0), (True, False, "phase", 3.0)])
def test_nlp_rows_jacobian_and_hessian(norm_constraint, work_constraint, gauge, omega):
    r"""The NLP's objective and constraint rows (``nlp_solver``'s docstring) at a perturbed
    point against the written-out formulas with the NLP's functionals; the explicit Jacobian
    against CasADi's automatic derivatives along random directions (forward and reverse) and
    the assembled Lagrangian Hessian against CasADi's automatic Hessian-vector products of
    :math:`\lambda_f f+\lambda_g^Tg` (random multipliers), to 1e-11 and 1e-10 relative (measured <= 1.2e-15
    and 5.2e-16).  At omega = 3 too (period T != 1), norm constraint only."""
    nlp, w, c = _nlp_at(omega)
    d, jac, hess = nlp._nlp_functions(norm_constraint, work_constraint, gauge, "exact")
    rng = np.random.default_rng(15)
    nw, k = nlp.pc.nw, 2
    x0 = np.concatenate([w * (1 + 1e-3 * rng.normal(size=nw)), c, [0.1, -0.2, 0.3]])
    nq = d["p"].numel() - 3 - 1 - nw                 # 1: gamma (nlp_parameters)
    assert nq == (4 if gauge == "phase" else 0)
    tq = rng.normal(size=nq)
    A2, Wt, fs = 0.5, 0.02, 0.03
    q = np.concatenate([[A2, Wt, fs], tq, [nlp.problem.gamma], nlp.pc.row_scale])
    np.testing.assert_array_equal(q, nlp.nlp_parameters(np.concatenate([[A2, Wt, fs], tq])))
    F = ca.Function("F", [d["x"], d["p"]], [d["f"], d["g"]])
    f, g = (np.asarray(v).ravel() for v in F(x0, q))
    wq, cq, aux = x0[:nw], x0[nw:nw + 4], x0[nw + 4:]
    ev = nlp.evaluate(wq, cq)
    assert f[0] == pytest.approx(aux[0] * math.cos(aux[2]) + aux[1] * math.sin(aux[2]), rel=1e-14)
    res = np.asarray(nlp.pc.residual(wq, nlp.params_of(cq))).ravel() * nlp.pc.row_scale
    np.testing.assert_allclose(g[:nw], res, rtol=1e-10, atol=1e-12)
    vx, vy = ev["mean_velocity"]
    want = [aux[0] - vx / fs, aux[1] - vy / fs, aux[2] - ev["mean_orientation"]]
    a, b = cq[:k], cq[k:]
    if gauge == "phase":
        want += ([cq @ cq / (2 * A2) - 1] if norm_constraint else []) + [tq @ cq]
    elif norm_constraint:
        want += [a @ a / A2 - 1, b @ b / A2 - 1]
    else:
        want += [(a @ a - b @ b) / Wt]
    if work_constraint:
        want += [ev["work_per_period"] / Wt - 1]
    assert g[nw:] == pytest.approx(want, rel=1e-10, abs=1e-12)

    # derivatives along random directions: J v (forward AD), J^T u (reverse AD), H v (forward
    # over reverse AD of the Lagrangian): every entry enters with probability one
    J = np.asarray(ca.densify(jac(x0, q)[1]))
    lf, lg = 1.3, rng.normal(size=g.size)
    ls, lgs = ca.MX.sym("lf"), ca.MX.sym("lg", g.size)
    v, u = ca.MX.sym("v", x0.size), ca.MX.sym("u", g.size)
    lag = ls * d["f"] + ca.dot(lgs, d["g"])
    AD = ca.Function("AD", [d["x"], d["p"], ls, lgs, v, u],
                     [ca.jtimes(d["g"], d["x"], v), ca.jtimes(d["g"], d["x"], u, True),
                      ca.jtimes(ca.gradient(lag, d["x"]), d["x"], v)])
    H = np.asarray(ca.densify(hess(x0, q, lf, lg)))
    assert np.array_equal(H, np.triu(H))
    H = H + np.triu(H, 1).T
    for _ in range(2):
        vv, uu = rng.normal(size=x0.size), rng.normal(size=g.size)
        Jv, Ju, Hv = (np.asarray(r).ravel() for r in AD(x0, q, lf, lg, vv, uu))
        assert np.linalg.norm(J @ vv - Jv) <= 1e-11 * np.linalg.norm(Jv)
        assert np.linalg.norm(J.T @ uu - Ju) <= 1e-11 * np.linalg.norm(Ju)
        assert np.linalg.norm(H @ vv - Hv) <= 1e-10 * np.linalg.norm(Hv)


def test_nlp_solver_options_reach_ipopt(nlp_and_orbit, monkeypatch):
    r"""The options of every path (spy on ``casadi.nlpsol``): the method's defaults (tol
    1e-8, constraint tolerance 1e-9 also for the acceptable level, acceptable tol 1e-5 after
    3 iterations, 200 iterations, METIS ordering, no scaling, quiet), the caller's values,
    ``mu_init``, the polish (mu 1e-6, 10 acceptable iterations, unbounded multiplier start),
    the warm start, the wall-time limit, the limited-memory Hessian and the callback; the
    exact Hessian and explicit Jacobian Functions handed over; unknown gauges refused."""
    nlp, _, _ = nlp_and_orbit
    nlp._nlp_solvers.clear()                  # built afresh here (the NLP is shared)
    seen = []
    real = ca.nlpsol

    def spy(name, plugin, problem, o):
        seen.append((name, plugin, dict(o)))
        return real(name, plugin, problem, o)

    monkeypatch.setattr(opt.ca, "nlpsol", spy)
    nlp.nlp_solver(True, False, {})
    name, plugin, o = seen[-1]
    assert (name, plugin) == ("optimal_forcing", "ipopt")
    base = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
            "ipopt.nlp_scaling_method": "none", "ipopt.tol": 1e-8,
            "ipopt.constr_viol_tol": 1e-9, "ipopt.acceptable_tol": 1e-5,
            "ipopt.acceptable_constr_viol_tol": 1e-9, "ipopt.acceptable_iter": 3,
            "ipopt.max_iter": 200, "ipopt.mumps_pivot_order": 5, "error_on_fail": False}
    fns = nlp._nlp_functions(True, False, "norm", "exact")
    assert o.pop("jac_g") is fns[1] and o.pop("hess_lag") is fns[2]
    assert o == base
    nlp.nlp_solver(False, True, {"tol": 1e-6, "constraint_tol": 1e-7, "acceptable_tol": 1e-4,
                                 "max_iter": 17, "mu_init": 1e-3, "verbose": True,
                                 "max_wall_time": 12})
    o = seen[-1][2]
    del o["jac_g"], o["hess_lag"]
    assert o == dict(base, **{"ipopt.print_level": 5, "ipopt.tol": 1e-6, "ipopt.constr_viol_tol": 1e-7,
                              "ipopt.acceptable_constr_viol_tol": 1e-7, "ipopt.acceptable_tol": 1e-4,
                              "ipopt.max_iter": 17, "ipopt.mu_init": 1e-3,
                              "ipopt.max_wall_time": 12.0})
    nlp.nlp_solver(True, False, {"polish": True})
    o = seen[-1][2]
    assert (o["ipopt.mu_init"], o["ipopt.constr_mult_init_max"], o["ipopt.acceptable_iter"]) == \
        (1e-6, 1e20, 10)
    nlp.nlp_solver(True, False, {"warm": True, "mu_init": 0.5})
    o = seen[-1][2]
    assert (o["ipopt.warm_start_init_point"], o["ipopt.mu_init"], o["ipopt.warm_start_bound_push"],
            o["ipopt.warm_start_mult_bound_push"]) == ("yes", 1e-6, 1e-9, 1e-9)
    nlp.nlp_solver(True, False, {"hessian": "limited-memory", "lbfgs_history": 4})
    o = seen[-1][2]
    assert (o["ipopt.hessian_approximation"], o["ipopt.limited_memory_max_history"]) == \
        ("limited-memory", 4) and "hess_lag" not in o
    assert nlp._nlp_functions(True, False, "norm", "limited-memory")[2] is None
    nlp.nlp_solver(True, False, {"hessian": "limited-memory"})
    assert seen[-1][2]["ipopt.limited_memory_max_history"] == 20
    n = len(seen)
    cb = opt._ipopt_iterations_callback(lambda s: None)(nlp.pc.nw + 7, nlp.pc.nw + 5)
    nlp.nlp_solver(True, False, {"iteration_callback": cb})
    assert seen[-1][2]["iteration_callback"] is cb and len(seen) == n + 1
    assert nlp.nlp_solver(True, False, {"polish": True}) is nlp.nlp_solver(True, False, {"polish": True})
    assert len(seen) == n + 1
    # one IPOPT instance per constraint set and option values
    m = len(seen)
    S1, S2 = nlp.nlp_solver(True, False, {"tol": 1e-5}), nlp.nlp_solver(True, False, {"tol": 1e-4})
    S3 = nlp.nlp_solver(True, True, {"tol": 1e-5})
    assert len({id(S1), id(S2), id(S3)}) == 3 and len(seen) == m + 3
    assert [o[2]["ipopt.tol"] for o in seen[m:]] == [1e-5, 1e-4, 1e-5]
    assert nlp.nlp_solver(True, False, {"tol": 1e-5}) is S1 and len(seen) == m + 3
    # "no callback" is not an option of the key: the same instance as without the entry
    assert nlp.nlp_solver(True, False, {"tol": 1e-5, "iteration_callback": None}) is S1
    with pytest.raises(InputError, match=r"^gauge must be one of norm, phase, got 'x'$"):
        nlp.nlp_solver(True, False, {"gauge": "x"})


def test_newton_orbit_tolerances_guess_and_failure(nlp_and_orbit, monkeypatch):
    r"""``newton_orbit``: CasADi's Newton at a tenth of ``tol`` with the given ``max_iter``;
    the default guess is the reference's linear guess scaled by :math:`|c|/|c_{ref}|`;
    ``converged`` needs the violation below ``tol`` (an iteration cap of 1 from a far guess
    is not converged, with the reported violation and iteration count)."""
    nlp, w, c = nlp_and_orbit
    pc = nlp.pc
    seen = {}
    real_ns, real_ig = type(pc).newton_solver, type(pc).initial_guess

    def ns(self, tol=1e-11, max_iter=50, **o):
        seen["ns"] = (tol, max_iter)
        return real_ns(self, tol=tol, max_iter=max_iter, **o)

    def ig(self, amplitude=1.0, **o):
        seen["ig"] = amplitude
        return real_ig(self, amplitude, **o)

    monkeypatch.setattr(type(pc), "newton_solver", ns)
    monkeypatch.setattr(type(pc), "initial_guess", ig)
    nlp.newton_orbit(c)
    assert seen["ns"] == (pytest.approx(1e-11, rel=1e-12), 50)       # tol 1e-10, 50 iterations
    w2, ok, viol, it = nlp.newton_orbit(0.5 * c, tol=1e-9, max_iter=30)
    assert seen == {"ns": (pytest.approx(1e-10, rel=1e-12), 30), "ig": pytest.approx(0.5, rel=1e-14)}
    assert ok and viol == pytest.approx(nlp.scaled_violation(w2, 0.5 * c), rel=1e-12) and it >= 1
    w3, ok, viol, it = nlp.newton_orbit(c, guess=np.zeros_like(w), max_iter=1)
    assert not ok and viol > 1e-10 and it == 1
    assert viol == pytest.approx(nlp.scaled_violation(w3, c), rel=1e-12)


def test_reset_cache_keys_and_hessian_ad(monkeypatch):
    """``cached_nlp``: one instance per (N, K, d, scheme, k_max, omega, AD); a hit is
    reset to the new reference forcing and gamma (its parameters those of the new coefficients);
    ``hessian_ad`` validated with the exact message."""
    opt.clear_nlp_cache()
    c1, c2 = np.array([0.2, 0.1, 0.1, -0.2]), np.array([0.1, 0.3, -0.2, 0.05])
    a = opt.cached_nlp(8, 4, 3, "radau", 2, c1)
    b = opt.cached_nlp(8, 4, 3, "radau", 2, c2)
    assert a is b and np.array_equal(b.c_ref, c2)
    np.testing.assert_allclose(b.pc.parameters(), b.params_of(c2), rtol=1e-13, atol=1e-14)
    assert b.problem.forcing.omega == 2 * math.pi and b.problem.gamma == 1.0
    # gamma is an NLP parameter: the same instance, re-pointed (and back)
    g = opt.cached_nlp(8, 4, 3, "radau", 2, c1, gamma=0.5)
    assert g is a and a.problem.gamma == 0.5 and np.array_equal(a.c_ref, c1)
    assert a.params_of(c1)[-2] == 0.5 and a.pc.row_scale is None
    a.ensure_scaling(a.pc.initial_guess(1.0), c1)
    assert a.nlp_parameters([1.0, 2.0, 3.0])[3] == 0.5
    assert opt.cached_nlp(8, 4, 3, "radau", 2, c1).problem.gamma == 1.0
    built = []
    monkeypatch.setattr(opt, "OptimalForcingNLP",
                        lambda *args: built.append(args) or object())
    for kw in (dict(omega=3.0), dict(hessian_ad="sx")):
        opt.cached_nlp(8, 4, 3, "radau", 2, c1, **kw)
    for args in [(9, 4, 3, "radau"), (8, 5, 3, "radau"), (8, 4, 2, "radau"), (8, 4, 3, "legendre")]:
        opt.cached_nlp(*args, 2, c1)
    assert len(built) == 6
    assert built[0][6:] == (1.0, 3.0, "mx", 1)
    assert built[1][6:] == (1.0, 2 * math.pi, "sx", 1)
    opt.clear_nlp_cache()
    assert len(opt._NLP_CACHE) == 0
    monkeypatch.undo()
    with pytest.raises(InputError, match=r"^hessian_ad must be one of mx, sx, got 'ad'$"):
        opt.OptimalForcingNLP(8, 4, 3, "radau", 2, c1, hessian_ad="ad")
    plain = opt.OptimalForcingNLP(8, 4, 3, "radau", 2, [1, 0, 0, 1])
    assert (plain.problem.gamma, plain.problem.forcing.omega, plain.hessian_ad) == (1.0, 2 * math.pi, "mx")
    assert b.hessian_ad == "mx"
    nlp = opt.OptimalForcingNLP(8, 4, 3, "radau", 2, c1, gamma=0.7, omega=3.0)
    assert (nlp.problem.gamma, nlp.problem.forcing.omega, nlp.k_max) == (0.7, 3.0, 2)
    assert nlp.reset(c2) is nlp and nlp.problem.forcing.omega == 3.0
    np.testing.assert_allclose(nlp.pc.parameters(), nlp.params_of(c2), rtol=1e-13, atol=1e-14)


# --- _run_ipopt, the progress callback, helpers ------------------------------------------

def test_run_ipopt_arguments_and_timing():
    """A stand-in solver: the start (orbit, coefficients, auxiliary scalars ``D/(T f_s)`` and
    the mean orientation), parameters + gamma + row scale, equality bounds, the symmetric box and the
    multipliers reach it; timing statistics are summed over calls, other stats left out."""
    from types import SimpleNamespace

    class S:
        def __init__(self):
            self.args = []

        def __call__(self, **args):
            self.args.append(args)
            return {"x": 1}

        def stats(self):
            return {"t_wall_total": 1.5, "t_proc_nlp_f": 0.25, "iter_count": 4, "return_status": "x"}

    nlp = SimpleNamespace(
        evaluate=lambda w, c: {"mean_velocity": [3.0, -6.0], "mean_orientation": 0.7},
        pc=SimpleNamespace(row_scale=np.array([2.0, 4.0]), _require_scale=lambda: None),
        problem=SimpleNamespace(gamma=0.25))
    nlp.nlp_parameters = lambda q: opt.OptimalForcingNLP.nlp_parameters(nlp, q)
    s, timing = S(), {"t_wall_total": 1.0}
    lbx = np.array([-1.0, -2.0, -3.0])
    sol, st = opt._run_ipopt(s, nlp, np.array([1.0]), np.array([0.1, 0.2]), [0.5, 0.1, 3.0], lbx,
                             None, False, timing)
    assert sol == {"x": 1} and st["iter_count"] == 4
    args = s.args[0]
    np.testing.assert_array_equal(args["x0"], [1.0, 0.1, 0.2, 1.0, -2.0, 0.7])
    np.testing.assert_array_equal(args["p"], [0.5, 0.1, 3.0, 0.25, 2.0, 4.0])   # q, gamma, row scale
    assert args["lbg"] == 0 and args["ubg"] == 0
    np.testing.assert_array_equal(args["lbx"], lbx)
    np.testing.assert_array_equal(args["ubx"], -lbx)
    assert "lam_g0" not in args and "lam_x0" not in args
    opt._run_ipopt(s, nlp, np.array([1.0]), np.array([0.1, 0.2]), [0.5, 0.1, 3.0], lbx,
                   ("G", "X"), True, timing)
    assert (s.args[1]["lam_g0"], s.args[1]["lam_x0"]) == ("G", "X")
    assert timing == {"t_wall_total": 4.0, "t_proc_nlp_f": 0.5}


def test_progress_callback_interface():
    """The IPOPT callback: inputs = nlpsol's outputs with their sizes, one output, a line
    every 10 iterations (and ``every``) with the objective to 8 digits."""
    msgs = []
    cb = opt._ipopt_iterations_callback(msgs.append)(7, 5)
    assert cb.get_n_in() == ca.nlpsol_n_out() and cb.get_n_out() == 1
    assert [cb.get_name_in(i) for i in range(cb.get_n_in())] == \
        [ca.nlpsol_out(i) for i in range(ca.nlpsol_n_out())]
    assert cb.get_name_out(0) == "ret"
    sizes = {ca.nlpsol_out(i): cb.get_sparsity_in(i) for i in range(ca.nlpsol_n_out())}
    assert sizes["x"].shape == (7, 1) and sizes["x"].is_dense()
    assert sizes["lam_x"].shape == (7, 1) and sizes["g"].shape == (5, 1)
    assert sizes["lam_g"].shape == (5, 1) and sizes["lam_g"].is_dense()
    assert sizes["f"].shape == (1, 1) and sizes["lam_p"].shape == (0, 0)
    for i in range(25):
        assert cb.eval([None, ca.DM(1.0 / 3.0 + i)]) == [0]
    assert msgs == ["    IPOPT iteration 10: f = 9.3333333", "    IPOPT iteration 20: f = 19.333333"]
    cb3 = opt._ipopt_iterations_callback(msgs.append, every=3)(1, 1)
    for i in range(3):
        cb3.eval([None, ca.DM(2.0)])
    assert msgs[-1] == "    IPOPT iteration 3: f = 2" and cb3.it == 3


def test_time_shift_gauge_shift_and_distance():
    r""":func:`time_shift` by :math:`\phi` is the forcing at :math:`t+\phi/\omega`
    (evaluated by the model's eigenmode forcing); :func:`gauge_shift` is the smallest root of
    :math:`|a(\phi)|=|b(\phi)|` (scan); :func:`delta_modulo_time_shift` its minimum (scan)."""
    from rftbench.model import eigenmode_forcing

    rng = np.random.default_rng(3)
    s = np.linspace(0, 1, 7)
    for _ in range(2):
        c = rng.normal(size=6)
        phi, om, t = rng.uniform(-3, 3), 2.5, 0.37
        f0 = eigenmode_forcing(c[None, :3], c[None, 3:], om)
        cs = opt.time_shift(c, phi)
        f1 = eigenmode_forcing(cs[None, :3], cs[None, 3:], om)
        np.testing.assert_allclose(f1.kappa0(s, t), f0.kappa0(s, t + phi / om), rtol=1e-12, atol=1e-12)
        g = opt.gauge_shift(c)
        ab = lambda p: (np.linalg.norm(opt.time_shift(c, p)[:3]) ** 2               # noqa: E731
                        - np.linalg.norm(opt.time_shift(c, p)[3:]) ** 2)
        assert abs(ab(g)) <= 1e-12 * (c @ c)
        grid = np.linspace(-abs(g) + 1e-9, abs(g) - 1e-9, 801)
        vals = np.array([ab(p) for p in grid])
        assert np.all(vals > 0) or np.all(vals < 0)         # no root nearer to 0
        ref = rng.normal(size=6)
        d, p = opt.delta_modulo_time_shift(c, ref)
        dmin, pmin = _min_distance_scan(c, ref)
        assert d == pytest.approx(dmin, rel=1e-9) and p == pytest.approx(pmin, abs=1e-5)
        assert d == pytest.approx(np.linalg.norm(opt.time_shift(c, p) - ref), rel=1e-14)


def test_continuation_amplitudes():
    assert opt.continuation_amplitudes(1.0) == [0.25, 0.5, 1.0]
    assert opt.continuation_amplitudes(0.6) == [0.25, 0.5, 0.6]
    assert opt.continuation_amplitudes(0.5) == [0.25, 0.5]
    assert opt.continuation_amplitudes(0.5 * (1 + 1e-13)) == [0.25, 0.5 * (1 + 1e-13)]
    assert opt.continuation_amplitudes(0.25) == [0.25]
    assert opt.continuation_amplitudes(0.1) == [0.1]
    assert opt.continuation_amplitudes(3, first=1.0) == [1.0, 2.0, 3.0]
    assert opt.continuation_amplitudes(2.5) == [0.25, 0.5, 1.0, 2.0, 2.5]
    # the doubled step is skipped when it is within 1e-12 relative of the target: at the
    # float x with x (1 - 1e-12) == 0.5 exactly (the guard's boundary) no near-duplicate 0.5
    x = 0.5 / (1 - 1e-12)
    while x * (1 - 1e-12) > 0.5:
        x = float(np.nextafter(x, 0.0))
    while x * (1 - 1e-12) < 0.5:
        x = float(np.nextafter(x, 1.0))
    assert x * (1 - 1e-12) == 0.5 and x > 0.5
    assert opt.continuation_amplitudes(x) == [0.25, x]
    assert opt.continuation_amplitudes(float(np.nextafter(x, 1.0))) == [0.25, 0.5, float(np.nextafter(x, 1.0))]


def test_linear_start_fields_and_messages(monkeypatch):
    """Norm only (case 8): every returned field (``U``, ``W`` by the quadratic forms,
    ``U_unit`` per A^2, the amplitude, Q, D, the source).  With a planted linear optimiser
    (a spy returning chosen coefficients): its arguments (the unit-norm work ``W/A^2``, gamma,
    omega), the norm + work start scaled to :math:`|a|=|b|=A`, the work-only start shifted in
    time to :math:`|a|=|b|` (speed and work unchanged), and both refusal messages (an
    infeasible target with the work range times A^2; a failed work-only optimum)."""
    from types import SimpleNamespace

    from rftbench.linear import optimize as lo

    Q, D = quadratic_forms(1, 2, 2 * math.pi, 1.0)
    r = opt.linear_start(2, 0.4, None, True)
    x = np.concatenate([r["a"], r["b"]])
    assert r["source"] == "norm_constrained_optima()[0] (case 8)"
    assert r["amplitude"] == pytest.approx(0.4, rel=1e-14)
    assert np.linalg.norm(r["a"]) == pytest.approx(0.4, rel=1e-14)
    assert (r["U"], r["W"]) == (pytest.approx(x @ Q @ x, rel=1e-14), pytest.approx(x @ D @ x, rel=1e-14))
    assert r["U_unit"] == pytest.approx(r["U"] / 0.16, rel=1e-14)
    np.testing.assert_array_equal(r["Q"], Q)
    np.testing.assert_array_equal(r["D"], D)

    calls = []
    a0, b0 = np.array([0.3, -0.4]), np.array([0.2, 0.1])

    def planted(m, k, **kw):
        calls.append((m, k, kw))
        return SimpleNamespace(feasible=kw.get("work", 0) < 1.0, status="planted",
                               a=[a0.copy()], b=[b0.copy()], work_range_under_norms=(0.125, 0.5))

    monkeypatch.setattr(lo, "solve_linear_optimum", planted)
    Q, D = quadratic_forms(1, 2, 3.0, 0.7)
    r = opt.linear_start(2, 0.5, 0.1, True, gamma=0.7, omega=3.0)
    assert calls[-1] == (1, 2, dict(work_constraint=True, norm_constraint=True,
                                    work=pytest.approx(0.4, rel=1e-14), gamma=0.7, omega=3.0))
    assert r["source"] == "solve_linear_optimum(work+norm)"
    np.testing.assert_allclose(r["a"], 0.5 * a0 / np.linalg.norm(a0), rtol=1e-14)
    np.testing.assert_allclose(r["b"], 0.5 * b0 / np.linalg.norm(b0), rtol=1e-14)
    x = np.concatenate([r["a"], r["b"]])
    assert (r["U"], r["W"]) == (pytest.approx(x @ Q @ x, rel=1e-14), pytest.approx(x @ D @ x, rel=1e-14))
    assert r["amplitude"] == pytest.approx(0.5, rel=1e-14)
    with pytest.raises(InputError, match=r"^work 1 is infeasible at amplitude 0\.5 for linear "
                                         r"theory: W must be in \[0\.03125, 0\.125\]$"):
        opt.linear_start(2, 0.5, 1.0, True)
    r = opt.linear_start(2, None, 0.3, False, gamma=0.7, omega=3.0)
    assert calls[-1] == (1, 2, dict(work_constraint=True, norm_constraint=False, work=0.3,
                                    gamma=0.7, omega=3.0))
    assert r["source"] == "solve_linear_optimum(work), time-shifted to |a| = |b|"
    assert np.linalg.norm(r["a"]) == pytest.approx(np.linalg.norm(r["b"]), rel=1e-12)
    x, x0 = np.concatenate([r["a"], r["b"]]), np.concatenate([a0, b0])
    dmin, _ = _min_distance_scan(x, x0)            # a time shift of the planted optimum
    assert dmin <= 1e-9
    assert r["U"] == pytest.approx(x0 @ Q @ x0, rel=1e-12) and r["W"] == pytest.approx(x0 @ D @ x0, rel=1e-12)
    assert r["amplitude"] == pytest.approx(math.sqrt(0.5 * (x0 @ x0)), rel=1e-14)
    assert r["U_unit"] == pytest.approx(r["U"] / r["amplitude"] ** 2, rel=1e-14)
    with pytest.raises(InputError, match="^linear work-constrained optimum failed: planted$"):
        opt.linear_start(2, None, 2.0, False)


def test_verify_by_time_stepping_with_a_stand_in_formulation(monkeypatch):
    """Defaults (method_a, N = 128, window [2, 4], rtol 1e-9, 100 samples per period) and
    the given values reach the formulation; the forcing and parameters are those of
    ``(a, b)``, ``gamma``, ``omega``; a failed solve is a ``failed`` status with no speeds; a
    successful one reports the diagnostics' numbers over the window."""
    from rftbench import diagnostics, formulations

    seen = {}

    class Tr:
        success = True

    class F:
        def __init__(self, n, params, forcing):
            seen.update(n=n, params=params, forcing=forcing)

        def solve(self, shape, span, t_eval=None, rtol=None):
            seen.update(span=span, t_eval=t_eval, rtol=rtol, shape=shape)
            return Tr()

    def get(name):
        seen["method"] = name
        return F

    monkeypatch.setattr(formulations, "get_formulation", get)
    monkeypatch.setattr(diagnostics, "mean_speed", lambda tr, win: seen.update(win=win) or {
        "mean_speed": -0.5, "speed_magnitude": 0.6, "mean_orientation": 0.1,
        "displacement": [1.0, 2.0]})
    a, b = np.array([0.3, 0.1]), np.array([-0.1, 0.3])
    out = opt.verify_by_time_stepping(a, b)
    assert (seen["method"], seen["n"], seen["span"], seen["rtol"], seen["win"]) == \
        ("method_a", 128, (0.0, 4.0), 1e-9, (2.0, 4.0))
    np.testing.assert_allclose(seen["t_eval"], np.linspace(0, 4, 401), rtol=1e-15)
    assert seen["params"].gamma == 1.0 and seen["params"].omega == 2 * math.pi
    sgrid = np.linspace(0, 1, 5)
    want = opt.eigenmode_forcing(a[None], b[None], 2 * math.pi)
    np.testing.assert_allclose(seen["forcing"].kappa0(sgrid, 0.3), want.kappa0(sgrid, 0.3), rtol=1e-14)
    np.testing.assert_allclose(seen["shape"].positions(sgrid), np.c_[sgrid, 0 * sgrid], atol=1e-14)
    wt = out.pop("wall_time_s")
    assert wt >= 0.0
    assert out == {"n": 128, "method": "method_a", "window": [2.0, 4.0], "rtol": 1e-9,
                   "status": Status.SUCCESS, "mean_speed": -0.5, "speed_magnitude": 0.6,
                   "mean_orientation": 0.1, "displacement_window": [1.0, 2.0]}
    om = math.pi
    out = opt.verify_by_time_stepping(a, b, n=16, window=(2.0, 6.0), rtol=1e-6, samples_per_period=8,
                                      gamma=0.5, omega=om, method="method_b")
    assert (seen["method"], seen["n"], seen["span"], seen["rtol"], seen["win"]) == \
        ("method_b", 16, (0.0, 6.0), 1e-6, (2.0, 6.0))
    np.testing.assert_allclose(seen["t_eval"], np.linspace(0, 6, 25), rtol=1e-15)
    assert seen["params"].gamma == 0.5 and seen["params"].omega == om
    assert seen["forcing"].omega == om
    Tr.success = False
    out = opt.verify_by_time_stepping(a, b, n=16.0)
    assert out["status"] is Status.FAILED and out["mean_speed"] is None
    assert out["speed_magnitude"] is None and out["n"] == 16 and "mean_orientation" not in out
    Tr.success = True
    assert opt.verify_by_time_stepping(a, b, window=(3.0, 4.0), samples_per_period=4)["window"] == [3.0, 4.0]
    np.testing.assert_allclose(seen["t_eval"], np.linspace(0, 4, 17), rtol=1e-15)
    with pytest.raises(InputError, match=r"^window \(2\.0, 2\.5\) must span whole periods of T = 1$"):
        opt.verify_by_time_stepping(a, b, window=(2.0, 2.5))
