r"""The penalty formulation (:mod:`rftbench.formulations.penalty`): its option ``beta``, its
energy (a Lyapunov function for every beta), its convergence to the inextensible limit at rate
1/beta, its stretch max|T|/beta, its cost independent of beta, and failures with partial
results.  The battery and the generic order tests run it through the registry
(``tests/verification``)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from rftbench import diagnostics as dg
from rftbench._util import InputError
from rftbench.cases import get_case
from rftbench.formulations.penalty import BETA_DEFAULT, Penalty, discrete_energy


def _run(case, n, beta, t_end, t_eval=None, rtol=1e-10):
    c = get_case(case)
    te = [0.0, t_end] if t_eval is None else t_eval
    tr = Penalty(n, c.params, c.forcing, beta=beta).solve(c.shape, (0.0, t_end), t_eval=te,
                                                          rtol=rtol)
    assert tr.success, tr.message
    return tr


@pytest.mark.parametrize("beta", [0.0, -1.0, math.nan, math.inf, "x"])
def test_bad_beta_is_one_line_input_error(beta):
    with pytest.raises(InputError) as exc:
        Penalty(16, beta=beta)
    assert "beta" in str(exc.value) and "\n" not in str(exc.value)


def test_default_beta_and_info():
    assert Penalty(16).beta == BETA_DEFAULT
    assert Penalty(16, beta=1e3).beta == 1e3
    assert "beta" in Penalty.info()


def test_energy_is_a_lyapunov_function_of_the_passive_scheme():
    r"""Passive semicircle at a soft spring (beta = 1e3, so the stretching energy is not
    negligible): :math:`E_h` (bending + stretching, the scheme's own energy) never increases,
    to round-off relative to its initial value, over the initial layer and the relaxation."""
    te = np.concatenate([np.linspace(0.0, 1e-4, 21), np.linspace(2e-4, 0.02, 50)])
    tr = _run("semicircle", 16, 1e3, 0.02, te)
    E = [discrete_energy(th, 1.0 + T / 1e3, 1e3) for th, T in zip(tr.raw.theta, tr.raw.tension)]
    stretch = [0.5e-3 * np.sum(T ** 2) / 16 for T in tr.raw.tension]
    assert max(stretch) > 1e-6 * E[0]                     # the spring does work here
    assert np.max(np.diff(E)) <= 1e-12 * E[0], np.max(np.diff(E)) / E[0]


def test_converges_to_the_inextensible_limit_at_rate_one_over_beta():
    r"""Semicircle, N = 16, t = 0.004: :math:`\max|\mathbf X_\beta-\mathbf X_{10^{10}}|` for
    beta = 1e2..1e5 (four refinements by 10) has least-squares slope -1 +- 0.15 in beta
    (measured -0.99; the errors are 0.5/beta, far above the rtol 1e-10 floor)."""
    ref = _run("semicircle", 16, 1e10, 0.004).X[-1]
    betas = [1e2, 1e3, 1e4, 1e5, 1e6]
    errs = [float(np.max(np.abs(_run("semicircle", 16, b, 0.004).X[-1] - ref))) for b in betas]
    slope = dg.fit_order(betas, errs)
    assert abs(slope + 1.0) <= 0.15, (slope, errs)


def test_stretch_is_tension_over_beta():
    r"""The chain's inextensibility defect is the spring's stretch,
    :math:`\max||\mathbf D_j|N-1|=\max|T|/\beta` (wave test, N = 32, beta = 1e4: 4.7e-7)."""
    tr = _run("wave", 32, 1e4, 0.17, np.linspace(0.0, 0.17, 11))
    e = dg.inextensibility_error(tr)
    assert e == pytest.approx(float(np.max(np.abs(tr.raw.tension))) / 1e4, rel=1e-6)
    assert e > 1e-8                       # a penalty method: inextensible only to O(1/beta)


def test_cost_does_not_grow_with_beta():
    r"""Stiffness grows like beta N^2, but in the (C, theta_j, T_j) coordinates IDAS' steps do
    not: wave test, N = 32, rtol 1e-9, beta = 1e4 and 1e10 (measured 650 and 662 steps at rtol
    1e-10); a budget of 1.5x."""
    s = [_run("wave", 32, b, 0.17, rtol=1e-9).counters.steps for b in (1e4, 1e10)]
    assert s[1] <= 1.5 * s[0], s


def test_failure_returns_status_and_partial_samples():
    class Starved(Penalty):
        max_steps = 30

    c = get_case("wave")
    tr = Starved(16, c.params, c.forcing).solve(c.shape, (0.0, 0.17),
                                                t_eval=np.linspace(0.0, 0.17, 18), rtol=1e-9)
    assert tr.status == -1 and "IDAS failed" in tr.message
    assert 1 <= tr.t.size < 18 and tr.X.shape == (tr.t.size, 17, 2)


def test_with_beta_is_the_modulus_of_its_instances_and_of_the_cli(capsys):
    """``Penalty.with_beta`` (what ``--beta`` passes to the API): its instances default to
    that modulus (the stretch max|T|/beta then scales like 1/beta: the penalty error is not
    hidden by a default), the registry is untouched, and ``rftbench simulate --beta`` reports
    the modulus it ran with."""
    import json

    from rftbench import simulate
    from rftbench.cli import main
    from rftbench.formulations import FORMULATIONS

    cls = Penalty.with_beta(1e4)
    c = get_case("6")
    assert cls(8, c.params, c.forcing).beta == 1e4 and cls.name == "penalty"
    assert FORMULATIONS["penalty"] is Penalty and Penalty.default_beta == BETA_DEFAULT
    soft = simulate("6", cls, 8, t_end=0.5, rtol=1e-8).inextensibility_error_max
    stiff = simulate("6", Penalty.with_beta(1e6), 8, t_end=0.5, rtol=1e-8).inextensibility_error_max
    assert 50.0 < soft / stiff < 200.0                       # ~ 1/beta: 100
    assert main(["simulate", "6", "--method", "penalty", "--beta", "1e4", "--n", "8",
                 "--t-end", "0.5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["beta"] == 1e4 and out["method"] == "penalty"
    assert abs(out["inextensibility_error_max"] / soft - 1.0) < 0.05   # rtol 1e-6 vs 1e-8


def test_step_matrix_is_the_bdf1_iteration_matrix():
    r"""``idas_iteration_matrix`` on a DAE with a known Jacobian, x' = -a x + z, 0 = z - b x:
    [[1/h + a, -1], [-b, 1]]; and penalty's (an ODE) is (1/h) I - f_x, square of size 2N + 2."""
    import casadi as ca

    from rftbench.formulations.base import idas_iteration_matrix

    a, b, h = 3.0, 5.0, 1e-2
    x, z, t = ca.SX.sym("x"), ca.SX.sym("z"), ca.SX.sym("t")
    dae = ca.Function("toy", [x, z, t, ca.SX.sym("p", 0), ca.SX.sym("u", 0)],
                      [-a * x + z, z - b * x], ["x", "z", "t", "p", "u"], ["ode", "alg"])
    J = idas_iteration_matrix(dae, [1.0], [2.0], 0.0, h)
    assert np.allclose(J, [[1 / h + a, -1.0], [-b, 1.0]], rtol=1e-14, atol=0)
    c = get_case("6")
    P = Penalty(8, c.params, c.forcing)
    J = P.step_matrix(c.shape, 0.0, h)
    assert J.shape == (18, 18)
    x0 = P.initial_state(c.shape)
    f = P._build()["f"]
    col = 5                                            # a tension state: stiff, beta N^2
    e = np.zeros(18)
    e[col] = 1e-3
    fd = (np.asarray(f(x0 + e, 0.0)).ravel() - np.asarray(f(x0 - e, 0.0)).ravel()) / 2e-3
    ref = -fd
    ref[col] += 1.0 / h
    assert np.allclose(J[:, col], ref, rtol=1e-6, atol=1e-6 * np.max(np.abs(ref)))


def test_case6_space_study_runs_the_declared_asymptotic_ladder(monkeypatch):
    """The report's case-6 space order (section ``verify_orders``) runs ``penalty`` on its
    declared ``Tuning.ns_case6`` (N = 64..1024: LS 2.08; the section's N = 8..128 gave 2.57,
    pre-asymptotic, local slopes 2.92 -> 2.03; formulation notes) in full mode; quick mode
    leaves it to the full report (no quick ladder declared) and says so; the ladder is
    validated (>= 5 doubling levels).  No solves: a recording context."""
    from rftbench.formulations.base import Tuning
    from rftbench.report.compute import verify as V
    from rftbench.sweep.runners import get_runner

    tun = Penalty.get_tuning()
    assert tun.ns_case6 == (64, 128, 256, 512, 1024) and tun.ns_case6_quick == ()
    for bad in ((64, 128, 256, 512), (64, 128, 256, 512, 1000)):
        with pytest.raises(InputError):
            Tuning(ns_case6=bad)

    class Rec:
        def __init__(self, quick):
            self.quick, self.points = quick, []

        def compute(self, command, params):
            if command == "simulate":
                self.points.append(get_runner(command).normalize(dict(params)))
            return {"status": "failed", "message": "recorded only"}, None

        def items(self, seq, what):
            return list(seq)

        def __getattr__(self, name):                     # check, claim, save_json, ...
            return lambda *a, **k: None

    monkeypatch.setattr(V, "formulations", lambda: {"penalty": Penalty})
    for quick in (True, False):
        ctx = Rec(quick)
        out = V.compute_verify_orders(ctx)
        ns = [p["n"] for p in ctx.points if p["case"] == "6" and p["window"] == [5.0, 10.0]
              and p["rtol"] == 1e-10 and p["t_end"] == 10.0]
        if quick:
            assert ns == [] and out["full_only"] == ["penalty (N = 64..1024)"], (ns, out["full_only"])
        else:
            assert ns[:5] == [64, 128, 256, 512, 1024] and out["full_only"] == [], ns
