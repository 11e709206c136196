"""Report assembly: sections, claims ledger, verification matrix, provenance.

A section is a function ``section(ctx) -> str`` (Markdown) registered with :func:`section`;
sections record claim verdicts with :meth:`ReportContext.claim` and verification-matrix rows
with :meth:`ReportContext.check`.  A section whose capability has not landed returns an
explicit "not available" paragraph, never a placeholder number.
"""
from __future__ import annotations

import json
import math
import platform
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from ..diagnostics import richardson  # noqa: F401  (re-exported for the sections)
from .io import atomic_write_text, write_json, write_npz

__all__ = ["ReportContext", "section", "build_report", "SECTIONS", "paper_claims", "formulations",
           "fmt"]

SECTIONS: list[tuple[int, str, Callable]] = []


def section(order: int, key: str):
    """Register a report section (sorted by ``order``)."""
    def deco(fn):
        SECTIONS.append((order, key, fn))
        SECTIONS.sort(key=lambda t: t[0])
        return fn
    return deco


def formulations() -> dict:
    """The formulation registry (imported lazily: sections need it only when they run)."""
    from ..formulations import FORMULATIONS

    return FORMULATIONS


def fmt(x, p: int = 6) -> str:
    """``x`` to ``p`` significant digits, or an em dash for a missing value."""
    return "—" if x is None else f"{x:.{p}g}"


def paper_claims() -> list[dict]:
    from importlib.resources import files

    return json.loads(files("rftbench").joinpath("data/paper_values.json").read_text())["claims"]


def rounds_to(ours: float, printed: float, digits: int) -> bool:
    """True if ``ours`` agrees with ``printed`` to the printed significant ``digits``
    (|ours - printed| <= half a unit in the last printed place)."""
    if printed == 0:
        return abs(ours) < 0.5 * 10 ** (-digits)
    e = math.floor(math.log10(abs(printed)))
    return abs(ours - printed) <= 0.5 * 10 ** (e - digits + 1) * (1 + 1e-9)


@dataclass
class ClaimResult:
    ours: object
    method: str
    verdict: str          # reproduced | differs | not yet checked
    evidence: str = ""


@dataclass
class ReportContext:
    out: Path
    quick: bool
    claims: dict = field(default_factory=dict)
    matrix: list = field(default_factory=list)
    timings: dict = field(default_factory=dict)
    store: object = None
    jobs: int | None = 1

    @property
    def figures(self) -> Path:
        return self.out / "figures"

    @property
    def data(self) -> Path:
        return self.out / "data"

    def save_json(self, name: str, obj) -> str:
        write_json(self.data / name, obj)
        return f"data/{name}"

    def save_npz(self, name: str, **arrays) -> str:
        write_npz(self.data / name, **arrays)
        return f"data/{name}"

    def figure_path(self, name: str) -> Path:
        return self.figures / name

    def claim(self, cid: str, ours, method: str, verdict: str, evidence: str = "") -> None:
        if verdict not in ("reproduced", "differs", "not yet checked"):
            raise ValueError(f"bad verdict {verdict!r}")
        self.claims[cid] = ClaimResult(ours, method, verdict, evidence)

    def claim_number(self, cid: str, ours: float, method: str, evidence: str = "") -> None:
        """Verdict for a printed number: reproduced iff ours rounds to the printed digits."""
        c = next(c for c in paper_claims() if c["id"] == cid)
        ok = rounds_to(float(ours), float(c["value"]), int(c.get("digits", 3)))
        self.claim(cid, ours, method, "reproduced" if ok else "differs", evidence)

    def check(self, subject: str, check: str, value, passed: bool, detail: str = "") -> None:
        self.matrix.append({"subject": subject, "check": check, "value": value,
                            "passed": bool(passed), "detail": detail})

    def compute(self, command: str, params: dict):
        """Run one parameter point through the sweep store (cached by parameters + code
        version) when available, else directly.  Returns ``(result, arrays)``."""
        from ..sweep import run_point  # noqa: F401  (raises ImportError until the store lands)

        rec = run_point(command, params, self.store)
        return rec.result, rec.arrays

    def prefetch(self, command: str, fixed: dict, axes: dict) -> None:
        """Compute the points of ``fixed`` x ``axes`` (a sweep spec) that the store lacks, in
        a process pool of ``jobs`` workers; later :meth:`compute` calls of those points read
        the store.  A no-op without a store or with ``jobs == 1`` (each point is then computed
        by :meth:`compute` in this process, with the same result)."""
        if self.store is None or (self.jobs or 1) == 1:
            return
        from ..sweep import run_sweep

        run_sweep({"command": command, "fixed": fixed, "axes": axes}, store=self.store,
                  jobs=self.jobs, progress=False)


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
        rows.append(f"| {c['claim']} | `{c['label']}` | {paper} | {ours} | {r.method} | {verdict} |")
    summary = ", ".join(f"{v} {k}" for k, v in counts.items())
    return summary, "\n".join(rows), counts


def _matrix_table(ctx: ReportContext) -> str:
    if not ctx.matrix:
        return "_No verification checks have run._"
    rows = ["| subject | check | value | pass | detail |", "|---|---|---|---|---|"]
    for m in ctx.matrix:
        v = m["value"]
        v = f"{v:.4g}" if isinstance(v, float) else str(v)
        rows.append(f"| {m['subject']} | {m['check']} | {v} | {'pass' if m['passed'] else '**FAIL**'} | {m['detail']} |")
    return "\n".join(rows)


def build_report(out_dir="reports", quick: bool = True, progress: bool = False,
                 jobs: int | None = 1) -> dict:
    """Build the report into ``out_dir`` (``index.md``, ``figures/``, ``data/``).

    ``jobs`` > 1 computes the heavy simulation sets of a section in a process pool first
    (:meth:`ReportContext.prefetch`); the numbers do not depend on it.

    Returns a summary dict (wall times, verdict counts, failed checks).
    """
    from . import sections  # noqa: F401  (registers the sections)

    out = Path(out_dir)
    ctx = ReportContext(out=out, quick=quick, jobs=jobs)
    try:
        from ..sweep import ResultStore

        ctx.store = ResultStore(out / "store")
    except ImportError:
        ctx.store = None
    t_start = time.perf_counter()
    parts = []
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(SECTIONS), desc="report", unit="section", disable=None)
    for order, key, fn in SECTIONS:
        t0 = time.perf_counter()
        if bar is not None:
            bar.set_postfix_str(key)
        parts.append(fn(ctx))
        ctx.timings[key] = round(time.perf_counter() - t0, 3)
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    summary, claims_md, counts = _claims_table(ctx)
    prov = provenance()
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
    result = {"out": str(out), "quick": quick, "wall_time_s": round(total, 2),
              "verdicts": counts, "checks": len(ctx.matrix), "failed_checks": len(failed),
              "section_times_s": ctx.timings}
    write_json(out / "data" / "claims.json",
               {cid: vars(r) for cid, r in ctx.claims.items()})
    write_json(out / "data" / "verification_matrix.json", ctx.matrix)
    write_json(out / "data" / "provenance.json", prov)
    atomic_write_text(out / "index.md", text)
    return result
