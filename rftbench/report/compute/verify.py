r"""Computations of the verification sections: convergence orders and cross-method agreement
of every registered formulation, the energy identity, decay rate and invariances, and the
amplitude sweep (linear theory as the :math:`\varepsilon\to0` oracle).

Conventions:

* **Orders** are least-squares slopes of log(error) against log(h) over >= 4 refinements
  (factor 2) (:func:`fit`).  Errors are **successive differences** ``|q_h - q_{h/2}|`` (no
  reference bias: a fine reference would carry its own error); points at the round-off floor
  (< ``FLOOR``) are dropped and counted.  Pass window: declared order +- ``ORDER_WINDOW``.
* **Space** and **time** are refined separately: the space study holds the time error far below
  the space error (adaptive: tight rtol; fixed-step: a fixed small dt, with the time error at the
  finest N measured by halving dt and reported as its own row); the time study fixes N.
* Fixed-step time orders are measured on the curvature at t = 0.17 of the Appendix wave test
  (the shape forgets the initial layer of the straight start at rate :math:`\lambda_1`) and on
  the displacement x0(0.17) - x0(0.085) from the layer-free start
  :math:`\kappa(s,0)=\kappa_0(s,0)` (runner ``_report_compatible_start``): from the straight
  start the layer freezes a rigid offset into the positions that converges at a reduced order
  (method_a 1.37 at m = 100..1600), which no difference of two times removes.  Position
  differences below 10x the formulation's own Newton tolerance are dropped
  (:func:`newton_floor`).  Adaptive methods get a *tolerance proportionality* row (slope of
  error vs rtol), not an order.
* **Spectral** formulations (``space_order = inf``) run their declared arithmetic N ladder
  (``Tuning.ns``, within ``max_n``; :func:`rftbench.report.context.method_ns`): no algebraic
  order and no Richardson -- errors are taken against the finest N (its last difference is its
  error estimate), the least-squares rate b of log e vs N over the points above the tolerance
  floor (50 rtol) must be >= ``rftbench.testing.SPECTRAL_RATE``, decreasing (:func:`spectral`).
* Cross-method checks compare values **extrapolated in N** (Richardson with the measured order),
  with the difference compared with the estimated remaining discretisation error.
* Energy: for the passive filament :math:`G=\frac12\int\kappa^2` is non-increasing
  (``Theta_energy``) and :math:`dG/dt+\int(\kappa-\kappa_0)\partial_t\kappa_0+D=0` (``energy``);
  perturbations decay like :math:`e^{-2\lambda_1t}` in G (``per_conv``).
* Amplitude: with :math:`\kappa_0\to\varepsilon\kappa_0`, :math:`U/\varepsilon^2\to\langle
  U\rangle_{lin}` (``thm:swimming``); U is even in :math:`\varepsilon` by the mirror symmetry, so
  the remainder exponent is 2.
* Every solve goes through ``ctx.compute`` (the sweep store), including the invariance solves,
  which use the report's own runner ``_report_invariance`` (registered here; the ``simulate``
  runner has no initial-shape parameter).
"""
from __future__ import annotations

import math

import numpy as np

from ..._util import Status
from ...diagnostics import TRANSFORMS, fit_order, geometric_rate, richardson
from ...sweep.runners import Param, register_runner
from ...testing import SPECTRAL_RATE
from ..context import formulations, method_ns
from ..status import ok

ORDER_WINDOW = 0.15
FLOOR = 1e-12          # successive differences below this are round-off, not discretisation
#: position differences of a fixed-step method below this many times its own Newton stopping
#: tolerance are solver noise, not time-discretisation error (:func:`newton_floor`)
NEWTON_FLOOR_FACTOR = 10.0
T_WAVE = 0.17          # Appendix wave test end time (app:num)
STEPS_SPACE = {True: 500, False: 1000}   # fixed steps over [0, 0.17] in the space study (quick, full)
REFINED = {True: (48, 16), False: (64, 32)}   # (N, K) of the collocation refinement checks
TOL_PROP = (0.75, 1.25)  # documented window of the error-vs-rtol slope (tolerance proportionality)
TOL_PROP_FACTOR = 50.0   # and |error| <= 50 rtol (as the unit test)
#: rtol ladder of the tolerance study for a formulation without a declared ``Tuning.rtols``
RTOLS_DEFAULT = (1e-5, 1e-6, 1e-7, 1e-8, 1e-9)
#: output samples per period of the case 6 window runs of which a section reads only the
#: observed displacement x0(10) - x0(5) (the space study on case 6, the tolerance study, the
#: amplitude cross-check) and of the inextensibility section's accuracy runs, so that the
#: same run requested by two sections is one store point: the sampling does not change an
#: adaptive (IDAS) run's steps, so x0 at the window ends is the same to the last bit (measured
#: at 10 and 50 samples per period for method_a, method_a_printed, moreau, moreau_links,
#: penalty, spectral_ct: equal step counts and displacements).  Not for a quantity integrated
#: over the samples (the predicted displacement, a mean speed): the Table keeps its own.
WINDOW_SAMPLES = 10


# ------------------------------------------------------------------------------- helpers
def run(ctx, command, params):
    """``ctx.compute`` returning ``(result, arrays)``; a failed point gives ``(result, None)``."""
    res, arr = ctx.compute(command, params)
    return res, (arr if ok(res) else None)


def sim(ctx, case, method, n, t_end, **kw):
    p = {"case": case, "method": method, "n": int(n), "t_end": float(t_end)}
    p.update({k: v for k, v in kw.items() if v is not None})
    return run(ctx, "simulate", p)


def fit(h, err, floor=FLOOR):
    """Least-squares slope of log err vs log h, dropping non-finite and floor points (<= floor).
    Returns ``(slope, n_used, n_dropped)``; slope is nan with fewer than 3 usable points."""
    h, err = np.asarray(h, float), np.asarray(err, float)
    keep = np.isfinite(err) & (err > floor)
    if keep.sum() < 3:
        return float("nan"), int(keep.sum()), int((~keep).sum())
    return fit_order(h, err, floor=floor), int(keep.sum()), int((~keep).sum())


