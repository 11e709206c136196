"""The compiled Newton kernel of ``method_b`` (``kernel="numba"``) against the numpy path
(``kernel="numpy"``): the same iterates to the bit, hence the same solutions, counters and
failures (``rftbench/formulations/_method_b_kernel.py``)."""
import sys

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from rftbench._util import InputError
from rftbench.cases import get_case
from rftbench.formulations import FORMULATIONS
from rftbench.formulations.method_b import MethodB

kern = pytest.importorskip("rftbench.formulations._method_b_kernel")

SCHEMES = ("method_b", "method_b_bdf2")


def _solve(name, case, n, kernel, t_end, dt, amplitude=1.0, **kw):
    c = get_case(case)
    m = FORMULATIONS[name](n, c.params, c.forcing.scaled(amplitude), kernel=kernel, **kw)
    tr = m.solve(c.shape, (0.0, t_end), dt=dt, t_eval=np.linspace(0.0, t_end, 11))
    counters = dict(m.counters.__dict__)
    counters.update(fallbacks=(m.simplified_fallbacks, m.predictor_fallbacks, m.linear_guesses))
    return tr, counters


def _assert_same_run(a, b):
    (ta, ca), (tb, cb) = a, b
    assert (ta.status, ta.message) == (tb.status, tb.message)
    assert ca == cb
    for key in ("t", "X", "kappa", "theta", "tension"):
        x, y = getattr(ta.raw, key), getattr(tb.raw, key)
        assert x.shape == y.shape and x.tobytes() == y.tobytes(), key     # bitwise (NaN too)


@pytest.mark.parametrize("name", SCHEMES)
@pytest.mark.parametrize("case, n, simplified", [("6", 16, None), ("7", 64, True),
                                                  ("semicircle", 32, False), ("9", 100, True)])
def test_compiled_kernel_gives_the_numpy_iterates(name, case, n, simplified):
    """Same trajectory, tension, counters (residuals, Newton iterations, Jacobians,
    factorisations, round-off accepts) and fallbacks, to the bit, with exact and simplified
    Newton and both starts (method_b raw, BDF2 projected)."""
    runs = [_solve(name, case, n, k, 0.3, 1e-3, simplified_newton=simplified)
            for k in ("numpy", "numba")]
    assert runs[0][0].success
    _assert_same_run(*runs)


@pytest.mark.parametrize("name", SCHEMES)
@pytest.mark.parametrize("t_eval", [[0.0, 0.0123, 0.05, 0.0777, 0.1], [0.1], [0.003, 0.004, 0.1]])
@pytest.mark.parametrize("batch", [1000, 7])
def test_compiled_kernel_on_irregular_output_times(name, t_eval, batch, monkeypatch):
    """Output times between steps (interpolated samples), a single sample at the end (one
    batch of 100 steps, or batches of 7: ``STEP_BATCH``), and a first sample after t0: the
    same samples to the bit."""
    import rftbench.formulations.method_b as mb

    monkeypatch.setattr(mb, "STEP_BATCH", batch)
    c = get_case("7")
    runs = []
    for k in ("numpy", "numba"):
        m = FORMULATIONS[name](32, c.params, c.forcing, kernel=k)
        tr = m.solve(c.shape, (0.0, 0.1), dt=1e-3, t_eval=np.array(t_eval))
        runs.append((tr, dict(m.counters.__dict__)))
    assert runs[0][0].success and runs[0][0].raw.t.size == len(t_eval)
    _assert_same_run(*runs)


@pytest.mark.parametrize("name", SCHEMES)
def test_compiled_kernel_fails_where_numpy_fails(name):
    """The robustness study's failing amplitude (case 6, eps = 64, N = 64; here on an output
    grid of 11 samples over 0.3): the same message, time and partial trajectory."""
    runs = [_solve(name, "6", 64, k, 0.3, 5e-4, amplitude=64.0) for k in ("numpy", "numba")]
    assert runs[0][0].status == -1 and "Newton did not converge" in runs[0][0].message
    _assert_same_run(*runs)


@pytest.mark.parametrize("tol", [3e-17, 1e-18])
def test_compiled_kernel_stalls_as_numpy_does(tol):
    """Tolerances below the round-off floor: accepted at the floor (3e-17) or failed
    (1e-18), identically (``test_method_b.py::test_stalled_newton_accepted_only_at_the_
    roundoff_floor`` checks the verdicts)."""
    _assert_same_run(*[_solve("method_b", "6", 64, k, 0.02, 1e-3, newton_tol=tol)
                       for k in ("numpy", "numba")])


@settings(max_examples=40, deadline=None)
@given(n=st.integers(4, 40), seed=st.integers(0, 2 ** 32 - 1), c=st.floats(1e-3, 10.0),
       bend=st.sampled_from([0.0, 1.0]), gamma=st.floats(0.1, 2.0))
