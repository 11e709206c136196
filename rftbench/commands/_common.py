"""Helpers shared by the command modules: argument types and output."""
from __future__ import annotations

import argparse
import json
import math

import numpy as np

__all__ = ["positive_int", "finite_float_arg", "positive_float", "emit", "jsonable", "table",
           "add_collocation_grid"]


def positive_int(minimum: int = 1, name: str = "value"):
    def conv(text):
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be an integer, got {text!r}") from None
        if v < minimum:
            raise argparse.ArgumentTypeError(f"{name} must be >= {minimum}, got {v}")
        return v
    return conv


def finite_float_arg(name: str = "value"):
    def conv(text):
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"{name} must be finite, got {text!r}")
        return v
    return conv


def positive_float(name: str = "value"):
    base = finite_float_arg(name)

    def conv(text):
        v = base(text)
        if v <= 0:
            raise argparse.ArgumentTypeError(f"{name} must be > 0, got {v:g}")
        return v
    return conv


def add_collocation_grid(p, n_default: int, intervals_default: int) -> None:
    """``--n`` (Chebyshev intervals, >= 8), ``--intervals`` (K) and ``--degree`` (d) of the
    periodic collocation, shared by ``periodic`` and ``optimize``."""
    p.add_argument("--n", type=positive_int(8, "n"), default=n_default,
                   help=f"Chebyshev intervals in arclength N (>= 8, default {n_default})")
    p.add_argument("--intervals", type=positive_int(2, "intervals"), default=intervals_default,
                   help=f"collocation intervals per period K (default {intervals_default})")
    p.add_argument("--degree", type=positive_int(1, "degree"), default=3,
                   help="collocation degree d (Radau or Legendre, default 3)")


def jsonable(obj):
    """Convert numpy scalars/arrays recursively; non-finite floats become ``None``."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer, int)):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        f = float(obj)
        return f if math.isfinite(f) else None
    return obj


def emit(result: dict, as_json: bool, human=None) -> None:
    """Print ``result`` as one JSON object, or through ``human(result)`` (default: key table)."""
    if as_json:
        print(json.dumps(jsonable(result), allow_nan=False))
    elif human is not None:
        human(result)
    else:
        print(table([(k, v) for k, v in result.items() if not isinstance(v, (list, dict))],
                    ["key", "value"]))


def _fmt(v):
    if isinstance(v, float):
        return f"{v:.10g}"
    return str(v)


def table(rows, headers) -> str:
    """A plain-text table."""
    cells = [[_fmt(c) for c in r] for r in rows]
    widths = [max([len(h)] + [len(r[i]) for r in cells]) for i, h in enumerate(headers)]
    line = "  ".join(h.ljust(w) for h, w in zip(headers, widths))
    sep = "  ".join("-" * w for w in widths)
    body = ["  ".join(c.ljust(w) for c, w in zip(r, widths)) for r in cells]
    return "\n".join([line, sep] + body)
