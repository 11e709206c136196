r"""Issue 14 end to end: the nonlinear optimum by the method before the issue against today's
default, in one run, verification included.

``before``: every former option at once, as far as they remain callable —
:func:`rftbench.optimize.solve_nonlinear_optimum` with ``solver='ipopt'`` (IPOPT on the full
NLP), ``gauge='norm'`` (the weakly pinned time shift, no phase-gauge stage),
``hessian_ad='sx'``, ``start_mu=None`` (IPOPT's default barrier start), ``cache=False`` (a
fresh symbolic build) and the continuation 0.25, 0.5, 1, ... (no adaptive direct step); then
the time-stepper verification of :func:`rftbench.api.optimal_forcing` at every converged
step (``method_a`` at N = 128, 64, IDA rtol ``VERIFY_TIME_RTOL``, Richardson).  The issue
measured the method of that time at 153 s end to end from the CLI (N = K = 32, k_max = 12,
A = 1) and 6.8 s at N = K = 16; ``before`` is its nearest stand-in in today's code (it keeps
the later exact-Jacobian assembly and scaling, so it is faster than the issue's method).

``now``: :func:`rftbench.api.optimal_forcing` with its defaults (reduced Newton-KKT, adaptive
continuation, verification); ``cli``: ``rftbench optimize ... --json`` in a new process (the
imports included), as the issue's targets are stated.

Gates (statuses and values, never time): ``now`` and ``cli`` status ``success`` with every step
``Newton_KKT_Converged`` (no "acceptable"), ``cli``'s speed equal to ``now``'s to round-off,
``before``'s final speed within ``BEFORE_REL`` of ``now``'s.  ``extra_info``: CPU
(``time.process_time``; the child's for ``cli``) and wall seconds, per-step statuses and
iterations, ``cpu_ratio_vs_before`` and ``wall_ratio_vs_before``.

``--benchmark-disable`` (CI smoke): N = 12, K = 8, k_max = 4, A = 0.5 only.
"""
from __future__ import annotations

import json
import math
import os
import resource
import subprocess
import sys

import numpy as np
import pytest

from rftbench import diagnostics as dg
from rftbench.api import VERIFY_TIME_RTOL, VERIFY_WINDOW_PERIODS, optimal_forcing
from rftbench.optimize import clear_nlp_cache, solve_nonlinear_optimum, verify_by_time_stepping

from _bench_util import against_baseline, timed_once

SMOKE = {"N12-K8-kmax4-A0.5": dict(n=12, intervals=8, k_max=4, amplitude=0.5)}
GRIDS = dict(SMOKE, **{"N16-K16-kmax6-A1": dict(n=16, intervals=16, k_max=6, amplitude=1.0),
                       "N32-K32-kmax12-A1": dict(n=32, intervals=32, k_max=12, amplitude=1.0)})
VARIANTS = ("before", "now", "cli")           # before first: the others compare with it
#: the former options (module docstring)
BEFORE = dict(solver="ipopt", gauge="norm", hessian_ad="sx", start_mu=None, cache=False)
#: before's final speed against now's, relative: its steps stop at IPOPT's tol 1e-7 on the
#: weakly pinned gauge, "acceptable" ones looser (test_bench_optimize_speed: 3.4e-7 at A = 1,
#: N = K = 32)
BEFORE_REL = 1e-5
_RUNS: dict = {}


def _before(n, intervals, k_max, amplitude, verify_n=128):
    """The former method and the API's verification of every converged step."""
    steps = [a for a in (0.25, 0.5, 1.0, 2.0, 4.0) if a < amplitude] + [amplitude]
    res = solve_nonlinear_optimum(n=n, intervals=intervals, k_max=k_max, amplitude=amplitude,
                                  amplitudes=steps, **BEFORE)
    window = tuple(k * 1.0 for k in VERIFY_WINDOW_PERIODS)          # omega = 2 pi: T = 1
    for s in res.steps:
        if s["status"] in ("success", "acceptable"):
            v = [verify_by_time_stepping(s["a"], s["b"], n=m, rtol=VERIFY_TIME_RTOL,
                                         window=window)["mean_speed"] for m in (verify_n, verify_n // 2)]
            s["verified_extrapolated"] = dg.richardson(v[1], v[0], 2.0)
    return {"status": str(res.status), "mean_speed": res.mean_speed, "iterations": res.iterations,
            "return_status_per_step": [s["return_status"] for s in res.steps],
            "iterations_per_step": [s["iterations"] for s in res.steps],
            "verified": [s.get("verified_extrapolated") for s in res.steps]}


def _now(n, intervals, k_max, amplitude):
    r = optimal_forcing(n, intervals, k_max, amplitude=amplitude)
    st = r.values["steps"]
    return {"status": str(r.status), "mean_speed": r.values["mean_speed"],
            "iterations": r.values["iterations"],
            "return_status_per_step": [s["solver_status"] for s in st],
            "iterations_per_step": [s["iterations"] for s in st],
            "verified": [s.get("verified_mean_speed_extrapolated") for s in st]}


def _cli(n, intervals, k_max, amplitude):
    """``rftbench optimize ... --json`` in a child process; CPU is the child's user + system."""
    ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    p = subprocess.run([sys.executable, "-m", "rftbench", "optimize", "--n", str(n), "--intervals",
                        str(intervals), "--k-max", str(k_max), "--amplitude", str(amplitude), "--json"],
                       capture_output=True, text=True, env=dict(os.environ, PYTHONWARNINGS="ignore"))
    ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    assert p.returncode == 0, p.stderr[-2000:]
    d = json.loads(p.stdout)
    st = d["steps"]
    return {"status": d["status"], "mean_speed": d["mean_speed"], "iterations": d["iterations"],
            "return_status_per_step": [s["solver_status"] for s in st],
            "iterations_per_step": [s["iterations"] for s in st],
            "verified": [s.get("verified_mean_speed_extrapolated") for s in st],
            "child_cpu_s": (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime)}


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("name", list(GRIDS))
def test_bench_optimum_issue14_end_to_end(benchmark, name, variant):
    if benchmark.disabled and name not in SMOKE:
        pytest.skip("heavy: runs only with benchmarking enabled")
    cfg = GRIDS[name]
    clear_nlp_cache()
    out = timed_once(benchmark, lambda: {"before": _before, "now": _now, "cli": _cli}[variant](**cfg))
    rec = dict(out["res"], config=name, variant=variant, wall_s=out["wall"],
               cpu_s=out["res"].pop("child_cpu_s", out["cpu"]))
    base = against_baseline(benchmark, _RUNS, rec, variant, "before", "Newton_KKT_Converged",
                            gate_baseline=False)
    if base is None:
        return
    if variant == "cli" and (name, "now") in _RUNS:
        assert rec["mean_speed"] == pytest.approx(_RUNS[name, "now"]["mean_speed"], rel=1e-12, abs=0)
    benchmark.extra_info.update({"before_status": base["status"],
                                 "before_return_status_per_step": base["return_status_per_step"]})
    assert math.isfinite(base["mean_speed"]) and np.isfinite(rec["mean_speed"])
    assert rec["mean_speed"] == pytest.approx(base["mean_speed"], rel=BEFORE_REL), (rec, base)
