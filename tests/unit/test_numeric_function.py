"""``rftbench._util.NumericFunction``: the same numbers as a plain CasADi call, for 2-D
(column-major) inputs, dense and sparse outputs; results never alias the buffers; concurrent
calls from threads give each caller its own result."""
from concurrent.futures import ThreadPoolExecutor

import casadi as ca
import numpy as np
import pytest

from rftbench._util import NumericFunction


def _f():
    X = ca.SX.sym("X", 3, 2)
    s = ca.SX.sym("s")
    dense = ca.vertcat(ca.sin(X[:, 0]) * s, X[0, 1] ** 2)           # (4, 1)
    sparse = ca.jacobian(ca.vertcat(X[0, 0] * X[1, 1], s * X[2, 0]), ca.vec(X))   # (2, 6) sparse
    mat = X.T @ X * s                                                # (2, 2) dense
    return ca.Function("f", [X, s], [dense, sparse, mat])


def test_same_numbers_as_casadi_for_matrix_inputs_and_each_output_kind():
    f = _f()
    nf = NumericFunction(f)
    X = np.arange(6.0).reshape(3, 2) / 7.0 + 0.1
    d, J, M = nf(X, 1.7)
    rd, rJ, rM = f(X, 1.7)
    assert d.shape == (4, 1) and np.array_equal(d, np.asarray(rd))
    assert J.shape == (2, 6) and J.nnz == rJ.nnz() and np.array_equal(J.toarray(), np.asarray(rJ))
    assert M.shape == (2, 2) and np.array_equal(M, np.asarray(rM))


def test_results_are_copies_and_inputs_must_be_dense():
    nf = NumericFunction(_f())
    X = np.ones((3, 2))
    d1 = nf(X, 1.0)[0]
    keep = d1.copy()
    nf(2 * X, 3.0)
    assert np.array_equal(d1, keep)
    x = ca.MX.sym("x", ca.Sparsity.diag(2))
    with pytest.raises(ValueError, match="input 0 is not dense"):
        NumericFunction(ca.Function("g", [x], [x * 2]))


def test_threads_get_their_own_results():
    f = _f()
    nf = NumericFunction(f)
    Xs = [np.full((3, 2), 0.01 * k) for k in range(64)]
    with ThreadPoolExecutor(4) as ex:
        got = list(ex.map(lambda X: nf(X, 2.0)[2], Xs))
    for X, M in zip(Xs, got):
        assert np.array_equal(M, np.asarray(f(X, 2.0)[2]))
