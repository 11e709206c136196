"""Helpers of the report's time-stepping sections (rftbench/report/compute/sim.py) and the
report command's argument checks.  Fast (< 5 s)."""
from __future__ import annotations

import math

import pytest

from rftbench.cli import main
from rftbench.report.compute import sim as ss


def test_table_limit_only_where_the_observed_order_agrees():
    """Planted data.  Consistent: q = 2 + 3/N^2 at N = 25, 50, 100 has observed order 2, so the
    Richardson value is the limit.  Contradicting: the quick report's case 8 observed column of
    method_a (-0.12195, -0.12191, -0.12163: differences growing, observed order -2.9) and a
    first-order declaration met by second-order data (1.9 vs 1: outside +-0.5) give no limit."""
    ns = (25, 50, 100)
    good = ss.table_limit(ns, [2.0 + 3.0 / n**2 for n in ns], 2.0)
    assert good["limit"] == pytest.approx(2.0, abs=1e-13) and good["reason"] is None
    assert good["observed_order"] == pytest.approx(2.0, abs=1e-9)
    bad = ss.table_limit(ns, [-0.12195, -0.12191, -0.12163], 2.0)
    assert bad["limit"] is None and bad["finest"] == -0.12163
    assert bad["observed_order"] == pytest.approx(-2.807, abs=1e-3)
    assert bad["reason"] == "observed order -2.81 contradicts p = 2"
    wrong_p = ss.table_limit(ns, [2.0 + 3.0 / n**2 for n in ns], 1.0)
    assert wrong_p["limit"] is None and "contradicts p = 1" in wrong_p["reason"]
    edge = ss.table_limit(ns, [2.0 + 3.0 / n**1.55 for n in ns], 2.0)   # 0.45 off: a limit
    assert edge["limit"] is not None
    two = ss.table_limit(ns[1:], [2.0 + 3.0 / n**2 for n in ns[1:]], 2.0)
    assert two["limit"] is None and "three" in two["reason"]          # no order to check
    spec = ss.table_limit((32, 40, 48), [1.0, 1.1, 1.2], math.inf)
    assert spec["limit"] == 1.2 and spec["reason"] is None


def test_table_row_prints_a_limit_bold_and_a_contradicted_one_plain():
    """The rendered Table row (rftbench/report/render/sim.py): the consistent column's limit in
    bold with its observed order; the contradicted column the finest value, not bold, with
    'no limit: observed order X contradicts p'."""
    from rftbench.report.render.sim import _table_row

    ns = (25, 50, 100)
    lp = ss.table_limit(ns, [2.0 + 3.0 / n**2 for n in ns], 2.0)
    lo = ss.table_limit(ns, [-0.12195, -0.12191, -0.12163], 2.0)
    row = {"kind": "extrapolated", "case": "8", "method": "method_a", "n": list(ns),
           "declared_order": 2.0, "spectral": False}
    for kind, lim in (("predicted", lp), ("observed", lo)):
        row.update({kind: lim["limit"], f"fine_{kind}": lim["finest"],
                    f"observed_order_{kind}": lim["observed_order"], f"reason_{kind}": lim["reason"]})
    cells = _table_row(row).split(" | ")
    assert cells[3] == "**2** (observed order 2)"
    assert cells[4] == "-0.12163 at N = 100; no limit: observed order -2.81 contradicts p = 2"
    assert "**" not in cells[4]


def test_swimmer_verdicts_follow_the_paper_criteria():
    good = {"1": 1e-7, "2": -2e-7, "3": 0.006, "4": 0.003, "5": 0.006, "6": -0.76,
            "7": 0.52, "8": -1.09, "9": -1.09}
    v = ss.swimmer_verdicts(good)
    assert all(ok for _, ok, _ in v.values()) and set(v) == {"nonswimmers", "badswimmers", "goodswimmers"}
    bad = dict(good, **{"1": 0.01, "4": -0.003, "9": -0.5})
    v = ss.swimmer_verdicts(bad)
    assert not any(ok for _, ok, _ in v.values())
    assert ss.swimmer_verdicts({"6": -0.7}) == {}


