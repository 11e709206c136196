"""Ctrl-C means "stop": a real SIGINT sent to a real run (issue 15, section 1).

Each test starts a subprocess, waits until the solver under test is running (its CasADi
plugin or scipy's SuperLU is mapped into the process, then a little longer), sends
``SIGINT`` with :func:`os.kill` and checks: exit code 130 and the one line
``rftbench: interrupted`` (CLI), a ``KeyboardInterrupt`` (Python API), nothing written
(``--save``), nothing stored (serial sweep).  Every run would take far longer than the test
waits (minutes uninterrupted), so a run that ends by itself fails the test.
"""
from __future__ import annotations

import json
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
    """``needle`` is mapped into ``pid`` *after its exec*.  Between fork and exec the child is
    a copy of this pytest process, which has CasADi's plugins mapped already (earlier tests
    loaded them): without the exec check the signal went out ``extra_wait`` after the fork,
    before the child's Python had installed its handlers under load (exit -2, seen at load 18)."""
    try:
        if Path(f"/proc/{pid}/cmdline").read_bytes() == _OWN_CMDLINE:
            return False                               # not exec'd yet
        return needle in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False


_OWN_CMDLINE = Path(f"/proc/{os.getpid()}/cmdline").read_bytes() if sys.platform != "win32" else b""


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


def test_a_second_sigint_during_the_tear_down_keeps_130_and_one_line(tmp_path):
    """After an interrupted run, ``cli.entry`` frees the solver objects; a SIGINT arriving
    there (a second Ctrl-C, or one a library re-raises while it is destroyed) must not turn
    exit 130 into "killed by SIGINT" (-2) with a traceback.  Planted: the interrupted
    command, then a SIGINT sent from inside the tear-down (``redirect_fd1_for_good``)."""
    script = tmp_path / "run.py"
    script.write_text(
        "import os, signal, time\n"
        "import rftbench.cli as cli\n"
        "def interrupted(args):\n"
        "    raise KeyboardInterrupt\n"
        "def build_parser():\n"
        "    class P:\n"
        "        def parse_args(self, argv):\n"
        "            class A: func = staticmethod(interrupted)\n"
        "            return A()\n"
        "    return P()\n"
        "def tear_down(target):\n"
        "    os.kill(os.getpid(), signal.SIGINT); time.sleep(0.2)\n"
        "cli.build_parser, cli.redirect_fd1_for_good = build_parser, tear_down\n"
        "cli.entry()\n")
    p = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, env=ENV,
                       preexec_fn=_default_sigint, timeout=60)
    assert p.returncode == 130, (p.returncode, p.stderr)
    assert p.stderr.strip() == "rftbench: interrupted", p.stderr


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


def _stored(store: Path) -> list:
    """``(params, status)`` of every point in a sweep store (none if it was never created)."""
    db = store / "results.sqlite"
    if not db.exists():
        return []
    con = sqlite3.connect(db, timeout=30)
    try:
        if not con.execute("SELECT 1 FROM sqlite_master WHERE name = 'results'").fetchone():
            return []                                       # being created
        return [(json.loads(p), st) for p, st in con.execute("SELECT params, status FROM results")]
    finally:
        con.close()


def test_report_interrupt_exits_130_and_stores_no_interrupted_point(tmp_path):
    """Ctrl-C during the report's first time-stepping section (quick, serial): exit 130 with
    ``rftbench: interrupted`` as the last line after the progress lines, no traceback, no
    ``index.md`` or temporary file written, and every point in the store a finished one (the
    interrupted simulation is not stored as a failure)."""
    out_dir, store = tmp_path / "rep", tmp_path / "st"
    rc, out, err = interrupt(CLI + ["report", "--quick", "--jobs", "1", "--out", str(out_dir),
                                    "--store", str(store)], "libcasadi_integrator_idas",
                             cwd=tmp_path)
    assert rc == 130, (rc, out, err)
    assert err.strip().splitlines()[-1] == "rftbench: interrupted", err
    assert "Traceback" not in err and "res failed" not in err
    written = [p.name for p in out_dir.rglob("*")] if out_dir.exists() else []
    assert "index.md" not in written and not [n for n in written if "tmp" in n.lower()], written
    statuses = [st for _, st in _stored(store)]
    assert all(st in ("success", "acceptable") for st in statuses), statuses


