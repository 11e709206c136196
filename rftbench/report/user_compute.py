r"""Numbers of the verification report of a user's own problem (``rftbench report --problem``).

No plotting here (this module never imports matplotlib): :func:`compute_problem_report`
returns plain JSON-able data, :mod:`rftbench.report.user_render` draws and writes it and
:mod:`rftbench.report.user` ties the two together.  Every run goes through the sweep store
(:func:`rftbench.sweep.run_point`), so a second report of the same problem recomputes nothing.

What is computed (sections of the report)
-----------------------------------------
1. *Problem*: :meth:`Problem.to_dict` (name, parameters, forcing label, fingerprint).
2. *Linear theory* (the :math:`\varepsilon\to0` oracle, Thm. ``thm:swimming``): the modal
   sums of eq. ``swim_speed2`` (and ``work``) at :math:`k_{max}=12, 24` and the converged
   direct solve of eq. ``theta_eqn2_2``; the modal truncation error decays like
   :math:`k_{max}^{-2}`, so :math:`p_k=\log_2(e_{12}/e_{24})\approx2`.
3. *Time-stepping convergence in N*, every registered formulation: the mean speed over the
   problem's window on a doubling ladder :math:`N_1<N_2<N_3` (fixed time resolution), the
   observed order :math:`p=\log_2|v_2-v_1|/|v_3-v_2|` and the Richardson limit
   :math:`v_3+(v_3-v_2)/(2^{p_d}-1)` with the *declared* space order :math:`p_d`, kept only
   when :math:`|p-p_d|\le0.5`.  A second run at the finest N with half the step (or
   rtol/100) estimates the time-discretisation error.
4. *Periodic orbit by collocation* (Thm. ``thm:periodic``): mean speed on an :math:`N=K`
   ladder, and the cross-check of the frame-independent speed :math:`|\mathbf D|/T` with each
   time-stepper's limit after the transient (it decays like :math:`e^{-\lambda_1 t}`,
   :math:`\lambda_1\approx500`).
5. *Amplitude sweep*: :math:`U(\varepsilon)/\varepsilon^2\to\langle U\rangle_{lin}` (Thm.
   ``thm:swimming``: :math:`U=\varepsilon^2\langle U\rangle+O(\varepsilon^4)`), the remainder
   :math:`|U/\varepsilon^2-\langle U\rangle|\sim\varepsilon^q` with :math:`q\approx2`.
6. *Verification matrix*: ``checks``, one dict per test (subject, check, value, passed, detail).
"""
from __future__ import annotations

import math
import time

from .._util import InputError, Status, jsonable
from ..api import Problem, methods

__all__ = ["compute_problem_report", "settings", "convergence", "QUICK", "FULL"]

#: Resolution ladders of the quick and the full report.
QUICK = {"n": (16, 32, 64), "steps_per_period": 400, "rtol": 1e-8,
         "colloc": (16, 24, 32), "degree": 3, "eps": (0.1, 0.2, 0.4), "sweep_n": 24,
         "k_max": (12, 24), "samples_per_period": 50, "methods": None}
FULL = {"n": (25, 50, 100, 200), "steps_per_period": 800, "rtol": 1e-8,
        "colloc": (16, 32, 48), "degree": 3, "eps": (0.05, 0.1, 0.2, 0.4, 0.8), "sweep_n": 32,
        "k_max": (12, 24), "samples_per_period": 50, "methods": None}

#: Half-width of the band around the declared order in which a level triple is "asymptotic".
ORDER_BAND = 0.5
#: Cross-check tolerance: |diff| <= CROSS_FACTOR * combined uncertainty.
CROSS_FACTOR = 3.0
#: Relative agreement that passes a cross-check whatever the uncertainty estimate.
REL_AGREE = 1e-6
#: A swimmer whose |<U>_lin| T / W_lin is below this is treated as a non-swimmer.
NON_SWIMMER = 1e-8
#: A speed below ZERO_SPEED body lengths per period is zero (a non-swimmer, or round-off).
ZERO_SPEED = 1e-6

QUANTITIES = ("mean_speed", "speed_magnitude", "displacement_window", "end_to_end_final")


