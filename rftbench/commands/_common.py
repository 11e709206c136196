"""Helpers shared by the command modules: argument types, the problem arguments, output."""
from __future__ import annotations

import argparse
import math
import shutil
import textwrap

from .._util import InputError, Status, dumps

__all__ = ["positive_int", "finite_float_arg", "positive_float", "emit", "table",
           "add_collocation_grid", "add_problem_args", "problem_from_args", "fmt_value",
           "status_line", "TABLE_WIDTH", "add_run_guards", "strict_exit", "add_beta_arg",
           "method_with_beta"]

#: Tables are wrapped to this many columns (or the terminal's width if it is narrower).
TABLE_WIDTH = 100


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


def _constant(text):
    name, sep, value = text.partition("=")
    if not sep or not name.strip().isidentifier():
        raise argparse.ArgumentTypeError(f"--const takes NAME=VALUE, got {text!r}")
    return name.strip(), finite_float_arg(f"constant {name.strip()}")(value)


def add_problem_args(p, *, amplitude: bool = True) -> None:
    """The problem of a solving command: ``PROBLEM`` (a case name or a problem file) and the
    overrides ``--amplitude``, ``--gamma``, ``--omega``, ``--const NAME=VALUE``."""
    p.add_argument("problem", metavar="PROBLEM",
                   help="a case name (see `rftbench cases`) or a problem file FILE.toml "
                        "(schema: README, 'Problem files')")
    if amplitude:
        p.add_argument("--amplitude", type=finite_float_arg("amplitude"), default=None,
                       help="multiply the problem's forcing: kappa0 -> A*kappa0 (default 1)")
    p.add_argument("--gamma", type=finite_float_arg("gamma"), default=None,
                   help="drag anisotropy gamma > -1 (default: the problem's; 1 for the cases)")
    p.add_argument("--omega", type=positive_float("omega"), default=None,
                   help="angular frequency of the forcing (default: the problem's; 2 pi for "
                        "the cases)")
    p.add_argument("--const", type=_constant, action="append", default=None, metavar="NAME=VALUE",
                   help="override a [constants] value of a problem file (repeatable)")


def problem_from_args(args):
    """The :class:`rftbench.problem.Problem` named by :func:`add_problem_args` arguments."""
    from ..api import Problem

    return Problem.load(args.problem, amplitude=getattr(args, "amplitude", None),
                        gamma=args.gamma, omega=args.omega,
                        constants=dict(args.const) if args.const else None)


def add_collocation_grid(p, n_default: int, intervals_default: int) -> None:
    """``--n`` (Chebyshev intervals, >= 8), ``--intervals`` (K) and ``--degree`` (d) of the
    periodic collocation, shared by ``periodic`` and ``optimize``."""
    p.add_argument("--n", type=positive_int(8, "n"), default=n_default,
                   help=f"Chebyshev intervals in arclength N (>= 8, default {n_default})")
    p.add_argument("--intervals", type=positive_int(2, "intervals"), default=intervals_default,
                   help=f"collocation intervals per period K (default {intervals_default})")
    p.add_argument("--degree", type=positive_int(1, "degree"), default=3,
                   help="collocation degree d (Radau or Legendre, default 3)")


def emit(result: dict, as_json: bool, human=None) -> None:
    """Print ``result`` as one JSON object, or through ``human(result)`` (default: key table)."""
    if as_json:
        print(dumps(result))
    elif human is not None:
        human(result)
    else:
        print(table([(k, v) for k, v in result.items() if not isinstance(v, (list, dict))],
                    ["key", "value"]))


def fmt_value(v) -> str:
    """A table cell: floats to 10 significant digits (never ``-0``), ``None`` as ``-``,
    lists of numbers joined by commas."""
    if v is None:
        return "-"
    if isinstance(v, Status):
        return v.value
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        if not math.isfinite(v):
            return str(v)
        out = f"{v:.10g}"
        return out[1:] if out.startswith("-") and float(out) == 0.0 else out
    if isinstance(v, (list, tuple)) and all(isinstance(x, (int, float)) for x in v):
        return ", ".join(fmt_value(float(x)) for x in v)
    return str(v)


def table(rows, headers, width: int | None = None) -> str:
    """A plain-text table, at most ``width`` columns wide (default :data:`TABLE_WIDTH`, or the
    terminal's width if narrower): the widest columns are wrapped onto continuation lines."""
    width = width or min(TABLE_WIDTH, shutil.get_terminal_size((TABLE_WIDTH, 24)).columns)
    cells = [[fmt_value(c) for c in r] for r in rows]
    widths = [max([len(h)] + [len(r[i]) for r in cells]) for i, h in enumerate(headers)]
    budget = width - 2 * (len(headers) - 1)
    while sum(widths) > budget:
        i = max(range(len(widths)), key=lambda j: widths[j])
        floor = max(len(headers[i]), 8)
        if widths[i] <= floor:
            break
        widths[i] = max(floor, widths[i] - (sum(widths) - budget))

    def render(row):
        parts = [textwrap.wrap(c, w, break_long_words=True) or [""] for c, w in zip(row, widths)]
        lines = []
        for k in range(max(len(p) for p in parts)):
            lines.append("  ".join((p[k] if k < len(p) else "").ljust(w)
                                   for p, w in zip(parts, widths)).rstrip())
        return lines

    out = render(headers) + ["  ".join("-" * w for w in widths)]
    for r in cells:
        out.extend(render(r))
    return "\n".join(out)


def status_line(r: dict) -> str:
    """``status`` of a result for a table, with the solver's own word beside it and a warning
    when the numbers are not results."""
    st = r.get("status")
    solver = r.get("solver_status")
    text = f"{st} ({solver})" if solver not in (None, "", st) else str(st)
    if not Status.of(st).ok:
        text += "   <-- FAILED: the numbers below are not results"
    return text


def add_run_guards(p, *, large: bool = False) -> None:
    """``--strict`` (exit 1 when the solver fails) and, with ``large``, ``--allow-large``
    (run above the documented size limits: :func:`rftbench.api.simulate`,
    :func:`rftbench.api.collocation_cost`)."""
    p.add_argument("--strict", action="store_true",
                   help="exit with code 1 when the solver fails (default: a failure is data, "
                        "exit 0, status in the output)")
    if large:
        p.add_argument("--allow-large", action="store_true",
                       help="run even above the size limits (~2 GiB estimated memory; for "
                            "simulate also 1e7 fixed steps, 1e6 samples), which are refused "
                            "otherwise")


def strict_exit(args, result) -> int:
    """The exit code of a solving command: 1 with ``--strict`` when ``result`` is not a
    success, else 0."""
    return 1 if getattr(args, "strict", False) and not result.success else 0


def add_beta_arg(p) -> None:
    """``--beta``: the stretching modulus of the penalty formulation."""
    p.add_argument("--beta", type=positive_float("beta"), default=None,
                   help="stretching modulus of the penalty formulation (finite, > 0; default "
                        "1e8); only with --method penalty")


def method_with_beta(method: str, beta):
    """``method`` unchanged without ``beta``; else the class of the formulation ``method``
    whose instances default to ``beta`` (its ``with_beta``); one-line ``InputError`` if the
    formulation has no stretching modulus."""
    if beta is None:
        return method
    from ..formulations import get_formulation

    with_beta = getattr(get_formulation(method), "with_beta", None)
    if with_beta is None:
        raise InputError(f"--beta applies only to a formulation with a stretching modulus "
                         f"(penalty), not to --method {method}")
    return with_beta(beta)
