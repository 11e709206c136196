r"""Runner registry: command name -> callable(params) -> (result_dict, arrays_or_None).

A *runner* turns one parameter point of a sweep into a result.  It is declared with the
parameters it accepts (:class:`Param`: kind, default, bounds), so a sweep spec is validated
before anything runs, and a parameter point has one canonical form (defaults filled in, values
coerced to the declared kind) from which the store key is hashed.

Contract of a runner callable (``func(params) -> (result, arrays)``):

1. ``params`` is the canonical dict (every declared parameter present, coerced).
2. ``result`` is a dict of JSON-able values (numpy scalars/arrays are converted).  An optional
   ``status`` (``0``, ``"ok"``, ``"converged"``... mean success, see
   :data:`rftbench.sweep.executors.SUCCESS_WORDS`; anything else is a failed solve), an
   optional ``message`` and work counters (a ``counters``/``stats`` dict, or top-level
   ``iterations``, ``nfev``, ``steps``...) are interpreted by the sweep; every other key is
   stored as it is.
3. ``arrays`` is ``None`` or a dict ``name -> ndarray`` (stored in an ``.npz`` beside the
   record).
4. An exception is a failed point (status ``error``), not a crash of the sweep.
5. Runners run in worker processes: build heavy objects (CasADi functions) inside the call.

Built-in runners
----------------
``linear``
    :func:`rftbench.commands.linear.linear_result`.
``simulate``, ``periodic``
    ``rftbench.commands.simulate.simulate_result`` / ``rftbench.commands.periodic.periodic_result``,
    imported lazily inside the runner, so a missing module fails only the points that need it.
    Their ``amplitude`` and ``gamma`` parameters are *extension parameters*: forwarded as
    keyword arguments only when the underlying function declares them (checked with
    :func:`inspect.signature`); a non-default value for a function that lacks them fails the
    point with a one-line message instead of silently running the unscaled problem.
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

import inspect
import math
import os
import time
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

__all__ = ["Param", "Runner", "RUNNERS", "REQUIRED", "register_runner", "get_runner",
           "NotSupportedError"]


class _Required:
    def __repr__(self):
        return "REQUIRED"


#: Marker for a parameter without default.
REQUIRED = _Required()

_KINDS = ("str", "int", "float", "bool", "pair")


class NotSupportedError(RuntimeError):
    """The underlying command does not support a requested parameter (yet)."""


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
            raise ValueError(f"parameter {self.name!r}: unknown kind {self.kind!r}")

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    def coerce(self, value, where: str = "") -> Any:
        """Return ``value`` converted to this parameter's kind; one-line ``ValueError`` if bad."""
        label = f"{where}parameter {self.name!r}"
        if value is None:
            if self.nullable:
                return None
            raise ValueError(f"{label} must not be null")
        kind = self.kind
        if kind == "str":
            if isinstance(value, bool) or not isinstance(value, (str, int)):
                raise ValueError(f"{label} must be a string, got {value!r}")
            out = str(value)
        elif kind == "bool":
            if not isinstance(value, (bool, np.bool_)):
                raise ValueError(f"{label} must be true or false, got {value!r}")
            out = bool(value)
        elif kind == "int":
            out = _as_int(value, label)
        elif kind == "float":
            out = _as_float(value, label)
        else:  # pair
            if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != 2:
                raise ValueError(f"{label} must be a pair [a, b], got {value!r}")
            out = [_as_float(v, label) for v in value]
        if self.choices is not None and out not in self.choices:
            raise ValueError(f"{label} must be one of {', '.join(map(str, self.choices))}, "
                             f"got {out!r}")
        if self.minimum is not None and kind in ("int", "float"):
            bad = out <= self.minimum if self.exclusive else out < self.minimum
            if bad:
                op = ">" if self.exclusive else ">="
                raise ValueError(f"{label} must be {op} {self.minimum:g}, got {out!r}")
        return out


def _as_float(value, label) -> float:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer,
                                                                      np.floating)):
        raise ValueError(f"{label} must be a number, got {value!r}")
    f = float(value)
    if not math.isfinite(f):
        raise ValueError(f"{label} must be finite, got {value!r}")
    return f


def _as_int(value, label) -> int:
    f = _as_float(value, label)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if abs(f - round(f)) > 1e-9 * max(1.0, abs(f)):
        raise ValueError(f"{label} must be an integer, got {value!r}")
    return int(round(f))


@dataclass(frozen=True)
class Runner:
    """A registered command: a callable and its declared parameters."""

    name: str
    func: Callable[[dict], tuple]
    params: tuple = ()
    description: str = ""
    _by_name: dict = field(default=None, repr=False, compare=False)

    def __post_init__(self):
        names = [p.name for p in self.params]
        if len(set(names)) != len(names):
            raise ValueError(f"runner {self.name!r}: duplicate parameter names")
        object.__setattr__(self, "_by_name", {p.name: p for p in self.params})

    def param(self, name) -> Param:
        return self._by_name[name]

    def has_param(self, name) -> bool:
        return name in self._by_name

    def check_name(self, name, where: str = "") -> None:
        if name not in self._by_name:
            raise ValueError(f"{where}unknown parameter {name!r} for command {self.name!r} "
                             f"(known: {', '.join(self._by_name)})")

    def normalize(self, params: dict, where: str = "") -> dict:
        """Canonical parameters: unknown names rejected, defaults filled, values coerced."""
        for k in params:
            self.check_name(k, where)
        out = {}
        for p in self.params:
            if p.name in params:
                out[p.name] = p.coerce(params[p.name], where)
            elif p.required:
                raise ValueError(f"{where}missing required parameter {p.name!r} for command "
                                 f"{self.name!r}")
            else:
                out[p.name] = p.default
        return out