def settings(quick: bool = True, levels: dict | None = None) -> dict:
    """The resolution settings: :data:`QUICK` or :data:`FULL`, updated by ``levels`` (a private
    knob for tests: any key of those dicts)."""
    s = dict(QUICK if quick else FULL)
    for k, v in (levels or {}).items():
        if k not in s:
            raise InputError(f"unknown report level {k!r} (known: {', '.join(s)})")
        s[k] = tuple(v) if isinstance(v, list) else v
    return s


# --------------------------------------------------------------------------------------------
# small numerics
# --------------------------------------------------------------------------------------------
def _num(x):
    """A finite float or None."""
    if x is None or isinstance(x, bool):
        return None
    try:
        f = float(x)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def convergence(ns, values, declared: float, floor: float | None = None) -> dict:
    r"""Convergence of one quantity on a doubling ladder ``ns`` (``None`` = failed run).

    Parameters
    ----------
    ns : sequence of int
        Resolutions, each twice the previous.
    values : sequence of float or None
    declared : float
        The declared order :math:`p_d` of the error in :math:`1/N` (``inf`` or ``None``: a
        spectral method, geometric convergence; no limit, the last difference as estimate).
    floor : float, optional
        Zero level of the quantity: when the last three values are all within it (a
        non-swimmer's speed) there is nothing to converge, ``asymptotic`` is ``None``.

    Returns
    -------
    dict
        ``differences`` :math:`v_{i+1}-v_i`; ``observed_order``
        :math:`p=\log_2(|v_{L-1}-v_{L-2}|/|v_L-v_{L-1}|)` from the last three levels (None if
        a level failed or a difference is zero); ``asymptotic`` (:math:`|p-p_d|\le0.5`);
        ``limit`` the Richardson value :math:`v_L+(v_L-v_{L-1})/(2^{p_d}-1)` (only when
        asymptotic); ``error_estimate`` :math:`|v_L-\text{limit}|` (only then);
        ``finest`` :math:`v_L`; ``reason`` when there is no limit.
    """
    from ..diagnostics import richardson

    vals = [_num(v) for v in values]
    diffs = [None if a is None or b is None else b - a for a, b in zip(vals, vals[1:])]
    out = {"n": list(ns), "values": vals, "differences": diffs, "declared_order": declared,
           "observed_order": None, "asymptotic": False, "limit": None, "error_estimate": None,
           "finest": vals[-1] if vals else None, "reason": None}
    if len(vals) < 3 or any(v is None for v in vals[-3:]):
        out["reason"] = "fewer than three successful levels"
        return out
    d1, d2 = diffs[-2], diffs[-1]
    scale = max(abs(v) for v in vals[-3:])
    if floor is not None and scale <= floor:
        out.update(asymptotic=None, reason=f"zero to the floor {floor:.3g} at every level: "
                                           "no order to measure")
        return out
    if d2 == 0.0 or d1 == 0.0 or abs(d2) <= 1e-15 * scale:
        out["reason"] = "levels agree to round-off: no order can be measured"
        if d2 is not None and abs(d2) <= 1e-15 * max(scale, 1e-300):
            out.update(limit=vals[-1], error_estimate=abs(d2), asymptotic=True,
                       reason="converged to round-off")
        return out
    p = math.log2(abs(d1) / abs(d2))
    out["observed_order"] = p
    if declared is None or math.isinf(declared):
        # a spectral method converges geometrically: no algebraic order, no Richardson limit;
        # the error of the finest level is below the last difference once it converges
        out.update(error_estimate=abs(d2),
                   reason="spectral (geometric) convergence: no Richardson limit; the last "
                          "difference bounds the finest level's error")
    elif abs(p - declared) <= ORDER_BAND:
        lim = float(richardson(vals[-2], vals[-1], declared))
        out.update(asymptotic=True, limit=lim, error_estimate=abs(vals[-1] - lim))
    else:
        out["reason"] = f"not in the asymptotic range (observed p = {p:.3g})"
    return out


# --------------------------------------------------------------------------------------------
# the problem and its sweep points
# --------------------------------------------------------------------------------------------
def _split_overrides(overrides: dict | None) -> tuple[dict, dict]:
    """``{"gamma", "omega", "amplitude", "constants.NAME"}`` -> (Problem.load kwargs, constants)."""
    kw, consts = {}, {}
    for k, v in (overrides or {}).items():
        if k in ("gamma", "omega", "amplitude"):
            kw[k] = v
        elif isinstance(k, str) and k.startswith("constants."):
            consts[k.split(".", 1)[1]] = v
        else:
            raise InputError(f"unknown override {k!r} (gamma, omega, amplitude, constants.NAME)")
    return kw, consts


