"""Sharper tests of :mod:`rftbench.diagnostics` (issue 13, section 1): each test kills mutants
that the other tests let survive (a sign, an index, an edge case, a default argument).

Every expected value is a closed form derived in the docstring or a hand computation on
exact data; tolerances are stated in units of the discretisation error they allow.
"""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from rftbench import diagnostics as dg
from rftbench.formulations.base import RawSolution, Trajectory, WorkCounters
from rftbench.model import (Params, Poly, Sin, semicircle, straight, travelling_wave,
                            zero_forcing)


def _traj(t, X, kappa, s_kappa, forcing=None, params=None, stretch=None):
    n = X.shape[1] - 1
    raw = RawSolution(np.asarray(t, float), X, kappa, s_kappa, stretch=stretch)
    return Trajectory("synthetic", n, params or Params(), forcing or zero_forcing(), raw, 0,
                      "success", WorkCounters(), 0.0)


# --------------------------------------------------------------------------------------------
# convergence-rate helpers
# --------------------------------------------------------------------------------------------
def test_geometric_rate_recovers_a_planted_rate_and_counts_points():
    n = np.array([8, 16, 24, 32, 40])
    e = 3.0 * np.exp(-0.7 * n)
    b, used, mono = dg.geometric_rate(n, e)
    assert b == pytest.approx(0.7, rel=1e-12) and used == 5 and mono is True
    # a floor drops the points at or below it; two points are enough for a slope
    b2, used2, mono2 = dg.geometric_rate(n, e, floor=e[2])
    assert used2 == 2 and b2 == pytest.approx(0.7, rel=1e-12) and mono2 is True
    # one point: no rate, and not called monotone
    b1, used1, mono1 = dg.geometric_rate(n, e, floor=e[1])
    assert math.isnan(b1) and used1 == 1 and mono1 is False
    # a plateau (equal errors) is not strictly decreasing
    assert dg.geometric_rate([1, 2, 3], [1e-3, 1e-4, 1e-4])[2] is False
    # non-finite errors are dropped, signs ignored
    b3, used3, _ = dg.geometric_rate([1, 2, 3, 4], [np.nan, -math.exp(-2), math.exp(-3), np.inf])
    assert used3 == 2 and b3 == pytest.approx(1.0, rel=1e-12)
    # a failed point recorded as None (JSON null) is dropped like nan
    b4, used4, _ = dg.geometric_rate([1, 2, 3], [None, math.exp(-2), math.exp(-4)])
    assert used4 == 2 and b4 == pytest.approx(2.0, rel=1e-12)


def test_fit_order_with_floor_keeps_points_above_it():
    h = np.array([0.1, 0.05, 0.025, 0.0125])
    e = 2.0 * h**3
    e[-1] = 1e-16                                   # a point at the round-off floor
    assert dg.fit_order(h, e, floor=1e-14) == pytest.approx(3.0, rel=1e-12)
    assert dg.fit_order(h, -e, floor=1e-14) == pytest.approx(3.0, rel=1e-12)   # |e|
    assert math.isnan(dg.fit_order(h, e, floor=e[1]))   # one point left


# --------------------------------------------------------------------------------------------
# displacement and inextensibility
# --------------------------------------------------------------------------------------------
def test_basepoint_displacement_of_a_rotation_about_node_zero_is_zero():
    """A straight fibre from X0 = (0.4, -0.2) turning about its first node: the basepoint does
    not move (node 1 does), whatever the offset X0."""
    t = np.linspace(0.0, 1.0, 5)
    s = np.linspace(0.0, 1.0, 5)
    X0 = np.array([0.4, -0.2])
    e = np.stack([np.cos(t), np.sin(t)], axis=1)          # angle = t
    X = X0 + s[None, :, None] * e[:, None, :]
    d = dg.basepoint_displacement(SimpleNamespace(X=X))
    np.testing.assert_array_equal(d, 0.0)
    # translating with velocity c from X0: displacement c t (not c t + 2 X0)
    c = np.array([0.3, 0.1])
    d2 = dg.basepoint_displacement(SimpleNamespace(X=X[:1] + c * t[:, None, None]))
    np.testing.assert_allclose(d2, c * t[:, None], atol=1e-15)


