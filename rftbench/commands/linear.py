"""``rftbench linear CASE`` and ``rftbench cases``."""
from __future__ import annotations

from ..cases import CASES, get_case
from ..linear.theory import linear_summary
from ._common import emit, positive_int, table


def register(sub) -> None:
    p = sub.add_parser("linear", help="linear-theory mean speed <U> and work W of a case")
    p.add_argument("case", help="case name (see `rftbench cases`)")
    p.add_argument("--k-max", type=positive_int(1, "k_max"), default=12,
                   help="number of eigenmodes in the printed modal sums (default 12)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run_linear)

    c = sub.add_parser("cases", help="list the case registry")
    c.add_argument("--json", action="store_true")
    c.set_defaults(func=run_cases)


def linear_result(case_name: str, k_max: int = 12) -> dict:
    case = get_case(case_name)
    if k_max > 2000:
        raise ValueError(f"k_max must be <= 2000, got {k_max}")
    out = {"case": case.name}
    out.update(linear_summary(case.forcing, case.params, k_max))
    out["gamma"], out["omega"] = case.params.gamma, case.params.omega
    return out


def run_linear(args) -> int:
    res = linear_result(args.case, args.k_max)

    def human(r):
        rows = [("mean speed <U> (modal, k_max)", r["mean_speed"]),
                ("mean speed <U> (converged, Chebyshev BVP)", r["mean_speed_converged"]),
                ("|<U>_kmax - <U>_conv|", r["truncation_error"]),
                ("work W (modal, k_max)", r["work"]),
                ("work W (converged)", r["work_converged"]),
                ("L2 truncation of the forcing", r["projection_truncation_error"]),
                ("displacement per period", r["displacement_per_period"])]
        print(f"case {r['case']}  k_max={r['k_max']}  gamma={r['gamma']:g}  omega={r['omega']:.6g}")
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
