r"""General sharpness tests of :mod:`rftbench.collocation.transcription` (issue 13, round 15).

Written against the weak *categories* found by training samples (seeds 31-36; seeds 13-15
are the lead's) and by reading the module statement by statement, not against single sampled
mutants: the assembled system
against a written-out residual, the assembled Jacobians against CasADi's AD of that residual,
the row equilibration against the dense row norms, the collocation tables against their
closed forms (Radau IIA / Gauss--Legendre Butcher tables, polynomial exactness), the guesses'
consistency (the rows they claim to satisfy), the storage layout with planted values, every
option of ``_get_solver`` reaching CasADi (spies on ``casadi.rootfinder``/``casadi.nlpsol``),
``solve``'s continuation and tolerance logic on a stand-in whose ``_solve_once`` is planted,
``_solve_once``'s status rules with planted solvers, and every input check's exact message.

Sizes are small (Chebyshev N = 8, K = 4 intervals: a build takes ~0.1 s, no test here runs a
real Newton or IPOPT solve), each test builds its own transcription (mutmut attributes a
shared fixture to its first test only).  Non-default :math:`\gamma=0.7` and
:math:`\omega=\pi` (period :math:`T=2`, so :math:`h=T/K=1/2` and the node times are exact
binary fractions) catch defaults leaking into the assembly.
"""
from __future__ import annotations

import math
import os
import sys
import time

import casadi as ca
import numpy as np
import pytest

from rftbench._util import InputError
from rftbench.collocation import transcription as tr
from rftbench.collocation.transcription import (Collocation, PeriodicCollocation,
                                                PeriodicSolution, cached_transcription,
                                                clear_transcription_cache, collocation_method)
from rftbench.collocation.problem import PeriodicFilamentProblem
from rftbench.linear.theory import LinearPeriodicSolution
from rftbench.model import Params, eigenmode_forcing

OMEGA = math.pi
GAMMA = 0.7


def _forcing(a=((0.6, 0.3),), b=((0.0, 0.4),), omega=OMEGA):
    return eigenmode_forcing(np.array(a), np.array(b), omega=omega)


def _pc(scheme="radau", d=3, K=4, n=8, forcing=None):
    f = _forcing() if forcing is None else forcing
    prob = PeriodicFilamentProblem(f, Params(gamma=GAMMA, omega=f.omega), n)
    return PeriodicCollocation(prob, Collocation(K, d, scheme))


def _blocks(pc, w):
    """``w`` as (K, nb): block k = interval k (interval-major layout, module docstring)."""
    return np.asarray(w, dtype=float).reshape(pc.K, pc.nb)


def _xk(pc, W, k, r):
    """x_{k,r} (r = 0: interval start) from the block layout, written out."""
    nx, nz = pc.nx, pc.nz
    off = 0 if r == 0 else nx + (r - 1) * (nx + nz)
    return W[k, off:off + nx]


def _zk(pc, W, k, j):
    nx, nz = pc.nx, pc.nz
    off = nx + (j - 1) * (nx + nz) + nx
    return W[k, off:off + nz]


def _written_out_residual(pc, w, amplitude):
    r"""The residual of the module docstring, point by point in numpy (``prob.dae()`` at each
    collocation point, the forcing at :math:`t_{k,j}=(k+\tau_j)h` from ``forcing_data``)."""
    prob, K, d, nx, nz = pc.problem, pc.K, pc.d, pc.nx, pc.nz
    m, C, D, tau = prob.n_kappa, pc.method.C, pc.method.D, pc.method.tau
    h = prob.period / K
    W = _blocks(pc, w)
    out = np.zeros((K, pc.nb))
    F = prob.dae()
    for k in range(K):
        prev = K - 1 if k == 0 else k - 1
        end = sum(D[r] * _xk(pc, W, prev, r) for r in range(d + 1))
        cont = _xk(pc, W, k, 0) - end
        if k == 0:                       # periodic shape, gauge theta0(0) = 0, X0(0) = 0
            cont = np.concatenate([cont[:m], _xk(pc, W, 0, 0)[m:]])
        out[k, :nx] = cont
        for j in range(1, d + 1):
            p = amplitude * prob.forcing_data([(k + tau[j]) * h])[:, 0]
            ode, alg = (np.asarray(v).ravel() for v in F(_xk(pc, W, k, j), _zk(pc, W, k, j), p))
            off = nx + (j - 1) * (nx + nz)
            out[k, off:off + nx] = sum(C[r, j] * _xk(pc, W, k, r) for r in range(d + 1)) - h * ode
            out[k, off + nx:off + nx + nz] = alg
    return out.ravel()


def _ad_jacobians(pc, w, p):
    """dG/dw, dG/dp by CasADi's AD of the assembled MX residual (dense)."""
    ws, ps = ca.MX.sym("w", pc.nw), ca.MX.sym("p", p.size)
    G = pc.residual(ws, ps)
    f = ca.Function("ad", [ws, ps], [ca.jacobian(G, ws), ca.jacobian(G, ps)])
    return tuple(np.asarray(ca.densify(v)) for v in f(w, p))


def _random_w(pc, seed=3, scale=0.2):
    return scale * np.random.default_rng(seed).standard_normal(pc.nw)


# --- the collocation method -----------------------------------------------------------------

def test_collocation_input_checks_and_their_messages():
    """Each refusal of ``Collocation`` with its exact one-line message; the bounds themselves
    (2 and 4096 intervals, degree 1 and 9) are accepted and integral floats are stored as int."""
    for kw, msg in ((dict(intervals=1), "intervals must be an integer in [2, 4096], got 1"),
                    (dict(intervals=4097), "intervals must be an integer in [2, 4096], got 4097"),
                    (dict(intervals=2.5), "intervals must be an integer in [2, 4096], got 2.5"),
                    (dict(intervals=8, degree=0), "degree must be an integer in [1, 9], got 0"),
                    (dict(intervals=8, degree=10), "degree must be an integer in [1, 9], got 10"),
                    (dict(intervals=8, degree=1.5), "degree must be an integer in [1, 9], got 1.5"),
                    (dict(intervals=8, scheme="Radau"),
                     "scheme must be one of legendre, radau, got 'Radau'")):
        with pytest.raises(InputError) as ei:
            Collocation(**kw)
        assert str(ei.value) == msg
    for K in (2, 4096):
        assert Collocation(K).intervals == K
    for d in (1, 9):
        assert Collocation(4, d, "legendre").degree == d
    m = Collocation(8.0, 2.0)
    assert type(m.intervals) is int and type(m.degree) is int and (m.intervals, m.degree) == (8, 2)
    assert m.scheme == "radau" and Collocation(5).degree == 3
    assert m == Collocation(8, 2, "radau") and m != Collocation(8, 2, "legendre")


