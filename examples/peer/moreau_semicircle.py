r"""The Moreau variants on the Appendix semicircle relaxation at the peer's resolutions.

Issue 12 asks for rftbench's Moreau-type formulations beside the N-link model of Moreau,
Giraldi & Gadêlha (public MATLAB code Clementmoreau/Filament; with Sp = 1 and drag ratio 1/2 it
is this model with gamma = 1, ``tests/unit/test_moreau.py``) at equal N.  The peer code cannot
run here (no MATLAB/Octave), so this prints rftbench's side of that comparison: for ``moreau``
(eqs. ``moreau`` + ``Fbalance0``) and ``moreau_links`` (the N-link re-derivation) at N = 10, 20,
40, the integral of kappa^2 over the filament (trapezoid on the curvature samples with the ends,
where kappa = kappa0 = 0) and the end-to-end distance |X(1) - X(0)| at t = 0.004, 0.01, 0.02,
from the semicircle kappa = pi (case ``semicircle``, gamma = 1), IDA at rtol = atol = 1e-10; and
``method_a`` at N = 400 (rtol 1e-10) as the converged value of the continuum model::

    python examples/peer/moreau_semicircle.py          # ~10 s; --json for machine-readable rows
"""
from __future__ import annotations

import json
import sys

import numpy as np

from rftbench import api

TIMES, LEVELS, RTOL = (0.004, 0.01, 0.02), (10, 20, 40), 1e-10


def rows(method: str, n: int) -> list[dict]:
    """One row per time of :data:`TIMES` (status and message on failure)."""
    r = api.simulate("semicircle", method, n, t_end=TIMES[-1], rtol=RTOL, trajectory=True)
    if not r.success:
        return [{"method": method, "n": n, "t": t, "status": r.status, "message": r.message} for t in TIMES]
    t, X = np.asarray(r.arrays["t"]), np.asarray(r.arrays["X"])
    s, k = np.asarray(r.arrays["s_kappa"]), np.asarray(r.arrays["kappa"])
    if s[0] > 0 or s[-1] < 1:                  # kappa0 = 0: the missing ends have kappa = 0
        s, k = np.r_[0.0, s, 1.0], np.pad(k, ((0, 0), (1, 1)))
    out = []
    for tt in TIMES:
        i = int(np.argmin(abs(t - tt)))
        assert abs(t[i] - tt) < 1e-12, (t[i], tt)
        out.append({"method": method, "n": n, "t": tt, "status": r.status,
                    "int_kappa2": float(np.trapezoid(k[i] ** 2, s)),
                    "end_to_end": float(np.linalg.norm(X[i, -1] - X[i, 0]))})
    return out


def main(argv) -> int:
    table = [row for m in ("moreau", "moreau_links") for n in LEVELS for row in rows(m, n)]
    table += rows("method_a", 400)
    if "--json" in argv:
        print(json.dumps(table, indent=1))
        return 0
    print(f"{'method':13s} {'N':>4s} {'t':>6s} {'int kappa^2':>14s} {'end-to-end':>14s}")
    for r in table:
        if r["status"] != "success":
            print(f"{r['method']:13s} {r['n']:4d} {r['t']:6g}  {r['status']}: {r['message']}")
        else:
            print(f"{r['method']:13s} {r['n']:4d} {r['t']:6g} {r['int_kappa2']:14.7e} {r['end_to_end']:14.10f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
