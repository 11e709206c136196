"""Time-stepping formulations behind one contract (:mod:`.base`) and a registry."""
from .base import (FORMULATIONS, Formulation, RawSolution, SolverFailure, Trajectory,
                   WorkCounters, get_formulation, register)
