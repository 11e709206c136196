"""Helpers shared by the ``test_sweep_*`` modules (real processes, store snapshots).

Kept as a module of its own so the reliability tests do not each re-implement them; it holds
one sanity test of the helpers themselves.
"""
from __future__ import annotations

import hashlib
import json
import os
import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

#: Code version forced on subprocesses and on fixtures, so concurrent edits of the source
#: tree cannot make a resumed run see "stale" records.
TEST_VERSION = "test-sweep-v1"

#: Result keys that legitimately differ between two runs of the same point.
VOLATILE = ("wall_time", "runner_wall_time", "traceback")


def env(version: str = TEST_VERSION) -> dict:
    e = dict(os.environ)
    e["RFTBENCH_CODE_VERSION"] = version
    e.pop("COLUMNS", None)
    return e


def rftbench(*args, cwd=None, version=TEST_VERSION, timeout=120, **kw):
    """Run ``python -m rftbench ARGS`` in a real subprocess."""
    return subprocess.run([sys.executable, "-m", "rftbench", *map(str, args)], cwd=cwd,
                          env=env(version), capture_output=True, text=True, timeout=timeout,
                          **kw)


def write_spec(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def snapshot(folder: Path) -> dict:
    """name -> sha256 of every file under ``folder`` (a store is untouched iff equal)."""
    out = {}
    for f in sorted(Path(folder).rglob("*")):
        if f.is_file():
            out[f.relative_to(folder).as_posix()] = hashlib.sha256(f.read_bytes()).hexdigest()
    return out


def rows(store: Path) -> dict:
    """key -> (created, result JSON) straight from SQLite (read-only)."""
    con = sqlite3.connect(f"file:{Path(store).resolve() / 'results.sqlite'}?mode=ro", uri=True)
    try:
        return {k: (c, r) for k, c, r in con.execute("SELECT key, created, result FROM results")}
    finally:
        con.close()


def stable(result: dict) -> dict:
    return {k: v for k, v in result.items() if k not in VOLATILE}


def same_records(a, b) -> None:
    """Assert two record lists hold identical numbers and arrays, point by point."""
    assert [r.point_key for r in a] == [r.point_key for r in b]
    for ra, rb in zip(a, b):
        assert stable(ra.result) == stable(rb.result), ra.params
        aa, ab = ra.arrays, rb.arrays
        assert (aa is None) == (ab is None)
        if aa is not None:
            assert sorted(aa) == sorted(ab)
            for k in aa:
                np.testing.assert_array_equal(aa[k], ab[k])


@pytest.fixture
def fixed_version(monkeypatch):
    """Force the code version in this process and in the workers it spawns."""
    from rftbench.sweep.store import code_version

    monkeypatch.setenv("RFTBENCH_CODE_VERSION", TEST_VERSION)
    code_version.cache_clear()
    yield TEST_VERSION
    monkeypatch.delenv("RFTBENCH_CODE_VERSION")
    code_version.cache_clear()


def test_snapshot_sees_a_one_byte_change(tmp_path):
    f = tmp_path / "a.bin"
    f.write_bytes(b"abc")
    before = snapshot(tmp_path)
    f.write_bytes(b"abd")
    assert snapshot(tmp_path) != before
    assert json.dumps(before)  # JSON-able, for failure messages
