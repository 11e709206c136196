"""Figures and Markdown of the performance section."""
from __future__ import annotations

import math

import numpy as np

from ..compute.bench import CASE, FLOOR, RACE_NS, RACE_RTOLS, TARGET
from . import markers as marker_cycle
from ..io import pyplot, save_figure


def _plain_log_x(ax, ticks):
    """Log x-axis labelled at ``ticks`` with plain numbers (no 2x10^0 labels)."""
    from matplotlib.ticker import FixedLocator, NullFormatter, NullLocator, ScalarFormatter

    ax.xaxis.set_major_locator(FixedLocator(list(ticks)))
    fmt = ScalarFormatter()
    fmt.set_scientific(False)
    ax.xaxis.set_major_formatter(fmt)
    ax.xaxis.set_minor_locator(NullLocator())
    ax.xaxis.set_minor_formatter(NullFormatter())


def _g(x, p=3):
    if x is None:
        return "—"
    if isinstance(x, bool):
        return str(x)
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    if isinstance(x, float):
        return "nan" if not math.isfinite(x) else f"{x:.{p}g}"
    if isinstance(x, dict):
        return ", ".join(f"{k} {_g(v)}" for k, v in x.items())
    if isinstance(x, (list, tuple)):
        return "[" + ", ".join(_g(v) for v in x[:6]) + (", ..." if len(x) > 6 else "") + "]"
    return str(x)


def baseline_lines(b) -> list[str]:
    """The baseline table (``b`` from :func:`rftbench.report.compute.bench.compute_baseline`)."""
    if b.get("missing"):
        return ["**Not available yet:** no benchmark JSON under `reference/benchmarks/` "
                "(create it with the command in README, section Benchmarks)."]
    if "unreadable" in b:
        return [f"**Baseline unreadable:** `{b['unreadable']}`: {b['error']}"]
    runs = "; ".join(f"`{r['file']}` ({r['count']}, {r['datetime']}, commit `{r['commit']}`"
                     f"{' dirty' if r['dirty'] else ''})" for r in b["runs"])
    lines = [
        f"Baseline: the newest saved run of each of the {b['count']} benchmarks, from "
        f"`reference/benchmarks/`: {runs}. pytest-benchmark {b['version']}. Machine: "
        f"{b['cpu']}, {b['cpus']} logical CPUs, {b['system']} {b['release']}, Python "
        f"{b['python']}. The machine was shared with other jobs when the baselines were "
        "recorded: absolute times are noisy, the in-run ratios and work counters in the last "
        "column are what the benchmarks gate on.",
        "",
        "| benchmark | run | mean (s) | stddev (s) | rounds | extra_info (work counters, accuracy, ratios) |",
        "|---|---|---|---|---|---|"]
    for r in b["rows"]:
        cell = "; ".join(f"{k}={_g(v)}" for k, v in r["info"].items())
        lines.append(f"| `{r['name']}` | {r['run']} | {_g(r['mean'])} | {_g(r['stddev'])} | "
                     f"{r['rounds']} | {cell} |")
    return lines


def _scaling_figure(ctx, data, slopes):
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    marks = marker_cycle(data, "-")
    for m, (t_end, step, rows) in data.items():
        mk = marks[m]
        n = np.array([r[0] for r in rows], float)
        tps = np.array([r[1] for r in rows], float)
        ax.loglog(n, tps * 1e3, mk, label=f"{m} ({_g(step)}, t in [0, {t_end:g}]): "
                                          f"slope {slopes[m]:.2f}")
    if data:
        first = data[next(iter(data))][2]
        n0, t0 = first[0][:2]
        nn = np.array([first[0][0], first[-1][0]], float)
        ax.loglog(nn, t0 * 1e3 * nn / n0, "k:", lw=1, label="O(N)")
    _plain_log_x(ax, sorted({r[0] for v in data.values() for r in v[2]}))
    ax.set_xlabel("N (segments)")
    ax.set_ylabel("wall time per step (ms)")
    ax.set_title(f"Cost per time step vs N, case {CASE} (whole solve / steps, build included)",
                 fontsize=9)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.0, -0.14), ncol=1, frameon=False)
    save_figure(fig, ctx.figure_path("bench_scaling.png"))


