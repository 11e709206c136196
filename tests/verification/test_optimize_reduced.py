r"""The reduced-space Newton-KKT solver of the nonlinear optimum (``solver='reduced'``).

Checked against independent computations: its reduced gradient, constraint Jacobian and
Hessian against finite differences of Newton orbits; its optima against IPOPT on the full
NLP (same discrete problem, a different algorithm); its convergence rate; a KKT point that is
a maximum (the backward-swimming stroke) flagged as not a minimum; failures as statuses.
"""
import math

import numpy as np
import pytest

from rftbench import optimize as opt
from rftbench._util import InputError, Status
from rftbench.cli import main

SMALL = dict(n=12, intervals=8, k_max=4)


def _nlp_at(A=0.5, work=None, norm=True, gamma=1.0, omega=2 * math.pi, seed=0, m_max=1):
    """An NLP, a perturbed scaled linear optimum c (seeded), its orbit w and the parameters q
    (``m_max > 1``: K = 4 m_max + 1, the coarsest grid ``check_time_resolution`` accepts)."""
    lin = opt.linear_start(SMALL["k_max"], A if norm else None, work, norm, gamma, omega, m_max)
    c = np.concatenate([lin["a"], lin["b"]])
    c = c + 0.05 * np.linalg.norm(c) * np.random.default_rng(seed).standard_normal(c.size) / math.sqrt(c.size)
    K = SMALL["intervals"] if m_max == 1 else 4 * m_max + 1
    nlp = opt.OptimalForcingNLP(SMALL["n"], K, 3, "radau", SMALL["k_max"], c, gamma, omega,
                                m_max=m_max)
    w, ok, _, _ = nlp.newton_orbit(c)
    assert ok
    T = 2 * math.pi / omega
    q = [lin["amplitude"] ** 2, T * (work if work is not None else lin["W"]),
         abs(lin["U_unit"]) * lin["amplitude"] ** 2]
    return nlp, w, c, q


def _orbit(nlp, c, w):
    w2, ok, _, _ = nlp.newton_orbit(c, guess=w, tol=1e-13)
    assert ok
    return w2


@pytest.mark.parametrize("m_max", [1, 2])
@pytest.mark.parametrize("norm,work", [(True, False), (False, True), (True, True)])
def test_reduced_derivatives_against_finite_differences(norm, work, m_max):
    r"""``grad_f`` = d/dc of :math:`\bar U(w(c),c)/f_s` along the orbits, ``A`` = d/dc of the
    kept constraint rows, and the reduced Hessian = d/dc of :math:`\nabla_cL` at fixed
    :math:`\lambda_e` — all by central differences of Newton orbits (h = 1e-5).  With
    ``m_max = 2`` (8 coefficients per harmonic pair) the same for the forcing basis of harmonic
    2 (frequency 2 omega in p = Mc and in the Hessian blocks), and the phase gauge's row
    :math:`t\cdot c` with the generator :math:`t=m(-b_m,a_m)`."""
    nlp, w, c, q = _nlp_at(work=1e-3 if work else None, norm=norm, m_max=m_max)
    cons = (norm, work, "norm" if m_max == 1 or not norm else "phase")
    if cons[2] == "phase":
        q = opt.phase_parameters(q, c, m_max)
    K = nlp.reduced_kkt(*cons, q, w, c)
    lam = K["lam_e"] + 0.3                    # any fixed multipliers: the identity holds for all
    K = nlp.reduced_kkt(*cons, q, w, c, lam)
    Hr = nlp.reduced_hessian(*cons, K)
    nh = nlp.pc.nw + 3
    h = 1e-5
    fd_f, fd_e, fd_H = [], [], []
    for i in range(c.size):
        vals = []
        for sgn in (1, -1):
            ci = c.copy()
            ci[i] += sgn * h
            Ki = nlp.reduced_kkt(*cons, q, _orbit(nlp, ci, w), ci, lam)
            vals.append((Ki["ev"]["mean_speed"] / q[2], Ki["g"][nh:], Ki["grad_L"]))
        fd_f.append((vals[0][0] - vals[1][0]) / (2 * h))
        fd_e.append((vals[0][1] - vals[1][1]) / (2 * h))
        fd_H.append((vals[0][2] - vals[1][2]) / (2 * h))
    fd_f, fd_e, fd_H = np.array(fd_f), np.array(fd_e).T, np.array(fd_H).T
    assert np.max(np.abs(K["grad_f"] - fd_f)) <= 1e-7 * np.max(np.abs(fd_f))
    assert np.max(np.abs(K["A"] - fd_e)) <= 1e-7 * np.max(np.abs(fd_e))
    assert np.max(np.abs(Hr - fd_H)) <= 1e-6 * np.max(np.abs(fd_H))
    # stationarity of the least-squares multipliers: grad_L orthogonal to the rows of A
    K0 = nlp.reduced_kkt(*cons, q, w, c)
    assert np.max(np.abs(K0["A"] @ K0["grad_L"])) <= 1e-12 * np.max(np.abs(K0["grad_f"]))


