r"""The Moreau formulation: torque balance of the filament's tail (eqs. ``cross_ID``,
``ID_result``, ``moreau``, ``Fbalance0``), tension-free.

Continuous form
---------------
With :math:`\mathbf F=\mathbf X_{sss}-\tau\mathbf X_s-(\kappa_0)_s\mathbf e_n` (so that
:math:`\partial_t\mathbf X=-(\mathbf I+\gamma\mathbf X_s\mathbf X_s^T)\mathbf F_s`, eq.
``original_eqn``, and :math:`\mathbf F(0)=\mathbf F(1)=0`), the identity eq. ``cross_ID``,
:math:`\mathbf X_s\times\mathbf F=(\mathbf X_s\times(\mathbf X_{ss}-\kappa_0\mathbf e_n))_s`
(planar: :math:`\mathbf X_s\times\mathbf X_{ss}=\theta_s\mathbf e_z`,
:math:`(\kappa_0\,\mathbf X_s\times\mathbf e_n)_s=(\kappa_0)_s\mathbf e_z`), integrated from
:math:`s` to 1 with the torque-free end :math:`\theta_s(1)=\kappa_0(1)` and then by parts with
the force-free end :math:`\mathbf F(1)=0` gives eq. ``ID_result``.  With the hydrodynamic force
density :math:`\mathbf h=\mathbf F_s=-\mathsf M\,\partial_t\mathbf X`,
:math:`\mathsf M=\mathbf I-\frac{\gamma}{1+\gamma}\mathbf e_t\mathbf e_t^T` (eq. ``h_solve``):

.. math::

    \theta_s(s)-\kappa_0(s)=\int_s^1(\mathbf X(s')-\mathbf X(s))\times\mathbf h(s')\,ds'
    =: \mathcal T(s)\qquad\text{(eq. ``moreau``)},\qquad
    \int_0^1\mathbf h\,ds=0\qquad\text{(eq. ``Fbalance0``)}.

:math:`\mathcal T(s)` is the hydrodynamic torque on the tail :math:`[s,1]` about
:math:`\mathbf X(s)`; eq. ``moreau`` says that the bending moment balances it.  The tension has
gone (it is tangential: :math:`\mathbf X_s\times\tau\mathbf X_s=0`).

Two misprints in eq. ``ID_result`` (checked by the derivation above, the code uses the
corrected form): both lines have :math:`\kappa_0\mathbf e_n` inside the integrand where
:math:`\mathbf F` has :math:`(\kappa_0)_s\mathbf e_n`; with :math:`\kappa_0` the first line is
not :math:`-\int_s^1\mathbf X_s\times\mathbf F`.  Eq. ``moreau`` itself (in terms of
:math:`\mathbf h`) is correct.

What eq. ``moreau`` determines
------------------------------
Linearised about a straight fibre along x (normal velocity :math:`v`, :math:`h_y=-v`,
:math:`\theta\approx y_s`): :math:`\theta_s-\kappa_0=-\int_s^1(s'-s)v\,ds'`, whose second
derivative is :math:`v=-(y_{ssss}-(\kappa_0)_{ss})`, the right dynamics.  The equation holds
for all :math:`s`; at :math:`s=1` it is the *state* condition :math:`\theta_s(1)=\kappa_0(1)`
(the right-hand side vanishes: no velocity appears), and at :math:`s=0` it is the total
torque, which vanishes only if :math:`\theta_s(0)=\kappa_0(0)` (eq. ``BCs0``) is imposed.
So a discretisation must (i) enforce the torque-free condition at :math:`s=0` or
:math:`\theta_s(0)=\kappa_0(0)` somewhere, and (ii) cannot enforce eq. ``moreau`` at
:math:`s=1`.  The printed closure ("at each of the :math:`N` midpoints", plus eq.
``Fbalance0``) satisfies (ii) but not (i) by itself; see :class:`MoreauPrinted`.

Discretisation shared by the variants
-------------------------------------
:math:`N` straight links of length :math:`h=1/N`, angles :math:`\theta_k`, nodes
:math:`\mathbf X_j=\mathbf X_0+h\sum_{k\le j}\mathbf e_{t,k}` (exactly inextensible),
:math:`\mathbf e_{t,k}=(\cos\theta_k,\sin\theta_k)`, :math:`\mathbf e_{n,k}=(-\sin\theta_k,
\cos\theta_k)`.  Unknown rates :math:`\mathbf u=(\mathbf V_0,\omega_1..\omega_N)`,
:math:`\mathbf V_0=\dot{\mathbf X}_0`, :math:`\omega_k=\dot\theta_k`.  On link :math:`k`, at
:math:`\sigma\in[0,h]` from its start, the velocity is :math:`\mathbf V_{k-1}+\sigma\omega_k
\mathbf e_{n,k}` with the node velocities :math:`\mathbf V_k=\mathbf V_{k-1}+h\omega_k
\mathbf e_{n,k}`, and :math:`\mathbf h=-\mathsf M_k(\mathbf V_{k-1}+\sigma\omega_k
\mathbf e_{n,k})` (resistive force theory, eq. ``h_solve``).  Integrated *exactly* over the
link (:math:`\mathsf M\mathbf e_n=\mathbf e_n`, :math:`\mathbf e_t\times\mathbf h=
-(\mathbf e_n\cdot\mathbf V_{k-1}+\sigma\omega_k)`):

.. math::

    \mathbf F_k=-h\,\mathsf M_k\mathbf V_{k-1}-\tfrac{h^2}{2}\omega_k\mathbf e_{n,k},\qquad
    \tau_k=\int_0^h\sigma\,\mathbf e_{t,k}\times\mathbf h\,d\sigma
    =-\tfrac{h^2}{2}\mathbf e_{n,k}\cdot\mathbf V_{k-1}-\tfrac{h^3}{3}\omega_k

(force, and torque about the link's start).  Tail force and tail torque about node :math:`j`,
:math:`\mathbf S_j=\sum_{k>j}\mathbf F_k`, :math:`T_j=\sum_{k>j}\tau_k+(\mathbf X_{k-1}-
\mathbf X_j)\times\mathbf F_k` (:math:`T_j=\mathcal T(s_j)` on the polygon), obey the
backward recurrences

.. math::

    \mathbf S_{j-1}=\mathbf S_j+\mathbf F_j,\qquad
    T_{j-1}=T_j+h\,\mathbf e_{t,j}\times\mathbf S_j+\tau_j,\qquad
    \mathbf S_N=0,\ T_N=0,

and the node velocities the forward one above.  Carrying :math:`\mathbf V_k,\mathbf S_{k-1},
T_{k-1}` as auxiliary unknowns beside :math:`\omega_k` (block :math:`k` =
:math:`(\omega_k,\mathbf V_k,\mathbf S_{k-1},T_{k-1})`) turns the dense
:math:`(N+2)\times(N+2)` velocity system (every torque row couples all rates through the
cumulative sums) into a *banded* one of size :math:`6N+2` with half-bandwidths independent of
:math:`N` (10/6 for the joint rows, 10/11 for the midpoint rows), assembled into LAPACK band
storage through an index pattern built once and solved by ``dgbsv``: O(N) work and memory per
step (``tests/benchmarks/test_bench_moreau.py`` fits the slope of the time per step in N;
measured, SBDF2 on case 6, N = 64..1024: 1.4, 1.1, 2.0, 3.9, 7.1 ms (``moreau``, slope 0.65)
and 0.64, 1.3, 1.9, 3.3, 6.6 ms (``moreau_links``, slope 0.80) on the loaded 2-core machine,
~3/4 of it in ``dgbsv``).  The
recurrences are exact, so the banded solve gives the same rates as the dense system (test).

Time stepping
-------------
The elastic side is *linear* in the angles (:math:`\kappa_j=N(\theta_{j+1}-\theta_j)`); the
geometry enters only the matrix, :math:`A(\theta)\,\mathbf u=K\theta-\mathbf k_0(t)`.  We use
the semi-implicit BDF2 (SBDF2): with :math:`y=(\mathbf X_0,\theta)`,

.. math::

    A(\theta^*)\,\frac{3y^{n+1}-4y^n+y^{n-1}}{2\Delta t}=K\theta^{n+1}-\mathbf k_0(t^{n+1}),
    \qquad\theta^*=2\theta^n-\theta^{n-1},

backward Euler with :math:`\theta^*=\theta^n` for the first step: one banded *linear* solve per
step, no Newton iteration.  Second order (the extrapolation error
:math:`A(\theta^*)-A(\theta^{n+1})=O(\Delta t^2)`), and for the stiff linear part
:math:`K` it is BDF2 (A-stable, damping as :math:`\lambda\Delta t\to\infty`).

Two step modes.  ``dt=``: the SBDF2 above with uniform steps; outputs off the step grid
interpolated linearly (:func:`~.base.step_grid`).  ``rtol=`` (default): SUNDIALS IDAS
(variable-order BDF 1-5) through ``casadi.integrator`` on the semi-explicit index-1 DAE whose
algebraic part is the same block system at :math:`\beta=0` (:meth:`_MoreauBase._new_build`):
the rates, node velocities, tail forces and torques are algebraic unknowns, the Jacobian is
CasADi's exact sparse one, the linear solver sparse QR.  The consistent start is one banded
solve (:meth:`_MoreauBase.rates`).  Differential state
:math:`(\mathbf X_0,\theta_1,\psi_2..\psi_N)`, :math:`\psi_k=\theta_k-\theta_1`, and
default ``atol`` :math:`=10^{-3}` ``rtol``: IDAS's weights :math:`a+r|y_i|` are then relative
to the *shape* (the angles relative to the first link) and not to the orientation (the
semicircle relaxes to a line at :math:`\theta\approx\pi/2`: with the link angles as state
and atol = rtol, its decay rate of :math:`G` on [0.01, 0.02] had a time error that hid the
space convergence, successive differences of order 1.01 at rtol 1e-9; with these weights 3.9).

Why not the SBDF2 with its own step control (the previous version): a second-order method
that controls the local error per step has a global error :math:`\sim\mathrm{rtol}^{2/3}`
(measured: case 6, N = 32, 16..310 rtol, slope 0.68 over rtol = 1e-5..1e-9), and
tolerance proportionality with error per unit step would need
:math:`\Delta t\sim\mathrm{rtol}^{1/2}`, ~1e6 steps per time unit at rtol = 1e-12.  With IDAS
(measured, the battery's check, case 6 :math:`x_0(10)-x_0(5)` at N = 32 against rtol = 1e-12):
errors 0.24-0.6 rtol (``moreau``) and 0.15-0.9 rtol (``moreau_links``) over rtol =
1e-5..1e-9, least-squares slopes 1.06 and 1.16.  Cost per IDAS step (case 6 to t = 0.5, rtol
1e-6, N = 64, 128, 256, 512): 285, 621, 1092, 3077 us (``moreau``), 366, 607, 1139, 2229 us
(``moreau_links``), ``method_a`` 243, 393, 816, 1640 us in the same run; about twice
``method_a``'s steps (510-729 vs 272-342).  The full report's swimmer run (case 6, 50 time
units, N = 100, rtol 1e-9: 31849 steps, 47011 residuals, 2522 Jacobians, 3.0-3.6 s CPU
``moreau``; ``perf``: 26 % the SX residual and Jacobian, 9190 instructions, ~40 us per
residual; 20 % the sparse QR solves and factorisations; the rest IDAS): tried and not
adopted (issue 14 Sec. 3) ``csparse`` instead of ``qr`` (18.4 s), CasADi's ``cse`` on the
DAE (8762 instructions, bitwise the same D, CPU within the noise: 3.70/3.19 s against
3.52/3.05 s), and 4 or 100 instead of 20 output samples per period (bitwise the same D).

Registered variants
-------------------
``moreau`` (:class:`MoreauPrinted`)
    eq. ``moreau`` at the :math:`N` link midpoints plus eq. ``Fbalance0``, as printed.
``moreau_links`` (:class:`MoreauLinks`)
    eq. ``moreau`` at the :math:`N-1` joints plus the torque-free :math:`s=0` (eq. ``moreau`` at
    :math:`s=0` with eq. ``BCs0``) plus eq. ``Fbalance0``: the :math:`N`-link model of Moreau,
    Giraldi & Gadêlha (public code Clementmoreau/Filament), re-derived; see its docstring for
    the correspondence of their parameters with ours.

Output: ``X`` the :math:`N+1` nodes, ``theta`` the link angles, ``kappa`` at the nodes
:math:`(0,s_1,..,s_{N-1},1)`: :math:`N(\theta_{j+1}-\theta_j)` inside and the torque-free values
:math:`\kappa_0(0,t)`, :math:`\kappa_0(1,t)` at the ends.
"""
from __future__ import annotations

