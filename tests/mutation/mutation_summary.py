"""Tabulate a mutmut 3 run (``mutants/**/*.meta``) per module, with accepted equivalents.

Usage (from the repository root, after ``mutmut run ...``)::

    python tests/mutation/mutation_summary.py [--equivalents reference/mutation/equivalents.json]
                                     [--json out.json] [--survivors]

Per module: total mutants, killed, survived, timeout, no tests (no test of the selection calls
the function), not checked (not run yet), equivalent (survivors listed in the equivalents
file, each with its reason) and the score (killed + timeout) / (killed + timeout + survived +
no tests): a timeout counts as a kill (the mutant changed the behaviour enough to hang), a
mutant no test reaches counts as a survivor, accepted equivalents and unchecked mutants are
left out.  ``--survivors`` prints the names of the
surviving (or untested) mutants that are not accepted equivalents.
"""
from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

#: mutmut 3's exit-code classification (mutmut/stats.py, ``status_by_exit_code``)
_STATUS = {1: "killed", 3: "killed", 0: "survived", 5: "no tests", 33: "no tests",
           34: "skipped", 36: "timeout", -24: "timeout", 24: "timeout", 152: "timeout",
           255: "timeout", None: "not checked"}


def collect(root: Path = Path("mutants"), equivalents: dict | None = None) -> dict:
    """Counts per module (dotted name) from the ``.meta`` files under ``root``."""
    equivalents = equivalents or {}
    out: dict = defaultdict(lambda: defaultdict(int))
    survivors: dict = defaultdict(list)
    for meta in sorted(root.rglob("*.py.meta")):
        codes = json.loads(meta.read_text())["exit_code_by_key"]
        if not codes:
            continue
        module = meta.relative_to(root).as_posix()[:-len(".py.meta")].replace("/", ".")
        for name, code in codes.items():
            status = _STATUS.get(code, "suspicious")
            if status == "survived" and name in equivalents:
                status = "equivalent"
            out[module]["total"] += 1
            out[module][status] += 1
            if status in ("survived", "no tests"):
                survivors[module].append(name)
    table = {}
    for module, c in out.items():
        caught = c["killed"] + c["timeout"]
        denom = caught + c["survived"] + c["no tests"]
        table[module] = {k: c[k] for k in ("total", "killed", "survived", "timeout",
                                           "equivalent", "no tests", "not checked",
                                           "suspicious", "skipped")}
        table[module]["score"] = round(caught / denom, 4) if denom else None
    return {"modules": table, "survivors": {m: sorted(v) for m, v in survivors.items()}}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", default="mutants")
    ap.add_argument("--equivalents", default="reference/mutation/equivalents.json")
    ap.add_argument("--json")
    ap.add_argument("--survivors", action="store_true")
    a = ap.parse_args(argv)
    eq_path = Path(a.equivalents)
    eq = json.loads(eq_path.read_text())["equivalents"] if eq_path.exists() else {}
    res = collect(Path(a.root), eq)
    cols = ("total", "killed", "survived", "timeout", "equivalent", "no tests", "not checked")
    print(f"{'module':42s} " + " ".join(f"{c:>11s}" for c in cols) + "   score")
    for m, c in sorted(res["modules"].items()):
        score = "-" if c["score"] is None else f"{100 * c['score']:.1f}%"
        print(f"{m:42s} " + " ".join(f"{c[k]:>11d}" for k in cols) + f"   {score}")
    if a.survivors:
        for m, names in sorted(res["survivors"].items()):
            for n in names:
                print(n)
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
