r"""Report section: the nonlinear optimal forcing (beyond the paper; :mod:`rftbench.optimize`).

Continuation in the amplitude from the linear optimum of the norm-constrained problem (analogue
of eq. ``optimization2``; the linear optimum is case 8), every step re-verified by the
time-stepper ``method_a`` from a straight fibre.  Results come from the ``optimize`` runner of
:mod:`rftbench.sweep.runners` through the sweep store (``ctx.compute``).
"""
from __future__ import annotations

import math

import numpy as np

from .build import fmt, section
from .io import pyplot, save_figure

K_MAX = 6
#: (N, K) of the collocation: quick mode runs the coarse grid only; the full report runs the
#: fine grid and shows the change against the coarse one (the quick report's point, cached in
#: the store).  Measured on other grids (k_max = 6): N = 12, K = 16 is 0.6 % off the
#: time-stepper at A = 0.25 and its step to A = 0.5 diverged; N = K = 24 hit IPOPT's 150
#: iterations at A = 0.5; N = 32, K = 48 hit 300 at A = 0.25 (at a speed 6 % above the linear
#: optimum, i.e. spurious) and N = 48, K = 32 failed there after 250 (4 % below it).  Of the
#: grids tried the optimiser converged on N = K = 16 and N = K = 32 only, so the A = 3
#: difference below could not be attributed to N or K.
COARSE, FINE = (16, 16), (32, 32)
#: Target amplitude of the continuation per grid.  At N = K = 16 the step 2 -> 2.5 ended
#: "acceptable" at a point with W < 0 (forbidden by the energy identity; the optimiser now
#: rejects such steps as failed), so the coarse grid stops at 2; at
#: N = K = 32 the continuation reached A = 3 with W > 0.
A_MAX = {COARSE: 2.0, FINE: 3.0}
#: "Time-stepper speed = optimised speed" must resolve what the section measures, the
#: nonlinear departure d(A) = 1 - U_opt / (A^2 U_lin): the relative difference must be below
#: VERIFY_FRACTION * |d(A)|.  Measured (N = K = 32): differences 1.1e-7, 1.2e-6, 2.1e-5,
#: 8.5e-5, 2.0e-4 at A = 0.25, 0.5, 1, 2, 3 against d = 2.3e-3 ... 0.27; on N = K = 16
#: 3.2e-5 ... 3.1e-3 against d = 2.3e-3 ... 0.13.
VERIFY_FRACTION = 0.1



def _point(n, K) -> dict:
    return {"n": n, "intervals": K, "degree": 3, "k_max": K_MAX, "amplitude": A_MAX[n, K], "constraint": "norm",
            "first": 0.25, "ratio": 2.0, "max_iter": 300, "verify": True, "verify_n": 128}


def _ok(step) -> bool:
    return step["status"] in ("optimal", "acceptable")


def _small_amplitude_exponent(steps) -> tuple[float, list]:
    r"""Exponent :math:`p` of the departure :math:`d(A)=1-\bar U/(A^2U^{lin})\sim A^p` between
    the two smallest converged amplitudes (``nan`` if fewer than two)."""
    st = [s for s in steps if _ok(s)][:2]
    d = [1 - s["mean_speed"] / s["linear_mean_speed"] for s in st]
    if len(d) < 2 or d[0] <= 0 or d[1] <= 0:
        return math.nan, d
    return math.log(d[1] / d[0]) / math.log(st[1]["amplitude"] / st[0]["amplitude"]), d


