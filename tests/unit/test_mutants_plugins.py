"""Sharper tests of the plugin loader (``rftbench/formulations/__init__.py``), written against
the seeded mutation sample of ``reference/mutation/summary.md`` (40 of 159, seed 13: 17
survivors).  ``tests/unit/test_plugins.py`` drives the loader through the example plugin;
these check what it left open, against values computed here: the source hash over a planted
package and a planted module, the one-line exception text, and the warnings' text, category
and reported location (``stacklevel``)."""
from __future__ import annotations

import hashlib
import sys
import warnings
from pathlib import Path
from types import SimpleNamespace

import pytest

import rftbench.formulations as F
from rftbench.formulations.method_a import MethodA


def _expected_hash(pairs):
    h = hashlib.sha256()
    for rel, data in pairs:
        h.update(rel.encode() + b"\0" + data + b"\0")
    return h.hexdigest()


@pytest.fixture
def planted(tmp_path, monkeypatch):
    """A package ``_rftb_hpkg`` (``__init__``, ``sub``, ``deep/more``) and a top-level module
    ``_rftb_hmod`` on sys.path, imported; removed from sys.modules afterwards."""
    pkg = tmp_path / "_rftb_hpkg"
    (pkg / "deep").mkdir(parents=True)
    files = {"__init__.py": b"X = 1\n", "sub.py": b"Y = 2\n", "deep/more.py": b"Z = 3\n",
             "deep/__init__.py": b""}
    for rel, data in files.items():
        (pkg / rel).write_bytes(data)
    (tmp_path / "_rftb_hmod.py").write_bytes(b"W = 4\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    import importlib
    importlib.import_module("_rftb_hpkg.sub")
    importlib.import_module("_rftb_hmod")
    yield files
    for m in [m for m in sys.modules if m.startswith(("_rftb_hpkg", "_rftb_hmod"))]:
        del sys.modules[m]


def test_source_hash_covers_the_whole_top_package_and_a_lone_module(planted):
    """A class in ``_rftb_hpkg.sub`` is hashed over every ``.py`` file of its top-level
    package (relative path and bytes, sorted by path); a top-level module over its own file."""
    pairs = sorted((rel, data) for rel, data in planted.items())
    assert F._source_hash("_rftb_hpkg.sub") == _expected_hash(pairs)
    assert F._source_hash("_rftb_hpkg.sub") != _expected_hash([("sub.py", b"Y = 2\n")])
    assert F._source_hash("_rftb_hmod") == _expected_hash([("_rftb_hmod.py", b"W = 4\n")])
    assert F._source_hash("_rftb_not_imported") == hashlib.sha256().hexdigest()


def test_one_line_text():
    assert F._one_line(ValueError("")) == "ValueError"
    assert F._one_line(KeyError()) == "KeyError"
    assert F._one_line(OSError("  first\nsecond")) == "OSError: first"


def _at_the_caller(w):
    """The warning is reported at the caller of ``load_plugins`` (stacklevel 2), not inside
    the package: this file, or under mutmut 3 its trampoline (which calls the mutated
    function and so is one frame up)."""
    assert not w.filename.replace("\\", "/").endswith("formulations/__init__.py"), w.filename
    if "mutmut" not in w.filename:
        assert w.filename == __file__


def _caught(fn):
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        fn()
    return w


def test_unreadable_entry_points_warn_once_at_the_caller(monkeypatch):
    """Broken metadata: one RuntimeWarning with the group and the one-line cause, reported at
    the caller of ``load_plugins`` (stacklevel 2), and the registry is returned unchanged."""
    def boom(**kw):
        raise OSError("metadata unreadable")
    monkeypatch.setattr(F._metadata, "entry_points", boom)
    before = dict(F.PLUGINS)
    w = _caught(F.load_plugins)
    assert len(w) == 1 and w[0].category is RuntimeWarning
    assert str(w[0].message) == ("rftbench: cannot read the rftbench.formulations entry "
                                 "points: OSError: metadata unreadable")
    _at_the_caller(w[0])
    assert F.PLUGINS == before


def test_a_skipped_plugin_warns_at_the_caller(monkeypatch):
    ep = SimpleNamespace(name="_rftb_skip", value="pkg:Cls", dist=None)
    monkeypatch.setattr(F._metadata, "entry_points", lambda **kw: [ep])

    def refuse(e):
        raise RuntimeError(f"planted refusal of {e.name}")
    monkeypatch.setattr(F, "_load_one", refuse)
    w = _caught(F.load_plugins)
    assert len(w) == 1 and w[0].category is RuntimeWarning
    assert str(w[0].message) == "rftbench: planted refusal of _rftb_skip"
    _at_the_caller(w[0])


def _ep(name, loaded, dist=None):
    return SimpleNamespace(name=name, value=f"planted:{name}", dist=dist, load=lambda: loaded)


def test_load_one_messages_name_the_plugin_and_its_distribution():
    """Without a distribution the message says '?' for its name and version; a class whose
    ``name`` differs from the entry point's is named in the refusal."""
    with pytest.raises(RuntimeError) as e:
        F._load_one(_ep("method_a", MethodA))
    assert str(e.value) == ("plugin formulation 'method_a' (planted:method_a, distribution ? ?):"
                            " the name clashes with a built-in formulation; skipped")

    class Other(MethodA):
        name = "_rftb_other"
    before = dict(F.FORMULATIONS)
    with pytest.raises(RuntimeError) as e:
        F._load_one(_ep("_rftb_entry", Other))
    assert "the class's name '_rftb_other' differs from the entry-point name" in str(e.value)
    assert F.FORMULATIONS == before


def test_a_plugin_that_registers_itself_is_loaded_once():
    """A plugin module that decorates its class with ``@register`` puts it in the registry
    while it is imported (``ep.load()``); the loader then takes it as it is, not registering
    it a second time (which would refuse the duplicate name)."""
    class SelfRegistered(MethodA):
        name = "_rftb_selfreg"
    ep = _ep("_rftb_selfreg", SelfRegistered)
    ep.load = lambda: F.register(SelfRegistered)        # register returns the class
    try:
        F._load_one(ep)
        assert F.PLUGINS["_rftb_selfreg"].name == "_rftb_selfreg"
        assert F.FORMULATIONS["_rftb_selfreg"] is SelfRegistered
    finally:
        F.FORMULATIONS.pop("_rftb_selfreg", None)
        F.PLUGINS.pop("_rftb_selfreg", None)


# ---- the fresh seed-15 sample's survivors (2026-12-17, session 8) ----------------------------

def _located(w, fn, line):
    """The warning points at ``line`` of this file, the line calling ``fn`` (stacklevel 2).
    Under mutmut 3, ``fn`` is its wrapper (``mutmut/mutation/trampoline.py``), which calls an
    inner ``trampoline`` that calls the mutant: two frames in one file, and stacklevel 2 is a
    line of the inner function (stacklevel 3 one of the wrapper)."""
    tramp = fn.__code__.co_filename
    if "mutmut" not in tramp:
        assert (w.filename, w.lineno) == (__file__, line)
        return
    inner = [c.cell_contents for c in fn.__closure__ or ()
             if getattr(c.cell_contents, "__name__", "") == "trampoline"]
    assert w.filename == tramp and len(inner) == 1, (w.filename, w.lineno)
    lines = {ln for *_, ln in inner[0].__code__.co_lines() if ln is not None}
    assert w.lineno in lines, (w.lineno, sorted(lines))


def test_warnings_point_at_the_line_calling_load_plugins(monkeypatch):
    import inspect

    def boom(**kw):
        raise OSError("metadata unreadable")
    monkeypatch.setattr(F._metadata, "entry_points", boom)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        line = inspect.currentframe().f_lineno + 1
        F.load_plugins()
    assert len(w) == 1
    _located(w[0], F.load_plugins, line)
    ep = SimpleNamespace(name="_rftb_skip2", value="pkg:Cls", dist=None)
    monkeypatch.setattr(F._metadata, "entry_points", lambda **kw: [ep])
    monkeypatch.setattr(F, "_load_one", lambda e: (_ for _ in ()).throw(RuntimeError("no")))
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        line = inspect.currentframe().f_lineno + 1
        F.load_plugins()
    assert [str(x.message) for x in w] == ["rftbench: no"]
    _located(w[0], F.load_plugins, line)


def test_a_name_registered_by_another_formulation_is_refused(monkeypatch):
    """An entry point whose name a non-plugin, non-built-in formulation already holds."""
    class Holder(MethodA):
        name = "_rftb_held"
    monkeypatch.setitem(F.FORMULATIONS, "_rftb_held", Holder)
    with pytest.raises(RuntimeError) as e:
        F._load_one(_ep("_rftb_held", Holder))
    assert str(e.value) == ("plugin formulation '_rftb_held' (planted:_rftb_held, distribution ? ?):"
                            " the name is already registered; skipped")


def test_a_class_without_a_name_is_refused_not_a_crash():
    """``Formulation.name`` is only annotated (``ClassVar[str]``): a subclass that never sets
    it has no attribute ``name``; the loader reports ``None`` and skips it."""
    from rftbench.formulations.base import Formulation

    class Nameless(Formulation):
        pass
    assert not hasattr(Nameless, "name")
    before = dict(F.FORMULATIONS)
    with pytest.raises(RuntimeError) as e:
        F._load_one(_ep("_rftb_nameless", Nameless))
    assert str(e.value).endswith("the class's name None differs from the entry-point name; skipped")
    assert F.FORMULATIONS == before


def test_source_hash_skips_pycache(planted, tmp_path):
    """A ``.py`` file under ``__pycache__`` is not part of the plugin's source."""
    pairs = sorted((rel, data) for rel, data in planted.items())
    cache = tmp_path / "_rftb_hpkg" / "__pycache__"
    cache.mkdir(exist_ok=True)
    (cache / "stale.py").write_bytes(b"junk = 1\n")
    assert F._source_hash("_rftb_hpkg.sub") == _expected_hash(pairs)


# ---- the full run's survivors (all 159 mutants, 2026-12-17, session 8) -----------------------

def test_source_hash_covers_every_portion_of_a_namespace_package(tmp_path, monkeypatch):
    """A namespace package split over two folders is hashed over the files of both."""
    import importlib
    a, b = tmp_path / "a" / "_rftb_nspkg", tmp_path / "b" / "_rftb_nspkg"
    a.mkdir(parents=True)
    b.mkdir(parents=True)
    (a / "one.py").write_bytes(b"A = 1\n")
    (b / "two.py").write_bytes(b"B = 2\n")
    monkeypatch.syspath_prepend(str(tmp_path / "b"))
    monkeypatch.syspath_prepend(str(tmp_path / "a"))
    try:
        importlib.import_module("_rftb_nspkg.one")
        roots = [Path(p) for p in sys.modules["_rftb_nspkg"].__path__]
        assert len(roots) == 2
        pairs = [("one.py", b"A = 1\n")] if roots[0] == a else [("two.py", b"B = 2\n")]
        pairs += [("two.py", b"B = 2\n")] if roots[0] == a else [("one.py", b"A = 1\n")]
        assert F._source_hash("_rftb_nspkg.one") == _expected_hash(pairs)
    finally:
        for m in [m for m in sys.modules if m.startswith("_rftb_nspkg")]:
            del sys.modules[m]


def test_a_failed_import_names_its_cause_and_the_plugin_info_its_entry_point():
    def fail():
        raise ImportError("no module named planted_dep")
    ep = SimpleNamespace(name="_rftb_fails", value="planted:fails", dist=None, load=fail)
    with pytest.raises(RuntimeError) as e:
        F._load_one(ep)
    assert str(e.value) == ("plugin formulation '_rftb_fails' (planted:fails, distribution ? ?) "
                            "failed to import: ImportError: no module named planted_dep; skipped")

    class Info(MethodA):
        name = "_rftb_info"
    try:
        F._load_one(_ep("_rftb_info", Info))
        assert F.PLUGINS["_rftb_info"].entry_point == "planted:_rftb_info"
    finally:
        F.PLUGINS.pop("_rftb_info", None)
        F.FORMULATIONS.pop("_rftb_info", None)


def test_load_plugins_skips_loaded_and_duplicate_entry_points_and_goes_on(monkeypatch):
    """Entry points sorted by (name, value): an already loaded plugin is not imported again
    (its ``load`` is never called), a duplicate (same name and value) of one that failed warns
    once, and the entry points after them are still loaded."""
    class Later(MethodA):
        name = "_rftb_z_later"
    calls = []

    def loader(name, result):
        def load():
            calls.append(name)
            if result is None:
                raise ImportError(f"{name} is broken")
            return result
        return load
    monkeypatch.setitem(F.PLUGINS, "_rftb_a_loaded", F.PluginInfo("_rftb_a_loaded", "x:y", "?", "?", ""))
    eps = [SimpleNamespace(name="_rftb_z_later", value="p:later", dist=None, load=loader("later", Later)),
           SimpleNamespace(name="_rftb_b_broken", value="p:broken", dist=None, load=loader("broken", None)),
           SimpleNamespace(name="_rftb_a_loaded", value="x:y", dist=None, load=loader("loaded", None)),
           SimpleNamespace(name="_rftb_b_broken", value="p:broken", dist=None, load=loader("broken", None))]
    monkeypatch.setattr(F._metadata, "entry_points", lambda **kw: eps)
    try:
        w = _caught(F.load_plugins)
        assert calls == ["broken", "later"]
        assert [str(x.message) for x in w] == [
            "rftbench: plugin formulation '_rftb_b_broken' (p:broken, distribution ? ?) failed to "
            "import: ImportError: broken is broken; skipped"]
        assert F.FORMULATIONS["_rftb_z_later"] is Later
    finally:
        F.PLUGINS.pop("_rftb_z_later", None)
        F.FORMULATIONS.pop("_rftb_z_later", None)
