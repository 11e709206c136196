"""Figure and Markdown of the nonlinear optimal forcing section."""
from __future__ import annotations

import numpy as np

from ..compute.nlopt import (DEPARTURE_FRACTION as W_FRACTION, FINE, K_MAX, W_K_MAX, coarse_step_text,
                            verify_vs_departure, window_text)
from ..context import fmt
from ..io import pyplot, save_figure
from ..status import ok, solved

TITLE = "## Nonlinear optimal forcing (beyond the paper; analogue of `optimization2`)"


def _row(s, ref=None) -> str:
    good = solved(s)        # shown also when only its verification disagrees
    ratio = s["mean_speed"] / s["linear_mean_speed"] if good else None
    dres = None
    if ref is not None and good and solved(ref):
        dres = "%.2g, %.2g" % tuple(abs(s[k] - ref[k]) / abs(s[k]) for k in ("mean_speed", "work_per_period"))
    if ref is not None and good and not ok(ref):        # shown, and said why it is not compared
        dres = ((f"{dres} " if dres else "")
                + f"(coarse step {'not run' if ref.get('not_run') else ref.get('status')})")
    return (f"| {s['amplitude']:.4g} | {s['status']} | {s.get('solver', 'ipopt')} {s['iterations']} | "
            f"{fmt(s['mean_speed'] if good else None)} | "
            f"{fmt(s['linear_mean_speed'])} | {fmt(ratio, 5)} | {fmt(s['nonlinear_speed_of_linear_optimum'])} | "
            f"{fmt(s['work_per_period'] if good else None)} | {fmt(s['linear_work'])} | "
            f"{fmt(s['coefficient_overlap_modulo_shift'] if good else None, 7)} | {fmt(s.get('verified_mean_speed'))} | "
            f"{fmt(s.get('verified_mean_speed_extrapolated'))} | {fmt(s.get('verified_relative_difference'), 2)} | "
            f"{dres or '—'} |")


def _coarse_text(res, ref_steps, grids) -> str:
    """The coarse (reference) grid's steps that are not compared with the run's, and why
    (:func:`~rftbench.report.compute.nlopt.coarse_step_text`)."""
    if ref_steps is None:
        return ""
    left = [f"A = {s['amplitude']:.4g}: {coarse_step_text(r)}" for s, r in zip(res["steps"], ref_steps)
            if not ok(r)]
    if not left:
        return ""
    return (f"Coarse grid N = {grids[1][0]}, K = {grids[1][1]}, steps left out of the resolution check: "
            + "; ".join(left) + ".")


def _solver_text(sv) -> str:
    """One sentence on the cross-check of the two solvers (``compute.nlopt._solver_check``)."""
    if not sv:
        return ""
    return (f"Cross-check ({sv['label']}): the same continuation by IPOPT on the full NLP (verification "
            f"off) agrees at "
            f"{sv['both']} of {sv['steps']} steps to max |U - U_ipopt| / |U| = {sv['worst']:.2g} "
            f"({sv['iterations'][0]} iterations against IPOPT's {sv['iterations'][1]}).")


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
    rows = ["| A | status | solver it | U_nonlin | U_lin A^2 | ratio | U_nonlin(linear opt.) | W_nonlin | W_lin A^2 | "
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
                   f"{s['mean_power'] / s['linear_work']:.4f} x the linear mean power A^2 W_lin; its coefficients, "
                   f"time-shifted to the linear optimum, overlap it with cosine {s['coefficient_overlap_modulo_shift']:.6f}.")
    res_note = (f"Resolution: N = {n}, K = {K}; quick mode has no second grid (the full report adds "
                f"N = {FINE[0]}, K = {FINE[1]} and shows the change)." if ref_steps is None else
                f"Resolution: N = {n}, K = {K}; last column = relative change of U_nonlin and W_nonlin against "
                f"N = {grids[1][0]}, K = {grids[1][1]}. W is not the objective and, unlike U, not "
                "stationary at the optimum: its change is not controlled like U's (compare the two numbers).")
    return "\n".join([
        TITLE, "",
        f"Maximise the leftward mean speed of the periodic orbit over a_k, b_k (k <= {K_MAX}) subject to "
        "sum a^2 = sum b^2 = A^2 (the norm-only variant of `optimization2`, whose linear optimum is case 8) on the "
        "collocation NLP (Chebyshev in s, Radau IIA d = 3 in time; `rftbench.optimize`) by Newton's method on its KKT "
        "conditions reduced to the coefficients (the orbit eliminated by the implicit function theorem, exact reduced "
        "Hessian; 'solver it' = solver and iterations of each step; `reduced`, or `ipopt` where the reduced Newton "
        f"failed), continued in A = {amps} from the linear optimum, each step started from the previous one "
        "(sweep runner `optimize`). " + _solver_text(d.get("solvers")) + " Speed U = D.e(theta_bar)/T (displacement per period along the mean orientation, "
        "invariant under time shifts), work W per period (eq. `work`). Linear predictions: A^2 U_lin, A^2 W_lin of the "
        "linear optimum (closed form). 'U_nonlin(linear opt.)': the nonlinear orbit of the scaled linear optimum's "
        "forcing (case 8 at A = 1). 'overlap mod shift': max over time shifts of the cosine between the nonlinear and "
        "the linear coefficient vectors (the raw cosine, in the JSON, drifts: the norm constraint fixes the phase only "
        f"weakly). Verification: `method_a` from a straight fibre, window {window_text(res['steps'])}, N = 128 and 64, "
        "Richardson-extrapolated with its declared order 2; 'rel. diff' = |U_ts,extrap - U_nonlin| / |U_nonlin|. " + res_note,
        "",
        *rows, "",
        summary, "",
        ("Quick mode stops at A = 1, the largest continuation amplitude N = K = 16 resolves (its time-stepper "
         "differs by 3.1e-3 relative at A = 2, above verify_rtol 1e-3; the full report shows that step on its "
         "coarse-grid reference). " if ctx.quick else "")
        + _coarse_text(res, ref_steps, grids),
        "",
        "![nonlinear optimum](figures/nonlinear_optimum.png)",
        "", render_work_optimum(ctx, d["work"]) if d.get("work") else "",
    ])


