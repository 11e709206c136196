r"""Floquet exponents of the period map of the shape (Thm. ``thm:periodic``, eq. ``per_conv``).

Theorem ``thm:periodic`` states that nearby solutions contract onto the periodic orbit like
:math:`e^{-nT\lambda_1}` (eq. ``per_conv``), :math:`\lambda_1=\xi_1^4\approx500.5639`
(eq. ``eigenvals``).  For :math:`T=1` the multiplier :math:`e^{-T\lambda_1}\approx10^{-218}` is
far below round-off, so everything here is computed as a **logarithm**: the Floquet exponent
:math:`\mu=\log|\rho|/T` of a multiplier :math:`\rho`, to be compared with :math:`-\lambda_1`.

Only the shape :math:`\bar\kappa` (the ``n_kappa`` interior Chebyshev values) is linearised:
its dynamics do not depend on the rigid states :math:`\theta_0,\mathbf X_0` (rigid-motion
invariance), whose multipliers are trivially 1.  The tension is eliminated exactly (the
algebraic equation is affine in :math:`\bar\tau`), giving the frozen-time shape operator

.. math::

    A(t) = f_{\bar\kappa} - f_{\bar\tau}\,g_{\bar\tau}^{-1}\,g_{\bar\kappa}
    \quad\text{at }(\bar\kappa(t),\bar\tau(t),p(t)),

the linearisation of :math:`\dot{\bar\kappa}=f` on :math:`g=0` (:class:`~.problem.PeriodicFilamentProblem`).

Two routes to the monodromy :math:`M` of :math:`\delta\bar\kappa(0)\mapsto\delta\bar\kappa(T)`:

(a) **Discrete** (:func:`discrete_transition_matrices`): the exact linearisation of the
    collocation transcription (:mod:`.transcription`).  On interval :math:`k`, with
    :math:`A_j=A(t_{k,j})` at the collocated orbit, the collocation equations for
    :math:`\delta x_{k,j}` given :math:`\delta x_{k,0}` are

    .. math::

        \sum_{r=1}^d C_{r,j}\,\delta x_{k,r} - h A_j\,\delta x_{k,j} = -C_{0,j}\,\delta x_{k,0},
        \qquad j=1..d,

    and :math:`\delta x_{k+1,0}=\sum_{r=0}^d D_r\,\delta x_{k,r}=\Phi_k\,\delta x_{k,0}`.
    :math:`M=\Phi_{K-1}\cdots\Phi_0`.  For :math:`A` constant (:math:`\varepsilon=0`,
    :math:`A=-\mathcal L_N`) this is :math:`\Phi_k=R(hA)` with the stability function
    :math:`R(z)=1+z\,b^{\mathsf T}(I-zA_{\rm B})^{-1}\mathbf 1` of the collocation Runge–Kutta
    method (Butcher :math:`A_{\rm B},b`), so the discrete exponent is the closed form

    .. math:: \mu_{\rm disc}=\frac KT\max_k\log|R(-h\lambda_k^{(N)})|,

    :math:`\lambda_k^{(N)}` the eigenvalues of the discrete operator :math:`\mathcal L_N`.
    Radau IIA (:math:`d=3`: the (2,3) Padé approximant of :math:`e^z`) is L-stable, so at
    :math:`h\lambda_1=\lambda_1T/K` not small, :math:`|R(-h\lambda_1)|^K\gg e^{-\lambda_1T}`:
    the discrete period map contracts **less** than the continuum one until :math:`K\gg\lambda_1T`
    (:math:`\mu_{\rm disc}\to-\lambda_1` like :math:`K^{-(2d-1)}`).  Gauss–Legendre is only
    A-stable, :math:`|R(-x)|\to1` as :math:`x\to\infty`: its leading discrete multiplier belongs
    to the stiffest spatial mode, not to :math:`\lambda_1`.

(b) **Continuous** (:func:`continuous_transition_matrices`): the variational equation
    :math:`\dot\Phi=A(t)\Phi` along the collocated orbit, the orbit between nodes given by the
    collocation polynomial of each interval (:math:`\bar\kappa(t)=\sum_r L_r(\tau)x_{k,r}`,
    :math:`\bar\tau(t)` from :math:`g=0`), integrated by the fourth-order commutator-free
    Magnus method with ``substeps`` :math:`S` steps per collocation interval (step
    :math:`\delta=h/S`, Gauss nodes :math:`c_\pm=\tfrac12\pm\tfrac{\sqrt3}6`,
    :math:`A_\pm=A(t_n+c_\pm\delta)`, :math:`\beta_\pm=\tfrac14\pm\tfrac{\sqrt3}6`):

    .. math::

        \Phi_{n+1}=e^{\delta(\beta_-A_-+\beta_+A_+)}\,e^{\delta(\beta_+A_-+\beta_-A_+)}\,\Phi_n,

    each exponential by ``scipy.linalg.expm``.  The classical Magnus-4 exponent
    :math:`\tfrac\delta2(A_-+A_+)+\tfrac{\sqrt3}{12}\delta^2[A_+,A_-]` was tried first and
    overflowed (case 6, :math:`\varepsilon=1`, N = 16, K = 32, S = 2): the commutator of the
    stiff :math:`\mathcal L_N` (:math:`\|\mathcal L_N\|=O(N^8)`) with the
    :math:`\varepsilon`-part is large and not dissipative, whereas each commutator-free
    exponent is a combination of the dissipative :math:`A_\pm`.  Measured convergence in
    :math:`S` is about second order (stiff order reduction), see the tests.  At
    :math:`\varepsilon=0` the method is exact (:math:`e^{-T\mathcal L_N}`), so the error is
    the spatial one, :math:`\lambda_1^{(N)}-\lambda_1`, spectrally small in N.

Exponents from a product of step matrices (:func:`exponents_from_steps`).  The multipliers are
separated by :math:`e^{-(\lambda_2-\lambda_1)T}\approx e^{-3300}`, so :math:`M` is numerically
rank one and its eigenvalues cannot be formed.  Two estimates are made:

* the **leading** exponent from the rescaled product: :math:`P\leftarrow\Phi_kP/\|\Phi_kP\|`,
  :math:`\ell\mathrel{+}=\log\|\Phi_kP\|`, then
  :math:`\mu_1=(\ell+\log|\rho_{\max}(P)|)/T` — exact in exact arithmetic;
* the **leading few** by orthogonal (QR) iteration over two periods,
  :math:`\Phi_kQ_k=Q_{k+1}R_k`: the first period aligns the flag of :math:`Q` with the
  Floquet subspaces (error :math:`\le e^{-(\lambda_{j+1}-\lambda_j)T}`), the second
  accumulates :math:`\mu_j=\frac1T\sum_k\log|(R_k)_{jj}|` — the Lyapunov (= real Floquet)
  exponents.

Measured (case 6, Radau IIA d = 3, N = 16 unless stated, 2 shared cores; :math:`-\lambda_1=-500.5639017`):

* spatial: :math:`\lambda_1^{(N)}-\lambda_1=1.3\cdot10^{-4},-7.2\cdot10^{-7},3.8\cdot10^{-9},
  -4.7\cdot10^{-12}` for N = 8, 10, 12, 14 (spectral), then a round-off floor
  :math:`\sim10^{-10}`; continuous :math:`\mu_1` at :math:`\varepsilon=1` (K = 32, S = 8):
  -506.1157487 (N = 12), -506.1143343356 / ...390 / ...352 (N = 16 / 20 / 24);
* continuous at :math:`\varepsilon=0`: :math:`\mu_1+\lambda_1=-8.7\cdot10^{-9}` (N = 16) for any
  step count — exponential round-off :math:`\sim u\|\mathcal L_N\|T`, growing like
  :math:`N^8` (:math:`5\cdot10^{-8}` at N = 20, :math:`1.8\cdot10^{-7}` at N = 24);
* continuous vs S (K = 32): :math:`\varepsilon=1`: -506.11289, -506.11401, -506.114275,
  -506.1143343, -506.1143462, -506.11434829, -506.11434861 (S = 1..64);
  :math:`\varepsilon=0.5`: -501.98223, ..., -501.98232564 (S = 64);
* discrete vs K (:math:`\varepsilon=0`, = closed form to 1e-13): -88.50, -204.87, -367.78,
  -498.87, -500.5090, -500.56210 (K = 32..1024); :math:`\varepsilon=1`: -88.47, -204.08,
  -366.50, -504.30, -506.0555, -506.11241; error :math:`\propto K^{-4.95}`;
* :math:`(\mu(\varepsilon)-\mu(0))/\varepsilon^2=-5.7148,\dots,-5.6885` for
  :math:`\varepsilon=0.025..0.4` (fitted exponent 1.9985), :math:`\mu(-\varepsilon)=\mu(\varepsilon)`
  exactly; at :math:`\varepsilon=1` the deviation is -5.5504;
* :meth:`~.transcription.PeriodicCollocation.decay_rates` (time average of the frozen-time
  spectral abscissa) gives -506.114331 at :math:`\varepsilon=1`, within :math:`2\cdot10^{-5}` of
  :math:`\mu_1`: with the gap :math:`\lambda_2-\lambda_1\approx3300` the leading Floquet
  exponent is the adiabatic average of the instantaneous leading eigenvalue to high accuracy.
"""
from __future__ import annotations

