r"""Method (b): the classical tension DAE of Appendix ``app:num``.

The classical formulation ``classical`` is rewritten (eq. ``original_eqn_again``) as

.. math::

    \partial_t\mathbf X = -(\mathbf I+\gamma\mathbf X_s\mathbf X_s^{\rm T})\mathbf F_s,\quad
    \mathbf F = \mathbf Q_s-\hat\tau\mathbf X_s,\quad
    \mathbf Q = \mathbf X_{ss}-\kappa_0\mathbf e_{\rm n},\quad |\mathbf X_s|^2=1,\quad
    \mathbf Q|_{s=0,1} = \mathbf F|_{s=0,1} = 0 .

Relation of :math:`\hat\tau` to the tension :math:`\tau` of ``classical``: with
:math:`(\mathbf e_{\rm n})_s=-\kappa\mathbf e_{\rm t}`,
:math:`\mathbf Q_s=\mathbf X_{sss}-(\kappa_0)_s\mathbf e_{\rm n}+\kappa_0\kappa\mathbf X_s`, so
:math:`\mathbf F=\mathbf X_{sss}-(\hat\tau-\kappa_0\kappa)\mathbf X_s-(\kappa_0)_s\mathbf e_{\rm n}`
and

.. math::  \tau = \hat\tau - \kappa_0\kappa .

At the free ends :math:`\kappa=\kappa_0` and :math:`\tau=-\kappa_0^2` (``BCs0``), hence
:math:`\hat\tau|_{s=0,1}=0`.  The output ``tension`` is :math:`\tau` (so that it is comparable
with other formulations), computed from the solver's :math:`\hat\tau_{i+1/2}` as above (see
:func:`tension_from_tau_hat`).

Discretisation (eqs. ``Qdisc``, ``method_b``)
---------------------------------------------
Nodes :math:`\mathbf X_i` at :math:`s_i=i\Delta s` (:math:`i=0..N`), tensions
:math:`\hat\tau_{i+1/2}` at the midpoints: :math:`3N+2` unknowns per step.
:math:`\mathbf Q_i=(\mathbf X_{i+1}-2\mathbf X_i+\mathbf X_{i-1})/\Delta s^2-\kappa_{0,i}\mathbf e_{{\rm n},i}`
(:math:`i=1..N-1`), :math:`\mathbf Q_0=\mathbf Q_N=0`,
:math:`\mathbf F_{i+1/2}=(\mathbf Q_{i+1}-\mathbf Q_i)/\Delta s-\hat\tau_{i+1/2}(\mathbf X_{i+1}-\mathbf X_i)/\Delta s`,
and the :math:`3N+2` equations

.. math::

    \frac{\mathbf X_i^n-\mathbf X_i^{n-1}}{\Delta t} &= -\frac1{\Delta s}
        (\mathbf I+\gamma\mathbf e_{{\rm t},i}^{*}\mathbf e_{{\rm t},i}^{*\rm T})
        (\mathbf F_{i+1/2}^n-\mathbf F_{i-1/2}^n),\quad i=1..N-1,\\
    \mathbf F_{1/2}^n &= \mathbf F_{N-1/2}^n = 0,\qquad
    |\mathbf X_{i+1}^n-\mathbf X_i^n|^2/\Delta s^2 = 1,\quad i=0..N-1,

with the frame :math:`\mathbf e_{{\rm t},i}^*=(\mathbf X^*_{i+1}-\mathbf X^*_{i-1})/|\cdot|`,
:math:`\mathbf e_{{\rm n},i}^*=\mathcal R_{\pi/2}\mathbf e_{{\rm t},i}^*` (second line of
``Qdisc``) evaluated on a lagged state :math:`\mathbf X^*`, both in the mobility and in
:math:`\mathbf Q_i^n`, and :math:`\kappa_{0,i}^n=\kappa_0(s_i,t^n)`.

* ``method_b`` -- backward Euler, :math:`\mathbf X^*=\mathbf X^{n-1}`: eq. ``method_b`` as
  printed, except that its left-hand side
  :math:`(\mathbf X_i^n-\mathbf X_i^{n-1})/\triangle s` is read as
  :math:`(\mathbf X_i^n-\mathbf X_i^{n-1})/\triangle t`: the semi-discrete system just above it
  has :math:`d\mathbf X_i/dt`, and the text calls the scheme backward Euler with time step
  :math:`\triangle t` (the printed :math:`\triangle s` is a typo).
* ``method_b_bdf2`` -- BDF2, :math:`(3\mathbf X^n-4\mathbf X^{n-1}+\mathbf X^{n-2})/(2\Delta t)`
  on the left and the frame extrapolated to second order,
  :math:`\mathbf X^*=2\mathbf X^{n-1}-\mathbf X^{n-2}`; the first step is a ``method_b``
  (backward Euler) step.  Not in the paper: added so that time orders can be compared.

Notes on the implementation
---------------------------
* The boundary rows use :math:`\mathbf F_{1/2}=\mathbf F_{N-1/2}=0` as printed: the force-free
  condition sits at the first/last *midpoint*, not at :math:`s=0,1`; the end nodes
  :math:`\mathbf X_0,\mathbf X_N` carry no velocity equation and are algebraic variables (the
  torque-free condition becomes "discrete curvature at node 1 equals :math:`\kappa_{0,1}`").
  This O(:math:`\Delta s`) shift makes the scheme first order in space (measured, see
  ``tests/unit/test_method_b.py``).  In the velocity rows of nodes 1 and N-1 the boundary
  fluxes are set to zero (equal at the solution, since :math:`\mathbf F_{1/2}=0` is an equation).
* The lagged frame reaches the end rows: :math:`\mathbf F_{1/2}=0` makes
  :math:`\mathbf Q_1^n\parallel\mathbf X_1^n-\mathbf X_0^n`, and the tangential part of
  :math:`\kappa_{0,1}\mathbf e_{{\rm n},1}^*` gives
  :math:`\hat\tau_{1/2}` an error :math:`\approx\kappa_0\,\delta\theta/\Delta s` with
  :math:`\delta\theta` the frame lag: :math:`O(\Delta t/\Delta s)` for backward Euler,
  :math:`O(\Delta t^2/\Delta s)` for BDF2.  The end tension (and, through it, the curvature
  near the ends) therefore needs :math:`\Delta t\ll\Delta s` with ``method_b``; measured on
  case 6 (N = 50, 100) the window integral of :math:`U` carries a backward-Euler error of
  about :math:`7.8\,\Delta t`, against :math:`0.4\,\Delta t` for :math:`x_0`.
* Incompatible initial data (the semicircle's :math:`\kappa\ne\kappa_0` at the ends, the
  wave's :math:`\kappa_s\ne(\kappa_0)_s` at :math:`t=0`) cause an initial layer that a fixed
  step does not resolve; its reduced-order error survives as a rigid-body offset (neutral
  mode).  Positions at fixed t then converge at first order even with BDF2, while the shape
  (curvature, tension) and displacement differences :math:`x_0(t_2)-x_0(t_1)` show the
  declared orders (``tests/unit/test_method_b.py``).
* Unknowns are interleaved per node, ``z = [x_0, y_0, tau_{1/2}, x_1, y_1, tau_{3/2}, ...,
  x_N, y_N]``, and the equations likewise (node i: two velocity rows -- or the two
  :math:`\mathbf F_{1/2}` rows at node 0, the :math:`\mathbf F_{N-1/2}` rows at node N -- and
  the constraint of segment i), so the analytic Jacobian is banded with 7 sub- and 7
  super-diagonals; each Newton iteration is one O(N) LAPACK ``gbsv``.  The Jacobian is
  assembled straight into a preallocated Fortran-ordered ``gbsv`` band array through index
  arrays computed once (:meth:`MethodB._build_pattern`), and the per-step parts (frame,
  mobility :math:`\mathbf I+\gamma\mathbf e^*_{\rm t}\mathbf e^{*\rm T}_{\rm t}`,
  :math:`\kappa_0\mathbf e^*_{\rm n}`) are computed once per step, not per iteration.
  Measured against the previous assembly (COO values summed by ``bincount``, then
  ``solve_banded``): identical iterates (bitwise equal outputs on case 6, N = 50..400, both
  schemes) in 1.7-2.1 times less time per step (case 6, dt = 1e-3, same process; timings on
  a shared machine).  Simplified Newton (one factorisation per step; its iterates differ
  from exact Newton's at round-off-to-``newton_tol`` level) saves another factor 1.3-1.7
  (1.65 at N = 100, dt = 5e-4: 3.0 iterations per step either way, one LU instead of three):
  the default in runs of at least ``LONG_RUN_STEPS`` steps (``simplified_newton=None``).
  The residual works in preallocated arrays (``out=`` ufunc calls: its cost is the number of
  numpy calls, ~35, not the arithmetic), the Jacobian groups are computed with the node axis
  last (contiguous length-N loops instead of 2x2 broadcasts), the mobility only where a
  Jacobian is built, and :math:`\kappa_0` at the nodes from profiles sampled once per forcing;
  these give bitwise the same iterates as before (case 6 and 7, N = 100, dt = 1e-3, 2 time
  units, both schemes) in ~1.35x less CPU per step.  Keeping the LU factors over several
  steps (simplified Newton across steps with a convergence-rate test, as in stiff ODE codes)
  was measured and not adopted: with the previous step's factors the position update
  contracts by ~3e-3 per iteration (case 6 and 7, N = 100, dt = 1e-3 and 5e-4) but the
  tension update only by ~0.37, so a step needs ~10 iterations where a fresh factorisation
  needs one to three (1971 of 2000 steps failed a rate test of 0.1 and refactorised).
* Newton's first guess (``predictor``, :meth:`MethodB._predict`) is the polynomial
  extrapolation of order 4 through the last five steps (order 1, the linear extrapolation of
  the last two, before this option existed, is ``predictor=1``); in a smooth stretch of the
  solution it lies within ``newton_tol`` of the root, so a step costs one residual, one
  Jacobian, one factorisation and one solve instead of three iterations.  Whichever of the
  high-order and the linear guess was closer to the solution of a step starts the next one
  (through an unresolved initial layer the linear one is better for a few steps: counted in
  ``linear_guesses``), and a solve that fails from the high-order guess is redone from the
  linear one (``predictor_fallbacks``), so the failure path is the previous one.  The guess
  changes the iteration count, not the scheme (the same step-size test ends the iteration).
  Measured against ``predictor=1`` (same process): iterations per step 3.0 -> 1.0-1.15 at
  N = 16..256 with dt <= 1e-3 (case 6, 7, 9, semicircle), 3-4 -> 2-3 at the coarse steps
  dt = 8e-3, 1.6e-2; positions within 3e-15, tension within 2.4e-12 of its maximum.
  Against the code before these changes (main at 932cf2d, loaded in the same process), N = 100:
  over 10 time units (case 6, 7; backward Euler dt = 5e-4 simplified, BDF2 dt = 1e-3 exact)
  D = x0(10) - x0(5) within 8.1e-15 relative, positions within 2.0e-15; over the report's
  50 units (case 9 backward Euler dt = 5e-4, 1e5 steps; case 8 BDF2 dt = 1e-3, 5e4 steps;
  simplified) x0(50) - x0(5) within 4.2e-16 and 2.1e-15 relative, positions within 1.3e-14
  and 6.1e-14 (CPU 172 s -> 36 s and 94 s -> 21 s, under a load that varied).  CPU per step,
  best of 3 alternating 2-unit runs in one process (main -> this code): 594 -> 272 us
  (method_b, case 6, N = 100, dt = 1e-3, simplified; 2.2x), 669 -> 285 us (BDF2, case 7,
  simplified; 2.35x), 895 -> 283 us (BDF2, case 6, exact Newton; 3.2x), 897 -> 476 us and
  914 -> 497 us at the coarse steps dt = 2e-3 / 4e-3 (exact; 1.85x: 2 iterations per step
  there), 1424 -> 437 us at N = 256 (BDF2 exact; 3.3x), 435 -> 197 us at N = 16
  (simplified; 2.2x).  Over the 50 units the iterations per
  step rise (case 9: 1.02 in the first 5 units, 2.1 in the last 5; 3.0 throughout with the
  linear guess): the tension's first Newton update from the extrapolated guess grows from
  6e-11 to 1.6e-9 as the swimmer moves away from the origin; a straight start at (-1, 0) or
  (0, 1) shows it at once (1.8-2.0 iterations per step), one at (2, 0) or (4, 0) does not
  (1.06): a round-off effect of the absolute coordinates, not understood (a moving origin,
  tried, did not cure it).  Stalled solves accepted at the round-off floor
  (``roundoff_accepts``): 22 against 21 (case 9), 10 against 1 (case 8).
* The steps run in a compiled kernel (:mod:`rftbench.formulations._method_b_kernel`, numba;
  ``kernel="numpy"`` runs the vectorised methods of this module instead): the same
  operations in the same order (no fastmath, no fused multiply-add) and the same LAPACK band
  solver, so the same iterates to the bit; trajectories, tensions, work counters and failure
  messages are tested equal (``tests/unit/test_method_b_kernel.py``).  The kernel advances
  the steps between two output samples in one call (at most ``STEP_BATCH``).  Measured (case
  6, dt = 1e-3, best of 3 in one process): 10-11x less CPU per step at N = 16 (210 against
  20 us), 5x at N = 64 (255 against 51 us), 2.5-3x at N = 256 (428 against 173 us), where the
  banded LU is most of the step.
* Newton stops on the size of the step, :math:`\max|\delta\mathbf X|\le` ``newton_tol`` (in
  units of the filament length) and :math:`\max|\delta\hat\tau|\le\max(` ``newton_tol``
  :math:`,\ \varepsilon_{\rm mach}N^3)\max(1,\max|\hat\tau|)`; never on the raw residual
  (it carries :math:`1/\Delta s^4` factors).  The tension update has a round-off floor that
  grows like :math:`N^3` (measured :math:`\approx 5\cdot10^{-3}\varepsilon_{\rm mach}N^3`
  relative, N = 50..1600), hence the second term; the X update reaches :math:`10^{-16}`.
  Non-finite iterates, an update larger than 10 filament lengths, a step that grows for 4
  consecutive iterations, or ``max_newton`` iterations raise :class:`SolverFailure` (the
  samples reached so far are attached) -- unless the smallest step of the stalled solve is
  within ``ROUNDOFF_BAND`` (10) of the tolerances: then the solve has reached its round-off
  floor, its best iterate is accepted and counted (``counters.roundoff_accepts``; seen on
  cases 8/9 at N = 100 after ~45 time units, steps stalling at 3e-10).
* Initial data: :math:`\mathbf X^0_i` = ``shape.positions(s_i)`` (exact curve points, whose
  chords are :math:`O(\Delta s^3)` shorter than :math:`\Delta s`, and which need not satisfy
  the discrete end conditions -- the semicircle violates :math:`\kappa=\kappa_0` at the ends
  outright).  ``method_b`` (as printed) starts from these raw positions: its first backward
  Euler step projects them onto the constraints.  ``method_b_bdf2`` first projects them
  (:meth:`MethodB.consistent_state`, the :math:`\Delta t\to0` limit of a backward Euler
  step), because its extrapolated frame :math:`2\mathbf X^1-\mathbf X^0` and its history
  would otherwise carry the :math:`\Delta t`-independent inconsistency of :math:`\mathbf X^0`
  into step 2; its ``t0`` sample is the projected state.  Either is selectable with
  ``consistent_start``.  :math:`\hat\tau` is an algebraic variable, not initial data: the
  first Newton solve starts from :math:`\hat\tau=0`, and the tension sample at ``t0`` is that
  of the first step (a documented stand-in; NaN if the first step fails).
* Time grid (:func:`~rftbench.formulations.base.step_grid`): uniform steps ``dt_eff <= dt``, chosen to land on every
  output time when ``t_eval`` is a uniform grid commensurate with the span and no denser than
  ``dt`` (``dt_eff = D/ceil(D/dt)`` for output spacing ``D >= dt``), else
  ``dt_eff = (t_end - t0)/ceil((t_end - t0)/dt)``.  Output times on the grid (to 1e-9 of a
  step) are exact step values; others are linear interpolants (in time) of the two
  neighbouring steps -- an O(dt^2) error, inextensible only to that order.  The number of
  steps taken is ``counters.steps``.
* Energy (eqs. ``Theta_energy``, ``energy``; :math:`\kappa_0\equiv0`).  The semi-discrete
  scheme satisfies exactly :math:`dE_h/dt=-D_h`, with
  :math:`E_h=\frac{\Delta s}2\sum_{i=1}^{N-1}|\mathbf Q_i|^2` (:func:`discrete_energy`) and
  :math:`D_h=\Delta s\sum_{i=1}^{N-1}\dot{\mathbf X}_i\cdot(\mathbf I+\gamma\mathbf e_{{\rm t},i}
  \mathbf e_{{\rm t},i}^{\rm T})^{-1}\dot{\mathbf X}_i` (:func:`discrete_dissipation`): dot
  the velocity rows with :math:`\Delta s\,\dot{\mathbf X}_i`, sum by parts with
  :math:`\mathbf F_{1/2}=\mathbf F_{N-1/2}=0` and :math:`\mathbf Q_0=\mathbf Q_N=0`, and drop
  the tension terms by :math:`\mathbf D_j\cdot\dot{\mathbf D}_j=0`.  The end nodes, having no
  velocity equation, do not dissipate: compared with the continuum
  :math:`D=\int_0^1\partial_t\mathbf X\cdot\mathsf M\partial_t\mathbf X\,ds` (trapezoid over
  all nodes in :func:`rftbench.diagnostics.dissipation`) the scheme misses the end half-cells,
  :math:`\frac{\Delta s}2(q_0+q_N)`, :math:`q_i=\dot{\mathbf X}_i\cdot\mathsf M
  \dot{\mathbf X}_i` with the end segment's tangent -- the energy-balance face of the
  O(:math:`\Delta s`) end shift above, so the continuum identity holds to first order in
  :math:`\Delta s`.  Measured
  on the passive semicircle, dt = 4e-6, 201 samples of [0, 0.004], residual
  :math:`\max_{t\ge0.001}|dG/dt+D|/\max_{t\ge0.001}D` at N = 16, 32, 64, 128, 256, 512:
  backward Euler 0.240, 0.124, 0.063, 0.031, 0.0154, 0.0074 (slope 0.99 over 16..256);
  BDF2 0.240, 0.125, 0.064, 0.032, 0.0162, 0.0081 (0.975); about 94 % of it (N = 32) is the
  end half-cell share.  It is dt-independent (N = 64, dt = 1.6e-5, 8e-6, 4e-6, 2e-6, 1e-6:
  0.0618, 0.0624, 0.0629, 0.0633, 0.0635 backward Euler, 0.0637 for all five with BDF2),
  whereas the scheme's own residual
  :math:`\max|dE_h/dt+D_h|` is the time error: N = 32, dt = 8e-6, 4e-6, 2e-6, relative as
  above, 1.3e-3, 7.6e-4, 3.8e-4 (backward Euler), 9.5e-7, 3.4e-7, 8.6e-8 (BDF2).  Divided by
  :math:`\max_tD` over *all* samples instead, the residual shows no clean order (0.50 and
  0.82 over N = 16..256): that maximum is :math:`D(0)`, the unresolved initial layer of the
  semicircle, which depends on N (3.5e5 at N = 16, 6.6e4 at N = 256, backward Euler).  The
  initial layer is not the source of the residual itself: from a shape compatible with the
  end conditions (:math:`\kappa=30\pi s^2(1-s)^2`, so :math:`\kappa=\kappa_s=0` at both
  ends) it is again the end half-cell share, falling at first order from N = 32 on.
* Outputs: ``kappa`` at the interior nodes :math:`s_i`, :math:`i=1..N-1`, is the discrete
  turning angle :math:`\angle(\mathbf X_i-\mathbf X_{i-1},\mathbf X_{i+1}-\mathbf X_i)/\Delta s`;
  ``theta`` are the segment angles at the midpoints, unwrapped along :math:`s` and continuous in
  time (the first segment's angle is tracked step by step, starting next to
  :math:`\theta(s_{1/2})` of the initial shape); ``tension`` is :math:`\tau_{i+1/2}` (above),
  with :math:`\kappa_{i+1/2}` the mean of the neighbouring nodal turning-angle curvatures and,
  at the two end midpoints, of the boundary value :math:`\kappa_0(0|1,t)` (torque-free
  condition) and the nodal value at node 1 / N-1.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.linalg import get_lapack_funcs

from .._util import InputError, raise_if_interrupted
from ..model import Forcing
from .base import Formulation, RawSolution, SolverFailure, Tuning, register, step_grid

#: outcomes of a step's Newton solve (both paths, :meth:`MethodB._newton_iterations`)
CONVERGED, ROUNDOFF, NONFINITE_RESIDUAL, SINGULAR, NONFINITE_STEP, DIVERGED, GREW, \
    MAX_ITERATIONS = range(8)

#: A stalled Newton solve is accepted at the round-off floor if its smallest step is within
#: this factor of the tolerance (see :meth:`MethodB._outcome`).
ROUNDOFF_BAND = 10.0
#: Runs of at least this many steps use simplified Newton by default (``simplified_newton``):
#: the report's 50-unit swimmers (1e5 backward-Euler steps) and its Table runs (4e4); the
#: convergence studies (at most 1e4 steps) keep exact Newton's iterates
LONG_RUN_STEPS = 20_000
#: the compiled kernel advances at most this many steps per call (Ctrl-C, progress bar)
STEP_BATCH = 1000
#: values of ``kernel`` (:class:`MethodB`): None = numba where it imports and pays, else numpy
KERNELS = (None, "numba", "numpy")
#: ``kernel=None`` runs the numpy path until the kernel would pay for its compilation
#: (7-14 s of CPU, once per installed source; later processes load numba's cache in ~0.5 s):
#: it uses the kernel when it is compiled already (``_method_b_kernel.ready``) or when this
#: process's method_b runs, this one included, would have cost COMPILE_PAYS_S on the numpy
#: path, estimated at NUMPY_STEP_S = (a, b) -> a + b N seconds per step (measured 200 us at
#: N = 16, 255 us at 64, 430 us at 256, case 6).  Both paths give the same bits, so only the
#: time depends on it: the quick report's method_b runs (~35000 steps of 500-1600, N <= 256)
#: no longer compile the kernel on a fresh install.
COMPILE_PAYS_S = 10.0
NUMPY_STEP_S = (1.9e-4, 9e-7)
#: estimated numpy-path seconds of this process's method_b runs so far (:meth:`MethodB._kernel_for`)
_NUMPY_WORK = [0.0]
#: Default order of the polynomial extrapolation that gives Newton its first guess
#: (``predictor``; 1 = linear, the previous default); see :meth:`MethodB._predict`
PREDICTOR_ORDER = 4

#: coefficients of the polynomial extrapolation of order p to the next step,
#: :math:`(-1)^{k+1}\binom{p+1}{k}` for :math:`z^{n-k}`, k = 1..p+1 (:meth:`MethodB._predict`)
_EXTRAPOLATION = {p: tuple(float((-1) ** (k + 1) * math.comb(p + 1, k)) for k in range(1, p + 2))
                  for p in range(1, 7)}
#: the extrapolation coefficients as a table (row p, column k-1), for the compiled kernel
_EXTRAPOLATION_TABLE = np.zeros((7, 8))
for _p, _cf in _EXTRAPOLATION.items():
    _EXTRAPOLATION_TABLE[_p, :len(_cf)] = _cf

__all__ = ["MethodB", "MethodBBDF2", "tension_from_tau_hat", "turning_angle_curvature",
           "discrete_energy", "discrete_dissipation"]


# --------------------------------------------------------------------------------------------
# geometry helpers
# --------------------------------------------------------------------------------------------
def _frame(X: np.ndarray):
    r"""Tangent :math:`\mathbf e_{{\rm t},i}` and normal :math:`\mathcal R_{\pi/2}\mathbf e_{{\rm t},i}`
    at the interior nodes i=1..N-1 (second line of eq. ``Qdisc``), shape (N-1, 2) each."""
    d = X[2:] - X[:-2]
    dd = d * d
    et = d / np.sqrt(dd[:, 0] + dd[:, 1])[:, None]
    en = np.empty_like(et)
    en[:, 0] = -et[:, 1]
    en[:, 1] = et[:, 0]
    return et, en


def _turning_angles(X: np.ndarray) -> np.ndarray:
    """Signed angles between consecutive segments, at nodes 1..N-1."""
    D = np.diff(X, axis=0)
    a, b = D[:-1], D[1:]
    return np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], np.sum(a * b, axis=1))


def turning_angle_curvature(X: np.ndarray) -> np.ndarray:
    r"""Discrete curvature at the interior nodes, :math:`\kappa_i=\phi_i/\Delta s` with
    :math:`\phi_i` the signed turning angle between segments i-1 and i (i=1..N-1)."""
    n = X.shape[0] - 1
    return _turning_angles(X) * n


def tension_from_tau_hat(tau_hat: np.ndarray, kappa_nodes: np.ndarray, k0_mid: np.ndarray,
                         k0_ends: tuple) -> np.ndarray:
    r"""The tension :math:`\tau=\hat\tau-\kappa_0\kappa` of eq. ``classical`` at the midpoints.

    Parameters
    ----------
    tau_hat : (N,) :math:`\hat\tau_{i+1/2}` of eq. ``original_eqn_again``.
    kappa_nodes : (N-1,) nodal curvatures at :math:`s_1..s_{N-1}`.
    k0_mid : (N,) :math:`\kappa_0(s_{i+1/2},t)`.
    k0_ends : :math:`(\kappa_0(0,t),\kappa_0(1,t))`, the boundary curvatures (``BCs0``).
    """
    kext = np.concatenate(([k0_ends[0]], kappa_nodes, [k0_ends[1]]))
    kmid = 0.5 * (kext[1:] + kext[:-1])
    return tau_hat - k0_mid * kmid


def discrete_energy(X: np.ndarray) -> np.ndarray:
    r"""The scheme's elastic energy for :math:`\kappa_0\equiv0`,
    :math:`E_h=\frac{\Delta s}2\sum_{i=1}^{N-1}|\mathbf Q_i|^2` (eq. ``Qdisc``;
    :math:`\mathbf Q_0=\mathbf Q_N=0`).

    Parameters
    ----------
    X : ndarray (..., N+1, 2)
        Node positions (any leading axes, e.g. time).

    Returns
    -------
    ndarray (...)
    """
    X = np.asarray(X, dtype=float)
    n = X.shape[-2] - 1
    Q = (X[..., 2:, :] - 2.0 * X[..., 1:-1, :] + X[..., :-2, :]) * n ** 2
    return 0.5 / n * np.sum(Q * Q, axis=(-2, -1))


def discrete_dissipation(X: np.ndarray, V: np.ndarray, gamma: float) -> np.ndarray:
    r"""The scheme's dissipation
    :math:`D_h=\Delta s\sum_{i=1}^{N-1}\mathbf V_i\cdot(\mathbf I+\gamma\mathbf e_{{\rm t},i}
    \mathbf e_{{\rm t},i}^{\rm T})^{-1}\mathbf V_i`, interior nodes only (the end nodes of
    eq. ``method_b`` are algebraic), with the nodal tangent of eq. ``Qdisc`` (second line) and
    :math:`(\mathbf I+\gamma\mathbf e\mathbf e^{\rm T})^{-1}=\mathbf I-\frac\gamma{1+\gamma}
    \mathbf e\mathbf e^{\rm T}`.

    Parameters
    ----------
    X, V : ndarray (..., N+1, 2)
        Node positions and node velocities.
    gamma : float

    Returns
    -------
    ndarray (...)
    """
    X = np.asarray(X, dtype=float)
    V = np.asarray(V, dtype=float)[..., 1:-1, :]
    n = X.shape[-2] - 1
    e = X[..., 2:, :] - X[..., :-2, :]
    e = e / np.linalg.norm(e, axis=-1, keepdims=True)
    g = gamma / (1.0 + gamma)
    q = np.sum(V * V, axis=-1) - g * np.sum(V * e, axis=-1) ** 2
    return np.sum(q, axis=-1) / n


# --------------------------------------------------------------------------------------------
# the formulation
# --------------------------------------------------------------------------------------------
@register
class MethodB(Formulation):
    r"""Method (b), backward Euler + Newton (eq. ``method_b``; ``/Δs`` read as ``/Δt``).

    Parameters
    ----------
    n, params, forcing
        As :class:`~rftbench.formulations.base.Formulation`.
    newton_tol : float
        Step-size tolerance of Newton's method (units of filament length for X; relative to
        :math:`\max(1,|\hat\tau|_\infty)` for the tension).
    max_newton : int
        Iteration cap per time step; exceeding it raises :class:`SolverFailure`.
    consistent_start : bool, optional
        Project the initial positions onto the algebraic constraints first
        (:meth:`consistent_state`); default False here (the printed scheme), True for
        ``method_b_bdf2``.
    simplified_newton : bool or None, optional
        Factorise the Jacobian once per step (at the Newton guess) and reuse the LU factors
        in the later iterations (``gbtrs``).  Same equations and stopping rule, hence the same
        solution to ``newton_tol``, but not the same iterates: results differ from exact
        Newton (a factorisation per iteration) at the level of ``newton_tol``.  Default
        ``None``: simplified in a run of at least :data:`LONG_RUN_STEPS` steps (the report's
        50-unit swimmers, 1e5 steps), exact Newton otherwise (every shorter run, the
        convergence studies among them, keeps its iterates).  Measured on the report's
        50-unit swimmer run of case 6 (N = 100, dt = 5e-4, backward Euler, 1e5 steps): centroid
        displacement x(50) - x(5) = -0.7498759877 both ways (difference 1.1e-15), final
        positions within 2.6e-15, 3.0 iterations per step both ways, 1e5 instead of 3e5 LU
        factorisations, 1.73x less CPU (93 s vs 161 s on the loaded shared machine); case 9:
        x(50) - x(5) = -1.063457768 both ways (difference 2.4e-15), positions within
        9.3e-15, 1.26x less CPU (the load varied during the pair).
    predictor : int, optional
        Order of the polynomial extrapolation that gives Newton its first guess
        (:meth:`_predict`; 1..6, default :data:`PREDICTOR_ORDER` = 4; 1 is the linear guess,
        whose iterates are those of the code before this option).  The solution is the same
        to the Newton tolerance; the iteration count is not (module notes).
    kernel : {None, "numba", "numpy"}, optional
        Implementation of a step's Newton solve: ``"numba"``, the compiled kernel
        (:mod:`rftbench.formulations._method_b_kernel`), or ``"numpy"``, the vectorised
        methods of this class.  Both give the same iterates to the bit (the same operations
        in the same order, the same LAPACK calls; tested), so the choice changes the cost
        only.  Default ``None``: the compiled kernel where numba is installed (a dependency
        of rftbench) and it is compiled already or pays for its compilation
        (:data:`COMPILE_PAYS_S`; short runs of a fresh install run numpy), else numpy;
        :attr:`last_kernel` says which path a run took.

    Notes
    -----
    See the module docstring for the discrete system and every deviation from the paper.
    """

    name = "method_b"
    description = ("classical tension DAE (X_i, tau_hat_{i+1/2}), backward Euler with lagged "
                   "frame, Newton with banded analytic Jacobian")
    paper_ref = "app:num; original_eqn_again, Qdisc, method_b"
    space_order = 1.0
    time_order = 1.0
    step_modes = frozenset({"dt"})
    default_mode = "dt"
    min_n = 4
    has_tension = True
    #: battery and report ladders: space order from N = 16 (the wave-test differences from
    #: N = 8 are pre-asymptotic: local slopes 1.34, 1.13, 1.03); backward Euler's curvature is
    #: first order from dt = 0.17/100 (slopes 1.00); dt_fine = 2.5e-4 and dt_swim = 5e-4 are the
    #: report's steps (Table and swimming) for this first-order step
    tuning = Tuning(ns=(16, 32, 64, 128, 256), ns_quick=(16, 32, 64, 128, 256),
                    dts=(0.17 / 100, 0.17 / 200, 0.17 / 400, 0.17 / 800, 0.17 / 1600),
                    dt_fine=2.5e-4, dt_swim=5e-4)

    #: BDF order used after the start (1 = backward Euler)
    _bdf = 1

    #: default of ``consistent_start`` (False: the printed scheme starts from the raw data)
    _consistent_default = False

    def __init__(self, n, params=None, forcing=None, *, newton_tol: float = 1e-10,
                 max_newton: int = 25, consistent_start: bool | None = None,
                 simplified_newton: bool | None = None, predictor: int = PREDICTOR_ORDER,
                 kernel: str | None = None):
        super().__init__(n, params, forcing)
        if kernel not in KERNELS:
            raise InputError(f"kernel must be one of {', '.join(map(repr, KERNELS))}, got "
                             f"{kernel!r}")
        self.kernel = kernel
        self._kernel_module = None          # the compiled kernel, imported on first use
        self._run_numpy = False             # this run on the numpy path (_kernel_for)
        #: the path of the last run: "numba" or "numpy"
        self.last_kernel = None
        if isinstance(predictor, bool) or int(predictor) != predictor or not 1 <= predictor <= 6:
            raise InputError(f"predictor must be an integer in 1..6, got {predictor!r}")
        self.predictor = int(predictor)
        #: steps of the last run whose solve from the extrapolated guess failed and was redone
        #: from the linear one
        self.predictor_fallbacks = 0
        #: steps of the last run started from the linear guess because it had been the closer
        #: one at the step before (:meth:`_predict`)
        self.linear_guesses = 0
        self.simplified_newton = None if simplified_newton is None else bool(simplified_newton)
        self._simplified = bool(simplified_newton)      # this run's choice (_solve_impl)
        #: steps of the last run whose simplified Newton failed and exact Newton was used
        self.simplified_fallbacks = 0
        self.consistent_start = (self._consistent_default if consistent_start is None
                                 else bool(consistent_start))
        if not (newton_tol > 0 and math.isfinite(newton_tol)):
            raise InputError(f"newton_tol must be a positive finite number, got {newton_tol!r}")
        if int(max_newton) != max_newton or max_newton < 1:
            raise InputError(f"max_newton must be an integer >= 1, got {max_newton!r}")
        self.newton_tol = float(newton_tol)
        self.max_newton = int(max_newton)
        N = self.n
        self.h = 1.0 / N
        self._h2 = self.h ** 2
        self._k0_forcing, self._k0_table = None, None      # _kappa0_nodes' profile table
        self.s_nodes = np.linspace(0.0, 1.0, N + 1)
        self.s_mid = (np.arange(N) + 0.5) / N
        self._build_pattern()
        # round-off floor of the relative tension update: measured ~5e-3 eps N^3 (N = 50..1600);
        # eps N^3 leaves a factor ~200 of margin (see the Notes of the module docstring)
        self._tau_floor = float(np.finfo(float).eps) * N ** 3

    # ---------------------------------------------------------------------------- structure
    def _build_pattern(self):
        r"""Static structure of the Jacobian, computed once: where every entry goes.

        Row/column layout: node i owns rows/cols ``3i, 3i+1`` (x, y) and, for i < N,
        ``3i+2`` (constraint of segment i / :math:`\hat\tau_{i+1/2}`).  The nonzeros come in
        four groups (:meth:`_jacobian_groups`), each a dense array with a fixed index map:

        1. velocity rows of node i = 1..N-1 against :math:`\mathbf X_{i+o}`, o = -2..2:
           2x2 blocks, shape (5, 2, 2, N-1) (offset, row component, column component, node);
        2. velocity rows against :math:`\hat\tau_{i+1/2}` and :math:`\hat\tau_{i-1/2}`:
           shape (2, 2, N-1) (which tension, row component, node);
        3. the end rows :math:`\mathbf F_{1/2}, \mathbf F_{N-1/2}` against
           :math:`\mathbf X_{j+o}` (o = -1..2) and :math:`\hat\tau_j`: shape (2, 2, 5);
        4. the constraint rows against :math:`\mathbf X_j, \mathbf X_{j+1}`: shape
           (2, 2, N) (which node, component, segment).

        The node (segment) index is the last, contiguous axis, so that the per-entry
        arithmetic of :meth:`_jacobian_groups` runs over arrays of length N, not 2.

        No (row, column) pair occurs twice, so the values are *assigned* (no summation) into a
        preallocated Fortran-ordered LAPACK ``gbsv`` band array ``ab[kl+ku+r-c, c] = J[r, c]``
        through precomputed flat positions; entries outside the matrix (a node index < 0 or
        > N) go to one spare slot at the end of the buffer.
        """
        N = self.n
        h = self.h
        self.size = size = 3 * N + 2
        j = np.arange(N)
        # dF_j/dX_{j+o} = (a_o(j) + tension part) * I, o = -1, 0, 1, 2: columns of _Fcoef
        inQ_next = (j <= N - 2).astype(float)   # Q_{j+1} is not the boundary zero
        inQ_this = (j >= 1).astype(float)       # Q_j is not the boundary zero
        h3 = h ** 3
        self._Fcoef = np.stack([-inQ_this / h3, (inQ_next + 2.0 * inQ_this) / h3,
                                (-2.0 * inQ_next - inQ_this) / h3, inQ_next / h3])  # (4, N)
        # velocity rows i = 1..N-1 couple to F_{i+1/2} (j = i) and F_{i-1/2} (j = i-1), except
        # the boundary fluxes j = 0, N-1 (replaced by zero, see the module notes)
        i = np.arange(1, N)
        inner = ((j >= 1) & (j <= N - 2)).astype(float)
        self._in_plus = inner[i][None]           # flux F_{i+1/2} enters row i, (1, N-1)
        self._in_minus = inner[i - 1][None]      # flux F_{i-1/2} enters row i
        two = np.arange(2)
        # group 1: rows 3i+a, cols 3(i+o)+b
        o5 = np.arange(-2, 3)
        k1 = i[:, None, None, None] + o5[None, :, None, None]
        r1 = 3 * i[:, None, None, None] + two[None, None, :, None] + 0 * k1
        c1 = 3 * k1 + two[None, None, None, :]
        ok1 = (k1 >= 0) & (k1 <= N)
        self._eye5 = np.zeros((5, 2, 2, 1))
        self._eye5[2, :, :, 0] = np.eye(2)
        # group 2: rows 3i+a, cols 3i+2 (tau_{i+1/2}) and 3(i-1)+2 (tau_{i-1/2})
        r2 = 3 * i[:, None, None] + two[None, None, :] + np.zeros((1, 2, 1), int)
        c2 = (3 * (i[:, None, None] - np.array([0, 1])[None, :, None]) + 2) + 0 * r2
        ok2 = np.ones(r2.shape, bool)
        # group 3: end rows r0+d (r0 = 0: j = 0; r0 = 3N: j = N-1), cols 3(j+o)+d, o=-1..2, and
        # 3j+2 (last of the five)
        jb = np.array([0, N - 1])
        r3 = np.array([0, 3 * N])[:, None, None] + two[None, :, None] + np.zeros((1, 1, 5), int)
        kb = jb[:, None, None] + np.array([-1, 0, 1, 2])[None, None, :] + np.zeros((1, 2, 1), int)
        c3 = np.concatenate([3 * kb + two[None, :, None],
                             (3 * jb[:, None, None] + 2) + np.zeros((1, 2, 1), int)], axis=2)
        k3 = np.concatenate([kb, jb[:, None, None] + np.zeros((1, 2, 1), int)], axis=2)
        ok3 = (k3 >= 0) & (k3 <= N)
        self._jb = jb
        # group 4: rows 3j+2, cols 3j+d (-D/h^2) and 3(j+1)+d (+D/h^2)
        r4 = (3 * j + 2)[:, None, None] + np.zeros((1, 2, 2), int)
        c4 = 3 * (j[:, None, None] + np.array([0, 1])[None, :, None]) + two[None, None, :]
        ok4 = np.ones(r4.shape, bool)
        groups = [np.broadcast_arrays(*g) for g in
                  ((r1, c1, ok1), (r2, c2, ok2), (r3, c3, ok3), (r4, c4, ok4))]
        # node axis last (the layout of _jacobian_groups)
        groups = [[a.transpose(axes) for a in g] for g, axes in
                  zip(groups, ((1, 2, 3, 0), (1, 2, 0), (0, 1, 2), (1, 2, 0)))]
        self._ok = [g[2].ravel() for g in groups]
        self._rows = np.concatenate([g[0].ravel()[g[2].ravel()] for g in groups])
        self._cols = np.concatenate([g[1].ravel()[g[2].ravel()] for g in groups])
        off = self._rows - self._cols
        lo, up = int(max(off.max(), 0)), int(max(-off.min(), 0))
        if lo > 7 or up > 7:        # the interleaved layout promises 7 + 7 diagonals
            raise AssertionError(f"Jacobian band ({lo}, {up}) wider than the layout allows")
        if np.unique(self._rows * size + self._cols).size != self._rows.size:
            raise AssertionError("Jacobian pattern has duplicate entries")
        self.lu_band = (lo, up)
        self._ldab = ldab = 2 * lo + up + 1                # gbsv storage: kl extra rows for LU
        spare = ldab * size
        self._pos = []
        for r, cc, ok in groups:
            p = np.where(ok, cc * ldab + (lo + up + r - cc), spare)
            self._pos.append(p.ravel())
        self._abuf = np.zeros(spare + 1)
        self._gbsv, self._gbtrs = get_lapack_funcs(("gbsv", "gbtrs"), (self._abuf,))
        # work arrays of the residual (Q_0 = Q_N = 0 stay zero)
        self._wX = np.empty((N + 1, 2))
        self._wQ = np.zeros((N + 1, 2))
        self._wD = np.empty((N, 2))
        self._wF = np.empty((N, 2))
        self._wFt = np.empty((N, 2))
        self._wG = np.empty((N - 1, 2))
        self._ws = np.empty(N - 1)

    # ---------------------------------------------------------------------------- residual
    @staticmethod
    def _unpack(z, N):
        X = np.empty((N + 1, 2))
        X[:N] = z[:3 * N].reshape(N, 3)[:, :2]
        X[N] = z[3 * N:]
        tau = z[2:3 * N:3]
        return X, tau

    @staticmethod
    def _pack(X, tau):
        N = tau.size
        z = np.empty(3 * N + 2)
        zz = z[:3 * N].reshape(N, 3)
        zz[:, :2] = X[:N]
        zz[:, 2] = tau
        z[3 * N:] = X[N]
        return z

    def _residual(self, z, ctx):
        r"""Residual of the step equations, in the interleaved row order (a new array).

        :math:`\mathbf Q_i=(\mathbf X_{i+1}-2\mathbf X_i+\mathbf X_{i-1})/\Delta s^2-\kappa_{0,i}
        \mathbf e^*_{{\rm n},i}` and :math:`\mathbf F_{j+1/2}=(\mathbf Q_{j+1}-\mathbf Q_j)/\Delta s
        -\hat\tau_{j+1/2}\mathbf D_j/\Delta s` (eq. ``Qdisc`` and below), the velocity rows
        :math:`\mathbf X_i-\mathbf h_i+c\,\mathbf M_i(\mathbf F_{i+1/2}-\mathbf F_{i-1/2})`
        (boundary fluxes zero; :math:`\mathbf h` the history, :math:`c` the step factor of
        :meth:`_context`), the end rows :math:`\mathbf F_{1/2},\mathbf F_{N-1/2}` and the
        constraints :math:`(|\mathbf D_j|^2/\Delta s^2-1)/2` (eq. ``method_b``).  Computed in
        preallocated work arrays, with ``out=`` ufunc calls (this is the inner loop of every
        Newton iteration: its cost is the number of numpy calls, not the arithmetic)."""
        self.counters.rhs_evals += 1
        ctx = self._frame_terms(ctx)
        N, h, h2 = self.n, self.h, self._h2
        X, Q, D, F, Ft, G, s = (self._wX, self._wQ, self._wD, self._wF, self._wFt, self._wG,
                                self._ws)
        X[:N] = z[:3 * N].reshape(N, 3)[:, :2]
        X[N] = z[3 * N:]
        tau = z[2:3 * N:3]
        Qi = Q[1:-1]
        np.multiply(X[1:-1], 2.0, out=Qi)
        np.subtract(X[2:], Qi, out=Qi)
        np.add(Qi, X[:-2], out=Qi)
        np.divide(Qi, h2, out=Qi)
        np.subtract(Qi, ctx["k0en"], out=Qi)
        np.subtract(X[1:], X[:-1], out=D)
        np.subtract(Q[1:], Q[:-1], out=F)
        np.divide(F, h, out=F)                               # elastic part Fe
        np.multiply(D, tau[:, None], out=Ft)
        np.divide(Ft, h, out=Ft)                             # minus the tension part
        r = np.empty(self.size)
        rr = r[:3 * N].reshape(N, 3)
        bend = ctx["bend"]
        if bend == 1.0:
            np.subtract(F, Ft, out=F)                        # F = Fe + Ft
            rr[0, :2] = F[0]
            r[3 * N:] = F[-1]
        else:                           # bend = 0 only in the consistent projection
            rr[0, :2] = F[0] - Ft[0]
            r[3 * N:] = F[-1] - Ft[-1]
            np.multiply(F, bend, out=F)
            np.subtract(F, Ft, out=F)                        # bend Fe + Ft
        F[0] = 0.0
        F[-1] = 0.0
        np.subtract(F[1:], F[:-1], out=G)                    # nodes 1..N-1
        np.multiply(ctx["eti"][:, 0], G[:, 0], out=s)
        s += ctx["eti"][:, 1] * G[:, 1]
        Rv = rr[1:, :2]
        np.subtract(X[1:-1], ctx["hist_i"], out=Rv)
        MG = np.multiply(ctx["get"], s[:, None])             # gamma e (e . G)
        np.add(G, MG, out=MG)
        np.multiply(MG, ctx["c"], out=MG)
        np.add(Rv, MG, out=Rv)
        C = rr[:, 2]
        np.multiply(D[:, 0], D[:, 0], out=C)
        C += D[:, 1] * D[:, 1]
        np.divide(C, h2, out=C)
        np.subtract(C, 1.0, out=C)
        np.multiply(C, 0.5, out=C)
        return r

    # ---------------------------------------------------------------------------- Jacobian
    def _jacobian_groups(self, z, ctx):
        r"""The Jacobian's values as the four dense groups of :meth:`_build_pattern` (node axis
        last).

        With :math:`\sigma_o(j)` the coefficient of :math:`\mathbf I` in
        :math:`\partial\mathbf F_{j+1/2}/\partial\mathbf X_{j+o}` (bending part
        ``_Fcoef[o+1, j]`` plus :math:`\pm\hat\tau_{j+1/2}/\Delta s` for o = 0, 1), the velocity
        block of node i against :math:`\mathbf X_{i+o}` is
        :math:`\delta_{o0}\mathbf I+c\,\sigma_o(i)\mathbf M_i-c\,\sigma_{o+1}(i-1)\mathbf M_i`
        (:math:`\mathbf M_i=\mathbf I+\gamma\mathbf e^*_{{\rm t},i}\mathbf e^{*\rm T}_{{\rm t},i}`;
        a flux term only where that flux is not a boundary one), the tension columns are
        :math:`\mp c\,\mathbf M_i\mathbf D_j/\Delta s`, and the constraint rows
        :math:`\pm\mathbf D_j/\Delta s^2`.
        """
        N, h = self.n, self.h
        ctx = self._frame_terms(ctx)
        tau = z[2::3]
        D = np.empty((2, N))                                   # node axis contiguous
        np.subtract(z[3::3], z[:3 * N:3], out=D[0])            # x_{j+1} - x_j (x_N = z[3N])
        np.subtract(z[4::3], z[1:3 * N:3], out=D[1])
        c = ctx["c"]
        M = self._mobility(ctx)                                # (2, 2, N-1)
        sig = self._Fcoef.copy()
        sig[1] += tau * (1.0 / h)
        sig[2] += tau * (-1.0 / h)
        if ctx["bend"] == 1.0:
            sigv = sig                                     # velocity rows
        else:
            sigv = ctx["bend"] * self._Fcoef
            sigv[1] += tau * (1.0 / h)
            sigv[2] += tau * (-1.0 / h)
        # group 1: velocity rows against X_{i+o}, o = -2..2
        P = np.zeros((5, N - 1))
        P[1:] = c * sigv[:, 1:N] * self._in_plus            # F_{i+1/2}: o = -1..2
        Mn = np.zeros((5, N - 1))
        Mn[:4] = (-c) * sigv[:, :N - 1] * self._in_minus     # F_{i-1/2}: o = -2..1
        V1 = self._eye5 + P[:, None, None] * M + Mn[:, None, None] * M
        # group 2: tension columns tau_{i+1/2}, tau_{i-1/2}
        Di, Dm = D[:, 1:N], D[:, :N - 1]
        V2 = np.empty((2, 2, N - 1))
        V2[0] = ((-c) / h) * (M[:, 0] * Di[0] + M[:, 1] * Di[1]) * self._in_plus
        V2[1] = (c / h) * (M[:, 0] * Dm[0] + M[:, 1] * Dm[1]) * self._in_minus
        # group 3: end rows F_{1/2} (j = 0) and F_{N-1/2} (j = N-1)
        V3 = np.empty((2, 2, 5))
        V3[:, :, :4] = sig[:, self._jb].T[:, None, :]
        V3[:, :, 4] = -D[:, self._jb].T / h
        # group 4: constraint rows (|D_j|^2/h^2 - 1)/2
        V4 = np.empty((2, 2, N))
        V4[0] = -D / h ** 2
        V4[1] = D / h ** 2
        return V1, V2, V3, V4

    def _jacobian_values(self, z, ctx):
        """The nonzero values in the order of the static pattern ``self._rows, self._cols``."""
        return np.concatenate([g.ravel()[ok] for g, ok in
                               zip(self._jacobian_groups(z, ctx), self._ok)])

    def jacobian_sparse(self, z, ctx):
        """The analytic Jacobian as a ``scipy.sparse.csr_matrix`` (tests, inspection)."""
        from scipy.sparse import coo_matrix

        v = self._jacobian_values(z, ctx)
        return coo_matrix((v, (self._rows, self._cols)), shape=(self.size, self.size)).tocsr()

    def _banded(self, z, ctx):
        r"""The Jacobian in LAPACK ``gbsv`` band storage: a Fortran-ordered view
        ``ab[kl + ku + i - j, j] = J[i, j]`` of shape (2 kl + ku + 1, 3N+2), the first kl rows
        being the workspace of the LU fill-in.  The buffer is reused (and overwritten by the
        factorisation) at every call."""
        self.counters.jac_evals += 1
        buf = self._abuf
        buf.fill(0.0)
        for g, p in zip(self._jacobian_groups(z, ctx), self._pos):
            buf[p] = g.ravel()
        return buf[:-1].reshape(self.size, self._ldab).T

    # ---------------------------------------------------------------------------- one step
    def _context(self, t_new, Xstar, hist, c, bend=1.0):
        """Everything of a step that Newton's iterations share: frame of the lagged state,
        :math:`\\kappa_0` at :math:`t^n` and :math:`\\kappa_{0,i}\\mathbf e^*_{{\\rm n},i}`,
        :math:`\\gamma\\mathbf e^*_{{\\rm t},i}`, history and step factor (the mobility
        :math:`\\mathbf M_i`, needed only where a Jacobian is built, on first use:
        :meth:`_mobility`).  The frame terms are computed on first use by the numpy path
        (:meth:`_frame_terms`); the compiled kernel computes them itself from ``Xstar`` and
        ``k0`` (:func:`~rftbench.formulations._method_b_kernel._frame`)."""
        return {"Xstar": Xstar, "k0": self._kappa0_nodes(t_new), "hist": hist, "c": c,
                "bend": bend, "M": None}

    def _frame_terms(self, ctx):
        """``ctx`` with the numpy path's frame terms (``eti``, ``k0en``, ``get``, ``hist_i``)
        of :meth:`_context`, computed once."""
        if "eti" not in ctx:
            eti, eni = _frame(ctx["Xstar"])
            ctx.update(k0en=ctx["k0"][1:-1, None] * eni, eti=eti, get=self.params.gamma * eti,
                       hist_i=ctx["hist"][1:-1])
        return ctx

    @staticmethod
    def _mobility(ctx):
        r""":math:`\mathbf M_i=\mathbf I+\gamma\mathbf e^*_{{\rm t},i}\mathbf e^{*\rm T}_{{\rm t},i}`
        of the step's frame, shape (2, 2, N-1), computed once per context."""
        if ctx["M"] is None:
            e = np.ascontiguousarray(ctx["eti"].T)      # (after _frame_terms: _jacobian_groups)
            M = np.ascontiguousarray(ctx["get"].T)[:, None] * e[None]
            M[0, 0] += 1.0
            M[1, 1] += 1.0
            ctx["M"] = M
        return ctx["M"]

    def _kappa0_nodes(self, t):
        r""":math:`\kappa_0(s_i,t)` at the nodes: :meth:`Forcing.kappa0
        <rftbench.model.Forcing.kappa0>`'s sum of harmonics
        :math:`A_m(s_i)\cos(m\omega t)-B_m(s_i)\sin(m\omega t)`, with the profiles at the nodes
        evaluated once per forcing (the same operations, so the same values to the bit);
        a forcing of another class falls back to its own ``kappa0``."""
        f = self.forcing
        if type(f) is not Forcing:
            return f.kappa0(self.s_nodes, t)
        if self._k0_forcing is not f:
            s = np.asarray(self.s_nodes, dtype=float)
            self._k0_table = [(f.omega * hm.m, hm.A(s, 0), hm.B(s, 0)) for hm in f.harmonics]
            self._k0_forcing = f
        t = np.asarray(t, dtype=float)
        out = np.zeros(self.n + 1)
        for wm, A, B in self._k0_table:
            ph = wm * t
            out = out + A * np.cos(ph) - B * np.sin(ph)
        return out

    def step_matrix(self, shape, t: float = 0.0, h: float = 1e-3):
        r"""Newton matrix of the first step of size ``h`` from ``shape`` at ``t`` (dense; the
        tension DAE's own Newton, :meth:`jacobian_sparse`, at the start positions and zero
        tension; ``h`` replaces the step factor of :meth:`_context`)."""
        X = np.asarray(shape.positions(self.s_nodes), dtype=float)
        ctx = self._context(t + h, X, X, h / self.h)
        return self.jacobian_sparse(self._pack(X, np.zeros(self.n)), ctx).toarray()

    def consistent_state(self, X0, t0):
        r"""Project initial positions onto the algebraic constraints of eq. ``method_b``.

        The limit :math:`\Delta t\to0` of one backward Euler step: bending drops out of the
        velocity rows while the tension impulse :math:`\lambda_{j+1/2}=\Delta t\,\hat\tau_{j+1/2}`
        stays finite, so the interior nodes move only along the constraint gradients,

        .. math::

            \mathbf X_i-\mathbf X_i^0 = \frac1{\Delta s^2}(\mathbf I+\gamma\mathbf e_{{\rm t},i}
            \mathbf e_{{\rm t},i}^{\rm T})(\lambda_{i+1/2}\mathbf D_{i}-\lambda_{i-1/2}
            \mathbf D_{i-1}),\quad i=1..N-1,

        (:math:`\mathbf D_j=\mathbf X_{j+1}-\mathbf X_j`, boundary fluxes zero as in the step),
        with :math:`|\mathbf D_j|=\Delta s` for all j and :math:`\mathbf F_{1/2}=\mathbf F_{N-1/2}=0`
        (which fix the algebraic end nodes :math:`\mathbf X_0,\mathbf X_N`).  Frame and
        :math:`\kappa_0` are those of ``X0`` at ``t0``.  Used as the start of
        ``method_b_bdf2`` (and of ``method_b`` with ``consistent_start=True``).

        Returns
        -------
        X : ndarray (N+1, 2)
            Consistent positions (the tension-slot values of the projection are impulses, not
            tensions, and are discarded).
        """
        N = self.n
        ctx = self._context(t0, X0, X0, 1.0 / self.h, bend=0.0)
        z = self._newton(self._pack(X0, np.zeros(N)), ctx, t0)
        return self._unpack(z, N)[0]

    def _predict(self, zs, m):
        r"""Newton's first guess for the next step from the history ``zs`` (the last
        ``predictor + 1`` states, oldest first, :math:`z^0` with zero tension among them until
        that many steps are done) after ``m`` solved steps: ``(guess, linear)``, ``linear``
        the linear guess (None if ``guess`` is it), which :meth:`_solve_impl` uses instead
        where it was the closer one at the step before, and to fall back on
        (:meth:`_newton`).

        The guess is the polynomial extrapolation of order
        :math:`p=\min(` ``predictor`` :math:`,\ m-1)` through the last :math:`p+1` solved
        steps (:math:`m` of them),
        :math:`z^n_{\rm guess}=\sum_{k=1}^{p+1}(-1)^{k+1}\binom{p+1}{k}z^{n-k}`, an
        :math:`O(\Delta t^{p+1})` approximation of :math:`z^n` on a smooth solution; before
        three steps are solved, the linear extrapolation :math:`2z^{n-1}-z^{n-2}` (with
        :math:`z^0`, as before this option existed) or, at the first step, :math:`z^0`.  The
        guess changes the iteration count, not the scheme: Newton stops on the same step-size
        test.  Measured (case 6, N = 100, dt = 1e-3, simplified Newton): 3.03 iterations per
        step with ``predictor=1``, 2.03 with 2 and 3, 1.06 with 4 (the guess is then within
        ``newton_tol`` of the root at most steps: one residual, one factorisation, one
        solve)."""
        if m == 0:
            return zs[0], None
        p = min(self.predictor, m - 1)
        if p < 2:
            return 2.0 * zs[-1] - zs[-2], None
        cf = _EXTRAPOLATION[p]
        g = cf[0] * zs[-1]
        for k in range(1, p + 1):
            g += cf[k] * zs[-1 - k]
        return g, 2.0 * zs[-1] - zs[-2]

    def _newton(self, z0, ctx, t_new, z0_linear=None):
        """Newton's method for one step from ``z0`` (:meth:`_newton_from`); if that fails
        and ``z0_linear`` (the linear extrapolation, :meth:`_predict`) is given, the step is
        redone from it, counted in ``predictor_fallbacks``: a high-order extrapolation through
        an unresolved initial layer can be a worse guess than the linear one."""
        if z0_linear is None:
            return self._newton_from(z0, ctx, t_new)
        try:
            return self._newton_from(z0, ctx, t_new)
        except SolverFailure:
            self.predictor_fallbacks += 1
            return self._newton_from(z0_linear, ctx, t_new)

    def _newton_from(self, z0, ctx, t_new):
        """Newton's method for one step from ``z0``.  Simplified Newton (this run's choice,
        ``_simplified``) that fails is retried from ``z0`` with exact Newton, counted in
        ``simplified_fallbacks``: its linear convergence from a frozen Jacobian can stall
        above the tolerance where exact Newton converges (seen: case 7, N = 100,
        dt = 1e-3, the first step from straight, last scaled step 9.2e-9 after 25
        iterations against newton_tol 1e-10, in the full report's 50-unit run)."""
        if not self._simplified:
            return self._newton_iterations(z0, ctx, t_new, False)
        try:
            return self._newton_iterations(z0, ctx, t_new, True)
        except SolverFailure:
            self.simplified_fallbacks += 1
            return self._newton_iterations(z0, ctx, t_new, False)

    def _newton_iterations(self, z0, ctx, t_new, reuse: bool):
        """The Newton iterations of :meth:`_newton`; ``reuse``: keep the first factorisation
        (simplified Newton).  Runs the compiled kernel (:meth:`_compiled`) or the numpy
        methods (:meth:`_iterate`), which give the same iterates; a failed or stalled solve
        ends in :meth:`_outcome`."""
        kern = None if self._run_numpy else self._compiled()
        tol_t = max(self.newton_tol, self._tau_floor)
        if kern is None:
            return self._outcome(*self._iterate(z0, ctx, reuse, tol_t), t_new)
        z = z0.copy()
        counts = np.zeros(4, np.int64)
        lo, up = self.lu_band
        con = np.ascontiguousarray
        with kern.first_call("newton"):
            code, it, value = kern.newton(
                z, self.n, self.h, self._h2, con(ctx["Xstar"], dtype=float), ctx["k0"],
                float(self.params.gamma), con(ctx["hist"], dtype=float), float(ctx["c"]),
                float(ctx["bend"]), self._Fcoef, self._in_plus[0], self._in_minus[0], lo, up,
                self.newton_tol, tol_t, ROUNDOFF_BAND, self.max_newton, bool(reuse), counts)
        cn = self.counters
        cn.rhs_evals += int(counts[0])
        cn.newton_iterations += int(counts[1])
        cn.jac_evals += int(counts[2])
        cn.lu_factorizations += int(counts[3])
        return self._outcome(code, it, value, z, t_new)

    def _kernel_for(self, nsteps: int):
        """The kernel module for a run of ``nsteps`` steps, or None for the numpy path: with
        ``kernel=None`` the kernel only where it is compiled already or pays for its
        compilation (:data:`COMPILE_PAYS_S`), the numpy path's work being counted per process."""
        kern = self._compiled()
        if kern is None or self.kernel == "numba":
            return kern
        cost = nsteps * (NUMPY_STEP_S[0] + NUMPY_STEP_S[1] * self.n)
        if kern.ready() or _NUMPY_WORK[0] + cost >= COMPILE_PAYS_S:
            return kern
        _NUMPY_WORK[0] += cost
        return None

    def _compiled(self):
        """The compiled kernel module of this instance's ``kernel`` choice (imported once),
        or None for the numpy path."""
        if self.kernel == "numpy":
            return None
        if self._kernel_module is None:
            try:
                from . import _method_b_kernel as kern
            except ImportError as exc:
                if self.kernel == "numba":
                    raise InputError(f"{self.name}: kernel='numba' needs numba ({exc}); "
                                     "kernel='numpy' runs without it") from None
                self.kernel = "numpy"
                return None
            self._kernel_module = kern
        return self._kernel_module

    def _iterate(self, z0, ctx, reuse: bool, tol_t: float):
        """The numpy path of :meth:`_newton_iterations`: ``(code, iteration, value, z)``, the
        outcome codes of this module (``CONVERGED``, ``ROUNDOFF``, the failures), as the
        compiled kernel returns them."""
        z = z0.copy()
        N = self.n
        lo, up = self.lu_band
        lu = None
        prev = math.inf
        growth = 0
        best = (math.inf, math.inf, None)          # smallest (X step, tau step) and its iterate
        size = math.inf
        for it in range(1, self.max_newton + 1):
            r = self._residual(z, ctx)
            if not np.isfinite(r).all():
                return NONFINITE_RESIDUAL, it, 0.0, z
            self.counters.newton_iterations += 1
            if lu is None:
                ab = self._banded(z, ctx)
                self.counters.lu_factorizations += 1
                # LAPACK gbsv on the preallocated band array (what solve_banded calls, minus
                # its validation and the copy into a fresh work array)
                lub, piv, dz, info = self._gbsv(lo, up, ab, -r, overwrite_ab=1, overwrite_b=1)
                if reuse and info == 0:
                    lu = (lub, piv)
            else:                                   # simplified Newton: reuse the factors
                dz, info = self._gbtrs(lu[0], lo, up, -r, lu[1], overwrite_b=1)
            if info != 0:
                return SINGULAR, it, float(info), z
            if not np.isfinite(dz).all():
                return NONFINITE_STEP, it, 0.0, z
            z += dz
            adz = np.abs(dz)
            adzn = adz[:3 * N].reshape(N, 3)
            ex = max(adzn[:, :2].max(), adz[3 * N:].max())
            et_ = adzn[:, 2].max() / max(1.0, np.abs(z[2:3 * N:3]).max())
            size = max(ex, et_)
            if ex > 10.0:       # a Newton update moving nodes by ten filament lengths
                return DIVERGED, it, ex, z
            if ex <= self.newton_tol and et_ <= tol_t:
                return CONVERGED, it, 0.0, z
            if size < max(best[0], best[1]):
                best = (ex, et_, z.copy())
            growth = growth + 1 if size > prev else 0
            if growth >= 4:
                break
            prev = size
        ex, et_, zb = best
        # a stalled solve: its best iterate, if the steps stagnated at the round-off floor
        if zb is not None and ex <= ROUNDOFF_BAND * self.newton_tol and et_ <= ROUNDOFF_BAND * tol_t:
            return ROUNDOFF, it, size, zb
        return (GREW if growth >= 4 else MAX_ITERATIONS), it, size, z

    def _outcome(self, code, it, value, z, t_new):
        r"""The result of a step's Newton solve: its solution ``z``, or
        :class:`SolverFailure` with the message of the failure ``code``.

        A solve that stalls (its step grew for 4 iterations, or ``max_newton`` iterations)
        returns its best iterate if that is within ``ROUNDOFF_BAND`` of the tolerances: the
        solve has reached its round-off floor (code ``ROUNDOFF``, counted in
        ``counters.roundoff_accepts``).  Seen on cases 8/9 at N = 100 after ~45 time units:
        steps stalling at 3e-10 against ``newton_tol`` = 1e-10 (the residual carries
        :math:`1/\Delta s^4`: its round-off, amplified by the Newton matrix, sits near the
        tolerance at this N)."""
        if code == CONVERGED:
            return z
        if code == ROUNDOFF:
            self.counters.roundoff_accepts += 1
            return z
        at = f"at t={t_new:.6g}"
        message = {
            NONFINITE_RESIDUAL: f"non-finite residual in Newton {at}",
            SINGULAR: f"singular Newton matrix {at} (gbsv info={int(value)})",
            NONFINITE_STEP: f"non-finite Newton step {at}",
            DIVERGED: f"Newton diverged {at} (|dX|={value:.3g} at iteration {it})",
            GREW: f"Newton diverged {at} (step grew for 4 iterations, |step|={value:.3g})",
            MAX_ITERATIONS: f"Newton did not converge in {self.max_newton} iterations {at} "
                            f"(last scaled step {value:.3g}, tol {self.newton_tol:g})",
        }[code]
        raise SolverFailure(f"{self.name}: {message}")

    # ---------------------------------------------------------------------------- outputs
    def _record(self, X, tau, t, theta0):
        kap = turning_angle_curvature(X)
        th = theta0 + np.concatenate(([0.0], np.cumsum(_turning_angles(X))))
        f = self.forcing
        ten = tension_from_tau_hat(tau, kap, f.kappa0(self.s_mid, t),
                                   (float(f.kappa0(0.0, t)), float(f.kappa0(1.0, t))))
        return X.copy(), kap, th, ten

    # ---------------------------------------------------------------------------- driver
    def _solve_impl(self, shape, t0, t_end, t_eval, dt, rtol, atol, progress):
        nsteps, dte = step_grid(t0, t_end, t_eval, dt)
        kern = self._kernel_for(nsteps)
        self._run_numpy = kern is None
        self.last_kernel = "numpy" if kern is None else "numba"
        try:
            return self._steps(shape, t0, t_eval, dte, nsteps, kern, progress)
        finally:
            self._run_numpy = False

    def _steps(self, shape, t0, t_eval, dte, nsteps, kern, progress):
        """:meth:`_solve_impl` on its step grid with the chosen path (``kern`` or numpy)."""
        N, h = self.n, self.h
        self._simplified = (nsteps >= LONG_RUN_STEPS if self.simplified_newton is None
                            else self.simplified_newton)
        self.simplified_fallbacks = 0
        self.predictor_fallbacks = 0
        self.linear_guesses = 0
        X = np.asarray(shape.positions(self.s_nodes), dtype=float)
        if self.consistent_start:
            X = self.consistent_state(X, t0)
        tau = np.zeros(N)
        th_ref = float(shape.theta(np.asarray(0.5 * h)))
        theta0 = _unwrap_to(_seg_angle(X), th_ref)
        pos = (t_eval - t0) / dte          # output times in units of steps
        out = {"t": [], "X": [], "kappa": [], "theta": [], "tension": []}
        k_eval = 0

        def emit(t, ra, rb=None, w=0.0):
            out["t"].append(t)
            for ia, key in enumerate(("X", "kappa", "theta", "tension")):
                out[key].append(ra[ia] if rb is None else (1.0 - w) * ra[ia] + w * rb[ia])

        st = {"prev": [X, None, t0, theta0], "prev_rec": None, "k": 0}

        def emit_due(n, cur_state):
            """Emit the output samples due at the end of step ``n`` (state ``cur_state``;
            ``st["prev"]`` the state of step n - 1), then make ``cur_state`` the previous."""
            prev_state, prev_rec, k_eval = st["prev"], st["prev_rec"], st["k"]
            if prev_state[1] is None:                # tension at t0: first step's (notes)
                prev_state[1] = cur_state[1]
            cur_rec = None
            while k_eval < t_eval.size and pos[k_eval] <= n + 1e-9:
                w = pos[k_eval] - (n - 1)
                if w <= 1e-9:
                    prev_rec = prev_rec or self._record(*prev_state)
                    emit(float(t_eval[k_eval]), prev_rec)
                else:
                    cur_rec = cur_rec or self._record(*cur_state)
                    if w >= 1.0 - 1e-9:
                        emit(float(t_eval[k_eval]), cur_rec)
                    else:
                        prev_rec = prev_rec or self._record(*prev_state)
                        emit(float(t_eval[k_eval]), prev_rec, cur_rec, w)
                k_eval += 1
            st.update(prev=list(cur_state), prev_rec=cur_rec, k=k_eval)

        bar = None
        if progress:
            import sys

            if sys.stderr.isatty():
                from tqdm import tqdm

                bar = tqdm(total=nsteps, desc=self.name, leave=False)
        try:
            if kern is None:
                self._python_steps(X, tau, theta0, t0, dte, nsteps, emit_due, bar)
            else:
                self._compiled_steps(kern, X, tau, theta0, t0, dte, nsteps, pos, t_eval,
                                     emit_due, st, bar)
        except SolverFailure as exc:
            if st["k"] == 0 and pos[0] <= 1e-9:
                # failed in the first step: keep the initial sample (no tension is known yet)
                prev_state = st["prev"]
                emit(float(t_eval[0]), self._record(prev_state[0], np.full(N, np.nan), t0,
                                                    prev_state[3]))
            exc.partial = self._raw(out) if out["t"] else None
            raise
        finally:
            if bar is not None:
                bar.close()
        return self._raw(out)

    def _python_steps(self, X, tau, theta0, t0, dte, nsteps, emit_due, bar):
        """The steps of :meth:`_solve_impl` one by one (the numpy path): the lagged frame
        and history, Newton's first guess (:meth:`_predict`), the solve (:meth:`_newton`),
        the closer guess for the next step, the segment angle; output through ``emit_due``."""
        N, h = self.n, self.h
        Xm1 = None                                   # X^{n-2} (BDF2 history)
        zs = [self._pack(X, tau)]                    # z^0 (tension 0), then the steps' z^n
        use_high = True
        for n in range(1, nsteps + 1):
            raise_if_interrupted()        # CasADi calls swallow Ctrl-C: check every step
            t_new = t0 + n * dte
            if self._bdf == 2 and Xm1 is not None:
                Xstar = 2.0 * X - Xm1                # second-order extrapolated frame
                hist = (4.0 * X - Xm1) / 3.0
                c = 2.0 * dte / (3.0 * h)
            else:                                     # backward Euler (and BDF2 start)
                Xstar, hist, c = X, X, dte / h
            ctx = self._context(t_new, Xstar, hist, c)
            high, linear = self._predict(zs, n - 1)
            if linear is None or use_high:
                z = self._newton(high, ctx, t_new, linear)
            else:
                z = self._newton(linear, ctx, t_new)
                self.linear_guesses += 1
            if linear is not None:      # the guess that was closer serves the next step
                use_high = np.abs(z - high).max() <= np.abs(z - linear).max()
            zs.append(z)
            if len(zs) > self.predictor + 1:
                del zs[0]
            Xn, taun = self._unpack(z, N)
            self.counters.steps += 1
            theta0 = _unwrap_to(_seg_angle(Xn), theta0)
            emit_due(n, (Xn, taun, t_new, theta0))
            Xm1, X = X, Xn
            if bar is not None:
                bar.update(1)

    def _compiled_steps(self, kern, X, tau, theta0, t0, dte, nsteps, pos, t_eval, emit_due,
                        st, bar):
        """The steps of :meth:`_solve_impl` by the compiled kernel
        (:func:`~rftbench.formulations._method_b_kernel.advance`, the same iterates as
        :meth:`_python_steps`), in batches that end where an output sample is due (at most
        :data:`STEP_BATCH` steps, so that Ctrl-C and the progress bar are served)."""
        N = self.n
        L = self.predictor + 1
        Zh = np.empty((L, self.size))
        Zh[0] = self._pack(X, tau)
        iv = np.array([0, 1, 1, 0, 1], np.int64)      # newest row, rows, use_high, X^{n-2}, n
        X = np.array(X, dtype=float, order="C")
        Xm1 = X.copy()
        theta = np.array([theta0, theta0])
        lo, up = self.lu_band
        tol_t = max(self.newton_tol, self._tau_floor)
        fail = np.zeros(3)
        n = 0
        while n < nsteps:
            raise_if_interrupted()
            k = st["k"]
            stop = nsteps
            if k < t_eval.size:                # the first step at whose end a sample is due
                stop = max(n + 1, math.ceil(float(pos[k]) - 1e-9))
                while stop > n + 1 and pos[k] <= stop - 1 + 1e-9:
                    stop -= 1
                while stop < nsteps and not pos[k] <= stop + 1e-9:
                    stop += 1
                stop = min(stop, nsteps)
            stop = min(stop, n + STEP_BATCH)
            K0 = np.array([self._kappa0_nodes(t0 + m * dte) for m in range(n + 1, stop + 1)])
            counts = np.zeros(9, np.int64)
            iv[4] = n + 1
            with kern.first_call("advance"):
                done = kern.advance(Zh, iv, _EXTRAPOLATION_TABLE, X, Xm1, theta, K0,
                                    float(t0), float(dte), self._bdf, N, self.h, self._h2,
                                    float(self.params.gamma), self._Fcoef, self._in_plus[0],
                                    self._in_minus[0], lo, up, self.newton_tol, tol_t,
                                    ROUNDOFF_BAND, self.max_newton, bool(self._simplified),
                                    counts, fail)
            cn = self.counters
            cn.rhs_evals += int(counts[0])
            cn.newton_iterations += int(counts[1])
            cn.jac_evals += int(counts[2])
            cn.lu_factorizations += int(counts[3])
            cn.roundoff_accepts += int(counts[4])
            cn.steps += int(counts[5])
            self.simplified_fallbacks += int(counts[6])
            self.predictor_fallbacks += int(counts[7])
            self.linear_guesses += int(counts[8])
            if bar is not None:
                bar.update(done)
            if done < stop - n:                     # the step n + done + 1 failed
                self._outcome(int(fail[0]), int(fail[1]), float(fail[2]), None,
                              t0 + (n + done + 1) * dte)
            if stop - n > 1:                        # the state before the last step is new
                st["prev"] = [Xm1.copy(), Zh[(iv[0] - 1) % L][2:3 * N:3].copy(),
                              t0 + (stop - 1) * dte, float(theta[0])]
                st["prev_rec"] = None
            n = stop
            emit_due(n, (X.copy(), Zh[iv[0]][2:3 * N:3].copy(), t0 + n * dte, float(theta[1])))

    def _raw(self, out):
        return RawSolution(
            t=np.asarray(out["t"]), X=np.asarray(out["X"]), kappa=np.asarray(out["kappa"]),
            s_kappa=self.s_nodes[1:-1].copy(), theta=np.asarray(out["theta"]),
            tension=np.asarray(out["tension"]), s_tension=self.s_mid.copy())


