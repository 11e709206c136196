r"""Periodic composition: the rest of a long run from the rigid motion of its last period.

The model is equivariant under rigid motions of the plane: if :math:`\mathbf X(s,t)` solves
the forced problem, so does :math:`R\mathbf X(s,t)+\mathbf b` (the drag tensor of eq.
``RFT`` and the curvature are frame-indifferent), and the forcing :math:`\kappa_0` is
:math:`T`-periodic.  Once the shape is :math:`T`-periodic -- the transient from the initial
shape decays like :math:`e^{-\lambda_1 t}` (Thm. ``thm:periodic``, eq. ``per_conv``;
:math:`\lambda_1\approx500`) -- the state one period later is the state now moved by one rigid
motion :math:`g=(R_\phi,\mathbf b)`, the same for every later period, so

.. math::

    \mathbf X(s, t + jT) = g^j\,\mathbf X(s, t),\qquad
    g^j\mathbf x = R_{j\phi}\mathbf x + \textstyle\sum_{i<j} R_{i\phi}\mathbf b .

A fixed-step scheme whose step divides :math:`T` has an autonomous discrete period map, which
contracts the shape like the continuous one: composing is then exact to round-off
(measured, case 6, N = 100: the shape after one period and after two agree to 3e-16 for
``method_b`` at dt = 5e-4 and ``method_b_bdf2`` at dt = 1e-3).  A window end off the uniform output
grid makes the grid non-uniform; the fixed step (:func:`~rftbench.formulations.base.step_grid`)
then need not divide the period, and the residual says so (``novel.toml``, method_b, N = 16,
dt = 2e-3, window (2, 4.111): 2.9e-6, so the run is integrated in full).  A tolerance-driven
run takes other steps in every period, so its per-period motion varies at its tolerance
(method_a at rtol 1e-9: shape residual 1e-11-1e-10, :math:`\phi` varying by 1e-8 from period
to period).

:func:`rftbench.api.simulate` (``compose_after = m``) integrates the first ``m`` periods only, measures the shape residual
:func:`rigid_fit` leaves between the states at :math:`(m-1)T` and :math:`mT`, and, if it is
at most ``tol``, builds the samples after :math:`mT` from those of the last period; otherwise
the caller integrates the whole span (the composition is never a silent approximation).
"""
from __future__ import annotations

import math

import numpy as np

from .diagnostics import rotation_matrix
from .formulations.base import RawSolution

__all__ = ["rigid_fit", "composed_times", "compose_samples", "COMPOSE_TOL"]

#: default largest shape residual (max node distance, filament length 1) between the states one
#: period apart at which the run is composed
COMPOSE_TOL = 1e-10


def rigid_fit(A: np.ndarray, B: np.ndarray) -> tuple[float, np.ndarray, float]:
    r"""The rigid motion :math:`g=(R_\phi,\mathbf b)` that best maps the nodes ``A`` onto ``B``
    (both (N+1, 2); least squares with equal node weights, the 2-D Kabsch solution
    :math:`\phi=\operatorname{atan2}(\sum a\times b,\sum a\cdot b)` on centred nodes) and the
    residual :math:`\max_i|\mathbf B_i-g\mathbf A_i|`.

    Returns
    -------
    (phi, b, residual)
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    ca, cb = A.mean(axis=0), B.mean(axis=0)
    a, b = A - ca, B - cb
    phi = math.atan2(float(np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])),
                     float(np.sum(a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1])))
    R = rotation_matrix(phi)
    shift = cb - R @ ca
    res = float(np.max(np.linalg.norm(B - (A @ R.T + shift), axis=1)))
    return phi, shift, res


def composed_times(t_eval: np.ndarray, period: float, m: int):
    r"""Split the output times ``t_eval`` of a run from 0 at :math:`mT`.

    Returns ``(t_int, src, j)``: the times to integrate (those up to :math:`mT`, plus
    :math:`(m-1)T` and :math:`mT` themselves, plus the phases :math:`(m-1)T+\tau` of the later
    outputs :math:`t=(m-1)T+\tau+jT`, :math:`0\le\tau<T`, :math:`j\ge1`), and for every output
    time the index in ``t_int`` of its source sample and its number of periods ``j`` (0 for
    the integrated ones).  Phases within 1e-9 T of a period end count as that end.
    """
    t_eval = np.asarray(t_eval, dtype=float)
    t_m = m * period
    t_a = (m - 1) * period
    eps = 1e-9 * period
    late = t_eval > t_m + eps
    x = (t_eval[late] - t_a) / period
    j = np.floor(x + 1e-9).astype(int)
    tau = np.clip((x - j) * period, 0.0, None)
    tau[tau < eps] = 0.0
    src_t = t_a + tau
    early = t_eval[~late]
    t_int = np.union1d(np.concatenate([early, [t_a, t_m]]), src_t)
    # merge times closer than eps (a phase equal to an early output up to rounding)
    keep = np.concatenate([[True], np.diff(t_int) > eps])
    t_int = t_int[keep]
    idx = np.empty(t_eval.size, dtype=int)
    jj = np.zeros(t_eval.size, dtype=int)
    idx[~late] = _nearest(t_int, early)
    idx[late] = _nearest(t_int, src_t)
    jj[late] = j
    return t_int, idx, jj


def _nearest(grid, t):
    i = np.clip(np.searchsorted(grid, t), 1, grid.size - 1)
    return np.where(np.abs(grid[i - 1] - t) <= np.abs(grid[i] - t), i - 1, i)


def compose_samples(raw, t_eval, src, j, phi: float, shift: np.ndarray):
    r"""The samples at ``t_eval`` from the integrated ``raw`` (a
    :class:`~rftbench.formulations.base.RawSolution` at ``t_int``): sample ``src[k]`` moved
    by :math:`g^{j_k}`; the curvature and tension are frame-indifferent (copied), the tangent
    angles turn by :math:`j\phi`."""
    jmax = int(j.max(initial=0))
    # g^j = (R_{j phi}, b_j), b_{j+1} = R_phi b_j + b: the rotation by its angle, not by powers
    Rs = np.stack([rotation_matrix(k * phi) for k in range(jmax + 1)])
    bs = np.zeros((jmax + 1, 2))
    R1 = rotation_matrix(phi)
    for k in range(1, jmax + 1):
        bs[k] = R1 @ bs[k - 1] + shift
    X = np.einsum("kab,knb->kna", Rs[j], raw.X[src]) + bs[j][:, None, :]
    theta = None if raw.theta is None else np.asarray(raw.theta)[src] + (j * phi)[:, None]
    return RawSolution(np.asarray(t_eval, dtype=float), X, np.asarray(raw.kappa)[src],
                       raw.s_kappa, theta,
                       None if raw.tension is None else np.asarray(raw.tension)[src],
                       raw.s_tension, raw.stretch)
