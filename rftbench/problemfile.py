r"""Problem files: a user's own swimmer -- forcing, parameters, shape, time -- in TOML.

A problem file defines the preferred curvature :math:`\kappa_0(s,t)` and the rest of a run
without writing Python.  Wherever the command line takes a case name (``6``, ``wave``) it also
takes a problem file (any argument ending in ``.toml``, see :func:`is_problem_file`).

Schema
------
Every table and key is optional except ``[forcing]`` (one forcing form).  Unknown keys are
errors (with a "did you mean").  Expressions are text, parsed safely by
:func:`rftbench.expressions.parse_expression`: numbers, ``+ - * / ** ^``, the variables, ``pi``,
``e``, ``omega``, the ``[constants]``, and the smooth functions ``sin cos tan exp log sqrt sinh
cosh tanh asin acos atan atan2`` (``arcsin`` ... also accepted).  Non-smooth functions (``abs``,
``sign``, ``floor``, ``min``, ``max``, ``Heaviside``) are refused: the solvers need exact
derivatives of every order.

.. code-block:: toml

    name = "my stroke"          # optional; default: the file name without .toml
    description = "..."         # optional free text

    [parameters]                # optional
    gamma = 1.0                 # drag anisotropy c_par/c_perp - 1 > -1; a number; default 1
    omega = "2*pi"              # angular frequency > 0; a number or an expression (pi and the
                                # constants known); default 2*pi; the period is T = 2 pi/omega
    amplitude = 1.0             # optional factor > 0: kappa0 -> amplitude * kappa0; default 1

    [constants]                 # optional named numbers, usable in every expression; they can
    q = 3.0                     # be overridden (swept) from the command line: constants.q = 4

    [forcing]                   # exactly ONE of the forms (a), (a'), (b), (c)
    # (a) an expression in s and t, taken as is (never normalised); must be T-periodic in t
    #     with zero time mean
    kappa0 = "cos(2*pi*s)*cos(omega*t) + s*(1 - s)*sin(omega*t)"
    # (a') two profiles: kappa0 = F1(s) cos(m omega t) + F2(s) sin(m omega t)  (eq. kap0_form)
    # F1 = "cos(2*pi*s)"        # expression in s; a missing F1 or F2 means 0
    # F2 = "sin(2*pi*s)"
    # harmonic = 1              # m >= 1, default 1
    # normalise = true          # scale each of F1, F2 to unit L2(0,1) norm, as the paper
    #                           # (Sec. subsec:swim_num); default false ("normalize" also works)
    # (b) eigenmode coefficients (Thm. thm:swimming):
    #     kappa0 = sum_{m,k} (a_{m,k} cos(omega m t) - b_{m,k} sin(omega m t)) psi_k(s)
    # [forcing.eigenmodes]
    # a = [[0.0, 1.0]]          # rows m = 1, 2, ..., columns k = 1, 2, ...; a missing a or b
    # b = [[1.0, 0.0]]          # means zeros; a flat list is one row (m = 1)
    # (c) tabulated F1, F2 (same meaning as (a')): quintic interpolating splines
    # [forcing.tabulated]
    # s  = [0.0, 0.1, ..., 1.0] # >= 8 points, strictly increasing, covering [0, 1]
    # F1 = [...]                # samples at s; a missing F1 or F2 means 0
    # F2 = [...]
    # normalise = true          # optional, here or in [forcing]; harmonic = m likewise

    [shape]                     # optional initial filament; default straight on the x-axis
    initial = "straight"        # "straight" or "semicircle" (theta = pi s) ...
    angle = 0.0                 # ... the straight fibre's angle (number or expression)
    # theta = "0.3*sin(pi*s)"   # ... or a tangent angle theta(s) (instead of initial)
    x0 = [0.0, 0.0]             # the base point X(0)

    [time]                      # optional
    t_end = 10.0                # end of the run (> 0)
    window = [5.0, 10.0]        # averaging window for displacement / mean speed, in [0, t_end]

The minimal file is

.. code-block:: toml

    [parameters]
    gamma = 1.0
    omega = "2*pi"
    [forcing]
    kappa0 = "cos(2*pi*s)*cos(omega*t) + s*(1 - s)*sin(omega*t)"

Overrides
---------
:func:`load_problem_file` and :func:`parse_problem` take ``overrides``, a dict with keys
``"gamma"``, ``"omega"``, ``"amplitude"`` and ``"constants.NAME"`` (e.g.
``{"constants.q": 4.0}``).  They replace the file's values *before* anything is built, so an
overridden ``omega`` is the ``omega`` inside every expression.  A constant the file does not
define cannot be overridden.

Errors
------
Every problem raises :class:`rftbench._util.InputError` with one line starting with the file
name: a missing or unreadable file; malformed TOML (with tomllib's line and column); unknown
keys; no or several forcing forms; wrong types; an expression with a name outside the
whitelist (e.g. ``__import__``); a forcing that is not finite or not smooth on [0, 1], not
T-periodic, or has a non-zero time mean; ``omega <= 0``; ``gamma <= -1``; a tabulated profile
with fewer than 8 points or non-increasing ``s``; a window outside ``[0, t_end]``; a
``normalise`` request on form (a).

Provenance
----------
:attr:`ProblemDefinition.source` is the effective content (after overrides and defaults) as a
canonical JSON-able dict: floats, sorted keys, ``omega`` evaluated to a number, only the form
given in ``[forcing]``.  Equal problems give equal ``source``, usable as a cache key.

This module is at the ground level of the package: it imports only the standard library,
numpy, :mod:`rftbench.model`, :mod:`rftbench.expressions` (same level) and
:mod:`rftbench._util`.
"""
from __future__ import annotations

