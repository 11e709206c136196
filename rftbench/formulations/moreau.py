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
step (``tests/benchmarks/test_bench_moreau.py`` fits the slope of the time per step in N).  The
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

Two step modes.  ``dt=``: uniform steps; outputs off the step grid interpolated linearly
(:func:`~.base.step_grid`).  ``rtol=`` (default): the same scheme with variable steps
(:meth:`_MoreauBase._step`), local error by Milne's device against the quadratic extrapolant
(:meth:`_MoreauBase._error_estimate`), weights relative to the basepoint and to the size of
the shape (:meth:`_MoreauBase._error_scale`), step ratio at most 2 (VSBDF2 zero-stability),
first step :math:`10^{-8}` of the span, steps landing on every output time.  Why: a uniform
step does not resolve the initial layer of incompatible data (the semicircle's
:math:`\kappa\ne\kappa_0` at the ends), whose error survives as a rigid offset (measured,
semicircle N = 32 at t = 0.004: node error 4.6e-3 -> 7.1e-4 for dt = 4e-5 -> 2.5e-6, order
0.7 in dt, against a spatial error of 1.4e-4); the adaptive mode starts with tiny steps and
reached 1.4e-4 (the spatial error) with 121 steps at rtol = 1e-5.  Global error against a
rtol = 1e-12 run (wave, N = 32): 1.1, 2.2, 4.4, 9.2 in units of rtol for rtol = 1e-5..1e-8
(local error per step control: the global error grows like :math:`\mathrm{rtol}^{2/3}`).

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

import numpy as np
from scipy.linalg import lapack

from .._util import InputError, raise_if_interrupted
from ..model import Shape
from .base import Formulation, RawSolution, SolverFailure, Tuning, register, step_grid

__all__ = ["MoreauPrinted", "MoreauLinks", "dense_rates"]

