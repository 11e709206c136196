r"""Verification of the nonlinear optimal forcing (:mod:`rftbench.optimize`).

The NLP (IPOPT on the collocation of Thm. ``thm:periodic`` with the forcing coefficients as
decision variables) is checked against its linear limit (eqs. ``optimization``,
``optimization2``, closed forms of :mod:`rftbench.linear.optimize`), its constraints, its
starting point and an independent time-stepper.  Small sizes (N <= 16, K <= 16,
k_max <= 6) keep the file well under 90 s on two cores.  Deterministic (no random draws).
"""
from __future__ import annotations

import json

import numpy as np
import pytest

from rftbench.cli import main
from rftbench.optimize import (delta_modulo_time_shift, linear_start, solve_nonlinear_optimum,
                               time_shift, verify_by_time_stepping)

SMALL = dict(n=12, intervals=8, k_max=4)
MED = dict(n=16, intervals=16, k_max=6)


@pytest.fixture(scope="module")
def medium_optimum():
    """A = 1 with continuation 0.25, 0.5, 1 (N = K = 16, k_max = 6): ~5 s."""
    res = solve_nonlinear_optimum(amplitude=1.0, **MED)
    assert res.converged, [(s["amplitude"], s["return_status"]) for s in res.steps]
    return res


def test_small_amplitude_limit_is_the_linear_optimum():
    r"""$\bar U_{opt}(A)/A^2\to U^{lin}_{opt}$ (closed form, case 8): the remainder
    $r(A)=\bar U_{opt}/A^2-U^{lin}_{opt}$ is $r_0+cA^2$ with $r_0$ the (small) collocation
    error at N = 12, K = 8, so successive differences over A = 0.05, 0.1, 0.2 shrink by ~4;
    the coefficient change modulo time shift is $O(A^2)$ relative as well."""
    amps = (0.05, 0.1, 0.2)
    r, dc = [], []
    for A in amps:
        res = solve_nonlinear_optimum(amplitude=A, amplitudes=[A], **SMALL)
        assert res.converged, res.return_status
        U_unit = res.linear["U_unit"]
        r.append(res.mean_speed / A ** 2 - U_unit)
        dc.append(res.details["delta_modulo_time_shift"] / A)
    # the leading term: |r| is a small fraction of the linear optimum
    assert abs(r[0]) <= 5e-3 * abs(U_unit), (r, U_unit)
    ratio = (r[2] - r[1]) / (r[1] - r[0])
    assert 3.0 <= ratio <= 5.0, (r, ratio)                 # measured 4.0
    # nonlinear speeds are slower than A^2 U_lin: remainder of the sign of -U_lin
    assert r[2] > r[1] > r[0]
    ratio_c = dc[2] / dc[1]
    assert 3.0 <= ratio_c <= 5.0, dc                       # relative coefficient change ~ A^2


def test_optimum_satisfies_constraints(medium_optimum):
    res = medium_optimum
    A = res.amplitude
    assert abs(np.linalg.norm(res.a) ** 2 / A ** 2 - 1) <= 1e-9
    assert abs(np.linalg.norm(res.b) ** 2 / A ** 2 - 1) <= 1e-9
    for s in res.steps:
        assert s["status"] in ("optimal", "acceptable")
        assert s["constraint_violation"] <= 1e-9
        assert s["collocation_violation"] <= 1e-9


def test_work_and_norm_constraints():
    """Both constraints (analogue of eq. ``optimization2`` with a feasible W)."""
    W = 0.0105
    res = solve_nonlinear_optimum(amplitude=0.5, work=W, **SMALL)
    assert res.converged
    assert abs(res.work_per_period / W - 1) <= 1e-9
    assert abs(np.linalg.norm(res.a) - 0.5) <= 1e-9 and abs(np.linalg.norm(res.b) - 0.5) <= 1e-9


def test_work_only_with_time_shift_gauge():
    r"""Analogue of eq. ``optimization`` (no norm): W = target and the gauge |a| = |b|."""
    W = 1e-3
    res = solve_nonlinear_optimum(amplitude=None, work=W, norm_constraint=False, **SMALL)
    assert res.converged, [(s["amplitude"], s["return_status"]) for s in res.steps]
    assert abs(res.work_per_period / W - 1) <= 1e-9
    assert abs(np.linalg.norm(res.a) - np.linalg.norm(res.b)) <= 1e-8
    lin = res.linear
    assert res.mean_speed <= lin["U"] * 0.9          # of the order of the linear optimum
    # (the linear optimum is not feasible here: its *nonlinear* work differs from W, so its
    # nonlinear speed is no lower bound; the norm-constrained tests make that comparison)
    assert abs(res.steps[-1]["nonlinear_work_of_linear_optimum"] / W - 1) > 1e-3


