r"""Sweep specifications: a command, fixed options and the axes to vary.

A spec is a small TOML file (or the equivalent dict)::

    name = "convergence-n"                 # optional
    description = "..."                    # optional
    command = "simulate"                   # a runner name (rftbench.sweep.runners)

    [fixed]                                # parameters held fixed
    t_end = 10.0
    window = [5.0, 10.0]

    [axes]                                 # parameters varied: the Cartesian product
    case = ["6", "7"]                      # a list of values ...
    n = { start = 16, factor = 2, num = 5 }            # ... or a range table
    amplitude = { start = 0.05, stop = 2.0, num = 8, log = true }

Range tables (``values`` may also be given in a table: ``{ values = [...] }``):

* ``{start, stop, num}`` — ``num`` evenly spaced values, both ends included;
  with ``log = true``, geometrically spaced (``start``, ``stop`` > 0);
* ``{start, stop, step}`` — ``start, start+step, ...`` up to ``stop`` (included when hit);
* ``{start, factor, num}`` — ``start * factor**i``, ``i < num`` (refinement studies).

Generated floats are rounded to 12 significant digits, so that ``0.1*3`` is ``0.3`` and a
hand-written list and a range give the same store keys.  Points are produced in the order the
axes are written (the last axis varies fastest).  Every point is validated against the
runner's declared parameters before anything runs.
"""
from __future__ import annotations

import itertools
import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from .runners import get_runner
from .._util import InputError

__all__ = ["SweepSpec", "load_spec", "builtin_specs", "MAX_POINTS"]

