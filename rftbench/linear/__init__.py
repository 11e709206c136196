"""Analytic linear theory: eigenpairs, modal sums, the linear periodic solution, optimisation."""
from ..eigen import xi, eigenvalues, psi, psi_matrix, derivative_matrix, mass_matrix
from .theory import (Projection, project, modal_coefficients, coeffs_cd, mean_speed_modal,
                     work_modal, speed_modal, quadratic_forms, LinearPeriodicSolution,
                     linear_summary)
from .optimize import (LinearOptimum, LinearOptimumCase, solve_linear_optimum, max_work_under_norms,
                       work_range_under_norms, work_constrained_closed_form,
                       norm_constrained_closed_form, closed_form_mean_speed,
                       norm_constrained_optima, parity_phase)
