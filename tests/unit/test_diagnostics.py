"""Unit tests of :mod:`rftbench.diagnostics` on synthetic trajectories with known answers."""
from __future__ import annotations

import math

import numpy as np
import pytest

from rftbench import diagnostics as dg
from rftbench.formulations.base import RawSolution, Trajectory, WorkCounters
from rftbench.model import Params, Poly, semicircle, straight, travelling_wave, zero_forcing


def _traj(t, X, kappa, s_kappa, forcing=None, params=None, theta=None):
    n = X.shape[1] - 1
    raw = RawSolution(np.asarray(t, float), X, kappa, s_kappa, theta)
    return Trajectory("synthetic", n, params or Params(), forcing or zero_forcing(), raw, 0,
                      "success", WorkCounters(), 0.0)


def _polygon(theta, X0=(0.0, 0.0)):
    """Nodes of the polygon with segment angles ``theta`` (nt, N)."""
    n = theta.shape[1]
    X = np.zeros((theta.shape[0], n + 1, 2))
    X[:, 0, :] = X0
    X[:, 1:, 0] = X0[0] + np.cumsum(np.cos(theta), axis=1) / n
    X[:, 1:, 1] = X0[1] + np.cumsum(np.sin(theta), axis=1) / n
    return X


def _translating(c=(0.3, -0.2), n=16, nt=21):
    t = np.linspace(0.0, 2.0, nt)
    theta = np.zeros((nt, n))
    X = _polygon(theta) + np.asarray(c)[None, None, :] * t[:, None, None]
    s = np.linspace(0, 1, n + 1)
    return _traj(t, X, np.zeros((nt, n + 1)), s)


def test_time_derivative_fourth_order_on_uniform_samples():
    errs = []
    hs = []
    for m in (20, 40, 80, 160):
        t = np.linspace(0.0, 1.0, m + 1)
        d = dg.time_derivative(np.sin(3 * t), t)
        errs.append(np.max(np.abs(d - 3 * np.cos(3 * t))))
        hs.append(1.0 / m)
    assert abs(dg.fit_order(hs, errs) - 4.0) <= 0.15


def test_time_derivative_nonuniform_falls_back_to_second_order():
    rng = np.random.default_rng(3)
    t = np.sort(np.concatenate([[0.0, 1.0], rng.uniform(0, 1, 200)]))
    d = dg.time_derivative(t**2, t)
    assert np.max(np.abs(d - 2 * t)) < 1e-8          # exact for quadratics (2nd order)


def test_translation_velocity_displacement_and_dissipation():
    c = np.array([0.3, -0.2])
    tr = _translating(c)
    assert np.allclose(dg.swimming_velocity(tr), c[None, :], atol=1e-13)
    assert np.allclose(dg.basepoint_displacement(tr)[-1], 2.0 * c, atol=1e-14)
    assert np.allclose(dg.centroid_displacement(tr)[-1], 2.0 * c, atol=1e-14)
    assert np.allclose(dg.centroid(tr)[0], [0.5, 0.0], atol=1e-14)
    assert dg.observed_displacement(tr, (0.5, 1.5)) == pytest.approx(c[0], abs=1e-14)
    # D = int V.M V ds with M = I - g e_t e_t^T, e_t = (1, 0), g = gamma/(1+gamma) = 1/2
    D = dg.dissipation(tr)
    assert np.allclose(D, c[0] ** 2 * 0.5 + c[1] ** 2, atol=1e-13)
    assert dg.inextensibility_error(tr) <= 1e-14
    assert np.allclose(dg.end_to_end(tr), 1.0, atol=1e-14)


def test_window_indices_requires_sample_times():
    tr = _translating()
    with pytest.raises(ValueError, match="not output samples"):
        dg.window_indices(tr.t, (0.55, 1.0))
    with pytest.raises(ValueError, match="T2 > T1"):
        dg.window_indices(tr.t, (1.0, 0.5))


def test_elastic_energy_of_circle_arc_and_missing_ends():
    n, nt = 20, 3
    s = np.linspace(0, 1, n + 1)
    kappa = np.full((nt, n + 1), math.pi)
    X = np.zeros((nt, n + 1, 2))
    tr = _traj(np.arange(nt, dtype=float), X, kappa, s)
    assert np.allclose(dg.elastic_energy(tr), 0.5 * math.pi**2, rtol=1e-14)
    # interior samples only: the ends are filled with kappa0 = 0 (eq. BCs0)
    tr2 = _traj(np.arange(nt, dtype=float), X, kappa[:, 1:-1], s[1:-1])
    s_full, k_full = dg.curvature_with_ends(tr2)
    assert s_full[0] == 0.0 and s_full[-1] == 1.0
    assert np.all(k_full[:, [0, -1]] == 0.0)


def test_predicted_speed_against_quadrature_of_known_curvature():
    r"""kappa0 = sin(2 pi (s - t)) and kappa = kappa0 + s:
    U = -gamma int_0^1 s (kappa0)_s ds = -gamma (kappa0(1,t) - int_0^1 kappa0 ds)
    = gamma sin(2 pi t)."""
    f = travelling_wave(1.0, 2 * math.pi, 2 * math.pi)
    n = 400
    s = np.linspace(0, 1, n + 1)
    t = np.linspace(0, 1, 11)
    kappa = f.kappa0(s[None, :], t[:, None]) + s[None, :]
    tr = _traj(t, np.zeros((t.size, n + 1, 2)), kappa, s, forcing=f, params=Params(gamma=0.7))
    U = dg.predicted_speed(tr)
    exact = -0.7 * np.sin(-2 * math.pi * t)
    assert np.max(np.abs(U - exact)) < 1e-4           # trapezoid, O(h^2) with h = 1/400


