"""Report sections built on the time-steppers: swimmer snapshots, Table tab:comparison,
the integrand figure, the Appendix comparison of Methods (a) and (b).

All simulations go through the sweep store (``ctx.compute("simulate", params)``), so a rerun
recomputes only what changed.
"""
from __future__ import annotations


import numpy as np

from .build import fmt, formulations, richardson, section
from .io import pyplot, save_figure

PRINTED_TABLE = {"6": (-0.06033, -0.06013), "7": (0.02643, 0.02652),
                 "8": (-0.1201, -0.1204), "9": (-0.1226, -0.1220)}


def _sim(ctx, case, method, n, t_end, **kw):
    params = {"case": case, "method": method, "n": n, "t_end": t_end}
    params.update({k: v for k, v in kw.items() if v is not None})
    return ctx.compute("simulate", params)


def _step_opts(method_cls, quick):
    """Step control per method: tolerance-driven where available, else a fixed dt."""
    if "rtol" in method_cls.step_modes:
        return {"rtol": 1e-7 if quick else 1e-9}
    return {"dt": 2e-4 if quick else 5e-5}


#: Fixed steps of the tension DAE in the long runs.  BDF2 at dt = 1e-3 is converged in time to
#: a few 1e-6 of the window displacement (N <= 400); backward Euler's time error is
#: ~0.4 dt per unit time in x0 and ~8 dt in int U dt (measured on case 6, method_b docstring),
#: so its step is the smallest affordable and its time error is stated next to its numbers.
FIXED_DT = {"method_b_bdf2": 1e-3, "method_b": 2.5e-4}
#: the 50-unit runs: backward Euler at twice the Table's step (time error ~1 % of the
#: displacement over [5, 50], below its space error at N = 100)
SWIM_DT = dict(FIXED_DT, method_b=5e-4)


def _opts(meths, m, quick, table=FIXED_DT):
    return {"dt": table[m]} if m in table else _step_opts(meths[m], quick)


def _opts_text(opts) -> str:
    return ", ".join(f"{k} = {v:g}" for k, v in opts.items())


@section(40, "swimmers")
def swimmers(ctx) -> str:
    from ..cases import CASES

    meths = formulations()
    default = "method_a" if "method_a" in meths else (next(iter(meths), None))
    if default is None:
        return "## Swimmer numerics\n\n**Not available yet:** no time-stepping formulation is registered."
    n = 50 if ctx.quick else 100
    # every formulation in the full report (issue: cases 1-9 over 50 time units at N = 100
    # with each formulation); the quick report runs the default one only
    chosen = [default] if ctx.quick else [default] + [m for m in meths if m != default]
    cases = [str(i) for i in range(1, 10)]
    for m in chosen:
        ctx.prefetch("simulate", {"method": m, "n": n, "t_end": 50.0, "samples_per_period": 20,
                                  **_opts(meths, m, ctx.quick, SWIM_DT)}, {"case": cases})
    runs, disp, walls = {}, {}, {}
    for m in chosen:
        for name in cases:
            res, arr = _sim(ctx, name, m, n, 50.0, samples_per_period=20, **_opts(meths, m, ctx.quick, SWIM_DT))
            runs[(m, name)] = (res, arr)
            walls[(m, name)] = res.get("wall_time_s")
            if arr is not None and res.get("status") == 0:
                disp[(m, name)] = _centroid_dx(arr)
    lines = []
    for name in cases:
        cells = [fmt(disp[(m, name)], 5) if (m, name) in disp
                 else f"status {runs[(m, name)][0].get('status')}" for m in chosen]
        lines.append(f"| {name} | {CASES[name].group} | " + " | ".join(cells) + " | "
                     + ", ".join(fmt(walls[(m, name)], 3) for m in chosen) + " |")
    plt = pyplot()
    groups = [("nonswimmers", ["1", "2"], "fig:nonswimmers"), ("badswimmers", ["3", "4", "5"], "fig:badswimmers"),
              ("goodswimmers", ["6", "7", "8", "9"], "fig:goodswimmers")]
    figs = []
    for fname, names, label in groups:
        names = [c for c in names if runs[(default, c)][1] is not None]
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
            X, t = runs[(default, c)][1]["X"], runs[(default, c)][1]["t"]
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
    # the paper's qualitative claims (x-displacement over [5, 50]); the verdicts use the
    # default formulation, every other formulation is checked against the same criteria
    for m in chosen:
        d = {c: disp[(m, c)] for c in cases if (m, c) in disp}
        meth = f"{m}, N={n}, {_opts_text(_opts(meths, m, ctx.quick, SWIM_DT))}, 50 time units"
        verdicts = _swimmer_verdicts(d)
        for cid, (ours, ok, evidence) in verdicts.items():
            if m == default:
                ctx.claim(cid, ours, meth, "reproduced" if ok else "differs", evidence)
            ctx.check(m, f"{cid} (subsec:swim_num): {evidence}", ours, ok, meth)
        if len(d) < len(cases):
            ctx.check(m, "cases 1-9 over 50 time units: every run succeeded", len(d), False, meth)
    ctx.save_json("swimmers.json", {f"{m}/case{c}": r[0] for (m, c), r in runs.items()})
    # the trajectories of the default formulation, every 10th sample (all arrays are in the
    # sweep store)
    ctx.save_npz("swimmers.npz", **{f"case{c}_{k}": r[1][k][::10] for (m, c), r in runs.items()
                                    if m == default and r[1] is not None for k in ("t", "X")})
    heads = " | ".join(f"`{m}` x(50) - x(5)" for m in chosen)
    steps = "; ".join(f"`{m}`: {_opts_text(_opts(meths, m, ctx.quick, SWIM_DT))}" for m in chosen)
    return "\n".join([
        "## Swimmer numerics over 50 time units (`subsec:swim_num`)",
        "",
        f"N = {n}, straight initial fibre on the x-axis, gamma = 1, omega = 2 pi; step control "
        f"{steps}. Centroid x-displacement over [5, 50] per formulation (the spread between "
        "formulations is their space error at this N: first order for all but `method_a`, see "
        "the Table section for the convergence in N). Snapshots (coloured by time) from "
        f"`{default}`.",
        "",
        f"| case | group | {heads} | wall (s) per formulation |",
        "|---|---|" + "---|" * len(chosen) + "---|",
        *lines, "", *figs,
    ])


