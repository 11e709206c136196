"""The work-constrained nonlinear optimum (issue 14 §2): status honesty of
:func:`rftbench.api.optimal_forcing` (an optimum is ``success`` only if IPOPT converged *and*
the time-stepper agrees), and the report's work-constrained ladder and sweeps on planted data.

Real solves (~15 s): one continuation step A = 0.25, k_max = 6, work only, at N = K = 16 (the
grid does not resolve the optimum: it is 6.8e-4 relative faster than N = K = 24's and the
time-stepper of its forcing differs by > 1e-3) and at N = K = 24 (agrees)."""
from __future__ import annotations

import math

import numpy as np
import pytest

import rftbench
from rftbench import InputError
from rftbench._util import Status
from rftbench.api import _optimum_status, _verdict
from rftbench.optimize import linear_start
from rftbench.report.build import ReportContext
from rftbench.report.compute import nlopt as cn
from rftbench.report.render.nlopt import render_work_optimum

#: work per period whose work-constrained linear optimum (k_max = 6) has amplitude 0.25
W_QUARTER = linear_start(6, None, 1e-4, False)["W"] * (0.25 / linear_start(6, None, 1e-4, False)["amplitude"]) ** 2


def _row(A=1.0, status="success", U=-1.0, ts=-1.0, **kw):
    r = {"amplitude": A, "status": status, "solver_status": "Solve_Succeeded", "mean_speed": U,
         "verified_mean_speed_extrapolated": ts,
         "verified_relative_difference": None if ts is None else abs(ts - U) / abs(U),
         "return_status": "Solve_Succeeded"}
    r.update(kw)
    _verdict(r, 1e-3)
    return r


def test_verdict_marks_a_disagreeing_step_failed():
    r = _row(ts=-1.01)
    assert r["verification"] == "disagrees" and r["status"] == "failed"
    assert "time-stepper differs by 0.01" in r["solver_status"]
    assert _row(ts=-1.0005)["verification"] == "agrees"
    assert _row(ts=None)["verification"] == "not run"


@pytest.mark.parametrize("rows, converged, verify, want, msg", [
    ([_row(0.5), _row(1.0)], True, True, Status.SUCCESS, "agrees with the time-stepper"),
    ([_row(0.5), _row(1.0, ts=-1.02)], True, True, Status.FAILED, "not an optimum of the model"),
    ([_row(0.5, ts=-1.02), _row(1.0)], True, True, Status.FAILED, "at A = 0.5"),
    ([_row(0.5, status="acceptable"), _row(1.0)], True, True, Status.ACCEPTABLE, "acceptable level"),
    ([_row(0.5, ts=None), _row(1.0, ts=None)], True, False, Status.ACCEPTABLE, "not verified"),
    ([_row(0.5), _row(1.0, status="failed", ts=None, return_status="Maximum_Iterations_Exceeded")],
     False, True, Status.FAILED, "Maximum_Iterations_Exceeded"),
])
def test_optimum_status(rows, converged, verify, want, msg):
    st, m = _optimum_status(converged, rows, verify, 1e-3)
    assert st is want and msg in m, m


@pytest.mark.parametrize("kw, msg", [({"m_max": 4}, "m_max = 4 is not resolved in time at K = 16"),
                                     ({"m_max": 0}, "m_max must be >= 1"), ({"verify_rtol": 0.0}, "verify_rtol"),
                                     ({"verify_rtol": math.nan}, "verify_rtol")])
def test_bad_input(kw, msg):
    with pytest.raises(InputError, match=msg):
        rftbench.optimal_forcing(16, 16, 6, work=1e-4, norm_constraint=False, **kw)


@pytest.fixture(scope="module")
def quarter():
    return {n: rftbench.optimal_forcing(n, n, 6, work=W_QUARTER, norm_constraint=False, verify_n=256)
            for n in (16, 24)}


