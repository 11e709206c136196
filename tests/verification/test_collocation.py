r"""Verification of the CasADi collocation of the periodic orbit (Thm. ``thm:periodic``).

Sizes are small (Chebyshev N <= 24, K <= 64) so the whole file runs in about a minute on
two cores; every convergence claim is a least-squares fit over >= 4 refinements.
"""
from __future__ import annotations

import json
import math

import casadi as ca
import numpy as np
import pytest
import sympy as sp

from rftbench.cases import get_case
from rftbench.cli import main
from rftbench.collocation import (ChebyshevSpace, Collocation, PeriodicCollocation,
                                  PeriodicFilamentProblem)
from rftbench.linear.theory import LinearPeriodicSolution
from rftbench.formulations.method_a import MethodA

GAMMA = 1.0
ORDER_WINDOW = 0.15


def _build(case_or_forcing, n, K, d=3, scheme="radau"):
    if isinstance(case_or_forcing, str):
        c = get_case(case_or_forcing)
        forcing, params = c.forcing, c.params
    else:
        forcing, params = case_or_forcing, get_case("6").params
    return PeriodicCollocation(PeriodicFilamentProblem(forcing, params, n), Collocation(K, d, scheme))


def _solve(case_or_forcing, n, K, d=3, scheme="radau", amplitude=1.0, solver="newton", **kw):
    pc = _build(case_or_forcing, n, K, d, scheme)
    sol = pc.solve(solver, amplitude, **kw)
    return pc, sol


def _slope(x, y):
    """Least-squares slope of log(y) against log(x)."""
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


