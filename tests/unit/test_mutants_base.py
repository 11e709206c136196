"""Sharper tests of the formulation contract (``rftbench/formulations/base.py``), written for
mutation testing (``reference/mutation/summary.md``).

mutmut 3 imports the package once and forks per mutant, so code that runs when the shipped
formulations are registered (``Tuning``, ``register``, ``get_tuning``) has already run with the
original code; these tests build ``Tuning``s and register a throwaway :class:`Formulation`
subclass *at test time* (removed from ``FORMULATIONS`` again), and drive
:meth:`Formulation.solve` through it, without a real solver.
"""
import math

import casadi as ca
import numpy as np
import pytest

from rftbench._util import InputError
from rftbench.formulations import base
from rftbench.formulations.base import (FORMULATIONS, Formulation, RawSolution, SolverFailure,
                                        Tuning, WorkCounters, formulation_fingerprint,
                                        forcing_sx, get_formulation, idas_iteration_matrix,
                                        idas_message, register)
from rftbench.model import Forcing, Harmonic, Params, Poly, straight


# ------------------------------------------------------------------------------ Tuning
def test_tuning_defaults_and_conversion():
    t = Tuning(ns=[4, 8, 16, 32, 64], dts=[1, 0.5, 0.25, 0.125, 0.0625], n_swim=np.int64(8))
    assert t.ns == (4, 8, 16, 32, 64) and all(type(a) is int for a in t.ns)
    assert t.dts == (1.0, 0.5, 0.25, 0.125, 0.0625) and all(type(a) is float for a in t.dts)
    d = Tuning().as_dict()
    assert d == {"ns": (16, 32, 64, 128, 256), "ns_quick": (8, 16, 32, 64, 128), "dts": (),
                 "rtols": (), "rtol_fine": None, "dt_fine": None, "dt_swim": None,
                 "ns_decay": (16, 32, 64, 128), "ns_energy": (32, 64, 128), "n_swim": 64,
                 "n_swim_quick": 16, "ns_case6": (), "ns_case6_quick": (), "ladder": "doubling"}
    assert Tuning(ns_case6=(4, 8, 16, 32, 64)).ns_case6 == (4, 8, 16, 32, 64)
    assert Tuning(ns_case6_quick=(4, 8, 16, 32, 64)).ns_case6_quick == (4, 8, 16, 32, 64)
    assert Tuning(rtols=(1e-3, 1e-4, 1e-5, 1e-6, 1e-7)).rtols[-1] == 1e-7
    assert Tuning(ns=(5, 7, 9, 11, 13), ns_quick=(5, 7, 9, 11, 13), ladder="arithmetic",
                  ns_decay=(5, 7, 9, 11), ns_energy=(8, 16, 32)).ns == (5, 7, 9, 11, 13)


