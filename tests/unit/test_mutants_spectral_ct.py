r"""Sharper tests of the spectral curvature-tension stepper (``spectral_ct``; eqs.
``theta_eqn``, ``T_eqn``, ``BCs``), written against the seeded mutation sample of
``reference/mutation/summary.md``.

``tests/unit/test_spectral_ct.py`` reaches the symbolic build and the IDAS integrators mostly
through its module-scoped fixture and through builds that mutmut 3's stats pass has already
cached in its parent process (every mutant's run is forked from it and inherits
``_BUILD_CACHE``, whose builds hold the integrators).  The tests below do their own small
solves (N <= 24, t = 0.01) on a fresh build cache, against independent values: ``method_a``
Richardson-extrapolated in N, a difference-quotient Jacobian, the failure path.
"""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from rftbench import diagnostics as dg
from rftbench.cases import get_case
from rftbench.formulations import spectral_ct as sct
from rftbench.formulations.base import SolverFailure
from rftbench.formulations.method_a import MethodA
from rftbench.formulations.spectral_ct import SpectralCT
from rftbench.model import Forcing, Harmonic, Poly, Shape

T = 0.01
#: a straight start tilted by 0.4 rad with its base point off the origin: theta_0 and X_0 of
#: the state are not zero
TILTED = Shape(Poly((0.4,)), (0.3, -0.2), "tilted")


@pytest.fixture(autouse=True)
def fresh_builds(monkeypatch):
    """Each test builds its own DAE and integrators (see the module docstring)."""
    monkeypatch.setattr(sct, "_BUILD_CACHE", {})


