"""``rftbench reference build|list|show``: the certified reference solutions."""
from __future__ import annotations

import sys

from ._common import emit, fmt_value, table

HELP = ("certified reference solutions (reference/solutions/): build them through the sweep "
        "store, list them, show one")


def register(sub):
    p = sub.add_parser("reference", help=HELP, description=HELP)
    rs = p.add_subparsers(dest="reference_command", metavar="ACTION")
    rs.required = True
    b = rs.add_parser("build", help="compute the reference solutions (resumable, cached in the "
                      "store) and write reference/solutions/*.json")
    b.add_argument("--quick", action="store_true", help="only the cheap subset (the CI check's)")
    b.add_argument("--only", metavar="NAME", default=None, help="only the studies of problem NAME")
    b.add_argument("--store", default=None, help="sweep store folder (default "
                   "reference/store)")
    b.set_defaults(func=_build)
    ls = rs.add_parser("list", help="every reference entry: problem, quantity, value, "
                       "uncertainty, the routes' agreement")
    ls.add_argument("--json", action="store_true", help="one JSON object (entries with their routes)")
    ls.set_defaults(func=_list)
    sh = rs.add_parser("show", help="the entries of one problem with both routes' convergence")
    sh.add_argument("name", metavar="NAME", help="a problem name (see `rftbench reference list`)")
    sh.add_argument("--json", action="store_true", help="one JSON object")
    sh.set_defaults(func=_show)


def _build(args):
    from ..benchmark.reference import build, reference_dir

    store = args.store if args.store is not None else reference_dir() / "store"
    written = build(only=args.only, quick=args.quick, store=store,
                    progress=lambda msg: print(msg, file=sys.stderr, flush=True))
    for name, path in written.items():
        print(f"{name}: {path}")


def _summary(e: dict) -> dict:
    return {k: e[k] for k in ("problem", "quantity", "value", "uncertainty", "description",
                              "agreement", "routes", "field") if k in e}


def _list(args):
    from ..benchmark.reference import load_entries

    entries = [_summary(e) for e in load_entries()]

    def human(d):
        rows = [(e["problem"], e["quantity"], e["value"], f"{e['uncertainty']:.2g}",
                 f"{e['agreement']['difference']:.2g}") for e in d["entries"]]
        print(table(rows, ["problem", "quantity", "value", "uncertainty", "|A-B|"]))
    emit({"entries": entries}, args.json, human)


def _show(args):
    import numpy as np

    from ..benchmark.reference import FIELD_ARRAYS, PROBLEMS, load_entries, load_field, suggest
    from .._util import InputError

    entries = [e for e in load_entries() if e["problem"] == args.name]
    if not entries:
        raise InputError(f"no reference entries for problem {args.name!r}"
                         f"{suggest(args.name, PROBLEMS)}")
    spec = entries[0]["problem_spec"]

    def human(d):
        print("  ".join(f"{k}={fmt_value(spec[k])}" for k in ("name", "source", "amplitude",
                                                             "gamma", "omega", "shape")))
        print(spec["description"])
        rows = []
        for e in d["entries"]:
            rows.append((e["quantity"], e["value"], f"{e['uncertainty']:.2g}", "entry", "", ""))
            for r in e["routes"]:
                lv = "; ".join(",".join(f"{k}={v}" for k, v in lvl.items()) for lvl in r["levels"])
                order = r.get("observed_order")
                rows.append(("", r["value"], f"{r['error_estimate']:.2g}", r["name"], lv,
                             "-" if order is None else f"{order:.2f}"))
        print(table(rows, ["quantity", "value", "uncertainty", "route", "levels", "order"]))
        fields = [e for e in d["entries"] if "field" in e]
        if fields:
            print(f"\nfields ({fields[0]['field']['file']}; value = max norm over the nodes, "
                  "uncertainty = largest pointwise bound):")
            rows = []
            for e in fields:
                f = load_field(e)
                rows.append((e["quantity"], f"{f['s'].size} nodes {f['s'][0]:g}..{f['s'][-1]:g}",
                             f"{np.max(f['uncertainty']):.2g}",
                             f"{np.max(np.abs(f['A'] - f['B'])):.2g}",
                             f"arrays {e['field']['key']}__{{{','.join(FIELD_ARRAYS)}}}"))
            print(table(rows, ["field", "grid", "max u", "max |A-B|", "npz"]))
    emit({"problem": spec, "entries": [_summary(e) for e in entries],
          "provenance": entries[0]["provenance"]}, args.json, human)
