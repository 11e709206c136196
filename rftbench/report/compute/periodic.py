r"""Computation of the periodic-orbit section (Theorem ``thm:periodic``).

The T-periodic solution as a boundary-value problem in time (collocation: Chebyshev in s,
Radau IIA in t, Newton), per case: its mean speed :math:`\langle U\rangle` along
:math:`e_t(0,0)` and the frame-independent :math:`|\langle V\rangle|`, the change against a
finer N, the linear prediction, and the time-stepper's displacement over [5, 10] (on the orbit:
transients decay like :math:`e^{-\lambda_1t}`).  The Floquet study (case 6): the leading
exponent :math:`\mu_1=\log|\rho_1|/T` of the linearised period map against amplitude
:math:`\varepsilon` (limit :math:`-\lambda_1` as :math:`\varepsilon\to0`, departure
:math:`O(\varepsilon^2)`, ``per_conv``) and against the Magnus sub-steps S.
"""
from __future__ import annotations

from ...diagnostics import richardson
from ..paper import printed
from ..status import ok

#: cases with a printed observed displacement (``tab:comparison``)
TABLE_CASES = ("6", "7", "8", "9")
FLOQUET_AMPLITUDES = (0.05, 0.25, 0.5, 1.0)
FLOQUET_SUBSTEPS = (4, 8, 16)
#: N of the method_a cross-check runs (the Table column is the first): the frame-independent
#: displacement is Richardson-extrapolated from both with method_a's order 2 (case 8,
#: |X(0,10) - X(0,5)| at rtol 1e-9: 0.1216276, 0.1215402, 0.1215174 at N = 100, 200, 400,
#: local orders 1.69, 1.93; Richardson 200/400 0.1215097 vs collocation 0.1215096)
TS_NS = (100, 200)
#: IDAS tolerance of those runs, in both modes. The check's bound holds method_a's space error
#: (the Richardson correction) and the collocation's change in N, not its time error, which
#: must therefore be far below them: case 7, N = 200, |X(0,10) - X(0,5)| moves by 6.8e-6
#: between rtol 1e-7 and 1e-9 (above the correction 2.3e-6: the quick report's check failed
#: there) and by 4.6e-8 between 1e-9 and 1e-10 (correction 4.1e-6); test_periodic_check_rtol
TS_RTOL = 1e-9


def _displacement_magnitude(arr, t1=5.0) -> float:
    """|X(0, t_end) - X(0, t1)| of a stored run (frame-independent)."""
    i = int(abs(arr["t"] - t1).argmin())
    d = arr["X"][-1, 0] - arr["X"][i, 0]
    return float((d[0] ** 2 + d[1] ** 2) ** 0.5)


