"""Figures and Markdown of the section "Formulations of inextensibility compared"
(:mod:`rftbench.report.compute.inext`)."""
from __future__ import annotations

import math

from ..compute.inext import (COARSEN, EPS, ROBUST_COMPOSE_AFTER, ROBUST_COMPOSE_TOL, SEMI_T,
                             TARGETS)
from . import markers as marker_cycle
from ..context import cell
from ..io import pyplot, save_figure

__all__ = ["render_inextensibility"]


def _e(x, p=2):
    return "—" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{p}e}"


def _g(x, p=3):
    return "—" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{p}g}"


def _step_text(step) -> str:
    return ", ".join(f"{k} {v:g}" for k, v in step.items())


def _panels(d) -> list:
    """(title, {method: {"points", "front"}}) of the accuracy-per-cost figure."""
    out = [(f"case {case}: relative error of {c['what']}", c["paths"])
           for case, c in d["cases"].items() if c["paths"]]
    if d["semi_paths"]:
        out.append((f"semicircle: end-to-end at t = {SEMI_T:g}, relative error",
                    d["semi_paths"]))
    return out


def _wp_figure(ctx, d):
    plt = pyplot()
    panels = _panels(d)
    if not panels:
        return
    fig, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 4.3),
                             constrained_layout=True, squeeze=False)
    for ax, (title, paths) in zip(axes[0], panels):
        marks = marker_cycle(paths, "-")
        for m, path in paths.items():
            front = path["front"]
            if not front:
                continue
            line, = ax.loglog([p["wall"] for p in front], [max(p["error"], 1e-13) for p in front],
                              marks[m], label=m, ms=4)
            rest = [p for p in path["points"] if p["error"] is not None and p not in front]
            ax.loglog([p["wall"] for p in rest], [max(p["error"], 1e-13) for p in rest], ".",
                      color=line.get_color(), alpha=0.3, ms=3)
            for p in front:
                ax.annotate(str(p["n"]), (p["wall"], max(p["error"], 1e-13)), fontsize=6,
                            textcoords="offset points", xytext=(3, 2), color=line.get_color())
        for t in TARGETS:
            ax.axhline(t, color="grey", ls=":", lw=0.8)
        ax.set_xlabel("wall time (s, as recorded in the store)")
        ax.set_ylabel("relative error")
        ax.set_title(title + "\n(lines: cheapest path over N and step, labels N; dots: the "
                     "other runs)", fontsize=8)
        ax.legend(fontsize=7)
    save_figure(fig, ctx.figure_path("inext_work_precision.png"))


def _cond_figure(ctx, cond, h):
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5.6, 4.2), constrained_layout=True)
    marks = marker_cycle(cond, "-")
    for m, r in cond.items():
        if r["n"]:
            ax.loglog(r["n"], r["cond"], marks[m], ms=4,
                      label=f"{m}: slope {_g(r['slope'])}")
    ax.set_xlabel("N")
    ax.set_ylabel("1-norm condition number")
    ax.set_title(f"Per-step (Newton) matrix, case 6 straight start, h = {h:g}", fontsize=9)
    ax.legend(fontsize=7)
    save_figure(fig, ctx.figure_path("inext_conditioning.png"))


def _cond_lines(ctx, d) -> list:
    cond = d.get("conditioning")
    if not cond:
        return []
    _cond_figure(ctx, cond, d["cond_h"])
    out = ["", "### Conditioning of the per-step linear systems", "",
           "1-norm condition number of the matrix each formulation factorises per step "
           f"(`Formulation.step_matrix`: IDAS' BDF1 iteration matrix (1/h) I - f_x, -f_z; g_x, "
           f"g_z of its DAE, or the tension DAE's own Newton matrix), at the straight start of "
           f"case 6, t = 0, h = {d['cond_h']:g}; slope: least-squares fit of log cond against "
           "log N (an ODE stiff like N^4 gives ~4 once h N^4 >> 1; algebraic rows add their own "
           "scaling; the penalty's spring adds beta N^2).", "",
           "| method | N | size | cond_1 | slope in N |", "|---|---|---|---|---|"]
    for m, r in cond.items():
        if not r["n"]:
            out.append(f"| {m} | — | — | no per-step system | — |")
            continue
        out.append(f"| {m} | {', '.join(map(str, r['n']))} | {', '.join(map(str, r['size']))} "
                   f"| {', '.join(_e(c, 1) for c in r['cond'])} | {_g(r['slope'])} |")
    return out + ["", "![conditioning](figures/inext_conditioning.png)"]


