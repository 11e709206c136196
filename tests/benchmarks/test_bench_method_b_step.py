r"""Per-step cost of ``method_b`` / ``method_b_bdf2`` (eq. ``method_b``; issue 14, Sec. 3).

The full report's most expensive runs are these fixed-step tension-DAE solves (50-unit
swimmers, 1e5 backward-Euler steps per case; the inextensibility section's 10-unit ladders).
Measured here, in one process: the CPU time per step (``time.process_time``, best of the
rounds) of a run of the default solver against the same run with ``predictor=1``, the
linear Newton guess of the code before the high-order predictor (whose outputs are bitwise
those of the code before this benchmark's commit: checked then on case 6 and 7, N = 100,
dt = 1e-3, 2 time units, both schemes), on

* ``method_b``, case 6, simplified Newton (the report's long runs);
* ``method_b_bdf2``, case 7, simplified Newton (the first step from straight needs the
  fallback to exact Newton: ``simplified_fallbacks`` = 1);
* ``method_b_bdf2``, case 6, exact Newton (the default of runs under ``LONG_RUN_STEPS``
  steps: the inextensibility section's ladders).

Full: N = 100, dt = 1e-3, t in [0, 2] (2000 steps); ``--benchmark-disable`` (CI): N = 32,
t in [0, 0.5].  Gated (no wall-time assertions: the machine is shared): both runs succeed; the
solutions agree to the Newton tolerance (positions within ``newton_tol``; tension within
10 ``newton_tol`` of its maximum, as ``test_simplified_newton_reaches_the_same_solution``);
the work counters -- the default takes less than half the Newton iterations of the linear
guess (where the saving comes from; measured: 1.06 against 3.03 per step in full mode, 1.28
against 3.15 in the smoke mode, whose 500 steps include the ~10-step initial layer of the
straight start, 7-31 iterations per step there with either guess).  Recorded in
``benchmark.extra_info``: CPU per step of both, their ratio, iterations and factorisations
per step, the differences.

Measured (full, shared 2-core machine, load ~3): CPU per step 1.46-2.39x less than
``predictor=1`` (method_b case 6 simplified 264 against 404 us, 1.06 against 3.03 iterations
per step; method_b_bdf2 case 7 simplified 299 against 435 us; method_b_bdf2 case 6 exact 278
against 665 us, 1.04 against 3.01 factorisations per step); against the code before this
issue's changes (main at 932cf2d, loaded from its source in the same process, best of 3
alternating runs): 594 -> 272 us per step (method_b, case 6, simplified), 669 -> 285 us
(method_b_bdf2, case 7, simplified), 895 -> 283 us (method_b_bdf2, case 6, exact); positions
within 1.8e-14 (module notes of :mod:`rftbench.formulations.method_b` for more).
"""
from __future__ import annotations

import time

import numpy as np
import pytest

from rftbench.cases import get_case
from rftbench.formulations import FORMULATIONS

PROBLEMS = [("method_b", "6", True), ("method_b_bdf2", "7", True), ("method_b_bdf2", "6", False)]


def _run(name, case, n, t_end, simplified, **kw):
    c = get_case(case)
    m = FORMULATIONS[name](n, c.params, c.forcing, simplified_newton=simplified, **kw)
    te = np.linspace(0.0, t_end, int(round(20 * t_end)) + 1)
    start = time.process_time()
    tr = m.solve(c.shape, (0.0, t_end), t_eval=te, dt=1e-3)
    cpu = time.process_time() - start
    assert tr.success, tr.message
    return tr, cpu / tr.counters.steps, m


@pytest.mark.parametrize("name,case,simplified", PROBLEMS,
                         ids=[f"{p[0]}-case{p[1]}-{'simplified' if p[2] else 'exact'}"
                              for p in PROBLEMS])
