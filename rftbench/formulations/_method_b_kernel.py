r"""Compiled steps of ``method_b`` / ``method_b_bdf2`` (numba), bit for bit the numpy path's.

:func:`newton` is :meth:`MethodB._newton_iterations
<rftbench.formulations.method_b.MethodB._newton_iterations>` with its residual
(:meth:`~rftbench.formulations.method_b.MethodB._residual`) and banded Jacobian
(:meth:`~rftbench.formulations.method_b.MethodB._banded`) written as scalar loops, and the
same LAPACK routines (``dgbsv``, ``dgbtrs`` of SciPy's LAPACK, called through
:mod:`scipy.linalg.cython_lapack`); :func:`advance` is the step loop of
:meth:`MethodB._python_steps <rftbench.formulations.method_b.MethodB._python_steps>` around
it (frame, history, predictor, fallbacks), so that the steps between two output samples cost
one compiled call instead of ~80 numpy calls each.

Equal iterates, not merely close ones: every value is computed by the same IEEE operations
in the same order as the numpy expressions it replaces (the comments quote them), numba
compiles without ``fastmath`` (no reassociation, no fused multiply-add) and with numpy's
error model (division by zero gives inf/nan, as numpy does), and the factorisation is the
same LAPACK call on the same band array.  ``tests/unit/test_method_b_kernel.py`` checks
equality to the bit of the iterates, the counters and the failures of both paths.

The LAPACK symbols are registered with LLVM at import (:func:`llvmlite.binding.add_symbol`)
under names of their own and called as :class:`numba.types.ExternalFunction`, so the compiled
code refers to them by name and numba's on-disk cache (``cache=True``) stays valid across
processes.
"""
from __future__ import annotations

import contextlib
import ctypes
import functools
import math
import os
import tempfile

import llvmlite.binding as _llvm
import numba
import numpy as np
from numba import types
from scipy.linalg import cython_lapack

# the outcome codes of a step's Newton solve, shared with the numpy path
from .method_b import (CONVERGED, DIVERGED, GREW, MAX_ITERATIONS, NONFINITE_RESIDUAL,
                       NONFINITE_STEP, ROUNDOFF, SINGULAR)

__all__ = ["newton", "advance", "first_call", "ready"]


def _lapack_address(name: str) -> int:
    """Address of SciPy's LAPACK routine ``name`` (the PyCapsule of ``cython_lapack``)."""
    capsule = cython_lapack.__pyx_capi__[name]
    get_name = ctypes.pythonapi.PyCapsule_GetName
    get_name.restype, get_name.argtypes = ctypes.c_char_p, [ctypes.py_object]
    get_pointer = ctypes.pythonapi.PyCapsule_GetPointer
    get_pointer.restype = ctypes.c_void_p
    get_pointer.argtypes = [ctypes.py_object, ctypes.c_char_p]
    return get_pointer(capsule, get_name(capsule))


for _name in ("dgbsv", "dgbtrs"):
    _llvm.add_symbol(f"rftbench_{_name}", _lapack_address(_name))

_ip, _dp, _cp = types.CPointer(types.int32), types.CPointer(types.float64), types.CPointer(types.int8)
#: dgbsv(n, kl, ku, nrhs, ab, ldab, ipiv, b, ldb, info)
_dgbsv = types.ExternalFunction("rftbench_dgbsv",
                                types.void(_ip, _ip, _ip, _ip, _dp, _ip, _ip, _dp, _ip, _ip))
#: dgbtrs(trans, n, kl, ku, nrhs, ab, ldab, ipiv, b, ldb, info)
_dgbtrs = types.ExternalFunction("rftbench_dgbtrs",
                                 types.void(_cp, _ip, _ip, _ip, _ip, _dp, _ip, _ip, _dp, _ip, _ip))

_jit = numba.njit(cache=True, error_model="numpy")

#: entry points already called in this process (their compiled code is loaded)
_LOADED: set = set()


