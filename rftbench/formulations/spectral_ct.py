r"""Spectral curvature–tension time-stepper: eqs. ``theta_eqn``, ``T_eqn``, ``BCs`` by Chebyshev
collocation in arclength and variable-order BDF (SUNDIALS IDAS) in time.

Unknowns (as in Theorem ``thm:periodic``): the curvature lag :math:`\bar\kappa=\kappa-\kappa_0`
(differential) and the shifted tension :math:`\bar\tau=\tau+\kappa_0^2` (algebraic) on the
:math:`N-1` interior Chebyshev–Gauss–Lobatto nodes :math:`s_j=(1-\cos(j\pi/N))/2`, plus the rigid
motion :math:`\theta_0(t)=\theta(0,t)`, :math:`\mathbf X_0(t)=\mathbf X(0,t)`.  The spatial basis is
:class:`rftbench.chebyshev.ChebyshevSpace` (weighted interpolants that satisfy the free-end
conditions of eq. ``BCs``, :math:`\bar\kappa=\bar\kappa_s=0`, :math:`\bar\tau=0` at
:math:`s=0,1`, identically) -- the only thing shared with the periodic-orbit collocation.

Discretisation (velocity form of eq. ``fiber_move``, not the product-rule expansion of
:mod:`rftbench.collocation.problem`).  With :math:`\kappa=\bar\kappa+\kappa_0`,
:math:`\tau=\bar\tau-\kappa_0^2`, the normal and tangential velocities

.. math::

    u_n = -\bar\kappa_{ss}+\kappa^3+\tau\kappa,\qquad
    u_t = (1+\gamma)\,(\tau_s+2\kappa\kappa_s+\kappa\bar\kappa_s)

are *sampled* on all :math:`N+1` Lobatto nodes (the derivatives of :math:`\bar\kappa,\bar\tau`
exact from the basis, those of :math:`\kappa_0` exact from the forcing), and further
derivatives are taken pseudo-spectrally with the Lobatto differentiation matrix :math:`D`
(degree-:math:`N` interpolation of the sampled field, differentiated exactly):

.. math::

    0 &= (D u_t)_j-\kappa_j u_{n,j} \quad (j=1..N-1)
        &&\text{inextensibility } (u_t)_s=\kappa u_n \text{ (eq. ``T_eqn``)},\\
    \dot\theta &= D u_n+\kappa u_t \ \text{(all nodes)},\qquad
    \dot{\bar\kappa}_j=(D\dot\theta)_j-(\dot\kappa_0)_j
        &&\text{(eq. ``theta_eqn``: } \dot\kappa=(\dot\theta)_s),\\
    \dot\theta_0 &= \dot\theta|_{s=0},\qquad
    \dot{\mathbf X}_0=u_n\mathbf e_n+u_t\mathbf e_t|_{s=0}
        &&\text{(eqs. ``thetadot``, ``fiber_move``)}.

The leading linear parts are exact polynomial derivatives (:math:`-\bar\kappa_{ss}` has degree
:math:`N`, so :math:`D^2` of it is :math:`-\bar\kappa_{ssss}`; likewise
:math:`D(\bar\tau_s)=\bar\tau_{ss}`); only the nonlinear products are aliased, which costs
nothing in the spectral rate.  Only :math:`\kappa_0,(\kappa_0)_s,\dot\kappa_0` enter.  The angle
equation is the consistent one, :math:`(2+\gamma)(\kappa^3)_s` (deviation on eq. ``thetadot``
documented in :mod:`rftbench.collocation.problem`): it is what :math:`\dot\theta=(u_n)_s+\kappa
u_t` expands to.  The system is a semi-explicit index-1 DAE (the tension equation is the
differentiated constraint), affine in :math:`\bar\tau`: the consistent :math:`\bar\tau(t_0)`
and :math:`\dot x(t_0)` come from one dense linear solve, so IDAS' ``calc_ic`` is off
(GUIDE Sec. 6).

Time integration: IDAS (variable-order BDF 1-5, variable step) through ``casadi.integrator``
with a CasADi-exact Jacobian; the error test is on :math:`(\bar\kappa,\theta_0,\mathbf X_0)`
(the algebraic :math:`\bar\tau` is excluded, ``suppress_algebraic``).  Two settings, measured
on case 6 (10 periods from straight, :math:`D=x_0(10)-x_0(5)` against the collocated
-0.0845579166; N = 18, whose space error alone is 2.0e-7; each over rtol = 3e-9 x 1, 1.07,
1.15, 1.23, 1.32, which samples the path dependence of the global error):

* :math:`\theta_0` has the absolute tolerance ``theta0_atol_factor`` x atol (0.1).  The end
  :math:`s=0` oscillates with an :math:`O(1)` velocity much larger than the mean speed, and
  :math:`\dot{\mathbf X}_0` is that velocity rotated by :math:`\theta_0`: an error
  :math:`\delta\theta_0` moves :math:`\mathbf X_0` by :math:`\int\delta\theta_0\,
  \mathbf e_z\times\dot{\mathbf X}_0\,dt`, which accumulates.
* Optional: Newton's convergence coefficient ``nonlin_conv_coeff`` (default None: the IDAS
  0.33).  The Newton corrections of a system whose fourth-derivative block has norm
  :math:`O(N^8)` are noisy at 0.33, which shows as error-test failures; 0.01 takes ~30 % fewer
  steps and Jacobians.  Not the default: on the wave test (N = 32, error of X(T) against
  rtol 1e-12) it leaves an error floor ~3e-8 at rtol 1e-7 and 1e-8 (2.3e-8, 2.7e-8 at 0.01;
  2.9e-8, 3.1e-8 at 0.1; without it 2.1e-8, 3.2e-9), so the error no longer falls with the
  tolerance there (cause not found; the rtol 1e-12 references agree to 1e-11).

Largest error of D over the five rtols (mean steps, residual evaluations, Jacobians): IDAS
defaults 7.8e-7 (3960, 5845, 181); theta_0 at atol/10 (the default here) 4.6e-7 (4401, 6431,
211); coefficient 0.01 only 7.5e-7 (2618, 5419, 147); both 1.8e-7 (3034, 6346, 149).

The matrices are dense (a global basis): the per-step cost is that of a dense :math:`2N`
system, which is the price of spectral accuracy and small at the useful :math:`N\le 48`.

Where the time goes (case 6, 10 periods, N = 18, rtol 1e-8: 3609 steps, 5411 residual
evaluations, 189 Jacobians, ~0.09-0.11 s CPU warm, load 4-7): CasADi's own timers give
0.054 s in the residual (10 us per call; 7.8-13 us measured alone through ``map``) and
0.035 s in the Jacobian (134-183 us per call), the rest in IDAS and the sparse QR.  The
symbolic build (~0.06 s) is cached per (N, gamma, forcing) and the integrator per grid and
tolerances (:data:`_BUILD_CACHE`), so only a first call pays it.  Tried and not adopted:
the DAE expanded to SX (2.6x slower per residual: 6225 scalar instructions), one fused
matrix product per stage (81 instead of 108 MX instructions: no change), ``lapacklu``/
``lapackqr``/``csparse`` instead of ``qr`` (within the noise or slower), and CasADi's JIT
of the MX residual and Jacobian through gcc (5.8 us and 41 us per call, but 0.5 s + 6.7 s of
compilation per (N, forcing)).  At the full report's swimmer run (case 6, 50 time units,
N = 64, rtol 1e-9: 19917 steps, 29158 residuals, 957 Jacobians, 4.2-4.6 s CPU; ``perf``: 25 %
CasADi's dense ``mtimes``, mostly in the Jacobian, 1.6 ms per call, 21 % the QR
factorisations, 11 % the QR solves) also tried (issue 14 Sec. 3): ``lapackqr`` (6.3 s) and
``lapacklu`` (6.2 s); a chain-rule Jacobian (row/column scalings and two dense products,
1.07 ms per call alone) handed to IDAS through ``custom_jacobian`` of an inner residual
called by the DAE: CasADi 3.8 differentiates the call node by forward sweeps of 64
directions, each evaluating it, so IDAS' Jacobian took 2.1 ms per call (5.0 s in all) and the
adaptive path changed at the 1e-7 level; 4, 20 or 100 output samples per period: the same
steps and bitwise the same D (IDAS interpolates; no stop at output times).
``tests/benchmarks/test_bench_spectral_ct.py`` records the
in-run ratio to ``method_a`` at equal accuracy (1e-6 on D): measured 0.097 s CPU (0.19 s
wall, load 6.6) against 0.52 s CPU (1.07 s wall) for ``method_a``'s cheapest (Richardson of
N = 50, 100 at rtol 1e-9), ratio 5.4.
Stiffness: the fourth-derivative collocation matrix has norm :math:`O(N^8)`, so :math:`N` is
limited (``max_n``) by the conditioning of the Newton matrices, not by cost.

Initial data: :math:`\bar\kappa_j=\theta_s^{in}(s_j)-\kappa_0(s_j,t_0)` at the interior nodes.
The end values of the basis are zero, so data incompatible with eq. ``BCs`` (the semicircle,
the wave test) are replaced by their interpolant in the constrained space: the initial layer of
the true solution (width :math:`\sim t^{1/4}`) is started from an :math:`O(1)` perturbation
confined to the last node intervals, which the dissipation removes at the rate of the stiffest
modes.

Output (:class:`~rftbench.formulations.base.RawSolution`): ``X`` on the uniform nodes
:math:`s_i=i/N`: :math:`\theta=\theta_0+\int_0^s\kappa` on the Lobatto nodes (spectral
integration), the tangent :math:`(\cos\theta,\sin\theta)` interpolated by its Chebyshev
interpolant, integrated exactly and evaluated at :math:`s_i`; ``kappa`` exact from the basis
at ``s_kappa`` = the uniform nodes (ends included: there :math:`\kappa=\kappa_0`); ``tension``
:math:`\tau` on the Lobatto nodes (``s_tension``).
"""
from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.polynomial import chebyshev as C

