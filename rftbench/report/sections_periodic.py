"""Report section: the periodic orbit by CasADi collocation (Theorem ``thm:periodic``),
cross-checked against the time-stepper and the linear theory."""
from __future__ import annotations

from .build import fmt, section

PRINTED_OBSERVED = {"6": -0.06013, "7": 0.02652, "8": -0.1204, "9": -0.1220}


@section(55, "periodic")
def periodic_orbits(ctx) -> str:
    try:
        from ..commands import periodic  # noqa: F401
    except ImportError:
        return "## Periodic orbit by collocation\n\n**Not available yet:** the collocation module has not landed."
    from ..commands.linear import linear_result

    n, K = (32, 16) if ctx.quick else (48, 32)
    n_ref = 48 if ctx.quick else 64
    rows = ["| case | status | iterations | 5 <U> along e_t(0,0) | 5 sign(U)|<V>| | change vs N=%d | 5 <U>_lin | time-stepper x0(10)-x0(5) | paper observed | Floquet exponent mu_1 | log10 multiplier |" % n_ref,
            "|---|---|---|---|---|---|---|---|---|---|---|"]
    data = {}
    for case in [str(i) for i in range(1, 10)]:
        res, _ = ctx.compute("periodic", {"case": case, "n": n, "intervals": K, "degree": 3,
                                          "scheme": "radau", "solver": "newton", "floquet": True})
        ref, _ = ctx.compute("periodic", {"case": case, "n": n_ref, "intervals": K, "degree": 3,
                                          "scheme": "radau", "solver": "newton"})
        lin = linear_result(case, 12)["mean_speed_converged"]
        ts = ts_mag = None
        if case in PRINTED_OBSERVED:
            tsr, tsa = ctx.compute("simulate", {"case": case, "method": "method_a", "n": 100, "t_end": 10.0,
                                                "window": [5.0, 10.0], "rtol": 1e-7 if ctx.quick else 1e-9})
            ts = tsr.get("displacement_window")
            if tsa is not None and tsr.get("status") == 0:
                i5 = int(abs(tsa["t"] - 5.0).argmin())
                dvec = tsa["X"][-1, 0] - tsa["X"][i5, 0]
                ts_mag = float((dvec[0] ** 2 + dvec[1] ** 2) ** 0.5)
        ok = res.get("status") == "converged"
        U = res.get("mean_speed") if ok else None
        Uref = ref.get("mean_speed") if ref.get("status") == "converged" else None
        mu = res.get("floquet_exponent") if ok else None
        data[case] = {"collocation": res, "reference_n": ref, "linear_mean_speed": lin, "time_stepper_displacement": ts}
        mag = 5 * res["speed_magnitude"] * (1 if U >= 0 else -1) if U is not None else None
        rows.append(f"| {case} | {res.get('status')} | {res.get('iterations')} | {fmt(5 * U if U is not None else None)} | {fmt(mag)} | "
                    f"{fmt(abs(U - Uref) * 5 if U is not None and Uref is not None else None, 2)} | {fmt(5 * lin)} | {fmt(ts)} | "
                    f"{PRINTED_OBSERVED.get(case, '—')} | {fmt(mu, 8)} | {fmt(res.get('floquet_log10_multiplier') if ok else None, 6)} |")
        if ts_mag is not None and ok:
            mag = 5 * res.get("speed_magnitude")
            rel = abs(mag - ts_mag) / ts_mag
            ctx.check("collocation vs method_a", f"case {case}: 5|<V>| vs |X(0,10) - X(0,5)| (N=100)", rel,
                      rel < 1e-3, f"relative, frame-independent; collocation N={n}, K={K}, d=3 Radau; "
                      "method_a space error ~1e-4 at N=100")
    for case in ("1", "2"):
        U = data[case]["collocation"].get("mean_speed")
        if U is not None:
            ctx.check("collocation", f"parity non-swimmer case {case}: |<U>| / |<U>_6|", abs(U / data["6"]["collocation"]["mean_speed"]),
                      abs(U / data["6"]["collocation"]["mean_speed"]) < 1e-6, f"N={n}, K={K}")
    floquet_rows, floquet = _floquet_study(ctx, n, K)
    data["floquet_study"] = floquet
    ctx.save_json("periodic_orbits.json", data)
    return "\n".join([
        "## Periodic orbit by collocation (`thm:periodic`)",
        "",
        f"The T-periodic solution computed directly as a boundary-value problem in time: curvature-tension "
        f"form (`theta_eqn`, `T_eqn`, `BCs`) with Chebyshev collocation in s (N = {n} intervals; spectral), "
        f"Radau IIA degree 3 on K = {K} intervals in time, Newton with MUMPS from the linear-theory guess. "
        "Mean speed from the centroid velocity (eq. `basepoint`) along e_t(0,0) of the orbit (which differs "
        "from the x-axis of a run started straight by a small angle: the cross-check uses the frame-independent "
        "displacement magnitude). 'change vs N' is the "
        "difference of 5<U> from a finer N (spectral convergence). The time-stepper column is `method_a` "
        "(N = 100) from a straight fibre: transients decay like exp(-lambda_1 t), so over [5, 10] it is on the "
        "periodic orbit. Floquet exponent: mu_1 = log|rho_1| / T of the leading multiplier rho_1 of the "
        "linearised period map of the shape (`per_conv`: contraction like exp(-T lambda_1), "
        "-lambda_1 = -500.5639), from the variational equation along the collocated orbit "
        "(commutator-free Magnus, 8 steps per interval; `rftbench.collocation.floquet`); the "
        "multiplier itself (~1e-218) is below round-off, so it is reported as a logarithm.",
        "",
        *rows,
        "",
        *floquet_rows,
    ])