def _row(s, ref=None) -> str:
    ratio = s["mean_speed"] / s["linear_mean_speed"] if _ok(s) else None
    dres = None
    if ref is not None and _ok(s) and _ok(ref):
        dres = "%.2g, %.2g" % tuple(abs(s[k] - ref[k]) / abs(s[k]) for k in ("mean_speed", "work_per_period"))
    ok = _ok(s)
    return (f"| {s['amplitude']:.4g} | {s['status']} | {s['iterations']} | {fmt(s['mean_speed'] if ok else None)} | "
            f"{fmt(s['linear_mean_speed'])} | {fmt(ratio, 5)} | {fmt(s['nonlinear_speed_of_linear_optimum'])} | "
            f"{fmt(s['work_per_period'] if ok else None)} | {fmt(s['linear_work'])} | "
            f"{fmt(s['coefficient_overlap_modulo_shift'] if ok else None, 7)} | {fmt(s.get('verified_mean_speed'))} | "
            f"{fmt(s.get('verified_mean_speed_extrapolated'))} | {fmt(s.get('verified_relative_difference'), 2)} | "
            f"{dres or '—'} |")


def _figure(ctx, res, name) -> None:
    from ..optimize import delta_modulo_time_shift, time_shift

    plt = pyplot()
    st = [s for s in res["steps"] if _ok(s)]
    A = np.array([s["amplitude"] for s in st])
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.2), constrained_layout=True)
    ax = axes[0]
    ax.plot(A, [s["mean_speed"] / a ** 2 for s, a in zip(st, A)], "o-", label="nonlinear optimum")
    ax.plot(A, [s["nonlinear_speed_of_linear_optimum"] / a ** 2 for s, a in zip(st, A)], "s--",
            label="linear optimum, nonlinear orbit")
    ax.plot(A, [s["verified_mean_speed_extrapolated"] / a ** 2 if s.get("verified_mean_speed_extrapolated") is not None
                else np.nan for s, a in zip(st, A)], "k+", ms=10, label="time-stepper (extrap.)")
    ax.axhline(res["linear_speed_unit"], color="gray", lw=1, label="linear theory")
    ax.set_xlabel("A"); ax.set_title("mean speed / A^2", fontsize=8); ax.legend(fontsize=6)
    ax = axes[1]
    ax.plot(A, [s["work_per_period"] / a ** 2 for s, a in zip(st, A)], "o-", label="nonlinear optimum")
    ax.plot(A, [s["nonlinear_work_of_linear_optimum"] / a ** 2 for s, a in zip(st, A)], "s--",
            label="linear optimum, nonlinear orbit")
    ax.axhline(st[0]["linear_work"] / A[0] ** 2 if st else np.nan, color="gray", lw=1, label="linear theory")
    ax.set_xlabel("A"); ax.set_title("work per period / A^2", fontsize=8); ax.legend(fontsize=6)
    ax = axes[2]
    if st:
        last = st[-1]
        c = np.concatenate([last["a"], last["b"]])
        cl = np.concatenate([res["linear_a"], res["linear_b"]]) * (last["amplitude"] / res["amplitude"])
        ca = time_shift(c, delta_modulo_time_shift(c, cl)[1]) / last["amplitude"]
        cl = cl / last["amplitude"]
        km = len(last["a"])
        k = np.arange(1, km + 1)
        ax.bar(k - 0.3, ca[:km], 0.2, label="a_k nonlinear"); ax.bar(k - 0.1, cl[:km], 0.2, label="a_k linear")
        ax.bar(k + 0.1, ca[km:], 0.2, label="b_k nonlinear"); ax.bar(k + 0.3, cl[km:], 0.2, label="b_k linear")
        ax.set_xlabel("k"); ax.legend(fontsize=6)
        ax.set_title(f"coefficients / A at A = {last['amplitude']:g} (nonlinear time-shifted to the linear)", fontsize=7)
    save_figure(fig, ctx.figure_path(name))


