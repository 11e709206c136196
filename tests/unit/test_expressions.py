"""Safe expressions, expression/tabulated profiles, forcing from kappa0(s, t) by exact DFT."""
import math
import pickle

import numpy as np
import pytest
import sympy

from rftbench._util import InputError
from rftbench.expressions import (ExpressionProfile, TabulatedProfile, expression_forcing,
                                  parse_expression, theta_shape, two_mode_expressions)
from rftbench.model import Cos, Poly, Sin, two_mode

TWO_PI = 2 * math.pi
S = np.linspace(0.0, 1.0, 33)
MINIMAL = "cos(2*pi*s)*cos(omega*t) + s*(1-s)*sin(omega*t)"


def _one_line_error(call, *words):
    with pytest.raises(InputError) as info:
        call()
    msg = str(info.value)
    assert "\n" not in msg and msg.strip() == msg
    for w in words:
        assert w in msg, (w, msg)
    return msg


# --- parsing and security -------------------------------------------------------------------
def test_caret_is_power():
    assert parse_expression("s^2 + t^3") == parse_expression("s**2 + t**3")
    assert ExpressionProfile("s^3")(0.5) == pytest.approx(0.125, abs=1e-16)


def test_constants_and_builtins():
    s, t = sympy.symbols("s t", real=True)
    e = parse_expression("q*pi*s + e*t", constants={"q": 2.0})
    assert sympy.simplify(e - (2.0 * sympy.pi * s + sympy.E * t)) == 0


@pytest.mark.parametrize("text, words", [
    ('__import__("os")', ["unknown name '__import__'", "allowed:"]),
    ('x+__import__("os")', ["unknown name"]),
    ("().__class__", ["attribute access"]),
    ("s.real", ["attribute access"]),
    ("lambda: 1", ["lambda"]),
    ("s[0]", ["subscripts"]),
    ("sin(x=s)", ["keyword arguments"]),
    ("sin(*s)", ["starred"]),
    ("s if s else t", ["conditional"]),
    ("s < t", ["comparisons"]),
    ("'abc'", ["only numbers"]),
    ("s % 2", ["non-smooth"]),
    ("s // 2", ["non-smooth"]),
    ("abs(s)", ["'abs'", "non-smooth"]),
    ("sign(s - 0.5)", ["non-smooth"]),
    ("floor(s)", ["non-smooth"]),
    ("Heaviside(s - 0.5)", ["non-smooth"]),
    ("max(s, t)", ["non-smooth"]),
    ("coss(s)", ["did you mean 'cos'?"]),
    ("sine(s)", ["did you mean 'sin'?"]),
    ("sin", ["is a function"]),
    ("s(2)", ["is not a function"]),
    ("atan2(s)", ["takes 2 arguments"]),
    ("s +* 2", ["syntax error"]),
    ("(s", ["syntax error"]),
    ("", ["empty"]),
    ("1/0", ["division by zero"]),
    ("2**100000", ["exponent"]),
    ("9**999*s", ["too large"]),
    ("1e400*s", ["non-finite number"]),
    ("sin(s)\n+ os", ["unknown name 'os'"]),
])
def test_rejected_expressions(text, words):
    _one_line_error(lambda: parse_expression(text, constants={"omega": 1.0}), *words)


def test_no_code_runs(monkeypatch):
    import builtins
    called = []
    monkeypatch.setattr(builtins, "__import__", lambda *a, **k: called.append(a))
    # patching __import__ would break any import; parsing must not import or evaluate anything
    with pytest.raises(InputError):
        parse_expression('__import__("os").system("echo hacked")')
    monkeypatch.undo()
    assert called == []


def test_t_in_profile_rejected():
    _one_line_error(lambda: ExpressionProfile("s*t"), "'t' is not allowed here")