def test_inextensibility_error_reported_stretch_and_edge_cases():
    t = np.array([0.0])
    X = np.stack([np.linspace(0, 1.02, 5), np.zeros(5)], axis=1)[None]   # 2 % stretched
    s = np.linspace(0, 1, 5)
    one = _traj(t, X, np.zeros((1, 5)), s)
    assert dg.inextensibility_error(one) == pytest.approx(0.02, rel=1e-12)   # one sample
    # a formulation that reports its continuous stretch: that number, not the chords'
    assert dg.inextensibility_error(_traj(t, X, np.zeros((1, 5)), s, stretch=3e-7)) == 3e-7
    # a duck-typed trajectory whose raw has no ``stretch``: the chain measure
    duck = SimpleNamespace(raw=SimpleNamespace(), X=X)
    assert dg.inextensibility_error(duck) == pytest.approx(0.02, rel=1e-12)
    # no samples at all: nan (not an exception)
    empty = SimpleNamespace(raw=SimpleNamespace(stretch=None), X=np.zeros((0, 5, 2)))
    assert math.isnan(dg.inextensibility_error(empty))


# --------------------------------------------------------------------------------------------
# forced curvature: rate of work and the energy identity with kappa0 != 0
# --------------------------------------------------------------------------------------------
def _forced(n=400, nt=101, c0=1.0, c1=0.5):
    r""":math:`\kappa_0=\sin(2\pi s-2\pi t)` (``travelling_wave``) and
    :math:`\kappa=\kappa_0+c(t)\,s`, :math:`c=c_0+c_1t`, sampled at all nodes.

    With :math:`\int_0^1 s\cos(2\pi s-\phi)ds=-\sin\phi/(2\pi)` (from
    :math:`\int_0^1se^{2\pi is}ds=1/(2\pi i)`), the rate of work
    :math:`\int(\kappa-\kappa_0)\kappa_t\,ds=c\int s(\partial_t\kappa_0+c's)ds
    =c\sin(2\pi t)+cc'/3`, and :math:`G=\frac12\int c^2s^2=c^2/6`."""
    f = travelling_wave(1.0, 2 * math.pi, 2 * math.pi)
    s = np.linspace(0.0, 1.0, n + 1)
    t = np.linspace(0.0, 1.0, nt)
    c = c0 + c1 * t
    kappa = f.kappa0(s[None, :], t[:, None]) + c[:, None] * s[None, :]
    X = np.zeros((nt, n + 1, 2))
    X[:, :, 0] = s                                   # positions: a still straight rod
    tr = _traj(t, X, kappa, s, forcing=f, params=Params(gamma=0.7))
    return tr, t, c, c1


def test_rate_of_work_with_a_travelling_wave_forcing():
    """Errors: the s-trapezoid, :math:`\\le h^2/12\\max|f''|\\approx 2\\cdot10^{-5}` at
    h = 1/400, and the fourth-order time differences, :math:`\\sim(2\\pi)^5\\Delta t^4/30
    \\approx 3\\cdot10^{-6}` at :math:`\\Delta t = 0.01`: 1e-4 is a few of their sum."""
    tr, t, c, c1 = _forced()
    want = c * np.sin(2 * math.pi * t) + c * c1 / 3.0
    np.testing.assert_allclose(dg.rate_of_work(tr), want, atol=1e-4)
    np.testing.assert_allclose(dg.elastic_energy(tr), c**2 / 6.0, rtol=1e-5)


def test_energy_identity_residual_with_forcing_and_a_still_rod():
    r"""For the still rod :math:`D\approx0` (round-off of the time differences of constant
    positions), so the unscaled residual is
    :math:`dG/dt+\int(\kappa-\kappa_0)\partial_t\kappa_0 = cc'/3 + c\sin 2\pi t`, the
    rate of work above."""
    tr, t, c, c1 = _forced()
    want = c * c1 / 3.0 + c * np.sin(2 * math.pi * t)
    np.testing.assert_allclose(dg.energy_identity_residual(tr, relative=False), want, atol=1e-4)
    assert np.max(np.abs(dg.dissipation(tr))) < 1e-20