# -------------------------------------------------------------------------------------------
# the equations: code == printed eqs. theta_eqn / T_eqn, rigid motion == eq. fiber_move
# -------------------------------------------------------------------------------------------
def test_dae_matches_printed_theta_eqn_and_T_eqn():
    """The pointwise DAE equals eqs. ``theta_eqn`` and ``T_eqn`` (as printed) on exact
    polynomial data (the Chebyshev matrices are exact for these degrees), and the rigid
    motion equals eq. ``fiber_move`` at s = 0 and eq. ``thetadot`` with (kappa^3)_s."""
    case = get_case("7")                      # polynomial forcing s^2, (s-1)^2 (normalised)
    n = 16
    prob = PeriodicFilamentProblem(case.forcing, case.params, n)
    s, t, g = sp.symbols("s t gamma")
    h = case.forcing.harmonics[0]
    a = float(h.A(np.array([1.0]))[0])        # A = a s^2
    b = float(h.B(np.array([0.0]))[0])        # B = b (s-1)^2
    k0 = a * s**2 * sp.cos(2 * sp.pi * t) - b * (s - 1)**2 * sp.sin(2 * sp.pi * t)
    kb = s**2 * (1 - s)**2 * (0.3 - 0.7 * s + 0.2 * s**3)
    tb = s * (1 - s) * (0.5 + 0.4 * s - 0.9 * s**2)
    D = lambda f, m=1: sp.diff(f, s, m)
    G = (3 * (2 + g) * kb * (kb + 2 * k0) * D(kb) + (5 + 3 * g) * k0**2 * D(kb)
         + (5 + 2 * g) * kb**2 * D(k0) + 2 * (3 + g) * kb * k0 * D(k0)
         + (2 + g) * D(tb) * (kb + k0) + tb * D(kb + k0))
    theta_eqn = -D(kb, 4) - sp.diff(k0, t) + D(G)                       # eq. theta_eqn RHS
    T_eqn = (D(tb, 2) - (kb + k0)**2 / (1 + g) * tb
             - (kb * (kb + k0)**2 * (kb + 2 * k0) + D(kb + k0) * D(kb)
                - (1 + g) * D(kb * (kb + 2 * k0), 2) - (2 + g) * D(D(kb) * (kb + k0))) / (1 + g))
    kap, tau = kb + k0, tb - k0**2
    thetadot = (-D(kap, 3) + (2 + g) * D(kap**3) + (2 + g) * D(tau) * kap + tau * D(kap)
                + D(k0, 3) - (1 + g) * kap**2 * D(k0))                 # eq. thetadot, (k^3)_s
    u_n = -D(kap - k0, 2) + kap**3 + tau * kap                          # eq. fiber_move
    u_t = (1 + g) * (D(tau) + 2 * kap * D(kap) + kap * D(kap - k0))
    # eq. thetadot (with (kappa^3)_s) is the angle equation of eq. fiber_move, identically
    kf, k0f, tf = (sp.Function(nm)(s) for nm in ("kb", "k0", "tb"))
    kapf, tauf = kf + k0f, tf - k0f**2
    unf = -D(kf, 2) + kapf**3 + tauf * kapf
    utf = (1 + g) * (D(tauf) + 2 * kapf * D(kapf) + kapf * D(kf))
    thf = (-D(kapf, 3) + (2 + g) * D(kapf**3) + (2 + g) * D(tauf) * kapf + tauf * D(kapf)
           + D(k0f, 3) - (1 + g) * kapf**2 * D(k0f))
    assert sp.expand(thf - (D(unf) + kapf * utf)) == 0
    t0 = 0.37
    subs = {g: GAMMA, t: t0}
    si = prob.space.s_interior
    f = lambda e: np.array([float(e.subs(subs).subs(s, v)) for v in si])
    x = np.concatenate([f(kb), [0.4, 0.0, 0.0]])
    ode, alg = prob.dae()(x, f(tb), prob.forcing_data([t0])[:, 0])
    ode, alg = np.asarray(ode).ravel(), np.asarray(alg).ravel()
    ref_k = f(theta_eqn)
    ref_t = f(T_eqn)
    assert np.max(np.abs(ode[:n - 1] - ref_k)) <= 1e-9 * np.max(np.abs(ref_k))
    assert np.max(np.abs(alg - ref_t)) <= 1e-9 * np.max(np.abs(ref_t))
    at0 = lambda e: float(e.subs(subs).subs(s, 0))
    th = 0.4
    Xdot = np.array([at0(u_t) * math.cos(th) - at0(u_n) * math.sin(th),
                     at0(u_t) * math.sin(th) + at0(u_n) * math.cos(th)])
    assert abs(ode[n - 1] - at0(thetadot)) <= 1e-9 * max(1.0, abs(at0(thetadot)))
    assert np.max(np.abs(ode[n:] - Xdot)) <= 1e-9 * max(1.0, np.max(np.abs(Xdot)))


def test_collocation_coefficients_validated():
    m = Collocation(8, 3, "radau")
    assert m.declared_order == 5 and Collocation(8, 3, "legendre").declared_order == 6
    assert abs(m.tau[-1] - 1.0) < 1e-14 and abs(m.D[-1] - 1.0) < 1e-12
    for bad in (dict(intervals=1), dict(intervals=8, degree=0), dict(intervals=8, scheme="euler")):
        with pytest.raises(ValueError):
            Collocation(**bad)
    with pytest.raises(ValueError):
        ChebyshevSpace(4)


# -------------------------------------------------------------------------------------------
# linear limit
# -------------------------------------------------------------------------------------------
def test_linear_limit_and_remainder_exponent():
    r"""For :math:`\varepsilon F` (case 6): :math:`U/\varepsilon^2\to\langle U\rangle_{lin}`.

    Thm. ``thm:swimming`` bounds the remainder of :math:`U` by :math:`\varepsilon^3`, i.e.
    :math:`U/\varepsilon^2-\langle U\rangle = O(\varepsilon)`.  For a single temporal harmonic
    the map :math:`\kappa_0\mapsto-\kappa_0` equals the half-period shift, and the mirror
    symmetry of the equations makes :math:`U` even in :math:`\varepsilon`, so the remainder is
    :math:`O(\varepsilon^2)`.  Measured (N=20, K=16): exponent 2.00; asserted in [1.85, 2.15].
    The discretisation's own linear limit (amplitude 1e-3) is used as the reference so that
    the fit sees the nonlinear remainder only; it is checked against the exact linear theory.
    """
    pc = _build("6", 20, 16)
    lin = LinearPeriodicSolution(pc.problem.forcing, GAMMA).mean_speed
    tiny = pc.solve("newton", 1e-3)
    assert tiny.converged
    U0 = tiny.outputs["mean_speed"] / 1e-6
    assert abs(U0 - lin) <= 1e-6 * abs(lin)
    eps = np.array([0.4, 0.2, 0.1, 0.05])
    rem = []
    for e in eps:
        sol = pc.solve("newton", e)
        assert sol.converged
        rem.append(abs(sol.outputs["mean_speed"] / e**2 - U0))
    p = _slope(eps, rem)
    assert 1.85 <= p <= 2.15, (p, rem)


