r"""Executors: run parameter points serially, in a local process pool, or on Dask.

Every executor runs :func:`execute_point` on the points it is given and yields
``(index, outcome)`` pairs as points finish.  Workers only compute and return; the parent
process alone writes the store.  An *outcome* is a plain, picklable dict::

    {"result": {...JSON document with status/message/wall_time/counters...},
     "arrays": {name: ndarray} or None, "code_version": str}

Failures never escape :func:`execute_point`: a runner exception becomes status ``error``
(message ``Type: text`` and a traceback tail), a result's ``status`` is normalised to a
:class:`rftbench._util.Status` word (absent or 0: ``success``; another integer: ``failed``); the
solver's own word stays in ``solver_status``.  A worker process that dies
(segfault, ``os._exit``) gives status ``crashed``: the process pool detects it
(``BrokenProcessPool``), re-runs the points that were in flight one at a time in a fresh
single-worker pool to find the culprit, and carries on; Dask reports it as ``KilledWorker``
after its own retries.  Whatever a runner prints goes to stderr: stdout is the CLI's.
"""
from __future__ import annotations

import contextlib
import json
import math
import multiprocessing
import os
import signal
import sys
import threading
import time
import traceback
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

from .._blas import BLAS_ENV_VARS
from .._util import (InputError, Status, interruptible, jsonable, raise_if_interrupted,
                     redirect_fd1, redirect_fd1_for_good)

__all__ = ["execute_point", "SerialExecutor", "PoolExecutor", "DaskExecutor", "make_executor",
           "process_pool", "single_threaded_workers", "terminate_workers", "children_ignore_sigint",
           "crashed_outcome"]


#: Top-level result keys collected as work counters (besides a ``counters``/``stats`` dict):
#: the fields of :class:`rftbench.formulations.WorkCounters`, solver iterations, scipy names.
COUNTER_KEYS = ("steps", "rejected_steps", "rhs_evals", "jac_evals", "lu_factorizations",
                "newton_iterations", "iterations", "nfev", "njev", "nlu")


def _normalise(raw, wall: float) -> dict:
    if not isinstance(raw, dict):
        raise TypeError(f"runner returned {type(raw).__name__}, expected a dict")
    doc = jsonable(raw)
    status = Status.of(doc.get("status"))
    out = dict(doc)
    if "wall_time" in doc:
        out["runner_wall_time"] = doc["wall_time"]
    counters = {k: doc[k] for k in COUNTER_KEYS
                if isinstance(doc.get(k), (int, float)) and not isinstance(doc.get(k), bool)}
    for name in ("stats", "work_counters", "counters"):
        if isinstance(doc.get(name), dict):
            counters.update(doc[name])
    out.update(status=status.value,
               message=str(doc.get("message") or ("" if status.ok else f"status {status.value}")),
               wall_time=wall, counters=counters)
    json.dumps(out, allow_nan=False)  # not storable -> TypeError -> an ``error`` point
    return out


_STDOUT_REDIRECTED = False


def redirect_stdout_to_stderr() -> None:
    """Send file descriptor 1 to stderr for good (idempotent).

    Solvers write to the C-level stdout (MUMPS prints from inside CasADi, also when a cached
    solver is destroyed at exit); worker processes inherit the parent's stdout, where
    ``--json`` output must stay clean.  Called in every worker, and by the CLI once its own
    output is written.
    """
    global _STDOUT_REDIRECTED
    if not _STDOUT_REDIRECTED:
        redirect_fd1_for_good("stderr")
        _STDOUT_REDIRECTED = True


@contextlib.contextmanager
def _stdout_to_stderr():
    """Temporarily point file descriptor 1 at stderr (a serial run in the parent process)."""
    if _STDOUT_REDIRECTED:
        yield
        return
    with redirect_fd1("stderr"):
        yield


