"""Kill and resume, with real processes: SIGKILL a running sweep part-way, then run it again.

Every point finished before the kill must be kept and not recomputed (same row, same
``created`` stamp), no record may be corrupt, and the final results must equal those of an
uninterrupted run.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from rftbench.sweep import ResultStore, run_sweep

from test_sweep_support import (TEST_VERSION, env, fixed_version, rftbench, rows,  # noqa: F401
                                same_records, write_spec)

N_POINTS = 12
SPEC = f"""
name = "resume"
command = "_selftest"
[fixed]
sleep = 0.12
size = 5
work = 2000
[axes]
seed = [11, 12]
x = {{ start = 0.0, stop = 1.0, num = {N_POINTS // 2} }}
"""


def _wait_for_rows(store, at_least, proc, timeout=60.0):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if proc.poll() is not None:
            pytest.fail(f"sweep ended before it could be killed: {proc.stderr.read()}")
        try:
            if (store / "results.sqlite").exists() and len(rows(store)) >= at_least:
                return
        except Exception:  # noqa: BLE001 - the database may be mid-creation
            pass
        time.sleep(0.02)
    pytest.fail("sweep made no progress")


def _group_gone(pgid, timeout=10.0) -> bool:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.1)
    return False


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    """The same sweep run once without interruption (serial, in this process)."""
    from rftbench.sweep.store import code_version

    folder = tmp_path_factory.mktemp("clean")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("RFTBENCH_CODE_VERSION", TEST_VERSION)
        code_version.cache_clear()
        res = run_sweep(write_spec(folder / "resume.toml", SPEC), store=folder / "store", jobs=1)
    code_version.cache_clear()
    return res


@pytest.mark.parametrize("jobs", [1, 2], ids=["serial", "pool"])
def test_sigkill_then_resume_keeps_finished_points(tmp_path, jobs, fixed_version,
                                                   uninterrupted):
    spec = write_spec(tmp_path / "resume.toml", SPEC)
    store = tmp_path / "store"
    proc = subprocess.Popen([sys.executable, "-m", "rftbench", "sweep", "run", str(spec),
                             "--store", str(store), "--jobs", str(jobs)], env=env(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        _wait_for_rows(store, 3, proc)
        os.kill(proc.pid, signal.SIGKILL)  # the parent only: workers must notice and exit
        proc.wait(10)
        workers_exited = _group_gone(proc.pid)
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.stderr.close()
    assert workers_exited, "pool workers outlived their killed parent"

    before = rows(store)
    assert 3 <= len(before) < N_POINTS, f"{len(before)} points done: kill came too late"
    with ResultStore(store, version=TEST_VERSION) as st:
        assert st.verify() == []
        for rec in st.records():
            assert rec.ok and rec.arrays["v"].shape == (5,)

    out = rftbench("sweep", "run", spec, "--store", store, "--jobs", jobs, "--json")
    assert out.returncode == 0, out.stderr
    assert out.stderr == ""  # the progress bar is silent when stderr is not a terminal
    summary = json.loads(out.stdout)
    assert summary["cached"] == len(before)
    assert summary["computed"] == N_POINTS - len(before)
    after = rows(store)
    assert len(after) == N_POINTS
    for key, row in before.items():
        assert after[key] == row  # same created stamp and JSON: kept, not recomputed

    resumed = run_sweep(spec, store=store, jobs=1)
    assert resumed.computed == 0
    same_records(resumed.records, uninterrupted.records)
    assert [r.key for r in resumed] == [r.key for r in uninterrupted]
