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
            "linear_mean_speed": U_lin, "work_per_period": 0.04 * A ** 2, "mean_power": 0.04 * A ** 2, "linear_work": 0.04 * A ** 2,
            "nonlinear_speed_of_linear_optimum": U * 0.999, "coefficient_overlap_modulo_shift": 0.99,
            "verified_mean_speed": U, "verified_mean_speed_extrapolated": U * (1 + rd),
            "verified_relative_difference": rd, "verification": verification, "verify_rtol": 1e-3}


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


def test_the_verification_row_is_never_looser_than_the_api():
    """One rule: a row passes only if the step also meets the API's verify_rtol.  Planted: the
    departure d = 0.12 at A = 2, so 0.1 d = 0.012 alone would pass rd = 3.1e-3; the API's 1e-3
    fails it.  rd = 5e-4 passes both; at A = 0.5 (d = 0.0075, 0.1 d = 7.5e-4 < 1e-3) the
    departure decides: rd = 9e-4 fails."""
    steps = [_step(0.5, rd=9e-4), _step(1.0, rd=5e-4), _step(2.0, "failed", "disagrees", 3.1e-3)]
    res = {"steps": steps, "amplitude": 2.0, "status": "failed", "solver_status": "Solve_Succeeded",
           "message": MSG}
    ctx = _Ctx()
    _checks(ctx, res, None, "lbl")
    ver = {r[1].split(":")[0]: r for r in ctx.rows if "U_ts" in r[1]}
    assert ver["lbl, A = 2"][3] is False and "verify_rtol 0.001" in ver["lbl, A = 2"][4]
    assert ver["lbl, A = 1"][3] is True
    assert ver["lbl, A = 0.5"][3] is False


def _wstep(A, U, U_lin, ts, verification="agrees", status="success"):
    return {"amplitude": A, "status": status, "mean_speed": U, "linear_mean_speed": U_lin,
            "verified_mean_speed_extrapolated": ts, "verification": verification,
            "work_per_period": 1.6e-3, "mean_power": 1.6e-3}   # omega = 2 pi: T = 1


def test_work_ladder_rows_on_planted_grids():
    """The work-constrained ladder's rows (``_work_checks``): the verification in units of the
    departure |U_opt - U_lin| (planted 1e-2) and the API's verdict; the grid change falling and
    below DEPARTURE_FRACTION at the second-finest grid."""
    from rftbench.report.compute.nlopt import DEPARTURE_FRACTION, _work_checks, ladder_table

    U_lin, U = -0.10, -0.09                      # departure 1e-2
    fine = lambda ts, v="agrees": {"status": "success", "message": "m",
                                   "steps": [_wstep(1.98, U, U_lin, ts, v)]}
    grid = lambda dU: {"status": "success", "message": "m",
                       "steps": [_wstep(1.98, U + dU, U_lin, U + dU)]}
    for ts, verdict, passes in ((U + 5e-6, "agrees", True),       # 5e-4 of the departure
                                (U + 2e-5, "agrees", False),      # 2e-3 > DEPARTURE_FRACTION
                                (U + 5e-6, "disagrees", False)):  # the API's verdict decides too
        results = {20: grid(8e-5), 24: grid(6e-6), 28: fine(ts, verdict)}
        ctx = _Ctx()
        _work_checks(ctx, results, ladder_table(results), 1.6e-3)
        row = [r for r in ctx.rows if "|U_ts - U_opt| / |U_opt - U_lin|" in r[1]]
        assert len(row) == 1 and row[0][3] is passes, (ts, verdict, row)
        assert abs(row[0][2] - abs(ts - U) / 1e-2) < 1e-12
        lad = [r for r in ctx.rows if "second-finest N = 24" in r[1]][0]
        assert lad[3] is True and abs(lad[2] - 6e-4) < 1e-12 and 6e-4 <= DEPARTURE_FRACTION
    # a grid change that does not fall fails the ladder row
    results = {20: grid(5e-6), 24: grid(6e-6), 28: fine(U + 5e-6)}
    ctx = _Ctx()
    _work_checks(ctx, results, ladder_table(results), 1.6e-3)
    assert [r for r in ctx.rows if "second-finest" in r[1]][0][3] is False


def test_the_rows_state_the_recorded_verification_window():
    """The window is the one the API recorded (``verify_window``), [2, 4] for older records."""
    from rftbench.report.compute.nlopt import window_text

    steps = [_step(0.5), dict(_step(1.0), verify_window=[1.0, 2.0])]
    assert window_text(steps) == "[1, 2]" and window_text(steps[:1]) == "[2, 4]"
    ctx = _Ctx()
    _checks(ctx, {"steps": steps[1:], "amplitude": 1.0, "status": "success",
                  "solver_status": "Solve_Succeeded", "message": "m"}, None, "lbl")
    assert any("window [1, 2]" in r[4] for r in ctx.rows if "U_ts" in r[1])


