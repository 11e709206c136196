"""Report section: performance -- the committed benchmark baseline, cost per step against N,
and work-precision diagrams of the formulations (and the collocation) on case 6.

Every simulation goes through the sweep store (``ctx.compute``), so wall times are those
recorded when a point was computed (a rerun that reuses the store shows the same numbers).
Wall times on a shared machine are noisy; the gated quantities are slopes and work counters.
"""
from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np

from .build import formulations, section
from .io import pyplot, save_figure

CASE = "6"

#: extra_info keys not worth a table cell (long or redundant)
_SKIP_INFO = {"case", "window", "reference_how", "reference", "config", "space_order",
              "time_order", "t_end", "scheme", "displacement", "problem", "solver",
              "mean_speed", "closed_form", "mean_speed_modal", "mean_speed_converged",
              "work_converged", "target_rel_error", "status", "return_status",
              "ipopt_return_status", "method", "time_per_step_s"}


# ---------------------------------------------------------------------------------- helpers
def _sim(ctx, method, n, t_end, window=None, **step):
    params = {"case": CASE, "method": method, "n": n, "t_end": t_end, "samples_per_period": 10}
    if window is not None:
        params["window"] = list(window)
    params.update({k: v for k, v in step.items() if v is not None})
    res, _ = ctx.compute("simulate", params)
    return res


def _ok(res) -> bool:
    return res is not None and res.get("status") == 0


def _fit(x, y):
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = np.isfinite(y) & (y > 0)
    if ok.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(x[ok]), np.log(y[ok]), 1)[0])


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


# ------------------------------------------------------------------------ (a) baseline table
def benchmark_files(root: Path | None = None) -> list[Path]:
    """Benchmark JSON files under ``reference/benchmarks`` (oldest first: by the numeric
    prefix pytest-benchmark gives saved runs, then modification time)."""
    roots = [root] if root is not None else [
        Path(__file__).resolve().parents[2] / "reference" / "benchmarks",
        Path.cwd() / "reference" / "benchmarks"]
    for r in roots:
        if r.is_dir():
            files = list(r.rglob("*.json"))
            if files:
                def key(p):
                    m = re.match(r"(\d+)_", p.name)
                    return (int(m.group(1)) if m else -1, p.stat().st_mtime)
                return sorted(files, key=key)
    return []


def _bench_table(ctx) -> list[str]:
    files = benchmark_files()
    if not files:
        return ["**Not available yet:** no benchmark JSON under `reference/benchmarks/` "
                "(create it with the command in README, section Benchmarks)."]
    path = files[-1]
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        ctx.check("benchmarks", "baseline JSON readable", str(path.name), False, str(exc))
        return [f"**Baseline unreadable:** `{path.name}`: {exc}"]
    mi, ci = doc.get("machine_info", {}), doc.get("commit_info", {})
    cpu = mi.get("cpu", {}) if isinstance(mi.get("cpu"), dict) else {}
    rel = path.as_posix().split("reference/benchmarks/")[-1]
    lines = [
        f"Latest baseline: `reference/benchmarks/{rel}` ({len(doc.get('benchmarks', []))} "
        f"benchmarks, {doc.get('datetime', '?')}, pytest-benchmark {doc.get('version', '?')}). "
        f"Machine: {cpu.get('brand_raw', mi.get('processor', '?'))}, "
        f"{cpu.get('count', '?')} logical CPUs, {mi.get('system', '?')} {mi.get('release', '')}, "
        f"Python {mi.get('python_version', '?')}; commit `{str(ci.get('id', '?'))[:12]}`"
        f"{' (dirty tree)' if ci.get('dirty') else ''}. The machine was shared with other jobs "
        "when the baseline was recorded: absolute times are noisy, the in-run ratios and work "
        "counters in the last column are what the benchmarks gate on.",
        "",
        "| benchmark | mean (s) | stddev (s) | rounds | extra_info (work counters, accuracy, ratios) |",
        "|---|---|---|---|---|"]
    for b in doc.get("benchmarks", []):
        st = b.get("stats", {})
        info = {k: v for k, v in (b.get("extra_info") or {}).items() if k not in _SKIP_INFO}
        cell = "; ".join(f"{k}={_g(v)}" for k, v in list(info.items())[:12])
        name = b.get("fullname", b.get("name", "?")).split("::")
        name = f"{Path(name[0]).stem}::{name[-1]}" if len(name) > 1 else name[0]
        lines.append(f"| `{name}` | {_g(st.get('mean'))} | {_g(st.get('stddev'))} | "
                     f"{st.get('rounds', '—')} | {cell} |")
    ctx.check("benchmarks", "committed baseline present and readable", rel, True,
              f"{len(doc.get('benchmarks', []))} benchmarks")
    return lines