def test_window_integral_trapezoid_spectral_for_periodic():
    r"""Trapezoid over whole periods of a periodic speed is spectrally accurate (documented in
    ``predicted_displacement``), on a speed with a non-zero mean and a known integral.

    :math:`\kappa_0=\sin(2\pi s-2\pi t)` and :math:`\kappa-\kappa_0=w(t)(\kappa_0)_s` with
    :math:`w=e^{\cos2\pi t}` give :math:`U=-\gamma w(t)\int(\kappa_0)_s^2ds=-2\pi^2\gamma w(t)`
    (the s-trapezoid is exact for this trigonometric polynomial), so
    :math:`\int_0^2U\,dt=-4\pi^2\gamma I_0(1)`.  With 20 samples per period the trapezoid
    error is :math:`\approx 8\pi^2 I_{20}(1)\approx10^{-23}`: round-off (measured 2e-16
    relative); Simpson's rule on the same samples, a combination of the trapezoid rules on
    20 and 10 samples per period, carries the latter's :math:`I_{10}(1)` error (measured
    1.4e-10 relative)."""
    from scipy.integrate import simpson
    from scipy.special import i0

    f = travelling_wave(1.0, 2 * math.pi, 2 * math.pi)
    n = 200
    s = np.linspace(0, 1, n + 1)
    t = np.linspace(0, 2, 41)                          # 20 samples per period
    w = np.exp(np.cos(2 * math.pi * t))[:, None]
    kappa = f.kappa0(s[None, :], t[:, None]) + w * f.kappa0(s[None, :], t[:, None], 1)
    tr = _traj(t, np.zeros((t.size, n + 1, 2)), kappa, s, forcing=f)
    exact = -4 * math.pi**2 * Params().gamma * i0(1.0)
    np.testing.assert_allclose(dg.predicted_speed(tr), -2 * math.pi**2 * w[:, 0], rtol=1e-13)
    val = dg.predicted_displacement(tr, (0.0, 2.0))
    assert abs(val / exact - 1) < 1e-14, val / exact - 1
    simp = simpson(dg.predicted_speed(tr), x=t)
    assert abs(simp / exact - 1) > 1e-11, simp / exact - 1


def test_rate_of_work_is_minus_dissipation_for_relaxing_polygon():
    """Sign conventions: rate_of_work = int (kappa - kappa0) kappa_t <= 0 while relaxing."""
    n, nt = 32, 41
    t = np.linspace(0, 1, nt)
    amp = np.exp(-t)
    s_mid = (np.arange(n) + 0.5) / n
    theta = amp[:, None] * np.pi * s_mid[None, :]
    kap = np.empty((nt, n + 1))
    kap[:, 1:-1] = n * np.diff(theta, axis=1)
    kap[:, [0, -1]] = (np.pi * amp)[:, None]
    tr = _traj(t, _polygon(theta), kap, np.linspace(0, 1, n + 1))
    W = dg.rate_of_work(tr)
    assert np.all(W < 0)
    assert np.allclose(W, -np.pi**2 * amp**2, rtol=1e-4)  # d/dt (1/2) pi^2 e^{-2t}


def test_rigid_motion_helpers_roundtrip():
    sh = semicircle((0.2, 0.1))
    moved = dg.rigid_motion_shape(sh, 0.8, (1.0, -2.0))
    s = np.linspace(0, 1, 9)
    assert np.allclose(moved.positions(s), dg.apply_rigid_motion(sh.positions(s), 0.8, (1.0, -2.0)),
                       atol=1e-13)
    assert np.allclose(dg.rotation_matrix(0.3) @ dg.rotation_matrix(-0.3), np.eye(2))


def test_inextensibility_error_detects_stretch():
    tr = _translating()
    X = tr.X.copy()
    X[:, -1, 0] += 0.01
    tr2 = _traj(tr.t, X, tr.raw.kappa, tr.raw.s_kappa)
    assert dg.inextensibility_error(tr2) == pytest.approx(0.01 * 16, rel=1e-10)


def test_fit_order_validates():
    assert dg.fit_order([1, 2, 4], [1, 4, 16]) == pytest.approx(2.0)
    with pytest.raises(ValueError):
        dg.fit_order([1, 2], [0.0, 1.0])


def test_energy_identity_residual_detects_a_non_solution():
    """A passive straight rod translating at constant speed is not a solution (it dissipates,
    D > 0, with G = 0 constant): the relative residual is exactly 1."""
    tr = _translating()
    assert np.allclose(dg.energy_identity_residual(tr), 1.0)


@pytest.mark.parametrize("phi", [0.0, 0.7, -2.0])
def test_mean_speed_is_the_displacement_along_the_mean_orientation(phi):
    """A rigid straight fibre at angle phi translating with velocity (v_t, v_n) in its own
    frame: mean_speed = v_t (along the body), speed_magnitude = |v|, orientation phi.  A sign
    or a component swapped in the projection changes the numbers (exact data)."""
    from types import SimpleNamespace

    t = np.linspace(0.0, 2.0, 41)
    s = np.linspace(0.0, 1.0, 9)
    et, en = np.array([np.cos(phi), np.sin(phi)]), np.array([-np.sin(phi), np.cos(phi)])
    vt, vn = -0.03, 0.011
    X = (s[None, :, None] * et + (vt * t)[:, None, None] * et + (vn * t)[:, None, None] * en)
    ms = dg.mean_speed(SimpleNamespace(t=t, X=X), (1.0, 2.0))
    assert ms["mean_speed"] == pytest.approx(vt, rel=1e-12)
    assert ms["speed_magnitude"] == pytest.approx(np.hypot(vt, vn), rel=1e-12)
    assert ms["mean_orientation"] == pytest.approx(phi, abs=1e-12)
