r"""The paper's linear optimal-forcing problems (eqs. ``optimization``, ``optimization2``).

Problem statement (Sec. ``sec:obs``)
------------------------------------
The preferred curvature is a finite eigenmode sum in the convention of Thm. ``thm:swimming``,

.. math::

    \kappa_0(s,t) = \sum_{m=1}^{m_{max}}\sum_{k=1}^{k_{max}}
        \big(a_{m,k}\cos(\omega m t) - b_{m,k}\sin(\omega m t)\big)\psi_k(s),

and with :math:`x = (a_{1,1..k_{max}},\dots,a_{m_{max},\cdot},\, b_{1,\cdot},\dots)` the
finite-mode speed and work are quadratic forms :math:`U_{m_{max},k_{max}} = x^TQx`,
:math:`W_{m_{max},k_{max}} = x^TDx` (:func:`rftbench.linear.theory.quadratic_forms`;
:math:`D` is diagonal, :math:`D = \operatorname{diag}(d,d)`,
:math:`d_{m,k}=\frac{\lambda_k}{2}\frac{\omega^2m^2}{\omega^2m^2+\lambda_k^2}`).

* eq. ``optimization``: :math:`\min U` s.t. :math:`W = w` (``norm_constraint=False``);
* eq. ``optimization2``: :math:`\min U` s.t. :math:`W = w`, :math:`\sum a^2=\sum b^2=1`
  (sums over all :math:`m,k` as printed);
* the norm-only variant: :math:`\min U` s.t. :math:`\sum a^2=\sum b^2=1`
  (``work_constraint=False``), which is what the paper's cases 8, 9 realise (see below).

Both constraints off is unbounded below (:math:`U` is indefinite: reflection
:math:`s\mapsto1-s` maps :math:`Q\to-Q`) and is rejected.

Closed forms (the oracles the IPOPT multistart is tested against)
-----------------------------------------------------------------
*Work only.*  :math:`\min\{x^TQx : x^TDx=w\} = w\,\mu_{min}` with :math:`\mu_{min}` the smallest
generalised eigenvalue of :math:`(Q,D)` (:math:`D\succ0`), attained at its eigenvector scaled to
:math:`W=w`.  :math:`Q` and :math:`D` are block-diagonal in :math:`m`, so the minimiser lives in
a single temporal mode: at :math:`\omega=2\pi` it is :math:`m=1` (the paper's finding for
``subfig:optimize1``; the energy fraction in :math:`m=1` is reported by
:meth:`LinearOptimum.energy_fraction`).

*Norms only.*  :math:`\sum a^2=\sum b^2=1` implies :math:`|x|^2=2`, so
:math:`U\ge 2\lambda_{min}(Q)`.  The bound is attained: the quarter-period time shift
:math:`J:(a,b)\mapsto(-b,a)` (``Forcing.time_shifted(T/4)`` for :math:`m=1`) leaves both
:math:`a_ka_\ell+b_kb_\ell` and :math:`a_kb_\ell-b_ka_\ell` invariant, so :math:`JQ=QJ`,
:math:`J^2=-I`, and the :math:`\lambda_{min}` eigenspace contains the circle
:math:`x(\theta)=\cos\theta\,v+\sin\theta\,Jv` (for :math:`m=1` these are exactly the
continuous time shifts :math:`t\mapsto t+\theta/\omega` of one forcing).  On it

.. math::

    |a(\theta)|^2-|b(\theta)|^2 = \cos 2\theta\,(|a_v|^2-|b_v|^2) - 2\sin 2\theta\,a_v\!\cdot b_v ,

which changes sign under :math:`\theta\to\theta+\pi/2`, so it has exactly four zeros
:math:`\theta_0+j\pi/2` (generically): two optima :math:`x_0`, :math:`Jx_0` up to overall sign.

Feasibility of ``optimization2`` as printed
-------------------------------------------
With the norms fixed, :math:`W=\sum d_{m,k}(a_{m,k}^2+b_{m,k}^2)\in[2\min d, 2\max d]`
(the extremes at :math:`a=b=e_{k^*}`).  At :math:`\omega=2\pi`, :math:`\max d = d_{1,1}
= \frac{\lambda_1}{2}\frac{\omega^2}{\omega^2+\lambda_1^2}\approx0.03943`, so
:math:`W\le0.07886 < 1`: the printed problem (``m_max=1, k_max=12, W=1``) is **infeasible**.
:func:`solve_linear_optimum` detects this before solving (``a_priori_feasible=False``), still runs
IPOPT (whose statuses are recorded as independent evidence) and never rescales :math:`W`.

Measured (``omega=2*pi``, ``gamma=1``; the tests recompute every number)
------------------------------------------------------------------------
* ``optimization``, ``m_max=3, k_max=10, W=1``: :math:`\min U=-4.58814` (closed form
  :math:`\mu_{min}=-4.588137770629`), energy fraction in :math:`m=1` equal to 1 to round-off
  (:math:`m=2,3` carry :math:`<10^{-30}`).  The paper's "perfectly odd :math:`A_1`, perfectly
  even :math:`B_1`" holds, after the best time shift (:func:`parity_phase`), to a relative
  :math:`L^2` defect of :math:`2.7\times10^{-5}` (:math:`A_1`) and :math:`1.4\times10^{-5}`
  (:math:`B_1`): nearly, not exactly.
* ``optimization2`` printed: infeasible, :math:`W\in[1.66\times10^{-5},\,0.0788555]` on the
  norm sphere; every IPOPT start returns ``Infeasible_Problem_Detected`` at
  :math:`a=\pm e_1`, :math:`b=\pm e_1`, :math:`W=0.0788555`.  With a feasible ``work``
  (e.g. 0.05) IPOPT's best start attains the Lagrangian dual bound
  (:func:`work_and_norm_dual_bound`) to :math:`10^{-12}`.
* norm-only, ``m_max=1, k_max=12``: :math:`\min U=2\lambda_{min}(Q)=-0.0252211` at
  :math:`W=0.0426091`; the paper prints :math:`-0.1008` (``fig:optimize``), a ratio of
  :math:`3.997`, i.e. about a factor 4 (:math:`4\times(-0.0252211)=-0.10088`) which we cannot
  attribute to any normalisation in the paper's formulas; we report both and do not rescale.
  (For comparison, Table ``tab:comparison`` reports nonlinear displacements
  :math:`-0.1201`, :math:`-0.1226` over 5 time units for cases 8, 9; the linear value gives
  :math:`5\times(-0.0252211)=-0.1261`, the printed one :math:`-0.504`.)
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import scipy.linalg

from ..model import Forcing, Params, Profile, eigen_combination, eigenmode_forcing, two_mode
from ..eigen import _check_kmax
from .theory import quadratic_forms
from .._util import InputError

__all__ = [
    "LinearOptimum", "LinearOptimumCase", "ClosedForm", "solve_linear_optimum",
    "work_range_under_norms", "max_work_under_norms", "work_constrained_closed_form",
    "norm_constrained_closed_form", "closed_form_mean_speed", "work_and_norm_dual_bound",
    "norm_constrained_optima", "parity_phase", "FEASIBILITY_TOL", "MAX_NLP_MODES",
]

#: A point is *feasible* when every constraint residual (work residual relative to the target)
#: is at most this.
FEASIBILITY_TOL = 1e-8

#: Largest ``m_max * k_max`` handed to IPOPT.  Building the SX graph of the dense form
#: ``x^T Q x`` and its symbolic Hessian costs more than ``(m k)^2``: measured nlpsol build times
#: 0.04 s (k=12), 5.6 s (k=100), 280 s (k=300) for m=1 (MX with ``bilin``: 67 s at k=300).
#: The closed forms have no such limit.
MAX_NLP_MODES = 100

_IPOPT_QUIET = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"}


# --------------------------------------------------------------------------------------------
# validation
# --------------------------------------------------------------------------------------------
def _check_int(value, name: str, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise InputError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _check_sizes(m_max, k_max) -> tuple[int, int]:
    m_max = _check_int(m_max, "m_max")
    _check_kmax(k_max)
    return m_max, int(k_max)


def _check_work(work) -> float:
    try:
        w = float(work)
    except (TypeError, ValueError):
        raise InputError(f"work must be a number, got {work!r}") from None
    if not math.isfinite(w) or w <= 0.0:
        raise InputError(f"work must be finite and > 0, got {work!r}")
    return w


def _split(x: np.ndarray, m_max: int, k_max: int) -> tuple[np.ndarray, np.ndarray]:
    n = m_max * k_max
    return x[:n].reshape(m_max, k_max).copy(), x[n:].reshape(m_max, k_max).copy()


def _J(x: np.ndarray) -> np.ndarray:
    """Quarter-period time shift :math:`(a,b)\\mapsto(-b,a)` on the stacked vector."""
    n = x.size // 2
    return np.concatenate([-x[n:], x[:n]])


def _frozen(arr) -> np.ndarray:
    out = np.array(arr, dtype=float)
    out.setflags(write=False)
    return out


# --------------------------------------------------------------------------------------------
# feasibility and closed forms
# --------------------------------------------------------------------------------------------
def work_range_under_norms(m_max: int, k_max: int,
                           omega: float = 2 * math.pi) -> tuple[float, float]:
    r"""Range of :math:`W_{m_{max},k_{max}}` on :math:`\{\sum a^2=\sum b^2=1\}` (eq. ``work``).

    Returns
    -------
    (W_min, W_max) : tuple of float
        :math:`(2\min_{m,k} d_{m,k},\ 2\max_{m,k} d_{m,k})`; both ends are attained at
        :math:`a=b=e_{(m,k)}`.  ``optimization2`` with :math:`W=w` is feasible iff
        :math:`W_{min}\le w\le W_{max}`.
    """
    m_max, k_max = _check_sizes(m_max, k_max)
    omega = Params(omega=omega).omega
    _, D = quadratic_forms(m_max, k_max, omega, 1.0)
    d = np.diag(D)[: m_max * k_max]
    return 2.0 * float(d.min()), 2.0 * float(d.max())


def max_work_under_norms(m_max: int, k_max: int, omega: float = 2 * math.pi) -> float:
    r"""Largest :math:`W_{m_{max},k_{max}}` compatible with :math:`\sum a^2=\sum b^2=1`:
    :math:`2\max_{m,k}d_{m,k}` (:math:`\approx0.07886` at :math:`\omega=2\pi`, attained at
    :math:`a=b=e_{1,1}`).  See :func:`work_range_under_norms`."""
    return work_range_under_norms(m_max, k_max, omega)[1]


@dataclass(frozen=True, eq=False)
class ClosedForm:
    r"""A closed-form optimum of the finite-mode problem.

    Attributes
    ----------
    mean_speed : float
        The optimal :math:`U_{m_{max},k_{max}}`.
    eigenvalue : float
        :math:`\mu_{min}` of :math:`(Q,D)` (work only) or :math:`\lambda_{min}(Q)` (norms only).
    multiplicity : int
        Dimension of the minimising eigenspace (even, by :math:`JQ=QJ`; 2 generically).
    a, b : ndarray, shape (m_max, k_max)
        One minimiser (for norms only: one with :math:`|a|=|b|=1`).
    gap : float
        Distance from the minimising eigenvalue to the next distinct one.
    """

    mean_speed: float
    eigenvalue: float
    multiplicity: int
    a: np.ndarray
    b: np.ndarray
    gap: float


def _multiplicity(vals: np.ndarray) -> tuple[int, float]:
    scale = max(float(np.max(np.abs(vals))), np.finfo(float).tiny)
    close = np.abs(vals - vals[0]) <= 1e-9 * scale
    mult = int(np.count_nonzero(close))
    gap = float(vals[mult] - vals[0]) if mult < vals.size else math.inf
    return mult, gap


def work_constrained_closed_form(m_max: int, k_max: int, *, work: float = 1.0, gamma: float = 1.0,
                                 omega: float = 2 * math.pi) -> ClosedForm:
    r"""Eq. ``optimization`` in closed form: :math:`\min\{x^TQx: x^TDx=w\}=w\,\mu_{min}(Q,D)`.

    The generalised symmetric-definite eigenproblem :math:`Qv=\mu Dv` is solved by
    :func:`scipy.linalg.eigh`; the eigenvector is scaled to :math:`v^TDv=w`.
    """
    m_max, k_max = _check_sizes(m_max, k_max)
    work = _check_work(work)
    p = Params(gamma, omega)
    Q, D = quadratic_forms(m_max, k_max, p.omega, p.gamma)
    vals, vecs = scipy.linalg.eigh(Q, D)
    mult, gap = _multiplicity(vals)
    v = vecs[:, 0]
    v = v * math.sqrt(work / float(v @ D @ v))
    a, b = _split(v, m_max, k_max)
    return ClosedForm(float(work * vals[0]), float(vals[0]), mult, _frozen(a), _frozen(b), gap)


def _balanced_points(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r"""The two points (up to sign) of :math:`|a|=|b|` on the circle
    :math:`\cos\theta\,v+\sin\theta\,Jv` through a unit vector ``v``, scaled to :math:`|x|^2=2`.

    Solves :math:`\cos2\theta\,p = 2q\sin2\theta` with :math:`p=|a_v|^2-|b_v|^2`,
    :math:`q=a_v\cdot b_v`: :math:`2\theta_0=\operatorname{atan2}(p,2q)`.  Returns
    :math:`x(\theta_0)` and :math:`x(\theta_0+\pi/2)=Jx(\theta_0)`.
    """
    v = v / np.linalg.norm(v)
    n = v.size // 2
    av, bv = v[:n], v[n:]
    p, q = float(av @ av - bv @ bv), float(av @ bv)
    th = 0.5 * math.atan2(p, 2.0 * q)
    x0 = math.sqrt(2.0) * (math.cos(th) * v + math.sin(th) * _J(v))
    return x0, _J(x0)


def _sign_fixed(x: np.ndarray) -> np.ndarray:
    """Overall sign rule: the largest-magnitude coefficient of ``a`` is positive."""
    n = x.size // 2
    i = int(np.argmax(np.abs(x[:n])))
    return x if x[i] > 0 else -x


def norm_constrained_closed_form(m_max: int, k_max: int, *, gamma: float = 1.0,
                                 omega: float = 2 * math.pi) -> ClosedForm:
    r"""The norm-only variant of eq. ``optimization2`` in closed form:
    :math:`\min\{x^TQx:\sum a^2=\sum b^2=1\}=2\lambda_{min}(Q)`, attained on the
    :math:`J`-circle of the :math:`\lambda_{min}` eigenspace at a point with :math:`|a|=|b|=1`
    (module notes).  The returned point is the first of :func:`_balanced_points` with the sign
    rule of :func:`_sign_fixed`.
    """
    m_max, k_max = _check_sizes(m_max, k_max)
    p = Params(gamma, omega)
    Q, _ = quadratic_forms(m_max, k_max, p.omega, p.gamma)
    vals, vecs = np.linalg.eigh(Q)
    mult, gap = _multiplicity(vals)
    x0, _ = _balanced_points(vecs[:, 0])
    a, b = _split(_sign_fixed(x0), m_max, k_max)
    return ClosedForm(float(2.0 * vals[0]), float(vals[0]), mult, _frozen(a), _frozen(b), gap)


def closed_form_mean_speed(m_max: int, k_max: int, *, work_constraint: bool = True,
                           norm_constraint: bool = True, work: float = 1.0, gamma: float = 1.0,
                           omega: float = 2 * math.pi) -> float | None:
    """The closed-form optimum for one constraint set, or ``None`` when both are on (no closed
    form for eq. ``optimization2`` with a feasible ``work``; infeasible otherwise)."""
    if work_constraint and norm_constraint:
        return None
    if work_constraint:
        return work_constrained_closed_form(m_max, k_max, work=work, gamma=gamma,
                                            omega=omega).mean_speed
    if norm_constraint:
        return norm_constrained_closed_form(m_max, k_max, gamma=gamma, omega=omega).mean_speed
    raise InputError("at least one of work_constraint, norm_constraint must be on "
                     "(min U without constraints is unbounded)")


def work_and_norm_dual_bound(m_max: int, k_max: int, *, work: float, gamma: float = 1.0,
                             omega: float = 2 * math.pi) -> float:
    r"""Lagrangian dual value of eq. ``optimization2`` with a feasible ``work``: a certificate.

    For every feasible :math:`x` (so :math:`|x|^2=2`, :math:`x^TDx=w`) and every :math:`\mu`,
    :math:`x^TQx = x^T(Q-\mu D)x+\mu w \ge g(\mu) := 2\lambda_{min}(Q-\mu D)+\mu w`, so
    :math:`\max_\mu g` is a lower bound (weak duality).  :math:`g` is concave; its maximiser is
    found by bisection on the supergradient :math:`w-2v^TDv` (:math:`v` a unit
    :math:`\lambda_{min}` eigenvector).

    The bound is tight: dropping :math:`|a|=|b|` for :math:`|x|^2=2` loses nothing (the
    :math:`J`-circle argument of the module notes applies, since :math:`QJ`, :math:`DJ` are
    antisymmetric), and for the resulting problem with two quadratic constraints, one of them
    positive definite, the joint range of the three forms is convex for :math:`n\ge3`
    (Polyak, J. Optim. Theory Appl. 99, 1998), so there is no duality gap.  Measured: IPOPT's best
    start equals it to :math:`10^{-12}` relative.

    Raises
    ------
    ValueError
        If ``work`` is outside :func:`work_range_under_norms` (then the problem is infeasible).
    """
    m_max, k_max = _check_sizes(m_max, k_max)
    work = _check_work(work)
    p = Params(gamma, omega)
    lo_w, hi_w = work_range_under_norms(m_max, k_max, p.omega)
    if not (lo_w < work < hi_w):
        raise InputError(f"work = {work:g} is not inside ({lo_w:.6g}, {hi_w:.6g}): infeasible")
    Q, D = quadratic_forms(m_max, k_max, p.omega, p.gamma)

    def g(mu):
        lam, V = np.linalg.eigh(Q - mu * D)
        v = V[:, 0]
        return 2.0 * lam[0] + mu * work, work - 2.0 * float(v @ D @ v)

    lo, hi = -1.0, 1.0
    while g(lo)[1] < 0 and lo > -1e15:
        lo *= 2.0
    while g(hi)[1] > 0 and hi < 1e15:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if g(mid)[1] > 0:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-15 * max(1.0, abs(mid)):
            break
    return float(max(g(lo)[0], g(hi)[0]))


# --------------------------------------------------------------------------------------------
# IPOPT multistart
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class LinearOptimum:
    r"""Result of :func:`solve_linear_optimum` (eqs. ``optimization``, ``optimization2``).

    Attributes
    ----------
    m_max, k_max : int
    work_constraint, norm_constraint : bool
        Which constraints were imposed.
    work_target : float or None
        :math:`w` in :math:`W=w` (``None`` without the work constraint).
    status : str
        IPOPT ``return_status`` of the best start (the feasible start of least :math:`U`, else
        the start of least constraint violation).
    feasible : bool
        Best point satisfies every constraint to :data:`FEASIBILITY_TOL`.
    mean_speed, work : float
        :math:`U_{m_{max},k_{max}}` and :math:`W_{m_{max},k_{max}}` at the best point.
    a, b : ndarray, shape (m_max, k_max)
        Best point.
    constraint_violation : float
        Largest residual at the best point: :math:`|W/w-1|`, :math:`|\sum a^2-1|`,
        :math:`|\sum b^2-1|` (those imposed).
    starts : tuple of dict
        One record per start, in start order: ``start``, ``return_status``, ``success``,
        ``iterations``, ``objective`` (:math:`U` at the returned point), ``work``,
        ``constraint_violation``, ``feasible``, and ``start_objective``, ``start_violation``
        (:math:`U` and the residual at the projected start).
    best_start : int
        Index of the best start.
    a_priori_feasible : bool
        Result of the feasibility test done before solving (work within
        :func:`work_range_under_norms` when both constraints are on; always ``True`` otherwise).
    infeasibility : str or None
        Why the problem is infeasible, with the evidence, if it is.
    work_range_under_norms : tuple of float
        :math:`(W_{min},W_{max})` on the norm sphere (whatever constraints were imposed).
    closed_form_mean_speed : float or None
        The closed-form optimum (:func:`closed_form_mean_speed`).
    dual_bound : float or None
        With both constraints and a feasible ``work``: :func:`work_and_norm_dual_bound`, a
        certified lower bound that IPOPT's best start attains.
    seed, gamma, omega : as passed.
    """

    m_max: int
    k_max: int
    work_constraint: bool
    norm_constraint: bool
    work_target: float | None
    status: str
    feasible: bool
    mean_speed: float
    work: float
    a: np.ndarray
    b: np.ndarray
    constraint_violation: float
    starts: tuple
    best_start: int
    a_priori_feasible: bool
    infeasibility: str | None
    work_range_under_norms: tuple
    closed_form_mean_speed: float | None
    dual_bound: float | None
    seed: int
    gamma: float
    omega: float

    @property
    def max_work_under_norms(self) -> float:
        """:math:`W_{max}` of :attr:`work_range_under_norms`."""
        return self.work_range_under_norms[1]

    def profiles(self, m: int = 1) -> tuple[Profile, Profile]:
        r""":math:`A_m=\sum_k a_{m,k}\psi_k`, :math:`B_m=\sum_k b_{m,k}\psi_k` as profiles."""
        m = _check_int(m, "m")
        if m > self.m_max:
            raise InputError(f"m must be <= m_max = {self.m_max}, got {m}")
        return (eigen_combination(self.a[m - 1], name=f"A_{m}"),
                eigen_combination(self.b[m - 1], name=f"B_{m}"))

    def A(self, s, m: int = 1, deriv: int = 0) -> np.ndarray:
        r""":math:`\partial_s^n A_m(s)`."""
        return self.profiles(m)[0](s, deriv)

    def B(self, s, m: int = 1, deriv: int = 0) -> np.ndarray:
        r""":math:`\partial_s^n B_m(s)`."""
        return self.profiles(m)[1](s, deriv)

    @property
    def forcing(self) -> Forcing:
        r"""The optimal :math:`\kappa_0=\sum(A_m\cos\omega mt-B_m\sin\omega mt)` (no rescaling)."""
        return eigenmode_forcing(self.a, self.b, self.omega, label=f"linear optimum "
                                 f"m_max={self.m_max} k_max={self.k_max}")

    def energy_fraction(self) -> np.ndarray:
        r"""Fraction of :math:`\sum_{m,k}(a^2+b^2)` carried by each temporal mode :math:`m`."""
        e = np.sum(self.a**2 + self.b**2, axis=1)
        return e / e.sum()

    def work_fraction(self) -> np.ndarray:
        r"""Fraction of :math:`W` carried by each temporal mode :math:`m`."""
        _, D = quadratic_forms(self.m_max, self.k_max, self.omega, self.gamma)
        d = np.diag(D)[: self.m_max * self.k_max].reshape(self.m_max, self.k_max)
        e = np.sum(d * (self.a**2 + self.b**2), axis=1)
        return e / e.sum()

    def as_dict(self) -> dict:
        """Plain-data summary (lists, floats) for JSON output."""
        return {
            "status": self.status, "feasible": self.feasible, "mean_speed": self.mean_speed,
            "work": self.work, "constraint_violation": self.constraint_violation,
            "a": self.a.tolist(), "b": self.b.tolist(), "m_max": self.m_max,
            "k_max": self.k_max, "work_constraint": self.work_constraint,
            "norm_constraint": self.norm_constraint, "work_target": self.work_target,
            "seed": self.seed, "gamma": self.gamma, "omega": self.omega,
            "best_start": self.best_start, "starts": [dict(s) for s in self.starts],
            "a_priori_feasible": self.a_priori_feasible, "infeasibility": self.infeasibility,
            "min_work_under_norms": self.work_range_under_norms[0],
            "max_work_under_norms": self.work_range_under_norms[1],
            "closed_form_mean_speed": self.closed_form_mean_speed,
            "dual_bound": self.dual_bound,
            "energy_fraction_by_m": self.energy_fraction().tolist(),
            "work_fraction_by_m": self.work_fraction().tolist(),
        }


def _tilt_to(u: np.ndarray, d: np.ndarray, target: float) -> np.ndarray:
    r"""Unit vector :math:`\propto e^{\beta d}\odot u` with :math:`\sum d_iu_i^2 = ` ``target``.

    :math:`\beta\mapsto\sum d u_\beta^2` is increasing (its derivative is twice a variance), from
    :math:`\min d` to :math:`\max d` over the support of ``u``; bisection on :math:`\beta`.
    """
    scale = float(d.max() - d.min())
    if scale == 0.0:
        return u / np.linalg.norm(u)
    z = (d - d.max()) / scale                       # in [-1, 0]

    def at(beta):
        e = np.exp(beta * (z - (z.max() if beta > 0 else z.min())))
        y = e * u
        return y / np.linalg.norm(y)

    lo, hi = -1.0, 1.0
    while float(d @ at(lo) ** 2) > target and lo > -1e6:
        lo *= 2.0
    while float(d @ at(hi) ** 2) < target and hi < 1e6:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if float(d @ at(mid) ** 2) < target:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-14 * max(1.0, abs(mid)):
            break
    return at(0.5 * (lo + hi))


def _project_start(x: np.ndarray, d: np.ndarray, work_constraint: bool, norm_constraint: bool,
                   work: float, feasible: bool) -> np.ndarray:
    """Project a random start onto the constraints where possible (``d``: one half of diag D)."""
    n = d.size
    a, b = x[:n], x[n:]
    if norm_constraint:
        a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
        if work_constraint and feasible:
            a, b = _tilt_to(a, d, work / 2.0), _tilt_to(b, d, work / 2.0)
        return np.concatenate([a, b])
    W = float(d @ a**2 + d @ b**2)
    return x * math.sqrt(work / W)


def _residuals(x, D, n, work_constraint, norm_constraint, work) -> np.ndarray:
    r = []
    if work_constraint:
        r.append(float(x @ D @ x) / work - 1.0)
    if norm_constraint:
        r += [float(x[:n] @ x[:n]) - 1.0, float(x[n:] @ x[n:]) - 1.0]
    return np.array(r)


@lru_cache(maxsize=16)
def _solver(m_max, k_max, gamma, omega, work_constraint, norm_constraint, work, max_iter, tol):
    import casadi as ca

    Q, D = quadratic_forms(m_max, k_max, omega, gamma)
    n = m_max * k_max
    x = ca.SX.sym("x", 2 * n)
    f = 0
    for m in range(m_max):    # Q is block diagonal in m: one dense 2k x 2k block per mode
        idx = np.r_[m * k_max:(m + 1) * k_max, n + m * k_max:n + (m + 1) * k_max]
        xm = ca.vertcat(*[x[int(i)] for i in idx])
        f = f + ca.dot(xm, ca.mtimes(ca.DM(Q[np.ix_(idx, idx)]), xm))
    g = []
    if work_constraint:       # scaled: W/w - 1 = 0
        g.append(ca.dot(ca.DM(np.diag(D) / work), x * x) - 1.0)
    if norm_constraint:
        g += [ca.sumsqr(x[:n]) - 1.0, ca.sumsqr(x[n:]) - 1.0]
    opts = dict(_IPOPT_QUIET)
    opts.update({"ipopt.max_iter": int(max_iter), "ipopt.tol": tol,
                 "ipopt.constr_viol_tol": tol})
    return ca.nlpsol("linear_optimum", "ipopt", {"x": x, "f": f, "g": ca.vertcat(*g)}, opts)


def solve_linear_optimum(m_max: int, k_max: int, *, work_constraint: bool = True,
                         norm_constraint: bool = True, work: float = 1.0, starts: int = 20,
                         seed: int = 0, gamma: float = 1.0, omega: float = 2 * math.pi,
                         max_iter: int = 500, tol: float = 1e-12) -> LinearOptimum:
    r"""Minimise :math:`U_{m_{max},k_{max}}` (eqs. ``optimization``/``optimization2``) by IPOPT.

    Parameters
    ----------
    m_max, k_max : int
        Temporal and spatial modes, ``>= 1``, with ``m_max * k_max <=`` :data:`MAX_NLP_MODES`.
    work_constraint : bool
        Impose :math:`W_{m_{max},k_{max}} = ` ``work`` (eq. ``work``).
    norm_constraint : bool
        Impose :math:`\sum_{m,k}a_{m,k}^2=\sum_{m,k}b_{m,k}^2=1`.  At least one must be on.
    work : float
        Target work, finite and ``> 0``.
    starts : int
        Number of random starts (``>= 1``).
    seed : int
        Seed of ``numpy.random.default_rng``; start ``i`` is the ``i``-th standard-normal draw
        of size ``2 m_max k_max``, projected onto the constraints: norms by normalising
        :math:`a`, :math:`b`; work by scaling (work only) or, with both, by exponential
        tilting :math:`a\propto e^{\beta d}\odot a` of each half to :math:`W/2` (possible iff the
        problem is feasible).
    gamma, omega : float
        :math:`\gamma>-1`, :math:`\omega>0`.
    max_iter, tol : int, float
        IPOPT ``max_iter``, ``tol`` and ``constr_viol_tol`` (constraints are scaled to be
        :math:`O(1)`: :math:`W/w-1`).

    Returns
    -------
    LinearOptimum

    Notes
    -----
    The NLP is built once per problem (cached) with ``casadi.nlpsol('ipopt')`` on an SX graph;
    the objective is assembled per temporal mode because :math:`Q` is block diagonal in
    :math:`m`.  Infeasibility is detected *before* solving from
    :func:`work_range_under_norms`; IPOPT is still run from every start and its statuses are
    recorded (typically ``Infeasible_Problem_Detected``), ``feasible`` is then ``False`` and
    :math:`W` is never rescaled to make the problem feasible.
    """
    m_max, k_max = _check_sizes(m_max, k_max)
    if m_max * k_max > MAX_NLP_MODES:
        raise InputError(f"m_max * k_max must be <= {MAX_NLP_MODES} for the IPOPT problem, got "
                         f"{m_max * k_max} (use the closed forms for larger problems)")
    starts = _check_int(starts, "starts")
    seed = _check_int(seed, "seed", 0)
    max_iter = _check_int(max_iter, "max_iter")
    work = _check_work(work)
    if not (work_constraint or norm_constraint):
        raise InputError("at least one of work_constraint, norm_constraint must be on "
                         "(min U without constraints is unbounded)")
    tol = float(tol)
    if not (math.isfinite(tol) and tol > 0):
        raise InputError(f"tol must be finite and > 0, got {tol!r}")
    p = Params(gamma, omega)
    gamma, omega = p.gamma, p.omega

    Q, D = quadratic_forms(m_max, k_max, omega, gamma)
    n = m_max * k_max
    d = np.diag(D)[:n]
    wrange = (2.0 * float(d.min()), 2.0 * float(d.max()))
    infeasibility = None
    if work_constraint and norm_constraint and not (wrange[0] <= work <= wrange[1]):
        infeasibility = (f"W = {work:g} is outside [{wrange[0]:.6g}, {wrange[1]:.6g}], the range "
                         f"of W on sum a^2 = sum b^2 = 1 (2 min/max of diag D)")
    closed = closed_form_mean_speed(m_max, k_max, work_constraint=work_constraint,
                                    norm_constraint=norm_constraint, work=work, gamma=gamma,
                                    omega=omega)
    dual = None
    if work_constraint and norm_constraint and wrange[0] < work < wrange[1]:
        dual = work_and_norm_dual_bound(m_max, k_max, work=work, gamma=gamma, omega=omega)

    solver = _solver(m_max, k_max, gamma, omega, bool(work_constraint), bool(norm_constraint),
                     work, max_iter, tol)
    rng = np.random.default_rng(seed)
    records, points = [], []
    for i in range(starts):
        x0 = _project_start(rng.standard_normal(2 * n), d, work_constraint, norm_constraint,
                            work, infeasibility is None)
        viol0 = float(np.max(np.abs(_residuals(x0, D, n, work_constraint, norm_constraint,
                                               work))))
        sol = solver(x0=x0, lbg=0.0, ubg=0.0)
        st = solver.stats()
        x = np.asarray(sol["x"], dtype=float).ravel()
        res = _residuals(x, D, n, work_constraint, norm_constraint, work)
        viol = float(np.max(np.abs(res)))
        records.append({
            "start": i, "return_status": str(st["return_status"]), "success": bool(st["success"]),
            "iterations": int(st["iter_count"]), "objective": float(x @ Q @ x),
            "work": float(x @ D @ x), "constraint_violation": viol,
            "feasible": bool(viol <= FEASIBILITY_TOL),
            "start_objective": float(x0 @ Q @ x0), "start_violation": viol0,
        })
        points.append(x)

    feas = [r for r in records if r["feasible"]]
    if feas:
        best = min(feas, key=lambda r: (r["objective"], r["start"]))
    else:
        best = min(records, key=lambda r: (r["constraint_violation"], r["start"]))
    x = points[best["start"]]
    a, b = _split(x, m_max, k_max)
    return LinearOptimum(
        m_max=m_max, k_max=k_max, work_constraint=bool(work_constraint),
        norm_constraint=bool(norm_constraint), work_target=work if work_constraint else None,
        status=best["return_status"], feasible=best["feasible"] and infeasibility is None,
        mean_speed=best["objective"], work=best["work"], a=_frozen(a), b=_frozen(b),
        constraint_violation=best["constraint_violation"], starts=tuple(records),
        best_start=best["start"], a_priori_feasible=infeasibility is None,
        infeasibility=infeasibility, work_range_under_norms=wrange,
        closed_form_mean_speed=closed, dual_bound=dual, seed=seed, gamma=gamma, omega=omega)


def parity_phase(a, b) -> dict:
    r"""The time shift of an :math:`m=1` forcing that makes :math:`A_1` most nearly odd and
    :math:`B_1` most nearly even about :math:`s=1/2` (the paper's observation for
    ``subfig:optimize1``: "perfectly odd ... perfectly even").

    Over the shifts :math:`(a,b)\mapsto(a\cos\theta-b\sin\theta,\ a\sin\theta+b\cos\theta)`
    (``Forcing.time_shifted(theta/omega)``) the wrong-parity energy
    :math:`\|a_{k\,odd}\|^2+\|b_{k\,even}\|^2` (:math:`\psi_k` is even about 1/2 for odd
    :math:`k`) is a quadratic form in :math:`(\cos\theta,\sin\theta)`; its minimum is the
    smallest eigenvalue of a :math:`2\times2` matrix.

    Parameters
    ----------
    a, b : array_like, shape (k_max,)

    Returns
    -------
    dict
        ``theta`` (minimising phase), ``defect_A`` and ``defect_B`` (relative :math:`L^2` norms
        of the wrong-parity parts of :math:`A_1`, :math:`B_1` at ``theta``; 0 for exact parity).
    """
    a = np.asarray(a, dtype=float).ravel()
    b = np.asarray(b, dtype=float).ravel()
    if a.shape != b.shape or a.size == 0:
        raise InputError(f"a and b must be non-empty of the same length, got {a.shape}, {b.shape}")
    x = np.concatenate([a, b])
    k = np.arange(1, a.size + 1)
    wrong = np.concatenate([k % 2 == 1, k % 2 == 0]).astype(float)
    Y = np.stack([x, _J(x)], axis=1)
    w, V = np.linalg.eigh(Y.T @ (wrong[:, None] * Y))
    th = math.atan2(V[1, 0], V[0, 0])
    y = Y @ np.array([math.cos(th), math.sin(th)])
    ya, yb = y[: a.size], y[a.size:]
    return {"theta": th,
            "defect_A": float(np.linalg.norm(ya[k % 2 == 1]) / np.linalg.norm(ya)),
            "defect_B": float(np.linalg.norm(yb[k % 2 == 0]) / np.linalg.norm(yb))}


# --------------------------------------------------------------------------------------------
# the paper's cases 8 and 9
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class LinearOptimumCase:
    r"""One of the two norm-constrained optima used as the paper's cases 8 and 9.

    Attributes
    ----------
    case : str
        ``"8"`` (``subfig:optimize2``) or ``"9"`` (``subfig:optimize3``).
    a, b : ndarray, shape (k_max,)
        Coefficients of :math:`A_1=\sum a_k\psi_k`, :math:`B_1=\sum b_k\psi_k` in the
        eigenmode convention :math:`\kappa_0=A_1\cos\omega t-B_1\sin\omega t`;
        :math:`|a|=|b|=1`.
    mean_speed : float
        :math:`U_{1,k_{max}}=2\lambda_{min}(Q)` of this forcing (eq. ``swim_speed2``).
    mean_speed_literal : float
        :math:`U_{1,k_{max}}` of the literal reading
        :math:`\kappa_0=A_1\cos\omega t+B_1\sin\omega t`
        (:math:`b\to-b`), which swims the other way.
    work : float
        :math:`W_{1,k_{max}}` (the same for both readings and both optima).
    parity : str
        ``"A odd, B even"`` or ``"A even, B odd"`` about :math:`s=1/2` (the dominant parity).
    parity_defect : tuple of float
        :math:`(\|A_1^{\rm wrong}\|,\|B_1^{\rm wrong}\|)`: the :math:`L^2` norms of the parts of
        :math:`A_1`, :math:`B_1` with the non-dominant parity (0 for exact parity).
    multiplicity, gap : int, float
        Dimension of the :math:`\lambda_{min}` eigenspace (2) and the gap to the next eigenvalue.
    forcing : Forcing
        ``two_mode(A_1, -B_1)``: :math:`F_1=A_1`, :math:`F_2=-B_1`, the forcing that realises the
        optimum (see :func:`norm_constrained_optima`).
    literal_forcing : Forcing
        ``two_mode(A_1, B_1)``: the paper's text read literally.
    omega, gamma : float
    """

    case: str
    a: np.ndarray
    b: np.ndarray
    mean_speed: float
    mean_speed_literal: float
    work: float
    parity: str
    parity_defect: tuple
    multiplicity: int
    gap: float
    forcing: Forcing = field(repr=False)
    literal_forcing: Forcing = field(repr=False)
    omega: float = 2 * math.pi
    gamma: float = 1.0

    def A(self, s, deriv: int = 0) -> np.ndarray:
        r""":math:`\partial_s^nA_1(s)`."""
        return eigen_combination(self.a, name="A_1")(s, deriv)

    def B(self, s, deriv: int = 0) -> np.ndarray:
        r""":math:`\partial_s^nB_1(s)`."""
        return eigen_combination(self.b, name="B_1")(s, deriv)


def _parity_parts(c: np.ndarray) -> tuple[float, float]:
    """(even part, odd part) L2 norms about s = 1/2: psi_k is even for odd k, odd for even k."""
    return float(np.linalg.norm(c[0::2])), float(np.linalg.norm(c[1::2]))


@lru_cache(maxsize=8)
def norm_constrained_optima(k_max: int = 12, gamma: float = 1.0, omega: float = 2 * math.pi
                            ) -> tuple[LinearOptimumCase, LinearOptimumCase]:
    r"""The two distinct optima of the norm-constrained variant of eq. ``optimization2``
    (``m_max = 1``), in closed form: the paper's cases 8 and 9 (Sec. ``subsec:swim_num``).

    Construction
    ------------
    The minimisers of :math:`U=x^TQx` on :math:`|a|=|b|=1` are the points with :math:`|a|=|b|`
    on the circle :math:`x(\theta)=\sqrt2(\cos\theta\,v+\sin\theta\,Jv)` of the (2-D,
    :math:`J`-invariant) :math:`\lambda_{min}(Q)` eigenspace: :math:`\pm x_0`, :math:`\pm Jx_0`
    (module notes).  The overall sign is fixed so that the largest-magnitude coefficient of
    :math:`a` is positive.  Since :math:`J` is the quarter-period time shift, **the two optima
    are one forcing shifted by a quarter period**: with this sign rule case 9 is exactly case 8
    time-shifted by :math:`T/4` (``Forcing.time_shifted(T/4)``; tested).  Linear theory cannot
    tell them apart; a simulation started from a straight filament at :math:`t=0` sees two
    different start-up phases, so they may differ through the transient (e.g. the orientation
    reached), which is one possible reason for the paper's two Table ``tab:comparison``
    entries (:math:`-0.1201`, :math:`-0.1226`).

    Parity (found numerically, ``k_max=12``): in each optimum one of :math:`A_1`, :math:`B_1`
    is nearly odd and the other nearly even about :math:`s=1/2`, not exactly: the wrong-parity
    parts of :math:`A_1` and :math:`B_1` both have :math:`L^2` norm :math:`5.5\times10^{-3}`
    (exact parity would need the symmetric :math:`(r_k-r_\ell)B_{k\ell}` part of :math:`Q`,
    which couples :math:`a_k` to :math:`a_\ell` across parities, to vanish).  Because :math:`J`
    swaps the roles, parity cannot single one optimum out.  Ordering: index 0 (case 8) has
    :math:`A_1` nearly **odd** and :math:`B_1` nearly **even** — the "sine and cosine"-like
    one the paper describes for ``subfig:optimize2`` (:math:`F_1\sim\sin\omega s`,
    :math:`F_2\sim\cos\omega s`, Sec. ``sec:obs``); index 1 (case 9) has :math:`A_1` nearly
    even and :math:`B_1` nearly odd.  This is a convention: the paper's figure files are not in
    the source, and its "striking symmetry" of case (C) fits both optima equally.

    Sign convention
    ---------------
    The optimum is computed in the eigenmode convention
    :math:`\kappa_0=A_1\cos\omega t-B_1\sin\omega t`, whereas cases 8, 9 read
    :math:`\kappa_0=F_1\cos\omega t+F_2\sin\omega t` with :math:`F_1=A_1`, :math:`F_2=B_1`.
    Read literally, that flips :math:`b\to-b`, hence the sign of the
    :math:`\frac{\lambda_k}{\omega m}` term: :math:`U_{1,12}=+0.0252152` (rightward), against
    :math:`-0.0252211` for the optimum.  The paper's Table ``tab:comparison`` has both cases
    swimming leftward, so the forcing used here is :math:`F_1=A_1`, :math:`F_2=-B_1`
    (``forcing``; ``literal_forcing`` keeps the literal reading).  :math:`\|F_1\|=\|F_2\|=1`
    already (orthonormal :math:`\psi_k`), so ``two_mode``'s normalisation is the identity.

    Numbers (``k_max=12``, :math:`\gamma=1`, :math:`\omega=2\pi`)
    ---------------------------------------------------------
    :math:`U_{1,12}=2\lambda_{min}(Q)=-0.0252211` for both; the paper prints :math:`-0.1008`
    (ratio 3.997); :math:`W_{1,12}=0.0426091`; the literal reading swims rightward,
    :math:`U_{1,12}=+0.0252152`.  The direct Chebyshev solve
    (:func:`rftbench.linear.theory.linear_summary`) agrees with these modal values to
    :math:`10^{-14}`, the forcing being exactly a finite eigenmode sum.
    """
    _check_kmax(k_max)
    k_max = int(k_max)
    if k_max < 2:
        raise InputError(f"k_max must be >= 2 (U vanishes identically for k_max = 1), got {k_max}")
    p = Params(gamma, omega)
    Q, D = quadratic_forms(1, k_max, p.omega, p.gamma)
    vals, vecs = np.linalg.eigh(Q)
    mult, gap = _multiplicity(vals)
    if mult != 2:
        raise InputError(f"the lambda_min eigenspace of Q has dimension {mult} (expected 2): "
                         "the two optima are not isolated")
    pts = [_sign_fixed(x) for x in _balanced_points(vecs[:, 0])]

    def a_is_odd(x):
        ev, od = _parity_parts(x[:k_max])
        return od >= ev

    pts.sort(key=lambda x: 0 if a_is_odd(x) else 1)
    out = []
    for idx, x in enumerate(pts):
        a, b = x[:k_max], x[k_max:]
        ae, ao = _parity_parts(a)
        be, bo = _parity_parts(b)
        odd = a_is_odd(x)
        parity = "A odd, B even" if odd else "A even, B odd"
        defect = (ae, bo) if odd else (ao, be)
        A1 = eigen_combination(a, name=f"A_1 (case {8 + idx})")
        B1 = eigen_combination(b, name=f"B_1 (case {8 + idx})")
        xl = np.concatenate([a, -b])
        out.append(LinearOptimumCase(
            case=str(8 + idx), a=_frozen(a), b=_frozen(b), mean_speed=float(x @ Q @ x),
            mean_speed_literal=float(xl @ Q @ xl), work=float(x @ D @ x), parity=parity,
            parity_defect=(float(defect[0]), float(defect[1])), multiplicity=mult, gap=gap,
            forcing=two_mode(A1, -1.0 * B1, p.omega, normalize=True,
                             label=f"case {8 + idx}: F1 = A_1, F2 = -B_1 (norm-only optimum)"),
            literal_forcing=two_mode(A1, B1, p.omega, normalize=True,
                                     label=f"case {8 + idx} literal: F1 = A_1, F2 = B_1"),
            omega=p.omega, gamma=p.gamma))
    return tuple(out)
