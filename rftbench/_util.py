r"""Ground-level utilities shared by every layer, each implemented once.

* :class:`InputError` -- bad input (one line; the CLI exits with code 2, no traceback).
* :class:`Status` -- the one status vocabulary of the package (results, sweeps, CLI, report).
* :func:`finite_float` -- a checked conversion to a finite float.
* :func:`jsonable` -- numpy scalars/arrays to plain JSON values (non-finite floats -> ``None``).
* :func:`atomic_write_bytes` and friends -- write a file so that a killed run leaves either the
  old file or the new one, never half of one.
* :func:`quiet_c_output` -- silence C-level writes to file descriptor 1 (MUMPS inside CasADi
  prints banners on every solve and when an instance is destroyed); :func:`capture_fd2` --
  collect what C code (SUNDIALS) writes to file descriptor 2, to put it into a message.
* :func:`interruptible`, :func:`raise_if_interrupted` -- Ctrl-C that reaches the caller as a
  ``KeyboardInterrupt`` even when CasADi swallows it.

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
import signal
import sys
import tempfile
import threading
from pathlib import Path

import numpy as np

__all__ = ["InputError", "Status", "finite_float", "jsonable", "dumps", "atomic_write_bytes",
           "atomic_write_text", "atomic_write_json", "atomic_write_npz", "atomic_path", "quiet_c_output",
           "redirect_fd1", "redirect_fd1_for_good",
           "check_writable", "capture_fd2", "interruptible", "raise_if_interrupted",
           "interrupt_pending", "SolverCache", "NumericFunction"]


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
    # os.access is not enough (root passes it for /proc files): really open the file for
    # appending (writes nothing) or create and remove a temporary file beside it
    try:
        if p.exists():
            with open(p, "ab"):
                pass
        else:
            fd, tmp = tempfile.mkstemp(dir=d, prefix=f".{p.name}.", suffix=".check")
            os.close(fd)
            os.unlink(tmp)
    except OSError as exc:
        raise InputError(f"cannot write {str(path)!r}: {exc.strerror or exc}") from None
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
    raise InputError(f"target must be 'devnull' or 'stderr', got {target!r}")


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


@contextlib.contextmanager
def capture_fd2():
    """Collect C-level writes to file descriptor 2 and writes to ``sys.stderr`` inside the
    block (SUNDIALS' and CasADi's error lines) instead of letting them reach the terminal.

    Yields a list that holds, after the block, the captured text as one string (empty when
    nothing was written).  Python's ``sys.stderr`` is flushed before and after.  Without a
    real fd 2 nothing is captured.
    """
    out: list[str] = []
    py, old_stderr = io.StringIO(), sys.stderr     # CasADi routes solver messages through
    try:                                           # Python's sys.stderr, SUNDIALS to fd 2
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError, AttributeError):
        saved = None
    tmp = tempfile.TemporaryFile() if saved is not None else None
    try:
        if tmp is not None:
            os.dup2(tmp.fileno(), 2)
        sys.stderr = py
        yield out
    finally:
        sys.stderr = old_stderr
        text = ""
        if tmp is not None:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            text = tmp.read().decode("utf-8", "replace")
            tmp.close()
        out.append(text + py.getvalue())


# --------------------------------------------------------------------------------------------
# Ctrl-C
# --------------------------------------------------------------------------------------------
#: State of :func:`interruptible`: nesting depth, whether SIGINT arrived, the handler replaced.
_SIGINT = {"depth": 0, "pending": False, "previous": None}


def _on_sigint(signum, frame):
    _SIGINT["pending"] = True
    raise KeyboardInterrupt


def interrupt_pending() -> bool:
    """True when SIGINT arrived inside the current :func:`interruptible` block."""
    return bool(_SIGINT["pending"])


def raise_if_interrupted() -> None:
    """Raise ``KeyboardInterrupt`` if SIGINT arrived inside the current :func:`interruptible`
    block (call it between steps, around solver calls and where exceptions are turned into
    results)."""
    if _SIGINT["pending"]:
        raise KeyboardInterrupt


@contextlib.contextmanager
def interruptible():
    """Make Ctrl-C stop the block with ``KeyboardInterrupt``, also inside CasADi.

    CasADi polls for signals during its calls: the ``KeyboardInterrupt`` raised there is turned
    into a solver failure (IDAS ``IDA_RES_FAIL``) or swallowed (its Newton and function calls
    continue), so ``except KeyboardInterrupt`` never sees it.  Inside this block SIGINT sets a
    flag as well as raising; :func:`raise_if_interrupted` (between steps, after every solver
    call, wherever an exception becomes a result) re-raises it, and so does the end of the
    block, also when another exception (CasADi's ``RuntimeError``/``SystemError``) leaves it.
    Also usable as a decorator.  Re-entrant; only the main thread handles signals (elsewhere it does nothing); an
    ignored SIGINT stays ignored.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    if _SIGINT["depth"] == 0:
        previous = signal.getsignal(signal.SIGINT)
        _SIGINT["previous"] = previous
        _SIGINT["pending"] = False
        if previous is not signal.SIG_IGN:
            signal.signal(signal.SIGINT, _on_sigint)
    _SIGINT["depth"] += 1
    try:
        try:
            yield
        except Exception:
            raise_if_interrupted()      # CasADi turned Ctrl-C into another error
            raise
        raise_if_interrupted()
    finally:
        _SIGINT["depth"] -= 1
        if _SIGINT["depth"] == 0:
            previous = _SIGINT["previous"]
            if previous is not signal.SIG_IGN:
                signal.signal(signal.SIGINT, previous if previous is not None
                              else signal.default_int_handler)
            _SIGINT["pending"] = False


class NumericFunction:
    r"""Numeric evaluation of a CasADi ``Function`` with dense inputs into numpy buffers
    (``Function.buffer``): no ``DM`` is created for the arguments or the results, and sparse
    outputs come back as ``scipy.sparse.csc_matrix`` on the output's pattern, computed once;
    dense outputs as arrays of the output's shape (``(n, 1)`` for a column).  Results are copies (the buffers are reused by
    the next call); calls are serialised by a lock, so an instance shared through a cache is
    safe to call from several threads.  Measured: the optimiser's NLP Jacobian at N = K = 32, k_max = 12 (583k
    nonzeros) 0.064 s per evaluation against 0.27 s for the call plus ``DM.sparse()``."""

    def __init__(self, f):
        import threading

        import scipy.sparse as sps

        self._csc = sps.csc_matrix
        self._lock = threading.Lock()
        self.buf, self.run = f.buffer()
        self.ins = []
        for i in range(f.n_in()):
            if not f.sparsity_in(i).is_dense():
                raise ValueError(f"{f.name()}: input {i} is not dense")
            self.ins.append(np.zeros(f.sparsity_in(i).nnz()))
            self.buf.set_arg(i, memoryview(self.ins[-1]))
        self.outs, self.pat = [], []
        for i in range(f.n_out()):
            sp = f.sparsity_out(i)
            self.outs.append(np.zeros(sp.nnz()))
            self.buf.set_res(i, memoryview(self.outs[-1]))
            colind, row = sp.get_ccs()
            self.pat.append((None if sp.is_dense() else np.asarray(row, dtype=np.int32),
                             np.asarray(colind, dtype=np.int32), (sp.size1(), sp.size2())))

    def __call__(self, *args) -> list:
        with self._lock:
            for a, v in zip(self.ins, args):
                a[:] = np.ravel(v, order="F")      # CasADi is column-major
            self.run()
            outs = [o.copy() for o in self.outs]
        return [o.reshape(shape[::-1]).T if row is None else self._csc((o, row, colind), shape=shape)
                for o, (row, colind, shape) in zip(outs, self.pat)]


class SolverCache:
    """A bounded (least recently used dropped first) cache of built solver objects.

    ``get(key, build, reuse)`` returns the entry of ``key`` after ``reuse(entry)`` (re-point it
    at new numeric data), or ``build()``'s new one; ``clear()`` empties it.  Entries are dropped
    with C-level stdout silenced (MUMPS prints a banner when an instance dies), also at exit.
    """

    def __init__(self, maxsize: int):
        from collections import OrderedDict
        import atexit

        self.maxsize = int(maxsize)
        self.entries: "OrderedDict" = OrderedDict()
        atexit.register(self.clear)

    def __len__(self) -> int:
        return len(self.entries)

    def get(self, key, build, reuse):
        obj = self.entries.pop(key, None)
        if obj is None:
            obj = build()
        else:
            reuse(obj)
        self.entries[key] = obj
        while len(self.entries) > self.maxsize:
            with quiet_c_output():
                self.entries.popitem(last=False)
        return obj

    def clear(self) -> None:
        with quiet_c_output():
            self.entries.clear()
