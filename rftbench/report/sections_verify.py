r"""Report sections: the verification matrix of every registered formulation, the convergence
figures and the amplitude sweep (linear theory as the eps -> 0 oracle).

Conventions (GUIDE sec. 4):

* **Orders** are least-squares slopes of log(error) against log(h) over >= 4 refinements
  (factor 2), computed in code (:func:`_fit`), separately from the plots.  Errors are
  **successive differences** ``|q_h - q_{h/2}|`` (no reference bias: a fine reference would
  carry its own error); points at the round-off floor (< ``FLOOR``) are dropped and counted.
  Pass window: declared order +- ``ORDER_WINDOW`` (0.15).
* **Space** and **time** are refined separately: the space study holds the time error far below
  the space error (adaptive: tight rtol; fixed-step: a fixed small dt, with the time error at the
  finest N measured by halving dt and reported as its own row); the time study fixes N.
* Fixed-step time orders are measured on the curvature at t = 0.17 of the Appendix wave test
  and on displacement differences x0(0.17) - x0(0.085): both are free of the rigid offset the
  initial layer leaves in the positions.  Adaptive methods get a *tolerance proportionality*
  row (slope of error vs rtol), not an order.
* Cross-method checks compare values **extrapolated in N** (Richardson with the measured order),
  with the difference compared with the estimated remaining discretisation error.
* Every solve goes through ``ctx.compute`` (the sweep store), including the invariance solves,
  which use the report's own runner ``_report_invariance`` (registered here; the ``simulate``
  runner has no initial-shape parameter).
"""
from __future__ import annotations

import inspect
import math

import numpy as np

from ..sweep.runners import Param, register_runner
from .build import formulations, richardson, section
from .io import pyplot, save_figure

ORDER_WINDOW = 0.15
FLOOR = 1e-12          # successive differences below this are round-off, not discretisation
#: floor of position differences of the fixed-step methods: their Newton iteration stops on a
#: step of 1e-10 (length units, method_b ``newton_tol``), so differences below 10x that are
#: solver noise, not time-discretisation error
FLOOR_NEWTON = 1e-9
T_WAVE = 0.17          # Appendix wave test end time (app:num)
STEPS_SPACE = {True: 500, False: 1000}   # fixed steps over [0, 0.17] in the space study (quick, full)
REFINED = {True: (48, 16), False: (64, 32)}   # (N, K) of the collocation refinement checks
TOL_PROP = (0.75, 1.25)  # documented window of the error-vs-rtol slope (tolerance proportionality)
TOL_PROP_FACTOR = 50.0   # and |error| <= 50 rtol (as the unit test)


# ------------------------------------------------------------------------------- helpers
def _ok(res) -> bool:
    return res is not None and res.get("status") in (0, "ok", "converged")


def _run(ctx, command, params):
    """``ctx.compute`` returning ``(result, arrays)``; a failed point gives ``(result, None)``."""
    res, arr = ctx.compute(command, params)
    return res, (arr if _ok(res) else None)


def _sim(ctx, case, method, n, t_end, **kw):
    p = {"case": case, "method": method, "n": int(n), "t_end": float(t_end)}
    p.update({k: v for k, v in kw.items() if v is not None})
    return _run(ctx, "simulate", p)


def _fit(h, err, floor=FLOOR):
    """Least-squares slope of log err vs log h, dropping non-finite and floor points (<= floor).
    Returns ``(slope, n_used, n_dropped)``; slope is nan with fewer than 3 usable points."""
    h, err = np.asarray(h, float), np.asarray(err, float)
    keep = np.isfinite(err) & (err > floor)
    if keep.sum() < 3:
        return float("nan"), int(keep.sum()), int((~keep).sum())
    return float(np.polyfit(np.log(h[keep]), np.log(err[keep]), 1)[0]), int(keep.sum()), int((~keep).sum())


def _g(x, p=3):
    return "—" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{p}g}"


def _errs(vals):
    return ", ".join(_g(v, 2) for v in vals)


def _supports(name: str) -> bool:
    """Whether ``simulate_result`` declares the extension keyword ``name``."""
    try:
        from ..commands.simulate import simulate_result
    except ImportError:
        return False
    return name in inspect.signature(simulate_result).parameters


def _space_kw(cls, quick):
    if "rtol" in cls.step_modes:
        return {"rtol": 1e-10}
    return {"dt": T_WAVE / STEPS_SPACE[quick]}


# ------------------------------------------------------------------ invariance runner
@register_runner("_report_invariance", params=(
    Param("case", "str", "wave"),
    Param("method", "str"),
    Param("n", "int", 16, minimum=4),
    Param("t_end", "float", 0.05, minimum=0.0, exclusive=True),
    Param("transform", "str", choices=("rigid", "mirror", "reverse")),
    Param("rtol", "float", None, nullable=True, minimum=0.0, exclusive=True),
    Param("dt", "float", None, nullable=True, minimum=0.0, exclusive=True),
), description="report: solution of a transformed problem vs the transformed solution",
    replace=True)
