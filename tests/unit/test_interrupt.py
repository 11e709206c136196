"""Ctrl-C means "stop": a real SIGINT sent to a real run (issue 15, section 1).

Each test starts a subprocess, waits until the solver under test is running (its CasADi
plugin or scipy's SuperLU is mapped into the process, then a little longer), sends
``SIGINT`` with :func:`os.kill` and checks: exit code 130 and the one line
``rftbench: interrupted`` (CLI), a ``KeyboardInterrupt`` (Python API), nothing written
(``--save``), nothing stored (serial sweep).  Every run would take far longer than the test
waits (minutes uninterrupted), so a run that ends by itself fails the test.
"""
from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
ENV = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")


def _mapped(pid: int, needle: str) -> bool:
    try:
        return needle in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False


def _default_sigint():
    """In the child before exec: SIGINT to its default, as a terminal's Ctrl-C finds it.  A run
    started from a background job or a non-interactive script inherits SIGINT *ignored* (and
    Python then keeps it ignored), which is not what these tests are about."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def interrupt(cmd, needle: str, extra_wait: float = 1.0, timeout: float = 90.0, cwd=None):
    """Run ``cmd``; once ``needle`` (a shared-library name) is mapped into the process and
    ``extra_wait`` seconds more have passed, send SIGINT; return (rc, stdout, stderr)."""
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env=ENV, cwd=cwd, preexec_fn=_default_sigint)
    start = time.monotonic()
    while not _mapped(p.pid, needle):
        assert p.poll() is None, f"ended before {needle} was loaded: {p.communicate()}"
        assert time.monotonic() - start < timeout, f"{needle} never loaded"
        time.sleep(0.05)
    time.sleep(extra_wait)
    assert p.poll() is None, "the run ended before it could be interrupted"
    os.kill(p.pid, signal.SIGINT)
    out, err = p.communicate(timeout=timeout)
    return p.returncode, out, err


CLI = [sys.executable, "-m", "rftbench"]
#: ~80 s uninterrupted (IDAS, 55 000 steps); interrupted: exit ~1 s after the signal
LONG = ["simulate", "6", "--n", "300", "--t-end", "100", "--rtol", "1e-10"]


@pytest.mark.parametrize("argv, needle", [
    (LONG, "libcasadi_integrator_idas"),                                         # IDAS
    (["simulate", "6", "--n", "400", "--t-end", "500", "--dt", "1e-3"], "_superlu"),  # Newton
    (["simulate", "6", "--method", "method_b_bdf2", "--n", "3000", "--t-end", "50",
      "--dt", "1e-3"], "casadi"),                                                # method_b
    (["periodic", "6", "--n", "32", "--intervals", "32", "--amplitude", "60"],
     "libcasadi_rootfinder_newton"),                     # continuation, ~5 s after the load
    (["periodic", "6", "--n", "48", "--intervals", "48", "--amplitude", "30", "--solver",
      "ipopt"], "libcasadi_nlpsol_ipopt"),               # IPOPT, ~4 s after the load
], ids=["idas", "fixed-step-newton", "method_b", "collocation-newton", "ipopt"])
def test_cli_interrupt_exits_130_with_one_line(argv, needle, tmp_path):
    save = tmp_path / "run.npz"
    extra = ["--save", str(save)] if argv[0] == "simulate" else []
    rc, out, err = interrupt(CLI + argv + extra, needle, cwd=tmp_path,
                             extra_wait=0.5 if argv[0] == "periodic" else 1.0)
    assert rc == 130, (rc, out, err)
    lines = [ln for ln in err.splitlines() if ln.strip() and "CasADi - " not in ln]
    assert lines == ["rftbench: interrupted"], err
    assert "Traceback" not in err and "IDAS" not in err and "res failed" not in err
    assert out == ""
    assert sorted(p.name for p in tmp_path.iterdir()) == []     # no file, no temporary


def test_python_api_raises_keyboard_interrupt(tmp_path):
    script = tmp_path / "run.py"
    script.write_text(
        "import rftbench\n"
        "try:\n"
        "    r = rftbench.simulate('6', n=300, t_end=100, rtol=1e-10)\n"
        "    print('RESULT', r.status, r.message)\n"
        "except KeyboardInterrupt:\n"
        "    print('KeyboardInterrupt')\n")
    rc, out, err = interrupt([sys.executable, str(script)], "libcasadi_integrator_idas")
    assert out.strip() == "KeyboardInterrupt", (out, err)
    assert rc == 0
    assert "res failed" not in err


def test_serial_sweep_stores_no_interrupted_point(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text('name = "slow"\ncommand = "simulate"\n[fixed]\ncase = "6"\n'
                    't_end = 100.0\nrtol = 1e-10\nwindow = [1.0, 2.0]\n[axes]\nn = [300, 301]\n')
    store = tmp_path / "st"
    rc, out, err = interrupt(CLI + ["sweep", str(spec), "--jobs", "1", "--store", str(store)],
                             "libcasadi_integrator_idas")
    assert rc == 130, (rc, out, err)
    assert err.strip().splitlines()[-1] == "rftbench: interrupted"
    db = store / "results.sqlite"
    if db.exists():
        con = sqlite3.connect(db)
        tables = [r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='table'")]
        rows = sum(con.execute(f"SELECT COUNT(*) FROM {t}").fetchone()[0] for t in tables
                   if t == "points")
        con.close()
        assert rows == 0