def execute_point(func, params: dict) -> dict:
    """Run ``func(params)`` and return an outcome (never raises, except KeyboardInterrupt).

    Whatever the runner prints (Python or C level) goes to stderr, never to stdout.
    """
    from .store import code_version

    t0 = time.perf_counter()
    arrays = None
    try:
        with _stdout_to_stderr(), interruptible():
            out = func(dict(params))
        raw, arrays = (out if isinstance(out, tuple) and len(out) == 2 else (out, None))
        result = _normalise(raw, time.perf_counter() - t0)
        if arrays is not None:
            import numpy as np

            if not isinstance(arrays, dict):
                raise TypeError(f"runner returned arrays of type {type(arrays).__name__}, "
                                "expected a dict or None")
            arrays = {str(k): np.asarray(v) for k, v in arrays.items()}
            if any(a.dtype == object for a in arrays.values()):
                raise TypeError("runner returned an object array (not storable)")
            arrays = arrays or None
    except KeyboardInterrupt:
        raise
    except BaseException as exc:  # noqa: BLE001 - a failed point is a result
        raise_if_interrupted()    # Ctrl-C that CasADi turned into an error: never a result
        text = str(exc).strip().splitlines()
        result = {"status": "error",
                  "message": f"{type(exc).__name__}: {text[0] if text else ''}".rstrip(": "),
                  "wall_time": time.perf_counter() - t0, "counters": {},
                  "traceback": "".join(traceback.format_exception(exc)[-8:])[-4000:]}
        arrays = None
    return {"result": result, "arrays": arrays, "code_version": code_version()}


def crashed_outcome(message: str) -> dict:
    """Outcome of a point whose worker process died."""
    from .store import code_version

    return {"result": {"status": "crashed", "message": message,
                       "wall_time": math.nan, "counters": {}},
            "arrays": None, "code_version": code_version()}


class SerialExecutor:
    """Run points one after the other in this process."""

    name = "serial"
    workers = 1

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def run(self, func, tasks):
        for i, params in tasks:
            yield i, execute_point(func, params)


def _dask_execute_point(func, params: dict) -> dict:
    redirect_stdout_to_stderr()
    return execute_point(func, params)


def _ignore_sigint() -> None:
    """In a worker process: SIGINT ignored (the parent alone answers Ctrl-C, then ends the
    workers; a worker's own KeyboardInterrupt would print a traceback and look like a crash)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextlib.contextmanager
def children_ignore_sigint():
    """Start processes with SIGINT ignored: a process inherits the *ignored* disposition through
    exec and Python keeps it, so a worker is immune to the terminal's Ctrl-C (sent to the
    whole process group) from its first instruction -- no window before its initializer runs.
    The parent ignores SIGINT only while it starts a worker (the fork/exec inside ``submit``,
    milliseconds); a no-op outside the main thread."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def terminate_workers(pool) -> None:
    """End the worker processes of a ``ProcessPoolExecutor`` now (an interrupted sweep must not
    wait for their current points: interpreter exit would join them)."""
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        with contextlib.suppress(Exception):
            proc.terminate()


def _watch_parent(ppid: int) -> None:
    """Worker initializer: stdout to stderr; SIGINT ignored; exit when the parent dies (e.g.
    SIGKILL)."""
    redirect_stdout_to_stderr()
    _ignore_sigint()

    def loop():
        while True:
            if os.getppid() != ppid:
                os._exit(0)
            time.sleep(0.5)
    threading.Thread(target=loop, daemon=True).start()


def _worker_init(ppid: int, init=None, initargs=()) -> None:
    """Worker initializer of :func:`process_pool`: :func:`_watch_parent`, then ``init``."""
    _watch_parent(ppid)
    if init is not None:
        init(*initargs)


def process_pool(n: int, initializer=None, initargs=()) -> ProcessPoolExecutor:
    """A ``spawn`` process pool of ``n`` workers set up as the sweep's: stdout to stderr,
    SIGINT ignored, exit with the parent; then ``initializer(*initargs)`` (a module-level
    function) in each worker.  Open it inside :func:`single_threaded_workers`."""
    return ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_worker_init,
                               initargs=(os.getpid(), initializer, tuple(initargs)))


