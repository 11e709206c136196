r"""Diagnostics of a :class:`~rftbench.formulations.base.Trajectory`, shared by all formulations.

Everything here is a function of the sampled output only (``t``, node positions ``X``,
curvature samples ``kappa`` at ``s_kappa``) and of the exact forcing, so every formulation is
measured the same way.

Conventions
-----------
* Arclength integrals over the polygon use the trapezoidal rule on the given sample points
  (exact for piecewise-linear data; second order otherwise).  Curvature integrals use the
  trapezoidal rule on ``s_kappa``; if ``s_kappa`` does not contain the ends, the ends are
  appended with :math:`\kappa=\kappa_0` (the torque-free condition of eq. ``BCs0``).
* Time derivatives of sampled quantities (:func:`swimming_velocity`, :func:`rate_of_work`,
  :func:`energy_identity_residual`) use fourth-order finite differences on uniform samples
  (central in the interior, one-sided fourth order at the two ends), second order
  (``numpy.gradient``) on non-uniform samples.  Their accuracy is set by the output spacing,
  not by the integrator: sample finely (e.g. 50 or more per period) when you need them.
* Window integrals in time use the trapezoidal rule on the samples in the window; for a
  periodic integrand (the periodic orbit, Thm. ``thm:periodic``) on uniform samples spanning
  whole periods it converges spectrally (Euler-Maclaurin: all end corrections cancel).
"""
from __future__ import annotations

import math

import numpy as np

from ._util import InputError, finite_float
from .model import Combination, Poly, Reflected, Shape

__all__ = [
    "basepoint_displacement", "centroid", "centroid_displacement", "time_derivative",
    "swimming_velocity", "curvature_with_ends", "predicted_speed", "predicted_displacement",
    "observed_displacement", "window_indices", "elastic_energy", "dissipation",
    "rate_of_work", "energy_identity_residual", "curvature_samples_with_ends",
    "inextensibility_error", "end_to_end",
    "rigid_motion_shape", "apply_rigid_motion", "rotation_matrix", "fit_order", "richardson",
    "geometric_rate",
    "mean_speed", "TRANSFORMS", "transformed_problem",
]


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------
def _trapz(y, x, axis=-1):
    return np.trapezoid(y, x, axis=axis) if hasattr(np, "trapezoid") else np.trapz(y, x, axis=axis)


def _is_uniform(t: np.ndarray) -> bool:
    if t.size < 3:
        return False
    d = np.diff(t)
    return bool(np.max(np.abs(d - d.mean())) <= 1e-9 * abs(d.mean()))


def time_derivative(y: np.ndarray, t: np.ndarray) -> np.ndarray:
    r"""Derivative along axis 0 of samples ``y`` at times ``t``.

    Uniform samples (at least 5): fourth-order central differences
    :math:`(y_{k-2}-8y_{k-1}+8y_{k+1}-y_{k+2})/(12\Delta t)` in the interior and the fourth-order
    one-sided 5-point formulas at the two first and two last samples.  Otherwise second order
    (``numpy.gradient``, ``edge_order=2``).
    """
    y = np.asarray(y, dtype=float)
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        raise InputError("need at least 2 samples for a time derivative")
    if t.size < 5 or not _is_uniform(t):
        return np.gradient(y, t, axis=0, edge_order=2 if t.size >= 3 else 1)
    dt = t[1] - t[0]
    d = np.empty_like(y)
    d[2:-2] = (y[:-4] - 8 * y[1:-3] + 8 * y[3:-1] - y[4:]) / (12 * dt)
    # one-sided 4th order: f'(0) = (-25 f0 + 48 f1 - 36 f2 + 16 f3 - 3 f4) / 12h
    d[0] = (-25 * y[0] + 48 * y[1] - 36 * y[2] + 16 * y[3] - 3 * y[4]) / (12 * dt)
    d[1] = (-3 * y[0] - 10 * y[1] + 18 * y[2] - 6 * y[3] + y[4]) / (12 * dt)
    d[-1] = (25 * y[-1] - 48 * y[-2] + 36 * y[-3] - 16 * y[-4] + 3 * y[-5]) / (12 * dt)
    d[-2] = (3 * y[-1] + 10 * y[-2] - 18 * y[-3] + 6 * y[-4] - y[-5]) / (12 * dt)
    return d


