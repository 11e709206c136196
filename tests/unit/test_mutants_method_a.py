r"""Sharper tests of method (a) (``rftbench.formulations.method_a``; eqs. ``Xparam``,
``ourform``, ``ourform2``, ``BCs0``), written against the seeded mutation sample of
``reference/mutation/summary.md``.

The pre-existing selection of ``tests/mutation/mutation.py`` ran method (a) only on its
adaptive path (IDAS, ``rtol=``).  These tests do their own small runs (N = 8, one ladder
N = 8..64; t <= 0.02; 4-10 s wall for the file on the shared 2-core machine) of what it never
reached: the fixed-step BDF2 path
(``_step_functions``, ``_newton``, ``_solve_fixed``, ``_interpolate``) for both variants, the
dense reference assembly :func:`dense_velocity_method_a`, the progress-bar chunks of the IDAS
driver, IDAS' initial step (``dt`` with ``rtol``), the start sample at ``t0`` and the columns
of the output (:meth:`_MethodABase._raw`), including the empty solution of a failed run.
Every expected value is independent of the code under test: a closed form, the other time
integrator (IDAS against BDF2), the dense assembly against the banded DAE, or the written-out
output formulas of the module docstring.
"""
from __future__ import annotations

import dataclasses
import io
import math

import numpy as np
import pytest

from rftbench.cases import get_case
from rftbench.formulations import method_a as ma
from rftbench.formulations.base import WorkCounters
from rftbench.formulations.method_a import MethodA, MethodAPrinted, dense_velocity_method_a
from rftbench.model import Forcing, Harmonic, Params, Poly, semicircle, straight

N, T = 8, 0.02
#: a forcing whose end values differ (kappa0(0, t) != kappa0(1, t)) and whose s-derivative is
#: not its value: kappa0 = A(s) cos(omega t) - B(s) sin(omega t)
FORCING = Forcing((Harmonic(1, Poly((1.0, -2.0, 3.0)), Poly((0.5, 1.5, -4.0))),),
                  2 * math.pi, "test_mutants_method_a")
PARAMS = Params(gamma=0.7)
VARIANTS = [MethodA, MethodAPrinted]


def _mid_theta(shape):
    """The initial segment angles each variant samples, :math:`\\theta_{\\rm in}(s_{j-1/2})`."""
    return shape.theta((np.arange(N) + 0.5) / N)


@pytest.fixture(autouse=True)
def fresh_builds(monkeypatch):
    """Each test builds its own DAEs, step functions and integrators: mutmut 3 forks every
    mutant from the process that ran the clean (stats) pass, so builds cached there
    (``_BUILD_CACHE``, filled by the original code) would hide a mutated build."""
    monkeypatch.setattr(ma, "_BUILD_CACHE", {})


class _Bar:
    """Stands in for the tqdm bar of :func:`method_a._progress_bar`: records its updates."""

    def __init__(self):
        self.n, self.updates, self.closed = 0.0, 0, False

    def update(self, d):
        self.n += d
        self.updates += 1

    def close(self):
        self.closed = True


# ---- fixed-step BDF2 ----------------------------------------------------------------------
@pytest.mark.parametrize("cls", VARIANTS, ids=lambda c: c.name)
def test_fixed_step_bdf2_is_second_order_against_idas(cls):
    r"""BDF2 (backward-Euler start) on the same semi-discrete DAE converges at its declared
    order 2 to the IDAS solution (rtol = 1e-12, an independent integrator): the curvature at
    t = 0.02 from a straight start, dt = T/20..T/160 (4 refinements), least-squares order
    within +-0.15 of ``time_order`` (measured 2.12 for method_a, local slopes 2.18, 2.11,
    2.06; 2.02 for method_a_printed), with one step per grid step (``counters.steps``)."""
    ref = cls(N, PARAMS, FORCING).solve(straight(), (0.0, T), t_eval=[0.0, T], rtol=1e-12,
                                        atol=1e-12)
    assert ref.success, ref.message
    dts, errs = [T / m for m in (20, 40, 80, 160)], []
    for m, dt in zip((20, 40, 80, 160), dts):
        tr = cls(N, PARAMS, FORCING).solve(straight(), (0.0, T), t_eval=[0.0, T], dt=dt)
        assert tr.success, tr.message
        assert tr.counters.steps == m
        assert tr.counters.newton_iterations >= m
        np.testing.assert_array_equal(tr.raw.t, [0.0, T])
        errs.append(np.max(np.abs(tr.raw.kappa[-1] - ref.raw.kappa[-1])))
    order = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    assert abs(order - cls.time_order) <= 0.15, (order, errs)


