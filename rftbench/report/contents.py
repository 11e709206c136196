"""The report's contents: its sections in reading order, each a pair of functions.

``compute(ctx) -> dict`` runs the solves, records claims and checks on ``ctx`` and returns
plain data (:mod:`rftbench.report.compute`, no plotting library); ``render(ctx, data) -> str``
draws the figures and writes the section's Markdown (:mod:`rftbench.report.render`).
:func:`rftbench.report.build.build_report` runs them in the order of :data:`SECTIONS`.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from .compute.battery import compute_battery
from .compute.bench import compute_performance
from .compute.inext import compute_inextensibility
from .compute.linear import compute_eigenpairs, compute_linear, compute_linear_optimisation
from .compute.nlopt import compute_nonlinear_optimum
from .compute.periodic import compute_periodic
from .compute.sim import compute_appendix, compute_intterm, compute_swimmers, compute_table
from .compute.verify import compute_amplitude, compute_verify_energy, compute_verify_orders
from .render.battery import render_battery
from .render.bench import render_performance
from .render.inext import render_inextensibility
from .render.linear import render_eigenpairs, render_linear, render_linear_optimisation
from .render.nlopt import render_nonlinear_optimum
from .render.periodic import render_periodic
from .render.sim import render_appendix, render_intterm, render_swimmers, render_table
from .render.verify import render_amplitude, render_verify_energy, render_verify_orders

__all__ = ["Section", "SECTIONS", "section_markdown"]


@dataclass(frozen=True)
class Section:
    key: str
    compute: Callable
    render: Callable


SECTIONS = (
    Section("eigenpairs", compute_eigenpairs, render_eigenpairs),
    Section("linear", compute_linear, render_linear),
    Section("linear_optimisation", compute_linear_optimisation, render_linear_optimisation),
    Section("swimmers", compute_swimmers, render_swimmers),
    Section("intterm", compute_intterm, render_intterm),
    Section("table", compute_table, render_table),
    Section("periodic", compute_periodic, render_periodic),
    Section("nonlinear_optimum", compute_nonlinear_optimum, render_nonlinear_optimum),
    Section("appendix", compute_appendix, render_appendix),
    Section("verify_orders", compute_verify_orders, render_verify_orders),
    Section("verify_energy", compute_verify_energy, render_verify_energy),
    Section("battery", compute_battery, render_battery),
    Section("amplitude", compute_amplitude, render_amplitude),
    Section("performance", compute_performance, render_performance),
    Section("inextensibility", compute_inextensibility, render_inextensibility),
)


def section_markdown(key: str, ctx) -> str:
    """Compute and render the section ``key`` alone (its claims and checks land on ``ctx``)."""
    sec = next(s for s in SECTIONS if s.key == key)
    return sec.render(ctx, sec.compute(ctx))