def test_energy_identity_residual_scale_window():
    r"""A passive straight rod sliding along itself with :math:`x=s+at^2/2`: G = 0, no forcing,
    :math:`D=(1-g)a^2t^2` with :math:`g=\gamma/(1+\gamma)` (tangential drag), so r = D; relative
    to :math:`\max D` over ``scale_window`` = [0, 0.5] it is :math:`(t/0.5)^2`, over all
    samples (t <= 1) :math:`t^2`.  The fourth-order differences are exact for quadratics."""
    n, a = 8, 0.3
    t = np.linspace(0.0, 1.0, 21)
    s = np.linspace(0.0, 1.0, n + 1)
    X = np.zeros((t.size, n + 1, 2))
    X[:, :, 0] = s[None, :] + 0.5 * a * t[:, None] ** 2
    tr = _traj(t, X, np.zeros((t.size, n + 1)), s, params=Params(gamma=1.5))
    g = 1.5 / 2.5
    np.testing.assert_allclose(dg.dissipation(tr), (1 - g) * a**2 * t**2, atol=1e-14)
    np.testing.assert_allclose(dg.energy_identity_residual(tr, relative=False),
                               (1 - g) * a**2 * t**2, atol=1e-14)
    np.testing.assert_allclose(dg.energy_identity_residual(tr), t**2, atol=1e-12)
    np.testing.assert_allclose(dg.energy_identity_residual(tr, scale_window=(0.0, 0.5)),
                               (t / 0.5) ** 2, atol=1e-12)
    np.testing.assert_allclose(dg.energy_identity_residual(tr, scale_window=(0.5, 0.5)),
                               (t / 0.5) ** 2, atol=1e-12)       # a window of one sample
    with pytest.raises(ValueError, match="holds no sample"):
        dg.energy_identity_residual(tr, scale_window=(0.51, 0.52))


# --------------------------------------------------------------------------------------------
# windows, mean speed, predicted speed
# --------------------------------------------------------------------------------------------
def test_window_indices_bounds_and_messages():
    t = np.array([1e-9, 0.25, 0.5, 0.75, 1.0])
    assert dg.window_indices(t, (0.0, 1.0)) == (0, 4)       # |t0 - T1| = 1e-9: just inside
    assert dg.window_indices(-t[::-1], (-1.0, 0.0)) == (0, 4)  # the same at the window end
    with pytest.raises(ValueError, match="not output samples"):
        dg.window_indices(np.array([1.5e-9, 0.5, 1.0]), (0.0, 1.0))   # 1.5 tol: outside
    big = np.array([0.0, 500.0, 1000.0 + 5e-7])              # tol is relative: 1e-9 * 1000
    assert dg.window_indices(big, (0.0, 1000.0)) == (0, 2)
    with pytest.raises(ValueError, match="T2 > T1"):
        dg.window_indices(t, (0.5, 0.5))
    with pytest.raises(ValueError, match="^window start must be finite"):
        dg.window_indices(t, (float("nan"), 1.0))
    with pytest.raises(ValueError, match="^window end must be finite"):
        dg.window_indices(t, (0.0, float("inf")))


def test_mean_speed_length_weighted_orientation_on_an_inner_window():
    r"""A rigid two-segment chain (angles 0 and :math:`\pi/2`, lengths 0.5 and 1.5: not unit
    length, so the weighting shows) translating with velocity v: the length-weighted mean
    angle is :math:`(0.5\cdot0+1.5\cdot\pi/2)/2=3\pi/8`; over the window [0.5, 1.5] of samples
    on [0, 2] (span 1 is avoided: [0.5, 1.25], span 0.75) the displacement is 0.75 v and
    mean_speed :math:`=v\cdot\mathbf e(3\pi/8)`."""
    t = np.linspace(0.0, 2.0, 9)
    v = np.array([0.2, -0.1])
    X0 = np.array([[0.0, 0.0], [0.5, 0.0], [0.5, 1.5]])
    X = X0[None] + t[:, None, None] * v
    ms = dg.mean_speed(SimpleNamespace(t=t, X=X), (0.5, 1.25))
    th = 3 * math.pi / 8
    assert ms["mean_orientation"] == pytest.approx(th, rel=1e-14)
    assert ms["mean_speed"] == pytest.approx(v @ [math.cos(th), math.sin(th)], rel=1e-13)
    assert ms["speed_magnitude"] == pytest.approx(np.hypot(*v), rel=1e-13)
    np.testing.assert_allclose(ms["displacement"], 0.75 * v, rtol=1e-13)
    # a time-varying orientation: the window average of a linear angle is its mid value
    om = 0.4
    ang = om * t
    Xr = np.stack([np.zeros_like(t), np.zeros_like(t)], axis=1)[:, None, :] + \
        np.linspace(0, 1, 3)[None, :, None] * np.stack([np.cos(ang), np.sin(ang)], axis=1)[:, None, :]
    assert dg.mean_speed(SimpleNamespace(t=t, X=Xr), (0.25, 1.0))["mean_orientation"] == \
        pytest.approx(om * 0.625, rel=1e-13)


