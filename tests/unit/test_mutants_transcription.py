r"""Sharper tests of :mod:`rftbench.collocation.transcription` (issue 13, mutation testing).

Each test builds its own small transcription (Chebyshev N = 12, K = 8 intervals, Radau
d = 3: ~0.7 s per build), so that mutmut runs every test that reads a mutated function
(a shared fixture would be attributed to the first test only).  Expected values are
independent of the code under test: the linear theory
(:class:`~rftbench.linear.theory.LinearPeriodicSolution`, a Chebyshev BVP in s), the
continuum relaxation rate :math:`\lambda_1=\xi_1^4` (eq. ``eigenvals``), the optimiser's
own speed and work functionals (:class:`~rftbench.optimize.OptimalForcingNLP`, a second
implementation of the centroid velocity and mean angle in CasADi), the half-period mirror
symmetry of a single temporal harmonic, and IPOPT's stopping rule at a start inside its
tolerance.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from rftbench.cases import get_case
from rftbench.collocation import Collocation, PeriodicCollocation, PeriodicFilamentProblem
from rftbench.eigen import eigenvalues
from rftbench.linear.theory import LinearPeriodicSolution


def _pc(case="6", n=12, K=8):
    c = get_case(case)
    return PeriodicCollocation(PeriodicFilamentProblem(c.forcing, c.params, n), Collocation(K, 3, "radau"))


def test_outputs_linear_limit_and_default_amplitude():
    r"""At :math:`\varepsilon=10^{-3}` (case 6) the collocated orbit is in the linear regime:
    the mean speed along :math:`\mathbf e_t(0,0)`, the mean of eq. ``swim_speed1`` and the
    work per period (eq. ``work``) divided by :math:`\varepsilon^2` equal the linear theory's
    (remainder :math:`O(\varepsilon^2)` plus the grid's error; measured 3.9e-7 - 4.1e-7
    relative at N = 12, K = 8).  ``outputs(w)`` defaults to the amplitude 1."""
    pc = _pc()
    lin = LinearPeriodicSolution(pc.problem.forcing, 1.0)
    e = 1e-3
    sol = pc.solve("newton", e)
    assert sol.converged and sol.return_status == "success"
    o = sol.outputs
    T = 2 * math.pi / pc.problem.forcing.omega
    assert o["period"] == pytest.approx(T, rel=1e-15)
    for key, ref in (("mean_speed", lin.mean_speed), ("mean_swim_speed1", lin.mean_speed),
                     ("work_per_period", lin.work)):
        assert abs(o[key] / e ** 2 - ref) <= 1e-6 * abs(ref), (key, o[key] / e ** 2, ref)
    assert o["mean_power"] == pytest.approx(o["work_per_period"] / T, rel=1e-14)
    assert pc.outputs(sol.w, e) == o
    one = pc.solve("newton", 1.0)
    assert one.converged and pc.outputs(one.w) == pc.outputs(one.w, 1.0) == one.outputs


def test_outputs_agree_with_the_optimiser_functionals():
    r"""A second implementation of the body-frame speed, mean velocity, mean orientation and
    work: :meth:`OptimalForcingNLP.evaluate` (CasADi, pointwise :math:`\mathbf V`, :math:`\int\theta`
    and power integrated with the collocation weights) on the same orbit, an eigenmode forcing
    of amplitude ~0.3.  A single temporal harmonic does not rotate (half-period mirror
    symmetry).  (The basepoint route :math:`\mathbf X_0(T)` is 34 % off the centroid
    displacement at this N = 12, measured: it is checked against IDAS in
    ``tests/verification/test_collocation.py``.)"""
    from rftbench.optimize import OptimalForcingNLP

    c = np.array([0.3, -0.1, 0.05, 0.2, 0.1, -0.25])
    nlp = OptimalForcingNLP(12, 8, 3, "radau", 3, c)
    w, ok, _, _ = nlp.newton_orbit(c)
    assert ok
    o, ev = nlp.pc.outputs(w, 1.0), nlp.evaluate(w, c)
    T = nlp.problem.period
    U = abs(ev["mean_speed"])
    assert o["mean_speed_body"] == pytest.approx(ev["mean_speed"], rel=1e-10)
    assert o["mean_orientation"] == pytest.approx(ev["mean_orientation"], rel=1e-10)
    assert abs(o["mean_orientation"]) > 1e-3             # the test is not 0 == 0
    assert np.allclose(np.array(o["displacement_per_period"]) / T, ev["mean_velocity"],
                       rtol=0, atol=1e-10 * U)
    assert o["mean_speed"] == pytest.approx(ev["mean_velocity"][0], rel=1e-10)
    assert o["speed_magnitude"] == pytest.approx(ev["speed_magnitude"], rel=1e-10)
    assert o["work_per_period"] == pytest.approx(ev["work_per_period"], rel=1e-10)
    assert abs(o["rotation_per_period"]) <= 1e-12


def test_decay_rates_at_rest_are_the_first_relaxation_rate():
    r"""At :math:`\varepsilon=0` on the zero orbit the linearised shape operator is the
    discrete :math:`-\partial_s^4` at every instant: its spectral abscissa is
    :math:`-\lambda_1=-\xi_1^4=-500.5639` (eq. ``eigenvals``; measured 7.7e-12 relative at
    N = 12), one value per collocation point, sorted in time."""
    pc = _pc()
    r = pc.decay_rates(np.zeros(pc.nw), 0.0)
    lam1 = float(eigenvalues(1)[0])
    assert r["alpha"].shape == (pc.K * pc.d,)
    assert np.max(np.abs(r["alpha"] + lam1)) <= 1e-9 * lam1
    assert np.array_equal(r["t"], np.sort(pc.t_coll))
    for key in ("mean", "min", "max"):
        assert r[key] == pytest.approx(-lam1, rel=1e-9)


def test_decay_rates_follow_the_half_period_mirror():
    r"""Case 6 at :math:`\varepsilon=1` (single harmonic): the orbit at :math:`t+T/2` is the
    mirror image of the orbit at :math:`t`, and the spectrum of the linearised operator is
    mirror invariant, so :math:`\alpha(t+T/2)=\alpha(t)`: with K = 8 the time-sorted rates
    repeat after half of the points (measured 4e-14 relative) while varying along the orbit
    (max - min = 24.4, measured); ``min``/``max``/``mean`` are those of the array."""
    pc = _pc()
    sol = pc.solve("newton", 1.0)
    r = pc.decay_rates(sol.w, 1.0)
    a, n = r["alpha"], r["alpha"].size
    assert np.all(np.diff(r["t"]) > 0)
    assert np.max(np.abs(a[:n // 2] - a[n // 2:])) <= 1e-10 * np.max(np.abs(a))
    assert r["max"] - r["min"] > 1.0
    assert (r["min"], r["max"], r["mean"]) == (a.min(), a.max(), pytest.approx(a.mean(), rel=1e-14))


def test_ipopt_tolerance_reaches_ipopt_and_newton_reports_its_status():
    r"""``tol`` reaches IPOPT: the linear-theory start at :math:`\varepsilon=1` has scaled
    violation 7.5e-6 (measured), below IPOPT's tolerance ``tol / 10`` = 1e-4 at ``tol`` =
    1e-3, so IPOPT accepts it in 0 iterations; at ``tol`` = 1e-10 it iterates.  Newton's
    ``return_status`` is CasADi's (``success`` / ``max_iteration_reached``)."""
    pc = _pc()
    loose = pc.solve("ipopt", 1.0, tol=1e-3, continuation=False)
    assert loose.converged and loose.iterations == 0
    assert 1e-7 < loose.constraint_violation < 1e-4
    tight = pc.solve("ipopt", 1.0, tol=1e-10, continuation=False)
    assert tight.converged and tight.iterations >= 1 and tight.constraint_violation <= 1e-10
    bad = pc.solve("newton", 8.0, continuation=False, max_iter=3)
    assert bad.return_status == "max_iteration_reached" and bad.iterations == 3


