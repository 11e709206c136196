"""The section "Formulations of inextensibility compared" (rftbench/report/compute/inext.py,
rendered by rftbench/report/render/inext.py): its verdicts follow from the measured numbers by
the stated criteria, and it renders from synthetic data (no solves: fast)."""
from __future__ import annotations

from rftbench.report.compute import inext as ci
from rftbench.report.context import ReportContext
from rftbench.report.render.inext import render_inextensibility


def _pts(errs_walls, step=None):
    return [{"n": 8 * 2 ** k, "step": step or {"rtol": 1e-9}, "value": -0.08, "error": e,
             "wall": w, "steps": 100, "status": "success", "inext": 1e-12}
            for k, (e, w) in enumerate(errs_walls)]


def _paths(curves):
    return {m: {"points": pts, "front": ci.pareto_front(pts)} for m, pts in curves.items()}


def test_converges_and_the_verdicts_skip_the_non_converging():
    """A fine-step curve converges if its errors fall at every refinement until one is below
    1e-6 (failed runs left out; a floor below 1e-6 is fine); a formulation that does not is
    left out of every verdict even where its numbers would win."""
    assert ci.converges(_pts([(1e-2, 1), (1e-3, 1), (1e-4, 1)]))
    assert ci.converges(_pts([(1e-2, 1), (5e-7, 1), (7e-7, 1)]))           # floor below 1e-6
    assert ci.converges(_pts([(1e-2, 1), (None, None), (1e-4, 1)]))
    assert not ci.converges(_pts([(2.1e-3, 1), (2.1e-3, 1), (1e-3, 1)]))   # stagnates
    assert not ci.converges(_pts([(4.8e-2, 1), (9.7e-1, 1), (4.8e-1, 1)]))
    assert not ci.converges([])
    case6, semi, robust = _data()
    v = {x["key"]: x for x in ci._verdicts(case6, semi, robust, {"a", "c"})}
    assert v["opt"]["best"] == "a" and "b" not in v["opt"]["values"]      # b won without the rule
    assert v["semi"]["best"] == "a"


def test_pareto_front_is_the_cheapest_path():
    """The front keeps, in order of wall time, each run more accurate than every cheaper one:
    a fine-step run beaten by a cheaper coarse-step run of the same accuracy drops out;
    failed runs (error None) never enter; ties in wall keep the more accurate run."""
    fine = _pts([(1e-2, 0.1), (1e-4, 0.5), (1e-6, 2.0)])
    coarse = _pts([(2e-2, 0.05), (1e-4, 0.3), (5e-4, 1.0)], {"rtol": 1e-7})
    failed = [dict(fine[0], error=None, wall=None, value=None)]
    tie = [dict(fine[1], wall=0.3, error=5e-5)]
    front = ci.pareto_front(fine + coarse + failed + tie)
    assert [(p["wall"], p["error"]) for p in front] == [(0.05, 2e-2), (0.1, 1e-2), (0.3, 5e-5),
                                                       (2.0, 1e-6)]
    assert ci.pareto_front(failed) == []
    errs = [p["error"] for p in front]
    assert errs == sorted(errs, reverse=True)


def test_coarse_steps_are_the_declared_multiples():
    assert ci._coarse_steps({"rtol": 1e-9}) == [{"rtol": 1e-9 * f} for f in ci.COARSEN["rtol"]]
    assert ci._coarse_steps({"dt": 1e-3}) == [{"dt": 1e-3 * f} for f in ci.COARSEN["dt"]]
    assert all(f > 1 for fs in ci.COARSEN.values() for f in fs)


def _data():
    case6 = {"a": _pts([(1e-2, 0.1), (1e-4, 0.5), (1e-6, 2.0)]),
             "b": _pts([(5e-4, 0.05), (2e-6, 3.0)]),
             "c": _pts([(3e-2, 0.01)])}                 # never reaches 1e-3
    semi = {"a": _pts([(1e-3, 0.2)]), "b": _pts([(1e-4, 0.1)]), "c": _pts([(1e-1, 0.01)])}
    robust = {m: {"n": 32, "t_end": 1.0, "largest": eps,
                  "runs": [{"eps": 1.0, "ok": True, "wall": w}],
                  "first_failure": None if eps == 32 else {"eps": 2 * eps, "message": "IDAS",
                                                           "status": "failed"}}
              for m, eps, w in (("a", 8.0, 0.3), ("b", 8.0, 0.2), ("c", 32.0, 0.1))}
    return case6, semi, robust