def _wp_figure(ctx, cfg, time_wp, total, slopes, coll):
    from matplotlib.ticker import LogLocator, NullFormatter

    plt = pyplot()
    ncol = 3 if coll else 2
    fig, axes = plt.subplots(1, ncol, figsize=(4.6 * ncol, 4.2), constrained_layout=True)
    marks = marker_cycle(list(time_wp) + [m for m in total if m not in time_wp], "-")
    ax = axes[0]
    for m, pts in time_wp.items():
        if pts:
            line, = ax.loglog([p[2] for p in pts], [max(p[1], FLOOR) for p in pts], marks[m],
                              label=m)
            for p in pts:       # label each point with its step control
                k, v = next(iter(p[0].items()))
                ax.annotate(f"{v:.0e}".replace("e-0", "e-"), (p[2], max(p[1], FLOOR)),
                            textcoords="offset points", xytext=(4, 2), fontsize=6,
                            color=line.get_color())
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.xaxis.set_major_locator(LogLocator(base=10.0, subs=(1.0, 2.0, 5.0)))
    ax.axhline(1e-3, color="grey", ls="--", lw=0.8)
    ax.text(ax.get_xlim()[0], 1.1e-3, " 1e-3", fontsize=7, color="grey", va="bottom")
    ax.set_xlabel("wall time (s)")
    ax.set_ylabel("relative time error of D")
    ax.set_title(f"Time error at fixed N = {cfg['n']} (labels: rtol or dt)\n(each vs its own "
                 f"converged run at N = {cfg['n']})", fontsize=9)
    ax.legend(fontsize=7)
    ax = axes[1]
    for m, pts in total.items():
        if m in slopes:
            ax.loglog([p[0] for p in pts], [max(p[1], FLOOR) for p in pts], marks[m],
                      label=f"{m}: slope {slopes[m]:.2f}")
    _plain_log_x(ax, cfg["ns"])
    ax.set_xlabel("N (segments)")
    ax.set_ylabel("relative total error of D")
    ax.set_title("Space + time error vs N\n(vs the converged collocation (T2 - T1) <U>)",
                 fontsize=9)
    ax.legend(fontsize=7)
    if coll:
        ax = axes[2]
        ref = coll[-1][2]
        pts = coll[:-1]
        errs = [max(abs(p[2] / ref - 1.0), FLOOR) for p in pts]
        ax.loglog([p[3] for p in pts], errs, "o-", color="tab:purple", label="collocation")
        for p, e in zip(pts, errs):
            ax.annotate(f"{p[0]}x{p[1]}", (p[3], e), textcoords="offset points", xytext=(4, 4),
                        fontsize=7)
        _plain_log_x(ax, [float(f"{p[3]:.2g}") for p in pts])
        ax.set_xlabel("wall time (s, solve from the linear guess)")
        ax.set_ylabel("relative error of <U>")
        ax.set_title(f"Collocation (Radau d=3), N x K\n(vs N x K = {coll[-1][0]} x {coll[-1][1]})",
                     fontsize=9)
        ax.legend(fontsize=7)
    save_figure(fig, ctx.figure_path("bench_work_precision.png"))


def _race_table(race) -> list[str]:
    if not race:
        return ["", "Collocation vs time-stepping at equal accuracy: **not available**."]
    out = ["", "### Collocation vs time-stepping to the periodic state, equal accuracy", "",
           f"Case {CASE}, mean speed |<V>| per period; errors against collocation "
           f"N x K = {race['reference_size'][0]} x {race['reference_size'][1]} "
           f"(|<V>| = {race['reference']:.10g}). Time-stepper: `method_a` from a straight fibre "
           "to t = 2, displacement over [1, 2] (the transient has decayed like exp(-lambda_1 t)), "
           f"the cheapest run meeting the target on the grid N in {list(RACE_NS)} x rtol in "
           f"{list(RACE_RTOLS)} (the displacement per period is a small difference of "
           "positions: it needs rtol ~ 1e-3 of the target; a point counts only if the next "
           "tighter rtol at its N meets the target too, so a lucky cancellation of time and "
           "space errors does not count); "
           "collocation: Radau d = 3, Newton from the linear-theory guess, smallest N x K meeting "
           "it, wall including the symbolic build. Same run, same machine.", "",
           "| target | collocation N x K | error | wall (s) | time-stepper N (rtol) | error | wall (s) | time-stepper / collocation |",
           "|---|---|---|---|---|---|---|---|"]
    for t in race["targets"]:
        c, ts = t["collocation"], t["time_stepper"]
        cc = (f"{c['n']} x {c['intervals']} | {c['rel_error']:.1e} | {c['wall_s']:.3g}" if c
              else "not reached | | ")
        tt = (f"{ts['n']} ({ts['rtol']:g}) | {ts['rel_error']:.1e} | {ts['wall_s']:.3g}" if ts
              else "not reached on the grid | | ")
        ratio = f"{ts['wall_s'] / c['wall_s']:.3g}" if c and ts else "—"
        out.append(f"| {t['target']:g} | {cc} | {tt} | {ratio} |")
    return out


