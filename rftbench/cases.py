r"""The paper's test cases as data: one registry.

Swimmers 1-9 (Sec. ``subsec:swim_num``): :math:`\kappa_0=F_1\cos\omega t+F_2\sin\omega t`,
:math:`\|F_1\|=\|F_2\|=1`, :math:`\gamma=1`, :math:`\omega=2\pi`, a straight fibre on the x-axis
from 0 to 1, 50 time units, Table ``tab:comparison`` window :math:`t\in[5,10]`.
Cases 8 and 9 are the two optima of the linear optimisation (``optimization2``) in its
well-posed norm-constrained variant (the printed problem, with W = 1, is infeasible; see
:mod:`rftbench.linear.optimize`).  In the convention A cos - B sin of the optimiser they are
F1 = A_1, F2 = -B_1; the two are one forcing shifted by a quarter period, so their periodic
states (and Table windows after the transient) coincide.

Appendix ``app:num`` tests: a relaxing semicircle with :math:`\kappa_0\equiv0` to
:math:`t=0.004`, and the travelling wave :math:`\kappa_0=\sin(2\pi(s-t))` from a straight fibre
to :math:`t=0.17` (and :math:`t=1`).
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from importlib.resources import files
from typing import Callable

from ._util import InputError
from .model import (Cos, Forcing, Params, Poly, Shape, Sin, eigen_combination, semicircle,
                    straight, travelling_wave, two_mode, zero_forcing)

__all__ = ["Case", "CASES", "get_case", "case_names", "optimum_coefficients"]

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class Case:
    """A named test case.

    Attributes
    ----------
    name : str
    description : str
    group : str
        ``non-swimmer``, ``bad swimmer``, ``good swimmer`` or ``appendix``.
    paper_ref : str
        Where the case is defined in the paper (labels).
    t_end : float
        End of the paper's time window.
    window : tuple or None
        Table ``tab:comparison`` averaging window ``(t1, t2)``, if any.
    """

    name: str
    description: str
    group: str
    paper_ref: str
    make_forcing: Callable[[], Forcing] = field(repr=False, compare=False)
    shape: Shape = field(default_factory=straight)
    t_end: float = 50.0
    window: tuple | None = (5.0, 10.0)
    params: Params = field(default_factory=Params)

    @property
    def forcing(self) -> Forcing:
        """The forcing (built on first use)."""
        return _forcing_cache(self.name, self.make_forcing)


_FORCINGS: dict[str, Forcing] = {}


def _forcing_cache(name, make):
    if name not in _FORCINGS:
        _FORCINGS[name] = make()
    return _FORCINGS[name]


def _tm(F1, F2, label):
    return lambda: two_mode(F1, F2, TWO_PI, normalize=True, label=label)


def _optimum(name: str):
    """Cases 8/9 from their shipped coefficients (``data/linear_optima_cases.json``; the test
    ``tests/unit/test_cases.py`` recomputes them with :mod:`rftbench.linear.optimize`):
    :math:`F_1=A_1`, :math:`F_2=-B_1`, normalised as in
    :func:`rftbench.linear.optimize.norm_constrained_optima`."""
    def make():
        c = optimum_coefficients(name)
        A1 = eigen_combination(c["a"], name=f"A_1 (case {name})")
        B1 = eigen_combination(c["b"], name=f"B_1 (case {name})")
        return two_mode(A1, -1.0 * B1, TWO_PI, normalize=True,
                        label=f"case {name}: F1 = A_1, F2 = -B_1 (norm-only optimum)")
    return make


def optimum_coefficients(name: str) -> dict:
    """``{"a": [...], "b": [...], "mean_speed": ..., "parity": ...}`` of case 8 or 9."""
    doc = json.loads(files("rftbench").joinpath("data/linear_optima_cases.json").read_text())
    return doc["cases"][name]


_C2, _S2 = Cos(TWO_PI), Sin(TWO_PI)
_CS = _C2 + _S2

CASES: dict[str, Case] = {}


def _add(case: Case) -> None:
    if case.name in CASES:
        raise InputError(f"duplicate case {case.name!r}")
    CASES[case.name] = case


_add(Case("1", "F1 = cos(4 pi s), F2 = cos(2 pi s) (both even)", "non-swimmer",
          "subsec:swim_num (1); fig:nonswimmers", _tm(Cos(2 * TWO_PI), _C2, "case 1")))
_add(Case("2", "F1 = sin(4 pi s), F2 = sin(2 pi s) (both odd)", "non-swimmer",
          "subsec:swim_num (2); fig:nonswimmers", _tm(Sin(2 * TWO_PI), _S2, "case 2")))
_add(Case("3", "F1 = F2 = cos(2 pi s) + sin(2 pi s)", "bad swimmer",
          "subsec:swim_num (3); fig:badswimmers", _tm(_CS, _CS, "case 3")))
_add(Case("4", "F1 = 0, F2 = cos(2 pi s) + sin(2 pi s)", "bad swimmer",
          "subsec:swim_num (4); fig:badswimmers", _tm(Poly((0.0,)), _CS, "case 4")))
_add(Case("5", "F1 = cos(2 pi s) + sin(2 pi s), F2 = -F1", "bad swimmer",
          "subsec:swim_num (5); fig:badswimmers", _tm(_CS, -1.0 * _CS, "case 5")))
_add(Case("6", "F1 = cos(2 pi s), F2 = sin(2 pi s)", "good swimmer",
          "subsec:swim_num (6); fig:goodswimmers; tab:comparison", _tm(_C2, _S2, "case 6")))
_add(Case("7", "F1 = s^2, F2 = (s - 1)^2", "good swimmer",
          "subsec:swim_num (7); fig:goodswimmers; tab:comparison",
          _tm(Poly((0.0, 0.0, 1.0)), Poly((1.0, -2.0, 1.0)), "case 7")))
_add(Case("8", "F1 = A_1, F2 = -B_1 (A_1 ~odd, B_1 ~even): optimum of optimization2, norm-constrained variant",
          "good swimmer", "subsec:swim_num (8); subfig:optimize2; tab:comparison", _optimum("8")))
_add(Case("9", "case 8 shifted by T/4 (A_1 ~even, B_1 ~odd): the other optimum of the same variant",
          "good swimmer", "subsec:swim_num (9); subfig:optimize3; tab:comparison", _optimum("9")))
_add(Case("semicircle", "passive relaxation of a semicircle, kappa0 = 0", "appendix",
          "app:num; fig:comparison1-2", lambda: zero_forcing(TWO_PI), shape=semicircle(),
          t_end=0.004, window=None))
_add(Case("wave", "travelling wave kappa0 = sin(2 pi (s - t)) from a straight fibre", "appendix",
          "app:num; fig:comparison3-4", lambda: travelling_wave(1.0, TWO_PI, TWO_PI),
          t_end=0.17, window=None))


def case_names() -> list[str]:
    return list(CASES)


def get_case(name) -> Case:
    """Look up a case by name; unknown names raise a one-line ``ValueError``."""
    key = str(name)
    if key not in CASES:
        raise InputError(f"unknown case {name!r}; known cases: {', '.join(CASES)}")
    return CASES[key]
