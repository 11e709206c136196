r"""Runner registry: command name -> callable(params) -> (result_dict, arrays_or_None).

A *runner* turns one parameter point of a sweep into a result.  It is declared with the
parameters it accepts (:class:`Param`: kind, default, bounds), so a sweep spec is validated
before anything runs, and a parameter point has one canonical form (defaults filled in, values
coerced to the declared kind) from which the store key is hashed.

Contract of a runner callable (``func(params) -> (result, arrays)``):

1. ``params`` is the canonical dict (every declared parameter present, coerced).
2. ``result`` is a dict of JSON-able values (numpy scalars/arrays are converted).  An optional
   ``status`` (a :class:`rftbench._util.Status` word or 0 / non-zero; missing means
   ``success``), an optional ``message`` and work counters (a ``counters``/``stats`` dict, or top-level
   ``iterations``, ``nfev``, ``steps``...) are interpreted by the sweep; every other key is
   stored as it is.
3. ``arrays`` is ``None`` or a dict ``name -> ndarray`` (stored in an ``.npz`` beside the
   record).
4. An exception is a failed point (status ``error``), not a crash of the sweep.
5. Runners run in worker processes: build heavy objects (CasADi functions) inside the call.

Built-in runners
----------------
``linear``, ``simulate``, ``periodic``, ``optimize`` call the public API
(:func:`rftbench.api.linear_theory`, :func:`~rftbench.api.simulate`,
:func:`~rftbench.api.periodic_orbit`, :func:`~rftbench.api.optimal_forcing`) and store
``result.to_dict()`` and its arrays.  The first three take a problem: ``case`` (a case name
or a problem file ``*.toml``), ``amplitude``, ``gamma``, ``omega``, and -- for a problem file --
any ``constants.NAME`` of its ``[constants]`` table (so a sweep can vary an expression's
coefficient).  Defaults are the CLI's.
``_selftest``
    Deterministic numbers from its parameters, optional real CPU work, sleep, and requested
    failures (``mode``): used by the reliability tests and benchmarks of the sweep machinery.

Extension hook
--------------
:func:`register_runner` adds a runner at run time (e.g. in a test or a notebook).  Workers
receive the runner *callable* by pickling (by reference for module-level functions), so a
registered runner works with every executor as long as its module is importable in the worker.
"""
from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from .._util import InputError
from ..api import OPTIMIZE_SOLVERS, Problem, linear_theory, optimal_forcing, periodic_orbit, simulate
from ..composition import COMPOSE_TOL
from ..formulations import get_formulation
from ..formulations.base import formulation_fingerprint

__all__ = ["Param", "Runner", "RUNNERS", "REQUIRED", "register_runner", "get_runner"]


class _Required:
    def __repr__(self):
        return "REQUIRED"


#: Marker for a parameter without default.
REQUIRED = _Required()

_KINDS = ("str", "int", "float", "bool", "pair")


@dataclass(frozen=True)
class Param:
    """A declared runner parameter.

    Parameters
    ----------
    name : str
    kind : {'str', 'int', 'float', 'bool', 'pair'}
        ``pair`` is a sequence of two finite floats (e.g. an averaging window).
    default : object
        :data:`REQUIRED` for a parameter that must be given.
    nullable : bool
        Whether ``None`` is accepted (TOML has no null: only a default can be ``None``).
    minimum, exclusive : float or None, bool
        Lower bound for numbers (``value > minimum`` when ``exclusive``).
    choices : tuple or None
        Allowed values.
    help : str
    """

    name: str
    kind: str
    default: Any = REQUIRED
    nullable: bool = False
    minimum: float | None = None
    exclusive: bool = False
    choices: tuple | None = None
    help: str = ""

    def __post_init__(self):
        if self.kind not in _KINDS:
            raise InputError(f"parameter {self.name!r}: unknown kind {self.kind!r}")

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    def coerce(self, value, where: str = "") -> Any:
        """Return ``value`` converted to this parameter's kind; one-line ``ValueError`` if bad."""
        label = f"{where}parameter {self.name!r}"
        if value is None:
            if self.nullable:
                return None
            raise InputError(f"{label} must not be null")
        kind = self.kind
        if kind == "str":
            if isinstance(value, bool) or not isinstance(value, (str, int)):
                raise InputError(f"{label} must be a string, got {value!r}")
            out = str(value)
        elif kind == "bool":
            if not isinstance(value, (bool, np.bool_)):
                raise InputError(f"{label} must be true or false, got {value!r}")
            out = bool(value)
        elif kind == "int":
            out = _as_int(value, label)
        elif kind == "float":
            out = _as_float(value, label)
        else:  # pair
            if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != 2:
                raise InputError(f"{label} must be a pair [a, b], got {value!r}")
            out = [_as_float(v, label) for v in value]
        if self.choices is not None and out not in self.choices:
            raise InputError(f"{label} must be one of {', '.join(map(str, self.choices))}, "
                             f"got {out!r}")
        if self.minimum is not None and kind in ("int", "float"):
            bad = out <= self.minimum if self.exclusive else out < self.minimum
            if bad:
                op = ">" if self.exclusive else ">="
                raise InputError(f"{label} must be {op} {self.minimum:g}, got {out!r}")
        return out