@pytest.mark.parametrize("kw, msg", [
    ({"ladder": "geometric"}, "Tuning.ladder must be 'doubling' or 'arithmetic', got 'geometric'"),
    ({"ns": (16, 32, 64, 128)}, "Tuning.ns must be >= 5 resolutions >= 2 doubling, got "
                                "(16, 32, 64, 128)"),
    ({"ns_quick": (8, 16, 32, 64, 100)}, "Tuning.ns_quick must be >= 5 resolutions >= 2 "
                                         "doubling, got (8, 16, 32, 64, 100)"),
    ({"ns_decay": (16, 32, 64)}, "Tuning.ns_decay must be >= 4 resolutions >= 2 doubling, got "
                                 "(16, 32, 64)"),
    ({"ns_energy": (32, 64)}, "Tuning.ns_energy must be >= 3 resolutions >= 2 doubling, got "
                              "(32, 64)"),
    ({"ns": (1, 2, 4, 8, 16)}, "Tuning.ns must be >= 5 resolutions >= 2 doubling"),
    ({"ns": (4.0, 8, 16, 32, 64)}, "Tuning.ns must be >= 5 resolutions >= 2 doubling"),
    ({"ns": (True, 2, 4, 8, 16)}, "Tuning.ns must be >= 5 resolutions >= 2 doubling"),
    ({"ladder": "arithmetic", "ns": (5, 7, 9, 12, 14)},
     "Tuning.ns must be >= 5 resolutions >= 2 with a constant increment, got (5, 7, 9, 12, 14)"),
    ({"ladder": "arithmetic", "ns": (10, 8, 6, 4, 2)}, "Tuning.ns must be >= 5 resolutions >= 2 "
                                                      "with a constant increment"),
    ({"ladder": "arithmetic", "ns": (4, 4, 4, 4, 4)}, "Tuning.ns must be >= 5 resolutions >= 2 "
                                                      "with a constant increment"),
    # every *second* difference is constant, the successive ones are not
    ({"ladder": "arithmetic", "ns": (2, 3, 5, 6, 8)}, "Tuning.ns must be >= 5 resolutions >= 2 "
                                                      "with a constant increment"),
    # the case-6 ladders must double even beside an arithmetic main ladder
    ({"ladder": "arithmetic", "ns": (5, 7, 9, 11, 13), "ns_quick": (5, 7, 9, 11, 13),
      "ns_case6": (4, 6, 8, 10, 12)},
     "Tuning.ns_case6 must be empty or >= 5 doubling resolutions >= 2, got (4, 6, 8, 10, 12)"),
    ({"ns_case6_quick": (4, 6, 8, 10, 12)}, "Tuning.ns_case6_quick must be empty or >= 5 "
                                            "doubling resolutions >= 2"),
    ({"ns_case6": (4, 8, 16, 32)}, "Tuning.ns_case6 must be empty or >= 5 doubling "
                                   "resolutions >= 2, got (4, 8, 16, 32)"),
    ({"ns_case6_quick": (4, 8, 16, 32, 60)}, "Tuning.ns_case6_quick must be empty or >= 5 "
                                             "doubling resolutions >= 2, got (4, 8, 16, 32, 60)"),
    ({"n_swim": 6.0}, "Tuning.n_swim must be an even integer >= 4, got 6.0"),
    ({"n_swim": True}, "Tuning.n_swim must be an even integer >= 4, got True"),
    ({"n_swim": 2}, "Tuning.n_swim must be an even integer >= 4, got 2"),
    ({"n_swim_quick": 9}, "Tuning.n_swim_quick must be an even integer >= 4, got 9"),
    ({"dts": (0.1, 0.05, 0.025, 0.0125)}, "Tuning.dts must be empty or >= 5 positive values, "
                                          "got (0.1, 0.05, 0.025, 0.0125)"),
    ({"dts": (0.1, 0.05, 0.0, 0.01, 0.005)}, "Tuning.dts must be empty or >= 5 positive"),
    ({"rtols": (1e-3, 1e-4, math.inf, 1e-6, 1e-7)}, "Tuning.rtols must be empty or >= 5 "
                                                    "positive values"),
])
def test_tuning_refuses(kw, msg):
    with pytest.raises(InputError) as e:
        Tuning(**kw)
    assert str(e.value).startswith(msg)


def test_arithmetic_ladder_accepts_doubling_only_for_decay_and_energy():
    kw = dict(ladder="arithmetic", ns=(5, 7, 9, 11, 13), ns_quick=(5, 7, 9, 11, 13))
    assert Tuning(**kw, ns_decay=(8, 16, 32, 64), ns_energy=(8, 16, 32)).ns_decay == (8, 16, 32, 64)
    with pytest.raises(InputError, match="Tuning.ns must"):
        Tuning(**{**kw, "ns": (4, 8, 16, 32, 64)}, ns_decay=(8, 16, 32, 64),
               ns_energy=(8, 16, 32))


@pytest.mark.parametrize("q, fine, swim", [(None, 2.5e-4, 5e-4),
                                           (0.5, 2.5e-4, 5e-4), (1.0, 2.5e-4, 5e-4),
                                           (1.5, 1e-3 * 4 ** -0.5, 1e-3 * 2 ** -0.5),
                                           (2.0, 1e-3, 1e-3), (4.0, 1e-3, 1e-3)])