_TOP_KEYS = ("name", "description", "command", "fixed", "axes")
_RANGE_KEYS = ("values", "start", "stop", "num", "step", "factor", "log")
#: Refuse specs that expand to more points than this.
MAX_POINTS = 100_000


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep specification.

    Attributes
    ----------
    command : str
    fixed : dict
        Raw fixed parameters (as written).
    axes : tuple of (str, tuple)
        Axis name and its expanded raw values, in document order.
    name, description : str
    source : str or None
        Where the spec was read from.
    """

    command: str
    fixed: dict
    axes: tuple
    name: str = ""
    description: str = ""
    source: str | None = None

    @property
    def size(self) -> int:
        return math.prod(len(v) for _, v in self.axes)

    @property
    def axis_names(self) -> list[str]:
        return [a for a, _ in self.axes]

    def points(self) -> list[dict]:
        """Canonical parameter dicts of every point (validated; duplicates rejected)."""
        runner = get_runner(self.command)
        names = self.axis_names
        out, seen = [], {}
        for combo in itertools.product(*(vals for _, vals in self.axes)):
            raw = dict(self.fixed)
            raw.update(zip(names, combo))
            where = _where(self.source)
            p = runner.normalize(raw, where)
            key = repr(sorted(p.items()))
            if key in seen:
                raise InputError(f"{where}two axis values give the same point {p}: "
                                 "remove the duplicate")
            seen[key] = True
            out.append(p)
        return out

    def to_dict(self) -> dict:
        return {"name": self.name, "description": self.description, "command": self.command,
                "fixed": dict(self.fixed), "axes": {a: list(v) for a, v in self.axes}}


def _where(source) -> str:
    return f"{source}: " if source else "spec: "


def _round(v: float) -> float:
    return float(f"{v:.12g}")


def _expand_axis(name, value, where) -> tuple:
    if isinstance(value, list):
        vals = value
    elif isinstance(value, dict):
        unknown = [k for k in value if k not in _RANGE_KEYS]
        if unknown:
            raise InputError(f"{where}axis {name!r}: unknown range key {unknown[0]!r} "
                             f"(allowed: {', '.join(_RANGE_KEYS)})")
        vals = _range(name, value, where)
    else:
        raise InputError(f"{where}axis {name!r} must be a list of values or a range table, "
                         f"got {value!r}")
    if len(vals) == 0:
        raise InputError(f"{where}axis {name!r} is empty")
    return tuple(vals)


def _num(d, k, name, where, integer=False):
    v = d[k]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise InputError(f"{where}axis {name!r}: {k} must be a finite number, got {v!r}")
    if integer and (not isinstance(v, int) or v < 1):
        raise InputError(f"{where}axis {name!r}: {k} must be a positive integer, got {v!r}")
    return v


def _range(name, d, where) -> list:
    keys = set(d)
    if "values" in keys:
        if keys != {"values"}:
            raise InputError(f"{where}axis {name!r}: 'values' cannot be combined with other "
                             "range keys")
        if not isinstance(d["values"], list):
            raise InputError(f"{where}axis {name!r}: values must be a list")
        return d["values"]
    if "log" in keys and not isinstance(d["log"], bool):
        raise InputError(f"{where}axis {name!r}: log must be true or false")
    log = d.get("log", False)
    forms = {frozenset({"start", "stop", "num"}), frozenset({"start", "stop", "step"}),
             frozenset({"start", "factor", "num"})}
    core = frozenset(keys - {"log"})
    if core not in forms:
        raise InputError(f"{where}axis {name!r}: a range needs {{start, stop, num}}, "
                         f"{{start, stop, step}} or {{start, factor, num}}, got "
                         f"{{{', '.join(sorted(keys))}}}")
    start = _num(d, "start", name, where)
    ints = isinstance(d["start"], int)
    if core == {"start", "stop", "num"}:
        stop, num = _num(d, "stop", name, where), _num(d, "num", name, where, integer=True)
        if log:
            if start <= 0 or stop <= 0:
                raise InputError(f"{where}axis {name!r}: a log range needs start, stop > 0")
            vals = np.geomspace(start, stop, num)
        else:
            vals = np.linspace(start, stop, num)
        ints = ints and isinstance(d["stop"], int)
    elif log:
        raise InputError(f"{where}axis {name!r}: log applies to {{start, stop, num}} only")
    elif core == {"start", "stop", "step"}:
        stop, step = _num(d, "stop", name, where), _num(d, "step", name, where)
        if step == 0 or (stop - start) * step < 0:
            raise InputError(f"{where}axis {name!r}: step {step!r} does not lead from "
                             f"{start!r} to {stop!r}")
        count = int(math.floor((stop - start) / step + 1e-9)) + 1
        if count > MAX_POINTS:
            raise InputError(f"{where}axis {name!r}: more than {MAX_POINTS} values")
        vals = start + step * np.arange(count)
        ints = ints and isinstance(d["step"], int)
    else:
        factor, num = _num(d, "factor", name, where), _num(d, "num", name, where, integer=True)
        if factor <= 0 or factor == 1:
            raise InputError(f"{where}axis {name!r}: factor must be > 0 and != 1")
        vals = start * float(factor) ** np.arange(num)
        ints = ints and isinstance(d["factor"], int)
    if ints and all(abs(v - round(v)) <= 1e-9 * max(1.0, abs(v)) for v in vals):
        return [int(round(v)) for v in vals]
    return [_round(float(v)) for v in vals]


def _from_dict(d: dict, source: str | None) -> SweepSpec:
    where = _where(source)
    if not isinstance(d, dict):
        raise InputError(f"{where}a spec must be a table/dict, got {type(d).__name__}")
    for k in d:
        if k not in _TOP_KEYS:
            raise InputError(f"{where}unknown key {k!r} (allowed: {', '.join(_TOP_KEYS)})")
    if "command" not in d:
        raise InputError(f"{where}missing key 'command'")
    command = d["command"]
    if not isinstance(command, str):
        raise InputError(f"{where}command must be a string, got {command!r}")
    runner = get_runner(command)
    fixed = d.get("fixed", {})
    axes_raw = d.get("axes", {})
    for key, val in (("fixed", fixed), ("axes", axes_raw)):
        if not isinstance(val, dict):
            raise InputError(f"{where}{key!r} must be a table, got {val!r}")
    for k in ("name", "description"):
        if k in d and not isinstance(d[k], str):
            raise InputError(f"{where}{k} must be a string")
    for k in fixed:
        runner.check_name(k, where)
    axes = []
    for k, v in axes_raw.items():
        runner.check_name(k, where)
        if k in fixed:
            raise InputError(f"{where}parameter {k!r} is both fixed and an axis")
        axes.append((k, _expand_axis(k, v, where)))
    spec = SweepSpec(command=command, fixed=dict(fixed), axes=tuple(axes),
                     name=d.get("name", "") or (Path(source).stem if source else ""),
                     description=d.get("description", ""), source=source)
    if spec.size > MAX_POINTS:
        raise InputError(f"{where}{spec.size} points exceeds the limit of {MAX_POINTS}")
    spec.points()  # validate every point now
    return spec


def builtin_specs() -> dict[str, str]:
    """Name -> TOML text of the studies shipped in ``rftbench/data/*.toml``."""
    out = {}
    root = resources.files("rftbench") / "data"
    if root.is_dir():
        for entry in sorted(root.iterdir(), key=lambda e: e.name):
            if entry.name.endswith(".toml"):
                out[entry.name[:-5]] = entry.read_text(encoding="utf-8")
    return out


def _parse_toml(text, source) -> dict:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{source}: malformed TOML: {exc}") from None


def load_spec(spec) -> SweepSpec:
    """A :class:`SweepSpec` from a dict, a TOML path, or the name of a built-in spec.

    Parameters
    ----------
    spec : SweepSpec, dict, str or os.PathLike
        A path that exists is read as TOML; otherwise a string is looked up among
        :func:`builtin_specs` (also as ``builtin:NAME``).

    Raises
    ------
    ValueError
        One line, naming the source and the problem.
    """
    if isinstance(spec, SweepSpec):
        return spec
    if isinstance(spec, dict):
        return _from_dict(spec, None)
    if not isinstance(spec, (str, Path)):
        raise InputError(f"a spec must be a dict, a path or a built-in name, got "
                         f"{type(spec).__name__}")
    text = str(spec)
    name = text[len("builtin:"):] if text.startswith("builtin:") else None
    path = Path(text)
    if name is None and path.exists():
        if path.is_dir():
            raise InputError(f"spec {text!r} is a directory, not a TOML file")
        try:
            raw = path.read_bytes().decode("utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError(f"cannot read spec {text!r}: {exc}") from None
        return _from_dict(_parse_toml(raw, text), text)
    builtins = builtin_specs()
    key = name if name is not None else (path.stem if path.suffix == ".toml" and
                                         len(path.parts) == 1 else text)
    if key in builtins:
        return _from_dict(_parse_toml(builtins[key], f"builtin:{key}"), f"builtin:{key}")
    raise InputError(f"spec {text!r} not found (no such file, and no built-in spec of that "
                     f"name; built-ins: {', '.join(builtins) or 'none'})")
