"""Time-stepping formulations behind one contract (:mod:`.base`) and a registry.

Every module in this package other than ``base`` is imported here, so a formulation module
registers itself (``@register``) just by existing.

Plugins
-------
Then the entry points of the group ``rftbench.formulations`` are loaded (in every process that
imports this package, so the sweep's spawned and Dask workers load them too).  An entry point
names a :class:`Formulation` subclass, ``NAME = "package.module:Class"``, with ``NAME`` equal
to the class's ``name``; the class may but need not decorate itself with ``@register``.  A plugin
that fails to import, is not a formulation, declares an unknown step mode, or whose name
clashes with another formulation is skipped with one ``RuntimeWarning`` naming it; the other
formulations keep working.  Each loaded plugin's provenance (:class:`PluginInfo`: distribution,
version, a hash of its source) is in :data:`PLUGINS` and enters the store's code version
(:func:`rftbench.sweep.store.code_version`).
"""
import hashlib as _hashlib
import importlib as _importlib
import pkgutil as _pkgutil
import sys as _sys
import warnings as _warnings
from dataclasses import dataclass as _dataclass
from importlib import metadata as _metadata
from pathlib import Path as _Path

from .base import (FORMULATIONS, STEP_MODES, Formulation, RawSolution, SolverFailure,
                   Trajectory, Tuning, WorkCounters, get_formulation, register)

__all__ = ["FORMULATIONS", "STEP_MODES", "Formulation", "RawSolution", "SolverFailure",
           "Trajectory", "Tuning", "WorkCounters", "get_formulation", "register", "PLUGINS",
           "PluginInfo", "ENTRY_POINT_GROUP", "BUILTIN", "load_plugins"]

for _m in sorted(_pkgutil.iter_modules(__path__), key=lambda m: m.name):
    if _m.name != "base" and not _m.name.startswith("_"):
        _importlib.import_module(f"{__name__}.{_m.name}")

#: names of the formulations shipped with rftbench
BUILTIN = frozenset(FORMULATIONS)
ENTRY_POINT_GROUP = "rftbench.formulations"


@_dataclass(frozen=True)
class PluginInfo:
    """Provenance of a formulation registered through an entry point."""

    name: str
    entry_point: str          # "package.module:Class"
    distribution: str         # distribution name ("?" if the entry point has none)
    version: str
    source_sha256: str        # sha256 of the plugin's top-level package (or module) source

    def as_dict(self) -> dict:
        return dict(self.__dict__)


#: plugin name -> provenance, for the formulations loaded from entry points
PLUGINS: dict = {}


def _source_hash(module_name: str) -> str:
    """sha256 over the ``.py`` files (relative path and bytes) of the top-level package of
    ``module_name``, or of the module's own file for a top-level module."""
    top = _sys.modules.get(module_name.split(".")[0])
    h = _hashlib.sha256()
    files = []
    if top is not None and getattr(top, "__path__", None):
        for root in top.__path__:
            base = _Path(root)
            files += [(p.relative_to(base).as_posix(), p) for p in sorted(base.rglob("*.py"))
                      if "__pycache__" not in p.parts]
    else:
        mod = _sys.modules.get(module_name)
        f = getattr(mod, "__file__", None)
        if f:
            files.append((_Path(f).name, _Path(f)))
    for rel, path in files:
        h.update(rel.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


def _load_one(ep) -> None:
    dist = getattr(ep, "dist", None)
    dname = dist.metadata["Name"] if dist is not None else "?"
    version = dist.version if dist is not None else "?"
    who = f"plugin formulation {ep.name!r} ({ep.value}, distribution {dname} {version})"
    if ep.name in BUILTIN:
        raise RuntimeError(f"{who}: the name clashes with a built-in formulation; skipped")
    if ep.name in FORMULATIONS and ep.name not in PLUGINS:
        raise RuntimeError(f"{who}: the name is already registered; skipped")
    before = dict(FORMULATIONS)
    try:
        cls = ep.load()
    except Exception as exc:  # noqa: BLE001 - any plugin failure is a warning
        FORMULATIONS.clear()
        FORMULATIONS.update(before)       # a half-imported plugin registers nothing
        raise RuntimeError(f"{who} failed to import: {_one_line(exc)}; skipped") from None
    if not (isinstance(cls, type) and issubclass(cls, Formulation)):
        raise RuntimeError(f"{who}: {ep.value} is not a Formulation subclass; skipped")
    if getattr(cls, "name", None) != ep.name:
        FORMULATIONS.clear()
        FORMULATIONS.update(before)
        raise RuntimeError(f"{who}: the class's name {getattr(cls, 'name', None)!r} differs "
                           f"from the entry-point name; skipped")
    if FORMULATIONS.get(cls.name) is not cls:
        try:
            register(cls)
        except (TypeError, ValueError) as exc:
            raise RuntimeError(f"{who}: {_one_line(exc)}; skipped") from None
    PLUGINS[cls.name] = PluginInfo(cls.name, ep.value, dname, version,
                                   _source_hash(cls.__module__))


def load_plugins() -> dict:
    """Load the ``rftbench.formulations`` entry points not loaded yet (done at import; call it
    again after installing a plugin in a running process).  Returns :data:`PLUGINS`."""
    try:
        eps = _metadata.entry_points(group=ENTRY_POINT_GROUP)
    except Exception as exc:  # noqa: BLE001 - broken metadata must not break rftbench
        _warnings.warn(f"rftbench: cannot read the {ENTRY_POINT_GROUP} entry points: "
                       f"{_one_line(exc)}", RuntimeWarning, stacklevel=2)
        return PLUGINS
    seen = set()
    for ep in sorted(eps, key=lambda e: (e.name, e.value)):
        if ep.name in PLUGINS or (ep.name, ep.value) in seen:
            continue
        seen.add((ep.name, ep.value))
        try:
            _load_one(ep)
        except RuntimeError as exc:
            _warnings.warn(f"rftbench: {exc}", RuntimeWarning, stacklevel=2)
    return PLUGINS


load_plugins()