def test_butcher_tables_are_the_closed_forms():
    r"""``tau``, ``A``, ``b`` against the textbook tables: Radau IIA d = 1 (backward Euler),
    d = 2 (:math:`c=(1/3,1)`, :math:`A=[[5/12,-1/12],[3/4,1/4]]`, :math:`b=(3/4,1/4)`),
    d = 3 (:math:`c=((4\mp\sqrt6)/10,1)`); Gauss--Legendre d = 1 (midpoint), d = 2
    (:math:`c=1/2\mp\sqrt3/6`, :math:`A=[[1/4,1/4-\sqrt3/6],[1/4+\sqrt3/6,1/4]]`,
    :math:`b=(1/2,1/2)`), d = 3 (:math:`c=1/2\mp\sqrt{15}/10, 1/2`, :math:`b=(5,8,5)/18`)."""
    r3, r6, r15 = math.sqrt(3), math.sqrt(6), math.sqrt(15)
    tables = {
        ("radau", 1): ([1.0], [[1.0]], [1.0]),
        ("radau", 2): ([1 / 3, 1.0], [[5 / 12, -1 / 12], [3 / 4, 1 / 4]], [3 / 4, 1 / 4]),
        ("legendre", 1): ([0.5], [[0.5]], [1.0]),
        ("legendre", 2): ([0.5 - r3 / 6, 0.5 + r3 / 6], [[0.25, 0.25 - r3 / 6], [0.25 + r3 / 6, 0.25]],
                          [0.5, 0.5]),
    }
    for (scheme, d), (c, A, b) in tables.items():
        m = Collocation(4, d, scheme)
        assert np.allclose(m.tau, [0.0] + c, rtol=0, atol=1e-14), (scheme, d)
        assert np.allclose(m.A, A, rtol=0, atol=1e-14), (scheme, d, m.A)
        assert np.allclose(m.b, b, rtol=0, atol=1e-14), (scheme, d, m.b)
    m = Collocation(4, 3, "radau")
    assert np.allclose(m.tau, [0, (4 - r6) / 10, (4 + r6) / 10, 1], rtol=0, atol=1e-14)
    assert np.allclose(m.b, [(16 - r6) / 36, (16 + r6) / 36, 1 / 9], rtol=0, atol=1e-14)
    assert np.allclose(m.A[-1], m.b, rtol=0, atol=1e-14)        # stiffly accurate
    g = Collocation(4, 3, "legendre")
    assert np.allclose(g.tau, [0, 0.5 - r15 / 10, 0.5, 0.5 + r15 / 10], rtol=0, atol=1e-14)
    assert np.allclose(g.b, [5 / 18, 8 / 18, 5 / 18], rtol=0, atol=1e-14)
    for v in (m.tau, m.C, m.D, m.A, m.b):
        assert not v.flags.writeable


@pytest.mark.parametrize("scheme", ["radau", "legendre"])
def test_lagrange_tables_are_exact_on_polynomials_and_the_orders(scheme):
    r"""For every degree 1..6 and every polynomial :math:`t^q`, :math:`q\le d`, of the
    interpolation space: :math:`\sum_r\tau_r^qC_{rj}=q\tau_j^{q-1}` (derivative at the
    collocation points), :math:`\sum_r\tau_r^qD_r=1` (value at 1),
    :math:`\sum_l A_{jl}\,q\tau_l^{q-1}=\tau_j^q` and :math:`\sum_l b_l\,q\tau_l^{q-1}=1`
    (integrals, :math:`q\ge1`).  ``declared_order`` is 2d (Gauss) / 2d - 1 (Radau IIA),
    ``stage_order`` d."""
    for d in range(1, 7):
        m = Collocation(4, d, scheme)
        tau, pts = m.tau, m.tau[1:]
        for q in range(d + 1):
            dq = q * tau ** (q - 1) if q else np.zeros(d + 1)
            assert np.allclose((tau ** q) @ m.C, dq, rtol=0, atol=1e-9), (d, q)
            assert abs((tau ** q) @ m.D - 1.0) <= 1e-10, (d, q)
            if q:
                f = q * pts ** (q - 1)
                assert np.allclose(m.A @ f, pts ** q, rtol=0, atol=1e-11), (d, q)
                assert abs(m.b @ f - 1.0) <= 1e-11, (d, q)
        assert m.declared_order == (2 * d if scheme == "legendre" else 2 * d - 1)
        assert m.stage_order == d
        assert m.C.shape == (d + 1, d + 1) and m.D.shape == (d + 1,) and m.A.shape == (d, d)


def test_collocation_method_is_cached_with_its_defaults():
    """``collocation_method`` returns one immutable object per arguments, with the defaults
    degree 3 and Radau."""
    a = collocation_method(6)
    assert a is collocation_method(6) and (a.intervals, a.degree, a.scheme) == (6, 3, "radau")
    assert collocation_method(6, 2, "legendre") == Collocation(6, 2, "legendre")


# --- the assembled system -------------------------------------------------------------------

def test_sizes_times_and_forcing_parameters():
    r"""``h = T/K``, the block size :math:`n_x+d(n_x+n_z)`, ``nw = K nb``, ``t_start = k h``,
    ``t_coll`` j-major (:math:`t_{(j-1)K+k}=(k+\tau_j)h`), and ``parameters(eps)`` the
    column-major flattening of :math:`\varepsilon\,p(t_{k,j})` in that order followed by
    :math:`(\gamma, h)` (not scaled by the amplitude)."""
    pc = _pc("legendre", 2, K=4)
    T = 2 * math.pi / OMEGA
    assert pc.h == pytest.approx(T / 4, rel=1e-15) and (pc.K, pc.d) == (4, 2)
    assert pc.nb == pc.nx + 2 * (pc.nx + pc.nz) == PeriodicCollocation.block_size(pc.nx, pc.nz, 2)
    assert PeriodicCollocation.block_size(5, 3, 4) == 5 + 4 * 8
    assert pc.nw == 4 * pc.nb
    assert np.allclose(pc.t_start, np.arange(4) * T / 4, rtol=0, atol=1e-15)
    tau = pc.method.tau
    want = np.array([(k + tau[j]) * T / 4 for j in (1, 2) for k in range(4)])
    assert np.allclose(pc.t_coll, want, rtol=0, atol=1e-15)
    assert pc.n_forcing == pc.problem.np_ * 8 and pc.parameters(0.3).size == pc.n_forcing + 2
    assert np.array_equal(pc.parameters(0.3)[pc.n_forcing:], [GAMMA, pc.h])
    assert np.array_equal(pc.physical_parameters(), [GAMMA, pc.h])
    p = pc.parameters(0.3)[:pc.n_forcing].reshape(pc.problem.np_, 8, order="F")
    for j in (1, 2):
        for k in range(4):
            ref = 0.3 * pc.problem.forcing_data([(k + tau[j]) * T / 4])[:, 0]
            assert np.allclose(p[:, (j - 1) * 4 + k], ref, rtol=0, atol=1e-13)
    assert np.array_equal(pc.parameters(), pc.parameters(1.0))


@pytest.mark.parametrize("scheme,d", [("radau", 3), ("legendre", 2)])
def test_residual_is_the_written_out_collocation_system(scheme, d):
    """The assembled residual at a random state (seeded) and amplitude 0.7 equals the
    point-by-point written-out system (continuity, periodicity, gauge, collocation and
    algebraic rows; to round-off relative to the terms), and the end rigid state is
    :math:`\\sum_r D_r x_{K-1,r}` of the rigid rows."""
    pc = _pc(scheme, d)
    w = _random_w(pc)
    got = np.asarray(pc.residual(w, pc.parameters(0.7))).ravel()
    want = _written_out_residual(pc, w, 0.7)
    assert np.max(np.abs(got - want)) <= 1e-11 * max(1.0, np.max(np.abs(want)))
    W, m = _blocks(pc, w), pc.problem.n_kappa
    end = sum(pc.method.D[r] * _xk(pc, W, pc.K - 1, r) for r in range(d + 1))
    assert np.allclose(np.asarray(pc._end_rigid(w)).ravel(), end[m:], rtol=0, atol=1e-14)


