"""``rftbench simulate CASE ...`` (time-step one case with one formulation) and
``rftbench methods`` (the formulation registry with declared orders).

Exit codes: 0 when the run was carried out -- *including* a solver failure, which is data
(``status`` -1 and the solver's ``message`` in the output, diagnostics of the samples reached);
2 for bad input (unknown case or method, N below the method's ``min_n``, non-finite or
non-positive times/tolerances, ``--rtol`` with ``--dt`` for a method that cannot take both, a
window outside ``[0, t_end]``), with one line on stderr (see :mod:`rftbench.cli`).
"""
from __future__ import annotations

import json
import math
import os
import tempfile

import numpy as np

from .. import diagnostics as dg
from ..cases import get_case
from ..formulations import FORMULATIONS, get_formulation
from ..model import Params, finite_float
from ._common import emit, finite_float_arg, jsonable, positive_float, positive_int, table

__all__ = ["register", "simulate_result", "output_times", "save_npz", "run_simulate",
           "run_methods"]


def register(sub) -> None:
    p = sub.add_parser("simulate", help="time-step one case with one formulation")
    p.add_argument("case", help="case name (see `rftbench cases`)")
    p.add_argument("--method", default="method_a",
                   help="formulation (see `rftbench methods`; default method_a)")
    p.add_argument("--n", type=positive_int(1, "N"), default=100,
                   help="number of segments N (default 100, the paper's choice)")
    p.add_argument("--t-end", type=finite_float_arg("t_end"), default=None,
                   help="final time (default: the case's)")
    p.add_argument("--window", type=finite_float_arg("window"), nargs=2, metavar=("T1", "T2"),
                   default=None, help="window for the displacement comparison (default: the "
                   "case's tab:comparison window when it lies in [0, t_end])")
    p.add_argument("--rtol", type=positive_float("rtol"), default=None,
                   help="relative tolerance (tolerance-driven methods)")
    p.add_argument("--dt", type=positive_float("dt"), default=None,
                   help="time step (fixed-step methods; initial step for adaptive ones)")
    p.add_argument("--amplitude", type=finite_float_arg("amplitude"), default=1.0,
                   help="scale the case's forcing by this factor eps (default 1)")
    p.add_argument("--gamma", type=finite_float_arg("gamma"), default=None,
                   help="drag anisotropy gamma (default: the case's, 1)")
    p.add_argument("--samples-per-period", type=positive_int(4, "samples per period"),
                   default=50, help="output samples per forcing period (default 50)")
    p.add_argument("--save", metavar="FILE.npz", default=None,
                   help="write t, X, kappa, s_kappa (+ theta, tension) and the result JSON")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run_simulate)

    m = sub.add_parser("methods", help="list the formulation registry and declared orders")
    m.add_argument("--json", action="store_true")
    m.set_defaults(func=run_methods)


def output_times(t_end: float, period: float, samples_per_period: int, window=None) -> np.ndarray:
    """Output grid: uniform with ``samples_per_period`` per forcing period (at least 101
    samples); window ends that are not grid points are inserted (the grid is then non-uniform
    and time derivatives fall back to second order)."""
    step = period / samples_per_period
    m = t_end / step
    if abs(m - round(m)) <= 1e-9 * max(1.0, m) and round(m) >= 100:
        t = np.linspace(0.0, t_end, int(round(m)) + 1)
    else:
        t = np.linspace(0.0, t_end, max(101, int(math.ceil(m)) + 1))
    if window is not None:
        for w in window:
            if np.min(np.abs(t - w)) > 1e-9 * max(1.0, t_end):
                t = np.sort(np.append(t, w))
    return t


def _check_window(window, t_end: float):
    T1 = finite_float(window[0], "window start")
    T2 = finite_float(window[1], "window end")
    if not (0.0 <= T1 < T2 <= t_end):
        raise ValueError(f"window ({T1:g}, {T2:g}) must satisfy 0 <= T1 < T2 <= t_end={t_end:g}")
    return (T1, T2)


