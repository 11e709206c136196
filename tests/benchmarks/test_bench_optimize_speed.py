r"""Issue 14 section 1: the nonlinear optimum's new phase gauge against the former direct solve.

:func:`rftbench.optimize.solve_nonlinear_optimum` with ``gauge='phase'`` (the default with the
norm constraint: phase condition, shift onto :math:`\sum a^2=\sum b^2`, polish on the stated
NLP) and ``gauge='norm'`` (the former method, kept callable) on the same configuration in the
same run; ``norm`` runs first, ``phase`` records the ratios against it.

Gates (work counters and statuses, never wall time):

* ``phase``: status ``success`` and every continuation step ``Solve_Succeeded`` (both stages);
* ``phase`` total IPOPT iterations <= ``ITER_FRACTION`` of ``norm``'s (measured 19/39 at the
  smoke size, 22/51 at N = K = 16, k_max = 6, A = 1);
* equal mean speeds (``REL_TOL``, IPOPT's tol) at every step where ``norm`` reached
  ``Solve_Succeeded`` (its "acceptable" first step at N = K = 16 is 2.4e-6 off; measured
  agreement 1e-12-2e-12, 1.5e-8 at N = K = 32).

``extra_info``: iterations and return statuses per step, CPU seconds (``time.process_time``,
stable under load) and wall seconds of the solve, ``cpu_ratio_vs_norm``, ``iter_ratio_vs_norm``.

``--benchmark-disable`` (CI smoke): N = 12, K = 8, k_max = 4, A = 0.5 only (~4 s CPU for both).

``test_bench_optimum_cache_and_adaptive``: main's method (``before``: fresh build, the sequence
0.25, 0.5, ...) against the CLI's new defaults (``after_cold``: adaptive continuation through
the NLP cache, built in this call; ``after_warm``: 0.9 of the amplitude, the cache hit), in one
run.  Gated on statuses, ``after_cold`` phase-gauge iterations <= ``before``'s (the polish
moves with round-off), its speed at least as fast
(slack ``SPEED_REL``) and within ``before``'s IPOPT tol, and ``after_warm`` building nothing.
Measured (CPU s, 2 cores shared with ~10 jobs): N = K = 16, k_max = 6, A = 1: 4.38 / 2.86 /
1.94 (ratios 0.65 / 0.44), 22 / 18 / 16 iterations, speeds equal to 2e-12; smoke size 1.22 /
0.79 / 0.52.  N = K = 32, k_max = 12, A = 1 (separate runs): 80.9 s (46 iterations) / 31.1 s
(13 + 5), the adaptive optimum 1.6e-8 faster.

``test_bench_optimum_cached_gamma_sweep``: five drag ratios through one cached NLP (the default
reduced solver) against a fresh build per point, in one run (``cpu_ratio_cached_vs_fresh``).
Measured (CPU per point, load ~2): N = 12, K = 8, k_max = 4, A = 0.5: 0.25 s fresh vs 0.16 s
cached (ratio 0.64); N = K = 16, k_max = 6, A = 1: 0.86-0.96 s vs 0.67-0.68 s (0.75); same
iterations and speeds.  (An omega sweep still rebuilds the NLP: omega is in its key.)
"""
from __future__ import annotations

import time

import pytest

from rftbench.optimize import solve_nonlinear_optimum

from _bench_util import against_baseline, cached_against_fresh, timed_once

SMOKE = {"N12-K8-kmax4-A0.5": dict(n=12, intervals=8, k_max=4, amplitude=0.5)}
GRIDS = dict(SMOKE, **{"N16-K16-kmax6-A1": dict(n=16, intervals=16, k_max=6, amplitude=1.0),
                       "N32-K32-kmax12-A1": dict(n=32, intervals=32, k_max=12, amplitude=1.0)})
