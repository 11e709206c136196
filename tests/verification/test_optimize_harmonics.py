r"""The nonlinear optimiser with m_max > 1 temporal harmonics (eq. ``optimization``).

Checked against independent computations: the time-shift group and its gauges in closed form
(rotation of harmonic m by m phi); the collocation's speed and work of a multi-harmonic forcing
against the paper's finite-mode sums :math:`U_{m_{max},k_{max}}`, :math:`W_{m_{max},k_{max}}`
at small amplitude; the nonlinear optima against the linear optima of
:func:`~rftbench.linear.optimize.solve_linear_optimum` (departure :math:`O(A^2)`), against
IPOPT on the full NLP, and against the time-stepper.
"""
import json
import math

import numpy as np
import pytest

import rftbench
from rftbench import optimize as opt
from rftbench._util import Status
from rftbench.cli import main
from rftbench.linear.optimize import solve_linear_optimum
from rftbench.linear.theory import quadratic_forms

K_MAX = 3
#: K = 13 > 4 m_max for m_max <= 3 (check_time_resolution).  N = 16: at N = 12 the work-only
#: optimum (weight on psi_3) is 4.5e-5 off its N = 20 limit, a third of the departure at
#: A = 0.065 (measured 1 - U/U_lin = 1.26e-4 at N = 12, 7.78e-5 at 16, 7.72e-5 at 20)
GRID = dict(n=16, intervals=13)


@pytest.mark.parametrize("m_max", [1, 2, 3])
def test_time_shift_is_a_group_with_generator_and_gauges(m_max):
    """J_phi J_psi = J_(phi+psi), J_2pi = I, d/dphi J_phi c = shift_generator, J_phi preserves
    the linear speed and work; gauge_shift lands on |a| = |b| at the smallest such |phi|;
    delta_modulo_time_shift recovers a planted shift."""
    rng = np.random.default_rng(m_max)
    c = rng.standard_normal(2 * m_max * K_MAX)
    Q, D = quadratic_forms(m_max, K_MAX, 2 * math.pi, 1.0)
    J = lambda x, p: opt.time_shift(x, p, m_max)           # noqa: E731
    assert np.allclose(J(J(c, 0.3), 0.5), J(c, 0.8), rtol=0, atol=1e-14)
    assert np.allclose(J(c, 2 * math.pi), c, rtol=0, atol=1e-13)
    for x in (c @ Q @ c, c @ D @ c):
        assert J(c, 0.7) @ (Q if x == c @ Q @ c else D) @ J(c, 0.7) == pytest.approx(x, rel=1e-13)
    h = 1e-6
    assert np.allclose((J(c, h) - J(c, -h)) / (2 * h), opt.shift_generator(c, m_max), atol=1e-8)
    phi = opt.gauge_shift(c, m_max)
    a, b = np.split(J(c, phi), 2)
    assert abs(a @ a - b @ b) <= 1e-12 * (c @ c)
    g = [np.diff([v @ v for v in np.split(J(c, p), 2)])[0] for p in np.linspace(-abs(phi), abs(phi), 2001)[1:-1]]
    assert np.all(np.sign(g) == np.sign(g[0]))            # no root of the gauge nearer to 0
    d, p = opt.delta_modulo_time_shift(J(c, 0.4), c, m_max)
    assert d <= 1e-12 * np.linalg.norm(c) and math.isclose(math.remainder(p + 0.4, 2 * math.pi), 0, abs_tol=1e-12)


def test_leading_order_speed_and_work_are_the_papers_sums():
    r"""A random forcing in m_max = 2 harmonics: the collocation's :math:`\bar U` and :math:`W`
    at amplitude A approach :math:`c^TQc`, :math:`c^TDc` (eq. ``optimization``'s
    :math:`U_{2,k}`, :math:`W_{2,k}`; :func:`quadratic_forms`) with relative error
    :math:`O(A^2)`: measured ratio ~4 from A = 0.1 to 0.05, and small there."""
    m_max = 2
    c1 = np.random.default_rng(7).standard_normal(2 * m_max * K_MAX)
    c1 /= math.sqrt(0.5 * c1 @ c1)                          # amplitude 1
    Q, D = quadratic_forms(m_max, K_MAX, 2 * math.pi, 1.0)
    nlp = opt.OptimalForcingNLP(GRID["n"], GRID["intervals"], 3, "radau", K_MAX, c1, m_max=m_max)
    err = []
    for A in (0.1, 0.05):
        c = A * c1
        w, ok, _, _ = nlp.newton_orbit(c)
        assert ok
        ev = nlp.evaluate(w, c)
        err.append((abs(ev["mean_speed"] / (c @ Q @ c) - 1), abs(ev["work_per_period"] / (c @ D @ c) - 1)))
    (eu1, ew1), (eu2, ew2) = err
    assert eu2 <= 2e-3 and ew2 <= 2e-3, err
    assert 3 <= eu1 / eu2 <= 5 and 3 <= ew1 / ew2 <= 5, err