import copy
import difflib
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._util import InputError
from .expressions import (MAX_HARMONIC, TabulatedProfile, check_constants, expression_forcing,
                          parse_expression, theta_shape, two_mode_expressions)
from .model import Forcing, Params, Shape, eigenmode_forcing, semicircle, straight

__all__ = ["ProblemDefinition", "load_problem_file", "parse_problem", "is_problem_file",
           "OVERRIDE_KEYS"]

_TOP = ("name", "description", "parameters", "constants", "forcing", "shape", "time")
_PARAMS = ("gamma", "omega", "amplitude")
_FORCING = ("kappa0", "F1", "F2", "harmonic", "normalise", "normalize", "eigenmodes",
            "tabulated")
_EIGEN = ("a", "b")
_TABLE = ("s", "F1", "F2", "harmonic", "normalise", "normalize")
_SHAPE = ("initial", "theta", "angle", "x0")
_TIME = ("t_end", "window")
_INITIAL = ("straight", "semicircle")
#: override keys (plus ``constants.NAME`` for every constant of the file)
OVERRIDE_KEYS = ("gamma", "omega", "amplitude")
_MAX_K = 1000


@dataclass(frozen=True)
class ProblemDefinition:
    r"""A user problem, built from a problem file.

    Attributes
    ----------
    name, description : str
    forcing : Forcing
        Already scaled by ``amplitude``; ``forcing.omega`` is the file's (effective) omega.
    gamma : float
        Drag anisotropy :math:`\gamma>-1`.
    shape : Shape
        Initial filament.
    t_end : float or None
    window : tuple of float or None
        Averaging window ``(t1, t2)`` for displacement / mean speed.
    source : dict
        The canonical JSON-able effective content (after overrides): provenance, cache keys.
    """

    name: str
    description: str
    forcing: Forcing
    gamma: float
    shape: Shape
    t_end: float | None
    window: tuple | None
    source: dict = field(hash=False)

    @property
    def omega(self) -> float:
        return self.forcing.omega

    @property
    def params(self) -> Params:
        """:class:`rftbench.model.Params` ``(gamma, omega)``."""
        return Params(gamma=self.gamma, omega=self.forcing.omega)


