r"""Sharper tests of :mod:`rftbench.formulations.moreau` (issue 13, mutation testing): what a
mutant of the Moreau formulations changes and ``tests/unit/test_moreau.py`` did not notice.

``test_moreau.py`` checks the rates (the block system at :math:`\beta=0`) against a dense
assembly and the peer model, and the adaptive mode against ``method_a``; the fixed-step SBDF2
driver (``dt=``), whose implicit elastic part enters the block system only at
:math:`\beta\ne0`, and its output interpolation were only run, never compared.  Here: the
SBDF2 steps of a linearised problem against the BDF2 recurrence written out with the
Jacobian of the rates (a finite-difference Jacobian of :meth:`rates`, not of the step code),
and off-grid outputs against the linear interpolation of on-grid ones.  Also: the sampled
:math:`\kappa_0` of a two-harmonic forcing against the forcing itself, the output chain and
end curvatures against a loop, a time-shifted passive solve, the documented IDAS options and
``dense_rates``' refusal of an unknown row set.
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


def _two_harmonic_forcing():
    r""":math:`\kappa_0=(1+s)\cos\omega t-s^2\sin\omega t+(2-3s)\cos2\omega t
    -(0.5+s^3)\sin2\omega t` (s-dependent A and B in both harmonics)."""
    from rftbench.model import Forcing, Harmonic

    return Forcing((Harmonic(1, Poly((1.0, 1.0)), Poly((0.0, 0.0, 1.0))),
                    Harmonic(2, Poly((2.0, -3.0)), Poly((0.5, 0.0, 0.0, 1.0)))), 2 * math.pi)


@pytest.mark.parametrize("cls", VARIANTS, ids=IDS)
def test_kappa0_samples_at_the_joints_and_midpoints(cls):
    r""":math:`\kappa_0` at the joints :math:`s_j=j/N` and the midpoints
    :math:`s_{k-1/2}` from the profiles sampled once per solve equals the forcing's own
    :math:`\kappa_0(s,t)`, at several times in any order (the samples are reused), for a
    forcing of two harmonics whose cosine and sine profiles all vary in s."""
    n = 7
    fo = _two_harmonic_forcing()
    F = cls(n, Params(), fo)
    sj, sm = np.arange(n + 1) / n, (np.arange(n) + 0.5) / n
    for t in (0.3, 0.0, 0.71, 0.3):
        np.testing.assert_allclose(F._kappa0_at("joints", t), fo.kappa0(sj, t), rtol=0,
                                   atol=1e-14)
        np.testing.assert_allclose(F._kappa0_at("mid", t), fo.kappa0(sm, t), rtol=0, atol=1e-14)


@pytest.mark.parametrize("cls", VARIANTS, ids=IDS)
def test_outputs_are_the_chain_of_the_link_angles(cls):
    r"""The output of an adaptive solve (wave, N = 8): nodes
    :math:`\mathbf X_j=\mathbf X_0+h\sum_{k\le j}\mathbf e_t(\theta_k)` (a loop), curvatures
    :math:`N(\theta_{j+1}-\theta_j)` at the joints and the torque-free values
    :math:`\kappa_0(0,t)`, :math:`\kappa_0(1,t)` at the ends, at the requested times."""
    from rftbench.cases import get_case

    n = 8
    c = get_case("wave")
    te = [0.0, 0.004, 0.01]
    tr = cls(n, c.params, c.forcing).solve(c.shape, (0.0, 0.01), t_eval=te, rtol=1e-8)
    assert tr.success
    np.testing.assert_array_equal(tr.t, te)
    th = tr.raw.theta
    assert th.shape == (3, n) and tr.X.shape == (3, n + 1, 2)
    np.testing.assert_allclose(tr.raw.s_kappa, np.arange(n + 1) / n, rtol=0, atol=1e-15)
    for i, t in enumerate(te):
        X = [tr.X[i, 0]]
        for k in range(n):
            X.append(X[-1] + np.array([np.cos(th[i, k]), np.sin(th[i, k])]) / n)
        np.testing.assert_allclose(tr.X[i], np.array(X), rtol=0, atol=1e-14)
        kap = tr.raw.kappa[i]
        assert kap[0] == pytest.approx(c.forcing.kappa0(0.0, t), abs=1e-15)
        assert kap[-1] == pytest.approx(c.forcing.kappa0(1.0, t), abs=1e-15)
        np.testing.assert_allclose(kap[1:-1], n * np.diff(th[i]), rtol=1e-14, atol=1e-12)
    assert np.max(np.abs(th[-1] - th[0])) > 1e-3                        # the shape moved


@pytest.mark.parametrize("cls", VARIANTS, ids=IDS)
def test_adaptive_solve_is_invariant_under_a_time_shift_of_a_passive_problem(cls):
    r"""Passive (autonomous) semicircle, N = 8: a solve from t0 = 0.5 whose first output is
    after t0 gives the states of the solve from 0 at the shifted times, to the tolerance
    (rtol 1e-9, asserted to 1e-7; measured <= 7.4e-13 apart: the time offset changes only
    the last bits of IDAS' arithmetic)."""
    from rftbench.model import semicircle

    n = 8
    sh = semicircle()
    a = cls(n, Params(), zero_forcing()).solve(sh, (0.0, 0.01), t_eval=[0.002, 0.01], rtol=1e-9)
    b = cls(n, Params(), zero_forcing()).solve(sh, (0.5, 0.51), t_eval=[0.502, 0.51], rtol=1e-9)
    assert a.success and b.success
    np.testing.assert_array_equal(b.t, [0.502, 0.51])
    assert np.max(np.abs(a.X - b.X)) <= 1e-7 and np.max(np.abs(a.raw.theta - b.raw.theta)) <= 1e-7
    assert np.max(np.abs(a.X[1] - a.X[0])) > 1e-3


@pytest.mark.parametrize("cls", VARIANTS, ids=IDS)
def test_idas_options_are_the_documented_ones(cls, monkeypatch):
    r"""The integrator the adaptive solve creates (a spy on ``casadi.integrator``): IDAS named
    after the formulation, sparse QR, ``reltol`` rtol, absolute tolerances ``atol`` (default
    :attr:`atol_factor` rtol = 1e-3 rtol) on the N + 2 states and rtol :math:`N^2` on the
    6N + 2 algebraic unknowns (module notes), algebraic variables out of the error test, no
    initial-condition calculation, :math:`\dot x(t_0)` the rates of the consistent start in
    the state :math:`(\mathbf X_0,\theta_1,\theta_k-\theta_1)`."""
    import casadi as ca
    from rftbench.cases import get_case

    made = []
    monkeypatch.setattr(ca, "integrator", lambda *a, real=ca.integrator: made.append(a) or real(*a))
    n, rtol = 6, 1e-6
    c = get_case("wave")
    F = cls(n, c.params, c.forcing)
    F.max_steps = 12345
    for atol, expect in ((None, 1e-3 * rtol), (2e-8, 2e-8)):
        made.clear()
        tr = F.solve(c.shape, (0.0, 0.01), t_eval=[0.0, 0.005, 0.01], rtol=rtol, atol=atol)
        assert tr.success
        (name, solver, dae, t0, grid, opts), = made
        assert name == cls.name and solver == "idas" and t0 == 0.0 and grid == [0.005, 0.01]
        assert opts["abstolv"] == [expect] * (n + 2) + [rtol * n * n] * (6 * n + 2)
        assert opts["linear_solver"] == "qr" and opts["reltol"] == rtol
        assert opts["suppress_algebraic"] is True and opts["calc_ic"] is False
        assert opts["max_num_steps"] == 12345 and "step0" not in opts
    V0, om = F.rates(c.shape.theta((np.arange(n) + 0.5) / n), 0.0)
    np.testing.assert_allclose(opts["init_xdot"], np.concatenate([V0, om[:1], om[1:] - om[0]]),
                               rtol=0, atol=1e-12 * np.max(np.abs(om)))


def test_dense_rates_rejects_an_unknown_row_set():
    from rftbench._util import InputError
    from rftbench.formulations.moreau import dense_rates

    with pytest.raises(InputError, match="where must be 'joints' or 'midpoints', got 'ends'"):
        dense_rates(np.zeros(4), 0.0, zero_forcing(), 1.0, "ends")


@pytest.mark.parametrize("cls", VARIANTS, ids=IDS)
def test_failed_first_call_returns_an_empty_partial_result_of_the_right_shapes(cls):
    """An adaptive failure before the first output (``t_eval`` does not start at ``t0``, a
    budget of 5 IDAS steps): status -1, no samples, and the empty arrays have this
    formulation's shapes (N+1 nodes and joint curvatures, N link angles)."""
    from rftbench.cases import get_case

    n = 8
    c = get_case("wave")
    F = cls(n, c.params, c.forcing)
    F.max_steps = 5
    tr = F.solve(c.shape, (0.0, 0.01), t_eval=[0.005, 0.01], rtol=1e-9)
    assert tr.status == -1 and "IDAS failed" in tr.message
    raw = tr.raw
    assert raw.t.shape == (0,) and raw.X.shape == (0, n + 1, 2)
    assert raw.kappa.shape == (0, n + 1) and raw.theta.shape == (0, n)
    np.testing.assert_allclose(raw.s_kappa, np.arange(n + 1) / n, rtol=0, atol=1e-15)


@pytest.mark.parametrize("cls", VARIANTS, ids=IDS)
def test_an_output_near_a_step_at_a_late_time_is_interpolated(cls):
    r"""Fixed step h = 1e-3 from t0 = 1000: an output 1e-6 after a step (w = 1e-3) is the
    interpolation :math:`(1-w)y^n+wy^{n+1}`, not the step's value: an output matches a step
    only within 1e-9 of the step size, not of the time's magnitude."""
    from rftbench.cases import get_case

    c = get_case("wave")
    t0 = 1000.0
    grid = t0 + np.linspace(0.0, 0.004, 5)
    on = cls(8, c.params, c.forcing).solve(c.shape, (t0, grid[-1]), t_eval=grid, dt=1e-3)
    tq = grid[2] + 1e-6
    w = (tq - grid[2]) / (grid[3] - grid[2])
    off = cls(8, c.params, c.forcing).solve(c.shape, (t0, grid[-1]),
                                            t_eval=[t0, tq, grid[-1]], dt=1e-3)
    assert on.success and off.success and off.counters.steps == 4
    want = (1 - w) * on.raw.theta[2] + w * on.raw.theta[3]
    np.testing.assert_allclose(off.raw.theta[1], want, rtol=0, atol=1e-12)
    assert np.max(np.abs(want - on.raw.theta[2])) > 1e-7    # 7.2e-6, 2.0e-6 from the step value
