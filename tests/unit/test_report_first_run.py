"""The newcomer's first run (issue 15, section 4), without the 100 s of computation: the
report's sections are replaced by one tiny section.

* ``rftbench report --quick`` writes to ``reports/quick/`` (never over the committed full
  report in ``reports/``) and ``.gitignore`` ignores it;
* provenance (git state) is taken before anything is written;
* the store is shared (``--store``, default ``$RFTBENCH_STORE`` / the user cache);
* the summary names the expected failures and why, a line per section when stderr is not a
  terminal, and what to look at next.
"""
from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import pytest

import rftbench.report.build as build
from rftbench.cli import main

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def tiny_report(monkeypatch, tmp_path):
    seen = {}

    def compute(ctx):
        ctx.matrix.append({"check": "a printed-scheme defect", "detail": "", "passed": False,
                           "subject": "method_a_printed", "value": 1.0})
        ctx.matrix.append({"check": "fine", "detail": "", "passed": True,
                           "subject": "method_a", "value": 2.0})
        return None

    sec = SimpleNamespace(key="tiny", compute=compute, render=lambda ctx, data: "## tiny\n")
    monkeypatch.setattr(build, "SECTIONS", (sec,))

    def prov():
        seen["out_existed"] = (tmp_path / "reports").exists()
        return {"git_dirty": False}
    monkeypatch.setattr(build, "provenance", prov)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("RFTBENCH_STORE", str(tmp_path / "shared-store"))
    return seen


def test_quick_report_goes_to_reports_quick_with_a_shared_store(tiny_report, tmp_path, capsys):
    assert main(["report", "--quick"]) == 0
    out, err = capsys.readouterr()
    assert (tmp_path / "reports" / "quick" / "index.md").exists()
    assert not (tmp_path / "reports" / "index.md").exists()
    assert (tmp_path / "shared-store" / "results.sqlite").exists()
    assert not (tmp_path / "reports" / "quick" / "store").exists()
    assert tiny_report["out_existed"] is False                 # provenance before writing
    assert "verification checks: 2 (1 failed, 1 of them expected)" in out
    assert "expected: method_a_printed: the printed Method (a)" in out
    assert "next: open reports/quick/index.md" in out
    assert "[report] section 1/1 tiny" in err                  # not a TTY: a line per section


def test_store_option_and_json_summary(tiny_report, tmp_path, capsys):
    assert main(["report", "--quick", "--out", "elsewhere", "--store", "st", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["out"] == "elsewhere" and res["store"] == "st"
    assert res["expected_failed_checks"] == 1 and res["unexpected_failed"] == []
    assert set(res["expected_failures"]) == {"method_a_printed"}


def test_gitignore_ignores_the_quick_report():
    assert "reports/quick/" in (ROOT / ".gitignore").read_text().split()


def test_periodic_section_reports_each_item_when_not_a_tty(monkeypatch, tmp_path, capsys):
    """The periodic section (about a minute in the quick report) reports per item: without a
    terminal, a ``[report] periodic case i/9`` line after each case and one per Floquet
    amplitude and Magnus-step count, before the section's own line.  The real section runs,
    with its solves replaced by instant failed results (the loop, its totals and the logging
    are what is tested, not the numbers)."""
    from rftbench.report.compute.periodic import compute_periodic
    from rftbench.report.context import ReportContext

    sec = SimpleNamespace(key="periodic", compute=compute_periodic,
                          render=lambda ctx, data: "## periodic\n")
    monkeypatch.setattr(build, "SECTIONS", (sec,))
    monkeypatch.setattr(build, "provenance", lambda: {"git_dirty": False})
    monkeypatch.setattr(ReportContext, "compute", lambda self, cmd, p: ({"status": "failed"}, None))
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("RFTBENCH_STORE", str(tmp_path / "store"))
    assert main(["report", "--quick"]) == 0
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("[report] ")]
    cases = [ln for ln in err if ln.startswith("[report] periodic case ")]
    assert [ln.split()[3].rstrip(":") for ln in cases] == [f"{i}/9" for i in range(1, 10)]
    assert sum("periodic Floquet amplitude" in ln for ln in err) == 4
    assert sum("periodic Floquet Magnus steps" in ln for ln in err) == 3
    assert err[-1].startswith("[report] section 1/1 periodic: ")          # the section last


def test_items_show_a_nested_bar_with_the_total_on_a_terminal(monkeypatch):
    """On a terminal (``bar``) the items go through a nested tqdm bar whose total is the item
    count (the section bar alone had a wrong ETA: one tick per section)."""
    import tqdm as tqdm_mod

    from rftbench.report.context import ReportContext

    seen = {}

    class Bar:
        def __init__(self, seq, **kw):
            seen.update(kw)
            self.seq = seq

        def __iter__(self):
            return iter(self.seq)

    monkeypatch.setattr(tqdm_mod, "tqdm", Bar)
    lines = []
    ctx = ReportContext(out=Path("x"), quick=True, bar=True, log=lines.append, section="periodic")
    assert list(ctx.items(["1", "2", "3"], "case")) == ["1", "2", "3"]
    assert seen["total"] == 3 and seen["desc"] == "periodic case" and not seen["leave"]
    assert lines == []                                     # the bar, not the lines


def test_prefetch_reports_each_point_when_not_a_tty(tmp_path):
    """A section's prefetch (a process-pool sweep of its heavy runs; the quick report's
    swimmers: ~90 s on a loaded machine) logs a line per computed point when piped."""
    from rftbench.report.context import ReportContext
    from rftbench.sweep import ResultStore

    lines = []
    ctx = ReportContext(out=tmp_path, quick=True, jobs=2, log=lines.append, section="swimmers",
                        store=ResultStore(tmp_path / "st"))
    ctx.prefetch("_selftest", {}, {"x": [1.0, 2.0, 3.0]})
    assert [ln.split(" (")[0] for ln in lines] == [
        f"swimmers _selftest point {i}/3: success" for i in (1, 2, 3)]
    assert all(ln.endswith(" s)") for ln in lines)
    ctx.prefetch("_selftest", {}, {"x": [1.0, 2.0, 3.0]})       # all stored: nothing to say
    assert len(lines) == 3
