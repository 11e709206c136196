"""``rftbench simulate`` / ``rftbench methods`` and :func:`rftbench.api.simulate`."""
from __future__ import annotations

import json

import numpy as np
import pytest

from rftbench.cli import main
from rftbench.api import output_times, simulate
from rftbench.formulations import FORMULATIONS, Formulation, SolverFailure

REQUIRED = ["case", "method", "n", "t_end", "status", "message", "x0_final", "end_to_end_final",
            "elastic_energy_final", "displacement_window", "predicted_displacement_window",
            "inextensibility_error_max", "wall_time_s", "steps", "rhs_evals", "jac_evals",
            "lu_factorizations"]


def _run(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def test_simulate_json_has_required_keys(capsys):
    rc, out, err = _run(capsys, "simulate", "wave", "--n", "8", "--json")
    assert rc == 0, err
    res = json.loads(out)
    for key in REQUIRED:
        assert key in res, key
    assert res["status"] == "success" and res["success"] is True
    assert res["method"] == "method_a" and res["n"] == 8
    assert res["t_end"] == pytest.approx(0.17)
    assert res["inextensibility_error_max"] < 1e-12
    assert res["steps"] > 0 and res["rhs_evals"] >= res["steps"]


def test_simulate_human_output_and_window(capsys):
    rc, out, err = _run(capsys, "simulate", "6", "--n", "8", "--t-end", "1", "--window",
                        "0.5", "1", "--rtol", "1e-6")
    assert rc == 0, err
    assert "x0(T2) - x0(T1)" in out and "eq. swim_speed1" in out and "None" not in out


def test_simulate_result_arrays_and_window():
    r = simulate("6", "method_a", 8, t_end=1.0, window=(0.5, 1.0), rtol=1e-6, trajectory=True)
    res, arr = r.to_dict(), r.arrays
    assert set(["t", "X", "kappa", "s_kappa"]) <= set(arr)
    assert arr["X"].shape == (arr["t"].size, 9, 2)
    assert arr["kappa"].shape == (arr["t"].size, arr["s_kappa"].size)
    assert res["displacement_window"] == pytest.approx(arr["X"][-1, 0, 0] - arr["X"][
        np.argmin(np.abs(arr["t"] - 0.5)), 0, 0])
    json.dumps(res)


def test_output_times_uniform_and_window_inserted():
    t = output_times(10.0, 1.0, 50, (5.0, 10.0))
    assert t.size == 501 and np.allclose(np.diff(t), 0.02)
    t2 = output_times(1.0, 1.0, 50, (0.333, 1.0))
    assert np.any(np.isclose(t2, 0.333))


@pytest.mark.parametrize("argv, fragment", [
    (["simulate", "nosuchcase"], "unknown case"),
    (["simulate", "wave", "--method", "nosuch"], "unknown method"),
    (["simulate", "wave", "--n", "2"], "N must be"),
    (["simulate", "wave", "--t-end", "-1"], "t_end"),
    (["simulate", "wave", "--t-end", "nan"], "t_end"),
    (["simulate", "wave", "--rtol", "0"], "rtol"),
    (["simulate", "wave", "--rtol", "inf"], "rtol"),
    (["simulate", "wave", "--method", "method_b", "--rtol", "1e-6", "--dt", "1e-3"], "rtol"),
    (["simulate", "6", "--t-end", "1", "--window", "0.5", "2"], "window"),
    (["simulate", "6", "--t-end", "1", "--window", "-0.5", "0.5"], "window"),
])
def test_bad_input_exits_2_with_one_line(capsys, argv, fragment):
    rc, out, err = _run(capsys, *argv)
    assert rc == 2
    assert err.count("\n") == 1 and err.startswith("rftbench: error:")
    assert fragment in err
    assert "Traceback" not in err


def test_save_writes_atomically(tmp_path, capsys):
    path = tmp_path / "run.npz"
    rc, out, err = _run(capsys, "simulate", "wave", "--n", "8", "--save", str(path), "--json")
    assert rc == 0, err
    with np.load(path) as d:
        assert {"t", "X", "kappa", "s_kappa", "result_json"} <= set(d.files)
        meta = json.loads(str(d["result_json"]))
        assert meta["n"] == 8
    assert [p.name for p in tmp_path.iterdir()] == ["run.npz"]     # no temp file left


def test_save_into_missing_directory_is_usage_error(tmp_path, capsys):
    rc, out, err = _run(capsys, "simulate", "wave", "--n", "8", "--save",
                        str(tmp_path / "nodir" / "x.npz"))
    assert rc == 2 and "does not exist" in err and err.count("\n") == 1


def test_methods_lists_registry(capsys):
    rc, out, err = _run(capsys, "methods", "--json")
    assert rc == 0
    rows = json.loads(out)["methods"]
    assert [r["name"] for r in rows] == list(FORMULATIONS)
    for r in rows:
        assert "space_order" in r and "time_order" in r and "step_modes" in r
    rc, out, err = _run(capsys, "methods")
    assert "method_a_printed" in out


class _Failing(Formulation):
    name = "failing_test_method"
    description = "raises SolverFailure after one sample"
    paper_ref = "-"
    space_order = 1.0
    step_modes = frozenset({"rtol"})
    default_mode = "rtol"

    def _solve_impl(self, shape, t0, t_end, t_eval, dt, rtol, atol, progress):
        from rftbench.formulations import RawSolution

        n = self.n
        X = shape.positions(np.linspace(0, 1, n + 1))[None]
        err = SolverFailure("synthetic failure at t=0")
        err.partial = RawSolution(t_eval[:1], X, np.zeros((1, n + 1)), np.linspace(0, 1, n + 1))
        raise err


def test_solver_failure_is_data_exit_0(monkeypatch, capsys):
    monkeypatch.setitem(FORMULATIONS, _Failing.name, _Failing)
    rc, out, err = _run(capsys, "simulate", "6", "--method", _Failing.name, "--n", "8",
                        "--t-end", "1", "--json")
    assert rc == 0
    res = json.loads(out)
    assert res["status"] == "failed" and res["success"] is False
    assert "synthetic failure" in res["message"] and res["solver_status"] == -1
    assert res["displacement_window"] is None and res["x0_final"] == [0.0, 0.0]


def test_method_may_be_an_unregistered_class():
    r = simulate("6", _Failing, 8, t_end=1.0)
    assert r.status == "failed" and not r.success and r.method == _Failing.name
    assert _Failing.name not in FORMULATIONS
