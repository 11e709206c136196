r"""The periodic forced filament as a semi-explicit index-1 DAE in time (problem statement only).

Unknowns (Theorem ``thm:periodic``, eqs. ``theta_eqn``–``BCs``): the curvature lag
:math:`\bar\kappa=\kappa-\kappa_0` (differential) and the shifted tension
:math:`\bar\tau=\tau+\kappa_0^2` (algebraic), plus the rigid motion — the tangent angle
:math:`\theta_0(t)=\theta(0,t)` and the basepoint :math:`\mathbf X_0(t)=\mathbf X(0,t)`
(differential, driven by eqs. ``thetadot`` and ``fiber_move`` at :math:`s=0`).

The equations are used in the pointwise *velocity form* obtained from eq. ``fiber_move``,
:math:`\partial_t\mathbf X=u_n\mathbf e_n+u_t\mathbf e_t` with

.. math::

    u_n = -\bar\kappa_{ss}+\kappa^3+\tau\kappa,\qquad
    u_t = (1+\gamma)(\tau_s+2\kappa\kappa_s+\kappa\bar\kappa_s),

:math:`\kappa=\bar\kappa+\kappa_0`, :math:`\tau=\bar\tau-\kappa_0^2`.  Inextensibility
:math:`(u_t)_s=\kappa u_n` is the tension equation and :math:`\dot\theta=(u_n)_s+\kappa u_t`
the angle equation; expanding every derivative by the product rule,

.. math::

    \dot{\bar\kappa} &= (\dot\theta)_s-\dot\kappa_0
       = -\bar\kappa_{ssss}+3(2+\gamma)(2\kappa\kappa_s^2+\kappa^2\kappa_{ss})
         +(2+\gamma)(\tau_{ss}\kappa+\tau_s\kappa_s)+\tau_s\kappa_s+\tau\kappa_{ss}
         -(1+\gamma)(2\kappa\kappa_s(\kappa_0)_s+\kappa^2(\kappa_0)_{ss})-\dot\kappa_0,\\
    0 &= \tau_{ss}+2\kappa_s^2+2\kappa\kappa_{ss}+\kappa_s\bar\kappa_s+\kappa\bar\kappa_{ss}
         -\frac{\kappa u_n}{1+\gamma}.

These are *identically* eqs. ``theta_eqn`` and ``T_eqn`` (the latter multiplied by
:math:`1+\gamma`) — checked symbolically by ``tests/verification/test_collocation.py`` — and
only :math:`\kappa_0,(\kappa_0)_s,(\kappa_0)_{ss},\dot\kappa_0` are needed (no third
derivative).  With :math:`\bar\kappa=\bar\kappa_s=\bar\tau=0` at :math:`s=0` the rigid motion
is

.. math::

    \dot\theta_0 = -\bar\kappa_{sss}+3(2+\gamma)\kappa_0^2(\kappa_0)_s+(2+\gamma)\tau_s\kappa_0
                   +\tau(\kappa_0)_s-(1+\gamma)\kappa_0^2(\kappa_0)_s,\qquad
    \dot{\mathbf X}_0 = -\bar\kappa_{ss}\,\mathbf e_n+(1+\gamma)\bar\tau_s\,\mathbf e_t

at :math:`s=0`, :math:`\mathbf e_t=(\cos\theta_0,\sin\theta_0)`,
:math:`\mathbf e_n=(-\sin\theta_0,\cos\theta_0)`.

Deviation (eq. ``thetadot``): the printed equation has :math:`(2+\gamma)(\kappa^3)_{ss}`; the
angle equation consistent with eqs. ``thetaEQ0`` and ``fiber_move`` has
:math:`(2+\gamma)(\kappa^3)_s` (one derivative: :math:`(\theta_s^3)_s`).  We use the latter.

Forcing as data.  The DAE receives the forcing as a parameter vector
:math:`p(t) = (\kappa_0,(\kappa_0)_s,(\kappa_0)_{ss},\dot\kappa_0)` on the :math:`N+1` Lobatto
nodes.  For :math:`\kappa_0=\sum_{k}(a_{1,k}\cos\omega t-b_{1,k}\sin\omega t)\psi_k(s)`,
:math:`p` is *linear* in :math:`(a,b)` through the matrices
:math:`\psi_k^{(m)}(s_j)` (:meth:`PeriodicFilamentProblem.forcing_basis`), so the forcing
coefficients can become decision variables of an NLP without touching the DAE.

Drag ratio as data.  :math:`\gamma` enters the symbolic DAE as one more input
(:meth:`PeriodicFilamentProblem.parametric_dae`, :meth:`~PeriodicFilamentProblem.residual_expressions`
with a symbol ``gamma``), so a transcription built once serves every :math:`\gamma` (issue 14);
:meth:`~PeriodicFilamentProblem.dae` is the same function at the current ``params.gamma``.
The frequency :math:`\omega` does not enter the DAE at all: it is in the forcing data
:math:`p(t)` (numbers) and in the period :math:`T` of the time transcription
(:mod:`.transcription`).
"""
from __future__ import annotations

