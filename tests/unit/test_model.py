"""Model: parameters, profiles with exact derivatives, forcing, shapes, cases."""
import math

import numpy as np
import pytest

from rftbench.cases import CASES, get_case
from rftbench.model import (Cos, Eigenmode, Params, Poly, Sin, eigenmode_forcing, semicircle,
                            straight, travelling_wave, two_mode, zero_forcing)

TWO_PI = 2 * math.pi
PROFILES = [Cos(TWO_PI), Sin(3.0), Poly((1.0, -2.0, 1.0)), Eigenmode(4),
            Cos(TWO_PI) + 0.5 * Sin(TWO_PI), Sin(TWO_PI).reflected(), Poly((0, 0, 1)).normalized()]


@pytest.mark.parametrize("P", PROFILES, ids=lambda p: p.label())
def test_profile_derivatives_match_finite_differences(P):
    s = np.linspace(0.2, 0.8, 7)
    h = 1e-4
    for n in range(4):
        fd = (P(s + h, n) - P(s - h, n)) / (2 * h)
        scale = 1 + np.max(np.abs(P(s, n + 1)))
        assert np.max(np.abs(fd - P(s, n + 1))) < 1e-6 * scale


def test_normalisation():
    for P in PROFILES:
        assert abs(P.normalized().l2_norm() - 1.0) < 1e-13
    # 1024-term quadrature sums: allow ~sqrt(1024) ulp of accumulated round-off
    assert abs(Cos(TWO_PI).l2_norm() - math.sqrt(0.5)) < 32 * np.finfo(float).eps
    assert abs(Poly((0, 0, 1)).l2_norm() - math.sqrt(1 / 5)) < 32 * np.finfo(float).eps


def test_forcing_time_derivative_matches_finite_differences():
    f = two_mode(Cos(TWO_PI), Poly((0, 1, 1)), normalize=True)
    s = np.linspace(0, 1, 5)
    for t in (0.0, 0.3):
        h = 1e-5
        fd = (f.kappa0(s, t + h) - f.kappa0(s, t - h)) / (2 * h)
        np.testing.assert_allclose(fd, f.kappa0_t(s, t), atol=1e-7)


def test_two_mode_convention_and_travelling_wave():
    f = two_mode(Cos(1.0), Sin(2.0), normalize=False)
    s, t = np.linspace(0, 1, 5), 0.37
    np.testing.assert_allclose(f.kappa0(s, t), np.cos(s) * math.cos(TWO_PI * t)
                               + np.sin(2 * s) * math.sin(TWO_PI * t), atol=1e-15)
    w = travelling_wave(1.0, TWO_PI, TWO_PI)
    np.testing.assert_allclose(w.kappa0(s, t), np.sin(TWO_PI * (s - t)), atol=1e-14)
    np.testing.assert_allclose(w.kappa0(s, t, 1), TWO_PI * np.cos(TWO_PI * (s - t)), atol=1e-13)


def test_transformations():
    f = two_mode(Cos(TWO_PI), Poly((0, 1)), normalize=True)
    s, t, c = np.linspace(0, 1, 5), 0.2, 0.13
    np.testing.assert_allclose(f.time_shifted(c).kappa0(s, t), f.kappa0(s, t + c), atol=1e-14)
    np.testing.assert_allclose(f.reflected().kappa0(s, t), f.kappa0(1 - s, t), atol=1e-14)
    np.testing.assert_allclose(f.reflected().kappa0(s, t, 1), -f.kappa0(1 - s, t, 1), atol=1e-14)
    np.testing.assert_allclose(f.time_reversed().kappa0(s, t), f.kappa0(s, -t), atol=1e-14)
    np.testing.assert_allclose(f.scaled(0.3).kappa0(s, t), 0.3 * f.kappa0(s, t), atol=1e-15)
    assert np.all(zero_forcing().kappa0(s, t) == 0)


def test_eigenmode_forcing_convention():
    a = np.array([[0.0, 1.0]]); b = np.array([[0.5, 0.0]])
    f = eigenmode_forcing(a, b)
    s, t = np.linspace(0, 1, 5), 0.1
    expected = Eigenmode(2)(s) * math.cos(TWO_PI * t) - 0.5 * Eigenmode(1)(s) * math.sin(TWO_PI * t)
    np.testing.assert_allclose(f.kappa0(s, t), expected, atol=1e-14)


def test_shapes():
    s = np.linspace(0, 1, 11)
    X = straight().positions(s)
    np.testing.assert_allclose(X[:, 0], s, atol=1e-15)
    Y = semicircle().positions(np.array([0.0, 1.0]))
    # theta = pi s: a semicircle of radius 1/pi ends at (0, 2/pi)
    np.testing.assert_allclose(Y[1], [0.0, 2 / math.pi], atol=1e-14)


@pytest.mark.parametrize("kwargs", [dict(gamma=-1.0), dict(gamma=float("nan")),
                                    dict(omega=0.0), dict(omega=float("inf")), dict(gamma="x")])
def test_params_validation(kwargs):
    with pytest.raises(ValueError):
        Params(**kwargs)


def test_case_registry():
    assert [c for c in CASES if c.isdigit()] == [str(i) for i in range(1, 10)]
    with pytest.raises(ValueError, match="unknown case"):
        get_case("10")
    for name in ("1", "2", "3", "4", "5", "6", "7"):
        f = get_case(name).forcing
        h = f.harmonics[0]
        for P in (h.A, h.B):
            n = P.l2_norm()
            assert n == 0.0 or abs(n - 1.0) < 1e-13     # ||F1|| = ||F2|| = 1 (subsec:swim_num)