import math
import weakref

import casadi as ca
import numpy as np
import scipy.linalg as sla
from .._util import InputError, NumericFunction

__all__ = ["shape_operator", "discrete_transition_matrices", "continuous_transition_matrices",
           "exponents_from_steps", "period_map_exponents", "stability_function",
           "discrete_exponent_closed_form", "discrete_shape_eigenvalues"]

#: per-step log-ratio |R_jj / R_11| below which QR exponent j is flagged unreliable
_LOG_SEPARATION_LIMIT = -20.0

_BLOCKS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def _block_function(problem, n: int) -> NumericFunction:
    r"""Mapped ``(x, z, p, gamma) -> (f_k, f_z, g_k, g_z, g)`` (dense) of the shape equations at
    ``n`` points (:math:`\gamma` an input: one build serves every :math:`\gamma`)."""
    cache = _BLOCKS.setdefault(problem, {})
    if "base" not in cache:
        m = problem.n_kappa
        xs, zs, ps = ca.SX.sym("x", problem.nx), ca.SX.sym("z", problem.nz), ca.SX.sym("p", problem.np_)
        gs = ca.SX.sym("gamma")
        ode, alg = problem.parametric_dae()(xs, zs, ps, gs)
        kb = xs[:m]
        cache["base"] = ca.Function(
            "floquet_blocks", [xs, zs, ps, gs],
            [ca.densify(ca.jacobian(ode[:m], kb)), ca.densify(ca.jacobian(ode[:m], zs)),
             ca.densify(ca.jacobian(alg, kb)), ca.densify(ca.jacobian(alg, zs)), ca.densify(alg)])
    if n not in cache:         # evaluated into numpy buffers (no DM per call)
        cache[n] = NumericFunction(cache["base"].map(n))
    return cache[n]


