r"""Computation of the section "Formulations of inextensibility compared" (issue 12, Sec. 3;
the comparison the paper leaves for future work at the end of Sec. ``sec:numerics``).

Every registered formulation (:data:`rftbench.formulations.FORMULATIONS`, so formulations
added later appear without an edit here) is measured on the same problems, each run through the
sweep store (``ctx.compute``; wall times are those recorded when a point was computed):

* **Accuracy per cost, case 6**: 10 periods from a straight fibre, the observed displacement
  :math:`D=x_0(10)-x_0(5)` (Table ``tab:comparison``) against the converged
  :data:`D_REF` (collocation, 1e-9), against wall time; one curve per formulation, refined along
  the section's N ladder (:data:`NS`, within the formulation's ``min_n``/``max_n``; a spectral
  method its declared ``Tuning`` ladder) with its declared fine step control
  (``Tuning.rtol_fine``, or ``Tuning.dt_swim`` for fixed-step methods, twice that in quick
  mode), so the curve is the space error at a negligible time error.
* **Accuracy per cost, case 7** (full report only, :data:`ACC_CASES`): the same 10 periods, but
  the frame-free displacement :math:`|\Delta\mathbf X_c|` of the centroid over [5, 10]
  (``speed_magnitude`` times the window) against the collocation's :math:`5|\langle\mathbf
  V\rangle|T` (the periodic section's reference run, N = 64, K = 32).  Not the x-component:
  case 7 swims at an angle to the x-axis (measured: spectral_ct N = 20..28 at rtol 1e-11 give
  x0(10) - x0(5) = 0.05749222(8) against the magnitude 0.05749233, 1.7e-6 relative, i.e.
  ~1.8e-3 rad), which a reference from the orbit alone cannot know.
* **Cheapest path** (both space and time refined): beside the fine-step curve each
  formulation runs every N of its ladder at coarser step controls (:data:`COARSEN`: rtol x 1e2,
  x 1e4; a fixed dt x 4, x 16); the cheapest path is the lower envelope (Pareto front) of all
  its (N, step) points in (wall, error): the runs no cheaper run beats in accuracy.  The
  verdicts read these fronts.
* **Accuracy per cost, semicircle relaxation** (Appendix test 1, :math:`\kappa_0=0`): the
  end-to-end distance at t = 0.004 against ``method_a``'s Richardson limit of N = 256, 512
  (quick: 128, 256; rtol 1e-10), same ladders.
* **Robustness**: the largest forcing amplitude :math:`\varepsilon` of the ladder
  :data:`EPS` (case 6, :math:`\varepsilon\kappa_0`) a formulation integrates without a solver
  failure (N = 64, 10 periods, eps up to 1024, until the first failure; quick: N = 16, one period, eps <= 16: at eps = 64 one period
  cost up to 18 s per formulation on the loaded machine, at eps = 256 up to 33 s), and the
  smallest N of the ladder at
  which case 6's D is within 1 % of :data:`D_REF`.  Quick mode runs the tolerance-driven
  formulations only (:data:`QUICK_SKIPS_FIXED_STEP`).
* **Inextensibility drift**: :math:`\max_{t,i}||\mathbf X_{i+1}-\mathbf X_i|N-1|` (the chain
  measure, or the formulation's own curve, ``RawSolution.stretch``) over case 6 from straight
  to t = 50 at N = 100 (a spectral method its ``max_n``), the swimmers section's runs read
  from the store (:data:`DRIFT_N`; quick: the 10-period runs at N = 32 above, said in the
  text).
* **Conditioning** of the per-step linear (Newton) system: the 1-norm condition number of
  :meth:`~rftbench.formulations.base.Formulation.step_matrix` (IDAS' BDF1 iteration matrix, or
  the formulation's own Newton matrix) at the straight start of case 6, step h = 1e-3 (a
  typical accepted step there), at N = 16..256 (quick: 16..128; a spectral method its declared
  ladder), and its least-squares slope in N (runner ``_report_step_condition``; from a sparse
  LU and a seeded 1-norm estimate of the inverse, :func:`condition_1`).
* **Penalty** (when ``penalty`` is registered): convergence to the inextensible limit in
  :math:`\beta` (LS rate), cost (IDAS steps, wall) against :math:`\beta`, and the best
  :math:`\beta` per N (the smallest meeting an accuracy target; larger ones cost the same until
  the round-off limit), through the runner ``penalty_beta`` registered here.
* **Verdicts**: which formulation for what, from the measured numbers only (criteria in
  :data:`VERDICTS`).
"""
from __future__ import annotations

import math

import numpy as np

from ... import diagnostics as dg
from ...cases import get_case
from ...sweep.runners import RUNNERS, Param, register_runner
from ..context import cap_n, formulations, method_ns
from ..status import ok
from .verify import WINDOW_SAMPLES

