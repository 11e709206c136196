r"""Benchmarks of the periodic-orbit collocation (``rftbench periodic``, Theorem ``thm:periodic``).

Case 6, Radau IIA d = 3, default solver (Newton on the square system), sizes N (Chebyshev
intervals in arclength) x K (collocation intervals per period).  Skipped cleanly when
``rftbench.commands.periodic`` / ``rftbench.collocation`` are not importable.

Gated on work counters and accuracy, never on wall time:

* status ``success`` and Newton iterations <= ``ITER_BUDGET`` (measured 3 at every size);
* the mean speed agrees with an in-run reference at a larger size (full mode N = K = 64,
  smoke N = K = 24) to ``REL_TOL`` = 1e-6 relative (measured: 5e-8 at 16 x 16, 1e-11 at
  32 x 32).

``extra_info``: N, K, d, unknowns, iterations, mean speed, its difference from the reference,
the solve wall time (from the linear-theory guess, continuation included) and the total time
(symbolic build included), and ``wall_ratio_vs_16x16`` (this size's solve / the 16 x 16 solve,
both measured in this run).  ``test_bench_periodic_ipopt_vs_newton`` (16 x 16 and 64 x 64)
runs IPOPT on the same problem and records its iterations, return status, wall time and the
ratio to the Newton solve of the same run; it gates the IPOPT iteration budget
(``IPOPT_ITER_BUDGET`` = 30, issue 4) and the agreement of the mean speed with Newton
(``IPOPT_REL_TOL`` = 1e-10 relative), not the time.

``--benchmark-disable`` (CI smoke): every parametrisation runs, each at its smaller stand-in
``SMOKE_OF`` (16 x 16, 20 x 20, 20 x 16, 16 x 20, 20 x 24; IPOPT at 16 x 16 and 20 x 20) with
the same gates against the 24 x 24 reference (measured: 3 Newton / 2 IPOPT iterations at every
smoke size, 5e-8 .. 7e-10 from the reference, IPOPT within 1e-13 of Newton), ~1.5 s each.

``test_bench_periodic_cached_sweep`` (both modes, 16 x 16): an amplitude sweep through the
built-once transcription against fresh builds in the same run.  Measured CPU per solve
0.17-0.18 s cached vs 0.25-0.47 s fresh (ratio 0.51) on the loaded machine; with
``OPENBLAS_NUM_THREADS=1`` 0.086-0.094 s cached vs 0.22 s fresh (the mean speed at 16 x 16 is
5.3e-8 from 32 x 32).

``test_bench_periodic_cached_parameter_sweep[gamma|omega]`` (both modes, 16 x 16): the same
through five values of :math:`\gamma` (or :math:`\omega`), which since issue 14 share one build.
Measured (CPU per point, one process, load ~2): gamma 0.107-0.221 s fresh vs 0.032-0.034 s
cached after the first (ratio 0.25); omega 0.103-0.122 s vs 0.031-0.032 s (0.29); speeds and
iterations equal.
"""
from __future__ import annotations

import pytest

from rftbench.api import periodic_orbit

from _bench_util import cached_against_fresh

CASE = "6"
DEGREE = 3
ITER_BUDGET = 8
REL_TOL = 1e-6
FULL_SIZES = [(16, 16), (32, 32), (64, 32), (32, 64), (64, 64)]
#: full size -> the smaller size the smoke mode (--benchmark-disable) runs in its place
SMOKE_OF = {(16, 16): (16, 16), (32, 32): (20, 20), (64, 32): (20, 16), (32, 64): (16, 20),
            (64, 64): (20, 24)}
IPOPT_SIZES = [(16, 16), (64, 64)]
IPOPT_ITER_BUDGET = 30      # issue 4 target; measured 2 at 16 x 16 and at 64 x 64
IPOPT_REL_TOL = 1e-10       # IPOPT vs Newton mean speed, same discretisation

_CACHE: dict = {}


