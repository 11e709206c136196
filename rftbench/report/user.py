r"""``rftbench report --problem FILE.toml``: the verification report of a user's own stroke.

:func:`build_problem_report` computes (:mod:`rftbench.report.user_compute`, cached in the
sweep store ``out_dir/store``), renders (:mod:`rftbench.report.user_render`) and writes

* ``out_dir/index.md`` -- the report;
* ``out_dir/figures/*.png``;
* ``out_dir/data/report.json`` -- every number of it (non-finite -> ``null``).
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

from .._util import atomic_write_json, atomic_write_text

__all__ = ["build_problem_report"]


def build_problem_report(problem: str, out_dir, *, quick: bool = True, progress=False,
                         overrides: dict | None = None, _levels: dict | None = None) -> dict:
    """Compute, render and write the report of ``problem``.

    Parameters
    ----------
    problem : str
        A problem file ``*.toml`` (or a registry case name).
    out_dir : path
        Report folder (created); its ``store`` sub-folder caches every run.
    quick : bool
        Quick ladders (a few minutes) or the full ones.
    progress : bool or callable(str)
        ``True``: one line per run on stderr.
    overrides : dict, optional
        ``gamma``, ``omega``, ``amplitude``, ``constants.NAME``.

    Returns
    -------
    dict
        ``out`` (the folder holding ``index.md``), ``quick``, ``wall_time_s``, ``checks``,
        ``failed_checks`` (their number), ``failed`` (which), ``problem``.
    """
    from ..sweep import ResultStore
    from .user_compute import compute_problem_report
    from .user_render import render_problem_report

    t0 = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if progress is True:
        def progress(msg):                     # noqa: F811
            print(f"[{time.perf_counter() - t0:7.1f} s] {msg}", file=sys.stderr, flush=True)
    store = ResultStore(out / "store")
    try:
        data = compute_problem_report(problem, quick=quick, store=store, overrides=overrides,
                                      progress=progress or None, _levels=_levels)
    finally:
        close = getattr(store, "close", None)
        if close is not None:
            close()
    md = render_problem_report(data, out)
    atomic_write_json(out / "data" / "report.json", data)
    atomic_write_text(out / "index.md", md)
    failed = [c for c in data["checks"] if c["passed"] is False]
    return {"out": str(out), "quick": bool(quick),
            "wall_time_s": round(time.perf_counter() - t0, 2), "checks": len(data["checks"]),
            "failed_checks": len(failed),
            "failed": [f"{c['subject']}: {c['check']}" for c in failed],
            "problem": data["problem"]["name"]}
