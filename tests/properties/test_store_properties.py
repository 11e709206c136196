"""Store keys (:mod:`rftbench.sweep.store`): a parameter point has one key.

Through the runner's canonical form (:meth:`rftbench.sweep.runners.Runner.normalize`, what the
sweep hashes): the same parameters given in any order, with numpy or Python numbers, ints for
floats and tuples for lists, or with defaults spelled out, give one ``point_key``; parameters
that differ (any value, or the command) never share one.  ``record_key`` separates code
versions.  Uses the ``_selftest`` runner (no problem fingerprint: pure parameter hashing).
"""
import numpy as np
from hypothesis import given, settings, strategies as st

from rftbench.sweep.runners import get_runner
from rftbench.sweep.store import point_key, record_key

RUNNER = get_runner("_selftest")
DEFAULTS = {p.name: p.default for p in RUNNER.params}

points = st.fixed_dictionaries({}, optional={
    "x": st.floats(-1e6, 1e6, allow_nan=False).filter(lambda v: v != 0.0),
    "seed": st.integers(1, 2**31),
    "work": st.integers(1, 1000),
    "sleep": st.floats(1e-3, 1.0),
    "size": st.integers(0, 8).filter(lambda v: v != 4),
    "mode": st.sampled_from(["fail", "raise", "crash"]),
    "chatter": st.just(True),
})


def _key(params):
    return point_key("_selftest", RUNNER.normalize(params))


def _respell(params, data):
    """The same point, differently written: shuffled order, numpy/int types, defaults."""
    out = {}
    for k, v in params.items():
        if isinstance(v, bool):
            out[k] = data.draw(st.sampled_from([v, np.bool_(v)]))
        elif isinstance(v, int):
            out[k] = data.draw(st.sampled_from([v, np.int64(v), float(v)]))
        elif isinstance(v, float):
            choices = [v, np.float64(v)] + ([int(v)] if v.is_integer() else [])
            out[k] = data.draw(st.sampled_from(choices))
        else:
            out[k] = v
    for k in data.draw(st.lists(st.sampled_from(sorted(DEFAULTS)), unique=True)):
        out.setdefault(k, DEFAULTS[k])
    keys = data.draw(st.permutations(sorted(out)))
    return {k: out[k] for k in keys}


@settings(max_examples=200)
@given(points, st.data())
def test_equal_points_share_one_key(params, data):
    assert _key(_respell(params, data)) == _key(params)


@settings(max_examples=200)
@given(points, points)
def test_different_points_never_collide(a, b):
    ca, cb = RUNNER.normalize(a), RUNNER.normalize(b)
    assert (_key(a) == _key(b)) == (ca == cb)


@settings(max_examples=50)
@given(points, st.text(min_size=1, max_size=20), st.text(min_size=1, max_size=20))
def test_command_and_code_version_separate_records(params, v1, v2):
    canon = RUNNER.normalize(params)
    assert point_key("_selftest", canon) != point_key("simulate", canon)
    pk = point_key("_selftest", canon)
    assert (record_key(pk, v1) == record_key(pk, v2)) == (v1 == v2)
