"""Benchmarks of Method (a) (``method_a``, default IDAS path), and the IDAS per-step cost in N
of ``moreau``, ``moreau_links`` and ``penalty`` (issue 12).

Run: ``pytest tests/benchmarks/test_bench_formulations.py`` (timings) or with
``--benchmark-disable`` (CI: each body once, the large-N study skipped).  CI gates are on
accuracy and work counters only; wall times and ratios are recorded in
``benchmark.extra_info``, and the wall-time targets (O(N) per-step slope, naive ratio >= 50)
are gated only in recorded runs (benchmarking enabled).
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
    rtol = 1e-9      # measured: 1e-8 gives 3.2e-6 relative, 1e-9 gives 1.0e-7 (4082 steps)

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
    assert tr.counters.steps < 8000                   # work budget (measured 4082)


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
        # smoke (CI): work counters, never wall time -- the step count does not grow with N
        # (measured 338 steps at N = 50, 389 at N = 100) and the chord Newton refactorises
        # rarely (35 and 42 LU factorisations), so the cost per step is that of the O(N)
        # banded solves
        c = get_case("wave")
        k = {}
        for n in (50, 100):
            tr = MethodA(n, c.params, c.forcing).solve(c.shape, (0.0, c.t_end),
                                                       t_eval=[0.0, c.t_end], rtol=1e-8)
            assert tr.success, tr.message
            k[n] = tr.counters
            assert k[n].lu_factorizations <= k[n].steps / 4, k[n]
        assert k[50].steps <= 700 and k[100].steps <= 1.5 * k[50].steps, k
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


#: naive-baseline tolerances: the fast path's own (``rtol = atol = 1e-7``), and the loosest
#: decade at which the baseline still meets the target (measured, N = 50: node error 2.9e-8 at
#: 1e-7, 7.6e-8 at 1e-6, 1.3e-6 at 3e-6).  The fast path needs 1e-7 (7.0e-7; 3e-7 gives
#: 1.8e-6), so the baseline at 1e-6 is the equal-accuracy comparison, at 1e-7 the
#: equal-tolerance one; both ratios are recorded.
NAIVE_RTOLS = (1e-7, 1e-6)
FAST_RTOL = 1e-7
NAIVE_TARGET = 1e-6


def _naive_dense(c, n, T, rtol):
    """The naive baseline: ``dense_velocity_method_a`` as the right-hand side of scipy's
    ``solve_ivp`` BDF with its dense finite-difference Jacobian.  Returns the final nodes,
    the wall time and the solution object."""
    y0 = MethodA(n, c.params, c.forcing)._initial_x(c.shape)
    t0 = time.perf_counter()
    sol = solve_ivp(lambda t, y: dense_velocity_method_a(y[2:], t, c.forcing, c.params.gamma),
                    (0.0, T), y0, method="BDF", rtol=rtol, atol=rtol)
    wall = time.perf_counter() - t0
    y, th = sol.y[:, -1], sol.y[2:, -1]
    X = np.stack([y[0] + np.concatenate([[0.0], np.cumsum(np.cos(th)) / n]),
                  y[1] + np.concatenate([[0.0], np.cumsum(np.sin(th)) / n])], axis=1)
    return X, wall, sol


def test_bench_naive_dense_baseline_ratio(benchmark):
    """Naive baseline: the same Method (a) system assembled densely, scipy ``solve_ivp`` BDF
    with a dense finite-difference Jacobian, N = 50, case 6 over one period, both to a node
    error <= 1e-6 against a rtol = 1e-11 run.  Records the speed ratio (target >= 50x), warm
    (repeated solves of the same problem: the DAE's build, IDAS integrator and consistent
    start cached) and cold (``_BUILD_CACHE`` cleared: symbolic build, integrator creation and
    consistent start included), as min and median over repeated solves, against the
    baseline's fastest of two runs at each of ``NAIVE_RTOLS``.  With ``--benchmark-disable``:
    one baseline run at the fast path's tolerance, one cold and one warm solve."""
    from rftbench.formulations import method_a as _ma

    c = get_case("6")
    n, T = 50, 1.0
    ref = MethodA(n, c.params, c.forcing).solve(c.shape, (0.0, T), t_eval=[0.0, T], rtol=1e-11)
    smoke = benchmark.disabled
    naive = {}
    for rtol in NAIVE_RTOLS[:1] if smoke else NAIVE_RTOLS:
        runs = [_naive_dense(c, n, T, rtol) for _ in range(1 if smoke else 2)]
        X, _, sol = runs[0]
        naive[rtol] = {"s": min(r[1] for r in runs), "err": float(np.max(np.abs(X - ref.X[-1]))),
                       "nfev": int(sol.nfev), "njev": int(sol.njev)}

    walls = []

    def fast():
        tr = MethodA(n, c.params, c.forcing).solve(c.shape, (0.0, T), t_eval=[0.0, T],
                                                   rtol=FAST_RTOL)
        walls.append(tr.wall_time_s)
        return tr

    cold = []
    for _ in range(1 if smoke else 3):
        _ma._BUILD_CACHE.clear()                      # cold: symbolic build included
        fast()
        cold.append(walls.pop())
    tr = benchmark.pedantic(fast, rounds=1 if smoke else 5, iterations=1,
                            warmup_rounds=0 if smoke else 1)
    warm = walls[-(1 if smoke else 5):]
    err_fast = float(np.max(np.abs(tr.X[-1] - ref.X[-1])))
    t_naive = naive[FAST_RTOL]["s"]
    info = {"n": n, "fast_rtol": FAST_RTOL, "err_fast": err_fast,
            "fast_s": min(warm), "fast_median_s": float(np.median(warm)),
            "fast_cold_s": min(cold), "fast_cold_median_s": float(np.median(cold)),
            "naive_s": t_naive, "err_naive": naive[FAST_RTOL]["err"],
            "ratio": t_naive / min(warm), "ratio_median": t_naive / float(np.median(warm)),
            "ratio_cold": t_naive / min(cold),
            "ratio_cold_median": t_naive / float(np.median(cold)),
            "naive": {f"{r:g}": v for r, v in naive.items()}, "fast_steps": tr.counters.steps}
    for rtol, v in naive.items():
        if rtol != FAST_RTOL and v["err"] <= NAIVE_TARGET:      # the equal-accuracy ratios
            info.update({f"ratio_naive_rtol_{rtol:g}": v["s"] / min(warm),
                         f"ratio_cold_naive_rtol_{rtol:g}": v["s"] / min(cold)})
    benchmark.extra_info.update(info)
    assert all(v["err"] <= NAIVE_TARGET for r, v in naive.items() if r == FAST_RTOL)
    assert err_fast <= NAIVE_TARGET
    # work counters (CI and recorded runs): the baseline's right-hand-side evaluations, each
    # a dense O(N^2) assembly, plus N + 2 per finite-difference Jacobian, against the fast
    # path's O(N) banded residuals -- measured 885 + 55 x 52 = 3745 vs 679 at N = 50
    nv = naive[FAST_RTOL]
    assert nv["nfev"] + nv["njev"] * (n + 2) >= 4 * tr.counters.rhs_evals, (nv, tr.counters)
    assert tr.counters.lu_factorizations <= tr.counters.steps / 4, tr.counters
    if not smoke:   # recorded runs only: the target, on the warm equal-tolerance ratio
        assert info["ratio"] >= 50.0, info          # measured 116x (idle 2-core machine)


