"""Sharper tests of :mod:`rftbench.model` (issue 13, section 1): boundaries of the validation,
labels (they name forcings in reports and problem files), frequencies and periods, and the
transformations at a frequency other than :math:`2\\pi`.  Expected values are closed forms."""
from __future__ import annotations

import math

import numpy as np
import pytest

from rftbench.model import (ZERO, Combination, Cos, Eigenmode, Forcing, Harmonic, Params, Poly,
                            Reflected, Shape, Sin, eigen_combination, eigenmode_forcing,
                            positions_from_theta, semicircle, straight, travelling_wave,
                            two_mode, zero_forcing)


def test_params_boundaries_and_period():
    assert Params(gamma=-0.999).gamma == -0.999               # just above -1 is allowed
    assert Params(omega=1e-3).omega == 1e-3
    for bad in (dict(gamma=-1.0), dict(gamma=-1.5), dict(omega=0.0), dict(omega=-1.0)):
        with pytest.raises(ValueError):
            Params(**bad)
    with pytest.raises(ValueError, match="gamma"):
        Params(gamma=-2.0)
    with pytest.raises(ValueError, match="omega"):
        Params(omega=-2.0)
    p = Params(gamma=2, omega=4)
    assert type(p.gamma) is float and type(p.omega) is float
    assert p.period == pytest.approx(math.pi / 2, rel=1e-15)
    assert Params().gamma == 1.0 and Params().omega == 2 * math.pi


def test_profile_call_validates_deriv():
    P = Cos(2.0)
    np.testing.assert_allclose(P(0.3, 0), math.cos(0.6), rtol=1e-15)
    np.testing.assert_allclose(P([0.3], 2), [-4 * math.cos(0.6)], rtol=1e-15)
    for bad in (-1, 1.5):
        with pytest.raises(ValueError, match="deriv"):
            P(0.3, bad)
    assert P(0.3, 1.0) == pytest.approx(-2 * math.sin(0.6), rel=1e-15)   # integral float ok


def test_profile_arithmetic_and_labels():
    s = np.array([0.1, 0.7])
    a, b = Cos(2.0), Sin(3.0)
    np.testing.assert_allclose((a - b)(s), np.cos(2 * s) - np.sin(3 * s), rtol=1e-15)
    np.testing.assert_allclose((a + b)(s, 1), -2 * np.sin(2 * s) + 3 * np.cos(3 * s), rtol=1e-14)
    np.testing.assert_allclose((-a)(s), -np.cos(2 * s), rtol=1e-15)
    np.testing.assert_allclose((2.5 * a)(s), 2.5 * np.cos(2 * s), rtol=1e-15)
    np.testing.assert_allclose((a * 2.5)(s), 2.5 * np.cos(2 * s), rtol=1e-15)
    with pytest.raises(ValueError, match="profile scale"):
        a * float("nan")
    assert a.label() == "cos(2 s)" and b.label() == "sin(3 s)"
    assert Poly((1.0, -0.5)).label() == "poly(1, -0.5)"
    assert Eigenmode(3).label() == "psi_3"
    assert (a + b).label() == "1*cos(2 s) + 1*sin(3 s)"
    assert (a - b).label() == "1*cos(2 s) + -1*sin(3 s)"
    assert ZERO.label() == "0" and Combination((), name="named").label() == "named"
    assert Reflected(a).label() == "(cos(2 s))(1-s)" and repr(a) == "Profile(cos(2 s))"
    assert a.normalized().label() == "cos(2 s)/|.|"


def test_combination_skips_zero_coefficients_and_keeps_unit_ones():
    s = np.array([0.2, 0.9])
    c = Combination(((1.0, Cos(1.0)), (0.0, Sin(1.0)), (-1.0, Poly((2.0,)))))
    np.testing.assert_allclose(c(s), np.cos(s) - 2.0, rtol=1e-15)
    np.testing.assert_array_equal(ZERO(s, 3), [0.0, 0.0])
    np.testing.assert_array_equal(Poly((4.0,))(s), [4.0, 4.0])           # constant: an array
    np.testing.assert_array_equal(Poly((4.0, 1.0))(s, 2), [0.0, 0.0])     # beyond the degree
    np.testing.assert_allclose(Poly((1.0, 2.0, 3.0))(s, 1), 2.0 + 6.0 * s, rtol=1e-15)