def test_optimum_beats_linear_optimum_evaluated_nonlinearly(medium_optimum):
    """IPOPT starts at the (scaled) linear optimum, so the optimum is at least as fast; at
    A = 1 the measured gain is ~0.1 % of the speed (nonlinear speed ~3.5 % below A^2 U_lin)."""
    for s in medium_optimum.steps:
        U, Ulin_nl = s["mean_speed"], s["nonlinear_speed_of_linear_optimum"]
        assert U <= Ulin_nl, s
        assert abs(U - Ulin_nl) <= 0.01 * abs(U)            # a small improvement
        assert abs(U) < abs(s["linear_optimum_speed"])        # nonlinear saturation


def test_time_shift_helpers():
    c = np.array([1.0, 0.2, -0.3, 0.5])
    assert np.allclose(time_shift(time_shift(c, 0.4), -0.4), c)
    d, phi = delta_modulo_time_shift(time_shift(c, 0.7), c)
    assert d <= 1e-12 and abs(phi + 0.7) <= 1e-12
    lin = linear_start(4, None, 1e-3, False)          # work-only start is gauged
    assert abs(np.linalg.norm(lin["a"]) - np.linalg.norm(lin["b"])) <= 1e-10


def test_time_stepper_reproduces_the_optimised_speed(medium_optimum):
    r"""method_a from a straight fibre, window [2, 4] (two periods after the transient),
    N = 128, 256 and Richardson (second order in space).  Measured: relative agreement
    ~4e-4 with the N = 16, K = 16 collocation optimum; asserted 2e-3."""
    res = medium_optimum
    v = [verify_by_time_stepping(res.a, res.b, n=n) for n in (128, 256)]
    assert all(x["status"] == "ok" for x in v)
    rich = v[1]["mean_speed"] + (v[1]["mean_speed"] - v[0]["mean_speed"]) / 3.0
    assert abs(rich - res.mean_speed) <= 2e-3 * abs(res.mean_speed), (rich, res.mean_speed)
    assert abs(v[1]["speed_magnitude"] - abs(v[1]["mean_speed"])) <= 1e-3 * abs(v[1]["mean_speed"])


def test_forced_failure_is_a_status_not_an_exception():
    res = solve_nonlinear_optimum(amplitude=0.5, max_iter=1, **SMALL)
    assert res.status == "failed" and not res.converged
    assert res.steps[-1]["return_status"] == "Maximum_Iterations_Exceeded"
    assert len(res.steps) == 1                        # the continuation stops at the failure
    d = res.as_dict()
    assert d["status"] == "failed"


@pytest.mark.parametrize("bad", [dict(n=4), dict(k_max=0), dict(amplitude=float("nan")),
                                 dict(amplitude=-1.0), dict(work=-1.0), dict(work=float("inf")),
                                 dict(norm_constraint=False, amplitude=None),
                                 dict(norm_constraint=False, amplitude=1.0, work=1e-3)])
def test_bad_input_raises_value_error(bad):
    kw = dict(SMALL, amplitude=1.0)
    kw.update(bad)
    with pytest.raises(ValueError):
        solve_nonlinear_optimum(**kw)


def test_cli_json_and_exit_codes(capfd):
    rc = main(["optimize", "--n", "12", "--intervals", "8", "--k-max", "4", "--amplitude", "0.5",
               "--verify-n", "64", "--json"])
    out, err = capfd.readouterr()
    assert rc == 0 and err == ""
    d = json.loads(out.strip().splitlines()[-1])
    for key in ("status", "mean_speed", "work_per_period", "a", "b", "verified_mean_speed",
                "wall_time_s", "iterations", "constraint_violation", "n", "intervals", "k_max",
                "amplitude"):
        assert key in d, key
    assert d["status"] == "optimal" and len(d["a"]) == 4
    assert abs(d["verified_mean_speed"] - d["mean_speed"]) <= 5e-3 * abs(d["mean_speed"])
    for argv in (["optimize", "--n", "4"], ["optimize", "--k-max", "0"],
                 ["optimize", "--amplitude", "nan"], ["optimize", "--amplitude", "-1"],
                 ["optimize", "--work", "-2"], ["optimize", "--no-norm-constraint"]):
        rc = main(argv)
        out, err = capfd.readouterr()
        assert rc == 2 and out == "" and len(err.strip().splitlines()) == 1, (argv, err)