@functools.lru_cache(maxsize=None)
def _source_digest() -> str:
    """Digest of this file (its contents, path and modification time, which numba's cache is
    keyed on), numba's version and Python's; read once per process (:func:`ready` is asked at
    every ``method_b`` run)."""
    import hashlib
    import sys

    path = os.path.abspath(__file__)
    with open(path, "rb") as f:
        digest = hashlib.sha256(f.read() + f"{path}{os.stat(path).st_mtime_ns}{numba.__version__}"
                                f"{sys.version}".encode())
    return digest.hexdigest()[:16]


def _marker(name: str) -> str:
    """The file that says the entry point ``name`` of this kernel's source was compiled on
    this machine by this user (numba's cache then holds it): in the temporary folder, named by
    :func:`_source_digest`."""
    uid = getattr(os, "getuid", lambda: 0)()
    return os.path.join(tempfile.gettempdir(), f"rftbench-numba-{uid}-{_source_digest()}-{name}.ready")


def ready(name: str = "advance") -> bool:
    """Whether calling ``name`` costs no compilation: loaded in this process, or compiled on
    this machine before (:func:`first_call` leaves a marker; a marker whose numba cache was
    deleted since only costs that compilation again, never a different result)."""
    return name in _LOADED or os.path.exists(_marker(name))


@contextlib.contextmanager
def first_call(name: str):
    """Hold an inter-process file lock around this process's first call of the entry point
    ``name``: its compilation (~15 s, once per installed source; later processes load numba's
    on-disk cache in ~0.5 s) is then done by one process while the others wait for the cache,
    instead of by each of a report's workers at once.  No lock where ``fcntl`` is missing."""
    if name in _LOADED:
        yield
        return
    try:
        import fcntl
    except ImportError:                    # not POSIX: concurrent first calls compile twice
        fcntl = None
    uid = getattr(os, "getuid", lambda: 0)()
    with open(os.path.join(tempfile.gettempdir(), f"rftbench-numba-{uid}.lock"), "a") as lock:
        if fcntl is not None:
            fcntl.flock(lock, fcntl.LOCK_EX)
        yield
        _LOADED.add(name)
        with contextlib.suppress(OSError):      # only a hint for the next process (ready)
            open(_marker(name), "a").close()


@_jit
def _copy(dst, src):
    """``dst[:] = src`` for 1-D arrays (a loop: numba's slice assignment costs compile time)."""
    for i in range(src.size):
        dst[i] = src[i]


@_jit
def _copy2(dst, src):
    """``dst[:] = src`` for 2-D arrays."""
    for i in range(src.shape[0]):
        for j in range(src.shape[1]):
            dst[i, j] = src[i, j]


@_jit
def _residual(z, N, h, h2, k0en, eti, get, hist_i, c, bend, r):
    """:meth:`MethodB._residual` into ``r`` (same operations; returns whether it is finite)."""
    # Q_i = ((X_{i+1} - 2 X_i) + X_{i-1}) / h^2 - k0en_i  (Q_0 = Q_N = 0); node N is z[3N:]
    Q = np.zeros((N + 1, 2))
    for i in range(1, N):
        for a in range(2):
            xn = z[3 * (i + 1) + a]
            Q[i, a] = ((xn - z[3 * i + a] * 2.0) + z[3 * (i - 1) + a]) / h2 - k0en[i - 1, a]
    F = np.empty((N, 2))
    Ft = np.empty((N, 2))
    for j in range(N):
        for a in range(2):
            d = z[3 * (j + 1) + a] - z[3 * j + a]                    # D = X[1:] - X[:-1]
            F[j, a] = (Q[j + 1, a] - Q[j, a]) / h                     # Fe
            Ft[j, a] = (d * z[3 * j + 2]) / h                         # D tau / h
        d0 = z[3 * j + 3] - z[3 * j]
        d1 = z[3 * j + 4] - z[3 * j + 1]
        r[3 * j + 2] = ((d0 * d0 + d1 * d1) / h2 - 1.0) * 0.5      # (|D|^2 / h^2 - 1) / 2
    for a in range(2):                       # end rows F_{1/2}, F_{N-1/2}: Fe - Ft (unbent)
        r[a] = F[0, a] - Ft[0, a]
        r[3 * N + a] = F[N - 1, a] - Ft[N - 1, a]
    for j in range(N):
        for a in range(2):
            if bend == 1.0:
                F[j, a] = F[j, a] - Ft[j, a]
            else:
                F[j, a] = F[j, a] * bend - Ft[j, a]
    for a in range(2):
        F[0, a] = 0.0
        F[N - 1, a] = 0.0
    for k in range(N - 1):                                          # node i = k + 1
        g0 = F[k + 1, 0] - F[k, 0]
        g1 = F[k + 1, 1] - F[k, 1]
        s = eti[k, 0] * g0 + eti[k, 1] * g1                         # e . G
        i = k + 1
        # (X_i - hist_i) + ((G + gamma e (e . G)) c)
        r[3 * i] = (z[3 * i] - hist_i[k, 0]) + (g0 + get[k, 0] * s) * c
        r[3 * i + 1] = (z[3 * i + 1] - hist_i[k, 1]) + (g1 + get[k, 1] * s) * c
    for m in range(r.size):
        if not math.isfinite(r[m]):
            return False
    return True


