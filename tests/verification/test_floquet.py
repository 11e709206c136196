r"""Floquet exponents of the shape's period map (Thm. ``thm:periodic``, eq. ``per_conv``).

The contraction rate of eq. ``per_conv`` is :math:`e^{-T\lambda_1}\approx10^{-218}`; every
check is on the exponent :math:`\mu=\log|\rho|/T` (see :mod:`rftbench.collocation.floquet`).
Small sizes (N <= 16, K <= 2048 only for the cheap eps = 0 products).
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from rftbench.cases import get_case
from rftbench.collocation import Collocation, PeriodicCollocation, PeriodicFilamentProblem
from rftbench.collocation import floquet as fq
from rftbench._util import quiet_c_output
from rftbench.eigen import eigenvalues


def _lambda_1() -> float:
    r""":math:`\lambda_1=\xi_1^4` with :math:`\cosh\xi_1\cos\xi_1=1` (eq. ``eigenvals``) by
    ``mpmath.findroot`` at 30 digits: independent of :mod:`rftbench.eigen`, so every check
    against it below also checks the library's eigenvalue."""
    import mpmath as mp

    with mp.workdps(30):
        return float(mp.findroot(lambda x: mp.cosh(x) * mp.cos(x) - 1, 4.73) ** 4)


LAMBDA_1 = _lambda_1()
U = np.finfo(float).eps
#: case 6, eps = 1, N = 12, K = 16: continuous leading exponent by an implicit Runge-Kutta
#: integration of the variational equation (see
#: test_continuous_exponent_converges_under_substep_refinement_case6)
MU_CASE6_RADAU = -506.115763
CASE = get_case("6")


def _pc(n, K, d=3, scheme="radau"):
    prob = PeriodicFilamentProblem(CASE.forcing, CASE.params, n)
    return PeriodicCollocation(prob, Collocation(K, d, scheme))


def _orbit(n, K, eps):
    pc = _pc(n, K)
    with quiet_c_output():
        sol = pc.solve("newton", eps)
    assert sol.converged, sol.return_status
    return pc, sol.w


def _slope(x, y):
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def _pade(z, k, j):
    r"""The (k, j) Padé approximant of :math:`e^z`, written out (independent of the Butcher
    tableau): :math:`P=\sum_i\frac{(k+j-i)!k!}{(k+j)!i!(k-i)!}z^i`, :math:`Q=P_{j,k}(-z)`."""
    def p(z, k, j):
        return sum(math.factorial(k + j - i) * math.factorial(k)
                   / (math.factorial(k + j) * math.factorial(i) * math.factorial(k - i)) * z ** i
                   for i in range(k + 1))
    return p(z, k, j) / p(-z, j, k)


# (scheme, degree) -> Padé (k, j) of its stability function
_PADE = {("radau", 3): (2, 3), ("radau", 2): (1, 2), ("legendre", 2): (2, 2)}


@pytest.mark.parametrize("scheme,d", list(_PADE))
def test_stability_function_is_the_pade_approximant(scheme, d):
    """Radau IIA with d stages: (d-1, d) Padé; Gauss–Legendre: (d, d)."""
    z = np.array([-0.3, -2.0, -15.6, -400.0, 1j, -1.0 + 3.0j])
    R = fq.stability_function(Collocation(4, d, scheme), z)
    ref = _pade(z, *_PADE[(scheme, d)])
    assert np.max(np.abs(R - ref) / np.abs(ref)) < 1e-13


