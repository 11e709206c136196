r"""Figures and Markdown of the verification report of a user's problem.

:func:`render_problem_report` takes the plain data of
:func:`rftbench.report.user_compute.compute_problem_report` (nothing is computed here except
what a figure needs to be drawn) and writes ``figures/*.png`` under ``out_dir``.
"""
from __future__ import annotations

import math
from pathlib import Path

from .io import pyplot, save_figure

__all__ = ["render_problem_report", "SECTIONS"]

#: Section headings of the report, in order (tests look for them).
SECTIONS = ("## 1. Problem", "## 2. Linear theory", "## 3. Time-stepping convergence in N",
            "## 4. Periodic orbit by collocation", "## 5. Amplitude sweep vs linear theory",
            "## 6. Figures", "## 7. Verification matrix", "## How to read this")


def _f(x, digits: int = 10) -> str:
    """A number with ``digits`` significant digits; ``—`` for None."""
    if x is None:
        return "—"
    if isinstance(x, bool):
        return str(x)
    if isinstance(x, int):
        return str(x)
    return f"{x:.{digits}g}"


def _e(x) -> str:
    return "—" if x is None else f"{x:.3g}"


def _esc(text) -> str:
    """Escape ``|`` for a Markdown table cell."""
    return str(text).replace("|", "\\|")


def _mark(passed) -> str:
    return "skipped" if passed is None else ("PASS" if passed else "**FAIL**")


# --------------------------------------------------------------------------------------------
# figures
# --------------------------------------------------------------------------------------------
def _order(p, none_word: str) -> str:
    """A declared order for the text: the number, or ``none_word`` (spectral / adaptive)."""
    return none_word if p is None or (isinstance(p, float) and math.isinf(p)) else f"{p:g}"


def _fig_convergence(data, path) -> bool:
    cc = {r["method"]: r for r in data.get("cross_check", [])}
    ms = data["time_stepping"].get("methods", [])
    if not ms:
        return False
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.2, 4.2))
    ref_label = "|V_N - V_colloc|"
    for i, m in enumerate(ms):
        c = m["convergence"]["speed_magnitude"]
        row = cc.get(m["name"])
        if row is not None and any(e for e in row["errors"] if e is not None):
            ns, err = row["n"], row["errors"]
        else:            # no collocation reference: successive differences
            ref_label = "|V_N - V_{N/2}|"
            ns, err = c["n"][1:], [None if d is None else abs(d) for d in c["differences"]]
        pts = [(n, e) for n, e in zip(ns, err) if e is not None and e > 0]
        if not pts:
            continue
        x, y = zip(*pts)
        line, = ax.loglog(x, y, "o-", label=f"{m['name']} ({m['resolution']})")
        p = m["space_order"]
        if p is None or math.isinf(p):        # spectral: no algebraic guide line
            continue
        xr = [x[0], x[-1]]
        ax.loglog(xr, [y[0] * (xr[0] / xx) ** p for xx in xr], ":", color=line.get_color(),
                  label=f"N^-{p:g} (declared)")
    ax.set_xlabel("segments N")
    ax.set_ylabel(f"error of the speed {ref_label}")
    ax.set_title("time-stepping: error of |D|/T vs N")
    ax.legend(fontsize=7)
    save_figure(fig, path)
    return True


