"""The sweep runner ``optimize`` (rftbench/sweep/runners.py -> rftbench.api.optimal_forcing)
and the report section built on it (rftbench/report/compute/nlopt.py, render/nlopt.py).  One small continuation (N = 12, K = 8, k_max = 4,
A = 0.25, 0.5; time-stepper at N = 32, 16) shared by the tests, and one work-constrained
continuation without verification: ~10 s."""
from __future__ import annotations

import numpy as np
import pytest

from rftbench.api import _continuation_steps
from rftbench.linear.theory import LinearPeriodicSolution
from rftbench.model import eigenmode_forcing
from rftbench.report.build import ReportContext
from rftbench.report.contents import section_markdown
from rftbench.sweep import run_point

SMALL = {"n": 12, "intervals": 8, "k_max": 4, "amplitude": 0.5, "verify_n": 32}


@pytest.fixture(scope="module")
def small():
    rec = run_point("optimize", SMALL)
    assert rec.ok, rec.result.get("message")
    return rec


def test_continuation_steps():
    assert _continuation_steps(2.0, 0.25, 2.0) == [0.25, 0.5, 1.0, 2.0]
    assert _continuation_steps(1.5, 0.25, 2.0) == [0.25, 0.5, 1.0, 1.5]
    assert _continuation_steps(0.1, 0.25, 2.0) == [0.1]


def test_runner_outputs_and_linear_prediction(small):
    r, arr = small.result, small.arrays
    assert r["status"] in ("success", "acceptable") and r["success"] is True
    assert r["solver_status"] == "Newton_KKT_Converged"      # the default solver, reduced
    assert [s["amplitude"] for s in r["steps"]] == [0.25, 0.5]
    assert r["counters"]["iterations"] == sum(s["iterations"] for s in r["steps"])
    for s in r["steps"]:
        A = s["amplitude"]
        # the linear optimum scaled to A, by the direct Chebyshev BVP (not the modal form the
        # runner's A^2 scaling uses)
        scale = A / SMALL["amplitude"]                  # linear_a, linear_b are at the last A
        lin = eigenmode_forcing(np.atleast_2d(r["linear_a"]) * scale,
                                np.atleast_2d(r["linear_b"]) * scale, r["omega"])
        U_direct = LinearPeriodicSolution(lin, r["gamma"]).mean_speed
        assert s["linear_mean_speed"] == pytest.approx(U_direct, rel=1e-10)
        assert np.linalg.norm(s["a"]) == pytest.approx(A, rel=1e-9)       # norm constraint
        # time shifts do not change speed or work: the overlap modulo shift bounds the raw one
        assert abs(s["coefficient_overlap"]) <= s["coefficient_overlap_modulo_shift"] + 1e-12
        assert 1 - 1e-3 <= s["coefficient_overlap_modulo_shift"] <= 1 + 1e-12     # O(A^2) change
        assert s["mean_speed"] <= s["nonlinear_speed_of_linear_optimum"]          # it is an optimum
        assert abs(s["mean_speed"] / s["linear_mean_speed"] - 1) <= 0.02          # small A
        # time-stepper at N = 32, 16 extrapolated: matches (measured 1e-4, 5e-5)
        assert s["verified_relative_difference"] <= 1e-3
    assert np.allclose(arr["a"][-1], r["a"]) and arr["a"].shape == (2, 4)
    assert np.linalg.norm(r["linear_a"]) == pytest.approx(0.5, rel=1e-12)


def test_runner_work_constraint_without_verification():
    """Analogue of eq. ``optimization``: the nonlinear work hits the target at the last step,
    the linear prediction is the work-constrained linear optimum (same work)."""
    W = 1e-3
    r = run_point("optimize", dict(SMALL, amplitude=None, constraint="work", work=W, verify=False)).result
    assert r["success"], r.get("message")
    assert r["work_per_period"] == pytest.approx(W, rel=1e-8)
    assert r["linear_work"] == pytest.approx(W, rel=1e-8)
    assert r["verified_mean_speed"] is None and r["verified_mean_speed_extrapolated"] is None


@pytest.mark.parametrize("params, msg", [({"constraint": "work"}, "needs work"),
                                         ({"work": 0.01}, "takes no work"),
                                         ({"constraint": "work", "work": 0.01}, "give no amplitude")])
def test_runner_rejects_inconsistent_constraints(params, msg):
    with pytest.raises(ValueError, match=msg):
        run_point("optimize", dict(SMALL, **params))


def test_section_renders_table_figure_and_checks(small, tmp_path, monkeypatch):
    """The section on the runner's result (the same result stands for both resolutions)."""
    ctx = ReportContext(out=tmp_path, quick=True)
    monkeypatch.setattr(ctx, "compute", lambda command, params: (small.result, small.arrays))
    md = section_markdown("nonlinear_optimum", ctx)
    assert md.count("\n| 0.25 | success") + md.count("\n| 0.25 | acceptable") >= 1
    assert (tmp_path / "figures" / "nonlinear_optimum.png").stat().st_size > 0
    assert (tmp_path / "data" / "nonlinear_optimum.json").exists()
    names = [m["check"] for m in ctx.matrix]
    assert any("exponent" in c for c in names) and any("U_ts" in c for c in names)
    # the work-constrained part of the section sees the same (norm) result: its checks are
    # tested on planted data in test_nlopt_work.py
    failed = [m for m in ctx.matrix if not m["passed"] and "exponent" not in m["check"]
              and "(work)" not in m["subject"]]
    assert not failed, failed