def test_unresolved_grid_is_not_labelled_optimal(quarter):
    """N = K = 16: IPOPT converges (Solve_Succeeded) but the optimum is the grid's, not the
    model's -- status ``failed`` with the numbers kept; N = K = 24 resolves it."""
    r = quarter[16]
    s = r.steps[-1]
    assert s["solver_status"].startswith("Newton_KKT_Converged; rejected: time-stepper differs")
    assert r.status is Status.FAILED and not r.success and "not an optimum of the model" in r.message
    assert s["verified_relative_difference"] > 1e-3 and math.isfinite(r.mean_speed)
    g = quarter[24]
    assert g.status is Status.SUCCESS, g.message
    assert g.steps[-1]["verification"] == "agrees"
    assert g.work_per_period == pytest.approx(W_QUARTER, rel=1e-8)
    assert g.steps[-1]["verified_relative_difference"] <= 1e-3


def _planted(n, fine_off=0.0, rate=1.5):
    """A planted ladder result at N = K = n: the speed converges like exp(-(n - 16)/rate)
    departures (spectrally); the finest grid's time-stepper is ``fine_off`` departures off."""
    steps = []
    for A in (0.25, 0.5, 1.0):
        ul, dep = -1e-3 * A ** 2, 1e-3 * A ** 4
        u = ul + dep + dep * math.exp(-(n - 16) / rate)
        ts = u + fine_off * dep * (n == 32)
        steps.append({"amplitude": A, "status": "success", "solver_status": "Solve_Succeeded", "mean_speed": u,
                      "linear_mean_speed": ul, "verified_mean_speed_extrapolated": ts, "verification": "agrees",
                      "work_per_period": cn.W_TARGET[False] * A ** 2,
                      "mean_power": cn.W_TARGET[False] * A ** 2, "a": [0.1 * A] * 6, "b": [0.1 * A] * 6})
    return {"status": "success", "message": "planted", "amplitude": 1.0, "steps": steps,
            "work_per_period": cn.W_TARGET[False], "linear_a": [0.1] * 6, "linear_b": [0.1] * 6}


@pytest.mark.parametrize("fine_off, rate, passes, converged", [(2e-4, 1.5, True, True), (5e-3, 1.5, False, True),
                                                               (2e-4, 3.0, True, False)])
def test_work_section_checks_and_render(tmp_path, monkeypatch, fine_off, rate, passes, converged):
    ctx = ReportContext(out=tmp_path, quick=False)
    monkeypatch.setattr(cn, "SWEEPS", ())
    monkeypatch.setattr(ctx, "compute", lambda command, p: (_planted(p["n"], fine_off, rate), None))
    w = cn.compute_work_optimum(ctx)
    ver = [m for m in ctx.matrix if m["subject"].endswith("vs method_a")]
    assert len(ver) == 3 and all(m["passed"] is passes for m in ver)
    lad = [m for m in ctx.matrix if "second-finest" in m["check"]]
    assert len(lad) == 3 and all(m["passed"] is converged for m in lad)
    # in units of the finest grid's departure dep (1 + exp(-16 / rate))
    assert lad[-1]["value"] == pytest.approx((math.exp(-12 / rate) - math.exp(-16 / rate))
                                             / (1 + math.exp(-16 / rate)), rel=1e-9)
    assert [m["passed"] for m in ctx.matrix if "W = W*" in m["check"]] == [True]
    md = render_work_optimum(ctx, w)
    assert md.count("\n| 32 | success | ") == 3 and "Work-constrained optimum" in md
    assert (tmp_path / "figures" / "nonlinear_optimum_work.png").stat().st_size > 0


def test_builtin_sweep_specs():
    from rftbench.sweep import load_spec

    for name in cn.SWEEPS:
        s = load_spec(name)
        assert s.command == "optimize" and s.size == 4
        assert s.fixed["n"] == s.fixed["intervals"] == 32


def test_cli_json_reports_the_unresolved_optimum_as_failed(capsys):
    """``rftbench optimize ... --json`` on the unresolved grid: status ``failed`` with the
    reason, the step's verification ``disagrees``; ``--strict`` makes it exit 1."""
    import json

    from rftbench.cli import main

    argv = ["optimize", "--n", "16", "--intervals", "16", "--no-norm-constraint", "--work", repr(W_QUARTER),
            "--verify-n", "256", "--json", "--strict"]
    assert main(argv) == 1
    d = json.loads(capsys.readouterr().out)
    assert d["status"] == "failed" and d["success"] is False
    assert "not an optimum of the model" in d["message"] and "refine n and intervals" in d["message"]
    assert d["steps"][-1]["verification"] == "disagrees" and d["verify_rtol"] == 1e-3
