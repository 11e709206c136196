"""The report's figures and Markdown, one ``render_<key>(ctx, data) -> str`` per section.

A renderer reads the plain data its ``compute_<key>`` returned, draws the figures
(matplotlib, through :mod:`rftbench.report.io`) and writes the section's Markdown; it runs no
solve and records no claim or check.
"""


def not_available(title: str, what: str) -> str:
    return f"## {title}\n\n**Not available yet:** {what}. No numbers are shown for it."