@pytest.mark.parametrize("scheme,d", [("radau", 3), ("legendre", 2)])
def test_assembled_jacobians_equal_casadi_ad(scheme, d):
    r"""``jacobian()`` (unscaled) and the row-scaled :math:`\partial G/\partial w`,
    :math:`\partial G/\partial p` of ``scaled_jacobian_expressions`` (scattered from the
    pointwise blocks, :meth:`_structure`; by the forcing data, the first ``n_forcing`` entries
    of p) equal CasADi's AD of the assembled residual at a random state, with random row
    scales :math:`s`; the scaled residual function is :math:`s\odot G` and differentiates
    (through its ``custom_jacobian``) to :math:`\mathrm{diag}(s)J_w`,
    :math:`\mathrm{diag}(s)J_p` (all of p, the columns of :math:`(\gamma,h)` included),
    :math:`\mathrm{diag}(G)`."""
    pc = _pc(scheme, d)
    w, p = _random_w(pc), pc.parameters(0.7)
    Jw, Jp = _ad_jacobians(pc, w, p)
    tol = 1e-11 * np.max(np.abs(Jw))
    J = np.asarray(ca.densify(pc.jacobian()(w, p)))
    assert np.max(np.abs(J - Jw)) <= tol
    assert pc.jacobian() is pc.jacobian()
    s = np.random.default_rng(5).uniform(0.5, 2.0, pc.nw)
    ws, ps, ss, Jws, Jps = pc.scaled_jacobian_expressions()
    f = ca.Function("scaled", [ws, ps, ss], [Jws, Jps])
    Aw, Ap = (np.asarray(ca.densify(v)) for v in f(w, p, s))
    assert np.max(np.abs(Aw - s[:, None] * Jw)) <= 2 * tol
    nf = pc.n_forcing
    assert Ap.shape == (pc.nw, nf) and Jp.shape == (pc.nw, nf + 2)
    assert np.max(np.abs(Ap - s[:, None] * Jp[:, :nf])) <= 1e-11 * np.max(np.abs(Jp))
    assert np.max(np.abs(Jp[:, nf:])) > 0                    # G depends on gamma and h
    fw, _ = pc._jacobians(s)                         # numeric row scales: constants
    assert np.max(np.abs(np.asarray(ca.densify(fw(w, p))) - s[:, None] * Jw)) <= 2 * tol
    g = pc.scaled_residual_function()
    G = np.asarray(pc.residual(w, p)).ravel()
    assert np.allclose(np.asarray(g(w, p, s)).ravel(), s * G, rtol=1e-14, atol=0)
    wv, pv, sv = ca.MX.sym("w", pc.nw), ca.MX.sym("p", p.size), ca.MX.sym("s", pc.nw)
    e = g(wv, pv, sv)
    jf = ca.Function("jg", [wv, pv, sv], [ca.jacobian(e, wv), ca.jacobian(e, pv), ca.jacobian(e, sv)])
    Bw, Bp, Bs = (np.asarray(ca.densify(v)) for v in jf(w, p, s))
    assert np.max(np.abs(Bw - s[:, None] * Jw)) <= 2 * tol
    assert np.max(np.abs(Bp - s[:, None] * Jp)) <= 1e-11 * np.max(np.abs(Jp))
    assert np.allclose(Bs, np.diag(G), rtol=1e-14, atol=0)


def test_equilibration_is_the_inverse_row_max_norm_set_once():
    r"""``equilibrate`` sets ``row_scale[i]`` = 1 / max_j |J_ij| of the AD Jacobian at (w, p),
    keeps it on a second call at another point, and ``scaled_residual`` multiplies by it;
    an empty row (planted Jacobian) gets the scale 1; before any equilibration
    ``scaled_residual`` refuses with its message; ``set_forcing`` clears the scale."""
    pc = _pc()
    with pytest.raises(RuntimeError) as ei:
        pc.scaled_residual(np.zeros(pc.nw))
    assert str(ei.value) == "row scaling not set: call equilibrate(w, p) (or solve) first"
    w, p = _random_w(pc), pc.parameters(0.7)
    Jw, _ = _ad_jacobians(pc, w, p)
    s = pc.equilibrate(w, p)
    assert s is pc.row_scale
    assert np.allclose(s, 1.0 / np.max(np.abs(Jw), axis=1), rtol=1e-12, atol=0)
    assert pc.equilibrate(2 * w, 2 * p) is s
    G = np.asarray(pc.residual(w, pc.parameters(0.7))).ravel()
    assert np.allclose(pc.scaled_residual(w, 0.7), s * G, rtol=1e-15, atol=0)
    pc.set_forcing(pc.problem.forcing)
    assert pc.row_scale is None
    # a planted Jacobian with an empty row 0 and the entries -4 / 0.5 in rows 1 / 2
    M = ca.DM.zeros(pc.nw, pc.nw)
    for i in range(1, pc.nw):
        M[i, i] = -4.0 if i == 1 else 0.5
    ws, ps = ca.MX.sym("w", pc.nw), ca.MX.sym("p", p.size)
    pc._jac_unscaled = ca.Function("planted", [ws, ps], [ca.MX(ca.sparsify(M))])
    s = pc.equilibrate(w, p)
    assert (s[0], s[1], s[2]) == (1.0, 0.25, 2.0)


def test_pack_and_unpack_are_the_block_layout():
    """With w = 0, 1, 2, ...: ``x0`` of interval k is the first nx entries of its block, then
    ``(x_j, z_j)`` for j = 1..d; ``pack`` inverts ``unpack``."""
    pc = _pc("legendre", 2)
    w = np.arange(pc.nw, dtype=float)
    u = pc.unpack(w)
    W = _blocks(pc, w)
    assert u["x0"].shape == (pc.nx, pc.K) and u["x"].shape == (2, pc.nx, pc.K)
    assert u["z"].shape == (2, pc.nz, pc.K)
    for k in range(pc.K):
        assert np.array_equal(u["x0"][:, k], _xk(pc, W, k, 0))
        for j in (1, 2):
            assert np.array_equal(u["x"][j - 1][:, k], _xk(pc, W, k, j))
            assert np.array_equal(u["z"][j - 1][:, k], _zk(pc, W, k, j))
    assert np.array_equal(pc.pack(u["x0"], u["x"], u["z"]), w)
    assert u["x"].dtype == float and pc.unpack(list(range(pc.nw)))["x0"].dtype == float


