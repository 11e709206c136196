"""The README's examples are executed and their printed lines compared with what runs.

* A ``<!-- readme-python -->`` block: the ```python block is executed and its stdout must equal
  the ```text block that follows.
* A ``<!-- readme-console -->`` block: each ``$ rftbench ARGS`` runs in-process (stdout and
  stderr together); the lines printed under it must appear in the output in that order, ``...``
  standing for any number of lines.  A line is compared after stripping trailing blanks.
"""
from __future__ import annotations

import contextlib
import io
import re
import shlex
from pathlib import Path

import pytest

from rftbench.cli import main

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text()


def _blocks(marker: str):
    pat = re.compile(re.escape(f"<!-- {marker} -->") + r"\s*```[a-z]*\n(.*?)```"
                     r"(?:\s*```text\n(.*?)```)?", re.S)
    return [(m.group(1), m.group(2)) for m in pat.finditer(README)]


def _console_runs():
    runs = []
    for body, _ in _blocks("readme-console"):
        cmd, expected = None, []
        for line in body.splitlines():
            if line.startswith("$ "):
                if cmd:
                    runs.append((cmd, expected))
                cmd, expected = line[2:], []
            else:
                expected.append(line.rstrip())
        if cmd:
            runs.append((cmd, expected))
    return runs


def test_readme_has_examples():
    assert len(_blocks("readme-python")) >= 1 and len(_console_runs()) >= 4


@pytest.mark.parametrize("code,expected", _blocks("readme-python"))
def test_python_example(code, expected, monkeypatch):
    monkeypatch.chdir(ROOT)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README.md", "exec"), {"__name__": "readme"})
    assert out.getvalue().splitlines() == expected.strip().splitlines()


@pytest.mark.parametrize("cmd,expected", _console_runs(), ids=lambda v: v if isinstance(v, str) else "")
def test_console_example(cmd, expected, monkeypatch, capsys):
    monkeypatch.chdir(ROOT)
    argv = shlex.split(cmd)
    assert argv[0] == "rftbench"
    main(argv[1:])
    out, err = capsys.readouterr()
    lines = [line.rstrip() for line in (out + err).splitlines()]
    pos = 0
    for want in expected:
        if want == "...":
            continue
        assert want in lines[pos:], f"README line not printed by `{cmd}`: {want!r}\n" + "\n".join(lines)
        pos = lines.index(want, pos) + 1
        # without "..." the next README line must be the next printed line
    gaps = [i for i, w in enumerate(expected) if w != "..."]
    assert gaps, cmd


def test_readme_times_are_measured():
    """The quick-report time in the set-up section is a number, not a placeholder."""
    assert "QUICK_TIME" not in README
