r"""Sharper tests of :mod:`rftbench.formulations.penalty` (issue 13, mutation testing): what a
mutant of the penalty formulation changes and ``tests/unit/test_penalty.py`` did not notice.

Each test does its own small computation with an independent expected value: the ODE's
right-hand side against the gradient flow written out in node coordinates (the energy
:math:`E_h` of the module notes as a function of the nodes, its gradient by central
differences, the drag, and the rates of the segment coordinates), the nodes rebuilt from a
planted state against a loop over the segments, the empty partial result of a failed call,
the IDAS options the module notes document, and the integrator cache against fresh solves.
"""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from rftbench.cases import get_case
from rftbench.formulations import penalty as P
from rftbench.formulations.penalty import Penalty, discrete_energy
from rftbench.model import Params


def _nodes(th, ell, C):
    """Nodes of the chain with segments :math:`h\\ell_j\\mathbf e_t(\\theta_j)` whose
    drag-weighted centroid (weights h, h/2 at the ends) is ``C``: a loop over the segments."""
    n = th.size
    h = 1.0 / n
    X = np.zeros((n + 1, 2))
    for j in range(n):
        X[j + 1] = X[j] + h * ell[j] * np.array([np.cos(th[j]), np.sin(th[j])])
    w = np.full(n + 1, h)
    w[0] = w[-1] = 0.5 * h
    return X - (w @ X) + np.asarray(C), w


def _energy_of_nodes(X, k0, beta):
    r""":math:`E_h` as a function of the nodes: turning angles
    :math:`\phi_i=\angle(\mathbf D_{i-1},\mathbf D_i)` by atan2, stretches
    :math:`|\mathbf D_j|/h`."""
    n = X.shape[0] - 1
    h = 1.0 / n
    D = np.diff(X, axis=0)
    cross = D[:-1, 0] * D[1:, 1] - D[:-1, 1] * D[1:, 0]
    dot = np.sum(D[:-1] * D[1:], axis=1)
    kap = np.arctan2(cross, dot) / h
    ell = np.hypot(D[:, 0], D[:, 1]) / h
    return 0.5 * h * np.sum((kap - k0) ** 2) + 0.5 * beta * h * np.sum((ell - 1.0) ** 2)


def _rates_in_node_coordinates(x, n, beta, gamma, k0):
    r"""The gradient flow of the module notes from the nodes:
    :math:`\mathbf V_i=-w_i^{-1}(\mathbf I+\gamma\mathbf e_{t,i}\mathbf e_{t,i}^T)
    \partial E_h/\partial\mathbf X_i` (gradient by central differences), then
    :math:`\dot{\mathbf C}=\sum_iw_i\mathbf V_i`, :math:`\dot{\mathbf D}_j=\mathbf V_{j+1}-
    \mathbf V_j`, :math:`\dot\theta_j=\mathbf e_{n,j}\cdot\dot{\mathbf D}_j/(h\ell_j)`,
    :math:`\dot T_j=\beta\,\mathbf e_{t,j}\cdot\dot{\mathbf D}_j/h`."""
    h = 1.0 / n
    th, T = x[2::2], x[3::2]
    ell = 1.0 + T / beta
    X, w = _nodes(th, ell, x[:2])
    g = np.zeros_like(X)
    d = 1e-6
    for i in range(n + 1):
        for c in (0, 1):
            Xp, Xm = X.copy(), X.copy()
            Xp[i, c] += d
            Xm[i, c] -= d
            g[i, c] = (_energy_of_nodes(Xp, k0, beta) - _energy_of_nodes(Xm, k0, beta)) / (2 * d)
    tang = np.concatenate([X[1:2] - X[:1], X[2:] - X[:-2], X[-1:] - X[-2:-1]])
    et_node = tang / np.linalg.norm(tang, axis=1)[:, None]
    V = np.array([-(g[i] + gamma * et_node[i] * (et_node[i] @ g[i])) / w[i]
                  for i in range(n + 1)])
    et = np.stack([np.cos(th), np.sin(th)], axis=1)
    en = np.stack([-np.sin(th), np.cos(th)], axis=1)
    Dd = np.diff(V, axis=0)
    out = np.empty(2 + 2 * n)
    out[:2] = w @ V
    out[2::2] = np.sum(en * Dd, axis=1) / (h * ell)
    out[3::2] = beta * np.sum(et * Dd, axis=1) / h
    return out


