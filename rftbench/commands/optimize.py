"""``rftbench optimize``: the nonlinear optimal stroke on the periodic orbit (:func:`rftbench.api.optimal_forcing`).

Maximises the leftward mean speed of the T-periodic orbit over :math:`a_{m,k}, b_{m,k}`
(:math:`m\\le m_{max}`, :math:`k\\le k_{max}`; JSON ``a``, ``b`` per harmonic for
``--m-max`` > 1) subject to :math:`\\sum a^2=\\sum b^2=A^2` (default; analogue of eq.
``optimization2``) and/or the nonlinear mean power :math:`W=W^*` (work per unit time, eq.
``work``; ``--work``; with
``--no-norm-constraint`` the analogue of eq. ``optimization``), with continuation in the
amplitude from the linear optimum; every converged step is re-verified by the time-stepper
``method_a`` from a straight fibre (at ``--verify-n`` and half of it, Richardson-extrapolated).
"""
from __future__ import annotations

import math
import sys

from ..api import OPTIMIZE_SOLVERS, optimal_forcing
from ._common import (add_collocation_grid, add_run_guards, emit, finite_float_arg, positive_float,
                      positive_int, status_line, strict_exit, table)

__all__ = ["register", "run_optimize"]


def register(sub) -> None:
    p = sub.add_parser("optimize", help="nonlinear optimal forcing: maximise the periodic orbit's "
                       "leftward mean speed on the collocation NLP (reduced Newton-KKT, IPOPT)")
    add_collocation_grid(p, 16, 16)
    p.add_argument("--k-max", type=positive_int(1, "k_max"), default=6,
                   help="eigenmodes psi_1..psi_kmax (default 6)")
    p.add_argument("--m-max", type=positive_int(1, "m_max"), default=1,
                   help="temporal harmonics cos(m w t), sin(m w t), m <= m_max (eq. optimization; "
                        "default 1); needs --intervals > 4 m_max")
    p.add_argument("--amplitude", type=positive_float("amplitude"), default=None,
                   help="A in sum a^2 = sum b^2 = A^2 (default 1; not with --no-norm-constraint)")
    p.add_argument("--work", type=positive_float("work"), default=None,
                   help="mean power W = work per period / T (eq. work); default: no work constraint")
    p.add_argument("--no-norm-constraint", dest="norm_constraint", action="store_false",
                   help="drop sum a^2 = sum b^2 = A^2 (then --work is required)")
    p.add_argument("--gamma", type=finite_float_arg("gamma"), default=1.0,
                   help="drag anisotropy gamma > -1 (default 1)")
    p.add_argument("--omega", type=positive_float("omega"), default=2 * math.pi,
                   help="angular frequency (default 2 pi)")
    p.add_argument("--first", type=positive_float("first"), default=None,
                   help="first continuation amplitude (default: one step straight to the target, "
                        "the sequence 0.25, 0.5, ... only if that step fails)")
    p.add_argument("--ratio", type=positive_float("ratio"), default=2.0,
                   help="continuation ratio A_j+1 / A_j > 1 (default 2)")
    p.add_argument("--max-iter", type=positive_int(1, "max_iter"), default=300,
                   help="iterations per continuation step: IPOPT's; the reduced Newton stops at "
                        "min(this, 30) per stage (default 300)")
    p.add_argument("--solver", choices=OPTIMIZE_SOLVERS, default="auto",
                   help="auto (default): Newton on the KKT conditions reduced to the coefficients, "
                        "IPOPT on the full NLP for a step where it fails; reduced or ipopt: only one")
    p.add_argument("--verify-n", type=positive_int(16, "verify_n"), default=128,
                   help="segments of the time-stepper verification, also run at half (default 128)")
    p.add_argument("--verify-rtol", type=positive_float("verify_rtol"), default=1e-3,
                   help="the optimum is 'success' only if the time-stepper's speed agrees to this "
                        "relative tolerance (default 1e-3); a disagreement is 'failed'")
    p.add_argument("--no-verify", dest="verify", action="store_false",
                   help="skip the time-stepper verification")
    add_run_guards(p, large=True)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run_optimize)


def _human(r: dict) -> None:
    cons = []
    if r["norm_constraint"]:
        cons.append(f"sum a^2 = sum b^2 = {r['amplitude']:g}^2")
    if r["work_target"] is not None:
        cons.append(f"W = {r['work_target']:g}")
    print(f"max leftward mean speed  N={r['n']}  K={r['intervals']}  d={r['degree']}  "
          f"k_max={r['k_max']}  m_max={r.get('m_max', 1)}  gamma={r['gamma']:g}  omega={r['omega']:.6g}  "
          f"subject to {', '.join(cons)}")
    rows = [("status", status_line(r)), ("message", r["message"]),
            ("iterations (all steps)", r["iterations"]),
            ("constraint_violation", r["constraint_violation"]),
            ("mean_speed (D.e(thbar)/T)", r["mean_speed"]),
            ("work_per_period", r["work_per_period"]),
            ("linear speed of these coefficients", r["linear_speed_of_coefficients"]),
            ("linear optimum speed", r["linear_optimum_speed"]),
            ("nonlinear speed of the linear optimum", r["nonlinear_speed_of_linear_optimum"]),
            ("verified mean speed (method_a, Richardson)", r["verified_mean_speed_extrapolated"]),
            ("verified relative difference", r["verified_relative_difference"]),
            ("wall_time_s", r["wall_time_s"]),
            ("a", r["a"]), ("b", r["b"])]
    if r.get("m_max", 1) > 1:
        rows.append(("share of the coefficient norm per harmonic", r.get("harmonic_share")))
    print(table(rows, ["quantity", "value"]))
    print()
    print(table([(s["amplitude"], s["status"], s.get("solver"), s["iterations"], s["constraint_violation"],
                  s["mean_speed"], s["linear_mean_speed"], s["verified_mean_speed_extrapolated"],
                  s["delta_modulo_time_shift"], s["work_per_period"])
                 for s in r["steps"]],
                ["A", "status", "solver", "iter", "violation", "U nonlinear", "A^2 U_lin_opt",
                 "U verified", "|dc| mod shift", "W"]))


def run_optimize(args) -> int:
    def _stderr(msg):
        print(f"[optimize] {msg}", file=sys.stderr, flush=True)

    progress = _stderr if (not args.json and sys.stderr.isatty()) else None
    res = optimal_forcing(args.n, args.intervals, args.k_max, amplitude=args.amplitude,
                          work=args.work, norm_constraint=args.norm_constraint,
                          degree=args.degree, gamma=args.gamma, omega=args.omega,
                          first=args.first, ratio=args.ratio, max_iter=args.max_iter,
                          verify=args.verify, verify_n=args.verify_n,
                          verify_rtol=args.verify_rtol, m_max=args.m_max, progress=progress,
                          allow_large=args.allow_large, solver=args.solver)
    emit(res.to_dict(), args.json, _human)
    return strict_exit(args, res)
