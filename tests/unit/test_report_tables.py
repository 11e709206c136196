"""Markdown tables of the report are well formed: every row has its header's number of cells,
a ``|`` inside a cell (``|U_ts - U_opt|``) being escaped."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from rftbench.report.build import _matrix_table

REPORT = Path(__file__).resolve().parents[2] / "reports" / "index.md"


def malformed_rows(md: str) -> list:
    """(line number, cells, header cells) of every table row whose unescaped ``|`` count
    differs from its table's header row."""
    bad, header = [], None
    for i, line in enumerate(md.split("\n"), 1):
        if not line.startswith("|"):
            header = None
            continue
        cells = len(re.findall(r"(?<!\\)\|", line))
        if header is None:
            header = cells
        elif cells != header:
            bad.append((i, cells, header))
    return bad


def test_matrix_rows_escape_pipes_in_their_text():
    class Ctx:
        matrix = [{"subject": "nonlinear optimum", "check": "A = 1: |U_ts - U_opt| / |U_opt|",
                   "value": 1e-5, "passed": True, "detail": "tol min(|d|, 1e-3)"}]
    md = _matrix_table(Ctx())
    assert not malformed_rows(md) and r"\|U_ts - U_opt\|" in md


def test_the_malformed_row_finder_finds_one():
    assert malformed_rows("| a | b |\n|---|---|\n| |x| | y |\n") == [(3, 5, 3)]


@pytest.mark.skipif(not REPORT.exists(), reason="no committed report")
def test_committed_report_tables_are_well_formed():
    bad = malformed_rows(REPORT.read_text(encoding="utf-8"))
    assert not bad, f"{len(bad)} malformed table rows, first {bad[:5]}"