def shape_operator(problem, X, P, Z=None) -> np.ndarray:
    r"""Frozen-time shape operators :math:`A=f_{\bar\kappa}-f_{\bar\tau}g_{\bar\tau}^{-1}g_{\bar\kappa}`.

    Parameters
    ----------
    problem : PeriodicFilamentProblem
    X : ndarray (nx, n)
        States at ``n`` instants (only the shape rows matter).
    P : ndarray (np, n)
        Forcing data :math:`p(t)` (already multiplied by the amplitude).
    Z : ndarray (nz, n), optional
        Tension; default: solved from :math:`g(x,\bar\tau,p)=0`, which is affine in
        :math:`\bar\tau`: :math:`\bar\tau=-g_{\bar\tau}^{-1}g(x,0,p)` (exact).

    Returns
    -------
    ndarray (n, n_kappa, n_kappa)
    """
    X = np.asarray(X, dtype=float)
    P = np.asarray(P, dtype=float)
    n = X.shape[1]
    F = _block_function(problem, n)
    g = float(problem.gamma)

    def split(B):
        return B.reshape(B.shape[0], n, -1).transpose(1, 0, 2)

    if Z is None:
        out = F(X, np.zeros((problem.nz, n)), P, g)
        gz, g0 = split(out[3]), np.asarray(out[4]).T[:, :, None]
        Z = -np.linalg.solve(gz, g0)[:, :, 0].T
    fk, fz, gk, gz, _ = (split(B) for B in F(X, np.asarray(Z, dtype=float), P, g))
    return fk - fz @ np.linalg.solve(gz, gk)


