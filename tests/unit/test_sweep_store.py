"""The result store: keys, stale/failed handling, atomic writes under SIGKILL, export."""
from __future__ import annotations

import csv
import io
import json
import signal
import sqlite3
import subprocess
import sys
import time

import numpy as np
import pytest

from rftbench.sweep import ResultStore, run_point, run_sweep
from rftbench.sweep.store import point_key

from test_sweep_support import env, fixed_version, snapshot  # noqa: F401

#: The source tree may be edited while tests run (shared checkouts): pin the code version so a
#: re-run in the same test never sees its own records as stale.
pytestmark = pytest.mark.usefixtures("fixed_version")

SPEC = {"command": "_selftest", "fixed": {"size": 3},
        "axes": {"x": [0.5, 1.5], "mode": ["ok", "fail", "raise"]}}


def test_put_get_roundtrip_and_keys(tmp_path):
    with ResultStore(tmp_path / "s", version="v1") as st:
        p = {"a": 1, "b": [1.0, 2.0]}
        rec = st.put("cmd", p, {"status": "success", "y": np.float64(2.5), "z": float("nan")},
                     {"u": np.arange(3.0)})
        assert not rec.cached and rec.code_version == "v1"
        got = st.get("cmd", {"b": [1.0, 2.0], "a": 1})  # key order does not matter
        assert got.cached and got.key == rec.key and got.result["y"] == 2.5
        assert got.result["z"] is None  # non-finite stored as null, never as NaN text
        np.testing.assert_array_equal(got.arrays["u"], np.arange(3.0))
        assert st.get("cmd", {"a": 2, "b": [1.0, 2.0]}) is None
        assert st.get("other", p) is None  # the command is part of the key
        assert st.verify() == []
    with ResultStore(tmp_path / "s", version="v2") as st:  # another code version: stale
        assert st.get("cmd", p).stale


def test_stale_records_are_recomputed_unless_reused(tmp_path):
    store = tmp_path / "s"
    first = run_sweep(SPEC, store=ResultStore(store, version="old"), jobs=1)
    assert first.computed == 6
    again = run_sweep(SPEC, store=ResultStore(store, version="old"), jobs=1)
    assert again.computed == 2 and again.cached == 4        # the 2 'error' points: recomputed
    reuse = run_sweep(SPEC, store=ResultStore(store, version="new"), jobs=1, reuse_stale=True)
    assert reuse.computed == 2 and sum(r.stale for r in reuse) == 4
    fresh = run_sweep(SPEC, store=ResultStore(store, version="new"), jobs=1)
    assert fresh.computed == 6 and not any(r.stale for r in fresh)
    with ResultStore(store, version="new") as st:
        assert len(st) == 12                                    # old versions kept
        assert len(st.records()) == 6                           # one per point
        assert {r.code_version for r in st.records()} == {"new"}
        assert len(st.records(all_versions=True)) == 12


def test_failures_are_stored_results_errors_recomputed_failures_retried_on_request(tmp_path):
    store = tmp_path / "s"
    res = run_sweep(SPEC, store=store, jobs=1)
    by_mode = {}
    for r in res:
        by_mode.setdefault(r.params["mode"], set()).add(r.status)
    assert by_mode == {"ok": {"success"}, "fail": {"failed"}, "raise": {"error"}}
    failed = [r for r in res if r.params["mode"] == "fail"][0]
    assert failed.result["status"] == "failed" and "failure requested" in failed.message
    raised = [r for r in res if r.params["mode"] == "raise"][0]
    assert raised.message.startswith("RuntimeError: selftest exception requested")
    assert "Traceback" in raised.result["traceback"]
    again = run_sweep(SPEC, store=store, jobs=1)
    # solver failures are results (kept); a runner that raised is not: recomputed by default
    assert {r.params["mode"] for r in again if not r.cached} == {"raise"}
    assert again.computed == 2 and again.cached == 4
    retry = run_sweep(SPEC, store=store, jobs=1, retry_failed=True)
    assert retry.computed == 4 and retry.cached == 2
    with ResultStore(store) as st:
        assert len(st) == 6 and st.verify() == []  # replaced in place, no duplicates


def test_run_point_computes_only_if_missing(tmp_path):
    with ResultStore(tmp_path / "s") as st:
        a = run_point("_selftest", {"x": 2.0, "seed": 3}, st)
        b = run_point("_selftest", {"x": 2.0, "seed": 3, "mode": "ok"}, st)
        assert not a.cached and b.cached and a.key == b.key
        assert a.result == b.result
        np.testing.assert_array_equal(a.arrays["v"], b.arrays["v"])
        c = run_point("_selftest", {"x": 2.0, "seed": 4}, st)
        assert not c.cached and c.result["value"] != a.result["value"]  # seed is a parameter
    d = run_point("_selftest", {"x": 2.0, "seed": 3}, None)
    assert not d.cached and d.result["value"] == a.result["value"]


def test_verify_detects_tampering_and_gc_removes_orphans(tmp_path):
    store = tmp_path / "s"
    run_sweep({"command": "_selftest", "axes": {"x": [1.0, 2.0]}}, store=store, jobs=1)
    with ResultStore(store) as st:
        files = sorted((store / "arrays").iterdir())
        assert len(files) == 2 and st.verify() == []
        (store / "arrays" / ".tmp-orphan.npz").write_bytes(b"partial")
        data = bytearray(files[0].read_bytes())
        data[-5] ^= 0xFF
        files[0].write_bytes(bytes(data))
        files[1].unlink()
        problems = st.verify()
        assert any("does not match its hash" in p for p in problems)
        assert any("missing arrays file" in p for p in problems)
        assert st.gc() == 1 and not (store / "arrays" / ".tmp-orphan.npz").exists()


