"""Sharper tests of method (b) (eq. ``method_b``, Appendix ``app:num``), written against the
survivors of the seeded mutation sample (``reference/mutation/summary.md``).

Most of those survivors were already covered by ``test_method_b.py`` through its
module-scoped ``wave_runs`` fixture: mutmut 3 records which tests reach a mutated function in
one clean run and attributes a fixture's calls to the first test that builds it, so the other
tests that read the fixture are never run against the mutant.  The tests below therefore do
their own (small, ~0.1 s) solves.
"""
import math

import numpy as np

from rftbench.cases import get_case
from rftbench.formulations.method_b import MethodB, discrete_energy
from rftbench.model import semicircle


def _wave_run(n=16, steps=10, shape=None):
    """The Appendix wave forcing to t = 0.02 in ``steps`` steps, from ``shape`` (default the
    case's straight start)."""
    c = get_case("wave")
    m = MethodB(n, c.params, c.forcing)
    tr = m.solve(c.shape if shape is None else shape, (0.0, 0.02), dt=0.02 / steps, t_eval=np.linspace(0.0, 0.02, 3))
    assert tr.success, tr.message
    return m, tr


def test_theta_starts_at_the_first_segment_angle_of_a_curved_shape():
    r"""``theta`` at every output is the running sum of turning angles started at the angle of
    the *first* segment :math:`\mathbf X_1-\mathbf X_0` (eq. ``Qdisc``), from a
    semicircle (no two consecutive segments collinear)."""
    m, tr = _wave_run(shape=semicircle())
    X0 = tr.raw.X[0]
    turn = np.angle(complex(*(X0[2] - X0[1])) / complex(*(X0[1] - X0[0])))
    assert abs(turn) > 1e-3          # X_2 - X_0 would give an angle off by turn / 2
    for Xk, th in zip(tr.raw.X, tr.raw.theta):
        d = np.diff(Xk, axis=0)
        # the angle between theta_{i+1/2} and the segment direction (the start shape's
        # chords are shorter than 1/N: compare directions, not unit vectors)
        off = np.angle(np.exp(1j * th) / (d[:, 0] + 1j * d[:, 1]))
        np.testing.assert_allclose(off, 0.0, atol=1e-12)


def test_newton_counters_count_one_iteration_per_factorisation():
    """Full Newton: one residual, one Jacobian and one banded LU per iteration, counted once
    each (``WorkCounters``)."""
    _, tr = _wave_run()
    k = tr.counters
    assert k.steps == 10
    assert k.newton_iterations == k.jac_evals == k.lu_factorizations == k.rhs_evals
    assert k.steps <= k.newton_iterations <= 5 * k.steps


def test_tension_is_reported_at_the_segment_midpoints():
    r"""The tension lives at :math:`s_{i+1/2}=(i+1/2)/N` (``s_tension``), and the reported
    values are those of :func:`tension_from_tau_hat` with :math:`\kappa_0` taken there."""
    m, tr = _wave_run(n=8)
    np.testing.assert_allclose(m.s_mid, (np.arange(8) + 0.5) / 8, rtol=0, atol=0)
    np.testing.assert_allclose(tr.raw.s_tension, (np.arange(8) + 0.5) / 8, rtol=0, atol=0)


def test_discrete_energy_of_a_curved_shape():
    r""":math:`E_h=\frac{\Delta s}2\sum_{i=1}^{N-1}|\mathbf Q_i|^2` with the second
    difference :math:`\mathbf Q_i=(\mathbf X_{i+1}-2\mathbf X_i+\mathbf X_{i-1})/\Delta s^2`
    (eq. ``Qdisc``), written out as a loop; for an arc of curvature 2 it tends to
    :math:`\frac12\int_0^1 4\,ds = 2` (second order in :math:`\Delta s`)."""
    rng = np.random.default_rng(13)
    for n in (4, 9):
        X = rng.standard_normal((n + 1, 2))
        Q = [(X[i + 1] - 2 * X[i] + X[i - 1]) * n ** 2 for i in range(1, n)]
        ref = 0.5 / n * sum(float(q @ q) for q in Q)
        assert abs(discrete_energy(X) - ref) <= 1e-12 * ref
        # leading time axis
        np.testing.assert_allclose(discrete_energy(np.stack([X, 2 * X])), [ref, 4 * ref],
                                   rtol=1e-12)
    s = np.linspace(0.0, 1.0, 65)
    X = np.stack([np.sin(2 * s) / 2, (1 - np.cos(2 * s)) / 2], axis=1)    # curvature 2
    assert abs(discrete_energy(X) - 2.0 * 63 / 64) < 1e-3
    assert discrete_energy(np.stack([s, 0 * s], axis=1)) == 0.0