# -------------------------------------------------------------------------------------------
# convergence in time (K) and space (N)
# -------------------------------------------------------------------------------------------
@pytest.mark.parametrize("scheme", ["radau", "legendre"])
def test_time_convergence_order(scheme):
    r"""Case 7 at fixed N = 12; K = 8..64 against K = 256; least-squares orders over the four.

    * basepoint displacement :math:`\mathbf X_0(T)` (a differential state at the mesh end):
      Radau IIA within +-0.15 of ``Collocation.declared_order`` :math:`2d-1` (measured 5.00;
      local slopes 5.00 5.00 5.00).  Gauss-Legendre at least its :math:`2d` less 0.15: measured
      6.62 (local 6.14 6.77 6.89), above the classical order in this stiff regime
      (:math:`h\lambda_1\in[8,63]`); the non-stiff range :math:`h\lambda_1<1` needs K > 500,
      where the error (8e-14 at K = 64) is at round-off, so order 6 itself cannot be observed;
    * ``mean_speed`` (centroid route, a quadrature of stage values, no declared order): at
      least the stage order :math:`d` less 0.15 (measured 3.50 Radau, local 3.50 3.37 3.69;
      4.43 Legendre, local 4.45 4.23 4.67); for Radau its errors are 10-1000x smaller than
      the basepoint route's at every K tested.
    """
    n, d = 12, 3
    Ks = [8, 16, 32, 64]
    ref = _solve("7", n, 256, d, scheme)[1]
    assert ref.converged
    eb, ec = [], []
    for K in Ks:
        sol = _solve("7", n, K, d, scheme)[1]
        assert sol.converged
        eb.append(abs(sol.outputs["basepoint_displacement_per_period"][0]
                      - ref.outputs["basepoint_displacement_per_period"][0]))
        ec.append(abs(sol.outputs["mean_speed"] - ref.outputs["mean_speed"]))
    method = Collocation(8, d, scheme)
    pb, pcen = -_slope(Ks, eb), -_slope(Ks, ec)
    if scheme == "radau":
        assert abs(pb - method.declared_order) <= ORDER_WINDOW, (pb, eb)
        assert all(c < b for c, b in zip(ec, eb))
    else:
        assert pb >= method.declared_order - ORDER_WINDOW, (pb, eb)
    assert pcen >= method.stage_order - ORDER_WINDOW, (pcen, ec)


def test_space_convergence_spectral():
    """Mean speed of case 7 vs Chebyshev N at fixed K = 8 (reference N = 28): geometric
    decay, least-squares fit of log(error) against N over N = 8..16; declared spectral:
    asserted decay factor per added node < 0.3 (measured 0.15) and error at N = 16 below
    1e-10 relative (measured 4e-12)."""
    K = 8
    Ns = [8, 10, 12, 14, 16]
    ref = _solve("7", 28, K)[1]
    errs = []
    for n in Ns:
        sol = _solve("7", n, K)[1]
        assert sol.converged
        errs.append(abs(sol.outputs["mean_speed"] - ref.outputs["mean_speed"]))
    rate = float(np.polyfit(Ns, np.log(errs), 1)[0])
    assert math.exp(rate) < 0.3, (rate, errs)
    assert errs[-1] < 1e-10 * abs(ref.outputs["mean_speed"]), errs


