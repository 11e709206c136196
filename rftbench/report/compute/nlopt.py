r"""Computation of the nonlinear optimal forcing section (beyond the paper; :mod:`rftbench.optimize`).

Maximise the leftward mean speed of the periodic orbit over the coefficients
:math:`a_k, b_k` (:math:`k\le k_{max}`) subject to :math:`\sum a^2=\sum b^2=A^2` (the norm-only
analogue of eq. ``optimization2``, whose linear optimum is case 8), continued in A from the
linear optimum and every step re-verified by the time-stepper ``method_a`` from a straight
fibre.  What the section measures is the nonlinear departure
:math:`d(A)=1-U_{opt}/(A^2U_{lin})`, which is :math:`O(A^2)`; a verification or a resolution
change counts only if it resolves that departure (``VERIFY_FRACTION``), and a verification
only if it also meets the API's ``verify_rtol`` (one rule with the run's status).  Results come from the
``optimize`` runner through the sweep store (``ctx.compute``).
"""
from __future__ import annotations

import math

import numpy as np

from ..status import ok, solved

K_MAX = 6
#: (N, K) of the collocation: quick mode runs the coarse grid only; the full report runs the
#: fine grid and shows the change against the coarse one (the quick report's point, cached in
#: the store).
COARSE, FINE = (16, 16), (32, 32)
#: Target amplitude of the continuation per grid (the coarse grid stops where its steps stay
#: on physical orbits, W > 0).  In the full report the coarse grid is the resolution reference;
#: its step at A = 2 fails its verification (3.1e-3 relative against verify_rtol 1e-3: N = K = 16
#: does not resolve it; N = K = 32 does, 8.5e-5), which the table and the resolution check
#: state (:func:`coarse_step_text`).
A_MAX = {COARSE: 2.0, FINE: 3.0}
#: Quick mode's target on the coarse grid: the largest continuation amplitude it resolves
#: (measured at N = K = 16: the time-stepper within 2.5e-5, 1.1e-4, 4.7e-4 of the speed at
#: A = 0.25, 0.5, 1; 3.1e-3 at A = 2), so that quick mode checks what its grid can deliver.
A_QUICK = 1.0
#: "Time-stepper speed = optimised speed" must resolve what the section measures, the
#: nonlinear departure d(A) = 1 - U_opt / (A^2 U_lin): the relative difference must be below
#: VERIFY_FRACTION * |d(A)|.
VERIFY_FRACTION = 0.1


def verify_tolerance(departure: float, verify_rtol: float | None) -> tuple[float, str]:
    r"""Tolerance of :math:`|U_{ts}-U_{opt}|/|U_{opt}|` for one step, and how it was set.

    One rule with :func:`rftbench.api.optimal_forcing`'s status: the smaller of the API's
    ``verify_rtol`` (what a step must meet to be labelled an optimum) and ``VERIFY_FRACTION``
    :math:`\times|d(A)|` (the verification resolves the departure the section measures), so a
    row that passes is a step the API accepts.  ``verify_rtol = None`` (a run stored before
    the API had one): the fraction alone."""
    frac = VERIFY_FRACTION * departure
    text = f"{VERIFY_FRACTION:g} x the nonlinear departure |1 - U_opt/(A^2 U_lin)| = {departure:.2g}"
    if verify_rtol is None:
        return frac, text
    return min(verify_rtol, frac), f"min(the API's verify_rtol {verify_rtol:g}, {text})"


def window_text(steps) -> str:
    """The verification's averaging window as recorded by :func:`rftbench.api.optimal_forcing`
    (``verify_window`` of the first verified step; runs stored before it was recorded used
    [2, 4])."""
    w = next((s["verify_window"] for s in steps if s.get("verify_window")), None)
    return "[2, 4]" if w is None else f"[{w[0]:.4g}, {w[1]:.4g}]"


def _point(n, K, amplitude=None) -> dict:
    return {"n": n, "intervals": K, "degree": 3, "k_max": K_MAX,
            "amplitude": A_MAX[n, K] if amplitude is None else amplitude, "constraint": "norm",
            "first": 0.25, "ratio": 2.0, "max_iter": 300, "verify": True, "verify_n": 128}


