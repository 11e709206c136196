"""Method (b) (eq. ``method_b``, Appendix ``app:num``): Jacobian, constraint, banded Newton,
convergence orders in time and space, failure as status.

Order tests use successive differences ``|u_h - u_{h/2}|`` (no reference solution needed) and a
least-squares slope over >= 4 differences, asserted within +-0.15 of the declared order.

Time orders are measured on the Appendix travelling-wave case to ``t = 0.17`` through the
*shape* (curvature); see :func:`test_time_order`.
"""
import math

import numpy as np
import pytest

from rftbench.cases import get_case
from rftbench.formulations import FORMULATIONS, get_formulation
from rftbench import diagnostics as dg
from rftbench.formulations.method_b import (MethodB, MethodBBDF2, discrete_dissipation,
                                            discrete_energy, tension_from_tau_hat,
                                            turning_angle_curvature)

ORDER_WINDOW = 0.15
METHODS = ("method_b", "method_b_bdf2")


def _slope(h, err):
    """Least-squares slope of log(err) against log(h)."""
    return float(np.polyfit(np.log(h), np.log(err), 1)[0])


def _random_state(m, rng, amp=0.02):
    c = get_case("wave")
    X = c.shape.positions(m.s_nodes) + amp * rng.standard_normal((m.n + 1, 2))
    return X, rng.standard_normal(m.n)


# ------------------------------------------------------------------------------ registration
def test_registered_with_declared_properties():
    for name, tord in (("method_b", 1.0), ("method_b_bdf2", 2.0)):
        cls = FORMULATIONS[name]
        info = cls.info()
        assert info["time_order"] == tord
        assert info["space_order"] == 1.0
        assert info["step_modes"] == ["dt"]
        assert info["has_tension"] is True
        assert "method_b" in info["paper_ref"]


def test_constructor_validation():
    with pytest.raises(ValueError):
        MethodB(3)
    with pytest.raises(ValueError):
        MethodB(8, newton_tol=0.0)
    with pytest.raises(ValueError):
        MethodB(8, max_newton=0)


# ------------------------------------------------------------------------------ Jacobian
@pytest.mark.parametrize("n", [4, 5, 7])
@pytest.mark.parametrize("bend", [1.0, 0.0])
def test_jacobian_matches_finite_differences(n, bend):
    """Analytic banded Jacobian vs central differences (test-only, small N), at a random
    non-solution state, random frame and tension; ``bend=0`` is the consistent projection."""
    rng = np.random.default_rng(1234 + n)
    c = get_case("wave")
    m = MethodB(n, c.params, c.forcing)
    X, tau = _random_state(m, rng)
    Xstar, _ = _random_state(m, rng)
    ctx = m._context(0.13, Xstar, X + 1e-3, 0.37, bend=bend)
    z = m._pack(X, tau)
    J = m.jacobian_sparse(z, ctx).toarray()
    eps = 1e-6
    Jfd = np.empty_like(J)
    for k in range(z.size):
        e = np.zeros(z.size)
        e[k] = eps
        Jfd[:, k] = (m._residual(z + e, ctx) - m._residual(z - e, ctx)) / (2 * eps)
    # central differences: truncation ~eps^2 |R'''|, round-off ~1e-16 |R| / eps
    scale = np.abs(J).max()
    assert np.abs(J - Jfd).max() <= 1e-8 * scale


def test_jacobian_is_banded_and_band_storage_matches():
    """7 sub- and 7 super-diagonals for every N (interleaved layout), and the LAPACK ``gbsv``
    band array (kl extra rows of LU workspace, then ``ab[kl + ku + i - j, j] = J[i, j]``) holds
    exactly the sparse Jacobian: every entry, nothing else, and zero workspace rows."""
    rng = np.random.default_rng(7)
    for n in (4, 9, 40):
        m = MethodB(n)
        assert m.lu_band == (7, 7)
        X, tau = _random_state(m, rng)
        ctx = m._context(0.0, X, X, 0.1)
        z = m._pack(X, tau)
        J = m.jacobian_sparse(z, ctx).toarray()
        ii, jj = np.nonzero(J)
        assert (ii - jj).max() <= 7 and (jj - ii).max() <= 7
        lo, up = m.lu_band
        for _ in range(2):                      # the reused buffer is refilled, not accumulated
            ab = m._banded(z, ctx)
            assert ab.shape == (2 * lo + up + 1, 3 * n + 2)     # O(N) storage
            assert ab.flags.f_contiguous                        # gbsv works in place
            assert not ab[:lo].any()
            for i, j in zip(ii, jj):
                assert ab[lo + up + i - j, j] == J[i, j]
            assert np.count_nonzero(ab) == ii.size
            ab[:] = 1.0                         # what an in-place factorisation might leave