def test_verdicts_follow_the_numbers():
    case6, semi, robust = _data()
    v = {x["key"]: x for x in ci._verdicts(case6, semi, robust)}
    assert v["semi"]["best"] == "b" and v["semi"]["runner_up"] == "a"      # 0.1 s vs 0.2 s
    # the tightest target met by anyone is 1e-5: a (2 s) beats b (3 s); c never meets it
    assert "1e-05" in v["case6"]["criterion"] and v["case6"]["best"] == "a"
    assert v["case6"]["values"]["c"] is None
    assert v["opt"]["best"] == "b"                                           # 1e-3: 0.05 s
    assert v["eps"]["best"] == "c"                                           # survives 32
    assert (ci._winner({"x": None, "y": None})) == (None, None)


def test_renders_from_synthetic_data(tmp_path):
    case6, semi, robust = _data()
    cases = {"6": {"what": "D = x0(10) - x0(5)", "short": "D", "ref": ci.D_REF,
                   "ref_how": "collocation", "fine": case6, "paths": _paths(case6)},
             "7": {"what": "|X_c(10) - X_c(5)|", "short": "|dX_c|", "ref": None,
                   "ref_how": "collocation failed: planted", "fine": {}, "paths": {}}}
    d = {"cases": cases, "semi_paths": _paths(semi), "not_converging": ["z"],
         "case6": case6, "semi": semi, "semi_reference": 1.23, "semi_reference_uncertainty":
         1e-9, "within_1pct": {"a": 8, "b": 8, "c": None}, "robust": robust,
         "drift": {m: {"n": 32, "t_end": 10.0, "value": 1e-12} for m in "abc"},
         "conditioning": {"a": {"n": [16, 32, 64], "cond": [1e5, 1.6e6, 2.6e7],
                                "size": [50, 98, 194], "slope": 4.0},
                          "b": {"n": [], "cond": [], "size": [], "slope": float("nan")}},
         "cond_h": 1e-3,
         "penalty": None, "verdicts": ci._verdicts(case6, semi, robust), "d_ref": ci.D_REF,
         "steps": {m: {"rtol": 1e-9} for m in "abc"}, "ladders": {}}
    ctx = ReportContext(out=tmp_path, quick=True)
    md = render_inextensibility(ctx, d)
    assert md.startswith("## Formulations of inextensibility compared")
    # the cheapest path of b on case 6: both of its runs, in order of wall time
    assert "| b | N 8, rtol 1e-09 -> 5.0e-04 at 0.05; N 16, rtol 1e-09 -> 2.0e-06 at 3 | 2 (0) |" in md
    assert "### Accuracy per cost: case 7" in md and "no reference (collocation failed: planted)" in md
    assert "Not candidates (" in md and md.rstrip().endswith(": z.")
    assert "| large amplitude |" in md and "| c (" in md
    assert (tmp_path / "figures" / "inext_work_precision.png").is_file()
    assert "| a | 16, 32, 64 | 50, 98, 194 | 1.0e+05, 1.6e+06, 2.6e+07 | 4 |" in md
    assert "| b | — | — | no per-step system | — |" in md
    assert (tmp_path / "figures" / "inext_conditioning.png").is_file()


def test_step_condition_runner_and_slope(tmp_path):
    """The conditioning runner on the cheapest per-step system (method_b_bdf2's Newton matrix,
    N = 16, 32, 64, 128: the quick ladder): finite condition numbers growing with N, and the
    fitted slope is the least-squares slope of the recorded values (no store: direct runs)."""
    import numpy as np

    ctx = ReportContext(out=tmp_path, quick=True)
    out = ci._conditioning(ctx, {"method_b_bdf2": ci.formulations()["method_b_bdf2"]}, True)
    r = out["method_b_bdf2"]
    assert r["n"] == list(ci.COND_NS[0]) and r["size"] == [3 * n + 2 for n in r["n"]]
    assert all(np.isfinite(r["cond"])) and all(b > a for a, b in zip(r["cond"], r["cond"][1:]))
    assert abs(r["slope"] - np.polyfit(np.log(r["n"]), np.log(r["cond"]), 1)[0]) < 1e-12
    assert 3.0 < r["slope"] < 7.0


