"""Figures and Markdown of the verification sections (orders, energy, amplitude)."""
from __future__ import annotations

import math

import numpy as np

from ..compute.verify import g
from . import markers as marker_cycle
from ..io import pyplot, save_figure


def _cross_text(cross) -> list[str]:
    out = []
    if "wave" in cross:
        w = cross["wave"]
        out.append(f"Cross-method, wave test X(s, 0.17): `{w['a']}` vs `{w['b']}` after Richardson "
                   f"extrapolation in N: max |A - B| = {w['difference']:.2e} (estimated remaining errors "
                   f"{w['estimates'][0]:.1e}, {w['estimates'][1]:.1e}); at N = {w['n_finest']} without "
                   f"extrapolation {w['unextrapolated']:.2e}.")
    if "periodic_unavailable" in cross:
        out.append(f"Cross-method with the periodic orbit: not available ({cross['periodic_unavailable']}).")
    if "periodic" in cross:
        c = cross["periodic"]
        out.append(f"Cross-method, case 6 mean speed: `{c['a']}` (x0(10) - x0(5))/5 extrapolated in N "
                   f"= {c['time_stepper']:.9f} vs periodic collocation (N = {c['refined'][0]}, K = "
                   f"{c['refined'][1]}) {c['collocation']:.9f}: difference "
                   f"{c['difference']:.1e} (estimated errors {c['estimates'][0]:.1e}, {c['estimates'][1]:.1e}).")
    return out