def _swimmer_verdicts(d: dict) -> dict:
    """The paper's qualitative claims of ``subsec:swim_num`` on the displacements ``d``
    (case -> centroid x(50) - x(5)): ``{claim id: (ours, holds, evidence)}``."""
    out = {}
    if {"1", "2", "6"} <= d.keys():
        worst = max(abs(d["1"]), abs(d["2"]))
        rel = worst / abs(d["6"])
        out["nonswimmers"] = (f"|dx| <= {worst:.1e} ({rel:.1e} of case 6)", rel < 1e-3,
                              "non-swimmers: |dx| < 1e-3 of case 6")
    if {"3", "4", "5", "6"} <= d.keys():
        small = all(0 < d[c] < 0.1 * abs(d["6"]) for c in ("3", "4", "5"))
        out["badswimmers"] = (", ".join(f"{c}: {d[c]:.3g}" for c in ("3", "4", "5")), small,
                              "bad swimmers: rightward and < 10% of case 6")
    if {"6", "7", "8", "9"} <= d.keys():
        far = max(abs(d[c]) for c in ("6", "7")) < min(abs(d[c]) for c in ("8", "9"))
        out["goodswimmers"] = (", ".join(f"{c}: {d[c]:.3g}" for c in ("6", "7", "8", "9")), far,
                               "good swimmers: the optima 8, 9 outswim 6, 7")
    return out


def _extrapolate(qs, p):
    """Richardson extrapolation of the two finest of ``qs`` (refinement by 2 in N) with the
    declared order ``p``, and the observed order from the three finest (nan if < 3)."""
    q1, q2 = qs[-2], qs[-1]
    ext = richardson(q1, q2, p)
    obs = float("nan")
    if len(qs) >= 3 and (q2 - q1) != 0 and (qs[-3] - q1) != 0:
        obs = float(np.log2(abs((q1 - qs[-3]) / (q2 - q1))))
    return ext, obs