__all__ = ["compute_inextensibility", "condition_1", "pareto_front", "converges", "D_REF", "NS", "EPS",
           "VERDICTS", "COND_NS", "COND_H", "ACC_CASES", "COARSEN", "COLL_REF"]

#: case 6, x0(10) - x0(5) from straight: the collocation's converged value (error ~1e-9)
D_REF = -0.0845579
#: the N ladders of the accuracy studies (doubling; quick, full)
NS = ((8, 16, 32), (8, 16, 32, 64, 128, 256))
#: the accuracy-per-cost cases (quick, full): case 6's D, and case 7's frame-free displacement
ACC_CASES = (("6",), ("6", "7"))
#: coarser step controls of the cheapest path: multiples of the fine rtol, of the fine dt
COARSEN = {"rtol": (1e2, 1e4), "dt": (4.0, 16.0)}
#: the collocation run of case 7's reference (the periodic section's reference run, full mode)
COLL_REF = {"n": 64, "intervals": 32, "degree": 3, "scheme": "radau", "solver": "newton"}
#: quick mode runs only the tolerance-driven formulations: 10 periods of case 6 by a
#: fixed-step one cost 15-35 s per run at dt_swim = 1e-3 (method_b, method_b_bdf2, N = 8..64)
#: and still 5-14 s at dt = 5e-3 (method_b, N = 8, 16) on the shared 2-core machine
QUICK_SKIPS_FIXED_STEP = True
#: forcing amplitudes of the robustness study
EPS = ((1.0, 4.0, 16.0), (1.0, 4.0, 16.0, 64.0, 256.0, 1024.0))
#: N ladders of the conditioning study (quick, full) and its step
COND_NS = ((16, 32, 64, 128), (16, 32, 64, 128, 256))
COND_H = 1e-3
#: accuracy targets (relative error) of the verdicts and of the best beta
TARGETS = (1e-3, 1e-5)
SEMI_T = 0.004
#: penalty study: betas of the rate per quantity (asymptotic and above the rtol 1e-10 floor:
#: the semicircle's penalty error is ~0.5/beta, case 6's D ~5e-6/beta, measured) and of the
#: cost/best-beta scan
BETAS_RATE = {"semicircle": (1e2, 1e3, 1e4, 1e5, 1e6), "6": (1e-1, 1e0, 1e1, 1e2, 1e3)}
BETAS_SCAN = (1e2, 1e4, 1e6, 1e8, 1e10, 1e12)
#: use case -> (criterion text, key of the measured numbers)
VERDICTS = (
    ("transients (relaxation, start-up)", "least wall time to reach 1e-3 on the semicircle "
     "end-to-end distance", "semi"),
    ("periodic states (swimming, Table)", "least wall time to reach the tightest target met "
     "(1e-5, else 1e-3) on case 6's D", "case6"),
    ("large amplitude", "largest eps survived (ties: less wall at eps = 1)", "eps"),
    ("optimisation (many moderate-accuracy solves)", "least wall time to reach 1e-3 on case "
     "6's D", "opt"),
)


def _step(cls, quick: bool, span: float = 10.0) -> dict:
    """The formulation's declared fine step control (module docstring); a fixed step is
    ``Tuning.dt_swim``, at most ``span``/1600, so that a short run (the semicircle's 0.004)
    is resolved."""
    tun = cls.get_tuning()
    if "rtol" in cls.step_modes:
        return {"rtol": float(tun.rtol_fine or 1e-9)}
    return {"dt": min(float(tun.dt_swim or 1e-3), span / 1600)}


def _coarse_steps(step: dict) -> list:
    """The coarser step controls of the cheapest path (:data:`COARSEN`) of a fine ``step``."""
    (kind, value), = step.items()
    # not rounded: 1e-9 x 1e2 is 1.0000000000000001e-07, and IDAS at rtol 1e-07 takes other
    # steps (method_a, case 6, N = 32: 1323 against 1363; D changes by 7e-6 relative, measured)
    return [{kind: value * f} for f in COARSEN[kind]]


def _sim(ctx, **params):
    res, _ = ctx.compute("simulate", {k: v for k, v in params.items() if v is not None})
    return res


def _ladder(cls, quick):
    return method_ns(cls, NS[0] if quick else NS[1], quick)


def _curve_params(m, cls, quick, case, t_end, window, step) -> list:
    """The ``simulate`` points of :func:`_curve` (its ladder at ``step``)."""
    return [dict(case=case, method=m, n=n, t_end=t_end, window=window,
                 samples_per_period=WINDOW_SAMPLES, **step)
            for n in _ladder(cls, quick) if n >= cls.min_n]


