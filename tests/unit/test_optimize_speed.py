"""Issue 14 section 1: the phase gauge of the nonlinear optimum and the resolution guard on k_max.

:mod:`rftbench.optimize`: each norm-constrained continuation step is solved with a phase
condition, shifted onto the stated gauge and polished on the stated NLP (``gauge='phase'``);
``gauge='norm'`` is the former direct solve, kept callable for these comparisons.  Small grid
(N = 12, K = 8, k_max = 4, A = 0.5, two continuation steps): ~4 s for both gauges.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from rftbench._util import InputError, Status
from rftbench.optimize import (OptimalForcingNLP, gauge_shift, resolved_modes,
                               solve_nonlinear_optimum, time_shift)

SMALL = dict(n=12, intervals=8, k_max=4, amplitude=0.5)


@pytest.fixture(scope="module")
def both():
    return {g: solve_nonlinear_optimum(gauge=g, **SMALL) for g in ("phase", "norm")}


def test_phase_gauge_every_step_solve_succeeded_and_fewer_iterations(both):
    new, old = both["phase"], both["norm"]
    assert new.status == Status.SUCCESS
    assert [s["return_status"] for s in new.steps] == ["Solve_Succeeded"] * len(new.steps)
    assert all(s["phase_gauge_return_status"] == "Solve_Succeeded" for s in new.steps)
    # measured 19 vs 39 (both gauges, same run)
    assert new.iterations <= 0.75 * old.iterations, (new.iterations, old.iterations)


def test_phase_gauge_same_optimum(both):
    """Same speeds (relative 1e-9: measured 1.3e-12) and the same coefficients up to a shift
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
        q = np.concatenate([[0.5, 1.0, 0.02], nlp.pc.row_scale])
        H[ad] = hess(x, q, 1.3, r.normal(size=hess.size1_in(3)))
    assert H["mx"].sparsity() == H["sx"].sparsity()
    a, b = np.asarray(H["mx"].nonzeros()), np.asarray(H["sx"].nonzeros())
    assert np.max(np.abs(a - b)) <= 1e-13 * np.max(np.abs(b))


def test_hessian_ad_validated():
    with pytest.raises(InputError, match="hessian_ad"):
        OptimalForcingNLP(12, 8, 3, "radau", 2, np.ones(4), hessian_ad="jit")