def render_verify_orders(ctx, d) -> str:
    if d.get("unavailable"):
        return "## Verification: convergence orders\n\n**Not available yet:** no formulation registered."
    data, ns_wave, ns_c6, ms, n_t = d["orders"], d["ns_wave"], d["ns_c6"], d["ms"], d["n_t"]
    markers = marker_cycle(d["methods"])
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.0), constrained_layout=True)
    for name, w in data["wave"].items():
        lab = (f"{name}: vs finest N, rate {w['rate']:.2f} (spectral)" if "rate" in w else
               f"{name}: slope {-w['order']:.2f} (declared -{d['declared'][name][0]:g})")
        axes[0].loglog(w.get("n", ns_wave)[:-1], w["successive_differences"], marker=markers[name],
                       label=lab)
    axes[0].set_xlabel("N (coarser of the pair)")
    axes[0].set_ylabel("max |X_N - X_2N| at t = 0.17")
    axes[0].set_title("Appendix wave test: successive differences in N\n(method_b and method_b_bdf2 share "
                      "the spatial scheme: their curves overlap)", fontsize=9)
    axes[0].legend(fontsize=7)
    for name, c in data["case6"].items():
        lab = (f"{name}: vs finest N, rate {c['rate']:.2f} (spectral)" if "rate" in c else
               f"{name}: slope {-c['order']:.2f}")
        axes[1].loglog(c.get("n", ns_c6)[:-1], c["successive_differences"], marker=markers[name],
                       label=lab)
    axes[1].set_xlabel("N (coarser of the pair)")
    axes[1].set_ylabel("|D_N - D_2N|,  D = x0(10) - x0(5)")
    axes[1].set_title("Case 6 observed displacement (tab:comparison window), adaptive methods\n"
                      "(a dip marks a sign change of D_N - D_2N: not yet asymptotic)", fontsize=9)
    axes[1].legend(fontsize=7)
    save_figure(fig, ctx.figure_path("convergence_space.png"))

    fig2, ax2 = plt.subplots(1, 2, figsize=(11, 4.0), constrained_layout=True)
    for name, t in data["time"].items():
        dts = t["dt"]
        ln, = ax2[0].loglog(dts[:-1], t["kappa_differences"], marker=markers[name],
                            label=f"{name}: kappa, slope {t['order_kappa']:.2f}")
        ax2[0].loglog(dts[:-1], t["displacement_differences"], marker=markers[name], ls="--",
                      color=ln.get_color(), mfc="none",
                      label=f"{name}: x0 difference, kappa(s,0) = kappa0(s,0), slope "
                            f"{t['order_displacement']:.2f}")
        st = t.get("straight_start")
        if st is not None:
            ax2[0].loglog(dts[:-1], st["displacement_differences"], ls=":", color=ln.get_color(),
                          label=f"{name}: x0 difference, straight start (layer), slope "
                                f"{st['order_displacement']:.2f}")
    ax2[0].set_xlabel("dt (coarser of the pair)")
    ax2[0].set_ylabel("max |q_dt - q_dt/2|")
    ax2[0].set_title(f"Fixed-step time convergence, wave test, N = {n_t}", fontsize=9)
    if d["fixed"]:
        ax2[0].legend(fontsize=7)
    for name, t in data["tolerance"].items():
        ax2[1].loglog(t["rtol"], t["error"], marker=markers[name], label=f"{name}: slope {t['slope']:.2f}")
    r_ = np.array(d["rtols"])
    ax2[1].loglog(r_, r_, "k:", label="error = rtol")
    ax2[1].set_xlabel("rtol"); ax2[1].set_ylabel("|D(rtol) - D(1e-11)|")
    ax2[1].set_title("Adaptive methods: tolerance proportionality (case 6, N = 32)", fontsize=9)
    ax2[1].legend(fontsize=7)
    save_figure(fig2, ctx.figure_path("convergence_time.png"))

    rows = ["| formulation | declared space / time | wave: space order | case 6: space order | time order (kappa / x0) | rtol slope |",
            "|---|---|---|---|---|---|"]
    for name in d["methods"]:
        sp, tm = d["declared"][name]
        w = data["wave"].get(name, {}).get("order")
        c = data["case6"].get(name, {}).get("order")
        t = data["time"].get(name, {})
        tol = data["tolerance"].get(name, {}).get("slope")
        rows.append(f"| `{name}` | {sp:g} / {g(tm)} | {g(w)} | {g(c)} | "
                    f"{g(t.get('order_kappa'))} / {g(t.get('order_displacement'))} | {g(tol)} |")
    return "\n".join([
        "## Verification: convergence orders and cross-method agreement",
        "",
        "Orders are least-squares slopes of **successive differences** |q_h - q_{h/2}| (no fine "
        "reference) over >= 4 refinements by 2, window +-0.15 around the declared order (rows "
        "in the verification matrix); differences at the floor (< 1e-12; for positions of "
        "the fixed-step methods < 10x their own Newton step tolerance: 1e-9 method_b, 1e-11 "
        "method_a) are dropped and counted. Space: the Appendix wave test X(s, 0.17) for every "
        f"formulation (N = {ns_wave[0]}..{ns_wave[-1]}; adaptive methods at rtol 1e-10, fixed-step "
        f"at dt = 0.17/{d['steps_space']}, their time error measured separately at the finest N), and "
        f"the case 6 observed displacement over [5, 10] for the adaptive methods (N = {ns_c6[0]}.."
        f"{ns_c6[-1]}, rtol 1e-10; fixed-step methods are not run there: 10 time units at a time "
        f"error far below the space error cost ~10^4 steps per N — {', '.join(d['skipped']) or 'none'}"
        + (f"; in the full report only: {', '.join(d['full_only'])}, whose declared asymptotic "
           "ladder (Tuning.ns_case6) costs minutes and which declares no quick one"
           if d.get("full_only") else "") + "). "
        f"Time: fixed-step methods at N = {n_t}, dt = 0.17/m with m = {ms[0]}..{ms[-1]} (dt <= "
        "1/lambda_1: the asymptotic range of the slowest decaying mode), on the curvature at t = 0.17 (the shape forgets the initial layer of the straight start) "
        "and on x0(0.17) - x0(0.085) from the layer-free start kappa(s,0) = kappa0(s,0) (from the "
        "straight start the layer freezes a rigid offset into the positions that converges at a "
        "reduced order: given in the matrix row's detail, dotted in the figure); adaptive "
        "methods: error against an rtol = 1e-11 run vs rtol (tolerance proportionality, not an order).",
        "",
        *rows, "",
        *_cross_text(d["cross"]), "",
        "![space convergence](figures/convergence_space.png)", "",
        "![time convergence](figures/convergence_time.png)",
    ])


