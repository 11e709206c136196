r"""Sharper tests of :mod:`rftbench.collocation.problem` (issue 13, mutation testing).

Closed forms on the Chebyshev space, no periodic solve: the state layout, the rest
relaxation rates against the continuum :math:`\lambda_k=\xi_k^4` (eq. ``eigenvals``), and the
mean angle and shape of a uniformly curved filament (an arc:
:math:`\theta=\theta_0+cs`, :math:`\mathbf X=(\sin\theta-\sin\theta_0,\ \cos\theta_0-\cos\theta)/c`).
"""
from __future__ import annotations

import math

import numpy as np

from rftbench.cases import get_case
from rftbench.collocation import PeriodicFilamentProblem
from rftbench.eigen import eigenvalues


def _problem(n=16):
    c = get_case("6")
    return PeriodicFilamentProblem(c.forcing, c.params, n)


def test_state_layout():
    """x = (interior curvature lags, theta_0, X_0): the rigid states are the last three."""
    p = _problem(12)
    m = p.n_kappa
    assert p.nx == m + 3 and p.nz == m == 11
    assert p.kbar_index.tolist() == list(range(m))
    assert p.rigid_index.tolist() == [p.nx - 3, p.nx - 2, p.nx - 1]


def test_rest_relaxation_rates_are_the_clamped_free_eigenvalues():
    r"""N = 16 resolves the first seven rates to 1e-2 (``optimize.resolved_modes``); the
    first three within 1e-6 relative of :math:`\xi_k^4` (measured 2e-12, 3e-9, 2e-7), the
    N - 1 = 15 rates ascending."""
    lam = _problem(16).relaxation_rates()
    assert lam.shape == (15,) and np.all(np.diff(lam) >= 0)
    ref = eigenvalues(3)
    assert np.max(np.abs(lam[:3] / ref - 1.0)) <= 1e-6, lam[:3] / ref - 1.0


def test_mean_angle_and_shape_of_an_arc():
    r"""No curvature lag, :math:`\kappa_0\equiv c` on every node, :math:`\theta_0=0.3`:
    :math:`\int_0^1\theta\,ds=\theta_0+c/2` (with and without the matrices the centroid
    velocity caches), and the shape is the arc (N = 16: the integrals are exact for the
    linear angle, the positions spectrally accurate)."""
    p = _problem(16)
    n1, m = p.space.n + 1, p.n_kappa
    c, th0 = 1.7, 0.3
    x = np.zeros((p.nx, 2))
    x[m] = th0
    P = np.zeros((p.np_, 2))
    P[:n1] = c
    assert np.allclose(p.mean_angle(x, P), th0 + c / 2, rtol=0, atol=1e-13)
    p.centroid_velocity(x, np.zeros((p.nz, 2)), P)           # caches the matrices it shares
    assert np.allclose(p.mean_angle(x, P), th0 + c / 2, rtol=0, atol=1e-13)
    sh = p.shape(np.zeros(m), th0, P[:, 0])
    s = np.asarray(p.space.s)
    th = th0 + c * s
    assert np.max(np.abs(sh["theta"] - th)) <= 1e-13
    X = np.stack([(np.sin(th) - math.sin(th0)) / c, (math.cos(th0) - np.cos(th)) / c], axis=1)
    assert np.max(np.abs(sh["X"] - X)) <= 1e-12


def test_mean_angle_with_a_curvature_lag_agrees_with_the_shape():
    r"""With a curvature lag (interior node values, zero at the ends as the free ends
    require) the mean angle is the Clenshaw-Curtis mean of the shape's tangent angle
    (``shape`` pads the lag with the end zeros itself; ``mean_angle`` maps it by the
    space's value matrix), fresh and with the centroid velocity's cached matrices."""
    p = _problem(16)
    n1, m = p.space.n + 1, p.n_kappa
    s = np.asarray(p.space.s)
    kb = np.sin(np.pi * s[1:-1]) ** 2 * (1 + s[1:-1])
    x = np.zeros((p.nx, 1))
    x[:m, 0], x[m, 0] = kb, -0.2
    P = np.zeros((p.np_, 1))
    P[:n1, 0] = 0.5 * np.cos(3 * s)
    ref = p.space.weights @ p.shape(kb, -0.2, P[:, 0])["theta"]
    assert abs(float(p.mean_angle(x, P)[0]) - ref) <= 1e-13
    p.centroid_velocity(x, np.zeros((p.nz, 1)), P)
    assert abs(float(p.mean_angle(x, P)[0]) - ref) <= 1e-13


def test_a_given_chebyshev_space_is_used_as_it_is():
    """A :class:`ChebyshevSpace` passed instead of N is the problem's space (not rebuilt)."""
    from rftbench.chebyshev import ChebyshevSpace

    c = get_case("6")
    sp = ChebyshevSpace(12)
    prob = PeriodicFilamentProblem(c.forcing, c.params, sp)
    assert prob.space is sp and prob.n_kappa == sp.n_unknowns == 11
    assert (prob.nx, prob.nz) == PeriodicFilamentProblem.state_sizes(12) == (14, 11)