def local_slopes(h, err) -> list:
    r"""Local orders :math:`\log(e_k/e_{k+1})/\log(h_k/h_{k+1})` of consecutive errors (nan
    where one is missing or not positive): a ladder is in the asymptotic range of an order p
    where they have settled at p; drifting towards it they show a pre-asymptotic ladder
    (a larger next term), which no least-squares slope over the ladder can tell from a wrong
    order."""
    out = []
    for (h0, e0), (h1, e1) in zip(zip(h, err), zip(h[1:], err[1:])):
        good = all(math.isfinite(v) and v > 0 for v in (e0, e1))
        out.append(math.log(e0 / e1) / math.log(h0 / h1) if good else float("nan"))
    return out


def newton_floor(cls, n, params=None, forcing=None) -> float:
    r"""Floor of the position differences of the fixed-step formulation ``cls`` at N = ``n``:
    ``NEWTON_FLOOR_FACTOR`` x its declared Newton stopping tolerance ``newton_tol`` (read
    from an instance: an attribute or a constructor default), or ``FLOOR`` without one.

    The stopping test bounds the last Newton step by ``newton_tol`` in length units
    (``method_b``: :math:`\max|\delta\mathbf X|\le` tol) or by tol :math:`(1+|x_i|)`
    (``method_a``: :math:`|x_i|\lesssim1` here, so :math:`\le2` tol); with the quadratic
    convergence the remaining iteration error is far below the last step, so a difference below
    10 tol is not resolved against the solver (method_b: 1e-9; method_a: 1e-11)."""
    tol = getattr(cls(int(n), params, forcing), "newton_tol", None)
    return NEWTON_FLOOR_FACTOR * float(tol) if tol else FLOOR


def g(x, p=3):
    return "—" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{p}g}"


def errs(vals):
    return ", ".join(g(v, 2) for v in vals)


def _space_kw(cls, quick):
    if cls.is_spectral() and "rtol" in cls.step_modes:
        return {"rtol": float(cls.get_tuning().rtol_fine or 1e-10)}
    if "rtol" in cls.step_modes:
        return {"rtol": 1e-10}
    return {"dt": T_WAVE / STEPS_SPACE[quick]}