def small_amplitude_exponent(steps) -> tuple[float, list]:
    r"""Exponent :math:`p` of the departure :math:`d(A)=1-\bar U/(A^2U^{lin})\sim A^p` between
    the two smallest converged amplitudes (``nan`` if fewer than two)."""
    st = [s for s in steps if ok(s)][:2]
    d = [1 - s["mean_speed"] / s["linear_mean_speed"] for s in st]
    if len(d) < 2 or d[0] <= 0 or d[1] <= 0:
        return math.nan, d
    return math.log(d[1] / d[0]) / math.log(st[1]["amplitude"] / st[0]["amplitude"]), d


def _checks(ctx, res, ref, label) -> None:
    """Verification-matrix rows of one continuation ``res`` and, if ``ref`` (a coarser grid)
    is given, the resolution change; the verification's tolerance by :func:`verify_tolerance`,
    the resolution change relative to the nonlinear departure (``VERIFY_FRACTION``)."""
    steps = res["steps"]
    # the run's status is rftbench.api's: the solver converged at every step *and* the time-stepper
    # agrees within verify_rtol; its message says which of the two failed
    ctx.check("nonlinear optimum", f"{label}: continuation to A = {res['amplitude']:g} converged "
              "and verified", res["solver_status"], ok(res),
              "every step Newton_KKT_Converged (or IPOPT Solve_Succeeded/Solved_To_Acceptable_Level) with scaled constraint "
              "violation <= 1e-9 and the time-stepper within verify_rtol"
              + ("" if ok(res) else f"; here: {res.get('message', res['solver_status'])}"))
    for s in steps:
        if not solved(s):
            continue            # the solver failed: no optimum to check (a disagreeing one is shown)
        tag = f"{label}, A = {s['amplitude']:.4g}"
        rd = s.get("verified_relative_difference")
        if rd is not None:
            dep = abs(1.0 - s["mean_speed"] / s["linear_mean_speed"])
            tol, why = verify_tolerance(dep, s.get("verify_rtol", res.get("verify_rtol")))
            ctx.check("nonlinear optimum vs method_a", f"{tag}: |U_ts - U_opt| / |U_opt|", rd, rd <= tol,
                      f"U_ts: method_a from straight, window {window_text([s])}, N = 128, 64, Richardson (order 2); "
                      f"tol {tol:.2g} = {why}")
        ctx.check("nonlinear optimum", f"{tag}: energy identity W > 0", s["work_per_period"], s["work_per_period"] > 0,
                  "on a periodic orbit W = dissipation >= 0")
        gain = s["mean_speed"] - s["nonlinear_speed_of_linear_optimum"]
        ctx.check("nonlinear optimum", f"{tag}: U_opt <= U(linear optimum forcing)", gain,
                  gain <= 1e-9 * abs(s["mean_speed"]), "the scaled linear optimum is feasible")
    p, d = small_amplitude_exponent(steps)
    ctx.check("nonlinear optimum", f"{label}: exponent of 1 - U_opt/(A^2 U_lin) at the two smallest A", p,
              abs(p - 2) <= 0.3, f"O(A^2) departure from the linear optimum; d = {', '.join(f'{x:.3g}' for x in d)}")
    if ref is not None:
        pairs = [(s, r) for s, r in zip(steps, ref["steps"]) if ok(s) and ok(r)]
        q = [abs(s["mean_speed"] - r["mean_speed"]) / abs(s["mean_speed"])
             / abs(1.0 - s["mean_speed"] / s["linear_mean_speed"]) for s, r in pairs]
        worst = max(q, default=math.nan)
        left = "; ".join(f"A = {s['amplitude']:.4g}: {coarse_step_text(r)}"
                         for s, r in zip(steps, ref["steps"]) if ok(s) and not ok(r))
        ctx.check("nonlinear optimum", f"{label}: relative change of U_opt vs N = {ref['n']}, "
                  f"K = {ref['intervals']}, in units of the nonlinear departure", worst,
                  bool(q) and worst <= VERIFY_FRACTION,
                  f"max over the {len(pairs)} amplitudes where both grids' steps succeeded; required <= "
                  f"{VERIFY_FRACTION:g} (the coarse grid resolves the departure from the linear optimum)"
                  + (f"; not compared: {left}" if left else ""))