# --------------------------------------------------------------------- (b) cost per step vs N
def _scaling(ctx):
    meths = formulations()
    ns = [50, 100, 200] if ctx.quick else [50, 100, 200, 400, 800]
    plans = []
    if "method_a" in meths:
        plans.append(("method_a", 2.0, {"rtol": 1e-8}))
    if "method_b_bdf2" in meths:
        plans.append(("method_b_bdf2", 0.2, {"dt": 1e-3}))
    data = {}
    for m, t_end, step in plans:
        rows = []
        for n in ns:
            r = _sim(ctx, m, n, t_end, **step)
            if _ok(r) and r.get("steps"):
                rows.append((n, r["wall_time_s"] / r["steps"], r["steps"], r["wall_time_s"]))
        if len(rows) >= 2:
            data[m] = (t_end, step, rows)
    return ns, data


def _scaling_figure(ctx, data):
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    slopes = {}
    for (m, (t_end, step, rows)), mk in zip(data.items(), ("o-", "s-", "^-")):
        n = np.array([r[0] for r in rows], float)
        tps = np.array([r[1] for r in rows], float)
        slopes[m] = _fit(n, tps)
        ax.loglog(n, tps * 1e3, mk, label=f"{m} ({_g(step)}, t in [0, {t_end:g}]): "
                                          f"slope {slopes[m]:.2f}")
    if data:
        n0, t0 = data[next(iter(data))][2][0][:2]
        nn = np.array([data[next(iter(data))][2][0][0], data[next(iter(data))][2][-1][0]], float)
        ax.loglog(nn, t0 * 1e3 * nn / n0, "k:", lw=1, label="O(N)")
    _plain_log_x(ax, sorted({r[0] for v in data.values() for r in v[2]}))
    ax.set_xlabel("N (segments)")
    ax.set_ylabel("wall time per step (ms)")
    ax.set_title(f"Cost per time step vs N, case {CASE} (whole solve / steps, build included)",
                 fontsize=9)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.0, -0.14), ncol=1, frameon=False)
    save_figure(fig, ctx.figure_path("bench_scaling.png"))
    return slopes


# ---------------------------------------------------------------------- (c) work-precision
def _wp_config(quick: bool) -> dict:
    if quick:
        return {"n": 50, "t_end": 2.0, "window": (1.0, 2.0), "ns": [12, 16, 25, 50, 100],
                "n_ref": 200,
                "rtols": [1e-4, 1e-5, 1e-6, 1e-7, 1e-8],
                "dts": {"method_b_bdf2": [2e-2, 1e-2, 5e-3], "method_b": [1e-2, 5e-3, 2.5e-3]},
                "ref_dt": 2.5e-3, "total_dt": 2.5e-3, "total_rtol": 1e-8,
                "coll": [(16, 16), (24, 24)], "coll_ref": (32, 32)}
    return {"n": 100, "t_end": 10.0, "window": (5.0, 10.0), "ns": [16, 25, 50, 100, 200],
            "n_ref": 400, "rtols": [1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9],
            "dts": {"method_b_bdf2": [1e-2, 5e-3, 2.5e-3, 1.25e-3],
                    "method_b": [4e-3, 2e-3, 1e-3]},
            "ref_dt": 1.25e-3, "total_dt": 2.5e-3, "total_rtol": 1e-8,
            "coll": [(16, 16), (24, 24), (32, 32), (48, 48)], "coll_ref": (64, 64)}