@pytest.mark.parametrize("cls", VARIANTS, ids=lambda c: c.name)
def test_fixed_step_outputs_on_and_off_the_step_grid(cls):
    r"""Output times on the step grid are the step values; an output inside the first step is
    the linear interpolant of the start and the first step, one inside a later step the
    quadratic through the last three step values (written out here, :math:`u=(t-t_n)/\Delta t`).
    The start sample is the initial shape itself."""
    dt = T / 10
    grid = np.linspace(0.0, T, 11)
    m = cls(N, PARAMS, FORCING)
    on = m.solve(semicircle(), (0.0, T), t_eval=grid, dt=dt / 4)     # 40 steps: grid hit
    assert on.success and on.counters.steps == 40
    m2 = cls(N, PARAMS, FORCING)
    fine = m2.solve(semicircle(), (0.0, T), t_eval=np.linspace(0.0, T, 41), dt=dt / 4)
    assert fine.success and fine.counters.steps == 40
    np.testing.assert_allclose(on.raw.theta, fine.raw.theta[::4], rtol=0, atol=1e-13)
    # the start sample is the initial shape (method_a_printed: theta_N is algebraic, set by
    # our_disc0 at t = 0, so only theta_1..theta_{N-1} are the shape's)
    k = N if cls is MethodA else N - 1
    np.testing.assert_array_equal(on.raw.theta[0][:k], _mid_theta(semicircle())[:k])
    y = fine.raw.theta                      # step values y_k at t_k = k dt/4
    off_t = [0.3 * dt / 4, 2.6 * dt / 4, T - 0.5 * dt / 4]
    off = cls(N, PARAMS, FORCING).solve(semicircle(), (0.0, T), t_eval=off_t, dt=dt / 4)
    assert off.success and off.counters.steps == 40
    u = 0.3 - 1.0                           # inside the first step: linear in (y_0, y_1)
    np.testing.assert_allclose(off.raw.theta[0], (1 + u) * y[1] - u * y[0], rtol=0,
                               atol=1e-12)
    for t, row in zip(off_t[1:], off.raw.theta[1:]):
        k = int(math.ceil(t / (dt / 4) - 1e-9))
        u = t / (dt / 4) - k
        quad = (0.5 * (u + 1) * (u + 2) * y[k] - u * (u + 2) * y[k - 1]
                + 0.5 * u * (u + 1) * y[k - 2])
        np.testing.assert_allclose(row, quad, rtol=0, atol=1e-12)


def test_interpolate_closed_forms():
    r""":func:`_interpolate` on polynomial data: exact for a quadratic through three step
    values, exact for a straight line with one step value behind (the first step), and the
    step value itself (a copy) at a grid time."""
    a, b, c = np.array([1.0, -2.0]), np.array([0.5, 3.0]), np.array([-4.0, 0.25])
    quad = lambda t: a + b * t + c * t * t               # noqa: E731
    line = lambda t: a + b * t                          # noqa: E731
    h, t_new = 0.1, 1.0
    for t in (0.905, 0.95, 0.999):
        np.testing.assert_allclose(ma._interpolate(t, t_new, h, quad(1.0), quad(0.9), quad(0.8)),
                                   quad(t), rtol=0, atol=1e-13)
        np.testing.assert_allclose(ma._interpolate(t, t_new, h, line(1.0), line(0.9), None),
                                   line(t), rtol=0, atol=1e-13)
    y_new = quad(1.0)
    got = ma._interpolate(1.0, t_new, h, y_new, quad(0.9), quad(0.8))
    np.testing.assert_array_equal(got, y_new)
    assert got is not y_new