@_jit
def _band(z, N, h, h2, eti, get, c, bend, fcoef, in_plus, in_minus, kv, ldab, ab):
    """:meth:`MethodB._banded` into the flat Fortran band buffer ``ab`` (``ab[col * ldab +
    kv + row - col]``, ``kv = kl + ku``; zero elsewhere), the values of
    :meth:`MethodB._jacobian_groups`."""
    for m in range(ab.size):
        ab[m] = 0.0
    D = np.empty((2, N))
    for j in range(N):
        D[0, j] = z[3 * j + 3] - z[3 * j]
        D[1, j] = z[3 * j + 4] - z[3 * j + 1]
    # M_i = I + gamma e e^T: M[a, b] = get_a e_b (+ 1 on the diagonal)
    M = np.empty((2, 2, N - 1))
    for k in range(N - 1):
        for a in range(2):
            for b in range(2):
                M[a, b, k] = get[k, a] * eti[k, b]
        M[0, 0, k] += 1.0
        M[1, 1, k] += 1.0
    ih, mih = 1.0 / h, -1.0 / h
    sig = np.empty((4, N))
    sigv = np.empty((4, N))
    for j in range(N):
        t = z[3 * j + 2]
        for q in range(4):
            sig[q, j] = fcoef[q, j]
            sigv[q, j] = fcoef[q, j] if bend == 1.0 else bend * fcoef[q, j]
        sig[1, j] += t * ih
        sig[2, j] += t * mih
        sigv[1, j] += t * ih
        sigv[2, j] += t * mih
    mc = -c
    # group 1: velocity rows of node i = k + 1 against X_{i+o}, o = q - 2
    for k in range(N - 1):
        i = k + 1
        for q in range(5):
            node = i + q - 2
            if node < 0 or node > N:
                continue
            P = 0.0 if q == 0 else (c * sigv[q - 1, k + 1]) * in_plus[k]
            Mn = 0.0 if q == 4 else (mc * sigv[q, k]) * in_minus[k]
            for a in range(2):
                for b in range(2):
                    eye = 1.0 if (q == 2 and a == b) else 0.0
                    col = 3 * node + b
                    ab[col * ldab + kv + 3 * i + a - col] = (eye + P * M[a, b, k]) + Mn * M[a, b, k]
    # group 2: tension columns tau_{i+1/2} (3i+2) and tau_{i-1/2} (3(i-1)+2)
    sp, sm = mc / h, c / h
    for k in range(N - 1):
        i = k + 1
        for a in range(2):
            col = 3 * i + 2
            v = (sp * (M[a, 0, k] * D[0, k + 1] + M[a, 1, k] * D[1, k + 1])) * in_plus[k]
            ab[col * ldab + kv + 3 * i + a - col] = v
            col = 3 * (i - 1) + 2
            v = (sm * (M[a, 0, k] * D[0, k] + M[a, 1, k] * D[1, k])) * in_minus[k]
            ab[col * ldab + kv + 3 * i + a - col] = v
    # group 3: end rows F_{1/2} (rows 0, 1; j = 0) and F_{N-1/2} (rows 3N, 3N+1; j = N-1)
    for e in range(2):
        j = 0 if e == 0 else N - 1
        r0 = 0 if e == 0 else 3 * N
        for d in range(2):
            row = r0 + d
            for q in range(4):
                node = j + q - 1
                if node < 0 or node > N:
                    continue
                col = 3 * node + d
                ab[col * ldab + kv + row - col] = sig[q, j]
            col = 3 * j + 2
            ab[col * ldab + kv + row - col] = -D[d, j] / h
    # group 4: constraint rows 3j+2 against X_j (-D_j/h^2) and X_{j+1} (+D_j/h^2)
    for j in range(N):
        row = 3 * j + 2
        for d in range(2):
            col = 3 * j + d
            ab[col * ldab + kv + row - col] = -D[d, j] / h2
            col = 3 * (j + 1) + d
            ab[col * ldab + kv + row - col] = D[d, j] / h2