def _time_reference(ctx, method, cfg):
    """Converged D of ``method``'s semi-discretisation at the fixed N (time error only)."""
    meths = formulations()
    cls = meths[method]
    n, T, w = cfg["n"], cfg["t_end"], cfg["window"]
    if "rtol" in cls.step_modes:
        r = _sim(ctx, method, n, T, w, rtol=1e-10)
        return (r["displacement_window"], f"{method} rtol 1e-10") if _ok(r) else (None, "failed")
    # fixed step: Richardson extrapolation with the declared order; method_b shares the
    # semi-discrete limit of method_b_bdf2 (same spatial scheme), whose extrapolation is sharper
    ref_m = "method_b_bdf2" if method == "method_b" and "method_b_bdf2" in meths else method
    p = meths[ref_m].time_order or 1.0
    h = cfg["ref_dt"]
    r1 = _sim(ctx, ref_m, n, T, w, dt=h)
    r2 = _sim(ctx, ref_m, n, T, w, dt=h / 2)
    if not (_ok(r1) and _ok(r2)):
        return None, "failed"
    d1, d2 = r1["displacement_window"], r2["displacement_window"]
    return d2 + (d2 - d1) / (2 ** p - 1), (f"Richardson {ref_m} dt {h:g}/{h / 2:g} "
                                          f"(order {p:g}; D(h) - D(h/2) = {d1 - d2:.1e})")


def _work_precision(ctx):
    meths = formulations()
    cfg = _wp_config(ctx.quick)
    n, T, w = cfg["n"], cfg["t_end"], cfg["window"]
    time_wp, refs = {}, {}
    for m, cls in meths.items():
        d_ref, how = _time_reference(ctx, m, cfg)
        if d_ref is None:
            continue
        refs[m] = (d_ref, how)
        pts = []
        controls = ([{"rtol": r} for r in cfg["rtols"]] if "rtol" in cls.step_modes else
                    [{"dt": d} for d in cfg["dts"].get(m, [1e-2, 5e-3, 2.5e-3])])
        for step in controls:
            r = _sim(ctx, m, n, T, w, **step)
            if _ok(r) and r.get("displacement_window") is not None:
                pts.append((step, abs(r["displacement_window"] / d_ref - 1.0),
                            r["wall_time_s"], r["steps"], r.get("newton_iterations")))
        time_wp[m] = pts
    # total (space + time) error vs N against method_a at n_ref, rtol 1e-10
    total, d_conv = {}, None
    if "method_a" in meths:
        rr = _sim(ctx, "method_a", cfg["n_ref"], T, w, rtol=1e-10)
        d_conv = rr["displacement_window"] if _ok(rr) else None
    if d_conv is not None:
        for m, cls in meths.items():
            if m == "method_b":
                continue          # same space scheme as method_b_bdf2; BE time error too costly
            step = ({"rtol": cfg["total_rtol"]} if "rtol" in cls.step_modes
                    else {"dt": cfg["total_dt"]})
            pts = []
            for nn in cfg["ns"]:
                r = _sim(ctx, m, nn, T, w, **step)
                if _ok(r) and r.get("displacement_window") is not None:
                    pts.append((nn, abs(r["displacement_window"] / d_conv - 1.0),
                                r["wall_time_s"], step))
            total[m] = pts
    coll = _collocation_wp(ctx, cfg)
    return cfg, time_wp, refs, total, d_conv, coll


def _collocation_wp(ctx, cfg):
    try:
        import rftbench.collocation  # noqa: F401
        import rftbench.commands.periodic  # noqa: F401
    except ImportError:
        return None
    out = []
    sizes = list(cfg["coll"]) + [cfg["coll_ref"]]
    for nn, k in sizes:
        r, _ = ctx.compute("periodic", {"case": CASE, "n": nn, "intervals": k, "degree": 3,
                                        "scheme": "radau"})
        if r is None or r.get("status") != "converged":
            continue
        out.append((nn, k, r["mean_speed"], r["wall_time_s"], r["iterations"]))
    if not out or (out[-1][0], out[-1][1]) != tuple(cfg["coll_ref"]):
        return None
    return out


