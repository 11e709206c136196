r"""Generic verification of every registered time-stepping formulation.

Parametrised over :data:`rftbench.formulations.FORMULATIONS`, using each formulation's
*declared* ``space_order``, ``time_order`` and ``step_modes``; tests specific to Method (a)
are parametrised over its two variants only (and say why).

Conventions (GUIDE Sec. 4):

* Orders are least-squares slopes (:func:`rftbench.diagnostics.fit_order`) over >= 4
  refinements, asserted within +-0.15 of the declared order.
* Step modes: a formulation offering both (``method_a``: ``rtol`` IDAS and ``dt`` BDF2) runs
  its adaptive path in the generic tests (the default, the faster one at equal accuracy) and
  its fixed-step path in the time-order tests, so both are exercised and none twice.
* Space and time are refined separately.  For a fixed-step method the space study couples the
  step to N, :math:`\Delta t\propto N^{-p/q}` (p, q the declared space and time orders), so the
  total error :math:`C_1N^{-p}+C_2\Delta t^q` still decays like :math:`N^{-p}`; adaptive methods
  run at a tolerance far below the spatial error.
* The fine reference for the space study is ``method_a`` at N = 1024, rtol = 1e-10 (error
  ~2.5e-7 on these problems, below 1/15 of the finest error fitted here for any first- or
  second-order method), i.e. every method is checked against the same converged solution.
* Tolerances in units of the tolerance: agreement tests compare to ``rtol`` (adaptive) or to a
  measured discretisation error (e.g. the difference between N and 2N), never to a bare number.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from rftbench import diagnostics as dg
from rftbench.cases import get_case
from rftbench.formulations import FORMULATIONS
from rftbench.formulations.method_a import MethodA, MethodAPrinted
from rftbench.linear.theory import LinearPeriodicSolution
from rftbench.model import Forcing, Params, Poly, Shape, straight
from rftbench.testing import compatible_shape, end_vanishing_forcing

FORMS = list(FORMULATIONS.values())
IDS = [c.name for c in FORMS]
METHOD_A = [MethodA, MethodAPrinted]


def _spectral(cls) -> bool:
    """A spectral method declares ``space_order = inf``: its error decays geometrically in N
    and is checked by a fit of log(error) against N instead of an algebraic order."""
    return math.isinf(cls.space_order)


#: geometric rate b of e ~ exp(-b N) a spectral method must at least show on the Appendix
#: tests (measured for spectral_ct: 0.7 semicircle, 1.1 wave, 1.2 end-vanishing; an algebraic
#: order p shows b ~ p ln(20/8)/12 over N = 8..20, i.e. b >= 0.5 needs p >= 6.5)
SPECTRAL_RATE = 0.5

#: tolerance of adaptive runs whose time error must be negligible against the space error
RTOL_FINE = 1e-9
ORDER_WINDOW = 0.15
#: global error bound of adaptive runs in units of the tolerance (the battery's
#: ``rftbench.testing.TOL_PROP_FACTOR``)
TOL_UNITS = 50.0


def _end_vanishing_case():
    """The battery's active forcing vanishing at the ends (:func:`rftbench.testing.
    end_vanishing_forcing`), from a straight fibre to t = 0.17."""
    return end_vanishing_forcing(), straight(), 0.17


def _problem(name):
    if name == "end_vanishing":
        f, shape, t_end = _end_vanishing_case()
        return Params(), f, shape, t_end
    c = get_case(name)
    return c.params, c.forcing, c.shape, c.t_end


def _kwargs_space(cls, n, t_end, n0=16, steps0=50):
    """Step control for the space study (see module docstring)."""
    if "rtol" in cls.step_modes:
        return {"rtol": RTOL_FINE}
    q = cls.time_order or 1.0
    steps = int(math.ceil(steps0 * (n / n0) ** (cls.space_order / q)))
    return {"dt": t_end / steps}


_REF = {}


def _reference(name):
    if name not in _REF:
        params, f, shape, t_end = _problem(name)
        tr = MethodA(1024, params, f).solve(shape, (0.0, t_end), t_eval=[0.0, t_end], rtol=1e-10)
        assert tr.success, tr.message
        _REF[name] = tr.X[-1]
    return _REF[name]


@pytest.mark.parametrize("case", ["semicircle", "wave", "end_vanishing"])
@pytest.mark.parametrize("cls", FORMS, ids=IDS)
def test_space_order_against_fine_reference(cls, case):
    """Appendix tests 1 (semicircle, t = 0.004; kappa0 = 0) and 2 (wave, t = 0.17; forcing
    and (kappa0)_s non-zero at the ends): the max-norm node error against the fine reference
    decays at the declared space order (+-0.15).  An active forcing vanishing at the ends
    (from a compatible straight start) must converge at least at the declared order."""
    params, f, shape, t_end = _problem(case)
    if _spectral(cls):
        _check_spectral_convergence(cls, case, params, f, shape, t_end)
        return
    ref = _reference(case)
    ns = [16, 32, 64, 128, 256] if case != "end_vanishing" else [16, 32, 64, 128]
    errs = []
    for n in ns:
        tr = cls(n, params, f).solve(shape, (0.0, t_end), t_eval=[0.0, t_end],
                                     **_kwargs_space(cls, n, t_end))
        assert tr.success, tr.message
        errs.append(np.max(np.abs(tr.X[-1] - ref[:: 1024 // n])))
    p = -dg.fit_order(ns, errs)
    msg = f"{cls.name}/{case}: fitted order {p:.3f}, declared {cls.space_order}; errors {errs}"
    if case == "end_vanishing":
        # a smooth start compatible with forcing that vanishes at the ends can converge
        # faster than the declared (generic) order -- measured: method_a_printed is second
        # order here, its O(h) end defects being proportional to kappa0, (kappa0)_s there.
        assert p >= cls.space_order - ORDER_WINDOW, msg
    else:
        assert abs(p - cls.space_order) <= ORDER_WINDOW, msg


def _check_spectral_convergence(cls, case, params, f, shape, t_end):
    r"""Geometric convergence of a spectral method: max node error at s = 0, 1/4, .., 1
    against the same method at N = 40 (rtol = 1e-11) for N = 8, 12, 16, 20 (above the
    tolerance floor); the least-squares slope of :math:`\log e` against N is at least
    ``SPECTRAL_RATE``, and every refinement reduces the error.  The N = 40 solution agrees with
    the common ``method_a`` N = 1024 reference within twice that reference's own error
    estimated from N = 512 -- the same limit as every other method."""
    ns = [8, 12, 16, 20]
    kw = {"t_eval": [0.0, t_end], "rtol": 1e-11}
    fine = cls(40, params, f).solve(shape, (0.0, t_end), **kw)
    assert fine.success, fine.message
    ref = fine.X[-1][::10]
    errs = []
    for n in ns:
        tr = cls(n, params, f).solve(shape, (0.0, t_end), **kw)
        assert tr.success, tr.message
        errs.append(np.max(np.abs(tr.X[-1][:: n // 4] - ref)))
    b = -np.polyfit(ns, np.log(errs), 1)[0]
    msg = f"{cls.name}/{case}: geometric rate {b:.3f} (>= {SPECTRAL_RATE}); errors {errs}"
    assert b >= SPECTRAL_RATE and all(e2 < e1 for e1, e2 in zip(errs, errs[1:])), msg
    # the reference's own error, |X_1024 - X_512| / 3 (second order); measured 2.8e-7
    # (semicircle) and 2.8e-6 (end-vanishing): above the module's "~2.5e-7" on the latter
    tr = MethodA(512, params, f).solve(shape, (0.0, t_end), t_eval=[0.0, t_end], rtol=1e-10)
    est = np.max(np.abs(_reference(case)[::256] - tr.X[-1][::128])) / 3.0
    gap = np.max(np.abs(ref - _reference(case)[::256]))
    assert gap <= 2.0 * est, (msg, gap, est)


_compatible_shape = compatible_shape


FIXED = [c for c in FORMS if "dt" in c.step_modes]
FIXED_IDS = [c.name for c in FIXED]
#: fixed-step formulations of second order (the ones whose positions show the layer below)
FIXED_2 = [c for c in FIXED if c.time_order == 2.0]

#: N of the fixed-step time-order studies.  ``method_a_printed``'s O(h) defects (readings 1-2 of
#: its docstring) make its discrete rest state differ from kappa0 sampled by O(h), so a start
#: with kappa_in = kappa0(., 0) still has an O(h) interior mismatch, hence a (small) initial
#: layer.  Measured rigid part of |X_dt - X_dt/2| at dt = 0.002 from that start: 8.8e-6, 1.8e-6,
#: 5.1e-7, 1.8e-7 at N = 16, 32, 64, 128, with local slopes over m = 10..320 of 1.12 0.87 0.68
#: 0.60 (N = 16), 1.99 1.20 0.85 0.70 (N = 32), 2.04 1.99 2.00 1.74 (N = 128): layer-free on
#: m = 10..160 only from N = 128 on.
_TIME_N = {"method_a_printed": 128,
           # moreau's midpoint closure: the discrete rest state differs from kappa0 sampled by
           # a small amount, so N = 32 shows a floor (position local slopes over m = 10..640:
           # 2.06 2.02 2.03 1.06 0.38 at N = 32; 2.07 2.00 2.00 2.01 1.24 at N = 64; shape
           # part of the initial-layer test at N = 32: 3.2e-7, 7.9e-8, 1.9e-8, 9.3e-9, fit 1.74)
           "moreau": 64}

#: fixed-step formulations whose positions from the layer-free start are measured to be
#: pre-asymptotic on m = 10..160 (strict xfail: an improvement shows up as XPASS)
_POSITION_PREASYMPTOTIC = {
    "moreau_links": "positions converge faster than dt^2 at these steps, independently of N: "
                    "differences 1.7e-7, 3.2e-8, 5.6e-9, 1.0e-9 (N = 32, fit 2.47); local "
                    "slopes 2.32 2.45 2.67 2.86 at N = 128 and 256; the shape part (rigid motion "
                    "removed) is second order (3.03 2.15 2.05 2.02 2.01, N = 32) and so is the "
                    "SBDF2 curvature on the wave test (battery 'time order': 2.005)"}


def _rigid_split(A, B):
    r"""Split the difference of two node sets into a rigid motion and a shape change.

    The least-squares rigid motion :math:`B\approx\mathsf R_\phi(A-\bar A)+\bar B`
    (Procrustes in 2-D: :math:`\tan\phi=\sum(a\times b)/\sum(a\cdot b)` on centred points);
    returns ``(max|R A + c - A|, max|B - (R A + c)|)``, the rigid and the shape part."""
    ca, cb = A.mean(axis=0), B.mean(axis=0)
    a, b = A - ca, B - cb
    phi = math.atan2(np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]), np.sum(a * b))
    fit = a @ dg.rotation_matrix(phi).T + cb
    return float(np.max(np.abs(fit - A))), float(np.max(np.abs(B - fit)))


def _step_halvings(cls, n, shape, t_end, steps):
    """Successive differences of the end positions at dt = t_end/m, split by
    :func:`_rigid_split`: (positions, rigid, shape) lists of len(steps) - 1."""
    f, _, _ = _end_vanishing_case()
    X = []
    for m in steps:
        tr = cls(n, Params(), f).solve(shape, (0.0, t_end), t_eval=[0.0, t_end], dt=t_end / m)
        assert tr.success, tr.message
        X.append(tr.X[-1])
    pairs = list(zip(X[:-1], X[1:]))
    rigid, shp = zip(*(_rigid_split(a, b) for a, b in pairs))
    return [float(np.max(np.abs(a - b))) for a, b in pairs], list(rigid), list(shp)


@pytest.mark.parametrize("cls", [
    pytest.param(c, id=c.name, marks=[pytest.mark.xfail(
        strict=True, reason=_POSITION_PREASYMPTOTIC[c.name])]
        if c.name in _POSITION_PREASYMPTOTIC else []) for c in FIXED])
def test_time_order_fixed_step(cls):
    """Time order of the positions at fixed N = 32 (``_TIME_N``) from successive step halvings
    (no reference bias), dt = 0.02/m, m = 10..160: the differences |X_dt - X_dt/2| decay like
    dt^q, q the declared time order, when the start has no initial layer: the end-vanishing
    active forcing from kappa_in = kappa0(., 0) = 30 s^2 (1-s)^2 (boundary and interior
    compatible).  Measured fits: method_a 2.07, method_b 0.97, method_b_bdf2 2.05 (N = 32),
    method_a_printed 2.01 (N = 128).  With an interior mismatch the positions are slower:
    ``test_initial_layer_leaves_a_reduced_order_rigid_offset``."""
    steps = [10, 20, 40, 80, 160]
    t_end, n = 0.02, _TIME_N.get(cls.name, 32)
    d, _, _ = _step_halvings(cls, n, _compatible_shape(30.0), t_end, steps)
    q = dg.fit_order([t_end / m for m in steps[:-1]], d)
    assert abs(q - cls.time_order) <= ORDER_WINDOW, (cls.name, q, d)


#: step window (m = 0.02/dt) where the layer's reduced order shows, per formulation (measured
#: local slopes of the rigid part, N = 32, kappa_in = 20 s^2 (1-s)^2, m = 10..10240: method_a
#: 1.16 1.49 1.70 1.82 1.88 1.91 1.94 1.96 1.98; method_b_bdf2 2.09 1.89 1.62 1.50 1.47 1.52
#: 1.59 1.64 1.67 -- both tend to 2 as lambda_1 dt -> 0, slowly)
_LAYER_STEPS = {"method_a": [20, 40, 80, 160, 320], "method_a_printed": [20, 40, 80, 160, 320],
                "method_b_bdf2": [80, 160, 320, 640, 1280],
                # tangent-angle unknowns with SBDF2: the same layer as method_a
                "moreau": [20, 40, 80, 160, 320], "moreau_links": [20, 40, 80, 160, 320]}


@pytest.mark.parametrize("cls", FIXED_2, ids=[c.name for c in FIXED_2])
def test_initial_layer_leaves_a_reduced_order_rigid_offset(cls):
    r"""The real behaviour of the second-order fixed-step formulations' *positions* when the
    initial curvature differs from :math:`\kappa_0(\cdot,0)` in the interior
    (:math:`\kappa_{in}=20s^2(1-s)^2` vs :math:`30s^2(1-s)^2`; boundary values compatible).

    The fast transient (rate :math:`\lambda_1\approx500` and faster) is not resolved by
    :math:`\lambda_1\Delta t=0.25..0.016`; the shape forgets it, but its contribution to the
    neutral rigid-body mode through the nonlinear kinematics is integrated with an error that
    is not yet :math:`O(\Delta t^2)` and is frozen in as a rigid offset.  Asserted (N = 32,
    ``_TIME_N``; step windows ``_LAYER_STEPS``):

    1. the shape part of |X_dt - X_dt/2| (rigid motion removed, :func:`_rigid_split`) has the
       declared order (+-0.15);
    2. the rigid part has a fitted order below the declared one by more than the window
       (measured 1.67 method_a at N = 32, 1.69 method_a_printed at N = 128, both on
       m = 20..320; 1.49 method_b_bdf2 at N = 32 on m = 80..1280), while from the layer-free
       start of :func:`test_time_order_fixed_step` the same method on the same steps is
       within the window (2.02, 1.91, 2.08) -- the mismatch, nothing else, reduces the order;
    3. the rigid offset is frozen, the shape error is forgotten: at T = 0.08 instead of 0.02
       (same dt, the coarsest pair) the rigid part is >= 0.9 of its T = 0.02 value (measured
       1.001, 1.001, 1.17) and the shape part <= 0.2 of it (0.003, 0.003, 0.14).

    Causes excluded by measurement (N = 32, same problem): the start-up -- 256 backward Euler
    sub-steps for the first step (rigid slopes 1.02 1.48 1.72 1.82 1.88 method_a, 2.43 2.27
    2.19 0.80 1.13 method_b_bdf2) or the graded start of the earlier study (1.36) do not
    restore order 2, since the layer lasts many steps; method_b_bdf2's frame extrapolation
    :math:`2\mathbf X^{n-1}-\mathbf X^{n-2}` -- the implicit frame (fixed-point iteration on
    :math:`\mathbf X^*=\mathbf X^n`) gives rigid slopes 1.51 0.98 0.70 1.03 1.22, no better;
    stiffness in N -- method_a's rigid differences are the same at N = 16, 32, 64 (3.73e-4,
    3.58e-4, 3.54e-4 at m = 10, slopes identical to two digits), so it is the low, nearly
    resolved modes.  The rigid part scales with the square of the mismatch (method_a, m = 10:
    1.4e-3, 3.5e-4, 8.9e-5 for mismatch 20, 10, 5), the signature of the quadratic
    kinematic coupling."""
    steps, t_end, n = _LAYER_STEPS[cls.name], 0.02, _TIME_N.get(cls.name, 32)
    h = [t_end / m for m in steps[:-1]]
    _, rigid, shp = _step_halvings(cls, n, _compatible_shape(20.0), t_end, steps)
    q_shape, q_rigid = dg.fit_order(h, shp), dg.fit_order(h, rigid)
    assert abs(q_shape - cls.time_order) <= ORDER_WINDOW, (cls.name, q_shape, shp)
    assert q_rigid < cls.time_order - ORDER_WINDOW, (cls.name, q_rigid, rigid)
    free, _, _ = _step_halvings(cls, n, _compatible_shape(30.0), t_end, steps)
    q_free = dg.fit_order(h, free)
    assert abs(q_free - cls.time_order) <= ORDER_WINDOW, (cls.name, q_free, free)
    _, rigid4, shp4 = _step_halvings(cls, n, _compatible_shape(20.0), 4 * t_end,
                                     [4 * m for m in steps[:2]])
    assert min(r4 / r for r4, r in zip(rigid4, rigid)) >= 0.9, (rigid4, rigid[:1])
    assert max(s4 / s for s4, s in zip(shp4, shp)) <= 0.2, (shp4, shp[:1])


@pytest.mark.parametrize("cls", METHOD_A, ids=[c.name for c in METHOD_A])
def test_time_order_fixed_step_method_a_wave(cls):
    """Method (a) in its ``dt`` mode (BDF2) on the Appendix wave test, where the initial data
    are incompatible with the torque-free ends: the curvature at t = 0.17 (the shape forgets
    the initial layer at rate lambda_1; positions keep a dt-dependent rigid offset) converges at
    the declared time order.  N = 32, dt = 0.17/m, m = 100..1600 (lambda_1 dt <= 1), successive
    differences, least squares over 4 of them (``test_initial_layer_leaves_a_reduced_order_rigid_offset``
    for the positions).  Restricted to Method (a): the Method (b)
    variants have the same study in ``tests/unit/test_method_b.py``."""
    c = get_case("wave")
    n, T = 32, 0.17
    ms = [100, 200, 400, 800, 1600]
    kap = []
    for m in ms:
        tr = cls(n, c.params, c.forcing).solve(c.shape, (0.0, T), t_eval=[0.0, T], dt=T / m)
        assert tr.success, tr.message
        assert tr.counters.steps == m and tr.counters.lu_factorizations <= tr.counters.jac_evals
        kap.append(tr.raw.kappa[-1])
    diffs = [np.max(np.abs(a - b)) for a, b in zip(kap[:-1], kap[1:])]
    q = dg.fit_order([T / m for m in ms[:-1]], diffs)
    assert abs(q - cls.time_order) <= ORDER_WINDOW, (cls.name, q, diffs)


@pytest.mark.parametrize("cls", METHOD_A, ids=[c.name for c in METHOD_A])
def test_method_a_fixed_step_agrees_with_adaptive(cls):
    """Both step modes integrate the same semi-discrete DAE: the BDF2 curvature error against
    a rtol = 1e-11 IDAS run tends to zero at the declared time order -- least-squares slope over
    dt = 0.05/m, m = 100..800, within +-0.15 (a different DAE would leave an error floor) --
    at outputs off the step grid (quadratic interpolation) after the initial layer of the wave
    test (t >= 0.025, lambda_1 t >= 12; the shape, not the positions:
    ``test_initial_layer_leaves_a_reduced_order_rigid_offset``).  Measured (N = 16): errors
    3.2e-8 .. 5.4e-10, fits 1.93 (method_a) and 1.98 (method_a_printed); at m = 1600 the
    reference's own error shows (local slopes 1.69, 1.81)."""
    c = get_case("wave")
    n, T, ms = 16, 0.05, [100, 200, 400, 800]
    te = np.linspace(0.0, T, 7)                    # not commensurate with dt: interpolated
    late = te >= 0.025
    ref = cls(n, c.params, c.forcing).solve(c.shape, (0.0, T), t_eval=te, rtol=1e-11)
    assert ref.success, ref.message
    errs = []
    for m in ms:
        tr = cls(n, c.params, c.forcing).solve(c.shape, (0.0, T), t_eval=te, dt=T / m)
        assert tr.success, tr.message
        errs.append(np.max(np.abs(tr.raw.kappa[late] - ref.raw.kappa[late])))
    q = dg.fit_order([T / m for m in ms], errs)
    assert abs(q - cls.time_order) <= ORDER_WINDOW, (cls.name, q, errs)


def test_method_a_fixed_step_failure_keeps_samples():
    """A Newton failure in the ``dt`` mode is ``status -1`` with a message; the samples before
    it are kept."""
    c = get_case("wave")
    F = MethodA(16, c.params, c.forcing)
    F.max_newton = 1
    tr = F.solve(c.shape, (0.0, 0.01), t_eval=[0.0, 0.005, 0.01], dt=0.005)
    assert tr.status == -1 and "Newton" in tr.message
    np.testing.assert_array_equal(tr.t, [0.0])


@pytest.mark.parametrize("cls", [c for c in FORMS if "rtol" in c.step_modes],
                         ids=[c.name for c in FORMS if "rtol" in c.step_modes])
def test_tolerance_proportionality(cls):
    """Adaptive methods, wave test, N = 32: every run succeeds, the global error against a
    rtol = 1e-12 run (same N) is within ``TOL_UNITS`` tolerance units
    ``|dX| / (rtol + rtol |X|)`` at rtol = 1e-5 .. 1e-8, and decreases as the tolerance does.

    Measured units (rtol = 1e-5 .. 1e-8): method_a 0.07 0.25 0.45 0.93, method_a_printed 1.0
    2.5 1.8 0.74, spectral_ct 22 5.6 4.9 9.2 (the bound is 2.3x the worst).  The slope of
    the error against rtol is the battery's check on case 6 (``rftbench.testing``,
    window [0.75, 1.25]); on this test with its initial layer it is 0.63 for method_a (1.06,
    1.12 for the others), so it is not asserted here."""
    c = get_case("wave")
    n, T = 32, c.t_end
    ref = cls(n, c.params, c.forcing).solve(c.shape, (0.0, T), t_eval=[0.0, T], rtol=1e-12)
    assert ref.success, ref.message
    errs = []
    for rtol in [1e-5, 1e-6, 1e-7, 1e-8]:
        tr = cls(n, c.params, c.forcing).solve(c.shape, (0.0, T), t_eval=[0.0, T], rtol=rtol)
        assert tr.success, (cls.name, rtol, tr.message)
        e = np.max(np.abs(tr.X[-1] - ref.X[-1]) / (rtol + rtol * np.abs(ref.X[-1])))
        errs.append(e * rtol)
        assert e <= TOL_UNITS, (cls.name, rtol, e)
    # every tenfold tightening lowers the error, or (``_TOL_TWO_DECADES``) every hundredfold
    gap = 2 if cls.name in _TOL_TWO_DECADES else 1
    assert all(errs[i + gap] < errs[i] for i in range(len(errs) - gap)), errs


#: adaptive formulations whose error on the wave test lies so far below the tolerance that
#: a tenfold tightening need not lower it (measured): ``moreau`` (IDAS) 5.6e-8, 6.9e-8, 5.4e-9,
#: 1.1e-9 at rtol = 1e-5..1e-8, i.e. 0.006, 0.07, 0.05, 0.1 rtol; with atol = 1e-2 or 1 x rtol
#: the order of two other neighbours flips instead.  The battery's case-6 tolerance
#: proportionality is the criterion (moreau: slope 1.06, errors 0.24-0.6 rtol)
_TOL_TWO_DECADES = {"moreau"}


# Passive relaxation (G non-increasing, decay rate -> 2 lambda_1) is the battery's check
# ("passive energy decay", rftbench.testing), run on every formulation by
# tests/verification/test_verify_builtin.py.  It replaces a version here whose Richardson
# extrapolation used the order observed from the distance to 2 lambda_1 itself, which returned
# 2 lambda_1 exactly whatever the rates (a check that could not fail).


@pytest.mark.parametrize("cls", FORMS, ids=IDS)
def test_rigid_motion_invariance(cls):
    """Rotating and translating the initial shape rotates and translates the solution
    (kappa0 is intrinsic, eq. ``classical``): agreement to the solver tolerance."""
    c = get_case("wave")
    n, T, angle, shift = 16, 0.05, 0.9, (0.4, -1.3)
    kw = {"rtol": 1e-10} if "rtol" in cls.step_modes else {"dt": T / 50}
    a = cls(n, c.params, c.forcing).solve(c.shape, (0.0, T), t_eval=[0.0, T], **kw)
    moved = dg.rigid_motion_shape(c.shape, angle, shift)
    b = cls(n, c.params, c.forcing).solve(moved, (0.0, T), t_eval=[0.0, T], **kw)
    assert a.success and b.success
    err = np.max(np.abs(b.X[-1] - dg.apply_rigid_motion(a.X[-1], angle, shift)))
    tol = 1e-10 * np.max(np.abs(b.X[-1]))
    assert err <= 100 * tol, (cls.name, err)


def _reflected_problem():
    r"""Traversing the filament backwards, :math:`s\mapsto1-s`, flips the sign of the curvature:
    the same physical motion is produced by :math:`-\kappa_0(1-s,t)` from the reversed shape."""
    c = get_case("wave")
    f_ref = c.forcing.reflected().scaled(-1.0)
    shape_ref = Shape(Poly((math.pi,)), (1.0, 0.0), "reversed straight")
    return c, f_ref, shape_ref


#: formulations whose discretisation commutes with s -> 1-s: their reflection defect is at the
#: solver's tolerance (measured at N = 16..128, T = 0.05: method_a 0.8-1.8e-9 at rtol = 1e-10;
#: method_b and method_b_bdf2 1.1-3.4e-16, round-off; moreau_links 2.3-7.5e-11 at rtol = 1e-10,
#: flat in N: its links and joints are symmetric under renumbering; penalty 5.3e-12-4.2e-11,
#: flat: its energy gradient is symmetric in the node numbering).  Every other formulation
#: must show a defect converging to zero (a formulation registered later lands there by default).
_REFLECTION_EXACT = {"method_a", "method_b", "method_b_bdf2", "moreau_links", "penalty"}


def _reflection_defects(cls, ns, T=0.05):
    """``(defects, X)``: max |X(s) - X'(1-s)| at t = T for each N of ``ns``, and the
    unreflected end positions (rtol = 1e-10 adaptive, dt = T/50 fixed step)."""
    c, f_ref, shape_ref = _reflected_problem()
    kw = {"rtol": 1e-10} if "rtol" in cls.step_modes else {"dt": T / 50}
    errs, X = [], []
    for n in ns:
        a = cls(n, c.params, c.forcing).solve(c.shape, (0.0, T), t_eval=[0.0, T], **kw)
        b = cls(n, c.params, f_ref).solve(shape_ref, (0.0, T), t_eval=[0.0, T], **kw)
        assert a.success and b.success, (a.message, b.message)
        errs.append(float(np.max(np.abs(a.X[-1] - b.X[-1][::-1]))))
        X.append(a.X[-1])
    return errs, X


@pytest.mark.parametrize("cls", FORMS, ids=IDS)
def test_reflection_converges(cls):
    """Reflection s -> 1-s: X'(s,t) = X(1-s,t) up to the discretisation error.

    * ``_REFLECTION_EXACT`` schemes, N = 16: defect <= 100 rtol (adaptive) or 100 u (fixed
      step, Newton to round-off), relative to max|X|.
    * algebraic orders, N = 16..128: the defect converges at the declared space order
      (least-squares, +-0.15) and is at most the N-vs-2N difference of the same method
      (measured method_a_printed: 1.8e-2 .. 2.0e-3, fit 1.06, defect / difference 0.47-0.54);
    * spectral, N = 8..20: geometric decay, rate >= ``SPECTRAL_RATE`` and decreasing at every
      step (measured spectral_ct 2.4e-4, 1.7e-6, 4.8e-8, 1.5e-9: rate 1.0).
    """
    if cls.name in _REFLECTION_EXACT:
        (err,), (X,) = _reflection_defects(cls, (16,))
        unit = 1e-10 if "rtol" in cls.step_modes else np.finfo(float).eps
        assert err <= 100 * unit * np.max(np.abs(X)), (cls.name, err)
        return
    if _spectral(cls):
        ns = [8, 12, 16, 20]
        errs, _ = _reflection_defects(cls, ns)
        b = -np.polyfit(ns, np.log(errs), 1)[0]
        assert b >= SPECTRAL_RATE and all(e2 < e1 for e1, e2 in zip(errs, errs[1:])), (b, errs)
        return
    ns = [16, 32, 64, 128]
    errs, X = _reflection_defects(cls, ns)
    p = -dg.fit_order(ns, errs)
    assert abs(p - cls.space_order) <= ORDER_WINDOW, (cls.name, p, errs)
    disc = [np.max(np.abs(a - b[::2])) for a, b in zip(X[:-1], X[1:])]
    assert all(e <= d for e, d in zip(errs, disc)), (cls.name, errs, disc)


def test_method_a_reflection_exact():
    """``method_a`` is exactly reflection-equivariant (its half-cell quadratures from the left
    and from the right add up to the full force balance): agreement to the tolerance."""
    c, f_ref, shape_ref = _reflected_problem()
    T, n, rtol = 0.05, 24, 1e-10
    a = MethodA(n, c.params, c.forcing).solve(c.shape, (0.0, T), t_eval=[0.0, T], rtol=rtol)
    b = MethodA(n, c.params, f_ref).solve(shape_ref, (0.0, T), t_eval=[0.0, T], rtol=rtol)
    err = np.max(np.abs(a.X[-1] - b.X[-1][::-1]))
    assert err <= 100 * rtol, err


_LINEAR_LIMIT = METHOD_A + [c for c in FORMS if _spectral(c)]


@pytest.mark.parametrize("cls", _LINEAR_LIMIT, ids=[c.name for c in _LINEAR_LIMIT])
def test_linear_limit_method_a(cls):
    r"""Linear limit (Thm. ``thm:swimming``), Method (a) only: for :math:`\varepsilon F` of case
    6 the mean speed over a period, divided by :math:`\varepsilon^2`, tends to the linear
    :math:`\langle U\rangle` (``LinearPeriodicSolution.mean_speed``); the remainder
    :math:`R(\varepsilon)=\bar U/\varepsilon^2-\langle U\rangle` behaves like
    :math:`\varepsilon^{2}` (the x-speed is even in :math:`\varepsilon`: :math:`\kappa_0\mapsto
    -\kappa_0` is the mirror image y -> -y).

    Restricted to Method (a) and the spectral (adaptive) methods because a fixed-step method
    needs ~1e4 steps per amplitude for a 1e-4 relative speed: too slow for CI.

    The exponent is the least-squares slope of the successive differences
    :math:`|R(\varepsilon_i)-R(\varepsilon_{i+1})|` against :math:`\varepsilon_i`,
    :math:`\varepsilon=0.4,0.2,..,0.025` (four differences, no knowledge of the limit), within
    +-0.15 of 2 (measured 1.99-2.00 for all three; ratios of successive differences 3.98-4.00).
    The extrapolated :math:`\varepsilon\to0` value is compared with the linear theory within 3x
    the spatial error estimated from N and N/2 (Richardson with the declared order; for a
    spectral method, N = 32, the whole difference N/2 -> N, an upper bound).  One solve costs
    ~0.2 s (N = 64).
    """
    c = get_case("6")
    U_lin = LinearPeriodicSolution(c.forcing, c.params.gamma).mean_speed
    te = np.linspace(0.0, 1.5, 76)
    window = (0.5, 1.5)

    def mean_speed(eps, n):
        f = c.forcing.scaled(eps)
        tr = cls(n, c.params, f).solve(c.shape, (0.0, 1.5), t_eval=te, rtol=1e-11)
        assert tr.success, tr.message
        return dg.observed_displacement(tr, window) / (window[1] - window[0]) / eps**2

    eps = [0.4, 0.2, 0.1, 0.05, 0.025]
    n = 32 if _spectral(cls) else 64
    R = [mean_speed(e, n) for e in eps]
    dR = np.diff(R)
    assert np.all(dR * dR[0] > 0), (cls.name, R)           # one sign: a monotone remainder
    q = dg.fit_order(eps[:-1], np.abs(dR))
    assert abs(q - 2.0) <= ORDER_WINDOW, (cls.name, R, q)
    a_n = R[-1] - dR[-1] / (2**q - 1)
    a_half = mean_speed(eps[-1], n // 2)
    a_half = a_half - dR[-1] / (2**q - 1)               # same eps-extrapolation (N-independent)
    est = abs(a_n - a_half) / (1.0 if _spectral(cls) else 2 ** cls.space_order - 1)
    assert abs(a_n - U_lin) <= 3 * est + 1e-4 * abs(U_lin), (cls.name, a_n, U_lin, est)


def _perturbed_states(cls, seed):
    """``(n, F, x, z, xdot)`` at N = 8 and 64: the wave test's initial state plus 0.05 times
    seeded normal noise, with the banded DAE's consistent algebraic state and rates at t = 0.3."""
    c = get_case("wave")
    rng = np.random.default_rng(seed)
    for n in (8, 64):
        F = cls(n, c.params, c.forcing)
        x = F._initial_x(c.shape) + 0.05 * rng.standard_normal(F._build()["nx"])
        yield (n, F, x, *F.consistent_z(x, 0.3))


@pytest.mark.parametrize("cls", METHOD_A, ids=[c.name for c in METHOD_A])
def test_method_a_banded_matches_dense(cls):
    """The banded DAE's consistent algebraic state equals a dense solve of the same residual
    (both variants: a dense central-difference Jacobian of g in z, Newton with
    ``numpy.linalg.solve`` -- no CasADi sparsity, no sparse LU), the rates of ``method_a``
    equal its independent dense assembly (``dense_velocity_method_a``), and the algebraic
    Jacobian has O(N) non-zeros (banded)."""
    from rftbench.formulations.method_a import dense_velocity_method_a

    def dense_newton(g, x, t, nz):
        """Chord iteration with the dense difference Jacobian at z = 0."""
        z = np.zeros(nz)
        J = np.empty((nz, nz))
        for j in range(nz):
            e = np.zeros(nz)
            e[j] = 1e-6
            J[:, j] = (np.asarray(g(x, e, t)[0]).ravel()
                       - np.asarray(g(x, -e, t)[0]).ravel()) / 2e-6
        for _ in range(50):
            dz = np.linalg.solve(J, -np.asarray(g(x, z, t)[0]).ravel())
            z += dz
            if np.max(np.abs(dz)) <= 1e-13 * max(1.0, np.max(np.abs(z))):
                break
        return z

    c = get_case("wave")
    for n, F, x, z, xdot in _perturbed_states(cls, 7):
        g, J = F._build()["g"](x, z, 0.3)
        assert J.nnz() <= 20 * F._build()["nz"]
        assert np.max(np.abs(np.asarray(g))) <= 1e-9 * n**2
        zd = dense_newton(F._build()["g"], x, 0.3, F._build()["nz"])
        assert np.max(np.abs(zd - z)) <= 1e-9 * max(1.0, np.max(np.abs(z))), (
            cls.name, n, np.max(np.abs(zd - z)))
        if cls is MethodA:
            dense = dense_velocity_method_a(x[2:], 0.3, c.forcing, c.params.gamma)
            assert np.max(np.abs(dense - xdot)) <= 1e-10 * np.max(np.abs(dense)) * n**2


def _dense_velocity_printed(xs: np.ndarray, t: float, forcing: Forcing, gamma: float):
    r"""``method_a_printed``'s rates assembled densely from the printed equations, written
    out without the DAE's auxiliary unknowns (node velocities, running sums) and solved with
    ``numpy.linalg.solve``.

    ``xs = (x_0, y_0, theta_1..theta_{N-1})`` (the differential state).  With :math:`h=1/N`,
    :math:`\mathbf e_{n,i}=(-\sin\theta_i,\cos\theta_i)`, :math:`\kappa_{0,j}`,
    :math:`(\kappa_0)_{s,j}` at the midpoints :math:`s_{j-1/2}` (reading 1 of
    :class:`MethodAPrinted`):

    * eq. ``our_disc0``: :math:`\theta_N=\theta_{N-1}+\kappa_{0,N}/N-(\kappa_0)_{s,N}/(2N^2)`,
      and its time derivative :math:`\dot\theta_N=\dot\theta_{N-1}+\partial_t\kappa_{0,N}/N
      -\partial_t(\kappa_0)_{s,N}/(2N^2)` (reading 5);
    * midpoint velocities :math:`\dot{\mathbf X}_{i-1/2}=\dot{\mathbf X}_0+h\sum_{k<i}
      \mathbf e_{n,k}\dot\theta_k+\tfrac h2\mathbf e_{n,i}\dot\theta_i` (reading 3: the
      derivative of eq. ``Xparam``);
    * eq. ``our_disc1_1``: :math:`h\,\mathbf e_{n,1}\cdot\mathsf M_1\dot{\mathbf X}_{1/2}
      =-N^2(2\theta_2-2\theta_1)+2N\kappa_{0,1}`;
    * eq. ``our_disc1``, :math:`j=2..N-1`: :math:`h\,\mathbf e_{n,j}\cdot\sum_{i\le j}
      \mathsf M_i\dot{\mathbf X}_{i-1/2}=-N^2(\theta_{j-1}-2\theta_j+\theta_{j+1})
      +(\kappa_0)_{s,j}`;
    * eq. ``our_disc2`` over :math:`i=1..N` (reading 4): :math:`h\sum_i\mathsf M_i
      \dot{\mathbf X}_{i-1/2}=0`,

    with :math:`\mathsf M_i=\mathsf I-\tfrac{\gamma}{1+\gamma}\mathbf e_{t,i}\mathbf e_{t,i}^T`
    (eq. ``h_solve``) as a 2x2 matrix.  :math:`N+1` equations, affine in the :math:`N+1`
    unknowns :math:`u=(\dot x_0,\dot y_0,\dot\theta_1..\dot\theta_{N-1})`: the columns are
    the images of the unit vectors, the constant part (the :math:`\dot\theta_N` forcing) the
    image of 0.  Returns ``(theta_N, u)``."""
    n = xs.size - 1
    h = 1.0 / n
    mid = (np.arange(n) + 0.5) * h
    k0, k0s = forcing.kappa0(mid, t), forcing.kappa0(mid, t, 1)
    th = np.append(xs[2:], xs[-1] + k0[-1] / n - k0s[-1] / (2 * n * n))
    om_n = (forcing.kappa0_t(mid[-1], t) / n
            - forcing.kappa0_t(mid[-1], t, 1) / (2 * n * n))      # omega_N - omega_{N-1}
    en = np.stack([-np.sin(th), np.cos(th)], axis=1)
    et = np.stack([np.cos(th), np.sin(th)], axis=1)
    M = np.eye(2) - gamma / (1 + gamma) * np.einsum("ia,ib->iab", et, et)

    def lhs(u, const):
        om = np.append(u[2:], u[-1] + const)       # omega_N = omega_{N-1} + const
        lhs_rows = np.empty(n + 1)
        Q = np.zeros(2)
        v = u[:2].copy()                       # X_0 + h sum_{k<i} e_k om_k
        for i in range(n):
            Q = Q + M[i] @ (v + 0.5 * h * en[i] * om[i])
            v = v + h * en[i] * om[i]
            if i < n - 1:
                lhs_rows[i] = h * en[i] @ Q
        lhs_rows[n - 1:] = h * Q
        return lhs_rows

    rhs = np.empty(n + 1)
    rhs[0] = -n * n * (2 * th[1] - 2 * th[0]) + 2 * n * k0[0]
    j = np.arange(1, n - 1)
    rhs[1:n - 1] = -n * n * (th[j - 1] - 2 * th[j] + th[j + 1]) + k0s[j]
    rhs[n - 1:] = 0.0
    b0 = lhs(np.zeros(n + 1), om_n)
    A = np.stack([lhs(e, 0.0) for e in np.eye(n + 1)], axis=1)
    return th[-1], np.linalg.solve(A, rhs - b0)


def test_method_a_printed_matches_its_printed_equations():
    """``method_a_printed``'s banded DAE (CasADi residual with node-velocity and running-sum
    unknowns, sparse LU) against the dense assembly of eqs. ``our_disc0``-``our_disc2``
    (:func:`_dense_velocity_printed`: the printed sums written out, no shared code) at a
    perturbed state of the wave test, N = 8 and 64: the algebraic angle theta_N and the rates
    agree to 1e-10 relative times N^2 (the rows carry factors N^2; measured 6.9e-15 at N = 8,
    3.3e-13 at N = 64; theta_N to 3e-18).  The dense assembly with the printed midpoint sum
    (``1.5 h`` for the own segment) or 0.9 (kappa_0)_s in ``our_disc1`` fails it (0.99, 9.6e-3)."""
    c = get_case("wave")
    for n, F, x, z, xdot in _perturbed_states(MethodAPrinted, 11):
        thN, u = _dense_velocity_printed(x, 0.3, c.forcing, c.params.gamma)
        assert abs(thN - z[0]) <= 1e-13 * max(1.0, abs(thN)), (n, thN, z[0])
        err = np.max(np.abs(u - xdot)) / np.max(np.abs(u))
        assert err <= 1e-10 * n**2, (n, err)


def test_method_a_variants_share_their_limit():
    """The printed and the consistent variant converge to the same limit: their difference
    shrinks at first order (the printed variant's order), least squares over N = 16..128 within
    +-0.15 (measured 0.185 .. 0.0218, local slopes 1.03 1.03 1.02)."""
    c = get_case("wave")
    d = []
    ns = [16, 32, 64, 128]
    for n in ns:
        a = MethodA(n, c.params, c.forcing).solve(c.shape, (0, c.t_end), t_eval=[0, c.t_end],
                                                  rtol=RTOL_FINE)
        b = MethodAPrinted(n, c.params, c.forcing).solve(c.shape, (0, c.t_end),
                                                         t_eval=[0, c.t_end], rtol=RTOL_FINE)
        d.append(np.max(np.abs(a.X[-1] - b.X[-1])))
    p = -dg.fit_order(ns, d)
    assert abs(p - 1.0) <= ORDER_WINDOW, d


def test_energy_identity_method_a():
    r"""Energy identity (eqs. ``Theta_energy``/``energy``) from the samples of ``method_a``,
    passive and compatible initial shape: :math:`dG/dt + D = 0` with residual (relative to
    max D) decaying at second order in N: least squares over N = 16..128 within +-0.15
    (measured 7.9e-3 .. 1.1e-4, local slopes 2.02 2.07 2.11)."""
    params, f = Params(), Forcing((), 2 * math.pi, "0")
    shape = _compatible_shape(20.0)
    te = np.linspace(0.0, 0.004, 161)
    res = []
    ns = [16, 32, 64, 128]
    for n in ns:
        tr = MethodA(n, params, f).solve(shape, (0.0, te[-1]), t_eval=te, rtol=1e-11)
        r = dg.energy_identity_residual(tr)
        res.append(np.max(np.abs(r[2:-2])))
    p = -dg.fit_order(ns, res)
    assert abs(p - 2.0) <= ORDER_WINDOW, res
    assert res[-1] < 1e-3, res


def test_printed_force_balance_upper_limit_is_singular():
    """Documents reading 4 of ``method_a_printed``: with ``our_disc2`` summed to N-1 as
    printed, the velocity system is exactly singular (the smallest singular value of the
    algebraic Jacobian is at round-off, the next one is not), so the scheme is not
    well-defined and the registered variant sums to N."""
    import casadi as ca

    class _Literal(MethodAPrinted):
        name = "_literal_sum_to_n_minus_1"

        def _dae(self):
            x, z, t, ode, alg = super()._dae()
            block = z[3:]                       # vec of the 5 x N block (omega, V, Q)
            i = 5 * (self.n - 2)                # column of segment N-1
            return x, z, t, ode, ca.vertcat(alg[:-2], block[i + 3], block[i + 4])

    c = get_case("wave")
    for cls in (_Literal, MethodAPrinted):
        F = cls(12, c.params, c.forcing)
        b = F._build()
        x = F._initial_x(c.shape) + 0.01 * np.cos(np.arange(b["nx"]))
        _, J = b["g"](x, np.zeros(b["nz"]), 0.1)
        sv = np.linalg.svd(np.asarray(ca.DM(J)), compute_uv=False)
        ratio = sv[-1] / sv[-2]
        if cls is _Literal:
            assert ratio < 1e-10, sv[-3:]
        else:
            assert ratio > 1e-3, sv[-3:]
