r"""Benchmark of the nonlinear optimal forcing (``rftbench optimize``, :mod:`rftbench.optimize`).

Issue 4 (section 5): "Nonlinear optimum at N = 32 in <= 10 min" on the 2-core machine.  The
wall time is *recorded* (``wall_time_s``, ``target_wall_s``, ``within_target``), never asserted.

Configurations (Chebyshev N = 32, K = 32 Radau IIA d = 3 intervals per period — N = K as in the
collocation benchmark's 32 x 32 point — continuation from the linear optimum, the module's
default amplitudes 0.25, 0.5, 1, ...):

* ``norm``: analogue of eq. ``optimization2`` as the paper solves it — :math:`m_{max}=1`,
  :math:`k_{max}=12` (Fig. ``fig:optimize`` (B)-(C)) — with :math:`\sum a^2=\sum b^2=A^2`,
  :math:`A=1` (the paper's normalisation :math:`\|F_1\|=\|F_2\|=1` of cases 8-9, and the CLI
  default).  The printed work constraint W = 1 is infeasible on that sphere (see the report), so
  the norm alone is imposed, as in case 8.
* ``work``: analogue of eq. ``optimization`` (work only, gauge :math:`|a|=|b|`),
  :math:`W^*=10^{-3}`, :math:`k_{max}=6` (the CLI default).  The paper's W = 1 would be
  :math:`A\approx139` at :math:`k_{max}=10`, far outside any resolvable regime;
  :math:`W^*=10^{-3}` is a linear-optimum amplitude :math:`A=1.57`, where the nonlinear speed is
  ~1 % below the linear one.  Measured: the paper's :math:`k_{max}=10` is *not* resolved at
  N = 32 (the work-only optimum is dominated by :math:`\psi_9`; its speed at N = 48 differs by
  2 % and the time-stepper agrees with N = 48), so it would fail the refinement gate below.

Gates (accuracy and work counters):

* every continuation step ``optimal``/``acceptable`` and the constraints hold to IPOPT's
  ``constraint_tol`` (1e-9);
* total solver iterations <= ``ITER_BUDGET`` (IPOPT, before the reduced Newton-KKT default:
  measured 63 for ``norm``, 17 for ``work``; the default solver: 9 and 11, in
  ``reference/benchmarks``; ``solver_per_step`` says which solver each step used);
* the optimum is resolved: its coefficients re-solved by Newton on a refined collocation
  (N = 48 at the same K; N = 32 at K = 64) give the same mean speed to ``REL_TOL``;
* re-verification from a straight fibre (``method_a``, window [2, 4]) at 128, 256 and 512
  segments: the 256/512 Richardson extrapolation (declared space order) agrees with the
  optimum's mean speed to ``REL_TOL`` (the 128/256 one gives ``ts_error_estimate``).

``REL_TOL`` = 2e-5 relative, from the measured discretisation errors: collocation refinement
4e-8 (``norm``) and 1e-6 (``work``); the extrapolated time-stepper differs from the optimum by
1.5e-7 (``norm``) and 2.2e-6 (``work``), and its own error estimate (``ts_error_estimate``: the
extrapolations from 128/256 and 256/512 segments) is 4.7e-6 / 6.4e-6.  An
under-resolved optimum fails it: N = K = 16 differs from the time-stepper by 4e-4 (see
``tests/verification/test_optimize_nonlinear.py``), :math:`k_{max}=10` at N = 32 by 2e-2.

``--benchmark-disable`` (CI smoke): each configuration runs at a small stand-in ``SMOKE_OF``
(N = 16, K = 8, k_max = 4; the norm one at A = 0.5, the work one at W* = 1e-4), gated on the
same work counters and constraints and on the refinement check (N = 20 at the same K, K = 16 at
the same N) to ``REL_TOL``; the time-stepper re-verification is the full mode's (at these
sizes it is ``tests/unit/test_runner_optimize.py``'s).  Measured (norm / work): IPOPT
iterations 36 (14 + 22, two continuation steps) / 6; refinement differences N 16 -> 20
9.8e-7 / 1.2e-5 and K 8 -> 16 4.5e-7 / 3.1e-8 (N = 12 would be unresolved: 6e-4 from N = 16);
~7 s and ~4 s with the refinement solves.
"""
from __future__ import annotations

