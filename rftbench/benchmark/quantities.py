r"""Benchmark quantities: one stable name per number, and how to read it off a computation.

Names (exactly as ``rftbench reference list`` prints them; times and arclengths as decimals):

===============================  ==============================================================
``x0(t=T)``, ``y0(t=T)``         the head :math:`\mathbf X(0,T)` (lab frame, straight start on
                                 the x-axis from the origin unless the problem says otherwise)
``X(s=S,t=T)``, ``Y(s=S,t=T)``   the point :math:`\mathbf X(S,T)`
``kappa(s=S,t=T)``               the curvature :math:`\kappa(S,T)`
``end_to_end(t=T)``              :math:`|\mathbf X(1,T)-\mathbf X(0,T)|`
``int_kappa2(t=T)``              :math:`\int_0^1\kappa^2(s,T)\,ds` (:math:`=\|\kappa\|^2_{L^2}`,
                                 non-increasing for the passive filament, eq. ``Theta_energy``)
``x0(t=B)-x0(t=A)``              observed displacement of the head (Table ``tab:comparison``)
``int_U(t=A..B)``                :math:`\int_A^BU\,dt`, :math:`U` of eq. ``swim_speed1`` (the
                                 Table's "predicted" column)
``mean_speed_body``              periodic orbit: centroid displacement per period along the mean
                                 orientation, divided by :math:`T` (Thm. ``thm:periodic``)
``speed_magnitude``              periodic orbit: :math:`|\Delta\mathbf c|/T` per period
``displacement_per_period``      periodic orbit: :math:`|\Delta\mathbf c|`, the centroid's
                                 displacement over one period (frame-independent)
``mean_swim_speed1``             periodic orbit: :math:`\frac1T\int_0^TU\,dt`, :math:`U` of eq.
                                 ``swim_speed1``
``rotation_per_period``          periodic orbit: rotation :math:`\delta` of the body per period
``work_per_period``              periodic orbit: :math:`-\int_0^T\!\int_0^1\dot\kappa_0\kappa\,
                                 ds\,dt` (eq. ``work``)
``X(s=j/M,t=T)`` (``Y``, ``kappa``,
``kappa_orbit(s=j/M,phase=P)``)  a *field*: the quantity at the nodes :math:`s_j=j/M`,
                                 :math:`j=0..M`, as one array (stored in the problem's npz file,
                                 scored in the max norm; :mod:`rftbench.benchmark.score`)
``floquet_exponent``             leading Floquet exponent :math:`\mu_1=\log|\rho_1|/T` of the
                                 shape's period map (eq. ``per_conv``; :math:`-\lambda_1` for a
                                 passive filament)
``kappa_orbit(s=S,phase=P)``     periodic orbit: :math:`\kappa(S,t)` at :math:`t\equiv PT`
                                 (mod :math:`T`), :math:`0\le P<1`.  Phase convention: the
                                 periodic state's phase is the forcing's — :math:`t=0` is the
                                 instant where :math:`\kappa_0=F_1\cos\omega t+F_2\sin\omega t`
                                 equals :math:`F_1`; a time-stepper reads it at
                                 :math:`t=t_1+PT` with :math:`t_1` a whole number of periods
``linear.mean_speed``            linear theory :math:`\langle U\rangle` (eq. ``swim_speed2``)
``linear.work``                  linear theory :math:`W` (eq. ``work``)
``linear.optimal_mean_speed``    optimum of the norm-constrained linear problem (``optimization2``
                                 without the work constraint)
``nonlinear.optimal_mean_speed`` the nonlinear optimum: the largest mean speed (along the mean
                                 orientation, :func:`rftbench.diagnostics.mean_speed`) over the
                                 forcings :math:`\sum_k a_k\psi_k\cos\omega t-b_k\psi_k
                                 \sin\omega t` with :math:`\sum a^2=\sum b^2=A^2`
                                 (:func:`rftbench.api.optimal_forcing`)
===============================  ==============================================================

The extraction functions read the stored output of the sweep runners (``simulate``: result and
trajectory arrays ``t, X, kappa, s_kappa``; ``periodic``, ``linear``, ``linear_optimum``:
result); they never interpolate in time (a requested time must be an output sample) and take
node positions only at nodes (``S N`` must be an integer).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace

import numpy as np

from .._util import InputError
from ..diagnostics import curvature_samples_with_ends

__all__ = ["Quantity", "parse_quantity", "from_simulation", "from_record", "PERIODIC",
           "LINEAR", "NONLINEAR"]

#: periodic-orbit quantities (plain names)
PERIODIC = ("mean_speed_body", "speed_magnitude", "displacement_per_period", "mean_swim_speed1",
            "rotation_per_period", "work_per_period", "floquet_exponent")
#: linear-theory quantities
LINEAR = ("linear.mean_speed", "linear.work", "linear.optimal_mean_speed")
#: the nonlinear optimum (eq. optimization2's norm constraint at amplitude A, rftbench optimize)
NONLINEAR = ("nonlinear.optimal_mean_speed",)

_NUM = r"([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)"
_AT_T = re.compile(rf"^(x0|y0|end_to_end|int_kappa2)\(t={_NUM}\)$")
_AT_ST = re.compile(rf"^(X|Y|kappa)\(s={_NUM},t={_NUM}\)$")
_DX = re.compile(rf"^x0\(t={_NUM}\)-x0\(t={_NUM}\)$")
_INT_U = re.compile(rf"^int_U\(t={_NUM}\.\.{_NUM}\)$")
_ORBIT = re.compile(rf"^kappa_orbit\(s={_NUM},phase={_NUM}\)$")
_FIELD_AT_T = re.compile(rf"^(X|Y|kappa)\(s=j/(\d+),t={_NUM}\)$")
_FIELD_ORBIT = re.compile(rf"^kappa_orbit\(s=j/(\d+),phase={_NUM}\)$")


@dataclass(frozen=True)
class Quantity:
    """A parsed quantity name: ``kind`` and its times ``t`` (tuple), arclength ``s`` and
    ``phase`` (a fraction of the period, ``kappa_orbit`` only); a field has ``grid`` M (its
    nodes :math:`s_j=j/M`) instead of ``s``."""

    name: str
    kind: str
    t: tuple = ()
    s: float | None = None
    phase: float | None = None
    grid: int | None = None

    @property
    def nodes(self) -> np.ndarray:
        """The field's nodes :math:`j/M` (a field only)."""
        return np.arange(self.grid + 1) / self.grid

    def at(self, s: float) -> "Quantity":
        """The point quantity of this field at arclength ``s``."""
        return replace(self, name=f"{self.name}[s={s:g}]", s=float(s), grid=None)

    @property
    def t_end(self) -> float:
        """The latest time the quantity needs (0 for time-independent ones)."""
        return max(self.t) if self.t else 0.0


