"""``rftbench optimize``: nonlinear optimal forcing on the periodic orbit (IPOPT on the collocation NLP).

Maximises the leftward mean speed of the T-periodic orbit over :math:`a_{1,k}, b_{1,k}`
(:math:`k\\le k_{max}`) subject to :math:`\\sum a^2=\\sum b^2=A^2` (default; analogue of eq.
``optimization2``) and/or the nonlinear work per period :math:`W=W^*` (``--work``; with
``--no-norm-constraint`` the analogue of eq. ``optimization``), with continuation in the
amplitude from the linear optimum, then re-verifies the optimum with the time-stepper
``method_a`` from a straight fibre.  See :mod:`rftbench.optimize`.
"""
from __future__ import annotations

import gc
import sys
import time

from ._common import add_collocation_grid, emit, positive_float, positive_int, table

__all__ = ["register", "optimize_result", "run_optimize"]


def register(sub) -> None:
    p = sub.add_parser("optimize", help="nonlinear optimal forcing: maximise the periodic orbit's "
                       "leftward mean speed by IPOPT on the collocation NLP")
    add_collocation_grid(p, 16, 16)
    p.add_argument("--k-max", type=positive_int(1, "k_max"), default=6,
                   help="eigenmodes psi_1..psi_kmax (default 6)")
    p.add_argument("--amplitude", type=positive_float("amplitude"), default=None,
                   help="A in sum a^2 = sum b^2 = A^2 (default 1; not with --no-norm-constraint)")
    p.add_argument("--work", type=positive_float("work"), default=None,
                   help="work per period W (eq. work); default: no work constraint")
    p.add_argument("--no-norm-constraint", dest="norm_constraint", action="store_false",
                   help="drop sum a^2 = sum b^2 = A^2 (then --work is required)")
    p.add_argument("--max-iter", type=positive_int(1, "max_iter"), default=300,
                   help="IPOPT iterations per continuation step (default 300)")
    p.add_argument("--verify-n", type=positive_int(8, "verify_n"), default=128,
                   help="segments of the time-stepper verification (default 128)")
    p.add_argument("--no-verify", dest="verify", action="store_false",
                   help="skip the time-stepper verification")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run_optimize)


def optimize_result(n: int = 16, intervals: int = 16, k_max: int = 6, amplitude=None, work=None,
                    norm_constraint: bool = True, degree: int = 3, max_iter: int = 300,
                    verify: bool = True, verify_n: int = 128, progress=None) -> dict:
    r"""Solve (:func:`rftbench.optimize.solve_nonlinear_optimum`) and verify; return plain data.

    Keys: ``status``, ``return_status``, ``iterations``, ``constraint_violation``,
    ``mean_speed`` (:math:`\bar U`, negative = leftward), ``work_per_period``, ``a``, ``b``,
    ``verified_mean_speed`` (time-stepper ``method_a`` at ``verify_n`` segments, window
    :math:`[2,4]`; ``None`` if not run), ``verification`` (its record), ``wall_time_s``
    (optimisation incl. build), ``n``, ``intervals``, ``k_max``, ``amplitude``, ``steps`` (the
    amplitude table) and the linear comparisons.  Bad input raises ``ValueError``.
    """
    from ..collocation.transcription import _quiet_stdout
    from ..optimize import solve_nonlinear_optimum, verify_by_time_stepping

    if norm_constraint and amplitude is None:
        amplitude = 1.0
    t0 = time.perf_counter()
    with _quiet_stdout():
        res = solve_nonlinear_optimum(n=n, intervals=intervals, k_max=k_max, amplitude=amplitude,
                                      work=work, norm_constraint=norm_constraint, degree=degree,
                                      max_iter=max_iter, progress=progress)
        gc.collect()
    out = res.as_dict()
    out["wall_time_s"] = time.perf_counter() - t0
    out["verified_mean_speed"] = None
    out["verification"] = None
    if verify and res.converged:
        if progress:
            progress(f"verifying with method_a, N = {verify_n}, window [2, 4] ...")
        v = verify_by_time_stepping(res.a, res.b, n=verify_n)
        out["verification"] = v
        out["verified_mean_speed"] = v["mean_speed"]
        if v["mean_speed"] is not None:
            out["verification_relative_difference"] = abs(v["mean_speed"] - res.mean_speed) / abs(res.mean_speed)
    return out


def _human(r: dict) -> None:
    flag = "" if r["status"] in ("optimal", "acceptable") else \
        "   <-- NOT CONVERGED: numbers are not an optimum"
    cons = []
    if r["norm_constraint"]:
        cons.append(f"sum a^2 = sum b^2 = {r['amplitude']:g}^2")
    if r["work_target"] is not None:
        cons.append(f"W = {r['work_target']:g}")
    print(f"max leftward mean speed  N={r['n']}  K={r['intervals']}  d={r['degree']}  "
          f"k_max={r['k_max']}  subject to {', '.join(cons)}")
    ver = r.get("verification") or {}
    rows = [("status", r["status"] + flag), ("return_status", r["return_status"]),
            ("iterations (all steps)", r["iterations"]),
            ("constraint_violation", r["constraint_violation"]),
            ("mean_speed (D.e(thbar)/T)", r["mean_speed"]),
            ("work_per_period", r["work_per_period"]),
            ("linear speed of these coefficients", r["linear_speed_of_coefficients"]),
            ("linear optimum speed", r["linear_optimum_speed"]),
            ("nonlinear speed of the linear optimum", r["nonlinear_speed_of_linear_optimum"]),
            ("verified_mean_speed (method_a, N=%s)" % ver.get("n"), r["verified_mean_speed"]),
            ("wall_time_s", r["wall_time_s"]),
            ("a", ", ".join(f"{v:.6g}" for v in r["a"])),
            ("b", ", ".join(f"{v:.6g}" for v in r["b"]))]
    print(table(rows, ["quantity", "value"]))
    print()
    print(table([(s["amplitude"], s["status"], s["iterations"], s["constraint_violation"],
                  s["mean_speed"], s["linear_speed_of_coefficients"], s["linear_optimum_speed"],
                  s["delta_coefficients"], s["delta_modulo_time_shift"], s["work_per_period"])
                 for s in r["steps"]],
                ["A", "status", "iter", "violation", "U nonlinear", "U_lin(coeffs)",
                 "A^2 U_lin_opt", "|dc|", "|dc| mod shift", "W"]))


def run_optimize(args) -> int:
    def _stderr(msg):
        print(f"[optimize] {msg}", file=sys.stderr, flush=True)

    progress = _stderr if (not args.json and sys.stderr.isatty()) else None
    res = optimize_result(args.n, args.intervals, args.k_max, args.amplitude, args.work,
                          args.norm_constraint, args.degree, args.max_iter, args.verify,
                          args.verify_n, progress)
    emit(res, args.json, _human)
    sys.stdout.flush()
    from ..collocation.transcription import _quiet_stdout

    with _quiet_stdout():
        gc.collect()
    return 0
