r"""Animated GIF of a swimming filament in the lab frame.

The one module outside :mod:`rftbench.report` that imports matplotlib; it does so lazily, inside
:func:`animate_swimmer`, on the Agg backend, so ``import rftbench`` never pulls matplotlib in.
"""
from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from ._util import InputError, atomic_path, check_writable

__all__ = ["animate_swimmer"]

_MARGIN = 0.05          # of the larger side of the trajectory's bounding box
_TRAIL_LINES = 40       # at most this many faded snapshots behind the current filament


def _check_inputs(t, X, path, fps, max_frames):
    """Validate and convert; every failure is a one-line :class:`InputError`."""
    try:
        t = np.asarray(t, dtype=float)
        X = np.asarray(X, dtype=float)
    except (TypeError, ValueError):
        raise InputError("t and X must be numeric arrays") from None
    if t.ndim != 1:
        raise InputError(f"t must have shape (nt,), got {t.shape}")
    if X.ndim != 3 or X.shape[2] != 2:
        raise InputError(f"X must have shape (nt, N+1, 2), got {X.shape}")
    if X.shape[0] != t.shape[0]:
        raise InputError(f"X has {X.shape[0]} time samples but t has {t.shape[0]}")
    if t.shape[0] < 2:
        raise InputError(f"need at least 2 time samples, got {t.shape[0]}")
    if X.shape[1] < 2:
        raise InputError(f"need at least 2 nodes per filament, got {X.shape[1]}")
    if not np.all(np.isfinite(t)):
        raise InputError("t contains non-finite values")
    if not np.all(np.isfinite(X)):
        raise InputError("X contains non-finite values")
    if not np.all(np.diff(t) > 0):
        raise InputError("t must be strictly increasing")
    if isinstance(fps, bool) or not isinstance(fps, (int, float, np.integer, np.floating)) \
            or not math.isfinite(fps) or fps <= 0:
        raise InputError(f"fps must be a positive number, got {fps!r}")
    if isinstance(max_frames, bool) or not isinstance(max_frames, (int, np.integer)) \
            or max_frames < 1:
        raise InputError(f"max_frames must be a positive integer, got {max_frames!r}")
    if not str(os.fspath(path)).lower().endswith(".gif"):
        raise InputError(f"animation path must end in .gif, got {str(path)!r}")
    return t, X, check_writable(path)


def _frame_indices(nt: int, max_frames: int) -> np.ndarray:
    """``min(nt, max_frames)`` distinct sample indices, uniform in index, first and last kept."""
    nf = min(nt, int(max_frames))
    if nf == 1:
        return np.array([0])
    return np.rint(np.linspace(0, nt - 1, nf)).astype(int)   # step >= 1: strictly increasing


def _limits(X: np.ndarray):
    """Bounding box of the whole trajectory plus a margin (never degenerate)."""
    lo = X.reshape(-1, 2).min(axis=0)
    hi = X.reshape(-1, 2).max(axis=0)
    span = float(max(hi[0] - lo[0], hi[1] - lo[1]))
    pad = _MARGIN * span if span > 0 else 0.5
    lo, hi = lo - pad, hi + pad
    return (lo[0], hi[0]), (lo[1], hi[1])