def parse_quantity(name: str) -> Quantity:
    """Parse a quantity name (module docstring); unknown forms raise :class:`InputError`."""
    text = str(name).replace(" ", "")
    if text in PERIODIC or text in LINEAR or text in NONLINEAR:
        return Quantity(text, text)
    if m := _AT_T.match(text):
        return Quantity(text, m.group(1), (float(m.group(2)),))
    if m := _AT_ST.match(text):
        s = float(m.group(2))
        if not 0.0 <= s <= 1.0:
            raise InputError(f"quantity {name!r}: s must be in [0, 1]")
        return Quantity(text, m.group(1), (float(m.group(3)),), s)
    if m := _FIELD_AT_T.match(text):
        return Quantity(text, m.group(1), (float(m.group(3)),), grid=_grid(m.group(2), name))
    if m := _FIELD_ORBIT.match(text):
        ph = float(m.group(2))
        if not 0.0 <= ph < 1.0:
            raise InputError(f"quantity {name!r}: phase must be in [0, 1)")
        return Quantity(text, "kappa_orbit", (), None, ph, _grid(m.group(1), name))
    if m := _ORBIT.match(text):
        s, ph = float(m.group(1)), float(m.group(2))
        if not (0.0 <= s <= 1.0 and 0.0 <= ph < 1.0):
            raise InputError(f"quantity {name!r}: s must be in [0, 1] and phase in [0, 1)")
        return Quantity(text, "kappa_orbit", (), s, ph)
    if m := _DX.match(text):
        return Quantity(text, "dx0", (float(m.group(2)), float(m.group(1))))
    if m := _INT_U.match(text):
        return Quantity(text, "int_U", (float(m.group(1)), float(m.group(2))))
    raise InputError(f"unknown quantity form {name!r}")


