"""Sharper tests of the store's code version and keys (issue 13, section 1: mutants of
``rftbench/sweep/store.py`` that the other store tests let survive).

The code version is recomputed in-process on a copy of a small package tree (the subprocess
test in ``test_sweep_keys.py`` cannot run under mutmut); every expected value is derived here
from the documented definition (``__version__ + '+src.' + sha256 over the sorted relative
paths and bytes of the .py files, NUL-separated``), not read from the code.
"""
from __future__ import annotations

import hashlib
import json
from types import SimpleNamespace

import numpy as np
import pytest

from rftbench.sweep.store import _code_version, canonical_json, point_key, record_key


def _tree(root):
    """A tiny package: two modules (one in a subpackage), a cache file and a data file."""
    (root / "sub").mkdir(parents=True)
    (root / "__pycache__").mkdir()
    (root / "__init__.py").write_bytes(b"x = 1\n")
    (root / "sub" / "m.py").write_bytes(b"def f():\n    return 2\n")
    (root / "__pycache__" / "junk.py").write_bytes(b"ignored\n")   # a .py under __pycache__
    (root / "data.json").write_bytes(b"{}")
    return SimpleNamespace(__file__=str(root / "__init__.py"), __version__="9.8.7")


def _expected(files):
    h = hashlib.sha256()
    for rel, data in files:                 # sorted by path, as the definition says
        h.update(rel.encode() + b"\0" + data + b"\0")
    return h.hexdigest()[:16]


@pytest.fixture
def no_pin(monkeypatch):
    monkeypatch.delenv("RFTBENCH_CODE_VERSION", raising=False)
    monkeypatch.setattr("rftbench.formulations.PLUGINS", {})


def test_code_version_is_the_documented_hash_of_the_py_files(tmp_path, no_pin):
    pkg = _tree(tmp_path / "pkg")
    want = _expected([("__init__.py", b"x = 1\n"), ("sub/m.py", b"def f():\n    return 2\n")])
    assert _code_version(pkg) == f"9.8.7+src.{want}"


def test_code_version_sees_one_byte_and_a_rename_but_not_caches_or_data(tmp_path, no_pin):
    pkg = _tree(tmp_path / "pkg")
    v0 = _code_version(pkg)
    (tmp_path / "pkg" / "__pycache__" / "junk.py").write_bytes(b"changed\n")
    (tmp_path / "pkg" / "data.json").write_bytes(b"[1]")
    assert _code_version(pkg) == v0
    (tmp_path / "pkg" / "sub" / "m.py").write_bytes(b"def f():\n    return 3\n")
    v1 = _code_version(pkg)
    assert v1 != v0
    (tmp_path / "pkg" / "sub" / "m.py").rename(tmp_path / "pkg" / "sub" / "n.py")
    assert _code_version(pkg) not in (v0, v1)      # same bytes, another path


def test_code_version_pin_and_plugins(tmp_path, monkeypatch, no_pin):
    pkg = _tree(tmp_path / "pkg")
    base = _code_version(pkg)
    monkeypatch.setenv("RFTBENCH_CODE_VERSION", "pinned-1")
    assert _code_version(pkg) == "pinned-1"
    monkeypatch.setenv("RFTBENCH_CODE_VERSION", "")              # empty: not a pin
    assert _code_version(pkg) == base
    info = {"b": SimpleNamespace(as_dict=lambda: {"name": "b", "version": "2"}),
            "a": SimpleNamespace(as_dict=lambda: {"name": "a", "version": "1"})}
    monkeypatch.setattr("rftbench.formulations.PLUGINS", info)
    hp = hashlib.sha256(json.dumps([{"name": "a", "version": "1"}, {"name": "b", "version": "2"}],
                                   sort_keys=True, separators=(",", ":")).encode()).hexdigest()
    assert _code_version(pkg) == f"{base}+plugins.{hp[:16]}"


