r"""The spectral curvature–tension time-stepper (``spectral_ct``): agreement with the periodic
orbit by collocation and with ``method_a``'s Richardson limit, the Appendix semicircle
relaxation, exact output interpolation, bad input, failure as a status.

The generic battery (orders, tolerance proportionality, energy decay vs 2 lambda_1,
invariances, linear limit) is ``tests/verification/test_formulations.py``, where this method
is checked by geometric convergence in N (``space_order = inf``).
"""
from __future__ import annotations

import numpy as np
import pytest

import rftbench
from rftbench import diagnostics as dg
from rftbench._util import InputError
from rftbench.cases import get_case
from rftbench.formulations.method_a import MethodA
from rftbench.formulations.spectral_ct import SpectralCT
from rftbench.model import Poly, Shape


def _period_displacement(cls, n, rtol, t_end, c):
    r""":math:`|\mathbf X_0(t_{end})-\mathbf X_0(t_{end}-1)|` (one period, after the transient:
    perturbations decay like :math:`e^{-\lambda_1t}`, :math:`\lambda_1\approx500`)."""
    te = np.linspace(0.0, t_end, int(round(20 * t_end)) + 1)
    tr = cls(n, c.params, c.forcing).solve(c.shape, (0.0, t_end), t_eval=te, rtol=rtol)
    assert tr.success, tr.message
    return float(np.linalg.norm(tr.x0[-1] - tr.x0[-21]))


@pytest.fixture(scope="module")
def case6_orbit_runs():
    c = get_case("6")
    orb = {k: rftbench.periodic_orbit("6", n=k, intervals=k) for k in (16, 24)}
    assert all(o.status == "success" for o in orb.values())
    ts = {(n, r): _period_displacement(SpectralCT, n, r, 3.0, c)
          for n, r in ((20, 1e-11), (24, 1e-11), (24, 1e-10))}
    return c, orb, ts


def test_agrees_with_periodic_orbit_by_collocation(case6_orbit_runs):
    r"""Case 6 from straight, one period after the transient (t in [2, 3]), N = 24,
    rtol = 1e-11: the displacement per period equals the collocated orbit's
    :math:`|\langle\mathbf V\rangle|T` (N x K = 24 x 24) within the sum of the measured error
    estimates -- the orbit's (against 16 x 16), the stepper's time error (rtol x 10) and space
    error (N = 20); the budget is itself small (its largest term is the time-error estimate
    from rtol x 10; measured: difference 1.4e-8 relative, budget 1.6e-7), so the test can fail
    at the 1e-7 level."""
    _, orb, ts = case6_orbit_runs
    ref = orb[24].speed_magnitude * get_case("6").forcing.period
    got = ts[(24, 1e-11)]
    budget = (abs(orb[24].speed_magnitude - orb[16].speed_magnitude)
              + abs(ts[(24, 1e-10)] - got) + abs(ts[(20, 1e-11)] - got))
    assert abs(got - ref) <= budget, (got, ref, budget)
    assert budget <= 3e-7 * ref, budget


def test_agrees_with_method_a_richardson_limit(case6_orbit_runs):
    r"""The same displacement against ``method_a`` Richardson-extrapolated in N (declared
    order 2) from N = 64, 128 (window [1, 2], rtol = 1e-10): they agree within the
    extrapolation's error, estimated by the change from the N = 32, 64 extrapolation."""
    c, _, ts = case6_orbit_runs
    d = {n: _period_displacement(MethodA, n, 1e-10, 2.0, c) for n in (32, 64, 128)}
    rich = dg.richardson(d[64], d[128], 2.0)
    est = abs(rich - dg.richardson(d[32], d[64], 2.0))
    assert abs(ts[(24, 1e-11)] - rich) <= est, (ts[(24, 1e-11)], rich, est)
    assert est <= 1e-6 * rich, est


