"""``rftbench optimize-linear``: the paper's linear optimal-forcing problems by IPOPT multistart.

Eqs. ``optimization`` (``--no-norm-constraint``) and ``optimization2`` (default: both
constraints; with ``--m-max 1 --k-max 12 --work 1`` this is the printed problem, which is
infeasible), and the norm-only variant (``--no-work-constraint``).  See
:mod:`rftbench.linear.optimize`.
"""
from __future__ import annotations

import math

from ..eigen import K_MAX_SUPPORTED
from ..linear.optimize import solve_linear_optimum
from .._util import InputError, Status
from ._common import emit, finite_float_arg, positive_float, positive_int, status_line, table


def register(sub) -> None:
    p = sub.add_parser("optimize-linear",
                       help="minimise the linear mean speed U (eqs. optimization/optimization2)")
    p.add_argument("--m-max", type=positive_int(1, "m_max"), default=1,
                   help="temporal modes m = 1..M (default 1)")
    p.add_argument("--k-max", type=positive_int(1, "k_max"), default=12,
                   help=f"spatial eigenmodes k = 1..K, K <= {K_MAX_SUPPORTED} (default 12)")
    p.add_argument("--no-work-constraint", dest="work_constraint", action="store_false",
                   help="drop W = work")
    p.add_argument("--no-norm-constraint", dest="norm_constraint", action="store_false",
                   help="drop sum a^2 = sum b^2 = 1")
    p.add_argument("--work", type=positive_float("work"), default=1.0,
                   help="target work W (default 1, as printed)")
    p.add_argument("--starts", type=positive_int(1, "starts"), default=20,
                   help="number of seeded random starts (default 20)")
    p.add_argument("--seed", type=positive_int(0, "seed"), default=0,
                   help="seed of numpy.random.default_rng (default 0)")
    p.add_argument("--gamma", type=finite_float_arg("gamma"), default=1.0,
                   help="drag anisotropy gamma > -1 (default 1)")
    p.add_argument("--omega", type=positive_float("omega"), default=2 * math.pi,
                   help="angular frequency (default 2 pi)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run_optimize_linear)


def optimize_linear_result(m_max: int, k_max: int, *, work_constraint: bool = True,
                           norm_constraint: bool = True, work: float = 1.0, starts: int = 20,
                           seed: int = 0, gamma: float = 1.0,
                           omega: float = 2 * math.pi) -> dict:
    """Run :func:`~rftbench.linear.optimize.solve_linear_optimum`; return plain data."""
    if k_max > K_MAX_SUPPORTED:
        raise InputError(f"k_max must be <= {K_MAX_SUPPORTED}, got {k_max}")
    if not (work_constraint or norm_constraint):
        raise InputError("--no-work-constraint and --no-norm-constraint together leave min U "
                         "unbounded")
    res = solve_linear_optimum(m_max, k_max, work_constraint=work_constraint,
                               norm_constraint=norm_constraint, work=work, starts=starts,
                               seed=seed, gamma=gamma, omega=omega)
    out = res.as_dict()
    word = {"Solve_Succeeded": Status.SUCCESS, "Solved_To_Acceptable_Level": Status.ACCEPTABLE}
    st = word.get(out["status"], Status.FAILED) if out["feasible"] else Status.FAILED
    out.update(status=st.value, solver_status=out["status"], gamma=gamma, omega=omega)
    return out


def _human(r: dict) -> None:
    cons = []
    if r["work_constraint"]:
        cons.append(f"W = {r['work_target']:g}")
    if r["norm_constraint"]:
        cons.append("sum a^2 = sum b^2 = 1")
    print(f"min U_(m_max={r['m_max']}, k_max={r['k_max']}) subject to {', '.join(cons)}  "
          f"(seed {r['seed']}, {len(r['starts'])} starts)")
    rows = [("status (best start)", status_line(r)), ("feasible", r["feasible"]),
            ("mean speed U", r["mean_speed"]), ("closed-form U", r["closed_form_mean_speed"]),
            ("dual bound (both constraints)", r["dual_bound"]),
            ("work W", r["work"]), ("constraint violation", r["constraint_violation"]),
            ("W range on the norm sphere",
             f"[{r['min_work_under_norms']:.6g}, {r['max_work_under_norms']:.6g}]"),
            ("energy fraction by m", ", ".join(f"{e:.3g}" for e in r["energy_fraction_by_m"]))]
    if r["infeasibility"]:
        rows.append(("infeasible a priori", r["infeasibility"]))
    print(table(rows, ["quantity", "value"]))
    print()
    print(table([(s["start"], s["return_status"], s["iterations"], s["objective"],
                  s["constraint_violation"]) for s in r["starts"]],
                ["start", "IPOPT status", "iter", "U", "violation"]))


def run_optimize_linear(args) -> int:
    res = optimize_linear_result(args.m_max, args.k_max, work_constraint=args.work_constraint,
                                 norm_constraint=args.norm_constraint, work=args.work,
                                 starts=args.starts, seed=args.seed, gamma=args.gamma,
                                 omega=args.omega)
    emit(res, args.json, _human)
    return 0