#: Thread-pool variables pinned to 1 in pool workers (unless already set), as Dask's nanny
#: does: J workers each running a multi-threaded BLAS would oversubscribe the cores.
THREAD_VARS = BLAS_ENV_VARS


@contextlib.contextmanager
def single_threaded_workers():
    """Set :data:`THREAD_VARS` to 1 (where unset) while the block runs: workers are spawned
    lazily, so the variables must stay set while a pool is open."""
    saved = {v: os.environ.get(v) for v in THREAD_VARS}
    for v in THREAD_VARS:
        os.environ.setdefault(v, "1")
    try:
        yield
    finally:
        for v, old in saved.items():
            if old is None:
                os.environ.pop(v, None)
            else:
                os.environ[v] = old


class PoolExecutor:
    """A local process pool (``spawn`` start method: fresh interpreters, no inherited state).

    Parameters
    ----------
    jobs : int
        Worker processes.
    """

    name = "pool"

    THREAD_VARS = THREAD_VARS

    def __init__(self, jobs: int):
        self.workers = int(jobs)
        self._pool = None
        self._env = None

    def _new_pool(self, n):
        return process_pool(n)

    def __enter__(self):
        self._env = single_threaded_workers()
        self._env.__enter__()
        self._pool = self._new_pool(self.workers)
        return self

    def __exit__(self, *exc):
        try:
            if self._pool is not None:
                if exc[0] is not None:            # Ctrl-C or an error: stop the workers now
                    terminate_workers(self._pool)
                self._pool.shutdown(wait=True, cancel_futures=True)
                self._pool = None
        finally:
            env, self._env = self._env, None
            if env is not None:
                env.__exit__(None, None, None)
        return False

    def _isolated(self, func, params) -> dict:
        pool = self._new_pool(1)
        done = False
        try:
            with children_ignore_sigint():
                fut = pool.submit(execute_point, func, params)
            out = fut.result()
            done = True
            return out
        except BrokenProcessPool:
            done = True
            return crashed_outcome("worker process died while running this point")
        finally:
            if not done:
                terminate_workers(pool)
            pool.shutdown(wait=True)

    def run(self, func, tasks):
        pending = list(reversed(list(tasks)))
        limit = 2 * self.workers  # bounded in-flight work: a crash implicates few points
        inflight = {}
        restarts_without_progress = 0
        while pending or inflight:
            broken = False
            while pending and len(inflight) < limit:
                try:
                    with children_ignore_sigint():
                        fut = self._pool.submit(execute_point, func, pending[-1][1])
                except BrokenProcessPool:  # died before any of its futures told us
                    broken = True
                    break
                inflight[fut] = pending.pop()
            suspects = []
            if inflight and not broken:
                done, _ = wait(list(inflight), return_when=FIRST_COMPLETED)
                for fut in done:
                    i, params = inflight.pop(fut)
                    try:
                        out = fut.result()
                    except BrokenProcessPool:
                        suspects.append((i, params))
                        continue
                    restarts_without_progress = 0
                    yield i, out
            if broken or suspects:
                # the pool is dead and every point in flight is suspect: run each alone
                suspects += list(inflight.values())
                inflight.clear()
                restarts_without_progress = 0 if suspects else restarts_without_progress + 1
                if restarts_without_progress > 3:
                    raise RuntimeError("the process pool breaks before running any point")
                self._pool.shutdown(wait=True, cancel_futures=True)
                for i, params in sorted(suspects, key=lambda t: t[0]):
                    yield i, self._isolated(func, params)
                self._pool = self._new_pool(self.workers)


