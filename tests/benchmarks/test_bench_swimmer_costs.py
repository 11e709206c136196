r"""Cost of one run of the full report's ``swimmers`` section per formulation (issue 14 Sec. 3).

The section (:func:`rftbench.report.compute.sim.compute_swimmers`) runs cases 1-9 from a
straight fibre over 50 time units with every registered formulation, each at
:math:`N=` ``cap_n(cls, 100)`` with ``step_options(FORMULATIONS, m, quick=False, SWIM_DT)``
(``rtol = 1e-9`` for the IDAS formulations, ``dt = 5e-4`` for ``method_b``, ``1e-3`` for
``method_b_bdf2``) and 20 output samples per period.  The report's own per-run wall times are
taken under a varying load (2 jobs on 2 cores, plus other work), so which formulation
dominates the section cannot be read from them; this benchmark runs case 6 with exactly those
settings for every formulation *in one process* and records the CPU time of each
(``time.process_time``; each formulation's first, cold call, as in the report) and its share
of the total.

Full: case 6, 50 time units (the report's run).  ``--benchmark-disable`` (CI smoke): N = 16,
2 time units, the same step options.

Gated (never on time): every run succeeds; its work counters stay within
:data:`BUDGET` x the counts measured when this benchmark was written (:data:`MEASURED`:
IDAS steps, residual and Jacobian evaluations; Newton iterations and factorisations of the
fixed-step ones), so a change that makes a formulation do more work fails here; and the
centroid x-displacement :math:`\bar x(T)-\bar x(T/10)` (:func:`centroid_dx`, the section's
quantity) of every formulation agrees with ``spectral_ct``'s (spectral in N: its error is
far below the others') within ``AGREE`` :math:`N^{-p}` relative, :math:`p` the declared space
order, the size of a discretisation error of that order with a constant ``AGREE`` = 20
(measured deviations at N = 100, 50 units: 4.1e-4 ``method_a``, 8.5e-4 ``moreau``, 1.6e-4
``moreau_links``, 1.1e-5 ``penalty``, 2.0e-3 ``method_a_printed`` (order 1); bands 2e-3 and
0.2).

Measured (CPU s, case 6, 50 units, N = 100, one process, shared 2-core machine, load ~1.5-2):
``method_a`` 1.64, ``method_a_printed`` 1.44, ``method_b`` 31.8, ``method_b_bdf2`` 16.6,
``moreau`` 3.08, ``moreau_links`` 2.92, ``penalty`` 1.50, ``spectral_ct`` (N = 64) 3.86; total
62.8, of which the fixed-step tension DAE (``method_b``, ``method_b_bdf2``) 77 %.
Separate processes, load 4: 1.56, 1.47, 28.8 (5 units x 10), 14.9 (5 units x 10), 3.50, 3.05,
1.77, 4.15.  Since the fixed-step runs compose after 3 periods (``step_options`` gives
``compose_after = 3``; idle machine, reference/benchmarks 0004): ``method_b`` 1.64,
``method_b_bdf2`` 0.86, total 16.9; :func:`test_bench_composed_vs_integrated` CPU ratio 0.058
and 0.052 against the runs integrated over all 50 units.
"""
from __future__ import annotations

import time

import numpy as np

from rftbench import simulate
from rftbench.cases import get_case
from rftbench.formulations import FORMULATIONS
from rftbench.report.compute.sim import SWIM_DT, centroid_dx, step_options
from rftbench.report.context import cap_n

CASE = "6"
#: built-in formulations (a plugin's registration is not part of the report's cost here)
METHODS = ("method_a", "method_a_printed", "method_b", "method_b_bdf2", "moreau",
           "moreau_links", "penalty", "spectral_ct")
REFERENCE = "spectral_ct"
#: work-counter budget as a multiple of :data:`MEASURED`
BUDGET = 1.5
#: agreement constant: relative deviation from the reference <= AGREE N^-p
AGREE = 20.0
#: the gated work counters
KEYS = ("steps", "rhs_evals", "jac_evals", "newton_iterations", "lu_factorizations")
#: (mode, method) -> :data:`KEYS` measured when this benchmark was written (CasADi 3.8.2)
MEASURED: dict = {
    ("smoke", "method_a"): (954, 1926, 60, 1926, 60),
    ("smoke", "method_a_printed"): (1223, 2722, 67, 2722, 67),
    ("smoke", "method_b"): (4000, 4096, 4096, 4096, 4096),
    ("smoke", "method_b_bdf2"): (2000, 2070, 2070, 2070, 2070),
    ("smoke", "moreau"): (1958, 3178, 163, 3178, 163),
    ("smoke", "moreau_links"): (1969, 3076, 157, 3076, 157),
    ("smoke", "penalty"): (831, 2082, 72, 2082, 72),
    ("smoke", "spectral_ct"): (2921, 3739, 87, 3739, 87),
    ("full", "method_a"): (18515, 28394, 1020, 28394, 1020),
    ("full", "method_a_printed"): (18666, 28991, 1028, 28991, 1028),
    ("full", "method_b"): (100000, 171680, 100000, 171680, 100000),
    ("full", "method_b_bdf2"): (50000, 85806, 50001, 85806, 50001),
    ("full", "moreau"): (31849, 47011, 2522, 47011, 2522),
    ("full", "moreau_links"): (31428, 46403, 2481, 46403, 2481),
    ("full", "penalty"): (9397, 24346, 690, 24346, 690),
    ("full", "spectral_ct"): (19917, 29158, 957, 29158, 957),
}


