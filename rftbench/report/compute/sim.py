r"""Computations of the sections built on the time-steppers.

* ``swimmers`` (``subsec:swim_num``): cases 1-9 from a straight fibre over 50 time units; the
  centroid x-displacement :math:`\bar x(50)-\bar x(5)` (:func:`centroid_dx`: both ends in the
  periodic regime, at the same forcing phase) judged by the paper's qualitative criteria
  (:func:`swimmer_verdicts`).
* ``intterm`` (``fig:intterm``): the integrand :math:`g=(\kappa_0)_s(\kappa-\kappa_0)` of the
  swimming expression (``swim_speed1``) over the last period: odd about :math:`s=1/2` (case 1),
  period mean :math:`\approx0` (case 3), positive (case 6).
* ``table`` (``tab:comparison``): predicted :math:`\int_5^{10}U\,dt` and observed
  :math:`x_0(10)-x_0(5)` per formulation and N, Richardson-extrapolated in N with the declared
  space order where the observed order agrees with it (:func:`table_limit`); the verdicts compare the finest N of the default
  formulation with the printed digits.
* ``appendix`` (``app:num``): :math:`\|X_a-X_b\|` of Methods (a) and (b) at the final time, its
  order in N (the paper: :math:`O(1/N)`).

The fixed-step runs of the swimmers and the Table integrate :data:`COMPOSE_AFTER` periods and
compose the rest (``simulate(compose_after=)``, :mod:`rftbench.composition`); the Table
section verifies that against runs integrated in full (:func:`_composition_checks`).

Every simulation goes through the sweep store (``ctx.compute("simulate", params)``), so a rerun
recomputes only what changed.
"""
from __future__ import annotations

import math

import numpy as np

from ..context import cap_n, formulations, method_ns, parity_n
from ..paper import printed
from ..status import ok
from ...diagnostics import fit_order
from ..user_compute import convergence

#: the Table's cases, whose printed rows are claims ``table_case<c>_<kind>``
TABLE_CASES = ("6", "7", "8", "9")
TABLE_KINDS = (("predicted", "predicted_displacement_window"), ("observed", "displacement_window"))
SNAPSHOTS = 60        # about this many curves per swimmer snapshot panel


def sim(ctx, case, method, n, t_end, **kw):
    """``ctx.compute("simulate", ...)`` of one run; ``None`` options are left out."""
    params = {"case": case, "method": method, "n": n, "t_end": t_end}
    params.update({k: v for k, v in kw.items() if v is not None})
    return ctx.compute("simulate", params)


def _step_opts(method_cls, quick):
    """Step control per method: tolerance-driven where available, else a fixed dt."""
    if "rtol" in method_cls.step_modes:
        return {"rtol": 1e-7 if quick else 1e-9}
    return {"dt": 2e-4 if quick else 5e-5}


#: Fixed steps of the tension DAE in the long runs: BDF2 at a step whose time error is far
#: below its space error; backward Euler at the smallest affordable step, its time error stated
#: next to its numbers.
FIXED_DT = {"method_b_bdf2": 1e-3, "method_b": 2.5e-4}
#: the 50-unit runs: backward Euler at twice the Table's step
SWIM_DT = dict(FIXED_DT, method_b=5e-4)


#: the swimmers' and the Table's fixed-step runs integrate this many periods from the straight
#: start and compose the rest from the last period's rigid motion (:mod:`rftbench.composition`:
#: exact to round-off for a fixed step dividing the period; the shape after periods 1 and 2
#: already agrees to 3e-16, case 6, N = 100).  Tolerance-driven runs are integrated in full:
#: their per-period motion varies at their tolerance, and they are cheap (method_a, case 6,
#: N = 100, 50 units at rtol 1e-9: 1.5 s CPU).
COMPOSE_AFTER = 3


