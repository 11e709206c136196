"""Figures and Markdown of the sections on the linear theory (eigenpairs, the paper's
swimmers in the linear theory, the linear optimal forcing)."""
from __future__ import annotations

from ..io import pyplot, save_figure
from . import not_available


def render_eigenpairs(ctx, d) -> str:
    z, lam1, orth = d["xi"], d["lambda_1"], d["orthonormality"]
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 3.2))
    for kk, y in enumerate(d["psi"], start=1):
        ax.plot(d["s"], y, label=f"$\\psi_{kk}$")
    ax.set_xlabel("s"); ax.set_title("First six eigenfunctions of $\\mathcal{L}$ (fig:eigenfunctions)")
    ax.legend(ncol=6, fontsize=7, loc="upper center")
    save_figure(fig, ctx.figure_path("eigenfunctions.png"))
    return "\n".join([
        "## Eigenpairs of the linearised operator (`eigenvals`, `L_efuns`)",
        "",
        f"xi_1..3 = {z[0]:.12f}, {z[1]:.12f}, {z[2]:.12f}; lambda_1 = xi_1^4 = {lam1:.8f}. "
        f"Orthonormality of psi_1..psi_100: max |G - I| = {orth:.1e} (the printed formula loses all "
        "digits from k ~ 8 on; we evaluate a cancellation-free form, see `rftbench/eigen.py`).",
        "",
        "![eigenfunctions](figures/eigenfunctions.png)",
    ])


def render_linear(ctx, d) -> str:
    rows = ["| case | group | <U> (k_max=12, printed sums) | <U> converged | 5<U> | W converged | modal truncation |",
            "|---|---|---|---|---|---|---|"]
    for r in d["rows"]:
        if "missing" in r:
            rows.append(f"| {r['case']} | {r['group']} | not available ({r['missing']}) | | | | |")
            continue
        rows.append(f"| {r['case']} | {r['group']} | {r['mean_speed']:.6g} | {r['mean_speed_converged']:.8g} | "
                    f"{5 * r['mean_speed_converged']:.5g} | {r['work_converged']:.6g} | {r['truncation_error']:.1e} |")
    return "\n".join([
        "## Linear theory of the paper's swimmers (`swim_speed1`, `swim_speed2`, `work`)",
        "",
        "Mean speed <U> per unit time along e_t(0,0) and work W per unit time (W >= 0: the printed "
        "closed form of eq. `work`; its intermediate line has the opposite sign, see "
        "`rftbench/linear/theory.py`). 'printed sums' = eq. `swim_speed2` truncated at k_max = 12; "
        "'converged' = direct Chebyshev solve (degree 96) of the linear periodic problem "
        "(`theta_eqn2_2`), which the modal sums approach like k_max^-2. gamma = 1, omega = 2 pi, "
        "||F1|| = ||F2|| = 1.",
        "",
        *rows,
    ])


def render_linear_optimisation(ctx, d) -> str:
    if d.get("unavailable"):
        return not_available("Linear optimal forcing (`optimization`, `optimization2`)",
                             "the CasADi linear optimisation module has not landed")
    opt1, opt2, v_work, v_norm = d["opt1"], d["opt2"], d["v_work"], d["v_norm"]
    s = d["s"]
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.0), constrained_layout=True)
    for m in range(1, 4):
        axes[0].plot(s, d["opt1_A"][m - 1], label=f"A_{m}")
        axes[0].plot(s, d["opt1_B"][m - 1], "--", label=f"B_{m}")
    axes[0].set_title("(A) optimization (3, 10), W = 1", fontsize=8); axes[0].legend(fontsize=6, ncol=2)
    for ax, (lab, c) in zip(axes[1:], d["cases"].items()):
        ax.plot(s, c["A"], label="A_1"); ax.plot(s, c["B"], "--", label="B_1")
        ax.set_title(f"{lab} (norms only), U = {c['mean_speed']:.4f}", fontsize=8); ax.legend(fontsize=7)
    for ax in axes:
        ax.set_xlabel("s")
    save_figure(fig, ctx.figure_path("optimize.png"))

    def row(label, o, closed=None):
        numbers = (f"{o['mean_speed']:.10g} | {o['work']:.6g} | {o['closed_form_mean_speed']:.10g}"
                   if closed is None else f"— | — | {closed}")
        return f"| {label} | {o['status']} | {o['feasible']} | {numbers} |"

    lo, hi = d["opt2_work_range"]
    ratio = d["printed_speed"] / v_norm["mean_speed"]
    return "\n".join([
        "## Linear optimal forcing (`optimization`, `optimization2`)",
        "",
        f"CasADi + IPOPT (MUMPS), {d['starts']} seeded random starts each (seed 0), gamma = 1, omega = 2 pi; "
        "every optimum checked against a closed form (generalised eigenvalue / 2 lambda_min(Q)).",
        "",
        "| problem | status (best start) | feasible | U | W | closed form |",
        "|---|---|---|---|---|---|",
        row("`optimization` m_max=3, k_max=10, W=1", opt1),
        row("`optimization2` as printed (1, 12, W=1, sum a^2 = sum b^2 = 1)", opt2,
            f"infeasible: W on the norm sphere lies in [{lo:.3g}, {hi:.6g}]"),
        row("variant: W = 1 only (1, 12)", v_work),
        row("variant: norms only (1, 12)", v_norm),
        "",
        f"The printed `optimization2` has no feasible point: all starts end with IPOPT status "
        f"{', '.join(d['opt2_start_statuses'])}. "
        f"The paper's optimum {d['printed_speed']:g} is {ratio:.3f} x our norm-only optimum "
        f"{v_norm['mean_speed']:.6g}. In `optimization` the m = 1 mode carries a fraction {d['m1_fraction']:.12f} of "
        "the coefficient energy (the paper: only the lowest temporal mode is forced). Cases 8 and 9 use the "
        "norm-only optima, F1 = A_1, F2 = -B_1 (the sign that realises the optimum in the A cos - B sin "
        f"convention; the literal F2 = B_1 swims the other way, U = {d['case8_literal_speed']:.6g}); case 9 "
        "is case 8 shifted by a quarter period.",
        "",
        "![optimal modes](figures/optimize.png)",
    ])
