"""Markdown of the verification-battery section (``rftbench verify`` on every formulation)."""
from __future__ import annotations

from ...testing import _g


def render_battery(ctx, d) -> str:
    if d.get("unavailable"):
        why = ("the quick report runs it on plugin formulations only (none loaded); the full "
               "report on every formulation" if d.get("quick") else "no formulation registered")
        return f"## Verification battery\n\n**Not run:** {why}.\n"
    mode = "quick" if d["quick"] else "full"
    lines = ["## Verification battery (`rftbench verify`) on every registered formulation", "",
             f"The shipped battery (`rftbench.testing.check_formulation`, {mode} ladders) on each "
             "registered formulation at its declared tuning — plugins from the "
             "`rftbench.formulations` entry points included. Same rows as `rftbench verify "
             "--method NAME`" + ("" if d["quick"] else " (full)") + "; every row is also in the "
             "check matrix as `battery: <check>`.", "",
             "| formulation | source | checks | passed | failed checks | wall (s) |",
             "|---|---|---|---|---|---|"]
    for m in d["methods"]:
        ok = m["n_checks"] - len(m["failed"])
        lines.append(f"| `{m['method']}` | {'plugin' if m['plugin'] else 'built-in'} | "
                     f"{m['n_checks']} | {ok} | {', '.join(m['failed']) or '—'} | "
                     f"{_g(m['wall_time_s'], 3) if m['wall_time_s'] is not None else '—'} |")
    for m in d["methods"]:
        lines += ["", f"### `{m['method']}`", "", "| check | value | verdict | detail |",
                  "|---|---|---|---|"]
        lines += [f"| {r['check']} | {_g(r['value'])} | {'PASS' if r['passed'] else '**FAIL**'} "
                  f"| {str(r['detail']).replace('|', '/')} |" for r in m["rows"]]
    return "\n".join(lines) + "\n"
