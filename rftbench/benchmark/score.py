r"""Score anyone's results against the reference solutions (``rftbench score RESULTS``).

Results format
--------------
CSV with the header ``problem,quantity,value`` and the optional columns
``n,dt,rtol,wall_time_s,solver`` (any order; blank cells for unused optional columns), one
row per quantity and resolution, names exactly as ``rftbench reference list`` prints them;
or JSON: a list of such rows (objects) or ``{"results": [...]}``.  ``solver`` (default
``solver``) groups the rows of one method; within a group the rows of one
``(problem, quantity)`` that differ in exactly one of ``n``, ``dt``, ``rtol`` form a
convergence sequence (step :math:`h=1/n`, ``dt`` or ``rtol``).

What is computed
----------------
Per row, against the reference value :math:`v^*` with uncertainty :math:`u`: the error
:math:`e=v-v^*`, :math:`|e|`, :math:`|e|/|v^*|`, the *significant correct digits*
:math:`\mathrm{scd}=-\log_{10}(|e|/|v^*|)` (as in the IVP Test Set; :math:`-\log_{10}|e|` for
:math:`v^*=0`; 16 for :math:`e=0`) and :math:`|e|/u`.  Per sequence of three or more
resolutions: the observed order :math:`\hat p` (least-squares slope of
:math:`\log|v_{i+1}-v_i|` against :math:`\log h_{i+1}`, :func:`rftbench.diagnostics.fit_order`)
and the Richardson limit :math:`R=v_f+(v_f-v_{f-1})/((h_{f-1}/h_f)^{\hat p}-1)`.

Verdict per (solver, problem, quantity):

* ``agrees``: the finest value is within the uncertainty, :math:`|e_f|\le u`;
* ``converging``: not yet, but three or more resolutions whose errors decrease monotonically,
  :math:`\hat p>0`, and a Richardson limit that removes at least 75 % of the finest error,
  :math:`|R-v^*|\le\max(u, 0.25|e_f|)` (the sequence heads to the reference, not elsewhere);
* ``disagrees``: otherwise (a single value outside the bound, or a sequence converging
  elsewhere).

Fields
------
A field quantity (name with ``s=j/M``, e.g. ``X(s=j/64,t=0.004)``; its reference is stored
as node arrays in ``reference/solutions/<problem>.npz``) is submitted as a row whose ``field``
column names an npz file (relative to the results file) holding ``s`` (increasing nodes in
[0, 1], any number >= 2) and ``value`` (the field there); ``file.npz:NAME`` reads ``NAME``
(and ``NAME_s`` for the nodes if present) instead.  ``value`` is left blank.  The reference
is interpolated to the submitted nodes (not-a-knot cubic spline through its nodes
:math:`j/M`) and the row's error is the **max norm** :math:`\max_i|v_i-v^*(s_i)|`.  The
bound is :math:`u=\max_ju_j+e_{\rm int}`, the reference's largest pointwise uncertainty
plus an interpolation estimate :math:`e_{\rm int}=\max_i|S_M(s_i)-S_{M/2}(s_i)|` (the
spline through every other node against the full one: a bound of the full spline's error
for an :math:`h^4` interpolant); digits relative to :math:`\max_j|v^*_j|`.  Verdicts as
above with the max-norm error in place of :math:`|e|`; ``converging`` needs three or more
resolutions with strictly decreasing errors and an error order (least-squares slope of
:math:`\log e` against :math:`\log h`) of at least 0.5 (no Richardson limit of a norm).

Bad input (a missing file or column, an unknown problem, quantity or column -- with the
closest name --, a non-finite or non-positive number, a repeated row) raises a one-line
:class:`~rftbench._util.InputError` before anything is scored or written.
"""
from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np

from .._util import InputError, finite_float
from ..diagnostics import fit_order
from .reference import get_entry, load_entries, suggest

__all__ = ["REQUIRED", "OPTIONAL", "read_results", "score", "scorecard_markdown",
           "VERDICTS"]

