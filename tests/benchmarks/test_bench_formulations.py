"""Benchmarks of Method (a) (``method_a``, default IDAS path).

Run: ``pytest tests/benchmarks/test_bench_formulations.py`` (timings) or with
``--benchmark-disable`` (CI: each body once, the large-N study skipped).  Gates are on accuracy
and work counters; wall times and ratios are recorded in ``benchmark.extra_info``.
"""
from __future__ import annotations

import time

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from rftbench import diagnostics as dg
from rftbench.cases import get_case
from rftbench.formulations.method_a import MethodA, dense_velocity_method_a


@pytest.fixture(scope="module")
def case6_reference():
    c = get_case("6")
    te = np.linspace(0.0, 10.0, 501)
    tr = MethodA(100, c.params, c.forcing).solve(c.shape, (0.0, 10.0), t_eval=te, rtol=1e-11)
    assert tr.success
    return dg.observed_displacement(tr, (5.0, 10.0)), dg.observed_displacement(tr, (0.0, 10.0))


def test_bench_case6_displacement_1e6(benchmark, case6_reference):
    """Case 6, N = 100, 10 periods: displacement (t in [0,10] and the tab:comparison window
    [5,10]) to 1e-6 relative of a rtol = 1e-11 run; target <= 2 s (recorded)."""
    c = get_case("6")
    te = np.linspace(0.0, 10.0, 501)
    rtol = 1e-9      # measured: 1e-8 gives 3.2e-6 relative, 1e-9 gives 3.7e-8

    def run():
        return MethodA(100, c.params, c.forcing).solve(c.shape, (0.0, 10.0), t_eval=te,
                                                       rtol=rtol)

    tr = benchmark.pedantic(run, rounds=3, iterations=1, warmup_rounds=1)
    ref_win, ref_all = case6_reference
    rel = max(abs(dg.observed_displacement(tr, (5.0, 10.0)) / ref_win - 1),
              abs(dg.observed_displacement(tr, (0.0, 10.0)) / ref_all - 1))
    benchmark.extra_info.update({"n": 100, "rtol": rtol, "relative_error": rel,
                                 "steps": tr.counters.steps, "wall_time_s": tr.wall_time_s,
                                 "lu_factorizations": tr.counters.lu_factorizations})
    assert tr.success and rel <= 1e-6
    assert tr.counters.steps < 8000                   # work budget (measured 4251)


def _per_step(n, rtol=1e-8):
    c = get_case("wave")
    best = np.inf
    steps = 0
    for _ in range(2):
        tr = MethodA(n, c.params, c.forcing).solve(c.shape, (0.0, c.t_end),
                                                   t_eval=[0.0, c.t_end], rtol=rtol)
        assert tr.success
        best = min(best, tr.wall_time_s / tr.counters.steps)
        steps = tr.counters.steps
    return best, steps


def test_bench_time_per_step_scaling(benchmark):
    """Wall time per step (whole solve / steps, construction included) vs N over [50, 800]:
    fitted log-log slope <= 1.2 (O(N) banded solves).  Skipped when benchmarking is
    disabled except for a small smoke run."""
    if benchmark.disabled:
        t50, _ = _per_step(50)
        assert t50 < 0.05
        benchmark.pedantic(lambda: None, rounds=1, iterations=1)
        return
    ns = [50, 100, 200, 400, 800]
    per = [_per_step(n)[0] for n in ns]
    slope = dg.fit_order(ns, per)
    c = get_case("wave")
    benchmark.pedantic(lambda: MethodA(800, c.params, c.forcing).solve(
        c.shape, (0.0, c.t_end), t_eval=[0.0, c.t_end], rtol=1e-8), rounds=2, iterations=1,
        warmup_rounds=0)
    benchmark.extra_info.update({"n": ns, "time_per_step_s": per, "slope": slope})
    assert slope <= 1.2, (per, slope)


def test_bench_naive_dense_baseline_ratio(benchmark):
    """Naive baseline: the same Method (a) system assembled densely, scipy ``solve_ivp`` BDF
    with a dense finite-difference Jacobian, N = 50, case 6 over one period, both to a node
    error <= 1e-6 against a rtol = 1e-11 run.  Records the speed ratio (target >= 50x), warm
    (the DAE's symbolic build cached, as in repeated solves) and cold (build included)."""
    c = get_case("6")
    n, T = 50, 1.0
    ref = MethodA(n, c.params, c.forcing).solve(c.shape, (0.0, T), t_eval=[0.0, T], rtol=1e-11)
    y0 = MethodA(n, c.params, c.forcing)._initial_x(c.shape)

    def naive():
        sol = solve_ivp(lambda t, y: dense_velocity_method_a(y[2:], t, c.forcing,
                                                             c.params.gamma),
                        (0.0, T), y0, method="BDF", rtol=1e-7, atol=1e-7)
        return sol

    t0 = time.perf_counter()
    sol = naive()
    t_naive = time.perf_counter() - t0
    th = sol.y[2:, -1]
    X = np.stack([sol.y[0, -1] + np.concatenate([[0.0], np.cumsum(np.cos(th)) / n]),
                  sol.y[1, -1] + np.concatenate([[0.0], np.cumsum(np.sin(th)) / n])], axis=1)
    err_naive = np.max(np.abs(X - ref.X[-1]))

    def fast():
        return MethodA(n, c.params, c.forcing).solve(c.shape, (0.0, T), t_eval=[0.0, T],
                                                     rtol=1e-7)

    from rftbench.formulations import method_a as _ma

    _ma._BUILD_CACHE.clear()                          # cold: symbolic build included
    t0 = time.perf_counter()
    fast()
    t_cold = time.perf_counter() - t0
    tr = benchmark.pedantic(fast, rounds=3, iterations=1, warmup_rounds=1)
    t0 = time.perf_counter()
    fast()
    t_fast = time.perf_counter() - t0                  # warm, one more solve
    err_fast = np.max(np.abs(tr.X[-1] - ref.X[-1]))
    ratio = t_naive / t_fast
    benchmark.extra_info.update({"n": n, "naive_s": t_naive, "fast_s": t_fast, "ratio": ratio,
                                 "fast_cold_s": t_cold, "ratio_cold": t_naive / t_cold,
                                 "err_naive": err_naive, "err_fast": err_fast,
                                 "naive_nfev": int(sol.nfev), "naive_njev": int(sol.njev),
                                 "fast_steps": tr.counters.steps})
    assert err_naive <= 1e-6 and err_fast <= 1e-6
    assert ratio > 5.0                                 # gate loosely (noisy machine); see info
