r"""User-defined forcings and shapes from safe expressions and tables.

A user writes the preferred curvature :math:`\kappa_0(s,t)` (or a spatial profile :math:`F(s)`,
or a tangent angle :math:`\theta(s)`) as a short formula, e.g.
``"cos(2*pi*s)*cos(omega*t) + s*(1 - s)*sin(omega*t)"``.  This module turns such text into the
package's objects (:class:`rftbench.model.Profile`, :class:`rftbench.model.Forcing`,
:class:`rftbench.model.Shape`) with *exact* s-derivatives of every order.

Safety
------
User text is never given to ``eval``, ``sympify`` or ``parse_expr``.  :func:`parse_expression`
replaces ``^`` by ``**`` (MATLAB style ``s^2``), parses the text with
``ast.parse(text, mode="eval")`` and walks the syntax tree itself, allowing only

* numbers (``2``, ``0.5``, ``1e-3``),
* the operators ``+ - * / **`` and unary ``+ -`` (``^`` is ``**``, right-associative as in
  Python: ``s^2^3`` is ``s^(2^3)``, not MATLAB's ``(s^2)^3``),
* the names of the variables (``s``, ``t``), of the given constants, ``pi`` and ``e``,
* calls, with positional arguments, of the smooth functions ``sin cos tan exp log sqrt sinh
  cosh tanh asin acos atan`` (also spelled ``arcsin arccos arctan``) and ``atan2(y, x)``.

Anything else (attribute access, subscripts, lambdas, comparisons, keyword arguments, unknown
names such as ``__import__``) raises a one-line :class:`rftbench._util.InputError`.  Non-smooth
functions (``abs``, ``sign``, ``floor``, ``min``, ``max``, ``Heaviside``, ...) are refused on
purpose: the solvers need exact derivatives of every order.  The sympy expression is built from
the walk; only this vetted expression is differentiated (``sympy.diff``) and compiled
(``sympy.lambdify`` with numpy).

Forcing from an expression in s and t
-------------------------------------
The package represents every forcing as a finite sum of harmonics (eq. ``expansion``)

.. math::

    \kappa_0(s,t)=\sum_{m\ge1}A_m(s)\cos(\omega m t)-B_m(s)\sin(\omega m t).

For :math:`\kappa_0` band-limited in :math:`t` the conversion is exact: with :math:`T=2\pi/\omega`
and :math:`M` equispaced samples :math:`t_j=jT/M`,

.. math::

    A_m^{(n)}(s)=\frac2M\sum_{j=0}^{M-1}\partial_s^n\kappa_0(s,t_j)\cos(\omega m t_j),\qquad
    B_m^{(n)}(s)=-\frac2M\sum_{j=0}^{M-1}\partial_s^n\kappa_0(s,t_j)\sin(\omega m t_j),

for :math:`1\le m<M/2`, the s-derivatives :math:`\partial_s^n\kappa_0` being exact (sympy).
:func:`expression_forcing` chooses :math:`M` adaptively (16, 32, ..., 256) until the harmonic
sum reproduces the expression at off-grid times to :math:`10^{-13}\max|\kappa_0|`, and keeps only
harmonics above :math:`10^{-15}\max|\kappa_0|` (so ``cos(omega*t)`` gives one harmonic).

Evaluations are cached (keyed by the derivative order and the bytes of ``s``, in a small
bounded dictionary): the time-steppers call ``forcing.kappa0(s_nodes, t)`` every step with the
same nodes, so after the first step a harmonic costs one dictionary look-up.  Cached arrays are
returned read-only.

This module is at the ground level of the package: it imports only numpy, scipy, sympy, the
standard library, :mod:`rftbench.model` and :mod:`rftbench._util`.
"""
from __future__ import annotations

import ast
import difflib
import math
import threading
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import sympy
from sympy.printing.numpy import NumPyPrinter

from ._util import InputError, finite_float
from .model import Combination, Forcing, Harmonic, Profile, Shape

__all__ = ["parse_expression", "ExpressionProfile", "TabulatedProfile", "expression_forcing",
           "two_mode_expressions", "theta_shape", "FUNCTIONS", "NON_SMOOTH", "MAX_HARMONIC",
           "check_constants"]