def _curve(ctx, m, cls, quick, case, t_end, window, value, ref, step=None):
    """Runs of formulation ``m`` along its ladder at ``step`` (default: its fine step
    control, :func:`_step`): [{n, step, value, error (relative to ``ref``), wall, steps, ...}]."""
    step = step or _step(cls, quick, t_end)
    pts = []
    for params in _curve_params(m, cls, quick, case, t_end, window, step):
        n = params["n"]
        r = _sim(ctx, **params)
        v = value(r) if ok(r) else None
        if v is None:
            pts.append({"n": n, "step": step, "value": None, "error": None, "wall": None,
                        "steps": None, "status": r.get("status"), "inext": None})
            continue
        pts.append({"n": n, "step": step, "value": v, "error": abs(v / ref - 1.0),
                    "wall": r["wall_time_s"], "steps": r.get("steps"), "status": r.get("status"),
                    "inext": r.get("inextensibility_error_max")})
    return pts


def pareto_front(pts) -> list:
    """The cheapest path through ``pts`` (dicts with ``wall`` and ``error``, None = failed):
    in order of wall time, each point whose error is below that of every cheaper point (ties
    in wall: the more accurate first)."""
    good = sorted((p for p in pts if p["error"] is not None and p["wall"] is not None),
                  key=lambda p: (p["wall"], p["error"]))
    front, best = [], math.inf
    for p in good:
        if p["error"] < best:
            front.append(p)
            best = p["error"]
    return front


def _paths(ctx, meths, quick, case, t_end, window, value, ref, fine):
    """Every formulation's (N, step) points for one problem: its fine-step curve ``fine[m]``
    plus the coarser steps (:func:`_coarse_steps`); returns {m: {"points", "front"}}."""
    out = {}
    for m, cls in meths.items():
        pts = list(fine[m])
        for step in _coarse_steps(_step(cls, quick, t_end)):
            pts += _curve(ctx, m, cls, quick, case, t_end, window, value, ref, step)
        out[m] = {"points": pts, "front": pareto_front(pts)}
    return out


def _planned_points(meths, quick, problems) -> list:
    """Every ``simulate`` point of the accuracy-per-cost curves (``problems``: (case, t_end,
    window) with a reference) and the robustness ladders' amplitudes up to
    :data:`ROBUST_PREFETCH_EPS` (the larger ones: :func:`_prefetch_robustness`), finest N
    first: computed up front in one process pool (:meth:`ReportContext.prefetch_points`) so
    the section's serial loops below read the store."""
    robust = [_robust_params(m, cls, quick, eps) for m, cls in meths.items()
              for eps in EPS[0 if quick else 1] if eps <= ROBUST_PREFETCH_EPS]
    curves = []
    for case, t_end, window in problems:
        for m, cls in meths.items():
            fine = _step(cls, quick, t_end)
            for step in [fine] + _coarse_steps(fine):
                curves += _curve_params(m, cls, quick, case, t_end, window, step)
    return sorted(robust + curves, key=lambda p: -p["n"])


def _case7_reference(ctx, window):
    """Case 7's frame-free displacement over ``window`` from the collocated orbit
    (:data:`COLL_REF`): (value, how), or (None, why)."""
    res, _ = ctx.compute("periodic", {"case": "7", **COLL_REF})
    if not ok(res):
        return None, f"collocation failed: {res.get('message') or res.get('status')}"
    period = get_case("7").forcing.period
    return (float((window[1] - window[0]) * res["speed_magnitude"]),
            f"collocation of the periodic orbit, N = {COLL_REF['n']}, K = "
            f"{COLL_REF['intervals']}, (T2 - T1) |<V>|, period {period:g}; the magnitude, not "
            "x0(10) - x0(5): case 7 swims at an angle to the x-axis, which the orbit alone "
            "does not fix")


def _semicircle_reference(ctx):
    """End-to-end distance at t = 0.004: method_a's Richardson limit of N = 256, 512 (quick:
    128, 256); returns (limit, its estimate, the two N)."""
    vals = []
    ns = (128, 256) if ctx.quick else (256, 512)
    for n in ns:
        r = _sim(ctx, case="semicircle", method="method_a", n=n, t_end=SEMI_T,
                 samples_per_period=1000, rtol=1e-10)
        if not ok(r):
            return None, None, ns
        vals.append(r["end_to_end_final"])
    return dg.richardson(vals[0], vals[1], 2.0), abs(vals[1] - vals[0]) / 3.0, ns


def _cheapest(pts, target):
    good = [p for p in pts if p["error"] is not None and p["error"] <= target]
    return min(good, key=lambda p: p["wall"]) if good else None