def compute_periodic(ctx) -> dict:
    from ...api import linear_theory
    from ...eigen import eigenvalues

    n, K = (32, 16) if ctx.quick else (48, 32)
    n_ref = 48 if ctx.quick else 64
    ts_rtol = TS_RTOL
    cases = [str(i) for i in range(1, 10)]
    orbit = lambda case, nn, **kw: _orbit(case, nn, K, **kw)       # noqa: E731
    stepper = lambda case, nt: {"case": case, "method": "method_a", "n": nt, "t_end": 10.0,  # noqa: E731
                                "window": [5.0, 10.0], "rtol": ts_rtol}
    # the section's runs side by side (where the report runs a pool): the orbits, the Floquet
    # study's (_floquet_study) and the time-stepper runs of the Table cases
    ctx.prefetch_points("periodic", [orbit(c, n, floquet=True) for c in cases]
                        + [orbit(c, n_ref) for c in cases] + _floquet_points(n, K))
    ctx.prefetch_points("simulate", [stepper(c, nt) for c in cases if c in TABLE_CASES
                                     for nt in TS_NS])
    rows, data = [], {}
    for case in ctx.items(cases, "case"):
        res, _ = ctx.compute("periodic", orbit(case, n, floquet=True))
        ref, _ = ctx.compute("periodic", orbit(case, n_ref))
        lin = linear_theory(case, 12).mean_speed_converged
        ts = None
        mags = []
        if case in TABLE_CASES:
            for nt in TS_NS:
                tsr, tsa = ctx.compute("simulate", stepper(case, nt))
                if nt == TS_NS[0]:
                    ts = tsr.get("displacement_window")
                mags.append(_displacement_magnitude(tsa) if ok(tsr) else None)
        good = ok(res)
        U = res.get("mean_speed") if good else None
        Uref = ref.get("mean_speed") if ok(ref) else None
        data[case] = {"collocation": res, "reference_n": ref, "linear_mean_speed": lin, "time_stepper_displacement": ts}
        rows.append({"case": case, "status": res.get("status"), "iterations": res.get("iterations"),
                     "U5": 5 * U if U is not None else None,
                     "V5": 5 * res["speed_magnitude"] * (1 if U >= 0 else -1) if U is not None else None,
                     "change": abs(U - Uref) * 5 if U is not None and Uref is not None else None,
                     "linear5": 5 * lin, "time_stepper": ts,
                     "paper": printed(f"table_case{case}_observed") if case in TABLE_CASES else None,
                     "mu": res.get("floquet_exponent") if good else None,
                     "log10_multiplier": res.get("floquet_log10_multiplier") if good else None})
        if mags and None not in mags and good:
            mag, mag_ref = 5 * res["speed_magnitude"], (5 * ref["speed_magnitude"] if ok(ref) else None)
            ext = richardson(mags[0], mags[1], 2.0)
            est_ts, est_co = abs(ext - mags[1]), (abs(mag - mag_ref) if mag_ref is not None else float("nan"))
            diff = abs(mag - ext)
            bound = 3.0 * (est_ts + est_co)
            ctx.check("collocation vs method_a", f"case {case}: 5|<V>| vs |X(0,10) - X(0,5)| of "
                      f"method_a Richardson-extrapolated from N = {TS_NS[0]}, {TS_NS[1]}", diff,
                      diff <= bound,
                      f"frame-independent; collocation N={n}, K={K}, d=3 Radau: {mag:.9f} (change to "
                      f"N={n_ref}: {est_co:.1e}); method_a rtol {ts_rtol:g}: {mags[0]:.9f}, {mags[1]:.9f}, "
                      f"Richardson (order 2) {ext:.9f} (its correction {est_ts:.1e} the error estimate); "
                      f"required <= 3 (sum) = {bound:.1e}. Corrected check: it compared N = {TS_NS[0]} "
                      "alone within a relative 1e-3 said to be method_a's space error there; that "
                      f"error is measured here: {abs(mags[0] - ext) / ext:.1e} relative")
    for case in ("1", "2"):
        U = data[case]["collocation"].get("mean_speed")
        if U is not None:
            ctx.check("collocation", f"parity non-swimmer case {case}: |<U>| / |<U>_6|", abs(U / data["6"]["collocation"]["mean_speed"]),
                      abs(U / data["6"]["collocation"]["mean_speed"]) < 1e-6, f"N={n}, K={K}")
    lam1 = float(eigenvalues(1)[0])
    floquet = _floquet_study(ctx, n, K, lam1)
    data["floquet_study"] = floquet
    ctx.save_json("periodic_orbits.json", data)
    return {"n": n, "intervals": K, "n_ref": n_ref, "lambda_1": lam1, "rows": rows, "floquet": floquet}


def _orbit(case, n, K, **kw) -> dict:
    """The ``periodic`` parameters of one orbit of this section (Radau collocation, degree 3,
    Newton)."""
    return {"case": case, "n": n, "intervals": K, "degree": 3, "scheme": "radau",
            "solver": "newton", **kw}


