"""Runners call the public API; problem parameters (amplitude, gamma, omega, problem-file
constants) reach the solver and the key hashes the problem's content; bad input is rejected
before anything runs; bad runner output is a stored error, not a crashed sweep."""
from __future__ import annotations

import pytest

from rftbench.api import simulate
from rftbench.sweep import register_runner, run_point, run_sweep
from rftbench.sweep.runners import RUNNERS, Param

from test_sweep_support import fixed_version  # noqa: F401

#: The source tree may be edited while tests run (shared checkouts): pin the code version so a
#: re-run in the same test never sees its own records as stale.
pytestmark = pytest.mark.usefixtures("fixed_version")


def test_simulate_runner_calls_the_api_and_keeps_arrays():
    rec = run_point("simulate", {"case": "6", "n": 8, "t_end": 1.0, "window": [0.5, 1.0],
                                 "rtol": 1e-6})
    direct = simulate("6", "method_a", 8, t_end=1.0, window=(0.5, 1.0), rtol=1e-6)
    assert rec.ok and rec.status == "success"
    assert rec.result["displacement_window"] == direct.displacement_window
    assert rec.result["window"] == [0.5, 1.0] and rec.result["counters"]["steps"] == direct.steps
    assert rec.arrays["X"].shape[1:] == (9, 2)


def test_problem_parameters_reach_the_solver():
    base = run_point("linear", {"case": "6"})
    half = run_point("linear", {"case": "6", "amplitude": 0.5})
    g2 = run_point("linear", {"case": "6", "gamma": 2.0})
    U = base.result["mean_speed_converged"]
    assert half.result["mean_speed_converged"] == pytest.approx(0.25 * U, rel=1e-12)
    assert g2.result["gamma"] == 2.0 and g2.result["mean_speed_converged"] != U
    keys = {base.point_key, half.point_key, g2.point_key}
    assert len(keys) == 3


def test_problem_file_constants_are_sweep_parameters_and_keys_hash_content(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text('[constants]\nq = 1.0\n[forcing]\nkappa0 = "q*cos(2*pi*s)*cos(omega*t) + '
                 'sin(2*pi*s)*sin(omega*t)"\n')
    res = run_sweep({"command": "linear", "fixed": {"case": str(f)},
                     "axes": {"constants.q": [1.0, 2.0]}}, store=tmp_path / "s", jobs=1)
    u1, u2 = (r.result["mean_speed_converged"] for r in res)
    assert all(r.ok for r in res) and u1 != u2
    assert res[0].params["constants.q"] == 1.0
    # editing the file changes the key: the old record is never served for the new content
    again = run_point("linear", {"case": str(f), "constants.q": 1.0}, tmp_path / "s")
    assert again.cached and again.result["mean_speed_converged"] == u1
    f.write_text(f.read_text().replace("sin(2*pi*s)", "0.5*sin(2*pi*s)"))
    edited = run_point("linear", {"case": str(f), "constants.q": 1.0}, tmp_path / "s")
    assert not edited.cached and edited.point_key != again.point_key
    assert edited.result["mean_speed_converged"] != u1


def test_invalid_values_are_rejected_before_running(tmp_path):
    with pytest.raises(ValueError, match="unknown case"):
        run_point("linear", {"case": "nosuch"}, tmp_path / "s")
    with pytest.raises(ValueError, match="constants apply to problem files"):
        run_point("linear", {"case": "6", "constants.q": 1.0}, tmp_path / "s")
    with pytest.raises(ValueError, match="must be > 0"):
        run_point("simulate", {"case": "6", "omega": -1.0}, tmp_path / "s")


def test_unstorable_runner_output_is_an_error_point(tmp_path):
    @register_runner("_test_bad_output", params=(Param("k", "int", 0),), replace=True)
    def bad(p):
        if p["k"] == 0:
            return {"status": 0, "thing": object()}, None
        if p["k"] == 1:
            return ["not", "a", "dict"]
        return {"status": 0}, {"a": [object()]}

    try:
        res = run_sweep({"command": "_test_bad_output", "axes": {"k": [0, 1, 2]}},
                        store=tmp_path / "s", jobs=1)
        assert [r.status for r in res] == ["error"] * 3
        assert "TypeError" in res[0].message and "dict" in res[1].message
        assert "object array" in res[2].message
    finally:
        RUNNERS.pop("_test_bad_output")


def test_runner_status_words_and_counters():
    """A runner's status is normalised to a Status word (0 -> success, other ints -> failed);
    an unknown word is an error point; top-level iterations are counters."""
    @register_runner("_test_status", params=(Param("k", "int", 0),), replace=True)
    def run(p):
        return {"status": [0, 3, "acceptable", "converged"][p["k"]], "iterations": 7}, None

    try:
        res = run_sweep({"command": "_test_status", "axes": {"k": [0, 1, 2, 3]}}, store=None,
                        jobs=1)
        assert [r.status for r in res] == ["success", "failed", "acceptable", "error"]
        assert [r.ok for r in res] == [True, False, True, False]
        assert res[1].message == "status failed" and res[0].result["counters"] == {"iterations": 7}
        assert "unknown status 'converged'" in res[3].message
    finally:
        RUNNERS.pop("_test_status")
