"""Full mode: the periodic and battery sections hand all their runs to prefetches (pools of the
parallel report), and then ask for exactly those points: a point missing from a prefetch
would be computed serially in the section's process."""
import json

import pytest

from rftbench.sweep.runners import get_runner


class _Recorder:
    """A full-mode report context that records the normalised points asked for and
    prefetched, per command, and answers every point with a failed run (no solves)."""

    quick = False

    def __init__(self):
        self.asked, self.prefetched = [], []

    @staticmethod
    def _key(command, params):
        return command, json.dumps(get_runner(command).normalize(dict(params)), sort_keys=True)

    def compute(self, command, params):
        self.asked.append(self._key(command, params))
        return {"status": "failed", "message": "recorded only"}, None

    def prefetch_points(self, command, points):
        self.prefetched += [self._key(command, p) for p in points]

    def items(self, xs, what=None):
        return list(xs)

    def _ignore(self, *a, **k):
        return None

    check = claim = save_json = _ignore


@pytest.mark.parametrize("section", ["periodic", "battery"])
def test_section_prefetches_exactly_its_runs(section):
    from rftbench.report.compute.battery import compute_battery
    from rftbench.report.compute.periodic import compute_periodic

    rec = _Recorder()
    {"periodic": compute_periodic, "battery": compute_battery}[section](rec)
    assert rec.asked and set(rec.asked) == set(rec.prefetched), section
    if section == "periodic":           # orbits, reference orbits, Floquet study, time-steppers
        commands = [c for c, _ in rec.prefetched]
        assert commands.count("periodic") >= 18 + 7 and commands.count("simulate") == 8
