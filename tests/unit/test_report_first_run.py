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
