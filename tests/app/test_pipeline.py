import json
import subprocess
import sys
from pathlib import Path

import pytest

from seds_casadi.app.cli import main
from tests.io.test_problem_file import GOOD, write

ROOT = Path(__file__).resolve().parents[2]
RUN_FILES = ("model.json", "solve.json", "verify.json", "report.md", "report.html", "ipopt.log")

SEDS_PROBLEM = GOOD.replace('kind = "em"', 'kind = "likelihood"').replace(
    "n_components = 3", "n_components = 2") + """
[constraints]
margin = 0.01
[solver]
name = "ipopt"
"""


def run_cli(*argv):
    return subprocess.run([sys.executable, "-m", "seds_casadi.app.cli", *argv], capture_output=True,
                          text=True, timeout=600)


def test_solve_writes_every_file_of_the_run_folder(tmp_path):
    problem = write(tmp_path, SEDS_PROBLEM)
    out = tmp_path / "run"
    proc = run_cli("solve", str(problem), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    for name in RUN_FILES:
        assert (out / name).is_file(), name
    assert "EXIT" in (out / "ipopt.log").read_text()
    solve = json.loads((out / "solve.json").read_text())
    assert solve["status"] == "optimal"
    assert solve["selection"]["n_components"] == 2
    assert json.loads((out / "verify.json").read_text())["certified"] is True
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".run-")]  # staging removed
    assert "[seds-casadi]" in proc.stderr  # progress lines


def test_forced_iteration_limit_exits_2_and_still_writes_a_feasible_model(tmp_path):
    problem = write(tmp_path, SEDS_PROBLEM + "[solver.ipopt]\nmax_iter = 1\n")
    out = tmp_path / "run"
    proc = run_cli("solve", str(problem), "--out", str(out))
    assert proc.returncode == 2, proc.stderr
    model = json.loads((out / "model.json").read_text())
    assert "best feasible" in model["meta"]["warning"]
    verify = json.loads((out / "verify.json").read_text())
    assert verify["certified"] is True
    solve = json.loads((out / "solve.json").read_text())
    assert solve["status"] == "user_limit" and solve["exit_code"] == 2
    assert solve["error"] == verify["error"]
    assert solve["error"]["code"] == 2 and solve["error"]["stage"] == "solve"
    assert "best feasible" in solve["error"]["message"]


def test_strict_accepts_optimal_only_and_writes_nothing(tmp_path, capsys):
    problem = write(tmp_path, SEDS_PROBLEM.replace('name = "ipopt"', 'name = "ipopt"\nstrict = true')
                    + "[solver.ipopt]\nmax_iter = 1\n")
    assert main(["solve", str(problem), "--out", str(tmp_path / "run")]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("seds-casadi: error")]
    assert err == ["seds-casadi: error: solver status user_limit (Maximum_Iterations_Exceeded) and "
                   "strict = true (which accepts 'optimal' only)"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.toml"]


def test_v1_problem_file_still_solves_unchanged(tmp_path):
    out = tmp_path / "gmr"
    proc = run_cli("solve", str(ROOT / "problems" / "lasa_angle_gmr.toml"), "--out", str(out))
    assert proc.returncode in (0, 1), proc.stderr  # GMR: solved, certified or not
    assert json.loads((out / "solve.json").read_text())["objective"] == "em"


def test_em_with_solver_section_is_rejected(tmp_path, capsys):
    problem = write(tmp_path, GOOD + "[solver]\nname = \"sqp\"\n")
    assert main(["solve", str(problem), "--out", str(tmp_path / "x")]) == 3
    assert "takes no [constraints] or [solver]" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.parametrize("problem", sorted((ROOT / "problems").glob("*.toml")),
                         ids=lambda p: p.stem)
def test_bundled_problems_solve(tmp_path, problem):
    """Every shipped problem file runs; every SEDS one ends "optimal" (the GMR one has no
    certificate: exit 1 is its honest verdict)."""
    out = tmp_path / problem.stem
    proc = run_cli("solve", str(problem), "--out", str(out))
    expected = (0, 1) if "gmr" in problem.stem else (0,)
    assert proc.returncode in expected, (problem.name, proc.stderr)
    if "gmr" not in problem.stem:
        assert json.loads((out / "solve.json").read_text())["status"] == "optimal", problem.name


def test_k_range_reports_the_bic_curve(tmp_path):
    problem = write(tmp_path, SEDS_PROBLEM.replace("n_components = 2", "k_range = [1, 3]"))
    out = tmp_path / "run"
    proc = run_cli("solve", str(problem), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    sel = json.loads((out / "solve.json").read_text())["selection"]
    assert sel["bic_source"] == "seds-likelihood" and set(sel["bic"]) == {"1", "2", "3"}
    finite = {int(k): v for k, v in sel["bic"].items() if v is not None}
    assert sel["n_components"] == min(finite, key=finite.get)
    report = (out / "report.md").read_text()
    assert "## Training" in report and "BIC (eq. 22)" in report
    assert "K sweep: K=3 (3/3)" in proc.stderr


@pytest.mark.slow
def test_same_problem_file_gives_the_same_solve_twice(tmp_path):
    """Determinism under the stated settings (serial, the same JIT setting, the same versions)."""
    problem = ROOT / "problems" / "lasa_angle.toml"
    records = []
    for name in ("a", "b"):
        proc = run_cli("solve", str(problem), "--out", str(tmp_path / name), "--quiet")
        assert proc.returncode == 0, proc.stderr
        records.append(json.loads((tmp_path / name / "solve.json").read_text()))
    assert records[0]["iterations"] == records[1]["iterations"]
    assert abs(records[0]["objective_value"] - records[1]["objective_value"]) <= 1e-8