def is_problem_file(text) -> bool:
    """True if ``text`` names a problem file (ends with ``.toml``), not a case name."""
    return isinstance(text, (str, Path)) and str(text).strip().lower().endswith(".toml")


# --------------------------------------------------------------------------------------------
# checking helpers
# --------------------------------------------------------------------------------------------
class _Ctx:
    def __init__(self, origin):
        self.origin = str(origin)

    def err(self, msg) -> InputError:
        return InputError(f"{self.origin}: " + str(msg).replace("\r", " ").replace("\n", " "))

    def keys(self, table, allowed, where):
        for k in table:
            if k not in allowed:
                close = difflib.get_close_matches(str(k), allowed, n=1, cutoff=0.6)
                hint = f"; did you mean {close[0]!r}?" if close else ""
                raise self.err(f"unknown key {k!r} in {where}{hint} (known: "
                               f"{', '.join(allowed)})")

    def table(self, value, where):
        if not isinstance(value, dict):
            raise self.err(f"{where} must be a table, got {_tname(value)}")
        return value

    def number(self, value, where):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.err(f"{where} must be a number, got {_tname(value)} {value!r}")
        v = float(value)
        if not math.isfinite(v):
            raise self.err(f"{where} must be finite, got {value!r}")
        return v

    def number_or_expr(self, value, where, consts):
        if isinstance(value, str):
            try:
                expr = parse_expression(value, variables=(), constants=consts)
            except InputError as exc:
                raise self.err(f"{where}: {exc}") from None
            try:
                v = float(expr)
            except (TypeError, ValueError):
                raise self.err(f"{where} = {value!r} is not a number") from None
            if not math.isfinite(v):
                raise self.err(f"{where} = {value!r} is not finite")
            return v
        return self.number(value, where)

    def string(self, value, where):
        if not isinstance(value, str):
            raise self.err(f"{where} must be a string, got {_tname(value)} {value!r}")
        return value.strip()

    def boolean(self, value, where):
        if not isinstance(value, bool):
            raise self.err(f"{where} must be true or false, got {_tname(value)} {value!r}")
        return value

    def integer(self, value, where, lo=1, hi=None):
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.err(f"{where} must be an integer, got {_tname(value)} {value!r}")
        if value < lo or (hi is not None and value > hi):
            rng = f">= {lo}" if hi is None else f"in {lo}..{hi}"
            raise self.err(f"{where} must be {rng}, got {value}")
        return int(value)

    def numbers(self, value, where):
        if not isinstance(value, list):
            raise self.err(f"{where} must be a list of numbers, got {_tname(value)}")
        return [self.number(v, f"{where}[{i}]") for i, v in enumerate(value)]


def _tname(v):
    return {bool: "boolean", int: "integer", float: "number", str: "string", list: "list",
            dict: "table"}.get(type(v), type(v).__name__)


def _sorted(obj):
    if isinstance(obj, dict):
        return {k: _sorted(obj[k]) for k in sorted(obj)}
    if isinstance(obj, (list, tuple)):
        return [_sorted(v) for v in obj]
    return obj


def _normalise_flag(ctx, table, where):
    if "normalise" in table and "normalize" in table:
        raise ctx.err(f"{where}: give 'normalise' or 'normalize', not both")
    for k in ("normalise", "normalize"):
        if k in table:
            return ctx.boolean(table[k], f"{where} {k}")
    return None