def test_orbit_sorts_planted_values_by_time():
    r"""A planted state whose entry i at time t is t + 10 i (differential) and t + 100 + i
    (tension): ``orbit`` returns the node times sorted, each field at its own time, and a copy
    of the interior nodes."""
    pc = _pc("radau", 2)
    m, nx = pc.problem.n_kappa, pc.nx
    W = np.zeros((pc.K, pc.nb))
    tau, h = pc.method.tau, pc.h
    for k in range(pc.K):
        W[k, :nx] = k * h + 10 * np.arange(nx)
        for j in (1, 2):
            off = nx + (j - 1) * (nx + pc.nz)
            t = (k + tau[j]) * h
            W[k, off:off + nx] = t + 10 * np.arange(nx)
            W[k, off + nx:off + nx + pc.nz] = t + 100 + np.arange(pc.nz)
    o = pc.orbit(W.ravel())
    t = np.sort(np.concatenate([np.arange(pc.K) * h, [(k + tau[j]) * h for k in range(pc.K)
                                                      for j in (1, 2)]]), kind="stable")
    assert np.allclose(o["t"], t, rtol=0, atol=1e-14)
    assert np.allclose(o["kappa_bar"], t[None, :] + 10 * np.arange(m)[:, None], rtol=0, atol=1e-13)
    assert np.allclose(o["theta0"], t + 10 * m, rtol=0, atol=1e-13)
    assert np.allclose(o["X0"], t[:, None] + 10 * np.array([m + 1, m + 2]), rtol=0, atol=1e-13)
    tc = np.sort(pc.t_coll)
    assert np.allclose(o["t_coll"], tc, rtol=0, atol=1e-14)
    assert np.allclose(o["tau_bar"], tc[None, :] + 100 + np.arange(pc.nz)[:, None], rtol=0, atol=1e-13)
    assert np.array_equal(o["s"], pc.problem.space.s_interior)
    assert o["s"] is not pc.problem.space.s_interior


# --- the guesses ----------------------------------------------------------------------------

def _assert_consistent(pc, g, p, rtol=1e-11):
    r"""The rows a consistent guess satisfies: every algebraic row, the collocation rows of the
    rigid states (the Butcher quadrature is exact for the collocation polynomial), their
    continuity rows and the gauge (relative to each row's largest Jacobian entry, from AD)."""
    Jw, _ = _ad_jacobians(pc, g, p)
    r = np.asarray(pc.residual(g, p)).ravel() / np.max(np.abs(Jw), axis=1)
    R, m, nx, nz = _blocks(pc, r), pc.problem.n_kappa, pc.nx, pc.nz
    assert np.max(np.abs(R[:, m:nx])) <= rtol                     # gauge + rigid continuity
    for j in range(1, pc.d + 1):
        off = nx + (j - 1) * (nx + nz)
        assert np.max(np.abs(R[:, off + m:off + nx])) <= rtol, j   # rigid collocation rows
        assert np.max(np.abs(R[:, off + nx:off + nx + nz])) <= rtol, j   # algebraic rows
    assert np.max(np.abs(R[:, nx:nx + m])) > 1e3 * rtol        # curvature collocation: not solved


@pytest.mark.parametrize("scheme,d", [("radau", 3), ("legendre", 2)])
def test_initial_guess_is_the_linear_theory_made_consistent(scheme, d):
    r"""``initial_guess(eps)``: the curvature lag at every node time is
    :math:`\varepsilon\bar\kappa^{\rm lin}` of an independent ``LinearPeriodicSolution`` (96
    Chebyshev points, :math:`\gamma=0.7`), and the guess satisfies the tension, rigid and
    gauge rows (``_assert_consistent``); the linear solution is built once per forcing."""
    pc = _pc(scheme, d)
    lin = LinearPeriodicSolution(pc.problem.forcing, GAMMA, 96)
    e = 0.6
    g = pc.initial_guess(e)
    W, m, s = _blocks(pc, g), pc.problem.n_kappa, pc.problem.space.s_interior
    tau, h = pc.method.tau, pc.h
    for k in range(pc.K):
        for r in range(d + 1):
            t = (k + tau[r]) * h
            ref = e * lin.kappa_bar(s[:, None], np.array([[t]]))[:, 0]
            assert np.allclose(_xk(pc, W, k, r)[:m], ref, rtol=0, atol=1e-12 * np.max(np.abs(ref)))
    _assert_consistent(pc, g, pc.parameters(e))
    lin_obj = pc._lin
    pc.initial_guess(0.3)
    assert pc._lin is lin_obj


def test_time_shifted_guess_at_node_shifts_is_a_roll_of_the_nodes():
    r"""Gauss d = 2 (no node at the interval end), :math:`h=1/2` exactly: a shift by 0 or by a
    whole period reproduces every curvature node of a (random) state, a shift by :math:`h`
    moves interval k+1's nodes to interval k (cyclically) -- the Lagrange basis at its own
    nodes -- and the rigid and tension rows are made consistent with the forcing data given."""
    pc = _pc("legendre", 2)
    m = pc.problem.n_kappa
    w = _random_w(pc)
    W = _blocks(pc, w)
    p = pc.parameters(0.7)
    T = pc.problem.period
    for dt, shift in ((0.0, 0), (T, 0), (-T, 0), (pc.h, 1), (3 * pc.h, 3)):
        G = _blocks(pc, pc.time_shifted_guess(w, dt, p))
        for k in range(pc.K):
            for r in range(3):
                assert np.allclose(_xk(pc, G, k, r)[:m], _xk(pc, W, (k + shift) % pc.K, r)[:m],
                                   rtol=0, atol=1e-13), (dt, k, r)
    g = pc.time_shifted_guess(w, 0.3 * pc.h, p)
    _assert_consistent(pc, g, p)


def test_set_forcing_replaces_the_data_and_checks_omega():
    r"""``set_forcing`` installs the new forcing's data (``parameters`` = its
    ``forcing_data`` at the collocation times), a new linear guess, and refuses another
    :math:`\omega` (beyond 1e-12 relative) with its message."""
    pc = _pc()
    f2 = _forcing(a=((-0.2, 0.5),), b=((0.3, 0.0),))
    pc.set_forcing(f2)
    assert pc.problem.forcing is f2
    ref = pc.problem.forcing_data(pc.t_coll, f2)
    assert np.allclose(pc.parameters(2.0)[:pc.n_forcing], 2.0 * ref.ravel(order="F"), rtol=0, atol=1e-13)
    lin = LinearPeriodicSolution(f2, GAMMA, 96)
    s = pc.problem.space.s_interior
    x0 = pc.unpack(pc.initial_guess(1.0))["x0"][:pc.problem.n_kappa]
    assert np.allclose(x0, lin.kappa_bar(s[:, None], pc.t_start[None, :]), rtol=0, atol=1e-12)
    pc.set_forcing(_forcing(omega=OMEGA * (1 + 1e-13)))
    bad = _forcing(omega=2 * OMEGA)
    with pytest.raises(InputError) as ei:
        pc.set_forcing(bad)
    assert str(ei.value) == (f"forcing.omega={bad.omega} differs from the transcription's "
                             f"omega={OMEGA}")
    # with params: another gamma and omega (the same instance, nothing rebuilt)
    res, newton = pc.residual, pc.newton_solver()
    pc.set_forcing(bad, Params(gamma=0.5, omega=2 * OMEGA))
    assert pc.problem.params.gamma == 0.5 and pc.problem.forcing is bad and pc.residual is res
    assert pc.newton_solver() is newton
    T2 = math.pi / OMEGA
    assert pc.h == T2 / pc.K and np.array_equal(pc.parameters(1.0)[pc.n_forcing:], [0.5, T2 / pc.K])
    assert np.allclose(pc.t_start, np.arange(pc.K) * T2 / pc.K, rtol=0, atol=1e-15)
    ref = pc.problem.forcing_data(pc.t_coll, bad)
    assert np.allclose(pc.parameters(1.0)[:pc.n_forcing], ref.ravel(order="F"), rtol=0, atol=1e-13)
    assert pc.row_scale is None and pc._lin is None
    with pytest.raises(InputError) as ei:
        pc.set_forcing(f2, Params(gamma=0.5, omega=2 * OMEGA))
    assert str(ei.value) == f"params.omega={2 * OMEGA} differs from forcing.omega={OMEGA}"


