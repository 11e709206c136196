"""Parameter sweeps that survive and scale.

* :mod:`.spec` — TOML/dict specs: a command, fixed options, axes (lists or ranges).
* :mod:`.runners` — the registry command -> ``callable(params) -> (result, arrays)``.
* :mod:`.store` — the result store (SQLite in WAL mode + ``.npz``), atomic per point.
* :mod:`.executors` — serial, local process pool, Dask distributed.
* :func:`run_sweep` / :func:`run_point` — compute only what the store lacks.

Example
-------
>>> from rftbench.sweep import run_point
>>> rec = run_point("linear", {"case": "6"}, store=None)
>>> rec.status, round(rec.result["mean_speed_converged"], 6)
('ok', -0.017629)
"""
from .core import SweepResult, run_point, run_points, run_sweep
from .executors import DaskExecutor, PoolExecutor, SerialExecutor, make_executor
from .runners import RUNNERS, Param, Runner, get_runner, register_runner
from .spec import SweepSpec, builtin_specs, load_spec
from .store import DEFAULT_STORE, Record, ResultStore, code_version, point_key

__all__ = ["run_sweep", "run_points", "run_point", "SweepResult", "SweepSpec", "load_spec", "builtin_specs",
           "ResultStore", "Record", "code_version", "point_key", "DEFAULT_STORE", "RUNNERS",
           "Runner", "Param", "register_runner", "get_runner",
           "make_executor", "SerialExecutor", "PoolExecutor", "DaskExecutor"]