def _base_amplitude(kw: dict) -> float:
    """The amplitude factor a sweep point must carry to *be* the problem: ``amplitude``
    multiplies the forcing of a case and of a problem file alike (:meth:`Problem.load`)."""
    return float(kw.get("amplitude", 1.0))


class _Points:
    """Builds run_point parameters of the problem at a relative amplitude and runs them."""

    def __init__(self, problem: str, overrides: dict | None, store, progress):
        kw, consts = _split_overrides(overrides)
        self.problem = Problem.load(problem, constants=consts or None, **kw)
        self.base = {"case": str(problem), "gamma": kw.get("gamma"), "omega": kw.get("omega")}
        self.base.update({f"constants.{k}": v for k, v in consts.items()})
        self.amp0 = _base_amplitude(kw)
        self.store = store
        self.progress = progress
        self.runs = []            # (command, label, wall_time, cached)
        self.finest = {}          # method -> record of its finest N

    def params(self, eps: float = 1.0, **extra) -> dict:
        return self.base | {"amplitude": eps * self.amp0} | extra

    def run(self, command: str, label: str, eps: float = 1.0, **extra):
        from ..sweep import run_point

        if self.progress:
            self.progress(f"{command}: {label}")
        t0 = time.perf_counter()
        rec = run_point(command, self.params(eps, **extra), self.store)
        self.runs.append({"command": command, "label": label, "status": rec.status,
                          "cached": bool(rec.cached),
                          "wall_time_s": time.perf_counter() - t0})
        return rec

    def fingerprint(self, command: str) -> str:
        from ..sweep import get_runner

        return get_runner(command).normalize(self.params())["problem_fingerprint"]


def _res(rec) -> dict:
    """A record's result dict with its status word and message (values only when usable)."""
    r = dict(rec.result)
    r["status"] = rec.status
    r["ok"] = rec.ok
    r.setdefault("message", rec.message)
    return r


def _check(subject, check, value, passed, detail) -> dict:
    return {"subject": subject, "check": check, "value": _num(value) if not isinstance(
        value, str) else value, "passed": None if passed is None else bool(passed),
        "detail": detail}


# --------------------------------------------------------------------------------------------
# sections
# --------------------------------------------------------------------------------------------
def _linear(pts: _Points, s: dict, checks: list) -> dict:
    out = {"k_max": list(s["k_max"]), "rows": []}
    for k in s["k_max"]:
        r = _res(pts.run("linear", f"k_max = {k}", k_max=k))
        out["rows"].append({"k_max": k, "status": r["status"],
                            "mean_speed": _num(r.get("mean_speed")), "work": _num(r.get("work")),
                            "truncation_error": _num(r.get("truncation_error"))})
        out.update(mean_speed_converged=_num(r.get("mean_speed_converged")),
                   work_converged=_num(r.get("work_converged")),
                   displacement_per_period=_num(r.get("displacement_per_period")))
    U, W = out.get("mean_speed_converged"), out.get("work_converged")
    T = pts.problem.period
    out["non_swimmer"] = bool(U is not None and W is not None and W > 0
                              and abs(U) * T / W < NON_SWIMMER) or U == 0.0
    errs = [None if r["mean_speed"] is None or U is None else abs(r["mean_speed"] - U)
            for r in out["rows"]]
    out["modal_errors"] = errs
    p = None
    if len(errs) >= 2 and errs[-2] and errs[-1]:
        p = math.log(errs[-2] / errs[-1]) / math.log(s["k_max"][-1] / s["k_max"][-2])
    out["modal_order"] = p
    floor = 1e-12 * max(abs(U or 0.0), 1e-300)
    if all(e is not None and e <= floor for e in errs):
        checks.append(_check("linear theory", "modal sum = direct solve (k_max^-2 decay)", 0.0,
                             True, "modal sums equal the direct solve to round-off"))
    else:
        checks.append(_check(
            "linear theory", "modal sum -> direct solve like k_max^-2 (eq. swim_speed2)", p,
            p is not None and abs(p - 2.0) <= ORDER_BAND,
            f"order from k_max = {s['k_max'][-2]}, {s['k_max'][-1]}; expect 2 +- {ORDER_BAND}"))
    return out


