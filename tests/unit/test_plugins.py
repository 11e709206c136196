"""Plugin formulations through the entry-point group ``rftbench.formulations``: loaded from a
test distribution (a temporary ``*.dist-info`` with ``entry_points.txt`` on ``sys.path``, read
by :mod:`importlib.metadata`), usable by name everywhere (CLI, sweeps with the spawn process
pool), entered in the store's code version; bad plugins are one-line warnings naming them."""
from __future__ import annotations

import json
import sys
import warnings
from pathlib import Path

import pytest

import rftbench.formulations as F
from rftbench.cli import main
from rftbench.sweep import run_sweep
from rftbench.sweep.store import code_version

EXAMPLE_SRC = Path(__file__).resolve().parents[2] / "examples" / "plugin" / "src"
EXAMPLE_EPS = {"example_method_a": "rftbench_example_plugin:ExampleMethodA",
               "example_broken": "rftbench_example_plugin.broken:BrokenDeclaredOrder"}


def make_distribution(root: Path, name: str, version: str, entry_points: dict) -> Path:
    """A minimal installed distribution: ``root/NAME-VERSION.dist-info`` with METADATA and the
    ``rftbench.formulations`` entry points."""
    d = root / f"{name.replace('-', '_')}-{version}.dist-info"
    d.mkdir(parents=True)
    (d / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: {version}\n")
    (d / "entry_points.txt").write_text(
        "[rftbench.formulations]\n" + "".join(f"{k} = {v}\n" for k, v in entry_points.items()))
    return d


@pytest.fixture
def plugin_env(tmp_path, monkeypatch):
    """Put the example plugin's source and a test distribution declaring its entry points on
    sys.path; undo the registration afterwards."""
    before = dict(F.FORMULATIONS)
    monkeypatch.syspath_prepend(str(EXAMPLE_SRC))
    make_distribution(tmp_path / "site", "rftbench-example-plugin", "0.1.0", EXAMPLE_EPS)
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    code_version.cache_clear()

    def load(**extra_eps):
        if extra_eps:
            make_distribution(tmp_path / "site", "rftbench-bad-plugins", "9.9", extra_eps)
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            F.load_plugins()
        return [str(x.message) for x in w]

    yield load
    F.FORMULATIONS.clear()
    F.FORMULATIONS.update(before)
    F.PLUGINS.clear()
    code_version.cache_clear()
    for m in [m for m in sys.modules if m.startswith(("rftbench_example_plugin", "_rftb_bad"))]:
        del sys.modules[m]


def test_plugin_registered_with_provenance(plugin_env, capsys):
    base_version = code_version()
    assert plugin_env() == []
    assert {"example_method_a", "example_broken"} <= set(F.FORMULATIONS)
    info = F.PLUGINS["example_method_a"]
    assert (info.distribution, info.version) == ("rftbench-example-plugin", "0.1.0")
    assert len(info.source_sha256) == 64
    code_version.cache_clear()
    v = code_version()
    assert v.startswith(base_version + "+plugins.")
    # rftbench methods lists it (with its provenance), --method works on the CLI
    assert main(["methods", "--json"]) == 0
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)["methods"]}
    assert rows["example_method_a"]["plugin"]["distribution"] == "rftbench-example-plugin"
    assert rows["method_a"]["plugin"] is None
    assert rows["example_method_a"]["tuning"]["ns_quick"] == [8, 16, 32, 64, 128]
    assert main(["simulate", "wave", "--method", "example_method_a", "--n", "16", "--t-end",
                 "0.01", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "success" and out["method"] == "example_method_a"


def test_plugin_source_change_changes_code_version(plugin_env, tmp_path, monkeypatch):
    """The source hash covers the plugin package: an edited copy gives another code version."""
    import shutil

    plugin_env()
    code_version.cache_clear()
    v1 = code_version()
    F.FORMULATIONS.pop("example_method_a")
    F.FORMULATIONS.pop("example_broken")
    F.PLUGINS.clear()
    for m in [m for m in sys.modules if m.startswith("rftbench_example_plugin")]:
        del sys.modules[m]
    copy = tmp_path / "edited"
    shutil.copytree(EXAMPLE_SRC, copy)
    with open(copy / "rftbench_example_plugin" / "__init__.py", "a") as fh:
        fh.write("\n# edited\n")
    monkeypatch.syspath_prepend(str(copy))
    F.load_plugins()
    code_version.cache_clear()
    assert F.PLUGINS["example_method_a"].source_sha256 != "" and code_version() != v1


def test_plugin_in_spawned_pool_workers(plugin_env, tmp_path):
    """run_sweep(jobs=2): the spawn workers import rftbench.formulations, load the plugin
    themselves, and stamp the same code version (with the plugin) as the parent."""
    plugin_env()
    code_version.cache_clear()
    spec = {"command": "simulate",
            "fixed": {"case": "wave", "n": 16, "t_end": 0.01, "rtol": 1e-6},
            "axes": {"method": ["example_method_a", "method_a"]}}
    res = run_sweep(spec, store=tmp_path / "store", jobs=2)
    assert res.executor == "pool"
    assert [r.result["status"] for r in res.records] == ["success", "success"], \
        [r.result.get("message") for r in res.records]
    assert {r.code_version for r in res.records} == {code_version()}
    assert "+plugins." in code_version()
    assert res.records[0].params["method"] == "example_method_a"


def test_bad_plugins_warn_and_the_rest_works(plugin_env, tmp_path, monkeypatch):
    mods = tmp_path / "mods"
    mods.mkdir()
    (mods / "_rftb_bad.py").write_text(
        "from rftbench.formulations.method_a import MethodA\n"
        "class Modes(MethodA):\n"
        "    name = 'bad_modes'\n"
        "    step_modes = frozenset({'dt', 'magic'})\n"
        "class Clash(MethodA):\n"
        "    name = 'method_a'\n"
        "class Other(MethodA):\n"
        "    name = 'something_else'\n"
        "NOT_A_CLASS = 3\n")
    monkeypatch.syspath_prepend(str(mods))
    msgs = plugin_env(bad_modes="_rftb_bad:Modes", method_a="_rftb_bad:Clash",
                      ghost="no_such_module_rftb:Cls", mismatch="_rftb_bad:Other",
                      notaclass="_rftb_bad:NOT_A_CLASS")
    assert len(msgs) == 5, msgs
    by = {n: [m for m in msgs if f"'{n}'" in m] for n in
          ("bad_modes", "method_a", "ghost", "mismatch", "notaclass")}
    assert all(len(v) == 1 for v in by.values()), msgs
    assert all("\n" not in m and "rftbench-bad-plugins" in m for m in msgs)
    assert "unknown step mode" in by["bad_modes"][0]
    assert "clashes with a built-in" in by["method_a"][0]
    assert "failed to import" in by["ghost"][0]
    assert "differs from the entry-point name" in by["mismatch"][0]
    assert "not a Formulation" in by["notaclass"][0]
    # nothing of them registered, the built-in untouched, the good plugin still there
    assert not {"bad_modes", "ghost", "mismatch", "notaclass", "something_else"} & set(F.FORMULATIONS)
    assert F.FORMULATIONS["method_a"].__module__ == "rftbench.formulations.method_a"
    assert "example_method_a" in F.FORMULATIONS


def test_example_plugin_passes_and_broken_fails_the_battery(plugin_env, capsys):
    """The example plugin passes the quick battery through ``rftbench verify``; the broken one
    (first-order closures declared second order) fails, with the failing checks named."""
    from rftbench.testing import check_formulation

    plugin_env()
    assert main(["verify", "--method", "example_method_a", "--quick", "--json"]) == 0
    good = json.loads(capsys.readouterr().out)
    assert good["passed"] and good["n_failed"] == 0, good["failed"]
    bad = check_formulation(F.FORMULATIONS["example_broken"], quick=True,
                            only=["space order", "swimming"])
    assert not bad.passed
    # measured order ~1 against the declared 2; the linear limit's Richardson in N with the
    # wrong order misses <U>_lin by more than its (wrongly scaled) error estimate
    assert set(bad.failed) == {"space order", "linear limit U/eps^2 -> <U>_lin"}, bad.to_text()
    assert abs(bad.row("space order").value - 1.0) <= 0.15


def test_report_sections_include_plugins(plugin_env):
    """The Table, the work-precision study and the battery section iterate the registry: a
    loaded plugin enters each (quick and full), at its declared tuning."""
    from types import SimpleNamespace

    from rftbench.report.compute.battery import battery_methods, compute_battery
    from rftbench.report.compute.sim import step_options, table_plan
    from rftbench.report.render.battery import render_battery

    plugin_env()
    meths = F.FORMULATIONS
    for quick in (True, False):
        plan = table_plan(meths, quick)
        assert "example_method_a" in plan and "example_broken" in plan
        assert plan["example_method_a"] == ([25, 50, 100] if quick else [50, 100, 200, 400])
        assert "example_method_a" in battery_methods(quick)
    assert set(table_plan(meths, False)) == set(meths)            # full report: every one
    assert "method_b" not in table_plan(meths, True)              # quick: the costly one out
    assert set(battery_methods(False)) == set(meths)
    assert "method_a" not in battery_methods(True)                # quick: plugins only
    assert step_options(meths, "example_method_a", False) == {"rtol": 1e-9}

    checks = []
    canned = {"status": "success", "passed": False, "failed": ["space order"],
              "wall_time_s": 1.0, "rows": [{"check": "space order", "value": 1.0,
                                            "passed": False, "detail": "declared 2"}]}
    ctx = SimpleNamespace(quick=True, compute=lambda cmd, p: (canned, None),
                          prefetch_points=lambda cmd, points: None,
                          check=lambda *a: checks.append(a))
    d = compute_battery(ctx)
    assert [m["method"] for m in d["methods"]] == battery_methods(True)
    assert ("example_method_a", "battery: space order", 1.0, False, "declared 2") in checks
    text = render_battery(ctx, d)
    assert "`example_method_a` | plugin" in text and "**FAIL**" in text