def test_residual_and_band_equal_the_numpy_ones(n, seed, c, bend, gamma):
    """At a random state near a random curve: the kernel's residual and band array equal
    :meth:`MethodB._residual` and :meth:`MethodB._banded` to the bit."""
    rng = np.random.default_rng(seed)
    case = get_case("6")
    params = type(case.params)(**{**case.params.__dict__, "gamma": gamma})
    m = MethodB(n, params, case.forcing, kernel="numpy")
    X = np.cumsum(np.vstack([[0.0, 0.0], np.stack([np.cos(th := rng.uniform(-1, 1, n)),
                                                   np.sin(th)], 1) / n]), axis=0)
    hist = X + 1e-3 * rng.standard_normal(X.shape)
    z = m._pack(X + 1e-4 * rng.standard_normal(X.shape), rng.standard_normal(n))
    ctx = m._context(0.37, X, hist, c, bend=bend)
    r_ref = m._residual(z, ctx)
    ab_ref = m._banded(z, ctx)
    eti, k0en, get = kern._frame(X, ctx["k0"], float(gamma))
    assert eti.tobytes() == ctx["eti"].tobytes() and k0en.tobytes() == ctx["k0en"].tobytes()
    assert get.tobytes() == ctx["get"].tobytes()
    r = np.empty(m.size)
    assert kern._residual(z, n, m.h, m._h2, k0en, eti, get, hist[1:n], c, bend, r)
    assert r.tobytes() == r_ref.tobytes()
    lo, up = m.lu_band
    ldab = 2 * lo + up + 1
    ab = np.full(ldab * m.size, np.nan)
    kern._band(z, n, m.h, m._h2, eti, get, c, bend, m._Fcoef, m._in_plus[0], m._in_minus[0],
               lo + up, ldab, ab)
    assert ab.reshape(m.size, ldab).T.tobytes(order="F") == ab_ref.tobytes(order="F")


def test_kernel_option():
    """``kernel`` is None, "numba" or "numpy"; an unknown one is a one-line InputError."""
    assert MethodB(8).kernel is None
    with pytest.raises(InputError, match="kernel must be one of"):
        MethodB(8, kernel="fortran")


def test_without_numba_the_default_runs_numpy(monkeypatch):
    """Where the kernel cannot be imported, ``kernel=None`` runs the numpy path (the same
    iterates) and ``kernel="numba"`` is a one-line error naming the way out."""
    import rftbench.formulations as package

    monkeypatch.setitem(sys.modules, "rftbench.formulations._method_b_kernel", None)
    monkeypatch.delattr(package, "_method_b_kernel", raising=False)
    c = get_case("6")
    m = MethodB(16, c.params, c.forcing)
    tr = m.solve(c.shape, (0.0, 0.01), dt=1e-3, t_eval=[0.0, 0.01])
    assert tr.success and m.kernel == "numpy" and m._kernel_module is None
    m = MethodB(16, c.params, c.forcing, kernel="numba")
    with pytest.raises(InputError, match="kernel='numpy' runs without it"):
        m.solve(c.shape, (0.0, 0.01), dt=1e-3, t_eval=[0.0, 0.01])


def test_default_compiles_only_where_it_pays(monkeypatch):
    """``kernel=None``: the numpy path while the kernel is not compiled on this machine and
    this process's method_b work stays below COMPILE_PAYS_S (estimated by NUMPY_STEP_S); the
    kernel once it is ready, or once the accumulated work would pay for the compilation, with
    the same bits either way; ``kernel="numba"`` always the kernel."""
    from rftbench.formulations import method_b as mb

    monkeypatch.setattr(mb, "_NUMPY_WORK", [0.0])
    monkeypatch.setattr(kern, "ready", lambda name="advance": False)
    c = get_case("6")

    def run(kernel=None, t_end=0.05):
        m = MethodB(16, c.params, c.forcing, kernel=kernel)
        tr = m.solve(c.shape, (0.0, t_end), dt=1e-3, t_eval=[0.0, t_end])
        return m.last_kernel, tr

    step = mb.NUMPY_STEP_S[0] + 16 * mb.NUMPY_STEP_S[1]
    path, numpy_run = run()
    assert path == "numpy" and mb._NUMPY_WORK[0] == pytest.approx(50 * step)
    monkeypatch.setattr(mb, "COMPILE_PAYS_S", 100.5 * step)
    assert run()[0] == "numpy"                     # 100 steps of work so far
    path, numba_run = run()                        # 150 >= 100.5: the kernel pays
    assert path == "numba" and mb._NUMPY_WORK[0] == pytest.approx(100 * step)
    assert numba_run.raw.X.tobytes() == numpy_run.raw.X.tobytes()
    monkeypatch.setattr(mb, "_NUMPY_WORK", [0.0])
    assert run("numba")[0] == "numba" and mb._NUMPY_WORK[0] == 0.0
    monkeypatch.setattr(kern, "ready", lambda name="advance": True)
    assert run()[0] == "numba"


def test_ready_marker_is_left_by_the_first_call(tmp_path, monkeypatch):
    """:func:`first_call` leaves the marker that :func:`ready` looks for (a later process then
    uses the cached kernel for short runs too)."""
    monkeypatch.setattr(kern.tempfile, "gettempdir", lambda: str(tmp_path))
    monkeypatch.setattr(kern, "_LOADED", set())
    assert not kern.ready("advance")
    with kern.first_call("advance"):
        pass
    assert kern.ready("advance") and (tmp_path / kern._marker("advance").split("/")[-1]).exists()
    monkeypatch.setattr(kern, "_LOADED", set())
    assert kern.ready("advance") and not kern.ready("newton")
