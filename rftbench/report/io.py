"""Byte-stable figures for the report (with :mod:`rftbench.animation`, the only users of
matplotlib); every file is written atomically through :mod:`rftbench._util`."""
from __future__ import annotations

import io

from .._util import atomic_write_bytes, atomic_write_json as write_json, atomic_write_npz as write_npz

__all__ = ["write_json", "write_npz", "save_figure", "pyplot"]


def pyplot():
    """matplotlib.pyplot on the Agg backend with deterministic settings."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    plt.rcParams.update({"figure.dpi": 100, "savefig.dpi": 110, "font.size": 9,
                         "axes.grid": True, "grid.alpha": 0.3, "svg.hashsalt": "rftbench",
                         "path.simplify": False})
    return plt


def save_figure(fig, path) -> None:
    """Save a PNG without the Software/date metadata, so reruns are byte-identical.  A figure
    without constrained layout is cropped to its artists (``bbox_inches="tight"``); one with
    it already fits them, and the crop's extra layout pass would cost it ~30 % more CPU
    (measured: 0.89 against 0.63 s for a 1 x 2 log-log figure of 16 curves)."""
    from matplotlib.layout_engine import ConstrainedLayoutEngine

    crop = {} if isinstance(fig.get_layout_engine(), ConstrainedLayoutEngine) else {
        "bbox_inches": "tight"}
    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None}, **crop)
    pyplot().close(fig)
    atomic_write_bytes(path, buf.getvalue())