#: smooth functions allowed in expressions: name -> (sympy function, number of arguments)
FUNCTIONS: dict[str, tuple] = {
    "sin": (sympy.sin, 1), "cos": (sympy.cos, 1), "tan": (sympy.tan, 1),
    "exp": (sympy.exp, 1), "log": (sympy.log, 1), "sqrt": (sympy.sqrt, 1),
    "sinh": (sympy.sinh, 1), "cosh": (sympy.cosh, 1), "tanh": (sympy.tanh, 1),
    "asin": (sympy.asin, 1), "arcsin": (sympy.asin, 1),
    "acos": (sympy.acos, 1), "arccos": (sympy.acos, 1),
    "atan": (sympy.atan, 1), "arctan": (sympy.atan, 1),
    "atan2": (sympy.atan2, 2), "arctan2": (sympy.atan2, 2),
}

#: refused on purpose (non-smooth: no exact derivatives of every order)
NON_SMOOTH = frozenset({
    "abs", "fabs", "Abs", "sign", "sgn", "floor", "ceil", "ceiling", "round", "trunc", "min",
    "max", "Min", "Max", "minimum", "maximum", "Heaviside", "heaviside", "step", "mod", "fmod",
    "rem", "Piecewise", "piecewise", "where", "clip", "sawtooth", "square", "frac",
})

_BUILTIN_CONSTANTS = {"pi": sympy.pi, "e": sympy.E}
_MAX_TEXT = 4000
_MAX_INT_EXPONENT = 1000

#: largest harmonic index :func:`expression_forcing` can resolve (M = 256 samples per period)
MAX_HARMONIC = 127
_M_START, _M_CAP = 16, 256
_RECON_TOL = 1e-13
_DROP_TOL = 1e-15
_SMOOTH_ORDER = 4

_BINOPS = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b,
           ast.Mult: lambda a, b: a * b, ast.Div: lambda a, b: a / b}
_BINOP_WORDS = {ast.Mod: "'%' (non-smooth)", ast.FloorDiv: "'//' (non-smooth)",
                ast.MatMult: "'@'", ast.LShift: "'<<'", ast.RShift: "'>>'", ast.BitOr: "'|'",
                ast.BitAnd: "'&'", ast.BitXor: "'^'"}
_NODE_WORDS = {ast.Attribute: "attribute access", ast.Subscript: "subscripts",
               ast.Lambda: "lambda", ast.Compare: "comparisons", ast.BoolOp: "'and'/'or'",
               ast.IfExp: "conditional expressions", ast.List: "lists", ast.Tuple: "tuples",
               ast.Dict: "dicts", ast.Set: "sets", ast.ListComp: "comprehensions",
               ast.GeneratorExp: "comprehensions", ast.SetComp: "comprehensions",
               ast.DictComp: "comprehensions", ast.Starred: "starred arguments",
               ast.JoinedStr: "strings", ast.NamedExpr: "assignments (':=')",
               ast.Await: "await", ast.Yield: "yield", ast.Slice: "slices"}


def _symbols(names):
    return {n: sympy.Symbol(n, real=True) for n in names}


def _short(text: str) -> str:
    t = " ".join(str(text).split())
    return t if len(t) <= 80 else t[:77] + "..."


def check_constants(constants, reserved=()) -> tuple:
    """Validate named constants; return them as a sorted tuple of ``(name, float)`` pairs.

    Names must be identifiers, not ``pi``/``e``, not a function name, not in ``reserved``;
    values finite numbers.  Raises a one-line :class:`InputError`.
    """
    if constants is None:
        return ()
    items = constants.items() if isinstance(constants, dict) else tuple(constants)
    out = {}
    for item in items:
        try:
            name, value = item
        except (TypeError, ValueError):
            raise InputError(f"constants must be name -> number pairs, got {item!r}") from None
        if not isinstance(name, str) or not name.isidentifier() or name.startswith("_"):
            raise InputError(f"constant name {name!r} is not a valid name (letters, digits, "
                             f"underscores; not starting with a digit or '_')")
        if name in _BUILTIN_CONSTANTS or name in FUNCTIONS or name in NON_SMOOTH \
                or name in reserved:
            raise InputError(f"constant name {name!r} is reserved")
        if name in out:
            raise InputError(f"constant {name!r} given twice")
        out[name] = finite_float(value, f"constant {name!r}")
    return tuple(sorted(out.items()))


