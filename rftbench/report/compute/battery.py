r"""Computation of the verification-battery section: ``rftbench verify`` in the report.

The shipped battery (:func:`rftbench.testing.check_formulation`: declared space and time
orders by least-squares fit, tolerance proportionality, passive energy decay and the energy
identity, decay rate vs :math:`2\lambda_1`, invariances, inextensibility, the linear limit and
agreement with the reference solutions) on **every registered formulation** — plugins loaded
through the ``rftbench.formulations`` entry points included — each at its declared
:class:`~rftbench.formulations.Tuning`.  One sweep-store point per formulation (runner
``_report_battery``: cached by the code version, which includes every plugin's distribution
version and source hash).  The full report runs the full battery on every formulation; the
quick report (kept to a few minutes) the quick battery on the plugins only (the built-ins' quick
battery runs in CI, ``tests/verification``).  Every row enters the report's check matrix as ``battery: <check>`` of its formulation.
"""
from __future__ import annotations

from ..context import formulations
from ...sweep import Param, register_runner

__all__ = ["compute_battery", "battery_methods"]


@register_runner("_report_battery", params=(
    Param("method", "str"),
    Param("quick", "bool", True, help="the quick ladders"),
), description="report: the verification battery (rftbench verify) on one formulation",
    replace=True)
def _run_battery(p):
    from ...testing import check_formulation

    m = check_formulation(p["method"], quick=p["quick"])
    return {"status": "success", "wall_time_s": m.wall_time_s, **m.to_dict()}, None


def battery_methods(quick: bool) -> list[str]:
    """The formulations of the section: every registered one (registry order) in the full
    report, the plugins in the quick report."""
    from ...formulations import PLUGINS

    return [m for m in formulations() if not quick or m in PLUGINS]


def compute_battery(ctx) -> dict:
    from ...formulations import PLUGINS

    meths = battery_methods(ctx.quick)
    if not meths:
        return {"unavailable": True, "quick": bool(ctx.quick)}

    point = lambda m: {"method": m, "quick": bool(ctx.quick)}      # noqa: E731
    ctx.prefetch_points("_report_battery", [point(m) for m in meths])   # side by side (a pool)
    out = []
    for m in meths:
        res, _ = ctx.compute("_report_battery", point(m))
        rows = res.get("rows") or []
        if not rows:
            ctx.check(m, "battery: ran", float("nan"), False, res.get("message", "no result"))
        for r in rows:
            ctx.check(m, f"battery: {r['check']}", r["value"], r["passed"], r["detail"])
        out.append({"method": m, "plugin": m in PLUGINS, "passed": bool(res.get("passed")),
                    "n_checks": len(rows), "failed": res.get("failed", []),
                    "wall_time_s": res.get("wall_time_s"), "rows": rows})
    return {"quick": bool(ctx.quick), "methods": out}