def _wp_figure(ctx, cfg, time_wp, total, d_conv, coll):
    plt = pyplot()
    ncol = 3 if coll else 2
    fig, axes = plt.subplots(1, ncol, figsize=(4.6 * ncol, 4.2), constrained_layout=True)
    floor = 1e-12
    markers = dict(zip(time_wp, ("o-", "s-", "^-", "v-", "D-", "P-")))
    ax = axes[0]
    for m, pts in time_wp.items():
        if pts:
            line, = ax.loglog([p[2] for p in pts], [max(p[1], floor) for p in pts], markers[m],
                              label=m)
            for p in pts:       # label each point with its step control
                k, v = next(iter(p[0].items()))
                ax.annotate(f"{v:.0e}".replace("e-0", "e-"), (p[2], max(p[1], floor)),
                            textcoords="offset points", xytext=(4, 2), fontsize=6,
                            color=line.get_color())
    from matplotlib.ticker import LogLocator, NullFormatter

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
    slopes = {}
    for m, pts in total.items():
        if len(pts) >= 2:
            nn = [p[0] for p in pts]
            e = [max(p[1], floor) for p in pts]
            fit_pts = [(a, b) for a, b in zip(nn, e) if a <= cfg["n_ref"] // 4]
            slopes[m] = -_fit([a for a, _ in fit_pts], [b for _, b in fit_pts])
            ax.loglog(nn, e, markers.get(m, "o-"), label=f"{m}: slope {slopes[m]:.2f}")
    _plain_log_x(ax, cfg["ns"])
    ax.set_xlabel("N (segments)")
    ax.set_ylabel("relative total error of D")
    ax.set_title(f"Space + time error vs N\n(vs method_a, N = {cfg['n_ref']}, rtol 1e-10)",
                 fontsize=9)
    ax.legend(fontsize=7)
    if coll:
        ax = axes[2]
        ref = coll[-1][2]
        pts = coll[:-1]
        errs = [max(abs(p[2] / ref - 1.0), floor) for p in pts]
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
    return slopes


# ------------------------------------------------------------------------------- the section
#: accuracy targets of the collocation vs time-stepping comparison (relative error of <U>)
RACE_TARGETS = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7)
RACE_NS = (25, 50, 100, 200, 400)
RACE_RTOLS = (1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11)


def _periodic_state_race(ctx, cfg):
    r"""Cost of the periodic mean speed :math:`\langle U\rangle` to a given accuracy, by
    collocation (one periodic solve, build included) and by time-stepping to the periodic state
    (``method_a`` from a straight fibre, displacement over [1, 2]: after t = 1 the transient
    has decayed like :math:`e^{-\lambda_1 t}` far below round-off).  Errors against the finest
    collocation (spectral in N and order 2d - 1 = 5 in K: its own error is below 1e-10).
    The time-stepper runs on the grid ``RACE_NS`` x ``RACE_RTOLS`` and, per target, the
    cheapest run meeting it counts; the collocation takes the smallest size of the
    work-precision study meeting it.  Returns
    ``{"reference": U, "targets": [{target, collocation: {...}, time_stepper: {...}}]}``."""
    if "method_a" not in formulations():
        return None
    sizes = list(cfg["coll"]) + [cfg["coll_ref"]]
    coll = []
    for nn, k in sizes:
        r, _ = ctx.compute("periodic", {"case": CASE, "n": nn, "intervals": k, "degree": 3,
                                        "scheme": "radau"})
        if r is not None and r.get("status") == "converged":
            coll.append({"n": nn, "intervals": k, "speed": r["speed_magnitude"],
                         "wall_s": r.get("total_time_s", r["wall_time_s"])})
    if not coll or (coll[-1]["n"], coll[-1]["intervals"]) != tuple(cfg["coll_ref"]):
        return None
    ref = coll[-1]["speed"]
    grid = []                       # (N, rtol) grid of the time-stepper, all cached
    for nn in RACE_NS + (() if ctx.quick else (800,)):
        for rt in RACE_RTOLS:
            res, arr = ctx.compute("simulate", {"case": CASE, "method": "method_a", "n": nn,
                                                "t_end": 2.0, "window": [1.0, 2.0], "rtol": rt})
            if res.get("status") != 0 or arr is None:
                continue
            i1 = int(np.argmin(np.abs(arr["t"] - 1.0)))
            d = arr["X"][-1, 0] - arr["X"][i1, 0]
            grid.append({"n": nn, "rtol": rt, "steps": res.get("steps"), "wall_s": res["wall_time_s"],
                         "rel_error": abs(float(np.hypot(*d)) / ref - 1)})   # frame-independent
    targets = []
    for tgt in RACE_TARGETS:
        c = next(({**x, "rel_error": abs(x["speed"] / ref - 1)} for x in coll[:-1]
                  if abs(x["speed"] / ref - 1) <= tgt), None)
        # a point counts only if the next tighter rtol at the same N meets the target too
        # (time error resolved, not a lucky cancellation of time and space errors)
        meets = {(g["n"], RACE_RTOLS.index(g["rtol"])) for g in grid if g["rel_error"] <= tgt}
        ok = [g for g in grid if (g["n"], RACE_RTOLS.index(g["rtol"])) in meets
              and (g["n"], RACE_RTOLS.index(g["rtol"]) + 1) in meets]
        targets.append({"target": tgt, "collocation": c,
                        "time_stepper": min(ok, key=lambda g: g["wall_s"]) if ok else None})
    return {"reference": ref, "reference_size": list(cfg["coll_ref"]), "targets": targets}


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


