r"""The Moreau formulations (``moreau``: eq. ``moreau`` at the midpoints as printed;
``moreau_links``: the N-link model of Moreau, Giraldi & Gadêlha).

The generic battery (``tests/verification/test_formulations.py``) checks the declared orders;
here: the banded step system against a dense assembly, the correspondence with the peer
model's equations in its own units, convergence to ``method_a``'s converged values on the
Appendix semicircle, the linearised decay rate, ``moreau_links``' exact discrete energy
identity, bad input and a failure mid-run.  (Case 6 against ``method_a`` and the periodic
orbit: the battery's swimming checks, ``tests/verification/test_verify_builtin.py``.)  (The fixed-step time order on the shape is
``tests/verification/test_formulations.py::test_time_order_fixed_step_method_a_wave``.)
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from rftbench import diagnostics as dg
from rftbench._util import InputError
from rftbench.cases import get_case
from rftbench.formulations import FORMULATIONS
from rftbench.formulations.method_a import MethodA
from rftbench.formulations.moreau import MoreauLinks, MoreauPrinted, dense_rates
from rftbench.model import Params, zero_forcing

VARIANTS = [MoreauPrinted, MoreauLinks]
IDS = [c.name for c in VARIANTS]


def test_registered():
    assert FORMULATIONS["moreau"] is MoreauPrinted
    assert FORMULATIONS["moreau_links"] is MoreauLinks


@pytest.mark.parametrize("cls", VARIANTS, ids=IDS)
def test_banded_system_matches_dense_assembly(cls):
    """The block system (auxiliary node velocities, tail forces and torques) gives the rates
    of the dense (N+2) x (N+2) system written with the cumulative sums, and its storage is
    O(N): the band does not grow with N."""
    c = get_case("wave")
    rng = np.random.default_rng(3)
    where = "midpoints" if cls is MoreauPrinted else "joints"
    bands = set()
    for n in (8, 33, 64):
        F = cls(n, c.params, c.forcing)
        th = F._initial_theta(c.shape) + 0.1 * rng.standard_normal(n)
        V0, om = F.rates(th, 0.3)
        d0, dom = dense_rates(th, 0.3, c.forcing, c.params.gamma, where)
        scale = np.max(np.abs(dom))
        # the system's condition grows like N^4: compare in units of eps N^4 |rates|
        tol = 100 * np.finfo(float).eps * n**4 * scale
        assert np.max(np.abs(om - dom)) <= tol and np.max(np.abs(V0 - d0)) <= tol
        p = F._pattern()
        bands.add(p["band"])
        assert p["flat"].size <= 40 * n
    assert len(bands) == 1, bands


def _peer_rates(theta, xy0, gamma_p, n):
    r"""Rates of the peer's N-link model in *its* units, from its equations as written in the
    paper/code of Moreau, Giraldi & Gadêlha (an independent transcription for this test):
    links of unit length, drag :math:`-(\gamma_p tt^T+nn^T)v` per length, the two force rows and
    the N torque rows (about the start of link i, of links i..N) times
    :math:`(\mathrm{Sp}_c/N)^4` with :math:`\mathrm{Sp}_c=1`, right-hand sides 0 (force, total
    torque) and the relative angles :math:`\alpha_i=\theta_i-\theta_{i-1}` (joint rows)."""
    t = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    nn = np.stack([-t[:, 1], t[:, 0]], axis=1)
    X = np.asarray(xy0, float) + np.concatenate([np.zeros((1, 2)), np.cumsum(t, axis=0)])
    # unknowns q = (xdot_0, ydot_0, thetadot_1..N); start velocity of link k in q
    J = np.zeros((n, 2, n + 2))
    J[:, 0, 0] = J[:, 1, 1] = 1.0
    for k in range(1, n):
        J[k] = J[k - 1] + nn[k - 1][:, None] * np.eye(n + 2)[2 + k - 1][None, :]
    W = np.eye(n + 2)[2:]                                          # thetadot_k rows
    drag = gamma_p * t[:, :, None] * t[:, None, :] + nn[:, :, None] * nn[:, None, :]
    force = -np.einsum("kab,kbq->kaq", drag, J) - 0.5 * nn[:, :, None] * W[:, None, :]
    own = (-0.5 * np.einsum("ka,kaq->kq", nn, J) - W / 3.0)          # torque about link start
    rows = [force.sum(axis=0)[0], force.sum(axis=0)[1]]
    for i in range(n):
        arm = X[i:n] - X[i]
        rows.append(own[i:].sum(axis=0)
                    + (arm[:, 0, None] * force[i:, 1] - arm[:, 1, None] * force[i:, 0]).sum(axis=0))
    A = np.array(rows) / n**4
    rhs = np.concatenate([[0.0, 0.0, 0.0], np.diff(theta)])
    return np.linalg.solve(A, rhs)


def test_links_reproduce_peer_model_at_sp1_and_drag_ratio_half():
    r"""``moreau_links`` with :math:`\gamma=1` gives the peer's rates with drag ratio
    :math:`\gamma_p=1/2` and :math:`\mathrm{Sp}_c=1` (positions scaled by the link length
    :math:`1/N`, the same time), on a random shape; another drag ratio does not match."""
    rng = np.random.default_rng(11)
    n = 12
    theta = np.cumsum(0.3 * rng.standard_normal(n))
    F = MoreauLinks(n, Params(gamma=1.0), zero_forcing(2 * math.pi))
    V0, om = F.rates(theta, 0.0)
    ours = np.concatenate([V0, om])
    peer = _peer_rates(theta, (0.0, 0.0), 0.5, n)
    peer[:2] /= n                                     # link lengths -> filament length 1
    assert np.max(np.abs(ours - peer)) <= 1e-9 * np.max(np.abs(peer))
    other = _peer_rates(theta, (0.0, 0.0), 1.0 / 3.0, n)
    other[:2] /= n
    assert np.max(np.abs(ours - other)) > 1e-2 * np.max(np.abs(peer))


#: semicircle relaxation (Appendix app:num): t, quantities
SEMI_T = (0.004, 0.01)


def _semicircle_quantities(tr):
    r""":math:`\int\kappa^2` and :math:`1-|\mathbf X(1)-\mathbf X(0)|` at ``SEMI_T``."""
    return np.concatenate([2 * dg.elastic_energy(tr)[1:], 1 - dg.end_to_end(tr)[1:]])


@pytest.fixture(scope="module")
def semicircle_reference():
    """``method_a`` at N = 128 and 256 (rtol = 1e-9), Richardson-extrapolated at its second
    order (measured: int kappa^2(0.004) 0.2129720 from N = 128, 256 and from 256, 512 at
    rtol 1e-10, within 1e-7 relative; the errors asserted below are >= 8e-4)."""
    c = get_case("semicircle")
    v = []
    for n in (128, 256):
        tr = MethodA(n, c.params, c.forcing).solve(c.shape, (0.0, SEMI_T[-1]),
                                                   t_eval=(0.0,) + SEMI_T, rtol=1e-9)
        assert tr.success, tr.message
        v.append(_semicircle_quantities(tr))
    return v[1] + (v[1] - v[0]) / 3.0


@pytest.mark.parametrize("cls", VARIANTS, ids=IDS)
def test_semicircle_converges_to_method_a(cls, semicircle_reference):
    r"""Appendix semicircle (kappa0 = 0): :math:`\int\kappa^2` and the end-to-end deficit at
    t = 0.004, 0.01, N = 10, 20, 40, converge to ``method_a``'s converged values (fixture) at
    second order: each halving of 1/N divides every relative error by 2^(2 +- 0.35)
    (three levels: a convergence check, the declared order is fitted over five levels in the
    generic battery).  Measured (rtol 1e-10, atol 1e-13): ``moreau`` 6.3e-2 -> 1.5e-2 -> 3.5e-3
    (kappa^2 at 0.004), ``moreau_links`` 1.6e-2 -> 3.7e-3 -> 8.1e-4."""
    c = get_case("semicircle")
    errs = []
    for n in (10, 20, 40):
        tr = cls(n, c.params, c.forcing).solve(c.shape, (0.0, SEMI_T[-1]),
                                               t_eval=(0.0,) + SEMI_T, rtol=1e-8, atol=1e-11)
        assert tr.success, tr.message
        errs.append(np.abs(_semicircle_quantities(tr) / semicircle_reference - 1.0))
    errs = np.array(errs)
    orders = np.log2(errs[:-1] / errs[1:])
    assert np.all(np.abs(orders - 2.0) <= 0.35), (cls.name, errs, orders)


@pytest.mark.parametrize("cls", VARIANTS, ids=IDS)
def test_linearised_lambda1_converges_at_second_order(cls):
    r"""The slowest decay rate of the semi-discrete system linearised about a straight fibre
    (eigenvalues of the finite-difference Jacobian of :meth:`rates`, kappa0 = 0) converges to
    :math:`\lambda_1=\xi_1^4` at least at second order (every level >= 1.8, the last one
    2 +- 0.2 between N = 16, 32, 64); one eigenvalue is the rigid rotation (zero), none is
    positive.  Measured relative errors: ``moreau_links`` 1.15e-5, 6.6e-7, 1.7e-7 (orders
    4.1, 1.96: the leading error nearly cancels at N = 16); ``moreau`` 6.1e-3, 1.5e-3, 3.8e-4
    (exact 500.5639)."""
    from rftbench.eigen import eigenvalues

    lam1 = float(eigenvalues(1)[0])
    errs = []
    for n in (16, 32, 64):
        ev = _linearised_rates(cls, n)
        assert abs(ev[0]) <= 1e-6 * abs(ev[1]) and ev[1] < 0, ev[:3]
        errs.append(abs(-ev[1] / lam1 - 1.0))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders >= 1.8) and abs(orders[-1] - 2.0) <= 0.2, (cls.name, errs, orders)


def _linearised_rates(cls, n):
    """Eigenvalues (real parts, descending) of the finite-difference Jacobian of the angle
    rates about a straight fibre, kappa0 = 0."""
    F = cls(n, Params(), zero_forcing(2 * math.pi))
    th0, e = np.zeros(n), 1e-6
    J = np.empty((n, n))
    for i in range(n):
        d = np.zeros(n)
        d[i] = e
        J[:, i] = (F.rates(th0 + d, 0.0)[1] - F.rates(th0 - d, 0.0)[1]) / (2 * e)
    return np.sort(np.linalg.eigvals(J).real)[::-1]


def test_printed_closure_error_constant_depends_on_the_parity_of_n():
    r"""``moreau``'s midpoint rows split the links into two sub-chains (class notes): both
    parities converge at second order, odd N with a larger constant, and the class declares
    the parity its order ladders must use (``n_parity``, read by the report's Appendix
    check, which fitted N = 25, 50, 100 before: LS orders 3.74 semicircle, 5.11 wave, quick
    report, instead of 2).  Measured
    :math:`N^2\,|\lambda_1^N/\lambda_1-1|`: 1.55, 1.55 at N = 16, 32; 6.05, 6.15 at N = 15,
    31; ``moreau_links`` has no such split (its ratio odd/even is 1 within 10 %)."""
    from rftbench.eigen import eigenvalues
    from rftbench.report.context import parity_n

    lam1 = float(eigenvalues(1)[0])

    def const(cls, n):
        return n * n * abs(-_linearised_rates(cls, n)[1] / lam1 - 1.0)

    even = [const(MoreauPrinted, n) for n in (16, 32)]
    odd = [const(MoreauPrinted, n) for n in (15, 31)]
    # second order within each parity: the constant is flat to 10 %
    assert abs(even[1] / even[0] - 1) < 0.1 and abs(odd[1] / odd[0] - 1) < 0.1, (even, odd)
    assert odd[0] > 3 * even[0], (even, odd)
    links = [const(MoreauLinks, n) for n in (31, 32)]
    assert abs(links[0] / links[1] - 1) < 0.1, links
    assert MoreauPrinted.n_parity == "even" and getattr(MoreauLinks, "n_parity", None) is None
    assert [parity_n(MoreauPrinted, n) for n in (25, 50, 100, 200)] == [26, 50, 100, 200]
    assert [parity_n(MoreauLinks, n) for n in (25, 50)] == [25, 50]


def _energy_rates_residual(cls, n):
    r""":math:`(dE/dt+D)/D` of the semi-discrete system from its own rates (no time
    differences), passive, on the smooth shape :math:`\theta=3\sin2s+s^2/2` (incompatible ends:
    large rates): :math:`E=\frac h2\sum_j\kappa_j^2`, :math:`dE/dt=\sum_j\kappa_j
    (\omega_{j+1}-\omega_j)`, :math:`D` the exact link integral of the linear velocity."""
    F = cls(n, Params(), zero_forcing(2 * math.pi))
    h = 1.0 / n
    s = (np.arange(n) + 0.5) * h
    th = 3 * np.sin(2 * s) + 0.5 * s ** 2
    V0, om = F.rates(th, 0.0)
    et = np.stack([np.cos(th), np.sin(th)], axis=1)
    en = np.stack([-et[:, 1], et[:, 0]], axis=1)
    V = np.concatenate([V0[None], V0[None] + h * np.cumsum(om[:, None] * en, axis=0)])
    g = 0.5                                                     # gamma / (1 + gamma), gamma = 1

    def q(u, v):
        return np.sum(u * v, axis=1) - g * np.sum(u * et, axis=1) * np.sum(v * et, axis=1)

    a, b = V[:-1], V[1:]
    D = h * np.sum((q(a, a) + q(a, b) + q(b, b)) / 3.0)
    dE = float(np.sum(n * np.diff(th) * np.diff(om)))
    return (dE + D) / D


def test_links_discrete_energy_identity_is_exact_printed_is_not():
    """``moreau_links`` declares ``energy_identity_exact`` (derivation in its docstring): from
    its rates the identity holds to round-off (measured 5.6e-16, 1.0e-15 at N = 16, 64);
    ``moreau``'s does not (6.7e-2, 0.82 on the same shape), so the measure discriminates."""
    assert MoreauLinks.energy_identity_exact and not MoreauPrinted.energy_identity_exact
    for n in (16, 64):
        assert abs(_energy_rates_residual(MoreauLinks, n)) <= 1e-13
        assert abs(_energy_rates_residual(MoreauPrinted, n)) >= 1e-2