@pytest.mark.parametrize("m_max,kw,harmonic", [
    (2, dict(amplitude=0.1), 2),                                  # norm only: highest harmonic
    (3, dict(amplitude=None, work=1e-4, norm_constraint=False), 1),   # work only: harmonic 1
], ids=["norm m_max=2", "work m_max=3"])
def test_small_amplitude_optimum_approaches_the_linear_optimum(m_max, kw, harmonic):
    r"""The nonlinear optimum at small amplitude: its speed tends to the linear optimum of
    :func:`solve_linear_optimum` ``(m_max, k_max)`` with :math:`1-\bar U/U^{lin}\sim A^2`
    (exponent from two amplitudes a factor 2 apart), its work to :math:`W^*`, and its
    coefficients to the linear optimum's harmonic (norm only: the highest,
    :math:`r_{m,k}` grows with m; work only: m = 1, as eq. ``optimization`` finds)."""
    lo = solve_linear_optimum(m_max, K_MAX, work_constraint="work" in kw, norm_constraint="work" not in kw,
                              work=kw.get("work", 1.0))
    dep = []
    for scale in (1.0, 0.5):
        k = dict(kw)
        if k.get("amplitude"):
            k["amplitude"] *= scale
            U_lin = lo.mean_speed * k["amplitude"] ** 2
        else:
            k["work"] *= scale ** 2
            U_lin = lo.mean_speed * scale ** 2
        r = opt.solve_nonlinear_optimum(k_max=K_MAX, m_max=m_max, amplitudes="adaptive", tol=1e-10, **GRID, **k)
        assert r.status is Status.SUCCESS and r.steps[-1]["solver"] == "reduced", r.return_status
        assert r.a.shape == (m_max, K_MAX)
        assert r.linear["U"] == pytest.approx(U_lin, rel=1e-6)
        if "work" in k:
            assert r.details["mean_power"] == pytest.approx(k["work"], rel=1e-9)
        assert r.steps[-1]["harmonic_share"][harmonic - 1] >= 1 - 1e-4
        dep.append(1 - r.mean_speed / U_lin)
    assert 0 < dep[1] < dep[0] < 1e-2, dep
    assert math.log(dep[0] / dep[1]) / math.log(2) == pytest.approx(2, abs=0.2), dep


def test_reduced_and_ipopt_agree_with_two_harmonics():
    """Norm + work with m_max = 2 at A = 0.5: the work forces a mixture of the harmonics; both
    solvers converge on the same optimum."""
    kw = dict(k_max=K_MAX, m_max=2, amplitude=0.5, work=0.01, amplitudes="adaptive", tol=1e-9, **GRID)
    red = opt.solve_nonlinear_optimum(solver="reduced", **kw)
    ipo = opt.solve_nonlinear_optimum(solver="ipopt", **kw)
    assert red.status is Status.SUCCESS and ipo.status is Status.SUCCESS, (red.return_status, ipo.return_status)
    assert abs(red.mean_speed - ipo.mean_speed) <= 1e-9 * abs(ipo.mean_speed)
    c_r, c_i = np.r_[red.a.ravel(), red.b.ravel()], np.r_[ipo.a.ravel(), ipo.b.ravel()]
    assert opt.delta_modulo_time_shift(c_r, c_i, 2)[0] <= 1e-6 * np.linalg.norm(c_i)
    assert min(red.steps[-1]["harmonic_share"]) > 0.05          # both harmonics carry the optimum


def test_api_verifies_a_second_harmonic_optimum_by_time_stepping():
    """The norm-only optimum with m_max = 2 (in harmonic 2) re-simulated by method_a: the
    time-stepper agrees with the collocation's speed (the forcing basis of harmonic 2, its
    frequency 2 omega and its time derivative, is the time-stepper's forcing)."""
    r = rftbench.optimal_forcing(k_max=K_MAX, m_max=2, amplitude=0.5, verify_n=64, **GRID)
    d = r.to_dict()
    assert r.status.value == "success", d["message"]
    assert d["m_max"] == 2 and np.shape(d["a"]) == (2, K_MAX) and np.shape(d["linear_a"]) == (2, K_MAX)
    assert d["verified_relative_difference"] <= 1e-3


def test_cli_m_max_json(capfd):
    rc = main(["optimize", "--n", "12", "--intervals", "13", "--k-max", "3", "--m-max", "3",
               "--no-norm-constraint", "--work", "1e-4", "--no-verify", "--json"])
    out, _ = capfd.readouterr()
    d = json.loads(out.strip().splitlines()[-1])
    assert rc == 0 and d["m_max"] == 3 and np.shape(d["a"]) == np.shape(d["b"]) == (3, 3)
    assert len(d["harmonic_share"]) == 3 and d["harmonic_share"][0] > 0.999