import casadi as ca
import numpy as np
from scipy.linalg import lapack

from .._util import InputError, raise_if_interrupted
from ..model import Shape
from .base import (Formulation, RawSolution, SolverFailure, Tuning, forcing_sx, lru_get,
                   register, run_idas, step_grid)

__all__ = ["MoreauPrinted", "MoreauLinks", "dense_rates"]

#: symbolic DAE builds of the adaptive mode (and their IDAS integrators), per (variant, N,
#: gamma, forcing)
_BUILD_CACHE: dict = {}

class _MoreauBase(Formulation):
    r"""Shared machinery: link kinematics and tail recurrences as a banded system, the SBDF2
    driver (``dt``), the IDAS driver on the same system as a DAE (``rtol``), output.
    Subclasses give the torque rows (:meth:`_torque_entries`, :meth:`_torque_values`,
    :meth:`_torque_rhs`)."""

    step_modes = frozenset({"dt", "rtol"})
    default_mode = "rtol"
    time_order = 2.0
    #: IDAS step budget per solve of the adaptive mode (``max_num_steps``)
    max_steps = 200000
    #: default ``atol`` of the adaptive mode as a multiple of ``rtol``
    atol_factor = 1e-3
    space_order = 2.0
    min_n = 4
    has_tension = False
    #: battery ladders, measured with ``check_formulation(cls, quick=True)`` (N = 8..128 wave
    #: differences 2.6e-3, 6.5e-4, 1.6e-4, 4.0e-5 (moreau), 9.8e-4, 2.4e-4, 6.1e-5, 1.5e-5
    #: (moreau_links) at rtol 1e-9: slopes 2.00, 2.01; SBDF2 curvature slopes 2.00 on
    #: dt = 0.17/100..0.17/1600; decay-rate orders from successive differences 2.01 (moreau),
    #: 3.9 (moreau_links) at rtol 1e-9; tolerance proportionality (IDAS) slopes 1.06, 1.16).
    #: These are the ladders Tuning.default derives for a second-order method with both step
    #: modes; declared so the measurements stand here.
    tuning = Tuning.default(step_modes, time_order)

    # ---- block layout --------------------------------------------------------------------
    def _col(self, what: str, k, c=0):
        r"""Column of an unknown: ``"om"`` (:math:`\omega_k`, k = 1..N), ``"V"`` (node k =
        0..N, component c), ``"S"`` (tail force after node j = 0..N-1), ``"T"`` (tail torque
        about node j = 0..N-1)."""
        k = np.asarray(k)
        base = 2 + 6 * (k - 1)
        if what == "om":
            return base
        if what == "V":
            return np.where(k == 0, c, base + 1 + c)
        if what == "S":
            return 2 + 6 * k + 3 + c
        if what == "T":
            return 2 + 6 * k + 5
        raise KeyError(what)

    def _torque_entries(self, add, k, row):  # pragma: no cover - abstract
        """Declare the N torque rows (row ``2 + 6(k-1)``) through ``add(rows, cols, key)``."""
        raise NotImplementedError

    def _torque_values(self, geo, beta) -> dict:  # pragma: no cover - abstract
        """Per-link value columns (keys of :meth:`_torque_entries`)."""
        raise NotImplementedError

    def _torque_rhs(self, theta_hat, k0j, k0m, cat):  # pragma: no cover - abstract
        r"""Right-hand side of the N torque rows from the angles ``theta_hat`` and
        :math:`\kappa_0` at the joints ``k0j`` (:math:`s_0..s_N`) and midpoints ``k0m``; numpy
        arrays (``cat = numpy.concatenate``) or CasADi columns (``cat`` joins a list)."""
        raise NotImplementedError

    def _pattern(self):
        r"""Sparsity of the block system, built once: for every non-zero its row, column, the
        link it belongs to and the key of its value column (:meth:`_values`); the band
        ``(lower, upper)`` and the flat positions in LAPACK band storage."""
        if getattr(self, "_pat", None) is None:
            n = self.n
            k = np.arange(1, n + 1)
            row = 2 + 6 * (k - 1)
            R, C, Lk, K = [], [], [], []

            def add(r, c, key, links=None):
                r, c = np.broadcast_arrays(np.asarray(r), np.asarray(c))
                links = (r - 2) // 6 if links is None else np.broadcast_to(links, r.shape)
                R.append(r.ravel()); C.append(c.ravel()); Lk.append(np.asarray(links).ravel())
                K.append([key] * r.size)

            # force balance, eq. Fbalance0: S_0 = 0
            for c in (0, 1):
                add(c, self._col("S", 0, c), "one", 0)
            for c in (0, 1):
                # node velocities V_k - V_{k-1} - h omega_k e_n,k = 0 (eq. Xparam differentiated)
                add(row + 1 + c, self._col("V", k, c), "one")
                add(row + 1 + c, self._col("V", k - 1, c), "mone")
                add(row + 1 + c, self._col("om", k), f"-hen{c}")
                # tail force S_{k-1} - S_k - F_k = 0, F_k = -h M_k V_{k-1} - h^2/2 omega_k e_n,k
                add(row + 3 + c, self._col("S", k - 1, c), "one")
                add(row[:-1] + 3 + c, self._col("S", k[:-1], c), "mone")
                for d in (0, 1):
                    add(row + 3 + c, self._col("V", k - 1, d), f"hM{c}{d}")
                add(row + 3 + c, self._col("om", k), f"h2en{c}")
            # tail torque T_{k-1} - T_k - h e_t,k x S_k - tau_k = 0 (e_t,k x S = t_x S_y - t_y S_x)
            add(row + 5, self._col("T", k - 1), "one")
            add(row[:-1] + 5, self._col("T", k[:-1]), "mone")
            add(row[:-1] + 5, self._col("S", k[:-1], 0), "het1")
            add(row[:-1] + 5, self._col("S", k[:-1], 1), "-het0")
            for d in (0, 1):
                add(row + 5, self._col("V", k - 1, d), f"h2en{d}")
            add(row + 5, self._col("om", k), "h3/3")
            self._torque_entries(add, k, row)
            rows, cols, links = (np.concatenate(a) for a in (R, C, Lk))
            keys = [x for ks in K for x in ks]
            names = sorted(set(keys))
            key_idx = np.array([names.index(x) for x in keys])
            lo, up = int(np.max(rows - cols)), int(np.max(cols - rows))
            size = 6 * n + 2
            # dgbsv storage: lo extra rows on top for the fill-in of partial pivoting
            flat = (lo + up + rows - cols) * size + cols
            if np.unique(flat).size != flat.size:  # pragma: no cover - layout bug
                raise AssertionError("duplicate entries in the Moreau block pattern")
            self._pat = {"names": names, "gather": (links, key_idx), "band": (lo, up),
                         "rows": rows, "cols": cols,
                         "flat": flat, "size": size, "torque_rows": row}
        return self._pat

    def _values(self, c, s, beta) -> dict:
        r"""Per-link value columns of the block system at the geometry with
        :math:`\cos\theta_k`, :math:`\sin\theta_k` = ``c``, ``s`` (numpy arrays, or CasADi SX
        columns for the DAE of the adaptive mode, :meth:`_new_build`)."""
        n, h = self.n, 1.0 / self.n
        g = self.params.gamma / (1.0 + self.params.gamma)
        geo = {"et": (c, s), "en": (-s, c)}
        one = np.ones(n)
        v = {"one": one, "mone": -one, "-hen0": h * s, "-hen1": -h * c,
             "hM00": h * (1.0 - g * c * c), "hM01": -h * g * c * s, "hM10": -h * g * c * s,
             "hM11": h * (1.0 - g * s * s), "h2en0": -0.5 * h * h * s, "h2en1": 0.5 * h * h * c,
             "het1": h * s, "-het0": -h * c, "h3/3": np.full(n, h ** 3 / 3.0)}
        v.update(self._torque_values(geo, beta))
        return v

    def _assemble(self, theta, beta, theta_hat, t):
        r"""Banded system of one step, :math:`(A(\theta)-\beta\,\partial_\omega(K\theta))\,z=r`.

        ``theta``: the geometry (:math:`\theta^*`); ``beta``, ``theta_hat``: the implicit angles
        :math:`\theta^{n+1}=\beta\,\omega+\hat\theta`; ``t``: :math:`t^{n+1}`.  Returns
        ``(band, ab, rhs)`` (LAPACK band storage).  ``beta = 0`` gives the rates at a state
        (the semi-discrete right-hand side, :meth:`rates`).
        """
        p = self._pattern()
        v = self._values(np.cos(theta), np.sin(theta), beta)
        table = np.stack([v[x] for x in p["names"]], axis=1)          # (N, keys)
        lo, up = p["band"]
        ab = np.zeros((2 * lo + up + 1, p["size"]), order="F")
        ab.flat[p["flat"]] = table[p["gather"]]
        rhs = np.zeros(p["size"])
        rhs[p["torque_rows"]] = self._torque_rhs(theta_hat, self._kappa0_at("joints", t),
                                                 self._kappa0_at("mid", t), np.concatenate)
        return p["band"], ab, rhs

    def _solve_banded(self, system, t):
        """LU-factorise and solve the banded system (LAPACK ``dgbsv``, partial pivoting)."""
        band, ab, rhs = system
        self.counters.jac_evals += 1
        self.counters.lu_factorizations += 1
        _, _, z, info = lapack.dgbsv(band[0], band[1], ab, rhs, overwrite_ab=1, overwrite_b=1)
        if info != 0 or not np.all(np.isfinite(z)):
            raise SolverFailure(f"{self.name}: singular or non-finite step system at "
                                f"t={t:.6g} (dgbsv info {info})")
        return z

    def _kappa0_at(self, which: str, t: float) -> np.ndarray:
        r""":math:`\kappa_0(s,t)` at the fixed points ``which`` (``"joints"``: :math:`s_0..s_N`,
        ``"mid"``: :math:`s_{1/2}..s_{N-1/2}`), from profiles sampled once per solve."""
        cache = self.__dict__.setdefault("_k0_samples", {})
        if which not in cache:
            s = (np.arange(self.n + 1) if which == "joints" else np.arange(self.n) + 0.5) / self.n
            cache[which] = [(self.forcing.omega * hm.m, hm.A(s, 0), hm.B(s, 0))
                            for hm in self.forcing.harmonics]
        out = 0.0
        for wm, A, B in cache[which]:
            out = out + A * np.cos(wm * t) - B * np.sin(wm * t)
        size = self.n + 1 if which == "joints" else self.n
        return np.broadcast_to(out, (size,)).astype(float)

    def _unpack(self, z):
        """``(V0 (2,), omega (N,))`` from the block solution."""
        k = np.arange(1, self.n + 1)
        return z[:2].copy(), z[self._col("om", k)]

    def rates(self, theta, t: float, full: bool = False):
        r"""Semi-discrete right-hand side: :math:`(\dot{\mathbf X}_0,\dot\theta)` at the state
        ``theta`` and time ``t`` (one banded solve).  ``full=True`` returns the whole block
        solution (node velocities, tail forces and torques) as well."""
        theta = np.asarray(theta, dtype=float)
        z = self._solve_banded(self._assemble(theta, 0.0, theta, float(t)), float(t))
        V0, om = self._unpack(z)
        return (V0, om, z) if full else (V0, om)

    # ---- solve ---------------------------------------------------------------------------
    def _initial_theta(self, shape: Shape) -> np.ndarray:
        r""":math:`\theta_k(0)=\theta_{\rm in}(s_{k-1/2})`: the link angles of the polygon
        inscribed in the initial curve to :math:`O(h^2)` (for the semicircle, its vertices lie
        on a circle: the initial condition of the peer code)."""
        return shape.theta((np.arange(self.n) + 0.5) / self.n)

    def _step(self, t_new, h, hist):
        r"""One SBDF2 step of size ``h`` to ``t_new`` from the history ``hist`` (the last one or
        two accepted ``(t, X0, theta)``): ``(X0, theta)`` at ``t_new``.

        Variable-step BDF2 with :math:`r=h_n/h_{n-1}`:
        :math:`y^{n+1}=\hat y+\beta\,\dot y^{n+1}`,
        :math:`\hat y=\frac{(1+r)^2y^n-r^2y^{n-1}}{1+2r}`,
        :math:`\beta=h_n\frac{1+r}{1+2r}` (:math:`r=1`: :math:`\frac{4y^n-y^{n-1}}{3}`,
        :math:`\frac{2h}{3}`), geometry at :math:`\theta^*=(1+r)\theta^n-r\theta^{n-1}`;
        backward Euler (:math:`\hat y=y^n`, :math:`\beta=h`, :math:`\theta^*=\theta^n`) without
        a previous step.
        """
        _, X0, th = hist[-1]
        if len(hist) == 1:
            beta, th_hat, x_hat, th_star = h, th, X0, th
        else:
            tp, Xp, thp = hist[-2]
            r = h / (hist[-1][0] - tp)
            beta = h * (1.0 + r) / (1.0 + 2.0 * r)
            a1, a2 = (1.0 + r) ** 2 / (1.0 + 2.0 * r), r * r / (1.0 + 2.0 * r)
            th_hat, x_hat = a1 * th - a2 * thp, a1 * X0 - a2 * Xp
            th_star = (1.0 + r) * th - r * thp
        V0, om = self._unpack(self._solve_banded(self._assemble(th_star, beta, th_hat, t_new),
                                                 t_new))
        self.counters.rhs_evals += 1
        X_new, th_new = x_hat + beta * V0, th_hat + beta * om
        if not (np.all(np.isfinite(th_new)) and np.all(np.isfinite(X_new))):
            raise SolverFailure(f"{self.name}: non-finite state at t={t_new:.6g}")
        return X_new, th_new

    # ---- adaptive mode: IDAS on the semi-explicit index-1 DAE ------------------------------
    def _build(self) -> dict:
        """Symbolic DAE of the adaptive mode (:meth:`_new_build`), cached per (variant, N,
        gamma, forcing) with the integrators made on it."""
        if getattr(self, "_built", None) is None:
            key = (type(self).__name__, self.n, self.params.gamma, self.forcing)
            self._built = lru_get(_BUILD_CACHE, key, self._new_build, 16)
        return self._built

    def _new_build(self) -> dict:
        r"""The rates system as the algebraic part of a DAE:
        :math:`x=(\mathbf X_0,\theta)`, :math:`z` the block unknowns (:meth:`_col`),

        .. math:: \dot{\mathbf X}_0=\mathbf V_0(z),\quad\dot\theta=\omega(z),\qquad
                  0=A(\theta)\,z-r(\theta,t),

        :math:`A` the block matrix of :meth:`_assemble` at :math:`\beta=0` written as
        ``scatter @ (values * (pick @ z))`` with 0/1 sparse selection matrices, so CasADi's
        Jacobian for IDAS keeps the band (``x`` couples only to the rows of its own link and
        its neighbours).  :math:`A` is non-singular for a non-degenerate chain, so the DAE is
        index 1: the rates are algebraic unknowns determined by the state."""
        n, p = self.n, self._pattern()
        size, (links, key_idx) = p["size"], p["gather"]
        x, z, t = ca.SX.sym("x", n + 2), ca.SX.sym("z", size), ca.SX.sym("t")
        th = ca.vertcat(x[2], x[2] + x[3:])            # x = (X0, theta_1, psi_2..psi_N)
        v = self._values(ca.cos(th), ca.sin(th), 0.0)
        table = ca.horzcat(*[v[k] if isinstance(v[k], ca.SX)
                             else ca.DM(np.broadcast_to(v[k], (n,)).astype(float))
                             for k in p["names"]])
        vals = ca.vec(table)[(key_idx * n + links).tolist()]        # column-major (link, key)
        rows, cols = p["rows"], p["cols"]
        nnz = rows.size
        pick = ca.DM(ca.Sparsity.triplet(nnz, size, list(range(nnz)), cols.tolist()), 1.0)
        scatter = ca.DM(ca.Sparsity.triplet(size, nnz, rows.tolist(), list(range(nnz))), 1.0)
        place = ca.DM(ca.Sparsity.triplet(size, n, p["torque_rows"].tolist(), list(range(n))),
                      1.0)
        sj = np.arange(n + 1) / n
        k0j, k0m = forcing_sx(self.forcing, sj, t), forcing_sx(self.forcing, sj[:-1] + 0.5 / n, t)
        rhs = self._torque_rhs(th, k0j, k0m, lambda parts: ca.vertcat(*parts))
        alg = ca.mtimes(scatter, vals * ca.mtimes(pick, z)) - ca.mtimes(place, rhs)
        om = self._col("om", np.arange(1, n + 1)).tolist()
        ode = ca.vertcat(z[0], z[1], z[om[0]], z[om[1:]] - z[om[0]])
        ins = {"t": t, "x": x, "z": z, "p": ca.SX.sym("p", 0), "u": ca.SX.sym("u", 0)}
        outs = {"ode": ode, "alg": alg, "quad": ca.SX(0, 1), "zero": ca.SX(0, 1)}
        dae = ca.Function(f"{self.name}_dae", [ins[k] for k in ca.dyn_in()],
                          [outs[k] for k in ca.dyn_out()], ca.dyn_in(), ca.dyn_out())
        return {"dae": dae, "nx": n + 2, "nz": size, "integrators": {}}

    def _integrator(self, t0, grid, rtol, atol, xdot0, dt):
        r"""IDAS ``casadi.integrator`` to the output times ``grid``, cached with the build per
        (t0, grid, tolerances, :math:`\dot x(t_0)`, initial step)."""
        b = self._build()
        grid = tuple(float(g) for g in grid)
        key = (float(t0), grid, rtol, atol, np.asarray(xdot0).tobytes(), dt, self.max_steps)

        def make():
            # the rates, node velocities, tail forces and torques are algebraic (excluded from
            # the error test); their round-off grows with the N^4 condition of the system and
            # must not enter the Newton convergence test: rtol N^2 (as method_a's atol N^2 at
            # its atol = rtol; tied to rtol, not to the small default atol, whose 1e-15 at
            # rtol = 1e-12 stalled Newton: IDA_CONV_FAIL at t = 1.5e-5, case 6, N = 32)
            opts = {"linear_solver": "qr", "reltol": rtol,
                    "abstolv": [atol] * b["nx"] + [rtol * float(self.n) ** 2] * b["nz"],
                    "calc_ic": False, "init_xdot": list(xdot0), "max_num_steps": self.max_steps,
                    "print_stats": False, "suppress_algebraic": True}
            if dt is not None:
                opts["step0"] = float(dt)
            return ca.integrator(self.name, "idas", b["dae"], float(t0), list(grid), opts)
        return lru_get(b["integrators"], key, make)

    def _idas_start(self, shape, t: float):
        r"""The DAE state :math:`x=(\mathbf X_0,\theta_1,\theta_k-\theta_1)` of ``shape`` and
        its consistent rates :math:`z` at ``t`` (one banded solve, :meth:`rates`)."""
        th = self._initial_theta(shape)
        x = np.concatenate([np.asarray(shape.X0, dtype=float), th[:1], th[1:] - th[0]])
        return x, self.rates(th, t, full=True)[2]

    def _solve_idas(self, shape, t0, t_eval, dt, rtol, atol):
        r"""Adaptive mode: IDAS (variable-order BDF 1-5) on the DAE of :meth:`_new_build` from
        the consistent start :math:`z(t_0)` (one banded solve, :meth:`rates`)."""
        b = self._build()
        atol = self.atol_factor * rtol if atol is None else atol
        th = self._initial_theta(shape)
        x, z = self._idas_start(shape, t0)
        om = z[self._col("om", np.arange(1, self.n + 1))]
        xdot = np.concatenate([z[:2], om[:1], om[1:] - om[0]])
        t_out = np.asarray(t_eval, dtype=float)
        outs = []
        if abs(t_out[0] - t0) <= 1e-14 * max(1.0, abs(t0)):
            outs.append((x[:2].copy(), th.copy()))
        rest = t_out[len(outs):]
        if rest.size:
            F = self._integrator(t0, rest, rtol, atol, xdot, dt)
            res = run_idas(F, self.counters, t0, lambda: self._raw(t_out[:len(outs)], outs),
                           x0=x, z0=z)
            xs = np.asarray(res["xf"]).reshape(b["nx"], -1)
            th_out = xs[2:3] + np.concatenate([np.zeros((1, xs.shape[1])), xs[3:]])
            outs += [(xs[:2, j], th_out[:, j]) for j in range(xs.shape[1])]
        return self._raw(t_out, outs)

    def _solve_impl(self, shape, t0, t_end, t_eval, dt, rtol, atol, progress):
        if rtol is not None:
            return self._solve_idas(shape, t0, t_eval, dt, rtol, atol)
        t_out = np.asarray(t_eval, dtype=float)
        outs = []
        hist = [(t0, np.asarray(shape.X0, dtype=float).copy(), self._initial_theta(shape))]
        n_steps, h_fixed = step_grid(t0, t_end, t_eval, dt)

        def emit(old):
            """Outputs up to the newest step: its value on the grid, else linear interpolation
            from ``old``."""
            t_n, X_n, th_n = hist[-1]
            tol = 1e-9 * (t_n - old[0]) if old else 0.0
            while len(outs) < t_out.size and t_out[len(outs)] <= t_n + tol:
                tq = t_out[len(outs)]
                if old is None or abs(tq - t_n) <= tol:
                    outs.append((X_n.copy(), th_n.copy()))
                else:
                    w = (tq - old[0]) / (t_n - old[0])
                    outs.append(((1 - w) * old[1] + w * X_n, (1 - w) * old[2] + w * th_n))

        emit(None)
        tcur = t0
        try:
            for step in range(1, n_steps + 1):
                raise_if_interrupted()        # Ctrl-C inside an interruptible block: stop here
                t_new = t0 + step * h_fixed if step < n_steps else t_end
                y = self._step(t_new, t_new - tcur, hist)
                old = hist[-1]
                hist = (hist + [(t_new, y[0], y[1])])[-2:]
                tcur = t_new
                self.counters.steps += 1
                emit(old)
        except SolverFailure as exc:
            exc.partial = self._raw(t_out[:len(outs)], outs)
            raise
        return self._raw(t_out[:len(outs)], outs)

    def _raw(self, t, outs) -> RawSolution:
        n, h = self.n, 1.0 / self.n
        if not outs:
            return RawSolution(np.zeros(0), np.zeros((0, n + 1, 2)), np.zeros((0, n + 1)),
                               np.linspace(0.0, 1.0, n + 1), np.zeros((0, n)))
        X0 = np.stack([o[0] for o in outs])
        theta = np.stack([o[1] for o in outs])
        pos = np.empty((len(outs), n + 1, 2))
        pos[:, 0, :] = X0
        pos[:, 1:, 0] = X0[:, :1] + h * np.cumsum(np.cos(theta), axis=1)
        pos[:, 1:, 1] = X0[:, 1:] + h * np.cumsum(np.sin(theta), axis=1)
        kap = np.empty((len(outs), n + 1))
        kap[:, 1:-1] = n * np.diff(theta, axis=1)
        kap[:, 0] = self.forcing.kappa0(0.0, t)
        kap[:, -1] = self.forcing.kappa0(1.0, t)
        return RawSolution(np.asarray(t, dtype=float), pos, kap, np.linspace(0.0, 1.0, n + 1),
                           theta)