def test_canonical_json_keys_and_separators():
    assert canonical_json({"b": [1, 2.5], "a": {"d": None, "c": "x"}}) == \
        '{"a":{"c":"x","d":null},"b":[1,2.5]}'
    with pytest.raises(ValueError):
        canonical_json({"a": float("nan")})


def test_point_and_record_keys_are_the_documented_hashes():
    pk = point_key("simulate", {"n": 32, "method": "method_a"})
    doc = '{"command":"simulate","params":{"method":"method_a","n":32}}'
    assert pk == hashlib.sha256(doc.encode()).hexdigest()
    assert record_key(pk, "v1") == hashlib.sha256(f"{pk}\nv1".encode()).hexdigest()
    assert record_key(pk, "v1") != record_key(pk, "v2")


# --------------------------------------------------------------------------------------------
# records, flat rows, export, gc
# --------------------------------------------------------------------------------------------
def _filled(path):
    from rftbench.sweep import ResultStore

    st = ResultStore(path, version="v1")
    st.put("a", {"x": 2.0, "tag": None}, {"status": "success", "value": 1.5, "x": 2.0,
                                         "list": [1, 2], "message": "m1", "wall_time": 0.25,
                                         "counters": {"steps": 7, "value": 99, "d": {"n": 1}}},
           {"u": np.arange(3.0)})
    st.put("a", {"x": 1.0, "tag": "b"}, {"status": "failed", "value": None, "x": 3.0})
    st.put("b", {"x": 0.5, "tag": None}, {"status": "success", "value": 2.5})
    st.put("a", {"x": 10.0, "tag": None}, {"status": "success", "value": 0.5})
    return st


def test_records_filter_by_command_in_insertion_order(tmp_path):
    with _filled(tmp_path / "s") as st:
        assert [r.params["x"] for r in st.records("a")] == [2.0, 1.0, 10.0]
        assert [r.command for r in st.records("b")] == ["b"]
        assert len(st.records()) == 4 and len(st) == 4
        assert st.records("c") == []


def test_flat_row_columns(tmp_path):
    with _filled(tmp_path / "s") as st:
        rec = st.records("a")[0]
        row = rec.flat()
    assert row["key"] == rec.key and row["command"] == "a" and row["code_version"] == "v1"
    assert row["status"] == "success" and row["message"] == "m1" and row["wall_time"] == 0.25
    assert row["param.x"] == 2.0 and row["param.tag"] is None
    assert row["counter.steps"] == 7                   # a scalar counter
    assert "counter.value" not in row                  # a counter shadowed by a result
    assert "counter.d" not in row                      # not scalar
    assert row["result.value"] == 1.5
    assert "result.x" not in row                       # an echo of param x
    assert "result.list" not in row                    # not scalar
    assert row["arrays"].startswith("arrays/") and row["arrays"].endswith(".npz")
    for k in ("result.status", "result.message", "result.wall_time", "result.counters"):
        assert k not in row


def test_flat_list_params_counters_and_changed_echo():
    from rftbench.sweep.store import Record

    r = Record("k", "p", "c", {"n": [1, 2], "x": 1.0}, "v",
               {"status": "failed", "x": 2.0, "none": None, "counters": None})
    row = r.flat()
    assert row["param.n"] == "[1, 2]"                  # lists as JSON text
    assert row["result.x"] == 2.0                      # differs from the param: a result
    assert row["result.none"] is None                  # None is a scalar
    assert row["arrays"] is None and row["wall_time"] is None and row["message"] == ""


