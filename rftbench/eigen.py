r"""Eigenpairs of the linearised operator :math:`\mathcal L = \partial_s^4` (eq. ``L_op``).

The operator acts on :math:`\psi(s)`, :math:`s\in[0,1]`, with the clamped conditions
:math:`\psi = \psi_s = 0` at both ends.  Its eigenvalues are :math:`\lambda_k=\xi_k^4` where
:math:`\cos\xi_k\cosh\xi_k = 1` (eq. ``eigenvals``), and its eigenfunctions are (eq. ``L_efuns``)

.. math::

    \hat\psi_k(s) = (\cos\xi_k-\cosh\xi_k)(\cos\xi_k s-\cosh\xi_k s)
                    + (\sin\xi_k+\sinh\xi_k)(\sin\xi_k s-\sinh\xi_k s).

Notes
-----
The printed form subtracts numbers of size :math:`\cosh\xi_k\approx e^{\xi_k}/2` and loses all
accuracy from :math:`k\approx 8` on.  Using :math:`\cos\xi\cosh\xi=1` one shows
:math:`\hat\psi_k = (\cosh\xi_k-\cos\xi_k)\,\phi_k` with the classical clamped-beam form

.. math::

    \phi_k(x) = \cosh x - \cos x - \sigma_k(\sinh x - \sin x),\qquad
    \sigma_k = \frac{\cosh\xi_k-\cos\xi_k}{\sinh\xi_k-\sin\xi_k},\qquad x = \xi_k s,

so the printed and the stable forms have the same sign (:math:`\psi_k>0` near :math:`s=0`).
The hyperbolic part is rewritten without cancellation as

.. math::

    \cosh x - \sigma\sinh x = \tfrac12(1+\sigma)e^{-x}
        + \frac{\cos\xi-\sin\xi-e^{-\xi}}{D}\,e^{x-\xi},\qquad
    D = 1-e^{-2\xi}-2e^{-\xi}\sin\xi,

every factor of which is bounded for :math:`0\le x\le\xi`.  With this normalisation
:math:`\int_0^1\phi_k^2\,ds = 1` (checked numerically by the tests: the
full Gram matrix to 1e-12 for :math:`k\le 100`, measured 2.2e-14; modes up to
``K_MAX_SUPPORTED`` = 2000 on a subset to 1e-12, measured 5.3e-13 for the full matrix), so :math:`\psi_k=\phi_k`.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np
from ._util import InputError

__all__ = ["xi", "eigenvalues", "psi", "psi_matrix", "gauss_legendre", "derivative_matrix",
           "mass_matrix", "K_MAX_SUPPORTED"]

#: Largest mode index the evaluation is tested for (orthonormality to 1e-12 of modes 1, 2, 3,
#: 999, 1000, 1998..2000: ``tests/unit/test_linear_eigen.py``).
K_MAX_SUPPORTED = 2000


def _xi_newton(k: np.ndarray) -> np.ndarray:
    """Roots of ``cos x - sech x = 0`` near ``(k + 1/2) pi`` by Newton's method."""
    x = (k + 0.5) * np.pi
    for _ in range(60):
        sech = 1.0 / np.cosh(np.minimum(x, 700.0))
        sech = np.where(x > 700.0, 0.0, sech)
        f = np.cos(x) - sech
        fp = -np.sin(x) + sech * np.tanh(x)
        dx = f / fp
        x = x - dx
        if np.all(np.abs(dx) <= 4e-16 * x):
            break
    return x


@lru_cache(maxsize=None)
def _xi_table(kmax: int) -> np.ndarray:
    return _xi_newton(np.arange(1, kmax + 1, dtype=float))


def xi(k):
    r"""Positive roots :math:`\xi_k` of :math:`\cos\xi\cosh\xi = 1` (eq. ``eigenvals``).

    Parameters
    ----------
    k : int or array_like of int
        Mode indices, ``k >= 1``.

    Returns
    -------
    float or ndarray
        :math:`\xi_k`, accurate to a few ulp (Newton on :math:`\cos\xi-\operatorname{sech}\xi`,
        which is well conditioned since :math:`|\sin\xi_k|\approx 1`).
    """
    k_arr = np.asarray(k)
    if not np.issubdtype(k_arr.dtype, np.integer) or np.any(k_arr < 1):
        raise InputError(f"mode index k must be an integer >= 1, got {k!r}")
    kmax = int(k_arr.max()) if k_arr.size else 1
    out = _xi_table(kmax)[k_arr - 1]
    return float(out) if np.ndim(k) == 0 else out