def test_bench_method_b_per_step_cost(benchmark, name, case, simplified):
    n, t_end, rounds = (32, 0.5, 1) if benchmark.disabled else (100, 2.0, 3)
    best = {}
    for _ in range(rounds):
        for label, kw in (("default", {}), ("linear_guess", {"predictor": 1})):
            tr, per_step, m = _run(name, case, n, t_end, simplified, **kw)
            if label not in best or per_step < best[label][1]:
                best[label] = (tr, per_step, m)
    benchmark.pedantic(_run, args=(name, case, n, t_end, simplified), rounds=1, iterations=1)
    (a, ca, ma), (b, cb, mb) = best["default"], best["linear_guess"]
    tol = ma.newton_tol
    dx = float(np.abs(a.X - b.X).max())
    dten = float(np.abs(a.raw.tension - b.raw.tension).max())
    ka, kb = a.counters, b.counters
    benchmark.extra_info.update({
        "method": name, "case": case, "n": n, "dt": 1e-3, "t_end": t_end,
        "simplified_newton": simplified, "steps": ka.steps,
        "cpu_per_step_s": ca, "cpu_per_step_linear_guess_s": cb,
        "cpu_ratio_linear_guess_over_default": cb / ca,
        "iterations_per_step": ka.newton_iterations / ka.steps,
        "iterations_per_step_linear_guess": kb.newton_iterations / kb.steps,
        "lu_per_step": ka.lu_factorizations / ka.steps,
        "lu_per_step_linear_guess": kb.lu_factorizations / kb.steps,
        "predictor_fallbacks": ma.predictor_fallbacks,
        "simplified_fallbacks": [ma.simplified_fallbacks, mb.simplified_fallbacks],
        "max_abs_dX": dx, "max_abs_dtension": dten})
    assert ka.steps == kb.steps
    assert dx <= tol
    assert dten <= 10 * tol * float(np.abs(b.raw.tension).max())
    assert ka.newton_iterations < 0.5 * kb.newton_iterations


KERNEL_NS = (16, 64, 256)


@pytest.mark.parametrize("n", KERNEL_NS)
@pytest.mark.parametrize("name,case,simplified", PROBLEMS,
                         ids=[f"{p[0]}-case{p[1]}-{'simplified' if p[2] else 'exact'}"
                              for p in PROBLEMS])
def test_bench_method_b_kernel(benchmark, name, case, simplified, n):
    """The compiled Newton kernel (``kernel="numba"``, the default) against the numpy path
    (``kernel="numpy"``) in the same process: CPU per step (best of the rounds, after a warm-up
    run that loads the compiled code), at N = 16, 64, 256, dt = 1e-3 over [0, 2] (smoke mode:
    [0, 0.1]).  Gated: the trajectories and tensions are equal to the bit, and so are the work
    counters.  Recorded: both CPU times per step and their ratio."""
    t_end, rounds = (0.1, 1) if benchmark.disabled else (2.0, 3)
    _run(name, case, n, 0.01, simplified, kernel="numba")          # load (or compile) the kernel
    best = {}
    for _ in range(rounds):
        for kernel in ("numba", "numpy"):
            tr, per_step, m = _run(name, case, n, t_end, simplified, kernel=kernel)
            if kernel not in best or per_step < best[kernel][1]:
                best[kernel] = (tr, per_step, m)
    benchmark.pedantic(_run, args=(name, case, n, t_end, simplified), rounds=1, iterations=1)
    (a, ca, _), (b, cb, _) = best["numba"], best["numpy"]
    benchmark.extra_info.update({
        "method": name, "case": case, "n": n, "dt": 1e-3, "t_end": t_end,
        "simplified_newton": simplified, "steps": a.counters.steps,
        "cpu_per_step_numba_s": ca, "cpu_per_step_numpy_s": cb,
        "cpu_ratio_numpy_over_numba": cb / ca,
        "iterations_per_step": a.counters.newton_iterations / a.counters.steps})
    assert a.X.tobytes() == b.X.tobytes()
    assert a.raw.tension.tobytes() == b.raw.tension.tobytes()
    assert a.counters.__dict__ == b.counters.__dict__
