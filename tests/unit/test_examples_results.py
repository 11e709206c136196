"""The results files in ``examples/results/`` scored against the real reference set (issue 11's
acceptance: the paper's printed Table disagrees on cases 6 and 7; a first-order solver's numbers
at three resolutions come out as order ~1 and "converging"; a typo'd quantity is one line,
exit 2).  These are the files README's "Check your own solver" points to."""
from __future__ import annotations

import csv
from pathlib import Path

import pytest

from rftbench.benchmark import score as sc
from rftbench.cli import main

RESULTS = Path(__file__).resolve().parents[2] / "examples" / "results"


def _groups(name: str) -> dict:
    rep = sc.score(sc.read_results(RESULTS / name))
    return {(g["problem"], g["quantity"]): g for g in rep["groups"]}


def test_the_papers_printed_table_disagrees_on_cases_6_and_7():
    g = _groups("paper_table.csv")
    for case in ("6", "7"):
        for q in ("x0(t=10)-x0(t=5)", "int_U(t=5..10)"):
            r = g[(case, q)]
            assert r["verdict"] == "disagrees", (case, q, r)
            # not a borderline call: hundreds of the reference's uncertainties away
            assert r["error_in_uncertainties"] > 100, (case, q, r["error_in_uncertainties"])


def test_method_b_at_three_resolutions_is_first_order_and_converging():
    """``method_b_wave.csv`` is written by ``method_b_wave.py`` (the file records its rows: N =
    32, 64, 128 at dt = 1e-5); method_b is first order in N, so the fitted order is 1 +- 0.15
    and the Richardson limit takes the verdict to "converging" (not "agrees": the finest
    error is far above the reference's uncertainty)."""
    with open(RESULTS / "method_b_wave.csv") as f:
        rows = list(csv.DictReader(f))
    assert sorted({int(r["n"]) for r in rows}) == [32, 64, 128]
    g = _groups("method_b_wave.csv")
    assert len(g) == 3
    for key, r in g.items():
        assert r["resolutions"] == 3, key
        assert r["observed_order"] == pytest.approx(1.0, abs=0.15), (key, r["observed_order"])
        assert r["verdict"] == "converging", (key, r)
        assert r["error_in_uncertainties"] > 1, (key, r)


def test_a_typod_quantity_is_one_line_exit_2(capsys, tmp_path):
    out = tmp_path / "card"
    assert main(["score", str(RESULTS / "typo.csv"), "--out", str(out)]) == 2
    o, e = capsys.readouterr()
    assert o == "" and e.count("\n") == 1
    assert "unknown quantity 'x0(t=10)-xo(t=5)'" in e and "did you mean 'x0(t=10)-x0(t=5)'" in e
    assert not out.exists()
