r"""Issue 14 section 1: the nonlinear optimum's new phase gauge against the former direct solve.

:func:`rftbench.optimize.solve_nonlinear_optimum` with ``gauge='phase'`` (the default with the
norm constraint: phase condition, shift onto :math:`\sum a^2=\sum b^2`, polish on the stated
NLP) and ``gauge='norm'`` (the former method, kept callable) on the same configuration in the
same run; ``norm`` runs first, ``phase`` records the ratios against it.

Gates (work counters and statuses, never wall time):

* ``phase``: status ``success`` and every continuation step ``Solve_Succeeded`` (both stages);
* ``phase`` total IPOPT iterations <= ``ITER_FRACTION`` of ``norm``'s (measured 19/39 at the
  smoke size, 22/51 at N = K = 16, k_max = 6, A = 1);
* equal mean speeds (``REL_TOL``) at every step where ``norm`` reached ``Solve_Succeeded``
  (its "acceptable" first step at N = K = 16 is 2.4e-6 off; measured agreement 1e-12-2e-12).

``extra_info``: iterations and return statuses per step, CPU seconds (``time.process_time``,
stable under load) and wall seconds of the solve, ``cpu_ratio_vs_norm``, ``iter_ratio_vs_norm``.

``--benchmark-disable`` (CI smoke): N = 12, K = 8, k_max = 4, A = 0.5 only (~4 s CPU for both).
"""
from __future__ import annotations

import time

import pytest

from rftbench.optimize import solve_nonlinear_optimum

SMOKE = {"N12-K8-kmax4-A0.5": dict(n=12, intervals=8, k_max=4, amplitude=0.5)}
FULL = dict(SMOKE, **{"N16-K16-kmax6-A1": dict(n=16, intervals=16, k_max=6, amplitude=1.0),
                      "N32-K32-kmax12-A1": dict(n=32, intervals=32, k_max=12, amplitude=1.0)})
GAUGES = ("norm", "phase")          # norm first: phase compares with it
ITER_FRACTION = 0.75
REL_TOL = 1e-9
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