def _fig_amplitude(data, path) -> bool:
    a = data["amplitude_sweep"]
    rows = [r for r in a["rows"] if r["ratio"] is not None]
    if not rows:
        return False
    plt = pyplot()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(8.4, 3.6))
    eps = [r["eps"] for r in rows]
    ax1.plot(eps, [r["ratio"] for r in rows], "o-", label="collocation U(eps)/eps^2")
    ax1.axhline(a["linear_mean_speed"], color="k", ls="--", label="linear <U> (converged)")
    ax1.set_xlim(left=0.0)
    ax1.set_xlabel("amplitude eps")
    ax1.set_ylabel("U / eps^2")
    ax1.legend(fontsize=7)
    ax1.set_title(f"N = K = {a['n']}, degree {a['degree']}")
    pr = [(r["eps"], r["remainder"]) for r in rows if r["remainder"]]
    if pr:
        x, y = zip(*pr)
        ax2.loglog(x, y, "o-", label="|U/eps^2 - <U>_lin|")
        ax2.loglog(x, [y[0] * (xx / x[0]) ** 2 for xx in x], "k:", label="eps^2")
        ax2.set_xlabel("amplitude eps")
        ax2.legend(fontsize=7)
        q = a.get("exponent")
        ax2.set_title(f"remainder, fitted q = {_f(q, 3)}")
    save_figure(fig, path)
    return True


