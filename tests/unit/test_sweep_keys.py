"""The store never serves a stale or wrong result (issue 15, section 2).

* the code version hashes the package source: one edited byte changes it (measured in a copy
  of the package, in a subprocess, with no ``RFTBENCH_CODE_VERSION`` pin);
* keys hash the problem's content (an edited problem file is a new point) and the
  formulation's identity and source (plugins too);
* ``error``/``crashed`` records are recomputed by default (``failed`` ones are results).
"""
from __future__ import annotations

import importlib
import os
import shutil
import subprocess
import sys
from pathlib import Path

import rftbench
from rftbench.formulations.base import formulation_fingerprint
from rftbench.sweep import ResultStore, run_point
from rftbench.sweep.runners import get_runner

PKG = Path(rftbench.__file__).resolve().parent


def _version_of(root: Path) -> str:
    env = {k: v for k, v in os.environ.items() if k != "RFTBENCH_CODE_VERSION"}
    env["PYTHONPATH"] = str(root)
    out = subprocess.run([sys.executable, "-c", "from rftbench.sweep.store import code_version;"
                          "import rftbench; assert rftbench.__file__.startswith(%r);"
                          "print(code_version())" % str(root)],
                         capture_output=True, text=True, env=env, cwd=root, check=True)
    return out.stdout.strip()


def test_one_edited_source_byte_changes_the_code_version(tmp_path):
    shutil.copytree(PKG, tmp_path / "rftbench", ignore=shutil.ignore_patterns("__pycache__"))
    v1 = _version_of(tmp_path)
    assert v1 == _version_of(tmp_path)                  # deterministic
    assert "+src." in v1
    f = tmp_path / "rftbench" / "diagnostics.py"
    data = bytearray(f.read_bytes())
    i = data.rindex(b"\n")                              # flip one byte: a trailing space
    data[i:i] = b" "
    f.write_bytes(bytes(data))
    v2 = _version_of(tmp_path)
    assert v2 != v1


PROBLEM = """
[forcing]
F1 = "{a}*cos(pi*s)"
F2 = "{a}*sin(pi*s)"
[parameters]
gamma = 1.0
omega = "2*pi"
"""


def test_an_edited_problem_file_is_a_new_point(tmp_path, monkeypatch):
    monkeypatch.setenv("RFTBENCH_CODE_VERSION", "keys-test")
    from rftbench.sweep.store import code_version

    code_version.cache_clear()
    try:
        f = tmp_path / "p.toml"
        store = tmp_path / "st"
        f.write_text(PROBLEM.format(a=1.0))
        r1 = run_point("linear", {"case": str(f), "k_max": 4}, store=store)
        assert not r1.cached
        assert run_point("linear", {"case": str(f), "k_max": 4}, store=store).cached
        f.write_text(PROBLEM.format(a=3.0))               # same name, three times the forcing
        r3 = run_point("linear", {"case": str(f), "k_max": 4}, store=store)
        assert not r3.cached
        ratio = r3.result["mean_speed"] / r1.result["mean_speed"]
        assert abs(ratio - 9.0) < 1e-9 * 9              # <U> is quadratic in the amplitude
        with ResultStore(store) as st:
            assert len(st) == 2
    finally:
        code_version.cache_clear()


PLUGIN = '''
from rftbench.formulations.method_a import MethodA


class Plugin(MethodA):
    name = "plugin_{tag}"
    description = "a plugin"
    step = {step}
'''


def test_formulation_fingerprint_follows_a_plugin_source(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(tmp_path))
    mod = tmp_path / "plugin15.py"
    mod.write_text(PLUGIN.format(tag="x", step=1))
    m = importlib.import_module("plugin15")
    f1 = formulation_fingerprint(m.Plugin)
    mod.write_text(PLUGIN.format(tag="x", step=2))
    assert formulation_fingerprint(m.Plugin) != f1
    sys.modules.pop("plugin15", None)
    # and the key of a simulate point carries it
    p = get_runner("simulate").normalize({"case": "6"})
    from rftbench.formulations import get_formulation

    assert p["method_fingerprint"] == formulation_fingerprint(get_formulation("method_a"))


def test_a_formulation_edit_changes_the_simulate_key():
    from rftbench.sweep.store import point_key

    a = get_runner("simulate").normalize({"case": "6", "method": "method_a"})
    b = get_runner("simulate").normalize({"case": "6", "method": "method_a_printed"})
    assert a["method_fingerprint"] != b["method_fingerprint"]
    assert point_key("simulate", a) != point_key("simulate", dict(a, method_fingerprint="x"))