def _solve(n, k, solver=None):
    key = (n, k, solver)
    if key not in _CACHE:
        kw = {} if solver is None else {"solver": solver}
        r = periodic_orbit(CASE, n, k, DEGREE, scheme="radau", **kw).to_dict()
        assert r["status"] == "success", r
        _CACHE[key] = r
    return _CACHE[key]


def _reference(disabled: bool) -> dict:
    return _solve(24, 24) if disabled else _solve(64, 64)


@pytest.mark.parametrize("n,k", FULL_SIZES, ids=[f"N{n}-K{k}" for n, k in FULL_SIZES])
def test_bench_periodic_size(benchmark, n, k):
    if benchmark.disabled:
        n, k = SMOKE_OF[(n, k)]
    base = _solve(16, 16)
    out = {}

    def run():
        r = periodic_orbit(CASE, n, k, DEGREE, scheme="radau").to_dict()
        out.setdefault("walls", []).append(r["wall_time_s"])
        out["r"] = r
        return r

    big = n * k >= 64 * 64
    benchmark.pedantic(run, rounds=1 if big else 2, iterations=1, warmup_rounds=0)
    r = out["r"]
    ref = _reference(benchmark.disabled)
    rel = abs(r["mean_speed"] / ref["mean_speed"] - 1.0)
    wall = min(out["walls"])
    benchmark.extra_info.update({
        "case": CASE, "n": n, "intervals": k, "degree": DEGREE, "scheme": "radau",
        "solver": r["solver"], "n_unknowns": r["n_unknowns"], "iterations": r["iterations"],
        "status": r["status"], "mean_speed": r["mean_speed"],
        "reference": f"N={ref['n']} K={ref['intervals']}", "rel_diff_reference": rel,
        "wall_time_s": wall, "total_time_s": r["total_time_s"],
        "wall_ratio_vs_16x16": wall / base["wall_time_s"]})
    assert r["status"] == "success", r["solver_status"]
    assert r["iterations"] <= ITER_BUDGET, r["iterations"]
    assert rel <= REL_TOL, rel


@pytest.mark.parametrize("n,k", IPOPT_SIZES, ids=[f"N{n}-K{k}" for n, k in IPOPT_SIZES])
def test_bench_periodic_ipopt_vs_newton(benchmark, n, k):
    """Same problem with IPOPT (feasibility NLP, zero = exact Lagrangian Hessian, as configured
    by the collocation module) against the default Newton solve, both in this run.  Issue 4
    (section 5): at N = K = 64 <= ``IPOPT_ITER_BUDGET`` iterations (gated) and <= 30 s (recorded
    only, ``ipopt_wall_s``)."""
    if benchmark.disabled:
        n, k = SMOKE_OF[(n, k)]
    newton = _solve(n, k)
    out = {}

    def run():
        r = periodic_orbit(CASE, n, k, DEGREE, scheme="radau", solver="ipopt").to_dict()
        out.setdefault("walls", []).append(r["wall_time_s"])
        out["r"] = r
        return r

    big = n * k >= 64 * 64
    benchmark.pedantic(run, rounds=1 if (benchmark.disabled or big) else 2, iterations=1,
                       warmup_rounds=0)
    r = out["r"]
    rel = abs(r["mean_speed"] / newton["mean_speed"] - 1.0)
    wall = min(out["walls"])
    benchmark.extra_info.update({
        "n": n, "intervals": k, "degree": DEGREE, "n_unknowns": r["n_unknowns"],
        "ipopt_iterations": r["iterations"], "ipopt_return_status": r["solver_status"],
        "ipopt_constraint_violation": r["constraint_violation"],
        "newton_iterations": newton["iterations"],
        "ipopt_wall_s": wall, "ipopt_total_s": r["total_time_s"],
        "newton_wall_s": newton["wall_time_s"],
        "ratio_ipopt_over_newton": wall / newton["wall_time_s"], "rel_diff": rel})
    assert r["status"] == "success", r["solver_status"]
    assert r["iterations"] <= IPOPT_ITER_BUDGET, r["iterations"]
    assert rel <= IPOPT_REL_TOL, rel


