"""Benchmarks of the linear theory and of the paper's linear optimisation problems.

* ``linear_summary`` of case 6 (modal sums at k_max = 12 plus the direct Chebyshev solve of the
  linear periodic problem ``theta_eqn2_2``): gated on agreement of the k_max = 12 sum with the
  direct solve to the documented truncation (relative 1e-2; measured 7.7e-3 for case 6).
* ``solve_linear_optimum`` by IPOPT (20 seeded random starts):

  - eq. ``optimization`` with the work constraint only, ``m_max=3, k_max=10, W=1``;
  - the norm-only variant, ``m_max=1, k_max=12`` (the paper's cases 8, 9).

  Both are gated on the closed-form optimum (generalised / ordinary symmetric eigenproblem,
  :func:`rftbench.linear.optimize.closed_form_mean_speed`): relative difference <= 1e-9, and
  on the IPOPT work: total iterations over the 20 starts within a budget (measured 599 and
  339; budgets 2x).  ``extra_info`` records the iterations (total, max per start), the
  return status, the cold time (symbolic NLP build included), and the ratio of the IPOPT
  multistart to the closed form, both measured in this run.

Everything here is sub-second, so ``--benchmark-disable`` runs the same problems once.
"""
from __future__ import annotations

import time

import pytest

from rftbench.cases import get_case
from rftbench.linear import optimize as lo
from rftbench.linear.theory import linear_summary


def _best_of(fn, k=3):
    best = float("inf")
    for _ in range(k):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def test_bench_linear_summary_case6(benchmark):
    c = get_case("6")
    r = benchmark.pedantic(lambda: linear_summary(c.forcing, c.params, 12), rounds=5,
                           iterations=1, warmup_rounds=1)
    rel = r["truncation_error"] / abs(r["mean_speed_converged"])
    benchmark.extra_info.update({"case": "6", "k_max": 12, "n_cheb": r["n_cheb"],
                                 "mean_speed_modal": r["mean_speed"],
                                 "mean_speed_converged": r["mean_speed_converged"],
                                 "work_converged": r["work_converged"],
                                 "truncation_rel": rel})
    assert rel <= 1e-2, rel


@pytest.mark.parametrize("label,kw,iter_budget", [
    pytest.param("work_only_m3_k10", {"m_max": 3, "k_max": 10, "norm_constraint": False}, 1200,
                 id="work_only_m3_k10"),
    pytest.param("norms_only_m1_k12", {"m_max": 1, "k_max": 12, "work_constraint": False}, 700,
                 id="norms_only_m1_k12"),
])
def test_bench_linear_optimum(benchmark, label, kw, iter_budget):
    closed_kw = {"work_constraint": kw.get("work_constraint", True),
                 "norm_constraint": kw.get("norm_constraint", True)}
    lo._solver.cache_clear()                      # cold: NLP build included
    t0 = time.perf_counter()
    lo.solve_linear_optimum(**kw)
    cold = time.perf_counter() - t0
    walls = []

    def run():
        t = time.perf_counter()
        out = lo.solve_linear_optimum(**kw)
        walls.append(time.perf_counter() - t)
        return out

    r = benchmark.pedantic(run, rounds=5, iterations=1, warmup_rounds=1)
    t_closed = _best_of(lambda: lo.closed_form_mean_speed(kw["m_max"], kw["k_max"], **closed_kw))
    closed = lo.closed_form_mean_speed(kw["m_max"], kw["k_max"], **closed_kw)
    its = [s["iterations"] for s in r.starts]
    rel = abs(r.mean_speed - closed) / abs(closed)
    benchmark.extra_info.update({
        "problem": label, **{k: v for k, v in kw.items()}, "starts": len(r.starts),
        "return_status": r.status, "ipopt_iterations_total": sum(its),
        "ipopt_iterations_max": max(its), "mean_speed": r.mean_speed, "closed_form": closed,
        "rel_diff_closed_form": rel, "cold_s": cold, "warm_s": min(walls),
        "closed_form_s": t_closed, "ratio_ipopt_over_closed_form": min(walls) / t_closed})
    assert r.feasible and r.status == "Solve_Succeeded", r.status
    assert rel <= 1e-9, rel
    assert sum(its) <= iter_budget, its