# ------------------------------------------------------------------ the work-constrained optimum
def _modes(a, b, s):
    r"""The temporal eigenmodes :math:`A(s)=\sum_ka_k\psi_k(s)`, :math:`B(s)=\sum_kb_k\psi_k(s)` of
    one harmonic (the paper's Figure of eq. ``optimization``): :math:`\kappa_0=A\cos\omega t-
    B\sin\omega t` (:func:`rftbench.model.eigen_combination`)."""
    from ...model import eigen_combination

    return eigen_combination(a)(s, 0), eigen_combination(b)(s, 0)


def _kappa0(a, b, s, t, omega=2 * np.pi):
    r""":math:`\kappa_0(s,t)=\sum_k(a_k\cos\omega t-b_k\sin\omega t)\psi_k(s)` (eq. ``kap0_form``, m = 1)."""
    A, B = _modes(a, b, s)
    return np.cos(omega * t) * A - np.sin(omega * t) * B


def _work_figure(ctx, w, name) -> None:
    """Ladder convergence, speed and efficiency vs amplitude, and the stroke kappa0(s, t)."""
    plt = pyplot()
    rows, ns = w["rows"], w["ladder"]
    fig, axes = plt.subplots(1, 4, figsize=(14, 3.2), constrained_layout=True)
    ax = axes[0]
    for A in sorted({r["amplitude"] for r in rows}):
        pts = [(r["n"], r["change_vs_finest"]) for r in rows if r["amplitude"] == A and np.isfinite(r["change_vs_finest"])]
        if pts:
            ax.plot(*zip(*pts), "o-", label=f"A = {A:.3g}")
    ax.axhline(W_FRACTION, color="gray", lw=1, ls=":")
    if any(np.isfinite(r["change_vs_finest"]) and r["change_vs_finest"] > 0 for r in rows):
        ax.set_yscale("log")
    ax.set_xlabel("N = K"); ax.set_title(f"|U_N - U_{ns[-1]}| / |U_opt - U_lin|", fontsize=8); ax.legend(fontsize=6)
    fin = [r for r in rows if r["n"] == ns[-1] and ok(r)]
    sw = {s["name"]: s for s in w.get("sweeps", [])}
    A = np.array([r["amplitude"] for r in fin])
    ax = axes[1]
    ax.plot(A, [r["mean_speed"] / r["linear_mean_speed"] for r in fin], "o-", label=f"ladder N = K = {ns[-1]}")
    ax.plot(A, [r["verified"] / r["linear_mean_speed"] if r["verified"] is not None else np.nan for r in fin], "k+",
            ms=10, label="time-stepper")
    if "nlopt_work" in sw:
        p = [q for q in sw["nlopt_work"]["points"] if q["mean_speed"] is not None]
        ax.plot([q["amplitude"] for q in p], [q["mean_speed"] / q["linear_mean_speed"] for q in p], "s--",
                label=f"sweep nlopt_work (N = K = {sw['nlopt_work'].get('n', '?')})")
    ax.set_xlabel("A (linear optimum at W*)"); ax.set_title("U_opt / U_lin at the same work", fontsize=8)
    ax.legend(fontsize=6)
    ax = axes[2]
    ax.plot(A, [r["mean_speed"] ** 2 / r["work_per_period"] for r in fin], "o-", label="nonlinear optimum")
    ax.plot(A, [r["linear_mean_speed"] ** 2 / r["work_per_period"] for r in fin], "s--", label="linear theory")
    ax.set_xlabel("A"); ax.set_title("efficiency U^2 / W", fontsize=8); ax.legend(fontsize=6)
    ax = axes[3]
    res = w["results"][ns[-1]]
    st = res.get("steps", [])
    if st and ok(st[-1]):
        s = np.linspace(0, 1, 101)
        sc = st[-1]["amplitude"] / res["amplitude"]
        for j, t in enumerate((0.0, 0.125, 0.25, 0.375)):
            col = f"C{j}"
            ax.plot(s, _kappa0(st[-1]["a"], st[-1]["b"], s, t), color=col, label=f"t = {t:g} T")
            ax.plot(s, _kappa0(np.asarray(res["linear_a"]) * sc, np.asarray(res["linear_b"]) * sc, s, t),
                    color=col, ls=":")
        ax.set_xlabel("s"); ax.legend(fontsize=6)
        ax.set_title(f"kappa0(s, t), A = {st[-1]['amplitude']:.3g} (dotted: linear optimum)", fontsize=7)
    save_figure(fig, ctx.figure_path(name))