#: Canonical parameter added to every point of a problem runner: :meth:`Problem.fingerprint`.
FINGERPRINT = "problem_fingerprint"
#: Canonical parameter added to a point that names a formulation (``method``):
#: :func:`rftbench.formulations.base.formulation_fingerprint` (its identity and source, so a
#: plugin's edit changes the key as an edit of the package changes the code version).
METHOD_FINGERPRINT = "method_fingerprint"
_DERIVED = (FINGERPRINT, METHOD_FINGERPRINT)


def _is_constant(name) -> bool:
    return isinstance(name, str) and name.startswith("constants.") and name[10:].isidentifier()


def _as_float(value, label) -> float:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer,
                                                                      np.floating)):
        raise InputError(f"{label} must be a number, got {value!r}")
    f = float(value)
    if not math.isfinite(f):
        raise InputError(f"{label} must be finite, got {value!r}")
    return f


def _as_int(value, label) -> int:
    f = _as_float(value, label)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if abs(f - round(f)) > 1e-9 * max(1.0, abs(f)):
        raise InputError(f"{label} must be an integer, got {value!r}")
    return int(round(f))


@dataclass(frozen=True)
class Runner:
    """A registered command: a callable and its declared parameters."""

    name: str
    func: Callable[[dict], tuple]
    params: tuple = ()
    description: str = ""
    #: ``validate(params)`` raises :class:`InputError` for a canonical point that cannot run
    #: (checked when a spec is loaded, before anything is computed)
    validate: Callable[[dict], None] | None = field(default=None, compare=False)
    _by_name: dict = field(default=None, repr=False, compare=False)

    def __post_init__(self):
        names = [p.name for p in self.params]
        if len(set(names)) != len(names):
            raise InputError(f"runner {self.name!r}: duplicate parameter names")
        object.__setattr__(self, "_by_name", {p.name: p for p in self.params})

    def param(self, name) -> Param:
        return self._by_name[name]

    def has_param(self, name) -> bool:
        return name in self._by_name

    @property
    def takes_constants(self) -> bool:
        """Runners of a problem (``case``, ``amplitude``, ``gamma``, ``omega`` parameters)
        accept ``constants.NAME`` floats and get a ``problem_fingerprint``."""
        return all(k in self._by_name for k in ("case", "amplitude", "gamma", "omega"))

    def check_name(self, name, where: str = "") -> None:
        if self.takes_constants and (_is_constant(name) or name in _DERIVED):
            return
        if name not in self._by_name:
            raise InputError(f"{where}unknown parameter {name!r} for command {self.name!r} "
                             f"(known: {', '.join(self._by_name)})")

    def normalize(self, params: dict, where: str = "") -> dict:
        """Canonical parameters: unknown names rejected, defaults filled, values coerced."""
        for k in params:
            self.check_name(k, where)
        params = {k: v for k, v in params.items() if k not in _DERIVED}   # recomputed below
        out = {}
        for p in self.params:
            if p.name in params:
                out[p.name] = p.coerce(params[p.name], where)
            elif p.required:
                raise InputError(f"{where}missing required parameter {p.name!r} for command "
                                 f"{self.name!r}")
            else:
                out[p.name] = p.default
        for k in sorted(k for k in params if _is_constant(k)):
            out[k] = _as_float(params[k], f"{where}parameter {k!r}")
        if self.validate is not None:
            try:
                self.validate(out)
            except ValueError as exc:
                raise InputError(f"{where}{exc}") from None
        if self.takes_constants:
            # the key hashes what the problem *is*, not its name or path: an edited problem
            # file or a re-registered case never shares a record with the old one
            try:
                out[FINGERPRINT] = _problem_fingerprint(out)
            except ValueError as exc:
                raise InputError(f"{where}{exc}") from None
        if self.has_param("method") and isinstance(out.get("method"), str):
            out[METHOD_FINGERPRINT] = formulation_fingerprint(get_formulation(out["method"]))
        return out


