r"""The shared contract of every time-stepping formulation, and the registry.

Modelled on scipy's ``OdeSolver``: the base class owns the public :meth:`Formulation.solve`,
argument validation, timing, the status/message convention and the work counters; subclasses
implement :meth:`Formulation._solve_impl`.

Subclass contract
-----------------
1. Set the class attributes ``name`` (registry key), ``description``, ``paper_ref`` (equation
   labels), ``space_order`` and ``time_order`` (declared convergence orders; ``time_order`` of an
   adaptive method is the order of its error control, or ``None``), ``step_modes`` (a subset of
   ``{"dt", "rtol"}``: fixed step and/or tolerance-driven), ``min_n`` and ``has_tension``.
   Optionally ``energy_identity_exact = True`` for a discretisation whose own discrete energy
   identity holds exactly (the battery then checks that the residual of the continuum
   diagnostic is its sampling floor instead of an order in N; see
   :mod:`rftbench.testing`, ``energy identity``).
2. Implement ``_solve_impl(shape, t0, t_end, t_eval, dt, rtol, atol, progress)``.  It must
   return a :class:`RawSolution` sampled at exactly ``t_eval`` (or at the prefix reached before a
   failure), increment ``self.counters`` as it works, and signal failure by raising
   :class:`SolverFailure` (the base class turns it into ``status=-1`` with the message and keeps
   whatever was computed), never by returning wrong numbers.
3. Evaluate the forcing only through ``self.forcing`` (exact derivatives) and the physics only
   through ``self.params``.
4. Be O(N) in memory and time per step on the default path (banded/sparse linear algebra); no
   dense finite-difference Jacobians.

Registration: decorate the subclass with :func:`register`; tests are parametrised over
:data:`FORMULATIONS`, so no method escapes the verification suite.  A third-party package
registers through the entry-point group ``rftbench.formulations`` (see
:mod:`rftbench.formulations`).

Optional: the matrix of the per-step linear (Newton) system, :meth:`Formulation.step_matrix`
(for the conditioning study of the report): an IDAS formulation defines ``_idas_start(shape, t)
-> (x, z)``, its consistent start, and gets IDAS' BDF1 iteration matrix of its ``_build()["dae"]``
(:func:`idas_iteration_matrix`); a formulation with its own Newton overrides ``step_matrix``.

Tuning: the resolutions, step sizes and tolerances at which the verification battery
(:func:`rftbench.testing.check_formulation`) and the report run a formulation are declared data,
the class attribute ``tuning`` (a :class:`Tuning`); without one, :meth:`Formulation.get_tuning`
derives it from ``step_modes`` and ``time_order``.
"""
from __future__ import annotations

import hashlib
import inspect
import math
import re
import time
from abc import ABC, abstractmethod
from dataclasses import asdict, dataclass, field
from typing import ClassVar

import casadi as ca
import numpy as np

from .._util import (InputError, capture_fd2, finite_float, interruptible,
                     raise_if_interrupted)
from ..model import Forcing, Params, Shape, zero_forcing

__all__ = ["WorkCounters", "RawSolution", "Trajectory", "Formulation", "SolverFailure",
           "FORMULATIONS", "register", "get_formulation", "step_grid", "Tuning", "STEP_MODES",
           "idas_message", "formulation_fingerprint", "forcing_sx", "lru_get", "run_idas",
           "idas_iteration_matrix"]

#: the step modes a formulation may declare: fixed step ``dt`` and tolerance-driven ``rtol``
STEP_MODES = frozenset({"dt", "rtol"})


class SolverFailure(RuntimeError):
    """Raised inside ``_solve_impl`` when the solve cannot continue (Newton divergence, step
    size underflow, non-finite state); carries a human-readable message."""


@dataclass
class WorkCounters:
    """Work done by a solve (compare methods by these, not only by wall time)."""

    steps: int = 0
    rejected_steps: int = 0
    rhs_evals: int = 0
    jac_evals: int = 0
    lu_factorizations: int = 0
    newton_iterations: int = 0
    #: Newton solves ended at the round-off floor: the step stagnated within a factor
    #: ``ROUNDOFF_BAND`` of the tolerance instead of falling below it (accepted, counted)
    roundoff_accepts: int = 0

    def as_dict(self) -> dict:
        return asdict(self)

    def add_idas_stats(self, st: dict) -> None:
        """Add the counters of a SUNDIALS IDAS ``casadi.integrator`` run (its ``stats()``)."""
        self.steps += int(st.get("nsteps", 0))
        self.rejected_steps += int(st.get("netfails", 0)) + int(st.get("nncfails", 0))
        self.rhs_evals += int(st.get("nfevals", 0))
        self.jac_evals += int(st.get("n_call_jacF", 0))
        self.lu_factorizations += int(st.get("nlinsetups", 0))
        self.newton_iterations += int(st.get("nniters", 0))