def _beta_figure(ctx, pen):
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10.0, 4.0), constrained_layout=True)
    for case, r in pen["rates"].items():
        pts = [(b, e) for b, e in zip(r["betas"], r["errors"]) if e]
        axes[0].loglog([b for b, _ in pts], [e for _, e in pts], "o-",
                       label=f"{case}, N = {r['n']}: LS slope {r['slope']:.2f}")
    axes[0].set_xlabel("beta")
    axes[0].set_ylabel("|q(beta) - q(1e10)|")
    axes[0].set_title("Penalty: convergence to the inextensible limit", fontsize=9)
    axes[0].legend(fontsize=7)
    for case in sorted({s["case"] for s in pen["scan"]}):
        for n in pen["ns"]:
            rows = [s for s in pen["scan"] if s["case"] == case and s["n"] == n and s["ok"]]
            axes[1].semilogx([s["beta"] for s in rows], [s["steps"] for s in rows], "o-",
                             label=f"{case}, N = {n}")
    axes[1].set_xlabel("beta")
    axes[1].set_ylabel("IDAS steps")
    axes[1].set_ylim(bottom=0)
    axes[1].set_title("Penalty: cost vs beta (stiffness ~ beta N^2)", fontsize=9)
    axes[1].legend(fontsize=7)
    save_figure(fig, ctx.figure_path("inext_penalty_beta.png"))


def _curve_table(curves, what):
    """The fine-step curves ``curves`` {method: points} (the space error)."""
    out = [f"| method | step control | N | {cell(what)} | rel. error | wall (s) | steps |",
           "|---|---|---|---|---|---|---|"]
    for m, pts in curves.items():
        for p in pts:
            val = _g(p["value"], 9) if p["value"] is not None else f"failed ({p['status']})"
            out.append(f"| {m} | {_step_text(p['step'])} | {p['n']} | {val} | "
                       f"{_e(p['error'])} | {_g(p['wall'])} | {_g(p['steps'])} |")
    return out


def _front_table(paths):
    """Each formulation's cheapest path: the (N, step) runs of its Pareto front in (wall,
    error), and how many runs (and failures) it was drawn from."""
    out = ["| method | cheapest path: N, step -> rel. error at wall (s) | runs (failed) |",
           "|---|---|---|"]
    for m, path in paths.items():
        pts = "; ".join(f"N {p['n']}, {_step_text(p['step'])} -> {_e(p['error'], 1)} at "
                        f"{_g(p['wall'], 2)}" for p in path["front"]) or "none"
        failed = sum(p["error"] is None for p in path["points"])
        out.append(f"| {m} | {pts} | {len(path['points'])} ({failed}) |")
    return out


def _coarsen_text() -> str:
    return ", ".join(f"{k} x {', '.join(f'{f:g}' for f in fs)}" for k, fs in COARSEN.items())


def _penalty_lines(pen):
    out = ["", "### Penalty: the rate in beta, the cost in beta, the best beta per N", "",
           "Runs at a given modulus through the runner `penalty_beta` (rtol 1e-10). Errors "
           "against the same N at beta = 1e10 (the penalty error alone; the space error "
           "cancels):", "", "| quantity | N | beta | error | LS slope in beta | error x beta (median) |",
           "|---|---|---|---|---|---|"]
    for case, r in pen["rates"].items():
        what = ("semicircle end-to-end, t = 0.004" if case == "semicircle"
                else "case 6 D = x0(10) - x0(5)")
        out.append(f"| {what} | {r['n']} | {', '.join(f'{b:g}' for b in r['betas'])} | "
                   f"{', '.join(_e(e) for e in r['errors'])} | {_g(r['slope'])} | "
                   f"{_e(r['constant'])} |")
    out += ["", "Cost against beta (the stiffest rates grow like 4 (1 + gamma) beta N^2) and "
            "the stretch max|T|/beta:", "",
            "| quantity | N | beta | steps | wall (s) | stretch | rel. error vs converged |",
            "|---|---|---|---|---|---|---|"]
    for s in pen["scan"]:
        out.append(f"| {s['case']} | {s['n']} | {s['beta']:g} | {_g(s['steps'])} | "
                   f"{_g(s['wall'])} | {_e(s['stretch'])} | {_e(s['error'])} |")
    out += ["", "Best beta per N: the smallest beta of the scan meeting the target (the total "
            "error then includes the N's space error, so a target below that floor is not met "
            "at any beta), and the largest beta still within 1.5x the fewest steps (beyond it "
            "the round-off of the stiff Newton matrices costs steps):", "",
            "| quantity | N | target | smallest beta meeting it | error floor at this N | "
            "largest beta at no extra cost | fewest steps |", "|---|---|---|---|---|---|---|"]
    for b in pen["best"]:
        out.append(f"| {b['case']} | {b['n']} | {b['target']:g} | "
                   f"{_g(b['beta_min']) if b['beta_min'] else 'not met (space error)'} | "
                   f"{_e(b['error_floor'])} | {b['beta_max_cheap']:g} | {b['steps_min']} |")
    return out


