r"""Issue 14 section 1: the built-once caches of the collocation transcription and the optimum's NLP.

:func:`rftbench.collocation.cached_transcription` (used by :func:`rftbench.api.periodic_orbit`)
and :func:`rftbench.optimize.cached_nlp` (used by :func:`solve_nonlinear_optimum`) keep the
symbolic functions and solvers per discretisation; forcings, amplitudes, work targets, row
scalings and the drag ratio :math:`\gamma` are runtime parameters, and so is :math:`\omega` for
the transcription (through :math:`h=T/K`; the NLP keeps :math:`\omega` in its key).
Correctness: a solve through a cached object repeats the arithmetic of a fresh build
(periodic orbit: speeds equal to 1e-12 relative, measured bitwise equal, also after a
:math:`\gamma,\omega` change; NLP: 1e-10, see ``NLP_REL``), a changed discretisation does not
hit the cache, and the caches are bounded (LRU).  Small grids: ~10 s.
"""
from __future__ import annotations

import numpy as np
import pytest

from rftbench import optimize as opt
from rftbench.api import periodic_orbit
from rftbench.collocation import transcription as tr
from rftbench.collocation import cached_transcription, clear_transcription_cache, collocation_method
from rftbench.model import Params, eigenmode_forcing

REL = 1e-12
#: Two *fresh* builds of the NLP in one process already differ by up to 5.8e-12 in the speed
#: (measured: IPOPT's iterates amplify round-off that depends on the memory layout of the
#: arrays, e.g. numpy's SIMD reductions), so the NLP comparisons use 1e-10 relative, the
#: agreement required between solves that both succeed (IPOPT tol 1e-7 on the scaled
#: objective; speeds of the two gauges agree to 2e-12).
NLP_REL = 1e-10
SMALL = dict(n=12, intervals=8, k_max=4, solver="ipopt")   # the cached IPOPT instances


def test_periodic_orbit_through_the_cache_equals_fresh_builds():
    clear_transcription_cache()
    warm = {a: periodic_orbit("6", 12, 8, amplitude=a) for a in (1.0, 0.6)}   # 0.6 reuses 1.0's build
    assert len(tr._TRANSCRIPTIONS) == 1
    for a in (0.6, 1.0):
        clear_transcription_cache()
        fresh = periodic_orbit("6", 12, 8, amplitude=a)
        assert warm[a].status == fresh.status == "success"
        assert warm[a].mean_speed == pytest.approx(fresh.mean_speed, rel=REL, abs=0)
        assert warm[a].iterations == fresh.iterations


def test_transcription_cache_keys_and_bound():
    clear_transcription_cache()
    f1 = eigenmode_forcing(np.array([[0.3, 0.1]]), np.array([[0.0, 0.2]]))
    f2 = eigenmode_forcing(np.array([[0.1, -0.2]]), np.array([[0.3, 0.0]]))
    p = Params()
    a = cached_transcription(f1, p, 12, collocation_method(8))
    b = cached_transcription(f2, p, 12, collocation_method(8))
    assert a is b and b.problem.forcing is f2 and b.row_scale is None      # reset, not rebuilt
    assert cached_transcription(f1, p, 12, collocation_method(10)) is not a   # K changed
    # gamma and omega are data: the same build, re-pointed
    g = cached_transcription(f1, Params(gamma=0.5), 12, collocation_method(8))
    assert g is a and g.problem.gamma == 0.5 and g.row_scale is None
    f3 = eigenmode_forcing(np.array([[0.3, 0.1]]), np.array([[0.0, 0.2]]), 3.0)
    o = cached_transcription(f3, Params(gamma=0.5, omega=3.0), 12, collocation_method(8))
    assert o is a and o.problem.forcing is f3 and o.h == (2 * np.pi / 3.0) / 8
    assert len(tr._TRANSCRIPTIONS) == 2
    for n in range(14, 14 + tr.TRANSCRIPTION_CACHE_SIZE + 2):
        cached_transcription(f1, p, n, collocation_method(8))
    assert len(tr._TRANSCRIPTIONS) == tr.TRANSCRIPTION_CACHE_SIZE
    # least recently used dropped first: the N = 12 entries went, the newest stayed
    newest = cached_transcription(f1, p, 14 + tr.TRANSCRIPTION_CACHE_SIZE + 1, collocation_method(8))
    assert newest.problem.space.n == 14 + tr.TRANSCRIPTION_CACHE_SIZE + 1
    assert (12, 8, 3, "radau") not in tr._TRANSCRIPTIONS.entries
    clear_transcription_cache()