def _seg_angle(X):
    d = X[1] - X[0]
    return math.atan2(d[1], d[0])


def _unwrap_to(a, ref):
    """``a`` shifted by a multiple of 2 pi to lie within pi of ``ref``."""
    return a + 2.0 * math.pi * round((ref - a) / (2.0 * math.pi))


@register
class MethodBBDF2(MethodB):
    r"""Method (b) in space, BDF2 in time (not in the paper; for time-order comparisons).

    Steps :math:`n\ge2` solve
    :math:`(3\mathbf X^n-4\mathbf X^{n-1}+\mathbf X^{n-2})/(2\Delta t)=` the right-hand side
    of eq. ``method_b`` at :math:`t^n` with the frame :math:`\mathbf e_{\rm t}^*,\mathbf e_{\rm n}^*`
    of :math:`\mathbf X^*=2\mathbf X^{n-1}-\mathbf X^{n-2}` (eq. ``Qdisc``, second line), an
    O(:math:`\Delta t^2`) extrapolation of the implicit frame; step 1 is a backward Euler
    (``method_b``) step, whose O(:math:`\Delta t^2`) local error keeps the global order 2.
    The initial positions are first made consistent (:meth:`MethodB.consistent_state`;
    ``consistent_start=False`` reverts to the raw data).  Measured: order 2.0 on the shape
    (curvature, tension) of the Appendix wave case; positions at fixed t keep a first-order
    rigid-body offset from the unresolved initial layer (module notes).
    """

    name = "method_b_bdf2"
    description = ("classical tension DAE (X_i, tau_hat_{i+1/2}), BDF2 with extrapolated frame, "
                   "BE start, Newton with banded analytic Jacobian")
    paper_ref = "app:num; original_eqn_again, Qdisc, method_b (BDF2 variant, not in the paper)"
    time_order = 2.0
    #: as method_b, with the second-order step's report steps (Table and swimming: 1e-3)
    tuning = Tuning(ns=(16, 32, 64, 128, 256), ns_quick=(16, 32, 64, 128, 256),
                    dts=(0.17 / 100, 0.17 / 200, 0.17 / 400, 0.17 / 800, 0.17 / 1600),
                    dt_fine=1e-3, dt_swim=1e-3)
    _bdf = 2
    _consistent_default = True
