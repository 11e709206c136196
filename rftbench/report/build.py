"""Report assembly: runs the sections of :data:`rftbench.report.contents.SECTIONS` in order
(compute, then render), then writes the claims ledger, the verification matrix and the
provenance.

A section whose capability has not landed renders an explicit "not available" paragraph,
never a placeholder number.
"""
from __future__ import annotations

import platform
import subprocess
import sys
import time
from pathlib import Path

from ..diagnostics import richardson  # noqa: F401  (re-exported: tests import it from here)
from .context import ClaimResult, ReportContext, cell
from .contents import SECTIONS
from .._util import InputError, atomic_write_text
from .io import write_json
from .paper import paper_claims

__all__ = ["ReportContext", "build_report", "SECTIONS"]


def _git(*args) -> str:
    try:
        return subprocess.run(["git", *args], capture_output=True, text=True, timeout=10,
                              cwd=Path(__file__).resolve().parent).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return ""


def provenance() -> dict:
    import casadi
    import matplotlib
    import numpy
    import scipy

    from .. import __version__

    try:
        ipopt = casadi.nlpsol_plugin_version("ipopt") if hasattr(casadi, "nlpsol_plugin_version") else None
    except Exception:  # pragma: no cover - plugin query is informational
        ipopt = None
    commit = _git("rev-parse", "HEAD")
    dirty = bool(_git("status", "--porcelain", "--untracked-files=no"))
    return {"rftbench": __version__, "git_commit": commit or None, "git_dirty": dirty,
            "python": sys.version.split()[0], "numpy": numpy.__version__, "scipy": scipy.__version__,
            "casadi": casadi.__version__, "ipopt": ipopt or "bundled with casadi wheel",
            "matplotlib": matplotlib.__version__, "machine": platform.machine(),
            "processor": platform.processor() or platform.machine(), "system": platform.system(),
            "cpus": __import__("os").cpu_count(), "seeds": "all random starts seeded (seed=0)"}


def _claims_table(ctx: ReportContext) -> str:
    rows = ["| claim | label | paper | ours | method / resolution | verdict |",
            "|---|---|---|---|---|---|"]
    counts = {"reproduced": 0, "differs": 0, "not yet checked": 0}
    for c in paper_claims():
        r = ctx.claims.get(c["id"])
        paper = c["value"] if c["value"] is not None else "(qualitative)"
        if r is None:
            r = ClaimResult("—", "—", "not yet checked", "capability not landed")
        counts[r.verdict] += 1
        ours = f"{r.ours:.6g}" if isinstance(r.ours, float) else str(r.ours)
        verdict = r.verdict if not r.evidence else f"{r.verdict}: {r.evidence}"
        rows.append(f"| {cell(c['claim'])} | `{c['label']}` | {cell(paper)} | {cell(ours)} | "
                    f"{cell(r.method)} | {cell(verdict)} |")
    summary = ", ".join(f"{v} {k}" for k, v in counts.items())
    return summary, "\n".join(rows), counts


def _matrix_table(ctx: ReportContext) -> str:
    if not ctx.matrix:
        return "_No verification checks have run._"
    rows = ["| subject | check | value | pass | detail |", "|---|---|---|---|---|"]
    for m in ctx.matrix:
        v = m["value"]
        v = f"{v:.4g}" if isinstance(v, float) else cell(v)
        rows.append(f"| {cell(m['subject'])} | {cell(m['check'])} | {v} | "
                    f"{'pass' if m['passed'] else '**FAIL**'} | {cell(m['detail'])} |")
    return "\n".join(rows)


#: Subjects whose failed checks are expected, and why: the paper's printed schemes, kept
#: literally to document their defects (README, "Conventions and deviations").
EXPECTED_FAILURES = {
    "method_a_printed": "the printed Method (a) (literal discretisation of the paper): "
                        "declared first order in space (its order on the Appendix tests); on "
                        "the swimming cases 6, 8, 9 it converges faster (observed orders "
                        "1.9-3.7), so the checks against the declared order fail (case 6 space "
                        "order, total error vs N, and the Table rows where an observed order of "
                        "~2 contradicts p = 1: no limit); not reverse-symmetric (a first-order "
                        "defect, which the reversal check accepts as a discretisation error); "
                        "over 50 time units (full report) it makes the non-swimmers and bad "
                        "swimmers drift; its failed checks document these defects",
}


