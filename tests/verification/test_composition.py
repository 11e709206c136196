"""Periodic composition of long runs (:mod:`rftbench.composition`, ``simulate(compose_after=)``).

The claim: for a fixed-step run whose step divides the period, integrating ``m`` periods and
composing the rest from the last period's rigid motion gives the full run's samples to
round-off; where the shape is not periodic to ``compose_tol`` the whole span is integrated
(and then the result is the full run's, bitwise).  The rotating problem (two harmonics: the
swimmer turns by ~2e-5 rad per period) makes an unrotated or wrongly indexed composition visible.
"""
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from rftbench import api
from rftbench._util import InputError
from rftbench.cli import main
from rftbench.composition import composed_times, compose_samples, rigid_fit
from rftbench.diagnostics import rotation_matrix
from rftbench.formulations.base import RawSolution

ROTATING = """name = "rotating"
[forcing]
kappa0 = "sin(2*pi*s - omega*t) + 0.8*cos(pi*s - 2*omega*t)"
[time]
t_end = 8.0
window = [5.0, 8.0]
"""
SCALARS = ("displacement_window", "predicted_displacement_window", "mean_speed",
           "end_to_end_final", "elastic_energy_final")


@pytest.fixture(scope="module")
def rotating(tmp_path_factory):
    path = tmp_path_factory.mktemp("comp") / "rotating.toml"
    path.write_text(ROTATING)
    return str(path)


def _curve(rng, n=9):
    s = np.linspace(0.0, 1.0, n)
    return np.stack([s, 0.2 * np.sin(3.0 * s + rng.uniform(0, 3))], axis=1)


@settings(max_examples=40)
@given(phi=st.floats(-3.1, 3.1), bx=st.floats(-5, 5), by=st.floats(-5, 5),
       seed=st.integers(0, 2**16))
def test_rigid_fit_recovers_a_rigid_motion(phi, bx, by, seed):
    A = _curve(np.random.default_rng(seed))
    B = A @ rotation_matrix(phi).T + np.array([bx, by])
    p, b, res = rigid_fit(A, B)
    assert abs(math.remainder(p - phi, 2 * math.pi)) <= 1e-12
    assert np.max(np.abs(b - [bx, by])) <= 1e-12 and res <= 1e-12


def test_rigid_fit_residual_measures_a_shape_change():
    A = _curve(np.random.default_rng(0))
    B = A.copy()
    B[4, 1] += 1e-6                       # one node moved: no rigid motion maps A onto B
    assert 5e-7 <= rigid_fit(A, B)[2] <= 1e-6


def test_composed_times_map_every_output_to_its_phase():
    P = 0.5
    t = np.sort(np.append(np.linspace(0.0, 6.0, 61), 4.33))    # a window end off the grid
    t_int, src, j = composed_times(t, P, 3)
    assert t_int[0] == 0.0 and t_int[-1] == pytest.approx(1.5, abs=1e-15)
    assert np.all(np.diff(t_int) > 0)
    # every output time is its source's plus whole periods (j = 0: integrated itself)
    assert np.max(np.abs(t_int[src] + j * P - t)) <= 1e-12
    assert np.all(j[t <= 1.5 + 1e-12] == 0) and np.all(j[t > 1.5 + 1e-12] >= 1)
    assert np.all(t_int[src[j > 0]] >= 1.0 - 1e-12)               # sources in the last period
    assert np.min(np.abs(t_int - (1.0 + 4.33 % P))) <= 1e-12      # the off-grid phase


def test_compose_samples_moves_copies_by_powers_of_g():
    rng = np.random.default_rng(1)
    X0 = _curve(rng)
    t = np.linspace(0.0, 5.0, 21)
    t_int, src, j = composed_times(t, 1.0, 2)
    phi, b = 0.3, np.array([0.1, -0.2])
    # an exactly rigid-periodic history: X(t + 1) = g X(t)
    def g_pow(k, X):
        Y = X
        for _ in range(k):
            Y = Y @ rotation_matrix(phi).T + b
        return Y
    def at(tt):
        k, tau = divmod(tt, 1.0)
        return g_pow(int(round(k)), X0 + tau * np.array([0.0, 0.05]))
    raw = RawSolution(t_int, np.stack([at(x) for x in t_int]), np.zeros((t_int.size, 3)),
                      np.zeros(3), theta=np.zeros((t_int.size, 8)))
    out = compose_samples(raw, t, src, j, phi, b)
    exact = np.stack([at(x) for x in t])
    assert np.max(np.abs(out.X - exact)) <= 1e-12
    assert np.allclose(out.theta[:, 0], j * phi, atol=1e-15)


