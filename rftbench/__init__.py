"""rftbench: verification benchmarks for the classical elastohydrodynamics of a swimming filament.

Flat public API; the implementation lives in private-ish submodules.  Equation labels refer
to the paper ``mori-ohm-swimming-filament.tex``.
"""
__version__ = "0.1.0"

from .model import (Params, Profile, Cos, Sin, Poly, Eigenmode, Harmonic, Forcing, two_mode,
                    eigenmode_forcing, travelling_wave, zero_forcing, Shape, straight, semicircle)
from .cases import CASES, Case, get_case, case_names
from .linear import (xi, eigenvalues, psi, derivative_matrix, project, modal_coefficients,
                     coeffs_cd, mean_speed_modal, work_modal, LinearPeriodicSolution,
                     linear_summary)