class _Walker:
    """Build a sympy expression from a vetted Python syntax tree."""

    def __init__(self, text, variables, constants):
        self.text = text
        self.vars = _symbols(variables)
        self.consts = dict(constants)
        self.used = set()

    def fail(self, what):
        raise InputError(f"expression {_short(self.text)!r}: {what}")

    def allowed(self):
        return list(self.vars) + list(self.consts) + list(_BUILTIN_CONSTANTS) + list(FUNCTIONS)

    def unknown(self, name):
        if name == "t" and "s" in self.vars:
            self.fail("'t' is not allowed here: this is a function of s only")
        allowed = self.allowed()
        close = difflib.get_close_matches(name, allowed, n=1, cutoff=0.5)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        self.fail(f"unknown name {name!r}{hint} (allowed: {', '.join(allowed)})")

    def non_smooth(self, name):
        self.fail(f"{name!r} is not allowed: non-smooth functions (abs, sign, floor, ceil, min, "
                  f"max, Heaviside, ...) have no exact derivatives of every order")

    def visit(self, node):
        if isinstance(node, ast.Expression):
            return self.visit(node.body)
        if isinstance(node, ast.Constant):
            v = node.value
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                self.fail(f"only numbers are allowed as literals, got {v!r}")
            if isinstance(v, int):
                return sympy.Integer(v)
            if not math.isfinite(v):
                self.fail(f"non-finite number {v!r}")
            return sympy.Float(v)
        if isinstance(node, ast.BinOp):
            op = type(node.op)
            if op in _BINOP_WORDS:
                self.fail(f"operator {_BINOP_WORDS[op]} is not allowed (allowed: + - * / ** ^)")
            a, b = self.visit(node.left), self.visit(node.right)
            if op is ast.Pow:
                if b.is_Integer and abs(int(b)) > _MAX_INT_EXPONENT:
                    self.fail(f"integer exponent {int(b)} too large (|n| <= {_MAX_INT_EXPONENT})")
                if a.is_Number and b.is_Number and a != 0:
                    # the size of a numeric power before sympy computes it (exactly, for
                    # integers: ((10**1000)**1000)**1000 would take all memory)
                    mag = float(b) * math.log10(abs(float(a))) if abs(float(a)) < math.inf \
                        else math.inf
                    if not mag <= 308.0:
                        self.fail("number too large (beyond double precision)")
                return a ** b
            if op is ast.Div and b == 0:
                self.fail("division by zero")
            return _BINOPS[op](a, b)
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.USub):
                return -self.visit(node.operand)
            if isinstance(node.op, ast.UAdd):
                return self.visit(node.operand)
            self.fail("only unary + and - are allowed")
        if isinstance(node, ast.Name):
            n = node.id
            if n in self.vars:
                return self.vars[n]
            if n in self.consts:
                self.used.add(n)
                return sympy.Float(self.consts[n])
            if n in _BUILTIN_CONSTANTS:
                return _BUILTIN_CONSTANTS[n]
            if n in FUNCTIONS:
                self.fail(f"{n!r} is a function: call it, e.g. {n}(s)")
            if n in NON_SMOOTH:
                self.non_smooth(n)
            self.unknown(n)
        if isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name):
                what = _NODE_WORDS.get(type(node.func), "calls of anything but a function name")
                self.fail(f"{what} not allowed")
            name = node.func.id
            if name in NON_SMOOTH:
                self.non_smooth(name)
            if name not in FUNCTIONS:
                if name in self.vars or name in self.consts or name in _BUILTIN_CONSTANTS:
                    self.fail(f"{name!r} is not a function")
                self.unknown(name)
            if node.keywords:
                self.fail(f"keyword arguments are not allowed (in the call of {name!r})")
            if any(isinstance(a, ast.Starred) for a in node.args):
                self.fail(f"starred arguments are not allowed (in the call of {name!r})")
            fn, nargs = FUNCTIONS[name]
            if len(node.args) != nargs:
                self.fail(f"{name} takes {nargs} argument{'s' if nargs > 1 else ''}, "
                          f"got {len(node.args)}")
            return fn(*[self.visit(a) for a in node.args])
        what = _NODE_WORDS.get(type(node), type(node).__name__)
        self.fail(f"{what} not allowed (only numbers, + - * / **, names and smooth functions)")


