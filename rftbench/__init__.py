"""rftbench: verification benchmarks for the classical elastohydrodynamics of a swimming filament.

The public API (:mod:`rftbench.api`), re-exported lazily so ``import rftbench`` is cheap::

    import rftbench
    p = rftbench.Problem.from_file("examples/problems/novel.toml")
    r = rftbench.simulate(p, method="method_a", n=64, t_end=6, window=(4, 6))
    r.status, r.mean_speed, r.to_dict()

``Problem``, ``simulate``, ``periodic_orbit``, ``linear_theory``, ``optimal_forcing``,
``Status``, ``InputError`` and the model's building blocks (``Forcing``, ``two_mode``,
``eigenmode_forcing``, profiles, shapes).  Equation labels refer to the paper
``mori-ohm-swimming-filament.tex`` (see ``reference/equation_labels.md``).
"""
from __future__ import annotations

import importlib

__version__ = "0.2.0"

_EXPORTS = {
    "api": ("Problem", "simulate", "periodic_orbit", "linear_theory", "optimal_forcing",
            "linear_optimum", "SimulationResult", "PeriodicOrbitResult", "LinearTheoryResult",
            "OptimalForcingResult", "formulation_class", "methods"),
    "_util": ("Status", "InputError"),
    "model": ("Params", "Profile", "Cos", "Sin", "Poly", "Eigenmode", "Harmonic", "Forcing",
              "two_mode", "eigenmode_forcing", "travelling_wave", "zero_forcing", "Shape",
              "straight", "semicircle"),
    "cases": ("CASES", "Case", "get_case", "case_names"),
}
_WHERE = {name: mod for mod, names in _EXPORTS.items() for name in names}

__all__ = sorted(_WHERE) + ["__version__"]


def __getattr__(name):
    mod = _WHERE.get(name)
    if mod is None:
        raise AttributeError(f"module 'rftbench' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{mod}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return __all__
