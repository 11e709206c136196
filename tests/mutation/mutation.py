"""Run mutmut 3 on one module of the numerical core with that module's own fast tests.

Usage (repository root, the venv active, ``pip install -e .[test,mutation]``)::

    python tests/mutation/mutation.py diagnostics            # mutate, run, print the table
    python tests/mutation/mutation.py diagnostics --before   # the same, hiding tests/unit/test_mutants_*
    python tests/mutation/mutation.py diagnostics --rerun-survivors   # after adding tests
    python tests/mutation/mutation.py diagnostics --recorded-survivors  # scores.json's, fresh folder
    python tests/mutation/mutation.py --list

Each module gets a work folder ``mutants-work/<module>/`` (git-ignored) holding a copy of
``rftbench/``, ``tests/`` and a ``pyproject.toml`` whose ``[tool.mutmut]`` section mutates only
that module and selects only its tests (:data:`MODULES`); mutmut then keeps its state in
``mutants-work/<module>/mutants/`` and resumes there.  One module at a time keeps the clean
stats run and every mutant's test set small (the whole-package selection took minutes per
slow mutant on a loaded 2-core machine).  CI=true selects hypothesis' derandomised profile.

``--before`` replaces the sharper test file of the module (``tests/unit/test_mutants_*.py``)
by an empty module of the same name, so that the score of the pre-existing tests is measured
with the same test selection.  ``--rerun-survivors`` re-runs the surviving mutants that are
not accepted equivalents in ``mutants-work/<module>-rerun``, whose selection leaves out
:data:`RERUN_SKIP` (tests the survivors already survived: on a 2-core machine shared by other
sessions a survivor otherwise costs its whole test subset again), and copies their verdicts
into ``mutants-work/<module>``.  ``--recorded-survivors`` does the same for the survivors
``reference/mutation/scores.json`` records (a fresh clone has no ``mutants-work``).
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

#: module -> (files to mutate, test files run against its mutants)
MODULES: dict[str, tuple[list[str], list[str]]] = {
    "diagnostics": (["rftbench/diagnostics.py"],
                    ["tests/unit/test_diagnostics.py",
                     "tests/properties/test_diagnostics_properties.py",
                     "tests/unit/test_mutants_diagnostics.py"]),
    "model": (["rftbench/model.py"],
              ["tests/unit/test_model.py", "tests/unit/test_mutants_model.py"]),
    "store": (["rftbench/sweep/store.py"],
              ["tests/unit/test_sweep_store.py", "tests/unit/test_sweep_keys.py",
               "tests/properties/test_store_properties.py",
               "tests/unit/test_mutants_store.py"]),
    "linear_theory": (["rftbench/linear/theory.py"],
                      ["tests/unit/test_linear_theory.py",
                       "tests/properties/test_linear_properties.py",
                       "tests/unit/test_mutants_linear.py"]),
    "linear_optimize": (["rftbench/linear/optimize.py"],
                        ["tests/unit/test_linear_optimize.py",
                         "tests/unit/test_mutants_linear.py"]),
    "formulations_base": (["rftbench/formulations/base.py"],
                          ["tests/unit/test_method_b.py",
                           "tests/properties/test_formulation_properties.py"]),
    "method_a": (["rftbench/formulations/method_a.py"],
                 ["tests/properties/test_formulation_properties.py",
                  "tests/unit/test_spectral_ct.py"]),
    "method_b": (["rftbench/formulations/method_b.py"], ["tests/unit/test_method_b.py"]),
}

#: tests that run the package in a subprocess: a subprocess imports the package without
#: mutmut's trampoline set-up (the source-byte test then fails on every mutant; the SIGKILL
#: test imports the installed tree, not the mutant, and depends on timing)
DESELECT = ["tests/unit/test_sweep_keys.py::test_one_edited_source_byte_changes_the_code_version",
            "tests/unit/test_sweep_store.py::test_sigkill_during_writes_leaves_only_complete_records"]

#: module -> slow tests trimmed from that module's per-mutant subset (each took > 5 s alone on
#: an idle core, hypothesis property tests under the CI profile; measured with ``--durations``
#: on 2026-12-17).  Their properties stay in CI; a survivor is checked against them by hand
#: before it is listed as equivalent.
SLOW: dict[str, list[str]] = {
    "linear_theory": [
        "tests/properties/test_linear_properties.py::test_reflection_reverses_speed_and_keeps_work",
        "tests/properties/test_linear_properties.py::test_quadratic_scaling_in_amplitude",
        "tests/properties/test_linear_properties.py::test_time_shift_invariance",
        "tests/properties/test_linear_properties.py::"
        "test_work_positive_for_forcings_outside_the_modal_basis",
        "tests/properties/test_linear_properties.py::test_lambda_term_and_mean_speed",
    ],
}

#: module -> tests left out of a rerun of survivors only: the survivors already survived them
#: in the recorded run (hypothesis property files, minutes per mutant on the loaded machine)
RERUN_SKIP: dict[str, list[str]] = {
    "diagnostics": ["tests/properties/test_diagnostics_properties.py"],
    "store": ["tests/properties/test_store_properties.py"],
    "linear_theory": ["tests/unit/test_linear_theory.py",
                      "tests/properties/test_linear_properties.py"],
    "linear_optimize": ["tests/unit/test_linear_optimize.py"],
}

PYTEST_ARGS = ["-p", "no:cacheprovider", "--benchmark-disable", "-q", "-x"]


def _toml_list(items) -> str:
    return "[" + ", ".join(f'"{x}"' for x in items) + "]"


def mutmut_section(module: str, rerun: bool = False) -> str:
    """The ``[tool.mutmut]`` section of a module's work folder (``rerun``: survivors only,
    without :data:`RERUN_SKIP`)."""
    files, tests = MODULES[module]
    skip = DESELECT + SLOW.get(module, []) + (RERUN_SKIP.get(module, []) if rerun else [])
    args = PYTEST_ARGS + [a for d in skip for a in ("--deselect", d)]
    return ("[tool.mutmut]\n"
            'source_paths = ["rftbench/"]\n'
            f"only_mutate = {_toml_list(files)}\n"
            f"pytest_add_cli_args = {_toml_list(args)}\n"
            f"pytest_add_cli_args_test_selection = {_toml_list(tests)}\n")


def prepare(module: str, before: bool = False, rerun: bool = False) -> Path:
    """Create or refresh ``mutants-work/<module>`` (copies keep mtimes, so mutmut does not
    regenerate unchanged mutants); ``rerun``: ``mutants-work/<module>-rerun``, whose selection
    leaves out :data:`RERUN_SKIP` (a changed pytest selection makes mutmut reset every result
    of a folder, so a rerun with another selection gets its own)."""
    work = ROOT / "mutants-work" / (module + ("-rerun" if rerun else ""))
    work.mkdir(parents=True, exist_ok=True)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    shutil.copytree(ROOT / "rftbench", work / "rftbench", dirs_exist_ok=True, ignore=ignore)
    shutil.copytree(ROOT / "tests", work / "tests", dirs_exist_ok=True, ignore=ignore)
    if before:
        for t in MODULES[module][1]:
            if Path(t).name.startswith("test_mutants_"):
                (work / t).write_text('"""Hidden for the --before run."""\n')
    text = (ROOT / "pyproject.toml").read_text()
    text = re.sub(r"(?ms)^\[tool\.mutmut\].*?(?=^\[|\Z)", "", text)
    (work / "pyproject.toml").write_text(text.rstrip() + "\n\n" + mutmut_section(module, rerun))
    return work


def survivors(work: Path) -> list[str]:
    """Names of the surviving mutants recorded in ``work/mutants``."""
    sys.path.insert(0, str(ROOT / "tests" / "mutation"))
    from mutation_summary import collect

    res = collect(work / "mutants")
    return [n for names in res["survivors"].values() for n in names]


def accepted_equivalents() -> set[str]:
    """Names listed in ``reference/mutation/equivalents.json`` (not rerun: their reason
    stands whatever the tests)."""
    import json

    path = ROOT / "reference" / "mutation" / "equivalents.json"
    return set(json.loads(path.read_text())["equivalents"]) if path.exists() else set()


def merge_rerun(work: Path, rerun: Path, names) -> int:
    """Copy the verdicts of ``names`` from the rerun folder's ``.meta`` files into the work
    folder's (whose other verdicts stand); returns how many were copied."""
    import json

    names, n = set(names), 0
    for meta in sorted((rerun / "mutants").rglob("*.py.meta")):
        target = work / "mutants" / meta.relative_to(rerun / "mutants")
        if not target.exists():
            continue
        new, old = json.loads(meta.read_text()), json.loads(target.read_text())
        for name, code in new["exit_code_by_key"].items():
            if name in names and code is not None:
                old["exit_code_by_key"][name] = code
                n += 1
        target.write_text(json.dumps(old, indent=4))
    return n


