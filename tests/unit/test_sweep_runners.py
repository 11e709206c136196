"""Runners wired by lazy import: a missing command module or an unsupported extension
parameter fails only the points concerned, with a one-line message; bad runner output is a
stored error, not a crashed sweep."""
from __future__ import annotations

import sys
import types

import pytest

from rftbench.sweep import register_runner, run_point, run_sweep
from rftbench.sweep.runners import RUNNERS, Param

from test_sweep_support import fixed_version  # noqa: F401

#: The source tree may be edited while tests run (shared checkouts): pin the code version so a
#: re-run in the same test never sees its own records as stale.
pytestmark = pytest.mark.usefixtures("fixed_version")


def _fake_simulate(case, method, n, t_end=None, window=None, rtol=None, dt=None,
                   samples_per_period=50):
    return {"status": 0, "mean_speed": 0.01 * n, "case": case, "window": window,
            "counters": {"steps": 3 * n}}, {"t": [0.0, 1.0]}


@pytest.fixture
def fake_simulate(monkeypatch):
    mod = types.ModuleType("rftbench.commands.simulate")
    mod.simulate_result = _fake_simulate
    monkeypatch.setitem(sys.modules, "rftbench.commands.simulate", mod)
    return mod


def test_simulate_runner_forwards_params_and_arrays(fake_simulate):
    rec = run_point("simulate", {"case": "6", "method": "m", "n": 8, "window": [5, 10]})
    assert rec.ok and rec.result["mean_speed"] == 0.08
    assert rec.result["window"] == [5.0, 10.0] and rec.result["counters"] == {"steps": 24}
    assert list(rec.arrays["t"]) == [0.0, 1.0]


def test_amplitude_needs_support_from_the_command(fake_simulate):
    spec = {"command": "simulate", "fixed": {"case": "6", "method": "m", "n": 8},
            "axes": {"amplitude": [0.5, 1.0]}}
    half, one = run_sweep(spec, store=None, jobs=1)
    assert one.ok  # the default amplitude is not forwarded
    assert half.status == "error"
    assert "does not support 'amplitude' yet" in half.message and "\n" not in half.message

    def with_amplitude(case, method, n, amplitude=1.0, **kw):
        return {"status": 0, "mean_speed": amplitude ** 2}

    fake_simulate.simulate_result = with_amplitude
    half, one = run_sweep(spec, store=None, jobs=1)
    assert half.ok and half.result["mean_speed"] == 0.25 and one.result["mean_speed"] == 1.0


def test_missing_command_module_fails_only_its_points(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "rftbench.commands.periodic", None)  # import fails
    rec = run_point("periodic", {"case": "6", "n": 8, "intervals": 4, "degree": 3},
                    tmp_path / "s")
    assert rec.status == "error"
    assert "rftbench.commands.periodic is not available" in rec.message
    assert run_point("_selftest", {"x": 1.0}, tmp_path / "s").ok  # the store works on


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


def test_periodic_status_words_and_counters(monkeypatch):
    """``converged`` is success, ``failed`` a failed solve; top-level iterations are counters."""
    mod = types.ModuleType("rftbench.commands.periodic")

    def periodic_result(case, n, intervals, degree, scheme="radau", solver="newton",
                        amplitude=1.0, max_iter=50):
        return {"status": "converged" if max_iter > 5 else "failed", "iterations": max_iter,
                "amplitude": amplitude, "solver": solver}, None

    mod.periodic_result = periodic_result
    monkeypatch.setitem(sys.modules, "rftbench.commands.periodic", mod)
    spec = {"command": "periodic", "fixed": {"case": "6", "n": 8, "intervals": 4, "degree": 3,
                                             "amplitude": 0.5},
            "axes": {"max_iter": [3, 30]}}
    low, high = run_sweep(spec, store=None, jobs=1)
    assert (low.status, high.status) == ("failed", "ok")
    assert low.result["status"] == "failed" and low.message == "status 'failed'"
    assert high.result["status"] == "converged"  # the runner's own status is kept
    assert high.result["counters"] == {"iterations": 30}
    assert high.result["amplitude"] == 0.5 and high.result["solver"] == "newton"
