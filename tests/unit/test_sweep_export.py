"""``sweep export``: one tidy row per point, sorted by parameters, no duplicated columns."""
from __future__ import annotations

import csv
import io

from rftbench.sweep import ResultStore, run_sweep


def test_export_rows_sorted_by_parameters_without_echoed_columns(tmp_path):
    spec = {"command": "linear", "fixed": {"case": "6"}, "axes": {"k_max": [12, 4, 8]}}
    run_sweep(spec, store=tmp_path / "s", jobs=1)
    with ResultStore(tmp_path / "s", readonly=True) as st:
        buf = io.StringIO()
        assert st.export("csv", buf) == 3
    rows = list(csv.DictReader(io.StringIO(buf.getvalue())))
    assert [int(r["param.k_max"]) for r in rows] == [4, 8, 12]
    cols = rows[0].keys()
    for r in rows:                    # a param is never echoed by an equal result column
        for c in cols:
            if c.startswith("result.") and f"param.{c[7:]}" in cols:
                assert r[c] != r[f"param.{c[7:]}"], c      # e.g. gamma: None asked, 1.0 used
            if c.startswith("counter."):
                assert f"result.{c[8:]}" not in cols, c
    assert "result.status" not in cols and rows[0]["status"] == "success"
    assert "result.mean_speed_converged" in cols
