r"""Direct collocation in time of the periodic orbit, assembled as one sparse square system.

Transcription (kept apart from :class:`~.problem.PeriodicFilamentProblem`, rockit style):
:math:`[0,T]` is split into :math:`K` equal intervals of length :math:`h=T/K`; on interval
:math:`k` the state is a polynomial of degree :math:`d` through the interval start
:math:`x_{k,0}` and the collocation points :math:`t_{k,j}=(k+\tau_j)h`, :math:`j=1..d`
(``casadi.collocation_points(d, scheme)``: Gauss–Legendre or right Radau IIA).  Unknowns are
:math:`x_{k,j}` (:math:`j=0..d`) and the algebraic :math:`z_{k,j}` (:math:`j=1..d`).  With the
Lagrange basis :math:`L_r` on :math:`\{0,\tau_1..\tau_d\}`:

.. math::

    \sum_{r=0}^d \dot L_r(\tau_j)\,x_{k,r} - h\,f(x_{k,j},z_{k,j},p(t_{k,j})) &= 0, \\
    g(x_{k,j},z_{k,j},p(t_{k,j})) &= 0, \\
    x_{k+1,0} - \textstyle\sum_r L_r(1)\,x_{k,r} &= 0\quad(k<K-1),

closed by the **shape periodicity** :math:`\bar\kappa_{0,0}=\bar\kappa(T)` (the end value of
interval :math:`K-1`) and the **gauge** :math:`\theta_0(0)=0,\ \mathbf X_0(0)=0`.  The rigid
motion is not periodic: :math:`\theta_0(T)` is the rotation and :math:`\mathbf X_0(T)` the
displacement per period, both in the body frame of :math:`t=0` (basepoint tangent
:math:`\mathbf e_t(0,0)=(1,0)` by the gauge).  The system is square.

Variable and equation ordering is interval-major (block-sparse): block :math:`k` holds
:math:`x_{k,0}, (x_{k,1},z_{k,1}),\dots,(x_{k,d},z_{k,d})` and the equations are ordered the
same way, so the Jacobian is block-bidiagonal plus the periodic corner block.

Scaling.  The collocation residuals carry :math:`h\,\partial_s^4` with
:math:`\|\partial_s^4\|=O(N^8)` on Chebyshev nodes (:math:`O(N^4)` for finite differences).
Each equation is divided by the :math:`\infty`-norm of its Jacobian row at the initial guess
(row equilibration), so a scaled residual is relative to the largest term of its equation
and its round-off floor is :math:`O(10^{-16})` independent of :math:`N, K`.
``constraint_violation`` is the max-norm of this scaled residual.

Parameters as data (issue 14).  Nothing built depends on the forcing, on :math:`\gamma` or on
:math:`\omega`: the parameter vector of every built function is
:math:`p=(p(t_{k,j})_{k,j},\ \gamma,\ h)` (:meth:`PeriodicCollocation.parameters`) — the
forcing data at the collocation points, the drag ratio (an input of the DAE,
:meth:`~.problem.PeriodicFilamentProblem.parametric_dae`) and the interval length
:math:`h=T/K=2\pi/(\omega K)`, the only place :math:`\omega` enters besides the (numeric)
forcing data and time nodes — and the row equilibration is a runtime input :math:`s`.
:func:`cached_transcription` therefore keys on :math:`(N,K,d,\text{scheme})` only and
re-points a hit with :meth:`PeriodicCollocation.set_forcing`.  At :math:`\gamma=1,\omega=2\pi`
the residual is bitwise the former build's (one Jacobian entry in ~1e4 differs by an ulp: CasADi
folds a numeric :math:`\gamma` differently), case 6 speeds 5e-15 - 3e-14 relative.  Measured
(CPU, one BLAS thread, 2 shared cores): case 6 at N = K = 24 over five :math:`\gamma`
0.29 s per point before (a build each), 0.125 s after the first (0.30 s, the one build);
16 x 16 (``test_bench_periodic_cached_parameter_sweep``, same run) ratio cached/fresh 0.25
over :math:`\gamma`, 0.29 over :math:`\omega`.

Jacobian.  CasADi's AD of the mapped MX residual was the bottleneck (0.6 s per evaluation at
N = K = 32); instead the dense pointwise Jacobian blocks are evaluated by one mapped SX
function and scattered into the global sparsity by a constant sparse matrix
(:meth:`PeriodicCollocation._structure`), 20x faster and exact (checked against AD).  It is
handed to ``rootfinder`` as ``jacobian_function`` and to IPOPT as the ``custom_jacobian`` of
the scaled residual.

Solvers (measured, case 6, eps = 1, Radau d = 3, from the linear-theory guess, on 2 cores
shared with other jobs (load average 2-5), so wall times are noisy; "same run" marks solves
measured in one process one after the other):

=============  ============================  ============================  =====================
N = K          Newton (``rootfinder``,       IPOPT, ``hessian='zero'``     IPOPT, limited-memory
               MUMPS)                        (default)                     (the former default)
=============  ============================  ============================  =====================
16             3 it, 0.15-0.54 s             2 it, 0.15-0.55 s (same run)  --
32             3 it, 1.4 s                   --                            2 it, 0.9-3.4 s
40             3 it, ~2.5 s                  2 it, 3.4 s                   3 it, 6.2-9.7 s
48             --                            2 it, 3.7-4.0 s               2 it, 4.8 s
64             3 it, 7.0 s then 1.8 s        2 it, 7.8 s then 6.9 s        killed after 300 s
               (same run)                    (same run)                    in iteration 0,
                                                                             2.7 GB
64, benchmark  3 it, 7.2 s / 12.6 s          2 it, 16.2 s / 28.6 s         --
=============  ============================  ============================  =====================

(28 992 unknowns at N = K = 64; the benchmark rows are two runs of
``test_bench_periodic_ipopt_vs_newton[N64-K64]``, IPOPT/Newton = 2.25 and 2.28.  IPOPT at 64
alone: 6.0 s wall, 8.2 s CPU, 1.2 GB peak.  Rows 32/40 Newton and the upper ends of the
limited-memory ranges are earlier measurements.) IPOPT and Newton mean speeds agree to 4e-15
relative (16 and 64).  Newton's linear solver: MUMPS 1.7 s per factorisation at N = K = 64 vs
'csparse' 7.6 s and 'qr' slower still (scipy's SuperLU: 1.1 s); the line search of CasADi's
Newton is switched off (with it, step lengths 1/8-1/4 took 12 iterations instead of 3).
Newton stays the default.

IPOPT's Hessian.  The problem handed to IPOPT is a feasibility NLP (objective 0, equality
constraints = scaled residual), whose KKT matrix is :math:`[W, J^T; J, 0]` of order
:math:`2n_w`.  With the limited-memory quasi-Newton :math:`W=\sigma I` (:math:`\sigma=1`) the
step solves :math:`J^T\Delta\lambda=-\sigma\Delta x`: the multipliers are spurious and of size
:math:`\|J^{-T}\|\,\|\Delta x\|` (measured norm of the KKT solution 1.2e6 at N = K = 24,
1.2e10 at 64, for a Newton step of norm 2e-2).  IPOPT's iterative refinement measures the
residual relative to that norm: at 24 the ratio is 2e-9 (> ``residual_ratio_max`` = 1e-10), so
MUMPS' pivot tolerance is raised 1e-6 -> 1e-3 and the system refactorised (at 48 again in
iteration 1, to 3.2e-2; up to 3 factorisations per iteration at 40); at 40 one of these
refactorisations had 28 108 delayed pivots instead of 51 (14.3 M instead of 4.7 M factor
entries, 2.7 s instead of 0.16 s); at 64 the ratio is 0.33: refinement fails, the pivot
tolerance is raised, then the system is declared singular and refactorised with
:math:`\delta_c=1.5\cdot10^{-11}` -- that factorisation did not finish in 4 min and took the
process to 2.7 GB (the normal one at this size: 17.6 M entries, 1.7-4.9 s, 218 MB used).  So
it is neither the ordering (one symbolic analysis, reused) nor CasADi, but the conditioning of
the KKT system that the quasi-Newton :math:`W` creates (confirmation: limited-memory with
``residual_ratio_max`` 0.5 and ``residual_ratio_singular`` 1 converges at 64 in 2 iterations,
8.8 s).  The exact Hessian of this NLP is zero (see
:meth:`PeriodicCollocation._zero_hessian`): with :math:`W=0` the multipliers stay 0, the KKT
solve is Newton's step (solution norm 2.1e-2 at 24, residual ratio 3e-18 after one refinement
step), one MUMPS factorisation per iteration (N = K = 64: METIS analysis 2.1 s, factorisation
2.1-4.8 s, 5.9 GFlop, 17.6 M entries, 221 delayed pivots, three Jacobian evaluations 1.25 s
each).  MUMPS' METIS ordering (``mumps_pivot_order`` 5) is kept: at N = K = 48 with the zero
Hessian it took 3.7 s, PORD (4) 4.9 s, automatic (7) 13.9 s, QAMD (6) 19.2 s, AMD (0) 23.7 s,
AMF (2) 31.5 s.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from functools import lru_cache

import casadi as ca
import numpy as np

from .._util import InputError, NumericFunction, SolverCache, Status, quiet_c_output, raise_if_interrupted
from .problem import PeriodicFilamentProblem

__all__ = ["Collocation", "PeriodicCollocation", "PeriodicSolution", "SCHEMES", "SOLVERS",
           "IPOPT_HESSIANS", "cached_transcription", "clear_transcription_cache", "collocation_method",
           "TRANSCRIPTION_CACHE_SIZE"]

SCHEMES = ("legendre", "radau")
SOLVERS = ("newton", "ipopt")
#: IPOPT Hessian modes: ``zero`` (exact for the feasibility NLP, the default) or IPOPT's
#: ``limited-memory`` quasi-Newton (kept for comparison; see the module docstring).
IPOPT_HESSIANS = ("zero", "limited-memory")


@dataclass(frozen=True)
class Collocation:
    r"""Collocation method: ``intervals`` :math:`K`, ``degree`` :math:`d`, ``scheme``.

    Attributes (computed, validated in ``__post_init__``)
    ----------
    tau : ndarray (d+1,)
        :math:`0,\tau_1..\tau_d`.
    C : ndarray (d+1, d+1)
        :math:`C_{r,j}=\dot L_r(\tau_j)`.
    D : ndarray (d+1,)
        :math:`L_r(1)` (end-point extrapolation).
    A, b : ndarray (d, d), (d,)
        Butcher matrix :math:`A_{jl}=\int_0^{\tau_j}\ell_l` and weights
        :math:`b_l=\int_0^1\ell_l` of the collocation points' Lagrange basis :math:`\ell_l`.
    """

    intervals: int
    degree: int = 3
    scheme: str = "radau"
    tau: np.ndarray = field(init=False, repr=False, compare=False)
    C: np.ndarray = field(init=False, repr=False, compare=False)
    D: np.ndarray = field(init=False, repr=False, compare=False)
    A: np.ndarray = field(init=False, repr=False, compare=False)
    b: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        if int(self.intervals) != self.intervals or not 2 <= self.intervals <= 4096:
            raise InputError(f"intervals must be an integer in [2, 4096], got {self.intervals!r}")
        if int(self.degree) != self.degree or not 1 <= self.degree <= 9:
            raise InputError(f"degree must be an integer in [1, 9], got {self.degree!r}")
        if self.scheme not in SCHEMES:
            raise InputError(f"scheme must be one of {', '.join(SCHEMES)}, got {self.scheme!r}")
        object.__setattr__(self, "intervals", int(self.intervals))
        object.__setattr__(self, "degree", int(self.degree))
        d = self.degree
        tau = np.concatenate([[0.0], np.asarray(ca.collocation_points(d, self.scheme))])
        C = np.zeros((d + 1, d + 1))
        D = np.zeros(d + 1)
        for r in range(d + 1):
            L = np.poly1d([1.0])
            for q in range(d + 1):
                if q != r:
                    L *= np.poly1d([1.0, -tau[q]]) / (tau[r] - tau[q])
            D[r] = L(1.0)
            C[r] = np.polyder(L)(tau)
        A = np.zeros((d, d))
        b = np.zeros(d)
        pts = tau[1:]
        for l in range(d):
            ell = np.poly1d([1.0])
            for q in range(d):
                if q != l:
                    ell *= np.poly1d([1.0, -pts[q]]) / (pts[l] - pts[q])
            I = np.polyint(ell)
            b[l] = I(1.0) - I(0.0)
            A[:, l] = I(pts) - I(0.0)
        # consistency: C differentiates constants to zero and the weights integrate 1, to
        # round-off relative to the size of the terms.  The monomial-basis construction loses
        # accuracy with d (measured: max |sum_r C_rj| / sum_r |C_rj| = 4e-16 at d = 3, 3.0e-12
        # (radau) and 3.8e-12 (legendre) at d = 9; |sum b - 1| = 2e-16 at d = 3, 3.6e-12 and
        # 3.1e-12 at d = 9): the former absolute 1e-10 on the sums of C (terms up to 4e2) and
        # 1e-12 on sum b refused radau 9 and legendre 8, 9, which the validation accepts
        if not (np.all(np.abs(C.sum(axis=0)) <= 1e-11 * np.abs(C).sum(axis=0))
                and abs(b.sum() - 1.0) <= 1e-11):
            raise InputError("inconsistent collocation coefficients")
        for name, v in (("tau", tau), ("C", C), ("D", D), ("A", A), ("b", b)):
            v.setflags(write=False)
            object.__setattr__(self, name, v)

    @property
    def declared_order(self) -> int:
        r"""Classical superconvergent order at the mesh points: :math:`2d` (Gauss–Legendre),
        :math:`2d-1` (Radau IIA).  See the tests for what is measured on this stiff problem."""
        return 2 * self.degree if self.scheme == "legendre" else 2 * self.degree - 1

    @property
    def stage_order(self) -> int:
        return self.degree


@dataclass
class PeriodicSolution:
    r"""Result of a periodic solve.

    ``status`` (a :class:`rftbench._util.Status` word) is ``"success"`` only if the solver
    reported success *and* the scaled constraint violation is below the tolerance; otherwise
    ``"failed"`` (numbers are still
    present but must not be used as results).  Quantities are defined in
    :meth:`PeriodicCollocation.outputs`.
    """

    status: str
    solver: str
    return_status: str
    iterations: int
    constraint_violation: float
    tolerance: float
    wall_time_s: float
    outputs: dict
    orbit: dict
    w: np.ndarray = field(repr=False)
    amplitude: float = 1.0
    continuation: list = field(default_factory=list)

    @property
    def converged(self) -> bool:
        return self.status == Status.SUCCESS


class PeriodicCollocation:
    """The assembled collocation system of one problem and one method (build once, solve often).

    Parameters
    ----------
    problem : PeriodicFilamentProblem
    method : Collocation
    """

    def __init__(self, problem: PeriodicFilamentProblem, method: Collocation):
        self.problem, self.method = problem, method
        K, d = method.intervals, method.degree
        nx, nz = problem.nx, problem.nz
        self.K, self.d, self.nx, self.nz = K, d, nx, nz
        self.nb = self.block_size(nx, nz, d)
        self.nw = self.nb * K
        #: length of the forcing data part of :meth:`parameters` (``np_`` per collocation point)
        self.n_forcing = problem.np_ * K * d
        self._set_times()
        self._build()
        self._solvers = {}
        self.set_forcing(problem.forcing, problem.params)

    def _set_times(self) -> None:
        """Interval length :math:`h=T/K` and the time nodes at the problem's current period."""
        K, d, tau = self.K, self.d, self.method.tau
        self.h = self.problem.period / K
        # times of the collocation points, j-major order (column (j-1)*K + k)
        self.t_coll = np.concatenate([(np.arange(K) + tau[j]) * self.h for j in range(1, d + 1)])
        self.t_start = np.arange(K) * self.h

    def set_forcing(self, forcing, params=None) -> None:
        r"""Use the transcription (built once) for another forcing and, with ``params``,
        another :math:`\gamma` and :math:`\omega`.

        The symbolic graph depends on the discretisation only: the forcing data, :math:`\gamma`
        and the interval length :math:`h=T/K` are the parameter vector :meth:`parameters` and
        the row equilibration is a runtime input, so this resets only numeric data — the
        parameters (``problem.forcing``, ``problem.params``), the time nodes, the unit forcing
        data at the collocation times, the linear-theory guess and the row scaling (set again
        by the next :meth:`equilibrate`, at the same point a fresh instance would choose).
        ``params=None`` keeps the current parameters, and then ``forcing.omega`` must equal
        their :math:`\omega` (``InputError`` otherwise).

        State: every numeric entry point (:meth:`parameters`, :meth:`solve`, :meth:`outputs`,
        ...) reads the parameters set here, and every built function receives them as inputs
        (nothing is folded in), so after this call no result refers to the previous
        :math:`\gamma,\omega`.  An instance holds one parameter set at a time: it is not
        thread-safe (share it between processes, not threads; GUIDE §6).
        """
        if params is None:
            if not math.isclose(forcing.omega, self.problem.params.omega, rel_tol=1e-12):
                raise InputError(f"forcing.omega={forcing.omega} differs from the transcription's "
                                 f"omega={self.problem.params.omega}")
            params = self.problem.params
        self.problem.set_data(forcing, params)
        self._set_times()
        self._P1 = self.problem.forcing_data(self.t_coll)   # unit-amplitude forcing data
        self._lin = None
        self.row_scale = None

    @staticmethod
    def block_size(nx: int, nz: int, degree: int) -> int:
        """Unknowns of one interval, :math:`n_x+d(n_x+n_z)` (its start state and the
        differential and algebraic states at its ``degree`` collocation points)."""
        return nx + degree * (nx + nz)

    # ---------------------------------------------------------------------------------------
    def _build(self):
        K, d, nx, nz, nb = self.K, self.d, self.nx, self.nz, self.nb
        C, D = self.method.C, self.method.D
        prob = self.problem
        w = ca.MX.sym("w", self.nw)
        npar = self.n_forcing
        pv = ca.MX.sym("p", npar + 2)          # forcing data, gamma, h (see parameters)
        P = ca.reshape(pv[:npar], prob.np_, K * d)
        gam, h = pv[npar], pv[npar + 1]
        Wm = ca.reshape(w, nb, K)
        Xr = [Wm[0:nx, :]]
        Zr = []
        for j in range(d):
            off = nx + j * (nx + nz)
            Xr.append(Wm[off:off + nx, :])
            Zr.append(Wm[off + nx:off + nx + nz, :])
        F = prob.parametric_dae().map(K * d)
        ode, alg = F(ca.horzcat(*Xr[1:]), ca.horzcat(*Zr), P, gam)
        Xend = sum(D[r] * Xr[r] for r in range(d + 1))
        m = prob.n_kappa
        first = ca.vertcat(Xr[0][0:m, 0] - Xend[0:m, K - 1], Xr[0][m:nx, 0])
        cont = ca.horzcat(first, Xr[0][:, 1:K] - Xend[:, 0:K - 1]) if K > 1 else first
        rows = [cont]
        for j in range(1, d + 1):
            coll = sum(C[r, j] * Xr[r] for r in range(d + 1)) - h * ode[:, (j - 1) * K:j * K]
            rows += [coll, alg[:, (j - 1) * K:j * K]]
        G = ca.reshape(ca.vertcat(*rows), self.nw, 1)
        self._w, self._p, self._G = w, pv, G
        self._s = ca.MX.sym("s", self.nw)          # row scaling, a runtime input
        self.residual = ca.Function("periodic_residual", [w, pv], [G])
        self._end_rigid = ca.Function("end_rigid", [w], [Xend[m:nx, K - 1]])
        self._dae_map = F

    def jacobian(self) -> ca.Function:
        """``Function(w, p) -> dG/dw`` (sparse, unscaled), assembled from dense pointwise blocks."""
        if not hasattr(self, "_jac_unscaled"):
            self._jac_unscaled = self._jacobians(np.ones(self.nw))[0]
        return self._jac_unscaled

    def _structure(self):
        r"""Constant maps from pointwise Jacobian blocks to the global sparse Jacobians.

        Returns ``(jb, parts)``: the mapped block function of ``(x, z, p, gamma)`` (outputs
        the nonzeros of :math:`\partial(f,g)/\partial(x,z)` and :math:`\partial(f,g)/\partial p`
        at every collocation point), and for each global Jacobian ``(sparsity, M, row of each
        nonzero, ode)`` with a constant sparse ``M``:
        ``nonzeros(J) = M @ [c * block nonzeros; 1]`` (duplicates summed), where the factor
        ``c`` is :math:`-h` on the block nonzeros of rows :math:`f` (``ode``, a boolean mask of
        one block's nonzeros) and 1 on those of :math:`g`: :math:`h` is a runtime parameter
        (:meth:`parameters`), applied in :meth:`_jacobians`.
        """
        if hasattr(self, "_struct"):
            return self._struct
        import scipy.sparse as sps

        prob, K, d, nx, nz, nb = self.problem, self.K, self.d, self.nx, self.nz, self.nb
        C, D = self.method.C, self.method.D
        npar = prob.np_
        xs, zs, qs, gs = ca.SX.sym("x", nx), ca.SX.sym("z", nz), ca.SX.sym("q", npar), ca.SX.sym("g")
        ode, alg = prob.parametric_dae()(xs, zs, qs, gs)
        F = ca.vertcat(ode, alg)
        Jxz = ca.jacobian(F, ca.vertcat(xs, zs))
        Jq = ca.jacobian(F, qs)
        blk = ca.Function("dae_blocks", [xs, zs, qs, gs], [Jxz, Jq])
        jb = blk.map(K * d)

        m = prob.n_kappa
        pts = np.arange(K * d)
        kk, jj = pts % K, pts // K + 1                  # point (k, j) <-> map column (j-1) K + k
        base = kk * nb + nx + (jj - 1) * (nx + nz)      # index of x_{k,j}[0]; z_{k,j} follows
        out = []
        for Jsym, ncol_g, is_w in ((Jxz, self.nw, True), (Jq, npar * K * d, False)):
            sp = Jsym.sparsity()
            rows_b, cols_b = (np.asarray(a) for a in sp.get_triplet())
            nnzb = sp.nnz()
            one = K * d * nnzb
            R = [(base[:, None] + rows_b[None, :]).ravel()]
            Cc = [((base[:, None] + cols_b[None, :]) if is_w
                   else (pts[:, None] * npar + cols_b[None, :])).ravel()]
            Src = [np.arange(one)]
            Val = [np.ones(one)]         # times -h (rows f) or 1 (rows g) in _jacobians
            if is_w:                     # constant parts: collocation C, continuity, periodicity
                cr, cc, cv = [], [], []
                ix = np.arange(nx)
                for k in range(K):
                    x0k = k * nb + ix
                    cr.append(x0k); cc.append(x0k); cv.append(np.ones(nx))
                    rows_c = ix if k > 0 else ix[:m]
                    kp = K - 1 if k == 0 else k - 1
                    for r in range(d + 1):
                        if D[r] != 0.0:
                            src = kp * nb + (rows_c if r == 0 else nx + (r - 1) * (nx + nz) + rows_c)
                            cr.append(k * nb + rows_c); cc.append(src); cv.append(np.full(len(rows_c), -D[r]))
                    for j in range(1, d + 1):
                        rowj = k * nb + nx + (j - 1) * (nx + nz) + ix
                        for r in range(d + 1):
                            if C[r, j] != 0.0:
                                src = k * nb + (ix if r == 0 else nx + (r - 1) * (nx + nz) + ix)
                                cr.append(rowj); cc.append(src); cv.append(np.full(nx, C[r, j]))
                cr, cc, cv = (np.concatenate(a) for a in (cr, cc, cv))
                R.append(cr); Cc.append(cc); Src.append(np.full(len(cr), one)); Val.append(cv)
            R, Cc, Src, Val = (np.concatenate(a) for a in (R, Cc, Src, Val))
            # global sparsity (CCS) and the gather-sum matrix
            pat = sps.csc_matrix((np.ones(len(R)), (R, Cc)), shape=(self.nw, ncol_g))
            pat.sum_duplicates()
            pat.sort_indices()
            spg = ca.Sparsity(self.nw, ncol_g, pat.indptr.tolist(), pat.indices.tolist())
            lookup = sps.csc_matrix((np.arange(1, pat.nnz + 1), pat.indices, pat.indptr), shape=pat.shape)
            pos = np.asarray(lookup[R, Cc]).ravel() - 1
            M = sps.csc_matrix((Val, (pos, Src)), shape=(pat.nnz, one + 1))
            Mdm = ca.DM(ca.Sparsity(M.shape[0], M.shape[1], M.indptr.tolist(), M.indices.tolist()),
                        M.data)
            out.append((spg, Mdm, pat.indices.copy(), rows_b < nx))
        self._struct = (jb, out)
        return self._struct

    def _theta_jacobian(self):
        r""":math:`\partial G/\partial(\gamma,h)` (``nw x 2``, sparse MX of the symbols ``w, p``).

        Only the collocation rows depend on them: :math:`-h\,\partial f/\partial\gamma`,
        :math:`\partial g/\partial\gamma` and :math:`-f` at each collocation point (a mapped SX
        function of its own, so evaluations that need only :math:`\partial G/\partial w` do
        not pay for it).  Used where CasADi differentiates the scaled residual with respect
        to all of ``p`` (its ``custom_jacobian``)."""
        if hasattr(self, "_jtheta"):
            return self._jtheta
        prob, K, d, nx, nz, nb = self.problem, self.K, self.d, self.nx, self.nz, self.nb
        xs, zs, qs, gs = (ca.SX.sym("x", nx), ca.SX.sym("z", nz), ca.SX.sym("q", prob.np_),
                          ca.SX.sym("g"))
        ode, alg = prob.parametric_dae()(xs, zs, qs, gs)
        ft = ca.Function("dae_theta_blocks", [xs, zs, qs, gs],
                         [ca.densify(ca.jacobian(ca.vertcat(ode, alg), gs)), ca.densify(ode)]).map(K * d)
        pts = np.arange(K * d)
        base = (pts % K) * nb + nx + (pts // K) * (nx + nz)    # x_{k,j}[0] of map column pts
        order = np.argsort(base)
        Wm = ca.reshape(self._w, nb, K)
        Xs = [Wm[nx + j * (nx + nz):nx + j * (nx + nz) + nx, :] for j in range(d)]
        Zs = [Wm[nx + j * (nx + nz) + nx:nx + (j + 1) * (nx + nz), :] for j in range(d)]
        npar = self.n_forcing
        P = ca.reshape(self._p[:npar], prob.np_, K * d)
        h = self._p[npar + 1]
        Bg, Bf = ft(ca.horzcat(*Xs), ca.horzcat(*Zs), P, self._p[npar])
        Bg, Bf = Bg[:, order.tolist()], Bf[:, order.tolist()]
        vg = ca.vec(ca.vertcat(-h * Bg[:nx, :], Bg[nx:, :]))
        vh = ca.vec(-Bf)
        rg = (base[order][:, None] + np.arange(nx + nz)[None, :]).ravel()
        rh = (base[order][:, None] + np.arange(nx)[None, :]).ravel()
        sp = ca.Sparsity(self.nw, 2, [0, rg.size, rg.size + rh.size], np.concatenate([rg, rh]).tolist())
        self._jtheta = (ca.MX(sp, ca.vertcat(vg, vh)), np.concatenate([rg, rh]))
        return self._jtheta

    def _jacobians(self, row_scale=None):
        r"""(dG/dw, dG/dp) as MX expressions of (w, p) (dG/dp: the forcing data part of p, the
        first :attr:`n_forcing` entries; :meth:`_theta_jacobian` has the rest) and, with
        ``row_scale=None``, of the
        row-scale symbol :math:`s` (rows multiplied by :math:`s_i`; :attr:`_s`); with
        ``row_scale`` given (numbers), by those constants."""
        jb, parts = self._structure()
        K, d, nx, nz = self.K, self.d, self.nx, self.nz
        if not hasattr(self, "_blocks"):
            Wm = ca.reshape(self._w, self.nb, K)
            Xs = [Wm[nx + j * (nx + nz):nx + j * (nx + nz) + nx, :] for j in range(d)]
            Zs = [Wm[nx + j * (nx + nz) + nx:nx + (j + 1) * (nx + nz), :] for j in range(d)]
            npar = self.n_forcing
            P = ca.reshape(self._p[:npar], self.problem.np_, K * d)
            h = self._p[npar + 1]
            Bxz, Bq = jb(ca.horzcat(*Xs), ca.horzcat(*Zs), P, self._p[npar])
            self._blocks = []
            for B, (sp, M, rows, ode) in zip((Bxz, Bq), parts):
                # -h on the f rows, 1 on the g rows (exactly: 1 * (-h) + 0, 0 * (-h) + 1)
                c = ca.DM(ode.astype(float)) * (-h) + ca.DM((~ode).astype(float))
                self._blocks.append(ca.mtimes(M, ca.vertcat(ca.repmat(c, K * d, 1) * B.nz[:],
                                                            ca.MX(1.0))))
        outs = []
        for nzv, (sp, M, rows, _) in zip(self._blocks, parts):
            if row_scale is None:
                outs.append(ca.MX(sp, self._s[rows.tolist()] * nzv))
                continue
            scale = np.asarray(row_scale, dtype=float)[rows]
            outs.append(ca.MX(sp, nzv if np.all(scale == 1.0) else ca.DM(scale) * nzv))
        fw = ca.Function("periodic_jac", [self._w, self._p], [outs[0]]) if row_scale is not None else None
        return fw, (self._w, self._p, outs[0], outs[1])

    def parameters(self, amplitude: float = 1.0) -> np.ndarray:
        r"""The parameter vector ``p`` of every built function: the flattened forcing data for
        :math:`\varepsilon\kappa_0` (:attr:`n_forcing` entries, ``np_`` per collocation point
        in map order; the forcing is linear in :math:`\varepsilon`, so continuation changes
        only these) followed by :math:`(\gamma, h)`, :math:`h=T/K` — the current values of
        ``problem.params`` (:meth:`physical_parameters`)."""
        return np.concatenate([(amplitude * self._P1).ravel(order="F"), self.physical_parameters()])

    def physical_parameters(self) -> np.ndarray:
        r"""The last two entries of :meth:`parameters`: :math:`(\gamma, h)` with
        :math:`h=T/K=2\pi/(\omega K)`, at the current ``problem.params``."""
        return np.array([float(self.problem.gamma), self.h])

    # ---------------------------------------------------------------------------------------
    def unpack(self, w) -> dict:
        """Split ``w`` into ``x0`` (nx, K), ``x`` (d, nx, K), ``z`` (d, nz, K)."""
        Wm = np.asarray(w, dtype=float).reshape(self.nb, self.K, order="F")
        nx, nz = self.nx, self.nz
        xs, zs = [], []
        for j in range(self.d):
            off = nx + j * (nx + nz)
            xs.append(Wm[off:off + nx])
            zs.append(Wm[off + nx:off + nx + nz])
        return {"x0": Wm[:nx], "x": np.array(xs), "z": np.array(zs)}

    def pack(self, x0, x, z) -> np.ndarray:
        """Inverse of :meth:`unpack`."""
        Wm = np.zeros((self.nb, self.K))
        nx, nz = self.nx, self.nz
        Wm[:nx] = x0
        for j in range(self.d):
            off = nx + j * (nx + nz)
            Wm[off:off + nx] = x[j]
            Wm[off + nx:off + nx + nz] = z[j]
        return Wm.ravel(order="F")

    def initial_guess(self, amplitude: float = 1.0, n_cheb: int = 96) -> np.ndarray:
        r"""Guess from the linear periodic solution :math:`\varepsilon\bar\kappa^{\rm lin}`
        (:class:`~rftbench.linear.theory.LinearPeriodicSolution`), made consistent: the
        tension solves the (linear in :math:`\bar\tau`) algebraic equation at each collocation
        point, and :math:`\theta_0,\mathbf X_0` are integrated by the collocation (Butcher)
        quadrature from the gauge."""
        from ..linear.theory import LinearPeriodicSolution

        prob = self.problem
        if getattr(self, "_lin", None) is None:
            self._lin = LinearPeriodicSolution(prob.forcing, prob.gamma, n_cheb)
        lin = self._lin
        s = prob.space.s_interior[:, None]
        m = prob.n_kappa
        x0 = np.zeros((self.nx, self.K))
        x0[:m] = amplitude * lin.kappa_bar(s, self.t_start[None, :])
        x = np.zeros((self.d, self.nx, self.K))
        kb_coll = amplitude * lin.kappa_bar(s, self.t_coll[None, :])
        for j in range(self.d):
            x[j, :m] = kb_coll[:, j * self.K:(j + 1) * self.K]
        z = np.zeros((self.d, self.nz, self.K))
        self._consistent(x0, x, z, amplitude * self._P1)
        return self.pack(x0, x, z)

    def time_shifted_guess(self, w, dt: float, p) -> np.ndarray:
        r"""Guess for the orbit under the forcing :math:`\kappa_0(\cdot,t+\Delta t)`: the
        curvature lag of ``w`` (T-periodic) evaluated at :math:`t+\Delta t` by its collocation
        polynomials, made consistent with the forcing data ``p`` (layout of
        :meth:`parameters`) as in :meth:`initial_guess` (tension solved, rigid motion
        integrated from the gauge; ``p`` may omit the trailing :math:`(\gamma,h)`, the current
        parameters are used)."""
        u = self.unpack(w)
        K, d, m, h, tau = self.K, self.d, self.problem.n_kappa, self.h, self.method.tau
        T = self.problem.period
        nodes = np.concatenate([u["x0"][None, :m], u["x"][:, :m]], axis=0)   # (d+1, m, K)

        def kbar(t):
            t = np.mod(t, T)
            k = np.minimum((t / h).astype(int), K - 1)
            s = t / h - k
            L = np.ones((d + 1, t.size))
            for r in range(d + 1):
                for q in range(d + 1):
                    if q != r:
                        L[r] *= (s - tau[q]) / (tau[r] - tau[q])
            return np.einsum("rn,rmn->mn", L, nodes[:, :, k])
        x0 = np.zeros((self.nx, K))
        x0[:m] = kbar(self.t_start + dt)
        x = np.zeros((d, self.nx, K))
        kc = kbar(self.t_coll + dt)
        for j in range(d):
            x[j, :m] = kc[:, j * K:(j + 1) * K]
        z = np.zeros((d, self.nz, K))
        P = np.asarray(p, dtype=float)[:self.n_forcing]       # the forcing data part of p
        self._consistent(x0, x, z, P.reshape(self.problem.np_, K * d, order="F"))
        return self.pack(x0, x, z)

    def _consistent(self, x0, x, z, P):
        """Fill tension, angle and basepoint of a guess given its curvature lag (in place)."""
        K, d, m = self.K, self.d, self.problem.n_kappa
        X = np.concatenate([x[j] for j in range(d)], axis=1)
        if not hasattr(self, "_alg_lin"):
            xs = ca.SX.sym("x", self.nx)
            zs = ca.SX.sym("z", self.nz)
            ps = ca.SX.sym("p", self.problem.np_)
            gs = ca.SX.sym("g")
            _, alg = self.problem.parametric_dae()(xs, zs, ps, gs)
            f = ca.Function("alg_lin", [xs, zs, ps, gs], [alg, ca.densify(ca.jacobian(alg, zs))])
            self._alg_lin = f.map(K * d)
        g = self.problem.gamma
        Z = np.zeros((self.nz, K * d))
        r, J = self._alg_lin(X, Z, P, g)
        r = np.asarray(r)                                     # (nz, K d)
        J = np.asarray(J).reshape(self.nz, K * d, self.nz).transpose(1, 0, 2)
        Z = -np.linalg.solve(J, r.T[:, :, None])[:, :, 0].T   # exact: g is linear in tbar
        for j in range(d):
            z[j] = Z[:, j * K:(j + 1) * K]
        A, b, h = self.method.A, self.method.b, self.h
        # rigid states: the rate of theta0 does not depend on theta0 (nor X0); X0's rate
        # depends on theta0 only.  Integrate theta0, then X0, by the Butcher quadrature.
        for comp in (slice(m, m + 1), slice(m + 1, m + 3)):
            X = np.concatenate([x[j] for j in range(d)], axis=1)
            R = np.asarray(self._dae_map(X, Z, P, g)[0])[comp]          # (c, K d), j-major
            for c in range(R.shape[0]):
                Rm = R[c].reshape(d, K)
                starts = np.concatenate([[0.0], np.cumsum(h * (b @ Rm))])[:K]
                x0[comp.start + c] = starts
                vals = starts[None, :] + h * (A @ Rm)
                for j in range(d):
                    x[j, comp.start + c] = vals[j]
        return x0, x, z

    # ---------------------------------------------------------------------------------------
    # public building blocks (also used by :mod:`rftbench.optimize`)
    def equilibrate(self, w, p) -> np.ndarray:
        r"""Fix the row equilibration at ``(w, p)`` unless it is already set; return it.

        ``row_scale[i]`` is 1 / (:math:`\infty`-norm of row :math:`i` of :math:`\partial G/\partial w`
        at ``(w, p)``; 1 for an empty row).  The scaling is set once per forcing
        (:meth:`set_forcing` clears it); it is a runtime input :math:`s` of the scaled
        functions and solvers, so they are built once per discretisation and reused.
        """
        if self.row_scale is None:
            J = self.jacobian()
            if getattr(self, "_jac_numeric", (None,))[0] is not J:     # evaluated into buffers
                self._jac_numeric = (J, NumericFunction(J))
            Jsp = self._jac_numeric[1](w, p)[0].tocsr()
            rn = np.asarray(abs(Jsp).max(axis=1).todense()).ravel()
            rn[rn == 0.0] = 1.0
            self.row_scale = 1.0 / rn
        return self.row_scale

    def _require_scale(self):
        if self.row_scale is None:
            raise RuntimeError("row scaling not set: call equilibrate(w, p) (or solve) first")

    def scaled_residual_function(self) -> ca.Function:
        """``g_scaled(w, p, s)``: the residual with rows multiplied by ``s`` (pass
        :attr:`row_scale`), carrying its exact sparse Jacobian as ``custom_jacobian`` (so
        nlpsol/rootfinder and compositions such as ``g_scaled(w, M c, s)`` differentiate it
        without AD of the mapped residual).  Built once per discretisation."""
        return self._scaled_functions()[0]

    def scaled_jacobian_expressions(self):
        r"""``(w, p, s, Jw, Jp)``: the MX symbols and the row-scaled sparse Jacobians
        :math:`\mathrm{diag}(s)\,\partial G/\partial w`, :math:`\mathrm{diag}(s)\,\partial G/\partial p`
        as expressions of them (assembled from the pointwise blocks, :meth:`_structure`).
        ``Jp`` is the derivative by the forcing data, the first :attr:`n_forcing` entries of
        ``p`` (``nw x n_forcing``); the derivative by :math:`(\gamma,h)` is
        :meth:`_theta_jacobian`."""
        _, (w, p, Jw, Jp) = self._jacobians()
        return w, p, self._s, Jw, Jp

    def newton_solver(self, tol: float = 1e-11, max_iter: int = 50, **opts) -> ca.Function:
        """The cached ``rootfinder('newton')`` of the scaled system, ``S(w0, p, s) -> w``
        (``s``: :attr:`row_scale`; ``S.stats()`` after a call: ``success``, ``iter_count``).
        ``opts`` as for :meth:`solve` (``linear_solver``, ``line_search``, ``verbose``)."""
        return self._get_solver("newton", dict(opts, tol=tol, max_iter=max_iter))

    def _scaled_functions(self):
        """Scaled residual ``g_scaled(w, p, s)`` carrying its exact sparse Jacobian
        (``custom_jacobian``, used by IPOPT) and the Newton Jacobian ``[dg/dw, g]``; the row
        scale ``s`` is an input (built once per instance)."""
        if getattr(self, "_scaled", None) is None:
            Gs = self._s * self._G
            w, p, s, Jw, Jp = self.scaled_jacobian_expressions()
            Jt, rows_t = self._theta_jacobian()
            Jt = ca.MX(Jt.sparsity(), s[rows_t.tolist()] * Jt.nz[:])   # rows scaled like G
            gnom = ca.MX.sym("g", self.nw)
            Js = ca.MX(ca.Sparsity.diag(self.nw), self._G)          # d(s G)/ds = diag(G)
            jac = ca.Function("jac_g_scaled", [w, p, s, gnom], [Jw, ca.horzcat(Jp, Jt), Js])
            g = ca.Function("g_scaled", [w, p, s], [Gs], {"custom_jacobian": jac,
                                                           "jac_penalty": 0})
            newton_jac = ca.Function("g_scaled_jac", [w, p, s], [Jw, Gs])
            self._scaled = (g, newton_jac)
        return self._scaled

    def scaled_residual(self, w, amplitude: float = 1.0) -> np.ndarray:
        """Row-scaled residual at ``w`` for the forcing amplitude ``amplitude`` (numpy)."""
        self._require_scale()
        r = np.asarray(self.residual(w, self.parameters(amplitude))).ravel()
        return r * self.row_scale

    def _zero_hessian(self) -> ca.Function:
        r"""IPOPT ``hess_lag`` returning the structurally empty :math:`n_w\times n_w` matrix.

        Exact for the feasibility NLP: with :math:`f=0` the least-squares initial multipliers
        are :math:`\lambda_0=0`, and with :math:`W=0` the dual row of the KKT system reads
        :math:`J^T(\lambda+\Delta\lambda)=0`, so :math:`\lambda\equiv0` for a nonsingular
        :math:`J` and :math:`\nabla^2L=\sum_i\lambda_i\nabla^2g_i=0` on every iterate.  IPOPT
        then takes exactly Newton's step, with its filter line search.
        """
        x, lam_g = ca.MX.sym("x", self.nw), ca.MX.sym("lam_g", self.nw)
        p, lam_f = ca.MX.sym("p", self._p.numel() + self.nw), ca.MX.sym("lam_f")
        return ca.Function("nlp_hess_l", [x, p, lam_f, lam_g], [ca.MX(self.nw, self.nw)],
                           ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])

    def _get_solver(self, solver: str, opts: dict):
        key = (solver, tuple(sorted((k, str(v)) for k, v in opts.items())))
        if key not in self._solvers:
            g, newton_jac = self._scaled_functions()
            if solver == "newton":
                o = {"abstol": opts.get("tol", 1e-11), "abstolStep": opts.get("step_tol", 1e-13),
                     "max_iter": opts.get("max_iter", 50),
                     "linear_solver": opts.get("linear_solver", "mumps"),
                     "jacobian_function": newton_jac,
                     "line_search": bool(opts.get("line_search", False)),
                     "error_on_fail": False, "print_iteration": bool(opts.get("verbose", False))}
                self._solvers[key] = ca.rootfinder("periodic_newton", "newton", g, o)
            elif solver == "ipopt":
                hessian = opts.get("hessian", "zero")
                if hessian not in IPOPT_HESSIANS:
                    raise InputError(f"hessian must be one of {', '.join(IPOPT_HESSIANS)}, "
                                     f"got {hessian!r}")
                wv, pv = ca.MX.sym("w", self.nw), ca.MX.sym("p", self._p.numel())
                sv = ca.MX.sym("s", self.nw)
                nlp = {"x": wv, "p": ca.vertcat(pv, sv), "f": 0, "g": g(wv, pv, sv)}
                o = {"ipopt.print_level": 5 if opts.get("verbose") else 0, "print_time": False,
                     "ipopt.sb": "yes", "ipopt.nlp_scaling_method": "none",
                     "ipopt.tol": opts.get("tol", 1e-11),
                     "ipopt.constr_viol_tol": opts.get("tol", 1e-11),
                     "ipopt.max_iter": opts.get("max_iter", 50),
                     # METIS ordering: measured 4.5x faster than MUMPS' automatic choice on
                     # this KKT system (N = K = 40) and no loss of accuracy
                     "ipopt.mumps_pivot_order": 5,
                     "error_on_fail": False}
                if hessian == "zero":           # exact here, see _zero_hessian
                    o.update({"ipopt.hessian_approximation": "exact",
                              "ipopt.hessian_constant": "yes", "hess_lag": self._zero_hessian()})
                else:
                    o["ipopt.hessian_approximation"] = "limited-memory"
                for key_ in ("mumps_pivot_order", "mumps_permuting_scaling", "mumps_scaling",
                             "mumps_mem_percent"):
                    if key_ in opts:
                        o["ipopt." + key_] = int(opts[key_])
                if "max_wall_time" in opts:
                    o["ipopt.max_wall_time"] = float(opts["max_wall_time"])
                self._solvers[key] = ca.nlpsol("periodic_ipopt", "ipopt", nlp, o)
            else:
                raise InputError(f"solver must be one of {', '.join(SOLVERS)}, got {solver!r}")
        return self._solvers[key]

    def solve(self, solver: str = "newton", amplitude: float = 1.0, guess=None,
              continuation: bool = True, tol: float = 1e-10, progress=None, **opts) -> PeriodicSolution:
        r"""Solve the periodic system for the forcing :math:`\varepsilon\kappa_0`.

        Parameters
        ----------
        solver : {'newton', 'ipopt'}
            ``casadi.rootfinder('newton')`` on the scaled square system, or IPOPT on the
            feasibility NLP (objective 0, equality constraints = scaled residual,
            ``nlp_scaling_method = none`` because the rows are already equilibrated; with the
            default zero Hessian IPOPT's step is Newton's, safeguarded by its filter line
            search).
        amplitude : float
            :math:`\varepsilon`.
        guess : array, optional
            Warm start (a previous ``PeriodicSolution.w``); default :meth:`initial_guess`.
        continuation : bool
            If the direct solve fails, continue in the amplitude from the linear guess
            (:math:`\varepsilon/4, \varepsilon/2, 3\varepsilon/4, \varepsilon`, halving failed
            steps up to 4 times), warm-starting each step.
        tol : float
            Acceptance threshold on the scaled max residual (``constraint_violation``),
            relative to the size of the mean speed for :math:`|\varepsilon|<1` (the
            threshold used is ``tol * min(1, eps^2)``; the solver's own tolerance is a tenth
            of it).
        **opts
            ``max_iter``, ``linear_solver`` (newton), ``verbose``; for IPOPT ``hessian``
            (``'zero'``, default: the exact Lagrangian Hessian of the feasibility NLP, see
            :meth:`_zero_hessian`; or ``'limited-memory'``, unreliable at large N, see the
            module docstring), ``max_wall_time``, ``mumps_pivot_order``,
            ``mumps_permuting_scaling``, ``mumps_scaling``, ``mumps_mem_percent``.
        """
        if solver not in SOLVERS:
            raise InputError(f"solver must be one of {', '.join(SOLVERS)}, got {solver!r}")
        amplitude = float(amplitude)
        if not math.isfinite(amplitude):
            raise InputError(f"amplitude must be finite, got {amplitude!r}")
        t0 = time.perf_counter()
        w0 = self.initial_guess(amplitude) if guess is None else np.asarray(guess, dtype=float)
        self.equilibrate(w0, self.parameters(amplitude))
        # The orbit scales like the amplitude eps and the mean speed like eps^2 (through
        # products of eps-sized fields): an absolute threshold accepts the linear guess, whose
        # residual is O(eps^3), unconverged at small eps.  To resolve U/eps^2 to a relative
        # accuracy ~tol the residual must fall below tol * eps^2.
        tol = tol * min(1.0, amplitude * amplitude) if amplitude != 0.0 else tol
        opts.setdefault("tol", tol * 1e-1)
        res = self._solve_once(solver, amplitude, w0, tol, opts)
        steps = [(amplitude, res.status, res.iterations)]
        if not res.converged and continuation and guess is None:
            if progress:
                progress(f"direct solve {res.return_status}; continuation in amplitude")
            eps_prev, w_prev = 0.0, None
            targets = [amplitude * f for f in (0.25, 0.5, 0.75, 1.0)]
            i, halvings, total_it = 0, 0, 0
            while i < len(targets):
                e = targets[i]
                wg = self.initial_guess(e) if w_prev is None else w_prev
                r = self._solve_once(solver, e, wg, tol, opts)
                total_it += r.iterations
                steps.append((e, r.status, r.iterations))
                if progress:
                    progress(f"  eps = {e:.4g}: {r.status} ({r.iterations} it)")
                if r.converged:
                    eps_prev, w_prev, res = e, r.w, r
                    i += 1
                elif halvings < 4:
                    halvings += 1
                    targets.insert(i, 0.5 * (eps_prev + e))
                else:
                    res = r
                    break
            res.iterations = total_it + steps[0][2]
        res.wall_time_s = time.perf_counter() - t0
        res.continuation = [{"amplitude": a, "status": s, "iterations": it} for a, s, it in steps]
        return res

    def _solve_once(self, solver, amplitude, w0, tol, opts) -> PeriodicSolution:
        p = self.parameters(amplitude)
        S = self._get_solver(solver, opts)
        t0 = time.perf_counter()
        if solver == "newton":
            with quiet_c_output(not opts.get("verbose", False)):
                w = np.asarray(S(w0, p, self.row_scale)).ravel()
            raise_if_interrupted()          # CasADi swallows Ctrl-C: stop, not a failure
            st = S.stats()
            ret = str(st.get("return_status", ""))
            ok = bool(st.get("success", False))
            it = int(st.get("iter_count", st.get("n_iter", -1)))
        else:
            sol = S(x0=w0, p=np.concatenate([p, self.row_scale]), lbg=0, ubg=0)
            raise_if_interrupted()          # IPOPT stops on Ctrl-C as a "failure": re-raise
            w = np.asarray(sol["x"]).ravel()
            st = S.stats()
            ret = str(st.get("return_status", ""))
            ok = bool(st.get("success", False)) or ret in ("Solve_Succeeded", "Feasible_Point_Found",
                                                           "Solved_To_Acceptable_Level")
            it = int(st.get("iter_count", -1))
        wall = time.perf_counter() - t0
        viol = float(np.max(np.abs(self.scaled_residual(w, amplitude)))) if np.all(np.isfinite(w)) else math.inf
        status = Status.SUCCESS if (ok and viol <= tol) else Status.FAILED
        return PeriodicSolution(status, solver, ret, it, viol, tol, wall, self.outputs(w, amplitude),
                                self.orbit(w), w, amplitude)

    # ---------------------------------------------------------------------------------------
    def outputs(self, w, amplitude: float = 1.0) -> dict:
        r"""Swimming numbers of a periodic orbit.

        * ``rotation_per_period`` :math:`\delta=\theta_0(T)-\theta_0(0)`;
        * ``displacement_per_period`` :math:`\mathbf D=\int_0^T\mathbf V\,dt` — the
          displacement of the centroid, :math:`\mathbf V` of eq. ``basepoint`` — in the body
          frame of :math:`t=0` (components along :math:`\mathbf e_t(0,0)`, :math:`\mathbf e_n(0,0)`);
        * ``basepoint_displacement_per_period`` :math:`\mathbf X_0(T)-\mathbf X_0(0)` from the
          differential states.  For :math:`\delta=0` (every single-harmonic forcing, by the
          half-period mirror symmetry) the two coincide in the continuum; the centroid route
          converges much faster in N (the basepoint rate uses end values of
          :math:`\bar\kappa_{ss},\bar\tau_s`), so their difference is an error indicator;
        * ``mean_speed`` :math:`D_t/T` — the component along :math:`\mathbf e_t(0,0)`, the
          direction of Thm. ``thm:swimming`` (the paper's simulations start straight on the
          x-axis, so their x-direction is the *initial* tangent, which differs from the
          periodic orbit's :math:`\mathbf e_t(0,0)` by an :math:`O(\varepsilon)` angle);
          ``mean_speed_body`` :math:`\mathbf D\cdot\mathbf e(\bar\theta)/T` is the component
          along the mean orientation :math:`\bar\theta` (``mean_orientation``: the time
          average of :math:`\int_0^1\theta\,ds`), the definition the time-steppers
          (:func:`rftbench.diagnostics.mean_speed`) and the optimiser use;
          ``speed_magnitude`` :math:`|\mathbf D|/T` is frame-independent (compare it with a
          time-stepper's displacement per period after the transient).  With
          :math:`\delta\ne0` the swimmer moves on a circle and :math:`\mathbf D` is the chord
          per period;
        * ``mean_swim_speed1`` :math:`\frac1T\int_0^T U\,dt`, :math:`U` of eq. ``swim_speed1``
          with the nonlinear :math:`\bar\kappa` (the paper's "predicted" column);
        * ``work_per_period`` :math:`-\int_0^T\!\int_0^1\dot\kappa_0\bar\kappa\,ds\,dt` (eq.
          ``work`` with the sign of :mod:`rftbench.linear.theory`, :math:`\ge0` to leading order)
          and ``mean_power`` = work per period / T.

        Time integrals use the collocation quadrature (weights :math:`h b_j`).
        """
        prob = self.problem
        T = prob.period
        u = self.unpack(w)
        K, d, m = self.K, self.d, prob.n_kappa
        kb = np.concatenate([u["x"][j, :m] for j in range(d)], axis=1)
        ig = prob.integrands(kb, amplitude * self._P1)
        wq = np.repeat(self.method.b, K) * self.h
        rigid = np.asarray(self._end_rigid(w)).ravel()
        Db = rigid[1:3]
        X = np.concatenate([u["x"][j] for j in range(d)], axis=1)
        Z = np.concatenate([u["z"][j] for j in range(d)], axis=1)
        Dc = self.problem.centroid_velocity(X, Z, amplitude * self._P1) @ wq
        thbar = float(self.problem.mean_angle(X, amplitude * self._P1) @ wq / T)
        return {
            "mean_speed": float(Dc[0] / T),
            "mean_speed_body": float((Dc[0] * math.cos(thbar) + Dc[1] * math.sin(thbar)) / T),
            "mean_orientation": thbar,
            "speed_magnitude": float(np.hypot(*Dc) / T),
            "displacement_per_period": [float(Dc[0]), float(Dc[1])],
            "rotation_per_period": float(rigid[0]),
            "basepoint_displacement_per_period": [float(Db[0]), float(Db[1])],
            "mean_swim_speed1": float(wq @ ig["U"] / T),
            "work_per_period": float(wq @ ig["power"]),
            "mean_power": float(wq @ ig["power"] / T),
            "period": T,
        }

    def decay_rates(self, w, amplitude: float = 1.0) -> dict:
        r"""Contraction of the orbit, measured as a rate (Thm. ``thm:periodic``, eq. ``per_conv``).

        At every collocation instant the linearised semi-discrete operator on the shape,
        :math:`A(t)=f_{\bar\kappa}-f_{\bar\tau}\,g_{\bar\tau}^{-1}g_{\bar\kappa}` (the
        tension eliminated), is formed densely and its spectral abscissa
        :math:`\alpha(t)=\max\operatorname{Re}\sigma(A(t))` computed.  As
        :math:`\varepsilon\to0`, :math:`\alpha\to-\lambda_1\approx-500.56` (eq. ``eigenvals``);
        ``mean`` :math:`\langle\alpha\rangle` estimates the Floquet exponent, so the period
        map contracts like :math:`e^{T\langle\alpha\rangle}` (far below round-off, hence a rate).
        """
        prob, K, d, m = self.problem, self.K, self.d, self.problem.n_kappa
        if not hasattr(self, "_lin_blocks"):
            xs, zs, ps = ca.SX.sym("x", self.nx), ca.SX.sym("z", self.nz), ca.SX.sym("p", prob.np_)
            gs = ca.SX.sym("g")
            ode, alg = prob.parametric_dae()(xs, zs, ps, gs)
            kb = xs[:m]
            f = ca.Function("lin_blocks", [xs, zs, ps, gs],
                            [ca.densify(ca.jacobian(ode[:m], kb)), ca.densify(ca.jacobian(ode[:m], zs)),
                             ca.densify(ca.jacobian(alg, kb)), ca.densify(ca.jacobian(alg, zs))])
            self._lin_blocks = f.map(K * d)
        u = self.unpack(w)
        X = np.concatenate([u["x"][j] for j in range(d)], axis=1)
        Z = np.concatenate([u["z"][j] for j in range(d)], axis=1)
        n = K * d
        blocks = [np.asarray(B).reshape(B.shape[0], n, -1).transpose(1, 0, 2)
                  for B in self._lin_blocks(X, Z, amplitude * self._P1, prob.gamma)]
        fk, fz, gk, gz = blocks
        A = fk - fz @ np.linalg.solve(gz, gk)
        alpha = np.array([np.max(np.linalg.eigvals(a).real) for a in A])
        order = np.argsort(self.t_coll, kind="stable")
        return {"t": self.t_coll[order], "alpha": alpha[order], "mean": float(np.mean(alpha)),
                "min": float(alpha.min()), "max": float(alpha.max())}

    def orbit(self, w) -> dict:
        """The orbit at all time nodes (interval starts and collocation points, sorted in t).

        ``t`` (n_t,), ``s`` (N-1,) interior nodes, ``kappa_bar`` (N-1, n_t), ``tau_bar``
        (N-1, n_c) at the collocation times ``t_coll``, ``theta0``/``X0`` (n_t,)/(n_t, 2).
        """
        u = self.unpack(w)
        d, m = self.d, self.problem.n_kappa
        t = np.concatenate([self.t_start, self.t_coll])
        X = np.concatenate([u["x0"]] + [u["x"][j] for j in range(d)], axis=1)
        order = np.argsort(t, kind="stable")
        tz = self.t_coll
        Z = np.concatenate([u["z"][j] for j in range(d)], axis=1)
        oz = np.argsort(tz, kind="stable")
        return {"t": t[order], "s": self.problem.space.s_interior.copy(),
                "kappa_bar": X[:m, order], "theta0": X[m, order], "X0": X[m + 1:m + 3, order].T,
                "t_coll": tz[oz], "tau_bar": Z[:, oz]}