def _run_invariance(p):
    r"""Max node deviation between the solution of a transformed problem and the transformed
    solution, at ``t_end``:

    * ``rigid``: shape rotated by 0.9 rad and shifted by (0.4, -1.3) (``rigid_motion_shape``);
      expect :math:`R\mathbf X+\mathbf b`.
    * ``mirror``: reflection y -> -y: :math:`\theta\to-\theta`, :math:`\kappa_0\to-\kappa_0`;
      expect :math:`(x,-y)`.
    * ``reverse``: parametrisation s -> 1-s: :math:`\tilde\theta(s)=\theta(1-s)+\pi`,
      :math:`\tilde\kappa_0(s,t)=-\kappa_0(1-s,t)`, basepoint X(1); expect the nodes reversed.
    """
    from .. import diagnostics as dg
    from ..cases import get_case
    from ..formulations import get_formulation
    from ..model import Combination, Poly, Reflected, Shape

    c = get_case(p["case"])
    cls = get_formulation(p["method"])
    T = p["t_end"]
    kw = {"rtol": p["rtol"], "dt": p["dt"]}
    base = cls(p["n"], c.params, c.forcing).solve(c.shape, (0.0, T), t_eval=[0.0, T], **kw)
    X = base.X[-1]
    if p["transform"] == "rigid":
        angle, shift = 0.9, (0.4, -1.3)
        shape, forcing = dg.rigid_motion_shape(c.shape, angle, shift), c.forcing
        expect = dg.apply_rigid_motion(X, angle, shift)
    elif p["transform"] == "mirror":
        shape = Shape(Combination(((-1.0, c.shape.theta),)), (c.shape.X0[0], -c.shape.X0[1]), "mirrored")
        forcing = c.forcing.scaled(-1.0)
        expect = X * np.array([1.0, -1.0])
    else:
        end = c.shape.positions([1.0])[0]
        shape = Shape(Combination(((1.0, Reflected(c.shape.theta)), (1.0, Poly((math.pi,))))),
                      (float(end[0]), float(end[1])), "reversed")
        forcing = c.forcing.reflected().scaled(-1.0)
        expect = X[::-1]
    moved = cls(p["n"], c.params, forcing).solve(shape, (0.0, T), t_eval=[0.0, T], **kw)
    ok = base.success and moved.success
    dev = float(np.max(np.abs(moved.X[-1] - expect))) if ok else None
    return {"status": 0 if ok else -1, "message": base.message if not base.success else moved.message,
            "max_deviation": dev, "scale": float(np.max(np.abs(X))),
            "wall_time_s": base.wall_time_s + moved.wall_time_s}, None


