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
  super-diagonals; each Newton iteration is one O(N) LAPACK ``gbsv`` (``solve_banded``).
* Newton stops on the size of the step, :math:`\max|\delta\mathbf X|\le` ``newton_tol`` (in
  units of the filament length) and :math:`\max|\delta\hat\tau|\le\max(` ``newton_tol``
  :math:`,\ \varepsilon_{\rm mach}N^3)\max(1,\max|\hat\tau|)`; never on the raw residual
  (it carries :math:`1/\Delta s^4` factors).  The tension update has a round-off floor that
  grows like :math:`N^3` (measured :math:`\approx 5\cdot10^{-3}\varepsilon_{\rm mach}N^3`
  relative, N = 50..1600), hence the second term; the X update reaches :math:`10^{-16}`.
  Non-finite iterates, an update larger than 10 filament lengths, a step that grows for 4
  consecutive iterations, or ``max_newton`` iterations raise :class:`SolverFailure` (the
  samples reached so far are attached).  The Newton guess is the linear extrapolation of the
  last two steps (it changes the iteration count, not the scheme).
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
* Time grid (:func:`step_grid`): uniform steps ``dt_eff <= dt``, chosen to land on every
  output time when ``t_eval`` is a uniform grid commensurate with the span and no denser than
  ``dt`` (``dt_eff = D/ceil(D/dt)`` for output spacing ``D >= dt``), else
  ``dt_eff = (t_end - t0)/ceil((t_end - t0)/dt)``.  Output times on the grid (to 1e-9 of a
  step) are exact step values; others are linear interpolants (in time) of the two
  neighbouring steps -- an O(dt^2) error, inextensible only to that order.  The number of
  steps taken is ``counters.steps``.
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
from scipy.linalg import solve_banded

from .base import Formulation, RawSolution, SolverFailure, register

__all__ = ["MethodB", "MethodBBDF2", "tension_from_tau_hat", "turning_angle_curvature",
           "step_grid"]


