"""Run mutmut 3 on one module of the numerical core with that module's own fast tests.

Usage (repository root, the venv active, ``pip install -e .[test,mutation]``)::

    python tests/mutation/mutation.py diagnostics            # mutate, run, print the table
    python tests/mutation/mutation.py diagnostics --before   # the same, hiding tests/unit/test_mutants_*
    python tests/mutation/mutation.py diagnostics --rerun-survivors   # after adding tests
    python tests/mutation/mutation.py diagnostics --recorded-survivors  # scores.json's, fresh folder
    python tests/mutation/mutation.py method_a --sample 80 --seed 13   # a seeded random sample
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
``--sample N --seed S`` runs only N mutants drawn by ``random.Random(S)`` from the sorted
names of all the module's mutants, records them in ``reference/mutation/samples.json`` and
prints the sample score with its 95 % Wilson interval (an estimate, not a full score).
"""
from __future__ import annotations

import argparse
import math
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
                         "tests/unit/test_mutants_linear.py",
                         "tests/unit/test_mutants_linear_optimize.py",
                         # 2026-12-17 (wt15c): helpers, accessors, result fields, boundaries
                         "tests/unit/test_mutants_linear_optimize_general.py"]),
    "formulations_base": (["rftbench/formulations/base.py"],
                          ["tests/unit/test_method_b.py",
                           "tests/properties/test_formulation_properties.py",
                           "tests/unit/test_mutants_base.py"]),
    "method_a": (["rftbench/formulations/method_a.py"],
                 ["tests/properties/test_formulation_properties.py",
                  "tests/unit/test_spectral_ct.py",
                  # 2026-12-17 (wt13d): the integrator reuse and the fixed-step path
                  "tests/unit/test_idas_reuse.py", "tests/unit/test_mutants_method_a.py"]),
    "method_b": (["rftbench/formulations/method_b.py"],
                 ["tests/unit/test_method_b.py", "tests/unit/test_mutants_method_b.py"]),
    # + the formulation's item of test_idas_reuse.py (reads the build's "integrators" cache)
    "moreau": (["rftbench/formulations/moreau.py"],
               ["tests/unit/test_moreau.py", "tests/unit/test_mutants_moreau.py",
                "tests/unit/test_idas_reuse.py::test_a_reused_integrator_repeats_a_fresh_build"
                "[moreau]"]),
    "penalty": (["rftbench/formulations/penalty.py"],
                ["tests/unit/test_penalty.py", "tests/unit/test_mutants_penalty.py",
                 "tests/unit/test_idas_reuse.py::test_a_reused_integrator_repeats_a_fresh_build"
                 "[penalty]"]),
    "spectral_ct": (["rftbench/formulations/spectral_ct.py"],
                    ["tests/unit/test_spectral_ct.py", "tests/unit/test_mutants_spectral_ct.py"]),
    # defined 2026-12-17 (wt13c); run as seeded samples on 2026-12-17 (wt13f) with the SLOW
    # lists below (the three files take 45 s wall together at load average ~4 on 2 cores)
    "optimize": (["rftbench/optimize.py"],
                 ["tests/unit/test_nlopt_work.py", "tests/unit/test_optimize_speed.py",
                  "tests/unit/test_solver_cache.py", "tests/unit/test_mutants_optimize.py",
                  # 2026-12-17 (wt15a): general tests, written for categories not samples
                  "tests/unit/test_mutants_optimize_general.py",
                  # the reduced Newton-KKT solver (session 9)
                  "tests/verification/test_optimize_reduced.py"]),
    "collocation_transcription": (["rftbench/collocation/transcription.py"],
                                  ["tests/unit/test_solver_cache.py",
                                   "tests/verification/test_collocation.py",
                                   "tests/unit/test_mutants_transcription.py",
                                   # 2026-12-17 (wt15b): the general sharpness tests
                                   "tests/unit/test_mutants_transcription_general.py"]),
    # defined 2026-12-17 (wt13f), run as seeded samples
    "collocation_floquet": (["rftbench/collocation/floquet.py"],
                            ["tests/verification/test_floquet.py",
                             "tests/unit/test_mutants_floquet.py"]),
    "collocation_problem": (["rftbench/collocation/problem.py"],
                            ["tests/verification/test_collocation.py",
                             "tests/unit/test_mutants_problem.py",
                             # 2026-12-17 (wt15b): the general sharpness tests
                             "tests/unit/test_mutants_problem_general.py"]),
    # defined 2026-12-17 (session 7): the plugin loader (entry points, provenance, warnings)
    "formulations_plugins": (["rftbench/formulations/__init__.py"],
                             ["tests/unit/test_plugins.py", "tests/unit/test_mutants_plugins.py"]),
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
    # formulations (measured 2026-12-17, load average ~5 on 2 cores, --durations): > 2 s each
    **{m: ["tests/unit/test_method_b.py::test_discrete_energy_identity_and_end_half_cells",
           "tests/unit/test_method_b.py::test_space_order",
           "tests/unit/test_spectral_ct.py::test_semicircle_relaxation_agrees_with_method_a",
           "tests/unit/test_spectral_ct.py::test_agrees_with_periodic_orbit_by_collocation",
           "tests/unit/test_moreau.py::test_battery_rejects_a_false_exactness_declaration"]
       for m in ("formulations_base", "method_a", "method_b", "moreau", "penalty",
                 "spectral_ct")},
    # optimize (measured 2026-12-17, wt13f, load average ~4 on 2 cores, --durations): the
    # tests (or their fixtures) that solve an NLP at N = K >= 12 or run the API's verification,
    # 4.6-30 s each; tests/unit/test_mutants_optimize.py does its own small solves instead
    "optimize": [
        "tests/unit/test_nlopt_work.py::test_unresolved_grid_is_not_labelled_optimal",
        "tests/unit/test_nlopt_work.py::test_cli_json_reports_the_unresolved_optimum_as_failed",
        "tests/unit/test_nlopt_work.py::test_work_section_checks_and_render",
        "tests/unit/test_optimize_speed.py::"
        "test_phase_gauge_every_step_solve_succeeded_and_fewer_iterations",
        "tests/unit/test_optimize_speed.py::test_phase_gauge_same_optimum",
        "tests/unit/test_optimize_speed.py::"
        "test_optimal_forcing_verifies_over_whole_periods_of_any_omega",
        "tests/unit/test_solver_cache.py::"
        "test_nonlinear_optimum_through_the_cache_equals_fresh_builds",
    ],
    # collocation transcription (same measurement): > 2.5 s each
    "collocation_transcription": [
        "tests/unit/test_solver_cache.py::"
        "test_nonlinear_optimum_through_the_cache_equals_fresh_builds",
        "tests/verification/test_collocation.py::test_orbit_agrees_with_time_stepper",
        "tests/verification/test_collocation.py::test_cross_check_with_time_stepper",
        "tests/verification/test_collocation.py::test_time_convergence_order",
        "tests/verification/test_collocation.py::test_space_convergence_spectral",
        "tests/verification/test_collocation.py::test_dae_matches_printed_theta_eqn_and_T_eqn",
        "tests/verification/test_collocation.py::test_reflection_reverses_speed",
    ],
    "collocation_floquet": [
        "tests/verification/test_floquet.py::test_exponent_is_even_and_quadratic_in_eps",
        "tests/verification/test_floquet.py::"
        "test_discrete_exponent_converges_to_minus_lambda1_at_order_2d_minus_1",
        "tests/verification/test_floquet.py::"
        "test_continuous_exponent_converges_under_substep_refinement_case6",
    ],
    "linear_theory": [
        "tests/properties/test_linear_properties.py::test_reflection_reverses_speed_and_keeps_work",
        "tests/properties/test_linear_properties.py::test_quadratic_scaling_in_amplitude",
        "tests/properties/test_linear_properties.py::test_time_shift_invariance",
        "tests/properties/test_linear_properties.py::"
        "test_work_positive_for_forcings_outside_the_modal_basis",
        "tests/properties/test_linear_properties.py::test_lambda_term_and_mean_speed",
    ],
}