def test_reflected_derivative_signs():
    s = np.array([0.1, 0.4])
    P = Poly((0.0, 0.0, 0.0, 1.0))                           # s^3
    R = P.reflected()
    np.testing.assert_allclose(R(s), (1 - s) ** 3, rtol=1e-15)
    np.testing.assert_allclose(R(s, 1), -3 * (1 - s) ** 2, rtol=1e-15)
    np.testing.assert_allclose(R(s, 2), 6 * (1 - s), rtol=1e-15)
    np.testing.assert_allclose(R(s, 3), [-6.0, -6.0], rtol=1e-15)


def test_normalized_zero_profile_and_norm():
    assert ZERO.normalized() is ZERO
    assert Poly((0.0, 1.0)).l2_norm() == pytest.approx(1 / math.sqrt(3), rel=1e-14)
    n = (3.0 * Sin(math.pi)).normalized()
    np.testing.assert_allclose(n(np.array([0.5])), [math.sqrt(2)], rtol=1e-13)


def test_eigen_combination_drops_zero_coefficients():
    c = eigen_combination([0.0, 1.0, 2.0], name="x")
    assert [(w, p.k) for w, p in c.terms] == [(1.0, 2), (2.0, 3)] and c.label() == "x"
    with pytest.raises(ValueError, match="eigenmode coefficient"):
        eigen_combination([float("nan")])


def test_harmonic_and_forcing_validation():
    for m in (0, -1, 1.5):
        with pytest.raises(ValueError, match="harmonic index"):
            Harmonic(m, ZERO, ZERO)
    assert Harmonic(1.0, ZERO, ZERO).m == 1
    for w in (0.0, -1.0):
        with pytest.raises(ValueError, match="omega"):
            Forcing((), w)
    f = Forcing([Harmonic(2, Cos(1.0), ZERO), Harmonic(3, ZERO, Sin(1.0))], 4.0)
    assert isinstance(f.harmonics, tuple) and f.m_max == 3
    assert f.period == pytest.approx(math.pi / 2, rel=1e-15)
    assert zero_forcing().m_max == 0 and zero_forcing().label == "0"
    assert Forcing().omega == 2 * math.pi and Forcing().label == ""


def _forcing(omega=3.0):
    return Forcing((Harmonic(1, Cos(2.0), Poly((0.0, 1.0))),
                    Harmonic(2, Sin(1.0), Cos(1.0))), omega, "f")


def _closed(s, t, w=3.0, n=0):
    """kappa0 of :func:`_forcing` and its s-derivatives (by hand), and d/dt."""
    A1 = [np.cos(2 * s), -2 * np.sin(2 * s)][n]
    B1 = [s, np.ones_like(s)][n]
    A2 = [np.sin(s), np.cos(s)][n]
    B2 = [np.cos(s), -np.sin(s)][n]
    k = A1 * np.cos(w * t) - B1 * np.sin(w * t) + A2 * np.cos(2 * w * t) - B2 * np.sin(2 * w * t)
    kt = (-w * (A1 * np.sin(w * t) + B1 * np.cos(w * t))
          - 2 * w * (A2 * np.sin(2 * w * t) + B2 * np.cos(2 * w * t)))
    return k, kt


def test_kappa0_and_its_time_derivative_at_omega_3():
    s, t = np.linspace(0.0, 1.0, 5), 0.37
    f = _forcing()
    for n in (0, 1):
        k, kt = _closed(s, t, n=n)
        np.testing.assert_allclose(f.kappa0(s, t, n), k, atol=1e-14)
        np.testing.assert_allclose(f.kappa0_t(s, t, n), kt, atol=1e-13)
    assert f.kappa0(s[:, None], np.array([0.0, 1.0])[None, :]).shape == (5, 2)


