r"""Method (a): the tangent-angle, tension-free formulation of Sec. ``sec:numerics``.

The filament is parameterised by its basepoint and tangent angle (eq. ``Xparam``),
:math:`\mathbf X(s,t)=\mathbf X_0(t)+\int_0^s\mathbf e_t\,ds'`, and the hydrodynamic force
density :math:`\mathbf h=-\mathsf M\,\partial_t\mathbf X` (eq. ``h_solve``, with
:math:`\mathsf M(\theta)=\mathbf I-\frac{\gamma}{1+\gamma}\mathbf e_t\mathbf e_t^T`) is eliminated,
so that the unknowns are :math:`\mathbf X_0` and :math:`\theta` only and no tension is computed:

.. math::

    \mathbf e_n(s)\cdot\mathbf G(s) = -\theta_{ss}+(\kappa_0)_s,\qquad
    \mathbf G(s) := \int_0^s\mathsf M(\theta)\,\mathbf V\,ds',\qquad
    \mathbf V(s) = \dot{\mathbf X}_0+\int_0^s\dot\theta\,\mathbf e_n\,ds'
    \quad\text{(eq. ``ourform``)},

    \mathbf G(1) = 0 \quad\text{(force-free, eq. ``ourform2``)},\qquad
    (\theta_s-\kappa_0)|_{s=0,1}=0 \quad\text{(torque-free, eq. ``BCs0``)} .

Discretisation: :math:`N` segments of length :math:`h=1/N` between nodes :math:`s_i=ih`;
:math:`\theta_i` is the angle of segment :math:`i` (midpoint :math:`s_{i-1/2}`).  The
semi-discrete system has the form :math:`A(\theta)\dot y=f(\theta,t)` with a *dense* lower
Hessenberg-like :math:`A` (cumulative sums), stiff like :math:`N^4`.  The cumulative sums invert to
differences: we carry the node velocities :math:`\mathbf V_i` and the running integrals
:math:`\mathbf P_i\approx\mathbf G(s_i)` as algebraic unknowns of a semi-explicit index-1 DAE

.. math::

    \dot{\mathbf X}_0=\mathbf V_0,\quad \dot\theta_i=\omega_i,\qquad
    0 = \mathbf V_i-\mathbf V_{i-1}-h\,\omega_i\mathbf e_{n,i},\quad
    0 = \mathbf P_i-\mathbf P_{i-1}-h\,\mathsf M_i\,\tfrac12(\mathbf V_{i-1}+\mathbf V_i),\ \dots

whose Jacobian is banded (unknowns ordered segment by segment: bandwidth independent of
:math:`N`).  It is integrated by SUNDIALS IDAS (variable-order, variable-step BDF 1-5) through
``casadi.integrator`` with the sparse QR linear solver and a CasADi-exact sparse Jacobian: O(N)
work per step, no finite-difference Jacobian.

Solver choice (measured, case 6 over one period, rtol = 1e-7): IDAS on the banded DAE took
0.026 s at N = 50 and 0.25 s at N = 200; CVODES on the ODE form :math:`\dot y=A^{-1}f` (CasADi
MX linear solve inside the right-hand side, so a dense Jacobian) took 0.25 s and 3.3 s.
Linear solvers inside IDAS (per step, N = 50/200/800): ``qr`` 86/256/557 us, ``csparse``
81/313/813 us, ``lapacklu`` (dense) 1.4 ms/11 ms/0.66 s.  scipy's ``solve_ivp`` has no mass
matrix or DAE support, so its BDF/Radau would need the dense ODE form (the naive baseline of
``tests/benchmarks/test_bench_formulations.py``).  The consistent algebraic state and
:math:`\dot x(t_0)` are computed by one sparse linear solve (the algebraic equations are linear
in the algebraic unknowns), so IDAS' ``calc_ic`` is not used.

Cost of a solve and what is cached (case 6, N = 50, one period, rtol = 1e-7, 456 IDAS
steps).  A solve is: symbolic build of the DAE, consistent start, creation of the
``casadi.integrator`` (CasADi derives the DAE's symbolic Jacobian for IDAS: the largest fixed
cost), the IDAS run.  Per (variant, N, gamma, forcing) the build is cached, and in it the
integrators per (t0, output grid, tolerances, :math:`\dot x(t_0)`) and the consistent starts
per (x0, t0): a repeated solve of the same problem (a benchmark round, a sweep point solved
again) pays only the IDAS run; a new initial shape creates one integrator.  IDAS is
re-initialised on every call, so a reused integrator gives bit-identical results.  The
consistent start's :math:`J_z` comes from one symbolic forward sweep mapped over a column
colouring (:class:`_AlgJacobian`) instead of a symbolic Jacobian, and the residuals use
:math:`\mathsf M` in projection form and :math:`\mathbf e_n\cdot\mathsf M\mathbf W=
\mathbf e_n\cdot\mathbf W` (:meth:`_MethodABase._kinematics`; 3814 -> 3060 CasADi
instructions).  Measured old -> new (the previous version of this module imported side by
side, solves interleaved in one process, 2 shared cores), min / median of 18 warm and 6 cold
solves: warm 23.8 / 28.5 ms -> 11.8 / 12.9 ms, cold (``_BUILD_CACHE`` cleared: build,
start, integrator creation included) 35.9 / 43.1 ms -> 27.8 / 31.6 ms; against the naive
baseline in the same process (1.19 s min at rtol = 1e-7, 0.77 s at rtol = 1e-6): warm 50x ->
101x, cold 33x -> 43x at equal tolerance, warm 32x -> 65x, cold 22x -> 28x at equal accuracy
(the baseline at rtol = 1e-6 still meets the 1e-6 node-error target, with 7.6e-8).  Cold now:
DAE expression 2.7 ms, :class:`_AlgJacobian` 2.3 ms, consistent start 2.2 ms, integrator
creation 7.4 ms, IDAS run ~11 ms.  The projection form changes the residual's round-off only: X differs from the matrix form by
1.4e-13 on that run, by 2.5e-8 (method_a) and 2.8e-5 (method_a_printed, a different step
sequence) over 10 periods at rtol = 1e-6, where either's error against rtol = 1e-10 is
1.2e-5 / 4e-5.

Fixed-step mode (``dt=``)
-------------------------
``solve(..., dt=h)`` (no ``rtol``) integrates the same semi-discrete DAE by BDF2 with a
backward-Euler first step and uniform steps (:meth:`_MethodABase._solve_fixed`): per step one
nonlinear system :math:`F(y)=0` of the size of the DAE, :math:`y=(x,z)`, solved by Newton with
CasADi's exact sparse SX Jacobian and ``scipy.sparse.linalg.splu`` (factors reused across steps
while the chord iteration contracts), so O(N) work per step.  Why BDF2: it is L-stable (the
stiffness grows like :math:`N^4`, and the modes with :math:`\lambda\Delta t\gg1` must be damped,
not just bounded), a multistep method has no stage order and hence no order reduction from the
time-dependent boundary forcing :math:`\kappa_0(0,t),\kappa_0(1,t)` (2-stage Radau IIA / SDIRK
have stage order 2 / 1 and reduce on stiff parabolic problems), its algebraic variables are
second order as well (index 1, the constraints are enforced at every step), one system of the DAE's
size per step (Radau IIA: twice the size), and it is the time scheme of ``method_b_bdf2``, so the
two formulations compare at equal time discretisation.  Declared ``time_order = 2``.

Measured (``tests/verification/test_formulations.py``): curvature at t = 0.17 on the wave test,
N = 32, dt = 0.17/m, m = 100..3200: successive differences 1.34e-7, 3.34e-8, 8.32e-9, 2.08e-9,
5.18e-10, least-squares order 2.00 (``method_a_printed``: 2.00).  The positions converge more
slowly at these steps (x0(0.17) - x0(0.085): 1.54): the incompatible initial data start a fast
transient that a fixed step does not resolve, and through the nonlinear kinematics of eq.
``Xparam`` it leaves a dt-dependent rigid offset (case 6, N = 100: D over [5, 10] is second order,
5.0e-5 -> 1.3e-5 relative for dt = 2e-3 -> 1e-3, while D over [0, 10] carries the offset,
1.1e-2 -> 8.6e-3).  The adaptive path resolves the layer with tiny first steps.

Default: ``rtol`` (IDAS).  At equal accuracy it is much faster (case 6, 10 periods, same run:
N = 50, D to 3e-4 / 3e-5: BDF2 dt = 5e-3 4.8 s, IDAS rtol = 1e-6 0.14 s; re-measured with the
cached integrator, fastest of 3 warm rounds: 1.50 s and 0.033 s, 44x; N = 100: BDF2 dt =
1e-3 24 s for 1.3e-5 on [5, 10], IDAS rtol = 1e-8 0.78 s for 1.9e-6): variable order up to 5
beats order 2.

Two registered variants
-----------------------
``method_a_printed`` (:class:`MethodAPrinted`)
    Eqs. ``our_disc0``-``our_disc2`` as printed, with the readings listed in its docstring.
    First order in space.
``method_a`` (:class:`MethodA`)
    A consistent, second-order discretisation of eqs. ``ourform``/``ourform2`` with the
    force- and torque-free conditions of eq. ``BCs0`` (differences listed in its docstring).

Output (:class:`~rftbench.formulations.base.RawSolution`)
----------------------------------------------------------
``X`` the :math:`N+1` nodes :math:`\mathbf X_i=\mathbf X_0+h\sum_{k\le i}\mathbf e_t(\theta_k)`
(exactly inextensible); ``theta`` the :math:`N` segment angles; ``kappa`` at
``s_kappa`` :math:`=(0,s_1,\dots,s_{N-1},1)`: the interior values
:math:`\kappa_i=N(\theta_{i+1}-\theta_i)` at the nodes :math:`s_i` (second-order accurate
there) and, at the two ends, :math:`\kappa_0(0,t)`, :math:`\kappa_0(1,t)` — the values imposed by
the torque-free condition of eq. ``BCs0``.
"""
from __future__ import annotations

