"""``rftbench sweep``: parameter sweeps with a resumable result store.

Verbs::

    rftbench sweep run SPEC [--jobs J | --dask ADDR | --dask-local W] [--store PATH]
                            [--reuse-stale] [--retry-failed] [--durable] [--json]
    rftbench sweep SPEC ...                  shorthand for `sweep run SPEC ...` (SPEC first)
    rftbench sweep export STORE [--format csv|jsonl] [--out FILE] [--command C]
                                [--all-versions]
    rftbench sweep check STORE [--json]      integrity check of a store
    rftbench sweep list [--json]             the built-in studies (rftbench/data/*.toml)

SPEC is a TOML file or the name of a built-in study.  The shorthand works because the verb
parser treats a first word that is not a verb as the SPEC of ``run``; a spec file literally
named ``run``/``export``/``check``/``list`` needs the explicit ``run`` verb.
"""
from __future__ import annotations

import argparse
import io
import sys

from .._util import atomic_write_text, check_writable, dumps
from ._common import emit, positive_int, table

#: Points listed by the human-readable summary of `sweep run`.
_MAX_ROWS = 40


class _AnyChoice(dict):
    """Choices mapping that accepts any word (unknown words are routed to ``run``)."""

    def __contains__(self, item):
        return True


class _DefaultVerbAction(argparse._SubParsersAction):
    """Sub-parsers whose unknown first word means ``run WORD``."""

    default_verb = "run"

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.choices = _AnyChoice(self._name_parser_map)

    def add_parser(self, name, **kwargs):
        parser = super().add_parser(name, **kwargs)
        dict.__setitem__(self.choices, name, parser)
        return parser

    def __call__(self, parser, namespace, values, option_string=None):
        if values and values[0] not in self._name_parser_map:
            values = [self.default_verb, *values]
        super().__call__(parser, namespace, values, option_string)


def register(sub) -> None:
    p = sub.add_parser("sweep", help="parameter sweeps with a resumable result store",
                       description="Parameter sweeps: `sweep run SPEC` (or `sweep SPEC`), "
                                   "`sweep export STORE`, `sweep check STORE`, `sweep list`.")
    verbs = p.add_subparsers(dest="sweep_verb", metavar="{run,export,check,list} | SPEC",
                             action=_DefaultVerbAction)
    verbs.required = True

    r = verbs.add_parser("run", help="run a sweep (default verb)")
    r.add_argument("spec", help="TOML spec file or built-in study name (see `sweep list`)")
    ex = r.add_mutually_exclusive_group()
    ex.add_argument("--jobs", "-j", type=positive_int(1, "--jobs"), default=None,
                    help="local worker processes (default: CPU count; 1 = serial)")
    ex.add_argument("--dask", metavar="ADDRESS", default=None,
                    help="run on an existing Dask scheduler")
    ex.add_argument("--dask-local", metavar="W", type=positive_int(1, "--dask-local"),
                    default=None, help="start a Dask LocalCluster of W workers")
    r.add_argument("--store", default=None,
                   help="result store folder (default ./rftbench-store)")
    r.add_argument("--reuse-stale", action="store_true",
                   help="accept records computed by another code version")
    r.add_argument("--retry-failed", action="store_true",
                   help="recompute points whose stored status is failed")
    r.add_argument("--durable", action="store_true",
                   help="fsync array files before each commit (power-loss safety)")
    r.add_argument("--json", action="store_true", help="print one JSON summary")
    r.set_defaults(func=run_sweep_cmd)

    e = verbs.add_parser("export", help="one tidy row per point, as CSV or JSON lines")
    e.add_argument("store", help="result store folder")
    e.add_argument("--format", choices=("csv", "jsonl"), default="csv",
                   help="csv (one tidy row per point) or jsonl (default csv)")
    e.add_argument("--out", default=None, help="output file (default: stdout)")
    e.add_argument("--command", default=None, help="only records of this command")
    e.add_argument("--all-versions", action="store_true",
                   help="every stored code version, not only the best record per point")
    e.set_defaults(func=run_export)

    c = verbs.add_parser("check", help="verify a store (SQLite integrity, keys, array hashes)")
    c.add_argument("store", help="result store folder")
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.set_defaults(func=run_check)

    ls = verbs.add_parser("list", help="the built-in studies")
    ls.add_argument("--json", action="store_true", help="print one JSON object")
    ls.set_defaults(func=run_list)


def run_sweep_cmd(args) -> int:
    from ..sweep import DEFAULT_STORE, run_sweep

    res = run_sweep(args.spec, store=args.store or DEFAULT_STORE, jobs=args.jobs,
                    dask=args.dask, dask_local=args.dask_local, reuse_stale=args.reuse_stale,
                    retry_failed=args.retry_failed, durable=args.durable)
    summary = res.summary()

    def human(s):
        print(f"sweep {s['name'] or '-'}: command {s['command']}, {s['points']} points "
              f"({s['computed']} computed, {s['cached']} from the store), "
              f"executor {s['executor']}, {s['wall_time']:.2f} s, store {s['store']}")
        names = res.spec.axis_names
        rows = [[r["params"][a] for a in names] + [r["status"], "yes" if r["cached"] else "",
                                                   (r["message"] or "")[:60]]
                for r in s["records"][:_MAX_ROWS]]
        print(table(rows, names + ["status", "cached", "message"]))
        if len(s["records"]) > _MAX_ROWS:
            print(f"... {len(s['records']) - _MAX_ROWS} more points (see --json or "
                  "`rftbench sweep export`)")
    emit(summary, args.json, human)
    _quiet_exit()
    return 0


def _quiet_exit():
    """At exit, point fd 1 at stderr: solver objects cached in this process (CasADi/MUMPS)
    print at the C level when destroyed, after our output, which must stay clean JSON."""
    import atexit

    from ..sweep.executors import redirect_stdout_to_stderr

    atexit.unregister(redirect_stdout_to_stderr)
    atexit.register(redirect_stdout_to_stderr)


def _open_readonly(path):
    from ..sweep import ResultStore

    return ResultStore(path, readonly=True)


def run_export(args) -> int:
    if args.out is not None:
        check_writable(args.out)
    with _open_readonly(args.store) as st:
        if args.out is None:
            st.export(args.format, sys.stdout, command=args.command,
                      all_versions=args.all_versions)
            return 0
        buf = io.StringIO(newline="")
        n = st.export(args.format, buf, command=args.command, all_versions=args.all_versions)
    atomic_write_text(args.out, buf.getvalue())
    print(f"wrote {n} rows to {args.out}", file=sys.stderr)
    return 0


def run_check(args) -> int:
    with _open_readonly(args.store) as st:
        problems = st.verify()
        n = len(st)
    res = {"store": args.store, "records": n, "problems": problems, "ok": not problems}
    if args.json:
        emit(res, True)
    else:
        print(f"{args.store}: {n} records, "
              + ("no problems" if not problems else f"{len(problems)} problems"))
        for p in problems:
            print(f"  {p}")
    return 0 if not problems else 1


def run_list(args) -> int:
    from ..sweep import builtin_specs, load_spec

    rows = []
    for name in builtin_specs():
        sp = load_spec(f"builtin:{name}")
        rows.append({"name": name, "command": sp.command, "points": sp.size,
                     "axes": sp.axis_names, "description": sp.description})
    if args.json:
        print(dumps({"specs": rows}))
    else:
        print(table([(r["name"], r["command"], r["points"], ", ".join(r["axes"]),
                      r["description"][:60]) for r in rows],
                    ["spec", "command", "points", "axes", "description"]))
    return 0
