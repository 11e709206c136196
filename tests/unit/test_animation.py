"""rftbench.animation.animate_swimmer: frames, file, input errors, atomic write."""
from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from rftbench._util import InputError
from rftbench.animation import animate_swimmer


def travelling_wave(nt: int, N: int, T: float = 2.0, U: float = 0.3):
    """A filament of unit length carrying a travelling sine wave and translating at speed -U."""
    t = np.linspace(0.0, T, nt)
    s = np.linspace(0.0, 1.0, N + 1)
    X = np.empty((nt, N + 1, 2))
    X[:, :, 0] = s[None, :] - U * t[:, None]
    X[:, :, 1] = 0.1 * np.sin(2 * np.pi * (s[None, :] - t[:, None]))
    return t, X


def n_frames(path) -> int:
    with Image.open(path) as im:
        assert im.format == "GIF"
        return im.n_frames


@pytest.mark.parametrize("nt, max_frames", [(30, 200), (60, 25)])
def test_gif_frame_count_and_size(tmp_path, nt, max_frames):
    t, X = travelling_wave(nt, 16)
    out = tmp_path / "swim.gif"
    res = animate_swimmer(t, X, out, fps=10, max_frames=max_frames, title="test")
    expected = min(nt, max_frames)
    assert res["path"] == str(out)
    assert res["frames"] == expected
    assert out.stat().st_size > 0 and res["bytes"] == out.stat().st_size
    assert n_frames(out) == expected
    assert sorted(p.name for p in tmp_path.iterdir()) == ["swim.gif"]     # no temp file left


def test_no_trail(tmp_path):
    t, X = travelling_wave(12, 8)
    res = animate_swimmer(t, X, tmp_path / "a.GIF", trail=False)
    assert n_frames(tmp_path / "a.GIF") == res["frames"] == 12


@pytest.mark.parametrize("mutate, word", [
    (lambda t, X, p: (t, X, p.with_suffix(".png")), ".gif"),
    (lambda t, X, p: (t, X, p.parent / "missing" / "x.gif"), "does not exist"),
    (lambda t, X, p: (t, X, p.parent), ".gif"),
    (lambda t, X, p: (t[None, :], X, p), "shape (nt,)"),
    (lambda t, X, p: (t, X[:, :, :1], p), "shape (nt, N+1, 2)"),
    (lambda t, X, p: (t, X[0], p), "shape (nt, N+1, 2)"),
    (lambda t, X, p: (t[:-1], X, p), "time samples"),
    (lambda t, X, p: (t[:1], X[:1], p), "at least 2 time samples"),
    (lambda t, X, p: (t, X[:, :1], p), "at least 2 nodes"),
    (lambda t, X, p: (t, np.where(np.arange(X.size).reshape(X.shape) == 7, np.nan, X), p),
     "non-finite"),
    (lambda t, X, p: (np.where(np.arange(t.size) == 3, np.inf, t), X, p), "non-finite"),
    (lambda t, X, p: (t[::-1], X, p), "increasing"),
])
def test_bad_input_raises_one_line(tmp_path, mutate, word):
    t, X = travelling_wave(10, 8)
    t, X, p = mutate(t, X, tmp_path / "x.gif")
    with pytest.raises(InputError) as err:
        animate_swimmer(t, X, p)
    assert word in str(err.value) and "\n" not in str(err.value)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("kw", [{"fps": 0}, {"fps": float("nan")}, {"max_frames": 0},
                                {"max_frames": 2.5}])
def test_bad_options_raise(tmp_path, kw):
    t, X = travelling_wave(10, 8)
    with pytest.raises(InputError):
        animate_swimmer(t, X, tmp_path / "x.gif", **kw)


def test_failed_write_leaves_no_partial_file(tmp_path, monkeypatch):
    from matplotlib.animation import PillowWriter

    def broken_finish(self):
        with open(self.outfile, "wb") as fh:          # half a GIF, then the disk "fills up"
            fh.write(b"GIF89a-partial")
        raise OSError("No space left on device")

    monkeypatch.setattr(PillowWriter, "finish", broken_finish)
    t, X = travelling_wave(10, 8)
    out = tmp_path / "swim.gif"
    out.write_bytes(b"old result")
    with pytest.raises(OSError, match="No space"):
        animate_swimmer(t, X, out)
    assert out.read_bytes() == b"old result"                    # the old file is intact
    assert sorted(p.name for p in tmp_path.iterdir()) == ["swim.gif"]   # no temp file left

    out.unlink()
    with pytest.raises(OSError):
        animate_swimmer(t, X, out)
    assert list(tmp_path.iterdir()) == []