def _floquet_base(n, K) -> dict:
    """The case-6 orbit of the Floquet study."""
    return _orbit("6", n, K, floquet=True)


def _floquet_points(n, K) -> list:
    """The ``periodic`` points of :func:`_floquet_study`."""
    base = _floquet_base(n, K)
    return ([dict(base, amplitude=a) for a in FLOQUET_AMPLITUDES]
            + [dict(base, floquet_substeps=S) for S in FLOQUET_SUBSTEPS])


def _floquet_study(ctx, n, K, lam1):
    """Case 6: Floquet exponent vs amplitude (eps -> 0 limit -lambda_1, O(eps^2) departure)
    and vs Magnus sub-steps (convergence); checks into the verification matrix."""
    base = _floquet_base(n, K)
    out = {"lambda_1": lam1, "amplitude": {}, "substeps": {}}
    for a in ctx.items(FLOQUET_AMPLITUDES, "Floquet amplitude"):
        r, _ = ctx.compute("periodic", dict(base, amplitude=a))
        mu = r.get("floquet_exponent") if ok(r) else None
        out["amplitude"][a] = {"mu": mu, "discrete": r.get("floquet_exponent_discrete"), "status": r.get("status")}
    for S in ctx.items(FLOQUET_SUBSTEPS, "Floquet Magnus steps"):
        r, _ = ctx.compute("periodic", dict(base, floquet_substeps=S))
        out["substeps"][S] = r.get("floquet_exponent") if ok(r) else None
    A = out["amplitude"]
    e1, e2 = 0.05, 0.25
    if A[e1]["mu"] is not None and A[e2]["mu"] is not None:
        # eps -> 0 limit from two amplitudes, mu = mu_0 + c eps^2 + O(eps^4)
        mu0 = (A[e1]["mu"] * e2**2 - A[e2]["mu"] * e1**2) / (e2**2 - e1**2)
        out["mu_eps0"] = mu0
        rel = abs(mu0 + lam1) / lam1
        ctx.check("collocation (Floquet)", "eps -> 0 limit of mu_1 (from eps = 0.05, 0.25) vs -lambda_1 (eigenvals), relative",
                  rel, rel < 1e-5, f"mu_0 = {mu0:.8f}; N={n}: spatial error of lambda_1^(N) spectrally small, "
                  "O(eps^4) remainder ~ 1e-7 relative")
    if all(A[a]["mu"] is not None for a in (0.05, 0.25, 0.5)):
        c = [(A[a]["mu"] + lam1) / a**2 for a in (0.05, 0.25, 0.5)]
        q = max(abs(v / c[0] - 1) for v in c[1:])
        ctx.check("collocation (Floquet)", "mu_1 + lambda_1 = O(eps^2): spread of (mu+lambda_1)/eps^2 over eps = 0.05, 0.25, 0.5",
                  q, q < 0.02, ", ".join(f"{v:.5g}" for v in c) + " (even in eps by the half-period "
                  "mirror symmetry; the O(eps^4) term is ~ 0.5 % at eps = 0.5)")
    sv = [out["substeps"][S] for S in FLOQUET_SUBSTEPS]
    if all(v is not None for v in sv):
        d1, d2 = abs(sv[1] - sv[0]), abs(sv[2] - sv[1])
        ctx.check("collocation (Floquet)", "eps = 1: mu_1 converges in the Magnus steps S = 4, 8, 16",
                  d2, d2 < d1 and d2 < 1e-5 * lam1, f"successive changes {d1:.2e}, {d2:.2e}")
        ctx.claim("periodic_contraction", f"mu_1 = {sv[2]:.6f} (case 6, eps = 1) vs -lambda_1 = {-lam1:.6f}",
                  f"collocation N={n}, K={K}, Magnus S=16", "reproduced",
                  f"eps -> 0: mu_1 -> {out['mu_eps0']:.6f}; departure O(eps^2)"
                  if "mu_eps0" in out else "")
    return out
