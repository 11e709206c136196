r"""Nonlinear optimal forcing: the periodic-orbit analogue of eqs. ``optimization``/``optimization2``.

Problem
-------
The preferred curvature is one temporal harmonic of the eigenmodes (Thm. ``thm:swimming``),

.. math::

    \kappa_0(s,t)=\sum_{k=1}^{k_{max}}\big(a_k\cos\omega t-b_k\sin\omega t\big)\psi_k(s),
    \qquad c=(a,b)\in\mathbb R^{2k_{max}},

and the filament is on its T-periodic orbit (Thm. ``thm:periodic``), computed by the
collocation of :mod:`rftbench.collocation`.  We *maximise the leftward mean speed*, i.e.

.. math::

    \min_{c,\;w}\ \bar U(w,c)\quad\text{s.t.}\quad G(w,\,Mc)=0,\qquad
    \begin{cases}\sum a_k^2=\sum b_k^2=A^2 & \text{(norm, analogue of eq. ``optimization2``)}\\
    W(w,c)=W^* & \text{(work, analogue of eq. ``optimization``)}\end{cases}

(either or both constraints), where

* :math:`G(w,p)=0` is the (row-equilibrated) collocation system of
  :class:`~rftbench.collocation.PeriodicCollocation` and :math:`p=Mc` its forcing data,
  linear in :math:`c` through :meth:`PeriodicFilamentProblem.forcing_basis` (the design hook:
  the transcription is reused unchanged, the coefficients simply become decision variables);
* :math:`W=-\frac1T\int_0^T\!\!\int_0^1\dot\kappa_0\bar\kappa\,ds\,dt` is the nonlinear
  mean power, the work per unit time (eq. ``work``: :math:`\langle\cdot\rangle` is the period
  average; sign of :mod:`rftbench.linear.theory`, :math:`W\ge0` to leading order).  The
  collocation measures the work over one period, ``work_per_period`` :math:`=TW`; the
  constraint is :math:`W_T/T=W^*`, so a work target means the same at every :math:`\omega` in
  the linear start (:func:`linear_start`, :math:`c^TDc=W^*`) and in the NLP (the two differed
  by the factor :math:`T` before 2026-12-17; identical at :math:`\omega=2\pi`, :math:`T=1`);
* :math:`\bar U=\mathbf D\cdot\mathbf e(\bar\theta)/T` is the mean speed: the centroid
  displacement per period :math:`\mathbf D=\int_0^T\mathbf V\,dt` (eq. ``basepoint``,
  :meth:`PeriodicFilamentProblem.centroid_velocity`) projected on the **mean orientation**
  :math:`\bar\theta=\frac1T\int_0^T\!\int_0^1\theta\,ds\,dt`.  Unlike the component along
  :math:`\mathbf e_t(0,0)` (``mean_speed_et0``, the definition of
  :meth:`PeriodicCollocation.outputs`) this is invariant under time shifts of the forcing
  (both :math:`\mathbf D` and :math:`\bar\theta` rotate with the gauge), so it is a property
  of the forcing alone, and it is what a time-stepper measures after the transient
  (:func:`verify_by_time_stepping`).  To leading order :math:`\bar U=U_{1,k_{max}}=c^TQc`
  (eq. ``swim_speed2``) and :math:`W=c^TDc`; the two projections differ by :math:`O(A^4)`.
  Leftward = negative: the linear optima minimise :math:`c^TQc<0`.

Gauge.  The work-only problem is invariant under time shifts
:math:`c\mapsto J_\phi c` (a rotation of each :math:`(a_k,b_k)` pair), so its optima form
circles; we fix the phase by the extra equality :math:`\sum a^2=\sum b^2` (always attainable
by a shift: :math:`|a(\phi)|^2-|b(\phi)|^2=\cos2\phi(|a|^2-|b|^2)-2\sin2\phi\,a\cdot b`
changes sign), which isolates the optima.  With the norm constraint the phase is fixed already.

Method
------
Default (``solver='auto'``, :data:`SOLVERS`): Newton's method on the KKT conditions of the NLP
**reduced to the coefficients** (:meth:`OptimalForcingNLP.reduced_newton`).  The orbit and the
three auxiliary scalars are eliminated by the implicit function theorem (the collocation
system is square and nonsingular on a periodic orbit, Thm. ``thm:periodic``), which leaves
:math:`2k_{max}` unknowns and 2-3 multipliers.  Exact reduced gradient (one adjoint solve),
exact reduced Hessian :math:`Z^T\nabla^2L\,Z` (the full Lagrangian Hessian below applied to
the :math:`2k_{max}` sensitivity columns), a dense KKT solve, an inertia correction where the
reduced Hessian is indefinite, and a second-order check at the end: a KKT point that is not
a minimum is ``failed``.  Per iterate: one Jacobian evaluation, one SuperLU factorisation of
the collocation block, :math:`2k_{max}+2` triangular solves, one Hessian, and a Newton orbit
re-solve from the first-order prediction :math:`w+Y\delta c` (1-2 iterations).
Measured (CPU seconds, one process, load 2-4; ``test_bench_optimum_reduced_vs_ipopt``, both
in one run, each including the time-stepper verification of :func:`rftbench.api.optimal_forcing`):
N = K = 32, k_max = 12, A = 1: 3 Newton-KKT iterations (KKT errors 4.4e-2, 1.5e-4, 1.0e-8,
3.8e-13; the polish on the stated gauge is converged at its start), 5.4 s against IPOPT's
13.7 s (15 iterations), speeds equal to 3e-15; N = K = 16, k_max = 6: 1.17 s against 1.96 s.
Where the reduced Newton does not converge (an orbit re-solve diverges, the iteration limit
:data:`REDUCED_MAX_ITER`, a singular KKT matrix, not a minimum) ``'auto'`` solves that step by
IPOPT on the full NLP, recorded in the step (``solver``, ``reduced_attempt``);
``solver='ipopt'`` uses IPOPT only (the former method), ``'reduced'`` the reduced Newton only.
Both solve the same discrete problem: ``tests/verification/test_optimize_reduced.py`` checks
the reduced derivatives against finite differences of Newton orbits and the two solvers'
optima against each other, and the report's nonlinear-optimum section repeats its
continuation by IPOPT.

IPOPT (MUMPS, METIS ordering) on the full NLP, decision variables :math:`(w,c)` plus three
auxiliary scalars (:meth:`OptimalForcingNLP.nlp_solver`), with **exact derivatives**: the
constraint Jacobian is assembled from the transcription's pointwise blocks
(:math:`\partial G/\partial c=(\partial G/\partial p)M`, dense functional rows by one reverse
sweep each) and the Lagrangian Hessian from dense pointwise Hessian blocks in
:math:`(x_{k,j},z_{k,j},c)` scattered by a constant gather matrix (checked against finite
differences of the Lagrangian gradient).  Measured: IPOPT's limited-memory Hessian (still
selectable, ``hessian='limited-memory'``) left the feasible region and diverged at
N = K = 16; CasADi's automatic Jacobian of the dense functional rows cost 0.5 s per
evaluation there (forward colouring), the explicit one is ~100x cheaper.  All constraints are
normalised (:math:`\sum a^2/A^2-1`, :math:`W/W^*-1`) and the objective divided by
:math:`|U^{lin}_{opt}|` at the current amplitude, so IPOPT's tolerances are relative.  A box
:math:`|c_k|\le1.001A` (implied by the norm constraint, inactive at the optima) keeps the
first iterations in the region of the orbit.

Start and continuation.  The start is the linear optimum of the same constraint set
(:func:`rftbench.linear.optimize.norm_constrained_optima` — the paper's case 8 — for norm
only; :func:`~rftbench.linear.optimize.solve_linear_optimum` with the work constraint),
scaled to the first continuation amplitude; the orbit is initialised by a Newton periodic
solve at that forcing.  The amplitude is then continued (:math:`A_j=0.25,0.5,1,2,\dots,A`,
the work target scaled with :math:`A_j^2`): at each step the coefficients are scaled by
:math:`A_j/A_{j-1}`, the orbit re-solved by Newton at those coefficients and IPOPT
warm-started with the previous multipliers.

Phase gauge (default with the norm constraint, ``gauge='phase'``).  The stated constraints
:math:`\sum a^2=\sum b^2` pin the time shift only weakly (curvature :math:`2|a\cdot b|` along
the shift orbit, module notes above) while :math:`\bar U` is shift-invariant, so the
Lagrangian Hessian is nearly singular along :math:`J_\phi c`; the nonlinear optimum lies
0.14-0.28 rad along that orbit from the (scaled) start, and IPOPT crept there: N = K = 16,
k_max = 6, A = 1: 29 + 12 + 10 iterations, the first step only "acceptable" (its point
2.4e-6 relative off in speed).  Each step is therefore solved in two stages: (1) the same NLP
with the weak gauge replaced by the phase condition :math:`t\cdot c=0`,
:math:`t=J'c_0=(-b_0,a_0)` at the step's start (norm: :math:`|c|^2=2A^2`), well conditioned;
(2) its optimum shifted in time onto the stated gauge (:func:`gauge_shift`, the smallest
shift), the orbit re-solved by Newton from the time-shifted orbit
(:meth:`PeriodicCollocation.time_shifted_guess`), and IPOPT on the *stated* NLP from there
(multipliers by least squares, :math:`\mu_0=10^{-6}`): the status reported is that of
stage (2), a KKT point of the stated discrete problem.  Measured (same run, CPU):
N = K = 16, k_max = 6, A = 1: 8+2, 3+3, 4+2 iterations, all "Solve_Succeeded", speeds equal
to 2e-12 (A = 1) and 3e-13 (A = 0.5); the old first step's "acceptable" point differs by 2.4e-6.
N = K = 32, k_max = 12, A = 1 (same process): old 27 + 24 + 100 iterations ("acceptable",
"acceptable", "optimal"), 224 s CPU; new 13 + 27 + 6 = 46 (stage 1: 7, 4, 4), all
"Solve_Succeeded", 78 s CPU (with the polish's ``acceptable_iter`` at 3: 23 iterations, 51 s,
the first step "acceptable").  Speeds: A = 0.25 and 0.5 differ from the old acceptable points
by 1.2e-7 and 3.8e-5 relative (the new ones faster); A = 1 by 3.4e-7 (the old one faster:
both are IPOPT optima of the weakly pinned problem; the grid's own error is ~1e-7, see
``tests/benchmarks/test_bench_optimize.py``).
Work only (``gauge='norm'`` by default): its gauge is well conditioned (shift 2e-6), the
stages would cost 26 instead of 18 iterations.

Resolution.  ``k_max`` is refused (``InputError``) beyond the modes the Chebyshev N resolves
(:func:`resolved_modes`: every discrete relaxation rate within ``MODE_RTOL`` of
:math:`\xi_k^4`).  Measured at N = K = 16, k_max = 12, A = 0.25 (where :math:`\lambda_{12}`
is 4x too large, :math:`\lambda_{10}` 31 % off): IPOPT drove the objective to 1000x the linear
optimum through infeasible iterates and stopped after 230 iterations with
``Error_In_Step_Computation``.

Build once; where the time goes (issue 14 section 1).  Nothing symbolic depends on the
forcing or on :math:`\gamma`: amplitude, work target, objective scale, :math:`\gamma` and the
transcription's row equilibration are NLP parameters, so :func:`cached_nlp` keeps one
:class:`OptimalForcingNLP` (functions and IPOPT instances) per discretisation, :math:`k_{max}`
and :math:`\omega` (LRU, :data:`NLP_CACHE_SIZE`; a :math:`\gamma` sweep reuses it), and
``amplitudes='adaptive'`` goes straight to the target when the scaled linear optimum is a
good start.  Measured (CPU seconds, ``time.process_time``, 2 cores
shared with 8-10 other jobs; IPOPT's timing statistics): N = K = 32, k_max = 12, A = 1, main's
method 80.9 s in the solver (46 iterations; the Lagrangian Hessian 0.55 s and the Jacobian
0.16 s per evaluation, MUMPS ~0.5 s per iteration, symbolic builds ~8 s), end to end from the
CLI 75.5 s (user); adaptive (tol 1e-9, :data:`ADAPTIVE_TOL_FACTOR`): 13 + 5 iterations,
31.1 s in the solver, CLI 32.2 s (user) with its verification, 1.3e-8 - 1.6e-8 faster (at tol 1e-7: 13 + 2, CLI 26.2 s, but 6.9e-7 slower; see
``tests/benchmarks/test_bench_optimize_speed.py``).  N = K = 16,
k_max = 6: CLI 6.6 s -> 3.8 s (user); a second call through the cache skips ~0.8 s of builds.
What is left is IPOPT's own work: at N = K = 16 the Hessian (50 ms per evaluation, 164k SX
instructions per collocation point for a 45 x 45 block) is half of it; CasADi's JIT of that
block ran 5.6x faster (-O1) but took 68-82 s to compile, so it is not used.

:math:`\gamma` and :math:`\omega` in the built NLP (issue 14).  :math:`\gamma` is an NLP
parameter (:meth:`OptimalForcingNLP.nlp_parameters`: ``q``, :math:`\gamma`, the row scale;
an input of the transcription, the functionals and the Hessian blocks).  Measured (CPU per
point, one BLAS thread, default reduced solver): five :math:`\gamma` at N = K = 16,
k_max = 6, A = 1: 0.93 s per point before (a build each), 0.695 s after the first (ratio 0.75,
``test_bench_optimum_cached_gamma_sweep``), speeds 2e-16 - 5e-15 from the former code.
:math:`\omega` is still folded in — the forcing basis :math:`M` (:math:`\dot\kappa_0` rows
:math:`\propto\omega`, phases :math:`\omega t_{k,j}`), the :math:`-\omega` of the Hessian blocks,
:math:`T` and the weights :math:`hb_j` of the functionals and the Lagrangian Hessian — so it
stays in :func:`cached_nlp`'s key: an :math:`\omega` sweep pays the build, the difference
above (0.24 s per point at N = K = 16, k_max = 6; ~1.4 s of ~22 s at N = K = 32, k_max = 12,
"builds" below).  Making it a parameter means :math:`M=M_0+\omega M_1` with phases
:math:`2\pi(k+\tau_j)/K` and :math:`(\omega,T,h)` in the NLP parameters; those are the lines of
:math:`M` and the Hessian blocks that the temporal-harmonics work (m_max > 1) rewrites, so it is
left for after that.

The remaining factor (second pass; CPU seconds, ``time.process_time`` and IPOPT's timing
statistics, N = K = 32, k_max = 12, A = 1, 2 cores at load 4-8).  Before: CLI 34.5 s
(user + sys); in ``api.optimal_forcing`` 38.3 s = IPOPT 30.6 (phase stage 13 iterations:
Hessian 6.8 = 13 x 0.52, Jacobian 1.4, MUMPS 7.3 of which symbolic 0.95; polish 5 iterations
9.4: Hessian 2.6, MUMPS 4.8) + builds 3.4 (the SX Hessian blocks 2.0) + Newton start 2.0
(row equilibration 1.0) + verification 1.3 + resolution check 0.5 + imports 1.0.  Two
changes: the Hessian blocks by MX AD (:data:`HESSIAN_AD`: 0.2-0.3 s per evaluation, build
0.1 s) and the phase stage started at :data:`START_MU_INIT` (10 iterations instead of 13).
After: CLI 20.0 s; in the API 22.1 s = IPOPT 16.1 (phase stage 10 iterations 9.9: Hessian 3.1,
Jacobian 1.0, MUMPS 4.6 of which symbolic 0.7; polish 3 iterations 6.2: Hessian 1.0, MUMPS 3.4
of which a second symbolic analysis 1.0, least-squares multipliers 1.3) + builds 1.4 + Newton
start 2.5 + verification ~0.5 (``api.VERIFY_WINDOW_PERIODS``) + the rest.  Speed 5.9e-10
relative from before (both "Solve_Succeeded", tol 1e-9).  What remains above the 10 s target on this path
is the full-space KKT factorisation (~0.35 s each, ~17 per run; the dense coupling of the
2 k_max coefficients to every collocation point is intrinsic to this formulation), the
polish's own symbolic analysis and multiplier start, and the Hessian (a hand-assembled
:math:`L^TH_uL` from pointwise node fields would be ~10x cheaper than MX AD).  Single-threaded
OpenBLAS moves the speed by round-off (3e-9 relative, MUMPS' BLAS); since 2026-12-17 the API
and the command line run one BLAS thread (:mod:`rftbench._blas`): at N = K = 16, k_max = 6
2.13 s against 2.77 s with two threads (idle machine; 2.8 against 3.6 s CPU at load ~4), but
at N = K = 32, k_max = 12 on an idle machine MUMPS' fronts gain from the second core (26.6 s
wall, 36.5 s CPU with two threads; 31.7 s with one): ``RFTBENCH_BLAS_THREADS=2`` there, for
``solver='ipopt'`` (the reduced Newton-KKT default is faster with one thread: README).

Every IPOPT solve records ``return_status``, iterations and the constraint violation.  A step
is ``"optimal"`` (``Solve_Succeeded``) or ``"acceptable"``
(``Solved_To_Acceptable_Level``) only if in addition its max scaled constraint violation is
below ``constraint_tol``, its coefficients are off the safeguard box and its work per period
is positive (on a periodic orbit
:math:`W` is the dissipation; an "acceptable" IPOPT point with :math:`W<0` was seen at
N = K = 16, A = 2.5); otherwise ``"failed"`` — the continuation stops and the numbers are
kept but flagged (``status != optimal/acceptable``); they are never an optimum.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from functools import lru_cache

import casadi as ca
import numpy as np

from .collocation import Collocation, PeriodicCollocation, PeriodicFilamentProblem
from ._util import InputError, NumericFunction, SolverCache, Status, quiet_c_output, raise_if_interrupted
from .model import Eigenmode, Params, eigenmode_forcing

__all__ = ["time_shift", "delta_modulo_time_shift", "NonlinearOptimum", "OptimalForcingNLP", "solve_nonlinear_optimum",
           "verify_by_time_stepping", "continuation_amplitudes", "linear_start", "MIN_N",
           "CONVERGED_STATUSES", "GAUGES", "MODE_RTOL", "resolved_modes", "gauge_shift",
           "cached_nlp", "clear_nlp_cache", "NLP_CACHE_SIZE", "ADAPTIVE_MAX_ITER", "HESSIAN_AD", "START_MU_INIT",
           "ADAPTIVE_TOL_FACTOR", "SOLVERS", "REDUCED_MAX_ITER", "phase_parameters"]

#: Smallest Chebyshev N accepted (the spectral space needs N >= 8 in practice).
MIN_N = 8
#: Gauges of the time-shift symmetry in the NLP: ``norm`` (the stated constraints
#: :math:`\sum a^2=\sum b^2` pin the phase, weakly) or ``phase`` (a phase condition, then a
#: shift to the stated constraints; see :func:`solve_nonlinear_optimum`).
GAUGES = ("norm", "phase")
#: Largest relative error of the discrete relaxation rate of a forced mode
#: (:func:`resolved_modes`): beyond it ``k_max`` is refused for the given N.
MODE_RTOL = 1e-2
#: Automatic differentiation of the pointwise Lagrangian Hessian blocks
#: (:meth:`OptimalForcingNLP._hessian_blocks`): ``mx`` (default) or ``sx`` (the former, expanded).
#: Measured (CPU, one process, 96 collocation points, N = 32, k_max = 12, 89 x 89 blocks):
#: build 1.44 s (sx) vs 0.10 s (mx), one evaluation 0.51 s vs 0.12 s, entries equal to
#: 4e-16 relative to the largest (2.2e-8 of 5.2e7).
HESSIAN_AD = ("mx", "sx")
#: Statuses reported as optima.
CONVERGED_STATUSES = (Status.SUCCESS, Status.ACCEPTABLE)
#: IPOPT iterations allowed to the direct step of ``amplitudes='adaptive'`` before it falls
#: back to the continuation sequence (measured 13 at N = K = 32, k_max = 12, A = 1).
ADAPTIVE_MAX_ITER = 60
#: ``tol`` of that direct step relative to the caller's.  Measured at N = K = 32, k_max = 12,
#: A = 1 (speeds relative to the direct step at tol 1e-9, 13 + 5 iterations): direct at tol
#: 1e-7 (13 + 2) stopped 6.9e-7 short, the continuation [0.25, 0.5, 1] at 1e-7 1.6e-8 short
#: (the objective is flat along the time-shift orbit: a small KKT error does not bound the
#: speed as tightly from a far start).
ADAPTIVE_TOL_FACTOR = 1e-2
#: IPOPT ``mu_init`` of the phase-gauge stage of a step started cold (IPOPT's default 0.1 is
#: the former setting, ``start_mu=None``).  The only bounds are the inactive safeguard box,
#: so the barrier path from 0.1 costs iterations and nothing else.  Measured (CPU, same
#: code otherwise): N = K = 16, k_max = 6, A = 1: stage 1 15 -> 10 iterations (1e-3: 12),
#: speeds equal to 2e-15; N = K = 32, k_max = 12, A = 1: 13 -> 10 (+ 3 polish), 26.8 ->
#: 18.7 s in the solver, speed 6e-10 - 7e-9 relative from the runs at 0.1 (the spread of the
#: direct step's own tolerance, see ``ADAPTIVE_TOL_FACTOR``).
START_MU_INIT = 1e-5
#: Solvers of a continuation step (:func:`solve_nonlinear_optimum`): ``reduced`` (Newton on the
#: KKT conditions reduced to the coefficients, :meth:`OptimalForcingNLP.reduced_newton`),
#: ``ipopt`` (the full-space NLP) and ``auto`` (reduced; IPOPT for a step where it fails).
SOLVERS = ("auto", "reduced", "ipopt")
#: Newton-KKT iterations allowed per stage of a step (quadratic convergence: measured 3 from
#: the scaled linear optimum at N = K = 16 and 32, A = 1).
REDUCED_MAX_ITER = 30
#: Newton iterations of the orbit re-solve inside a Newton-KKT iteration (from the first-order
#: prediction it takes 1-2) and step halvings when it fails: a diverging orbit solve is
#: abandoned early.  Measured on a failing call (work only, W* = 0.0437, N = K = 24, whose
#: linear optimum has A = 10.3: the direct step and the continuation's step A = 8 fail, as
#: IPOPT's do): 160 s CPU with 50 iterations and 4 halvings, 58 s with 12 and 3, 15 s with 6
#: and 3 (each diverging iteration costs ~0.17 s there).
ORBIT_MAX_ITER = 6
ORBIT_HALVINGS = 3
#: Inertia correction of a Newton-KKT iteration whose reduced Hessian is not positive definite
#: on the constraints' null space: :math:`H_r+(\epsilon\max|\mu|-\mu_{min})I` with this
#: :math:`\epsilon` (the converged point is still checked with the unmodified Hessian).
INERTIA_SHIFT = 1e-2


def continuation_amplitudes(amplitude: float, first: float = 0.25) -> list[float]:
    r"""``[first, 2 first, 4 first, ..., amplitude]`` (just ``[amplitude]`` if it is
    ``<= first``); the last step is always exactly ``amplitude``."""
    amplitude = float(amplitude)
    if amplitude <= first:
        return [amplitude]
    out = [first]
    while 2 * out[-1] < amplitude * (1 - 1e-12):
        out.append(2 * out[-1])
    out.append(amplitude)
    return out


def time_shift(c, phi: float) -> np.ndarray:
    r"""The forcing ``c = (a, b)`` shifted in time by :math:`\phi/\omega`:
    :math:`(a,b)\mapsto(\cos\phi\,a-\sin\phi\,b,\ \sin\phi\,a+\cos\phi\,b)`."""
    c = np.asarray(c, dtype=float)
    k = c.size // 2
    a, b = c[:k], c[k:]
    return np.concatenate([math.cos(phi) * a - math.sin(phi) * b,
                           math.sin(phi) * a + math.cos(phi) * b])


def delta_modulo_time_shift(c, c_ref) -> tuple[float, float]:
    r""":math:`\min_\phi|J_\phi c-c_{ref}|` and the minimising :math:`\phi` (closed form:
    :math:`c_{ref}\cdot J_\phi c=C\cos\phi+S\sin\phi`).  Speeds and works (nonlinear and
    linear) are invariant under :math:`J_\phi`; the norm constraint pins the phase only
    weakly (for case 8, :math:`|a(\phi)|^2-|b(\phi)|^2` has amplitude :math:`2|a\cdot b|\approx0.021`),
    so this is the meaningful distance between forcings."""
    c, r = np.asarray(c, dtype=float), np.asarray(c_ref, dtype=float)
    k = c.size // 2
    a, b, ar, br = c[:k], c[k:], r[:k], r[k:]
    C, S = a @ ar + b @ br, br @ a - ar @ b
    phi = math.atan2(S, C)
    return float(np.linalg.norm(time_shift(c, phi) - r)), phi


@lru_cache(maxsize=None)
def resolved_modes(n: int, rtol: float = MODE_RTOL) -> tuple[int, tuple]:
    r"""How many eigenmodes the Chebyshev space of ``n`` resolves: the largest :math:`k` with
    every discrete relaxation rate :math:`\lambda_j^h`, :math:`j\le k`
    (:meth:`PeriodicFilamentProblem.relaxation_rates`), within ``rtol`` of
    :math:`\lambda_j=\xi_j^4`; and the relative errors :math:`|\lambda_j^h/\lambda_j-1|`.

    Measured (``rtol`` = 1e-2): N = 12 -> 5, 16 -> 7, 20 -> 10, 24 -> 12, 28 -> 15, 32 -> >= 16;
    at N = 16, :math:`\lambda_8` is off by 1.5e-2, :math:`\lambda_{10}` by 0.31 and
    :math:`\lambda_{12}` by a factor 4.
    """
    from .eigen import eigenvalues

    forcing = eigenmode_forcing(np.zeros((1, 1)), np.zeros((1, 1)))
    lam_h = PeriodicFilamentProblem(forcing, None, int(n)).relaxation_rates()
    rel = np.abs(lam_h / eigenvalues(lam_h.size) - 1.0)
    bad = np.flatnonzero(~(rel <= rtol))
    return (int(bad[0]) if bad.size else int(rel.size)), tuple(float(r) for r in rel)


def _check_resolution(n: int, k_max: int) -> None:
    """``InputError`` if the forced modes are not resolved by ``n`` (:func:`resolved_modes`)."""
    kr, rel = resolved_modes(n)
    if k_max <= kr:
        return
    n_min = n + 1
    while resolved_modes(n_min)[0] < k_max:
        n_min += 1
    raise InputError(
        f"k_max = {k_max} is not resolved at N = {n}: the discrete relaxation rate of "
        f"psi_{kr + 1} is off by {rel[kr]:.2g} relative (of psi_{k_max}: "
        f"{rel[k_max - 1] if k_max <= len(rel) else math.inf:.2g}); N = {n} resolves "
        f"k_max <= {kr} (rates within {MODE_RTOL:g}); k_max = {k_max} needs N >= {n_min}")


def _check_inputs(n, intervals, k_max, amplitude, work, norm_constraint, degree):
    for name, v, lo in (("n", n, MIN_N), ("intervals", intervals, 2), ("k_max", k_max, 1),
                        ("degree", degree, 1)):
        if isinstance(v, bool) or int(v) != v or v < lo:
            raise InputError(f"{name} must be an integer >= {lo}, got {v!r}")
    _check_resolution(int(n), int(k_max))
    if not norm_constraint and work is None:
        raise InputError("no constraint: give --work and/or keep the norm constraint "
                         "(the speed is unbounded otherwise)")
    if work is not None:
        work = float(work)
        if not (math.isfinite(work) and work > 0):
            raise InputError(f"work must be finite and > 0, got {work!r}")
    if norm_constraint:
        if amplitude is None:
            amplitude = 1.0
        amplitude = float(amplitude)
        if not (math.isfinite(amplitude) and amplitude > 0):
            raise InputError(f"amplitude must be finite and > 0, got {amplitude!r}")
        if k_max < 2:
            raise InputError("k_max must be >= 2 with the norm constraint (U = 0 for k_max = 1)")
    elif amplitude is not None:
        raise InputError("without the norm constraint the amplitude is fixed by --work; "
                         "do not pass --amplitude")
    return int(n), int(intervals), int(k_max), amplitude, work, int(degree)


def linear_start(k_max: int, amplitude: float | None, work: float | None, norm_constraint: bool,
                 gamma: float = 1.0, omega: float = 2 * math.pi) -> dict:
    r"""Linear optimum of the same constraint set, at the *target* amplitude/work.

    Returns ``a, b`` (k_max,), ``amplitude`` :math:`\sqrt{(|a|^2+|b|^2)/2}`, ``U`` :math:`=c^TQc`,
    ``W`` :math:`=c^TDc`, ``U_unit`` (the optimum per unit :math:`A^2`), ``source``.

    * norm only: :math:`A\,\cdot` case 8 of :func:`norm_constrained_optima` (closed form);
    * norm + work: unit-norm optimum with work :math:`W^*/A^2` (IPOPT multistart; infeasible
      targets raise ``ValueError``);
    * work only: the work-constrained optimum (IPOPT multistart), then time-shifted to the
      gauge :math:`|a|=|b|` (module notes) — linear :math:`U`, :math:`W` are shift-invariant.
    """
    from .linear.optimize import norm_constrained_optima, solve_linear_optimum
    from .linear.theory import quadratic_forms

    Q, D = quadratic_forms(1, k_max, omega, gamma)
    if norm_constraint and work is None:
        opt = norm_constrained_optima(k_max, gamma, omega)[0]
        a, b, src = np.array(opt.a), np.array(opt.b), "norm_constrained_optima()[0] (case 8)"
    elif norm_constraint:
        lo = solve_linear_optimum(1, k_max, work_constraint=True, norm_constraint=True,
                                  work=work / amplitude ** 2, gamma=gamma, omega=omega)
        if not lo.feasible:
            wmin, wmax = lo.work_range_under_norms
            raise InputError(f"work {work:g} is infeasible at amplitude {amplitude:g} for linear "
                             f"theory: W must be in [{wmin * amplitude**2:.6g}, "
                             f"{wmax * amplitude**2:.6g}]")
        a, b, src = lo.a[0].copy(), lo.b[0].copy(), "solve_linear_optimum(work+norm)"
    else:
        lo = solve_linear_optimum(1, k_max, work_constraint=True, norm_constraint=False,
                                  work=work, gamma=gamma, omega=omega)
        if not lo.feasible:
            raise InputError(f"linear work-constrained optimum failed: {lo.status}")
        a, b = lo.a[0].copy(), lo.b[0].copy()
        # time shift (a, b) -> (cos phi a - sin phi b, sin phi a + cos phi b) to |a| = |b|
        A2, B2, AB = a @ a, b @ b, a @ b
        phi = 0.5 * math.atan2(A2 - B2, 2 * AB)     # cos2phi(A2-B2) - 2 sin2phi AB = 0
        c, s = math.cos(phi), math.sin(phi)
        a, b = c * a - s * b, s * a + c * b
        src = "solve_linear_optimum(work), time-shifted to |a| = |b|"
    if norm_constraint:
        a, b = amplitude * a / np.linalg.norm(a), amplitude * b / np.linalg.norm(b)
    x = np.concatenate([a, b])
    A = math.sqrt(0.5 * (x @ x))
    U, W = float(x @ Q @ x), float(x @ D @ x)
    return {"a": a, "b": b, "amplitude": A, "U": U, "W": W, "U_unit": U / A ** 2,
            "source": src, "Q": Q, "D": D}


#: Most NLPs kept by :func:`cached_nlp` (least recently used dropped first); one N = K = 32,
#: k_max = 12 instance with its solvers holds ~0.3 GB.
NLP_CACHE_SIZE = 3
_NLP_CACHE = SolverCache(NLP_CACHE_SIZE)


def cached_nlp(n, intervals, degree, scheme, k_max, c_ref, gamma=1.0,
               omega=2 * math.pi, hessian_ad: str = "mx") -> "OptimalForcingNLP":
    r"""The :class:`OptimalForcingNLP` of this discretisation, built once per process.

    Keyed on everything that changes the symbolic graph — ``n``, ``intervals``, ``degree``,
    ``scheme``, ``k_max``, :math:`\omega`, ``hessian_ad`` — and reset to ``c_ref`` and
    :math:`\gamma` (:meth:`OptimalForcingNLP.reset`); amplitudes, work targets, row scalings
    and :math:`\gamma` are NLP parameters, so continuation steps, repeated calls and
    amplitude/work/:math:`\gamma` sweeps reuse the built functions and IPOPT instances.
    (:math:`\omega` stays in the key: it is folded into the forcing basis :math:`M`, the
    Hessian blocks and the period of the functionals; see :class:`OptimalForcingNLP`.)  The
    instance holds this call's ``c_ref`` and :math:`\gamma` until the next call re-points it.
    Bounded: at most :data:`NLP_CACHE_SIZE` entries (LRU).  :func:`clear_nlp_cache` empties it.
    """
    key = (int(n), int(intervals), int(degree), str(scheme), int(k_max), float(omega),
           str(hessian_ad))
    return _NLP_CACHE.get(key, lambda: OptimalForcingNLP(n, intervals, degree, scheme, k_max, c_ref,
                                                         gamma, omega, hessian_ad),
                          lambda nlp: nlp.reset(c_ref, gamma))


def clear_nlp_cache() -> None:
    """Drop every NLP kept by :func:`cached_nlp` (MUMPS' banner on stdout silenced)."""
    _NLP_CACHE.clear()


class OptimalForcingNLP:
    r"""The collocation NLP with the forcing coefficients as decision variables.

    Built by composition from outside the transcription: :math:`p=Mc` with the constant
    :math:`M` from :meth:`PeriodicFilamentProblem.forcing_basis` at the collocation times
    (column order of :meth:`PeriodicCollocation.parameters`), the scaled residual
    ``g_scaled(w, M c)`` of the transcription (its exact sparse Jacobian is the custom
    Jacobian, so :math:`\partial G/\partial c=(\partial G/\partial p)M`), and the speed and work
    functionals below as mapped SX functions of :math:`(x,z,p)` at the collocation points,
    integrated with the collocation weights :math:`hb_j`.

    Parameters
    ----------
    n, intervals, degree, scheme : discretisation (Chebyshev N; K, d, scheme of
        :class:`~rftbench.collocation.Collocation`).
    k_max : int
    c_ref : array (2 k_max,)
        Reference coefficients: the forcing object of the problem (its linear guess and row
        scaling are taken at ``c_ref``).
    gamma, omega : float
        :math:`\gamma` is a runtime parameter (an input of every built function; the NLP's
        parameter vector carries it, :meth:`nlp_parameters`), so :meth:`reset` changes it
        without a rebuild.  :math:`\omega` is folded in (the forcing basis :math:`M`, the
        :math:`-\omega` of :math:`\dot\kappa_0` in the Hessian blocks, :math:`T` and the
        quadrature weights :math:`hb_j` of the functionals); the transcription inside takes
        :math:`h` as a parameter but is given this :math:`\omega`'s.
    hessian_ad : {'mx', 'sx'}
        How the pointwise Lagrangian Hessian blocks are differentiated (:meth:`_hessian_blocks`,
        :data:`HESSIAN_AD`): ``'mx'`` (default) keeps the Chebyshev derivative matrices as
        dense matrix products, ``'sx'`` (the former method, kept for comparison) expands them
        into scalar instructions.  Same Hessian to round-off.
    """

    def __init__(self, n, intervals, degree, scheme, k_max, c_ref, gamma=1.0, omega=2 * math.pi,
                 hessian_ad: str = "mx"):
        if hessian_ad not in HESSIAN_AD:
            raise InputError(f"hessian_ad must be one of {', '.join(HESSIAN_AD)}, got {hessian_ad!r}")
        self.hessian_ad = hessian_ad
        self.k_max = k = int(k_max)
        c_ref = np.asarray(c_ref, dtype=float)
        forcing = eigenmode_forcing(c_ref[None, :k], c_ref[None, k:], omega)
        params = Params(gamma=gamma, omega=omega)
        self.problem = prob = PeriodicFilamentProblem(forcing, params, n)
        with quiet_c_output():
            self.pc = pc = PeriodicCollocation(prob, Collocation(intervals, degree, scheme))
        Pc, Ps = prob.forcing_basis([Eigenmode(j + 1) for j in range(k)])
        self.M = np.vstack([np.hstack([Pc(t), -Ps(t)]) for t in pc.t_coll])
        self.c_ref = c_ref
        self._nlp_solvers, self._nlp_fns = {}, {}
        self._build_functionals()

    def reset(self, c_ref, gamma=None) -> "OptimalForcingNLP":
        r"""Re-use this NLP (built once) for another reference forcing ``c_ref`` and (unless
        ``None``) another :math:`\gamma`.

        Nothing symbolic depends on ``c_ref`` or :math:`\gamma`: the amplitude, work target,
        objective scale, :math:`\gamma` and the row equilibration of the transcription are NLP
        *parameters*.  This replaces the numeric state a fresh instance would have — the
        problem's forcing and parameters (its linear-theory guess) and the row scaling (set
        again by the next :meth:`newton_orbit` at the same point) — so a solve through a reset
        instance repeats a fresh one's arithmetic.  Every numeric entry point reads
        :math:`\gamma` from ``problem.params`` at the call (:meth:`params_of`,
        :meth:`nlp_parameters`, :meth:`evaluate`).
        """
        k = self.k_max
        c_ref = np.asarray(c_ref, dtype=float)
        om = self.problem.forcing.omega
        params = Params(gamma=self.problem.gamma if gamma is None else float(gamma), omega=om)
        self.pc.set_forcing(eigenmode_forcing(c_ref[None, :k], c_ref[None, k:], om), params)
        self.c_ref = c_ref
        return self

    # -------------------------------------------------------------------------------------
    def params_of(self, c) -> np.ndarray:
        r"""The transcription's parameter vector at ``c``: forcing data :math:`p=Mc` followed by
        the current :math:`(\gamma, h)` (the layout of :meth:`PeriodicCollocation.parameters`)."""
        return np.concatenate([self.M @ np.asarray(c, dtype=float), self.pc.physical_parameters()])

    def nlp_parameters(self, q) -> np.ndarray:
        r"""The parameter vector of the NLP functions (:meth:`nlp_solver`, :meth:`_nlp_functions`):
        ``q`` (:math:`A^2, W^*, f_s`, and for the phase gauge :math:`t`) followed by the current
        :math:`\gamma` and the transcription's row scaling (``RuntimeError`` before it is set:
        :meth:`ensure_scaling`)."""
        self.pc._require_scale()
        return np.concatenate([np.asarray(q, dtype=float), [float(self.problem.gamma)],
                               self.pc.row_scale])

    def _pointwise(self, xs, zs, ps, gamma=None):
        """(Vx, Vy, mean angle, power) at one instant (SX); see :meth:`PeriodicFilamentProblem.centroid_velocity`.
        ``gamma``: a symbol, or ``None`` for the number ``problem.gamma``."""
        prob = self.problem
        sp = prob.space
        m, n1, g = prob.n_kappa, sp.n + 1, (prob.gamma if gamma is None else gamma)
        if not hasattr(self, "_mats"):
            self._mats = tuple(ca.DM(A) for A in (sp.kappa_matrix(0, sp.s), sp.kappa_matrix(1, sp.s),
                               sp.tension_matrix(1, sp.s), sp.integrate_from_zero()))
        K0, K1, T1, Qi = self._mats
        wts = sp.weights
        kbi = xs[:m]
        kb, kbs, tbs = ca.mtimes(K0, kbi), ca.mtimes(K1, kbi), ca.mtimes(T1, zs)
        k0 = ps[:n1]
        kap = kb + k0
        th = xs[m] + ca.mtimes(Qi, kap)
        a = kb * kbs - tbs - k0 * kbs
        b = 2.0 * kb * kap ** 2
        W = ca.DM(wts).T
        Vx = -g * ca.mtimes(W, a * ca.cos(th) - b * ca.sin(th))
        Vy = -g * ca.mtimes(W, a * ca.sin(th) + b * ca.cos(th))
        thm = ca.mtimes(W, th)
        k0t = ps[3 * n1:4 * n1][1:-1]
        power = -ca.mtimes(ca.DM(wts[1:-1]).T, k0t * kbi)
        return Vx, Vy, thm, power

    def _build_functionals(self):
        prob, pc = self.problem, self.pc
        xs, zs, ps = ca.SX.sym("x", prob.nx), ca.SX.sym("z", prob.nz), ca.SX.sym("p", prob.np_)
        gs = ca.SX.sym("gamma")
        f = ca.Function("pointwise_functionals", [xs, zs, ps, gs],
                        [ca.vertcat(*self._pointwise(xs, zs, ps, gs))])
        K, d, nb, nx, nz = pc.K, pc.d, pc.nb, pc.nx, pc.nz
        Fm = f.map(K * d)
        w = ca.MX.sym("w", pc.nw)
        c = ca.MX.sym("c", 2 * self.k_max)
        gam = ca.MX.sym("gamma")
        Wm = ca.reshape(w, nb, K)
        Xs = [Wm[nx + j * (nx + nz):nx + j * (nx + nz) + nx, :] for j in range(d)]
        Zs = [Wm[nx + j * (nx + nz) + nx:nx + (j + 1) * (nx + nz), :] for j in range(d)]
        P = ca.reshape(ca.mtimes(ca.DM(self.M), c), prob.np_, K * d)
        vals = Fm(ca.horzcat(*Xs), ca.horzcat(*Zs), P, gam)
        self.wq = np.repeat(pc.method.b, K) * pc.h
        integ = ca.mtimes(vals, ca.DM(self.wq))            # (Dx, Dy, T thbar, W)
        T = prob.period
        thbar = integ[2] / T
        U = (integ[0] * ca.cos(thbar) + integ[1] * ca.sin(thbar)) / T
        self._w, self._c = w, c
        self._integral = ca.Function("integrals", [w, c, gam], [integ])
        self.functionals = ca.Function("functionals", [w, c, gam],
                                       [U, integ[3], integ[0] / T, integ[1] / T, thbar],
                                       ["w", "c", "gamma"], ["U", "W", "Vx", "Vy", "thbar"])

    def _hessian_blocks(self):
        r"""Mapped SX function of the pointwise Lagrangian Hessian (upper triangle nonzeros).

        At collocation point :math:`(k,j)` the only nonlinear terms of the Lagrangian are
        :math:`\nu^T(f,g)(x,z,p(c))+\mu^T(V_x,V_y,P)(x,z,p(c))` with
        :math:`p=L(\cos\omega t\,a-\sin\omega t\,b,\ \sin\omega t\,a+\cos\omega t\,b)`;
        its Hessian in :math:`(x,z,c)` is a dense block of size :math:`n_x+n_z+2k_{max}`.
        """
        if hasattr(self, "_hblk"):
            return self._hblk
        prob, k = self.problem, self.k_max
        s = prob.space.s
        from .model import Eigenmode as _E
        V = [np.stack([_E(j + 1)(s, dd) for j in range(k)], axis=1) for dd in range(3)]
        om = prob.forcing.omega
        sym = {"mx": ca.MX, "sx": ca.SX}[self.hessian_ad].sym
        xs, zs, cc = sym("x", prob.nx), sym("z", prob.nz), sym("c", 2 * k)
        cs, sn = sym("cs"), sym("sn")
        nu, mu = sym("nu", prob.nx + prob.nz), sym("mu", 3)
        gs = sym("gamma")
        al = cs * cc[:k] - sn * cc[k:]
        be = sn * cc[:k] + cs * cc[k:]
        ps = ca.vertcat(ca.mtimes(ca.DM(V[0]), al), ca.mtimes(ca.DM(V[1]), al),
                        ca.mtimes(ca.DM(V[2]), al), -om * ca.mtimes(ca.DM(V[0]), be))
        ode, alg = (prob.parametric_dae() if self.hessian_ad == "sx"
                    else prob.residual_expressions)(xs, zs, ps, gs)
        Vx, Vy, _, power = self._pointwise(xs, zs, ps, gs)
        phi = ca.dot(nu, ca.vertcat(ode, alg)) + mu[0] * Vx + mu[1] * Vy + mu[2] * power
        v = ca.vertcat(xs, zs, cc)
        H = ca.triu(ca.hessian(phi, v)[0])
        fh = ca.Function("hess_block", [xs, zs, cc, cs, sn, nu, mu, gs], [H])
        sp = H.sparsity()
        self._hblk = (fh.map(self.pc.K * self.pc.d), sp)
        return self._hblk
    def evaluate(self, w, c) -> dict:
        """Speed ``mean_speed`` (:math:`\\bar U`), ``work_per_period``, mean velocity components
        and orientation :math:`\\bar\\theta` of the orbit ``w`` under forcing ``c``."""
        r = self.functionals(w, c, self.problem.gamma)
        U, W, vx, vy, th = (float(v) for v in r)
        return {"mean_speed": U, "work_per_period": W, "mean_velocity": [vx, vy],
                "mean_orientation": th, "speed_magnitude": math.hypot(vx, vy)}

    # -------------------------------------------------------------------------------------
    def ensure_scaling(self, w0, c0):
        """Row equilibration of the transcription at ``(w0, c0)`` (set once)."""
        pc = self.pc
        pc.equilibrate(w0, self.params_of(c0))

    def newton_orbit(self, c, guess=None, tol: float = 1e-10, max_iter: int = 50):
        r"""Periodic orbit at coefficients ``c`` by the transcription's Newton solver.

        ``guess`` defaults to the linear-theory guess of the reference forcing scaled to the
        amplitude of ``c`` relative to ``c_ref`` (exact direction match is not needed).
        Returns ``(w, converged, violation, iterations)``.
        """
        pc = self.pc
        c = np.asarray(c, dtype=float)
        if guess is None:
            scale = float(np.linalg.norm(c) / np.linalg.norm(self.c_ref))
            guess = pc.initial_guess(scale)
        self.ensure_scaling(guess, c)
        S = pc.newton_solver(tol=tol * 0.1, max_iter=max_iter)
        p = self.params_of(c)
        with quiet_c_output():
            w = np.asarray(S(guess, p, pc.row_scale)).ravel()
        raise_if_interrupted()              # CasADi swallows Ctrl-C: stop, not a failure
        st = S.stats()
        r = np.asarray(pc.residual(w, p)).ravel() * pc.row_scale
        viol = float(np.max(np.abs(r))) if np.all(np.isfinite(w)) else math.inf
        ok = bool(st.get("success", False)) and viol <= tol
        return w, ok, viol, int(st.get("iter_count", st.get("n_iter", -1)))

    def scaled_violation(self, w, c) -> float:
        r = np.asarray(self.pc.residual(w, self.params_of(c))).ravel() * self.pc.row_scale
        return float(np.max(np.abs(r))) if np.all(np.isfinite(r)) else math.inf

    def nlp_solver(self, norm_constraint: bool, work_constraint: bool, opts: dict):
        r"""``casadi.nlpsol`` for one constraint set; parameters ``q = (A^2, W^*, f_scale)``.

        Decision vector ``(w, c, d_x, d_y, thbar)``: the orbit, the coefficients and three
        auxiliary scalars :math:`d=\mathbf D/(Tf_s)` and :math:`\bar\theta` (so that the
        objective :math:`d_x\cos\bar\theta+d_y\sin\bar\theta=\bar U/f_s` does not couple all
        collocation points in the Hessian).  Constraints, in order: scaled collocation residual
        (``nw``); :math:`d_x-D_x/(Tf_s)`, :math:`d_y-D_y/(Tf_s)`, :math:`\bar\theta-\Theta/T`;
        :math:`\sum a^2/A^2-1`, :math:`\sum b^2/A^2-1` (norm) or the gauge
        :math:`(\sum a^2-\sum b^2)/W^*` (work only); :math:`W/W^*-1` (work).

        ``opts['hessian']``: ``'exact'`` (default: the Lagrangian Hessian assembled from dense
        pointwise blocks, :meth:`_hessian_blocks`, through a constant gather matrix, as the
        transcription does for the Jacobian) or ``'limited-memory'`` (measured unreliable:
        IPOPT leaves the feasible region at N = K = 16).
        """
        gauge = opts.get("gauge", "norm")
        if gauge not in GAUGES:
            raise InputError(f"gauge must be one of {', '.join(GAUGES)}, got {gauge!r}")
        key = (norm_constraint, work_constraint,
               tuple(sorted((k, str(v)) for k, v in opts.items() if k != "iteration_callback")))
        # a solver with a progress callback is built per call (not kept: the instance may be
        # cached beyond the callback's lifetime); the functions it is built from are cached
        keep = opts.get("iteration_callback") is None
        if keep and key in self._nlp_solvers:
            return self._nlp_solvers[key]

        hessian = opts.get("hessian", "exact")
        nlp, o_jac, hess_lag = self._nlp_functions(norm_constraint, work_constraint, gauge, hessian)
        o = {"ipopt.print_level": 5 if opts.get("verbose") else 0, "print_time": False,
             "ipopt.sb": "yes", "ipopt.nlp_scaling_method": "none",
             "ipopt.tol": float(opts.get("tol", 1e-8)),
             "ipopt.constr_viol_tol": float(opts.get("constraint_tol", 1e-9)),
             "ipopt.acceptable_tol": float(opts.get("acceptable_tol", 1e-5)),
             "ipopt.acceptable_constr_viol_tol": float(opts.get("constraint_tol", 1e-9)),
             "ipopt.acceptable_iter": 3,
             "ipopt.max_iter": int(opts.get("max_iter", 200)),
             "ipopt.mumps_pivot_order": 5,
             "error_on_fail": False}
        if opts.get("mu_init") is not None:
            o["ipopt.mu_init"] = float(opts["mu_init"])
        o["jac_g"] = o_jac
        if hessian == "limited-memory":
            o["ipopt.hessian_approximation"] = "limited-memory"
            o["ipopt.limited_memory_max_history"] = int(opts.get("lbfgs_history", 20))
        else:
            o["hess_lag"] = hess_lag
        if opts.get("polish"):        # from a point next to the optimum, multipliers by least squares
            # acceptable_iter 10 (3 elsewhere): starting next to the optimum, three successive
            # "acceptable" iterates came before the first "optimal" one (N = K = 32,
            # k_max = 12, A = 0.25: "Solved_To_Acceptable_Level" after 3 iterations)
            o.update({"ipopt.mu_init": 1e-6, "ipopt.constr_mult_init_max": 1e20,
                      "ipopt.acceptable_iter": 10})
        if opts.get("warm"):
            o.update({"ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-6,
                      "ipopt.warm_start_bound_push": 1e-9, "ipopt.warm_start_mult_bound_push": 1e-9})
        if "max_wall_time" in opts:
            o["ipopt.max_wall_time"] = float(opts["max_wall_time"])
        if opts.get("iteration_callback") is not None:
            o["iteration_callback"] = opts["iteration_callback"]
        S = ca.nlpsol("optimal_forcing", "ipopt", nlp, o)
        if keep:
            self._nlp_solvers[key] = S
        return S

    def _nlp_functions(self, norm_constraint, work_constraint, gauge, hessian):
        """The symbolic NLP of :meth:`nlp_solver`, its explicit constraint Jacobian and (exact
        ``hessian``) the Lagrangian Hessian, built once per constraint set and gauge."""
        key = (norm_constraint, work_constraint, gauge, hessian)
        if key in self._nlp_fns:
            return self._nlp_fns[key]
        pc, k, prob = self.pc, self.k_max, self.problem
        nw, T = pc.nw, prob.period
        g_scaled = pc.scaled_residual_function()
        w, c = self._w, self._c
        aux = ca.MX.sym("aux", 3)
        q = ca.MX.sym("q", 3 + (2 * k if gauge == "phase" else 0) + 1 + nw)
        A2, Wt, fs, rs = q[0], q[1], q[2], q[q.numel() - nw:]
        gam = q[q.numel() - nw - 1]                      # gamma (nlp_parameters)
        ph = ca.vertcat(ca.mtimes(ca.DM(self.M), c), gam, pc.h)   # the transcription's p
        a, b = c[:k], c[k:]
        integ = self._integral(w, c, gam)
        cons = [g_scaled(w, ph, rs),
                aux[0] - integ[0] / (T * fs), aux[1] - integ[1] / (T * fs), aux[2] - integ[2] / T]
        if gauge == "phase":        # phase condition t.c = 0, t = J'c_0 / |J'c_0|^2 (a parameter)
            if norm_constraint:
                cons += [ca.dot(c, c) / (2 * A2) - 1]
            cons += [ca.dot(q[3:3 + 2 * k], c)]
        elif norm_constraint:
            cons += [ca.dot(a, a) / A2 - 1, ca.dot(b, b) / A2 - 1]
        else:
            cons += [(ca.dot(a, a) - ca.dot(b, b)) / Wt]
        if work_constraint:
            cons += [integ[3] / Wt - 1]
        g = ca.vertcat(*cons)
        x = ca.vertcat(w, c, aux)
        f = aux[0] * ca.cos(aux[2]) + aux[1] * ca.sin(aux[2])
        nlp = {"x": x, "p": q, "f": f, "g": g}
        # explicit constraint Jacobian: CasADi's automatic one colours the dense functional rows
        # in forward mode (one sweep per unknown: 0.5 s per evaluation at N = K = 16).  Here the
        # collocation rows use the transcription's assembled blocks, (dG/dp) M for dG/dc, and
        # each dense row is one reverse sweep (casadi.gradient).
        pw, pp, ps, Jw, Jp = pc.scaled_jacobian_expressions()
        jfun = ca.Function("coll_jac", [pw, pp, ps], [Jw, Jp])
        Jw_, Jp_ = jfun(w, ph, rs)
        Jc = ca.mtimes(Jp_, ca.DM(self.M))
        rows = [ca.horzcat(Jw_, Jc, ca.MX(nw, 3))]
        for r in cons[1:]:
            for i in range(r.numel()):
                rows.append(ca.gradient(r[i], x).T)
        J = ca.vertcat(*rows)
        o_jac = ca.Function("nlp_jac_g", [x, q], [g, J], ["x", "p"], ["g", "jac_g_x"])
        hess = (self._hess_lag_function(norm_constraint, work_constraint, g.numel(), gauge)
                if hessian != "limited-memory" else None)
        self._nlp_fns[key] = (nlp, o_jac, hess)
        return self._nlp_fns[key]

    def reduced_kkt(self, norm_constraint, work_constraint, gauge, q, w, c, lam_e=None,
                    timing=None) -> dict:
        r"""The NLP of :meth:`nlp_solver` reduced to the coefficients, linearised at ``(w, c)``.

        With :math:`x=(y,c)`, :math:`y=(w,d_x,d_y,\bar\theta)`, the collocation and auxiliary
        rows :math:`h(y,c)=0` (square and nonsingular in :math:`y` on a periodic orbit,
        Thm. ``thm:periodic``) define :math:`y(c)`; the problem is :math:`\min_c f(y(c),c)`
        s.t. :math:`e(y(c),c)=0` (the norm, phase or work rows: 2 or 3) in :math:`2k_{max}`
        unknowns.  By the implicit function theorem, with :math:`h_y` factorised once,

        .. math::

            Y=\frac{dy}{dc}=-h_y^{-1}h_c,\qquad
            \lambda_h=-h_y^{-T}(\nabla_yf+e_y^T\lambda_e),\qquad
            \nabla_cL=\nabla_cf+e_c^T\lambda_e+h_c^T\lambda_h,\qquad A=e_c+e_yY.

        ``lam_e=None``: the least-squares multipliers (:math:`\min\|\nabla_cL\|`).
        :math:`h_y=\begin{pmatrix}G_w&0\\B_w&B_a\end{pmatrix}` is block triangular (the
        auxiliary scalars enter only their own rows), so only the collocation block
        :math:`G_w` is factorised (SuperLU, COLAMD; measured 0.06 s at N = K = 32, against
        0.6 s for the bordered matrix with its dense rows).  ``w`` must be an orbit at ``c``
        (:meth:`newton_orbit`); the auxiliary scalars are evaluated there.

        Returns a dict: ``x`` (the full NLP point), ``p``, ``ev`` (:meth:`evaluate`), ``g`` (every
        constraint row), ``Y``, ``A``, ``lam_e``, ``lam_h``, ``grad_L``, ``grad_f``
        (:math:`\nabla_c f(y(c),c)`, the reduced gradient of the objective).
        """
        import scipy.sparse.linalg as spla

        nw, nc = self.pc.nw, 2 * self.k_max
        nlp, o_jac, _ = self._nlp_functions(norm_constraint, work_constraint, gauge, "exact")
        gkey = ("grad_f", gauge)
        if gkey not in self._nlp_fns:
            self._nlp_fns[gkey] = ca.Function("grad_f", [nlp["x"]], [ca.gradient(nlp["f"], nlp["x"])])
        iy, ic, nh = self._reduced_index()
        timing = {} if timing is None else timing
        t0 = time.perf_counter()
        p = self.nlp_parameters(q)
        ev = self.evaluate(w, c)
        x = np.concatenate([w, c, [ev["mean_velocity"][0] / q[2], ev["mean_velocity"][1] / q[2],
                                   ev["mean_orientation"]]])
        gv, J = self._numeric(o_jac)(x, p)
        gv, J = gv.ravel(), J.tocsr()
        t1 = time.perf_counter()
        hc = J[:nh][:, ic].toarray()
        Bw, Ba = J[nw:nh, :nw].toarray(), J[nw:nh][:, nw + nc:].toarray()
        Ey, Ec = J[nh:][:, iy].toarray(), J[nh:][:, ic].toarray()
        lu = spla.splu(J[:nw, :nw].tocsc(), permc_spec="COLAMD")

        def solve_y(r):            # h_y^{-1} r
            xw = lu.solve(r[:nw])
            return np.concatenate([xw, np.linalg.solve(Ba, r[nw:] - Bw @ xw)])

        def solve_yT(r):           # h_y^{-T} r
            ua = np.linalg.solve(Ba.T, r[nw:])
            return np.concatenate([lu.solve(r[:nw] - Bw.T @ ua, trans="T"), ua])

        Y = -solve_y(hc)
        gf = np.asarray(self._nlp_fns[gkey](x)).ravel()
        A = Ec + Ey @ Y
        grad_f = gf[ic] + hc.T @ solve_yT(-gf[iy])
        if lam_e is None:
            lam_e = -np.linalg.lstsq(A.T, grad_f, rcond=None)[0]
        lam_h = solve_yT(-(gf[iy] + Ey.T @ lam_e))
        grad_L = gf[ic] + Ec.T @ lam_e + hc.T @ lam_h
        timing["jacobian"] = timing.get("jacobian", 0.0) + t1 - t0
        timing["reduction"] = timing.get("reduction", 0.0) + time.perf_counter() - t1
        return dict(x=x, p=p, ev=ev, g=gv, Y=Y, A=A, lam_e=lam_e, lam_h=lam_h, grad_L=grad_L,
                    grad_f=grad_f)

    def _numeric(self, f) -> NumericFunction:
        """:class:`~rftbench._util.NumericFunction` of ``f``, made once per function."""
        key = ("numeric", f.name(), id(f))
        if key not in self._nlp_fns:
            self._nlp_fns[key] = NumericFunction(f)
        return self._nlp_fns[key]

    def _reduced_index(self):
        """``(iy, ic, nh)``: indices of :math:`y=(w,\\text{aux})` and :math:`c` in the NLP vector,
        and the number of rows of :math:`h` (collocation + auxiliary)."""
        nw, nc = self.pc.nw, 2 * self.k_max
        return np.r_[np.arange(nw), nw + nc + np.arange(3)], nw + np.arange(nc), nw + 3

    def reduced_hessian(self, norm_constraint, work_constraint, gauge, kkt, timing=None) -> np.ndarray:
        r"""The exact reduced Hessian :math:`H_r=Z^T\nabla^2_{xx}L(x;1,\lambda_h,\lambda_e)Z`,
        :math:`Z=(Y;I)`, at a linearisation ``kkt`` of :meth:`reduced_kkt` (the full Lagrangian
        Hessian of :meth:`_hess_lag_function`, upper triangle, applied to the 2 k_max columns
        of Z)."""
        hess = self._nlp_functions(norm_constraint, work_constraint, gauge, "exact")[2]
        iy, ic, _ = self._reduced_index()
        t0 = time.perf_counter()
        Hu = self._numeric(hess)(kkt["x"], kkt["p"], 1.0, np.concatenate([kkt["lam_h"], kkt["lam_e"]]))[0]
        Z = np.zeros((kkt["x"].size, ic.size))
        Z[iy], Z[ic] = kkt["Y"], np.eye(ic.size)
        HZ = Hu @ Z + Hu.T @ Z - Hu.diagonal()[:, None] * Z       # (triu + triu^T - diag) Z
        Hr = Z.T @ HZ
        if timing is not None:
            timing["hessian"] = timing.get("hessian", 0.0) + time.perf_counter() - t0
        return 0.5 * (Hr + Hr.T)

    def reduced_newton(self, norm_constraint, work_constraint, gauge, q, w, c, tol=1e-9,
                       constraint_tol=1e-9, max_iter=REDUCED_MAX_ITER, progress=None,
                       max_wall_time=None, timing=None, inertia_correction: bool = True) -> dict:
        r"""Newton's method on the KKT conditions of the NLP reduced to the coefficients.

        At each iterate the linearisation of :meth:`reduced_kkt` and the exact reduced Hessian
        :meth:`reduced_hessian` give the dense KKT system

        .. math::  \begin{pmatrix}H_r&A^T\\A&0\end{pmatrix}
                   \begin{pmatrix}\delta c\\\delta\lambda_e\end{pmatrix}
                   =-\begin{pmatrix}\nabla_cL\\e\end{pmatrix},

        and the orbit is re-solved at :math:`c+\delta c` by Newton from :math:`w+Y_w\delta c`
        (at most :data:`ORBIT_MAX_ITER` iterations; the step is halved, up to
        :data:`ORBIT_HALVINGS` times, if that fails).  The initial :math:`\lambda_e` are the
        least-squares multipliers.  Quadratic convergence: from the scaled linear optimum,
        KKT errors 4.4e-2, 1.5e-4, 1.0e-8, 3.8e-13 at N = K = 32, k_max = 12, A = 1.

        Where :math:`H_r` is not positive definite on the null space of :math:`A` (lowest
        eigenvalue :math:`\mu_{min}\le0`) the step uses
        :math:`H_r+(\epsilon\max|\mu|-\mu_{min})I` (``inertia_correction``,
        :data:`INERTIA_SHIFT`), so that it descends.  Measured at N = K = 16, work only,
        W* = 1.6e-3, step A = 1 from the step A = 0.5: without it Newton-KKT ended after 15
        iterations on a KKT point that is not a minimum (lowest eigenvalue -0.34, speed
        -7.8e-4), with it on IPOPT's optimum in 6 (-1.1131e-3, 2e-11 relative apart).

        Converged when :math:`\|\nabla_cL\|_\infty\le` ``tol`` (the objective is scaled by
        ``q[2]``, so this is relative) and every constraint row, collocation included, is
        within ``constraint_tol``; it is then also checked to be a *minimum*: the (unmodified)
        reduced Hessian on the null space of :math:`A` must be positive definite
        (``min_reduced_eigenvalue``), else ``"Newton_KKT_Not_A_Minimum"``.

        Returns a dict: ``w``, ``c``, ``lam_e``, ``return_status`` (``"Newton_KKT_Converged"``,
        ``"Newton_KKT_Max_Iter"``, ``"Newton_KKT_Orbit_Failed"``, ``"Newton_KKT_Singular"``,
        ``"Newton_KKT_Not_A_Minimum"``, ``"Newton_KKT_Max_Wall_Time"``), ``converged``,
        ``iterations``, ``kkt_error``, ``constraint_violation`` (max over all rows),
        ``min_reduced_eigenvalue``, ``inertia_corrections`` (how many steps were corrected),
        ``history`` (per iterate: KKT error, violation, speed).
        """
        cons = (norm_constraint, work_constraint, gauge)
        nw, nc = self.pc.nw, 2 * self.k_max
        nh = self._reduced_index()[2]
        timing = {} if timing is None else timing
        t_begin = time.perf_counter()
        out = {"history": [], "min_reduced_eigenvalue": None, "inertia_corrections": 0}
        L = self.reduced_kkt(*cons, q, w, c, timing=timing)
        status = "Newton_KKT_Max_Iter"
        for it in range(max_iter + 1):
            kkt = float(np.max(np.abs(L["grad_L"])))
            ne = L["g"].size - nh
            viol = float(np.max(np.abs(L["g"]))) if np.all(np.isfinite(L["g"])) else math.inf
            out["history"].append({"kkt_error": kkt, "violation": viol,
                                   "mean_speed": L["ev"]["mean_speed"]})
            if progress is not None:
                progress(f"    Newton-KKT iteration {it}: |grad L| = {kkt:.3e}, violation "
                         f"{viol:.3e}, U = {L['ev']['mean_speed']:.10g}")
            done = kkt <= tol and viol <= constraint_tol
            if it == max_iter and not done:
                break
            Hr = self.reduced_hessian(*cons, L, timing)
            Nul = np.linalg.svd(L["A"])[2][ne:].T          # null space of A
            ev = np.linalg.eigvalsh(Nul.T @ Hr @ Nul)
            if done:           # a minimum: H_r positive definite on the null space of A
                out["min_reduced_eigenvalue"] = float(ev[0])
                status = "Newton_KKT_Converged" if ev[0] > 0 else "Newton_KKT_Not_A_Minimum"
                break
            if inertia_correction and ev[0] <= 0:     # inertia correction: the step must be a descent direction on A's null space
                Hr = Hr + (INERTIA_SHIFT * np.max(np.abs(ev)) - ev[0]) * np.eye(nc)
                out["inertia_corrections"] += 1
            if max_wall_time is not None and time.perf_counter() - t_begin > max_wall_time:
                status = "Newton_KKT_Max_Wall_Time"
                break
            Kkt = np.block([[Hr, L["A"].T], [L["A"], np.zeros((ne, ne))]])
            try:
                step = np.linalg.solve(Kkt, -np.concatenate([L["grad_L"], L["g"][nh:]]))
            except np.linalg.LinAlgError:
                step = np.full(nc + ne, np.nan)
            if not np.all(np.isfinite(step)):
                status = "Newton_KKT_Singular"
                break
            dc, dlam = step[:nc], step[nc:]
            t0 = time.perf_counter()
            for _ in range(ORBIT_HALVINGS + 1):   # orbit at c + dc from the first-order prediction
                w_new, ok, _, _ = self.newton_orbit(c + dc, guess=w + L["Y"][:nw] @ dc,
                                                    max_iter=ORBIT_MAX_ITER)
                if ok:
                    break
                dc, dlam = 0.5 * dc, 0.5 * dlam
            timing["orbit"] = timing.get("orbit", 0.0) + time.perf_counter() - t0
            if not ok:
                status = "Newton_KKT_Orbit_Failed"
                break
            w, c = w_new, c + dc
            L = self.reduced_kkt(*cons, q, w, c, L["lam_e"] + dlam, timing)
        out.update(w=w, c=c, lam_e=L["lam_e"], return_status=status,
                   converged=status == "Newton_KKT_Converged", iterations=it,
                   kkt_error=out["history"][-1]["kkt_error"],
                   constraint_violation=out["history"][-1]["violation"])
        return out

    def _hess_lag_function(self, norm_constraint, work_constraint, ng, gauge="norm"):
        """``Function(x, p, lam_f, lam_g) -> triu(Hessian of the Lagrangian)`` (exact)."""
        import scipy.sparse as sps

        pc, k, prob = self.pc, self.k_max, self.problem
        K, d, nx, nz, nb, nw = pc.K, pc.d, pc.nx, pc.nz, pc.nb, pc.nw
        T = prob.period
        nv = nw + 2 * k + 3
        fhm, spb = self._hessian_blocks()
        rb, cb = (np.asarray(v) for v in spb.get_triplet())
        npt = K * d
        pts = np.arange(npt)
        kk, jj = pts % K, pts // K + 1
        base = kk * nb + nx + (jj - 1) * (nx + nz)
        loc = np.arange(nx + nz + 2 * k)
        G = np.where(loc[None, :] < nx + nz, base[:, None] + loc[None, :],
                     nw + (loc[None, :] - nx - nz))                     # (npt, nloc)
        R = [G[:, rb].ravel()]
        C = [G[:, cb].ravel()]
        # extra entries (in this order): c diagonal (2k), aux (dx,th), (dy,th), (th,th)
        ic = nw + np.arange(2 * k)
        ia = nw + 2 * k
        R += [ic, np.array([ia, ia + 1, ia + 2])]
        C += [ic, np.array([ia + 2, ia + 2, ia + 2])]
        R, C = np.concatenate(R), np.concatenate(C)
        nsrc = len(R)
        pat = sps.csc_matrix((np.ones(nsrc), (R, C)), shape=(nv, nv))
        pat.sum_duplicates()
        pat.sort_indices()
        lookup = sps.csc_matrix((np.arange(1, pat.nnz + 1), pat.indices, pat.indptr), shape=pat.shape)
        pos = np.asarray(lookup[R, C]).ravel() - 1
        Mg = sps.csc_matrix((np.ones(nsrc), (pos, np.arange(nsrc))), shape=(pat.nnz, nsrc))
        Mdm = ca.DM(ca.Sparsity(Mg.shape[0], Mg.shape[1], Mg.indptr.tolist(), Mg.indices.tolist()),
                    Mg.data)
        sph = ca.Sparsity(nv, nv, pat.indptr.tolist(), pat.indices.tolist())

        x = ca.MX.sym("x", nv)
        q = ca.MX.sym("p", 3 + (2 * k if gauge == "phase" else 0) + 1 + nw)
        lf = ca.MX.sym("lam_f")
        lg = ca.MX.sym("lam_g", ng)
        A2, Wt, fs, rs = q[0], q[1], q[2], q[q.numel() - nw:]
        w, c, aux = x[:nw], x[nw:nw + 2 * k], x[nw + 2 * k:]
        Wm = ca.reshape(w, nb, K)
        Xs = ca.horzcat(*[Wm[nx + j * (nx + nz):nx + j * (nx + nz) + nx, :] for j in range(d)])
        Zs = ca.horzcat(*[Wm[nx + j * (nx + nz) + nx:nx + (j + 1) * (nx + nz), :] for j in range(d)])
        # multipliers of the pointwise rows: rows base + loc (equations ordered like variables)
        rows = (base[:, None] + np.arange(nx + nz)[None, :]).T          # (nx+nz, npt)
        # the pointwise rows' multipliers times their row scale (an NLP parameter) and -h
        sc = np.repeat(np.where(np.arange(nx + nz) < nx, -pc.h, 1.0)[:, None], npt, axis=1)
        ri = rows.ravel(order="F").tolist()
        lg_pts = ca.reshape(lg[ri] * rs[ri], nx + nz, npt) * ca.DM(sc)
        i0 = nw                                   # aux constraints
        wq = ca.DM(self.wq).T
        icons = nw + 3
        if gauge == "phase":          # |c|^2 / (2 A^2) - 1 (norm), then the linear phase row
            ca_diag = ca.repmat(lg[icons] / A2 if norm_constraint else ca.MX(0), 2 * k, 1)
            icons += 2 if norm_constraint else 1
        elif norm_constraint:
            ca_diag = ca.vertcat(ca.repmat(2 * lg[icons] / A2, k, 1), ca.repmat(2 * lg[icons + 1] / A2, k, 1))
            icons += 2
        else:
            ca_diag = ca.vertcat(ca.repmat(2 * lg[icons] / Wt, k, 1), ca.repmat(-2 * lg[icons] / Wt, k, 1))
            icons += 1
        lw = lg[icons] / Wt if work_constraint else ca.MX(0)
        mu = ca.vertcat(-lg[i0] / (T * fs) * wq, -lg[i0 + 1] / (T * fs) * wq, lw * wq)
        tt = ca.DM(pc.t_coll).T * prob.forcing.omega
        Hb = fhm(Xs, Zs, ca.repmat(c, 1, npt), ca.cos(tt), ca.sin(tt), lg_pts, mu, q[q.numel() - nw - 1])
        th = aux[2]
        extra = ca.vertcat(ca_diag, -lf * ca.sin(th), lf * ca.cos(th),
                           -lf * (aux[0] * ca.cos(th) + aux[1] * ca.sin(th)))
        vals = ca.vertcat(Hb.nz[:], extra)
        H = ca.MX(sph, ca.mtimes(Mdm, vals))
        return ca.Function("nlp_hess_l", [x, q, lf, lg], [H],
                           ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])