def test_cached_transcription_keys_on_every_part_of_the_discretisation():
    """One transcription per (n, K, degree, scheme): each part changed gives another build;
    the forcing, gamma and omega do not (they are data, reset on the hit)."""
    clear_transcription_cache()
    f, p = _forcing(), Params(gamma=GAMMA, omega=OMEGA)
    a = cached_transcription(f, p, 8, collocation_method(4))
    assert (a.problem.space.n, a.K, a.d, a.method.scheme, a.problem.gamma) == (8, 4, 3, "radau", GAMMA)
    f2 = _forcing(a=((0.1, 0.0),))
    assert cached_transcription(f2, p, 8, collocation_method(4)) is a and a.problem.forcing is f2
    others = [cached_transcription(f, p, 9, collocation_method(4)),
              cached_transcription(f, p, 8, collocation_method(4, 2)),
              cached_transcription(f, p, 8, collocation_method(4, 3, "legendre"))]
    assert all(o is not a for o in others)
    clear_transcription_cache()
    a = cached_transcription(f, p, 8, collocation_method(4))
    assert cached_transcription(f, Params(gamma=0.5, omega=OMEGA), 8, collocation_method(4)) is a
    assert a.problem.gamma == 0.5 and a.parameters()[-2] == 0.5
    f3 = _forcing(omega=2 * OMEGA)
    b = cached_transcription(f3, Params(gamma=GAMMA, omega=2 * OMEGA), 8, collocation_method(4))
    assert b is a and b.problem.period == pytest.approx(1.0, rel=1e-15) and b.h == b.problem.period / 4
    assert b.problem.gamma == GAMMA and b.problem.forcing is f3
    assert len(tr._TRANSCRIPTIONS) == 1
    clear_transcription_cache()
    assert len(tr._TRANSCRIPTIONS) == 0


# --- the solvers: options reaching CasADi ---------------------------------------------------

def _spy(monkeypatch, name):
    seen = []

    def spy(*args):
        seen.append(args)
        return ("solver", len(seen))
    monkeypatch.setattr(ca, name, spy)
    return seen


def test_newton_options_reach_the_rootfinder(monkeypatch):
    """``_get_solver('newton', opts)``: the documented defaults (abstol 1e-11, abstolStep 1e-13,
    50 iterations, MUMPS, no line search, no failure exception, quiet) and every option
    (``tol``, ``step_tol``, ``max_iter``, ``linear_solver``, ``line_search``, ``verbose``)
    reach ``casadi.rootfinder``, with the scaled residual and its Newton Jacobian; one solver
    per distinct options."""
    seen = _spy(monkeypatch, "rootfinder")
    pc = _pc()
    S = pc._get_solver("newton", {})
    (_, plugin, g, o), = seen                  # the solver's name is a label only
    assert plugin == "newton" and g is pc.scaled_residual_function()
    jac = o.pop("jacobian_function")           # [diag(s) dG/dw, s G] at (w, p, s)
    w, p, s = _random_w(pc), pc.parameters(0.7), np.linspace(0.5, 2.0, pc.nw)
    Jw, _ = _ad_jacobians(pc, w, p)
    Jn, Gn = jac(w, p, s)
    assert np.max(np.abs(np.asarray(ca.densify(Jn)) - s[:, None] * Jw)) <= 1e-11 * np.max(np.abs(Jw))
    assert np.allclose(np.asarray(Gn).ravel(), s * np.asarray(pc.residual(w, p)).ravel(),
                       rtol=1e-14, atol=0)
    assert o == {"abstol": 1e-11, "abstolStep": 1e-13, "max_iter": 50, "linear_solver": "mumps",
                 "line_search": False, "error_on_fail": False, "print_iteration": False}
    assert pc._get_solver("newton", {}) is S and len(seen) == 1
    a = pc._get_solver("newton", {"max_iter": 7, "tol": 1e-5})
    assert pc._get_solver("newton", {"tol": 1e-5, "max_iter": 7}) is a and len(seen) == 2
    assert pc._get_solver("newton", {"max_iter": 8, "tol": 1e-5}) is not a and len(seen) == 3
    del seen[1:]
    pc._get_solver("newton", {"tol": 1e-5, "step_tol": 1e-9, "max_iter": 7,
                              "linear_solver": "csparse", "line_search": 1, "verbose": 1})
    o = seen[-1][3]
    assert (o["abstol"], o["abstolStep"], o["max_iter"], o["linear_solver"], o["line_search"],
            o["print_iteration"]) == (1e-5, 1e-9, 7, "csparse", True, True)
    pc.newton_solver()
    o = seen[-1][3]
    assert (o["abstol"], o["max_iter"]) == (1e-11, 50) and len(seen) == 3
    pc.newton_solver(1e-6, 9, linear_solver="qr")
    o = seen[-1][3]
    assert (o["abstol"], o["max_iter"], o["linear_solver"]) == (1e-6, 9, "qr")
    with pytest.raises(InputError) as ei:
        pc._get_solver("lm", {})
    assert str(ei.value) == "solver must be one of newton, ipopt, got 'lm'"