import math

import casadi as ca
import numpy as np

from ..model import Forcing, Params
from .spectral import ChebyshevSpace
from .._util import InputError

__all__ = ["PeriodicFilamentProblem"]


class PeriodicFilamentProblem:
    r"""T-periodic orbit of eqs. ``theta_eqn``–``BCs`` with the rigid motion (problem statement).

    Parameters
    ----------
    forcing : Forcing
        The preferred curvature :math:`\kappa_0(s,t)`, T-periodic with :math:`T=2\pi/\omega`.
    params : Params
        :math:`\gamma` (``params.omega`` must equal ``forcing.omega``).
    spatial : ChebyshevSpace or int
        The spatial discretisation (or :math:`N` for a :class:`ChebyshevSpace`).

    Notes
    -----
    State layout at one instant: ``x = (kbar[0..N-2], theta0, X0x, X0y)`` (differential),
    ``z = tbar[0..N-2]`` (algebraic), both on the interior Lobatto nodes.  The time-periodic
    conditions apply to the shape ``kbar`` only; the gauge is
    :math:`\theta_0(0)=0,\ \mathbf X_0(0)=0` (see :mod:`.transcription`).
    """

    def __init__(self, forcing: Forcing, params: Params | None = None, spatial=32):
        self.set_data(forcing, params)
        self.space = spatial if isinstance(spatial, ChebyshevSpace) else ChebyshevSpace(spatial)
        sp = self.space
        m = sp.n_unknowns
        self.n_kappa = m
        self.nx, self.nz = self.state_sizes(sp.n)
        self.np_ = 4 * (sp.n + 1)
        self.kbar_index = np.arange(m)
        self.rigid_index = np.arange(m, m + 3)
        # derivative matrices (interior targets) and boundary rows at s = 0
        self._DK = [sp.kappa_matrix(d) for d in range(5)]
        self._DT = [sp.tension_matrix(d) for d in range(3)]
        self._EK = [sp.kappa_matrix(d, [0.0])[0] for d in range(4)]
        self._ET1 = sp.tension_matrix(1, [0.0])[0]
        self._dae = self._pdae = None

    def set_data(self, forcing: Forcing, params: Params | None = None) -> None:
        r"""Set the forcing and the parameters (:math:`\gamma`, :math:`\omega`); nothing built
        depends on them (:meth:`parametric_dae`).  ``params=None``: :math:`\gamma=1` and the
        forcing's :math:`\omega`.  Raises ``InputError`` if ``params.omega`` differs from
        ``forcing.omega``."""
        params = Params(omega=forcing.omega) if params is None else params
        if not math.isclose(params.omega, forcing.omega, rel_tol=1e-12):
            raise InputError(f"params.omega={params.omega} differs from forcing.omega={forcing.omega}")
        self.forcing = forcing
        self.params = params

    @staticmethod
    def state_sizes(n: int) -> tuple[int, int]:
        r"""``(nx, nz)`` at N = ``n``, before anything is built (size estimates): the
        :math:`N-1` interior curvature lags and the rigid motion :math:`(\theta_0,\mathbf X_0)`
        are differential, the :math:`N-1` interior tensions algebraic."""
        m = ChebyshevSpace.unknowns(n)
        return m + 3, m

    @property
    def period(self) -> float:
        return self.forcing.period

    @property
    def gamma(self) -> float:
        return self.params.gamma

    # ---------------------------------------------------------------------------------------
    def forcing_data(self, t, forcing: Forcing | None = None) -> np.ndarray:
        r"""Parameter columns :math:`p(t_i)`, shape ``(4(N+1), len(t))``: rows are
        :math:`\kappa_0,(\kappa_0)_s,(\kappa_0)_{ss},\dot\kappa_0` on all Lobatto nodes."""
        f = self.forcing if forcing is None else forcing
        t = np.atleast_1d(np.asarray(t, dtype=float))
        s = self.space.s[:, None]
        tt = t[None, :]
        return np.vstack([f.kappa0(s, tt, 0), f.kappa0(s, tt, 1), f.kappa0(s, tt, 2),
                          f.kappa0_t(s, tt, 0)])

    def forcing_basis(self, profiles, m: int = 1):
        r"""Linear map from harmonic coefficients to :meth:`forcing_data` (design hook).

        For profiles :math:`P_k` (e.g. ``Eigenmode(k)``) and harmonic ``m`` returns
        ``(Pc, Ps)``, callables of ``t`` giving matrices of shape ``(4(N+1), len(profiles))``
        such that ``forcing_data(t) = Pc(t) @ a - Ps(t) @ b`` for
        :math:`\kappa_0=\sum_k(a_k\cos\omega mt-b_k\sin\omega mt)P_k`.
        """
        s = self.space.s
        V = [np.stack([P(s, d) for P in profiles], axis=1) for d in range(3)]
        wm = self.forcing.omega * m

        def Pc(t):
            c, sn = math.cos(wm * t), math.sin(wm * t)
            return np.vstack([V[0] * c, V[1] * c, V[2] * c, -wm * sn * V[0]])

        def Ps(t):
            c, sn = math.cos(wm * t), math.sin(wm * t)
            return np.vstack([V[0] * sn, V[1] * sn, V[2] * sn, wm * c * V[0]])
        return Pc, Ps

    # ---------------------------------------------------------------------------------------
    def _pointwise(self, x, z, p, gamma=None):
        """The DAE right-hand side and algebraic residual at one instant (casadi SX or MX);
        ``gamma``: a symbol (a runtime input) or ``None`` for the number ``params.gamma``."""
        g = self.gamma if gamma is None else gamma
        m = self.n_kappa
        n1 = self.space.n + 1
        kb = x[:m]
        th0 = x[m]
        tb = z
        k0_all, k0s_all, k0ss_all, k0t_all = (p[i * n1:(i + 1) * n1] for i in range(4))
        inner = slice(1, n1 - 1)
        k0, k0s, k0ss, k0t = k0_all[inner], k0s_all[inner], k0ss_all[inner], k0t_all[inner]
        DK = [ca.DM(D) for D in self._DK]
        DT = [ca.DM(D) for D in self._DT]
        kbd = [kb] + [ca.mtimes(DK[d], kb) for d in range(1, 5)]
        tbd = [tb] + [ca.mtimes(DT[d], tb) for d in range(1, 3)]
        kap = kbd[0] + k0
        kap_s = kbd[1] + k0s
        kap_ss = kbd[2] + k0ss
        tau = tbd[0] - k0 ** 2
        tau_s = tbd[1] - 2 * k0 * k0s
        tau_ss = tbd[2] - 2 * k0s ** 2 - 2 * k0 * k0ss
        kbar_dot = (-kbd[4] + 3 * (2 + g) * (2 * kap * kap_s ** 2 + kap ** 2 * kap_ss)
                    + (2 + g) * (tau_ss * kap + tau_s * kap_s) + tau_s * kap_s + tau * kap_ss
                    - (1 + g) * (2 * kap * kap_s * k0s + kap ** 2 * k0ss) - k0t)
        u_n = -kbd[2] + kap ** 3 + tau * kap
        alg = (tau_ss + 2 * kap_s ** 2 + 2 * kap * kap_ss + kap_s * kbd[1] + kap * kbd[2]
               - kap * u_n / (1 + g))
        # rigid motion at s = 0 (kbar = kbar_s = tbar = 0 there)
        a0, a0s = k0_all[0], k0s_all[0]
        kb_ss0 = ca.dot(ca.DM(self._EK[2]), kb)
        kb_sss0 = ca.dot(ca.DM(self._EK[3]), kb)
        tb_s0 = ca.dot(ca.DM(self._ET1), tb)
        tau0, tau0_s = -a0 ** 2, tb_s0 - 2 * a0 * a0s
        th_dot = (-kb_sss0 + 3 * (2 + g) * a0 ** 2 * a0s + (2 + g) * tau0_s * a0 + tau0 * a0s
                  - (1 + g) * a0 ** 2 * a0s)
        un0, ut0 = -kb_ss0, (1 + g) * tb_s0
        c, s = ca.cos(th0), ca.sin(th0)
        X_dot = ca.vertcat(-un0 * s + ut0 * c, un0 * c + ut0 * s)
        return ca.vertcat(kbar_dot, th_dot, X_dot), alg

    def residual_expressions(self, x, z, p, gamma=None):
        r"""``(xdot, alg)`` of the DAE as expressions of the symbols ``x, z, p`` (``casadi.SX``
        or ``casadi.MX``) and ``gamma`` (a scalar symbol of the same kind; ``None``: the number
        ``params.gamma`` is folded in).  :meth:`parametric_dae` is the expanded SX function of
        the same expressions;
        with MX symbols the Chebyshev derivative matrices stay dense matrix-vector products in
        the graph and AD propagates them as such, where the expanded graph differentiates every
        scalar product separately (used for the optimiser's Lagrangian Hessian,
        :mod:`rftbench.optimize`: 4x faster to evaluate, 14x faster to build at N = 32)."""
        return self._pointwise(x, z, p, gamma)

    def parametric_dae(self) -> ca.Function:
        r"""``Function('filament_dae_gamma', [x, z, p, gamma], [ode, alg])`` (SX, expanded),
        :math:`\gamma` a runtime input: built once per :math:`N`, valid for every
        :math:`\gamma` (the transcription, the Floquet blocks and the optimiser use it)."""
        if self._pdae is None:
            x = ca.SX.sym("x", self.nx)
            z = ca.SX.sym("z", self.nz)
            p = ca.SX.sym("p", self.np_)
            g = ca.SX.sym("gamma")
            ode, alg = self._pointwise(x, z, p, g)
            self._pdae = ca.Function("filament_dae_gamma", [x, z, p, g], [ode, alg],
                                     ["x", "z", "p", "gamma"], ["ode", "alg"])
        return self._pdae

    def dae(self) -> ca.Function:
        r"""``Function('dae', [x, z, p], [xdot, alg])`` (SX, expanded) at the current
        ``params.gamma`` (folded in as a number; rebuilt when :math:`\gamma` changes).  Code
        that must serve several :math:`\gamma` uses :meth:`parametric_dae`."""
        g = float(self.gamma)
        if self._dae is None or self._dae[0] != g:
            x = ca.SX.sym("x", self.nx)
            z = ca.SX.sym("z", self.nz)
            p = ca.SX.sym("p", self.np_)
            ode, alg = self._pointwise(x, z, p)
            self._dae = (g, ca.Function("filament_dae", [x, z, p], [ode, alg],
                                        ["x", "z", "p"], ["ode", "alg"]))
        return self._dae[1]

    def relaxation_rates(self) -> np.ndarray:
        r"""Relaxation rates of the discrete shape operator at rest, ascending.

        At :math:`\kappa_0=0`, :math:`\bar\kappa=\bar\tau=0` the linearised curvature equation
        with the tension eliminated, :math:`\dot{\bar\kappa}=A\bar\kappa`,
        :math:`A=f_{\bar\kappa}-f_{\bar\tau}g_{\bar\tau}^{-1}g_{\bar\kappa}`, is the discrete
        :math:`-\partial_s^4` with the free-end conditions; the continuum rates are
        :math:`\lambda_k=\xi_k^4` (eq. ``eigenvals``).  Returns the real parts of
        :math:`-\sigma(A)` sorted ascending (``N - 1`` values), to compare with them: a mode
        whose discrete rate is off is not resolved by this :math:`N`.
        """
        m = self.n_kappa
        xs, zs, ps = ca.SX.sym("x", self.nx), ca.SX.sym("z", self.nz), ca.SX.sym("p", self.np_)
        ode, alg = self.parametric_dae()(xs, zs, ps, self.gamma)
        f = ca.Function("rest_blocks", [xs, zs, ps],
                        [ca.densify(ca.jacobian(e, v)) for e in (ode[:m], alg) for v in (xs[:m], zs)])
        fk, fz, gk, gz = (np.asarray(B) for B in f(np.zeros(self.nx), np.zeros(self.nz),
                                                     np.zeros(self.np_)))
        return np.sort(-np.linalg.eigvals(fk - fz @ np.linalg.solve(gz, gk)).real)

    def integrands(self, kbar, p) -> dict:
        r"""Swimming speed and power integrands at given instants (numpy).

        ``kbar``: shape ``(N-1, n_t)``; ``p``: ``(4(N+1), n_t)``.  Returns
        :math:`U(t)=-\gamma\int(\kappa_0)_s\bar\kappa\,ds` (eq. ``swim_speed1``) and the power
        :math:`P(t)=-\int\dot\kappa_0\bar\kappa\,ds` (sign of eq. ``work`` as documented in
        :mod:`rftbench.linear.theory`), by Clenshaw–Curtis quadrature.
        """
        n1 = self.space.n + 1
        w = self.space.weights[1:-1]
        k0s = p[n1:2 * n1][1:-1]
        k0t = p[3 * n1:4 * n1][1:-1]
        return {"U": -self.gamma * (w @ (k0s * kbar)), "power": -(w @ (k0t * kbar))}

    def centroid_velocity(self, x, z, p) -> np.ndarray:
        r"""Swimming velocity :math:`\mathbf V(t)=\int_0^1\partial_t\mathbf X\,ds` (eq. ``basepoint``)

        .. math:: \mathbf V = -\gamma\int_0^1\big((\bar\kappa\bar\kappa_s-\bar\tau_s
                  -\kappa_0\bar\kappa_s)\mathbf e_t+2\bar\kappa\kappa^2\mathbf e_n\big)ds

        with :math:`\theta(s,t)=\theta_0(t)+\int_0^s\kappa`, at the instants of the columns of
        ``x`` (nx, n_t), ``z`` (nz, n_t), ``p`` (np, n_t).  Returns shape ``(2, n_t)``.
        Integrals over s converge much faster in N than the end values
        :math:`\bar\kappa_{ss}(0),\bar\tau_s(0)` that drive :math:`\dot{\mathbf X}_0`.
        """
        sp = self.space
        m, n1 = self.n_kappa, sp.n + 1
        if not hasattr(self, "_Vmats"):
            self._Vmats = (sp.kappa_matrix(0, sp.s), sp.kappa_matrix(1, sp.s),
                           sp.tension_matrix(1, sp.s), sp.integrate_from_zero())
        K0, K1, T1, Q = self._Vmats
        kb, kbs, tbs = K0 @ x[:m], K1 @ x[:m], T1 @ z
        k0 = p[:n1]
        kap = kb + k0
        th = x[m][None, :] + Q @ kap
        a = kb * kbs - tbs - k0 * kbs
        b = 2.0 * kb * kap ** 2
        w = sp.weights
        Vx = w @ (a * np.cos(th) - b * np.sin(th))
        Vy = w @ (a * np.sin(th) + b * np.cos(th))
        return -self.gamma * np.stack([Vx, Vy])

    def mean_angle(self, x, p) -> np.ndarray:
        r"""Mean tangent angle :math:`\int_0^1\theta(s,t)\,ds` at the instants of the columns of
        ``x`` (nx, n_t) and ``p`` (np, n_t), :math:`\theta=\theta_0+\int_0^s\kappa`."""
        sp = self.space
        m, n1 = self.n_kappa, sp.n + 1
        K0, _, _, Q = self._Vmats if hasattr(self, "_Vmats") else (
            sp.kappa_matrix(0, sp.s), None, None, sp.integrate_from_zero())
        th = x[m][None, :] + Q @ (K0 @ x[:m] + p[:n1])
        return sp.weights @ th

    def shape(self, kbar, theta0, p) -> dict:
        r"""Tangent angle and positions at one instant relative to the basepoint (eq. ``Xparam``).

        Returns ``theta`` (N+1,), ``X`` (N+1, 2) on all Lobatto nodes; ``X[0] = 0``.
        """
        n1 = self.space.n + 1
        kb_full = np.zeros(n1)
        kb_full[1:-1] = kbar
        kap = kb_full + p[:n1]
        Q = self.space.integrate_from_zero()
        th = theta0 + Q @ kap
        X = np.stack([Q @ np.cos(th), Q @ np.sin(th)], axis=1)
        return {"theta": th, "X": X}