def test_rhs_is_the_gradient_flow_of_the_discrete_energy_in_node_coordinates():
    r"""The CasADi ODE (segment coordinates :math:`\mathbf C,\theta_j,T_{j+1/2}`, gradient by
    reverse-mode AD) equals the gradient flow computed from the nodes (central differences of
    :math:`E_h(\mathbf X)`, step 1e-6) on a random stretched, bent state with a forcing that
    varies in s and t, gamma = 0.7, beta = 50 (N = 6): agreement to 1e-6 of the largest rate
    of each block (the difference quotient's error; measured <= 2.7e-10)."""
    n, beta, gamma, t = 6, 50.0, 0.7, 0.3
    c = get_case("wave")
    F = Penalty(n, Params(gamma=gamma), c.forcing, beta=beta)
    rng = np.random.default_rng(13)
    x = np.empty(2 + 2 * n)
    x[:2] = (0.3, -0.2)
    x[2::2] = np.cumsum(0.4 * rng.standard_normal(n))
    x[3::2] = 0.8 * rng.standard_normal(n)                      # stretches 1 +- 0.016
    f = np.asarray(F._build()["f"](x, t)).ravel()
    k0 = c.forcing.kappa0(np.arange(1, n) / n, t)
    ref = _rates_in_node_coordinates(x, n, beta, gamma, k0)
    # per block (centroid, angle, tension rates: largest 1.7, 5e3, 1.1e5 here), each against its
    # own largest entry
    for sl in (slice(0, 2), slice(2, None, 2), slice(3, None, 2)):
        scale = np.max(np.abs(ref[sl]))
        assert scale > 0.1 and np.max(np.abs(f[sl] - ref[sl])) <= 1e-6 * scale, \
            (sl, f[sl], ref[sl])


def test_discrete_energy_is_the_written_out_sum():
    r""":func:`discrete_energy` against :math:`E_h` summed term by term, with and without a
    preferred curvature, at stretches :math:`\ne1`."""
    th = np.array([0.1, 0.4, 0.2, -0.3])
    ell = np.array([1.01, 0.98, 1.0, 1.03])
    k0 = np.array([0.5, -1.0, 2.0])
    beta, n, h = 7.0, 4, 0.25
    bend = sum((n * (th[i + 1] - th[i]) - k0[i]) ** 2 for i in range(3))
    stretch = sum((e - 1.0) ** 2 for e in ell)
    assert discrete_energy(th, ell, beta, k0) == pytest.approx(
        0.5 * h * bend + 0.5 * beta * h * stretch, rel=1e-14)
    bend0 = sum((n * (th[i + 1] - th[i])) ** 2 for i in range(3))
    assert discrete_energy(th, ell, beta) == pytest.approx(
        0.5 * h * bend0 + 0.5 * beta * h * stretch, rel=1e-14)


