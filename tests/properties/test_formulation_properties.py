r"""Invariances of every registered time-stepper under random smooth forcings.

Forcing: one harmonic :math:`\kappa_0=A(s)\cos\omega t-B(s)\sin\omega t` with random cubic
profiles A, B (coefficients in [-8, 8]) and :math:`\omega\in[\pi,4\pi]`; initial shape: a
random quadratic tangent angle.  Exact symmetries of eq. ``classical`` (and of each
discretisation, so agreement is to the solver tolerance, ``_TOL``):

* mirror :math:`y\to-y`: :math:`\theta\to-\theta`, :math:`\kappa_0\to-\kappa_0`;
* rigid motions: rotating/translating the initial shape moves the solution (:math:`\kappa_0`
  is intrinsic);
* time shift: :math:`\kappa_0(s,t+c)` from :math:`t=0` is :math:`\kappa_0` from :math:`t=c`
  (autonomous in :math:`t` apart from the forcing);
* reversal :math:`s\to1-s` (:math:`\kappa_0\to-\kappa_0(1-s,t)`, shape traversed backwards):
  exact for ``method_a`` only (``test_method_a_reflection_exact``), so checked for it;
* amplitude: from a straight start the x-displacement is even in :math:`\varepsilon` (mirror),
  :math:`D(\varepsilon)=a\varepsilon^2+O(\varepsilon^4)`, so :math:`D(\varepsilon)/D(\varepsilon/2)
  =4(1+O(\varepsilon^2))` (``method_a``, adaptive: the time error must not pollute
  :math:`\varepsilon^2`-small displacements).

``max_examples`` is small (6-8): every example is two or three time-stepper runs (N = 12).
"""
import math

import numpy as np
from hypothesis import given, settings, strategies as st

from rftbench import diagnostics as dg
from rftbench.formulations import FORMULATIONS
from rftbench.formulations.method_a import MethodA
from rftbench.model import Forcing, Harmonic, Poly, Shape, straight

FORMS = list(FORMULATIONS.values())
N, T = 12, 0.02
c8 = st.floats(-8.0, 8.0, allow_nan=False)
cubic = st.lists(c8, min_size=4, max_size=4).map(lambda c: Poly(tuple(c)))
forcings = st.builds(lambda A, B, w: Forcing((Harmonic(1, A, B),), w, "random"),
                     cubic, cubic, st.floats(math.pi, 4 * math.pi))
shapes = st.builds(lambda c: Shape(Poly((c[0], c[1], c[2])), (0.0, 0.0), "random"),
                   st.lists(st.floats(-1.5, 1.5), min_size=3, max_size=3))


def _kw(cls):
    return {"rtol": 1e-10} if "rtol" in cls.step_modes else {"dt": T / 40}


def _solve(cls, f, shape, t0=0.0):
    tr = cls(N, None, f).solve(shape, (t0, t0 + T), t_eval=[t0, t0 + T], **_kw(cls))
    assert tr.success, tr.message
    return tr.X[-1]


def _tol(X):
    """Solver tolerance (rtol or Newton's 1e-10) times 100, relative to the size of X."""
    return 1e-8 * max(1.0, np.max(np.abs(X)))


@settings(max_examples=8)
@given(st.sampled_from(FORMS), forcings, shapes)
def test_mirror_image(cls, f, shape):
    X = _solve(cls, f, shape)
    mirrored = Shape(-1.0 * shape.theta, (shape.X0[0], -shape.X0[1]), "mirrored")
    Y = _solve(cls, f.scaled(-1.0), mirrored)
    assert np.max(np.abs(Y - X * [1.0, -1.0])) <= _tol(X), cls.name


@settings(max_examples=8)
@given(st.sampled_from(FORMS), forcings, shapes, st.floats(-math.pi, math.pi),
       st.tuples(st.floats(-2, 2), st.floats(-2, 2)))
def test_rigid_motion(cls, f, shape, angle, shift):
    X = _solve(cls, f, shape)
    Y = _solve(cls, f, dg.rigid_motion_shape(shape, angle, shift))
    assert np.max(np.abs(Y - dg.apply_rigid_motion(X, angle, shift))) <= _tol(Y), cls.name


@settings(max_examples=8)
@given(st.sampled_from(FORMS), forcings, shapes, st.floats(0.05, 1.0))
def test_time_shift(cls, f, shape, c):
    X = _solve(cls, f.time_shifted(c), shape)
    Y = _solve(cls, f, shape, t0=c)
    assert np.max(np.abs(Y - X)) <= _tol(X), cls.name


@settings(max_examples=6)
@given(forcings, shapes)
def test_reversal_method_a(f, shape):
    tr = MethodA(N, None, f).solve(shape, (0.0, T), t_eval=[0.0, T], rtol=1e-10)
    assert tr.success, tr.message
    X = tr.X[-1]
    end = tr.X[0][-1]          # the discrete end node (midpoint-rule chords), not X(1)
    rev = Shape(Poly((math.pi,)) + shape.theta.reflected(), tuple(end), "reversed")
    Y = _solve(MethodA, f.reflected().scaled(-1.0), rev)
    assert np.max(np.abs(Y[::-1] - X)) <= _tol(X)


@settings(max_examples=6)
@given(forcings)
def test_displacement_quadratic_in_amplitude(f):
    eps = 0.02
    D = []
    for e in (eps, eps / 2):
        tr = MethodA(N, None, f.scaled(e)).solve(straight(), (0.0, 0.2),
                                                    t_eval=[0.0, 0.2], rtol=1e-11)
        assert tr.success, tr.message
        D.append(tr.x0[-1, 0] - tr.x0[0, 0])
    # the O(eps^2) relative remainder: measured 7e-5..5.3e-4 at eps = 0.02 on six seeded
    # forcings of this strategy; asserted 3e-3 (zero forcing: no displacement at all)
    assert abs(D[0] / (4 * D[1]) - 1) <= 3e-3 or abs(D[0]) <= 1e-12, D