def test_solver_cross_check_row():
    """The IPOPT cross-check: passes when every step converged in both runs and the speeds agree
    to SOLVER_RTOL; a step missing (or failed) in the IPOPT run, or a larger difference, fails
    the row; the value is the largest relative difference."""
    from rftbench.report.compute.nlopt import SOLVER_RTOL, _solver_check

    run = {"steps": [dict(_step(A), solver="reduced", iterations=3) for A in (0.25, 0.5, 1.0)]}

    def alt(scale, drop=False):
        st = [dict(_step(A), iterations=7) for A in (0.25, 0.5, 1.0)]
        st[-1]["mean_speed"] *= 1 + scale
        return {"steps": st[:-1] if drop else st}

    for a, passed in ((alt(0.5 * SOLVER_RTOL), True), (alt(2 * SOLVER_RTOL), False),
                      (alt(0.0, drop=True), False)):
        ctx = _Ctx()
        sv = _solver_check(ctx, run, a, "norm, N = 16, K = 16")
        (row,) = ctx.rows
        assert row[3] is passed, (row, a)
        assert sv["iterations"] == [3 * sv["both"], 7 * sv["both"]] and sv["solvers"] == ["reduced"]
    assert sv["both"] == 2 and sv["steps"] == 3
    ctx = _Ctx()
    sv = _solver_check(ctx, run, alt(0.5 * SOLVER_RTOL), "x")
    assert abs(sv["worst"] - 0.5 * SOLVER_RTOL / (1 + 0.5 * SOLVER_RTOL)) <= 1e-15


def test_coarse_grid_steps_left_out_are_shown_with_the_reason():
    """The full report's fine continuation against the coarse reference grid: a coarse step whose
    verification failed (planted 3.1e-3 > verify_rtol) keeps its change in the table, marked, and
    is named with its measured difference in the resolution check and in the text; a step the
    coarse continuation did not run is named as such."""
    from rftbench.report.render.nlopt import _coarse_text

    fine = [_step(A, rd=1e-6) for A in (0.5, 1.0, 2.0, 3.0)]
    coarse = [_step(0.5), _step(1.0), _step(2.0, "failed", "disagrees", 3.1e-3),
              {"status": "failed", "not_run": True,
               "message": "the N = 16, K = 16 continuation ends at A = 2"}]
    ctx = _Ctx()
    _checks(ctx, {"steps": fine, "amplitude": 3.0, "status": "success", "solver_status": "x",
                  "message": "m"}, {"n": 16, "intervals": 16, "steps": coarse}, "lbl")
    (res_row,) = [r for r in ctx.rows if "relative change of U_opt vs N = 16" in r[1]]
    assert "the 2 amplitudes" in res_row[4]
    assert "A = 2: failed: its time-stepper differs by 0.0031 relative (> verify_rtol 0.001)" in res_row[4]
    assert "A = 3: not run (the N = 16, K = 16 continuation ends at A = 2)" in res_row[4]
    cell = _row(fine[2], coarse[2]).split("|")[-2].strip()
    assert cell.endswith("(coarse step failed)") and cell[0].isdigit()      # the change is shown
    assert _row(fine[3], coarse[3]).split("|")[-2].strip() == "(coarse step not run)"
    assert _row(fine[1], coarse[1]).split("|")[-2].strip()[0].isdigit()
    text = _coarse_text({"steps": fine}, coarse, [(32, 32), (16, 16)])
    assert "N = 16, K = 16" in text and "0.0031" in text and "not run" in text
    assert _coarse_text({"steps": fine[:2]}, coarse[:2], [(32, 32), (16, 16)]) == ""


def test_sweep_rows_check_the_verification_against_the_departure():
    """A built-in sweep's rows (planted results for each of its points): the time-stepper within
    DEPARTURE_FRACTION of |U_opt - U_lin| at every point passes; one point at twice that fails."""
    from rftbench.report.compute.nlopt import DEPARTURE_FRACTION, _sweep_rows

    class Sweep(_Ctx):
        def __init__(self, off):
            super().__init__()
            self.off = off

        def compute(self, command, params):
            U_lin, U = -0.01, -0.0099                              # departure 1e-4
            ts = U + self.off(params) * 1e-4
            step = {"linear_mean_speed": U_lin, "linear_work": 1e-3, "a": [0.1, 0.2],
                    "b": [0.2, -0.1], "verified_mean_speed_extrapolated": ts}
            return {"status": "success", "message": "m", "mean_speed": U, "work_per_period": 1e-3,
                    "amplitude": 1.0, "steps": [step], "linear_a": [0.1, 0.2],
                    "linear_b": [0.2, -0.1], "gamma": params.get("gamma", 1.0)}, None

    good = Sweep(lambda p: 0.5 * DEPARTURE_FRACTION)
    sw = _sweep_rows(good, "nlopt_gamma")
    (row,) = [r for r in good.rows if "|U_ts - U_opt| / |U_opt - U_lin|" in r[1]]
    assert row[3] is True and abs(row[2] - 0.5 * DEPARTURE_FRACTION) < 1e-12 and sw["n"] == 32
    bad = Sweep(lambda p: 2 * DEPARTURE_FRACTION if p["gamma"] == 2.0 else 0.0)
    _sweep_rows(bad, "nlopt_gamma")
    (row,) = [r for r in bad.rows if "|U_ts - U_opt| / |U_opt - U_lin|" in r[1]]
    assert row[3] is False and "gamma = 2: 0.002" in row[4]