def _fig_snapshots(data, path) -> bool:
    sn = data.get("snapshots")
    if not sn:
        return False
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.2, 4.2))
    cmap = plt.get_cmap("viridis")
    t = sn["t"]
    t0, t1 = t[0], t[-1] if t[-1] > t[0] else t[0] + 1.0
    for ti, X in zip(t, sn["shapes"]):
        xs, ys = zip(*X)
        ax.plot(xs, ys, "-", color=cmap((ti - t0) / (t1 - t0)), lw=1.4)
        ax.plot(xs[0], ys[0], "o", color=cmap((ti - t0) / (t1 - t0)), ms=3)
    px, py = zip(*sn["path"])
    ax.plot(px, py, "k-", lw=0.7, alpha=0.6, label="basepoint X(0, t), whole run")
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(t0, t1))
    fig.colorbar(sm, ax=ax, label="t (last period)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title(f"{sn['method']}, N = {sn['n']}: shapes over the last period (dot: s = 0)")
    ax.legend(fontsize=7, loc="best")
    save_figure(fig, path)
    return True


# --------------------------------------------------------------------------------------------
# markdown
# --------------------------------------------------------------------------------------------
def _problem_md(d) -> list[str]:
    p = d["problem"]
    w = p.get("default_window")
    over = ", ".join(f"{k} = {v}" for k, v in d.get("overrides", {}).items()) or "none"
    return [SECTIONS[0], "",
            "| field | value |", "|---|---|",
            f"| name | {p['name']} |", f"| source | `{p.get('spec')}` |",
            f"| description | {p.get('description') or '—'} |",
            f"| gamma | {_f(p['gamma'])} |", f"| omega | {_f(p['omega'])} |",
            f"| period T | {_f(p['period'])} |", f"| forcing | `{p['forcing']}` |",
            f"| harmonics m | {', '.join(map(str, p['harmonics']))} |",
            f"| initial shape | {p['shape']} |",
            f"| t_end | {_f(p['default_t_end'])} ({_f(p['default_t_end'] / p['period'], 4)} periods) |",
            f"| window | {'—' if not w else f'[{_f(w[0])}, {_f(w[1])}]'} |",
            f"| overrides | {over} |",
            f"| fingerprint | `{p['fingerprint']}` |", ""]


def _linear_md(d) -> list[str]:
    L = d["linear"]
    out = [SECTIONS[1], "",
           "Linear theory is the eps -> 0 oracle (Thm. `thm:swimming`): the mean speed is "
           "O(eps^2), <U> = lim U(eps)/eps^2. The modal sums (eq. `swim_speed2`, `work`) are "
           "truncated at k_max eigenmodes; the converged value is the direct Chebyshev solve of "
           "eq. `theta_eqn2_2`, to which the sums converge like k_max^-2.", "",
           "| k_max | <U> (modal sum) | error vs converged | W (modal sum) |", "|---|---|---|---|"]
    for r, e in zip(L["rows"], L["modal_errors"]):
        out.append(f"| {r['k_max']} | {_f(r['mean_speed'])} | {_e(e)} | {_f(r['work'])} |")
    out += [f"| converged | {_f(L.get('mean_speed_converged'))} | 0 | {_f(L.get('work_converged'))} |",
            "", f"Displacement per period <U> T = {_f(L.get('displacement_per_period'))}; observed "
            f"modal order {_f(L.get('modal_order'), 3)} (expect 2)."]
    if L.get("non_swimmer"):
        out.append("**<U>_lin is zero to round-off: this stroke does not swim at second order.**")
    return out + [""]


def _ts_md(d) -> list[str]:
    ts = d["time_stepping"]
    out = [SECTIONS[2], ""]
    if ts.get("skipped"):
        return out + [f"Skipped: {ts['skipped']}.", ""]
    w = ts["window"]
    out += [f"Every registered formulation, from the initial shape to t_end = {_f(ts['t_end'])}; "
            f"<U> = mean speed over the window [{_f(w[0])}, {_f(w[1])}] (whole periods) along the "
            "window's mean body orientation. N doubles; the time resolution is fixed per method "
            "(column 'time'). Observed order p = log2(|v2 - v1| / |v3 - v2|) from the last three "
            "levels; the Richardson limit v3 + (v3 - v2)/(2^p_d - 1) uses the DECLARED space "
            "order p_d and is given only when |p - p_d| <= 0.5. A failed run shows its status. "
            "The time error is estimated at the finest N by halving dt (fixed steps, times "
            "2^q/(2^q - 1)) or by rtol/100 (adaptive).", ""]
    for m in ts["methods"]:
        c = m["convergence"]["mean_speed"]
        out += [f"### {m['name']} (declared space order {_order(m['space_order'], 'spectral')}, "
                f"time order {_order(m['time_order'], 'adaptive')}; time: {m['resolution']})", "",
                f"{m['description']}.", "",
                "| N | status | <U> | difference | \\|D\\|/T | x0(T2) - x0(T1) | end-to-end(t_end) | max inextensibility error | wall (s) |",
                "|---|---|---|---|---|---|---|---|---|"]
        diffs = [None] + c["differences"]
        for r, dd in zip(m["runs"], diffs):
            if not r["ok"]:
                out.append(f"| {r['n']} | **{r['status']}**: {_esc(r.get('message') or '')} | | | | | | | |")
                continue
            out.append(f"| {r['n']} | {r['status']} | {_f(r['mean_speed'])} | {_e(dd)} | "
                       f"{_f(r['speed_magnitude'])} | {_f(r['displacement_window'])} | "
                       f"{_f(r['end_to_end_final'])} | {_e(r['inextensibility_error_max'])} | "
                       f"{_f(r['wall_time_s'], 3)} |")
        out.append("")
        lines = []
        for q, label in (("mean_speed", "<U>"), ("speed_magnitude", "|D|/T"),
                         ("displacement_window", "x0(T2) - x0(T1)"),
                         ("end_to_end_final", "end-to-end(t_end)")):
            cq = m["convergence"][q]
            if cq["limit"] is not None:
                lines.append(f"* {label}: observed p = {_f(cq['observed_order'], 3)}; Richardson "
                             f"limit {_f(cq['limit'])} (error estimate {_e(cq['error_estimate'])}, "
                             f"N = {cq['n'][-2]}, {cq['n'][-1]}; time: {m['resolution']})")
            else:
                lines.append(f"* {label}: {cq['reason']}; finest value {_f(cq['finest'])} "
                             f"(N = {cq['n'][-1] if cq['n'] else '—'}), no limit")
        tc = m["time_check"]
        lines.append(f"* time error of <U> at N = {m['runs'][-1]['n']}: "
                     f"{_e(tc['error_estimate'].get('mean_speed'))} ({m['resolution']} vs "
                     f"{tc['resolution']}, status {tc['status']})")
        out += lines + [""]
    return out


def _colloc_md(d) -> list[str]:
    co = d["collocation"]
    out = [SECTIONS[3], "",
           "The T-periodic orbit (Thm. `thm:periodic`) by collocation: Chebyshev in s with N "
           f"intervals, K = N Radau intervals of degree {co['degree']} in time, Newton. "
           "<U> is the component of the displacement per period along the orbit's e_t(0,0) "
           "(the direction of Thm. `thm:swimming`); |D|/T is frame-independent.", "",
           "| N = K | status | iterations | <U> | difference | \\|D\\|/T | difference | rotation/period | W per period | wall (s) |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    d1 = [None] + co["mean_speed_differences"]
    d2 = [None] + co["speed_magnitude_differences"]
    for r, a, b in zip(co["rows"], d1, d2):
        if not r["ok"]:
            out.append(f"| {r['n']} | **{r['status']}**: {_esc(r.get('message') or '')} | | | | | | | | |")
            continue
        out.append(f"| {r['n']} | {r['status']} | {r['iterations']} | {_f(r['mean_speed'], 12)} | "
                   f"{_e(a)} | {_f(r['speed_magnitude'], 12)} | {_e(b)} | "
                   f"{_e(r['rotation_per_period'])} | {_f(r['work_per_period'])} | "
                   f"{_f(r['wall_time_s'], 3)} |")
    out += ["", "### Cross-check with the time-steppers", "",
            "The time-stepper starts from the initial shape; the transient decays like "
            "exp(-lambda_1 t), lambda_1 ~ 500, so after a fraction of a period the motion is "
            "periodic and the window (whole periods) measures the orbit. Compared: the "
            "frame-independent speed |D|/T (the two <U> project on different directions, an "
            "O(eps) angle apart). Time-stepper value: its Richardson limit in N (else its "
            "finest N). Uncertainty: the time-stepper's |v_fine - limit| (else its last "
            "difference) plus its time-error estimate plus the collocation's last difference. "
            "Passed if |diff| <= 3 x uncertainty, or the two agree to 1e-6 relative, or both are "
            "below 1e-6 body lengths per period.", "",
            "| method | time-stepper \\|D\\|/T | from | collocation \\|D\\|/T | difference | uncertainty | time-stepper <U> | collocation <U> | check |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    for r in d.get("cross_check", []):
        out.append(f"| {r['method']} | {_f(r['time_stepper'])} | "
                   f"{'Richardson limit' if r['used_limit'] else 'finest N'} | "
                   f"{_f(r['collocation'])} | {_e(r['difference'])} | {_e(r['uncertainty'])} | "
                   f"{_f(r['mean_speed_time_stepper'])} | {_f(co.get('mean_speed'))} | "
                   f"{_mark(r['passed'])} |")
    return out + [""]


def _sweep_md(d) -> list[str]:
    a = d["amplitude_sweep"]
    out = [SECTIONS[4], "",
           "Periodic orbits at kappa0 -> eps kappa0 (collocation, N = K = "
           f"{a['n']}, degree {a['degree']}). Thm. `thm:swimming`: U(eps) = eps^2 <U>_lin + "
           "O(eps^4), so U/eps^2 -> <U>_lin and the remainder |U/eps^2 - <U>_lin| ~ eps^q with "
           f"q = 2. <U>_lin = {_f(a['linear_mean_speed'])} (converged linear theory of the "
           "unscaled problem).", ""]
    if a.get("skipped"):
        out += [f"**{a['skipped']}.**", ""]
    out += ["| eps | status | U(eps) | U/eps^2 | \\|U/eps^2 - <U>_lin\\| |", "|---|---|---|---|---|"]
    for r in a["rows"]:
        out.append(f"| {_f(r['eps'])} | {r['status']} | {_f(r['mean_speed'])} | "
                   f"{_f(r['ratio'])} | {_e(r['remainder'])} |")
    if a.get("exponent") is not None:
        out += ["", f"Fitted exponent q = {_f(a['exponent'], 4)} (least squares over all "
                "amplitudes; expect 2)."]
    return out + [""]


def _matrix_md(d) -> list[str]:
    out = [SECTIONS[6], "", "| subject | check | value | result | detail |", "|---|---|---|---|---|"]
    for c in d["checks"]:
        v = c["value"]
        out.append(f"| {_esc(c['subject'])} | {_esc(c['check'])} | "
                   f"{_f(v, 4) if not isinstance(v, str) else v} | {_mark(c['passed'])} | "
                   f"{_esc(c['detail'])} |")
    n_fail = sum(c["passed"] is False for c in d["checks"])
    out += ["", f"{len(d['checks'])} checks, {n_fail} failed."]
    return out + [""]


HOW_TO_READ = (
    "Each section answers one question with its resolution stated beside every number. "
    "Linear theory (Sec. 2) is exact as eps -> 0 and independent of every discretisation; "
    "the amplitude sweep (Sec. 5) shows how far the stroke is from that limit (U/eps^2 should "
    "approach <U>_lin with a remainder ~ eps^2). The time-steppers (Sec. 3) are verified by "
    "their own convergence: an observed order close to the declared one means the runs are in "
    "the asymptotic range, so the Richardson limit and its error estimate can be trusted; "
    "otherwise no limit is given. Halving the time step (or tightening rtol) bounds the time "
    "error that an N ladder cannot see. The collocation (Sec. 4) converges spectrally in N = K "
    "and computes the periodic orbit directly; agreement of |D|/T with each time-stepper within "
    "the combined uncertainty is an independent check of both. A FAIL in the matrix is a "
    "finding, not a crash: read its detail (for a formulation of declared order 1 whose "
    "observed order is higher, the error is not yet dominated by its leading term). Numbers "
    "are in the units of the problem (filament length 1, the drag coefficient and bending "
    "stiffness scaled out).")


def render_problem_report(data: dict, out_dir) -> str:
    """Write ``out_dir/figures/*.png`` and return the report's Markdown.

    Parameters
    ----------
    data : dict
        :func:`rftbench.report.user_compute.compute_problem_report` output.
    out_dir : path
        Report folder (figures are linked relative to it).
    """
    out = Path(out_dir)
    figs = out / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    made = {"convergence": _fig_convergence(data, figs / "convergence.png"),
            "amplitude": _fig_amplitude(data, figs / "amplitude.png"),
            "snapshots": _fig_snapshots(data, figs / "snapshots.png")}
    p = data["problem"]
    n_fail = sum(c["passed"] is False for c in data["checks"])
    head = [f"# Verification report: {p['name']}", "",
            f"{'Quick' if data['quick'] else 'Full'} mode; computed in "
            f"{_f(data['wall_time_s'], 3)} s ({sum(not r['cached'] for r in data['runs'])} runs "
            f"computed, {sum(r['cached'] for r in data['runs'])} from the store). "
            f"{len(data['checks'])} checks, {n_fail} failed (Sec. 7).", ""]
    fig_md = [SECTIONS[5], ""]
    captions = {"convergence": "Error of the speed |D|/T vs N for every formulation (against "
                               "the collocation value; dotted: the declared order).",
                "amplitude": "U(eps)/eps^2 vs eps with the linear <U>, and the remainder.",
                "snapshots": "Shapes over the last period coloured by time, and the "
                             "basepoint path of the whole run (finest method_a run)."}
    for k, ok in made.items():
        fig_md += ([f"![{k}](figures/{k}.png)", "", captions[k], ""] if ok
                   else [f"({k}: no data to draw)", ""])
    parts = (head + _problem_md(data) + _linear_md(data) + _ts_md(data) + _colloc_md(data)
             + _sweep_md(data) + fig_md + _matrix_md(data) + [SECTIONS[7], "", HOW_TO_READ, ""])
    return "\n".join(parts)