def richardson(v_coarse, v_fine, p: float):
    """Richardson extrapolation of two levels refined by 2 with order ``p``:
    :math:`v_f+(v_f-v_c)/(2^p-1)` (arrays or scalars)."""
    return v_fine + (v_fine - v_coarse) / (2.0 ** p - 1.0)


def geometric_rate(n, err, floor: float = 0.0) -> tuple[float, int, bool]:
    r"""Geometric (spectral) convergence :math:`e\approx Ce^{-bN}`: ``(b, used, monotone)``.

    ``b`` is minus the least-squares slope of :math:`\log e` against :math:`N` over the points
    above ``floor`` (the round-off/tolerance floor; ``nan`` when fewer than two remain),
    ``used`` their number, ``monotone`` whether ``e`` decreases strictly over them."""
    n = np.asarray(n, dtype=float)
    e = np.abs(np.asarray(err, dtype=float))
    keep = np.isfinite(e) & (e > floor)
    if keep.sum() < 2:
        return float("nan"), int(keep.sum()), False
    n, e = n[keep], e[keep]
    b = -float(np.polyfit(n, np.log(e), 1)[0])
    return b, int(keep.sum()), bool(np.all(np.diff(e) < 0))


def fit_order(h, err, floor: float | None = None) -> float:
    r"""Observed order :math:`p` of :math:`e\approx Ch^p`: the least-squares slope of
    :math:`\log e` against :math:`\log h` (``h`` a step or :math:`1/N`).

    Without ``floor`` every error must be positive (else ``ValueError``).  With ``floor``,
    points with :math:`|e|\le` ``floor`` (at the round-off or tolerance floor) are dropped
    first; fewer than two points left gives ``nan``.
    """
    h = np.asarray(h, dtype=float)
    err = np.abs(np.asarray(err, dtype=float)) if floor is not None else np.asarray(err, dtype=float)
    if floor is not None:
        keep = np.isfinite(err) & (err > floor) & (h > 0)
        if keep.sum() < 2:
            return float("nan")
        h, err = h[keep], err[keep]
    if h.size < 2 or np.any(err <= 0) or np.any(h <= 0):
        raise InputError("fit_order needs >= 2 positive step sizes and errors")
    return float(np.polyfit(np.log(h), np.log(err), 1)[0])


# --------------------------------------------------------------------------------------------
# displacement and velocity
# --------------------------------------------------------------------------------------------
def basepoint_displacement(traj) -> np.ndarray:
    r""":math:`\mathbf X(0,t)-\mathbf X(0,t_0)`, shape ``(nt, 2)``."""
    x0 = traj.X[:, 0, :]
    return x0 - x0[:1]


def centroid(traj) -> np.ndarray:
    r"""Centroid :math:`\int_0^1\mathbf X\,ds` of the polygon (trapezoid on the nodes, exact for
    the piecewise-linear curve), shape ``(nt, 2)``."""
    s = np.linspace(0.0, 1.0, traj.X.shape[1])
    return _trapz(traj.X, s, axis=1)


def centroid_displacement(traj) -> np.ndarray:
    """Centroid displacement from the first sample, shape ``(nt, 2)``."""
    c = centroid(traj)
    return c - c[:1]


def swimming_velocity(traj) -> np.ndarray:
    r"""Swimming velocity :math:`\mathbf V(t)=\frac{d}{dt}\int_0^1\mathbf X\,ds` (eq.
    ``basepoint``), from the sampled centroid by :func:`time_derivative` (fourth-order finite
    differences on uniform samples).  Shape ``(nt, 2)``."""
    return time_derivative(centroid(traj), traj.t)


def window_indices(t: np.ndarray, window) -> tuple[int, int]:
    """Indices of the samples equal (to 1e-9 relative) to the window ends ``(T1, T2)``."""
    t = np.asarray(t, dtype=float)
    T1, T2 = (finite_float(window[0], "window start"), finite_float(window[1], "window end"))
    if not T2 > T1:
        raise InputError(f"window must have T2 > T1, got {window}")
    tol = 1e-9 * max(1.0, abs(T2))
    i1 = int(np.argmin(np.abs(t - T1)))
    i2 = int(np.argmin(np.abs(t - T2)))
    if abs(t[i1] - T1) > tol or abs(t[i2] - T2) > tol:
        raise InputError(f"window {window} ends are not output samples; include them in t_eval")
    return i1, i2