#: (N, t_end, window) of the robustness runs (quick, full).  Full: at eps = 1 the window of the
#: accuracy runs, so that run is the case-6 curve's N = 64 point, not a second run.  Not
#: shortened: IDAS's step budget ``max_num_steps`` is per output interval, so a shorter run
#: (101 samples at least: ``output_times``) has shorter intervals and other failures (measured
#: at 919a5f4: over 3 periods, output every 0.03, penalty integrates eps = 1024 in 448 190
#: steps; over 10 periods, output every 0.1, it fails at t = 0.04 with "too many steps")
ROBUST = ((16, 1.0, None), (64, 10.0, [5.0, 10.0]))
#: amplitudes the up-front prefetch computes for every formulation (cheap); the larger ones
#: are computed round by round for the formulations that survived the previous amplitude
ROBUST_PREFETCH_EPS = 16.0
#: Full mode, eps > 1: integrate the first ROBUST_COMPOSE_AFTER periods and compose the rest
#: (``simulate(compose_after=)``) when the shape one period apart agrees there to
#: ROBUST_COMPOSE_TOL (max node distance, length 1), else integrate all 10.  The verdict is
#: survival: every failure of the 10-period runs is within the first 0.3 time units
#: (76c9210), the output grid of the integrated part is the 10-period run's (so the same
#: per-interval step budget, and for IDAS the same run up to t = 2), and the composed periods
#: repeat a periodic one.  Measured against the 10-period runs of 76c9210 (all 33 runs past
#: eps = 1): the same status and failure time in each, the same message in each but
#: method_b's at eps = 64: its 2 periods are fewer than ``LONG_RUN_STEPS``, so exact Newton
#: instead of simplified, other iterates at ``newton_tol`` (the failure, at t = 0.26 either
#: way, quotes a last scaled step of 0.502 instead of 0.511; so did 3 periods); shape
#: residuals after period 2 at most 2.5e-9 (method_a, eps = 1024; the same after period 3),
#: so 1e-6 is 400x the largest at rtol 1e-9 and far from the transient (decays like
#: exp(-lambda_1 t)).  2 periods instead of 3 (565e985): method_a_printed at eps = 256 in
#: 89 s instead of 139 s (9.0e5 against 1.35e6 IDAS steps; 447 s and 4.5e6 over 10 periods).
#: eps = 1 is not composed: that run is the accuracy curve's N = 64 point.  (Composing keeps
#: the 10-period output grid, unlike the shortened horizon of ROBUST's comment.)
ROBUST_COMPOSE_AFTER = 2
ROBUST_COMPOSE_TOL = 1e-6


def _robust_params(m, cls, quick, eps) -> dict:
    n, t_end, window = ROBUST[0 if quick else 1]
    nn = min(max(n, cls.min_n), cls.max_n or n)
    p = dict(case="6", method=m, n=nn, t_end=t_end, amplitude=eps, window=window,
             samples_per_period=WINDOW_SAMPLES, **_step(cls, quick))
    if not quick and eps != 1.0:
        p.update(compose_after=ROBUST_COMPOSE_AFTER, compose_tol=ROBUST_COMPOSE_TOL)
    return p


def _prefetch_robustness(ctx, meths, quick) -> None:
    """The robustness ladders' larger amplitudes in rounds: each round computes, in one pool,
    the next amplitude of every formulation that survived the previous one, so the runs are
    exactly those of the serial loop (:func:`_robustness`: none past a failure) but run side
    by side."""
    if not ctx.pooled:
        return                          # no pool: the serial loop computes each run once
    ladder = EPS[0 if quick else 1]
    alive = {m: cls for m, cls in meths.items()
             if all(ok(_sim(ctx, **_robust_params(m, cls, quick, e)))
                    for e in ladder if e <= ROBUST_PREFETCH_EPS)}
    for eps in (e for e in ladder if e > ROBUST_PREFETCH_EPS):
        params = {m: _robust_params(m, cls, quick, eps) for m, cls in alive.items()}
        ctx.prefetch_points("simulate", list(params.values()))
        alive = {m: alive[m] for m, p in params.items() if ok(_sim(ctx, **p))}


def _robustness(ctx, meths, quick):
    out = {}
    for m, cls in meths.items():
        runs = []
        for eps in EPS[0 if quick else 1]:
            params = _robust_params(m, cls, quick, eps)
            nn, t_end = params["n"], params["t_end"]
            r = _sim(ctx, **params)
            good = ok(r)
            runs.append({"eps": eps, "ok": good, "status": r.get("status"),
                         "message": (r.get("message") or "")[:160], "wall": r.get("wall_time_s"),
                         "steps": r.get("steps"), "composition": r.get("composition"),
                         "composition_residual": r.get("composition_residual")})
            if not good:
                break                   # larger amplitudes are not tried once one fails
        survived = [x["eps"] for x in runs if x["ok"]]
        out[m] = {"n": nn, "t_end": t_end, "runs": runs,
                  "largest": max(survived) if survived else None,
                  "first_failure": next((x for x in runs if not x["ok"]), None)}
    return out


