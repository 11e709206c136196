"""Figures and Markdown of the time-stepping sections: swimmer snapshots, the integrand
figure, Table ``tab:comparison``, the Appendix comparison of Methods (a) and (b)."""
from __future__ import annotations

import numpy as np

from ..compute.sim import COMPOSE_AFTER, COMPOSE_CHECK_CASE, options_text
from ..context import fmt
from ..io import pyplot, save_figure

GROUPS = (("nonswimmers", ["1", "2"], "fig:nonswimmers"), ("badswimmers", ["3", "4", "5"], "fig:badswimmers"),
          ("goodswimmers", ["6", "7", "8", "9"], "fig:goodswimmers"))


def _composed_note(options) -> str:
    """What ``compose_after`` in a step control means (swimmers and Table sections), if any
    formulation's ``options`` have it."""
    if not any("compose_after" in o for o in options.values()):
        return ""
    return (f" `compose_after = {COMPOSE_AFTER}`: the fixed-step run integrates {COMPOSE_AFTER} "
            "periods from the straight start and composes the rest from the last period's "
            "rigid motion (`rftbench.composition`; exact to round-off for a step dividing the "
            "period, and verified against runs integrated in full in the Table section); its "
            f"wall time is that of the {COMPOSE_AFTER} periods.")


def render_swimmers(ctx, d) -> str:
    if d.get("unavailable"):
        return "## Swimmer numerics\n\n**Not available yet:** no time-stepping formulation is registered."
    chosen, default, shapes = d["chosen"], d["default"], d["shapes"]
    lines = []
    for name, row in d["table"].items():
        cells = [fmt(row[m]["dx"], 5) if row[m]["dx"] is not None else f"status {row[m]['status']}"
                 for m in chosen]
        lines.append(f"| {name} | {row['group']} | " + " | ".join(cells) + " | "
                     + ", ".join(fmt(row[m]["wall"], 3) for m in chosen) + " |")
    plt = pyplot()
    figs = []
    s = d["s"]
    for fname, names, label in GROUPS:
        names = [c for c in names if c in shapes]
        if not names:
            continue
        fig, axes = plt.subplots(1, len(names) + 1, figsize=(3.2 * (len(names) + 1), 3.0))
        for c in names:
            axes[0].plot(s, shapes[c]["F1"], label=f"F1 ({c})")
            axes[0].plot(s, shapes[c]["F2"], "--", label=f"F2 ({c})")
        axes[0].set_title("F1 (solid), F2 (dashed)"); axes[0].legend(fontsize=6); axes[0].set_xlabel("s")
        cmap = plt.get_cmap("viridis")
        for ax, c in zip(axes[1:], names):
            for X, ph in zip(shapes[c]["X"], shapes[c]["phase"]):
                ax.plot(X[:, 0], X[:, 1], color=cmap(ph), lw=0.6)
            ax.set_aspect("equal", adjustable="datalim"); ax.set_title(f"case {c}, t in [0, 50]")
            ax.set_xlabel("x")
        sm = plt.cm.ScalarMappable(cmap="viridis", norm=plt.Normalize(0, 50))
        fig.colorbar(sm, ax=axes[1:].tolist(), label="t", shrink=0.8)
        save_figure(fig, ctx.figure_path(f"{fname}.png"))
        figs.append(f"![{label}](figures/{fname}.png)")
    heads = " | ".join(f"`{m}` x(50) - x(5)" for m in chosen)
    steps = "; ".join(f"`{m}`: {options_text(d['options'][m])}" for m in chosen)
    return "\n".join([
        "## Swimmer numerics over 50 time units (`subsec:swim_num`)",
        "",
        f"N = {d['n']}, straight initial fibre on the x-axis, gamma = 1, omega = 2 pi; step control "
        f"{steps}. Centroid x-displacement over [5, 50] per formulation (the spread between "
        "formulations is their space error at this N: first order for all but `method_a`, see "
        "the Table section for the convergence in N). Snapshots (coloured by time) from "
        f"`{default}`." + _composed_note(d["options"]),
        "",
        f"| case | group | {heads} | wall (s) per formulation |",
        "|---|---|" + "---|" * len(chosen) + "---|",
        *lines, "", *figs,
    ])