def _parse(text, variables, constants):
    if not isinstance(text, str):
        raise InputError(f"expression must be a string, got {text!r}")
    if len(text) > _MAX_TEXT:
        raise InputError(f"expression too long ({len(text)} > {_MAX_TEXT} characters)")
    variables = tuple(variables)
    for v in variables:
        if v in _BUILTIN_CONSTANTS or v in FUNCTIONS:
            raise InputError(f"variable name {v!r} is reserved")
    consts = check_constants(constants, reserved=variables)
    src = text.replace("^", "**").replace("\r", " ").replace("\n", " ").replace("\t", " ")
    if not src.strip():
        raise InputError("expression is empty")
    try:
        tree = ast.parse(src.strip(), mode="eval")
    except SyntaxError as exc:
        where = f" at column {exc.offset}" if exc.offset else ""
        raise InputError(f"expression {_short(text)!r}: syntax error{where}: "
                         f"{' '.join(str(exc.msg).split())}") from None
    except (RecursionError, MemoryError, ValueError) as exc:
        raise InputError(f"expression {_short(text)!r}: cannot parse ({type(exc).__name__})") \
            from None
    w = _Walker(text, variables, consts)
    try:
        expr = w.visit(tree)
    except RecursionError:
        raise InputError(f"expression {_short(text)!r}: nested too deeply") from None
    if expr.has(sympy.zoo, sympy.nan, sympy.oo, -sympy.oo):
        raise InputError(f"expression {_short(text)!r}: not finite (division by zero?)")
    if expr.has(sympy.I):
        raise InputError(f"expression {_short(text)!r}: complex-valued")
    big = 10 ** 300
    for a in expr.atoms(sympy.Rational):
        if abs(a.p) > big or a.q > big:
            raise InputError(f"expression {_short(text)!r}: a number is too large for floating "
                             f"point")
    for a in expr.atoms(sympy.Float):
        if not math.isfinite(float(a)):
            raise InputError(f"expression {_short(text)!r}: a number is not finite")
    used = tuple((n, v) for n, v in consts if n in w.used)
    return expr, used


def parse_expression(text, variables=("s", "t"), constants: dict | None = None) -> sympy.Expr:
    r"""Parse user text into a sympy expression, safely.

    Parameters
    ----------
    text : str
        The formula, e.g. ``"cos(2*pi*s)*cos(omega*t) + s^2"`` (``^`` means ``**``).
    variables : sequence of str
        Free variables, default ``("s", "t")``; they become real sympy symbols of those names.
    constants : dict, optional
        Named numbers (e.g. ``{"omega": 6.28, "q": 3.0}``), substituted as floats.

    Returns
    -------
    sympy.Expr

    Raises
    ------
    InputError
        One line naming the problem: syntax error, unknown name (with a "did you mean"),
        non-smooth function, disallowed syntax (attributes, subscripts, lambda, keyword
        arguments, ...), wrong number of arguments, a non-finite or complex constant result.
    """
    return _parse(text, variables, constants)[0]


# --------------------------------------------------------------------------------------------
# compiled functions (module caches: profiles keep only text and numbers, so they pickle)
# --------------------------------------------------------------------------------------------
def _as_float(value, shape):
    """The lambdified result as a float array of ``shape`` (constants broadcast)."""
    out = np.asarray(value)
    if np.iscomplexobj(out):
        with np.errstate(invalid="ignore"):
            bad = ~np.isfinite(out) | (out.imag != 0)
        out = np.where(bad, np.nan, out.real)
    out = out.astype(float, copy=False)
    if out.shape != shape:
        out = np.broadcast_to(out, shape)
    return np.array(out, dtype=float)     # a fresh, writeable, contiguous array


class _FullPrecisionPrinter(NumPyPrinter):
    """NumPy code printer writing floats with all 17 digits (sympy's default prints 15, so
    ``3*pi`` given as a float constant would lose ~1e-15 relative)."""

    def _print_Float(self, expr):
        return repr(float(expr))


def _lambdify(args, expr):
    fn = sympy.lambdify(args, expr, modules="numpy", printer=_FullPrecisionPrinter)

    def call(*a):
        with np.errstate(all="ignore"):
            return fn(*a)
    return call


@lru_cache(maxsize=512)
def _compiled(text, variables, constants, deriv):
    """Compiled ``d^deriv/ds^deriv`` of the expression (``s`` the first variable)."""
    expr, _ = _parse(text, variables, constants)
    syms = _symbols(variables)
    d = sympy.diff(expr, syms[variables[0]], deriv) if deriv else expr
    return _lambdify([syms[v] for v in variables], d)


class _BoundedCache:
    """A small FIFO-bounded dict of evaluations keyed by ``(deriv, shape, bytes of s)``."""

    __slots__ = ("data", "size", "lock")

    def __init__(self, size=32):
        self.data, self.size, self.lock = {}, size, threading.Lock()

    @staticmethod
    def key(s, deriv):
        return (deriv, s.shape, s.tobytes())

    def get(self, key):
        return self.data.get(key)

    def put(self, key, value):
        with self.lock:
            if len(self.data) >= self.size:
                self.data.pop(next(iter(self.data)), None)
            self.data[key] = value
        return value


def _readonly(a):
    a.flags.writeable = False
    return a


def _check_finite(values, what, where):
    if not np.all(np.isfinite(values)):
        raise InputError(f"{what} is not finite on [0, 1] ({where}); it must be smooth there")