@dataclass
class RawSolution:
    r"""What a formulation returns: samples at the output times.

    Attributes
    ----------
    t : ndarray (nt,)
    X : ndarray (nt, N+1, 2)
        Node positions :math:`\mathbf X(s_i,t)`, :math:`s_i=i/N`.
    kappa : ndarray (nt, M)
        Curvature samples at arclengths ``s_kappa`` (M points, interior or including the ends).
    s_kappa : ndarray (M,)
    theta : ndarray (nt, N) or None
        Segment tangent angles at the segment midpoints (tangent-angle formulations).
    tension : ndarray (nt, L) or None
        Tension samples at ``s_tension`` (formulations that carry a tension).
    s_tension : ndarray (L,) or None
    stretch : float or None
        :math:`\max_{t,s}||\partial_s\mathbf X|-1|` of the formulation's own continuous curve
        (formulations whose nodes are samples of a smooth curve, not a chain of segments of
        length :math:`1/N`: their chords are shorter than the arc by
        :math:`O(\kappa^2/N^2)`); None: the chain measure applies
        (:func:`rftbench.diagnostics.inextensibility_error`).
    """

    t: np.ndarray
    X: np.ndarray
    kappa: np.ndarray
    s_kappa: np.ndarray
    theta: np.ndarray | None = None
    tension: np.ndarray | None = None
    s_tension: np.ndarray | None = None
    stretch: float | None = None


@dataclass
class Trajectory:
    """Result of :meth:`Formulation.solve`, in the manner of scipy's ``OdeResult``.

    ``status`` is 0 on success and -1 on failure (then ``message`` says why, and the arrays hold
    the samples reached before the failure).  Diagnostics live in :mod:`rftbench.diagnostics`.
    """

    method: str
    n: int
    params: Params
    forcing: Forcing
    raw: RawSolution
    status: int
    message: str
    counters: WorkCounters
    wall_time_s: float
    options: dict = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return self.status == 0

    @property
    def t(self) -> np.ndarray:
        return self.raw.t

    @property
    def X(self) -> np.ndarray:
        return self.raw.X

    @property
    def x0(self) -> np.ndarray:
        """Basepoint :math:`\\mathbf X(0,t)`, shape (nt, 2)."""
        return self.raw.X[:, 0, :]

    @property
    def s_nodes(self) -> np.ndarray:
        return np.linspace(0.0, 1.0, self.n + 1)