def _config(disabled: bool):
    """(N before ``cap_n``, t_end) of the smoke and full modes."""
    return (16, 2.0) if disabled else (100, 50.0)


def _run(m: str, n: int, t_end: float):
    opts = step_options(FORMULATIONS, m, False, SWIM_DT)
    start = time.process_time()
    res = simulate(CASE, m, cap_n(FORMULATIONS[m], n), t_end=t_end, samples_per_period=20,
                   trajectory=True, **opts)
    cpu = time.process_time() - start
    assert res.success, (m, res.message)
    return res, cpu, opts


def test_bench_swimmer_cost_per_formulation(benchmark):
    n, t_end = _config(benchmark.disabled)
    mode = "smoke" if benchmark.disabled else "full"
    out = {}

    def measure():
        out.clear()
        get_case(CASE).forcing                       # the case's set-up, once, outside the runs
        for m in METHODS:
            out[m] = _run(m, n, t_end)

    benchmark.pedantic(measure, rounds=1, iterations=1)
    total = sum(cpu for _, cpu, _ in out.values())
    ref = centroid_dx(out[REFERENCE][0].arrays, t_end / 10)
    table = {}
    for m, (res, cpu, opts) in out.items():
        d = res.to_dict()
        dx = centroid_dx(res.arrays, t_end / 10)
        table[m] = {"n": cap_n(FORMULATIONS[m], n), "options": opts, "cpu_s": cpu,
                    "share": cpu / total, "dx": dx, "rel_dev": abs(dx / ref - 1.0),
                    **{k: d[k] for k in KEYS}}
    benchmark.extra_info.update({"case": CASE, "mode": mode, "t_end": t_end, "table": table,
                                 "total_cpu_s": total,
                                 "dominant": max(table, key=lambda m: table[m]["cpu_s"])})
    for m, row in table.items():
        p = FORMULATIONS[m].space_order
        if np.isfinite(p):
            band = AGREE * float(row["n"]) ** (-p)
            assert row["rel_dev"] <= band, (m, row["dx"], ref, row["rel_dev"], band)
        over = {k: (row[k], w) for k, w in zip(KEYS, MEASURED[(mode, m)])
                if row[k] > BUDGET * w}
        assert not over, (m, over)


def test_bench_composed_vs_integrated(benchmark):
    """The section's fixed-step runs composed after 3 periods (``compose_after``, the report's
    setting) against the same run integrated over all 50 units, in one process: the CPU
    ratio per formulation (extra_info ``ratio``).  Gated on the result, never on time: the
    composition happened and the centroid displacement agrees to 1e-10 relative.  Full: case
    6, N = 100, 50 units; smoke: N = 16, 8 units."""
    n, t_end = (16, 8.0) if benchmark.disabled else _config(False)
    out = {}

    def measure():
        out.clear()
        for m in ("method_b", "method_b_bdf2"):
            opts = step_options(FORMULATIONS, m, False, SWIM_DT)
            full = {k: v for k, v in opts.items() if k != "compose_after"}
            row = {}
            for label, o in (("integrated", full), ("composed", opts)):
                start = time.process_time()
                res = simulate(CASE, m, n, t_end=t_end, samples_per_period=20,
                               trajectory=True, **o)
                row[label] = (res, time.process_time() - start)
            out[m] = row

    benchmark.pedantic(measure, rounds=1, iterations=1)
    for m, row in out.items():
        (full, t_full), (comp, t_comp) = row["integrated"], row["composed"]
        assert full.success and comp.success and comp.composition == "composed", m
        a, b = centroid_dx(full.arrays, t_end / 10), centroid_dx(comp.arrays, t_end / 10)
        assert abs(a - b) <= 1e-10 * abs(a), (m, a, b)
        benchmark.extra_info[m] = {"cpu_integrated_s": t_full, "cpu_composed_s": t_comp,
                                   "ratio": t_comp / t_full, "dx": b, "dx_integrated": a,
                                   "residual": comp.composition_residual}