def _time_stepping(pts: _Points, s: dict, checks: list, progress) -> dict:
    p = pts.problem
    t_end = p.default_t_end
    window = p.default_window(t_end)
    infos = methods()
    if s["methods"] is not None:
        infos = [m for m in infos if m["name"] in s["methods"]]
    out = {"t_end": t_end, "window": list(window) if window else None, "methods": []}
    if window is None:
        out["skipped"] = (f"t_end = {t_end:g} is shorter than two periods (T = {p.period:g}): "
                          "no averaging window")
        return out
    for m in infos:
        adaptive = "rtol" in m["step_modes"] and m["default_mode"] == "rtol"
        if adaptive:
            step = {"rtol": s["rtol"]}
            refine = {"rtol": s["rtol"] / 100.0}
            resolution = f"adaptive, rtol = {s['rtol']:g}"
            refined = f"rtol = {s['rtol'] / 100:g}"
        else:
            dt = p.period / s["steps_per_period"]
            step = {"dt": dt}
            refine = {"dt": dt / 2.0}
            resolution = f"fixed dt = T/{s['steps_per_period']} = {dt:.4g}"
            refined = f"dt = T/{2 * s['steps_per_period']}"
        ns = [n for n in s["n"] if n >= m["min_n"]]
        common = {"method": m["name"], "t_end": t_end, "window": list(window),
                  "samples_per_period": s["samples_per_period"]}
        runs = []
        for n in ns:
            rec = pts.run("simulate", f"{m['name']} N = {n} ({resolution})", n=n,
                          **common, **step)
            r = _res(rec)
            row = {"n": n, "status": r["status"], "ok": r["ok"], "message": r.get("message"),
                   "wall_time_s": _num(r.get("wall_time_s")),
                   "inextensibility_error_max": _num(r.get("inextensibility_error_max"))}
            for q in QUANTITIES:
                row[q] = _num(r.get(q)) if r["ok"] else None
            runs.append(row)
            pts.finest[m["name"]] = rec
        floors = {"mean_speed": ZERO_SPEED / p.period, "speed_magnitude": ZERO_SPEED / p.period,
                  "displacement_window": ZERO_SPEED * (window[1] - window[0]) / p.period,
                  "end_to_end_final": None}
        conv = {q: convergence(ns, [row[q] for row in runs], m["space_order"], floors[q])
                for q in QUANTITIES}
        # time-discretisation error at the finest N
        tref = _res(pts.run("simulate", f"{m['name']} N = {ns[-1]} ({refined})", n=ns[-1],
                            **common, **refine))
        terr = {}
        for q in ("mean_speed", "speed_magnitude"):
            a, b = runs[-1][q], (_num(tref.get(q)) if tref["ok"] else None)
            if a is None or b is None:
                terr[q] = None
            elif adaptive:      # tolerance-controlled: the difference itself
                terr[q] = abs(a - b)
            else:               # error of the step h: |v(h) - v(h/2)| 2^q / (2^q - 1)
                qq = m["time_order"]
                terr[q] = abs(a - b) * 2 ** qq / (2 ** qq - 1)
        entry = {"name": m["name"], "description": m["description"],
                 "space_order": m["space_order"], "time_order": m["time_order"],
                 "adaptive": adaptive, "resolution": resolution, "refined_resolution": refined,
                 "runs": runs, "convergence": conv,
                 "time_check": {"status": tref["status"], "resolution": refined,
                                "mean_speed": _num(tref.get("mean_speed")) if tref["ok"] else None,
                                "error_estimate": terr}}
        out["methods"].append(entry)
        # checks
        bad = [f"N = {r['n']}: {r['status']}" for r in runs if not r["ok"]]
        checks.append(_check(m["name"], f"every run succeeded ({resolution})", len(bad),
                             not bad, "; ".join(bad) or f"N = {', '.join(map(str, ns))}"))
        c = conv["mean_speed"]
        checks.append(_check(
            m["name"], f"observed order of <U> in N within {ORDER_BAND} of declared "
                       f"{m['space_order']:g}", c["observed_order"], c["asymptotic"],
            c["reason"] or f"Richardson limit {c['limit']:.10g} (N = {ns[-2]}, {ns[-1]})"))
        se, te = c["error_estimate"], terr["mean_speed"]
        if c["asymptotic"] is None and te is not None:
            checks.append(_check(m["name"], "time error at finest N below the zero floor", te,
                                 te <= floors["mean_speed"],
                                 f"|<U>({resolution}) - <U>({refined})| -> {te:.3g} vs floor "
                                 f"{floors['mean_speed']:.3g} at N = {ns[-1]}"))
        elif te is not None and se is not None:
            ok = te <= max(se, REL_AGREE * abs(c["finest"] or 0.0), floors["mean_speed"])
            checks.append(_check(m["name"], "time error <= space error at finest N", te, ok,
                                 f"|<U>({resolution}) - <U>({refined})| -> {te:.3g} vs "
                                 f"Richardson error {se:.3g} at N = {ns[-1]}"))
    return out