def recorded_survivors(module: str) -> list[str]:
    """The survivors ``reference/mutation/scores.json`` records for ``module`` (its
    ``remaining_survivors``), for a rerun in a fresh work folder: mutmut 3 numbers the mutants
    of a function deterministically, so the names hold while the module's source is unchanged
    since the recorded run (check ``git log`` of the module against the scores' commit)."""
    import json

    dotted = MODULES[module][0][0][:-len(".py")].replace("/", ".")
    scores = json.loads((ROOT / "reference" / "mutation" / "scores.json").read_text())
    return list(scores["modules"][dotted].get("remaining_survivors", []))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("module", nargs="?", choices=sorted(MODULES))
    ap.add_argument("--before", action="store_true",
                    help="hide the module's tests/unit/test_mutants_*.py")
    ap.add_argument("--rerun-survivors", action="store_true")
    ap.add_argument("--recorded-survivors", action="store_true",
                    help="rerun the survivors scores.json records (fresh work folder)")
    ap.add_argument("--max-children", type=int, default=2)
    ap.add_argument("--list", action="store_true")
    a = ap.parse_args(argv)
    if a.list or not a.module:
        for m, (files, tests) in MODULES.items():
            print(f"{m:18s} {' '.join(files)}  <-  {' '.join(tests)}")
        return 0
    rerun = a.rerun_survivors or a.recorded_survivors
    work = ROOT / "mutants-work" / a.module if rerun else prepare(a.module, a.before)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["CI"] = "true"
    names = (survivors(work) if a.rerun_survivors
             else recorded_survivors(a.module) if a.recorded_survivors else [])
    names = [n for n in names if n not in accepted_equivalents()]
    if rerun and not names:
        print("no survivors to rerun")
    else:
        folder = prepare(a.module, rerun=True) if rerun else work
        cmd = [sys.executable, "-m", "mutmut", "run", "--max-children", str(a.max_children),
               *names]
        subprocess.run(cmd, cwd=folder, env=env, check=False)
        if a.rerun_survivors:
            print(f"merged {merge_rerun(work, folder, names)} verdicts into {work}")
        elif a.recorded_survivors:
            work = folder
    subprocess.run([sys.executable, str(ROOT / "tests" / "mutation" / "mutation_summary.py"),
                    "--root", str(work / "mutants"),
                    "--equivalents", str(ROOT / "reference" / "mutation" / "equivalents.json")],
                   check=False)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