def test_default_tuning_from_modes_and_order(q, fine, swim):
    t = Tuning.default(["dt"], q)
    assert t.dts == tuple(0.17 / (100 * 2 ** k) for k in range(5))
    assert math.isclose(t.dt_fine, fine, rel_tol=1e-15)
    assert math.isclose(t.dt_swim, swim, rel_tol=1e-15)
    assert t.rtols == () and t.rtol_fine is None
    r = Tuning.default(iter(["rtol"]), q)
    assert r.rtols == (1e-5, 1e-6, 1e-7, 1e-8, 1e-9) and r.rtol_fine == 1e-9
    assert r.dts == () and r.dt_fine is None and r.dt_swim is None
    both = Tuning.default({"dt", "rtol"}, q)
    assert both.dts == t.dts and both.rtols == r.rtols
    assert Tuning.default((), q) == Tuning()


def test_resolutions_are_every_battery_n_ascending():
    t = Tuning(ns=(4, 8, 16, 32, 64), ns_quick=(6, 12, 24, 48, 96), ns_decay=(10, 20, 40, 80),
               ns_energy=(14, 28, 56), n_swim=36, n_swim_quick=26)
    assert t.resolutions() == (4, 6, 8, 10, 12, 13, 14, 16, 18, 20, 24, 26, 28, 32, 36, 40, 48,
                               56, 64, 80, 96)


# ------------------------------------------------------------------------------ registration
class _Toy(Formulation):
    """A throwaway formulation: a straight filament at rest (or a planted failure)."""

    name = "_toy_mutants"
    description = "test only"
    paper_ref = "none"
    space_order = 2.0
    time_order = 1.0
    step_modes = frozenset({"dt", "rtol"})
    min_n = 4
    tuning = Tuning(ns=(4, 8, 16, 32, 64), ns_quick=(4, 8, 16, 32, 64), ns_decay=(4, 8, 16, 32),
                    ns_energy=(4, 8, 16), n_swim=8, n_swim_quick=8)
    fail = None            # None | "failure" | "partial" | "nan"
    seen = None

    def _solve_impl(self, shape, t0, t_end, t_eval, dt, rtol, atol, progress):
        type(self).seen = dict(t0=t0, t_end=t_end, t_eval=t_eval, dt=dt, rtol=rtol, atol=atol)
        self.counters.steps += 3
        s = np.linspace(0.0, 1.0, self.n + 1)
        X = np.repeat(shape.positions(s)[None], t_eval.size, axis=0)
        raw = RawSolution(t_eval.copy(), X, np.zeros((t_eval.size, self.n - 1)), s[1:-1])
        if self.fail == "nan":
            raw.X[-1, 0, 0] = np.nan
        if self.fail in ("failure", "partial"):
            exc = SolverFailure("planted failure")
            if self.fail == "partial":
                exc.partial = RawSolution(t_eval[:1], X[:1], raw.kappa[:1], s[1:-1])
            raise exc
        return raw


@pytest.fixture
def toy():
    cls = type("_Toy", (_Toy,), {})
    register(cls)
    try:
        yield cls
    finally:
        FORMULATIONS.pop(cls.name, None)


def _subclass(**attrs):
    return type("_Bad", (_Toy,), {"name": "_bad_mutants", **attrs})


def test_register_adds_and_returns_the_class(toy):
    assert FORMULATIONS["_toy_mutants"] is toy and get_formulation("_toy_mutants") is toy
    with pytest.raises(InputError) as e:
        register(type("_Again", (_Toy,), {}))
    assert str(e.value) == "duplicate formulation name '_toy_mutants'"
    FORMULATIONS.pop("_toy_mutants")
    assert register(toy) is toy