def spectral(ctx, name, what, ns, vals, rtol, node_m=None, floor=None) -> dict:
    """Geometric-convergence row of a spectral method: ``vals`` at the ladder ``ns`` (arrays
    on the uniform nodes, sampled at s = k/``node_m``, or scalars); errors against the finest;
    pass: >= 4 errors above the floor (default 50 rtol, the bound the tolerance check verifies;
    or a measured time error), LS rate >= SPECTRAL_RATE, decreasing."""
    if node_m is not None:
        vals = [None if v is None else v[:: n // node_m] for n, v in zip(ns, vals)]
    fine = vals[-1]
    e = [float(np.max(np.abs(np.asarray(v) - fine))) if v is not None and fine is not None
         else float("nan") for v in vals[:-1]]
    floor = 50.0 * rtol if floor is None else floor
    b, used, mono = geometric_rate(ns[:-1], e, floor)
    ctx.check(name, f"spectral convergence, {what} (declared inf: rate b of e ~ exp(-bN))", b,
              used >= 4 and b >= SPECTRAL_RATE and mono,
              f"errors vs N = {ns[-1]} at N = {ns[0]}..{ns[-2]}: {errs(e)}; rtol {rtol:g}; LS rate over "
              f"the {used} errors above the floor {floor:.1e} (>= 4 needed) required >= "
              f"{SPECTRAL_RATE}, decreasing ({'yes' if mono else 'no'}); no Richardson: the finest value "
              f"is the limit, error estimate {e[-1]:.1e}")
    return {"n": list(ns), "successive_differences": e, "errors_vs_finest": e, "order": float("nan"),
            "rate": b}


def _max_diff(pairs):
    return [float(np.max(np.abs(a - b))) if a is not None and b is not None else float("nan")
            for a, b in pairs]


# ------------------------------------------------------------------ invariance runner
@register_runner("_report_invariance", params=(
    Param("case", "str", "wave"),
    Param("method", "str"),
    Param("n", "int", 16, minimum=4),
    Param("t_end", "float", 0.05, minimum=0.0, exclusive=True),
    Param("transform", "str", choices=TRANSFORMS),
    Param("rtol", "float", None, nullable=True, minimum=0.0, exclusive=True),
    Param("dt", "float", None, nullable=True, minimum=0.0, exclusive=True),
), description="report: solution of a transformed problem vs the transformed solution",
    replace=True)
def _run_invariance(p):
    r"""Max node deviation between the solution of a transformed problem and the transformed
    solution, at ``t_end`` (``transform``: see :func:`rftbench.diagnostics.transformed_problem`).
    """
    from ...cases import get_case
    from ...diagnostics import transformed_problem
    from ...formulations import get_formulation

    c = get_case(p["case"])
    cls = get_formulation(p["method"])
    T = p["t_end"]
    kw = {"rtol": p["rtol"], "dt": p["dt"]}
    base = cls(p["n"], c.params, c.forcing).solve(c.shape, (0.0, T), t_eval=[0.0, T], **kw)
    X = base.X[-1]
    shape, forcing, expect_of = transformed_problem(c.shape, c.forcing, p["transform"])
    expect = expect_of(X)
    moved = cls(p["n"], c.params, forcing).solve(shape, (0.0, T), t_eval=[0.0, T], **kw)
    good = base.success and moved.success
    dev = float(np.max(np.abs(moved.X[-1] - expect))) if good else None
    return {"status": str(Status.SUCCESS if good else Status.FAILED),
            "message": base.message if not base.success else moved.message,
            "max_deviation": dev, "scale": float(np.max(np.abs(X))),
            "wall_time_s": base.wall_time_s + moved.wall_time_s}, None


#: the layer-free start of the time study: the wave test's
#: :math:`\kappa_0(s,0)=\sin2\pi s`, i.e. :math:`\theta=(1-\cos2\pi s)/2\pi` (the straight
#: start of ``app:num`` has :math:`\kappa_{in}=0\ne\kappa_0(\cdot,0)`: an initial layer)
def compatible_wave_shape():
    r"""``Shape`` with :math:`\kappa(s,0)=\kappa_0(s,0)` of the Appendix wave test."""
    from ...model import Cos, Poly, Shape

    k = 2.0 * math.pi
    return Shape(Poly((1.0 / k,)) - (1.0 / k) * Cos(k), (0.0, 0.0), "wave kappa0(s, 0)")


@register_runner("_report_compatible_start", params=(
    Param("method", "str"),
    Param("n", "int", 32, minimum=4),
    Param("t_end", "float", T_WAVE, minimum=0.0, exclusive=True),
    Param("rtol", "float", None, nullable=True, minimum=0.0, exclusive=True),
    Param("dt", "float", None, nullable=True, minimum=0.0, exclusive=True),
), description="report: the wave test from kappa(s,0) = kappa0(s,0) (no initial layer)",
    replace=True)
def _run_compatible_start(p):
    r"""The Appendix wave test's forcing from :func:`compatible_wave_shape`, sampled at
    :math:`t=0, T/2, T` (arrays ``t``, ``X``, ``kappa``)."""
    from ...cases import get_case
    from ...formulations import get_formulation

    c = get_case("wave")
    T = p["t_end"]
    tr = get_formulation(p["method"])(p["n"], c.params, c.forcing).solve(
        compatible_wave_shape(), (0.0, T), t_eval=[0.0, T / 2, T], rtol=p["rtol"], dt=p["dt"])
    res = {"status": str(Status.SUCCESS if tr.success else Status.FAILED), "message": tr.message,
           "wall_time_s": tr.wall_time_s}
    return res, ({"t": np.asarray(tr.t), "X": np.asarray(tr.X), "kappa": np.asarray(tr.raw.kappa)}
                 if tr.success else None)


# --------------------------------------------------------------------- space and time
def compute_verify_orders(ctx) -> dict:
    meths = formulations()
    if not meths:
        return {"unavailable": True}
    q = ctx.quick
    ns_wave = [16, 32, 64, 128, 256] if q else [16, 32, 64, 128, 256, 512]
    ns_c6 = [8, 16, 32, 64, 128] if q else [16, 32, 64, 128, 256, 512]
    data = {"wave": {}, "case6": {}, "time": {}, "tolerance": {}}

    # -- space, Appendix wave test: X(., 0.17), max over the coarse nodes ----------------
    wave_X = {}
    for name in ctx.items(meths, "space study (wave)"):
        cls = meths[name]
        kw = _space_kw(cls, q)
        Xs = []
        ns_m = method_ns(cls, ns_wave, q)
        for n in ns_m:
            res, arr = sim(ctx, "wave", name, n, T_WAVE, **kw)
            Xs.append(arr["X"][-1] if arr is not None else None)
        wave_X[name] = dict(zip(ns_m, Xs))
        if cls.is_spectral():
            data["wave"][name] = spectral(ctx, name, "wave test X(s,0.17)", ns_m, Xs, kw["rtol"],
                                          math.gcd(*ns_m))
            continue
        d = _max_diff((a, b[::2] if b is not None else None) for a, b in zip(Xs[:-1], Xs[1:]))
        slope, used, dropped = fit(ns_wave[:-1], d)
        p = -slope
        data["wave"][name] = {"n": ns_wave, "successive_differences": d, "order": p}
        ctrl = f"rtol {kw['rtol']:g}" if "rtol" in kw else f"dt {kw['dt']:.3g} ({STEPS_SPACE[q]} steps)"
        ctx.check(name, f"space order, wave test X(s,0.17) (declared {cls.space_order:g})", p,
                  abs(p - cls.space_order) <= ORDER_WINDOW,
                  f"LS slope of max|X_N - X_2N| over N = {ns_wave[0]}..{ns_wave[-1]} ({used} differences"
                  f"{f', {dropped} dropped at the floor' if dropped else ''}): {errs(d)}; {ctrl}; "
                  f"window +-{ORDER_WINDOW}")
        # the time error held below the space error (fixed-step methods): halve dt at finest N
        if "dt" in kw:
            nf = ns_wave[-1]
            _, arr2 = sim(ctx, "wave", name, nf, T_WAVE, dt=kw["dt"] / 2)
            if arr2 is not None and Xs[-1] is not None and math.isfinite(d[-1]):
                et = float(np.max(np.abs(Xs[-1] - arr2["X"][-1])))
                ratio = et / d[-1]
                ctx.check(name, "space study: time error / space error at finest N", ratio, ratio < 0.1,
                          f"|X(dt) - X(dt/2)| = {et:.2e} at N = {nf}, dt = {kw['dt']:.3g}, vs "
                          f"|X_{nf // 2} - X_{nf}| = {d[-1]:.2e}; required < 0.1")
            else:
                ctx.check(name, "space study: time error / space error at finest N", float("nan"), False,
                          "a run failed")

    # -- space, case 6: observed displacement x0(10) - x0(5) (adaptive methods) -----------
    c6 = {}
    skipped, full_only = [], []
    for name in ctx.items(meths, "space study (case 6)"):
        cls = meths[name]
        if "rtol" not in cls.step_modes:
            skipped.append(name)
            continue
        D = []
        tun = cls.get_tuning()
        if q and tun.ns_case6 and not tun.ns_case6_quick:
            full_only.append(f"{name} (N = {tun.ns_case6[0]}..{tun.ns_case6[-1]})")
            continue            # its asymptotic ladder is the full report's; the quick one is not
        own = tun.ns_case6_quick if q else tun.ns_case6
        # a declared ladder (Tuning.ns_case6: the section's is pre-asymptotic for it)
        ns_m = list(own) if own and not cls.is_spectral() else method_ns(cls, ns_c6, q)
        rt = _space_kw(cls, q)["rtol"] if cls.is_spectral() else 1e-10
        for n in ns_m:
            res, _ = sim(ctx, "6", name, n, 10.0, window=[5.0, 10.0], rtol=rt,
                         samples_per_period=WINDOW_SAMPLES)
            D.append(res.get("displacement_window") if ok(res) else None)
        c6[name] = D
        if cls.is_spectral():
            data["case6"][name] = spectral(ctx, name, "case 6 x0(10)-x0(5)", ns_m, D, rt)
            data["case6"][name]["displacement"] = D
            continue
        d = [abs(a - b) if a is not None and b is not None else float("nan") for a, b in zip(D[:-1], D[1:])]
        slope, used, dropped = fit(ns_m[:-1], d)
        p = -slope
        data["case6"][name] = {"n": ns_m, "displacement": D, "successive_differences": d, "order": p}
        ctx.check(name, f"space order, case 6 x0(10)-x0(5) (declared {cls.space_order:g})", p,
                  abs(p - cls.space_order) <= ORDER_WINDOW,
                  f"LS slope of |D_N - D_2N| over N = {ns_m[0]}..{ns_m[-1]}"
                  + (" (its declared Tuning.ns_case6)" if own else "")
                  + f": {errs(d)}; rtol 1e-10; "
                  f"D_N = {', '.join(g(v, 8) for v in D)}; local slopes "
                  f"{', '.join(g(-v, 3) for v in local_slopes(ns_m[:-1], d))}")

    # -- time: fixed-step methods at N = 32 on the wave test ------------------------------
    # dt <= 1/lambda_1 (lambda_1 dt <= 1, the asymptotic range of the slowest mode): m >= 86
    ms = [100, 200, 400, 800, 1600] if q else [100, 200, 400, 800, 1600, 3200]
    fixed = [m for m, c in meths.items() if "dt" in c.step_modes]
    adaptive = [m for m, c in meths.items() if "rtol" in c.step_modes]
    n_t = 32
    wave = None
    for name in ctx.items(fixed, "time study"):
        cls = meths[name]
        K, Dm, Dc = [], [], []
        for m in ms:
            _, arr = sim(ctx, "wave", name, n_t, T_WAVE, dt=T_WAVE / m)
            _, arc = run(ctx, "_report_compatible_start", {"method": name, "n": n_t,
                                                            "t_end": T_WAVE, "dt": T_WAVE / m})
            Dc.append(None if arc is None else arc["X"][-1, 0] - arc["X"][1, 0])
            if arr is None:
                K.append(None); Dm.append(None)
                continue
            t = arr["t"]
            i1 = int(np.argmin(np.abs(t - T_WAVE / 2)))
            K.append(arr["kappa"][-1]); Dm.append(arr["X"][-1, 0] - arr["X"][i1, 0])
        dts = [T_WAVE / m for m in ms]
        dk, dd, dc = (_max_diff(zip(v[:-1], v[1:])) for v in (K, Dm, Dc))
        if wave is None:
            from ...cases import get_case

            wave = get_case("wave")
        fl = newton_floor(cls, n_t, wave.params, wave.forcing)
        pk, uk, xk = fit(dts[:-1], dk)
        pd, ud, xd = fit(dts[:-1], dd, fl)
        pc, uc, xc = fit(dts[:-1], dc, fl)
        data["time"][name] = {"dt": dts, "kappa_differences": dk, "displacement_differences": dc,
                              "order_kappa": pk, "order_displacement": pc, "floor": fl,
                              "straight_start": {"displacement_differences": dd,
                                                 "order_displacement": pd}}
        decl = cls.time_order
        win = f"; window +-{ORDER_WINDOW}"
        base = (f"N = {n_t}, dt = 0.17/m, m = {ms[0]}..{ms[-1]}; LS slope of successive "
                "differences: ")

        def dropped(x, f):
            return f" ({x} below the floor {f:.0e} dropped)" if x else ""

        ctx.check(name, f"time order, wave test curvature kappa(s,0.17) (declared {decl:g})", pk,
                  decl is not None and abs(pk - decl) <= ORDER_WINDOW,
                  base + errs(dk) + dropped(xk, FLOOR) + win)
        ctx.check(name, "time order, wave test displacement x0(0.17)-x0(0.085) from the layer-free "
                  f"start kappa(s,0) = kappa0(s,0) (declared {decl:g})", pc,
                  decl is not None and uc >= 4 and abs(pc - decl) <= ORDER_WINDOW,
                  base + errs(dc) + dropped(xc, fl) + f" ({uc} used, >= 4 required; floor = "
                  f"{NEWTON_FLOOR_FACTOR:g} x the formulation's Newton tolerance){win}. "
                  "Corrected check: it used the straight start of app:num, whose kappa_in = 0 != "
                  "kappa0(s,0) leaves an initial layer that freezes a rigid offset converging at "
                  "a reduced order (tests/verification/test_formulations.py::"
                  "test_initial_layer_leaves_a_reduced_order_rigid_offset), with one floor (1e-9, "
                  "method_b's) for every method. From the straight start (information, not a "
                  f"check): {errs(dd)}, LS slope {g(pd)}" + dropped(xd, fl))
    # -- tolerance proportionality of adaptive methods (case 6, N = 32) -------------------
    # the formulation's declared ladder (Tuning.rtols, the battery's: 1e-5..1e-9 for every
    # registered one), in quick mode too: the quick report's 4-point ladder 1e-5..1e-8 let the
    # path-dependent scatter of the global error decide the slope (moreau_links: error/rtol
    # 1.09, 0.90, 0.83, 0.23, 0.15, 0.31, 1.15 at rtol 1e-4..1e-10, no trend; LS slope 1.29 on
    # 1e-5..1e-8, 1.17 on 1e-5..1e-9, 1.05 on 1e-4..1e-10, measured)
    rtols = list(RTOLS_DEFAULT)
    for name in ctx.items(adaptive, "tolerance study"):
        rtols = list(meths[name].get_tuning().rtols or RTOLS_DEFAULT)
        ref, _ = sim(ctx, "6", name, 32, 10.0, window=[5.0, 10.0], rtol=1e-11,
                     samples_per_period=WINDOW_SAMPLES)
        E = []
        for r in rtols:
            res, _ = sim(ctx, "6", name, 32, 10.0, window=[5.0, 10.0], rtol=r,
                         samples_per_period=WINDOW_SAMPLES)
            E.append(abs(res["displacement_window"] - ref["displacement_window"])
                     if ok(res) and ok(ref) else float("nan"))
        slope, used, _ = fit(rtols, E)
        worst = max(e / r for e, r in zip(E, rtols)) if all(map(math.isfinite, E)) else float("nan")
        data["tolerance"][name] = {"rtol": rtols, "error": E, "slope": slope, "max_error_over_rtol": worst}
        ctx.check(name, "tolerance proportionality: slope of error vs rtol (not an order)", slope,
                  TOL_PROP[0] <= slope <= TOL_PROP[1] and worst <= TOL_PROP_FACTOR,
                  f"case 6 x0(10)-x0(5), N = 32, error vs rtol = 1e-11 run: {errs(E)} at rtol "
                  f"{errs(rtols)}; max error/rtol = {g(worst)}; documented window slope in "
                  f"[{TOL_PROP[0]}, {TOL_PROP[1]}] and error <= {TOL_PROP_FACTOR:g} rtol")

    # -- cross-method agreement of converged values --------------------------------------
    cross = _cross_checks(ctx, meths, wave_X, ns_wave, data, c6, ns_c6, REFINED[q])
    ctx.save_json("verify_orders.json", data)
    return {"methods": list(meths), "declared": {m: (c.space_order, c.time_order) for m, c in meths.items()},
            "ns_wave": ns_wave, "ns_c6": ns_c6, "ms": ms, "n_t": n_t, "rtols": rtols,
            "steps_space": STEPS_SPACE[q], "skipped": skipped, "full_only": full_only, "fixed": fixed, "orders": data,
            "cross": cross}


def _cross_checks(ctx, meths, wave_X, ns, data, c6, ns_c6, refined) -> dict:
    """method_a vs method_b(_bdf2) on the wave test; method_a vs the collocated periodic orbit
    on the case 6 mean speed.  Each value is Richardson-extrapolated in N with its measured
    order; the error estimate of an extrapolated value is the change of the extrapolation
    between the last two pairs of levels.  Pass: |A - B| <= 3 (est_A + est_B)."""
    out = {}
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
            out["wave"] = {"a": a, "b": b, "difference": diff, "estimates": (est[a], est[b]),
                           "n_finest": ns[-1], "unextrapolated": fin}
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
            r1, _ = run(ctx, "periodic", {"case": "6", "n": 32, "intervals": 16, "degree": 3, "scheme": "radau"})
            r2, _ = run(ctx, "periodic", {"case": "6", "n": refined[0], "intervals": refined[1], "degree": 3,
                                          "scheme": "radau"})
        except ImportError as exc:
            out["periodic_unavailable"] = str(exc)
            return out
        if ok(r1) and ok(r2):
            up, ep = r2["mean_speed"], abs(r2["mean_speed"] - r1["mean_speed"])
            diff = abs(ua - up)
            bound = 3 * (ea + ep)
            ctx.check(f"{a} vs periodic", "case 6 mean speed: |(x0(10)-x0(5))/5 - <U>_periodic|", diff,
                      diff <= bound,
                      f"{a} Richardson from N = {ns_c6[-2]}, {ns_c6[-1]} (order {p:.2f}): {ua:.9f} (est. "
                      f"{ea:.1e} = extrapolation change {abs(u2 - u1):.1e} + time error {et:.1e}); collocation N={refined[0]}, K={refined[1]}, Radau d=3: {up:.9f} (change from N=32, K=16: "
                      f"{ep:.1e}); required <= 3 (sum) = {bound:.1e}")
            out["periodic"] = {"a": a, "time_stepper": ua, "collocation": up, "difference": diff,
                               "estimates": (ea, ep), "refined": refined}
        else:
            ctx.check(f"{a} vs periodic", "case 6 mean speed", float("nan"), False,
                      f"periodic solve failed: {r1.get('message')} / {r2.get('message')}")
    return out


# ------------------------------------------------------------------ energy, invariance
def _spectral_energy(ctx, name, trs, ns, traj, kw) -> list:
    """Energy-identity row of a spectral method (as the battery, ``rftbench.testing``): the
    residual of the N-node diagnostic is its own second-order quadrature error; the
    formulation's part is max|r_N - r*_N| on [0.001, 0.004], r*_N the residual of the finest
    solution subsampled to the same N + 1 nodes.  Pass: it decreases and, at the second-finest
    N, is <= 1e-6 (the diagnostic's sampling floor is far above the formulation's tolerance)."""
    import types

    from ... import diagnostics as dg

    if any(n not in trs for n in ns):
        ctx.check(name, "energy identity (spectral): formulation's part of the residual", float("nan"),
                  False, "a run failed")
        return []
    fine = trs[ns[-1]]

    def sub(tr, n):
        k = (tr.X.shape[1] - 1) // n
        raw = types.SimpleNamespace(kappa=tr.raw.kappa[:, ::k], s_kappa=tr.raw.s_kappa[::k])
        return types.SimpleNamespace(t=tr.t, X=tr.X[:, ::k], raw=raw, forcing=tr.forcing,
                                     params=tr.params)

    def r(tr):
        out = dg.energy_identity_residual(tr, scale_window=(0.001, 0.004))
        return out[tr.t >= 0.001]

    own = [float(np.max(np.abs(r(trs[n]) - r(sub(fine, n))))) for n in ns[:-1]]
    okv = own[-1] <= 1e-6 and all(b < a for a, b in zip(own, own[1:]))
    ctx.check(name, "energy identity (spectral): formulation's part of the residual", own[-1], okv,
              f"max_t |r_N - r*_N| on [0.001, 0.004] (r*_N: the N = {ns[-1]} solution through the N-node "
              f"diagnostic, whose own quadrature error is O(1/N^2)) at N = {ns[:-1]}: {errs(own)}; "
              f"{_ctrl_text(kw)}; required decreasing and <= 1e-6 at N = {ns[-2]}")
    return own


def _ctrl_text(kw) -> str:
    return ", ".join(f"{k} {v:g}" for k, v in kw.items())


#: energy-identity residual allowed of a formulation declaring its discrete identity exact
#: (``energy_identity_exact``): its residual here is the samples' and the tolerance's floor
#: (measured moreau_links, semicircle, rtol 1e-10: 1.8e-9, 1.8e-9, 1.8e-9, 2.0e-8 at N = 16..128;
#: the second-order moreau: 4.1e-3, 9.5e-4, 2.3e-4, 5.8e-5)
EXACT_BOUND = 1e-6


def compute_verify_energy(ctx) -> dict:
    import types

    from ... import diagnostics as dg
    from ...cases import get_case
    from ...eigen import eigenvalues

    meths = formulations()
    if not meths:
        return {"unavailable": True}
    q = ctx.quick
    c = get_case("semicircle")
    lam1 = float(eigenvalues(1)[0])

    def traj(arr):
        raw = types.SimpleNamespace(kappa=arr["kappa"], s_kappa=arr["s_kappa"])
        return types.SimpleNamespace(t=arr["t"], X=arr["X"], raw=raw, forcing=c.forcing, params=c.params)

    ns = [16, 32, 64, 128] if q else [16, 32, 64, 128, 256]
    dt_e = 8e-6 if q else 4e-6        # fixed-step: the time part of the residual is negligible
    mono_all, worsts, data, curves = [], [], {}, {}
    for name in ctx.items(meths, "energy study"):
        cls = meths[name]
        inc, res_late, Gs = [], [], None
        spec = cls.is_spectral()
        ns_m = list(cls.get_tuning().ns_energy) if spec else method_ns(cls, ns, q)
        trs = {}
        for n in ns_m:
            kw = {"rtol": 1e-10} if "rtol" in cls.step_modes else {"dt": dt_e}
            _, arr = sim(ctx, "semicircle", name, n, 0.004, samples_per_period=50000, **kw)
            if arr is None:
                inc.append(float("nan")); res_late.append(float("nan"))
                continue
            tr = traj(arr)
            trs[n] = tr
            G = dg.elastic_energy(tr)
            inc.append(float(np.max(np.diff(G)) / G[0]))
            # normalised by max D over the evaluation window: the global max is D(0), the
            # unresolved initial layer of the semicircle, whose size depends on N
            r = dg.energy_identity_residual(tr, scale_window=(0.001, 0.004))
            late = tr.t >= 0.001
            res_late.append(float(np.max(np.abs(r[late]))))
            if n == ns_m[-1]:
                Gs = (tr.t, G)
        worst = max(inc)
        mono = bool(np.isfinite(worst) and worst <= 1e-12)
        mono_all.append(mono)
        worsts.append(worst)
        ctrl = "rtol 1e-10" if "rtol" in cls.step_modes else f"dt = {dt_e:g}"
        ctx.check(name, "passive semicircle: G = 1/2 int kappa^2 non-increasing (Theta_energy)", worst, mono,
                  f"max_k (G_k+1 - G_k)/G_0 over 201 samples of [0, 0.004], N = {ns_m}; {ctrl}; "
                  "required <= 1e-12")
        slope, used, _ = fit(ns_m, res_late)
        p = -slope
        if spec:
            own = _spectral_energy(ctx, name, trs, ns_m, traj, kw)
            data[name] = {"n": ns_m, "max_relative_increase": inc, "residual_late": res_late,
                          "order": p, "formulation_part": own}
            curves[name] = {"slope": slope, "residual": res_late, "n": ns_m,
                            "energy": None if Gs is None else {"t": Gs[0], "G": Gs[1]}}
            continue
        if cls.energy_identity_exact:     # no discretisation part (rftbench.testing)
            worst_r = max(res_late)
            ctx.check(name, "energy identity residual (eq. energy), declared exact", worst_r,
                      bool(math.isfinite(worst_r) and worst_r <= EXACT_BOUND),
                      f"max |dG/dt + D| / max D, both on t in [0.001, 0.004], = {errs(res_late)} at N = "
                      f"{ns_m} ({ctrl}); required <= {EXACT_BOUND:g} at every N: sampling and "
                      f"tolerance level, no discretisation part (the battery checks that it is flat in "
                      f"N and falls with the sampling)")
        else:
            ctx.check(name, "energy identity residual (eq. energy), order in N", p,
                      math.isfinite(p) and p >= cls.space_order - ORDER_WINDOW,
                      f"max |dG/dt + D| / max D, both on t in [0.001, 0.004], = {errs(res_late)} at N = {ns} "
                      f"({ctrl}); required: decays at >= declared space order {cls.space_order:g} - 0.15")
        data[name] = {"n": ns_m, "max_relative_increase": inc, "residual_late": res_late, "order": p}
        curves[name] = {"slope": slope, "residual": res_late, "n": ns_m, "energy": None if Gs is None else {"t": Gs[0], "G": Gs[1]}}
    ctx.claim("energy_monotone", f"max_k (G_k+1 - G_k)/G_0 = {max(worsts):.1e} over all formulations and N"
              if all(mono_all) else "G increased for some formulation", f"semicircle, kappa0 = 0, N = {ns}, every formulation",
              "reproduced" if all(mono_all) else "differs",
              "see verification matrix (non-increasing G and energy-identity residual rows)")

    # -- decay rate of perturbations: late-time decay of G vs 2 lambda_1 -----------------
    rate_ns = [16, 32, 64, 128]
    te = 0.02
    rates_all = {}
    for name in ctx.items(meths, "decay-rate study"):
        cls = meths[name]
        if q and "rtol" not in cls.step_modes:
            continue        # quick mode: 2000-4000 fixed steps per N; full mode runs them
        kw = {"rtol": 1e-10} if "rtol" in cls.step_modes else {"dt": 1e-5}
        rates = []
        spec = cls.is_spectral()
        r_ns = list(cls.get_tuning().ns_decay) if spec else method_ns(cls, rate_ns, q)
        for n in r_ns:
            _, arr = sim(ctx, "semicircle", name, n, te, samples_per_period=5000, **kw)
            if arr is None:
                rates.append(float("nan"))
                continue
            G = dg.elastic_energy(traj(arr))
            late = arr["t"] >= 0.01
            rates.append(float(-np.polyfit(arr["t"][late], np.log(G[late]), 1)[0]))
        r_ = np.array(rates)
        if spec:
            rel = float(r_[-1] / (2 * lam1) - 1.0)
            rates_all[name] = {"n": r_ns, "rates": rates, "observed_order": float("nan"),
                               "extrapolated": float(r_[-1]), "relative_error": rel}
            last = abs(r_[-1] - r_[-2])
            ctx.check(name, "late-time decay rate of G (semicircle) vs 2 lambda_1", rel,
                      abs(rel) <= 2e-3,
                      f"spectral (no extrapolation: the finest value, its last difference {last:.1e} the "
                      f"error estimate); fit of log G on t in [0.01, 0.02], N = {r_ns}: "
                      f"{', '.join(f'{v:.5f}' for v in rates)} vs 2 lambda_1 = {2 * lam1:.5f}; rtol 1e-10; "
                      "required |rel| <= 2e-3")
            continue
        dr = np.abs(np.diff(r_))
        # observed order from the last three levels (successive differences, not the answer)
        po = math.log2(dr[-2] / dr[-1]) if dr.size >= 2 and np.all(np.isfinite(dr[-2:])) and dr[-1] > 0 else float("nan")
        ext = r_[-1] + (r_[-1] - r_[-2]) / (2 ** po - 1) if math.isfinite(po) and po > 0 else float(r_[-1])
        rel = ext / (2 * lam1) - 1.0
        rates_all[name] = {"n": rate_ns, "rates": rates, "observed_order": po, "extrapolated": ext,
                           "relative_error": rel}
        bias = "" if "rtol" in cls.step_modes else f"; dt = 1e-5 (time bias ~ lambda_1 dt/2 = {lam1 * 1e-5 / 2:.1e} for order 1)"
        ctx.check(name, "late-time decay rate of G (semicircle) vs 2 lambda_1", rel,
                  abs(rel) <= 2e-3 + (0 if "rtol" in cls.step_modes else lam1 * 1e-5),
                  f"fit of log G on t in [0.01, 0.02], N = {rate_ns}: {', '.join(f'{v:.2f}' for v in rates)}; "
                  f"Richardson from the last two with the observed order {g(po)} (from the last three) {ext:.3f} vs 2 lambda_1 = {2 * lam1:.2f}{bias}; "
                  "required |rel| <= 2e-3 (+ lambda_1 dt for fixed step)")
    ctx.save_json("verify_energy.json", {"energy": data, "decay_rates": rates_all, "lambda_1": lam1})

    # -- invariances ---------------------------------------------------------------------
    inv_rows = []
    for name in ctx.items(meths, "invariance study"):
        cls = meths[name]
        kw = {"rtol": 1e-10} if "rtol" in cls.step_modes else {"dt": 0.05 / 50}
        for tf in TRANSFORMS:
            res, _ = ctx.compute("_report_invariance", {"case": "wave", "method": name, "n": 16,
                                                         "t_end": 0.05, "transform": tf, **kw})
            dev = res.get("max_deviation") if ok(res) else None
            # adaptive: the error control is not invariant (weights follow |y|), so the two
            # step sequences differ at the tolerance level; fixed step: Newton tolerance 1e-10
            tol = 100 * kw["rtol"] if "rtol" in kw else 1e-8
            passed, extra = dev is not None and dev <= tol, ""
            if dev is not None and dev > tol:
                # is the defect a discretisation error? the same test at N = 32
                r32, _ = ctx.compute("_report_invariance", {"case": "wave", "method": name, "n": 32,
                                                             "t_end": 0.05, "transform": tf, **kw})
                d32 = r32.get("max_deviation") if ok(r32) else None
                if tf == "reverse":
                    passed, extra = _reversal_defect(ctx, name, cls, dev, d32, tol, kw)
                elif d32 is not None:
                    extra = (f"; at N = 32: {d32:.2e} (ratio {dev / d32:.2f}: the scheme is not exactly "
                             f"{tf}-symmetric, the defect is a discretisation error of order "
                             f"{math.log2(dev / d32):.2f})")
            ctx.check(name, f"invariance under {tf} ({'rotation 0.9 + shift' if tf == 'rigid' else 'y -> -y' if tf == 'mirror' else 's -> 1-s'})",
                      float("nan") if dev is None else dev, passed,
                      f"wave test, N = 16, t = 0.05, {'rtol 1e-10' if 'rtol' in kw else 'dt 1e-3'}; max node "
                      f"deviation from the transformed solution; required <= {tol:.0e}"
                      + ("" if tf != "reverse" else " (exactly symmetric), or a discretisation error "
                         "converging at the declared rate (below)")
                      + ("" if dev is not None else f"; failed: {res.get('message')}") + extra)
            inv_rows.append((name, tf, dev))
    return {"ns": ns, "dt": dt_e, "lambda_1": lam1, "curves": curves, "rates": rates_all,
            "invariance": inv_rows}


def _reversal_defect(ctx, name, cls, d16, d32, tol, kw) -> tuple:
    r"""The reversal :math:`s\to1-s` swaps the ends, which no discretisation here is promised to
    reproduce exactly (spectral_ct anchors the rigid motion at s = 0; method_a_printed's one-sided
    end formulas): a reversal defect above the tolerance must then be a discretisation error --
    at N = 16 at most the solution's own N-vs-2N difference (the battery's criterion,
    :func:`rftbench.testing._reversal_check`), and converging at the declared rate: the
    least-squares order over N = 16, 32, 64, 128 within +-``ORDER_WINDOW`` of p (or the defect
    at the tolerance from N = 32 on); spectral (``space_order = inf``): on the
    declared quick ladder (``Tuning.ns_quick``) the LS rate b of :math:`e^{-bN}` over the >= 3
    defects above the tolerance is >= ``SPECTRAL_RATE``, decreasing
    (:func:`rftbench.diagnostics.geometric_rate`).  Returns ``(passed, detail)``."""
    _, a16 = sim(ctx, "wave", name, 16, 0.05, **kw)
    _, a32 = sim(ctx, "wave", name, 32, 0.05, **kw)
    if d32 is None or a16 is None or a32 is None:
        return False, "; a run at N = 16/32 failed"
    disc = float(np.max(np.abs(a16["X"][-1] - a32["X"][-1][::2])))
    small = d16 <= disc + tol
    if cls.is_spectral():
        ns = method_ns(cls, (), True)
        e = []
        for n in ns:
            r, _ = ctx.compute("_report_invariance", {"case": "wave", "method": name, "n": n,
                                                       "t_end": 0.05, "transform": "reverse", **kw})
            e.append(r.get("max_deviation") if ok(r) else float("nan"))
        b, used, mono = geometric_rate(ns, e, tol)
        conv = used >= 3 and b >= SPECTRAL_RATE and mono
        rate = (f"defects at N = {ns}: {errs(e)}; LS rate b over the {used} above the tolerance "
                f"(>= 3 needed) {g(b)}, required >= {SPECTRAL_RATE}, decreasing ({'yes' if mono else 'no'})")
    else:
        ns = [16, 32, 64, 128]
        e = [d16, d32]
        for n in ns[2:]:
            r, _ = ctx.compute("_report_invariance", {"case": "wave", "method": name, "n": n,
                                                       "t_end": 0.05, "transform": "reverse", **kw})
            e.append(r.get("max_deviation") if ok(r) else float("nan"))
        at_tol = d32 <= tol
        p = fit(ns, e, 0.0)[0] if all(map(math.isfinite, e)) else float("nan")
        p = -p if math.isfinite(p) else p          # defects fall with N: slope in 1/N
        conv = at_tol or abs(p - cls.space_order) <= ORDER_WINDOW
        rate = (f"defects at N = {ns}: {errs(e)}: LS order {g(p)} (required {cls.space_order:g} "
                f"+- {ORDER_WINDOW}{', or at the tolerance' if at_tol else ''})")
    return conv and small, (
        f"; not exactly reverse-symmetric: {rate}; vs the discretisation difference |X_16 - X_32| "
        f"= {disc:.1e}: required <= it + tol ({'yes' if small else 'no'})")


# ------------------------------------------------------------------------ amplitude
def compute_amplitude(ctx) -> dict:
    from ...cases import get_case
    from ...linear.theory import LinearPeriodicSolution

    q = ctx.quick
    c = get_case("6")
    u_lin = float(LinearPeriodicSolution(c.forcing, c.params.gamma).mean_speed)
    # spec amplitude_case6_periodic: N = 32, K = 16, Radau d = 3, eps log-spaced in [0.05, 2]
    try:
        from ...sweep import load_spec

        spec = load_spec("amplitude_case6_periodic")
        fixed = dict(spec.fixed)
    except Exception:  # noqa: BLE001 - fall back to the spec's documented values
        fixed = {"case": "6", "n": 32, "intervals": 16, "degree": 3, "scheme": "radau"}
    num = 6 if q else 13
    eps = [float(v) for v in np.geomspace(0.05, 2.0, num)]
    rows, U, iters = [], [], []
    for e in eps:
        try:
            res, _ = run(ctx, "periodic", {**fixed, "amplitude": e})
        except ImportError as exc:
            return {"unavailable": str(exc)}
        u = res.get("mean_speed") if ok(res) else None
        U.append(u)
        iters.append(res.get("iterations"))
        rows.append({"eps": e, "status": res.get("status"), "iterations": res.get("iterations"), "U": u})
    E, Uv = np.array(eps), np.array([np.nan if u is None else u for u in U])
    ratio = Uv / E**2
    dev_signed = ratio / u_lin - 1.0
    dev = np.abs(dev_signed)
    # discretisation floor: the sweep point nearest eps = 0.2 at (N, K) = (64, 32)
    i_f = int(np.argmin(np.abs(np.log(E / 0.2))))
    nr, kr = REFINED[q]
    res_f, _ = run(ctx, "periodic", {**fixed, "n": nr, "intervals": kr, "amplitude": eps[i_f]})
    floor = (abs(res_f["mean_speed"] / eps[i_f] ** 2 - ratio[i_f]) / abs(u_lin)
             if ok(res_f) and np.isfinite(ratio[i_f]) else float("nan"))
    # the same refinement at the smallest eps (Newton from the linear guess: iterations matter)
    res_0, _ = run(ctx, "periodic", {**fixed, "n": nr, "intervals": kr, "amplitude": eps[0]})
    if ok(res_0) and np.isfinite(ratio[0]):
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
    cfit = np.polyfit(np.log(E[small]), np.log(dev[small]), 1) if small.sum() >= 3 else None
    p = float(cfit[0]) if cfit is not None else float("nan")
    ctx.check("periodic collocation", "linear limit: remainder exponent p of U/eps^2 - <U>_lin ~ eps^p",
              p, math.isfinite(p) and abs(p - 2.0) <= ORDER_WINDOW,
              f"case 6, N = {fixed['n']}, K = {fixed['intervals']}, d = {fixed['degree']}; LS on eps = "
              f"{errs(E[small])} ({int(small.sum())} points; relative remainders {errs(dev[small])}); "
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
              f"LS fit U/eps^2 = a + b eps^2 + c eps^4 on eps = {errs(E[idx])}: a = {a_:.10f}; <U>_lin = "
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
              f"(eps = {errs(E)}); fitted C eps^{p:.2f} predicts "
              f"{(0.05 / np.exp(cfit[1])) ** (1 / p) if cfit is not None else float('nan'):.3g}")
    # time-stepping cross-check
    sim_pts, sim_ns = [], None
    n1, n2 = sim_ns = (32, 64) if q else (64, 128)
    for e in ([0.1, 1.0] if q else [0.1, 0.5, 1.0, 2.0]):
        ra, _ = sim(ctx, "6", "method_a", n1, 10.0, window=[5.0, 10.0], rtol=1e-10, amplitude=e,
                    samples_per_period=WINDOW_SAMPLES)
        rb, _ = sim(ctx, "6", "method_a", n2, 10.0, window=[5.0, 10.0], rtol=1e-10, amplitude=e,
                    samples_per_period=WINDOW_SAMPLES)
        j = int(np.argmin(np.abs(E - e)))
        if not (ok(ra) and ok(rb)):
            ctx.check("method_a vs periodic", f"eps = {e:g}: mean speed", float("nan"), False,
                      f"simulate failed: {ra.get('message')} / {rb.get('message')}")
            continue
        u1, u2 = ra["displacement_window"] / 5.0, rb["displacement_window"] / 5.0
        ue = richardson(u1, u2, 2.0)
        sim_pts.append((e, ue))
        if abs(E[j] - e) > 1e-12 * e:
            rp, _ = run(ctx, "periodic", {**fixed, "amplitude": e})
            up = rp.get("mean_speed") if ok(rp) else None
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
    return {"fixed": fixed, "num": num, "u_lin": u_lin, "rows": rows, "eps": E, "ratio": ratio,
            "relative_difference": dev, "exponent": p, "fit": cfit, "floor": floor, "eps5": eps5,
            "simulate_points": sim_pts, "simulate_ns": sim_ns}
