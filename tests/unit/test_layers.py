"""The architecture is enforced: the import-linter contracts of pyproject.toml hold."""
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_import_contracts_hold():
    code = ("import sys; from importlinter.cli import lint_imports; "
            "sys.exit(lint_imports(config_filename=\"pyproject.toml\", no_cache=True))")
    res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert res.returncode == 0, res.stdout[-4000:] + res.stderr[-2000:]
    assert "BROKEN" not in res.stdout and res.stdout.count("KEPT") >= 4


def test_import_rftbench_is_light():
    """``import rftbench`` loads no solver: the API is re-exported lazily."""
    code = ("import sys, rftbench; heavy = [m for m in ('casadi', 'scipy', 'sympy', 'matplotlib') "
            "if m in sys.modules]; assert not heavy, heavy; rftbench.Problem; "
            "assert 'rftbench.api' in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True)