@_jit
def _scaled_steps(dz, z, N):
    """(X step, relative tension step) of :meth:`MethodB._newton_iterations`."""
    ex = 0.0
    et = 0.0
    tmax = 0.0
    for j in range(N):
        ex = max(ex, abs(dz[3 * j]))
        ex = max(ex, abs(dz[3 * j + 1]))
        et = max(et, abs(dz[3 * j + 2]))
        tmax = max(tmax, abs(z[3 * j + 2]))
    ex = max(ex, abs(dz[3 * N]))
    ex = max(ex, abs(dz[3 * N + 1]))
    return ex, et / max(1.0, tmax)


@_jit
def _frame(Xs, k0, gamma):
    r""":meth:`MethodB._context`'s frame terms of the lagged state ``Xs``: the tangent
    :math:`\mathbf e^*_{{\rm t},i}` (``eti``), :math:`\kappa_{0,i}\mathbf e^*_{{\rm n},i}`
    (``k0en``) and :math:`\gamma\mathbf e^*_{{\rm t},i}` (``get``), i = 1..N-1."""
    n1 = Xs.shape[0] - 2
    eti = np.empty((n1, 2))
    k0en = np.empty((n1, 2))
    get = np.empty((n1, 2))
    for k in range(n1):
        d0 = Xs[k + 2, 0] - Xs[k, 0]                            # d = X[2:] - X[:-2]
        d1 = Xs[k + 2, 1] - Xs[k, 1]
        nrm = math.sqrt(d0 * d0 + d1 * d1)
        e0, e1 = d0 / nrm, d1 / nrm
        eti[k, 0], eti[k, 1] = e0, e1
        k0en[k, 0], k0en[k, 1] = k0[k + 1] * -e1, k0[k + 1] * e0    # en = R(pi/2) et
        get[k, 0], get[k, 1] = gamma * e0, gamma * e1
    return eti, k0en, get


