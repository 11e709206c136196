"""Report sections.  Each states its method and resolution next to every number."""
from __future__ import annotations

import math

import numpy as np

from .build import section
from .io import pyplot, save_figure

TWO_PI = 2 * math.pi


def _not_available(title: str, what: str) -> str:
    return f"## {title}\n\n**Not available yet:** {what}. No numbers are shown for it."


@section(10, "eigenpairs")
def eigenpairs(ctx) -> str:
    from ..linear.eigen import eigenvalues, mass_matrix, psi, xi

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
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 3.2))
    for kk in range(1, 7):
        ax.plot(s, psi(kk, s), label=f"$\\psi_{kk}$")
    ax.set_xlabel("s"); ax.set_title("First six eigenfunctions of $\\mathcal{L}$ (fig:eigenfunctions)")
    ax.legend(ncol=6, fontsize=7, loc="upper center")
    save_figure(fig, ctx.figure_path("eigenfunctions.png"))
    ctx.save_json("eigenvalues.json", {"xi": xi(np.arange(1, 21)).tolist(),
                                       "lambda": eigenvalues(20).tolist()})
    return "\n".join([
        "## Eigenpairs of the linearised operator (`eigenvals`, `L_efuns`)",
        "",
        f"xi_1..3 = {z[0]:.12f}, {z[1]:.12f}, {z[2]:.12f}; lambda_1 = xi_1^4 = {lam1:.8f}. "
        f"Orthonormality of psi_1..psi_100: max |G - I| = {orth:.1e} (the printed formula loses all "
        "digits from k ~ 8 on; we evaluate a cancellation-free form, see `rftbench/linear/eigen.py`).",
        "",
        "![eigenfunctions](figures/eigenfunctions.png)",
    ])


@section(20, "linear")
def linear_cases(ctx) -> str:
    from ..cases import CASES
    from ..commands.linear import linear_result

    rows = ["| case | group | <U> (k_max=12, printed sums) | <U> converged | 5<U> | W converged | modal truncation |",
            "|---|---|---|---|---|---|---|"]
    data = {}
    for name, case in CASES.items():
        if case.group == "appendix":
            continue
        try:
            r = linear_result(name, 12)
        except ImportError as exc:  # cases 8/9 need the linear optimisation module
            rows.append(f"| {name} | {case.group} | not available ({exc.name}) | | | | |")
            continue
        data[name] = r
        rows.append(f"| {name} | {case.group} | {r['mean_speed']:.6g} | {r['mean_speed_converged']:.8g} | "
                    f"{5 * r['mean_speed_converged']:.5g} | {r['work_converged']:.6g} | {r['truncation_error']:.1e} |")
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
    return "\n".join([
        "## Linear theory of the paper's swimmers (`swim_speed1`, `swim_speed2`, `work`)",
        "",
        "Mean speed <U> per unit time along e_t(0,0) and work W per unit time (W >= 0: the printed "
        "closed form of eq. `work`; its intermediate line has the opposite sign, see "
        "`rftbench/linear/theory.py`). 'printed sums' = eq. `swim_speed2` truncated at k_max = 12; "
        "'converged' = direct Chebyshev solve (degree 96) of the linear periodic problem "
        "(`theta_eqn2_2`), which the modal sums approach like k_max^-2. gamma = 1, omega = 2 pi, "
        "||F1|| = ||F2|| = 1.",
        "",
        *rows,
    ])


@section(30, "linear_optimisation")
def linear_optimisation(ctx) -> str:
    try:
        from ..linear import optimize  # noqa: F401
    except ImportError:
        return _not_available("Linear optimal forcing (`optimization`, `optimization2`)",
                              "the CasADi linear optimisation module has not landed")
    from . import sections_optimize

    return sections_optimize.render(ctx)


from . import sections_sim  # noqa: E402,F401  (registers the simulation sections)
from . import sections_bench  # noqa: E402,F401
from . import sections_verify  # noqa: E402,F401
from . import sections_periodic  # noqa: E402,F401
from . import sections_nlopt  # noqa: E402,F401