def coarse_step_text(r) -> str:
    """Why a step of the coarse (reference) grid is not compared: not run, its solver failed,
    or its time-stepper verification disagrees (with the measured difference)."""
    if r.get("not_run"):
        return f"not run ({r['message']})"
    rd, tol = r.get("verified_relative_difference"), r.get("verify_rtol")
    if solved(r) and rd is not None:
        return (f"{r['status']}: its time-stepper differs by {rd:.2g} relative"
                + (f" (> verify_rtol {tol:g}): that grid does not resolve it" if tol else ""))
    return f"{r.get('status')}: {r.get('return_status') or r.get('message') or 'solver failed'}"


#: |U_reduced - U_ipopt| / |U| allowed between the two solvers at every common step: 10 x the
#: IPOPT ``tol`` of the continuation (1e-7, objective scaled by the linear optimum's speed;
#: the reduced Newton-KKT stops at KKT errors ~1e-13).  Measured here: 1.6e-9 on N = K = 16
#: (to A = 1 and to A = 2), 4.2e-8 on N = K = 32 to A = 3; with IPOPT at tol 1e-9, 3e-15 -
#: 1e-13 (tests/verification/test_optimize_reduced.py).
SOLVER_RTOL = 1e-6


def _solver_check(ctx, res, alt, label) -> dict:
    """Verification-matrix row: the run (its steps' ``solver``) against the same continuation
    by IPOPT (``alt``), step by step; returns the comparison for the text."""
    by_A = {round(s["amplitude"], 12): s for s in alt.get("steps", [])}
    pairs = [(s, by_A.get(round(s["amplitude"], 12))) for s in res["steps"]]
    both = [(s, r) for s, r in pairs if r is not None and solved(s) and solved(r)]
    diff = [abs(s["mean_speed"] - r["mean_speed"]) / abs(r["mean_speed"]) for s, r in both]
    worst = max(diff, default=math.nan)
    used = sorted({str(s.get("solver")) for s in res["steps"]})
    its = (sum(s["iterations"] for s, _ in both), sum(r["iterations"] for _, r in both))
    passed = bool(both) and len(both) == len(pairs) and worst <= SOLVER_RTOL
    ctx.check("nonlinear optimum", f"{label}: the same continuation by IPOPT on the full NLP, "
              "max |U - U_ipopt| / |U| over the steps", worst, passed,
              f"run's solver {'/'.join(used)}; {len(both)} of {len(pairs)} steps converged in both; "
              f"iterations {its[0]} (run) vs {its[1]} (IPOPT); required <= {SOLVER_RTOL:g} (10 x IPOPT's tol)")
    return {"worst": worst, "steps": len(pairs), "both": len(both), "solvers": used,
            "iterations": list(its), "label": label}


def _coefficients(res, last) -> dict:
    """The last converged step's coefficients / A, time-shifted onto the linear optimum's."""
    from ...optimize import shifted_onto

    c = np.concatenate([last["a"], last["b"]])
    cl = np.concatenate([res["linear_a"], res["linear_b"]]) * (last["amplitude"] / res["amplitude"])
    ca = shifted_onto(c, cl) / last["amplitude"]
    return {"amplitude": last["amplitude"], "k_max": len(last["a"]), "nonlinear": ca,
            "linear": cl / last["amplitude"]}


