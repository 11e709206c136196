r"""General sharpness tests of :mod:`rftbench.collocation.problem` (issue 13, round 15).

Written against the weak categories of training samples (seeds 31-36; seeds 13-15 are the
lead's) and a statement-by-statement reading, not against single mutants: the constructor's
arguments reaching the problem (the default ``Params`` and N = 32, a given
:math:`\gamma\ne1`, the :math:`\omega` check's message), the
forcing data against the closed form of a polynomial second-harmonic forcing at
:math:`\omega=3\pi`, the modal basis of a second harmonic, the swimming integrands against
written-out Clenshaw--Curtis sums, the centroid velocity (eq. ``basepoint``) against an
adaptive quadrature (``scipy.integrate.quad``) of its formula on data the Chebyshev matrices
represent exactly, and the DAE's interfaces (keyword call, the MX expressions).  No periodic
solve; every test builds its own small problem (N = 8-16, < 0.3 s each).
"""
from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import quad

from rftbench._util import InputError
from rftbench.cases import get_case
from rftbench.collocation import PeriodicFilamentProblem
from rftbench.model import Eigenmode, Forcing, Harmonic, Params, eigenmode_forcing

OMEGA = 3 * math.pi


def _poly_forcing(m=2, omega=OMEGA):
    r"""Case 7's profiles :math:`A=a s^2`, :math:`B=b(s-1)^2` as harmonic ``m``:
    :math:`\kappa_0=a s^2\cos(m\omega t)-b(s-1)^2\sin(m\omega t)`; returns (forcing, a, b)."""
    h = get_case("7").forcing.harmonics[0]
    a, b = float(h.A(np.array([1.0]))[0]), float(h.B(np.array([0.0]))[0])
    return Forcing((Harmonic(m, h.A, h.B),), omega, "poly"), a, b


def test_constructor_arguments_reach_the_problem():
    r"""Without ``params`` the problem uses ``Params(omega=forcing.omega)`` (:math:`\gamma=1`);
    a given ``Params`` is used as it is (:math:`\gamma=0.7` reaches ``gamma`` and the swim
    integrand, which is proportional to it); a different :math:`\omega` is refused with its
    message; ``period`` is :math:`2\pi/\omega`; ``np_`` = 4(N+1); the default space is
    N = 32."""
    f, _, _ = _poly_forcing()
    p0 = PeriodicFilamentProblem(f, None, 8)
    assert p0.params == Params(omega=OMEGA) and p0.gamma == 1.0 and p0.params.omega == OMEGA
    assert PeriodicFilamentProblem(f, spatial=8).params == Params(omega=OMEGA)
    dflt = PeriodicFilamentProblem(f)                 # the documented default N = 32
    assert dflt.space.n == 32 and (dflt.nx, dflt.nz) == (34, 31)
    given = Params(gamma=0.7, omega=OMEGA)
    p1 = PeriodicFilamentProblem(f, given, 8)
    assert p1.params is given and p1.gamma == 0.7 and p1.forcing is f
    assert p1.period == pytest.approx(2 / 3, rel=1e-15) and p1.np_ == 36 == p1.forcing_data([0.1]).shape[0]
    kb = np.linspace(0.1, 0.9, p1.n_kappa)[:, None]
    P = p1.forcing_data([0.05])
    U0, U1 = p0.integrands(kb, P)["U"], p1.integrands(kb, P)["U"]
    assert abs(U0[0]) > 1e-3 and U1[0] == pytest.approx(0.7 * U0[0], rel=1e-14)
    bad = Params(gamma=0.7, omega=2 * math.pi)
    with pytest.raises(InputError) as ei:
        PeriodicFilamentProblem(f, bad, 8)
    assert str(ei.value) == f"params.omega={bad.omega} differs from forcing.omega={OMEGA}"
    PeriodicFilamentProblem(f, Params(omega=OMEGA * (1 + 1e-13)), 8)   # within 1e-12 relative