# -------------------------------------------------------------------------------------------
# symmetries
# -------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["1", "2"])
def test_parity_non_swimmers(name):
    """Cases 1, 2 (F1, F2 both even / both odd): no net motion (Obs. ``obs:obs`` (2)).

    The reflection s -> 1-s maps the orbit to itself, so the mean speed vanishes exactly
    (not only to leading order); measured |U| / |U_case6| ~ 1e-8 at N = 24 (discretisation).
    """
    pc, sol = _solve(name, 24, 16)
    assert sol.converged
    U6 = 0.0169
    assert abs(sol.outputs["mean_speed"]) <= 1e-7 * U6
    kb = sol.orbit["kappa_bar"]
    sign = 1.0 if name == "1" else -1.0          # even forcing: even lag; odd: odd
    assert np.max(np.abs(kb - sign * kb[::-1])) <= 1e-10 * np.max(np.abs(kb))   # measured 2e-12


def test_reflection_reverses_speed():
    r"""Forcing :math:`\kappa_0(1-s,t)`: the orbit is the mirror image traversed backwards,
    :math:`\bar\kappa'(s,t)=\bar\kappa(1-s,t)`, and its speed along its own
    :math:`\mathbf e_t(0,0)` is exactly :math:`-\mathbf D\cdot\mathbf e_t(1,0)/T` of the
    original (rotation-free orbit), i.e. :math:`-U` up to the :math:`O(\varepsilon)` angle
    between the two end tangents: :math:`U'+U=\mathbf D\cdot(\mathbf e_t(0,0)-\mathbf
    e_t(1,0))/T` (measured 0.16 |U| at an end-tangent angle of 0.74 rad), asserted to the same
    1e-6 |U| as the prediction (``mean_speed`` is :math:`\mathbf D\cdot\mathbf e_t(0,0)/T`
    here, to round-off)."""
    case = get_case("7")
    pc, sol = _solve("7", 16, 16)
    pc2, sol2 = _solve(case.forcing.reflected(), 16, 16)
    assert sol.converged and sol2.converged
    kb, kb2 = sol.orbit["kappa_bar"], sol2.orbit["kappa_bar"]
    assert np.max(np.abs(kb2 - kb[::-1])) <= 1e-12 * np.max(np.abs(kb))
    p0 = pc.problem.forcing_data([0.0])[:, 0]
    th = pc.problem.shape(kb[:, 0], 0.0, p0)["theta"]
    e0, e1 = (np.array([math.cos(a), math.sin(a)]) for a in (th[0], th[-1]))
    D = np.array(sol.outputs["displacement_per_period"]) / pc.problem.period
    U, U2 = sol.outputs["mean_speed"], sol2.outputs["mean_speed"]
    assert abs(U - D @ e0) <= 1e-12 * abs(U)
    assert abs(U2 + D @ e1) <= 1e-6 * abs(U)   # discretisation of theta0(t); measured 1e-7
    assert U2 * U < 0 and abs((U2 + U) - D @ (e0 - e1)) <= 1e-6 * abs(U)


def test_single_harmonic_orbits_do_not_rotate():
    """kappa0(t + T/2) = -kappa0(t) for one harmonic: the second half period is the mirror of
    the first, so the rotation per period vanishes (to round-off)."""
    sol = _solve("7", 16, 16)[1]
    assert sol.converged and abs(sol.outputs["rotation_per_period"]) < 1e-12


