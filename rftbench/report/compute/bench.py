r"""Computation of the performance section: the committed benchmark baseline, cost per time step
against N, and work-precision of the formulations (and the collocation) on case 6.

* Cost per step: wall time of the whole solve / steps; the formulations do O(N) banded work
  per step, so the fitted log-log slope against N is about 1 (a dense solve would give 3).
* Work-precision: the quantity is the observed displacement D over a window.  The **time** error
  at fixed N is measured against each formulation's own converged run at that N (tight rtol, or
  Richardson in dt with the declared time order), so the space error does not hide it; the
  **total** error, with step control fine enough that the space error dominates, gives the space
  order.  Its reference is the converged collocation of the periodic orbit, :math:`(T_2-T_1)
  \langle U\rangle` at ``coll_ref`` (the window starts after the transient, which decays like
  :math:`e^{-\lambda_1t}`; :func:`total_reference`), and ``method_a`` at ``n_ref`` only when the
  collocation is unavailable: ``method_a``'s own error at N = 200 (quick: 1.0e-4 relative,
  measured) floored the total error of ``penalty`` from N = 50 on (its own: 4.8e-5, 8.1e-6 at
  N = 50, 100 against the collocation).
* Collocation vs time-stepping at equal accuracy: the cost of the periodic mean speed to a
  target accuracy by one periodic solve and by time-stepping to the periodic state.

Every simulation goes through the sweep store (``ctx.compute``), so wall times are those recorded
when a point was computed (a rerun that reuses the store shows the same numbers).  Wall times
are noisy; the gated quantities are slopes and work counters.
"""
from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np

from ...diagnostics import fit_order
from ..context import cap_n, formulations, method_ns, parity_n
from ..status import ok
from .verify import spectral

CASE = "6"
FLOOR = 1e-12          # relative errors are plotted and fitted no lower than this
TARGET = 1e-3          # the common accuracy of the cheapest-run table

#: extra_info keys not worth a table cell (long or redundant)
SKIP_INFO = {"case", "window", "reference_how", "reference", "config", "space_order",
             "time_order", "t_end", "scheme", "displacement", "problem", "solver",
             "mean_speed", "closed_form", "mean_speed_modal", "mean_speed_converged",
             "work_converged", "target_rel_error", "status", "return_status",
             "ipopt_return_status", "method", "time_per_step_s"}
INFO_CELLS = 12        # at most this many extra_info entries per benchmark row

#: accuracy targets of the collocation vs time-stepping comparison (relative error of <U>)
RACE_TARGETS = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7)
RACE_NS = (25, 50, 100, 200, 400)
RACE_RTOLS = (1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11)


def _params(method, n, t_end, window=None, **step) -> dict:
    """The ``simulate`` point of a case 6 run of this section: 10 samples per period (over
    t_end = 2 the output grid is then the same 101 points as at the default 50: at least 101
    samples), so the work-precision, cost-per-step and equal-accuracy studies, which ask for
    some of the same method_a runs, share one store point each."""
    params = {"case": CASE, "method": method, "n": n, "t_end": t_end, "samples_per_period": 10}
    if window is not None:
        params["window"] = list(window)
    params.update({k: v for k, v in step.items() if v is not None})
    return params


def _sim(ctx, method, n, t_end, window=None, **step):
    res, _ = ctx.compute("simulate", _params(method, n, t_end, window, **step))
    return res