def test_forcing_data_is_the_closed_form_of_the_forcing():
    r"""Rows :math:`\kappa_0,(\kappa_0)_s,(\kappa_0)_{ss},\dot\kappa_0` on all N + 1 Lobatto
    nodes for :math:`\kappa_0=a s^2\cos2\omega t-b(s-1)^2\sin2\omega t`, written out; a scalar
    time gives one column; the ``forcing`` argument replaces the problem's own."""
    f, a, b = _poly_forcing()
    prob = PeriodicFilamentProblem(f, Params(omega=OMEGA), 8)
    s = np.asarray(prob.space.s)
    t = np.array([0.0, 0.11, 0.4])
    P = prob.forcing_data(t)
    assert P.shape == (4 * 9, 3)
    for i, ti in enumerate(t):
        c, sn, wm = math.cos(2 * OMEGA * ti), math.sin(2 * OMEGA * ti), 2 * OMEGA
        ref = np.concatenate([a * s ** 2 * c - b * (s - 1) ** 2 * sn,
                              2 * a * s * c - 2 * b * (s - 1) * sn,
                              2 * a * c - 2 * b * sn * np.ones_like(s),
                              -wm * (a * s ** 2 * sn + b * (s - 1) ** 2 * c)])
        assert np.allclose(P[:, i], ref, rtol=0, atol=1e-12 * np.max(np.abs(ref))), i
    assert np.array_equal(prob.forcing_data(0.11)[:, 0], P[:, 1])
    g, _, _ = _poly_forcing(m=1)
    assert np.allclose(prob.forcing_data(t, g)[:9, 1],
                       a * s ** 2 * math.cos(OMEGA * 0.11) - b * (s - 1) ** 2 * math.sin(OMEGA * 0.11),
                       rtol=0, atol=1e-12)


def test_forcing_basis_of_a_second_harmonic():
    r"""``forcing_basis(profiles, m=2)`` at :math:`\omega=3\pi`: ``Pc(t) a - Ps(t) b`` is the
    forcing data of :math:`\sum_k(a_k\cos2\omega t-b_k\sin2\omega t)\psi_k` at several times
    (the pre-existing test covers m = 1 at :math:`\omega=2\pi` only)."""
    a = np.array([0.4, -0.3, 0.2])
    b = np.array([-0.1, 0.5, 0.25])
    f = eigenmode_forcing(np.vstack([np.zeros(3), a]), np.vstack([np.zeros(3), b]), omega=OMEGA)
    prob = PeriodicFilamentProblem(f, Params(omega=OMEGA), 10)
    Pc, Ps = prob.forcing_basis([Eigenmode(k) for k in (1, 2, 3)], m=2)
    for t in (0.0, 0.07, 0.31, 0.5):
        ref = prob.forcing_data([t])[:, 0]
        assert np.max(np.abs(Pc(t) @ a - Ps(t) @ b - ref)) <= 1e-12 * np.max(np.abs(ref)), t
    Pc1, _ = prob.forcing_basis([Eigenmode(1)])
    n1 = prob.space.n + 1
    assert np.allclose(Pc1(0.1)[:n1, 0], Eigenmode(1)(prob.space.s) * math.cos(OMEGA * 0.1),
                       rtol=0, atol=1e-13)


def test_integrands_are_the_written_out_interior_sums():
    r"""``integrands``: :math:`U=-\gamma\sum_i w_i(\kappa_0)_s\bar\kappa`,
    :math:`P=-\sum_i w_i\dot\kappa_0\bar\kappa` over the interior nodes (the lag vanishes at
    the ends), one value per column, at :math:`\gamma=0.7` (a loop over planted data)."""
    f, _, _ = _poly_forcing()
    prob = PeriodicFilamentProblem(f, Params(gamma=0.7, omega=OMEGA), 8)
    rng = np.random.default_rng(11)
    kb = rng.standard_normal((prob.n_kappa, 3))
    P = rng.standard_normal((prob.np_, 3))
    w, n1 = prob.space.weights, prob.space.n + 1
    out = prob.integrands(kb, P)
    for c in range(3):
        U = -0.7 * sum(w[i] * P[n1 + i, c] * kb[i - 1, c] for i in range(1, n1 - 1))
        Pw = -sum(w[i] * P[3 * n1 + i, c] * kb[i - 1, c] for i in range(1, n1 - 1))
        assert out["U"][c] == pytest.approx(U, rel=1e-13)
        assert out["power"][c] == pytest.approx(Pw, rel=1e-13)


