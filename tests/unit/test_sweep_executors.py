"""Executors agree: serial, process pool and a 2-worker Dask LocalCluster store the same numbers.

Also: a worker process that dies is a stored ``crashed`` point, not a crashed sweep; the
``linear`` runner stores exactly what ``linear_result`` returns.
"""
from __future__ import annotations

import importlib.util

import pytest

from rftbench.sweep import ResultStore, make_executor, run_sweep
from rftbench.sweep.executors import PoolExecutor, SerialExecutor

from test_sweep_support import TEST_VERSION, fixed_version, same_records, stable  # noqa: F401

SPEC = {"name": "agree", "command": "_selftest", "fixed": {"work": 20000, "size": 6},
        "axes": {"x": [0.5, 1.5, 2.5], "seed": [1, 2], "mode": ["ok", "fail", "raise"]}}

HAVE_DASK = importlib.util.find_spec("distributed") is not None


@pytest.fixture(scope="module")
def serial_run(tmp_path_factory):
    from rftbench.sweep.store import code_version

    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("RFTBENCH_CODE_VERSION", TEST_VERSION)
        code_version.cache_clear()
        res = run_sweep(SPEC, store=tmp_path_factory.mktemp("serial") / "s", jobs=1)
    code_version.cache_clear()
    assert res.executor == "serial" and res.computed == 18
    return res


def _stored(path):
    with ResultStore(path, version=TEST_VERSION) as st:
        assert st.verify() == []
        recs = {r.point_key: r for r in st.records()}
        return [recs[k] for k in sorted(recs)]


def test_process_pool_matches_serial(tmp_path, serial_run, fixed_version):
    res = run_sweep(SPEC, store=tmp_path / "s", jobs=2)
    assert res.executor == "pool" and res.workers == 2
    same_records(res.records, serial_run.records)
    same_records(_stored(tmp_path / "s"), _stored(serial_run.store))
    assert {r.status for r in res} == {"success", "failed", "error"}


@pytest.mark.skipif(not HAVE_DASK, reason="dask[distributed] not installed "
                    "(optional extra: pip install 'rftbench[dask]'; .ci/run installs it)")
def test_dask_local_cluster_matches_serial(tmp_path, serial_run, fixed_version):
    res = run_sweep(SPEC, store=tmp_path / "s", dask_local=2)
    assert res.executor == "dask" and res.workers == 2
    same_records(res.records, serial_run.records)
    same_records(_stored(tmp_path / "s"), _stored(serial_run.store))


def test_a_dying_worker_is_a_crashed_point_and_the_sweep_goes_on(tmp_path, fixed_version):
    spec = {"command": "_selftest", "axes": {"x": [1.0, 2.0, 3.0], "mode": ["ok", "crash"]}}
    res = run_sweep(spec, store=tmp_path / "s", jobs=2)
    status = {(r.params["x"], r.params["mode"]): r.status for r in res}
    assert status == {(x, m): ("success" if m == "ok" else "crashed")
                      for x in (1.0, 2.0, 3.0) for m in ("ok", "crash")}
    ok = [r for r in res if r.ok]
    assert [r.result["value"] for r in ok] == [
        r.result["value"] for r in run_sweep({"command": "_selftest",
                                              "axes": {"x": [1.0, 2.0, 3.0]}},
                                             store=None, jobs=1)]
    again = run_sweep(spec, store=tmp_path / "s", jobs=2)
    # crashed points are recorded (provenance) but are not results: a rerun recomputes them
    # (and only them); the successful points come from the store
    assert (again.computed, again.cached) == (3, 3)
    assert {(r.params["x"], r.params["mode"]): r.cached for r in again} == {
        (x, m): m == "ok" for x in (1.0, 2.0, 3.0) for m in ("ok", "crash")}


def test_linear_runner_stores_linear_result(tmp_path):
    from rftbench.api import linear_theory

    res = run_sweep({"command": "linear", "axes": {"case": ["6"], "k_max": [4, 12]}},
                    store=tmp_path / "s", jobs=1)
    for rec in res:
        direct = linear_theory("6", rec.params["k_max"]).to_dict()
        direct.pop("wall_time_s")
        assert rec.ok and rec.arrays is None
        got = stable(rec.result)
        for k, v in direct.items():
            assert got[k] == v, k


def test_executor_selection():
    assert isinstance(make_executor(jobs=1), SerialExecutor)
    assert isinstance(make_executor(jobs=3), PoolExecutor)
    assert make_executor(n_tasks=1).name == "serial"  # never more workers than points
    for kw, msg in [({"dask": "tcp://x:1", "dask_local": 2}, "mutually exclusive"),
                    ({"jobs": 2, "dask_local": 2}, "do not combine"),
                    ({"jobs": 0}, "positive integer"),
                    ({"dask_local": 0}, "positive integer"),
                    ({"dask": " "}, "non-empty")]:
        with pytest.raises(ValueError, match=msg):
            make_executor(**kw)


@pytest.mark.skipif(not HAVE_DASK, reason="dask[distributed] not installed "
                    "(optional extra: pip install 'rftbench[dask]'; .ci/run installs it)")
def test_dask_scheduler_address(tmp_path, serial_run, fixed_version):
    """``--dask ADDRESS``: an existing scheduler, here a LocalCluster started by the test."""
    import logging

    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=None, silence_logs=logging.ERROR) as cluster:
        res = run_sweep(SPEC, store=tmp_path / "s", dask=cluster.scheduler_address)
    assert res.executor == "dask" and res.workers == 1
    same_records(res.records, serial_run.records)


def test_missing_dask_is_a_usage_error_before_the_store_is_touched(tmp_path, monkeypatch):
    import importlib.util as iu

    real = iu.find_spec
    monkeypatch.setattr(iu, "find_spec",
                        lambda name, *a: None if name == "distributed" else real(name, *a))
    with pytest.raises(ValueError, match=r"pip install 'rftbench\[dask\]'"):
        run_sweep(SPEC, store=tmp_path / "s", dask_local=2)
    assert not (tmp_path / "s").exists()


def test_run_points_matches_the_sweep_and_reads_the_store(tmp_path, serial_run, fixed_version):
    """``run_points`` (an explicit point list, the report's ``prefetch_points``): the same
    records as the sweep of those points, in the order given (a repeated point computed
    once), in a pool of 2; a second call computes nothing."""
    from rftbench.sweep import run_points

    pts = [dict(r.params) for r in serial_run.records][::-1]
    recs = run_points(SPEC["command"], pts + pts[:2], store=tmp_path / "s", jobs=2)
    same_records(recs, serial_run.records[::-1] + serial_run.records[::-1][:2])
    with ResultStore(tmp_path / "s", version=TEST_VERSION) as st:
        assert len(st.records(all_versions=True)) == len(pts)     # the repeats once
    again = run_points(SPEC["command"], pts, store=tmp_path / "s", jobs=2)
    assert [r.key for r in again] == [r.key for r in recs[:len(pts)]]
    assert all(r.cached for r in again if r.ok)