def render_intterm(ctx, d) -> str:
    if d.get("unavailable"):
        return "## Integrand of the swimming expression (`fig:intterm`)\n\n**Not available yet:** needs `method_a`."
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.0), constrained_layout=True)
    cmap = plt.get_cmap("viridis")
    for ax, (c, p) in zip(axes, d["panels"].items()):
        if "failed" in p:
            ax.set_title(f"case {c}: run failed ({p['failed']})")
            continue
        for g, ph in zip(p["g"], p["phase"]):
            ax.plot(p["s"], g, color=cmap(ph), lw=0.8)
        ax.set_title(f"case {c}: <int ds> = {p['mean']:.3g}", fontsize=8)
        ax.set_xlabel("s")
    save_figure(fig, ctx.figure_path("intterm.png"))
    return "\n".join([
        "## Integrand of the swimming expression over one period (`fig:intterm`)",
        "",
        f"g(s, t) = (kappa0)_s (kappa - kappa0) from `method_a` (N = {d['n']}) over the last period "
        "of the 50-unit runs, coloured by time; the title gives its space-time mean (-gamma times "
        "it is the mean speed, eq. `swim_speed1`).",
        "",
        "![integrand](figures/intterm.png)",
    ])


def _limit_cell(r, kind) -> str:
    """A Richardson limit in bold with the observed order that licenses it, or the finest value
    (not bold) and why there is no limit (:func:`rftbench.report.compute.sim.table_limit`)."""
    if r[kind] is not None:
        return f"**{fmt(r[kind], 5)}** (observed order {fmt(r['observed_order_' + kind], 2)})"
    return f"{fmt(r['fine_' + kind], 5)} at N = {r['n'][-1]}; no limit: {r['reason_' + kind]}"


def _table_row(r) -> str:
    c = r["case"]
    if r["kind"] == "run":
        return (f"| {c} | {r['method']} | {r['n']} | {fmt(r['predicted'], 5)} | {fmt(r['observed'], 5)} | "
                f"{r['status']} |")
    if r["kind"] == "extrapolated":
        if r.get("spectral"):
            return (f"| {c} | {r['method']}, finest N (spectral: no extrapolation) | N -> inf | "
                    f"**{fmt(r['predicted'], 5)}** | **{fmt(r['observed'], 5)}** | limit |")
        cells = " | ".join(_limit_cell(r, k) for k in ("predicted", "observed"))
        return (f"| {c} | {r['method']}, Richardson p = {r['declared_order']:g} | N -> inf | {cells} | "
                f"{'extrapolated' if r['predicted'] is not None and r['observed'] is not None else 'see cells'} |")
    return f"| {c} | **paper (N=100)** | 100 | {r['predicted']} | {r['observed']} | printed |"


def _composition_lines(rows) -> list:
    if not rows:
        return []
    return ["", f"Composition verified (case {COMPOSE_CHECK_CASE}, the coarsest N, 10 units "
            "integrated in full): " +
            "; ".join(f"`{r['method']}` N = {r['n']}: window displacements within "
                      f"{r['relative_difference']:.1e} relative (shape residual "
                      f"{r['residual']:.1e}), wall {r['wall_composed']:.3g} s against "
                      f"{r['wall_full']:.3g} s" for r in rows) + "."]


def render_table(ctx, d) -> str:
    if d.get("unavailable"):
        return "## Table `tab:comparison`\n\n**Not available yet:** no formulation registered."
    rows = ["| case | method | N | predicted int_5^10 U dt | observed x0(10)-x0(5) | status |",
            "|---|---|---|---|---|---|", *map(_table_row, d["rows"])]
    steps = "; ".join(f"{m}: " + options_text(d["options"][m]) for m in d["chosen"])
    return "\n".join([
        "## Table `tab:comparison`: predicted vs observed displacement over t in [5, 10]",
        "",
        "predicted = int_5^10 U dt with U = -gamma int (kappa0)_s (kappa - kappa0) ds from the "
        "simulated curvature (eq. `swim_speed1`; trapezoid over whole periods); observed = "
        f"x0(10) - x0(5). Step control: {steps}. "
        "The paper's rows are its printed values (its N = 100); ours converge in N as shown. "
        "'Richardson' rows extrapolate the two finest N with the formulation's declared space "
        "order p, but only where the observed order of the three finest lies within +-0.5 of p "
        "(then the levels are in the asymptotic range and the extrapolation is a limit, in bold); "
        "otherwise the cell gives the finest value, not bold, and says which observed order "
        "contradicts p. Backward Euler (`method_b`) "
        "carries a time error ~8 dt in the predicted and ~0.4 dt per unit time in the observed "
        "column at its dt (method_b docstring), not removed by the extrapolation in N." +
        _composed_note(d["options"]),
        "",
        *rows,
        *_composition_lines(d.get("composition") or []),
        *([] if not d.get("not_compared") else
          ["", "Not cross-checked (the reference formulation has no limit there): "
           + "; ".join(d["not_compared"]) + "."]),
    ])


