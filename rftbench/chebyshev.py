r"""Chebyshev spectral collocation in arclength with the boundary conditions built in.

The collocation problem (:mod:`rftbench.collocation.problem`) needs, at the interior
Chebyshev–Gauss–Lobatto nodes, the derivatives up to order four of :math:`\bar\kappa` and up
to order two of :math:`\bar\tau`, with the boundary conditions of eq. ``BCs``
(:math:`\bar\kappa=\bar\kappa_s=0`, :math:`\bar\tau=0` at :math:`s=0,1`) satisfied exactly.

Nodes :math:`s_j = (1-\cos(j\pi/N))/2`, :math:`j=0..N` (so :math:`s_0=0`, :math:`s_N=1`); the
unknowns live on the :math:`N-1` interior nodes.  Following Weideman & Reddy's ``cheb4c``
(ACM TOMS 26, 2000) the interpolants are

.. math::

    \bar\kappa(s) = \sum_{j=1}^{N-1}\bar\kappa_j\,\frac{w_2(s)}{w_2(s_j)}\,\ell_j(s),\qquad
    \bar\tau(s) = \sum_{j=1}^{N-1}\bar\tau_j\,\frac{w_1(s)}{w_1(s_j)}\,\ell_j(s),

with :math:`w_p(s)=(s(1-s))^p` and :math:`\ell_j` the Lagrange polynomials of degree
:math:`N-2` on the interior nodes: polynomials of degree :math:`N+2` and :math:`N` that
satisfy the clamped (resp. Dirichlet) conditions identically.  Derivative matrices are built
through Chebyshev coefficients (``numpy.polynomial.chebyshev``), not by differentiating a
barycentric formula, and are evaluated on any target points (interior nodes, the ends).

For analytic data the error decays geometrically in :math:`N` (spectral accuracy); the price
is a fourth-derivative matrix of norm :math:`O(N^8)`, which is why the collocation residuals
are row-equilibrated before any solver sees them (see :mod:`.transcription`).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from numpy.polynomial import chebyshev as C

from ._util import InputError

__all__ = ["ChebyshevSpace", "lobatto_nodes", "clenshaw_curtis"]


def lobatto_nodes(n: int) -> np.ndarray:
    """Chebyshev–Gauss–Lobatto nodes on [0, 1], increasing: :math:`s_j=(1-\\cos(j\\pi/n))/2`."""
    return 0.5 * (1.0 - np.cos(np.pi * np.arange(n + 1) / n))


def clenshaw_curtis(n: int) -> np.ndarray:
    r"""Clenshaw–Curtis weights on :func:`lobatto_nodes` (exact for degree :math:`\le n`).

    Trefethen, *Spectral methods in MATLAB*, ``clencurt``, scaled to :math:`[0,1]`.
    """
    theta = np.pi * np.arange(n + 1) / n
    w = np.zeros(n + 1)
    v = np.ones(n - 1)
    inner = theta[1:-1]
    if n % 2 == 0:
        w[0] = w[n] = 1.0 / (n * n - 1)
        for k in range(1, n // 2):
            v -= 2.0 * np.cos(2 * k * inner) / (4 * k * k - 1)
        v -= np.cos(n * inner) / (n * n - 1)
    else:
        w[0] = w[n] = 1.0 / (n * n)
        for k in range(1, (n - 1) // 2 + 1):
            v -= 2.0 * np.cos(2 * k * inner) / (4 * k * k - 1)
    w[1:-1] = 2.0 * v / n
    return 0.5 * w


def _x_of_s(s):
    return 1.0 - 2.0 * np.asarray(s, dtype=float)


@lru_cache(maxsize=16)
def _weighted_basis(n: int, power: int) -> np.ndarray:
    """Chebyshev coefficients (variable x = 1 - 2 s) of the n-1 weighted interior basis functions.

    Column j holds the coefficients of :math:`\\phi_j = w_p(s)/w_p(s_j)\\,\\ell_j(s)`.
    """
    s = lobatto_nodes(n)[1:-1]
    x = _x_of_s(s)
    V = C.chebvander(x, n - 2)                         # (n-1) x (n-1), well conditioned
    L = np.linalg.solve(V, np.eye(n - 1))              # Lagrange basis coefficients
    wx = C.chebfromroots([-1.0, 1.0]) * -1.0           # 1 - x^2  (= 4 s (1 - s))
    wp = C.chebpow(wx, power)
    wnode = (1.0 - x * x) ** power
    cols = []
    for j in range(n - 1):
        cols.append(C.chebmul(wp, L[:, j]) / wnode[j])
    deg = max(len(c) for c in cols)
    out = np.zeros((deg, n - 1))
    for j, c in enumerate(cols):
        out[: len(c), j] = c
    return out


@dataclass(frozen=True)
class ChebyshevSpace:
    r"""Chebyshev collocation space on :math:`N+1` Lobatto nodes (unknowns on the interior).

    Parameters
    ----------
    n : int
        Number of Chebyshev intervals :math:`N` (:math:`N-1` interior unknowns per field),
        :math:`8\le N\le 256`.

    Attributes
    ----------
    s : ndarray, shape (N+1,)
        All Lobatto nodes (``s[0] = 0``, ``s[-1] = 1``).
    interior : slice
        Index of the unknown-carrying nodes in ``s``.
    weights : ndarray, shape (N+1,)
        Clenshaw–Curtis quadrature weights on ``s``.
    order : str
        ``"spectral"``: geometric convergence in :math:`N` for analytic data.
    """

    n: int
    s: np.ndarray = field(init=False, repr=False, compare=False)
    weights: np.ndarray = field(init=False, repr=False, compare=False)

    order = "spectral"

    def __post_init__(self):
        if int(self.n) != self.n or not 8 <= self.n <= 256:
            raise InputError(f"n (Chebyshev intervals) must be an integer in [8, 256], got {self.n!r}")
        object.__setattr__(self, "n", int(self.n))
        object.__setattr__(self, "s", lobatto_nodes(self.n))
        object.__setattr__(self, "weights", clenshaw_curtis(self.n))

    @property
    def interior(self) -> slice:
        return slice(1, self.n)

    @property
    def n_unknowns(self) -> int:
        """Unknowns per field, :math:`N-1`."""
        return self.unknowns(self.n)

    @staticmethod
    def unknowns(n: int) -> int:
        """Unknowns per field at N = ``n`` (the interior nodes), :math:`N-1`, without building
        the space (size estimates)."""
        return int(n) - 1

    @property
    def s_interior(self) -> np.ndarray:
        return self.s[1:-1]

    def kappa_matrix(self, deriv: int, targets=None) -> np.ndarray:
        r""":math:`\partial_s^m\bar\kappa` at ``targets`` (default interior nodes) from the interior
        values, clamped conditions built in (shape ``(len(targets), N-1)``)."""
        t = self.s_interior if targets is None else np.atleast_1d(targets)
        return self._evaluate(2, deriv, t)

    def tension_matrix(self, deriv: int, targets=None) -> np.ndarray:
        r""":math:`\partial_s^m\bar\tau` at ``targets`` from the interior values, Dirichlet built in."""
        t = self.s_interior if targets is None else np.atleast_1d(targets)
        return self._evaluate(1, deriv, t)

    def _evaluate(self, power, deriv, targets):
        coef = _weighted_basis(self.n, power)
        if deriv:
            coef = C.chebder(coef, deriv, scl=-2.0, axis=0)
        x = _x_of_s(targets)
        # chebval with 2-D coefficients evaluates every column: result (n-1, len(x))
        return np.asarray(C.chebval(x, coef)).T

    def integrate_from_zero(self) -> np.ndarray:
        r"""Matrix :math:`Q` with :math:`(Qf)_i\approx\int_0^{s_i}f\,ds` on all Lobatto nodes
        (Chebyshev interpolation of :math:`f` on the :math:`N+1` nodes, integrated exactly)."""
        x = _x_of_s(self.s)
        V = C.chebvander(x, self.n)
        coef = np.linalg.solve(V, np.eye(self.n + 1))
        icoef = C.chebint(coef, 1, lbnd=1.0, scl=-0.5, axis=0)   # s = 0 <=> x = 1
        return np.asarray(C.chebval(x, icoef)).T