SWEEP_AMPLITUDES = (1.0, 0.8, 0.6)
SWEEP_REL = 1e-12       # cached vs fresh: the same arithmetic (measured bitwise equal)


def test_bench_periodic_cached_sweep(benchmark):
    """An amplitude sweep of case 6 at 16 x 16 through the built-once transcription
    (:func:`rftbench.collocation.cached_transcription`) against fresh builds in the same run:
    CPU seconds per solve (``time.process_time``; ``cpu_ratio_cached_vs_fresh``) recorded; gated
    on equal speeds (``SWEEP_REL``), equal iterations and the cache being hit (one build)."""
    from rftbench.collocation import clear_transcription_cache
    from rftbench.collocation import transcription as tr

    info = cached_against_fresh(
        benchmark, SWEEP_AMPLITUDES,
        lambda a, cached: periodic_orbit(CASE, 16, 16, DEGREE, scheme="radau", amplitude=a),
        clear_transcription_cache, tr.PeriodicCollocation, SWEEP_REL)
    assert len(tr._TRANSCRIPTIONS) == 1
    benchmark.extra_info.update(amplitudes=list(SWEEP_AMPLITUDES), **info)


#: sweeps of the physical parameters through the one transcription (issue 14: gamma and omega
#: are runtime parameters of the build); the default point of each sweep is included
PARAM_SWEEPS = {"gamma": [dict(gamma=g) for g in (0.5, 0.75, 1.0, 1.5, 2.0)],
                "omega": [dict(omega=om) for om in (3.0, 5.0, 6.283185307179586, 8.0, 10.0)]}


@pytest.mark.parametrize("param", list(PARAM_SWEEPS))
def test_bench_periodic_cached_parameter_sweep(benchmark, param):
    r"""A sweep of case 6 at 16 x 16 over :math:`\gamma` (or :math:`\omega`) through the
    built-once transcription against fresh builds in the same run (as
    :func:`test_bench_periodic_cached_sweep`): CPU seconds per point (``time.process_time``)
    and ``cpu_ratio_cached_vs_fresh`` recorded; gated on one build for the whole cached sweep
    (counted), equal speeds (``SWEEP_REL``) and iterations at every point, never on time."""
    from rftbench.collocation import clear_transcription_cache
    from rftbench.collocation import transcription as tr

    info = cached_against_fresh(
        benchmark, PARAM_SWEEPS[param],
        lambda kw, cached: periodic_orbit(CASE, 16, 16, DEGREE, scheme="radau", **kw),
        clear_transcription_cache, tr.PeriodicCollocation, SWEEP_REL)
    assert len(tr._TRANSCRIPTIONS) == 1
    benchmark.extra_info.update(parameter=param, points=PARAM_SWEEPS[param], **info)


BLAS_REL = 1e-10        # one vs two BLAS threads: round-off only


def test_bench_periodic_blas_threads(benchmark, monkeypatch):
    r"""The periodic orbit of case 6 at N = K = 20 (the size whose mean speed is within 1e-8
    of N = K = 48: measured 3.0e-9) with the default one BLAS thread (:mod:`rftbench._blas`)
    against the libraries' own two threads (``RFTBENCH_BLAS_THREADS=0`` inside a two-thread
    limit), both in this run: CPU seconds per solve recorded (``cpu_ratio_one_vs_two_threads``;
    measured at load ~4: 0.10 s against 0.20 s); gated on the same speed to round-off
    (``BLAS_REL``) and the same iterations, not on time."""
    import time

    from rftbench import _blas

    n = k = 20
    periodic_orbit(CASE, n, k, DEGREE, scheme="radau")           # build once

    def solve():
        t = time.process_time()
        r = periodic_orbit(CASE, n, k, DEGREE, scheme="radau")
        return time.process_time() - t, r

    monkeypatch.setenv(_blas.BLAS_THREADS_VAR, "0")
    with _blas._blas_controller().limit(limits=2, user_api="blas"):
        two = [solve() for _ in range(2)]
    monkeypatch.delenv(_blas.BLAS_THREADS_VAR)
    res = {}

    def run():
        res["one"] = [solve() for _ in range(2)]
        return res["one"]

    benchmark.pedantic(run, rounds=1, iterations=1, warmup_rounds=0)
    one = res["one"]
    for (_, r1), (_, r2) in zip(one, two):
        assert r1.status == r2.status == "success"
        assert r1.iterations == r2.iterations
        assert r1.mean_speed == pytest.approx(r2.mean_speed, rel=BLAS_REL, abs=0)
    c1, c2 = min(t for t, _ in one), min(t for t, _ in two)
    benchmark.extra_info.update({"n": n, "intervals": k, "cpu_one_thread_s": c1,
                                 "cpu_two_threads_s": c2, "cpu_ratio_one_vs_two_threads": c1 / c2,
                                 "mean_speed": one[0][1].mean_speed})