REQUIRED = ("problem", "quantity", "value")
OPTIONAL = ("n", "dt", "rtol", "wall_time_s", "solver", "field")
#: "converging" for a field: the least error order of the max-norm errors
FIELD_MIN_ORDER = 0.5
VERDICTS = ("agrees", "converging", "disagrees")
#: "converging": the Richardson limit leaves at most this fraction of the finest error
REMAINING = 0.25
#: digits reported for an exact match (double precision)
MAX_DIGITS = 16.0


def _num(text, name, where, *, positive=False, integer=False, nonnegative=False):
    if text is None or (isinstance(text, str) and text.strip() == ""):
        return None
    v = finite_float(text, f"{where}: {name}")
    if positive and v <= 0:
        raise InputError(f"{where}: {name} must be > 0, got {text!r}")
    if nonnegative and v < 0:
        raise InputError(f"{where}: {name} must be >= 0, got {text!r}")
    if integer:
        if v != round(v):
            raise InputError(f"{where}: {name} must be an integer, got {text!r}")
        return int(v)
    return v


def _row(raw: dict, where: str) -> dict:
    for k in raw:
        if k not in REQUIRED + OPTIONAL:
            raise InputError(f"{where}: unknown field {k!r}{suggest(k, REQUIRED + OPTIONAL)}; "
                             f"fields: {', '.join(REQUIRED + OPTIONAL)}")
    field = raw.get("field")
    field = str(field).strip() if field not in (None, "") else None
    for k in REQUIRED:
        v = raw.get(k)
        if (v is None or (isinstance(v, str) and v.strip() == "")) and not (k == "value" and field):
            raise InputError(f"{where}: missing {k!r}")
    if field and raw.get("value") not in (None, ""):
        raise InputError(f"{where}: give a value or a field, not both")
    for k in ("problem", "quantity", "solver", "field"):
        if raw.get(k) is not None and not isinstance(raw[k], (str, int)):
            raise InputError(f"{where}: {k} must be a string, got {raw[k]!r}")
    solver = raw.get("solver")
    return {"problem": str(raw["problem"]).strip(),
            "quantity": str(raw["quantity"]).replace(" ", ""),
            "value": None if field else _num(raw["value"], "value", where),
            "field": field,
            "n": _num(raw.get("n"), "n", where, positive=True, integer=True),
            "dt": _num(raw.get("dt"), "dt", where, positive=True),
            "rtol": _num(raw.get("rtol"), "rtol", where, positive=True),
            "wall_time_s": _num(raw.get("wall_time_s"), "wall_time_s", where, nonnegative=True),
            "solver": str(solver).strip() if solver not in (None, "") else "solver",
            "where": where}


def _read_field(folder: Path, spec: str, where: str):
    """Nodes and values of a submitted field (``file.npz`` or ``file.npz:NAME``)."""
    name, _, key = spec.partition(":")
    path = folder / name
    key = key or "value"
    try:
        with np.load(path) as z:
            skey = f"{key}_s" if f"{key}_s" in z.files else "s"
            for k in (key, skey):
                if k not in z.files:
                    raise InputError(f"{where}: field {spec!r} lacks the array {k!r} (needs s "
                                     f"and {key}; it has {', '.join(z.files) or 'none'})")
            v = np.asarray(z[key], dtype=float)
            s = np.asarray(z[skey], dtype=float)
    except (OSError, ValueError) as exc:
        raise InputError(f"{where}: cannot read field {spec!r}: {exc}") from None
    if s.ndim != 1 or v.shape != s.shape or s.size < 2:
        raise InputError(f"{where}: field {spec!r}: s and {key} must be 1-d of one length >= 2")
    if not (np.all(np.isfinite(s)) and np.all(np.isfinite(v))):
        raise InputError(f"{where}: field {spec!r} has non-finite values")
    if np.any(np.diff(s) <= 0) or s[0] < 0 or s[-1] > 1:
        raise InputError(f"{where}: field {spec!r}: s must increase within [0, 1]")
    return s, v


