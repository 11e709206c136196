r"""Computation of the nonlinear optimal forcing section (beyond the paper; :mod:`rftbench.optimize`).

Maximise the leftward mean speed of the periodic orbit over the coefficients
:math:`a_k, b_k` (:math:`k\le k_{max}`) subject to :math:`\sum a^2=\sum b^2=A^2` (the norm-only
analogue of eq. ``optimization2``, whose linear optimum is case 8), continued in A from the
linear optimum and every step re-verified by the time-stepper ``method_a`` from a straight
fibre.  What the section measures is the nonlinear departure
:math:`d(A)=1-U_{opt}/(A^2U_{lin})`, which is :math:`O(A^2)`; a verification or a resolution
change counts only if it resolves that departure (``VERIFY_FRACTION``).  Results come from the
``optimize`` runner through the sweep store (``ctx.compute``).
"""
from __future__ import annotations

import math

import numpy as np

from ..status import ok

K_MAX = 6
#: (N, K) of the collocation: quick mode runs the coarse grid only; the full report runs the
#: fine grid and shows the change against the coarse one (the quick report's point, cached in
#: the store).
COARSE, FINE = (16, 16), (32, 32)
#: Target amplitude of the continuation per grid (the coarse grid stops where its steps stay
#: on physical orbits, W > 0).
A_MAX = {COARSE: 2.0, FINE: 3.0}
#: "Time-stepper speed = optimised speed" must resolve what the section measures, the
#: nonlinear departure d(A) = 1 - U_opt / (A^2 U_lin): the relative difference must be below
#: VERIFY_FRACTION * |d(A)|.
VERIFY_FRACTION = 0.1


def _point(n, K) -> dict:
    return {"n": n, "intervals": K, "degree": 3, "k_max": K_MAX, "amplitude": A_MAX[n, K], "constraint": "norm",
            "first": 0.25, "ratio": 2.0, "max_iter": 300, "verify": True, "verify_n": 128}


def small_amplitude_exponent(steps) -> tuple[float, list]:
    r"""Exponent :math:`p` of the departure :math:`d(A)=1-\bar U/(A^2U^{lin})\sim A^p` between
    the two smallest converged amplitudes (``nan`` if fewer than two)."""
    st = [s for s in steps if ok(s)][:2]
    d = [1 - s["mean_speed"] / s["linear_mean_speed"] for s in st]
    if len(d) < 2 or d[0] <= 0 or d[1] <= 0:
        return math.nan, d
    return math.log(d[1] / d[0]) / math.log(st[1]["amplitude"] / st[0]["amplitude"]), d


def _checks(ctx, res, ref, label) -> None:
    """Verification-matrix rows of one continuation ``res`` and, if ``ref`` (a coarser grid)
    is given, the resolution change; tolerances relative to the nonlinear departure
    (``VERIFY_FRACTION``)."""
    steps = res["steps"]
    ctx.check("nonlinear optimum", f"{label}: continuation to A = {res['amplitude']:g} converged",
              res["solver_status"], ok(res),
              "every step IPOPT Solve_Succeeded/Solved_To_Acceptable_Level with scaled constraint violation <= 1e-9")
    for s in steps:
        if not ok(s):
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
    p, d = small_amplitude_exponent(steps)
    ctx.check("nonlinear optimum", f"{label}: exponent of 1 - U_opt/(A^2 U_lin) at the two smallest A", p,
              abs(p - 2) <= 0.3, f"O(A^2) departure from the linear optimum; d = {', '.join(f'{x:.3g}' for x in d)}")
    if ref is not None:
        pairs = [(s, r) for s, r in zip(steps, ref["steps"]) if ok(s) and ok(r)]
        q = [abs(s["mean_speed"] - r["mean_speed"]) / abs(s["mean_speed"])
             / abs(1.0 - s["mean_speed"] / s["linear_mean_speed"]) for s, r in pairs]
        worst = max(q, default=math.nan)
        ctx.check("nonlinear optimum", f"{label}: relative change of U_opt vs N = {ref['n']}, "
                  f"K = {ref['intervals']}, in units of the nonlinear departure", worst,
                  bool(q) and worst <= VERIFY_FRACTION,
                  f"max over the {len(pairs)} common amplitudes; required <= {VERIFY_FRACTION:g} (the "
                  "coarse grid resolves the departure from the linear optimum)")


def _coefficients(res, last) -> dict:
    """The last converged step's coefficients / A, time-shifted onto the linear optimum's."""
    from ...optimize import delta_modulo_time_shift, time_shift

    c = np.concatenate([last["a"], last["b"]])
    cl = np.concatenate([res["linear_a"], res["linear_b"]]) * (last["amplitude"] / res["amplitude"])
    ca = time_shift(c, delta_modulo_time_shift(c, cl)[1]) / last["amplitude"]
    return {"amplitude": last["amplitude"], "k_max": len(last["a"]), "nonlinear": ca,
            "linear": cl / last["amplitude"]}


def compute_nonlinear_optimum(ctx) -> dict:
    try:
        from ... import optimize  # noqa: F401
    except ImportError:
        return {"unavailable": "the nonlinear optimiser has not landed"}
    grids = [COARSE] if ctx.quick else [FINE, COARSE]
    n, K = grids[0]
    res = ctx.compute("optimize", _point(n, K))[0]
    ref = ctx.compute("optimize", _point(*grids[1]))[0] if len(grids) > 1 else None
    for r in (res, ref):
        if r is not None and "steps" not in r:
            return {"failed": r.get("message")}
    ref_by_A = {} if ref is None else {round(s["amplitude"], 12): s for s in ref["steps"]}
    ref_steps = [ref_by_A.get(round(s["amplitude"], 12), {"status": "failed"}) for s in res["steps"]]
    _checks(ctx, res, None if ref is None else {"n": ref["n"], "intervals": ref["intervals"], "steps": ref_steps},
            f"norm, N = {n}, K = {K}")
    ctx.save_json("nonlinear_optimum.json", {"norm": res, "norm_coarser_grid": ref})
    conv = [s for s in res["steps"] if ok(s)]
    return {"grids": grids, "result": res, "reference_steps": ref_steps if ref is not None else None,
            "converged": conv, "coefficients": _coefficients(res, conv[-1]) if conv else None}