def _quarter_nodes(tr, n):
    """Node positions at s = 0, 1/4, .., 1 at the last output, flattened."""
    assert tr.success, tr.message
    return tr.X[-1][:: n // 4].ravel()


def test_wave_run_agrees_with_method_a_richardson_limit():
    r"""The wave forcing from a tilted, shifted straight start to t = 0.01: node positions at
    s = 0, 1/4, .., 1 of ``spectral_ct`` (N = 20, rtol = 1e-11) against ``method_a``
    Richardson-extrapolated from N = 64, 128 (declared order 2, rtol = 1e-11) agree within 3x
    the sum of the two error estimates (the extrapolation's change from N = 32, 64 and
    ``spectral_ct``'s change N = 16 -> 20; measured 6e-9 against 8.6e-8 + 1e-7); a repeated
    solve (the cached integrator) repeats it bitwise."""
    c = get_case("wave")
    ma = {n: _quarter_nodes(MethodA(n, c.params, c.forcing).solve(
        TILTED, (0.0, T), t_eval=[0.0, T], rtol=1e-11, atol=1e-11), n) for n in (32, 64, 128)}
    rich = dg.richardson(ma[64], ma[128], 2.0)
    est = np.max(np.abs(rich - dg.richardson(ma[32], ma[64], 2.0)))
    sp = {n: _quarter_nodes(SpectralCT(n, c.params, c.forcing).solve(
        TILTED, (0.0, T), t_eval=[0.0, T], rtol=1e-11), n) for n in (16, 20)}
    own = np.max(np.abs(sp[20] - sp[16]))
    diff = np.max(np.abs(sp[20] - rich))
    assert diff <= 3 * (est + own), (diff, est, own)
    assert est + own <= 1e-6, (est, own)
    assert np.max(np.abs(sp[20] - _quarter_nodes(
        SpectralCT(20, c.params, c.forcing).solve(TILTED, (0.0, T), t_eval=[0.0, T],
                                                  rtol=1e-11), 20))) == 0.0   # reproducible


def test_step_matrix_is_the_bdf1_jacobian_of_the_dae():
    r"""``step_matrix`` (through the ``_idas_start`` hook) at the consistent start of a curved
    shape: :math:`\begin{pmatrix}h^{-1}I-f_x&-f_z\\ g_x&g_z\end{pmatrix}` with :math:`f`,
    :math:`g` the DAE's ``ode`` and ``alg``, here checked against central difference
    quotients of the DAE function (relative step 1e-6): within 1e-8 of the largest entry
    (1.9e6 at N = 8), the quotients' truncation and round-off (measured 2.7e-10)."""
    c = get_case("wave")
    f = SpectralCT(8, c.params, c.forcing)
    shape = Shape(Poly((0.2, 1.0, -0.5)), (0.0, 0.0), "curved")
    h, t = 1e-3, 0.013
    J = f.step_matrix(shape, t=t, h=h)
    x = f._initial_x(shape, t)
    z = f.consistent_z(x, t)[0]
    dae = f._build()["dae"]

    def F(w):
        out = dae(x=w[:x.size], z=w[x.size:], t=t, p=ca.DM(0, 1), u=ca.DM(0, 1))
        return np.concatenate([np.asarray(out["ode"]).ravel(), np.asarray(out["alg"]).ravel()])

    w0 = np.concatenate([x, z])
    eps = 1e-6
    D = np.empty((w0.size, w0.size))
    for k in range(w0.size):
        e = np.zeros(w0.size)
        e[k] = eps * max(1.0, abs(w0[k]))
        D[:, k] = (F(w0 + e) - F(w0 - e)) / (2 * e[k])
    ref = np.vstack([-D[:x.size], D[x.size:]])
    ref[np.arange(x.size), np.arange(x.size)] += 1.0 / h
    assert J.shape == (w0.size, w0.size)
    np.testing.assert_allclose(J, ref, rtol=0, atol=1e-8 * np.max(np.abs(ref)))


def test_overflowing_start_is_a_failed_status_with_its_message():
    r"""A start whose tension system is not finite (a forcing amplitude of 1e200: its
    :math:`\kappa_0^2` overflows) is a failed status naming the consistent initialisation,
    not an exception."""
    huge = Forcing((Harmonic(1, Poly((1e200,)), Poly((0.0,))),), 2 * np.pi, "overflow")
    tr = SpectralCT(8, None, huge).solve(TILTED, (0.0, T), t_eval=[0.0, T], rtol=1e-8)
    assert not tr.success
    assert tr.message == "consistent initialisation failed (singular tension system)"
    with pytest.raises(SolverFailure, match=r"^consistent initialisation failed \(singular"):
        SpectralCT(8, None, huge).consistent_z(SpectralCT(8, None, huge)._initial_x(TILTED, 0.0),
                                                0.0)


def test_idas_starts_from_our_consistent_state():
    r"""IDAS' ``calc_ic`` is off (module notes: the consistent :math:`\bar\tau(t_0)`,
    :math:`\dot x(t_0)` come from our own solve): IDAS evaluates the residual exactly once per
    Newton iteration, with no consistent-initialisation evaluations of its own (measured equal
    on the wave, case 6 and semicircle forcings at N = 8, 16, 24; with ``calc_ic`` on, two
    more)."""
    c = get_case("wave")
    for n in (8, 12):
        tr = SpectralCT(n, c.params, c.forcing).solve(TILTED, (0.0, T), t_eval=[0.0, T],
                                                      rtol=1e-9)
        assert tr.success, tr.message
        k = tr.counters
        assert k.steps > 10 and k.rhs_evals == k.newton_iterations, k


def test_failure_before_the_first_output_is_an_empty_solution():
    r"""An IDAS failure (a step budget of 5) before the first output time (``t_eval`` without
    :math:`t_0`) is a failed status with an empty solution that keeps the output grid: the
    :math:`N+1` uniform nodes ``s_kappa`` and the array shapes."""
    c = get_case("wave")
    f = SpectralCT(12, c.params, c.forcing)
    f.max_steps = 5
    tr = f.solve(TILTED, (0.0, 0.05), t_eval=[0.025, 0.05], rtol=1e-8)
    assert tr.status == -1 and "IDAS" in tr.message
    assert tr.raw.t.shape == (0,) and tr.raw.X.shape == (0, 13, 2)
    assert tr.raw.kappa.shape == (0, 13)
    np.testing.assert_allclose(tr.raw.s_kappa, np.arange(13) / 12, rtol=0, atol=1e-15)


def test_initial_step_reaches_idas():
    r"""``dt`` given with ``rtol`` is IDAS' initial step (``step0``): the integrator reports
    it as the step it started with (``hinused``); the run agrees with the one IDAS starts by
    itself within 100 rtol (measured 7e-11 at rtol = 1e-9)."""
    c = get_case("wave")
    f = SpectralCT(12, c.params, c.forcing)
    h0, rtol = 3.7e-9, 1e-9
    tr = f.solve(TILTED, (0.0, T), t_eval=[0.0, T], rtol=rtol, dt=h0)
    assert tr.success, tr.message
    (F,) = [F for key, F in f._build()["integrators"].items() if key[5] == h0]
    assert F.stats()["hinused"] == pytest.approx(h0, rel=1e-12)
    auto = SpectralCT(12, c.params, c.forcing).solve(TILTED, (0.0, T), t_eval=[0.0, T],
                                                     rtol=rtol)
    assert auto.success, auto.message
    np.testing.assert_allclose(tr.X, auto.X, rtol=0, atol=100 * rtol)
