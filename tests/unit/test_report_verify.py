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
