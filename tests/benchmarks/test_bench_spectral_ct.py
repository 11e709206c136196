r"""The spectral curvature–tension stepper (``spectral_ct``) against ``method_a`` at equal
accuracy of the *converged* displacement, and its per-step cost in N.

Problem: case 6 from a straight fibre, 10 periods, :math:`D=x_0(10)-x_0(5)` (Table
``tab:comparison``).  Target: :math:`|D/D_\infty-1|\le10^{-6}`, where :math:`D_\infty` is
computed in the same run by collocation of the periodic orbit (``periodic_orbit``, N x K =
32 x 32: 5 sign(U) :math:`|\langle\mathbf V\rangle|T`; its change from 24 x 24 is 1e-9 relative;
the time-stepper's x-displacement differs from the frame-free magnitude by ~1e-9 relative,
the swimming direction being the x-axis to that level).  Both methods must reach the target
against the *continuum* value, so space and time errors both count:

* ``spectral_ct``: N = 18, rtol = 3e-9, with the option ``nonlin_conv_coeff = 0.01``
  (:data:`SPECTRAL_OPTIONS`; not the formulation's default, see its module notes).  Measured:
  space error alone (rtol 1e-11 and 1e-12) 8.9e-7 at N = 16, 4.3e-7 at N = 17, 2.0e-7 at
  N = 18, 2.8e-8 at N = 20; total at N = 18 over rtol = 3e-9 x 1, 1.07, 1.15, 1.23, 1.32:
  <= 1.8e-7 with theta0_atol_factor = 0.1 (the default) and the option, 4.6e-7 without the
  option, 7.8e-7 with neither; at rtol = 1e-8 up to 1.4e-6, so 1e-8 has no margin;
* ``method_a`` (second order in N): the Richardson extrapolation of two runs at rtol = 1e-9
  (a single run needs N ~ 2000: N = 400 is 2.6e-5 off; at rtol = 1e-8, 50/100 is 2.9e-6 off),
  its cost the sum of both.  Measured pairs (error, CPU s, load ~5): 20/40 1.6e-6 (0.38),
  25/50 7.2e-7 (0.45), 32/64 3.4e-7 (0.54), 40/80 2.3e-7 (0.61), 50/100 5.1e-7 (0.64); at
  rtol 3e-9 the errors scatter (1.1e-6 at 32/64, 1.5e-6 at 50/100).  Used: 32/64, the
  cheapest with a margin of 3 below the target (50/100 before).

Both sample only the times the observable needs (``t_eval`` = 0 and the window ends): a dense
output grid costs no IDAS steps but Python post-processing per sample.

Gated: the accuracy of both against the in-run reference, and ``spectral_ct``'s work counters
(IDAS steps, residual and Jacobian evaluations) against budgets -- the cost measures that do
not depend on the machine's load.  Recorded in ``extra_info``: errors, counters, wall and CPU
(``time.process_time``) times (fastest warm solve of ``rounds``), and the in-run ratios
``wall_ratio_method_a_over_spectral`` and ``cpu_ratio_method_a_over_spectral`` (target >= 4)
-- never asserted (noisy machines).

Per-step cost in N: ``spectral_ct`` over t in [0, 0.5] at N = 12, 16, 24, 32, 48, wall per
IDAS step, least-squares slope of log(cost) against log(N), recorded (dense 2N x 2N Newton
matrices: O(N^2) residuals and O(N^3) factorisations, against overheads at small N).

``--benchmark-disable`` (CI smoke): t in [0, 2], window [1, 2], reference from 16 x 16
collocation (1 period of D_inf), target 1e-5, spectral N = 16 at rtol 1e-8 and method_a
Richardson N = 50/100 at rtol = 1e-8, one round; cost slope on N = 12, 16, 24.
"""
from __future__ import annotations

import time
from collections import namedtuple

import numpy as np

from rftbench import diagnostics as dg
from rftbench.api import periodic_orbit
from rftbench.cases import get_case
from rftbench.formulations.method_a import MethodA
from rftbench.formulations.spectral_ct import SpectralCT

CASE = "6"


#: run configurations: (name, t_end, window, target, orbit N = K, spectral (N, rtol),
#: method_a (N coarse, N fine, rtol), rounds, spectral budgets (steps, residual evaluations,
#: Jacobian evaluations), cost-study Ns).  Budgets ~1.5x the counts measured with
#: ``SpectralCT``'s theta0_atol_factor 0.1 and :data:`SPECTRAL_OPTIONS` (full: 2963 steps,
#: 6231 residuals, 136 Jacobians, 3034, 6346, 149 on average over rtol 3e-9 x 1..1.32;
#: smoke: 1101, 1879, 69)
Config = namedtuple("Config", "name t_end window target orbit spectral method_a rounds "
                              "budget cost_ns")
FULL = Config("full", 10.0, (5.0, 10.0), 1e-6, 32, (18, 3e-9), (32, 64, 1e-9), 3,
              (4500, 9500, 225), (12, 16, 24, 32, 48))
SMOKE = Config("smoke", 2.0, (1.0, 2.0), 1e-5, 16, (16, 1e-8), (50, 100, 1e-8), 1,
              (1650, 2800, 105), (12, 16, 24))


def _reference(cfg: Config) -> float:
    r""":math:`D_\infty` over the window from the collocated orbit (frame-free magnitude,
    signed like the mean speed along e_t(0, 0))."""
    o = periodic_orbit(CASE, n=cfg.orbit, intervals=cfg.orbit)
    assert o.status == "success", o.message
    periods = (cfg.window[1] - cfg.window[0]) / get_case(CASE).forcing.period
    return float(np.sign(o.mean_speed) * o.speed_magnitude * get_case(CASE).forcing.period
                 * periods)