@_jit
def newton(z, N, h, h2, Xs, k0, gamma, hist, c, bend, fcoef, in_plus, in_minus, kl, ku,
           tol, tol_t, band_factor, max_newton, reuse, counts):
    r"""The Newton iterations of one step from ``z`` (overwritten by the result), with the
    frame of the lagged state ``Xs`` (:func:`_frame`), :math:`\kappa_0` at the nodes ``k0``
    and the history ``hist`` (N+1, 2) of :meth:`MethodB._context`.

    Returns ``(code, iteration, value)`` (the codes of :mod:`~rftbench.formulations.method_b`):
    ``CONVERGED`` or ``ROUNDOFF`` (``z`` the
    solution, resp. the best iterate of a stalled solve within ``band_factor`` of the
    tolerances), else a failure code with the iteration and the value its message quotes
    (the gbsv info, ``|dX|``, or the last scaled step).  ``counts`` (int64) accumulates
    ``[residuals, newton iterations, Jacobians, factorisations]``.
    """
    eti, k0en, get = _frame(Xs, k0, gamma)
    hist_i = hist[1:N]
    size_ = z.size
    kv = kl + ku
    ldab = 2 * kl + ku + 1
    ab = np.empty(ldab * size_)
    r = np.empty(size_)
    piv = np.zeros(size_, np.int32)
    # LAPACK's scalar arguments: n, kl, ku, nrhs, ldab, ldb, info
    iw = np.empty(7, np.int32)
    iw[0], iw[1], iw[2], iw[3], iw[4], iw[5], iw[6] = size_, kl, ku, 1, ldab, size_, 0
    trans = np.empty(1, np.int8)
    trans[0] = 78                                                   # "N"
    have_lu = False
    prev = np.inf
    growth = 0
    best_ex, best_et = np.inf, np.inf
    best_z = np.empty(size_)
    have_best = False
    size = np.inf
    for it in range(1, max_newton + 1):
        counts[0] += 1
        if not _residual(z, N, h, h2, k0en, eti, get, hist_i, c, bend, r):
            return NONFINITE_RESIDUAL, it, 0.0
        counts[1] += 1
        for m in range(size_):
            r[m] = -r[m]
        if not have_lu:
            _band(z, N, h, h2, eti, get, c, bend, fcoef, in_plus, in_minus, kv, ldab, ab)
            counts[2] += 1
            counts[3] += 1
            _dgbsv(iw[0:].ctypes, iw[1:].ctypes, iw[2:].ctypes, iw[3:].ctypes, ab.ctypes,
                   iw[4:].ctypes, piv.ctypes, r.ctypes, iw[5:].ctypes, iw[6:].ctypes)
            if reuse and iw[6] == 0:
                have_lu = True
        else:
            _dgbtrs(trans.ctypes, iw[0:].ctypes, iw[1:].ctypes, iw[2:].ctypes, iw[3:].ctypes,
                    ab.ctypes, iw[4:].ctypes, piv.ctypes, r.ctypes, iw[5:].ctypes, iw[6:].ctypes)
        if iw[6] != 0:
            return SINGULAR, it, float(iw[6])
        for m in range(size_):
            if not math.isfinite(r[m]):
                return NONFINITE_STEP, it, 0.0
        for m in range(size_):
            z[m] += r[m]
        ex, et = _scaled_steps(r, z, N)
        size = max(ex, et)
        if ex > 10.0:
            return DIVERGED, it, ex
        if ex <= tol and et <= tol_t:
            return CONVERGED, it, 0.0
        if size < max(best_ex, best_et):
            best_ex, best_et = ex, et
            _copy(best_z, z)
            have_best = True
        growth = growth + 1 if size > prev else 0
        if growth >= 4:
            break
        prev = size
    if have_best and best_ex <= band_factor * tol and best_et <= band_factor * tol_t:
        _copy(z, best_z)
        return ROUNDOFF, it, size
    return (GREW if growth >= 4 else MAX_ITERATIONS), it, size


@_jit
def _attempt(z0, N, h, h2, Xs, k0, gamma, hist, c, fcoef, in_plus, in_minus, kl, ku, tol,
             tol_t, band_factor, max_newton, simplified, counts, z):
    """:meth:`MethodB._newton_from`: simplified Newton (if ``simplified``) from ``z0``, redone
    by exact Newton if it fails (``counts[6]``: simplified fallbacks); the solution in ``z``.
    Returns the outcome of the last solve.  (One call site of :func:`newton`: LLVM inlines
    it, and each further call site costs compile time.)"""
    code, it, value = CONVERGED, 0, 0.0
    for reuse in ((True, False) if simplified else (False, False)):
        _copy(z, z0)
        code, it, value = newton(z, N, h, h2, Xs, k0, gamma, hist, c, 1.0, fcoef, in_plus,
                                 in_minus, kl, ku, tol, tol_t, band_factor, max_newton, reuse,
                                 counts)
        if code <= ROUNDOFF or not reuse:
            break
        counts[6] += 1
    return code, it, value


@_jit
def _max_abs_diff(a, b):
    m = 0.0
    for i in range(a.size):
        m = max(m, abs(a[i] - b[i]))
    return m


