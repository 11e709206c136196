"""Figure and Markdown of the nonlinear optimal forcing section."""
from __future__ import annotations

import numpy as np

from ..compute.nlopt import FINE, K_MAX
from ..context import fmt
from ..io import pyplot, save_figure
from ..status import ok

TITLE = "## Nonlinear optimal forcing (beyond the paper; analogue of `optimization2`)"


def _row(s, ref=None) -> str:
    good = ok(s)
    ratio = s["mean_speed"] / s["linear_mean_speed"] if good else None
    dres = None
    if ref is not None and good and ok(ref):
        dres = "%.2g, %.2g" % tuple(abs(s[k] - ref[k]) / abs(s[k]) for k in ("mean_speed", "work_per_period"))
    return (f"| {s['amplitude']:.4g} | {s['status']} | {s['iterations']} | {fmt(s['mean_speed'] if good else None)} | "
            f"{fmt(s['linear_mean_speed'])} | {fmt(ratio, 5)} | {fmt(s['nonlinear_speed_of_linear_optimum'])} | "
            f"{fmt(s['work_per_period'] if good else None)} | {fmt(s['linear_work'])} | "
            f"{fmt(s['coefficient_overlap_modulo_shift'] if good else None, 7)} | {fmt(s.get('verified_mean_speed'))} | "
            f"{fmt(s.get('verified_mean_speed_extrapolated'))} | {fmt(s.get('verified_relative_difference'), 2)} | "
            f"{dres or '—'} |")


def _figure(ctx, res, st, coef, name) -> None:
    plt = pyplot()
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
    if coef is not None:
        ca, cl, km = coef["nonlinear"], coef["linear"], coef["k_max"]
        k = np.arange(1, km + 1)
        ax.bar(k - 0.3, ca[:km], 0.2, label="a_k nonlinear"); ax.bar(k - 0.1, cl[:km], 0.2, label="a_k linear")
        ax.bar(k + 0.1, ca[km:], 0.2, label="b_k nonlinear"); ax.bar(k + 0.3, cl[km:], 0.2, label="b_k linear")
        ax.set_xlabel("k"); ax.legend(fontsize=6)
        ax.set_title(f"coefficients / A at A = {coef['amplitude']:g} (nonlinear time-shifted to the linear)", fontsize=7)
    save_figure(fig, ctx.figure_path(name))


def render_nonlinear_optimum(ctx, d) -> str:
    if d.get("unavailable"):
        return f"{TITLE}\n\n**Not available yet:** {d['unavailable']}."
    if "failed" in d:
        return f"{TITLE}\n\n**Failed:** {d['failed']}"
    grids, res, ref_steps, conv = d["grids"], d["result"], d["reference_steps"], d["converged"]
    n, K = grids[0]
    change = (f"rel. change of U, W vs N = {grids[1][0]}, K = {grids[1][1]}" if ref_steps is not None
              else "rel. change of U, W vs coarser grid")
    rows = ["| A | status | IPOPT it | U_nonlin | U_lin A^2 | ratio | U_nonlin(linear opt.) | W_nonlin | W_lin A^2 | "
            f"overlap mod shift | U_ts N=128 | U_ts extrap. | rel. diff | {change} |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    rows += [_row(s, r) for s, r in zip(res["steps"], ref_steps or [None] * len(res["steps"]))]
    _figure(ctx, res, conv, d["coefficients"], "nonlinear_optimum.png")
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
                f"N = {FINE[0]}, K = {FINE[1]} and shows the change)." if ref_steps is None else
                f"Resolution: N = {n}, K = {K}; last column = relative change of U_nonlin and W_nonlin against "
                f"N = {grids[1][0]}, K = {grids[1][1]}. W is not the objective and, unlike U, not "
                "stationary at the optimum: its change is not controlled like U's (compare the two numbers).")
    return "\n".join([
        TITLE, "",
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