_CHECK_S = np.concatenate([np.linspace(0.0, 1.0, 41), [1e-8, 1 - 1e-8, 0.1234567, 0.7654321,
                                                       0.5 - 1e-9, 0.5 + 1e-9]])


def _check_s_smooth(fn_of_deriv, s, what, t=None):
    """Values and s-derivatives up to order 4 finite at ``s`` (and times ``t``)."""
    for n in range(_SMOOTH_ORDER + 1):
        v = fn_of_deriv(n)
        if not np.all(np.isfinite(v)):
            bad = np.argwhere(~np.isfinite(np.atleast_1d(v)))[0]
            sv = np.broadcast_to(s, np.shape(v))[tuple(bad)] if np.ndim(v) else float(s)
            at = f"at s = {float(sv):.6g}"
            if t is not None:
                at += f", t = {float(np.broadcast_to(t, np.shape(v))[tuple(bad)]):.6g}"
            name = what if n == 0 else f"d^{n}/ds^{n} of {what}"
            raise InputError(f"{name} is not finite {at}: it must be smooth (finite with "
                             f"finite derivatives up to order {_SMOOTH_ORDER}) on [0, 1]")


# --------------------------------------------------------------------------------------------
# profiles
# --------------------------------------------------------------------------------------------
class _CachedProfile(Profile):
    """Mix-in: evaluations cached per instance; pickles by its dataclass fields only."""

    def _state(self):
        st = self.__dict__.get("_st")
        if st is None:
            st = self._build()
            object.__setattr__(self, "_st", st)
        return st

    def _eval(self, s, n):
        st = self._state()
        cache = st["cache"]
        key = (n, s.shape, s.tobytes())
        hit = cache.data.get(key)
        if hit is not None:
            return hit
        return cache.put(key, _readonly(self._compute(st, s, n)))

    def __reduce__(self):
        from dataclasses import fields
        return (type(self), tuple(getattr(self, f.name) for f in fields(self)))


@dataclass(frozen=True, repr=False)
class ExpressionProfile(_CachedProfile):
    r"""A profile :math:`F(s)` given by an expression in ``s``, with exact derivatives.

    :math:`F^{(n)}` is ``sympy.diff(F, s, n)``, compiled with numpy.  Results are float arrays
    of the shape of ``np.asarray(s)`` (also for a constant expression), cached, read-only.

    Parameters
    ----------
    text : str
        The expression, e.g. ``"cos(q*pi*s) + s^2"``.
    constants : dict or tuple of (name, value), optional
        Named numbers; stored as a sorted tuple of the pairs the expression uses, so equal
        profiles compare and hash equal.

    Raises
    ------
    InputError
        Unsafe or unknown syntax (see :func:`parse_expression`), a ``t`` in the text, or a
        value or derivative (orders 0..4) that is not finite on [0, 1].
    """

    text: str
    constants: tuple = ()

    def __post_init__(self):
        _, used = _parse(self.text, ("s",), self.constants)
        object.__setattr__(self, "constants", used)
        st = self._state()
        _check_s_smooth(lambda n: self._compute(st, _CHECK_S, n), _CHECK_S,
                        f"profile {_short(self.text)!r}")

    def _build(self):
        return {"cache": _BoundedCache(32)}

    def _compute(self, st, s, n):
        return _as_float(_compiled(self.text, ("s",), self.constants, n)(s), s.shape)

    def label(self):
        if self.constants:
            return f"{self.text} [{', '.join(f'{k}={v:g}' for k, v in self.constants)}]"
        return self.text