def test_sparse_condition_number_agrees_with_the_dense_one():
    """:func:`condition_1` (sparse LU, seeded block 1-norm estimate of the inverse) against the
    dense ``numpy.linalg.cond(J, 1)`` on every built-in formulation's per-step matrix at
    N = 16, and on the worst case measured (``method_b``, N = 64: 6.5e-5 below): within 1e-4
    relative, never above the dense value by more than round-off (a lower bound), the same
    value on a second call (deterministic), and the caller's random state untouched."""
    import numpy as np

    from rftbench.cases import get_case

    c = get_case("6")
    cases = [(m, cls, max(16, cls.min_n)) for m, cls in ci.formulations().items()]
    cases.append(("method_b", ci.formulations()["method_b"], 64))
    for m, cls, n in cases:
        J = cls(n, c.params, c.forcing).step_matrix(c.shape, 0.0, ci.COND_H)
        if J is None:
            continue
        dense = np.linalg.cond(J, 1)
        np.random.seed(3)
        before = np.random.get_state()[1].copy()
        est = ci.condition_1(J)
        assert np.array_equal(np.random.get_state()[1], before)
        assert est == ci.condition_1(J)
        assert -1e-4 <= est / dense - 1.0 <= 1e-10, (m, n, est, dense)
    r, _ = ci._run_step_condition({"method": "method_b_bdf2", "case": "6", "n": 16, "h": ci.COND_H})
    assert r["status"] == "success" and np.isfinite(r["cond_1"])


class _Recorder:
    """A report context that records the normalised ``simulate`` points asked for and
    answers every one with a failed run (no solves)."""

    quick = False

    def __init__(self):
        from rftbench.sweep.runners import get_runner

        self.norm = get_runner("simulate").normalize
        self.points = []
        self.prefetched = []

    def compute(self, command, params):
        if command == "simulate":
            self.points.append(self.norm(dict(params)))
        return {"status": "failed", "message": "recorded only"}, None

    def prefetch(self, *a, **k):
        pass

    def prefetch_points(self, command, points):
        if command == "simulate":
            self.prefetched += [self.norm(dict(p)) for p in points]

    def check(self, *a, **k):
        pass

    def claim(self, *a, **k):
        pass

    def save_json(self, *a, **k):
        pass

    save_npz = save_json


def test_full_mode_shares_runs_through_the_store_keys():
    """Full mode: the drift asks for exactly the swimmers section's case-6 points (every
    formulation), and the robustness run at eps = 1 is the accuracy curve's N = 64 point, so
    neither is computed twice (before: 8 drift runs of 50 time units at N = 32 and 8 eps = 1
    runs of their own); the section's up-front prefetch (``_planned_points``) holds every
    point of its curves at every step control and the robustness amplitudes up to 16, so
    none of them is left to the section's own process."""
    import json

    from rftbench.report.compute.sim import compute_swimmers

    meths = ci.formulations()
    key = lambda p: json.dumps(p, sort_keys=True)              # noqa: E731
    rec = _Recorder()
    compute_swimmers(rec)
    swim = {key(p) for p in rec.points if p["case"] == "6"}
    rec.points.clear()
    ci._drift(rec, meths, False, {})
    drift = [key(p) for p in rec.points]
    assert len(drift) == len(meths) and set(drift) <= swim
    planned = {key(rec.norm(dict(p))) for p in ci._planned_points(
        meths, False, [("6", 10.0, [5.0, 10.0]), ("semicircle", ci.SEMI_T, None)])}
    rec.points.clear()
    fine = {m: ci._curve(rec, m, c, False, "6", 10.0, [5.0, 10.0], lambda r: None, ci.D_REF)
            for m, c in meths.items()}
    curve64 = {key(p) for p in rec.points if p["n"] == 64}
    ci._paths(rec, meths, False, "6", 10.0, [5.0, 10.0], lambda r: None, ci.D_REF, fine)
    asked = [key(p) for p in rec.points]
    assert asked and set(asked) <= planned
    for m in meths:
        rec.points.clear()
        ci._robustness(rec, {m: meths[m]}, False)      # every run fails here: eps = 1 only
        (robust,) = [key(p) for p in rec.points]
        assert robust in planned, m
        if 64 in ci._ladder(meths[m], False):
            assert robust in curve64, m                 # eps = 1 is the N = 64 point
    eps = {json.loads(k).get("amplitude") for k in planned}
    assert eps == {1.0, 4.0, 16.0}                 # larger ones: rounds of survivors


def test_swimmers_and_table_prefetch_exactly_their_runs_in_one_pool():
    """Full mode: the swimmers and the Table hand all their runs to one prefetch (one pool per
    section, not one per formulation), and the section then asks for exactly those points (a
    point missing from the prefetch would be computed serially in the section's process)."""
    import json

    from rftbench.report.compute.sim import compute_swimmers, compute_table

    key = lambda p: json.dumps(p, sort_keys=True)              # noqa: E731
    for compute in (compute_swimmers, compute_table):
        rec = _Recorder()
        compute(rec)
        asked = [key(p) for p in rec.points]
        fetched = [key(p) for p in rec.prefetched]
        assert len(set(fetched)) == len(fetched) > len(ci.formulations())
        assert set(asked) == set(fetched), compute.__name__