# ------------------------------------------------------------------------------ solves
@pytest.fixture(scope="module")
def wave_runs():
    c = get_case("wave")
    out = {}
    for name in METHODS:
        m = get_formulation(name)(32, c.params, c.forcing)
        out[name] = m.solve(c.shape, (0.0, 0.17), dt=0.17 / 50, t_eval=np.linspace(0, 0.17, 11))
    return out


@pytest.mark.parametrize("name", METHODS)
def test_inextensible_to_newton_tolerance(wave_runs, name):
    """|X_{i+1}-X_i|/ds = 1 at every output time, to the constraint error an X error of
    ``newton_tol`` could leave (2 newton_tol / ds); in practice round-off."""
    tr = wave_runs[name]
    assert tr.success, tr.message
    n = tr.n
    tol = MethodB(n).newton_tol
    for Xk in tr.X[1:]:
        seg = np.linalg.norm(np.diff(Xk, axis=0), axis=1) * n
        assert np.abs(seg - 1.0).max() <= 2 * tol * n


@pytest.mark.parametrize("name", METHODS)
def test_counters_show_one_banded_factorisation_per_newton_iteration(wave_runs, name):
    tr = wave_runs[name]
    k = tr.counters
    assert k.steps == 50
    assert k.rejected_steps == 0
    assert k.newton_iterations == k.jac_evals == k.lu_factorizations
    assert k.rhs_evals == k.newton_iterations
    # a budget: Newton from the extrapolated guess needs few iterations per step
    assert k.newton_iterations <= 5 * k.steps + 10


@pytest.mark.parametrize("name", METHODS)
def test_output_layout(wave_runs, name):
    tr = wave_runs[name]
    n, raw = tr.n, tr.raw
    assert raw.X.shape == (11, n + 1, 2)
    assert raw.kappa.shape == (11, n - 1)
    np.testing.assert_allclose(raw.s_kappa, np.arange(1, n) / n)
    assert raw.theta.shape == (11, n)
    assert raw.tension.shape == (11, n)
    np.testing.assert_allclose(raw.s_tension, (np.arange(n) + 0.5) / n)
    # kappa is the turning-angle curvature of X; theta its running sum (continuous)
    for k in range(11):
        np.testing.assert_allclose(raw.kappa[k], turning_angle_curvature(raw.X[k]), atol=1e-12)
        np.testing.assert_allclose(np.diff(raw.theta[k]) * n, raw.kappa[k], atol=1e-9)
        d = np.diff(raw.X[k], axis=0)
        np.testing.assert_allclose(np.cos(raw.theta[k]), d[:, 0] * n, atol=1e-12)
        np.testing.assert_allclose(np.sin(raw.theta[k]), d[:, 1] * n, atol=1e-12)


def test_theta_unwrapped_along_s_and_in_time():
    """theta starts at the shape's angle (3 pi, not its principal value), stays continuous in
    time, and is unwrapped along s when the fibre curls by more than 2 pi."""
    from rftbench.model import Forcing, Harmonic, Poly, straight

    # constant preferred curvature 3 pi (a slow harmonic, omega t << 1): the fibre curls up
    f = Forcing((Harmonic(1, Poly((3 * math.pi,)), Poly((0.0,))),), omega=1e-6)
    tr = MethodB(24, forcing=f).solve(straight(angle=3 * math.pi), (0.0, 0.05), dt=5e-4,
                                      t_eval=np.linspace(0, 0.05, 26))
    assert tr.success, tr.message
    th = tr.raw.theta
    np.testing.assert_allclose(th[0], 3 * math.pi, atol=1e-12)
    assert th[-1, -1] - th[-1, 0] > 2.2 * math.pi
    assert np.abs(np.diff(th, axis=0)).max() < math.pi
    assert np.abs(np.diff(th, axis=1)).max() < math.pi


