"""Issue 14 section 3: reuse of built IDAS integrators, the memoised problem fingerprint, and
the report's single-threaded BLAS.

1. Each IDAS formulation keeps its ``casadi.integrator`` objects with its symbolic build, per
   exact creation key (t0, output grid, tolerances, :math:`\\dot x(t_0)`, initial step, solver
   options; :func:`rftbench.formulations.base.lru_get`).  A repeated run reuses the object
   (no new build) and repeats a fresh build's arithmetic (equal to 1e-12 relative; measured
   bitwise equal: every call re-initialises IDAS); a changed discretisation (N) or tolerance
   builds anew.
2. :func:`rftbench.sweep.runners._problem_fingerprint` memoises registry cases only while the
   registry returns the same case and forcing objects.
3. ``rftbench report`` pins the BLAS thread variables before numpy loads (where unset).
Small sizes (N = 8-16, t = 0.0123): ~3 s.
"""
from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest

from rftbench.cases import CASES, get_case
from rftbench.formulations import FORMULATIONS
from rftbench.sweep import runners

REL = 1e-12
IDAS = ["method_a", "moreau", "penalty", "spectral_ct"]
#: an end time no other test uses: the creation keys of this file are its own
T_END = 0.0123


@pytest.fixture
def builds(monkeypatch):
    """Count ``casadi.integrator`` creations (the formulations call it as ``ca.integrator``)."""
    count = {"n": 0}
    orig = ca.integrator

    def counted(*args, **kwargs):
        count["n"] += 1
        return orig(*args, **kwargs)

    monkeypatch.setattr(ca, "integrator", counted)
    return count


def _run(name, n, rtol=1e-6, clear=False):
    f = FORMULATIONS[name](n, forcing=get_case("6").forcing)
    if clear:                                      # no integrator of an earlier test
        f._build().setdefault("integrators", {}).clear()
    tr = f.solve(get_case("6").shape, (0.0, T_END), t_eval=np.linspace(0.0, T_END, 5), rtol=rtol)
    return f, tr


@pytest.mark.parametrize("name", IDAS)
def test_a_reused_integrator_repeats_a_fresh_build(name, builds):
    n = max(8, FORMULATIONS[name].min_n)
    f, first = _run(name, n, clear=True)
    b = f._build()
    assert builds["n"] == 1 and len(b["integrators"]) >= 1
    _, again = _run(name, n)                       # same key: the cached integrator
    assert builds["n"] == 1
    b["integrators"].clear()
    _, fresh = _run(name, n)                       # a fresh build of the same integrator
    assert builds["n"] == 2
    for tr in (again, fresh):
        assert tr.X == pytest.approx(first.X, rel=REL, abs=REL)
        assert tr.raw.kappa == pytest.approx(first.raw.kappa, rel=REL, abs=REL)
        assert tr.success and tr.counters.steps == first.counters.steps
    _run(name, n, rtol=1e-7)                       # another tolerance: a new build
    assert builds["n"] == 3
    _run(name, n + 8)                              # another discretisation: a new build
    assert builds["n"] == 4


def test_the_case_fingerprint_memo_follows_the_registry(monkeypatch):
    p = runners.get_runner("simulate").normalize({"case": "6"})
    direct = runners._problem(p).fingerprint()
    assert runners._problem_fingerprint(p) == direct == p["problem_fingerprint"]
    key = ("6", p["amplitude"], p["gamma"], p["omega"])
    assert runners._CASE_FINGERPRINTS[key][2] == direct
    # a re-registered case "6" (same name and forcing, the semicircle as initial shape)
    monkeypatch.setitem(CASES, "6", replace(CASES["6"], shape=get_case("semicircle").shape))
    new = runners.get_runner("simulate").normalize({"case": "6"})["problem_fingerprint"]
    assert new != direct
    assert new == runners._problem(p).fingerprint()
