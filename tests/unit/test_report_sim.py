"""Helpers of the report's time-stepping sections (rftbench/report/compute/sim.py) and the
report command's argument checks.  Fast (< 5 s)."""
from __future__ import annotations

import math

import pytest

from rftbench.cli import main
from rftbench.report.compute import sim as ss


def test_extrapolate_recovers_limit_and_order():
    qs = [2.0 + 3.0 / n for n in (25, 50, 100)]
    ext, obs = ss.extrapolate(qs, 1.0)
    assert ext == pytest.approx(2.0, abs=1e-13)
    assert obs == pytest.approx(1.0, abs=1e-12)
    ext2, obs2 = ss.extrapolate(qs[1:], 1.0)          # two levels: no observed order
    assert ext2 == pytest.approx(2.0, abs=1e-13) and math.isnan(obs2)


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
