r"""Ground-level utilities shared by every layer, each implemented once.

* :class:`InputError` -- bad input (one line; the CLI exits with code 2, no traceback).
* :class:`Status` -- the one status vocabulary of the package (results, sweeps, CLI, report).
* :func:`finite_float` -- a checked conversion to a finite float.
* :func:`jsonable` -- numpy scalars/arrays to plain JSON values (non-finite floats -> ``None``).
* :func:`atomic_write_bytes` and friends -- write a file so that a killed run leaves either the
  old file or the new one, never half of one.
* :func:`quiet_c_output` -- silence C-level writes to file descriptor 1 (MUMPS inside CasADi
  prints banners on every solve and when an instance is destroyed).

This module imports nothing of the package (it is the bottom of the layer contract in
``pyproject.toml``).
"""
from __future__ import annotations

import contextlib
import enum
import io
import json
import math
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["InputError", "Status", "finite_float", "jsonable", "dumps", "atomic_write_bytes",
           "atomic_write_text", "atomic_write_json", "atomic_write_npz", "atomic_path", "quiet_c_output",
           "redirect_fd1", "redirect_fd1_for_good",
           "check_writable"]


class InputError(ValueError):
    """Bad input: an unknown name, an out-of-range number, a malformed file.

    A subclass of ``ValueError`` (so ``except ValueError`` still catches it); the CLI turns it
    into one line ``rftbench: error: ...`` and exit code 2.  The message must be one line.
    """


class Status(str, enum.Enum):
    """The outcome of a computation, the same words everywhere.

    ``success``
        The solver met its tolerance.
    ``acceptable``
        The solver stopped at a looser, documented level (IPOPT's
        ``Solved_To_Acceptable_Level``; a Newton solve at the round-off floor): a result, flagged.
    ``failed``
        The solver did not converge or could not continue: the numbers are not results, but the
        failure is data (kept, reported, stored).
    ``error``
        The computation raised (bad input, a bug): nothing was computed.
    ``crashed``
        The worker process died (sweeps only).

    The solver's own word (IDAS flag, IPOPT ``return_status``, Newton's) is kept beside it as
    ``solver_status`` in every result.
    """

    SUCCESS = "success"
    ACCEPTABLE = "acceptable"
    FAILED = "failed"
    ERROR = "error"
    CRASHED = "crashed"

    def __str__(self) -> str:
        return self.value

    @property
    def ok(self) -> bool:
        """True for a result that can be used (``success`` or ``acceptable``)."""
        return self in (Status.SUCCESS, Status.ACCEPTABLE)

    @classmethod
    def of(cls, value) -> "Status":
        """Interpret a status given as a :class:`Status`, its word, ``None`` (success), a bool or
        an integer (0 success, anything else failed, as scipy's ``solve_ivp``)."""
        if isinstance(value, cls):
            return value
        if value is None or value is True:
            return cls.SUCCESS
        if value is False:
            return cls.FAILED
        if isinstance(value, (int, np.integer)):
            return cls.SUCCESS if value == 0 else cls.FAILED
        if isinstance(value, str):
            try:
                return cls(value.strip().lower())
            except ValueError:
                raise InputError(f"unknown status {value!r}; known: "
                                 f"{', '.join(s.value for s in cls)}") from None
        raise InputError(f"cannot interpret {value!r} as a status")


def finite_float(value, name: str) -> float:
    """Return ``float(value)`` or raise a one-line :class:`InputError` naming ``name``."""
    if isinstance(value, (bool, np.bool_)):
        raise InputError(f"{name} must be a number, got {value!r}")
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(out):
        raise InputError(f"{name} must be finite, got {value!r}")
    return out


