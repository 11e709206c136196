"""``rftbench optimize-linear``: JSON contract, human output, exit code 2 on bad input."""
import json
import math
import subprocess
import sys

import pytest

from rftbench.cli import main
from rftbench.linear.optimize import max_work_under_norms, norm_constrained_closed_form

KEYS = {"status", "feasible", "mean_speed", "work", "a", "b", "starts", "max_work_under_norms",
        "closed_form_mean_speed", "dual_bound", "m_max", "k_max", "seed"}


def run_json(capsys, *args):
    rc = main(["optimize-linear", *args, "--json"])
    out, err = capsys.readouterr()
    assert rc == 0 and err == ""
    lines = out.strip().splitlines()
    assert len(lines) == 1                     # one JSON object
    return json.loads(lines[0])


def test_json_norm_only(capsys):
    r = run_json(capsys, "--m-max", "1", "--k-max", "8", "--no-work-constraint",
                 "--starts", "3", "--seed", "4")
    assert KEYS <= set(r)
    assert (r["m_max"], r["k_max"], r["seed"]) == (1, 8, 4)
    assert r["status"] == "success" and r["solver_status"] == "Solve_Succeeded"
    assert r["feasible"] is True
    ref = norm_constrained_closed_form(1, 8).mean_speed
    assert r["closed_form_mean_speed"] == ref
    assert abs(r["mean_speed"] - ref) <= 1e-8 * abs(ref)
    assert len(r["a"]) == 1 and len(r["a"][0]) == 8 and len(r["b"][0]) == 8
    assert len(r["starts"]) == 3
    assert all(s["return_status"] for s in r["starts"])
    assert r["work_target"] is None


def test_json_printed_optimization2_reports_infeasible(capsys):
    r = run_json(capsys, "--starts", "2")           # defaults: m_max=1, k_max=12, W=1
    assert r["feasible"] is False and r["a_priori_feasible"] is False
    assert r["status"] == "failed" and r["solver_status"] == "Infeasible_Problem_Detected"
    assert math.isclose(r["max_work_under_norms"], max_work_under_norms(1, 12), rel_tol=1e-15)
    assert r["closed_form_mean_speed"] is None
    assert r["work"] <= r["max_work_under_norms"] * (1 + 1e-9)


def test_human_output(capsys):
    rc = main(["optimize-linear", "--m-max", "2", "--k-max", "4", "--no-norm-constraint",
               "--starts", "2"])
    out = capsys.readouterr().out
    assert rc == 0
    assert "IPOPT status" in out and "Solve_Succeeded" in out and "closed-form U" in out
    assert not out.lstrip().startswith("{")


@pytest.mark.parametrize("args", [
    ["--m-max", "0"],
    ["--k-max", "0"],
    ["--k-max", "2001"],
    ["--k-max", "two"],
    ["--starts", "0"],
    ["--work", "abc"],
    ["--work", "nan"],
    ["--work", "inf"],
    ["--work", "-1"],
    ["--seed", "-3"],
    ["--no-work-constraint", "--no-norm-constraint"],
    ["--k-max", "101"],                       # beyond the IPOPT size limit
])
def test_bad_input_exits_2_with_one_line(capsys, args):
    rc = main(["optimize-linear", *args])
    out, err = capsys.readouterr()
    assert rc == 2 and out == ""
    assert err.startswith("rftbench: error:") and err.count("\n") == 1


def test_module_entry_point():
    proc = subprocess.run([sys.executable, "-m", "rftbench", "optimize-linear", "--k-max", "4",
                           "--no-work-constraint", "--starts", "1", "--json"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    r = json.loads(proc.stdout)
    assert KEYS <= set(r) and r["feasible"] is True
    proc = subprocess.run([sys.executable, "-m", "rftbench", "optimize-linear", "--m-max", "0"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
