"""Command-line interface: ``rftbench <command> ...`` (also ``python -m rftbench``).

Each command lives in a module of :mod:`rftbench.commands` exposing ``register(subparsers)``;
the module list is discovered, so adding a command means adding a module.  Every command
prints human-readable tables by default and one JSON object with ``--json``.

Errors: bad input (unknown case, N too small, non-finite values, contradictory flags: an
:class:`~rftbench._util.InputError`) prints one line ``rftbench: error: ...`` on stderr and
exits with code 2, without a traceback; any other exception is a bug: one line pointing at
``--debug`` (exit 1).  Solver failures are not errors: they are reported as a ``status`` in
the output (exit 0; 1 with ``--strict``).  Ctrl-C: one line, exit 130.
"""
from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import signal
import sys
import threading

from ._blas import limited_blas, pin_blas_env  # numpy-free


def _pin_blas() -> None:
    """Pin the BLAS/OpenMP thread variables to :func:`rftbench._blas.blas_threads` (1 unless
    ``RFTBENCH_BLAS_THREADS`` says otherwise; where the user has not set them) for every
    command; must run before numpy is imported (OpenBLAS reads them when it loads).

    The report's sections run in a pool of single-threaded workers; its serial path
    (``--jobs 1``, a one-core machine) ran multi-threaded OpenBLAS on the small dense solves
    of the collocation sections, which costs CPU without saving wall time (measured: the
    periodic section, quick, 46.7 s -> 20.0 s CPU at load 5) and gave round-off different
    from the pool's; the other commands solve the same small systems (``periodic``: case 6 at
    N = K = 16 0.236 -> 0.059 s CPU).  A bad ``RFTBENCH_BLAS_THREADS`` is left to the command,
    which refuses it in one line (exit 2).
    """
    try:
        pin_blas_env()
    except ValueError:
        pass


_pin_blas()

from . import __version__  # noqa: E402  (after the BLAS threads are pinned)
from ._util import InputError, interruptible, redirect_fd1_for_good  # noqa: E402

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
    parser.add_argument("--debug", action="store_true",
                        help="show the traceback of an unexpected error (anywhere on the line; also "
                             "RFTBENCH_DEBUG=1)")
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


def _one_line(exc) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else exc.__class__.__name__


def _debug_requested(argv) -> bool:
    args = sys.argv[1:] if argv is None else list(argv)
    return "--debug" in args or os.environ.get("RFTBENCH_DEBUG", "") not in ("", "0")


def main(argv=None) -> int:
    """Run one command; return the exit code.

    0: done (a solver failure included, unless ``--strict``); 1: ``--strict`` and the solver
    failed, or an unexpected error (a bug: one line pointing at ``--debug``, which shows the
    traceback); 2: bad input (:class:`~rftbench._util.InputError`, a usage error); 130:
    interrupted (Ctrl-C); a closed output pipe (``| head``) ends the command quietly.
    """
    debug = _debug_requested(argv)
    argv = [a for a in (sys.argv[1:] if argv is None else argv) if a != "--debug"]
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        with interruptible(), limited_blas():       # limited_blas: RFTBENCH_BLAS_THREADS
            rc = args.func(args)
        sys.stdout.flush()
        return int(rc or 0)
    except (UsageError, InputError) as exc:
        print(f"rftbench: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        # The traceback holds the interrupted solver objects; freed now, MUMPS would print its
        # exit banner on stdout.  Keep it until entry() has pointed fd 1 at /dev/null.
        _INTERRUPTED[:] = [exc]
        print("rftbench: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader went away (`... | head -1`): stop quietly; stdout is unusable now
        redirect_fd1_for_good("devnull")
        return 141
    except Exception as exc:  # noqa: BLE001 - an internal error, not bad input
        if debug:
            raise
        print(f"rftbench: internal error: {type(exc).__name__}: {_one_line(exc)} (a bug; rerun "
              "with --debug for the traceback)", file=sys.stderr)
        return 1


#: The last interrupt's exception, kept alive until the process exits (see :func:`main`).
_INTERRUPTED: list = []


def entry() -> None:  # pragma: no cover - process entry point
    """Console-script / ``python -m rftbench`` entry: :func:`main`, then exit with its code.

    Before exiting, file descriptor 1 is pointed at ``/dev/null``: MUMPS (inside CasADi)
    prints a banner when its instances are destroyed at interpreter shutdown, after our
    output, which would corrupt ``--json`` on stdout.  Everything of ours is flushed first.

    After an interrupt (exit 130) the tear-down ignores a further SIGINT: freeing the
    interrupted solver objects runs library code, and a second Ctrl-C (or a signal a library
    re-raises) there would otherwise end the process with an uncaught ``KeyboardInterrupt``
    (a traceback and "killed by SIGINT" instead of the one line and 130).
    """
    rc = main()
    if rc == 130 and threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        sys.stdout.flush()
    except (BrokenPipeError, OSError, ValueError):
        rc = rc or 141
    redirect_fd1_for_good("devnull")
    _INTERRUPTED.clear()
    sys.exit(rc)


if __name__ == "__main__":  # pragma: no cover
    entry()
