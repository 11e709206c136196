"""Write an rftbench results file from your own runs: method_b on the Appendix wave test.

This is what a third-party solver does (README, "Check your own solver"): run the benchmark
problem ``wave`` (kappa0 = sin(2 pi (s - t)) from a straight fibre, t in [0, 0.17]; ``rftbench
reference show wave``) at several resolutions and write one CSV row per quantity and
resolution, header ``problem,quantity,value,n,dt,wall_time_s,solver``.  Here the "own solver"
is rftbench's first-order method_b (backward Euler, dt = 1e-5) at N = 32, 64, 128, read off the
plain arrays of :func:`rftbench.api.simulate` as an outside code would.  Then::

    python examples/results/method_b_wave.py examples/results/method_b_wave.csv
    rftbench score examples/results/method_b_wave.csv

expects order ~1 in N and the verdict "converging" (about 3 min on 2 cores).
"""
from __future__ import annotations

import csv
import sys
import time

import numpy as np

from rftbench import api

T_END, DT, LEVELS = 0.17, 1e-5, (32, 64, 128)


def main(path: str) -> int:
    rows = []
    for n in LEVELS:
        t0 = time.perf_counter()
        r = api.simulate("wave", "method_b", n, t_end=T_END, dt=DT, trajectory=True)
        wall = time.perf_counter() - t0
        if not r.success:
            print(f"method_b at N = {n}: {r.status}: {r.message}", file=sys.stderr)
            return 1
        t, X = np.asarray(r.arrays["t"]), np.asarray(r.arrays["X"])
        i = int(np.argmin(abs(t - T_END)))
        mid = n // 2                                   # node s = 1/2 (n even)
        for name, v in (("X(s=1,t=0.17)", X[i, -1, 0]), ("Y(s=1,t=0.17)", X[i, -1, 1]),
                        ("X(s=0.5,t=0.17)", X[i, mid, 0])):
            rows.append(["wave", name, repr(float(v)), n, DT, f"{wall:.3f}", "method_b"])
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["problem", "quantity", "value", "n", "dt", "wall_time_s", "solver"])
        w.writerows(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "method_b_wave.csv"))