@pytest.mark.parametrize("attrs, err, msg", [
    ({"step_modes": frozenset({"dt", "adaptive"})}, InputError,
     "formulation '_bad_mutants' declares unknown step mode(s) ['adaptive']; known: dt, rtol"),
    ({"step_modes": frozenset()}, InputError,
     "formulation '_bad_mutants' declares unknown step mode(s) (none); known: dt, rtol"),
    ({"step_modes": frozenset({"rtol"})}, InputError,
     "formulation '_bad_mutants': default_mode 'dt' is not one of its step_modes ['rtol']"),
    ({"min_n": 8}, InputError, "formulation '_bad_mutants': its tuning runs N = 4..64, outside "
                               "min_n = 8, max_n = None"),
    ({"max_n": 32}, InputError, "formulation '_bad_mutants': its tuning runs N = 4..64, outside "
                                "min_n = 4, max_n = 32"),
    ({"tuning": Tuning(ladder="arithmetic", ns=(8, 10, 12, 14, 16), ns_quick=(8, 10, 12, 14, 16))},
     InputError, "formulation '_bad_mutants': the arithmetic N ladder is for spectral methods "
                 "(space_order = inf), declared 2.0"),
    ({"tuning": {"ns": (4, 8)}}, TypeError,
     "formulation '_bad_mutants': tuning must be a Tuning, got {'ns': (4, 8)}"),
])
def test_register_refuses(attrs, err, msg):
    with pytest.raises(err) as e:
        register(_subclass(**attrs))
    assert str(e.value) == msg
    assert "_bad_mutants" not in FORMULATIONS


def test_register_refuses_non_formulations_and_missing_attributes():
    with pytest.raises(TypeError, match="is not a Formulation subclass"):
        register(int)
    with pytest.raises(TypeError, match="is not a Formulation subclass"):
        register(object)
    bare = type("_Bare", (Formulation,), {"_solve_impl": _Toy._solve_impl})
    with pytest.raises(TypeError) as e:
        register(bare)
    assert str(e.value) == "formulation _Bare lacks class attribute 'name'"
    assert "_Bare" not in FORMULATIONS


def test_tuning_fits_at_the_bounds_and_spectral_arithmetic(toy):
    FORMULATIONS.pop(toy.name)
    register(type("_Edge", (_Toy,), {"max_n": 64}))       # ns[-1] == max_n is allowed
    FORMULATIONS.pop("_toy_mutants")
    spectral = type("_Spec", (_Toy,), {"space_order": math.inf, "tuning": Tuning(
        ladder="arithmetic", ns=(8, 10, 12, 14, 16), ns_quick=(8, 10, 12, 14, 16),
        ns_decay=(8, 10, 12, 14), ns_energy=(8, 10, 12), n_swim=8, n_swim_quick=8)})
    assert register(spectral) is spectral and spectral.is_spectral() and not toy.is_spectral()
    FORMULATIONS.pop("_toy_mutants")


def test_get_tuning_derives_the_default(toy):
    derived = type("_Derived", (_Toy,), {"tuning": None, "time_order": 2.0,
                                         "step_modes": frozenset({"rtol"}),
                                         "default_mode": "rtol"})
    assert derived.get_tuning() == Tuning.default({"rtol"}, 2.0)
    assert toy.get_tuning() is _Toy.tuning
    assert toy.info() == {"name": "_toy_mutants", "description": "test only",
                          "paper_ref": "none", "space_order": 2.0, "time_order": 1.0,
                          "step_modes": ["dt", "rtol"], "default_mode": "dt", "min_n": 4,
                          "max_n": None, "has_tension": False}