def _collocation(pts: _Points, s: dict, checks: list) -> dict:
    rows = []
    for n in s["colloc"]:
        r = _res(pts.run("periodic", f"N = K = {n}, degree {s['degree']}", n=n, intervals=n,
                         degree=s["degree"]))
        rows.append({"n": n, "intervals": n, "status": r["status"], "ok": r["ok"],
                     "message": r.get("message"), "iterations": r.get("iterations"),
                     "constraint_violation": _num(r.get("constraint_violation")),
                     "mean_speed": _num(r.get("mean_speed")) if r["ok"] else None,
                     "speed_magnitude": _num(r.get("speed_magnitude")) if r["ok"] else None,
                     "rotation_per_period": _num(r.get("rotation_per_period")) if r["ok"] else None,
                     "work_per_period": _num(r.get("work_per_period")) if r["ok"] else None,
                     "wall_time_s": _num(r.get("total_time_s"))})
    out = {"degree": s["degree"], "rows": rows}
    for q in ("mean_speed", "speed_magnitude"):
        vals = [r[q] for r in rows]
        out[f"{q}_differences"] = [None if a is None or b is None else b - a
                                   for a, b in zip(vals, vals[1:])]
        out[q] = vals[-1]
    last = out["speed_magnitude_differences"][-1] if len(rows) > 1 else None
    out["uncertainty"] = abs(last) if last is not None else None
    out["rotation_per_period"] = rows[-1]["rotation_per_period"]
    bad = [f"N = K = {r['n']}: {r['status']}" for r in rows if not r["ok"]]
    checks.append(_check("collocation", "every level converged (Newton)", len(bad), not bad,
                         "; ".join(bad) or f"N = K = {', '.join(str(r['n']) for r in rows)}"))
    d = [x for x in out["mean_speed_differences"] if x is not None]
    if len(d) >= 2:
        scale = max(abs(out["mean_speed"] or 0.0), 1e-300)
        ok = abs(d[-1]) <= abs(d[0]) or abs(d[-1]) <= 1e-10 * scale
        checks.append(_check("collocation", "successive differences of <U> decrease",
                             abs(d[-1]), ok, f"first {abs(d[0]):.3g}, last {abs(d[-1]):.3g}"))
    return out


def _chord_factor(delta, m: int) -> float:
    r""":math:`|\sin(m\delta/2)|/(m|\sin(\delta/2)|)`: the chord of m periods over m times one
    period's chord when the swimmer turns by :math:`\delta` per period (1 for :math:`\delta=0`)."""
    if delta is None or abs(delta) < 1e-12 or m <= 1:
        return 1.0
    return abs(math.sin(m * delta / 2)) / (m * abs(math.sin(delta / 2)))


