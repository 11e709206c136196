r"""Certified reference solutions: every value computed by two independent routes.

A *reference entry* is ``(problem, quantity, value, uncertainty)`` with the routes that
computed it.  Each route is a convergence study of one method (resolutions ``levels``) with
its own error estimate (:func:`route_estimate`); the entry's value is the route with the
smaller estimate and its uncertainty is *earned*:

.. math::

    u = \max\big(|v_A-v_B|,\ e_A,\ e_B\big),

the observed disagreement of the two routes or either route's own estimate, whichever is
larger.  Routes (:data:`STUDIES`):

* periodic orbits: spectral collocation (:func:`rftbench.api.periodic_orbit`, Chebyshev in
  :math:`s`, Radau IIA in :math:`t`), converged in :math:`N` and :math:`K` (estimate: the
  difference of the two finest levels), against ``method_a`` time-stepped from a straight
  fibre through the transient (decay :math:`e^{-\lambda_1t}`, eq. ``per_conv``) and averaged over a
  whole period, Richardson-extrapolated in :math:`N` at a tight ``rtol`` (cases 1-9, the
  amplitude law, the novel problem: speeds, displacement, rotation and work per period, the
  curvature at the phases :math:`t=0,T/4,T/2` of the forcing and as a field);
* the leading Floquet exponent (cases 1-9): the variational equation along the collocated
  orbit (:mod:`rftbench.collocation.floquet`, Magnus sub-steps checked by halving) against
  ``method_a``'s finite-difference period map on its own periodic state
  (:mod:`.stepper_floquet`), Richardson-extrapolated in :math:`N`;
* the nonlinear optimum at :math:`A=1`: the optimiser (:func:`rftbench.api.optimal_forcing`)
  at two grids against ``method_a``'s speed of the finest grid's optimal forcing,
  Richardson-extrapolated in :math:`N`;
* transients (Appendix semicircle and wave, the start-up of cases 6, 7, the Table window):
  ``method_a`` (tangent angle, second order in space, adaptive BDF) against ``method_b_bdf2``
  (the classical tension DAE on positions, first order in space, fixed-step BDF2): two
  independent discretisations, each Richardson-extrapolated in :math:`N`;
* linear theory: the modal sums (eqs. ``swim_speed2``, ``work``) Richardson-extrapolated in
  :math:`1/k_{max}` against the direct Chebyshev solve of ``theta_eqn2_2`` converged in its
  degree; the linear optimum by IPOPT against its closed form.

Fields (names with ``s=j/M``): every node is estimated and combined as above, the JSON entry
holds the max norm and the largest pointwise bound, the node arrays go to
``<problem>.npz`` (:data:`FIELD_NPZ`).

Every computation goes through the sweep store (:func:`rftbench.sweep.run_point`), so
:func:`build` is resumable and a rerun recomputes only what changed.  The files are
``reference/solutions/<problem>.json`` (schema :data:`SCHEMA`, checked by
:func:`validate_document`), written atomically with their provenance.
"""
from __future__ import annotations

import datetime
import difflib
import functools
import json
import math
import os
import platform
import re
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._util import InputError, Status, atomic_write_json, atomic_write_npz, atomic_write_text, jsonable
from ..api import Problem, linear_optimum, optimal_forcing
from ..diagnostics import richardson
from ..linear.theory import LinearPeriodicSolution
from ..model import eigenmode_forcing
from ..optimize import verify_by_time_stepping
from ..sweep import Param, code_version, register_runner, run_point
from ..sweep.runners import RUNNERS
from .quantities import from_record, parse_quantity
from .stepper_floquet import stepper_floquet_exponent

__all__ = ["BenchmarkProblem", "Route", "Study", "PROBLEMS", "STUDIES", "SCHEMA",
           "reference_dir", "build", "load_entries", "get_entry", "validate_document",
           "route_estimate", "combine", "combine_field", "compute_route", "problem_names",
           "suggest", "field_key", "load_field", "FIELD_ARRAYS"]

#: identifier of the file format (bump on an incompatible change)
SCHEMA = "rftbench-reference/1"
#: keys of every entry and their JSON types
ENTRY_KEYS = {"problem": str, "quantity": str, "value": float, "uncertainty": float,
              "description": str, "routes": list, "agreement": dict}
ROUTE_KEYS = {"name": str, "method": str, "command": str, "levels": list, "values": list,
              "value": float, "error_estimate": float}


def reference_dir() -> Path:
    """``reference/`` of the source tree (``RFTBENCH_REFERENCE_DIR`` overrides it)."""
    env = os.environ.get("RFTBENCH_REFERENCE_DIR")
    return Path(env) if env else Path(__file__).resolve().parents[2] / "reference"


# ------------------------------------------------------------------------------ problems
@dataclass(frozen=True)
class BenchmarkProblem:
    """A documented benchmark problem: a registry case or a problem file under
    ``reference/problems/``, with an amplitude.  The forcing, :math:`\\gamma`, :math:`\\omega`,
    the initial shape and the time window are the problem's (stored in each solution file)."""

    name: str
    spec: str
    description: str
    amplitude: float = 1.0

    @property
    def case(self) -> str:
        """The runner's ``case`` parameter: the case name or the problem file's path."""
        if self.spec.endswith(".toml"):
            return str(reference_dir() / "problems" / self.spec)
        return self.spec

    def load(self) -> Problem:
        return Problem.load(self.case, amplitude=self.amplitude)

    def to_dict(self) -> dict:
        p = self.load()
        return {"name": self.name, "description": self.description,
                "source": f"problem file reference/problems/{self.spec}"
                          if self.spec.endswith(".toml") else f"case {self.spec}",
                "amplitude": self.amplitude, "gamma": p.gamma, "omega": p.omega,
                "period": p.period, "shape": p.shape.label, "forcing": p.forcing.label,
                "fingerprint": p.fingerprint()}


