"""Helpers of the report's verification section (rftbench/report/compute/verify.py): the
order fit and the invariance runner.  Fast (< 10 s)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from rftbench.report.compute import verify as sv
from rftbench.report.build import richardson
from rftbench.sweep import run_point


def test_fit_recovers_slope_and_drops_roundoff_floor():
    h = np.array([1.0, 0.5, 0.25, 0.125, 0.0625])
    err = 3.0 * h**2
    err[-1] = 1e-16                                   # a round-off-floor point is dropped
    slope, used, dropped = sv.fit(h, err)
    assert (used, dropped) == (4, 1)
    assert slope == pytest.approx(2.0, abs=1e-12)
    assert math.isnan(sv.fit(h[:2], err[:2])[0])     # fewer than 3 usable points: no order


def test_richardson_is_exact_for_a_pure_power():
    f = lambda n: 1.5 + 0.7 / n**2                    # noqa: E731
    assert richardson(f(16), f(32), 2.0) == pytest.approx(1.5, abs=1e-14)


@pytest.mark.parametrize("transform", ["rigid", "mirror", "reverse"])
def test_invariance_runner_fixed_step_is_exact(transform):
    """Backward Euler with exact Newton: the transformed problem reproduces the transformed
    solution to round-off; the runner goes through the sweep machinery (no store)."""
    rec = run_point("_report_invariance", {"method": "method_b", "n": 8, "t_end": 0.01,
                                           "transform": transform, "dt": 1e-3})
    assert rec.result["status"] == "success", rec.result
    assert rec.result["max_deviation"] <= 1e-10 * max(1.0, rec.result["scale"])


def test_newton_floor_is_ten_times_each_formulations_own_tolerance():
    """The position floor of the time study is derived from the formulation's declared Newton
    stopping tolerance (method_b 1e-10 in length units, method_a 1e-12 scaled by 1 + |x|), not
    one number for all: the old single floor 1e-9 (method_b's) hid method_a's whole layer-free
    ladder (3.6e-9 .. 6.4e-11)."""
    from rftbench.cases import get_case
    from rftbench.formulations import FORMULATIONS

    c = get_case("wave")
    for name in ("method_a", "method_b"):
        cls = FORMULATIONS[name]
        tol = cls(32, c.params, c.forcing).newton_tol
        assert sv.newton_floor(cls, 32, c.params, c.forcing) == sv.NEWTON_FLOOR_FACTOR * tol
    assert sv.newton_floor(FORMULATIONS["method_b"], 32) == pytest.approx(1e-9)
    assert sv.newton_floor(FORMULATIONS["method_a"], 32) == pytest.approx(1e-11)
    assert sv.newton_floor(FORMULATIONS["spectral_ct"], 32) == sv.FLOOR   # no Newton tolerance


def test_compatible_start_is_layer_free_and_gives_the_declared_time_order():
    """The report's displacement time study starts from kappa(s,0) = kappa0(s,0) of the wave
    test (runner ``_report_compatible_start``): its x0(T) - x0(T/2) converges at method_a's
    declared order 2.  T = 0.05, N = 32, m = 25..400 steps (measured 2.66e-8, 7.76e-9, 1.94e-9,
    4.85e-10: slope 1.93; from the straight start of app:num the same study gives 1.20, the
    initial layer's rigid offset).  About 3 s."""
    from rftbench.cases import get_case
    from rftbench.formulations import FORMULATIONS

    c = get_case("wave")
    shape = sv.compatible_wave_shape()
    s = np.linspace(0.0, 1.0, 11)
    assert np.max(np.abs(shape.theta(s, 1) - c.forcing.kappa0(s, 0.0))) < 1e-14
    T, ms = 0.05, [25, 50, 100, 200, 400]
    D = []
    for m in ms:
        rec = run_point("_report_compatible_start", {"method": "method_a", "n": 32, "t_end": T,
                                                     "dt": T / m})
        assert rec.result["status"] == "success", rec.result
        assert rec.arrays["t"].tolist() == [0.0, T / 2, T]
        D.append(rec.arrays["X"][-1, 0] - rec.arrays["X"][1, 0])
    d = sv._max_diff(zip(D[:-1], D[1:]))
    slope, used, _ = sv.fit([T / m for m in ms[:-1]], d, sv.newton_floor(FORMULATIONS["method_a"], 32))
    assert used == 4 and abs(slope - 2.0) <= sv.ORDER_WINDOW, (slope, d)


class _PlantedCtx:
    """A report context whose solves return planted numbers: the reversal defect per N
    (``_report_invariance``) and end positions whose N-vs-2N difference is ``disc``."""

    def __init__(self, defects, disc):
        self.defects, self.disc = defects, disc

    def compute(self, command, p):
        if command == "_report_invariance":
            return {"status": "success", "max_deviation": self.defects[p["n"]]}, None
        X = np.zeros((2, p["n"] + 1, 2))
        X[-1, :, 0] = self.disc if p["n"] == 16 else 0.0
        return {"status": "success"}, {"X": X}


@pytest.mark.parametrize("name, defects, disc, passes", [
    # spectral_ct as measured (rtol 1e-10): geometric, b = 1.06 over N = 8, 12, 16
    ("spectral_ct", {8: 2.36e-4, 12: 1.69e-6, 16: 4.84e-8, 20: 1.53e-9, 24: 7.74e-11, 32: 2.5e-10},
     2.4e-7, True),
    # a reversal bug: the defect does not converge with N
    ("spectral_ct", {8: 3e-6, 12: 2.9e-6, 16: 3e-6, 20: 3e-6, 24: 3e-6, 32: 3e-6}, 2.4e-7, False),
    # geometric, but far above the solution's own discretisation difference
    ("spectral_ct", {8: 2.36e-2, 12: 1.69e-4, 16: 4.84e-6, 20: 1.53e-7, 24: 7.74e-9, 32: 2.5e-10},
     2.4e-7, False),
    # method_a_printed as measured (battery, rtol 1e-10): first order, its declared space order
    ("method_a_printed", {16: 0.018, 32: 8.4e-3, 64: 4.0e-3, 128: 2.0e-3}, 3.35e-2, True),
    # the same defects but above the solution's own N-vs-2N difference
    ("method_a_printed", {16: 0.018, 32: 8.4e-3, 64: 4.0e-3, 128: 2.0e-3}, 1.0e-2, False),
    # moreau as measured: second order, its declared space order
    ("moreau", {16: 5.4e-6, 32: 1.3e-6, 64: 3.3e-7, 128: 8.3e-8}, 5.25e-4, True),
    # method_a (declared 2) with a first-order reversal defect
    ("method_a", {16: 2e-4, 32: 1e-4, 64: 5e-5, 128: 2.5e-5}, 3.7e-4, False),
    # second order from 16 to 32, then stalling: a two-point order would pass it
    ("method_a", {16: 2e-4, 32: 5e-5, 64: 4e-5, 128: 4e-5}, 3.7e-4, False),
])
def test_reversal_defect_must_be_a_converging_discretisation_error(name, defects, disc, passes):
    """A scheme not exactly reverse-symmetric passes the report's reversal check only if its
    defect is <= its own N-vs-2N difference and converges at the declared rate (spectral:
    LS rate >= SPECTRAL_RATE over the defects above the tolerance; algebraic: LS order over
    N = 16..128 within +-0.15 of p).  Planted data, no solves."""
    from rftbench.formulations import FORMULATIONS

    ok_, detail = sv._reversal_defect(_PlantedCtx(defects, disc), name, FORMULATIONS[name],
                                      defects[16], defects[32], 1e-8, {"rtol": 1e-10})
    assert ok_ is passes, detail
    assert detail.startswith("; not exactly reverse-symmetric")


def test_every_formulation_gets_a_marker():
    """The per-formulation figures key their markers by name: with more formulations than
    markers (8 registered + plugins; the old 7-marker zip dropped the 8th and the quick report
    died with KeyError 'spectral_ct') every name still gets one, cycling."""
    from rftbench.report.render import MARKERS, markers

    names = [f"f{i}" for i in range(3 * len(MARKERS) + 1)]
    m = markers(names, "-")
    assert list(m) == names and all(v.endswith("-") for v in m.values())
    assert m["f0"] == m[f"f{len(MARKERS)}"] != m["f1"]
