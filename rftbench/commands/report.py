"""``rftbench report [--quick] [--out DIR]``: the verification report."""
from __future__ import annotations

import os
import sys

from ._common import emit, table


def register(sub) -> None:
    p = sub.add_parser("report", help="generate the verification report (index.md, figures, data)")
    p.add_argument("--quick", action="store_true",
                   help="coarse but complete version (the README's main job, <= 3 min)")
    p.add_argument("--out", default="reports", help="output folder (default: reports/)")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.add_argument("--jobs", type=int, default=None,
                   help="worker processes for the heavy simulation sets (default: CPU count; "
                        "1 = serial; results are identical)")
    p.set_defaults(func=run)


def run(args) -> int:
    from pathlib import Path

    from ..report import build_report

    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {args.out!r} exists and is not a folder")
    if args.jobs is not None and args.jobs < 1:
        raise ValueError(f"--jobs must be >= 1, got {args.jobs}")
    jobs = args.jobs if args.jobs is not None else (os.cpu_count() or 1)
    res = build_report(out, quick=args.quick, progress=not args.json and sys.stderr.isatty(),
                       jobs=jobs)

    def human(r):
        print(f"report written to {r['out']}/index.md in {r['wall_time_s']} s "
              f"({'quick' if r['quick'] else 'full'})")
        print(table([(k, v) for k, v in r["verdicts"].items()], ["verdict", "claims"]))
        print(f"verification checks: {r['checks']} ({r['failed_checks']} failed)")
    emit(res, args.json, human)
    return 0