def step_options(meths, m, quick, table=FIXED_DT):
    """Step control of ``m`` in the long runs from the straight start (swimmers, Table, drift):
    the tables above for the built-in fixed-step methods; a tolerance where the method offers
    one; else the method's declared fine step (``Tuning.dt_swim`` for the long runs of
    :data:`SWIM_DT`, ``Tuning.dt_fine`` otherwise).  A fixed step comes with
    ``compose_after`` = :data:`COMPOSE_AFTER`."""
    if m in table:
        return {"dt": table[m], "compose_after": COMPOSE_AFTER}
    cls = meths[m]
    if "rtol" not in cls.step_modes:
        tun = cls.get_tuning()
        dt = tun.dt_swim if table is SWIM_DT else tun.dt_fine
        if dt:
            return {"dt": dt, "compose_after": COMPOSE_AFTER}
    return _step_opts(cls, quick)


def options_text(opts) -> str:
    return ", ".join(f"{k} = {v:g}" for k, v in opts.items())


def centroid_dx(arr, t1=5.0):
    """x-displacement of the centroid int X ds (trapezoid over the nodes) from ``t1`` to the
    last sample: both in the periodic regime (transients decay like exp(-lambda_1 t)) and, for
    integer times, at the same forcing phase, so the shape change does not enter."""
    X, t = arr["X"], arr["t"]
    cen = 0.5 * (X[:, 1:, 0] + X[:, :-1, 0]).mean(axis=1)
    i = int(np.argmin(np.abs(t - t1)))
    return float(cen[-1] - cen[i])


def swimmer_verdicts(d: dict) -> dict:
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


def table_limit(ns, qs, p) -> dict:
    r"""The N -> inf value of one Table column: ``qs`` at the doubling ladder ``ns`` of a
    formulation of declared space order ``p`` (``inf``: spectral).

    Rule (the codebase's convention, :func:`rftbench.report.user_compute.convergence`, also the
    benchmark references'): the observed order :math:`p_o=\log_2|q_{L-1}-q_{L-2}|/|q_L-q_{L-1}|`
    of the finest triple must lie within ``ORDER_BAND`` (0.5) of ``p``; only then is the
    Richardson value :math:`q_L+(q_L-q_{L-1})/(2^p-1)` a limit.  An observed order that
    contradicts ``p`` (or fewer than three levels: no order to check) means the levels are not in
    the asymptotic range, and an extrapolation with ``p`` would be a number without an error
    bound: no limit is given.  Spectral methods: the finest value is the limit (no Richardson).

    Returns
    -------
    dict
        ``limit`` (None without one), ``finest``, ``n_finest``, ``observed_order`` (nan if
        none), ``declared_order``, ``reason`` (why there is no limit, else None).
    """
    out = {"finest": qs[-1], "n_finest": ns[-1], "declared_order": float(p)}
    if math.isinf(p):
        return dict(out, limit=qs[-1], observed_order=float("nan"), reason=None)
    c = convergence(ns, qs, p)
    po = float("nan") if c["observed_order"] is None else float(c["observed_order"])
    if c["limit"] is not None and c["asymptotic"]:
        return dict(out, limit=float(c["limit"]), observed_order=po, reason=None)
    why = (f"observed order {po:.3g} contradicts p = {p:g}" if math.isfinite(po)
           else c["reason"] or "no observed order")
    return dict(out, limit=None, observed_order=po, reason=why)


