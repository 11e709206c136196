"""CLI: `rftbench linear`, `rftbench cases` and the one-line error convention."""
import json
import subprocess
import sys

import pytest

from rftbench.cli import main


def test_linear_json(capsys):
    assert main(["linear", "6", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    for key in ("case", "k_max", "mean_speed", "work", "truncation_error", "mean_speed_converged"):
        assert key in d
    assert d["case"] == "6" and d["k_max"] == 12
    assert d["mean_speed"] < 0 < d["work"]


def test_linear_human_and_cases(capsys):
    assert main(["linear", "3", "--k-max", "20"]) == 0
    assert "mean speed" in capsys.readouterr().out
    assert main(["cases", "--json"]) == 0
    names = [c["name"] for c in json.loads(capsys.readouterr().out)["cases"]]
    assert names[:9] == [str(i) for i in range(1, 10)]


@pytest.mark.parametrize("argv,needle", [
    (["linear", "nope"], "unknown case"),
    (["linear", "6", "--k-max", "0"], "k_max must be >= 1"),
    (["linear", "6", "--k-max", "abc"], "k_max must be an integer"),
    (["linear", "6", "--k-max", "5000"], "k_max must be <= 2000"),
    (["frobnicate"], "invalid choice"),
    ([], "required"),
])
def test_bad_input_is_one_line_exit_2(argv, needle, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("rftbench: error:") and needle in err


def test_module_entry_point_no_traceback():
    r = subprocess.run([sys.executable, "-m", "rftbench", "linear", "nope"], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr and r.stderr.count("\n") == 1