def animate_swimmer(t, X, path, *, fps=20, max_frames=200, trail=True, title=None) -> dict:
    r"""Write an animated GIF of a filament swimming in the lab frame.

    Each frame shows the filament at one time as a thick line; behind it, when ``trail`` is set,
    earlier snapshots faded (older is fainter) and coloured by time (colour bar labelled
    :math:`t`); and the path of the basepoint :math:`\mathbf X(0,t)` traced so far as a thin
    line.  The axes have equal aspect and limits fixed, for the whole animation, to the bounding
    box of the whole trajectory plus a margin; the title shows the current time.

    Parameters
    ----------
    t : array_like, shape (nt,)
        Sample times, finite and strictly increasing, ``nt >= 2``.
    X : array_like, shape (nt, N+1, 2)
        Node positions of the filament in the lab frame at each time; node 0 is the basepoint.
    path : str or os.PathLike
        Output file; must end in ``.gif`` and its folder must exist and be writable.  The GIF
        is rendered to a temporary file in that folder and moved into place with
        :func:`os.replace`, so a failed or killed run leaves the old file (or none), never a
        partial one.
    fps : float, optional
        Frames per second of the GIF (default 20).
    max_frames : int, optional
        At most this many frames (default 200): the samples are subsampled uniformly in index,
        first and last kept; ``min(nt, max_frames)`` frames are written.
    trail : bool, optional
        Draw the faded, time-coloured earlier snapshots and the colour bar (default True).
    title : str, optional
        Text put before the current time in each frame's title.

    Returns
    -------
    dict
        ``{"path": str, "frames": int, "bytes": int}``: the file written, the number of frames
        rendered and the file size.

    Raises
    ------
    rftbench._util.InputError
        On wrong shapes, non-finite values, fewer than 2 samples, non-increasing ``t``, a bad
        ``fps``/``max_frames``, a path not ending in ``.gif`` or not writable (one line, before
        any rendering).

    Notes
    -----
    GIF frame delays are whole hundredths of a second, so the played rate is ``fps`` rounded
    accordingly.  GIF readers may merge consecutive identical frames; the title changes every
    frame (the time is printed with enough decimals to tell frames apart), so they do not.
    """
    t, X, out = _check_inputs(t, X, path, fps, max_frames)
    idx = _frame_indices(t.shape[0], max_frames)
    nf = idx.size

    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter
    from matplotlib.cm import ScalarMappable
    from matplotlib.collections import LineCollection
    from matplotlib.colors import Normalize

    (x0, x1), (y0, y1) = _limits(X)
    # figure shaped to the (equal-aspect) box: a long swim gives a wide, short figure
    ratio = (y1 - y0) / (x1 - x0)
    plot_w, plot_h = (5.0, max(5.0 * ratio, 1.2)) if ratio <= 1 else (max(5.0 / ratio, 1.6), 5.0)
    width, height = plot_w + (1.6 if trail else 1.0), plot_h + 1.1

    # enough decimals that consecutive frame times print differently
    dt_min = float(np.min(np.diff(t[idx]))) if nf > 1 else 1.0
    decimals = int(np.clip(math.ceil(-math.log10(dt_min)) + 1, 0, 10)) if dt_min < 1 else 2
    prefix = f"{title}   " if title else ""

    cmap = plt.get_cmap("viridis")
    norm = Normalize(vmin=float(t[0]), vmax=float(t[-1]))

    fig, ax = plt.subplots(figsize=(width, height), dpi=80)
    fig.subplots_adjust(left=0.8 / width, right=1 - (0.8 if trail else 0.2) / width,
                        bottom=0.6 / height, top=1 - 0.4 / height)
    # Animation.save redraws the figure after each frame (canvas.draw_idle, which on Agg draws
    # at once) and then again in the writer's savefig; the first drawing is never seen, and it
    # would double the cost.  This figure is ours alone.
    fig.canvas.draw_idle = lambda *args, **kwargs: None
    try:
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_aspect("equal", adjustable="box")
        ax.set_autoscale_on(False)
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        ax.grid(True, alpha=0.3)

        trail_lc = None
        if trail:
            trail_lc = LineCollection([], linewidths=1.2, zorder=1)
            ax.add_collection(trail_lc)
            from mpl_toolkits.axes_grid1 import make_axes_locatable

            cax = make_axes_locatable(ax).append_axes("right", size=0.15, pad=0.12)
            fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), cax=cax, label="t")
        (base_line,) = ax.plot([], [], color="0.35", lw=0.8, zorder=2, label="X(0,t)")
        (fil_line,) = ax.plot([], [], color="k", lw=3.0, solid_capstyle="round", zorder=3)
        (base_dot,) = ax.plot([], [], "o", color="C3", ms=4, zorder=4)
        ttl = ax.set_title("")

        def draw(f):
            i = int(idx[f])
            fil_line.set_data(X[i, :, 0], X[i, :, 1])
            base_line.set_data(X[: i + 1, 0, 0], X[: i + 1, 0, 1])
            base_dot.set_data([X[i, 0, 0]], [X[i, 0, 1]])
            if trail_lc is not None:
                past = idx[:f]
                if past.size > _TRAIL_LINES:
                    past = past[np.rint(np.linspace(0, past.size - 1, _TRAIL_LINES)).astype(int)]
                if past.size:
                    colors = cmap(norm(t[past]))
                    age = np.arange(1, past.size + 1) / past.size        # newest -> 1
                    colors[:, 3] = 0.08 + 0.5 * age
                    trail_lc.set_segments(list(X[past]))
                    trail_lc.set_color(colors)
                else:
                    trail_lc.set_segments([])
            ttl.set_text(f"{prefix}t = {t[i]:.{decimals}f}")
            return fil_line, base_line, base_dot, ttl

        anim = FuncAnimation(fig, draw, frames=nf, init_func=lambda: draw(0), blit=False,
                             repeat=False, cache_frame_data=False)
        with atomic_path(out, suffix=".tmp.gif") as tmp:
            anim.save(tmp, writer=PillowWriter(fps=fps), dpi=80)
    finally:
        plt.close(fig)
    return {"path": os.fspath(out), "frames": int(nf), "bytes": int(Path(out).stat().st_size)}
