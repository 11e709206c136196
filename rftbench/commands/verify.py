"""``rftbench verify --method NAME``: the verification battery
(:func:`rftbench.testing.check_formulation`) on a registered formulation, plugins included."""
from __future__ import annotations

from pathlib import Path

from .._util import InputError, atomic_write_text, check_writable, dumps
from ..formulations import FORMULATIONS, get_formulation
from ..testing import check_formulation
from ._common import add_beta_arg, emit, method_with_beta, table

__all__ = ["register", "run_verify"]


def register(sub) -> None:
    p = sub.add_parser("verify", help="run the verification battery on a formulation "
                                      "(PASS/FAIL matrix with the numbers)")
    p.add_argument("--method", required=True,
                   help="formulation name (see `rftbench methods`; plugins included)")
    add_beta_arg(p)
    p.add_argument("--quick", action="store_true",
                   help="quick ladders (seconds to tens of seconds per method)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="also write DIR/verify_METHOD.json and DIR/verify_METHOD.md")
    p.set_defaults(func=run_verify)


def run_verify(args) -> int:
    if args.method not in FORMULATIONS:
        get_formulation(args.method)                  # the one-line unknown-method error
    method = method_with_beta(args.method, args.beta)
    out = None
    if args.out is not None:
        out = Path(args.out)
        if out.exists() and not out.is_dir():
            raise InputError(f"--out {args.out!r} is not a directory")
        out.mkdir(parents=True, exist_ok=True)
        for ext in ("json", "md"):
            check_writable(out / f"verify_{args.method}.{ext}")
    m = check_formulation(method, quick=args.quick)
    res = m.to_dict()
    if args.beta is not None:
        res["beta"] = method.default_beta
    if out is not None:
        atomic_write_text(out / f"verify_{m.method}.json", dumps(res) + "\n")
        atomic_write_text(out / f"verify_{m.method}.md", m.to_markdown())

    def human(r):
        beta = f", beta = {r['beta']:g}" if "beta" in r else ""
        print(f"verify {r['method']}{beta} ({'quick' if r['quick'] else 'full'}): "
              f"{r['n_checks'] - r['n_failed']}/{r['n_checks']} passed in "
              f"{r['wall_time_s']:.1f} s" + (f"; FAILED: {', '.join(r['failed'])}"
                                              if r["failed"] else ""))
        print(table([(row["check"], row["value"], "PASS" if row["passed"] else "FAIL",
                      row["detail"]) for row in r["rows"]],
                    ["check", "value", "verdict", "detail"]))
    emit(res, args.json, human)
    return 0
