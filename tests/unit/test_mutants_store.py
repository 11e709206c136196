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