def test_serial_sweep_stores_no_interrupted_point(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text('name = "slow"\ncommand = "simulate"\n[fixed]\ncase = "6"\n'
                    't_end = 100.0\nrtol = 1e-10\nwindow = [1.0, 2.0]\n[axes]\nn = [300, 301]\n')
    store = tmp_path / "st"
    rc, out, err = interrupt(CLI + ["sweep", str(spec), "--jobs", "1", "--store", str(store)],
                             "libcasadi_integrator_idas")
    assert rc == 130, (rc, out, err)
    assert err.strip().splitlines()[-1] == "rftbench: interrupted"
    assert _stored(store) == []


def _descendants(pid: int) -> list:
    """``pid`` and every process below it (from /proc: pool workers, Dask nannies' workers)."""
    kids = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                kids.setdefault(int((d / "stat").read_text().rsplit(")", 1)[1].split()[1]),
                                []).append(int(d.name))
            except (OSError, ValueError, IndexError):
                pass
    out, todo = [], [pid]
    while todo:
        out.append(todo.pop())
        todo += kids.get(out[-1], [])
    return out


def _own_group():
    """Before exec: SIGINT at its default (as :func:`_default_sigint`) and a process group of
    its own, so the test can send SIGINT to the run's whole group -- what a terminal's Ctrl-C
    does -- without hitting pytest."""
    _default_sigint()
    os.setpgid(0, 0)


#: a fast point (N = 20, stored before the signal) and a slow one (N = 300, interrupted): over
#: 10 time units ~3 s of CPU (the rerun that completes the sweep is cheap), over 100 ~80 s
SWEEP = ('name = "two"\ncommand = "simulate"\n[fixed]\ncase = "6"\nt_end = {t_end}\n'
         'rtol = 1e-10\nwindow = [5.0, 10.0]\n[axes]\nn = [20, 300]\n')


@pytest.mark.parametrize("executor, target", [
    (["--jobs", "2"], "group"), (["--jobs", "2"], "parent"), (["--dask-local", "2"], "group"),
], ids=["pool-ctrl-c", "pool-kill-int", "dask-ctrl-c"])
def test_parallel_sweep_interrupt(executor, target, tmp_path):
    """A real SIGINT to a real ``sweep run --jobs 2`` (spawn process pool) or ``--dask-local 2``
    (Dask LocalCluster; dask[distributed] is a declared optional dependency and installed here:
    its absence would be an error of this test, not a skip), sent when the fast point is in the
    store and the slow one is computing in a worker: to the whole process group (a terminal's
    Ctrl-C: the workers get it too) and, for the pool, to the parent alone (``kill -INT``; a
    Dask cluster is closed by the parent the same way: measured exit 5 s after it).  The
    parent-only case runs the 100-unit slow point, so a parent that waits for its worker
    fails the 20 s bound, and is not rerun (80 s); the others rerun.

    Asserted: exit 130, the one line ``rftbench: interrupted`` on stderr (no traceback from a
    worker: the workers ignore SIGINT, the parent ends them), the exit within 20 s of the signal
    (before: a parent-only SIGINT waited for the worker's current point, ~45 s for a 100-unit
    run; a group SIGINT printed an idle worker's KeyboardInterrupt traceback), no worker left
    running, the store holding the finished point only (status success) and never the
    interrupted one, and a rerun of the same spec (serial, cheap) computing just the missing
    point and succeeding."""
    spec, store = tmp_path / "two.toml", tmp_path / "st"
    spec.write_text(SWEEP.format(t_end=100.0 if target == "parent" else 10.0))
    p = subprocess.Popen(CLI + ["sweep", "run", str(spec), *executor, "--store", str(store)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV,
                         cwd=tmp_path, preexec_fn=_own_group)
    start = time.monotonic()
    try:
        while len(_stored(store)) < 1:
            assert p.poll() is None, f"ended before a point was stored: {p.communicate()}"
            assert time.monotonic() - start < 120, "no point stored in 120 s"
            time.sleep(0.1)
        workers = [q for q in _descendants(p.pid) if q != p.pid
                   and _mapped(q, "libcasadi_integrator_idas")]
        assert workers and p.poll() is None, "the slow point was not running"
        (os.killpg if target == "group" else os.kill)(p.pid, signal.SIGINT)
        t_sig = time.monotonic()
        out, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    assert time.monotonic() - t_sig < 20, "the interrupted sweep did not stop promptly"
    assert p.returncode == 130, (p.returncode, out, err)
    assert [ln for ln in err.splitlines() if ln.strip()] == ["rftbench: interrupted"], err
    assert out == ""
    time.sleep(0.5)
    assert not [q for q in workers if Path(f"/proc/{q}").exists()
                and "Z" not in Path(f"/proc/{q}/stat").read_text().rsplit(")", 1)[1].split()[0]]
    assert [(pt["n"], st) for pt, st in _stored(store)] == [(20, "success")]
    if target == "parent":
        return
    rerun = subprocess.run(CLI + ["sweep", "run", str(spec), "--jobs", "1", "--store", str(store)],
                           capture_output=True, text=True, env=ENV, cwd=tmp_path, timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    assert "2 points (1 computed, 1 from the store)" in rerun.stdout, rerun.stdout
    assert sorted((pt["n"], st) for pt, st in _stored(store)) == [(20, "success"), (300, "success")]