class DaskExecutor:
    """Dask distributed: an existing scheduler (``address``) or a LocalCluster of ``local`` workers.

    Tasks go through ``client.submit``; results come back to the parent with
    ``distributed.as_completed``.  The workers import ``rftbench`` themselves (it must be
    installed where they run), so CasADi functions are built in the worker that uses them.
    """

    name = "dask"

    def __init__(self, address: str | None = None, local: int | None = None):
        if (address is None) == (local is None):
            raise InputError("give exactly one of a Dask scheduler address and a local worker "
                             "count")
        import importlib.util

        if importlib.util.find_spec("distributed") is None:  # fail before any store is opened
            raise InputError("Dask executors need the optional dependency dask[distributed]: "
                             "pip install 'rftbench[dask]'")
        self.address, self.local = address, local
        self.workers = local
        self._client = self._cluster = None

    def __enter__(self):
        try:
            import logging

            from distributed import Client, LocalCluster
        except ImportError:
            raise InputError("Dask executors need the optional dependency dask[distributed]: "
                             "pip install 'rftbench[dask]'") from None
        try:
            if self.local is not None:
                self._cluster = LocalCluster(n_workers=self.local, threads_per_worker=1,
                                             processes=True, dashboard_address=None,
                                             silence_logs=logging.ERROR)
                self._client = Client(self._cluster)
                # our own workers: Ctrl-C is the parent's (it closes the cluster); a worker's
                # KeyboardInterrupt would print a traceback (not done to a remote cluster's)
                self._client.run(_ignore_sigint)
            else:
                self._client = Client(self.address, timeout="10s")
                self.workers = len(self._client.scheduler_info().get("workers", {})) or None
        except (OSError, TimeoutError) as exc:
            self.__exit__(None, None, None)
            where = self.address or "a local cluster"
            raise InputError(f"cannot start Dask client for {where}: "
                             f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}"
                             ) from None
        return self

    def __exit__(self, *exc):
        for obj in (self._client, self._cluster):
            if obj is not None:
                try:
                    obj.close()
                except Exception:  # noqa: BLE001 - best effort on shutdown
                    pass
        self._client = self._cluster = None
        return False

    def run(self, func, tasks):
        from distributed import as_completed

        try:
            from distributed import KilledWorker
        except ImportError:  # pragma: no cover - older layouts
            from distributed.scheduler import KilledWorker
        index, futures = {}, []
        for i, params in tasks:
            fut = self._client.submit(_dask_execute_point, func, params, pure=False)
            index[fut.key] = i
            futures.append(fut)
        for fut in as_completed(futures):
            i = index[fut.key]
            try:
                out = fut.result()
            except KilledWorker:
                out = crashed_outcome("Dask worker died while running this point (KilledWorker)")
            except Exception as exc:  # noqa: BLE001 - transport problems are point failures
                out = crashed_outcome(f"Dask: {type(exc).__name__}: {exc}".splitlines()[0])
            finally:
                fut.release()
            yield i, out


def make_executor(jobs: int | None = None, dask: str | None = None,
                  dask_local: int | None = None, n_tasks: int | None = None):
    """The executor for the given options.

    ``dask`` / ``dask_local``: Dask; else ``jobs == 1``: serial in this process; else a
    process pool of ``jobs`` workers (default: the CPU count, at most ``n_tasks``).
    """
    if dask is not None and dask_local is not None:
        raise InputError("--dask and --dask-local are mutually exclusive")
    if (dask is not None or dask_local is not None) and jobs is not None:
        raise InputError("--jobs applies to the local process pool; with Dask the cluster "
                         "decides (do not combine --jobs with --dask/--dask-local)")
    if jobs is not None and (isinstance(jobs, bool) or int(jobs) != jobs or jobs < 1):
        raise InputError(f"jobs must be a positive integer, got {jobs!r}")
    if dask_local is not None and (isinstance(dask_local, bool) or int(dask_local) != dask_local
                                   or dask_local < 1):
        raise InputError(f"dask_local must be a positive integer, got {dask_local!r}")
    if dask is not None:
        if not isinstance(dask, str) or not dask.strip():
            raise InputError("the Dask scheduler address must be a non-empty string")
        return DaskExecutor(address=dask)
    if dask_local is not None:
        return DaskExecutor(local=int(dask_local))
    if jobs is None:
        jobs = os.cpu_count() or 1
        if n_tasks is not None:
            jobs = max(1, min(jobs, n_tasks))
    return SerialExecutor() if jobs == 1 else PoolExecutor(int(jobs))
