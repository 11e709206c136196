"""Issue 14 section 1: the phase gauge of the nonlinear optimum and the resolution guard on k_max.

:mod:`rftbench.optimize`: each norm-constrained continuation step is solved with a phase
condition, shifted onto the stated gauge and polished on the stated NLP (``gauge='phase'``);
``gauge='norm'`` is the former direct solve, kept callable for these comparisons.  Small grid
(N = 12, K = 8, k_max = 4, A = 0.5, two continuation steps): ~4 s for both gauges.
"""
from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from rftbench._util import InputError, Status
from rftbench.optimize import (OptimalForcingNLP, gauge_shift, resolved_modes,
                               solve_nonlinear_optimum, time_shift)

SMALL = dict(n=12, intervals=8, k_max=4, amplitude=0.5, solver="ipopt")   # IPOPT's phase gauge


@pytest.fixture(scope="module")
def both():
    # tol 1e-9 (the adaptive direct step's): at the default 1e-7 the stated gauge pins the
    # coefficients only to ~4e-5 (measured: the polish of A = 0.5 stopped 4.0e-5 along the
    # weak time-shift direction, speed 2.7e-11 off; at 1e-9 all runs agree to 1e-10)
    return {g: solve_nonlinear_optimum(gauge=g, tol=1e-9, **SMALL) for g in ("phase", "norm")}


def test_phase_gauge_every_step_solve_succeeded_and_fewer_iterations(both):
    new, old = both["phase"], both["norm"]
    assert new.status == Status.SUCCESS
    assert [s["return_status"] for s in new.steps] == ["Solve_Succeeded"] * len(new.steps)
    assert all(s["phase_gauge_return_status"] == "Solve_Succeeded" for s in new.steps)
    # measured 15 vs 40 (both gauges, same run; 23 vs 40 with start_mu=None).  The polish on
    # the weakly pinned stated gauge moves with round-off: after gamma became a runtime input
    # (one Jacobian entry in ~1e4 moved by an ulp) the same run measured 33 = (4 + 4) + (5 + 20)
    # against 15 = (4 + 3) + (5 + 3) (one BLAS thread; with two: 16 against 19), speeds equal
    # to 1.4e-11.  So the method -- the phase-condition stages -- is gated at 3/4 of the norm
    # gauge's iterations, the total at no more than it.
    stages = sum(s["phase_gauge_iterations"] for s in new.steps)
    assert stages <= 0.75 * old.iterations, (stages, old.iterations)
    assert new.iterations <= old.iterations, (new.iterations, old.iterations)


def test_phase_gauge_same_optimum(both):
    """Same speeds (relative 1e-9: measured 7e-12) and the same coefficients up to a shift
    by a multiple of a quarter period (the four points of a shift orbit on the gauge; the new
    method takes the smallest shift from the step's start, the old one wherever IPOPT's path
    ended: here a quarter period apart, at N = K = 16, k_max = 6 the same point)."""
    new, old = both["phase"], both["norm"]
    for sn, so in zip(new.steps, old.steps):
        assert sn["mean_speed"] == pytest.approx(so["mean_speed"], rel=1e-9)
        cn, co = np.array(sn["a"] + sn["b"]), np.array(so["a"] + so["b"])
        assert min(np.max(np.abs(time_shift(cn, q * math.pi / 2) - co)) for q in range(4)) <= 1e-6
    A2 = new.amplitude ** 2
    assert abs(new.a @ new.a / A2 - 1) <= 1e-9 and abs(new.b @ new.b / A2 - 1) <= 1e-9


def test_gauge_shift_lands_on_the_gauge():
    rng = np.random.default_rng(14)
    for _ in range(20):
        c = rng.normal(size=10)
        phi = gauge_shift(c)
        d = time_shift(c, phi)
        assert abs(phi) <= math.pi / 4 + 1e-12
        assert d[:5] @ d[:5] == pytest.approx(d[5:] @ d[5:], rel=1e-12, abs=1e-14)


def test_time_shifted_guess_is_exact_for_a_shift_by_one_interval():
    """The collocation is invariant under a time shift by one interval h: the shifted orbit of
    a converged orbit solves the system of the shifted forcing (phase omega h) to round-off."""
    c = np.array([0.3, -0.1, 0.05, 0.2, 0.1, -0.25])
    nlp = OptimalForcingNLP(12, 8, 3, "radau", 3, c)
    w, ok, _, _ = nlp.newton_orbit(c)
    assert ok
    h, om = nlp.pc.h, nlp.problem.forcing.omega
    c_sh = time_shift(c, om * h)
    g = nlp.pc.time_shifted_guess(w, h, nlp.params_of(c_sh))
    assert nlp.scaled_violation(g, c_sh) <= 1e-9
    w2, ok2, _, its = nlp.newton_orbit(c_sh, guess=g)
    assert ok2 and its <= 1
    assert nlp.evaluate(w2, c_sh)["mean_speed"] == pytest.approx(
        nlp.evaluate(w, c)["mean_speed"], rel=1e-10)


def test_resolved_modes_measured_table():
    assert [resolved_modes(n)[0] for n in (12, 16, 24)] == [5, 7, 12]
    rel = resolved_modes(16)[1]
    assert rel[11] > 1.0                 # lambda_12 at N = 16: a factor 4 off


