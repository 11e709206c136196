"""Properties of user forcings: random expressions and eigenmode files round-trip exactly;
time shifts and mirror images of the text equal the Forcing transformations."""
import math
import tomllib

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from rftbench.expressions import expression_forcing
from rftbench.model import eigenmode_forcing
from rftbench.problemfile import parse_problem

S = np.linspace(0.0, 1.0, 23)
TIMES = np.array([0.0, 0.137, 0.5, 1.91])
SETTINGS = settings(max_examples=25, deadline=None)

coef = st.floats(-2.0, 2.0, allow_nan=False, allow_infinity=False).filter(lambda c: abs(c) > 1e-3)
spatial = st.one_of(
    st.tuples(st.just("sin"), st.integers(1, 4)),
    st.tuples(st.just("cos"), st.integers(0, 4)),
    st.tuples(st.just("pow"), st.integers(0, 3)),
)
temporal = st.tuples(st.sampled_from(["cos", "sin"]), st.integers(1, 3))
terms = st.lists(st.tuples(coef, spatial, temporal), min_size=1, max_size=4)
omegas = st.sampled_from([2 * math.pi, 3.0, 3 * math.pi, 0.7])


def text_of(ts, svar="s", tvar="t"):
    """The expression text; ``svar``/``tvar`` are substituted for s and t."""
    out = []
    for c, (kind, k), (tk, m) in ts:
        if kind == "pow":
            sp = f"({svar})^{k}"
        else:
            sp = f"{kind}({k}*pi*({svar}))"
        out.append(f"({c!r})*{sp}*{tk}({m}*omega*({tvar}))")
    return " + ".join(out)


def numpy_of(ts, s, t, omega, deriv=0):
    """Direct numpy evaluation of ``d^deriv/ds^deriv`` (deriv 0 or 1)."""
    out = np.zeros(np.broadcast(s, t).shape)
    for c, (kind, k), (tk, m) in ts:
        q = k * math.pi
        if kind == "sin":
            sp = np.sin(q * s) if deriv == 0 else q * np.cos(q * s)
        elif kind == "cos":
            sp = np.cos(q * s) if deriv == 0 else -q * np.sin(q * s)
        else:
            sp = s ** k if deriv == 0 else (k * s ** (k - 1) if k else 0.0 * s)
        tp = np.cos(m * omega * t) if tk == "cos" else np.sin(m * omega * t)
        out = out + c * sp * tp
    return out


def scale_of(ts):
    return 1.0 + sum(abs(c) * (k * math.pi if kind != "pow" else k + 1) for c, (kind, k), _ in ts)


@SETTINGS
@given(terms, omegas)
def test_random_expressions_round_trip(ts, omega):
    f = expression_forcing(text_of(ts), omega)
    assert f.m_max <= 3
    sc = scale_of(ts)
    for t in TIMES:
        np.testing.assert_allclose(f.kappa0(S, t), numpy_of(ts, S, t, omega), rtol=0,
                                   atol=1e-13 * sc)
        np.testing.assert_allclose(f.kappa0(S, t, 1), numpy_of(ts, S, t, omega, 1), rtol=0,
                                   atol=1e-13 * sc * 4 * math.pi)


@SETTINGS
@given(terms, omegas, st.floats(-1.0, 1.0, allow_nan=False))
def test_time_shift_invariance(ts, omega, c):
    f = expression_forcing(text_of(ts), omega)
    g = expression_forcing(text_of(ts, tvar="t + c"), omega, {"c": c})
    shifted = f.time_shifted(c)
    sc = scale_of(ts)
    for t in TIMES:
        np.testing.assert_allclose(g.kappa0(S, t), shifted.kappa0(S, t), rtol=0,
                                   atol=1e-12 * sc)


@SETTINGS
@given(terms, omegas)
def test_mirror_invariance(ts, omega):
    f = expression_forcing(text_of(ts), omega)
    g = expression_forcing(text_of(ts, svar="1 - s"), omega)
    r = f.reflected()
    sc = scale_of(ts)
    for t in TIMES:
        for n in (0, 1, 2):
            np.testing.assert_allclose(g.kappa0(S, t, n), r.kappa0(S, t, n), rtol=0,
                                       atol=1e-12 * sc * (4 * math.pi) ** n)


def _toml_matrix(a):
    return "[" + ", ".join("[" + ", ".join(repr(float(x)) for x in row) + "]" for row in a) + "]"


@SETTINGS
@given(st.integers(1, 3), st.integers(1, 5), st.data(), omegas)
def test_eigenmode_files_round_trip(m_max, k_max, data, omega):
    entries = st.lists(st.floats(-3.0, 3.0, allow_nan=False, allow_subnormal=False),
                       min_size=m_max * k_max, max_size=m_max * k_max)
    a = np.array(data.draw(entries)).reshape(m_max, k_max)
    b = np.array(data.draw(entries)).reshape(m_max, k_max)
    text = (f"[parameters]\nomega = {omega!r}\n[forcing.eigenmodes]\n"
            f"a = {_toml_matrix(a)}\nb = {_toml_matrix(b)}\n")
    P = parse_problem(tomllib.loads(text), origin="random.toml")
    assert P.name == "random" and P.omega == omega
    assert P.source["forcing"]["eigenmodes"] == {"a": a.tolist(), "b": b.tolist()}
    ref = eigenmode_forcing(a, b, omega)
    for t in TIMES:
        for n in (0, 1):
            np.testing.assert_array_equal(P.forcing.kappa0(S, t, n), ref.kappa0(S, t, n))
    # and once more through the canonical source: the same problem
    Q = parse_problem({"parameters": {"omega": P.source["parameters"]["omega"]},
                       "forcing": P.source["forcing"]}, origin="random.toml")
    assert Q.source == P.source
