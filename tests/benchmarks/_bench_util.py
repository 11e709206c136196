"""Helpers shared by the benchmark modules (imported as ``_bench_util``: pytest puts this folder
on ``sys.path`` for its test modules)."""
from __future__ import annotations

import time

import pytest


def timed_once(benchmark, fn) -> dict:
    """One round of ``fn()`` under ``benchmark``; ``{"res", "cpu" (time.process_time), "wall"}``."""
    out = {}

    def run():
        t, w = time.process_time(), time.perf_counter()
        out["res"] = fn()
        out["cpu"], out["wall"] = time.process_time() - t, time.perf_counter() - w
        return out["res"]

    benchmark.pedantic(run, rounds=1, iterations=1, warmup_rounds=0)
    return out


def cached_against_fresh(benchmark, points, solve, clear, built_class, rel) -> dict:
    """A sweep through a built-once cache against fresh builds, in one run.

    ``solve(point, cached)`` solves one point (``cached=False``: a fresh build); the fresh sweep
    runs first, ``clear()`` before each of its points and before the cached sweep, which runs
    under ``benchmark``.  Builds are counted on ``built_class.__init__``.  Gated: one build for
    the whole cached sweep, a fresh build per fresh point, equal statuses, iterations and
    mean speeds (relative ``rel``).  Returns the ``extra_info`` entries: CPU seconds per point
    (``time.process_time``), iterations, speeds, builds and ``cpu_ratio_cached_vs_fresh`` (the
    cached points after the first, which builds, against the fresh mean)."""
    builds = []
    real = built_class.__init__

    def counting(self, *a, **k):
        builds.append(1)
        real(self, *a, **k)

    def sweep(cached):
        out = []
        for p in points:
            if not cached:
                clear()
            t = time.process_time()
            r = solve(p, cached)
            out.append((time.process_time() - t, r))
        return out

    res = {}

    def run():
        res["cached"] = sweep(True)

    built_class.__init__ = counting
    try:
        fresh = sweep(False)
        n_fresh = len(builds)
        clear()
        benchmark.pedantic(run, rounds=1, iterations=1, warmup_rounds=0)
    finally:
        built_class.__init__ = real
    cached = res["cached"]
    assert n_fresh == len(points) and len(builds) - n_fresh == 1, (n_fresh, len(builds))
    for (_, rc), (_, rf) in zip(cached, fresh):
        assert str(rc.status) == str(rf.status) == "success", (rc.status, rf.status)
        assert rc.iterations == rf.iterations
        assert rc.mean_speed == pytest.approx(rf.mean_speed, rel=rel, abs=0)
    cpu_c, cpu_f = [t for t, _ in cached[1:]], [t for t, _ in fresh]
    return {"cpu_fresh_s": cpu_f, "cpu_cached_s": [t for t, _ in cached],
            "iterations": [r.iterations for _, r in cached],
            "mean_speeds": [r.mean_speed for _, r in cached], "builds_cached_sweep": len(builds) - n_fresh,
            "cpu_ratio_cached_vs_fresh": (sum(cpu_c) / len(cpu_c)) / (sum(cpu_f) / len(cpu_f))}


def against_baseline(benchmark, runs, rec, variant, baseline, step_status="Solve_Succeeded",
                     gate_baseline=True):
    """Record ``rec`` (``runs[config, variant]``, ``extra_info``), gate its ``status``
    ``success`` and ``step_status`` at every step (``return_status_per_step``; not for the
    baseline itself unless ``gate_baseline``), and return the ``baseline`` run's record of the
    same configuration with the in-run ratios (CPU, wall, iterations) added to ``extra_info``
    (``None`` for the baseline itself; skip if the baseline did not run first)."""
    runs[rec["config"], variant] = rec
    benchmark.extra_info.update(rec)
    if variant != baseline or gate_baseline:
        assert str(rec["status"]) == "success", rec
        assert all(r == step_status for r in rec["return_status_per_step"]), rec
    if variant == baseline:
        return None
    base = runs.get((rec["config"], baseline))
    if base is None:
        pytest.skip(f"the {baseline!r} run of this configuration did not run first (selected alone?)")
    benchmark.extra_info.update({f"cpu_ratio_vs_{baseline}": rec["cpu_s"] / base["cpu_s"],
                                 f"wall_ratio_vs_{baseline}": rec["wall_s"] / base["wall_s"],
                                 f"iter_ratio_vs_{baseline}": rec["iterations"] / base["iterations"]})
    return base