@dataclass
class NonlinearOptimum:
    r"""Result of :func:`solve_nonlinear_optimum`.

    ``status`` — ``"success"``/``"acceptable"`` (an optimum; :class:`rftbench._util.Status`) or ``"failed"`` (numbers kept, not an
    optimum); ``steps`` — one record per continuation amplitude (IPOPT ``return_status``,
    iterations, ``constraint_violation``, speeds, works, coefficient change ...);
    ``a``, ``b``, ``mean_speed``, ``work_per_period`` refer to the last step attempted
    (``details["mean_power"]`` = ``work_per_period`` / T, the quantity ``work_target`` fixes).
    """

    status: str
    return_status: str
    iterations: int
    constraint_violation: float
    mean_speed: float
    work_per_period: float
    a: np.ndarray
    b: np.ndarray
    amplitude: float
    n: int
    intervals: int
    degree: int
    scheme: str
    k_max: int
    norm_constraint: bool
    work_target: float | None
    linear: dict
    steps: list
    wall_time_s: float
    details: dict = field(default_factory=dict)
    w: np.ndarray | None = field(default=None, repr=False)

    @property
    def converged(self) -> bool:
        return self.status in CONVERGED_STATUSES

    def as_dict(self) -> dict:
        d = {"status": self.status, "return_status": self.return_status,
             "iterations": self.iterations, "constraint_violation": self.constraint_violation,
             "mean_speed": self.mean_speed, "work_per_period": self.work_per_period,
             "a": np.asarray(self.a).tolist(), "b": np.asarray(self.b).tolist(),
             "amplitude": self.amplitude, "n": self.n, "intervals": self.intervals,
             "degree": self.degree, "scheme": self.scheme, "k_max": self.k_max,
             "norm_constraint": self.norm_constraint, "work_target": self.work_target,
             "wall_time_s": self.wall_time_s, "steps": self.steps,
             "linear_optimum": {k: (v.tolist() if isinstance(v, np.ndarray) else v)
                                for k, v in self.linear.items() if k not in ("Q", "D")}}
        d.update(self.details)
        return d


