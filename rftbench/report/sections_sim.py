"""Report sections built on the time-steppers: swimmer snapshots, Table tab:comparison,
the integrand figure, the Appendix comparison of Methods (a) and (b).

All simulations go through the sweep store (``ctx.compute("simulate", params)``), so a rerun
recomputes only what changed.
"""
from __future__ import annotations

import math

import numpy as np

from .build import section
from .io import pyplot, save_figure

PRINTED_TABLE = {"6": (-0.06033, -0.06013), "7": (0.02643, 0.02652),
                 "8": (-0.1201, -0.1204), "9": (-0.1226, -0.1220)}


def _methods():
    from ..formulations import FORMULATIONS

    return FORMULATIONS


def _sim(ctx, case, method, n, t_end, **kw):
    params = {"case": case, "method": method, "n": n, "t_end": t_end}
    params.update({k: v for k, v in kw.items() if v is not None})
    return ctx.compute("simulate", params)


def _step_opts(method_cls, quick):
    """Step control per method: tolerance-driven where available, else a fixed dt."""
    if "rtol" in method_cls.step_modes:
        return {"rtol": 1e-7 if quick else 1e-9}
    return {"dt": 2e-4 if quick else 5e-5}


@section(40, "swimmers")
def swimmers(ctx) -> str:
    from ..cases import CASES

    meths = _methods()
    default = "method_a" if "method_a" in meths else (next(iter(meths), None))
    if default is None:
        return "## Swimmer numerics\n\n**Not available yet:** no time-stepping formulation is registered."
    n = 50 if ctx.quick else 100
    cls = meths[default]
    opts = _step_opts(cls, ctx.quick)
    runs, lines = {}, []
    for name in [str(i) for i in range(1, 10)]:
        try:
            res, arr = _sim(ctx, name, default, n, 50.0, samples_per_period=20, **opts)
        except ImportError as exc:
            lines.append(f"| {name} | not available ({exc}) | | | |")
            continue
        runs[name] = (res, arr)
        d = _centroid_dx(arr) if arr is not None and res.get("status") == 0 else None
        lines.append(f"| {name} | {CASES[name].group} | {res.get('status')} | {_f(d)} | "
                     f"{_f(res.get('wall_time_s'))} |")
    plt = pyplot()
    groups = [("nonswimmers", ["1", "2"], "fig:nonswimmers"), ("badswimmers", ["3", "4", "5"], "fig:badswimmers"),
              ("goodswimmers", ["6", "7", "8", "9"], "fig:goodswimmers")]
    figs = []
    for fname, names, label in groups:
        names = [c for c in names if c in runs and runs[c][1] is not None]
        if not names:
            continue
        fig, axes = plt.subplots(1, len(names) + 1, figsize=(3.2 * (len(names) + 1), 3.0))
        s = np.linspace(0, 1, 201)
        for c in names:
            h = CASES[c].forcing.harmonics[0]
            axes[0].plot(s, h.A(s), label=f"F1 ({c})")
            axes[0].plot(s, -h.B(s), "--", label=f"F2 ({c})")
        axes[0].set_title("F1 (solid), F2 (dashed)"); axes[0].legend(fontsize=6); axes[0].set_xlabel("s")
        for ax, c in zip(axes[1:], names):
            X, t = runs[c][1]["X"], runs[c][1]["t"]
            idx = np.arange(0, t.size, max(1, t.size // 60))
            cmap = plt.get_cmap("viridis")
            for i in idx:
                ax.plot(X[i, :, 0], X[i, :, 1], color=cmap(t[i] / t[-1]), lw=0.6)
            ax.set_aspect("equal", adjustable="datalim"); ax.set_title(f"case {c}, t in [0, 50]")
            ax.set_xlabel("x")
        sm = plt.cm.ScalarMappable(cmap="viridis", norm=plt.Normalize(0, 50))
        fig.colorbar(sm, ax=axes[1:].tolist(), label="t", shrink=0.8)
        save_figure(fig, ctx.figure_path(f"{fname}.png"))
        figs.append(f"![{label}](figures/{fname}.png)")
    # qualitative claims (x-displacement over 50 time units)
    disp = {c: _centroid_dx(r[1]) for c, r in runs.items()
            if r[1] is not None and r[0].get("status") == 0}
    meth = f"{default}, N={n}, {opts}, 50 time units"
    if {"1", "2", "6"} <= disp.keys():
        worst = max(abs(disp["1"]), abs(disp["2"]))
        rel = worst / abs(disp["6"])
        ctx.claim("nonswimmers", f"|dx| <= {worst:.1e} ({rel:.1e} of case 6)", meth,
                  "reproduced" if rel < 1e-3 else "differs", "threshold: 1e-3 of case 6")
    if {"3", "4", "5", "6"} <= disp.keys():
        small = all(0 < disp[c] < 0.1 * abs(disp["6"]) for c in ("3", "4", "5"))
        ctx.claim("badswimmers", ", ".join(f"{c}: {disp[c]:.3g}" for c in ("3", "4", "5")), meth,
                  "reproduced" if small else "differs", "rightward and < 10% of case 6" if small else "")
    if {"6", "7", "8", "9"} <= disp.keys():
        far = max(abs(disp[c]) for c in ("6", "7")) < min(abs(disp[c]) for c in ("8", "9"))
        ctx.claim("goodswimmers", ", ".join(f"{c}: {disp[c]:.3g}" for c in ("6", "7", "8", "9")), meth,
                  "reproduced" if far else "differs")
    ctx.save_json("swimmers.json", {c: r[0] for c, r in runs.items()})
    return "\n".join([
        "## Swimmer numerics over 50 time units (`subsec:swim_num`)",
        "",
        f"Method `{default}` (N = {n}, {opts}), straight initial fibre on the x-axis, gamma = 1, "
        "omega = 2 pi. Snapshots coloured by time.",
        "",
        "| case | group | status | centroid x(50) - x(5) | wall (s) |", "|---|---|---|---|---|",
        *lines, "", *figs,
    ])


@section(50, "table")
def comparison_table(ctx) -> str:
    meths = _methods()
    if not meths:
        return "## Table `tab:comparison`\n\n**Not available yet:** no formulation registered."
    Ns = [25, 50, 100] if ctx.quick else [50, 100, 200, 400]
    chosen = [m for m in ("method_a", "method_a_printed", "method_b_bdf2", "method_b") if m in meths]
    if ctx.quick:
        chosen = chosen[:2]
    rows = ["| case | method | N | predicted int_5^10 U dt | observed x0(10)-x0(5) | status |",
            "|---|---|---|---|---|---|"]
    results = {}
    for case in ("6", "7", "8", "9"):
        for m in chosen:
            for n in Ns:
                try:
                    res, _ = _sim(ctx, case, m, n, 10.0, window=[5.0, 10.0], **_step_opts(meths[m], ctx.quick))
                except ImportError as exc:
                    rows.append(f"| {case} | {m} | {n} | not available ({exc}) | | |")
                    continue
                results[(case, m, n)] = res
                p, o = res.get("predicted_displacement_window"), res.get("displacement_window")
                rows.append(f"| {case} | {m} | {n} | {_f(p)} | {_f(o)} | {res.get('status')} |")
        pp, po = PRINTED_TABLE[case]
        rows.append(f"| {case} | **paper (N=100)** | 100 | {pp} | {po} | printed |")
    # verdicts from the finest N of the default method, with the N-convergence as evidence
    ref = chosen[0]
    for case in ("6", "7", "8", "9"):
        r = results.get((case, ref, Ns[-1]))
        r2 = results.get((case, ref, Ns[-2]))
        if not r or r.get("status") != 0 or r.get("displacement_window") is None:
            continue
        for kind, key in (("predicted", "predicted_displacement_window"), ("observed", "displacement_window")):
            change = abs(r[key] - r2[key]) if r2 and r2.get(key) is not None else float("nan")
            ctx.claim_number(f"table_case{case}_{kind}", float(r[key]),
                             f"{ref}, N={Ns[-1]}", f"change from N={Ns[-2]}: {change:.1e}")
    ctx.save_json("table_comparison.json", list(results.values()))
    return "\n".join([
        "## Table `tab:comparison`: predicted vs observed displacement over t in [5, 10]",
        "",
        "predicted = int_5^10 U dt with U = -gamma int (kappa0)_s (kappa - kappa0) ds from the "
        "simulated curvature (eq. `swim_speed1`; trapezoid over whole periods); observed = "
        f"x0(10) - x0(5). Step control: {', '.join(f'{m}: {_step_opts(meths[m], ctx.quick)}' for m in chosen)}.",
        "",
        *rows,
    ])


def _centroid_dx(arr, t1=5.0):
    """x-displacement of the centroid int X ds (trapezoid over the nodes) from ``t1`` to the
    last sample: both in the periodic regime (transients decay like exp(-lambda_1 t)) and, for
    integer times, at the same forcing phase, so the shape change does not enter."""
    X, t = arr["X"], arr["t"]
    cen = 0.5 * (X[:, 1:, 0] + X[:, :-1, 0]).mean(axis=1)
    i = int(np.argmin(np.abs(t - t1)))
    return float(cen[-1] - cen[i])


def _f(x):
    return "—" if x is None else f"{x:.5g}"