def eigenvalues(k_max: int) -> np.ndarray:
    r""":math:`\lambda_k = \xi_k^4` for ``k = 1..k_max`` (eq. ``L_efuns``)."""
    _check_kmax(k_max)
    return _xi_table(k_max) ** 4


def _check_kmax(k_max) -> None:
    if not isinstance(k_max, (int, np.integer)) or isinstance(k_max, bool) or k_max < 1:
        raise InputError(f"k_max must be an integer >= 1, got {k_max!r}")
    if k_max > K_MAX_SUPPORTED:
        raise InputError(f"k_max must be <= {K_MAX_SUPPORTED}, got {k_max}")


# derivatives of the trigonometric part -cos x + sigma sin x, cycling with period 4
def _trig_part(x, sigma, n):
    c, s = np.cos(x), np.sin(x)
    return [(-c + sigma * s), (s + sigma * c), (c - sigma * s), (-s - sigma * c)][n % 4]


def psi(k: int, s, deriv: int = 0) -> np.ndarray:
    r"""Normalised eigenfunction :math:`\partial_s^n\psi_k(s)` (eq. ``L_efuns``), evaluated stably.

    Parameters
    ----------
    k : int
        Mode index ``>= 1``.
    s : array_like
        Arclength points in ``[0, 1]``.
    deriv : int
        Order ``n >= 0`` of the s-derivative.

    Returns
    -------
    ndarray
        :math:`\xi_k^n\,\phi_k^{(n)}(\xi_k s)`; see the module notes for the formula.
    """
    if deriv < 0:
        raise InputError("deriv must be >= 0")
    z = float(xi(int(k)))
    x = z * np.asarray(s, dtype=float)
    em = np.exp(-z)
    D = 1.0 - em * em - 2.0 * em * np.sin(z)
    sigma = (1.0 + em * em - 2.0 * em * np.cos(z)) / D
    cplus = (np.cos(z) - np.sin(z) - em) / D
    hyp = ((-1.0) ** deriv) * 0.5 * (1.0 + sigma) * np.exp(-x) + cplus * np.exp(x - z)
    return z ** deriv * (hyp + _trig_part(x, sigma, deriv))


def psi_matrix(k_max: int, s, deriv: int = 0) -> np.ndarray:
    """Matrix ``P[i, k-1] = d^n psi_k(s_i)`` for ``k = 1..k_max``."""
    _check_kmax(k_max)
    s = np.asarray(s, dtype=float)
    return np.stack([psi(k, s, deriv) for k in range(1, k_max + 1)], axis=-1)


@lru_cache(maxsize=None)
def gauss_legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on ``[0, 1]`` (exact for polynomials of degree 2n-1)."""
    from scipy.special import roots_legendre  # O(n) asymptotic nodes; numpy's leggauss is O(n^2)

    x, w = roots_legendre(n)
    return 0.5 * (x + 1.0), 0.5 * w


def _quad_nodes(k_max: int) -> int:
    # psi_k oscillates with wavenumber ~xi_k ~ (k+1/2) pi; products of two modes need
    # ~2 xi / pi half-waves: 4 k + 64 nodes resolve them to round-off.
    return 4 * k_max + 96


@lru_cache(maxsize=None)
def _mass_and_derivative(k_max: int) -> tuple[np.ndarray, np.ndarray]:
    s, w = gauss_legendre(_quad_nodes(k_max))
    P = psi_matrix(k_max, s)
    dP = psi_matrix(k_max, s, 1)
    M = (P * w[:, None]).T @ P
    B = (P * w[:, None]).T @ dP
    return M, B


def mass_matrix(k_max: int) -> np.ndarray:
    r"""Gram matrix :math:`\int_0^1\psi_k\psi_\ell\,ds` (identity up to round-off)."""
    _check_kmax(k_max)
    return _mass_and_derivative(k_max)[0].copy()


def derivative_matrix(k_max: int) -> np.ndarray:
    r"""Matrix :math:`B_{k\ell}=\int_0^1\psi_k(\psi_\ell)_s\,ds` of eqs. ``swim_speed2``/``vanish_int``.

    Antisymmetric (integrate by parts; :math:`\psi` vanishes at the ends) and zero for modes of
    equal parity (eq. ``vanish_int``).  Computed by Gauss-Legendre quadrature, exact to round-off.
    """
    _check_kmax(k_max)
    return _mass_and_derivative(k_max)[1].copy()