@pytest.mark.parametrize("method", ["method_b", "method_b_bdf2"])
@pytest.mark.parametrize("problem", ["8", "rotating"])
def test_composed_fixed_step_run_is_the_full_run(method, problem, rotating):
    prob = rotating if problem == "rotating" else problem
    kw = dict(samples_per_period=20, trajectory=True, dt=2e-3, t_end=8.0, window=(5.0, 8.0))
    full = api.simulate(prob, method, 12, **kw)
    comp = api.simulate(prob, method, 12, compose_after=3, **kw)
    assert full.success and comp.success and comp.composition == "composed"
    assert comp.composition_residual <= 1e-14 and comp.periods_integrated == 3
    assert comp.steps == 1500 and full.steps == 4000
    if problem == "rotating":
        assert abs(comp.rotation_per_period) >= 1e-5       # the composition must rotate
    for key in ("t", "X", "kappa", "theta"):
        a, b = np.asarray(full.arrays[key]), np.asarray(comp.arrays[key])
        assert a.shape == b.shape and np.max(np.abs(a - b)) <= 1e-12, key
    assert np.max(np.abs(full.arrays["tension"] - comp.arrays["tension"])) <= 1e-9
    for key in SCALARS:
        a, b = getattr(full, key), getattr(comp, key)
        assert abs(a - b) <= 1e-12 * max(abs(a), 1e-3), key
    assert comp.inextensibility_error_max <= 1e-13


def test_not_periodic_integrates_in_full_and_says_why(rotating):
    kw = dict(samples_per_period=20, rtol=1e-8, t_end=8.0)
    full = api.simulate(rotating, "method_a", 12, **kw).to_dict()
    comp = api.simulate(rotating, "method_a", 12, compose_after=3, compose_tol=1e-15,
                        **kw).to_dict()
    assert comp["composition"].startswith("integrated in full: the shape residual over "
                                          "period 3")
    assert comp["composition_residual"] > 1e-15 and comp["periods_integrated"] == 8.0
    for key in SCALARS + ("x0_final", "steps", "inextensibility_error_max"):
        assert comp[key] == full[key], key
    assert comp["wall_time_s"] > full["wall_time_s"] * 0.5      # both runs' cost


def test_step_not_dividing_the_period_is_caught():
    """A window end off the output grid: the fixed step no longer divides the period, the
    shape one period apart differs (2.9e-6 at N = 16), and the run is integrated in full."""
    kw = dict(samples_per_period=20, dt=2e-3, t_end=6.0, window=(2.0, 4.111))
    novel = str(Path(__file__).resolve().parents[2] / "examples" / "problems" / "novel.toml")
    full = api.simulate(novel, "method_b", 16, **kw)
    comp = api.simulate(novel, "method_b", 16, compose_after=3, **kw)
    assert comp.composition.startswith("integrated in full") and comp.composition_residual > 1e-8
    assert comp.displacement_window == full.displacement_window


def test_short_run_and_failure_paths():
    short = api.simulate("6", "method_b", 8, dt=5e-3, t_end=2.0, compose_after=3)
    assert short.success and short.composition.startswith("not needed")
    assert short.steps == 400
    # a failure within the integrated periods is the failed result, not a composition
    # (Newton diverges at the first step of this absurd amplitude)
    bad = api.simulate("6", "method_b", 8, dt=0.25, t_end=10.0, amplitude=200.0,
                       compose_after=3)
    assert not bad.success and bad.composition == "failed within the integrated periods"


@pytest.mark.parametrize("kw, msg", [
    ({"compose_after": 1}, "compose_after must be >= 2"),
    ({"compose_after": 2.5}, "compose_after must be an integer"),
    ({"compose_after": 3, "compose_tol": float("nan")}, "compose_tol"),
    ({"compose_after": 3, "compose_tol": -1.0}, "compose_tol must be > 0"),
    ({"compose_tol": 0.0}, "compose_tol must be > 0"),         # without compose_after too
])
def test_bad_composition_input(kw, msg):
    with pytest.raises(InputError, match=msg):
        api.simulate("6", "method_b", 8, dt=1e-2, t_end=5.0, **kw)


def test_cli_compose_after(capfd):
    import json

    assert main(["simulate", "6", "--method", "method_b", "--n", "8", "--dt", "5e-3",
                 "--t-end", "6", "--compose-after", "3", "--json"]) == 0
    out = json.loads(capfd.readouterr().out)
    assert out["composition"] == "composed" and out["steps"] == 600
    assert main(["simulate", "6", "--compose-after", "1"]) == 2
    err = capfd.readouterr().err
    assert "compose-after must be >= 2" in err and "Traceback" not in err


def test_cli_compose_tol(capfd):
    """``--compose-tol`` reaches ``simulate``: below the run's shape residual (round-off,
    ~1e-16) the run is integrated in full, and a non-positive value is a one-line error."""
    import json

    assert main(["simulate", "6", "--method", "method_b", "--n", "8", "--dt", "5e-3",
                 "--t-end", "6", "--compose-after", "3", "--compose-tol", "1e-30",
                 "--json"]) == 0
    out = json.loads(capfd.readouterr().out)
    assert out["composition"].startswith("integrated in full") and out["steps"] == 1200
    assert main(["simulate", "6", "--compose-after", "3", "--compose-tol", "0"]) == 2
    err = capfd.readouterr().err
    assert "compose-tol must be > 0" in err and "Traceback" not in err