def test_t_eval_off_grid_is_linear_interpolation():
    c = get_case("wave")
    m = MethodB(16, c.params, c.forcing)
    grid = m.solve(c.shape, (0.0, 0.02), dt=0.002, t_eval=np.linspace(0.0, 0.02, 11))
    off = MethodB(16, c.params, c.forcing).solve(c.shape, (0.0, 0.02), dt=0.002,
                                                 t_eval=[0.0, 0.005, 0.02])
    np.testing.assert_array_equal(off.t, [0.0, 0.005, 0.02])
    np.testing.assert_allclose(off.X[1], 0.5 * (grid.X[2] + grid.X[3]), rtol=0, atol=1e-14)
    np.testing.assert_allclose(off.X[2], grid.X[-1], rtol=0, atol=1e-14)
    np.testing.assert_allclose(off.raw.tension[1],
                               0.5 * (grid.raw.tension[2] + grid.raw.tension[3]), atol=1e-12)


def test_steps_land_on_uniform_t_eval():
    """A uniform, commensurate t_eval makes every output a step (dt_eff = D / ceil(D / dt));
    otherwise the grid is span / ceil(span / dt)."""
    from rftbench.formulations.base import step_grid

    assert step_grid(0.0, 10.0, np.linspace(0.0, 10.0, 501), 8e-3) == (1500, 10.0 / 1500)
    assert step_grid(0.0, 10.0, np.linspace(5.0, 10.0, 251), 4e-3) == (2500, 4e-3)
    assert step_grid(0.0, 1.0, np.array([0.0, 0.3, 1.0]), 0.1) == (10, 0.1)
    # outputs denser than dt do not shrink the step: interpolation instead
    assert step_grid(0.0, 0.17, np.linspace(0.0, 0.17, 201), 0.017) == (10, 0.017)
    c = get_case("wave")
    tr = MethodB(8, c.params, c.forcing).solve(c.shape, (0.0, 0.03), dt=0.002,
                                               t_eval=np.linspace(0.0, 0.03, 11))
    assert tr.counters.steps == 20          # D = 0.003 -> dt_eff = 0.0015


def test_tension_is_classical_tau():
    """tau = tau_hat - kappa0 kappa (module notes).  At the free ends tau = -kappa0^2 (eq.
    ``BCs0``): the end-midpoint tension converges to it at the first order of the boundary
    closure (BDF2 with dt = 0.17/160: dt -> dt/4 changes it by < 1e-3 here; the lagged frame
    in Q_1 gives the end tension an O(dt^2/ds) time error, so dt must shrink with ds)."""
    k = np.array([1.0, 2.0, 3.0])
    out = tension_from_tau_hat(np.zeros(4), k, np.ones(4), (0.5, 4.0))
    np.testing.assert_allclose(out, -np.array([0.75, 1.5, 2.5, 3.5]))
    c = get_case("wave")
    target = -c.forcing.kappa0(np.array([0.0, 1.0]), 0.17) ** 2
    ns = [32, 64, 128]
    err = []
    for n in ns:
        tr = MethodBBDF2(n, c.params, c.forcing).solve(c.shape, (0.0, 0.17), dt=0.17 / 160,
                                                       t_eval=[0.17])
        err.append(np.abs(tr.raw.tension[-1, [0, -1]] - target).max())
    assert err[-1] < 0.03
    assert abs(-_slope(ns, err) - MethodB.space_order) <= ORDER_WINDOW, err


def test_consistent_state_satisfies_algebraic_equations():
    """The projection of the semicircle (which violates kappa = kappa0 at the ends) satisfies
    |D_j| = ds and F_{1/2} = F_{N-1/2} = 0, and moves nodes by O(ds^2) only."""
    c = get_case("semicircle")
    for n in (16, 32):
        m = MethodBBDF2(n, c.params, c.forcing)
        X0 = c.shape.positions(m.s_nodes)
        X = m.consistent_state(X0, 0.0)
        seg = np.linalg.norm(np.diff(X, axis=0), axis=1) * n
        assert np.abs(seg - 1.0).max() < 1e-12
        # discrete torque-free condition: turning angle at nodes 1, N-1 equals ds kappa0 = 0
        phi = turning_angle_curvature(X) / n
        assert abs(phi[0]) < 1e-10 and abs(phi[-1]) < 1e-10
        assert np.abs(X - X0).max() < 2.0 * math.pi / n ** 2


