import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from seds_casadi.app.cli import main
from tests.io.test_problem_file import GOOD, write


def test_bad_problem_file_exits_3_with_one_line_and_writes_nothing(tmp_path, capsys):
    path = write(tmp_path, GOOD.replace("n_components", "n_compnents"))
    out = tmp_path / "run"
    code = main(["solve", str(path), "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 3
    assert err[-1].startswith("seds-casadi: error:") and "did you mean 'n_components'" in err[-1]
    assert "Traceback" not in "\n".join(err)
    assert not out.exists()


@pytest.mark.parametrize("argv", [[], ["solve"], ["nonsense"]])
def test_usage_errors_exit_3(argv, capsys):
    assert main(argv) == 3
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("seds-casadi: error: ") and "--help" in err[0]


def test_malformed_model_file_exits_3(tmp_path, capsys):
    path = tmp_path / "m.json"
    path.write_text(json.dumps({"format": "seds-casadi/model@1", "dim": 2}))
    assert main(["verify", str(path), "--out", str(tmp_path / "v")]) == 3
    assert "missing field" in capsys.readouterr().err


def test_solve_em_writes_run_folder(tmp_path):
    problem = write(tmp_path, GOOD)
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "seds_casadi.app.cli", "solve", str(problem),
                           "--out", str(out)], capture_output=True, text=True, timeout=300)
    # unconstrained GMR is rarely certified: 1 (not certified) or 0, never a crash
    assert proc.returncode in (0, 1), proc.stderr
    assert "Traceback" not in proc.stderr
    for name in ("model.json", "solve.json", "verify.json", "report.md", "report.html"):
        assert (out / name).is_file(), name
    solve = json.loads((out / "solve.json").read_text())
    assert solve["objective"] == "em" and solve["n_components"] == 3
    assert solve["versions"]["casadi"]
    verify = json.loads((out / "verify.json").read_text())
    model = json.loads((out / "model.json").read_text())
    assert model["meta"]["verification"] == solve["verification"]
    assert (proc.returncode == 0) == bool(verify["certified"])
    assert solve["exit_code"] == proc.returncode and solve["error"] is None and verify["error"] is None
    _check_accuracy_everywhere(proc.stdout, out, solve, verify)


def _check_accuracy_everywhere(stdout: str, out: Path, solve: dict, verify: dict) -> None:
    """One row per demo (LASA Sine: 7) in solve.json, verify.json, the console and both reports."""
    rows = solve["accuracy"]["rows"]
    assert [r["demo"] for r in rows] == list(range(7))
    assert solve["accuracy"] == verify["accuracy"]
    pooled = solve["accuracy"]["all"]
    for key in ("eq23", "velocity_rmse", "dtw", "swept_area", "final_distance"):
        assert all(r[key] >= 0 for r in rows) and pooled[key] >= 0, key
    # the console summary: a title, a header, one line per demo and the pooled row
    table = stdout[stdout.index("Accuracy on the training demos:"):].splitlines()
    assert table[1].split()[:3] == ["demo", "samples", "eq."] and len(table) == 1 + 1 + 7 + 1
    assert table[-1].split()[0] == "all"
    assert float(table[-1].split()[2]) == pytest.approx(pooled["eq23"], rel=1e-3)
    md = (out / "report.md").read_text()
    assert "## Accuracy" in md and md.count("\n| ") >= 9
    assert "<h2>Accuracy</h2>" in (out / "report.html").read_text()


def test_version_and_help(capsys):
    from seds_casadi import __version__

    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"seds-casadi {__version__}"
    for argv in (["--help"], ["solve", "--help"], ["batch", "--help"]):
        assert main(argv) == 0
        text = capsys.readouterr().out
        assert "exit codes:" in text and "``" not in text and ":class:" not in text
        for code in ("0 ", "1 ", "2 ", "3 ", "4 ", "130"):
            assert f"\n  {code}" in text, (argv, code)


@pytest.mark.parametrize("where", [0, 1, 4])
def test_debug_is_accepted_anywhere(tmp_path, capsys, where):
    path = write(tmp_path, GOOD.replace("n_components = 3", "n_components = 0"))
    argv = ["solve", str(path), "--out", str(tmp_path / "run")]
    argv.insert(where, "--debug")
    assert main(argv) == 3
    err = capsys.readouterr().err
    assert "Traceback" in err and err.strip().splitlines()[-1].startswith("seds-casadi: error:")


def _verify_ce(tmp_path, *extra):
    from seds_casadi.model.zoo import counterexample

    counterexample().save(tmp_path / "ce.json")
    return main(["verify", str(tmp_path / "ce.json"), "--out", str(tmp_path / "v"), *extra])


def _first_error_line(capsys) -> str:
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("seds-casadi: error:")]
    assert len(lines) == 1
    return lines[0]