# -------------------------------------------------------------------------------------------
# the orbit is periodic under an independent integrator; solver paths and failures
# -------------------------------------------------------------------------------------------
def test_orbit_is_periodic_under_idas():
    """Integrate the same semi-discrete DAE (SUNDIALS IDAS, BDF, rtol 1e-10) over one period
    from the collocated state at t = 0: it returns to it, and the basepoint displacement
    matches the collocation's."""
    pc, sol = _solve("6", 12, 32)
    assert sol.converged
    prob = pc.problem
    T, w = prob.period, prob.forcing.omega
    x, z, tt = ca.SX.sym("x", prob.nx), ca.SX.sym("z", prob.nz), ca.SX.sym("t")
    P0 = prob.forcing_data([0.0])[:, 0]
    Pq = prob.forcing_data([T / 4])[:, 0]               # single harmonic: p(t) = P0 cos + Pq sin
    ode, alg = prob.dae()(x, z, P0 * ca.cos(w * tt) + Pq * ca.sin(w * tt))
    F = ca.integrator("F", "idas", {"x": x, "z": z, "t": tt, "ode": ode, "alg": alg}, 0.0, [T],
                      {"reltol": 1e-10, "abstol": 1e-13, "calc_ic": True})
    m = prob.n_kappa
    x0 = np.concatenate([sol.orbit["kappa_bar"][:, 0], [0.0, 0.0, 0.0]])
    out = F(x0=x0, z0=sol.orbit["tau_bar"][:, 0])
    xT = np.asarray(out["xf"]).ravel()
    scale = np.max(np.abs(x0[:m]))
    assert np.max(np.abs(xT[:m] - x0[:m])) <= 1e-6 * scale
    Db = np.array(sol.outputs["basepoint_displacement_per_period"])
    assert np.max(np.abs(xT[m + 1:] - Db)) <= 1e-5 * abs(Db[0])


@pytest.mark.parametrize("hessian", ["zero", "limited-memory"])
def test_ipopt_agrees_with_newton(hessian):
    """IPOPT on the feasibility NLP, with the (exact) zero Hessian -- the default -- and with
    IPOPT's limited-memory quasi-Newton, against Newton on the same square system."""
    pc = _build("7", 12, 8)
    a = pc.solve("newton", 1.0)
    b = pc.solve("ipopt", 1.0, hessian=hessian)
    assert a.converged and b.converged, (a.return_status, b.return_status)
    assert b.iterations <= 10
    assert abs(a.outputs["mean_speed"] - b.outputs["mean_speed"]) <= 1e-10 * abs(a.outputs["mean_speed"])


def test_ipopt_rejects_unknown_hessian():
    pc = _build("7", 12, 8)
    with pytest.raises(ValueError, match="hessian"):
        pc.solve("ipopt", 1.0, hessian="exact")


@pytest.mark.parametrize("solver", ["newton", "ipopt"])
def test_failing_solve_is_flagged(solver):
    """max_iter = 1 without continuation: the status says so; numbers are present but flagged."""
    pc = _build("7", 12, 8)
    sol = pc.solve(solver, 1.0, continuation=False, max_iter=1)
    assert sol.status == "failed" and not sol.converged
    assert sol.constraint_violation > sol.tolerance or sol.return_status not in ("success",)
    assert math.isfinite(sol.outputs["mean_speed"]) and sol.iterations <= 1


def test_continuation_reaches_the_target_amplitude():
    pc = _build("6", 12, 8)
    sol = pc.solve("newton", 4.0, max_iter=3)     # direct solve needs 4 iterations: continues
    assert sol.converged and sol.continuation[0]["status"] == "failed"
    assert sol.continuation[-1]["amplitude"] == 4.0 and len(sol.continuation) >= 5
    direct = pc.solve("newton", 4.0)
    assert abs(direct.outputs["mean_speed"] - sol.outputs["mean_speed"]) <= 1e-10 * abs(direct.outputs["mean_speed"])


def test_cli_json_and_errors(capfd):
    assert main(["periodic", "6", "--n", "10", "--intervals", "6", "--json"]) == 0
    out = json.loads(capfd.readouterr().out)
    for key in ("status", "iterations", "mean_speed", "displacement_per_period",
                "rotation_per_period", "work_per_period", "constraint_violation", "wall_time_s",
                "case", "n", "intervals", "degree", "scheme"):
        assert key in out
    assert out["status"] == "success" and out["success"] is True
    assert main(["periodic", "6", "--n", "3"]) == 2
    assert main(["periodic", "nope"]) == 2
    assert main(["periodic", "6", "--scheme", "euler"]) == 2
    err = capfd.readouterr().err
    assert err.count("rftbench: error:") == 3