def test_battery_rejects_a_false_exactness_declaration():
    """The battery's check for a declared exact identity can fail: ``moreau`` declared exact
    (an unregistered subclass) FAILs it (residual decays in N: max/min 16.6; denser samples do
    not lower it: 1.22), while its own declaration (an order in N) passes."""
    from rftbench.testing import check_formulation

    class Claimed(MoreauPrinted):
        energy_identity_exact = True

    row = check_formulation(Claimed, quick=True, only=["energy identity"]).row("energy identity")
    assert not row.passed and "declared exact" in row.detail, row


@pytest.mark.parametrize("cls", VARIANTS, ids=IDS)
def test_bad_input_is_one_line(cls):
    c = get_case("wave")
    with pytest.raises(InputError, match="N must be >= 4") as e:
        cls(3, c.params, c.forcing)
    assert "\n" not in str(e.value)
    F = cls(8, c.params, c.forcing)
    for kw, frag in (({"dt": -1.0}, "dt must be > 0"), ({"rtol": 0.0}, "rtol must be > 0"),
                     ({"rtol": float("nan")}, "rtol")):
        with pytest.raises(InputError, match=frag) as e:
            F.solve(c.shape, (0.0, 0.01), **kw)
        assert "\n" not in str(e.value)


@pytest.mark.parametrize("cls", VARIANTS, ids=IDS)
def test_cli_bad_input_exit_2(cls, capsys):
    from rftbench.cli import main

    rc = main(["simulate", "wave", "--method", cls.name, "--n", "3"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "N must be" in err


@pytest.mark.parametrize("mode", ["dt", "rtol"])
@pytest.mark.parametrize("cls", VARIANTS, ids=IDS)
def test_failure_mid_run_returns_status_and_partial_trajectory(cls, mode, monkeypatch):
    """A failure mid-run: ``status -1``, a message, and the samples reached before it (a
    prefix of ``t_eval``).  Fixed step: a singular step system after 30 solves; adaptive
    (IDAS): a step budget of 20 (IDAS returns nothing of a failed call: the prefix is t0)."""
    c = get_case("wave")
    F = cls(16, c.params, c.forcing)
    te = np.linspace(0.0, 0.01, 11)
    if mode == "dt":
        real = F._solve_banded
        calls = {"n": 0}

        def failing(system, t):
            calls["n"] += 1
            if calls["n"] > 30:
                band, ab, rhs = system
                ab[:] = 0.0                                     # exactly singular
            return real(system, t)

        monkeypatch.setattr(F, "_solve_banded", failing)
        tr = F.solve(c.shape, (0.0, 0.01), t_eval=te, dt=1e-4)
        assert "singular" in tr.message and tr.t.size > 1
    else:
        F.max_steps = 20
        tr = F.solve(c.shape, (0.0, 0.01), t_eval=te, rtol=1e-6)
        assert "too many steps" in tr.message, tr.message
    assert tr.status == -1 and not tr.success
    assert 1 <= tr.t.size < te.size
    np.testing.assert_array_equal(tr.t, te[:tr.t.size])
    assert tr.X.shape == (tr.t.size, 17, 2) and np.all(np.isfinite(tr.X))
