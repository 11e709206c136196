r"""Computations of the sections on the linear theory.

* ``eigenpairs``: the roots :math:`\xi_k` of :math:`\cos\xi\cosh\xi=1`, the eigenvalues
  :math:`\lambda_k=\xi_k^4` of :math:`\mathcal L=\partial_s^4` with free ends (``eigenvals``),
  orthonormality and parity of the eigenfunctions :math:`\psi_k` (``L_efuns``).
* ``linear``: the mean speed :math:`\langle U\rangle` and work :math:`W` of the paper's cases
  (``swim_speed1``, ``swim_speed2``, ``work``), the modal sums against the direct periodic solve,
  and the observations ``obs:obs`` (parity non-swimmers, reversible bad swimmers).
* ``linear_optimisation``: the optimal forcings of ``optimization`` and ``optimization2`` by
  IPOPT, each against its closed form (generalised eigenvalue / :math:`2\lambda_{min}(Q)`).
"""
from __future__ import annotations

import numpy as np

from ..paper import printed

S_PLOT = 301          # samples in s of the optimal-mode curves


def compute_eigenpairs(ctx) -> dict:
    from ...eigen import eigenvalues, mass_matrix, psi, xi

    z = xi([1, 2, 3])
    lam1 = float(eigenvalues(1)[0])
    for i, cid in enumerate(("xi_1", "xi_2", "xi_3")):
        ctx.claim_number(cid, float(z[i]), "Newton on cos x - sech x (machine precision)")
    ctx.claim_number("lambda_1", lam1, "xi_1^4")
    k = np.arange(1, 101)
    zz = xi(k)
    gap = float(np.max(np.abs(zz - (k + 0.5) * np.pi)[-10:]))
    ctx.claim("xi_asymptotic", f"|xi_k - (k+1/2)pi| <= {gap:.1e} for k=91..100",
              "k <= 100", "reproduced")
    orth = float(np.max(np.abs(mass_matrix(100) - np.eye(100))))
    ctx.check("eigenfunctions", "orthonormality k<=100 (max |G - I|)", orth, orth < 1e-12,
              "stable form of eq. L_efuns, 496-point Gauss-Legendre")
    s = np.linspace(0, 1, 201)
    par = max(float(np.max(np.abs(psi(kk, 1 - s) - (-1) ** (kk + 1) * psi(kk, s)))) for kk in range(1, 21))
    ctx.claim("efun_parity", f"max parity defect {par:.1e} (k<=20)", "stable psi_k", "reproduced"
              if par < 1e-12 else "differs")
    ctx.save_json("eigenvalues.json", {"xi": xi(np.arange(1, 21)).tolist(),
                                       "lambda": eigenvalues(20).tolist()})
    return {"xi": [float(v) for v in z], "lambda_1": lam1, "orthonormality": orth,
            "s": s, "psi": np.array([psi(kk, s) for kk in range(1, 7)])}


def compute_linear(ctx) -> dict:
    from ...cases import CASES
    from ...api import linear_theory

    rows, data = [], {}
    for name, case in CASES.items():
        if case.group == "appendix":
            continue
        r = linear_theory(name, 12).to_dict()
        data[name] = r
        rows.append({"case": name, "group": case.group, **{k: r[k] for k in (
            "mean_speed", "mean_speed_converged", "work_converged", "truncation_error")}})
    ctx.save_json("linear_cases.json", data)
    # observations obs:obs as checks on the linear theory
    if {"1", "2"} <= data.keys():
        worst = max(abs(data[c]["mean_speed_converged"]) for c in ("1", "2"))
        ctx.check("linear theory", "parity non-swimmers 1, 2: |<U>|", worst, worst < 1e-14,
                  "obs:obs (2)")
        ctx.claim("obs_parity", f"|<U>| <= {worst:.1e} for cases 1, 2", "direct linear solve; "
                  "random even/even and odd/odd forcings in tests/properties", "reproduced"
                  if worst < 1e-14 else "differs")
    if {"3", "4", "5", "6"} <= data.keys():
        bad = max(abs(data[c]["mean_speed_converged"]) for c in ("3", "4", "5"))
        good = abs(data["6"]["mean_speed_converged"])
        ctx.check("linear theory", "bad swimmers 3-5: max |<U>| / |<U>_6|", bad / good, bad / good < 0.05,
                  "obs:obs (3): reversible forcing swims little")
        ctx.claim("obs_reversible", f"max |<U>| of cases 3-5 = {bad / good:.3f} x |<U>| of case 6",
                  "direct linear solve; the vanishing of the term is a property test", "reproduced"
                  if bad / good < 0.05 else "differs", "small but nonzero, as the paper says")
    return {"rows": rows}


def _summary(opt) -> dict:
    return {k: getattr(opt, k) for k in ("status", "feasible", "mean_speed", "work",
                                         "closed_form_mean_speed")}


def _relative(opt) -> float:
    return abs(opt.mean_speed - opt.closed_form_mean_speed) / abs(opt.closed_form_mean_speed)


def compute_linear_optimisation(ctx) -> dict:
    try:
        from ...linear.optimize import norm_constrained_optima, parity_phase, solve_linear_optimum
    except ImportError:
        return {"unavailable": True}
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
    u_printed, u5_printed = printed("opt2_speed"), printed("opt2_linear_prediction_5")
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
              "differs", f"{u_printed:g} / {v_norm.mean_speed:.5f} = {u_printed / v_norm.mean_speed:.3f}; no "
              "normalisation in the paper explains the factor; not rescaled")
    ctx.claim("opt2_two_optima", f"two optima, U = {c8.mean_speed:.6g} each", "closed form on the lambda_min eigenspace",
              "reproduced", "but they are one forcing shifted by T/4 (identical periodic swimming)")
    ctx.claim("opt2_linear_prediction_5", 5 * v_norm.mean_speed, "5 x norm-only optimum", "differs",
              f"printed {u5_printed:g} uses the printed {u_printed:g}")
    for label, v in (("W-only", v_work), ("norm-only", v_norm)):
        ctx.check("linear optimisation", f"IPOPT vs closed form, {label} (1,12)", _relative(v),
                  abs(v.mean_speed - v.closed_form_mean_speed) <= 1e-8 * abs(v.closed_form_mean_speed),
                  "relative difference")
    s = np.linspace(0, 1, S_PLOT)
    return {"starts": starts, "opt1": _summary(opt1), "opt2": _summary(opt2),
            "v_work": _summary(v_work), "v_norm": _summary(v_norm),
            "opt2_work_range": [opt2.work_range_under_norms[0], opt2.max_work_under_norms],
            "opt2_start_statuses": sorted({r["return_status"] for r in opt2.starts}),
            "printed_speed": u_printed, "m1_fraction": float(frac[0]),
            "s": s, "opt1_A": np.array([opt1.A(s, m) for m in range(1, 4)]),
            "opt1_B": np.array([opt1.B(s, m) for m in range(1, 4)]),
            "cases": {lab: {"A": c.A(s), "B": c.B(s), "mean_speed": c.mean_speed}
                      for lab, c in (("(B) case 8", c8), ("(C) case 9", c9))},
            "case8_literal_speed": c8.mean_speed_literal}