_PROBLEMS = [
    BenchmarkProblem("semicircle", "semicircle", "Appendix app:num: passive relaxation "
                     "(kappa0 = 0) of a semicircle of unit length, t in [0, 0.004]"),
    BenchmarkProblem("wave", "wave", "Appendix app:num: kappa0 = sin(2 pi (s - t)) from a straight "
                     "fibre on the x-axis, t in [0, 0.17]"),
    *[BenchmarkProblem(c, c, f"case {c} of subsec:swim_num (F1, F2 of `rftbench cases`, "
                       "||F1|| = ||F2|| = 1, gamma = 1, omega = 2 pi) from a straight fibre on "
                       "the x-axis from the origin") for c in ("1", "2", "3", "4", "5", "6", "7",
                                                                 "8", "9")],
    *[BenchmarkProblem(f"6@A={a:g}", "6", f"case 6 with the forcing multiplied by A = {a:g} "
                       "(amplitude law)", a) for a in (0.25, 0.5, 2.0)],
    BenchmarkProblem("novel", "novel.toml", "a travelling wave (0.5 + s) sin(1.5 pi s - omega t) "
                     "times 2, gamma = 0.8, omega = 3 pi (T = 2/3): reference/problems/novel.toml"),
    BenchmarkProblem("nonlinear-optimum", "6", "the nonlinear optimal forcing (rftbench optimize):"
                     " the largest mean speed over sum_k a_k psi_k cos(omega t) - b_k psi_k "
                     "sin(omega t), k <= k_max = 6, sum a^2 = sum b^2 = A^2 at A = 1, gamma = 1, "
                     "omega = 2 pi (the forcing of case 6 only names gamma and omega here)"),
    BenchmarkProblem("linear-optimum-work", "6", "eq. optimization (work only): the largest "
                     "leading-order mean speed at work per period W = 1 over m_max = 3 temporal "
                     "harmonics and k_max = 10 eigenmodes, gamma = 1, omega = 2 pi (the forcing "
                     "of case 6 only names gamma and omega here)"),
    BenchmarkProblem("linear-optimum", "6", "eq. optimization2 without the work constraint: "
                     "m_max = 1, k_max = 12, sum a^2 = sum b^2 = 1, gamma = 1, omega = 2 pi "
                     "(the forcing of case 6 only names gamma and omega here)"),
]
PROBLEMS: dict[str, BenchmarkProblem] = {p.name: p for p in _PROBLEMS}


def problem_names() -> list[str]:
    return list(PROBLEMS)