@dataclass(frozen=True)
class Tuning:
    r"""Where a formulation is run by the verification battery and the report (declared data).

    Every ladder refines by a factor 2 and has >= 5 levels, so a least-squares order from
    successive differences uses >= 4 refinements.  ``None``/``()`` for a step mode the
    formulation does not offer.

    Attributes
    ----------
    ns, ns_quick : tuple of int
        Space-order ladders (full and quick battery): N of the Appendix wave test.
    dts : tuple of float
        Time-order ladder (fixed step): steps of the battery's time study (Appendix wave test
        to t = 0.17, N = 32; its asymptotic range needs :math:`\lambda_1\Delta t\lesssim1`).
    rtols : tuple of float
        Tolerance-proportionality ladder (tolerance-driven methods), against ``rtol = 1e-12``.
    rtol_fine : float or None
        Tolerance at which the time error is negligible against the space error.
    dt_fine : float or None
        Fixed step whose time error is negligible against the space error at the battery's and
        the report Table's resolutions (N <= 128) over O(1) times.
    dt_swim : float or None
        Fixed step of long (many-period) swimming runs (report: swimming, linear limit and
        periodic-orbit checks).
    ns_decay, ns_energy : tuple of int
        N of the battery's passive decay-rate (>= 4 levels) and energy-identity (>= 3 levels)
        studies.
    n_swim, n_swim_quick : int
        N of the battery's case-6 swimming runs (full, quick); the error estimate uses N/2 too.
    ns_case6, ns_case6_quick : tuple of int
        N ladder (full, quick report) of the report's case-6 space study (the order of
        :math:`x_0(10)-x_0(5)` from successive differences, section ``verify_orders``) where
        the section's own doubling ladder is pre-asymptotic for this formulation; ``()`` (the
        default): the section's ladder.  Non-empty: >= 5 levels, doubling, chosen from
        measured local slopes (say which in the formulation).  ``ns_case6`` declared with an
        empty ``ns_case6_quick``: the quick report leaves the study to the full report (the
        section's quick ladder is pre-asymptotic for it) and says so.
    ladder : {"doubling", "arithmetic"}
        Spacing of the N ladders.  ``"doubling"`` (every ladder refines by 2: successive
        differences of an algebraic order :math:`p` shrink by :math:`2^p`).  ``"arithmetic"``
        (constant increment) is the spectral option, allowed only with ``space_order = inf``:
        a geometric error :math:`e\sim e^{-bN}` is a straight line in :math:`(N,\log e)`,
        and a doubling ladder of 5 levels does not fit between ``min_n`` and ``max_n`` (8..64
        holds only 8, 16, 32, 64).  ``ns_decay``/``ns_energy`` may double in either case.
    """

    ns: tuple = (16, 32, 64, 128, 256)
    ns_quick: tuple = (8, 16, 32, 64, 128)
    dts: tuple = ()
    rtols: tuple = ()
    rtol_fine: float | None = None
    dt_fine: float | None = None
    dt_swim: float | None = None
    ns_decay: tuple = (16, 32, 64, 128)
    ns_energy: tuple = (32, 64, 128)
    n_swim: int = 64
    n_swim_quick: int = 16
    ns_case6: tuple = ()
    ns_case6_quick: tuple = ()
    ladder: str = "doubling"

    def __post_init__(self):
        if self.ladder not in ("doubling", "arithmetic"):
            raise InputError(f"Tuning.ladder must be 'doubling' or 'arithmetic', got "
                             f"{self.ladder!r}")
        for nm, levels in (("ns", 5), ("ns_quick", 5), ("ns_decay", 4), ("ns_energy", 3)):
            v = tuple(getattr(self, nm))
            if not (len(v) >= levels and _is_ladder(v, self.ladder, nm in ("ns_decay",
                                                                          "ns_energy"))):
                raise InputError(f"Tuning.{nm} must be >= {levels} resolutions >= 2 "
                                 f"{'doubling' if self.ladder == 'doubling' else 'with a constant increment'}"
                                 f", got {v}")
            object.__setattr__(self, nm, tuple(int(a) for a in v))
        for nm in ("ns_case6", "ns_case6_quick"):
            v = tuple(getattr(self, nm))
            if v and not (len(v) >= 5 and _is_ladder(v, "doubling", True)):
                raise InputError(f"Tuning.{nm} must be empty or >= 5 doubling resolutions "
                                 f">= 2, got {v}")
            object.__setattr__(self, nm, tuple(int(a) for a in v))
        for nm in ("n_swim", "n_swim_quick"):
            v = getattr(self, nm)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 4 or v % 2:
                raise InputError(f"Tuning.{nm} must be an even integer >= 4, got {v!r}")
        for nm in ("dts", "rtols"):
            v = tuple(float(a) for a in getattr(self, nm))
            if v and (len(v) < 5 or not all(math.isfinite(a) and a > 0 for a in v)):
                raise InputError(f"Tuning.{nm} must be empty or >= 5 positive values, got {v}")
            object.__setattr__(self, nm, v)

    @classmethod
    def default(cls, step_modes, time_order) -> "Tuning":
        r"""Tuning derived from the declared step modes and time order ``q``: the time ladder
        :math:`0.17/(100\cdot2^k)`, k = 0..4; ``rtol`` ladder 1e-5..1e-9; ``dt_fine``
        :math:`=10^{-3}\,4^{\,\bar q-2}` and ``dt_swim`` :math:`=10^{-3}\,2^{\,\bar q-2}`,
        :math:`\bar q=\min(\max(q,1),2)` (a first-order step needs 4x smaller steps than a
        second-order one for the same time error at these step sizes; measured for
        ``method_b``/``method_b_bdf2``)."""
        modes = frozenset(step_modes)
        kw = {}
        if "dt" in modes:
            qb = min(max(float(time_order or 1.0), 1.0), 2.0)
            kw.update(dts=tuple(0.17 / (100 * 2 ** k) for k in range(5)),
                      dt_fine=1e-3 * 4.0 ** (qb - 2.0), dt_swim=1e-3 * 2.0 ** (qb - 2.0))
        if "rtol" in modes:
            kw.update(rtols=(1e-5, 1e-6, 1e-7, 1e-8, 1e-9), rtol_fine=1e-9)
        return cls(**kw)

    def as_dict(self) -> dict:
        return asdict(self)

    def resolutions(self) -> tuple:
        """Every N the battery runs (ladders, swimming N and N/2), ascending."""
        ns = set(self.ns) | set(self.ns_quick) | set(self.ns_decay) | set(self.ns_energy)
        ns |= {self.n_swim, self.n_swim // 2, self.n_swim_quick, self.n_swim_quick // 2}
        return tuple(sorted(ns))


def _is_ladder(v, ladder: str, doubling_ok: bool) -> bool:
    """``v`` ascending integers >= 2 that double (or, for ``ladder = "arithmetic"``, have a
    constant increment; ``doubling_ok`` accepts doubling for that ladder too)."""
    if not all(isinstance(a, (int, np.integer)) and not isinstance(a, bool) and a >= 2
               for a in v):
        return False
    doubles = all(b == 2 * a for a, b in zip(v, v[1:]))
    if ladder == "doubling":
        return doubles
    steps = {b - a for a, b in zip(v, v[1:])}
    return (len(steps) == 1 and min(steps) > 0) or (doubling_ok and doubles)


FORMULATIONS: dict[str, type["Formulation"]] = {}


def register(cls):
    """Class decorator adding a formulation to :data:`FORMULATIONS` under ``cls.name``.

    Raises ``InputError`` for a duplicate name, an unknown step mode (not in
    :data:`STEP_MODES`) or a ``default_mode`` outside ``step_modes``; ``TypeError`` for a class
    that is not a :class:`Formulation` or lacks a declared attribute."""
    if not (isinstance(cls, type) and issubclass(cls, Formulation)):
        raise TypeError(f"{cls!r} is not a Formulation subclass")
    for attr in ("name", "description", "paper_ref", "space_order", "step_modes", "min_n"):
        if not hasattr(cls, attr):
            raise TypeError(f"formulation {cls.__name__} lacks class attribute {attr!r}")
    if cls.name in FORMULATIONS:
        raise InputError(f"duplicate formulation name {cls.name!r}")
    unknown = set(cls.step_modes) - STEP_MODES
    if unknown or not cls.step_modes:
        raise InputError(f"formulation {cls.name!r} declares unknown step mode(s) "
                         f"{sorted(unknown) or '(none)'}; known: {', '.join(sorted(STEP_MODES))}")
    if cls.default_mode not in cls.step_modes:
        raise InputError(f"formulation {cls.name!r}: default_mode {cls.default_mode!r} is not "
                         f"one of its step_modes {sorted(cls.step_modes)}")
    _check_tuning_fits(cls, cls.get_tuning())   # a malformed tuning fails here, not later
    FORMULATIONS[cls.name] = cls
    return cls


def _check_tuning_fits(cls, tun: Tuning) -> None:
    """The declared tuning must run only where the formulation can: ``min_n <= N <=
    max_n``; the arithmetic (spectral) ladder only with ``space_order = inf``."""
    ns = tun.resolutions()
    hi = cls.max_n if cls.max_n is not None else math.inf
    if ns[0] < cls.min_n or ns[-1] > hi:
        raise InputError(f"formulation {cls.name!r}: its tuning runs N = {ns[0]}..{ns[-1]}, "
                         f"outside min_n = {cls.min_n}, max_n = {cls.max_n}")
    if tun.ladder == "arithmetic" and not cls.is_spectral():
        raise InputError(f"formulation {cls.name!r}: the arithmetic N ladder is for spectral "
                         f"methods (space_order = inf), declared {cls.space_order}")


def get_formulation(name: str) -> type["Formulation"]:
    if name not in FORMULATIONS:
        raise InputError(f"unknown method {name!r}; known methods: {', '.join(FORMULATIONS)}")
    return FORMULATIONS[name]


class Formulation(ABC):
    """Base class of the time-stepping formulations (see the module docstring for the contract).

    Parameters
    ----------
    n : int
        Number of segments ``N`` (``N + 1`` nodes, ``ds = 1/N``).
    params : Params
    forcing : Forcing
    """

    name: ClassVar[str]
    description: ClassVar[str]
    paper_ref: ClassVar[str]
    space_order: ClassVar[float]
    time_order: ClassVar[float | None] = None
    step_modes: ClassVar[frozenset] = frozenset({"dt"})
    default_mode: ClassVar[str] = "dt"
    min_n: ClassVar[int] = 4
    #: largest N the formulation accepts (None: unbounded)
    max_n: ClassVar[int | None] = None
    has_tension: ClassVar[bool] = False
    #: the semi-discrete energy identity holds exactly (to round-off) for the discrete energy
    #: that the diagnostics evaluate (contract item 1)
    energy_identity_exact: ClassVar[bool] = False
    #: declared tuning (:class:`Tuning`); None: :meth:`get_tuning` derives it
    tuning: ClassVar[Tuning | None] = None

    def __init__(self, n: int, params: Params | None = None, forcing: Forcing | None = None):
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
            raise InputError(f"N must be an integer, got {n!r}")
        if n < self.min_n:
            raise InputError(f"N must be >= {self.min_n} for method {self.name!r}, got {n}")
        if self.max_n is not None and n > self.max_n:
            raise InputError(f"N must be <= {self.max_n} for method {self.name!r}, got {n}")
        self.n = int(n)
        if params is None:          # gamma = 1 at the forcing's frequency
            params = Params(omega=forcing.omega) if forcing is not None else Params()
        self.params = params
        if forcing is None:
            forcing = zero_forcing(self.params.omega)
        if not math.isclose(self.params.omega, forcing.omega, rel_tol=1e-12):
            raise InputError(f"params.omega = {self.params.omega:g} differs from the forcing's "
                             f"omega = {forcing.omega:g} (the forcing carries the frequency)")
        self.forcing = forcing
        self.counters = WorkCounters()

    # public -------------------------------------------------------------------------------
    def solve(self, shape: Shape, t_span, *, t_eval=None, dt=None, rtol=None, atol=None,
              progress: bool = False) -> Trajectory:
        """Integrate from ``shape`` over ``t_span = (t0, t_end)``.

        Parameters
        ----------
        shape : Shape
            Initial tangent angle and basepoint.
        t_span : (float, float)
        t_eval : array_like, optional
            Increasing output times in ``[t0, t_end]`` (default: 201 uniform samples).
        dt : float, optional
            Fixed step (``"dt"`` in ``step_modes``); for tolerance-driven methods, an optional
            initial step.
        rtol, atol : float, optional
            Tolerances (``"rtol"`` in ``step_modes``).  Giving ``dt`` and ``rtol`` together to a
            method that supports only one of them is an error.
        progress : bool
            Show a tqdm bar (only when stderr is a TTY).

        Returns
        -------
        Trajectory
            ``status`` 0 on success, -1 on solver failure (never an exception for that).

        Raises
        ------
        ValueError
            Bad arguments (non-finite or reversed times, non-positive step or tolerance,
            unsupported step mode, ``t_eval`` outside the span).
        """
        t0 = finite_float(t_span[0], "t0")
        t1 = finite_float(t_span[1], "t_end")
        if not t1 > t0:
            raise InputError(f"t_end must be > t0, got t0={t0}, t_end={t1}")
        if dt is not None:
            dt = finite_float(dt, "dt")
            if dt <= 0:
                raise InputError(f"dt must be > 0, got {dt}")
            if dt > t1 - t0:
                raise InputError(f"dt={dt} exceeds the time span {t1 - t0}")
        for nm, v in (("rtol", rtol), ("atol", atol)):
            if v is not None:
                v = finite_float(v, nm)
                if v <= 0:
                    raise InputError(f"{nm} must be > 0, got {v}")
        rtol = None if rtol is None else float(rtol)
        atol = None if atol is None else float(atol)
        modes = self.step_modes
        if rtol is not None and "rtol" not in modes:
            raise InputError(f"method {self.name!r} is fixed-step: give dt, not rtol")
        if dt is not None and rtol is None and "dt" not in modes:
            raise InputError(f"method {self.name!r} is tolerance-driven: give rtol, not dt")
        if dt is None and rtol is None:
            if self.default_mode == "rtol":
                rtol = 1e-6
            else:
                raise InputError(f"method {self.name!r} needs a step size dt")
        if t_eval is None:
            t_eval = np.linspace(t0, t1, 201)
        else:
            t_eval = np.asarray(t_eval, dtype=float).ravel()
            if t_eval.size == 0 or not np.all(np.isfinite(t_eval)):
                raise InputError("t_eval must be a non-empty array of finite times")
            if np.any(np.diff(t_eval) <= 0):
                raise InputError("t_eval must be strictly increasing")
            eps = 1e-12 * max(1.0, abs(t1))
            if t_eval[0] < t0 - eps or t_eval[-1] > t1 + eps:
                raise InputError(f"t_eval must lie within [{t0}, {t1}]")
        self.counters = WorkCounters()
        start = time.perf_counter()
        status, message = 0, "success"
        try:
            with interruptible():       # Ctrl-C: KeyboardInterrupt, never a failed result
                raw = self._solve_impl(shape, t0, t1, t_eval, dt, rtol, atol, progress)
        except SolverFailure as exc:
            status, message = -1, str(exc)
            raw = getattr(exc, "partial", None) or _empty_raw(self.n)
        wall = time.perf_counter() - start
        if status == 0 and not (np.all(np.isfinite(raw.X)) and np.all(np.isfinite(raw.kappa))):
            status, message = -1, "non-finite values in the solution"
        return Trajectory(self.name, self.n, self.params, self.forcing, raw, status, message,
                          self.counters, wall,
                          {"dt": dt, "rtol": rtol, "atol": atol, "t_span": (t0, t1)})

    # subclass hook ------------------------------------------------------------------------
    @abstractmethod
    def _solve_impl(self, shape: Shape, t0: float, t_end: float, t_eval: np.ndarray,
                    dt: float | None, rtol: float | None, atol: float | None,
                    progress: bool) -> RawSolution:
        """Integrate and return samples at ``t_eval``; raise :class:`SolverFailure` on failure.
        To keep partial results, attach them: ``exc.partial = RawSolution(...)``."""

    def step_matrix(self, shape: Shape, t: float = 0.0, h: float = 1e-3):
        r"""The matrix of the linear system one time step of size ``h`` solves (its Newton
        matrix), dense, at the consistent start of ``shape`` at time ``t``; ``None`` for a
        formulation without one (or without the hook, module notes).  For an IDAS
        formulation the BDF1 iteration matrix of its DAE (:func:`idas_iteration_matrix`):
        IDAS factorises it at every Jacobian update, with :math:`h/\alpha` in place of h at
        higher orders."""
        start = getattr(self, "_idas_start", None)
        if start is None:
            return None
        x, z = start(shape, t)
        return idas_iteration_matrix(self._build()["dae"], x, z, t, h)

    @classmethod
    def is_spectral(cls) -> bool:
        r"""``space_order = inf``: the error decays geometrically in N (no algebraic order,
        no Richardson extrapolation; the battery fits :math:`\log e` against N)."""
        return math.isinf(float(cls.space_order))

    @classmethod
    def get_tuning(cls) -> Tuning:
        """The declared :attr:`tuning`, or :meth:`Tuning.default` from the declared step modes
        and time order."""
        t = cls.tuning
        if t is None:
            return Tuning.default(cls.step_modes, cls.time_order)
        if not isinstance(t, Tuning):
            raise TypeError(f"formulation {cls.name!r}: tuning must be a Tuning, got {t!r}")
        return t

    @classmethod
    def info(cls) -> dict:
        """Declared properties, for ``rftbench methods`` and the report."""
        return {"name": cls.name, "description": cls.description, "paper_ref": cls.paper_ref,
                "space_order": cls.space_order, "time_order": cls.time_order,
                "step_modes": sorted(cls.step_modes), "default_mode": cls.default_mode,
                "min_n": cls.min_n, "max_n": cls.max_n, "has_tension": cls.has_tension}


def _empty_raw(n: int) -> RawSolution:
    return RawSolution(np.zeros(0), np.zeros((0, n + 1, 2)), np.zeros((0, 0)), np.zeros(0))


def step_grid(t0: float, t_end: float, t_eval: np.ndarray, dt: float) -> tuple[int, float]:
    """Uniform step ``(n_steps, dt_eff)`` with ``dt_eff <= dt``, landing on ``t_eval`` if it can.

    If ``t_eval`` is a uniform grid of spacing ``D >= dt`` commensurate with the span
    (``(t_eval[0] - t0)/D`` and ``(t_end - t0)/D`` integers to 1e-9),
    ``dt_eff = D / ceil(D/dt)``, in ``(dt/2, dt]``: every output time is a step.  Otherwise
    (including outputs denser than ``dt``, which would otherwise force a smaller step)
    ``dt_eff = (t_end - t0) / ceil((t_end - t0)/dt)`` and off-grid outputs are interpolated
    linearly (module notes).  Order fits should use the effective step
    ``(t_end - t0) / counters.steps``.
    """
    span = t_end - t0
    if t_eval.size >= 2:
        d = np.diff(t_eval)
        D = float(np.mean(d))
        if D >= dt * (1.0 - 1e-9) and np.all(np.abs(d - D) <= 1e-9 * D):
            k0, kt = (t_eval[0] - t0) / D, span / D
            if abs(k0 - round(k0)) <= 1e-9 * max(1.0, k0) and \
                    abs(kt - round(kt)) <= 1e-9 * max(1.0, kt) and round(kt) >= 1:
                per = max(1, int(math.ceil(D / dt - 1e-9)))
                n = int(round(kt)) * per
                return n, span / n
    n = max(1, int(math.ceil(span / dt - 1e-9)))
    return n, span / n


#: SUNDIALS (IDAS) error lines and what they mean, for :func:`idas_message`.
_IDAS_MEANINGS = (
    ("mxstep", "too many steps (the step size collapsed: the problem is too stiff or too "
               "strongly forced at this tolerance)"),
    ("corrector convergence failed", "Newton (corrector) convergence failed repeatedly"),
    ("error test failed", "the local error test failed repeatedly (step size too small)"),
    ("residual function failed", "the residual could not be evaluated"),
    ("linear solve", "the linear solver failed"),
    ("too much accuracy", "the tolerance is below what the arithmetic can deliver"),
)


def idas_message(captured: str, exc: BaseException, t_start: float) -> str:
    """One-line message of an IDAS failure from what IDAS printed (``captured``, via
    :func:`rftbench._util.capture_fd2`) and CasADi's exception: what went wrong, in words,
    and the time reached (``At t = ...`` in IDAS's line, else the start ``t_start`` of the
    call), with IDAS's return flag."""
    text = " ".join(captured.split())
    flag = re.search(r'"(IDA_[A-Z_]+)"', str(exc))
    at = re.search(r"[Aa]t t\s*=\s*([-+0-9.eE]+)", text)
    what = next((m for key, m in _IDAS_MEANINGS if key in text.lower()), None)
    if what is None:
        lines = [ln for ln in str(exc).strip().splitlines() if ln.strip()]
        what = (text or (lines[-1] if lines else type(exc).__name__))[:160]
    where = f"at t = {float(at.group(1)):.6g}" if at else f"after t = {t_start:.6g}"
    return f"IDAS failed {where}: {what}" + (f" ({flag.group(1)})" if flag else "")


def formulation_fingerprint(cls) -> str:
    """Hash of a formulation's identity: module, class name, its optional ``version``
    attribute and the source bytes of every formulation class it derives from (plugins
    included: an edit of a plugin's file changes the fingerprint, and so the sweep key)."""
    h = hashlib.sha256()
    for c in cls.__mro__:
        if not (isinstance(c, type) and issubclass(c, Formulation)):
            continue
        h.update(f"{c.__module__}.{c.__qualname__}\0{getattr(c, 'version', '')}\0".encode())
        try:
            path = inspect.getsourcefile(c)
            h.update(open(path, "rb").read() if path else b"")
        except (OSError, TypeError):
            pass
    return h.hexdigest()[:16]


# --------------------------------------------------------------------------------------------
# forcing as a CasADi expression in t (exact: separable harmonics, profiles sampled once)
# --------------------------------------------------------------------------------------------
def forcing_sx(forcing: Forcing, s, t, deriv: int = 0, t_deriv: int = 0):
    r""":math:`\partial_t^{q}\partial_s^n\kappa_0(s,t)` as a CasADi column in the symbol ``t``
    (SX or MX, the type of ``t``).

    Uses the harmonic form :math:`\kappa_0=\sum_m A_m(s)\cos\omega mt-B_m(s)\sin\omega mt` of
    :class:`~rftbench.model.Forcing`: the profiles are sampled (exactly) at ``s`` once and the
    time dependence is symbolic.  ``t_deriv`` is 0 or 1 (matches ``forcing.kappa0_t``).
    """
    s = np.atleast_1d(np.asarray(s, dtype=float))
    out = ca.DM.zeros(s.size, 1)                    # takes the type of t (SX or MX)
    for h in forcing.harmonics:
        wm = forcing.omega * h.m
        A = ca.DM(h.A(s, deriv))
        B = ca.DM(h.B(s, deriv))
        c, sn = ca.cos(wm * t), ca.sin(wm * t)
        if t_deriv == 0:
            out = out + A * c - B * sn
        elif t_deriv == 1:
            out = out - wm * (A * sn + B * c)
        else:
            raise InputError("t_deriv must be 0 or 1")
    return out


def lru_get(cache: dict, key, make, size: int = 8):
    r"""``cache[key]``, made by ``make()`` on a miss; at most ``size`` entries, the least
    recently used dropped first (``dict`` keeps insertion order).  The formulations keep their
    symbolic builds, IDAS integrators and consistent starts in such caches.  An unhashable
    ``key`` (a custom forcing without ``__hash__``) is not cached: ``make()``.

    An IDAS integrator's key is its whole creation key: CasADi 3.8 fixes ``t0``, the output
    grid and ``init_xdot`` (:math:`\dot x(t_0)`, with ``calc_ic`` off) when the integrator is
    created, so a reuse across grids or initial states would change the arithmetic (time
    scaling, shifted states or output-by-output restarts of the BDF order).  Measured (issue 14
    section 3, quick report sections, one process): a creation costs ~20 ms at N = 64 (the
    DAE's symbolic Jacobian: ``dae.factory`` of it alone costs the same); verify_energy builds
    100 integrators (1.5 s of 21 s CPU), all of distinct keys, and keying on (build,
    tolerances) alone would leave 65 of them (inextensibility: 80 -> 74), so such a reuse
    would save < 3 % of the CPU."""
    try:
        hash(key)
    except TypeError:
        return make()
    try:
        value = cache.pop(key)                      # re-inserted: the most recently used
    except KeyError:
        value = make()
        if len(cache) >= size:
            cache.pop(next(iter(cache)), None)
    cache[key] = value
    return value


def run_idas(F, counters: WorkCounters, t_start: float, partial, **args):
    """Call the CasADi IDAS integrator ``F(**args)`` and add its statistics to ``counters``;
    an IDAS error becomes :class:`SolverFailure` (message: :func:`idas_message`, from what
    IDAS printed) carrying ``partial()`` (the samples reached) as ``.partial``; a Ctrl-C that
    CasADi turned into a failure is re-raised as ``KeyboardInterrupt``."""
    try:
        with capture_fd2() as said:           # SUNDIALS' own lines: into the message
            res = F(**args)
    except RuntimeError as exc:
        raise_if_interrupted()                # Ctrl-C surfaces as IDA_RES_FAIL
        counters.add_idas_stats(F.stats())
        err = SolverFailure(idas_message(said[0] if said else "", exc, t_start))
        err.partial = partial()
        raise err from None
    raise_if_interrupted()
    counters.add_idas_stats(F.stats())
    return res


def idas_iteration_matrix(dae, x, z, t: float, h: float) -> np.ndarray:
    r"""Dense Newton matrix of one BDF1 step of size ``h`` of the semi-explicit DAE ``dae``
    (a CasADi DAE function, inputs ``x, z, t``, outputs ``ode`` :math:`=f`, ``alg``
    :math:`=g`) at ``(x, z, t)``: the Jacobian of the step residual
    :math:`(\mathbf x-\mathbf x^{n})/h-f(\mathbf x,\mathbf z,t),\ g(\mathbf x,\mathbf z,t)`,

    .. math:: \mathsf J=\begin{pmatrix}h^{-1}\mathsf I-f_x & -f_z\\ g_x & g_z\end{pmatrix},

    which IDAS factorises (its ``cj`` is :math:`\alpha/h`; unscaled, as IDAS solves it)."""
    x = np.asarray(x, dtype=float).ravel()
    z = np.asarray(z, dtype=float).ravel()
    xs, zs = ca.MX.sym("x", x.size), ca.MX.sym("z", z.size)
    out = dae(x=xs, z=zs, t=float(t), p=ca.DM(0, 1), u=ca.DM(0, 1))
    w = ca.vertcat(xs, zs)
    jac = ca.Function("step_jacobian", [xs, zs], [ca.jacobian(ca.vertcat(out["ode"], out["alg"]), w)])
    J = -np.asarray(ca.DM(jac(x, z))).reshape(x.size + z.size, x.size + z.size)
    J[x.size:] *= -1.0                          # the algebraic rows: + (g_x, g_z)
    J[np.arange(x.size), np.arange(x.size)] += 1.0 / h
    return J