def read_results(path) -> list[dict]:
    """Rows of a results file (CSV or JSON, module docstring), validated (one-line
    :class:`InputError` for anything malformed)."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise InputError(f"cannot read results file {path}: {exc.strerror or exc}") from None
    name = p.name
    if p.suffix.lower() == ".csv":
        reader = csv.DictReader(io.StringIO(text))
        header = [h.strip() for h in (reader.fieldnames or [])]
        if not header:
            raise InputError(f"{name}: empty CSV (needs the header {','.join(REQUIRED)})")
        for h in header:
            if h not in REQUIRED + OPTIONAL:
                raise InputError(f"{name}: unknown column {h!r}{suggest(h, REQUIRED + OPTIONAL)}")
        for k in REQUIRED:
            if k not in header:
                raise InputError(f"{name}: missing column {k!r} (header needs {','.join(REQUIRED)})")
        reader.fieldnames = header
        raws = []
        for i, r in enumerate(reader, start=2):
            if None in r:
                raise InputError(f"{name} line {i}: more cells than columns")
            raws.append((r, f"{name} line {i}"))
    elif p.suffix.lower() == ".json":
        try:
            doc = json.loads(text)
        except json.JSONDecodeError as exc:
            raise InputError(f"{name}: malformed JSON: {exc.msg} (line {exc.lineno})") from None
        items = doc.get("results") if isinstance(doc, dict) else doc
        if not isinstance(items, list) or not all(isinstance(r, dict) for r in items):
            raise InputError(f"{name}: JSON must be a list of rows or {{\"results\": [...]}}")
        raws = [(r, f"{name} row {i}") for i, r in enumerate(items, start=1)]
    else:
        raise InputError(f"{name}: results must be a .csv or .json file")
    rows = [_row(r, w) for r, w in raws]
    for r in rows:
        if r["field"]:
            r["field_s"], r["field_value"] = _read_field(p.parent, r["field"], r["where"])
            r["value"] = float(np.max(np.abs(r["field_value"])))
    if not rows:
        raise InputError(f"{name}: no result rows")
    seen = {}
    for r in rows:
        key = (r["solver"], r["problem"], r["quantity"], r["n"], r["dt"], r["rtol"])
        if key in seen:
            raise InputError(f"{r['where']}: repeats {seen[key]} (same solver, problem, "
                             "quantity and resolution)")
        seen[key] = r["where"]
    return rows


def _errors(value: float, ref: float, u: float) -> dict:
    err = value - ref
    a = abs(err)
    rel = a / abs(ref) if ref != 0 else None
    if a == 0:
        digits = MAX_DIGITS
    else:
        digits = min(MAX_DIGITS, -math.log10(rel if rel is not None else a))
    return {"error": err, "abs_error": a, "rel_error": rel, "digits": digits,
            "error_in_uncertainties": a / u if u > 0 else (0.0 if a == 0 else math.inf),
            "within_uncertainty": a <= u}


def _sequence(rows):
    """Rows of one (solver, problem, quantity) sorted coarse -> fine along the one varying
    resolution parameter, with its steps ``h``; ``(rows, None, None)`` if there is none."""
    varying = [k for k in ("n", "dt", "rtol") if len({r[k] for r in rows}) > 1]
    if len(rows) < 2 or len(varying) != 1 or any(r[varying[0]] is None for r in rows):
        return rows, None, None
    key = varying[0]
    h = {r["where"]: (1.0 / r[key] if key == "n" else r[key]) for r in rows}
    rows = sorted(rows, key=lambda r: -h[r["where"]])
    return rows, key, np.array([h[r["where"]] for r in rows])


def _group(rows, entry) -> dict:
    ref, u = entry["value"], entry["uncertainty"]
    rows, key, h = _sequence(rows)
    scored = [r | _errors(r["value"], ref, u) for r in rows]
    fine = scored[-1] if key is not None else min(scored, key=lambda r: r["abs_error"])
    out = {"solver": rows[0]["solver"], "problem": entry["problem"],
           "quantity": entry["quantity"], "reference": ref, "uncertainty": u,
           "resolutions": len(rows), "refined": key, "finest": fine["value"],
           "abs_error": fine["abs_error"], "rel_error": fine["rel_error"],
           "digits": fine["digits"], "error_in_uncertainties": fine["error_in_uncertainties"],
           "observed_order": None, "richardson_limit": None, "richardson_error": None}
    v = np.array([r["value"] for r in scored])
    if key is not None and len(rows) >= 3:
        d = np.abs(np.diff(v))
        p = fit_order(h[1:], d, floor=0.0) if np.all(d > 0) else float("nan")
        if math.isfinite(p):
            out["observed_order"] = p
            if p > 0:
                ratio = h[-2] / h[-1]
                R = v[-1] + (v[-1] - v[-2]) / (ratio ** p - 1.0)
                out.update(richardson_limit=float(R), richardson_error=abs(R - ref))
    errs = [r["abs_error"] for r in scored]
    if fine["within_uncertainty"]:
        verdict = "agrees"
    elif (out["richardson_limit"] is not None and all(b < a for a, b in zip(errs, errs[1:]))
          and abs(out["richardson_limit"] - ref) <= max(u, REMAINING * fine["abs_error"])):
        verdict = "converging"
    else:
        verdict = "disagrees"
    out["verdict"] = verdict
    out["rows"] = [{k: r[k] for k in ("n", "dt", "rtol", "wall_time_s", "value", "error",
                                       "abs_error", "rel_error", "digits",
                                       "error_in_uncertainties", "within_uncertainty")}
                   for r in scored]
    return out


def _field_group(rows, entry) -> dict:
    """A field's (solver, problem, quantity) rows: max-norm errors against the reference
    interpolated to each row's nodes (module docstring, Fields)."""
    from scipy.interpolate import CubicSpline

    from .reference import load_field

    ref = load_field(entry)
    full = CubicSpline(ref["s"], ref["value"])
    half = CubicSpline(ref["s"][::2], ref["value"][::2]) if ref["s"].size >= 5 else None
    scale = float(np.max(np.abs(ref["value"])))
    rows, key, h = _sequence(rows)
    scored = []
    for r in rows:
        target = full(r["field_s"])
        e_int = float(np.max(np.abs(target - half(r["field_s"])))) if half is not None else 0.0
        u = float(np.max(ref["uncertainty"])) + e_int
        err = float(np.max(np.abs(r["field_value"] - target)))
        scored.append(r | _errors(err, 0.0, u) | {"interpolation_estimate": e_int,
                                                  "uncertainty": u, "nodes": r["field_s"].size})
        sc = scored[-1]
        sc["rel_error"] = err / scale if scale > 0 else None
        sc["digits"] = MAX_DIGITS if err == 0 else min(MAX_DIGITS, -math.log10(
            sc["rel_error"] if sc["rel_error"] is not None else err))
    fine = scored[-1] if key is not None else min(scored, key=lambda r: r["abs_error"])
    errs = [r["abs_error"] for r in scored]
    order = None
    if key is not None and len(rows) >= 3 and all(e > 0 for e in errs):
        order = fit_order(h, errs)
    if fine["within_uncertainty"]:
        verdict = "agrees"
    elif (order is not None and order >= FIELD_MIN_ORDER
          and all(b < a for a, b in zip(errs, errs[1:]))):
        verdict = "converging"
    else:
        verdict = "disagrees"
    return {"solver": rows[0]["solver"], "problem": entry["problem"],
            "quantity": entry["quantity"], "reference": entry["value"],
            "uncertainty": fine["uncertainty"], "resolutions": len(rows), "refined": key,
            "finest": fine["value"], "abs_error": fine["abs_error"],
            "rel_error": fine["rel_error"], "digits": fine["digits"],
            "error_in_uncertainties": fine["error_in_uncertainties"], "observed_order": order,
            "richardson_limit": None, "richardson_error": None, "verdict": verdict,
            "field": True, "norm": "max over the submitted nodes",
            "rows": [{k: r[k] for k in ("n", "dt", "rtol", "wall_time_s", "value", "error",
                                         "abs_error", "rel_error", "digits",
                                         "error_in_uncertainties", "within_uncertainty",
                                         "interpolation_estimate", "nodes", "field")}
                     for r in scored]}