def _grid(text: str, name: str) -> int:
    M = int(text)
    if not 1 <= M <= 4096:
        raise InputError(f"quantity {name!r}: M must be in 1..4096")
    return M


def _index(t: np.ndarray, T: float) -> int:
    i = int(np.argmin(np.abs(t - T)))
    if abs(t[i] - T) > 1e-9 * max(1.0, abs(T)):
        raise InputError(f"time {T:g} is not an output sample (nearest {t[i]:g})")
    return i


def _node(n: int, s: float) -> int:
    j = s * n
    if abs(j - round(j)) > 1e-9:
        raise InputError(f"s = {s:g} is not a node of N = {n}")
    return int(round(j))


def _mean_angle(X: np.ndarray) -> np.ndarray:
    """Length-weighted mean segment angle (unwrapped along the body) per sample."""
    seg = np.diff(X, axis=1)
    ang = np.unwrap(np.arctan2(seg[..., 1], seg[..., 0]), axis=1)
    ln = np.linalg.norm(seg, axis=2)
    return np.sum(ang * ln, axis=1) / np.sum(ln, axis=1)


def from_simulation(q: Quantity, result: dict, arrays: dict, problem) -> float:
    r"""Quantity ``q`` from a ``simulate`` record (``result``, trajectory ``arrays``).

    Periodic-orbit quantities use the run's averaging window (whole periods after the
    transient, which decays like :math:`e^{-\lambda_1t}`): ``mean_speed_body`` and
    ``speed_magnitude`` as :func:`rftbench.diagnostics.mean_speed` (``displacement_per_period``
    is ``speed_magnitude`` times :math:`T`); ``kappa_orbit`` at the sample
    :math:`t_1+PT` of the window :math:`[t_1,t_2]` (linear interpolation in :math:`s`
    between curvature samples: exact at a sample); ``rotation_per_period``
    from the mean segment angle at the window ends; ``work_per_period`` as the trapezoid in
    :math:`s` (curvature samples, ends :math:`\kappa=\kappa_0`) and in :math:`t` (uniform samples
    over whole periods: spectral) of :math:`-\dot\kappa_0\kappa`, divided by the periods.
    """
    t, X = np.asarray(arrays["t"]), np.asarray(arrays["X"])
    forcing = problem.forcing
    if q.kind in ("mean_speed_body", "speed_magnitude"):
        return float(result[q.kind if q.kind == "speed_magnitude" else "mean_speed"])
    if q.kind == "displacement_per_period":
        return float(result["speed_magnitude"]) * problem.period
    if q.kind == "kappa_orbit":
        i = _index(t, result["window"][0] + q.phase * problem.period)
        s, k = curvature_samples_with_ends(arrays["s_kappa"], arrays["kappa"][i:i + 1],
                                           t[i:i + 1], forcing)
        return float(np.interp(q.s, s, k[0]))
    if q.kind in ("rotation_per_period", "work_per_period"):
        T1, T2 = result["window"]
        i1, i2 = _index(t, T1), _index(t, T2)
        periods = (T2 - T1) / problem.period
        if q.kind == "rotation_per_period":
            th = _mean_angle(X[[i1, i2]])
            return float((th[1] - th[0]) / periods)
        s, k = curvature_samples_with_ends(arrays["s_kappa"], arrays["kappa"][i1:i2 + 1],
                                           t[i1:i2 + 1], forcing)
        power = -np.trapezoid(forcing.kappa0_t(s[None, :], t[i1:i2 + 1, None]) * k, s, axis=1)
        return float(np.trapezoid(power, t[i1:i2 + 1]) / periods)
    if q.kind == "mean_swim_speed1":
        T1, T2 = result["window"]
        return float(result["predicted_displacement_window"] / (T2 - T1))
    if q.kind == "int_U":
        if result.get("window") is None or not np.allclose(result["window"], q.t, rtol=1e-12):
            raise InputError(f"{q.name}: the run's window {result.get('window')} is not {q.t}")
        return float(result["predicted_displacement_window"])
    if q.kind == "dx0":
        return float(X[_index(t, q.t[1]), 0, 0] - X[_index(t, q.t[0]), 0, 0])
    i = _index(t, q.t[0])
    if q.kind in ("x0", "y0"):
        return float(X[i, 0, 0 if q.kind == "x0" else 1])
    if q.kind == "end_to_end":
        return float(np.linalg.norm(X[i, -1] - X[i, 0]))
    if q.kind in ("X", "Y"):
        return float(X[i, _node(X.shape[1] - 1, q.s), 0 if q.kind == "X" else 1])
    s, k = curvature_samples_with_ends(arrays["s_kappa"], arrays["kappa"][i:i + 1], t[i:i + 1],
                                       forcing)
    if q.kind == "kappa":
        return float(np.interp(q.s, s, k[0]))
    if q.kind == "int_kappa2":
        return float(np.trapezoid(k[0] ** 2, s))
    raise InputError(f"quantity {q.name!r} cannot be read from a simulation")


