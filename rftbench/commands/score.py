"""``rftbench score RESULTS``: anyone's results against the reference solutions."""
from __future__ import annotations

from pathlib import Path

from ._common import emit, table

HELP = ("score a results file (CSV problem,quantity,value[,n,dt,rtol,wall_time_s,solver] or "
        "JSON) against the reference solutions: errors, significant digits, observed order, "
        "verdict")


def register(sub):
    p = sub.add_parser("score", help=HELP, description=HELP)
    p.add_argument("results", metavar="RESULTS", help="a .csv or .json results file (format: "
                   "README, 'Check your own solver')")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", metavar="DIR", default=None, help="write scorecard.md, score.json "
                   "and (with timings) work_precision.png into DIR")
    p.set_defaults(func=run_score)


def run_score(args):
    from .._util import InputError, atomic_write_json, atomic_write_text, check_writable
    from ..benchmark.score import read_results, score, scorecard_markdown

    out = Path(args.out) if args.out else None
    if out is not None:        # before anything is read or computed
        if out.exists() and not out.is_dir():
            raise InputError(f"--out {out}: not a folder")
        check_writable(out / "scorecard.md" if out.exists() else out)
    report = score(read_results(args.results))
    if out is not None:
        from ..report.score_render import work_precision_figure

        out.mkdir(parents=True, exist_ok=True)
        atomic_write_json(out / "score.json", report)
        atomic_write_text(out / "scorecard.md", scorecard_markdown(report))
        report["figure"] = (str(out / "work_precision.png")
                            if work_precision_figure(report, out / "work_precision.png") else None)

    def human(r):
        rows = [(g["solver"], g["problem"], g["quantity"], f"{g['finest']:.10g}",
                 f"{g['abs_error']:.2e}", f"{g['digits']:.2f}",
                 f"{g['error_in_uncertainties']:.3g}",
                 "-" if g["observed_order"] is None else f"{g['observed_order']:.2f}",
                 g["verdict"]) for g in r["groups"]]
        print(table(rows, ["solver", "problem", "quantity", "finest", "|error|", "digits",
                           "err/u", "order", "verdict"]))
        c = r["counts"]
        print(f"{len(r['groups'])} quantities: {c['agrees']} agree, {c['converging']} "
              f"converging, {c['disagrees']} disagree")
        if out is not None:
            print(f"scorecard: {out / 'scorecard.md'}")
    emit(report, args.json, human)
    return 0