# -------------------------------------------------------------------------------------------
# contraction rate and cross-check against a time-stepper
# -------------------------------------------------------------------------------------------
def test_decay_rate_tends_to_lambda1():
    r"""Spectral abscissa of the linearised shape operator along the orbit -> -lambda_1 as
    eps -> 0 (Thm. ``thm:periodic``, eq. ``per_conv``), N = 16, K = 8.  At eps = 1e-3 the
    orbit-mean is -lambda_1 to 1e-6 relative and constant along the orbit to 1e-4; the shift
    :math:`\mu(\varepsilon)+\lambda_1` is negative (faster contraction) and quadratic in
    :math:`\varepsilon` (even, as the Floquet exponent): least-squares exponent over eps =
    0.125..1 within 2 +- 0.15 (measured shifts -0.0893, -0.357, -1.418, -5.550: exponent 1.98;
    1.1 % of lambda_1 at case 6's eps = 1), and the eps = 0.125 coefficient
    :math:`(\mu+\lambda_1)/\varepsilon^2` equals the eps = 1e-3 one to 0.5 % (measured -5.712
    and -5.715)."""
    from rftbench.eigen import eigenvalues

    lam1 = float(eigenvalues(1)[0])
    pc = _build("6", 16, 8)
    small = pc.decay_rates(pc.solve("newton", 1e-3).w, 1e-3)
    assert abs(small["mean"] + lam1) <= 1e-6 * lam1 and small["max"] - small["min"] <= 1e-4 * lam1
    eps = [0.125, 0.25, 0.5, 1.0]
    shift = []
    for e in eps:
        sol = pc.solve("newton", e)
        assert sol.converged
        shift.append(pc.decay_rates(sol.w, e)["mean"] + lam1)
    assert all(d < 0 for d in shift), shift
    assert abs(_slope(eps, -np.array(shift)) - 2.0) <= ORDER_WINDOW, shift
    c0 = (small["mean"] + lam1) / 1e-6
    assert abs(shift[0] / eps[0] ** 2 / c0 - 1.0) <= 5e-3, (shift[0] / eps[0] ** 2, c0)


@pytest.mark.parametrize("name", ["6", "7"])
def test_cross_check_with_time_stepper(name):
    r"""|displacement per period| of the orbit vs the time-stepper ``method_a`` (second order in
    space, IDAS rtol 1e-11) from the straight fibre, period [2, 3] (after the transient, which
    decays like :math:`e^{-\lambda_1 t}`), Richardson-extrapolated from N = 64, 128.  The
    modulus is frame-independent (the orbit does not rotate).  Tolerance in units of the
    extrapolation's error: its difference from the N = 32, 64 extrapolation.  Measured
    (cases 6 / 7): agreement 1.0e-8 / 8.7e-8 relative against that estimate's 2.3e-7 / 2.0e-6
    (margin >= 20x).  At rtol 1e-9 the time error alone is 3-7e-7 relative: too coarse."""
    case = get_case(name)
    sol = _solve(name, 24, 32)[1]
    assert sol.converged
    D = np.hypot(*sol.outputs["displacement_per_period"])
    mags = []
    for n in (32, 64, 128):
        F = MethodA(n, case.params, case.forcing)
        tr = F.solve(case.shape, (0.0, 3.0), t_eval=np.array([2.0, 3.0]), rtol=1e-11)
        assert tr.success, tr.message
        mags.append(np.linalg.norm(tr.x0[1] - tr.x0[0]))
    coarse, rich = (m2 + (m2 - m1) / 3.0 for m1, m2 in zip(mags, mags[1:]))
    assert abs(rich - D) <= abs(rich - coarse), (mags, rich, D)