def from_record(command: str, q: Quantity, result: dict, arrays, problem):
    """Quantity ``q`` from the record of runner ``command`` (``nan`` for a missing output); a
    field (``q.grid``) as an array of its point quantities at the nodes."""
    if q.grid is not None:
        return np.array([from_record(command, q.at(s), result, arrays, problem)
                         for s in q.nodes])
    if command == "simulate":
        return from_simulation(q, result, arrays, problem)
    if command == "periodic" and q.kind == "displacement_per_period":
        v = result.get("speed_magnitude")
        v = None if v is None else v * problem.period
    elif command == "periodic" and q.kind == "kappa_orbit":
        return orbit_curvature(arrays, q.s, q.phase, problem) if arrays else float("nan")
    elif command == "periodic" and q.kind in PERIODIC:
        v = result.get(q.kind)
    elif command == "linear" and q.kind in ("linear.mean_speed", "linear.work"):
        v = result.get(q.kind.split(".", 1)[1])
    elif command == "linear_direct" and q.kind in ("linear.mean_speed", "linear.work"):
        v = result.get(q.kind.split(".", 1)[1] + "_converged")
    elif command in ("optimize", "optimum_stepper") and q.kind in NONLINEAR:
        v = result.get("mean_speed")
    elif command == "floquet_stepper" and q.kind == "floquet_exponent":
        v = result.get("floquet_exponent")
    elif command in ("linear_optimum", "linear_optimum_closed") and q.kind == "linear.optimal_mean_speed":
        v = result.get("mean_speed" if command == "linear_optimum" else "closed_form_mean_speed")
    elif command in ("linear_optimum_work", "linear_optimum_work_direct") \
            and q.kind == "linear.optimal_mean_speed":
        v = result.get("mean_speed")
    else:
        raise InputError(f"quantity {q.name!r} cannot be read from a {command!r} record")
    return float("nan") if v is None else float(v)


def orbit_curvature(orbit: dict, s: float, phase: float, problem) -> float:
    r""":math:`\kappa(s,\,PT)` on a collocated periodic orbit (``periodic`` runner arrays:
    ``t``, interior Chebyshev–Lobatto nodes ``s``, ``kappa_bar``).

    The collocation's unknown is :math:`\bar\kappa=\kappa-\kappa_0`
    (:mod:`rftbench.collocation.problem`), zero at both ends (torque-free, eq. ``BCs0``); its
    Chebyshev interpolant (barycentric on the Lobatto nodes, spectrally accurate) is evaluated
    at :math:`s` and :math:`\kappa_0(s,PT)` added.  :math:`PT` must be a time node (an
    interval start: :math:`PK` an integer).
    """
    from scipy.interpolate import BarycentricInterpolator

    t = np.asarray(orbit["t"])
    i = _index(t, phase * problem.period)
    nodes = np.concatenate([[0.0], np.asarray(orbit["s"], dtype=float), [1.0]])
    kbar = np.concatenate([[0.0], np.asarray(orbit["kappa_bar"], dtype=float)[:, i], [0.0]])
    return float(BarycentricInterpolator(nodes, kbar)(s) + problem.forcing.kappa0(s, t[i]))


def is_finite(x) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)