def compute_nonlinear_optimum(ctx) -> dict:
    try:
        from ... import optimize  # noqa: F401
    except ImportError:
        return {"unavailable": "the nonlinear optimiser has not landed"}
    grids = [COARSE] if ctx.quick else [FINE, COARSE]
    n, K = grids[0]
    points = {g: _point(*g, A_QUICK if ctx.quick else None) for g in grids}
    alt_point = dict(points[COARSE], solver="ipopt", verify=False)
    if not ctx.quick:
        # every optimisation of the section (below, compute_work_optimum, _sweep_rows) in one
        # pool, so that the section's runs are side by side from its start
        ctx.prefetch_points("optimize", [points[g] for g in grids] + [
            work_point(m, work=W_TARGET[False]) for m in reversed(W_LADDER[False])]
            + [p for name in SWEEPS for p in _sweep_points(name)] + [alt_point]
            + [paper_point(n, m) for n, m in PAPER_POINTS])
    res = ctx.compute("optimize", points[grids[0]])[0]
    ref = ctx.compute("optimize", points[grids[1]])[0] if len(grids) > 1 else None
    for r in (res, ref):
        if r is not None and "steps" not in r:
            return {"failed": r.get("message")}
    ref_by_A = {} if ref is None else {round(s["amplitude"], 12): s for s in ref["steps"]}
    absent = {"status": "failed", "not_run": True, "message": f"the N = {COARSE[0]}, K = {COARSE[1]} "
              f"continuation ends at A = {A_MAX[COARSE]:g}"}
    ref_steps = [ref_by_A.get(round(s["amplitude"], 12), absent) for s in res["steps"]]
    _checks(ctx, res, None if ref is None else {"n": ref["n"], "intervals": ref["intervals"], "steps": ref_steps},
            f"norm, N = {n}, K = {K}")
    # the coarse grid's continuation again by IPOPT on the full NLP: another algorithm for the
    # same discrete problem (the runs above use the default solver, reduced Newton-KKT).  On the
    # coarse grid in both modes: on N = K = 32 the IPOPT continuation to A = 3 cost 60 s (the
    # reduced one, verification included, 32 s)
    coarse = res if ref is None else ref
    alt = ctx.compute("optimize", alt_point)[0]
    solvers = _solver_check(ctx, coarse, alt, f"norm, N = {COARSE[0]}, K = {COARSE[1]}")
    ctx.save_json("nonlinear_optimum.json", {"norm": res, "norm_coarser_grid": ref, "norm_ipopt": alt})
    conv = [s for s in res["steps"] if ok(s)]
    work = compute_work_optimum(ctx)
    ctx.save_json("nonlinear_optimum_work.json", work)
    return {"work": work, "grids": grids, "result": res, "solvers": solvers,
            "reference_steps": ref_steps if ref is not None else None,
            "converged": conv, "coefficients": _coefficients(res, conv[-1]) if conv else None}


