"""Runs the quick report's sections share through the store (issue 14, section 3): the same
run requested by two sections must be one store point, else it is computed twice.

A spy context records the normalised store key of every point a section asks for and answers
each with a failed result (no solves: fast); the sections run on those failures, and the tests
compare the keys.  A sampling or a step that drifts apart in one section makes them fail."""
from __future__ import annotations

import pytest

from rftbench.report.compute import inext as ci
from rftbench.report.compute import sim as ss
from rftbench.report.compute import verify as cv
from rftbench.report.context import ReportContext, formulations
from rftbench.sweep.runners import get_runner
from rftbench.sweep.store import point_key


class Spy(ReportContext):
    """Records ``(command, normalised params, store key)`` of every request; every point fails,
    except the commands in ``answers`` (a canned result)."""

    def __init__(self, out, quick=True, answers=None):
        super().__init__(out=out, quick=quick)
        self.asked, self.answers = [], dict(answers or {})

    def compute(self, command, params):
        p = get_runner(command).normalize(dict(params))
        self.asked.append((command, p, point_key(command, p)))
        if command in self.answers:
            return dict(self.answers[command]), None
        return {"status": "failed", "message": "spy: not computed"}, None


def _one_key_per_run(spy):
    """Requests of the same run (command, case, method, N, step, horizon, amplitude) under
    more than one store key (another sampling or window), as ``{run: keys}``."""
    seen = {}
    for c, p, k in spy.asked:
        run = (c, p.get("case"), p.get("method"), p.get("n"), p.get("rtol"), p.get("dt"),
               p.get("t_end"), p.get("amplitude"), p.get("transform"))
        seen.setdefault(run, set()).add(k)
    return {r: ks for r, ks in seen.items() if len(ks) > 1}


def _keys(spy, **match):
    return {k for c, p, k in spy.asked if c == "simulate"
            and all(p.get(a) == v for a, v in match.items())}


def test_case6_runs_of_inextensibility_are_verify_orders_runs(tmp_path):
    """The inextensibility section's case 6 accuracy runs at N = 32 (fine rtol and its coarse
    multiples) that the tolerance study also runs are the same store points (the same output
    sampling, WINDOW_SAMPLES: rtol 1e-9 and 1e-9 x 1e4; 1e-9 x 1e2 is not the study's 1e-07
    in binary, and stays its own run: IDAS's steps depend on the last bit of rtol)."""
    vo = Spy(tmp_path / "vo")
    cv.compute_verify_orders(vo)
    meths = formulations()
    shared = 0
    for m, cls in meths.items():
        if "rtol" not in cls.step_modes or cls.is_spectral():
            continue
        inx = Spy(tmp_path / f"in-{m}")
        fine = ci._step(cls, True)
        for step in [fine] + ci._coarse_steps(fine):
            ci._curve(inx, m, cls, True, "6", 10.0, [5.0, 10.0], lambda r: None, ci.D_REF, step)
        tol = set(cls.get_tuning().rtols or cv.RTOLS_DEFAULT)
        want = {k for c, p, k in inx.asked if p["n"] == 32 and p["rtol"] in tol}
        assert want, m
        assert want <= _keys(vo, method=m, case="6", n=32), m
        shared += len(want)
    assert shared >= 10                       # >= 2 per adaptive algebraic formulation


def test_amplitude_cross_check_shares_the_space_study_runs(tmp_path):
    """The amplitude section's method_a runs at eps = 1 (N = 32, 64, rtol 1e-10) are the case 6
    space study's runs."""
    vo, am = Spy(tmp_path / "vo"), Spy(tmp_path / "am")
    cv.compute_verify_orders(vo)
    cv.compute_amplitude(am)
    a = _keys(am, method="method_a", case="6", amplitude=1.0)
    assert len(a) == 2 and a <= _keys(vo, method="method_a", case="6")


@pytest.mark.parametrize("quick", [True, False])
def test_appendix_semicircle_test_run_is_its_overlay_run(tmp_path, quick):
    """The semicircle's N = 100 test runs end where its overlay ends: one store point each;
    the wave overlay of method_b_bdf2 runs at OVERLAY_DT_QUICK in the quick report only (the
    full report keeps the test's dt 1e-4)."""
    spy = Spy(tmp_path, quick=quick)
    ss.compute_appendix(spy)
    semi = [p for c, p, k in spy.asked if p["case"] == "semicircle" and p["n"] == ss.N_OVERLAY
            and p["method"] in ("method_a", "method_b_bdf2")]
    assert {p["method"] for p in semi} == {"method_a", "method_b_bdf2"}
    for m in ("method_a", "method_b_bdf2"):
        assert len(_keys(spy, case="semicircle", n=ss.N_OVERLAY, method=m)) == 1, m
    wave_b = {p["dt"] for c, p, k in spy.asked if p["case"] == "wave"
              and p["method"] == "method_b_bdf2" and p["t_end"] == 1.0}
    assert wave_b == ({ss.OVERLAY_DT_QUICK[("wave", "method_b_bdf2")]} if quick else {1e-4})
    tests = {p["dt"] for c, p, k in spy.asked if p["case"] == "wave"
             and p["method"] == "method_b_bdf2" and p["t_end"] == 0.17}
    assert tests == {2e-4 if quick else 1e-4}


def test_performance_studies_share_their_method_a_runs(tmp_path):
    """Cost per step, work-precision and the equal-accuracy race ask for some of the same
    method_a runs (e.g. N = 50, rtol 1e-8 over t = 2: all three): one store key per run."""
    coll = {"status": "success", "mean_speed": -0.0169, "speed_magnitude": 0.0169,
            "wall_time_s": 0.1, "total_time_s": 0.2, "iterations": 3}
    from rftbench.report.compute import bench as cb

    spy = Spy(tmp_path, answers={"periodic": coll})
    cb.compute_performance(spy)
    assert _one_key_per_run(spy) == {}
    n50 = [k for c, p, k in spy.asked if p.get("method") == "method_a" and p.get("n") == 50
           and p.get("rtol") == 1e-8 and p.get("t_end") == 2.0]
    assert len(n50) >= 3 and len(set(n50)) == 1


@pytest.mark.parametrize("section", ["verify_orders", "amplitude", "appendix"])
def test_a_section_asks_for_each_run_under_one_key(tmp_path, section):
    spy = Spy(tmp_path)
    {"verify_orders": cv.compute_verify_orders, "amplitude": cv.compute_amplitude,
     "appendix": ss.compute_appendix}[section](spy)
    assert _one_key_per_run(spy) == {}