import numpy as np
import pytest

from rftbench._util import Status
from rftbench.formulations import get_formulation
from rftbench.optimize import (OptimalForcingNLP, solve_nonlinear_optimum,
                               verify_by_time_stepping)
from rftbench.report.build import richardson

DEGREE = 3
SCHEME = "radau"
CONFIGS = {
    "norm-N32-K32-kmax12-A1": dict(n=32, intervals=32, k_max=12, amplitude=1.0, work=None,
                                   norm_constraint=True),
    "work-N32-K32-kmax6-W1e-3": dict(n=32, intervals=32, k_max=6, amplitude=None, work=1e-3,
                                     norm_constraint=False),
}
#: config -> its CI smoke stand-in (same constraint kind, small sizes)
SMOKE_OF = {
    "norm-N32-K32-kmax12-A1": dict(n=16, intervals=8, k_max=4, amplitude=0.5, work=None,
                                   norm_constraint=True),
    "work-N32-K32-kmax6-W1e-3": dict(n=16, intervals=8, k_max=4, amplitude=None, work=1e-4,
                                     norm_constraint=False),
}
SMOKE_REFINED_N = 20
TARGET_WALL_S = 600.0       # issue 4: <= 10 min at N = 32 (recorded only)
ITER_BUDGET = 150           # total solver iterations over the continuation (IPOPT: 63, 17)
CONSTRAINT_TOL = 1e-9       # solve_nonlinear_optimum's default constraint_tol
REL_TOL = 2e-5              # see the module notes
VERIFY_N = (128, 256, 512)  # time-stepper segments (refined by 2)
REFINED_N = 48              # spatial refinement of the collocation check (same K)


def _refined_speed(cfg: dict, c: np.ndarray, n: int, intervals: int) -> float:
    """Mean speed of the forcing ``c`` on its periodic orbit at (``n``, ``intervals``): Newton
    on the transcription, the optimiser's functional (no optimisation)."""
    nlp = OptimalForcingNLP(n, intervals, DEGREE, SCHEME, cfg["k_max"], c)
    w, ok, viol, _ = nlp.newton_orbit(c)
    assert ok, (n, intervals, viol)
    return nlp.evaluate(w, c)["mean_speed"]