def render_appendix(ctx, d) -> str:
    if d.get("unavailable"):
        return "## Appendix: Method (a) vs Method (b)\n\n**Not available yet:** needs both methods."
    a, b, Ns = d["a"], d["b"], d["Ns"]
    plt = pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), constrained_layout=True)
    text = []
    for row, t in enumerate(d["tests"]):
        case, t_end, slope, slope2 = t["case"], t["t_end"], t["slope_linf"], t["slope_l2"]
        ax = axes[row, 0]
        ax.loglog(Ns, t["linf"], "o-r", label=f"L-inf (slope {slope:.2f})")
        ax.loglog(Ns, t["l2"], "s-b", label=f"L2 (slope {slope2:.2f})")
        ax.set_xlabel("N"); ax.set_title(f"{case}: ||X_a - X_b|| at t = {t_end} ({t['label']})", fontsize=8)
        ax.legend(fontsize=7)
        ax = axes[row, 1]
        if t["overlay"] is not None:
            for Xa, Xb in zip(t["overlay"]["a"], t["overlay"]["b"]):
                ax.plot(Xa[:, 0], Xa[:, 1], "b-", lw=1.2)
                ax.plot(Xb[:, 0], Xb[:, 1], "r--", lw=1.0)
            ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"{case}: X_a (blue) and X_b (red dashed, dt {t['overlay_dt']:g}), N = 100, "
                     f"t = {t['overlay_times']}", fontsize=7)
        text.append(f"| {case} | {t_end} | {', '.join(f'{v:.2e}' for v in t['linf'])} | {slope:.2f} | {slope2:.2f} |")
    save_figure(fig, ctx.figure_path("appendix.png"))
    others = [f"| {t['case']} | {m} | {o.get('ns', Ns)} | {', '.join(f'{v:.2e}' for v in o['linf'])}"
              f" | {o['slope']:.2f} | {o['declared']:g} | "
              + ("; ".join(f"N = {n}: {v:.2e}" for n, v in o.get("off_parity") or []) or "—") + " |"
              for t in d["tests"] for m, o in t.get("others", {}).items()]
    parity = sorted({m for t in d["tests"] for m, o in t.get("others", {}).items()
                     if o.get("off_parity")})
    more = ([f"Further formulations against `{a}` (both IDAS, rtol 1e-9), max node distance at "
             "the final time:", "", "| test | formulation | N | L-inf difference per N | L-inf "
             "order | declared (min of both) | other parity |", "|---|---|---|---|---|---|---|",
             *others, ""] if others else [])
    if parity:
        more += [", ".join(f"`{m}`" for m in parity) + (" declares" if len(parity) == 1
                                                        else " declare") + " `n_parity = 'even'`: the "
                 "midpoint closure of eq. `moreau` (the central difference "
                 "(theta_{k+1} - theta_{k-1})/2h skips link k) splits the links into two "
                 "sub-chains coupled only by the end rows, and at odd N both end rows belong to "
                 "one of them; both parities converge at second order, the odd one with a "
                 "constant ~20 times larger (class notes of `MoreauPrinted`), so the order is "
                 "fitted on even N (the odd N of the ladder in the last column).", ""]
    return "\n".join([
        "## Appendix: Method (a) vs Method (b) (`app:num`)",
        "",
        f"`{a}` (IDAS, rtol 1e-9) against `{b}` (fixed dt, time error far below the space error), same "
        f"initial shape; norms over the N+1 nodes at the final time; N = {Ns}.",
        "",
        "| test | t | L-inf difference per N | L-inf order | L2 order |", "|---|---|---|---|---|",
        *text, "", *more, "![appendix](figures/appendix.png)",
    ])
