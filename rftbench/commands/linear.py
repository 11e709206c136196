"""``rftbench linear PROBLEM`` and ``rftbench cases``."""
from __future__ import annotations

from ..api import linear_theory
from ..cases import CASES
from ..eigen import K_MAX_SUPPORTED
from ._common import add_problem_args, emit, positive_int, problem_from_args, status_line, table


def register(sub) -> None:
    p = sub.add_parser("linear", help="linear-theory mean speed <U> and work W of a problem")
    add_problem_args(p)
    p.add_argument("--k-max", type=positive_int(1, "k_max"), default=12,
                   help=f"eigenmodes in the printed modal sums (<= {K_MAX_SUPPORTED}, default 12)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run_linear)

    c = sub.add_parser("cases", help="list the case registry")
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.set_defaults(func=run_cases)


def run_linear(args) -> int:
    res = linear_theory(problem_from_args(args), args.k_max).to_dict()

    def human(r):
        rows = [("status", status_line(r)),
                ("mean speed <U> (modal, k_max)", r["mean_speed"]),
                ("mean speed <U> (converged, Chebyshev BVP)", r["mean_speed_converged"]),
                ("|<U>_kmax - <U>_conv|", r["truncation_error"]),
                ("work W (modal, k_max)", r["work"]),
                ("work W (converged)", r["work_converged"]),
                ("L2 truncation of the forcing", r["projection_truncation_error"]),
                ("displacement per period", r["displacement_per_period"])]
        print(f"problem {r['problem']}  k_max={r['k_max']}  gamma={r['gamma']:g}  "
              f"omega={r['omega']:.6g}")
        print(table(rows, ["quantity", "value"]))
    emit(res, args.json, human)
    return 0


def run_cases(args) -> int:
    rows = [{"name": c.name, "group": c.group, "description": c.description,
             "paper_ref": c.paper_ref, "t_end": c.t_end,
             "window": list(c.window) if c.window else None,
             "initial_shape": c.shape.label} for c in CASES.values()]
    if args.json:
        emit({"cases": rows}, True)
    else:
        print(table([(r["name"], r["group"], r["t_end"], r["description"]) for r in rows],
                    ["case", "group", "t_end", "description"]))
    return 0