def simulate_result(case: str, method: str, n: int, t_end: float | None = None, window=None,
                    rtol=None, dt=None, samples_per_period: int = 50,
                    progress: bool = False, amplitude: float = 1.0,
                    gamma: float | None = None) -> tuple[dict, dict[str, np.ndarray]]:
    r"""Run one simulation and compute its diagnostics.

    Parameters
    ----------
    case, method : str
        Registry names (:data:`rftbench.cases.CASES`, :data:`rftbench.formulations.FORMULATIONS`).
    n : int
        Number of segments.
    t_end : float, optional
        Final time (default: the case's ``t_end``).
    window : (float, float), optional
        Displacement window (default: the case's ``window`` if it fits in ``[0, t_end]``).
    rtol, dt : float, optional
        Step control, passed to :meth:`Formulation.solve` (which rejects unsupported modes).
    samples_per_period : int
        Output sampling (see :func:`output_times`).
    progress : bool
        tqdm bar on a TTY.
    amplitude : float
        Forcing amplitude :math:`\varepsilon`: the case's :math:`\kappa_0` is replaced by
        :math:`\varepsilon\kappa_0` (the linear theory predicts a mean speed
        :math:`\propto\varepsilon^2`).
    gamma : float, optional
        Drag anisotropy :math:`\gamma` (default: the case's parameters, :math:`\gamma=1`).

    Returns
    -------
    result : dict
        JSON-able: ``case, method, n, t_end, window, rtol, dt, status, message, x0_final,
        end_to_end_final, elastic_energy_final, displacement_window,
        predicted_displacement_window, centroid_displacement_final, inextensibility_error_max,
        wall_time_s``, the work counters, ``n_samples`` and the method's declared orders.
        Quantities that cannot be evaluated (e.g. a window not reached before a failure) are
        ``None``.
    arrays : dict of ndarray
        ``t, X, kappa, s_kappa`` (and ``theta``, ``tension``, ``s_tension`` when provided).

    Raises
    ------
    ValueError
        Bad input (one line; the CLI turns it into exit code 2).  Solver failures are not
        raised: they are ``status`` -1 in ``result``.
    """
    cs = get_case(case)
    cls = get_formulation(method)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
        raise ValueError(f"N must be an integer, got {n!r}")
    if isinstance(samples_per_period, bool) or int(samples_per_period) != samples_per_period \
            or samples_per_period < 4:
        raise ValueError(f"samples_per_period must be an integer >= 4, got {samples_per_period!r}")
    T = cs.t_end if t_end is None else finite_float(t_end, "t_end")
    if not T > 0:
        raise ValueError(f"t_end must be > 0, got {T:g}")
    if window is not None:
        window = _check_window(window, T)
    elif cs.window is not None and cs.window[1] <= T:
        window = tuple(cs.window)
    for nm, v in (("rtol", rtol), ("dt", dt)):
        if v is not None:
            v = finite_float(v, nm)
            if v <= 0:
                raise ValueError(f"{nm} must be > 0, got {v:g}")
    amplitude = finite_float(amplitude, "amplitude")
    forcing = cs.forcing if amplitude == 1.0 else cs.forcing.scaled(amplitude)
    params = cs.params if gamma is None else Params(gamma=gamma, omega=cs.params.omega)
    formulation = cls(int(n), params, forcing)      # raises ValueError for N < min_n
    t_eval = output_times(T, cs.params.period, int(samples_per_period), window)
    traj = formulation.solve(cs.shape, (0.0, T), t_eval=t_eval, rtol=rtol, dt=dt,
                             progress=progress)
    res = {"case": cs.name, "method": cls.name, "n": int(n), "t_end": T,
           "amplitude": amplitude, "gamma": params.gamma,
           "window": list(window) if window else None, "rtol": traj.options.get("rtol"),
           "dt": traj.options.get("dt"), "status": traj.status, "message": traj.message,
           "space_order": cls.space_order, "time_order": cls.time_order,
           "n_samples": int(traj.t.size), "t_reached": float(traj.t[-1]) if traj.t.size else None}
    ok = traj.t.size > 0
    res["x0_final"] = traj.X[-1, 0, :].tolist() if ok else None
    res["end_to_end_final"] = float(dg.end_to_end(traj)[-1]) if ok else None
    res["elastic_energy_final"] = float(dg.elastic_energy(traj)[-1]) if ok else None
    res["centroid_displacement_final"] = dg.centroid_displacement(traj)[-1].tolist() if ok else None
    res["inextensibility_error_max"] = dg.inextensibility_error(traj) if ok else None
    disp = pred = None
    if ok and window is not None and traj.t[-1] >= window[1] - 1e-9 * max(1.0, T):
        disp = dg.observed_displacement(traj, window)
        pred = dg.predicted_displacement(traj, window)
    res["displacement_window"] = disp
    res["predicted_displacement_window"] = pred
    res["wall_time_s"] = traj.wall_time_s
    res.update(traj.counters.as_dict())
    arrays = {"t": traj.t, "X": traj.X, "kappa": traj.raw.kappa, "s_kappa": traj.raw.s_kappa}
    for key in ("theta", "tension", "s_tension"):
        val = getattr(traj.raw, key)
        if val is not None:
            arrays[key] = np.asarray(val)
    return res, arrays


def save_npz(path: str, arrays: dict, result: dict) -> None:
    """Write ``arrays`` and ``result`` (as a JSON string under ``result_json``) atomically:
    a temporary file in the target directory, then ``os.replace``."""
    path = os.fspath(path)
    directory = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(directory):
        raise ValueError(f"cannot save to {path!r}: directory {directory!r} does not exist")
    fd, tmp = tempfile.mkstemp(prefix=".rftbench-", suffix=".npz.tmp", dir=directory)
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez_compressed(fh, result_json=np.array(json.dumps(jsonable(result))),
                                **{k: np.asarray(v) for k, v in arrays.items()})
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def run_simulate(args) -> int:
    if args.save:
        d = os.path.dirname(os.path.abspath(args.save))
        if not os.path.isdir(d):
            raise ValueError(f"cannot save to {args.save!r}: directory {d!r} does not exist")
    res, arrays = simulate_result(args.case, args.method, args.n, args.t_end, args.window,
                                  args.rtol, args.dt, args.samples_per_period, progress=True,
                                  amplitude=args.amplitude, gamma=args.gamma)
    if args.save:
        save_npz(args.save, arrays, res)
        res["saved"] = os.path.abspath(args.save)

    def human(r):
        keys = ["case", "method", "n", "t_end", "window", "rtol", "dt", "status", "message",
                "x0_final", "end_to_end_final", "elastic_energy_final", "displacement_window",
                "predicted_displacement_window", "inextensibility_error_max", "wall_time_s",
                "steps", "rejected_steps", "rhs_evals", "jac_evals", "lu_factorizations",
                "newton_iterations"]
        if "saved" in r:
            keys.append("saved")
        print(table([(k, r[k]) for k in keys], ["quantity", "value"]))
    emit(res, args.json, human)
    return 0


def run_methods(args) -> int:
    rows = [cls.info() for cls in FORMULATIONS.values()]
    if args.json:
        emit({"methods": rows}, True)
    else:
        print(table([(r["name"], r["space_order"], r["time_order"], ",".join(r["step_modes"]),
                      r["min_n"], r["description"]) for r in rows],
                    ["method", "space_order", "time_order", "modes", "min_n", "description"]))
    return 0
