"""Analytic linear theory: eigenpairs, modal sums, the linear periodic solution, optimisation."""
from .eigen import xi, eigenvalues, psi, psi_matrix, derivative_matrix, mass_matrix
from .theory import (Projection, project, modal_coefficients, coeffs_cd, mean_speed_modal,
                     work_modal, speed_modal, quadratic_forms, LinearPeriodicSolution,
                     linear_summary)
