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
from rftbench.formulations.moreau import MoreauLinks, MoreauPrinted
from rftbench.eigen import eigenvalues
from rftbench.linear.theory import LinearPeriodicSolution
from rftbench.model import Forcing, Harmonic, Params, Poly, Shape, straight

FORMS = list(FORMULATIONS.values())
IDS = [c.name for c in FORMS]
METHOD_A = [MethodA, MethodAPrinted]

#: tolerance of adaptive runs whose time error must be negligible against the space error
RTOL_FINE = 1e-9
ORDER_WINDOW = 0.15


def _end_vanishing_case():
    r"""An active forcing vanishing with its s-derivative at both ends,
    :math:`\kappa_0=30\,s^2(1-s)^2\cos2\pi t-60\,s^2(1-s)^2(s-\tfrac12)\sin2\pi t`, from a
    straight fibre to t = 0.17."""
    p = Poly((0.0, 0.0, 1.0, -2.0, 1.0))                  # s^2 (1-s)^2
    q = Poly((0.0, 0.0, -0.5, 2.0, -2.5, 1.0))            # s^2 (1-s)^2 (s - 1/2)
    f = Forcing((Harmonic(1, 30.0 * p, 60.0 * q),), 2 * math.pi, "end-vanishing")
    return f, straight(), 0.17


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


def _compatible_shape(a=20.0):
    r""":math:`\kappa_{in}=a\,s^2(1-s)^2` (:math:`\kappa=\kappa_s=0` at the ends: compatible with
    the passive boundary conditions, so no initial layer spoils time orders)."""
    return Shape(Poly((0.0, 0.0, 0.0, a / 3, -a / 2, a / 5)), (0.0, 0.0), "compatible")


#: fixed-step formulations whose *positions* on the compatible problem below are measured to
#: be pre-asymptotic at these steps (strict xfail: an improvement shows up as XPASS)
_POSITION_LAYER = {
    "method_a": "tangent-angle unknowns: the unresolved stiff transient (kappa_in != kappa0(., 0)"
                " excites all modes) leaves a dt-dependent rigid offset through the nonlinear "
                "kinematics X = X0 + int e_t; measured slopes 1.18, 1.49, 1.70, 1.82, 1.88 for "
                "m = 10..640 (fit 1.46 on m = 10..160); curvature is second order (2.88, 2.23, "
                "2.13, 2.07, 2.04); not the first step: a graded start (K = 6..20 geometric "
                "sub-steps of ratio 2 filling the first step, variable-step BDF2) measured "
                "slopes 0.98, 1.42, 1.67, 1.79 (fit 1.36); see "
                "test_time_order_fixed_step_method_a_wave",
    "method_a_printed": "as method_a (measured fit 1.52 on m = 10..160; curvature 2.87, 2.22, "
                        "2.13)",
    "moreau": "as method_a (tangent-angle unknowns, SBDF2): measured position slopes 1.19, "
              "1.51, 1.72, 1.84, 1.90 for m = 10..640 (fit 1.47 on m = 10..160); curvature "
              "2.85, 2.22, 2.13, 2.07, 2.04; test_time_order_fixed_step_method_a_wave checks the shape",
    "moreau_links": "as moreau: position slopes 1.18, 1.50, 1.71, 1.83, 1.88 (fit 1.47); "
                    "curvature 2.85, 2.22, 2.13, 2.07, 2.04"}

#: formulations whose spatial error in the decay rate at N = 64 is below the time error of
#: their adaptive integrator at ``RTOL_FINE`` (strict xfail: an improvement shows up as XPASS)
_RATE_TIME_FLOOR = {
    "moreau_links": "rate errors vs 2 lambda_1 at rtol = 1e-9: 1.2e-5, 1.0e-6, 3.9e-7 for "
                    "N = 16, 32, 64; the linearised lambda_1 of the scheme is 1.1e-5, 6.5e-7, "
                    "~1.6e-7 off (second order), so N = 64 sits on the VSBDF2 time floor "
                    "(~3e-7); at rtol = 1e-11 N = 16 gives 1001.1228 against 2 lambda_1 = "
                    "1001.1278 (tests/unit/test_moreau.py::"
                    "test_linearised_lambda1_converges_at_second_order)"}


def _fixed_step_params():
    out = []
    for c in FORMS:
        if "dt" not in c.step_modes:
            continue
        marks = ([pytest.mark.xfail(strict=True, reason=_POSITION_LAYER[c.name])]
                 if c.name in _POSITION_LAYER else [])
        out.append(pytest.param(c, id=c.name, marks=marks))
    return out