#: Most transcriptions kept by :func:`cached_transcription` (least recently used dropped first).
TRANSCRIPTION_CACHE_SIZE = 4
_TRANSCRIPTIONS = SolverCache(TRANSCRIPTION_CACHE_SIZE)


@lru_cache(maxsize=32)
def collocation_method(intervals: int, degree: int = 3, scheme: str = "radau") -> Collocation:
    """:class:`Collocation` (immutable) built once per ``(intervals, degree, scheme)``."""
    return Collocation(intervals, degree, scheme)


def cached_transcription(forcing, params, n: int, method: Collocation) -> PeriodicCollocation:
    r"""The :class:`PeriodicCollocation` of this discretisation, built once per process.

    Keyed on what changes the symbolic graph: Chebyshev ``n`` and ``method`` (K, d, scheme)
    only.  The forcing, :math:`\gamma` and :math:`\omega` (``params``) are data
    (:meth:`PeriodicCollocation.set_forcing`: the parameter vector — forcing data,
    :math:`\gamma` and :math:`h=2\pi/(\omega K)` —, the time nodes, the linear guess and the
    row scaling, a runtime input), so a sweep over amplitudes, forcings, :math:`\gamma` or
    :math:`\omega` reuses the built residual, Jacobian and Newton solver; the returned
    instance holds this call's ``forcing`` and ``params`` until the next call re-points it
    (use it before the next call with the same key; processes, not threads).  At most
    :data:`TRANSCRIPTION_CACHE_SIZE` entries (LRU); :func:`clear_transcription_cache` empties it.
    """
    def build():
        with quiet_c_output():
            return PeriodicCollocation(PeriodicFilamentProblem(forcing, params, int(n)), method)

    key = (int(n), method.intervals, method.degree, method.scheme)
    return _TRANSCRIPTIONS.get(key, build, lambda pc: pc.set_forcing(forcing, params))


def clear_transcription_cache() -> None:
    """Drop every transcription kept by :func:`cached_transcription` (MUMPS' banner silenced)."""
    _TRANSCRIPTIONS.clear()