def test_robustness_rounds_run_exactly_the_serial_loops_points():
    """Full mode: the amplitudes above 16 are prefetched round by round for the formulations
    that survived the previous amplitude (planted failures: moreau at 64, penalty at 256), so
    the pool computes the same runs as the serial loop and none past a failure."""
    meths = {m: c for m, c in ci.formulations().items() if m in ("method_a", "moreau", "penalty")}
    fail = {("moreau", 64.0), ("penalty", 256.0)}

    class Ctx(_Recorder):
        pooled = True

        def __init__(self):
            super().__init__()
            self.rounds = []

        def prefetch_points(self, command, points):
            self.rounds.append(sorted((p["method"], p["amplitude"]) for p in points))

        def compute(self, command, params):
            bad = (params["method"], params.get("amplitude", 1.0)) in fail
            return {"status": "failed" if bad else "success", "message": ""}, None

    ctx = Ctx()
    ci._prefetch_robustness(ctx, meths, False)
    assert ctx.rounds == [[("method_a", 64.0), ("moreau", 64.0), ("penalty", 64.0)],
                          [("method_a", 256.0), ("penalty", 256.0)], [("method_a", 1024.0)]]
    robust = ci._robustness(ctx, meths, False)
    assert {m: r["largest"] for m, r in robust.items()} == {"method_a": 1024.0, "moreau": 16.0,
                                                           "penalty": 64.0}


def test_robustness_composes_past_eps_1_in_full_mode_only():
    """The full report's robustness runs past eps = 1 integrate 2 periods and compose the rest
    (tolerance ROBUST_COMPOSE_TOL); eps = 1 (the accuracy curve's N = 64 point) and quick mode
    integrate everything."""
    cls = ci.formulations()["method_a"]
    assert "compose_after" not in ci._robust_params("method_a", cls, False, 1.0)
    assert "compose_after" not in ci._robust_params("method_a", cls, True, 4.0)
    p = ci._robust_params("method_a", cls, False, 4.0)
    assert (p["compose_after"], p["compose_tol"], p["t_end"]) == (2, 1e-6, 10.0)


def test_robustness_text_gives_the_residual_and_the_runs_integrated_in_full():
    from rftbench.report.render.inext import _robust_composition_lines

    runs = lambda *xs: {"runs": [dict(zip(("eps", "composition", "composition_residual"), x))  # noqa: E731
                                 for x in xs]}
    robust = {"a": runs((1.0, None, None), (4.0, "composed", 3e-10), (16.0, "composed", 2.5e-9)),
              "b": runs((1.0, None, None), (4.0, "integrated in full: residual 2e-6", 2e-6)),
              "c": runs((1.0, None, None), (4.0, "failed within the integrated periods", None))}
    (text,) = [x for x in _robust_composition_lines(robust) if x]
    assert "the largest residual of the 2 composed runs is 2.50e-09 (a, eps = 16)" in text
    assert text.endswith("Integrated in full: b at eps = 4 (integrated in full: residual 2e-6).")
    assert _robust_composition_lines({"a": runs((1.0, None, None))}) == []   # quick mode


def test_a_composed_robustness_run_has_the_verdict_of_the_full_run():
    """method_a at eps = 4 (N = 64, 10 periods, rtol 1e-9): composed after 2 periods it
    succeeds like the run integrated over all 10, in fewer steps, and the composed shape
    residual is far below the tolerance."""
    from rftbench import api

    p = ci._robust_params("method_a", ci.formulations()["method_a"], False, 4.0)
    q = {k: v for k, v in p.items() if k not in ("case", "method", "n")}
    full_q = {k: v for k, v in q.items() if not k.startswith("compose")}
    comp = api.simulate(p["case"], p["method"], p["n"], **q).to_dict()
    full = api.simulate(p["case"], p["method"], p["n"], **full_q).to_dict()
    assert comp["status"] == full["status"] == "success"
    assert comp["composition"] == "composed" and comp["composition_residual"] < 1e-8
    assert comp["steps"] < 0.5 * full["steps"]
    # the composed periods repeat the last integrated one: D to the per-period variation
    assert abs(comp["displacement_window"] - full["displacement_window"]) < 1e-6