@dataclass(frozen=True, repr=False)
class TabulatedProfile(_CachedProfile):
    r"""A profile given by samples :math:`(s_i, F_i)`: the quintic interpolating spline.

    ``scipy.interpolate.make_interp_spline(s, F, k=5)`` (not-a-knot ends); derivatives
    ``spline(s, nu=n)`` for :math:`n\le5`, zero beyond (a quintic is piecewise of degree 5).
    Derivatives above the third are only piecewise continuous across the knots.

    Parameters
    ----------
    s : tuple of float
        Strictly increasing, finite, covering [0, 1] (``s[0] <= 0``, ``s[-1] >= 1``), at
        least 8 points.
    values : tuple of float
        Finite samples :math:`F_i`, as many as ``s``.
    """

    s: tuple
    values: tuple

    MIN_POINTS = 8

    def __post_init__(self):
        try:
            s = np.asarray(self.s, dtype=float)
            v = np.asarray(self.values, dtype=float)
        except (TypeError, ValueError):
            raise InputError("tabulated profile: s and values must be lists of numbers") from None
        if s.ndim != 1 or v.ndim != 1:
            raise InputError("tabulated profile: s and values must be flat lists of numbers")
        if s.size != v.size:
            raise InputError(f"tabulated profile: s has {s.size} points but the values "
                             f"{v.size}")
        if s.size < self.MIN_POINTS:
            raise InputError(f"tabulated profile: {s.size} points, at least {self.MIN_POINTS} "
                             f"needed (quintic spline)")
        if not (np.all(np.isfinite(s)) and np.all(np.isfinite(v))):
            raise InputError("tabulated profile: s and values must be finite")
        if np.any(np.diff(s) <= 0):
            i = int(np.argmax(np.diff(s) <= 0))
            raise InputError(f"tabulated profile: s must be strictly increasing (s[{i}] = "
                             f"{s[i]:g}, s[{i + 1}] = {s[i + 1]:g})")
        if s[0] > 0.0 or s[-1] < 1.0:
            raise InputError(f"tabulated profile: s must cover [0, 1], got [{s[0]:g}, "
                             f"{s[-1]:g}]")
        object.__setattr__(self, "s", tuple(float(x) for x in s))
        object.__setattr__(self, "values", tuple(float(x) for x in v))

    def _build(self):
        from scipy.interpolate import make_interp_spline

        spl = make_interp_spline(np.asarray(self.s), np.asarray(self.values), k=5)
        return {"cache": _BoundedCache(32), "spline": spl}

    def _compute(self, st, s, n):
        if n > 5:
            return np.zeros(s.shape)
        return _as_float(st["spline"](s, nu=n), s.shape)

    def label(self):
        return f"tabulated({len(self.s)} points)"


# --------------------------------------------------------------------------------------------
# forcing from an expression in s and t
# --------------------------------------------------------------------------------------------
class _DFTSampler:
    r"""All harmonics of :math:`\partial_s^n\kappa_0` at given ``s`` from M time samples."""

    def __init__(self, text, constants, omega, M):
        self.text, self.constants, self.omega, self.M = text, constants, omega, M
        T = 2.0 * math.pi / omega
        j = np.arange(M)
        self.t = j * T / M
        H = M // 2 - 1
        mj = np.outer(j, np.arange(1, H + 1)) % M          # exact phase 2 pi m j / M
        self.C = np.cos(2.0 * math.pi * mj / M) * (2.0 / M)   # (M, H)
        self.S = -np.sin(2.0 * math.pi * mj / M) * (2.0 / M)
        self.cache = _BoundedCache(32)

    def samples(self, s, n):
        """:math:`\\partial_s^n\\kappa_0(s, t_j)`, shape ``s.shape + (M,)``."""
        fn = _compiled(self.text, ("s", "t"), self.constants, n)
        shape = s.shape + (self.M,)
        return _as_float(fn(s[..., None], self.t), shape)

    def coefficients(self, s, n):
        """``(A, B)``, each of shape ``(H,) + s.shape`` (read-only, cached)."""
        key = (n, s.shape, s.tobytes())
        hit = self.cache.data.get(key)
        if hit is not None:
            return hit
        K = self.samples(s, n)
        A = np.ascontiguousarray(np.moveaxis(K @ self.C, -1, 0))
        B = np.ascontiguousarray(np.moveaxis(K @ self.S, -1, 0))
        return self.cache.put(key, (_readonly(A), _readonly(B)))


@lru_cache(maxsize=64)
def _sampler(text, constants, omega, M):
    return _DFTSampler(text, constants, omega, M)


@dataclass(frozen=True, repr=False)
class _DFTHarmonicProfile(Profile):
    r"""One sampled harmonic coefficient :math:`A_m` or :math:`B_m` of an expression forcing.

    .. math::

        A_m^{(n)}(s)=\frac2M\sum_j\partial_s^n\kappa_0(s,t_j)\cos(\omega m t_j),\quad
        B_m^{(n)}(s)=-\frac2M\sum_j\partial_s^n\kappa_0(s,t_j)\sin(\omega m t_j),\quad
        t_j=\frac{jT}{M}.

    All harmonics of one expression share one cached sampler, so a time step evaluates the
    expression at most once per derivative order and node set.
    """

    text: str
    constants: tuple
    omega: float
    m: int
    which: str
    M: int

    def _eval(self, s, n):
        A, B = _sampler(self.text, self.constants, self.omega, self.M).coefficients(s, n)
        return (A if self.which == "A" else B)[self.m - 1]

    def label(self):
        return f"{self.which}_{self.m}[{_short(self.text)}]"