RUNNERS: dict[str, Runner] = {}


def register_runner(name: str, params=(), description: str = "", *, replace: bool = False,
                    validate=None):
    """Decorator registering ``func(params) -> (result, arrays)`` as command ``name``.

    Parameters
    ----------
    name : str
        Command name used in sweep specs.
    params : sequence of Param
        Declared parameters (the only ones a spec may set).
    replace : bool
        Allow replacing an existing runner (tests).
    validate : callable, optional
        ``validate(canonical_params)`` raising ``ValueError`` for a point that cannot run.
    """
    def deco(func):
        if name in RUNNERS and not replace:
            raise InputError(f"runner {name!r} already registered")
        RUNNERS[name] = Runner(name, func, tuple(params), description, validate)
        return func
    return deco


def get_runner(name) -> Runner:
    """Look up a runner; unknown names raise a one-line ``ValueError``."""
    if name not in RUNNERS:
        raise InputError(f"unknown command {name!r}; known commands: "
                         f"{', '.join(k for k in RUNNERS if not k.startswith('_'))}")
    return RUNNERS[name]


# --------------------------------------------------------------------------- built-ins

_PROBLEM = (
    Param("case", "str", help="case name (rftbench cases) or a problem file *.toml"),
    Param("amplitude", "float", 1.0, minimum=0.0, exclusive=True,
          help="forcing amplitude eps (kappa0 -> eps*kappa0)"),
    Param("gamma", "float", None, nullable=True, minimum=-1.0, exclusive=True,
          help="drag anisotropy overriding the problem's gamma"),
    Param("omega", "float", None, nullable=True, minimum=0.0, exclusive=True,
          help="angular frequency overriding the problem's omega"),
)


def _problem(p: dict) -> Problem:
    """The point's problem: ``case`` with its overrides, and ``constants.NAME`` parameters of
    a problem file (see :meth:`Runner.normalize`)."""
    consts = {k.split(".", 1)[1]: v for k, v in p.items() if _is_constant(k)}
    return Problem.load(p["case"], amplitude=p["amplitude"], gamma=p["gamma"], omega=p["omega"],
                        constants=consts or None)


#: :meth:`Problem.fingerprint` of registry-case points, per (case, forcing, amplitude, gamma,
#: omega): the fingerprint samples the forcing on a grid (~2 ms), and a report normalises
#: ~1000 points of a handful of problems.  The entry holds the case and forcing objects and
#: is used only while the registry still returns those very objects, so a re-registered case
#: (or a rebuilt forcing) is fingerprinted anew; problem files are never memoised (their
#: content may change on disk).
_CASE_FINGERPRINTS: dict = {}


def _problem_fingerprint(p: dict) -> str:
    """``_problem(p).fingerprint()``, memoised for registry cases (:data:`_CASE_FINGERPRINTS`)."""
    from ..cases import CASES

    case = CASES.get(str(p["case"])) if not any(_is_constant(k) for k in p) else None
    if case is None:
        return _problem(p).fingerprint()
    key = (case.name, p["amplitude"], p["gamma"], p["omega"])
    hit = _CASE_FINGERPRINTS.get(key)
    if hit is not None and hit[0] is case and hit[1] is case.forcing:
        return hit[2]
    fp = _problem(p).fingerprint()
    if len(_CASE_FINGERPRINTS) >= 256:
        _CASE_FINGERPRINTS.clear()
    _CASE_FINGERPRINTS[key] = (case, case.forcing, fp)
    return fp


