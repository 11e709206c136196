r"""Sharper tests of :mod:`rftbench.collocation.floquet` (issue 13, mutation testing).

The cheap pre-existing checks of ``tests/verification/test_floquet.py`` run at
:math:`\varepsilon=0` (zero orbit, constant operator), where the Magnus nodes and the
collocation polynomial between nodes do not matter; the checks at :math:`\varepsilon\ne0`
take 5-8 s each.  Here: one continuous exponent at :math:`\varepsilon=1` against a second
method, planted step matrices with a closed-form product, the Lagrange basis on polynomials,
and the closed-form discrete exponent against the written-out Padé approximant.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from rftbench._util import InputError, quiet_c_output
from rftbench.cases import get_case
from rftbench.collocation import Collocation, PeriodicCollocation, PeriodicFilamentProblem
from rftbench.collocation import floquet as fq

#: case 6, eps = 1, N = 12, K = 16: the continuous leading exponent by a second method
#: (``scipy.integrate.solve_ivp`` Radau of the shifted variational equation; the constant
#: ``MU_CASE6_RADAU`` of tests/verification/test_floquet.py), and that file's measured
#: difference of the S = 8 and S = 16 Magnus values (5.9e-5), the S = 16 value's error bound
MU_CASE6_RADAU = -506.115763
S16_BOUND = 5.9e-5


def _pc(n, K, d=3, scheme="radau"):
    c = get_case("6")
    return PeriodicCollocation(PeriodicFilamentProblem(c.forcing, c.params, n), Collocation(K, d, scheme))


def test_continuous_exponent_of_case6_against_a_second_method():
    r"""Case 6 at :math:`\varepsilon=1` (N = 12, K = 16, S = 16 Magnus steps per interval):
    the leading exponent equals the implicit Runge-Kutta value within the S = 16 error; the
    report carries its resolution and :math:`T\mu/\ln10`."""
    pc = _pc(12, 16)
    with quiet_c_output():
        sol = pc.solve("newton", 1.0)
    assert sol.converged
    r = fq.period_map_exponents(pc, sol.w, 1.0, substeps=16, n_exponents=1, discrete=False)
    assert abs(r["floquet_exponent"] - MU_CASE6_RADAU) <= S16_BOUND
    assert (r["n"], r["intervals"], r["degree"], r["collocation_scheme"], r["substeps"]) == (
        12, 16, 3, "radau", 16)
    assert r["floquet_log10_multiplier"] == pytest.approx(r["floquet_exponent"] / math.log(10.0), rel=1e-14)
    assert "discrete" not in r and r["period"] == pytest.approx(1.0, rel=1e-15)


def test_magnus_steps_are_exact_for_a_commuting_quadratic_generator(monkeypatch):
    r"""Planted generator :math:`A(t)=t^2B`, :math:`B=\mathrm{diag}(-1,-2)` (commuting), on a
    stand-in transcription (K = 3 intervals of h = 0.5, S = 2 substeps): the commutator-free
    Magnus pair at the Gauss nodes :math:`\tfrac12\mp\tfrac{\sqrt3}6` integrates
    :math:`\int t^2` exactly, so each step is :math:`\exp(B\,(t_1^3-t_0^3)/3)`."""
    class _Problem:
        n_kappa = 2

        @staticmethod
        def forcing_data(t):
            return np.asarray(t, dtype=float)[None, :]          # p(t) = t

    class _PC:
        K, h, nx, problem = 3, 0.5, 2, _Problem()

    B = np.diag([-1.0, -2.0])
    monkeypatch.setattr(fq, "_orbit_between_nodes", lambda pc, w, tau: np.zeros((pc.nx, pc.K, len(tau))))
    monkeypatch.setattr(fq, "shape_operator", lambda problem, X, P: P[0][:, None, None] ** 2 * B)
    mats = fq.continuous_transition_matrices(_PC(), None, 1.0, substeps=2)
    assert mats.shape == (6, 2, 2)
    for i, M in enumerate(mats):
        t0, t1 = 0.25 * i, 0.25 * (i + 1)
        exact = np.diag(np.exp(np.diag(B) * (t1 ** 3 - t0 ** 3) / 3))
        assert np.max(np.abs(M - exact)) <= 1e-14, (i, M, exact)


def test_substeps_validated():
    pc = _pc(8, 4)
    assert fq.continuous_transition_matrices(pc, np.zeros(pc.nw), 0.0, substeps=1).shape == (4, 7, 7)
    for bad in (0, -1, 1.5):
        with pytest.raises(InputError, match=f"^substeps must be a positive integer, got {bad!r}$"):
            fq.continuous_transition_matrices(pc, np.zeros(pc.nw), 0.0, substeps=bad)


def test_exponents_of_planted_steps():
    r"""Steps :math:`\Phi_0=\mathrm{diag}(2,1/2)`, :math:`\Phi_1=\mathrm{diag}(3,1/4)` over
    :math:`T=2`: the product is :math:`\mathrm{diag}(6,1/8)`, so :math:`\mu_1=\ln6/2`,
    :math:`\mu_2=-\ln8/2`, both reliable (:math:`\min_k\ln|R_{22}/R_{11}|=\ln(1/12)`), the
    leading multiplier positive; the product is rescaled by its Frobenius norm after each
    step: ``log_scale`` :math:`=\ln\|\Phi_0\|_F+\ln\|\Phi_1\Phi_0\|_F/\|\Phi_0\|_F`
    :math:`=\ln\sqrt{36+1/64}`."""
    mats = np.array([np.diag([2.0, 0.5]), np.diag([3.0, 0.25])])
    r = fq.exponents_from_steps(mats, 2.0, n_exponents=2)
    assert r["leading"] == pytest.approx(math.log(6.0) / 2, rel=1e-14)
    assert np.allclose(r["exponents"], [math.log(6.0) / 2, -math.log(8.0) / 2], rtol=1e-14, atol=0)
    assert r["reliable"].tolist() == [True, True] and r["leading_sign"] == 1.0
    assert r["log_scale"] == pytest.approx(0.5 * math.log(36.0 + 1.0 / 64.0), rel=1e-14)
    neg = fq.exponents_from_steps(np.array([np.diag([-2.0, 0.5])]), 1.0)
    assert neg["leading_sign"] == -1.0 and neg["leading"] == pytest.approx(math.log(2.0), rel=1e-14)


def test_lagrange_values_reproduce_polynomials():
    r"""``L[i, r]`` :math:`=L_r(\tau_i)` on the nodes :math:`\{0,\tau_1..\tau_3\}` of Radau
    d = 3 interpolates every cubic exactly and is the identity at the nodes."""
    nodes = Collocation(4, 3, "radau").tau
    tau = np.array([0.0, 0.13, 0.5, 0.87, 1.0])
    L = fq._lagrange_values(nodes, tau)
    cubic = lambda x: 2.0 - x + 3.0 * x ** 2 - 0.5 * x ** 3      # noqa: E731
    assert np.max(np.abs(L @ cubic(nodes) - cubic(tau))) <= 1e-14
    assert np.max(np.abs(fq._lagrange_values(nodes, nodes) - np.eye(4))) <= 1e-14


def test_discrete_exponent_closed_form_is_the_pade_product():
    r"""At :math:`\varepsilon=0`: :math:`\frac KT\max_k\log|R(-h\lambda_k^{(N)})|` with
    :math:`R` the (2, 3) Padé approximant of Radau IIA d = 3 written out,
    :math:`R(z)=\frac{1+2z/5+z^2/20}{1-3z/5+3z^2/20-z^3/60}`, equals the product of the
    discrete transition matrices (N = 10, K = 8)."""
    pc = _pc(10, 8)
    lam = fq.discrete_shape_eigenvalues(pc.problem).real
    z = -pc.h * lam
    R = (1 + 2 * z / 5 + z ** 2 / 20) / (1 - 3 * z / 5 + 3 * z ** 2 / 20 - z ** 3 / 60)
    closed = pc.K * np.max(np.log(np.abs(R))) / pc.problem.period
    assert fq.discrete_exponent_closed_form(pc) == pytest.approx(closed, rel=1e-12)
    prod = fq.exponents_from_steps(fq.discrete_transition_matrices(pc, np.zeros(pc.nw), 0.0),
                                   pc.problem.period, n_exponents=1)["leading"]
    assert prod == pytest.approx(closed, rel=1e-11)


def test_leading_sign_of_a_complex_and_a_real_dominant_multiplier():
    r"""Planted steps: :math:`\Phi=\tfrac12R(0.4)` (a rotation scaled by 1/2) five times has
    the complex dominant multipliers :math:`2^{-5}e^{\pm2i}`: ``leading`` = :math:`5\ln\frac12/T`
    and no sign (``nan``); :math:`\Phi=\mathrm{diag}(-\tfrac12,\tfrac1{10})` gives the real
    dominant multiplier :math:`(-\tfrac12)^5`, sign -1."""
    c, s = math.cos(0.4), math.sin(0.4)
    rot = 0.5 * np.array([[c, -s], [s, c]])
    T = 2.0
    r = fq.exponents_from_steps([rot] * 5, T)
    assert r["leading"] == pytest.approx(5 * math.log(0.5) / T, rel=1e-12)
    assert math.isnan(r["leading_sign"])
    r = fq.exponents_from_steps([np.diag([-0.5, 0.1])] * 5, T)
    assert r["leading"] == pytest.approx(5 * math.log(0.5) / T, rel=1e-12)
    assert r["leading_sign"] == -1.0
