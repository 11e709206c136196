r"""Sharper tests of :mod:`rftbench.formulations.moreau` (issue 13, mutation testing): what a
mutant of the Moreau formulations changes and ``tests/unit/test_moreau.py`` did not notice.

``test_moreau.py`` checks the rates (the block system at :math:`\beta=0`) against a dense
assembly and the peer model, and the adaptive mode against ``method_a``; the fixed-step SBDF2
driver (``dt=``), whose implicit elastic part enters the block system only at
:math:`\beta\ne0`, and its output interpolation were only run, never compared.  Here: the
SBDF2 steps of a linearised problem against the BDF2 recurrence written out with the
Jacobian of the rates (a finite-difference Jacobian of :meth:`rates`, not of the step code),
and off-grid outputs against the linear interpolation of on-grid ones.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from rftbench.formulations.moreau import MoreauLinks, MoreauPrinted
from rftbench.model import Params, Poly, Shape, zero_forcing

VARIANTS = [MoreauPrinted, MoreauLinks]
IDS = [c.name for c in VARIANTS]

#: straight reference angle, perturbation amplitude of the linearised test
ANGLE, EPS = 0.3, 1e-6


def _rates_jacobian(F, n):
    r"""Jacobian of :math:`(\dot{\mathbf X}_0,\dot\theta)` with respect to :math:`\theta` at
    the straight fibre :math:`\theta\equiv` ``ANGLE`` (an equilibrium for
    :math:`\kappa_0=0`), by central differences of :meth:`rates` (step 1e-6)."""
    th0, e = np.full(n, ANGLE), 1e-6
    J = np.empty((n + 2, n))
    for i in range(n):
        d = np.zeros(n)
        d[i] = e
        up, dn = F.rates(th0 + d, 0.0), F.rates(th0 - d, 0.0)
        J[:, i] = (np.concatenate(up) - np.concatenate(dn)) / (2 * e)
    return J


@pytest.mark.parametrize("cls", VARIANTS, ids=IDS)
def test_fixed_step_sbdf2_is_the_bdf2_recurrence_of_the_linearised_system(cls):
    r"""A perturbation :math:`\theta=0.3+\varepsilon\,p(s)` (:math:`\varepsilon` = 1e-6) of a
    straight passive fibre evolves linearly, :math:`\dot y=J\,\delta\theta` to
    :math:`O(\varepsilon^2)`, and the geometry :math:`A(\theta^*)` is that of the straight
    fibre to :math:`O(\varepsilon)`: the SBDF2 steps (``dt=``, N = 8, h = 2e-4, stiff:
    :math:`h\,|\lambda_{\max}|\approx` 25 (``moreau``), 36 (``moreau_links``)) must then be
    the linear recurrence

    .. math:: \delta^1=(I-hJ_\theta)^{-1}\delta^0,\qquad
              (3I-2hJ_\theta)\,\delta^{n+1}=4\delta^n-\delta^{n-1},

    backward Euler first, and the basepoint :math:`\mathbf X_0^1=\mathbf X_0^0+hJ_V\delta^1`,
    :math:`3\mathbf X_0^{n+1}=4\mathbf X_0^n-\mathbf X_0^{n-1}+2hJ_V\delta^{n+1}`.  Agreement
    to 1e-6 of :math:`\max|\delta|` for the angles (the :math:`O(\varepsilon)` nonlinear
    part and the difference quotient; measured 7.5e-10, 7.0e-10) and to 1e-4 of the basepoint's
    displacement (measured 2.5e-7)."""
    n, h, steps = 8, 2e-4, 10
    F = cls(n, Params(gamma=1.0), zero_forcing(2 * math.pi))
    shape = Shape(Poly((ANGLE, EPS, 3 * EPS, -5 * EPS)), (0.2, -0.1))
    J = _rates_jacobian(F, n)
    JV, Jt = J[:2], J[2:]
    s = (np.arange(n) + 0.5) / n
    d = [EPS * (s + 3 * s ** 2 - 5 * s ** 3)]
    X = [np.array([0.2, -0.1])]
    d.append(np.linalg.solve(np.eye(n) - h * Jt, d[0]))
    X.append(X[0] + h * JV @ d[1])
    for _ in range(steps - 1):
        d.append(np.linalg.solve(3 * np.eye(n) - 2 * h * Jt, 4 * d[-1] - d[-2]))
        X.append((4 * X[-1] - X[-2] + 2 * h * JV @ d[-1]) / 3)
    te = h * np.arange(steps + 1)
    tr = F.solve(shape, (0.0, te[-1]), t_eval=te, dt=h)
    assert tr.success and tr.counters.steps == steps
    scale = np.max(np.abs(d[0]))
    got = tr.raw.theta - ANGLE
    assert np.max(np.abs(got - np.array(d))) <= 1e-6 * scale, np.abs(got - np.array(d)) / scale
    moved = np.max(np.abs(np.array(X) - X[0]))                  # 3.5e-8, 4.1e-8
    assert moved > 1e-9
    np.testing.assert_allclose(tr.X[:, 0], np.array(X), rtol=0, atol=1e-4 * moved)
    # the stiff recurrence moves the perturbation by O(1) of itself over these steps
    assert np.max(np.abs(got[-1] - got[0])) > 0.1 * scale


@pytest.mark.parametrize("cls", VARIANTS, ids=IDS)
def test_off_grid_outputs_are_linear_interpolations_of_the_steps(cls):
    r"""Fixed step h = 1e-3 on [0, 0.004]: outputs at t = 0.0013 and 0.0035 (off the step grid)
    are :math:`(1-w)y^n+wy^{n+1}` of the on-grid outputs of the same steps (a run with
    ``t_eval`` on the grid), for the state :math:`y=(\mathbf X_0,\theta)` (the other nodes
    are rebuilt from the interpolated angles); on-grid outputs are the steps."""
    from rftbench.cases import get_case

    c = get_case("wave")
    grid = np.linspace(0.0, 0.004, 5)
    on = cls(8, c.params, c.forcing).solve(c.shape, (0.0, 0.004), t_eval=grid, dt=1e-3)
    off = cls(8, c.params, c.forcing).solve(c.shape, (0.0, 0.004),
                                            t_eval=[0.0, 0.0013, 0.003, 0.0035], dt=1e-3)
    assert on.success and off.success and on.counters.steps == off.counters.steps == 4
    np.testing.assert_array_equal(off.t, [0.0, 0.0013, 0.003, 0.0035])
    for a, b in ((on.X[:, 0], off.X[:, 0]), (on.raw.theta, off.raw.theta)):
        np.testing.assert_allclose(b[0], a[0], rtol=0, atol=1e-15)
        np.testing.assert_allclose(b[1], 0.7 * a[1] + 0.3 * a[2], rtol=0, atol=1e-14)
        np.testing.assert_allclose(b[2], a[3], rtol=0, atol=1e-14)
        np.testing.assert_allclose(b[3], 0.5 * a[3] + 0.5 * a[4], rtol=0, atol=1e-14)
    assert np.max(np.abs(on.X[2, 0] - on.X[1, 0])) > 1e-6    # the interpolation is visible
