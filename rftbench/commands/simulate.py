"""``rftbench simulate PROBLEM ...`` (time-step a problem with one formulation) and
``rftbench methods`` (the formulation registry with declared orders).

Exit codes: 0 when the run was carried out -- *including* a solver failure, which is data
(``status`` ``failed`` and the solver's ``message`` in the output, diagnostics of the samples
reached), 1 for a solver failure with ``--strict``; 2 for bad input (unknown problem or method, N below the method's ``min_n``,
non-finite or non-positive times/tolerances, ``--beta`` not finite and > 0 or with another
method than ``penalty``, ``--rtol`` with ``--dt``, a window outside
``[0, t_end]``, an output path that cannot be written, a run above the documented size limits
without ``--allow-large``), with one line on stderr (see :mod:`rftbench.cli`).
"""
from __future__ import annotations

import os

from .._util import InputError, atomic_write_npz, check_writable, dumps
from ..api import methods, simulate
from ..composition import COMPOSE_TOL
from ._common import (add_beta_arg, add_problem_args, add_run_guards, emit, finite_float_arg,
                      method_with_beta, positive_float, positive_int, problem_from_args,
                      status_line, strict_exit, table)

__all__ = ["register", "run_simulate", "run_methods"]


def register(sub) -> None:
    p = sub.add_parser("simulate", help="time-step a problem with one formulation")
    add_problem_args(p)
    p.add_argument("--method", default="method_a",
                   help="formulation (see `rftbench methods`; default method_a)")
    add_beta_arg(p)
    p.add_argument("--n", type=positive_int(1, "N"), default=100,
                   help="number of segments N (default 100, the paper's choice)")
    p.add_argument("--t-end", type=finite_float_arg("t_end"), default=None,
                   help="final time (default: the problem's; 10 periods for a file without "
                        "[time])")
    p.add_argument("--window", type=finite_float_arg("window"), nargs=2, metavar=("T1", "T2"),
                   default=None, help="averaging window of the displacement and mean speed "
                   "(default: the problem's when it lies in [0, t_end], else the last two "
                   "periods)")
    steps = p.add_mutually_exclusive_group()
    steps.add_argument("--rtol", type=positive_float("rtol"), default=None,
                       help="relative tolerance of an adaptive run (default 1e-6 for "
                            "tolerance-driven methods)")
    steps.add_argument("--dt", type=positive_float("dt"), default=None,
                       help="fixed time step (a fixed-step run; not with --rtol)")
    p.add_argument("--samples-per-period", type=positive_int(4, "samples per period"),
                   default=50, help="output samples per forcing period (default 50)")
    p.add_argument("--compose-after", type=positive_int(2, "compose-after"), default=None,
                   metavar="M", help="integrate M periods and compose the rest from the last "
                   "period's rigid motion, if the shape is periodic there (exact for a fixed "
                   "step dividing the period; else the whole span is integrated)")
    p.add_argument("--compose-tol", type=positive_float("compose-tol"), default=COMPOSE_TOL,
                   metavar="TOL", help="largest shape residual over the last integrated period "
                   f"(max node distance) at which --compose-after composes (default {COMPOSE_TOL:g})")
    p.add_argument("--save", metavar="FILE.npz", default=None,
                   help="write t, X, kappa, s_kappa (+ theta, tension) and the result JSON")
    p.add_argument("--animate", metavar="FILE.gif", default=None,
                   help="write an animation of the swimmer in the lab frame (Pillow GIF)")
    add_run_guards(p, large=True)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run_simulate)

    m = sub.add_parser("methods", help="list the formulation registry and declared orders")
    m.add_argument("--json", action="store_true", help="print one JSON object")
    m.set_defaults(func=run_methods)


#: Rows of the human-readable output: (key, label).
_ROWS = (("status", "status"), ("message", "message"), ("problem", "problem"),
         ("method", "method"), ("beta", "beta (penalty)"), ("n", "N"), ("t_end", "t_end"), ("window", "window"),
         ("rtol", "rtol"), ("dt", "dt"),
         ("mean_speed", "mean speed (window, along the body)"),
         ("mean_speed_per_period", "mean displacement per period"),
         ("displacement_window", "x0(T2) - x0(T1)"),
         ("predicted_displacement_window", "int U dt over the window (eq. swim_speed1)"),
         ("x0_final", "X(0, t_end)"), ("end_to_end_final", "end-to-end distance at t_end"),
         ("elastic_energy_final", "elastic energy at t_end"),
         ("inextensibility_error_max", "max inextensibility error"),
         ("composition", "composition (--compose-after)"),
         ("composition_residual", "shape residual over the last integrated period"),
         ("wall_time_s", "wall time (s)"), ("steps", "steps"),
         ("rejected_steps", "rejected steps"), ("newton_iterations", "Newton iterations"),
         ("lu_factorizations", "LU factorisations"))


#: rows shown only when the run has them
_OPTIONAL = ("beta", "composition", "composition_residual")


def run_simulate(args) -> int:
    for path, ext in ((args.save, ".npz"), (args.animate, ".gif")):
        if path is not None:
            if not path.endswith(ext):
                raise InputError(f"{path!r} must end in {ext}")
            check_writable(path)
    keep = bool(args.save or args.animate)
    method = method_with_beta(args.method, args.beta)
    res = simulate(problem_from_args(args), method, args.n, t_end=args.t_end,
                   window=args.window, rtol=args.rtol, dt=args.dt,
                   samples_per_period=args.samples_per_period, trajectory=keep,
                   progress=not args.json, allow_large=args.allow_large,
                   compose_after=args.compose_after, compose_tol=args.compose_tol)
    out = res.to_dict()
    if args.beta is not None:
        out["beta"] = method.default_beta
    if args.save:
        atomic_write_npz(args.save, result_json=dumps(out), **res.arrays)
        out["saved"] = os.path.abspath(args.save)
    if args.animate:
        from ..animation import animate_swimmer

        anim = animate_swimmer(res.arrays["t"], res.arrays["X"], args.animate,
                               title=f"{out['problem']}: {out['method']}, N = {out['n']}")
        out["animation"] = anim["path"]

    def human(r):
        rows = [(label, status_line(r) if key == "status" else r.get(key)) for key, label in _ROWS
                if key not in _OPTIONAL or key in r]
        rows += [(k, r[k]) for k in ("saved", "animation") if k in r]
        print(table(rows, ["quantity", "value"]))
    emit(out, args.json, human)
    return strict_exit(args, res)


def run_methods(args) -> int:
    rows = methods()
    if args.json:
        emit({"methods": rows}, True)
    else:
        print(table([(r["name"], r["space_order"], r["time_order"], ",".join(r["step_modes"]),
                      r["min_n"], r["description"] + (
                          f" [plugin: {r['plugin']['distribution']} {r['plugin']['version']}]"
                          if r["plugin"] else "")) for r in rows],
                    ["method", "space", "time", "modes", "min_n", "description"]))
    return 0