def test_newton_line_search_option_reaches_the_rootfinder():
    r"""``line_search=True`` is handed to CasADi's Newton: from the linear guess at
    :math:`\varepsilon=8` (outside Newton's basin: 50 plain iterations fail) three iterations
    with the backtracking line search reduce the scaled violation further than three plain
    ones (measured 2.4e-3 vs 3.3e-2) and give another iterate.  The scaled residual function
    and a solver for the same options are built once per transcription."""
    pc = _pc()
    plain = pc.solve("newton", 8.0, continuation=False, max_iter=3)
    ls = pc.solve("newton", 8.0, continuation=False, max_iter=3, line_search=True)
    assert not plain.converged and not ls.converged
    assert ls.constraint_violation < 0.5 * plain.constraint_violation
    assert np.max(np.abs(ls.w - plain.w)) > 1e-3
    assert pc.scaled_residual_function() is pc.scaled_residual_function()
    assert pc.newton_solver(1e-9) is pc.newton_solver(1e-9)


def test_every_validated_degree_builds():
    """Every degree the validation accepts (1..9, both schemes) builds (found while checking
    ``Collocation.__post_init____mutmut_131``: radau 9 and legendre 8, 9 were refused by an
    absolute 1e-10 on sums of terms up to 4e2, whose round-off is 1.7e-10 - 4.5e-10, and by
    1e-12 on the weights' sum, 3.6e-12 off at d = 9); the
    derivative rows reproduce the derivative of t^d at the nodes to round-off relative to
    the terms, and a planted inconsistency (two equal nodes) is still refused."""
    from rftbench.collocation import transcription as tr
    from rftbench.collocation.transcription import SCHEMES

    for scheme in SCHEMES:
        for d in range(1, 10):
            m = Collocation(4, d, scheme)
            assert abs(m.b.sum() - 1.0) <= (1e-12 if d <= 7 else 1e-11)
            # sum_r tau_r^d C_rj = d tau_j^(d-1): exact for the degree-d interpolant
            exact = d * m.tau ** (d - 1)
            got = (m.tau ** d) @ m.C
            assert np.all(np.abs(got - exact) <= 1e-10 * (np.abs(m.C).sum(axis=0) + 1)), (
                scheme, d, np.max(np.abs(got - exact)))
    import warnings

    real = tr.ca.collocation_points
    try:                                    # two equal nodes: no interpolant, non-finite C
        tr.ca.collocation_points = lambda d, scheme: [0.5, 0.5, 1.0]
        with warnings.catch_warnings(), pytest.raises(
                tr.InputError, match="inconsistent collocation coefficients"):
            warnings.simplefilter("ignore", RuntimeWarning)
            Collocation(4, 3, "radau")
    finally:
        tr.ca.collocation_points = real


