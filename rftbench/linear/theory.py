r"""Analytic linear swimming theory (Sec. ``subsec:swim``): the ε → 0 oracle.

The linear periodic curvature lag :math:`\bar\kappa^{\rm lin}` solves (eq. ``theta_eqn2_2``)

.. math::  \partial_t\bar\kappa = -\bar\kappa_{ssss} - \partial_t\kappa_0,\qquad
           \bar\kappa=\bar\kappa_s=0 \text{ at } s=0,1 .

With :math:`\kappa_0=\operatorname{Re}\sum_m\hat F_m(s)e^{i\omega m t}`,
:math:`\hat F_m = A_m + iB_m` (the convention of eq. ``expansion``), the periodic solution is
:math:`\bar\kappa=\operatorname{Re}\sum_m\hat K_m(s)e^{i\omega m t}` with

.. math::  \hat K_m'''' + i\omega m\,\hat K_m = -i\omega m\,\hat F_m,\qquad
           \hat K_m=\hat K_m'=0 \text{ at } s=0,1 .

Two independent evaluations are provided:

* **modal** — expand in the eigenfunctions :math:`\psi_k` (eq. ``L_efuns``); then
  :math:`\hat K_m = \sum_k (c_{m,k}+i d_{m,k})\psi_k` with :math:`c, d` of eq. ``coeffsCD``,
  and :math:`\langle U\rangle`, :math:`W` are the finite sums of eqs. ``swim_speed2``, ``work``.
* **direct** — solve the boundary-value problem above by a Chebyshev integral formulation
  (unknown :math:`v=\hat K''''`, :math:`\hat K = J^4 v + p_3(s)`), which is well conditioned and
  converges spectrally for smooth :math:`\hat F`, with no eigenfunction expansion at all.

Swimming speed (eq. ``swim_speed1``): :math:`U(t) = -\gamma\int_0^1(\kappa_0)_s\bar\kappa\,ds`.

Work per unit time.  Eq. ``work`` reads :math:`W=\int\langle\dot\kappa_0\bar\kappa\rangle ds`
and then :math:`W^{\rm lin}=\sum\frac{\lambda_k}{2}\frac{\omega^2m^2}{\omega^2m^2+\lambda_k^2}
(a_{m,k}^2+b_{m,k}^2)\ge 0`.  These two differ by a sign: from eq. ``theta_eqn2_2``,
:math:`\int\langle\dot\kappa_0\bar\kappa^{\rm lin}\rangle ds=-\sum\frac{\lambda_k}{2}\cdots\le0`
(for slow forcing :math:`\bar\kappa\approx-\mathcal L^{-1}\dot\kappa_0`), and the first line
of eq. ``work``, :math:`\int\langle\partial_t\mathbf X\cdot\mathbf F_s\rangle`, equals
:math:`-\int\langle\mathbf F_s\cdot(\mathbf I+\gamma\mathbf X_s\mathbf X_s^T)\mathbf F_s\rangle
\le 0` by eq. ``classical``.  We take the printed closed form as the definition — the power
dissipated in the fluid, :math:`W = -\int_0^1\langle\dot\kappa_0\bar\kappa\rangle ds \ge 0` —
and document the sign slip in the printed intermediate steps.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.polynomial import Chebyshev

from ..model import Forcing, Params, Profile
from ..eigen import _check_kmax, eigenvalues, derivative_matrix, gauss_legendre, psi_matrix
from .._util import InputError

__all__ = [
    "Projection", "project", "modal_coefficients", "coeffs_cd", "mean_speed_modal",
    "work_modal", "speed_modal", "LinearPeriodicSolution", "linear_summary", "quadratic_forms",
]

#: Gauss-Legendre nodes for projections and s-integrals (resolves psi_k for k <= ~700).
_QUAD_NODES = 2048


@dataclass(frozen=True)
class Projection:
    r"""Eigenfunction projection :math:`F \approx \sum_{k\le K} c_k\psi_k`.

    Attributes
    ----------
    coeffs : ndarray, shape (K,)
        :math:`c_k=\int_0^1F\psi_k\,ds`.
    l2_norm : float
        :math:`\|F\|_{L^2}`.
    truncation_error : float
        :math:`\|F-\sum_{k\le K}c_k\psi_k\|_{L^2}`, by quadrature (not by subtraction of norms).
        For :math:`F` not vanishing at the ends it decays only like :math:`K^{-1/2}`.
    """

    coeffs: np.ndarray
    l2_norm: float
    truncation_error: float


def project(profile: Profile, k_max: int) -> Projection:
    """Project a profile onto :math:`\\psi_1..\\psi_{k_{max}}`."""
    _check_kmax(k_max)
    s, w = gauss_legendre(max(_QUAD_NODES, 4 * k_max + 96))
    F = profile(s)
    P = psi_matrix(k_max, s)
    c = (w * F) @ P
    resid = F - P @ c
    return Projection(c, float(np.sqrt(w @ F**2)), float(np.sqrt(w @ resid**2)))


def modal_coefficients(forcing: Forcing, k_max: int, m_max: int | None = None):
    r"""Coefficients :math:`a_{m,k}, b_{m,k}` of Thm. ``thm:swimming``.

    Returns
    -------
    a, b : ndarray, shape (m_max, k_max)
    truncation : ndarray, shape (m_max, 2)
        :math:`L^2` truncation errors of :math:`A_m`, :math:`B_m`.
    """
    _check_kmax(k_max)
    m_max = forcing.m_max if m_max is None else m_max
    a = np.zeros((m_max, k_max))
    b = np.zeros((m_max, k_max))
    tr = np.zeros((m_max, 2))
    for h in forcing.harmonics:
        if h.m > m_max:
            continue
        pa, pb = project(h.A, k_max), project(h.B, k_max)
        a[h.m - 1] += pa.coeffs
        b[h.m - 1] += pb.coeffs
        tr[h.m - 1] = np.hypot(tr[h.m - 1], [pa.truncation_error, pb.truncation_error])
    return a, b, tr


def _rates(m_max: int, k_max: int, omega: float):
    lam = eigenvalues(k_max)[None, :]
    wm = omega * np.arange(1, m_max + 1, dtype=float)[:, None]
    r = wm**2 / (wm**2 + lam**2)
    return lam, wm, r


def coeffs_cd(a, b, omega: float):
    r"""Eq. ``coeffsCD``: :math:`c_{m,k}=r(\frac{\lambda_k}{\omega m}b-a)`,
    :math:`d_{m,k}=r(-\frac{\lambda_k}{\omega m}a-b)`, :math:`r=\frac{\omega^2m^2}{\omega^2m^2+\lambda_k^2}`."""
    a, b = np.atleast_2d(a), np.atleast_2d(b)
    lam, wm, r = _rates(*a.shape, omega)
    return r * (lam / wm * b - a), r * (-lam / wm * a - b)


def quadratic_forms(m_max: int, k_max: int, omega: float, gamma: float):
    r"""Matrices of the finite-mode speed and work as quadratic forms in :math:`x=(a,b)`.

    With :math:`x` the concatenation of ``a.ravel()`` and ``b.ravel()`` (row-major over
    ``(m, k)``), :math:`U_{m_{max},k_{max}} = x^T Q x` and :math:`W_{m_{max},k_{max}}=x^TDx`
    (eqs. ``swim_speed2``, ``work``); ``Q`` is returned symmetrised.
    """
    lam, wm, r = _rates(m_max, k_max, omega)
    B = derivative_matrix(k_max)
    n = m_max * k_max
    Q = np.zeros((2 * n, 2 * n))
    for m in range(m_max):
        rk = r[m][:, None] * B                       # r_{m,k} B_{k,l}
        sk = (r[m] * lam[0] / wm[m, 0])[:, None] * B  # r lam/(w m) B_{k,l}
        i = slice(m * k_max, (m + 1) * k_max)
        j = slice(n + m * k_max, n + (m + 1) * k_max)
        # (gamma/2) sum_kl [ s_kl (a_k b_l - b_k a_l) + r_kl (a_k a_l + b_k b_l) ]
        Q[i, i] += rk
        Q[j, j] += rk
        Q[i, j] += sk
        Q[j, i] -= sk
    Q *= gamma / 2.0
    Q = 0.5 * (Q + Q.T)
    d = (lam / 2.0 * r).ravel()
    D = np.diag(np.concatenate([d, d]))
    return Q, D


def mean_speed_modal(a, b, omega: float, gamma: float) -> float:
    r"""Finite-mode mean speed :math:`U_{m_{max},k_{max}}` (eq. ``swim_speed2`` as printed)."""
    a, b = np.atleast_2d(a), np.atleast_2d(b)
    Q, _ = quadratic_forms(*a.shape, omega, gamma)
    x = np.concatenate([a.ravel(), b.ravel()])
    return float(x @ Q @ x)


def work_modal(a, b, omega: float) -> float:
    r"""Finite-mode work :math:`W_{m_{max},k_{max}}` (eq. ``work``, closed form)."""
    a, b = np.atleast_2d(a), np.atleast_2d(b)
    lam, wm, r = _rates(*a.shape, omega)
    return float(np.sum(lam / 2.0 * r * (a**2 + b**2)))


def speed_modal(forcing: Forcing, gamma: float, k_max: int, t) -> np.ndarray:
    r""":math:`U(t)=-\gamma\int(\kappa_0)_s\bar\kappa^{\rm lin}ds` with :math:`\bar\kappa^{\rm lin}`
    from the modal coefficients (eq. ``coeffsCD``) and :math:`(\kappa_0)_s` exact."""
    a, b, _ = modal_coefficients(forcing, k_max)
    c, d = coeffs_cd(a, b, forcing.omega)
    s, w = gauss_legendre(max(_QUAD_NODES, 4 * k_max + 96))
    P = psi_matrix(k_max, s)
    t = np.atleast_1d(np.asarray(t, dtype=float))
    out = np.zeros_like(t)
    for m in range(a.shape[0]):
        Cm, Dm = P @ c[m], P @ d[m]
        wm = forcing.omega * (m + 1)
        for j, tj in enumerate(t):
            kb = Cm * np.cos(wm * tj) - Dm * np.sin(wm * tj)
            out[j] += w @ (forcing.kappa0(s, tj, 1) * kb)
    return -gamma * out


# --------------------------------------------------------------------------------------------
# direct solve
# --------------------------------------------------------------------------------------------
@lru_cache(maxsize=8)
def _cheb_system(n: int):
    """Collocation matrices of the Chebyshev integral formulation on Gauss-Chebyshev nodes."""
    x = np.cos(np.pi * (np.arange(n + 1) + 0.5) / (n + 1))
    s = 0.5 * (x + 1.0)
    V = np.zeros((n + 1, n + 1))
    J = np.zeros((n + 1, n + 1))
    BC = np.zeros((4, n + 1))
    for j in range(n + 1):
        bj = Chebyshev.basis(j, domain=[0.0, 1.0])
        V[:, j] = bj(s)
        b4 = bj.integ(4, lbnd=0.0)
        J[:, j] = b4(s)
        d4 = b4.deriv()
        BC[:, j] = [b4(0.0), b4(1.0), d4(0.0), d4(1.0)]
    P = np.stack([s**p for p in range(4)], axis=1)
    PB = np.array([[1, 0, 0, 0], [1, 1, 1, 1], [0, 1, 0, 0], [0, 1, 2, 3]], dtype=float)
    return s, V, J, BC, P, PB


class _ComplexSeries:
    """Chebyshev series with complex coefficients on [0, 1] (real and imaginary parts)."""

    def __init__(self, re: Chebyshev, im: Chebyshev):
        self.re, self.im = re, im

    def __call__(self, s, deriv: int = 0):
        s = np.asarray(s, dtype=float)
        if deriv:
            return self.re.deriv(deriv)(s) + 1j * self.im.deriv(deriv)(s)
        return self.re(s) + 1j * self.im(s)


def _solve_bvp(F: np.ndarray, wm: float, n: int) -> _ComplexSeries:
    s, V, J, BC, P, PB = _cheb_system(n)
    A = np.zeros((n + 5, n + 5), dtype=complex)
    rhs = np.zeros(n + 5, dtype=complex)
    A[: n + 1, : n + 1] = V + 1j * wm * J
    A[: n + 1, n + 1:] = 1j * wm * P
    rhs[: n + 1] = -1j * wm * F
    A[n + 1:, : n + 1] = BC
    A[n + 1:, n + 1:] = PB
    z = np.linalg.solve(A, rhs)
    series = []
    for part in (z.real, z.imag):
        v = Chebyshev(part[: n + 1], domain=[0.0, 1.0])
        poly = np.polynomial.Polynomial(part[n + 1:]).convert(kind=Chebyshev, domain=[0.0, 1.0])
        series.append(v.integ(4, lbnd=0.0) + poly)
    return _ComplexSeries(*series)


class LinearPeriodicSolution:
    r"""The linear periodic solution :math:`\bar\kappa^{\rm lin}(s,t)` by direct BVP solve.

    Parameters
    ----------
    forcing : Forcing
    gamma : float
        Drag anisotropy (enters only :math:`U`).
    n_cheb : int
        Chebyshev degree of :math:`\hat K_m''''` (default 96; spectral convergence for smooth
        forcing, round-off ~1e-15 relative to :math:`\|\hat F\|`).
    """

    def __init__(self, forcing: Forcing, gamma: float = 1.0, n_cheb: int = 96):
        if n_cheb < 8:
            raise InputError(f"n_cheb must be >= 8, got {n_cheb}")
        self.forcing, self.gamma, self.n_cheb = forcing, float(gamma), int(n_cheb)
        s = _cheb_system(self.n_cheb)[0]
        self.modes = []
        for h in forcing.harmonics:
            wm = forcing.omega * h.m
            self.modes.append((h, wm, _solve_bvp(h.A(s) + 1j * h.B(s), wm, self.n_cheb)))

    def kappa_bar(self, s, t, deriv: int = 0) -> np.ndarray:
        r""":math:`\partial_s^n\bar\kappa^{\rm lin}(s,t)`."""
        s = np.asarray(s, dtype=float)
        t = np.asarray(t, dtype=float)
        out = np.zeros(np.broadcast(s, t).shape)
        for _, wm, K in self.modes:
            out = out + np.real(K(s, deriv) * np.exp(1j * wm * t))
        return out

    def _integrals(self, nodes: int = 256):
        s, w = gauss_legendre(nodes)
        out = []
        for h, wm, K in self.modes:
            Fh = h.A(s) + 1j * h.B(s)
            Fh_s = h.A(s, 1) + 1j * h.B(s, 1)
            out.append((wm, s, w, Fh, Fh_s, K(s)))
        return out

    def speed(self, t) -> np.ndarray:
        r""":math:`U(t) = -\gamma\int_0^1(\kappa_0)_s\bar\kappa^{\rm lin}ds` (eq. ``swim_speed1``)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        s, w = gauss_legendre(256)
        k0s = self.forcing.kappa0(s[None, :], t[:, None], 1)
        kb = self.kappa_bar(s[None, :], t[:, None])
        return -self.gamma * (k0s * kb) @ w

    @property
    def mean_speed(self) -> float:
        r""":math:`\langle U\rangle=-\frac{\gamma}{2}\sum_m\operatorname{Re}\int\hat F_m'\overline{\hat K_m}ds`."""
        tot = 0.0
        for wm, s, w, Fh, Fh_s, K in self._integrals():
            tot += 0.5 * np.real(w @ (Fh_s * np.conj(K)))
        return float(-self.gamma * tot)

    @property
    def work(self) -> float:
        r""":math:`W=-\int\langle\dot\kappa_0\bar\kappa\rangle ds
        =-\frac12\sum_m\operatorname{Re}\int i\omega m\hat F_m\overline{\hat K_m}ds\ge0`."""
        tot = 0.0
        for wm, s, w, Fh, Fh_s, K in self._integrals():
            tot += 0.5 * np.real(w @ (1j * wm * Fh * np.conj(K)))
        return float(-tot)


