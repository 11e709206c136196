"""``rftbench score``: errors, digits, orders and verdicts on synthetic references whose answers
are known, and every bad results file refused with one line, exit 2, nothing written."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from rftbench._util import InputError
from rftbench.benchmark import score as sc
from rftbench.benchmark.reference import load_entries
from rftbench.cli import main

REF, U = -0.08456, 1e-6


def _entries():
    route = {"name": "r", "method": "m", "command": "c", "levels": [], "values": [],
             "value": REF, "error_estimate": U}
    return [{"problem": "6", "quantity": "x0(t=10)-x0(t=5)", "value": REF, "uncertainty": U,
             "description": "d", "routes": [route, route], "agreement": {}},
            {"problem": "6", "quantity": "linear.mean_speed", "value": 0.0, "uncertainty": 1e-12,
             "description": "d", "routes": [route, route], "agreement": {}}]


def _csv(tmp_path, text, name="r.csv"):
    f = tmp_path / name
    f.write_text(text)
    return f


def _score(tmp_path, text, name="r.csv"):
    return sc.score(sc.read_results(_csv(tmp_path, text, name)), _entries())


def test_first_order_sequence_is_converging_with_order_one(tmp_path):
    rows = "".join(f"6,x0(t=10)-x0(t=5),{REF + 0.3 / n!r},{n},1e-3,{n / 100},mine\n"
                   for n in (32, 64, 128, 256))
    rep = _score(tmp_path, "problem,quantity,value,n,dt,wall_time_s,solver\n" + rows)
    (g,) = rep["groups"]
    assert g["verdict"] == "converging" and g["resolutions"] == 4
    assert abs(g["observed_order"] - 1.0) < 1e-9
    assert g["richardson_limit"] == pytest.approx(REF, abs=1e-12)
    assert g["digits"] == pytest.approx(-math.log10(0.3 / 256 / abs(REF)))
    assert g["error_in_uncertainties"] == pytest.approx(0.3 / 256 / U)


def test_sequence_converging_elsewhere_disagrees(tmp_path):
    rows = "".join(f"6,x0(t=10)-x0(t=5),{REF + 2e-3 + 0.3 / n!r},{n}\n" for n in (32, 64, 128))
    (g,) = _score(tmp_path, "problem,quantity,value,n\n" + rows)["groups"]
    assert g["verdict"] == "disagrees" and abs(g["observed_order"] - 1.0) < 1e-9


def test_single_values_agree_or_disagree_by_the_uncertainty(tmp_path):
    rep = _score(tmp_path, "problem,quantity,value,solver\n"
                 f"6,x0(t=10)-x0(t=5),{REF + 0.5 * U!r},a\n6,x0(t=10)-x0(t=5),-0.06013,paper\n"
                 "6,linear.mean_speed,0,a\n")
    v = {(g["solver"], g["quantity"]): g for g in rep["groups"]}
    assert v[("a", "x0(t=10)-x0(t=5)")]["verdict"] == "agrees"
    assert v[("paper", "x0(t=10)-x0(t=5)")]["verdict"] == "disagrees"
    assert v[("a", "linear.mean_speed")]["digits"] == sc.MAX_DIGITS     # exact match of 0
    assert rep["counts"] == {"agrees": 2, "converging": 0, "disagrees": 1}
    assert "| paper | 6 |" in sc.scorecard_markdown(rep)


def test_json_results_are_the_same_rows(tmp_path):
    rows = [{"problem": "6", "quantity": "x0(t=10)-x0(t=5)", "value": REF + 0.3 / n, "n": n}
            for n in (32, 64, 128)]
    a = _score(tmp_path, json.dumps({"results": rows}), "r.json")["groups"][0]
    b = _score(tmp_path, "problem,quantity,value,n\n" + "".join(
        f"{r['problem']},{r['quantity']},{r['value']!r},{r['n']}\n" for r in rows))["groups"][0]
    assert a["verdict"] == b["verdict"] == "converging" and a["observed_order"] == b["observed_order"]


BAD = [
    ("problem,quantity,value\n66,x0(t=10)-x0(t=5),1\n", "unknown problem '66'"),
    ("problem,quantity,value\n6,x0(t=10)-x0(t=6),1\n", "did you mean 'x0(t=10)-x0(t=5)'"),
    ("problem,quantity\n6,x0(t=10)-x0(t=5)\n", "missing column 'value'"),
    ("problem,quantity,value,nn\n6,x0(t=10)-x0(t=5),1,3\n", "did you mean 'n'"),
    ("problem,quantity,value\n6,x0(t=10)-x0(t=5),nan\n", "finite"),
    ("problem,quantity,value\n6,x0(t=10)-x0(t=5),inf\n", "finite"),
    ("problem,quantity,value,n\n6,x0(t=10)-x0(t=5),1,0\n", "n must be > 0"),
    ("problem,quantity,value\n6,x0(t=10)-x0(t=5),\n", "missing 'value'"),
    ("problem,quantity,value\n6,x0(t=10)-x0(t=5),1\n6,x0(t=10)-x0(t=5),2\n", "repeats"),
    ("problem,quantity,value\n", "no result rows"),
    ("", "empty CSV"),
]


@pytest.mark.parametrize("text,needle", BAD)
def test_bad_results_are_one_line_errors(tmp_path, text, needle):
    with pytest.raises(InputError, match=None) as exc:
        _score(tmp_path, text)
    assert needle in str(exc.value) and "\n" not in str(exc.value)


def test_bad_json_and_extension(tmp_path):
    for name, text, needle in (("r.json", "{", "malformed JSON"), ("r.json", '{"a": 1}', "list"),
                               ("r.txt", "x", ".csv or .json"),
                               ("r.json", '[{"problem": "6", "quantity": "x0(t=10)-x0(t=5)", '
                                          '"value": true}]', "number")):
        with pytest.raises(InputError, match=None) as exc:
            _score(tmp_path, text, name)
        assert needle in str(exc.value)


def test_cli_typo_is_exit_2_one_line_nothing_written(tmp_path, capsys):
    assert load_entries(), "reference/solutions/ is empty"
    f = _csv(tmp_path, "problem,quantity,value\n6,x0(t=10)-x0(t=4),-0.0845\n")
    out = tmp_path / "card"
    rc = main(["score", str(f), "--out", str(out)])
    o, e = capsys.readouterr()
    assert rc == 2 and o == "" and e.count("\n") == 1 and "did you mean" in e
    assert not out.exists()


def test_cli_writes_scorecard_and_figure(tmp_path, capsys):
    entries = load_entries()
    assert entries, "reference/solutions/ is empty"
    e = entries[0]
    f = _csv(tmp_path, "problem,quantity,value,n,wall_time_s\n" + "".join(
        f"{e['problem']},{e['quantity']},{e['value'] + 0.1 / n!r},{n},{n / 1000}\n"
        for n in (10, 20, 40)))
    out = tmp_path / "card"
    assert main(["score", str(f), "--out", str(out), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["groups"][0]["verdict"] == "converging"
    assert (out / "scorecard.md").read_text().startswith("# Scorecard")
    assert (out / "work_precision.png").stat().st_size > 1000


def _field_results(tmp_path, fields: dict) -> Path:
    """A results CSV of field rows: ``{(solver, n): (s, values)}`` for the semicircle's X field."""
    lines = ["problem,quantity,value,n,solver,field"]
    for (solver, n), (s, v) in fields.items():
        name = f"{solver}_{n}.npz"
        np.savez(tmp_path / name, s=s, value=v)
        lines.append(f'semicircle,"X(s=j/64,t=0.004)",,{n},{solver},{name}')
    path = tmp_path / "fields.csv"
    path.write_text("\n".join(lines) + "\n")
    return path