_WRITER = r"""
import sys, numpy as np
from rftbench.sweep import ResultStore
st = ResultStore(sys.argv[1], version="w")
rng = np.random.default_rng(0)
i = 0
while True:
    st.put("w", {"i": i}, {"status": "success", "i": i}, {"a": rng.standard_normal(20000)})
    i += 1
    if i == 3:
        print("ready", flush=True)
"""


@pytest.mark.parametrize("delay", [0.05, 0.2, 0.45])
def test_sigkill_during_writes_leaves_only_complete_records(tmp_path, delay):
    """A writer killed at an arbitrary moment: every row has its complete, hashed npz."""
    store = tmp_path / "s"
    proc = subprocess.Popen([sys.executable, "-c", _WRITER, str(store)], env=env(),
                            stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "ready"
    time.sleep(delay)
    proc.send_signal(signal.SIGKILL)
    proc.wait(10)
    proc.stdout.close()
    with ResultStore(store, version="w") as st:
        n = len(st)
        assert n >= 3
        assert st.verify() == []
        got = sorted(r.params["i"] for r in st.records())
        assert got == list(range(n))  # no holes: writes are sequential and each is all-or-none
        for r in st.records():
            assert r.arrays["a"].shape == (20000,)
        st.gc()
        assert len(list((store / "arrays").iterdir())) == n


@pytest.mark.parametrize("make, fragment", [
    (lambda p: p.write_text("x"), "is not a directory"),
    (lambda p: (p.mkdir(), (p / "results.sqlite").write_bytes(b"garbage" * 100)),
     "not SQLite"),
    (lambda p: (p.mkdir(), sqlite3.connect(p / "results.sqlite").execute(
        "CREATE TABLE t(x)").connection.commit()), "not an rftbench result store"),
])
def test_unusable_store_paths_are_refused_untouched(tmp_path, make, fragment):
    path = tmp_path / "store"
    make(path)
    before = snapshot(tmp_path)
    with pytest.raises(ValueError, match=fragment):
        ResultStore(path)
    with pytest.raises(ValueError, match=fragment):
        run_sweep(SPEC, store=path, jobs=1)
    assert snapshot(tmp_path) == before


def test_newer_schema_is_refused(tmp_path):
    path = tmp_path / "s"
    ResultStore(path).close()
    con = sqlite3.connect(path / "results.sqlite")
    con.execute("UPDATE meta SET value='99' WHERE key='schema_version'")
    con.commit()
    con.close()
    before = snapshot(path)
    with pytest.raises(ValueError, match="schema version 99"):
        ResultStore(path)
    assert snapshot(path) == before


def test_export_csv_and_jsonl_one_tidy_row_per_point(tmp_path):
    store = tmp_path / "s"
    run_sweep(SPEC, store=ResultStore(store, version="a"), jobs=1)
    run_sweep(SPEC, store=ResultStore(store, version="b"), jobs=1)  # a second version
    with ResultStore(store, readonly=True) as st:
        buf = io.StringIO()
        assert st.export("csv", buf) == 6
        table = list(csv.DictReader(io.StringIO(buf.getvalue())))
        buf = io.StringIO()
        assert st.export("jsonl", buf) == 6
        lines = [json.loads(line) for line in buf.getvalue().splitlines()]
        assert st.export("jsonl", io.StringIO(), all_versions=True) == 12
    assert len(table) == len(lines) == 6
    assert {r["code_version"] for r in lines} == {"b"}
    ok = [r for r in lines if r["status"] == "success"]
    assert {r["param.x"] for r in ok} == {0.5, 1.5}
    assert all(isinstance(r["result.value"], float) and r["arrays"].endswith(".npz") for r in ok)
    assert all("traceback" not in k for r in lines for k in r)
    assert {r["status"] for r in table} == {"success", "failed", "error"}
    assert float([r for r in table if r["status"] == "success"][0]["result.value"]) == \
        ok[0]["result.value"]


def test_point_key_is_sorted_key_json_of_command_and_params():
    import hashlib

    expect = hashlib.sha256(b'{"command":"c","params":{"a":1,"b":2.0}}').hexdigest()
    assert point_key("c", {"b": 2.0, "a": 1}) == expect
    assert point_key("c", {"a": 1, "b": 2}) != expect  # ints and floats differ: runners coerce


def test_readonly_store_does_not_create(tmp_path):
    with pytest.raises(ValueError, match="no result store"):
        ResultStore(tmp_path / "nothing", readonly=True)
    assert not (tmp_path / "nothing").exists()


def test_durable_writes_roundtrip(tmp_path):
    with ResultStore(tmp_path / "s") as st:
        rec = st.put("c", {"i": 1}, {"status": "success"}, {"a": np.ones(3)}, durable=True)
        assert st.get("c", {"i": 1}).arrays["a"].tolist() == [1.0, 1.0, 1.0]
        assert st._conn.execute("PRAGMA synchronous").fetchone()[0] == 2  # FULL
        assert st.verify() == [] and rec.arrays_sha256