def test_internal_error_exits_4_and_keeps_the_traceback(tmp_path, capsys, monkeypatch):
    from seds_casadi.app import verify_command

    def broken(*args, **kwargs):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(verify_command, "write_report", broken)
    assert _verify_ce(tmp_path) == 4
    err = capsys.readouterr().err
    assert "Traceback" not in err
    line = err.strip().splitlines()[-1]
    m = re.fullmatch(r"seds-casadi: error: internal error, a bug in seds-casadi: ZeroDivisionError: "
                     r"a bug; traceback written to (.*error\.log)", line)
    assert m, line
    log = Path(m.group(1))
    assert log.parent.parent == tmp_path and log.parent.name.startswith(".v-")  # the kept stage
    text = log.read_text()
    assert "stage 'report'" in text and "Traceback" in text and "ZeroDivisionError: a bug" in text
    assert not (tmp_path / "v").exists()


def test_interrupt_exits_130_and_writes_nothing(tmp_path, capsys, monkeypatch):
    from seds_casadi.app import verify_command

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(verify_command, "write_report", interrupted)
    assert _verify_ce(tmp_path) == 130
    assert capsys.readouterr().err.strip().splitlines()[-1] == "seds-casadi: interrupted"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ce.json"]


def test_warnings_are_one_line_each(tmp_path, capsys):
    import numpy as np

    from seds_casadi.model.zoo import random_certified

    random_certified(2, 2, seed=0).save(tmp_path / "m.json")
    t = np.linspace(0.0, 1.0, 40)[:, None]
    # both demos stop short of the model's attractor at the origin
    np.savez(tmp_path / "d.npz", pos_0=np.hstack([4 - 2 * t, 1 + 0 * t]),
             pos_1=np.hstack([1 + 0 * t, 4 - 2 * t]))
    code = main(["verify", str(tmp_path / "m.json"), "--data", str(tmp_path / "d.npz"),
                 "--out", str(tmp_path / "v")])
    assert code in (0, 1)
    err = capsys.readouterr().err.splitlines()
    warn = [ln for ln in err if ln.startswith("seds-casadi: warning: ")]
    assert not any("Warning" in ln for ln in err)  # no class names, no source lines
    data = [ln for ln in warn if "the target used is" in ln]
    assert len(data) == 1 and "the target used is [0. 0.] (given)" in data[0] and "target = [...]" in data[0]
    # the model is not this data's: the reproduction verdict says so, once per finding
    assert any("reproduction poor on demos" in ln for ln in warn)
    assert len(warn) == len(set(warn))


def test_sigterm_during_solve_exits_130_and_leaves_nothing(tmp_path):
    """SIGTERM once the data are loaded (the progress line says so): the fit of three MSE starts
    is under way, however fast the machine is."""
    import signal
    import time

    problem = Path(__file__).resolve().parents[2] / "problems" / "lasa_sine_mse.toml"
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "seds_casadi.app.cli", "solve", str(problem),
                             "--out", str(out)], stderr=subprocess.PIPE, text=True)
    lines = []
    for line in proc.stderr:  # the first progress line comes before EM, the build and the solves
        lines.append(line)
        if line.startswith("[seds-casadi] data "):
            break
    proc.send_signal(signal.SIGTERM)
    t0 = time.perf_counter()
    err = "".join(lines) + proc.communicate(timeout=60)[1]
    assert proc.returncode == 130, err
    assert time.perf_counter() - t0 < 20
    assert err.strip().splitlines()[-1] == "seds-casadi: interrupted"
    assert not out.exists() and not list(tmp_path.iterdir())  # no staging folder either


def test_quiet_silences_progress_lines(tmp_path):
    problem = write(tmp_path, GOOD)
    loud = subprocess.run([sys.executable, "-m", "seds_casadi.app.cli", "solve", str(problem), "--out",
                           str(tmp_path / "a")], capture_output=True, text=True, timeout=300)
    silent = subprocess.run([sys.executable, "-m", "seds_casadi.app.cli", "solve", str(problem), "--out",
                             str(tmp_path / "b"), "--quiet"], capture_output=True, text=True, timeout=300)
    assert "[seds-casadi]" in loud.stderr
    assert silent.returncode == loud.returncode and "[seds-casadi]" not in silent.stderr
    assert (tmp_path / "b" / "model.json").is_file()


@pytest.mark.parametrize("text, number", [("-1e1", True), ("-10", True), ("-1.5", True), ("-.5E-3", True),
                                          ("-1E+2", True), ("-inf", True), ("-x", False),
                                          ("--start", False), ("-e1", False)])
def test_negative_numbers_in_any_float_spelling_are_not_options(text, number):
    from seds_casadi.app.cli import NEGATIVE_NUMBER

    assert bool(NEGATIVE_NUMBER.match(text)) is number