#: instance options of the spectral stepper in this benchmark (attributes of ``SpectralCT``)
SPECTRAL_OPTIONS = {"nonlin_conv_coeff": 0.01}


def _run(cls, n, rtol, cfg, options=None):
    """One solve sampled at 0 and the window ends, with instance ``options`` (attribute:
    value); returns (trajectory, CPU seconds)."""
    c = get_case(CASE)
    te = np.unique([0.0, *cfg.window, cfg.t_end])
    F = cls(n, c.params, c.forcing)
    for name, value in (options or {}).items():
        setattr(F, name, value)
    cpu = time.process_time()
    tr = F.solve(c.shape, (0.0, cfg.t_end), t_eval=te, rtol=rtol)
    cpu = time.process_time() - cpu
    assert tr.success, (cls.name, n, rtol, tr.message)
    return tr, cpu


def _fastest(fn, rounds):
    """Warm-up once (CasADi build and integrator creation are cached), then the fastest of
    ``rounds`` calls of ``fn() -> (result, wall, cpu)``; returns (last result, fastest wall,
    fastest CPU), each minimum taken separately."""
    fn()
    wall, cpu, out = np.inf, np.inf, None
    for _ in range(rounds):
        out, w, p = fn()
        wall, cpu = min(wall, w), min(cpu, p)
    return out, wall, cpu


def test_bench_spectral_ct_vs_method_a_converged(benchmark):
    cfg = SMOKE if benchmark.disabled else FULL
    d_ref = _reference(cfg)
    n, rtol = cfg.spectral

    def spectral():
        tr, cpu = _run(SpectralCT, n, rtol, cfg, SPECTRAL_OPTIONS)
        return tr, tr.wall_time_s, cpu

    res = {}

    def bench():
        res["tr"], res["wall"], res["cpu"] = _fastest(spectral, cfg.rounds)
        return res["tr"]

    benchmark.pedantic(bench, rounds=1, iterations=1)
    tr = res["tr"]
    d = dg.observed_displacement(tr, cfg.window)
    rel = abs(d / d_ref - 1.0)

    na, nb, rtol_a = cfg.method_a

    def method_a():
        (a, pa), (b, pb) = _run(MethodA, na, rtol_a, cfg), _run(MethodA, nb, rtol_a, cfg)
        da, db = (dg.observed_displacement(x, cfg.window) for x in (a, b))
        return (dg.richardson(da, db, MethodA.space_order), a.wall_time_s + b.wall_time_s,
                pa + pb)

    d_a, wall_a, cpu_a = _fastest(method_a, cfg.rounds)
    rel_a = abs(d_a / d_ref - 1.0)
    c = tr.counters
    benchmark.extra_info.update({
        "case": CASE, "config": cfg.name, "window": list(cfg.window), "target": cfg.target,
        "reference": d_ref, "reference_how": f"periodic_orbit {cfg.orbit} x {cfg.orbit}",
        "spectral_n": n, "spectral_rtol": rtol, "spectral_options": SPECTRAL_OPTIONS,
        "spectral_D": d, "spectral_rel_error": rel,
        "spectral_wall_s": res["wall"], "spectral_cpu_s": res["cpu"], "steps": c.steps,
        "rejected_steps": c.rejected_steps, "rhs_evals": c.rhs_evals, "jac_evals": c.jac_evals,
        "newton_iterations": c.newton_iterations, "lu_factorizations": c.lu_factorizations,
        "budget_steps_rhs_jac": list(cfg.budget),
        "method_a": f"Richardson N = {na}, {nb}, rtol = {rtol_a:g}", "method_a_D": d_a,
        "method_a_rel_error": rel_a, "method_a_wall_s": wall_a, "method_a_cpu_s": cpu_a,
        "wall_ratio_method_a_over_spectral": wall_a / res["wall"],
        "cpu_ratio_method_a_over_spectral": cpu_a / res["cpu"]})
    assert rel <= cfg.target, (d, d_ref, rel)
    assert rel_a <= cfg.target, (d_a, d_ref, rel_a)
    work = (c.steps, c.rhs_evals, c.jac_evals)
    assert all(w <= b for w, b in zip(work, cfg.budget)), (work, cfg.budget)


def test_bench_spectral_ct_cost_per_step(benchmark):
    """Wall per IDAS step vs N (case 6, t in [0, 0.5], rtol = 1e-8): slope recorded; gated
    only on the step counts staying N-independent within 2x (no stiffness failure as N
    grows)."""
    cfg = SMOKE if benchmark.disabled else FULL
    c = get_case(CASE)
    te = [0.0, 0.5]
    costs, steps = [], []

    def measure():
        costs.clear()
        steps.clear()
        for n in cfg.cost_ns:
            F = SpectralCT(n, c.params, c.forcing)
            F.solve(c.shape, (0.0, 0.5), t_eval=te, rtol=1e-8)          # warm-up (build)
            tr = F.solve(c.shape, (0.0, 0.5), t_eval=te, rtol=1e-8)
            assert tr.success, tr.message
            costs.append(tr.wall_time_s / tr.counters.steps)
            steps.append(tr.counters.steps)

    benchmark.pedantic(measure, rounds=1, iterations=1)
    slope = float(np.polyfit(np.log(cfg.cost_ns), np.log(costs), 1)[0])
    benchmark.extra_info.update({"ns": list(cfg.cost_ns), "wall_per_step_s": costs,
                                 "steps": steps, "slope_log_cost_log_n": slope})
    assert max(steps) <= 2 * min(steps), steps