def _cross_check(ts: dict, co: dict, period: float, checks: list) -> list:
    r"""Collocation :math:`|\mathbf D|/T` vs each formulation's speed over the window.

    The quantity is the frame-independent speed ``speed_magnitude`` (both definitions of
    ``mean_speed`` project on a direction: the time-stepper on the window's mean body
    orientation, the collocation on the orbit's :math:`\mathbf e_t(0,0)`, which differ by an
    :math:`O(\varepsilon)` angle).  Uncertainty: the time-stepper's Richardson error estimate
    (plus its time-error estimate) plus the collocation's last difference."""
    rows = []
    V = co.get("speed_magnitude")
    if not ts.get("methods") or V is None:
        return rows
    m_periods = max(1, round((ts["window"][1] - ts["window"][0]) / period))
    V_w = V * _chord_factor(co.get("rotation_per_period"), m_periods)
    scale = 1.0 / period                      # one body length per period
    for m in ts["methods"]:
        c = m["convergence"]["speed_magnitude"]
        ref = c["limit"] if c["limit"] is not None else c["finest"]
        row = {"method": m["name"], "collocation": V_w, "time_stepper": ref,
               "used_limit": c["limit"] is not None, "difference": None, "uncertainty": None,
               "passed": None, "mean_speed_time_stepper": m["convergence"]["mean_speed"]["limit"]
               if m["convergence"]["mean_speed"]["limit"] is not None
               else m["convergence"]["mean_speed"]["finest"],
               "n": c["n"], "errors": [None if v is None else abs(v - V_w) for v in c["values"]]}
        if ref is None:
            row["detail"] = "no successful finest run"
            rows.append(row)
            checks.append(_check(m["name"], "cross-check |D|/T with collocation", None, False,
                                 row["detail"]))
            continue
        diff = ref - V_w
        u_ts = c["error_estimate"] if c["error_estimate"] is not None else (
            abs(c["differences"][-1]) if c["differences"] and c["differences"][-1] is not None
            else None)
        te = m["time_check"]["error_estimate"].get("speed_magnitude")
        parts = [x for x in (u_ts, te, co.get("uncertainty")) if x is not None]
        u = sum(parts) if parts else None
        rel = abs(diff) <= REL_AGREE * max(abs(ref), abs(V_w))
        zero = max(abs(ref), abs(V_w)) <= ZERO_SPEED * scale
        passed = (u is not None and abs(diff) <= CROSS_FACTOR * u) or rel or zero
        row.update(difference=diff, uncertainty=u, passed=bool(passed))
        how = "Richardson limit" if row["used_limit"] else "finest N (no limit)"
        row["detail"] = (f"{how} {ref:.10g} vs collocation {V_w:.10g}: diff {diff:.3g}, "
                         f"uncertainty {u:.3g}" if u is not None else f"{how}: no uncertainty")
        if zero:
            row["detail"] += "; both below 1e-6 body lengths per period (non-swimmer)"
        rows.append(row)
        checks.append(_check(m["name"], f"cross-check |D|/T with collocation "
                                        f"(|diff| <= {CROSS_FACTOR:g} x uncertainty)",
                             diff, passed, row["detail"]))
    return rows


def _amplitude_sweep(pts: _Points, s: dict, lin: dict, checks: list) -> dict:
    from ..diagnostics import fit_order

    n = s["sweep_n"]
    Ulin = lin.get("mean_speed_converged")
    out = {"n": n, "intervals": n, "degree": s["degree"], "linear_mean_speed": Ulin,
           "non_swimmer": lin.get("non_swimmer", False), "rows": [], "exponent": None}
    for eps in s["eps"]:
        r = _res(pts.run("periodic", f"amplitude eps = {eps:g} (N = K = {n})", eps=eps, n=n,
                         intervals=n, degree=s["degree"]))
        U = _num(r.get("mean_speed")) if r["ok"] else None
        row = {"eps": eps, "status": r["status"], "ok": r["ok"], "mean_speed": U,
               "speed_magnitude": _num(r.get("speed_magnitude")) if r["ok"] else None,
               "ratio": None, "remainder": None}
        if U is not None and not out["non_swimmer"] and Ulin is not None:
            row["ratio"] = U / eps ** 2
            row["remainder"] = abs(U / eps ** 2 - Ulin)
        out["rows"].append(row)
    bad = [f"eps = {r['eps']:g}: {r['status']}" for r in out["rows"] if not r["ok"]]
    checks.append(_check("amplitude sweep", "every amplitude converged", len(bad), not bad,
                         "; ".join(bad) or f"N = K = {n}"))
    if out["non_swimmer"]:
        out["skipped"] = "linear <U> is zero (a non-swimmer at second order): no ratio"
        checks.append(_check("amplitude sweep", "U/eps^2 -> <U>_lin", None, None,
                             out["skipped"]))
        return out
    good = [r for r in out["rows"] if r["remainder"] is not None]
    if len(good) >= 2:
        q = fit_order([r["eps"] for r in good], [r["remainder"] for r in good],
                      floor=1e-12 * abs(Ulin))
        out["exponent"] = _num(q)
        first = good[0]
        out["smallest_eps_relative_deviation"] = first["remainder"] / abs(Ulin)
        checks.append(_check("amplitude sweep", "|U/eps^2 - <U>_lin| ~ eps^q, q within "
                             f"{ORDER_BAND} of 2 (Thm. thm:swimming)", out["exponent"],
                             out["exponent"] is not None and abs(out["exponent"] - 2) <= ORDER_BAND,
                             f"least-squares fit over eps = "
                             f"{', '.join(format(r['eps'], 'g') for r in good)}; relative deviation "
                             f"{first['remainder'] / abs(Ulin):.3g} at eps = {first['eps']:g}"))
    return out