def test_export_order_csv_blanks_and_jsonl_nan_refused(tmp_path):
    import csv
    import io

    with _filled(tmp_path / "s") as st:
        buf = io.StringIO()
        assert st.export("csv", buf, command="a") == 3
        text = buf.getvalue()
        assert "\r" not in text                        # "\n" line ends
        rows = list(csv.DictReader(io.StringIO(text)))
        # parameters in key order: tag (None first, then text), then x numerically
        assert [r["param.x"] for r in rows] == ["2.0", "10.0", "1.0"]
        assert rows[1]["param.tag"] == "" and rows[2]["param.tag"] == "b"   # None: empty cell
        buf = io.StringIO()
        assert st.export("jsonl", buf) == 4
        lines = [json.loads(x) for x in buf.getvalue().splitlines()]
        assert [(r["command"], r["param.x"]) for r in lines] == \
            [("a", 2.0), ("a", 10.0), ("a", 1.0), ("b", 0.5)]
        with pytest.raises(ValueError, match="unknown export format"):
            st.export("xml", io.StringIO())
        st.put("c", {"x": 0.0}, {"status": "success", "value": float("nan")})
        buf = io.StringIO()
        st.export("jsonl", buf, command="c")           # non-finite stored as null
        assert json.loads(buf.getvalue())["result.value"] is None


def test_sort_key_orders_none_numbers_then_text():
    from rftbench.sweep.store import _sort_key

    pts = [{"v": "b"}, {"v": 10}, {"v": None}, {"v": 2.5}, {"v": True}, {"v": {"y": 1, "x": 2}},
           {"v": "a"}]
    order = sorted(pts, key=_sort_key)
    assert [p["v"] for p in order][:3] == [None, 2.5, 10]
    # text after numbers, bools and dicts as JSON text: '"a"' < '"b"' < 'true' < '{"x"...'
    assert [p["v"] for p in order][3:] == ["a", "b", True, {"y": 1, "x": 2}]
    assert _sort_key({"v": {"y": 1, "x": 2}}) == (("v", 2, 0.0, '{"x": 2, "y": 1}'),)
    assert _sort_key({"v": None}) == (("v", 0, 0.0, ""),)
    assert _sort_key({"v": 3}) == (("v", 1, 3.0, ""),)
    assert _sort_key({"b": 1, "a": None})[0][0] == "a"


def test_gc_counts_every_orphan_and_refuses_read_only(tmp_path):
    from rftbench.sweep import ResultStore

    with _filled(tmp_path / "s"):
        pass
    arrays = tmp_path / "s" / "arrays"
    for i in range(3):
        (arrays / f"orphan{i}.npz").write_bytes(b"x")
    with ResultStore(tmp_path / "s", readonly=True) as ro:
        with pytest.raises(ValueError, match="read-only"):
            ro.gc()
    with ResultStore(tmp_path / "s", version="v1") as st:
        assert st.gc() == 3
        assert st.gc() == 0
        assert len(list(arrays.iterdir())) == 1         # the referenced file stays
        assert st.records("a")[0].arrays["u"].tolist() == [0.0, 1.0, 2.0]


def test_scalar():
    from rftbench.sweep.store import _scalar

    assert _scalar(None) and _scalar("s") and _scalar(1) and _scalar(1.5) and _scalar(True)
    assert not _scalar([1]) and not _scalar({"a": 1}) and not _scalar(np.zeros(2))


# --------------------------------------------------------------------------------------------
# put, the row it writes, lookup's preference and chunking, verify's messages (the survivors
# of the 2026-12-17 store run)
# --------------------------------------------------------------------------------------------
def _row(st, key):
    """The raw SQLite row of a record (the schema's columns, not the Record built from it)."""
    cur = st._conn.execute("SELECT status, message, wall_time, result, arrays, arrays_sha256 "
                           "FROM results WHERE key = ?", (key,))
    return cur.fetchone()