# ------------------------------------------------------------------------------ swimmers
def compute_swimmers(ctx) -> dict:
    from ...cases import CASES

    meths = formulations()
    default = "method_a" if "method_a" in meths else (next(iter(meths), None))
    if default is None:
        return {"unavailable": True}
    n = 50 if ctx.quick else 100
    # every formulation in the full report; the quick report runs the default one only
    chosen = [default] if ctx.quick else [default] + [m for m in meths if m != default]
    cases = [str(i) for i in range(1, 10)]
    opts = {m: step_options(meths, m, ctx.quick, SWIM_DT) for m in chosen}
    # one pool for all the runs (not one per formulation: each pool spawns its workers, ~1 s
    # of imports each, and idles a core while its last run finishes)
    ctx.prefetch_points("simulate", [
        {"case": c, "method": m, "n": cap_n(meths[m], n), "t_end": 50.0,
         "samples_per_period": 20, **opts[m]} for m in chosen for c in cases])
    runs, disp = {}, {}
    table = {c: {"group": CASES[c].group} for c in cases}
    for m in chosen:
        for name in cases:
            res, arr = sim(ctx, name, m, cap_n(meths[m], n), 50.0, samples_per_period=20,
                           **opts[m])
            runs[(m, name)] = (res, arr)
            if arr is not None and ok(res):
                disp[(m, name)] = centroid_dx(arr)
            table[name][m] = {"dx": disp.get((m, name)), "status": res.get("status"),
                              "wall": res.get("wall_time_s")}
    # the paper's qualitative claims (x-displacement over [5, 50]); the verdicts use the
    # default formulation, every other formulation is checked against the same criteria
    for m in chosen:
        d = {c: disp[(m, c)] for c in cases if (m, c) in disp}
        meth = f"{m}, N={n}, {options_text(opts[m])}, 50 time units"
        for cid, (ours, holds, evidence) in swimmer_verdicts(d).items():
            if m == default:
                ctx.claim(cid, ours, meth, "reproduced" if holds else "differs", evidence)
            ctx.check(m, f"{cid} (subsec:swim_num): {evidence}", ours, holds, meth)
        if len(d) < len(cases):
            ctx.check(m, "cases 1-9 over 50 time units: every run succeeded", len(d), False, meth)
    ctx.save_json("swimmers.json", {f"{m}/case{c}": r[0] for (m, c), r in runs.items()})
    # the trajectories of the default formulation, every 10th sample (all arrays are in the
    # sweep store)
    ctx.save_npz("swimmers.npz", **{f"case{c}_{k}": r[1][k][::10] for (m, c), r in runs.items()
                                    if m == default and r[1] is not None for k in ("t", "X")})
    s = np.linspace(0, 1, 201)
    shapes = {}
    for c in cases:
        arr = runs[(default, c)][1]
        if arr is None:
            continue
        h = CASES[c].forcing.harmonics[0]
        X, t = arr["X"], arr["t"]
        idx = np.arange(0, t.size, max(1, t.size // SNAPSHOTS))
        shapes[c] = {"F1": h.A(s), "F2": -h.B(s), "X": X[idx], "phase": t[idx] / t[-1]}
    return {"default": default, "chosen": chosen, "n": n, "options": opts, "table": table,
            "s": s, "shapes": shapes}


# ------------------------------------------------------------------------------- intterm
def compute_intterm(ctx) -> dict:
    """fig:intterm: (kappa0)_s (kappa - kappa0) over the last period for cases 1, 3, 6."""
    from ...cases import get_case

    if "method_a" not in formulations():
        return {"unavailable": True}
    n = 50 if ctx.quick else 100
    opts = _step_opts(formulations()["method_a"], ctx.quick)
    panels, d = {}, {}
    for c in ("1", "3", "6"):
        res, arr = sim(ctx, c, "method_a", n, 50.0, samples_per_period=20, **opts)
        if arr is None or not ok(res):
            panels[c] = {"failed": res.get("message")}
            continue
        f = get_case(c).forcing
        t, s, kap = arr["t"], arr["s_kappa"], arr["kappa"]
        sel = np.nonzero(t >= t[-1] - 1.0 + 1e-9)[0]
        g = np.array([f.kappa0(s, t[i], 1) * (kap[i] - f.kappa0(s, t[i])) for i in sel])
        space_int = [np.trapezoid(gi, s) for gi in g]
        odd_defect = 0.0
        for gi in g:
            odd_defect = max(odd_defect, float(np.max(np.abs(gi + gi[::-1]))) / (np.max(np.abs(gi)) + 1e-300))
        tot = float(np.mean(space_int[:-1]))          # uniform samples over one period
        panels[c] = {"s": s, "g": g, "phase": (t[sel] - t[sel[0]]) / (t[sel[-1]] - t[sel[0]]),
                     "mean": tot}
        d[c] = (tot, odd_defect, np.max(np.abs(space_int)))
    meth = f"method_a, N={n}, last period of 50"
    if "1" in d:
        ctx.claim("intterm_case1", f"max |g(s) + g(1-s)| / max|g| = {d['1'][1]:.1e}", meth,
                  "reproduced" if d["1"][1] < 0.05 else "differs", "odd about s = 1/2 up to the grid")
    if "3" in d:
        ctx.claim("intterm_case3", f"period mean {d['3'][0]:.2e} vs max |int ds| {d['3'][2]:.2e}", meth,
                  "reproduced" if abs(d["3"][0]) < 0.1 * d["3"][2] else "differs")
    if "6" in d:
        ctx.claim("intterm_case6", f"period mean {d['6'][0]:.3g}", meth, "reproduced" if d["6"][0] > 0 else "differs")
    return {"n": n, "panels": panels}


# --------------------------------------------------------------------------------- table
#: the Table's N ladder of an algebraic formulation without an entry in :func:`table_plan`
TABLE_NS = {"quick": (25, 50, 100), "full": (50, 100, 200, 400)}


def table_plan(meths: dict, quick: bool) -> dict:
    """``{method: N ladder}`` of the Table section: every registered formulation in the full
    report (plugins too), the cheap ones and every plugin in the quick report.

    The adaptive tangent-angle methods are cheap at any N; the fixed-step tension DAE costs
    ~t/dt Newton solves of O(N) each (FIXED_DT).  A spectral formulation runs its own ladder
    within ``max_n`` (the finest value is the limit; case 8's basepoint displacement at rtol
    1e-8: -0.10191, -0.13967, -0.12156, -0.121510, -0.1215098 at N = 16, 24, 32, 40, 48:
    resolved from N = 40 on); any other formulation (a plugin) :data:`TABLE_NS` within its
    ``max_n``, at its declared steps (:func:`step_options`).
    """
    from ...formulations import PLUGINS

    if quick:
        plan = {"method_a": [25, 50, 100], "method_a_printed": [25, 50, 100]}
    else:
        plan = {"method_a": [50, 100, 200, 400], "method_a_printed": [50, 100, 200, 400],
                "method_b_bdf2": [50, 100, 200, 400], "method_b": [50, 100, 200],
                # IDAS at rtol 1e-9: 1.2-26 s per run at N = 50..400 (measured)
                "moreau": [50, 100, 200, 400], "moreau_links": [50, 100, 200, 400]}
    plan = {m: v for m, v in plan.items() if m in meths}
    ladder = (32, 40, 48) if quick else (32, 40, 48, 56, 64)
    for m, c in meths.items():
        if m in plan or (quick and not c.is_spectral() and m not in PLUGINS):
            continue
        plan[m] = ([n for n in ladder if n <= (c.max_n or ladder[-1])] if c.is_spectral() else
                   method_ns(c, TABLE_NS["quick" if quick else "full"], quick))
    return plan


def compute_table(ctx) -> dict:
    meths = formulations()
    if not meths:
        return {"unavailable": True}
    plan = table_plan(meths, ctx.quick)
    chosen = list(plan)
    opts = {m: step_options(meths, m, ctx.quick) for m in chosen}
    # one pool for all the runs, the composition checks' full runs first, then finest N first
    # (see compute_swimmers)
    ctx.prefetch_points("simulate", [
        _table_point(COMPOSE_CHECK_CASE, m, plan[m][0], _uncomposed(o))
        for m, o in opts.items() if "compose_after" in o] + sorted(
        (_table_point(c, m, n, opts[m]) for m in chosen for c in TABLE_CASES for n in plan[m]),
        key=lambda p: -p["n"]))
    rows, results, extrap, lasts = [], {}, {}, {}
    for case in TABLE_CASES:
        for m in chosen:
            vals = []
            for n in plan[m]:
                res, _ = sim(ctx, case, m, n, 10.0, window=[5.0, 10.0], **opts[m])
                results[(case, m, n)] = res
                p, o = res.get("predicted_displacement_window"), res.get("displacement_window")
                rows.append({"kind": "run", "case": case, "method": m, "n": n, "predicted": p,
                             "observed": o, "status": res.get("status")})
                if ok(res) and p is not None and o is not None:
                    vals.append((n, p, o))
            if len(vals) >= 2 and [v[0] for v in vals] == plan[m][-len(vals):]:
                order = float(meths[m].space_order)
                ns = [v[0] for v in vals]
                lasts[(case, m)] = {"predicted": [v[1] for v in vals],
                                    "observed": [v[2] for v in vals]}
                lim = {kind: table_limit(ns, lasts[(case, m)][kind], order)
                       for kind, _ in TABLE_KINDS}
                extrap[(case, m)] = {"n": ns, "declared_order": order, **{
                    f"{key}{kind}": lim[kind][src] for kind, _ in TABLE_KINDS
                    for key, src in (("", "limit"), ("fine_", "finest"),
                                     ("observed_order_", "observed_order"), ("reason_", "reason"))}}
                rows.append({"kind": "extrapolated", "case": case, "method": m,
                             "spectral": meths[m].is_spectral(), **extrap[(case, m)]})
        rows.append({"kind": "paper", "case": case,
                     **{kind: printed(f"table_case{case}_{kind}") for kind, _ in TABLE_KINDS}})
    # verdicts from the finest N of the default method, with the N-convergence as evidence
    ref, Ns = chosen[0], plan[chosen[0]]
    for case in TABLE_CASES:
        r = results.get((case, ref, Ns[-1]))
        r2 = results.get((case, ref, Ns[-2]))
        if not ok(r) or r.get("displacement_window") is None:
            continue
        spread = [abs(e[k] - extrap[(case, ref)][k]) for (c, m), e in extrap.items()
                  if c == case and m != ref and (case, ref) in extrap for k in ("predicted", "observed")
                  if e[k] is not None and extrap[(case, ref)][k] is not None]
        for kind, key in TABLE_KINDS:
            change = abs(r[key] - r2[key]) if r2 and r2.get(key) is not None else float("nan")
            ev = f"change from N={Ns[-2]}: {change:.1e}"
            if spread:
                ev += f"; other formulations extrapolated in N agree to {max(spread):.1e}"
            ctx.claim_number(f"table_case{case}_{kind}", float(r[key]), f"{ref}, N={Ns[-1]}", ev)
    # every formulation converges to the same limit: extrapolation in N must remove most of
    # the distance between its finest run and the reference limit (asymptotic convergence
    # to a common value, not to one another's errors); not for backward Euler, whose time
    # error at FIXED_DT is not removed by an extrapolation in N
    # (a column without a limit, table_limit: the reference's -> no comparison, listed in the
    # section; the formulation's own -> a failed row, its declared order contradicted)
    not_compared = []
    for (case, m), e in extrap.items():
        if m in (ref, "method_b") or (case, ref) not in extrap:
            continue
        for kind in ("predicted", "observed"):
            lim = extrap[(case, ref)][kind]
            if lim is None:
                not_compared.append(f"case {case} {kind}: {m} vs {ref} ({ref} has no limit: "
                                    f"{extrap[(case, ref)]['reason_' + kind]})")
                continue
            if e[kind] is None:
                ctx.check(m, f"case {case} {kind} window displacement: Richardson limit in N vs "
                          f"{ref}'s", float("nan"), False,
                          f"no limit at N = {e['n'][0]}..{e['n'][-1]}: {e['reason_' + kind]} "
                          "(levels not in the asymptotic range of the declared order)")
                continue
            before, after = abs(e["fine_" + kind] - lim), abs(e[kind] - lim)
            if meths[m].is_spectral():
                # estimates: the spectral last difference; the reference's extrapolation change
                own = abs(lasts[(case, m)][kind][-1] - lasts[(case, m)][kind][-2])
                est_ref = abs(extrap[(case, ref)][kind] - extrap[(case, ref)]["fine_" + kind])
                bound = max(3.0 * (own + est_ref), 1e-5)
                ctx.check(m, f"case {case} {kind} window displacement: finest N (spectral) vs "
                          f"{ref}'s Richardson limit", after, after <= bound,
                          f"N={e['n'][-1]} (no extrapolation) differs by {after:.2e}; required <= "
                          f"max(3 (own last difference {own:.1e} + {ref}'s extrapolation change "
                          f"{est_ref:.1e}), 1e-5) = {bound:.1e}")
                continue
            ctx.check(m, f"case {case} {kind} window displacement: Richardson limit in N vs "
                      f"{ref}'s", after, after <= 0.25 * before or after <= 1e-5,
                      f"finest N={e['n'][-1]} differs by {before:.2e}, extrapolated by {after:.2e} "
                      f"(pass: extrapolation removes >= 75 % of it, or <= 1e-5)")
    composition = _composition_checks(ctx, plan, opts)
    ctx.save_json("table_comparison.json", {"runs": list(results.values()),
                                            "extrapolated": {f"{c}/{m}": e for (c, m), e in extrap.items()},
                                            "not_compared": not_compared,
                                            "composition": composition})
    return {"chosen": chosen, "options": opts, "rows": rows, "not_compared": not_compared,
            "composition": composition}


#: a composed run against the same run integrated in full: the window displacements agree to
#: this (relative; measured 2e-14-4e-14 for method_b / method_b_bdf2, cases 6-8, N = 50-100,
#: and in the full report at 76c9210, case 8, N = 50: 7.2e-14 and 1.4e-13)
COMPOSE_RTOL = 1e-10
COMPOSE_CHECK_CASE = "8"


def _table_point(case, m, n, opts) -> dict:
    """The ``simulate`` parameters of one Table run."""
    return {"case": case, "method": m, "n": n, "t_end": 10.0, "window": [5.0, 10.0], **opts}


def _uncomposed(opts) -> dict:
    """Step options ``opts`` without ``compose_after``: the run integrated in full."""
    return {k: v for k, v in opts.items() if k != "compose_after"}


def _composition_checks(ctx, plan, opts) -> list:
    """Each composed formulation's coarsest-N Table run of :data:`COMPOSE_CHECK_CASE` again,
    integrated over all 10 units: the composition (:data:`COMPOSE_AFTER`) is verified, not
    assumed (a formulation that is not frame-indifferent, or whose period map is not
    autonomous, fails here)."""
    out = []
    for m, o in opts.items():
        if "compose_after" not in o:
            continue
        n = plan[m][0]
        full_opts = _uncomposed(o)
        comp, _ = sim(ctx, COMPOSE_CHECK_CASE, m, n, 10.0, window=[5.0, 10.0], **o)
        full, _ = sim(ctx, COMPOSE_CHECK_CASE, m, n, 10.0, window=[5.0, 10.0], **full_opts)
        meth = (f"case {COMPOSE_CHECK_CASE}, N = {n}, {options_text(full_opts)}: "
                f"{o['compose_after']} periods + composition against 10 units integrated")
        if not (ok(comp) and ok(full) and comp.get("composition") == "composed"):
            ctx.check(m, "composed run = the run integrated in full", float("nan"), False,
                      f"{meth}; composition: {comp.get('composition')}, statuses "
                      f"{comp.get('status')}/{full.get('status')}")
            continue
        rel = max(abs(comp[k] - full[k]) / abs(full[k])
                  for k in ("displacement_window", "predicted_displacement_window"))
        ctx.check(m, "composed run = the run integrated in full (window displacements)", rel,
                  rel <= COMPOSE_RTOL, f"{meth}; shape residual {comp['composition_residual']:.1e}"
                  f"; relative difference {rel:.1e} <= {COMPOSE_RTOL:g}; wall {comp['wall_time_s']:.3g}"
                  f" s against {full['wall_time_s']:.3g} s")
        out.append({"method": m, "n": n, "relative_difference": rel,
                    "residual": comp["composition_residual"], "wall_composed": comp["wall_time_s"],
                    "wall_full": full["wall_time_s"]})
    return out


# ------------------------------------------------------------------------------ appendix
APPENDIX_TESTS = (("semicircle", 0.004, "fig:comparison1-2", "appendix_semicircle_order"),
                  ("wave", 0.17, "fig:comparison3-4", "appendix_wave_order"))
#: overlay times and samples per period of the N = 100 overlays
OVERLAY = {"semicircle": ([0.0005, 0.001, 0.002, 0.003, 0.004], 2000),
           "wave": ([0.17, 0.30, 0.49, 0.64, 0.86, 1.00], 100)}
N_OVERLAY = 100
#: quick report: the fixed step of ``method_b_bdf2`` in the wave overlay (a figure only, no
#: check): at the test's dt 2e-4 its 5000 steps over t = 0..1 at N = 100 were the quick report's
#: most expensive run (8.5 s in the report at 932cf2d); at dt 1e-3 (:data:`FIXED_DT`, BDF2's
#: step of the long runs) the overlaid positions move by at most 1.8e-5 (N = 100, max over
#: the nodes and the six overlay times, measured), 2-4 % of the plotted distance between
#: X_a and X_b (4.5e-4..7.7e-4) and far below a pixel.  The full report keeps the test's dt.
OVERLAY_DT_QUICK = {("wave", "method_b_bdf2"): 1e-3}
#: further formulations held against ``method_a`` on the Appendix tests (adaptive, second
#: order; measured cost of N = 25..200 on both tests: ~1.7 s CPU per formulation)
APPENDIX_EXTRA = ("moreau", "moreau_links", "penalty")
APPENDIX_WINDOW = 0.15     # the order of ||X_a - X_m|| within this of min(declared orders)


def _order(Ns, err, ok_):
    if ok_.sum() < 3:
        return float("nan")
    return -fit_order(np.array(Ns)[ok_], np.array(err)[ok_])


def compute_appendix(ctx) -> dict:
    """fig:comparison1-4: Method (a) vs Method (b) on the Appendix tests."""
    meths = formulations()
    a, b = "method_a", ("method_b_bdf2" if "method_b_bdf2" in meths else "method_b")
    if a not in meths or b not in meths:
        return {"unavailable": True}
    Ns = [25, 50, 100] if ctx.quick else [25, 50, 100, 200]
    tests = []
    for case, t_end, label, cid in APPENDIX_TESTS:
        dt = 1e-5 if case == "semicircle" else (2e-4 if ctx.quick else 1e-4)
        linf, l2 = [], []
        extra = {m: [] for m in APPENDIX_EXTRA if m in meths}
        t_ov, spp = OVERLAY[case]
        dt_ov = OVERLAY_DT_QUICK.get((case, b), dt) if ctx.quick else dt

        def spp_of(n):
            """The overlay's sampling where the test run at N = ``n`` is the overlay's run (the
            same N and end time: the semicircle), so the store computes it once; the sampling
            does not change the steps, only which are returned."""
            return spp if n == N_OVERLAY and t_ov[-1] == t_end and dt_ov == dt else None

        def distance(m, n):
            """max node distance of ``m`` from ``a`` at N = ``n`` (nan if either failed)."""
            ra, xa = sim(ctx, case, a, n, t_end, rtol=1e-9, samples_per_period=spp_of(n))
            rm, xm = sim(ctx, case, m, n, t_end, rtol=1e-9)
            return (float(np.max(np.linalg.norm(xa["X"][-1] - xm["X"][-1], axis=1)))
                    if xa is not None and xm is not None and ok(ra) and ok(rm) else np.nan)

        for n in Ns:
            ra, xa = sim(ctx, case, a, n, t_end, rtol=1e-9, samples_per_period=spp_of(n))
            rb, xb = sim(ctx, case, b, n, t_end, dt=dt, samples_per_period=spp_of(n))
            for m in extra:
                extra[m].append(distance(m, parity_n(meths[m], n)))
            if xa is None or xb is None or not ok(ra) or not ok(rb):
                linf.append(np.nan); l2.append(np.nan)
                continue
            d = np.linalg.norm(xa["X"][-1] - xb["X"][-1], axis=1)
            linf.append(float(d.max())); l2.append(float(np.sqrt(np.mean(d**2))))
        others = {}
        for m, e in extra.items():
            p = min(meths[a].space_order, meths[m].space_order)
            ns_m = [parity_n(meths[m], n) for n in Ns]
            sl = _order(ns_m, e, np.isfinite(e))
            others[m] = {"linf": e, "slope": sl, "declared": p, "ns": ns_m}
            note = ""
            if ns_m != Ns:
                # the ladder's own N where they differ: the parity the order check avoids
                off = [(n, distance(m, n)) for n, nm in zip(Ns, ns_m) if n != nm]
                others[m]["off_parity"] = off
                note = ("; declared n_parity = " + repr(meths[m].n_parity) + " (its error "
                        "constant depends on the parity of N, class notes), so N = "
                        + ", ".join(f"{n} gives {v:.2e}" for n, v in off) + " off the fit")
            ctx.check(f"{a} vs {m}", f"{case}: order of ||X_a - X_m|| in N (declared {p:g})", sl,
                      bool(math.isfinite(sl) and abs(sl - p) <= APPENDIX_WINDOW),
                      f"both rtol 1e-9, max over the nodes at t = {t_end:g}, N = {ns_m}: "
                      + ", ".join(f"{v:.2e}" for v in e) + f"; window +-{APPENDIX_WINDOW}"
                      + note)
        finite = np.isfinite(linf)
        slope, slope2 = _order(Ns, linf, finite), _order(Ns, l2, finite)
        ctx.claim(cid, slope, f"{a} (rtol 1e-9) vs {b} (dt {dt:g}), N = {Ns}", "reproduced"
                  if abs(slope - 1.0) < 0.2 else "differs", f"L-inf slope {slope:.2f}, L2 slope {slope2:.2f}")
        ctx.check(f"{a} vs {b}", f"{case}: order of ||X_a - X_b|| in N", slope, abs(slope - 1.0) < 0.2,
                  "paper: O(1/N); both are first order in space at best (method_b) ")
        # overlays at N = 100
        ra, xa = sim(ctx, case, a, N_OVERLAY, t_ov[-1], rtol=1e-9, samples_per_period=spp)
        rb, xb = sim(ctx, case, b, N_OVERLAY, t_ov[-1], dt=dt_ov, samples_per_period=spp)
        overlay = None
        if xa is not None and xb is not None and ok(ra) and ok(rb):
            ia = [int(np.argmin(np.abs(xa["t"] - tt))) for tt in t_ov]
            ib = [int(np.argmin(np.abs(xb["t"] - tt))) for tt in t_ov]
            overlay = {"a": xa["X"][ia], "b": xb["X"][ib]}
        tests.append({"case": case, "t_end": t_end, "label": label, "linf": linf, "l2": l2,
                      "slope_linf": slope, "slope_l2": slope2, "overlay_times": t_ov,
                      "overlay_dt": dt_ov,
                      "overlay": overlay, "others": others})
    return {"a": a, "b": b, "Ns": Ns, "tests": tests}