def _snapshots(pts: _Points, ts: dict, n_shapes: int = 8) -> dict | None:
    """Shapes of the finest ``method_a`` run over its last period, and the basepoint path
    (thinned to at most 400 points)."""
    import numpy as np

    rec = pts.finest.get("method_a")
    arr = rec.arrays if rec is not None and rec.ok else None
    if arr is None or "X" not in arr:
        return None
    p = pts.problem
    n = rec.params["n"]
    t, X = np.asarray(arr["t"]), np.asarray(arr["X"])
    t0 = t[-1] - p.period
    idx = np.unique(np.searchsorted(t, t0 + p.period * np.arange(n_shapes) / n_shapes))
    idx = idx[idx < t.size]
    thin = max(1, t.size // 400)
    return {"method": "method_a", "n": n, "t": t[idx].tolist(),
            "shapes": [X[i].tolist() for i in idx],
            "path_t": t[::thin].tolist(), "path": X[::thin, 0, :].tolist()}


# --------------------------------------------------------------------------------------------
# entry point
# --------------------------------------------------------------------------------------------
def compute_problem_report(problem: str, *, quick: bool = True, store=None,
                           overrides: dict | None = None, progress=None,
                           _levels: dict | None = None) -> dict:
    r"""Every number of the verification report of one problem.

    Parameters
    ----------
    problem : str
        A problem file ``*.toml`` (or a registry case name).
    quick : bool
        :data:`QUICK` ladders (N = 16, 32, 64; dt = T/400; collocation N = K = 16, 24, 32;
        eps = 0.1, 0.2, 0.4) or :data:`FULL` (N = 25..200; dt = T/800; N = K = 16, 32, 48;
        eps = 0.05..0.8).
    store : ResultStore, path or None
        Sweep store for caching (``None``: compute without storing).
    overrides : dict, optional
        ``gamma``, ``omega``, ``amplitude``, ``constants.NAME``.
    progress : callable(str), optional
        Called before every run with a one-line label.
    _levels : dict, optional
        Private: replace entries of the settings (tests use tiny ladders).

    Returns
    -------
    dict
        ``problem``, ``settings``, ``linear``, ``time_stepping``, ``collocation``,
        ``cross_check``, ``amplitude_sweep``, ``snapshots``, ``checks``, ``runs``,
        ``wall_time_s``; JSON-able (non-finite numbers are ``None``).
    """
    t0 = time.perf_counter()
    s = settings(quick, _levels)
    pts = _Points(problem, overrides, store, progress)
    p = pts.problem
    checks: list = []
    fp = p.fingerprint()
    fps = {c: pts.fingerprint(c) for c in ("linear", "simulate", "periodic")}
    checks.append(_check("problem", "store points hash to the problem's fingerprint",
                         None, all(v == fp for v in fps.values()),
                         f"fingerprint {fp[:12]}"))
    data = {"problem": p.to_dict() | {"default_t_end": p.default_t_end,
                                      "default_window": list(p.default_window() or []) or None,
                                      "spec": str(problem)},
            "overrides": dict(overrides or {}), "quick": bool(quick), "settings": s}
    data["linear"] = _linear(pts, s, checks)
    data["time_stepping"] = _time_stepping(pts, s, checks, progress)
    data["collocation"] = _collocation(pts, s, checks)
    data["cross_check"] = _cross_check(data["time_stepping"], data["collocation"], p.period,
                                       checks)
    data["amplitude_sweep"] = _amplitude_sweep(pts, s, data["linear"], checks)
    data["snapshots"] = _snapshots(pts, data["time_stepping"])
    data["checks"] = checks
    data["runs"] = pts.runs
    data["wall_time_s"] = time.perf_counter() - t0
    return jsonable(data)