def test_predicted_speed_with_a_forcing_that_is_not_periodic_in_s():
    r""":math:`\kappa_0=s\cos2\pi t` (:math:`(\kappa_0)_s=\cos2\pi t`) and
    :math:`\kappa=\kappa_0+c(t)s`: :math:`U=-\gamma\cos(2\pi t)\,c/2` (trapezoid exact for
    the linear integrand); its integral over an inner window by the trapezoid on the samples
    is checked against the trapezoid of the closed form on the same samples."""
    from rftbench.model import Forcing, Harmonic, ZERO

    f = Forcing((Harmonic(1, Poly((0.0, 1.0)), ZERO),))
    s = np.linspace(0.0, 1.0, 11)
    t = np.linspace(0.0, 1.0, 21)
    c = 1.0 + t
    kappa = f.kappa0(s[None, :], t[:, None]) + c[:, None] * s[None, :]
    tr = _traj(t, np.zeros((t.size, 11, 2)), kappa, s, forcing=f, params=Params(gamma=0.7))
    U = -0.7 * np.cos(2 * math.pi * t) * c / 2
    np.testing.assert_allclose(dg.predicted_speed(tr), U, atol=1e-15)
    i = slice(4, 15)                                         # window [0.2, 0.7]
    want = float(np.sum((U[i][1:] + U[i][:-1]) / 2 * np.diff(t[i])))
    assert dg.predicted_displacement(tr, (0.2, 0.7)) == pytest.approx(want, rel=1e-13)


def test_curvature_ends_take_the_forcing_value():
    """Interior curvature samples: the appended ends are kappa0(0, t) and kappa0(1, t) of the
    forcing (torque-free, eq. BCs0), not zero."""
    f = travelling_wave(0.5, 3.0, 2 * math.pi)             # kappa0 = 0.5 sin(3 s - 2 pi t)
    t = np.array([0.1, 0.3])
    s_in = np.array([0.25, 0.5, 0.75])
    s, k = dg.curvature_samples_with_ends(s_in, np.ones((2, 3)), t, f)
    np.testing.assert_array_equal(s, [0.0, 0.25, 0.5, 0.75, 1.0])
    np.testing.assert_allclose(k[:, 0], 0.5 * np.sin(-2 * math.pi * t), rtol=1e-14)
    np.testing.assert_allclose(k[:, -1], 0.5 * np.sin(3.0 - 2 * math.pi * t), rtol=1e-14)
    np.testing.assert_array_equal(k[:, 1:-1], 1.0)
    # ends present: unchanged; one end present: only the other appended
    s2, k2 = dg.curvature_samples_with_ends(np.array([0.0, 0.5]), np.ones((2, 2)), t, f)
    assert s2.tolist() == [0.0, 0.5, 1.0] and np.all(k2[:, :2] == 1.0)
    s3, k3 = dg.curvature_samples_with_ends(np.array([0.5, 1.0]), np.ones((2, 2)), t, f)
    assert s3.tolist() == [0.0, 0.5, 1.0] and np.all(k3[:, 1:] == 1.0)


# --------------------------------------------------------------------------------------------
# rigid motions and the symmetry transforms
# --------------------------------------------------------------------------------------------
def test_rigid_motion_defaults_labels_and_messages():
    X = np.array([[0.3, -0.4], [1.0, 2.0]])
    np.testing.assert_array_equal(dg.apply_rigid_motion(X), X)          # identity by default
    np.testing.assert_allclose(dg.apply_rigid_motion(X, math.pi / 2, (1.0, 0.0)),
                               [[1.4, 0.3], [-1.0, 1.0]], atol=1e-15)
    sh = semicircle((0.2, 0.1))
    same = dg.rigid_motion_shape(sh)
    assert same.X0 == (0.2, 0.1)
    np.testing.assert_allclose(same.theta(np.array([0.5])), [math.pi / 2], rtol=1e-15)
    moved = dg.rigid_motion_shape(sh, 0.25, (1.0, 2.0))
    assert moved.label == "semicircle moved"
    assert moved.theta.label() == "poly(0, 3.14159) + 0.25"
    with pytest.raises(ValueError, match="^angle must be finite"):
        dg.rigid_motion_shape(sh, float("nan"))