# --------------------------------------------------------------------------------------------
# geometry helpers
# --------------------------------------------------------------------------------------------
def _frame(X: np.ndarray):
    r"""Tangent :math:`\mathbf e_{{\rm t},i}` and normal :math:`\mathcal R_{\pi/2}\mathbf e_{{\rm t},i}`
    at interior nodes i=1..N-1 (second line of eq. ``Qdisc``); rows 0 and N are zero."""
    d = X[2:] - X[:-2]
    et = np.zeros_like(X)
    et[1:-1] = d / np.linalg.norm(d, axis=1)[:, None]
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

    #: BDF order used after the start (1 = backward Euler)
    _bdf = 1

    #: default of ``consistent_start`` (False: the printed scheme starts from the raw data)
    _consistent_default = False

    def __init__(self, n, params=None, forcing=None, *, newton_tol: float = 1e-10,
                 max_newton: int = 25, consistent_start: bool | None = None):
        super().__init__(n, params, forcing)
        self.consistent_start = (self._consistent_default if consistent_start is None
                                 else bool(consistent_start))
        if not (newton_tol > 0 and math.isfinite(newton_tol)):
            raise ValueError(f"newton_tol must be a positive finite number, got {newton_tol!r}")
        if int(max_newton) != max_newton or max_newton < 1:
            raise ValueError(f"max_newton must be an integer >= 1, got {max_newton!r}")
        self.newton_tol = float(newton_tol)
        self.max_newton = int(max_newton)
        N = self.n
        self.h = 1.0 / N
        self.s_nodes = np.linspace(0.0, 1.0, N + 1)
        self.s_mid = (np.arange(N) + 0.5) / N
        self._build_pattern()
        # round-off floor of the relative tension update: measured ~5e-3 eps N^3 (N = 50..1600);
        # eps N^3 leaves a factor ~200 of margin (see the Notes of the module docstring)
        self._tau_floor = float(np.finfo(float).eps) * N ** 3

    # ---------------------------------------------------------------------------- structure
    def _build_pattern(self):
        r"""Static parts of the Jacobian: index arrays of every nonzero and the band widths.

        Row/column layout: node i owns rows/cols ``3i, 3i+1`` (x, y) and, for i < N,
        ``3i+2`` (constraint of segment i / :math:`\hat\tau_{i+1/2}`).
        """
        N = self.n
        h = self.h
        self.size = 3 * N + 2
        j = np.arange(N)
        # dF_j/dX_{j+o} = (a_o(j) + tension part) * I, o = -1, 0, 1, 2 (constant parts here)
        inQ_next = (j <= N - 2).astype(float)   # Q_{j+1} is not the boundary zero
        inQ_this = (j >= 1).astype(float)       # Q_j is not the boundary zero
        h3 = h ** 3
        self._Fcoef_const = {
            -1: -inQ_this / h3,
            0: (inQ_next + 2.0 * inQ_this) / h3,
            1: (-2.0 * inQ_next - inQ_this) / h3,
            2: inQ_next / h3,
        }
        self._Fcoef_tau = {0: 1.0 / h, 1: -1.0 / h}     # times tau_j
        # velocity rows i = 1..N-1 couple to F_{i+1/2} (j = i) and F_{i-1/2} (j = i-1), except
        # the boundary fluxes j = 0, N-1 (replaced by zero, see the module notes)
        i = np.arange(1, N)
        self._i_inner = i
        self._j_all = j
        self._ones_inner = np.ones(N - 1)
        inner = (j >= 1) & (j <= N - 2)
        for attr, jj in (("_vel_plus", i), ("_vel_minus", i - 1)):
            sel = inner[jj]
            ii, jm = i[sel], jj[sel]
            ok = {o: np.flatnonzero((jm + o >= 0) & (jm + o <= N)) for o in (-1, 0, 1, 2)}
            sel = np.flatnonzero(sel)
            kk = {o: (jm + o)[ok[o]] for o in (-1, 0, 1, 2)}
            setattr(self, attr, (ii, jm, sel, kk, ok))
        # static sparsity pattern and band storage index
        z = np.zeros(self.size)
        zz = z[:3 * N].reshape(N, 3)
        zz[:, 0] = self.s_nodes[:N]
        z[3 * N] = 1.0
        ctx = {"c": 1.0, "et": np.zeros((N + 1, 2)), "bend": 1.0}
        _, self._rows, self._cols = self._jacobian_values(z, ctx, index=True)
        off = self._rows - self._cols
        lo, up = int(max(off.max(), 0)), int(max(-off.min(), 0))
        if lo > 7 or up > 7:        # the interleaved layout promises 7 + 7 diagonals
            raise AssertionError(f"Jacobian band ({lo}, {up}) wider than the layout allows")
        self.lu_band = (lo, up)
        self._flat = (up + off) * self.size + self._cols
        self._nflat = (lo + up + 1) * self.size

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

    def _forces(self, X, tau, k0, en):
        r"""Elastic and tension parts of :math:`\mathbf F_{j+1/2}` (eq. ``Qdisc`` and below)."""
        h = self.h
        Q = np.zeros_like(X)
        Q[1:-1] = (X[2:] - 2.0 * X[1:-1] + X[:-2]) / h ** 2 - k0[1:-1, None] * en[1:-1]
        D = X[1:] - X[:-1]
        return (Q[1:] - Q[:-1]) / h, -tau[:, None] * D / h, D

    def _residual(self, z, ctx):
        """Residual of the step equations, in the interleaved row order."""
        self.counters.rhs_evals += 1
        N, h = self.n, self.h
        X, tau = self._unpack(z, N)
        Fe, Ft, D = self._forces(X, tau, ctx["k0"], ctx["en"])
        F = Fe + Ft
        Fz = ctx["bend"] * Fe + Ft          # bend = 0 only in the consistent projection
        Fz[0] = 0.0
        Fz[-1] = 0.0
        G = Fz[1:] - Fz[:-1]                                   # nodes 1..N-1
        et = ctx["et"][1:-1]
        MG = G + self.params.gamma * et * np.sum(et * G, axis=1)[:, None]
        Rv = X[1:-1] - ctx["hist"][1:-1] + ctx["c"] * MG
        C = 0.5 * (np.sum(D * D, axis=1) / h ** 2 - 1.0)
        r = np.empty(self.size)
        rr = r[:3 * N].reshape(N, 3)
        rr[0, :2] = F[0]
        rr[1:, :2] = Rv
        rr[:, 2] = C
        r[3 * N:] = F[-1]
        return r

    # ---------------------------------------------------------------------------- Jacobian
    def _jacobian_values(self, z, ctx, index: bool = False):
        """Analytic Jacobian as COO values (duplicates are summed), in a fixed order.

        With ``index=True`` also return the matching row and column arrays (the sparsity
        pattern is static; :meth:`_build_pattern` caches it once).
        """
        N, h = self.n, self.h
        gam = self.params.gamma
        X, tau = self._unpack(z, N)
        D = X[1:] - X[:-1]
        c = ctx["c"]
        eti = ctx["et"][1:-1]
        # scalar coefficient of I in dF_j/dX_{j+o}, o = -1, 0, 1, 2
        sig = dict(self._Fcoef_const)
        sig[0] = sig[0] + tau * self._Fcoef_tau[0]
        sig[1] = sig[1] + tau * self._Fcoef_tau[1]
        bend = ctx["bend"]
        if bend == 1.0:
            sigv = sig                                     # velocity rows
        else:
            sigv = {o: bend * self._Fcoef_const[o] for o in (-1, 0, 1, 2)}
            sigv[0] = sigv[0] + tau * self._Fcoef_tau[0]
            sigv[1] = sigv[1] + tau * self._Fcoef_tau[1]
        vals, rows, cols = [], [], []

        def add(v, r=None, cc=None):
            vals.append(v)
            if index:
                rows.append(np.broadcast_to(r, np.shape(v)).ravel())
                cols.append(np.broadcast_to(cc, np.shape(v)).ravel())

        # boundary rows F_{1/2} (rows 0,1; j = 0) and F_{N-1/2} (rows 3N, 3N+1; j = N-1)
        for jb, r0 in ((0, 0), (N - 1, 3 * N)):
            ks = [(o, jb + o) for o in (-1, 0, 1, 2) if 0 <= jb + o <= N]
            v = np.array([sig[o][jb] for o, _ in ks])
            for d in (0, 1):
                add(v, r0 + d, np.array([3 * k + d for _, k in ks]))
                add(-D[jb, d:d + 1] / h, r0 + d, np.array([3 * jb + 2]))
        # velocity rows, nodes i = 1..N-1:  I + c M_i (dFz_{i+1/2} - dFz_{i-1/2})
        i = self._i_inner
        for d in (0, 1):
            add(self._ones_inner, 3 * i + d, 3 * i + d)
        M = (np.eye(2)[None] + gam * eti[:, :, None] * eti[:, None, :])
        for sign, (ii, jm, sel, kk, ok) in ((1.0, self._vel_plus), (-1.0, self._vel_minus)):
            Mm = M[sel]
            for o in (-1, 0, 1, 2):
                io = ok[o]
                blk = (sign * c) * sigv[o][jm[io]][:, None, None] * Mm[io]    # (n, 2, 2)
                add(blk, (3 * ii[io])[:, None, None] + _A, (3 * kk[o])[:, None, None] + _B)
            # tension column: dF_j/dtau_j = -D_j / h
            MD = np.einsum("kab,kb->ka", Mm, D[jm])
            for a in (0, 1):
                add(-sign * c / h * MD[:, a], 3 * ii + a, 3 * jm + 2)
        # constraint rows 3j+2: (|D_j|^2/h^2 - 1)/2
        j = self._j_all
        for d in (0, 1):
            add(D[:, d] / h ** 2, 3 * j + 2, 3 * (j + 1) + d)
            add(-D[:, d] / h ** 2, 3 * j + 2, 3 * j + d)
        v = np.concatenate([np.ravel(x) for x in vals])
        if index:
            return v, np.concatenate(rows), np.concatenate(cols)
        return v

    def jacobian_sparse(self, z, ctx):
        """The analytic Jacobian as a ``scipy.sparse.csr_matrix`` (tests, inspection)."""
        from scipy.sparse import coo_matrix

        v = self._jacobian_values(z, ctx)
        return coo_matrix((v, (self._rows, self._cols)), shape=(self.size, self.size)).tocsr()

    def _banded(self, z, ctx):
        """The Jacobian in LAPACK band storage ``ab[u + i - j, j] = J[i, j]``."""
        self.counters.jac_evals += 1
        v = self._jacobian_values(z, ctx)
        return np.bincount(self._flat, weights=v, minlength=self._nflat).reshape(
            sum(self.lu_band) + 1, self.size)

    # ---------------------------------------------------------------------------- one step
    def _context(self, t_new, Xstar, hist, c, bend=1.0):
        et, en = _frame(Xstar)
        return {"k0": self.forcing.kappa0(self.s_nodes, t_new), "et": et, "en": en,
                "hist": hist, "c": c, "bend": bend}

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

    def _newton(self, z0, ctx, t_new):
        z = z0.copy()
        N = self.n
        prev = math.inf
        growth = 0
        for it in range(1, self.max_newton + 1):
            r = self._residual(z, ctx)
            if not np.all(np.isfinite(r)):
                raise SolverFailure(f"{self.name}: non-finite residual in Newton at t={t_new:.6g}")
            ab = self._banded(z, ctx)
            self.counters.newton_iterations += 1
            self.counters.lu_factorizations += 1
            try:
                dz = solve_banded(self.lu_band, ab, -r, overwrite_ab=True, overwrite_b=True,
                                  check_finite=False)
            except (np.linalg.LinAlgError, ValueError) as exc:
                raise SolverFailure(f"{self.name}: singular Newton matrix at t={t_new:.6g} "
                                    f"({exc})") from None
            if not np.all(np.isfinite(dz)):
                raise SolverFailure(f"{self.name}: non-finite Newton step at t={t_new:.6g}")
            z += dz
            dX, dtau = self._unpack(dz, N)
            _, tau = self._unpack(z, N)
            ex = np.max(np.abs(dX))
            et_ = np.max(np.abs(dtau)) / max(1.0, np.max(np.abs(tau)))
            size = max(ex, et_)
            if ex > 10.0:       # a Newton update moving nodes by ten filament lengths
                raise SolverFailure(f"{self.name}: Newton diverged at t={t_new:.6g} "
                                    f"(|dX|={ex:.3g} at iteration {it})")
            if ex <= self.newton_tol and et_ <= max(self.newton_tol, self._tau_floor):
                return z
            growth = growth + 1 if size > prev else 0
            if growth >= 4:
                raise SolverFailure(f"{self.name}: Newton diverged at t={t_new:.6g} "
                                    f"(step grew for 4 iterations, |step|={size:.3g})")
            prev = size
        raise SolverFailure(f"{self.name}: Newton did not converge in {self.max_newton} "
                            f"iterations at t={t_new:.6g} (last scaled step {size:.3g}, "
                            f"tol {self.newton_tol:g})")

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
        N, h = self.n, self.h
        nsteps, dte = step_grid(t0, t_end, t_eval, dt)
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

        prev_state, prev_rec = [X, None, t0, theta0], None
        Xm1, taum1 = None, None                      # X^{n-2} (BDF2 history)
        bar = None
        if progress:
            import sys

            if sys.stderr.isatty():
                from tqdm import tqdm

                bar = tqdm(total=nsteps, desc=self.name, leave=False)
        try:
            for n in range(1, nsteps + 1):
                t_new = t0 + n * dte
                if self._bdf == 2 and Xm1 is not None:
                    Xstar = 2.0 * X - Xm1                # second-order extrapolated frame
                    hist = (4.0 * X - Xm1) / 3.0
                    c = 2.0 * dte / (3.0 * h)
                else:                                     # backward Euler (and BDF2 start)
                    Xstar, hist, c = X, X, dte / h
                ctx = self._context(t_new, Xstar, hist, c)
                # Newton guess: linear extrapolation of the last two steps (does not change
                # the scheme, only the starting point of the iteration)
                if Xm1 is not None:
                    guess = self._pack(2.0 * X - Xm1, 2.0 * tau - taum1)
                else:
                    guess = self._pack(X, tau)
                z = self._newton(guess, ctx, t_new)
                Xn, taun = self._unpack(z, N)
                self.counters.steps += 1
                theta0 = _unwrap_to(_seg_angle(Xn), theta0)
                if prev_state[1] is None:                # tension at t0: first step's (notes)
                    prev_state[1] = taun
                cur_state, cur_rec = (Xn, taun, t_new, theta0), None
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
                Xm1, X, taum1, tau = X, Xn, tau, taun
                prev_state, prev_rec = list(cur_state), cur_rec
                if bar is not None:
                    bar.update(1)
        except SolverFailure as exc:
            if k_eval == 0 and pos[0] <= 1e-9:
                # failed in the first step: keep the initial sample (no tension is known yet)
                emit(float(t_eval[0]), self._record(prev_state[0], np.full(N, np.nan), t0,
                                                    prev_state[3]))
            exc.partial = self._raw(out) if out["t"] else None
            raise
        finally:
            if bar is not None:
                bar.close()
        return self._raw(out)

    def _raw(self, out):
        return RawSolution(
            t=np.asarray(out["t"]), X=np.asarray(out["X"]), kappa=np.asarray(out["kappa"]),
            s_kappa=self.s_nodes[1:-1].copy(), theta=np.asarray(out["theta"]),
            tension=np.asarray(out["tension"]), s_tension=self.s_mid.copy())