def test_put_writes_the_documented_columns_and_returns_its_record(tmp_path):
    from rftbench.sweep import ResultStore

    with ResultStore(tmp_path / "s", version="v1") as st:
        doc = {"value": 1.0, "status": "Success ", "message": "fine", "wall_time": 0.5}
        rec = st.put("cmd", {"b": 1, "a": 2}, doc)
        assert rec.point_key == point_key("cmd", {"a": 2, "b": 1}) and rec.command == "cmd"
        assert rec.key == record_key(rec.point_key, "v1") and not rec.cached
        # the status normalised in place, nothing else added or renamed
        assert rec.result == {"value": 1.0, "status": "success", "message": "fine",
                              "wall_time": 0.5}
        status, message, wall, text, arrays, sha = _row(st, rec.key)
        assert (status, message, wall, arrays, sha) == ("success", "fine", 0.5, None, None)
        # the JSON text is canonical (sorted keys), so equal documents give equal rows
        assert text == json.dumps(rec.result, sort_keys=True)
        rec2 = st.put("cmd", {"b": 1, "a": 3}, {"status": "failed"})
        status, message, wall, text, arrays, sha = _row(st, rec2.key)
        assert (status, message, wall) == ("failed", "", 0.0)   # missing message / wall time
        assert rec2.arrays_file is None and rec2.arrays_sha256 is None
    with ResultStore(tmp_path / "s", version="v1", readonly=True) as ro:
        got = ro.get("cmd", {"a": 3, "b": 1})
        assert got.arrays_file is None and got.arrays_sha256 is None and got.arrays is None


def test_put_refusals_are_one_exact_line(tmp_path):
    from rftbench.sweep import ResultStore

    with ResultStore(tmp_path / "s", version="v1") as st:
        with pytest.raises(ValueError, match=r"^a stored result needs a status$"):
            st.put("c", {}, {"value": 1})
        st.put("c", {}, {"status": "success"})
    with ResultStore(tmp_path / "s", readonly=True) as ro:
        with pytest.raises(ValueError, match=r"^store opened read-only$"):
            ro.put("c", {}, {"status": "success"})
        with pytest.raises(ValueError, match=r"^store opened read-only$"):
            ro.gc()


def test_read_records_keep_hash_and_creation_time(tmp_path):
    from rftbench.sweep import ResultStore

    with ResultStore(tmp_path / "s", version="v1") as st:
        put = st.put("c", {"x": 1}, {"status": "success"}, {"u": np.arange(4.0)})
        data = (tmp_path / "s" / "arrays" / put.arrays_file).read_bytes()
        assert put.arrays_sha256 == hashlib.sha256(data).hexdigest()
    with ResultStore(tmp_path / "s", version="v1") as st:
        got = st.get("c", {"x": 1})
        assert got.cached and got.arrays_file == put.arrays_file
        assert got.arrays_sha256 == put.arrays_sha256 and got.created == put.created
        assert got.arrays["u"].tolist() == [0.0, 1.0, 2.0, 3.0]


def test_replacing_a_record_deletes_its_old_arrays_file(tmp_path):
    from rftbench.sweep import ResultStore

    with ResultStore(tmp_path / "s", version="v1") as st:
        first = st.put("c", {"x": 1}, {"status": "success"}, {"u": np.zeros(2)})
        second = st.put("c", {"x": 1}, {"status": "success"}, {"u": np.ones(2)})
        assert first.key == second.key and first.arrays_file != second.arrays_file
        files = sorted(f.name for f in (tmp_path / "s" / "arrays").iterdir())
        assert files == [second.arrays_file]
        assert st.verify() == []


def test_durable_is_opt_in_and_reaches_the_file_write_and_the_commit(tmp_path, monkeypatch):
    import rftbench.sweep.store as store_mod
    from rftbench.sweep import ResultStore

    seen = []
    real = store_mod.atomic_write_bytes

    def spy(path, data, **kw):
        seen.append(kw.get("durable", "missing"))
        return real(path, data, **kw)

    monkeypatch.setattr(store_mod, "atomic_write_bytes", spy)
    with ResultStore(tmp_path / "s", version="v1") as st:
        sync = lambda: st._conn.execute("PRAGMA synchronous").fetchone()[0]   # noqa: E731
        st.put("c", {"x": 1}, {"status": "success"}, {"u": np.zeros(2)})
        assert seen == [False] and sync() == 1                  # NORMAL by default
        st.put("c", {"x": 2}, {"status": "success"}, {"u": np.zeros(2)}, durable=True)
        assert seen == [False, True] and sync() == 2            # FULL from then on
        assert st._durable is True