# ------------------------------------------------------------------------------ solve
def test_solve_success_and_recorded_options(toy):
    m = toy(4)
    tr = m.solve(straight(0.5), (1, 3), dt=0.5)
    assert tr.success and tr.status == 0 and tr.message == "success"
    assert tr.method == "_toy_mutants" and tr.n == 4 and tr.counters.steps == 3
    assert tr.counters is m.counters
    np.testing.assert_array_equal(tr.t, np.linspace(1.0, 3.0, 201))
    assert tr.options == {"dt": 0.5, "rtol": None, "atol": None, "t_span": (1.0, 3.0)}
    assert toy.seen["dt"] == 0.5 and toy.seen["rtol"] is None and toy.seen["t0"] == 1.0
    assert tr.wall_time_s >= 0.0 and isinstance(tr.options["t_span"][0], float)
    tr = m.solve(straight(), (0, 1), rtol=1e-4, atol=1e-8, t_eval=[[0.0, 0.5], [0.75, 1.0]])
    assert toy.seen["rtol"] == 1e-4 and toy.seen["atol"] == 1e-8 and toy.seen["dt"] is None
    np.testing.assert_array_equal(tr.t, [0.0, 0.5, 0.75, 1.0])
    m.solve(straight(), (0, 2), dt=0.5, t_eval=[0, 1, 2])         # integer times: as floats
    assert toy.seen["t_eval"].dtype == np.float64
    assert m.counters.steps == 3                       # fresh counters per solve
    # t_eval at the span's ends to within 1e-12 |t_end| is accepted
    m.solve(straight(), (0, 1), dt=0.1, t_eval=[-0.5e-12, 1 + 0.5e-12])


def test_solve_default_step_mode(toy):
    rt = type("_Rt", (_Toy,), {"default_mode": "rtol"})
    rt(4).solve(straight(), (0, 1))
    assert rt.seen["rtol"] == 1e-6 and rt.seen["dt"] is None
    with pytest.raises(InputError) as e:
        toy(4).solve(straight(), (0, 1))
    assert str(e.value) == "method '_toy_mutants' needs a step size dt"
    fixed = type("_Fixed", (_Toy,), {"step_modes": frozenset({"dt"})})
    with pytest.raises(InputError) as e:
        fixed(4).solve(straight(), (0, 1), rtol=1e-6)
    assert str(e.value) == "method '_toy_mutants' is fixed-step: give dt, not rtol"
    tol = type("_Tol", (_Toy,), {"step_modes": frozenset({"rtol"}), "default_mode": "rtol"})
    with pytest.raises(InputError) as e:
        tol(4).solve(straight(), (0, 1), dt=0.1)
    assert str(e.value) == "method '_toy_mutants' is tolerance-driven: give rtol, not dt"
    tol(4).solve(straight(), (0, 1), dt=0.1, rtol=1e-5)      # dt as an initial step
    assert tol.seen["dt"] == 0.1 and tol.seen["rtol"] == 1e-5


@pytest.mark.parametrize("span, kw, msg", [
    ((1, 1), {"dt": 0.1}, "t_end must be > t0, got t0=1.0, t_end=1.0"),
    ((math.nan, 1), {"dt": 0.1}, "t0 must be finite, got nan"),
    ((0, "one"), {"dt": 0.1}, "t_end must be a number, got 'one'"),
    ((0, 1), {"dt": 0.0}, "dt must be > 0, got 0.0"),
    ((0, 1), {"dt": 2.0}, "dt=2.0 exceeds the time span 1.0"),
    ((0, 1), {"rtol": -1.0}, "rtol must be > 0, got -1.0"),
    ((0, 1), {"rtol": 1e-6, "atol": 0.0}, "atol must be > 0, got 0.0"),
    ((0, 1), {"dt": 0.1, "t_eval": []}, "t_eval must be a non-empty array of finite times"),
    ((0, 1), {"dt": 0.1, "t_eval": [0, np.nan]}, "t_eval must be a non-empty array of finite "
                                                 "times"),
    ((0, 1), {"dt": 0.1, "t_eval": [0, 0.5, 0.5]}, "t_eval must be strictly increasing"),
    ((0, 1), {"dt": 0.1, "t_eval": [-1e-9, 1]}, "t_eval must lie within [0.0, 1.0]"),
    ((0, 1), {"dt": 0.1, "t_eval": [0, 1 + 1e-9]}, "t_eval must lie within [0.0, 1.0]"),
])
def test_solve_refuses(toy, span, kw, msg):
    with pytest.raises(InputError) as e:
        toy(4).solve(straight(), span, **kw)
    assert str(e.value) == msg