def test_newton_refreshes_stale_factors_after_a_non_finite_step():
    r"""A kept factorisation that yields a non-finite Newton step is refactorised at the
    current iterate (``_newton``): the step converges, to the same solution as a Newton
    started without factors, the same factorisations and one iteration more."""
    m = MethodA(N, PARAMS, FORCING)
    b = m._step_functions()
    x = m._initial_x(semicircle())
    z, _ = m.consistent_z(x, 0.0)
    y, h = np.concatenate([x, z]), T / 40

    class Stale:
        def solve(self, rhs):
            return np.full_like(rhs, np.nan)

    fresh = m._newton(y, x, h, h, [None, None])
    k_fresh = dataclasses.replace(m.counters)
    m.counters = WorkCounters()
    lu = [Stale(), h]
    got = m._newton(y, x, h, h, lu)
    assert not isinstance(lu[0], Stale)
    # one wasted iteration on the stale factors, then the fresh run's iterations
    assert m.counters.lu_factorizations == k_fresh.lu_factorizations
    assert m.counters.newton_iterations == k_fresh.newton_iterations + 1
    np.testing.assert_allclose(got, fresh, rtol=0, atol=1e-10 * max(1.0, np.max(np.abs(fresh))))
    res = np.asarray(b["step_res"](got, x, h, h)).ravel()
    assert np.max(np.abs(res[:b["nx"]])) < 1e-12


@pytest.mark.parametrize("cls", VARIANTS, ids=lambda c: c.name)
def test_failed_fixed_step_run_is_a_status_with_an_empty_solution(cls):
    r"""A Newton that cannot converge (one iteration to a tolerance of 1e-300) is a failed
    status, not an exception; with no output reached, the solution is empty but keeps the
    curvature grid :math:`s_i=i/N` and the array shapes of the output."""
    m = cls(N, PARAMS, FORCING)
    m.newton_tol, m.max_newton = 1e-300, 1
    tr = m.solve(semicircle(), (0.0, T), t_eval=[T / 2, T], dt=T / 4)
    assert not tr.success and "Newton did not converge at t=0.005" in tr.message
    assert tr.raw.X.shape == (0, N + 1, 2) and tr.raw.kappa.shape == (0, N + 1)
    assert tr.raw.theta.shape == (0, N) and tr.raw.t.shape == (0,)
    np.testing.assert_allclose(tr.raw.s_kappa, np.arange(N + 1) / N, rtol=0, atol=1e-15)


def test_printed_scheme_converges_to_method_a_at_its_first_order():
    r"""``method_a_printed`` (eqs. ``our_disc0``-``our_disc2`` as printed, declared
    ``space_order = 1``) and the consistent second-order ``method_a`` discretise the same
    continuum problem, so their node positions differ by :math:`O(N^{-1})`: least-squares
    order of :math:`\max_i|\mathbf X^{\rm printed}_i-\mathbf X^{(a)}_i|` at t = 0.02 over
    N = 8..64 (the wave case from the semicircle, IDAS rtol = 1e-10) within +-0.15 of 1
    (measured 0.96; local slopes 0.85, 1.00, 1.02)."""
    c = get_case("wave")
    ns, diff = (8, 16, 32, 64), []
    for n in ns:
        a, p = (cls(n, c.params, c.forcing).solve(semicircle(), (0.0, T), t_eval=[0.0, T],
                                                   rtol=1e-10, atol=1e-10)
                for cls in (MethodA, MethodAPrinted))
        assert a.success and p.success, (a.message, p.message)
        diff.append(np.max(np.abs(p.X[-1] - a.X[-1])))
    order = -np.polyfit(np.log(ns), np.log(diff), 1)[0]
    assert abs(order - MethodAPrinted.space_order) <= 0.15, (order, diff)