# --- profiles --------------------------------------------------------------------------------
def test_expression_profile_exact_derivatives():
    P = ExpressionProfile("exp(q*s)*sin(pi*s) + s^3", {"q": 0.7, "unused": 1.0})
    assert P.constants == (("q", 0.7),)
    q, pi = 0.7, math.pi
    closed = [
        np.exp(q * S) * np.sin(pi * S) + S ** 3,
        np.exp(q * S) * (q * np.sin(pi * S) + pi * np.cos(pi * S)) + 3 * S ** 2,
        np.exp(q * S) * ((q * q - pi * pi) * np.sin(pi * S) + 2 * q * pi * np.cos(pi * S)) + 6 * S,
    ]
    for n, ref in enumerate(closed):
        np.testing.assert_allclose(P(S, n), ref, rtol=0, atol=1e-13 * (1 + np.max(abs(ref))))
    # registry profiles, all orders
    for n in range(6):
        np.testing.assert_allclose(ExpressionProfile("cos(2*pi*s)")(S, n), Cos(TWO_PI)(S, n),
                                   atol=1e-13 * TWO_PI ** n)
    np.testing.assert_allclose(ExpressionProfile("1 - 2*s + s^2")(S, 1), Poly((1, -2, 1))(S, 1))


def test_profile_shapes_and_constants():
    for text in ("2", "s", "0*s"):
        P = ExpressionProfile(text)
        for s in (0.3, np.zeros(4), np.zeros((2, 3))):
            out = P(s, 0)
            assert out.shape == np.shape(s) and out.dtype == float
        assert P(np.zeros((2, 3)), 3).shape == (2, 3)
    assert np.all(ExpressionProfile("2")(np.zeros(4)) == 2.0)


def test_profiles_hash_compare_pickle():
    a, b = ExpressionProfile("cos(q*s)", {"q": 3}), ExpressionProfile("cos(q*s)", {"q": 3.0})
    assert a == b and hash(a) == hash(b)
    assert a != ExpressionProfile("cos(q*s)", {"q": 4})
    assert pickle.loads(pickle.dumps(a)) == a
    assert pickle.loads(pickle.dumps(a))(0.2) == a(0.2)
    T = TabulatedProfile(tuple(np.linspace(0, 1, 12)), tuple(np.linspace(0, 1, 12) ** 2))
    assert pickle.loads(pickle.dumps(T)) == T and hash(T) == hash(pickle.loads(pickle.dumps(T)))


def test_cached_values_are_readonly_and_stable():
    P = ExpressionProfile("sin(3*s)")
    v = P(S)
    with pytest.raises(ValueError):
        v[0] = 1.0
    np.testing.assert_array_equal(P(S.copy()), np.sin(3 * S))


@pytest.mark.parametrize("text, words", [
    ("1/s", ["not finite", "s = 0"]),
    ("sqrt(s - 0.5)", ["not finite"]),
    ("sqrt(s)", ["d^1/ds^1", "not finite"]),
    ("log(s)", ["not finite"]),
    ("(s - 0.5)^(3/2)", ["not finite"]),
])
def test_profile_non_smooth_rejected(text, words):
    _one_line_error(lambda: ExpressionProfile(text), *words)


def test_tabulated_profile():
    s = np.linspace(0, 1, 15)
    T = TabulatedProfile(tuple(s), tuple(s ** 4 - 2 * s))  # a quartic: reproduced exactly
    x = np.linspace(0, 1, 41)
    np.testing.assert_allclose(T(x), x ** 4 - 2 * x, atol=1e-12)
    np.testing.assert_allclose(T(x, 1), 4 * x ** 3 - 2, atol=1e-10)
    np.testing.assert_allclose(T(x, 2), 12 * x ** 2, atol=1e-8)
    assert np.all(T(x, 6) == 0) and T(x, 6).shape == x.shape
    assert T(0.5).shape == ()