#: Section wall times (s), quick: measured on main at bdfdb4f (from scratch, idle 2-core
#: machine); full: measured at 97cb3a6, the committed report (from scratch, idle 2-core
#: machine, two sections at a time; 63fb85d's before, where the nonlinear optimum took 119 s,
#: not 174 s with the paper-size points and the N = K = 32 sweeps).  Only the order in which
#: :func:`_run_parallel` hands sections to its workers (longest first, so the workers finish
#: together) depends on them: no number of the report does.
COST_HINT = {
    True: {"verify_orders": 72.5, "performance": 37.3, "periodic": 21.9,
           "verify_energy": 21.7, "nonlinear_optimum": 21.1, "inextensibility": 16.0,
           "appendix": 12.8, "table": 9.8, "swimmers": 6.9, "amplitude": 4.9,
           "linear_optimisation": 1.6, "eigenpairs": 1.2, "intterm": 0.8, "linear": 0.4},
    False: {"inextensibility": 292.1, "nonlinear_optimum": 174.3, "verify_orders": 130.3,
            "swimmers": 112.2, "table": 103.5, "performance": 70.4, "periodic": 31.6,
            "battery": 25.7, "verify_energy": 12.4, "amplitude": 10.3, "appendix": 6.7,
            "linear_optimisation": 1.4, "intterm": 0.4, "eigenpairs": 0.2, "linear": 0.2},
}


#: Worker processes of a section's own prefetch pool in a parallel quick report: 1, none (the
#: points are computed where they are asked for).  A nested pool costs each of its spawned
#: workers ~1 s of imports and its own symbolic builds, for points of 0.1-1.5 s; the sections
#: run side by side anyway.
QUICK_NESTED_JOBS = 1


def _section(ctx: ReportContext, sec) -> str:
    """Compute and render one section on ``ctx``; its wall time into ``ctx.timings``."""
    t0 = time.perf_counter()
    ctx.section = sec.key
    md = sec.render(ctx, sec.compute(ctx))
    ctx.timings[sec.key] = round(time.perf_counter() - t0, 3)
    return md


def _select(keys) -> tuple:
    """The sections of :data:`SECTIONS` named by ``keys``, in the report's order."""
    known = {s.key for s in SECTIONS}
    bad = [k for k in keys if k not in known]
    if bad:
        raise InputError(f"unknown report section(s) {', '.join(map(repr, bad))}; known: "
                         f"{', '.join(s.key for s in SECTIONS)}")
    return tuple(s for s in SECTIONS if s.key in set(keys))


def _run_serial(ctx: ReportContext, secs, progress: bool, log) -> list:
    """The sections ``secs`` in order, in this process."""
    parts, bar = [], None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(secs), desc="report", unit="section", disable=None)
    for i, sec in enumerate(secs, 1):
        if bar is not None:
            bar.set_postfix_str(sec.key)
        parts.append(_section(ctx, sec))
        if bar is not None:
            bar.update(1)
        if log is not None:
            log(f"section {i}/{len(secs)} {sec.key}: {ctx.timings[sec.key]:.1f} s")
    if bar is not None:
        bar.close()
    return parts


_LOG_QUEUE = None


def _init_section_worker(queue) -> None:
    """Section worker set-up: the log queue; at exit, file descriptor 1 to ``/dev/null`` (the
    solvers cached in the worker print MUMPS banners when destroyed at interpreter exit,
    after the section's output is returned)."""
    import atexit

    from .._util import redirect_fd1_for_good

    global _LOG_QUEUE
    _LOG_QUEUE = queue
    atexit.register(redirect_fd1_for_good, "devnull")