def _forcing(pc, amplitude):
    return pc.parameters(amplitude)[:pc.n_forcing].reshape(pc.problem.np_, -1, order="F")


def discrete_transition_matrices(pc, w, amplitude: float = 1.0) -> np.ndarray:
    r"""Per-interval transition matrices :math:`\Phi_k` of the linearised transcription.

    See the module Notes (a): the collocation equations of interval :math:`k` linearised at
    the orbit ``w`` (tension eliminated exactly), solved for the internal shape unknowns given
    :math:`\delta\bar\kappa_{k,0}`, and extrapolated with the end weights :math:`D_r`.

    Returns
    -------
    ndarray (K, n_kappa, n_kappa)
    """
    K, d, m = pc.K, pc.d, pc.problem.n_kappa
    C, D, h = pc.method.C, pc.method.D, pc.h
    u = pc.unpack(w)
    X = np.concatenate([u["x"][j] for j in range(d)], axis=1)       # j-major columns
    Z = np.concatenate([u["z"][j] for j in range(d)], axis=1)
    A = shape_operator(pc.problem, X, _forcing(pc, amplitude), Z)    # (K d, m, m)
    A = A.reshape(d, K, m, m)
    I = np.eye(m)
    big = np.zeros((K, d * m, d * m))
    rhs = np.zeros((K, d * m, m))
    for j in range(d):
        rows = slice(j * m, (j + 1) * m)
        for r in range(1, d + 1):
            big[:, rows, (r - 1) * m:r * m] += C[r, j + 1] * I
        big[:, rows, j * m:(j + 1) * m] -= h * A[j]
        rhs[:, rows, :] = -C[0, j + 1] * I
    Y = np.linalg.solve(big, rhs)                                     # (K, d m, m)
    Phi = D[0] * np.broadcast_to(I, (K, m, m)).copy()
    for r in range(1, d + 1):
        Phi += D[r] * Y[:, (r - 1) * m:r * m, :]
    return Phi


def _lagrange_values(tau_nodes, tau) -> np.ndarray:
    """``L[i, r] = L_r(tau_i)`` for the Lagrange basis on ``tau_nodes``."""
    tau = np.asarray(tau, dtype=float)
    L = np.ones((tau.size, len(tau_nodes)))
    for r, tr in enumerate(tau_nodes):
        for q, tq in enumerate(tau_nodes):
            if q != r:
                L[:, r] *= (tau - tq) / (tr - tq)
    return L


def _orbit_between_nodes(pc, w, tau):
    """States on every interval at local times ``tau`` (collocation polynomial), shape
    ``(nx, K, len(tau))``."""
    u = pc.unpack(w)
    nodes = np.concatenate([u["x0"][None], u["x"]], axis=0)           # (d+1, nx, K)
    L = _lagrange_values(pc.method.tau, tau)                          # (n_tau, d+1)
    return np.einsum("ir,rxk->xki", L, nodes)


