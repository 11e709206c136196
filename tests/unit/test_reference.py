"""The reference solutions on file: schema of every entry, the estimates on sequences with
known answers, and a recomputation of the cheap subset checked against the stored values
within their bounds (the golden files must exist: a missing file fails)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from rftbench._util import InputError
from rftbench.benchmark import reference as ref
from rftbench.benchmark.quantities import parse_quantity
from rftbench.cli import main


def test_every_study_is_on_file_and_valid():
    entries = ref.load_entries()                        # validates every file's schema
    have = {(e["problem"], e["quantity"]) for e in entries}
    want = {(s.problem, q) for s in ref.STUDIES for q in s.quantities}
    assert want <= have, f"missing reference entries: {sorted(want - have)[:5]}"
    for e in entries:
        assert e["problem"] in ref.PROBLEMS and parse_quantity(e["quantity"])
        assert math.isfinite(e["value"]) and 0 <= e["uncertainty"] < math.inf
        a, b = e["routes"][:2]
        assert a["name"] != b["name"] and a["method"] != b["method"]   # two distinct routes
        assert e["uncertainty"] >= max(abs(a["value"] - b["value"]), a["error_estimate"],
                                       b["error_estimate"]) * (1 - 1e-12)
        assert e["provenance"]["code_version"] and e["problem_spec"]["fingerprint"]


def test_problem_specs_match_the_code():
    """A problem's content (forcing, gamma, omega, shape) is what the file was built from."""
    for e in ref.load_entries():
        assert e["problem_spec"]["fingerprint"] == ref.PROBLEMS[e["problem"]].load().fingerprint(), e["problem"]


def test_route_estimate_on_known_sequences():
    h = [1 / 16, 1 / 32, 1 / 64]
    second = ref.route_estimate([1 + 3 * x**2 + 5 * x**3 for x in h], 2.0)
    assert second["extrapolated"] and abs(second["observed_order"] - 2) < 0.5
    true_err = abs(second["value"] - 1)
    assert true_err <= second["error_estimate"]                        # the estimate bounds it
    spectral = ref.route_estimate([1 + 1e-6, 1 + 1e-9, 1 + 1e-12], None)
    assert spectral["value"] == 1 + 1e-12 and spectral["error_estimate"] == pytest.approx(1e-9 - 1e-12)
    noisy = ref.route_estimate([1e-12, -3e-12, 2e-12], 2.0)            # at the noise floor
    assert not noisy["extrapolated"] and noisy["error_estimate"] == pytest.approx(5e-12)
    assert ref.route_estimate([1.0, float("nan"), 1.0], 2.0)["error_estimate"] == math.inf


def test_combine_earns_the_bound():
    a = {"name": "A", "value": 1.0, "error_estimate": 1e-9}
    b = {"name": "B", "value": 1.0 + 1e-6, "error_estimate": 1e-8}
    c = ref.combine([a, b])
    assert c["value"] == 1.0 and c["uncertainty"] == pytest.approx(1e-6)
    assert c["agreement"]["difference_over_estimate"] == pytest.approx(100, rel=1e-6)


QUICK = [s for s in ref.STUDIES if s.quick]


@pytest.mark.parametrize("study", QUICK, ids=[f"{s.problem}:{s.quantities[0]}" for s in QUICK])
def test_cheap_subset_recomputes_within_its_bound(study):
    stored = {(e["problem"], e["quantity"]): e for e in ref.load_entries()}
    problem = ref.PROBLEMS[study.problem]
    fresh = [ref.compute_route(r, problem, study.quantities) for r in study.routes]
    for q in study.quantities:
        e = stored[(study.problem, q)]
        if "field" in e:                                  # a field: node by node, from the npz
            new, arrays = ref.combine_field([f[q] for f in fresh])
            old = ref.load_field(e)
            assert np.all(np.abs(arrays["value"] - old["value"]) <= old["uncertainty"]), q
            assert np.array_equal(old["s"], parse_quantity(q).nodes), q
        else:
            new = ref.combine([f[q] for f in fresh])
        assert abs(new["value"] - e["value"]) <= e["uncertainty"], (q, new["value"], e["value"])
        assert new["uncertainty"] <= 2 * e["uncertainty"] + 1e-15, q
        for r_new, r_old in zip((f[q] for f in fresh), e["routes"]):
            assert abs(r_new["value"] - r_old["value"]) <= max(r_old["error_estimate"],
                                                               e["uncertainty"]), (q, r_old["name"])


def test_floquet_exponent_spot_check():
    """The Floquet entries are too costly for CI (the time-stepper route runs 2 x 129 short
    solves per level): recompute each route's coarsest level for case 6 and compare it with
    the level value on file (deterministic up to round-off and the integrator's noise, which
    the route's own estimate covers)."""
    e = ref.get_entry(ref.load_entries(), "6", "floquet_exponent")
    problem = ref.PROBLEMS["6"]
    for route, old in zip((ref._floquet_collocation(), ref._floquet_stepper()), e["routes"]):
        coarse = ref.Route(route.name, route.method, route.command, route.levels[:1],
                           route.fixed, route.order)
        v = ref.compute_route(coarse, problem, ("floquet_exponent",))["floquet_exponent"]
        assert abs(v["values"][0] - old["values"][0]) <= max(old["error_estimate"],
                                                             e["uncertainty"]), route.name


@pytest.mark.skipif(not ref.NONLINEAR_OPTIMUM_BUILT, reason="nonlinear optimum not on file yet")
def test_nonlinear_optimum_spot_check():
    """The nonlinear optimum's coarse grid (N = K = 16, ~7 s) recomputed against the level
    value on file; the finer grid and route B (method_a on the finest optimum) are not rerun."""
    e = ref.get_entry(ref.load_entries(), "nonlinear-optimum", "nonlinear.optimal_mean_speed")
    route = ref._optimum_routes()[0]
    coarse = ref.Route(route.name, route.method, route.command, route.levels[:1], route.fixed)
    v = ref.compute_route(coarse, ref.PROBLEMS["nonlinear-optimum"],
                          ("nonlinear.optimal_mean_speed",))["nonlinear.optimal_mean_speed"]
    old = e["routes"][0]
    assert abs(v["values"][0] - old["values"][0]) <= max(old["error_estimate"], e["uncertainty"])


def test_validate_document_refuses_unearned_bounds():
    doc = json.loads(next((ref.reference_dir() / "solutions").glob("*.json")).read_text())
    doc["entries"][0]["uncertainty"] = 0.0
    doc["entries"][0]["routes"][0]["error_estimate"] = 1.0
    with pytest.raises(InputError, match="uncertainty below"):
        ref.validate_document(doc)


def test_cli_list_and_show(capsys):
    assert main(["reference", "list", "--json"]) == 0
    entries = json.loads(capsys.readouterr().out)["entries"]
    assert entries and all({"problem", "quantity", "value", "uncertainty", "description",
                            "routes"} <= e.keys() for e in entries)
    assert main(["reference", "show", "semicircle"]) == 0
    assert "int_kappa2(t=0.004)" in capsys.readouterr().out
    assert main(["reference", "show", "semicircl"]) == 2
    assert "did you mean 'semicircle'" in capsys.readouterr().err
    assert main(["reference", "build", "--only", "semicircl"]) == 2