def _same_positions(a, b, s):
    np.testing.assert_allclose(a.positions(s), b, atol=1e-13)


def test_transformed_problem_maps_shape_forcing_and_solution():
    r"""The three symmetries on a bent shape (:math:`\theta=0.3+\pi s/2`, from (0.1, 0.2)) and
    the forcing :math:`\kappa_0=\sin(3s)\cos\omega t`: the transformed initial shape, forcing
    and solution map are checked against their definitions, with the documented defaults
    (rotation 0.9, shift (0.4, -1.3))."""
    from rftbench.model import Forcing, Harmonic, Shape, ZERO

    sh = Shape(Poly((0.3, math.pi / 2)), (0.1, 0.2), "bent")
    f = Forcing((Harmonic(1, Sin(3.0), ZERO),))
    s = np.linspace(0.0, 1.0, 7)
    X = sh.positions(s)
    ss, tt = np.meshgrid(s, [0.0, 0.15, 0.4])

    sh_r, f_r, ex_r = dg.transformed_problem(sh, f, "rigid")
    R = np.array([[math.cos(0.9), -math.sin(0.9)], [math.sin(0.9), math.cos(0.9)]])
    want = X @ R.T + np.array([0.4, -1.3])
    _same_positions(sh_r, want, s)
    np.testing.assert_allclose(ex_r(X), want, atol=1e-14)
    assert f_r is f

    sh_m, f_m, ex_m = dg.transformed_problem(sh, f, "mirror")
    assert sh_m.label == "mirrored"
    _same_positions(sh_m, X * [1.0, -1.0], s)
    np.testing.assert_allclose(ex_m(X), X * [1.0, -1.0], atol=0)
    np.testing.assert_allclose(f_m.kappa0(ss, tt), -f.kappa0(ss, tt), atol=1e-15)

    sh_v, f_v, ex_v = dg.transformed_problem(sh, f, "reverse")
    assert sh_v.label == "reversed"
    _same_positions(sh_v, X[::-1], s)                      # the same curve, run backwards
    np.testing.assert_array_equal(ex_v(X), X[::-1])
    np.testing.assert_allclose(f_v.kappa0(ss, tt), -f.kappa0(1.0 - ss, tt), atol=1e-15)

    sh_2, _, ex_2 = dg.transformed_problem(sh, f, "rigid", angle=-0.3, shift=(2.0, 0.0))
    R2 = np.array([[math.cos(0.3), math.sin(0.3)], [-math.sin(0.3), math.cos(0.3)]])
    _same_positions(sh_2, X @ R2.T + [2.0, 0.0], s)
    with pytest.raises(ValueError, match="rigid, mirror, reverse"):
        dg.transformed_problem(sh, f, "shear")


# --------------------------------------------------------------------------------------------
# time differences, dissipation of a rotation, zero dissipation, fit_order without floor
# --------------------------------------------------------------------------------------------
def test_time_derivative_small_and_shifted_samples():
    """Two samples: first-order difference (np.gradient needs 3 for edge_order 2); three or
    four (or non-uniform) samples: second order, exact for quadratics; uniform samples not
    starting at 0: the step is t1 - t0."""
    np.testing.assert_allclose(dg.time_derivative([1.0, 3.0], [0.0, 0.5]), [4.0, 4.0])
    with pytest.raises(ValueError, match="^need at least 2 samples"):
        dg.time_derivative([1.0], [0.0])
    for t in (np.array([0.0, 0.5, 1.0]), np.array([0.0, 0.5, 1.0, 1.5])):
        np.testing.assert_allclose(dg.time_derivative(t**2, t), 2 * t, atol=1e-14)
    t = 1.0 + 0.25 * np.arange(7)
    np.testing.assert_allclose(dg.time_derivative(t**4, t), 4 * t**3, rtol=1e-13)  # exact
    # jitter of 5e-9 relative to the step: not uniform (bound 1e-9), second-order fallback
    tj = np.linspace(0.0, 1.0, 11)
    tj[5] += 5e-10
    d = dg.time_derivative(tj**4, tj)
    assert np.max(np.abs(d - 4 * tj**3)) > 1e-3              # gradient is not exact for t^4


