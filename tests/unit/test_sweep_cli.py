"""``rftbench sweep`` CLI: verbs, shorthand, export, and a bad-input matrix.

Every bad input must give exactly one ``rftbench: error: ...`` line on stderr naming the
problem, exit code 2, no traceback, and leave an existing store byte-for-byte untouched.
"""
from __future__ import annotations

import csv
import io
import json
import sqlite3

import pytest

from rftbench.cli import main
from rftbench.sweep import ResultStore, run_sweep

from test_sweep_support import fixed_version, rftbench, snapshot, write_spec  # noqa: F401

#: The source tree may be edited while tests run (shared checkouts): pin the code version so a
#: re-run in the same test never sees its own records as stale.
pytestmark = pytest.mark.usefixtures("fixed_version")

GOOD = """
command = "_selftest"
[fixed]
size = 2
[axes]
x = [1.0, 2.0]
mode = ["ok", "fail"]
"""


@pytest.fixture
def workdir(tmp_path):
    """A folder with a good spec, a populated store (closed: no -wal/-shm left) and files."""
    write_spec(tmp_path / "good.toml", GOOD)
    run_sweep(tmp_path / "good.toml", store=tmp_path / "store", jobs=1)
    (tmp_path / "plain.txt").write_text("not a store")
    (tmp_path / "garbage").mkdir()
    (tmp_path / "garbage" / "results.sqlite").write_bytes(b"\x00garbage" * 64)
    (tmp_path / "foreign").mkdir()
    con = sqlite3.connect(tmp_path / "foreign" / "results.sqlite")
    con.execute("CREATE TABLE other (x)")
    con.commit()
    con.close()
    return tmp_path


SPECS = {
    "malformed.toml": 'command = "_selftest"\n[axes\nx = [1.0]\n',
    "unknown_key.toml": 'command = "_selftest"\ncolour = "red"\n',
    "unknown_param.toml": 'command = "_selftest"\n[axes]\nwobble = [1, 2]\n',
    "unknown_command.toml": 'command = "teleport"\n',
    "no_command.toml": '[axes]\nx = [1.0]\n',
    "bad_int.toml": 'command = "_selftest"\n[axes]\nwork = [16, 22.5]\n',
    "bad_float.toml": 'command = "_selftest"\n[axes]\nx = ["one"]\n',
    "empty_axis.toml": 'command = "_selftest"\n[axes]\nx = []\n',
    "scalar_axis.toml": 'command = "_selftest"\n[axes]\nx = 3.0\n',
    "bad_range.toml": 'command = "_selftest"\n[axes]\nx = { start = 0.0, stop = 1.0 }\n',
    "bad_choice.toml": 'command = "_selftest"\n[axes]\nmode = ["sometimes"]\n',
    "negative.toml": 'command = "_selftest"\n[axes]\nsleep = [-1.0]\n',
    "duplicate.toml": 'command = "_selftest"\n[axes]\nx = [1.0, 1]\n',
    "both.toml": 'command = "_selftest"\n[fixed]\nx = 1.0\n[axes]\nx = [2.0]\n',
    "not_utf8.toml": None,
}