def _section_job(sec, out: str, quick: bool, store, jobs: int) -> dict:
    """In a worker process: section ``sec`` (pickled by reference to its module-level
    functions) on a fresh context with the same output folder and store; returns its
    Markdown, wall time, claims and verification rows."""
    from ..sweep import ResultStore

    key = sec.key
    log = None if _LOG_QUEUE is None else _LOG_QUEUE.put
    ctx = ReportContext(out=Path(out), quick=quick, jobs=jobs, log=log)
    ctx.store = ResultStore(Path(store)) if store is not None else None
    try:
        md = _section(ctx, sec)
    finally:
        if ctx.store is not None:
            ctx.store.close()
    return {"md": md, "time": ctx.timings[key], "claims": ctx.claims, "matrix": ctx.matrix}


def _run_parallel(ctx: ReportContext, secs, jobs: int, progress: bool, log) -> list:
    """The sections ``secs`` in a pool of ``jobs`` worker processes, handed out longest first
    (:data:`COST_HINT`); their claims, verification rows and Markdown are merged in the
    order of ``secs``, so the report is the one :func:`_run_serial` writes.

    Sections share results only through the store (SQLite, safe across processes); each
    section's own prefetches still use a pool of ``jobs`` (``ctx.jobs``), so a section of
    many long runs (the full report's swimmers) is not serialised.  Not in quick mode
    (:data:`QUICK_NESTED_JOBS`): its prefetched points take 0.1-1.5 s each, and the sections
    already keep the cores busy.  Item lines of
    :meth:`ReportContext.items` reach ``log`` through a queue as they happen.

    The workers run single-threaded BLAS (``OMP_NUM_THREADS=1`` etc., as the sweep's pools):
    with OpenBLAS' own threads the periodic section alone took 49 s of CPU instead of 26 s
    (serial, loaded 2-core machine, measured), and two workers would oversubscribe the cores.
    Another summation order changes round-off: values agree with the serial build's to
    ~1e-13 relative, and values that are zero up to round-off (the parity non-swimmers'
    speeds, e.g. linear |<U>| <= 4.0e-17 vs 3.7e-17) print other noise digits."""
    import multiprocessing
    import threading

    from ..sweep.executors import (children_ignore_sigint, process_pool,
                                   single_threaded_workers, terminate_workers)

    hint = COST_HINT[bool(ctx.quick)]
    order = sorted(secs, key=lambda s: -hint.get(s.key, 0.0))
    queue = multiprocessing.get_context("spawn").Queue() if log is not None else None
    drain = None
    if queue is not None:
        def pump():
            for line in iter(queue.get, None):
                log(line)
        drain = threading.Thread(target=pump, daemon=True)
        drain.start()
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(secs), desc="report", unit="section", disable=None)
    done = {}
    store_path = str(ctx.store.path) if ctx.store is not None else None
    try:
        with single_threaded_workers():   # workers spawn lazily: set while the pool is open
            pool = process_pool(min(jobs, len(secs)), _init_section_worker, (queue,))
            try:
                with children_ignore_sigint():
                    inner = QUICK_NESTED_JOBS if ctx.quick else jobs
                    futs = {pool.submit(_section_job, s, str(ctx.out), ctx.quick,
                                        store_path, inner): s.key for s in order}
                from concurrent.futures import as_completed

                for fut in as_completed(futs):
                    key = futs[fut]
                    done[key] = fut.result()
                    if bar is not None:
                        bar.set_postfix_str(key)
                        bar.update(1)
                    if log is not None:
                        log(f"section {len(done)}/{len(secs)} {key}: "
                            f"{done[key]['time']:.1f} s")
            except BaseException:
                terminate_workers(pool)
                raise
            finally:
                pool.shutdown(wait=True, cancel_futures=True)
    finally:
        if queue is not None:
            queue.put(None)
            drain.join(timeout=5)
        if bar is not None:
            bar.close()
    parts = []
    for sec in secs:
        r = done[sec.key]
        ctx.claims.update(r["claims"])
        ctx.matrix.extend(r["matrix"])
        ctx.timings[sec.key] = r["time"]
        parts.append(r["md"])
    return parts