# --------------------------------------------------------------------------------------------
# overrides
# --------------------------------------------------------------------------------------------
def _apply_overrides(ctx, data, overrides):
    if not overrides:
        return data
    if not isinstance(overrides, dict):
        raise ctx.err(f"overrides must be a dict, got {_tname(overrides)}")
    data = copy.deepcopy(data)
    consts = data.get("constants", {})
    if not isinstance(consts, dict):
        consts = {}
    known = list(OVERRIDE_KEYS) + [f"constants.{k}" for k in consts]
    for key, value in overrides.items():
        key = str(key)
        if key.startswith("constants."):
            name = key[len("constants."):]
            if name not in consts:
                close = difflib.get_close_matches(name, list(consts), n=1, cutoff=0.6)
                hint = f"; did you mean 'constants.{close[0]}'?" if close else ""
                raise ctx.err(f"override {key!r}: the file defines no constant {name!r}{hint} "
                              f"(constants: {', '.join(consts) or 'none'})")
            data.setdefault("constants", {})[name] = ctx.number(value, f"override {key}")
        elif key in OVERRIDE_KEYS:
            if key == "omega" and isinstance(value, str):
                v = value
            else:
                v = ctx.number(value, f"override {key}")
            params = data.setdefault("parameters", {})
            if not isinstance(params, dict):
                raise ctx.err(f"[parameters] must be a table, got {_tname(params)}")
            params[key] = v
        else:
            close = difflib.get_close_matches(key, known, n=1, cutoff=0.6)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise ctx.err(f"unknown override {key!r}{hint} (known: {', '.join(known)})")
    return data