#: the IPOPT path's variants (the benchmarks below the reduced solver's compare IPOPT settings)
FULL = {k: dict(v, solver="ipopt") for k, v in GRIDS.items()}
GAUGES = ("norm", "phase")          # norm first: phase compares with it
ITER_FRACTION = 0.75
#: agreement of the two gauges' speeds where ``norm`` reached Solve_Succeeded, relative: the
#: IPOPT ``tol`` of these solves (1e-7, solve_nonlinear_optimum's default).  Measured 1e-12 -
#: 2e-12 at the smoke size and N = K = 16; 1.5e-8 at N = K = 32, k_max = 12, where the phase
#: gauge stopped short (-0.0243279864 against norm's -0.0243279868 and the reduced Newton-KKT
#: optimum -0.02432798675524, KKT error 4e-13) -- within its tolerance
REL_TOL = 1e-7
_RUNS: dict = {}


@pytest.mark.parametrize("gauge", GAUGES)
@pytest.mark.parametrize("name", list(FULL))
def test_bench_optimum_gauge(benchmark, name, gauge):
    if benchmark.disabled and name not in SMOKE:
        pytest.skip("heavy: runs only with benchmarking enabled")
    cfg = FULL[name]
    out = {}

    def run():
        t = time.process_time()
        out["res"] = solve_nonlinear_optimum(gauge=gauge, **cfg)
        out["cpu"] = time.process_time() - t
        return out["res"]

    benchmark.pedantic(run, rounds=1, iterations=1, warmup_rounds=0)
    res = out["res"]
    rec = {"config": name, "gauge": gauge, "status": str(res.status), "iterations": res.iterations,
           "iterations_per_step": [s["iterations"] for s in res.steps],
           "return_status_per_step": [s["return_status"] for s in res.steps],
           "phase_gauge_iterations_per_step": [s.get("phase_gauge_iterations") for s in res.steps],
           "mean_speed_per_step": [s["mean_speed"] for s in res.steps],
           "cpu_s": out["cpu"], "wall_time_s": res.wall_time_s}
    _RUNS[name, gauge] = rec
    benchmark.extra_info.update(rec)
    if gauge != "phase":
        return
    assert res.status == "success", rec
    assert all(r == "Solve_Succeeded" for r in rec["return_status_per_step"]), rec
    assert all(s["phase_gauge_return_status"] == "Solve_Succeeded" for s in res.steps), rec
    old = _RUNS.get((name, "norm"))
    if old is None:
        pytest.skip("the norm run of this configuration did not run first (selected alone?)")
    benchmark.extra_info.update({"cpu_ratio_vs_norm": rec["cpu_s"] / old["cpu_s"],
                                 "iter_ratio_vs_norm": rec["iterations"] / old["iterations"],
                                 "norm_iterations_per_step": old["iterations_per_step"],
                                 "norm_return_status_per_step": old["return_status_per_step"]})
    assert rec["iterations"] <= ITER_FRACTION * old["iterations"], (rec, old)
    for un, uo, ro in zip(rec["mean_speed_per_step"], old["mean_speed_per_step"],
                          old["return_status_per_step"]):
        if ro == "Solve_Succeeded":
            assert un == pytest.approx(uo, rel=REL_TOL)


# ------------------------------------------------------------------------------------------
# built-once NLP and adaptive continuation (issue 14 section 1, "build once" and "fewer steps")
# ------------------------------------------------------------------------------------------
#: variant -> solve_nonlinear_optimum options, run in this order in one process:
#: ``before`` = main's method (fresh build, the sequence 0.25, 0.5, ...), ``after_cold`` = the
#: new defaults of the CLI (adaptive continuation through the NLP cache, built in this call),
#: ``after_warm`` = the same again at 0.9 of the amplitude (a sweep point: the cache is hit).
VARIANTS = {"before": dict(cache=False, amplitudes=None),
            "after_cold": dict(cache=True, amplitudes="adaptive"),
            "after_warm": dict(cache=True, amplitudes="adaptive", amplitude_factor=0.9)}
