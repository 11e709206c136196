"""Report section: the paper's linear optimisation problems (``optimization``, ``optimization2``)."""
from __future__ import annotations

import numpy as np

from .io import pyplot, save_figure


def render(ctx) -> str:
    from ..linear.optimize import norm_constrained_optima, parity_phase, solve_linear_optimum

    starts = 6 if ctx.quick else 20
    opt1 = solve_linear_optimum(3, 10, work=1.0, norm_constraint=False, starts=starts, seed=0)
    opt2 = solve_linear_optimum(1, 12, work=1.0, starts=starts, seed=0)          # as printed
    v_work = solve_linear_optimum(1, 12, work=1.0, norm_constraint=False, starts=starts, seed=0)
    v_norm = solve_linear_optimum(1, 12, work_constraint=False, starts=starts, seed=0)
    c8, c9 = norm_constrained_optima()
    ctx.save_json("linear_optimisation.json", {"optimization_3_10": opt1.as_dict(),
                                               "optimization2_printed": opt2.as_dict(),
                                               "variant_work_only_1_12": v_work.as_dict(),
                                               "variant_norm_only_1_12": v_norm.as_dict()})
    frac = opt1.energy_fraction()
    ctx.claim("opt1_lowest_mode", f"m=1 share of sum(a^2+b^2): {frac[0]:.15f}",
              f"IPOPT, {starts} seeded starts, m_max=3, k_max=10", "reproduced" if frac[0] > 1 - 1e-9 else "differs")
    par = parity_phase(opt1.a[0], opt1.b[0])
    ctx.claim("opt1_parity", f"wrong-parity parts {par['defect_A']:.1e} (A_1), {par['defect_B']:.1e} (B_1)",
              "parity_phase of the m=1 optimum at its best time shift", "differs",
              "nearly but not exactly odd/even (same defect in the closed-form eigenvector); invisible in a plot")
    kdom = int(np.argmax(opt1.a[0] ** 2 + opt1.b[0] ** 2)) + 1
    ctx.claim("opt1_oscillatory", f"dominant mode k = {kdom} of k_max = 10", "IPOPT optimum",
              "reproduced" if kdom >= 9 else "differs")
    ctx.claim("opt2_speed", f"printed problem infeasible (W <= {opt2.max_work_under_norms:.5f} < 1); "
              f"norm-only variant U = {v_norm.mean_speed:.6g}", "IPOPT + closed form 2 lambda_min(Q), k_max=12",
              "differs", f"-0.1008 / {v_norm.mean_speed:.5f} = {-0.1008 / v_norm.mean_speed:.3f}; no normalisation "
              "in the paper explains the factor; not rescaled")
    ctx.claim("opt2_two_optima", f"two optima, U = {c8.mean_speed:.6g} each", "closed form on the lambda_min eigenspace",
              "reproduced", "but they are one forcing shifted by T/4 (identical periodic swimming)")
    ctx.claim("opt2_linear_prediction_5", 5 * v_norm.mean_speed, "5 x norm-only optimum", "differs",
              "printed -0.504 uses the printed -0.1008")
    ctx.check("linear optimisation", "IPOPT vs closed form, W-only (1,12)",
              abs(v_work.mean_speed - v_work.closed_form_mean_speed) / abs(v_work.closed_form_mean_speed),
              abs(v_work.mean_speed - v_work.closed_form_mean_speed) <= 1e-8 * abs(v_work.closed_form_mean_speed),
              "relative difference")
    ctx.check("linear optimisation", "IPOPT vs closed form, norm-only (1,12)",
              abs(v_norm.mean_speed - v_norm.closed_form_mean_speed) / abs(v_norm.closed_form_mean_speed),
              abs(v_norm.mean_speed - v_norm.closed_form_mean_speed) <= 1e-8 * abs(v_norm.closed_form_mean_speed),
              "relative difference")
    plt = pyplot()
    s = np.linspace(0, 1, 301)
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.0), constrained_layout=True)
    for m in range(1, 4):
        axes[0].plot(s, opt1.A(s, m), label=f"A_{m}")
        axes[0].plot(s, opt1.B(s, m), "--", label=f"B_{m}")
    axes[0].set_title("(A) optimization (3, 10), W = 1", fontsize=8); axes[0].legend(fontsize=6, ncol=2)
    for ax, c, lab in ((axes[1], c8, "(B) case 8"), (axes[2], c9, "(C) case 9")):
        ax.plot(s, c.A(s), label="A_1"); ax.plot(s, c.B(s), "--", label="B_1")
        ax.set_title(f"{lab} (norms only), U = {c.mean_speed:.4f}", fontsize=8); ax.legend(fontsize=7)
    for ax in axes:
        ax.set_xlabel("s")
    save_figure(fig, ctx.figure_path("optimize.png"))
    st = sorted({r["return_status"] for r in opt2.starts})
    return "\n".join([
        "## Linear optimal forcing (`optimization`, `optimization2`)",
        "",
        f"CasADi + IPOPT (MUMPS), {starts} seeded random starts each (seed 0), gamma = 1, omega = 2 pi; "
        "every optimum checked against a closed form (generalised eigenvalue / 2 lambda_min(Q)).",
        "",
        "| problem | status (best start) | feasible | U | W | closed form |",
        "|---|---|---|---|---|---|",
        f"| `optimization` m_max=3, k_max=10, W=1 | {opt1.status} | {opt1.feasible} | {opt1.mean_speed:.10g} | "
        f"{opt1.work:.6g} | {opt1.closed_form_mean_speed:.10g} |",
        f"| `optimization2` as printed (1, 12, W=1, sum a^2 = sum b^2 = 1) | {opt2.status} | {opt2.feasible} | — | — | "
        f"infeasible: W on the norm sphere lies in [{opt2.work_range_under_norms[0]:.3g}, {opt2.max_work_under_norms:.6g}] |",
        f"| variant: W = 1 only (1, 12) | {v_work.status} | {v_work.feasible} | {v_work.mean_speed:.10g} | "
        f"{v_work.work:.6g} | {v_work.closed_form_mean_speed:.10g} |",
        f"| variant: norms only (1, 12) | {v_norm.status} | {v_norm.feasible} | {v_norm.mean_speed:.10g} | "
        f"{v_norm.work:.6g} | {v_norm.closed_form_mean_speed:.10g} |",
        "",
        f"The printed `optimization2` has no feasible point: all starts end with IPOPT status {', '.join(st)}. "
        f"The paper's optimum -0.1008 is {-0.1008 / v_norm.mean_speed:.3f} x our norm-only optimum "
        f"{v_norm.mean_speed:.6g}. In `optimization` the m = 1 mode carries a fraction {frac[0]:.12f} of "
        "the coefficient energy (the paper: only the lowest temporal mode is forced). Cases 8 and 9 use the "
        "norm-only optima, F1 = A_1, F2 = -B_1 (the sign that realises the optimum in the A cos - B sin "
        f"convention; the literal F2 = B_1 swims the other way, U = {c8.mean_speed_literal:.6g}); case 9 "
        "is case 8 shifted by a quarter period.",
        "",
        "![optimal modes](figures/optimize.png)",
    ])