def suggest(word: str, known) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``known``, or ``''``."""
    close = difflib.get_close_matches(str(word), list(known), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


# ------------------------------------------------------------------------------- routes
@dataclass(frozen=True)
class Route:
    """One independent way to compute a study's quantities: a runner ``command`` with
    ``fixed`` parameters at the resolutions ``levels`` (each a dict of parameters, refined by
    2), extrapolated with the declared ``order`` (``None``: spectral, no extrapolation), and
    an optional ``check`` at the finest level (a looser time tolerance or a coarser step)
    whose difference, times ``check_factor``, bounds the time error."""

    name: str
    method: str
    command: str
    levels: tuple
    fixed: dict = field(default_factory=dict)
    order: float | None = None
    check: dict | None = None
    check_factor: float = 1.0


@dataclass(frozen=True)
class Study:
    """Quantities of one problem computed by the same two routes."""

    problem: str
    quantities: tuple
    routes: tuple
    description: str
    #: part of the cheap subset (``rftbench reference build --quick`` and the CI check)
    quick: bool = False


def _levels(key, values, **more):
    return tuple({key: v, **more} for v in values)


def _ma(levels, rtol, **fixed):
    return Route("A: method_a, Richardson in N", f"method_a (tangent angle, 2nd order in space, "
                 f"IDAS variable-order BDF, rtol {rtol:g}), Richardson extrapolation in N "
                 "(declared order 2)", "simulate", _levels("n", levels),
                 {"method": "method_a", "rtol": rtol, **fixed}, 2.0, {"rtol": 10 * rtol})


def _mb(levels, dt, **fixed):
    return Route("B: method_b_bdf2, Richardson in N", f"method_b_bdf2 (tension DAE on positions, "
                 f"1st order in space, BDF2 at dt {dt:g}), Richardson extrapolation in N "
                 "(declared order 1)", "simulate", _levels("n", levels),
                 {"method": "method_b_bdf2", "dt": dt, **fixed}, 1.0, {"dt": 2 * dt}, 1.0 / 3.0)


def _collocation(levels=(16, 24, 32)):
    return Route("A: spectral collocation in N and K", "periodic orbit by CasADi collocation "
                 "(Chebyshev N intervals in s, Radau IIA d = 3 on K intervals in t, Newton); "
                 "estimate: difference of the two finest (N, K)", "periodic",
                 tuple({"n": n, "intervals": n} for n in levels))


def _floquet_collocation(levels=(16, 24, 32), substeps=16):
    return Route("A: variational equation on the collocated orbit", "leading Floquet exponent "
                 "of the shape's period map: commutator-free Magnus-4 along the collocated "
                 f"orbit ({substeps} steps per interval; rftbench.collocation.floquet), N = K; "
                 "estimate: difference of the two finest (N, K), and the difference to "
                 f"{substeps // 2} Magnus steps", "periodic",
                 tuple({"n": n, "intervals": n} for n in levels),
                 {"floquet": True, "floquet_substeps": substeps}, None,
                 {"floquet_substeps": substeps // 2})


def _floquet_stepper(levels=(32, 64, 128), rtol=1e-10):
    return Route("B: method_a period map by finite differences", "method_a on its own periodic "
                 "state, central finite-difference period map over T/128 steps with "
                 "renormalisation (rftbench.benchmark.stepper_floquet), rtol "
                 f"{rtol:g}, Richardson extrapolation in N (declared order 2)", "floquet_stepper",
                 _levels("n", levels), {"rtol": rtol}, 2.0, {"rtol": 10 * rtol})


def _periodic_sim(problem: BenchmarkProblem, levels=(64, 128, 256), rtol=1e-10):
    T = problem.load().period
    # 100 samples per period: the phases 0, 1/4, 1/2 of kappa_orbit are samples
    return _ma(levels, rtol, t_end=3 * T, window=[2 * T, 3 * T], samples_per_period=100)


_SEMI_Q = ("int_kappa2(t=0.001)", "int_kappa2(t=0.004)", "end_to_end(t=0.001)",
           "end_to_end(t=0.004)", "X(s=0.5,t=0.004)", "Y(s=0.5,t=0.004)", "X(s=1,t=0.004)",
           "Y(s=1,t=0.004)", "X(s=j/64,t=0.004)", "Y(s=j/64,t=0.004)", "kappa(s=j/64,t=0.004)")
_WAVE_Q = ("X(s=0,t=0.17)", "Y(s=0,t=0.17)", "X(s=0.5,t=0.17)", "Y(s=0.5,t=0.17)",
           "X(s=1,t=0.17)", "Y(s=1,t=0.17)", "int_kappa2(t=0.17)", "X(s=j/64,t=0.17)",
           "Y(s=j/64,t=0.17)")
_STARTUP_Q = tuple(f"{q}(t={t:g})" for t in (0.05, 0.5, 1) for q in ("x0", "y0")) + tuple(
    f"kappa(s=0.5,t={t:g})" for t in (0.05, 0.5, 1))
_TABLE_Q = ("x0(t=10)-x0(t=5)", "int_U(t=5..10)")
_PERIODIC_Q = ("mean_speed_body", "mean_swim_speed1", "rotation_per_period", "work_per_period",
               "displacement_per_period")
#: curvature of the periodic orbit at phase points (t = 0, T/4, T/2; the forcing's phase)
_ORBIT_Q = tuple(f"kappa_orbit(s={s:g},phase={p:g})" for p in (0, 0.25, 0.5)
                 for s in (0.25, 0.5, 0.75)) + ("kappa_orbit(s=j/16,phase=0)",)
#: the swimmers of subsec:swim_num with a periodic-orbit study
_SWIMMERS = ("1", "2", "3", "4", "5", "6", "7", "8", "9")
#: swimmers with a Floquet study (the time-stepper route costs 5-9 min per case on the loaded
#: 2-core build machine: ~260 short solves per level)
FLOQUET_CASES = _SWIMMERS
#: the nonlinear-optimum study (routes :func:`_optimum_routes`) is in :data:`STUDIES` (built with
#: ``rftbench reference build --only nonlinear-optimum``: 41 s on an idle 2-core machine)
NONLINEAR_OPTIMUM_BUILT = True
_N3 = (64, 128, 256)


def _linear_routes():
    return (Route("A: modal sums, Richardson in 1/k_max", "printed modal sums (eqs. swim_speed2, "
                  "work) at k_max, Richardson extrapolation in 1/k_max (their k_max^-2 tail)",
                  "linear", _levels("k_max", (100, 200, 400)), order=2.0),
            Route("B: direct Chebyshev solve", "direct Chebyshev collocation of the linear "
                  "periodic problem (eq. theta_eqn2_2); estimate: difference of the two finest "
                  "degrees", "linear_direct", _levels("n_cheb", (48, 64, 96))))


#: the nonlinear optimum's problem: k_max, amplitude, and the optimiser's finest grid
_OPT = {"k_max": 6, "amplitude": 1.0}
_OPT_GRIDS = (16, 24)


def _optimum_routes():
    fine = {"n": _OPT_GRIDS[-1], "intervals": _OPT_GRIDS[-1]}
    return (Route("A: optimiser at two grids", "rftbench.api.optimal_forcing (IPOPT, the periodic "
                  "orbit collocated: Chebyshev N, Radau IIA d = 3 on K intervals, N = K), its "
                  "predicted optimal speed; estimate: difference of the two grids",
                  "optimize", tuple({"n": g, "intervals": g} for g in _OPT_GRIDS),
                  {**_OPT, "constraint": "norm", "verify": False}),
            Route("B: method_a speed of the optimal forcing", "the finest grid's optimal forcing "
                  "simulated by method_a from a straight fibre (rftbench.optimize."
                  "verify_by_time_stepping, window [2, 4], rtol 1e-9), Richardson extrapolation "
                  "in N (declared order 2); differs from A by the optimiser's discretisation "
                  "error at the optimum (second order in its coefficient error)",
                  "optimum_stepper", _levels("verify_n", (64, 128, 256)), {**_OPT, **fine},
                  2.0, {"rtol": 1e-8}))


def _studies() -> list[Study]:
    P = PROBLEMS
    out = [Study(c, ("linear.mean_speed", "linear.work"), _linear_routes(),
                 "linear theory (Sec. 3, Thm. thm:swimming): leading order in the amplitude",
                 quick=(c == "6"))
           for c in ("3", "6", "7", "8", "9", "novel")]
    out.append(Study("linear-optimum", ("linear.optimal_mean_speed",), (
        Route("A: IPOPT multistart", "rftbench.api.linear_optimum (IPOPT, 20 seeded starts); "
              "estimate: |IPOPT - closed form| is the disagreement, IPOPT's own: 0",
              "linear_optimum", ({"k_max": 12},)),
        Route("B: closed form", "closed form of the norm-constrained optimum (largest "
              "eigenvalue of the 2k_max x 2k_max quadratic form of eq. swim_speed2)",
              "linear_optimum_closed", ({"k_max": 12},))),
        "the paper's linear optimisation in its well-posed norm-only variant", quick=True))
    out.append(Study("linear-optimum-work", ("linear.optimal_mean_speed",), (
        Route("A: IPOPT multistart", "rftbench.api.linear_optimum(m_max = 3, k_max = 10, work "
              "constraint W = 1, no norm constraint; IPOPT, 20 seeded starts) on the modal forms "
              "of eqs. swim_speed2 and work; estimate 0 (the disagreement bounds it)",
              "linear_optimum_work", ({},)),
        Route("B: closed form, speed by the direct solve", "the closed-form optimum (smallest "
              "generalised eigenvalue of (Q, D), eigenvector scaled to W = 1) as a forcing, its "
              "mean speed by the direct Chebyshev collocation of the linear periodic problem "
              "(eq. theta_eqn2_2; not the modal sums); estimate: difference of the two finest "
              "degrees", "linear_optimum_work_direct", _levels("n_cheb", (48, 64, 96)))),
        "the paper's work-constrained linear optimisation, eq. optimization", quick=True))
    out.append(Study("semicircle", _SEMI_Q, (_ma(_N3, 1e-10), _mb(_N3, 1e-6)),
                     "passive relaxation of the Appendix semicircle", quick=True))
    out.append(Study("wave", _WAVE_Q, (_ma(_N3, 1e-10), _mb(_N3, 1e-5)),
                     "the Appendix travelling-wave test at t = 0.17"))
    for c in ("6", "7"):
        fixed = {"t_end": 1.0, "window": [0.0, 1.0], "samples_per_period": 100}
        out.append(Study(c, _STARTUP_Q, (_ma(_N3, 1e-10, **fixed), _mb(_N3, 1e-4, **fixed)),
                         f"start-up of case {c} from the straight fibre"))
    for c in (*_SWIMMERS, "6@A=0.25", "6@A=0.5", "6@A=2", "novel"):
        out.append(Study(c, _PERIODIC_Q + _ORBIT_Q, (_collocation(), _periodic_sim(P[c])),
                         "periodic orbit (Thm. thm:periodic)", quick=(c == "6")))
    for c in FLOQUET_CASES:
        out.append(Study(c, ("floquet_exponent",), (_floquet_collocation(), _floquet_stepper()),
                         "leading Floquet exponent of the periodic orbit (eq. per_conv)"))
    if NONLINEAR_OPTIMUM_BUILT:
        out.append(Study("nonlinear-optimum", ("nonlinear.optimal_mean_speed",),
                         _optimum_routes(), "the nonlinear optimum at A = 1 (IPOPT on the "
                         "collocated periodic orbit, amplitude continuation 0.25, 0.5, 1)"))
    for c in ("6", "7", "8", "9"):
        fixed = {"t_end": 10.0, "window": [5.0, 10.0]}
        out.append(Study(c, _TABLE_Q, (_ma((100, 200, 400), 1e-9, **fixed),
                                        _mb((50, 100, 200), 1e-3, **fixed)),
                         "Table tab:comparison: the window t in [5, 10] from a straight fibre"))
    return out


STUDIES: list[Study] = _studies()


# ------------------------------------------------------------------- in-process runners
_CASE = (Param("case", "str"), Param("amplitude", "float", 1.0, minimum=0.0, exclusive=True),
         Param("gamma", "float", None, nullable=True, minimum=-1.0, exclusive=True),
         Param("omega", "float", None, nullable=True, minimum=0.0, exclusive=True))


def _register(name, params, description):
    def deco(func):
        if name not in RUNNERS:
            register_runner(name, params=params, description=description)(func)
        return func
    return deco


@_register("linear_direct", _CASE + (Param("n_cheb", "int", 96, minimum=8),),
           "linear theory by the direct Chebyshev solve at degree n_cheb")
def _run_linear_direct(p):
    prob = Problem.load(p["case"], amplitude=p["amplitude"], gamma=p["gamma"], omega=p["omega"])
    sol = LinearPeriodicSolution(prob.forcing, prob.gamma, p["n_cheb"])
    return {"status": "success", "mean_speed_converged": sol.mean_speed,
            "work_converged": sol.work, "n_cheb": p["n_cheb"]}, None


@_register("floquet_stepper", _CASE + (
    Param("n", "int", 64, minimum=8), Param("rtol", "float", 1e-10, minimum=0.0, exclusive=True),
    Param("substeps", "int", 128, minimum=4), Param("delta", "float", 1e-2, minimum=0.0,
                                                    exclusive=True)),
           "leading Floquet exponent by method_a's finite-difference period map")
def _run_floquet_stepper(p):
    prob = Problem.load(p["case"], amplitude=p["amplitude"], gamma=p["gamma"], omega=p["omega"])
    return stepper_floquet_exponent(prob, p["n"], rtol=p["rtol"], substeps=p["substeps"],
                                    delta=p["delta"]), None


@functools.lru_cache(maxsize=4)
def _optimal_coefficients(n, intervals, k_max, amplitude):
    r = optimal_forcing(n, intervals, k_max, amplitude=amplitude, verify=False)
    d = r.to_dict()
    return d["status"], d.get("message", ""), tuple(d["a"]), tuple(d["b"]), d["mean_speed"]


@_register("optimum_stepper", (
    Param("n", "int", 24, minimum=8), Param("intervals", "int", 24, minimum=2),
    Param("k_max", "int", 6, minimum=1), Param("amplitude", "float", 1.0, minimum=0.0,
                                               exclusive=True),
    Param("verify_n", "int", 128, minimum=16),
    Param("rtol", "float", 1e-9, minimum=0.0, exclusive=True)),
           "mean speed of the nonlinear optimal forcing by method_a")
def _run_optimum_stepper(p):
    status, msg, a, b, predicted = _optimal_coefficients(p["n"], p["intervals"], p["k_max"],
                                                         p["amplitude"])
    if not Status.of(status).ok:
        return {"status": "failed", "message": f"optimiser: {msg}"}, None
    out = verify_by_time_stepping(np.array(a), np.array(b), n=p["verify_n"], rtol=p["rtol"])
    return {**out, "status": Status.of(out["status"]).value, "optimizer_mean_speed": predicted,
            "a": list(a), "b": list(b)}, None


def _optimum(p):
    return linear_optimum(1, p["k_max"], work_constraint=False).to_dict()


@_register("linear_optimum", (Param("k_max", "int", 12, minimum=1),),
           "norm-constrained linear optimum (m_max = 1) by IPOPT")
def _run_linear_optimum(p):
    return _optimum(p), None


@_register("linear_optimum_closed", (Param("k_max", "int", 12, minimum=1),),
           "norm-constrained linear optimum (m_max = 1) in closed form")
def _run_linear_optimum_closed(p):
    r = _optimum(p)
    return {"status": "success", "closed_form_mean_speed": r["closed_form_mean_speed"]}, None


#: the work-constrained linear optimum's problem (eq. optimization)
_OPT_WORK = {"m_max": 3, "k_max": 10, "work": 1.0}


@_register("linear_optimum_work", (), "work-constrained linear optimum (m_max 3, k_max 10, W = 1) "
           "by IPOPT")
def _run_linear_optimum_work(p):
    return linear_optimum(_OPT_WORK["m_max"], _OPT_WORK["k_max"], work_constraint=True,
                          norm_constraint=False, work=_OPT_WORK["work"]).to_dict(), None


@_register("linear_optimum_work_direct", (Param("n_cheb", "int", 96, minimum=8),),
           "work-constrained linear optimum in closed form, its speed by the direct solve")
def _run_linear_optimum_work_direct(p):
    from ..linear.optimize import work_constrained_closed_form

    cf = work_constrained_closed_form(_OPT_WORK["m_max"], _OPT_WORK["k_max"],
                                      work=_OPT_WORK["work"])
    sol = LinearPeriodicSolution(eigenmode_forcing(np.asarray(cf.a), np.asarray(cf.b)), 1.0,
                                 p["n_cheb"])
    return {"status": "success", "mean_speed": sol.mean_speed, "work": sol.work,
            "modal_mean_speed": cf.mean_speed, "n_cheb": p["n_cheb"]}, None


# ---------------------------------------------------------------------------- estimates
def route_estimate(values, order: float | None) -> dict:
    r"""Value and own error estimate of one route from its levels (refined by 2).

    * one level (a method without a resolution parameter: IPOPT, a closed form): the value,
      estimate 0 (the disagreement with the other route bounds it).
    * ``order is None`` (spectral): the finest value, estimate :math:`|v_n-v_{n-1}|`.
    * declared order :math:`p` and three or more levels: the observed order
      :math:`\hat p=\log_2|v_{n-1}-v_{n-2}|/|v_n-v_{n-1}|`; if :math:`|\hat p-p|\le0.5`
      (asymptotic range) the value is the Richardson limit :math:`R_n` of the two finest
      levels (:func:`rftbench.diagnostics.richardson`) and the estimate
      :math:`|R_n-R_{n-1}|` (the limit from the next coarser pair); otherwise the finest value
      with the geometric-tail estimate :math:`|v_n-v_{n-1}|\max(1, r/(1-r))`,
      :math:`r=|v_n-v_{n-1}|/|v_{n-1}-v_{n-2}|`; if :math:`r\ge1` (no contraction: a value at
      the route's noise floor, e.g. a rotation that vanishes by symmetry) the spread
      :math:`\max_i v_i-\min_i v_i` of the levels.
    """
    v = [float(x) for x in values]
    if len(v) == 1 and math.isfinite(v[0]):      # a method without a resolution parameter
        return {"value": v[0], "error_estimate": 0.0, "observed_order": None,
                "extrapolated": False}
    if any(not math.isfinite(x) for x in v) or len(v) < 2:
        return {"value": float("nan"), "error_estimate": float("inf"), "observed_order": None,
                "extrapolated": False}
    d1 = abs(v[-1] - v[-2])
    if order is None or len(v) < 3:
        return {"value": v[-1], "error_estimate": d1, "observed_order": None,
                "extrapolated": False}
    d0 = abs(v[-2] - v[-3])
    p_obs = math.log2(d0 / d1) if d0 > 0 and d1 > 0 else None
    if p_obs is not None and abs(p_obs - order) <= 0.5:
        R, R0 = richardson(v[-2], v[-1], order), richardson(v[-3], v[-2], order)
        return {"value": R, "error_estimate": abs(R - R0), "observed_order": p_obs,
                "extrapolated": True}
    r = d1 / d0 if d0 > 0 else (0.0 if d1 == 0 else float("inf"))
    err = d1 * max(1.0, r / (1.0 - r)) if r < 1 else max(v) - min(v)
    return {"value": v[-1], "error_estimate": err, "observed_order": p_obs,
            "extrapolated": False}


def combine(routes: list[dict]) -> dict:
    """Entry value (the route with the smaller own estimate) and the earned uncertainty
    :math:`\\max(|v_A-v_B|, e_A, e_B)`, with the agreement of the routes."""
    a, b = routes[0], routes[1]
    diff = abs(a["value"] - b["value"])
    best = min(routes, key=lambda r: r["error_estimate"])
    u = max(diff, a["error_estimate"], b["error_estimate"])
    own = max(a["error_estimate"], b["error_estimate"])
    return {"value": best["value"], "uncertainty": u,
            "agreement": {"difference": diff, "largest_own_estimate": own,
                          "difference_over_estimate": diff / own if own > 0 else None,
                          "value_from": best["name"]}}


# ------------------------------------------------------------------------------ compute
def _base(problem: BenchmarkProblem, command: str) -> dict:
    if command.startswith("linear_optimum") or command in ("optimize", "optimum_stepper"):
        return {}
    return {"case": problem.case, "amplitude": problem.amplitude}


def compute_route(route: Route, problem: BenchmarkProblem, quantities, store=None) -> dict:
    """Run ``route`` at every level (through the store) and estimate each quantity.

    Returns ``{quantity: route record}`` (levels, values, value, error_estimate,
    observed_order, ...).  A failed level gives ``nan`` values (and an infinite estimate).
    """
    prob = problem.load()
    qs = [parse_quantity(q) for q in quantities]
    vals = {q.name: [] for q in qs}
    statuses, wall, versions = [], 0.0, set()

    def run(params):
        nonlocal wall
        rec = run_point(route.command, _base(problem, route.command) | route.fixed | params, store)
        statuses.append(rec.status)
        versions.add(rec.code_version)
        wall += float(rec.result.get("wall_time") or 0.0)
        if not rec.ok:
            return {q.name: float("nan") for q in qs}
        arrays = rec.arrays if route.command in ("simulate", "periodic") else None
        return {q.name: from_record(route.command, q, rec.result, arrays, prob) for q in qs}

    for lvl in route.levels:
        for k, v in run(lvl).items():
            vals[k].append(v)
    checked = run(route.levels[-1] | route.check) if route.check else None
    out = {}
    for q in qs:
        if q.grid is not None:
            out[q.name] = _field_route(route, q, vals[q.name], checked, statuses, wall, versions)
            continue
        est = route_estimate(vals[q.name], route.order)
        time_err = None
        if checked is not None:
            time_err = abs(checked[q.name] - vals[q.name][-1]) * route.check_factor
            if not math.isfinite(time_err):
                time_err = float("inf")
            est["error_estimate"] = max(est["error_estimate"], time_err)
        out[q.name] = {"name": route.name, "method": route.method, "command": route.command,
                       "fixed": route.fixed, "levels": list(route.levels),
                       "values": vals[q.name], "declared_order": route.order,
                       "check": route.check, "time_error_estimate": time_err,
                       "statuses": statuses, "wall_time_s": wall,
                       "code_versions": sorted(versions), **est}
    return out


def _field_route(route, q, levels, checked, statuses, wall, versions) -> dict:
    r"""A route's record of a field: :func:`route_estimate` at every node :math:`s_j`
    (the time check likewise), summarised in the max norm for the JSON file —
    ``values`` :math:`\max_j|v_j|` per level, ``value`` :math:`\max_j|v_j|` of the estimate,
    ``error_estimate`` :math:`\max_j e_j` — with the node arrays in ``field_value`` and
    ``field_error`` (written to the npz file, not to the JSON)."""
    V = np.array([np.full(q.grid + 1, np.nan) if np.ndim(v) == 0 else v for v in levels])
    ests = [route_estimate(V[:, j], route.order) for j in range(V.shape[1])]
    value = np.array([e["value"] for e in ests])
    err = np.array([e["error_estimate"] for e in ests])
    time_err = None
    if checked is not None:
        dt_err = np.abs(np.asarray(checked[q.name], dtype=float) - V[-1]) * route.check_factor
        dt_err = np.where(np.isfinite(dt_err), dt_err, np.inf)
        err = np.maximum(err, dt_err)
        time_err = float(np.max(dt_err))
    orders = [e["observed_order"] for e in ests if e["observed_order"] is not None]
    return {"name": route.name, "method": route.method, "command": route.command,
            "fixed": route.fixed, "levels": list(route.levels),
            "values": [float(np.max(np.abs(v))) for v in V], "declared_order": route.order,
            "check": route.check, "time_error_estimate": time_err, "statuses": statuses,
            "wall_time_s": wall, "code_versions": sorted(versions),
            "value": float(np.max(np.abs(value))), "error_estimate": float(np.max(err)),
            "observed_order": float(np.median(orders)) if orders else None,
            "extrapolated": bool(all(e["extrapolated"] for e in ests)),
            "field_value": value, "field_error": err}


def field_key(quantity: str) -> str:
    """The prefix of a field's arrays in the problem's npz file (``X(s=j/32,t=0.004)`` ->
    ``X_s_j_32_t_0.004``)."""
    return re.sub(r"[^A-Za-z0-9.]+", "_", quantity).strip("_")


def combine_field(routes: list[dict]) -> tuple[dict, dict]:
    r"""Field entry from two field routes: pointwise
    :math:`u_j=\max(|A_j-B_j|,e_{A,j},e_{B,j})`; the entry's ``value`` is the max norm of
    the field (of the route with the smaller max-norm estimate), its ``uncertainty``
    :math:`\max_ju_j`.  Returns the JSON part and the node arrays (npz part)."""
    a, b = routes[0], routes[1]
    A, B = a["field_value"], b["field_value"]
    diff = np.abs(A - B)
    u = np.maximum(diff, np.maximum(a["field_error"], b["field_error"]))
    best = min(routes, key=lambda r: r["error_estimate"])
    own = max(a["error_estimate"], b["error_estimate"])
    d = float(np.max(diff))
    entry = {"value": float(np.max(np.abs(best["field_value"]))), "uncertainty": float(np.max(u)),
             "agreement": {"difference": d, "largest_own_estimate": own,
                           "difference_over_estimate": d / own if own > 0 else None,
                           "value_from": best["name"], "norm": "max over the nodes"}}
    arrays = {"value": best["field_value"], "uncertainty": u, "A": A, "B": B,
              "error_A": a["field_error"], "error_B": b["field_error"]}
    return entry, arrays


def _entries(study: Study, store) -> tuple[list[dict], dict]:
    """The study's entries, and the node arrays of its fields ``{npz key: array}``."""
    problem = PROBLEMS[study.problem]
    per_route = [compute_route(r, problem, study.quantities, store) for r in study.routes]
    out, arrays = [], {}
    for q in study.quantities:
        routes = [pr[q] for pr in per_route]
        if "field_value" in routes[0]:
            combined, arr = combine_field(routes)
            key = field_key(q)
            arrays[f"{key}__s"] = parse_quantity(q).nodes
            arrays.update({f"{key}__{k}": v for k, v in arr.items()})
            routes = [{k: v for k, v in r.items() if not k.startswith("field_")} for r in routes]
            combined["field"] = {"file": None, "key": key, "nodes": int(parse_quantity(q).grid) + 1}
        else:
            combined = combine(routes)
        out.append({"problem": study.problem, "quantity": q, "description": study.description,
                    "routes": routes, **combined})
    return out, arrays


def _provenance() -> dict:
    import casadi
    import scipy

    return {"code_version": code_version(),
            "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "python": platform.python_version(), "numpy": np.__version__,
            "scipy": scipy.__version__, "casadi": casadi.__version__,
            "machine": platform.machine()}


def _file(name: str, folder: Path) -> Path:
    return folder / f"{name.replace('@', '_at_').replace('=', '')}.json"


def build(only=None, quick: bool = False, store=None, folder=None, progress=None,
          select=None) -> dict:
    """Compute the studies (or those of problem ``only``; ``quick``: the cheap subset;
    ``select``: a predicate on :class:`Study` for a partial rebuild) and write each
    problem's ``<problem>.json`` (and ``<problem>.npz`` for its fields) atomically after
    each study, merged with the entries already on file for studies not rebuilt (an
    interrupted build keeps what it finished).  Returns ``{problem: path}``."""
    folder = Path(folder) if folder is not None else reference_dir() / "solutions"
    if only is not None and only not in PROBLEMS:
        raise InputError(f"unknown problem {only!r}{suggest(only, PROBLEMS)}; "
                         f"known: {', '.join(PROBLEMS)}")
    chosen = [s for s in STUDIES if (only is None or s.problem == only) and (s.quick or not quick)
              and (select is None or select(s))]
    written = {}
    for study in chosen:
        t0 = time.perf_counter()
        entries, arrays = _entries(study, store)
        written[study.problem] = str(_write(study.problem, entries, arrays, folder))
        atomic_write_text(folder / "README.md", solutions_readme(load_entries(folder)))
        if progress:
            progress(f"{study.problem}: {study.description} ({len(entries)} quantities, "
                     f"{time.perf_counter() - t0:.1f} s)")
    return written


def _write(name: str, entries: list[dict], arrays: dict, folder: Path) -> Path:
    """Merge ``entries`` (and their field ``arrays``) into the problem's files on disk."""
    path = _file(name, folder)
    old = _read(path)["entries"] if path.exists() else []
    fresh = {e["quantity"] for e in entries}
    merged = [e for e in old if e["quantity"] not in fresh] + entries
    if any("field" in e for e in merged):
        npz = path.with_suffix(".npz")
        keep = tuple(f"{e['field']['key']}__" for e in merged
                     if "field" in e and e["quantity"] not in fresh)
        old_arrays = {}
        if npz.exists() and keep:
            with np.load(npz) as z:
                old_arrays = {k: z[k] for k in z.files if k.startswith(keep)}
        atomic_write_npz(npz, **(old_arrays | arrays))
        for e in merged:
            if "field" in e:
                e["field"]["file"] = npz.name
    doc = {"schema": SCHEMA, "problem": PROBLEMS[name].to_dict(),
           "provenance": _provenance(), "entries": merged}
    validate_document(jsonable(doc), str(path))
    atomic_write_json(path, doc)
    return path


def load_field(entry: dict, folder=None) -> dict:
    """The node arrays of a field entry (``s``, ``value``, ``uncertainty``, ``A``, ``B``,
    ``error_A``, ``error_B``) from its npz file (:data:`FIELD_NPZ`)."""
    if "field" not in entry:
        raise InputError(f"{entry['problem']}: {entry['quantity']!r} is not a field")
    folder = Path(folder) if folder is not None else reference_dir() / "solutions"
    f = entry["field"]
    path = folder / f["file"]
    try:
        with np.load(path) as z:
            return {k: np.asarray(z[f"{f['key']}__{k}"]) for k in FIELD_ARRAYS}
    except (OSError, KeyError, ValueError) as exc:
        raise InputError(f"cannot read field {entry['quantity']!r} from {path}: {exc}") from None


#: arrays of one field in ``<problem>.npz``, each under the key ``<field key>__<name>``
FIELD_ARRAYS = ("s", "value", "uncertainty", "A", "B", "error_A", "error_B")
FIELD_NPZ = """\
``<problem>.npz`` holds the fields of that problem's ``<problem>.json`` (entries with a
``field`` object ``{"file", "key", "nodes"}``).  Per field, under ``<key>__<name>``: ``s``
(the nodes j/M), ``value`` (the reference at the nodes), ``uncertainty`` (pointwise
u_j = max(|A_j - B_j|, e_A,j, e_B,j)), ``A``, ``B`` (the two routes' values) and ``error_A``,
``error_B`` (their own estimates).  The JSON entry's ``value`` is max_j |value_j| and its
``uncertainty`` max_j u_j."""


#: planned beyond the specification's list (issue 11, section 1: every listed problem is on
#: file, each with two independent routes; the Table cases have method_a and method_b)
MISSING = (
    "the Table cases through a third, spectral route (collocation gives int_U per period but "
    "not the lab-frame x0 displacement after the start-up)",
)


def solutions_readme(entries) -> str:
    """``reference/solutions/README.md``: every entry with its uncertainty and the routes'
    agreement, then what is missing."""
    lines = ["# Reference solutions", "",
             "Generated by `rftbench reference build` (`rftbench/benchmark/reference.py`); one "
             "JSON file per problem (schema `" + SCHEMA + "`). Each value comes from two "
             "independent routes; u = max(|A - B|, e_A, e_B) (`|A-B|/e`: the disagreement over "
             "the larger own estimate; below 1 the routes agree within their estimates).", "",
             "| problem | quantity | value | u | rel. u | abs(A-B) | abs(A-B)/e |",
             "|---|---|---|---|---|---|---|"]
    for e in entries:
        a = e["agreement"]
        rel = e["uncertainty"] / abs(e["value"]) if e["value"] else None
        ratio = a.get("difference_over_estimate")
        lines.append(f"| {e['problem']} | `{e['quantity']}` | {e['value']:.12g} | "
                     f"{e['uncertainty']:.2g} | {'-' if rel is None else f'{rel:.1e}'} | "
                     f"{a['difference']:.2g} | {'-' if ratio is None else f'{ratio:.2g}'} |")
    lines += ["", "## Fields (npz)", "", "Entries whose quantity has `s=j/M` are fields: "
              "their `value` is the max norm over the nodes and `uncertainty` the largest "
              "pointwise bound; the node arrays are in `<problem>.npz`.", "",
              FIELD_NPZ.replace("\n", " "), ""]
    lines += ["## Planned (not on file yet)", ""] + [f"* {m}" for m in MISSING]
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------------- read
def _read(path: Path) -> dict:
    try:
        doc = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise InputError(f"cannot read reference file {path}: {exc}") from None
    validate_document(doc, str(path))
    return doc


def _number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def validate_document(doc: dict, where: str = "reference") -> None:
    """Check a solution file against :data:`SCHEMA`; one-line :class:`InputError` if not."""
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA:
        raise InputError(f"{where}: not a {SCHEMA} document")
    for key in ("problem", "provenance", "entries"):
        if key not in doc:
            raise InputError(f"{where}: missing {key!r}")
    for k in ("code_version", "date"):
        if not isinstance(doc["provenance"].get(k), str):
            raise InputError(f"{where}: provenance lacks {k!r}")
    seen = set()
    for e in doc["entries"]:
        for k, typ in ENTRY_KEYS.items():
            v = e.get(k)
            if (not _number(v)) if typ is float else not isinstance(v, typ):
                raise InputError(f"{where}: entry {e.get('quantity')!r}: bad or missing {k!r}")
        parse_quantity(e["quantity"])
        if e["problem"] != doc["problem"]["name"] or e["quantity"] in seen:
            raise InputError(f"{where}: entry {e['quantity']!r} misfiled or repeated")
        seen.add(e["quantity"])
        if "field" in e and not (isinstance(e["field"], dict)
                                 and {"file", "key", "nodes"} <= e["field"].keys()):
            raise InputError(f"{where}: field entry {e['quantity']!r} needs file, key, nodes")
        if e["uncertainty"] < 0 or len(e["routes"]) < 2:
            raise InputError(f"{where}: entry {e['quantity']!r} needs u >= 0 and two routes")
        for r in e["routes"]:
            for k, typ in ROUTE_KEYS.items():
                v = r.get(k)
                if (not _number(v)) if typ is float else not isinstance(v, typ):
                    raise InputError(f"{where}: entry {e['quantity']!r}, route "
                                     f"{r.get('name')!r}: bad or missing {k!r}")
        worst = max([abs(e["routes"][0]["value"] - e["routes"][1]["value"])]
                    + [r["error_estimate"] for r in e["routes"]])
        if e["uncertainty"] < worst * (1 - 1e-12):
            raise InputError(f"{where}: entry {e['quantity']!r}: uncertainty below the routes' "
                             "disagreement or own estimates")


def load_entries(folder=None) -> list[dict]:
    """Every entry of ``reference/solutions/*.json`` (validated), in problem order, each
    with ``provenance`` of its file."""
    folder = Path(folder) if folder is not None else reference_dir() / "solutions"
    out = []
    order = {n: i for i, n in enumerate(PROBLEMS)}
    for path in sorted(folder.glob("*.json")):
        doc = _read(path)
        for e in doc["entries"]:
            out.append(e | {"provenance": doc["provenance"], "problem_spec": doc["problem"]})
    out.sort(key=lambda e: order.get(e["problem"], len(order)))
    return out


def get_entry(entries, problem: str, quantity: str) -> dict:
    """The entry ``(problem, quantity)``; unknown names raise :class:`InputError` with the
    closest known name."""
    problems = {e["problem"] for e in entries}
    if problem not in problems:
        raise InputError(f"unknown problem {problem!r}{suggest(problem, problems)}")
    qs = {e["quantity"]: e for e in entries if e["problem"] == problem}
    if quantity not in qs:
        raise InputError(f"unknown quantity {quantity!r} for problem {problem!r}"
                         f"{suggest(quantity, qs)}")
    return qs[quantity]

