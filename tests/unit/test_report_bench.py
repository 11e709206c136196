"""The Performance report section's reading of pytest-benchmark JSON files
(rftbench/report/compute/bench.py, rendered by rftbench/report/render/bench.py)."""
from __future__ import annotations

import json
import os

from rftbench.report.compute import bench as sb
from rftbench.report.context import ReportContext
from rftbench.report.render.bench import baseline_lines


def _doc(names):
    return {"machine_info": {"cpu": {"brand_raw": "TestCPU", "count": 2}, "system": "Linux",
                             "release": "x", "python_version": "3.11.0"},
            "commit_info": {"id": "abcdef1234567890", "dirty": True},
            "datetime": "2026-01-01T00:00:00", "version": "5.2.3",
            "benchmarks": [{"name": n, "fullname": f"tests/benchmarks/test_x.py::{n}",
                            "stats": {"mean": 0.5, "stddev": 0.1, "rounds": 3},
                            "extra_info": {"steps": 10, "rel_error": 1.5e-4, "case": "6",
                                           "step_control": {"rtol": 1e-6}}}
                           for n in names]}


def test_newest_file_by_run_number_then_mtime(tmp_path):
    d = tmp_path / "Linux-CPython-3.11-64bit"
    d.mkdir()
    for i, name in enumerate(["0002_new.json", "0001_baseline.json", "0010_later.json"]):
        p = d / name
        p.write_text(json.dumps(_doc([name])))
        os.utime(p, (1000 - i, 1000 - i))       # mtimes disagree with the run numbers
    files = sb.benchmark_files(tmp_path)
    assert [f.name for f in files] == ["0001_baseline.json", "0002_new.json", "0010_later.json"]


def test_table_lists_every_benchmark_with_machine_and_info(tmp_path, monkeypatch):
    d = tmp_path / "m"
    d.mkdir()
    (d / "0001_baseline.json").write_text(json.dumps(_doc(["test_a", "test_b"])))
    monkeypatch.setattr(sb, "benchmark_files", lambda root=None, _f=sb.benchmark_files: _f(tmp_path))
    ctx = ReportContext(out=tmp_path / "out", quick=True)
    text = "\n".join(baseline_lines(sb.compute_baseline(ctx)))
    assert "TestCPU" in text and "abcdef123456" in text and "dirty" in text
    assert "`test_x::test_a`" in text and "`test_x::test_b`" in text
    assert "steps=10" in text and "rel_error=0.00015" in text and "rtol 1e-06" in text
    assert "case=" not in text                    # redundant keys are dropped
    assert ctx.matrix and ctx.matrix[0]["passed"]


def test_missing_baseline_is_reported_not_invented(tmp_path, monkeypatch):
    monkeypatch.setattr(sb, "benchmark_files", lambda root=None: [])
    ctx = ReportContext(out=tmp_path, quick=True)
    text = "\n".join(baseline_lines(sb.compute_baseline(ctx)))
    assert "Not available yet" in text and not ctx.matrix


def test_work_precision_figure_renders_every_formulation(tmp_path):
    """The work-precision figure with planted points for more formulations than markers and a
    formulation only in the total-error panel: it is drawn (a name error in this renderer, a
    stale ``markers`` after the marker helper was introduced, passed every other test and
    ended the quick report)."""
    from types import SimpleNamespace

    from rftbench.report.render import MARKERS
    from rftbench.report.render.bench import _wp_figure

    names = [f"m{i}" for i in range(len(MARKERS) + 2)]
    time_wp = {m: [({"rtol": 10.0 ** -k}, 10.0 ** -k, 0.1 * k) for k in (4, 6, 8)] for m in names}
    total = {m: [(n, 1.0 / n ** 2) for n in (16, 32, 64)] for m in names + ["only_total"]}
    slopes = {m: 2.0 for m in total}
    ctx = SimpleNamespace(figure_path=lambda name: tmp_path / name)
    _wp_figure(ctx, {"n": 32, "ns": [16, 32, 64], "n_ref": 256}, time_wp, total, slopes, [])
    assert (tmp_path / "bench_work_precision.png").stat().st_size > 1000


def test_total_error_reference_is_the_converged_collocation():
    """The total-error study's reference is the collocation's (T2 - T1) <U> at its reference
    size (converged to ~1e-9), not method_a at n_ref, whose own error (1e-4 relative in quick
    mode) floored penalty's total error; method_a only when the collocation is missing."""
    cfg = {"window": (1.0, 2.0), "n_ref": 200}
    coll = [(24, 24, -0.0169115, 1.0, 5), (32, 32, -0.01691158226, 2.0, 5)]
    d, how = sb.total_reference(cfg, coll, -0.0169133)
    assert d == -0.01691158226 and "collocation N x K = 32 x 32" in how
    d, how = sb.total_reference({**cfg, "window": (5.0, 10.0)}, coll, -0.08)
    assert abs(d - 5 * -0.01691158226) < 1e-15
    d, how = sb.total_reference(cfg, None, -0.0169133)
    assert d == -0.0169133 and "method_a N = 200" in how
    assert sb.total_reference(cfg, None, None) == (None, "unavailable")


def test_total_error_ladder_keeps_the_declared_parity():
    """moreau's ladder moves its odd N to the declared even parity (the full report at d6e0591
    fitted 2.67 over N = 16, 25, 50, 100, its N = 25 error 90x the N = 50 one); the others keep
    the section's ladder; a spectral method its declared ladder at half the increment."""
    from rftbench.report.compute.bench import total_ladder
    from rftbench.report.context import formulations, method_ns

    meths = formulations()
    ns = [16, 25, 50, 100, 200]
    assert total_ladder(meths["moreau"], ns, False) == [16, 26, 50, 100, 200]
    for m in ("moreau_links", "method_a", "penalty"):
        assert total_ladder(meths[m], ns, False) == method_ns(meths[m], ns, False), m
    lad = total_ladder(meths["spectral_ct"], ns, False)
    full = method_ns(meths["spectral_ct"], ns, False)
    assert lad[0] == full[0] and len(lad) == len(full)
    assert all(b - a == max((full[1] - full[0]) // 2, 1) for a, b in zip(lad, lad[1:]))


def test_each_benchmark_from_its_newest_saved_run(tmp_path, monkeypatch):
    """A saved run may hold a few benchmarks only: the baseline takes each benchmark from the
    newest run that has it (here b from 0002, a from 0001), and names both runs."""
    d = tmp_path / "m"
    d.mkdir()
    old, new = _doc(["test_a", "test_b"]), _doc(["test_b"])
    new["benchmarks"][0]["stats"]["mean"] = 0.25
    new["commit_info"]["id"] = "fedcba9876543210"
    (d / "0001_baseline.json").write_text(json.dumps(old))
    (d / "0002_partial.json").write_text(json.dumps(new))
    monkeypatch.setattr(sb, "benchmark_files", lambda root=None, _f=sb.benchmark_files: _f(tmp_path))
    ctx = ReportContext(out=tmp_path / "out", quick=True)
    b = sb.compute_baseline(ctx)
    assert [(r["name"], r["run"], r["mean"]) for r in b["rows"]] == [
        ("test_x::test_b", "0002", 0.25), ("test_x::test_a", "0001", 0.5)]
    text = "\n".join(baseline_lines(b))
    assert "each of the 2 benchmarks" in text and "fedcba987654" in text and "abcdef123456" in text
    assert "| `test_x::test_b` | 0002 | 0.25 |" in text
    assert "2 benchmarks from 2 saved runs" in ctx.matrix[0]["detail"]