#: N of the full-mode drift runs: the swimmers section's (``compute_swimmers``: case 6 with
#: every formulation over 50 time units, N = 100, 20 samples per period, its SWIM_DT/rtol step
#: control), so that the drift reads those runs from the store instead of running its own
DRIFT_N = 100


def _drift(ctx, meths, quick, case6):
    """Inextensibility drift (module docstring); full mode: the swimmers section's case-6
    runs (:data:`DRIFT_N`)."""
    from .sim import SWIM_DT, step_options

    out = {}
    for m, cls in meths.items():
        if quick:
            p = next((q for q in case6.get(m, []) if q["n"] == 32), None)   # 10 periods
            out[m] = {"n": 32, "t_end": 10.0, "value": p["inext"] if p else None}
            continue
        n = cap_n(cls, DRIFT_N)
        r = _sim(ctx, case="6", method=m, n=n, t_end=50.0, samples_per_period=20,
                 **step_options(meths, m, False, SWIM_DT))
        out[m] = {"n": n, "t_end": 50.0,
                  "value": r.get("inextensibility_error_max") if ok(r) else None}
    return out


# ------------------------------------------------------------------------ conditioning
def _run_step_condition(p):
    r"""Runner ``_report_step_condition``: :math:`\kappa_1(\mathsf J)=\|\mathsf J\|_1
    \|\mathsf J^{-1}\|_1` of the per-step matrix of formulation ``method`` at N = ``n``
    (:meth:`~rftbench.formulations.base.Formulation.step_matrix`, the case's start shape at
    t = 0, step ``h``); status ``failed`` without one (no per-step system)."""
    import time

    from ...formulations import get_formulation

    c = get_case(p["case"])
    t0 = time.perf_counter()
    J = get_formulation(p["method"])(p["n"], c.params, c.forcing).step_matrix(c.shape, 0.0,
                                                                             p["h"])
    if J is None:
        return {"status": "failed", "message": "no per-step linear system",
                "wall_time_s": time.perf_counter() - t0}, None
    try:
        cond = condition_1(J)
    except RuntimeError as exc:              # SuperLU: exactly singular
        cond, msg = math.inf, f"singular per-step matrix ({exc})"
    else:
        msg = ""
    return {"status": "success", "message": msg, "cond_1": cond, "size": int(J.shape[0]),
            "nnz": int(np.count_nonzero(J)), "wall_time_s": time.perf_counter() - t0}, None


#: block size t of the 1-norm estimator in :func:`condition_1`, and the seed of its random
#: starting columns (the estimate is then a deterministic function of the matrix)
COND_T = 8
COND_SEED = 12345


def condition_1(J) -> float:
    r""":math:`\kappa_1(\mathsf J)=\|\mathsf J\|_1\,\|\mathsf J^{-1}\|_1` from one sparse LU
    (SuperLU, ``scipy.sparse.linalg.splu``): :math:`\|\mathsf J\|_1` exactly,
    :math:`\|\mathsf J^{-1}\|_1` by the block 1-norm estimator of Higham & Tisseur
    (``scipy.sparse.linalg.onenormest``, :data:`COND_T` columns, a few solves with the LU
    factors and their transposes; a lower bound, attained by one column of the inverse).
    Work :math:`O(t\,\mathrm{nnz}(LU))` instead of the dense ``numpy.linalg.cond(J, 1)``'s
    :math:`O(n^3)` inverse through threaded BLAS.

    The estimator's random starting columns come from numpy's global generator, seeded here
    with :data:`COND_SEED` (the caller's generator state is restored), so that the stored value
    does not depend on the process.  Measured against the dense value on the per-step
    matrices of every built-in formulation at N = 16..256: equal to <= 5e-10 relative except
    the tension DAE (``method_b``/``method_b_bdf2``: 6.5e-5 at N = 64, 9.2e-6 at 128, 8e-7 at
    256 below; ``t = 2`` left 8.8e-4, ``t = 1`` 100 %); 2-30 ms per matrix at N = 256 against
    0.5-1 s dense (one thread).  Exact column sums of the inverse from SuperLU's multi-column
    solves were slower than the dense inverse (0.7-7 s at N = 256, ``moreau``), and the
    matrices are not banded in any ordering (dense rows of the base point and the rigid
    modes), hence the estimate."""
    import scipy.sparse as sps
    from scipy.sparse.linalg import LinearOperator, onenormest, splu

    A = sps.csc_matrix(np.asarray(J, dtype=float))
    lu = splu(A)
    inv = LinearOperator(A.shape, matvec=lu.solve, matmat=lu.solve, dtype=float,
                         rmatvec=lambda v: lu.solve(v, trans="T"),
                         rmatmat=lambda v: lu.solve(v, trans="T"))
    state = np.random.get_state()
    np.random.seed(COND_SEED)
    try:
        inv_norm = float(onenormest(inv, t=min(COND_T, A.shape[0])))
    finally:
        np.random.set_state(state)
    return float(abs(A).sum(axis=0).max()) * inv_norm


