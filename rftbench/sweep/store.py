r"""The result store: one record per parameter point, SQLite (WAL) plus ``.npz`` arrays.

Layout of a store folder::

    STORE/results.sqlite      records (one row per point and code version)
    STORE/arrays/*.npz        arrays of the records that have them

Keys
----
``point_key = sha256(canonical JSON of {"command", "params"})`` — canonical means sorted keys,
compact separators, no NaN, parameters already normalised by the runner (defaults filled in,
values coerced).  ``key = sha256(point_key + code version)`` is the primary key.  The code
version is ``rftbench.__version__ + "+src." +`` a hash of every ``.py`` file of the installed
package (path and bytes), plus, when plugin formulations are installed, ``"+plugins." +`` a hash
of their names, distributions, versions and source hashes, computed once per process
(:func:`code_version`).  A record of an
older code version is *stale*: it is kept (provenance), recomputed on the next run unless
reuse of stale records is asked for, and shadowed by the new record.

Atomicity
---------
A point is fully stored or absent.  :meth:`ResultStore.put` first writes the ``.npz`` to a
temporary file in ``arrays/`` and renames it (:func:`os.replace`, atomic within a directory)
to a fresh, unique name; only then does it insert the row, which names the file and its
SHA-256, in one committed SQLite transaction.  A process killed before the commit leaves at
most an unreferenced file (removed by :meth:`ResultStore.gc`), never a row without its file;
the row is committed atomically by SQLite (WAL journal); a replaced record's old file is
deleted only after the new row is committed.  Only the parent process of a sweep writes.
"""
from __future__ import annotations

import csv
import hashlib
import io
import json
import os
import sqlite3
import time
import uuid
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from .._util import InputError, Status, atomic_write_bytes, jsonable

__all__ = ["ResultStore", "Record", "code_version", "canonical_json", "point_key",
           "record_key", "DEFAULT_STORE", "SCHEMA_VERSION"]