#: problem.py: the same collocation tests, but its printed-equations test (2.7 s) stays in
SLOW["collocation_problem"] = [t for t in SLOW["collocation_transcription"][1:]
                               if "test_dae_matches_printed" not in t]
#: the plugin loader: the battery on the example plugins (15.6 s) and the spawned-pool test (a
#: subprocess imports the package without mutmut's set-up)
SLOW["formulations_plugins"] = [
    "tests/unit/test_plugins.py::test_example_plugin_passes_and_broken_fails_the_battery",
    "tests/unit/test_plugins.py::test_plugin_in_spawned_pool_workers"]

#: module -> tests left out of a rerun of survivors only: the survivors already survived them
#: in the recorded run (hypothesis property files, minutes per mutant on the loaded machine)
RERUN_SKIP: dict[str, list[str]] = {
    "diagnostics": ["tests/properties/test_diagnostics_properties.py"],
    "store": ["tests/properties/test_store_properties.py"],
    "linear_theory": ["tests/unit/test_linear_theory.py",
                      "tests/properties/test_linear_properties.py"],
    "linear_optimize": ["tests/unit/test_linear_optimize.py"],
    "method_b": ["tests/unit/test_method_b.py"],
    "spectral_ct": ["tests/unit/test_spectral_ct.py"],
    "optimize": ["tests/unit/test_nlopt_work.py", "tests/unit/test_optimize_speed.py",
                 "tests/unit/test_solver_cache.py"],
    "collocation_transcription": ["tests/unit/test_solver_cache.py",
                                  "tests/verification/test_collocation.py"],
    "collocation_floquet": ["tests/verification/test_floquet.py"],
    "collocation_problem": ["tests/verification/test_collocation.py"],
}

