"""The bad-input matrix (issue 15): every bad input is one line, exit code 2, no traceback,
nothing written -- on the command line (in process, through :func:`rftbench.cli.main`) and in
the Python API (:class:`rftbench.InputError`, one line).  Plus the neighbouring exits:
``--strict`` (1 on a solver failure), an internal error (1, a pointer to ``--debug``), a closed
pipe (quiet), real subprocesses for the size guards and unwritable outputs.
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

import rftbench
from rftbench import InputError
from rftbench.cli import main

ROOT = Path(__file__).resolve().parents[2]
ENV = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))

#: (id, argv, a fragment the one-line message must contain)
CLI_CASES = [
    ("unknown-case", ["linear", "99"], "unknown case"),
    ("missing-file", ["linear", "nope.toml"], "nope.toml"),
    ("k-max-zero", ["linear", "6", "--k-max", "0"], "k_max"),
    ("k-max-text", ["linear", "6", "--k-max", "ten"], "k_max"),
    ("gamma-nan", ["linear", "6", "--gamma", "nan"], "finite"),
    ("gamma-le-minus-one", ["linear", "6", "--gamma", "-1"], "gamma"),
    ("omega-zero", ["linear", "6", "--omega", "0"], "omega"),
    ("const-no-equals", ["linear", "6", "--const", "q"], "NAME=VALUE"),
    ("const-on-case", ["linear", "6", "--const", "q=2"], "constants"),
    ("amplitude-inf", ["simulate", "6", "--amplitude", "inf"], "finite"),
    ("unknown-method", ["simulate", "6", "--method", "rk4"], "unknown method"),
    ("n-below-min", ["simulate", "6", "--n", "3"], "N must be >= 4"),
    ("n-text", ["simulate", "6", "--n", "many"], "integer"),
    ("t-end-negative", ["simulate", "6", "--t-end", "-1"], "t_end"),
    ("t-end-zero", ["simulate", "6", "--t-end", "0"], "t_end"),
    ("window-outside", ["simulate", "6", "--t-end", "1", "--window", "0.5", "2"], "window"),
    ("window-reversed", ["simulate", "6", "--t-end", "1", "--window", "0.8", "0.2"], "window"),
    ("rtol-negative", ["simulate", "6", "--rtol", "-1e-6"], "rtol"),
    ("dt-zero", ["simulate", "6", "--dt", "0"], "dt"),
    ("dt-exceeds-span", ["simulate", "6", "--t-end", "0.1", "--dt", "1"], "dt"),
    ("rtol-and-dt", ["simulate", "6", "--rtol", "1e-6", "--dt", "1e-3"], "not allowed"),
    ("rtol-fixed-step-method", ["simulate", "6", "--method", "method_b_bdf2", "--rtol", "1e-6"],
     "fixed-step"),
    ("samples-too-few", ["simulate", "6", "--samples-per-period", "2"], "samples"),
    ("beta-zero", ["simulate", "6", "--method", "penalty", "--beta", "0"], "beta must be > 0"),
    ("beta-negative", ["simulate", "6", "--method", "penalty", "--beta", "-1e8"], "beta"),
    ("beta-nan", ["simulate", "6", "--method", "penalty", "--beta", "nan"], "finite"),
    ("beta-inf", ["simulate", "6", "--method", "penalty", "--beta", "inf"], "finite"),
    ("beta-other-method", ["simulate", "6", "--method", "method_a", "--beta", "1e6"],
     "only to a formulation with a stretching modulus"),
    ("beta-default-method", ["simulate", "6", "--beta", "1e6"], "not to --method method_a"),
    ("verify-beta-zero", ["verify", "--method", "penalty", "--beta", "0"], "beta"),
    ("verify-beta-other-method", ["verify", "--method", "moreau", "--beta", "1e6"],
     "stretching modulus"),
    ("huge-n", ["simulate", "6", "--n", "100000", "--t-end", "0.001"], "GiB of memory"),
    ("tiny-dt", ["simulate", "6", "--dt", "1e-9", "--t-end", "1"], "1e+09 fixed steps"),
    ("huge-samples", ["simulate", "6", "--samples-per-period", "1000000"], "output samples"),
    ("save-not-npz", ["simulate", "6", "--save", "out.txt"], ".npz"),
    ("save-missing-folder", ["simulate", "6", "--save", "no/such/dir/x.npz"], "does not exist"),
    ("save-is-folder", ["simulate", "6", "--save", "adir.npz"], "directory"),
    ("animate-not-gif", ["simulate", "6", "--animate", "x.png"], ".gif"),
    ("periodic-n-small", ["periodic", "6", "--n", "4"], "n must be >= 8"),
    ("periodic-intervals-one", ["periodic", "6", "--intervals", "1"], "intervals"),
    ("periodic-solver", ["periodic", "6", "--solver", "magic"], "solver"),
    ("periodic-no-forcing-case", ["periodic", "semicircle"], "zero forcing"),
    ("periodic-zero-forcing", ["periodic", "1", "--amplitude", "0"], "zero"),
    ("periodic-huge", ["periodic", "6", "--n", "96", "--intervals", "96"], "GiB of memory"),
    ("periodic-huge-ipopt", ["periodic", "6", "--n", "64", "--intervals", "128", "--solver",
                             "ipopt"], "GiB of memory"),
    ("optimize-huge", ["optimize", "--n", "64", "--intervals", "80"], "GiB of memory"),
    ("optimize-work-and-norm", ["optimize", "--no-norm-constraint", "--amplitude", "2"],
     "amplitude"),
    ("optimize-no-target", ["optimize", "--no-norm-constraint"], "work"),
    ("optimize-work-negative", ["optimize", "--work", "-0.01"], "work must be > 0"),
    ("optimize-work-zero", ["optimize", "--no-norm-constraint", "--work", "0"], "work must be > 0"),
    ("optimize-work-below-minimum", ["optimize", "--amplitude", "1", "--work", "1e-9"],
     "infeasible at amplitude 1"),
    ("optimize-work-above-maximum", ["optimize", "--amplitude", "1", "--work", "1e3"],
     "infeasible at amplitude 1"),
    ("optimize-k-max-unresolved", ["optimize", "--k-max", "12"], "needs N >= 23"),
    ("optimize-k-max-one", ["optimize", "--k-max", "1"], "k_max must be >= 2"),
    ("optimize-m-max-aliased", ["optimize", "--m-max", "3", "--intervals", "12"],
     "m_max = 3 is not resolved in time at K = 12"),
    ("optimize-m-max-low-degree", ["optimize", "--m-max", "2", "--degree", "2"],
     "off by"),
    ("optimize-m-max-zero", ["optimize", "--m-max", "0"], "m_max"),
    ("optimize-verify-rtol-zero", ["optimize", "--verify-rtol", "0"], "verify_rtol"),
    ("unknown-command", ["teleport"], "teleport"),
    ("unknown-option", ["linear", "6", "--colour", "red"], "colour"),
    ("sweep-missing-spec", ["sweep", "missing.toml"], "missing.toml"),
    ("sweep-bad-n", ["sweep", "bad_n.toml", "--store", "st"], "N must be >= 4"),
    ("sweep-rtol-and-dt", ["sweep", "rtol_dt.toml", "--store", "st"], "not both"),
    ("sweep-jobs-zero", ["sweep", "good.toml", "--jobs", "0"], "jobs"),
    ("sweep-jobs-and-dask", ["sweep", "good.toml", "--jobs", "2", "--dask-local", "2"], ""),
    ("export-not-a-store", ["sweep", "export", "plain.txt", "--format", "csv"], "plain.txt"),
    ("export-format", ["sweep", "export", "st", "--format", "xml"], "format"),
    ("problem-file-bad-toml", ["linear", "bad.toml"], "bad.toml"),
    ("problem-file-dunder", ["linear", "dunder.toml"], "__import__"),
]


@pytest.fixture
def workdir(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "adir.npz").mkdir()
    (tmp_path / "plain.txt").write_text("not a store")
    (tmp_path / "bad_n.toml").write_text('command = "simulate"\n[fixed]\ncase = "6"\n'
                                         '[axes]\nn = [3, 25]\n')
    (tmp_path / "rtol_dt.toml").write_text('command = "simulate"\n[fixed]\ncase = "6"\n'
                                           'rtol = 1e-6\ndt = 1e-3\n')
    (tmp_path / "good.toml").write_text('command = "linear"\n[axes]\ncase = ["6"]\n')
    (tmp_path / "bad.toml").write_text("[forcing\nkappa0 = 1\n")
    (tmp_path / "dunder.toml").write_text('[forcing]\nkappa0 = "__import__(\'os\')"\n')
    return tmp_path


def _listing(root):
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


@pytest.mark.parametrize("argv, fragment", [c[1:] for c in CLI_CASES],
                         ids=[c[0] for c in CLI_CASES])
def test_cli_bad_input_is_one_line_exit_2_nothing_written(workdir, capsys, argv, fragment):
    before = _listing(workdir)
    rc = main(argv)
    out, err = capsys.readouterr()
    assert rc == 2, (out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("rftbench: error: "), err
    assert fragment.lower() in lines[0].lower(), lines[0]
    assert "Traceback" not in err and out == ""
    assert _listing(workdir) == before


def _penalty():
    from rftbench.formulations import get_formulation

    return get_formulation("penalty")


API_CASES = [
    ("simulate-n-bool", lambda: rftbench.simulate("6", n=True)),
    ("simulate-rtol-and-dt", lambda: rftbench.simulate("6", n=8, rtol=1e-6, dt=1e-3)),
    ("simulate-huge", lambda: rftbench.simulate("6", n=100000, t_end=1e-3)),
    ("simulate-dt-tiny", lambda: rftbench.simulate("6", n=8, dt=1e-9, t_end=1.0)),
    ("simulate-method-type", lambda: rftbench.simulate("6", method=42)),
    ("linear-k-max-huge", lambda: rftbench.linear_theory("6", k_max=10**6)),
    ("periodic-scheme", lambda: rftbench.periodic_orbit("6", scheme="euler")),
    ("periodic-huge", lambda: rftbench.periodic_orbit("6", n=128, intervals=128)),
    ("optimize-huge", lambda: rftbench.optimal_forcing(n=96, intervals=96)),
    ("optimize-m-max-float", lambda: rftbench.optimal_forcing(m_max=1.5)),
    ("optimize-m-max-zero", lambda: rftbench.optimal_forcing(m_max=0)),
    ("optimize-m-max-aliased", lambda: rftbench.optimal_forcing(m_max=2, intervals=8)),
    ("problem-gamma", lambda: rftbench.Problem.from_case("6").with_parameters(gamma=-2)),
    ("penalty-with-beta-zero", lambda: _penalty().with_beta(0.0)),
    ("penalty-with-beta-nan", lambda: _penalty().with_beta(float("nan"))),
]


@pytest.mark.parametrize("call", [c[1] for c in API_CASES], ids=[c[0] for c in API_CASES])
def test_api_bad_input_raises_one_line_input_error(call):
    with pytest.raises(InputError) as info:
        call()
    assert len(str(info.value).strip().splitlines()) == 1


def test_allow_large_lifts_the_guard():
    """The guard refuses by estimate, not by trying: with ``allow_large`` the same estimate
    is not an error (a cheap run above the sample limit only because of the limit itself)."""
    from rftbench.api import _check_cost

    with pytest.raises(InputError, match="allow_large"):
        _check_cost(8, 1.0, 1e-9, 101, False)
    assert _check_cost(8, 1.0, 1e-9, 101, True)["estimated_steps"] == 10**9


def test_strict_exits_1_on_a_solver_failure(capsys):
    argv = ["simulate", "6", "--n", "8", "--t-end", "0.2", "--amplitude", "1e6"]
    assert main(argv) == 0                                   # a failure is data
    out, err = capsys.readouterr()
    assert "failed" in out and "IDAS failed at t =" in " ".join(out.split()) and err == ""
    assert main(argv + ["--strict"]) == 1
    capsys.readouterr()
    assert main(["simulate", "6", "--n", "8", "--t-end", "0.2", "--strict"]) == 0


def test_an_internal_error_is_not_bad_input(capsys, monkeypatch):
    import rftbench.commands.linear as lin

    def boom(*a, **k):
        raise ValueError("an internal bug")
    monkeypatch.setattr(lin, "linear_theory", boom)
    assert main(["linear", "6"]) == 1
    err = capsys.readouterr().err
    assert err.strip().splitlines() == [
        "rftbench: internal error: ValueError: an internal bug (a bug; rerun with --debug "
        "for the traceback)"]
    with pytest.raises(ValueError, match="an internal bug"):
        main(["linear", "6", "--debug"])


def _run(args, **kw):
    return subprocess.run([sys.executable, "-m", "rftbench", *args], capture_output=True,
                          text=True, env=ENV, timeout=120, **kw)


def test_unwritable_existing_file_is_refused_before_the_run(tmp_path):
    r = _run(["simulate", "6", "--n", "8", "--t-end", "0.2", "--save", "/proc/version.npz"])
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    target = Path("/proc/version")
    if target.exists():   # an existing file that even root cannot write
        from rftbench._util import check_writable

        with pytest.raises(InputError, match="cannot write"):
            check_writable(target)


def test_broken_pipe_is_quiet():
    for cmd in ("rftbench methods --json | head -c 10",
                "rftbench cases | head -1"):
        r = subprocess.run(f"{sys.executable} -m {cmd}", shell=True, capture_output=True,
                           text=True, env=ENV, timeout=120)
        assert r.stderr == "", r.stderr
        assert r.stdout


def test_size_guard_in_a_real_process_is_fast_and_one_line():
    import time

    t0 = time.monotonic()
    r = _run(["simulate", "6", "--n", "100000", "--t-end", "0.001"])
    assert r.returncode == 2 and "GiB of memory" in r.stderr and "--allow-large" in r.stderr
    assert r.stderr.count("\n") == 1
    assert time.monotonic() - t0 < 60          # refused before building (85 s and 6 GB before)


def test_collocation_size_estimate_refuses_by_estimate_and_allow_large_lifts_it():
    """The collocation guard (periodic_orbit, optimal_forcing) estimates before building:
    unknowns K (n_x + d (n_x + n_z)) as the built system has (28 992 at N = K = 64, d = 3), and
    the memory model, which lies 0-27 % above the measured peaks (api.COLLOC_*); the limit is
    the documented 2 GiB; ``allow_large`` returns the same estimate instead of refusing."""
    from rftbench.api import MAX_MEMORY_BYTES, collocation_cost

    e = collocation_cost(64, 64, 3)
    assert e["n_unknowns"] == 28992
    assert 847e6 <= e["estimated_memory_bytes"] <= 1.3 * 847e6     # measured peak 847 MB
    assert collocation_cost(32, 32, 3, solver="ipopt")["estimated_memory_bytes"] >= 235e6
    assert collocation_cost(48, 32, 3, optimize=True)["estimated_memory_bytes"] >= 725e6
    with pytest.raises(InputError, match=r"GiB of memory for N = 96, K = 96, d = 3 \(64992 "):
        collocation_cost(96, 96, 3)
    big = collocation_cost(96, 96, 3, allow_large=True)
    assert big["estimated_memory_bytes"] > MAX_MEMORY_BYTES


@pytest.mark.parametrize("argv", [["periodic", "6", "--n", "16", "--intervals", "4"],
                                  ["optimize", "--n", "16", "--intervals", "4", "--k-max", "2",
                                   "--max-iter", "1", "--no-verify"]], ids=["periodic", "optimize"])
def test_allow_large_flag_reaches_the_collocation_guard(argv):
    """The CLI's ``--allow-large`` is wired to the guard of both commands: with the limit
    lowered below a small run's estimate (a real process, ``api.MAX_MEMORY_BYTES = 1e6``) the
    run is refused (exit 2, one line), with ``--allow-large`` it runs (exit 0; a tiny grid, one
    iteration for optimize)."""
    code = ("import sys, rftbench.api as a; a.MAX_MEMORY_BYTES = 1e6; "
            "from rftbench.cli import main; sys.exit(main(sys.argv[1:]))")
    r = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True,
                       env=ENV, timeout=120)
    err = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(err) == 1, r.stderr
    assert "GiB of memory" in err[0] and "--allow-large" in err[0]
    r = subprocess.run([sys.executable, "-c", code, *argv, "--allow-large"], capture_output=True,
                       text=True, env=ENV, timeout=120)
    assert r.returncode == 0, r.stderr


def test_collocation_size_guard_in_a_real_process_is_fast_and_one_line():
    """Real subprocesses: N = K = 96 (periodic, ~3 GiB) and N = 64, K = 80 (optimize, exact
    Hessian, ~2.5 GiB) are refused at once, before any symbolic build."""
    import time

    for argv in (["periodic", "6", "--n", "96", "--intervals", "96"],
                 ["optimize", "--n", "64", "--intervals", "80"]):
        t0 = time.monotonic()
        r = _run(argv)
        assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
        assert "GiB of memory" in r.stderr and "--allow-large" in r.stderr
        assert "Traceback" not in r.stderr and r.stdout == ""
        assert time.monotonic() - t0 < 60