@pytest.mark.parametrize("name", list(CONFIGS))
def test_bench_nonlinear_optimum_n32(benchmark, name):
    smoke = benchmark.disabled
    cfg = SMOKE_OF[name] if smoke else CONFIGS[name]
    out = {}

    def run():
        out["res"] = solve_nonlinear_optimum(degree=DEGREE, scheme=SCHEME,
                                             constraint_tol=CONSTRAINT_TOL, **cfg)
        return out["res"]

    benchmark.pedantic(run, rounds=1, iterations=1, warmup_rounds=0)
    res = out["res"]
    steps = res.steps
    info = {
        "config": name, "n": res.n, "intervals": res.intervals, "degree": res.degree,
        "k_max": res.k_max, "amplitude": res.amplitude, "work_target": res.work_target,
        "norm_constraint": res.norm_constraint, "n_unknowns": res.details["n_unknowns"],
        "status": res.status, "return_status": res.return_status,
        "continuation_amplitudes": [s["amplitude"] for s in steps],
        "iterations_per_step": [s["iterations"] for s in steps],
        "solver_per_step": [s["solver"] for s in steps],
        "return_status_per_step": [s["return_status"] for s in steps],
        "step_wall_s": [s["wall_time_s"] for s in steps],
        "iterations": res.iterations, "constraint_violation": res.constraint_violation,
        "mean_speed": res.mean_speed, "work_per_period": res.work_per_period,
        "linear_optimum_speed": steps[-1]["linear_optimum_speed"],
        "nonlinear_speed_of_linear_optimum": steps[-1]["nonlinear_speed_of_linear_optimum"],
        "wall_time_s": res.wall_time_s, "target_wall_s": TARGET_WALL_S,
        "within_target": res.wall_time_s <= TARGET_WALL_S,
        "ipopt_timing_s": res.details["ipopt_timing_s"]}
    benchmark.extra_info.update(info)
    assert res.converged, [(s["amplitude"], s["return_status"], s["constraint_violation"])
                           for s in steps]
    # every step converged, none only "acceptable" (issue 14)
    assert all(s["status"] == Status.SUCCESS for s in steps), info["return_status_per_step"]

    c = np.concatenate([res.a, res.b])
    U = res.mean_speed
    # resolution of the optimum: the same coefficients on refined grids (space, then time)
    refined_n = SMOKE_REFINED_N if smoke else REFINED_N
    U_n = _refined_speed(cfg, c, refined_n, res.intervals)
    U_k = _refined_speed(cfg, c, res.n, 2 * res.intervals)
    benchmark.extra_info.update({
        "refined_speed_n": U_n, "refined_n": refined_n,
        "rel_diff_refined_n": abs(U_n - U) / abs(U),
        "refined_speed_k": U_k, "refined_intervals": 2 * res.intervals,
        "rel_diff_refined_k": abs(U_k - U) / abs(U), "rel_tol": REL_TOL})
    _check_optimum(res, info, U, U_n, U_k)
    if smoke:
        return
    # re-verification from a straight fibre
    order = get_formulation("method_a").space_order
    ver = [verify_by_time_stepping(res.a, res.b, n=n) for n in VERIFY_N]
    assert all(Status.of(v["status"]).ok for v in ver), [str(v["status"]) for v in ver]
    vs = [v["mean_speed"] for v in ver]
    extrap = [richardson(vs[i], vs[i + 1], order) for i in range(len(vs) - 1)]
    rel_ver = abs(extrap[-1] - U) / abs(U)
    benchmark.extra_info.update({
        "verify_method": "method_a", "verify_n": list(VERIFY_N), "verified_speeds": vs,
        "verified_speed": extrap[-1], "verified_relative_difference": rel_ver,
        "verified_relative_difference_raw_finest": abs(vs[-1] - U) / abs(U),
        "ts_error_estimate": abs(extrap[-1] - extrap[-2]) / abs(U),
        "verify_wall_s": sum(v["wall_time_s"] for v in ver)})
    assert rel_ver <= REL_TOL, (extrap, U)


def _check_optimum(res, info, U, U_n, U_k):
    """Gates of both modes: constraints, the iteration budget, optimality against the scaled
    linear optimum (norm constraint) and the refinement agreement."""
    if res.norm_constraint:
        A2 = res.amplitude ** 2
        assert abs(res.a @ res.a / A2 - 1) <= CONSTRAINT_TOL
        assert abs(res.b @ res.b / A2 - 1) <= CONSTRAINT_TOL
    if res.work_target is not None:
        assert abs(res.work_per_period / res.work_target - 1) <= CONSTRAINT_TOL
    assert res.iterations <= ITER_BUDGET, info["iterations_per_step"]
    if res.work_target is None:
        # IPOPT starts from the scaled linear optimum, feasible here: at least as fast (with
        # the work constraint the linear optimum's *nonlinear* work differs from W*)
        assert U <= info["nonlinear_speed_of_linear_optimum"]
    assert abs(U_n - U) <= REL_TOL * abs(U), (U_n, U)
    assert abs(U_k - U) <= REL_TOL * abs(U), (U_k, U)