def test_exit_does_not_swallow_exceptions(tmp_path):
    from rftbench.sweep import ResultStore

    with pytest.raises(KeyError):
        with ResultStore(tmp_path / "s", version="v1"):
            raise KeyError("inside")


def test_flat_leaves_out_null_counters():
    from rftbench.sweep.store import Record

    row = Record("k", "p", "c", {}, "v", {"status": "success", "counters": None}).flat()
    assert not any(k.endswith("counters") for k in row)


def _versions(tmp_path, order):
    """One point stored under the code versions ``order`` (in that order); a later put is a
    newer record."""
    from rftbench.sweep import ResultStore

    for v in order:
        with ResultStore(tmp_path / "s", version=v) as st:
            st.put("c", {"x": 1}, {"status": "success", "by": v})


@pytest.mark.parametrize("order, current, want", [
    (["now", "old"], "now", "now"),     # the current version's record, though older
    (["old", "now"], "now", "now"),
    (["v1", "v2"], "now", "v2"),        # no current record: the newest stale one
    (["v2", "v1"], "now", "v1"),
])
def test_lookup_and_records_prefer_current_then_newest_stale(tmp_path, order, current, want):
    from rftbench.sweep import ResultStore

    _versions(tmp_path, order)
    with ResultStore(tmp_path / "s", version=current) as st:
        got = st.get("c", {"x": 1})
        assert got.result["by"] == want and got.stale == (want != current)
        assert [r.result["by"] for r in st.records()] == [want]
        assert [r.result["by"] for r in st.records(all_versions=True)] == order


def test_lookup_of_many_keys_spans_chunks(tmp_path):
    from rftbench.sweep import ResultStore

    with ResultStore(tmp_path / "s", version="v1") as st:
        pks = []
        for i in range(1203):
            pks.append(st.put("c", {"i": i}, {"status": "success", "i": i}).point_key)
        got = st.lookup(pks[::-1] + pks[:5])            # order and repeats do not matter
        assert len(got) == 1203
        assert all(got[pk].result["i"] == i for i, pk in enumerate(pks))


def test_verify_names_every_problem_with_its_key_prefix(tmp_path):
    from rftbench.sweep import ResultStore

    with ResultStore(tmp_path / "s", version="v1") as st:
        recs = [st.put("c", {"x": i}, {"status": "success"}, {"u": np.full(2, i)})
                for i in range(7)]
        k = [r.key for r in recs]
        ex = st._conn.execute
        ex("UPDATE results SET result = '{bad' WHERE key IN (?, ?)", (k[0], k[1]))
        ex("UPDATE results SET params = '{\"x\": 99}' WHERE key = ?", (k[2],))  # pk, not key
        ex("UPDATE results SET result = '{\"status\": \"bogus\"}' WHERE key = ?", (k[3],))
        for r in recs[4:6]:
            (tmp_path / "s" / "arrays" / r.arrays_file).unlink()
        (tmp_path / "s" / "arrays" / recs[6].arrays_file).write_bytes(b"changed")
        problems = sorted(st.verify())
    assert len(problems) == 7 and all(isinstance(p, str) for p in problems)
    want = sorted([f"{k[0][:12]}: bad JSON", f"{k[1][:12]}: bad JSON",
                   f"{k[2][:12]}: key does not match its parameters",
                   f"{k[3][:12]}: result with status 'bogus'",
                   f"{k[4][:12]}: missing arrays file {recs[4].arrays_file}",
                   f"{k[5][:12]}: missing arrays file {recs[5].arrays_file}",
                   f"{k[6][:12]}: arrays file {recs[6].arrays_file} does not match its hash"])
    by_key = {p[:12]: p for p in problems}
    for w in want:
        p = by_key[w[:12]]
        assert p.startswith(w) and p[12] == ":"