def _ipopt_iterations_callback(progress, every=10):
    """A ``casadi.Callback`` reporting IPOPT iterations through ``progress`` (TTY only)."""

    class _CB(ca.Callback):
        def __init__(self, nx, ng):
            ca.Callback.__init__(self)
            self.nx_, self.ng_, self.it = nx, ng, 0
            self.construct("ipopt_progress", {})

        def get_n_in(self):
            return ca.nlpsol_n_out()

        def get_n_out(self):
            return 1

        def get_name_in(self, i):
            return ca.nlpsol_out(i)

        def get_name_out(self, i):
            return "ret"

        def get_sparsity_in(self, i):
            n = ca.nlpsol_out(i)
            if n in ("f",):
                return ca.Sparsity.scalar()
            if n in ("x", "lam_x"):
                return ca.Sparsity.dense(self.nx_)
            if n in ("g", "lam_g"):
                return ca.Sparsity.dense(self.ng_)
            return ca.Sparsity(0, 0)

        def eval(self, arg):
            self.it += 1
            if self.it % every == 0:
                progress(f"    IPOPT iteration {self.it}: f = {float(arg[1]):.8g}")
            return [0]
    return _CB


def _run_ipopt(S, nlp, w0, c0, q, lbx, lam, verbose, timing):
    """One IPOPT solve of ``S`` from the orbit ``w0`` at ``c0`` (auxiliary scalars evaluated
    there), multipliers ``lam = (lam_g, lam_x)`` or ``None``; accumulates ``t_wall_*``, ``t_proc_*``."""
    ev0 = nlp.evaluate(w0, c0)
    aux0 = [ev0["mean_velocity"][0] / q[2], ev0["mean_velocity"][1] / q[2], ev0["mean_orientation"]]
    args = {"x0": np.concatenate([w0, c0, aux0]), "p": nlp.nlp_parameters(q),
            "lbg": 0, "ubg": 0,
            "lbx": lbx, "ubx": -lbx}
    if lam is not None:
        args["lam_g0"], args["lam_x0"] = lam
    with quiet_c_output(not verbose):
        sol = S(**args)
    raise_if_interrupted()              # IPOPT stops on Ctrl-C as a "failure": re-raise
    st = S.stats()
    for tk, tv in st.items():
        if tk.startswith(("t_wall_", "t_proc_")):
            timing[tk] = timing.get(tk, 0.0) + float(tv)
    return sol, st