def render_inextensibility(ctx, d) -> str:
    out = ["## Formulations of inextensibility compared", ""]
    if d.get("unavailable"):
        return "\n".join(out + ["**Not available:** no formulation registered."])
    q = ctx.quick
    _wp_figure(ctx, d)
    out += ["The paper leaves \"a more thorough comparison of different numerical "
            "implementations of fiber inextensibility\" for future work (end of Sec. "
            "`sec:numerics`). Every registered formulation runs the same problems here: by "
            "construction (tangent angle, `method_a*`), by a Lagrange multiplier (tension DAE, "
            "`method_b*`; curvature-tension, `spectral_ct`), or by a stretching penalty "
            "(`penalty`), and any formulation registered later. Each runs along the N ladder "
            "of the section (spectral methods: their declared ladder) with its declared fine "
            "step control (`Tuning.rtol_fine`, or `Tuning.dt_swim`"
            "), so the curves show the space error at a negligible time error; wall times are those recorded in the store (a shared "
            "2-core machine: noisy; the steps are the work counter).", "",
            *([f"**Quick mode** runs the tolerance-driven formulations only; not run here "
               f"(fixed-step, 5-35 s per 10-period run): {', '.join(d['skipped'])}. The full "
               "report runs them.", ""] if d.get("skipped") else []),
            "Both space and time are refined along each formulation's **cheapest path**: "
            "every N of its ladder also runs at coarser step controls "
            f"({_coarsen_text()} of the fine one), and the path is the lower envelope of all "
            "its runs in (wall, error), the runs no cheaper run beats in accuracy (the "
            "verdicts below read these paths). A coarse step whose time error happens to "
            "cancel part of the space error can sit on a path below the fine-step curve: the "
            "error is measured, not estimated. The tables list the fine-step curves (the "
            "space error) and then the paths.", ""]
    for case, c in d["cases"].items():
        out += [f"### Accuracy per cost: case {case}, {c['what']} from straight", ""]
        if c["ref"] is None:
            out += [f"**Not available:** no reference ({c['ref_how']}).", ""]
            continue
        out += [f"Reference {_g(c['ref'], 10)} ({c['ref_how']}).", "",
                *_curve_table(c["fine"], c["short"]), "", "Cheapest paths:", "",
                *_front_table(c["paths"]), ""]
    if len(d["cases"]) == 1:
        out += ["Case 7 (frame-free displacement) is in the full report only.", ""]
    if d["semi"]:
        out += [f"### Accuracy per cost: semicircle relaxation (kappa0 = 0), end-to-end "
                f"distance at t = {SEMI_T:g}", "",
                f"Reference {_g(d['semi_reference'], 10)}: method_a, Richardson of N = "
                f"{', '.join(map(str, d.get('semi_reference_ns', [])))} at rtol 1e-10 (its "
                f"estimate {_e(d['semi_reference_uncertainty'])}).", "",
                *_curve_table(d["semi"], "end-to-end"), "", "Cheapest paths:", "",
                *_front_table(d["semi_paths"]), ""]
    out += ["![accuracy per cost](figures/inext_work_precision.png)", "",
            "### Robustness", ""]
    rb = next(iter(d["robust"].values()))
    out += [f"Case 6 with eps kappa0, eps in {list(EPS[0 if q else 1])} (larger ones are not "
            f"tried after a failure), N = {rb['n']}, t in [0, {rb['t_end']:g}]"
            f"{f' (quick mode; the full report runs N = 64 over 10 periods, eps up to {EPS[1][-1]:g})' if q else ''}"
            "; and the smallest N of the ladder whose D is within 1 % of D_ref:", "",
            "| method | largest eps survived | first failure | smallest N within 1 % |",
            "|---|---|---|---|"]
    for m, r in d["robust"].items():
        f = r["first_failure"]
        ff = f"eps = {f['eps']:g}: {f['message'] or f['status']}" if f else "none"
        out.append(f"| {m} | {_g(r['largest'])} | {ff} | {_g(d['within_1pct'].get(m))} |")
    out += _robust_composition_lines(d["robust"])
    out += ["", "### Inextensibility drift", "",
            ("Quick mode: max_(t,i) ||X_i+1 - X_i| N - 1| over the 10-period case-6 runs at "
             "N = 32 above (the full report runs case 6 to t = 50)." if q else
             "max_(t,i) ||X_i+1 - X_i| N - 1| (or the formulation's own curve) over case 6 "
             "from straight to t = 50 (the runs of the section "
             "\"Swimmer numerics over 50 time units\", read from the store; a composed "
             "fixed-step run's maximum is over its 3 integrated periods, the later samples "
             "being rigid copies of the last one):"), "", "| method | N | t_end | max stretch |",
            "|---|---|---|---|"]
    for m, r in d["drift"].items():
        out.append(f"| {m} | {r['n']} | {r['t_end']:g} | {_e(r['value'])} |")
    out += _cond_lines(ctx, d)
    if d["penalty"]:
        _beta_figure(ctx, d["penalty"])
        out += _penalty_lines(d["penalty"])
        out += ["", "![penalty beta](figures/inext_penalty_beta.png)"]
    out += ["", "### Which formulation for what", "",
            "Derived from the numbers above by the stated criterion (no opinion enters); "
            "runner-up in brackets.", "", "| use | criterion | best | measured |",
            "|---|---|---|---|"]
    for v in d["verdicts"]:
        vals = ", ".join(f"{m} {_fmt_val(x)}" for m, x in sorted(
            v["values"].items(), key=lambda kv: (kv[1] is None, kv[1] or 0))[:4])
        best = v["best"] or "none met it"
        if v["runner_up"]:
            best += f" ({v['runner_up']})"
        out.append(f"| {v['use']} | {v['criterion']} | {best} | {vals} |")
    if d.get("not_converging"):
        out += ["", "Not candidates (a fine-step error that does not fall at every refinement "
                "in N until it is below 1e-6, on some problem above: a target met by a floor or "
                f"a cancellation is no recommendation): {', '.join(d['not_converging'])}."]
    return "\n".join(out)


