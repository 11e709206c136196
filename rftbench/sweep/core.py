"""Running sweeps and single points against the result store."""
from __future__ import annotations

import collections
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from .._util import Status
from .executors import execute_point, make_executor
from .runners import get_runner
from .spec import SweepSpec, load_spec
from .store import DEFAULT_STORE, Record, ResultStore, code_version, point_key, record_key

__all__ = ["run_sweep", "run_points", "run_point", "SweepResult"]


@dataclass
class SweepResult:
    """Records of a sweep, in the spec's point order, and what it took.

    Attributes
    ----------
    spec : SweepSpec
    records : list of Record
    store : str or None
        Store folder, if any.
    executor : str
        ``serial``, ``pool`` or ``dask`` (``none`` if nothing had to be computed).
    workers : int or None
    computed, cached : int
        Points computed in this run / read from the store.
    wall_time : float
        Seconds for the whole call.
    """

    spec: SweepSpec
    records: list
    store: str | None
    executor: str
    workers: int | None
    computed: int
    cached: int
    wall_time: float
    code_version: str = field(default_factory=code_version)

    def __len__(self):
        return len(self.records)

    def __iter__(self):
        return iter(self.records)

    def __getitem__(self, i):
        return self.records[i]

    @property
    def status_counts(self) -> dict:
        return dict(collections.Counter(r.status for r in self.records))

    def rows(self) -> list[dict]:
        """One tidy dict per point (as ``rftbench sweep export``), in point order."""
        return [r.flat() for r in self.records]

    def summary(self, with_records: bool = True) -> dict:
        """A JSON-able summary (what ``rftbench sweep run --json`` prints)."""
        out = {"name": self.spec.name, "command": self.spec.command, "store": self.store,
               "executor": self.executor, "workers": self.workers, "points": len(self.records),
               "computed": self.computed, "cached": self.cached,
               "stale_reused": sum(r.cached and r.stale for r in self.records),
               "status_counts": self.status_counts, "wall_time": self.wall_time,
               "code_version": self.code_version}
        if with_records:
            out["records"] = [{"key": r.key, "params": r.params, "status": r.status,
                               "message": r.message, "cached": r.cached, "stale": r.stale,
                               "wall_time": r.result.get("wall_time")} for r in self.records]
        return out


def _open_store(store) -> ResultStore | None:
    if store is None or isinstance(store, ResultStore):
        return store
    return ResultStore(store)


#: Stored statuses that are not results and are always recomputed: the computation raised
#: (``error``: a bug, a missing ``if __name__ == "__main__":`` guard, an environment problem)
#: or its process died (``crashed``).  Solver failures (``failed``) are results: kept unless
#: ``retry_failed``.
RECOMPUTED = frozenset({Status.ERROR, Status.CRASHED})


def _needs_compute(rec: Record | None, reuse_stale: bool, retry_failed: bool) -> bool:
    if rec is None:
        return True
    if rec.stale and not reuse_stale:
        return True
    if Status.of(rec.status) in RECOMPUTED:
        return True
    return retry_failed and not rec.ok


def _check_version(outcome: dict) -> dict:
    """Turn a worker running another code version into an error result."""
    here = code_version()
    if outcome.get("code_version") != here:
        outcome = dict(outcome, arrays=None)
        outcome["result"] = {"status": "error",
                             "wall_time": outcome["result"].get("wall_time"), "counters": {},
                             "message": f"worker ran rftbench {outcome.get('code_version')}, "
                                        f"the parent {here}: install the same version"}
    return outcome


def _unstored(command, params, outcome) -> Record:
    pk = point_key(command, params)
    return Record(key=record_key(pk, code_version()), point_key=pk, command=command,
                  params=params, code_version=code_version(), result=outcome["result"],
                  created=time.time(), cached=False, _arrays=outcome["arrays"])


def _save(st, command, params, outcome, durable) -> Record:
    if st is None:
        return _unstored(command, params, outcome)
    return st.put(command, params, outcome["result"], outcome["arrays"], durable=durable)


def run_point(command: str, params: dict, store=None, *, reuse_stale: bool = False,
              retry_failed: bool = False) -> Record:
    """One parameter point, computed in this process only if the store lacks it.

    Parameters
    ----------
    command : str
        Runner name (``linear``, ``simulate``, ``periodic``, ...).
    params : dict
        Parameters (normalised by the runner: defaults filled, values coerced).
    store : ResultStore, path or None
        ``None``: compute without storing.
    reuse_stale, retry_failed : bool
        As for :func:`run_sweep`.

    Returns
    -------
    Record
        ``record.result`` (dict), ``record.arrays`` (dict or None), ``record.cached``.
    """
    runner = get_runner(command)
    p = runner.normalize(dict(params))
    st = _open_store(store)
    try:
        if st is not None:
            rec = st.get(command, p)
            if not _needs_compute(rec, reuse_stale, retry_failed):
                return rec
        outcome = execute_point(runner.func, p)
        return _save(st, command, p, _check_version(outcome), False)
    finally:
        if st is not None and st is not store:
            st.close()