@pytest.mark.parametrize("cls", _fixed_step_params())
def test_time_order_fixed_step(cls):
    """Time order at fixed N = 32 from successive step halvings (no reference bias): the
    differences |X_dt - X_dt/2| decay like dt^q, q the declared time order.  Active forcing
    vanishing at the ends with a compatible initial shape (compatible boundary values; the
    interior mismatch kappa_in != kappa0(., 0) still excites a fast transient, which the
    tangent-angle formulations turn into a rigid offset: ``_POSITION_LAYER``)."""
    f, _, _ = _end_vanishing_case()
    params, shape, t_end, n = Params(), _compatible_shape(), 0.02, 32
    steps = [10, 20, 40, 80, 160]
    X = []
    for m in steps:
        tr = cls(n, params, f).solve(shape, (0.0, t_end), t_eval=[0.0, t_end], dt=t_end / m)
        assert tr.success, tr.message
        X.append(tr.X[-1])
    diffs = [np.max(np.abs(X[i] - X[i + 1])) for i in range(len(X) - 1)]
    q = dg.fit_order([t_end / m for m in steps[:-1]], diffs)
    assert abs(q - cls.time_order) <= ORDER_WINDOW, (cls.name, q, diffs)


#: tangent-angle formulations with a fixed-step mode whose shape is checked on the wave test
SHAPE_TIME_ORDER = METHOD_A + [MoreauPrinted, MoreauLinks]


@pytest.mark.parametrize("cls", SHAPE_TIME_ORDER, ids=[c.name for c in SHAPE_TIME_ORDER])
def test_time_order_fixed_step_method_a_wave(cls):
    """Method (a) in its ``dt`` mode (BDF2), and the Moreau variants in theirs (SBDF2;
    measured curvature slopes 2.85, 2.22, 2.13, 2.07, 2.04 on the compatible problem), on the
    Appendix wave test, where the initial data
    are incompatible with the torque-free ends: the curvature at t = 0.17 (the shape forgets
    the initial layer at rate lambda_1; positions keep a dt-dependent rigid offset) converges at
    the declared time order.  N = 32, dt = 0.17/m, m = 100..1600 (lambda_1 dt <= 1), successive
    differences, least squares over 4 of them.  Restricted to Method (a): the Method (b)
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
    a rtol = 1e-11 IDAS run, divided by the (dt, dt/2) difference, is the Richardson constant
    1/(1 - 2^-q) ~ 4/3 within 20%, at outputs off the step grid (quadratic interpolation) after
    the initial layer of the wave test (t >= 0.025, lambda_1 t >= 12; the shape, not the
    positions: see ``_POSITION_LAYER``)."""
    c = get_case("wave")
    n, T = 16, 0.05
    te = np.linspace(0.0, T, 7)                    # not commensurate with dt: interpolated
    ref = cls(n, c.params, c.forcing).solve(c.shape, (0.0, T), t_eval=te, rtol=1e-11)
    a, b = (cls(n, c.params, c.forcing).solve(c.shape, (0.0, T), t_eval=te, dt=dt)
            for dt in (T / 200, T / 400))
    assert ref.success and a.success and b.success
    late = te >= 0.025
    err = np.max(np.abs(a.raw.kappa[late] - ref.raw.kappa[late]))
    diff = np.max(np.abs(a.raw.kappa[late] - b.raw.kappa[late]))
    assert abs(err / diff - 1.0 / (1.0 - 2.0 ** -cls.time_order)) <= 0.2 * 4 / 3, (err, diff)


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
    """Adaptive methods: the global error against a tight-tolerance run (same N) is within a
    fixed multiple of the requested tolerance and decreases as the tolerance decreases."""
    c = get_case("wave")
    n, T = 32, c.t_end
    ref = cls(n, c.params, c.forcing).solve(c.shape, (0.0, T), t_eval=[0.0, T], rtol=1e-12)
    errs = []
    for rtol in [1e-5, 1e-6, 1e-7, 1e-8]:
        tr = cls(n, c.params, c.forcing).solve(c.shape, (0.0, T), t_eval=[0.0, T], rtol=rtol)
        e = np.max(np.abs(tr.X[-1] - ref.X[-1]) / (rtol + rtol * np.abs(ref.X[-1])))
        errs.append(e * rtol)
        assert e < 50.0, (cls.name, rtol, e)
    assert all(errs[i + 1] < errs[i] for i in range(len(errs) - 1)), errs