def test_centroid_velocity_against_an_adaptive_quadrature_of_its_formula():
    r"""Eq. ``basepoint`` in the form of :meth:`centroid_velocity`,
    :math:`\mathbf V=-\gamma\int_0^1((\bar\kappa\bar\kappa_s-\bar\tau_s-\kappa_0\bar\kappa_s)
    \mathbf e_t+2\bar\kappa\kappa^2\mathbf e_n)ds`, on data the Chebyshev matrices represent
    exactly -- :math:`\bar\kappa=c_1s^2(1-s)^2`, :math:`\bar\tau=c_2s(1-s)`, a constant
    :math:`\kappa_0=c_3` -- with :math:`\theta=\theta_0+c_3s+\int_0^s\bar\kappa`, integrated by
    ``scipy.integrate.quad`` (two columns, :math:`\gamma=0.7`, N = 16: Clenshaw--Curtis on an
    entire integrand; measured 4.7e-14 absolute, :math:`|\mathbf V|` up to 0.28)."""
    f, _, _ = _poly_forcing()
    g = 0.7
    prob = PeriodicFilamentProblem(f, Params(gamma=g, omega=OMEGA), 16)
    si, n1, m = prob.space.s_interior, prob.space.n + 1, prob.n_kappa
    cols = [(1.3, 0.8, 0.6, 0.2), (-0.7, -1.1, 1.5, -0.9)]
    x = np.zeros((prob.nx, 2))
    z = np.zeros((prob.nz, 2))
    P = np.zeros((prob.np_, 2))
    refs = []
    for c, (c1, c2, c3, th0) in enumerate(cols):
        x[:m, c] = c1 * si ** 2 * (1 - si) ** 2
        x[m, c] = th0
        z[:, c] = c2 * si * (1 - si)
        P[:n1, c] = c3

        def parts(s, c1=c1, c2=c2, c3=c3, th0=th0):
            kb, kbs = c1 * s ** 2 * (1 - s) ** 2, c1 * (2 * s - 6 * s ** 2 + 4 * s ** 3)
            tbs = c2 * (1 - 2 * s)
            th = th0 + c3 * s + c1 * (s ** 3 / 3 - s ** 4 / 2 + s ** 5 / 5)
            A, B = kb * kbs - tbs - c3 * kbs, 2 * kb * (kb + c3) ** 2
            return A, B, th
        Vx = -g * quad(lambda s: parts(s)[0] * math.cos(parts(s)[2])
                       - parts(s)[1] * math.sin(parts(s)[2]), 0, 1, epsabs=1e-14, epsrel=1e-14)[0]
        Vy = -g * quad(lambda s: parts(s)[0] * math.sin(parts(s)[2])
                       + parts(s)[1] * math.cos(parts(s)[2]), 0, 1, epsabs=1e-14, epsrel=1e-14)[0]
        refs.append((Vx, Vy))
    V = prob.centroid_velocity(x, z, P)
    assert V.shape == (2, 2)
    assert np.allclose(V, np.array(refs).T, rtol=0, atol=1e-12), (V, refs)


def test_dae_interfaces_and_the_mx_expressions():
    r"""``dae()`` is built once, called by its documented input names (``x``, ``z``,
    ``p``) with outputs ``ode``, ``alg`` of sizes nx, nz; ``residual_expressions`` with MX
    symbols gives the same numbers as the expanded SX function at a random point."""
    f, _, _ = _poly_forcing()
    prob = PeriodicFilamentProblem(f, Params(gamma=0.7, omega=OMEGA), 8)
    F = prob.dae()
    assert F is prob.dae()
    rng = np.random.default_rng(2)
    x, z = 0.3 * rng.standard_normal(prob.nx), 0.3 * rng.standard_normal(prob.nz)
    p = prob.forcing_data([0.2])[:, 0]
    out = F(x=x, z=z, p=p)
    assert sorted(out) == ["alg", "ode"]
    ode, alg = (np.asarray(out[k]).ravel() for k in ("ode", "alg"))
    assert ode.shape == (prob.nx,) and alg.shape == (prob.nz,)
    o2, a2 = (np.asarray(v).ravel() for v in F(x, z, p))
    assert np.array_equal(ode, o2) and np.array_equal(alg, a2)
    xs, zs, ps = ca.MX.sym("x", prob.nx), ca.MX.sym("z", prob.nz), ca.MX.sym("p", prob.np_)
    e_ode, e_alg = prob.residual_expressions(xs, zs, ps)
    G = ca.Function("mx", [xs, zs, ps], [e_ode, e_alg])
    o3, a3 = (np.asarray(v).ravel() for v in G(x, z, p))
    assert np.allclose(o3, ode, rtol=1e-12, atol=1e-12 * np.max(np.abs(ode)))
    assert np.allclose(a3, alg, rtol=1e-12, atol=1e-12 * np.max(np.abs(alg)))