@section(50, "table")
def comparison_table(ctx) -> str:
    meths = formulations()
    if not meths:
        return "## Table `tab:comparison`\n\n**Not available yet:** no formulation registered."
    # Per-method resolutions: the adaptive tangent-angle methods are cheap at any N; the
    # fixed-step tension DAE costs ~t/dt Newton solves of O(N) each (FIXED_DT).
    if ctx.quick:
        plan = {"method_a": [25, 50, 100], "method_a_printed": [25, 50, 100]}
    else:
        plan = {"method_a": [50, 100, 200, 400], "method_a_printed": [50, 100, 200, 400],
                "method_b_bdf2": [50, 100, 200, 400], "method_b": [50, 100, 200]}
    plan = {m: v for m, v in plan.items() if m in meths}
    chosen = list(plan)
    cases = ("6", "7", "8", "9")
    for m in chosen:
        ctx.prefetch("simulate", {"method": m, "t_end": 10.0, "window": [5.0, 10.0],
                                  **_opts(meths, m, ctx.quick)}, {"case": list(cases), "n": plan[m]})
    keys = (("predicted", "predicted_displacement_window"), ("observed", "displacement_window"))
    rows = ["| case | method | N | predicted int_5^10 U dt | observed x0(10)-x0(5) | status |",
            "|---|---|---|---|---|---|"]
    results, extrap = {}, {}
    for case in cases:
        for m in chosen:
            vals = []
            for n in plan[m]:
                res, _ = _sim(ctx, case, m, n, 10.0, window=[5.0, 10.0], **_opts(meths, m, ctx.quick))
                results[(case, m, n)] = res
                p, o = res.get("predicted_displacement_window"), res.get("displacement_window")
                rows.append(f"| {case} | {m} | {n} | {fmt(p, 5)} | {fmt(o, 5)} | {res.get('status')} |")
                if res.get("status") == 0 and p is not None and o is not None:
                    vals.append((n, p, o))
            if len(vals) >= 2 and [v[0] for v in vals] == plan[m][-len(vals):]:
                order = float(meths[m].space_order)
                ns = [v[0] for v in vals]
                ep, op = _extrapolate([v[1] for v in vals], order)
                eo, oo = _extrapolate([v[2] for v in vals], order)
                extrap[(case, m)] = {"predicted": ep, "observed": eo, "fine_predicted": vals[-1][1],
                                     "fine_observed": vals[-1][2], "observed_order_predicted": op,
                                     "observed_order_observed": oo, "declared_order": order,
                                     "n": ns[-2:]}
                rows.append(f"| {case} | {m}, Richardson p = {order:g} (observed orders "
                            f"{fmt(op, 2)}, {fmt(oo, 2)}) | N -> inf | **{fmt(ep, 5)}** | "
                            f"**{fmt(eo, 5)}** | extrapolated |")
        pp, po = PRINTED_TABLE[case]
        rows.append(f"| {case} | **paper (N=100)** | 100 | {pp} | {po} | printed |")
    # verdicts from the finest N of the default method, with the N-convergence as evidence
    ref, Ns = chosen[0], plan[chosen[0]]
    for case in cases:
        r = results.get((case, ref, Ns[-1]))
        r2 = results.get((case, ref, Ns[-2]))
        if not r or r.get("status") != 0 or r.get("displacement_window") is None:
            continue
        spread = [abs(e[k] - extrap[(case, ref)][k]) for (c, m), e in extrap.items()
                  if c == case and m != ref and (case, ref) in extrap for k in ("predicted", "observed")]
        for kind, key in keys:
            change = abs(r[key] - r2[key]) if r2 and r2.get(key) is not None else float("nan")
            ev = f"change from N={Ns[-2]}: {change:.1e}"
            if spread:
                ev += f"; other formulations extrapolated in N agree to {max(spread):.1e}"
            ctx.claim_number(f"table_case{case}_{kind}", float(r[key]), f"{ref}, N={Ns[-1]}", ev)
    # every formulation converges to the same limit: extrapolation in N must remove most of
    # the distance between its finest run and the reference limit (asymptotic convergence
    # to a common value, not to one another's errors)
    # (not for backward Euler: its time error at FIXED_DT, ~8 dt in the predicted column, is
    # not removed by an extrapolation in N; its rows are shown, the check would only restate it)
    for (case, m), e in extrap.items():
        if m in (ref, "method_b") or (case, ref) not in extrap:
            continue
        for kind in ("predicted", "observed"):
            lim = extrap[(case, ref)][kind]
            before, after = abs(e["fine_" + kind] - lim), abs(e[kind] - lim)
            ctx.check(m, f"case {case} {kind} window displacement: Richardson limit in N vs "
                      f"{ref}'s", after, after <= 0.25 * before or after <= 1e-5,
                      f"finest N={e['n'][-1]} differs by {before:.2e}, extrapolated by {after:.2e} "
                      f"(pass: extrapolation removes >= 75 % of it, or <= 1e-5)")
    ctx.save_json("table_comparison.json", {"runs": list(results.values()),
                                            "extrapolated": {f"{c}/{m}": e for (c, m), e in extrap.items()}})
    return "\n".join([
        "## Table `tab:comparison`: predicted vs observed displacement over t in [5, 10]",
        "",
        "predicted = int_5^10 U dt with U = -gamma int (kappa0)_s (kappa - kappa0) ds from the "
        "simulated curvature (eq. `swim_speed1`; trapezoid over whole periods); observed = "
        f"x0(10) - x0(5). Step control: {'; '.join(f'{m}: ' + _opts_text(_opts(meths, m, ctx.quick)) for m in chosen)}. "
        "The paper's rows are its printed values (its N = 100); ours converge in N as shown. "
        "'Richardson' rows extrapolate the two finest N with the formulation's declared space "
        "order; the observed orders come from the three finest. Backward Euler (`method_b`) "
        f"carries a time error ~8 dt in the predicted and ~0.4 dt per unit time in the observed "
        "column at its dt (method_b docstring), not removed by the extrapolation in N.",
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


@section(45, "intterm")
def integrand_figure(ctx) -> str:
    """fig:intterm: (kappa0)_s (kappa - kappa0) over the last period for cases 1, 3, 6."""
    from ..cases import get_case

    if "method_a" not in formulations():
        return "## Integrand of the swimming expression (`fig:intterm`)\n\n**Not available yet:** needs `method_a`."
    n = 50 if ctx.quick else 100
    opts = _step_opts(formulations()["method_a"], ctx.quick)
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.0), constrained_layout=True)
    notes = []
    for ax, c in zip(axes, ("1", "3", "6")):
        res, arr = _sim(ctx, c, "method_a", n, 50.0, samples_per_period=20, **opts)
        if arr is None or res.get("status") != 0:
            ax.set_title(f"case {c}: run failed ({res.get('message')})")
            continue
        f = get_case(c).forcing
        t, s, kap = arr["t"], arr["s_kappa"], arr["kappa"]
        sel = np.nonzero(t >= t[-1] - 1.0 + 1e-9)[0]
        cmap = plt.get_cmap("viridis")
        space_int, odd_defect = [], 0.0
        for i in sel:
            g = f.kappa0(s, t[i], 1) * (kap[i] - f.kappa0(s, t[i]))
            ax.plot(s, g, color=cmap((t[i] - t[sel[0]]) / (t[sel[-1]] - t[sel[0]])), lw=0.8)
            space_int.append(np.trapezoid(g, s))
            odd_defect = max(odd_defect, float(np.max(np.abs(g + g[::-1]))) / (np.max(np.abs(g)) + 1e-300))
        tot = float(np.mean(space_int[:-1]))          # uniform samples over one period
        ax.set_title(f"case {c}: <int ds> = {tot:.3g}", fontsize=8)
        ax.set_xlabel("s")
        notes.append((c, tot, odd_defect, np.max(np.abs(space_int))))
    save_figure(fig, ctx.figure_path("intterm.png"))
    d = {c: (tot, odd, amp) for c, tot, odd, amp in notes}
    meth = f"method_a, N={n}, last period of 50"
    if "1" in d:
        ctx.claim("intterm_case1", f"max |g(s) + g(1-s)| / max|g| = {d['1'][1]:.1e}", meth,
                  "reproduced" if d["1"][1] < 0.05 else "differs", "odd about s = 1/2 up to the grid")
    if "3" in d:
        ctx.claim("intterm_case3", f"period mean {d['3'][0]:.2e} vs max |int ds| {d['3'][2]:.2e}", meth,
                  "reproduced" if abs(d["3"][0]) < 0.1 * d["3"][2] else "differs")
    if "6" in d:
        ctx.claim("intterm_case6", f"period mean {d['6'][0]:.3g}", meth, "reproduced" if d["6"][0] > 0 else "differs")
    return "\n".join([
        "## Integrand of the swimming expression over one period (`fig:intterm`)",
        "",
        f"g(s, t) = (kappa0)_s (kappa - kappa0) from `method_a` (N = {n}) over the last period "
        "of the 50-unit runs, coloured by time; the title gives its space-time mean (-gamma times "
        "it is the mean speed, eq. `swim_speed1`).",
        "",
        "![integrand](figures/intterm.png)",
    ])