# --------------------------------------------------------------------- space and time
@section(70, "verify_orders")
def verify_orders(ctx) -> str:
    meths = formulations()
    if not meths:
        return "## Verification: convergence orders\n\n**Not available yet:** no formulation registered."
    q = ctx.quick
    ns_wave = [16, 32, 64, 128, 256] if q else [16, 32, 64, 128, 256, 512]
    ns_c6 = [8, 16, 32, 64, 128] if q else [16, 32, 64, 128, 256, 512]
    data = {"wave": {}, "case6": {}, "time": {}, "tolerance": {}}
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.0), constrained_layout=True)
    markers = dict(zip(meths, "osd^v<>"))

    # -- space, Appendix wave test: X(., 0.17), max over the coarse nodes ----------------
    wave_X = {}
    for name, cls in meths.items():
        kw = _space_kw(cls, q)
        Xs = []
        for n in ns_wave:
            res, arr = _sim(ctx, "wave", name, n, T_WAVE, **kw)
            Xs.append(arr["X"][-1] if arr is not None else None)
        wave_X[name] = dict(zip(ns_wave, Xs))
        d = [float(np.max(np.abs(a - b[::2]))) if a is not None and b is not None else float("nan")
             for a, b in zip(Xs[:-1], Xs[1:])]
        slope, used, dropped = _fit(ns_wave[:-1], d)
        p = -slope
        data["wave"][name] = {"n": ns_wave, "successive_differences": d, "order": p}
        ctrl = f"rtol {kw['rtol']:g}" if "rtol" in kw else f"dt {kw['dt']:.3g} ({STEPS_SPACE[q]} steps)"
        ctx.check(name, f"space order, wave test X(s,0.17) (declared {cls.space_order:g})", p,
                  abs(p - cls.space_order) <= ORDER_WINDOW,
                  f"LS slope of max|X_N - X_2N| over N = {ns_wave[0]}..{ns_wave[-1]} ({used} differences"
                  f"{f', {dropped} dropped at the floor' if dropped else ''}): {_errs(d)}; {ctrl}; "
                  f"window +-{ORDER_WINDOW}")
        ax = axes[0]
        ax.loglog(ns_wave[:-1], d, marker=markers[name], label=f"{name}: slope {-p:.2f} (declared -{cls.space_order:g})")
        # the time error held below the space error (fixed-step methods): halve dt at finest N
        if "dt" in kw:
            nf = ns_wave[-1]
            _, arr2 = _sim(ctx, "wave", name, nf, T_WAVE, dt=kw["dt"] / 2)
            if arr2 is not None and Xs[-1] is not None and math.isfinite(d[-1]):
                et = float(np.max(np.abs(Xs[-1] - arr2["X"][-1])))
                ratio = et / d[-1]
                ctx.check(name, "space study: time error / space error at finest N", ratio, ratio < 0.1,
                          f"|X(dt) - X(dt/2)| = {et:.2e} at N = {nf}, dt = {kw['dt']:.3g}, vs "
                          f"|X_{nf // 2} - X_{nf}| = {d[-1]:.2e}; required < 0.1")
            else:
                ctx.check(name, "space study: time error / space error at finest N", float("nan"), False,
                          "a run failed")
    axes[0].set_xlabel("N (coarser of the pair)")
    axes[0].set_ylabel("max |X_N - X_2N| at t = 0.17")
    axes[0].set_title("Appendix wave test: successive differences in N\n(method_b and method_b_bdf2 share "
                      "the spatial scheme: their curves overlap)", fontsize=9)
    axes[0].legend(fontsize=7)

    # -- space, case 6: observed displacement x0(10) - x0(5) (adaptive methods) -----------
    c6 = {}
    skipped = []
    for name, cls in meths.items():
        if "rtol" not in cls.step_modes:
            skipped.append(name)
            continue
        D = []
        for n in ns_c6:
            res, _ = _sim(ctx, "6", name, n, 10.0, window=[5.0, 10.0], rtol=1e-10)
            D.append(res.get("displacement_window") if _ok(res) else None)
        c6[name] = D
        d = [abs(a - b) if a is not None and b is not None else float("nan") for a, b in zip(D[:-1], D[1:])]
        slope, used, dropped = _fit(ns_c6[:-1], d)
        p = -slope
        data["case6"][name] = {"n": ns_c6, "displacement": D, "successive_differences": d, "order": p}
        ctx.check(name, f"space order, case 6 x0(10)-x0(5) (declared {cls.space_order:g})", p,
                  abs(p - cls.space_order) <= ORDER_WINDOW,
                  f"LS slope of |D_N - D_2N| over N = {ns_c6[0]}..{ns_c6[-1]}: {_errs(d)}; rtol 1e-10; "
                  f"D_N = {', '.join(_g(v, 8) for v in D)}")
        axes[1].loglog(ns_c6[:-1], d, marker=markers[name], label=f"{name}: slope {-p:.2f}")
    axes[1].set_xlabel("N (coarser of the pair)")
    axes[1].set_ylabel("|D_N - D_2N|,  D = x0(10) - x0(5)")
    axes[1].set_title("Case 6 observed displacement (tab:comparison window), adaptive methods\n"
                      "(a dip marks a sign change of D_N - D_2N: not yet asymptotic)", fontsize=9)
    axes[1].legend(fontsize=7)
    save_figure(fig, ctx.figure_path("convergence_space.png"))

    # -- time: fixed-step methods at N = 32 on the wave test ------------------------------
    # dt <= 1/lambda_1 (lambda_1 dt <= 1, the asymptotic range of the slowest mode): m >= 86
    ms = [100, 200, 400, 800, 1600] if q else [100, 200, 400, 800, 1600, 3200]
    fixed = [m for m, c in meths.items() if "dt" in c.step_modes]
    adaptive = [m for m, c in meths.items() if "rtol" in c.step_modes]
    fig2, ax2 = plt.subplots(1, 2, figsize=(11, 4.0), constrained_layout=True)
    n_t = 32
    for name in fixed:
        cls = meths[name]
        K, Dm = [], []
        for m in ms:
            _, arr = _sim(ctx, "wave", name, n_t, T_WAVE, dt=T_WAVE / m)
            if arr is None:
                K.append(None); Dm.append(None)
                continue
            t = arr["t"]
            i1 = int(np.argmin(np.abs(t - T_WAVE / 2)))
            K.append(arr["kappa"][-1]); Dm.append(arr["X"][-1, 0] - arr["X"][i1, 0])
        dts = [T_WAVE / m for m in ms]
        dk = [float(np.max(np.abs(a - b))) if a is not None and b is not None else float("nan") for a, b in zip(K[:-1], K[1:])]
        dd = [float(np.max(np.abs(a - b))) if a is not None and b is not None else float("nan") for a, b in zip(Dm[:-1], Dm[1:])]
        pk, uk, xk = _fit(dts[:-1], dk)
        pd, ud, xd = _fit(dts[:-1], dd, FLOOR_NEWTON)
        data["time"][name] = {"dt": dts, "kappa_differences": dk, "displacement_differences": dd,
                              "order_kappa": pk, "order_displacement": pd}
        decl = cls.time_order
        for what, p, dv, x, fl in (("curvature kappa(s,0.17)", pk, dk, xk, FLOOR),
                                   ("displacement x0(0.17)-x0(0.085)", pd, dd, xd, FLOOR_NEWTON)):
            ctx.check(name, f"time order, wave test {what} (declared {decl:g})", p,
                      decl is not None and abs(p - decl) <= ORDER_WINDOW,
                      f"N = {n_t}, dt = 0.17/m, m = {ms[0]}..{ms[-1]}; LS slope of successive "
                      f"differences: {_errs(dv)}"
                      + (f" ({x} below the floor {fl:.0e} dropped)" if x else "")
                      + f"; window +-{ORDER_WINDOW}")
        ln, = ax2[0].loglog(dts[:-1], dk, marker=markers[name], label=f"{name}: kappa, slope {pk:.2f}")
        ax2[0].loglog(dts[:-1], dd, marker=markers[name], ls="--", color=ln.get_color(), mfc="none",
                      label=f"{name}: x0 difference, slope {pd:.2f}")
    ax2[0].set_xlabel("dt (coarser of the pair)")
    ax2[0].set_ylabel("max |q_dt - q_dt/2|")
    ax2[0].set_title(f"Fixed-step time convergence, wave test, N = {n_t}", fontsize=9)
    if fixed:
        ax2[0].legend(fontsize=7)
    # -- tolerance proportionality of adaptive methods (case 6, N = 32) -------------------
    rtols = [1e-5, 1e-6, 1e-7, 1e-8] if q else [1e-5, 1e-6, 1e-7, 1e-8, 1e-9]
    for name in adaptive:
        ref, _ = _sim(ctx, "6", name, 32, 10.0, window=[5.0, 10.0], rtol=1e-11)
        E = []
        for r in rtols:
            res, _ = _sim(ctx, "6", name, 32, 10.0, window=[5.0, 10.0], rtol=r)
            E.append(abs(res["displacement_window"] - ref["displacement_window"])
                     if _ok(res) and _ok(ref) else float("nan"))
        slope, used, _ = _fit(rtols, E)
        worst = max(e / r for e, r in zip(E, rtols)) if all(map(math.isfinite, E)) else float("nan")
        data["tolerance"][name] = {"rtol": rtols, "error": E, "slope": slope, "max_error_over_rtol": worst}
        ctx.check(name, "tolerance proportionality: slope of error vs rtol (not an order)", slope,
                  TOL_PROP[0] <= slope <= TOL_PROP[1] and worst <= TOL_PROP_FACTOR,
                  f"case 6 x0(10)-x0(5), N = 32, error vs rtol = 1e-11 run: {_errs(E)} at rtol "
                  f"{_errs(rtols)}; max error/rtol = {_g(worst)}; documented window slope in "
                  f"[{TOL_PROP[0]}, {TOL_PROP[1]}] and error <= {TOL_PROP_FACTOR:g} rtol")
        ax2[1].loglog(rtols, E, marker=markers[name], label=f"{name}: slope {slope:.2f}")
    r_ = np.array(rtols)
    ax2[1].loglog(r_, r_, "k:", label="error = rtol")
    ax2[1].set_xlabel("rtol"); ax2[1].set_ylabel("|D(rtol) - D(1e-11)|")
    ax2[1].set_title("Adaptive methods: tolerance proportionality (case 6, N = 32)", fontsize=9)
    ax2[1].legend(fontsize=7)
    save_figure(fig2, ctx.figure_path("convergence_time.png"))

    # -- cross-method agreement of converged values --------------------------------------
    cross = _cross_checks(ctx, meths, wave_X, ns_wave, data, c6, ns_c6, REFINED[q])
    ctx.save_json("verify_orders.json", data)
    rows = ["| formulation | declared space / time | wave: space order | case 6: space order | time order (kappa / x0) | rtol slope |",
            "|---|---|---|---|---|---|"]
    for name, cls in meths.items():
        w = data["wave"].get(name, {}).get("order")
        c = data["case6"].get(name, {}).get("order")
        t = data["time"].get(name, {})
        tol = data["tolerance"].get(name, {}).get("slope")
        rows.append(f"| `{name}` | {cls.space_order:g} / {_g(cls.time_order)} | {_g(w)} | {_g(c)} | "
                    f"{_g(t.get('order_kappa'))} / {_g(t.get('order_displacement'))} | {_g(tol)} |")
    return "\n".join([
        "## Verification: convergence orders and cross-method agreement",
        "",
        "Orders are least-squares slopes of **successive differences** |q_h - q_{h/2}| (no fine "
        "reference) over >= 4 refinements by 2, window +-0.15 around the declared order (rows "
        "in the verification matrix); differences at the floor (< 1e-12; < 1e-9 for positions of "
        "the fixed-step methods, 10x their Newton step tolerance) are dropped and counted. Space: the Appendix wave test X(s, 0.17) for every "
        f"formulation (N = {ns_wave[0]}..{ns_wave[-1]}; adaptive methods at rtol 1e-10, fixed-step "
        f"at dt = 0.17/{STEPS_SPACE[q]}, their time error measured separately at the finest N), and "
        f"the case 6 observed displacement over [5, 10] for the adaptive methods (N = {ns_c6[0]}.."
        f"{ns_c6[-1]}, rtol 1e-10; fixed-step methods are not run there: 10 time units at a time "
        f"error far below the space error cost ~10^4 steps per N — {', '.join(skipped) or 'none'}). "
        f"Time: fixed-step methods at N = {n_t}, dt = 0.17/m with m = {ms[0]}..{ms[-1]} (dt <= "
        "1/lambda_1: the asymptotic range of the slowest decaying mode), on the curvature at t = 0.17 and on x0(0.17) - "
        "x0(0.085) (both free of the initial-layer rigid offset that pollutes X itself); adaptive "
        "methods: error against an rtol = 1e-11 run vs rtol (tolerance proportionality, not an order).",
        "",
        *rows, "",
        *cross, "",
        "![space convergence](figures/convergence_space.png)", "",
        "![time convergence](figures/convergence_time.png)",
    ])