def continuous_transition_matrices(pc, w, amplitude: float = 1.0, substeps: int = 8) -> np.ndarray:
    r"""Magnus step matrices of :math:`\dot\Phi=A(t)\Phi` along the collocated orbit.

    See the module Notes (b).  ``substeps`` :math:`S` steps per collocation interval; returns
    ``(K S, n_kappa, n_kappa)`` in time order.
    """
    S = int(substeps)
    if S < 1 or S != substeps:
        raise InputError(f"substeps must be a positive integer, got {substeps!r}")
    K, m, h = pc.K, pc.problem.n_kappa, pc.h
    r3 = math.sqrt(3.0) / 6.0
    c = np.array([0.5 - r3, 0.5 + r3])
    tau = ((np.arange(S)[:, None] + c[None, :]) / S).ravel()          # (2 S,) step-major
    Xi = _orbit_between_nodes(pc, w, tau)                            # (nx, K, 2S)
    t = (np.arange(K)[:, None] + tau[None, :]) * h                    # (K, 2S)
    X = Xi.reshape(pc.nx, -1)
    P = amplitude * pc.problem.forcing_data(t.ravel())
    A = shape_operator(pc.problem, X, P).reshape(K * S, 2, m, m)
    Am, Ap = A[:, 0], A[:, 1]
    dt = h / S
    a1, a2 = 0.25 + r3, 0.25 - r3
    E1 = sla.expm(dt * (a1 * Am + a2 * Ap))
    E2 = sla.expm(dt * (a2 * Am + a1 * Ap))
    return E2 @ E1


def exponents_from_steps(mats, period: float, n_exponents: int = 3) -> dict:
    r"""Leading Floquet exponents of the product :math:`M=\Phi_{n-1}\cdots\Phi_0`.

    Returns ``leading`` (from the rescaled product and its dominant eigenvalue),
    ``leading_sign`` (sign of the real dominant multiplier, or ``nan`` if complex),
    ``exponents`` (``n_exponents`` values by two-period QR iteration, in the order of the
    flag, i.e. descending when reliable), ``reliable`` and ``log_scale``; see the module Notes.

    Notes
    -----
    Exponent :math:`j>1` from QR is limited by round-off *per step*: the product
    :math:`\Phi_kq_j` carries an error :math:`\sim10^{-16}\|\Phi_k\|\approx10^{-16}|(R_k)_{11}|`,
    which swamps :math:`(R_k)_{jj}` when :math:`|(R_k)_{jj}/(R_k)_{11}|\lesssim10^{-16}`, e.g.
    :math:`e^{-\delta(\lambda_3-\lambda_1)}=e^{-55}` for :math:`\delta=1/256` (measured:
    :math:`\mu_3=-10173` instead of :math:`-\lambda_3^{(N)}=-14617.6` at
    :math:`\varepsilon=0`, N = 16, K = 32, S = 8, while :math:`\mu_2=-3803.53708050` is exact).
    ``reliable[j]`` is ``min_k log|(R_k)_{jj}/(R_k)_{11}| > -20`` (worst-step relative
    contamination :math:`\lesssim10^{-16}e^{20}\approx5\cdot10^{-8}`); the leading exponent
    has no such limit.
    """
    mats = np.asarray(mats, dtype=float)
    m = mats.shape[1]
    Pm = np.eye(m)
    log_scale = 0.0
    for Phi in mats:
        Pm = Phi @ Pm
        s = np.linalg.norm(Pm)
        Pm /= s
        log_scale += math.log(s)
    ev = np.linalg.eigvals(Pm)
    rho = ev[np.argmax(np.abs(ev))]
    leading = (log_scale + math.log(abs(rho))) / period
    sign = float(np.sign(rho.real)) if abs(rho.imag) <= 1e-12 * abs(rho) else float("nan")
    q = min(int(n_exponents), m)
    Q = np.eye(m)[:, :q]
    for sweep in range(2):
        logs = np.zeros(q)
        worst = np.zeros(q)
        for Phi in mats:
            Q, R = np.linalg.qr(Phi @ Q)
            lr = np.log(np.abs(np.diag(R)))
            logs += lr
            worst = np.minimum(worst, lr - lr[0])
    return {"leading": float(leading), "leading_sign": sign, "exponents": logs / period,
            "reliable": worst > _LOG_SEPARATION_LIMIT, "log_scale": float(log_scale)}