@pytest.mark.parametrize("scheme,d,K", [("radau", 3, 16), ("radau", 3, 64), ("legendre", 2, 32)])
def test_discrete_exponent_at_eps0_is_K_log_R(scheme, d, K):
    r"""At eps = 0 the linearised transcription is :math:`\Phi_k=R(-h\mathcal L_N)`, so
    :math:`\mu_{\rm disc}=\frac KT\max_k\log|R(-h\lambda_k^{(N)})|` (module Notes (a)), with R the
    Padé approximant written out here.  Tolerance: 1e-11 relative plus 100 u per step in the
    log (measured ~1e-13 relative for Radau; 3e-15 absolute for Legendre, whose exponent is
    -2.6e-4: A- but not L-stable, the leading discrete multiplier is the stiffest mode's,
    |R(-h lambda_max)| ~ 1, so this discrete period map hardly contracts at all)."""
    pc = _pc(12, K, d, scheme)
    T = pc.problem.period
    lam = fq.discrete_shape_eigenvalues(pc.problem).real
    R = _pade(-pc.h * lam, *_PADE[(scheme, d)])
    logR = np.log(np.abs(R))
    closed = K * np.max(logR) / T
    got = fq.exponents_from_steps(fq.discrete_transition_matrices(pc, np.zeros(pc.nw), 0.0), T)
    assert abs(got["leading"] - closed) <= 1e-11 * abs(closed) + 100 * U * K / T
    # sign of the leading period-map multiplier R^K (closed form, not the computed value)
    assert got["leading_sign"] == float(np.sign(R[int(np.argmax(logR))]) ** K)
    if scheme == "radau":
        # L-stable: the leading discrete multiplier is that of lambda_1, and contracts far
        # less than the continuum (h lambda_1 = 500/K is not small)
        assert int(np.argmax(logR)) == 0
        assert closed > -LAMBDA_1 + 10.0
    else:
        assert int(np.argmax(logR)) != 0


def test_discrete_exponent_converges_to_minus_lambda1_at_order_2d_minus_1():
    r"""Radau IIA d = 3: :math:`K\log|R(-h\lambda)|+\lambda T=O(K^{-5})` (local error
    :math:`O(x^{2d})`, :math:`x=h\lambda`).  Measured slopes -4.95, -4.93, -4.95 for
    K = 256..2048 (N = 10); asserted in 5 +- 0.15."""
    Ks = [256, 512, 1024, 2048]
    errs = []
    for K in Ks:
        pc = _pc(10, K)
        lam1N = fq.discrete_shape_eigenvalues(pc.problem)[0].real
        r = fq.exponents_from_steps(fq.discrete_transition_matrices(pc, np.zeros(pc.nw), 0.0), 1.0,
                                    n_exponents=1)
        errs.append(r["leading"] + lam1N)
    errs = np.array(errs)
    assert np.all(errs > 0)                    # the discrete map contracts less (L-stability)
    assert abs(_slope(Ks, errs) + 5.0) < 0.15


def test_continuous_exponent_at_eps0_is_minus_lambda1():
    r"""At eps = 0 the Magnus steps are exact exponentials :math:`e^{-\delta\mathcal L_N}`;
    the error is :math:`|\lambda_1^{(N)}-\lambda_1|` (5e-11 at N = 16) plus the exponential's
    round-off, which accumulates to :math:`\sim u\|\mathcal L_N\|_1T` independent of the number
    of steps (measured 8.7e-9 for K S = 32, 256, 512 at N = 16; bound u||L_N|| T = 1.1e-7).
    Asserted: error below that bound; with steps 1/256 (per-step ratio
    e^{-(lambda_2-lambda_1)/256} = e^{-12.9} above round-off) the second exponent is -lambda_2."""
    pc = _pc(16, 16)
    r = fq.period_map_exponents(pc, np.zeros(pc.nw), 0.0, substeps=16, discrete=False)
    A0 = fq.shape_operator(pc.problem, np.zeros((pc.nx, 1)), np.zeros((pc.problem.np_, 1)))[0]
    bound = U * np.linalg.norm(A0, 1) * pc.problem.period
    assert abs(r["floquet_exponent"] + LAMBDA_1) < bound
    assert abs(r["minus_lambda_1"] + LAMBDA_1) <= 4 * U * LAMBDA_1
    mu2, ok2 = r["continuous"]["exponents"][1], r["continuous"]["reliable"][1]
    lam2 = float(eigenvalues(2)[1])
    assert ok2 and abs(mu2 + lam2) < 1e-9 * lam2