def gauge_shift(c) -> float:
    r"""The smallest time shift :math:`\phi` with :math:`|a(\phi)|=|b(\phi)|` for
    :math:`J_\phi c` (:func:`time_shift`): the roots of
    :math:`\cos2\phi(|a|^2-|b|^2)-2\sin2\phi\,a\cdot b` are
    :math:`\phi_0+n\pi/2`, :math:`\phi_0=\tfrac12\operatorname{atan2}(|a|^2-|b|^2,2a\cdot b)`."""
    c = np.asarray(c, dtype=float)
    k = c.size // 2
    a, b = c[:k], c[k:]
    phi0 = 0.5 * math.atan2(a @ a - b @ b, 2 * (a @ b))
    return min((phi0 + n * math.pi / 2 for n in range(-2, 3)), key=abs)


def phase_parameters(q, c0) -> list:
    r"""NLP parameters of the phase-gauge stage: ``q`` followed by :math:`t/|t|^2`,
    :math:`t=J'c_0=(-b_0,a_0)` (the phase condition :math:`t\cdot c=0` at the start ``c0``)."""
    c0 = np.asarray(c0, dtype=float)
    k = c0.size // 2
    t = np.concatenate([-c0[k:], c0[:k]])
    return list(q) + list(t / (t @ t))