def _reconstruct(A, B, omega, t):
    m = np.arange(1, A.shape[0] + 1)
    ph = omega * np.outer(m, t)                      # (H, nt)
    return np.einsum("hs,ht->st", A, np.cos(ph)) - np.einsum("hs,ht->st", B, np.sin(ph))


def expression_forcing(text, omega, constants=None, label: str = "") -> Forcing:
    r"""The forcing :math:`\kappa_0(s,t)` given by an expression in ``s`` and ``t``.

    Converted exactly into harmonics (eq. ``expansion``) by an M-point DFT in time, see the
    module docstring; the s-derivatives are exact (sympy).  The expression is taken as is
    (never normalised).

    Parameters
    ----------
    text : str
        E.g. ``"cos(2*pi*s)*cos(omega*t) + s*(1 - s)*sin(omega*t)"``; ``omega`` is known.
    omega : float
        Angular frequency :math:`\omega>0`; the expression must be :math:`T=2\pi/\omega`
        periodic in ``t``.
    constants : dict, optional
        Named numbers usable in the expression (not ``omega``, which is the argument).
    label : str
        Forcing label (default: ``"kappa0 = <text>"``).

    Returns
    -------
    Forcing
        Harmonics :math:`m\ge1` whose coefficients exceed :math:`10^{-15}\max|\kappa_0|`.

    Raises
    ------
    InputError
        Unsafe/unknown syntax; not T-periodic; a non-zero time mean (the m = 0 harmonic: a
        Forcing is a sum over m >= 1); non-finite values or s-derivatives (orders 0..4) on
        [0, 1]; not resolved by 127 harmonics.
    """
    omega = finite_float(omega, "omega")
    if omega <= 0.0:
        raise InputError(f"omega must be > 0, got {omega:g}")
    consts = dict(check_constants(constants))
    if "omega" in consts:
        raise InputError("constant 'omega' is reserved: it is the forcing frequency argument")
    consts["omega"] = omega
    _, used = _parse(text, ("s", "t"), consts)
    what = f"kappa0 = {_short(text)!r}"
    T = 2.0 * math.pi / omega

    def f(n, s, t):
        return _as_float(_compiled(text, ("s", "t"), used, n)(s, t), np.broadcast(s, t).shape)

    # smoothness and finiteness on [0, 1] x one period
    ss = _CHECK_S[:, None]
    tt = np.concatenate([np.arange(16), np.arange(4) + 0.29])[None, :] * T / 16
    _check_s_smooth(lambda n: f(n, ss, tt), ss, what, tt)

    # periodicity
    tp = np.array([0.0, 0.137, 0.5, 0.771]) * T
    v0, v1 = f(0, ss, tp[None, :]), f(0, ss, tp[None, :] + T)
    scale0 = max(float(np.max(np.abs(v0))), float(np.max(np.abs(f(0, ss, tt)))))
    if np.max(np.abs(v1 - v0)) > 1e-9 * max(scale0, 1e-300):
        raise InputError(f"{what} is not periodic in t with period T = 2 pi/omega = {T:.6g} "
                         f"(omega = {omega:.6g}): kappa0(s, t + T) != kappa0(s, t)")

    # adaptive number of samples
    sc = np.linspace(0.0, 1.0, 21)
    M = _M_START
    while True:
        smp = _DFTSampler(text, used, omega, M)
        toff = (np.arange(M) + 0.37) * T / M
        ok, scales, coeffs = True, [], []
        for n in range(3):
            K = smp.samples(sc, n)                          # (21, M)
            A, B = (K @ smp.C).T, (K @ smp.S).T             # (H, 21)
            mean = K.mean(axis=1)
            direct = f(n, sc[:, None], toff[None, :])
            scale = max(float(np.max(np.abs(K))), float(np.max(np.abs(direct))))
            scales.append(scale)
            coeffs.append((A, B, mean))
            err = np.max(np.abs(_reconstruct(A, B, omega, toff) + mean[:, None] - direct))
            if err > _RECON_TOL * scale:
                ok = False
                break
        if ok:
            break
        if M >= _M_CAP:
            raise InputError(f"{what} is not resolved by {MAX_HARMONIC} harmonics in t "
                             f"(M = {_M_CAP} samples per period T = {T:.6g}); is it "
                             f"band-limited / smooth in t?")
        M *= 2

    A0, B0, mean0 = coeffs[0]
    if np.max(np.abs(mean0)) > 1e-12 * max(scales[0], 1e-300):
        raise InputError(f"{what} has a non-zero time mean over a period (max |mean| = "
                         f"{np.max(np.abs(mean0)):.3g}): the package's Forcing is a sum of "
                         f"harmonics m >= 1 (eq. expansion); subtract the mean")
    if scales[0] == 0.0 and scales[1] == 0.0:
        return Forcing((), omega, label or f"kappa0 = {text}")
    # drop negligible coefficients: each below 1e-15 of the scale, or the smallest ones while
    # their root-sum-square stays below the reconstruction tolerance (rounding of the sampled
    # phases of high harmonics leaves ~1e-15 noise in every coefficient)
    H = A0.shape[0]
    mag = np.zeros((H, 2))
    for n, (A, B, _) in enumerate(coeffs):
        sc_n = max(scales[n], 1e-300)
        mag[:, 0] = np.maximum(mag[:, 0], np.max(np.abs(A), axis=1) / sc_n)
        mag[:, 1] = np.maximum(mag[:, 1], np.max(np.abs(B), axis=1) / sc_n)
    flat = mag.ravel()
    order = np.argsort(flat, kind="stable")
    keep = np.ones(flat.size, dtype=bool)
    keep[order[np.sqrt(np.cumsum(flat[order] ** 2)) <= _RECON_TOL]] = False
    keep[flat <= _DROP_TOL] = False
    keep = keep.reshape(H, 2)
    zero = Combination(())
    hs = []
    for m in range(1, H + 1):
        if keep[m - 1].any():
            A = _DFTHarmonicProfile(text, used, omega, m, "A", M) if keep[m - 1, 0] else zero
            B = _DFTHarmonicProfile(text, used, omega, m, "B", M) if keep[m - 1, 1] else zero
            hs.append(Harmonic(m, A, B))
    return Forcing(tuple(hs), omega, label or f"kappa0 = {text}")


