r"""The verification battery of a time-stepping formulation, as a library function.

:func:`check_formulation` runs every check below on a :class:`~rftbench.formulations.Formulation`
subclass (a built-in, a plugin, or a class a plugin author is writing) and returns a
:class:`VerificationMatrix`: one row per check, with the measured value, PASS/FAIL and the
numbers behind it.  ``rftbench verify --method NAME`` prints it; a plugin author calls it from
their own pytest::

    from rftbench.testing import check_formulation

    def test_my_formulation():
        m = check_formulation(MyFormulation, quick=True)
        assert m.passed, m.to_text()

The checks use only the formulation's *declared* data -- ``space_order``, ``time_order``,
``step_modes`` and its :class:`~rftbench.formulations.Tuning` (the N, dt and rtol ladders) --
so a wrong declaration fails.  A solver failure or an exception raised inside the formulation is
a FAIL row of the check it happened in, never a crash of the battery.

Checks (GUIDE Sec. 4 conventions: orders by least-squares over >= 4 refinements within
+-``ORDER_WINDOW``; tolerances in units of the tolerance or of a measured discretisation error)

``space order``
    Appendix wave test (``app:num``), :math:`\mathbf X(\cdot,0.17)`: successive differences
    :math:`\max|\mathbf X_N-\mathbf X_{2N}|` over the ``ns`` ladder (``ns_quick`` in quick
    mode).  The time error is held below the space error: tolerance-driven methods at
    ``rtol_fine``; fixed-step ones couple the step to N, :math:`\Delta t\propto N^{-p/q}`, so
    :math:`C_1N^{-p}+C_2\Delta t^q\propto N^{-p}`.
``time order`` (fixed step)
    Wave test, N = 32, the ``dts`` ladder: successive differences of the curvature at t = 0.17
    (the shape forgets the initial layer at rate :math:`\lambda_1`; positions of the
    tangent-angle schemes keep a step-dependent rigid offset from it, see
    ``tests/verification/test_formulations.py``), as the report's time study.
``tolerance proportionality`` (tolerance-driven)
    Case 6, N = 32, observed displacement :math:`x_0(10)-x_0(5)` (as the report): the error
    against ``rtol = 1e-12`` is <= 50 rtol at every ``rtols`` value and its least-squares slope
    against rtol lies in ``TOL_PROP``.
``passive energy decay``, ``decay rate``
    Semicircle, :math:`\kappa_0\equiv0`, N = ``Tuning.ns_decay`` (default 16..128): :math:`G=\frac12\int\kappa^2` never
    increases (eq. ``Theta_energy``); its decay rate on :math:`t\in[0.01,0.02]` converges at
    >= the declared space order (observed from successive differences of the rates, not from
    their distance to the known limit, which would make an extrapolation with it exact by
    construction) and its Richardson limit with the declared order is :math:`2\lambda_1` within 2e-3 plus the fixed-step bias
    (:math:`\lambda_1\Delta t/2` for order 1, :math:`(\lambda_1\Delta t)^q`; dt = 1e-5, quick
    4e-5).
``energy identity``
    Passive, compatible shape, N = ``Tuning.ns_energy`` (default 32, 64, 128): the residual of
    :math:`dG/dt+D=0` (eq. ``energy``, :func:`rftbench.diagnostics.energy_identity_residual`)
    decays at >= the declared space order.  A formulation declaring ``energy_identity_exact``
    (its discrete identity holds to round-off for the energy the diagnostic evaluates) is held
    to the opposite: the residual is the diagnostic's time-sampling floor, independent of N
    (max/min <= ``EXACT_FLAT``) and falling to <= ``EXACT_FALL`` of itself with
    ``EXACT_DENSER``-fold denser samples.
``rigid motion``, ``mirror``, ``reversal``
    :func:`rftbench.diagnostics.transformed_problem` on the wave test to t = 0.05, N = 16: the
    rigid motion and the mirror image agree to 100x the solver tolerance (relative); the reversal
    :math:`s\to1-s` too, or (a scheme that does not commute with the renumbering) its defect is
    at most the N-vs-2N difference and converges at the declared rate (:func:`_reversal_check`).
``inextensibility``
    :math:`\max|\,|\mathbf X_{i+1}-\mathbf X_i|N-1|` over the space-order runs <= ``INEXT_TOL``.
``linear limit``
    Case 6 with :math:`\varepsilon\kappa_0`, :math:`\varepsilon=0.4,\dots,0.025` (halving): the
    mean speed over :math:`t\in[0.1,1.1]` divided by :math:`\varepsilon^2` tends to the linear
    :math:`\langle U\rangle` (Thm. ``thm:swimming``) with remainder exponent 2 +- 0.15 (LS fit of
    the four successive differences, which must have one sign); the Richardson value agrees
    with the intercept of the least-squares fit :math:`a+C\varepsilon^2+D\varepsilon^4` within
    ``RICHARDSON_AGREE`` of its own step (:func:`_linear_limit_check`), and with the linear
    theory within 3x the estimated discretisation error (of the amplitude-1 runs below: N vs
    N/2, and dt vs 2dt for fixed step) plus 1e-4 relative.
``periodic orbit``, ``method_a converged``
    Case 6: the mean swimming speed over :math:`t\in[0.1,1.1]` (after the transient), Richardson-
    extrapolated in N with the declared order (N/2, N = ``Tuning.n_swim``, quick
    ``n_swim_quick``), agrees with the periodic orbit by collocation
    (:func:`rftbench.api.periodic_orbit`, uncertainty = its difference between two grids) and
    with ``method_a``'s converged value computed in-run (N = 64, 128 at rtol 1e-10, Richardson),
    within 3x the combined error estimates.  Default N = 64 (quick: 16); fixed step ``dt_swim`` (quick:
    2 ``dt_swim``).
Spectral methods (``space_order = inf``, :meth:`Formulation.is_spectral`; arithmetic
``Tuning.ladder``): no algebraic order and no Richardson extrapolation -- the finest value is
the limit and its last difference the error estimate.  ``space order``: errors
:math:`\max|\mathbf X_N-\mathbf X_{N_{max}}|` at the nodes common to the ladder, least-squares
rate of :math:`\log e` vs N >= ``SPECTRAL_RATE`` over >= 4 points above the tolerance floor
(``TOL_PROP_FACTOR`` rtol_fine), decreasing there.  ``decay rate``: the finest rate within 2e-3
of :math:`2\lambda_1` and its last difference at the tolerance floor (<= 3x its change when
rtol is tightened ``FLOOR_TIGHTEN``-fold, or 1e-9 relative).  ``energy identity``: the
residual's part due to the formulation, :math:`\max_t|r_N-r^*_N|` with :math:`r^*_N` the
residual of the finest (``ns_energy[-1]``) solution seen through the same N-node diagnostic
(whose own quadrature and sampling error is second order in 1/N and in the sample spacing,
:func:`rftbench.diagnostics.dissipation`), is at the tolerance floor at the second-finest N
(<= 3x the change of :math:`r_N` under rtol/``FLOOR_TIGHTEN``, or 1e-9); swimming: estimate
:math:`|U_N-U_{N/2}|+|U(\text{rtol})-U(10\,\text{rtol})|`.  ``inextensibility`` uses the
formulation's own curve when it reports one (``RawSolution.stretch``).
``reference solutions``
    Hook: :func:`register_reference_check` adds checks against certified reference solutions
    (issue 11, Sec. 1); none are registered by this module.
"""
from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from . import diagnostics as dg
from ._util import InputError, jsonable
from .cases import get_case
from .eigen import eigenvalues
from .formulations import FORMULATIONS, Formulation
from .linear.theory import LinearPeriodicSolution
from .model import Forcing, Harmonic, Params, Poly, Shape, straight

