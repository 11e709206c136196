"""``rftbench verify --quick`` on every built-in formulation: the shipped battery
(:func:`rftbench.testing.check_formulation`) passes on all of them, and prints its matrix."""
import json

import pytest

from rftbench.cli import main
from rftbench.formulations import BUILTIN


@pytest.mark.parametrize("method", sorted(BUILTIN))
def test_verify_quick_builtin(method, capsys):
    assert main(["verify", "--method", method, "--quick", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["method"] == method and res["n_checks"] >= 11
    assert res["passed"], [r for r in res["rows"] if not r["passed"]]


def test_verify_bad_input(tmp_path, capsys):
    assert main(["verify", "--method", "no_such_method"]) == 2
    assert "unknown method" in capsys.readouterr().err
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["verify", "--method", "method_a", "--out", str(f)]) == 2