def test_transformations_at_omega_3_and_their_labels():
    s, t, c = np.linspace(0.0, 1.0, 5), 0.37, 0.21
    f = _forcing()
    np.testing.assert_allclose(f.time_shifted(c).kappa0(s, t), _closed(s, t + c)[0], atol=1e-14)
    np.testing.assert_allclose(f.time_reversed().kappa0(s, t), _closed(s, -t)[0], atol=1e-14)
    np.testing.assert_allclose(f.reflected().kappa0(s, t), _closed(1 - s, t)[0], atol=1e-14)
    np.testing.assert_allclose(f.scaled(-0.5).kappa0(s, t), -0.5 * _closed(s, t)[0], atol=1e-14)
    g = f.with_omega(6.0)
    np.testing.assert_allclose(g.kappa0(s, t), _closed(s, 2 * t)[0], atol=1e-14)
    assert g.omega == 6.0 and g.label == "f" and g.harmonics == f.harmonics
    for h, h0 in zip(f.time_shifted(c).harmonics, f.harmonics):
        assert h.m == h0.m
    assert f.scaled(0.5).label == "0.5 * (f)"
    assert f.reflected().label == "reflected(f)"
    assert f.time_shifted(0.25).label == "shifted(f, 0.25)"
    assert f.time_reversed().label == "reversed(f)"
    for tr in (f.scaled(2.0), f.reflected(), f.time_shifted(0.1), f.time_reversed()):
        assert tr.omega == 3.0 and [h.m for h in tr.harmonics] == [1, 2]
    with pytest.raises(ValueError, match="amplitude"):
        f.scaled(float("nan"))
    with pytest.raises(ValueError, match="time shift"):
        f.time_shifted(float("inf"))


def test_constructors_frequency_and_labels():
    s, t = np.linspace(0.0, 1.0, 5), 0.3
    f = two_mode(Cos(1.0), Sin(2.0), 4.0, normalize=False)
    assert f.omega == 4.0 and f.label == "F1=cos(1 s), F2=sin(2 s)"
    np.testing.assert_allclose(f.kappa0(s, t), np.cos(s) * np.cos(4 * t)
                               + np.sin(2 * s) * np.sin(4 * t), atol=1e-15)
    assert two_mode(Cos(1.0), ZERO, normalize=True, label="L").label == "L"
    fn = two_mode(2.0 * Cos(math.pi), ZERO, normalize=True)
    np.testing.assert_allclose(fn.kappa0(np.array([0.0]), 0.0), [math.sqrt(2)], rtol=1e-13)
    w = travelling_wave(0.5, 3.0, 4.0)
    np.testing.assert_allclose(w.kappa0(s, t), 0.5 * np.sin(3 * s - 4 * t), atol=1e-15)
    assert w.omega == 4.0 and w.label == "0.5 sin(3 s - 4 t)"
    d = travelling_wave()
    np.testing.assert_allclose(d.kappa0(s, t), np.sin(2 * math.pi * (s - t)), atol=1e-14)
    e = eigenmode_forcing([[0.0, 0.0], [1.0, 0.0]], [[0.0, 0.0], [0.0, 0.0]], omega=3.0)
    assert [h.m for h in e.harmonics] == [2] and e.omega == 3.0
    assert e.label == "eigenmode forcing (2, 2)"
    assert eigenmode_forcing([[1.0]], [[0.0]], label="E").label == "E"
    with pytest.raises(ValueError, match="same shape"):
        eigenmode_forcing([[1.0, 0.0]], [[1.0]])
    with pytest.raises(ValueError, match="finite"):
        eigenmode_forcing([[np.nan]], [[0.0]])
    with pytest.raises(ValueError, match="finite"):
        eigenmode_forcing([[0.0]], [[np.inf]])
    assert zero_forcing(5.0).omega == 5.0