def test_sweep_strokes_are_aligned_modulo_time_shift_and_scale():
    """The strokes of a sweep's figure: a point that is another point's forcing shifted in time
    by more than half a period (a sign flip included) and scaled is drawn on top of it."""
    import numpy as np

    from rftbench.optimize import time_shift
    from rftbench.report.render.nlopt import _stroke

    c = np.random.default_rng(0).standard_normal(12)
    q1 = {"a": c[:6], "b": c[6:], "linear_a": c[:6], "linear_b": c[6:]}
    c2 = 3.0 * time_shift(c, np.pi + 0.4)
    q2 = {"a": c2[:6], "b": c2[6:], "linear_a": -c2[:6], "linear_b": -c2[6:]}
    ref = _stroke(q1)
    assert np.allclose(ref, c / np.linalg.norm(c), atol=1e-12)
    assert np.allclose(_stroke(q2, ref), ref, atol=1e-12)
    assert not np.allclose(_stroke(q2), ref, atol=1e-3)       # its own (flipped) linear optimum


def test_paper_sizes_checks_on_planted_points():
    """The work-constrained optimum at k_max = 10, m_max = 3 (``_paper_sizes``, planted points):
    the finest grid's verification and grid change in units of the departure, and the
    time-stepper reproducing the m_max = 3 gain; each fails when planted wrong."""
    from rftbench.report.compute import nlopt as cn
    from rftbench.report.render.nlopt import _paper_sizes_text

    def ctx(ts_off=1e-8, ts_gain=1.3e-6, n48_off=0.0):
        class C(_Ctx):
            def compute(self, command, p):
                n, m = p["n"], p["m_max"]
                U = -7.1e-3 - (1.3e-6 if m == 3 else 0) + (4e-4 if n < 48 else 0) + (n48_off if n == 48 else 0)
                ts = -7.1e-3 - (ts_gain if m == 3 else 0) + (ts_off if n == 64 else 0)
                st = "success" if n >= 48 else "failed"
                step = {"status": st, "return_status": "Newton_KKT_Converged", "mean_speed": U,
                        "verification": "agrees" if st == "success" else "disagrees",
                        "linear_mean_speed": -7.3e-3, "verified_mean_speed_extrapolated": ts,
                        "harmonic_share": [1.0, 1e-6, 3.7e-3][:m]}
                return {"status": st, "message": "not resolved" if st == "failed" else "ok",
                        "mean_speed": U, "amplitude": 5.56, "iterations": 4, "wall_time_s": 9.0,
                        "steps": [step]}, None
        c = C()
        return c, cn._paper_sizes(c)

    def verdict(c, fragment):
        (row,) = [r for r in c.rows if fragment in r[1]]
        return row[3]

    c, ps = ctx()
    assert all(r[3] for r in c.rows) and len(c.rows) == 4, c.rows
    md = "\n".join(_paper_sizes_text(ps, 1.6e-3))
    assert "| 32 | 1 | failed |" in md and "N = K = 32, m_max = 1: **failed** — not resolved" in md
    assert "1, 1e-06, 0.0037" in md
    assert verdict(ctx(ts_off=5e-7)[0], "|U_ts - U_opt|") is False   # 2.5e-3 of the departure
    assert verdict(ctx(n48_off=5e-7)[0], "|U_48 - U_64|") is False
    assert verdict(ctx(ts_gain=2e-6)[0], "the gain of m_max = 3") is False   # 54 % off
    c = ctx(n48_off=0.0)[0]
    c.rows.clear()
    real = c.compute
    c.compute = lambda command, p: ((dict(real(command, p)[0], status="failed", message="solver failed"), None)
                                    if p["n"] == 48 and p["m_max"] == 1 else real(command, p))
    cn._paper_sizes(c)
    assert verdict(c, "the gain of m_max = 3") is False       # not computable: a failed row
