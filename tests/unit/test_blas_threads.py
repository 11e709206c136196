"""BLAS threads inside rftbench's calls (:mod:`rftbench._blas`): one by default, the user's
choice kept, ``RFTBENCH_BLAS_THREADS`` validated (one-line error, CLI exit 2)."""
from __future__ import annotations

import os

import numpy as np
import pytest
import threadpoolctl

from rftbench import _blas, api, cli
from rftbench._util import InputError
from rftbench.sweep import executors


def _threads() -> dict:
    """file name -> num_threads of every BLAS threadpoolctl (with CasADi's) sees."""
    return {os.path.basename(i["filepath"]): i["num_threads"] for i in _blas._blas_controller().info()
            if i["user_api"] == "blas"}


@pytest.fixture
def two_threads(monkeypatch):
    """Every loaded BLAS at 2 threads around the test (whatever the machine's default)."""
    monkeypatch.delenv(_blas.BLAS_THREADS_VAR, raising=False)
    with _blas._blas_controller().limit(limits=2, user_api="blas"):
        assert set(_threads().values()) == {2}
        yield


def test_limited_blas_runs_one_thread_and_restores(two_threads):
    with _blas.limited_blas():
        assert set(_threads().values()) == {1}
        with _blas.limited_blas():                      # re-entrant
            assert set(_threads().values()) == {1}
        assert set(_threads().values()) == {1}
    assert set(_threads().values()) == {2}


@pytest.fixture
def loaded():
    """Load every BLAS a periodic orbit uses (CasADi's loads with its first solve)."""
    api.periodic_orbit("6", n=8, intervals=4)


def test_api_calls_run_one_blas_thread_including_casadis(loaded, two_threads, monkeypatch):
    """Inside ``periodic_orbit`` (spy on the linear theory's dense solve) every BLAS runs one
    thread, and outside the call the user's two are back."""
    seen = []
    solve = np.linalg.solve

    def spy(*a, **k):
        seen.append(_threads())
        return solve(*a, **k)

    monkeypatch.setattr(np.linalg, "solve", spy)
    r = api.periodic_orbit("6", n=8, intervals=4)
    assert r.success and seen
    assert all(set(t.values()) == {1} for t in seen)
    assert set(_threads().values()) == {2}


def test_zero_leaves_the_libraries_alone(two_threads, monkeypatch):
    monkeypatch.setenv(_blas.BLAS_THREADS_VAR, "0")
    assert _blas.blas_threads() is None
    with _blas.limited_blas():
        assert set(_threads().values()) == {2}


@pytest.mark.parametrize("raw", ["x", "-1", "1.5", ""])
def test_bad_values_are_one_line_errors(monkeypatch, raw, capsys):
    monkeypatch.setenv(_blas.BLAS_THREADS_VAR, raw)
    with pytest.raises(InputError, match=r"^RFTBENCH_BLAS_THREADS must be an integer >= 0, got "):
        _blas.blas_threads()
    assert cli.main(["cases"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"rftbench: error: RFTBENCH_BLAS_THREADS must be an integer >= 0, got {raw.strip()!r}"]


def test_the_command_line_pins_every_command_where_unset(monkeypatch):
    assert executors.THREAD_VARS == _blas.BLAS_ENV_VARS
    for var in _blas.BLAS_ENV_VARS:
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setenv("OMP_NUM_THREADS", "3")          # the user's choice is kept
    monkeypatch.setenv(_blas.BLAS_THREADS_VAR, "0")
    cli._pin_blas()
    assert "OPENBLAS_NUM_THREADS" not in os.environ
    monkeypatch.setenv(_blas.BLAS_THREADS_VAR, "2")
    cli._pin_blas()
    assert os.environ["OPENBLAS_NUM_THREADS"] == os.environ["MKL_NUM_THREADS"] == "2"
    assert os.environ["OMP_NUM_THREADS"] == "3"
    monkeypatch.setenv(_blas.BLAS_THREADS_VAR, "bad")   # left to the command (exit 2)
    monkeypatch.delenv("MKL_NUM_THREADS")
    cli._pin_blas()
    assert "MKL_NUM_THREADS" not in os.environ


def test_threadpoolctl_knows_casadis_openblas():
    """After an IPOPT solve CasADi's bundled OpenBLAS (MUMPS' BLAS) is among the controlled
    libraries (it is not among threadpoolctl's own names)."""
    import casadi as ca

    x = ca.SX.sym("x", 2)
    S = ca.nlpsol("s", "ipopt", {"x": x, "f": ca.dot(x, x), "g": x[0] + x[1]},
                  {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes"})
    S(x0=[1, 2], lbg=1, ubg=1)
    names = [os.path.basename(i["filepath"]) for i in _blas._blas_controller().info()]
    assert any(n.startswith("libcasadi-tp-openblas") for n in names), names
    assert threadpoolctl.__version__
