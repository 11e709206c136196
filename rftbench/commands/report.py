"""``rftbench report [--quick] [--out DIR]``: the verification report of the paper, or with
``--problem FILE.toml`` the verification report of one user problem."""
from __future__ import annotations

import os
import sys
from pathlib import Path

from .._util import InputError
from ._common import emit, finite_float_arg, positive_float, positive_int, table


def register(sub) -> None:
    p = sub.add_parser("report", help="generate the verification report (index.md, figures, data)")
    p.add_argument("--quick", action="store_true",
                   help="coarse but complete version (the README's main job)")
    p.add_argument("--out", default=None,
                   help="output folder (default: reports/ for the full report, reports/quick/ "
                        "with --quick: the committed full report is never overwritten by a quick "
                        "one; reports/problem-NAME/ with --problem)")
    p.add_argument("--store", default=None, metavar="DIR",
                   help="result store shared by every report (default: $RFTBENCH_STORE, else "
                        "$XDG_CACHE_HOME/rftbench/store, else ~/.cache/rftbench/store)")
    p.add_argument("--problem", metavar="FILE.toml", default=None,
                   help="report on this problem alone: linear theory, every formulation's "
                        "convergence in N, the periodic orbit and its cross-check, amplitude sweep")
    p.add_argument("--amplitude", type=finite_float_arg("amplitude"), default=None,
                   help="with --problem: scale its forcing (default: the file's)")
    p.add_argument("--gamma", type=finite_float_arg("gamma"), default=None,
                   help="with --problem: override its gamma (default: the file's)")
    p.add_argument("--omega", type=positive_float("omega"), default=None,
                   help="with --problem: override its omega (default: the file's)")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.add_argument("--jobs", type=positive_int(1, "--jobs"), default=None,
                   help="worker processes for the sections and their heavy simulation sets "
                        "(default: CPU count; 1 = serial; the numbers agree to round-off: "
                        "workers use single-threaded BLAS)")
    p.set_defaults(func=run)


def run(args) -> int:
    overrides = {k: getattr(args, k) for k in ("amplitude", "gamma", "omega")
                 if getattr(args, k) is not None}
    if overrides and args.problem is None:
        raise InputError("--amplitude/--gamma/--omega apply to --problem reports only")
    progress = not args.json and sys.stderr.isatty()
    if args.problem is not None:
        from ..api import Problem
        from ..report.user import build_problem_report

        prob = Problem.load(args.problem, **overrides)          # bad files fail before writing
        out = Path(args.out) if args.out else Path("reports") / f"problem-{_slug(prob.name)}"
        _check_out(out)
        res = build_problem_report(args.problem, out, quick=args.quick, progress=progress,
                                   overrides=overrides or None)
    else:
        from ..report import build_report

        out = Path(args.out or ("reports/quick" if args.quick else "reports"))
        _check_out(out)
        store = Path(args.store) if args.store else default_store()
        _check_out(store, "--store")
        jobs = args.jobs if args.jobs is not None else (os.cpu_count() or 1)
        log = None if (args.json or sys.stderr.isatty()) else (
            lambda line: print(f"[report] {line}", file=sys.stderr, flush=True))
        res = build_report(out, quick=args.quick, progress=progress, jobs=jobs, store=store,
                           log=log)

    def human(r):
        print(f"report written to {r['out']}/index.md in {r['wall_time_s']} s "
              f"({'quick' if r['quick'] else 'full'})")
        if "verdicts" in r:
            print(table([(k, v) for k, v in r["verdicts"].items()], ["verdict", "claims"]))
        exp = r.get("expected_failed_checks")
        extra = f", {exp} of them expected" if exp is not None else ""
        print(f"verification checks: {r['checks']} ({r['failed_checks']} failed{extra})")
        for subject, why in r.get("expected_failures", {}).items():
            print(f"  expected: {subject}: {why}")
        for line in r.get("unexpected_failed", []):
            print(f"  not expected: {line}")
        for line in r.get("failed", []):
            print(f"  failed: {line}")
        print(f"next: open {r['out']}/index.md (the verification matrix and 'Paper vs "
              f"reproduction' at its end); the data behind every number is in {r['out']}/data/"
              + (f"; results are cached in {r['store']}" if r.get("store") else ""))
    emit(res, args.json, human)
    return 0


def _slug(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "-" for c in name).strip("-") or "problem"


def _check_out(out: Path, flag: str = "--out") -> None:
    if out.exists() and not out.is_dir():
        raise InputError(f"{flag} {str(out)!r} exists and is not a folder")
    parent = out.parent if str(out.parent) else Path(".")
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not out.exists() and not os.access(parent, os.W_OK):
        raise InputError(f"{flag} {str(out)!r}: cannot create the folder")


def default_store() -> Path:
    """The shared result store of the reports: ``$RFTBENCH_STORE``, else
    ``$XDG_CACHE_HOME/rftbench/store``, else ``~/.cache/rftbench/store``."""
    if os.environ.get("RFTBENCH_STORE"):
        return Path(os.environ["RFTBENCH_STORE"])
    cache = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(cache) / "rftbench" / "store"
