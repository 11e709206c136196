"""``rftbench report --problem``: the verification report of a user's problem file.

A tiny problem (three periods) at tiny ladders (the private ``_levels`` knob) keeps this fast.
"""
from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from rftbench.report.user import build_problem_report
from rftbench.report.user_compute import convergence
from rftbench.report.user_render import SECTIONS

PROBLEM = """\
name = "tiny"
description = "two-mode travelling wave, three periods"

[parameters]
gamma = 1.0
omega = "2*pi"
amplitude = 1.5

[forcing]
kappa0 = "cos(2*pi*s)*cos(omega*t) + sin(2*pi*s)*sin(omega*t)"

[time]
t_end = 3.0
window = [1.0, 3.0]
"""

LEVELS = {"n": (8, 16, 32), "steps_per_period": 60, "colloc": (8, 12), "eps": (0.2, 0.4),
          "sweep_n": 10, "samples_per_period": 20}


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    d = tmp_path_factory.mktemp("problem_report")
    path = d / "tiny.toml"
    path.write_text(PROBLEM)
    out = d / "report"
    summary = build_problem_report(str(path), out, quick=True, _levels=LEVELS)
    return summary, out, str(path)


def _numbers(obj, where="$"):
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _numbers(v, f"{where}.{k}")
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _numbers(v, f"{where}[{i}]")
    elif isinstance(obj, (int, float)) and not isinstance(obj, bool):
        yield where, obj


def test_files_and_sections(report):
    summary, out, _ = report
    assert set(summary) == {"out", "quick", "wall_time_s", "checks", "failed_checks", "failed",
                            "problem"}
    assert summary["failed_checks"] == len(summary["failed"])
    assert summary["problem"] == "tiny" and summary["checks"] > 0
    md = (out / "index.md").read_text()
    for heading in SECTIONS:
        assert heading in md, heading
    for fig in ("convergence", "amplitude", "snapshots"):
        assert (out / "figures" / f"{fig}.png").stat().st_size > 0


def test_json_numbers_finite_and_checks(report):
    _, out, _ = report

    def bad(token):
        raise AssertionError(f"non-finite JSON number {token}")
    data = json.loads((out / "data" / "report.json").read_text(), parse_constant=bad)
    for where, v in _numbers(data):
        assert math.isfinite(v), where
    checks = data["checks"]
    assert checks and all(set(c) == {"subject", "check", "value", "passed", "detail"}
                          for c in checks)
    assert all(c["passed"] in (True, False, None) for c in checks)
    # the convergence orders are computed in code from the stored values
    names = [m["name"] for m in data["time_stepping"]["methods"]]
    assert "method_a" in names and len(names) >= 2
    for m in data["time_stepping"]["methods"]:
        c = m["convergence"]["mean_speed"]
        v = c["values"]
        assert all(x is not None for x in v), m["name"]
        p = math.log2(abs(v[1] - v[0]) / abs(v[2] - v[1]))
        assert c["observed_order"] == pytest.approx(p, rel=1e-12)
        if c["limit"] is not None:
            assert abs(p - c["declared_order"]) <= 0.5
            assert c["limit"] == pytest.approx(
                v[2] + (v[2] - v[1]) / (2 ** c["declared_order"] - 1), rel=1e-12)
    a = next(m for m in data["time_stepping"]["methods"] if m["name"] == "method_a")
    assert a["convergence"]["mean_speed"]["observed_order"] == pytest.approx(2.0, abs=0.5)
    assert len(data["cross_check"]) == len(names)
    assert data["amplitude_sweep"]["exponent"] is not None
    assert data["linear"]["modal_order"] == pytest.approx(2.0, abs=0.5)


def test_rerun_is_cached(report, tmp_path):
    _, out, path = report
    build_problem_report(path, out, quick=True, _levels=LEVELS)
    data = json.loads((out / "data" / "report.json").read_text())
    assert data["runs"] and all(r["cached"] for r in data["runs"])


def test_convergence_synthetic():
    ns = [10, 20, 40]
    c = convergence(ns, [1 + 3 / n ** 2 for n in ns], 2.0)
    assert c["observed_order"] == pytest.approx(2.0) and c["limit"] == pytest.approx(1.0)
    c = convergence(ns, [1 + 3 / n ** 2 for n in ns], 1.0)
    assert c["limit"] is None and "not in the asymptotic range" in c["reason"]
    c = convergence(ns, [1.0, None, 1.1], 2.0)
    assert c["limit"] is None and c["observed_order"] is None


def test_compute_module_has_no_matplotlib():
    code = "import rftbench.report.user_compute, sys; assert 'matplotlib' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_sweep_points_are_the_problem(report):
    """A problem file's own amplitude (1.5 here) must reach the runners, with overrides."""
    from rftbench.report.user_compute import _Points

    _, _, path = report
    for ov in (None, {"amplitude": 3.0}, {"gamma": 0.5, "omega": 5.0}):
        pts = _Points(path, ov, None, None)
        fp = pts.problem.fingerprint()
        assert all(pts.fingerprint(c) == fp for c in ("linear", "simulate", "periodic")), ov