@pytest.mark.parametrize("fail, nt", [("failure", 0), ("partial", 1), ("nan", 5)])
def test_solve_failure_is_a_status(toy, fail, nt):
    cls = type("_Failing", (toy,), {"fail": fail})
    tr = cls(4).solve(straight(), (0, 1), dt=0.25, t_eval=np.linspace(0, 1, 5))
    assert not tr.success and tr.status == -1
    assert tr.message == ("non-finite values in the solution" if fail == "nan"
                          else "planted failure")
    assert tr.t.shape == (nt,) and tr.X.shape == (nt, 5, 2)
    if fail == "failure":              # no partial samples: an empty solution of this N
        assert tr.raw.kappa.shape == (0, 0) and tr.raw.s_kappa.shape == (0,)
        assert tr.raw.theta is None and tr.raw.tension is None


def test_constructor_and_frequency(toy):
    f = Forcing((Harmonic(1, Poly((1.0,)), Poly((0.0,))),), omega=3.0)
    m = toy(4, forcing=f)
    assert m.params.omega == 3.0 and m.forcing is f and m.n == 4 and type(m.n) is int
    assert toy(np.int64(5)).n == 5 and toy(4).forcing.omega == Params().omega
    for n, msg in [(4.0, "N must be an integer, got 4.0"), (True, "N must be an integer, got True"),
                   (3, "N must be >= 4 for method '_toy_mutants', got 3")]:
        with pytest.raises(InputError) as e:
            toy(n)
        assert str(e.value) == msg
    with pytest.raises(InputError) as e:
        type("_Capped", (toy,), {"max_n": 8})(9)
    assert str(e.value) == "N must be <= 8 for method '_toy_mutants', got 9"
    with pytest.raises(InputError, match="params.omega = 2 differs from the forcing's omega = 3"):
        toy(4, Params(omega=2.0), f)
    assert toy(4).step_matrix(straight()) is None


# ------------------------------------------------------------------------------ helpers
def test_work_counters_add_idas_stats():
    k = WorkCounters(steps=1)
    k.add_idas_stats({"nsteps": 10, "netfails": 2, "nncfails": 3, "nfevals": 40,
                      "n_call_jacF": 5, "nlinsetups": 6, "nniters": 30, "other": 1})
    k.add_idas_stats({})
    assert k.as_dict() == {"steps": 11, "rejected_steps": 5, "rhs_evals": 40, "jac_evals": 5,
                           "lu_factorizations": 6, "newton_iterations": 30,
                           "roundoff_accepts": 0}


def test_idas_message():
    exc = RuntimeError('Error in Function::call\n .. failed "IDA_CONV_FAIL" at t')
    msg = idas_message("\n[IDAS ERROR]  IDASolve\n  At t = 1.25e-3 and h = 1e-9, the "
                       "corrector convergence failed repeatedly\n", exc, 0.5)
    assert msg == ("IDAS failed at t = 0.00125: Newton (corrector) convergence failed "
                   "repeatedly (IDA_CONV_FAIL)")
    assert idas_message("at t=2 MXSTEP reached", RuntimeError("x"), 0.0) == (
        "IDAS failed at t = 2: too many steps (the step size collapsed: the problem is too "
        "stiff or too strongly forced at this tolerance)")
    assert idas_message("", RuntimeError("first\n\nlast line\n"), 0.75) == (
        "IDAS failed after t = 0.75: last line")
    assert idas_message("", RuntimeError(""), 0.0) == "IDAS failed after t = 0: RuntimeError"
    long = "weird " * 60
    assert idas_message(long, RuntimeError("e"), 1.0) == (
        "IDAS failed after t = 1: " + " ".join(long.split())[:160])


def test_formulation_fingerprint_sees_version_and_classes(toy):
    a = formulation_fingerprint(toy)
    assert a == formulation_fingerprint(toy) and len(a) == 16 and int(a, 16) >= 0
    assert formulation_fingerprint(type("_Toy", (_Toy,), {"version": 2})) != a
    assert formulation_fingerprint(type("_Other", (_Toy,), {})) != a
    assert formulation_fingerprint(get_formulation("method_b")) != formulation_fingerprint(
        get_formulation("method_b_bdf2"))