_A = np.array([0, 1])[None, :, None]     # row offset a of a 2x2 block entry (a, b)
_B = np.array([0, 1])[None, None, :]     # column offset b


def step_grid(t0: float, t_end: float, t_eval: np.ndarray, dt: float) -> tuple[int, float]:
    """Uniform step ``(n_steps, dt_eff)`` with ``dt_eff <= dt``, landing on ``t_eval`` if it can.

    If ``t_eval`` is a uniform grid of spacing ``D >= dt`` commensurate with the span
    (``(t_eval[0] - t0)/D`` and ``(t_end - t0)/D`` integers to 1e-9),
    ``dt_eff = D / ceil(D/dt)``, in ``(dt/2, dt]``: every output time is a step.  Otherwise
    (including outputs denser than ``dt``, which would otherwise force a smaller step)
    ``dt_eff = (t_end - t0) / ceil((t_end - t0)/dt)`` and off-grid outputs are interpolated
    linearly (module notes).  Order fits should use the effective step
    ``(t_end - t0) / counters.steps``.
    """
    span = t_end - t0
    if t_eval.size >= 2:
        d = np.diff(t_eval)
        D = float(np.mean(d))
        if D >= dt * (1.0 - 1e-9) and np.all(np.abs(d - D) <= 1e-9 * D):
            k0, kt = (t_eval[0] - t0) / D, span / D
            if abs(k0 - round(k0)) <= 1e-9 * max(1.0, k0) and \
                    abs(kt - round(kt)) <= 1e-9 * max(1.0, kt) and round(kt) >= 1:
                per = max(1, int(math.ceil(D / dt - 1e-9)))
                n = int(round(kt)) * per
                return n, span / n
    n = max(1, int(math.ceil(span / dt - 1e-9)))
    return n, span / n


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
    _bdf = 2
    _consistent_default = True
