r"""Properties of the convergence diagnostics on planted data.

* :func:`rftbench.diagnostics.fit_order` on :math:`e_i=C h_i^p` (any C > 0, p, refinement
  ratio, number of levels >= 2) returns p to round-off: the least-squares slope of points on
  a line is the line's slope.  With a planted higher-order term
  :math:`e=Ch^p(1+Dh^r)`, the fit is within :math:`|D|h_{max}^r`-ish of p and converges to
  p as the levels are refined (asserted through the bound
  :math:`|\hat p-p|\le\max_i|\log(1+Dh_i^r)|\cdot2/\log(h_{max}/h_{min})`, the slope of a
  perturbation bounded by :math:`\delta` over a log-range L being at most :math:`2\delta/L`).
* :func:`rftbench.diagnostics.richardson` on :math:`v(h)=v^*+Ch^p` at h and h/2 returns
  :math:`v^*` exactly (up to round-off of the operands), for scalars and arrays.
"""
import math

import numpy as np
from hypothesis import given, settings, strategies as st

from rftbench import diagnostics as dg

orders = st.floats(0.25, 6.0)
consts = st.floats(1e-6, 1e3)
ratios = st.floats(1.2, 4.0)
levels = st.integers(2, 7)


@settings(max_examples=200)
@given(orders, consts, ratios, levels, st.floats(1e-3, 1.0))
def test_fit_order_recovers_a_planted_order(p, C, ratio, nlev, h0):
    h = h0 / ratio ** np.arange(nlev)
    err = C * h**p
    assert abs(dg.fit_order(h, err) - p) <= 1e-9 * max(1.0, p)
    # N instead of h: the slope changes sign
    assert abs(dg.fit_order(1.0 / h, err) + p) <= 1e-9 * max(1.0, p)


@settings(max_examples=200)
@given(orders, consts, st.floats(-0.5, 0.5), st.floats(0.5, 2.0), ratios, st.integers(4, 7))
def test_fit_order_with_a_planted_higher_order_term(p, C, D, r, ratio, nlev):
    h = 0.5 / ratio ** np.arange(nlev)
    err = C * h**p * (1 + D * h**r)
    delta = np.max(np.abs(np.log1p(D * h**r)))
    span = math.log(h[0] / h[-1])
    assert abs(dg.fit_order(h, err) - p) <= 2 * delta / span + 1e-12


@settings(max_examples=100)
@given(orders, consts, ratios, levels, st.floats(1e-3, 1.0))
def test_fit_order_floor_drops_only_points_at_the_floor(p, C, ratio, nlev, h0):
    h = h0 / ratio ** np.arange(nlev)
    err = np.concatenate([C * h**p, [1e-300, 0.0]])
    hh = np.concatenate([h, [h[-1] / 2, h[-1] / 4]])
    assert abs(dg.fit_order(hh, err, floor=1e-200) - p) <= 1e-9 * max(1.0, p)


@settings(max_examples=200)
@given(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3).filter(lambda c: abs(c) > 1e-6), orders,
       st.floats(1e-3, 1.0))
def test_richardson_exact_on_planted_expansions(vstar, C, p, h):
    coarse, fine = vstar + C * h**p, vstar + C * (h / 2) ** p
    out = dg.richardson(coarse, fine, p)
    # round-off: the operands carry eps * |v|, amplified by 1 + 1/(2^p - 1) and 1/(2^p - 1)
    amp = 1.0 + 2.0 / (2.0**p - 1.0)
    assert abs(out - vstar) <= 4 * np.finfo(float).eps * amp * max(abs(coarse), abs(fine), 1.0)
    # arrays: elementwise, and a wrong order leaves an O(h^p) error
    v = np.array([vstar, -vstar, 2 * vstar])
    np.testing.assert_allclose(dg.richardson(v + C * h**p, v + C * (h / 2) ** p, p), v,
                               rtol=0, atol=8 * np.finfo(float).eps * amp * (np.abs(v).max()
                                                                              + abs(C) + 1))
    wrong = dg.richardson(coarse, fine, p + 1.0)
    planted = abs(C) * (h / 2) ** p
    if planted > 1e4 * np.finfo(float).eps * max(abs(vstar), 1.0):    # above round-off
        assert abs(wrong - vstar) > 0.05 * planted


@settings(max_examples=100)
@given(st.floats(-10, 10), st.floats(-10, 10).filter(lambda c: abs(c) > 1e-3),
       st.floats(-10, 10).filter(lambda c: abs(c) > 1e-3), st.floats(1.0, 3.0),
       st.floats(0.5, 2.0))
def test_repeated_richardson_removes_two_planted_orders(vstar, C1, C2, p, dp):
    """Two planted terms C1 h^p + C2 h^(p+dp) on h, h/2, h/4: Richardson with p on both pairs,
    then with p+dp on the results, is exact (the first pass maps h^(p+dp) onto itself times a
    constant)."""
    h = 0.1
    v = [vstar + C1 * x**p + C2 * x ** (p + dp) for x in (h, h / 2, h / 4)]
    r1 = dg.richardson(v[0], v[1], p)
    r2 = dg.richardson(v[1], v[2], p)
    assert abs(dg.richardson(r1, r2, p + dp) - vstar) <= 1e-11 * (1 + abs(vstar) + abs(C1)
                                                                   + abs(C2))