# --------------------------------------------------------------------------------------------
# forcing forms
# --------------------------------------------------------------------------------------------
def _forcing(ctx, f, omega, consts):
    """Return ``(Forcing, canonical dict)``."""
    ctx.keys(f, _FORCING, "[forcing]")
    forms = [n for n, present in (("kappa0", "kappa0" in f), ("F1/F2", "F1" in f or "F2" in f),
                                  ("[forcing.eigenmodes]", "eigenmodes" in f),
                                  ("[forcing.tabulated]", "tabulated" in f)) if present]
    if not forms:
        raise ctx.err("[forcing] defines no forcing: give exactly one of kappa0 = \"...\", "
                      "F1 = \"...\" / F2 = \"...\", [forcing.eigenmodes] or [forcing.tabulated]")
    if len(forms) > 1:
        raise ctx.err(f"[forcing] defines more than one forcing form ({', '.join(forms)}): "
                      f"give exactly one")
    form = forms[0]
    norm = _normalise_flag(ctx, f, "[forcing]")
    harmonic = ctx.integer(f["harmonic"], "[forcing] harmonic", 1, MAX_HARMONIC) \
        if "harmonic" in f else None
    with_omega = dict(consts, omega=omega)

    if form == "kappa0":
        if norm is not None:
            raise ctx.err("[forcing] normalise applies to the F1/F2 forms (F1/F2 expressions "
                          "or [forcing.tabulated]); kappa0 is taken as is")
        if harmonic is not None:
            raise ctx.err("[forcing] harmonic applies to the F1/F2 forms; with kappa0 write "
                          "the time dependence into the expression")
        text = ctx.string(f["kappa0"], "[forcing] kappa0")
        try:
            forcing = expression_forcing(text, omega, consts)
        except InputError as exc:
            raise ctx.err(f"[forcing] kappa0: {exc}") from None
        return forcing, {"kappa0": text}

    if form == "F1/F2":
        texts = {}
        for k in ("F1", "F2"):
            if k in f:
                v = f[k]
                if isinstance(v, (int, float)) and not isinstance(v, bool):
                    v = repr(ctx.number(v, f"[forcing] {k}"))
                texts[k] = ctx.string(v, f"[forcing] {k}")
        m = harmonic or 1
        try:
            forcing = two_mode_expressions(texts.get("F1"), texts.get("F2"), omega, with_omega,
                                           normalize=bool(norm), harmonic=m)
        except InputError as exc:
            raise ctx.err(f"[forcing] F1/F2: {exc}") from None
        canon = {"F1": texts.get("F1"), "F2": texts.get("F2"), "harmonic": m,
                 "normalize": bool(norm)}
        return forcing, canon

    if form == "[forcing.eigenmodes]":
        if norm is not None or harmonic is not None:
            raise ctx.err("[forcing] normalise/harmonic apply to the F1/F2 forms, not to "
                          "[forcing.eigenmodes] (the rows are the harmonics)")
        e = ctx.table(f["eigenmodes"], "[forcing.eigenmodes]")
        ctx.keys(e, _EIGEN, "[forcing.eigenmodes]")
        if not e:
            raise ctx.err("[forcing.eigenmodes] needs a and/or b")
        mats = {}
        for k in _EIGEN:
            if k in e:
                mats[k] = _matrix(ctx, e[k], f"[forcing.eigenmodes] {k}")
        shapes = {k: v.shape for k, v in mats.items()}
        if len(mats) == 2 and shapes["a"] != shapes["b"]:
            raise ctx.err(f"[forcing.eigenmodes] a and b must have the same shape (rows m, "
                          f"columns k), got {shapes['a']} and {shapes['b']}")
        shape = next(iter(shapes.values()))
        a = mats.get("a", np.zeros(shape))
        b = mats.get("b", np.zeros(shape))
        try:
            forcing = eigenmode_forcing(a, b, omega, label=f"eigenmode forcing {shape}")
        except ValueError as exc:
            raise ctx.err(f"[forcing.eigenmodes]: {exc}") from None
        return forcing, {"eigenmodes": {"a": a.tolist(), "b": b.tolist()}}

    # tabulated
    tab = ctx.table(f["tabulated"], "[forcing.tabulated]")
    ctx.keys(tab, _TABLE, "[forcing.tabulated]")
    norm2 = _normalise_flag(ctx, tab, "[forcing.tabulated]")
    if norm is not None and norm2 is not None:
        raise ctx.err("normalise given both in [forcing] and [forcing.tabulated]: give it once")
    norm = norm2 if norm2 is not None else norm
    if "harmonic" in tab:
        if harmonic is not None:
            raise ctx.err("harmonic given both in [forcing] and [forcing.tabulated]: give it "
                          "once")
        harmonic = ctx.integer(tab["harmonic"], "[forcing.tabulated] harmonic", 1, MAX_HARMONIC)
    if "s" not in tab:
        raise ctx.err("[forcing.tabulated] needs s = [...] (the sample points)")
    if "F1" not in tab and "F2" not in tab:
        raise ctx.err("[forcing.tabulated] needs F1 = [...] and/or F2 = [...]")
    s = ctx.numbers(tab["s"], "[forcing.tabulated] s")
    profiles, canon = {}, {"s": s}
    for k in ("F1", "F2"):
        if k in tab:
            vals = ctx.numbers(tab[k], f"[forcing.tabulated] {k}")
            if len(vals) != len(s):
                raise ctx.err(f"[forcing.tabulated] {k} has {len(vals)} values but s has "
                              f"{len(s)} points")
            try:
                profiles[k] = TabulatedProfile(tuple(s), tuple(vals))
            except InputError as exc:
                raise ctx.err(f"[forcing.tabulated] {k}: {exc}") from None
            canon[k] = vals
        else:
            canon[k] = None
    m = harmonic or 1
    try:
        forcing = two_mode_expressions(profiles.get("F1"), profiles.get("F2"), omega,
                                       normalize=bool(norm), harmonic=m,
                                       label=f"tabulated F1/F2 ({len(s)} points)")
    except InputError as exc:
        raise ctx.err(f"[forcing.tabulated]: {exc}") from None
    canon.update(harmonic=m, normalize=bool(norm))
    return forcing, {"tabulated": canon}