# ------------------------------------------------------------------ the work-constrained optimum
#: The nonlinear analogue of eq. ``optimization`` (maximise the speed at fixed work per period):
#: m_max = 1 (the paper's m_max = 3 optimum forces m = 1 only; the optimiser's m_max = 3 at
#: W* = 1.6e-3, k_max = 6, puts 1.8e-3 of the coefficient norm in m = 3 and is 2e-3 of the
#: departure faster: :mod:`rftbench.optimize` notes) and k_max = W_K_MAX (the paper's 10 puts
#: the optimum on psi_8..psi_10 at A = 5.6 and needs N >= 48: N = K = 32 is 4.7 % off the
#: time-stepper, measured in the same notes; beyond the ladder this report can afford).
W_K_MAX = 6
#: Work per period W* of the ladder per mode (quick, full): the linear optimum's amplitude is
#: 0.99 (steps A = 0.25, 0.5, 0.99) and 1.98 (A = 0.25, 0.5, 1, 1.98).
W_TARGET = {True: 4e-4, False: 1.6e-3}
#: N = K of the grid ladder per mode (quick: two grids; full: four).  N = 20 does not resolve
#: the optimum at A = 1 (measured: its time-stepper differs by 3e-3): it is shown flagged.
#: N = K = 16 is left out: at W = 1.6e-3 its optimum is the grid's (time-stepper 0.33 %, 1.4 %,
#: 7.7 % off at A = 0.25, 0.5, 1) and its step A = 2 fails (reduced Newton-KKT: orbit re-solve
#: diverges; IPOPT: iteration limit).
#: Quick mode checks the departure on N = K = 32: at W = 4e-4 (A = 0.99) N = K = 24 is
#: 2.5e-3 of the departure off N = K = 32 (|U_24 - U_32| = 9.8e-9), above DEPARTURE_FRACTION.
W_LADDER = {True: (24, 32), False: (20, 24, 28, 32)}
#: Quick mode: one continuation step (from the linear optimum at A = 0.99), verified at
#: N = 512, 256 as in full mode (measured at N = K = 32: |U_ts - U_opt| = 8.4e-5 of the
#: departure; at N = 256, 128 the time-stepper's own error made it 9.5e-4; 9.3 s CPU for the
#: whole point).  The full-mode continuation (four steps from A = 0.25) cost 114 s under load.
W_QUICK = {"first": 1.0, "verify_n": 512}
#: Segments of the time-stepper verification (and half of it, Richardson).
W_VERIFY_N = 512
#: The verification and the last grid change must resolve the nonlinear departure
#: |U_opt - U_lin| to this fraction.  Measured (full ladder, W = 1.6e-3, N = K = 32,
#: verification at N = 512, 256, IDA rtol 1e-11): 2.5e-5, 4.8e-4, 8e-5, 2.1e-4 at A = 0.25, 0.5,
#: 1, 1.98 (departure 2.4e-4 ... 1.4e-2 of U); with IDA rtol 1e-9 the time-stepper's noise was
#: ~1e-2 of the departure at A <= 0.5.
DEPARTURE_FRACTION = 1e-3
#: Built-in sweeps of the optimal stroke (rftbench/data/*.toml; full mode only).
SWEEPS = ("nlopt_work", "nlopt_gamma", "nlopt_amplitude")


#: The paper's sizes of eq. ``optimization`` (k_max = 10, m_max = 3) against m_max = 1, at the
#: ladder's work target (the linear optimum's amplitude 5.56), full mode only: (N = K, m_max)
#: per point, each one direct step from the linear optimum (``first`` above the amplitude).
#: Measured (session 13, reduced Newton-KKT, verification at N = 512, 256): N = K = 32 does not
#: resolve k_max = 10 (m_max = 1: converged, 4.7 % off its time-stepper; m_max = 3: 337 s, 355
#: iterations, no convergence, 2.4 % of the norm in m = 3 against 0.37 % on N = 64: it exploits
#: the grid, so it is not run here); N = K = 48 and 64 resolve it (grid change 9e-4 of the
#: departure, time-stepper on 64 4.9e-5 of it); the m = 3 share 0.37 %, m = 2 ~1e-6 (symmetry),
#: gain 1.8e-4 of U, which the time-stepper reproduces.  ~65 s of CPU for the four points.
PAPER_K_MAX, PAPER_M_MAX = 10, 3
PAPER_POINTS = ((32, 1), (48, 1), (48, PAPER_M_MAX), (64, PAPER_M_MAX))


def paper_point(n: int, m_max: int) -> dict:
    """The ``optimize`` parameters of one :data:`PAPER_POINTS` point."""
    return work_point(n, k_max=PAPER_K_MAX, m_max=m_max, first=10.0)


def work_point(n: int, **kw) -> dict:
    """Parameters of the ``optimize`` runner for the work-constrained ladder at N = K = ``n``."""
    return {"n": n, "intervals": n, "degree": 3, "k_max": W_K_MAX, "amplitude": None,
            "constraint": "work", "work": W_TARGET[False], "first": 0.25, "ratio": 2.0, "max_iter": 300,
            "verify": True, "verify_n": W_VERIFY_N, **kw}


def departure(s) -> float:
    r"""The nonlinear departure :math:`|U_{opt}-U_{lin}|` of one step (``U_lin``: the linear
    optimum at the same constraint)."""
    return abs(s["mean_speed"] - s["linear_mean_speed"])