def build_report(out_dir="reports", quick: bool = True, progress: bool = False,
                 jobs: int | None = 1, store=None, log=None, sections=None) -> dict:
    """Build the report into ``out_dir`` (``index.md``, ``figures/``, ``data/``).

    ``jobs`` > 1 runs the sections in a pool of ``jobs`` worker processes (longest first,
    merged in reading order: :func:`_run_parallel`), and a section's heavy simulation sets
    in a pool of its own (:meth:`ReportContext.prefetch`); the numbers do not depend on it.  ``store``: the result
    store folder (default ``out_dir/store``; the CLI passes a shared user cache, so reports
    to several folders reuse results).  ``log(line)``: called once per finished section and
    per item of a long section's loop (:meth:`ReportContext.items`); the CLI prints these
    lines when stderr is not a terminal (``progress``: tqdm bars instead, the sections' and,
    with ``jobs == 1``, a nested one per long loop).  Provenance (git commit and
    whether the tree is dirty) is taken before anything is written.  ``sections``: the keys
    of the sections to build (default: all of :data:`SECTIONS`, in their order).

    Returns a summary dict (wall times, verdict counts, failed checks).
    """
    prov = provenance()          # before writing: our own output must not make the tree dirty
    out = Path(out_dir)
    ctx = ReportContext(out=out, quick=quick, jobs=jobs, bar=progress, log=log)
    try:
        from ..sweep import ResultStore

        ctx.store = ResultStore(Path(store) if store is not None else out / "store")
    except ImportError:
        ctx.store = None
    secs = SECTIONS if sections is None else _select(sections)
    t_start = time.perf_counter()
    if (jobs or 1) > 1 and len(secs) > 1:
        parts = _run_parallel(ctx, secs, int(jobs), progress, log)
    else:
        parts = _run_serial(ctx, secs, progress, log)
    summary, claims_md, counts = _claims_table(ctx)
    total = time.perf_counter() - t_start
    head = [
        "# rftbench verification report",
        "",
        f"Mode: **{'quick' if quick else 'full'}**. Generated by `rftbench report{' --quick' if quick else ''}`; "
        "every number below states its method and resolution. Paper: Mori & Ohm, "
        "*Well-posedness and applications of classical elastohydrodynamics for a swimming filament* "
        "(equation labels in `code font`).",
        "",
        f"Paper vs reproduction: {summary}.",
        "",
    ]
    body = "\n\n".join(parts)
    tail = [
        "## Paper vs reproduction",
        "",
        "Every claim of the paper (from `reference/paper_values.json`), our value, how it was "
        "obtained, and a verdict. A printed number is *reproduced* when our converged value rounds "
        "to the printed digits.",
        "",
        claims_md,
        "",
        "## Verification matrix",
        "",
        _matrix_table(ctx),
        "",
        "## Provenance",
        "",
        "| item | value |", "|---|---|",
        *[f"| {k} | {v} |" for k, v in prov.items()],
        "",
        "Section wall times (s): " + ", ".join(f"{k} {v}" for k, v in ctx.timings.items()),
        "",
    ]
    # timings are not written into index.md body numbers that change run to run except here;
    # the data files below carry them separately.
    text = "\n".join(head) + body + "\n\n" + "\n".join(tail)
    failed = [m for m in ctx.matrix if not m["passed"]]
    expected = [m for m in failed if m.get("subject") in EXPECTED_FAILURES]
    result = {"out": str(out), "quick": quick, "wall_time_s": round(total, 2),
              "verdicts": counts, "checks": len(ctx.matrix), "failed_checks": len(failed),
              "expected_failed_checks": len(expected),
              "expected_failures": {k: v for k, v in EXPECTED_FAILURES.items()
                                    if any(m.get("subject") == k for m in expected)},
              "unexpected_failed": [f"{m['subject']}: {m['check']}" for m in failed
                                    if m not in expected],
              "store": str(ctx.store.path) if ctx.store is not None else None,
              "section_times_s": ctx.timings}
    write_json(out / "data" / "claims.json",
               {cid: vars(r) for cid, r in ctx.claims.items()})
    write_json(out / "data" / "verification_matrix.json", ctx.matrix)
    write_json(out / "data" / "provenance.json", prov)
    atomic_write_text(out / "index.md", text)
    return result
