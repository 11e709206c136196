r"""The work-precision figure of a scorecard (``rftbench score RESULTS --out DIR``).

Significant correct digits (:mod:`rftbench.benchmark.score`) against wall time, one line per
(solver, problem, quantity) with timings, as the work-precision diagrams of the IVP Test Set
and SciMLBenchmarks; the digits the reference itself certifies,
:math:`-\log_{10}(u/|v^*|)`, as a dotted ceiling per problem.  Drawn only from the scored
data: nothing is computed here.
"""
from __future__ import annotations

import math

from .io import pyplot, save_figure

__all__ = ["work_precision_figure"]


def work_precision_figure(report: dict, path) -> bool:
    """Write the figure to ``path`` (PNG); ``False`` (nothing written) without timings."""
    lines = []
    for g in report["groups"]:
        pts = [(r["wall_time_s"], r["digits"]) for r in g["rows"] if r["wall_time_s"]]
        if pts:
            lines.append((g, sorted(pts)))
    if not lines:
        return False
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for g, pts in lines:
        label = f"{g['solver']}: {g['problem']} {g['quantity']}"
        (ln,) = ax.semilogx([p[0] for p in pts], [p[1] for p in pts], "o-", label=label)
        if g["uncertainty"] > 0 and g["reference"] != 0:
            ceil = -math.log10(g["uncertainty"] / abs(g["reference"]))
            ax.axhline(ceil, color=ln.get_color(), ls=":", lw=0.8)
    ax.set_xlabel("wall time (s)")
    ax.set_ylabel("significant correct digits")
    ax.set_title("work-precision (dotted: digits certified by the reference)")
    ax.legend(fontsize=6, loc="best")
    save_figure(fig, path)
    return True
