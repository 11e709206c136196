r"""A filament problem: forcing :math:`\kappa_0(s,t)`, parameters, initial shape, time window.

:class:`Problem` is what every solver of the public API (:mod:`rftbench.api`) takes.  It is
built from the paper's registry (:meth:`Problem.from_case`), from a TOML problem file
(:meth:`Problem.from_file`, schema in :mod:`rftbench.problemfile`), or directly from a
:class:`~rftbench.model.Forcing` in Python.

One source of truth for :math:`\omega`: the forcing carries it (:math:`\kappa_0` is
:math:`2\pi/\omega`-periodic in t); :attr:`Problem.omega` reads it and :attr:`Problem.params`
is derived from it, so a frequency cannot disagree with the forcing's.

The content fingerprint (:meth:`Problem.fingerprint`) hashes what the problem *is* -- gamma,
omega, samples of :math:`\kappa_0` and its derivatives on a fixed grid, the initial shape, the
time window -- not what it is called, so a renamed or re-registered case with a different
forcing never shares a cache key with the old one.
"""
from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field, replace

import numpy as np

from ._util import InputError, dumps, finite_float
from .cases import get_case
from .model import Forcing, Params, Shape, straight

__all__ = ["Problem", "DEFAULT_T_END_PERIODS"]

#: Default simulated time of a user problem without ``[time] t_end``: this many periods.
DEFAULT_T_END_PERIODS = 10