def _shift_onto_gauge(nlp, w, c, omega):
    r"""``(w_sh, c_sh, phi, ok)``: ``c`` shifted in time onto the stated gauge
    :math:`\sum a^2=\sum b^2` (:func:`gauge_shift`) and its orbit re-solved by Newton from the
    time-shifted ``w`` (:meth:`PeriodicCollocation.time_shifted_guess`)."""
    phi = gauge_shift(c)
    c_sh = time_shift(c, phi)
    g_sh = nlp.pc.time_shifted_guess(w, phi / omega, nlp.params_of(c_sh))
    w_sh, ok, _, _ = nlp.newton_orbit(c_sh, guess=g_sh)
    return w_sh, c_sh, phi, ok


def _reduced_step(nlp, norm_constraint, work_constraint, gauge, q, w0, c0, omega, **kw):
    r"""One continuation step by :meth:`OptimalForcingNLP.reduced_newton`: with
    ``gauge='phase'`` the phase-condition stage, the shift onto the stated gauge and the stated
    problem from there (as for IPOPT, module notes); else the stated problem directly.
    Returns ``(result of the last stage, stage record)``."""
    stage = {}
    if gauge == "phase":
        r1 = nlp.reduced_newton(norm_constraint, work_constraint, "phase",
                                phase_parameters(q, c0), w0, c0, **kw)
        stage = {"phase_gauge_return_status": r1["return_status"],
                 "phase_gauge_iterations": r1["iterations"]}
        if not r1["converged"]:
            return dict(r1, iterations=0), stage
        w0, c0, stage["shift_to_gauge"], ok = _shift_onto_gauge(nlp, r1["w"], r1["c"], omega)
        if not ok:
            return dict(r1, iterations=0, converged=False,
                        return_status="Newton_KKT_Orbit_Failed (after the shift to the gauge)"), stage
    r = nlp.reduced_newton(norm_constraint, work_constraint, "norm", q, w0, c0, **kw)
    if gauge == "phase":        # corrections of both stages
        r["inertia_corrections"] += r1["inertia_corrections"]
    return r, stage


