"""The report's figures and Markdown, one ``render_<key>(ctx, data) -> str`` per section.

A renderer reads the plain data its ``compute_<key>`` returned, draws the figures
(matplotlib, through :mod:`rftbench.report.io`) and writes the section's Markdown; it runs no
solve and records no claim or check.
"""

import itertools

#: marker cycle of the per-formulation curves: any number of registered formulations (plugins
#: too) gets one, repeating after ``len(MARKERS)``
MARKERS = "osd^v<>PXh*"


def markers(names, style: str = "") -> dict:
    """``{name: marker + style}`` for every name, the markers cycling (never a missing key)."""
    return {n: m + style for n, m in zip(names, itertools.cycle(MARKERS))}


def not_available(title: str, what: str) -> str:
    return f"## {title}\n\n**Not available yet:** {what}. No numbers are shown for it."