def test_nodes_rebuilt_from_a_planted_stretched_state():
    r"""``_raw`` of a planted state (centroid, angles, tensions at beta = 20): the nodes are
    the chain :math:`\mathbf D_j=h(1+T_j/\beta)\mathbf e_t(\theta_j)` with the planted
    drag-weighted centroid; curvatures :math:`N(\theta_{j+1}-\theta_j)` at the interior
    nodes; tensions at the midpoints."""
    n, beta = 5, 20.0
    F = Penalty(n, beta=beta)
    th = np.array([0.2, 0.5, 0.1, -0.4, 0.3])
    T = np.array([0.3, -0.5, 0.2, 0.0, 0.9])
    C = np.array([1.5, -0.7])
    x = np.concatenate([C, np.stack([th, T], axis=1).ravel()])
    raw = F._raw(np.array([0.0, 0.1]), [np.stack([x, x + 0.0], axis=1)])
    X, _ = _nodes(th, 1.0 + T / beta, C)
    assert raw.X.shape == (2, n + 1, 2)
    np.testing.assert_allclose(raw.X[1], X, rtol=0, atol=1e-14)
    np.testing.assert_allclose(raw.kappa[0], [n * (th[i + 1] - th[i]) for i in range(n - 1)],
                               rtol=1e-14)
    np.testing.assert_array_equal(raw.t, [0.0, 0.1])
    np.testing.assert_allclose(raw.s_kappa, [0.2, 0.4, 0.6, 0.8], rtol=1e-15)
    np.testing.assert_array_equal(raw.theta[0], th)
    np.testing.assert_array_equal(raw.tension[1], T)
    np.testing.assert_allclose(raw.s_tension, [0.1, 0.3, 0.5, 0.7, 0.9], rtol=1e-15)


def test_initial_state_is_the_unstretched_chain_from_the_basepoint():
    r"""With ``t_eval = [t0]`` no step is taken: the output is the initial state, the chain of
    the midpoint tangents :math:`\theta(s_{j+1/2})` of unit-length segments from the shape's
    basepoint (here a shifted semicircle, t0 = 0.5 != 0), zero tensions."""
    from rftbench.model import semicircle

    n = 6
    shape = semicircle(X0=(0.4, -1.2))
    F = Penalty(n, beta=1e3)
    tr = F.solve(shape, (0.5, 1.0), t_eval=[0.5], rtol=1e-6)
    assert tr.success and tr.t.tolist() == [0.5]
    th = shape.theta((np.arange(n) + 0.5) / n)
    X = np.zeros((n + 1, 2))
    X[0] = (0.4, -1.2)
    for j in range(n):
        X[j + 1] = X[j] + np.array([np.cos(th[j]), np.sin(th[j])]) / n
    np.testing.assert_allclose(tr.X[0], X, rtol=0, atol=1e-14)
    np.testing.assert_array_equal(tr.raw.tension[0], np.zeros(n))
    x0 = F.initial_state(shape)
    w = np.full(n + 1, 1.0 / n)
    w[0] = w[-1] = 0.5 / n
    np.testing.assert_allclose(x0[:2], w @ X, rtol=0, atol=1e-14)


def test_failed_first_call_returns_an_empty_partial_result_of_the_right_shapes():
    """A failure before the first output (``t_eval`` does not start at ``t0``, a budget of 5
    IDAS steps): status -1, no samples, and the empty arrays have this formulation's shapes
    (N+1 nodes, N-1 interior curvatures, N angles and midpoint tensions)."""
    class Starved(Penalty):
        max_steps = 5

    n = 8
    c = get_case("wave")
    tr = Starved(n, c.params, c.forcing).solve(c.shape, (0.0, 0.17),
                                               t_eval=[0.1, 0.17], rtol=1e-9)
    assert tr.status == -1 and "IDAS failed" in tr.message
    raw = tr.raw
    assert raw.t.shape == (0,) and raw.X.shape == (0, n + 1, 2)
    assert raw.kappa.shape == (0, n - 1) and raw.theta.shape == (0, n)
    assert raw.tension.shape == (0, n)
    np.testing.assert_allclose(raw.s_kappa, np.arange(1, n) / n, rtol=1e-15)
    np.testing.assert_allclose(raw.s_tension, (np.arange(n) + 0.5) / n, rtol=1e-15)


