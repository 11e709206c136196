r"""The public API: a :class:`~rftbench.problem.Problem` in, a typed result out.

=====================  ===========================================================  =========================
function               what it computes                                              result
=====================  ===========================================================  =========================
:func:`linear_theory`  :math:`\langle U\rangle`, :math:`W` of the linear theory       :class:`LinearTheoryResult`
                       (eqs. ``swim_speed2``, ``work``: modal sums at ``k_max``
                       and the converged direct solve of ``theta_eqn2_2``)
:func:`simulate`       one time-stepped run of a formulation (``rftbench methods``)   :class:`SimulationResult`
:func:`periodic_orbit` the T-periodic orbit by CasADi collocation (Thm.               :class:`PeriodicOrbitResult`
                       ``thm:periodic``), optionally its Floquet exponent
:func:`optimal_forcing`  the nonlinear optimal stroke (IPOPT on the collocation       :class:`OptimalForcingResult`
                       NLP, continuation in the amplitude), every step verified by
                       a time-stepper
=====================  ===========================================================  =========================

Every function takes a :class:`Problem` (or what :meth:`Problem.load` accepts: a case name or
a ``*.toml`` problem file) and returns a frozen result in the manner of scipy's ``OdeResult``:
``status`` (one :class:`~rftbench._util.Status` for the whole package), ``success``,
``message``, ``solver_status`` (the solver's own word: IDAS, IPOPT's ``return_status``,
Newton's), the scalar outputs as attributes (``r.mean_speed``), ``arrays`` on request and
:meth:`Result.to_dict` (JSON-ready, ``allow_nan=False``).  A solver failure is a result with
``status == "failed"``, never an exception; bad input raises :class:`~rftbench._util.InputError`
(one line); Ctrl-C raises ``KeyboardInterrupt`` (also where CasADi would swallow it or turn
it into a solver failure: :func:`rftbench._util.interruptible`).

Multiprocessing (``rftbench.sweep.run_sweep`` with a process pool) re-imports the calling
script in each worker: put the call under ``if __name__ == "__main__":``.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from types import MappingProxyType

import numpy as np

from . import diagnostics as dg
from ._blas import limited_blas
from ._util import InputError, Status, finite_float, interruptible, jsonable, quiet_c_output
from .collocation import (Collocation, PeriodicCollocation, PeriodicFilamentProblem,
                          cached_transcription, collocation_method)
from .collocation.floquet import period_map_exponents
from .collocation.transcription import SCHEMES, SOLVERS
from .composition import COMPOSE_TOL, compose_samples, composed_times, rigid_fit
from .eigen import K_MAX_SUPPORTED, eigenvalues
from .formulations import FORMULATIONS, Formulation, get_formulation
from .linear.optimize import solve_linear_optimum
from .linear.theory import linear_summary
from .model import eigenmode_forcing
from .optimize import (SOLVERS as OPTIMIZE_SOLVERS, check_time_resolution, linear_start,
                       solve_nonlinear_optimum, verify_by_time_stepping)
from .problem import Problem

__all__ = ["Problem", "Result", "LinearTheoryResult", "SimulationResult", "PeriodicOrbitResult",
           "OptimalForcingResult", "LinearOptimumResult", "linear_theory", "simulate",
           "periodic_orbit", "optimal_forcing", "linear_optimum", "formulation_class", "methods", "output_times",
           "OPTIMIZE_SOLVERS"]


# --------------------------------------------------------------------------------------------
# results
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Result:
    """Common shape of every result.

    Attributes
    ----------
    status : Status
    message : str
    solver_status : str or int or None
        The solver's own return code or word, kept beside ``status``.
    problem : dict
        :meth:`Problem.to_dict` of what was solved (name, parameters, fingerprint, provenance).
    values : mapping
        The scalar (and small list) outputs; each is also an attribute (``r.mean_speed``).
    arrays : mapping or None
        Arrays (trajectory, orbit) when requested.
    """

    status: Status
    message: str
    solver_status: object
    problem: dict
    values: MappingProxyType = field(repr=False)
    arrays: MappingProxyType | None = field(default=None, repr=False)

    @property
    def success(self) -> bool:
        """``status`` is ``success`` or ``acceptable``."""
        return self.status.ok

    def __getattr__(self, name):
        if name.startswith("__"):
            raise AttributeError(name)
        try:
            return object.__getattribute__(self, "values")[name]
        except KeyError:
            raise AttributeError(f"{type(self).__name__} has no output {name!r} "
                                 f"(outputs: {', '.join(self.values)})") from None

    def __dir__(self):
        return sorted(set(super().__dir__()) | set(self.values))

    def to_dict(self) -> dict:
        """JSON-ready: ``status``, ``success``, ``message``, ``solver_status``, ``problem``
        (its name), ``problem_fingerprint``, then the outputs (non-finite numbers -> ``None``)."""
        head = {"status": self.status.value, "success": self.success, "message": self.message,
                "solver_status": self.solver_status, "problem": self.problem.get("name"),
                "problem_fingerprint": self.problem.get("fingerprint")}
        return jsonable(head | dict(self.values))


def _result(cls, status, message, solver_status, problem: Problem, values: dict, arrays=None):
    return cls(Status.of(status), str(message), solver_status, problem.to_dict(),
               MappingProxyType(dict(values)),
               None if arrays is None else MappingProxyType(dict(arrays)))


class LinearTheoryResult(Result):
    """:func:`linear_theory`: ``mean_speed`` (modal sum at ``k_max``), ``mean_speed_converged``,
    ``work``, ``work_converged``, ``truncation_error``, ``displacement_per_period``, ``a``, ``b``."""


class SimulationResult(Result):
    """:func:`simulate`: ``mean_speed``, ``displacement_window``, ``predicted_displacement_window``,
    final-time diagnostics, work counters, declared orders; ``arrays`` with ``trajectory=True``."""


class PeriodicOrbitResult(Result):
    """:func:`periodic_orbit`: ``mean_speed``, ``displacement_per_period``,
    ``rotation_per_period``, ``work_per_period``, ``iterations``, ``constraint_violation``, ...;
    ``arrays`` (the orbit) with ``orbit=True``."""


class LinearOptimumResult(Result):
    """:func:`linear_optimum`: ``mean_speed``, ``work``, ``a``, ``b``, ``feasible``,
    ``closed_form_mean_speed``, ``dual_bound``, the multistart record ``starts``."""


class OptimalForcingResult(Result):
    """:func:`optimal_forcing`: the final step's ``mean_speed``, ``work_per_period``, ``a``, ``b``,
    the linear comparison, ``verified_*`` and ``steps`` (one record per continuation amplitude)."""


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------
def _problem(problem, amplitude=None, gamma=None, omega=None) -> Problem:
    return Problem.load(problem, amplitude=amplitude, gamma=gamma, omega=omega)


def _int(value, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InputError(f"{name} must be an integer, got {value!r}")
    if value < minimum:
        raise InputError(f"{name} must be >= {minimum}, got {value}")
    return int(value)


def formulation_class(method) -> type[Formulation]:
    """A registered name (``rftbench methods``) or a :class:`Formulation` subclass."""
    if isinstance(method, type) and issubclass(method, Formulation):
        return method
    if isinstance(method, str):
        return get_formulation(method)
    raise InputError(f"method must be a registered name or a Formulation class, got {method!r}")


def methods() -> list[dict]:
    """Declared properties of every registered formulation (plugins too), with its tuning and,
    for a plugin, its provenance (``plugin``: distribution, version, source hash; None for a
    built-in)."""
    from .formulations import PLUGINS

    return [dict(cls.info(), tuning=cls.get_tuning().as_dict(),
                 plugin=PLUGINS[name].as_dict() if name in PLUGINS else None)
            for name, cls in FORMULATIONS.items()]


def output_times(t_end: float, period: float, samples_per_period: int, window=None) -> np.ndarray:
    """Output grid: uniform with ``samples_per_period`` per forcing period (at least 101
    samples); window ends that are not grid points are inserted (the grid is then non-uniform
    and time derivatives fall back to second order)."""
    step = period / samples_per_period
    m = t_end / step
    if abs(m - round(m)) <= 1e-9 * max(1.0, m) and round(m) >= 100:
        t = np.linspace(0.0, t_end, int(round(m)) + 1)
    else:
        t = np.linspace(0.0, t_end, max(101, int(math.ceil(m)) + 1))
    if window is not None:
        for w in window:
            if np.min(np.abs(t - w)) > 1e-9 * max(1.0, t_end):
                t = np.sort(np.append(t, w))
    return t


def _rms(forcing) -> float:
    r"""Space-time RMS of :math:`\kappa_0`:
    :math:`\big(\tfrac1T\int_0^T\!\int_0^1\kappa_0^2\big)^{1/2}
    =\big(\sum_m(\|A_m\|^2+\|B_m\|^2)/2\big)^{1/2}` (1 for the paper's normalised cases,
    returned as exactly 1.0 within 1e-12)."""
    ms = 0.0
    for m in sorted({h.m for h in forcing.harmonics}):
        A = sum((h.A for h in forcing.harmonics if h.m == m), start=0.0 * forcing.harmonics[0].A)
        B = sum((h.B for h in forcing.harmonics if h.m == m), start=0.0 * forcing.harmonics[0].B)
        ms += 0.5 * (A.l2_norm() ** 2 + B.l2_norm() ** 2)
    sigma = math.sqrt(ms)
    if sigma == 0.0:
        raise InputError("the forcing is zero: the periodic orbit is trivial")
    return 1.0 if abs(sigma - 1.0) <= 1e-12 else sigma


#: Documented limits of one run (``allow_large=True`` / ``--allow-large`` lifts them):
#: fixed steps ``t_end/dt``, stored output samples, and the estimated peak memory.
MAX_STEPS = 10_000_000
MAX_SAMPLES = 1_000_000
MAX_MEMORY_BYTES = 2 * 1024**3
#: Measured memory of method_a's symbolic build and IDAS per segment (6 GB at N = 100 000)
#: and of one stored sample per segment (X, kappa, theta, z states: ~6 doubles).
BUILD_BYTES_PER_SEGMENT = 60_000
SAMPLE_BYTES_PER_SEGMENT = 48


def _check_cost(n: int, span: float, dt, samples: int, allow_large: bool) -> dict:
    r"""Estimate a run's cost before it starts and refuse it above the documented limits.

    Steps: :math:`t_{end}/\Delta t` (fixed-step runs; adaptive ones cannot be predicted);
    memory: ``BUILD_BYTES_PER_SEGMENT`` N + ``SAMPLE_BYTES_PER_SEGMENT`` N x samples.
    Raises a one-line :class:`InputError` saying what it would cost and how to insist.
    """
    steps = math.ceil(span / dt) if dt is not None else None
    memory = BUILD_BYTES_PER_SEGMENT * n + SAMPLE_BYTES_PER_SEGMENT * (n + 1) * samples
    est = {"estimated_steps": steps, "estimated_memory_bytes": memory, "samples": samples}
    if allow_large:
        return est
    over = []
    if steps is not None and steps > MAX_STEPS:
        over.append(f"{steps:.3g} fixed steps (limit {MAX_STEPS:.0e})")
    if samples > MAX_SAMPLES:
        over.append(f"{samples:.3g} output samples (limit {MAX_SAMPLES:.0e})")
    _refuse(over, memory)
    return est


def _refuse(over: list, memory: float, what: str = "") -> None:
    """Raise the one-line refusal for the limits exceeded (``over``, plus the memory limit)."""
    if memory > MAX_MEMORY_BYTES:
        over = over + [f"~{memory / 1024**3:.3g} GiB of memory{what} (limit "
                       f"{MAX_MEMORY_BYTES / 1024**3:.0f} GiB)"]
    if over:
        raise InputError("this run would take " + " and ".join(over) +
                         "; pass allow_large=True (CLI: --allow-large) if you mean it")


#: Memory model of the collocation solves (:func:`periodic_orbit`, :func:`optimal_forcing`):
#: ``COLLOC_BASE + COLLOC_PER_N2`` N^2 ``+ COLLOC_PER_BLOCK`` K nb^2 bytes, nb the unknowns of
#: one interval (:meth:`PeriodicCollocation.block_size`; the Chebyshev blocks are dense, so
#: the Jacobian, its sparse LU and the pointwise blocks grow like K nb^2); IPOPT's KKT
#: system of order 2 nw costs ``IPOPT_FACTOR`` times that, the optimisation's exact Hessian
#: ``OPTIMIZE_FACTOR`` times.  Fitted to the measured peak resident memory (case 6, Radau
#: d = 3; the interpreter's 70 MB included) of Newton 104, 154, 195, 326, 512, 847 MB at
#: (N, K) = (16, 16), (32, 16), (32, 32), (48, 32), (64, 32), (64, 64) -- the model gives
#: 120, 158, 233, 414, 622, 1041 MB: 0-27 % above -- IPOPT 235, 573 MB at (32, 32),
#: (48, 48) (model 291, 644), optimal_forcing (k_max 6, exact Hessian) 141, 399, 725 MB at
#: (16, 16), (32, 32), (48, 32) (model 240, 466, 791).
COLLOC_BASE = 100e6
COLLOC_PER_N2 = 25e3
COLLOC_PER_BLOCK = 64.0
IPOPT_FACTOR = 1.25
OPTIMIZE_FACTOR = 2.0


def collocation_cost(n: int, intervals: int, degree: int = 3, *, solver: str = "newton",
                     optimize: bool = False, allow_large: bool = False) -> dict:
    r"""Estimate the size of a collocation solve before anything is built, and refuse it above
    the documented memory limit (``MAX_MEMORY_BYTES``).

    Unknowns :math:`n_w=K\,n_b`, :math:`n_b=n_x+d(n_x+n_z)`
    (:meth:`PeriodicFilamentProblem.state_sizes`); memory
    :math:`(B+c_2N^2+c_bKn_b^2)\,f` with ``COLLOC_*`` and f = 1 (Newton), ``IPOPT_FACTOR``
    (IPOPT) or ``OPTIMIZE_FACTOR`` (:func:`optimal_forcing`).  Raises a one-line
    :class:`InputError` saying what it would cost and how to insist (``allow_large``).

    Returns
    -------
    dict
        ``n_unknowns``, ``estimated_memory_bytes``.
    """
    nx, nz = PeriodicFilamentProblem.state_sizes(n)
    nb = PeriodicCollocation.block_size(nx, nz, degree)
    factor = OPTIMIZE_FACTOR if optimize else (IPOPT_FACTOR if solver == "ipopt" else 1.0)
    memory = factor * (COLLOC_BASE + COLLOC_PER_N2 * n * n + COLLOC_PER_BLOCK * intervals * nb * nb)
    est = {"n_unknowns": nb * intervals, "estimated_memory_bytes": memory}
    if not allow_large:
        _refuse([], memory, f" for N = {n}, K = {intervals}, d = {degree} ({nb * intervals} "
                            "unknowns)")
    return est


def _window(window, t_end: float):
    T1 = finite_float(window[0], "window start")
    T2 = finite_float(window[1], "window end")
    if not (0.0 <= T1 < T2 <= t_end * (1 + 1e-12)):
        raise InputError(f"window ({T1:g}, {T2:g}) must satisfy 0 <= T1 < T2 <= t_end={t_end:g}")
    return (T1, T2)


# --------------------------------------------------------------------------------------------
# linear theory
# --------------------------------------------------------------------------------------------
@interruptible()     # Ctrl-C: KeyboardInterrupt, never a failed result
@limited_blas()      # RFTBENCH_BLAS_THREADS (default 1: rftbench._blas)
def linear_theory(problem, k_max: int = 12, *, amplitude=None, gamma=None,
                  omega=None) -> LinearTheoryResult:
    r"""Linear theory of the problem's forcing (Sec. 3, Thm. ``thm:swimming``).

    ``mean_speed``/``work`` are the printed modal sums (eqs. ``swim_speed2``, ``work``)
    truncated at ``k_max`` eigenmodes; ``mean_speed_converged``/``work_converged`` the direct
    Chebyshev solve of the linear periodic problem (eq. ``theta_eqn2_2``), to which the sums
    converge like :math:`k_{max}^{-2}`; ``truncation_error`` their difference.  The speed is
    :math:`O(\varepsilon^2)`: ``amplitude`` scales it quadratically.
    """
    p = _problem(problem, amplitude, gamma, omega)
    k_max = _int(k_max, "k_max", 1)
    if k_max > K_MAX_SUPPORTED:
        raise InputError(f"k_max must be <= {K_MAX_SUPPORTED}, got {k_max}")
    t0 = time.perf_counter()
    vals = linear_summary(p.forcing, p.params, k_max)
    vals.update(case=p.name, gamma=p.gamma, omega=p.omega, wall_time_s=time.perf_counter() - t0)
    return _result(LinearTheoryResult, Status.SUCCESS, "closed form and direct solve", None,
                   p, vals)


# --------------------------------------------------------------------------------------------
# time stepping
# --------------------------------------------------------------------------------------------
@interruptible()     # Ctrl-C: KeyboardInterrupt, never a failed result
@limited_blas()      # RFTBENCH_BLAS_THREADS (default 1: rftbench._blas)
def simulate(problem, method="method_a", n: int = 100, *, t_end=None, window=None, rtol=None,
             dt=None, samples_per_period: int = 50, amplitude=None, gamma=None, omega=None,
             trajectory: bool = False, progress: bool = False,
             allow_large: bool = False, compose_after=None,
             compose_tol: float = COMPOSE_TOL) -> SimulationResult:
    r"""Time-step the problem from its initial shape with one formulation.

    Parameters
    ----------
    problem : Problem, str
        A :class:`Problem`, a case name or a ``*.toml`` problem file.
    method : str or Formulation subclass
        Registered name (:func:`methods`) or a class, like ``scipy.integrate.solve_ivp``.
    n : int
        Segments :math:`N` (>= the method's ``min_n``).
    t_end : float, optional
        Default: the problem's (:attr:`Problem.default_t_end`).
    window : (float, float), optional
        Averaging window; default :meth:`Problem.default_window`.
    rtol, dt : float, optional
        Tolerance (adaptive run) or fixed step (fixed-step run), not both (a method with both
        modes, ``method_a``, runs adaptively with ``rtol`` and with fixed steps with ``dt``);
        see :meth:`Formulation.solve`.
    samples_per_period : int
        Output sampling (:func:`output_times`; >= 4).
    amplitude, gamma, omega : float, optional
        Overrides (:meth:`Problem.load`).
    trajectory : bool
        Keep the arrays ``t, X, kappa, s_kappa`` (+ ``theta``, ``tension``) in ``arrays``.
    allow_large : bool
        Run even above the documented limits (:data:`MAX_STEPS` fixed steps,
        :data:`MAX_SAMPLES` output samples, :data:`MAX_MEMORY_BYTES` estimated memory),
        which otherwise raise :class:`InputError` before anything runs.
    compose_after : int, optional
        Integrate only the first ``compose_after`` (>= 2) forcing periods and compose the rest
        of the run from the last one's rigid motion (:mod:`rftbench.composition`), if the shape
        one period apart agrees there to ``compose_tol`` (max node distance); otherwise the
        whole span is integrated (``composition``: why).  Exact to round-off for a fixed-step
        run whose step divides the period; a tolerance-driven run's per-period motion varies at
        its tolerance.
    compose_tol : float
        Largest shape residual at which the run is composed (default :data:`COMPOSE_TOL`).

    Returns
    -------
    SimulationResult
        ``mean_speed`` (:func:`rftbench.diagnostics.mean_speed` over the window: centroid
        displacement per unit time along the mean orientation of the body; also under the
        name ``mean_speed_body``, the name :func:`periodic_orbit` gives the same quantity),
        ``mean_speed_per_period`` (times the period),
        ``speed_magnitude``, ``displacement_window`` (:math:`x_0(T_2)-x_0(T_1)`, Table
        ``tab:comparison``), ``predicted_displacement_window`` (:math:`\int U`, eq.
        ``swim_speed1``), final-time ``x0_final``, ``end_to_end_final``,
        ``elastic_energy_final``, ``centroid_displacement_final``, ``inextensibility_error_max``,
        ``wall_time_s``, the work counters, ``space_order``/``time_order``.  Quantities that
        cannot be evaluated (a window not reached before a failure) are ``None``.  With
        ``compose_after``: ``composition`` (``"composed"``, or why not), ``periods_integrated``,
        ``composition_residual``, ``rotation_per_period``; the counters and ``wall_time_s``
        are those of the integrated periods; where the whole span was integrated after all,
        the counters are that run's and ``wall_time_s`` is that of both runs.
    """
    p = _problem(problem, amplitude, gamma, omega)
    cls = formulation_class(method)
    n = _int(n, "N", 1)
    spp = _int(samples_per_period, "samples_per_period", 4)
    T = p.default_t_end if t_end is None else finite_float(t_end, "t_end")
    if not T > 0:
        raise InputError(f"t_end must be > 0, got {T:g}")
    window = _window(window, T) if window is not None else p.default_window(T)
    if rtol is not None and dt is not None:
        raise InputError("give rtol (an adaptive run) or dt (a fixed-step run), not both")
    formulation = cls(n, p.params, p.forcing)        # InputError for N < min_n
    if dt is not None and finite_float(dt, "dt") <= 0:
        raise InputError(f"dt must be > 0, got {dt}")
    m = T / (p.period / spp)
    _check_cost(n, T, dt, int(min(m, 1e15)) + 1, allow_large)    # before allocating anything
    t_eval = output_times(T, p.period, spp, window)
    steps = {"rtol": rtol, "dt": dt, "progress": progress}
    compose_tol = finite_float(compose_tol, "compose_tol")      # checked with or without
    if not compose_tol > 0:                                      # compose_after
        raise InputError(f"compose_tol must be > 0, got {compose_tol:g}")
    if compose_after is None:
        traj = formulation.solve(p.shape, (0.0, T), t_eval=t_eval, **steps)
        comp = {}
    else:
        traj, comp = _solve_composed(formulation, p, T, t_eval, _int(compose_after,
                                     "compose_after", 2), compose_tol, steps)
    ok = traj.t.size > 0
    vals = {"case": p.name, "method": cls.name, "n": n, "t_end": T, "gamma": p.gamma,
            "omega": p.omega, "window": list(window) if window else None,
            "rtol": traj.options.get("rtol"), "dt": traj.options.get("dt"),
            "space_order": cls.space_order, "time_order": cls.time_order,
            "n_samples": int(traj.t.size), "t_reached": float(traj.t[-1]) if ok else None,
            "x0_final": traj.X[-1, 0, :].tolist() if ok else None,
            "end_to_end_final": float(dg.end_to_end(traj)[-1]) if ok else None,
            "elastic_energy_final": float(dg.elastic_energy(traj)[-1]) if ok else None,
            "centroid_displacement_final": dg.centroid_displacement(traj)[-1].tolist() if ok else None,
            "inextensibility_error_max": dg.inextensibility_error(traj) if ok else None}
    reached = ok and window is not None and traj.t[-1] >= window[1] - 1e-9 * max(1.0, T)
    ms = dg.mean_speed(traj, window) if reached else {}
    vals.update(mean_speed=ms.get("mean_speed"), mean_speed_body=ms.get("mean_speed"),
                mean_orientation=ms.get("mean_orientation"), speed_magnitude=ms.get("speed_magnitude"),
                mean_speed_per_period=ms["mean_speed"] * p.period if ms else None,
                displacement_window=dg.observed_displacement(traj, window) if reached else None,
                predicted_displacement_window=dg.predicted_displacement(traj, window) if reached else None,
                wall_time_s=traj.wall_time_s)
    vals.update(traj.counters.as_dict())
    vals.update(comp)
    arrays = None
    if trajectory:
        arrays = {"t": traj.t, "X": traj.X, "kappa": traj.raw.kappa, "s_kappa": traj.raw.s_kappa}
        for key in ("theta", "tension", "s_tension"):
            val = getattr(traj.raw, key)
            if val is not None:
                arrays[key] = np.asarray(val)
    status = Status.SUCCESS if traj.success else Status.FAILED
    return _result(SimulationResult, status, traj.message, traj.status, p, vals, arrays)


def _solve_composed(formulation, p, T, t_eval, m, tol, steps):
    """:func:`simulate`'s run with ``compose_after = m``: (trajectory, composition record)."""
    P = p.period
    info = {"compose_after": m, "compose_tol": tol, "periods_integrated": T / P,
            "composition_residual": None, "rotation_per_period": None}
    if T <= m * P * (1 + 1e-9):
        return (formulation.solve(p.shape, (0.0, T), t_eval=t_eval, **steps),
                dict(info, composition=f"not needed: t_end = {T:g} is within {m} periods"))
    t_int, src, j = composed_times(t_eval, P, m)
    part = formulation.solve(p.shape, (0.0, m * P), t_eval=t_int, **steps)
    info["periods_integrated"] = m
    if not part.success:
        return part, dict(info, composition="failed within the integrated periods")
    ia, ib = (int(np.argmin(np.abs(t_int - k * P))) for k in (m - 1, m))
    phi, shift, res = rigid_fit(part.X[ia], part.X[ib])
    info.update(composition_residual=res, rotation_per_period=phi)
    if res <= tol:
        raw = compose_samples(part.raw, t_eval, src, j, phi, shift)
        # the later samples are rigid copies: their stretch is their source's, measured here
        # without the copies' rotation round-off
        return (replace(part, raw=raw, options=dict(part.options, t_span=(0.0, T))),
                dict(info, composition="composed",
                     inextensibility_error_max=dg.inextensibility_error(part)))
    full = formulation.solve(p.shape, (0.0, T), t_eval=t_eval, **steps)
    full.wall_time_s += part.wall_time_s
    return full, dict(info, periods_integrated=T / P, composition=(
        f"integrated in full: the shape residual over period {m}, {res:.2e}, exceeds "
        f"compose_tol = {tol:g}"))


# --------------------------------------------------------------------------------------------
# periodic orbit
# --------------------------------------------------------------------------------------------
@interruptible()     # Ctrl-C: KeyboardInterrupt, never a failed result
@limited_blas()      # RFTBENCH_BLAS_THREADS (default 1: rftbench._blas)
def periodic_orbit(problem, n: int = 32, intervals: int = 32, degree: int = 3, *,
                   scheme: str = "radau", solver: str = "newton", max_iter: int = 50,
                   amplitude=None, gamma=None, omega=None, floquet: bool = False,
                   floquet_substeps: int = 8, decay_rate: bool = False, orbit: bool = False,
                   progress=None, allow_large: bool = False) -> PeriodicOrbitResult:
    r"""The T-periodic orbit of the forced filament by collocation in time (Thm. ``thm:periodic``).

    Chebyshev collocation with ``n`` intervals in arclength, ``intervals`` x ``degree``
    (Radau or Legendre) collocation in time, solved by Newton (default; measured faster on the
    square system) or IPOPT (:mod:`rftbench.collocation`).  Outputs (see
    :meth:`PeriodicCollocation.outputs`): ``mean_speed`` (along the tangent at
    :math:`s=0,t=0`, the direction of Thm. ``thm:swimming``), ``mean_speed_body`` (along the
    mean orientation: compare it with :func:`simulate`'s ``mean_speed``), ``speed_magnitude``,
    ``displacement_per_period``, ``rotation_per_period``, ``work_per_period``,
    ``mean_swim_speed1``, ``iterations``, ``constraint_violation``, ``wall_time_s`` (solve) and
    ``total_time_s`` (with the symbolic build).  ``floquet``: the leading Floquet exponent of
    the shape's period map (eq. ``per_conv``; continuous by commutator-free Magnus with
    ``floquet_substeps`` steps per interval, and discrete), compared with :math:`-\lambda_1`.
    ``decay_rate``: the spectral abscissa of the linearised operator along the orbit.
    Sizes above the documented memory limit (:func:`collocation_cost`, ~2 GiB: e.g. N = K =
    96) are refused before anything is built unless ``allow_large``.
    """
    p = _problem(problem, amplitude, gamma, omega)
    n = _int(n, "n", 8)
    intervals = _int(intervals, "intervals", 2)
    degree = _int(degree, "degree", 1)
    max_iter = _int(max_iter, "max_iter", 1)
    floquet_substeps = _int(floquet_substeps, "floquet_substeps", 1)
    if scheme not in SCHEMES:
        raise InputError(f"scheme must be one of {', '.join(SCHEMES)}, got {scheme!r}")
    if solver not in SOLVERS:
        raise InputError(f"solver must be one of {', '.join(SOLVERS)}, got {solver!r}")
    collocation_cost(n, intervals, degree, solver=solver, allow_large=allow_large)
    if p.forcing.m_max == 0:
        raise InputError(f"problem {p.name!r} has zero forcing: its periodic orbit is trivial")
    if "case" in p.source and p.window is None:
        raise InputError(f"case {p.name!r} is a transient test (no periodic forcing window)")
    # The solver works with a unit-RMS forcing times an amplitude: its acceptance threshold
    # and its continuation are relative to that amplitude (PeriodicCollocation.solve).
    sigma = _rms(p.forcing)
    unit = p.forcing if sigma == 1.0 else p.forcing.scaled(1.0 / sigma)
    t_start = time.perf_counter()
    method = collocation_method(intervals, degree, scheme)
    with quiet_c_output():        # MUMPS prints a banner when its instance is destroyed
        # built once per discretisation; the forcing, gamma and omega are data (a sweep over
        # amplitudes, forcings, gamma or omega does not rebuild it)
        pc = cached_transcription(unit, p.params, n, method)
        sol = pc.solve(solver, amplitude=sigma, max_iter=max_iter, progress=progress)
        n_unknowns = pc.nw
        rates = pc.decay_rates(sol.w, sigma) if decay_rate else None
        fl = (period_map_exponents(pc, sol.w, sigma, substeps=floquet_substeps, n_exponents=1)
              if floquet else None)
        del pc
    vals = {"case": p.name, "n": n, "intervals": intervals, "degree": degree, "scheme": scheme,
            "solver": solver, "gamma": p.gamma, "omega": p.omega, "forcing_rms": sigma,
            "iterations": sol.iterations, "constraint_violation": sol.constraint_violation,
            "tolerance": sol.tolerance, "wall_time_s": sol.wall_time_s,
            "total_time_s": time.perf_counter() - t_start, "n_unknowns": n_unknowns}
    vals.update(sol.outputs)
    if rates is not None:
        vals.update(decay_rate_mean=rates["mean"], decay_rate_min=rates["min"],
                    decay_rate_max=rates["max"], lambda_1=float(eigenvalues(1)[0]))
    if fl is not None:
        vals.update({k: fl[k] for k in ("floquet_exponent", "floquet_exponent_discrete",
                                        "floquet_log10_multiplier", "minus_lambda_1")})
        vals["floquet_substeps"] = fl["substeps"]
    vals["continuation"] = sol.continuation
    arrays = {k: np.asarray(v) for k, v in sol.orbit.items()} if orbit else None
    msg = ("converged" if sol.converged else
           f"not converged: {sol.return_status}, scaled violation {sol.constraint_violation:.3g}"
           f" > {sol.tolerance:.3g}")
    return _result(PeriodicOrbitResult, sol.status, msg, sol.return_status, p, vals, arrays)


# --------------------------------------------------------------------------------------------
# nonlinear optimal forcing
# --------------------------------------------------------------------------------------------
def linear_optimum(m_max: int = 1, k_max: int = 12, *, work_constraint: bool = True,
                   norm_constraint: bool = True, work: float = 1.0, starts: int = 20,
                   seed: int = 0, gamma: float = 1.0,
                   omega: float = 2 * math.pi) -> LinearOptimumResult:
    r"""The paper's linear optimal forcing, eqs. ``optimization`` (work only),
    ``optimization2`` (work and norms; with ``m_max=1, k_max=12, work=1`` the printed problem,
    which is infeasible) and the norm-only variant, by IPOPT from ``starts`` seeded random
    starts (:func:`rftbench.linear.optimize.solve_linear_optimum`), with closed-form checks.
    ``status`` is ``success`` for IPOPT's ``Solve_Succeeded`` at a feasible point,
    ``acceptable`` for ``Solved_To_Acceptable_Level``, else ``failed``."""
    k_max = _int(k_max, "k_max", 1)
    if k_max > K_MAX_SUPPORTED:
        raise InputError(f"k_max must be <= {K_MAX_SUPPORTED}, got {k_max}")
    if not (work_constraint or norm_constraint):
        raise InputError("without the work and the norm constraint min U is unbounded")
    for nm, v in (("gamma", gamma), ("omega", omega), ("work", work)):
        finite_float(v, nm)
    res = solve_linear_optimum(_int(m_max, "m_max", 1), k_max, work_constraint=work_constraint,
                               norm_constraint=norm_constraint, work=work,
                               starts=_int(starts, "starts", 1), seed=_int(seed, "seed", 0),
                               gamma=gamma, omega=omega)
    vals = res.as_dict()
    word = {"Solve_Succeeded": Status.SUCCESS, "Solved_To_Acceptable_Level": Status.ACCEPTABLE}
    solver = vals.pop("status")
    status = word.get(solver, Status.FAILED) if vals["feasible"] else Status.FAILED
    vals.update(gamma=gamma, omega=omega)
    msg = vals.get("infeasibility") or ("feasible optimum" if vals["feasible"] else "infeasible")
    shown = Problem(eigenmode_forcing(np.atleast_2d(vals["a"]), np.atleast_2d(vals["b"]), omega),
                    gamma=gamma, name="linear optimum",
                    source={"linear_optimum": {"m_max": m_max, "k_max": k_max}})
    return _result(LinearOptimumResult, status, msg, solver, shown, vals)


def _continuation_steps(target: float, first: float, ratio: float) -> list[float]:
    """``[first, first ratio, first ratio^2, ..., target]`` (``[target]`` if ``target <= first``)."""
    if target <= first:
        return [target]
    out = [first]
    while out[-1] * ratio < target * (1 - 1e-12):
        out.append(out[-1] * ratio)
    return out + [target]


#: Default tolerance of the time-stepper verification of an optimum (relative to its speed).
VERIFY_RTOL = 1e-3
#: IDA ``rtol`` of the verification runs.  Measured (work-only optimum, k_max = 6, A = 1,
#: N = K = 32, method_a at N = 128 ... 1024): with 1e-9 the successive differences of the
#: speed were 7.4e-7, 2.0e-7, 1.8e-8 (time-integration noise at the 1e-8 level, 0.5 % of the
#: nonlinear departure 4.1e-6); with 1e-11 7.36e-7, 1.81e-7, 4.54e-8 (ratios 4.06, 3.99: clean
#: second order) and the Richardson value of 512/1024 is 3.9e-10 from the optimum.
VERIFY_TIME_RTOL = 1e-11
#: Averaging window of the verification runs, in periods: :math:`[T, 2T]` from a straight
#: fibre (the transient decays like :math:`e^{-\lambda_1t}`, :math:`\lambda_1\approx500`:
#: :math:`e^{-500}` after one period).  Formerly :math:`[2, 4]` in time units (two periods
#: at :math:`\omega=2\pi`, and an ``InputError`` after the whole optimisation for an
#: :math:`\omega` with :math:`2/T` not an integer).  Measured on the N = K = 16, k_max = 6,
#: A = 1 optimum (CPU, method_a at N = 128 and 64, IDA rtol 1e-11): 1.68 s -> 0.67 s; the
#: N = 128 speed moves by 1.9e-8 relative, the Richardson value's difference from the optimum
#: 4.65699e-4 -> 4.65725e-4 (``verify_rtol`` 1e-3).
VERIFY_WINDOW_PERIODS = (1, 2)


def _verdict(row: dict, rtol: float) -> None:
    r"""Set ``row['verification']`` (``agrees``/``disagrees``/``not run``) and
    ``row['verify_rtol']`` from :math:`|U_{ts}-\bar U|/|\bar U|` (``verified_relative_difference``);
    a disagreeing step becomes ``failed`` (its ``solver_status`` says why)."""
    rd = row.get("verified_relative_difference")
    row["verify_rtol"] = rtol
    if rd is None:
        row["verification"] = "not run"
        return
    if rd <= rtol:
        row["verification"] = "agrees"
        return
    row["verification"] = "disagrees"
    row["status"] = Status.FAILED.value
    row["solver_status"] = (f"{row['solver_status']}; rejected: time-stepper differs by {rd:.2g} "
                            f"relative > verify_rtol {rtol:g}")


def _optimum_status(converged: bool, steps: list, verify: bool, rtol: float) -> tuple:
    """``(Status, message)`` of a continuation (:func:`optimal_forcing`): an optimum only if
    IPOPT converged at every step and every verified step agrees with the time-stepper."""
    bad = [r for r in steps if r.get("verification") == "disagrees"]
    if bad:
        r = bad[0]
        return Status.FAILED, (
            f"not an optimum of the model: at A = {r['amplitude']:.4g} the time-stepper speed "
            f"{r['verified_mean_speed_extrapolated']:.6g} differs from the optimiser's "
            f"{r['mean_speed']:.6g} by {r['verified_relative_difference']:.2g} relative "
            f"(> verify_rtol {rtol:g}): the collocation grid does not resolve the optimum; refine "
            f"n and intervals")
    last = steps[-1]
    if not converged:
        return Status.FAILED, (f"continuation failed at A = {last['amplitude']:.4g}: "
                               f"{last['return_status']}")
    if not verify or any(r.get("verification") != "agrees" for r in steps):
        return Status.ACCEPTABLE, ("every continuation step converged, not verified by a "
                                   "time-stepper (verify=False)" if not verify else
                                   "every continuation step converged; some not verified")
    if all(Status.of(r["status"]) is Status.SUCCESS for r in steps):
        return Status.SUCCESS, (f"every continuation step converged and agrees with the "
                                f"time-stepper within verify_rtol {rtol:g}")
    return Status.ACCEPTABLE, ("every continuation step converged (some at IPOPT's acceptable "
                               f"level) and agrees with the time-stepper within {rtol:g}")


@interruptible()     # Ctrl-C: KeyboardInterrupt, never a failed result
@limited_blas()      # RFTBENCH_BLAS_THREADS (default 1: rftbench._blas)
def optimal_forcing(n: int = 16, intervals: int = 16, k_max: int = 6, *, amplitude=None,
                    work=None, norm_constraint: bool = True, degree: int = 3,
                    gamma: float = 1.0, omega: float = 2 * math.pi, first: float | None = None,
                    ratio: float = 2.0, max_iter: int = 300, verify: bool = True,
                    verify_n: int = 128, verify_rtol: float = VERIFY_RTOL, progress=None,
                    allow_large: bool = False, m_max: int = 1,
                    solver: str = "auto") -> OptimalForcingResult:
    r"""The nonlinear optimal stroke: maximise the periodic orbit's leftward mean speed.

    Over :math:`\kappa_0=\sum_{m\le m_{max}}\sum_{k\le k_{max}}(a_{m,k}\cos m\omega t-b_{m,k}
    \sin m\omega t)\psi_k(s)` (eq. ``optimization``; ``m_max = 1`` by default: ``a``, ``b`` of
    shape ``(k_max,)``, else ``(m_max, k_max)`` with ``harmonic_share`` per step),
    subject to :math:`\sum a^2=\sum b^2=A^2` (sums over all harmonics; ``norm_constraint``, analogue of eq.
    ``optimization2``) and/or the nonlinear mean power :math:`W=W^*` (``work``: the work per
    unit time of eq. ``work``, the work per period over T; without
    the norm constraint the analogue of eq. ``optimization``), on the collocation NLP
    (:func:`rftbench.optimize.solve_nonlinear_optimum`; ``solver``: ``'auto'``, the default,
    is Newton on the KKT conditions reduced to the coefficients with IPOPT on the full NLP for
    a step where it fails; ``'reduced'``, ``'ipopt'``: one of them only), continued in the amplitude from the
    linear optimum (``first``, ``first*ratio``, ..., target; ``first=None``, the default: one step
    straight to the target, the sequence from 0.25 only if that step fails — ``amplitudes=
    'adaptive'`` of :func:`~rftbench.optimize.solve_nonlinear_optimum`).  With ``verify`` every converged
    step is re-simulated from a straight fibre by ``method_a`` at ``verify_n`` and
    ``verify_n/2`` segments, averaged over the periods ``VERIFY_WINDOW_PERIODS`` (the second)
    and Richardson-extrapolated with its declared space order
    (``verified_*``; ``verified_relative_difference`` against the optimum).

    ``status`` (:func:`_optimum_status`) is ``success`` only when every continuation step is
    ``success`` (``Newton_KKT_Converged`` at a minimum, or IPOPT's ``Solve_Succeeded``, with
    the constraints met) *and* its time-stepper
    verification agrees, :math:`|U_{ts}-\bar U|\le` ``verify_rtol`` :math:`|\bar U|`;
    ``acceptable`` when some step stopped at IPOPT's acceptable level or nothing was verified
    (``verify=False``); ``failed`` when a step failed *or its verification disagrees* (then
    the discrete optimum is not the model's: measured at N = K = 16, work only, W = 4.1e-4,
    A = 1, the optimiser's speed was 7.7 % off the time-stepper's; at that grid the collocation
    speed of the linear optimum's forcing is 4.6 % off N = K = 32's: the NLP exploits an
    under-resolved grid).
    Numbers are kept, never labelled optimal.  Sizes above
    the documented memory limit (:func:`collocation_cost`, ~2 GiB with the exact Hessian) are
    refused before anything is built unless ``allow_large``.
    """
    for nm, v in (("gamma", gamma), ("omega", omega)):
        finite_float(v, nm)
    if norm_constraint and amplitude is None:
        amplitude = 1.0
    if not norm_constraint and amplitude is not None:
        raise InputError("without the norm constraint the work fixes the amplitude: give no amplitude")
    if not norm_constraint and work is None:
        raise InputError("give a work target (--work) or keep the norm constraint")
    verify_n = _int(verify_n, "verify_n", 16)
    m_max = _int(m_max, "m_max", 1)
    verify_rtol = finite_float(verify_rtol, "verify_rtol")
    if not verify_rtol > 0:
        raise InputError(f"verify_rtol must be > 0, got {verify_rtol!r}")
    sizes = (n, intervals, degree)
    if all(isinstance(v, (int, float, np.integer)) and not isinstance(v, bool) and math.isfinite(v)
           and v == int(v) and v >= 1 for v in sizes):        # else the solver's one-line error
        collocation_cost(*map(int, sizes), optimize=True, allow_large=allow_large)
        if isinstance(k_max, (int, np.integer)) and not isinstance(k_max, bool) and k_max >= 1:
            check_time_resolution(int(intervals), m_max, int(k_max), int(degree), "radau", omega)
    lin = linear_start(k_max, amplitude, work, norm_constraint, gamma, omega, m_max)
    c_lin = np.concatenate([lin["a"], lin["b"]])
    with quiet_c_output():
        res = solve_nonlinear_optimum(n=n, intervals=intervals, k_max=k_max, degree=degree,
                                      amplitude=amplitude, work=work,
                                      norm_constraint=norm_constraint, max_iter=max_iter,
                                      gamma=gamma, omega=omega, progress=progress, solver=solver,
                                      m_max=m_max,
                                      amplitudes="adaptive" if first is None else
                                      _continuation_steps(lin["amplitude"], first, ratio))
    order = get_formulation("method_a").space_order
    window = tuple(k * 2 * math.pi / omega for k in VERIFY_WINDOW_PERIODS)
    steps = []
    for s in res.steps:
        c = np.concatenate([np.ravel(s["a"]), np.ravel(s["b"])])
        cl = c_lin * (s["amplitude"] / lin["amplitude"])
        nn = np.linalg.norm(c) * np.linalg.norm(cl)
        row = {k: s[k] for k in ("amplitude", "status", "return_status", "iterations",
                                 "constraint_violation", "collocation_violation", "mean_speed",
                                 "work_per_period", "mean_power", "linear_speed_of_coefficients",
                                 "nonlinear_speed_of_linear_optimum",
                                 "nonlinear_work_of_linear_optimum", "delta_coefficients",
                                 "delta_modulo_time_shift", "a", "b", "harmonic_share",
                                 "wall_time_s", "solver")}
        row.update({k: s.get(k) for k in ("phase_gauge_return_status", "phase_gauge_iterations",
                                          "polish_iterations", "shift_to_gauge", "kkt_error",
                                          "min_reduced_eigenvalue", "inertia_corrections",
                                          "reduced_attempt")})
        row.update(status=Status.of(s["status"]).value, solver_status=s["return_status"],
                   linear_mean_speed=s["linear_optimum_speed"], linear_work=s["linear_optimum_work"],
                   coefficient_overlap=float(c @ cl / nn),   # |J c - cl|^2 = |c|^2 + |cl|^2 - 2 J c.cl
                   coefficient_overlap_modulo_shift=float(
                       (c @ c + cl @ cl - s["delta_modulo_time_shift"] ** 2) / (2 * nn)),
                   verified_mean_speed=None, verified_mean_speed_coarse=None,
                   verified_mean_speed_extrapolated=None, verified_relative_difference=None)
        if verify and Status.of(s["status"]).ok:
            if progress:
                progress(f"verifying A = {s['amplitude']:g} with method_a at N = {verify_n}, "
                         f"{verify_n // 2} ...")
            fine = verify_by_time_stepping(s["a"], s["b"], n=verify_n, gamma=gamma, omega=omega,
                                           rtol=VERIFY_TIME_RTOL, window=window)
            coarse = verify_by_time_stepping(s["a"], s["b"], n=verify_n // 2, gamma=gamma,
                                             omega=omega, rtol=VERIFY_TIME_RTOL, window=window)
            row.update(verified_mean_speed=fine["mean_speed"],
                       verified_mean_speed_coarse=coarse["mean_speed"],
                       verify_status=Status.of(fine["status"]).value, verify_n=verify_n,
                       verify_window=list(window),
                       verify_wall_time_s=fine["wall_time_s"] + coarse["wall_time_s"])
            if fine["mean_speed"] is not None and coarse["mean_speed"] is not None:
                ve = dg.richardson(coarse["mean_speed"], fine["mean_speed"], order)
                row.update(verified_mean_speed_extrapolated=ve,
                           verified_relative_difference=abs(ve - s["mean_speed"]) / abs(s["mean_speed"]),
                           verified_error_estimate=abs(ve - fine["mean_speed"]) / abs(s["mean_speed"]))
            _verdict(row, verify_rtol)
        steps.append(row)
    last = steps[-1]
    # per harmonic (rows m = 1..m_max) as the optimum's a, b; m_max = 1: (k_max,) as before
    lin_a, lin_b = ((lin["a"], lin["b"]) if m_max == 1 else
                    (lin["a"].reshape(m_max, -1), lin["b"].reshape(m_max, -1)))
    status, msg = _optimum_status(res.converged, steps, verify, verify_rtol)
    vals = {k: last[k] for k in last if k not in ("status", "amplitude", "wall_time_s",
                                                   "solver_status")}
    vals.update(iterations=res.iterations, amplitude=res.amplitude, n=n, intervals=intervals,
                degree=degree, k_max=k_max, m_max=m_max, gamma=gamma, omega=omega,
                norm_constraint=norm_constraint, work_target=work, linear_a=lin_a,
                linear_b=lin_b, linear_speed_unit=lin["U_unit"], linear_source=lin["source"],
                linear_optimum_speed=res.steps[-1]["linear_optimum_speed"], steps=steps,
                wall_time_s=res.wall_time_s,
                verify_wall_time_s=sum(r.get("verify_wall_time_s", 0.0) for r in steps),
                verify_rtol=verify_rtol if verify else None)
    arrays = {"amplitudes": np.array([r["amplitude"] for r in steps]),
              "a": np.array([r["a"] for r in steps]), "b": np.array([r["b"] for r in steps]),
              "linear_a": lin_a, "linear_b": lin_b}
    shown = Problem(eigenmode_forcing(np.atleast_2d(last["a"]), np.atleast_2d(last["b"]), omega),
                    gamma=gamma, name="nonlinear optimum",
                    source={"optimal_forcing": {"n": n, "intervals": intervals, "k_max": k_max,
                                                "m_max": m_max}})
    return _result(OptimalForcingResult, status, msg, last["return_status"], shown, vals, arrays)
