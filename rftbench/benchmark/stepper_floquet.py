r"""The leading Floquet exponent by a time-stepper: finite-difference period map, renormalised.

The second, independent route to ``floquet_exponent`` (the first is the variational equation
along the collocated orbit, :mod:`rftbench.collocation.floquet`).  It uses only a
time-stepper's public :meth:`~rftbench.formulations.base.Formulation.solve`, on a different
spatial discretisation (``method_a``: segment tangent angles, second order in space) and a
different time integrator (IDAS variable-order BDF), on the time-stepper's own periodic state.

Method (Benettin's renormalisation, with central differences).  Let :math:`\Phi_{t_0}^{\Delta}`
be the time-stepper's flow over :math:`\Delta=T/M` and :math:`x(t)` its periodic state
(reached from the problem's start after ``transient_periods`` periods minus :math:`\Delta`: the
transient decays like :math:`e^{-\lambda_1t}`, eq. ``per_conv``).  With a shape perturbation
:math:`\eta_m` (tangent angles; :math:`\|\eta_m\|=1` in the norm below) and step
:math:`\delta`,

.. math::

    d_m=\frac{\Phi^{\Delta}(x_m+\delta\eta_m)-\Phi^{\Delta}(x_m-\delta\eta_m)}{2\delta}
    =D\Phi^{\Delta}(x_m)\,\eta_m+O(\delta^2),\qquad
    g_m=\|d_m\|,\quad \eta_{m+1}=d_m/g_m,

and :math:`x_{m+1}=\tfrac12(\Phi^{\Delta}(x_m+\delta\eta_m)+\Phi^{\Delta}(x_m-\delta\eta_m))`
(:math:`O(\delta^2)` off the orbit, pulled back by the contraction).  The norm is the discrete
:math:`\ell^2` norm of the curvature differences :math:`N(\eta_{j+1}-\eta_j)`: it vanishes on
the rigid rotation (constant :math:`\eta`, multiplier 1), so only the shape is measured, like
the collocation route (which linearises only :math:`\bar\kappa`).  The first step
(:math:`m=0`, from :math:`t_1-\Delta`) only aligns :math:`\eta` with the leading Floquet
vector (the gap :math:`\lambda_2-\lambda_1\approx3300` makes one step of :math:`T/M` enough:
:math:`e^{-3300/M}`); the next :math:`M` steps cover one period :math:`[t_1,t_1+T]` and

.. math:: \mu_1=\frac1T\sum_{m=1}^{M}\log g_m ,

exact (up to :math:`O(\delta^2)` and the integration error) because the leading Floquet vector
is :math:`T`-periodic, so the norms telescope.  Errors: the integration error of the two
perturbed solves enters :math:`\log g_m` divided by :math:`\delta g_m`; with
:math:`g_m\approx e^{-\lambda_1T/M}` the defaults (:math:`M=128`, :math:`\delta=10^{-2}`) keep
:math:`\delta g_m\approx2\cdot10^{-4}`.  Measured (case 6, N = 32, rtol 1e-10 / 1e-9,
M = 128 / 256, delta = 1e-3 / 1e-2): spread 0.1 of about -505.0, so the route's own
estimate (Richardson in N plus the rtol check) is of that order — far looser than the
collocation route, and reported as such.

The restart from a perturbed state goes through a :class:`~rftbench.model.Shape` whose angle
profile is the piecewise-linear interpolant of the segment-midpoint angles (exact at the
midpoints, where ``method_a`` samples its initial angles).
"""
from __future__ import annotations

import math
import time

import numpy as np

from .._util import InputError
from ..formulations import get_formulation
from ..model import Profile, Shape

__all__ = ["stepper_floquet_exponent", "SUPPORTED"]

#: formulations whose state is the segment-midpoint tangent angle (the restart above)
SUPPORTED = ("method_a",)


class _MidpointAngles(Profile):
    """Piecewise-linear angle profile through given segment-midpoint values."""

    def __init__(self, n: int, values: np.ndarray):
        self._mid = (np.arange(n) + 0.5) / n
        self._vals = np.asarray(values, dtype=float)

    def _eval(self, s, deriv):
        if deriv:
            raise InputError("a midpoint-angle restart profile has no derivatives")
        return np.interp(s, self._mid, self._vals)

    def label(self):
        return f"midpoint angles (N = {self._vals.size})"


def _state(traj) -> tuple[np.ndarray, np.ndarray]:
    """Basepoint and unwrapped segment angles at the trajectory's last sample."""
    X = traj.X[-1]
    seg = np.diff(X, axis=0)
    return X[0].copy(), np.unwrap(np.arctan2(seg[:, 1], seg[:, 0]))


def stepper_floquet_exponent(problem, n: int, *, method: str = "method_a", rtol: float = 1e-10,
                             substeps: int = 128, delta: float = 1e-2,
                             transient_periods: int = 2) -> dict:
    r"""Leading Floquet exponent of ``problem``'s periodic state by ``method`` at ``n``
    segments (module docstring).

    Returns
    -------
    dict
        ``status`` (``"success"`` or ``"failed"`` with ``message``), ``floquet_exponent``,
        ``n``, ``rtol``, ``substeps``, ``delta``, ``log_growth`` (the :math:`M` values
        :math:`\log g_m`), ``solves``, ``wall_time``.
    """
    if method not in SUPPORTED:
        raise InputError(f"the time-stepper Floquet route needs a midpoint-angle formulation "
                         f"({', '.join(SUPPORTED)}), got {method!r}")
    start = time.perf_counter()
    T = problem.period
    step = T / substeps
    f = get_formulation(method)(n, problem.params, problem.forcing)
    t0 = transient_periods * T - step
    tr = f.solve(problem.shape, (0.0, t0), t_eval=[t0], rtol=rtol)
    out = {"n": n, "rtol": rtol, "substeps": substeps, "delta": delta, "method": method}

    def failed(msg):
        return out | {"status": "failed", "message": msg, "floquet_exponent": None,
                      "wall_time": time.perf_counter() - start}

    if tr.status != 0:
        return failed(f"transient: {tr.message}")
    X0, th = _state(tr)
    eta = np.cos(np.pi * (np.arange(n) + 0.5) / n)      # any shape direction: aligned in one step
    logs, solves = [], 1
    for m in range(substeps + 1):
        eta = eta / np.linalg.norm(n * np.diff(eta))
        ends = []
        for sign in (1.0, -1.0):
            r = f.solve(Shape(_MidpointAngles(n, th + sign * delta * eta), tuple(X0)),
                        (t0, t0 + step), t_eval=[t0 + step], rtol=rtol)
            solves += 1
            if r.status != 0:
                return failed(f"step {m} at t = {t0:.6g}: {r.message}")
            ends.append(_state(r))
        (Xp, tp), (Xm, tm) = ends
        eta = (tp - tm) / (2.0 * delta)
        if m > 0:
            logs.append(math.log(np.linalg.norm(n * np.diff(eta))))
        X0, th = 0.5 * (Xp + Xm), 0.5 * (tp + tm)
        t0 += step
    return out | {"status": "success", "floquet_exponent": float(sum(logs) / T),
                  "log_growth": logs, "solves": solves,
                  "wall_time": time.perf_counter() - start}