def _cross_checks(ctx, meths, wave_X, ns, data, c6, ns_c6, refined) -> list:
    """method_a vs method_b(_bdf2) on the wave test; method_a vs the collocated periodic orbit
    on the case 6 mean speed.  Each value is Richardson-extrapolated in N with its measured
    order; the error estimate of an extrapolated value is the change of the extrapolation
    between the last two pairs of levels.  Pass: |A - B| <= 3 (est_A + est_B)."""
    out = []
    a = "method_a" if "method_a" in meths else None
    b = "method_b_bdf2" if "method_b_bdf2" in meths else ("method_b" if "method_b" in meths else None)
    if a and b and a in wave_X and b in wave_X:
        ext, est = {}, {}
        for m in (a, b):
            X = [wave_X[m][n] for n in ns[-3:]]
            p = data["wave"][m]["order"]
            if any(x is None for x in X) or not math.isfinite(p):
                continue
            # compare on the nodes of the coarsest of the last three levels
            X0, X1, X2 = X[0], X[1][::2], X[2][::4]
            e1, e2 = richardson(X0, X1, p), richardson(X1, X2, p)
            ext[m], est[m] = e2, float(np.max(np.abs(e2 - e1)))
        if len(ext) == 2:
            diff = float(np.max(np.abs(ext[a] - ext[b])))
            fin = float(np.max(np.abs(wave_X[a][ns[-1]] - wave_X[b][ns[-1]])))
            bound = 3 * (est[a] + est[b])
            ctx.check(f"{a} vs {b}", "wave test X(s,0.17), extrapolated in N: max |A - B|", diff,
                      diff <= bound,
                      f"Richardson from N = {ns[-2]}, {ns[-1]} with the measured orders "
                      f"({data['wave'][a]['order']:.2f}, {data['wave'][b]['order']:.2f}); est. errors "
                      f"{est[a]:.1e}, {est[b]:.1e}; required <= 3 (sum) = {bound:.1e}; at N = {ns[-1]} "
                      f"unextrapolated: {fin:.1e}")
            out.append(f"Cross-method, wave test X(s, 0.17): `{a}` vs `{b}` after Richardson "
                       f"extrapolation in N: max |A - B| = {diff:.2e} (estimated remaining errors "
                       f"{est[a]:.1e}, {est[b]:.1e}); at N = {ns[-1]} without extrapolation {fin:.2e}.")
    # method_a vs periodic collocation: case 6 mean speed
    if a and a in c6 and all(v is not None for v in c6[a][-3:]):
        D = c6[a][-3:]
        p = data["case6"][a]["order"]
        u1, u2 = richardson(D[0], D[1], p) / 5, richardson(D[1], D[2], p) / 5
        # + the time error of the rtol = 1e-10 runs, from the tolerance study (error/rtol ratio),
        # propagated through the Richardson combination ((2^p + 1)/(2^p - 1))
        tr = data["tolerance"].get(a, {}).get("max_error_over_rtol")
        et = (tr * 1e-10 * (2 ** p + 1) / (2 ** p - 1) / 5) if tr is not None and math.isfinite(tr) else 0.0
        ua, ea = u2, abs(u2 - u1) + et
        try:
            r1, _ = _run(ctx, "periodic", {"case": "6", "n": 32, "intervals": 16, "degree": 3, "scheme": "radau"})
            r2, _ = _run(ctx, "periodic", {"case": "6", "n": refined[0], "intervals": refined[1], "degree": 3,
                                           "scheme": "radau"})
        except ImportError as exc:
            out.append(f"Cross-method with the periodic orbit: not available ({exc}).")
            return out
        if _ok(r1) and _ok(r2):
            up, ep = r2["mean_speed"], abs(r2["mean_speed"] - r1["mean_speed"])
            diff = abs(ua - up)
            bound = 3 * (ea + ep)
            ctx.check(f"{a} vs periodic", "case 6 mean speed: |(x0(10)-x0(5))/5 - <U>_periodic|", diff,
                      diff <= bound,
                      f"{a} Richardson from N = {ns_c6[-2]}, {ns_c6[-1]} (order {p:.2f}): {ua:.9f} (est. "
                      f"{ea:.1e} = extrapolation change {abs(u2 - u1):.1e} + time error {et:.1e}); collocation N={refined[0]}, K={refined[1]}, Radau d=3: {up:.9f} (change from N=32, K=16: "
                      f"{ep:.1e}); required <= 3 (sum) = {bound:.1e}")
            out.append(f"Cross-method, case 6 mean speed: `{a}` (x0(10) - x0(5))/5 extrapolated in N "
                       f"= {ua:.9f} vs periodic collocation (N = {refined[0]}, K = {refined[1]}) {up:.9f}: difference "
                       f"{diff:.1e} (estimated errors {ea:.1e}, {ep:.1e}).")
        else:
            ctx.check(f"{a} vs periodic", "case 6 mean speed", float("nan"), False,
                      f"periodic solve failed: {r1.get('message')} / {r2.get('message')}")
    return out