#: module -> mutmut's ``process_isolation``.  Its default, "fork", forks every mutant's test
#: run from the main process, which has run the whole selection once in-process for the stats:
#: module-level caches filled there (the formulations' ``_BUILD_CACHE`` of symbolic builds and
#: IDAS integrators, keyed by N, gamma, forcing, ...) are inherited, so a mutant of a cached
#: builder (``_new_build``) is never executed by a test whose key the stats run built, and
#: survives.  Measured 2026-12-17 (wt13e, penalty, seed-13 sample of 60, pre-existing tests):
#: "fork" 22 killed / 38 survived, all 29 sampled ``_new_build`` mutants among the survivors
#: (``V = None`` too); "forkserver" forks from a server that has only collected the tests.
#: 2026-12-17 (wt13g, the seed-14 samples): optimize (``_NLP_CACHE``, the ``lru_cache`` of
#: its functions) and the collocation modules (``_TRANSCRIPTIONS``, ``collocation_method``'s
#: ``lru_cache``: a cached transcription holds the residual and Jacobian built by
#: problem.py/transcription.py code) keep caches the stats run fills: "forkserver" too; and
#: formulations_base, whose selection runs the formulations through their build caches, and
#: linear_optimize (its ``lru_cache``'d IPOPT builds and closed-form optima).
ISOLATION: dict[str, str] = {"moreau": "forkserver", "penalty": "forkserver",
                             **{m: "forkserver" for m in ("optimize", "collocation_transcription",
                                                          "collocation_floquet",
                                                          "collocation_problem",
                                                          # the formulations' _BUILD_CACHEs
                                                          # (lru_get) hold builds made with
                                                          # base.py's helpers
                                                          "formulations_base",
                                                          # lru_cache'd _solver and
                                                          # norm_constrained_optima
                                                          "linear_optimize")}}

#: module -> folders besides rftbench/ and tests/ its selection reads (copied into the work
#: folder and, through mutmut's ``also_copy``, into its ``mutants/``): test_plugins.py puts
#: the example plugin's source on sys.path
ALSO_COPY: dict[str, list[str]] = {"formulations_plugins": ["examples/plugin"]}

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
            f"pytest_add_cli_args_test_selection = {_toml_list(tests)}\n"
            + (f'process_isolation = "{ISOLATION[module]}"\n' if module in ISOLATION else "")
            + (f"also_copy = {_toml_list(ALSO_COPY[module])}\n" if module in ALSO_COPY else ""))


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
    for extra in ALSO_COPY.get(module, []):
        shutil.copytree(ROOT / extra, work / extra, dirs_exist_ok=True, ignore=ignore)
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
    folder's (whose other verdicts stand); returns how many were copied.  A survivor that no
    test of the rerun selection reaches stays a survivor (its tests are in
    :data:`RERUN_SKIP`), not "no tests"."""
    import json

    names, n = set(names), 0
    for meta in sorted((rerun / "mutants").rglob("*.py.meta")):
        target = work / "mutants" / meta.relative_to(rerun / "mutants")
        if not target.exists():
            continue
        new, old = json.loads(meta.read_text()), json.loads(target.read_text())
        for name, code in new["exit_code_by_key"].items():
            if code in (5, 33) and old["exit_code_by_key"].get(name) == 0:
                continue      # "no tests" here: the tests that reach it are in RERUN_SKIP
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


_GENERATE = """
import os, re, shutil, sys, tempfile
from pathlib import Path
from mutmut.__main__ import create_mutants_for_file   # reads the work folder's configuration
src = Path(sys.argv[1])
with tempfile.TemporaryDirectory() as tmp:        # mutmut writes mutants/<src>.meta under cwd
    (Path(tmp) / src).parent.mkdir(parents=True)
    (Path(tmp) / "mutants" / src).parent.mkdir(parents=True)
    shutil.copy2(src, Path(tmp) / src)
    os.chdir(tmp)
    res = create_mutants_for_file(src, Path("mutants") / src)
    if res.error:
        raise res.error
    text = (Path("mutants") / src).read_text()
    os.chdir("/")
