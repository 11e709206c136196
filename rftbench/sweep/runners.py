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
``optimize``
    Nonlinear optimal forcing with amplitude continuation (:mod:`rftbench.optimize`), every
    converged step re-simulated by ``method_a``; one point is one continuation path.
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
    Param("floquet", "bool", False, help="also compute the leading Floquet exponent of the period map"),
    Param("floquet_substeps", "int", 8, minimum=1, help="Magnus steps per interval for floquet"),
) + _EXTENSIONS, description="CasADi collocation of the periodic orbit (rftbench periodic)")
def _run_periodic(p):
    func = _lazy("commands.periodic", "periodic_result")
    kwargs = {k: p[k] for k in ("case", "n", "intervals", "degree", "scheme")}
    if p["decay_rate"]:
        kwargs["decay_rate"] = True
    if p["floquet"]:
        kwargs.update(floquet=True, floquet_substeps=p["floquet_substeps"])
    return _split(_call(func, kwargs, {"solver": p["solver"], "max_iter": p["max_iter"]},
                        _extensions(p)))


def _continuation_steps(target: float, first: float, ratio: float) -> list[float]:
    """``[first, first ratio, first ratio^2, ..., target]`` (``[target]`` if ``target <= first``):
    :func:`rftbench.optimize.continuation_amplitudes` with a chosen ratio (that one is ratio 2)."""
    if target <= first:
        return [target]
    out = [first]
    while out[-1] * ratio < target * (1 - 1e-12):
        out.append(out[-1] * ratio)
    return out + [target]


