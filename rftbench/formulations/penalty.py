r"""Penalty formulation: an extensible filament with a stiff stretching spring (Tornberg &
Shelley 2004 style), the alternative to an inextensibility constraint cited at the end of Sec.
``sec:numerics``.

Instead of the tension of eq. ``classical`` (a Lagrange multiplier of :math:`|\mathbf X_s|=1`)
the filament carries the line tension of a spring of modulus :math:`\beta`,
:math:`T=\beta(|\mathbf X_s|-1)`, i.e. the elastic energy of the paper with a stretching term,

.. math::

    E[\mathbf X] = \frac12\int_0^1(\kappa-\kappa_0)^2\,ds
                 + \frac\beta2\int_0^1(|\mathbf X_s|-1)^2\,ds ,

(:math:`s` the reference arclength, :math:`\kappa_0` the active preferred curvature of eq.
``kap0_form``), and moves by resistive force theory, the drag of eq. ``classical``:
:math:`\partial_t\mathbf X=-(\mathbf I+\gamma\,\mathbf e_{\rm t}\mathbf e_{\rm t}^{\rm T})\,
\delta E/\delta\mathbf X`.  As :math:`\beta\to\infty` the stretch is
:math:`|\mathbf X_s|-1=T/\beta` with :math:`T\to` the tension of the inextensible problem, so
the solution converges to the inextensible one at the rate :math:`O(1/\beta)` (measured below).

Discretisation (second order in s)
----------------------------------
Nodes :math:`\mathbf X_i`, :math:`s_i=i\,\Delta s` (:math:`i=0..N`).  Segments
:math:`\mathbf D_j=\mathbf X_{j+1}-\mathbf X_j`, stretches :math:`\ell_j=|\mathbf D_j|/\Delta s`,
turning angles :math:`\phi_i=\angle(\mathbf D_{i-1},\mathbf D_i)` and curvatures
:math:`\kappa_i=\phi_i/\Delta s` at the interior nodes.  The discrete energy

.. math::

    E_h = \frac{\Delta s}2\sum_{i=1}^{N-1}\big(\kappa_i-\kappa_0(s_i,t)\big)^2
        + \frac{\beta\,\Delta s}2\sum_{j=0}^{N-1}(\ell_j-1)^2

and the lumped drag weights :math:`w_i=\Delta s` (interior), :math:`\Delta s/2` (ends) give the
gradient flow

.. math::

    \dot{\mathbf X}_i = -\frac1{w_i}\big(\mathbf I+\gamma\,\mathbf e_{{\rm t},i}
        \mathbf e_{{\rm t},i}^{\rm T}\big)\frac{\partial E_h}{\partial\mathbf X_i},\qquad
    \mathbf e_{{\rm t},i}=\frac{\mathbf X_{i+1}-\mathbf X_{i-1}}{|\cdot|}\ (\text{interior}),
    \ \frac{\mathbf D_0}{|\mathbf D_0|},\ \frac{\mathbf D_{N-1}}{|\mathbf D_{N-1}|}\ (\text{ends}).

The stretching part of :math:`-\partial E_h/\partial\mathbf X_i` is
:math:`\beta[(\ell_i-1)\mathbf t_i-(\ell_{i-1}-1)\mathbf t_{i-1}]=\Delta s\,(T\mathbf t)_s`
with the midpoint tensions :math:`T_{j+1/2}=\beta(\ell_j-1)`; the bending part is the central
difference of the bending moment with the torque-free end condition
:math:`\kappa-\kappa_0=0` at :math:`s=0,1` (eq. ``BCs0``) built in (no curvature term at the
end nodes), and the end nodes' half-cell balances are the force-free conditions.  Both are
natural boundary conditions of :math:`E_h`: nothing is imposed by hand.  Interior truncation
error :math:`O(\Delta s^2)`; the half-cell end rows are :math:`O(\Delta s)` but act with weight
:math:`\Delta s`, so the global error is second order (declared ``space_order = 2``, measured in
the tests).  Energy: :math:`dE_h/dt=-\sum_iw_i^{-1}\mathbf g_i\cdot\mathsf M_i\mathbf g_i\le0`
for :math:`\kappa_0\equiv0` (:math:`\mathbf g_i=\partial E_h/\partial\mathbf X_i`,
:math:`\mathsf M_i` positive definite for :math:`\gamma>-1`), exactly, for every :math:`\beta`.

State and implementation.  The unknowns are not the nodes but, equivalently, the
drag-weighted centroid :math:`\mathbf C=\sum_iw_i\mathbf X_i`, the segment angles
:math:`\theta_j` and the segment tensions :math:`T_{j+1/2}` (so
:math:`\mathbf D_j=\Delta s\,(1+T_{j+1/2}/\beta)\,\mathbf e_{\rm t}(\theta_j)`, the turning
angles are :math:`\theta_i-\theta_{i-1}`, and the nodes are rebuilt from :math:`\mathbf C`):
:math:`2N+2` unknowns, an ODE, ordered segment by segment, whose right-hand side for segment j
depends on segments j-3..j+3 only (translation invariance), so its Jacobian is banded; the
velocities are the gradient flow above (:math:`\partial E_h/\partial\theta_j` by CasADi
reverse-mode AD, :math:`\partial E_h/\partial\ell_j=\Delta s\,T_{j+1/2}`), and
:math:`\dot\theta_j,\dot T_{j+1/2}` the normal and tangential parts of
:math:`\dot{\mathbf D}_j=\mathbf V_{j+1}-\mathbf V_j`.  Integrated by SUNDIALS IDAS
(variable-order BDF 1-5, CasADi's exact sparse Jacobian, sparse QR) through
:func:`~rftbench.formulations.base.run_idas`: O(N) work per step.  Each choice is measured
(case 6, N = 32, 10 periods from straight, :math:`x_0(10)-x_0(5)` against rtol = 1e-12; N = 64
wave test to t = 0.17 at rtol 1e-9 for the cost):

* Node coordinates :math:`\mathbf X_i` (the first version): the stiff stretching directions
  rotate with the filament, IDAS' Newton with its reused Jacobian converges badly along them
  and error-test failures pile up: 423, 689, 1167, 9520, 10184 steps for
  :math:`\beta` = 1e3, 1e5, 1e7, 1e9, 1e11 (N = 64, wave test).  In segment coordinates the
  stiff directions are fixed (the :math:`T_{j+1/2}`): 490, 494, 495, 618, 1062 steps.
* Tension, not stretch, as the state: with :math:`\ell_j` the error test allows stretch
  errors of rtol, i.e. tension errors of :math:`\beta\,\mathrm{rtol}`.  Its absolute
  tolerance is :data:`TENSION_ATOL_POWER`-scaled, :math:`N^2` atol (the tension is determined
  from the shape through second differences: as for the algebraic tensions and rates of the
  other formulations; with atol itself, IDAS stalls: too many steps at rtol 1e-8).
* The centroid, not the end node :math:`\mathbf X_0`, carries the translation: the end node's
  velocity :math:`-(2/\Delta s)\mathsf M_0\,\partial E_h/\partial\mathbf X_0` is a difference of
  :math:`O(\Delta s^{-3})` terms and its local errors accumulate as a drift: with
  :math:`\mathbf X_0` as the state the error was 1e3, 360, 320, 10, 39 rtol at rtol 1e-5..1e-9
  (method_a: 9, 28, 6.5, 12, 21); with :math:`\mathbf C`, whose velocity
  :math:`\sum_iw_i\mathbf V_i=-\sum_i\mathsf M_i\partial E_h/\partial\mathbf X_i` telescopes
  (:math:`\sum_i\partial E_h/\partial\mathbf X_i=0`), 8.6, 6.7, 7.9, 2.5, 2.4.

Stiffness: the stretching modes relax at rates up to :math:`\approx4(1+\gamma)\beta N^2`
(against :math:`\approx16N^4` for bending); BDF is stable on them, and in these coordinates
the cost hardly grows with :math:`\beta` (numbers above; the cost-vs-beta study is in the
report section ``inextensibility``, :mod:`rftbench.report.compute.inext`).

Initial data: the unstretched chain of the midpoint tangents, :math:`\theta_j=\theta(s_{j+1/2})`,
:math:`T=0` (an :math:`O(\Delta s^2)` approximation of the curve), with the basepoint of the
shape: no :math:`\beta`-sized spring force acts at :math:`t_0`.

Option ``beta``: ``Penalty(n, params, forcing, beta=...)``, finite and > 0 (else
``InputError``); default :data:`BETA_DEFAULT` = 1e8.  Why: in the coordinates above the cost
does not grow with :math:`\beta` until :math:`\beta N^2\sim10^{16}` (round-off of the stiff
Newton matrices: at N = 512, wave test, rtol 1e-9, 572, 571, 5208 steps for
:math:`\beta` = 1e4, 1e8, 1e12; at N = 256, 554, 554, 1080), while the penalty error falls like
:math:`1/\beta` (wave test positions :math:`\approx10^{-2}/\beta`, semicircle
:math:`\approx0.5/\beta`, case 6 displacement :math:`\approx5\cdot10^{-6}/\beta`), so at 1e8 it
is below the second-order discretisation error (:math:`0.1/N^2`-:math:`0.7/N^2` on the Appendix
tests) for every N up to several thousand, and the registered formulation converges at second
order to the *inextensible* limit; its stretch :math:`\max|T|/\beta` is then 1e-11-1e-7
(wave, case 6 / semicircle).  Smaller :math:`\beta` trade accuracy for nothing here; the
report section ``inextensibility`` measures the rate in :math:`\beta`, the cost and the best
:math:`\beta` per N.

The battery (``rftbench verify --method penalty --quick``, 12/12 at the default beta, 18 s):
at a soft spring it fails exactly one check, ``inextensibility`` -- a genuine property of a
penalty method, not of the discretisation: the defect on its wave-test runs is
:math:`1.45\cdot10^{-3}/\beta` (1.4e-6 at beta = 1e3, 1.4e-8 at 1e5, against the bound 1e-8
that holds the constrained formulations), while space order (1.997), swimming, linear limit
and the agreement with the periodic orbit and with method_a pass even at beta = 1e3 (their
penalty errors, ~5e-6/beta on case 6, are far below the N = 8, 16 space error).

Outputs: ``X`` the nodes (rebuilt from :math:`\mathbf C,\theta_j,T_{j+1/2}`); ``theta`` the
segment angles; ``kappa`` :math:`(\theta_i-\theta_{i-1})N` at the interior nodes (the energy's
curvatures); ``tension`` :math:`T_{j+1/2}` at the midpoints (the spring's tension, which
tends to the tension of eq. ``classical`` as :math:`\beta\to\infty`); ``stretch`` None: the chain measure
:math:`\max|\ell_j-1|` of :func:`rftbench.diagnostics.inextensibility_error` *is* this
formulation's inextensibility defect, :math:`\max|T|/\beta`.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from .._util import InputError, finite_float
from .base import Formulation, RawSolution, Tuning, forcing_sx, lru_get, register, run_idas

__all__ = ["Penalty", "BETA_DEFAULT", "NONLIN_CONV_COEFF", "discrete_energy"]

#: default stretching modulus (see :class:`Penalty` and the module notes)
BETA_DEFAULT = 1.0e8
#: IDAS' Newton convergence coefficient (IDAS default 0.33): the corrector of the stiff
#: tension states is converged well below the error-test level, so that its unconverged part
#: does not enter the local error estimate.  Measured (case 6, N = 32, x0(10) - x0(5) vs rtol
#: 1e-12, errors in units of rtol at rtol 1e-5..1e-9, steps): 0.33: 10, 11, 6.2, 2.7, 0.62
#: (826-4357 steps; LS slope ~1.3, the error falls faster than rtol); 1e-4: 11, 6.6, 9.2, 22,
#: 16 (626-2643 steps; slope 0.96)
NONLIN_CONV_COEFF = 1e-4

#: absolute tolerance of the tension states: atol * N**TENSION_ATOL_POWER (module notes)
TENSION_ATOL_POWER = 2

_BUILD_CACHE: dict = {}


def _energy(theta, ell, k0, n, beta):
    r"""The discrete energy :math:`E_h` (module notes) in segment coordinates: angles
    ``theta`` (N), stretches ``ell`` (N), preferred curvatures ``k0`` at the N-1 interior nodes
    (numpy or CasADi)."""
    h = 1.0 / n
    kap = (theta[1:] - theta[:-1]) / h
    return 0.5 * h * _sumsq(kap - k0) + 0.5 * beta * h * _sumsq(ell - 1.0)


def _sumsq(v):
    return ca.sumsqr(v) if isinstance(v, (ca.SX, ca.MX)) else float(np.sum(np.square(v)))


def discrete_energy(theta, ell, beta: float, k0=None) -> float:
    r""":math:`E_h` of a chain with segment angles ``theta`` and stretches ``ell`` (bending
    with preferred curvature ``k0`` at the interior nodes, default 0, plus stretching): the
    Lyapunov function of the passive scheme."""
    theta, ell = np.asarray(theta, dtype=float), np.asarray(ell, dtype=float)
    k0 = np.zeros(theta.size - 1) if k0 is None else np.asarray(k0, dtype=float)
    return _energy(theta, ell, k0, theta.size, float(beta))


@register
class Penalty(Formulation):
    r"""Extensible filament with a stretching penalty :math:`\beta` (module notes): the
    gradient flow of the discrete energy under RFT drag, second order in s, IDAS
    variable-order BDF in time.

    Parameters
    ----------
    n, params, forcing
        As :class:`~rftbench.formulations.base.Formulation`.
    beta : float, optional
        Stretching modulus (> 0, finite).  Default :data:`BETA_DEFAULT`.
    """

    name = "penalty"
    description = ("extensible filament, stretching penalty beta (|X_s|-1)^2 (default beta = "
                   "1e8), energy-gradient FD in (X_0, theta_j, |D_j|), IDAS variable-order BDF")
    paper_ref = "classical, kap0_form, BCs0 (sec:numerics: penalisation, Tornberg-Shelley 2004)"
    space_order = 2.0
    time_order = None
    step_modes = frozenset({"rtol"})
    default_mode = "rtol"
    min_n = 4
    has_tension = True
    #: ``ns_case6``: the report's case-6 space study (order of D = x0(10) - x0(5) from
    #: successive differences, rtol 1e-10) on N = 64..1024, its asymptotic range.  Measured
    #: at beta = 1e8: |D_N - D_2N| = 4.00e-4, 5.28e-5, 9.13e-6, 1.88e-6, 4.25e-7, 1.02e-7,
    #: 2.48e-8 for N = 8..512, local slopes 2.92, 2.53, 2.28, 2.15, 2.07, 2.03 (a larger
    #: next term, not a wrong order); least-squares slopes 2.57 (N = 8..128, the section's
    #: quick ladder), 2.31 (16..256), 2.16 (32..512: still outside 2 +- 0.15), 2.08
    #: (64..1024).  Not a beta floor: at beta = 1e4 the same D agree with beta = 1e8 to
    #: <= 5e-10 (N = 8..128; the penalty error ~5e-6/beta, module notes), 50x below the
    #: smallest difference of the ladder.  Cost:
    #: N = 64, 128, 256, 512, 1024 take 0.4, 1.1, 3.5, 11, 48 s CPU (nice 10, load ~4; the
    #: N = 1024 run took 126 s wall in a quick report at load 3-4, tripling its wall time),
    #: so only the full report runs it: no quick ladder (the section's would be pre-asymptotic).
    tuning = Tuning(ns=(16, 32, 64, 128, 256), ns_quick=(8, 16, 32, 64, 128),
                    rtols=(1e-5, 1e-6, 1e-7, 1e-8, 1e-9), rtol_fine=1e-9,
                    ns_case6=(64, 128, 256, 512, 1024))
    linear_solver = "qr"
    max_steps = 200000

    #: the modulus an instance gets without ``beta=`` (:meth:`with_beta` sets another)
    default_beta: float = BETA_DEFAULT

    def __init__(self, n, params=None, forcing=None, beta=None):
        super().__init__(n, params, forcing)
        self.beta = self.check_beta(self.default_beta if beta is None else beta)
        self._built = None

    @staticmethod
    def check_beta(beta) -> float:
        """``beta`` as a float if finite and > 0, else a one-line ``InputError``."""
        beta = finite_float(beta, "beta")
        if not beta > 0.0:
            raise InputError(f"beta must be > 0 (the stretching modulus), got {beta:g}")
        return beta

    @classmethod
    def with_beta(cls, beta) -> type["Penalty"]:
        """A subclass whose instances default to the modulus ``beta`` (validated as in the
        constructor): for callers that take a formulation *class*
        (:func:`rftbench.api.simulate`, :func:`rftbench.testing.check_formulation`, the
        ``--beta`` option of ``rftbench simulate``/``verify``).  Not registered: it shares
        the registered name and differs only in :attr:`default_beta`."""
        beta = cls.check_beta(beta)
        return type(f"{cls.__name__}Beta", (cls,), {
            "default_beta": beta, "__module__": cls.__module__,
            "__doc__": f"{cls.__name__} with default beta = {beta:g}."})

    # ---- construction ----------------------------------------------------------------------
    def _build(self) -> dict:
        """The ODE and its functions, cached per (N, gamma, beta, forcing)."""
        if self._built is None:
            self._built = lru_get(_BUILD_CACHE, (self.n, self.params.gamma, self.beta,
                                                 self.forcing), self._new_build, 16)
        return self._built

    def _new_build(self) -> dict:
        r"""The ODE in the state :math:`(\mathbf C,\theta_j,T_{j+1/2})` (module notes),
        ordered ``[Cx, Cy, theta_0, T_1/2, theta_1, T_3/2, ...]``: the right-hand side of
        segment j depends on segments j-3..j+3 only (translation invariance), so the Jacobian
        is banded apart from the two centroid rows."""
        n, g, h = self.n, self.params.gamma, 1.0 / self.n
        x = ca.SX.sym("x", 2 + 2 * n)
        t = ca.SX.sym("t")
        S = ca.reshape(x[2:], 2, n)
        th, ten = S[0, :].T, S[1, :].T
        ell = 1.0 + ten / self.beta
        k0 = forcing_sx(self.forcing, np.arange(1, n) / n, t)
        E = _energy(th, ell, k0, n, self.beta)
        dth = ca.gradient(E, th)
        dell = h * ten                                 # dE/d ell_j = beta h (ell_j - 1)
        c, s = ca.cos(th), ca.sin(th)
        et, en = ca.horzcat(c, s), ca.horzcat(-s, c)           # N x 2
        D = h * ca.repmat(ell, 1, 2) * et                          # segments D_j
        # dE/dD_j from D_j = h ell_j e_t(theta_j)
        G = (ca.repmat(dell / h, 1, 2) * et + ca.repmat(dth / (h * ell), 1, 2) * en)
        zero = ca.SX.zeros(1, 2)
        grad = ca.vertcat(zero, G) - ca.vertcat(G, zero)           # dE/dX_i, (N+1) x 2
        tang = ca.vertcat(D[0, :], D[:-1, :] + D[1:, :], D[n - 1, :])
        tn = tang / ca.repmat(ca.sqrt(ca.sum2(tang * tang)), 1, 2)
        w = np.full(n + 1, h)
        w[[0, -1]] *= 0.5
        V = -(grad + g * tn * ca.repmat(ca.sum2(tn * grad), 1, 2)) / ca.repmat(ca.DM(w), 1, 2)
        Dd = V[1:, :] - V[:-1, :]                                  # d/dt D_j
        ten_dot = self.beta * ca.sum2(et * Dd) / h               # beta d/dt ell_j
        th_dot = ca.sum2(en * Dd) / (h * ell)
        # the translation is carried by the drag-weighted centroid C = sum_i w_i X_i (sum w = 1):
        # dC/dt = sum_i w_i V_i telescopes (sum_i dE/dX_i = 0), unlike the end node's velocity,
        # which is a difference of O(1/h^3) terms (module notes)
        ode = ca.vertcat(ca.mtimes(ca.DM(w).T, V).T, ca.vec(ca.horzcat(th_dot, ten_dot).T))
        z = ca.SX.sym("z", 0)
        ins = {"t": t, "x": x, "z": z, "p": ca.SX.sym("p", 0), "u": ca.SX.sym("u", 0)}
        outs = {"ode": ode, "alg": ca.SX(0, 1), "quad": ca.SX(0, 1), "zero": ca.SX(0, 1)}
        dae = ca.Function("penalty_ode", [ins[k] for k in ca.dyn_in()],
                          [outs[k] for k in ca.dyn_out()], ca.dyn_in(), ca.dyn_out())
        return {"dae": dae, "f": ca.Function("f", [x, t], [ode]), "nx": 2 + 2 * n}

    def _integrator(self, t0, grid, rtol, atol, xdot0, dt):
        """IDAS integrator, cached with the build per (t0, grid, tolerances, xdot0, dt)."""
        b = self._build()
        grid = tuple(float(v) for v in grid)
        key = (float(t0), grid, rtol, atol, np.asarray(xdot0).tobytes(), dt)

        def make():
            atol_t = atol * float(self.n) ** TENSION_ATOL_POWER
            opts = {"linear_solver": self.linear_solver, "reltol": rtol,
                    "abstolv": [atol] * 2 + [atol, atol_t] * self.n,
                    "calc_ic": False, "init_xdot": list(xdot0),
                    "nonlin_conv_coeff": NONLIN_CONV_COEFF,
                    "max_num_steps": self.max_steps, "print_stats": False}
            if dt is not None:
                opts["step0"] = float(dt)
            return ca.integrator("penalty", "idas", b["dae"], float(t0), list(grid), opts)
        return lru_get(b.setdefault("integrators", {}), key, make)

    def initial_state(self, shape) -> np.ndarray:
        r"""The unstretched chain of the midpoint tangents of ``shape``:
        :math:`(\mathbf X_0,\theta(s_{j+1/2}),T_{j+1/2}=0)` (module notes)."""
        th = shape.theta((np.arange(self.n) + 0.5) / self.n)
        seg = np.stack([th, np.zeros(self.n)], axis=1).ravel()
        rel = self._relative_nodes(th[None, :], np.ones((1, self.n)))[0]
        return np.concatenate([np.asarray(shape.X0, dtype=float) + self._w @ rel, seg])

    def _idas_start(self, shape, t: float):
        """``(x, z)`` of ``shape`` (an ODE: no algebraic states; :meth:`Formulation.step_matrix`)."""
        return self.initial_state(shape), np.zeros(0)

    # ---- solve -------------------------------------------------------------------------------
    def _solve_impl(self, shape, t0, t_end, t_eval, dt, rtol, atol, progress):
        b = self._build()
        atol = rtol if atol is None else atol
        x = self.initial_state(shape)
        xdot = np.asarray(b["f"](x, t0)).ravel()
        xs = []
        times = np.asarray(t_eval, dtype=float)
        if abs(times[0] - t0) <= 1e-14 * max(1.0, abs(t0)):
            xs.append(x[:, None])
            times = times[1:]
        if times.size:
            F = self._integrator(t0, times, rtol, atol, xdot, dt)
            res = run_idas(F, self.counters, t0, lambda: self._raw(t_eval, xs), x0=x)
            xs.append(np.asarray(res["xf"]).reshape(b["nx"], -1))
        return self._raw(t_eval, xs)

    def _raw(self, t_eval, xs) -> RawSolution:
        n = self.n
        s_mid = (np.arange(n) + 0.5) / n
        if not xs:
            return RawSolution(np.zeros(0), np.zeros((0, n + 1, 2)), np.zeros((0, n - 1)),
                               np.arange(1, n) / n, theta=np.zeros((0, n)),
                               tension=np.zeros((0, n)), s_tension=s_mid)
        xa = np.hstack(xs).T                                     # (nt, 2 + 2N)
        t = np.asarray(t_eval, dtype=float)[: xa.shape[0]]
        th, ten = xa[:, 2::2], xa[:, 3::2]
        rel = self._relative_nodes(th, 1.0 + ten / self.beta)
        X = xa[:, None, :2] + rel - np.einsum("i,tik->tk", self._w, rel)[:, None, :]
        return RawSolution(t, X, n * np.diff(th, axis=1), np.arange(1, n) / n, theta=th,
                           tension=ten, s_tension=s_mid)

    @property
    def _w(self) -> np.ndarray:
        """Drag weights of the nodes, :math:`w_i=\\Delta s` (interior), :math:`\\Delta s/2` (ends)."""
        w = np.full(self.n + 1, 1.0 / self.n)
        w[[0, -1]] *= 0.5
        return w

    def _relative_nodes(self, th, ell) -> np.ndarray:
        """Node positions relative to node 0, :math:`\\sum_{j<i}\\mathbf D_j`, shape (nt, N+1, 2)."""
        steps = np.stack([ell * np.cos(th), ell * np.sin(th)], axis=-1) / self.n
        return np.concatenate([np.zeros((th.shape[0], 1, 2)), np.cumsum(steps, axis=1)], axis=1)

    @classmethod
    def info(cls) -> dict:
        d = super().info()
        d["beta"] = f"{cls.default_beta:g} (option beta=)"
        return d