def test_verify_reports_a_failed_integrity_check(tmp_path, monkeypatch):
    from rftbench.sweep import ResultStore

    with ResultStore(tmp_path / "s", version="v1") as st:
        real = st._conn

        class Conn:                        # sqlite3.Connection's execute cannot be patched
            def execute(self, q, *a):
                if "integrity_check" in q.lower():
                    return real.execute("SELECT 'page 3: broken'")
                return real.execute(q, *a)

        st._conn = Conn()
        try:
            assert st.verify() == ["sqlite integrity_check: page 3: broken"]
        finally:
            st._conn = real


# --------------------------------------------------------------------------------------------
# opening a store: every refusal names its path; the read-only connection
# --------------------------------------------------------------------------------------------
def _msg(exc_info) -> str:
    return str(exc_info.value)


def test_every_refusal_is_one_line_naming_its_path(tmp_path, monkeypatch):
    import sqlite3

    import rftbench.sweep.store as store_mod
    from rftbench.sweep import ResultStore

    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(ValueError) as e:
        ResultStore(f)
    assert _msg(e) == f"store path {str(f)!r} exists and is not a directory"
    d = tmp_path / "d"
    (d / "results.sqlite").mkdir(parents=True)
    with pytest.raises(ValueError) as e:
        ResultStore(d)
    assert _msg(e) == f"store database {str(d / 'results.sqlite')!r} is not a file"
    g = tmp_path / "g"
    g.mkdir()
    (g / "results.sqlite").write_bytes(b"garbage" * 10)
    with pytest.raises(ValueError) as e:
        ResultStore(g)
    assert _msg(e) == f"{str(g / 'results.sqlite')!r} is not an rftbench result store (not SQLite)"
    with pytest.raises(ValueError) as e:
        ResultStore(tmp_path / "none", readonly=True)
    assert _msg(e) == f"no result store at {str(tmp_path / 'none')!r} (missing results.sqlite)"
    with pytest.raises(ValueError) as e:
        ResultStore(f / "sub")                        # a parent is a file
    assert _msg(e) == f"cannot create store {str(f / 'sub')!r}: Not a directory"
    # an SQLite file of another program; a broken SQLite file
    o = tmp_path / "o"
    o.mkdir()
    con = sqlite3.connect(o / "results.sqlite")
    con.execute("CREATE TABLE t(x)")
    con.commit()
    con.close()
    with pytest.raises(ValueError) as e:
        ResultStore(o)
    assert _msg(e) == (f"{str(o / 'results.sqlite')!r} is an SQLite database but not an "
                       "rftbench result store")
    b = tmp_path / "b"
    b.mkdir()
    (b / "results.sqlite").write_bytes(b"SQLite format 3\x00" + b"\xff" * 200)
    with pytest.raises(ValueError) as e:
        ResultStore(b)
    assert _msg(e).startswith(f"cannot open store {str(b)!r}: ") and "\n" not in _msg(e)

    real_open = open

    def no_read(path, *a, **kw):
        if str(path).endswith("results.sqlite"):
            raise PermissionError(13, "Permission denied")
        return real_open(path, *a, **kw)

    ResultStore(tmp_path / "p").close()
    monkeypatch.setattr(store_mod, "open", no_read, raising=False)
    with pytest.raises(ValueError) as e:
        ResultStore(tmp_path / "p")
    assert _msg(e) == (f"cannot read store database {str(tmp_path / 'p' / 'results.sqlite')!r}: "
                       "Permission denied")


@pytest.mark.parametrize("denied", ["store", "arrays"])
def test_a_store_or_its_arrays_folder_not_writable_is_refused(tmp_path, monkeypatch, denied):
    import os

    from rftbench.sweep import ResultStore

    path = tmp_path / "s"
    bad = path if denied == "store" else path / "arrays"
    real = os.access
    monkeypatch.setattr(os, "access", lambda p, mode: False if (os.fspath(p) == os.fspath(bad)
                                                              and mode == os.W_OK)
                        else real(p, mode))
    with pytest.raises(ValueError) as e:
        ResultStore(path)
    assert _msg(e) == f"store {str(path)!r} is not writable"