def test_step_matrix_is_the_first_newton_matrix_of_a_solve():
    r"""``step_matrix(shape, t, h)`` is the Newton matrix the solver factorises in its first
    iteration of a backward Euler step of size ``h`` from ``shape`` (zero start tension), for
    a step other than the default and other than :math:`\Delta s`."""
    c = get_case("wave")
    for h in (2e-3, 5e-4):
        m = MethodB(12, c.params, c.forcing, kernel="numpy")   # spies on the numpy path
        seen = []
        banded = m._banded

        def spy(z, ctx, _banded=banded, _m=m):
            if not seen:
                seen.append(_m.jacobian_sparse(z, ctx).toarray())
            return _banded(z, ctx)

        m._banded = spy
        tr = m.solve(c.shape, (0.0, h), dt=h, t_eval=[0.0, h])
        assert tr.success, tr.message
        J = MethodB(12, c.params, c.forcing).step_matrix(c.shape, 0.0, h)
        np.testing.assert_allclose(J, seen[0], rtol=1e-13, atol=1e-13 * np.abs(J).max())


def test_tension_updates_are_accepted_at_the_roundoff_floor():
    r"""Newton stops when the relative tension update is below
    :math:`\max(\text{newton\_tol}, \varepsilon N^3)` (the round-off floor of
    :math:`\hat\tau`, module notes): at N = 100 the floor is 2.2e-10 > newton_tol = 1e-10, so a
    planted update of 1.5e-10 (positions exact) ends the iteration at once, without a
    round-off acceptance."""
    c = get_case("wave")
    m = MethodB(100, c.params, c.forcing, kernel="numpy")     # plants into the numpy path
    X = c.shape.positions(m.s_nodes)
    ctx = m._context(1e-3, X, X, 1e-3 / m.h)
    dz = np.zeros(m.size)
    dz[2:3 * m.n:3] = 1.5e-10

    def planted(lo, up, ab, b, **kw):
        return ab, np.zeros(m.size, np.int32), dz.copy(), 0

    m._gbsv = planted
    z = m._newton(m._pack(X, np.zeros(m.n)), ctx, 1e-3)
    assert m.counters.newton_iterations == 1 and m.counters.roundoff_accepts == 0
    np.testing.assert_array_equal(z[2:3 * m.n:3], 1.5e-10)


def test_simplified_newton_falls_back_to_exact_newton_where_it_stalls():
    """Case 7, N = 100, dt = 1e-3, the first step from straight: simplified Newton (the
    default of runs of >= LONG_RUN_STEPS steps, so of the full report's 50-unit runs) stalls
    at a scaled step 9.2e-9 after 25 iterations against newton_tol 1e-10 (this failed the
    report's 50-unit case-7 run); the step is redone by exact Newton, counted, and the
    solution is exact Newton's to the Newton tolerance."""
    from rftbench.formulations import FORMULATIONS

    c = get_case("7")
    te = np.array([0.0, 0.01])
    runs = {}
    for simplified in (True, False):
        F = FORMULATIONS["method_b_bdf2"](100, c.params, c.forcing,
                                          simplified_newton=simplified)
        tr = F.solve(c.shape, (0.0, 0.01), t_eval=te, dt=1e-3)
        assert tr.success, tr.message
        runs[simplified] = (tr, F.simplified_fallbacks)
    assert runs[True][1] == 1 and runs[False][1] == 0
    assert np.max(np.abs(runs[True][0].X - runs[False][0].X)) <= 1e-9
    # fewer factorisations than exact Newton even with the fallback step
    assert runs[True][0].counters.lu_factorizations < runs[False][0].counters.lu_factorizations