#: one-sided slack of "after_cold at least as fast as before" (measured: 1.6e-8 faster at
#: N = K = 32, k_max = 12)
SPEED_REL = 1e-9
#: IPOPT ``tol`` of the ``before`` solve (objective scaled by the linear optimum's speed)
BEFORE_TOL = 1e-7
_CACHE_RUNS: dict = {}


@pytest.mark.parametrize("variant", list(VARIANTS))
@pytest.mark.parametrize("name", list(FULL))
def test_bench_optimum_cache_and_adaptive(benchmark, name, variant):
    """In-run ratios of CPU time (``time.process_time``) and wall time of ``after_cold`` and
    ``after_warm`` against ``before``; gated on statuses, iteration counts, equal speeds and the
    cache being hit by ``after_warm`` (no new build), never on time."""
    from rftbench import optimize as opt

    if benchmark.disabled and name not in SMOKE:
        pytest.skip("heavy: runs only with benchmarking enabled")
    cfg = dict(FULL[name])
    o = dict(VARIANTS[variant])
    cfg["amplitude"] = cfg["amplitude"] * o.pop("amplitude_factor", 1.0)
    if variant == "after_cold":
        opt.clear_nlp_cache()
    built = dict(opt._NLP_CACHE.entries)
    out = timed_once(benchmark, lambda: solve_nonlinear_optimum(**cfg, **o))
    res = out["res"]
    rec = {"config": name, "variant": variant, "amplitude": cfg["amplitude"],
           "status": str(res.status), "iterations": res.iterations,
           "steps": [s["amplitude"] for s in res.steps],
           "return_status_per_step": [s["return_status"] for s in res.steps],
           "phase_gauge_iterations": sum(s.get("phase_gauge_iterations", 0) for s in res.steps),
           "mean_speed": res.mean_speed, "cpu_s": out["cpu"], "wall_s": out["wall"],
           "adaptive": res.details.get("adaptive")}
    base = against_baseline(benchmark, _CACHE_RUNS, rec, variant, "before")
    if base is None:
        return
    if variant == "after_cold":
        # the direct step is solved at tol / 100 (ADAPTIVE_TOL_FACTOR): at least as fast as
        # the continuation's point (up to SPEED_REL) and within that solve's tolerance
        U = abs(base["mean_speed"])
        # the phase-gauge stages (the method); the polish from the shifted point moves with
        # round-off (3-9 iterations at the smoke size, test_bench_optimum_hessian_ad_and_start_mu)
        assert rec["phase_gauge_iterations"] <= base["phase_gauge_iterations"], (rec, base)
        assert rec["mean_speed"] <= base["mean_speed"] + SPEED_REL * U, (rec, base)
        assert rec["mean_speed"] == pytest.approx(base["mean_speed"], rel=BEFORE_TOL)
    else:       # the warm call reuses the cold call's NLP object: nothing rebuilt
        key = next(iter(built))
        assert len(built) == 1 and opt._NLP_CACHE.entries.get(key) is built[key]


# ------------------------------------------------------------------------------------------
# MX Hessian blocks and a small initial barrier parameter (issue 14 section 1, "the remaining
# factor"): the former settings (``hessian_ad='sx'``, ``start_mu=None``) against the new
# defaults, both through the CLI's path (adaptive direct step, fresh NLP), in one run.
# ------------------------------------------------------------------------------------------
#: variant -> solve_nonlinear_optimum options; ``former`` runs first, ``now`` compares with it
HESSIAN_VARIANTS = {"former": dict(hessian_ad="sx", start_mu=None),
                    "now": dict(hessian_ad="mx")}
#: relative agreement of the speeds (measured: 2e-15 at N = K = 16, 5.9e-10 at N = K = 32,
#: k_max = 12, where the direct step's own tol 1e-9 spreads repeated solves by up to 7e-9)
HESSIAN_REL_TOL = 1e-8
_HESS_RUNS: dict = {}