def solve_nonlinear_optimum(n: int = 16, intervals: int = 16, k_max: int = 6,
                            amplitude: float | None = 1.0, work: float | None = None,
                            norm_constraint: bool = True, degree: int = 3, scheme: str = "radau",
                            amplitudes=None, max_iter: int = 300, tol: float = 1e-7,
                            constraint_tol: float = 1e-9, gamma: float = 1.0,
                            omega: float = 2 * math.pi, progress=None, verbose: bool = False,
                            max_wall_time: float | None = None, bound_factor: float | None = None, hessian: str = "exact",
                            lbfgs_history: int = 20, gauge: str = "auto",
                            cache: bool = True, hessian_ad: str = "mx",
                            start_mu: float | None = START_MU_INIT,
                            solver: str = "auto") -> NonlinearOptimum:
    r"""Maximise the leftward nonlinear mean speed (module notes) with continuation, by the
    reduced Newton-KKT solver and/or IPOPT (``solver``).

    Parameters
    ----------
    n, intervals, degree, scheme
        Chebyshev :math:`N\ge8`; collocation :math:`K\ge2`, :math:`d`, scheme.
    k_max : int
        Eigenmodes :math:`\psi_1..\psi_{k_{max}}` (``>= 2`` with the norm constraint).
    amplitude : float or None
        :math:`A` of :math:`\sum a^2=\sum b^2=A^2` (norm constraint on); must be ``None`` without
        the norm constraint (the amplitude is then fixed by ``work``).
    work : float or None
        Work target :math:`W^*`: the mean power, the work per unit time (eq. ``work``), i.e. the
        work per period over :math:`T=2\pi/\omega`; ``None`` = no work constraint.
    norm_constraint : bool
        Impose :math:`\sum a^2=\sum b^2=A^2`.  At least one constraint is required.
    amplitudes : list of float, optional
        Continuation amplitudes :math:`A_j` of the coefficients (default
        :func:`continuation_amplitudes`), absolute: the last is replaced by the target
        amplitude (without the norm constraint, the amplitude of the linear optimum at the work
        target; the work target of step j is scaled by :math:`(A_j/A)^2`).  ``"adaptive"``:
        one step straight to the target from the scaled linear optimum (at most
        ``ADAPTIVE_MAX_ITER`` IPOPT iterations per stage, ``tol * ADAPTIVE_TOL_FACTOR``); only
        if that step is not an optimum, the default sequence from the start at ``tol``
        (``details['adaptive']`` records the direct attempt).  Measured: N = K = 32,
        k_max = 12, A = 1: 13 + 5 iterations (31 s CPU) instead of 46 over [0.25, 0.5, 1]
        (81 s), 1.6e-8 faster (the continuation's point is that far from converged).
    max_iter, tol, constraint_tol
        IPOPT ``max_iter`` (per step), ``tol`` (relative: objective scaled by
        :math:`|U^{lin}_{opt}|`), and the max scaled violation accepted for an optimum.
    progress : callable, optional
        ``progress(str)`` for continuation steps and IPOPT iterations.
    gauge : {'auto', 'phase', 'norm'}
        ``phase``: each step in two stages (phase condition, then shift onto the stated gauge
        and polish on the stated NLP; module notes); ``norm``: the stated NLP directly (the
        former method, kept for comparison); ``auto`` (default): ``phase`` with the norm
        constraint, ``norm`` without.  The step records carry ``phase_gauge_return_status``,
        ``phase_gauge_iterations``, ``polish_iterations`` and ``shift_to_gauge``; a step's
        ``iterations`` counts both stages.
    cache : bool
        Build the NLP through :func:`cached_nlp` (default) or afresh.
    hessian_ad : {'mx', 'sx'}
        AD of the Lagrangian Hessian blocks (:data:`HESSIAN_AD`; ``'sx'`` is the former
        method, kept for comparison).
    start_mu : float or None
        IPOPT ``mu_init`` of the phase-gauge stage of a cold step (:data:`START_MU_INIT`;
        ``None``: IPOPT's default 0.1, the former setting).
    solver : {'auto', 'reduced', 'ipopt'}
        How each step is solved (:data:`SOLVERS`): ``reduced``, Newton on the KKT conditions
        reduced to the coefficients (:meth:`OptimalForcingNLP.reduced_newton`; at most
        :data:`REDUCED_MAX_ITER` iterations per stage); ``ipopt``, the full-space NLP (the
        former method); ``auto`` (default), reduced, and IPOPT for a step where the reduced
        Newton does not converge (the step's ``reduced_attempt`` records why).  Both solve the
        same discrete problem; a step's ``solver`` says which one gave its numbers.
        ``hessian='limited-memory'`` is IPOPT's only.

    Returns
    -------
    NonlinearOptimum
        Bad input raises ``ValueError``; solver failures are a ``status``, never an exception.
    """
    n, intervals, k_max, amplitude, work, degree = _check_inputs(
        n, intervals, k_max, amplitude, work, norm_constraint, degree)
    if gauge == "auto":
        gauge = "phase" if norm_constraint else "norm"
    if gauge not in GAUGES:
        raise InputError(f"gauge must be one of auto, {', '.join(GAUGES)}, got {gauge!r}")
    if solver not in SOLVERS:
        raise InputError(f"solver must be one of {', '.join(SOLVERS)}, got {solver!r}")
    if hessian not in ("exact", "limited-memory"):
        raise InputError(f"hessian must be 'exact' or 'limited-memory', got {hessian!r}")
    if hessian != "exact" and solver == "reduced":
        raise InputError(f"solver 'reduced' needs the exact Hessian, got hessian={hessian!r}")
    if hessian != "exact":
        solver = "ipopt"
    if isinstance(amplitudes, str):
        if amplitudes != "adaptive":
            raise InputError(f"amplitudes must be a list of floats or 'adaptive', got {amplitudes!r}")
        t0 = time.perf_counter()
        kw = dict(n=n, intervals=intervals, k_max=k_max, amplitude=amplitude, work=work,
                  norm_constraint=norm_constraint, degree=degree, scheme=scheme,
                  constraint_tol=constraint_tol, gamma=gamma, omega=omega, progress=progress,
                  verbose=verbose, max_wall_time=max_wall_time, bound_factor=bound_factor,
                  hessian=hessian, lbfgs_history=lbfgs_history, gauge=gauge, cache=cache,
                  hessian_ad=hessian_ad, start_mu=start_mu, solver=solver)
        direct = solve_nonlinear_optimum(amplitudes=[1.0], max_iter=min(max_iter, ADAPTIVE_MAX_ITER),
                                         tol=tol * ADAPTIVE_TOL_FACTOR, **kw)
        attempt = {"amplitudes": [direct.amplitude], "status": str(direct.status),
                   "return_status": direct.return_status, "iterations": direct.iterations,
                   "fallback": not direct.converged}
        res = direct if direct.converged else solve_nonlinear_optimum(max_iter=max_iter, tol=tol, **kw)
        res.details["adaptive"] = attempt
        res.wall_time_s = time.perf_counter() - t0
        return res
    t_start = time.perf_counter()
    lin = linear_start(k_max, amplitude, work, norm_constraint, gamma, omega)
    A_target = lin["amplitude"]
    if amplitudes is None:
        amps = continuation_amplitudes(A_target)
    else:
        amps = [float(x) for x in amplitudes]
        if not amps or any(not (math.isfinite(x) and x > 0) for x in amps):
            raise InputError("continuation amplitudes must be finite and > 0")
        amps[-1] = A_target
    c_lin = np.concatenate([lin["a"], lin["b"]])            # at the target amplitude
    work_constraint = work is not None
    period = 2 * math.pi / omega
    nlp = (cached_nlp if cache else OptimalForcingNLP)(n, intervals, degree, scheme, k_max, c_lin,
                                                       gamma, omega, hessian_ad)
    Q = lin["Q"]
    steps = []
    c_prev = w_prev = lam_g = lam_x = lam_phase = None
    A_prev = None
    final = None
    it_total = 0
    cb = None
    timing, timing_reduced = {}, {}
    for j, Aj in enumerate(amps):
        sigma = Aj / A_target
        c0 = c_lin * sigma if c_prev is None else c_prev * (Aj / A_prev)
        c_lin_j = c_lin * sigma
        t0 = time.perf_counter()
        w0, nok, nviol, nit = nlp.newton_orbit(c0, guess=None if w_prev is None
                                               else w_prev * (Aj / A_prev))
        if not nok:       # Newton from the linear guess instead
            w0b, nokb, nviolb, nitb = nlp.newton_orbit(c0)
            if nokb:
                w0, nok, nviol, nit = w0b, nokb, nviolb, nitb
        start_eval = nlp.evaluate(w0, c0) if nok else None
        # nonlinear speed of the (scaled) linear optimum's coefficients
        if c_prev is None:
            lin_nl = start_eval
        else:
            wl, okl, _, _ = nlp.newton_orbit(c_lin_j)
            lin_nl = nlp.evaluate(wl, c_lin_j) if okl else None
        U_lin_opt = lin["U_unit"] * Aj ** 2
        # the NLP's functional is the work over one period, T W (eq. work: W a period average)
        q = [Aj ** 2, period * ((work * sigma ** 2) if work_constraint else lin["W"] * sigma ** 2),
             abs(U_lin_opt)]
        if progress is not None:
            progress(f"step {j + 1}/{len(amps)}: amplitude {Aj:.4g} (Newton start: "
                     f"{'ok' if nok else 'FAILED'}, {nit} it, violation {nviol:.2e})")
            if cb is None:
                ng = nlp.pc.nw + 3 + 2 + (1 if work_constraint else 0) - (0 if norm_constraint else 1)
                cb = _ipopt_iterations_callback(progress)(nlp.pc.nw + 2 * k_max + 3, ng)
            cb.it = 0
        opts = {"max_iter": max_iter, "tol": tol, "constraint_tol": constraint_tol,
                "verbose": verbose, "warm": lam_g is not None, "iteration_callback": cb,
                "lbfgs_history": lbfgs_history, "hessian": hessian}
        if max_wall_time is not None:
            opts["max_wall_time"] = max_wall_time
        # optional box on the orbit (off by default): |w_i| <= bound_factor max|w0|
        wb = np.inf if bound_factor is None else bound_factor * max(float(np.max(np.abs(w0))), 1e-12)
        # |c_k| <= A is implied by the norm constraint (|c_k| <~ A by the gauge for work only):
        # an inactive box at 1.001 A (1.5 A) that keeps IPOPT's first steps in the region of
        # the orbit (without it the continuation step A = 0.5 diverged at N = K = 16)
        cb_ = (1.001 if norm_constraint else 1.5) * Aj
        lbx = np.concatenate([np.full(nlp.pc.nw, -wb), np.full(2 * k_max, -cb_), np.full(3, -np.inf)])
        red, stage, solver_used = None, {}, "ipopt"
        if solver != "ipopt":
            red, stage = _reduced_step(nlp, norm_constraint, work_constraint, gauge, q, w0, c0,
                                       omega, tol=tol, constraint_tol=constraint_tol,
                                       max_iter=min(max_iter, REDUCED_MAX_ITER),
                                       progress=progress,
                                       max_wall_time=max_wall_time, timing=timing_reduced)
            it_total += red["iterations"] + max(stage.get("phase_gauge_iterations", 0), 0)
        if red is not None and (red["converged"] or solver == "reduced"):
            solver_used = "reduced"
            w, c, ret, its = red["w"], red["c"], red["return_status"], red["iterations"]
            x = np.concatenate([w, c])
            viol = red["constraint_violation"]
            status = Status.SUCCESS if red["converged"] else Status.FAILED   # within constraint_tol
            lam_g = lam_x = lam_phase = None          # an IPOPT step after this one starts cold
        else:
            if red is not None:        # solver 'auto': the reduced Newton failed, IPOPT instead
                stage = {"reduced_attempt": {"return_status": red["return_status"],
                                             "iterations": red["iterations"], **stage}}
            polish = False
            if gauge == "phase":
                # stage 1: the weak gauge replaced by the phase condition t.c = 0 at the start c0
                S1 = nlp.nlp_solver(norm_constraint, work_constraint,
                                    dict(opts, gauge="phase", warm=lam_phase is not None,
                                         mu_init=start_mu if lam_phase is None else None))
                sol1, st1 = _run_ipopt(S1, nlp, w0, c0, phase_parameters(q, c0), lbx, lam_phase,
                                       verbose, timing)
                x1 = np.asarray(sol1["x"]).ravel()
                w1, c1 = x1[:nlp.pc.nw], x1[nlp.pc.nw:nlp.pc.nw + 2 * k_max]
                its1 = int(st1.get("iter_count", -1))
                it_total += max(its1, 0)
                stage.update({"phase_gauge_return_status": str(st1.get("return_status", "")),
                              "phase_gauge_iterations": its1})
                ok1 = stage["phase_gauge_return_status"] == "Solve_Succeeded" and np.all(np.isfinite(x1))
                if ok1:
                    # stage 2: shift c1 onto the stated gauge sum a^2 = sum b^2 (module notes),
                    # re-solve its orbit from the time-shifted one, polish on the stated NLP
                    w_sh, c_sh, stage["shift_to_gauge"], ok_sh = _shift_onto_gauge(nlp, w1, c1, omega)
                    if ok_sh:
                        lam_phase = (np.asarray(sol1["lam_g"]).ravel(), np.asarray(sol1["lam_x"]).ravel())
                        w0, c0, polish = w_sh, c_sh, True
            S = nlp.nlp_solver(norm_constraint, work_constraint,
                               dict(opts, polish=True, warm=False) if polish else opts)
            sol, st = _run_ipopt(S, nlp, w0, c0, q, lbx,
                                 None if (polish or lam_g is None) else (lam_g, lam_x), verbose, timing)
            x = np.asarray(sol["x"]).ravel()
            w, c = x[:nlp.pc.nw], x[nlp.pc.nw:nlp.pc.nw + 2 * k_max]
            ret = str(st.get("return_status", ""))
            its = int(st.get("iter_count", -1))
            it_total += max(its, 0)
            gv = np.asarray(sol["g"]).ravel()
            viol = float(np.max(np.abs(gv))) if np.all(np.isfinite(gv)) else math.inf
            ok_ret = {"Solve_Succeeded": Status.SUCCESS, "Solved_To_Acceptable_Level": Status.ACCEPTABLE}
            status = ok_ret.get(ret, Status.FAILED) if viol <= constraint_tol else Status.FAILED
            lam_g = np.asarray(sol["lam_g"]).ravel()
            lam_x = np.asarray(sol["lam_x"]).ravel()
        ev = nlp.evaluate(w, c) if np.all(np.isfinite(x)) else {"mean_speed": math.nan,
                                                                 "work_per_period": math.nan}
        if solver_used == "ipopt" and status in CONVERGED_STATUSES and np.max(np.abs(c)) >= (1.0 - 1e-6) * cb_:
            # the box is an artificial safeguard: a point on it is not an optimum of the stated
            # problem (seen once: work only, no continuation, "Solve_Succeeded" at 1150x the
            # linear speed with the coefficients on the box)
            status = Status.FAILED
            ret = f"{ret}; rejected: coefficient box |c_k| <= {cb_:.4g} active"
        if status in CONVERGED_STATUSES and not ev["work_per_period"] > 0.0:
            # on a periodic orbit W is the dissipation (eq. work): W <= 0 is not an orbit of
            # the model, whatever IPOPT's status (seen once: "acceptable" at W = -1.05)
            status = Status.FAILED
            ret = f"{ret}; rejected: work per period {ev['work_per_period']:.3g} <= 0"
        a, b = c[:k_max], c[k_max:]
        if "phase_gauge_iterations" in stage:
            stage["polish_iterations"] = its
        rec = {"amplitude": Aj, "status": status, "return_status": ret,
               "iterations": its + max(stage.get("phase_gauge_iterations", 0), 0),
               "constraint_violation": viol,
               "collocation_violation": nlp.scaled_violation(w, c) if np.all(np.isfinite(x)) else math.inf,
               "mean_speed": ev["mean_speed"], "work_per_period": ev["work_per_period"],
               "mean_power": ev["work_per_period"] / period,
               "linear_speed_of_coefficients": float(c @ Q @ c),
               "linear_work_of_coefficients": float(c @ lin["D"] @ c),
               "linear_optimum_speed": U_lin_opt,
               "linear_optimum_work": lin["W"] * sigma ** 2,
               "nonlinear_speed_of_linear_optimum": lin_nl["mean_speed"] if lin_nl else math.nan,
               "nonlinear_work_of_linear_optimum": lin_nl["work_per_period"] if lin_nl else math.nan,
               "delta_coefficients": float(np.linalg.norm(c - c_lin_j)),
               "relative_delta_coefficients": float(np.linalg.norm(c - c_lin_j) / np.linalg.norm(c_lin_j)),
               "delta_modulo_time_shift": delta_modulo_time_shift(c, c_lin_j)[0],
               "phase_shift": delta_modulo_time_shift(c, c_lin_j)[1],
               "norm_a": float(np.linalg.norm(a)), "norm_b": float(np.linalg.norm(b)),
               "newton_start_converged": nok, "a": a.tolist(), "b": b.tolist(), **stage,
               "solver": solver_used, "wall_time_s": time.perf_counter() - t0}
        if solver_used == "reduced":
            rec.update(kkt_error=red["kkt_error"], min_reduced_eigenvalue=red["min_reduced_eigenvalue"],
                       inertia_corrections=red["inertia_corrections"])
        if ev.get("speed_magnitude") is not None:
            rec["speed_magnitude"] = ev["speed_magnitude"]
        steps.append(rec)
        if progress is not None:
            progress(f"  -> {status} ({ret}, {its} it, violation {viol:.2e}): U = "
                     f"{ev['mean_speed']:.8g} (linear optimum {U_lin_opt:.8g})")
        final = (rec, w, c)
        if status not in CONVERGED_STATUSES:
            break
        c_prev, w_prev, A_prev = c, w, Aj
    rec, w, c = final
    complete = rec["status"] in CONVERGED_STATUSES and len(steps) == len(amps)
    status = rec["status"] if complete else Status.FAILED
    details = {"speed_magnitude": rec.get("speed_magnitude"), "mean_power": rec["mean_power"],
               "mean_velocity": nlp.evaluate(w, c)["mean_velocity"] if np.all(np.isfinite(c)) else None,
               "mean_orientation": nlp.evaluate(w, c)["mean_orientation"] if np.all(np.isfinite(c)) else None,
               "linear_speed_of_coefficients": rec["linear_speed_of_coefficients"],
               "linear_optimum_speed": rec["linear_optimum_speed"],
               "nonlinear_speed_of_linear_optimum": rec["nonlinear_speed_of_linear_optimum"],
               "delta_coefficients": rec["delta_coefficients"],
               "delta_modulo_time_shift": rec["delta_modulo_time_shift"],
               "n_unknowns": nlp.pc.nw + 2 * k_max + 3, "ipopt_timing_s": timing,
               "reduced_timing_s": timing_reduced, "solver": solver, "gamma": gamma, "omega": omega,
               "objective": "minimise D.e(thbar)/T (negative = leftward)"}
    return NonlinearOptimum(status, rec["return_status"], it_total, rec["constraint_violation"],
                            rec["mean_speed"], rec["work_per_period"], c[:k_max].copy(),
                            c[k_max:].copy(), rec["amplitude"], n, intervals, degree, scheme,
                            k_max, norm_constraint, work, lin, steps,
                            time.perf_counter() - t_start, details, w)