def _check_simulate(p: dict) -> None:
    cls = get_formulation(p["method"])
    if p["n"] < cls.min_n:
        raise InputError(f"N must be >= {cls.min_n} for method {cls.name!r}, got {p['n']}")
    if p["rtol"] is not None and "rtol" not in cls.step_modes:
        raise InputError(f"method {cls.name!r} is fixed-step: give dt, not rtol")
    if p["rtol"] is not None and p["dt"] is not None:
        raise InputError("give rtol (an adaptive run) or dt (a fixed-step run), not both")


def _check_optimize(p: dict) -> None:
    if (p["work"] is None) == (p["constraint"] != "norm"):
        raise InputError(f"constraint {p['constraint']!r} "
                         f"{'needs' if p['work'] is None else 'takes no'} work")
    if p["constraint"] == "work" and p["amplitude"] is not None:
        raise InputError("constraint 'work' fixes the amplitude: give no amplitude")


def _split(res) -> tuple:
    return res.to_dict(), (dict(res.arrays) if res.arrays is not None else None)


@register_runner("linear", params=_PROBLEM + (
    Param("k_max", "int", 12, minimum=1, help="eigenmodes in the modal sums"),
), description="linear-theory <U> and W (rftbench linear)")
def _run_linear(p):
    return _split(linear_theory(_problem(p), p["k_max"]))


@register_runner("simulate", params=_PROBLEM + (
    Param("method", "str", "method_a", help="formulation name"),
    Param("n", "int", 100, minimum=2, help="spatial resolution N"),
    Param("t_end", "float", None, nullable=True, minimum=0.0, exclusive=True),
    Param("window", "pair", None, nullable=True),
    Param("rtol", "float", None, nullable=True, minimum=0.0, exclusive=True),
    Param("dt", "float", None, nullable=True, minimum=0.0, exclusive=True),
    Param("samples_per_period", "int", 50, minimum=4),
    Param("compose_after", "int", None, nullable=True, minimum=2,
          help="integrate this many periods, compose the rest (rftbench.composition)"),
    Param("compose_tol", "float", COMPOSE_TOL, minimum=0.0, exclusive=True,
          help="largest shape residual (max node distance) at which a run is composed"),
), description="time-stepping simulation (rftbench simulate)", validate=lambda p: _check_simulate(p))
def _run_simulate(p):
    return _split(simulate(_problem(p), p["method"], p["n"], t_end=p["t_end"],
                           window=tuple(p["window"]) if p["window"] else None, rtol=p["rtol"],
                           dt=p["dt"], samples_per_period=p["samples_per_period"],
                           trajectory=True, compose_after=p["compose_after"],
                           compose_tol=p["compose_tol"]))


@register_runner("periodic", params=_PROBLEM + (
    Param("n", "int", 32, minimum=8),
    Param("intervals", "int", 32, minimum=2),
    Param("degree", "int", 3, minimum=1),
    Param("scheme", "str", "radau", choices=("radau", "legendre")),
    Param("solver", "str", "newton", choices=("newton", "ipopt")),
    Param("max_iter", "int", 50, minimum=1),
    Param("decay_rate", "bool", False, help="also compute the decay rates of the linearised orbit"),
    Param("floquet", "bool", False, help="also compute the leading Floquet exponent of the period map"),
    Param("floquet_substeps", "int", 8, minimum=1, help="Magnus steps per interval for floquet"),
), description="CasADi collocation of the periodic orbit (rftbench periodic)")
def _run_periodic(p):
    return _split(periodic_orbit(_problem(p), p["n"], p["intervals"], p["degree"],
                                 scheme=p["scheme"], solver=p["solver"], max_iter=p["max_iter"],
                                 decay_rate=p["decay_rate"], floquet=p["floquet"],
                                 floquet_substeps=p["floquet_substeps"], orbit=True))