CASES = {
    "norm": dict(amplitude=1.0),
    "work only": dict(amplitude=None, work=4e-4, norm_constraint=False),
    "norm and work": dict(amplitude=0.5, work=0.008),
    "omega pi, gamma 2": dict(amplitude=1.0, omega=math.pi, gamma=2.0),
}


@pytest.mark.parametrize("case", CASES)
def test_reduced_and_ipopt_give_the_same_optimum(case):
    """Same discrete problem, two algorithms: speeds within 1e-9 relative, coefficients within
    1e-6 (modulo a time shift), every step converged; the reduced one in fewer iterations."""
    kw = dict(SMALL, amplitudes="adaptive", tol=1e-9, **CASES[case])
    red = opt.solve_nonlinear_optimum(solver="reduced", **kw)
    ipo = opt.solve_nonlinear_optimum(solver="ipopt", **kw)
    assert red.status is Status.SUCCESS and ipo.status is Status.SUCCESS, (red.return_status, ipo.return_status)
    assert all(s["solver"] == "reduced" and s["return_status"] == "Newton_KKT_Converged" for s in red.steps)
    assert all(s["solver"] == "ipopt" for s in ipo.steps)
    assert abs(red.mean_speed - ipo.mean_speed) <= 1e-9 * abs(ipo.mean_speed)
    c_r, c_i = np.r_[red.a, red.b], np.r_[ipo.a, ipo.b]
    assert opt.delta_modulo_time_shift(c_r, c_i)[0] <= 1e-6 * np.linalg.norm(c_i)
    assert red.steps[-1]["kkt_error"] <= 1e-9 and red.steps[-1]["min_reduced_eigenvalue"] > 0
    assert red.constraint_violation <= 1e-9
    if CASES[case].get("work"):
        assert red.details["mean_power"] == pytest.approx(CASES[case]["work"], rel=1e-9)
    assert red.iterations < ipo.iterations


def test_quadratic_convergence_from_the_linear_optimum():
    """Exact reduced Hessian: the KKT error squares (e_{k+1} <= 10 e_k^2 once e_k < 1e-2) and
    the phase stage converges in at most 4 iterations at N = 12, K = 8, A = 1."""
    nlp, w, c, q = _nlp_at(A=1.0, seed=1)
    msgs = []
    r = nlp.reduced_newton(True, False, "phase", opt.phase_parameters(q, c), w, c, tol=1e-12,
                           progress=msgs.append)
    e = [h["kkt_error"] for h in r["history"]]
    assert len(msgs) == len(e) and msgs[0].startswith(f"    Newton-KKT iteration 0: |grad L| = {e[0]:.3e}")
    assert r["return_status"] == "Newton_KKT_Converged" and r["iterations"] <= 4, e
    assert e[-1] <= 1e-12
    for a, b in zip(e, e[1:]):
        if 1e-10 < a < 1e-2:
            assert b <= 10 * a ** 2, e


def test_a_maximum_is_flagged_and_inertia_correction_leaves_it():
    r"""The backward-swimming stroke :math:`(a,-b)` (the linear *maximum* of the speed: U is odd
    in b to leading order) is a KKT point too.  Without the inertia correction Newton-KKT
    converges to its nonlinear analogue and the second-order check reports
    ``Newton_KKT_Not_A_Minimum`` (a negative eigenvalue of the reduced Hessian on the
    constraints' null space); with it (the default) the same start ends on the optimum, the
    speed of the regular start (the forward swimmer) to the time discretisation's spread along
    the shift orbit."""
    lin = opt.linear_start(SMALL["k_max"], 0.5, None, True, 1.0, 2 * math.pi)
    c = np.r_[lin["a"], -lin["b"]]
    nlp = opt.OptimalForcingNLP(SMALL["n"], SMALL["intervals"], 3, "radau", SMALL["k_max"], c)
    q = [0.25, lin["W"], abs(lin["U_unit"]) * 0.25]

    def run(c0, **kw):
        w0, ok, _, _ = nlp.newton_orbit(c0)
        assert ok
        return nlp.reduced_newton(True, False, "phase", opt.phase_parameters(q, c0), w0, c0, **kw)

    r = run(c, inertia_correction=False)
    assert r["return_status"] == "Newton_KKT_Not_A_Minimum" and not r["converged"]
    assert r["min_reduced_eigenvalue"] < 0 and r["kkt_error"] <= 1e-9 and r["inertia_corrections"] == 0
    assert nlp.evaluate(r["w"], r["c"])["mean_speed"] > 0          # swims rightward
    best = run(np.r_[lin["a"], lin["b"]])
    assert best["return_status"] == "Newton_KKT_Converged" and best["min_reduced_eigenvalue"] > 0
    assert best["inertia_corrections"] == 0
    r = run(c)
    assert r["return_status"] == "Newton_KKT_Converged" and r["inertia_corrections"] >= 1
    U, U_best = (nlp.evaluate(x["w"], x["c"])["mean_speed"] for x in (r, best))
    # each phase stage is pinned by its own start (t.c = 0): the two points lie on one time-shift
    # orbit, along which the discrete speed varies at K = 8 (measured 2.7e-9 relative)
    assert U < 0 and U == pytest.approx(U_best, rel=1e-7)


