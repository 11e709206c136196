"""Sweep specs and runner parameters: ranges, canonical points, validation."""
from __future__ import annotations

import pytest

from rftbench.sweep import builtin_specs, get_runner, load_spec, point_key
from rftbench.sweep.spec import MAX_POINTS


def _axis(values, param="x", command="_selftest"):
    sp = load_spec({"command": command, "axes": {param: values}})
    return [p[param] for p in sp.points()]


def test_linspace_logspace_step_factor_ranges():
    assert _axis({"start": 0.0, "stop": 1.0, "num": 5}) == [0.0, 0.25, 0.5, 0.75, 1.0]
    assert _axis({"start": 0.1, "stop": 0.5, "step": 0.1}) == [0.1, 0.2, 0.3, 0.4, 0.5]
    assert _axis({"start": 1.0, "stop": 100.0, "num": 3, "log": True}) == [1.0, 10.0, 100.0]
    assert _axis({"start": 16, "factor": 2, "num": 4}, "work") == [16, 32, 64, 128]
    assert _axis({"start": 0.008, "factor": 0.5, "num": 3}) == [0.008, 0.004, 0.002]
    assert _axis({"values": [3, 1]}, "seed") == [3, 1]


def test_generated_floats_match_hand_written_lists():
    """0.1 + 2*0.1 is 0.30000000000000004 in binary; rounded to 12 digits it keys as 0.3."""
    a = load_spec({"command": "_selftest", "axes": {"x": {"start": 0.1, "stop": 0.3,
                                                          "step": 0.1}}}).points()
    b = load_spec({"command": "_selftest", "axes": {"x": [0.1, 0.2, 0.3]}}).points()
    assert [point_key("_selftest", p) for p in a] == [point_key("_selftest", p) for p in b]


def test_points_are_canonical_and_ordered():
    sp = load_spec({"command": "_selftest", "fixed": {"size": 2},
                    "axes": {"seed": [1, 2], "x": [1, 2.5]}})
    pts = sp.points()
    assert [(p["seed"], p["x"]) for p in pts] == [(1, 1.0), (1, 2.5), (2, 1.0), (2, 2.5)]
    assert all(isinstance(p["x"], float) and p["mode"] == "ok" for p in pts)  # defaults filled
    # the same point written with defaults explicit gets the same key
    explicit = dict(pts[0])
    assert point_key("_selftest", get_runner("_selftest").normalize(explicit)) == \
        point_key("_selftest", pts[0])


def test_int_written_as_float_is_accepted_but_not_a_fraction():
    assert _axis([16.0, 32], "work") == [16, 32]
    with pytest.raises(ValueError, match="must be an integer"):
        _axis([16, 22.5], "work")


@pytest.mark.parametrize("spec, fragment", [
    ({"axes": {"x": [1.0]}}, "missing key 'command'"),
    ({"command": "nosuch"}, "unknown command 'nosuch'"),
    ({"command": "_selftest", "extra": 1}, "unknown key 'extra'"),
    ({"command": "_selftest", "fixed": {"bogus": 1}}, "unknown parameter 'bogus'"),
    ({"command": "_selftest", "axes": {"bogus": [1]}}, "unknown parameter 'bogus'"),
    ({"command": "_selftest", "axes": {"x": []}}, "axis 'x' is empty"),
    ({"command": "_selftest", "axes": {"x": 3.0}}, "must be a list of values or a range"),
    ({"command": "_selftest", "axes": {"x": {"start": 0, "end": 1}}}, "unknown range key 'end'"),
    ({"command": "_selftest", "axes": {"x": {"start": 0, "num": 3}}}, "a range needs"),
    ({"command": "_selftest", "axes": {"x": {"start": -1.0, "stop": 1.0, "num": 3,
                                             "log": True}}}, "log range needs start, stop > 0"),
    ({"command": "_selftest", "axes": {"x": {"start": 0.0, "stop": 1.0, "step": -0.5}}},
     "does not lead"),
    ({"command": "_selftest", "axes": {"x": {"start": 0.0, "stop": 1.0, "num": 0}}},
     "num must be a positive integer"),
    ({"command": "_selftest", "axes": {"x": ["abc"]}}, "must be a number"),
    ({"command": "_selftest", "axes": {"x": [True]}}, "must be a number"),
    ({"command": "_selftest", "axes": {"mode": ["maybe"]}}, "must be one of ok, fail"),
    ({"command": "_selftest", "axes": {"sleep": [-1.0]}}, "must be >= 0"),
    ({"command": "_selftest", "axes": {"x": [1.0, 1]}}, "same point"),
    ({"command": "_selftest", "fixed": {"x": 1.0}, "axes": {"x": [2.0]}},
     "both fixed and an axis"),
    ({"command": "simulate", "axes": {"case": ["nosuch"]}}, "unknown case"),
    ({"command": "simulate", "axes": {"case": ["6"], "n": [3, 25]}}, "N must be >= 4"),
    ({"command": "simulate", "fixed": {"method": "m", "n": 8, "window": [1.0]},
      "axes": {"case": ["6"]}}, "must be a pair"),
    ({"command": "linear", "axes": {"case": ["6"], "k_max": [0]}}, "must be >= 1"),
    ({"command": "_selftest", "axes": {"x": {"start": 0.0, "stop": 1.0,
                                             "step": 1.0 / MAX_POINTS / 2}}}, "more than"),
])
def test_bad_specs_raise_one_line_value_error(spec, fragment):
    with pytest.raises(ValueError) as info:
        load_spec(spec)
    msg = str(info.value)
    assert fragment in msg and "\n" not in msg


def test_malformed_toml_and_missing_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('command = "linear"\n[axes\ncase = ["6"]\n')
    with pytest.raises(ValueError, match="malformed TOML"):
        load_spec(bad)
    with pytest.raises(ValueError, match="not found"):
        load_spec(tmp_path / "missing.toml")
    with pytest.raises(ValueError, match="is a directory"):
        load_spec(tmp_path)


def test_builtin_studies_are_valid_specs():
    specs = builtin_specs()
    for name in ("convergence_n", "convergence_dt", "amplitude_case6", "gamma_case6"):
        assert name in specs
    for name in specs:
        sp = load_spec(name)
        assert sp.name == name and sp.size == len(sp.points()) > 0
    amp = [p["amplitude"] for p in load_spec("amplitude_case6").points()]
    assert amp[0] == 0.05 and amp[-1] == 2.0 and amp == sorted(amp)
    assert {p["case"] for p in load_spec("convergence_n").points()} == {"6", "7"}