if "_report_step_condition" not in RUNNERS:
    register_runner("_report_step_condition", params=(
        Param("method", "str"),
        Param("case", "str", "6"),
        Param("n", "int", 32, minimum=4),
        Param("h", "float", COND_H, minimum=0.0, exclusive=True),
    ), description="report: 1-norm condition number of a formulation's per-step matrix "
                   "(section inextensibility)")(_run_step_condition)


def _conditioning(ctx, meths, quick):
    """The conditioning study (module docstring): ``{method: {"n", "cond", "size",
    "slope"}}``; the slope is the least-squares slope of log cond against log N over the
    finite values (nan below 3)."""
    out = {}
    for m, cls in meths.items():
        ns = method_ns(cls, COND_NS[0 if quick else 1], quick)
        rows = []
        for n in ns:
            if n < cls.min_n:
                continue
            r, _ = ctx.compute("_report_step_condition", {"method": m, "case": "6", "n": n,
                                                           "h": COND_H})
            if not ok(r):
                break
            rows.append((n, r["cond_1"], r["size"]))
        good = [(n, c) for n, c, _ in rows if math.isfinite(c) and c > 0]
        slope = (float(np.polyfit(np.log([n for n, _ in good]), np.log([c for _, c in good]),
                                  1)[0]) if len(good) >= 3 else float("nan"))
        out[m] = {"n": [r[0] for r in rows], "cond": [r[1] for r in rows],
                  "size": [r[2] for r in rows], "slope": slope}
    return out


# ----------------------------------------------------------------------------- penalty
def _run_penalty_beta(p):
    """Runner ``penalty_beta``: one penalty run at modulus ``beta`` (the ``simulate`` runner
    has no formulation options); small outputs only."""
    from ...formulations import get_formulation

    cls = get_formulation(p["method"])
    c = get_case(p["case"])
    t_end = float(p["t_end"])
    te = np.linspace(0.0, t_end, 3) if p["case"] != "6" else np.array([0.0, 5.0, 10.0])
    tr = cls(p["n"], c.params, c.forcing, beta=p["beta"]).solve(
        c.shape, (0.0, t_end), t_eval=te, rtol=p["rtol"])
    good = tr.success and tr.t.size == te.size
    return ({"status": "success" if good else "failed", "message": tr.message,
             "wall_time_s": tr.wall_time_s, "steps": tr.counters.steps,
             "rejected_steps": tr.counters.rejected_steps,
             "D": float(tr.X[-1, 0, 0] - tr.X[1, 0, 0]) if good else None,
             "end_to_end": float(np.linalg.norm(tr.X[-1, -1] - tr.X[-1, 0])) if good else None,
             "stretch": dg.inextensibility_error(tr) if good else None},
            {"X": tr.X[-1]} if good else None)


if "penalty_beta" not in RUNNERS:
    register_runner("penalty_beta", params=(
        Param("method", "str", "penalty", choices=("penalty",)),
        Param("case", "str", "6", choices=("6", "semicircle", "wave")),
        Param("n", "int", 32, minimum=4),
        Param("beta", "float", 1e8, minimum=0.0, exclusive=True),
        Param("t_end", "float", 10.0, minimum=0.0, exclusive=True),
        Param("rtol", "float", 1e-10, minimum=0.0, exclusive=True),
    ), description="penalty formulation at a given stretching modulus beta (report section "
                   "inextensibility)")(_run_penalty_beta)

_BETA_CASES = {"semicircle": SEMI_T, "6": 10.0}