def test_semicircle_relaxation_agrees_with_method_a():
    r"""Appendix test 1 (semicircle, :math:`\kappa_0=0`, t = 0.004): node positions at
    s = 0, 1/4, .., 1 and the end-to-end distance of ``spectral_ct`` (N = 48) against
    ``method_a`` Richardson-extrapolated from N = 512, 1024 (declared order 2): the
    difference is within 3x the sum of the two error estimates, the extrapolation's change
    from N = 256, 512 and ``spectral_ct``'s change N = 40 -> 48 (the incompatible initial
    curvature, pi at the free ends, slows its geometric convergence: 2e-4, 8e-7, 3e-9 at
    N = 8, 16, 24 against N = 48), and that sum is ~1e-9 (measured 3.3e-10 + 3.1e-10).
    (The curvature energy by the trapezoid on the samples is second order in the sample
    spacing for every method, so it is not used to compare discretisations here.)"""
    c = get_case("semicircle")
    T, te = c.t_end, [0.0, c.t_end]

    def q(tr):
        assert tr.success, tr.message
        step = (tr.X.shape[1] - 1) // 4
        return np.concatenate([tr.X[-1][::step].ravel(), [dg.end_to_end(tr)[-1]]])

    ma = {n: q(MethodA(n, c.params, c.forcing).solve(c.shape, (0, T), t_eval=te, rtol=1e-11))
          for n in (256, 512, 1024)}
    rich = dg.richardson(ma[512], ma[1024], 2.0)
    est = np.max(np.abs(rich - dg.richardson(ma[256], ma[512], 2.0)))
    sp = {n: q(SpectralCT(n, c.params, c.forcing).solve(c.shape, (0, T), t_eval=te,
                                                          rtol=1e-11))
          for n in (40, 48)}
    own = np.max(np.abs(sp[48] - sp[40]))
    diff = np.max(np.abs(sp[48] - rich))
    assert diff <= 3 * (est + own), (diff, est, own)
    assert est + own <= 1e-8, (est, own)


def test_output_positions_are_the_exact_interpolant():
    r"""At t0 the output nodes :math:`\mathbf X(s_i)`, :math:`s_i=i/N`, equal the exact
    positions of the initial shape (compatible with eq. ``BCs``) to spectral accuracy: the
    error decays geometrically in N (ratio >= 10 per 4 more intervals) to 1e-12 -- the
    tangent is integrated and interpolated to the uniform nodes, not resampled."""
    a = 20.0
    shape = Shape(Poly((0.3, 0.0, 0.0, a / 3, -a / 2, a / 5)), (0.2, -0.1), "compatible")
    c = get_case("semicircle")                    # kappa0 = 0: the shape is compatible
    errs = []
    for n in (8, 12, 16, 20):
        tr = SpectralCT(n, c.params, c.forcing).solve(shape, (0.0, 1e-6), t_eval=[0.0, 1e-6],
                                                      rtol=1e-8)
        exact = shape.positions(np.linspace(0.0, 1.0, n + 1))
        errs.append(np.max(np.abs(tr.X[0] - exact)))
    assert all(e2 <= e1 / 10 for e1, e2 in zip(errs[:-1], errs[1:]) if e1 > 1e-12), errs
    assert errs[-1] <= 1e-12, errs


def test_inextensible_to_spectral_accuracy():
    r"""Inextensibility: the interpolant's tangent has unit length at the Lobatto nodes by
    construction; between them the defect :math:`\max||\partial_s\mathbf X|-1|` (on a fine
    grid, from :meth:`SpectralCT.stretch`) decays geometrically in N on the wave test."""
    c = get_case("wave")
    d = []
    for n in (12, 16, 24):
        F = SpectralCT(n, c.params, c.forcing)
        tr = F.solve(c.shape, (0.0, c.t_end), t_eval=[0.0, c.t_end], rtol=1e-10)
        assert tr.success
        d.append(F.stretch(-1))
    assert d[1] <= d[0] / 10 and d[2] <= d[1] / 10 and d[2] <= 1e-8, d