def test_periodic_orbit_cache_hit_across_gamma_and_omega_equals_fresh_builds():
    r"""One build serves :math:`\gamma` and :math:`\omega`: case 6 at the default
    :math:`\gamma=1,\omega=2\pi`, then at :math:`\gamma=0.5,\omega=3` and back, all through one
    cached transcription (one build counted), each equal to a fresh build at its parameters
    (speeds to ``REL``, measured bitwise; same iterations; the Floquet exponent through the
    cached instance too).  A cached instance re-pointed at the new parameters never answers
    for the previous ones (the speeds at the two points differ by a factor ~4)."""
    builds = []
    real = tr.PeriodicCollocation.__init__

    def counting(self, *a, **k):
        builds.append(1)
        real(self, *a, **k)

    clear_transcription_cache()
    pts = [(1.0, 2 * np.pi), (0.5, 3.0), (1.0, 2 * np.pi)]
    try:
        tr.PeriodicCollocation.__init__ = counting
        warm = [periodic_orbit("6", 12, 8, gamma=g, omega=om, floquet=True) for g, om in pts]
        assert len(builds) == 1 and len(tr._TRANSCRIPTIONS) == 1
        for (g, om), w in zip(pts[:2], warm):
            clear_transcription_cache()
            fresh = periodic_orbit("6", 12, 8, gamma=g, omega=om, floquet=True)
            assert w.status == fresh.status == "success"
            assert w.mean_speed == pytest.approx(fresh.mean_speed, rel=REL, abs=0)
            assert w.work_per_period == pytest.approx(fresh.work_per_period, rel=REL, abs=0)
            assert w.iterations == fresh.iterations
            assert w.floquet_exponent == pytest.approx(fresh.floquet_exponent, rel=REL, abs=0)
        assert len(builds) == 3
    finally:
        tr.PeriodicCollocation.__init__ = real
    assert warm[2].mean_speed == warm[0].mean_speed
    assert abs(warm[1].mean_speed / warm[0].mean_speed) < 0.5
    clear_transcription_cache()


def test_nonlinear_optimum_through_the_cache_equals_fresh_builds():
    """Two amplitudes through one cached NLP (the second reuses the first's functions and IPOPT
    instances) against fresh builds (``cache=False``): same speeds, statuses and iterations.

    At IPOPT tol 1e-9 (the adaptive direct step's): at the default 1e-7 the polish on the
    weakly pinned stated gauge stops wherever round-off leads it (measured, MX Hessian: 13 vs
    12 iterations, speeds 3.2e-10 apart at A = 0.4; the former SX Hessian 5.8e-12); at 1e-9 the
    same iterations, speeds within 1.5e-11, coefficients within 1e-10.  Since gamma became an
    NLP parameter (one Jacobian entry in ~1e4 moved by an ulp) the polish of the A = 0.4 step
    took 7 iterations cached against 8 fresh (one BLAS thread, as pytest pins it); the speeds
    are 9.1e-11 apart both before and after that change (measured), so IPOPT's cached and
    fresh solves were never bitwise equal here: each step's iterations may differ by one."""
    opt.clear_nlp_cache()
    warm = [opt.solve_nonlinear_optimum(amplitude=A, tol=1e-9, **SMALL) for A in (0.5, 0.4)]
    assert len(opt._NLP_CACHE) == 1
    for res in warm:
        fresh = opt.solve_nonlinear_optimum(amplitude=res.amplitude, cache=False, tol=1e-9, **SMALL)
        assert res.status == fresh.status == "success"
        assert [s["return_status"] for s in res.steps] == [s["return_status"] for s in fresh.steps]
        assert all(abs(s["iterations"] - f["iterations"]) <= 1 for s, f in zip(res.steps, fresh.steps))
        for s, f in zip(res.steps, fresh.steps):
            assert s["mean_speed"] == pytest.approx(f["mean_speed"], rel=NLP_REL, abs=0)
        # at an optimum the speed is flat in c: a coefficient change dc moves U by O(dc^2), so
        # the coefficients agree to ~sqrt(NLP_REL) (measured 8.7e-7 = 2.2e-6 A at A = 0.4)
        dc = np.max(np.abs(np.concatenate([res.a - fresh.a, res.b - fresh.b])))
        assert dc <= 1e-5 * res.amplitude, dc