@register
class MoreauPrinted(_MoreauBase):
    r"""Eq. ``moreau`` at the :math:`N` link midpoints plus eq. ``Fbalance0``, as printed.

    Equation :math:`k=1..N` at :math:`s_{k-1/2}`: the torque on the tail
    :math:`[s_{k-1/2},1]` about the midpoint :math:`\mathbf X_{k-1/2}` (exact on the polygon:
    the second half of link :math:`k`, then the tail beyond node :math:`k`),

    .. math::

        T_k+\tfrac h2\,\mathbf e_{t,k}\times\mathbf S_k
        -\tfrac{h^2}{8}\,\mathbf e_{n,k}\cdot\mathbf V_{k-1}-\tfrac{5h^3}{48}\,\omega_k
        =\theta_s(s_{k-1/2})-\kappa_0(s_{k-1/2},t),

    and :math:`\mathbf S_0=0` (eq. ``Fbalance0``): :math:`N+2` equations for
    :math:`\dot{\mathbf X}_0,\dot\theta_1..\dot\theta_N`, as in the text.

    Reading (the print gives no discretisation of :math:`\theta_s` at a midpoint, where
    :math:`\theta_k` itself lives): the mean of the two node curvatures,
    :math:`\theta_s(s_{k-1/2})\approx\frac12(\kappa_{k-1}+\kappa_k)`,
    :math:`\kappa_j=N(\theta_{j+1}-\theta_j)`, with the torque-free end values
    :math:`\kappa_0:=\kappa_0(0,t)`, :math:`\kappa_N:=\kappa_0(1,t)` of eq. ``BCs0`` (in the
    interior the central difference :math:`(\theta_{k+1}-\theta_{k-1})/2h`).  The integral of
    eq. ``moreau`` is exact on the polygon.

    What the closure does: the total torque about :math:`\mathbf X_0` (eq. ``moreau`` at
    :math:`s=0`) is not an equation of the printed system; the end value :math:`\kappa_0(0,t)`
    in the first row is the only place where the torque-free condition at :math:`s=0` enters,
    and it enters half a link inside the filament.  The closure is nevertheless *consistent*:
    it converges at second order in space (``tests/verification/test_formulations.py``:
    semicircle, wave, end-vanishing forcing against ``method_a`` at N = 1024), its
    linearisation has no spurious mode (the interior central difference has a checkerboard
    null vector, but the end rows remove it: the slowest non-rigid rate converges to
    :math:`\lambda_1`), at a constant 20-500 times larger than ``moreau_links``'s (relative
    error of :math:`\lambda_1` 6.1e-3 vs 1.1e-5 at N = 16; semicircle
    :math:`\int\kappa^2(0.004)` 6.3e-2 vs 1.6e-2 at N = 10).  Hence no separate
    "consistent" variant: the consistent enforcement of the torque-free end is the joint form,
    ``moreau_links``.

    Parity of N (a property of this closure, not a coding error: the banded solve equals the
    dense assembly of the same rows at odd N, ``tests/unit/test_moreau.py``).  The interior
    row :math:`k` holds :math:`(\theta_{k+1}-\theta_{k-1})/2h`: its stencil skips link
    :math:`k`, so the elastic operator splits the links into the odd- and the even-numbered
    sub-chains (spacing :math:`2h`), coupled elastically only by the two end rows
    (:math:`k=1`: :math:`\theta_2-\theta_1`, :math:`k=N`: :math:`\theta_N-\theta_{N-1}`).
    For even :math:`N` rows 1 and :math:`N` have opposite parity: each sub-chain receives the
    torque-free data :math:`\kappa_0(0,t)` or :math:`\kappa_0(1,t)` of one end.  For odd
    :math:`N` both end rows are odd rows, equations of the even sub-chain: the odd sub-chain
    (links :math:`1,3,..,N`, which holds both end links) gets no end row of its own.  Both
    parities converge at second order, with different constants (measured, rtol 1e-9):
    case 6's :math:`D=x_0(10)-x_0(5)` relative error 6.2e-2, 1.50e-2, 3.7e-3 at N = 12, 24,
    48 (:math:`\approx 8.7/N^2`) and 1.29, 0.314, 0.079 at N = 13, 25, 49
    (:math:`\approx 200/N^2`, 23 times larger); :math:`\lambda_1` 6.1e-3, 2.7e-3, 1.5e-3 at
    N = 16, 24, 32 and 2.7e-2, 9.8e-3, 6.4e-3 at N = 15, 25, 31 (4 times larger; the
    eigenvalue errors pair up, :math:`(\lambda_1,\lambda_2),(\lambda_3,\lambda_4),..` at
    odd N and :math:`(\lambda_2,\lambda_3),..` at even N, the two sub-chains).  A ladder
    mixing parities therefore measures the jump between the two constants, not an order:
    :attr:`n_parity` declares the parity of a consistent ladder, and the report's order checks
    use it (the odd-N numbers beside them).
    """

    #: the parity of N of a ladder that measures this formulation's order (class notes)
    n_parity = "even"

    name = "moreau"
    description = ("Moreau form as printed: eq. moreau at the N midpoints + Fbalance0; exact "
                   "link integrals, banded block system; IDAS (rtol) or SBDF2 (dt)")
    paper_ref = "sec:numerics; cross_ID, ID_result, moreau, Fbalance0 (as printed)"

    def _torque_entries(self, add, k, row):
        inner = k[:-1]
        add(row[:-1], self._col("T", inner), "one")
        add(row[:-1], self._col("S", inner, 0), "-het1/2")
        add(row[:-1], self._col("S", inner, 1), "het0/2")
        for d in (0, 1):
            add(row, self._col("V", k - 1, d), f"-h2en{d}/8")
        # omega: the half-link torque and the implicit part of -(kappa_{k-1} + kappa_k)/2,
        # kappa_j = N (beta omega_{j+1} + ...) - N (beta omega_j + ...) for j = 1..N-1
        add(row, self._col("om", k), "om_k")
        add(row[1:], self._col("om", k[1:] - 1), "om_k-1", k[1:] - 1)
        add(row[:-1], self._col("om", k[:-1] + 1), "om_k+1", k[:-1] - 1)

    def _torque_values(self, geo, beta):
        n, h = self.n, 1.0 / self.n
        (c, s), nb = geo["et"], 0.5 * n * beta
        om_k = np.full(n, -5.0 * h ** 3 / 48.0)
        om_k[1:] -= nb
        om_k[:-1] += nb
        return {"-het1/2": -0.5 * h * s, "het0/2": 0.5 * h * c, "-h2en0/8": h * h / 8.0 * s,
                "-h2en1/8": -h * h / 8.0 * c, "om_k": om_k, "om_k-1": np.full(n, nb),
                "om_k+1": np.full(n, -nb)}

    def _torque_rhs(self, theta_hat, k0j, k0m, cat):
        n, th = self.n, theta_hat
        kap_hat = cat([k0j[:1], n * (th[1:] - th[:-1]), k0j[n:]])
        return 0.5 * (kap_hat[:n] + kap_hat[1:]) - k0m