def test_bdf2_starts_with_a_backward_euler_step():
    """Step 1 of method_b_bdf2 is the method_b step from the projected state."""
    c = get_case("wave")
    a = MethodBBDF2(12, c.params, c.forcing).solve(c.shape, (0.0, 0.01), dt=0.01,
                                                   t_eval=[0.0, 0.01])
    b = MethodB(12, c.params, c.forcing, consistent_start=True).solve(
        c.shape, (0.0, 0.01), dt=0.01, t_eval=[0.0, 0.01])
    np.testing.assert_array_equal(a.X, b.X)
    np.testing.assert_array_equal(a.raw.tension, b.raw.tension)


# ------------------------------------------------------------------------------ orders
@pytest.mark.parametrize("name", METHODS)
def test_time_order(name):
    """Declared time order on the Appendix wave case (N = 20, t = 0.17, 6 step sizes).

    The error measure is the curvature (the shape).  Positions are not used: the incompatible
    initial data (kappa_s != (kappa0)_s at the ends at t = 0) cause an initial layer whose
    dt-dependent, reduced-order error survives as a rigid-body offset that never decays
    (translations and rotations are neutral), while the shape forgets it at the rate
    lambda_1 ~ 500.  (The semicircle to t = 0.004 is still inside its layer, lambda_1 t ~ 2:
    BDF2 shows ~1.5 there.)
    """
    c = get_case("wave")
    cls = get_formulation(name)
    dts = 0.17 / (10 * 2 ** np.arange(6))
    kap = [cls(20, c.params, c.forcing).solve(c.shape, (0.0, 0.17), dt=dt,
                                              t_eval=[0.17]).raw.kappa[-1] for dt in dts]
    diffs = [np.abs(a - b).max() for a, b in zip(kap[:-1], kap[1:])]
    p = _slope(dts[:-1], diffs)
    assert abs(p - cls.time_order) <= ORDER_WINDOW, (p, diffs)


def test_space_order():
    """Declared (first) space order: semicircle relaxation to t = 0.004 (Appendix case), BDF2
    with dt = 2e-5 for every N (time error far below the space error), positions at the
    coarse nodes, N = 12 .. 192."""
    c = get_case("semicircle")
    ns = [12, 24, 48, 96, 192]
    X = {n: MethodBBDF2(n, c.params, c.forcing).solve(c.shape, (0.0, 0.004), dt=2e-5,
                                                      t_eval=[0.004]).X[-1] for n in ns}
    diffs = [np.linalg.norm(X[n] - X[2 * n][::2], axis=1).max() for n in ns[:-1]]
    p = -_slope(ns[:-1], diffs)
    assert abs(p - MethodB.space_order) <= ORDER_WINDOW, (p, diffs)


@pytest.mark.parametrize("name", METHODS)
def test_simplified_newton_reaches_the_same_solution(name):
    """``simplified_newton=True`` factorises once per step and reuses the factors: the same
    discrete equations and stopping rule, so the same solution to the Newton tolerance (a
    quasi-Newton iterate is not bitwise the exact-Newton one), with one LU per step and a
    bounded number of extra iterations."""
    c = get_case("wave")
    cls = get_formulation(name)
    kw = dict(dt=0.17 / 50, t_eval=np.linspace(0, 0.17, 11))
    a = cls(32, c.params, c.forcing).solve(c.shape, (0.0, 0.17), **kw)
    b = cls(32, c.params, c.forcing, simplified_newton=True).solve(c.shape, (0.0, 0.17), **kw)
    assert a.success and b.success, (a.message, b.message)
    tol = MethodB(32).newton_tol
    assert np.abs(a.X - b.X).max() <= tol
    np.testing.assert_allclose(b.raw.tension, a.raw.tension, rtol=0,
                               atol=10 * tol * np.abs(a.raw.tension).max())
    k = b.counters
    assert k.lu_factorizations == k.jac_evals == k.steps + (name == "method_b_bdf2")
    assert k.newton_iterations <= 2 * a.counters.newton_iterations