CASES = [  # (argv, expected fragment of the one error line)
    (["sweep", "run", "malformed.toml"], "malformed TOML"),
    (["sweep", "run", "unknown_key.toml"], "unknown key 'colour'"),
    (["sweep", "run", "unknown_param.toml"], "unknown parameter 'wobble'"),
    (["sweep", "run", "unknown_command.toml"], "unknown command 'teleport'"),
    (["sweep", "run", "no_command.toml"], "missing key 'command'"),
    (["sweep", "run", "bad_int.toml"], "must be an integer"),
    (["sweep", "run", "bad_float.toml"], "must be a number"),
    (["sweep", "run", "empty_axis.toml"], "axis 'x' is empty"),
    (["sweep", "run", "scalar_axis.toml"], "must be a list of values or a range table"),
    (["sweep", "run", "bad_range.toml"], "a range needs"),
    (["sweep", "run", "bad_choice.toml"], "must be one of"),
    (["sweep", "run", "negative.toml"], "must be >= 0"),
    (["sweep", "run", "duplicate.toml"], "same point"),
    (["sweep", "run", "both.toml"], "both fixed and an axis"),
    (["sweep", "run", "not_utf8.toml"], "cannot read spec"),
    (["sweep", "run", "missing.toml"], "not found"),
    (["sweep", "run", "garbage"], "is a directory"),
    (["sweep", "unknown_key.toml"], "unknown key 'colour'"),            # shorthand
    (["sweep", "frobnicate"], "spec 'frobnicate' not found"),           # unknown verb = spec
    (["sweep", "run", "good.toml", "--store", "plain.txt"], "is not a directory"),
    (["sweep", "run", "good.toml", "--store", "garbage"], "not SQLite"),
    (["sweep", "run", "good.toml", "--store", "foreign"], "not an rftbench result store"),
    (["sweep", "run", "good.toml", "--store", "plain.txt/sub"], "cannot create store"),
    (["sweep", "run", "good.toml", "--dask", "tcp://127.0.0.1:1", "--dask-local", "2"],
     "not allowed with argument"),
    (["sweep", "run", "good.toml", "--jobs", "2", "--dask-local", "2"],
     "not allowed with argument"),
    (["sweep", "run", "good.toml", "--jobs", "0"], "--jobs must be >= 1"),
    (["sweep", "run", "good.toml", "--jobs", "two"], "--jobs must be an integer"),
    (["sweep", "run", "good.toml", "--dask-local", "0"], "--dask-local must be >= 1"),
    (["sweep", "run", "good.toml", "--frobnicate"], "unrecognized arguments"),
    (["sweep", "run"], "required: spec"),
    (["sweep"], "required"),
    (["sweep", "export", "store", "--format", "xml"], "invalid choice: 'xml'"),
    (["sweep", "export", "nowhere"], "no result store"),
    (["sweep", "export", "garbage"], "not SQLite"),
    (["sweep", "export", "store", "--out", "garbage"], "is a directory"),
    (["sweep", "export", "store", "--out", "plain.txt/x.csv"], "cannot write"),
    (["sweep", "check", "nowhere"], "no result store"),
]


@pytest.mark.parametrize("argv, fragment", CASES, ids=[" ".join(a) for a, _ in CASES])
def test_bad_input_one_line_exit_2_store_untouched(workdir, monkeypatch, capsys, argv,
                                                   fragment):
    for name, text in SPECS.items():
        path = workdir / name
        if text is None:
            path.write_bytes(b'command = "\xff\xfe"\n')
        else:
            path.write_text(text)
    monkeypatch.chdir(workdir)
    before = snapshot(workdir)
    rc = main(argv)
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert rc == 2, err
    assert len(lines) == 1 and lines[0].startswith("rftbench: error: "), err
    assert fragment in lines[0], lines[0]
    assert "Traceback" not in err
    assert snapshot(workdir) == before


def test_bad_input_through_a_real_process(workdir):
    """End to end: exit status 2 and one stderr line from the installed entry point."""
    before = snapshot(workdir)
    for args, fragment in [(["sweep", "run", "good.toml", "--store", "garbage"], "not SQLite"),
                           (["sweep", "run", "good.toml", "--dask", "a", "--dask-local", "1"],
                            "not allowed")]:
        out = rftbench(*args, cwd=workdir)
        assert out.returncode == 2
        assert out.stderr.count("\n") == 1 and fragment in out.stderr
        assert "Traceback" not in out.stderr
    assert snapshot(workdir) == before