def test_forcing_sx_matches_kappa0_and_its_time_derivative():
    f = Forcing((Harmonic(1, Poly((1.0, 2.0)), Poly((0.5, -1.0))),
                 Harmonic(2, Poly((0.0, 0.0, 3.0)), Poly((1.0,)))), omega=2.5)
    s, t = np.linspace(0, 1, 7), ca.SX.sym("t")
    for deriv in (0, 1):
        k = ca.Function("k", [t], [forcing_sx(f, s, t, deriv=deriv)])
        kt = ca.Function("kt", [t], [forcing_sx(f, s, t, deriv=deriv, t_deriv=1)])
        for tv in (0.0, 0.3, 1.7):
            np.testing.assert_allclose(np.ravel(k(tv)), f.kappa0(s, tv, deriv), atol=1e-13)
            h = 1e-6
            fd = (f.kappa0(s, tv + h, deriv) - f.kappa0(s, tv - h, deriv)) / (2 * h)
            np.testing.assert_allclose(np.ravel(kt(tv)), fd, atol=1e-7)
    with pytest.raises(InputError, match="t_deriv must be 0 or 1"):
        forcing_sx(f, s, t, t_deriv=2)


def test_idas_iteration_matrix_of_a_small_dae():
    r"""For :math:`\dot x = (-2x_1 + z,\ x_1 x_2)`, :math:`0 = z - x_1^2 - t`:
    :math:`\mathsf J = ((1/h) I - f_x, -f_z;\ g_x, g_z)`."""
    x, z, t = ca.SX.sym("x", 2), ca.SX.sym("z"), ca.SX.sym("t")
    ode = ca.vertcat(-2 * x[0] + z, x[0] * x[1])
    alg = z - x[0] ** 2 - t
    F = ca.integrator("F", "idas", {"x": x, "z": z, "t": t, "ode": ode, "alg": alg}, 0.0, 1.0)
    dae = F.oracle() if hasattr(F, "oracle") else None
    if dae is None:
        pytest.skip("no casadi oracle")
    h, xv, zv = 0.1, np.array([0.5, 2.0]), 0.25
    J = idas_iteration_matrix(dae, xv, [zv], 0.3, h)
    fx = np.array([[-2.0, 0.0], [xv[1], xv[0]]])
    want = np.zeros((3, 3))
    want[:2, :2] = np.eye(2) / h - fx
    want[:2, 2] = [-1.0, 0.0]
    want[2] = [-2 * xv[0], 0.0, 1.0]
    np.testing.assert_allclose(J, want, atol=1e-14)


def _small_dae():
    r"""The DAE :math:`\dot x=(-2x_1+z,\ x_1x_2)`, :math:`0=z-x_1^2-t` as CasADi's IDAS
    oracle (inputs x, z, t, p, u; outputs ode, alg)."""
    x, z, t = ca.SX.sym("x", 2), ca.SX.sym("z"), ca.SX.sym("t")
    F = ca.integrator("F", "idas", {"x": x, "z": z, "t": t, "ode": ca.vertcat(-2 * x[0] + z,
                                                                             x[0] * x[1]),
                                    "alg": z - x[0] ** 2 - t}, 0.0, 1.0)
    return F.oracle()


def test_step_matrix_of_an_idas_formulation(toy):
    """``step_matrix`` evaluates the DAE's BDF1 iteration matrix at the formulation's
    consistent start of ``shape`` at ``t`` (its ``_idas_start`` hook), default h = 1e-3."""
    dae, calls = _small_dae(), []

    def start(self, shape, t):
        calls.append((shape, t))
        return np.array([0.5, 2.0]), np.array([0.25 + t])

    idas = type("_Idas", (toy,), {"_idas_start": start, "_build": lambda self: {"dae": dae}})
    shape = straight(0.2)
    J = idas(4).step_matrix(shape, 0.3)
    assert calls == [(shape, 0.3)]
    np.testing.assert_allclose(J, idas_iteration_matrix(dae, [0.5, 2.0], [0.55], 0.3, 1e-3),
                               rtol=0, atol=0)
    assert J[0, 0] == 1e3 + 2.0