from .._util import InputError
from ..chebyshev import ChebyshevSpace
from .base import (Formulation, RawSolution, SolverFailure, Tuning, forcing_sx, lru_get,
                   register, run_idas)

__all__ = ["SpectralCT", "lobatto_differentiation", "uniform_integration"]


def _x(s):
    """Chebyshev variable of the basis, :math:`x=1-2s`."""
    return 1.0 - 2.0 * np.asarray(s, dtype=float)


def _interpolation_coefficients(space: ChebyshevSpace) -> np.ndarray:
    """Chebyshev coefficients (in :math:`x=1-2s`) of the degree-N interpolant, per nodal value."""
    return np.linalg.solve(C.chebvander(_x(space.s), space.n), np.eye(space.n + 1))


def lobatto_differentiation(space: ChebyshevSpace) -> np.ndarray:
    r"""Lobatto differentiation matrix :math:`D` in :math:`s`: :math:`(Df)_i=p'(s_i)`, :math:`p`
    the degree-:math:`N` interpolant of the nodal values (exact for polynomials of degree
    :math:`\le N`)."""
    coef = C.chebder(_interpolation_coefficients(space), 1, scl=-2.0, axis=0)
    return np.asarray(C.chebval(_x(space.s), coef)).T


def uniform_integration(space: ChebyshevSpace, targets) -> np.ndarray:
    r"""Matrix :math:`Q_u` with :math:`(Q_uf)_i=\int_0^{t_i}p\,ds`, :math:`p` the degree-:math:`N`
    Chebyshev interpolant of the values :math:`f` on the Lobatto nodes (Clenshaw–Curtis-type
    spectral integration, evaluated at arbitrary ``targets``)."""
    coef = C.chebint(_interpolation_coefficients(space), 1, lbnd=1.0, scl=-0.5, axis=0)
    return np.asarray(C.chebval(_x(targets), coef)).T