def ladder_table(results: dict) -> list[dict]:
    r"""Per grid and continuation amplitude: the speed, its change against the finest grid and
    the time-stepper difference, both in units of the departure (:func:`departure` on the
    finest grid)."""
    ns = sorted(results)
    fin = {round(s["amplitude"], 12): s for s in results[ns[-1]].get("steps", [])}
    rows = []
    for n in ns:
        for s in results[n].get("steps", []):
            f = fin.get(round(s["amplitude"], 12))
            dep = departure(f) if f is not None and ok(f) else math.nan
            good = solved(s)
            ts = s.get("verified_mean_speed_extrapolated")
            rows.append({"n": n, "amplitude": s["amplitude"], "status": s["status"],
                         "verification": s.get("verification"), "verify_window": s.get("verify_window"),
                         "mean_speed": s["mean_speed"],
                         "linear_mean_speed": s["linear_mean_speed"], "departure": dep,
                         "change_vs_finest": (abs(s["mean_speed"] - f["mean_speed"]) / dep
                                              if good and n != ns[-1] and f is not None else math.nan),
                         "verified": ts, "verify_vs_departure": (abs(ts - s["mean_speed"]) / dep
                                                                 if ts is not None else math.nan),
                         "work_per_period": s["work_per_period"]})
    return rows


def _work_checks(ctx, results: dict, rows: list, work: float, verify_n: int = W_VERIFY_N) -> None:
    ns = sorted(results)
    fine = results[ns[-1]]
    tag = f"work only, W = {work:g}, k_max = {W_K_MAX}"
    for n in ns:
        r = results[n]
        bad = [s for s in r.get("steps", []) if s.get("verification") == "disagrees" and ok(s)]
        ctx.check("nonlinear optimum (work)", f"{tag}, N = K = {n}: no step labelled optimal whose "
                  f"time-stepper disagrees", r.get("status"), not bad and (r.get("status") != "success"
                                                                           or all(s.get("verification") == "agrees"
                                                                                  for s in r["steps"])),
                  f"status {r.get('status')}: {r.get('message')}")
    ctx.check("nonlinear optimum (work)", f"{tag}, N = K = {ns[-1]}: continuation verified and converged",
              fine.get("status"), fine.get("status") == "success", str(fine.get("message")))
    last = fine.get("steps", [{}])[-1]
    if ok(last):
        e = abs(last["mean_power"] / work - 1)
        ctx.check("nonlinear optimum (work)", f"{tag}, N = K = {ns[-1]}: W = W* (relative)", e, e <= 1e-8,
                  "the work constraint of the NLP (W > 0 by it at every accepted point)")
    for s in (x for x in rows if x["n"] == ns[-1] and ok(x)):
        v = s["verify_vs_departure"]
        ctx.check("nonlinear optimum (work) vs method_a",
                  f"{tag}, N = K = {ns[-1]}, A = {s['amplitude']:.3g}: |U_ts - U_opt| / |U_opt - U_lin|", v,
                  v <= DEPARTURE_FRACTION and s["verification"] == "agrees",
                  f"method_a from straight, window {window_text([s])}, N = {verify_n}, {verify_n // 2}, IDA rtol 1e-11, "
                  f"Richardson (order 2); departure |U_opt - U_lin| = {s['departure']:.3g}; required <= "
                  f"{DEPARTURE_FRACTION:g}, and the API's verification '{s['verification']}' (within "
                  f"verify_rtol of the speed)")
    amps = sorted({x["amplitude"] for x in rows if x["n"] == ns[-1] and ok(x)})
    for A in amps:
        ch = [(x["n"], x["change_vs_finest"]) for x in rows if x["amplitude"] == A and x["n"] != ns[-1]]
        ch = [(n, c) for n, c in ch if math.isfinite(c)]
        if len(ch) < 2:
            continue
        falling = all(b < a for (_, a), (_, b) in zip(ch, ch[1:]))
        ctx.check("nonlinear optimum (work)", f"{tag}, A = {A:.3g}: |U_N - U_{ns[-1]}| / departure at the "
                  f"second-finest N = {ch[-1][0]}", ch[-1][1], falling and ch[-1][1] <= DEPARTURE_FRACTION,
                  "ladder N = K = " + ", ".join(f"{n}: {c:.2g}" for n, c in ch) +
                  f"; required: falling, and <= {DEPARTURE_FRACTION:g} at the last step")