def test_run_shorthand_json_and_rerun(workdir, monkeypatch, capsys):
    monkeypatch.chdir(workdir)
    assert main(["sweep", "good.toml", "--store", "s2", "--jobs", "1", "--json"]) == 0
    first = json.loads(capsys.readouterr().out)
    assert first["computed"] == 4 and first["status_counts"] == {"success": 2, "failed": 2}
    assert main(["sweep", "run", "good.toml", "--store", "s2", "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["computed"] == 0 and again["cached"] == 4
    assert main(["sweep", "run", "good.toml", "--store", "s2", "--retry-failed"]) == 0
    human = capsys.readouterr().out
    assert "2 computed, 2 from the store" in human and "failed" in human


def test_default_store_is_rftbench_store_in_cwd(workdir, monkeypatch, capsys):
    monkeypatch.chdir(workdir)
    assert main(["sweep", "good.toml", "--jobs", "1"]) == 0
    assert (workdir / "rftbench-store" / "results.sqlite").is_file()
    assert (workdir / "rftbench-store" / "arrays").is_dir()


def test_export_and_check_verbs(workdir, monkeypatch, capsys):
    monkeypatch.chdir(workdir)
    before = snapshot(workdir / "store")
    assert main(["sweep", "export", "store", "--format", "csv"]) == 0
    table = list(csv.DictReader(io.StringIO(capsys.readouterr().out)))
    assert len(table) == 4 and {r["status"] for r in table} == {"success", "failed"}
    assert main(["sweep", "export", "store", "--format", "jsonl", "--out", "out.jsonl"]) == 0
    lines = (workdir / "out.jsonl").read_text().splitlines()
    assert [json.loads(x)["key"] for x in lines] == [r["key"] for r in table]
    assert main(["sweep", "check", "store", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["ok"] is True
    with ResultStore(workdir / "store", readonly=True) as st:
        assert len(st) == 4
    after = snapshot(workdir / "store")
    assert after == before  # read-only verbs leave no -wal/-shm behind


def test_list_builtins(capsys):
    assert main(["sweep", "list", "--json"]) == 0
    names = {s["name"] for s in json.loads(capsys.readouterr().out)["specs"]}
    assert {"convergence_n", "convergence_dt", "amplitude_case6", "gamma_case6"} <= names


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_json_stdout_stays_clean_when_runners_print(tmp_path, jobs):
    """Runner output (Python print and raw fd-1 writes, as MUMPS does) goes to stderr."""
    spec = write_spec(tmp_path / "chat.toml", 'command = "_selftest"\n[fixed]\nchatter = true\n'
                      '[axes]\nx = [1.0, 2.0]\n')
    out = rftbench("sweep", "run", spec, "--store", tmp_path / "s", "--jobs", jobs, "--json")
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["status_counts"] == {"success": 2}
    assert out.stderr.count("selftest chatter") == 2
    assert out.stderr.count("selftest fd-1 chatter") == 2


@pytest.mark.parametrize("name", sorted(SPECS))
def test_bad_specs_through_the_api_leave_the_store_untouched(workdir, name):
    """Same matrix through ``run_sweep``: a one-line ValueError, the store unchanged."""
    path = workdir / name
    if SPECS[name] is None:
        path.write_bytes(b'command = "\xff\xfe"\n')
    else:
        path.write_text(SPECS[name])
    before = snapshot(workdir / "store")
    with pytest.raises(ValueError) as info:
        run_sweep(path, store=workdir / "store", jobs=1)
    assert "\n" not in str(info.value)
    assert snapshot(workdir / "store") == before


def test_code_version_change_and_reuse_stale_flag(tmp_path):
    """A new code version recomputes everything, unless --reuse-stale (real processes)."""
    spec = write_spec(tmp_path / "good.toml", GOOD)
    args = ("sweep", "run", spec, "--store", tmp_path / "s", "--jobs", "1", "--json")
    runs = [rftbench(*args, version="va"),
            rftbench(*args, "--reuse-stale", version="vb"),
            rftbench(*args, version="vb"),
            rftbench(*args, version="vb")]
    assert [r.returncode for r in runs] == [0, 0, 0, 0], [r.stderr for r in runs]
    got = [json.loads(r.stdout) for r in runs]
    assert [(g["computed"], g["stale_reused"]) for g in got] == [(4, 0), (0, 4), (4, 0), (0, 0)]