#: Default store folder (relative to the current directory).
DEFAULT_STORE = "rftbench-store"
SCHEMA_VERSION = 1
_DB = "results.sqlite"
_ARRAYS = "arrays"
_SQLITE_MAGIC = b"SQLite format 3\x00"

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS results (
    key           TEXT PRIMARY KEY,      -- sha256(point_key, code_version)
    point_key     TEXT NOT NULL,         -- sha256(canonical {command, params})
    command       TEXT NOT NULL,
    params        TEXT NOT NULL,         -- canonical JSON
    code_version  TEXT NOT NULL,
    status        TEXT NOT NULL,         -- ok | failed | error | crashed
    message       TEXT NOT NULL,
    result        TEXT NOT NULL,         -- JSON document (see Record.result)
    wall_time     REAL NOT NULL,
    arrays        TEXT,                  -- file name in arrays/, or NULL
    arrays_sha256 TEXT,
    created       REAL NOT NULL
);
CREATE INDEX IF NOT EXISTS results_point ON results (point_key, created);
"""


@lru_cache(maxsize=1)
def code_version() -> str:
    """``__version__ + '+src.' + sha256(package .py files)[:16]``, computed once per process;
    with plugin formulations (:data:`rftbench.formulations.PLUGINS`) loaded, ``'+plugins.' +
    sha256(name, distribution, version, source hash of each)[:16]`` is appended, so a changed
    or upgraded plugin makes the stored records stale.

    The environment variable ``RFTBENCH_CODE_VERSION``, if set, replaces it (for installs
    without source files, and for tests that must not see concurrent edits of the tree).
    """
    import rftbench

    return _code_version(rftbench)


def _code_version(package) -> str:
    """The uncached body of :func:`code_version` for ``package`` (an object with the
    ``__file__`` of a package's ``__init__.py`` and a ``__version__``): a plain function, so
    that it can be tested on a copy of the tree and mutated by mutmut (which leaves decorated
    functions alone)."""
    override = os.environ.get("RFTBENCH_CODE_VERSION")
    if override:
        return override
    root = Path(package.__file__).resolve().parent
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        if "__pycache__" in path.parts:
            continue
        h.update(path.relative_to(root).as_posix().encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    version = f"{package.__version__}+src.{h.hexdigest()[:16]}"
    from ..formulations import PLUGINS

    if PLUGINS:
        hp = hashlib.sha256(canonical_json([PLUGINS[k].as_dict() for k in sorted(PLUGINS)])
                            .encode())
        version += f"+plugins.{hp.hexdigest()[:16]}"
    return version


def canonical_json(obj) -> str:
    """Sorted-key, compact JSON; non-finite numbers are rejected."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def point_key(command: str, params: dict) -> str:
    """Hash of the canonical ``{command, params}`` (independent of the code version)."""
    return hashlib.sha256(canonical_json({"command": command, "params": params})
                          .encode()).hexdigest()


def record_key(pkey: str, version: str) -> str:
    """Primary key of a record: hash of the point key and the code version."""
    return hashlib.sha256(f"{pkey}\n{version}".encode()).hexdigest()


@dataclass
class Record:
    """One stored (or just computed) parameter point.

    Attributes
    ----------
    command : str
    params : dict
        Canonical parameters.
    result : dict
        The JSON document: the runner's dict with ``status`` one :class:`rftbench._util.Status`
        word (``success``, ``acceptable``, ``failed``; ``error``/``crashed`` if it raised or its
        process died), ``message``, ``wall_time`` (s, measured around the runner call) and
        ``counters`` (work counters).
    cached : bool
        Read from the store rather than computed in this call.
    stale : bool
        Computed by another code version (reused only when asked).
    """

    key: str
    point_key: str
    command: str
    params: dict
    code_version: str
    result: dict
    arrays_file: str | None = None
    arrays_sha256: str | None = None
    created: float = 0.0
    cached: bool = False
    stale: bool = False
    store_path: Path | None = field(default=None, repr=False)
    _arrays: dict | None = field(default=None, repr=False)

    @property
    def status(self) -> str:
        """The point's :class:`rftbench._util.Status` word."""
        return str(self.result.get("status", "error"))

    @property
    def ok(self) -> bool:
        return Status.of(self.status).ok

    @property
    def message(self) -> str:
        return self.result.get("message", "")

    @property
    def arrays(self) -> dict | None:
        """Arrays of the point (loaded from the ``.npz`` on first access), or ``None``."""
        if self._arrays is None and self.arrays_file and self.store_path is not None:
            with np.load(self.store_path / _ARRAYS / self.arrays_file,
                         allow_pickle=False) as z:
                self._arrays = {k: z[k] for k in z.files}
        return self._arrays

    def flat(self) -> dict:
        """One tidy row: identifiers, ``param.*``, scalar results, ``counter.*``.

        Lists and nested dicts of the result (and an error's traceback) are left out: they
        stay in the record's JSON and arrays.
        """
        row = {"key": self.key, "command": self.command, "code_version": self.code_version,
               "status": self.status, "message": self.message,
               "wall_time": self.result.get("wall_time")}
        for k, v in self.params.items():
            row[f"param.{k}"] = json.dumps(v) if isinstance(v, list) else v
        for k, v in (self.result.get("counters") or {}).items():
            if _scalar(v) and k not in self.result:       # else it is a result.* column
                row[f"counter.{k}"] = v
        for k, v in self.result.items():
            if k in ("status", "message", "wall_time", "counters", "traceback") \
                    or not _scalar(v) or (k in self.params and self.params[k] == v):
                continue                                   # not scalar, or a param.* echo
            row[f"result.{k}"] = v
        row["arrays"] = f"{_ARRAYS}/{self.arrays_file}" if self.arrays_file else None
        return row


def _sort_key(params: dict) -> tuple:
    """Order points by their parameters (numbers numerically, then strings; None first)."""
    out = []
    for k in sorted(params):
        v = params[k]
        if v is None:
            out.append((k, 0, 0.0, ""))
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            out.append((k, 1, float(v), ""))
        else:
            out.append((k, 2, 0.0, json.dumps(v, sort_keys=True)))
    return tuple(out)


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _scalar(v) -> bool:
    return v is None or isinstance(v, (str, int, float, bool))


class ResultStore:
    """A result store folder (see the module docstring).

    Parameters
    ----------
    path : str or os.PathLike
        Store folder; created (with parents) unless ``readonly``.
    version : str, optional
        Code version to key new records with (default :func:`code_version`; tests override).
    readonly : bool
        Open an existing store without creating or writing anything.

    Raises
    ------
    ValueError
        One line, if the path cannot be used as a store (not a folder, not writable, a file
        that is not an rftbench store, a newer schema).  The path is not modified then.
    """

    def __init__(self, path=DEFAULT_STORE, *, version: str | None = None,
                 readonly: bool = False):
        self.path = Path(path)
        self.version = version or code_version()
        self.readonly = readonly
        self._conn = None
        self._durable = False
        db = self.path / _DB
        if self.path.exists() and not self.path.is_dir():
            raise InputError(f"store path {str(self.path)!r} exists and is not a directory")
        if db.exists():
            if not db.is_file():
                raise InputError(f"store database {str(db)!r} is not a file")
            try:
                with open(db, "rb") as fh:
                    head = fh.read(len(_SQLITE_MAGIC))
            except OSError as exc:
                raise InputError(f"cannot read store database {str(db)!r}: "
                                 f"{exc.strerror or exc}") from None
            if head and head != _SQLITE_MAGIC:
                raise InputError(f"{str(db)!r} is not an rftbench result store (not SQLite)")
        elif readonly:
            raise InputError(f"no result store at {str(self.path)!r} (missing {_DB})")
        if not readonly:
            try:
                (self.path / _ARRAYS).mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise InputError(f"cannot create store {str(self.path)!r}: "
                                 f"{exc.strerror or exc}") from None
            if not os.access(self.path, os.W_OK) or not os.access(self.path / _ARRAYS, os.W_OK):
                raise InputError(f"store {str(self.path)!r} is not writable")
        try:
            self._open(db)
        except sqlite3.Error as exc:
            self.close()
            raise InputError(f"cannot open store {str(self.path)!r}: {exc}") from None
        except BaseException:
            self.close()
            raise

    # ----------------------------------------------------------------- connection
    def _open(self, db: Path) -> None:
        if self.readonly:
            # A read-write connection that never writes: the last connection to close removes
            # the -wal/-shm side files (a mode=ro connection would leave them behind).  A
            # read-only file system falls back to mode=ro.
            try:
                conn = sqlite3.connect(f"file:{db.resolve()}?mode=rw", uri=True, timeout=30,
                                       isolation_level=None)
                conn.execute("SELECT 1 FROM sqlite_master LIMIT 1").fetchall()
            except sqlite3.OperationalError:
                conn = sqlite3.connect(f"file:{db.resolve()}?mode=ro", uri=True, timeout=30,
                                       isolation_level=None)
        else:
            conn = sqlite3.connect(db, timeout=30, isolation_level=None)
        self._conn = conn
        tables = {r[0] for r in conn.execute(
            "SELECT name FROM sqlite_master WHERE type='table'")}
        if tables and not {"meta", "results"} <= tables:
            raise InputError(f"{str(db)!r} is an SQLite database but not an rftbench result "
                             "store")
        if tables:
            row = conn.execute("SELECT value FROM meta WHERE key='schema_version'").fetchone()
            if row is None or row[0] != str(SCHEMA_VERSION):
                raise InputError(f"store {str(self.path)!r} has schema version "
                                 f"{row[0] if row else '?'}; this rftbench reads "
                                 f"{SCHEMA_VERSION}")
        if self.readonly:
            return
        conn.execute("PRAGMA journal_mode=WAL")
        conn.execute("PRAGMA synchronous=NORMAL")
        if not tables:
            with self._tx():
                for stmt in _SCHEMA.split(";"):
                    if stmt.strip():
                        conn.execute(stmt)
                conn.execute("INSERT OR REPLACE INTO meta VALUES ('schema_version', ?)",
                             (str(SCHEMA_VERSION),))
                conn.execute("INSERT OR REPLACE INTO meta VALUES ('created_by', ?)",
                             (self.version,))

    class _Tx:
        def __init__(self, conn):
            self.conn = conn

        def __enter__(self):
            self.conn.execute("BEGIN IMMEDIATE")
            return self.conn

        def __exit__(self, exc_type, exc, tb):
            self.conn.execute("COMMIT" if exc_type is None else "ROLLBACK")
            return False

    def _tx(self):
        return self._Tx(self._conn)

    def close(self) -> None:
        if self._conn is not None:
            self._conn.close()
            self._conn = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    # ----------------------------------------------------------------- reading
    _COLS = ("key, point_key, command, params, code_version, result, arrays, arrays_sha256, "
             "created")

    def _record(self, row) -> Record:
        key, pk, command, params, version, result, arrays, sha, created = row
        return Record(key=key, point_key=pk, command=command, params=json.loads(params),
                      code_version=version, result=json.loads(result), arrays_file=arrays,
                      arrays_sha256=sha, created=created, cached=True,
                      stale=version != self.version, store_path=self.path)

    def lookup(self, point_keys) -> dict[str, Record]:
        """Best record per point key: the current code version's, else the newest stale one."""
        out: dict[str, Record] = {}
        pks = list(dict.fromkeys(point_keys))
        for i in range(0, len(pks), 500):
            chunk = pks[i:i + 500]
            q = (f"SELECT {self._COLS} FROM results WHERE point_key IN "
                 f"({','.join('?' * len(chunk))}) ORDER BY created, rowid")
            for row in self._conn.execute(q, chunk):
                rec = self._record(row)
                old = out.get(rec.point_key)
                if old is None or not (rec.stale and not old.stale):
                    out[rec.point_key] = rec
        return out

    def get(self, command: str, params: dict) -> Record | None:
        """The best record of one point (see :meth:`lookup`), or ``None``."""
        return self.lookup([point_key(command, params)]).get(point_key(command, params))

    def records(self, command: str | None = None, all_versions: bool = False) -> list[Record]:
        """Records in insertion order: one per point (as :meth:`lookup`), or every version."""
        q = f"SELECT {self._COLS} FROM results"
        args = ()
        if command is not None:
            q += " WHERE command = ?"
            args = (command,)
        q += " ORDER BY created, rowid"
        recs = [self._record(r) for r in self._conn.execute(q, args)]
        if all_versions:
            return recs
        best: dict[str, Record] = {}
        for rec in recs:
            old = best.get(rec.point_key)
            if old is None or not (rec.stale and not old.stale):
                best[rec.point_key] = rec
        first = {}
        for rec in recs:
            first.setdefault(rec.point_key, len(first))
        return sorted(best.values(), key=lambda r: first[r.point_key])

    def __len__(self) -> int:
        return self._conn.execute("SELECT COUNT(*) FROM results").fetchone()[0]

    # ----------------------------------------------------------------- writing
    def put(self, command: str, params: dict, result: dict, arrays: dict | None = None,
            *, durable: bool = False) -> Record:
        """Store one point atomically (see the module docstring) and return its record.

        Parameters
        ----------
        result : dict
            The JSON document (must contain ``status``, normalised to a
            :class:`rftbench._util.Status` word); non-finite floats become null.
        arrays : dict or None
            ``name -> array``, written to an ``.npz``.
        durable : bool
            ``fsync`` the ``.npz`` and its folder before committing, and commit with
            ``synchronous=FULL`` (protects against power loss, not only against a killed
            process, for which the default is already atomic).
        """
        if self.readonly:
            raise InputError("store opened read-only")
        if "status" not in result:
            raise InputError("a stored result needs a status")
        doc = jsonable(result)
        doc["status"] = Status.of(doc["status"]).value
        text = json.dumps(doc, sort_keys=True, allow_nan=False)
        pk = point_key(command, params)
        key = record_key(pk, self.version)
        fname = sha = None
        arrays = {str(k): np.asarray(v) for k, v in arrays.items()} if arrays else None
        if arrays:
            buf = io.BytesIO()
            np.savez(buf, **arrays)
            data = buf.getvalue()
            sha = hashlib.sha256(data).hexdigest()
            fname = f"{key[:24]}-{uuid.uuid4().hex[:12]}.npz"
            adir = self.path / _ARRAYS
            atomic_write_bytes(adir / fname, data, durable=durable)
            if durable:
                _fsync_dir(adir)
        if durable and not self._durable:
            self._conn.execute("PRAGMA synchronous=FULL")  # the commit itself reaches the disk
            self._durable = True
        now = time.time()
        with self._tx() as conn:
            old = conn.execute("SELECT arrays FROM results WHERE key = ?", (key,)).fetchone()
            conn.execute("INSERT OR REPLACE INTO results VALUES (?,?,?,?,?,?,?,?,?,?,?,?)",
                         (key, pk, command, canonical_json(params), self.version,
                          doc["status"], str(doc.get("message", "")), text,
                          float(doc.get("wall_time") or 0.0), fname, sha, now))
        if old and old[0] and old[0] != fname:
            try:
                (self.path / _ARRAYS / old[0]).unlink()
            except OSError:
                pass
        return Record(key=key, point_key=pk, command=command, params=json.loads(
            canonical_json(params)), code_version=self.version, result=doc,
            arrays_file=fname, arrays_sha256=sha, created=now, cached=False, stale=False,
            store_path=self.path, _arrays=arrays)

    # ----------------------------------------------------------------- maintenance
    def verify(self) -> list[str]:
        """Integrity problems (empty list when sound): SQLite check, JSON, keys, array files."""
        problems = []
        ic = self._conn.execute("PRAGMA integrity_check").fetchone()[0]
        if ic != "ok":
            problems.append(f"sqlite integrity_check: {ic}")
        q = ("SELECT key, point_key, command, params, code_version, result, arrays, "
             "arrays_sha256 FROM results")
        for key, pk, command, params, version, result, arrays, sha in self._conn.execute(q):
            try:
                p = json.loads(params)
                doc = json.loads(result)
            except ValueError as exc:
                problems.append(f"{key[:12]}: bad JSON: {exc}")
                continue
            if point_key(command, p) != pk or record_key(pk, version) != key:
                problems.append(f"{key[:12]}: key does not match its parameters")
            try:
                Status.of(doc.get("status"))
            except ValueError:
                problems.append(f"{key[:12]}: result with status {doc.get('status')!r}")
            if arrays:
                path = self.path / _ARRAYS / arrays
                try:
                    data = path.read_bytes()
                except OSError:
                    problems.append(f"{key[:12]}: missing arrays file {arrays}")
                    continue
                if hashlib.sha256(data).hexdigest() != sha:
                    problems.append(f"{key[:12]}: arrays file {arrays} does not match its hash")
        return problems

    def gc(self) -> int:
        """Delete array files no row references (left by a killed process); return the count."""
        if self.readonly:
            raise InputError("store opened read-only")
        used = {r[0] for r in self._conn.execute(
            "SELECT arrays FROM results WHERE arrays IS NOT NULL")}
        n = 0
        for f in (self.path / _ARRAYS).iterdir():
            if f.name not in used:
                f.unlink()
                n += 1
        return n

    def export(self, fmt: str, out, *, command: str | None = None,
               all_versions: bool = False) -> int:
        """Write one tidy row per point (:meth:`Record.flat`) as ``csv`` or ``jsonl``.

        Returns the number of rows.
        """
        recs = sorted(self.records(command, all_versions),
                      key=lambda r: (r.command, _sort_key(r.params), r.created))
        rows = [r.flat() for r in recs]
        if fmt == "jsonl":
            for row in rows:
                out.write(json.dumps(row, allow_nan=False) + "\n")
        elif fmt == "csv":
            cols = list(dict.fromkeys(k for row in rows for k in row))
            w = csv.DictWriter(out, fieldnames=cols, lineterminator="\n")
            w.writeheader()
            for row in rows:
                w.writerow({k: ("" if v is None else v) for k, v in row.items()})
        else:
            raise InputError(f"unknown export format {fmt!r} (csv or jsonl)")
        return len(rows)