def test_idas_options_are_the_documented_ones(monkeypatch):
    r"""The integrator the solve creates: IDAS with sparse QR, ``reltol`` rtol, absolute
    tolerances atol on the centroid and the angles and atol :math:`N^2` on the tensions
    (module notes, :data:`~rftbench.formulations.penalty.TENSION_ATOL_POWER` = 2), the Newton
    convergence coefficient and step budget of the class, no IDAS initial-condition
    calculation and :math:`\dot x(t_0)` the ODE's right-hand side at the start."""
    made = []                               # the arguments of every integrator created
    monkeypatch.setattr(ca, "integrator", lambda *a, real=ca.integrator: made.append(a) or real(*a))
    n, rtol, atol = 6, 1e-6, 3e-8
    c = get_case("wave")
    F = Penalty(n, c.params, c.forcing, beta=1e4)
    monkeypatch.setattr(P, "_BUILD_CACHE", {})   # a fresh build: its integrator is made here
    te = [0.0, 0.01, 0.02]
    tr = F.solve(c.shape, (0.0, 0.02), t_eval=te, rtol=rtol, atol=atol)
    assert tr.success
    (name, solver, dae, t0, grid, opts), = made
    # the name is the one CasADi's own error texts carry ("... for 'penalty' [IdasInterface]")
    assert name == "penalty" and solver == "idas" and t0 == 0.0 and grid == [0.01, 0.02]
    assert opts["linear_solver"] == "qr" and opts["reltol"] == rtol
    assert opts["abstolv"] == [atol, atol] + [atol, atol * n * n] * n
    assert opts["nonlin_conv_coeff"] == 1e-4 and opts["max_num_steps"] == 200000
    assert opts["calc_ic"] is False and "step0" not in opts
    x0 = F.initial_state(c.shape)
    np.testing.assert_allclose(opts["init_xdot"], np.asarray(F._build()["f"](x0, 0.0)).ravel(),
                               rtol=1e-15, atol=0)
    assert dae.n_in() == 5 and dae.size1_in(1) == 2 + 2 * n and dae.size1_in(2) == 0
    # default atol = rtol
    made.clear()
    assert F.solve(c.shape, (0.0, 0.02), t_eval=te, rtol=rtol).success
    assert made[0][5]["abstolv"][:3] == [rtol] * 3


def test_cached_integrators_are_keyed_by_their_grid(monkeypatch):
    """Two solves on one build with different output grids: the cached integrator of the
    first is not reused for the second (its grid is fixed at creation), so the second solve's
    end state equals that of a solve on a fresh cache, and differs from the first's."""
    n = 8
    c = get_case("wave")
    F = Penalty(n, c.params, c.forcing, beta=1e4)
    a = F.solve(c.shape, (0.0, 0.02), t_eval=[0.0, 0.01], rtol=1e-8)
    b = F.solve(c.shape, (0.0, 0.02), t_eval=[0.0, 0.02], rtol=1e-8)
    monkeypatch.setattr(P, "_BUILD_CACHE", {})
    fresh = Penalty(n, c.params, c.forcing, beta=1e4).solve(c.shape, (0.0, 0.02),
                                                           t_eval=[0.0, 0.02], rtol=1e-8)
    assert a.success and b.success and fresh.success
    np.testing.assert_array_equal(b.X[-1], fresh.X[-1])
    assert np.max(np.abs(b.X[-1] - a.X[-1])) > 1e-4


def test_a_soft_modulus_below_one_is_valid():
    """Any finite beta > 0 is a modulus (the inextensibility study runs soft springs): 0.5
    and 1e-3 are accepted as given."""
    assert Penalty(8, beta=0.5).beta == 0.5 and Penalty(8, beta=1e-3).beta == 1e-3


def test_an_idas_input_failure_is_a_status_naming_the_start_time():
    """rtol = 1e-300 passes the input checks (> 0, finite) but IDAS refuses it
    (``IDA_ILL_INPUT``, without an "At t =" line): a failed status whose message names the
    start of the call, t0 = 0.25, not a crash."""
    c = get_case("wave")
    tr = Penalty(8, c.params, c.forcing).solve(c.shape, (0.25, 0.3), t_eval=[0.25, 0.3],
                                               rtol=1e-300)
    assert tr.status == -1 and not tr.success
    assert tr.message.startswith("IDAS failed after t = 0.25:") and "IDA_ILL_INPUT" in tr.message
    assert tr.t.tolist() == [0.25]                       # the initial sample, nothing after it