def score(rows, entries=None) -> dict:
    """Score validated ``rows`` (:func:`read_results`) against the reference ``entries``
    (default: :func:`~rftbench.benchmark.reference.load_entries`).  Unknown problems or
    quantities raise :class:`InputError` naming the row and the closest known name."""
    entries = load_entries() if entries is None else entries
    groups: dict = {}
    for r in rows:
        try:
            entry = get_entry(entries, r["problem"], r["quantity"])
        except InputError as exc:
            raise InputError(f"{r['where']}: {exc}") from None
        if bool(r["field"]) != ("field" in entry):
            raise InputError(f"{r['where']}: {r['quantity']!r} is " + (
                "a field: give its nodes and values in an npz file (column field), not a value"
                if "field" in entry else "a number, not a field: give a value"))
        groups.setdefault((r["solver"], r["problem"], r["quantity"]), (entry, []))[1].append(r)
    scored = [_field_group(rs, e) if "field" in e else _group(rs, e)
              for e, rs in groups.values()]
    counts = {v: sum(g["verdict"] == v for g in scored) for v in VERDICTS}
    return {"groups": scored, "counts": counts, "rows": len(rows),
            "timed": any(r["wall_time_s"] is not None for r in rows)}


def _f(x, spec=".4g") -> str:
    if x is None:
        return "-"
    return format(x, spec)