@register_runner("optimize", params=(
    Param("n", "int", 16, minimum=8, help="Chebyshev N of the collocation"),
    Param("intervals", "int", 16, minimum=2, help="collocation intervals K in time"),
    Param("degree", "int", 3, minimum=1),
    Param("k_max", "int", 6, minimum=1, help="eigenmodes psi_1..psi_kmax"),
    Param("m_max", "int", 1, minimum=1, help="temporal harmonics m = 1..m_max (eq. optimization)"),
    Param("amplitude", "float", None, nullable=True, minimum=0.0, exclusive=True,
          help="target A of sum a^2 = sum b^2 = A^2 (norm, both; None = 1); None for work"),
    Param("constraint", "str", "norm", choices=("norm", "work", "both")),
    Param("work", "float", None, nullable=True, minimum=0.0, exclusive=True,
          help="work per period W* (work, both)"),
    Param("gamma", "float", 1.0, minimum=-1.0, exclusive=True),
    Param("omega", "float", 2 * math.pi, minimum=0.0, exclusive=True),
    Param("first", "float", 0.25, minimum=0.0, exclusive=True, help="first continuation amplitude"),
    Param("ratio", "float", 2.0, minimum=1.0, exclusive=True, help="continuation ratio A_j+1/A_j"),
    Param("max_iter", "int", 300, minimum=1, help="IPOPT iterations per continuation step"),
    Param("solver", "str", "auto", choices=OPTIMIZE_SOLVERS,
          help="reduced Newton-KKT, IPOPT, or reduced with IPOPT where it fails"),
    Param("verify", "bool", True, help="time-step every converged step (method_a, straight start)"),
    Param("verify_n", "int", 128, minimum=16, help="segments of the verification (and n/2)"),
    Param("verify_rtol", "float", 1e-3, minimum=0.0, exclusive=True,
          help="relative tolerance of the verification (a disagreement fails the point)"),
), description="nonlinear optimal forcing (reduced Newton-KKT / IPOPT) with amplitude continuation "
               "(rftbench optimize)",
   validate=lambda p: _check_optimize(p))
def _run_optimize(p):
    """:func:`rftbench.api.optimal_forcing` (one point is one continuation path)."""
    norm = p["constraint"] in ("norm", "both")
    return _split(optimal_forcing(p["n"], p["intervals"], p["k_max"], amplitude=p["amplitude"],
                                  work=p["work"], norm_constraint=norm, degree=p["degree"],
                                  gamma=p["gamma"], omega=p["omega"], first=p["first"],
                                  ratio=p["ratio"], max_iter=p["max_iter"], verify=p["verify"],
                                  verify_n=p["verify_n"], verify_rtol=p["verify_rtol"],
                                  solver=p["solver"], m_max=p["m_max"]))


@register_runner("_selftest", params=(
    Param("x", "float", 0.0, help="a number the result depends on"),
    Param("seed", "int", 0, minimum=0, help="seed of the deterministic random numbers"),
    Param("work", "int", 0, minimum=0, help="iterations of real CPU work (pure Python)"),
    Param("sleep", "float", 0.0, minimum=0.0, help="seconds to sleep"),
    Param("size", "int", 4, minimum=0, help="length of the returned array (0: no arrays)"),
    Param("mode", "str", "ok", choices=("ok", "fail", "raise", "crash")),
    Param("chatter", "bool", False, help="print to stdout, at Python and file-descriptor level"),
), description="test runner: deterministic numbers, CPU work, requested failures")
def _run_selftest(p):
    """Deterministic function of the parameters.

    ``mode``: ``ok``; ``fail`` (returns status 1, a failed solve); ``raise`` (raises); ``crash``
    (kills its own process with ``os._exit``: only meaningful in a worker process).
    ``chatter`` prints to stdout the way solver libraries do (tests that ``--json`` output
    stays clean).
    """
    if p["chatter"]:  # like a solver library writing to the C-level stdout
        print(f"selftest chatter x={p['x']:g}", flush=True)
        os.write(1, b"selftest fd-1 chatter\n")
    if p["sleep"]:
        time.sleep(p["sleep"])
    acc = p["seed"] & 0x7FFFFFFF
    for _ in range(p["work"]):  # a linear congruential generator: real, unvectorisable work
        acc = (1103515245 * acc + 12345) & 0x7FFFFFFF
    if p["mode"] == "raise":
        raise RuntimeError(f"selftest exception requested (x={p['x']:g})")
    if p["mode"] == "crash":
        os._exit(70)
    rng = np.random.default_rng(p["seed"])
    v = rng.standard_normal(p["size"])
    result = {"value": p["x"] ** 2 + float(v.sum()), "lcg": acc, "x": p["x"],
              "counters": {"iterations": p["work"]}}
    if p["mode"] == "fail":
        result.update(status=1, message=f"selftest failure requested (x={p['x']:g})")
    else:
        result["status"] = 0
    arrays = {"v": v, "xv": p["x"] * v} if p["size"] else None
    return result, arrays