@pytest.mark.parametrize("s, v, words", [
    (np.linspace(0, 1, 7), np.zeros(7), ["7 points", "at least 8"]),
    (np.r_[0, 0.2, 0.1, np.linspace(0.3, 1, 6)], np.zeros(9), ["strictly increasing"]),
    (np.linspace(0.1, 1, 9), np.zeros(9), ["cover [0, 1]"]),
    (np.linspace(0, 1, 9), np.r_[np.zeros(8), np.nan], ["finite"]),
    (np.linspace(0, 1, 9), np.zeros(8), ["9 points", "8"]),
])
def test_tabulated_errors(s, v, words):
    _one_line_error(lambda: TabulatedProfile(tuple(s), tuple(v)), *words)


# --- forcing from kappa0(s, t) ---------------------------------------------------------------
def test_minimal_forcing_harmonics_exact():
    f = expression_forcing(MINIMAL, TWO_PI)
    assert [h.m for h in f.harmonics] == [1]
    h = f.harmonics[0]
    np.testing.assert_allclose(h.A(S), np.cos(TWO_PI * S), rtol=0, atol=1e-14)
    np.testing.assert_allclose(h.B(S), -S * (1 - S), rtol=0, atol=1e-14)
    np.testing.assert_allclose(h.A(S, 2), -TWO_PI ** 2 * np.cos(TWO_PI * S), atol=1e-12)
    np.testing.assert_allclose(h.B(S, 1), -(1 - 2 * S), atol=1e-14)
    np.testing.assert_allclose(h.B(S, 2), 2.0 + 0 * S, atol=1e-14)
    assert MINIMAL in f.label
    ref = two_mode(Cos(TWO_PI), Poly((0.0, 1.0, -1.0)), TWO_PI, normalize=False)
    for t in (0.0, 0.123, 0.77):
        for n in range(4):
            np.testing.assert_allclose(f.kappa0(S, t, n), ref.kappa0(S, t, n),
                                       atol=1e-13 * TWO_PI ** n)
        np.testing.assert_allclose(f.kappa0_t(S, t), ref.kappa0_t(S, t), atol=1e-13)


def test_three_harmonics_exact():
    # cos^3 x = (3 cos x + cos 3x)/4
    f = expression_forcing("sin(s)*cos(omega*t)^3", 3.0)
    assert [h.m for h in f.harmonics] == [1, 3]
    h1, h3 = f.harmonics
    np.testing.assert_allclose(h1.A(S), 0.75 * np.sin(S), atol=1e-15)
    np.testing.assert_allclose(h3.A(S), 0.25 * np.sin(S), atol=1e-15)
    np.testing.assert_allclose(h1.A(S, 1), 0.75 * np.cos(S), atol=1e-15)
    assert np.all(h1.B(S) == 0) and np.all(h3.B(S) == 0)   # dropped: zero profiles
    for t in np.linspace(0, 2.1, 7):
        np.testing.assert_allclose(f.kappa0(S, t), np.sin(S) * np.cos(3.0 * t) ** 3,
                                   atol=1e-15)


def test_high_harmonic_adaptive_M():
    f = expression_forcing("s*sin(20*omega*t) + cos(s)*cos(45*omega*t)", 1.0)
    assert [h.m for h in f.harmonics] == [20, 45]
    for t in (0.1, 1.7):
        np.testing.assert_allclose(f.kappa0(S, t), S * np.sin(20 * t)
                                   + np.cos(S) * np.cos(45 * t), atol=1e-13)


def test_non_polynomial_in_t_resolved():
    text = "sin(omega*t)*exp(cos(omega*t))*(1 + s^2)"
    f = expression_forcing(text, TWO_PI)
    assert f.m_max > 5
    for t in (0.11, 0.47):
        ref = np.sin(TWO_PI * t) * np.exp(np.cos(TWO_PI * t)) * (1 + S ** 2)
        np.testing.assert_allclose(f.kappa0(S, t), ref, atol=1e-13 * np.e * 2)
        np.testing.assert_allclose(f.kappa0(S, t, 1), ref / (1 + S ** 2) * 2 * S, atol=1e-12)