def observed_displacement(traj, window) -> float:
    r"""Observed displacement :math:`x_0(T_2)-x_0(T_1)` of the basepoint (Table
    ``tab:comparison``)."""
    i1, i2 = window_indices(traj.t, window)
    return float(traj.X[i2, 0, 0] - traj.X[i1, 0, 0])


def mean_speed(traj, window) -> dict:
    r"""Mean swimming speed over ``window`` :math:`[T_1,T_2]` along the swimming direction.

    With the centroid displacement :math:`\Delta\mathbf c=\mathbf c(T_2)-\mathbf c(T_1)`
    and the mean orientation :math:`\bar\theta` (time average over the window -- trapezoid on
    the samples, spectral for periodic data on a uniform grid -- of the length-weighted mean
    segment angle), ``mean_speed`` :math:`=\Delta\mathbf c\cdot\mathbf e(\bar\theta)/(T_2-T_1)`:
    the displacement per unit time along the body (negative: towards the :math:`s=0` end when
    the fibre lies along +x), the definition of the periodic orbit's mean speed in
    :mod:`rftbench.optimize`.  Also ``speed_magnitude`` :math:`|\Delta\mathbf c|/(T_2-T_1)`,
    ``mean_orientation`` :math:`\bar\theta` and ``displacement`` :math:`\Delta\mathbf c`.
    Over whole periods after the transient it equals the periodic orbit's value.
    """
    i1, i2 = window_indices(traj.t, window)
    cen = centroid(traj)
    dc = cen[i2] - cen[i1]
    seg = np.diff(traj.X, axis=1)                                  # (nt, n, 2)
    ang = np.unwrap(np.arctan2(seg[..., 1], seg[..., 0]), axis=1)
    ln = np.linalg.norm(seg, axis=2)
    th = np.sum(ang * ln, axis=1) / np.sum(ln, axis=1)
    tw = traj.t[i1:i2 + 1]
    thbar = float(_trapz(th[i1:i2 + 1], tw) / (tw[-1] - tw[0]))
    span = float(traj.t[i2] - traj.t[i1])
    return {"mean_speed": float(dc @ np.array([math.cos(thbar), math.sin(thbar)]) / span),
            "speed_magnitude": float(np.linalg.norm(dc) / span),
            "mean_orientation": thbar, "displacement": dc.tolist()}


def end_to_end(traj) -> np.ndarray:
    r""":math:`|\mathbf X(1,t)-\mathbf X(0,t)|`, shape ``(nt,)``."""
    return np.linalg.norm(traj.X[:, -1, :] - traj.X[:, 0, :], axis=1)


# --------------------------------------------------------------------------------------------
# curvature-based quantities
# --------------------------------------------------------------------------------------------
def curvature_with_ends(traj) -> tuple[np.ndarray, np.ndarray]:
    r"""``(s, kappa)`` with the ends included: missing ends get :math:`\kappa=\kappa_0` (eq.
    ``BCs0``)."""
    return curvature_samples_with_ends(traj.raw.s_kappa, traj.raw.kappa, traj.t, traj.forcing)


def curvature_samples_with_ends(s, kappa, t, forcing) -> tuple[np.ndarray, np.ndarray]:
    r""":func:`curvature_with_ends` on arrays: ``s`` (``(m,)``), ``kappa`` (``(nt, m)``) at the
    times ``t`` (``(nt,)``); an end missing from ``s`` is appended with
    :math:`\kappa=\kappa_0` of ``forcing`` (the torque-free condition, eq. ``BCs0``)."""
    s = np.asarray(s, dtype=float)
    k = np.atleast_2d(np.asarray(kappa, dtype=float))
    t = np.atleast_1d(np.asarray(t, dtype=float))
    if s[0] > 0.0:
        s = np.concatenate([[0.0], s])
        k = np.concatenate([np.broadcast_to(forcing.kappa0(0.0, t), t.shape)[:, None], k], axis=1)
    if s[-1] < 1.0:
        s = np.concatenate([s, [1.0]])
        k = np.concatenate([k, np.broadcast_to(forcing.kappa0(1.0, t), t.shape)[:, None]], axis=1)
    return s, k