def scorecard_markdown(report: dict, title: str = "Scorecard") -> str:
    """The scorecard as Markdown: counts of the verdicts, then one table row per (solver,
    problem, quantity) and, below it, every resolution."""
    c = report["counts"]
    lines = [f"# {title}", "",
             f"{report['rows']} result rows, {len(report['groups'])} quantities: "
             f"{c['agrees']} agree, {c['converging']} converging, {c['disagrees']} disagree "
             "(verdicts: `rftbench/benchmark/score.py`).", "",
             "| solver | problem | quantity | reference ± u | finest value | abs error | "
             "digits | error / u | observed order | Richardson limit | verdict |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for g in report["groups"]:
        lines.append(f"| {g['solver']} | {g['problem']} | `{g['quantity']}` | "
                     f"{g['reference']:.10g} ± {g['uncertainty']:.2g} | {g['finest']:.10g} | "
                     f"{g['abs_error']:.2e} | {g['digits']:.2f} | "
                     f"{_f(g['error_in_uncertainties'], '.3g')} | {_f(g['observed_order'], '.2f')} | "
                     f"{_f(g['richardson_limit'], '.10g')} | **{g['verdict']}** |")
    lines += ["", "## Every resolution", "",
              "| solver | problem | quantity | n | dt | rtol | value | abs error | digits | "
              "error / u | wall time (s) |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for g in report["groups"]:
        for r in g["rows"]:
            lines.append(f"| {g['solver']} | {g['problem']} | `{g['quantity']}` | "
                         f"{_f(r['n'], 'd')} | {_f(r['dt'], '.3g')} | {_f(r['rtol'], '.3g')} | "
                         f"{r['value']:.10g} | {r['abs_error']:.2e} | {r['digits']:.2f} | "
                         f"{_f(r['error_in_uncertainties'], '.3g')} | "
                         f"{_f(r['wall_time_s'], '.3g')} |")
    return "\n".join(lines) + "\n"
