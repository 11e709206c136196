"""Work at fixed accuracy, one benchmark per registered formulation (``FORMULATIONS``).

Problem: case 6 (the paper's N = 100 swimmer), straight start, 10 periods (t in [0, 10]),
quantity of interest the observed displacement D = x0(10) - x0(5) (Table ``tab:comparison``).

Accuracy target
---------------
``TARGET = 1e-3`` relative error of D **in time** at fixed N (space error is not part of it:
each formulation is compared with its own semi-discrete limit at the same N), verified in the
same pytest run against a converged reference:

* tolerance-driven methods (``"rtol"`` in ``step_modes``): the same method, same N, at
  ``rtol = 1e-10`` (measured at N = 50: its D differs from rtol = 1e-8 by 1e-9 relative);
* fixed-step methods: Richardson extrapolation ``D(h/2) + (D(h/2) - D(h)) / (2**p - 1)`` with
  the declared ``time_order`` p, from the method named in ``REFERENCE_OF`` (default: itself) at
  the steps ``REF_DT``.  ``method_b`` (backward Euler) uses the ``method_b_bdf2`` extrapolation:
  both are the same spatial discretisation (eq. ``method_b``) and converge to the same
  semi-discrete solution; measured (N = 50): BDF2 differences 1.27e-5, 3.16e-6 for
  dt = 2e-3/1e-3/5e-4 (ratio 4.02, so the extrapolation error is ~1e-8, 1e-5 of the target).

Formulations with both step modes (``method_a``, ``method_a_printed``: ``rtol`` IDAS and ``dt``
BDF2) are benchmarked in each: the fixed-step one under the label ``"<method>:dt"`` (same
reference, the method's own rtol = 1e-10 run: both modes integrate the same semi-discrete DAE),
so ``wall_ratio_vs_method_a`` of ``method_a:dt`` is the speed ratio of the two paths at the same
target -- the measurement behind keeping ``rtol`` as the default.  Measured (N = 50, full): BDF2
dt = 5e-3 -> 2.9e-4 relative, 4.8 s against IDAS rtol = 1e-6 -> 2.9e-5, 0.14 s (same run, loaded
machine); after method_a's integrator cache (warm rounds reuse the IDAS integrator): 1.50 s
against 0.033 s (44x; method_a_printed:dt 1.42 s, 42x); smoke (N = 16): dt = 2e-2 -> 2.7e-3,
dt = 1e-2 -> 9.9e-4.

Step control per method (``FULL_STEP``) was chosen from measurements at N = 50 to reach the
target with margin: method_a rtol 1e-6 (3e-5 relative; rtol 1e-4 is 4e-2 off, so tolerance
proportionality is poor), method_b_bdf2 dt = 2.5e-3 (3e-4), method_b dt = 1.6e-4 (error
~0.43 dt absolute, 8e-4 relative: 62 500 steps -- first order in time is what it costs).  A
formulation registered later falls back to rtol = 1e-6 or dt = 1e-3 and fails loudly if that
misses the target (then calibrate it here; never widen ``TARGET``).

What is gated (machines are noisy: no wall-time assertions)
------------------------------------------------------------
* relative error <= target, against the in-run reference;
* work counters: steps and Newton iterations within budgets (``STEP_BUDGET``), Newton
  iterations per step <= 4 for the Newton-per-step methods.

Recorded in ``benchmark.extra_info``: N, step control, target, error, reference and how it was
obtained, steps, rejected steps, Newton iterations, LU factorisations, the fastest solve's wall
time, and ``wall_ratio_vs_method_a`` = this method's fastest solve / method_a's fastest solve at
the same N and the same target, both measured in this run (the number that counts).

``--benchmark-disable`` (CI): a smoke configuration ``SMOKE`` (N = 16 and 24 standing in for
50 and 100, t in [0, 2], window [1, 2], target 1e-2, coarser steps) runs each method once per
N (``method_b`` at N = 16 only: ``SMOKE_SKIP``) -- the same checks, ~20 s in all.  ``method_b`` is benchmarked at N = 50 only in full mode (62 500 steps, measured 88 s at
N = 50 on the shared machine; its per-step cost is mostly Python overhead, so N = 100 would add
as much again for no information).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from rftbench import diagnostics as dg
from rftbench.cases import get_case
from rftbench.formulations import FORMULATIONS

CASE = "6"


@dataclass(frozen=True)
class Config:
    name: str
    t_end: float
    window: tuple
    target: float
    ns: tuple
    step: dict
    ref_dt: dict
    rounds: int


FULL = Config(
    name="full", t_end=10.0, window=(5.0, 10.0), target=1e-3, ns=(50, 100),
    step={"method_a": {"rtol": 1e-6}, "method_a_printed": {"rtol": 1e-6},
          "method_a:dt": {"dt": 5e-3}, "method_a_printed:dt": {"dt": 5e-3},
          "method_b_bdf2": {"dt": 2.5e-3}, "method_b": {"dt": 1.6e-4}},
    ref_dt={"method_b_bdf2": 2e-3},
    rounds=3)

SMOKE = Config(
    name="smoke", t_end=2.0, window=(1.0, 2.0), target=1e-2, ns=(16, 24),
    # measured (N = 16): method_a rtol 1e-5 -> 1.4e-3, method_a_printed 1e-6 -> 6e-4,
    # method_b_bdf2 dt 1e-2 -> 5.4e-3, method_b dt 1e-3 -> 6.0e-3
    step={"method_a": {"rtol": 1e-5}, "method_a_printed": {"rtol": 1e-6},
          "method_a:dt": {"dt": 2e-2}, "method_a_printed:dt": {"dt": 2e-2},
          "method_b_bdf2": {"dt": 1e-2}, "method_b": {"dt": 1e-3}},
    ref_dt={"method_b_bdf2": 5e-3},
    rounds=1)

#: fixed-step methods whose in-run reference is another method's extrapolation (same space
#: discretisation, same semi-discrete limit)
REFERENCE_OF = {"method_b": "method_b_bdf2"}

#: fixed-step methods skipped at some N in full mode, with the reason
FULL_SKIP = {("method_b", 100): "62 500 backward-Euler steps at N = 100 add ~1.5 min and no "
                                "information (per-step cost is mostly Python overhead); N = 50 "
                                "is run",
             ("method_a:dt", 100): "the fixed-step path is compared at N = 50 (measured at N = "
                                   "100: dt = 5e-3, 2.9e-4 relative, 7.9 s vs IDAS 0.45 s)",
             ("method_a_printed:dt", 100): "as method_a:dt",
             ("spectral_ct", 100): "N = 100 exceeds spectral_ct's max_n (64: the O(N^8) "
                                   "fourth-derivative matrix); its converged-accuracy benchmark "
                                   "is tests/benchmarks/test_bench_spectral_ct.py"}

#: smoke-mode (method, N) skipped, with the reason
SMOKE_SKIP = {("method_b", 24): "backward Euler needs 2000 Python-level Newton steps here (~9-18 "
                                "s per N, half of this file's smoke cost); N = 16 is run"}

#: Newton iterations per step allowed for fixed-step labels (default 4: a fresh Jacobian per
#: step); ``method_a``'s chord Newton reuses one factorisation over many steps (~100 LU in 2000
#: steps) and pays with more, cheaper iterations (measured ~6 per step at newton_tol = 1e-12)
NEWTON_PER_STEP = {"method_a:dt": 8, "method_a_printed:dt": 8}

#: (method, config name) -> maximum steps (adaptive methods; fixed-step ones take t_end/dt)
STEP_BUDGET = {("method_a", "full"): 2500, ("method_a_printed", "full"): 3000,
               ("method_a", "smoke"): 600, ("method_a_printed", "smoke"): 900}

_REF_CACHE: dict = {}
_WALL_CACHE: dict = {}


def _config(benchmark) -> Config:
    return SMOKE if benchmark.disabled else FULL


def _t_eval(cfg: Config) -> np.ndarray:
    # 10 samples per period: commensurate with every fixed step used (step_grid lands on them)
    return np.linspace(0.0, cfg.t_end, int(round(cfg.t_end * 10)) + 1)


def _solve(method: str, n: int, cfg: Config, **opts):
    c = get_case(CASE)
    tr = FORMULATIONS[method](n, c.params, c.forcing).solve(
        c.shape, (0.0, cfg.t_end), t_eval=_t_eval(cfg), **opts)
    assert tr.success, (method, n, opts, tr.message)
    return tr


def _step(label: str, cfg: Config) -> dict:
    if label in cfg.step:
        return cfg.step[label]
    method, _, mode = label.partition(":")
    cls = FORMULATIONS[method]
    return {"rtol": 1e-6} if "rtol" in cls.step_modes and mode != "dt" else {"dt": 1e-3}


def reference(method: str, n: int, cfg: Config) -> tuple[float, str]:
    """Converged D for ``method``'s semi-discretisation at ``n`` (cached for the run)."""
    ref_m = REFERENCE_OF.get(method, method)
    key = (ref_m, n, cfg.name)
    if key not in _REF_CACHE:
        cls = FORMULATIONS[ref_m]
        if "rtol" in cls.step_modes:
            tr = _solve(ref_m, n, cfg, rtol=1e-10)
            _REF_CACHE[key] = (dg.observed_displacement(tr, cfg.window),
                               f"{ref_m} rtol=1e-10")
        else:
            p = cls.time_order
            assert p, f"{ref_m}: fixed-step reference needs a declared time_order"
            h = cfg.ref_dt.get(ref_m, 5e-4)
            d1 = dg.observed_displacement(_solve(ref_m, n, cfg, dt=h), cfg.window)
            d2 = dg.observed_displacement(_solve(ref_m, n, cfg, dt=h / 2), cfg.window)
            _REF_CACHE[key] = (d2 + (d2 - d1) / (2 ** p - 1),
                               f"Richardson ({ref_m}, dt={h:g} and {h / 2:g}, order {p:g}); "
                               f"|D(h/2)-D(h)|={abs(d2 - d1):.2e}")
    return _REF_CACHE[key]