@_jit
def advance(Zh, iv, cf, X, Xm1, theta, K0, t0, dte, bdf, N, h, h2, gamma, fcoef, in_plus,
            in_minus, kl, ku, tol, tol_t, band_factor, max_newton, simplified, counts, fail):
    r"""Steps ``iv[4] .. iv[4] + K0.shape[0] - 1`` of :meth:`MethodB._solve_impl`'s loop
    (:math:`\kappa_0` at the nodes of each step in the rows of ``K0``): the lagged frame and
    history (backward Euler, or BDF2 once ``X^{n-2}`` exists), Newton's first guess
    (:meth:`MethodB._predict`, with the history ring ``Zh``), the solve with its fallbacks
    (:meth:`MethodB._newton`), the closer guess for the next step, the segment angle; the same
    operations as the numpy loop, so the same values to the bit.

    In/out: ``Zh`` (predictor + 1, 3N+2) the last solved states, ``iv`` = [newest row, rows
    held, use the high-order guess, X^{n-2} exists, first step], ``X`` / ``Xm1`` the last two
    positions, ``theta`` = [angle at the step before, at the last step], ``counts`` =
    [residuals, Newton iterations, Jacobians, factorisations, round-off accepts, steps,
    simplified fallbacks, predictor fallbacks, linear guesses].  Returns the number of steps
    done; a step whose solve fails ends the call, with ``fail`` = [code, iteration, value].
    """
    L = Zh.shape[0]
    P = L - 1
    size_ = Zh.shape[1]
    high = np.empty(size_)
    linear = np.empty(size_)
    z = np.empty(size_)
    Xs = np.empty((N + 1, 2))
    hist = np.empty((N + 1, 2))
    for b in range(K0.shape[0]):
        n = iv[4] + b
        t_new = t0 + n * dte
        head, count = iv[0], iv[1]
        if bdf == 2 and iv[3] == 1:
            for i in range(N + 1):
                for a in range(2):
                    Xs[i, a] = 2.0 * X[i, a] - Xm1[i, a]        # extrapolated frame
                    hist[i, a] = (4.0 * X[i, a] - Xm1[i, a]) / 3.0
            c = 2.0 * dte / (3.0 * h)
        else:
            _copy2(Xs, X)
            _copy2(hist, X)
            c = dte / h
        # Newton's first guess from the m = n - 1 solved steps (MethodB._predict)
        m = n - 1
        has_linear = False
        if m == 0:
            _copy(high, Zh[head])
        else:
            p = min(P, m - 1)
            z1 = Zh[head]
            z2 = Zh[(head - 1) % L]
            if p < 2:
                for i in range(size_):
                    high[i] = 2.0 * z1[i] - z2[i]
            else:
                for i in range(size_):
                    high[i] = cf[p, 0] * z1[i]
                for k in range(1, p + 1):
                    zk = Zh[(head - k) % L]
                    for i in range(size_):
                        high[i] += cf[p, k] * zk[i]
                for i in range(size_):
                    linear[i] = 2.0 * z1[i] - z2[i]
                has_linear = True
        # the high-order guess, then the linear one if that fails (MethodB._newton); or the
        # linear one alone where it was the closer one at the step before
        first_high = not has_linear or iv[2] == 1
        code, it, value = CONVERGED, 0, 0.0
        for attempt in range(2):
            guess = high if (first_high and attempt == 0) else linear
            code, it, value = _attempt(guess, N, h, h2, Xs, K0[b], gamma, hist, c, fcoef,
                                       in_plus, in_minus, kl, ku, tol, tol_t, band_factor,
                                       max_newton, simplified, counts, z)
            if code <= ROUNDOFF or not (first_high and has_linear) or attempt == 1:
                break
            counts[7] += 1
        if code <= ROUNDOFF and not first_high:
            counts[8] += 1
        if code == ROUNDOFF:
            counts[4] += 1
        elif code != CONVERGED:
            fail[0], fail[1], fail[2] = code, it, value
            return b
        if has_linear:
            iv[2] = 1 if _max_abs_diff(z, high) <= _max_abs_diff(z, linear) else 0
        head = (head + 1) % L
        _copy(Zh[head], z)
        iv[0], iv[1] = head, min(count + 1, L)
        counts[5] += 1
        _copy2(Xm1, X)
        for i in range(N):
            X[i, 0], X[i, 1] = z[3 * i], z[3 * i + 1]
        X[N, 0], X[N, 1] = z[3 * N], z[3 * N + 1]
        iv[3] = 1
        # the first segment's angle, unwrapped next to the last one (_unwrap_to, _seg_angle)
        a = math.atan2(X[1, 1] - X[0, 1], X[1, 0] - X[0, 0])
        theta[0] = theta[1]
        theta[1] = a + 2.0 * math.pi * np.rint((theta[1] - a) / (2.0 * math.pi))
    return K0.shape[0]