@section(90, "performance")
def performance(ctx) -> str:
    title = "## Performance: benchmarks, cost per step, work-precision"
    out = [title, "", "### Committed benchmark baseline (pytest-benchmark)", ""]
    out += _bench_table(ctx)
    meths = formulations()
    if not meths:
        return "\n".join(out + ["", "**Not available yet:** no formulation registered."])

    # (b) scaling
    ns, data = _scaling(ctx)
    out += ["", "### Cost per time step vs N", ""]
    if data:
        slopes = _scaling_figure(ctx, data)
        rows = ["| method | step control | N | steps | wall (s) | ms / step |", "|---|---|---|---|---|---|"]
        for m, (t_end, step, rr) in data.items():
            for n, tps, steps, wall in rr:
                rows.append(f"| {m} | {_g(step)}, t in [0, {t_end:g}] | {n} | {steps} | "
                            f"{wall:.3g} | {tps * 1e3:.3g} |")
        for m, s in slopes.items():
            ctx.check(m, f"time per step vs N: fitted slope <= 1.2 (N = {ns})", s,
                      bool(math.isfinite(s) and s <= 1.2),
                      "O(N) banded solves; whole-solve wall / steps, case 6, noisy machine")
        out += [f"Case {CASE}, wall time of the whole solve (symbolic build and integrator "
                "set-up included) divided by the steps taken; fitted log-log slopes: "
                + ", ".join(f"{m} {s:.2f}" for m, s in slopes.items())
                + " (O(N) work per step means slope 1; a dense solve would give 3).",
                "", *rows, "", "![cost per step](figures/bench_scaling.png)"]
    else:
        out.append("**Not available:** the scaling runs failed.")

    # (c) work-precision
    cfg, time_wp, refs, total, d_conv, coll = _work_precision(ctx)
    T, w = cfg["t_end"], cfg["window"]
    slopes = _wp_figure(ctx, cfg, time_wp, total, d_conv, coll)
    out += ["", "### Work-precision on case 6", "",
            f"Quantity: observed displacement D = x0({w[1]:g}) - x0({w[0]:g}) from a straight start, "
            f"t in [0, {T:g}]. Left: the **time** error at fixed N = {cfg['n']}, each formulation "
            f"against its own converged solution at the same N (space error excluded: at fixed N it "
            "would dominate and hide the time error). Middle: the **total** error against "
            f"method_a at N = {cfg['n_ref']}, rtol 1e-10 (D = {_g(d_conv, 10)}), with step control "
            f"fine enough that the space error dominates (rtol {cfg['total_rtol']:g}, "
            f"dt {cfg['total_dt']:g}); slopes fitted over N <= {cfg['n_ref'] // 4} (the reference's "
            "own error is then <= 1/16 of a second-order method's). `method_b` is omitted there: "
            "it is the same spatial scheme as `method_b_bdf2`, and its backward-Euler time error at "
            "any affordable dt is as large as the space error.", "",
            f"| method | converged D at N = {cfg['n']} (time reference) | how |", "|---|---|---|",
            *[f"| {m} | {v:.10g} | {h} |" for m, (v, h) in refs.items()], "",
            "| method | step control | rel. time error | wall (s) | steps | Newton it. |",
            "|---|---|---|---|---|---|"]
    for m, pts in time_wp.items():
        for step, err, wall, steps, newt in pts:
            out.append(f"| {m} | {_g(step)} | {err:.2e} | {wall:.3g} | {steps} | {_g(newt)} |")
    # cost at a common accuracy: cheapest run reaching 1e-3 relative time error, per method
    target = 1e-3
    cheapest = {}
    for m, pts in time_wp.items():
        ok = [p for p in pts if p[1] <= target]
        if ok:
            cheapest[m] = min(ok, key=lambda p: p[2])
    if "method_a" in cheapest:
        base = cheapest["method_a"][2]
        out += ["", f"Cheapest run reaching {target:g} relative time error (N = {cfg['n']}), and "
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
    for m, s in slopes.items():
        p = meths[m].space_order
        ctx.check(m, f"total error of D vs N: fitted order (N <= {cfg['n_ref'] // 4}) within "
                  f"0.3 of declared {p:g}", s, bool(math.isfinite(s) and abs(s - p) <= 0.3),
                  f"case 6, window {list(w)}, vs method_a N={cfg['n_ref']}; errors "
                  + ", ".join(f"N={a}: {e:.2e}" for a, e, _, _ in total[m]))
    for m, pts in time_wp.items():
        if len(pts) >= 3 and "dt" in pts[0][0]:
            order = _fit([p[0]["dt"] for p in pts], [p[1] for p in pts])
            decl = meths[m].time_order
            if decl:
                ctx.check(m, f"time error of D vs dt at N = {cfg['n']}: fitted order within 0.3 "
                          f"of declared {decl:g}", order, bool(abs(order - decl) <= 0.3),
                          refs[m][1])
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
        if d_conv is not None:
            x = abs((w[1] - w[0]) * ref[2] / d_conv - 1.0)
            ctx.check("collocation vs method_a", f"(T2-T1) <U> vs D of method_a N={cfg['n_ref']}",
                      x, x <= 1e-3, "periodic regime: the window covers whole periods")
            out.append(f"\nCross-check: ({w[1]:g} - {w[0]:g}) x <U> = {(w[1] - w[0]) * ref[2]:.8g} "
                       f"vs D(method_a, N = {cfg['n_ref']}) = {d_conv:.8g}: relative {x:.1e}.")
    else:
        out += ["", "Collocation work-precision: **not available** (`rftbench.commands.periodic` "
                "not importable or its runs failed)."]
    race = _periodic_state_race(ctx, cfg)
    out += _race_table(race)
    out += ["", "![work-precision](figures/bench_work_precision.png)"]
    ctx.save_json("bench_work_precision.json", {
        "periodic_state_race": race,
        "config": {k: (list(v) if isinstance(v, tuple) else v) for k, v in cfg.items()},
        "time": {m: [{"step": s, "rel_error": e, "wall_s": wl, "steps": st, "newton": nw}
                     for s, e, wl, st, nw in pts] for m, pts in time_wp.items()},
        "time_reference": {m: {"value": v, "how": h} for m, (v, h) in refs.items()},
        "total": {m: [{"n": a, "rel_error": e, "wall_s": wl} for a, e, wl, _ in pts]
                  for m, pts in total.items()},
        "total_reference": d_conv, "total_slopes": slopes,
        "collocation": coll})
    return "\n".join(out)