def _timed_runs(method, n, cfg, opts, rounds, benchmark=None, warmup=1):
    walls, out = [], {}

    def run():
        tr = _solve(method, n, cfg, **opts)
        walls.append(tr.wall_time_s)
        out["tr"] = tr
        return tr

    if benchmark is None:
        for _ in range(warmup + rounds):
            run()
        walls = walls[warmup:]
    else:
        benchmark.pedantic(run, rounds=rounds, iterations=1,
                           warmup_rounds=0 if benchmark.disabled else warmup)
        if not benchmark.disabled:
            walls = walls[warmup:]
    return out["tr"], min(walls)


def method_a_wall(n: int, cfg: Config) -> float:
    """Fastest of ``cfg.rounds`` method_a solves at its target step control (same run)."""
    key = (n, cfg.name)
    if key not in _WALL_CACHE:
        _WALL_CACHE[key] = _timed_runs("method_a", n, cfg, _step("method_a", cfg), cfg.rounds)[1]
    return _WALL_CACHE[key]


def _labels():
    """One label per (formulation, step mode): ``name`` for the default mode, plus
    ``name:dt`` for an adaptive-by-default formulation that also has a fixed-step mode."""
    out = []
    for m, cls in FORMULATIONS.items():
        out.append(m)
        if cls.default_mode == "rtol" and "dt" in cls.step_modes:
            out.append(f"{m}:dt")
    return out