# ---- output columns ---------------------------------------------------------------------
@pytest.mark.parametrize("mode", [{"rtol": 1e-8}, {"dt": T / 10}], ids=["rtol", "dt"])
@pytest.mark.parametrize("cls", VARIANTS, ids=lambda c: c.name)
def test_output_columns_are_the_documented_formulas(cls, mode):
    r"""The output of the module docstring, recomputed from ``theta``: nodes
    :math:`\mathbf X_i=\mathbf X_0+h\sum_{k\le i}\mathbf e_t(\theta_k)`, curvature
    :math:`N(\theta_{i+1}-\theta_i)` at the interior nodes and the imposed
    :math:`\kappa_0(0,t)`, :math:`\kappa_0(1,t)` (here different) at the two ends, at
    ``s_kappa`` :math:`=i/N`."""
    t_eval = np.linspace(0.0, T, 3)
    tr = cls(N, PARAMS, FORCING).solve(semicircle(X0=(0.3, -0.2)), (0.0, T), t_eval=t_eval,
                                       **mode)
    assert tr.success, tr.message
    raw = tr.raw
    np.testing.assert_allclose(raw.s_kappa, np.arange(N + 1) / N, rtol=0, atol=1e-15)
    for k, t in enumerate(t_eval):
        th = raw.theta[k]
        k0, k1 = FORCING.kappa0(0.0, t), FORCING.kappa0(1.0, t)
        assert abs(k0 - k1) > 0.5
        np.testing.assert_allclose(raw.kappa[k], np.r_[k0, N * np.diff(th), k1], rtol=0,
                                   atol=1e-12)
        e = np.c_[np.cos(th), np.sin(th)]
        np.testing.assert_allclose(raw.X[k][1:], raw.X[k][0] + np.cumsum(e, axis=0) / N,
                                   rtol=0, atol=1e-14)
    np.testing.assert_array_equal(raw.X[0][0], [0.3, -0.2])


# ---- dense reference assembly -------------------------------------------------------------
@pytest.mark.parametrize("t", [0.0, 0.013])
def test_dense_velocity_matches_the_banded_dae(t):
    r""":func:`dense_velocity_method_a` (the :math:`(N+2)^2` system with the cumulative sums
    written out) and the banded DAE's consistent start (node velocities and running
    integrals as algebraic unknowns, sparse solve) give the same rates
    :math:`(\dot x_0,\dot y_0,\dot\theta_1..\dot\theta_N)` on a curved shape
    (:math:`\cos\theta\sin\theta\ne0`, gamma = 0.7, :math:`(\kappa_0)_s\ne\kappa_0`)."""
    m = MethodA(N, PARAMS, FORCING)
    x = m._initial_x(semicircle())
    _, xdot = m.consistent_z(x, t)
    dense = dense_velocity_method_a(x[2:], t, FORCING, PARAMS.gamma)
    assert np.max(np.abs(xdot)) > 1.0
    np.testing.assert_allclose(dense, xdot, rtol=0, atol=1e-9 * np.max(np.abs(xdot)))