@register
class MoreauLinks(_MoreauBase):
    r"""The :math:`N`-link model of Moreau, Giraldi & Gadêlha (2018), re-derived: eq.
    ``moreau`` at the joints, the torque-free end and eq. ``Fbalance0``.

    Equations (the torque balance of every tail, about its joint):

    .. math::

        T_0=0\quad\text{(eq. ``moreau`` at } s=0\text{ with }\theta_s(0)=\kappa_0(0)
        \text{, eq. ``BCs0``: total torque)},

        T_j=N(\theta_{j+1}-\theta_j)-\kappa_0(s_j,t),\quad j=1..N-1
        \quad\text{(eq. ``moreau`` at the joint } s_j\text{)},\qquad
        \mathbf S_0=0\quad\text{(eq. ``Fbalance0``)},

    with the exact link integrals of the module notes.  Eq. ``moreau`` at :math:`s=1` is the
    state condition :math:`\theta_s(1)=\kappa_0(1)` and is not an equation (module notes):
    the free end carries no joint.

    Correspondence with the peer model (read, not copied: the public MATLAB code
    Clementmoreau/Filament, ``MAIN.m``/``matrix3Nparameters.m``).  There each link has unit
    length in code units (positions are divided by N for display), drag
    :math:`-(\gamma_p\,\mathbf e_t\mathbf e_t^T+\mathbf e_n\mathbf e_n^T)\mathbf v` per unit
    length (:math:`\xi_\perp=1`, ``gamma`` :math:`=\gamma_p=\xi_\parallel/\xi_\perp`), the
    force and the torque about each joint of the links beyond it integrated exactly along the
    links (the same :math:`\mathbf F_k`, :math:`\tau_k` as here with :math:`h=1`), the joint
    stiffness giving the relative angle :math:`\alpha_j=\theta_{j+1}-\theta_j` as the
    right-hand side, and the hydrodynamic rows multiplied by ``Sp^3`` with ``Sp =
    (Sp_c/N)^(4/3)``, i.e. by :math:`(\mathrm{Sp}_c/N)^4`, time in units of :math:`1/\omega`,
    :math:`\mathrm{Sp}_c=L(\xi_\perp\omega/E)^{1/4}`.  Scaling to :math:`L=1` (lengths by
    :math:`h`, forces by :math:`h^2`, torques by :math:`h^3`): their joint row
    :math:`(\mathrm{Sp}_c/N)^4\,T^{\rm code}_j=\alpha_j` is
    :math:`\mathrm{Sp}_c^4\,T_j=N\alpha_j=\kappa_j` with time in their units.  Ours,
    :math:`T_j=\kappa_j` with time in units of :math:`\xi_\perp L^4/E`, is the same at
    :math:`\mathrm{Sp}_c=1` (then :math:`\omega=E/(\xi_\perp L^4)`: both time units coincide);
    RFT mobility :math:`\mathsf M^{-1}=\mathbf I+\gamma\mathbf e_t\mathbf e_t^T` of eq.
    ``original_eqn`` is :math:`\xi_\perp/\xi_\parallel=1+\gamma`, so
    :math:`\gamma_p=1/(1+\gamma)`: drag ratio 1/2 is :math:`\gamma=1`.  Checked by numbers in
    ``tests/unit/test_moreau.py`` (an independent transcription of the peer's dense matrix
    rows in its own units gives our rates).  Their state is
    :math:`(x_0,y_0,\theta_1,\alpha_2..\alpha_N)`; ours the link angles (same information).
    The peer code has no preferred curvature; the joint row :math:`\kappa_j-\kappa_0(s_j,t)` is
    the natural extension (the spring's rest angle :math:`h\kappa_0(s_j,t)`).  Time: the
    peer integrates with MATLAB ``ode15s`` (variable-order NDF on the dense system); here IDAS
    (variable-order BDF) on the banded DAE (``rtol``), or SBDF2 with a fixed step (``dt``).

    Orders: second order in space (node curvature and the polygon are :math:`O(h^2)`; measured
    in ``tests/verification/test_formulations.py``), second order in time.

    Exact discrete energy identity (``energy_identity_exact``).  The hydrodynamic power of the
    chain, with the link force and torque :math:`\mathbf F_k,\tau_k` about the link start and
    :math:`\mathbf V_{k-1}=\mathbf V_0+h\sum_{i<k}\omega_i\mathbf e_{n,i}`, is
    :math:`P=\sum_k\mathbf F_k\cdot\mathbf V_{k-1}+\tau_k\omega_k
    =\mathbf V_0\cdot\mathbf S_0+\sum_i\omega_i(\tau_i+h\,\mathbf e_{t,i}\times
    \mathbf S_i)=\sum_i\omega_i(T_{i-1}-T_i)` (the tail recurrence), and with
    :math:`\mathbf S_0=0`, :math:`T_0=T_N=0` and the joint rows
    :math:`T_j=\kappa_j-\kappa_0(s_j)`,
    :math:`P=\sum_{j=1}^{N-1}(\kappa_j-\kappa_{0,j})(\omega_{j+1}-\omega_j)
    =\frac{d}{dt}E+h\sum_j(\kappa_j-\kappa_{0,j})\partial_t\kappa_{0,j}`,
    :math:`E=\frac h2\sum_{j=1}^{N-1}(\kappa_j-\kappa_{0,j})^2`.  :math:`E` is exactly the
    diagnostic's :math:`G` (trapezoid on the nodes, the end values are :math:`\kappa_0`), the
    forced term its trapezoid, and :math:`D=-P` its link integral of the linear velocity
    (exact for rigid links): the identity holds to round-off (measured from the rates on a
    smooth shape: 5.6e-16, 1.0e-15, 5.4e-15 relative at N = 16, 64, 256, ``moreau``:
    6.7e-2..0.96 on the same incompatible shape).  The residual the battery sees is therefore
    the diagnostic's own time-sampling floor (passive, compatible shape, 161 samples on
    [0, 0.004], rtol 1e-11): 3.7e-5, 3.2e-5, 3.1e-5 at N = 32, 64, 128, and 1.2e-5, 5.5e-6,
    4.5e-6 with 641 samples -- flat in N, falling with the sampling; an order in N cannot be
    observed and the battery checks exactly these two properties instead.
    """

    energy_identity_exact = True

    name = "moreau_links"
    description = ("Moreau-Giraldi-Gadelha N-link model (eq. moreau at the joints + torque-"
                   "free end + Fbalance0); banded block system; IDAS (rtol) or SBDF2 (dt)")
    paper_ref = "sec:numerics; moreau, Fbalance0, BCs0 (N-link model of Moreau et al. 2018)"

    def _torque_entries(self, add, k, row):
        # row of block k: joint j = k - 1 (j = 0: the total torque)
        add(row, self._col("T", k - 1), "one")
        add(row[1:], self._col("om", k[1:]), "-Nbeta")
        add(row[1:], self._col("om", k[1:] - 1), "Nbeta", k[1:] - 1)

    def _torque_values(self, geo, beta):
        n = self.n
        return {"-Nbeta": np.full(n, -n * beta), "Nbeta": np.full(n, n * beta)}

    def _torque_rhs(self, theta_hat, k0j, k0m, cat):
        n, th = self.n, theta_hat
        return cat([0.0 * th[:1], n * (th[1:] - th[:-1]) - k0j[1:n]])