def render_verify_energy(ctx, d) -> str:
    if d.get("unavailable"):
        return "## Verification: energy\n\n**Not available yet:** no formulation registered."
    ns, lam1 = d["ns"], d["lambda_1"]
    markers = marker_cycle(d["curves"])
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), constrained_layout=True)
    for name, c in d["curves"].items():
        axes[1].loglog(c.get("n", ns), c["residual"], marker=markers[name], label=f"{name}: slope {c['slope']:.2f}")
        if c["energy"] is not None:
            axes[0].semilogy(c["energy"]["t"], c["energy"]["G"], label=f"{name} (N = {c.get('n', ns)[-1]})")
    axes[0].set_xlabel("t"); axes[0].set_ylabel("G(t)")
    axes[0].set_title("Passive semicircle: elastic energy (Theta_energy)", fontsize=9)
    axes[0].legend(fontsize=7)
    axes[1].set_xlabel("N"); axes[1].set_ylabel("max |residual| / max D,  t in [0.001, 0.004]")
    axes[1].set_title("Energy identity residual vs N", fontsize=9)
    axes[1].legend(fontsize=7)
    save_figure(fig, ctx.figure_path("energy.png"))
    rate_rows = [f"| `{name}` | {', '.join(f'{v:.2f}' for v in r['rates'])} | {g(r['observed_order'])} | "
                 f"{r['extrapolated']:.2f} | {r['relative_error']:.1e} |" for name, r in d["rates"].items()]
    return "\n".join([
        "## Verification: energy identity, decay rate, invariances",
        "",
        "Passive relaxation of the semicircle (kappa0 = 0, `Theta_energy`, `energy`): G must not "
        "increase, and the residual of the energy identity dG/dt + int (kappa - kappa0) "
        "d_t kappa0 + D = 0 (`rftbench.diagnostics.energy_identity_residual`, 4th-order time "
        f"differences of 201 samples) must vanish under refinement (N = {ns}; fixed-step dt = "
        f"{d['dt']:g}; the first quarter of [0, 0.004], where the initial layer is not resolved by "
        "the samples, is excluded, both from the residual and from the max D it is divided by). "
        "For Method (b) the residual is the end half-cells' share of the continuum dissipation: "
        "the scheme's own energy identity (interior nodes only, eq. `method_b`) holds to its time "
        "error, and the half-cells are an O(ds) effect of the printed end treatment "
        "(`rftbench/formulations/method_b.py`, notes on 'Energy').",
        "",
        "![energy](figures/energy.png)",
        "",
        "Late-time decay rate of G for the semicircle (perturbation decay, `per_conv`): "
        f"2 lambda_1 = {2 * lam1:.4f}.",
        "",
        "| formulation | rate per N | observed order | Richardson | relative error |", "|---|---|---|---|---|",
        *rate_rows,
        "",
        "Invariances (report runner `_report_invariance`, wave test N = 16 to t = 0.05): rigid motion "
        "of the initial shape (rotation 0.9 rad, shift (0.4, -1.3)), mirror y -> -y (with kappa0 -> "
        "-kappa0) and reversal s -> 1-s (with kappa0 -> -kappa0(1-s)); max node deviations: "
        + "; ".join(f"{n} {tf} {g(dv, 2)}" for n, tf, dv in d["invariance"]) + ".",
    ])