def _sweep_points(name) -> list:
    """The ``optimize`` points of the built-in sweep ``name`` (one axis; the sweeps of
    :data:`SWEEPS` are ``optimize`` sweeps, and another command prefetches nothing here)."""
    from ...sweep import load_spec

    spec = load_spec(name)
    (axis, values), = spec.axes
    return [{**spec.fixed, axis: v} for v in values] if spec.command == "optimize" else []


def verify_vs_departure(q):
    """A point's |U_ts - U_opt| / |U_opt - U_lin| from its ``mean_speed``, ``verified`` and
    ``linear_mean_speed`` (None where either speed is missing): a sweep point, a paper-size row."""
    if q.get("mean_speed") is None or q.get("verified") is None:
        return None
    return abs(q["verified"] - q["mean_speed"]) / abs(q["mean_speed"] - q["linear_mean_speed"])


def _sweep_rows(ctx, name) -> dict:
    """One built-in sweep (:data:`SWEEPS`): its axis, and per point the final step's numbers
    (computed by the section's prefetch, :func:`compute_nonlinear_optimum`)."""
    from ...sweep import load_spec

    spec = load_spec(name)
    (axis, values), = spec.axes
    pts = []
    for v in values:
        r = ctx.compute(spec.command, {**spec.fixed, axis: v})[0]
        s = r.get("steps", [{}])[-1]
        good = ok(r)
        pts.append({axis: v, "status": r.get("status"), "message": r.get("message"),
                    "mean_speed": r.get("mean_speed") if good else None,
                    "linear_mean_speed": s.get("linear_mean_speed"),
                    "work_per_period": r.get("work_per_period") if good else None,
                    "linear_work": s.get("linear_work"), "amplitude": r.get("amplitude"),
                    "verified": s.get("verified_mean_speed_extrapolated"),
                    "a": s.get("a"), "b": s.get("b"), "linear_a": r.get("linear_a"),
                    "linear_b": r.get("linear_b"), "gamma": r.get("gamma")})
    fails = [p for p in pts if not ok(p)]
    ctx.check("nonlinear optimum (sweeps)", f"sweep {name}: every point converged and verified",
              len(fails), not fails, "; ".join(f"{axis} = {p[axis]:g}: {p['message']}" for p in fails)
              or f"{len(pts)} points, status success (solver and time-stepper within 1e-3)")
    dep = [(p[axis], verify_vs_departure(p)) for p in pts if ok(p)]
    worst = max((v for _, v in dep), default=math.nan)
    ctx.check("nonlinear optimum (sweeps)", f"sweep {name}: |U_ts - U_opt| / |U_opt - U_lin| at every "
              "point", worst, bool(dep) and worst <= DEPARTURE_FRACTION,
              f"N = K = {spec.fixed.get('n')}; required <= {DEPARTURE_FRACTION:g} (the time-stepper resolves "
              "the nonlinear departure, as on the ladder's finest grid); "
              + ", ".join(f"{axis} = {x:g}: {v:.2g}" for x, v in dep))
    return {"name": name, "axis": axis, "description": spec.description, "points": pts,
            "n": spec.fixed.get("n")}


def compute_work_optimum(ctx) -> dict:
    """The work-constrained ladder (:data:`W_LADDER`) and, in full mode, the sweeps."""
    q = bool(ctx.quick)
    ns, work = W_LADDER[q], W_TARGET[q]
    kw = W_QUICK if q else {}
    results = {n: ctx.compute("optimize", work_point(n, work=work, **kw))[0] for n in ns}
    rows = ladder_table(results)
    _work_checks(ctx, results, rows, work, kw.get("verify_n", W_VERIFY_N))
    sweeps = [] if q else [_sweep_rows(ctx, nm) for nm in SWEEPS]
    return {"ladder": ns, "work": work, "verify_n": kw.get("verify_n", W_VERIFY_N), "results": results,
            "rows": rows, "sweeps": sweeps, "paper_sizes": None if q else _paper_sizes(ctx)}