def period_map_exponents(pc, w, amplitude: float = 1.0, substeps: int = 8, n_exponents: int = 3, discrete: bool = True,
                         continuous: bool = True) -> dict:
    r"""Floquet exponents of the shape's period map, discrete and continuous (module Notes).

    Parameters
    ----------
    pc : PeriodicCollocation
    w : array
        The collocated periodic orbit (``PeriodicSolution.w``); zeros for :math:`\varepsilon=0`.
    amplitude : float
        :math:`\varepsilon` used to solve for ``w``.
    substeps : int
        Commutator-free Magnus steps per collocation interval.
    n_exponents : int
        How many exponents the QR iteration reports.

    Returns
    -------
    dict
        ``discrete`` / ``continuous``: the dicts of :func:`exponents_from_steps`;
        ``floquet_exponent`` (continuous leading :math:`\mu_1`), ``floquet_exponent_discrete``,
        ``floquet_log10_multiplier`` (:math:`T\mu_1/\ln 10`, continuous), ``minus_lambda_1``
        (continuum :math:`-\lambda_1`), and the resolution (``n``, ``intervals``, ``degree``,
        ``collocation_scheme``, ``substeps``).
    """
    from ..eigen import eigenvalues

    T = pc.problem.period
    out = {"n": int(pc.problem.space.n), "intervals": pc.K, "degree": pc.d,
           "collocation_scheme": pc.method.scheme, "substeps": int(substeps),
           "minus_lambda_1": -float(eigenvalues(1)[0]), "period": T}
    if discrete:
        r = exponents_from_steps(discrete_transition_matrices(pc, w, amplitude), T, n_exponents)
        out["discrete"] = r
        out["floquet_exponent_discrete"] = r["leading"]
    if continuous:
        r = exponents_from_steps(continuous_transition_matrices(pc, w, amplitude, substeps),
                                 T, n_exponents)
        out["continuous"] = r
        out["floquet_exponent"] = r["leading"]
        out["floquet_log10_multiplier"] = r["leading"] * T / math.log(10.0)
    return out


# -------------------------------------------------------------------------------------------
# closed forms at eps = 0
# -------------------------------------------------------------------------------------------
def stability_function(method, z):
    r""":math:`R(z)=1+z\,b^{\mathsf T}(I-zA_{\rm B})^{-1}\mathbf 1` of the collocation method
    (Butcher ``method.A``, ``method.b``), for real or complex ``z`` (scalar or array)."""
    z = np.asarray(z, dtype=complex)
    d = method.degree
    I = np.eye(d)
    flat = z.ravel()
    vals = np.array([1.0 + zi * (method.b @ np.linalg.solve(I - zi * method.A, np.ones(d)))
                     for zi in flat])
    return vals.reshape(z.shape)


def discrete_shape_eigenvalues(problem) -> np.ndarray:
    r"""Eigenvalues :math:`\lambda_k^{(N)}` of :math:`\mathcal L_N=-A` at
    :math:`\varepsilon=0` (the discrete clamped :math:`\partial_s^4`), sorted by real part."""
    A0 = shape_operator(problem, np.zeros((problem.nx, 1)), np.zeros((problem.np_, 1)))[0]
    lam = -np.linalg.eigvals(A0)
    return lam[np.argsort(lam.real)]


def discrete_exponent_closed_form(pc) -> float:
    r""":math:`\frac KT\max_k\log|R(-h\lambda_k^{(N)})|` — the discrete exponent at :math:`\varepsilon=0`."""
    lam = discrete_shape_eigenvalues(pc.problem)
    R = stability_function(pc.method, -pc.h * lam)
    return float(pc.K * np.max(np.log(np.abs(R))) / pc.problem.period)