def _checks(ctx, res, ref, label) -> None:
    """Verification-matrix rows of one continuation ``res`` and, if ``ref`` (a coarser grid)
    is given, the resolution change; tolerances relative to the nonlinear departure
    (``VERIFY_FRACTION``)."""
    steps = res["steps"]
    ctx.check("nonlinear optimum", f"{label}: continuation to A = {res['amplitude']:g} converged",
              res["optimizer_status"], res["status"] == "converged",
              "every step IPOPT Solve_Succeeded/Solved_To_Acceptable_Level with scaled constraint violation <= 1e-9")
    for s in steps:
        if not _ok(s):
            continue
        tag = f"{label}, A = {s['amplitude']:.4g}"
        rd = s.get("verified_relative_difference")
        if rd is not None:
            dep = abs(1.0 - s["mean_speed"] / s["linear_mean_speed"])
            tol = VERIFY_FRACTION * dep
            ctx.check("nonlinear optimum vs method_a", f"{tag}: |U_ts - U_opt| / |U_opt|", rd, rd <= tol,
                      f"U_ts: method_a from straight, window [2, 4], N = 64, 128 Richardson (order 2); "
                      f"tol {tol:.2g} = {VERIFY_FRACTION:g} x the nonlinear departure "
                      f"|1 - U_opt/(A^2 U_lin)| = {dep:.2g} (the verification resolves the effect measured)")
        ctx.check("nonlinear optimum", f"{tag}: energy identity W > 0", s["work_per_period"], s["work_per_period"] > 0,
                  "on a periodic orbit W = dissipation >= 0")
        gain = s["mean_speed"] - s["nonlinear_speed_of_linear_optimum"]
        ctx.check("nonlinear optimum", f"{tag}: U_opt <= U(linear optimum forcing)", gain,
                  gain <= 1e-9 * abs(s["mean_speed"]), "the scaled linear optimum is feasible")
    p, d = _small_amplitude_exponent(steps)
    ctx.check("nonlinear optimum", f"{label}: exponent of 1 - U_opt/(A^2 U_lin) at the two smallest A", p,
              abs(p - 2) <= 0.3, f"O(A^2) departure from the linear optimum; d = {', '.join(f'{x:.3g}' for x in d)}")
    if ref is not None:
        pairs = [(s, r) for s, r in zip(steps, ref["steps"]) if _ok(s) and _ok(r)]
        q = [abs(s["mean_speed"] - r["mean_speed"]) / abs(s["mean_speed"])
             / abs(1.0 - s["mean_speed"] / s["linear_mean_speed"]) for s, r in pairs]
        worst = max(q, default=math.nan)
        ctx.check("nonlinear optimum", f"{label}: relative change of U_opt vs N = {ref['n']}, "
                  f"K = {ref['intervals']}, in units of the nonlinear departure", worst,
                  bool(q) and worst <= VERIFY_FRACTION,
                  f"max over the {len(pairs)} common amplitudes; required <= {VERIFY_FRACTION:g} (the "
                  "coarse grid resolves the departure from the linear optimum)")