def _fmt_val(x):
    if x is None:
        return "—"
    if isinstance(x, (tuple, list)):            # (-eps, wall at eps = 1)
        return f"eps {-x[0]:g}"
    return f"{x:.3g} s"


def _robust_composition_lines(robust) -> list:
    """What the robustness runs past eps = 1 composed (full mode, :data:`ROBUST_COMPOSE_AFTER`):
    the largest shape residual of a composed run and the runs integrated in full after all."""
    runs = [(m, x) for m, r in robust.items() for x in r["runs"] if x.get("composition")]
    if not runs:
        return []
    done = [(x["composition_residual"], m, x["eps"]) for m, x in runs
            if x["composition"] == "composed"]
    full = [f"{m} at eps = {x['eps']:g} ({x['composition']})" for m, x in runs
            if x["composition"].startswith("integrated in full")]
    res, m, eps = max(done) if done else (None, None, None)
    worst = (f"; the largest residual of the {len(done)} composed runs is {_e(res)} "
             f"({m}, eps = {eps:g})") if done else ""
    return ["", f"Past eps = 1 the runs integrate the first {ROBUST_COMPOSE_AFTER} periods and "
            "compose the rest from the last one's rigid motion when the shape one period apart "
            f"agrees to {ROBUST_COMPOSE_TOL:g} (max node distance; `simulate(compose_after=)`), "
            "else they integrate all 10: a failure is a failure within the integrated periods, "
            f"on the same output grid as the 10-period run{worst}. Integrated in full: "
            f"{'; '.join(full) if full else 'none'}."]
