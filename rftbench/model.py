r"""The filament model: parameters, spatial profiles, active forcing, initial shapes.

Nondimensional model (eq. ``classical``): a planar inextensible filament of unit length,
:math:`\partial_t\mathbf X = -(\mathbf I+\gamma\mathbf X_s\mathbf X_s^T)
(\mathbf X_{sss}-\tau\mathbf X_s-(\kappa_0)_s\mathbf e_n)_s`, driven by a preferred curvature

.. math::

    \kappa_0(s,t) = \sum_{m\ge1} A_m(s)\cos(\omega m t) - B_m(s)\sin(\omega m t)

(the sign convention of eq. ``expansion`` / Thm. ``thm:swimming``).  Every forcing here is a finite
sum of such harmonics, each profile :math:`A_m, B_m` carrying exact s-derivatives of any order,
so :math:`\kappa_0`, :math:`(\kappa_0)_s`, :math:`(\kappa_0)_{ss}`, ... and
:math:`\partial_t\kappa_0` are exact.
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np

from ._util import InputError, finite_float
from .eigen import gauss_legendre, psi

__all__ = [
    "Params", "Profile", "Cos", "Sin", "Poly", "Eigenmode", "Combination", "Reflected",
    "Harmonic", "Forcing", "two_mode", "eigenmode_forcing", "travelling_wave", "zero_forcing",
    "Shape", "straight", "semicircle", "positions_from_theta",
]


@dataclass(frozen=True)
class Params:
    r"""Nondimensional parameters.

    Parameters
    ----------
    gamma : float
        Drag anisotropy :math:`\gamma = c_\parallel/c_\perp - 1` (default 1).  Must satisfy
        :math:`\gamma > -1` (positive drag coefficients; the tension equation ``tauEQ0`` is then
        elliptic).
    omega : float
        Angular frequency :math:`\omega = 2\pi/T` of the forcing (default :math:`2\pi`).
    """

    gamma: float = 1.0
    omega: float = 2.0 * math.pi

    def __post_init__(self):
        g = finite_float(self.gamma, "gamma")
        w = finite_float(self.omega, "omega")
        if g <= -1.0:
            raise InputError(f"gamma must be > -1 (c_par/c_perp > 0), got {g}")
        if w <= 0.0:
            raise InputError(f"omega must be > 0, got {w}")
        object.__setattr__(self, "gamma", g)
        object.__setattr__(self, "omega", w)

    @property
    def period(self) -> float:
        """Forcing period :math:`T = 2\\pi/\\omega`."""
        return 2.0 * math.pi / self.omega


# --------------------------------------------------------------------------------------------
# spatial profiles
# --------------------------------------------------------------------------------------------
_NORM_NODES = 1024


class Profile(ABC):
    """A smooth function of arclength with exact derivatives of every order.

    Subclasses implement ``_eval(s, deriv)``; profiles form a vector space under ``+`` and
    scalar ``*``.
    """

    def __call__(self, s, deriv: int = 0) -> np.ndarray:
        if int(deriv) != deriv or deriv < 0:
            raise InputError(f"deriv must be an integer >= 0, got {deriv!r}")
        return self._eval(np.asarray(s, dtype=float), int(deriv))

    @abstractmethod
    def _eval(self, s: np.ndarray, deriv: int) -> np.ndarray: ...

    @abstractmethod
    def label(self) -> str: ...

    def __repr__(self):
        return f"Profile({self.label()})"

    # vector space ------------------------------------------------------------------------
    def __add__(self, other: "Profile") -> "Profile":
        return Combination(((1.0, self), (1.0, other)))

    def __sub__(self, other: "Profile") -> "Profile":
        return Combination(((1.0, self), (-1.0, other)))

    def __mul__(self, c) -> "Profile":
        return Combination(((finite_float(c, "profile scale"), self),))

    __rmul__ = __mul__

    def __neg__(self) -> "Profile":
        return self * -1.0

    def l2_norm(self) -> float:
        """:math:`\\|F\\|_{L^2(0,1)}` by 1024-point Gauss-Legendre quadrature."""
        s, w = gauss_legendre(_NORM_NODES)
        return float(np.sqrt(np.sum(w * self(s) ** 2)))

    def normalized(self) -> "Profile":
        """The profile scaled to unit :math:`L^2` norm (eq. ``kap0_form``)."""
        n = self.l2_norm()
        if n == 0.0:
            return self
        return Combination(((1.0 / n, self),), name=f"{self.label()}/|.|")

    def reflected(self) -> "Profile":
        """The profile :math:`F(1-s)`."""
        return Reflected(self)


@dataclass(frozen=True, repr=False)
class Cos(Profile):
    """:math:`\\cos(q s)`."""

    q: float

    def _eval(self, s, n):
        return self.q ** n * np.cos(self.q * s + n * math.pi / 2)

    def label(self):
        return f"cos({self.q:g} s)"


@dataclass(frozen=True, repr=False)
class Sin(Profile):
    """:math:`\\sin(q s)`."""

    q: float

    def _eval(self, s, n):
        return self.q ** n * np.sin(self.q * s + n * math.pi / 2)

    def label(self):
        return f"sin({self.q:g} s)"


@dataclass(frozen=True, repr=False)
class Poly(Profile):
    """Polynomial :math:`\\sum_j c_j s^j` (``coeffs`` in increasing degree)."""

    coeffs: tuple

    def _eval(self, s, n):
        p = np.polynomial.Polynomial(self.coeffs).deriv(n) if n else np.polynomial.Polynomial(self.coeffs)
        return p(s) + 0.0 * s

    def label(self):
        return "poly(" + ", ".join(f"{c:g}" for c in self.coeffs) + ")"


@dataclass(frozen=True, repr=False)
class Eigenmode(Profile):
    """Eigenfunction :math:`\\psi_k` of :math:`\\mathcal L` (eq. ``L_efuns``), unit norm."""

    k: int

    def _eval(self, s, n):
        return psi(self.k, s, n)

    def label(self):
        return f"psi_{self.k}"


@dataclass(frozen=True, repr=False)
class Combination(Profile):
    """Linear combination :math:`\\sum_i c_i P_i`."""

    terms: tuple
    name: str | None = None

    def _eval(self, s, n):
        out = np.zeros_like(s)
        for c, p in self.terms:
            if c != 0.0:
                out = out + c * p(s, n)
        return out

    def label(self):
        if self.name:
            return self.name
        return " + ".join(f"{c:g}*{p.label()}" for c, p in self.terms) or "0"


@dataclass(frozen=True, repr=False)
class Reflected(Profile):
    """:math:`F(1-s)`, derivatives :math:`(-1)^n F^{(n)}(1-s)`."""

    base: Profile

    def _eval(self, s, n):
        return (-1.0) ** n * self.base(1.0 - s, n)

    def label(self):
        return f"({self.base.label()})(1-s)"


ZERO = Combination(())


def eigen_combination(coeffs, name: str | None = None) -> Profile:
    """:math:`\\sum_k c_k\\psi_k` for ``coeffs[k-1] = c_k``."""
    coeffs = [finite_float(c, "eigenmode coefficient") for c in np.ravel(coeffs)]
    return Combination(tuple((c, Eigenmode(k + 1)) for k, c in enumerate(coeffs) if c != 0.0),
                       name=name)


# --------------------------------------------------------------------------------------------
# forcing
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Harmonic:
    """One temporal harmonic :math:`A(s)\\cos(\\omega m t) - B(s)\\sin(\\omega m t)`."""

    m: int
    A: Profile
    B: Profile

    def __post_init__(self):
        if int(self.m) != self.m or self.m < 1:
            raise InputError(f"harmonic index m must be an integer >= 1, got {self.m!r}")


@dataclass(frozen=True)
class Forcing:
    r"""Time-periodic preferred curvature :math:`\kappa_0(s,t)`, a finite sum of harmonics.

    Attributes
    ----------
    harmonics : tuple of Harmonic
    omega : float
        Base angular frequency; the period is :math:`2\pi/\omega`.
    label : str
        Human-readable description.
    """

    harmonics: tuple = ()
    omega: float = 2.0 * math.pi
    label: str = ""

    def __post_init__(self):
        w = finite_float(self.omega, "omega")
        if w <= 0:
            raise InputError(f"omega must be > 0, got {w}")
        object.__setattr__(self, "omega", w)
        object.__setattr__(self, "harmonics", tuple(self.harmonics))

    @property
    def period(self) -> float:
        return 2.0 * math.pi / self.omega

    @property
    def m_max(self) -> int:
        return max((h.m for h in self.harmonics), default=0)

    def kappa0(self, s, t, deriv: int = 0) -> np.ndarray:
        r""":math:`\partial_s^n\kappa_0(s,t)`; ``s`` and ``t`` broadcast."""
        s = np.asarray(s, dtype=float)
        t = np.asarray(t, dtype=float)
        out = np.zeros(np.broadcast(s, t).shape)
        for h in self.harmonics:
            ph = self.omega * h.m * t
            out = out + h.A(s, deriv) * np.cos(ph) - h.B(s, deriv) * np.sin(ph)
        return out

    def kappa0_t(self, s, t, deriv: int = 0) -> np.ndarray:
        r""":math:`\partial_t\partial_s^n\kappa_0(s,t)`."""
        s = np.asarray(s, dtype=float)
        t = np.asarray(t, dtype=float)
        out = np.zeros(np.broadcast(s, t).shape)
        for h in self.harmonics:
            wm = self.omega * h.m
            ph = wm * t
            out = out - wm * (h.A(s, deriv) * np.sin(ph) + h.B(s, deriv) * np.cos(ph))
        return out

    # transformations --------------------------------------------------------------------
    def with_omega(self, omega) -> "Forcing":
        r"""The same profiles at another frequency: :math:`\kappa_0(s,t)\to\kappa_0(s,t\,\omega'/\omega)`."""
        return Forcing(self.harmonics, omega, self.label)

    def scaled(self, eps) -> "Forcing":
        """:math:`\\varepsilon\\kappa_0`."""
        eps = finite_float(eps, "amplitude")
        return Forcing(tuple(Harmonic(h.m, eps * h.A, eps * h.B) for h in self.harmonics),
                       self.omega, f"{eps:g} * ({self.label})")

    def reflected(self) -> "Forcing":
        """:math:`\\kappa_0(1-s,t)`."""
        return Forcing(tuple(Harmonic(h.m, h.A.reflected(), h.B.reflected())
                             for h in self.harmonics), self.omega, f"reflected({self.label})")

    def time_shifted(self, c) -> "Forcing":
        r""":math:`\kappa_0(s,t+c)`: :math:`A'=A\cos\phi-B\sin\phi`, :math:`B'=A\sin\phi+B\cos\phi`,
        :math:`\phi=\omega m c`."""
        c = finite_float(c, "time shift")
        hs = []
        for h in self.harmonics:
            ph = self.omega * h.m * c
            hs.append(Harmonic(h.m, math.cos(ph) * h.A - math.sin(ph) * h.B,
                               math.sin(ph) * h.A + math.cos(ph) * h.B))
        return Forcing(tuple(hs), self.omega, f"shifted({self.label}, {c:g})")

    def time_reversed(self) -> "Forcing":
        """:math:`\\kappa_0(s,-t)`: ``B -> -B``."""
        return Forcing(tuple(Harmonic(h.m, h.A, -h.B) for h in self.harmonics), self.omega,
                       f"reversed({self.label})")


def two_mode(F1: Profile, F2: Profile, omega: float = 2 * math.pi, *, normalize: bool,
             label: str = "") -> Forcing:
    r""":math:`\kappa_0 = F_1(s)\cos\omega t + F_2(s)\sin\omega t` (eq. ``kap0_form``).

    ``normalize`` must be given (no default: a user who wrote ``2*Cos(...)`` must not have the
    2 silently divided away).  With ``normalize=True`` (the paper's choice, Sec.
    ``subsec:swim_num``) each of :math:`F_1, F_2` is scaled to unit :math:`L^2` norm (a zero
    profile stays zero); with ``False`` they are taken as given.  In the harmonic convention
    this is :math:`A_1 = F_1`, :math:`B_1 = -F_2`.
    """
    if normalize:
        F1, F2 = F1.normalized(), F2.normalized()
    return Forcing((Harmonic(1, F1, -1.0 * F2),), omega,
                   label or f"F1={F1.label()}, F2={F2.label()}")


def eigenmode_forcing(a, b, omega: float = 2 * math.pi, label: str = "") -> Forcing:
    r""":math:`\kappa_0=\sum_{m,k}(a_{m,k}\cos\omega m t - b_{m,k}\sin\omega m t)\psi_k(s)`
    (Thm. ``thm:swimming``); ``a``, ``b`` of shape ``(m_max, k_max)``."""
    a = np.atleast_2d(np.asarray(a, dtype=float))
    b = np.atleast_2d(np.asarray(b, dtype=float))
    if a.shape != b.shape:
        raise InputError(f"a and b must have the same shape, got {a.shape} and {b.shape}")
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise InputError("eigenmode coefficients must be finite")
    hs = tuple(Harmonic(m + 1, eigen_combination(a[m]), eigen_combination(b[m]))
               for m in range(a.shape[0]) if np.any(a[m]) or np.any(b[m]))
    return Forcing(hs, omega, label or f"eigenmode forcing {a.shape}")


def travelling_wave(amplitude: float = 1.0, wavenumber: float = 2 * math.pi,
                    omega: float = 2 * math.pi) -> Forcing:
    r""":math:`\kappa_0 = \varepsilon\sin(q s - \omega t)`; the Appendix test is
    :math:`\varepsilon=1, q=\omega=2\pi`."""
    eps = finite_float(amplitude, "amplitude")
    q = finite_float(wavenumber, "wavenumber")
    return Forcing((Harmonic(1, eps * Sin(q), eps * Cos(q)),), omega,
                   f"{eps:g} sin({q:g} s - {omega:g} t)")


def zero_forcing(omega: float = 2 * math.pi) -> Forcing:
    """:math:`\\kappa_0\\equiv 0` (passive filament)."""
    return Forcing((), omega, "0")


# --------------------------------------------------------------------------------------------
# initial shapes
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Shape:
    r"""Initial filament: tangent angle :math:`\theta(s)` and basepoint :math:`\mathbf X(0)`.

    ``theta`` is a :class:`Profile`, so :math:`\kappa=\theta_s` and higher derivatives are exact.
    """

    theta: Profile
    X0: tuple = (0.0, 0.0)
    label: str = ""

    def positions(self, s) -> np.ndarray:
        """:math:`\\mathbf X(s) = \\mathbf X_0 + \\int_0^s (\\cos\\theta,\\sin\\theta)` (eq. ``Xparam``)."""
        return positions_from_theta(self.theta, s, self.X0)


def positions_from_theta(theta: Profile, s, X0=(0.0, 0.0), nodes: int = 64) -> np.ndarray:
    """Integrate the unit tangent exactly (Gauss-Legendre per target point); shape ``(len(s), 2)``."""
    s = np.atleast_1d(np.asarray(s, dtype=float))
    x, w = gauss_legendre(nodes)
    pts = s[:, None] * x[None, :]
    th = theta(pts)
    X = np.stack([np.sum(w * np.cos(th), axis=1) * s, np.sum(w * np.sin(th), axis=1) * s], axis=1)
    return X + np.asarray(X0, dtype=float)[None, :]


def straight(angle: float = 0.0, X0=(0.0, 0.0)) -> Shape:
    """Straight filament along ``(cos angle, sin angle)`` from ``X0``."""
    return Shape(Poly((finite_float(angle, "angle"),)), tuple(X0), "straight")


def semicircle(X0=(0.0, 0.0)) -> Shape:
    r"""Semicircle of unit length: :math:`\theta(s)=\pi s`, curvature :math:`\pi` (Appendix ``app:num``)."""
    return Shape(Poly((0.0, math.pi)), tuple(X0), "semicircle")