@pytest.mark.parametrize("name", METHODS)
def test_simplified_newton_is_the_default_of_long_runs_only(name, monkeypatch):
    """``simplified_newton=None`` (the default) chooses by the run's step count: exact Newton
    (a factorisation per iteration) below ``LONG_RUN_STEPS``, simplified (one per step) from
    it on; an explicit True/False overrides.  The threshold is lowered to 50 steps here."""
    import rftbench.formulations.method_b as mb

    monkeypatch.setattr(mb, "LONG_RUN_STEPS", 50)
    c = get_case("wave")
    cls = get_formulation(name)
    start = name == "method_b_bdf2"            # its consistent start: one more factorisation

    def counters(steps, **kw):
        f = cls(16, c.params, c.forcing, **kw)
        r = f.solve(c.shape, (0.0, 0.17), dt=0.17 / steps, t_eval=[0.0, 0.17])
        assert r.success, r.message
        return r.counters

    short, long_ = counters(49), counters(50)
    assert short.lu_factorizations == short.newton_iterations > short.steps
    assert long_.lu_factorizations == long_.steps + start < long_.newton_iterations
    forced = counters(49, simplified_newton=True)
    assert forced.lu_factorizations == forced.steps + start
    exact = counters(50, simplified_newton=False)
    assert exact.lu_factorizations == exact.newton_iterations


# ------------------------------------------------------------------------------ energy
@pytest.mark.parametrize("name", METHODS)
def test_discrete_energy_identity_and_end_half_cells(name):
    r"""Passive semicircle (kappa0 = 0), N = 32, on the report's window t in [0.001, 0.004].

    1. The scheme's own identity :math:`dE_h/dt + D_h = 0` (:func:`discrete_energy`,
       :func:`discrete_dissipation`; exact for the semi-discrete scheme) holds up to the time
       error: its residual decays at the declared time order (+-0.15) when dt halves.
    2. The shared diagnostic (:func:`rftbench.diagnostics.energy_identity_residual`, trapezoid
       over all nodes) differs from it by the end half-cells' dissipation
       :math:`\frac{\Delta s}2(q_0+q_N)`, which the printed scheme's algebraic end nodes do not
       dissipate: the diagnostic's residual is that share up to an O(ds^2) rest (measured 6 %
       at N = 32) and is >= 100 times the scheme's own residual.
    """
    c = get_case("semicircle")
    cls = get_formulation(name)
    n, win = 32, (0.001, 0.004)
    g = c.params.gamma / (1.0 + c.params.gamma)
    own = []
    for dt in (4e-6, 2e-6):
        tr = cls(n, c.params, c.forcing).solve(c.shape, (0.0, 0.004), dt=dt,
                                               t_eval=np.linspace(0.0, 0.004, 201))
        assert tr.success, tr.message
        late = tr.t >= win[0]
        V = dg.time_derivative(tr.X, tr.t)
        scale = dg.dissipation(tr)[late].max()
        rh = dg.time_derivative(discrete_energy(tr.X), tr.t) + discrete_dissipation(
            tr.X, V, c.params.gamma)
        own.append(np.abs(rh[late]).max() / scale)
        r = dg.energy_identity_residual(tr, scale_window=win)
        d = np.diff(tr.X, axis=1)
        et = d / np.linalg.norm(d, axis=2, keepdims=True)

        def q(v, e):
            return np.sum(v * v, axis=1) - g * np.sum(v * e, axis=1) ** 2

        ends = 0.5 / n * (q(V[:, 0], et[:, 0]) + q(V[:, -1], et[:, -1])) / scale
        rmax = np.abs(r[late]).max()
        assert np.abs(r - ends)[late].max() <= 0.1 * rmax, (rmax, np.abs(r - ends)[late].max())
        assert rmax >= 100 * own[-1], (rmax, own[-1])
    # Two halvings, not a fit over four: the residual is formed from the samples (spacing
    # 2e-5) by dg.time_derivative, whose own error enters below dt = 1e-6.  Measured local
    # slopes over dt = 8e-6 .. 5e-7 (t_end 0.004 / 0.002): method_b 0.74 1.00 1.00 1.00,
    # method_b_bdf2 1.48 1.98 1.91 1.67 (with spacing 5e-6: 1.17 1.48 2.00 -- the diagnostic,
    # not the scheme, sets the fit).  At dt = 4e-6 -> 2e-6: 1.00 and 1.98, asserted +-0.15.
    p = math.log2(own[0] / own[1])
    assert abs(p - cls.time_order) <= ORDER_WINDOW, own