@pytest.mark.parametrize("variant", list(HESSIAN_VARIANTS))
@pytest.mark.parametrize("name", list(FULL))
def test_bench_optimum_hessian_ad_and_start_mu(benchmark, name, variant):
    """In-run ratios (CPU ``time.process_time``, wall) of ``now`` against ``former``; gated
    on statuses, ``Solve_Succeeded`` at both stages, ``now`` taking no more phase-gauge
    iterations (measured 9 -> 6 at the smoke size) and equal speeds (``HESSIAN_REL_TOL``),
    never on time.
    ``extra_info`` also carries IPOPT's CPU seconds in the Hessian, Jacobian and in total.
    Measured (CPU s, 2 cores shared with 3-4 other jobs, separate processes): N = K = 32,
    k_max = 12, A = 1: 33.7 -> 18.7 (13 + 5 -> 10 + 3 iterations; Hessian 0.52 -> 0.2-0.3 s per
    evaluation); N = K = 16, k_max = 6: 4.25 -> 2.91 (15 + 3 -> 10 + 3)."""
    if benchmark.disabled and name not in SMOKE:
        pytest.skip("heavy: runs only with benchmarking enabled")
    cfg = FULL[name]
    out = timed_once(benchmark, lambda: solve_nonlinear_optimum(
        **cfg, amplitudes="adaptive", cache=False, **HESSIAN_VARIANTS[variant]))
    res = out["res"]
    tm = res.details["ipopt_timing_s"]
    rec = {"config": name, "variant": variant, "status": str(res.status),
           "iterations": res.iterations,
           "return_status_per_step": [s["return_status"] for s in res.steps],
           "phase_gauge_return_status_per_step": [s.get("phase_gauge_return_status") for s in res.steps],
           "phase_gauge_iterations_per_step": [s.get("phase_gauge_iterations") for s in res.steps],
           "mean_speed": res.mean_speed, "cpu_s": out["cpu"], "wall_s": out["wall"],
           "ipopt_cpu_hessian_s": tm.get("t_proc_nlp_hess_l"),
           "ipopt_cpu_jacobian_s": tm.get("t_proc_nlp_jac_g"),
           "ipopt_cpu_total_s": tm.get("t_proc_total")}
    assert all(r == "Solve_Succeeded" for r in rec["phase_gauge_return_status_per_step"]), rec
    base = against_baseline(benchmark, _HESS_RUNS, rec, variant, "former")
    if base is None:
        return
    # start_mu acts on the phase-gauge stage: gate its iterations; the polish from the shifted
    # point moves with round-off (3-9 iterations at the smoke size over hessian_ad x start_mu)
    assert (sum(rec["phase_gauge_iterations_per_step"])
            <= sum(base["phase_gauge_iterations_per_step"])), (rec, base)
    assert rec["mean_speed"] == pytest.approx(base["mean_speed"], rel=HESSIAN_REL_TOL)


# ------------------------------------------------------------------------------------------
# the reduced-space Newton-KKT solver against IPOPT on the full NLP (issue 14 section 1, "a
# structure-exploiting formulation"), end to end through rftbench.api.optimal_forcing (the
# CLI's path: adaptive continuation, fresh NLP, the time-stepper verification at N = 128, 64)
# ------------------------------------------------------------------------------------------
#: variant -> optimal_forcing's ``solver``; ``ipopt`` (the former default) runs first
SOLVER_VARIANTS = ("ipopt", "auto")
#: relative agreement of the speeds (measured: 3e-15 at N = K = 32, k_max = 12, A = 1; IPOPT
#: stops at its tol 1e-9)
SOLVER_REL_TOL = 1e-9
_SOLVER_RUNS: dict = {}