def test_nlp_cache_keys_and_bound():
    opt.clear_nlp_cache()
    c4 = np.array([0.3, 0.1, 0.0, 0.1, 0.0, 0.2, 0.1, 0.0])
    a = opt.cached_nlp(12, 8, 3, "radau", 4, c4)
    assert opt.cached_nlp(12, 8, 3, "radau", 4, 2 * c4) is a and np.all(a.c_ref == 2 * c4)
    assert opt.cached_nlp(12, 10, 3, "radau", 4, c4) is not a          # K changed
    assert opt.cached_nlp(12, 8, 3, "radau", 3, c4[[0, 1, 2, 4, 5, 6]]) is not a   # k_max
    g = opt.cached_nlp(12, 8, 3, "radau", 4, c4, gamma=0.5)          # gamma is data
    assert g is a and a.problem.gamma == 0.5 and a.pc.row_scale is None
    assert opt.cached_nlp(12, 8, 3, "radau", 4, c4, omega=3.0) is not a   # omega is folded in
    for n in range(14, 14 + opt.NLP_CACHE_SIZE + 1):
        opt.cached_nlp(n, 8, 3, "radau", 4, c4)
    assert len(opt._NLP_CACHE) == opt.NLP_CACHE_SIZE
    opt.clear_nlp_cache()


def test_nonlinear_optimum_cache_hit_across_gamma_equals_fresh_builds():
    """A gamma sweep through one cached NLP (the default reduced Newton-KKT solver): one
    build for gamma = 1, 0.5 at omega = 3 (and 1 again), each optimum equal to a fresh build's
    (speeds to ``REL``: the reduced solver does not amplify round-off as IPOPT does; measured
    bitwise), and the speeds at the two gammas differ (no stale gamma)."""
    opt.clear_nlp_cache()
    kw = dict(n=12, intervals=8, k_max=4, amplitude=0.5, omega=3.0)
    warm = [opt.solve_nonlinear_optimum(gamma=g, **kw) for g in (1.0, 0.5, 1.0)]
    assert len(opt._NLP_CACHE) == 1
    for g, res in zip((1.0, 0.5), warm):
        fresh = opt.solve_nonlinear_optimum(gamma=g, cache=False, **kw)
        assert res.status == fresh.status == "success" and res.iterations == fresh.iterations
        assert res.mean_speed == pytest.approx(fresh.mean_speed, rel=REL, abs=0)
        assert res.work_per_period == pytest.approx(fresh.work_per_period, rel=REL, abs=0)
        dc = np.max(np.abs(np.concatenate([res.a - fresh.a, res.b - fresh.b])))
        assert dc <= 1e-9 * res.amplitude, dc
    assert warm[2].mean_speed == pytest.approx(warm[0].mean_speed, rel=REL, abs=0)
    assert abs(warm[1].mean_speed / warm[0].mean_speed) < 0.8
    opt.clear_nlp_cache()


def test_adaptive_continuation_one_step_same_optimum():
    """``amplitudes='adaptive'`` goes straight to the target when the scaled linear optimum is
    a good start: one step, solved at ``tol * ADAPTIVE_TOL_FACTOR``, at least as fast as the
    continuation [0.25, 0.5] at ``tol`` (up to ``constraint_tol`` = 1e-9 relative: a point
    feasible to 1e-9 may beat the exact optimum by that much; measured 2.6e-11 the other way,
    the continuation's polish ending 4e-5 along the weak gauge direction) and within that
    solve's tolerance (IPOPT ``tol`` = 1e-7 on the objective scaled by the linear optimum)."""
    seq = opt.solve_nonlinear_optimum(amplitude=0.5, **SMALL)
    ada = opt.solve_nonlinear_optimum(amplitude=0.5, amplitudes="adaptive", **SMALL)
    assert ada.status == "success" and len(ada.steps) == 1
    assert ada.details["adaptive"]["fallback"] is False
    assert ada.steps[0]["return_status"] == "Solve_Succeeded"
    U = abs(seq.mean_speed)
    assert ada.mean_speed <= seq.mean_speed + 1e-9 * U           # leftward = negative
    assert ada.mean_speed == pytest.approx(seq.mean_speed, rel=1e-7)


def test_adaptive_falls_back_to_the_sequence(monkeypatch):
    """A direct step that is not an optimum (here: its iteration cap forced to 1) is followed by
    the default sequence, and the record says so."""
    monkeypatch.setattr(opt, "ADAPTIVE_MAX_ITER", 1)
    ada = opt.solve_nonlinear_optimum(amplitude=0.5, amplitudes="adaptive", **SMALL)
    assert ada.details["adaptive"]["fallback"] is True
    assert ada.details["adaptive"]["status"] == "failed"
    assert ada.status == "success" and [s["amplitude"] for s in ada.steps] == [0.25, 0.5]


def test_amplitudes_word_validated():
    with pytest.raises(opt.InputError, match="adaptive"):
        opt.solve_nonlinear_optimum(amplitude=0.5, amplitudes="sometimes", **SMALL)