# ------------------------------------------------------------------------------ failure
def test_absurd_step_is_a_failure_status_with_partial_results():
    """A single backward-Euler step of 50 time units from the semicircle: plain Newton from the
    semicircle diverges -> status -1 with a message, the t0 sample kept, no exception."""
    c = get_case("semicircle")
    tr = MethodB(16, c.params, c.forcing).solve(c.shape, (0.0, 100.0), dt=50.0,
                                                t_eval=[0.0, 50.0, 100.0])
    assert tr.status == -1 and not tr.success
    assert "Newton" in tr.message
    np.testing.assert_array_equal(tr.t, [0.0])
    np.testing.assert_allclose(tr.X[0], c.shape.positions(np.linspace(0, 1, 17)))


@pytest.mark.parametrize("name", METHODS)
def test_iteration_cap_is_a_failure_status(name):
    c = get_case("wave")
    m = get_formulation(name)(16, c.params, c.forcing, max_newton=1)
    tr = m.solve(c.shape, (0.0, 0.01), dt=0.001, t_eval=[0.0, 0.01])
    assert tr.status == -1
    assert "did not converge in 1 iterations" in tr.message
    assert tr.t.size <= 1


@pytest.mark.parametrize("kernel", ["numpy", "numba"])
def test_stalled_newton_accepted_only_at_the_roundoff_floor(kernel):
    """A stalled Newton solve (steps no longer decreasing) is accepted, and counted, only when
    its best step is within ROUNDOFF_BAND of the tolerances; otherwise it is a failure.  Case 6,
    N = 64: the position update stalls near 1e-16 (measured), so newton_tol = 1e-16 converges,
    3e-17 (band 3e-16) is accepted at the floor at every step, and 1e-18 fails at the first
    step -- by the iteration limit or by steps that grow, depending on the round-off of the
    machine (both seen, with the same code)."""
    c = get_case("6")

    def run(tol):
        m = MethodB(64, c.params, c.forcing, newton_tol=tol, kernel=kernel)
        tr = m.solve(c.shape, (0.0, 0.02), dt=1e-3, t_eval=[0.0, 0.01, 0.02])
        return tr, m.counters.roundoff_accepts

    tr, accepts = run(1e-16)
    assert tr.success and accepts == 0
    tr, accepts = run(3e-17)
    assert tr.success and accepts == 20                   # every one of the 20 steps
    tr, accepts = run(1e-18)
    assert tr.status == -1 and accepts == 0
    assert ("did not converge in 25 iterations at t=0.001" in tr.message
            or "Newton diverged at t=0.001 (step grew for 4 iterations" in tr.message), tr.message

def test_predictor_is_validated():
    for bad in (0, 7, 1.5, True, -1):
        with pytest.raises(ValueError, match="predictor"):
            MethodB(8, predictor=bad)


@pytest.mark.parametrize("order", [2, 3, 4, 5])
def test_predictor_extrapolates_polynomials_of_its_order_exactly(order):
    r"""``_predict`` of order p is the extrapolation
    :math:`\sum_{k=1}^{p+1}(-1)^{k+1}\binom{p+1}{k}z^{n-k}`: exact on a history that is a
    polynomial of degree p in the step index (and not on degree p + 1); the linear guess
    :math:`2z^{n-1}-z^{n-2}` comes with it; before three steps are solved only the linear
    guess (with :math:`z^0`), and at the first step :math:`z^0`."""
    m = MethodB(8, predictor=order)
    rng = np.random.default_rng(40 + order)
    coef = rng.standard_normal((order + 2, m.size))

    def poly(n, deg):
        return sum(coef[d] * float(n) ** d for d in range(deg + 1))

    nxt = order + 1                                  # predict z^{p+1} from z^0..z^p
    zs = [poly(k, order) for k in range(nxt)]
    guess, lin = m._predict(zs, nxt - 1 + 1)         # all p+1 states are solved steps
    scale = np.abs(poly(nxt, order)).max()
    assert np.abs(guess - poly(nxt, order)).max() <= 1e-12 * scale
    np.testing.assert_array_equal(lin, 2.0 * zs[-1] - zs[-2])
    zs = [poly(k, order + 1) for k in range(nxt)]
    guess, _ = m._predict(zs, nxt)
    assert np.abs(guess - poly(nxt, order + 1)).max() > 1e-6 * scale
    g2, l2 = m._predict(zs[:3], 2)                   # two steps solved: linear only
    assert l2 is None
    np.testing.assert_array_equal(g2, 2.0 * zs[2] - zs[1])
    g0, l0 = m._predict(zs[:1], 0)
    assert g0 is zs[0] and l0 is None