def _penalty(ctx, quick, semi_ref):
    """The penalty study (module docstring); quick mode scans the cost on the semicircle
    only (case 6's 10 periods at rtol 1e-10 cost ~0.5 s per run)."""
    ns = (16, 32) if quick else (16, 32, 64)
    rates, scan = {}, []
    for case, t_end in _BETA_CASES.items():
        key = "end_to_end" if case == "semicircle" else "D"
        ref_val = semi_ref if case == "semicircle" else D_REF
        n = 16
        betas = BETAS_RATE[case]
        runs = {b: ctx.compute("penalty_beta", {"case": case, "n": n, "beta": b,
                                               "t_end": t_end})
                for b in betas + (1e10,)}
        lim = runs[1e10][0].get(key)
        errs = [abs(runs[b][0][key] - lim) if ok(runs[b][0]) and lim is not None else None
                for b in betas]
        good = [(b, e) for b, e in zip(betas, errs) if e is not None and e > 1e-12]
        slope = dg.fit_order([b for b, _ in good], [e for _, e in good]) if len(good) >= 4 \
            else float("nan")
        rates[case] = {"n": n, "betas": list(betas), "errors": errs, "slope": slope,
                       "limit": lim, "used": len(good),
                       "constant": float(np.median([e * b for b, e in good])) if good else None}
        for nn in (ns if not (quick and case == "6") else ()):
            for b in BETAS_SCAN:
                r, _ = ctx.compute("penalty_beta", {"case": case, "n": nn, "beta": b,
                                                    "t_end": t_end})
                v = r.get(key) if ok(r) else None
                scan.append({"case": case, "n": nn, "beta": b, "ok": ok(r),
                             "steps": r.get("steps"), "wall": r.get("wall_time_s"),
                             "stretch": r.get("stretch"), "value": v,
                             "error": abs(v / ref_val - 1.0) if v is not None and ref_val
                             else None})
    best = []
    for case in _BETA_CASES:
        for nn in ns:
            rows = [s for s in scan if s["case"] == case and s["n"] == nn and s["ok"]]
            if not rows:
                continue
            smin = min(s["steps"] for s in rows)
            cheap = [s["beta"] for s in rows if s["steps"] <= 1.5 * smin]
            floor = min(s["error"] for s in rows)           # the N's discretisation error
            for tgt in TARGETS:
                ok_b = [s["beta"] for s in rows if s["error"] <= tgt]
                best.append({"case": case, "n": nn, "target": tgt,
                             "beta_min": min(ok_b) if ok_b else None,
                             "error_floor": floor, "beta_max_cheap": max(cheap),
                             "steps_min": smin})
    for case, r in rates.items():
        ctx.check("penalty", f"convergence in beta to the inextensible limit ({case}): LS rate "
                  f"within 0.15 of 1", -r["slope"], bool(math.isfinite(r["slope"])
                                                          and abs(r["slope"] + 1.0) <= 0.15
                                                          and r["used"] >= 4),
                  f"N = {r['n']}, beta = {r['betas']}, errors vs beta = 1e10: "
                  + ", ".join("—" if e is None else f"{e:.2e}" for e in r["errors"]))
    return {"rates": rates, "scan": scan, "best": best, "ns": list(ns)}


# ----------------------------------------------------------------------------- section
def _winner(cands):
    """``cands`` {method: number or None} -> (best, runner-up) by the number (smaller is
    better); None entries never win."""
    vals = sorted((v, m) for m, v in cands.items() if v is not None)
    return (vals[0][1] if vals else None, vals[1][1] if len(vals) > 1 else None)


#: fine-step errors below this sit at the step-control floors of the runs (rtol 1e-9..1e-11)
CONVERGED_FLOOR = 1e-6


def converges(pts) -> bool:
    """Whether a fine-step curve converges in N: its errors (failed runs left out) fall at
    every refinement until one is below :data:`CONVERGED_FLOOR`.  A formulation that fails
    this on any problem of the section is no verdict candidate: its error can meet a target
    by a floor or a cancellation (in the full report at d6e0591 the printed Method (a) won
    "optimisation" at 1e-3 with case 6 errors 2.1e-3, 2.1e-3, 1.7e-3, 1.1e-3 at N = 32..256
    and case 7 errors 4.8e-2, 9.7e-1, 4.8e-1 at N = 32, 64, 128)."""
    errs = [p["error"] for p in pts if p["error"] is not None]
    for a, b in zip(errs, errs[1:]):
        if a < CONVERGED_FLOOR:
            return True
        if not b < a:
            return False
    return bool(errs)


def _verdicts(case6, semi, robust, candidates=None):
    """The verdict rows (:data:`VERDICTS`) over the formulations in ``candidates`` (default:
    all), from their cheapest paths ``case6``, ``semi`` and the robustness study."""
    if candidates is not None:
        case6, semi, robust = ({m: v for m, v in x.items() if m in candidates}
                               for x in (case6, semi, robust))
    out = []
    semi_cost = {m: (_cheapest(p, 1e-3) or {}).get("wall") for m, p in semi.items()}
    met = [t for t in sorted(TARGETS) if any(_cheapest(p, t) for p in case6.values())]
    tgt = met[0] if met else max(TARGETS)
    c6 = {m: (_cheapest(p, tgt) or {}).get("wall") for m, p in case6.items()}
    opt = {m: (_cheapest(p, 1e-3) or {}).get("wall") for m, p in case6.items()}
    eps_rank = {m: None if r["largest"] is None else
                (-r["largest"], (r["runs"][0].get("wall") or math.inf))
                for m, r in robust.items()}
    for (use, crit, key), cands in zip(VERDICTS, (semi_cost, c6, eps_rank, opt)):
        best, second = _winner(cands)
        crit_text = crit if key != "case6" else crit + f" (here {tgt:g})"
        out.append({"use": use, "criterion": crit_text, "key": key, "best": best,
                    "runner_up": second, "values": cands})
    return out


