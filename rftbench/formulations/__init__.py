"""Time-stepping formulations behind one contract (:mod:`.base`) and a registry.

Every module in this package other than ``base`` is imported here, so a formulation module
registers itself (``@register``) just by existing.
"""
import importlib as _importlib
import pkgutil as _pkgutil

from .base import (FORMULATIONS, Formulation, RawSolution, SolverFailure, Trajectory,
                   WorkCounters, get_formulation, register)

for _m in sorted(_pkgutil.iter_modules(__path__), key=lambda m: m.name):
    if _m.name != "base" and not _m.name.startswith("_"):
        _importlib.import_module(f"{__name__}.{_m.name}")