@pytest.mark.parametrize("cls", [
    pytest.param(c, id=c.name, marks=[pytest.mark.xfail(strict=True,
                                                        reason=_RATE_TIME_FLOOR[c.name])]
                 if c.name in _RATE_TIME_FLOOR else []) for c in FORMS])
def test_passive_relaxation_energy_and_decay_rate(cls):
    r"""Semicircle, :math:`\kappa_0\equiv0`: :math:`G=\frac12\int\kappa^2` never increases, and
    its late-time decay rate tends to :math:`2\lambda_1` (:math:`G` is quadratic in
    :math:`\kappa\sim e^{-\lambda_1t}\psi_1`, so the rate is twice the eigenvalue
    :math:`\lambda_1=\xi_1^4\approx500.56`).

    The rate is fitted on :math:`t\in[0.01,0.02]` (G falls by ~e^{-10} there) at N = 16, 32, 64;
    its error must converge at least at the declared space order, and the Richardson
    extrapolation (observed order) must match :math:`2\lambda_1` within 2e-3 plus the
    time-stepping bias of a fixed step (backward Euler: :math:`\lambda_1\Delta t/2`; order q:
    :math:`(\lambda_1\Delta t)^q`).
    """
    c = get_case("semicircle")
    lam1 = float(eigenvalues(1)[0])
    te = np.linspace(0.0, 0.02, 81)
    dt = 1e-5
    rates = []
    for n in [16, 32, 64]:
        kw = {"rtol": RTOL_FINE} if "rtol" in cls.step_modes else {"dt": dt}
        tr = cls(n, c.params, c.forcing).solve(c.shape, (0.0, te[-1]), t_eval=te, **kw)
        assert tr.success, tr.message
        G = dg.elastic_energy(tr)
        assert np.all(np.diff(G) <= 1e-12 * G[0]), f"{cls.name}: G increased at N={n}"
        late = te >= 0.01
        rates.append(-np.polyfit(te[late], np.log(G[late]), 1)[0])
    e = np.abs(np.array(rates) / (2 * lam1) - 1.0)
    observed = math.log2(e[1] / e[2])
    assert observed >= cls.space_order - ORDER_WINDOW, (cls.name, rates, observed)
    extrap = rates[2] + (rates[2] - rates[1]) / (2 ** observed - 1)
    bias = 0.0
    if "rtol" not in cls.step_modes:
        q = cls.time_order or 1.0
        bias = lam1 * dt / 2 if q == 1 else (lam1 * dt) ** q
    assert abs(extrap / (2 * lam1) - 1) <= 2e-3 + bias, (cls.name, rates, extrap)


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


@pytest.mark.parametrize("cls", FORMS, ids=IDS)
def test_reflection_converges(cls):
    """Reflection s -> 1-s: X'(s,t) = X(1-s,t) up to the discretisation error, bounded here by
    5x the difference between N and 2N of the same method (a symmetric scheme gives ~0)."""
    c, f_ref, shape_ref = _reflected_problem()
    T = 0.05
    out = {}
    for n in (16, 32):
        kw = {"rtol": 1e-10} if "rtol" in cls.step_modes else {"dt": T / 50}
        a = cls(n, c.params, c.forcing).solve(c.shape, (0.0, T), t_eval=[0.0, T], **kw)
        b = cls(n, c.params, f_ref).solve(shape_ref, (0.0, T), t_eval=[0.0, T], **kw)
        assert a.success and b.success
        out[n] = (a.X[-1], b.X[-1][::-1])
    err = np.max(np.abs(out[16][0] - out[16][1]))
    disc = np.max(np.abs(out[16][0] - out[32][0][::2]))
    assert err <= 5 * disc + 1e-8, (cls.name, err, disc)


def test_method_a_reflection_exact():
    """``method_a`` is exactly reflection-equivariant (its half-cell quadratures from the left
    and from the right add up to the full force balance): agreement to the tolerance."""
    c, f_ref, shape_ref = _reflected_problem()
    T, n, rtol = 0.05, 24, 1e-10
    a = MethodA(n, c.params, c.forcing).solve(c.shape, (0.0, T), t_eval=[0.0, T], rtol=rtol)
    b = MethodA(n, c.params, f_ref).solve(shape_ref, (0.0, T), t_eval=[0.0, T], rtol=rtol)
    err = np.max(np.abs(a.X[-1] - b.X[-1][::-1]))
    assert err <= 100 * rtol, err


