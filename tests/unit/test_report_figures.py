"""Report figures (rftbench/report/io.py): a constrained-layout figure is saved at its own
size (the layout already fits its artists), any other is cropped to its artists, so a legend
placed below the axes is kept; reruns are byte-identical."""
from __future__ import annotations

import struct

from rftbench.report.io import pyplot, save_figure


def _png_size(path):
    w, h = struct.unpack(">II", path.read_bytes()[16:24])
    return w, h


def _figure(constrained):
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(4.0, 3.0), constrained_layout=constrained)
    ax.plot([1, 2, 3], [3, 1, 2], label="a long legend entry below the axes")
    ax.legend(loc="upper left", bbox_to_anchor=(0.0, -0.14))
    return fig


def test_constrained_figures_keep_their_size_others_are_cropped(tmp_path):
    dpi = pyplot().rcParams["savefig.dpi"]
    save_figure(_figure(True), tmp_path / "c.png")
    assert _png_size(tmp_path / "c.png") == (round(4.0 * dpi), round(3.0 * dpi))
    save_figure(_figure(False), tmp_path / "t.png")
    w, h = _png_size(tmp_path / "t.png")
    assert h > 3.0 * dpi                          # grown to hold the legend below the axes


def test_reruns_are_byte_identical(tmp_path):
    for name in ("a.png", "b.png"):
        save_figure(_figure(True), tmp_path / name)
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()
