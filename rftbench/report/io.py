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
    """Save a PNG without the Software/date metadata, so reruns are byte-identical."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None}, bbox_inches="tight")
    pyplot().close(fig)
    atomic_write_bytes(path, buf.getvalue())