def _floquet_study(ctx, n, K):
    """Case 6: Floquet exponent vs amplitude (eps -> 0 limit -lambda_1, O(eps^2) departure)
    and vs Magnus sub-steps (convergence); checks into the verification matrix."""
    from ..linear.eigen import eigenvalues

    lam1 = float(eigenvalues(1)[0])
    base = {"case": "6", "n": n, "intervals": K, "degree": 3, "scheme": "radau",
            "solver": "newton", "floquet": True}
    amps = [0.05, 0.25, 0.5, 1.0]
    subs = [4, 8, 16]
    rows = ["Floquet exponent of case 6 vs amplitude eps (kappa0 -> eps kappa0; S = 8 Magnus steps "
            f"per interval) and vs S (eps = 1); N = {n}, K = {K}. The discrete column is the exponent "
            "of the linearised transcription itself: Radau IIA is L-stable, |R(-h lambda_1)|^K >> "
            "exp(-lambda_1 T) unless K >> lambda_1 T, so the discrete period map contracts far less "
            "than the true one at this K (the orbit, i.e. the mean speed, is unaffected).", "",
            "| eps | S | mu_1 (continuous) | mu_1 + lambda_1 | (mu_1 + lambda_1) / eps^2 | discrete mu_1 (K intervals) |",
            "|---|---|---|---|---|---|"]
    out = {"lambda_1": lam1, "amplitude": {}, "substeps": {}}
    for a in amps:
        r, _ = ctx.compute("periodic", dict(base, amplitude=a))
        mu = r.get("floquet_exponent") if r.get("status") == "converged" else None
        out["amplitude"][a] = {"mu": mu, "discrete": r.get("floquet_exponent_discrete"), "status": r.get("status")}
        dev = None if mu is None else mu + lam1
        rows.append(f"| {a:g} | 8 | {fmt(mu, 10)} | {fmt(dev, 4)} | "
                    f"{fmt(dev / a**2 if dev is not None and a else None, 5)} | {fmt(r.get('floquet_exponent_discrete'), 6)} |")
    for S in subs:
        r, _ = ctx.compute("periodic", dict(base, floquet_substeps=S))
        out["substeps"][S] = r.get("floquet_exponent") if r.get("status") == "converged" else None
        if S != 8:
            rows.append(f"| 1 | {S} | {fmt(out['substeps'][S], 10)} | | | |")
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
    sv = [out["substeps"][S] for S in subs]
    if all(v is not None for v in sv):
        d1, d2 = abs(sv[1] - sv[0]), abs(sv[2] - sv[1])
        ctx.check("collocation (Floquet)", "eps = 1: mu_1 converges in the Magnus steps S = 4, 8, 16",
                  d2, d2 < d1 and d2 < 1e-5 * lam1, f"successive changes {d1:.2e}, {d2:.2e}")
        ctx.claim("periodic_contraction", f"mu_1 = {sv[2]:.6f} (case 6, eps = 1) vs -lambda_1 = {-lam1:.6f}",
                  f"collocation N={n}, K={K}, Magnus S=16", "reproduced",
                  f"eps -> 0: mu_1 -> {out['mu_eps0']:.6f}; departure O(eps^2)"
                  if "mu_eps0" in out else "")
    return rows, out