def test_ipopt_options_and_the_feasibility_nlp_reach_nlpsol(monkeypatch):
    """``_get_solver('ipopt', opts)``: the feasibility NLP (x of size nw, p = forcing data and
    row scales, objective 0, constraints the scaled residual) and IPOPT's options (quiet,
    no scaling, ``tol`` and ``constr_viol_tol`` from ``tol``, 50 iterations, METIS ordering,
    no exception), the exact zero Hessian by default and the limited-memory option; verbose
    prints at level 5; an unknown Hessian is refused with its message."""
    seen = _spy(monkeypatch, "nlpsol")
    pc = _pc()
    npar = pc.problem.np_ * pc.K * pc.d + 2          # forcing data, gamma, h
    pc._get_solver("ipopt", {})
    (_, plugin, nlp, o), = seen
    assert plugin == "ipopt"
    assert nlp["x"].numel() == pc.nw and nlp["p"].numel() == npar + pc.nw
    assert nlp["f"] == 0 and nlp["g"].numel() == pc.nw
    hl = o.pop("hess_lag")
    assert o == {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                 "ipopt.nlp_scaling_method": "none", "ipopt.tol": 1e-11,
                 "ipopt.constr_viol_tol": 1e-11, "ipopt.max_iter": 50,
                 "ipopt.mumps_pivot_order": 5, "error_on_fail": False,
                 "ipopt.hessian_approximation": "exact", "ipopt.hessian_constant": "yes"}
    assert hl.name_in() == ["x", "p", "lam_f", "lam_g"] and hl.name_out() == ["triu_hess_gamma_x_x"]
    assert [hl.size_in(i) for i in range(4)] == [(pc.nw, 1), (npar + pc.nw, 1), (1, 1), (pc.nw, 1)]
    H = hl(np.ones(pc.nw), np.ones(npar + pc.nw), 1.0, np.ones(pc.nw))
    assert H.shape == (pc.nw, pc.nw) and H.nnz() == 0
    # the NLP's constraints are the scaled residual of the data p and scales s
    w, p, s = _random_w(pc), pc.parameters(0.7), np.linspace(0.5, 2.0, pc.nw)
    gf = ca.Function("g", [nlp["x"], nlp["p"]], [nlp["g"]])
    G = np.asarray(pc.residual(w, p)).ravel()
    assert np.allclose(np.asarray(gf(w, np.concatenate([p, s]))).ravel(), s * G, rtol=1e-14, atol=0)
    pc._get_solver("ipopt", {"tol": 1e-6, "max_iter": 9, "verbose": True,
                             "hessian": "limited-memory"})
    o = seen[-1][3]
    assert (o["ipopt.tol"], o["ipopt.constr_viol_tol"], o["ipopt.max_iter"],
            o["ipopt.print_level"], o["ipopt.hessian_approximation"]) == (
        1e-6, 1e-6, 9, 5, "limited-memory")
    assert "hess_lag" not in o and "ipopt.hessian_constant" not in o
    pc._get_solver("ipopt", {"hessian": "zero", "mumps_pivot_order": "2"})
    o = seen[-1][3]
    assert o["ipopt.mumps_pivot_order"] == 2 and "ipopt.max_wall_time" not in o
    assert "ipopt.mumps_scaling" not in o and len(seen) == 3
    with pytest.raises(InputError) as ei:
        pc._get_solver("ipopt", {"hessian": "bfgs"})
    assert str(ei.value) == "hessian must be one of zero, limited-memory, got 'bfgs'"


# --- _solve_once: the status rules on planted solvers ----------------------------------------

class _FakeNewton:
    def __init__(self, w, stats):
        self.w, self._stats, self.calls = w, stats, []

    def __call__(self, *args, **kw):
        self.calls.append((args, kw))
        return {"x": self.w} if kw else self.w

    def stats(self):
        return dict(self._stats)


def test_solve_once_status_from_planted_solvers():
    r"""``_solve_once`` with planted solvers (``_get_solver`` replaced) at a consistent guess
    of scaled violation v: success only if the solver says so *and* v <= tol; IPOPT's
    success also from the return statuses Solve_Succeeded / Solved_To_Acceptable_Level /
    Feasible_Point_Found; the iteration count from ``iter_count`` (Newton: else ``n_iter``,
    else -1), the return status '' when none is reported; a non-finite iterate has
    violation inf; the record's fields are those of the iterate (``outputs``, ``orbit``) and
    the solver is called with (w0, p, row scale) / (x0, p + row scale, lbg = ubg = 0)."""
    pc = _pc()
    e = 0.5
    w0 = pc.initial_guess(e)
    p = pc.parameters(e)
    pc.equilibrate(w0, p)
    v = float(np.max(np.abs(pc.scaled_residual(w0, e))))
    assert v > 1e-9
    cases = [("newton", {"success": True, "return_status": "success", "iter_count": 4}, 2 * v, "success", 4),
             ("newton", {"success": True, "return_status": "success", "iter_count": 4}, 0.5 * v, "failed", 4),
             ("newton", {"success": False, "return_status": "x", "iter_count": 2}, 2 * v, "failed", 2),
             ("newton", {"success": True, "n_iter": 7}, 2 * v, "success", 7),
             ("newton", {}, 2 * v, "failed", -1),
             ("ipopt", {"success": True, "return_status": "Solve_Succeeded", "iter_count": 3}, 2 * v, "success", 3),
             ("ipopt", {"success": False, "return_status": "Feasible_Point_Found", "iter_count": 1}, 2 * v, "success", 1),
             ("ipopt", {"success": False, "return_status": "Solved_To_Acceptable_Level"}, 2 * v, "success", -1),
             ("ipopt", {"success": False, "return_status": "Solve_Succeeded"}, 2 * v, "success", -1),
             ("ipopt", {"success": True, "iter_count": 2}, 2 * v, "success", 2),
             ("ipopt", {"success": False, "return_status": "Maximum_Iterations_Exceeded",
                        "iter_count": 5}, 2 * v, "failed", 5),
             ("ipopt", {"success": True, "return_status": "Solve_Succeeded", "iter_count": 3}, 0.5 * v, "failed", 3)]
    for solver, stats, tol, status, it in cases:
        S = _FakeNewton(w0.copy(), stats)
        pc._get_solver = lambda name, opts, S=S: S
        t0 = time.perf_counter()
        r = pc._solve_once(solver, e, w0 + 1.0, tol, {})
        assert 0.0 <= r.wall_time_s <= time.perf_counter() - t0
        assert (r.status, r.iterations, r.solver) == (status, it, solver), (solver, stats, tol)
        assert r.return_status == str(stats.get("return_status", ""))
        assert r.constraint_violation == pytest.approx(v, rel=1e-14) and r.tolerance == tol
        assert r.amplitude == e and np.array_equal(r.w, w0)
        assert r.outputs == pc.outputs(w0, e)
        assert np.array_equal(r.orbit["kappa_bar"], pc.orbit(w0)["kappa_bar"])
        (args, kw), = S.calls
        if solver == "newton":
            assert kw == {} and np.array_equal(args[0], w0 + 1.0) and np.array_equal(args[1], p)
            assert args[2] is pc.row_scale
        else:
            assert args == () and np.array_equal(kw["x0"], w0 + 1.0)
            assert np.array_equal(kw["p"], np.concatenate([p, pc.row_scale]))
            assert (kw["lbg"], kw["ubg"]) == (0, 0)
    bad = w0.copy()
    bad[3] = np.nan
    S = _FakeNewton(bad, {"success": True, "return_status": "success", "iter_count": 1})
    pc._get_solver = lambda name, opts: S
    r = pc._solve_once("newton", e, w0, 1e300, {})
    assert r.constraint_violation == math.inf and r.status == "failed" and not r.converged


# --- solve: continuation, tolerances and defaults on a stand-in ------------------------------

def _standin(fail_above=None, fail_first=False):
    """A PeriodicCollocation without a build whose guess, parameters, equilibration and
    single solves are planted: the solve at amplitude e fails if e > ``fail_above`` (or, with
    ``fail_first``, the first solve only); iterations 2 per success, 5 per failure; the
    iterate is [e, marker of the start it came from]."""
    pc = PeriodicCollocation.__new__(PeriodicCollocation)
    log = {"once": [], "eq": [], "guess": []}

    def guess(a, n_cheb=96):
        log["guess"].append(a)
        return np.array([a, -1.0])

    def once(solver, amplitude, w0, tol, opts):
        log["once"].append((solver, amplitude, tuple(w0), tol, dict(opts)))
        fail = (fail_first and len(log["once"]) == 1) or (fail_above is not None
                                                          and amplitude > fail_above)
        st = "failed" if fail else "success"
        return PeriodicSolution(st, solver, "planted_" + st, 5 if fail else 2, 0.0, tol, 0.0, {},
                                {}, np.array([amplitude, w0[0]]), amplitude)
    pc.initial_guess = guess
    pc.parameters = lambda a=1.0: np.array([3.0 * a])
    pc.equilibrate = lambda w, p: log["eq"].append((tuple(w), tuple(p)))
    pc._solve_once = once
    return pc, log