def test_time_derivative_five_uniform_samples_are_fourth_order():
    """Exactly five uniform samples already take the fourth-order five-point formulas (exact
    for quartics: 4 t^3 to round-off), not the second-order fallback (off by ~0.3 for t^4 on
    this grid)."""
    t = np.linspace(0.0, 1.0, 5)
    np.testing.assert_allclose(dg.time_derivative(t**4, t), 4 * t**3, rtol=0, atol=1e-13)


def test_time_derivative_of_two_dimensional_samples_on_a_nonuniform_grid():
    r"""Samples ``(nt, m)`` on a non-uniform grid: the fallback differentiates along axis 0
    only, column by column (:math:`y_{k,j}=(j+1)t_k^2`, exact for quadratics): the result has
    the shape of y and equals :math:`2(j+1)t_k`."""
    t = np.array([0.0, 0.1, 0.3, 0.35, 0.6, 1.0])
    y = t[:, None] ** 2 * np.arange(1, 4)[None, :]
    d = dg.time_derivative(y, t)
    assert d.shape == (6, 3)
    np.testing.assert_allclose(d, 2 * t[:, None] * np.arange(1, 4)[None, :], atol=1e-13)


def test_dissipation_of_a_rigid_rotation_about_node_zero():
    r"""A straight rod rotating about its first node at rate :math:`\Omega`: the velocity
    :math:`\Omega s\,\mathbf e_n` is normal and linear in s, so the segment rule is exact,
    :math:`D=\Omega^2/3` (no tangential part, no gamma); the fourth-order time differences of
    :math:`\cos\Omega t` leave :math:`\sim\Omega^5\Delta t^4` (1e-11 here)."""
    om, n = 0.5, 8
    t = np.linspace(0.0, 1.0, 101)
    s = np.linspace(0.0, 1.0, n + 1)
    e = np.stack([np.cos(om * t), np.sin(om * t)], axis=1)
    X = s[None, :, None] * e[:, None, :]
    tr = _traj(t, X, np.zeros((t.size, n + 1)), s, params=Params(gamma=3.0))
    np.testing.assert_allclose(dg.dissipation(tr), om**2 / 3, rtol=1e-9)


def test_energy_identity_with_a_forcing_not_periodic_in_s_and_zero_dissipation():
    r""":math:`\kappa_0=s\cos2\pi t`, :math:`\kappa=\kappa_0+c(t)s`, all positions 0 (so
    D = 0 exactly): :math:`r=dG/dt+\int cs\,\partial_t\kappa_0=cc'/3-\frac{2\pi}3c\sin2\pi t`
    (trapezoid error :math:`\le h^2/6` relative at h = 1/200), and with D = 0 the relative
    residual is the unscaled one (no division by a zero scale)."""
    from rftbench.model import Forcing, Harmonic, ZERO

    f = Forcing((Harmonic(1, Poly((0.0, 1.0)), ZERO),))
    s = np.linspace(0.0, 1.0, 201)
    t = np.linspace(0.0, 1.0, 101)
    c, c1 = 1.0 + 0.5 * t, 0.5
    kappa = f.kappa0(s[None, :], t[:, None]) + c[:, None] * s[None, :]
    tr = _traj(t, np.zeros((t.size, 201, 2)), kappa, s, forcing=f)
    want = c * c1 / 3 - 2 * math.pi / 3 * c * np.sin(2 * math.pi * t)
    np.testing.assert_array_equal(dg.dissipation(tr), 0.0)
    np.testing.assert_allclose(dg.energy_identity_residual(tr, relative=False), want, atol=1e-4)
    np.testing.assert_array_equal(dg.energy_identity_residual(tr),
                                  dg.energy_identity_residual(tr, relative=False))


def test_fit_order_without_floor_refuses_non_positive_errors():
    with pytest.raises(ValueError):
        dg.fit_order([1.0, 2.0], [-1.0, -4.0])
    assert dg.fit_order([1.0, 2.0], [1.0, 4.0]) == pytest.approx(2.0, rel=1e-12)
