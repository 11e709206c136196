"""Markdown of the periodic-orbit section (collocation, Floquet study)."""
from __future__ import annotations

from ..compute.periodic import FLOQUET_AMPLITUDES, FLOQUET_SUBSTEPS
from ..context import fmt


def _floquet_rows(f, n, K) -> list[str]:
    rows = ["Floquet exponent of case 6 vs amplitude eps (kappa0 -> eps kappa0; S = 8 Magnus steps "
            f"per interval) and vs S (eps = 1); N = {n}, K = {K}. The discrete column is the exponent "
            "of the linearised transcription itself: Radau IIA is L-stable, |R(-h lambda_1)|^K >> "
            "exp(-lambda_1 T) unless K >> lambda_1 T, so the discrete period map contracts far less "
            "than the true one at this K (the orbit, i.e. the mean speed, is unaffected).", "",
            "| eps | S | mu_1 (continuous) | mu_1 + lambda_1 | (mu_1 + lambda_1) / eps^2 | discrete mu_1 (K intervals) |",
            "|---|---|---|---|---|---|"]
    lam1 = f["lambda_1"]
    for a in FLOQUET_AMPLITUDES:
        mu, disc = f["amplitude"][a]["mu"], f["amplitude"][a]["discrete"]
        dev = None if mu is None else mu + lam1
        rows.append(f"| {a:g} | 8 | {fmt(mu, 10)} | {fmt(dev, 4)} | "
                    f"{fmt(dev / a**2 if dev is not None and a else None, 5)} | {fmt(disc, 6)} |")
    for S in FLOQUET_SUBSTEPS:
        if S != 8:
            rows.append(f"| 1 | {S} | {fmt(f['substeps'][S], 10)} | | | |")
    return rows


def render_periodic(ctx, d) -> str:
    if d.get("unavailable"):
        return "## Periodic orbit by collocation\n\n**Not available yet:** the collocation module has not landed."
    n, K = d["n"], d["intervals"]
    rows = ["| case | status | iterations | 5 <U> along e_t(0,0) | 5 sign(U)\\|<V>\\| | change vs N=%d | 5 <U>_lin | time-stepper x0(10)-x0(5) | paper observed | Floquet exponent mu_1 | log10 multiplier |" % d["n_ref"],
            "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in d["rows"]:
        paper = "—" if r["paper"] is None else r["paper"]
        rows.append(f"| {r['case']} | {r['status']} | {r['iterations']} | {fmt(r['U5'])} | {fmt(r['V5'])} | "
                    f"{fmt(r['change'], 2)} | {fmt(r['linear5'])} | {fmt(r['time_stepper'])} | "
                    f"{paper} | {fmt(r['mu'], 8)} | {fmt(r['log10_multiplier'], 6)} |")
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
        "periodic orbit (the matrix cross-check extrapolates its displacement magnitude from N = 100 and "
        "200 with order 2: at N = 100 alone its space error is ~1e-3 relative). Floquet exponent: mu_1 = log|rho_1| / T of the leading multiplier rho_1 of the "
        "linearised period map of the shape (`per_conv`: contraction like exp(-T lambda_1), "
        f"-lambda_1 = {-d['lambda_1']:.4f}), from the variational equation along the collocated orbit "
        "(commutator-free Magnus, 8 steps per interval; `rftbench.collocation.floquet`); the "
        "multiplier itself (~1e-218) is below round-off, so it is reported as a logarithm.",
        "",
        *rows,
        "",
        *_floquet_rows(d["floquet"], n, K),
    ])
