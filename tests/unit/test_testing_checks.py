"""Planted-data tests of the battery's decision rules (:mod:`rftbench.testing`): the verdicts
of :func:`~rftbench.testing._reversal_check` and :func:`~rftbench.testing._linear_limit_check`
on inputs whose right answer is known by construction, without running a solver.

Each rule is a conjunction; every test below holds one conjunct false and the others true, so
that turning an ``and`` into an ``or`` (or dropping a conjunct) flips a verdict."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from rftbench import testing as T


# --------------------------------------------------------------------------- reversal
class _Algebraic:
    """Stands in for a formulation class: the reversal check reads only these."""

    space_order = 2.0

    @classmethod
    def is_spectral(cls) -> bool:
        return False


class _Spectral(_Algebraic):
    space_order = math.inf

    @classmethod
    def is_spectral(cls) -> bool:
        return True


def _planted_reversal(monkeypatch, defect):
    r"""Replace the solver and the transform so that the reversed run at N deviates from the
    (identity-)mapped original by exactly ``defect(N)`` at one node: ``devs`` of the check are
    then the planted numbers."""
    original, reversed_ = object(), object()

    def solve(cls, n, params, forcing, shape, t_end, t_eval, **kw):
        X = np.zeros((3, 2))
        if forcing is reversed_:
            X[1, 0] = defect(n)
        return SimpleNamespace(X=X[None])

    monkeypatch.setattr(T, "_solve", solve)
    monkeypatch.setattr(T.dg, "transformed_problem",
                        lambda shape, forcing, name: (original, reversed_, lambda a: a))
    return SimpleNamespace(shape=original, forcing=original, params=None)


def _bases(disc):
    """N = 16 and N = 32 node positions whose N-vs-2N difference is ``disc``."""
    return {16: np.zeros((3, 2)), 32: np.concatenate([np.full((1, 2), disc), np.zeros((4, 2))])}


def _run(cls, c, dev, disc):
    return T._reversal_check(cls, c, {"rtol": 1e-10}, 1e-10, dev, 1.0, _bases(disc),
                             "reversal s -> 1-s", 0.05)


def test_reversal_exact_passes_without_solving(monkeypatch):
    """dev <= 100 tol max|X| is the exact branch: PASS with no solver call."""
    c = _planted_reversal(monkeypatch, lambda n: pytest.fail("no solve on the exact branch"))
    row = _run(_Algebraic, c, dev=5e-9, disc=1e-12)
    assert row.passed and "exact" in row.detail


@pytest.mark.parametrize("dev, order, passed", [
    (1e-4, 2.0, True),       # converging at the declared order, below the N-vs-2N difference
    (2e-3, 2.0, False),      # converging, but larger than |X_16 - X_32| = 1e-3
    (1e-4, 1.0, False),      # below the difference, but first order against the declared 2
    (2e-3, 1.0, False),      # neither
])
def test_reversal_defect_needs_both_convergence_and_the_bound(monkeypatch, dev, order, passed):
    r"""Not exact (dev > 1e-8): PASS only if the planted defects :math:`N^{-\rm order}` converge
    at the declared order 2 +- 0.15 **and** dev <= |X_16 - X_32| (planted 1e-3).  The second
    and third rows fail only through one conjunct each: ``conv or dev <= disc`` passes them."""
    c = _planted_reversal(monkeypatch, lambda n: 0.3 * float(n) ** -order)
    row = _run(_Algebraic, c, dev=dev, disc=1e-3)
    assert row.passed is passed, row.detail
    assert f"LS order {order:.3g}" in row.detail


@pytest.mark.parametrize("defect, dev, passed", [
    (lambda n: math.exp(-1.0 * n), 1e-4, True),        # geometric rate 1 >= 0.5
    (lambda n: math.exp(-1.0 * n), 2e-3, False),       # rate fine, above the bound
    (lambda n: math.exp(-0.2 * n), 1e-4, False),       # below the bound, rate 0.2 < 0.5
    (lambda n: [1e-4, 1e-6, 2e-6, 1e-9][(n - 8) // 4], 1e-4, False),   # not decreasing
], ids=["converging", "above-bound", "slow-rate", "not-decreasing"])
def test_reversal_defect_spectral_branch(monkeypatch, defect, dev, passed):
    """Spectral (N = 8, 12, 16, 20): geometric rate >= SPECTRAL_RATE, decreasing at every
    step, and dev <= the N-vs-2N difference (planted 1e-3)."""
    c = _planted_reversal(monkeypatch, defect)
    row = _run(_Spectral, c, dev=dev, disc=1e-3)
    assert row.passed is passed, row.detail


# --------------------------------------------------------------------------- linear limit
EPS = np.asarray(T.LINEAR_EPS)
#: the expansion measured for method_a at N = 16 (LS fit of a + C eps^2 + D eps^4)
A0, C0, D0 = -0.017935231, 7.7437e-4, -2.41e-5
U_LIN = -0.017628876          # <U>_lin of case 6; a - <U>_lin is the N = 16 space error


def _planted_R(a=A0, C=C0, D=D0, noise=0.0, seed=0):
    rng = np.random.default_rng(seed)
    return a + C * EPS ** 2 + D * EPS ** 4 + noise * rng.standard_normal(EPS.size)


def _ll(R, est=1.2e-4):
    return T._linear_limit_check(R, EPS, U_LIN, est, "planted")


def test_linear_limit_passes_on_the_planted_expansion():
    """a + C eps^2 + D eps^4 with the measured coefficients and an error estimate whose 3x
    covers a - <U>_lin = -3.1e-4 (plus 1e-4 |<U>_lin|): PASS; the value is the relative
    deviation of the Richardson limit a + 4 D eps_5^4 from <U>_lin."""
    row = _ll(_planted_R())
    assert row.passed, row.detail
    a_n = A0 - 4 * D0 * EPS[-1] ** 4          # two-point Richardson error of the eps^4 term
    assert row.value == pytest.approx((a_n - U_LIN) / abs(U_LIN), rel=1e-9)


def test_linear_limit_fails_a_wrong_extrapolation_hidden_by_the_error_estimate(monkeypatch):
    r"""The Richardson step :math:`(R_5-R_4)/3` is ~5e-7 while the tolerance of the comparison
    with :math:`\langle U\rangle_{\rm lin}` is ~4e-4 (the N = 16 space error), so a wrong step
    passes that comparison; the agreement with the least-squares intercept does not let it
    through.  The step's sign flipped, or divided by 4 instead of 3 (a fixed-step fraction of
    it), fails; the unmutated rule passes on the same data."""
    R = _planted_R()
    step = (R[-1] - R[-2]) / 3.0
    assert abs(step) < 1e-6 and 3 * 1.2e-4 > 100 * abs(step)
    for wrong in (R[-1] - step, R[-1] + 0.75 * step):
        a_fit = np.linalg.lstsq(np.stack([np.ones(5), EPS ** 2, EPS ** 4], 1), R,
                                rcond=None)[0][0]
        assert abs(wrong - U_LIN) <= 3 * 1.2e-4 + 1e-4 * abs(U_LIN)   # the old test's verdict
        assert abs(wrong - a_fit) > T.RICHARDSON_AGREE * abs(step)    # the new conjunct's
    assert _ll(R).passed


@pytest.mark.parametrize("R, why", [
    (_planted_R(C=0.0, D=1e-3), "exponent 4, not 2"),
    (_planted_R(noise=2e-7), "noise 2e-7 (0.4 x the step): Richardson off the LS intercept"),
    (_planted_R(a=U_LIN + 1e-3), "limit off <U>_lin by more than 3 est + 1e-4 |<U>_lin|"),
    (np.append(_planted_R()[:-1], _planted_R()[-1] + 1e-7), "last amplitude off the expansion"),
    (np.full(5, A0), "no eps-dependence: differences zero, exponent undefined"),
])
def test_linear_limit_fails_each_broken_conjunct(R, why):
    """Each row breaks one part of the rule (order, one sign, Richardson agreement, the limit
    itself) on otherwise planted-good data: FAIL."""
    assert not _ll(R).passed, why


def test_linear_limit_fails_when_only_the_estimate_is_too_small():
    """The planted expansion with an error estimate that does not cover the N = 16 space error
    a - <U>_lin = -3.1e-4: FAIL (the comparison with the linear theory is still a conjunct)."""
    assert not _ll(_planted_R(), est=1e-5).passed