@pytest.mark.parametrize("make, words", [
    (lambda c: SpectralCT(7, c.params, c.forcing), "N must be >= 8"),
    (lambda c: SpectralCT(SpectralCT.max_n + 1, c.params, c.forcing), "N must be <="),
    (lambda c: SpectralCT(16, c.params, c.forcing).solve(c.shape, (0, 0.1), dt=1e-3),
     "tolerance-driven"),
])
def test_bad_input_is_one_line(make, words):
    with pytest.raises(InputError) as exc:
        make(get_case("wave"))
    assert words in str(exc.value) and "\n" not in str(exc.value)


def test_failure_is_a_status_with_the_samples_reached():
    """An IDAS failure (step budget exhausted) is status -1 with a message; the initial
    sample is kept."""
    c = get_case("wave")
    F = SpectralCT(16, c.params, c.forcing)
    F.max_steps = 5
    tr = F.solve(c.shape, (0.0, 0.05), t_eval=[0.0, 0.05], rtol=1e-8)
    assert tr.status == -1 and "IDAS" in tr.message
    np.testing.assert_array_equal(tr.t, [0.0])
    assert tr.X.shape == (1, 17, 2)


# ---- declared tuning: the spectral ladder option and the resolutions it may run -------------
def test_tuning_ladders_validated():
    """Doubling ladders stay mandatory for algebraic methods; the arithmetic ladder (constant
    increment) is accepted only as declared, and a ladder that neither doubles nor has a
    constant step is refused."""
    from rftbench.formulations import Tuning

    with pytest.raises(InputError, match="doubling"):
        Tuning(ns=(8, 12, 16, 20, 24))
    Tuning(ns=(8, 12, 16, 20, 24), ns_quick=(8, 12, 16, 20, 24), ladder="arithmetic")
    with pytest.raises(InputError, match="constant increment"):
        Tuning(ns=(8, 12, 16, 24, 32), ns_quick=(8, 12, 16, 20, 24), ladder="arithmetic")
    with pytest.raises(InputError, match="ladder"):
        Tuning(ladder="geometric")
    with pytest.raises(InputError, match="n_swim"):
        Tuning(n_swim=33)


def test_tuning_must_fit_the_formulation():
    """Registration refuses a tuning that runs N > max_n (the battery would crash there) and
    the spectral ladder on an algebraic method."""
    from rftbench.formulations import Tuning
    from rftbench.formulations.base import _check_tuning_fits

    with pytest.raises(InputError, match="max_n"):
        _check_tuning_fits(SpectralCT, Tuning())              # default ladders reach N = 256
    _check_tuning_fits(SpectralCT, SpectralCT.get_tuning())
    from rftbench.formulations import FORMULATIONS

    spec = Tuning(ns=(8, 12, 16, 20, 24), ns_quick=(8, 12, 16, 20, 24), ladder="arithmetic")
    with pytest.raises(InputError, match="spectral"):
        _check_tuning_fits(FORMULATIONS["method_a"], spec)
    with pytest.raises(InputError, match=f"<= {SpectralCT.max_n}"):
        SpectralCT(SpectralCT.max_n + 1)


def test_geometric_rate_recovers_planted_rates():
    """diagnostics.geometric_rate: exact on e = C exp(-bN), drops the floor, flags non-monotone."""
    from rftbench.diagnostics import geometric_rate

    n = np.array([8, 12, 16, 20, 24])
    b, used, mono = geometric_rate(n, 3.0 * np.exp(-1.3 * n))
    assert abs(b - 1.3) <= 1e-12 and used == 5 and mono
    e = np.maximum(3.0 * np.exp(-1.3 * n), 1e-9)
    b, used, mono = geometric_rate(n, e, floor=1e-9)
    assert used == 3 and abs(b - 1.3) <= 1e-12
    assert not geometric_rate(n, [1e-2, 1e-4, 2e-4, 1e-6, 1e-8])[2]