class _MoreauBase(Formulation):
    r"""Shared machinery: link kinematics and tail recurrences as a banded system, SBDF2 driver,
    output.  Subclasses give the torque rows (:meth:`_torque_rows`)."""

    step_modes = frozenset({"dt", "rtol"})
    default_mode = "rtol"
    time_order = 2.0
    #: first step of the adaptive mode, as a fraction of the span (grown by the controller)
    initial_step = 1e-8
    #: default ``atol`` as a multiple of ``rtol``: the shape of a nearly straight fibre is
    #: small, and the error control is absolute there (:meth:`_error_scale`)
    atol_factor = 1e-3
    #: largest step ratio of the adaptive mode (VSBDF2 is zero-stable for ratios < 1 + sqrt 2)
    max_step_ratio = 2.0
    space_order = 2.0
    min_n = 4
    has_tension = False
    #: battery ladders, measured with ``check_formulation(cls, quick=True)`` (N = 8..128 wave
    #: differences 9.8e-4, 2.4e-4, 6.1e-5, 1.5e-5 for moreau_links at rtol 1e-9: slope 2.01;
    #: SBDF2 curvature slopes 2.00 on dt = 0.17/100..0.17/1600; decay-rate orders from
    #: successive differences 2.01 (moreau), 4.15 (moreau_links) at rtol 1e-9, Richardson
    #: limits within 3.4e-7 of 2 lambda_1: rtol_fine = 1e-9 resolves the decay rate, no
    #: tighter tolerance is needed).  These are the ladders Tuning.default derives for a
    #: second-order method with both step modes; declared so the measurements stand here.
    #: Measured failure (a property of the controller, not of the ladder): tolerance
    #: proportionality of moreau_links, case 6 N = 32, errors 16..300 rtol over rtol = 1e-5..1e-9,
    #: slope 0.68 (local error per step: global error ~ rtol^(2/3))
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

    def _torque_rhs(self, theta_hat, t) -> np.ndarray:  # pragma: no cover - abstract
        """Right-hand side of the N torque rows."""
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
                         "flat": flat, "size": size, "torque_rows": row}
        return self._pat

    def _values(self, theta, beta) -> dict:
        """Per-link value columns of the block system at the geometry ``theta``."""
        n, h = self.n, 1.0 / self.n
        c, s = np.cos(theta), np.sin(theta)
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
        v = self._values(theta, beta)
        table = np.stack([v[x] for x in p["names"]], axis=1)          # (N, keys)
        lo, up = p["band"]
        ab = np.zeros((2 * lo + up + 1, p["size"]), order="F")
        ab.flat[p["flat"]] = table[p["gather"]]
        rhs = np.zeros(p["size"])
        rhs[p["torque_rows"]] = self._torque_rhs(theta_hat, t)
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

    @staticmethod
    def _error_scale(y_old, y_new, rtol, atol):
        r"""Error weights: :math:`a+r\max(|\mathbf X_0^n|,|\mathbf X_0^{n+1}|)` for the
        basepoint and, for every angle, :math:`a+r\max_k|\theta_k-\bar\theta|` (the size of
        the shape, :math:`\bar\theta` the mean angle).  Relative to the shape, not to
        :math:`|\theta_k|`: the weights do not change under a rotation, and a nearly straight
        fibre is controlled relative to its small deviation (the semicircle relaxes to a line
        at :math:`\theta\approx\pi/2`: weights :math:`r|\theta_k|` gave its late decay rate
        a time error of 1.5e-4 at rtol = 1e-9, against 5e-6 with these weights; measured)."""
        sx = atol + rtol * np.maximum(np.abs(y_old[0]), np.abs(y_new[0]))
        amp = max(np.max(np.abs(y[1] - np.mean(y[1]))) for y in (y_old, y_new))
        return np.concatenate([sx, np.full(y_new[1].size, atol + rtol * amp)])

    @staticmethod
    def _error_estimate(t_new, y_new, hist, scale):
        r"""Weighted RMS local error of a VSBDF2 step (Milne's device).

        With the quadratic extrapolant :math:`P` through the last three accepted points and
        the step sizes :math:`h=h_n`, :math:`h_p=h_{n-1}`, :math:`h_{pp}=h_{n-2}`,
        :math:`r=h/h_p`, a cubic gives the local errors :math:`y-P=E_p\,y'''`,
        :math:`E_p=h(h+h_p)(h+h_p+h_{pp})/6`, and :math:`y-y^{n+1}=L\,y'''`,
        :math:`L=-h^3(1+r)^2/(6r(1+2r))` (:math:`r=1`: :math:`-2h^3/9`), so the local error is
        :math:`\frac{|L|}{E_p+|L|}\,|y^{n+1}-P|` (:math:`r=1`: :math:`\tfrac{2}{11}`).
        """
        (t2, *y2), (t1, *y1), (t0, *y0) = hist[-3], hist[-2], hist[-1]
        tt = (t2, t1, t0)
        w = [np.prod([(t_new - tt[m]) / (tt[q] - tt[m]) for m in range(3) if m != q])
             for q in range(3)]
        h, hp, hpp = t_new - t0, t0 - t1, t1 - t2
        r = h / hp
        L = h ** 3 * (1.0 + r) ** 2 / (6.0 * r * (1.0 + 2.0 * r))
        Ep = h * (h + hp) * (h + hp + hpp) / 6.0
        c = L / (Ep + L)
        diff = np.concatenate([y_new[q] - (w[0] * y2[q] + w[1] * y1[q] + w[2] * y0[q])
                               for q in range(2)])
        return c * float(np.sqrt(np.mean((diff / scale) ** 2)))

    def _solve_impl(self, shape, t0, t_end, t_eval, dt, rtol, atol, progress):
        t_out = np.asarray(t_eval, dtype=float)
        outs = []
        hist = [(t0, np.asarray(shape.X0, dtype=float).copy(), self._initial_theta(shape))]
        adaptive = rtol is not None
        if adaptive:
            atol = self.atol_factor * rtol if atol is None else atol
            h = dt if dt is not None else self.initial_step * (t_end - t0)
        else:
            n_steps, h_fixed = step_grid(t0, t_end, t_eval, dt)

        def emit(old):
            """Outputs up to the newest step: its value on the grid, else linear interpolation
            from ``old`` (fixed-step mode only: the adaptive mode lands on every output)."""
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
        tcur, step = t0, 0
        try:
            while step < n_steps if not adaptive else tcur < t_end - 1e-12 * max(1.0, abs(t_end)):
                raise_if_interrupted()        # Ctrl-C inside an interruptible block: stop here
                if not adaptive:
                    step += 1
                    t_new = t0 + step * h_fixed if step < n_steps else t_end
                    y = self._step(t_new, t_new - tcur, hist)
                else:
                    nxt = t_out[len(outs)] if len(outs) < t_out.size else t_end
                    h = min(h, nxt - tcur)
                    if nxt - tcur - h < 1e-3 * h:
                        h = nxt - tcur
                    if h <= 1e-14 * max(1.0, abs(tcur)):
                        raise SolverFailure(f"{self.name}: step size underflow at t={tcur:.6g}")
                    t_new = tcur + h
                    y = self._step(t_new, h, hist)
                    h_next = h            # the first two steps: too few points to estimate
                    if len(hist) >= 3:
                        scale = self._error_scale(hist[-1][1:], y, rtol, atol)
                        err = self._error_estimate(t_new, y, hist, scale)
                        fac = 0.9 * max(err, 1e-10) ** (-1.0 / 3.0)
                        if err > 1.0:
                            self.counters.rejected_steps += 1
                            h = h * max(0.2, min(0.9, fac))
                            continue
                        h_next = h * min(self.max_step_ratio, max(0.2, fac))
                old = hist[-1]
                hist = (hist + [(t_new, y[0], y[1])])[-3:]
                tcur = t_new
                self.counters.steps += 1
                emit(old)
                if adaptive:
                    h = h_next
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
    """

    name = "moreau"
    description = ("Moreau form as printed: eq. moreau at the N midpoints + Fbalance0; exact "
                   "link integrals, banded O(N) solve, SBDF2 fixed step (dt)")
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

    def _torque_rhs(self, theta_hat, t):
        n = self.n
        ends = self._kappa0_at("joints", t)
        kap_hat = np.concatenate([ends[:1], n * np.diff(theta_hat), ends[-1:]])
        return 0.5 * (kap_hat[:-1] + kap_hat[1:]) - self._kappa0_at("mid", t)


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
    peer integrates with MATLAB ``ode15s`` (variable-order NDF on the dense system); here
    SBDF2 with a fixed step.

    Orders: second order in space (node curvature and the polygon are :math:`O(h^2)`; measured
    in ``tests/verification/test_formulations.py``), second order in time.
    """

    name = "moreau_links"
    description = ("Moreau-Giraldi-Gadelha N-link model (eq. moreau at the joints + torque-"
                   "free end + Fbalance0); banded O(N) solve, SBDF2 fixed step (dt)")
    paper_ref = "sec:numerics; moreau, Fbalance0, BCs0 (N-link model of Moreau et al. 2018)"

    def _torque_entries(self, add, k, row):
        # row of block k: joint j = k - 1 (j = 0: the total torque)
        add(row, self._col("T", k - 1), "one")
        add(row[1:], self._col("om", k[1:]), "-Nbeta")
        add(row[1:], self._col("om", k[1:] - 1), "Nbeta", k[1:] - 1)

    def _torque_values(self, geo, beta):
        n = self.n
        return {"-Nbeta": np.full(n, -n * beta), "Nbeta": np.full(n, n * beta)}

    def _torque_rhs(self, theta_hat, t):
        n = self.n
        rhs = np.zeros(n)
        rhs[1:] = n * np.diff(theta_hat) - self._kappa0_at("joints", t)[1:-1]
        return rhs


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