#: issue 14: <U> to 1e-8 relative; the candidate sizes (N = K), the reference size and the
#: sweep points timed at the smallest candidate that reaches it
TARGET_REL = 1e-8
TARGET_SIZES = (16, 18, 20, 24)
TARGET_REF = 48
TARGET_AMPLITUDES = (1.0, 0.9, 0.8)


def test_bench_periodic_accuracy_target(benchmark):
    r"""Issue 14's periodic-orbit target: :math:`\langle U\rangle` of case 6 within
    ``TARGET_REL`` of N = K = ``TARGET_REF``, at the smallest N = K of ``TARGET_SIZES`` that
    reaches it (measured: 16 x 16 5.3e-8, 20 x 20 2.9e-9), and the time of a solve there: CPU
    and wall per point of an amplitude sweep through the built-once transcription (the sweep's
    first point builds; ``cpu_warm_s``, ``wall_warm_s`` are the others) and of a solve with a
    fresh build (``cpu_cold_s``), against the issue's former size 24 x 24 (fresh and warm) in
    the same run (``cpu_ratio_warm_vs_24``).  Gated on the accuracy and the status, not on
    time.  The reference and the candidates run at amplitude 1 (the sweep's first point)."""
    import time

    from rftbench.collocation import clear_transcription_cache

    def timed(n, a=1.0):
        t, w = time.process_time(), time.perf_counter()
        r = periodic_orbit(CASE, n, n, DEGREE, scheme="radau", amplitude=a)
        assert r.status == "success", (n, a, r.message)
        return time.process_time() - t, time.perf_counter() - w, r

    ref = timed(TARGET_REF)[2].mean_speed
    err = {n: abs(timed(n)[2].mean_speed / ref - 1) for n in TARGET_SIZES}
    n = next((m for m in TARGET_SIZES if err[m] <= TARGET_REL), None)
    assert n is not None, err
    out = {}

    def sweep(m):
        clear_transcription_cache()
        cold = timed(m)
        warm = [timed(m, a) for a in TARGET_AMPLITUDES[1:]]
        return cold, warm

    def run():
        out["target"] = sweep(n)

    base = sweep(24)
    benchmark.pedantic(run, rounds=1, iterations=1, warmup_rounds=0)
    (cold, warm), (cold24, warm24) = out["target"], base
    cpu_w = min(t for t, _, _ in warm)
    benchmark.extra_info.update({
        "n": n, "intervals": n, "rel_error_vs_ref": err[n], "rel_errors": {str(m): e for m, e in err.items()},
        "reference": TARGET_REF, "cpu_cold_s": cold[0], "wall_cold_s": cold[1],
        "cpu_warm_s": [t for t, _, _ in warm], "wall_warm_s": [w for _, w, _ in warm],
        "cpu_cold_24_s": cold24[0], "cpu_warm_24_s": [t for t, _, _ in warm24],
        "cpu_ratio_warm_vs_24": cpu_w / min(t for t, _, _ in warm24),
        "iterations": [r.iterations for _, _, r in warm]})