def test_unresolved_k_max_refused_with_the_reason():
    with pytest.raises(InputError, match=r"k_max = 12 is not resolved at N = 16.*needs N >= 23"):
        solve_nonlinear_optimum(n=16, intervals=16, k_max=12, amplitude=1.0)


def test_gauge_validated():
    with pytest.raises(InputError, match="gauge"):
        solve_nonlinear_optimum(gauge="sideways", **SMALL)


def test_hessian_ad_mx_equals_sx():
    """The Lagrangian Hessian with MX blocks (default, ``hessian_ad='mx'``) equals the former
    expanded SX one entry by entry, at a random point with random multipliers (measured:
    3e-16 of the largest entry at N = 32, k_max = 12)."""
    c = np.array([0.3, -0.1, 0.05, 0.2, 0.1, -0.25, 0.15, 0.05])
    H = {}
    for ad in ("mx", "sx"):
        nlp = OptimalForcingNLP(12, 8, 3, "radau", 4, c, hessian_ad=ad)
        nlp.ensure_scaling(nlp.pc.initial_guess(1.0), c)
        _, _, hess = nlp._nlp_functions(True, False, "norm", "exact")
        r = np.random.default_rng(14)
        x = np.concatenate([r.normal(size=nlp.pc.nw) * 0.1, c, [0.1, 0.2, 0.3]])
        q = nlp.nlp_parameters([0.5, 1.0, 0.02])
        H[ad] = hess(x, q, 1.3, r.normal(size=hess.size1_in(3)))
    assert H["mx"].sparsity() == H["sx"].sparsity()
    a, b = np.asarray(H["mx"].nonzeros()), np.asarray(H["sx"].nonzeros())
    assert np.max(np.abs(a - b)) <= 1e-13 * np.max(np.abs(b))


def test_hessian_ad_validated():
    with pytest.raises(InputError, match="hessian_ad"):
        OptimalForcingNLP(12, 8, 3, "radau", 2, np.ones(4), hessian_ad="jit")


@pytest.fixture(scope="module")
def fd_nlp():
    c = np.array([0.3, -0.1, 0.05, 0.2, 0.1, -0.25, 0.15, 0.05])
    nlp = OptimalForcingNLP(12, 8, 3, "radau", 4, c)
    w, ok, _, _ = nlp.newton_orbit(c)
    assert ok
    return nlp, w, c


@pytest.mark.parametrize("norm_constraint, work_constraint, gauge",
                         [(True, False, "phase"), (True, False, "norm"), (False, True, "norm"),
                          (True, True, "norm")])
def test_exact_hessian_matches_finite_differences(fd_nlp, norm_constraint, work_constraint, gauge):
    r"""The assembled Lagrangian Hessian against central differences of the Lagrangian
    gradient :math:`\lambda_f\nabla f+J^T\lambda_g` (the explicit Jacobian), along random
    directions at a random point with random multipliers: IPOPT's quadratic convergence rests
    on it.  Measured relative error 1e-11 - 4e-11 (difference step 1e-5: truncation ~1e-10)."""
    nlp, w, c = fd_nlp
    d, jac, hess = nlp._nlp_functions(norm_constraint, work_constraint, gauge, "exact")
    grad_f = ca.Function("grad_f", [d["x"], d["p"]], [ca.gradient(d["f"], d["x"])])
    r = np.random.default_rng(14)
    x0 = np.concatenate([w, c, [0.1, 0.2, 0.3]])
    nq = d["p"].numel() - 3 - 1 - nlp.pc.nw                 # 1: gamma
    q = nlp.nlp_parameters(np.concatenate([[0.5, 0.01, 0.02], r.normal(size=nq)]))
    lg, lf = r.normal(size=hess.size1_in(3)), 1.3

    def grad_lag(x):
        _, J = jac(x, q)
        return lf * np.asarray(grad_f(x, q)).ravel() + np.asarray(J.T @ ca.DM(lg)).ravel()
    H = np.asarray(ca.densify(hess(x0, q, lf, lg)))
    H = H + np.triu(H, 1).T
    for _ in range(3):
        e = r.normal(size=x0.size)
        e /= np.linalg.norm(e)
        fd = (grad_lag(x0 + 1e-5 * e) - grad_lag(x0 - 1e-5 * e)) / 2e-5
        assert np.linalg.norm(fd - H @ e) <= 1e-8 * np.linalg.norm(H @ e)


def test_optimal_forcing_verifies_over_whole_periods_of_any_omega():
    """The verification window is whole periods of the forcing (``VERIFY_WINDOW_PERIODS``):
    at omega = 3 (T = 2.09) the former window [2, 4] in time units raised ``InputError``
    after the whole optimisation."""
    from rftbench import api

    r = api.optimal_forcing(12, 8, 4, amplitude=0.5, omega=3.0)
    T = 2 * math.pi / 3.0
    step = r.values["steps"][-1]
    assert step["verification"] == "agrees", r.message
    assert step["verify_window"] == pytest.approx([T, 2 * T], rel=1e-15)
    assert r.status == Status.SUCCESS
