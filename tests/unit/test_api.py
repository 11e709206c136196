"""The public API (rftbench.api): every function, the Problem, the result contract."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

import rftbench
from rftbench import InputError, Problem, Status
from rftbench.cli import main
from rftbench.formulations import get_formulation
from rftbench.model import Cos, Params, Sin, two_mode

NOVEL = "examples/problems/novel.toml"


@pytest.fixture(autouse=True)
def _root(monkeypatch):
    from pathlib import Path
    monkeypatch.chdir(Path(__file__).resolve().parents[2])


def test_problem_constructors_and_one_omega():
    p = Problem.from_case("6")
    assert p.omega == p.forcing.omega == p.params.omega == 2 * math.pi and p.gamma == 1.0
    assert p.window == (5.0, 10.0) and p.t_end == 50.0 and p.source == {"case": "6"}
    q = p.with_parameters(omega=3.0)
    assert q.omega == 3.0 and q.params.omega == 3.0 and q.period == pytest.approx(2 * math.pi / 3)
    assert p.scaled(2.0).forcing.kappa0(0.3, 0.1) == pytest.approx(2 * p.forcing.kappa0(0.3, 0.1))
    f = Problem.from_file(NOVEL)
    assert (f.name, f.gamma, f.omega) == ("novel", 0.8, pytest.approx(3 * math.pi))
    custom = Problem(two_mode(Cos(2 * math.pi), Sin(2 * math.pi), normalize=False), gamma=0.5)
    assert custom.default_t_end == 10.0 and custom.default_window() == (8.0, 10.0)
    with pytest.raises(InputError, match="gamma must be > -1"):
        Problem(custom.forcing, gamma=-1.0)
    with pytest.raises(InputError, match="window"):
        Problem(custom.forcing, t_end=1.0, window=(0.5, 2.0))


def test_params_disagreeing_with_the_forcing_frequency_is_refused():
    f = Problem.from_case("6").forcing
    with pytest.raises(InputError, match="differs from the forcing"):
        get_formulation("method_a")(16, Params(omega=1.0), f)


def test_fingerprint_hashes_content_not_names():
    a, b = Problem.from_case("6"), Problem.from_file("examples/problems/case6.toml")
    assert a.fingerprint() == b.fingerprint()          # same physics, another spelling
    assert a.fingerprint() != a.scaled(1.01).fingerprint()
    assert a.fingerprint() != a.with_parameters(gamma=1.5).fingerprint()
    assert a.fingerprint() != Problem.from_case("7").fingerprint()


def test_linear_theory_result():
    r = rftbench.linear_theory("6", k_max=12)
    assert r.status is Status.SUCCESS and r.success
    assert r.mean_speed_converged == pytest.approx(-0.0176288757, rel=1e-8)
    d = r.to_dict()
    json.dumps(d, allow_nan=False)
    assert d["status"] == "success" and d["problem"] == "6" and len(d["problem_fingerprint"]) == 64
    # U is quadratic in the amplitude
    r2 = rftbench.linear_theory("6", amplitude=0.5)
    assert r2.mean_speed_converged == pytest.approx(0.25 * r.mean_speed_converged, rel=1e-12)
    with pytest.raises(AttributeError, match="no output"):
        r.nonexistent


def test_results_are_frozen():
    r = rftbench.linear_theory("6")
    with pytest.raises(Exception):
        r.status = Status.FAILED


def test_simulate_api_equals_cli(capsys):
    p = Problem.from_file(NOVEL)
    r = rftbench.simulate(p, method="method_a", n=32, t_end=2.0, window=(4 / 3, 2.0))
    assert r.success and r.steps > 0 and r.arrays is None
    assert main(["simulate", NOVEL, "--method", "method_a", "--n", "32", "--t-end", "2",
                 "--window", str(4 / 3), "2", "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    for k in ("mean_speed", "displacement_window", "predicted_displacement_window", "steps",
              "x0_final", "problem_fingerprint"):
        assert cli[k] == r.to_dict()[k], k
    t = rftbench.simulate(p, n=32, t_end=2.0, window=(4 / 3, 2.0), trajectory=True)
    assert t.arrays["X"].shape == (t.n_samples, 33, 2) and t.mean_speed == r.mean_speed


def test_simulate_accepts_gamma_omega_overrides():
    base = rftbench.simulate("6", n=16, t_end=1.0, window=(0.5, 1.0))
    g = rftbench.simulate("6", n=16, t_end=1.0, window=(0.5, 1.0), gamma=2.0)
    w = rftbench.simulate("6", n=16, t_end=1.0, window=(0.5, 1.0), omega=4.0)
    assert g.gamma == 2.0 and w.omega == 4.0
    assert len({base.displacement_window, g.displacement_window, w.displacement_window}) == 3


def test_periodic_orbit_and_the_time_stepper_agree_on_a_user_problem():
    """The example problem not from the paper: the collocated orbit's speed along the body
    against method_a Richardson-extrapolated in N (second order) after the transient."""
    p = Problem.from_file(NOVEL)
    orbit = rftbench.periodic_orbit(p, n=24, intervals=24)
    assert orbit.status == "success" and orbit.iterations <= 8
    assert abs(orbit.rotation_per_period) < 1e-10
    v = [rftbench.simulate(p, n=n, t_end=2.0, window=(4 / 3, 2.0), rtol=1e-9).mean_speed
         for n in (32, 64)]
    rich = v[1] + (v[1] - v[0]) / 3.0
    err = abs(v[1] - rich)                           # the N = 64 discretisation error estimate
    assert abs(rich - orbit.mean_speed_body) <= err / 5, (v, rich, orbit.mean_speed_body)


def test_optimal_forcing_small():
    r = rftbench.optimal_forcing(12, 8, 4, amplitude=0.25, verify=False)
    assert r.success and r.status in (Status.SUCCESS, Status.ACCEPTABLE)
    assert r.solver_status == "Newton_KKT_Converged"      # the default solver, reduced
    assert np.linalg.norm(r.a) == pytest.approx(0.25, rel=1e-9)
    assert r.mean_speed < 0 and abs(r.mean_speed / r.linear_mean_speed - 1) < 0.02
    json.dumps(r.to_dict(), allow_nan=False)


def test_method_may_be_a_class_and_methods_lists_the_registry():
    cls = get_formulation("method_b")
    r = rftbench.simulate("6", method=cls, n=16, t_end=0.1, dt=1e-3, window=None)
    assert r.success and r.method == "method_b"
    assert [m["name"] for m in rftbench.methods()] == list(rftbench.api.FORMULATIONS)
    with pytest.raises(InputError, match="registered name or a Formulation"):
        rftbench.simulate("6", method=3)


@pytest.mark.parametrize("call, msg", [
    (lambda: rftbench.simulate("6", n=2), "N must be >= 4"),
    (lambda: rftbench.simulate("6", n=16, t_end=-1.0), "t_end must be > 0"),
    (lambda: rftbench.simulate("6", n=16, samples_per_period=2), "samples_per_period"),
    (lambda: rftbench.simulate("nosuch"), "unknown case"),
    (lambda: rftbench.periodic_orbit("semicircle"), "zero forcing"),
    (lambda: rftbench.periodic_orbit("6", scheme="euler"), "scheme"),
    (lambda: rftbench.linear_theory("6", k_max=0), "k_max"),
    (lambda: rftbench.optimal_forcing(amplitude=1.0, norm_constraint=False, work=1e-3), "no amplitude"),
    (lambda: Problem.load("6", constants={"q": 1.0}), "constants apply to problem files"),
])
def test_bad_input_is_one_line(call, msg):
    with pytest.raises(InputError, match=msg) as info:
        call()
    assert "\n" not in str(info.value)


def test_status_vocabulary():
    assert [s.value for s in Status] == ["success", "acceptable", "failed", "error", "crashed"]
    assert Status.of(0) is Status.SUCCESS and Status.of(-1) is Status.FAILED
    assert Status.of(None) is Status.SUCCESS and Status.of("Acceptable") is Status.ACCEPTABLE
    assert [s.ok for s in Status] == [True, True, False, False, False]
    with pytest.raises(InputError):
        Status.of("converged")


def test_linear_optimum_status_and_closed_form():
    r = rftbench.linear_optimum(1, 8, work_constraint=False, starts=3, seed=4)
    assert r.status is Status.SUCCESS and r.solver_status == "Solve_Succeeded" and r.feasible
    assert r.mean_speed == pytest.approx(r.closed_form_mean_speed, rel=1e-8)
    printed = rftbench.linear_optimum(1, 12, work=1.0, starts=2)     # eq. optimization2 as printed
    assert printed.status is Status.FAILED and not printed.success and not printed.feasible