@section(56, "nonlinear_optimum")
def nonlinear_optimum(ctx) -> str:
    title = "## Nonlinear optimal forcing (beyond the paper; analogue of `optimization2`)"
    try:
        from .. import optimize  # noqa: F401
    except ImportError:
        return f"{title}\n\n**Not available yet:** the nonlinear optimiser has not landed."
    grids = [COARSE] if ctx.quick else [FINE, COARSE]
    n, K = grids[0]
    res = ctx.compute("optimize", _point(n, K))[0]
    ref = ctx.compute("optimize", _point(*grids[1]))[0] if len(grids) > 1 else None
    for r in (res, ref):
        if r is not None and "steps" not in r:
            return f"{title}\n\n**Failed:** {r.get('message')}"
    ref_by_A = {} if ref is None else {round(s["amplitude"], 12): s for s in ref["steps"]}
    ref_steps = [ref_by_A.get(round(s["amplitude"], 12), {"status": "missing"}) for s in res["steps"]]
    change = (f"rel. change of U, W vs N = {grids[1][0]}, K = {grids[1][1]}" if ref is not None
              else "rel. change of U, W vs coarser grid")
    rows = ["| A | status | IPOPT it | U_nonlin | U_lin A^2 | ratio | U_nonlin(linear opt.) | W_nonlin | W_lin A^2 | "
            f"overlap mod shift | U_ts N=128 | U_ts extrap. | rel. diff | {change} |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    rows += [_row(s, r if ref is not None else None) for s, r in zip(res["steps"], ref_steps)]
    _checks(ctx, res, None if ref is None else {"n": ref["n"], "intervals": ref["intervals"], "steps": ref_steps},
            f"norm, N = {n}, K = {K}")
    _figure(ctx, res, "nonlinear_optimum.png")
    ctx.save_json("nonlinear_optimum.json", {"norm": res, "norm_coarser_grid": ref})
    conv = [s for s in res["steps"] if _ok(s)]
    amps = ", ".join(f"{s['amplitude']:g}" for s in res["steps"])
    summary = ""
    if conv:
        s = conv[-1]
        summary = (f"At A = {s['amplitude']:g} the optimum swims {s['mean_speed'] / s['linear_mean_speed']:.4f} x the "
                   f"linear prediction A^2 U_lin and {s['mean_speed'] / s['nonlinear_speed_of_linear_optimum']:.5f} x as "
                   f"fast as the linear optimum's forcing on its nonlinear orbit, for "
                   f"{s['work_per_period'] / s['linear_work']:.4f} x the linear work A^2 W_lin; its coefficients, "
                   f"time-shifted to the linear optimum, overlap it with cosine {s['coefficient_overlap_modulo_shift']:.6f}.")
    res_note = (f"Resolution: N = {n}, K = {K}; quick mode has no second grid (the full report adds "
                f"N = {FINE[0]}, K = {FINE[1]} and shows the change)." if ref is None else
                f"Resolution: N = {n}, K = {K}; last column = relative change of U_nonlin and W_nonlin against "
                f"N = {grids[1][0]}, K = {grids[1][1]}. W is not the objective and, unlike U, not "
                "stationary at the optimum: its change is not controlled like U's (compare the two numbers).")
    return "\n".join([
        title, "",
        f"Maximise the leftward mean speed of the periodic orbit over a_k, b_k (k <= {K_MAX}) subject to "
        "sum a^2 = sum b^2 = A^2 (the norm-only variant of `optimization2`, whose linear optimum is case 8) by IPOPT "
        "with exact derivatives on the collocation NLP (Chebyshev in s, Radau IIA d = 3 in time; `rftbench.optimize`), "
        f"continued in A = {amps} from the linear optimum, each step warm-started from the previous one "
        "(sweep runner `optimize`). Speed U = D.e(theta_bar)/T (displacement per period along the mean orientation, "
        "invariant under time shifts), work W per period (eq. `work`). Linear predictions: A^2 U_lin, A^2 W_lin of the "
        "linear optimum (closed form). 'U_nonlin(linear opt.)': the nonlinear orbit of the scaled linear optimum's "
        "forcing (case 8 at A = 1). 'overlap mod shift': max over time shifts of the cosine between the nonlinear and "
        "the linear coefficient vectors (the raw cosine, in the JSON, drifts: the norm constraint fixes the phase only "
        "weakly). Verification: `method_a` from a straight fibre, window [2, 4], N = 64 and 128, Richardson-extrapolated "
        "with its declared order 2; 'rel. diff' = |U_ts,extrap - U_nonlin| / |U_nonlin|. " + res_note,
        "",
        *rows, "",
        summary, "",
        "Not reported: A > 2 on N = K = 16 (the step to A = 2.5 ended 'acceptable' at W < 0, impossible on a periodic "
        "orbit, and A = 3 diverged; N = K = 32 reaches A = 3) and the work-only variant (analogue of `optimization`; "
        "at N = K = 16, W = 0.01, its optimum at the continuation step A = 1 differs from the time-stepper by 7.7 % "
        "and the step to A = 2 failed (iteration limit, at W < 0): not resolved on a grid the report can afford).",
        "",
        "![nonlinear optimum](figures/nonlinear_optimum.png)",
    ])
