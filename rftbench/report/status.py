"""The one success test of the report: a result is usable iff its ``status`` word is
``success`` or ``acceptable`` (:class:`rftbench._util.Status`).  The solver's own word is
kept beside it as ``solver_status`` and only ever shown, never tested."""
from __future__ import annotations

from .._util import Status

__all__ = ["ok"]


def ok(res) -> bool:
    """True if ``res`` (a result dict, or a step of one) is present and its status is usable."""
    return res is not None and Status.of(res.get("status")).ok