def _paper_sizes(ctx) -> dict:
    """The work-constrained optimum at the paper's k_max = 10, m_max = 3 (and m_max = 1), per
    :data:`PAPER_POINTS`: rows, and checks that the finest grid resolves the departure (its
    time-stepper and the change from the grid below, to DEPARTURE_FRACTION), and that the
    time-stepper reproduces the gain of m_max = 3 over m_max = 1 on the grid both ran."""
    res = {(n, m): ctx.compute("optimize", paper_point(n, m))[0] for n, m in PAPER_POINTS}
    rows = []
    for (n, m), r in res.items():
        s = (r.get("steps") or [{}])[-1]
        good = solved(s) if s else False
        U, ts = (s.get("mean_speed") if good else None), s.get("verified_mean_speed_extrapolated")
        dep = departure(s) if good else None
        row = {"n": n, "m_max": m, "status": r.get("status"), "message": r.get("message"),
               "amplitude": r.get("amplitude"), "iterations": r.get("iterations"),
               "mean_speed": U, "linear_mean_speed": s.get("linear_mean_speed"),
               "departure": dep, "verified": ts,
               "harmonic_share": s.get("harmonic_share"), "wall_time_s": r.get("wall_time_s")}
        rows.append(dict(row, verify_vs_departure=verify_vs_departure(row)))
    by = {(r["n"], r["m_max"]): r for r in rows}
    fine = max(n for n, m in PAPER_POINTS if m == PAPER_M_MAX)
    below = max(n for n, m in PAPER_POINTS if m == PAPER_M_MAX and n < fine)
    f, b = by[fine, PAPER_M_MAX], by[below, PAPER_M_MAX]
    tag = f"k_max = {PAPER_K_MAX}, m_max = {PAPER_M_MAX}"
    ctx.check("nonlinear optimum (paper's sizes)", f"{tag}, N = K = {fine}: converged and verified",
              f["status"], ok(f), f["message"] or "")
    if ok(f):
        v = f["verify_vs_departure"]
        ctx.check("nonlinear optimum (paper's sizes)", f"{tag}, N = K = {fine}: |U_ts - U_opt| / "
                  "|U_opt - U_lin|", v, v is not None and v <= DEPARTURE_FRACTION,
                  f"method_a at N = {W_VERIFY_N}, {W_VERIFY_N // 2}, Richardson; required <= {DEPARTURE_FRACTION:g}")
        change = (abs(b["mean_speed"] - f["mean_speed"]) / f["departure"] if ok(b) else None)
        ctx.check("nonlinear optimum (paper's sizes)", f"{tag}: |U_{below} - U_{fine}| / |U_opt - U_lin|",
                  change, change is not None and change <= DEPARTURE_FRACTION,
                  f"required <= {DEPARTURE_FRACTION:g}" + ("" if ok(b) else f"; N = {below}: {b['message']}"))
    one, three = by.get((below, 1)), b
    name = (f"k_max = {PAPER_K_MAX}, N = K = {below}: the gain of m_max = {PAPER_M_MAX} over m_max = 1, "
            "time-stepper against optimiser (relative)")
    if one and ok(one) and ok(three) and None not in (one["verified"], three["verified"]):
        gain, gain_ts = three["mean_speed"] - one["mean_speed"], three["verified"] - one["verified"]
        rel = abs(gain_ts - gain) / abs(gain) if gain else math.inf
        ctx.check("nonlinear optimum (paper's sizes)", name, rel, gain < 0 and rel <= 0.1,
                  f"U_{PAPER_M_MAX} - U_1 = {gain:.4g} (leftward: < 0), time-stepper {gain_ts:.4g}; "
                  "required: a gain, reproduced within 10 %")
    else:                           # not computable: a failed check, not a missing one
        ctx.check("nonlinear optimum (paper's sizes)", name, None, False,
                  "; ".join(f"m_max = {r['m_max']}: {r['status']}: {r['message']}"
                            for r in (one, three) if r is not None and not ok(r)) or "no verification")
    return {"k_max": PAPER_K_MAX, "m_max": PAPER_M_MAX, "rows": rows}