@pytest.mark.parametrize("cls", METHOD_A, ids=[c.name for c in METHOD_A])
def test_linear_limit_method_a(cls):
    r"""Linear limit (Thm. ``thm:swimming``), Method (a) only: for :math:`\varepsilon F` of case
    6 the mean speed over a period, divided by :math:`\varepsilon^2`, tends to the linear
    :math:`\langle U\rangle` (``LinearPeriodicSolution.mean_speed``); the remainder
    :math:`R(\varepsilon)=\bar U/\varepsilon^2-\langle U\rangle` behaves like
    :math:`\varepsilon^{2}` (the x-speed is even in :math:`\varepsilon`: :math:`\kappa_0\mapsto
    -\kappa_0` is the mirror image y -> -y), measured from three amplitudes.

    Restricted to Method (a) because a fixed-step method needs ~1e4 steps per amplitude for
    a 1e-4 relative speed: too slow for CI.  The extrapolated :math:`\varepsilon\to0` value is
    compared with the linear theory within 3x the spatial error estimated from N and N/2
    (Richardson with the declared order).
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

    eps = [0.2, 0.1, 0.05]
    n = 64
    R = [mean_speed(e, n) for e in eps]
    q = math.log2((R[0] - R[1]) / (R[1] - R[2]))
    assert abs(q - 2.0) <= 0.3, (cls.name, R, q)
    a_n = R[2] - (R[1] - R[2]) / (2**q - 1)
    a_half = mean_speed(eps[2], n // 2)
    a_half = a_half - (R[1] - R[2]) / (2**q - 1)      # same eps-extrapolation (N-independent)
    est = abs(a_n - a_half) / (2 ** cls.space_order - 1)
    assert abs(a_n - U_lin) <= 3 * est + 1e-4 * abs(U_lin), (cls.name, a_n, U_lin, est)


@pytest.mark.parametrize("cls", METHOD_A, ids=[c.name for c in METHOD_A])
def test_method_a_banded_matches_dense(cls):
    """The banded DAE's consistent rates equal a dense assembly of the same system
    (``method_a``), and the algebraic Jacobian has O(N) non-zeros (banded)."""
    from rftbench.formulations.method_a import dense_velocity_method_a

    c = get_case("wave")
    rng = np.random.default_rng(7)
    for n in (8, 64):
        F = cls(n, c.params, c.forcing)
        x = F._initial_x(c.shape) + 0.05 * rng.standard_normal(F._build()["nx"])
        z, xdot = F.consistent_z(x, 0.3)
        g, J = F._build()["g"](x, z, 0.3)
        assert J.nnz() <= 20 * F._build()["nz"]
        assert np.max(np.abs(np.asarray(g))) <= 1e-9 * n**2
        if cls is MethodA:
            dense = dense_velocity_method_a(x[2:], 0.3, c.forcing, c.params.gamma)
            assert np.max(np.abs(dense - xdot)) <= 1e-10 * np.max(np.abs(dense)) * n**2


def test_method_a_variants_share_their_limit():
    """The printed and the consistent variant converge to the same limit: their difference
    shrinks at first order (the printed variant's order)."""
    c = get_case("wave")
    d = []
    for n in (32, 64, 128):
        a = MethodA(n, c.params, c.forcing).solve(c.shape, (0, c.t_end), t_eval=[0, c.t_end],
                                                  rtol=RTOL_FINE)
        b = MethodAPrinted(n, c.params, c.forcing).solve(c.shape, (0, c.t_end),
                                                         t_eval=[0, c.t_end], rtol=RTOL_FINE)
        d.append(np.max(np.abs(a.X[-1] - b.X[-1])))
    p = -dg.fit_order([32, 64, 128], d)
    assert abs(p - 1.0) <= ORDER_WINDOW, d


def test_energy_identity_method_a():
    r"""Energy identity (eqs. ``Theta_energy``/``energy``) from the samples of ``method_a``,
    passive and compatible initial shape: :math:`dG/dt + D = 0` with residual (relative to
    max D) decaying at second order in N."""
    params, f = Params(), Forcing((), 2 * math.pi, "0")
    shape = _compatible_shape(20.0)
    te = np.linspace(0.0, 0.004, 161)
    res = []
    for n in (32, 64, 128):
        tr = MethodA(n, params, f).solve(shape, (0.0, te[-1]), t_eval=te, rtol=1e-11)
        r = dg.energy_identity_residual(tr)
        res.append(np.max(np.abs(r[2:-2])))
    p = -dg.fit_order([32, 64, 128], res)
    assert p >= 2.0 - ORDER_WINDOW, res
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
