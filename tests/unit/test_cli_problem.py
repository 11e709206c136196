"""Problem files from the command line: accepted wherever a case is, overrides on every
solving command, and each bad file refused with one line, exit 2, nothing written."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from rftbench.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[2]
CASE6 = str(ROOT / "examples/problems/case6.toml")


def _run(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def test_problem_file_gives_the_registry_numbers(capsys):
    rc, out, _ = _run(capsys, "linear", CASE6, "--json")
    f = json.loads(out)
    rc2, out2, _ = _run(capsys, "linear", "6", "--json")
    c = json.loads(out2)
    assert rc == rc2 == 0 and f["problem"] == "case6"
    assert f["mean_speed_converged"] == pytest.approx(c["mean_speed_converged"], rel=1e-12)
    assert f["problem_fingerprint"] == c["problem_fingerprint"]


def test_overrides_reach_every_solving_command(capsys):
    for cmd in (["linear", CASE6], ["simulate", CASE6, "--n", "8", "--t-end", "0.2"],
                ["periodic", CASE6, "--n", "8", "--intervals", "4"]):
        rc, out, err = _run(capsys, *cmd, "--gamma", "0.5", "--omega", "3", "--amplitude", "0.5",
                            "--json")
        assert rc == 0, err
        r = json.loads(out)
        assert (r["gamma"], r["omega"]) == (0.5, 3.0), cmd


def _bad(tmp_path, text):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    return str(f)


BAD_FILES = [
    ("[forcing]\nkappa0 = \"__import__('os').system('x')\"\n", "__import__"),
    ("[forcing]\nkappa0 = \"abs(s)*cos(omega*t)\"\n", "abs"),
    ("[forcing]\nkapa0 = \"cos(omega*t)\"\n", "did you mean"),
    ("[forcing\nkappa0 = 1\n", "line"),
    ("[forcing]\nkappa0 = \"1/(s - 0.5)*cos(omega*t)\"\n", "finite"),
    ("[forcing]\nkappa0 = \"cos(t)\"\n", "periodic"),
    ("[forcing]\nkappa0 = \"cos(omega*t)\"\n[parameters]\nomega = -1\n", "omega"),
    ("[forcing]\nkappa0 = \"cos(omega*t)\"\n[parameters]\ngamma = -1\n", "gamma"),
    ("[forcing.tabulated]\ns = [0, 0.5, 1]\nF1 = [0, 1, 0]\n", "8"),
]


@pytest.mark.parametrize("text, fragment", BAD_FILES)
def test_bad_problem_file_is_one_line_exit_2_and_writes_nothing(tmp_path, capsys, text, fragment):
    path = _bad(tmp_path, text)
    save = tmp_path / "out.npz"
    rc, out, err = _run(capsys, "simulate", path, "--n", "8", "--save", str(save))
    assert rc == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("rftbench: error:") and "Traceback" not in err
    assert fragment in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


def test_missing_file_and_report_problem_errors(tmp_path, capsys):
    rc, _, err = _run(capsys, "linear", str(tmp_path / "nope.toml"))
    assert rc == 2 and "nope.toml" in err and err.count("\n") == 1
    rc, _, err = _run(capsys, "report", "--problem", _bad(tmp_path, "[forcing]\nF3 = '1'\n"),
                      "--out", str(tmp_path / "rep"))
    assert rc == 2 and not (tmp_path / "rep").exists()
    rc, _, err = _run(capsys, "report", "--gamma", "2")
    assert rc == 2 and "--problem" in err


def test_every_option_has_help_and_its_default():
    parser = build_parser()
    import argparse

    def walk(p, path):
        for a in p._actions:
            if isinstance(a, argparse._SubParsersAction):
                for name, sub in a.choices.items():
                    yield from walk(sub, path + [name])
            elif a.option_strings and a.dest != "help":
                yield path, a
    missing = [(" ".join(path), a.option_strings[0]) for path, a in walk(parser, [])
               if not a.help]
    assert not missing, missing
    text = build_parser()._subparsers._group_actions[0].choices["simulate"].format_help()
    assert "default" in text and "--samples-per-period" in text


def test_wide_tables_fit_100_columns(capsys):
    for argv in (["methods"], ["cases"], ["optimize-linear", "--k-max", "4", "--starts", "2"]):
        rc, out, err = _run(capsys, *argv)
        assert rc == 0, err
        assert max(len(line) for line in out.splitlines()) <= 100, argv
        assert "None" not in out


def test_simulate_animate_writes_a_gif(tmp_path, capsys):
    gif = tmp_path / "swim.gif"
    rc, out, err = _run(capsys, "simulate", "6", "--n", "8", "--t-end", "0.2", "--animate",
                        str(gif), "--json")
    assert rc == 0, err
    assert json.loads(out)["animation"] == str(gif) and gif.stat().st_size > 0
    rc, out, err = _run(capsys, "simulate", "6", "--n", "8", "--animate", str(tmp_path / "x.png"))
    assert rc == 2 and "must end in .gif" in err