def jsonable(obj):
    """Convert recursively to JSON values: numpy scalars/arrays, tuples, enums, paths;
    non-finite floats become ``None`` (so ``json.dumps(..., allow_nan=False)`` holds)."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, enum.Enum):
        return jsonable(obj.value)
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
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    return obj


def dumps(obj, **kw) -> str:
    """``json.dumps(jsonable(obj), allow_nan=False, **kw)``."""
    return json.dumps(jsonable(obj), allow_nan=False, **kw)


def check_writable(path) -> Path:
    """Check, before a run starts, that ``path`` can be written: its folder exists and is
    writable and ``path`` is not a folder.  Raises :class:`InputError` (one line)."""
    p = Path(path)
    d = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        raise InputError(f"cannot write {str(path)!r}: it is a directory")
    if not d.is_dir():
        raise InputError(f"cannot write {str(path)!r}: directory {str(d)!r} does not exist")
    if not os.access(d, os.W_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise InputError(f"cannot write {str(path)!r}: permission denied")
    return p


@contextlib.contextmanager
def atomic_path(path, mode: int = 0o644, suffix: str = ".tmp"):
    """Yield a temporary path in ``path``'s folder (parents created) for a writer that needs a
    file name; on success it becomes ``path`` by :func:`os.replace` (atomic within a file
    system), on any exception (KeyboardInterrupt included) it is removed: a killed or failed
    run leaves the old file or none, never half of one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, mode)           # mkstemp creates 0600; results are for everyone to read
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_bytes(path, data: bytes, mode: int = 0o644, durable: bool = True) -> None:
    """Write ``data`` to ``path`` atomically (:func:`atomic_path`); ``durable`` flushes it to
    the disk (``fsync``) before the rename."""
    with atomic_path(path, mode) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)
            if durable:
                fh.flush()
                os.fsync(fh.fileno())


def atomic_write_text(path, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path, obj, **kw) -> None:
    """JSON with ``allow_nan=False`` (non-finite numbers become ``null``); ``kw`` to
    :func:`json.dumps` (default: ``indent=1, sort_keys=True``)."""
    kw = {"indent": 1, "sort_keys": True} | kw
    atomic_write_text(path, dumps(obj, **kw) + "\n")


def atomic_write_npz(path, **arrays) -> None:
    """A compressed ``.npz`` written atomically."""
    buf = io.BytesIO()
    np.savez_compressed(buf, **{k: np.asarray(v) for k, v in arrays.items()})
    atomic_write_bytes(path, buf.getvalue())


def _fd1_target(target: str) -> int:
    if target == "devnull":
        return os.open(os.devnull, os.O_WRONLY)
    if target == "stderr":
        return os.dup(2)
    raise ValueError(f"target must be 'devnull' or 'stderr', got {target!r}")


@contextlib.contextmanager
def redirect_fd1(target: str = "devnull"):
    """Point file descriptor 1 at ``/dev/null`` or at stderr inside the block, then restore it.

    C libraries (MUMPS inside CasADi) write to the C-level stdout; Python's ``sys.stdout`` is
    flushed before and after, so our own output is never lost or reordered.  Without a real
    fd 1 (embedded, closed) there is nothing to protect and nothing is done.
    """
    try:
        sys.stdout.flush()
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError, io.UnsupportedOperation):
        fd = 1
    try:
        saved = os.dup(fd)
    except OSError:
        yield
        return
    new = _fd1_target(target)
    try:
        os.dup2(new, fd)
        yield
    finally:
        os.close(new)
        try:
            sys.stdout.flush()
        except (OSError, ValueError):
            pass
        os.dup2(saved, fd)
        os.close(saved)


def redirect_fd1_for_good(target: str = "devnull") -> None:
    """Point file descriptor 1 at ``/dev/null`` or stderr for the rest of the process (after
    the last output of ours: solver instances destroyed at exit print banners)."""
    try:
        sys.stdout.flush()
        new = _fd1_target(target)
        os.dup2(new, 1)
        os.close(new)
    except (OSError, ValueError, AttributeError):
        pass


@contextlib.contextmanager
def quiet_c_output(enabled: bool = True):
    """Silence C-level writes to file descriptor 1 inside the block (:func:`redirect_fd1`)."""
    if not enabled:
        yield
        return
    with redirect_fd1("devnull"):
        yield