def test_field_rows_scored_in_the_max_norm(tmp_path):
    """A field row: max-norm error against the reference spline at the submitted nodes; the
    exact field agrees, an O(h^2)-perturbed sequence converges (order ~2), a wrong one does not."""
    from rftbench.benchmark.reference import get_entry, load_entries, load_field

    entry = get_entry(load_entries(), "semicircle", "X(s=j/64,t=0.004)")
    ref = load_field(entry)
    assert ref["s"].size == 65 and np.all(ref["uncertainty"] <= entry["uncertainty"])
    fields = {("exact", 64): (ref["s"], ref["value"]),
              ("wrong", 64): (ref["s"], ref["value"] + 0.05)}
    for n in (16, 32, 64):                       # first order-2 error, at the nodes of N
        s = np.arange(n + 1) / n
        fields[("second", n)] = (s, _spline(ref, s) + 3.0 / n**2 * np.sin(np.pi * s))
    rep = sc.score(sc.read_results(_field_results(tmp_path, fields)))
    by = {g["solver"]: g for g in rep["groups"]}
    assert by["exact"]["verdict"] == "agrees" and by["exact"]["abs_error"] < 1e-12
    assert by["wrong"]["verdict"] == "disagrees"
    assert by["wrong"]["abs_error"] == pytest.approx(0.05, rel=1e-9)
    assert by["second"]["verdict"] == "converging"
    assert abs(by["second"]["observed_order"] - 2) < 0.15
    assert all(r["interpolation_estimate"] >= 0 for r in by["second"]["rows"])


def _spline(ref, s):
    from scipy.interpolate import CubicSpline

    return CubicSpline(ref["s"], ref["value"])(s)


def test_field_bad_input(tmp_path):
    good = tmp_path / "f.npz"
    np.savez(good, s=np.linspace(0, 1, 5), value=np.zeros(5))
    np.savez(tmp_path / "nos.npz", value=np.zeros(5))
    cases = {'semicircle,"X(s=j/64,t=0.004)",0.1,,': "is a field",
             'semicircle,"X(s=0.5,t=0.004)",,f.npz': "is a number, not a field",
             'semicircle,"X(s=j/64,t=0.004)",,nos.npz': "lacks the array 's'",
             'semicircle,"X(s=j/64,t=0.004)",,missing.npz': "cannot read field",
             'semicircle,"X(s=j/64,t=0.004)",0.1,f.npz': "not both"}
    for row, msg in cases.items():
        path = tmp_path / "r.csv"
        path.write_text("problem,quantity,value,field\n" + row.rstrip(",") + "\n")
        with pytest.raises(InputError, match=msg):
            sc.score(sc.read_results(path))