# ------------------------------------------------------------------ energy, invariance
@section(71, "verify_energy")
def verify_energy(ctx) -> str:
    import types

    from .. import diagnostics as dg
    from ..cases import get_case
    from ..linear.eigen import eigenvalues

    meths = formulations()
    if not meths:
        return "## Verification: energy\n\n**Not available yet:** no formulation registered."
    q = ctx.quick
    c = get_case("semicircle")
    lam1 = float(eigenvalues(1)[0])

    def traj(arr):
        raw = types.SimpleNamespace(kappa=arr["kappa"], s_kappa=arr["s_kappa"])
        return types.SimpleNamespace(t=arr["t"], X=arr["X"], raw=raw, forcing=c.forcing, params=c.params)

    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), constrained_layout=True)
    markers = dict(zip(meths, "osd^v<>"))
    ns = [16, 32, 64, 128] if q else [16, 32, 64, 128, 256]
    # fixed-step: the time part of the residual was measured negligible (at N = 32, dt 4e-6 -> 1e-6
    # changes it by ~6 %)
    dt_e = 8e-6 if q else 4e-6
    mono_all, worsts, data = [], [], {}
    for name, cls in meths.items():
        inc, res_late, Gs = [], [], None
        for n in ns:
            kw = {"rtol": 1e-10} if "rtol" in cls.step_modes else {"dt": dt_e}
            _, arr = _sim(ctx, "semicircle", name, n, 0.004, samples_per_period=50000, **kw)
            if arr is None:
                inc.append(float("nan")); res_late.append(float("nan"))
                continue
            tr = traj(arr)
            G = dg.elastic_energy(tr)
            inc.append(float(np.max(np.diff(G)) / G[0]))
            # normalised by max D over the evaluation window: the global max is D(0), the
            # unresolved initial layer of the semicircle, whose size depends on N
            r = dg.energy_identity_residual(tr, scale_window=(0.001, 0.004))
            late = tr.t >= 0.001
            res_late.append(float(np.max(np.abs(r[late]))))
            if n == ns[-1]:
                Gs = (tr.t, G, r)
        worst = max(inc)
        mono = bool(np.isfinite(worst) and worst <= 1e-12)
        mono_all.append(mono)
        worsts.append(worst)
        ctrl = "rtol 1e-10" if "rtol" in cls.step_modes else f"dt = {dt_e:g}"
        ctx.check(name, "passive semicircle: G = 1/2 int kappa^2 non-increasing (Theta_energy)", worst, mono,
                  f"max_k (G_k+1 - G_k)/G_0 over 201 samples of [0, 0.004], N = {ns}; {ctrl}; "
                  "required <= 1e-12")
        slope, used, _ = _fit(ns, res_late)
        p = -slope
        ctx.check(name, "energy identity residual (eq. energy), order in N", p,
                  math.isfinite(p) and p >= cls.space_order - ORDER_WINDOW,
                  f"max |dG/dt + D| / max D, both on t in [0.001, 0.004], = {_errs(res_late)} at N = {ns} "
                  f"({ctrl}); required: decays at >= declared space order {cls.space_order:g} - 0.15")
        data[name] = {"n": ns, "max_relative_increase": inc, "residual_late": res_late, "order": p}
        axes[1].loglog(ns, res_late, marker=markers[name], label=f"{name}: slope {slope:.2f}")
        if Gs is not None:
            axes[0].semilogy(Gs[0], Gs[1], label=f"{name} (N = {ns[-1]})")
    axes[0].set_xlabel("t"); axes[0].set_ylabel("G(t)")
    axes[0].set_title("Passive semicircle: elastic energy (Theta_energy)", fontsize=9)
    axes[0].legend(fontsize=7)
    axes[1].set_xlabel("N"); axes[1].set_ylabel("max |residual| / max D,  t in [0.001, 0.004]")
    axes[1].set_title("Energy identity residual vs N", fontsize=9)
    axes[1].legend(fontsize=7)
    save_figure(fig, ctx.figure_path("energy.png"))
    ctx.claim("energy_monotone", f"max_k (G_k+1 - G_k)/G_0 = {max(worsts):.1e} over all formulations and N"
              if all(mono_all) else "G increased for some formulation", f"semicircle, kappa0 = 0, N = {ns}, every formulation",
              "reproduced" if all(mono_all) else "differs",
              "see verification matrix (non-increasing G and energy-identity residual rows)")

    # -- decay rate of perturbations: late-time decay of G vs 2 lambda_1 -----------------
    rate_ns = [16, 32, 64, 128]
    te = 0.02
    rate_rows, rates_all = [], {}
    for name, cls in meths.items():
        if q and "rtol" not in cls.step_modes:
            continue        # quick mode: 2000-4000 fixed steps per N; full mode runs them
        kw = {"rtol": 1e-10} if "rtol" in cls.step_modes else {"dt": 1e-5}
        rates = []
        for n in rate_ns:
            _, arr = _sim(ctx, "semicircle", name, n, te, samples_per_period=5000, **kw)
            if arr is None:
                rates.append(float("nan"))
                continue
            G = dg.elastic_energy(traj(arr))
            late = arr["t"] >= 0.01
            rates.append(float(-np.polyfit(arr["t"][late], np.log(G[late]), 1)[0]))
        r_ = np.array(rates)
        dr = np.abs(np.diff(r_))
        # observed order from the last three levels (successive differences, not the answer)
        po = math.log2(dr[-2] / dr[-1]) if dr.size >= 2 and np.all(np.isfinite(dr[-2:])) and dr[-1] > 0 else float("nan")
        ext = r_[-1] + (r_[-1] - r_[-2]) / (2 ** po - 1) if math.isfinite(po) and po > 0 else float(r_[-1])
        rel = ext / (2 * lam1) - 1.0
        rates_all[name] = {"n": rate_ns, "rates": rates, "observed_order": po, "extrapolated": ext,
                           "relative_error": rel}
        bias = "" if "rtol" in cls.step_modes else f"; dt = 1e-5 (time bias ~ lambda_1 dt/2 = {lam1 * 1e-5 / 2:.1e} for order 1)"
        rate_rows.append(f"| `{name}` | {', '.join(f'{v:.2f}' for v in rates)} | {_g(po)} | {ext:.2f} | {rel:.1e} |")
        ctx.check(name, "late-time decay rate of G (semicircle) vs 2 lambda_1", rel,
                  abs(rel) <= 2e-3 + (0 if "rtol" in cls.step_modes else lam1 * 1e-5),
                  f"fit of log G on t in [0.01, 0.02], N = {rate_ns}: {', '.join(f'{v:.2f}' for v in rates)}; "
                  f"Richardson from the last two with the observed order {_g(po)} (from the last three) {ext:.3f} vs 2 lambda_1 = {2 * lam1:.2f}{bias}; "
                  "required |rel| <= 2e-3 (+ lambda_1 dt for fixed step)")
    ctx.save_json("verify_energy.json", {"energy": data, "decay_rates": rates_all, "lambda_1": lam1})

    # -- invariances ---------------------------------------------------------------------
    inv_rows = []
    for name, cls in meths.items():
        kw = {"rtol": 1e-10} if "rtol" in cls.step_modes else {"dt": 0.05 / 50}
        for tf in ("rigid", "mirror", "reverse"):
            res, _ = ctx.compute("_report_invariance", {"case": "wave", "method": name, "n": 16,
                                                         "t_end": 0.05, "transform": tf, **kw})
            dev = res.get("max_deviation") if _ok(res) else None
            # adaptive: the error control is not invariant (weights follow |y|), so the two
            # step sequences differ at the tolerance level; fixed step: Newton tolerance 1e-10
            tol = 100 * kw["rtol"] if "rtol" in kw else 1e-8
            extra = ""
            if dev is not None and dev > tol:
                # is the defect a discretisation error? the same test at N = 32
                r32, _ = ctx.compute("_report_invariance", {"case": "wave", "method": name, "n": 32,
                                                             "t_end": 0.05, "transform": tf, **kw})
                d32 = r32.get("max_deviation") if _ok(r32) else None
                if d32 is not None:
                    extra = (f"; at N = 32: {d32:.2e} (ratio {dev / d32:.2f}: the scheme is not exactly "
                             f"{tf}-symmetric, the defect is a discretisation error of order "
                             f"{math.log2(dev / d32):.2f})")
            ctx.check(name, f"invariance under {tf} ({'rotation 0.9 + shift' if tf == 'rigid' else 'y -> -y' if tf == 'mirror' else 's -> 1-s'})",
                      float("nan") if dev is None else dev, dev is not None and dev <= tol,
                      f"wave test, N = 16, t = 0.05, {'rtol 1e-10' if 'rtol' in kw else 'dt 1e-3'}; max node "
                      f"deviation from the transformed solution; required <= {tol:.0e}"
                      + ("" if dev is not None else f"; failed: {res.get('message')}") + extra)
            inv_rows.append((name, tf, dev))
    return "\n".join([
        "## Verification: energy identity, decay rate, invariances",
        "",
        "Passive relaxation of the semicircle (kappa0 = 0, `Theta_energy`, `energy`): G must not "
        "increase, and the residual of the energy identity dG/dt + int (kappa - kappa0) "
        "d_t kappa0 + D = 0 (`rftbench.diagnostics.energy_identity_residual`, 4th-order time "
        f"differences of 201 samples) must vanish under refinement (N = {ns}; fixed-step dt = "
        f"{dt_e:g}; the first quarter of [0, 0.004], where the initial layer is not resolved by "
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
        + "; ".join(f"{n} {tf} {_g(d, 2)}" for n, tf, d in inv_rows) + ".",
    ])


