"""The report's sections in a process pool (``build_report(jobs > 1)``) write the report that
the serial build writes: the same Markdown text (apart from the wall-time line) and the same
claims and verification rows in the same order, numbers equal to round-off (the workers run
single-threaded BLAS: another summation order; values that are zero up to round-off, the
parity non-swimmers' speeds, differ in their noise), and a line per finished section.  Two
cheap real sections (linear theory, and the swimming integrand, which runs simulations
through the store)."""
from __future__ import annotations

import json
import math
import re

import pytest

from rftbench._util import InputError
from rftbench.report import build

KEYS = ("linear", "intterm")


def _report(tmp_path, jobs):
    lines = []
    res = build.build_report(tmp_path / f"out{jobs}", quick=True, jobs=jobs,
                             store=tmp_path / f"store{jobs}", sections=KEYS, log=lines.append)
    md = (tmp_path / f"out{jobs}" / "index.md").read_text().splitlines()
    md = [ln for ln in md if not ln.startswith("Section wall times")]
    data = tmp_path / f"out{jobs}" / "data"
    return (res, md, json.loads((data / "verification_matrix.json").read_text()),
            json.loads((data / "claims.json").read_text()), lines)


def test_parallel_sections_write_the_serial_report(tmp_path, monkeypatch):
    monkeypatch.setattr(build, "provenance", lambda: {"git_dirty": False})
    r1, md1, m1, c1, log1 = _report(tmp_path, 1)
    r2, md2, m2, c2, log2 = _report(tmp_path, 2)
    num = re.compile(r"-?\d+(\.\d+)?(e[-+]?\d+)?")
    assert [num.sub("#", ln) for ln in md1] == [num.sub("#", ln) for ln in md2]
    assert len(m1) == len(m2) == r1["checks"] > 0
    for a, b in zip(m1, m2):
        assert (a["subject"], a["check"], a["passed"]) == (b["subject"], b["check"], b["passed"])
        assert math.isclose(a["value"], b["value"], rel_tol=1e-9, abs_tol=1e-15), (a, b)
    assert list(c1) == list(c2) and c1
    assert [c["verdict"] for c in c1.values()] == [c["verdict"] for c in c2.values()]
    assert list(r2["section_times_s"]) == list(KEYS)          # the report's order
    done = sorted(ln.split()[2].rstrip(":") for ln in log2 if ln.startswith("section "))
    assert done == sorted(KEYS) and len(log1) == len(KEYS)


def test_unknown_section_is_a_one_line_input_error(tmp_path):
    with pytest.raises(InputError, match="unknown report section"):
        build.build_report(tmp_path / "o", sections=("eigenpairs", "nope"))


@pytest.mark.parametrize("quick, inner", [(True, build.QUICK_NESTED_JOBS), (False, 2)])
def test_nested_prefetch_pools_only_in_the_full_report(tmp_path, monkeypatch, quick, inner):
    """A parallel report hands each section worker the job count of its own prefetch pool:
    ``jobs`` in the full report, :data:`QUICK_NESTED_JOBS` (no nested pool) in quick mode."""
    from concurrent.futures import Future

    from rftbench.sweep import executors

    seen = []

    class Inline:                        # runs each section job here, recording its arguments
        def submit(self, fn, *args):
            seen.append(args)
            fut = Future()
            fut.set_result({"md": "", "time": 0.0, "claims": {}, "matrix": []})
            return fut

        def shutdown(self, **kw):
            pass

    monkeypatch.setattr(executors, "process_pool", lambda *a, **k: Inline())
    build.build_report(tmp_path / "o", quick=quick, jobs=2, store=tmp_path / "s",
                       sections=KEYS)
    assert [a[-1] for a in seen] == [inner] * len(KEYS)