for name in re.findall(r"^[ \\t]*def (x\\S*?__mutmut_\\d+)\\(", text, re.M):
    print(name)
"""


def mutant_names(module: str, work: Path) -> list[str]:
    """Every mutant name of ``module`` (its one file), sorted: mutmut 3 generates the mutated
    file into a scratch folder (``work`` holds the configuration); the names are mutmut's
    deterministic ``<dotted module>.x<function>__mutmut_<n>``."""
    (path,) = MODULES[module][0]
    dotted = path[:-len(".py")].replace("/", ".")
    if dotted.endswith(".__init__"):            # a package's own file: mutmut names it so
        dotted = dotted[:-len(".__init__")]
    out = subprocess.run([sys.executable, "-c", _GENERATE, path], cwd=work, check=True,
                         capture_output=True, text=True).stdout
    return sorted(f"{dotted}.{n}" for n in out.split())


def sample_names(names: list[str], size: int, seed: int) -> list[str]:
    """``size`` names drawn without replacement by ``random.Random(seed)`` from the sorted
    ``names`` (all of them if there are fewer), returned sorted."""
    import random

    pool = sorted(names)
    return sorted(random.Random(seed).sample(pool, min(size, len(pool))))


def wilson_interval(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    r"""95 % Wilson score interval of a binomial proportion :math:`k/n`:
    :math:`\frac{\hat p+z^2/2n \pm z\sqrt{\hat p(1-\hat p)/n+z^2/4n^2}}{1+z^2/n}`."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def record_sample(module: str, seed: int, population: int, names: list[str]) -> Path:
    """Write the drawn sample to ``reference/mutation/samples.json`` (module -> seed,
    population, names), so that the sample can be rerun and checked."""
    import json

    path = ROOT / "reference" / "mutation" / "samples.json"
    data = json.loads(path.read_text()) if path.exists() else {}
    data[module] = {"seed": seed, "population": population, "size": len(names),
                    "files": MODULES[module][0], "names": names}
    path.write_text(json.dumps(data, indent=1, sort_keys=True, ensure_ascii=False) + "\n")
    return path


def sample_score(work: Path, names) -> dict:
    """Verdicts of the sampled ``names`` in ``work/mutants`` and the sample score with its
    Wilson interval (accepted equivalents left out, as in the full score)."""
    import json

    sys.path.insert(0, str(ROOT / "tests" / "mutation"))
    from mutation_summary import _STATUS

    names, eq, counts = set(names), accepted_equivalents(), {}
    for meta in (work / "mutants").rglob("*.py.meta"):
        for name, code in json.loads(meta.read_text())["exit_code_by_key"].items():
            if name in names:
                st = _STATUS.get(code, "suspicious")
                st = "equivalent" if st == "survived" and name in eq else st
                counts[st] = counts.get(st, 0) + 1
    caught = counts.get("killed", 0) + counts.get("timeout", 0)
    n = caught + counts.get("survived", 0) + counts.get("no tests", 0)
    lo, hi = wilson_interval(caught, n)
    return {"counts": counts, "score": caught / n if n else None, "wilson95": [lo, hi]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("module", nargs="?", choices=sorted(MODULES))
    ap.add_argument("--before", action="store_true",
                    help="hide the module's tests/unit/test_mutants_*.py")
    ap.add_argument("--rerun-survivors", action="store_true")
    ap.add_argument("--recorded-survivors", action="store_true",
                    help="rerun the survivors scores.json records (fresh work folder)")
    ap.add_argument("--sample", type=int, metavar="N",
                    help="run a seeded random sample of N of the module's mutants")
    ap.add_argument("--seed", type=int, default=13, help="seed of --sample (default 13)")
    ap.add_argument("--max-children", type=int, default=2)
    ap.add_argument("--list", action="store_true")
    a = ap.parse_args(argv)
    if a.list or not a.module:
        for m, (files, tests) in MODULES.items():
            print(f"{m:18s} {' '.join(files)}  <-  {' '.join(tests)}")
        return 0
    if a.sample:
        work = prepare(a.module, a.before)
        population = mutant_names(a.module, work)
        names = sample_names(population, a.sample, a.seed)
        print(f"sample of {len(names)} of {len(population)} mutants (seed {a.seed}) recorded in "
              f"{record_sample(a.module, a.seed, len(population), names)}")
        env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
        env["CI"] = "true"
        subprocess.run([sys.executable, "-m", "mutmut", "run", "--max-children",
                        str(a.max_children), *names], cwd=work, env=env, check=False)
        res = sample_score(work, names)
        print(f"sample verdicts {res['counts']}; sample score {res['score']}, 95 % Wilson "
              f"interval {res['wilson95']} (an estimate, not the module's full score)")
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