def test_solve_continuation_schedule_halvings_and_give_up():
    r"""A direct solve at :math:`\varepsilon=1` that fails, with single solves failing above
    0.6: continuation tries 1/4, 1/2, 3/4, halves the failed step towards the last success
    (0.625, 0.5625 ok, 0.625, 0.59375 ok, 0.625, 0.609375) and gives up after 4 halvings with
    the last failure; every step starts from the last success (the first from the linear
    guess at 1/4); iterations are summed over all solves; the progress messages and the
    ``continuation`` record say so."""
    pc, log = _standin(fail_above=0.6)
    msgs = []
    t0 = time.perf_counter()
    res = pc.solve("ipopt", 1, progress=msgs.append)
    assert 0.0 < res.wall_time_s <= time.perf_counter() - t0
    assert type(log["once"][0][1]) is float
    amps = [1.0, 0.25, 0.5, 0.75, 0.625, 0.5625, 0.625, 0.59375, 0.625, 0.609375]
    ok = [False, True, True, False, False, True, False, True, False, False]
    assert [c[1] for c in log["once"]] == amps
    assert res.amplitude == 0.609375 and res.status == "failed"
    assert res.iterations == sum(2 if o else 5 for o in ok) == 38
    assert res.continuation == [{"amplitude": a, "status": "success" if o else "failed",
                                 "iterations": 2 if o else 5} for a, o in zip(amps, ok)]
    starts = [c[2][0] for c in log["once"]]
    assert starts == [1.0, 0.25, 0.25, 0.5, 0.5, 0.5, 0.5625, 0.5625, 0.59375, 0.59375]
    assert log["guess"] == [1.0, 0.25] and log["eq"] == [((1.0, -1.0), (3.0,))]
    assert all(c[0] == "ipopt" for c in log["once"])
    assert msgs == ["direct solve planted_failed; continuation in amplitude",
                    "  eps = 0.25: success (2 it)", "  eps = 0.5: success (2 it)",
                    "  eps = 0.75: failed (5 it)", "  eps = 0.625: failed (5 it)",
                    "  eps = 0.5625: success (2 it)", "  eps = 0.625: failed (5 it)",
                    "  eps = 0.5938: success (2 it)", "  eps = 0.625: failed (5 it)",
                    "  eps = 0.6094: failed (5 it)"]


def test_solve_continuation_halves_from_rest_when_its_first_step_fails():
    r"""The continuation's last success starts at rest, :math:`\varepsilon=0`: with single solves
    failing above 0.2, the failed first step 1/4 is halved to 1/8 (not towards the target),
    then 3/16 after the next failure, and after 4 halvings it gives up (seed-15 survivor
    ``solve__mutmut_68``: the start 1.0 instead of 0.0 halves towards 5/8)."""
    pc, log = _standin(fail_above=0.2)
    res = pc.solve("newton", 1.0)
    assert [c[1] for c in log["once"]] == [1.0, 0.25, 0.125, 0.25, 0.1875, 0.25, 0.21875, 0.203125]
    assert res.status == "failed" and res.amplitude == 0.203125


def test_solve_continuation_success_and_when_it_is_skipped():
    """Only the direct solve fails: the continuation 1/4, 1/2, 3/4, 1 of amplitude -2 ends
    with the last (successful) step's record and the summed iterations; no continuation with
    ``continuation=False`` or a given guess (used as the float start); the defaults: Newton,
    continuation on, tol 1e-10 scaled by min(1, eps^2) with the solver's tolerance a tenth of
    it, and a progress callback is optional."""
    pc, log = _standin(fail_first=True)
    res = pc.solve(amplitude=-2.0)
    assert [c[1] for c in log["once"]] == [-2.0, -0.5, -1.0, -1.5, -2.0]
    assert res.status == "success" and res.amplitude == -2.0 and res.iterations == 5 + 4 * 2
    assert [c[2][0] for c in log["once"]] == [-2.0, -0.5, -0.5, -1.0, -1.5]
    assert all(c[0] == "newton" and c[3] == 1e-10 and list(c[4]) == ["tol"]
               and c[4]["tol"] == pytest.approx(1e-11, rel=1e-15) for c in log["once"])
    assert res.continuation[-1] == {"amplitude": -2.0, "status": "success", "iterations": 2}
    pc, log = _standin(fail_first=True)
    res = pc.solve("newton", 0.5, continuation=False, tol=1e-8)
    assert len(log["once"]) == 1 and res.status == "failed"
    assert res.continuation == [{"amplitude": 0.5, "status": "failed", "iterations": 5}]
    (_, _, _, tol, opts), = log["once"]
    assert tol == pytest.approx(2.5e-9, rel=1e-15) and opts["tol"] == pytest.approx(2.5e-10, rel=1e-15)
    pc, log = _standin(fail_first=True)
    res = pc.solve("newton", 0.0, guess=[4, 5], tol=1e-8, max_iter=3)
    assert len(log["once"]) == 1 and log["guess"] == [] and log["eq"] == [((4.0, 5.0), (0.0,))]
    (_, a, w0, tol, opts), = log["once"]
    assert (a, w0, tol) == (0.0, (4.0, 5.0), 1e-8) and sorted(opts) == ["max_iter", "tol"]
    assert opts["max_iter"] == 3 and opts["tol"] == pytest.approx(1e-9, rel=1e-15)


def test_solve_input_checks_and_their_messages():
    """An unknown solver and a non-finite amplitude are refused before anything is solved."""
    pc, log = _standin()
    for kw, msg in ((dict(solver="ipopt2"), "solver must be one of newton, ipopt, got 'ipopt2'"),
                    (dict(amplitude=math.nan), "amplitude must be finite, got nan"),
                    (dict(amplitude=-math.inf), "amplitude must be finite, got -inf")):
        with pytest.raises(InputError) as ei:
            pc.solve(**kw)
        assert str(ei.value) == msg
    assert log["once"] == [] and log["guess"] == []


def test_periodic_solution_defaults():
    """``PeriodicSolution``: amplitude 1 and an empty continuation by default (a fresh list
    each), ``converged`` only for the success status."""
    a = PeriodicSolution("success", "newton", "", 0, 0.0, 1.0, 0.0, {}, {}, np.zeros(1))
    b = PeriodicSolution("failed", "newton", "", 0, 0.0, 1.0, 0.0, {}, {}, np.zeros(1))
    assert a.amplitude == 1.0 and a.continuation == [] and a.continuation is not b.continuation
    assert a.converged and not b.converged
    assert not PeriodicSolution("acceptable", "ipopt", "", 0, 0.0, 1.0, 0.0, {}, {},
                                np.zeros(1)).converged