def test_shapes_basepoint_angle_and_labels():
    s = np.array([0.0, 0.5, 1.0])
    st = straight(math.pi / 2, (1.0, 2.0))
    np.testing.assert_allclose(st.positions(s), [[1.0, 2.0], [1.0, 2.5], [1.0, 3.0]], atol=1e-15)
    assert st.label == "straight" and st.X0 == (1.0, 2.0)
    sc = semicircle((0.5, 0.0))
    np.testing.assert_allclose(sc.positions(np.array([1.0])), [[0.5, 2 / math.pi]], atol=1e-14)
    assert sc.label == "semicircle" and sc.X0 == (0.5, 0.0)
    assert Shape(Poly((0.0,))).X0 == (0.0, 0.0)
    # the quadrature of the tangent is exact to round-off for a quarter circle
    X = positions_from_theta(Poly((0.0, math.pi / 2)), [1.0], (0.0, 0.0))
    np.testing.assert_allclose(X, [[2 / math.pi, 2 / math.pi]], atol=1e-15)
    X8 = positions_from_theta(Poly((0.0, 20.0)), [1.0], nodes=8)        # 8 nodes: not exact
    X64 = positions_from_theta(Poly((0.0, 20.0)), [1.0])
    np.testing.assert_allclose(X64, [[math.sin(20) / 20, (1 - math.cos(20)) / 20]], atol=1e-14)
    assert np.max(np.abs(X8 - X64)) > 1e-6


@pytest.mark.parametrize("make, name", [
    (lambda: Params(gamma=float("nan")), "gamma must be finite"),
    (lambda: Params(omega=float("nan")), "omega must be finite"),
    (lambda: Params(gamma=-1.0), "gamma must be > -1"),
    (lambda: Params(omega=0.0), "omega must be > 0"),
    (lambda: Forcing((), float("nan")), "omega must be finite"),
    (lambda: straight(float("nan")), "angle must be finite"),
    (lambda: travelling_wave(float("nan")), "amplitude must be finite"),
    (lambda: travelling_wave(1.0, float("inf")), "wavenumber must be finite"),
    (lambda: _forcing().scaled("x"), "amplitude must be a number"),
    (lambda: _forcing().time_shifted("x"), "time shift must be a number"),
    (lambda: Cos(1.0) * "x", "profile scale must be a number"),
    (lambda: eigen_combination([float("nan")]), "eigenmode coefficient must be finite"),
    (lambda: eigenmode_forcing([[0.0]], [[np.inf]]), "eigenmode coefficients must be finite"),
])
def test_messages_name_the_bad_input(make, name):
    """The one-line messages start with the name of the bad input (matched from the start)."""
    with pytest.raises(ValueError, match="^" + name):
        make()


def test_forcing_omega_is_a_float_and_may_be_below_one():
    f = Forcing((), 4)
    assert type(f.omega) is float and f.omega == 4.0
    assert Forcing((), 0.5).period == pytest.approx(4 * math.pi, rel=1e-15)


def test_zero_forcing_broadcasts_s_and_t():
    z = zero_forcing()
    for fn in (z.kappa0, z.kappa0_t):
        assert fn(np.zeros(3), np.zeros((2, 1))).shape == (2, 3)
        assert fn(np.zeros((2, 1)), np.zeros(3)).shape == (2, 3)
        assert fn(0.5, 0.1).shape == ()


def test_positions_at_inner_arclengths_and_kappa0_t_broadcast():
    r"""Quarter-circle tangent :math:`\theta=\pi s/2`:
    :math:`\mathbf X(s)=\frac2\pi(\sin\frac{\pi s}2, 1-\cos\frac{\pi s}2)`, at several s < 1."""
    s = np.array([0.25, 0.5, 0.8])
    X = positions_from_theta(Poly((0.0, math.pi / 2)), s)
    want = 2 / math.pi * np.stack([np.sin(math.pi * s / 2), 1 - np.cos(math.pi * s / 2)], axis=1)
    np.testing.assert_allclose(X, want, atol=1e-15)
    f = _forcing()
    tt = np.array([0.0, 0.2, 0.4])
    out = f.kappa0_t(np.array([0.1, 0.6])[:, None], tt[None, :])
    assert out.shape == (2, 3)
    np.testing.assert_allclose(out[1], _closed(0.6, tt)[1], atol=1e-13)
    # a harmonic with only a sine part survives eigenmode_forcing's zero filter
    e = eigenmode_forcing([[0.0]], [[0.5]])
    assert len(e.harmonics) == 1
    np.testing.assert_allclose(e.kappa0(np.array([0.3]), 0.1),
                               -0.5 * Eigenmode(1)(np.array([0.3])) * math.sin(0.2 * math.pi),
                               atol=1e-14)
