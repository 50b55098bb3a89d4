"""Each command loads only what it needs: ``--help`` and ``--version`` without CasADi,
the solve path without python-control, matplotlib or scipy.stats until they are used.  Each
check runs in a fresh interpreter, since this test session has long loaded everything."""

import json
import subprocess
import sys

import pytest

HEAVY = ("casadi", "control", "matplotlib", "scipy.stats", "sklearn")


def loaded_after(code: str) -> set[str]:
    """The modules of :data:`HEAVY` loaded once ``code`` ran in a new interpreter."""
    probe = (f"{code}\nimport sys\n"
             f"print(' '.join(m for m in {HEAVY!r} if m in sys.modules))\n")
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return set(proc.stdout.split())


@pytest.mark.parametrize("flag", ["--help", "--version"])
def test_help_and_version_load_no_heavy_library(flag):
    code = ("import contextlib, io\nfrom seds_casadi.app.cli import main\n"
            f"with contextlib.redirect_stdout(io.StringIO()):\n    assert main([{flag!r}]) == 0")
    assert loaded_after(code) == set()


def test_the_solve_path_loads_casadi_only():
    code = ("import seds_casadi.app.pipeline, seds_casadi.app.batch, seds_casadi.fit.learn\n"
            "import seds_casadi.verification.verify")
    assert loaded_after(code) == {"casadi"}


def test_the_certificate_needs_no_python_control():
    code = ("from seds_casadi.model.zoo import random_certified\n"
            "from seds_casadi.verification.certificate import is_certified\n"
            "assert is_certified(random_certified(3, 2, seed=0), 0.0)")
    assert loaded_after(code) == set()


def test_no_report_writes_verify_json_without_matplotlib(tmp_path):
    from tests.io.test_problem_file import GOOD, write

    problem, out = write(tmp_path, GOOD), tmp_path / "run"
    code = ("import contextlib, io\nfrom seds_casadi.app.cli import main\n"
            f"assert main(['--quiet', 'solve', {str(problem)!r}, '--out', {str(out)!r}, "
            "'--no-report']) in (0, 1)")
    assert "matplotlib" not in loaded_after(code)
    assert sorted(p.name for p in out.iterdir()) == ["model.json", "solve.json", "verify.json"]
    stages = json.loads((out / "solve.json").read_text())["stage_s"]
    assert {"data", "em", "fit", "verify", "accuracy", "report"} <= set(stages)
    assert all(t >= 0 for t in stages.values()) and stages["em"] <= stages["fit"]