def predicted_speed(traj) -> np.ndarray:
    r"""Predicted speed :math:`U(t)=-\gamma\int_0^1(\kappa_0)_s(\kappa-\kappa_0)\,ds` (eq.
    ``swim_speed1``) from the simulated curvature, exact :math:`\kappa_0`, :math:`(\kappa_0)_s`;
    trapezoid on the curvature samples.  Shape ``(nt,)``."""
    s, k = curvature_with_ends(traj)
    t = traj.t[:, None]
    f = traj.forcing
    integrand = f.kappa0(s[None, :], t, 1) * (k - f.kappa0(s[None, :], t))
    return -traj.params.gamma * _trapz(integrand, s, axis=1)


def predicted_displacement(traj, window) -> float:
    r""":math:`\int_{T_1}^{T_2}U\,dt` by the trapezoidal rule on the samples in the window
    (spectrally accurate for a periodic :math:`U` on uniform samples over whole periods)."""
    i1, i2 = window_indices(traj.t, window)
    U = predicted_speed(traj)
    return float(_trapz(U[i1:i2 + 1], traj.t[i1:i2 + 1]))


def elastic_energy(traj) -> np.ndarray:
    r"""Elastic energy :math:`G(t)=\frac12\int_0^1(\kappa-\kappa_0)^2ds` (trapezoid on the
    curvature samples), shape ``(nt,)``.  For :math:`\kappa_0\equiv0` this is the energy of eq.
    ``Theta_energy``; near the straight state :math:`\kappa\approx c\,e^{-\lambda_1t}\psi_1`, so
    :math:`G` decays like :math:`e^{-2\lambda_1 t}`."""
    s, k = curvature_with_ends(traj)
    t = traj.t[:, None]
    return 0.5 * _trapz((k - traj.forcing.kappa0(s[None, :], t)) ** 2, s, axis=1)


def dissipation(traj) -> np.ndarray:
    r"""Power dissipated in the fluid,
    :math:`D(t)=\int_0^1\partial_t\mathbf X\cdot\mathsf M\,\partial_t\mathbf X\,ds
    =\int_0^1|\mathbf F_s|^2+\gamma(\mathbf X_s\cdot\mathbf F_s)^2ds\ \ge0`
    (the right-hand side of eq. ``energy``; :math:`\mathsf M=\mathbf I-\frac{\gamma}{1+\gamma}
    \mathbf e_t\mathbf e_t^T` of eq. ``h_solve``), from the node velocities (time differences of
    the samples, :func:`time_derivative`), segment tangents and the trapezoidal rule on each
    segment.  Tension-free: applies to every formulation."""
    X = traj.X
    Xd = time_derivative(X, traj.t)                          # (nt, N+1, 2)
    d = np.diff(X, axis=1)
    n = X.shape[1] - 1
    et = d / np.maximum(np.linalg.norm(d, axis=2, keepdims=True), 1e-300)
    g = traj.params.gamma / (1.0 + traj.params.gamma)
    # integral over a segment of the quadratic form of a linear velocity: (a^2 + ab + b^2)/3
    a, b = Xd[:, :-1, :], Xd[:, 1:, :]

    def q(u, v):
        return np.sum(u * v, axis=2) - g * np.sum(u * et, axis=2) * np.sum(v * et, axis=2)

    return np.sum((q(a, a) + q(a, b) + q(b, b)) / 3.0, axis=1) / n


def rate_of_work(traj) -> np.ndarray:
    r"""Rate of work :math:`\dot W(t)=\int_0^1\mathbf h\cdot\partial_t\mathbf X\,ds
    =-\int_0^1(\mathbf X_{sss}-(\kappa_0)_s\mathbf e_n)\cdot\dot{\mathbf e}_t\,ds`
    (Sec. ``sec:numerics``, the display after eq. ``FandT``), evaluated as
    :math:`\int_0^1(\kappa-\kappa_0)\,\partial_t\kappa\,ds` (integration by parts with the
    torque-free condition; :math:`\partial_t\kappa` by :func:`time_derivative`).  With
    :math:`\mathbf h=-\mathsf M\partial_t\mathbf X` this equals :math:`-D(t)\le0`
    (:func:`dissipation`): the power the fluid receives is :math:`-\dot W`."""
    s, k = curvature_with_ends(traj)
    kt = time_derivative(k, traj.t)
    t = traj.t[:, None]
    return _trapz((k - traj.forcing.kappa0(s[None, :], t)) * kt, s, axis=1)