def test_zero_and_scalar_shapes():
    f = expression_forcing("0", TWO_PI)
    assert f.harmonics == ()
    g = expression_forcing(MINIMAL, TWO_PI)
    assert np.shape(g.kappa0(0.0, 0.3)) == ()
    assert g.kappa0(S[None, :], np.array([[0.0], [0.5]])).shape == (2, S.size)
    assert float(g.kappa0(1.0, 0.0)) == pytest.approx(1.0, abs=1e-14)


def test_forcing_pickle_and_equality():
    f = expression_forcing("cos(q*pi*s)*sin(omega*t)", TWO_PI, {"q": 2.0})
    g = pickle.loads(pickle.dumps(f))
    assert f == g and hash(f) == hash(g)
    np.testing.assert_array_equal(f.kappa0(S, 0.2), g.kappa0(S, 0.2))


@pytest.mark.parametrize("text, omega, words", [
    ("cos(t)", TWO_PI, ["not periodic", "T = 2 pi/omega = 1", "omega = 6.28319"]),
    ("cos(omega*t/2)", 3.0, ["not periodic", "omega = 3"]),
    ("s + cos(omega*t)", TWO_PI, ["non-zero time mean", "m >= 1"]),
    ("cos(omega*t)^2", TWO_PI, ["non-zero time mean"]),
    ("cos(omega*t)/s", TWO_PI, ["not finite", "s = 0"]),
    ("sqrt(s - 0.5)*cos(omega*t)", TWO_PI, ["not finite"]),
    ("s^(7/2)*sin(omega*t)", TWO_PI, ["d^4/ds^4", "not finite", "s = 0"]),
    ("cos(200*omega*t)", 1.0, ["not resolved by 127 harmonics"]),
    ("__import__('os')", TWO_PI, ["unknown name '__import__'"]),
    ("abs(s)*cos(omega*t)", TWO_PI, ["non-smooth"]),
    ("cos(omega*t)", 0.0, ["omega must be > 0"]),
])
def test_expression_forcing_errors(text, omega, words):
    _one_line_error(lambda: expression_forcing(text, omega), *words)


def test_omega_constant_reserved():
    _one_line_error(lambda: expression_forcing("cos(omega*t)", 1.0, {"omega": 2.0}), "reserved")


def test_two_mode_expressions_match_registry():
    for norm in (False, True):
        f = two_mode_expressions("cos(2*pi*s)", "sin(2*pi*s)", TWO_PI, normalize=norm)
        r = two_mode(Cos(TWO_PI), Sin(TWO_PI), TWO_PI, normalize=norm)
        for t in (0.0, 0.3):
            for n in range(4):
                np.testing.assert_allclose(f.kappa0(S, t, n), r.kappa0(S, t, n), rtol=0,
                                           atol=1e-13 * TWO_PI ** n)
    g = two_mode_expressions(None, "s^2", 2.0, harmonic=3)
    assert g.harmonics[0].m == 3
    np.testing.assert_allclose(g.kappa0(S, 0.4), S ** 2 * np.sin(6 * 0.4), atol=1e-15)


def test_theta_shape():
    sh = theta_shape("pi*s", X0=(1.0, 2.0))
    np.testing.assert_allclose(sh.positions(np.array([1.0]))[0], [1.0, 2.0 + 2 / math.pi],
                               atol=1e-14)
    assert sh.theta(0.3, 1) == pytest.approx(math.pi)
    _one_line_error(lambda: theta_shape("pi*s", X0=(1.0,)), "two numbers")


@pytest.mark.parametrize("text", ["((10**1000)**1000)**1000*s", "2**1000**1000", "9^9^9",
                                  "10**400*s"])
def test_huge_numeric_powers_are_refused_before_they_are_computed(text):
    """The size is estimated from logarithms before sympy computes the power exactly (the
    first expression used to take all memory)."""
    with pytest.raises(InputError, match="too large"):
        parse_expression(text)
