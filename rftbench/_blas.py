"""BLAS threads of rftbench's computations (ground layer; imports nothing heavy, so the
command line can pin the BLAS environment before numpy loads)."""
from __future__ import annotations

import contextlib
import os

#: Environment variable: BLAS threads inside rftbench's computations (:func:`blas_threads`).
BLAS_THREADS_VAR = "RFTBENCH_BLAS_THREADS"
#: The OpenBLAS/OpenMP variables the command line pins (where the user has not set them).
BLAS_ENV_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def blas_threads() -> int | None:
    r"""BLAS threads for rftbench's computations: ``RFTBENCH_BLAS_THREADS`` (default 1;
    ``0`` = leave the libraries' own setting, returned as ``None``).

    One thread by default: the dense solves of this package are small (the linear theory's
    :math:`(n+5)^2` BVP systems, the collocation's row equilibration, MUMPS' fronts), and a
    multi-threaded OpenBLAS spends its time waiting for a second core.  Measured on this
    2-core machine at load ~4: a 101 x 101 complex solve 94 ms with 2 threads against
    0.26 ms with one; the periodic orbit of case 6 at N = K = 16 0.236 -> 0.059 s CPU.
    """
    raw = os.environ.get(BLAS_THREADS_VAR, "1").strip()
    try:
        n = int(raw)
    except ValueError:
        n = -1
    if n < 0:
        from ._util import InputError

        raise InputError(f"{BLAS_THREADS_VAR} must be an integer >= 0, got {raw!r}")
    return n or None


def pin_blas_env() -> None:
    """Set :data:`BLAS_ENV_VARS` to :func:`blas_threads` where the user has not set them
    (the command line, before numpy loads; a BLAS loaded later, like CasADi's own OpenBLAS
    under MUMPS, reads them when it loads).  Nothing with ``RFTBENCH_BLAS_THREADS=0``."""
    n = blas_threads()
    if n is not None:
        for var in BLAS_ENV_VARS:
            os.environ.setdefault(var, str(n))


_CASADI_BLAS = {"registered": False}
_BLAS = {"depth": 0}


def _blas_controller():
    """A threadpoolctl controller of the libraries loaded now, CasADi's bundled OpenBLAS
    included (``libcasadi-tp-openblas``: MUMPS' BLAS under IPOPT, not among threadpoolctl's
    names; registered once).  Thread limits are process-wide, as BLAS' own settings are."""
    import threadpoolctl

    if not _CASADI_BLAS["registered"]:
        class _CasadiOpenBLAS(threadpoolctl.OpenBLASController):
            filename_prefixes = ("libcasadi-tp-openblas",)

        threadpoolctl.register(_CasadiOpenBLAS)
        _CASADI_BLAS["registered"] = True
    return threadpoolctl.ThreadpoolController()


@contextlib.contextmanager
def limited_blas():
    """Run the block with :func:`blas_threads` BLAS threads (threadpoolctl; restored after).
    Also usable as a decorator.  Re-entrant; a no-op with ``RFTBENCH_BLAS_THREADS=0``.  Inside
    the block ``RFTBENCH_BLAS_THREADS`` wins over the libraries' own variables
    (``OPENBLAS_NUM_THREADS`` ...).  The loaded libraries are looked up once per outermost
    block (~2 ms)."""
    n = blas_threads()
    outer = n is not None and not _BLAS["depth"]
    _BLAS["depth"] += 1
    try:
        with (_blas_controller().limit(limits=n, user_api="blas") if outer
              else contextlib.nullcontext()):
            yield
    finally:
        _BLAS["depth"] -= 1