__all__ = ["Check", "VerificationMatrix", "check_formulation", "CHECKS", "ORDER_WINDOW",
           "end_vanishing_forcing", "compatible_shape", "register_reference_check",
           "REFERENCE_CHECKS", "resolve_formulation"]

ORDER_WINDOW = 0.15
FLOOR = 1e-12              # successive differences below this are round-off
TOL_PROP = (0.75, 1.25)    # window of the slope of error vs rtol
TOL_PROP_FACTOR = 50.0     # error <= 50 rtol
RTOL_REF = 1e-12           # reference tolerance of the tolerance-proportionality check
#: inextensibility: tangent-angle schemes are inextensible by construction (round-off); a
#: tension DAE holds it to its Newton tolerance (method_b: steps <= 1e-10 in length, times N)
INEXT_TOL = 1e-8
T_WAVE = 0.17
N_TIME = 32               # N of the time-order study (Tuning.dts: steps over [0, 0.17])
#: spectral methods (``space_order = inf``): the least-squares rate b of e ~ exp(-b N) the space
#: study must at least show.  An algebraic order p looks like b ~ p ln(N2/N1)/(N2 - N1) on a
#: ladder N1..N2: on 8..24, b >= 0.5 needs p >= 7.3 (spectral_ct measured 1.05)
SPECTRAL_RATE = 0.5
#: spectral methods: errors at or below TOL_PROP_FACTOR rtol_fine (the bound the tolerance-
#: proportionality check verifies) are at the tolerance floor and are dropped from fits
#: (:func:`_spectral_floor`); the floors of the decay rate and the energy identity are 3x the
#: change of the quantity when rtol is divided by FLOOR_TIGHTEN
FLOOR_TIGHTEN = 100.0
#: case 6 swimming runs: one period after the transient (e^{-lambda_1 t} ~ e^{-50} at t = 0.1)
SWIM_T, SWIM_WINDOW = 1.1, (0.1, 1.1)
#: energy identity of a formulation that declares it exact: the residual's spread over N
#: (max/min) and its fall when the samples are EXACT_DENSER times denser
EXACT_FLAT, EXACT_DENSER, EXACT_FALL = 2.0, 4, 0.5


@dataclass(frozen=True)
class Check:
    """One row of the matrix: ``check`` (name), ``value`` (the measured number), ``passed`` and
    ``detail`` (the numbers behind it and the pass criterion)."""

    check: str
    value: float
    passed: bool
    detail: str

    def as_dict(self) -> dict:
        return {"check": self.check, "value": self.value, "passed": bool(self.passed),
                "detail": self.detail}


@dataclass(frozen=True)
class VerificationMatrix:
    """The battery's result for one formulation; ``passed`` is True when every row passed."""

    method: str
    quick: bool
    rows: tuple
    wall_time_s: float
    declared: dict
    tuning: dict

    @property
    def passed(self) -> bool:
        return all(r.passed for r in self.rows)

    @property
    def failed(self) -> list:
        """Names of the failed checks."""
        return [r.check for r in self.rows if not r.passed]

    def __iter__(self):
        return iter(self.rows)

    def __len__(self):
        return len(self.rows)

    def row(self, name: str) -> Check:
        for r in self.rows:
            if r.check == name:
                return r
        raise KeyError(name)

    def to_dict(self) -> dict:
        return jsonable({"method": self.method, "quick": self.quick, "passed": self.passed,
                         "n_checks": len(self.rows), "n_failed": len(self.failed),
                         "failed": self.failed, "wall_time_s": self.wall_time_s,
                         "declared": self.declared, "tuning": self.tuning,
                         "rows": [r.as_dict() for r in self.rows]})

    def to_text(self) -> str:
        lines = [f"{self.method}: {len(self.rows) - len(self.failed)}/{len(self.rows)} passed"]
        lines += [f"  {'PASS' if r.passed else 'FAIL'}  {r.check}: {_g(r.value)}  ({r.detail})"
                  for r in self.rows]
        return "\n".join(lines)

    def to_markdown(self) -> str:
        out = [f"### `{self.method}` ({'quick' if self.quick else 'full'}): "
               f"{len(self.rows) - len(self.failed)}/{len(self.rows)} passed", "",
               "| check | value | verdict | detail |", "|---|---|---|---|"]
        out += [f"| {r.check} | {_g(r.value)} | {'PASS' if r.passed else '**FAIL**'} | "
                f"{r.detail.replace('|', '/')} |" for r in self.rows]
        return "\n".join(out) + "\n"