# --------------------------------------------------------------------------------------------
# two-mode forcing and shapes
# --------------------------------------------------------------------------------------------
def _profile(F, constants, what):
    if F is None:
        return Combination(())
    if isinstance(F, Profile):
        return F
    if isinstance(F, (int, float)) and not isinstance(F, bool):
        F = repr(float(F))
    if not isinstance(F, str):
        raise InputError(f"{what} must be an expression (string) or a Profile, got {F!r}")
    return ExpressionProfile(F, check_constants(constants))


def two_mode_expressions(F1, F2, omega, constants=None, normalize: bool = False,
                         harmonic: int = 1, label: str = "") -> Forcing:
    r""":math:`\kappa_0 = F_1(s)\cos(m\omega t) + F_2(s)\sin(m\omega t)` (eq. ``kap0_form``).

    In the harmonic convention :math:`A_m = F_1`, :math:`B_m = -F_2`.

    Parameters
    ----------
    F1, F2 : str, Profile or None
        Expressions in ``s`` (-> :class:`ExpressionProfile`), profiles (e.g.
        :class:`TabulatedProfile`), or ``None`` for zero.
    omega : float
        Base angular frequency.
    constants : dict, optional
        Named numbers for the expressions.
    normalize : bool
        Scale each of :math:`F_1, F_2` to unit :math:`L^2(0,1)` norm (the paper's choice,
        Sec. ``subsec:swim_num``); a zero profile stays zero.  Default False.
    harmonic : int
        The harmonic index :math:`m\ge1` (default 1).
    """
    P1 = _profile(F1, constants, "F1")
    P2 = _profile(F2, constants, "F2")
    if normalize:
        P1, P2 = P1.normalized(), P2.normalized()
    m = harmonic
    if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or m < 1:
        raise InputError(f"harmonic must be an integer >= 1, got {harmonic!r}")
    omega = finite_float(omega, "omega")
    if omega <= 0.0:
        raise InputError(f"omega must be > 0, got {omega:g}")
    return Forcing((Harmonic(int(m), P1, -1.0 * P2),), omega,
                   label or f"F1={P1.label()}, F2={P2.label()}"
                   + (f", m={m}" if m != 1 else ""))


def theta_shape(text, constants=None, X0=(0.0, 0.0)) -> Shape:
    r"""Initial shape with tangent angle :math:`\theta(s)` given by an expression in ``s``.

    :math:`\mathbf X(s)=\mathbf X_0+\int_0^s(\cos\theta,\sin\theta)` (eq. ``Xparam``);
    the curvature :math:`\theta_s` and higher derivatives are exact.
    """
    try:
        x0 = tuple(finite_float(x, "X0 component") for x in X0)
    except TypeError:
        raise InputError(f"X0 must be two numbers, got {X0!r}") from None
    if len(x0) != 2:
        raise InputError(f"X0 must be two numbers, got {X0!r}")
    return Shape(ExpressionProfile(text, check_constants(constants)), x0, f"theta = {text}")