# --- added 2026-12-17 (wt13g) for the survivors of the fresh seed-14 sample ------------------

def test_newton_solver_tolerance_and_the_default_amplitude():
    r"""``newton_solver(tol)`` hands ``tol`` to CasADi's Newton: from the linear-theory start at
    :math:`\varepsilon=1` (scaled violation 7.5e-6, measured) it stops after fewer
    iterations at ``tol`` = 1e-3 than at 1e-11 (measured 1 and 3).  ``solve()`` solves at the documented default
    amplitude :math:`\varepsilon=1`."""
    pc = _pc()
    p, g0 = pc.parameters(1.0), pc.initial_guess(1.0)
    pc.equilibrate(g0, p)
    its = []
    for tol in (1e-3, 1e-11):
        S = pc.newton_solver(tol=tol)
        S(g0, p, pc.row_scale)
        its.append(S.stats()["iter_count"])
    assert its[0] < its[1], its
    sol = pc.solve()
    assert sol.converged and sol.amplitude == 1.0
    assert sol.outputs == pc.solve("newton", 1.0).outputs


def test_time_shifted_guess_and_mean_angle_at_another_frequency():
    r"""At :math:`\omega=4\pi` (period :math:`T=1/2`): the mean orientation and body-frame
    speed of :meth:`outputs` equal :meth:`OptimalForcingNLP.evaluate`'s (a second
    implementation, :math:`\bar\theta=\int\theta\,dt/T`; not 0 here) and the orbit shifted
    by :math:`\Delta t=\phi/\omega` through its collocation polynomials
    (:meth:`time_shifted_guess`) nearly solves the system of the time-shifted forcing
    (scaled violation: the interpolation error, measured 9.4e-7 at N = 8, K = 4), which the
    unshifted orbit (4.3e-3) and the orbit shifted the other way (2.3e-4) do not."""
    from rftbench.optimize import OptimalForcingNLP, time_shift

    om = 4 * math.pi
    c = np.array([0.3, -0.2, 0.1, 0.25])
    nlp = OptimalForcingNLP(8, 4, 3, "radau", 2, c, omega=om)
    w, ok, _, _ = nlp.newton_orbit(c)
    assert ok
    o, ev = nlp.pc.outputs(w, 1.0), nlp.evaluate(w, c)
    assert abs(o["mean_orientation"]) > 1e-3
    assert o["mean_orientation"] == pytest.approx(ev["mean_orientation"], rel=1e-10)
    assert o["mean_speed_body"] == pytest.approx(ev["mean_speed"], rel=1e-10)
    phi = 0.7
    c_sh = time_shift(c, phi)
    g = nlp.pc.time_shifted_guess(w, phi / om, nlp.params_of(c_sh))
    assert nlp.scaled_violation(g, c_sh) <= 1e-5
    assert nlp.scaled_violation(w, c_sh) > 1e-3
    assert nlp.scaled_violation(nlp.pc.time_shifted_guess(w, -phi / om, nlp.params_of(c_sh)),
                                c_sh) > 1e-4


def test_initial_guess_hands_n_cheb_to_the_linear_theory():
    """``initial_guess(n_cheb=...)`` builds the linear solution at that Chebyshev size: 6 is
    below its minimum and refused (InputError of ``LinearPeriodicSolution``)."""
    from rftbench._util import InputError

    with pytest.raises(InputError, match="^n_cheb must be >= 8, got 6$"):
        _pc().initial_guess(1.0, n_cheb=6)


def test_mumps_and_wall_time_options_reach_ipopt(monkeypatch):
    """The MUMPS options and ``max_wall_time`` of ``solve('ipopt', ...)`` are handed to IPOPT
    under their ``ipopt.`` names (a spy on ``casadi.nlpsol``), and the solve converges."""
    import casadi

    seen = []
    real = casadi.nlpsol

    def spy(name, plugin, nlp, opts):
        seen.append(dict(opts))
        return real(name, plugin, nlp, opts)

    monkeypatch.setattr(casadi, "nlpsol", spy)
    pc = _pc()
    sol = pc.solve("ipopt", 1e-2, continuation=False, mumps_pivot_order=2, mumps_scaling=77,
                   mumps_permuting_scaling=7, mumps_mem_percent=2000, max_wall_time=100)
    assert sol.converged
    (o,) = seen
    assert (o["ipopt.mumps_pivot_order"], o["ipopt.mumps_scaling"],
            o["ipopt.mumps_permuting_scaling"], o["ipopt.mumps_mem_percent"],
            o["ipopt.max_wall_time"]) == (2, 77, 7, 2000, 100.0)
