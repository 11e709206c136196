"""The one success test of the report: a result is usable iff its ``status`` word is
``success`` or ``acceptable`` (:class:`rftbench._util.Status`).  The solver's own word is
kept beside it as ``solver_status`` and only ever shown, never tested."""
from __future__ import annotations

from .._util import Status

__all__ = ["ok", "solved"]


def ok(res) -> bool:
    """True if ``res`` (a result dict, or a step of one) is present and its status is usable."""
    return res is not None and Status.of(res.get("status")).ok


def solved(step) -> bool:
    """True if the optimiser finished ``step`` (a continuation step of ``rftbench optimize``):
    usable, or ``failed`` only because its time-stepper verification disagrees (the grid does
    not resolve it; rftbench.api's status rule).  Such a step's numbers are shown and checked,
    never labelled optimal; a step IPOPT did not finish has none."""
    return ok(step) or (step is not None and step.get("verification") == "disagrees")