def energy_identity_residual(traj, relative: bool = True, scale_window=None) -> np.ndarray:
    r"""Residual of the energy identity (eqs. ``Theta_energy`` / ``energy``, with forcing):

    .. math::  r(t)=\frac{dG}{dt}+\int_0^1(\kappa-\kappa_0)\,\partial_t\kappa_0\,ds + D(t) = 0,

    :math:`G` from :func:`elastic_energy`, :math:`D` from :func:`dissipation`.  For
    :math:`\kappa_0\equiv0` this is eq. ``energy``:
    :math:`\frac12\frac d{dt}\int\kappa^2=-D`.  Both :math:`dG/dt` and :math:`D` come from time
    differences of the samples, so the residual measures discretisation (space and sampling)
    error.

    Parameters
    ----------
    traj : Trajectory
    relative : bool
        Divide by :math:`\max|D|` over the samples selected by ``scale_window``.
    scale_window : (float, float) or None
        Times :math:`[t_1, t_2]` over which the normalising :math:`\max|D|` is taken; None: all
        samples.  Restrict it to the window in which the residual is evaluated when the data
        are incompatible with the boundary conditions (the semicircle's
        :math:`\kappa\ne\kappa_0` at the ends): :math:`D(0)` is then the dissipation of an
        unresolved initial layer, a number that depends on N, the step and the sampling (the
        relaxing semicircle with ``method_b``, dt = 4e-6: :math:`\max_tD=D(0)=3.5\cdot10^5`
        at N = 16, :math:`6.6\cdot10^4` at N = 256, against :math:`\max_{t\ge0.001}D\approx
        1.3\cdot10^3` for all N), so a residual divided by it does not show the residual's
        own order in N.

    Returns
    -------
    r : ndarray (nt,)

    Notes
    -----
    :math:`D` is the trapezoidal rule over all N+1 nodes, a second-order quadrature of the
    continuum dissipation.  A scheme whose end nodes carry no mobility equation (``method_b``:
    :math:`\mathbf X_0,\mathbf X_N` are algebraic, eq. ``method_b``) dissipates only
    :math:`\Delta s\sum_{i=1}^{N-1}\dot{\mathbf X}_i\cdot\mathsf M_i\dot{\mathbf X}_i`; its
    residual here is then the end half-cells' share
    :math:`\frac{\Delta s}2(\dot{\mathbf X}_0\cdot\mathsf M\dot{\mathbf X}_0+
    \dot{\mathbf X}_N\cdot\mathsf M\dot{\mathbf X}_N)`, first order in :math:`\Delta s`
    (see the module docstring of :mod:`rftbench.formulations.method_b`).
    """
    s, k = curvature_with_ends(traj)
    t = traj.t[:, None]
    f = traj.forcing
    G = elastic_energy(traj)
    dG = time_derivative(G, traj.t)
    forced = _trapz((k - f.kappa0(s[None, :], t)) * f.kappa0_t(s[None, :], t), s, axis=1)
    D = dissipation(traj)
    r = dG + forced + D
    if relative:
        sel = np.ones(traj.t.shape, bool)
        if scale_window is not None:
            t1, t2 = (float(v) for v in scale_window)
            sel = (traj.t >= t1) & (traj.t <= t2)
            if not sel.any():
                raise InputError(f"scale_window {scale_window!r} holds no sample")
        scale = float(np.max(np.abs(D[sel])))
        r = r / scale if scale > 0 else r
    return r