@pytest.mark.parametrize("variant", SOLVER_VARIANTS)
@pytest.mark.parametrize("name", list(GRIDS))
def test_bench_optimum_reduced_vs_ipopt(benchmark, name, variant):
    """In-run ratios (CPU ``time.process_time``, wall) of the default ``auto`` (reduced
    Newton-KKT) against ``ipopt``, both including the verification; gated on status
    ``success`` (converged and verified), the solver each step used, equal speeds
    (``SOLVER_REL_TOL``) and fewer iterations, never on time.
    Measured (CPU s, one process, load ~2-4): N = K = 32, k_max = 12, A = 1: see
    ``extra_info`` (``cpu_ratio_vs_ipopt``)."""
    from rftbench import optimize as opt
    from rftbench.api import optimal_forcing

    if benchmark.disabled and name not in SMOKE:
        pytest.skip("heavy: runs only with benchmarking enabled")
    cfg = dict(GRIDS[name])
    n, K, k = cfg.pop("n"), cfg.pop("intervals"), cfg.pop("k_max")
    opt.clear_nlp_cache()
    out = timed_once(benchmark, lambda: optimal_forcing(n, K, k, solver=variant, **cfg))
    res = out["res"]
    steps = res.values["steps"]
    rec = {"config": name, "variant": variant, "status": str(res.status),
           "solver_status": res.solver_status, "iterations": res.values["iterations"],
           "solver_per_step": [s["solver"] for s in steps],
           "mean_speed": res.values["mean_speed"], "cpu_s": out["cpu"], "wall_s": out["wall"],
           "solve_wall_s": res.values["wall_time_s"], "verify_wall_s": res.values["verify_wall_time_s"],
           "verified_relative_difference": steps[-1]["verified_relative_difference"]}
    _SOLVER_RUNS[name, variant] = rec
    benchmark.extra_info.update(rec)
    assert res.status == "success", rec
    assert rec["solver_per_step"] == ["reduced" if variant == "auto" else "ipopt"] * len(steps), rec
    if variant == "ipopt":
        return
    base = _SOLVER_RUNS.get((name, "ipopt"))
    if base is None:
        pytest.skip("the ipopt run of this configuration did not run first (selected alone?)")
    benchmark.extra_info.update({"cpu_ratio_vs_ipopt": rec["cpu_s"] / base["cpu_s"],
                                 "wall_ratio_vs_ipopt": rec["wall_s"] / base["wall_s"],
                                 "iter_ratio_vs_ipopt": rec["iterations"] / base["iterations"]})
    assert rec["mean_speed"] == pytest.approx(base["mean_speed"], rel=SOLVER_REL_TOL)
    assert rec["iterations"] < base["iterations"], (rec, base)


# ------------------------------------------------------------------------------------------
# a gamma sweep through the built-once NLP (issue 14: gamma is an NLP parameter) against fresh
# builds, both with the default reduced Newton-KKT solver, in one run
# ------------------------------------------------------------------------------------------
SWEEP_GAMMAS = (0.5, 0.75, 1.0, 1.5, 2.0)
#: cached vs fresh, the reduced solver: the same arithmetic (measured bitwise equal speeds)
SWEEP_REL = 1e-12


@pytest.mark.parametrize("name", list(GRIDS))
def test_bench_optimum_cached_gamma_sweep(benchmark, name):
    r"""Five :math:`\gamma` through :func:`rftbench.optimize.cached_nlp` (one build, counted)
    against a fresh build per point (``cache=False``) in the same run: CPU seconds per point
    (``time.process_time``) and ``cpu_ratio_cached_vs_fresh`` (the cached sweep's points after
    the first, which builds) recorded; gated on statuses, one build for the cached sweep, equal
    speeds (``SWEEP_REL``) and iterations at every point, never on time."""
    from rftbench import optimize as opt

    if benchmark.disabled and name not in SMOKE:
        pytest.skip("heavy: runs only with benchmarking enabled")
    cfg = GRIDS[name]
    info = cached_against_fresh(
        benchmark, SWEEP_GAMMAS, lambda g, cached: solve_nonlinear_optimum(**cfg, gamma=g, cache=cached),
        opt.clear_nlp_cache, opt.OptimalForcingNLP, SWEEP_REL)
    benchmark.extra_info.update(config=name, gammas=list(SWEEP_GAMMAS), **info)
    opt.clear_nlp_cache()