@dataclass(frozen=True)
class Problem:
    r"""A filament problem.

    Parameters
    ----------
    forcing : Forcing
        :math:`\kappa_0(s,t)=\sum_m A_m(s)\cos\omega mt-B_m(s)\sin\omega mt` (eq.
        ``expansion``); its ``omega`` is the problem's frequency.
    gamma : float
        Drag anisotropy :math:`\gamma>-1` (eq. ``classical``; default 1).
    shape : Shape
        Initial shape (default: straight on the x-axis from the origin).
    t_end : float, optional
        Default end of a simulation (default :data:`DEFAULT_T_END_PERIODS` periods).
    window : (float, float), optional
        Default averaging window for displacements and the mean speed (default: the last two
        periods before ``t_end``).
    name, description : str
    source : dict
        How the problem was made (``{"case": "6"}``, ``{"file": ..., "content": {...}}``,
        transformations applied): provenance, not compared.
    """

    forcing: Forcing
    gamma: float = 1.0
    shape: Shape = field(default_factory=straight)
    t_end: float | None = None
    window: tuple | None = None
    name: str = "custom"
    description: str = ""
    source: dict = field(default_factory=dict, compare=False)

    def __post_init__(self):
        if not isinstance(self.forcing, Forcing):
            raise InputError(f"forcing must be a rftbench Forcing, got {type(self.forcing).__name__}")
        if not isinstance(self.shape, Shape):
            raise InputError(f"shape must be a rftbench Shape, got {type(self.shape).__name__}")
        Params(gamma=self.gamma, omega=self.forcing.omega)          # validates gamma
        object.__setattr__(self, "gamma", finite_float(self.gamma, "gamma"))
        if self.t_end is not None:
            t_end = finite_float(self.t_end, "t_end")
            if not t_end > 0:
                raise InputError(f"t_end must be > 0, got {t_end:g}")
            object.__setattr__(self, "t_end", t_end)
        if self.window is not None:
            w = tuple(finite_float(v, "window") for v in self.window)
            if len(w) != 2 or not (0.0 <= w[0] < w[1]):
                raise InputError(f"window must be (T1, T2) with 0 <= T1 < T2, got {self.window}")
            if self.t_end is not None and w[1] > self.t_end * (1 + 1e-12):
                raise InputError(f"window {w} ends after t_end = {self.t_end:g}")
            object.__setattr__(self, "window", w)

    # derived ---------------------------------------------------------------------------
    @property
    def omega(self) -> float:
        """Angular frequency of the forcing (the only place it is stored)."""
        return self.forcing.omega

    @property
    def period(self) -> float:
        return self.forcing.period

    @property
    def params(self) -> Params:
        """:class:`~rftbench.model.Params` derived from ``gamma`` and the forcing's ``omega``."""
        return Params(gamma=self.gamma, omega=self.omega)

    @property
    def default_t_end(self) -> float:
        return self.t_end if self.t_end is not None else DEFAULT_T_END_PERIODS * self.period

    def default_window(self, t_end: float | None = None):
        """The problem's window if it fits in ``[0, t_end]``, else the last two whole periods
        before ``t_end`` (``None`` if ``t_end`` is shorter than two periods)."""
        T = self.default_t_end if t_end is None else t_end
        if self.window is not None and self.window[1] <= T * (1 + 1e-12):
            return self.window
        n = math.floor(T / self.period + 1e-9)
        if n < 2:
            return None
        return ((n - 2) * self.period, n * self.period)

    # construction ----------------------------------------------------------------------
    @classmethod
    def from_case(cls, name, *, amplitude: float = 1.0, gamma=None, omega=None) -> "Problem":
        """A registry case (``rftbench cases``), optionally rescaled/reparametrised."""
        c = get_case(name)
        p = cls(forcing=c.forcing, gamma=c.params.gamma, shape=c.shape, t_end=c.t_end,
                window=c.window, name=c.name, description=c.description,
                source={"case": c.name})
        return p._transformed(amplitude, gamma, omega)

    @classmethod
    def from_file(cls, path, *, amplitude=None, gamma=None, omega=None,
                  constants: dict | None = None) -> "Problem":
        """A TOML problem file (schema: :mod:`rftbench.problemfile`).  ``gamma``, ``omega`` and
        ``constants`` replace the file's values *before* it is built (an expression containing
        ``omega`` sees the new value); ``amplitude`` multiplies the file's forcing, as it does
        for a case (:meth:`scaled`)."""
        from .problemfile import load_problem_file

        over = {k: v for k, v in (("gamma", gamma), ("omega", omega)) if v is not None}
        over.update({f"constants.{k}": v for k, v in (constants or {}).items()})
        d = load_problem_file(path, over or None)
        return cls._from_definition(d, str(path)).scaled(1.0 if amplitude is None else amplitude)

    @classmethod
    def _from_definition(cls, d, path: str) -> "Problem":
        return cls(forcing=d.forcing, gamma=d.gamma, shape=d.shape, t_end=d.t_end,
                   window=d.window, name=d.name, description=d.description,
                   source={"file": path, "content": d.source})

    @classmethod
    def load(cls, spec, *, amplitude=None, gamma=None, omega=None,
             constants: dict | None = None) -> "Problem":
        """``spec`` is a :class:`Problem` (returned transformed), a problem-file path
        (``*.toml``) or a registry case name -- what the CLI accepts wherever a case goes."""
        if isinstance(spec, Problem):
            if constants:
                raise InputError("constants apply to problem files only")
            return spec._transformed(1.0 if amplitude is None else amplitude, gamma, omega)
        text = str(spec)
        if text.endswith(".toml"):
            return cls.from_file(text, amplitude=amplitude, gamma=gamma, omega=omega,
                                 constants=constants)
        if constants:
            raise InputError(f"constants apply to problem files only, not to case {text!r}")
        return cls.from_case(text, amplitude=1.0 if amplitude is None else amplitude,
                             gamma=gamma, omega=omega)

    # transformations -------------------------------------------------------------------
    def scaled(self, amplitude) -> "Problem":
        r""":math:`\kappa_0\to\varepsilon\kappa_0`."""
        eps = finite_float(amplitude, "amplitude")
        if eps == 1.0:
            return self
        return replace(self, forcing=self.forcing.scaled(eps),
                       source=self.source | {"amplitude": eps * self.source.get("amplitude", 1.0)})

    def with_parameters(self, gamma=None, omega=None) -> "Problem":
        r"""Another :math:`\gamma` and/or :math:`\omega`.  A problem file is rebuilt with the
        new values (its expressions may contain ``omega``); any other forcing keeps its
        profiles, :math:`\kappa_0(s,t)\to\kappa_0(s,t\,\omega'/\omega)`."""
        if gamma is None and omega is None:
            return self
        src = dict(self.source)
        if omega is not None:
            om = finite_float(omega, "omega")
            if om <= 0:
                raise InputError(f"omega must be > 0, got {om:g}")
            if "file" in src:                 # rebuild the file's content at the new omega
                from .problemfile import parse_problem

                d = parse_problem(src["content"], {"omega": om, "gamma": self.gamma
                                                   if gamma is None else gamma}, src["file"])
                return Problem._from_definition(d, src["file"]).scaled(src.get("amplitude", 1.0))
            src["omega"] = om
            new = replace(self, forcing=self.forcing.with_omega(om), source=src)
        else:
            new = self
        if gamma is not None:
            src["gamma"] = finite_float(gamma, "gamma")
            new = replace(new, gamma=src["gamma"], source=src)
        return new

    def _transformed(self, amplitude, gamma, omega) -> "Problem":
        return self.with_parameters(gamma, omega).scaled(amplitude)

    # identity --------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """JSON-ready description (name, parameters, labels, window, provenance)."""
        return {"name": self.name, "description": self.description, "gamma": self.gamma,
                "omega": self.omega, "period": self.period, "t_end": self.t_end,
                "window": list(self.window) if self.window else None,
                "forcing": self.forcing.label, "harmonics": [h.m for h in self.forcing.harmonics],
                "shape": self.shape.label, "source": self.source,
                "fingerprint": self.fingerprint()}

    def fingerprint(self) -> str:
        r"""SHA-256 of the problem's content: :math:`\gamma`, :math:`\omega`, :math:`\kappa_0`,
        :math:`\partial_s\kappa_0`, :math:`\partial_s^2\kappa_0`, :math:`\partial_t\kappa_0`
        on a fixed 17 x 8 grid in (s, t/T), the initial shape's :math:`\theta(s)` and basepoint,
        ``t_end`` and ``window`` -- each block of samples rounded to 11 digits relative to its
        largest entry, so round-off in how a forcing was built does not change it."""
        s = np.linspace(0.0, 1.0, 17)[None, :]
        t = (np.arange(8) / 8.0)[:, None] * self.period
        f = self.forcing
        blocks = [f.kappa0(s, t, d) for d in range(3)] + [f.kappa0_t(s, t),
                                                          self.shape.theta(s.ravel())]

        def r(x):                       # 12 significant digits
            return [float(f"{v:.12g}") + 0.0 for v in np.atleast_1d(x)]

        def rel(x):                     # 11 digits relative to the block's size
            x = np.asarray(x, dtype=float).ravel()
            scale = float(np.max(np.abs(x))) if x.size else 0.0
            return [r(scale)[0]] + ([float(v) + 0.0 for v in np.round(x / scale, 11)]
                                    if scale > 0 else [])
        doc = {"gamma": r(self.gamma), "omega": r(self.omega),
               "samples": [rel(b) for b in blocks], "X0": r(self.shape.X0),
               "t_end": r(self.t_end) if self.t_end is not None else None,
               "window": r(self.window) if self.window else None}
        return hashlib.sha256(dumps(doc, sort_keys=True).encode()).hexdigest()