def linear_summary(forcing: Forcing, params: Params, k_max: int = 12) -> dict:
    """Linear-theory numbers for one forcing: truncated modal (as printed) and converged (direct).

    ``truncation_error`` is :math:`|\\langle U\\rangle_{k_{max}}-\\langle U\\rangle_{direct}|`.
    """
    _check_kmax(k_max)
    a, b, tr = modal_coefficients(forcing, k_max)
    U_k = mean_speed_modal(a, b, forcing.omega, params.gamma) if a.size else 0.0
    W_k = work_modal(a, b, forcing.omega) if a.size else 0.0
    direct = LinearPeriodicSolution(forcing, params.gamma)
    U, W = direct.mean_speed, direct.work
    return {
        "k_max": int(k_max),
        "m_max": int(forcing.m_max),
        "mean_speed": U_k,
        "work": W_k,
        "mean_speed_converged": U,
        "work_converged": W,
        "truncation_error": abs(U_k - U),
        "work_truncation_error": abs(W_k - W),
        "projection_truncation_error": float(np.sqrt(np.sum(tr**2))),
        "displacement_per_period": U * forcing.period,
        "a": a.tolist(),
        "b": b.tolist(),
        "n_cheb": direct.n_cheb,
        "method": "modal sum eq. swim_speed2/work at k_max; converged value by Chebyshev BVP",
    }
