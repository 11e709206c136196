"""``rftbench periodic CASE``: the T-periodic orbit by CasADi collocation (Thm. ``thm:periodic``)."""
from __future__ import annotations

import gc
import sys

import numpy as np

from ..cases import get_case
from ._common import add_collocation_grid, emit, finite_float_arg, positive_int, table

__all__ = ["register", "periodic_result", "run_periodic", "DEFAULT_SOLVER"]

#: Default solver: measured faster than IPOPT on the square system (see the collocation docs).
DEFAULT_SOLVER = "newton"


def register(sub) -> None:
    p = sub.add_parser("periodic", help="periodic orbit by collocation in time (CasADi): mean "
                       "speed, displacement/rotation and work per period")
    p.add_argument("case", help="case name (see `rftbench cases`)")
    add_collocation_grid(p, 32, 32)
    p.add_argument("--scheme", choices=("legendre", "radau"), default="radau")
    p.add_argument("--solver", choices=("newton", "ipopt"), default=DEFAULT_SOLVER)
    p.add_argument("--amplitude", type=finite_float_arg("amplitude"), default=1.0,
                   help="scale eps of the case forcing (default 1)")
    p.add_argument("--max-iter", type=positive_int(1, "max_iter"), default=50)
    p.add_argument("--decay-rate", action="store_true",
                   help="also report the contraction rate of the linearised operator (vs -lambda_1)")
    p.add_argument("--floquet", action="store_true",
                   help="also report the leading Floquet exponent of the shape's period map "
                        "(continuous Magnus and discrete transcription; vs -lambda_1)")
    p.add_argument("--floquet-substeps", type=positive_int(1, "floquet_substeps"), default=8,
                   help="Magnus steps per collocation interval for --floquet (default 8)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run_periodic)


def periodic_result(case: str, n: int, intervals: int, degree: int, scheme: str = "radau",
                    solver: str = DEFAULT_SOLVER, amplitude: float = 1.0, max_iter: int = 50,
                    progress=None, decay_rate: bool = False, floquet: bool = False,
                    floquet_substeps: int = 8) -> tuple[dict, dict[str, np.ndarray]]:
    r"""Solve one periodic orbit; return ``(summary, arrays)``.

    ``summary`` holds scalars (status, iterations, mean_speed, displacement_per_period,
    rotation_per_period, work_per_period, constraint_violation, wall_time_s — the solve from
    the linear-theory guess, including continuation — total_time_s — with the symbolic
    build, ...) and
    ``arrays`` the orbit (``t``, ``s``, ``kappa_bar``, ``tau_bar``, ``t_coll``, ``theta0``,
    ``X0``) for the sweep store.  With ``decay_rate`` the spectral abscissa of the linearised
    shape operator along the orbit is added (``decay_rate_mean/min/max``, compare with
    :math:`-\lambda_1`; see :meth:`PeriodicCollocation.decay_rates`).  With ``floquet`` the
    leading Floquet exponent of the shape's period map (Thm. ``thm:periodic``, eq. ``per_conv``;
    :func:`rftbench.collocation.floquet.period_map_exponents`) is added: ``floquet_exponent``
    (continuous, commutator-free Magnus with ``floquet_substeps`` steps per interval),
    ``floquet_exponent_discrete`` (the linearised transcription itself), ``floquet_log10_multiplier``
    (:math:`T\mu_1/\ln10`), ``minus_lambda_1`` and ``floquet_substeps``; the spatial/temporal
    resolution is the solve's (``n``, ``intervals``, ``degree``, ``scheme``).  Bad input raises
    ``ValueError``.
    """
    from ..collocation import Collocation, PeriodicCollocation, PeriodicFilamentProblem
    from ..collocation.transcription import _quiet_stdout

    c = get_case(case)
    if c.window is None:
        raise ValueError(f"case {c.name!r} has no periodic forcing window (appendix test)")
    if c.forcing.m_max == 0:
        raise ValueError(f"case {c.name!r} has zero forcing: the periodic orbit is trivial")
    import time

    t_start = time.perf_counter()
    method = Collocation(intervals, degree, scheme)
    problem = PeriodicFilamentProblem(c.forcing, c.params, n)
    with _quiet_stdout():        # MUMPS prints a banner when its instance is destroyed
        pc = PeriodicCollocation(problem, method)
        sol = pc.solve(solver, amplitude=amplitude, max_iter=max_iter, progress=progress)
        n_unknowns = pc.nw
        rates = pc.decay_rates(sol.w, amplitude) if decay_rate else None
        if floquet:
            from ..collocation.floquet import period_map_exponents

            fl = period_map_exponents(pc, sol.w, amplitude, substeps=floquet_substeps,
                                      n_exponents=1)
        else:
            fl = None
        del pc
        gc.collect()
    out = {"case": c.name, "n": int(n), "intervals": method.intervals, "degree": method.degree,
           "scheme": scheme, "solver": solver, "amplitude": float(amplitude),
           "status": sol.status, "return_status": sol.return_status,
           "iterations": sol.iterations, "constraint_violation": sol.constraint_violation,
           "tolerance": sol.tolerance, "wall_time_s": sol.wall_time_s,
           "total_time_s": time.perf_counter() - t_start,
           "n_unknowns": n_unknowns, "gamma": c.params.gamma, "omega": c.params.omega}
    out.update(sol.outputs)
    out["displacement_5_time_units"] = 5.0 * sol.outputs["mean_speed"]
    if rates is not None:
        from ..linear.eigen import eigenvalues

        out["decay_rate_mean"] = rates["mean"]
        out["decay_rate_min"], out["decay_rate_max"] = rates["min"], rates["max"]
        out["lambda_1"] = float(eigenvalues(1)[0])
    if fl is not None:
        out.update({k: fl[k] for k in ("floquet_exponent", "floquet_exponent_discrete",
                                       "floquet_log10_multiplier", "minus_lambda_1")})
        out["floquet_substeps"] = fl["substeps"]
    out["continuation"] = sol.continuation
    arrays = {k: np.asarray(v) for k, v in sol.orbit.items()}
    return out, arrays


def run_periodic(args) -> int:
    def _stderr(msg):
        print(f"[periodic] {msg}", file=sys.stderr, flush=True)

    progress = _stderr if (not args.json and sys.stderr.isatty()) else None
    if progress:
        progress(f"case {args.case}: N={args.n}, K={args.intervals}, d={args.degree} "
                 f"({args.scheme}), solver {args.solver} ...")
    res, _ = periodic_result(args.case, args.n, args.intervals, args.degree, args.scheme,
                             args.solver, args.amplitude, args.max_iter, progress,
                             args.decay_rate, args.floquet, args.floquet_substeps)

    def human(r):
        flag = "" if r["status"] == "converged" else "   <-- NOT CONVERGED: numbers are not results"
        print(f"case {r['case']}  N={r['n']}  K={r['intervals']}  d={r['degree']} ({r['scheme']})"
              f"  solver={r['solver']}  amplitude={r['amplitude']:g}")
        rows = [("status", r["status"] + flag), ("return_status", r["return_status"]),
                ("iterations", r["iterations"]),
                ("constraint_violation (scaled)", r["constraint_violation"]),
                ("mean_speed", r["mean_speed"]),
                ("displacement_per_period (e_t, e_n at t=0)",
                 "%.10g, %.10g" % tuple(r["displacement_per_period"])),
                ("rotation_per_period", r["rotation_per_period"]),
                ("work_per_period", r["work_per_period"]),
                ("mean <U> of eq. swim_speed1", r["mean_swim_speed1"]),
                ("5 x mean_speed", r["displacement_5_time_units"]),
                ("basepoint displacement per period", "%.10g, %.10g"
                 % tuple(r["basepoint_displacement_per_period"])),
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
    sys.stdout.flush()
    from ..collocation.transcription import _quiet_stdout

    with _quiet_stdout():        # any solver instance still alive prints a banner when freed
        gc.collect()
    return 0