@pytest.mark.parametrize("name", ["6", "7"])
def test_orbit_agrees_with_time_stepper(name):
    r"""The orbit itself, not only its speed: the collocated curvature
    :math:`\kappa=\bar\kappa+\kappa_0` (Chebyshev N = 24, spectral; K = 64) against ``method_a``
    from the straight fibre over the period [2, 3] (after the transient), at method_a's nodes
    and every distinct orbit time, Richardson-extrapolated from N = 64, 128 (order 2).
    Measured max difference relative to max |kappa|: 2e-4 (N = 128) and 3.7e-9 / 6.5e-10
    extrapolated (128/256; cases 6 / 7); asserted 1e-6 (issue 4: orbits agree to 1e-6)."""
    c = get_case(name)
    pc, sol = _solve(name, 24, 64)
    assert sol.converged
    t = sol.orbit["t"]
    keep = (t < pc.problem.period - 1e-12) & np.concatenate([[True], np.diff(t) > 1e-12])
    tt, kb = t[keep], sol.orbit["kappa_bar"][:, keep]
    kap = {}
    for n in (64, 128):
        tr = MethodA(n, c.params, c.forcing).solve(
            c.shape, (0.0, 3.0), t_eval=np.concatenate([[0.0], 2.0 + tt]), rtol=1e-11)
        assert tr.success, tr.message
        kap[n] = (tr.raw.s_kappa, tr.raw.kappa[1:])
    s = kap[64][0]
    np.testing.assert_allclose(kap[128][0][::2], s, atol=1e-15)      # nested nodes
    ext = kap[128][1][:, ::2] + (kap[128][1][:, ::2] - kap[64][1]) / 3.0
    k_coll = (pc.problem.space.kappa_matrix(0, targets=s) @ kb).T + c.forcing.kappa0(s[None, :], tt[:, None])
    rel = np.max(np.abs(ext - k_coll)) / np.max(np.abs(k_coll))
    assert rel <= 1e-6, rel


def test_forcing_data_is_linear_in_modal_coefficients():
    """Design hook for optimising the forcing: p(t) = Pc(t) a - Ps(t) b (eigenmode basis)."""
    from rftbench.model import Eigenmode, eigenmode_forcing

    rng = np.random.default_rng(7)
    a, b = rng.standard_normal(3), rng.standard_normal(3)
    forcing = eigenmode_forcing(a[None, :], b[None, :])
    prob = PeriodicFilamentProblem(forcing, get_case("6").params, 12)
    Pc, Ps = prob.forcing_basis([Eigenmode(k) for k in (1, 2, 3)])
    for t in (0.0, 0.3, 0.71):
        ref = prob.forcing_data([t])[:, 0]
        assert np.max(np.abs(Pc(t) @ a - Ps(t) @ b - ref)) <= 1e-12 * np.max(np.abs(ref))


def test_periodic_check_rtol():
    """The report's collocation-vs-method_a check (periodic section) bounds method_a's error by
    its Richardson correction over N = 100, 200, a space error: at the section's IDAS tolerance
    the time error (against a 10x tighter run) must be far below that correction. Case 7, the
    tightest of the Table cases (rtol 1e-7: 6.8e-6 against a correction of 2.3e-6)."""
    from rftbench.api import simulate
    from rftbench.diagnostics import richardson
    from rftbench.report.compute.periodic import TS_NS, TS_RTOL, _displacement_magnitude

    def mag(n, rtol):
        r = simulate("7", "method_a", n, t_end=10.0, window=(5.0, 10.0), rtol=rtol, trajectory=True)
        assert r.status == "success", r.message
        return _displacement_magnitude(r.arrays)

    coarse, fine = mag(TS_NS[0], TS_RTOL), mag(TS_NS[1], TS_RTOL)
    correction = abs(richardson(coarse, fine, 2.0) - fine)
    time_error = abs(fine - mag(TS_NS[1], TS_RTOL / 10))
    assert time_error < 0.1 * correction, (time_error, correction)