def dense_rates(theta, t: float, forcing, gamma: float, where: str = "joints"):
    r"""The Moreau velocity system assembled densely (``numpy.linalg.solve``), for cross-checks.

    Every row written out with the cumulative sums (no auxiliary unknowns):
    :math:`\mathbf V_{k-1}=\mathbf V_0+h\sum_{i<k}\omega_i\mathbf e_{n,i}`, then
    :math:`\mathbf F_k,\tau_k` as in the module notes, the tail torque about a point
    :math:`\mathbf P` as :math:`\sum_k\tau_k+(\mathbf X_{k-1}-\mathbf P)\times\mathbf F_k` summed
    over the links beyond it (half a link for a midpoint).  ``where``: ``"joints"``
    (``moreau_links``) or ``"midpoints"`` (``moreau``).  O(N^3).
    """
    theta = np.asarray(theta, dtype=float)
    n = theta.size
    h = 1.0 / n
    g = gamma / (1.0 + gamma)
    et = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    en = np.stack([-et[:, 1], et[:, 0]], axis=1)
    X = np.concatenate([np.zeros((1, 2)), h * np.cumsum(et, axis=0)])
    # V_{k-1} as a linear map of u = (V0x, V0y, omega_1..omega_N): (N, 2, N+2)
    L = np.zeros((n, 2, n + 2))
    L[:, 0, 0] = L[:, 1, 1] = 1.0
    for k in range(1, n):
        L[k] = L[k - 1]
        L[k, :, 1 + k] += h * en[k - 1]
    Om = np.zeros((n, n + 2))
    Om[np.arange(n), 2 + np.arange(n)] = 1.0
    M = np.eye(2)[None] - g * et[:, :, None] * et[:, None, :]
    F = -h * np.einsum("kab,kbu->kau", M, L) - 0.5 * h * h * en[:, :, None] * Om[:, None, :]
    tau = -0.5 * h * h * np.einsum("ka,kau->ku", en, L) - h ** 3 / 3.0 * Om

    def tail_torque(P, first):
        arm = X[first:n] - P                                            # X_{k-1} - P
        return np.sum(tau[first:], axis=0) + np.sum(
            arm[:, 0, None] * F[first:, 1] - arm[:, 1, None] * F[first:, 0], axis=0)

    A = np.zeros((n + 2, n + 2))
    rhs = np.zeros(n + 2)
    A[:2] = np.sum(F, axis=0)
    kap = np.concatenate([[forcing.kappa0(0.0, t)], n * np.diff(theta), [forcing.kappa0(1.0, t)]])
    if where == "joints":
        for j in range(n):
            A[2 + j] = tail_torque(X[j], j)
            rhs[2 + j] = 0.0 if j == 0 else kap[j] - forcing.kappa0(j * h, t)
    elif where == "midpoints":
        for k in range(1, n + 1):
            P = X[k - 1] + 0.5 * h * et[k - 1]
            Vm = L[k - 1] + 0.5 * h * en[k - 1][:, None] * Om[k - 1][None, :]
            half = -h * h / 8.0 * (en[k - 1] @ Vm) - h ** 3 / 24.0 * Om[k - 1]
            A[1 + k] = half + (tail_torque(P, k) if k < n else 0.0)
            rhs[1 + k] = 0.5 * (kap[k - 1] + kap[k]) - forcing.kappa0((k - 0.5) * h, t)
    else:
        raise InputError(f"where must be 'joints' or 'midpoints', got {where!r}")
    u = np.linalg.solve(A, rhs)
    return u[:2], u[2:]