def inextensibility_error(traj) -> float:
    r""":math:`\max_{t,i}\,\big|\,|\mathbf X_{i+1}-\mathbf X_i|\,N-1\big|` (a chain of
    segments of length :math:`1/N`), or, for a formulation whose nodes sample a smooth curve
    and which reports it (``raw.stretch``, e.g. ``spectral_ct``), that curve's
    :math:`\max||\partial_s\mathbf X|-1|` -- its chords are shorter than the arc by
    :math:`O(\kappa^2/N^2)` whatever its accuracy."""
    if getattr(traj.raw, "stretch", None) is not None:
        return float(traj.raw.stretch)
    X = traj.X
    if X.shape[0] == 0:
        return float("nan")
    n = X.shape[1] - 1
    return float(np.max(np.abs(np.linalg.norm(np.diff(X, axis=1), axis=2) * n - 1.0)))


# --------------------------------------------------------------------------------------------
# rigid motions
# --------------------------------------------------------------------------------------------
def rotation_matrix(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


def rigid_motion_shape(shape: Shape, angle: float = 0.0, shift=(0.0, 0.0)) -> Shape:
    r"""The initial shape rotated by ``angle`` about the origin and then translated by ``shift``:
    :math:`\theta\mapsto\theta+\alpha`, :math:`\mathbf X_0\mapsto R_\alpha\mathbf X_0+\mathbf b`.
    The dynamics (eq. ``classical``, intrinsic :math:`\kappa_0`) are equivariant, so the solution
    from the moved shape is :func:`apply_rigid_motion` of the original one."""
    angle = finite_float(angle, "angle")
    X0 = rotation_matrix(angle) @ np.asarray(shape.X0, float) + np.asarray(shift, float)
    theta = Combination(((1.0, shape.theta), (1.0, Poly((angle,)))),
                        name=f"{shape.theta.label()} + {angle:g}")
    return Shape(theta, tuple(float(v) for v in X0), f"{shape.label} moved")


def apply_rigid_motion(X: np.ndarray, angle: float = 0.0, shift=(0.0, 0.0)) -> np.ndarray:
    r""":math:`R_\alpha\mathbf X+\mathbf b` for positions of shape ``(..., 2)``."""
    return np.asarray(X) @ rotation_matrix(angle).T + np.asarray(shift, float)


#: the symmetries of the problem checked by the verification battery (:func:`transformed_problem`)
TRANSFORMS = ("rigid", "mirror", "reverse")


def transformed_problem(shape: Shape, forcing, transform: str, angle: float = 0.9,
                        shift=(0.4, -1.3)):
    r"""A symmetry of eq. ``classical`` applied to a problem: ``(shape', forcing', expect)``,
    where ``expect(X)`` maps the node positions of the original solution to those of the
    transformed one (which must agree up to the discretisation error, or exactly for schemes
    that share the symmetry).

    * ``rigid``: shape rotated by ``angle`` and shifted by ``shift`` (:func:`rigid_motion_shape`);
      :math:`\mathbf X\to R\mathbf X+\mathbf b` (:math:`\kappa_0` is intrinsic).
    * ``mirror``: reflection :math:`y\to-y`: :math:`\theta\to-\theta`,
      :math:`\kappa_0\to-\kappa_0`; :math:`(x,y)\to(x,-y)`.
    * ``reverse``: parametrisation :math:`s\to1-s`: :math:`\tilde\theta(s)=\theta(1-s)+\pi`,
      :math:`\tilde\kappa_0(s,t)=-\kappa_0(1-s,t)`, basepoint :math:`\mathbf X(1)`; the nodes
      reversed.
    """
    if transform == "rigid":
        return (rigid_motion_shape(shape, angle, shift), forcing,
                lambda X: apply_rigid_motion(X, angle, shift))
    if transform == "mirror":
        return (Shape(Combination(((-1.0, shape.theta),)), (shape.X0[0], -shape.X0[1]),
                      "mirrored"), forcing.scaled(-1.0), lambda X: X * np.array([1.0, -1.0]))
    if transform == "reverse":
        end = shape.positions([1.0])[0]
        return (Shape(Combination(((1.0, Reflected(shape.theta)), (1.0, Poly((math.pi,))))),
                      (float(end[0]), float(end[1])), "reversed"),
                forcing.reflected().scaled(-1.0), lambda X: X[..., ::-1, :])
    raise InputError(f"transform must be one of {', '.join(TRANSFORMS)}, got {transform!r}")