# ------------------------------------------------------------------------ amplitude
@section(72, "amplitude")
def amplitude_sweep(ctx) -> str:
    from ..cases import get_case
    from ..linear.theory import LinearPeriodicSolution

    q = ctx.quick
    c = get_case("6")
    u_lin = float(LinearPeriodicSolution(c.forcing, c.params.gamma).mean_speed)
    # spec amplitude_case6_periodic: N = 32, K = 16, Radau d = 3, eps log-spaced in [0.05, 2]
    try:
        from ..sweep import load_spec

        spec = load_spec("amplitude_case6_periodic")
        fixed = dict(spec.fixed)
    except Exception:  # noqa: BLE001 - fall back to the spec's documented values
        fixed = {"case": "6", "n": 32, "intervals": 16, "degree": 3, "scheme": "radau"}
    num = 6 if q else 13
    eps = [float(v) for v in np.geomspace(0.05, 2.0, num)]
    rows, U, iters = [], [], []
    for e in eps:
        try:
            res, _ = _run(ctx, "periodic", {**fixed, "amplitude": e})
        except ImportError as exc:
            return f"## Amplitude sweep\n\n**Not available yet:** {exc}."
        u = res.get("mean_speed") if _ok(res) else None
        U.append(u)
        iters.append(res.get("iterations"))
        rows.append(f"| {e:.4g} | {res.get('status')} ({res.get('iterations')} it.) | {_g(u, 8)} | {_g(u / e**2 if u is not None else None, 8)} | "
                    f"{_g(u / e**2 / u_lin - 1 if u is not None else None, 3)} |")
    E, Uv = np.array(eps), np.array([np.nan if u is None else u for u in U])
    ratio = Uv / E**2
    dev_signed = ratio / u_lin - 1.0
    dev = np.abs(dev_signed)
    # discretisation floor: the sweep point nearest eps = 0.2 at (N, K) = (64, 32)
    i_f = int(np.argmin(np.abs(np.log(E / 0.2))))
    nr, kr = REFINED[q]
    res_f, _ = _run(ctx, "periodic", {**fixed, "n": nr, "intervals": kr, "amplitude": eps[i_f]})
    floor = (abs(res_f["mean_speed"] / eps[i_f] ** 2 - ratio[i_f]) / abs(u_lin)
             if _ok(res_f) and np.isfinite(ratio[i_f]) else float("nan"))
    # the same refinement at the smallest eps (Newton from the linear guess: iterations matter)
    res_0, _ = _run(ctx, "periodic", {**fixed, "n": nr, "intervals": kr, "amplitude": eps[0]})
    if _ok(res_0) and np.isfinite(ratio[0]):
        ch0 = abs(res_0["mean_speed"] / eps[0] ** 2 - ratio[0]) / abs(u_lin)
        lim = max(10 * floor, 1e-9) if math.isfinite(floor) else float("nan")
        ctx.check("periodic collocation", f"refinement (N, K) = ({fixed['n']}, {fixed['intervals']}) -> ({nr}, {kr}) "
                  f"at the smallest eps = {eps[0]:g}: relative change of U/eps^2", ch0, ch0 <= lim,
                  f"Newton iterations {iters[0]} -> {res_0.get('iterations')}; U/(eps^2 <U>) - 1 = "
                  f"{dev_signed[0]:.3e} -> {res_0['mean_speed'] / eps[0] ** 2 / u_lin - 1:.3e}; required "
                  f"<= 10 x the change at eps = {eps[i_f]:.3g} ({floor:.1e})"
                  + ("; a single Newton iteration from the linear-theory guess: the stopping test accepted "
                     "an unconverged orbit" if 1 in (iters[0], res_0.get("iterations")) else ""))
    else:
        ch0 = float("nan")
    # remainder exponent: U/eps^2 - <U> ~ C eps^p on eps <= 0.5
    small = (E <= 0.5) & np.isfinite(dev) & (dev > max(10 * floor if math.isfinite(floor) else 0, FLOOR))
    p = float(np.polyfit(np.log(E[small]), np.log(dev[small]), 1)[0]) if small.sum() >= 3 else float("nan")
    ctx.check("periodic collocation", "linear limit: remainder exponent p of U/eps^2 - <U>_lin ~ eps^p",
              p, math.isfinite(p) and abs(p - 2.0) <= ORDER_WINDOW,
              f"case 6, N = {fixed['n']}, K = {fixed['intervals']}, d = {fixed['degree']}; LS on eps = "
              f"{_errs(E[small])} ({int(small.sum())} points; relative remainders {_errs(dev[small])}); "
              "thm:swimming bounds p >= 1; the mirror symmetry kappa0 -> -kappa0 makes U even in eps, "
              f"so p = 2 is expected; window 2 +-{ORDER_WINDOW}; discretisation floor "
              f"{floor:.1e} (change to N = {nr}, K = {kr} at eps = {eps[i_f]:.3g})")
    # eps -> 0 limit of U/eps^2: even expansion a + b eps^2 + c eps^4 (U is even in eps) by least
    # squares on eps <= 0.5; its truncation error estimated by the 2-term fit on all but the largest
    idx = np.nonzero((E <= 0.5) & np.isfinite(ratio))[0]
    if idx.size >= 4:
        a_ = float(np.linalg.lstsq(np.vander(E[idx] ** 2, 3), ratio[idx], rcond=None)[0][-1])
        a2 = float(np.linalg.lstsq(np.vander(E[idx[:-1]] ** 2, 2), ratio[idx[:-1]], rcond=None)[0][-1])
        lim_rel, est = abs(a_ / u_lin - 1.0), abs(a_ - a2) / abs(u_lin)
    else:
        a_, lim_rel, est = float("nan"), float("nan"), float("nan")
    tol_lim = max(10 * floor if math.isfinite(floor) else 0.0, est, 1e-8)
    ctx.check("periodic collocation", "linear limit: eps -> 0 extrapolation of U/eps^2 vs <U>_lin (relative)",
              float(lim_rel), math.isfinite(lim_rel) and lim_rel <= tol_lim,
              f"LS fit U/eps^2 = a + b eps^2 + c eps^4 on eps = {_errs(E[idx])}: a = {a_:.10f}; <U>_lin = "
              f"{u_lin:.10f} (LinearPeriodicSolution, Chebyshev 96); required <= max(10 x discretisation "
              f"floor, extrapolation estimate {est:.1e} [2-term fit without the largest eps], 1e-8) = {tol_lim:.1e}")
    # where the nonlinear speed parts from eps^2 <U> by more than 5 %
    eps5 = float("nan")
    for i in range(len(E) - 1):
        if np.isfinite(dev[i]) and np.isfinite(dev[i + 1]) and dev[i] <= 0.05 < dev[i + 1]:
            a, b = math.log(dev[i]), math.log(dev[i + 1])
            eps5 = float(math.exp(math.log(E[i]) + (math.log(0.05) - a) / (b - a) * (math.log(E[i + 1]) - math.log(E[i]))))
            break
    ctx.check("periodic collocation", "amplitude where U/eps^2 parts from <U>_lin by 5 %", eps5,
              math.isfinite(eps5),
              f"log-log interpolation of the relative difference between bracketing sweep points "
              f"(eps = {_errs(E)}); fitted C eps^{p:.2f} predicts "
              f"{(0.05 / np.exp(np.polyfit(np.log(E[small]), np.log(dev[small]), 1)[1])) ** (1 / p) if small.sum() >= 3 else float('nan'):.3g}")
    # time-stepping cross-check when simulate_result accepts the amplitude
    sim_pts = []
    if _supports("amplitude"):
        n1, n2 = (32, 64) if q else (64, 128)
        for e in ([0.1, 1.0] if q else [0.1, 0.5, 1.0, 2.0]):
            ra, _ = _sim(ctx, "6", "method_a", n1, 10.0, window=[5.0, 10.0], rtol=1e-10, amplitude=e)
            rb, _ = _sim(ctx, "6", "method_a", n2, 10.0, window=[5.0, 10.0], rtol=1e-10, amplitude=e)
            j = int(np.argmin(np.abs(E - e)))
            if not (_ok(ra) and _ok(rb)):
                ctx.check("method_a vs periodic", f"eps = {e:g}: mean speed", float("nan"), False,
                          f"simulate failed: {ra.get('message')} / {rb.get('message')}")
                continue
            u1, u2 = ra["displacement_window"] / 5.0, rb["displacement_window"] / 5.0
            ue = richardson(u1, u2, 2.0)
            sim_pts.append((e, ue))
            if abs(E[j] - e) > 1e-12 * e:
                rp, _ = _run(ctx, "periodic", {**fixed, "amplitude": e})
                up = rp.get("mean_speed") if _ok(rp) else None
            else:
                up = U[j]
            if up is None:
                continue
            diff, corr = abs(ue - up), abs(u2 - ue)
            ctx.check("method_a vs periodic", f"eps = {e:g}: time-stepping mean speed vs periodic orbit", diff,
                      diff <= corr / 3,
                      f"method_a (x0(10)-x0(5))/5, rtol 1e-10, N = {n1}, {n2}: {u1:.9f}, {u2:.9f}, Richardson "
                      f"(order 2) {ue:.9f}; collocation (N = {fixed['n']}, K = {fixed['intervals']}) {up:.9f}; "
                      f"required: |difference| <= 1/3 of the N = {n2} discretisation error estimate "
                      f"{corr:.1e}")
        note_sim = (f"Time-stepping cross-check (`simulate` now accepts `amplitude`): method_a, rtol 1e-10, "
                    f"Richardson from N = {n1}, {n2}, U/eps^2 at eps = " +
                    ", ".join(f"{e:g}: {u / e**2:.8f}" for e, u in sim_pts) + ".")
    else:
        note_sim = ("`simulate_result` does not accept `amplitude` yet, so the sweep uses the "
                    "`periodic` runner (collocated periodic orbit, which does); the time-stepping "
                    "cross-check runs once it does.")
    ctx.save_json("amplitude_sweep.json", {
        "case": "6", "runner": "periodic", "fixed": fixed, "eps": eps, "mean_speed": U,
        "mean_speed_over_eps2": [None if not np.isfinite(v) else float(v) for v in ratio],
        "linear_mean_speed": u_lin, "relative_difference": [None if not np.isfinite(v) else float(v) for v in dev],
        "eps_5_percent": eps5, "remainder_exponent": p, "discretisation_floor": floor,
        "newton_iterations": iters, "refinement_change_smallest_eps": ch0,
        "simulate_points": sim_pts})
    verdict = "reproduced" if math.isfinite(p) and p >= 1.0 - ORDER_WINDOW else "differs"
    ctx.claim("swim_order", f"U/eps^2 -> <U>_lin, remainder ~ eps^{p:.2f} (U - eps^2 <U> ~ eps^{p + 2:.2f})",
              f"periodic collocation case 6, N = {fixed['n']}, K = {fixed['intervals']}, eps <= 0.5",
              verdict, "|U| <= c eps^2 holds; the remainder is O(eps^4) in U, sharper than the O(eps^3) "
              "bound (U is even in eps by the mirror symmetry)")
    ctx.claim("gamma_approx", 1.0, "input parameter (Params.gamma = 1 in every case)", "not yet checked",
              "we use gamma = 1 as the paper; the drag ratio c_par/c_perp ~ 2 is slender-body theory, "
              "not computed here")
    # figure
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
    if math.isfinite(p):
        cfit = np.polyfit(np.log(E[small]), np.log(dev[small]), 1)
        ax.loglog(E, np.exp(np.polyval(cfit, np.log(E))), "k--", lw=1, label=f"fit: slope {p:.2f}")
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
        f"d = {fixed['degree']}), {num} log-spaced eps in [0.05, 2]; linear <U> = {u_lin:.9f}. "
        f"Remainder exponent p = {p:.3f} (U/eps^2 - <U> ~ eps^p, fit on eps <= 0.5); the nonlinear "
        f"speed parts from eps^2 <U> by 5 % at **eps = {eps5:.3g}** (`data/amplitude_sweep.json`). "
        + note_sim,
        "",
        "| eps | status | mean speed U | U/eps^2 | U/(eps^2 <U>) - 1 |", "|---|---|---|---|---|",
        *rows, "",
        "![amplitude](figures/amplitude.png)",
    ])