def render_performance(ctx, d) -> str:
    out = ["## Performance: benchmarks, cost per step, work-precision", "",
           "### Committed benchmark baseline (pytest-benchmark)", ""]
    out += baseline_lines(d["baseline"])
    if d.get("unavailable"):
        return "\n".join(out + ["", "**Not available yet:** no formulation registered."])

    # (b) scaling
    sc = d["scaling"]
    out += ["", "### Cost per time step vs N", ""]
    if sc["runs"]:
        _scaling_figure(ctx, sc["runs"], sc["slopes"])
        rows = ["| method | step control | N | steps | wall (s) | ms / step |", "|---|---|---|---|---|---|"]
        for m, (t_end, step, rr) in sc["runs"].items():
            for n, tps, steps, wall in rr:
                rows.append(f"| {m} | {_g(step)}, t in [0, {t_end:g}] | {n} | {steps} | "
                            f"{wall:.3g} | {tps * 1e3:.3g} |")
        out += [f"Case {CASE}, wall time of the whole solve (symbolic build and integrator "
                "set-up included) divided by the steps taken; fitted log-log slopes: "
                + ", ".join(f"{m} {s:.2f}" for m, s in sc["slopes"].items())
                + " (O(N) work per step means slope 1; a dense solve would give 3).",
                "", *rows, "", "![cost per step](figures/bench_scaling.png)"]
    else:
        out.append("**Not available:** the scaling runs failed.")

    # (c) work-precision
    cfg, time_wp, refs, total = d["config"], d["time"], d["time_reference"], d["total"]
    d_conv, coll, slopes = d["total_reference"], d["collocation"], d["total_slopes"]
    T, w = cfg["t_end"], cfg["window"]
    _wp_figure(ctx, cfg, time_wp, total, slopes, coll)
    out += ["", "### Work-precision on case 6", "",
            f"Quantity: observed displacement D = x0({w[1]:g}) - x0({w[0]:g}) from a straight start, "
            f"t in [0, {T:g}]. Left: the **time** error at fixed N = {cfg['n']}, each formulation "
            f"against its own converged solution at the same N (space error excluded: at fixed N it "
            "would dominate and hide the time error). Middle: the **total** error against "
            f"{d.get('total_reference_how', 'the reference')} (D = {_g(d_conv, 10)}), with step "
            f"control fine enough that the space error dominates (rtol {cfg['total_rtol']:g}, "
            f"dt {cfg['total_dt']:g}); slopes fitted over N <= {cfg['n_ref'] // 4}. (The reference "
            f"was method_a at N = {cfg['n_ref']}: its own error, 1e-4 relative in quick mode, "
            "floored penalty's total error from N = 50 on.) `method_b` is omitted there: "
            "it is the same spatial scheme as `method_b_bdf2`, and its backward-Euler time error at "
            "any affordable dt is as large as the space error.", "",
            f"| method | converged D at N = {cfg['n']} (time reference) | how |", "|---|---|---|",
            *[f"| {m} | {v:.10g} | {h} |" for m, (v, h) in refs.items()], "",
            "| method | step control | rel. time error | wall (s) | steps | Newton it. |",
            "|---|---|---|---|---|---|"]
    for m, pts in time_wp.items():
        for step, err, wall, steps, newt in pts:
            out.append(f"| {m} | {_g(step)} | {err:.2e} | {wall:.3g} | {steps} | {_g(newt)} |")
    cheapest = d["cheapest"]
    if "method_a" in cheapest:
        base = cheapest["method_a"][2]
        out += ["", f"Cheapest run reaching {TARGET:g} relative time error (N = {cfg['n']}), and "
                "its wall time relative to method_a's (same store, same machine):", "",
                "| method | step control | wall (s) | steps | ratio to method_a |", "|---|---|---|---|---|"]
        for m, p in cheapest.items():
            out.append(f"| {m} | {_g(p[0])} | {p[2]:.3g} | {p[3]} | {p[2] / base:.3g} |")
        missing = [m for m in time_wp if m not in cheapest]
        if missing:
            out.append(f"\nNot reached with the step controls tried: {', '.join(missing)}.")
    out += ["", "| method | N | step control | rel. total error | wall (s) |", "|---|---|---|---|---|"]
    for m, pts in total.items():
        for nn, err, wall, step in pts:
            out.append(f"| {m} | {nn} | {_g(step)} | {err:.2e} | {wall:.3g} |")
    for m, (order, decl) in d["time_orders"].items():
        out.append(f"\n{m}: fitted time order of D {order:.2f} (declared {decl:g}).")
    if coll:
        ref = coll[-1]
        out += ["", f"Collocation of the periodic orbit (Radau IIA d = 3, Newton): <U> against "
                f"N x K = {ref[0]} x {ref[1]} (<U> = {ref[2]:.10g}); wall = solve from the "
                "linear-theory guess.", "",
                "| N x K | <U> | rel. error | wall (s) | iterations |", "|---|---|---|---|---|"]
        for nn, k, u, wall, it in coll:
            e = abs(u / ref[2] - 1.0)
            out.append(f"| {nn} x {k} | {u:.10g} | {e:.1e} | {wall:.3g} | {it} |")
        x = d["collocation_vs_method_a"]
        if x is not None:
            out.append(f"\nCross-check: ({w[1]:g} - {w[0]:g}) x <U> = {(w[1] - w[0]) * ref[2]:.8g} "
                       f"vs D(method_a, N = {cfg['n_ref']}) = {d['method_a_n_ref']:.8g}: "
                       f"relative {x:.1e}.")
    else:
        out += ["", "Collocation work-precision: **not available** (its runs failed)."]
    out += _race_table(d["race"])
    out += ["", "![work-precision](figures/bench_work_precision.png)"]
    return "\n".join(out)