def test_report_rejects_bad_jobs(capsys):
    assert main(["report", "--quick", "--jobs", "0", "--out", "/nonexistent-dir/x"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--jobs" in err[0]


def test_appendix_holds_further_formulations_against_method_a(tmp_path):
    """Planted runs (no solves): moreau_links and penalty differ from method_a by 1/N^2 at every
    node, moreau by 1/N (a wrong order): the Appendix computes their L-inf orders (2.00, 1.00),
    passes the first two against min(declared) = 2 and fails moreau; the render lists them."""
    import numpy as np

    from rftbench.report.context import ReportContext
    from rftbench.report.render.sim import render_appendix

    power = {"method_a": None, "method_b_bdf2": 1.0, "method_b": 1.0, "moreau": 1.0,
             "moreau_links": 2.0, "penalty": 2.0}

    class Ctx(ReportContext):
        def compute(self, command, params):
            n, m = params["n"], params["method"]
            X = np.zeros((2, n + 1, 2))
            if power.get(m):
                X[-1, :, 1] = 1.0 / n ** power[m]
            t = np.linspace(0.0, params["t_end"], 2)
            return {"status": "success"}, {"X": X, "t": t}

    ctx = Ctx(out=tmp_path, quick=True)
    d = ss.compute_appendix(ctx)
    for t in d["tests"]:
        o = t["others"]
        assert o["moreau_links"]["slope"] == pytest.approx(2.0, abs=1e-9)
        assert o["penalty"]["slope"] == pytest.approx(2.0, abs=1e-9)
        assert o["moreau"]["slope"] == pytest.approx(1.0, abs=1e-9)
        # moreau declares n_parity = "even": fitted on N = 26, 50, 100, the odd N beside it
        assert o["moreau"]["ns"] == [26, 50, 100] and o["penalty"]["ns"] == [25, 50, 100]
        assert [n for n, _ in o["moreau"]["off_parity"]] == [25]
    rows = {(r["subject"], r["check"].split(":")[0]): r["passed"] for r in ctx.matrix
            if r["subject"].startswith("method_a vs m") or r["subject"] == "method_a vs penalty"}
    assert rows[("method_a vs moreau_links", "wave")] and rows[("method_a vs penalty", "semicircle")]
    assert not rows[("method_a vs moreau", "wave")]
    md = render_appendix(ctx, d)
    assert ("| wave | penalty | [25, 50, 100] | 1.60e-03, 4.00e-04, 1.00e-04 | 2.00 | 2 | — |"
            in md)
    assert "| wave | moreau | [26, 50, 100] |" in md and "N = 25: 4.00e-02 |" in md


def test_composition_check_compares_against_the_full_run(tmp_path, monkeypatch):
    """The Table section's check of the composed fixed-step runs (``_composition_checks``):
    passes on the real runs (method_b, N = 8: composed and integrated in full agree to
    round-off), skips tolerance-driven formulations, and fails when the composed window
    displacement is off by 2e-10 relative (planted: twice the tolerance)."""
    from rftbench.report.context import ReportContext

    plan = {"method_b": [8, 16], "method_a": [8]}
    opts = {"method_b": {"dt": 5e-3, "compose_after": 3}, "method_a": {"rtol": 1e-7}}
    ctx = ReportContext(out=tmp_path, quick=True)
    rows = ss._composition_checks(ctx, plan, opts)
    assert [(r["method"], r["n"]) for r in rows] == [("method_b", 8)]
    assert rows[0]["relative_difference"] <= 1e-12 and rows[0]["residual"] <= 1e-14
    assert len(ctx.matrix) == 1 and ctx.matrix[0]["passed"]
    real = ss.sim

    def skewed(ctx, case, method, n, t_end, **kw):
        res, arr = real(ctx, case, method, n, t_end, **kw)
        if "compose_after" in kw:
            res = dict(res, displacement_window=res["displacement_window"] * (1 + 2e-10))
        return res, arr

    monkeypatch.setattr(ss, "sim", skewed)
    ctx = ReportContext(out=tmp_path, quick=True)
    ss._composition_checks(ctx, plan, opts)
    assert not ctx.matrix[0]["passed"] and "2.0e-10" in ctx.matrix[0]["detail"]
