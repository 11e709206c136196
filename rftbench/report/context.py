"""The report's state while it is built: the claims ledger, the verification matrix, the
output folders, and the way every number is computed (through the sweep store).

A section's ``compute_<key>(ctx)`` records claim verdicts with :meth:`ReportContext.claim`
(or :meth:`ReportContext.claim_number` for a printed number) and verification-matrix rows
with :meth:`ReportContext.check`; its ``render_<key>(ctx, data)`` only draws and writes.
This module imports no plotting library.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from .io import write_json, write_npz
from .paper import claim_of, rounds_to
from .._util import InputError

__all__ = ["ReportContext", "ClaimResult", "VERDICTS", "formulations", "fmt", "method_ns",
           "cap_n", "parity_n"]

VERDICTS = ("reproduced", "differs", "not yet checked")


def formulations() -> dict:
    """The formulation registry (imported lazily: sections need it only when they run)."""
    from ..formulations import FORMULATIONS

    return FORMULATIONS


def method_ns(cls, default, quick: bool) -> list:
    """The N ladder of a report study for formulation ``cls``: a spectral method
    (``space_order = inf``) runs its declared ``Tuning.ns_quick``/``ns`` (its own arithmetic
    ladder, within ``max_n``); an algebraic one the section's ``default`` doubling ladder, of
    which only the levels within ``max_n`` (if it declares one)."""
    if cls.is_spectral():
        tun = cls.get_tuning()
        return list(tun.ns_quick if quick else tun.ns)
    hi = cls.max_n if cls.max_n is not None else float("inf")
    return [n for n in default if n <= hi]


def cap_n(cls, n: int) -> int:
    """``n`` limited to the formulation's ``max_n``."""
    return int(n if cls.max_n is None else min(n, cls.max_n))


def parity_n(cls, n: int) -> int:
    """``n``, or ``n + 1`` where the formulation declares ``n_parity`` and ``n`` has the other
    parity (:attr:`rftbench.formulations.moreau.MoreauPrinted.n_parity`: an error constant
    that depends on the parity of N, so that only a one-parity ladder measures its order)."""
    want = getattr(cls, "n_parity", None)
    if want is None or (n % 2 == 0) == (want == "even"):
        return n
    return n + 1


def cell(text) -> str:
    """Text of a Markdown table cell: its ``|`` (as in ``|U_ts - U_opt|``) escaped, so that it
    does not split the cell."""
    return str(text).replace("|", "\\|")


def fmt(x, p: int = 6) -> str:
    """``x`` to ``p`` significant digits, or an em dash for a missing value."""
    return "—" if x is None else f"{x:.{p}g}"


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
    #: per-item progress of long sections (:meth:`items`): ``bar`` a tqdm progress bar on a
    #: terminal; ``log(line)`` a line per item otherwise (the CLI's stderr when piped)
    bar: bool = False
    log: object = None
    section: str = ""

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
        if verdict not in VERDICTS:
            raise InputError(f"bad verdict {verdict!r}")
        self.claims[cid] = ClaimResult(ours, method, verdict, evidence)

    def claim_number(self, cid: str, ours: float, method: str, evidence: str = "") -> None:
        """Verdict for a printed number: reproduced iff ours rounds to the printed digits."""
        c = claim_of(cid)
        ok = rounds_to(float(ours), float(c["value"]), int(c.get("digits", 3)))
        self.claim(cid, ours, method, "reproduced" if ok else "differs", evidence)

    def check(self, subject: str, check: str, value, passed: bool, detail: str = "") -> None:
        self.matrix.append({"subject": subject, "check": check, "value": value,
                            "passed": bool(passed), "detail": detail})

    def items(self, seq, what: str):
        """Iterate over ``seq``, the items of a long loop of the current section, reporting
        progress per item: a nested tqdm bar with the correct total (``bar``: a terminal), or
        after each item a line ``<section> <what> i/n: <label> (t s)`` through ``log`` (not a
        terminal), so a piped run never stalls silently for a whole section."""
        import time

        seq = list(seq)
        if self.bar:
            from tqdm import tqdm

            yield from tqdm(seq, desc=f"{self.section} {what}".strip(), total=len(seq),
                            leave=False, position=1, unit="item", disable=None)
            return
        for i, x in enumerate(seq, 1):
            t0 = time.perf_counter()
            yield x
            if self.log is not None:
                self.log(f"{self.section} {what} {i}/{len(seq)}: {x} "
                         f"({time.perf_counter() - t0:.1f} s)")

    def compute(self, command: str, params: dict):
        """Run one parameter point through the sweep store (cached by parameters + code
        version) when available, else directly.  Returns ``(result, arrays)``."""
        from ..sweep import run_point

        rec = run_point(command, params, self.store)
        return rec.result, rec.arrays

    @property
    def pooled(self) -> bool:
        """Whether prefetches run (a store and more than one job); else each point is computed
        by :meth:`compute` where it is asked for."""
        return self.store is not None and (self.jobs or 1) > 1

    def prefetch(self, command: str, fixed: dict, axes: dict) -> None:
        """Compute the points of ``fixed`` x ``axes`` (a sweep spec) that the store lacks, in
        a process pool of ``jobs`` workers; later :meth:`compute` calls of those points read
        the store.  A no-op without a store or with ``jobs == 1`` (each point is then computed
        by :meth:`compute` in this process, with the same result).  Progress as
        :meth:`items`: the sweep's bar on a terminal, else a line per computed point."""
        if not self.pooled:
            return
        from ..sweep import run_sweep

        run_sweep({"command": command, "fixed": fixed, "axes": axes}, store=self.store,
                  jobs=self.jobs, progress=self.bar, log=self._point_log(command))

    def prefetch_points(self, command: str, points) -> None:
        """As :meth:`prefetch`, for an explicit list of parameter dicts (points no product of
        axes spans), all in one pool, so that one long run does not hold up the others."""
        if not self.pooled or not points:
            return
        from ..sweep import run_points

        run_points(command, points, store=self.store, jobs=self.jobs, progress=self.bar,
                   log=self._point_log(command))

    def _point_log(self, command):
        if self.bar or self.log is None:
            return None
        return lambda line: self.log(f"{self.section} {command} {line}")