RUNNERS: dict[str, Runner] = {}


def register_runner(name: str, params=(), description: str = "", *, replace: bool = False):
    """Decorator registering ``func(params) -> (result, arrays)`` as command ``name``.

    Parameters
    ----------
    name : str
        Command name used in sweep specs.
    params : sequence of Param
        Declared parameters (the only ones a spec may set).
    replace : bool
        Allow replacing an existing runner (tests).
    """
    def deco(func):
        if name in RUNNERS and not replace:
            raise ValueError(f"runner {name!r} already registered")
        RUNNERS[name] = Runner(name, func, tuple(params), description)
        return func
    return deco


def get_runner(name) -> Runner:
    """Look up a runner; unknown names raise a one-line ``ValueError``."""
    if name not in RUNNERS:
        raise ValueError(f"unknown command {name!r}; known commands: "
                         f"{', '.join(k for k in RUNNERS if not k.startswith('_'))}")
    return RUNNERS[name]


# --------------------------------------------------------------------------- helpers

def _lazy(module: str, attr: str):
    """Import ``rftbench.<module>.<attr>`` now; a clear one-line error if it does not exist."""
    import importlib

    try:
        mod = importlib.import_module(f"rftbench.{module}")
    except ModuleNotFoundError as exc:
        if exc.name and exc.name.startswith(f"rftbench.{module}"):
            raise NotSupportedError(f"command module rftbench.{module} is not available in this "
                                    f"version of rftbench") from None
        raise
    try:
        return getattr(mod, attr)
    except AttributeError:
        raise NotSupportedError(f"rftbench.{module} has no function {attr}()") from None


def _call(func, kwargs: dict, optional: dict, extensions: dict):
    """Call ``func(**kwargs, **optional-not-None, **extensions-that-are-not-default)``.

    ``extensions`` maps name -> (value, default): passed only if ``value != default``, and then
    only if ``func`` declares the keyword; otherwise :class:`NotSupportedError`.
    """
    kw = dict(kwargs)
    kw.update({k: v for k, v in optional.items() if v is not None})
    if extensions:
        sig = inspect.signature(func)
        var_kw = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in sig.parameters.values())
        for k, (value, default) in extensions.items():
            if value == default:
                continue
            if k not in sig.parameters and not var_kw:
                raise NotSupportedError(f"{func.__module__}.{func.__name__}() does not support "
                                        f"{k!r} yet (requested {k}={value!r})")
            kw[k] = value
    return func(**kw)


def _split(out):
    """Accept ``dict`` or ``(dict, arrays)`` from a command function."""
    if isinstance(out, tuple) and len(out) == 2:
        return out[0], out[1]
    return out, None


_EXTENSIONS = (
    Param("amplitude", "float", 1.0, minimum=0.0, exclusive=True,
          help="forcing amplitude eps (kappa0 -> eps*kappa0); extension parameter"),
    Param("gamma", "float", None, nullable=True, minimum=-1.0, exclusive=True,
          help="drag anisotropy overriding the case's gamma; extension parameter"),
)


def _extensions(p: dict) -> dict:
    return {e.name: (p[e.name], e.default) for e in _EXTENSIONS}


# --------------------------------------------------------------------------- built-ins

@register_runner("linear", params=(
    Param("case", "str", help="case name"),
    Param("k_max", "int", 12, minimum=1, help="eigenmodes in the modal sums"),
), description="linear-theory <U> and W (rftbench linear)")
def _run_linear(p):
    from ..commands.linear import linear_result

    return linear_result(p["case"], p["k_max"]), None


@register_runner("simulate", params=(
    Param("case", "str"),
    Param("method", "str", help="formulation name"),
    Param("n", "int", minimum=2, help="spatial resolution N"),
    Param("t_end", "float", None, nullable=True, minimum=0.0, exclusive=True),
    Param("window", "pair", None, nullable=True),
    Param("rtol", "float", None, nullable=True, minimum=0.0, exclusive=True),
    Param("dt", "float", None, nullable=True, minimum=0.0, exclusive=True),
    Param("samples_per_period", "int", 50, minimum=1),
) + _EXTENSIONS, description="time-stepping simulation (rftbench simulate)")
def _run_simulate(p):
    func = _lazy("commands.simulate", "simulate_result")
    return _split(_call(func, {"case": p["case"], "method": p["method"], "n": p["n"],
                               "samples_per_period": p["samples_per_period"]},
                        {k: p[k] for k in ("t_end", "window", "rtol", "dt")}
                        | ({"window": tuple(p["window"])} if p["window"] else {}),
                        _extensions(p)))


@register_runner("periodic", params=(
    Param("case", "str"),
    Param("n", "int", minimum=2),
    Param("intervals", "int", minimum=1),
    Param("degree", "int", minimum=1),
    Param("scheme", "str", "radau"),
    Param("solver", "str", None, nullable=True, help="None: the command's default"),
    Param("max_iter", "int", None, nullable=True, minimum=1, help="None: the command's default"),
    Param("decay_rate", "bool", False, help="also compute the decay rates of the linearised orbit"),
) + _EXTENSIONS, description="CasADi collocation of the periodic orbit (rftbench periodic)")
def _run_periodic(p):
    func = _lazy("commands.periodic", "periodic_result")
    kwargs = {k: p[k] for k in ("case", "n", "intervals", "degree", "scheme")}
    if p["decay_rate"]:
        kwargs["decay_rate"] = True
    return _split(_call(func, kwargs, {"solver": p["solver"], "max_iter": p["max_iter"]},
                        _extensions(p)))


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