@pytest.mark.parametrize("name", METHODS)
def test_high_order_guess_saves_iterations_not_accuracy(name):
    """Case 6, N = 16, dt = 1e-3, 500 steps: the default guess (order 4) and the linear one
    (``predictor=1``) reach the same solution to the Newton tolerance, the default in less
    than half the Newton iterations (measured: 570 against 1510); through the straight
    start's initial layer the linear guess is used where it was the closer one (measured
    4 and 13 steps), and no solve needed the fallback."""
    c = get_case("6")
    kw = dict(t_eval=np.linspace(0.0, 0.5, 6), dt=1e-3)
    runs = {}
    for p in (1, 4):
        m = get_formulation(name)(16, c.params, c.forcing, predictor=p)
        tr = m.solve(c.shape, (0.0, 0.5), **kw)
        assert tr.success, tr.message
        runs[p] = (tr, m)
    (a, ma), (b, mb) = runs[1], runs[4]
    tol = ma.newton_tol
    assert np.abs(a.X - b.X).max() <= tol
    np.testing.assert_allclose(b.raw.tension, a.raw.tension, rtol=0,
                               atol=10 * tol * np.abs(a.raw.tension).max())
    assert b.counters.newton_iterations < 0.5 * a.counters.newton_iterations
    assert ma.linear_guesses == 0 < mb.linear_guesses < 0.05 * b.counters.steps
    assert mb.predictor_fallbacks == 0


def test_failed_solve_from_the_extrapolated_guess_is_redone_from_the_linear_one():
    """A guess from which Newton fails (here a non-finite one) is replaced by the linear
    guess: the step's solution is the one from the linear guess, and it is counted."""
    c = get_case("wave")
    m = MethodB(12, c.params, c.forcing)
    X = c.shape.positions(m.s_nodes)
    ctx = m._context(1e-3, X, X, 1e-3 / m.h)
    good = m._pack(X, np.zeros(m.n))
    bad = good.copy()
    bad[4] = np.nan
    ref = MethodB(12, c.params, c.forcing)._newton(good, ctx, 1e-3)
    z = m._newton(bad, ctx, 1e-3, good)
    np.testing.assert_array_equal(z, ref)
    assert m.predictor_fallbacks == 1
    from rftbench.formulations.base import SolverFailure

    with pytest.raises(SolverFailure, match="non-finite"):
        m._newton(bad, ctx, 1e-3)


def test_kappa0_at_the_nodes_is_the_forcings_to_the_bit():
    r"""The per-forcing profile table of ``_kappa0_nodes`` gives exactly
    ``Forcing.kappa0(s_nodes, t)``; a forcing of another class (here one overriding
    ``kappa0``) is asked itself."""
    from rftbench.model import Forcing

    c = get_case("8")                    # profiles that are sums of eigenfunctions
    m = MethodB(20, c.params, c.forcing)
    for t in (0.0, 0.123, 7.77, 49.999):
        np.testing.assert_array_equal(m._kappa0_nodes(t), c.forcing.kappa0(m.s_nodes, t))

    class Plus1(Forcing):
        def kappa0(self, s, t, deriv=0):
            return super().kappa0(s, t, deriv) + 1.0

    f = Plus1(c.forcing.harmonics, c.forcing.omega, "plus one")
    m.forcing = f
    np.testing.assert_array_equal(m._kappa0_nodes(0.3), c.forcing.kappa0(m.s_nodes, 0.3) + 1.0)