def test_schema_rows_missing_or_newer(tmp_path):
    import sqlite3

    from rftbench.sweep import ResultStore

    with ResultStore(tmp_path / "s", version="v7") as st:
        meta = dict(st._conn.execute("SELECT key, value FROM meta"))
    assert meta == {"schema_version": "1", "created_by": "v7"}
    con = sqlite3.connect(tmp_path / "s" / "results.sqlite")
    con.execute("DELETE FROM meta WHERE key = 'schema_version'")
    con.commit()
    con.close()
    with pytest.raises(ValueError) as e:
        ResultStore(tmp_path / "s")
    assert _msg(e) == (f"store {str(tmp_path / 's')!r} has schema version ?; this rftbench "
                       "reads 1")


def test_close_twice_and_a_failed_connect_are_clean(tmp_path, monkeypatch):
    import sqlite3

    import rftbench.sweep.store as store_mod
    from rftbench.sweep import ResultStore

    st = ResultStore(tmp_path / "s", version="v1")
    st.close()
    st.close()
    assert st._conn is None

    def refuse(*a, **kw):
        raise sqlite3.OperationalError("unable to open database file")

    monkeypatch.setattr(store_mod.sqlite3, "connect", refuse)
    with pytest.raises(ValueError) as e:
        ResultStore(tmp_path / "t", version="v1")
    assert _msg(e) == (f"cannot open store {str(tmp_path / 't')!r}: unable to open database "
                       "file")


def _stored(tmp_path):
    from rftbench.sweep import ResultStore

    with ResultStore(tmp_path / "s", version="v1") as st:
        st.put("c", {"x": 1}, {"status": "success", "v": 2})
    return tmp_path / "s"


def test_readonly_reads_the_store_and_leaves_no_side_files(tmp_path, monkeypatch):
    from rftbench.sweep import ResultStore

    path = _stored(tmp_path)
    monkeypatch.chdir(tmp_path)
    before = sorted(p.name for p in tmp_path.iterdir())
    with ResultStore(path, version="v1", readonly=True) as ro:
        assert [r.result["v"] for r in ro.records()] == [2] and len(ro) == 1
    assert sorted(p.name for p in path.iterdir()) == ["arrays", "results.sqlite"]
    assert sorted(p.name for p in tmp_path.iterdir()) == before   # nothing created in cwd


def test_readonly_falls_back_to_mode_ro(tmp_path, monkeypatch):
    """A read-only file system refuses ``mode=rw``: the store is then read through ``mode=ro``
    (simulated by refusing ``mode=rw`` URIs)."""
    import sqlite3

    import rftbench.sweep.store as store_mod
    from rftbench.sweep import ResultStore

    path = _stored(tmp_path)
    monkeypatch.chdir(tmp_path)
    real = sqlite3.connect
    seen = []

    def connect(target, *a, **kw):
        seen.append(str(target))
        if "mode=rw" in str(target):
            raise sqlite3.OperationalError("attempt to write a readonly database")
        return real(target, *a, **kw)

    monkeypatch.setattr(store_mod.sqlite3, "connect", connect)
    with ResultStore(path, version="v1", readonly=True) as ro:
        assert [r.result["v"] for r in ro.records()] == [2]
    assert [s.rsplit("?", 1)[-1] for s in seen] == ["mode=rw", "mode=ro"]
    assert not any(p.name.startswith("file:") for p in tmp_path.iterdir())


def test_put_returns_a_fresh_record_bound_to_the_store(tmp_path):
    from rftbench.sweep import ResultStore

    with ResultStore(tmp_path / "s", version="v1") as st:
        rec = st.put("c", {"x": 1}, {"status": "success"}, {"u": np.arange(2.0)})
    assert rec.cached is False and rec.stale is False
    assert rec.store_path == tmp_path / "s"
    assert rec.arrays["u"].tolist() == [0.0, 1.0]