def run_sweep(spec, *, store=DEFAULT_STORE, jobs: int | None = None, dask: str | None = None,
              dask_local: int | None = None, reuse_stale: bool = False,
              retry_failed: bool = False, progress: bool | None = None,
              durable: bool = False, log=None) -> SweepResult:
    """Run a sweep: compute the points the store lacks, return every point's record.

    Parameters
    ----------
    spec : SweepSpec, dict, path or built-in name
        See :mod:`rftbench.sweep.spec`.
    store : path, ResultStore or None
        Result store folder (default ``rftbench-store`` in the current directory); ``None``
        computes everything and stores nothing.
    jobs : int, optional
        Local process-pool size (default: CPU count); ``1`` runs serially in this process.
    dask, dask_local : str or int, optional
        Dask scheduler address, or the worker count of a LocalCluster to start.
    reuse_stale : bool
        Accept records of another code version instead of recomputing them.
    retry_failed : bool
        Recompute points whose stored status is ``failed`` (a solver failure, kept as a result
        otherwise).  Points stored as ``error`` or ``crashed`` (:data:`RECOMPUTED`) are always
        recomputed: they are not results.
    progress : bool or None
        tqdm progress bar on stderr; ``None``: only when stderr is a terminal.
    durable : bool
        ``fsync`` array files before each commit.
    log : callable, optional
        ``log(line)`` after each computed point: ``point i/n: status (wall s)`` (progress
        where there is no terminal for a bar, e.g. the report's prefetches when piped).

    Returns
    -------
    SweepResult

    Raises
    ------
    ValueError
        Bad spec, options or store (before anything is computed or written).
    """
    t0 = time.perf_counter()
    sp = load_spec(spec)
    points = sp.points()
    records, name, workers, computed = _compute(
        sp.command, points, sp.name or sp.command, store=store,
        executor=make_executor(jobs, dask, dask_local, n_tasks=len(points)),
        reuse_stale=reuse_stale, retry_failed=retry_failed, progress=progress,
        durable=durable, log=log)
    return SweepResult(spec=sp, records=records, store=None if store is None else str(
                       Path(store.path if isinstance(store, ResultStore) else store)),
                       executor=name, workers=workers, computed=computed,
                       cached=len(points) - computed, wall_time=time.perf_counter() - t0)


def run_points(command: str, points, *, store=DEFAULT_STORE, jobs: int | None = None,
               progress: bool | None = None, log=None) -> list:
    """Like :func:`run_sweep`, for an explicit list of parameter points of one runner (points
    that no product of axes spans, e.g. each formulation with its own step control): compute
    those the store lacks in one pool of ``jobs`` workers (a point given twice is computed
    once); returns their records in the order given."""
    runner = get_runner(command)
    pts = [runner.normalize(dict(p)) for p in points]
    first = {}
    for p in pts:
        first.setdefault(point_key(command, p), p)
    recs = _compute(command, list(first.values()), command, store=store,
                    executor=make_executor(jobs, None, None, n_tasks=len(first)),
                    reuse_stale=False, retry_failed=False, progress=progress, durable=False,
                    log=log)[0]
    by_key = dict(zip(first, recs))
    return [by_key[point_key(command, p)] for p in pts]


def _compute(command, points, label, *, store, executor, reuse_stale, retry_failed, progress,
             durable, log):
    """The records of ``points`` (normalised params of runner ``command``): the store's, the
    others computed by ``executor``.  Returns (records, executor name, workers, computed)."""
    runner = get_runner(command)
    st = _open_store(store)
    try:
        keys = [point_key(command, p) for p in points]
        found = st.lookup(keys) if st is not None else {}
        records: list = [None] * len(points)
        todo = []
        for i, (pk, p) in enumerate(zip(keys, points)):
            rec = found.get(pk)
            if _needs_compute(rec, reuse_stale, retry_failed):
                todo.append((i, p))
            else:
                records[i] = rec
        name, workers = "none", None
        if todo:
            from tqdm import tqdm

            show = sys.stderr.isatty() if progress is None else bool(progress)
            with executor as ex, tqdm(total=len(todo), desc=label, unit="pt",
                                      disable=not show, file=sys.stderr,
                                      dynamic_ncols=True) as bar:
                name, workers = ex.name, ex.workers
                for done, (i, outcome) in enumerate(ex.run(runner.func, todo), 1):
                    records[i] = _save(st, command, points[i], _check_version(outcome),
                                       durable)
                    bar.update(1)
                    if log is not None:
                        w = records[i].result.get("wall_time")
                        log(f"point {done}/{len(todo)}: {records[i].status} "
                            f"({float(w) if isinstance(w, (int, float)) else float('nan'):.1f} s)")
                    if not records[i].ok:
                        bar.set_postfix_str(f"{records[i].status}: {records[i].message}"[:40])
        return records, name, workers, len(todo)
    finally:
        if st is not None and st is not store:
            st.close()