def test_continuous_exponent_converges_under_substep_refinement_case6():
    r"""Case 6, eps = 1 (N = 12, K = 16): the differences of the continuous exponent under
    S -> 2S (S = 1..16) have one sign and shrink by >= 3.5 each — at least second order.
    Measured: 4.5e-3, 1.1e-3, 2.7e-4, 5.9e-5 (ratios 4.0, 4.2, 4.5, 5.0, rising towards the
    nominal fourth order: stiff order reduction); the values depend on the step h/S only (K = 32
    with S/2 agrees to 2e-7).  The limit is ~5.55 below -lambda_1: eps = 1 is not small.

    The S = 16 value is compared with ``MU_CASE6_RADAU``, the same exponent by a second method
    (not run here: 60 s): ``scipy.integrate.solve_ivp`` (Radau, rtol 1e-6, analytic Jacobian
    :math:`I\otimes A`) of :math:`\dot\Phi=(A(t)+\mu_0I)\Phi`, :math:`\mu_0=506` (the shift keeps
    the propagated matrix O(1) so that the error control is relative), interval by interval
    with the rescaled product, A(t) from :func:`~rftbench.collocation.floquet.shape_operator`
    on the collocation polynomial as here: -506.115763 against -506.115749, i.e. within the
    last difference (5.9e-5) -- asserted."""
    pc, w = _orbit(12, 16, 1.0)
    mus = [fq.exponents_from_steps(fq.continuous_transition_matrices(pc, w, 1.0, S), 1.0,
                                   n_exponents=1)["leading"] for S in (1, 2, 4, 8, 16)]
    diffs = np.diff(mus)
    assert np.all(diffs < 0), diffs
    assert np.all(diffs[:-1] / diffs[1:] >= 3.5), diffs
    assert abs(mus[-1] - MU_CASE6_RADAU) <= abs(diffs[-1]), (mus, MU_CASE6_RADAU)


def test_exponent_is_even_and_quadratic_in_eps():
    r""":math:`A(t;-\varepsilon)=A(t;\varepsilon)` (f odd, g even under
    :math:`(\bar\kappa,\kappa_0)\mapsto-(\bar\kappa,\kappa_0)`), so :math:`\mu(\varepsilon)` is even and
    :math:`\mu(\varepsilon)-\mu(0)=O(\varepsilon^2)`.  Measured at the resolution used here
    (N = 12, K = 16, S = 4): (mu - mu0)/eps^2 = -5.7138, -5.7126, -5.7077, -5.6881 for
    eps = 0.05, 0.1, 0.2, 0.4 (fitted exponent 1.998), mu(-0.2) = mu(0.2) exactly; asserted:
    fitted exponent in 2 +- 0.15 over those four and mu(-0.2) = mu(0.2) to 1e-9 of the
    deviation."""
    n, K, S = 12, 16, 4
    pc0 = _pc(n, K)
    mu0 = fq.exponents_from_steps(fq.continuous_transition_matrices(pc0, np.zeros(pc0.nw), 0.0, S),
                                  1.0, n_exponents=1)["leading"]
    eps = [0.05, 0.1, 0.2, 0.4]
    dev = {}
    for e in eps + [-0.2]:
        pc, w = _orbit(n, K, e)
        dev[e] = fq.exponents_from_steps(fq.continuous_transition_matrices(pc, w, e, S), 1.0,
                                         n_exponents=1)["leading"] - mu0
    d = np.array([dev[e] for e in eps])
    assert np.all(d < 0)                       # forcing makes the period map contract faster
    assert abs(_slope(eps, -d) - 2.0) < 0.15
    assert abs(dev[-0.2] - dev[0.2]) <= 1e-9 * abs(dev[0.2])


def test_cli_floquet_json(capfd):
    """``rftbench periodic --floquet --json`` reports the exponents of
    :func:`period_map_exponents` at the solve's resolution."""
    from rftbench.cli import main

    assert main(["periodic", "6", "--n", "10", "--intervals", "8", "--floquet",
                 "--floquet-substeps", "2", "--json"]) == 0
    out = json.loads(capfd.readouterr().out)
    assert out["status"] == "success"
    pc, w = _orbit(10, 8, 1.0)
    ref = fq.period_map_exponents(pc, w, 1.0, substeps=2, n_exponents=1)
    for key in ("floquet_exponent", "floquet_exponent_discrete", "floquet_log10_multiplier",
                "minus_lambda_1"):
        assert abs(out[key] - ref[key]) <= 1e-9 * abs(ref[key]), key
    assert out["floquet_substeps"] == 2 and out["n"] == 10 and out["intervals"] == 8
    assert out["floquet_log10_multiplier"] == pytest.approx(out["floquet_exponent"] / math.log(10),
                                                            rel=1e-12)
    assert main(["periodic", "6", "--floquet-substeps", "0"]) == 2
