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
    rows = ["| case | status | iterations | 5 <U> along e_t(0,0) | 5 sign(U)|<V>| | change vs N=%d | 5 <U>_lin | time-stepper x0(10)-x0(5) | paper observed | decay rate (mean) |" % n_ref,
            "|---|---|---|---|---|---|---|---|---|---|"]
    data = {}
    for case in [str(i) for i in range(1, 10)]:
        res, _ = ctx.compute("periodic", {"case": case, "n": n, "intervals": K, "degree": 3,
                                          "scheme": "radau", "solver": "newton", "decay_rate": True})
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
        dec = res.get("decay_rate_mean")
        data[case] = {"collocation": res, "reference_n": ref, "linear_mean_speed": lin, "time_stepper_displacement": ts}
        mag = 5 * res["speed_magnitude"] * (1 if U >= 0 else -1) if U is not None else None
        rows.append(f"| {case} | {res.get('status')} | {res.get('iterations')} | {fmt(5 * U if U is not None else None)} | {fmt(mag)} | "
                    f"{fmt(abs(U - Uref) * 5 if U is not None and Uref is not None else None, 2)} | {fmt(5 * lin)} | {fmt(ts)} | "
                    f"{PRINTED_OBSERVED.get(case, '—')} | {fmt(dec)} |")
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
    d6 = data["6"]["collocation"].get("decay_rate_mean")
    if d6 is not None:
        lam1 = data["6"]["collocation"].get("lambda_1")
        ctx.check("collocation", "case 6: mean decay rate of the linearised shape operator / lambda_1",
                  -d6 / lam1, abs(-d6 / lam1 - 1) < 0.05,
                  "per_conv: contraction like exp(-lambda_1 t); the period-map multiplier exp(-T lambda_1) ~ 1e-218 is below round-off")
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
        "periodic orbit. Decay rate: mean over the orbit of the leading rate of the linearised shape operator "
        "(compare -lambda_1 = -500.56).",
        "",
        *rows,
    ])

