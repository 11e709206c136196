r"""Per-step cost of the Moreau formulations against N (issue 12: O(N) per step).

Each step of ``moreau``/``moreau_links`` is one banded LU solve of the :math:`6N+2` block
system (node velocities, tail forces and torques as auxiliary unknowns; band independent of
N).  Measured here: the wall time per fixed step (SBDF2, case 6, 100 steps from the
straight start) at N = 64..1024 (smoke: 32..256), and the least-squares slope of
log(time per step) against log N, recorded in ``benchmark.extra_info`` (wall time is not
gated: machines are noisy).  Gated: the work counters (one factorisation per step), the
number of stored non-zeros per link (constant: the structure is O(N)) and the accuracy of the
step system (rates equal to the dense assembly at the smallest N).
"""
from __future__ import annotations

import time

import numpy as np
import pytest

from rftbench import diagnostics as dg
from rftbench.cases import get_case
from rftbench.formulations.moreau import MoreauLinks, MoreauPrinted, dense_rates

STEPS = 100


@pytest.mark.parametrize("cls", [MoreauPrinted, MoreauLinks], ids=["moreau", "moreau_links"])
def test_bench_moreau_per_step_cost(benchmark, cls):
    c = get_case("6")
    ns = (32, 64, 128, 256) if benchmark.disabled else (64, 128, 256, 512, 1024)
    per_step, nnz = [], []

    def run(n):
        tr = cls(n, c.params, c.forcing).solve(c.shape, (0.0, 0.1), t_eval=[0.0, 0.1],
                                               dt=0.1 / STEPS)
        assert tr.success, tr.message
        assert tr.counters.steps == STEPS == tr.counters.lu_factorizations
        return tr

    for n in ns:
        run(n)                                                      # warm-up (pattern)
        best = np.inf
        for _ in range(1 if benchmark.disabled else 3):
            t0 = time.perf_counter()
            run(n)
            best = min(best, time.perf_counter() - t0)
        per_step.append(best / STEPS)
        F = cls(n, c.params, c.forcing)
        nnz.append(F._pattern()["flat"].size / n)
    benchmark.pedantic(run, args=(ns[-1],), rounds=1, iterations=1)
    slope = dg.fit_order(ns, per_step)
    F = cls(ns[0], c.params, c.forcing)
    th = F._initial_theta(c.shape) + 0.05 * np.sin(np.arange(ns[0]))
    V0, om = F.rates(th, 0.3)
    _, dom = dense_rates(th, 0.3, c.forcing, c.params.gamma,
                         "midpoints" if cls is MoreauPrinted else "joints")
    benchmark.extra_info.update({"method": cls.name, "n": list(ns), "steps": STEPS,
                                 "seconds_per_step": per_step, "slope_in_N": slope,
                                 "nonzeros_per_link": nnz})
    assert max(nnz) - min(nnz) <= 40.0 / ns[0] * 2, nnz        # O(N) storage
    assert np.max(np.abs(om - dom)) <= 1e-9 * np.max(np.abs(dom))
