"""Problem files: schema, forms, overrides, one-line errors, the shipped examples."""
import json
import math
from pathlib import Path

import numpy as np
import pytest

from rftbench._util import InputError
from rftbench.cases import get_case
from rftbench.linear.theory import linear_summary
from rftbench.model import Eigenmode, Params, eigenmode_forcing
from rftbench.problemfile import (ProblemDefinition, is_problem_file, load_problem_file,
                                  parse_problem)

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "problems"
TWO_PI = 2 * math.pi
S = np.linspace(0.0, 1.0, 41)
MINIMAL = """
[parameters]
gamma = 1.0
omega = "2*pi"

[forcing]
kappa0 = "cos(2*pi*s)*cos(omega*t) + s*(1 - s)*sin(omega*t)"
"""


def write(tmp_path, text, name="p.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def error(call, *words):
    with pytest.raises(InputError) as info:
        call()
    msg = str(info.value)
    assert "\n" not in msg and msg == msg.strip()
    for w in words:
        assert w in msg, (w, msg)
    return msg


def file_error(tmp_path, text, *words):
    p = write(tmp_path, text)
    msg = error(lambda: load_problem_file(p), *words)
    assert msg.startswith(str(p) + ":"), msg
    return msg


# --- the examples ---------------------------------------------------------------------------
def test_case6_file_reproduces_registry_case6():
    P = load_problem_file(EXAMPLES / "case6.toml")
    case = get_case("6")
    f, r = P.forcing, case.forcing
    assert (P.gamma, P.omega, P.t_end, P.window) == (case.params.gamma, case.params.omega,
                                                     case.t_end, case.window)
    assert P.omega == r.omega
    for t in np.linspace(0.0, 1.0, 9):
        for n in range(4):
            ref = r.kappa0(S, t, n)
            np.testing.assert_allclose(f.kappa0(S, t, n), ref, rtol=0,
                                       atol=1e-13 * max(1.0, np.max(np.abs(ref))))
        ref = r.kappa0_t(S, t)
        np.testing.assert_allclose(f.kappa0_t(S, t), ref, rtol=0, atol=1e-13 * np.max(np.abs(ref)))
    np.testing.assert_allclose(P.shape.positions(S), case.shape.positions(S), atol=1e-15)


def test_minimal_file(tmp_path):
    P = load_problem_file(EXAMPLES / "minimal.toml")
    assert P.name == "minimal" and P.t_end is None and P.window is None
    assert (P.gamma, P.omega) == (1.0, TWO_PI)
    h, = P.forcing.harmonics
    np.testing.assert_allclose(h.A(S), np.cos(TWO_PI * S), atol=1e-14)
    np.testing.assert_allclose(h.B(S), -S * (1 - S), atol=1e-14)
    Q = load_problem_file(write(tmp_path, MINIMAL, "other.toml"))
    assert Q.name == "other"
    assert {k: v for k, v in Q.source.items() if k != "name"} == \
        {k: v for k, v in P.source.items() if k != "name"}


def test_novel_file_swims():
    P = load_problem_file(EXAMPLES / "novel.toml")
    assert P.gamma != 1.0 and P.omega != TWO_PI
    lin = linear_summary(P.forcing, Params(gamma=P.gamma, omega=P.omega))
    assert abs(lin["mean_speed_converged"]) > 1e-3
    k = P.forcing.kappa0(S[None, :], np.linspace(0, 2 * P.forcing.period, 40)[:, None])
    assert 2.0 <= np.max(np.abs(k)) <= 4.0
    assert P.t_end == pytest.approx(6 * P.forcing.period)
    assert P.window[1] - P.window[0] == pytest.approx(2 * P.forcing.period)


def test_source_is_canonical_json():
    P = load_problem_file(EXAMPLES / "novel.toml")
    text = json.dumps(P.source, sort_keys=False)
    assert json.loads(text) == P.source
    assert list(P.source) == sorted(P.source)
    assert P.source["parameters"]["omega"] == pytest.approx(3 * math.pi)
    assert isinstance(P, ProblemDefinition)
    assert P == load_problem_file(EXAMPLES / "novel.toml")
    assert hash(P) == hash(load_problem_file(EXAMPLES / "novel.toml"))


# --- forms ----------------------------------------------------------------------------------
def test_F1_F2_form_harmonic_and_missing_profile():
    P = parse_problem({"parameters": {"omega": 3.0},
                       "forcing": {"F2": "s^2", "harmonic": 2}})
    t = 0.4
    np.testing.assert_allclose(P.forcing.kappa0(S, t), S ** 2 * np.sin(6.0 * t), atol=1e-15)
    assert P.source["forcing"] == {"F1": None, "F2": "s^2", "harmonic": 2, "normalize": False}


def test_normalise_spellings():
    for key in ("normalise", "normalize"):
        P = parse_problem({"forcing": {"F1": "s", key: True}})
        assert P.forcing.harmonics[0].A.l2_norm() == pytest.approx(1.0, abs=1e-13)
    error(lambda: parse_problem({"forcing": {"F1": "s", "normalise": True,
                                             "normalize": True}}), "not both")


def test_eigenmode_form():
    a = [[0.0, 1.0], [0.5, 0.0]]
    P = parse_problem({"forcing": {"eigenmodes": {"a": a}}})
    ref = eigenmode_forcing(np.array(a), np.zeros((2, 2)), TWO_PI)
    for t in (0.1, 0.6):
        np.testing.assert_allclose(P.forcing.kappa0(S, t), ref.kappa0(S, t), atol=1e-14)
    P1 = parse_problem({"forcing": {"eigenmodes": {"b": [1.0, 0.0, 2.0]}}})
    np.testing.assert_allclose(P1.forcing.kappa0(S, 0.25), -(Eigenmode(1)(S) + 2 * Eigenmode(3)(S)),
                               atol=1e-13)
    assert P1.source["forcing"]["eigenmodes"]["a"] == [[0.0, 0.0, 0.0]]


def test_tabulated_form():
    s = np.linspace(0, 1, 21)
    data = {"forcing": {"tabulated": {"s": s.tolist(), "F1": np.cos(TWO_PI * s).tolist(),
                                      "normalise": True}}}
    P = parse_problem(data)
    h, = P.forcing.harmonics
    np.testing.assert_allclose(h.A(S), math.sqrt(2) * np.cos(TWO_PI * S), atol=1e-4)
    assert np.all(h.B(S) == 0)
    assert P.source["forcing"]["tabulated"]["normalize"] is True


def test_shapes_and_time():
    P = parse_problem({"forcing": {"F1": "s"}, "shape": {"initial": "semicircle",
                                                         "x0": [1.0, 2.0]},
                       "time": {"t_end": 2.0, "window": [1.0, 2.0]}})
    np.testing.assert_allclose(P.shape.positions(np.array([1.0]))[0], [1.0, 2.0 + 2 / math.pi],
                               atol=1e-14)
    assert P.window == (1.0, 2.0)
    Q = parse_problem({"forcing": {"F1": "s"}, "shape": {"theta": "a*s"},
                       "constants": {"a": 0.5}})
    assert Q.shape.theta(0.7, 1) == pytest.approx(0.5)
    R = parse_problem({"forcing": {"F1": "s"}, "shape": {"angle": "pi/2"}})
    np.testing.assert_allclose(R.shape.positions(np.array([1.0]))[0], [0.0, 1.0], atol=1e-15)


def test_amplitude_scales():
    P = parse_problem({"parameters": {"amplitude": 2.5}, "forcing": {"kappa0": "s*cos(omega*t)"}})
    np.testing.assert_allclose(P.forcing.kappa0(S, 0.0), 2.5 * S, atol=1e-15)


# --- overrides ------------------------------------------------------------------------------
def test_overrides_change_omega_everywhere():
    data = {"parameters": {"omega": "2*pi"}, "constants": {"q": 1.0},
            "forcing": {"kappa0": "cos(q*pi*s)*sin(omega*t)"}}
    P = parse_problem(data, {"omega": 3.0, "constants.q": 2.0, "gamma": 0.5})
    assert P.omega == 3.0 and P.forcing.omega == 3.0 and P.gamma == 0.5
    for t in (0.2, 1.3):
        np.testing.assert_allclose(P.forcing.kappa0(S, t), np.cos(2 * math.pi * S) * np.sin(3 * t),
                                   atol=1e-14)
    assert P.source["parameters"]["omega"] == 3.0 and P.source["constants"] == {"q": 2.0}
    assert data["constants"]["q"] == 1.0                      # the input is not modified
    Q = parse_problem({"forcing": {"F1": "cos(omega*s)"}}, {"omega": "pi"})
    np.testing.assert_allclose(Q.forcing.harmonics[0].A(S), np.cos(math.pi * S), atol=1e-15)
    assert Q.omega == pytest.approx(math.pi)
    # equal effective content -> equal source
    R = parse_problem({"parameters": {"omega": 3.0}, "constants": {"q": 2.0},
                       "forcing": {"kappa0": "cos(q*pi*s)*sin(omega*t)"}}, {"gamma": 0.5})
    assert R.source == P.source


def test_override_errors():
    data = {"constants": {"q": 1.0}, "forcing": {"kappa0": "cos(q*s)*cos(omega*t)"}}
    error(lambda: parse_problem(data, {"constants.r": 2.0}, origin="x.toml"),
          "x.toml:", "no constant 'r'")
    error(lambda: parse_problem(data, {"gama": 2.0}), "unknown override 'gama'",
          "did you mean 'gamma'?")
    error(lambda: parse_problem(data, {"gamma": "big"}), "must be a number")


# --- errors ---------------------------------------------------------------------------------
def test_missing_file(tmp_path):
    p = tmp_path / "nope.toml"
    msg = error(lambda: load_problem_file(p), "no such problem file")
    assert msg.startswith(str(p))


def test_malformed_toml(tmp_path):
    file_error(tmp_path, "[parameters]\ngamma = \n", "malformed TOML", "line 2")


@pytest.mark.parametrize("text, words", [
    (MINIMAL.replace("gamma", "gama"), ["unknown key 'gama' in [parameters]",
                                        "did you mean 'gamma'?"]),
    (MINIMAL + "\n[tme]\nt_end = 1.0\n", ["unknown key 'tme'", "did you mean 'time'?"]),
    (MINIMAL.replace("kappa0 =", "kapa0 ="), ["unknown key 'kapa0'", "did you mean 'kappa0'?"]),
    ("[forcing]\n", ["defines no forcing"]),
    ("[parameters]\ngamma = 1.0\n", ["no [forcing]"]),
    (MINIMAL + 'F1 = "s"\n', ["more than one forcing form"]),
    (MINIMAL + "[forcing.eigenmodes]\na = [[1.0]]\n", ["more than one forcing form"]),
    (MINIMAL.replace("gamma = 1.0", 'gamma = "one"'), ["gamma must be a number"]),
    (MINIMAL.replace("gamma = 1.0", "gamma = true"), ["gamma must be a number"]),
    (MINIMAL.replace("gamma = 1.0", "gamma = -1.0"), ["gamma must be > -1"]),
    (MINIMAL.replace('"2*pi"', '"-2*pi"'), ["omega must be > 0"]),
    (MINIMAL.replace('"2*pi"', "0"), ["omega must be > 0"]),
    (MINIMAL.replace('"2*pi"', '"2*pj"'), ["omega", "unknown name 'pj'", "did you mean 'pi'?"]),
    (MINIMAL.replace('"2*pi"', '"2*s"'), ["omega", "unknown name 's'"]),
    (MINIMAL.replace("cos(2*pi*s)", "__import__('os')"), ["kappa0", "'__import__'"]),
    (MINIMAL.replace("cos(2*pi*s)", "().__class__"), ["attribute access"]),
    (MINIMAL.replace("cos(2*pi*s)", "abs(s)"), ["non-smooth"]),
    (MINIMAL.replace("cos(2*pi*s)", "(1/s)"), ["not finite"]),
    (MINIMAL.replace("cos(2*pi*s)", "sqrt(s - 0.5)"), ["not finite"]),
    (MINIMAL.replace("cos(omega*t)", "cos(t)"), ["not periodic", "omega"]),
    (MINIMAL + "normalise = true\n", ["normalise applies to the F1/F2 forms"]),
    (MINIMAL + "harmonic = 2\n", ["harmonic applies to the F1/F2 forms"]),
    (MINIMAL.replace('kappa0 = "', 'kappa0 = "1 + '), ["non-zero time mean"]),
    (MINIMAL.replace('"cos(2*pi*s)*cos(omega*t) + s*(1 - s)*sin(omega*t)"', "3"),
     ["kappa0 must be a string"]),
    ('[forcing]\nF1 = "s"\nharmonic = 0\n', ["harmonic must be in 1..127"]),
    ('[forcing]\nF1 = "s"\nnormalise = "yes"\n', ["must be true or false"]),
    ('[forcing]\nF1 = "s*t"\n', ["'t' is not allowed here"]),
    ("[forcing.tabulated]\ns = [0.0, 0.5, 1.0]\nF1 = [1.0, 2.0, 3.0]\n",
     ["[forcing.tabulated] F1", "at least 8"]),
    ("[forcing.tabulated]\ns = [0, 0.1, 0.3, 0.2, 0.5, 0.6, 0.8, 1.0]\nF1 = [0, 0, 0, 0, 0, 0, 0, 0]\n",
     ["strictly increasing"]),
    ("[forcing.tabulated]\ns = [0, 0.1, 0.2, 0.3, 0.5, 0.6, 0.8, 1.0]\nF1 = [0, 0, 0]\n",
     ["3 values but s has 8 points"]),
    ("[forcing.tabulated]\nF1 = [0, 0, 0]\n", ["needs s"]),
    ("[forcing.tabulated]\ns = [0, 0.1, 0.2, 0.3, 0.5, 0.6, 0.8, 1.0]\nF1 = [0, 0, 0, 0, 0, 0, 0, \"x\"]\n",
     ["F1[7] must be a number"]),
    ("[forcing.eigenmodes]\na = [[1.0, 2.0], [1.0]]\n", ["same, non-zero length"]),
    ("[forcing.eigenmodes]\na = [[1.0, 2.0]]\nb = [[1.0]]\n", ["same shape"]),
    ("[forcing.eigenmodes]\nc = [[1.0]]\n", ["unknown key 'c'"]),
    ('[forcing]\nnormalise = true\n[forcing.eigenmodes]\na = [[1.0]]\n', ["not to [forcing.eigenmodes]"]),
    (MINIMAL + "[time]\nt_end = 10.0\nwindow = [5.0, 12.0]\n", ["window", "t_end = 10"]),
    (MINIMAL + "[time]\nt_end = 10.0\nwindow = [6.0, 5.0]\n", ["window"]),
    (MINIMAL + "[time]\nwindow = [-1.0, 5.0]\n", ["window"]),
    (MINIMAL + "[time]\nt_end = -1.0\n", ["t_end must be > 0"]),
    (MINIMAL + "[shape]\ninitial = \"straigt\"\n", ["did you mean 'straight'?"]),
    (MINIMAL + "[shape]\ninitial = \"semicircle\"\nangle = 1.0\n", ["angle applies"]),
    (MINIMAL + "[shape]\ntheta = \"s\"\ninitial = \"straight\"\n", ["not both"]),
    (MINIMAL + "[shape]\nx0 = [1.0]\n", ["x0 must be two numbers"]),
    (MINIMAL + "[shape]\ntheta = \"1/s\"\n", ["[shape] theta", "not finite"]),
    (MINIMAL + "[constants]\nomega = 3.0\n", ["'omega' is reserved"]),
    (MINIMAL + "[constants]\nq = \"3\"\n", ["[constants] q must be a number"]),
    (MINIMAL + "[constants]\nsin = 3.0\n", ["reserved"]),
    (MINIMAL + "name = 3\n", ["unknown key 'name' in [forcing]"]),  # after a table: in it
    ("name = 3\n" + MINIMAL, ["name must be a string"]),
    ("parameters = 3\n[forcing]\nF1 = \"s\"\n", ["[parameters] must be a table"]),
])
def test_file_errors(tmp_path, text, words):
    file_error(tmp_path, text, *words)


def test_is_problem_file():
    assert is_problem_file("my.toml") and is_problem_file(Path("a/b/C.TOML"))
    assert not is_problem_file("6") and not is_problem_file("wave") and not is_problem_file(None)
