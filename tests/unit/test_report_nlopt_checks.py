"""The nonlinear-optimum section's checks and table on planted continuations: a step that IPOPT
solved but whose time-stepper verification disagrees (status 'failed' by rftbench.api's rule)
keeps its numbers and its verification row, and the run's check names why it failed; a step
IPOPT did not finish has no numbers and no rows."""
from __future__ import annotations

from rftbench.report.compute.nlopt import _checks
from rftbench.report.render.nlopt import _row


class _Ctx:
    def __init__(self):
        self.rows = []

    def check(self, subject, name, value, passed, detail):
        self.rows.append((subject, name, value, bool(passed), detail))


def _step(A, status="success", verification="agrees", rd=1e-5):
    U_lin = -0.025 * A ** 2
    U = U_lin * (1 - 0.03 * A ** 2)
    return {"amplitude": A, "status": status, "iterations": 5, "mean_speed": U,
            "linear_mean_speed": U_lin, "work_per_period": 0.04 * A ** 2, "linear_work": 0.04 * A ** 2,
            "nonlinear_speed_of_linear_optimum": U * 0.999, "coefficient_overlap_modulo_shift": 0.99,
            "verified_mean_speed": U, "verified_mean_speed_extrapolated": U * (1 + rd),
            "verified_relative_difference": rd, "verification": verification}


MSG = "not an optimum of the model: at A = 2 the time-stepper speed differs by 0.0031 relative"


def test_a_disagreeing_step_keeps_its_rows_and_the_reason():
    steps = [_step(0.5), _step(1.0), _step(2.0, "failed", "disagrees", 3.1e-3)]
    res = {"steps": steps, "amplitude": 2.0, "status": "failed", "solver_status": "Solve_Succeeded",
           "message": MSG}
    ctx = _Ctx()
    _checks(ctx, res, None, "norm, N = 16, K = 16")
    run = [r for r in ctx.rows if "converged and verified" in r[1]]
    assert len(run) == 1 and run[0][3] is False and MSG in run[0][4]
    ver = [r for r in ctx.rows if r[1].startswith("norm, N = 16, K = 16, A = 2:") and "U_ts" in r[1]]
    assert len(ver) == 1 and ver[0][2] == 3.1e-3
    cells = [c.strip() for c in _row(steps[-1]).split("|")]
    assert cells[2] == "failed" and cells[4] != "—" and float(cells[4]) < 0   # U_nonlin shown


def test_a_step_ipopt_did_not_finish_has_no_rows_and_no_numbers():
    bad = dict(_step(2.0, "failed", "not run"), verification="not run",
               verified_relative_difference=None)
    steps = [_step(0.5), _step(1.0), bad]
    res = {"steps": steps, "amplitude": 2.0, "status": "failed",
           "solver_status": "Maximum_Iterations_Exceeded", "message": "continuation failed"}
    ctx = _Ctx()
    _checks(ctx, res, None, "lbl")
    assert not [r for r in ctx.rows if r[1].startswith("lbl, A = 2:")]
    assert _row(bad).split("|")[4].strip() == "—"
    # a passing run: no reason appended
    ok_res = {"steps": steps[:2], "amplitude": 1.0, "status": "success",
              "solver_status": "Solve_Succeeded", "message": "fine"}
    ctx = _Ctx()
    _checks(ctx, ok_res, None, "lbl")
    run = [r for r in ctx.rows if "converged and verified" in r[1]][0]
    assert run[3] is True and "here:" not in run[4]