def _verify_step(verify, a, b, n: int, order: float) -> dict:
    """Time-stepper speed of ``(a, b)`` at ``n`` and ``n // 2`` segments, and the Richardson
    extrapolation with the formulation's declared space ``order``."""
    from ..diagnostics import richardson

    fine, coarse = verify(a, b, n=n), verify(a, b, n=n // 2)
    out = {"verified_mean_speed": fine["mean_speed"], "verified_mean_speed_coarse": coarse["mean_speed"],
           "verified_mean_speed_extrapolated": None, "verify_status": fine["status"],
           "verify_wall_time_s": fine["wall_time_s"] + coarse["wall_time_s"]}
    if fine["mean_speed"] is not None and coarse["mean_speed"] is not None:
        out["verified_mean_speed_extrapolated"] = richardson(coarse["mean_speed"], fine["mean_speed"], order)
    return out


@register_runner("optimize", params=(
    Param("n", "int", minimum=8, help="Chebyshev N of the collocation"),
    Param("intervals", "int", minimum=2, help="collocation intervals K in time"),
    Param("degree", "int", 3, minimum=1),
    Param("k_max", "int", 6, minimum=1, help="eigenmodes psi_1..psi_kmax"),
    Param("amplitude", "float", None, nullable=True, minimum=0.0, exclusive=True,
          help="target A of sum a^2 = sum b^2 = A^2 (norm, both; None = 1); None for work"),
    Param("constraint", "str", "norm", choices=("norm", "work", "both")),
    Param("work", "float", None, nullable=True, minimum=0.0, exclusive=True,
          help="work per period W* (work, both)"),
    Param("first", "float", 0.25, minimum=0.0, exclusive=True, help="first continuation amplitude"),
    Param("ratio", "float", 2.0, minimum=1.0, exclusive=True, help="continuation ratio A_j+1/A_j"),
    Param("max_iter", "int", 300, minimum=1, help="IPOPT iterations per continuation step"),
    Param("verify", "bool", True, help="time-step every converged step (method_a, straight start)"),
    Param("verify_n", "int", 128, minimum=16, help="segments of the verification (and n/2)"),
), description="nonlinear optimal forcing by IPOPT with amplitude continuation (rftbench optimize)")
def _run_optimize(p):
    r"""Continuation of the nonlinear optimum (:func:`rftbench.optimize.solve_nonlinear_optimum`)
    from the linear optimum, each converged step re-simulated from a straight fibre.

    Result: ``status`` (``converged`` when every step is an optimum, else ``failed``),
    ``optimizer_status``, the final step's ``mean_speed``, ``work_per_period``, ``a``, ``b``,
    ``linear_mean_speed``/``linear_work`` (:math:`U^{lin}A^2`, :math:`W^{lin}A^2` of the linear
    optimum of the same constraints), ``linear_a``/``linear_b`` (its coefficients at the target),
    ``coefficient_overlap`` :math:`c\cdot c^{lin}/(|c||c^{lin}|)` and
    ``coefficient_overlap_modulo_shift`` (maximised over time shifts :math:`J_\phi c`, which
    change neither speed nor work), ``verified_*`` (time-stepper at ``verify_n``, ``verify_n/2``,
    Richardson-extrapolated with the declared ``space_order``) and
    ``verified_relative_difference`` (extrapolated vs optimum), and ``steps``: the same per
    continuation amplitude (``amplitude``, ``status``, ``iterations``, ...).  Arrays:
    ``amplitudes``, ``a``, ``b`` (one row per step), ``linear_a``, ``linear_b``.
    """
    opt = _lazy("optimize", "solve_nonlinear_optimum")
    linear_start = _lazy("optimize", "linear_start")
    verify = _lazy("optimize", "verify_by_time_stepping")
    from ..formulations import get_formulation

    norm = p["constraint"] in ("norm", "both")
    work = p["work"]
    if (work is None) == (p["constraint"] != "norm"):
        raise ValueError(f"constraint {p['constraint']!r} {'needs' if work is None else 'takes no'} work")
    amplitude = (1.0 if p["amplitude"] is None else p["amplitude"]) if norm else p["amplitude"]
    if not norm and amplitude is not None:
        raise ValueError("constraint 'work' fixes the amplitude: give no amplitude")
    lin = linear_start(p["k_max"], amplitude, work, norm)
    c_lin = np.concatenate([lin["a"], lin["b"]])
    res = opt(n=p["n"], intervals=p["intervals"], k_max=p["k_max"], degree=p["degree"],
              amplitude=amplitude, work=work, norm_constraint=norm, max_iter=p["max_iter"],
              amplitudes=_continuation_steps(lin["amplitude"], p["first"], p["ratio"]))
    order = get_formulation("method_a").space_order
    steps = []
    for s in res.steps:
        c = np.concatenate([s["a"], s["b"]])
        cl = c_lin * (s["amplitude"] / lin["amplitude"])
        nn = np.linalg.norm(c) * np.linalg.norm(cl)
        row = {k: s[k] for k in ("amplitude", "status", "return_status", "iterations",
                                 "constraint_violation", "collocation_violation", "mean_speed",
                                 "work_per_period", "nonlinear_speed_of_linear_optimum",
                                 "nonlinear_work_of_linear_optimum", "delta_modulo_time_shift",
                                 "a", "b", "wall_time_s")}
        row.update(linear_mean_speed=s["linear_optimum_speed"], linear_work=s["linear_optimum_work"],
                   coefficient_overlap=float(c @ cl / nn),   # |J c - cl|^2 = |c|^2 + |cl|^2 - 2 J c.cl
                   coefficient_overlap_modulo_shift=float(
                       (c @ c + cl @ cl - s["delta_modulo_time_shift"] ** 2) / (2 * nn)),
                   verified_mean_speed=None, verified_relative_difference=None)
        if p["verify"] and s["status"] in ("optimal", "acceptable"):
            row.update(_verify_step(verify, s["a"], s["b"], p["verify_n"], order))
            ve = row["verified_mean_speed_extrapolated"]
            if ve is not None:
                row["verified_relative_difference"] = abs(ve - s["mean_speed"]) / abs(s["mean_speed"])
        steps.append(row)
    last = steps[-1]
    out = {k: last[k] for k in last if k not in ("status", "amplitude", "wall_time_s")}
    out.update(status="converged" if res.converged else "failed", optimizer_status=res.status,
               iterations=res.iterations, amplitude=res.amplitude, n=p["n"], intervals=p["intervals"],
               k_max=p["k_max"], linear_a=lin["a"], linear_b=lin["b"],
               linear_speed_unit=lin["U_unit"], linear_source=lin["source"], steps=steps,
               wall_time_s=res.wall_time_s,
               verify_wall_time_s=sum(r.get("verify_wall_time_s", 0.0) for r in steps))
    if not res.converged:
        out["message"] = f"step A = {last['amplitude']:g}: {last['return_status']}"
    arrays = {"amplitudes": np.array([r["amplitude"] for r in steps]),
              "a": np.array([r["a"] for r in steps]), "b": np.array([r["b"] for r in steps]),
              "linear_a": lin["a"], "linear_b": lin["b"]}
    return out, arrays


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
