"""The report's layers: an explicit section list, computations without matplotlib, printed
paper numbers only from reference/paper_values.json, one success test.  Fast (< 10 s)."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from rftbench.report import contents, paper
from rftbench.report.status import ok

COMPUTE = ["rftbench.report.compute." + m for m in ("linear", "sim", "periodic", "nlopt", "verify", "battery",
                                                    "bench", "inext")]


def test_compute_modules_import_without_matplotlib():
    code = ("import sys\n" + "".join(f"import {m}\n" for m in COMPUTE)
            + "import rftbench.report.context, rftbench.report.paper, rftbench.report.status\n"
            + "bad = sorted(m for m in sys.modules if m.split('.')[0] == 'matplotlib')\n"
            + "assert not bad, bad\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr


def test_sections_are_one_ordered_list_of_compute_render_pairs():
    keys = [s.key for s in contents.SECTIONS]
    assert keys == ["eigenpairs", "linear", "linear_optimisation", "swimmers", "intterm", "table",
                    "periodic", "nonlinear_optimum", "appendix", "verify_orders", "verify_energy",
                    "battery", "amplitude", "performance", "inextensibility"]
    for s in contents.SECTIONS:
        assert s.compute.__name__ == f"compute_{s.key}" and s.render.__name__ == f"render_{s.key}"
        assert s.compute.__module__.startswith("rftbench.report.compute.")


def test_paper_values_come_from_the_reference_file():
    assert paper.PAPER_VALUES.name == "paper_values.json" and paper.PAPER_VALUES.parent.name == "reference"
    claims = json.loads(paper.PAPER_VALUES.read_text())["claims"]
    assert [c["id"] for c in paper.paper_claims()] == [c["id"] for c in claims]
    assert paper.printed("table_case9_observed") == -0.122
    assert paper.printed("opt2_speed") == -0.1008
    with pytest.raises(KeyError):
        paper.printed("efun_parity")                  # qualitative: no printed number
    assert paper.rounds_to(4.7300407, 4.73, 4) and not paper.rounds_to(4.736, 4.73, 4)


def test_missing_paper_values_is_one_line(tmp_path, monkeypatch):
    monkeypatch.setattr(paper, "PAPER_VALUES", tmp_path / "reference" / "paper_values.json")
    with pytest.raises(ValueError) as e:
        paper.paper_claims()
    assert "paper values not found" in str(e.value) and "\n" not in str(e.value)


def test_one_success_test():
    assert ok({"status": "success"}) and ok({"status": "acceptable"})
    assert not any(ok({"status": w}) for w in ("failed", "error", "crashed"))
    assert not ok(None)
    with pytest.raises(ValueError):
        ok({"status": "converged"})                   # the old words are gone