def _cases():
    return [pytest.param(m, n, id=f"{m}-N{n}") for m in _labels() for n in FULL.ns]


@pytest.mark.parametrize("label,n_full", _cases())
def test_bench_method_fixed_accuracy(benchmark, label, n_full):
    """Case 6, 10 periods, D = x0(10) - x0(5) to ``TARGET`` relative (time error at fixed N)."""
    cfg = _config(benchmark)
    if benchmark.disabled:
        n = SMOKE.ns[FULL.ns.index(n_full)]       # each full N has its smoke stand-in
        if (label, n) in SMOKE_SKIP:
            pytest.skip(SMOKE_SKIP[(label, n)])
    else:
        n = n_full
        if (label, n) in FULL_SKIP:
            pytest.skip(FULL_SKIP[(label, n)])
    method = label.partition(":")[0]
    cls = FORMULATIONS[method]
    opts = _step(label, cfg)
    d_ref, how = reference(method, n, cfg)
    fixed = "dt" in opts
    # fixed-step Newton methods: one round (the step count is deterministic; no symbolic build
    # to warm up); adaptive CasADi methods: warm-up + cfg.rounds
    rounds = 1 if (fixed and not benchmark.disabled and opts["dt"] < 1e-3) else cfg.rounds
    tr, wall = _timed_runs(method, n, cfg, opts, rounds, benchmark,
                           warmup=0 if fixed else 1)
    d = dg.observed_displacement(tr, cfg.window)
    rel = abs(d / d_ref - 1.0)
    c = tr.counters
    ratio = wall / method_a_wall(n, cfg) if "method_a" in FORMULATIONS else None
    benchmark.extra_info.update({
        "method": method, "label": label, "case": CASE, "config": cfg.name, "n": n, "t_end": cfg.t_end,
        "window": list(cfg.window), "step_control": opts, "target_rel_error": cfg.target,
        "rel_error": rel, "displacement": d, "reference": d_ref, "reference_how": how,
        "steps": c.steps, "rejected_steps": c.rejected_steps,
        "newton_iterations": c.newton_iterations, "lu_factorizations": c.lu_factorizations,
        "newton_per_step": c.newton_iterations / max(c.steps, 1),
        "wall_time_s": wall, "wall_ratio_vs_method_a": ratio,
        "time_order": cls.time_order, "space_order": cls.space_order})
    assert rel <= cfg.target, (method, n, opts, rel)
    budget = STEP_BUDGET.get((label, cfg.name))
    if budget is not None:
        assert c.steps <= budget, (c.steps, budget)
    if fixed:
        assert c.steps == int(round(cfg.t_end / opts["dt"])), c.steps
        assert c.newton_iterations <= NEWTON_PER_STEP.get(label, 4) * c.steps, \
            c.newton_iterations
