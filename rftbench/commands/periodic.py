"""``rftbench periodic PROBLEM``: the T-periodic orbit by CasADi collocation (Thm. ``thm:periodic``)."""
from __future__ import annotations

import sys

from ..api import periodic_orbit
from ._common import (add_collocation_grid, add_problem_args, add_run_guards, emit,
                      positive_int, problem_from_args, status_line, strict_exit, table)

__all__ = ["register", "run_periodic"]


def register(sub) -> None:
    p = sub.add_parser("periodic", help="periodic orbit by collocation in time (CasADi): mean "
                       "speed, displacement/rotation and work per period")
    add_problem_args(p)
    add_collocation_grid(p, 32, 32)
    p.add_argument("--scheme", choices=("legendre", "radau"), default="radau",
                   help="collocation nodes in time (default radau)")
    p.add_argument("--solver", choices=("newton", "ipopt"), default="newton",
                   help="Newton on the square system (default) or IPOPT")
    p.add_argument("--max-iter", type=positive_int(1, "max_iter"), default=50,
                   help="solver iterations (default 50)")
    p.add_argument("--decay-rate", action="store_true",
                   help="also report the contraction rate of the linearised operator (vs -lambda_1)")
    p.add_argument("--floquet", action="store_true",
                   help="also report the leading Floquet exponent of the shape's period map "
                        "(continuous Magnus and discrete transcription; vs -lambda_1)")
    p.add_argument("--floquet-substeps", type=positive_int(1, "floquet_substeps"), default=8,
                   help="Magnus steps per collocation interval for --floquet (default 8)")
    add_run_guards(p, large=True)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run_periodic)


def run_periodic(args) -> int:
    def _stderr(msg):
        print(f"[periodic] {msg}", file=sys.stderr, flush=True)

    progress = _stderr if (not args.json and sys.stderr.isatty()) else None
    if progress:
        progress(f"{args.problem}: N={args.n}, K={args.intervals}, d={args.degree} "
                 f"({args.scheme}), solver {args.solver} ...")
    res = periodic_orbit(problem_from_args(args), args.n, args.intervals, args.degree,
                         scheme=args.scheme, solver=args.solver, max_iter=args.max_iter,
                         decay_rate=args.decay_rate, floquet=args.floquet,
                         floquet_substeps=args.floquet_substeps, progress=progress,
                         allow_large=args.allow_large)
    result, res = res, res.to_dict()

    def human(r):
        print(f"problem {r['problem']}  N={r['n']}  K={r['intervals']}  d={r['degree']} "
              f"({r['scheme']})  solver={r['solver']}  gamma={r['gamma']:g}  omega={r['omega']:.6g}")
        rows = [("status", status_line(r)),
                ("iterations", r["iterations"]),
                ("constraint_violation (scaled)", r["constraint_violation"]),
                ("mean_speed", r["mean_speed"]),
                ("displacement_per_period (e_t, e_n at t=0)", r["displacement_per_period"]),
                ("rotation_per_period", r["rotation_per_period"]),
                ("work_per_period", r["work_per_period"]),
                ("mean <U> of eq. swim_speed1", r["mean_swim_speed1"]),
                ("basepoint displacement per period", r["basepoint_displacement_per_period"]),
                ("wall_time_s (solve)", r["wall_time_s"]),
                *([("decay rate <alpha> (min, max)", "%.6g (%.6g, %.6g); -lambda_1 = %.6g"
                    % (r["decay_rate_mean"], r["decay_rate_min"], r["decay_rate_max"],
                       -r["lambda_1"]))] if "decay_rate_mean" in r else []),
                *([("Floquet exponent: continuous (S=%d), discrete; -lambda_1" % r["floquet_substeps"],
                    "%.10g, %.10g; %.10g" % (r["floquet_exponent"], r["floquet_exponent_discrete"],
                                           r["minus_lambda_1"])),
                   ("log10 |multiplier| per period", r["floquet_log10_multiplier"])]
                  if "floquet_exponent" in r else []),
                ("total_time_s (build + solve)", r["total_time_s"])]
        print(table(rows, ["quantity", "value"]))
    emit(res, args.json, human)
    return strict_exit(args, result)