def render_amplitude(ctx, d) -> str:
    if d.get("unavailable"):
        return f"## Amplitude sweep\n\n**Not available yet:** {d['unavailable']}."
    fixed, u_lin, p, floor, eps5 = d["fixed"], d["u_lin"], d["exponent"], d["floor"], d["eps5"]
    E, ratio, dev, sim_pts = d["eps"], d["ratio"], d["relative_difference"], d["simulate_points"]
    rows = []
    for r in d["rows"]:
        e, u = r["eps"], r["U"]
        rows.append(f"| {e:.4g} | {r['status']} ({r['iterations']} it.) | {g(u, 8)} | {g(u / e**2 if u is not None else None, 8)} | "
                    f"{g(u / e**2 / u_lin - 1 if u is not None else None, 3)} |")
    if d["simulate_ns"] is not None:
        n1, n2 = d["simulate_ns"]
        note_sim = (f"Time-stepping cross-check: method_a, rtol 1e-10, "
                    f"Richardson from N = {n1}, {n2}, U/eps^2 at eps = " +
                    ", ".join(f"{e:g}: {u / e**2:.8f}" for e, u in sim_pts) + ".")
    else:
        note_sim = "No time-stepping cross-check was run."
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.0), constrained_layout=True)
    ax = axes[0]
    ax.semilogx(E, ratio, "o-", label="nonlinear periodic orbit: <U>(eps)/eps^2")
    ax.axhline(u_lin, color="k", lw=1, label=f"linear theory <U> = {u_lin:.5f}")
    ax.axhspan(u_lin * 0.95, u_lin * 1.05, color="0.85", label="+-5 % of linear")
    if sim_pts:
        ax.semilogx([e for e, _ in sim_pts], [u / e**2 for e, u in sim_pts], "s", mfc="none",
                    label="method_a time stepping (Richardson in N)")
    if math.isfinite(eps5):
        ax.axvline(eps5, color="r", ls="--", lw=1, label=f"5 % departure at eps = {eps5:.2f}")
    ax.set_xlabel("forcing amplitude eps"); ax.set_ylabel("mean speed / eps^2")
    ax.set_title("Case 6: nonlinear mean speed vs the eps -> 0 oracle", fontsize=9)
    ax.legend(fontsize=7)
    ax = axes[1]
    ax.loglog(E, dev, "o-", label="|U/(eps^2 <U>) - 1|")
    if math.isfinite(p) and d["fit"] is not None:
        ax.loglog(E, np.exp(np.polyval(d["fit"], np.log(E))), "k--", lw=1, label=f"fit: slope {p:.2f}")
    if math.isfinite(floor) and floor > 0:
        ax.axhline(floor, color="0.5", ls=":", label=f"discretisation floor {floor:.0e}")
    ax.axhline(0.05, color="r", ls=":", lw=1, label="5 %")
    ax.set_xlabel("eps"); ax.set_ylabel("relative remainder")
    ax.set_title("Remainder of the linear limit", fontsize=9)
    ax.legend(fontsize=7)
    save_figure(fig, ctx.figure_path("amplitude.png"))
    return "\n".join([
        "## Amplitude sweep: nonlinear mean speed vs linear theory (`thm:swimming`)",
        "",
        f"Case 6 forcing scaled by eps (kappa0 -> eps kappa0), mean speed of the collocated periodic "
        f"orbit (spec `amplitude_case6_periodic`: N = {fixed['n']}, K = {fixed['intervals']}, Radau "
        f"d = {fixed['degree']}), {d['num']} log-spaced eps in [0.05, 2]; linear <U> = {u_lin:.9f}. "
        f"Remainder exponent p = {p:.3f} (U/eps^2 - <U> ~ eps^p, fit on eps <= 0.5); the nonlinear "
        f"speed parts from eps^2 <U> by 5 % at **eps = {eps5:.3g}** (`data/amplitude_sweep.json`). "
        + note_sim,
        "",
        "| eps | status | mean speed U | U/eps^2 | U/(eps^2 <U>) - 1 |", "|---|---|---|---|---|",
        *rows, "",
        "![amplitude](figures/amplitude.png)",
    ])