def _matrix(ctx, value, where):
    if not isinstance(value, list) or not value:
        raise ctx.err(f"{where} must be a non-empty list of rows (lists of numbers)")
    rows = value if all(isinstance(r, list) for r in value) else None
    if rows is None:
        if any(isinstance(r, list) for r in value):
            raise ctx.err(f"{where} mixes numbers and rows")
        rows = [value]
    out = [ctx.numbers(r, f"{where} row {i + 1}") for i, r in enumerate(rows)]
    widths = {len(r) for r in out}
    if len(widths) != 1 or 0 in widths:
        raise ctx.err(f"{where}: all rows must have the same, non-zero length, got "
                      f"{[len(r) for r in out]}")
    if len(out) > MAX_HARMONIC or len(out[0]) > _MAX_K:
        raise ctx.err(f"{where}: at most {MAX_HARMONIC} rows (m) and {_MAX_K} columns (k)")
    return np.array(out, dtype=float)


# --------------------------------------------------------------------------------------------
# the problem
# --------------------------------------------------------------------------------------------
def parse_problem(data: dict, overrides: dict | None = None,
                  origin: str = "<problem>") -> ProblemDefinition:
    r"""Build a problem from the content of a problem file (a dict, as from ``tomllib``).

    Parameters
    ----------
    data : dict
        The parsed TOML (see the module docstring for the schema).
    overrides : dict, optional
        ``{"gamma": .., "omega": .., "amplitude": .., "constants.NAME": ..}``, applied before
        building.
    origin : str
        The file name, the first word of every error message; its stem is the default name.

    Returns
    -------
    ProblemDefinition

    Raises
    ------
    InputError
        One line starting with ``origin``.
    """
    ctx = _Ctx(origin)
    ctx.table(data, "the problem file")
    data = _apply_overrides(ctx, data, overrides)
    ctx.keys(data, _TOP, "the top level")

    default_name = Path(ctx.origin).stem if is_problem_file(ctx.origin) else "problem"
    name = ctx.string(data.get("name", default_name), "name") or default_name
    description = ctx.string(data.get("description", ""), "description")

    # constants -------------------------------------------------------------------------
    craw = ctx.table(data.get("constants", {}), "[constants]")
    for k, v in craw.items():
        ctx.number(v, f"[constants] {k}")
    try:
        consts = dict(check_constants(craw, reserved=("s", "t", "omega")))
    except InputError as exc:
        raise ctx.err(f"[constants]: {exc}") from None

    # parameters ------------------------------------------------------------------------
    p = ctx.table(data.get("parameters", {}), "[parameters]")
    ctx.keys(p, _PARAMS, "[parameters]")
    gamma = ctx.number(p.get("gamma", 1.0), "[parameters] gamma")
    if gamma <= -1.0:
        raise ctx.err(f"[parameters] gamma must be > -1 (c_par/c_perp > 0), got {gamma:g}")
    omega = ctx.number_or_expr(p.get("omega", 2.0 * math.pi), "[parameters] omega", consts)
    if omega <= 0.0:
        raise ctx.err(f"[parameters] omega must be > 0, got {omega:g}")
    amplitude = ctx.number(p.get("amplitude", 1.0), "[parameters] amplitude")
    if amplitude <= 0.0:
        raise ctx.err(f"[parameters] amplitude must be > 0, got {amplitude:g}")

    # forcing ---------------------------------------------------------------------------
    if "forcing" not in data:
        raise ctx.err("no [forcing] table: give e.g. [forcing] kappa0 = "
                      "\"cos(2*pi*s)*cos(omega*t)\"")
    f = ctx.table(data["forcing"], "[forcing]")
    forcing, fcanon = _forcing(ctx, f, omega, consts)
    if amplitude != 1.0:
        forcing = forcing.scaled(amplitude)
    if forcing.omega != omega:                        # pragma: no cover - defensive
        raise ctx.err("internal: forcing omega differs from the file's omega")

    # shape -----------------------------------------------------------------------------
    sh = ctx.table(data.get("shape", {}), "[shape]")
    ctx.keys(sh, _SHAPE, "[shape]")
    x0 = [0.0, 0.0]
    if "x0" in sh:
        x0 = ctx.numbers(sh["x0"], "[shape] x0")
        if len(x0) != 2:
            raise ctx.err(f"[shape] x0 must be two numbers [x, y], got {len(x0)}")
    if "theta" in sh:
        if "initial" in sh or "angle" in sh:
            raise ctx.err("[shape]: give either theta = \"...\" or initial (and angle), "
                          "not both")
        text = ctx.string(sh["theta"], "[shape] theta")
        try:
            shape = theta_shape(text, dict(consts, omega=omega), tuple(x0))
        except InputError as exc:
            raise ctx.err(f"[shape] theta: {exc}") from None
        scanon = {"theta": text, "x0": x0}
    else:
        initial = ctx.string(sh.get("initial", "straight"), "[shape] initial")
        if initial not in _INITIAL:
            close = difflib.get_close_matches(initial, _INITIAL, n=1, cutoff=0.5)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise ctx.err(f"[shape] initial must be 'straight' or 'semicircle' (or give "
                          f"theta = \"...\"), got {initial!r}{hint}")
        if initial == "straight":
            angle = ctx.number_or_expr(sh.get("angle", 0.0), "[shape] angle",
                                       dict(consts, omega=omega))
            shape = straight(angle, tuple(x0))
            scanon = {"initial": "straight", "angle": angle, "x0": x0}
        else:
            if "angle" in sh:
                raise ctx.err("[shape] angle applies to initial = \"straight\" only")
            shape = semicircle(tuple(x0))
            scanon = {"initial": "semicircle", "x0": x0}

    # time ------------------------------------------------------------------------------
    tm = ctx.table(data.get("time", {}), "[time]")
    ctx.keys(tm, _TIME, "[time]")
    t_end = None
    if "t_end" in tm:
        t_end = ctx.number(tm["t_end"], "[time] t_end")
        if t_end <= 0.0:
            raise ctx.err(f"[time] t_end must be > 0, got {t_end:g}")
    window = None
    if "window" in tm:
        w = ctx.numbers(tm["window"], "[time] window")
        if len(w) != 2:
            raise ctx.err(f"[time] window must be two numbers [t1, t2], got {len(w)}")
        t1, t2 = w
        hi = t_end if t_end is not None else math.inf
        if not (0.0 <= t1 < t2 <= hi):
            rng = f"[0, t_end = {t_end:g}]" if t_end is not None else "[0, inf)"
            raise ctx.err(f"[time] window [{t1:g}, {t2:g}] must satisfy 0 <= t1 < t2 within "
                          f"{rng}")
        window = (t1, t2)

    source = _sorted({
        "name": name, "description": description,
        "parameters": {"gamma": gamma, "omega": omega, "amplitude": amplitude},
        "constants": consts,
        "forcing": fcanon,
        "shape": scanon,
        "time": {"t_end": t_end, "window": list(window) if window else None},
    })
    return ProblemDefinition(name=name, description=description, forcing=forcing, gamma=gamma,
                             shape=shape, t_end=t_end, window=window, source=source)


def load_problem_file(path, overrides: dict | None = None) -> ProblemDefinition:
    """Read and build a problem file (TOML; schema in the module docstring).

    Parameters
    ----------
    path : str or Path
    overrides : dict, optional
        See :func:`parse_problem`.

    Raises
    ------
    InputError
        One line starting with the file name.
    """
    origin = str(path)
    ctx = _Ctx(origin)
    p = Path(path)
    if not p.exists():
        raise ctx.err("no such problem file")
    if p.is_dir():
        raise ctx.err("is a directory, not a problem file")
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise ctx.err(f"cannot read: {exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ctx.err("not UTF-8 text") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ctx.err(f"malformed TOML: {exc}") from None
    return parse_problem(data, overrides, origin)