_BUILD_CACHE: dict = {}


@register
class SpectralCT(Formulation):
    r"""Curvature–tension DAE (eqs. ``theta_eqn``/``T_eqn``/``BCs``), Chebyshev in s, IDAS in t.

    ``n`` is the number of Chebyshev intervals :math:`N` (unknowns on the :math:`N-1` interior
    Lobatto nodes; output on the :math:`N+1` uniform nodes).  Tolerance-driven only
    (``rtol``; ``dt`` is at most an initial step hint given together with ``rtol``).

    Declared orders: ``space_order = inf`` -- the error decays geometrically in :math:`N`
    for analytic data (no algebraic order; the verification tests fit
    :math:`\log e = a - bN` instead); ``time_order = None`` (adaptive, variable order 1-5).
    """

    name = "spectral_ct"
    description = ("curvature-tension DAE (eqs. theta_eqn, T_eqn, BCs), Chebyshev collocation "
                   "in s, IDAS variable-order BDF in t")
    paper_ref = "theta_eqn, T_eqn, BCs, fiber_move, thetadot"
    space_order = float("inf")
    time_order = None
    step_modes = frozenset({"rtol"})
    default_mode = "rtol"
    min_n = 8
    #: above this, the O(N^8) fourth-derivative matrix makes the Newton matrices singular to
    #: working precision (see the module notes)
    max_n = 64
    has_tension = True
    #: the battery's resolutions (``Tuning``): arithmetic ladders (geometric convergence is a
    #: line in (N, log e)); wave-test errors against N = 24 at rtol 1e-11 measured 1.4e-3,
    #: 2.4e-5, 4.4e-7, 4.5e-9 at N = 8, 12, 16, 20 (rate 1.05), above the 50 rtol floor;
    #: rtol 1e-11 because at 1e-9 the N = 24 error is already at the 2e-8 tolerance floor.
    #: Case 6 mean speed (rtol 1e-11): N = 8, 12, 16, 24, 32 give -0.0131299, -0.01691049,
    #: -0.016911568, -0.0169115836, -0.0169115834, so the swimming pairs are (12, 24) and
    #: (16, 32), not N = 8
    tuning = Tuning(ns=(8, 12, 16, 20, 24, 28), ns_quick=(8, 12, 16, 20, 24),
                    rtols=(1e-5, 1e-6, 1e-7, 1e-8, 1e-9), rtol_fine=1e-11,
                    ns_decay=(8, 16, 24, 32), ns_energy=(8, 16, 32, 64), n_swim=32,
                    n_swim_quick=24, ladder="arithmetic")
    linear_solver = "qr"
    #: CasADi symbol type of the DAE: MX (dense matrix-vector products as single nodes)
    #: measured 2x faster per IDAS step than expanded SX at N = 16 (25 us of SX
    #: instructions per residual) and ~3x cheaper to build
    symbolic = ca.MX
    #: IDAS step budget per solve (``max_num_steps``)
    max_steps = 200000
    #: absolute tolerance of theta_0 relative to atol (module notes: its error rotates the
    #: large oscillatory end velocity into the displacement)
    theta0_atol_factor = 0.1
    #: IDAS ``nonlin_conv_coeff`` (module notes; None: the IDAS default 0.33; 0.01 is ~30 %
    #: cheaper on case 6 but leaves an error floor at rtol <= 1e-7 on the wave test)
    nonlin_conv_coeff = None

    def __init__(self, n, params=None, forcing=None):
        super().__init__(n, params, forcing)
        self.space = ChebyshevSpace(self.n)
        self._built = None

    # ---- construction -----------------------------------------------------------------------
    def _build(self) -> dict:
        """Symbolic DAE and its functions, cached per (N, gamma, forcing)."""
        if self._built is None:
            key = (self.n, self.params.gamma, self.forcing, self.symbolic.__name__)
            self._built = lru_get(_BUILD_CACHE, key, self._new_build, 16)
        return self._built

    def _new_build(self) -> dict:
        sp, n, g = self.space, self.n, self.params.gamma
        m = n - 1
        s = sp.s
        K1, K2 = (ca.DM(sp.kappa_matrix(d, s)) for d in (1, 2))    # (N+1) x (N-1)
        T1 = ca.DM(sp.tension_matrix(1, s))
        D = ca.DM(lobatto_differentiation(sp))
        sym = self.symbolic
        x = sym.sym("x", m + 3)
        z = sym.sym("z", m)
        t = sym.sym("t")
        kb, th0 = x[:m], x[m]
        k0 = forcing_sx(self.forcing, s, t)
        k0s = forcing_sx(self.forcing, s, t, deriv=1)
        k0t = forcing_sx(self.forcing, s, t, t_deriv=1)
        zero = ca.DM.zeros(1)
        kb_s = ca.mtimes(K1, kb)
        kap = ca.vertcat(zero, kb, zero) + k0            # the basis interpolates the nodal values
        kap_s = kb_s + k0s
        tau = ca.vertcat(zero, z, zero) - k0 ** 2
        tau_s = ca.mtimes(T1, z) - 2 * k0 * k0s
        u_n = -ca.mtimes(K2, kb) + kap ** 3 + tau * kap
        u_t = (1 + g) * (tau_s + 2 * kap * kap_s + kap * kb_s)
        Di = D[1:n, :]                                  # interior rows
        alg = ca.mtimes(Di, u_t) - (kap * u_n)[1:n]
        th_dot = ca.mtimes(D, u_n) + kap * u_t
        kb_dot = ca.mtimes(Di, th_dot) - k0t[1:n]
        c, sn = ca.cos(th0), ca.sin(th0)
        X_dot = ca.vertcat(-u_n[0] * sn + u_t[0] * c, u_n[0] * c + u_t[0] * sn)
        ode = ca.vertcat(kb_dot, th_dot[0], X_dot)
        ins = {"t": t, "x": x, "z": z, "p": sym.sym("p", 0), "u": sym.sym("u", 0)}
        outs = {"ode": ode, "alg": alg, "quad": sym(0, 1), "zero": sym(0, 1)}
        dae = ca.Function("spectral_ct_dae", [ins[k] for k in ca.dyn_in()],
                          [outs[k] for k in ca.dyn_out()], ca.dyn_in(), ca.dyn_out())
        # alg is affine in z: alg = A(x, t) z + b(x, t)
        start = ca.Function("start", [x, z, t], [alg, ca.jacobian(alg, z), ode])
        ends = np.array([0.0, 1.0])
        su = np.linspace(0.0, 1.0, n + 1)
        return {"dae": dae, "start": start, "nx": m + 3, "nz": m,
                "Q": sp.integrate_from_zero(), "Qu": uniform_integration(sp, su),
                "Ku": sp.kappa_matrix(0, su), "T0": sp.tension_matrix(0, s),
                "ends": ends, "su": su}

    def _initial_x(self, shape, t0) -> np.ndarray:
        s = self.space.s_interior
        kb = shape.theta(s, 1) - self.forcing.kappa0(s, t0)
        return np.concatenate([kb, [float(shape.theta(np.array([0.0]))[0])],
                               np.asarray(shape.X0, dtype=float)])

    def _idas_start(self, shape, t: float):
        """Consistent ``(x, z)`` of ``shape`` at ``t`` (:meth:`Formulation.step_matrix`)."""
        x = self._initial_x(shape, t)
        return x, self.consistent_z(x, t)[0]

    def consistent_z(self, x0: np.ndarray, t0: float) -> tuple[np.ndarray, np.ndarray]:
        r"""Shifted tension :math:`\bar\tau` and :math:`\dot x` consistent with ``x0`` at ``t0``
        (the algebraic equations are affine in :math:`\bar\tau`: one solve, then one Newton
        correction against round-off)."""
        b = self._build()
        z = np.zeros(b["nz"])
        for _ in range(2):
            r, J, _ = b["start"](x0, z, t0)
            dz = np.linalg.solve(np.asarray(J), -np.asarray(r).ravel())
            if not np.all(np.isfinite(dz)):
                raise SolverFailure("consistent initialisation failed (singular tension system)")
            z = z + dz
        xdot = np.asarray(b["start"](x0, z, t0)[2]).ravel()
        return z, xdot

    def _integrator(self, t0, grid, rtol, atol, xdot0, dt):
        """IDAS integrator, cached with the build per (t0, grid, tolerances, xdot0, dt)."""
        b = self._build()
        grid = tuple(float(v) for v in grid)
        key = (float(t0), grid, rtol, atol, np.asarray(xdot0).tobytes(), dt, self.linear_solver,
               self.max_steps, self.theta0_atol_factor, self.nonlin_conv_coeff)

        def make():
            # tbar is determined by a system of condition ~N^4: its round-off must not enter
            # the Newton convergence test (it is excluded from the error test anyway)
            m = b["nz"]                                 # x = (kbar (m), theta_0, X_0 (2))
            atol_x = [atol] * m + [atol * self.theta0_atol_factor] + [atol] * 2
            opts = {"linear_solver": self.linear_solver, "reltol": rtol,
                    "abstolv": atol_x + [atol * float(self.n) ** 4] * m,
                    "calc_ic": False, "init_xdot": list(xdot0), "max_num_steps": self.max_steps,
                    "print_stats": False, "suppress_algebraic": True}
            if self.nonlin_conv_coeff is not None:
                opts["nonlin_conv_coeff"] = float(self.nonlin_conv_coeff)
            if dt is not None:
                opts["step0"] = float(dt)
            return ca.integrator("spectral_ct", "idas", b["dae"], float(t0), list(grid), opts)
        return lru_get(b.setdefault("integrators", {}), key, make)

    # ---- solve -------------------------------------------------------------------------------
    def _solve_impl(self, shape, t0, t_end, t_eval, dt, rtol, atol, progress):
        b = self._build()
        atol = rtol if atol is None else atol
        x = self._initial_x(shape, t0)
        z, xdot = self.consistent_z(x, t0)
        xs, zs = [], []
        times = np.asarray(t_eval, dtype=float)
        if abs(times[0] - t0) <= 1e-14 * max(1.0, abs(t0)):
            xs.append(x[:, None])
            zs.append(z[:, None])
            times = times[1:]
        if times.size:
            F = self._integrator(t0, times, rtol, atol, xdot, dt)
            res = run_idas(F, self.counters, t0, lambda: self._raw(t_eval, xs, zs), x0=x, z0=z)
            xs.append(np.asarray(res["xf"]).reshape(b["nx"], -1))
            zs.append(np.asarray(res["zf"]).reshape(b["nz"], -1))
        return self._raw(t_eval, xs, zs)

    def _raw(self, t_eval, xs, zs) -> RawSolution:
        b, n = self._build(), self.n
        su = b["su"]
        if not xs:
            return RawSolution(np.zeros(0), np.zeros((0, n + 1, 2)), np.zeros((0, n + 1)), su)
        xa, za = np.hstack(xs), np.hstack(zs)
        t = np.asarray(t_eval, dtype=float)[: xa.shape[1]]
        kb, th0, X0 = xa[: n - 1], xa[n - 1], xa[n:n + 2]
        s = self.space.s
        k0 = self.forcing.kappa0(s[:, None], t[None, :])                    # (N+1, nt)
        kb_all = np.zeros((n + 1, t.size))
        kb_all[1:-1] = kb
        theta = th0[None, :] + b["Q"] @ (kb_all + k0)                       # Lobatto nodes
        X = np.empty((t.size, n + 1, 2))
        X[:, :, 0] = (X0[0][None, :] + b["Qu"] @ np.cos(theta)).T
        X[:, :, 1] = (X0[1][None, :] + b["Qu"] @ np.sin(theta)).T
        kappa = (b["Ku"] @ kb + self.forcing.kappa0(su[:, None], t[None, :])).T
        tension = (b["T0"] @ za - k0 ** 2).T
        self.last_theta = theta.T
        stretch = self._stretch(theta.T) if t.size else None
        return RawSolution(t, X, kappa, su, None, tension, s.copy(), stretch)

    def _stretch(self, th: np.ndarray, m: int = 201) -> float:
        r""":math:`\max||\partial_s\mathbf X|-1|` over the rows of ``th`` (samples of
        :math:`\theta` on the Lobatto nodes) and ``m`` uniform points in s, where
        :math:`\partial_s\mathbf X` is the Chebyshev interpolant of
        :math:`(\cos\theta,\sin\theta)` on the Lobatto nodes (the curve whose values at the
        uniform nodes are ``X``).  Zero at the nodes; spectrally small between."""
        coef = _interpolation_coefficients(self.space)
        E = np.asarray(C.chebval(_x(np.linspace(0.0, 1.0, m)), coef)).T
        return float(np.max(np.abs(np.hypot(np.cos(th) @ E.T, np.sin(th) @ E.T) - 1.0)))

    def stretch(self, k: int = -1, m: int = 1001) -> float:
        """Inextensibility defect (:meth:`_stretch`) of the output curve at sample ``k`` of
        the last solve, on ``m`` uniform points."""
        if getattr(self, "last_theta", None) is None or not self.last_theta.shape[0]:
            raise InputError("stretch needs a completed solve")
        return self._stretch(self.last_theta[k][None, :], m)