class _FakeIdas:
    """A stand-in for a CasADi integrator: raises like IDAS does, or returns, and has stats."""

    def __init__(self, exc=None):
        self.exc = exc

    def __call__(self, **args):
        if self.exc is not None:
            raise self.exc
        return {"xf": args["x0"]}

    def stats(self):
        return {"nsteps": 7, "nniters": 9}


def test_run_idas_adds_stats_and_turns_errors_into_failures():
    k = WorkCounters()
    assert base.run_idas(_FakeIdas(), k, 0.0, lambda: None, x0=3) == {"xf": 3}
    assert k.steps == 7 and k.newton_iterations == 9
    exc = RuntimeError('Error in Function::call for \'F\' [IdasInterface] at .../idas:\n'
                       '.../idas_interface.cpp: IDASolve returned "IDA_CONV_FAIL".')
    partial = RawSolution(np.zeros(1), np.zeros((1, 5, 2)), np.zeros((1, 3)), np.zeros(3))
    with pytest.raises(SolverFailure) as e:
        base.run_idas(_FakeIdas(exc), k, 0.25, lambda: partial, x0=3)
    assert str(e.value) == ('IDAS failed after t = 0.25: .../idas_interface.cpp: IDASolve '
                            'returned "IDA_CONV_FAIL". (IDA_CONV_FAIL)')
    assert e.value.partial is partial and k.steps == 14


def _load_module(path, name):
    import importlib.util
    import sys

    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def test_formulation_fingerprint_hashes_the_source_of_formulation_classes(tmp_path):
    r"""The fingerprint is the first 16 hex digits of the SHA-256 over, for each
    :class:`Formulation` class of the MRO (not ``object``, not ``ABC``): ``module.qualname``,
    NUL, ``version``, NUL, the class's source file bytes; an edit of the file changes it."""
    import hashlib
    import inspect
    import sys

    src = ("from rftbench.formulations.base import Formulation\n"
           "class Plug(Formulation):\n    name = 'plug'\n    version = 3\n"
           "    def _solve_impl(self, *a):\n        pass\n")
    try:
        fps = []
        for k, extra in enumerate(("", "# an edited comment\n")):
            (tmp_path / str(k)).mkdir()
            path = tmp_path / str(k) / "_fp_plug.py"
            path.write_bytes((src + extra).encode())
            cls = _load_module(path, "_fp_plug").Plug
            h = hashlib.sha256()
            for c in (cls, Formulation):
                h.update(f"{c.__module__}.{c.__qualname__}\0{getattr(c, 'version', '')}\0"
                         .encode())
                h.update(open(inspect.getsourcefile(c), "rb").read())
            assert formulation_fingerprint(cls) == h.hexdigest()[:16]
            fps.append(formulation_fingerprint(cls))
        assert fps[0] != fps[1]
    finally:
        sys.modules.pop("_fp_plug", None)


def test_step_grid_uniformity_is_relative_to_the_spacing():
    """Outputs every D = 0.01 over 0.1 with dt = 0.004: a uniform grid is landed on,
    ceil(D/dt) = 3 steps per output (30 steps of 1/300); one output moved by 1e-9 = 1e-7 D
    (far above the 1e-9 D uniformity tolerance) is not uniform: ceil(0.1/0.004) = 25 steps of
    0.004, the moved output interpolated."""
    t = np.linspace(0.0, 0.1, 11)
    n, h = base.step_grid(0.0, 0.1, t, 0.004)
    assert n == 30 and h == pytest.approx(0.1 / 30, rel=1e-15)
    t[5] += 1e-9
    n, h = base.step_grid(0.0, 0.1, t, 0.004)
    assert n == 25 and h == pytest.approx(0.004, rel=1e-15)
