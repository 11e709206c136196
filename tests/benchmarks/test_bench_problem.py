"""Benchmark: a user problem costs what the equivalent registry case costs.

``examples/problems/case6.toml`` (expression profiles F1 = cos(2 pi s), F2 = sin(2 pi s),
normalised) against the registry case 6 (``Cos``/``Sin`` profiles), every formulation at the
same N and step control, in one run.  Target (issue 10): per step <= 1.1x.

Gates (also in CI, ``--benchmark-disable``): the profiles agree to ~1e-15, so a fixed-step
method takes the same steps and gives the same displacement to 1e-9 relative; an adaptive one
takes a different step sequence (its error control sees the round-off; measured 0.5 % and
7.5 % more or fewer steps for method_a and method_a_printed at N = 32, rtol 1e-8): steps within
15 %, displacement within 10 rtol absolute (positions are O(1)).  The per-step timing ratio (best of ``ROUNDS``) is recorded in
``extra_info`` (``ratio_per_step``), not asserted: wall time is no test criterion.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from rftbench.api import Problem, methods, simulate

FILE = str(Path(__file__).resolve().parents[2] / "examples/problems/case6.toml")
ROUNDS = 5

#: step control per method in smoke mode (``--benchmark-disable``) where the default rtol 1e-8
#: is costly: the Moreau variants' VSBDF2 (second order, ~15 s each at rtol 1e-8 over t = 0.5)
SMOKE_STEP = {"moreau": {"rtol": 1e-6}, "moreau_links": {"rtol": 1e-6}}


def _best(problem, method, step, t_end):
    best, res = np.inf, None
    for _ in range(ROUNDS):
        t0 = time.perf_counter()
        res = simulate(problem, method, 32, t_end=t_end, window=(0.0, t_end), **step)
        best = min(best, time.perf_counter() - t0)
    return best, res


@pytest.mark.parametrize("method", [m["name"] for m in methods()])
def test_bench_user_problem_costs_the_registry_case(benchmark, method):
    info = next(m for m in methods() if m["name"] == method)
    step = {"rtol": 1e-8} if "rtol" in info["step_modes"] else {"dt": 1e-3}
    if benchmark.disabled:
        step = SMOKE_STEP.get(method, step)
    t_end = 0.5 if benchmark.disabled else 2.0
    user, case = Problem.from_file(FILE), Problem.from_case("6")
    simulate(user, method, 32, t_end=0.05, **step)            # warm caches (CasADi builds)
    simulate(case, method, 32, t_end=0.05, **step)
    if benchmark.disabled:
        tu, ru = 0.0, simulate(user, method, 32, t_end=t_end, window=(0.0, t_end), **step)
        tc, rc = 0.0, simulate(case, method, 32, t_end=t_end, window=(0.0, t_end), **step)
    else:
        tc, rc = _best(case, method, step, t_end)
        tu, ru = benchmark.pedantic(lambda: _best(user, method, step, t_end), rounds=1,
                                    iterations=1)
    assert ru.success and rc.success
    rel = abs(ru.displacement_window / rc.displacement_window - 1)
    if "dt" in step:
        assert ru.steps == rc.steps and rel <= 1e-9
    else:
        assert abs(ru.steps / rc.steps - 1) <= 0.15
        assert abs(ru.displacement_window - rc.displacement_window) <= 10 * step["rtol"], rel
    benchmark.extra_info.update({"method": method, "n": 32, "t_end": t_end, **step,
                                 "steps": ru.steps, "user_s": tu, "registry_s": tc,
                                 "registry_steps": rc.steps,
                                 "ratio_per_step": (tu / ru.steps) / (tc / rc.steps) if tc else None})