def _g(x, p=4) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return f"{x:.{p}g}"


def _gs(vals, p=2) -> str:
    return ", ".join(str(v) if isinstance(v, (int, np.integer)) else _g(float(v), p)
                     for v in vals)


class _Failed(Exception):
    """A solve of the battery failed (its message becomes the row's detail)."""


# ------------------------------------------------------------------------- problems
def end_vanishing_forcing() -> Forcing:
    r"""An active forcing vanishing with its s-derivative at both ends,
    :math:`\kappa_0=30\,s^2(1-s)^2\cos2\pi t-60\,s^2(1-s)^2(s-\tfrac12)\sin2\pi t`."""
    p = Poly((0.0, 0.0, 1.0, -2.0, 1.0))                  # s^2 (1-s)^2
    q = Poly((0.0, 0.0, -0.5, 2.0, -2.5, 1.0))            # s^2 (1-s)^2 (s - 1/2)
    return Forcing((Harmonic(1, 30.0 * p, 60.0 * q),), 2 * math.pi, "end-vanishing")


def compatible_shape(a: float = 20.0) -> Shape:
    r""":math:`\kappa_{in}=a\,s^2(1-s)^2` (:math:`\kappa=\kappa_s=0` at the ends: compatible with
    the torque-free boundary conditions, so no initial layer spoils time orders)."""
    return Shape(Poly((0.0, 0.0, 0.0, a / 3, -a / 2, a / 5)), (0.0, 0.0), "compatible")


def _solve(cls, n, params, forcing, shape, t_end, t_eval, **kw):
    tr = cls(n, params, forcing).solve(shape, (0.0, t_end), t_eval=t_eval, **kw)
    if not tr.success:
        raise _Failed(f"solve failed at N={n}, {_ctrl(kw)}: {tr.message}")
    return tr


def _ctrl(kw) -> str:
    return ", ".join(f"{k} {v:.3g}" for k, v in kw.items() if v is not None)


def _fine_kw(cls, tun) -> dict:
    """Step control of the generic checks: the adaptive path where there is one (the default
    and the faster at equal accuracy), else ``dt_fine``."""
    return {"rtol": tun.rtol_fine} if "rtol" in cls.step_modes else {"dt": tun.dt_fine}


def _fit(h, err):
    """LS slope of log err vs log h dropping round-off points; (slope, n_used)."""
    err = np.asarray(err, float)
    used = int(np.sum(np.isfinite(err) & (err > FLOOR)))
    return dg.fit_order(h, err, floor=FLOOR), used


# --------------------------------------------------------------------------- checks
def _spectral_floor(tun) -> float:
    return TOL_PROP_FACTOR * float(tun.rtol_fine or RTOL_REF)