# ------------------------------------------------------------------------ (a) baseline
def benchmark_files(root: Path | None = None) -> list[Path]:
    """Benchmark JSON files under ``reference/benchmarks`` (oldest first: by the numeric
    prefix pytest-benchmark gives saved runs, then modification time)."""
    roots = [root] if root is not None else [
        Path(__file__).resolve().parents[3] / "reference" / "benchmarks",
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


def _bench_name(b) -> str:
    name = b.get("fullname", b.get("name", "?")).split("::")
    return f"{Path(name[0]).stem}::{name[-1]}" if len(name) > 1 else name[0]


def compute_baseline(ctx) -> dict:
    """The committed pytest-benchmark baseline: per benchmark its newest saved run in the
    newest run's machine folder (a run may record a few benchmarks only: session 10's
    ``0004`` has 2 of the 85), with its timing statistics and work counters (``extra_info``
    without the redundant keys); the machine of the newest run, and the runs used."""
    files = benchmark_files()
    if not files:
        return {"missing": True}
    newest = files[-1]
    rows, runs, seen, head = [], [], set(), None
    for path in reversed([p for p in files if p.parent == newest.parent]):
        try:
            doc = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            ctx.check("benchmarks", "baseline JSON readable", str(path.name), False, str(exc))
            return {"unreadable": path.name, "error": str(exc)}
        head = head or doc
        new = [b for b in doc.get("benchmarks", []) if _bench_name(b) not in seen]
        if not new:
            continue
        ci = doc.get("commit_info", {})
        run = path.name.split("_")[0]
        runs.append({"file": path.as_posix().split("reference/benchmarks/")[-1], "run": run,
                     "count": len(new), "datetime": doc.get("datetime", "?"),
                     "commit": str(ci.get("id", "?"))[:12], "dirty": bool(ci.get("dirty"))})
        for b in new:
            seen.add(_bench_name(b))
            st = b.get("stats", {})
            info = {k: v for k, v in (b.get("extra_info") or {}).items() if k not in SKIP_INFO}
            rows.append({"name": _bench_name(b), "run": run, "mean": st.get("mean"),
                         "stddev": st.get("stddev"), "rounds": st.get("rounds", "—"),
                         "info": dict(list(info.items())[:INFO_CELLS])})
    mi = head.get("machine_info", {})
    cpu = mi.get("cpu", {}) if isinstance(mi.get("cpu"), dict) else {}
    ctx.check("benchmarks", "committed baseline present and readable", runs[0]["file"], True,
              f"{len(rows)} benchmarks from {len(runs)} saved runs")
    return {"file": runs[0]["file"], "count": len(rows), "runs": runs,
            "version": head.get("version", "?"), "cpu": cpu.get("brand_raw", mi.get("processor", "?")),
            "cpus": cpu.get("count", "?"), "system": mi.get("system", "?"), "release": mi.get("release", ""),
            "python": mi.get("python_version", "?"), "rows": rows}


# --------------------------------------------------------------------- (b) cost per step vs N
def _scaling(ctx):
    meths = formulations()
    ns = [50, 100, 200] if ctx.quick else [50, 100, 200, 400, 800]
    plans = []
    if "method_a" in meths:
        # with the window of the work-precision runs (which does not change the output grid:
        # its ends are grid points), so N = 50, 100, 200 are its runs at rtol 1e-8
        plans.append(("method_a", 2.0, {"rtol": 1e-8}, (1.0, 2.0)))
    if "method_b_bdf2" in meths:
        plans.append(("method_b_bdf2", 0.2, {"dt": 1e-3}, None))
    data = {}
    for m, t_end, step, window in plans:
        rows = []
        for n in ns:
            r = _sim(ctx, m, n, t_end, window, **step)
            if ok(r) and r.get("steps"):
                rows.append((n, r["wall_time_s"] / r["steps"], r["steps"], r["wall_time_s"]))
        if len(rows) >= 2:
            data[m] = (t_end, step, rows)
    slopes = {m: fit_order([r[0] for r in rows], [r[1] for r in rows], floor=0.0) for m, (_, _, rows) in data.items()}
    for m, s in slopes.items():
        ctx.check(m, f"time per step vs N: fitted slope <= 1.2 (N = {ns})", s,
                  bool(math.isfinite(s) and s <= 1.2),
                  "O(N) banded solves; whole-solve wall / steps, case 6, noisy machine")
    return {"ns": ns, "runs": data, "slopes": slopes}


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


def _time_reference(ctx, method, cfg, n):
    """Converged D of ``method``'s semi-discretisation at the fixed N (time error only)."""
    meths = formulations()
    cls = meths[method]
    T, w = cfg["t_end"], cfg["window"]
    if "rtol" in cls.step_modes:
        r = _sim(ctx, method, n, T, w, rtol=1e-10)
        return (r["displacement_window"], f"{method} rtol 1e-10") if ok(r) else (None, "failed")
    # fixed step: Richardson extrapolation with the declared order; method_b shares the
    # semi-discrete limit of method_b_bdf2 (same spatial scheme), whose extrapolation is sharper
    ref_m = "method_b_bdf2" if method == "method_b" and "method_b_bdf2" in meths else method
    p = meths[ref_m].time_order or 1.0
    h = cfg["ref_dt"]
    r1 = _sim(ctx, ref_m, n, T, w, dt=h)
    r2 = _sim(ctx, ref_m, n, T, w, dt=h / 2)
    if not (ok(r1) and ok(r2)):
        return None, "failed"
    d1, d2 = r1["displacement_window"], r2["displacement_window"]
    return d2 + (d2 - d1) / (2 ** p - 1), (f"Richardson {ref_m} dt {h:g}/{h / 2:g} "
                                          f"(order {p:g}; D(h) - D(h/2) = {d1 - d2:.1e})")


def total_reference(cfg, coll, d_method_a):
    r"""The reference D of the total-error study and its description: the collocation's
    :math:`(T_2-T_1)\langle U\rangle` at the reference size ``coll_ref`` when it converged
    (``coll``: :func:`_collocation_wp`; its change from the next smaller size, stated, is its
    error estimate), else ``method_a``'s D at
    ``n_ref`` (``d_method_a``; None if that failed too)."""
    w = cfg["window"]
    if coll:
        ref = coll[-1]
        est = abs(ref[2] / coll[-2][2] - 1.0) if len(coll) >= 2 else float("nan")
        return ((w[1] - w[0]) * ref[2],
                f"collocation N x K = {ref[0]} x {ref[1]}, (T2 - T1) <U> (relative change from "
                f"{coll[-2][0]} x {coll[-2][1]}: {est:.1e})" if len(coll) >= 2 else
                f"collocation N x K = {ref[0]} x {ref[1]}, (T2 - T1) <U>")
    if d_method_a is None:
        return None, "unavailable"
    return d_method_a, f"method_a N = {cfg['n_ref']}, rtol 1e-10 (collocation unavailable)"


def total_ladder(cls, ns, quick: bool) -> list:
    """The N ladder of formulation ``cls`` in the total-error study: ``ns`` within its limits
    (:func:`~rftbench.report.context.method_ns`), each N moved to the declared ``n_parity``
    (:func:`~rftbench.report.context.parity_n`: ``moreau``'s printed closure has a ~23x
    larger error constant at odd N, 3.1e-1 at N = 25 against 3.4e-3 at N = 50 in the full
    report at d6e0591, which failed its order fit); a spectral method: its declared ladder
    at half its increment (case 6's D over [1, 2] reaches the 50 rtol floor already at
    N = 20: errors vs N = 24 at rtol 1e-11 3.8e-3, 1.1e-6, 1.5e-8, 4.3e-10 at N = 8..20,
    leaving 3 measurable levels)."""
    ns_m = method_ns(cls, ns, quick)
    if cls.is_spectral():
        step_n = max((ns_m[1] - ns_m[0]) // 2, 1)
        return list(range(ns_m[0], ns_m[0] + step_n * len(ns_m), step_n))
    return [parity_n(cls, n) for n in ns_m]


def _work_precision(ctx, cfg, coll=None):
    meths = formulations()
    T, w = cfg["t_end"], cfg["window"]
    time_wp, refs = {}, {}
    for m, cls in meths.items():
        n = cap_n(cls, cfg["n"])             # a spectral method: its max_n
        d_ref, how = _time_reference(ctx, m, cfg, n)
        if d_ref is None:
            continue
        refs[m] = (d_ref, how)
        pts = []
        controls = ([{"rtol": r} for r in cfg["rtols"]] if "rtol" in cls.step_modes else
                    [{"dt": d} for d in cfg["dts"].get(m, [1e-2, 5e-3, 2.5e-3])])
        for step in controls:
            r = _sim(ctx, m, n, T, w, **step)
            if ok(r) and r.get("displacement_window") is not None:
                pts.append((step, abs(r["displacement_window"] / d_ref - 1.0),
                            r["wall_time_s"], r["steps"], r.get("newton_iterations")))
        time_wp[m] = pts
    # total (space + time) error vs N against the converged reference (total_reference)
    total, d_a, values = {}, None, {}
    if "method_a" in meths:
        rr = _sim(ctx, "method_a", cfg["n_ref"], T, w, rtol=1e-10)
        d_a = rr["displacement_window"] if ok(rr) else None
    d_conv, conv_how = total_reference(cfg, coll, d_a)
    if d_conv is not None:
        for m, cls in meths.items():
            if m == "method_b":
                continue          # same space scheme as method_b_bdf2; BE time error too costly
            step = ({"rtol": cfg["total_rtol"]} if "rtol" in cls.step_modes
                    else {"dt": cfg["total_dt"]})
            if cls.is_spectral() and cls.get_tuning().rtol_fine:
                # at total_rtol its space error is below the time floor from N = 12 on (case 6
                # errors 3.8e-3, 1.1e-6, 6.4e-8, 2.5e-9 at N = 8..20 vs a 3e-7 time error at
                # rtol 1e-8): no rate measurable; its declared fine tolerance instead
                step = {"rtol": cls.get_tuning().rtol_fine}
            pts, vals = [], []
            ns_m = total_ladder(cls, cfg["ns"], ctx.quick)
            for nn in ns_m:
                r = _sim(ctx, m, nn, T, w, **step)
                good = ok(r) and r.get("displacement_window") is not None
                vals.append(r["displacement_window"] if good else None)
                if good:
                    pts.append((nn, abs(r["displacement_window"] / d_conv - 1.0),
                                r["wall_time_s"], step))
            total[m] = pts
            values[m] = (ns_m, vals, step)
    return time_wp, refs, total, (d_conv, conv_how, d_a), values


def _collocation(ctx, cfg, race: bool):
    """The collocation sizes ``cfg["coll"]`` and the reference ``cfg["coll_ref"]`` of case 6
    (``None`` unless the reference converged).  ``race``: the entries of the equal-accuracy
    comparison (speed magnitude, wall including the build); else of the work-precision
    study (mean speed, solve wall, iterations)."""
    out = []
    for nn, k in list(cfg["coll"]) + [cfg["coll_ref"]]:
        r, _ = ctx.compute("periodic", {"case": CASE, "n": nn, "intervals": k, "degree": 3,
                                        "scheme": "radau"})
        if not ok(r):
            continue
        out.append({"n": nn, "intervals": k, "speed": r["speed_magnitude"],
                    "wall_s": r.get("total_time_s", r["wall_time_s"])} if race else
                   (nn, k, r["mean_speed"], r["wall_time_s"], r["iterations"]))
    last = out[-1] if out else None
    if last is None or ((last["n"], last["intervals"]) if race else last[:2]) != tuple(cfg["coll_ref"]):
        return None
    return out


def _collocation_wp(ctx, cfg):
    return _collocation(ctx, cfg, race=False)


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
    coll = _collocation(ctx, cfg, race=True)
    if coll is None:
        return None
    ref = coll[-1]["speed"]
    grid = []                       # (N, rtol) grid of the time-stepper, all cached
    for nn in RACE_NS + (() if ctx.quick else (800,)):
        for rt in RACE_RTOLS:
            res, arr = ctx.compute("simulate", _params("method_a", nn, 2.0, (1.0, 2.0), rtol=rt))
            if not ok(res) or arr is None:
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
        good = [g for g in grid if (g["n"], RACE_RTOLS.index(g["rtol"])) in meets
                and (g["n"], RACE_RTOLS.index(g["rtol"]) + 1) in meets]
        targets.append({"target": tgt, "collocation": c,
                        "time_stepper": min(good, key=lambda g: g["wall_s"]) if good else None})
    return {"reference": ref, "reference_size": list(cfg["coll_ref"]), "targets": targets}


def _total_slopes(cfg, total) -> dict:
    """Fitted orders of the total error in N over N <= n_ref / 4 (errors floored at FLOOR)."""
    slopes = {}
    for m, pts in total.items():
        if len(pts) >= 2:
            fit_pts = [(p[0], max(p[1], FLOOR)) for p in pts if p[0] <= cfg["n_ref"] // 4]
            slopes[m] = -fit_order([a for a, _ in fit_pts], [b for _, b in fit_pts], floor=0.0)
    return slopes


def compute_performance(ctx) -> dict:
    baseline = compute_baseline(ctx)
    meths = formulations()
    if not meths:
        return {"baseline": baseline, "unavailable": True}
    scaling = _scaling(ctx)
    cfg = _wp_config(ctx.quick)
    w = cfg["window"]
    coll = _collocation_wp(ctx, cfg)
    time_wp, refs, total, (d_conv, conv_how, d_a), values = _work_precision(ctx, cfg, coll)
    spectral_total = {m: total.pop(m) for m in list(total) if meths[m].is_spectral()}
    slopes = _total_slopes(cfg, total)
    for m in spectral_total:      # no algebraic order: geometric convergence in N
        ns_m, vals, step = values[m]
        # floor: 3x the time error measured at this rtol in the time study (N = its cfg n)
        rt = step.get("rtol", 1e-10)
        te = [p[1] for p in time_wp.get(m, []) if p[0].get("rtol") == rt]
        floor = 3.0 * te[0] * abs(refs[m][0]) if te else None
        spectral(ctx, m, f"case 6 D over {list(w)} (work-precision total error)", ns_m, vals,
                 rt, floor=floor)
    total.update(spectral_total)
    # cost at a common accuracy: cheapest run reaching TARGET relative time error, per method
    cheapest = {}
    for m, pts in time_wp.items():
        reached = [p for p in pts if p[1] <= TARGET]
        if reached:
            cheapest[m] = min(reached, key=lambda p: p[2])
    for m, s in slopes.items():
        p = meths[m].space_order
        ctx.check(m, f"total error of D vs N: fitted order (N <= {cfg['n_ref'] // 4}) within "
                  f"0.3 of declared {p:g}", s, bool(math.isfinite(s) and abs(s - p) <= 0.3),
                  f"case 6, window {list(w)}, vs {conv_how}; errors "
                  + ", ".join(f"N={a}: {e:.2e}" for a, e, _, _ in total[m]))
    time_orders = {}
    for m, pts in time_wp.items():
        if len(pts) >= 3 and "dt" in pts[0][0]:
            order = fit_order([p[0]["dt"] for p in pts], [p[1] for p in pts], floor=0.0)
            decl = meths[m].time_order
            if decl:
                ctx.check(m, f"time error of D vs dt at N = {cfg['n']}: fitted order within 0.3 "
                          f"of declared {decl:g}", order, bool(abs(order - decl) <= 0.3),
                          refs[m][1])
                time_orders[m] = (order, decl)
    cross = None
    if coll and d_a is not None:
        ref = coll[-1]
        cross = abs((w[1] - w[0]) * ref[2] / d_a - 1.0)
        ctx.check("collocation vs method_a", f"(T2-T1) <U> vs D of method_a N={cfg['n_ref']}",
                  cross, cross <= 1e-3, "periodic regime: the window covers whole periods")
    race = _periodic_state_race(ctx, cfg)
    ctx.save_json("bench_work_precision.json", {
        "periodic_state_race": race,
        "config": {k: (list(v) if isinstance(v, tuple) else v) for k, v in cfg.items()},
        "time": {m: [{"step": s, "rel_error": e, "wall_s": wl, "steps": st, "newton": nw}
                     for s, e, wl, st, nw in pts] for m, pts in time_wp.items()},
        "time_reference": {m: {"value": v, "how": h} for m, (v, h) in refs.items()},
        "total": {m: [{"n": a, "rel_error": e, "wall_s": wl} for a, e, wl, _ in pts]
                  for m, pts in total.items()},
        "total_reference": d_conv, "total_reference_how": conv_how,
        "method_a_n_ref": d_a, "total_slopes": slopes,
        "collocation": coll})
    return {"baseline": baseline, "scaling": scaling, "config": cfg, "time": time_wp,
            "time_reference": refs, "total": total, "total_reference": d_conv,
            "total_reference_how": conv_how, "method_a_n_ref": d_a,
            "total_slopes": slopes, "cheapest": cheapest, "time_orders": time_orders,
            "collocation": coll, "collocation_vs_method_a": cross, "race": race}