def test_outputs_are_the_written_out_quadratures_of_a_planted_state():
    r"""Every field of ``outputs(w, eps)`` for a planted (random, seeded) state, written out
    point by point: the time integrals are :math:`\sum_{k,j}h\,b_j\,f(t_{k,j})` of the
    problem's pointwise centroid velocity, mean angle and integrands at
    :math:`x_{k,j},z_{k,j},\varepsilon p(t_{k,j})`; the rotation and basepoint displacement
    are the rigid rows of :math:`\sum_rD_rx_{K-1,r}` (Gauss d = 2, where :math:`D` is not a
    unit vector, :math:`\omega=\pi`, :math:`\gamma=0.7`, :math:`\varepsilon=0.8`)."""
    pc = _pc("legendre", 2)
    prob, m, e = pc.problem, pc.problem.n_kappa, 0.8
    w = _random_w(pc, seed=9, scale=0.3)
    W = _blocks(pc, w)
    tau, b, h, T = pc.method.tau, pc.method.b, pc.h, prob.period
    D, th, U, Pw = np.zeros(2), 0.0, 0.0, 0.0
    for k in range(pc.K):
        for j in (1, 2):
            x = _xk(pc, W, k, j)[:, None]
            z = _zk(pc, W, k, j)[:, None]
            p = e * prob.forcing_data([(k + tau[j]) * h])
            wt = h * b[j - 1]
            D += wt * prob.centroid_velocity(x, z, p)[:, 0]
            th += wt * float(prob.mean_angle(x, p)[0])
            ig = prob.integrands(x[:m], p)
            U += wt * float(ig["U"][0])
            Pw += wt * float(ig["power"][0])
    th /= T
    end = sum(pc.method.D[r] * _xk(pc, W, pc.K - 1, r) for r in range(3))
    o = pc.outputs(w, e)
    want = {"mean_speed": D[0] / T,
            "mean_speed_body": (D[0] * math.cos(th) + D[1] * math.sin(th)) / T,
            "mean_orientation": th, "speed_magnitude": math.hypot(*D) / T,
            "rotation_per_period": end[m], "mean_swim_speed1": U / T,
            "work_per_period": Pw, "mean_power": Pw / T, "period": T}
    assert sorted(o) == sorted(list(want) + ["displacement_per_period",
                                             "basepoint_displacement_per_period"])
    for key, ref in want.items():
        assert o[key] == pytest.approx(ref, rel=1e-12, abs=1e-15), key
        assert abs(ref) > 1e-6, key                  # not 0 == 0
    assert np.allclose(o["displacement_per_period"], D, rtol=1e-12, atol=0)
    assert np.allclose(o["basepoint_displacement_per_period"], end[m + 1:m + 3], rtol=1e-12, atol=0)
    assert all(type(v) is float for v in o["displacement_per_period"]
               + o["basepoint_displacement_per_period"])


class _NoisySolver(_FakeNewton):
    def __call__(self, *args, **kw):
        os.write(sys.stdout.fileno(), b"C-level solver noise\n")   # fd 1 outside pytest
        return super().__call__(*args, **kw)


def test_solver_output_is_silenced_unless_verbose(capfd):
    """A planted solver writing to the C-level stdout (as MUMPS does; the descriptor behind
    ``sys.stdout``, which is 1 outside pytest's capture): ``_solve_once`` silences it for
    Newton unless ``verbose`` is set."""
    pc = _pc()
    w0 = pc.initial_guess(0.5)
    pc.equilibrate(w0, pc.parameters(0.5))
    S = _NoisySolver(w0, {"success": True, "return_status": "success", "iter_count": 1})
    pc._get_solver = lambda name, opts: S
    capfd.readouterr()
    pc._solve_once("newton", 0.5, w0, 1.0, {})
    assert "solver noise" not in capfd.readouterr().out
    pc._solve_once("newton", 0.5, w0, 1.0, {"verbose": True})
    assert "C-level solver noise" in capfd.readouterr().out


def test_decay_rates_of_a_planted_state_point_by_point():
    r"""``decay_rates`` at a planted (random, seeded) state, :math:`\varepsilon=0.6`, against
    a point-by-point computation: the full dense Jacobian of ``prob.dae()`` in (x, z) at each
    :math:`(x_{k,j},z_{k,j},\varepsilon p(t_{k,j}))`, sliced into
    :math:`f_{\bar\kappa},f_{\bar\tau},g_{\bar\kappa},g_{\bar\tau}`, the tension eliminated,
    the spectral abscissa of :math:`A(t)` taken, sorted by time (Gauss d = 2, K = 4)."""
    pc = _pc("legendre", 2)
    prob, m, e = pc.problem, pc.problem.n_kappa, 0.6
    w = _random_w(pc, seed=4, scale=0.3)
    W = _blocks(pc, w)
    xs, zs, ps = ca.SX.sym("x", pc.nx), ca.SX.sym("z", pc.nz), ca.SX.sym("p", prob.np_)
    ode, alg = prob.dae()(xs, zs, ps)
    J = ca.Function("J", [xs, zs, ps], [ca.densify(ca.jacobian(ca.vertcat(ode, alg),
                                                                ca.vertcat(xs, zs)))])
    pts = []
    for k in range(pc.K):
        for j in (1, 2):
            t = (k + pc.method.tau[j]) * pc.h
            Jd = np.asarray(J(_xk(pc, W, k, j), _zk(pc, W, k, j), e * prob.forcing_data([t])[:, 0]))
            nx = pc.nx
            fk, fz = Jd[:m, :m], Jd[:m, nx:]
            gk, gz = Jd[nx:, :m], Jd[nx:, nx:]
            A = fk - fz @ np.linalg.solve(gz, gk)
            pts.append((t, float(np.max(np.linalg.eigvals(A).real))))
    pts.sort()
    ref = np.array([a for _, a in pts])
    r = pc.decay_rates(w, e)
    assert np.allclose(r["t"], [t for t, _ in pts], rtol=0, atol=1e-15)
    assert np.allclose(r["alpha"], ref, rtol=1e-10, atol=0)
    assert np.ptp(ref) > 1e-3 * np.max(np.abs(ref))            # varies along the planted orbit
    assert (r["min"], r["max"]) == (pytest.approx(ref.min(), rel=1e-10), pytest.approx(ref.max(), rel=1e-10))
    assert r["mean"] == pytest.approx(ref.mean(), rel=1e-10)


def test_initial_guess_hands_its_defaults_to_the_linear_theory(monkeypatch):
    """``initial_guess`` builds ``LinearPeriodicSolution(forcing, gamma, n_cheb)`` with the
    problem's forcing, its gamma (0.7 here) and the documented default ``n_cheb`` = 96, or
    the ``n_cheb`` given (a spy on the class; both resolve this forcing to round-off, so the
    numbers alone could not tell 96 from 97: measured 1e-14 relative)."""
    import rftbench.linear.theory as theory

    seen = []
    real = theory.LinearPeriodicSolution

    def spy(*args, **kw):
        seen.append((args, kw))
        return real(*args, **kw)
    monkeypatch.setattr(theory, "LinearPeriodicSolution", spy)
    pc = _pc()
    pc.initial_guess(0.5)
    pc.initial_guess(0.7)                           # built once per forcing
    ((args, kw),) = seen
    assert args[0] is pc.problem.forcing and tuple(args[1:]) + tuple(kw.values()) == (GAMMA, 96)
    pc.set_forcing(pc.problem.forcing)
    pc.initial_guess(0.5, n_cheb=40)
    assert tuple(seen[-1][0][1:]) + tuple(seen[-1][1].values()) == (GAMMA, 40)
