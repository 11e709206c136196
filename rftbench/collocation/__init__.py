"""CasADi collocation of the T-periodic forced filament (Theorem ``thm:periodic``).

* :mod:`.spectral` — Chebyshev collocation in arclength with the BCs built in;
* :mod:`.problem` — :class:`PeriodicFilamentProblem`, the DAE (problem statement only);
* :mod:`.transcription` — :class:`Collocation` (Legendre/Radau in time) and
  :class:`PeriodicCollocation`, the sparse square system and its solvers (Newton, IPOPT).
"""
from .spectral import ChebyshevSpace, clenshaw_curtis, lobatto_nodes
from .problem import PeriodicFilamentProblem
from .transcription import (Collocation, PeriodicCollocation, PeriodicSolution, SCHEMES,
                            SOLVERS, cached_transcription, clear_transcription_cache,
                            collocation_method)

__all__ = ["ChebyshevSpace", "clenshaw_curtis", "lobatto_nodes", "PeriodicFilamentProblem",
           "Collocation", "PeriodicCollocation", "PeriodicSolution", "SCHEMES", "SOLVERS",
           "cached_transcription", "clear_transcription_cache", "collocation_method"]
