"""Command-line interface: ``rftbench <command> ...`` (also ``python -m rftbench``).

Each command lives in a module of :mod:`rftbench.commands` exposing ``register(subparsers)``;
the module list is discovered, so adding a command means adding a module.  Every command
prints human-readable tables by default and one JSON object with ``--json``.

Errors: bad input (unknown case, N too small, non-finite values, contradictory flags) prints
one line ``rftbench: error: ...`` on stderr and exits with code 2, without a traceback.
Solver failures are not errors: they are reported as a ``status`` in the output.
"""
from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from . import __version__
from ._util import InputError, interruptible, redirect_fd1_for_good

__all__ = ["main", "build_parser", "UsageError"]


class UsageError(Exception):
    """A command-line usage error (turned into exit code 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, no usage dump
        raise UsageError(message)


class _Help(argparse.HelpFormatter):
    """Help text with the default appended where the text does not state it already."""

    def _get_help_string(self, action):
        text = action.help or ""
        if ("default" not in text and action.default not in (None, False, argparse.SUPPRESS)
                and action.option_strings and action.nargs != 0):
            text += f" (default: {action.default})"
        return text


def build_parser() -> argparse.ArgumentParser:
    from . import commands

    parser = _Parser(prog="rftbench", description="Verification benchmarks for the "
                     "elastohydrodynamics of a swimming filament (Mori & Ohm).")
    parser.add_argument("--version", action="version", version=f"rftbench {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        mod = importlib.import_module(f"{commands.__name__}.{info.name}")
        mod.register(sub)
    for p in _all_parsers(parser):
        p.formatter_class = _Help
    return parser


def _all_parsers(parser):
    yield parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for p in dict.values(action.choices) if isinstance(action.choices, dict) else ():
                yield from _all_parsers(p)


def main(argv=None) -> int:
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        with interruptible():
            rc = args.func(args)
        return int(rc or 0)
    except (UsageError, InputError, ValueError) as exc:
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else exc.__class__.__name__
        print(f"rftbench: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        # The traceback holds the interrupted solver objects; freed now, MUMPS would print its
        # exit banner on stdout.  Keep it until entry() has pointed fd 1 at /dev/null.
        _INTERRUPTED[:] = [exc]
        print("rftbench: interrupted", file=sys.stderr)
        return 130


#: The last interrupt's exception, kept alive until the process exits (see :func:`main`).
_INTERRUPTED: list = []


def entry() -> None:  # pragma: no cover - process entry point
    """Console-script / ``python -m rftbench`` entry: :func:`main`, then exit with its code.

    Before exiting, file descriptor 1 is pointed at ``/dev/null``: MUMPS (inside CasADi)
    prints a banner when its instances are destroyed at interpreter shutdown, after our
    output, which would corrupt ``--json`` on stdout.  Everything of ours is flushed first.
    """
    rc = main()
    redirect_fd1_for_good("devnull")
    _INTERRUPTED.clear()
    sys.exit(rc)


if __name__ == "__main__":  # pragma: no cover
    entry()