#: the adaptive (IDAS) per-step study of the issue-12 formulations: N ladders (benchmark,
#: smoke) and the span of case 6 from the straight start
IDAS_COST_NS = {"full": (32, 64, 128, 256, 512), "smoke": (16, 32, 64)}
IDAS_COST_T = 0.5


@pytest.mark.parametrize("name", ["moreau", "moreau_links", "penalty"])
def test_bench_idas_cost_per_step_in_n(benchmark, name):
    r"""CPU time per IDAS step against N (case 6, t in [0, 0.5] from straight, rtol 1e-6),
    least-squares slope of log(cost) in log N recorded (``spectral_ct``'s:
    ``test_bench_spectral_ct.py``).  Measured (nice 10, load 6-8, best of 2 warm solves;
    ``method_a`` alongside: 48, 64, 177, 249, 413 us, slope 0.82) at N = 32..512:
    ``moreau`` 72, 104, 268, 409, 911 us (slope 0.93), ``moreau_links`` 42, 86, 159, 355,
    748 us (1.04), ``penalty`` 60, 178, 295, 1011, 2518 us (1.33: the sparse QR of its
    3N-block DAE fills in); ``moreau``'s fixed-step SBDF2 (one banded ``dgbsv`` per step,
    ``test_bench_moreau.py``) 0.49, 0.76, 0.99, 2.0, 3.1 ms at N = 64..1024 (0.68).  Gated
    only on work counters: the step count grows by at most 2x over the ladder (no
    stiffness breakdown as N grows); the CPU times are recorded, never asserted."""
    from rftbench.formulations import get_formulation

    cls = get_formulation(name)
    c = get_case("6")
    ns = IDAS_COST_NS["smoke" if benchmark.disabled else "full"]
    costs, steps = [], []

    def measure():
        costs.clear()
        steps.clear()
        for n in ns:
            best = np.inf
            for rep in range(1 if benchmark.disabled else 3):
                F = cls(n, c.params, c.forcing)
                cpu = time.process_time()
                tr = F.solve(c.shape, (0.0, IDAS_COST_T), t_eval=[0.0, IDAS_COST_T], rtol=1e-6)
                cpu = time.process_time() - cpu
                assert tr.success, tr.message
                if rep or benchmark.disabled:          # the first is the warm-up (build)
                    best = min(best, cpu / tr.counters.steps)
            costs.append(best)
            steps.append(tr.counters.steps)

    benchmark.pedantic(measure, rounds=1, iterations=1)
    slope = float(np.polyfit(np.log(ns), np.log(costs), 1)[0])
    benchmark.extra_info.update({"method": name, "n": list(ns), "cpu_per_step_s": costs,
                                 "steps": steps, "slope_log_cost_log_n": slope})
    assert max(steps) <= 2 * min(steps), steps
