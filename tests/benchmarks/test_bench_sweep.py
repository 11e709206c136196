"""Sweep machinery benchmarks: pool speed-up, store overhead per point, resume time.

Gated as ratios against a baseline measured in the same run (machines are noisy, 2 cores):

* process pool (2 workers) >= 1.7x over serial, for 8 points of a few seconds of real CPU
  work each (the ``_selftest`` runner's pure-Python loop; not sleep).  Under
  ``--benchmark-disable`` the points are tiny and only agreement is checked: the speed-up
  gate needs the full-size run.
* store overhead < 5 ms per point (sweep with a store minus the same sweep without one).
* resuming a finished 1,000-point sweep < 2 s.

The two wall-time targets are gated in recorded runs only (``--benchmark-enable``); in CI
smoke mode (``--benchmark-disable``) the same runs gate on what they must do: every point
computed and its arrays written once, the resume computing nothing from a full store.
"""
from __future__ import annotations

import os
import time

import pytest

from rftbench.sweep import run_sweep

@pytest.fixture(autouse=True)
def _pinned_code_version(monkeypatch):
    """Pin the code version (parent and spawned workers): an edit of the source tree during
    the run must not turn points into version-mismatch errors."""
    from rftbench.sweep.store import code_version

    monkeypatch.setenv("RFTBENCH_CODE_VERSION", "bench-sweep")
    code_version.cache_clear()
    yield
    monkeypatch.delenv("RFTBENCH_CODE_VERSION")
    code_version.cache_clear()


#: LCG iterations per point in the full-size speed-up benchmark (~2-3 s of CPU on this machine).
FULL_WORK = 25_000_000


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def _spec(n, work, size=0):
    return {"command": "_selftest", "fixed": {"work": work, "size": size},
            "axes": {"seed": list(range(1, n + 1))}}


def _busy_seconds() -> float:
    """CPU-seconds the whole machine has been busy (``/proc/stat``); 0 where unavailable."""
    try:
        with open("/proc/stat") as fh:
            fields = [int(v) for v in fh.readline().split()[1:]]
    except (OSError, ValueError):
        return 0.0
    idle = fields[3] + (fields[4] if len(fields) > 4 else 0)  # idle + iowait
    return (sum(fields[:8]) - idle) / os.sysconf("SC_CLK_TCK")


def _own_seconds() -> float:
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def _others(fn):
    """Run ``fn``; return (result, wall, cores used by *other* processes, cores used by us).

    Core counts are averages over the call.  Pool workers are reaped at shutdown, so their
    CPU time is in ``children_*``.
    """
    b0, o0, t0 = _busy_seconds(), _own_seconds(), time.perf_counter()
    out = fn()
    wall = time.perf_counter() - t0
    own = _own_seconds() - o0
    others = max(0.0, (_busy_seconds() - b0) - own) / wall
    return out, wall, others, own / wall


def test_pool_speedup_over_serial(benchmark):
    full = not benchmark.disabled
    spec = _spec(8, FULL_WORK if full else 20_000)
    serial, t_serial, busy_s, own_s = _others(lambda: run_sweep(spec, store=None, jobs=1))
    pool, t_pool, busy_p, own_p = _others(lambda: benchmark.pedantic(
        run_sweep, args=(spec,), kwargs={"store": None, "jobs": 2}, rounds=1, iterations=1))
    assert all(r.ok for r in serial.records + pool.records), [r.message for r in pool if not r.ok]
    assert [r.result["lcg"] for r in pool] == [r.result["lcg"] for r in serial]
    speedup = t_serial / t_pool
    benchmark.extra_info.update(points=8, work=spec["fixed"]["work"], serial_s=t_serial,
                                pool_s=t_pool, speedup=speedup, cpus=os.cpu_count(),
                                other_cores_serial=busy_s, other_cores_pool=busy_p,
                                own_cores_serial=own_s, own_cores_pool=own_p)
    if full:
        assert min(r.result["wall_time"] for r in serial) > 1.0  # "a few seconds" per point
        if (os.cpu_count() or 1) < 2 or max(busy_s, busy_p) > 0.3:
            pytest.skip(f"speed-up gate needs 2 idle cores: other processes used "
                        f"{busy_s:.2f} / {busy_p:.2f} cores during the serial / pool runs "
                        f"(measured {speedup:.2f}x)")
        assert speedup >= 1.7, f"pool {t_pool:.2f} s vs serial {t_serial:.2f} s"


def test_store_overhead_per_point(benchmark, tmp_path):
    n = 400
    spec = _spec(n, 0, size=16)  # each point also writes a small npz
    _, t_bare = _timed(lambda: run_sweep(spec, store=None, jobs=1))
    res, t_store = _timed(lambda: benchmark.pedantic(
        run_sweep, args=(spec,), kwargs={"store": tmp_path / "s", "jobs": 1}, rounds=1,
        iterations=1))
    assert res.computed == n
    per_point = (t_store - t_bare) / n
    benchmark.extra_info.update(points=n, bare_s=t_bare, store_s=t_store,
                                overhead_ms_per_point=1e3 * per_point)
    stored = sorted((tmp_path / "s").rglob("*.npz"))
    assert len(stored) == n, len(stored)          # every point's arrays written, once
    if not benchmark.disabled:                    # wall time: recorded runs only, never CI
        assert per_point < 5e-3, f"{1e3 * per_point:.2f} ms per point"


def test_resume_finished_1000_point_sweep(benchmark, tmp_path):
    spec = _spec(1000, 0)
    first = run_sweep(spec, store=tmp_path / "s", jobs=1)
    assert first.computed == 1000
    res, t = _timed(lambda: benchmark.pedantic(
        run_sweep, args=(spec,), kwargs={"store": tmp_path / "s", "jobs": 1}, rounds=1,
        iterations=1))
    assert res.computed == 0 and res.cached == 1000
    benchmark.extra_info.update(points=1000, resume_s=t)
    if not benchmark.disabled:                    # wall time: recorded runs only, never CI
        assert t < 2.0, f"resume took {t:.2f} s"


@pytest.mark.parametrize("n", [1000])
def test_resume_needs_no_worker_start(n, tmp_path):
    """Nothing to compute: no executor is started at all (cheap resume even with --jobs)."""
    spec = _spec(n, 0)
    run_sweep(spec, store=tmp_path / "s", jobs=1)
    res = run_sweep(spec, store=tmp_path / "s", jobs=2)
    assert res.executor == "none" and res.computed == 0