# ---- adaptive (IDAS) path -----------------------------------------------------------------
def test_progress_chunks_agree_with_one_call(monkeypatch):
    r"""With a progress bar (stderr a terminal) a run of >= 200 outputs is split into
    ``_progress_chunks`` IDAS calls, each restarted from the state reached: every output is
    returned, the bar reaches the end time and is closed, and the samples agree with the
    single call to the tolerance: nodes within 100 rtol, curvatures (N theta differences)
    within 1000 rtol (rtol = 1e-9; measured 3.6e-9 and 5.7e-8 apart)."""
    bar = _Bar()
    monkeypatch.setattr(ma, "_progress_bar", lambda total, enabled: bar if enabled else None)
    t_eval, rtol = np.linspace(0.0, T, 201), 1e-9
    one = MethodA(N, PARAMS, FORCING).solve(straight(), (0.0, T), t_eval=t_eval, rtol=rtol)
    made = []
    orig = MethodA._new_integrator
    monkeypatch.setattr(MethodA, "_new_integrator",
                        lambda self, *a: made.append(a[2]) or orig(self, *a))
    m = MethodA(N, PARAMS, FORCING)
    chunked = m.solve(straight(), (0.0, T), t_eval=t_eval, rtol=rtol, progress=True)
    assert one.success and chunked.success, chunked.message
    assert len(made) == MethodA._progress_chunks and sum(len(g) for g in made) == 200
    assert bar.closed and bar.updates == MethodA._progress_chunks
    assert bar.n == pytest.approx(T, rel=1e-12)
    np.testing.assert_array_equal(chunked.raw.t, t_eval)
    np.testing.assert_allclose(chunked.X, one.X, rtol=0, atol=100 * rtol)
    np.testing.assert_allclose(chunked.raw.kappa, one.raw.kappa, rtol=0, atol=1000 * rtol)


def test_fixed_step_progress_bar_reaches_the_end(monkeypatch):
    """The fixed-step driver updates the bar every ``nsteps // 100`` steps to the end time
    and closes it."""
    bar = _Bar()
    monkeypatch.setattr(ma, "_progress_bar", lambda total, enabled: bar if enabled else None)
    tr = MethodA(N, PARAMS, FORCING).solve(straight(), (0.0, T), t_eval=[0.0, T], dt=T / 200,
                                           progress=True)
    assert tr.success and tr.counters.steps == 200
    assert bar.closed and bar.updates == 100 and bar.n == pytest.approx(T, rel=1e-12)


def test_progress_bar_only_on_a_terminal(monkeypatch):
    """``_progress_bar``: None when not asked for or when stderr is not a terminal, else a
    tqdm bar over the time span."""
    monkeypatch.setattr(ma.sys, "stderr", io.StringIO())
    assert ma._progress_bar(1.0, True) is None

    class Tty(io.StringIO):
        def isatty(self):
            return True

    monkeypatch.setattr(ma.sys, "stderr", Tty())
    assert ma._progress_bar(1.0, False) is None
    bar = ma._progress_bar(0.5, True)
    assert bar is not None and bar.total == 0.5
    bar.close()


def test_output_at_t0_within_the_tie_is_the_initial_state():
    r"""An output time within :math:`10^{-14}\max(1,|t_0|)` of :math:`t_0` (here exactly at
    the bound) is the initial state itself, bitwise, and the run goes on to the later ones."""
    shape = semicircle()
    tr = MethodA(N, PARAMS, FORCING).solve(shape, (0.0, T), t_eval=[1e-14, T], rtol=1e-8)
    assert tr.success, tr.message
    np.testing.assert_array_equal(tr.raw.theta[0], _mid_theta(shape))
    assert np.max(np.abs(tr.raw.theta[1] - tr.raw.theta[0])) > 1e-3


def test_initial_step_reaches_idas():
    r"""``dt`` with ``rtol`` is IDAS' initial step (``step0``): the integrator reports it as
    the step it started with (``hinused``), and the run agrees with the one IDAS starts by
    itself within 100 rtol (measured 1.1e-9 at rtol = 1e-9)."""
    m = MethodA(N, PARAMS, FORCING)
    h0, rtol = 3.7e-7, 1e-9
    tr = m.solve(straight(), (0.0, T), t_eval=[0.0, T], rtol=rtol, dt=h0)
    assert tr.success, tr.message
    (F,) = [F for key, F in m._build()["integrators"].items() if key[5] == h0]
    assert F.stats()["hinused"] == pytest.approx(h0, rel=1e-12)
    auto = MethodA(N, PARAMS, FORCING).solve(straight(), (0.0, T), t_eval=[0.0, T], rtol=rtol)
    assert auto.success
    np.testing.assert_allclose(tr.X, auto.X, rtol=0, atol=100 * rtol)