def test_failures_are_statuses_and_auto_falls_back_to_ipopt(monkeypatch):
    """A failing orbit re-solve inside the Newton-KKT iteration: ``reduced`` returns status
    failed with ``Newton_KKT_Orbit_Failed``; ``auto`` solves that step by IPOPT and records the
    attempt; too few iterations give ``Newton_KKT_Max_Iter``."""
    real = opt.OptimalForcingNLP.newton_orbit

    def failing(self, c, guess=None, tol=1e-10, max_iter=50):
        if max_iter == opt.ORBIT_MAX_ITER:                  # only the re-solves of Newton-KKT
            w, _, v, it = real(self, c, guess, tol, max_iter)
            return w, False, v, it
        return real(self, c, guess, tol, max_iter)

    monkeypatch.setattr(opt.OptimalForcingNLP, "newton_orbit", failing)
    kw = dict(SMALL, amplitude=0.5, amplitudes=[0.5], cache=False)
    r = opt.solve_nonlinear_optimum(solver="reduced", **kw)
    s = r.steps[-1]
    assert r.status is Status.FAILED and s["solver"] == "reduced"
    assert s["phase_gauge_return_status"] == "Newton_KKT_Orbit_Failed"
    # no polish after a failed phase stage: the step's iterations are the phase stage's
    assert s["polish_iterations"] == 0 and s["iterations"] == s["phase_gauge_iterations"] >= 0
    r = opt.solve_nonlinear_optimum(solver="auto", **kw)
    s = r.steps[-1]
    assert r.status is Status.SUCCESS and s["solver"] == "ipopt" and s["return_status"] == "Solve_Succeeded"
    assert s["reduced_attempt"]["phase_gauge_return_status"] == "Newton_KKT_Orbit_Failed"
    monkeypatch.setattr(opt.OptimalForcingNLP, "newton_orbit", real)
    r = opt.solve_nonlinear_optimum(solver="reduced", max_iter=1, **kw)
    assert r.status is Status.FAILED
    s = r.steps[-1]
    assert s["phase_gauge_return_status"] == "Newton_KKT_Max_Iter" and s["phase_gauge_iterations"] == 1
    assert s["polish_iterations"] == 0 and s["iterations"] == 1


@pytest.mark.parametrize("kw,msg", [
    (dict(solver="newton"), "solver must be one of auto, reduced, ipopt, got 'newton'"),
    (dict(solver="reduced", hessian="limited-memory"),
     "solver 'reduced' needs the exact Hessian, got hessian='limited-memory'"),
    (dict(hessian="bfgs"), "hessian must be 'exact' or 'limited-memory', got 'bfgs'"),
])
def test_bad_solver_options(kw, msg):
    with pytest.raises(InputError) as e:
        opt.solve_nonlinear_optimum(amplitude=0.5, **SMALL, **kw)
    assert str(e.value) == msg


def test_cli_solver_flag(capfd):
    import json

    rc = main(["optimize", "--n", "12", "--intervals", "8", "--k-max", "4", "--amplitude", "0.5",
               "--solver", "ipopt", "--no-verify", "--json"])
    out, _ = capfd.readouterr()
    d = json.loads(out.strip().splitlines()[-1])
    assert rc == 0 and d["solver_status"] == "Solve_Succeeded" and d["steps"][0]["solver"] == "ipopt"
    assert main(["optimize", "--solver", "newton"]) == 2
    err = capfd.readouterr().err
    assert err.count("\n") == 1 and "invalid choice: 'newton'" in err


def test_step_record_sums_both_stages(monkeypatch):
    """The step record's ``inertia_corrections`` and ``iterations`` add the phase stage's and the
    polish's (planted counts on the real solves)."""
    real = opt.OptimalForcingNLP.reduced_newton
    planted = {"phase": 2, "norm": 5}

    def spy(self, norm_constraint, work_constraint, gauge, *a, **kw):
        r = real(self, norm_constraint, work_constraint, gauge, *a, **kw)
        return dict(r, inertia_corrections=planted[gauge])

    monkeypatch.setattr(opt.OptimalForcingNLP, "reduced_newton", spy)
    r = opt.solve_nonlinear_optimum(solver="reduced", amplitude=0.5, amplitudes=[0.5], **SMALL)
    s = r.steps[-1]
    assert r.status is Status.SUCCESS and s["inertia_corrections"] == 7
    assert s["iterations"] == s["phase_gauge_iterations"] + s["polish_iterations"] == r.iterations