def verify_by_time_stepping(a, b, n: int = 128, window=(2.0, 4.0), rtol: float = 1e-9,
                            samples_per_period: int = 100, gamma: float = 1.0,
                            omega: float = 2 * math.pi, method: str = "method_a") -> dict:
    r"""Mean speed of the forcing ``(a, b)`` by the time-stepper, from a straight fibre.

    Simulates :math:`[0,T_2]` with ``method`` (default ``method_a``) at ``n`` segments and
    measures, over the window :math:`[T_1,T_2]` (whole periods, after the transient which decays
    like :math:`e^{-\lambda_1t}`), the centroid displacement :math:`\Delta\mathbf c` and the mean
    orientation :math:`\bar\theta` (:func:`rftbench.diagnostics.mean_speed`).  Returns
    ``mean_speed`` :math:`=\Delta\mathbf c\cdot\mathbf e(\bar\theta)/(T_2-T_1)` (the optimiser's
    definition), ``speed_magnitude``, ``status``, ``wall_time_s``.
    """
    from . import diagnostics as dg
    from .formulations import get_formulation
    from .model import straight

    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    forcing = eigenmode_forcing(a[None, :], b[None, :], omega)
    params = Params(gamma=gamma, omega=omega)
    T = params.period
    T1, T2 = float(window[0]), float(window[1])
    nper = (T2 - T1) / T
    if abs(nper - round(nper)) > 1e-9 or round(nper) < 1:
        raise InputError(f"window {window} must span whole periods of T = {T:g}")
    ns = int(round(T2 / T * samples_per_period))
    t_eval = np.linspace(0.0, T2, ns + 1)
    t0 = time.perf_counter()
    F = get_formulation(method)(int(n), params, forcing)
    tr = F.solve(straight(), (0.0, T2), t_eval=t_eval, rtol=rtol)
    out = {"n": int(n), "method": method, "window": [T1, T2], "rtol": rtol,
           "status": Status.SUCCESS if tr.success else Status.FAILED, "wall_time_s": time.perf_counter() - t0}
    if not tr.success:
        out.update({"mean_speed": None, "speed_magnitude": None})
        return out
    ms = dg.mean_speed(tr, (T1, T2))
    out.update({"mean_speed": ms["mean_speed"], "speed_magnitude": ms["speed_magnitude"],
                "mean_orientation": ms["mean_orientation"], "displacement_window": ms["displacement"]})
    return out