@section(60, "appendix")
def appendix_comparison(ctx) -> str:
    """fig:comparison1-4: Method (a) vs Method (b) on the Appendix tests."""
    meths = formulations()
    a, b = "method_a", ("method_b_bdf2" if "method_b_bdf2" in meths else "method_b")
    if a not in meths or b not in meths:
        return "## Appendix: Method (a) vs Method (b)\n\n**Not available yet:** needs both methods."
    Ns = [25, 50, 100] if ctx.quick else [25, 50, 100, 200]
    plt = pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), constrained_layout=True)
    text = []
    for row, (case, t_end, dt, label, cid) in enumerate((
            ("semicircle", 0.004, 1e-5, "fig:comparison1-2", "appendix_semicircle_order"),
            ("wave", 0.17, 2e-4 if ctx.quick else 1e-4, "fig:comparison3-4", "appendix_wave_order"))):
        linf, l2 = [], []
        for n in Ns:
            ra, xa = _sim(ctx, case, a, n, t_end, rtol=1e-9)
            rb, xb = _sim(ctx, case, b, n, t_end, dt=dt)
            if xa is None or xb is None or ra.get("status") != 0 or rb.get("status") != 0:
                linf.append(np.nan); l2.append(np.nan)
                continue
            d = np.linalg.norm(xa["X"][-1] - xb["X"][-1], axis=1)
            linf.append(float(d.max())); l2.append(float(np.sqrt(np.mean(d**2))))
        ok = np.isfinite(linf)
        slope = float(-np.polyfit(np.log(np.array(Ns)[ok]), np.log(np.array(linf)[ok]), 1)[0]) if ok.sum() >= 3 else float("nan")
        slope2 = float(-np.polyfit(np.log(np.array(Ns)[ok]), np.log(np.array(l2)[ok]), 1)[0]) if ok.sum() >= 3 else float("nan")
        ax = axes[row, 0]
        ax.loglog(Ns, linf, "o-r", label=f"L-inf (slope {slope:.2f})")
        ax.loglog(Ns, l2, "s-b", label=f"L2 (slope {slope2:.2f})")
        ax.set_xlabel("N"); ax.set_title(f"{case}: ||X_a - X_b|| at t = {t_end} ({label})", fontsize=8)
        ax.legend(fontsize=7)
        ctx.claim(cid, slope, f"{a} (rtol 1e-9) vs {b} (dt {dt:g}), N = {Ns}", "reproduced"
                  if abs(slope - 1.0) < 0.2 else "differs", f"L-inf slope {slope:.2f}, L2 slope {slope2:.2f}")
        ctx.check(f"{a} vs {b}", f"{case}: order of ||X_a - X_b|| in N", slope, abs(slope - 1.0) < 0.2,
                  "paper: O(1/N); both are first order in space at best (method_b) ")
        # overlays at N = 100
        ax = axes[row, 1]
        n_ov = 100
        t_ov = [0.0005, 0.001, 0.002, 0.003, 0.004] if case == "semicircle" else [0.17, 0.30, 0.49, 0.64, 0.86, 1.00]
        t_end_ov = t_ov[-1]
        ra, xa = _sim(ctx, case, a, n_ov, t_end_ov, rtol=1e-9, samples_per_period=2000 if case == "semicircle" else 100)
        rb, xb = _sim(ctx, case, b, n_ov, t_end_ov, dt=dt, samples_per_period=2000 if case == "semicircle" else 100)
        if xa is not None and xb is not None and ra.get("status") == 0 and rb.get("status") == 0:
            for tt in t_ov:
                ia, ib = int(np.argmin(np.abs(xa["t"] - tt))), int(np.argmin(np.abs(xb["t"] - tt)))
                ax.plot(xa["X"][ia, :, 0], xa["X"][ia, :, 1], "b-", lw=1.2)
                ax.plot(xb["X"][ib, :, 0], xb["X"][ib, :, 1], "r--", lw=1.0)
            ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"{case}: X_a (blue) and X_b (red dashed), N = 100, t = {t_ov}", fontsize=7)
        text.append(f"| {case} | {t_end} | {', '.join(f'{v:.2e}' for v in linf)} | {slope:.2f} | {slope2:.2f} |")
    save_figure(fig, ctx.figure_path("appendix.png"))
    return "\n".join([
        "## Appendix: Method (a) vs Method (b) (`app:num`)",
        "",
        f"`{a}` (IDAS, rtol 1e-9) against `{b}` (fixed dt, time error far below the space error), same "
        f"initial shape; norms over the N+1 nodes at the final time; N = {Ns}.",
        "",
        "| test | t | L-inf difference per N | L-inf order | L2 order |", "|---|---|---|---|---|",
        *text, "", "![appendix](figures/appendix.png)",
    ])