def _stroke(q, ref=None):
    """A sweep point's coefficients / their norm, time-shifted onto ``ref`` (default: its own
    linear optimum's direction); speeds and works are invariant under the shift, which the work
    constraint leaves free up to the gauge, and so is the sign (a shift by half a period)."""
    from ...optimize import shifted_onto

    c = np.concatenate([q["a"], q["b"]])
    c = c / np.linalg.norm(c)
    if ref is None:
        ref = np.concatenate([q["linear_a"], q["linear_b"]])
    return shifted_onto(c, np.asarray(ref, dtype=float) / np.linalg.norm(ref))


def _sweeps_figure(ctx, sweeps, name) -> None:
    """Per sweep (columns): U_opt / U_lin, the speed itself, the efficiency U^2 / W against the
    swept parameter, and the strokes: the eigenmodes A(s), B(s) of each point (normalised; the
    first point time-shifted onto its linear optimum, the others onto the first)."""
    plt = pyplot()
    fig, axes = plt.subplots(4, len(sweeps), figsize=(4 * len(sweeps), 10.5), constrained_layout=True,
                             squeeze=False)
    sg = np.linspace(0, 1, 101)
    for j, sw in enumerate(sweeps):
        p = [q for q in sw["points"] if q["mean_speed"] is not None]
        x = [q[sw["axis"]] for q in p]
        ax = axes[0, j]
        ax.plot(x, [q["mean_speed"] / q["linear_mean_speed"] for q in p], "o-", label="nonlinear optimum")
        ax.plot(x, [q["verified"] / q["linear_mean_speed"] if q["verified"] is not None else np.nan for q in p],
                "k+", ms=10, label="time-stepper")
        ax.set_title(f"{sw['name']}: U_opt / U_lin", fontsize=8); ax.set_xlabel(sw["axis"]); ax.legend(fontsize=6)
        ax = axes[1, j]
        ax.plot(x, [-q["mean_speed"] for q in p], "o-", label="nonlinear optimum")
        ax.plot(x, [-q["linear_mean_speed"] for q in p], "s--", label="linear optimum (theory)")
        ax.set_title(f"{sw['name']}: leftward speed -U", fontsize=8); ax.set_xlabel(sw["axis"]); ax.legend(fontsize=6)
        ax = axes[2, j]
        ax.plot(x, [q["mean_speed"] ** 2 / q["work_per_period"] for q in p], "o-", label="nonlinear optimum")
        ax.plot(x, [q["linear_mean_speed"] ** 2 / q["linear_work"] for q in p], "s--", label="linear optimum")
        ax.set_title(f"{sw['name']}: efficiency U^2 / W", fontsize=8); ax.set_xlabel(sw["axis"]); ax.legend(fontsize=6)
        ax = axes[3, j]
        ref = None
        for i, q in enumerate(q for q in p if q.get("a") is not None):
            c = _stroke(q, ref)          # the first onto its linear optimum, the others onto it
            ref = c if ref is None else ref
            A, B = _modes(c[:c.size // 2], c[c.size // 2:], sg)
            ax.plot(sg, A, color=f"C{i}", label=f"{sw['axis']} = {q[sw['axis']]:g}")
            ax.plot(sg, B, color=f"C{i}", ls="--")
        ax.set_xlabel("s"); ax.legend(fontsize=6)
        ax.set_title(f"{sw['name']}: stroke A(s) solid, B(s) dashed (|c| = 1)", fontsize=8)
    save_figure(fig, ctx.figure_path(name))


def _paper_sizes_text(ps, work) -> list:
    """The work-constrained optimum at the paper's k_max, m_max (``compute.nlopt._paper_sizes``)."""
    rows = [f"#### The paper's sizes: k_max = {ps['k_max']}, m_max = {ps['m_max']} (eq. `optimization`)", "",
            f"The same problem, W = {work:g}, over a_(m,k), b_(m,k) for k <= {ps['k_max']} and m <= m_max "
            "(kappa0 = sum_m sum_k (a_(m,k) cos(m omega t) - b_(m,k) sin(m omega t)) psi_k(s)), one step from the "
            "linear optimum (for m_max = 3 too all in m = 1, as the paper finds), against m_max = 1; verified as "
            "above. 'share' = sqrt((|a_m|^2 + |b_m|^2) / |c|^2) per harmonic.", "",
            "| N = K | m_max | status | A | U_opt | U_lin | dep. / \\|U\\| | U_ts | \\|U_ts - U_opt\\| / dep. | "
            "share m = 1, 2, 3 | wall (s) |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in ps["rows"]:
        share = ", ".join(f"{x:.3g}" for x in r["harmonic_share"]) if r.get("harmonic_share") else "—"
        dep = r["departure"] / abs(r["mean_speed"]) if r["mean_speed"] is not None else None
        rows.append(f"| {r['n']} | {r['m_max']} | {r['status']} | {fmt(r['amplitude'], 4)} | "
                    f"{fmt(r['mean_speed'], 9)} | {fmt(r['linear_mean_speed'], 9)} | {fmt(dep, 3)} | "
                    f"{fmt(r['verified'], 9)} | {fmt(r['verify_vs_departure'], 2)} | {share} | "
                    f"{fmt(r['wall_time_s'], 3)} |")
    rows += [""] + [f"- N = K = {r['n']}, m_max = {r['m_max']}: **{r['status']}** — {r['message']}"
                    for r in ps["rows"] if not ok(r)]
    return rows


def render_work_optimum(ctx, w) -> str:
    """Markdown of the work-constrained optimum: the ladder table, figure, and the sweeps."""
    ns = w["ladder"]
    rows = ["| N = K | status | A | U_opt | U_lin (same W) | departure 1 - U_opt/U_lin | \\|U_N - U_fin\\| / dep. | "
            "U_ts | \\|U_ts - U_opt\\| / dep. | W |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in w["rows"]:
        rows.append(f"| {r['n']} | {r['status']} | {r['amplitude']:.3g} | {fmt(r['mean_speed'], 9)} | "
                    f"{fmt(r['linear_mean_speed'], 9)} | {fmt(1 - r['mean_speed'] / r['linear_mean_speed'], 3)} | "
                    f"{fmt(r['change_vs_finest'], 2)} | {fmt(r['verified'], 9)} | {fmt(r['verify_vs_departure'], 2)} | "
                    f"{fmt(r['work_per_period'], 6)} |")
    msgs = [f"- N = K = {n}: **{w['results'][n].get('status')}** — {w['results'][n].get('message')}" for n in ns]
    _work_figure(ctx, w, "nonlinear_optimum_work.png")
    out = [f"### Work-constrained optimum (analogue of `optimization`): W = {w['work']:g}, k_max = {W_K_MAX}, m_max = 1", "",
           f"Maximise the leftward speed over a_k, b_k (k <= {W_K_MAX}, one temporal harmonic) at nonlinear work "
           f"per period W = {w['work']:g} (a constraint of the NLP, so W > 0 at every accepted point; the time shift "
           "is fixed by sum a^2 = sum b^2), continued in the amplitude from the work-constrained linear optimum. "
           "This ladder runs k_max = 6, m_max = 1 (cheap enough for four grids and the continuation); the "
           "paper's k_max = 10, m_max = 3 follow below (" + ("not in quick mode: " if ctx.quick else "")
           + "k_max = 10 needs N = K >= 48, its optimum lives on psi_8..psi_10). "
           f"Grid ladder N = K = {', '.join(map(str, ns))} (Radau d = 3); 'dep.' = |U_opt - U_lin| on the finest grid. "
           f"Verification: method_a from a straight fibre, window "
           f"{window_text([s for r in w['results'].values() for s in r.get('steps', [])])}, N = {w['verify_n']} and "
           f"{w['verify_n'] // 2}, "
           f"IDA rtol 1e-11, Richardson-extrapolated (order 2). Required on the finest grid: the time-stepper and the "
           f"change against the second-finest grid within {W_FRACTION:g} of the departure (the changes falling along "
           "the ladder). Status: 'success' only when the solver converged *and* the time-stepper "
           "agrees within 1e-3 relative; a grid that does not resolve the optimum is 'failed', with the numbers kept.",
           "", *rows, "", *msgs, "", "![work-constrained optimum](figures/nonlinear_optimum_work.png)"]
    if w.get("paper_sizes"):
        out += ["", *_paper_sizes_text(w["paper_sizes"], w["work"])]
    if w.get("sweeps"):
        _sweeps_figure(ctx, w["sweeps"], "nonlinear_optimum_sweeps.png")
        grid = ", ".join(sorted({f"N = K = {sw.get('n')}" for sw in w["sweeps"]}))
        out += ["", "#### Optimal stroke vs work, gamma and amplitude (built-in sweeps, `rftbench sweep run NAME`)", "",
                f"Each point on {grid} (the ladder's finest grid), verified as above at N = 512, 256; 'dep.' = "
                "|U_opt - U_lin| at that point (the verification must resolve it to "
                f"{W_FRACTION:g}, a check per sweep). Figure, per sweep: U_opt / U_lin, the speed, the efficiency "
                "U^2 / W, and the strokes kappa0 = A(s) cos(omega t) - B(s) sin(omega t), A = sum a_k psi_k, "
                "B = sum b_k psi_k, normalised to |c| = 1 and time-shifted onto the sweep's first point "
                "(the first onto its linear optimum).", ""]
        for sw in w["sweeps"]:
            out += [f"*{sw['name']}*: {sw['description']}.", "",
                    f"| {sw['axis']} | status | A | U_opt | U_lin | U_opt/U_lin | U_ts | \\|U_ts - U_opt\\| / dep. | W | "
                    "U^2/W | U_lin^2/W_lin |", "|---|---|---|---|---|---|---|---|---|---|---|"]
            for q in sw["points"]:
                g = q["mean_speed"] is not None
                out.append(f"| {q[sw['axis']]:g} | {q['status']} | {fmt(q['amplitude'], 4)} | {fmt(q['mean_speed'], 8)} | "
                           f"{fmt(q['linear_mean_speed'], 8)} | {fmt(q['mean_speed'] / q['linear_mean_speed'] if g else None, 6)} | "
                           f"{fmt(q['verified'], 8)} | {fmt(verify_vs_departure(q), 2)} | "
                           f"{fmt(q['work_per_period'], 6)} | "
                           f"{fmt(q['mean_speed'] ** 2 / q['work_per_period'] if g else None, 6)} | "
                           f"{fmt(q['linear_mean_speed'] ** 2 / q['linear_work'] if q['linear_work'] else None, 6)} |")
            out.append("")
        out += ["![optimal stroke sweeps](figures/nonlinear_optimum_sweeps.png)"]
    else:
        out += ["", "Quick mode: one continuation step from the linear optimum, two grids, the time-stepper at "
                f"N = {w['verify_n']}, {w['verify_n'] // 2}; the full report runs the ladder N = K = 20 ... 32 at "
                "W = 1.6e-3 (A up to 1.98) and the sweeps vs work, gamma and amplitude (`nlopt_work`, `nlopt_gamma`, "
                "`nlopt_amplitude`)."]
    return "\n".join(out)