def compute_inextensibility(ctx) -> dict:
    q = ctx.quick
    every = formulations()
    meths = {m: c for m, c in every.items()
             if not (q and QUICK_SKIPS_FIXED_STEP and "rtol" not in c.step_modes)}
    if not meths:
        return {"unavailable": True}
    window = [5.0, 10.0]
    observables = {"6": (lambda r: r.get("displacement_window"), D_REF,
                         "D = x0(10) - x0(5)", "D", "collocation of the periodic orbit, error ~1e-9"),
                   "7": (lambda r: (None if r.get("speed_magnitude") is None else
                                    (window[1] - window[0]) * r["speed_magnitude"]), None,
                         "|X_c(10) - X_c(5)| (centroid, frame-free)", "|dX_c|", None)}
    refs = {}
    for case in ACC_CASES[0 if q else 1]:
        ref, how = observables[case][1], observables[case][4]
        refs[case] = _case7_reference(ctx, window) if ref is None else (ref, how)
    semi_ref, semi_unc, semi_ns = _semicircle_reference(ctx)
    ctx.prefetch_points("simulate", _planned_points(
        meths, q, [(c, 10.0, window) for c, (r, _) in refs.items() if r is not None] +
        ([("semicircle", SEMI_T, None)] if semi_ref is not None else [])))
    cases = {}
    for case in ACC_CASES[0 if q else 1]:
        value, _, what, short, _ = observables[case]
        ref, how = refs[case]
        if ref is None:
            cases[case] = {"what": what, "short": short, "ref": None, "ref_how": how,
                           "fine": {}, "paths": {}}
            continue
        fine = {m: _curve(ctx, m, cls, q, case, 10.0, window, value, ref)
                for m, cls in meths.items()}
        cases[case] = {"what": what, "short": short, "ref": ref, "ref_how": how, "fine": fine,
                       "paths": _paths(ctx, meths, q, case, 10.0, window, value, ref, fine)}
    case6 = cases["6"]["fine"]
    semi, semi_paths = {}, {}
    if semi_ref is not None:
        def end_to_end(r):
            return r.get("end_to_end_final")
        semi = {m: _curve(ctx, m, cls, q, "semicircle", SEMI_T, None, end_to_end, semi_ref)
                for m, cls in meths.items()}
        semi_paths = _paths(ctx, meths, q, "semicircle", SEMI_T, None, end_to_end, semi_ref,
                            semi)
    within = {}
    for m, pts in case6.items():
        hit = next((p["n"] for p in pts if p["error"] is not None and p["error"] <= 1e-2), None)
        within[m] = hit
    _prefetch_robustness(ctx, meths, q)
    robust = _robustness(ctx, meths, q)
    drift = _drift(ctx, meths, q, case6)
    cond = _conditioning(ctx, every, q)
    pen = _penalty(ctx, q, semi_ref) if "penalty" in meths and semi_ref is not None else None
    # the finest run of every formulation converges to the common reference
    for case, c in cases.items():
        for m, pts in c["fine"].items():
            fine = [p for p in pts if p["error"] is not None]
            if len(fine) >= 2:
                ctx.check(m, f"case {case} {c['what']}: error at the finest N of the ladder "
                          "below the one at the coarsest", fine[-1]["error"],
                          bool(fine[-1]["error"] < fine[0]["error"]),
                          f"N = {fine[0]['n']}: {fine[0]['error']:.1e}, N = {fine[-1]['n']}: "
                          f"{fine[-1]['error']:.1e} vs the reference {c['ref']:.10g}")
    curves = [c["fine"] for c in cases.values()] + [semi]
    not_converging = sorted(m for m in meths if not all(converges(c.get(m, [])) for c in curves
                                                        if m in c))
    verdicts = _verdicts({m: p["points"] for m, p in cases["6"]["paths"].items()},
                         {m: p["points"] for m, p in semi_paths.items()}, robust,
                         set(meths) - set(not_converging))
    data = {"skipped": [m for m in every if m not in meths], "cases": cases,
            "semi_paths": semi_paths, "not_converging": not_converging,
            "case6": case6, "semi": semi, "semi_reference": semi_ref,
            "semi_reference_uncertainty": semi_unc, "semi_reference_ns": list(semi_ns), "within_1pct": within, "robust": robust,
            "drift": drift, "conditioning": cond, "cond_h": COND_H, "penalty": pen, "verdicts": verdicts, "d_ref": D_REF,
            "steps": {m: _step(cls, q) for m, cls in meths.items()},
            "ladders": {m: _ladder(cls, q) for m, cls in meths.items()}}
    ctx.save_json("inextensibility.json", data)
    return data