import math
import sys

import casadi as ca
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..model import Forcing, Shape
from .._util import InputError, NumericFunction, raise_if_interrupted
from .base import (Formulation, RawSolution, SolverFailure, Tuning, forcing_sx, lru_get,
                   register, run_idas, step_grid)

__all__ = ["MethodA", "MethodAPrinted", "forcing_sx", "dense_velocity_method_a"]


_BUILD_CACHE: dict = {}
_BUILD_CACHE_SIZE = 16


class _AlgJacobian:
    r"""``g(x, z, t) -> (alg, J_z)`` (``casadi.DM``; :math:`J_z=\partial g/\partial z`
    sparse), built without a symbolic Jacobian.

    One symbolic forward sweep (``casadi.jtimes``: :math:`J_z v`) mapped over the seeds of a
    column colouring of the sparsity of :math:`J_z` (structurally orthogonal columns share a
    seed), so one call gives every non-zero; the values are bit-identical to
    ``casadi.jacobian``'s, at a fraction of its symbolic cost (measured N = 50: 7 colours,
    ~2 ms against ~10 ms).
    """

    def __init__(self, x, z, t, alg):
        self.sparsity = ca.jacobian_sparsity(alg, z)
        colouring = self.sparsity.uni_coloring()        # (nz, colours): column -> its colour
        cols, colours = colouring.get_triplet()
        colour_of = np.empty(z.numel(), dtype=int)
        colour_of[np.asarray(cols)] = colours
        self.rows, cols = (np.asarray(a) for a in self.sparsity.get_triplet())  # non-zero order
        self.pick = colour_of[cols]
        hits = self.rows * colouring.size2() + self.pick  # no row meets two columns of a colour
        assert np.unique(hits).size == hits.size, "column colouring of J_z is not orthogonal"
        v = ca.SX.sym("v", z.numel())
        self.gmap = ca.Function("g", [x, z, t, v],
                                [alg, ca.jtimes(alg, z, v)]).map(colouring.size2())
        self.seeds = ca.DM(colouring, 1.0)

    def __call__(self, x, z, t):
        res, jv = self.gmap(x, z, t, self.seeds)       # jv[:, k] = J_z @ (seed of colour k)
        return res[:, 0], ca.DM(self.sparsity, np.asarray(jv)[self.rows, self.pick])


def _progress_bar(total: float, enabled: bool):
    if not enabled or not sys.stderr.isatty():
        return None
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        return None
    return tqdm(total=total, unit="t", leave=False, file=sys.stderr,
                bar_format="{l_bar}{bar}| t={n:.3g}/{total:.3g} [{elapsed}<{remaining}]")