def _common_nodes(X, n, m):
    """Node positions of an N-node solution at s = k/m (m divides N)."""
    return X[:: n // m]


def _check_space(cls, tun, quick, state):
    c = get_case("wave")
    ns = tun.ns_quick if quick else tun.ns
    if cls.is_spectral():
        return _check_space_spectral(cls, tun, ns, c, state)
    p = float(cls.space_order)
    Xs, inext = [], []
    for n in ns:
        if "rtol" in cls.step_modes:
            kw = {"rtol": tun.rtol_fine}
        else:
            q = float(cls.time_order or 1.0)
            kw = {"dt": T_WAVE / math.ceil(50 * (n / 16) ** (p / q))}
        tr = _solve(cls, n, c.params, c.forcing, c.shape, T_WAVE, [0.0, T_WAVE / 2, T_WAVE], **kw)
        Xs.append(tr.X[-1])
        inext.append(dg.inextensibility_error(tr))
    d = [float(np.max(np.abs(a - b[::2]))) for a, b in zip(Xs[:-1], Xs[1:])]
    slope, used = _fit(ns[:-1], d)
    order = -slope
    ok = used >= 4 and abs(order - p) <= ORDER_WINDOW
    state["inext"] = (inext, ns)
    ctrl = (f"rtol {tun.rtol_fine:g}" if "rtol" in cls.step_modes
            else "dt = 0.17/ceil(50 (N/16)^(p/q))")
    return [Check("space order", order, ok,
                  f"declared {p:g}; wave test X(s,0.17), LS slope of max|X_N - X_2N| over "
                  f"N = {ns[0]}..{ns[-1]} ({used} differences >= 4 needed): {_gs(d)}; {ctrl}; "
                  f"window +-{ORDER_WINDOW}")]


def _check_space_spectral(cls, tun, ns, c, state):
    """Space study of a spectral method (module docstring): errors against the finest N."""
    kw = _fine_kw(cls, tun)
    m = math.gcd(*ns)
    Xs, inext = [], []
    for n in ns:
        tr = _solve(cls, n, c.params, c.forcing, c.shape, T_WAVE, [0.0, T_WAVE / 2, T_WAVE], **kw)
        Xs.append(_common_nodes(tr.X[-1], n, m))
        inext.append(dg.inextensibility_error(tr))
    e = [float(np.max(np.abs(a - Xs[-1]))) for a in Xs[:-1]]
    floor = _spectral_floor(tun)
    b, used, mono = dg.geometric_rate(ns[:-1], e, floor)
    ok = used >= 4 and b >= SPECTRAL_RATE and mono
    state["inext"] = (inext, ns)
    return [Check("space order", b, bool(ok),
                  f"declared inf (spectral): wave test X(s,0.17) at s = k/{m}, errors max|X_N - "
                  f"X_{ns[-1]}| at N = {_gs(ns[:-1])}: {_gs(e)} ({_ctrl(kw)}); LS rate b of log e "
                  f"vs N over the {used} errors above the floor {floor:.0e} (>= 4 needed): "
                  f"required b >= {SPECTRAL_RATE} and decreasing ({'yes' if mono else 'no'}); "
                  f"error estimate of N = {ns[-1]}: its last difference {e[-1]:.1e}")]


def _check_inext(cls, tun, quick, state):
    if "inext" not in state:
        raise _Failed("no space-order runs to measure it on")
    e, ns = state["inext"]
    if cls.is_spectral():
        e_all, e = e, e[-1]
        return [Check("inextensibility", e, bool(e <= INEXT_TOL),
                      f"spectral: the defect of the formulation's curve (RawSolution.stretch, else "
                      f"the chain measure) decays with the space error: {_gs(e_all)} over the "
                      f"space-order runs N = {_gs(ns)}; required at N = {ns[-1]} <= "
                      f"{INEXT_TOL:g}")]
    e = max(e)
    return [Check("inextensibility", e, bool(e <= INEXT_TOL),
                  f"max_(t,i) ||X_i+1 - X_i| N - 1| over the space-order runs "
                  f"(N = {ns[0]}..{ns[-1]}); required <= {INEXT_TOL:g}")]


def _check_time(cls, tun, quick, state):
    if "dt" not in cls.step_modes:
        return []
    q = cls.time_order
    c = get_case("wave")
    kap = []
    for dt in tun.dts:
        tr = _solve(cls, N_TIME, c.params, c.forcing, c.shape, T_WAVE, [0.0, T_WAVE], dt=dt)
        kap.append(tr.raw.kappa[-1])
    d = [float(np.max(np.abs(a - b))) for a, b in zip(kap[:-1], kap[1:])]
    slope, used = _fit(tun.dts[:-1], d)
    ok = q is not None and used >= 4 and abs(slope - q) <= ORDER_WINDOW
    return [Check("time order (fixed step)", slope, ok,
                  f"declared {q}; wave test, N = {N_TIME}: LS slope of max|kappa_dt - "
                  f"kappa_dt/2| at t = 0.17 over dt = {_gs(tun.dts)}: {_gs(d)}; "
                  f"window +-{ORDER_WINDOW}")]


def _check_tolerance(cls, tun, quick, state):
    if "rtol" not in cls.step_modes:
        return []
    c = get_case("6")
    n, te = 32, np.linspace(5.0, 10.0, 2)
    ref = _solve(cls, n, c.params, c.forcing, c.shape, 10.0, te, rtol=RTOL_REF)
    dref = ref.X[-1, 0, 0] - ref.X[0, 0, 0]
    errs = []
    for rtol in tun.rtols:
        tr = _solve(cls, n, c.params, c.forcing, c.shape, 10.0, te, rtol=rtol)
        errs.append(abs(tr.X[-1, 0, 0] - tr.X[0, 0, 0] - dref))
    units = [e / r for e, r in zip(errs, tun.rtols)]
    slope, used = _fit(tun.rtols, errs)
    ok = max(units) <= TOL_PROP_FACTOR and used >= 4 and TOL_PROP[0] <= slope <= TOL_PROP[1]
    return [Check("tolerance proportionality", slope, bool(ok),
                  f"case 6 x0(10) - x0(5), N = {n}: error vs rtol = {RTOL_REF:g} at rtol = "
                  f"{_gs(tun.rtols)}: {_gs(errs)}, in units of rtol {_gs(units)} (required <= "
                  f"{TOL_PROP_FACTOR:g}); LS slope of error vs rtol required in "
                  f"[{TOL_PROP[0]}, {TOL_PROP[1]}]")]


def _check_decay(cls, tun, quick, state):
    c = get_case("semicircle")
    lam1 = float(eigenvalues(1)[0])
    te = np.linspace(0.0, 0.02, 81)
    dt = 4e-5 if quick else 1e-5
    kw = {"rtol": tun.rtol_fine} if "rtol" in cls.step_modes else {"dt": dt}
    ns = tun.ns_decay
    late = te >= 0.01

    def rate(n, kw):
        tr = _solve(cls, n, c.params, c.forcing, c.shape, te[-1], te, **kw)
        G = dg.elastic_energy(tr)
        return float(-np.polyfit(te[late], np.log(G[late]), 1)[0]), G

    rates, worst = [], 0.0
    for n in ns:
        r, G = rate(n, kw)
        worst = max(worst, float(np.max(np.diff(G)) / G[0]))
        rates.append(r)
    rows = [Check("passive energy decay", worst, bool(worst <= 1e-12),
                  f"semicircle, kappa0 = 0, N = {_gs(ns)}, {_ctrl(kw)}: max_k (G_k+1 - G_k)/G_0 "
                  f"over 81 samples on [0, 0.02]; required <= 1e-12 (non-increasing)")]
    if cls.is_spectral():
        tight = rate(ns[-1], {"rtol": kw["rtol"] / FLOOR_TIGHTEN})[0]
        floor = max(3.0 * abs(tight - rates[-1]), 1e-9 * abs(rates[-1]))
        last = abs(rates[-1] - rates[-2])
        rel = rates[-1] / (2 * lam1) - 1.0
        ok = abs(rel) <= 2e-3 and last <= floor
        rows.append(Check("decay rate vs 2 lambda_1", rel, bool(ok),
                          f"spectral: relative error of the finest rate (no extrapolation) of G on "
                          f"[0.01, 0.02]: rates {_gs(rates, 9)} at N = {_gs(ns)}, 2 lambda_1 = "
                          f"{2 * lam1:.9g}; required |rel| <= 2e-3 and the last difference "
                          f"{last:.2e} at the tolerance floor <= {floor:.2e} (3 x the change "
                          f"{abs(tight - rates[-1]):.1e} at rtol/{FLOOR_TIGHTEN:g}, or 1e-9 rel)"))
        return rows
    # observed order from the successive differences of the rates (not from their distance to
    # the known limit, which would make the extrapolation exact by construction)
    d = np.abs(np.diff(rates))
    slope, used = _fit(ns[:-1], d)
    observed = -slope
    p = float(cls.space_order)
    extrap = dg.richardson(rates[-2], rates[-1], p)      # with the declared order
    bias = 0.0
    if "rtol" not in cls.step_modes:
        q = float(cls.time_order or 1.0)
        bias = lam1 * dt / 2 if q == 1 else (lam1 * dt) ** q
    rel = extrap / (2 * lam1) - 1.0
    ok = used >= 3 and observed >= p - ORDER_WINDOW and abs(rel) <= 2e-3 + bias
    rows.append(Check("decay rate vs 2 lambda_1", rel, bool(ok),
                      f"relative error of the Richardson limit (declared order) of the decay rate "
                      f"of G on [0.01, 0.02]: rates {_gs(rates, 6)} at N = {_gs(ns)}, "
                      f"2 lambda_1 = {2 * lam1:.6g}; order observed from the rates' successive "
                      f"differences {observed:.3g} (required >= {p - ORDER_WINDOW:g}); required "
                      f"|rel| <= 2e-3 + time bias {bias:.2g}"))
    return rows


def _check_energy_identity(cls, tun, quick, state):
    params, f = Params(), Forcing((), 2 * math.pi, "0")
    shape = compatible_shape(20.0)
    te = np.linspace(0.0, 0.004, 161)
    kw = ({"rtol": 1e-11} if "rtol" in cls.step_modes
          else {"dt": (te[1] - te[0]) / (2 if quick else 8)})
    ns = tun.ns_energy
    if cls.is_spectral():
        return _check_energy_spectral(cls, ns, params, f, shape, te, kw)
    res = []
    for n in ns:
        tr = _solve(cls, n, params, f, shape, te[-1], te, **kw)
        res.append(float(np.max(np.abs(dg.energy_identity_residual(tr)[2:-2]))))
    if cls.energy_identity_exact:
        return [_check_energy_exact(cls, ns, res, params, f, shape, te, kw)]
    slope, used = _fit([1.0 / n for n in ns], res)
    p = float(cls.space_order)
    ok = used >= 3 and slope >= p - ORDER_WINDOW
    return [Check("energy identity", slope, bool(ok),
                  f"passive, compatible shape, {_ctrl(kw)}: max residual of dG/dt + D = 0 "
                  f"relative to max D, at N = {_gs(ns)}: {_gs(res)}; LS order required >= "
                  f"{p - ORDER_WINDOW:g} (declared space order - {ORDER_WINDOW})")]


def _check_energy_exact(cls, ns, res, params, f, shape, te, kw):
    """Energy identity of a formulation that declares its discrete identity exact
    (``energy_identity_exact``): what is left of the diagnostic's residual is its own time-
    sampling floor, so it must not depend on N (max/min over ``ns`` <= ``EXACT_FLAT``) and must
    fall when the samples are ``EXACT_DENSER`` times denser (to <= ``EXACT_FALL`` of the
    coarse value at N = ``ns[0]``).  A discretisation error shows as a residual that decays in
    N and does not fall with the sampling: it fails both."""
    te2 = np.linspace(te[0], te[-1], EXACT_DENSER * (te.size - 1) + 1)
    tr = _solve(cls, ns[0], params, f, shape, te2[-1], te2, **kw)
    dense = float(np.max(np.abs(dg.energy_identity_residual(tr)[2:-2])))
    flat, fall = max(res) / min(res), dense / res[0]
    ok = flat <= EXACT_FLAT and fall <= EXACT_FALL
    return Check("energy identity", max(res), bool(ok),
                 f"declared exact (energy_identity_exact); passive, compatible shape, "
                 f"{_ctrl(kw)}: max residual of dG/dt + D = 0 relative to max D at N = "
                 f"{_gs(ns)}: {_gs(res)}, max/min {flat:.2f} (required <= {EXACT_FLAT:g}: no "
                 f"N-dependence); at N = {ns[0]} with {EXACT_DENSER}x denser samples "
                 f"{dense:.2g}, {fall:.2f} of the coarse value (required <= {EXACT_FALL:g}: "
                 f"the sampling floor)")


def _subsampled(tr, n):
    """The trajectory ``tr`` seen at the N + 1 uniform nodes of a coarser N (N divides tr.n;
    curvature samples on the uniform nodes, ends included)."""
    k = tr.n // n
    raw = tr.raw
    sub = dataclasses.replace(raw, X=raw.X[:, ::k], kappa=raw.kappa[:, ::k],
                              s_kappa=raw.s_kappa[::k], stretch=None)
    return dataclasses.replace(tr, n=n, raw=sub)


def _check_energy_spectral(cls, ns, params, f, shape, te, kw):
    """Energy identity of a spectral method (module docstring): the formulation's part of the
    residual at the second-finest N against the tolerance floor."""
    trs = [_solve(cls, n, params, f, shape, te[-1], te, **kw) for n in ns]
    fine = trs[-1]
    if not np.allclose(fine.raw.s_kappa, np.linspace(0.0, 1.0, fine.n + 1)):
        raise _Failed("spectral energy check needs curvature samples on the uniform nodes")

    def resid(tr):
        return dg.energy_identity_residual(tr)[2:-2]

    raw_res = [float(np.max(np.abs(resid(tr)))) for tr in trs]
    own = [float(np.max(np.abs(resid(tr) - resid(_subsampled(fine, tr.n))))) for tr in trs[:-1]]
    n2 = ns[-2]
    tight = _solve(cls, n2, params, f, shape, te[-1], te, rtol=kw["rtol"] / FLOOR_TIGHTEN)
    dtol = float(np.max(np.abs(resid(tight) - resid(trs[-2]))))
    floor = max(3.0 * dtol, 1e-9)
    ok = own[-1] <= floor
    return [Check("energy identity", own[-1], bool(ok),
                  f"spectral; passive, compatible shape, {_ctrl(kw)}: max residual of dG/dt + D "
                  f"= 0 relative to max D at N = {_gs(ns)}: {_gs(raw_res)} (the diagnostic's "
                  f"second-order quadrature/sampling error); the formulation's part max|r_N - "
                  f"r*_N| (r*_N: the N = {ns[-1]} solution through the N-node diagnostic): "
                  f"{_gs(own)}; required at N = {n2} <= the tolerance floor {floor:.1e} (3 x "
                  f"the change {dtol:.1e} at rtol/{FLOOR_TIGHTEN:g}, or 1e-9)")]


#: amplitudes of the linear-limit check (five: four successive differences for the fit)
LINEAR_EPS = (0.4, 0.2, 0.1, 0.05, 0.025)
REVERSAL_NS = {False: (16, 32, 64, 128), True: (8, 12, 16, 20)}   # algebraic, spectral


def _reversal_check(cls, c, kw, tol, dev, scale, base, name, T):
    r"""Reversal :math:`s\to1-s`: exact to the tolerance (``dev <= 100 tol max|X|``, a scheme
    that commutes with the renumbering), or a discretisation defect: at most the N-vs-2N
    difference at N = 16 and converging at the declared rate on ``REVERSAL_NS`` -- least-squares
    order within +-``ORDER_WINDOW`` of ``space_order`` (algebraic) or geometric rate
    >= ``SPECTRAL_RATE``, decreasing at every step (spectral)."""
    head = f"wave test to t = {T}, N = 16, {_ctrl(kw)}: max node deviation from the reversed solution"
    if dev <= 100 * tol * scale:
        return Check(name, dev, True, f"{head} {dev:.2e}; exact: <= 100 x {tol:g} x max|X|")
    disc = float(np.max(np.abs(base[16] - base[32][::2])))
    spec = cls.is_spectral()
    ns = REVERSAL_NS[spec]
    shape, forcing, expect = dg.transformed_problem(c.shape, c.forcing, "reverse")
    devs = []
    for n in ns:
        a = _solve(cls, n, c.params, c.forcing, c.shape, T, [0.0, T], **kw).X[-1]
        b = _solve(cls, n, c.params, forcing, shape, T, [0.0, T], **kw).X[-1]
        devs.append(float(np.max(np.abs(b - expect(a)))))
    if spec:
        rate = -float(np.polyfit(ns, np.log(devs), 1)[0])
        conv = rate >= SPECTRAL_RATE and all(e2 < e1 for e1, e2 in zip(devs, devs[1:]))
        how = f"geometric rate {rate:.3g} (required >= {SPECTRAL_RATE}, decreasing)"
    else:
        order = -dg.fit_order(ns, devs)
        conv = abs(order - cls.space_order) <= ORDER_WINDOW
        how = f"LS order {order:.3g} (required {cls.space_order:g} +- {ORDER_WINDOW})"
    return Check(name, dev, bool(conv and dev <= disc),
                 f"{head} {dev:.2e}: not exact (> 100 x {tol:g} x max|X|), so a discretisation "
                 f"defect: required <= |X_16 - X_32| = {disc:.2e} and converging; defects at "
                 f"N = {_gs(ns)}: {_gs(devs)}, {how}")


def _check_invariances(cls, tun, quick, state):
    c = get_case("wave")
    T = 0.05
    kw = {"rtol": 1e-10} if "rtol" in cls.step_modes else {"dt": T / 50}
    tol = 1e-10
    rows = []
    base = {n: _solve(cls, n, c.params, c.forcing, c.shape, T, [0.0, T], **kw).X[-1]
            for n in (16, 32)}
    names = {"rigid": "rigid-motion invariance", "mirror": "mirror invariance",
             "reverse": "reversal s -> 1-s"}
    for tr_name in dg.TRANSFORMS:
        shape, forcing, expect = dg.transformed_problem(c.shape, c.forcing, tr_name)
        moved = _solve(cls, 16, c.params, forcing, shape, T, [0.0, T], **kw).X[-1]
        dev = float(np.max(np.abs(moved - expect(base[16]))))
        scale = float(np.max(np.abs(moved)))
        if tr_name == "reverse":
            rows.append(_reversal_check(cls, c, kw, tol, dev, scale, base, names[tr_name], T))
        else:
            rows.append(Check(names[tr_name], dev / scale, bool(dev <= 100 * tol * scale),
                              f"wave test to t = {T}, N = 16, {_ctrl(kw)}: max node deviation "
                              f"/ max|X| = {dev:.2e} / {scale:.3g}; required <= 100 x {tol:g}"))
    return rows


def _swim_speed(cls, n, forcing, params, shape, kw):
    te = np.linspace(0.0, SWIM_T, int(round(SWIM_T * 50)) + 1)
    tr = _solve(cls, n, params, forcing, shape, SWIM_T, te, **kw)
    return dg.mean_speed(tr, SWIM_WINDOW)["mean_speed"]


@lru_cache(maxsize=1)
def _orbit_speed(n1: int, n2: int) -> tuple:
    """Case 6 mean speed on the periodic orbit (collocation, Chebyshev N and K intervals of
    Radau degree 3) at two grids: ``(value at the finer, |difference|)``."""
    from .api import periodic_orbit

    a = periodic_orbit("6", n=n1, intervals=n1)
    b = periodic_orbit("6", n=n2, intervals=n2)
    if not (a.success and b.success):
        raise _Failed(f"periodic orbit by collocation failed: {a.message}; {b.message}")
    return float(b.mean_speed_body), abs(float(b.mean_speed_body) - float(a.mean_speed_body))


def _case6_speed(cls, tun, n, rtol, quick):
    r"""Case 6 mean speed after the transient at N, Richardson-extrapolated in N (declared
    order ``p``) from N/2 and N, and its error estimate: :math:`|U_N-U_{N/2}|/(2^p-1)`, plus for
    fixed-step methods :math:`|U_{\Delta t}-U_{2\Delta t}|/(2^q-1)`.  Step: ``rtol`` or
    ``dt_swim`` (2 ``dt_swim`` in quick mode).  Returns ``(U_N, extrapolated, estimate, kw)``."""
    c = get_case("6")
    p = float(cls.space_order)
    if "rtol" in cls.step_modes:
        kw, kw2 = {"rtol": rtol}, None
    else:
        dt = tun.dt_swim * (2 if quick else 1)
        kw, kw2 = {"dt": dt}, {"dt": 2 * dt}
    u = _swim_speed(cls, n, c.forcing, c.params, c.shape, kw)
    u_half = _swim_speed(cls, n // 2, c.forcing, c.params, c.shape, kw)
    if cls.is_spectral():
        # the finest value is the limit; its last difference the space estimate, plus the
        # tolerance floor (the error of the 10x looser run: an upper bound at rtol)
        est = abs(u - u_half)
        if "rtol" in kw:
            est += abs(u - _swim_speed(cls, n, c.forcing, c.params, c.shape,
                                       {"rtol": 10 * kw["rtol"]}))
        return u, u, est, kw
    est = abs(u - u_half) / (2 ** p - 1)
    if kw2 is not None:
        q = float(cls.time_order or 1.0)
        est += abs(u - _swim_speed(cls, n, c.forcing, c.params, c.shape, kw2)) / (2 ** q - 1)
    return u, dg.richardson(u_half, u, p), est, kw


@lru_cache(maxsize=1)
def _method_a_converged() -> tuple:
    cls = FORMULATIONS["method_a"]
    _, v, est, _ = _case6_speed(cls, cls.get_tuning(), 128, 1e-10, False)
    return v, est


#: the eps -> 0 Richardson value must agree with the intercept of the least-squares fit
#: U/eps^2 = a + C eps^2 + D eps^4 (five amplitudes) within this fraction of its own step
#: (R_5 - R_4)/3: the two differ by the eps^4 term, 4 D eps_5^4, a fraction 4 (D/C) eps_5^2 of
#: the step (measured for the eight built-ins: <= 1.0 % at N = 16 (spectral_ct 24), <= 2.1 % at
#: N = 64 (32), against 200 % for the step with its sign flipped)
RICHARDSON_AGREE = 0.1


def _linear_limit_check(R, eps, U_lin, est, head) -> Check:
    r"""The linear-limit row from the scaled mean speeds :math:`R_i=\bar U(\varepsilon_i)/
    \varepsilon_i^2` at the halving amplitudes ``eps`` (:data:`LINEAR_EPS`).

    :math:`R(\varepsilon)=\langle U\rangle_{\rm lin}+C\varepsilon^2+D\varepsilon^4+\dots`
    (Thm. ``thm:swimming``; the speed is even in :math:`\varepsilon`).  Required: the four
    successive differences have one sign and decay with least-squares exponent 2
    +- ``ORDER_WINDOW``; the Richardson value :math:`a=R_5+(R_5-R_4)/3` (exponent 2, ratio 2)
    agrees with the intercept :math:`a_{\rm fit}` of the least-squares fit of
    :math:`a+C\varepsilon^2+D\varepsilon^4` to all five within ``RICHARDSON_AGREE`` times the
    step :math:`|R_5-R_4|/3` (a wrong extrapolation, e.g. the step's sign flipped, misses by
    about twice the step, which the last test's tolerance -- the discretisation error of
    :math:`\bar U` -- would not see); and :math:`|a-\langle U\rangle_{\rm lin}|\le 3\,{\rm est}
    +10^{-4}|\langle U\rangle_{\rm lin}|` (``est``: the discretisation error estimate of the
    amplitude-1 runs, eps-independent to leading order)."""
    R, e = np.asarray(R, float), np.asarray(eps, float)
    d = np.diff(R)
    q = dg.fit_order(e[:-1], d, floor=0.0) if np.all(d != 0) else float("nan")
    one_sign = bool(np.all(d > 0) or np.all(d < 0))
    step = (R[-1] - R[-2]) / 3.0
    a_n = R[-1] + step                           # Richardson with the exponent 2 (ratio 2)
    a_fit = float(np.linalg.lstsq(np.stack([np.ones_like(e), e ** 2, e ** 4], axis=1), R,
                                  rcond=None)[0][0])
    agree = abs(a_n - a_fit) <= RICHARDSON_AGREE * abs(step)
    dev, tol = abs(a_n - U_lin), 3 * est + 1e-4 * abs(U_lin)
    ok = math.isfinite(q) and one_sign and abs(q - 2.0) <= ORDER_WINDOW and agree and dev <= tol
    return Check("linear limit U/eps^2 -> <U>_lin", (a_n - U_lin) / abs(U_lin), bool(ok),
                 f"{head}: U/eps^2 = {_gs(R, 7)} at eps = {_gs(e)}, remainder exponent {q:.3g} "
                 f"(LS fit of the successive differences, one sign: "
                 f"{'yes' if one_sign else 'no'}; required 2 +- {ORDER_WINDOW}); eps -> 0 limit "
                 f"(Richardson, exponent 2) {a_n:.9g}, step {step:.2e}, vs the LS intercept of "
                 f"a + C eps^2 + D eps^4 {a_fit:.9g}: |diff| {abs(a_n - a_fit):.1e} (required "
                 f"<= {RICHARDSON_AGREE:g} x |step|); vs <U>_lin = {U_lin:.7g}: |diff| "
                 f"{dev:.2e}, required <= 3 x error estimate {est:.2e} (of the eps = 1 runs) + "
                 f"1e-4 |<U>_lin|")


def _check_swimming(cls, tun, quick, state):
    """Linear limit, periodic orbit and method_a agreement, from one set of case 6 runs: the
    amplitude-1 runs at N, N/2 (and 2 dt) give the error estimate that the linear limit also
    uses (the discretisation error of U/eps^2 is eps-independent to leading order)."""
    c = get_case("6")
    n = tun.n_swim_quick if quick else tun.n_swim
    u1, v, est, kw = _case6_speed(cls, tun, n, tun.rtol_fine, quick)
    rows = []
    # -- linear limit
    U_lin = LinearPeriodicSolution(c.forcing, c.params.gamma).mean_speed
    eps = LINEAR_EPS
    kw_lin = {"rtol": 1e-11} if "rtol" in kw else kw
    R = [_swim_speed(cls, n, c.forcing.scaled(e), c.params, c.shape, kw_lin) / e ** 2
         for e in eps]
    rows.append(_linear_limit_check(R, eps, U_lin, est, f"case 6, N = {n}, {_ctrl(kw_lin)}"))
    # -- periodic orbit by collocation
    orb, orb_unc = _orbit_speed(16, 24)
    dev = abs(v - orb)
    rows.append(Check("periodic orbit (collocation)", (v - orb) / abs(orb),
                      bool(dev <= 3 * (est + orb_unc)),
                      f"case 6 mean speed on t in {SWIM_WINDOW}, "
                      f"{'finest' if cls.is_spectral() else 'Richardson'} N = {n // 2}, {n} "
                      f"({_ctrl(kw)}): {v:.8g} (error estimate {est:.1e}) vs the collocation "
                      f"orbit {orb:.8g} (N = K = 24 vs 16: {orb_unc:.1e}); |diff| {dev:.2e}, "
                      f"required <= 3 x (sum of estimates)"))
    # -- method_a's converged value (in-run)
    if cls is not FORMULATIONS.get("method_a") and "method_a" in FORMULATIONS:
        ref, ref_est = _method_a_converged()
        dev = abs(v - ref)
        rows.append(Check("method_a converged (in-run)", (v - ref) / abs(ref),
                          bool(dev <= 3 * (est + ref_est)),
                          f"same quantity vs method_a Richardson N = 64, 128 at rtol 1e-10: "
                          f"{ref:.8g} (estimate {ref_est:.1e}); |diff| {dev:.2e}, required <= 3 x "
                          f"(sum of estimates)"))
    return rows


#: reference-solution checks (issue 11, Sec. 1): ``fn(cls, tuning, quick) -> list[Check]``
REFERENCE_CHECKS: list = []


def register_reference_check(fn):
    """Hook for the certified reference solutions: register ``fn(cls, tuning, quick) ->
    list[Check]``, run by :func:`check_formulation` after the built-in checks (e.g. each
    reference quantity recomputed by the formulation, agreeing within the reference's bound plus
    the formulation's own error estimate)."""
    REFERENCE_CHECKS.append(fn)
    return fn


#: the battery, in order: (name of the check group, function)
CHECKS = (("space order", _check_space), ("inextensibility", _check_inext),
          ("time order (fixed step)", _check_time),
          ("tolerance proportionality", _check_tolerance),
          ("passive energy decay", _check_decay), ("energy identity", _check_energy_identity),
          ("invariances", _check_invariances), ("swimming", _check_swimming))


def resolve_formulation(method) -> type:
    """A registered name or a :class:`Formulation` subclass -> the class (``InputError``
    otherwise)."""
    if isinstance(method, str):
        from .formulations import get_formulation

        return get_formulation(method)
    if isinstance(method, type) and issubclass(method, Formulation):
        return method
    raise InputError(f"expected a formulation name or Formulation subclass, got {method!r}")


def check_formulation(cls, quick: bool = True, only=None) -> VerificationMatrix:
    """Run the verification battery (module docstring) on a formulation.

    Parameters
    ----------
    cls : type or str
        A :class:`~rftbench.formulations.Formulation` subclass (registered or not) or a
        registered name.
    quick : bool
        The quick ladders (``Tuning.ns_quick``, N = 32 swimming runs): seconds per method.
    only : iterable of str, optional
        Names of check groups (:data:`CHECKS`) to run; default all.

    Returns
    -------
    VerificationMatrix
        FAIL rows are results; only bad arguments raise (``InputError``).
    """
    cls = resolve_formulation(cls)
    tun = cls.get_tuning()
    names = [nm for nm, _ in CHECKS]
    if only is not None:
        only = list(only)
        bad = [o for o in only if o not in names]
        if bad:
            raise InputError(f"unknown check {bad[0]!r}; known: {', '.join(names)}")
    t0 = time.perf_counter()
    state: dict = {}
    rows = []
    groups = [(nm, fn) for nm, fn in CHECKS if only is None or nm in only]
    groups += [(getattr(fn, "__name__", "reference"), fn) for fn in REFERENCE_CHECKS
               if only is None]
    for nm, fn in groups:
        try:
            rows += fn(cls, tun, quick, state) if fn in dict(CHECKS).values() \
                else fn(cls, tun, quick)
        except _Failed as exc:
            rows.append(Check(nm, float("nan"), False, str(exc)))
        except Exception as exc:  # noqa: BLE001 - a formulation that raises fails the check
            text = str(exc).strip().splitlines()
            rows.append(Check(nm, float("nan"), False,
                              f"raised {type(exc).__name__}: {text[0] if text else ''}"))
    return VerificationMatrix(cls.name, bool(quick), tuple(rows), time.perf_counter() - t0,
                              cls.info(), tun.as_dict())