class _MethodABase(Formulation):
    """Shared machinery: DAE construction, consistent initialisation, IDAS driver, the
    fixed-step BDF2 driver, output.

    Subclasses implement :meth:`_dae` (symbolic system) and :meth:`_initial_x`.

    Step modes: ``rtol=`` (default, IDAS variable order) or ``dt=`` (fixed-step BDF2 on the
    same semi-discrete DAE, :meth:`_solve_fixed`).  ``time_order`` is the order of the
    fixed-step scheme; the adaptive path controls its error by ``rtol``/``atol``.
    """

    step_modes = frozenset({"rtol", "dt"})
    default_mode = "rtol"
    time_order = 2.0
    #: Newton stopping tolerance of the fixed-step path (scaled step, see :meth:`_newton`)
    newton_tol = 1e-12
    #: Newton iterations per attempt of the fixed-step path
    max_newton = 10
    min_n = 4
    has_tension = False
    #: battery and report ladders: N = 8..128 is asymptotic for the space order (wave-test
    #: successive-difference slopes 2.0 from N = 8 on, measured); the BDF2 curvature is
    #: second order from dt = 0.17/100 on (slopes 2.01, 2.00, 2.00); the report's swimming
    #: and Table runs use the adaptive path (rtol_fine), so dt_fine/dt_swim serve the dt mode
    tuning = Tuning(ns=(16, 32, 64, 128, 256), ns_quick=(8, 16, 32, 64, 128),
                    dts=(0.17 / 100, 0.17 / 200, 0.17 / 400, 0.17 / 800, 0.17 / 1600),
                    rtols=(1e-5, 1e-6, 1e-7, 1e-8, 1e-9), rtol_fine=1e-9,
                    dt_fine=1e-3, dt_swim=1e-3)
    #: SUNDIALS solver behind casadi.integrator (measured fastest; see the report).
    integrator_plugin = "idas"
    linear_solver = "qr"
    #: chunks of the output grid per IDAS call when a progress bar is shown
    _progress_chunks = 20

    def __init__(self, n, params=None, forcing=None):
        super().__init__(n, params, forcing)
        self._built = None

    # ---- subclass hooks ---------------------------------------------------------------------
    def _dae(self):  # pragma: no cover - abstract
        raise NotImplementedError

    def _initial_x(self, shape: Shape) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def _idas_start(self, shape: Shape, t: float):
        """Consistent ``(x, z)`` of ``shape`` at ``t`` (:meth:`Formulation.step_matrix`)."""
        x = self._initial_x(shape)
        return x, self.consistent_z(x, t)[0]

    def _theta_from_state(self, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Segment angles ``(nt, N)`` from differential/algebraic states ``(nx, nt)``, ``(nz, nt)``."""
        return x[2:2 + self.n, :].T

    # ---- construction -----------------------------------------------------------------------
    def _build(self):
        r"""Symbolic DAE and its CasADi functions, cached per (variant, N, gamma, forcing).

        ``dae`` (handed to IDAS), ``f`` (:math:`\dot x`), ``g`` (algebraic residual and
        :math:`J_z`, :class:`_AlgJacobian`).  The build also caches the integrators and
        consistent starts made on it (:meth:`_integrator`, :meth:`consistent_z`)."""
        if self._built is None:
            try:
                key = (type(self).__name__, self.n, self.params.gamma, self.forcing)
                hash(key)
            except TypeError:  # pragma: no cover - unhashable custom forcing
                key = None
            if key is None:
                self._built = self._new_build()
            else:
                self._built = lru_get(_BUILD_CACHE, key, self._new_build, _BUILD_CACHE_SIZE)
        return self._built

    def _new_build(self) -> dict:
        """Uncached :meth:`_build`."""
        x, z, t, ode, alg = self._dae()
        ins = {"t": t, "x": x, "z": z, "p": ca.SX.sym("p", 0), "u": ca.SX.sym("u", 0)}
        outs = {"ode": ode, "alg": alg, "quad": ca.SX(0, 1), "zero": ca.SX(0, 1)}
        dae = ca.Function("method_a_dae", [ins[k] for k in ca.dyn_in()],
                          [outs[k] for k in ca.dyn_out()], ca.dyn_in(), ca.dyn_out())
        return {"dae": dae, "f": ca.Function("f", [x, z, t], [ode]),
                "g": _AlgJacobian(x, z, t, alg), "nx": x.numel(), "nz": z.numel()}

    def consistent_z(self, x0: np.ndarray, t0: float) -> tuple[np.ndarray, np.ndarray]:
        r"""Algebraic state and :math:`\dot x` consistent with ``x0`` at ``t0``.

        Newton on :math:`g(x_0,z,t_0)=0` with the exact sparse Jacobian :math:`J_z` (sparse LU).
        For ``method_a`` the algebraic equations are affine in ``z``, so one step is exact; for
        ``method_a_printed`` :math:`\theta_N` is algebraic and enters nonlinearly.  Stops on the
        size of the Newton step.  Then :math:`\dot x_0=f(x_0,z_0,t_0)`.  Cached with the
        build per ``(x0, t0)`` (a repeated solve from the same shape skips it).
        """
        b = self._build()
        x0 = np.asarray(x0, dtype=float)
        z0, xdot0 = lru_get(b.setdefault("starts", {}), (x0.tobytes(), float(t0)),
                             lambda: self._consistent_z(b, x0, t0))
        return z0.copy(), xdot0.copy()

    def _consistent_z(self, b, x0, t0):
        """Uncached :meth:`consistent_z` on the build ``b``."""
        nz = b["nz"]
        z0 = np.zeros(nz)
        for _ in range(30):
            g0, J = b["g"](x0, z0, t0)
            rows, cols = J.sparsity().get_triplet()
            Js = sp.csc_matrix((np.asarray(J.nonzeros()).ravel(), (rows, cols)), shape=(nz, nz))
            dz = spla.spsolve(Js, -np.asarray(g0).ravel())
            if not np.all(np.isfinite(dz)):
                raise SolverFailure("consistent initialisation failed (singular algebraic "
                                    "Jacobian)")
            z0 = z0 + dz
            # stop on the Newton step, not on the residual (residual rows carry factors N^2
            # and stall at round-off).  The step's round-off floor grows like N^2 eps |z|;
            # Newton converges quadratically, so the error left after a step of that size
            # is ~ its square.
            if np.max(np.abs(dz)) <= 1e-12 * self.n**2 * max(1.0, np.max(np.abs(z0))):
                break
        else:
            raise SolverFailure("consistent initialisation: Newton did not converge")
        xdot0 = np.asarray(b["f"](x0, z0, t0)).ravel()
        return z0, xdot0

    def _integrator(self, t0, grid, rtol, atol, xdot0, dt, cache=True):
        r"""IDAS ``casadi.integrator`` from ``t0`` to the output times ``grid``.

        Created once per (build, ``t0``, ``grid``, tolerances, :math:`\dot x(t_0)`, ``dt``)
        and reused: the initial state enters at call time (``x0``, ``z0``), but
        :math:`\dot x(t_0)` is a creation option (``init_xdot``), so a repeated solve of the
        same problem reuses the integrator while a new initial shape creates one.  Creation
        is the costly part (CasADi builds the DAE's symbolic Jacobian, measured 7-13 ms at
        N = 50); every call re-initialises IDAS (``IDAReInit``), so a reused integrator
        gives bit-identical results.  ``cache=False`` (the chunks of a run split for a progress
        bar: each starts from a new state) creates one without keeping it.
        """
        b = self._build()
        grid = tuple(float(g) for g in grid)
        xdot0 = np.asarray(xdot0, dtype=float)
        if not cache:
            return self._new_integrator(b, t0, grid, rtol, atol, xdot0, dt)
        key = (float(t0), grid, float(rtol), float(atol), xdot0.tobytes(),
               None if dt is None else float(dt), self.integrator_plugin, self.linear_solver)
        return lru_get(b.setdefault("integrators", {}), key,
                        lambda: self._new_integrator(b, t0, grid, rtol, atol, xdot0, dt))

    def _new_integrator(self, b, t0, grid, rtol, atol, xdot0, dt):
        """A fresh IDAS integrator (uncached :meth:`_integrator`)."""
        # Algebraic unknowns (rates, node velocities, running integrals) are determined by a
        # system whose condition grows like N^4: their round-off (~1e-16 N^4 |z|) must not
        # enter the Newton convergence test, or IDAS stalls at tight tolerances (measured:
        # rtol = 1e-10, N = 256 -> 617 convergence failures).  Their absolute tolerance is
        # scaled by N^2; they are excluded from the local error test (index-1 DAE).
        atol_z = atol * float(self.n) ** 2
        opts = {"linear_solver": self.linear_solver, "reltol": rtol,
                "abstolv": [atol] * b["nx"] + [atol_z] * b["nz"],
                "calc_ic": False, "init_xdot": list(xdot0), "max_num_steps": 200000,
                "print_stats": False, "suppress_algebraic": True}
        if dt is not None:
            opts["step0"] = float(dt)
        return ca.integrator("method_a", self.integrator_plugin, b["dae"], float(t0),
                             list(grid), opts)

    # ---- solve -------------------------------------------------------------------------------
    def _solve_impl(self, shape, t0, t_end, t_eval, dt, rtol, atol, progress):
        if rtol is None:
            return self._solve_fixed(shape, t0, t_end, t_eval, dt, progress)
        b = self._build()
        if atol is None:
            atol = rtol  # the state (X0, theta) is O(1)
        x = self._initial_x(shape)
        z, xdot = self.consistent_z(x, t0)
        out_x = []
        out_z = []
        times = list(t_eval)
        k = 0
        if times and abs(times[0] - t0) <= 1e-14 * max(1.0, abs(t0)):
            out_x.append(x.copy())
            out_z.append(z.copy())
            k = 1
        rest = np.asarray(times[k:], dtype=float)
        bar = _progress_bar(t_end - t0, progress)
        # a progress bar splits long runs into chunks (each restarts IDAS at order 1, ~+50%
        # steps: measured 817 -> 1236 on case 6, N = 32, t = 2); short runs stay one call.
        chunks = np.array_split(rest, min(self._progress_chunks, rest.size)) if (
            bar is not None and rest.size >= 200) else [rest]
        tcur = t0
        try:
            for chunk in chunks:
                if chunk.size == 0:
                    continue
                F = self._integrator(tcur, chunk, rtol, atol, xdot, dt, cache=len(chunks) == 1)
                res = run_idas(F, self.counters, tcur,
                               lambda: self._raw(np.asarray(times[:len(out_x)]), out_x, out_z),
                               x0=x, z0=z)
                xs = np.asarray(res["xf"]).reshape(b["nx"], -1)
                zs = np.asarray(res["zf"]).reshape(b["nz"], -1)
                for j in range(xs.shape[1]):
                    out_x.append(xs[:, j])
                    out_z.append(zs[:, j])
                x, z = xs[:, -1].copy(), zs[:, -1].copy()
                tcur = float(chunk[-1])
                xdot = np.asarray(b["f"](x, z, tcur)).ravel()
                if not np.all(np.isfinite(x)):
                    err = SolverFailure(f"non-finite state at t={tcur:.6g}")
                    err.partial = self._raw(np.asarray(times[:len(out_x)]), out_x, out_z)
                    raise err
                if bar is not None:
                    bar.update(float(chunk[-1]) - t0 - bar.n)
        finally:
            if bar is not None:
                bar.close()
        return self._raw(np.asarray(t_eval, dtype=float), out_x, out_z)

    # ---- fixed-step path ------------------------------------------------------------------------
    def _step_functions(self):
        r"""Residual and sparse Jacobian of one implicit step, cached with the DAE build.

        With :math:`y=(x,z)`, history vector :math:`b` and coefficient :math:`c`,

        .. math:: F(y;b,t,c)=\begin{pmatrix}x-b-c\,f(x,z,t)\\ g(x,z,t)\end{pmatrix},

        backward Euler for :math:`b=x_n`, :math:`c=\Delta t` and BDF2 for
        :math:`b=(4x_n-x_{n-1})/3`, :math:`c=2\Delta t/3`.  :math:`\partial F/\partial y` is
        CasADi's exact SX Jacobian (banded like the DAE's: O(N) non-zeros).
        """
        b = self._build()
        if "step_res" not in b:
            x, z, t, ode, alg = self._dae()
            y = ca.vertcat(x, z)
            hist = ca.SX.sym("b", x.numel())
            c = ca.SX.sym("c")
            F = ca.vertcat(x - hist - c * ode, alg)
            J = ca.jacobian(F, y)
            # evaluated into numpy buffers (no DM per call: the per-step cost of short steps)
            b["step_res"] = NumericFunction(ca.Function("step_res", [y, hist, t, c], [F]))
            b["step_jac"] = NumericFunction(ca.Function("step_jac", [y, hist, t, c], [J]))
        return b

    def _newton(self, y, hist, t, c, lu):
        r"""Solve :math:`F(y;b,t,c)=0` for one step from the predictor ``y``.

        Newton with the exact sparse Jacobian, factorised by ``scipy.sparse.linalg.splu``; the
        factors ``lu = [factor, c]`` are kept across steps (chord iteration) and refreshed at
        the current iterate whenever the contraction :math:`\rho=\|\delta_{k}\|/\|\delta_{k-1}\|`
        exceeds 1/4 or is too slow to converge within the iterations left, ``c`` changes or an
        iterate is non-finite (so steps inside an initial layer run as full Newton, smooth
        stretches reuse one factorisation over many steps).
        Stopping test on the Newton step: :math:`|\delta x_i|\le` ``newton_tol``
        :math:`(1+|x_i|)` and :math:`|\delta z_i|\le\max(` ``newton_tol`` :math:`N^2,\,
        \epsilon N^4)(1+|z_i|)` (the algebraic unknowns carry round-off growing like the
        :math:`N^4` conditioning; measured far below this bound at N = 32).  ``atol`` is not used.  ``max_newton`` iterations without convergence, or a
        non-finite step with fresh factors, raise :class:`SolverFailure`.
        """
        b = self._build()
        nx, n = b["nx"], self.n
        tol_z = max(self.newton_tol * n**2, np.finfo(float).eps * float(n) ** 4)
        scale = np.concatenate([np.full(nx, self.newton_tol), np.full(b["nz"], tol_z)])
        cnt = self.counters
        yk, prev = y.copy(), math.inf
        refresh = lu[0] is None or lu[1] != c
        for it in range(self.max_newton):
            if refresh:
                Jk = b["step_jac"](yk, hist, t, c)[0]
                cnt.jac_evals += 1
                try:
                    lu[0] = spla.splu(Jk)
                except RuntimeError as exc:     # exactly singular
                    raise SolverFailure(f"{self.name}: singular step Jacobian at "
                                        f"t={t:.6g}: {exc}") from None
                lu[1] = c
                cnt.lu_factorizations += 1
                prev = math.inf
            F = b["step_res"](yk, hist, t, c)[0].ravel()
            cnt.rhs_evals += 1
            dy = lu[0].solve(-F)
            cnt.newton_iterations += 1
            if not np.all(np.isfinite(dy)):
                if refresh:
                    break
                refresh = True
                continue
            yk += dy
            err = float(np.max(np.abs(dy) / (scale * (1.0 + np.abs(yk)))))
            if err <= 1.0:
                return yk
            rate = err / prev
            refresh = rate > 0.25 or err * rate ** (self.max_newton - it - 1) > 1.0
            prev = err
        raise SolverFailure(f"{self.name}: Newton did not converge at t={t:.6g} (fixed step, "
                            f"{self.max_newton} iterations, tol {self.newton_tol:g})")

    def _solve_fixed(self, shape, t0, t_end, t_eval, dt, progress):
        r"""Fixed-step BDF2 (first step backward Euler) on the semi-discrete DAE.

        The steps are uniform, :math:`\Delta t_{\rm eff}\le` ``dt``, chosen by
        :func:`~rftbench.formulations.base.step_grid` so that a uniform commensurate
        ``t_eval`` is hit exactly; other output times are the quadratic interpolant through
        the last three step values (linear within the first step): O(dt^3) and O(dt^2), not
        below the scheme's order.  Index-1 semi-explicit DAE: the algebraic equations are
        enforced at every step, so :math:`z` is second order as well.
        """
        b = self._step_functions()
        nx = b["nx"]
        nsteps, h = step_grid(t0, t_end, t_eval, dt)
        x = self._initial_x(shape)
        z, _ = self.consistent_z(x, t0)
        y_prev, y = None, np.concatenate([x, z])
        out = []
        times = np.asarray(t_eval, dtype=float)
        k = 0
        tiny = 1e-9 * h
        while k < times.size and times[k] <= t0 + tiny:
            out.append(y.copy())
            k += 1
        lu = [None, None]
        bar = _progress_bar(t_end - t0, progress)
        every = max(1, nsteps // 100)
        try:
            for i in range(1, nsteps + 1):
                raise_if_interrupted()        # CasADi calls swallow Ctrl-C: check every step
                t_new = t0 + i * h
                if y_prev is None:            # backward Euler start, constant predictor
                    hist, c = y[:nx], h       # (an explicit-Euler one overshoots: stiff)
                    guess = y.copy()
                else:                         # BDF2, linear-extrapolation predictor
                    hist, c = (4.0 * y[:nx] - y_prev[:nx]) / 3.0, 2.0 * h / 3.0
                    guess = 2.0 * y - y_prev
                try:
                    y_new = self._newton(guess, hist, t_new, c, lu)
                except SolverFailure as exc:
                    exc.partial = self._raw(times[:len(out)], *_split(out, nx))
                    raise
                self.counters.steps += 1
                if not np.all(np.isfinite(y_new)):
                    err = SolverFailure(f"non-finite state at t={t_new:.6g}")
                    err.partial = self._raw(times[:len(out)], *_split(out, nx))
                    raise err
                while k < times.size and times[k] <= t_new + tiny:
                    out.append(_interpolate(times[k], t_new, h, y_new, y, y_prev))
                    k += 1
                y_prev, y = y, y_new
                if bar is not None and i % every == 0:
                    bar.update(t_new - t0 - bar.n)
        finally:
            if bar is not None:
                bar.close()
        return self._raw(times, *_split(out, nx))

    def _raw(self, t, xs, zs) -> RawSolution:
        n = self.n
        if len(xs) == 0:
            return RawSolution(np.zeros(0), np.zeros((0, n + 1, 2)), np.zeros((0, n + 1)),
                               np.linspace(0.0, 1.0, n + 1), np.zeros((0, n)))
        X = np.stack(xs, axis=1)
        Z = np.stack(zs, axis=1)
        t = np.asarray(t, dtype=float)[: X.shape[1]]
        theta = self._theta_from_state(X, Z)                       # (nt, N)
        h = 1.0 / n
        pos = np.zeros((theta.shape[0], n + 1, 2))
        pos[:, 0, 0] = X[0]
        pos[:, 0, 1] = X[1]
        pos[:, 1:, 0] = X[0][:, None] + h * np.cumsum(np.cos(theta), axis=1)
        pos[:, 1:, 1] = X[1][:, None] + h * np.cumsum(np.sin(theta), axis=1)
        kap = np.empty((theta.shape[0], n + 1))
        kap[:, 1:-1] = n * np.diff(theta, axis=1)
        kap[:, 0] = self.forcing.kappa0(0.0, t)
        kap[:, -1] = self.forcing.kappa0(1.0, t)
        return RawSolution(t, pos, kap, np.linspace(0.0, 1.0, n + 1), theta)

    # ---- helpers shared by both variants -------------------------------------------------------
    def _kinematics(self, th, om, V0, Vx, Vy):
        r"""Residual pieces shared by both variants, per segment :math:`i=1..N` (SX columns).

        Returns :math:`\cos\theta_i`, :math:`\sin\theta_i`, the previous node velocities
        :math:`\mathbf V_{i-1}` (x, y), the node-velocity residuals
        :math:`\mathbf V_i-\mathbf V_{i-1}-h\,\omega_i\mathbf e_{n,i}` (eq. ``Xparam``
        differentiated) and :math:`h\,\mathsf M_i\tfrac12(\mathbf V_{i-1}+\mathbf V_i)`.
        :math:`\mathsf M\mathbf S=\mathbf S-\tfrac{\gamma}{1+\gamma}(\mathbf e_t\cdot
        \mathbf S)\mathbf e_t` (eq. ``h_solve``) in projection form: fewer operations than
        the 2x2 matrix (the DAE, 3814 -> 3060 CasADi instructions at N = 50, and with it each
        residual evaluation and IDAS' symbolic Jacobian, are ~20% cheaper).
        """
        h = 1.0 / self.n
        g = self.params.gamma / (1.0 + self.params.gamma)
        c, s = ca.cos(th), ca.sin(th)
        Vxp = ca.vertcat(V0[0], Vx[:-1])
        Vyp = ca.vertcat(V0[1], Vy[:-1])
        Sx, Sy = Vxp + Vx, Vyp + Vy
        gd = g * (c * Sx + s * Sy)
        hom = h * om
        rV = (Vx - Vxp + hom * s, Vy - Vyp - hom * c)
        hMV = (0.5 * h * (Sx - gd * c), 0.5 * h * (Sy - gd * s))
        return c, s, (Vxp, Vyp), rV, hMV


@register
class MethodA(_MethodABase):
    r"""Method (a), consistent second-order discretisation of eqs. ``ourform``/``ourform2``.

    Unknowns: :math:`x_0,y_0,\theta_1,\dots,\theta_N` (all :math:`N` segment angles evolve).
    With :math:`h=1/N`, :math:`\mathbf e_{n,i}=(-\sin\theta_i,\cos\theta_i)`,
    :math:`\mathsf M_i=\mathsf M(\theta_i)`, node curvatures
    :math:`\kappa_i=N(\theta_{i+1}-\theta_i)` for :math:`i=1..N-1` and the torque-free closure
    :math:`\kappa_0:=\kappa_0(0,t)`, :math:`\kappa_N:=\kappa_0(1,t)` (eq. ``BCs0``):

    .. math::

        \mathbf V_0=\dot{\mathbf X}_0,\qquad
        \mathbf V_i=\mathbf V_{i-1}+h\,\dot\theta_i\,\mathbf e_{n,i}
        \quad\text{(exact node velocities of the polygon, eq. ``Xparam``)},

        \mathbf G_{j-1/2}=h\sum_{i<j}\mathsf M_i\tfrac{\mathbf V_{i-1}+\mathbf V_i}{2}
            +\tfrac h2\,\mathsf M_j\tfrac{3\mathbf V_{j-1}+\mathbf V_j}{4}
        \quad\text{(}\textstyle\int_0^{s_{j-1/2}}\mathsf M\mathbf V\,ds\text{ on the polygon)},

        \mathbf e_{n,j}\cdot\mathbf G_{j-1/2} = -N(\kappa_j-\kappa_{j-1})
            +(\kappa_0)_s(s_{j-1/2},t),\quad j=1,\dots,N \quad\text{(eq. ``ourform``)},

        h\sum_{i=1}^{N}\mathsf M_i\tfrac{\mathbf V_{i-1}+\mathbf V_i}{2}=0
        \quad\text{(eq. ``ourform2``)}.

    That is :math:`N+2` equations for :math:`\dot x_0,\dot y_0,\dot\theta_1..\dot\theta_N`.
    Initial data: :math:`\theta_j(0)=\theta_{\rm in}(s_{j-1/2})`.

    Differences from the printed scheme (``method_a_printed``), by equation label:

    * ``our_disc1``: the integral is taken to the point where the equation is enforced,
      :math:`s_{j-1/2}` (half of segment :math:`j`), not to :math:`s_j`
      (:math:`\sum_{i=1}^{j}`); the printed choice is an O(h) inconsistency.
    * midpoint velocity (below ``our_disc2``): the printed
      :math:`\dot{\mathbf X}_{i-1/2}=\dot{\mathbf X}_0+\frac{1}{2N}\mathbf e_{n,i}\dot\theta_i
      +\frac1N\sum_{k\le i}\mathbf e_{n,k}\dot\theta_k` counts segment :math:`i` one and a half
      times; the derivative of eq. ``Xparam`` has :math:`\sum_{k<i}`; here the polygon's exact
      velocity (linear on each segment) is integrated exactly against the constant
      :math:`\mathsf M_i`.
    * ``thetass_approx``/``our_disc1_1``/``our_disc0``: no special end rows.  Every segment,
      including 1 and :math:`N`, uses :math:`\theta_{ss}(s_{j-1/2})\approx N(\kappa_j-\kappa_{j-1})`
      with the exact torque-free end curvatures; the printed end formulas approximate
      :math:`2\theta_{ss}` (a vertex-centred Neumann formula applied to cell-centred angles),
      the first row drops :math:`(\kappa_0)_s`, and :math:`\kappa_{0}` is evaluated off the end.
      :math:`\theta_N` is a dynamic unknown like the others (``our_disc0`` is not used: the
      force condition at :math:`s=1` follows from ``ourform`` and ``ourform2``).
    * ``our_disc2``: the force balance integrates over all :math:`N` segments.

    Orders: second order in space for the positions (local truncation :math:`O(h^2)` in the
    interior and :math:`O(h)` in the two end cells, which costs no order for this fourth-order
    parabolic problem); measured by ``tests/verification/test_formulations.py``.  In time:
    IDAS variable-order BDF, error controlled by ``rtol``/``atol`` (default), or fixed-step
    BDF2 (``dt=``, second order; module notes).
    """

    name = "method_a"
    description = ("Method (a), consistent 2nd-order tangent-angle tension-free scheme; "
                   "banded DAE, IDAS variable-order BDF (rtol) or fixed-step BDF2 (dt)")
    paper_ref = "sec:numerics; Xparam, ourform, ourform2, BCs0 (consistent variant of our_disc0-our_disc2)"
    space_order = 2.0

    def _initial_x(self, shape):
        n = self.n
        mid = (np.arange(n) + 0.5) / n
        return np.concatenate([np.asarray(shape.X0, float), shape.theta(mid)])

    def _dae(self):
        n, h = self.n, 1.0 / self.n
        t = ca.SX.sym("t")
        X0 = ca.SX.sym("X0", 2)
        th = ca.SX.sym("th", n)
        V0 = ca.SX.sym("V0", 2)
        Zs = ca.SX.sym("Z", 5, n)           # rows: omega, Vx, Vy, Px, Py (segment-major)
        om, Vx, Vy, Px, Py = (Zs[r, :].T for r in range(5))
        c, s, (Vxp, Vyp), (rV_x, rV_y), (mvx, mvy) = self._kinematics(th, om, V0, Vx, Vy)
        Pxp = ca.vertcat(0, Px[:-1])         # P_{i-1}, P_0 = 0
        Pyp = ca.vertcat(0, Py[:-1])
        kap = ca.vertcat(forcing_sx(self.forcing, 0.0, t), n * (th[1:] - th[:-1]),
                         forcing_sx(self.forcing, 1.0, t))
        k0s = forcing_sx(self.forcing, (np.arange(n) + 0.5) * h, t, deriv=1)
        rP_x = Px - Pxp - mvx
        rP_y = Py - Pyp - mvy
        # e_n . G_{j-1/2} with G_{j-1/2} = P_{j-1} + (h/2) M_j W_j, W_j = (3 V_{j-1} + V_j)/4:
        # e_n . M W = e_n . W (M symmetric, M e_n = e_n)
        enW = 0.25 * (3 * (c * Vyp - s * Vxp) + (c * Vy - s * Vx))
        rE = (c * Pyp - s * Pxp) + 0.5 * h * enW + n * (kap[1:] - kap[:-1]) - k0s
        R = ca.horzcat(rE, rV_x, rV_y, rP_x, rP_y).T   # 5 x n, segment-major like Zs
        alg = ca.vertcat(ca.vec(R), Px[-1], Py[-1])
        z = ca.vertcat(V0, ca.vec(Zs))
        x = ca.vertcat(X0, th)
        ode = ca.vertcat(V0, om)
        return x, z, t, ode, alg


@register
class MethodAPrinted(_MethodABase):
    r"""Method (a) as printed: eqs. ``thetass_approx``, ``our_disc0``, ``our_disc1``,
    ``our_disc1_1``, ``our_disc2`` and the printed midpoint velocity.

    Readings (the most literal well-defined one wherever the print is ambiguous):

    1. Index :math:`j` of :math:`\kappa_{0,j}` and :math:`(\kappa_0)_{s,j}` (eqs.
       ``thetass_approx``, ``our_disc0``, ``our_disc1``, ``our_disc1_1``): the point where
       equation :math:`j` is enforced, the midpoint :math:`s_{j-1/2}` of segment :math:`j`
       (where :math:`\theta_j` lives; the text: "enforced at the midpoint of each segment").
       Hence :math:`\kappa_{0,1}=\kappa_0(s_{1/2})`, :math:`\kappa_{0,N}=\kappa_0(s_{N-1/2})`
       (not the end values).
    2. ``our_disc1`` (:math:`j=2..N-1`) and ``our_disc1_1`` (:math:`j=1`) exactly as printed:
       :math:`\frac1N\mathbf e_{n,j}\cdot\sum_{i=1}^{j}\mathsf M_i\dot{\mathbf X}_{i-1/2}
       =-N^2(\theta_{j-1}-2\theta_j+\theta_{j+1})+(\kappa_0)_{s,j}`, and the first row
       :math:`\frac1N\mathbf e_{n,1}\cdot\mathsf M_1\dot{\mathbf X}_{1/2}=-N^2(2\theta_2-2\theta_1)
       +2N\kappa_{0,1}` (no :math:`(\kappa_0)_s` term, as printed).
    3. The midpoint velocity: the printed formula
       :math:`\dot{\mathbf X}_{i-1/2}=\dot{\mathbf X}_0+\frac{1}{2N}\mathbf e_{n,i}\dot\theta_i
       +\frac1N\sum_{k=1}^{i}\mathbf e_{n,k}\dot\theta_k` is **not** well-defined as a
       scheme: it has a near-kernel — on a straight fibre, node velocities decaying like
       :math:`3^{-i}` with :math:`\dot\theta_i=-\tfrac{2N}{3}\,\mathbf e_{n,i}\cdot\mathbf V_{i-1}`
       make every printed midpoint velocity vanish, so ``our_disc1``-``our_disc2`` all have a
       zero left-hand side; the velocity matrix then has a singular value decaying
       geometrically in N (measured 1e-7 at N = 8, 1e-13 at N = 16, against 2e-3 and 4e-4 for
       the next one) and IDAS cannot take a first step (corrector failures at t = 0).  We
       use the derivative of eq. ``Xparam``, :math:`\sum_{k<i}` (i.e. :math:`\tfrac12(\mathbf V_{i-1}+\mathbf V_i)`,
       the text's "evolution of each segment midpoint").
    4. ``our_disc2``: summed over :math:`i=1..N` (the full filament, as in eq. ``ourform2``
       and "enforced at :math:`X_{N-1/2}`"), **not** the printed :math:`i=1..N-1`.  With the
       printed upper limit the two force rows and row :math:`j=N-1` of ``our_disc1`` share
       the vector :math:`\sum_{i\le N-1}\mathsf M_i\dot{\mathbf X}_{i-1/2}`, so the velocity
       system is singular (the normal component is constrained twice and
       :math:`\dot\theta_N` appears nowhere): not well-defined (smallest singular value
       4e-17 at N = 8; ``test_printed_force_balance_upper_limit_is_singular``).
    5. ``our_disc0`` is an algebraic equation for :math:`\theta_N` at all times, including
       :math:`t=0` (:math:`\theta_N(0)` is overwritten, e.g. the last segment of the
       semicircle is straightened); its time derivative gives :math:`\dot\theta_N` in the
       velocity of segment :math:`N` (exact :math:`\partial_t\kappa_0`).

    The system is :math:`N+2` equations (``our_disc1``: :math:`N-2`, ``our_disc1_1``: 1,
    ``our_disc2``: 2, ``our_disc0``: 1) for :math:`x_0,y_0,\theta_1..\theta_N`, as in the text.
    Declared first order in space (the paper's Figs. ``fig:comparison1``, ``fig:comparison3``
    report O(N^-1)); the O(h) defects are readings 1-2 (integral to :math:`s_j` instead of
    :math:`s_{j-1/2}`, forcing off the ends) and the end formulas of ``thetass_approx``.
    Measured: order 1.07 (semicircle), 1.02 (wave); for a forcing that vanishes with its
    derivative at the ends, from a compatible start, it converges at second order (1.93).
    """

    name = "method_a_printed"
    description = ("Method (a) as printed (our_disc0-our_disc2, literal readings); "
                   "banded DAE, IDAS variable-order BDF (rtol) or fixed-step BDF2 (dt)")
    paper_ref = "sec:numerics; thetass_approx, our_disc0, our_disc1, our_disc1_1, our_disc2"
    space_order = 1.0

    def _initial_x(self, shape):
        n = self.n
        mid = (np.arange(n - 1) + 0.5) / n
        return np.concatenate([np.asarray(shape.X0, float), shape.theta(mid)])

    def _theta_from_state(self, x, z):
        return np.concatenate([x[2:2 + self.n - 1, :], z[0:1, :]], axis=0).T

    def _dae(self):
        n, h = self.n, 1.0 / self.n
        t = ca.SX.sym("t")
        X0 = ca.SX.sym("X0", 2)
        thi = ca.SX.sym("th", n - 1)         # theta_1..theta_{N-1}: differential
        thN = ca.SX.sym("thN")               # theta_N: algebraic (our_disc0)
        V0 = ca.SX.sym("V0", 2)
        Zs = ca.SX.sym("Z", 5, n)            # omega_i, V_i (node i), Q_i (running sum) per segment
        om, Vx, Vy, Qx, Qy = (Zs[r, :].T for r in range(5))
        th = ca.vertcat(thi, thN)
        # midpoint velocity = derivative of eq. Xparam, (V_{i-1} + V_i)/2 (reading 3)
        c, s, _, (rV_x, rV_y), (mvx, mvy) = self._kinematics(th, om, V0, Vx, Vy)
        Qxp = ca.vertcat(0, Qx[:-1])
        Qyp = ca.vertcat(0, Qy[:-1])
        mid = (np.arange(n) + 0.5) * h
        k0m = forcing_sx(self.forcing, mid, t)
        k0sm = forcing_sx(self.forcing, mid, t, deriv=1)
        k0N_t = forcing_sx(self.forcing, mid[-1], t, t_deriv=1)
        k0sN_t = forcing_sx(self.forcing, mid[-1], t, deriv=1, t_deriv=1)
        rQ_x = Qx - Qxp - mvx
        rQ_y = Qy - Qyp - mvy
        lhs = c * Qy - s * Qx                # e_n,j . (1/N) sum_{i<=j} M_i Xdot_{i-1/2}
        rows = [lhs[0] + n * n * (2 * th[1] - 2 * th[0]) - 2 * n * k0m[0]]           # our_disc1_1
        if n > 2:
            j = slice(1, n - 1)
            rows.append(lhs[j] + n * n * (th[0:n - 2] - 2 * th[j] + th[2:n]) - k0sm[j])  # our_disc1
        rE = ca.vertcat(*rows)                                                        # N-1 rows
        # our_disc0 and its time derivative (gives omega_N)
        r0 = thN - th[n - 2] - k0m[n - 1] / n + k0sm[n - 1] / (2 * n * n)
        r0dot = om[n - 1] - om[n - 2] - k0N_t / n + k0sN_t / (2 * n * n)
        rEfull = ca.vertcat(rE, r0dot)
        R = ca.horzcat(rEfull, rV_x, rV_y, rQ_x, rQ_y).T
        alg = ca.vertcat(r0, ca.vec(R), Qx[-1], Qy[-1])                               # our_disc2
        z = ca.vertcat(thN, V0, ca.vec(Zs))
        x = ca.vertcat(X0, thi)
        ode = ca.vertcat(V0, om[: n - 1])
        return x, z, t, ode, alg


def _split(ys, nx):
    """Lists of differential and algebraic parts of the stacked states ``ys``."""
    return [y[:nx] for y in ys], [y[nx:] for y in ys]


def _interpolate(t, t_new, h, y_new, y, y_prev):
    """Value at ``t`` in ``(t_new - h, t_new]``: the step value when ``t`` is on the grid, else
    the Lagrange interpolant through ``y_prev, y, y_new`` (linear if ``y_prev`` is None)."""
    u = (t - t_new) / h                       # in (-1, 0]
    if abs(u) <= 1e-9:
        return y_new.copy()
    if y_prev is None:
        return (1.0 + u) * y_new - u * y
    return (0.5 * (u + 1.0) * (u + 2.0) * y_new - u * (u + 2.0) * y
            + 0.5 * u * (u + 1.0) * y_prev)


# --------------------------------------------------------------------------------------------
# dense reference assembly (naive baseline and cross-check; O(N^3) per solve)
# --------------------------------------------------------------------------------------------
def dense_velocity_method_a(theta: np.ndarray, t: float, forcing: Forcing, gamma: float):
    r"""Solve the ``method_a`` velocity system :math:`A(\theta)\dot y=f(\theta,t)` densely.

    Returns :math:`\dot y=(\dot x_0,\dot y_0,\dot\theta_1..\dot\theta_N)`.  Assembles the
    :math:`(N+2)\times(N+2)` matrix with the cumulative sums written out (no auxiliary
    unknowns) and calls ``numpy.linalg.solve``; used by the naive baseline benchmark and to
    cross-check the banded DAE.
    """
    theta = np.asarray(theta, dtype=float)
    n = theta.size
    h = 1.0 / n
    g = gamma / (1.0 + gamma)
    c, s = np.cos(theta), np.sin(theta)
    M = np.empty((n, 2, 2))
    M[:, 0, 0] = 1 - g * c * c
    M[:, 0, 1] = M[:, 1, 0] = -g * c * s
    M[:, 1, 1] = 1 - g * s * s
    en = np.stack([-s, c], axis=1)
    # node velocities V_i = L_i @ u, u = (u0x, u0y, omega_1..omega_N);  L: (N+1, 2, N+2)
    L = np.zeros((n + 1, 2, n + 2))
    L[:, 0, 0] = 1.0
    L[:, 1, 1] = 1.0
    for i in range(1, n + 1):
        L[i] = L[i - 1]
        L[i, :, 1 + i] += h * en[i - 1]
    Vm = 0.5 * (L[:-1] + L[1:])
    W = 0.25 * (3 * L[:-1] + L[1:])
    seg = h * np.einsum("iab,ibk->iak", M, Vm)                   # full-segment integrals
    P = np.concatenate([np.zeros((1, 2, n + 2)), np.cumsum(seg, axis=0)], axis=0)
    Gh = P[:-1] + 0.5 * h * np.einsum("iab,ibk->iak", M, W)
    A = np.zeros((n + 2, n + 2))
    A[:n] = np.einsum("ia,iak->ik", en, Gh)
    A[n:] = P[-1]
    kap = np.concatenate([[forcing.kappa0(0.0, t)], n * np.diff(theta), [forcing.kappa0(1.0, t)]])
    rhs = np.zeros(n + 2)
    rhs[:n] = -n * np.diff(kap) + forcing.kappa0((np.arange(n) + 0.5) * h, t, 1)
    return np.linalg.solve(A, rhs)
